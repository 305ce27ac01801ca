"""The real-time berthing scheme on seeds 1-10: targets, contact and work per sample.

``esso-berthing-nmpc`` with ``solver = "rti"`` and the scenario's ``rti_steps`` and
``rti_tolerance`` (a Gauss-Newton SQP step per sample, a further one, at most
``rti_steps`` in all, only while the nonlinear constraints are violated beyond the
tolerance), against the berthing targets of the tests and the claims: final
position within 0.02 L = 0.06 m, heading within 2 deg, no quay contact, no
safe-stop fallback. The tolerance was set on seeds 3, 4 and 6 (the output names
them), so those seeds are not held out.

The work per sample is the number of QPs (machine-independent); the solve times
(wall and CPU of the solving thread) are machine figures, reported with the load
average. Writes ``docs/rti_berthing.json`` and ``docs/rti_berthing.md``; not in CI
(ten 200 s closed loops): ``tests/test_berthing_closed_loop.py`` holds seeds 1-3.

Usage::

    .venv/bin/python benchmarks/rti_berthing.py [--seeds 1-10] [--jobs 2]
        [--rti-steps 3] [--out docs] [--compiled] [--condensing full]
        [--move-blocking 1,2,4,8] [--slack-blocking all]
        [--approach-tolerance 1] [--fused-check] [--reject-early-stopped]
        [--terminal-tolerance 0.05]

The real-time scheme (``--compiled --condensing full --move-blocking 1,2,4,8
--slack-blocking all --approach-tolerance 1 --fused-check``) writes
``docs/rti_berthing_realtime.json`` and ``.md``, with each seed's margin to the
targets and to the 2 ms median solve time. With ``--reject-early-stopped`` on top
(``controller.rti_reject_early_stopped``; chosen on seeds 11-40 by
``benchmarks/rti_guard_selection.py``) it is the guarded real-time scheme: seeds 1-10
write ``docs/rti_berthing_guarded.json`` and ``.md``, other seeds
``rti_berthing_guarded_<first>_<last>``. ``--terminal-tolerance`` overrides the
position entry of ``controller.terminal_tolerance`` (m).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from concurrent.futures import ProcessPoolExecutor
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
    solved_samples,
    targets_met,
    warm_cpu_figures,
)
from benchmarks.claims import parse_seeds  # noqa: E402 - the seed ranges as the claims script reads them
from workbench.sim.results import machine_info  # noqa: E402

#: the schemes built on this one, each with its own page written by this script (the
#: figures are there and in the README's berthing table, never typed here)
SCHEMES = (
    "The schemes built on this one, each scored on its own page by this script with the "
    "flags named there (the README's `claims:berthing-schemes` table sets this scheme, "
    "the guarded one and IPOPT side by side):",
    "",
    "- `condensing = \"full\"`: each QP condensed to the controls and solved dense "
    "([rti_berthing_condensed.md](rti_berthing_condensed.md));",
    "- `move_blocking = [1, 2, 4, 8]` and `compiled = true` on top: the condensed QP built "
    "by one compiled function, each input's step held over blocks of stages "
    "([rti_berthing_blocked.md](rti_berthing_blocked.md));",
    "- `slack_blocking = \"all\"` on top: the speed and keep-out margin slacks held over "
    "the blocks too ([rti_berthing_slack_blocked.md](rti_berthing_slack_blocked.md));",
    "- the real-time scheme on top (`rti_approach_tolerance = 1`, `rti_fused_check`; chosen "
    "on seeds 11-20, [rti_realtime_selection.md](rti_realtime_selection.md)): "
    "[rti_berthing_realtime.md](rti_berthing_realtime.md);",
    "- the guarded real-time scheme (`rti_reject_early_stopped` on top, "
    "`controllers.nmpc.factory.GUARDED_REALTIME`; chosen on seeds 11-40, "
    "[rti_guard_selection.md](rti_guard_selection.md)): seeds 1-10 "
    "([rti_berthing_guarded.md](rti_berthing_guarded.md)) and held-out seeds 201-210 "
    "([rti_berthing_guarded_201_210.md](rti_berthing_guarded_201_210.md)).",
)

def one(seed: int, steps: int, compiled: bool = False,
        condensing: str = "none", move_blocking: list[int] | None = None,
        slack_blocking: str = "none", approach_tolerance: float | None = None,
        fused_check: bool = False, reject_early_stopped: bool = False,
        terminal_tolerance: float | None = None) -> dict[str, Any]:
    """One closed-loop run of the real-time scheme; its berthing and work figures
    (``compiled``: the QP data as generated C, ``controller.compiled``;
    ``condensing``: ``controller.condensing``; ``move_blocking``:
    ``controller.move_blocking``; ``slack_blocking``: ``controller.slack_blocking``;
    ``approach_tolerance``: ``controller.rti_approach_tolerance``, m;
    ``fused_check``: ``controller.rti_fused_check``; ``reject_early_stopped``:
    ``controller.rti_reject_early_stopped``; ``terminal_tolerance``: the position
    entry of ``controller.terminal_tolerance``, m)."""
    from workbench.sim.engine import run
    from workbench.sim.scenario import load_scenario

    over: dict[str, Any] = {"controller.solver": "rti", "controller.rti_steps": steps,
                            "controller.compiled": compiled,
                            "controller.condensing": condensing}
    if move_blocking is not None:
        over["controller.move_blocking"] = move_blocking
    if slack_blocking != "none":
        over["controller.slack_blocking"] = slack_blocking
    if approach_tolerance is not None:
        over["controller.rti_approach_tolerance"] = approach_tolerance
    if fused_check:
        over["controller.rti_fused_check"] = True
    if reject_early_stopped:
        over["controller.rti_reject_early_stopped"] = True
    if terminal_tolerance is not None:
        tt = list(load_scenario(SCENARIO).data["controller"]["terminal_tolerance"])
        over["controller.terminal_tolerance"] = [terminal_tolerance, *tt[1:]]
    sc = load_scenario(SCENARIO).with_overrides(over)
    r = run(sc, seed=seed)
    m = r.metrics
    solved, warm = solved_samples(r.log)  # ~warm: IPOPT (re)initialisations
    it = r.log.series("diag.iterations")[solved]
    init = ~warm
    cpu = r.log.series("diag.solve_cpu_s")
    cpu = cpu[np.isfinite(cpu)] * 1e3
    return {
        "seed": seed, "status": r.status, **berthing_figures(m, extra=("final_speed_mps",)),
        "solver_failures": int(m["solver_failures"]),
        "inexact_solves_accepted": int(m.get("inexact_solves_accepted", 0)),
        "qps_per_sample_median": float(np.median(it[warm])),
        "qps_per_sample_mean": float(np.mean(it[warm])),
        "ipopt_initialisations": int(init.sum()),
        "solve_time_ms": dict(m["solve_time_ms"]),
        "solve_cpu_ms_median": float(np.median(cpu)),
        **warm_cpu_figures(cpu[warm]),
    }


def _margins(rows: list[dict[str, Any]], goal_ms: float = 2.0) -> list[str]:
    """Lines of the margin of each seed to each target (target less the figure: > 0
    where it is met) and to the solve-time goal (median warm solve CPU at most
    ``goal_ms``)."""
    out = ["", f"Margins (target less figure; > 0: met): position 0.06 m, heading 2 deg, "
           f"min clearance 0 m (contact), median warm solve CPU {goal_ms:g} ms; safe stops "
           "(target 0) as counted.", "",
           "| seed | position (m) | heading (deg) | clearance (m) | safe stops | solve CPU "
           "median (ms) |", "|---|---|---|---|---|---|"]
    for r in rows:
        dp = TARGETS["final_position_error_m"] - r["final_position_error_m"]
        dh = TARGETS["final_heading_error_deg"] - r["final_heading_error_deg"]
        out.append(f"| {r['seed']} | {dp:+.4f} | {dh:+.2f} | "
                   f"{r['min_quay_clearance_m']:+.4f} | {r['fallback_stop']} | "
                   f"{goal_ms - r['solve_cpu_ms_warm_median']:+.2f} |")
    within = sum(r["solve_cpu_ms_warm_median"] <= goal_ms for r in rows)
    out += ["", f"Median warm solve CPU within {goal_ms:g} ms on {within} of {len(rows)} seeds "
            f"(largest {max(r['solve_cpu_ms_warm_median'] for r in rows):.2f} ms)."]
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the study, write the JSON and Markdown; exit 1 if a target is missed."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="1-10")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--rti-steps", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "docs"))
    ap.add_argument("--compiled", action="store_true",
                    help="QP data and constraints as generated C (built once per machine)")
    ap.add_argument("--condensing", default="none", choices=("none", "full"),
                    help="controller.condensing: 'full' solves each QP condensed, dense "
                    "(writes rti_berthing_condensed.json and .md)")
    ap.add_argument("--move-blocking", default=None,
                    help="controller.move_blocking, e.g. 1,2,4,8 (with --condensing full; "
                    "writes rti_berthing_blocked.json and .md)")
    ap.add_argument("--slack-blocking", default="none", choices=("none", "speed", "all"),
                    help="controller.slack_blocking: the slacks' values held over the same "
                    "blocks (with --move-blocking; writes rti_berthing_slack_blocked.json "
                    "and .md)")
    ap.add_argument("--approach-tolerance", type=float, default=None,
                    help="controller.rti_approach_tolerance, m: the tolerance of the further "
                    "QPs during the approach (writes rti_berthing_realtime.json and .md)")
    ap.add_argument("--fused-check", action="store_true",
                    help="controller.rti_fused_check: the step's recovery and constraint "
                    "check as one function (with --move-blocking)")
    ap.add_argument("--reject-early-stopped", action="store_true",
                    help="controller.rti_reject_early_stopped: a QP stopped early is a "
                    "failed step (writes rti_berthing_guarded.json and .md)")
    ap.add_argument("--terminal-tolerance", type=float, default=None,
                    help="position entry of controller.terminal_tolerance, m")
    args = ap.parse_args(argv)
    if args.slack_blocking != "none" and args.move_blocking is None:
        ap.error("--slack-blocking needs --move-blocking")
    if args.fused_check and args.move_blocking is None:
        ap.error("--fused-check needs --move-blocking")
    seeds = parse_seeds(args.seeds)
    blocking = None if args.move_blocking is None else [
        int(b) for b in args.move_blocking.split(",")]
    load0 = os.getloadavg()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        rows = list(pool.map(one, seeds, [args.rti_steps] * len(seeds),
                             [args.compiled] * len(seeds), [args.condensing] * len(seeds),
                             [blocking] * len(seeds), [args.slack_blocking] * len(seeds),
                             [args.approach_tolerance] * len(seeds),
                             [args.fused_check] * len(seeds),
                             [args.reject_early_stopped] * len(seeds),
                             [args.terminal_tolerance] * len(seeds)))
    load1 = os.getloadavg()
    met = [targets_met(r["status"], r) for r in rows]
    from workbench.sim.scenario import load_scenario

    ctl = load_scenario(SCENARIO).data["controller"]
    doc = {"scenario": SCENARIO, "solver": "rti", "rti_steps": args.rti_steps,
           "compiled": args.compiled, "condensing": args.condensing,
           "move_blocking": blocking, "slack_blocking": args.slack_blocking,
           "rti_tolerance": ctl.get("rti_tolerance"), "seeds": seeds,
           "rti_approach_tolerance": args.approach_tolerance,
           "rti_fused_check": args.fused_check,
           "rti_reject_early_stopped": args.reject_early_stopped,
           "terminal_position_tolerance": args.terminal_tolerance,
           "chosen_on": [3, 4, 6], "targets": TARGETS, "runs": rows, "all_met": all(met),
           "contacts": sum(r["contact"] for r in rows),
           "machine": {"cpu": platform.processor() or platform.machine(),
                       "cpu_count": os.cpu_count(), "load_average_start": load0,
                       "load_average_end": load1, "jobs": args.jobs,
                       # the CPU model and the versions the figures were measured with
                       "info": machine_info()}}
    out = Path(args.out)
    stem = "rti_berthing" if args.condensing == "none" else "rti_berthing_condensed"
    cond_text = ' and `condensing = "full"`' if args.condensing == "full" else ""
    if blocking is not None:
        stem = "rti_berthing_blocked"
        cond_text += f" and `move_blocking = {blocking}`"
    if args.slack_blocking != "none":
        stem = "rti_berthing_slack_blocked"
        cond_text += f" and `slack_blocking = \"{args.slack_blocking}\"`"
    chosen = "The tolerance was chosen on seeds 3, 4 and 6."
    if args.approach_tolerance is not None or args.fused_check:
        stem = "rti_berthing_realtime"
        doc["chosen_on"] = {"rti_tolerance": [3, 4, 6],
                            "rti_approach_tolerance, rti_fused_check": list(range(11, 21))}
        if args.approach_tolerance is not None:
            cond_text += f" and `rti_approach_tolerance = {args.approach_tolerance:g}`"
        if args.fused_check:
            cond_text += " and `rti_fused_check = true`"
        chosen += (" The approach tolerance and the fused check were chosen on seeds 11-20 "
                   "(against 0.01 m and none: docs/rti_realtime_selection.md), "
                   "so seeds 1-10 are held out for them.")
    if args.reject_early_stopped:
        stem = "rti_berthing_guarded"
        if seeds != list(range(1, 11)):
            stem += f"_{seeds[0]}_{seeds[-1]}"
        doc["chosen_on"]["rti_reject_early_stopped"] = list(range(11, 41))
        cond_text += " and `rti_reject_early_stopped = true`"
        chosen += (" The rejection of early-stopped QPs was chosen on seeds 11-40 "
                   "(benchmarks/rti_guard_selection.py, docs/rti_guard_selection.md).")
        if seeds == list(range(1, 11)):
            chosen += (" Seeds 1-10 were seen once before with the real-time scheme without "
                       "it (docs/rti_berthing_realtime.md: seed 4 ended 0.0709 m from the "
                       "berth); they informed no setting of this scheme.")
        else:
            chosen += " These seeds were used by no one before: held out."
    if args.terminal_tolerance is not None:
        cond_text += (f" and the terminal position tolerance {args.terminal_tolerance:g} m")
    (out / f"{stem}.json").write_text(json.dumps(doc, indent=2) + "\n")
    sb_flag = f" --slack-blocking {args.slack_blocking}" if args.slack_blocking != "none" else ""
    if args.approach_tolerance is not None:
        sb_flag += f" --approach-tolerance {args.approach_tolerance:g}"
    if args.fused_check:
        sb_flag += " --fused-check"
    if args.reject_early_stopped:
        sb_flag += " --reject-early-stopped"
    if args.terminal_tolerance is not None:
        sb_flag += f" --terminal-tolerance {args.terminal_tolerance:g}"
    md = ["# Real-time berthing scheme on seeds " f"{seeds[0]}-{seeds[-1]}", "",
          f"`python benchmarks/rti_berthing.py --seeds {args.seeds} --jobs {args.jobs} "
          f"--rti-steps {args.rti_steps}{' --compiled' if args.compiled else ''}"
          f"{' --condensing full' if args.condensing == 'full' else ''}"
          f"{f' --move-blocking {args.move_blocking}' if blocking else ''}"
          f"{sb_flag}`: "
          f"`{SCENARIO}` with `solver = \"rti\"`"
          f"{' and `compiled = true`' if args.compiled else ''}"
          f"{cond_text}, at most "
          f"{args.rti_steps} QPs per sample, a further one only while the nonlinear "
          f"constraints are violated by more than `rti_tolerance = "
          f"{ctl.get('rti_tolerance')}`. Targets: final position within 0.06 m (0.02 L), "
          f"heading within 2 deg, no contact, no safe stop. {chosen}", "",
          f"Machine: {os.cpu_count()} CPUs, shared; load average (1, 5, 15 min) "
          f"{', '.join(f'{v:.1f}' for v in load0)} at the start, "
          f"{', '.join(f'{v:.1f}' for v in load1)} at the end; {args.jobs} runs at a time. "
          "Wall times on a loaded machine include the waits for a core; the CPU time "
          "of the solving thread and the QPs per sample are the figures to compare.", "",
          "| seed | position (m) | heading (deg) | min clearance (m) | contact | failures "
          "| QPs/sample median (mean) | solve wall median / p95 (ms) | solve CPU median, "
          "warm (ms) | solve CPU p95, warm (ms) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        st = r["solve_time_ms"]
        md.append(f"| {r['seed']} | {r['final_position_error_m']:.4f} | "
                  f"{r['final_heading_error_deg']:.2f} | {r['min_quay_clearance_m']:.4f} | "
                  f"{'yes' if r['contact'] else 'no'} | {r['solver_failures']} | "
                  f"{r['qps_per_sample_median']:g} ({r['qps_per_sample_mean']:.2f}) | "
                  f"{st['median']:.1f} / {st['p95']:.1f} | {r['solve_cpu_ms_warm_median']:.2f} | "
                  f"{r['solve_cpu_ms_warm_p95']:.2f} |")
    md += ["", f"All targets met on {sum(met)} of {len(rows)} seeds; contact in "
           f"{doc['contacts']} of {len(rows)}."]
    if stem.startswith(("rti_berthing_realtime", "rti_berthing_guarded")):
        md += _margins(rows)
    if stem == "rti_berthing":
        md += ["", *SCHEMES]
    (out / f"{stem}.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    return 0 if all(met) else 1


if __name__ == "__main__":
    sys.exit(main())
