"""The compile cache: complete codegen folders keyed by the SHA-256 of their manifest.

Location: ``$CDPR_SYM_CACHE`` if set (``off``, ``0``, ``none`` or an empty value disable the
cache), else ``$XDG_CACHE_HOME/cdpr-sym``, else ``~/.cache/cdpr-sym``. An entry
``<root>/<hash>/`` holds manifest.json, the sources, ``lib<name>.so`` and ``library.sha256``; it
is used only when its manifest has exactly the bytes of the new one and the library still has the
recorded SHA-256. Entries are written to a temporary folder and renamed into place, so a crash
never leaves a half-written entry; a cache that cannot be written is skipped, not an error.
"""

from __future__ import annotations

import hashlib
import os
import secrets
import shutil
from pathlib import Path

from cdpr_sym.codegen.manifest import MANIFEST

LIBRARY_HASH = "library.sha256"
_DISABLED = {"", "0", "off", "none", "false", "no"}


def cache_root() -> Path | None:
    """The cache folder, or None when the cache is disabled by ``CDPR_SYM_CACHE``."""
    value = os.environ.get("CDPR_SYM_CACHE")
    if value is not None:
        return None if value.strip().lower() in _DISABLED else Path(value).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "cdpr-sym"


def file_sha256(path: Path) -> str:
    """SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def lookup(root: Path | None, key: str, manifest: bytes, library: str) -> Path | None:
    """The cached entry folder for ``key`` if it is valid for this manifest, else None."""
    if root is None:
        return None
    entry = root / key
    try:
        if (entry / MANIFEST).read_bytes() != manifest:
            return None
        recorded = (entry / LIBRARY_HASH).read_text(encoding="ascii").strip()
        if file_sha256(entry / library) != recorded:
            return None
    except OSError:
        return None
    return entry


def store(root: Path | None, key: str, folder: Path, library: str) -> Path | None:
    """Copy the codegen ``folder`` (with its compiled ``library``) into the cache as ``key``.

    Returns the entry, or None if the cache is disabled or cannot be written.
    """
    if root is None:
        return None
    entry = root / key
    manifest = (folder / MANIFEST).read_bytes()
    tmp = root / f".{key}.tmp-{secrets.token_hex(4)}"
    try:
        root.mkdir(parents=True, exist_ok=True)
        shutil.copytree(folder, tmp)
        (tmp / LIBRARY_HASH).write_text(file_sha256(tmp / library) + "\n", encoding="ascii")
        if entry.exists():
            if lookup(root, key, manifest, library) is not None:
                shutil.rmtree(tmp, ignore_errors=True)  # written meanwhile by another process
                return entry
            shutil.rmtree(entry)  # an invalid old entry
        os.rename(tmp, entry)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
        return lookup(root, key, manifest, library)
    return entry


def compile_cached(
    source: str, stem: str, kind: str, folder: Path | None = None
) -> tuple[Path, float]:
    """Compile one C source into ``lib<stem>.so``, cached by the source's SHA-256.

    Used for the libraries other modules generate (the tension solver, the closed loop):
    ``<cache root>/<kind>/<hash>/lib<stem>.so``, or a fresh temporary folder when the cache is
    disabled; ``folder`` overrides the place. Written under temporary names and renamed, so a
    concurrent or interrupted build never leaves a half-written library.

    Returns
    -------
    (pathlib.Path, float)
        The library and the compile time in seconds (0 when it was cached).

    Raises
    ------
    cdpr_sym.codegen.compiler.CompilerError
        No C compiler, or the compilation failed.
    """
    import tempfile

    from cdpr_sym.codegen.compiler import compile_library, find_compiler

    digest = hashlib.sha256(source.encode()).hexdigest()[:24]
    if folder is None:
        root = cache_root()
        if root is None:
            folder = Path(tempfile.mkdtemp(prefix=f"cdpr-sym-{kind}-"))
        else:
            folder = root / kind / digest
    else:
        folder = folder / digest
    library = folder / f"lib{stem}.so"
    if library.exists():
        return library, 0.0
    folder.mkdir(parents=True, exist_ok=True)
    tag = f"{os.getpid()}.{secrets.token_hex(4)}"
    src_tmp = folder / f".{tag}.{stem}.c"
    src_tmp.write_text(source, encoding="utf-8")
    lib_tmp = f".{tag}.lib{stem}.so"
    try:
        out = compile_library(find_compiler(), folder, src_tmp.name, lib_tmp)
        os.replace(folder / lib_tmp, library)
        os.replace(src_tmp, folder / f"{stem}.c")
    finally:
        src_tmp.unlink(missing_ok=True)
        (folder / lib_tmp).unlink(missing_ok=True)
    return library, out.seconds
