"""Benchmark case of the step chosen by accuracy (:mod:`workbench.dynamics.stepsize`).

``turning-kvlcc2-default-1500s``: the KVLCC2 35 deg turning circle over 1500 s on
the path a user runs (:func:`workbench.design.maneuvers.turning_circle` with its
default step, chosen by step doubling against the default tolerance and cached per
plant), against the peer ``shipmmg`` (scipy ``solve_ivp`` RK45 at rtol 1e-6, atol
1e-9, output on a 0.5 s grid) in the same process. Equal accuracy: each side's
advance and tactical diameter against its own converged reference (the workbench
at a sixteenth of the chosen step; shipmmg at rtol 1e-9), both within 0.1 %.
Also timed: the first call, which makes the estimate (the ladder of runs), and
the former default (0.5 s, the fixed fraction of L/U, with the ramp held as step
means).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from workbench.bench.timing import best_time, load_average

__all__ = ["turning_kvlcc2_default_case"]


def _best(fn: Callable[[], Any], repeat: int, block_s: float = 0.2) -> float:
    """Best-of-``repeat`` time of one call, timed in blocks of at least ``block_s``."""
    t0 = time.perf_counter()
    fn()
    once = max(time.perf_counter() - t0, 1e-9)
    return best_time(fn, max(1, math.ceil(block_s / once)), repeat)




def turning_kvlcc2_default_case(duration: float = 1500.0, repeat: int = 5) -> dict[str, Any]:
    """KVLCC2 35 deg turn, ``duration`` s: default-step ``turning_circle`` vs shipmmg.

    Returns
    -------
    dict
        ``project_s`` (default path, step cached), ``first_call_s`` (the estimate
        included), ``peer_s`` (shipmmg rtol 1e-6), ``ratio`` (peer_s / project_s),
        ``ratio_first_call``, the chosen step and its estimate, each side's error
        against its converged reference, ``equal_accuracy_0_1_percent``,
        ``fixed_0_5s_s`` and ``load_avg``.
    """
    from shipmmg.mmg_3dof import simulate_mmg_3dof

    from plants.registry import load_ship
    from workbench.bench.peers import shipmmg_kvlcc2_params, turning_metrics
    from workbench.design.maneuvers import forget_steps, turning_circle

    plant = load_ship("kvlcc2")
    rudder = math.radians(35.0)
    keys = ("advance_L", "tactical_diameter_L")

    def project(h: float | None = None) -> Any:
        return turning_circle(plant, rudder, h=h, max_heading_change=1e9, max_time=duration)

    def first() -> Any:
        forget_steps(plant)
        return project()

    res = first()
    first_s = _best(first, repeat)
    res = project()
    wall = _best(project, repeat)
    h = res.settings["h_s"]
    ref = project(h / 16)
    fixed_s = _best(lambda: project(0.5), repeat)

    basic, man, n_sp = shipmmg_kvlcc2_params("kvlcc2")
    dt = 0.5
    t = np.arange(int(round(duration / dt)) + 1) * dt
    delta = np.minimum(plant.rudder_rate * t, rudder)
    nps = np.full(t.size, n_sp)

    def peer(rtol: float) -> dict[str, float]:
        sol = simulate_mmg_3dof(basic, man, t, delta, nps, u0=plant.service_speed, rtol=rtol,
                                atol=rtol * 1e-3)
        Y = sol.sol(t)
        return turning_metrics(t, Y[3], Y[4], Y[5], plant.length)

    peer_res = peer(1e-6)
    peer_s = _best(lambda: peer(1e-6), repeat)
    peer_ref = peer(1e-9)

    def err(a: dict[str, float], b: dict[str, float]) -> dict[str, float]:
        return {k: abs(a[k] - b[k]) / abs(b[k]) for k in keys}

    project_err = err(res.metrics, ref.metrics)
    peer_err = err(peer_res, peer_ref)
    return {
        "name": "turning-kvlcc2-default-1500s",
        "ship": "kvlcc2",
        "duration_s": duration,
        "project_s": wall,
        "first_call_s": first_s,
        "peer": "shipmmg (solve_ivp RK45, rtol 1e-6, atol 1e-9)",
        "peer_s": peer_s,
        "ratio": peer_s / wall,
        "ratio_first_call": peer_s / first_s,
        "target_ratio": 10.0,
        "h_s": h,
        "steps": len(res.trajectory.t) - 1,
        "step_error": res.settings["step_error"],
        "step_tolerance": res.settings["step_tolerance"],
        "step_ladder": res.settings["step_ladder"],
        "project_results": {k: res.metrics[k] for k in keys},
        "project_error_vs_h_over_16": project_err,
        "peer_results": peer_res,
        "peer_error_vs_rtol_1e-9": peer_err,
        "equal_accuracy_0_1_percent": bool(max(project_err.values()) < 1e-3
                                           and max(peer_err.values()) < 1e-3),
        "fixed_0_5s_s": fixed_s,
        "ratio_fixed_0_5s_over_project": fixed_s / wall,
        "load_avg": load_average(),
    }
