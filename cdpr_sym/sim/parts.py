"""What a closed-loop run is built from, through an optional cache.

:func:`cdpr_sym.sim.closed_loop.simulate` builds the true and the nominal models, the control
law, the plant's step and, for the C loop, the compiled loop: more work than a 10 s run of the
C loop. A caller that runs many simulations (a sweep worker) passes its cache,
``cached(key, build)``, and each part is built once per key; the seed, the noise, the scenario
and the duration are not in any key (the law is built with the weights of seed 0 and given the
run's initial weights by :func:`seeded`).
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from cdpr_sym.robot import RobotSpec

__all__ = ["Cache", "Parts", "build_parts", "no_cache", "seeded"]

Cache = Callable[[tuple, Callable[[], Any]], Any]


def no_cache(_key: tuple, build: Callable[[], Any]) -> Any:
    """The cache that keeps nothing."""
    return build()


def _hashable(value: Any) -> Any:
    if isinstance(value, dict):
        return tuple((k, _hashable(v)) for k, v in sorted(value.items()))
    if isinstance(value, (np.ndarray, list, tuple)):
        return tuple(float(v) for v in np.ravel(value))
    return value


@dataclasses.dataclass
class Parts:
    """The built parts of one run.

    Attributes
    ----------
    exact : CdprModel
        The plant's model.
    law : ControlLaw
        The control law with the initial weights of the run's seed.
    plant : Plant
        The plant (its ``step_function`` and state size).
    key : tuple
        The key of the (law, plant) pair, for the compiled loop.
    """

    exact: Any
    law: Any
    plant: Any
    key: tuple


def build_parts(
    plant_spec: RobotSpec,
    nominal_spec: RobotSpec,
    controller: str,
    gains: Any,
    P: np.ndarray,
    *,
    model: str,
    rbf_input: str,
    seed: int,
    winch: bool,
    cables: str,
    dt: float,
    cache: Cache = no_cache,
    exact_model: Any = None,
    law_options: Any = None,
) -> Parts:
    """Build (or take from ``cache``) the parts of a run (parameters as in ``simulate``)."""
    from cdpr_sym.control import LawOptions, build_law
    from cdpr_sym.model import CdprModel
    from cdpr_sym.sim.plant import Plant

    plant_digest = plant_spec.digest()
    if exact_model is not None and exact_model.spec.digest() == plant_digest:
        exact = exact_model
    else:
        exact = cache(("model", plant_digest), lambda: CdprModel(plant_spec))
    nominal_digest = nominal_spec.digest()
    nominal = (
        exact
        if nominal_digest == plant_digest
        else cache(("model", nominal_digest), lambda: CdprModel(nominal_spec))
    )
    law_key = (
        plant_digest,
        nominal_digest,
        controller,
        _hashable(dataclasses.asdict(gains)),
        _hashable(P),
        model,
        rbf_input,
        _hashable((law_options or LawOptions()).as_dict()),
    )
    law = cache(
        ("law", *law_key),
        lambda: build_law(
            controller,
            nominal,
            exact,
            gains,
            P,
            model=model,
            rbf_input=rbf_input,
            seed=0,
            options=law_options,
        ),
    )
    plant_key = (plant_digest, bool(winch), cables, float(dt) if cables == "elastic" else None)
    plant = cache(("plant", *plant_key), lambda: Plant(exact, winch=winch, cables=cables, dt=dt))
    law = seeded(law, seed)
    return Parts(exact=exact, law=law, plant=plant, key=(*law_key, *plant_key))


def seeded(law: Any, seed: int) -> Any:
    """The law with the initial weights of ``seed`` (its Function does not depend on them;
    the sensing state of theta is kept: :meth:`ControlLaw.initial_theta`)."""
    if law.rnac is None:
        return law
    return dataclasses.replace(law, theta0=law.initial_theta(seed))


def tension_stage(spec: RobotSpec, backend: str, exact: Any, cache: Cache = no_cache) -> Any:
    """The run's :class:`~cdpr_sym.sim.tension_stage.TensionStage` (one per thread: it holds
    work buffers)."""
    from cdpr_sym.sim.tension_stage import TensionStage

    return cache(
        ("tension-stage", spec.digest(), backend, threading.get_ident()),
        lambda: TensionStage(spec, backend, exact),
    )


def compiled_loop(spec: RobotSpec, parts: Parts, cache: Cache = no_cache) -> Any:
    """The run's :class:`~cdpr_sym.sim.compiled.CompiledLoop` with the run's initial weights
    (the compiled library does not depend on them)."""
    import copy

    from cdpr_sym.sim.compiled import CompiledLoop

    base = cache(
        ("loop-c", spec.digest(), *parts.key),
        lambda: CompiledLoop(spec, parts.law, parts.plant),
    )
    loop = copy.copy(base)
    loop.law = parts.law
    return loop
