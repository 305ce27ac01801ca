"""The settings in effect (:func:`workbench.sim.settings.effective_settings`) show the
rudder in the scenario file's units whatever the plant calls its rudder input."""

from __future__ import annotations

import dataclasses

from plants.registry import load_ship
from workbench.sim.scenario import Scenario, load_scenario
from workbench.sim.settings import effective_settings


def test_a_rudder_input_of_another_name_is_shown_in_degrees():
    """Invariant: ``[actuators.rudder]`` limit 20 deg and rate 2 deg/s read back as 20 and
    2 (deg, deg/s, as written) both for a plant whose rudder input is ``delta`` and for
    the same plant with it renamed ``rudder`` (``[actuators.rudder] input``); before, the
    renamed one was shown in rad (0.349, 0.0349)."""
    ship = load_ship("cargo-nomoto1")
    cls = type(ship)
    renamed = type("Renamed", (cls,), {
        "INPUTS": (dataclasses.replace(cls.INPUTS[0], name="rudder"),)})(ship.params)
    data = dict(load_scenario("cargo-nomoto2-heading").data)
    shown = {}
    for plant, name in ((ship, "delta"), (renamed, "rudder")):
        data["actuators"] = {"rudder": {"input": name, "limit": 20.0, "rate": 2.0}}
        shown[name] = effective_settings(Scenario.from_dict(data), plant)["actuators"][name]
    assert shown["delta"] == shown["rudder"]
    assert (shown["rudder"]["lower"], shown["rudder"]["upper"], shown["rudder"]["rate"]) == \
        (-20.0, 20.0, 2.0)
