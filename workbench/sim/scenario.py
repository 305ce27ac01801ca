"""Closed-loop scenarios: TOML files, validated on load.

A scenario is one TOML file. Built-in scenarios are ``workbench/sim/scenarios/<name>.toml``;
a path to a TOML file works wherever a name does. Units in scenario files are SI
except that **every angle is in degrees and every angular rate in deg/s**
(headings, directions, rudder limit and rate, heading-sensor errors); the engine
converts them to rad. Layout (keys not listed are an error, except in
``[observer]``, ``[controller]``, ``[reference.berth]``, ``[metrics]`` and ``[gym]``
(the learning environment's slots and reward weights, :mod:`workbench.gym`), whose
free parameters are read by the registered component)::

    [scenario]
    name = "kvlcc2-heading-autopilot"   # required
    description = "..."
    duration = 600.0                    # s, required
    tick = 0.1                          # s, base tick (default 0.1)
    seed = 1                            # default seed (int >= 0)

    [ship]
    name = "kvlcc2"                     # a ship of plants.registry (or a ship TOML path)
    speed = 7.97                        # m/s, initial straight run (default service speed)
    [ship.initial]                      # optional state overrides (psi in deg, r in deg/s)
    psi = 10.0

    [environment.wind]                  # only for plants that model wind
    speed = 10.0                        # m/s, mean at 10 m
    direction = 45.0                    # deg, where the wind comes FROM, clockwise from north
    spectrum = "harris"                 # "none" | "harris" | "norsok"
    components = 64                     # sinusoids of the gust realisation
    [environment.current]               # only for plants that model current
    speed = 0.5                         # m/s
    direction = 90.0                    # deg, where the current flows TO, clockwise from north

    [environment.waves]                 # irregular sea (workbench.dynamics.waves)
    hs = 3.0                            # m, significant wave height
    tp = 9.0                            # s, peak period
    spectrum = "jonswap"                # "jonswap" | "pierson-moskowitz"
    gamma = 3.3                         # JONSWAP peak factor, in [1, 7]
    direction = 65.0                    # deg, mean direction the waves come FROM
    spreading = 2                       # cos-2s exponent s (0: long-crested)
    frequencies = 60                    # frequency bins; directions = 9 direction bins
    motion = true                       # wave-frequency motion in the measurements
    drift = true                        # mean and slowly varying drift loads on the plant

    [actuators.rudder]                  # default: the ship's own limit and rate
    dead_time = 0.5                     # s (a multiple of the tick)
    rate = 2.32                         # deg/s
    limit = 35.0                        # deg
    lag = 0.0                           # s, first-order time constant (0: none)
    [actuators.propeller]               # input = plant input name (default n_p / n)
    rate = 0.05                         # rps/s ; lag, limit, dead_time as above (SI)
    [actuators.thrusters]
    inputs = ["bow_thrust"]             # plant input names; rate, limit, lag, dead_time (SI)

    [sensors]
    preset = "full-scale"               # ideal | model-scale | full-scale (default by ship)
    [sensors.gnss]                      # channels: gnss, heading, rot, log, wind, roll,
    #                                     gnss2, hpr (DP position references)
    rate_hz = 1.0                       # each period a multiple of the tick
    latency = 0.2                       # s (a multiple of the tick)
    noise = 0.5                         # m, white, std per axis
    drift = 1.9                         # m, std per axis of the slowly varying error
    drift_time = 300.0                  # s, its correlation time
    lever_arm = [100.0, 0.0]            # m, antenna in body axes from the plant origin
    quantisation = 0.0                  # m
    outages = [[200.0, 230.0]]          # s, intervals without fixes

    [observer]                          # type = a key of workbench.sim.components.OBSERVERS
    type = "direct"
    [controller]                        # type = a key of workbench.sim.components.CONTROLLERS
    type = "heading-pid"
    rate_hz = 10.0

    [reference]
    heading = [[0.0, 0.0], [100.0, 20.0]]   # [t s, heading deg] steps, or one number
    waypoints = [[0.0, 0.0], [2000.0, 0.0]] # m, [x north, y east]
    position = [0.0, 0.0]                   # m, [x north, y east] station-keeping set point
    speed = 7.97                            # m/s, desired speed
    [reference.berth]                       # free table passed to the controller

    [metrics]
    sets = ["basic", "heading"]             # keys of workbench.sim.components.METRICS

    [[traffic]]                             # a target ship (any number; workbench.sim.traffic)
    name = "tanker"                         # letters, digits, . _ - (log: traffic.tanker.*)
    ship = "kvlcc2"                         # a ship name (full plant) or "kinematic"
    length = 250.0                          # m, kinematic only (with beam)
    x = 6000.0                              # m, north
    y = 0.0                                 # m, east
    heading = 180.0                         # deg
    speed = 7.0                             # m/s
    mmsi = 200000001                        # default 200000001, 200000002, ... by order
    ais_class = "A"                         # "A" | "B" | "none"
    waypoints = [[0.0, 0.0]]                # optional: LOS along the legs (plant) / exact
    controller = { type = "los" }           # optional: any registered controller (plant)
    [traffic_random]                        # count targets drawn per seed
    count = 3
    bearing = [0.0, 360.0]                  # deg from the own ship's bow
    range = [3000.0, 8000.0]                # m
    speed = [2.0, 8.0]                      # m/s
    cpa = [0.0, 500.0]                      # m
    [sensors.ais]                           # target sensors (workbench.sim.traffic_sensors)
    [sensors.radar]
    [tracker]                               # "mtt" (default with a target sensor) |
    type = "mtt"                            # "truth" (default without) | "none"
    [colav]                                 # collision avoidance of the ``los`` path follower
    type = "sbmpc"                          # "sbmpc" | "vo"; keys: controllers.colav.factory

Sensor defaults (used when a ``[sensors.*]`` table omits a key) are the preset's
(``[sensors] preset``; without one ``model-scale`` for a ship model, ``full-scale``
otherwise), in :mod:`workbench.sim.sensors` with their sources;
``workbench scenarios show NAME`` prints the settings in effect.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from plants.errors import InputError, WorkbenchError
from plants.parameters import NAME_CHARS, check_ship_name, read_toml

__all__ = [
    "Scenario",
    "ScenarioError",
    "check_name",
    "load_scenario",
    "list_scenarios",
    "scenario_path",
    "SCENARIO_DIR",
    "traffic_facts",
    "validate_scenario",
]

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"


class ScenarioError(WorkbenchError):
    """A scenario file is missing, malformed, or a value is of the wrong type or range."""


# ----------------------------------------------------------------------------- field specs
@dataclass(frozen=True)
class _F:
    """One scenario key: kind (float, int, str, bool, pairs, floats, strs, table), check."""

    kind: str
    default: Any = None
    check: str = "any"  # any, positive, nonnegative, fraction
    required: bool = False
    choices: tuple[str, ...] = ()
    length: int | None = None

    def expected(self) -> str:
        base = {
            "float": "a finite number",
            "int": "an integer",
            "str": "a string",
            "bool": "true or false",
            "pairs": "a list of [a, b] number pairs",
            "floats": "a list of numbers",
            "strs": "a list of strings",
            "table": "a table",
            "heading": "a number (deg) or a list of [t s, heading deg] pairs",
        }[self.kind]
        if self.length is not None:
            base = f"a list of {self.length} numbers"
        rng = {"positive": " > 0", "nonnegative": " >= 0", "fraction": " in [0, 1]"}.get(
            self.check, ""
        )
        if self.choices:
            return f"one of {', '.join(repr(c) for c in self.choices)}"
        return base + rng


def _num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(float(v))


def _range_ok(v: float, check: str) -> bool:
    return {
        "any": True,
        "positive": v > 0,
        "nonnegative": v >= 0,
        "fraction": 0 <= v <= 1,
    }[check]


def _coerce(src: str, key: str, raw: Any, spec: _F) -> Any:
    def bad() -> ScenarioError:
        return ScenarioError(f"{src}: {key} = {raw!r}: expected {spec.expected()}")

    k = spec.kind
    if k == "float":
        if not _num(raw) or not _range_ok(float(raw), spec.check):
            raise bad()
        return float(raw)
    if k == "int":
        if isinstance(raw, bool) or not isinstance(raw, int) or not _range_ok(raw, spec.check):
            raise bad()
        return int(raw)
    if k == "str":
        if not isinstance(raw, str) or (spec.choices and raw not in spec.choices):
            raise bad()
        return raw
    if k == "bool":
        if not isinstance(raw, bool):
            raise bad()
        return raw
    if k == "floats":
        if not isinstance(raw, list) or not all(_num(v) for v in raw):
            raise bad()
        if spec.length is not None and len(raw) != spec.length:
            raise bad()
        return [float(v) for v in raw]
    if k == "strs":
        if not isinstance(raw, list) or not all(isinstance(v, str) for v in raw):
            raise bad()
        return list(raw)
    if k == "pairs":
        if not isinstance(raw, list) or not all(
            isinstance(p, list) and len(p) == 2 and all(_num(v) for v in p) for p in raw
        ):
            raise bad()
        return [[float(a), float(b)] for a, b in raw]
    if k == "heading":
        if _num(raw):
            return float(raw)
        try:
            return _coerce(src, key, raw, _F("pairs"))
        except ScenarioError:
            raise bad() from None
    if k == "table":
        if not isinstance(raw, dict):
            raise bad()
        return dict(raw)
    raise AssertionError(k)  # pragma: no cover - programming error


_ACT_COMMON = {
    "dead_time": _F("float", 0.0, "nonnegative"),
    "lag": _F("float", 0.0, "nonnegative"),
    "rate": _F("float", None, "positive"),
    "limit": _F("float", None, "positive"),
}
_SENSOR_COMMON = {
    "rate_hz": _F("float", None, "positive"),
    "latency": _F("float", 0.0, "nonnegative"),
    "outages": _F("pairs", []),
}

#: the last keys of the DP position references gnss2 and hpr (one sensor model,
#: workbench.sim.sensors.PositionReferenceSensor): lever arm, resolution, failure modes
_POSITION_REFERENCE = {
    "lever_arm": _F("floats", [0.0, 0.0], length=2),
    "quantisation": _F("float", 0.0, "nonnegative"),
    "freeze": _F("float", None, "nonnegative"),
    "step": _F("floats", None, length=3),
}

#: table path -> key -> spec. ``None`` as a table spec means "free parameters".
SCHEMA: dict[str, dict[str, _F] | None] = {
    "scenario": {
        "name": _F("str", required=True),
        "description": _F("str", ""),
        "duration": _F("float", required=True, check="positive"),
        "tick": _F("float", 0.1, "positive"),
        "seed": _F("int", 0, "nonnegative"),
    },
    "ship": {
        "name": _F("str", required=True),
        "speed": _F("float", None, "nonnegative"),
        "initial": _F("table", {}),
    },
    "environment.wind": {
        "speed": _F("float", 0.0, "nonnegative"),
        "direction": _F("float", 0.0),
        "spectrum": _F("str", "harris", choices=("none", "harris", "norsok")),
        "components": _F("int", 64, "positive"),
        "f_min": _F("float", 1e-3, "positive"),
        "f_max": _F("float", 0.5, "positive"),
    },
    "environment.current": {
        "speed": _F("float", 0.0, "nonnegative"),
        "direction": _F("float", 0.0),
    },
    "environment.waves": {
        "hs": _F("float", required=True, check="positive"),
        "tp": _F("float", required=True, check="positive"),
        "spectrum": _F("str", "jonswap", choices=("jonswap", "pierson-moskowitz")),
        "gamma": _F("float", 3.3, "positive"),
        "direction": _F("float", 0.0),
        "spreading": _F("int", 2, "nonnegative"),
        "frequencies": _F("int", 60, "positive"),
        "directions": _F("int", 9, "positive"),
        "omega_min": _F("float", 0.0, "nonnegative"),
        "omega_max": _F("float", 0.0, "nonnegative"),
        "motion": _F("bool", True),
        "drift": _F("bool", True),
    },
    "actuators.rudder": {**_ACT_COMMON, "input": _F("str", "delta")},
    "actuators.propeller": {**_ACT_COMMON, "input": _F("str", None)},
    "actuators.thrusters": {**_ACT_COMMON, "inputs": _F("strs", [])},
    "sensors.gnss": {
        **_SENSOR_COMMON,
        "noise": _F("float", None, "nonnegative"),
        "drift": _F("float", None, "nonnegative"),
        "drift_time": _F("float", None, "positive"),
        "lever_arm": _F("floats", [0.0, 0.0], length=2),
        "quantisation": _F("float", 0.0, "nonnegative"),
    },
    "sensors.heading": {
        **_SENSOR_COMMON,
        "noise": _F("float", None, "nonnegative"),
        "bias": _F("float", None),
        "oscillation": _F("float", None, "nonnegative"),
        "oscillation_period": _F("float", None, "positive"),
        "quantisation": _F("float", 0.0, "nonnegative"),
    },
    "sensors.rot": {
        **_SENSOR_COMMON,
        "noise": _F("float", None, "nonnegative"),
        "bias": _F("float", 0.0),
        "scale_error": _F("float", None),
    },
    "sensors.log": {
        **_SENSOR_COMMON,
        "noise": _F("float", None, "nonnegative"),
        "quantisation": _F("float", None, "nonnegative"),
    },
    "sensors.wind": {
        **_SENSOR_COMMON,
        "noise_speed": _F("float", None, "nonnegative"),
        "noise_direction": _F("float", None, "nonnegative"),
    },
    "sensors.roll": {
        **_SENSOR_COMMON,
        "noise": _F("float", None, "nonnegative"),
        "noise_rate": _F("float", None, "nonnegative"),
        "bias": _F("float", 0.0),
    },
    "sensors.gnss2": {
        **_SENSOR_COMMON,
        "noise": _F("float", None, "nonnegative"),
        "drift": _F("float", None, "nonnegative"),
        "drift_time": _F("float", None, "positive"),
        "drift_correlation": _F("float", 0.0),
        **_POSITION_REFERENCE,
    },
    "sensors.hpr": {
        **_SENSOR_COMMON,
        "noise": _F("float", None, "nonnegative"),
        "drift": _F("float", None, "nonnegative"),
        "drift_time": _F("float", None, "positive"),
        **_POSITION_REFERENCE,
    },
    "sensors.ais": {
        "position_noise": _F("float", None, "nonnegative"),
        "loss_probability": _F("float", None, "fraction"),
        "latency": _F("float", None, "nonnegative"),
        "origin_lat": _F("float", None),
        "origin_lon": _F("float", None),
        "sog_noise": _F("float", None, "nonnegative"),
        "cog_noise": _F("float", None, "nonnegative"),
        "course_change_rate": _F("float", None, "nonnegative"),
    },
    "sensors.radar": {
        "range_sigma": _F("float", None, "nonnegative"),
        "bearing_sigma": _F("float", None, "nonnegative"),
        "scan_period": _F("float", None, "positive"),
        "max_range": _F("float", None, "positive"),
        "detection_probability": _F("float", None, "fraction"),
        "latency": _F("float", None, "nonnegative"),
    },
    "observer": None,
    "controller": None,
    "tracker": None,
    "traffic_random": {
        "count": _F("int", required=True, check="nonnegative"),
        "ship": _F("str", "kinematic"),
        "length": _F("float", None, "positive"),
        "beam": _F("float", None, "positive"),
        "bearing": _F("floats", [0.0, 360.0], length=2),
        "range": _F("floats", [3000.0, 8000.0], length=2),
        "speed": _F("floats", [2.0, 8.0], length=2),
        "cpa": _F("floats", [0.0, 500.0], length=2),
        "ais_class": _F("str", "A", choices=("A", "B", "none")),
    },
    "reference": {
        "heading": _F("heading", None),
        "waypoints": _F("pairs", None),
        "speed": _F("float", None, "nonnegative"),
        "berth": _F("table", None),
        "position": _F("floats", None, length=2),
    },
    "metrics": None,
    "colav": None,
    "gym": None,
}
_TOP = {"scenario", "ship", "environment", "actuators", "sensors", "observer", "controller",
        "reference", "metrics", "traffic", "traffic_random", "tracker", "colav",
        "gym"}
#: the keys of ``[gym]`` (the learning environment's table, :mod:`workbench.gym`; their
#: values are checked when an environment is built)
GYM_KEYS = frozenset({"action", "observation", "tracks", "inputs", "course_offset_max_deg",
                      "speed_offset_max", "safe_distance", "terminate_on_arrival", "reward"})
#: the numeric options of ``[metrics]`` the metric sets read (``RunContext.option``): a
#: finite number with this check (the table's other keys are the sets' own)
_METRIC_OPTIONS = {"settle": "nonnegative", "settle_distance": "nonnegative",
                   "estimation_warmup": "nonnegative", "roll_limit": "positive"}

#: keys of one ``[[traffic]]`` table (a target ship; angles in deg as everywhere)
TRAFFIC_SCHEMA: dict[str, _F] = {
    "name": _F("str", required=True),
    "ship": _F("str", "kinematic"),
    "length": _F("float", None, "positive"),
    "beam": _F("float", None, "positive"),
    "x": _F("float", required=True),
    "y": _F("float", required=True),
    "heading": _F("float", required=True),
    "speed": _F("float", required=True, check="nonnegative"),
    "mmsi": _F("int", None, "positive"),
    "ais_class": _F("str", "A", choices=("A", "B", "none")),
    "waypoints": _F("pairs", None),
    "controller": _F("table", None),
    "colav": _F("table", None),
}
#: tracker types of ``[tracker] type``
TRACKER_TYPES = ("mtt", "truth", "none")
_GROUPS = {"environment", "actuators", "sensors"}


def _check_preset(src: str, value: Any) -> None:
    from workbench.sim.sensors import PRESETS

    if value not in PRESETS:
        raise ScenarioError(f"{src}: sensors.preset = {value!r}: expected one of "
                            f"{', '.join(PRESETS)}")


def validate_table(src: str, path: str, raw: Any, specs: dict[str, _F]) -> dict[str, Any]:
    """The table ``[path]`` of ``src`` checked key by key against ``specs`` (unknown keys,
    types and ranges), as a scenario file's tables are; a ScenarioError names the key."""
    if not isinstance(raw, dict):
        raise ScenarioError(f"{src}: [{path}] = {raw!r}: expected a table")
    unknown = sorted(set(raw) - set(specs))
    if unknown:
        raise ScenarioError(
            f"{src}: [{path}] has unknown key(s) {', '.join(unknown)}; "
            f"known keys: {', '.join(specs)}"
        )
    out: dict[str, Any] = {}
    for key, spec in specs.items():
        if key in raw:
            out[key] = _coerce(src, f"{path}.{key}", raw[key], spec)
        elif spec.required:
            raise ScenarioError(f"{src}: {path}.{key} is missing; expected {spec.expected()}")
        elif spec.default is not None:
            out[key] = copy.deepcopy(spec.default)
    return out


