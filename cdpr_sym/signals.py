"""Termination signals turned into an exception, so that cleanup code runs.

By default SIGTERM and SIGHUP end a Python process at once: no ``finally`` block runs, so a
temporary file or folder stays behind and child processes (the C compiler and its ``cc1``,
``as``, ``ld``; worker processes) keep running. :func:`handle_termination` installs a handler
that first terminates every descendant process and then raises :class:`Terminated` in the
main thread; the atomic writers (:mod:`cdpr_sym.atomic`) and the report's temporary folder
remove what they had started on the way out. SIGINT raises ``KeyboardInterrupt`` as usual,
after the descendants are terminated too (``subprocess`` kills only its direct child: the
compiler's own children would keep running).

Processes forked from the one that installed the handler (multiprocessing workers) do not
raise: they restore the default action and end as they would have.
"""

from __future__ import annotations

import contextlib
import os
import signal
import time
from collections.abc import Iterator

#: Signals handled by :func:`handle_termination`.
SIGNALS = tuple(s for s in (getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None)) if s)


class Terminated(BaseException):  # noqa: N818 - like KeyboardInterrupt, not an error
    """The process received a termination signal; ``exit_code`` is 128 + the signal number."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"terminated by {signal.Signals(signum).name}")
        self.signum = signum
        self.exit_code = 128 + signum


def descendants(pid: int | None = None) -> list[int]:
    """Process ids of every descendant of ``pid`` (default: this process), children first;
    empty where ``/proc`` is not available."""
    root = os.getpid() if pid is None else pid
    parents: dict[int, list[int]] = {}
    try:
        entries = os.listdir("/proc")
    except OSError:
        return []
    for entry in entries:
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", "rb") as handle:
                stat = handle.read().decode("ascii", "replace")
        except OSError:
            continue
        # the command name is in parentheses and may contain spaces: parse after the last ')'
        fields = stat[stat.rfind(")") + 2 :].split()
        if len(fields) > 1:
            parents.setdefault(int(fields[1]), []).append(int(entry))
    found: list[int] = []
    todo = [root]
    while todo:
        children = parents.get(todo.pop(), [])
        found.extend(children)
        todo.extend(children)
    return found


def terminate_descendants(grace: float = 1.0) -> None:
    """Send SIGTERM to every descendant process, then SIGKILL to those still there after
    ``grace`` seconds."""
    pids = descendants()
    for pid in pids:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGTERM)
    deadline = time.monotonic() + grace
    while pids and time.monotonic() < deadline:
        pids = [p for p in pids if _running(p)]
        if pids:
            time.sleep(0.02)
    for pid in pids:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)


def _running(pid: int) -> bool:
    """True while ``pid`` exists and is not a zombie (zombies are left to their parents to
    reap: ``subprocess`` and ``multiprocessing`` wait for theirs)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as handle:
            state = handle.read().decode("ascii", "replace")
    except OSError:
        return False
    fields = state[state.rfind(")") + 2 :].split()
    return bool(fields) and fields[0] != "Z"


@contextlib.contextmanager
def handle_termination(children: bool = True) -> Iterator[None]:
    """Within the block, SIGTERM and SIGHUP terminate the descendant processes and raise
    :class:`Terminated`; the previous handlers are restored afterwards. Does nothing outside
    the main thread (where Python cannot install signal handlers).

    ``children=False`` leaves the descendants alone (a command whose child processes are
    managed by a library that shuts them down itself on the exception, such as a Dask
    cluster: killing them first would only make them print tracebacks).
    """
    owner = os.getpid()

    def handler(signum: int, frame: object) -> None:
        if os.getpid() != owner:  # a forked worker: end as the default action would
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        for s in SIGNALS:  # a second signal while cleaning up must not interrupt the cleanup
            signal.signal(s, signal.SIG_IGN)
        if children:
            terminate_descendants()
        raise Terminated(signum)

    def interrupt(signum: int, frame: object) -> None:
        if os.getpid() == owner and children:
            terminate_descendants()
        signal.default_int_handler(signum, frame)

    try:
        previous = {s: signal.signal(s, handler) for s in SIGNALS}
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            previous[signal.SIGINT] = signal.signal(signal.SIGINT, interrupt)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)
