"""What a metric function reads: the run that happened (:class:`RunContext`).

Every metric set registered in :data:`workbench.sim.components.METRICS` is called
as ``fn(ctx: RunContext) -> dict[str, float | bool]``. The context carries the
plant object that ran (never a ship looked up again by name), the actuator
limits and rate limits the :class:`~workbench.dynamics.actuators.Actuators` applied,
the reference the controller was given, the target ships of the run and the
``[metrics]`` options, so a user plant with its own rudder limit, a changed
actuator table or a plant with environment loads is scored by what it did.

:meth:`RunContext.without_traffic` gives the log of the same scenario and seed
without its target ships (computed once, on first use, and cached): the fair
baseline of a collision-avoidance run (the route the ship would have flown).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["RunContext", "TargetInfo", "context_from"]


@dataclass(frozen=True)
class TargetInfo:
    """One target ship of a run.

    Attributes
    ----------
    name : str
        The ``[[traffic]] name``; log series ``traffic.<name>.*``.
    ship : str
        A ship of :func:`plants.registry.load_ship`, or ``"kinematic"``.
    kind : str
        ``"plant"`` (integrated like the own ship) or ``"kinematic"`` (exact motion).
    length, beam : float
        m.
    mmsi : int
        The target's MMSI (its AIS identity).
    outline : tuple of (float, float), optional
        Hull outline of the target plant that ran (:meth:`plants.core.Plant.outline`,
        body axes x forward, y starboard, m), as its traffic record's ``outline``;
        None for a kinematic target (or a record without one): the outline of its
        length and beam (:func:`workbench.sim.metrics.colav.hull_outline`).
    """

    name: str
    ship: str
    kind: str
    length: float
    beam: float
    mmsi: int
    outline: tuple[tuple[float, float], ...] | None = None


@dataclass(frozen=True)
class RunContext:
    """The run a metric function scores.

    Attributes
    ----------
    log : RunLog
        The run's log (valid rows: ``log.n_valid``).
    scenario : Scenario
        The scenario that ran.
    plant : Plant
        The plant object that ran (with its environment loads when the run had
        them), never reloaded by name.
    limits : mapping of str to (float, float)
        Input name -> (lower, upper) saturation the actuators applied, input units
        (rad for the rudder).
    rate_limits : mapping of str to float
        Input name -> rate limit applied, input units per s (``inf`` when none).
    reference : mapping
        What the controller was given: ``waypoints`` (ndarray (m, 2), m), ``speed``
        (m/s), ``berth`` (table), ``position`` ... (no ``psi_d``: that is the
        logged series ``ref.psi_d``; no ``tracks``).
    traffic : tuple of TargetInfo
        The target ships (empty without traffic).
    options : mapping
        The scenario's ``[metrics]`` table.
    rerun : callable, optional
        ``() -> RunLog`` of the same run without traffic.
    status : str
        How the tick loop ended: ``"ok"``, ``"diverged"`` or ``"error"`` (the
        :class:`~workbench.sim.engine.RunResult` statuses; ``"ok"`` unless the
        builder of the context says otherwise).
    """

    log: Any
    scenario: Any
    plant: Any
    limits: Mapping[str, tuple[float, float]]
    rate_limits: Mapping[str, float]
    reference: Mapping[str, Any]
    traffic: tuple[TargetInfo, ...] = ()
    options: Mapping[str, Any] = field(default_factory=dict)
    rerun: Callable[[], Any] | None = field(default=None, repr=False, compare=False)
    status: str = "ok"
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def option(self, key: str, default: float) -> float:
        """The ``[metrics]`` option ``key`` as a float (``default`` when absent)."""
        return float(self.options.get(key, default))

    @property
    def length(self) -> float:
        """Length of the plant that ran, m."""
        return float(self.plant.length)

    @property
    def rudder(self) -> str | None:
        """Name of the run's rudder input: the scenario's ``[actuators.rudder] input``
        (default ``"delta"``), the input the steering gear drove; None when the log
        has no such input (a plant without a rudder)."""
        from workbench.dynamics.actuators import rudder_input

        data = getattr(self.scenario, "data", None) or {}
        name = rudder_input(data.get("actuators", {}))
        return name if name in self.log.input_names else None

    def limit(self, name: str) -> float:
        """Symmetric magnitude of the saturation applied to input ``name``
        (``max(|lower|, |upper|)``), input units; ``inf`` for an unknown input."""
        lo, hi = self.limits.get(name, (-math.inf, math.inf))
        return max(abs(float(lo)), abs(float(hi)))

    def without_traffic(self) -> Any:
        """The log of the same scenario and seed without target ships (cached).

        Returns
        -------
        RunLog or None
            None when the run had no traffic (the run itself is its own baseline)
            or the context was built without a way to rerun.
        """
        if not self.traffic or self.rerun is None:
            return None
        if "log" not in self._cache:
            self._cache["log"] = self.rerun()
        return self._cache["log"]


def context_from(log: Any, scenario: Any, plant: Any, actuators: Any = None,
                 reference: Mapping[str, Any] | None = None,
                 traffic: tuple[TargetInfo, ...] = (),
                 rerun: Callable[[], Any] | None = None, status: str = "ok") -> RunContext:
    """A :class:`RunContext` from a log, a scenario, the plant and its actuators.

    Parameters
    ----------
    log : RunLog
    scenario : Scenario
    plant : Plant
        The plant object that ran.
    actuators : Actuators, optional
        The run's actuators (:class:`workbench.dynamics.actuators.Actuators`): their
        saturation and rate limits; without, the plant's input bounds and no rate limit.
    reference : mapping, optional
        The controller's reference (default: built from ``[reference]``).
    traffic : tuple of TargetInfo
    rerun : callable, optional
        ``() -> RunLog`` of the same run without traffic (for :meth:`RunContext.without_traffic`).
    status : str
        How the tick loop ended (``"ok"``, ``"diverged"``, ``"error"``); default ``"ok"``.

    Returns
    -------
    RunContext
    """
    import numpy as np

    if actuators is not None:
        limits = {s.input: (float(s.lower), float(s.upper)) for s in actuators.specs}
        rates = {s.input: float(s.rate) for s in actuators.specs}
    else:
        lo, hi = plant.input_bounds()
        limits = {n: (float(lo[i]), float(hi[i])) for i, n in enumerate(plant.input_names)}
        rates = dict.fromkeys(plant.input_names, math.inf)
    if reference is None:
        ref = dict(scenario.data.get("reference", {}))
        if "waypoints" in ref:
            ref["waypoints"] = np.asarray(ref["waypoints"], dtype=float)
        reference = ref
    return RunContext(log, scenario, plant, limits, rates,
                      {k: v for k, v in reference.items() if k not in ("psi_d", "tracks")},
                      tuple(traffic), dict(scenario.data.get("metrics", {})), rerun,
                      str(status))
