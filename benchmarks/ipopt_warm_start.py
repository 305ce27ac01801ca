"""Why IPOPT's warm solves in the berthing NMPC stop at their iteration cap: a replay study.

``esso-berthing-nmpc`` with ``solver = "ipopt"``, ``compiled = true`` and the
7-interval grid of ``benchmarks/ipopt_berthing.py`` (``grid7``), one closed loop per
seed. Every warm solve of the run (the problem, the shifted guess, the multipliers it
started from) is recorded and then solved again, in the same process, from other
starting points:

``as run``
    the solve of the closed loop (cap 15, the scenario's): iterations, thread CPU,
    and the share of that CPU spent in IPOPT's NLP functions (``t_proc_nlp_*`` of
    its statistics; the rest is IPOPT itself: the KKT factorisations by MUMPS, the
    barrier update, the line search);
``cap 200``
    the same start with a cap of 200: how many iterations it needs to converge;
``converged multipliers``
    the shifted guess with the multipliers of that converged solution (cap 15):
    whether the multipliers of the start are what costs the iterations;
``converged primal``
    a point 0.1 % of the way from the converged solution back to the shifted guess,
    with its multipliers: the least a warm solve can take;
``converged primal, run's multipliers``
    the same near-converged point with the multipliers the run started from: whether
    a good primal start alone is enough;
``RTI predictor``
    one Gauss-Newton SQP step (the scenario's sparse HPIPM QP, as ``solver = "rti"``)
    from the shifted guess, then IPOPT (cap 15) from its result: the predictor's CPU
    is counted in the solve's;
``no iteration``
    the start as run with IPOPT's ``max_iter = 0``: the fixed cost of a call (IPOPT's
    set-up, the first evaluations, the interface), not a usable plan;
``SPRAL``
    the start as run with the other sparse symmetric indefinite solver of this IPOPT
    build (``linear_solver = "spral"``) in place of MUMPS;
``MUMPS unscaled``
    the start as run with MUMPS's scaling off (``mumps_scaling = 0``,
    ``mumps_permuting_scaling = 0``).

The closed loop chooses nothing here; nothing is tuned. Seeds 101-110 (the claims
study) are refused; the default 11-13 are selection seeds of the other studies.
Solve times are machine figures (thread CPU of the solving thread), reported with
the load average. Not in CI (a closed loop and about 500 replayed solves per seed).

Usage::

    .venv/bin/python benchmarks/ipopt_warm_start.py [--seeds 11-13] [--out docs]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from berthing_study import SCENARIO, refuse_scoring_seeds  # noqa: E402 - shared pieces
from claims import parse_seeds  # noqa: E402 - the seed ranges as the claims script reads them

GRID7 = [2.0, 2.0, 2.0, 4.0, 4.0, 8.0, 8.0]
OVERRIDES = {"controller.solver": "ipopt", "controller.compiled": True,
             "controller.intervals": GRID7}
#: the replays, in the order of the tables
VARIANTS = ("as run", "cap 200", "converged multipliers", "converged primal",
            "converged primal, run's multipliers", "RTI predictor", "no iteration", "SPRAL",
            "MUMPS unscaled")
#: the IPOPT options of the linear-solver variants, over the scenario's
LINEAR_SOLVERS = {"SPRAL": {"linear_solver": "spral"},
                  "MUMPS unscaled": {"mumps_scaling": 0, "mumps_permuting_scaling": 0}}


def record(seed: int) -> tuple[Any, list[dict[str, Any]], dict[str, Any]]:
    """The closed loop of ``seed``: its controller, its warm solves, its outcome."""
    from workbench.sim.engine import build, execute
    from workbench.sim.scenario import load_scenario

    cl = build(load_scenario(SCENARIO).with_overrides(OVERRIDES), seed=seed)
    ctrl = cl.controller
    solver = ctrl.solver
    solves: list[dict[str, Any]] = []
    solve = solver.solve

    def recorded(z0: np.ndarray, p: np.ndarray, cold: bool) -> Any:
        start = {"z0": z0.copy(), "p": p.copy(), "cold": cold, "approach": solver.approach,
                 "multipliers": solver.multipliers}
        c0 = time.thread_time()
        out = solve(z0, p, cold)
        st = solver.last_stats
        start.update(iterations=out.iterations, ok=out.ok, status=out.status,
                     cpu_ms=1e3 * (time.thread_time() - c0),
                     nlp_ms=1e3 * sum(float(v) for k, v in st.items()
                                      if k.startswith("t_proc_nlp")))
        solves.append(start)
        return out

    solver.solve = recorded
    r = execute(cl)
    m = r.metrics
    outcome = {k: float(m[k]) for k in ("final_position_error_m", "final_heading_error_deg",
                                        "min_quay_clearance_m")}
    outcome["contact"] = bool(m["contact"])
    return ctrl, [s for s in solves if not s["cold"]], outcome


def replay(solver: Any, s: dict[str, Any], z0: np.ndarray,
           multipliers: tuple[np.ndarray, np.ndarray] | None) -> tuple[Any, float]:
    """One warm solve of ``solver`` from ``z0`` and ``multipliers``; (outcome, CPU ms)."""
    solver.approach = s["approach"]
    solver.multipliers = multipliers
    c0 = time.thread_time()
    out = solver.solve(z0, s["p"], cold=False)
    return out, 1e3 * (time.thread_time() - c0)


def one(seed: int) -> dict[str, Any]:
    """Record the closed loop of ``seed`` and replay its warm solves."""
    from controllers.nmpc.solvers import IpoptSolver, RTISolver

    load = os.getloadavg()[0]
    ctrl, solves, outcome = record(seed)
    cfg, ocp = ctrl.cfg, ctrl.ocp
    cap = cfg.max_iter
    warm = IpoptSolver(ocp, cfg)
    long = IpoptSolver(ocp, dataclasses.replace(cfg, max_iter=200))
    rti = RTISolver(ocp, dataclasses.replace(cfg, solver="rti", rti_steps=1))
    # max_iter of the config is the warm cap (at least 1); IPOPT's own option overrides it
    bare = IpoptSolver(ocp, dataclasses.replace(
        cfg, ipopt_options={**cfg.ipopt_options, "max_iter": 0}))
    others = {v: IpoptSolver(ocp, dataclasses.replace(
        cfg, ipopt_options={**cfg.ipopt_options, **o})) for v, o in LINEAR_SOLVERS.items()}
    rows: dict[str, list[tuple[int, float, bool]]] = {v: [] for v in VARIANTS}
    capped_split, capped_cpu = [], []
    for s in solves:
        rows["as run"].append((s["iterations"], s["cpu_ms"], s["ok"]))
        if s["iterations"] >= cap:
            capped_split.append(s["nlp_ms"] / s["cpu_ms"])
            capped_cpu.append(s["cpu_ms"])
        ref, cpu = replay(long, s, s["z0"], s["multipliers"])
        converged = ref.ok and not ref.inexact
        rows["cap 200"].append((ref.iterations, cpu, converged))
        if converged:
            lam = long.multipliers
            out, cpu = replay(warm, s, s["z0"], lam)
            rows["converged multipliers"].append((out.iterations, cpu, out.ok))
            near = ref.z + 1e-3 * (s["z0"] - ref.z)
            out, cpu = replay(warm, s, near, lam)
            rows["converged primal"].append((out.iterations, cpu, out.ok))
            out, cpu = replay(warm, s, near, s["multipliers"])
            rows["converged primal, run's multipliers"].append((out.iterations, cpu, out.ok))
        rti.approach = s["approach"]
        c0 = time.thread_time()
        step = rti.solve(s["z0"], s["p"], cold=False)
        pred = 1e3 * (time.thread_time() - c0)
        out, cpu = replay(warm, s, step.z if step.ok else s["z0"], s["multipliers"])
        rows["RTI predictor"].append((out.iterations, pred + cpu, out.ok))
        out, cpu = replay(bare, s, s["z0"], s["multipliers"])
        rows["no iteration"].append((out.iterations, cpu, False))
        for v, other in others.items():
            out, cpu = replay(other, s, s["z0"], s["multipliers"])
            rows[v].append((out.iterations, cpu, out.ok))
    summary = {}
    for v, rs in rows.items():
        it = np.array([r[0] for r in rs], dtype=float)
        cpu = np.array([r[1] for r in rs])
        summary[v] = {
            "solves": len(rs), "iterations_median": float(np.median(it)),
            "iterations_p95": float(np.percentile(it, 95)),
            "iterations_max": float(it.max()),
            "share_cap_or_more": float(np.mean(it >= cap)),
            "usable": float(np.mean([r[2] for r in rs])),
            "cpu_ms_median": float(np.median(cpu)), "cpu_ms_p95": float(np.percentile(cpu, 95)),
            "cpu_ms_per_iteration": (float(cpu.sum() / it.sum()) if it.sum() > 0
                                     else float("nan")),
        }
    capped_needed = [r[0] for s, r in zip(solves, rows["cap 200"], strict=True)
                     if s["iterations"] >= cap]
    return {"seed": seed, "load_average_1min": load, "cap": cap, "outcome": outcome,
            "variants": summary,
            "capped_needed_iterations": sorted(int(n) for n in capped_needed),
            "capped_nlp_function_share": float(np.mean(capped_split)) if capped_split
            else float("nan"),
            "capped_cpu_ms_median": float(np.median(capped_cpu)) if capped_cpu
            else float("nan")}


def _fmt(v: float) -> str:
    """``v`` to two decimals, a dash where there is none (no iteration made)."""
    return "-" if not np.isfinite(v) else f"{v:.2f}"


def main(argv: list[str] | None = None) -> int:
    """Run the study and write ``ipopt_warm_start.json`` and ``.md`` in ``--out``."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="11-13")
    ap.add_argument("--out", default=str(ROOT / "docs"))
    args = ap.parse_args(argv)
    seeds = parse_seeds(args.seeds)
    refuse_scoring_seeds(ap, seeds, "replay study", scoring=((101, 110),))
    runs = [one(s) for s in seeds]
    doc = {"scenario": SCENARIO, "overrides": OVERRIDES, "seeds": seeds, "runs": runs,
           "cpu_count": os.cpu_count()}
    out = Path(args.out)
    (out / "ipopt_warm_start.json").write_text(json.dumps(doc, indent=2) + "\n")
    cap = runs[0]["cap"]  # the scenario's warm-solve cap, the same in every run
    md = [f"# Why IPOPT's warm berthing solves reach their cap: seeds {args.seeds}", "",
          f"`python benchmarks/ipopt_warm_start.py --seeds {args.seeds}`: `{SCENARIO}` with "
          "IPOPT, `compiled = true` and the 7-interval grid (2, 2, 2, 4, 4, 8, 8 s). Each "
          "warm solve of the closed loop is solved again from other starts (the script's "
          f"docstring); nothing is chosen. {cap} or more: the share of solves that took the "
          f"cap of {cap} iterations (or, capped at 200, needed {cap} or more); usable: a plan "
          "the "
          "controller applies (converged, or stopped at the cap with a feasible iterate; "
          "capped at 200: converged). CPU: the solving thread, ms per warm solve, at "
          f"the load average given ({os.cpu_count()} CPUs, shared).", "",
          f"| seed | start | solves | iterations median / p95 / max | {cap} or more | usable "
          "| CPU median / p95 (ms) | CPU per iteration (ms) | load |",
          "|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        for v in VARIANTS:
            s = r["variants"][v]
            md.append(f"| {r['seed']} | {v} | {s['solves']} | {s['iterations_median']:g} / "
                      f"{s['iterations_p95']:g} / {s['iterations_max']:g} | "
                      f"{100 * s['share_cap_or_more']:.0f} % | {100 * s['usable']:.0f} % | "
                      f"{s['cpu_ms_median']:.1f} / {s['cpu_ms_p95']:.1f} | "
                      f"{_fmt(s['cpu_ms_per_iteration'])} | {r['load_average_1min']:.1f} |")
    md.append("")
    for r in runs:
        o = r["outcome"]
        md.append(f"- Seed {r['seed']}: the closed loop ended {o['final_position_error_m']:.4f} m "
                  f"and {o['final_heading_error_deg']:.2f} deg from the berth (min clearance "
                  f"{o['min_quay_clearance_m']:.3f} m, contact {o['contact']}). Its solves "
                  f"stopped at the cap needed {r['capped_needed_iterations']} iterations "
                  "to converge from the same start; IPOPT's NLP functions took "
                  f"{100 * r['capped_nlp_function_share']:.0f} % of their CPU, and they "
                  f"took {r['capped_cpu_ms_median']:.0f} ms (median).")
    md.append("")
    (out / "ipopt_warm_start.md").write_text("\n".join(md))
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
