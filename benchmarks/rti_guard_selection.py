"""Why the real-time berthing scheme misses late, and the choice of its fix, on seeds 11-40.

The real-time scheme of ``docs/rti_berthing_realtime.md`` (``solver = "rti"``,
``rti_steps = 3``, ``compiled``, ``condensing = "full"``, ``move_blocking = [1, 2, 4,
8]``, ``slack_blocking = "all"``, ``rti_approach_tolerance = 1``, ``rti_fused_check``)
and candidates, each one closed-loop run of ``esso-berthing-nmpc`` per seed, in turn per
seed in one process (solve times side by side: CPU time of the solving thread, warm
samples):

``realtime``
    as is;
``reject-early-stopped``
    ``rti_reject_early_stopped = true``: a QP whose interior-point solver stopped early
    (the sparse HPIPM QP a dense qpOASES failure falls back to) is a failed step, never
    the plan;
``reject-terminal-0.03``
    that, and the terminal set's position tolerance 0.03 m instead of the scenario's
    0.05 m (``terminal_tolerance``; a parameter of the problem, no new build).

The diagnosis reads each run's log: the samples whose plan came from an early-stopped
QP (``diag.inexact``) in the final phase and the plan's cost there against the median
final-phase cost; the largest distance of the ship (true state) from the berth after it
first came within the 0.06 m target, and when; the largest propeller and thruster
commands after that; the bias estimate at the end; QPs per final-phase sample. The
IPOPT scheme (the scenario as is) runs on the seeds where ``realtime`` ends beyond 0.05
m, with the same figures. Seeds 1-10 and 201-210 are never run here: they score the
chosen design (``benchmarks/rti_berthing.py``). Writes ``docs/rti_guard_selection.json``
and ``.md``; not in CI (about 100 closed loops of 200 s).

Usage::

    .venv/bin/python benchmarks/rti_guard_selection.py [--seeds 11-40] [--out docs]
        [--from-json]

``--from-json`` writes the page again from ``docs/rti_guard_selection.json`` (the runs
as stored) without running anything.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.berthing_study import (  # noqa: E402
    SCENARIO,
    TARGETS,
    berthing_figures,
    refuse_scoring_seeds,
    solved_samples,
    targets_met,
    warm_cpu_figures,
)
from benchmarks.claims import parse_seeds  # noqa: E402

REALTIME: dict[str, Any] = {"controller.solver": "rti", "controller.rti_steps": 3,
                            "controller.compiled": True, "controller.condensing": "full",
                            "controller.move_blocking": [1, 2, 4, 8],
                            "controller.slack_blocking": "all",
                            "controller.rti_approach_tolerance": 1.0,
                            "controller.rti_fused_check": True}
CANDIDATES: dict[str, dict[str, Any]] = {
    "realtime": dict(REALTIME),
    "reject-early-stopped": {**REALTIME, "controller.rti_reject_early_stopped": True},
    "reject-terminal-0.03": {**REALTIME, "controller.rti_reject_early_stopped": True,
                             "controller.terminal_tolerance": [0.03, 2.0, 0.01]},
}
#: seeds whose ``realtime`` run ends beyond this (m) are run with IPOPT as well
CLOSE = 0.05


def one(seed: int, overrides: dict[str, Any]) -> dict[str, Any]:
    """One closed loop: berthing figures, solve CPU and the final-phase diagnosis."""
    from workbench.sim.engine import run
    from workbench.sim.scenario import load_scenario

    r = run(load_scenario(SCENARIO).with_overrides(overrides), seed=seed)
    m, log = r.metrics, r.log
    it = log.series("diag.iterations")
    fin, warm = solved_samples(log)  # warm: IPOPT (re)initialisations left out
    tc = log.time[fin]
    final = log.series("diag.approach_mode")[fin] == 0.0
    cpu = log.series("diag.solve_cpu_s")[fin] * 1e3
    inexact = log.series("diag.inexact")[fin] == 1.0
    cost = log.series("diag.cost")[fin]
    t = log.time
    dist = np.hypot(log.state("x"), log.state("y"))  # the berth is the origin
    inside = np.flatnonzero(dist <= TARGETS["final_position_error_m"])
    k_in = int(inside[0]) if inside.size else len(t) - 1
    k_max = k_in + int(np.argmax(dist[k_in:]))
    after = t >= t[k_in]
    thrust = {n: float(np.max(np.abs(log.series(f"cmd.{n}")[after])))
              for n in ("n", "n_bt", "n_st")}
    # saturation: final-phase samples with a propeller or thruster command within 1 % of
    # a bound of the plant that ran
    lo, hi = (np.asarray(b, dtype=float) for b in r.plant.input_bounds())
    names = list(r.plant.input_names)
    sat = np.zeros(int(fin.sum()), dtype=bool)
    for nm in ("n", "n_bt", "n_st"):
        i = names.index(nm)
        c = log.series(f"cmd.{nm}")[fin]
        sat |= (c >= hi[i] - 0.01 * (hi[i] - lo[i])) | (c <= lo[i] + 0.01 * (hi[i] - lo[i]))
    plan_term = log.series("diag.terminal_position_error_m")[fin]
    fcost = cost[final & np.isfinite(cost)]
    return {"seed": seed, "met": targets_met(r.status, m), **berthing_figures(m),
            "solver_failures": int(m["solver_failures"]),
            "early_stopped_final_s": tc[inexact & final].tolist(),
            "early_stopped_cost": cost[inexact & final].tolist(),
            "early_stopped_plan_terminal_m": plan_term[inexact & final].tolist(),
            "plan_terminal_final_median_m": float(np.nanmedian(plan_term[final])),
            "saturated_final_share": float(np.mean(sat[final])),
            "final_cost_median": float(np.median(fcost)) if fcost.size else float("nan"),
            "first_within_target_s": float(t[k_in]),
            "largest_distance_after_m": float(dist[k_max]),
            "largest_distance_at_s": float(t[k_max]),
            "largest_command_after": thrust,
            "bias_end": [float(log.series(f"diag.bias_{c}")[fin][-1]) for c in "uvr"],
            "qps_per_final_sample_mean": float(np.mean(it[fin][warm & final])),
            **warm_cpu_figures(cpu[warm])}


def main(argv: list[str] | None = None) -> int:
    """Run the candidates side by side on the seeds; write the JSON and Markdown."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="11-40")
    ap.add_argument("--out", default=str(ROOT / "docs"))
    ap.add_argument("--from-json", action="store_true",
                    help="write the page from the stored JSON, run nothing")
    args = ap.parse_args(argv)
    out = Path(args.out)
    if args.from_json:
        doc = json.loads((out / "rti_guard_selection.json").read_text())
        write_page(doc, out)
        return 0
    seeds = parse_seeds(args.seeds)
    refuse_scoring_seeds(ap, seeds, "selection", ((1, 10), (201, 210)))
    load0 = os.getloadavg()
    runs: dict[str, list[dict[str, Any]]] = {name: [] for name in CANDIDATES}
    for seed in seeds:
        for name, over in CANDIDATES.items():
            runs[name].append(one(seed, over))
    close = [r["seed"] for r in runs["realtime"] if r["final_position_error_m"] > CLOSE]
    ipopt = [one(s, {}) for s in close]
    load1 = os.getloadavg()
    base = runs["realtime"]
    summary = {}
    for name, rows in runs.items():
        ratio = [r["solve_cpu_ms_warm_median"] / b["solve_cpu_ms_warm_median"]
                 for r, b in zip(rows, base, strict=True)]
        pos = [r["final_position_error_m"] for r in rows]
        summary[name] = {
            "met": sum(r["met"] for r in rows), "contacts": sum(r["contact"] for r in rows),
            "safe_stops": sum(r["fallback_stop"] for r in rows),
            "position_max_m": max(pos), "position_median_m": float(np.median(pos)),
            "beyond_0.05_m": sum(p > CLOSE for p in pos),
            "early_stopped_final": sum(len(r["early_stopped_final_s"]) for r in rows),
            "cpu_median_ms": [min(r["solve_cpu_ms_warm_median"] for r in rows),
                              max(r["solve_cpu_ms_warm_median"] for r in rows)],
            "within_2ms": sum(r["solve_cpu_ms_warm_median"] <= 2.0 for r in rows),
            "ratio_to_realtime_median": float(np.median(ratio))}
    doc = {"scenario": SCENARIO, "candidates": CANDIDATES, "seeds": seeds, "targets": TARGETS,
           "runs": runs, "ipopt": ipopt, "summary": summary,
           "machine": {"cpu_count": os.cpu_count(), "load_average_start": load0,
                       "load_average_end": load1}}
    (out / "rti_guard_selection.json").write_text(json.dumps(doc, indent=2) + "\n")
    write_page(doc, out)
    return 0