def _free_table(src: str, path: str, raw: Any, need_type: bool) -> dict[str, Any]:
    if not isinstance(raw, dict):
        raise ScenarioError(f"{src}: [{path}] = {raw!r}: expected a table")
    out = dict(raw)
    if need_type:
        if not isinstance(out.get("type"), str):
            raise ScenarioError(
                f"{src}: {path}.type = {out.get('type')!r}: expected a string naming a "
                f"registered {path} (workbench.sim.components)"
            )
        if "rate_hz" in out:
            out["rate_hz"] = _coerce(src, f"{path}.rate_hz", out["rate_hz"],
                                     _F("float", check="positive"))
    return out


def check_name(name: Any, key: str = "name") -> str:
    """``name`` if it is a safe file-name part: letters, digits, ``.``, ``_``, ``-``.

    Scenario and campaign names become folder and file names (campaign stores,
    baselines); a name with a ``/``, ``..`` or another character could lead
    outside the chosen output folder.

    Raises
    ------
    InputError
        Not a string, empty, longer than 128 characters, ``.``/``..`` or a leading
        ``.``, or another character.

    >>> check_name("kvlcc2-los_v1.2")
    'kvlcc2-los_v1.2'
    """
    return check_ship_name(name, key, InputError)  # the one rule, as ship names


