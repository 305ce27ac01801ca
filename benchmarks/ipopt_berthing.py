"""IPOPT in the berthing NMPC: variants of its settings against the scenario's, per seed.

``esso-berthing-nmpc`` with ``solver = "ipopt"`` and ``compiled = true``, run side by
side in one process per seed: each variant (overrides of the scenario, below) on
the same seed one after the other, so that a seed's variants share the machine's
load. Per run: the berthing figures against the targets of the tests and the
claims (final position within 0.06 m, heading within 2 deg, no quay contact, no
safe-stop fallback), the work per warm sample (IPOPT iterations: median, p95,
the share at the cap) and the solve CPU time of the solving thread per warm sample
(``diag.solve_cpu_s``: median, p95; the first, cold solve left out), failures and
inexact (capped, feasible) plans.

The variants up to ``h10-cap8`` were chosen on seeds 1-10; ``grid7`` (a non-uniform
shooting grid over the same 30 s horizon, ``controller.intervals``) was chosen on
seeds 11-20 and then scored on seeds 1-10 (``--chosen-on`` records which seeds chose
the variants run). The claims study scores seeds 101-110, which this script must
not be used on for choosing. Solve times are machine figures, reported with the load
average (1 min) at each run's start. Not in CI (two 200 s closed loops per seed);
``tests/test_berthing_closed_loop.py`` holds seeds 1-3 of the scenario.

Usage::

    .venv/bin/python benchmarks/ipopt_berthing.py [--seeds 1-10] [--jobs 2]
        [--variants scenario,grid7] [--chosen-on 11-20] [--out docs] [--page NAME]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from claims import parse_seeds  # noqa: E402 - the seed ranges as the claims script reads them

from benchmarks.berthing_study import (  # noqa: E402
    SCENARIO,
    TARGETS,
    berthing_figures,
    targets_met,
    warm_cpu_figures,
)

#: variants: overrides of the scenario. ``scenario``: as the file is (warm solves capped
#: at 15 iterations, a capped iterate used when feasible to 1e-4); ``acceptable-cap10``:
#: warm solves stop at IPOPT's acceptable level after one iteration there (``tol`` 1e-2,
#: constraints to 1e-3), cap 10, capped iterates used to 1e-3; ``approach-cap10``: the
#: same termination and cap in the approach only (target beyond ``reach``); ``acceptable``:
#: that termination at the cap of 15; ``h10-cap10`` / ``h10-cap8``: 10 intervals (20 s
#: horizon), cap 10 / 8 (a new compiled build: minutes, once per machine)
ACCEPTABLE = {"acceptable_iter": 1, "acceptable_tol": 1e-2, "acceptable_constr_viol_tol": 1e-3}
VARIANTS: dict[str, dict[str, Any]] = {
    "scenario": {},
    "acceptable-cap10": {"controller.max_iter": 10, "controller.inexact_tolerance": 1e-3,
                         "controller.ipopt_warm_options": ACCEPTABLE},
    "approach-cap10": {"controller.ipopt_approach_options": {**ACCEPTABLE, "max_iter": 10}},
    "acceptable": {"controller.ipopt_warm_options": ACCEPTABLE},
    "h10-cap10": {"controller.horizon": 10, "controller.max_iter": 10},
    "h10-cap8": {"controller.horizon": 10, "controller.max_iter": 8},
}
#: ``grid7``: 7 shooting intervals of 2, 2, 2, 4, 4, 8, 8 s over the same 30 s (15 of 2 s
#: in the scenario): the first three at the sample period, then longer ones, each
#: integrated with the scenario's RK4 step (a compiled build of its own)
VARIANTS["grid7"] = {"controller.intervals": [2.0, 2.0, 2.0, 4.0, 4.0, 8.0, 8.0]}
#: ``grid5``: 5 intervals of 2, 2, 4, 8, 14 s
VARIANTS["grid5"] = {"controller.intervals": [2.0, 2.0, 4.0, 8.0, 14.0]}
#: the 7-interval grid with the warm solves capped at 10, 8 or 6 iterations (a capped iterate
#: used when feasible to the scenario's 1e-4, else the shifted previous plan)
for _cap in (10, 8, 6):
    VARIANTS[f"grid7-cap{_cap}"] = {**VARIANTS["grid7"], "controller.max_iter": _cap}


def one(seed: int, variants: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """The closed loops of ``seed``, one per variant, in this process."""
    from workbench.sim.engine import run
    from workbench.sim.scenario import load_scenario

    rows = []
    for name, overrides in variants.items():
        sc = load_scenario(SCENARIO).with_overrides(
            {"controller.solver": "ipopt", "controller.compiled": True, **overrides})
        cap = int(sc.data["controller"]["max_iter"])
        load = os.getloadavg()[0]
        r = run(sc, seed=seed)
        m = r.metrics
        it = r.log.series("diag.iterations")
        solved = np.isfinite(it)
        it = it[solved][1:]  # the warm samples: the first (cold) solve left out
        cpu = r.log.series("diag.solve_cpu_s")[solved][1:] * 1e3
        iters = float(np.sum(it))
        rows.append({
            "seed": seed, "variant": name, "max_iter": cap,
            "targets_met": targets_met(r.status, m), **berthing_figures(m),
            "solver_failures": int(m["solver_failures"]),
            "inexact_solves_accepted": int(m.get("inexact_solves_accepted", -1)),
            "iterations_median": float(np.median(it)),
            "iterations_p95": float(np.percentile(it, 95)),
            "share_at_cap": float(np.mean(it >= cap)),
            **warm_cpu_figures(cpu),
            "solve_cpu_ms_per_iteration": float(np.sum(cpu) / iters) if iters else float("nan"),
            "load_average_1min": load,
        })
    return rows


def main(argv: list[str] | None = None) -> int:
    """Run the study, write the JSON and Markdown; exit 1 if a target is missed."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="1-10")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "docs"))
    ap.add_argument("--variants", default=",".join(VARIANTS),
                    help="comma-separated names of VARIANTS (the first is the baseline)")
    ap.add_argument("--page", default="ipopt_berthing",
                    help="name of the JSON and Markdown pages written in --out")
    ap.add_argument("--chosen-on", default=None,
                    help="seeds the variants' settings were chosen on (default: --seeds)")
    args = ap.parse_args(argv)
    seeds = parse_seeds(args.seeds)
    chosen_on = parse_seeds(args.chosen_on) if args.chosen_on else seeds
    held_out = not set(chosen_on) & set(seeds)
    chosen = {v: VARIANTS[v] for v in args.variants.split(",")}
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        rows = [r for rs in pool.map(one, seeds, [chosen] * len(seeds)) for r in rs]
    doc = {"scenario": SCENARIO, "seeds": seeds, "chosen_on": chosen_on, "targets": TARGETS,
           "variants": chosen, "runs": rows, "cpu_count": os.cpu_count(),
           "jobs": args.jobs}
    out = Path(args.out)
    if held_out:
        doc["held_out"] = True
    from workbench.sim.results import machine_info

    doc["machine"] = machine_info()  # the CPU and the versions the figures were measured with
    (out / f"{args.page}.json").write_text(json.dumps(doc, indent=2) + "\n")
    md = [f"# IPOPT berthing on seeds {args.seeds}: variants of its settings", "",
          f"`python benchmarks/ipopt_berthing.py --seeds {args.seeds} --jobs {args.jobs} "
          f"--variants {args.variants}"
          + (f" --chosen-on {args.chosen_on}" if args.chosen_on else "")
          + (f" --page {args.page}" if args.page != "ipopt_berthing" else "")
          + f"`: `{SCENARIO}`, IPOPT with `compiled = true`; per "
          "seed the variants (`VARIANTS` of the script) run one after the other in one "
          "process. Targets: final position within "
          "0.06 m, heading within 2 deg, no contact, no safe stop (margins: the target "
          "less the figure). "
          + (f"Chosen on seeds {args.chosen_on}: these seeds are held out. " if held_out
             else "Chosen on these seeds. ")
          + "Ratios: the variant's warm CPU over the first variant's on the same seed, "
          "in the same process. "
          "CPU: the solving thread per warm sample (the cold first solve left out); "
          "machine figures at the load average given (1 min, "
          f"{os.cpu_count()} CPUs, shared).", "",
          "| seed | variant | cap | targets | position (m) / margin | heading (deg) / margin "
          "| min clearance (m) | failures | inexact used | iterations median / p95 | at cap "
          "| CPU median / p95 (ms) | ratio median / p95 | CPU per iteration (ms) | load |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    first = next(iter(chosen))
    base = {r["seed"]: r for r in rows if r["variant"] == first}
    for r in sorted(rows, key=lambda r: (r["seed"], list(chosen).index(r["variant"]))):
        b = base[r["seed"]]
        ratio = (f"{r['solve_cpu_ms_warm_median'] / b['solve_cpu_ms_warm_median']:.2f} / "
                 f"{r['solve_cpu_ms_warm_p95'] / b['solve_cpu_ms_warm_p95']:.2f}")
        md.append(f"| {r['seed']} | {r['variant']} | {r['max_iter']} | "
                  f"{'met' if r['targets_met'] else 'MISSED'} | "
                  f"{r['final_position_error_m']:.4f} / "
                  f"{TARGETS['final_position_error_m'] - r['final_position_error_m']:+.4f} | "
                  f"{r['final_heading_error_deg']:.2f} / "
                  f"{TARGETS['final_heading_error_deg'] - r['final_heading_error_deg']:+.2f} | "
                  f"{r['min_quay_clearance_m']:.3f} | {r['solver_failures']} | "
                  f"{r['inexact_solves_accepted']} | {r['iterations_median']:g} / "
                  f"{r['iterations_p95']:g} | {100 * r['share_at_cap']:.0f} % | "
                  f"{r['solve_cpu_ms_warm_median']:.1f} / {r['solve_cpu_ms_warm_p95']:.1f} | "
                  f"{ratio} | {r['solve_cpu_ms_per_iteration']:.2f} | "
                  f"{r['load_average_1min']:.1f} |")
    md.append("")
    for v in chosen:
        sel = [r for r in rows if r["variant"] == v]
        p95 = [r["solve_cpu_ms_warm_p95"] for r in sel]
        ratio = [r["solve_cpu_ms_warm_p95"] / base[r["seed"]]["solve_cpu_ms_warm_p95"]
                 for r in sel]
        rmed = [r["solve_cpu_ms_warm_median"] / base[r["seed"]]["solve_cpu_ms_warm_median"]
                for r in sel]
        pos = min(TARGETS["final_position_error_m"] - r["final_position_error_m"] for r in sel)
        hdg = min(TARGETS["final_heading_error_deg"] - r["final_heading_error_deg"]
                  for r in sel)
        per_it = [r["solve_cpu_ms_per_iteration"]
                  / base[r["seed"]]["solve_cpu_ms_per_iteration"] for r in sel]
        md.append(f"- `{v}`: targets met on {sum(r['targets_met'] for r in sel)} of "
                  f"{len(sel)} (smallest margins {pos:+.4f} m, {hdg:+.2f} deg); warm CPU "
                  f"median {min(r['solve_cpu_ms_warm_median'] for r in sel):.1f}-"
                  f"{max(r['solve_cpu_ms_warm_median'] for r in sel):.1f} ms, p95 "
                  f"{min(p95):.1f}-{max(p95):.1f} ms (goal: at most 20 ms); per seed "
                  f"median {min(rmed):.2f}-{max(rmed):.2f} (geometric mean "
                  f"{float(np.exp(np.mean(np.log(rmed)))):.2f}), p95 "
                  f"{min(ratio):.2f}-{max(ratio):.2f} (geometric mean "
                  f"{float(np.exp(np.mean(np.log(ratio)))):.2f}), CPU per iteration "
                  f"{min(per_it):.2f}-{max(per_it):.2f} (geometric mean "
                  f"{float(np.exp(np.mean(np.log(per_it)))):.2f}) times `{first}`'s.")
    (out / f"{args.page}.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    return 0 if all(r["targets_met"] for r in rows if r["variant"] == first) else 1


if __name__ == "__main__":
    sys.exit(main())
