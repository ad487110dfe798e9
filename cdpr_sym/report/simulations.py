"""The closed-loop experiments of the report, run in parallel worker processes.

Each run is one call of :func:`cdpr_sym.sim.closed_loop.simulate` (controller, scenario,
duration, mismatch). The workers return a compact :class:`RunRecord`: the full-resolution
summary (errors computed on every sample) and the signals thinned to at most
:data:`PLOT_POINTS` samples for the figures, so that 28 runs of 20 000 steps do not travel
between processes in full.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cdpr_sym.robot import RobotSpec

#: Samples kept per run for the figures.
PLOT_POINTS = 2000


@dataclass(frozen=True)
class RunSpec:
    """One simulation to run."""

    controller: str
    scenario: str
    duration: float


@dataclass
class RunRecord:
    """What one simulation gave (or the error that stopped it).

    Attributes
    ----------
    run : RunSpec
        The run.
    summary : dict or None
        :meth:`SimulationResult.summary` (None when the run failed).
    t, q_ref, q : numpy.ndarray or None
        Thinned samples, (K,), (K, 6), (K, 6).
    t_f, tensions : numpy.ndarray or None
        Thinned applied tensions, (K',), (K', m).
    error : str or None
        ``Type: message`` of the exception that stopped the run.
    loop : str or None
        The loop that ran (``c`` or ``python``).
    fallback : str or None
        Why the requested loop was not used (its error), when the Python loop stood in.
    seconds : float
        Wall time of the run, in its worker.
    """

    run: RunSpec
    summary: dict[str, Any] | None = None
    t: np.ndarray | None = None
    q_ref: np.ndarray | None = None
    q: np.ndarray | None = None
    t_f: np.ndarray | None = None
    tensions: np.ndarray | None = None
    error: str | None = None
    loop: str | None = None
    fallback: str | None = None
    seconds: float = 0.0


# The worker's inputs, set once per process (by fork, or by the pool initializer).
_JOB: dict[str, Any] = {}


def _init(
    spec: RobotSpec, P: np.ndarray, gains: Any, dt: float, mismatch: float, loop: str
) -> None:
    _JOB.update(spec=spec, P=P, gains=gains, dt=dt, mismatch=mismatch, loop=loop)


def _thin(n: int) -> slice:
    return slice(None, None, max(1, int(np.ceil(n / PLOT_POINTS))))


def run_one(run: RunSpec) -> RunRecord:
    """Simulate one run with the process's job (see :func:`run_all`).

    With ``loop="c"`` a run whose compiled loop cannot be built or run is retried with the
    Python loop; :attr:`RunRecord.loop` says which loop gave the result and
    :attr:`RunRecord.fallback` why the first one did not.
    """
    from cdpr_sym.sim.closed_loop import simulate
    from cdpr_sym.sim.scenarios import make_scenario

    start = time.perf_counter()
    spec = _JOB["spec"]
    loops = [_JOB["loop"]] + (["python"] if _JOB["loop"] != "python" else [])
    fallback = None
    for loop in loops:
        try:
            result = simulate(
                spec,
                run.controller,
                make_scenario(run.scenario, spec.home),
                P=_JOB["P"],
                gains=_JOB["gains"],
                duration=run.duration,
                dt=_JOB["dt"],
                mismatch=_JOB["mismatch"],
                loop=loop,
            )
            break
        except Exception as exc:  # noqa: BLE001 - one failed run must not stop the others
            error = f"{type(exc).__name__}: {exc}"
            if loop == loops[-1]:
                return RunRecord(
                    run, error=error, fallback=fallback, seconds=time.perf_counter() - start
                )
            fallback = f"{loop} loop: {error}"
    s = _thin(result.t.size)
    sf = _thin(result.tensions.shape[0])
    return RunRecord(
        run,
        summary=result.summary(),
        t=result.t[s].copy(),
        q_ref=result.q_ref[s].copy(),
        q=result.q[s].copy(),
        t_f=result.t[:-1][sf].copy(),
        tensions=result.tensions[sf].copy(),
        loop=loop,
        fallback=fallback,
        seconds=time.perf_counter() - start,
    )


def run_all(
    spec: RobotSpec,
    runs: Sequence[RunSpec],
    *,
    P: np.ndarray,
    gains: Any,
    dt: float,
    mismatch: float,
    loop: str = "c",
    processes: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[RunRecord]:
    """Run the simulations, on ``processes`` worker processes (default one per core).

    ``loop`` is :func:`~cdpr_sym.sim.closed_loop.simulate`'s: ``c`` runs each run as one
    compiled C function (compiled once per control law and cached), ``python`` the Python loop.

    The longest runs are started first (better packing on few cores). Returns the records in
    the order of ``runs``; a run that raised has ``error`` set. ``progress(done, total)`` is
    called as runs finish.
    """
    workers = processes if processes is not None else (os.cpu_count() or 1)
    workers = max(1, min(workers, len(runs)))
    order = sorted(range(len(runs)), key=lambda i: -runs[i].duration)
    records: list[RunRecord | None] = [None] * len(runs)
    job = (spec, P, gains, dt, mismatch, loop)
    if workers == 1:
        _init(*job)
        for done, i in enumerate(order, 1):
            records[i] = run_one(runs[i])
            if progress is not None:
                progress(done, len(runs))
    else:
        from cdpr_sym.pools import pool_context

        # the server imports CasADi and the simulator once; each worker forks from it
        ctx = pool_context(
            preload=["cdpr_sym.report.simulations", "cdpr_sym.sim.closed_loop", "cdpr_sym.model"]
        )
        with ctx.Pool(workers, initializer=_init, initargs=job) as pool:
            ordered = [runs[i] for i in order]
            for done, record in enumerate(pool.imap_unordered(run_one, ordered), 1):
                records[runs.index(record.run)] = record
                if progress is not None:
                    progress(done, len(runs))
    assert all(r is not None for r in records)
    return [r for r in records if r is not None]
