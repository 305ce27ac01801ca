"""Benchmarks: cost of the pieces that decide speed, measured side by side.

Each case is a function returning a dict with at least ``name`` and
``project_s`` (seconds); cases that compare against a peer implementation add
``peer``, ``peer_s`` and the results of both. :data:`CASES` lists them; ``workbench
bench`` runs them in one process. Timings are the best of several repeats
(``timeit``-style minimum), which is the least noisy estimate on a shared machine.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from workbench.bench.nmpc import nmpc_berthing_case
from workbench.bench.peers import turning_kvlcc2_peer_case
from workbench.bench.timing import best_time

__all__ = ["CASES", "run_cases", "best_time", "rhs_case", "bench_closed_loop"]


def rhs_case(ship: str, label: str) -> dict[str, Any]:
    """One RHS evaluation as the integrator calls it (buffered CasADi), s.

    Also times one compiled RK4 step (4 RHS evaluations inside one CasADi call)
    and, for contrast, CasADi's ordinary call with argument conversion.
    """
    from plants.registry import load_ship
    from workbench.dynamics.integrate import Stepper

    plant = load_ship(ship)
    x0, u0 = plant.straight_run(plant.service_speed)
    fast = plant.fast_f
    fast(x0, u0, np.zeros(plant.nw))
    rhs_s = best_time(fast.evaluate, 200_000)
    stepper = Stepper(plant)
    w = np.zeros(plant.nw)
    out = np.empty(plant.nx)
    step_s = best_time(lambda: stepper.step_into(x0, u0, w, 0.1, out), 50_000)
    call_s = best_time(lambda: plant.f(x0, u0, w), 2_000)
    return {
        "name": f"rhs-{label}",
        "ship": ship,
        "project_s": rhs_s,
        "rk4_step_s": step_s,
        "casadi_plain_call_s": call_s,
        "unit_note": "seconds per evaluation",
    }


def turning_case(ship: str, rudder_deg: float, duration: float, label: str) -> dict[str, Any]:
    """Wall time of a turning test of ``duration`` s (fixed step, auto-chosen), s."""
    from plants.registry import load_ship
    from workbench.design.maneuvers import turning_circle

    plant = load_ship(ship)
    res = turning_circle(plant, math.radians(rudder_deg), max_heading_change=1e9,
                         max_time=duration)
    t0 = time.perf_counter()
    n = 5
    for _ in range(n):
        res = turning_circle(plant, math.radians(rudder_deg), max_heading_change=1e9,
                             max_time=duration)
    wall = (time.perf_counter() - t0) / n
    return {
        "name": f"turning-{label}",
        "ship": ship,
        "project_s": wall,
        "duration_s": duration,
        "h_s": res.settings["h_s"],
        "steps": len(res.trajectory.t) - 1,
        "results": {k: res.metrics[k] for k in ("advance_L", "tactical_diameter_L")},
    }


def _kernel_case(name: str) -> dict[str, Any]:
    """A case of :mod:`workbench.bench.kernel_cases` (imported when run)."""
    from workbench.bench import kernel_cases

    return getattr(kernel_cases, name)()


def _steps_case() -> dict[str, Any]:
    """The default (accuracy-chosen) step of the turning circle against shipmmg."""
    from workbench.bench.steps_cases import turning_kvlcc2_default_case

    return turning_kvlcc2_default_case()


def _gym_case() -> dict[str, Any]:
    """The step overhead of :mod:`workbench.gym` (imported when run: the rl extra)."""
    from workbench.bench.gym_cases import gym_step_case

    return gym_step_case()


def _rk4_step_time(plant: Any) -> float:
    """One compiled RK4 step of ``plant`` at its straight run, s (timed as
    :func:`rhs_case` times ``rk4_step_s``: ``Stepper.step_into``)."""
    from workbench.dynamics.integrate import Stepper

    stepper = Stepper(plant)
    x0, u0 = plant.straight_run(plant.service_speed)
    w = np.zeros(plant.nw)
    out = np.empty(plant.nx)
    return best_time(lambda: stepper.step_into(x0, u0, w, 0.1, out), 50_000)


def bench_closed_loop(scenario: str = "kvlcc2-heading-autopilot", repeat: int = 3,
                      name: str = "closed-loop-kvlcc2-10hz", objects: bool = False
                      ) -> dict[str, Any]:
    """Benchmark case: real-time factor of a closed loop, and where the time goes.

    Runs the scenario ``repeat`` times (best loop wall time counts), then once
    under ``cProfile`` for the split between plant step, actuators, sensors,
    controller and observer. The plant's own compiled RK4 step is timed in the
    same process, before and after the runs (the best of the two counts), and the
    tick is reported as a ratio to it (``tick_over_rk4_step``: the loop's cost over
    the plant's, the figure the speed goals are stated in).

    Parameters
    ----------
    scenario : str
        Built-in scenario name.
    repeat : int
        Timed runs (>= 1).
    name : str
        Name of the case in the result.
    objects : bool
        Pass the plant, controller and observer as objects (the notebook path
        of :func:`workbench.run`: built by the scenario's own factories, so the
        loop is the same and only the way in differs).
    """
    import cProfile
    import pstats

    from workbench.sim.engine import run
    from workbench.sim.scenario import load_scenario

    parts = None
    if objects:
        from workbench.sim.engine import build

        cl = build(scenario)
        parts = {"plant": cl.plant, "controller": cl.controller, "observer": cl.observer}
    from workbench.sim.engine import build as build_loop

    plant = (parts or {}).get("plant") or build_loop(scenario).plant
    rk4 = _rk4_step_time(plant)
    best = math.inf
    res = None
    for _ in range(repeat):
        res = run(scenario, parts=parts)
        best = min(best, res.wall_s)
    assert res is not None
    rk4 = min(rk4, _rk4_step_time(plant))
    prof = cProfile.Profile()
    prof.enable()
    run(scenario, parts=parts)
    prof.disable()
    stats = pstats.Stats(prof)
    top: dict[str, float] = {}
    for (fname, _line, func), (_cc, _nc, tt, _ct, _callers) in stats.stats.items():  # type: ignore[attr-defined]
        key = f"{Path(fname).name}:{func}"
        top[key] = top.get(key, 0.0) + tt
    total = sum(top.values())
    share = {k: round(v / total, 4) for k, v in sorted(top.items(), key=lambda kv: -kv[1])[:8]}
    ticks = round(res.duration_s / load_scenario(scenario).tick)
    return {
        "name": name,
        "scenario": scenario,
        "project_s": best,
        "duration_s": res.duration_s,
        "real_time_factor": res.duration_s / best,
        "us_per_tick": best / ticks * 1e6,
        "rk4_step_s": rk4,
        "tick_over_rk4_step": best / ticks / rk4,
        "status": res.status,
        "objects": objects,
        "profile_self_time_share": share,
        "unit_note": "project_s = wall time of the tick loop for the whole scenario",
    }


CASES: dict[str, Callable[[], dict[str, Any]]] = {
    "rhs-nomoto2": lambda: rhs_case("cargo-nomoto2", "nomoto2"),
    "rhs-fossen": lambda: rhs_case("otter", "fossen"),
    "turning-nomoto2-1500s": lambda: turning_case("cargo-nomoto2", 35.0, 1500.0, "nomoto2-1500s"),
    "rhs-mmg-kvlcc2": lambda: rhs_case("kvlcc2", "mmg-kvlcc2"),
    "rhs-mmg-lowspeed": lambda: rhs_case("esso-osaka-3m", "mmg-lowspeed"),
    "rhs-container": lambda: rhs_case("container", "container"),
    "turning-kvlcc2-1500s": lambda: turning_kvlcc2_peer_case(),
    "turning-kvlcc2-kernel-1500s": lambda: _kernel_case("turning_kvlcc2_kernel_case"),
    "turning-kvlcc2-default-1500s": lambda: _steps_case(),
    "cmaes-generation-lowspeed": lambda: _kernel_case("cmaes_generation_case"),
    "closed-loop-kvlcc2-10hz": lambda: bench_closed_loop(),
    "closed-loop-kvlcc2-los-gnss-ekf": lambda: bench_closed_loop("kvlcc2-los-gnss-ekf", 1,
                                                                 "closed-loop-kvlcc2-los-gnss-ekf"),
    "closed-loop-kvlcc2-10hz-objects": lambda: bench_closed_loop(
        name="closed-loop-kvlcc2-10hz-objects", objects=True),
    "closed-loop-kvlcc2-los-gnss-ekf-objects": lambda: bench_closed_loop(
        "kvlcc2-los-gnss-ekf", 1, "closed-loop-kvlcc2-los-gnss-ekf-objects", objects=True),
    "nmpc-berthing": lambda: nmpc_berthing_case(),
    "sbmpc-decision": lambda: _colav_case(),
    "gym-step-kvlcc2-10hz": lambda: _gym_case(),
    "gnss-ekf-replay": lambda: _observer_case(),
}


def _observer_case() -> dict[str, Any]:
    from workbench.bench.observer_cases import gnss_ekf_replay_case

    return gnss_ekf_replay_case()


def _colav_case() -> dict[str, Any]:
    from workbench.bench.colav import sbmpc_decision_case

    return sbmpc_decision_case()


def run_cases(names: list[str] | None = None, progress: Callable[[str], None] | None = None
              ) -> list[dict[str, Any]]:
    """Run the named cases (all by default), each isolated from the others' failures."""
    out = []
    for name in names or list(CASES):
        if progress:
            progress(name)
        try:
            out.append(CASES[name]())
        except Exception as exc:  # a failing case is reported, the others still run
            out.append({"name": name, "error": f"{type(exc).__name__}: {exc}"})
    return out
