"""Physical ranges of scenario values, checked when a scenario is validated.

The scenario schema (:data:`workbench.sim.scenario.SCHEMA`) checks types and
signs; this module checks magnitudes against physics and the run, each bound
stated in :data:`SCENARIO_BOUNDS` with its reason (actuator limits and rates are
checked against the ship's own by :mod:`workbench.dynamics.actuators`), plus the rules that relate
values: latencies and dead times at most the run, a sea that does not
break (steepness ``Hs / lambda_p <= 1/7``, ``lambda_p = g Tp^2 / (2 pi)``,
Michell 1893), an initial straight-run speed within the ship's model validity
(:data:`SPEED_FACTOR` times the service speed; ``[ship.initial]`` speeds ``u``, ``v``
within the same, the yaw rate within ``|r| L / U0 <=`` :data:`YAW_RATE_FACTOR`,
angles and positions within their ranges), target ships (at most
:data:`MAX_TARGETS` per run, positions within :data:`MAX_POSITION_M`, headings
within one turn, speeds within :data:`MAX_TARGET_SPEED` and a full-plant target's
own model range, kinematic sizes within :data:`MAX_TARGET_SIZE_M`, no hull
overlapping the own ship's or another target's at t = 0, random ranges from the
own ship's length on), gust band ``f_min < f_max``, and
the spectral sizes bounded as :mod:`workbench.limits` does it (wind sinusoids,
wave frequency x direction bins, and their product with the ticks).

Every failure names the file, the key, the value and the range.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from workbench.limits import check_size

__all__ = ["SCENARIO_BOUNDS", "SPEED_FACTOR", "MAX_SPECTRAL_COMPONENTS", "MAX_SPECTRAL_CELLS",
           "MAX_STEEPNESS", "MAX_LEVER_ARM_M", "MAX_TARGETS", "MAX_POSITION_M",
           "MAX_TARGET_SPEED", "MAX_TARGET_SIZE_M", "YAW_RATE_FACTOR", "check_scenario_physics",
           "ship_scale", "plant_scale", "own_ship_scale", "hulls_overlap"]

#: dotted key -> (low, high, unit, reason); angles in the TOML's degrees.
SCENARIO_BOUNDS: dict[str, tuple[float, float, str, str]] = {
    "environment.wind.speed": (0.0, 80.0, "m/s", "above the strongest gust recorded (113 m/s "
                               "gust, 80 m/s sustained)"),
    "environment.wind.direction": (-360.0, 360.0, "deg", "one turn either way"),
    "environment.wind.f_max": (0.0, 10.0, "Hz", "gust spectra end well below 10 Hz"),
    "environment.current.speed": (0.0, 8.0, "m/s", "above the fastest tidal race (about 7 m/s)"),
    "environment.current.direction": (-360.0, 360.0, "deg", "one turn either way"),
    "environment.waves.hs": (0.0, 30.0, "m", "above the largest significant height measured"),
    "environment.waves.tp": (1.0, 30.0, "s", "ocean wind seas and swell"),
    "environment.waves.direction": (-360.0, 360.0, "deg", "one turn either way"),
    "environment.waves.omega_max": (0.0, 20.0, "rad/s", "far above the wave spectra"),
    "sensors.gnss.noise": (0.0, 1000.0, "m", "a GNSS fix worse than 1 km is no fix"),
    "sensors.gnss.drift": (0.0, 1000.0, "m", "a GNSS fix worse than 1 km is no fix"),
    "sensors.gnss.quantisation": (0.0, 1000.0, "m", "a GNSS fix worse than 1 km is no fix"),
    "sensors.heading.noise": (0.0, 180.0, "deg", "half a turn"),
    "sensors.heading.bias": (-180.0, 180.0, "deg", "half a turn"),
    "sensors.heading.oscillation": (0.0, 180.0, "deg", "half a turn"),
    "sensors.heading.quantisation": (0.0, 180.0, "deg", "half a turn"),
    "sensors.rot.noise": (0.0, 60.0, "deg/s", "above any ship's yaw rate"),
    "sensors.rot.bias": (-60.0, 60.0, "deg/s", "above any ship's yaw rate"),
    "sensors.rot.scale_error": (-1.0, 1.0, "-", "a relative error of 100 %"),
    "sensors.log.noise": (0.0, 50.0, "m/s", "above any ship's speed"),
    "sensors.log.quantisation": (0.0, 50.0, "m/s", "above any ship's speed"),
    "sensors.wind.noise_speed": (0.0, 80.0, "m/s", "the wind speed bound"),
    "sensors.wind.noise_direction": (0.0, 180.0, "deg", "half a turn"),
    "reference.speed": (0.0, 50.0, "m/s", "above any displacement ship"),
    "sensors.ais.position_noise": (0.0, 1000.0, "m", "an AIS position worse than 1 km is no fix"),
    "sensors.ais.sog_noise": (0.0, 102.2, "kn", "the AIS SOG field ends at 102.2 kn"),
    "sensors.ais.cog_noise": (0.0, 180.0, "deg", "half a turn"),
    "sensors.ais.course_change_rate": (0.0, 60.0, "deg/s", "above any ship's yaw rate"),
    "sensors.ais.origin_lat": (-80.0, 80.0, "deg", "a flat earth about the origin"),
    "sensors.ais.origin_lon": (-180.0, 180.0, "deg", "longitudes"),
    "sensors.radar.range_sigma": (0.0, 10000.0, "m", "a radar range worse than 10 km is no echo"),
    "sensors.radar.bearing_sigma": (0.0, 180.0, "deg", "half a turn"),
    "sensors.radar.max_range": (0.0, 200000.0, "m", "beyond the radar horizon of any mast "
                                "(about 100 NM)"),
}
#: Targets of one run ([[traffic]] and [traffic_random] together): the tracker and the
#: encounter metrics grow with their square.
MAX_TARGETS = 500
#: Largest |x|, |y| of a position (targets, waypoints, initial states), m: the flat-earth
#: AIS frame about the origin (workbench.sim.traffic_sensors) holds to about 1000 km.
MAX_POSITION_M = 1.0e6
#: Largest speed of a target or a random target draw, m/s (above any displacement ship).
MAX_TARGET_SPEED = 50.0
#: Largest ship length and beam of a kinematic target, m (the longest ship is 458 m).
MAX_TARGET_SIZE_M = (500.0, 100.0)
#: Initial yaw rate validity: |r| L / U0 at most this (a tactical diameter of 1.5 L gives
#: about 1.3 at the service speed; SPEED_FACTOR times faster turns the same circle).
YAW_RATE_FACTOR = 2.0 * 3.0
#: Lever arm of the GNSS antenna, largest |component|, m (the longest ship is 458 m).
MAX_LEVER_ARM_M = 500.0
#: Initial straight-run speed validity: at most this times the service speed.
SPEED_FACTOR = 3.0
#: Largest steepness Hs / lambda_p of a sea that does not break (Michell 1893: 1/7).
MAX_STEEPNESS = 1.0 / 7.0
#: Sinusoids of one gust realisation, or frequency x direction bins of one sea.
MAX_SPECTRAL_COMPONENTS = 100_000
#: Ticks x spectral components (the work of drawing the series on the tick grid).
MAX_SPECTRAL_CELLS = 2_000_000_000


def _get(data: Mapping[str, Any], dotted: str) -> Any:
    cur: Any = data
    for part in dotted.split("."):
        if not isinstance(cur, Mapping) or part not in cur:
            return None
        cur = cur[part]
    return cur


def check_scenario_physics(src: str, data: Mapping[str, Any], error: Callable[[str], Exception],
                           ship: Mapping[str, float] | None = None,
                           traffic: Mapping[str, Mapping[str, Any]] | None = None) -> None:
    """Refuse values outside their physical range (see the module docstring).

    Parameters
    ----------
    src : str
        The file (named in messages).
    data : mapping
        The validated scenario (TOML units).
    error : callable
        Makes the exception from a message (``ScenarioError``).
    ship : mapping, optional
        The ship's ``U0`` (m/s) and ``L`` (m) for the initial-state checks.
    traffic : mapping, optional
        By target name, the facts of a plant object given as that target's ship
        (:attr:`workbench.sim.scenario.Scenario.traffic_info`: ``ship``, its name, and
        :func:`plant_scale`), read instead of the ship file of that name.

    Raises
    ------
    Exception
        ``error(message)`` for the first value out of range.
    """
    for key, (lo, hi, unit, why) in SCENARIO_BOUNDS.items():
        v = _get(data, key)
        if v is not None and not (lo <= float(v) <= hi):
            raise error(f"{src}: {key} = {v!r} {unit}: expected within [{lo:g}, {hi:g}] {unit} "
                        f"({why})")
    duration = float(data["scenario"]["duration"])
    tick = float(data["scenario"]["tick"])
    n_ticks = check_size(f"{src}: scenario.duration / scenario.tick", duration / tick,
                         2**62, "ticks")
    for group, key in (("sensors", "latency"), ("actuators", "dead_time")):
        for name, table in data.get(group, {}).items():
            v = table.get(key) if isinstance(table, Mapping) else None
            if v is not None and v > duration:
                raise error(f"{src}: {group}.{name}.{key} = {v!r} s: expected at most the run "
                            f"(scenario.duration = {duration!r} s)")
    arm = _get(data, "sensors.gnss.lever_arm")
    if arm is not None and max(abs(float(a)) for a in arm) > MAX_LEVER_ARM_M:
        raise error(f"{src}: sensors.gnss.lever_arm = {arm!r} m: expected components within "
                    f"+-{MAX_LEVER_ARM_M:g} m (the longest ship is 458 m)")
    wind = _get(data, "environment.wind")
    if wind is not None:
        if wind["f_min"] >= wind["f_max"]:
            raise error(f"{src}: environment.wind.f_min = {wind['f_min']!r} Hz: expected below "
                        f"f_max = {wind['f_max']!r} Hz")
        check_size(f"{src}: environment.wind.components = {wind['components']}",
                   wind["components"], MAX_SPECTRAL_COMPONENTS, "sinusoids")
        check_size(f"{src}: environment.wind.components x {n_ticks} ticks",
                   float(wind["components"]) * n_ticks, MAX_SPECTRAL_CELLS, "evaluations")
    waves = _get(data, "environment.waves")
    if waves is not None:
        lam = 9.81 * waves["tp"] ** 2 / (2.0 * math.pi)
        if waves["hs"] / lam > MAX_STEEPNESS:
            raise error(f"{src}: environment.waves.hs = {waves['hs']!r} m with tp = "
                        f"{waves['tp']!r} s: steepness Hs / lambda_p = {waves['hs'] / lam:.3g} "
                        f"beyond breaking (expected <= 1/7; hs <= {MAX_STEEPNESS * lam:.3g} m)")
        nd = waves["directions"] if waves["spreading"] > 0 else 1
        bins = float(waves["frequencies"]) * nd
        check_size(f"{src}: environment.waves.frequencies x directions = "
                   f"{waves['frequencies']} x {nd}", bins, MAX_SPECTRAL_COMPONENTS, "bins")
        check_size(f"{src}: environment.waves bins x {n_ticks} ticks", bins * n_ticks,
                   MAX_SPECTRAL_CELLS, "evaluations")
    if ship:
        U0 = float(ship["U0"])
        s = data["ship"]
        vmax = SPEED_FACTOR * U0
        if s.get("speed") is not None and s["speed"] > vmax:
            raise error(f"{src}: ship.speed = {s['speed']!r} m/s: expected at most "
                        f"{SPEED_FACTOR:g} x the service speed ({vmax:.4g} m/s), where the "
                        "ship's model holds")
    _check_initial(src, data, error, ship)
    _check_traffic(src, data, error, ship, traffic)


#: [ship.initial] angle states (deg, deg/s in the file) and their range
_INITIAL_ANGLES = {"psi": (360.0, "deg", "one turn either way"),
                   "phi": (90.0, "deg", "a ship on her beam ends"),
                   "delta": (90.0, "deg", "a rudder across the flow"),
                   "p": (60.0, "deg/s", "above any ship's roll rate")}


def _check_initial(src: str, data: Mapping[str, Any], error: Callable[[str], Exception],
                   ship: Mapping[str, float] | None) -> None:
    """``[ship.initial]``: positions, angles, speeds and yaw rate within the model's range."""
    for key, val in data["ship"].get("initial", {}).items():
        v = float(val)
        if key in ("x", "y") and abs(v) > MAX_POSITION_M:
            raise error(f"{src}: ship.initial.{key} = {val!r} m: expected within "
                        f"+-{MAX_POSITION_M:g} m (the flat-earth frame of the run)")
        if key in _INITIAL_ANGLES:
            lim, unit, why = _INITIAL_ANGLES[key]
            if abs(v) > lim:
                raise error(f"{src}: ship.initial.{key} = {val!r} {unit}: expected within "
                            f"+-{lim:g} {unit} ({why})")
        if ship and key in ("u", "v") and abs(v) > SPEED_FACTOR * float(ship["U0"]):
            vmax = SPEED_FACTOR * float(ship["U0"])
            raise error(f"{src}: ship.initial.{key} = {val!r} m/s: expected within "
                        f"+-{vmax:.4g} m/s ({SPEED_FACTOR:g} x the service speed, where the "
                        "ship's model holds)")
        if ship and key == "r":
            rmax = math.degrees(YAW_RATE_FACTOR * float(ship["U0"]) / float(ship["L"]))
            if abs(v) > rmax:
                raise error(f"{src}: ship.initial.r = {val!r} deg/s: expected within "
                            f"+-{rmax:.4g} deg/s (|r| L / U0 <= {YAW_RATE_FACTOR:g}: a turn "
                            f"of 1.5 L at {SPEED_FACTOR:g} x the service speed)")


