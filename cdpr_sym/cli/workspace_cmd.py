"""``cdpr-sym workspace``: the wrench-feasible or wrench-closure workspace on a grid."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cdpr_sym.cli.common import (
    STATE_BOUNDS,
    add_force_argument,
    add_json_argument,
    add_robot_argument,
    bounded_float,
)
from cdpr_sym.errors import InputError

#: Memory per grid pose [bytes]: the pose (6 floats), its meshgrid coordinates (3) while the
#: grid is built, the position kept in the result (3), the verdict and its chunk copy.
BYTES_PER_POSE = 8 * (6 + 3 + 3) + 2


def _axis(flag: str) -> dict:
    return {
        "nargs": 3,
        "metavar": ("MIN", "MAX", "N"),
        "required": True,
        "help": f"{flag[2:]} grid: N values from MIN to MAX [m]",
    }


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``workspace`` subcommand."""
    parser = subparsers.add_parser(
        "workspace",
        help="static wrench-feasible or wrench-closure workspace on a grid",
        description=(
            "Evaluates every position of the grid x * y * z at one orientation. "
            "wrench-feasible: gravity is held with fmin <= f <= fmax; wrench-closure: the "
            "cables positively span the wrench space (rank W = 6 and W f = 0 for some f > 0). "
            "Uses every core."
        ),
    )
    add_robot_argument(parser)
    for flag in ("--x", "--y", "--z"):
        parser.add_argument(flag, **_axis(flag))
    parser.add_argument(
        "--orientation",
        nargs=3,
        type=bounded_float(STATE_BOUNDS["--q"]),
        metavar=("TH", "PH", "PS"),
        default=[0.0, 0.0, 0.0],
        help="theta phi psi of every pose [rad] (default 0 0 0)",
    )
    parser.add_argument(
        "--criterion",
        choices=("wrench-feasible", "wrench-closure"),
        default="wrench-feasible",
        help="default: wrench-feasible",
    )
    parser.add_argument("--out", metavar="CSV", help="write rows x,y,z,inside")
    parser.add_argument(
        "--plot", metavar="PNG", help="write a 3D scatter plot (format from the suffix: .png, ...)"
    )
    add_force_argument(parser)
    add_json_argument(parser)
    parser.set_defaults(func=run)


def _parse_axis(values: list[str], name: str) -> tuple[float, float, int]:
    try:
        lo, hi = (bounded_float(STATE_BOUNDS["--q"])(v) for v in values[:2])
    except argparse.ArgumentTypeError as exc:
        raise InputError(f"--{name}: {exc}") from None
    try:
        n = int(values[2])
    except ValueError:
        raise InputError(f"--{name}: N must be an integer >= 1, got {values[2]!r}") from None
    if n < 1:
        raise InputError(f"--{name}: N must be an integer >= 1, got {values[2]!r}")
    return lo, hi, n


def run(args: argparse.Namespace) -> int:
    """Run ``cdpr-sym workspace``."""
    from cdpr_sym.atomic import atomic_path, check_output
    from cdpr_sym.cli.common import ProgressBar, check_plot_output, print_json
    from cdpr_sym.memory import check_memory
    from cdpr_sym.robot import load_robot
    from cdpr_sym.tension import workspace

    bounds = [_parse_axis(getattr(args, k), k) for k in ("x", "y", "z")]
    poses = float(bounds[0][2]) * float(bounds[1][2]) * float(bounds[2][2])
    sizes = " x ".join(str(b[2]) for b in bounds)
    check_memory(BYTES_PER_POSE * poses, f"the workspace grid of {sizes} = {poses:.4g} poses")
    if args.out:
        check_output(args.out, args.force, "--out")
    if args.plot:
        check_plot_output(args.plot, args.force, "--plot")
    if args.out and args.plot and Path(args.out).resolve() == Path(args.plot).resolve():
        raise InputError(f"--out and --plot name the same file {args.out}")
    axes = [workspace.grid_axis(b, k) for b, k in zip(bounds, ("x", "y", "z"), strict=True)]
    spec = load_robot(args.robot)
    bar = ProgressBar("workspace")
    result = workspace.compute(
        spec, *axes, orientation=args.orientation, criterion=args.criterion, progress=bar
    )
    if args.out:
        with atomic_path(args.out, "--out") as tmp:
            workspace.write_csv(tmp, result)
    if args.plot:
        with atomic_path(args.plot, "--plot") as tmp:
            workspace.plot_png(
                tmp,
                result,
                title=f"{spec.name} {result.criterion}: {result.count}/{result.poses} poses",
            )
    if args.json:
        print_json(
            {
                "robot": spec.name,
                "criterion": result.criterion,
                "poses": result.poses,
                "inside": result.count,
                "fraction": result.fraction,
                "seconds": result.seconds,
            }
        )
    else:
        print(
            f"{spec.name} {result.criterion} workspace: {result.count} of {result.poses} poses "
            f"inside ({100 * result.fraction:.2f} %), {result.seconds:.3f} s "
            f"({1e6 * result.seconds / max(result.poses, 1):.2f} us/pose)"
        )
    for path in (args.out, args.plot):
        if path:
            print(f"cdpr-sym workspace: wrote {path}", file=sys.stderr)
    return 0
