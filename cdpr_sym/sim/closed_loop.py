"""The closed loop: controller -> wrench -> tensions within [fmin, fmax] -> plant (RK4).

One control period dt (default 1 ms, zero-order hold):

1. measure q (plus seeded Gaussian noise of standard deviation ``noise`` on q; q' exact);
2. the controller's commanded generalised force Q_cmd from the measured state;
3. the wrench the cables must supply, w_c = H^-T Q_cmd (DESIGN.md);
4. tensions with W f = w_c inside [fmin, fmax] (the tension module's solver); where none
   exist, the closest feasible tensions (least squares on W f - w_c within the bounds) and the
   step counts as saturated; tensions outside [fmin, fmax] are never applied;
5. one RK4 step of the true dynamics under those tensions.

A run that cannot go on is a "no" (:class:`~cdpr_sym.errors.NoSolution`, exit 3), with the
time and the reason: the state or the commanded wrench became non-finite (the simulation
diverged: e.g. a huge model mismatch or learning rate, or a pose at phi = +-pi/2 where P(q)
is singular), or the tension solver found no tensions at all.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cdpr_sym.control import CONTROLLERS, LawOptions, RNACGains, build_law
from cdpr_sym.errors import InputError, NoSolution
from cdpr_sym.model import CdprModel
from cdpr_sym.robot import RobotSpec
from cdpr_sym.sim.buffered import BufferedFunction
from cdpr_sym.sim.plant import Plant
from cdpr_sym.sim.scenarios import Scenario
from cdpr_sym.sim.tension_stage import TensionStage
from cdpr_sym.tension.problem import check_scale

__all__ = ["CONTROLLERS", "SimulationResult", "nominal_spec", "simulate"]

MISMATCH_DIRECTION = np.ones(3) / np.sqrt(3.0)


def nominal_spec(spec: RobotSpec, mismatch: float) -> RobotSpec:
    """The controller's model: mass and inertia scaled by 1 + D, CoM moved by D times the
    platform's size (the largest |b_i|) along (1, 1, 1)/sqrt(3)."""
    size = float(np.max(np.linalg.norm(spec.attachments, axis=1)))
    return spec.replace(
        mass=spec.mass * (1 + mismatch),
        inertia=spec.inertia * (1 + mismatch),
        com=spec.com + mismatch * size * MISMATCH_DIRECTION,
    )


@dataclass
class SimulationResult:
    """Logged signals and summary figures of one closed-loop run.

    Attributes
    ----------
    t : numpy.ndarray
        Times of the samples, shape (N + 1,), from 0 to the duration.
    q_ref, q : numpy.ndarray
        Desired and actual poses, shape (N + 1, 6).
    tensions : numpy.ndarray
        Applied tensions during each period, shape (N, m).
    saturated : numpy.ndarray
        Whether each period's wrench was outside the feasible set, shape (N,).
    weights : numpy.ndarray or None
        RBF weights after each period, shape (N, 6, l) (RNAC only).
    wall_seconds : float
        Wall time of the loop.
    """

    robot: str
    controller: str
    scenario: str
    dt: float
    t: np.ndarray
    q_ref: np.ndarray
    q: np.ndarray
    tensions: np.ndarray
    saturated: np.ndarray
    fmin: np.ndarray
    fmax: np.ndarray
    weights: np.ndarray | None = None
    wall_seconds: float = 0.0
    options: dict = field(default_factory=dict)

    @property
    def errors(self) -> np.ndarray:
        """q_m - q at every sample, shape (N + 1, 6)."""
        return self.q_ref - self.q

    def plot(self) -> dict:
        """The run's matplotlib Figures (no pyplot, the caller's backend untouched):
        ``tracking``, ``errors`` (all six coordinates, position [mm] and orientation [mrad]
        on two axes) and ``tensions`` (per cable, fmin and fmax marked); see
        :func:`cdpr_sym.sim.figures.result_figures`.

        >>> figs = result.plot()                      # doctest: +SKIP
        >>> figs["errors"].savefig("errors.png")      # doctest: +SKIP
        """
        from cdpr_sym.sim.figures import result_figures

        return result_figures(self)

    def summary(self) -> dict:
        """The figures of ``cdpr-sym simulate --json``."""
        err = self.errors
        duration = float(self.t[-1])
        steps = len(self.saturated)
        return {
            "robot": self.robot,
            "controller": self.controller,
            "scenario": self.scenario,
            "duration": duration,
            "dt": self.dt,
            "rms_error": np.sqrt(np.mean(err**2, axis=0)),
            "max_error": np.max(np.abs(err), axis=0),
            "final_error": np.abs(err[-1]),
            "tension_min": float(self.tensions.min()),
            "tension_max": float(self.tensions.max()),
            "saturated_steps": int(self.saturated.sum()),
            "steps": steps,
            "wall_seconds": self.wall_seconds,
            "realtime_factor": duration / self.wall_seconds if self.wall_seconds > 0 else None,
        }


