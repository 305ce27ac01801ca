"""A scenario as a Gymnasium environment (one controller sample per step).

Each episode is one closed-loop run of the scenario, built as
:func:`workbench.sim.engine.run` builds it (same plant, environment, sensors,
observer, actuators and noise for a seed), with an
:class:`~workbench.sim.engine.ExternalPolicy` in the controller's slot: the
engine's tick loop (:func:`workbench.sim.engine.ticks`) stops at every
controller sample, the environment turns the sample into an observation
(:mod:`workbench.gym.layout`), and the action of :meth:`ScenarioEnv.step` goes
back through the action slot (:mod:`workbench.gym.slots`) as the commands of
that sample. Between samples the loop runs exactly as in an ordinary run
(a sample whose estimate is not finite is skipped by the engine, which holds
the last command: that step then spans two controller periods).

``reset(seed=s)`` runs the scenario with seed ``s`` (so ``wb.run(scenario,
seed=s)`` with the same commands gives the same log); ``reset()`` without a
seed draws the run's seed from the environment's generator. The episode is
*terminated* on collision, on arrival at the last waypoint
(``terminate_on_arrival``) and when the run diverges or a component fails;
*truncated* when it reaches the scenario's duration. The ``info`` of the last
step carries ``metrics`` (the run's metrics, computed by the metric registry
on the episode's log, as for any run), ``status`` and ``message``;
:attr:`ScenarioEnv.result` is the episode's :class:`~workbench.sim.engine.RunResult`.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from plants.errors import InputError
from workbench.gym.interface import Interface

__all__ = ["ScenarioEnv", "ENV_ID"]

#: the registered id (``gymnasium.make(ENV_ID, scenario=...)``)
ENV_ID = "workbench/Scenario-v0"


class ScenarioEnv(gymnasium.Env):  # type: ignore[misc]
    """Any scenario as a Gymnasium environment.

    Parameters
    ----------
    scenario : Scenario or str
        A built-in scenario name, a TOML path or a Scenario.
    action : str, optional
        Action slot: ``"actuators"``, ``"course-speed"`` or ``"colav"``
        (:mod:`workbench.gym.slots`; default ``[gym] action``, else actuators).
    observation : str, optional
        ``"estimate"`` (default) or ``"truth"`` (:mod:`workbench.gym.layout`).
    reward : mapping, optional
        Weights by term (:mod:`workbench.gym.reward`; default ``[gym.reward]``,
        else the task's defaults).
    tracks : int, optional
        Track slots in the observation (default 4 with traffic, else 0).
    inputs : sequence of str, optional
        Inputs of the ``actuators`` slot.
    course_offset_max : float, optional
        Course offset of the ``colav`` slot at full action, rad (default 60 deg).
    speed_offset_max : float, optional
        Speed offset of the ``colav`` slot at full action, m/s.
    safe_distance : float, optional
        ``d_safe`` of the ``target_distance`` reward, m.
    duration : float, optional
        Episode length, s (default the scenario's duration).
    terminate_on_arrival : bool, optional
        End the episode when the last waypoint is reached (default ``[gym]``, else True).
    plant : Plant, optional
        A plant object replacing the scenario's ship.
    render_mode : {"rgb_array", "human"}, optional
        ``rgb_array``: :meth:`render` returns the track figure as an (h, w, 3)
        uint8 array; ``human``: shows it.

    Attributes
    ----------
    observation_layout : list of Entry
        Index, name, unit, bounds and meaning of each observation entry.
    action_layout : list of tuple
        (name, unit) of each action component.

    Examples
    --------
    >>> from workbench.gym import ScenarioEnv
    >>> env = ScenarioEnv("cargo-nomoto2-heading", duration=20.0)
    >>> obs, info = env.reset(seed=3)
    >>> [e.name for e in env.observation_layout]
    ['psi', 'r', 'heading_error', 'cmd.delta']
    >>> obs, reward, terminated, truncated, info = env.step(np.zeros(1))
    >>> info["t"], terminated, truncated
    (0.1, False, False)
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 4}

    def __init__(self, scenario: Any = "kvlcc2-heading-autopilot", action: str | None = None,
                 observation: str | None = None, reward: Mapping[str, float] | None = None,
                 *, tracks: int | None = None, inputs: Sequence[str] | None = None,
                 course_offset_max: float | None = None,
                 speed_offset_max: float | None = None, safe_distance: float | None = None,
                 duration: float | None = None, terminate_on_arrival: bool | None = None,
                 plant: Any = None, render_mode: str | None = None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InputError(f"render_mode = {render_mode!r}: expected None, 'rgb_array' or "
                             "'human'")
        self.iface = Interface(scenario, action, observation, reward, tracks, inputs,
                               course_offset_max, speed_offset_max, safe_distance, duration,
                               plant)
        if terminate_on_arrival is not None:
            self.iface.terminate_on_arrival = bool(terminate_on_arrival)
        obs = self.iface.obs
        slot = self.iface.slot
        self.observation_space = spaces.Box(obs.low, obs.high, dtype=np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (slot.size,), dtype=np.float32)
        self.observation_layout = obs.layout
        self.action_layout = list(zip(slot.action_names, slot.action_units, strict=True))
        self.render_mode = render_mode
        self.result: Any = None
        self._gen: Any = None
        self._cl: Any = None
        self._log: Any = None
        self._fig: Any = None

    # ------------------------------------------------------------------ episode
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """Start an episode: the scenario's run with seed ``seed`` up to its first sample.

        Parameters
        ----------
        seed : int, optional
            Seed of the run (default: drawn from the environment's generator).
        options : dict, optional
            None or empty: this environment accepts no reset options (an episode is
            the scenario's run of the seed; another initial state, duration or ``[gym]``
            key is another environment: ``ScenarioEnv(scenario.with_overrides({...}))``).
            A non-empty dict, or another object, is refused.

        Returns
        -------
        observation : ndarray
        info : dict
            ``t`` (s) and ``seed``.

        Raises
        ------
        InputError
            A seed that is not a non-negative integer; options that are not None or
            an empty dict (the message names the keys given).
        """
        from workbench.sim.engine import new_log, ticks

        if options is not None and not (isinstance(options, Mapping) and not options):
            given = (f"keys {', '.join(repr(k) for k in options)}"
                     if isinstance(options, Mapping) else f"{options!r:.80}")
            raise InputError(f"reset(options) = {given}: expected None or {{}} (this "
                             "environment accepts no reset options, so none is ignored; "
                             "vary an episode through the seed, or make another "
                             "environment: ScenarioEnv(scenario.with_overrides({...})))")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int | np.integer)
                                 or seed < 0):  # never truncated (as workbench.options)
            raise InputError(f"reset(seed) = {seed!r}: expected a non-negative integer")
        seed = None if seed is None else int(seed)
        super().reset(seed=seed)
        run_seed = int(seed) if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        self._close_episode()
        iface = self.iface
        cl = iface.loop(run_seed)
        log = new_log(cl)
        iface.reset()
        self._cl, self._log, self._marker = cl, log, cl.controller
        self.result = None
        self._started = time.perf_counter()
        self._gen = ticks(cl, log)
        try:
            self._t, self._est, self._ref = next(self._gen)
        except StopIteration:
            self._gen = None
            raise InputError(f"scenario {cl.scenario.name} (seed {run_seed}): the run ended "
                             "before a controller sample with a finite estimate") from None
        self._k = int(round(self._t / cl.tick))
        self._obs = self._observe()
        return self._obs, {"t": self._t, "seed": run_seed}

    def _observe(self) -> NDArray[np.float64]:
        obs = self.iface.obs
        if obs.source == "truth":
            return obs.observe(self._t, self._est, self._ref, self._log.X[self._k], self._cl,
                               self._log, self._k)
        return obs.observe(self._t, self._est, self._ref, None, self._cl, self._log, self._k)

    def step(self, action: Any) -> tuple[NDArray[np.float64], float, bool, bool, dict[str, Any]]:
        """Apply ``action`` for one controller period.

        Parameters
        ----------
        action : array_like, shape (n_actions,)
            In [-1, 1] (clipped), mapped by the action slot.

        Returns
        -------
        observation, reward, terminated, truncated, info
            ``info``: ``t`` (s) and ``costs`` (the reward's terms); at the end of
            the episode also ``metrics``, ``status``, ``message``.
        """
        if self._gen is None:
            raise InputError("step() before reset(), or after the episode ended: call reset()")
        iface = self.iface
        from workbench.gym.slots import as_action

        a = as_action(action, "action")
        if a.shape != (iface.slot.size,):
            raise InputError(f"action shape {a.shape}: expected ({iface.slot.size},)")
        slot = iface.slot
        cmd = slot.command(self._t, self._est, self._ref, a, iface.task.diag)
        self._marker.diag = slot.diag
        try:
            self._t, self._est, self._ref = self._gen.send(cmd)
        except StopIteration as stop:
            return self._end(*stop.value)
        self._k = k = int(round(self._t / self._cl.tick))
        self._obs = obs = self._observe()
        rew = iface.reward
        costs = rew.costs(k, self._ref, self._cl, self._log)
        reason = ("collision" if rew.collided(costs) else
                  "arrival" if iface.terminate_on_arrival and iface.task.finished else "")
        info: dict[str, Any] = {"t": self._t, "costs": costs}
        if reason:
            self._stop_early(reason, info)
            return obs, rew.total(costs), True, False, info
        if k == self._cl.n:  # the last tick: its command is the one held, and the run ends
            try:
                self._gen.send(cmd)
                raise AssertionError("the tick loop yielded after its last tick")
            except StopIteration as stop:
                status, message = stop.value
            self._gen = None
            self._finish(status, message, info)
            return obs, rew.total(costs), status != "ok", status == "ok", info
        return obs, rew.total(costs), False, False, info

    def _stop_early(self, reason: str, info: dict[str, Any]) -> None:
        """End the run at the present sample (rows 0..k kept) and fill the final info."""
        log, k = self._log, self._k
        self._gen.close()
        self._gen = None
        if k > 0:
            log.U_act[k] = log.U_act[k - 1]
        log.n_valid = k + 1
        self._finish("ok", f"episode terminated at t = {self._t:.6g} s: {reason}", info)

    def _end(self, status: str, message: str
             ) -> tuple[NDArray[np.float64], float, bool, bool, dict[str, Any]]:
        """The run stopped by itself: its duration (truncated) or a failure (terminated)."""
        self._gen = None
        log, rew = self._log, self.iface.reward
        info: dict[str, Any] = {"t": max(0, log.n_valid - 1) * self._cl.tick}
        if status == "ok":
            k = log.n_valid - 1
            self._t, self._k = k * self._cl.tick, k
            est = self._cl.observer.estimate()
            if all(np.isfinite(v) for v in est.values()):
                self._est = est
                self._obs = self._observe()
            costs = rew.costs(k, self._ref, self._cl, log)
            info["costs"] = costs
            self._finish(status, message, info)
            return self._obs, rew.total(costs), False, True, info
        costs = {"divergence": 1.0} if "divergence" in rew.weights else {}
        info["costs"] = costs
        self._finish(status, message, info)
        return self._obs, rew.total(costs), True, False, info

    def _finish(self, status: str, message: str, info: dict[str, Any]) -> None:
        from workbench.sim.engine import finish

        self.result = finish(self._cl, self._log, status, message,
                             wall=time.perf_counter() - self._started)
        info["metrics"] = self.result.metrics
        info["status"] = status
        info["message"] = message

    def _close_episode(self) -> None:
        if self._gen is not None:
            self._gen.close()
            self._gen = None

    # ------------------------------------------------------------------ render
    def render(self) -> NDArray[np.uint8] | None:
        """The track figure of the episode so far (:func:`workbench.plots.run.track_figure`).

        Returns
        -------
        ndarray of uint8, shape (h, w, 3), or None
            The figure's pixels (``render_mode="rgb_array"``); None when shown
            (``"human"``) or without a render mode.
        """
        if self.render_mode is None or self._log is None:
            return None
        import matplotlib.pyplot as plt

        from workbench.plots.run import track_figure
        from workbench.sim.engine import RunResult

        res = self.result
        if res is None:
            log = dataclasses.replace(self._log, n_valid=self._k + 1)
            res = RunResult(self._cl.scenario.name, self._cl.seed,
                            self._cl.scenario.plant_model, self._t, 0.0, 0.0, {}, "running",
                            "", log)
        if self._fig is not None:
            plt.close(self._fig)
            self._fig = None
        fig = track_figure(res, self._cl.plant, self._cl.scenario)
        if self.render_mode == "human":
            self._fig = fig
            plt.show(block=False)
            plt.pause(0.001)
            return None
        fig.canvas.draw()
        rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
        plt.close(fig)
        return rgb

    def close(self) -> None:
        """End the episode's run and close a shown figure."""
        self._close_episode()
        if self._fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
            self._fig = None