def _corners(x: float, y: float, psi: float, length: float, beam: float) -> list[tuple]:
    c, s = math.cos(psi), math.sin(psi)
    return [(x + a * c - b * s, y + a * s + b * c)
            for a, b in ((length / 2, beam / 2), (length / 2, -beam / 2),
                         (-length / 2, -beam / 2), (-length / 2, beam / 2))]


def hulls_overlap(a: tuple[float, float, float, float, float],
                  b: tuple[float, float, float, float, float]) -> bool:
    """Whether two hull rectangles overlap (separating-axis test).

    Parameters
    ----------
    a, b : (x, y, psi, length, beam)
        Centre north and east (m), heading (rad, clockwise from north), length and beam (m).

    Examples
    --------
    >>> hulls_overlap((0, 0, 0, 100, 20), (90, 0, 0, 100, 20))
    True
    >>> hulls_overlap((0, 0, 0, 100, 20), (0, 25, 0, 100, 20))
    False
    """
    pa, pb = _corners(*a), _corners(*b)
    for psi in (a[2], b[2]):
        for ax in ((math.cos(psi), math.sin(psi)), (-math.sin(psi), math.cos(psi))):
            da = [p[0] * ax[0] + p[1] * ax[1] for p in pa]
            db = [p[0] * ax[0] + p[1] * ax[1] for p in pb]
            if max(da) < min(db) or max(db) < min(da):
                return False
    return True


