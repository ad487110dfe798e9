"""``simulate`` runs with the compiled C loop, the loop built once per worker process.

:func:`cdpr_sym.sim.closed_loop.simulate` builds the models, the control law and the C source
at every call (about 50 ms for a loop that runs 10 s of simulated time in about 45 ms). A
study's runs mostly share all of that and differ by their seed, noise and scenario, which are
inputs of the compiled function. So this module keeps the :class:`CompiledLoop` of each
(robot, controller, design, mismatch, model, RBF input, winch) in the worker's cache and runs
it with the run's initial weights (the seed's), noise and references. It repeats the steps of
``simulate(loop="c")`` exactly; ``tests/test_sweep_tasks.py`` checks that both give the same
numbers.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from cdpr_sym.errors import InputError
from cdpr_sym.robot import RobotSpec

__all__ = ["simulate_compiled"]


def _hashable(value: Any) -> Any:
    if isinstance(value, dict):
        return tuple((k, _hashable(v)) for k, v in sorted(value.items()))
    if isinstance(value, (np.ndarray, list, tuple)):
        return tuple(float(v) for v in np.ravel(value))
    return value


def _build(spec: RobotSpec, opts: dict, gains: Any, P: np.ndarray, cached: Callable) -> Any:
    from cdpr_sym.control import build_law
    from cdpr_sym.model import CdprModel
    from cdpr_sym.sim.closed_loop import nominal_spec
    from cdpr_sym.sim.compiled import CompiledLoop
    from cdpr_sym.sim.plant import Plant

    exact = cached(("model", spec.digest()), lambda: CdprModel(spec))
    mismatch = opts["mismatch"]
    nominal = CdprModel(nominal_spec(spec, mismatch)) if mismatch else exact
    law = build_law(
        opts["controller"],
        nominal,
        exact,
        gains,
        P,
        model=opts["model"],
        rbf_input=opts["rbf_input"],
        seed=0,
    )
    plant_step = Plant(exact, winch=opts["winch"]).step_function
    return CompiledLoop(spec, law, plant_step)


def simulate_compiled(
    spec: RobotSpec, opts: dict, gains: Any, P: np.ndarray, scenario: Any, cached: Callable
) -> Any:
    """One closed-loop run with the C loop; returns a :class:`SimulationResult`.

    Parameters
    ----------
    spec : RobotSpec
        The true robot.
    opts : dict
        The run's ``simulate`` options (controller, duration, dt, mismatch, winch, noise, seed,
        model, rbf_input).
    gains : RNACGains
        The design.
    P : numpy.ndarray
        The solution of eq (60) for the design.
    scenario : Scenario
        The reference.
    cached : callable
        ``cached(key, build)``: the worker's cache.
    """
    from cdpr_sym.sim.closed_loop import SimulationResult, measurement_noise

    dt = opts["dt"]
    duration = scenario.duration if opts["duration"] is None else opts["duration"]
    steps = int(round(duration / dt))
    if steps < 1:
        raise InputError(f"duration {duration} s is shorter than one period dt = {dt} s")
    key = (
        "loop-c",
        spec.digest(),
        opts["controller"],
        _hashable(dataclasses.asdict(gains)),
        tuple(np.ravel(P)),
        opts["mismatch"],
        opts["model"],
        opts["rbf_input"],
        opts["winch"],
    )
    base = cached(key, lambda: _build(spec, opts, gains, P, cached))
    seed = opts["seed"]
    loop = copy.copy(base)
    if base.law.rnac is not None:
        offset = None
        if opts["rbf_input"] == "state":
            offset = np.stack([spec.home, np.zeros(6)], axis=1)
        theta0 = base.law.rnac.initial_theta(offset, seed)
        loop.law = dataclasses.replace(base.law, theta0=theta0)
    noise_q = measurement_noise(steps, opts["noise"], seed)
    start = time.perf_counter()
    refs = np.hstack(scenario.sample(np.arange(steps + 1) * dt))
    x0 = np.hstack([spec.home, np.zeros(6)])
    x_log, f_log, sat_log, w_log, _ = loop.run(x0, refs[:steps], noise_q, dt)
    wall = time.perf_counter() - start
    neurons = gains.neurons
    return SimulationResult(
        robot=spec.name,
        controller=opts["controller"],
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
        options={"mismatch": opts["mismatch"], "noise": opts["noise"], "seed": seed, "loop": "c"},
    )