def _check_multiple(src: str, key: str, seconds: float, tick: float) -> None:
    n = round(seconds / tick)
    if abs(n * tick - seconds) > 1e-9 * max(1.0, seconds):
        raise ScenarioError(
            f"{src}: {key} = {seconds!r} s: expected a multiple of the tick {tick!r} s"
        )


def validate_scenario(raw: Mapping[str, Any], source: str = "<memory>",
                      plant_info: tuple[str, tuple[str, ...]] | None = None,
                      traffic_info: Mapping[str, Mapping[str, Any]] | None = None,
                      plant_scale: Mapping[str, float] | None = None
                      ) -> dict[str, Any]:
    """Validate a raw scenario document and return the clean nested dict.

    Parameters
    ----------
    raw : mapping
        The TOML document as read.
    source : str
        File name used in error messages.
    plant_info : (str, tuple of str), optional
        Family word and state names of a plant object that replaces the ship
        (then ``ship.name`` need not be a registered ship).
    traffic_info : mapping, optional
        By target name, the facts of a plant object given as that target's ship
        (:func:`traffic_facts`): a ``[[traffic]]`` table of that name whose ``ship`` is
        the object's name is checked against them, and its ship need not be a
        registered one.
    plant_scale : mapping, optional
        ``U0`` (m/s), ``L`` and ``B`` (m) of the plant object that replaces the ship
        (:func:`workbench.physics_bounds.own_ship_scale`): the initial-state checks read
        them instead of a ship file.

    Returns
    -------
    dict
        Same layout, defaults filled, numbers as floats (TOML units: degrees).

    Raises
    ------
    ScenarioError
        Naming the file, the key and the expected type or range.
    """
    src = source
    unknown = sorted(set(raw) - _TOP)
    if unknown:
        raise ScenarioError(
            f"{src}: unknown table(s) {', '.join(unknown)}; known: {', '.join(sorted(_TOP))}"
        )
    for req in ("scenario", "ship"):
        if req not in raw:
            raise ScenarioError(f"{src}: table [{req}] is missing")
    data: dict[str, Any] = {}
    for path, specs in SCHEMA.items():
        head, _, sub = path.partition(".")
        if sub:
            group = raw.get(head, {})
            if not isinstance(group, dict):
                raise ScenarioError(f"{src}: [{head}] = {group!r}: expected a table")
            known = {p.partition(".")[2] for p in SCHEMA if p.startswith(head + ".")}
            if head == "sensors" and "preset" in group and "preset" not in data.get(head, {}):
                _check_preset(src, group["preset"])
                data.setdefault(head, {})["preset"] = group["preset"]
            extra = sorted(set(group) - known - ({"preset"} if head == "sensors" else set()))
            if extra:
                raise ScenarioError(
                    f"{src}: [{head}] has unknown table(s) {', '.join(extra)}; "
                    f"known: {', '.join(sorted(known))}"
                )
            if sub not in group:
                continue
            data.setdefault(head, {})[sub] = validate_table(src, path, group[sub], specs or {})
        elif head in raw:
            if specs is None:
                data[head] = _free_table(src, head, raw[head],
                                         head in ("observer", "controller", "tracker"))
            else:
                data[head] = validate_table(src, head, raw[head], specs)
    for g in _GROUPS:
        data.setdefault(g, {})
    sc = data["scenario"]
    try:
        check_name(sc["name"], "scenario.name")
    except InputError as exc:
        raise ScenarioError(f"{src}: {exc}") from None
    tick = sc["tick"]
    if tick > sc["duration"]:
        raise ScenarioError(f"{src}: scenario.tick = {tick!r} s: expected <= scenario.duration")
    _check_multiple(src, "scenario.duration", sc["duration"], tick)
    for group in ("actuators", "sensors"):
        for name, table in data[group].items():
            if not isinstance(table, dict):  # sensors.preset
                continue
            for key in ("dead_time", "latency"):
                if key in table:
                    _check_multiple(src, f"{group}.{name}.{key}", table[key], tick)
            if table.get("rate_hz") is not None and group == "sensors":
                _check_multiple(src, f"{group}.{name}.rate_hz (period 1/rate_hz)",
                                1.0 / table["rate_hz"], tick)
    for comp in ("observer", "controller"):
        if comp in data and "rate_hz" in data[comp]:
            _check_multiple(src, f"{comp}.rate_hz (period 1/rate_hz)",
                            1.0 / data[comp]["rate_hz"], tick)
    waves = data["environment"].get("waves")
    if waves is not None:  # ranges the types above do not express
        if not 1.0 <= waves["gamma"] <= 7.0:
            raise ScenarioError(f"{src}: environment.waves.gamma = {waves['gamma']!r}: "
                                "expected a JONSWAP peak factor in [1, 7]")
        if waves["spreading"] > 30:
            raise ScenarioError(f"{src}: environment.waves.spreading = {waves['spreading']!r}: "
                                "expected a cos-2s exponent in 0..30 (0: long-crested)")
        if waves["omega_max"] and waves["omega_max"] <= waves["omega_min"]:
            raise ScenarioError(f"{src}: environment.waves.omega_max = {waves['omega_max']!r}: "
                                f"expected > omega_min = {waves['omega_min']!r} rad/s")
    ref = data.get("reference", {})
    if isinstance(ref.get("heading"), list):
        times = [p[0] for p in ref["heading"]]
        if not ref["heading"] or any(b < a for a, b in zip(times, times[1:], strict=False)):
            raise ScenarioError(
                f"{src}: reference.heading = {ref['heading']!r}: expected [t, deg] pairs "
                "with non-decreasing times"
            )
    if "traffic" in raw:
        data["traffic"] = _check_traffic(src, raw["traffic"], data, traffic_info)
    if "tracker" in data and data["tracker"]["type"] not in TRACKER_TYPES:
        raise ScenarioError(f"{src}: tracker.type = {data['tracker']['type']!r}: expected one "
                            f"of {', '.join(repr(t) for t in TRACKER_TYPES)}")
    tr = data.get("traffic_random")
    if tr is not None:
        for key in ("range", "speed", "cpa"):
            lo, hi = tr[key]
            if not 0.0 <= lo <= hi:
                raise ScenarioError(f"{src}: traffic_random.{key} = {tr[key]!r}: expected "
                                    "[low, high] with 0 <= low <= high")
        if tr["cpa"][1] >= tr["range"][0] and tr["count"] > 0:
            raise ScenarioError(f"{src}: traffic_random.cpa = {tr['cpa']!r} m: expected below "
                                f"the smallest range {tr['range'][0]!r} m")
        _check_traffic_ship(src, "traffic_random.ship", tr["ship"])
    if "metrics" in data:
        sets = data["metrics"].get("sets", ["basic"])
        data["metrics"]["sets"] = _coerce(src, "metrics.sets", sets, _F("strs"))
        for key, check in _METRIC_OPTIONS.items():  # checked, kept as written
            if key in data["metrics"]:
                _coerce(src, f"metrics.{key}", data["metrics"][key], _F("float", check=check))
    unknown = sorted(set(data.get("gym", {})) - GYM_KEYS)
    if unknown:  # at load, so that a run (not only an environment) refuses a typo
        raise ScenarioError(f"{src}: [gym] has unknown key(s) {', '.join(unknown)}; known: "
                            f"{', '.join(sorted(GYM_KEYS))}")
    if "colav" in data:  # the avoidance layer's table (controllers.colav.factory)
        from controllers.colav.factory import validate_section

        try:
            data["colav"] = validate_section(data["colav"])
        except InputError as exc:
            raise ScenarioError(f"{src}: {exc}") from None
        ctl_type = (data.get("controller") or {}).get("type")
        if isinstance(ctl_type, str) and ctl_type != "los":  # else the table acts on nothing
            raise ScenarioError(f"{src}: [colav]: the avoidance layer sits in the los path "
                                "follower between guidance and autopilot; expected "
                                f"[controller] type = 'los', not {ctl_type!r}")
    _check_ship(src, data, plant_info)
    from workbench.physics_bounds import check_scenario_physics, ship_scale

    scale = ship_scale(data["ship"]["name"], plant_info) if plant_info is None else (
        dict(plant_scale) if plant_scale else None)
    check_scenario_physics(src, data, ScenarioError, scale, traffic_info)
    return data


