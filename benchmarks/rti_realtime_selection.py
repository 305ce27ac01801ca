"""The choice of the real-time berthing scheme's settings, on seeds 11-20 only.

Candidates, each one closed-loop run of ``esso-berthing-nmpc`` per seed with
``solver = "rti"``, ``rti_steps = 3``, ``compiled``, ``condensing = "full"``,
``move_blocking = [1, 2, 4, 8]`` and ``slack_blocking = "all"`` (the slack-blocked
scheme of ``docs/rti_berthing_slack_blocked.md``):

``slack-blocked``
    as is (``rti_tolerance = 0.002`` throughout);
``approach-0.01``, ``approach-1``
    ``rti_approach_tolerance`` 0.01 m or 1 m (a further QP in the approach only beyond
    that violation; 1 m: practically one QP per approach sample);
``approach-1-fused-check``
    ``approach-1`` with ``rti_fused_check`` (the step's recovery and constraint check as
    one compiled function).

The candidates run in turn per seed in one process, so their solve times are side by
side (CPU time of the solving thread, warm samples; the ratios to ``slack-blocked``
per seed are the machine-independent figures). Seeds 1-10 are never run here: they
score the chosen design (``benchmarks/rti_berthing.py``). Writes
``docs/rti_realtime_selection.json`` and ``.md``; not in CI (40 closed loops of 200 s).

Usage::

    .venv/bin/python benchmarks/rti_realtime_selection.py [--seeds 11-20] [--out docs]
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

BASE: dict[str, Any] = {"controller.solver": "rti", "controller.rti_steps": 3,
                        "controller.compiled": True, "controller.condensing": "full",
                        "controller.move_blocking": [1, 2, 4, 8],
                        "controller.slack_blocking": "all"}
CANDIDATES: dict[str, dict[str, Any]] = {
    "slack-blocked": {},
    "approach-0.01": {"controller.rti_approach_tolerance": 0.01},
    "approach-1": {"controller.rti_approach_tolerance": 1.0},
    "approach-1-fused-check": {"controller.rti_approach_tolerance": 1.0,
                               "controller.rti_fused_check": True},
}


def one(seed: int, overrides: dict[str, Any]) -> dict[str, Any]:
    """One closed loop: berthing figures, QPs per warm sample and the warm solve CPU."""
    from workbench.sim.engine import run
    from workbench.sim.scenario import load_scenario

    r = run(load_scenario(SCENARIO).with_overrides({**BASE, **overrides}), seed=seed)
    m = r.metrics
    fin, warm = solved_samples(r.log)  # warm: IPOPT (re)initialisations left out
    it = r.log.series("diag.iterations")[fin]
    cpu = r.log.series("diag.solve_cpu_s")[fin] * 1e3
    return {"seed": seed, "met": targets_met(r.status, m), **berthing_figures(m),
            "qps_per_sample_mean": float(np.mean(it[warm])),
            "two_or_more_qps": float(np.mean(it[warm] >= 2)),
            **warm_cpu_figures(cpu[warm])}


def main(argv: list[str] | None = None) -> int:
    """Run the candidates side by side on the seeds; write the JSON and Markdown."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="11-20")
    ap.add_argument("--out", default=str(ROOT / "docs"))
    args = ap.parse_args(argv)
    seeds = parse_seeds(args.seeds)
    refuse_scoring_seeds(ap, seeds, "selection")
    load0 = os.getloadavg()
    runs = {name: [] for name in CANDIDATES}
    for seed in seeds:
        for name, over in CANDIDATES.items():
            runs[name].append(one(seed, over))
    load1 = os.getloadavg()
    base = runs["slack-blocked"]
    summary = {}
    for name, rows in runs.items():
        ratio = [r["solve_cpu_ms_warm_median"] / b["solve_cpu_ms_warm_median"]
                 for r, b in zip(rows, base, strict=True)]
        summary[name] = {
            "met": sum(r["met"] for r in rows), "contacts": sum(r["contact"] for r in rows),
            "position_max_m": max(r["final_position_error_m"] for r in rows),
            "cpu_median_ms": [min(r["solve_cpu_ms_warm_median"] for r in rows),
                              max(r["solve_cpu_ms_warm_median"] for r in rows)],
            "within_2ms": sum(r["solve_cpu_ms_warm_median"] <= 2.0 for r in rows),
            "two_or_more_qps": [min(r["two_or_more_qps"] for r in rows),
                                max(r["two_or_more_qps"] for r in rows)],
            "ratio_to_slack_blocked_median": float(np.median(ratio))}
    doc = {"scenario": SCENARIO, "base": BASE, "candidates": CANDIDATES, "seeds": seeds,
           "targets": TARGETS, "runs": runs, "summary": summary,
           "machine": {"cpu_count": os.cpu_count(), "load_average_start": load0,
                       "load_average_end": load1}}
    out = Path(args.out)
    (out / "rti_realtime_selection.json").write_text(json.dumps(doc, indent=2) + "\n")
    md = [f"# Real-time berthing scheme: the choice on seeds {args.seeds}", "",
          f"`python benchmarks/rti_realtime_selection.py --seeds {args.seeds}`: "
          f"`{SCENARIO}`, the slack-blocked scheme (`solver = \"rti\"`, `rti_steps = 3`, "
          "`compiled`, `condensing = \"full\"`, `move_blocking = [1, 2, 4, 8]`, "
          "`slack_blocking = \"all\"`) and three candidates, in turn per seed in one "
          "process. Targets: final position within 0.06 m, heading within 2 deg, no "
          "contact, no safe stop; solve-time goal: median warm solve CPU at most 2 ms.",
          "", f"Machine: {os.cpu_count()} CPUs, shared; load average (1, 5, 15 min) "
          f"{', '.join(f'{v:.1f}' for v in load0)} at the start, "
          f"{', '.join(f'{v:.1f}' for v in load1)} at the end.", "",
          "| candidate | targets met | contacts | largest position (m) | solve CPU median, "
          "warm (ms) | seeds within 2 ms | share of samples with 2-3 QPs | CPU ratio to "
          "slack-blocked (median over seeds) |", "|---|---|---|---|---|---|---|---|"]
    for name, s in summary.items():
        md.append(f"| `{name}` | {s['met']} of {len(seeds)} | {s['contacts']} | "
                  f"{s['position_max_m']:.4f} | {s['cpu_median_ms'][0]:.2f}-"
                  f"{s['cpu_median_ms'][1]:.2f} | {s['within_2ms']} | "
                  f"{s['two_or_more_qps'][0]:.2f}-{s['two_or_more_qps'][1]:.2f} | "
                  f"{s['ratio_to_slack_blocked_median']:.2f} |")
    md += ["", "Per seed (position m / solve CPU median ms):", "",
           "| seed | " + " | ".join(f"`{n}`" for n in CANDIDATES) + " |",
           "|---|" + "---|" * len(CANDIDATES)]
    for i, seed in enumerate(seeds):
        md.append(f"| {seed} | " + " | ".join(
            f"{runs[n][i]['final_position_error_m']:.4f} / "
            f"{runs[n][i]['solve_cpu_ms_warm_median']:.2f}" for n in CANDIDATES) + " |")
    (out / "rti_realtime_selection.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    sys.exit(main())
