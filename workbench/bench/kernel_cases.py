"""Benchmark cases of the compiled trajectory kernel (:mod:`workbench.dynamics.kernel`).

- ``turning-kvlcc2-kernel-1500s``: the KVLCC2 35 deg turning test of
  ``turning-kvlcc2-1500s`` run as one kernel call (the rudder schedule of
  :func:`workbench.design.maneuvers.turning_circle` is known in advance), against
  ``shipmmg`` with rtol 1e-6, in the same process. Accuracy: each is run again
  at half the step (kernel) or a tenfold tighter tolerance (shipmmg) and the
  advance and tactical diameter must agree to 0.1 % ("converged").
- ``cmaes-generation-lowspeed``: one CMA-ES generation of the fit, 16 candidates
  x 10 windows x 600 RK4 steps of the low-speed MMG (Esso Osaka) in one batched
  call, against the reference of the same 96,000 steps by the per-step stepper.

Both report the machine load (``os.getloadavg``) next to the timings, since the
absolute figures depend on what else runs.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from workbench.bench.timing import load_average

__all__ = ["turning_kvlcc2_kernel_case", "cmaes_generation_case"]


def _best(fn: Any, repeat: int, block_s: float = 0.2) -> float:
    """Best-of-``repeat`` time of one call, each timed block lasting at least ``block_s``.

    On a shared machine a short call can fall into a quiet slice that a long one
    cannot; timing blocks of similar length keeps fast and slow cases comparable.
    """
    t0 = time.perf_counter()
    fn()
    once = max(time.perf_counter() - t0, 1e-9)
    number = max(1, math.ceil(block_s / once))
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best




def _turn_schedule(plant: Any, rudder: float, duration: float, h: float) -> tuple[Any, Any]:
    """Straight-run start and the rudder ramp min(rate t, rudder) as step means.

    Each step holds the exact mean of the ramp over the step (a zero-order hold
    of the mean is second-order accurate in h; holding the end value, as
    :func:`workbench.design.maneuvers.turning_circle` does, is first order and
    needs a step four times shorter for the same 0.1 % in the advance).
    """
    x0, u0 = plant.straight_run(plant.service_speed)
    n = int(round(duration / h))
    U = np.tile(u0, (n, 1))
    R = plant.rudder_rate
    T = rudder / R

    def ramp_integral(t: Any) -> Any:
        return np.where(t < T, 0.5 * R * t**2, 0.5 * R * T**2 + rudder * (t - T))

    k = np.arange(n)
    U[:, plant.input_index("delta")] = (ramp_integral((k + 1) * h) - ramp_integral(k * h)) / h
    return x0, U


def turning_kvlcc2_kernel_case(duration: float = 1500.0, repeat: int = 5,
                               h: float = 3.0) -> dict[str, Any]:
    """KVLCC2 35 deg turning over ``duration`` s: kernel vs shipmmg (rtol 1e-6).

    The kernel runs at ``h`` s with the ramp's step means; converged means that
    advance and tactical diameter change by less than 0.1 % at h/2 (and against a
    fine reference at 0.05 s).

    Returns
    -------
    dict
        ``project_s`` (kernel call), ``peer_s`` (shipmmg rtol 1e-6), ``ratio``,
        results and convergence of both, ``reference_s`` (the stepper-loop
        ``turning_circle`` of the same case) and ``load_avg``.
    """
    from shipmmg.mmg_3dof import simulate_mmg_3dof

    from plants.registry import load_ship
    from workbench.bench.peers import shipmmg_kvlcc2_params, turning_metrics
    from workbench.design.maneuvers import turning_circle
    from workbench.dynamics.integrate import auto_step
    from workbench.dynamics.kernel import TrajectoryKernel

    plant = load_ship("kvlcc2")
    rudder = math.radians(35.0)
    h_auto, _ = auto_step(plant)
    L = plant.length
    ix, iy, ip = (plant.state_index(s) for s in ("x", "y", "psi"))

    def metrics(X: Any, hh: float) -> dict[str, float]:
        t = np.arange(X.shape[0]) * hh
        return turning_metrics(t, X[:, ix], X[:, iy], X[:, ip], L)

    runs = {}
    for hh in (h, h / 2, 0.05):
        k = TrajectoryKernel(plant, chunk=250)
        x0, U = _turn_schedule(plant, rudder, duration, hh)
        X = k.simulate(x0, U, hh)
        runs[hh] = (k, x0, U, X)
    k, x0, U, X = runs[h]
    wall = _best(lambda: k.simulate(x0, U, h), repeat)
    res = metrics(X, h)
    res_half = metrics(runs[h / 2][3], h / 2)
    res_fine = metrics(runs[0.05][3], 0.05)
    ref = turning_circle(plant, rudder, max_heading_change=1e9, max_time=duration)
    ref_s = _best(lambda: turning_circle(plant, rudder, max_heading_change=1e9,
                                         max_time=duration), repeat)
    basic, man, n_sp = shipmmg_kvlcc2_params("kvlcc2")
    n_peer = int(round(duration / h_auto))
    t = np.arange(n_peer + 1) * h_auto
    delta = np.minimum(plant.rudder_rate * t, rudder)
    nps = np.full(t.size, n_sp)

    def peer(rtol: float) -> dict[str, float]:
        sol = simulate_mmg_3dof(basic, man, t, delta, nps, u0=plant.service_speed, rtol=rtol,
                                atol=rtol * 1e-3)
        Y = sol.sol(t)
        return turning_metrics(t, Y[3], Y[4], Y[5], L)

    peer_res = peer(1e-6)
    peer_s = _best(lambda: peer(1e-6), repeat)
    peer_tight = peer(1e-7)

    def conv(a: dict[str, float], b: dict[str, float]) -> dict[str, float]:
        return {key: abs(a[key] - b[key]) / abs(b[key]) for key in a}

    return {
        "name": "turning-kvlcc2-kernel-1500s",
        "ship": "kvlcc2",
        "duration_s": duration,
        "project_s": wall,
        "peer": "shipmmg (solve_ivp RK45, rtol 1e-6, atol 1e-9)",
        "peer_s": peer_s,
        "ratio": peer_s / wall,
        "project_results": res,
        "project_vs_turning_circle": {key: ref.metrics[key] for key in res},
        "project_convergence_h_vs_h2": conv(res, res_half),
        "converged_0_1_percent": bool(
            max(conv(res, res_half).values()) < 1e-3
            and max(conv(peer_res, peer_tight).values()) < 1e-3),
        "project_error_vs_h_0_05": conv(res, res_fine),
        "peer_results": peer_res,
        "peer_convergence_rtol_1e-6_vs_1e-7": conv(peer_res, peer_tight),
        "project_settings": {"method": "rk4 fixed step, one kernel call, rudder ramp as "
                             "step means", "h_s": h, "steps": int(round(duration / h))},
        "peer_settings": {"output_grid_s": h_auto},
        "reference": f"turning_circle (its default step, h = {ref.settings['h_s']} s)",
        "reference_s": ref_s,
        "ratio_reference_over_project": ref_s / wall,
        "load_avg": load_average(),
    }


def cmaes_generation_case(candidates: int = 16, windows: int = 10, steps: int = 600,
                          repeat: int = 5) -> dict[str, Any]:
    """One CMA-ES generation of the low-speed MMG fit: candidates x windows x steps.

    Returns
    -------
    dict
        ``project_s`` (one batched kernel call), ``reference_s`` (the same steps
        by :class:`workbench.dynamics.integrate.Stepper` from Python), their ratio,
        the threads used and ``load_avg``.
    """
    from plants.registry import load_ship
    from workbench.dynamics.integrate import Stepper
    from workbench.dynamics.kernel import TrajectoryKernel

    plant = load_ship("esso-osaka-3m")
    free = ("Yv", "Yr", "Nv", "Nr", "C_D", "C_rY", "C_rN", "mx_nd", "my_nd", "IJz_nd")
    rng = np.random.default_rng(0)
    x0, u0 = plant.straight_run(0.3)
    B = candidates * windows
    U = np.tile(u0, (windows, steps, 1))
    for w in range(windows):
        U[w, :, 0] = np.repeat(rng.uniform(-0.6, 0.6, steps // 100 + 1), 100)[:steps]
    W = np.tile([0.6, 1.0], (windows, steps, 1))
    k = TrajectoryKernel(plant, free, substeps=1, chunk=200)
    TH = np.repeat(k.theta0 * (1 + 0.1 * rng.standard_normal((candidates, len(free)))),
                   windows, axis=0)
    X0 = np.tile(x0, (B, 1))
    UB, WB = np.tile(U, (candidates, 1, 1)), np.tile(W, (candidates, 1, 1))
    X = k.simulate(X0, UB, 0.1, WB, TH)
    wall = _best(lambda: k.simulate(X0, UB, 0.1, WB, TH), repeat)
    s = Stepper(plant)
    xn = np.empty(plant.nx)

    def reference() -> None:  # the same windows (base parameters), one step at a time
        for _ in range(candidates):
            for w in range(windows):
                x = x0.copy()
                for i in range(steps):
                    s.step_into(x, U[w, i], W[w, i], 0.1, xn)
                    x[:] = xn

    ref_s = _best(reference, 3)
    return {
        "name": "cmaes-generation-lowspeed",
        "ship": "esso-osaka-3m",
        "project_s": wall,
        "trajectories": B,
        "steps": steps,
        "rk4_steps_total": B * steps,
        "finite": bool(np.all(np.isfinite(X))),
        "threads": k.threads,
        "reference": "Stepper.step_into loop from Python over the same trajectories",
        "reference_s": ref_s,
        "ratio_reference_over_project": ref_s / wall,
        "target_s": 0.05,
        "load_avg": load_average(),
    }