def _check_traffic_ship(src: str, key: str, ship: str) -> None:
    """``ship`` is ``"kinematic"`` or a ship of :func:`plants.registry.load_ship`."""
    if ship == "kinematic":
        return
    from plants.registry import ship_file

    try:
        ship_file(ship)
    except WorkbenchError as exc:
        raise ScenarioError(f"{src}: {key}: {exc} (or \"kinematic\")") from None


def traffic_facts(plants: Mapping[str, Any] | None) -> dict[str, dict[str, Any]] | None:
    """The facts the scenario checks read of plant objects given as targets' ships.

    Parameters
    ----------
    plants : mapping of str to Plant, or None
        By target name (:func:`workbench.sim.traffic.traffic_plants`).

    Returns
    -------
    dict or None
        By target name: ``ship`` (the object's name, which its table records) and the
        object's ``U0`` (m/s), ``L`` and ``B`` (m)
        (:func:`workbench.physics_bounds.plant_scale`); None without objects.
    """
    if plants is None:
        return None
    if not isinstance(plants, Mapping):
        raise InputError(f"traffic = {plants!r:.80}: expected a mapping of target names to "
                         "plant objects")
    if not plants:
        return None
    from plants.core import check_plant
    from workbench.physics_bounds import plant_scale

    return {str(k): {"ship": str(p.name), **plant_scale(p)}
            for k, p in ((k, check_plant(v, f"traffic[{k!r}]")) for k, v in plants.items())}


