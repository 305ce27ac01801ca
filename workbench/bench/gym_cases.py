"""Benchmark of the learning environment: cost of a step over the scenario's own tick.

Side by side in one process: the scenario's ordinary run (:func:`workbench.sim.engine.execute`,
its tick loop's wall time per controller sample), the same loop with its parts handed in
as objects, the controller as an instance of a user class (the Python path of the tick,
the one the environment's loop takes: an agent's action cannot enter the compiled tick
of the scenario's own controller, which built-in objects would take), and the
same scenario as a :class:`workbench.gym.ScenarioEnv` (wall time per :meth:`step`, the
action a constant array, so the policy costs nothing), each the best of ``repeat``
interleaved episodes; also through ``gymnasium.make`` (its wrappers included). Wall and
process CPU time both (CPU time is the steadier on a loaded machine). The goal is the
one the environment was given, against a sample of the scenario's own loop (which now
takes the compiled tick); the ratio to the Python path (the environment's overhead over
the loop it drives) is reported beside it, as what the compiled tick's absence costs.
"""

from __future__ import annotations

import copy
import math
import os
import time
from typing import Any

import numpy as np

__all__ = ["gym_step_case"]


def _user_object(part: Any) -> Any:
    """``part`` as an instance of a subclass of its class (same state, same law): a
    user's object, which keeps the tick's Python path (the compiled ticks take the
    built-in classes themselves only)."""
    user = copy.copy(part)
    user.__class__ = type(type(part).__name__, (type(part),), {"__module__": __name__})
    return user


def gym_step_case(scenario: str = "kvlcc2-heading-autopilot", duration: float = 600.0,
                  repeat: int = 3, name: str = "gym-step-kvlcc2-10hz") -> dict[str, Any]:
    """Benchmark case: the environment's step against the loop's controller sample.

    Parameters
    ----------
    scenario : str
        Built-in scenario.
    duration : float
        Episode length, s.
    repeat : int
        Interleaved repeats (best counts).
    name : str
        Name of the case.
    """
    import gymnasium

    import workbench.gym  # noqa: F401  (registers the environment)
    from workbench.dynamics.integrate import Stepper
    from workbench.gym import ScenarioEnv
    from workbench.sim.engine import build, new_log, ticks
    from workbench.sim.scenario import load_scenario

    sc = load_scenario(scenario).with_overrides({"scenario.duration": duration})
    env = ScenarioEnv(sc)
    wrapped = gymnasium.make("workbench/Scenario-v0", scenario=sc)
    action = np.zeros(env.action_space.shape, dtype=np.float32)

    def episode(e: Any) -> tuple[float, float, int]:
        e.reset(seed=1)
        n = 0
        t0, c0 = time.perf_counter(), time.process_time()
        while True:
            _, _, term, trunc, _ = e.step(action)
            n += 1
            if term or trunc:
                return time.perf_counter() - t0, time.process_time() - c0, n

    best = {k: math.inf for k in ("loop", "env", "make", "python", "loop_cpu", "env_cpu",
                                  "make_cpu", "python_cpu")}
    samples = 0
    for _ in range(repeat):
        for key in ("loop", "python"):
            cl = build(sc)
            if key == "python":  # the same parts as objects: the tick's Python path
                cl = build(sc, parts={"plant": cl.plant,
                                      "controller": _user_object(cl.controller),
                                      "observer": cl.observer})
            log = new_log(cl)
            Stepper(cl.plant)  # compiled outside the timed loop, as execute does
            t0, c0 = time.perf_counter(), time.process_time()
            for _ in ticks(cl, log):  # the scenario's own controller: runs to the end
                raise AssertionError("the tick loop yielded to an ordinary controller")
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            if cl.tick_path != ("objects" if key == "python" else "compiled"):
                raise AssertionError(f"the {key} loop took the tick's {cl.tick_path} path")
            samples = len(range(0, cl.n + 1, cl.ctl_period))
            best[key] = min(best[key], wall / samples)
            best[key + "_cpu"] = min(best[key + "_cpu"], cpu / samples)
        for key, e in (("env", env), ("make", wrapped)):
            w, c, n = episode(e)
            best[key] = min(best[key], w / n)
            best[key + "_cpu"] = min(best[key + "_cpu"], c / n)
    env.close()
    wrapped.close()
    return {
        "name": name,
        "scenario": scenario,
        "project_s": best["env"],
        "loop_sample_s": best["loop"],
        "make_step_s": best["make"],
        "python_loop_sample_s": best["python"],
        "env_over_python_loop": best["env"] / best["python"],
        "cpu_env_over_python_loop": best["env_cpu"] / best["python_cpu"],
        "env_over_loop": best["env"] / best["loop"],
        "make_over_loop": best["make"] / best["loop"],
        "cpu_env_over_loop": best["env_cpu"] / best["loop_cpu"],
        "cpu_make_over_loop": best["make_cpu"] / best["loop_cpu"],
        "samples": samples,
        "goal": "env_over_loop <= 1.5",
        "load_avg": [round(v, 2) for v in os.getloadavg()],
        "unit_note": "seconds per controller sample (loop) and per step (env)",
    }
