"""Pin the BLAS and OpenMP thread pools of a run (same physics on every executor).

A multi-threaded BLAS sums in an order that depends on its thread count, so a
linear solve inside an NMPC or a filter can differ in the last bits between a
notebook (all cores), a worker process and a Dask worker. Every run therefore
executes with the thread pools of the native libraries loaded in the process
(OpenBLAS, MKL, BLIS, OpenMP; found by :mod:`threadpoolctl`) limited to one
thread, and records what it pinned.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["RUN_THREADS", "pinned_threads"]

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
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - a dependency of the project
        record.update(limit=RUN_THREADS, pinned=False, pools=[])
        yield
        return
    with threadpool_limits(limits=RUN_THREADS):
        try:
            yield
        finally:
            record.update(limit=RUN_THREADS, pinned=True, pools=_pools())


def _pools() -> list[dict[str, Any]]:
    from threadpoolctl import threadpool_info

    return [{"api": p.get("internal_api", ""), "library": p.get("prefix", ""),
             "threads": int(p.get("num_threads", 0))} for p in threadpool_info()]