def _check_traffic(src: str, data: Mapping[str, Any], error: Callable[[str], Exception],
                   ship: Mapping[str, float] | None,
                   given: Mapping[str, Mapping[str, Any]] | None = None) -> None:
    """Target ships: count, positions, speeds, headings, sizes; no hull overlaps at t = 0.

    A full-plant target's service speed, length and beam are those of the plant object
    given for it (``given``, by target name, when it names the table's ship), else of
    the ship file of its name (:func:`ship_scale`)."""
    traffic = data.get("traffic") or []
    rnd = data.get("traffic_random")
    n = len(traffic) + (int(rnd["count"]) if rnd else 0)
    if n > MAX_TARGETS:
        raise error(f"{src}: {len(traffic)} [[traffic]] + {int(rnd['count']) if rnd else 0} "
                    f"traffic_random.count = {n} targets: expected at most {MAX_TARGETS}")
    if rnd:
        hi = rnd["speed"][1]
        if hi > MAX_TARGET_SPEED:
            raise error(f"{src}: traffic_random.speed = {rnd['speed']!r} m/s: expected within "
                        f"[0, {MAX_TARGET_SPEED:g}] m/s (above any displacement ship)")
        if rnd["range"][1] > MAX_POSITION_M:
            raise error(f"{src}: traffic_random.range = {rnd['range']!r} m: expected at most "
                        f"{MAX_POSITION_M:g} m (the flat-earth frame of the run)")
        if ship and rnd["count"] > 0 and rnd["range"][0] < float(ship["L"]):
            raise error(f"{src}: traffic_random.range = {rnd['range']!r} m: expected a low end "
                        f"of at least the own ship's length ({float(ship['L']):g} m; closer "
                        "draws start inside or against her hull)")
        lo, hi = rnd["bearing"]
        if not -360.0 <= lo <= hi <= 360.0:
            raise error(f"{src}: traffic_random.bearing = {rnd['bearing']!r} deg: expected "
                        "[low, high] with -360 <= low <= high <= 360")
        for key, lim in zip(("length", "beam"), MAX_TARGET_SIZE_M, strict=True):
            if rnd.get(key) is not None and rnd[key] > lim:
                raise error(f"{src}: traffic_random.{key} = {rnd[key]!r} m: expected at most "
                            f"{lim:g} m (the longest ship is 458 m, the widest 69 m)")
    if not traffic:
        return
    init = data["ship"].get("initial", {})
    hulls: list[tuple[str, tuple[float, float, float, float, float]]] = []
    if ship and ship.get("B"):
        hulls.append(("the own ship", (float(init.get("x", 0.0)), float(init.get("y", 0.0)),
                                       math.radians(float(init.get("psi", 0.0))),
                                       float(ship["L"]), float(ship["B"]))))
    for i, t in enumerate(traffic):
        path = f"traffic[{i}]"
        for key in ("x", "y"):
            if abs(t[key]) > MAX_POSITION_M:
                raise error(f"{src}: {path}.{key} = {t[key]!r} m: expected within "
                            f"+-{MAX_POSITION_M:g} m (the flat-earth frame of the run)")
        for p in t.get("waypoints") or []:
            if max(abs(p[0]), abs(p[1])) > MAX_POSITION_M:
                raise error(f"{src}: {path}.waypoints point {p!r} m: expected within "
                            f"+-{MAX_POSITION_M:g} m (the flat-earth frame of the run)")
        if not -360.0 <= t["heading"] <= 360.0:
            raise error(f"{src}: {path}.heading = {t['heading']!r} deg: expected within "
                        "[-360, 360] deg (one turn either way)")
        facts = (given or {}).get(t["name"])
        if t["ship"] == "kinematic":
            scale = None
        elif facts is not None and facts.get("ship") == t["ship"]:
            scale = {k: facts[k] for k in ("U0", "L", "B") if k in facts}
        else:
            scale = ship_scale(t["ship"])
        vmax = MAX_TARGET_SPEED if scale is None else min(MAX_TARGET_SPEED,
                                                          SPEED_FACTOR * scale["U0"])
        if t["speed"] > vmax:
            why = ("above any displacement ship" if scale is None else
                   f"{SPEED_FACTOR:g} x the service speed of {t['ship']}, where its model holds")
            raise error(f"{src}: {path}.speed = {t['speed']!r} m/s: expected at most "
                        f"{vmax:.4g} m/s ({why})")
        if t["ship"] == "kinematic":
            for key, lim in zip(("length", "beam"), MAX_TARGET_SIZE_M, strict=True):
                if t.get(key) is not None and t[key] > lim:
                    raise error(f"{src}: {path}.{key} = {t[key]!r} m: expected at most "
                                f"{lim:g} m (the longest ship is 458 m, the widest 69 m)")
            size = (t.get("length"), t.get("beam"))
        else:
            size = (scale["L"], scale.get("B")) if scale else (None, None)
        if size[0] and size[1]:
            hull = (float(t["x"]), float(t["y"]), math.radians(t["heading"]), float(size[0]),
                    float(size[1]))
            for other, h in hulls:
                if hulls_overlap(hull, h):
                    raise error(f"{src}: {path} ({t['name']!r}) starts at x = {t['x']!r}, "
                                f"y = {t['y']!r} m inside {other}: expected hulls apart at "
                                "t = 0")
            hulls.append((f"{path} ({t['name']!r})", hull))