def write_page(doc: dict[str, Any], out: Path) -> None:
    """``rti_guard_selection.md`` from the study's document (``main``'s JSON)."""
    seeds, runs, summary, ipopt = doc["seeds"], doc["runs"], doc["summary"], doc["ipopt"]
    base = runs["realtime"]
    load0, load1 = doc["machine"]["load_average_start"], doc["machine"]["load_average_end"]
    names = list(doc["candidates"])
    seed_text = f"{seeds[0]}-{seeds[-1]}"
    n = len(seeds)
    md = [f"# Real-time berthing scheme: the late miss and its fix, chosen on seeds {seed_text}",
          "", f"`python benchmarks/rti_guard_selection.py --seeds {seed_text}`: `{SCENARIO}`, "
          "the real-time scheme (docs/rti_berthing_realtime.md) and two candidates, in turn "
          "per seed in one process; IPOPT (the scenario as is) on the seeds where the "
          f"real-time scheme ends beyond {CLOSE} m. Targets: final position within 0.06 m, "
          "heading within 2 deg, no contact, no safe stop; solve-time goal: median warm "
          "solve CPU at most 2 ms. Seeds 1-10 and 201-210 are not run here.", "",
          f"Machine: {doc['machine']['cpu_count']} CPUs, shared; load average (1, 5, 15 min) "
          f"{', '.join(f'{v:.1f}' for v in load0)} at the start, "
          f"{', '.join(f'{v:.1f}' for v in load1)} at the end.", "",
          "| candidate | targets met | contacts | safe stops | final position median / "
          "largest (m) | seeds beyond 0.05 m | early-stopped QPs used (final phase) | solve "
          "CPU median, warm (ms) | seeds within 2 ms | CPU ratio to realtime (median over "
          "seeds) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for name, s in summary.items():
        md.append(f"| `{name}` | {s['met']} of {n} | {s['contacts']} | {s['safe_stops']} | "
                  f"{s['position_median_m']:.4f} / {s['position_max_m']:.4f} | "
                  f"{s['beyond_0.05_m']} | {s['early_stopped_final']} | "
                  f"{s['cpu_median_ms'][0]:.2f}-{s['cpu_median_ms'][1]:.2f} | "
                  f"{s['within_2ms']} | {s['ratio_to_realtime_median']:.2f} |")
    best = min(summary, key=lambda c: (-summary[c]["met"], summary[c]["contacts"],
                                       summary[c]["safe_stops"], summary[c]["position_max_m"]))
    md += ["", f"Chosen (the most seeds with every target met, then no contact, no safe "
           f"stop, then the smallest largest final position): `{best}`."]
    md += ["", "Diagnosis, per seed (`realtime`): the final-phase samples whose plan was "
           "inexact (the real-time scheme: from an early-stopped QP; IPOPT: a solve "
           "stopped at its iteration cap with a feasible iterate), with time s and the "
           "plan's cost against the median final-phase cost and the plan's terminal "
           "distance from the berth (m; the terminal set is 0.05 m, soft); the largest "
           "distance "
           "from the berth after the ship first "
           "came within 0.06 m (m, at s), the largest commands after that (propeller, bow "
           "and stern thruster, rps), the share of final-phase samples with a propeller "
           "or thruster command within 1 % of its bound, the median over the final phase "
           "of the plan's terminal distance from the berth (the plan; the final position "
           "is the plant), QPs per final-phase sample; the same for IPOPT on "
           f"the seeds beyond {CLOSE} m.", "",
           "| seed | scheme | final position (m) | inexact plans (s: cost / median, plan "
           "terminal) | first within 0.06 m (s) | largest distance after (m, s) | largest "
           "n, n_bt, n_st after (rps) | saturated share | plan terminal median (m) | bias "
           "u', v' at the end (m/s^2) | QPs or iterations per final-phase sample |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]

    def row(r: dict[str, Any], scheme: str) -> str:
        es = ", ".join(f"{t:.0f}: {c:.3g} / {r['final_cost_median']:.3g}, {d:.3f} m"
                       for t, c, d in zip(r["early_stopped_final_s"], r["early_stopped_cost"],
                                          r["early_stopped_plan_terminal_m"], strict=True)
                       ) or "none"
        c = r["largest_command_after"]
        return (f"| {r['seed']} | {scheme} | {r['final_position_error_m']:.4f} | {es} | "
                f"{r['first_within_target_s']:.0f} | {r['largest_distance_after_m']:.3f}, "
                f"{r['largest_distance_at_s']:.0f} | {c['n']:.1f}, {c['n_bt']:.1f}, "
                f"{c['n_st']:.1f} | {r['saturated_final_share']:.2f} | "
                f"{r['plan_terminal_final_median_m']:.4f} | "
                f"{r['bias_end'][0]:+.4f}, {r['bias_end'][1]:+.4f} | "
                f"{r['qps_per_final_sample_mean']:.2f} |")
    by_seed = {r["seed"]: r for r in ipopt}
    for r in base:
        md.append(row(r, "realtime"))
        if r["seed"] in by_seed:
            md.append(row(by_seed[r["seed"]], "ipopt"))
    md += ["", "Per seed (position m / solve CPU median ms):", "",
           "| seed | " + " | ".join(f"`{c}`" for c in names) + " |",
           "|---|" + "---|" * len(names)]
    for i, seed in enumerate(seeds):
        md.append(f"| {seed} | " + " | ".join(
            f"{runs[c][i]['final_position_error_m']:.4f} / "
            f"{runs[c][i]['solve_cpu_ms_warm_median']:.2f}" for c in names) + " |")
    (out / "rti_guard_selection.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    sys.exit(main())
