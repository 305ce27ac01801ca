"""What an environment and a policy adapter share: slot, task, observation, reward.

:class:`Interface` reads a scenario once (its ``[gym]`` table, then the
arguments given), builds one loop to learn the plant that runs, its actuator
limits and the observer's estimate keys, and keeps only what a sample needs;
:meth:`Interface.loop` builds the loop of one episode with an
:class:`~workbench.sim.engine.ExternalPolicy` in the controller's slot.

``[gym]`` keys (all optional; the arguments of :class:`~workbench.gym.ScenarioEnv`
override them): ``action`` (``"actuators"``, ``"course-speed"``, ``"colav"``),
``observation`` (``"estimate"``, ``"truth"``), ``tracks`` (int), ``inputs``
(list of plant inputs, actuators slot), ``course_offset_max_deg`` (deg),
``speed_offset_max`` (m/s), ``safe_distance`` (m), ``terminate_on_arrival``
(bool) and the table ``[gym.reward]`` of weights by term
(:mod:`workbench.gym.reward`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from plants.core import check_plant
from plants.errors import InputError
from workbench.gym.layout import MAX_TRACK_SLOTS

__all__ = ["Interface"]



class Interface:
    """Slot, task, observation and reward of a scenario (see the module docstring).

    Parameters
    ----------
    scenario : Scenario or str
        A scenario, a built-in name or a TOML path.
    action : str, optional
        Action slot (default ``[gym] action``, else ``"actuators"``).
    observation : str, optional
        ``"estimate"`` or ``"truth"`` (default ``[gym] observation``, else estimate).
    reward : mapping, optional
        Weights by term (default ``[gym.reward]``, else the task's defaults).
    tracks : int, optional
        Track slots of the observation (default ``[gym] tracks``, else 4 with
        traffic and 0 without).
    inputs : sequence of str, optional
        Inputs of the ``actuators`` slot.
    course_offset_max : float, optional
        rad (``colav``).
    speed_offset_max : float, optional
        m/s (``colav``).
    safe_distance : float, optional
        m (``target_distance`` reward).
    duration : float, optional
        Episode length, s (replaces ``[scenario] duration``).
    plant : Plant, optional
        A plant object replacing the scenario's ship.
    """

    def __init__(self, scenario: Any, action: str | None = None,
                 observation: str | None = None, reward: Mapping[str, float] | None = None,
                 tracks: int | None = None, inputs: Sequence[str] | None = None,
                 course_offset_max: float | None = None, speed_offset_max: float | None = None,
                 safe_distance: float | None = None, duration: float | None = None,
                 plant: Any = None) -> None:
        from plants.registry import load_ship
        from workbench.gym.layout import Observation, Task
        from workbench.gym.reward import Reward, default_weights
        from workbench.gym.slots import make_slot
        from workbench.sim.components import CONTROLLERS, resolve
        from workbench.sim.engine import ExternalPolicy, build, new_log, ticks
        from workbench.sim.scenario import load_scenario

        sc = load_scenario(scenario)
        if duration is not None:
            sc = sc.with_overrides({"scenario.duration": float(duration)})
        cfg = dict(sc.data.get("gym", {}))  # its keys checked at load (scenario.GYM_KEYS)
        self.scenario = sc
        self.action = str(action or cfg.get("action", "actuators"))
        self.observation = str(observation or cfg.get("observation", "estimate"))
        self.has_traffic = bool(sc.data.get("traffic")) or bool(
            (sc.data.get("traffic_random") or {}).get("count", 0))
        n_tracks = tracks if tracks is not None else cfg.get("tracks",
                                                             4 if self.has_traffic else 0)
        if isinstance(n_tracks, bool) or not isinstance(n_tracks, int) or not (
                0 <= n_tracks <= MAX_TRACK_SLOTS):  # before the probe build (never truncated)
            raise InputError(f"tracks = {n_tracks!r}: expected an integer in "
                             f"0..{MAX_TRACK_SLOTS}")
        self.terminate_on_arrival = bool(cfg.get("terminate_on_arrival", True))
        base = check_plant(plant) if plant is not None else load_ship(sc.data["ship"]["name"])
        self.plant = base
        probe = ExternalPolicy(base.input_names[:1])
        cl = build(sc, parts={"plant": base, "controller": probe})
        ctl_sec = sc.data.get("controller")
        inner = None
        if ctl_sec is not None and (self.action in ("course-speed", "colav")
                                    or ctl_sec.get("type") == "los"):
            inner = resolve(CONTROLLERS, "controller.type", ctl_sec["type"])(cl.plant, ctl_sec,
                                                                             sc)
        options: dict[str, Any] = {}
        if inputs is not None or "inputs" in cfg:
            given = inputs if inputs is not None else cfg["inputs"]
            if isinstance(given, str | bytes) or not isinstance(given, Iterable):
                raise InputError(f"inputs = {given!r}: expected a list of input names, e.g. "
                                 "['delta']")
            options["inputs"] = list(given)
        if course_offset_max is not None:
            options["course_offset_max"] = float(course_offset_max)
        elif "course_offset_max_deg" in cfg:
            options["course_offset_max"] = math.radians(float(cfg["course_offset_max_deg"]))
        if speed_offset_max is not None or "speed_offset_max" in cfg:
            options["speed_offset_max"] = float(speed_offset_max if speed_offset_max is not None
                                                else cfg["speed_offset_max"])
        self.slot = make_slot(self.action, cl, inner, options)
        self.task = Task(cl, getattr(inner, "wpm", None))
        gen = ticks(cl, new_log(cl))
        try:
            _, est, _ = next(gen)
        except StopIteration:
            raise InputError(f"scenario {sc.name}: the loop never reached a controller sample "
                             "with a finite estimate") from None
        finally:
            gen.close()
        self.obs = Observation(cl, list(est), self.task, self.slot, self.observation,
                               n_tracks)
        has_rudder = "delta" in cl.plant.input_names
        if reward is None:
            reward = cfg.get("reward")
        if reward is not None and not isinstance(reward, Mapping):
            raise InputError(f"reward = {reward!r:.80}: expected a mapping of term names to "
                             "weights, e.g. {'heading_error': 1.0}")
        weights = dict(reward) if reward is not None else default_weights(
            self.task, self.has_traffic, has_rudder)
        safe = safe_distance if safe_distance is not None else cfg.get("safe_distance")
        self.reward = Reward(weights, cl, self.task, None if safe is None else float(safe))
        self.tick = cl.tick
        self.period = cl.ctl_period
        self.rate_hz = 1.0 / (cl.ctl_period * cl.tick)

    def loop(self, seed: int) -> Any:
        """The loop of one episode: the scenario with an ExternalPolicy in the controller
        slot, at the slot's rate, seeded with ``seed``."""
        from workbench.sim.engine import ExternalPolicy, build

        cl = build(self.scenario, seed, parts={
            "plant": self.plant, "controller": ExternalPolicy(self.slot.commands, self.rate_hz)})
        if isinstance(getattr(cl, "parts", None), dict):
            # a metric's run of the same seed without traffic cannot replay the policy:
            # it flies the scenario's own controller (the nominal route)
            cl.parts = {k: v for k, v in cl.parts.items() if k != "controller"}
        return cl

    def reset(self) -> None:
        """Start of an episode: slot, task, observation and reward forget the last one."""
        self.slot.reset()
        self.task.reset()
        self.obs.reset()
        self.reward.reset()