def _check_traffic(src: str, raw: Any, data: dict[str, Any],
                   given: Mapping[str, Mapping[str, Any]] | None = None
                   ) -> list[dict[str, Any]]:
    """The ``[[traffic]]`` tables, each checked against :data:`TRAFFIC_SCHEMA`; a ship
    given as a plant object (``given``, :func:`traffic_facts`) is not looked up."""
    if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw):
        raise ScenarioError(f"{src}: traffic = {raw!r}: expected a list of tables "
                            "([[traffic]] in TOML)")
    out: list[dict[str, Any]] = []
    names: set[str] = set()
    mmsis: set[int] = set()
    for i, tab in enumerate(raw):
        path = f"traffic[{i}]"
        t = validate_table(src, path, tab, TRAFFIC_SCHEMA)
        try:
            check_name(t["name"], f"{path}.name")
        except InputError as exc:
            raise ScenarioError(f"{src}: {exc}") from None
        if t["name"] in names:
            raise ScenarioError(f"{src}: {path}.name = {t['name']!r}: expected a name not "
                                "used by another target")
        names.add(t["name"])
        if (given or {}).get(t["name"], {}).get("ship") != t["ship"]:
            _check_traffic_ship(src, f"{path}.ship", t["ship"])
        if t["ship"] == "kinematic":
            for key in ("length", "beam"):
                if key not in t:
                    raise ScenarioError(f"{src}: {path}.{key} is missing; expected the "
                                        "size of the kinematic target, m (> 0)")
            if "controller" in t:
                raise ScenarioError(f"{src}: {path}.controller: a kinematic target moves "
                                    "exactly (straight or along waypoints); expected no "
                                    "controller, or a ship with a plant")
        elif "length" in t or "beam" in t:
            raise ScenarioError(f"{src}: {path}: length and beam come from ship "
                                f"{t['ship']!r}; give them only for ship = \"kinematic\"")
        if "waypoints" in t and "controller" in t and t["controller"].get("type") != "los":
            raise ScenarioError(f"{src}: {path}: expected one behaviour, waypoints or "
                                "controller, not both (or a controller of type 'los', "
                                "whose route the waypoints are)")
        if "colav" in t and ("waypoints" not in t or t["ship"] == "kinematic"):
            raise ScenarioError(f"{src}: {path}.colav: an acting target needs a ship with a "
                                "plant and waypoints (its path follower asks the layer)")
        if "waypoints" in t and not t["waypoints"]:
            raise ScenarioError(f"{src}: {path}.waypoints = []: expected [[x, y], ...] m")
        ctl = t.get("controller")
        if ctl is not None:
            t["controller"] = _free_table(src, f"{path}.controller", ctl, True)
            if "rate_hz" in t["controller"]:
                _check_multiple(src, f"{path}.controller.rate_hz (period 1/rate_hz)",
                                1.0 / t["controller"]["rate_hz"], data["scenario"]["tick"])
        mmsi = t.get("mmsi", 200000001 + i)
        if not 1 <= mmsi <= 999999999 or mmsi in mmsis:
            raise ScenarioError(f"{src}: {path}.mmsi = {mmsi!r}: expected a 9-digit number "
                                "not used by another target")
        mmsis.add(mmsi)
        out.append(t)
    return out


