"""Pin the BLAS and OpenMP thread pools of a run (same physics on every executor).

A multi-threaded BLAS sums in an order that depends on its thread count, so a
linear solve inside an NMPC or a filter can differ in the last bits between a
notebook (all cores), a worker process and a Dask worker. Every run therefore
executes with the thread pools of the native libraries loaded in the process
(OpenBLAS, MKL, BLIS, OpenMP; found by :mod:`threadpoolctl`) limited to one
thread, and records what it pinned.
"""

from __future__ import annotations

import ctypes
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["RUN_THREADS", "pinned_threads", "pool_threads"]

#: Threads per native pool during a run.
RUN_THREADS = 1


@contextmanager
def pinned_threads(record: dict[str, Any]) -> Iterator[None]:
    """Limit every native thread pool to :data:`RUN_THREADS` inside the block.

    Only pools loaded when the block starts are limited: nest a second block
    after building components that load native libraries (the engine does).
    The previous limits are restored on exit.

    Parameters
    ----------
    record : dict
        Filled with ``limit`` (threads per pool), ``pinned`` (True when
        :mod:`threadpoolctl` is available) and ``pools`` (one entry per pool:
        ``api``, ``library``, ``threads``), as seen at the end of the block.
    """
    try:
        controller = _controller()
    except ImportError:  # pragma: no cover - a dependency of the project
        record.update(limit=RUN_THREADS, pinned=False, pools=[])
        yield
        return
    with controller.limit(limits=RUN_THREADS):
        try:
            yield
        finally:
            record.update(limit=RUN_THREADS, pinned=True, pools=_pools())


def pool_threads() -> tuple[tuple[str, int], ...]:
    """(library, threads) of every native thread pool loaded now (empty without
    :mod:`threadpoolctl`): part of the key of a result kept per process that a
    multi-threaded BLAS computed (its round-off depends on the thread count).

    Returns
    -------
    tuple of (str, int)
        Library path and threads of each pool, in :mod:`threadpoolctl`'s order.
    """
    try:
        return tuple((p["library"], p["threads"]) for p in _pools())
    except ImportError:  # pragma: no cover - a dependency of the project
        return ()


def _pools() -> list[dict[str, Any]]:
    return [{"api": p.get("internal_api", ""), "library": p.get("prefix", ""),
             "threads": int(p.get("num_threads", 0))} for p in _controller().info()]


_CONTROLLER: list[Any] = []  # [loaded-object key, ThreadpoolController] once built
_CONTROLLER_LOCK = threading.Lock()


def _controller() -> Any:
    """A ``threadpoolctl.ThreadpoolController`` of the native libraries loaded now.

    Finding the libraries (what ``threadpool_limits`` does on every call) costs
    far more than limiting them, so the controller is kept per process and built
    again only when the set of loaded shared objects has changed (a library
    loaded since, e.g. a solver plugin): the pools it controls are the ones a new
    controller would find. Where the loaded objects cannot be listed, a new
    controller is built on every call.
    """
    from threadpoolctl import ThreadpoolController

    key = _loaded_objects()
    with _CONTROLLER_LOCK:
        if key is None or not _CONTROLLER or _CONTROLLER[0] != key:
            _CONTROLLER[:] = [key, ThreadpoolController()]
        return _CONTROLLER[1]


class _PhdrInfo(ctypes.Structure):
    _fields_ = [("dlpi_addr", ctypes.c_void_p), ("dlpi_name", ctypes.c_char_p)]


_PHDR_CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(_PhdrInfo), ctypes.c_size_t,
                                  ctypes.c_void_p)


def _loaded_objects() -> tuple[tuple[int, bytes], ...] | None:
    """(address, file name) of every shared object loaded in the process, or None.

    Read with the C library's ``dl_iterate_phdr`` (Linux and other ELF systems);
    None where it is not available.
    """
    if not sys.platform.startswith(("linux", "freebsd")):
        return None
    try:
        libc = ctypes.CDLL(None)
        iterate = libc.dl_iterate_phdr
    except (OSError, AttributeError):  # pragma: no cover - no ELF loader
        return None
    found: list[tuple[int, bytes]] = []

    def visit(info: Any, size: int, data: Any) -> int:
        found.append((info.contents.dlpi_addr or 0, info.contents.dlpi_name or b""))
        return 0

    iterate(_PHDR_CALLBACK(visit), None)
    return tuple(found)