def plant_scale(plant: Any) -> dict[str, float]:
    """``U0`` (m/s), ``L`` and ``B`` (m) of a plant object: its service speed, length and
    beam (:class:`plants.core.Plant`), the facts :func:`ship_scale` reads from a file.

    Examples
    --------
    >>> from plants.registry import load_ship
    >>> plant_scale(load_ship("kvlcc2"))["L"]
    320.0
    """
    return {"U0": float(plant.service_speed), "L": float(plant.length),
            "B": float(plant.beam)}


def ship_scale(name: str, plant_info: Any = None) -> dict[str, float] | None:
    """``U0`` (m/s) and ``L`` (m) of a registered ship, or None (a plant object, no file).

    Parameters
    ----------
    name : str
        ``ship.name`` of the scenario.
    plant_info : optional
        Given when a plant object replaces the ship: then None.
    """
    if plant_info is not None:
        return None
    from plants.errors import WorkbenchError
    from plants.parameters import read_ship_file
    from plants.registry import ship_file

    try:
        params = read_ship_file(ship_file(name)).get("parameters", {})
        U0, L = float(params["U0"]), float(params["L"])
        B = float(params.get("B", 0.0))
    except (WorkbenchError, KeyError, TypeError, ValueError):
        return None
    return _scale(U0, L, B)


def _scale(U0: float, L: float, B: float) -> dict[str, float] | None:
    """``U0`` and ``L`` when both are positive (else None: the checks then use their
    absolute bounds), with ``B`` when it is a positive finite beam."""
    if not (U0 > 0 and L > 0 and math.isfinite(U0) and math.isfinite(L)):
        return None
    out = {"U0": U0, "L": L}
    if math.isfinite(B) and B > 0:
        out["B"] = B  # the beam, m, when known
    return out


def own_ship_scale(plant: Any) -> dict[str, float] | None:
    """The facts of a plant object given as the own ship that the initial-state checks
    read (:func:`plant_scale`, kept as :func:`ship_scale` keeps a file's), or None."""
    s = plant_scale(plant)
    return _scale(s["U0"], s["L"], s["B"])
