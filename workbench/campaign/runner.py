"""Monte Carlo campaigns: many (scenario variant, seed) runs through an executor.

A campaign is a scenario, a grid of *variants* (``--vary KEY=SPEC``: dotted
scenario keys swept over lists or ranges, Cartesian product in the order given)
and ``runs`` seeds per variant. Every run is one call of the top-level, picklable
:func:`run_one` ``(scenario, overrides, seed) -> record``, so the same function
runs in this process (``serial``), in local worker processes (``processes``, the
default) or on Dask workers (``dask``: a ``LocalCluster`` or an existing cluster
at a scheduler address). A run depends on nothing but its variant and seed, so
its metrics are identical on every executor.

Seeds
    Run ``k`` (``k = 0 .. runs-1``) of every variant has seed
    ``base_seed + k``; ``base_seed`` is ``[scenario].seed`` unless given. All
    variants share the same seeds (common random numbers: the noise realisations
    are the same across a sweep, so differences between variants are the
    variants' doing).

Run ids
    ``<variant_id>-seed<seed>`` where ``variant_id`` is ``base`` without
    overrides, else ``v`` + the first 12 hex digits of the SHA-256 of the
    overrides as canonical JSON (sorted keys). Deterministic, so a re-run of the
    same command finds its finished runs.

Store (the ``--out`` directory)
    ``manifest.json`` (scenario, fingerprint of its data, axes, base seed, the
    planned run ids, state ``running|complete|interrupted``) and
    ``runs/<run_id>.json``, one file per run, each written to a temporary file
    and moved into place with :func:`os.replace` (atomic on POSIX and Windows),
    so a store is consistent whatever moment a run is interrupted. Running the
    same campaign again skips every run that has a file (``retry_errors``
    re-runs those that raised; runs lost to a dying worker process are always
    run again). A store that holds a different campaign (other
    scenario data or axes) is refused rather than mixed.

Modules: :mod:`~workbench.campaign.variants` (the grid, ids, the plan),
:mod:`~workbench.campaign.worker` (one run, :func:`run_one`),
:mod:`~workbench.campaign.store` (the store), :mod:`~workbench.campaign.executors`
(serial, processes, Dask), :mod:`~workbench.campaign.results` (summaries,
:class:`CampaignResult`); this module runs a campaign through them and re-exports
their public names.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from plants.errors import InputError
from workbench.campaign.executors import EXECUTORS, auto_chunk_size, run_chunk, start_process_server
from workbench.campaign.executors import ITERATORS as _ITERATORS
from workbench.campaign.guard import foreign, intact, seal, store_lock
from workbench.campaign.results import CampaignResult, status_counts, summarize
from workbench.campaign.results import flat_metrics as _flat_metrics
from workbench.campaign.store import FORMAT, CampaignStore, default_out_dir, scenario_fingerprint
from workbench.campaign.store_key import store_id, store_key
from workbench.campaign.variants import (
    RunSpec,
    check_campaign_options,
    expand_variants,
    parse_value,
    parse_vary,
    plan_runs,
    run_id_for,
    variant_id,
)
from workbench.campaign.worker import Worker, run_one, scenario_of

__all__ = [
    "EXECUTORS",
    "FORMAT",
    "RunSpec",
    "CampaignResult",
    "CampaignStore",
    "parse_vary",
    "parse_value",
    "expand_variants",
    "variant_id",
    "run_id_for",
    "plan_runs",
    "run_one",
    "run_chunk",
    "auto_chunk_size",
    "run_campaign",
    "summarize",
    "status_counts",
    "scenario_fingerprint",
    "default_out_dir",
    "check_some_variant_builds",
]


def _progress_bar(total: int, enabled: bool | None) -> Any:
    from workbench.progress import make_bar

    return make_bar(total, "campaign", "run", enabled)


def run_campaign(
    scenario: Any,
    runs: int,
    axes: Sequence[tuple[str, Sequence[Any]]] = (),
    *,
    executor: str = "processes",
    workers: int | None = None,
    scheduler: str | None = None,
    out_dir: str | os.PathLike[str] | None = None,
    base_seed: int | None = None,
    progress: bool | None = None,
    retry_errors: bool = False,
    worker: Worker = run_one,
    on_record: Callable[[dict[str, Any]], None] | None = None,
    higher_is_better: Iterable[str] = (),
    chunk_size: int | None = None,
    pool: Any = None,
    parts_identity: str | None = None,
) -> CampaignResult:
    """Run (or resume) a campaign and store every run's record.

    Parameters
    ----------
    scenario : Scenario or str
        Scenario object, name or TOML path.
    runs : int
        Seeds per variant (>= 1).
    axes : sequence of (key, values)
        Sweeps (see :func:`parse_vary`), Cartesian product, first axis slowest.
    executor : {"serial", "processes", "dask"}
        Where runs execute; ``processes`` (local worker processes) by default.
    workers : int, optional
        Worker processes (``processes``) or LocalCluster workers (``dask``
        without a scheduler); default: the CPU count. Ignored by ``serial`` and
        for an existing Dask cluster.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``); only with
        ``executor="dask"``.
    out_dir : path, optional
        The store; default :func:`default_out_dir`.
    base_seed : int, optional
        First seed; default the scenario's ``[scenario].seed`` (else 0).
    progress : bool, optional
        ``tqdm.auto`` progress bar (rate and ETA); default: on a terminal or in
        Jupyter (:mod:`workbench.progress`).
    retry_errors : bool
        Re-run the stored runs whose status is ``error``.
    worker : callable
        The per-run function (default :func:`run_one`); must be picklable
        (top-level) for ``processes`` and ``dask``.
    on_record : callable, optional
        Called in this process with each new record after it is stored.
    higher_is_better : iterable of str
        Passed to :func:`summarize`, with the metrics whose declared sense is
        ``higher`` (:mod:`workbench.sim.metrics.registry`).
    chunk_size : int, optional
        Runs per task sent to a worker (default :func:`auto_chunk_size` from the
        number of runs, workers and the scenario's ticks); the store is written
        per run all the same.
    pool : Executor or distributed.Client, optional
        An executor to reuse instead of starting one (a
        ``concurrent.futures.ProcessPoolExecutor`` for ``processes``, a Dask
        ``Client`` for ``dask``); it is not shut down.
    parts_identity : str, optional
        Digest of objects the worker carries (controller, observer, plant);
        part of the store's fingerprint, so a store of other objects is refused.

    Returns
    -------
    CampaignResult

    Raises
    ------
    InputError
        Unknown executor, bad runs/workers/seed, a variant the scenario rejects,
        no variant that builds (:func:`check_some_variant_builds`), or a store
        holding another campaign.
    KeyboardInterrupt
        After marking the manifest ``interrupted``; stored runs stay valid and
        the same call resumes.
    """
    t0 = time.perf_counter()
    higher_is_better = tuple(higher_is_better)
    if executor not in EXECUTORS:
        raise InputError(f"executor = {executor!r}: expected one of {', '.join(EXECUTORS)}")
    if scheduler and executor != "dask":
        raise InputError(f"scheduler = {scheduler!r} needs executor = 'dask' (got {executor!r})")
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1:
        raise InputError(f"workers = {workers!r}: expected an integer >= 1")
    if pool is not None and executor == "serial":
        raise InputError("pool given with executor = 'serial'; expected 'processes' or 'dask'")
    if chunk_size is not None and (isinstance(chunk_size, bool) or not isinstance(
            chunk_size, int | np.integer) or chunk_size < 1):
        raise InputError(f"chunk_size = {chunk_size!r}: expected an integer >= 1")
    scen = scenario_of(scenario) if isinstance(scenario, str | os.PathLike) else scenario
    axes = [(str(k), list(v)) for k, v in axes]
    check_campaign_options(axes, higher_is_better, base_seed)
    variants = expand_variants(axes)
    for v in variants:  # a variant the scenario rejects fails the campaign at once
        if v:
            scen.with_overrides(dict(v))
    if base_seed is None:
        base_seed = int((getattr(scen, "data", {}) or {}).get("scenario", {}).get("seed", 0) or 0)
    specs = plan_runs(variants, runs, base_seed)
    if executor == "processes" and pool is None:
        start_process_server()  # its imports run alongside the build check below
    check_some_variant_builds(scen, variants, base_seed, worker)
    fp = scenario_fingerprint(scen)
    if parts_identity:
        fp = hashlib.sha256(f"{fp}:{parts_identity}".encode()).hexdigest()[:16]
    root = Path(out_dir) if out_dir is not None else default_out_dir(scen.name, fp, axes,
                                                                     base_seed)
    store = CampaignStore(root)
    manifest = {
        "scenario": scen.name,
        "scenario_source": str(getattr(scen, "source", "") or ""),
        "scenario_fingerprint": fp,
        "axes": [[k, v] for k, v in axes],
        "base_seed": base_seed,
        "runs_per_variant": int(runs),
        "run_ids": [s.run_id for s in specs],
        "executor": executor,
        "workers": int(workers),
        "state": "running",
        "higher_is_better": sorted(set(higher_is_better)),
    }
    with store_lock(root):  # one campaign at a time on a store
        return _run_in_store(store, manifest, specs, scen, fp, t0, executor=executor,
                             workers=workers, scheduler=scheduler, progress=progress,
                             retry_errors=retry_errors, worker=worker, on_record=on_record,
                             higher_is_better=higher_is_better, chunk_size=chunk_size,
                             pool=pool, axes=axes)


#: variants named (with their build errors) in the refusal of a campaign none of whose
#: variants builds; the others are counted
MAX_NAMED_VARIANTS = 5


def check_some_variant_builds(scen: Any, variants: Sequence[dict[str, Any]], seed: int,
                              worker: Worker = run_one) -> None:
    """Refuse a campaign in which no variant builds (every run would be an error).

    The variants are built (:func:`workbench.sim.engine.build`, at the campaign's first
    seed, with the worker's object parts) in order until one builds; then the campaign
    runs as planned, a variant that fails to build giving error records as before. Only
    the default worker and the object worker of ``wb.campaign`` (a ``parts()`` method)
    are checked: another worker may run anything.

    Parameters
    ----------
    scen : Scenario
        The campaign's scenario.
    variants : sequence of dict
        Its variants (dotted overrides; ``{}`` the scenario as written).
    seed : int
        The plan's first seed (the seed each build is given).
    worker : callable
        The campaign's per-run function.

    Raises
    ------
    InputError
        No variant builds: the first :data:`MAX_NAMED_VARIANTS` variants with their
        overrides, ids and build errors, and the count of the others.
    """
    parts_of = getattr(worker, "parts", None)
    if worker is not run_one and not callable(parts_of):
        return
    from workbench.sim.engine import build

    parts = parts_of() if callable(parts_of) else None
    failures: list[str] = []
    for v in variants:
        try:
            build(scen.with_overrides(dict(v)) if v else scen, seed=int(seed), parts=parts)
        except Exception as exc:  # the reason of this variant, reported below
            what = ("the scenario as written" if not v else
                    ", ".join(f"{k} = {x!r}" for k, x in v.items()))
            failures.append(f"variant {variant_id(v)} ({what}): {type(exc).__name__}: {exc}")
        else:
            return
    shown = failures[:MAX_NAMED_VARIANTS]
    more = len(failures) - len(shown)
    raise InputError(
        f"campaign of {getattr(scen, 'name', scen)!r}: none of its {len(variants)} "
        f"variant(s) builds at seed {int(seed)}, so every run would be an error; "
        + "; ".join(shown) + (f"; and {more} more variant(s)" if more else "")
        + "; expected at least one variant that builds (check the --vary values)")


def _run_in_store(store: CampaignStore, manifest: dict[str, Any], specs: list[RunSpec],
                  scen: Any, fp: str, t0: float, *, executor: str, workers: int,
                  scheduler: str | None, progress: bool | None, retry_errors: bool,
                  worker: Worker, on_record: Callable[[dict[str, Any]], None] | None,
                  higher_is_better: tuple[str, ...], chunk_size: int | None, pool: Any,
                  axes: list[tuple[str, list[Any]]]) -> CampaignResult:
    """:func:`run_campaign` once the store is locked: resume, execute, summarise."""
    root = store.root
    manifest["store_id"] = store_id(store.read_manifest())
    store.open(manifest)
    key = store_key(manifest["store_id"])  # the HMAC secret, outside the store

    done: dict[str, dict[str, Any]] = {}
    todo: list[RunSpec] = []
    for s in specs:
        rec = store.read_run(s.run_id)
        if rec is not None:
            why = foreign(rec, fp, s.variant, s.seed)
            if why:
                raise InputError(
                    f"campaign store {root}: run record {store.run_path(s.run_id)} {why}; the "
                    "store holds runs that are not this campaign's: choose another --out")
            if not intact(rec, key):  # edited, forged or damaged: computed again
                rec = None
        retry = rec is not None and rec.get("status") == "error" and (
            retry_errors or rec.get("executor_failure"))
        if rec is not None and not retry:
            done[s.run_id] = rec
        else:
            todo.append(s)
    planned = {s.run_id for s in specs}
    for p in sorted(store.runs_dir.glob("*.json")):  # runs outside this plan (fewer --runs)
        if p.stem not in planned:
            other = store.read_run(p.stem)
            why = "is unreadable" if other is None else (
                "carries no scenario fingerprint" if other.get("scenario_fingerprint") is None
                else None if other.get("scenario_fingerprint") == fp else
                f"is of scenario data {other.get('scenario_fingerprint')!r}, this campaign's "
                f"is {fp!r}")
            if why:
                raise InputError(f"campaign store {root}: run record {p} {why}; the store "
                                 "holds runs it cannot attribute: choose another --out")
    skipped = len(done)
    bar = _progress_bar(len(todo), progress)
    executed = 0
    n_err = sum(r.get("status") == "error" for r in done.values())
    try:
        ticks = round(float(scen.duration) / float(scen.tick))
    except (AttributeError, TypeError, ValueError, ZeroDivisionError):
        ticks = None
    size = chunk_size or auto_chunk_size(len(todo), int(workers), ticks)
    try:
        if todo:
            it = _ITERATORS[executor](worker, scen, todo, workers=int(workers),
                                      scheduler=scheduler, chunk_size=size, pool=pool)
            try:
                for chunk in it:
                    for s, rec in chunk:
                        rec = dict(rec)
                        rec.update(run_id=s.run_id, index=s.index, seed=s.seed,
                                   variant=dict(s.variant), format=FORMAT,
                                   scenario_fingerprint=fp)
                        store.write_run(seal(rec, key))
                        done[s.run_id] = rec
                        executed += 1
                        n_err += rec.get("status") == "error"
                        if on_record is not None:
                            on_record(rec)
                    if bar is not None:
                        bar.update(len(chunk))
                        bar.set_postfix_str(f"errors {n_err}")
            finally:
                close = getattr(it, "close", None)
                if close is not None:
                    close()
    except BaseException:
        manifest["state"] = "interrupted"
        manifest["finished"] = len(done)
        with contextlib.suppress(Exception):
            store.write_manifest(manifest)
        raise
    finally:
        if bar is not None:
            bar.close()
    records = [done[s.run_id] for s in specs]
    from workbench.sim.metrics.registry import higher_is_better as declared_higher

    names = sorted({k for r in records for k in _flat_metrics(r.get("metrics") or {})})
    higher_is_better = tuple(sorted(set(higher_is_better) | set(declared_higher(names))))
    summary = summarize(records, higher_is_better)
    counts = status_counts(records)
    manifest["state"] = "complete"
    manifest["finished"] = len(records)
    manifest["counts"] = counts
    store.write_manifest(manifest)
    return CampaignResult(scenario=scen.name, records=records, summary=summary, counts=counts,
                          out_dir=root, executor=executor, workers=int(workers),
                          executed=executed, skipped=skipped,
                          wall_s=time.perf_counter() - t0, axes=axes,
                          higher_is_better=tuple(sorted(set(higher_is_better))))
