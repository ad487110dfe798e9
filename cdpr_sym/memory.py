"""Size guards: refuse, before allocating, a computation that would not fit in memory.

A workspace grid, a trajectory or a simulation is sized by its inputs (grid points, samples,
steps). :func:`check_memory` compares an estimate of the memory it needs with
:data:`MEMORY_FRACTION` of this machine's memory (the physical memory, or the cgroup limit of
a container when lower) and raises :class:`~cdpr_sym.errors.InputError` with both numbers
when the estimate is larger, so that the user gets a one-line "no" at once instead of a
MemoryError (or the kernel's OOM killer) after minutes.
"""

from __future__ import annotations

import os
from pathlib import Path

from cdpr_sym.errors import InputError

#: Fraction of the machine's memory one computation may use.
MEMORY_FRACTION = 0.5


def machine_memory() -> int | None:
    """This machine's memory in bytes: the physical memory, or the cgroup (container) limit
    when it is lower; None when neither can be read."""
    total = None
    try:
        total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):
        pass
    for name in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = Path(name).read_text().strip()
        except OSError:
            continue
        if text.isdigit():
            limit = int(text)
            if limit > 0 and (total is None or limit < total):
                total = limit
        break
    return total


def format_bytes(n: float) -> str:
    """``n`` bytes as ``1.5 GB``, ``320 MB`` (powers of 1000)."""
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} bytes"


def check_memory(nbytes: float, what: str, fraction: float = MEMORY_FRACTION) -> None:
    """Refuse a computation whose estimated memory exceeds ``fraction`` of the machine's.

    Parameters
    ----------
    nbytes : float
        The estimate [bytes] (a float, so that a product of huge sizes cannot overflow).
    what : str
        What is being sized, for the message (``"the workspace grid of 1e+20 poses"``).
    fraction : float
        The allowed fraction of :func:`machine_memory`.

    Raises
    ------
    InputError
        With the estimate and the limit.
    """
    total = machine_memory()
    if total is None:
        return
    limit = fraction * total
    if nbytes > limit:
        raise InputError(
            f"{what} needs about {format_bytes(nbytes)} of memory, more than "
            f"{100 * fraction:g} % of this machine's {format_bytes(total)} "
            f"({format_bytes(limit)}): make it smaller"
        )
