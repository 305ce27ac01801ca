"""Campaign executors: serial, local worker processes, Dask; chunks of runs per task.

Each executor is an iterator over finished chunks (:data:`ITERATORS`); a worker
that dies gives error records marked ``executor_failure`` (run again on resume).
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import traceback
import uuid
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

from plants.errors import InputError
from workbench.campaign.guard import worker_init
from workbench.campaign.variants import RunSpec
from workbench.campaign.worker import Worker
from workbench.options import check_scheduler_address

#: executor names accepted by :func:`run_campaign`
EXECUTORS: tuple[str, ...] = ("serial", "processes", "dask")


#: Times a broken worker pool (a worker process killed) is rebuilt in one campaign.
MAX_POOL_REBUILDS = 3


def _ignore_sigint() -> None:
    """Worker-process initialiser: Ctrl-C is the parent's to handle."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _error_record(variant: Mapping[str, Any], seed: int, exc: BaseException, where: str,
                  executor_failure: bool = False) -> dict[str, Any]:
    rec = {"seed": int(seed), "variant": dict(variant), "status": "error",
           "message": f"{where}{type(exc).__name__}: {exc}", "metrics": {},
           "duration_s": None, "wall_s": None, "track": None, "worker": None}
    if executor_failure:
        rec["executor_failure"] = True
    else:
        tb = traceback.format_exception(type(exc), exc, exc.__traceback__)
        rec["traceback"] = "".join(tb[-3:])
    return rec


def run_chunk(fn: Worker, scenario: Any, items: Sequence[tuple[Mapping[str, Any], int]]
              ) -> list[dict[str, Any]]:
    """Run several (variant, seed) pairs in one task; a run that raises is recorded.

    Top-level and picklable: the unit of work sent to worker processes and Dask
    workers (a chunk amortises the per-task cost of the executor over its runs).

    Parameters
    ----------
    fn : callable
        Per-run worker ``fn(scenario, overrides, seed) -> record``.
    scenario : Scenario or str
        Passed to ``fn``.
    items : sequence of (dict, int)
        Variants and seeds.

    Returns
    -------
    list of dict
        One record per item, in order.
    """
    out = []
    for variant, seed in items:
        try:
            out.append(fn(scenario, variant, seed))
        except Exception as exc:  # a custom worker that raises: recorded, the rest go on
            out.append(_error_record(variant, seed, exc, ""))
    return out


Chunks = Iterator[list[tuple[RunSpec, dict[str, Any]]]]


#: most base ticks in one task (about 2 s of a KVLCC2 closed loop), so that a
#: chunk of long runs does not delay progress and Ctrl-C
CHUNK_TICKS = 20_000


