"""``cdpr-sym simulate ROBOT``: the closed loop with the RNAC or a baseline controller."""

from __future__ import annotations

import argparse
import sys

from cdpr_sym.cli.common import (
    add_json_argument,
    add_robot_argument,
    finite_float,
    non_negative_int,
    positive_float,
    positive_int,
    print_json,
)

#: Largest RBF network per coordinate (the paper's has 7 neurons).
MAX_NEURONS = 1000


def neurons(text: str) -> int:
    """argparse type: hidden neurons, 1 ..  MAX_NEURONS."""
    value = positive_int(text)
    if value > MAX_NEURONS:
        raise argparse.ArgumentTypeError(
            f"expected at most {MAX_NEURONS} neurons (the paper uses 7), got {text!r}"
        )
    return value


def log_bytes(steps: float, cables: int, neurons: int) -> float:
    """Memory of a simulation's logs [bytes]: per step the time, the reference (q, q', q''),
    the pose, its noise, the tensions, the RBF weights (6 x neurons) and the saturation
    flag, and the errors computed for the summary."""
    return steps * (8.0 * (1 + 6 * 6 + cables + 6 * neurons) + 1)


# Literal copies of cdpr_sym.control.CONTROLLERS and cdpr_sym.sim.scenarios.SCENARIOS, so that
# building the parser imports no casadi (tests/test_simulate.py keeps them equal).
CONTROLLERS = ["rnac", "pd", "ctc", "rnac-frozen"]
SCENARIOS = ["step-x", "step-y", "step-z", "step-theta", "step-phi", "step-psi", "track-xy"]


