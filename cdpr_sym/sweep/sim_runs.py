"""``simulate`` runs of a study: the true robot perturbed, the controller's model not.

In a study, the robot parameters (``mass_scale``, ``anchor_offset``, ...) perturb the *true*
robot, the plant; the controller keeps the study's base robot as its model, with ``mismatch``
on top as ``cdpr-sym simulate --mismatch`` does. So a draw of the mass is a model error the
controller must live with (``ctc-exact``, the oracle, gets the true model as always).
:func:`cdpr_sym.sim.closed_loop.simulate` takes a single robot for both, and builds the
models, the control law and (for the C loop) the C source at every call, which costs more than
a 10 s run of the C loop. So this module builds those once per worker process (the cache of
:mod:`cdpr_sym.sweep.tasks`) and repeats the steps of ``simulate``'s two loops on them; with an
unperturbed robot it gives ``simulate``'s numbers exactly (``tests/test_sweep_tasks.py``).
The seed, the noise, the scenario and the duration are inputs: the same law and the same
compiled loop serve every run that differs only by them.
"""

from __future__ import annotations

import copy
import dataclasses
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from cdpr_sym.errors import InputError
from cdpr_sym.robot import RobotSpec

__all__ = ["simulate_run"]


def _hashable(value: Any) -> Any:
    if isinstance(value, dict):
        return tuple((k, _hashable(v)) for k, v in sorted(value.items()))
    if isinstance(value, (np.ndarray, list, tuple)):
        return tuple(float(v) for v in np.ravel(value))
    return value


def _law(plant: RobotSpec, base: RobotSpec, opts: dict, gains: Any, P: np.ndarray, cached):
    """(key, exact model, law with the weights of seed 0, plant step) from the cache."""
    from cdpr_sym.control import LawOptions, build_law
    from cdpr_sym.model import CdprModel
    from cdpr_sym.sim.closed_loop import nominal_spec
    from cdpr_sym.sim.plant import Plant

    exact = cached(("model", plant.digest()), lambda: CdprModel(plant))
    nominal_robot = nominal_spec(base, opts["mismatch"])
    nominal = cached(("model", nominal_robot.digest()), lambda: CdprModel(nominal_robot))
    key = (
        plant.digest(),
        nominal_robot.digest(),
        opts["controller"],
        _hashable(dataclasses.asdict(gains)),
        _hashable(P),
        opts["model"],
        opts["rbf_input"],
        _hashable(LawOptions.from_mapping(opts).as_dict()),
    )
    law = cached(
        ("law", *key),
        lambda: build_law(
            opts["controller"],
            nominal,
            exact,
            gains,
            P,
            model=opts["model"],
            rbf_input=opts["rbf_input"],
            seed=0,
            options=LawOptions.from_mapping(opts),
        ),
    )
    step = cached(
        ("plant", plant.digest(), opts["winch"]),
        lambda: Plant(exact, winch=opts["winch"]).step_function,
    )
    return key, exact, law, step


def _seeded(law: Any, home: np.ndarray, rbf_input: str, seed: int) -> Any:
    """The law with the initial weights of ``seed`` (the Function does not depend on it)."""
    if law.rnac is None:
        return law
    return dataclasses.replace(law, theta0=law.initial_theta(seed))


def simulate_run(
    plant: RobotSpec,
    base: RobotSpec,
    opts: dict,
    gains: Any,
    P: np.ndarray,
    scenario: Any,
    cached: Callable,
) -> Any:
    """One closed-loop run; returns a :class:`cdpr_sym.sim.closed_loop.SimulationResult`.

    Parameters
    ----------
    plant : RobotSpec
        The true robot (the run's perturbed robot).
    base : RobotSpec
        The study's robot: the controller's model, with ``opts["mismatch"]`` applied.
    opts : dict
        The run's ``simulate`` options (controller, duration, dt, mismatch, winch, noise, seed,
        model, rbf_input, loop).
    gains : RNACGains
        The design.
    P : numpy.ndarray
        The solution of eq (60) for the design.
    scenario : Scenario
        The reference.
    cached : callable
        ``cached(key, build)``: the worker's cache.
    """
    from cdpr_sym.sim.closed_loop import measurement_noise

    dt = opts["dt"]
    duration = scenario.duration if opts["duration"] is None else opts["duration"]
    steps = int(round(duration / dt))
    if steps < 1:
        raise InputError(f"duration {duration} s is shorter than one period dt = {dt} s")
    key, exact, law, step = _law(plant, base, opts, gains, P, cached)
    law = _seeded(law, base.home, opts["rbf_input"], opts["seed"])
    noise_q = measurement_noise(steps, opts["noise"], opts["seed"])
    if opts["loop"] == "c":
        from cdpr_sym.sim.compiled import CompiledLoop

        base_loop = cached(("loop-c", *key, opts["winch"]), lambda: CompiledLoop(plant, law, step))
        loop = copy.copy(base_loop)
        loop.law = law
        return _run_c(plant, opts, scenario, loop, steps, dt, noise_q, law.neurons)
    from cdpr_sym.sim.tension_stage import TensionStage

    tension = cached(
        ("tension-stage", plant.digest(), threading.get_ident()),
        lambda: TensionStage(plant, "auto", exact),
    )
    return _run_python(plant, opts, scenario, law, step, tension, steps, dt, noise_q, gains)