def auto_chunk_size(n_runs: int, workers: int, ticks_per_run: int | None = None) -> int:
    """Runs per task sent to a worker.

    ``ceil(n / (4 workers))`` (four tasks per worker, for balance), at most 16
    and at most :data:`CHUNK_TICKS` / ``ticks_per_run``, at least 1: short runs
    are batched to amortise the executor's per-task cost, long ones go alone.

    Parameters
    ----------
    n_runs : int
        Runs to distribute.
    workers : int
        Workers.
    ticks_per_run : int, optional
        Base ticks of one run (duration / tick).
    """
    size = min(16, math.ceil(n_runs / (4 * max(1, workers))))
    if ticks_per_run:
        size = min(size, CHUNK_TICKS // max(1, int(ticks_per_run)))
    return max(1, size)


def _chunks(specs: Sequence[RunSpec], size: int) -> list[list[RunSpec]]:
    return [list(specs[i:i + size]) for i in range(0, len(specs), size)]


def _iter_serial(fn: Worker, scenario: Any, specs: Sequence[RunSpec], **_: Any) -> Chunks:
    for s in specs:
        yield [(s, run_chunk(fn, scenario, [(s.variant, s.seed)])[0])]


#: Modules the forkserver imports once, before it forks the workers: the engine and the
#: built-in controller factories (they bring python-control, which imports matplotlib's
#: pyplot), which every worker of every pool would otherwise import again on its first run.
WORKER_PRELOAD: tuple[str, ...] = ("workbench.campaign.runner", "workbench.sim.engine",
                                   "workbench.sim.factories.controllers")


def _process_context() -> Any:
    import multiprocessing as mp

    # forkserver: workers fork from a clean server process (no threads inherited
    # from the parent, unlike plain fork) that has imported WORKER_PRELOAD once.
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(list(WORKER_PRELOAD))
        return ctx
    return mp.get_context("spawn")


def start_process_server() -> None:
    """Start the forkserver of the ``processes`` executor now, without waiting for it.

    Its :data:`WORKER_PRELOAD` imports then run while the caller prepares the campaign
    (the caller's own first build imports the same modules), instead of after it; later
    pools of this process fork their workers from the same server. Nothing happens
    where there is no forkserver start method.
    """
    ctx = _process_context()
    if ctx.get_start_method() == "forkserver":
        from multiprocessing import forkserver

        forkserver.ensure_running()


def _iter_processes(fn: Worker, scenario: Any, specs: Sequence[RunSpec], workers: int,
                    chunk_size: int, pool: Any = None, **_: Any) -> Chunks:
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    def new_pool() -> Any:
        # workers ignore Ctrl-C and exit when this process dies (no orphans)
        return ProcessPoolExecutor(max_workers=workers, mp_context=_process_context(),
                                   initializer=worker_init, initargs=(os.getpid(),))

    ex = pool if pool is not None else new_pool()
    interrupted = False
    futs: dict[Any, list[RunSpec]] = {}
    rebuilds = 0
    try:
        pending = _chunks(specs, chunk_size)
        while pending:
            futs = {ex.submit(run_chunk, fn, scenario, [(s.variant, s.seed) for s in chunk]):
                    chunk for chunk in pending}
            pending = []
            for f in as_completed(futs):
                chunk = futs[f]
                try:
                    recs = f.result()
                except BrokenProcessPool as exc:
                    # a worker died: the pool is unusable; rebuild it (ours only, bounded)
                    # and resubmit what did not finish
                    if pool is None and rebuilds < MAX_POOL_REBUILDS:
                        pending.append(chunk)
                        continue
                    recs = [_error_record(s.variant, s.seed, exc, "worker process: ", True)
                            for s in chunk]
                except Exception as exc:
                    recs = [_error_record(s.variant, s.seed, exc, "worker process: ", True)
                            for s in chunk]
                yield list(zip(chunk, recs, strict=True))
            if pending:
                ex.shutdown(wait=True, cancel_futures=True)
                rebuilds += 1
                ex = new_pool()
    except BaseException:
        interrupted = True
        raise
    finally:
        # on Ctrl-C: drop queued tasks, let the ones in flight end (their results
        # are discarded; the store holds only complete files)
        if pool is None:
            ex.shutdown(wait=True, cancel_futures=interrupted)
        elif interrupted:
            for f in futs:
                f.cancel()


def _iter_dask(fn: Worker, scenario: Any, specs: Sequence[RunSpec], workers: int,
               chunk_size: int, scheduler: str | None = None, pool: Any = None,
               **_: Any) -> Chunks:
    try:
        from distributed import Client, as_completed
    except ImportError as exc:  # pragma: no cover - the extra is not installed
        raise InputError(
            "executor = 'dask' needs dask.distributed: pip install 'ship-workbench[dask]'"
        ) from exc
    cluster = None
    if pool is not None:
        client = pool
    elif scheduler:
        try:
            client = Client(check_scheduler_address(scheduler), timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"--scheduler {scheduler!r}: cannot connect ({exc})") from None
        except InputError:
            raise
        except Exception as exc:  # something answered that is not a Dask scheduler
            raise InputError(f"--scheduler {scheduler!r}: not a Dask scheduler "
                             f"({type(exc).__name__}: {exc})") from None
    else:
        from workbench.campaign.dask_local import local_cluster

        cluster, client = local_cluster(workers)  # TLS, loopback, no HTTP routes
    futs: list[Any] = []
    try:
        # hash=False: a fresh key per campaign, so releasing an earlier campaign's
        # copy on a reused client cannot drop this one's
        scen = scenario if isinstance(scenario, str) else client.scatter(
            scenario, broadcast=True, hash=False)
        token = uuid.uuid4().hex[:8]
        by_key = {}
        for i, chunk in enumerate(_chunks(specs, chunk_size)):
            f = client.submit(run_chunk, fn, scen, [(s.variant, s.seed) for s in chunk],
                              key=f"campaign-{token}-{i}-{chunk[0].run_id}", pure=False,
                              retries=0)
            by_key[f.key] = chunk
            futs.append(f)
        for f in as_completed(futs):
            chunk = by_key[f.key]
            try:
                recs = f.result()
            except Exception as exc:  # the worker died or lost the task
                recs = [_error_record(s.variant, s.seed, exc, "dask worker: ", True)
                        for s in chunk]
            f.release()
            yield list(zip(chunk, recs, strict=True))
    finally:
        pending = [f for f in futs if not f.done()]
        if pending:
            with contextlib.suppress(Exception):
                client.cancel(pending)
        if pool is None:
            client.close()
        if cluster is not None:
            cluster.close()


ITERATORS = {"serial": _iter_serial, "processes": _iter_processes, "dask": _iter_dask}
