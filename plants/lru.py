"""A bounded, thread-safe, least-recently-used cache of per-process results.

One mechanism for the build caches of a run (parsed TOML documents, a plant's
CasADi function, the straight-run Nomoto design): keyed by content by their
callers, so that a campaign that builds the same ship for every run does the
work once per process.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Hashable
from typing import Generic, TypeVar

__all__ = ["BoundedCache"]

V = TypeVar("V")


class BoundedCache(Generic[V]):
    """At most ``size`` entries; the least recently used one is dropped beyond that.

    Parameters
    ----------
    size : int
        Largest number of entries kept (at least 1).

    Examples
    --------
    >>> c = BoundedCache(2)
    >>> c.put("a", 1); c.put("b", 2); c.get("a"); c.put("c", 3)
    1
    >>> c.get("b") is None, len(c)
    (True, 2)
    """

    def __init__(self, size: int) -> None:
        if int(size) < 1:
            raise ValueError(f"size = {size!r}: expected an integer >= 1")
        self.size = int(size)
        self._items: OrderedDict[Hashable, V] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Hashable) -> V | None:
        """The value kept for ``key`` (now the most recently used), or None."""
        with self._lock:
            value = self._items.get(key)
            if value is not None:
                self._items.move_to_end(key)
            return value

    def put(self, key: Hashable, value: V) -> None:
        """Keep ``value`` for ``key``, dropping the least recently used beyond ``size``."""
        with self._lock:
            self._items[key] = value
            self._items.move_to_end(key)
            while len(self._items) > self.size:
                self._items.popitem(last=False)

    def clear(self) -> None:
        """Drop every entry."""
        with self._lock:
            self._items.clear()

    def __len__(self) -> int:
        return len(self._items)