def _check_ship(src: str, data: dict[str, Any],
                plant_info: tuple[str, tuple[str, ...]] | None = None) -> None:
    from plants.parameters import read_ship_file
    from plants.registry import plant_class, ship_file

    if plant_info is not None:
        data["ship"]["_family"] = plant_info[0]
        names = list(plant_info[1])
    else:
        try:
            path = ship_file(data["ship"]["name"])
            doc = read_ship_file(path)
            cls = plant_class(doc["ship"]["model"])
        except WorkbenchError as exc:
            raise ScenarioError(f"{src}: ship.name: {exc}") from None
        data["ship"]["_family"] = doc["ship"]["family"]
        names = [s.name for s in cls.STATES]
    for key, val in data["ship"].get("initial", {}).items():
        if key not in names:
            raise ScenarioError(
                f"{src}: ship.initial.{key}: not a state of {data['ship']['name']} "
                f"(states: {', '.join(names)})"
            )
        if not _num(val):
            raise ScenarioError(f"{src}: ship.initial.{key} = {val!r}: expected a finite number")
        data["ship"]["initial"][key] = float(val)


# ----------------------------------------------------------------------------- Scenario
@dataclass
class Scenario:
    """A validated scenario.

    Attributes
    ----------
    name : str
    plant_model : str
        Family word of the ship's model (``mmg``, ``nomoto`` ...).
    description : str
    data : dict
        The validated nested dict (TOML units: degrees for angles).
    source : Path or None
        The file it came from.
    overrides : dict
        Dotted keys set by :meth:`with_overrides`.
    plant_info : (str, tuple of str) or None
        Family and state names of a plant object given in place of the ship.
    traffic_info : dict or None
        By target name, the facts of a plant object given as that target's ship
        (:func:`traffic_facts`), which the traffic checks read instead of a ship file.
    plant_scale : dict or None
        The service speed, length and beam of the plant object given in place of the
        ship (:func:`workbench.physics_bounds.own_ship_scale`), which the initial-state
        checks read.

    Examples
    --------
    >>> import workbench as wb
    >>> sc = wb.load_scenario("kvlcc2-heading-autopilot")
    >>> sc.name, sc.plant_model, sc.tick
    ('kvlcc2-heading-autopilot', 'mmg', 0.1)
    >>> sc.with_overrides({"environment.wind.speed": 5.0}).data["environment"]["wind"]["speed"]
    5.0
    """

    name: str
    plant_model: str
    description: str
    data: dict[str, Any]
    source: Path | None = None
    overrides: dict[str, Any] = field(default_factory=dict)
    plant_info: tuple[str, tuple[str, ...]] | None = None
    traffic_info: dict[str, dict[str, Any]] | None = None
    plant_scale: dict[str, float] | None = None

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any], source: str = "<dict>",
                  plant: Any = None, traffic: Mapping[str, Any] | None = None) -> Scenario:
        """A scenario from a nested dict laid out as the TOML file, with the same validation.

        Parameters
        ----------
        doc : mapping
            ``{"scenario": {...}, "ship": {...}, ...}`` in the file's units
            (degrees for angles).
        source : str
            Name used in error messages.
        plant : Plant, optional
            A plant object that will replace the ship (its family and state
            names are checked instead of the registry's).
        traffic : mapping of str to Plant, optional
            Plant objects that will be targets' ships, by target name
            (:func:`workbench.sim.traffic.traffic_plants`): their tables record their
            names, and their service speed, length and beam are checked instead of
            a ship file's (:func:`traffic_facts`).

        Returns
        -------
        Scenario

        Raises
        ------
        ScenarioError
            As for a file: naming the key, the value and what was expected.

        Examples
        --------
        >>> import workbench as wb
        >>> sc = wb.Scenario.from_dict({
        ...     "scenario": {"name": "my-turn", "duration": 60.0},
        ...     "ship": {"name": "kvlcc2"},
        ...     "reference": {"heading": [[0.0, 0.0], [10.0, 10.0]]},
        ...     "controller": {"type": "heading-pid"}})
        >>> sc.name, sc.duration, sc.plant_model
        ('my-turn', 60.0, 'mmg')
        >>> wb.Scenario.from_dict({"scenario": {"name": "x"},
        ...                        "ship": {"name": "kvlcc2"}})  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        workbench.sim.scenario.ScenarioError: <dict>: scenario.duration is missing; ...
        """
        if not isinstance(doc, Mapping):
            raise ScenarioError(f"{source}: doc = {doc!r}: expected a dict of tables")
        info = None
        if plant is not None:
            info = (str(plant.FAMILY), tuple(plant.state_names))
        raw = copy.deepcopy(dict(doc))
        if isinstance(raw.get("ship"), dict):
            raw["ship"].pop("_family", None)
        facts = traffic_facts(traffic)
        from workbench.physics_bounds import own_ship_scale

        scale = None if plant is None else own_ship_scale(plant)
        data = validate_scenario(raw, source, info, facts, scale)
        sc = data["scenario"]
        return cls(sc["name"], data["ship"]["_family"], sc["description"], data, None,
                   plant_info=info, traffic_info=facts, plant_scale=scale)

    @property
    def duration(self) -> float:
        """Duration, s."""
        return float(self.data["scenario"]["duration"])

    @property
    def tick(self) -> float:
        """Base tick, s."""
        return float(self.data["scenario"]["tick"])

    @property
    def seed(self) -> int:
        """Default seed."""
        return int(self.data["scenario"]["seed"])

    def with_overrides(self, overrides: Mapping[str, Any]) -> Scenario:
        """A copy with dotted keys set (``{"environment.wind.speed": 5.0}``), validated again.

        Raises
        ------
        ScenarioError
            A key that walks through a non-table, or a value that fails validation.
        """
        if not isinstance(overrides, Mapping):
            raise ScenarioError(f"{self.source or self.name}: overrides = {overrides!r:.80}: "
                                "expected a mapping of dotted keys to values, e.g. "
                                "{'scenario.duration': 60.0}")
        raw = copy.deepcopy(self.data)
        raw["ship"].pop("_family", None)
        for dotted, value in overrides.items():
            parts = str(dotted).split(".")
            node: Any = raw
            for p in parts[:-1]:
                nxt = node.setdefault(p, {}) if isinstance(node, dict) else None
                if not isinstance(nxt, dict):
                    raise ScenarioError(
                        f"{self.source or self.name}: override {dotted!r}: {p!r} is not a table"
                    )
                node = nxt
            node[parts[-1]] = value
        src = f"{self.source or self.name} (with overrides {dict(overrides)!r})"
        data = validate_scenario(raw, src, self.plant_info, self.traffic_info,
                                 self.plant_scale)
        return Scenario(self.name, data["ship"]["_family"], self.description, data, self.source,
                        {**self.overrides, **dict(overrides)}, self.plant_info,
                        self.traffic_info, self.plant_scale)


