"""Parallel efficiency of campaigns: serial vs local processes vs Dask LocalCluster.

``N`` runs (default 200) of a 10 s closed loop (``kvlcc2-heading-autopilot``
shortened to ``--duration`` s: KVLCC2 MMG, gusty wind, sensor noise) through
:func:`workbench.campaign.runner.run_campaign` on each executor, each into a fresh
store (so the parent's file writes are in every timing alike).

- ``serial``: the serial campaign, ``T_serial``.
- ``*_cold``: the parallel campaign as ``workbench campaign`` runs it, starting
  and stopping its worker pool / LocalCluster.
- ``*_warm``: the same with a pool / Dask client started beforehand and warmed by
  a small campaign (the steady state: a notebook that reuses its pool, or an
  existing Dask cluster).
- efficiency ``E = T_serial / (workers * T_parallel)`` (goal >= 0.85);
  overhead per run ``(workers * T_parallel - T_serial) / N`` (worker-seconds a
  run costs beyond its serial time: task transfer, pickling, start-up share,
  and any core the workers lose to other processes on the machine).
- ``framework_overhead_ms``: wall time per run of the same campaign with a
  worker that does nothing (store writes, pickling, task round trips only).
- ``cpu_per_run_ms``: mean process CPU time of one run in its worker; when it
  matches the serial one while the wall-clock efficiency is low, the workers
  were waiting for a core (other load), not doing extra work.

The modes are measured round-robin, ``--repeat`` rounds, and the best time of
each mode counts (as in :mod:`workbench.bench.cases`), so a burst of load from other
processes does not favour one mode. The load average is reported: on a shared
machine the parallel modes lose cores to other processes and the efficiency
falls with it. The per-run metrics of every executor are compared with the
serial ones (they must be identical; the script exits with 1 otherwise).

A wind campaign of 1000 runs (``--vary``: sweeps as in ``workbench campaign``, the
runs are ``--runs`` seeds per variant) with only the modes a campaign run starts
itself (``--modes``)::

    .venv/bin/python benchmarks/campaign_efficiency.py --runs 250 \
        --vary environment.wind.speed=5,10,15,20 --duration 30 --repeat 2 \
        --modes serial,processes_cold,dask_cold --no-noop

Usage::

    .venv/bin/python benchmarks/campaign_efficiency.py [--runs 200] [--workers 2]
        [--duration 10] [--repeat 3] [--vary KEY=SPEC ...] [--modes a,b,...]
        [--no-noop] [--json] [--out docs/campaign_efficiency.json]

``--out`` also writes the results with the machine (CPU, versions), the UTC time and
the command to a JSON file, from which ``benchmarks/bench_page.py`` renders the
campaign section of ``docs/benchmarks.md``.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from workbench.campaign.executors import _ignore_sigint, _process_context  # noqa: E402
from workbench.campaign.runner import run_campaign  # noqa: E402
from workbench.campaign.variants import parse_vary  # noqa: E402
from workbench.sim.scenario import load_scenario  # noqa: E402


def noop(scenario: Any, overrides: Any, seed: int) -> dict[str, Any]:
    """A worker that runs nothing: what is left is the campaign machinery."""
    return {"seed": seed, "variant": dict(overrides), "status": "ok", "message": "",
            "metrics": {"seed": float(seed)}, "track": None, "wall_s": 0.0}


def _timed(scen: Any, runs: int, tmp: Path, axes: Any = (),
           **kw: Any) -> tuple[float, list[Any], float]:
    """(wall s, per-run results, mean CPU time of one run in its worker s)."""
    out = tmp / f"store-{time.monotonic_ns()}"
    t0 = time.perf_counter()
    res = run_campaign(scen, runs, axes, out_dir=out, progress=False, **kw)
    wall = time.perf_counter() - t0
    shutil.rmtree(out, ignore_errors=True)
    cpu = sum(r.get("cpu_s") or 0.0 for r in res.records) / max(1, len(res.records))
    return wall, [(r["run_id"], r["status"], r["metrics"]) for r in res.records], cpu


#: the timed modes, in the order of a round
MODES = ("serial", "processes_cold", "processes_warm", "dask_cold", "dask_warm")


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark, print the results; exit code 1 if executors disagree."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--duration", type=float, default=10.0, help="closed-loop length, s")
    ap.add_argument("--repeat", type=int, default=3, help="round-robin rounds (best counts)")
    ap.add_argument("--scenario", default="kvlcc2-heading-autopilot")
    ap.add_argument("--vary", action="append", default=[], metavar="KEY=SPEC",
                    help="a sweep (repeatable); runs = --runs seeds x the variants")
    ap.add_argument("--modes", default=",".join(MODES),
                    help=f"comma-separated subset of {','.join(MODES)} (serial is always run)")
    ap.add_argument("--no-noop", action="store_true",
                    help="skip the no-op worker campaigns (framework overhead)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--out", default="",
                    help="also write the results, machine and command to this JSON file")
    args = ap.parse_args(argv)
    chosen = [m.strip() for m in args.modes.split(",") if m.strip()]
    bad = sorted(set(chosen) - set(MODES))
    if bad:
        ap.error(f"--modes: unknown {', '.join(bad)}; expected a subset of {', '.join(MODES)}")
    from concurrent.futures import ProcessPoolExecutor

    from distributed import Client, LocalCluster

    scen = load_scenario(args.scenario).with_overrides({"scenario.duration": args.duration})
    axes = [parse_vary(v) for v in args.vary]
    variants = 1
    for _, values in axes:
        variants *= len(values)
    k, n = args.workers, args.runs * variants  # n: all runs of the campaign
    load0 = os.getloadavg()
    tmp = Path(tempfile.mkdtemp(prefix="campaign-bench-"))
    pool = ProcessPoolExecutor(max_workers=k, mp_context=_process_context(),
                               initializer=_ignore_sigint)
    cluster = LocalCluster(n_workers=k, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR,
                           host="127.0.0.1")
    client = Client(cluster)
    seeds = args.runs
    all_modes: dict[str, Callable[..., tuple[float, list[Any], float]]] = {
        "serial": lambda **kw: _timed(scen, seeds, tmp, axes, executor="serial", **kw),
        "processes_cold": lambda **kw: _timed(scen, seeds, tmp, axes, executor="processes",
                                              workers=k, **kw),
        "processes_warm": lambda **kw: _timed(scen, seeds, tmp, axes, executor="processes",
                                              workers=k, pool=pool, **kw),
        "dask_cold": lambda **kw: _timed(scen, seeds, tmp, axes, executor="dask", workers=k,
                                         **kw),
        "dask_warm": lambda **kw: _timed(scen, seeds, tmp, axes, executor="dask", workers=k,
                                         pool=client, **kw),
    }
    modes = {m: fn for m, fn in all_modes.items() if m == "serial" or m in chosen}
    best: dict[str, float] = {}
    cpu_run: dict[str, float] = {}
    noop_best: dict[str, float] = {}
    same: dict[str, bool] = {}
    try:
        # warm-up: imports and plant compile here and in every warm worker
        _timed(scen, 4, tmp, executor="serial")
        _timed(scen, 4 * k, tmp, executor="processes", workers=k, pool=pool, chunk_size=1)
        _timed(scen, 4 * k, tmp, executor="dask", workers=k, pool=client, chunk_size=1)
        ref: list[Any] | None = None  # the first serial campaign's per-run results
        for rnd in range(args.repeat):
            for name, fn in modes.items():
                t, recs, cpu = fn()
                if ref is None:
                    ref = recs
                if t < best.get(name, float("inf")):
                    best[name], cpu_run[name] = t, cpu
                same[name] = same.get(name, True) and recs == ref
                print(f"  round {rnd + 1}: {name:15s} {t:.3f} s", file=sys.stderr, flush=True)
        for name, fn in modes.items():
            noop_best[name] = (float("nan") if args.no_noop
                               else min(fn(worker=noop)[0] for _ in range(2)))
    finally:
        pool.shutdown()
        client.close()
        cluster.close()
        shutil.rmtree(tmp, ignore_errors=True)
    t_serial = best["serial"]
    results: dict[str, Any] = {
        "scenario": scen.name, "duration_s": args.duration, "runs": n, "workers": k,
        "vary": list(args.vary), "seeds_per_variant": seeds,
        "cpu_count": os.cpu_count(), "repeat": args.repeat,
        "serial_s": t_serial, "serial_per_run_ms": t_serial / n * 1e3,
        "serial_framework_overhead_ms": noop_best["serial"] / n * 1e3,
        "serial_cpu_per_run_ms": cpu_run["serial"] * 1e3,
    }
    for name in modes:
        if name == "serial":
            continue
        t = best[name]
        results[name] = {
            "wall_s": t,
            "efficiency": t_serial / (k * t),
            "overhead_per_run_ms": (k * t - t_serial) / n * 1e3,
            "framework_overhead_ms": noop_best[name] / n * 1e3,
            "cpu_per_run_ms": cpu_run[name] * 1e3,
            "identical_metrics": same[name],
        }
    results["loadavg_before"] = load0
    results["loadavg_after"] = os.getloadavg()
    if args.out:
        from datetime import UTC, datetime

        from workbench.jsonio import to_jsonable
        from workbench.sim.save import machine_info

        record = {**results, "machine": machine_info(),
                  "utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
                  "command": "benchmarks/campaign_efficiency.py "
                  + " ".join(sys.argv[1:] if argv is None else argv)}
        Path(args.out).write_text(json.dumps(to_jsonable(record), indent=1,
                                             allow_nan=False) + "\n")
    if args.json:
        json.dump(results, sys.stdout, indent=2)
        print()
    else:
        print(f"{n} runs of {args.duration:g} s ({scen.name}), {k} workers, "
              f"{os.cpu_count()} CPUs, load {load0[0]:.2f} -> {results['loadavg_after'][0]:.2f}")
        print(f"serial          {t_serial:.3f} s  ({results['serial_per_run_ms']:.2f} ms/run, "
              f"framework {results['serial_framework_overhead_ms']:.2f} ms/run, "
              f"cpu/run {results['serial_cpu_per_run_ms']:.2f} ms)")
        for name in modes:
            if name == "serial":
                continue
            r = results[name]
            print(f"{name:15s} {r['wall_s']:.3f} s  efficiency {r['efficiency']:.1%}  "
                  f"overhead/run {r['overhead_per_run_ms']:+.2f} ms  "
                  f"framework {r['framework_overhead_ms']:.2f} ms/run  "
                  f"cpu/run {r['cpu_per_run_ms']:.2f} ms  "
                  f"identical {r['identical_metrics']}")
    return 0 if all(same.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
