"""Atomic output files: a reader sees the old file or the complete new one, never a part.

Every file cdpr-sym writes for a user goes through :func:`atomic_path`: the content is written
to a temporary file in the same folder (``.NAME.tmp-PID-XXXXXXXX.SUFFIX``, hidden, same
suffix so that writers that pick a format from it keep working), flushed to disk and renamed
over the target with :func:`os.replace`, which is atomic on POSIX and Windows within one file
system. An exception, ``KeyboardInterrupt`` (SIGINT) or :class:`cdpr_sym.signals.Terminated`
(SIGTERM, SIGHUP) removes the temporary file and leaves the target as it was. SIGKILL cannot
be handled: it leaves the target intact and at most one temporary file, which the next write
of the same target removes (its process is gone).

:func:`check_output` is the one rule for existing outputs: refused unless ``force``.
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
from collections.abc import Iterator
from pathlib import Path

from cdpr_sym.errors import InputError

_TEMP = re.compile(r"\.(?P<name>.+)\.tmp-(?P<pid>\d+)-[0-9a-f]{8}")


def temp_name(path: Path) -> Path:
    """A fresh temporary path beside ``path`` (same folder and suffix, hidden)."""
    return path.with_name(f".{path.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}{path.suffix}")


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists, owned by someone else
        return True
    return True


def remove_stale_temps(path: Path) -> list[Path]:
    """Remove the temporary files and folders of ``path`` left by processes that no longer
    run (killed by SIGKILL while writing); returns what was removed."""
    import shutil

    removed = []
    folder = path.parent
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        match = _TEMP.match(entry.name)
        if match is None or not entry.name.startswith(f".{path.name}.tmp-"):
            continue
        if _alive(int(match["pid"])):
            continue
        with contextlib.suppress(OSError):
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(entry.path)
            else:
                os.unlink(entry.path)
            removed.append(Path(entry.path))
    return removed


def temp_folder(path: str | Path) -> Path:
    """Create a fresh, empty temporary folder beside ``path`` (``.NAME.tmp-PID-XXXXXXXX``),
    after removing those that killed processes left; the caller removes it."""
    path = Path(path).resolve()
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temps(path)
    while True:
        tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}")
        try:
            tmp.mkdir()
            return tmp
        except FileExistsError:
            continue


def check_output(path: str | Path, force: bool, what: str = "output") -> Path:
    """The rule for every output file: an existing one is replaced only with ``force``.

    Parameters
    ----------
    path : str or pathlib.Path
        The output file.
    force : bool
        Replace an existing file.
    what : str
        Name of the parameter in messages (the command line passes ``--out``).

    Raises
    ------
    InputError
        ``path`` is a folder, or exists and ``force`` is false, or its folder does not exist.
    """
    path = Path(path)
    if not str(path).strip():
        raise InputError(f"{what}: expected a file name, got an empty string")
    if path.is_dir():
        raise InputError(f"{what} {path}: is a folder, expected a file name")
    if path.exists() and not path.is_file():
        raise InputError(f"{what} {path}: not a regular file (a device, pipe or socket)")
    if path.exists() and not force:
        raise InputError(f"{what} {path}: exists (use --force to replace it)")
    parent = path.parent
    if not parent.is_dir():
        raise InputError(f"{what} {path}: the folder {parent} does not exist")
    return path


def _fsync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | Path, what: str = "output") -> Iterator[Path]:
    """A temporary path to write ``path`` through; renamed over ``path`` on success.

    Parameters
    ----------
    path : str or pathlib.Path
        The final file.
    what : str
        Name of the parameter in messages.

    Yields
    ------
    pathlib.Path
        The temporary file to write (it does not exist yet).

    Raises
    ------
    InputError
        The temporary file cannot be created or renamed (permissions, full disk); the
        target is unchanged.
    """
    path = Path(path)
    if path.is_symlink():  # replace the file the link points to, keep the link
        path = Path(os.path.realpath(path))
    if path.exists() and not path.is_file():
        raise InputError(f"{what} {path}: not a regular file (a device, pipe or socket)")
    remove_stale_temps(path)
    tmp = temp_name(path)
    try:
        yield tmp
        if not tmp.exists():  # pragma: no cover - a programming error in the caller
            raise RuntimeError(f"nothing was written to {tmp}")
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp, path)
        _fsync_folder(path.parent)
    except OSError as exc:
        raise InputError(f"{what} {path}: cannot write: {exc.strerror or exc}") from None
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


def write_text(path: str | Path, text: str, what: str = "output") -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    path = Path(path)
    with atomic_path(path, what) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


def write_bytes(path: str | Path, data: bytes, what: str = "output") -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    path = Path(path)
    with atomic_path(path, what) as tmp:
        tmp.write_bytes(data)
    return path


@contextlib.contextmanager
def staged_folder(folder: str | Path, what: str = "output") -> Iterator[Path]:
    """A temporary folder beside ``folder`` to write several files into; on success each
    file is moved into ``folder`` (created if needed) by :func:`os.replace`, so every file
    there is either its old or its complete new version. The temporary folder is removed in
    every case (an exception, SIGINT, SIGTERM).

    Yields
    ------
    pathlib.Path
        The empty temporary folder.
    """
    import shutil

    folder = Path(folder)
    try:
        tmp = temp_folder(folder)
    except OSError as exc:
        raise InputError(f"{what} {folder}: cannot write next to it: {exc.strerror}") from None
    try:
        yield tmp
        folder.mkdir(exist_ok=True)
        for entry in sorted(tmp.iterdir()):
            os.replace(entry, folder / entry.name)
        _fsync_folder(folder)
    except OSError as exc:
        raise InputError(f"{what} {folder}: cannot write: {exc.strerror or exc}") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
