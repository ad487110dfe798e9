"""Write output files atomically, refusing to replace existing ones unless asked to."""

from __future__ import annotations

import os
import secrets
from pathlib import Path

from cdpr_sym.errors import InputError


def write_files(files: dict[Path, str], force: bool = False) -> list[Path]:
    """Write each text to its path through a temporary file in the same folder and a rename.

    Parameters
    ----------
    files : dict
        Path -> text (UTF-8).
    force : bool
        Replace existing files; otherwise an existing file is an InputError and nothing is
        written.

    Returns
    -------
    list of Path
        The paths written, in order.
    """
    for path in files:
        if path.is_dir():
            raise InputError(f"out: {path} is a folder, expected a file name")
        if path.exists() and not force:
            raise InputError(f"out: {path} exists (use force to replace it)")
        if not path.parent.is_dir():
            raise InputError(f"out: folder {path.parent} does not exist")
    written = []
    for path, text in files.items():
        tmp = path.with_name(f".{path.name}.tmp-{secrets.token_hex(4)}")
        try:
            tmp.write_text(text, encoding="utf-8")
            os.replace(tmp, path)
        except OSError as exc:
            raise InputError(f"out: cannot write {path}: {exc.strerror}") from None
        finally:
            tmp.unlink(missing_ok=True)
        written.append(path)
    return written
