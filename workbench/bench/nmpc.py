"""Benchmark case ``nmpc-berthing``: solve times of the berthing NMPC in its scenario.

Solve times depend on the machine and its load, so they are measured here (and
reported with the machine in ``docs/benchmarks.md``), never asserted by a test;
the tests assert the machine-independent work per sample instead (IPOPT
iterations against the cap, one QP per real-time iteration).
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

__all__ = ["nmpc_berthing_case"]

#: variants (name: overrides of the scenario) and their solve-time targets, ms
#: (``rti-adaptive``: up to three QPs per sample, a further one only while the
#: nonlinear constraints are violated by more than the scenario's ``rti_tolerance``;
#: ``rti`` and ``rti-3-steps`` without it; ``-compiled``: the NLP or QP functions as
#: generated C, ``controller.compiled``, built once per machine into the cache;
#: ``-condensed``: each QP condensed to the controls and solved dense by qpOASES,
#: ``controller.condensing = "full"``)
VARIANTS = {
    "ipopt": ({"controller.solver": "ipopt"}, ("p95", 20.0)),
    "rti": ({"controller.solver": "rti", "controller.rti_steps": 1,
             "controller.rti_tolerance": None}, ("median", 2.0)),
    "rti-3-steps": ({"controller.solver": "rti", "controller.rti_steps": 3,
                     "controller.rti_tolerance": None}, ("median", 5.0)),
    "rti-adaptive": ({"controller.solver": "rti", "controller.rti_steps": 3},
                     ("median", 2.0)),
    "ipopt-compiled": ({"controller.solver": "ipopt", "controller.compiled": True},
                       ("p95", 20.0)),
    "rti-adaptive-compiled": ({"controller.solver": "rti", "controller.rti_steps": 3,
                               "controller.compiled": True}, ("median", 2.0)),
    "rti-adaptive-condensed": ({"controller.solver": "rti", "controller.rti_steps": 3,
                                "controller.condensing": "full"}, ("median", 2.0)),
}
#: (compiled, baseline) pairs whose CPU-time ratios the case reports
PAIRS = (("ipopt-compiled", "ipopt"), ("rti-adaptive-compiled", "rti-adaptive"),
         ("rti-adaptive-condensed", "rti-adaptive"))
#: FATROP (``controller.solver = "fatrop"``, the scenario's ``fatrop_options``) on the
#: same NLP with the SX functions, its CPU-time ratio to IPOPT's side by side
VARIANTS["fatrop"] = ({"controller.solver": "fatrop"}, ("p95", 20.0))
PAIRS = (*PAIRS, ("fatrop", "ipopt"))
#: the condensed QP built by one compiled function, the input step held over blocks of
#: 1, 2, 4 and 8 stages (``controller.move_blocking``), against the condensed scheme
VARIANTS["rti-adaptive-blocked"] = ({"controller.solver": "rti", "controller.rti_steps": 3,
                                     "controller.condensing": "full",
                                     "controller.compiled": True,
                                     "controller.move_blocking": [1, 2, 4, 8]},
                                    ("median", 2.0))
PAIRS = (*PAIRS, ("rti-adaptive-blocked", "rti-adaptive-condensed"))
#: the blocked scheme with the speed and margin slacks' values also held over the blocks
#: (``controller.slack_blocking = "all"``: 39 QP variables instead of 83)
VARIANTS["rti-adaptive-slack-blocked"] = (
    {**VARIANTS["rti-adaptive-blocked"][0], "controller.slack_blocking": "all"},
    ("median", 2.0))
PAIRS = (*PAIRS, ("rti-adaptive-slack-blocked", "rti-adaptive-blocked"))
#: the real-time scheme: the slack-blocked scheme with one QP per sample during the
#: approach (``controller.rti_approach_tolerance = 1`` m) and each step's recovery and
#: constraint check as one compiled function (``controller.rti_fused_check``)
VARIANTS["rti-realtime"] = (
    {**VARIANTS["rti-adaptive-slack-blocked"][0], "controller.rti_approach_tolerance": 1.0,
     "controller.rti_fused_check": True}, ("median", 2.0))
PAIRS = (*PAIRS, ("rti-realtime", "rti-adaptive-blocked"))
#: IPOPT (compiled) on a non-uniform grid of 7 shooting intervals over the same 30 s
#: horizon (``controller.intervals``: 2, 2, 2, 4, 4, 8, 8 s; the scenario: 15 of 2 s),
#: against the scenario's 15 intervals side by side
VARIANTS["ipopt-compiled-grid7"] = (
    {**VARIANTS["ipopt-compiled"][0], "controller.intervals": [2.0, 2.0, 2.0, 4.0, 4.0, 8.0, 8.0]},
    ("p95", 20.0))
PAIRS = (*PAIRS, ("ipopt-compiled-grid7", "ipopt-compiled"))
#: the guarded real-time scheme (``controllers.nmpc.factory.GUARDED_REALTIME``): the
#: real-time scheme with an early-stopped QP a failed step
#: (``controller.rti_reject_early_stopped``; docs/rti_guard_selection.md)
#: (the same keys, written out so that listing the cases imports no solver;
#: ``tests/test_nmpc_early_stop.py`` holds them equal)
VARIANTS["rti-guarded"] = (
    {**VARIANTS["rti-realtime"][0], "controller.rti_reject_early_stopped": True},
    ("median", 2.0))
PAIRS = (*PAIRS, ("rti-guarded", "rti-adaptive-blocked"))


def nmpc_berthing_case(seed: int = 1) -> dict[str, Any]:
    """Solve-time statistics of ``esso-berthing-nmpc`` with IPOPT, the real-time
    iteration (one QP per sample) and the SQP with up to three QPs per sample.

    One closed-loop run per variant on ``seed``; the statistics are over its
    controller samples (the first, cold solve included).

    Parameters
    ----------
    seed : int
        Seed of the runs.

    Returns
    -------
    dict
        ``project_s`` (median IPOPT solve, s), per variant ``solve_time_ms``
        (wall: median, p95, max) and ``solve_cpu_ms`` (CPU time of the solving
        thread: on a loaded machine the wall time includes the waits for a core),
        the median and mean iteration count, the berthing figures, the target statistic and
        whether this machine met it, the load average (1, 5, 15 min) at the
        variant's start and the process CPU time per controller sample (the whole
        closed loop, ms); ``ratios``: median and p95 solve CPU of each compiled
        or condensed variant over its baseline, measured side by side; ``cpu_count`` /
        ``load_average`` (1 min) for the record.
    """
    from workbench.sim.engine import run
    from workbench.sim.scenario import load_scenario

    load0 = os.getloadavg() if hasattr(os, "getloadavg") else None
    out: dict[str, Any] = {"name": "nmpc-berthing", "scenario": "esso-berthing-nmpc",
                           "seed": seed}
    for variant, (overrides, (stat, target)) in VARIANTS.items():
        sc = load_scenario("esso-berthing-nmpc").with_overrides(overrides)
        load = os.getloadavg() if hasattr(os, "getloadavg") else None
        c0 = time.process_time()
        r = run(sc, seed=seed)
        proc = time.process_time() - c0
        st = r.metrics["solve_time_ms"]
        it = r.log.series("diag.iterations")
        cpu = r.log.series("diag.solve_cpu_s")
        cpu = cpu[np.isfinite(cpu)] * 1e3
        out[variant] = {
            "solve_time_ms": dict(st),
            "solve_cpu_ms": {"median": float(np.median(cpu)),
                             "p95": float(np.percentile(cpu, 95)), "max": float(cpu.max())},
            "mean_iterations": float(np.mean(it[np.isfinite(it)])),
            "median_iterations": float(np.median(it[np.isfinite(it)])),
            "target": f"{stat} <= {target} ms",
            "target_met": bool(st[stat] <= target),
            "final_position_error_m": r.metrics["final_position_error_m"],
            "final_heading_error_deg": r.metrics["final_heading_error_deg"],
            "min_quay_clearance_m": r.metrics["min_quay_clearance_m"],
            "contact": r.metrics["contact"],
            "fallback_stop": r.metrics["fallback_stop"],
            "status": r.status,
            "load_average": load,
            "process_cpu_ms_per_sample": 1e3 * proc / max(len(cpu), 1),
        }
    out["ratios"] = {
        f"{a}/{b}": {s: out[a]["solve_cpu_ms"][s] / out[b]["solve_cpu_ms"][s]
                     for s in ("median", "p95")} for a, b in PAIRS}
    out["project_s"] = out["ipopt"]["solve_time_ms"]["median"] * 1e-3
    out["cpu_count"] = os.cpu_count()
    out["load_average_1min"] = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    out["load_average_start"] = load0
    out["unit_note"] = "project_s = median IPOPT solve time of the run, s"
    return out
