"""A scenario with some of its tables replaced by objects: the one composition of ``wb.run``
and ``wb.campaign``.

:func:`compose_scenario` takes a scenario (or none: a plant and a duration) and
replaces its ship, sensors, actuators, environment, reference, metric sets, name
and traffic by what the caller gives, then validates the result as a file
(:meth:`~workbench.sim.scenario.Scenario.from_dict`), recording what replaced the
file's tables in :attr:`~workbench.sim.scenario.Scenario.overrides`.
:func:`object_parts` sorts the objects that replace the scenario's plant,
controller and observer.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from plants.errors import InputError
from workbench.sim.scenario import Scenario, load_scenario

__all__ = ["compose_scenario", "default_metric_sets", "object_parts"]


def default_metric_sets(reference: Any) -> list[str]:
    """The metric sets of a run without a scenario: basic, plus heading / path when the
    reference has a heading / waypoints."""
    sets = ["basic"]
    if "heading" in reference:
        sets.append("heading")
    if "waypoints" in reference:
        sets.append("path")
    return sets


def compose_scenario(scenario: Any, plant: Any, sensors: Any, actuators: Any, environment: Any,
             reference: Any, duration: float | None, tick: float | None,
             metrics: Sequence[str] | None, name: str | None, traffic: Any = None) -> Any:
    """The scenario with the given tables replaced (validated as a file).

    Parameters
    ----------
    scenario : Scenario, str, path or None
        The base; None builds one from ``plant`` and ``duration``.
    plant : Plant, str or None
        A plant object or a ship name replacing the scenario's ship.
    sensors, actuators, environment : optional
        Part objects (:mod:`workbench.sim.parts`) replacing the whole group.
    reference : mapping, optional
        The ``[reference]`` table in file units.
    duration, tick : float, optional
        s.
    metrics : sequence of str, optional
        Metric sets.
    name : str, optional
        Scenario name.
    traffic : sequence, optional
        Target ships replacing ``[[traffic]]`` and ``[traffic_random]``.

    Returns
    -------
    Scenario
        The base itself when nothing replaces any of its tables.
    """
    import copy

    from workbench.sim.parts import actuator_tables, environment_tables, sensor_tables

    plant_obj = plant if plant is not None and not isinstance(plant, str | os.PathLike) else None
    if plant_obj is not None:
        from plants.core import Plant

        if not isinstance(plant_obj, Plant):
            raise InputError(f"plant = {type(plant_obj).__name__} object: expected a "
                             "plants.core.Plant (for example workbench.load_ship(name)) "
                             "or a ship name")
    if reference is not None and not isinstance(reference, Mapping):
        raise InputError(f"reference = {reference!r:.80}: expected a mapping, the [reference] "
                         "table (heading deg or [t, deg] steps, waypoints m, speed m/s)")
    if metrics is not None and (isinstance(metrics, str | bytes | Mapping)
                                or not isinstance(metrics, Iterable)):
        raise InputError(f"metrics = {metrics!r:.80}: expected a sequence of metric set "
                         "names, e.g. ['basic', 'heading']")
    if scenario is None:
        if plant is None:
            raise InputError("scenario = None: give plant= (a Plant or a ship name) and "
                             "duration= (s) to run without a scenario file")
        if duration is None:
            raise InputError("scenario = None: duration= (s) is required")
        ship = plant_obj.name if plant_obj is not None else str(plant)
        doc: dict[str, Any] = {"scenario": {"name": name or f"{Path(ship).stem}-run",
                                            "duration": duration}, "ship": {"name": ship}}
        if tick is not None:
            doc["scenario"]["tick"] = tick
        ref = dict(reference or {})
        if ref:
            doc["reference"] = ref
        sets = list(metrics) if metrics is not None else default_metric_sets(ref)
        doc["metrics"] = {"sets": sets}
        source = "<run>"
        base = None
    else:
        base = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        doc = copy.deepcopy(base.data)
        doc["ship"].pop("_family", None)
        if plant is not None:
            doc["ship"]["name"] = plant_obj.name if plant_obj is not None else str(plant)
        if duration is not None:
            doc["scenario"]["duration"] = duration
        if tick is not None:
            doc["scenario"]["tick"] = tick
        if reference is not None:
            doc["reference"] = dict(reference)
        if metrics is not None:
            doc.setdefault("metrics", {})["sets"] = list(metrics)
        if name is not None:
            doc["scenario"]["name"] = name
        source = str(base.source or base.name)
    if sensors is not None:
        doc["sensors"] = sensor_tables(sensors)
    if actuators is not None:
        doc["actuators"] = actuator_tables(actuators)
    if environment is not None:
        doc["environment"] = environment_tables(environment)
    given_plants = None
    if traffic is not None:
        from workbench.sim.traffic import traffic_plants, traffic_tables

        doc["traffic"] = traffic_tables(traffic)
        doc.pop("traffic_random", None)
        given_plants = traffic_plants(traffic)  # checked by their own facts, not by name
    changed = base is None or plant is not None or any(
        a is not None for a in (sensors, actuators, environment, reference, duration, tick,
                                metrics, name, traffic))
    if not changed:
        return base
    sc = Scenario.from_dict(doc, source, plant=plant_obj, traffic=given_plants)
    if base is not None:  # provenance: what replaced the file's tables (scenario.json)
        given = {"ship.name": doc["ship"]["name"] if plant is not None else None,
                 "scenario.duration": duration, "scenario.tick": tick, "scenario.name": name,
                 "sensors": doc["sensors"] if sensors is not None else None,
                 "actuators": doc["actuators"] if actuators is not None else None,
                 "environment": doc["environment"] if environment is not None else None,
                 "reference": doc.get("reference") if reference is not None else None,
                 "metrics.sets": list(metrics) if metrics is not None else None,
                 "traffic": doc["traffic"] if traffic is not None else None}
        sc.description, sc.source = base.description, base.source
        sc.overrides = {**base.overrides, **{k: v for k, v in given.items() if v is not None}}
    return sc


def object_parts(plant: Any, controller: Any, observer: Any,
                 traffic: Any = None) -> dict[str, Any]:
    """The objects among ``plant``, ``controller``, ``observer`` (a ship name is not one),
    and ``traffic``: the plant objects given as targets' ships, by target name
    (:func:`workbench.sim.traffic.traffic_plants`; absent when there is none)."""
    out = {}
    if plant is not None and not isinstance(plant, str | os.PathLike):
        out["plant"] = plant
    if controller is not None:
        out["controller"] = controller
    if observer is not None:
        out["observer"] = observer
    if traffic is not None:
        from workbench.sim.traffic import traffic_plants

        given = traffic_plants(traffic)
        if given:
            out["traffic"] = given
    return out
