"""JSON conversion and atomic JSON files, shared by results, campaigns and the CLI."""

from __future__ import annotations

import contextlib
import json
import math
import os
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["to_jsonable", "atomic_write_json", "read_json", "output_error"]


def to_jsonable(obj: Any) -> Any:
    """Convert numpy types and non-finite floats (to ``null``) recursively.

    Examples
    --------
    >>> to_jsonable({"a": np.float64(1.5), "b": [np.int64(2), float("nan")]})
    {'a': 1.5, 'b': [2, None]}
    """
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.bool_ | bool):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating | float):
        v = float(obj)
        return v if math.isfinite(v) else None
    return obj


def read_json(path: str | os.PathLike[str], what: str) -> Any:
    """The JSON document in ``path``; every way of not being one is an InputError.

    Parameters
    ----------
    path : path
        The file.
    what : str
        What it should be (``"baseline"``, ``"campaign manifest"`` ...), for the message.

    Raises
    ------
    InputError
        Missing or unreadable file, not UTF-8 text, not JSON (each naming the file).
    """
    from plants.errors import InputError

    p = Path(path)
    try:
        text = p.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise InputError(f"{what} {str(p)!r} does not exist") from None
    except OSError as exc:
        raise InputError(f"{what} {p}: cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"{what} {p}: not UTF-8 text (byte {exc.start}: {exc.reason}); "
                         "expected a JSON document") from None
    try:
        return json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise InputError(f"{what} {p}: not a JSON document ({exc})") from None


def output_error(path: str | os.PathLike[str], exc: OSError, what: str = "output") -> Exception:
    """An InputError naming ``path`` for an OSError raised while writing it."""
    from plants.errors import InputError

    return InputError(f"{what} {str(path)!r}: cannot be written ({exc.strerror or exc})")


def atomic_write_json(path: Path, obj: Any, *, indent: int | None = 1) -> None:
    """Write ``obj`` as JSON to ``path`` through a temporary file and a rename.

    A reader never sees a half-written file; non-finite floats become ``null``.

    Parameters
    ----------
    path : Path
        Destination file; its folder must exist.
    obj : Any
        JSON-convertible object (see :func:`to_jsonable`).
    indent : int or None
        Indentation of :func:`json.dump`; None writes one line (``", "`` and ``": "``
        between items).
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            json.dump(to_jsonable(obj), fh, indent=indent, allow_nan=False)
        os.replace(tmp, path)
    except OSError as exc:  # name the destination, not the temporary file
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise OSError(exc.errno, f"cannot write {path}: {exc.strerror or exc}", str(path)) from exc
