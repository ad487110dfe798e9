"""Code generation: C sources, shared library, manifest, loader (``cdpr-sym codegen``).

``build(spec, DIR)`` writes into DIR the CasADi-generated C of a robot's model (``<name>.c``,
``<name>.h``), ``lib<name>.so`` compiled with the system C compiler, ``manifest.json`` and
``example.c``; ``load(DIR)`` opens the library again as numpy callables with batch evaluation
in C; ``compile_model(spec)`` is the same without an output folder, through the compile cache.

C symbols (dense outputs, column-major; ``<name>`` is the robot's name):

=============================  =============================================  ==================
symbol                         inputs                                         outputs
=============================  =============================================  ==================
``<name>_lengths``             q (6)                                          lengths (m)
``<name>_unit_vectors``        q (6)                                          S (m x 3)
``<name>_jacobian``            q (6)                                          J (m x 6)
``<name>_wrench_matrix``       q (6)                                          W (6 x m)
``<name>_mass_matrix``         q (6)                                          M (6 x 6)
``<name>_coriolis``            q (6), qd (6)                                  C (6 x 6)
``<name>_coriolis_qd``         q (6), qd (6)                                  C_qd (6)
``<name>_gravity``             q (6)                                          G (6)
``<name>_forward_dynamics``    q (6), qd (6), f (m), w_ext (6)                qdd (6)
``<name>_rbf``                 x (n), centres (n l), inv_widths (n l),        y (1), Phi (l),
                               weights (l)                                    A, B (n l x l)
``<name>_tension``             q, qd, qdd, w_ext (6)                          f (m), status (1),
                                                                              residual (1),
                                                                              active (m)
=============================  =============================================  ==================

``<name>_tension`` is the fast tension solver (:mod:`cdpr_sym.tension.symbolic`): the dual
active-set method for the midpoint objective with a fixed number of steps, status 0 optimal,
1 infeasible, 2 singular, -1 not converged (f is zero unless optimal: read status first; the
codes are described in :mod:`cdpr_sym.tension.symbolic`). It is generated only when asked
(``build(..., tension=True)``, ``cdpr-sym codegen --tension``): its unrolled steps are most
of the C code and took half to two thirds of the compile. (``cdpr-sym tension`` does not need
it: its C solver is a library of its own, :mod:`cdpr_sym.tension.csolver`.)

Every symbol ``f`` also has ``f_batch(n, arg, res)`` (n points in one call) and the library has
``<name>_robot_digest()``.

Adding a generated function (the hook)
--------------------------------------
The list above is ONE registry, :func:`cdpr_sym.codegen.registry.generated_functions`, a dict
``suffix -> casadi.Function``. A new generated function is one entry there, as the tension
solver's is (behind its option)::

    if tension:
        functions["tension"] = tension_function(model, name=f"{name}_tension")

where ``tension_function`` returns a ``casadi.Function`` (SX or MX) named ``<name>_tension``
with named inputs and dense outputs. The C sources, the header, the batch wrapper, the manifest,
the cache key, the loader (``lib.tension(...)``, ``lib.tension.batch(...)``) and the tests that
compare every compiled function with its CasADi original (tests/test_codegen.py, which needs a
random-input rule for any new input name) then include it with no other change.
"""

from __future__ import annotations

from cdpr_sym.ccache.cache import cache_root
from cdpr_sym.ccache.compiler import CompilerError

from .build import BuildResult, build, compile_model
from .loader import CompiledFunction, CompiledModel, load
from .registry import MODEL_FUNCTIONS, generated_functions

__all__ = [
    "BuildResult",
    "CompiledFunction",
    "CompiledModel",
    "CompilerError",
    "MODEL_FUNCTIONS",
    "build",
    "cache_root",
    "compile_model",
    "generated_functions",
    "load",
]
