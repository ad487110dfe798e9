"""The stages of ``cdpr-sym report``: each computes with the package's public functions and
fills one :class:`~cdpr_sym.report.document.Section`.

A stage function ``stage(ctx, section)`` appends blocks to ``section`` as it goes and sets
``section.summary`` (one line for the summary table) and ``section.data`` (numbers for
report.json). It fails by raising: :class:`StageFailure` for a valid answer that is "no" (a
check that fails, an infeasible pose), any other exception for an error. Blocks added before
the failure stay in the report, so a failed stage still shows what it computed.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import platform
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cdpr_sym.report import figures
from cdpr_sym.report.document import (
    BulletList,
    Code,
    Details,
    Figure,
    Paragraph,
    Section,
    Table,
    matrix,
    num,
    sci,
    vector,
)
from cdpr_sym.report.settings import ReportSettings
from cdpr_sym.robot import RobotSpec
from cdpr_sym.timing import best_time

COORDINATES = figures.COORDINATES


class StageFailure(Exception):
    """A stage whose answer is "no": shown as failed with this message (no traceback)."""


@dataclass
class StageContext:
    """What the stages share.

    Attributes
    ----------
    spec : RobotSpec
        The robot.
    settings : ReportSettings
        Sizes of the computations.
    folder : pathlib.Path
        The folder the report is written into (figures go there).
    progress : callable
        ``progress(fraction)`` inside a long stage (the runner's display).
    shared : dict
        Results one stage leaves for a later one (``home_feasible``, ``compiler``).
    """

    spec: RobotSpec
    settings: ReportSettings
    folder: Path
    progress: Callable[[float], None] = lambda _fraction: None
    shared: dict[str, Any] = field(default_factory=dict)
    _model: Any = None

    @property
    def model(self) -> Any:
        """The robot's :class:`~cdpr_sym.model.CdprModel`, derived on first use."""
        if self._model is None:
            from cdpr_sym.model import CdprModel

            self._model = CdprModel(self.spec)
        return self._model


@dataclass(frozen=True)
class Stage:
    """A stage: identifier, heading, and the function that fills its section."""

    key: str
    title: str
    run: Callable[[StageContext, Section], None]


# -- 1. robot ------------------------------------------------------------------------------


def robot_stage(ctx: StageContext, section: Section) -> None:
    """The robot's summary, a 3D figure at home and the table of cables."""
    spec = ctx.spec
    model = ctx.model
    home = spec.home
    rot = np.asarray(model.rotation(home), dtype=float)
    points = home[:3] + spec.attachments @ rot.T
    lengths = np.asarray(model.lengths(home), dtype=float).ravel()
    section.blocks.append(Code(spec.summary()))
    path = figures.robot_figure(
        ctx.folder / "robot.png",
        spec.anchors,
        points,
        spec.attachments,
        rot,
        home[:3],
        f"{spec.name} at home q = {vector(home)}: frame, platform, cables",
    )
    section.blocks.append(
        Figure(
            path.name,
            f"{spec.name} at its home pose: anchors a_i (black, numbered), cables, the platform "
            "(its attachment points c + R b_i and their bounding box, purple); grey: the "
            "bounding box of anchors and platform.",
        )
    )
    rows = [
        [str(i + 1), vector(a), vector(b), num(length, 5), num(lo), num(hi)]
        for i, (a, b, length, lo, hi) in enumerate(
            zip(spec.anchors, spec.attachments, lengths, spec.fmin, spec.fmax, strict=True)
        )
    ]
    section.blocks.append(
        Table(
            [
                "cable",
                "anchor a_i [m]",
                "attachment b_i [m]",
                "length at home [m]",
                "fmin [N]",
                "fmax [N]",
            ],
            rows,
            caption=f"Cables in file order; the symbolic model (CasADi SX) was derived in "
            f"{model.build_seconds:.3f} s.",
            align="rllrrr",
        )
    )
    section.summary = (
        f"{spec.num_cables} cables, {spec.mass:g} kg, home {vector(home)}, "
        f"cable lengths {num(lengths.min())} .. {num(lengths.max())} m"
    )
    section.data = {
        "cables": spec.num_cables,
        "mass": spec.mass,
        "home": home,
        "lengths_at_home": lengths,
        "model_seconds": model.build_seconds,
    }


# -- 2. verify -----------------------------------------------------------------------------


def verify_stage(ctx: StageContext, section: Section) -> None:
    """``cdpr-sym verify``'s checks: the table of checks and the largest error per reference."""
    from verification.checks import REFERENCES, run_checks

    poses = ctx.settings.verify_poses
    report = run_checks(
        ctx.spec,
        ctx.model,
        poses=poses,
        seed=0,
        progress=lambda done, total, _name: ctx.progress(done / max(total, 1)),
    )
    errors = report.max_errors()
    section.blocks.append(
        Paragraph(
            f"The symbolic model checked against independent models at {report.poses} random "
            f"states around home (seed {report.seed}; as `cdpr-sym verify {ctx.spec.name} "
            f"--poses {poses}`). Each check shares no code with the model it tests; see "
            "verification/README.md for the checks and their tolerances."
        )
    )
    section.blocks.append(
        Table(
            ["reference", "checks run", "passed", "max error"],
            [
                [
                    ref,
                    str(sum(1 for c in report.checks if c.reference == ref and not c.skipped)),
                    str(
                        sum(
                            1
                            for c in report.checks
                            if c.reference == ref and not c.skipped and c.passed
                        )
                    ),
                    sci(errors.get(ref)),
                ]
                for ref in REFERENCES
            ],
            caption="Largest relative error per reference:",
            align="lrrr",
        )
    )
    rows = []
    for c in report.checks:
        result = "skipped" if c.skipped else ("pass" if c.passed else "**FAIL**")
        rows.append([c.name, c.reference, sci(c.max_error), sci(c.tolerance), result])
    section.blocks.append(
        Table(
            ["check", "reference", "max error", "tolerance", "result"],
            rows,
            caption="Every check:",
            align="llrrl",
        )
    )
    if report.skipped:
        section.blocks.append(
            BulletList([f"skipped `{c.name}`: {c.reason}" for c in report.skipped])
        )
    ran = len(report.checks) - len(report.skipped)
    worst = max((e for e in errors.values() if e is not None), default=None)
    section.data = {"report": report.to_dict(), "max_errors": errors}
    section.summary = (
        f"{ran - len(report.failures)} of {ran} checks passed at {report.poses} states, "
        f"{len(report.skipped)} skipped; largest error {sci(worst)}"
    )
    if report.failures:
        names = ", ".join(c.name for c in report.failures)
        raise StageFailure(f"{len(report.failures)} of {ran} checks failed: {names}")
    if not report.passed:
        raise StageFailure("no check could run (every reference engine is missing)")


# -- 3. codegen ----------------------------------------------------------------------------


@contextlib.contextmanager
def _compile_cache_off() -> Iterator[None]:
    """Disable the compile cache (``CDPR_SYM_CACHE=off``) so that the compile is timed."""
    old = os.environ.get("CDPR_SYM_CACHE")
    os.environ["CDPR_SYM_CACHE"] = "off"
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("CDPR_SYM_CACHE", None)
        else:
            os.environ["CDPR_SYM_CACHE"] = old


def _random_inputs(spec: RobotSpec, n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """n random states around home: q, qd, f in [fmin, fmax], w_ext."""
    rng = np.random.default_rng(seed)
    q = spec.home + np.hstack([rng.uniform(-0.2, 0.2, (n, 3)), rng.uniform(-0.3, 0.3, (n, 3))])
    return {
        "q": q,
        "qd": rng.normal(scale=0.5, size=(n, 6)),
        "f": rng.uniform(spec.fmin, spec.fmax, size=(n, spec.num_cables)),
        "w_ext": rng.normal(scale=10.0, size=(n, 6)),
    }


def _time_function(
    sx: Any, compiled: Any, inputs: dict[str, np.ndarray], repeat: int
) -> dict[str, float]:
    """Per-pose times [us] of one function: SX from Python, compiled per call, batch; and
    the largest relative difference between compiled and SX on the first poses."""
    names = [p.name for p in compiled.inputs]
    args = [inputs[name] for name in names]
    n = args[0].shape[0]
    n_slow = min(n, 200)
    check = min(n, 10)
    diff = 0.0
    for k in range(check):
        want = np.array(sx(*[a[k] for a in args]).full())
        got = np.asarray(compiled(*[a[k] for a in args]))
        got = got.reshape(want.shape) if got.size == want.size else got
        scale = max(1.0, float(np.abs(want).max()))
        diff = max(diff, float(np.abs(got - want).max()) / scale)

    def sx_loop() -> None:
        for k in range(n_slow):
            sx(*[a[k] for a in args]).full()

    def compiled_loop() -> None:
        for k in range(n):
            compiled(*[a[k] for a in args])

    def batch() -> None:
        compiled.batch(*args)

    return {
        "sx_us": 1e6 * best_time(sx_loop, repeat) / n_slow,
        "call_us": 1e6 * best_time(compiled_loop, repeat) / n,
        "batch_us": 1e6 * best_time(batch, 3 * repeat) / n,
        "max_rel_diff": diff,
    }


#: The model terms a controller needs each period (as in benchmarks/model_eval.py).
CONTROLLER_TERMS = ("lengths", "jacobian", "mass_matrix", "coriolis_qd", "gravity")


def codegen_stage(ctx: StageContext, section: Section) -> None:
    """``cdpr-sym codegen`` into a scratch folder: files, compile time, per-pose timings."""
    from cdpr_sym.codegen import MODEL_FUNCTIONS, build, load

    spec = ctx.spec
    scratch = Path(tempfile.mkdtemp(prefix="cdpr-sym-report-codegen-"))
    try:
        with _compile_cache_off():
            result = build(ctx.model, scratch / spec.name)
        ctx.progress(0.3)
        out = result.out
        compiler = result.compiler or {}
        ctx.shared["compiler"] = compiler.get("version") or compiler.get("command")
        sizes = []
        for name in result.files:
            path = out / name
            size = path.stat().st_size
            text = name.endswith((".c", ".h"))
            lines = len(path.read_bytes().splitlines()) if text else None
            sizes.append([name, f"{size / 1024:.1f}", "-" if lines is None else str(lines)])
        section.blocks.append(
            Paragraph(
                f"`cdpr-sym codegen {spec.name} --out DIR` (run here in a scratch folder with the "
                f"compile cache off, so the compile is timed): C sources of "
                f"{len(result.functions)} functions, compiled into lib{spec.name}.so. "
                f"Sources generated in {result.seconds.get('sources', 0.0):.2f} s, compiled in "
                f"{result.seconds.get('compile', 0.0):.2f} s."
            )
        )
        section.blocks.append(Table(["file", "size [kB]", "lines"], sizes, align="lrr"))
        if compiler.get("command_line"):
            section.blocks.append(
                Code(f"compiler: {compiler.get('version', '')}\n{compiler['command_line']}")
            )
        lib = load(out, spec)
        inputs = _random_inputs(spec, ctx.settings.timing_poses)
        timings: dict[str, dict[str, float]] = {}
        for k, suffix in enumerate(MODEL_FUNCTIONS):
            timings[suffix] = _time_function(
                ctx.model.functions[suffix], lib[suffix], inputs, ctx.settings.timing_repeat
            )
            ctx.progress(0.3 + 0.7 * (k + 1) / len(MODEL_FUNCTIONS))
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    rows = []
    for suffix, tm in timings.items():
        rows.append(
            [
                f"`{spec.name}_{suffix}`",
                num(tm["sx_us"], 3),
                num(tm["call_us"], 3),
                num(tm["batch_us"], 3),
                num(tm["sx_us"] / tm["batch_us"], 3),
                sci(tm["max_rel_diff"]),
            ]
        )
    terms = {key: sum(timings[s][key] for s in CONTROLLER_TERMS) for key in timings["lengths"]}
    rows.append(
        [
            "controller terms (" + " + ".join(CONTROLLER_TERMS) + ")",
            num(terms["sx_us"], 3),
            num(terms["call_us"], 3),
            num(terms["batch_us"], 3),
            num(terms["sx_us"] / terms["batch_us"], 3),
            "-",
        ]
    )
    section.blocks.append(
        Table(
            [
                "function",
                "CasADi SX from Python [us/pose]",
                "compiled, one call per pose [us]",
                "compiled, batch [us/pose]",
                "batch speed-up vs SX",
                "max rel. diff compiled vs SX",
            ],
            rows,
            caption=(
                f"Per-pose cost at {ctx.settings.timing_poses} random states around home "
                f"(fastest of {ctx.settings.timing_repeat} runs; SX on at most 200 poses; the "
                "last row adds the five rows a controller step needs). The difference column "
                "compares the compiled outputs with the CasADi originals on 10 states."
            ),
            align="lrrrrr",
        )
    )
    worst = max(tm["max_rel_diff"] for tm in timings.values())
    section.data = {
        "files": {row[0]: float(row[1]) for row in sizes},
        "seconds": result.seconds,
        "timings_us": timings,
        "controller_terms_us": terms,
    }
    section.summary = (
        f"{len(result.functions)} functions, compiled in {result.seconds.get('compile', 0):.2f} s;"
        f" controller terms {num(terms['batch_us'], 3)} us/pose in batch, "
        f"{num(terms['call_us'], 3)} us per call, {num(terms['sx_us'], 3)} us from SX"
    )
    if worst > 1e-12:
        raise StageFailure(f"compiled and CasADi outputs differ by {sci(worst)} (relative)")


# -- 4. workspace --------------------------------------------------------------------------


def _workspace_box(spec: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
    """x, y over the anchors' extent; z from the lowest anchor (or as far below home as the
    highest anchor is above it, for a suspended robot) to the highest anchor; 1 % margin."""
    lo = spec.anchors.min(axis=0).astype(float)
    hi = spec.anchors.max(axis=0).astype(float)
    lo[2] = min(lo[2], 2 * spec.home[2] - hi[2])
    lo, hi = np.minimum(lo, spec.home[:3]), np.maximum(hi, spec.home[:3])
    span = hi - lo
    span = np.where(span > 1e-9, span, max(float(span.max()), 1.0))
    margin = 0.01 * span
    return lo + margin, hi - margin


def workspace_stage(ctx: StageContext, section: Section) -> None:
    """The wrench-feasible workspace at home orientation: fraction of a 3D grid, two slices
    through home, and the tensions at home."""
    from cdpr_sym.tension import workspace
    from cdpr_sym.tension.solver import TensionSolver

    spec, st = ctx.spec, ctx.settings
    home = spec.home
    orientation = home[3:]
    lo, hi = _workspace_box(spec)
    n = st.workspace_grid
    axes = [np.linspace(lo[k], hi[k], n) for k in range(3)]
    grid = workspace.compute(spec, *axes, orientation=orientation, processes=1)
    ctx.progress(0.4)
    ns = st.slice_grid
    xs, ys, zs = (np.linspace(lo[k], hi[k], ns) for k in range(3))
    z0, y0 = np.array([home[2]]), np.array([home[1]])
    sl_xy = workspace.compute(spec, xs, ys, z0, orientation=orientation, processes=1)
    sl_xz = workspace.compute(spec, xs, y0, zs, orientation=orientation, processes=1)
    ctx.progress(0.8)
    slices = [
        {
            "u": xs,
            "v": ys,
            "inside": sl_xy.inside.reshape(ns, ns),
            "labels": ("x [m]", "y [m]"),
            "title": f"z = {home[2]:g} m: {100 * sl_xy.fraction:.1f} % feasible",
            "anchors": spec.anchors[:, [0, 1]],
            "home": home[[0, 1]],
        },
        {
            "u": xs,
            "v": zs,
            "inside": sl_xz.inside.reshape(ns, ns),
            "labels": ("x [m]", "z [m]"),
            "title": f"y = {home[1]:g} m: {100 * sl_xz.fraction:.1f} % feasible",
            "anchors": spec.anchors[:, [0, 2]],
            "home": home[[0, 2]],
        },
    ]
    path = figures.workspace_figure(
        ctx.folder / "workspace.png",
        slices,
        f"{spec.name}: wrench-feasible workspace at the home orientation "
        f"(theta, phi, psi) = {vector(orientation)}",
    )
    solver = TensionSolver(ctx.model)
    res = solver.solve(home)
    feasible = res.status_name(0) == "optimal"
    ctx.shared["home_feasible"] = (feasible, res.reason(0))
    pps = 1e6 * grid.seconds / max(grid.poses, 1)
    section.blocks.append(
        Paragraph(
            f"Wrench-feasible: the platform at rest is held against gravity with every tension "
            f"in [fmin, fmax] (as `cdpr-sym workspace`). Grid: {n} x {n} x {n} positions over "
            f"x {num(lo[0])} .. {num(hi[0])}, y {num(lo[1])} .. {num(hi[1])}, "
            f"z {num(lo[2])} .. {num(hi[2])} m (the anchors' extent, reaching below home at least "
            f"as far as the highest anchor is above it; 1 % margin), at the home orientation: "
            f"**{grid.count} of {grid.poses} poses feasible ({100 * grid.fraction:.2f} %)**, "
            f"evaluated in {grid.seconds:.3f} s ({num(pps, 3)} us/pose, one process)."
        )
    )
    section.blocks.append(
        Figure(
            path.name,
            f"Slices through home ({ns} x {ns} each): x-y at z = {home[2]:g} m and x-z at "
            f"y = {home[1]:g} m; green poses hold the platform within the tension limits.",
        )
    )
    if feasible:
        f = res.tensions[0]
        section.blocks.append(
            Table(
                ["cable"] + [str(i + 1) for i in range(spec.num_cables)],
                [["tension at home [N]"] + [num(v) for v in f]],
                caption=f"Static tensions at home (midpoint objective): {res.reason(0)}.",
                align="l" + "r" * spec.num_cables,
            )
        )
    section.data = {
        "grid": [n, n, n],
        "box": [lo, hi],
        "fraction": grid.fraction,
        "feasible": grid.count,
        "poses": grid.poses,
        "slice_fractions": [sl_xy.fraction, sl_xz.fraction],
        "home_feasible": feasible,
        "seconds": grid.seconds,
    }
    section.summary = (
        f"{100 * grid.fraction:.2f} % of a {n}^3 grid wrench-feasible at home orientation; "
        f"home {'feasible' if feasible else 'NOT feasible'}"
    )
    if not feasible:
        raise StageFailure(f"the home pose is not wrench-feasible: {res.reason(0)}")


# -- 5. tension along track-xy ---------------------------------------------------------------


def _reference_samples(scenario: Any, t: np.ndarray) -> tuple[np.ndarray, ...]:
    samples = [scenario.reference(float(tk)) for tk in t]
    return tuple(np.array([s[k] for s in samples]) for k in range(3))


def tension_stage(ctx: StageContext, section: Section) -> None:
    """Tension distribution along the desired track-xy path (inverse dynamics, no control)."""
    from cdpr_sym.sim.scenarios import make_scenario
    from cdpr_sym.tension.solver import TensionSolver
    from cdpr_sym.tension.trajectory import solve_trajectory

    spec = ctx.spec
    scenario = make_scenario("track-xy", spec.home)
    rate = ctx.settings.tension_rate
    t = np.linspace(0.0, scenario.duration, int(round(scenario.duration * rate)) + 1)
    q, qd, qdd = _reference_samples(scenario, t)
    solver = TensionSolver(ctx.model)
    start = time.perf_counter()
    out = solve_trajectory(solver, t, q, qd, qdd, progress=ctx.progress)
    seconds = time.perf_counter() - start
    res = out.result
    f = res.tensions
    path = figures.tension_figure(
        ctx.folder / "tension_track.png",
        t,
        f,
        spec.fmin,
        spec.fmax,
        f"{spec.name}: tensions along the desired track-xy path ({res.objective} objective)",
    )
    ok = res.optimal
    speed = float(np.max(np.linalg.norm(qd[:, :2], axis=1)))
    acc = float(np.max(np.linalg.norm(qdd[:, :2], axis=1)))
    section.blocks.append(
        Paragraph(
            f"The track-xy reference (the figure eight of the closed-loop experiments, "
            f"{scenario.duration:g} s, peak speed {num(speed, 3)} m/s, peak acceleration "
            f"{num(acc, 3)} m/s^2) sampled at {rate:g} Hz with its exact derivatives; at each "
            f"of the {t.size} samples the tensions solve W f = w_c = H^-T (M q'' + C q' + G) with "
            f"fmin <= f <= fmax ({res.objective} objective, {res.method} solver, "
            f"{seconds:.3f} s in all)."
        )
    )
    section.blocks.append(
        Figure(path.name, "Tensions along the path with the limits fmin and fmax (dotted, dashed).")
    )
    rows = []
    for i in range(spec.num_cables):
        fi = f[ok, i]
        if fi.size:
            rows.append(
                [
                    str(i + 1),
                    num(fi.min()),
                    num(fi.max()),
                    num(spec.fmin[i]),
                    num(spec.fmax[i]),
                    num(fi.min() - spec.fmin[i]),
                    num(spec.fmax[i] - fi.max()),
                ]
            )
        else:
            rows.append([str(i + 1), "-", "-", num(spec.fmin[i]), num(spec.fmax[i]), "-", "-"])
    section.blocks.append(
        Table(
            [
                "cable",
                "min f [N]",
                "max f [N]",
                "fmin [N]",
                "fmax [N]",
                "margin to fmin [N]",
                "margin to fmax [N]",
            ],
            rows,
            caption="Over the feasible samples:",
            align="rrrrrrr",
        )
    )
    section.data = {
        "samples": int(t.size),
        "infeasible": out.infeasible,
        "first_infeasible_t": out.first_infeasible_t,
        "tension_min": float(np.nanmin(f)) if ok.any() else None,
        "tension_max": float(np.nanmax(f)) if ok.any() else None,
        "seconds": seconds,
    }
    rng = f"tensions {num(np.nanmin(f))} .. {num(np.nanmax(f))} N" if ok.any() else "no tensions"
    section.summary = f"{t.size} samples, {out.infeasible} not feasible; {rng}"
    if out.infeasible:
        k = int(np.flatnonzero(~ok)[0])
        raise StageFailure(
            f"{out.infeasible} of {t.size} samples of track-xy have no feasible tensions "
            f"(first at t = {t[k]:g} s: {res.reason(k)})"
        )


# -- 6. H-infinity design --------------------------------------------------------------------


def _design_gains() -> Any:
    """The controller design of the experiments: the paper's (``cdpr-sym simulate``'s
    defaults)."""
    from cdpr_sym.control import RNACGains

    return RNACGains()


def hinf_stage(ctx: StageContext, section: Section) -> None:
    """``cdpr-sym hinf`` on the controller design of the experiments, and the map."""
    from cdpr_sym.robust import check_design
    from cdpr_sym.robust.region import plot_region

    g = _design_gains()
    d = check_design(g.k1, g.k2, g.kappa, g.rho2, g.Q)
    r = d.riccati
    yes = {True: "yes", False: "**no**", None: "-"}
    rows = [
        ["gains k1, k2 (eq 52)", f"{d.k1:g}, {d.k2:g}"],
        ["kappa (eq 59), rho^2 (eq 49)", f"{d.kappa:g}, {d.rho2:g}"],
        ["Q", matrix(d.Q, 4)],
        ["beta = 2/kappa - 1/rho^2", num(d.beta, 6)],
        ["A_m Hurwitz (eigenvalues)", f"{yes[d.am_hurwitz]} ({vector(d.am_eigenvalues.real)})"],
        ["Q positive definite", yes[d.q_positive_definite]],
        [
            "paper's condition 2 rho^2 >= kappa (sufficient)",
            f"{yes[d.condition_holds]} (margin {num(d.condition_margin)})",
        ],
        ["Riccati equation (60) solvable", yes[r.solvable]],
    ]
    if r.solvable:
        rows += [
            ["P (stabilising solution)", matrix(r.P, 6)],
            ["residual of (60) (relative)", sci(r.relative_residual)],
            ["eigenvalues of P", vector(r.P_eigenvalues, 6)],
        ]
    else:
        rows.append(["why not", str(r.reason)])
    if d.lmi is not None:
        text = f"{yes[d.lmi.feasible]} ({d.lmi.solver}, {d.lmi.status})"
        if d.lmi.feasible and r.solvable:
            diff = float(np.linalg.norm(d.lmi.P - r.P) / np.linalg.norm(r.P))
            text += f"; P_lmi vs P: {sci(diff)} relative"
        rows.append(["LMI cross-check (cvxpy)", text])
    rho = d.rho_min
    if rho is not None:
        text = f"{num(rho.rho2_min, 8)} ({rho.method})"
        b = d.rho_bisection
        if b is not None and b.rho2_min is not None and rho.method != b.method:
            text += f"; bisection {num(b.rho2_min, 8)}"
        rows.append(["smallest rho^2 for this kappa", text])
    rows.append(["verdict", "**the design holds**" if d.holds else "**does not hold**"])
    section.blocks.append(
        Paragraph(
            "The H-infinity condition of the RNAC's robust term u_R = (1/kappa) B_m^T P e for "
            "the design used in the closed-loop experiments (the paper's values, eq 63, with "
            f"Q = I: `cdpr-sym hinf`). Learning rates eta = {g.eta1:g}, {g.neurons} neurons."
        )
    )
    section.blocks.append(Table(["quantity", "value"], rows))
    if d.notes:
        section.blocks.append(BulletList([f"note: {n}" for n in d.notes]))
    path = plot_region(
        ctx.folder / "hinf_region.png",
        d.k1,
        d.k2,
        d.Q,
        point=(d.kappa, d.rho2),
        n=ctx.settings.region_grid,
        progress=ctx.progress,
    )
    section.blocks.append(
        Figure(
            path.name,
            f"Where (60) is solvable in the (kappa, rho^2) plane for k1 = {d.k1:g}, "
            f"k2 = {d.k2:g}, Q = I ({ctx.settings.region_grid} x {ctx.settings.region_grid} "
            "grid), the paper's line 2 rho^2 = kappa and the exact boundary; the star is the "
            "design checked.",
        )
    )
    section.data = d.to_dict()
    section.summary = (
        f"design k1 = {d.k1:g}, k2 = {d.k2:g}, kappa = rho^2 = {d.kappa:g}: "
        + ("holds" if d.holds else "does not hold")
        + (f"; rho^2_min = {num(rho.rho2_min, 6)}" if rho is not None else "")
    )
    if not d.holds:
        raise StageFailure("the design does not hold: " + "; ".join(d.reasons))


# -- 7. paper audit --------------------------------------------------------------------------


def _summary_table(markdown: str) -> Table:
    """The ``## Summary`` table of the paper audit's Markdown, as a Table."""
    lines = markdown.splitlines()
    try:
        start = next(i for i, line in enumerate(lines) if line.strip() == "## Summary")
    except StopIteration:
        raise ValueError("the paper audit has no '## Summary' section") from None
    rows = []
    for line in lines[start + 1 :]:
        if line.startswith("## "):
            break
        if line.startswith("|") and not set(line) <= set("|-: "):
            rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    if len(rows) < 2:
        raise ValueError("the paper audit's summary table is empty")
    return Table(rows[0], rows[1:])


def paper_audit_stage(ctx: StageContext, section: Section) -> None:
    """verification/paper_audit.py: the paper's printed design (eqs 60-63) audited."""
    from verification.paper_audit import render, run_audit

    text = render(run_audit())
    (ctx.folder / "paper_audit.md").write_text(text, encoding="utf-8")
    table = _summary_table(text)
    verdict = table.header.index("verdict") if "verdict" in table.header else 1
    holds = sum(1 for row in table.rows if row[verdict].strip("* ") == "holds")
    section.blocks.append(
        Paragraph(
            "The design printed in the paper (Q of eq 61, P of eq 62, the condition of eq 60, "
            "the bound 49) checked with cdpr_sym.robust and, independently, an exact SymPy "
            "solution of (60) (`python verification/paper_audit.py`). The full audit is "
            "paper_audit.md beside this report, and folded below."
        )
    )
    section.blocks.append(table)
    section.blocks.append(Details("the full audit (paper_audit.md)", [Code(text)]))
    section.data = {"claims": len(table.rows), "hold": holds}
    section.summary = (
        f"{len(table.rows)} claims of the paper checked: {holds} hold, "
        f"{len(table.rows) - holds} do not"
    )


# -- 8. closed-loop simulations --------------------------------------------------------------


#: x, y, z: the coordinates of the whole position error.
POSITION = [0, 1, 2]


def _moved(scenario: str) -> list[int]:
    """Coordinates a scenario moves (x, y for track-xy; the stepped one for a step)."""
    if scenario == "track-xy":
        return [0, 1]
    return [COORDINATES.index(scenario[len("step-") :])]


def _unit(coords: list[int]) -> tuple[str, float]:
    return ("mm", 1e3) if coords[0] < 3 else ("mrad", 1e3)


def simulations_stage(ctx: StageContext, section: Section) -> None:
    """RNAC vs PD vs CTC vs RNAC-frozen on the scenarios, with a model mismatch."""
    from cdpr_sym.control import linear_gains
    from cdpr_sym.report.simulations import RunSpec, run_all
    from cdpr_sym.robust import check_design
    from cdpr_sym.sim.scenarios import make_scenario

    spec, st = ctx.spec, ctx.settings
    home_ok = ctx.shared.get("home_feasible")
    if home_ok is None:
        from cdpr_sym.tension.solver import TensionSolver

        res = TensionSolver(ctx.model).solve(spec.home)
        home_ok = (res.status_name(0) == "optimal", res.reason(0))
    if not home_ok[0]:
        raise StageFailure(
            "not run: every experiment starts at rest at home, and the home pose is not "
            f"wrench-feasible ({home_ok[1]})"
        )
    gains = _design_gains()
    design = check_design(
        gains.k1, gains.k2, gains.kappa, gains.rho2, gains.Q, lmi=False, rho_min=False
    )
    if not design.holds:
        raise StageFailure("the controller design is rejected: " + "; ".join(design.reasons))
    gains = dataclasses.replace(gains, Q=design.Q)
    kp, kd = linear_gains(gains, design.P)
    defaults = {s: make_scenario(s, spec.home).duration for s in st.scenarios}
    runs = [
        RunSpec(c, s, st.duration(s, defaults[s])) for s in st.scenarios for c in st.controllers
    ]
    workers = max(1, min(st.processes or os.cpu_count() or 1, len(runs)))
    start = time.perf_counter()
    records = run_all(
        spec,
        runs,
        P=design.P,
        gains=gains,
        dt=st.dt,
        mismatch=st.mismatch,
        loop=st.loop,
        processes=workers,
        progress=lambda done, total: ctx.progress(done / total),
    )
    wall = time.perf_counter() - start
    simulated = sum(r.duration for r in runs)
    section.blocks.append(
        Paragraph(
            f"Closed loop as `cdpr-sym simulate {spec.name} --controller C --scenario S "
            f"--mismatch {st.mismatch:g} --loop {st.loop}`: the plant is the true robot (RK4 "
            f"at dt = {1e3 * st.dt:g} ms), the controllers use a wrong model, **mismatch D = "
            f"{st.mismatch:g}**: mass and inertia x {1 + st.mismatch:g}, centre of mass moved by "
            f"{st.mismatch:g} x the platform size, so that the comparison shows what each "
            "controller does about model error. Tensions are solved within [fmin, fmax] at "
            "every step (a saturated step applies the closest feasible tensions). RNAC: the "
            f"paper's design (k1 = {gains.k1:g}, k2 = {gains.k2:g}, kappa = {gains.kappa:g}, "
            f"rho^2 = {gains.rho2:g}, eta = {gains.eta1:g}, {gains.neurons} neurons) through "
            "the wrong model; RNAC-frozen: the same with its learning rates 0; PD: joint-space "
            "PD with gravity compensation from the wrong model; CTC: computed torque with the "
            "exact model (what perfect model knowledge gives). PD and CTC use the RNAC's fixed "
            f"linear feedback, k_p = {kp:.4g}, k_d = {kd:.4g} (see cdpr_sym.control). Steps of "
            "0.05 m or 0.05 rad from home (the paper's Figs 8-11), track-xy: a figure eight in "
            "x-y (Figs 6-7)."
        )
    )
    durations = ", ".join(f"{s} {st.duration(s, defaults[s]):g} s" for s in st.scenarios)
    loops = sorted({r.loop for r in records if r.loop is not None})
    loop_text = {"c": "the loop as generated, compiled C", "python": "the Python loop"}
    section.blocks.append(
        Paragraph(
            f"{len(runs)} runs ({durations}; {simulated:g} s simulated"
            + (", shortened by --quick" if st.quick else "")
            + f") with {' and '.join(loop_text.get(x, x) for x in loops) or 'no loop'}, on "
            f"{workers} worker process(es), in {wall:.1f} s."
        )
    )
    fallbacks = [r for r in records if r.fallback is not None]
    if fallbacks:
        section.blocks.append(
            BulletList(
                [
                    f"{r.run.controller} on {r.run.scenario}: the Python loop stood in "
                    f"({r.fallback})"
                    for r in fallbacks
                ]
            )
        )
    good = [r for r in records if r.error is None]
    by = {(r.run.scenario, r.run.controller): r for r in good}
    # The comparison tables: RMS and final error of the moved coordinate(s).
    names = list(st.controllers)
    for key, caption, position in (
        (
            "rms_error",
            "RMS tracking error of the moved coordinate(s) over the run (the x-y "
            "position error for track-xy):",
            False,
        ),
        (
            "final_error",
            "Error of the moved coordinate(s) at the end of the run (the steady "
            "state of a step; the x-y position error for track-xy):",
            False,
        ),
        (
            "rms_error",
            "RMS of the whole position error |(e_x, e_y, e_z)| over the run: the coordinates "
            "that should stay at home count too (a controller that tracks x and y but lets z "
            "drift is not better):",
            True,
        ),
    ):
        rows = []
        for s in st.scenarios:
            coords = POSITION if position else _moved(s)
            unit, scale = _unit(coords)
            row = [s, unit]
            for c in st.controllers:
                rec = by.get((s, c))
                if rec is None:
                    row.append("failed")
                    continue
                err = np.sqrt(np.sum(np.asarray(rec.summary[key])[coords] ** 2))
                row.append(num(scale * err, 3))
            rows.append(row)
        section.blocks.append(
            Table(
                ["scenario", "unit"] + names,
                rows,
                caption=caption,
                align="ll" + "r" * len(names),
            )
        )
    # Figures.
    steps = [s for s in st.scenarios if s.startswith("step-")]
    if steps:
        panels = []
        for s in steps:
            j = _moved(s)[0]
            runs_s = {c: (by[(s, c)].t, by[(s, c)].q[:, j]) for c in st.controllers if (s, c) in by}
            if not runs_s:
                continue
            ref = next(by[(s, c)] for c in st.controllers if (s, c) in by)
            panels.append(
                {
                    "scenario": s,
                    "coordinate": j,
                    "t": ref.t,
                    "reference": ref.q_ref[:, j],
                    "runs": runs_s,
                }
            )
        if panels:
            path = figures.steps_figure(
                ctx.folder / "steps.png",
                panels,
                f"{spec.name}: step responses, mismatch D = {st.mismatch:g}",
            )
            section.blocks.append(
                Figure(
                    path.name,
                    "Step responses of the stepped coordinate, desired (dashed) "
                    "and operated by each controller (as the paper's Figs 8-11).",
                )
            )
    if "track-xy" in st.scenarios:
        runs_t = {
            c: (by[("track-xy", c)].t, by[("track-xy", c)].q)
            for c in st.controllers
            if ("track-xy", c) in by
        }
        if runs_t:
            ref = next(by[("track-xy", c)] for c in st.controllers if ("track-xy", c) in by)
            path = figures.track_figure(
                ctx.folder / "track_xy.png",
                ref.t,
                ref.q_ref,
                runs_t,
                f"{spec.name}: track-xy, mismatch D = {st.mismatch:g}",
            )
            section.blocks.append(
                Figure(
                    path.name,
                    "track-xy: x(t) and y(t) desired (dashed) and operated (as the "
                    "paper's Figs 6-7), and the path in the x-y plane.",
                )
            )
        rnac = by.get(("track-xy", "rnac"))
        if rnac is not None:
            path = figures.tension_figure(
                ctx.folder / "tensions_rnac_track.png",
                rnac.t_f,
                rnac.tensions,
                spec.fmin,
                spec.fmax,
                f"{spec.name}: cable tensions of the RNAC on track-xy (closed loop)",
            )
            section.blocks.append(
                Figure(
                    path.name,
                    "Tensions applied in the closed loop by the RNAC on track-xy, "
                    "with the limits (as the paper's Fig 13).",
                )
            )
    # The detailed table.
    detail = []
    for r in records:
        s, c = r.run.scenario, r.run.controller
        if r.error is not None:
            detail.append([s, c, "failed", "-", "-", "-", "-", "-", "-", r.error])
            continue
        sm = r.summary
        coords = _moved(s)
        unit, scale = _unit(coords)
        rms = np.asarray(sm["rms_error"])
        mx = np.asarray(sm["max_error"])
        fin = np.asarray(sm["final_error"])
        others = [k for k in range(6) if k not in coords]
        trans = [k for k in others if k < 3]
        rot = [k for k in others if k >= 3]
        detail.append(
            [
                s,
                c,
                f"{num(scale * np.sqrt(np.sum(rms[coords] ** 2)), 3)} {unit}",
                f"{num(scale * np.max(mx[coords]), 3)} {unit}",
                f"{num(scale * np.max(fin[coords]), 3)} {unit}",
                num(1e3 * np.max(mx[trans]), 3) if trans else "-",
                num(1e3 * np.max(mx[rot]), 3) if rot else "-",
                f"{num(sm['tension_min'])} .. {num(sm['tension_max'])}",
                str(sm["saturated_steps"]),
                f"{sm['wall_seconds']:.2f} s (x{num(sm['realtime_factor'], 3)}, {r.loop})",
            ]
        )
    section.blocks.append(
        Details(
            "every run: errors, tensions, saturated steps, wall time",
            [
                Table(
                    [
                        "scenario",
                        "controller",
                        "RMS error",
                        "max error",
                        "final error",
                        "max other translation error [mm]",
                        "max other rotation error [mrad]",
                        "tensions [N]",
                        "saturated steps",
                        "wall (real-time factor, loop)",
                    ],
                    detail,
                    caption="Errors of the moved coordinate(s); 'other': the largest error of "
                    "the coordinates the scenario holds at home.",
                    align="llrrrrrrrl",
                )
            ],
        )
    )
    section.data = {
        "mismatch": st.mismatch,
        "dt": st.dt,
        "workers": workers,
        "wall_seconds": wall,
        "simulated_seconds": simulated,
        "runs": [
            {
                "controller": r.run.controller,
                "scenario": r.run.scenario,
                "duration": r.run.duration,
                "error": r.error,
                "loop": r.loop,
                "fallback": r.fallback,
                "summary": r.summary,
            }
            for r in records
        ],
    }
    lead = "track-xy" if "track-xy" in st.scenarios else st.scenarios[0]
    coords = POSITION if lead == "track-xy" else _moved(lead)
    unit, scale = _unit(coords)
    parts = []
    for c in st.controllers:
        rec = by.get((lead, c))
        if rec is not None:
            rms = np.sqrt(np.sum(np.asarray(rec.summary["rms_error"])[coords] ** 2))
            parts.append(f"{c} {num(scale * rms, 3)}")
    section.summary = (
        f"{len(runs)} runs, mismatch {st.mismatch:g}; RMS "
        + ("position error |e_xyz|" if lead == "track-xy" else "error")
        + f" on {lead} [{unit}]: "
        + ", ".join(parts)
    )
    failed = [r for r in records if r.error is not None]
    if failed:
        raise StageFailure(
            f"{len(failed)} of {len(runs)} runs failed: "
            + "; ".join(f"{r.run.controller} on {r.run.scenario}: {r.error}" for r in failed[:3])
        )


# -- 9. versions ---------------------------------------------------------------------------

#: (shown name, distribution names to try, module to import as a fallback)
PACKAGES = (
    ("cdpr-sym", ("cdpr-sym",), "cdpr_sym"),
    ("casadi", ("casadi",), "casadi"),
    ("cvxpy", ("cvxpy", "cvxpy-base"), "cvxpy"),
    ("Clarabel", ("clarabel",), "clarabel"),
    ("Pinocchio", ("pin", "pinocchio"), "pinocchio"),
    ("MuJoCo", ("mujoco",), "mujoco"),
    ("numpy", ("numpy",), "numpy"),
    ("scipy", ("scipy",), "scipy"),
    ("sympy", ("sympy",), "sympy"),
    ("matplotlib", ("matplotlib",), "matplotlib"),
)


def package_version(distributions: tuple[str, ...], module: str) -> str | None:
    """The installed version of a package (its distribution metadata, else its module's
    ``__version__``), or None when it is not installed."""
    from importlib import metadata

    for dist in distributions:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            continue
    mod = sys.modules.get(module)
    return None if mod is None else getattr(mod, "__version__", None)


def versions_stage(ctx: StageContext, section: Section) -> None:
    """The versions of Python, the solvers and engines the report used."""
    rows = [["Python", platform.python_version()]]
    found = {}
    for name, dists, module in PACKAGES:
        version = package_version(dists, module)
        found[name] = version
        rows.append([name, version or "not installed"])
    compiler = ctx.shared.get("compiler")
    rows.append(["C compiler", compiler or "-"])
    rows.append(["platform", f"{platform.platform()}, {os.cpu_count()} cores"])
    section.blocks.append(Table(["software", "version"], rows))
    section.data = {"python": platform.python_version(), "packages": found, "compiler": compiler}
    key = ("casadi", "cvxpy", "Clarabel", "Pinocchio", "MuJoCo")
    section.summary = ", ".join(f"{k} {found[k] or 'not installed'}" for k in key)


STAGES: tuple[Stage, ...] = (
    Stage("robot", "Robot", robot_stage),
    Stage("verify", "Verification of the model", verify_stage),
    Stage("codegen", "Generated C code", codegen_stage),
    Stage("workspace", "Workspace", workspace_stage),
    Stage("tension", "Tension distribution along track-xy", tension_stage),
    Stage("hinf", "H-infinity check of the controller design", hinf_stage),
    Stage("paper-audit", "Audit of the paper's design", paper_audit_stage),
    Stage("simulations", "Closed loop: RNAC, PD, CTC, RNAC-frozen", simulations_stage),
    Stage("versions", "Versions", versions_stage),
)
