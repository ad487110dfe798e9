"""Write output files atomically, refusing to replace existing ones unless asked to."""

from __future__ import annotations

from pathlib import Path

from cdpr_sym.atomic import write_text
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
    return [write_text(path, text, "out") for path, text in files.items()]
