"""Process pools that are safe to start from a process running threads.

A pool started with ``fork`` copies the parent's memory but only its calling thread: a lock
held at that moment by another thread (a solver's thread pool, OpenBLAS, an I/O thread) stays
locked forever in the child, which then hangs (seen once in `cdpr-sym report`: a forked
simulation worker waiting on a futex after the H-infinity stage had run Clarabel). The
``forkserver`` method forks workers from a fresh single-threaded server process instead, with
the modules the workers need imported there once (``preload``); ``spawn`` where forkserver is
unavailable.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Sequence
from typing import Any

__all__ = ["pool_context"]


def pool_context(preload: Sequence[str] = ()) -> Any:
    """A multiprocessing context for worker pools (``forkserver``, else ``spawn``).

    Parameters
    ----------
    preload : sequence of str
        Modules the forkserver imports once, before it forks workers (their import cost is
        then paid once, not per worker).
    """
    methods = multiprocessing.get_all_start_methods()
    if "forkserver" in methods:
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(list(preload))
        return ctx
    return multiprocessing.get_context("spawn")
