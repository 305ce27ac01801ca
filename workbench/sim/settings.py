"""The sensor, actuator and environment settings in effect for a scenario, defaults included.

What a run used, not only what its file says: each sensor channel's table over its
preset's figures (:func:`workbench.sim.sensors.effective_tables`), each plant
input's actuator (dead time, limits, rate, lag: the ship's own where the scenario
gives none) and the environment tables with their defaults. Units as in the
scenario file: degrees and deg/s for the rudder and for angles, SI otherwise.
Shown by ``workbench scenarios show NAME`` and kept in ``RunResult.settings``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from plants.core import Plant
from workbench.dynamics.actuators import build_actuators, rudder_input
from workbench.sim.scenario import Scenario
from workbench.sim.sensors import effective_tables

__all__ = ["effective_settings"]


def effective_settings(scenario: Scenario, plant: Plant) -> dict[str, Any]:
    """The settings in effect: ``sensors``, ``actuators``, ``environment``.

    Parameters
    ----------
    scenario : Scenario
        A validated scenario.
    plant : Plant
        The plant it runs (its input limits are the actuators' defaults).

    Returns
    -------
    dict
        ``sensors``: ``preset``, ``preset_source`` and every parameter per channel
        present; ``actuators``: per plant input ``dead_time`` (s), ``lower``,
        ``upper``, ``rate`` (deg, deg/s for the rudder's input, ``delta`` unless
        ``[actuators.rudder] input`` names another; input units otherwise;
        ``None`` for no rate limit) and ``lag`` (s); ``environment``: the validated
        tables (wind, current, waves) with defaults, ``{}`` for a calm run.

    Examples
    --------
    >>> from plants.registry import load_ship
    >>> from workbench.sim.scenario import load_scenario

    The file gives no GNSS drift: the full-scale preset's 1.94 m is in effect.

    >>> s = effective_settings(load_scenario("kvlcc2-heading-autopilot"), load_ship("kvlcc2"))
    >>> s["sensors"]["preset"], s["sensors"]["gnss"]["drift"], s["actuators"]["delta"]["upper"]
    ('full-scale', 1.94, 35.0)
    """
    d = scenario.data
    acts = build_actuators(plant, d.get("actuators", {}), scenario.tick, np.zeros(plant.nu))
    actuators: dict[str, dict[str, Any]] = {}
    # the rudder's input (``[actuators.rudder] input``) in deg, as in the scenario file
    rudder = rudder_input(d.get("actuators", {}))
    for spec in acts.specs:
        deg = spec.input == rudder
        conv = math.degrees if deg else float
        actuators[spec.input] = {
            "dead_time": spec.dead_ticks * scenario.tick,
            "lower": conv(spec.lower), "upper": conv(spec.upper),
            "rate": conv(spec.rate) if math.isfinite(spec.rate) else None,
            "lag": spec.lag,
        }
    return {"sensors": effective_tables(plant, d.get("sensors", {})),
            "actuators": actuators,
            "environment": {k: dict(v) for k, v in d.get("environment", {}).items()}}
