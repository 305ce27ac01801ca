"""Checks of output locations, made before any simulation runs.

An output folder or file that cannot be written is reported at once, naming
the option and the path, instead of after the simulation (when the finished
run would be thrown away).
"""

from __future__ import annotations

import os
from pathlib import Path

from plants.errors import InputError

__all__ = ["check_output_dir", "check_output_file", "FIGURE_SUFFIXES"]

#: File endings a figure can be saved as (matplotlib's raster and vector formats).
FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg", ".eps", ".ps", ".tif", ".tiff",
                   ".webp")


def _writable_ancestor(p: Path, option: str) -> None:
    """The nearest existing ancestor of ``p`` must be a folder this process can write in."""
    q = p
    while not q.exists():
        if q.is_symlink():  # a dangling link: creating through it writes elsewhere
            raise InputError(f"{option} {str(p)!r}: {q} is a dangling symbolic link")
        if q.parent == q:
            break
        q = q.parent
    if not q.is_dir():
        raise InputError(f"{option} {str(p)!r}: {q} is a file, not a folder; expected a path "
                         "whose parents are folders")
    if not os.access(q, os.W_OK | os.X_OK):
        raise InputError(f"{option} {str(p)!r}: folder {q} is not writable")


def check_output_dir(path: str | os.PathLike[str], option: str = "--out") -> Path:
    """Check that ``path`` is, or can be created as, a writable folder.

    Parameters
    ----------
    path : path
        The output folder.
    option : str
        The option or argument that named it, for the message.

    Returns
    -------
    Path

    Raises
    ------
    InputError
        ``path`` is a file, lies under a file, or cannot be written.
    """
    if not isinstance(path, str | os.PathLike):
        raise InputError(f"{option} = {path!r:.80}: expected a folder path (str or Path)")
    p = Path(path)
    if str(path) == "":
        raise InputError(f"{option} = '': expected a folder path")
    if p.exists() and not p.is_dir():
        raise InputError(f"{option} {str(p)!r} is a file; expected a folder (or a new path)")
    _writable_ancestor(p, option)
    return p


def check_output_file(path: str | os.PathLike[str], option: str,
                      suffixes: tuple[str, ...] = ()) -> Path:
    """Check that ``path`` can be written as a file (its folders are created on writing).

    Parameters
    ----------
    path : path
        The output file.
    option : str
        The option that named it.
    suffixes : tuple of str, optional
        Accepted file name endings (lower case, with the dot); empty: any.

    Raises
    ------
    InputError
        ``path`` is a folder, lies under a file, cannot be written, or has
        another ending.
    """
    if not isinstance(path, str | os.PathLike):
        raise InputError(f"{option} = {path!r:.80}: expected a file path (str or Path)")
    p = Path(path)
    if str(path) == "" or p.name in ("", ".", ".."):
        raise InputError(f"{option} = {str(path)!r}: expected a file name")
    if suffixes and p.suffix.lower() not in suffixes:
        raise InputError(f"{option} {str(p)!r}: expected a file name ending in "
                         f"{' or '.join(suffixes)}")
    if p.is_dir():
        raise InputError(f"{option} {str(p)!r} is a folder; expected a file name")
    if p.exists() and not os.access(p, os.W_OK):
        raise InputError(f"{option} {str(p)!r}: file is not writable")
    _writable_ancestor(p.parent, option)
    return p