def _result(plant, opts, scenario, dt, steps, q_ref, q, f_log, sat_log, w_log, wall):
    from cdpr_sym.sim.closed_loop import SimulationResult

    return SimulationResult(
        robot=plant.name,
        controller=opts["controller"],
        scenario=scenario.name,
        dt=dt,
        t=np.arange(steps + 1) * dt,
        q_ref=q_ref,
        q=q,
        tensions=f_log,
        saturated=sat_log,
        fmin=plant.fmin,
        fmax=plant.fmax,
        weights=w_log,
        wall_seconds=wall,
        options={k: opts[k] for k in ("mismatch", "winch", "noise", "seed", "loop")},
    )


def _run_c(plant, opts, scenario, loop, steps, dt, noise_q, neurons):
    """The steps of ``simulate(loop="c")``."""
    start = time.perf_counter()
    refs = np.hstack(scenario.sample(np.arange(steps + 1) * dt))
    x0 = np.hstack([plant.home, np.zeros(6)])
    x_log, f_log, sat_log, w_log, _ = loop.run(x0, refs[:steps], noise_q, dt)
    wall = time.perf_counter() - start
    weights = None if w_log is None else w_log.reshape(steps, 6, neurons)
    return _result(
        plant,
        opts,
        scenario,
        dt,
        steps,
        refs[:, :6].copy(),
        x_log[:, :6].copy(),
        f_log,
        sat_log,
        weights,
        wall,
    )


def _run_python(plant, opts, scenario, law, step, tension, steps, dt, noise_q, gains):
    """The steps of ``simulate(loop="python")``."""
    from cdpr_sym.sim.buffered import BufferedFunction

    ctrl = BufferedFunction(law.function)
    plant_fn = BufferedFunction(step)
    m = plant.num_cables
    t_log = np.arange(steps + 1) * dt
    q_log = np.empty((steps + 1, 6))
    f_log = np.empty((steps, m))
    sat_log = np.zeros(steps, dtype=bool)
    w_log = np.empty((steps, 6, law.neurons)) if law.rnac is not None else None
    n_weights = 6 * law.neurons
    c_q, c_qd, c_ref, c_refd, c_refdd, c_theta, c_dt = ctrl.inputs
    c_wrench, c_w, c_theta_next = ctrl.outputs
    p_x, p_f, p_dt = plant_fn.inputs
    (p_next,) = plant_fn.outputs
    c_theta[:, 0] = law.theta0
    c_dt[...] = dt
    p_dt[...] = dt
    x = np.hstack([plant.home, np.zeros(6)])
    start = time.perf_counter()
    ref_log, refd_log, refdd_log = scenario.sample(t_log)
    for k in range(steps):
        q_log[k] = x[:6]
        c_q[:, 0] = x[:6] + noise_q[k]
        c_qd[:, 0] = x[6:]
        c_ref[:, 0], c_refd[:, 0], c_refdd[:, 0] = ref_log[k], refd_log[k], refdd_log[k]
        ctrl()
        c_theta[...] = c_theta_next
        f, saturated = tension(c_w, c_wrench)
        f_log[k], sat_log[k] = f, saturated
        if w_log is not None:
            w_log[k] = c_theta[:n_weights, 0].reshape(6, -1)
        p_x[:, 0] = x
        p_f[:, 0] = f
        plant_fn()
        x = p_next[:, 0].copy()
        if not np.all(np.isfinite(x)):
            raise FloatingPointError(f"the simulated state diverged at t = {(k + 1) * dt:.3f} s")
    wall = time.perf_counter() - start
    q_log[steps] = x[:6]
    return _result(plant, opts, scenario, dt, steps, ref_log, q_log, f_log, sat_log, w_log, wall)