def non_negative_float(text: str) -> float:
    """argparse type: a finite float >= 0."""
    value = finite_float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return value


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` subcommand."""
    p = sub.add_parser(
        "simulate",
        help="closed-loop simulation: RNAC, PD, CTC or RNAC-frozen on a scenario",
        description=(
            "Simulate the closed loop: the controller's wrench, tensions within [fmin, fmax] "
            "(the closest feasible ones when none exist: a saturated step) and the robot's "
            "true dynamics integrated by RK4 at the control period. The RNAC's design "
            "(k1, k2, kappa, rho^2, Q) must pass the H-infinity check of `cdpr-sym hinf`."
        ),
    )
    add_robot_argument(p)
    p.add_argument("--controller", choices=CONTROLLERS, default="rnac", help="default: rnac")
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--scenario",
        choices=SCENARIOS,
        default=None,
        help="step of 0.05 m / 0.05 rad from home, or the x-y figure eight (default: step-z)",
    )
    src.add_argument(
        "--trajectory",
        metavar="IN.csv",
        help="a user trajectory, .csv or .parquet (by the extension): columns "
        "t,x,y,z,theta,phi,psi [+ xd..psid, xdd..psidd]",
    )
    p.add_argument(
        "--duration", type=positive_float, help="simulated seconds (default: 20 s per scenario)"
    )
    p.add_argument("--dt", type=positive_float, default=1e-3, help="control period [s] (1 ms)")
    p.add_argument(
        "--mismatch",
        type=finite_float,
        default=0.0,
        metavar="D",
        help="controller's mass and inertia x (1 + D), its CoM moved by D x platform size",
    )
    p.add_argument("--winch", action="store_true", help="drum inertia/damping act in the plant")
    p.add_argument(
        "--noise", type=non_negative_float, default=0.0, metavar="SIGMA", help="noise on q"
    )
    p.add_argument(
        "--seed",
        type=non_negative_int,
        default=0,
        help="seed of noise and initial weights (an integer >= 0)",
    )
    p.add_argument(
        "--model",
        choices=["nominal", "none"],
        default="nominal",
        help="RNAC with the nominal model (default) or without (Q_cmd = M_nom u)",
    )
    p.add_argument(
        "--rbf-input",
        choices=["error", "state"],
        default="error",
        help="network input: the error [e, e'] (eq 53, default) or [q, q']",
    )
    g = p.add_argument_group("design (defaults: the paper's, eqs 61-63)")
    g.add_argument("--k1", type=finite_float, default=0.6)
    g.add_argument("--k2", type=finite_float, default=1.6)
    g.add_argument("--kappa", type=finite_float, default=0.1)
    g.add_argument("--rho2", type=finite_float, default=0.1)
    g.add_argument(
        "--Q", type=finite_float, nargs=4, metavar=("Q11", "Q12", "Q21", "Q22"), default=None
    )
    g.add_argument("--eta", type=non_negative_float, default=20.0, help="eta1 = eta2 = eta3")
    g.add_argument(
        "--neurons", type=neurons, default=7, help=f"per coordinate, 1 to {MAX_NEURONS} (7)"
    )
    g.add_argument(
        "--centre-span",
        type=positive_float,
        default=1.0,
        help="initial centres over [-span, span] per input (default 1)",
    )
    p.add_argument(
        "--loop",
        choices=["python", "c"],
        default="python",
        help="run the loop in Python (default) or as one generated, compiled C function",
    )
    p.add_argument("--out", metavar="DIR", help="write CSV logs and PNG figures into DIR")
    p.add_argument("--force", action="store_true", help="write into a non-empty --out DIR")
    add_json_argument(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the simulation and report the figures."""
    from pathlib import Path

    import numpy as np

    from cdpr_sym.cli.common import ProgressBar
    from cdpr_sym.control import RNACGains
    from cdpr_sym.errors import InputError
    from cdpr_sym.memory import check_memory
    from cdpr_sym.robot import load_robot
    from cdpr_sym.robust import check_design
    from cdpr_sym.sim.closed_loop import simulate
    from cdpr_sym.sim.scenarios import make_scenario, sampled_scenario

    spec = load_robot(args.robot)
    out = Path(args.out) if args.out else None
    if out is not None:
        if out.exists() and not out.is_dir():
            raise InputError(f"--out {out}: exists and is not a folder")
        if out.is_dir() and any(out.iterdir()) and not args.force:
            raise InputError(f"--out {out}: folder is not empty (use --force to write into it)")
    if args.winch and spec.winch is None:
        raise InputError(f"--winch: robot {spec.name} ({spec.source}) has no [winch] table")
    if args.mismatch <= -1:
        raise InputError(f"--mismatch: expected D > -1 (mass x (1 + D) > 0), got {args.mismatch}")
    design = check_design(args.k1, args.k2, args.kappa, args.rho2, args.Q, lmi=False, rho_min=False)
    if not design.holds:
        raise InputError("the controller design is rejected: " + "; ".join(design.reasons))
    gains = RNACGains(
        k1=args.k1,
        k2=args.k2,
        kappa=args.kappa,
        rho2=args.rho2,
        Q=design.Q,
        eta1=args.eta,
        eta2=args.eta,
        eta3=args.eta,
        neurons=args.neurons,
        centre_span=args.centre_span,
    )
    if args.trajectory:
        from cdpr_sym.tension.trajectory import derivatives, read_trajectory

        traj = read_trajectory(args.trajectory)
        try:
            qd, qdd = (
                (traj.qd, traj.qdd)
                if traj.qdd is not None
                else derivatives(traj.t, traj.q, traj.qd)
            )
        except InputError as exc:
            raise InputError(f"{args.trajectory}: {exc}") from None
        scenario = sampled_scenario(Path(args.trajectory).name, traj.t, traj.q, qd, qdd)
    else:
        scenario = make_scenario(args.scenario or "step-z", spec.home)
    duration = scenario.duration if args.duration is None else args.duration
    steps = duration / args.dt
    check_memory(
        log_bytes(steps, spec.num_cables, args.neurons),
        f"a simulation of {duration:g} s at dt = {args.dt:g} s ({steps:.4g} steps)",
    )
    progress = ProgressBar(f"simulating {scenario.name} with {args.controller}")
    result = simulate(
        spec,
        args.controller,
        scenario,
        P=design.P,
        gains=gains,
        duration=args.duration,
        dt=args.dt,
        mismatch=args.mismatch,
        winch=args.winch,
        noise=args.noise,
        seed=args.seed,
        model=args.model,
        rbf_input=args.rbf_input,
        progress=progress,
        loop=args.loop,
    )
    summary = result.summary()
    files = []
    if out is not None:
        from cdpr_sym.atomic import staged_folder
        from cdpr_sym.sim.output import write_outputs

        with staged_folder(out, "--out") as tmp:
            files = [str(out / f.name) for f in write_outputs(result, tmp)]
    if args.json:
        doc = dict(summary)
        if files:
            doc["files"] = files
        print_json(doc)
        return 0
    names = ["x", "y", "z", "theta", "phi", "psi"]
    print(
        f"{spec.name}: {summary['controller']} on {summary['scenario']}, "
        f"{summary['duration']:g} s at dt = {summary['dt']:g} s ({summary['steps']} steps)"
    )
    print("            " + " ".join(f"{n:>10s}" for n in names))
    for key in ("rms_error", "max_error", "final_error"):
        print(f"{key:11s} " + " ".join(f"{v:10.3e}" for v in np.asarray(summary[key])))
    print(
        f"tensions {summary['tension_min']:.4g} .. {summary['tension_max']:.4g} N "
        f"(limits {spec.fmin.min():g} .. {spec.fmax.max():g}), "
        f"saturated steps {summary['saturated_steps']}"
    )
    print(
        f"wall {summary['wall_seconds']:.2f} s, real-time factor {summary['realtime_factor']:.1f}"
    )
    for f in files:
        print(f"wrote {f}")
    if summary["saturated_steps"]:
        print(
            f"cdpr-sym simulate: note: {summary['saturated_steps']} steps needed a wrench "
            "outside the feasible set; the closest feasible tensions were applied",
            file=sys.stderr,
        )
    return 0