def diverged(t: float, poses: np.ndarray, what: str) -> NoSolution:
    """The NoSolution of a run that diverged in the step from time t; ``poses`` (k, 6+) are
    the states so far (any row within 1e-3 of phi = +-pi/2 is named as the likely cause)."""
    reason = what
    phi = np.asarray(poses, dtype=float).reshape(-1, np.shape(poses)[-1])[:, 4]
    with np.errstate(invalid="ignore"):
        near = np.flatnonzero(np.abs(np.cos(phi)) <= 1e-3)
    if near.size:
        reason += (
            f" (the pose was within 1e-3 of phi = +-pi/2 at step {int(near[0])}, where the "
            "Euler-rate matrix P(q) is singular)"
        )
    return NoSolution(f"the simulation diverged at t = {t:.6g} s: {reason}")


def measurement_noise(steps: int, sigma: float, seed: int) -> np.ndarray:
    """The noise added to the measured q at each step, (steps, 6), Gaussian and seeded."""
    if sigma == 0:
        return np.zeros((steps, 6))
    return np.random.default_rng(seed + 1).normal(scale=sigma, size=(steps, 6))


def simulate(
    spec: RobotSpec,
    controller: str,
    scenario: Scenario,
    *,
    P: np.ndarray,
    gains: RNACGains | None = None,
    duration: float | None = None,
    dt: float = 1e-3,
    mismatch: float = 0.0,
    winch: bool = False,
    noise: float = 0.0,
    seed: int = 0,
    model: str = "nominal",
    rbf_input: str = "error",
    progress: Callable[[float], None] | None = None,
    exact_model: CdprModel | None = None,
    tension_backend: str = "auto",
    loop: str = "python",
    law_options: LawOptions | None = None,
) -> SimulationResult:
    """Run one closed-loop simulation.

    Parameters
    ----------
    spec : RobotSpec
        The true robot (the plant).
    controller : str
        One of :data:`cdpr_sym.control.CONTROLLERS`.
    scenario : Scenario
        The reference trajectory.
    P : numpy.ndarray
        Solution of eq (60) for the gains (see :func:`cdpr_sym.robust`).
    gains : RNACGains, optional
        Design values (default: the paper's).
    duration : float, optional
        Simulated time [s] (default: the scenario's).
    dt : float
        Control period and RK4 step [s].
    mismatch : float
        D: the controller's model has mass and inertia times 1 + D and a CoM moved by D times
        the platform's size.
    winch : bool
        Drum inertia and damping act in the plant (uncompensated).
    noise : float
        Standard deviation of the measurement noise on q.
    seed : int
        Seed of the noise and of the initial network weights.
    model : {"nominal", "none"}
        ``none`` drops the model from the RNAC (Q_cmd = M_nom u, M_nom constant diagonal).
    rbf_input : {"error", "state"}
        The network's input (eq 53: the error).
    progress : callable, optional
        Called with the fraction done, about a hundred times.
    exact_model : CdprModel, optional
        The true model if already built.
    tension_backend : {"auto", "c", "python"}
        The tension solver's implementation (see :class:`TensionStage`).
    loop : {"python", "c"}
        Run the loop in Python (casadi Function buffers + the C tension solver) or as one
        generated C function (:mod:`cdpr_sym.sim.compiled`, compiled once and cached).
    law_options : LawOptions, optional
        Gain preset, velocity source, delay and network options of the law
        (:class:`cdpr_sym.control.LawOptions`; default: the paper's gains, exact q', no delay).
    """
    check_scale(spec)  # limits double precision cannot resolve: refused (InputError)
    gains = gains or RNACGains()
    duration = scenario.duration if duration is None else duration
    steps = int(round(duration / dt))
    if steps < 1:
        raise InputError(f"duration {duration} s is shorter than one period dt = {dt} s")
    exact = exact_model or CdprModel(spec)
    nominal = CdprModel(nominal_spec(spec, mismatch)) if mismatch else exact
    law = build_law(
        controller, nominal, exact, gains, P, model=model, rbf_input=rbf_input, seed=seed,
        options=law_options,
    )  # fmt: skip
    plant_step = Plant(exact, winch=winch).step_function
    noise_q = measurement_noise(steps, noise, seed)
    options = {
        "mismatch": mismatch,
        "winch": winch,
        "noise": noise,
        "seed": seed,
        "model": model,
        "rbf_input": rbf_input,
        "loop": loop,
        **law.options.as_dict(),
    }
    if loop == "c":
        return _simulate_compiled(
            spec,
            controller,
            scenario,
            law,
            plant_step,
            steps,
            dt,
            noise_q,
            law.neurons,
            options,
            progress,
        )
    if loop != "python":
        raise ValueError(f"loop must be 'python' or 'c', got {loop!r}")
    ctrl = BufferedFunction(law.function)
    plant = BufferedFunction(plant_step)
    tension = TensionStage(spec, tension_backend, exact)

    m = spec.num_cables
    t_log = np.arange(steps + 1) * dt
    q_log = np.empty((steps + 1, 6))
    f_log = np.empty((steps, m))
    sat_log = np.zeros(steps, dtype=bool)
    w_log = np.empty((steps, 6, law.neurons)) if law.rnac is not None else None
    n_weights = 6 * law.neurons

    c_q, c_qd, c_ref, c_refd, c_refdd, c_theta, c_dt = ctrl.inputs
    c_wrench, c_w, c_theta_next = ctrl.outputs
    p_x, p_f, p_dt = plant.inputs
    (p_next,) = plant.outputs
    c_theta[:, 0] = law.theta0
    c_dt[...] = dt
    p_dt[...] = dt
    x = np.hstack([spec.home, np.zeros(6)])
    every = max(steps // 100, 1)
    start = time.perf_counter()
    ref_log, refd_log, refdd_log = scenario.sample(t_log)
    for k in range(steps):
        q_log[k] = x[:6]
        c_q[:, 0] = x[:6] + noise_q[k]
        c_qd[:, 0] = x[6:]
        c_ref[:, 0], c_refd[:, 0], c_refdd[:, 0] = ref_log[k], refd_log[k], refdd_log[k]
        ctrl()
        c_theta[...] = c_theta_next
        if not (np.all(np.isfinite(c_wrench)) and np.all(np.isfinite(c_w))):
            raise diverged(k * dt, q_log[: k + 1], "the commanded wrench w_c or W(q) is not finite")
        try:
            f, saturated = tension(c_w, c_wrench)
        except NoSolution as exc:
            raise NoSolution(f"the simulation stopped at t = {k * dt:.6g} s: {exc}") from None
        f_log[k], sat_log[k] = f, saturated
        if w_log is not None:
            w_log[k] = c_theta[:n_weights, 0].reshape(6, -1)
        p_x[:, 0] = x
        p_f[:, 0] = f
        plant()
        x = p_next[:, 0].copy()
        if not np.all(np.isfinite(x)):
            raise diverged(k * dt, q_log[: k + 1], "the next state is not finite")
        if progress is not None and k % every == 0:
            progress(k / steps)
    wall = time.perf_counter() - start
    q_log[steps] = x[:6]
    if progress is not None:
        progress(1.0)
    return SimulationResult(
        robot=spec.name,
        controller=controller,
        scenario=scenario.name,
        dt=dt,
        t=t_log,
        q_ref=ref_log,
        q=q_log,
        tensions=f_log,
        saturated=sat_log,
        fmin=spec.fmin,
        fmax=spec.fmax,
        weights=w_log,
        wall_seconds=wall,
        options=options,
    )


def _simulate_compiled(
    spec, controller, scenario, law, plant_step, steps, dt, noise_q, neurons, options, progress
) -> SimulationResult:
    """The same loop as :func:`simulate`, run by the generated C of :mod:`compiled`."""
    from cdpr_sym.sim.compiled import CompiledLoop

    loop = CompiledLoop(spec, law, plant_step)
    start = time.perf_counter()
    refs = np.hstack(scenario.sample(np.arange(steps + 1) * dt))
    x0 = np.hstack([spec.home, np.zeros(6)])
    x_log, f_log, sat_log, w_log, _ = loop.run(x0, refs[:steps], noise_q, dt)
    wall = time.perf_counter() - start
    if progress is not None:
        progress(1.0)
    options = dict(options, compile_seconds=loop.compile_seconds)
    return SimulationResult(
        robot=spec.name,
        controller=controller,
        scenario=scenario.name,
        dt=dt,
        t=np.arange(steps + 1) * dt,
        q_ref=refs[:, :6].copy(),
        q=x_log[:, :6].copy(),
        tensions=f_log,
        saturated=sat_log,
        fmin=spec.fmin,
        fmax=spec.fmax,
        weights=None if w_log is None else w_log.reshape(steps, 6, neurons),
        wall_seconds=wall,
        options=options,
    )