def scenario_path(name_or_path: str | Path) -> Path:
    """The file of a built-in scenario name, or the path itself if it is a TOML file."""
    p = Path(name_or_path)
    if p.suffix == ".toml":
        if not p.is_file():
            raise ScenarioError(f"scenario file {str(p)!r} does not exist")
        return p
    cand = SCENARIO_DIR / f"{name_or_path}.toml"
    if NAME_CHARS.issuperset(str(name_or_path)) and not str(name_or_path).startswith(".") \
            and cand.is_file():  # a name, never a path out of the folder
        return cand
    names = ", ".join(s["name"] for s in list_scenarios())
    raise ScenarioError(f"scenario {str(name_or_path)!r} is unknown; built-in scenarios: {names}")


def load_scenario(name_or_path: str | Path | Scenario) -> Scenario:
    """Load and validate a built-in scenario by name, or a scenario TOML file.

    Parameters
    ----------
    name_or_path : str, Path or Scenario
        A name from :func:`list_scenarios`, a path to a TOML file, a Scenario
        (returned unchanged) or ``"trafficgen:<type>[+<type>...][@<seed>]"``: a
        structured encounter of DNV's trafficgen
        (:func:`workbench.sim.encounters.encounter_scenario`).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Unknown name, unreadable file, or a validation error naming file and key.
    """
    if isinstance(name_or_path, Scenario):
        return name_or_path
    if isinstance(name_or_path, str) and name_or_path.startswith("trafficgen:"):
        from workbench.sim.encounters import encounter_scenario

        try:
            return Scenario.from_dict(encounter_scenario(name_or_path), name_or_path)
        except InputError as exc:
            raise ScenarioError(str(exc)) from None
    if not isinstance(name_or_path, str | os.PathLike):
        raise ScenarioError(f"scenario = {type(name_or_path).__name__} object "
                            f"{name_or_path!r:.80}: expected a built-in scenario name "
                            "(workbench scenarios), a TOML path or a Scenario")
    path = scenario_path(name_or_path)
    raw = read_toml(path, "a TOML scenario", ScenarioError)
    data = validate_scenario(raw, str(path))
    sc = data["scenario"]
    return Scenario(sc["name"], data["ship"]["_family"], sc["description"], data, path)


def list_scenarios() -> list[dict[str, str]]:
    """The built-in scenarios: ``name``, ``plant_model``, ``description``, sorted by name."""
    out = []
    for path in sorted(SCENARIO_DIR.glob("*.toml")):
        s = load_scenario(path)
        out.append({"name": s.name, "plant_model": s.plant_model, "description": s.description})
    return out


def degrees_to_rad(value: float) -> float:
    """deg -> rad (scenario files carry degrees)."""
    return math.radians(value)

