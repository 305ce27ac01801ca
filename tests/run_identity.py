"""Bit-for-bit comparison of two closed-loop runs and of the parts they leave, for the tests
of the tick loop's compiled paths (not a test module: the tests import it; the tests
directory is on the import path).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from workbench.sim.engine import build


def as_objects(sc: Any, **replace: Any) -> Any:
    """The loop of ``sc`` with its plant, controller and observer handed in as objects
    (those of another build of ``sc``, or ``replace``'s)."""
    other = build(sc)
    parts = {"plant": other.plant, "controller": other.controller,
             "observer": other.observer, **replace}
    return build(sc, parts=parts)


def part_state(obj: Any, path: str = "", seen: set[int] | None = None) -> list[tuple[str, Any]]:
    """Every value reachable from a part's attributes, by path: floats by their hex form,
    arrays by dtype, shape and bytes, mappings with their key order (what two runs must
    leave equal)."""
    seen = set() if seen is None else seen
    if isinstance(obj, float):
        return [(path, obj.hex())]
    if isinstance(obj, np.ndarray):
        return [(path, (obj.dtype.str, obj.shape, obj.tobytes()))]
    if obj is None or isinstance(obj, bool | int | str):
        return [(path, (type(obj).__name__, obj))]
    if id(obj) in seen:
        return [(path, "<seen>")]
    seen.add(id(obj))
    if isinstance(obj, dict):
        out: list[tuple[str, Any]] = [(path, ("dict", list(obj)))]
        for k, v in obj.items():
            out += part_state(v, f"{path}[{k!r}]", seen)
        return out
    if isinstance(obj, list | tuple):
        out = [(path, (type(obj).__name__, len(obj)))]
        for i, v in enumerate(obj):
            out += part_state(v, f"{path}[{i}]", seen)
        return out
    attrs = dict(vars(obj)) if hasattr(obj, "__dict__") else {}
    for c in type(obj).__mro__:
        for name in getattr(c, "__slots__", ()):
            attrs[name] = getattr(obj, name)
    out = [(path, ("object", type(obj).__qualname__, sorted(attrs)))]
    for name in sorted(attrs):
        out += part_state(attrs[name], f"{path}.{name}", seen)
    return out


def same_state(a: Any, b: Any) -> None:
    sa, sb = part_state(a), part_state(b)
    assert [p for p, _ in sa] == [p for p, _ in sb]
    for (path, va), (_, vb) in zip(sa, sb, strict=True):
        assert va == vb, path


def identical_runs(fast: Any, slow: Any) -> None:
    a, b = fast.log, slow.log
    assert fast.status == slow.status and fast.message == slow.message
    assert a.n_valid == b.n_valid
    for arr_a, arr_b in ((a.X, b.X), (a.U_cmd, b.U_cmd), (a.U_act, b.U_act)):
        assert arr_a[: a.n_valid].tobytes() == arr_b[: b.n_valid].tobytes()
    assert list(a.data) == list(b.data)  # same series, created in the same order
    for key in a.data:  # every series, NaN pattern included
        assert a.data[key][: a.n_valid].tobytes() == b.data[key][: b.n_valid].tobytes(), key
    assert a.held_ticks == b.held_ticks
    for key, val in fast.metrics.items():
        other = slow.metrics[key]
        assert val == other or (isinstance(val, float) and math.isnan(val)
                                and math.isnan(other)), key
