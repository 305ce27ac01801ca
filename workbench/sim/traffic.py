"""Target ships of a closed-loop run: built from ``[[traffic]]``, stepped with the own ship.

A target is either

- a **full plant** (``ship`` = any ship of :func:`plants.registry.load_ship`, or a
  :class:`plants.core.Plant` object given in its place: :class:`Target` with
  ``ship=plant``, see :func:`traffic_plants`):
  integrated on the run's tick with the same compiled RK4
  :class:`~workbench.dynamics.integrate.Stepper` as the own ship, in calm water (no
  wind, current or waves act on targets), its rudder through the ship's own
  steering gear (:func:`workbench.dynamics.actuators.build_actuators` with the ship's
  limit and rate), its propeller held at the straight-run rpm of the requested
  speed (:meth:`plants.core.Plant.straight_run`). Its behaviour: ``straight``
  (default: the registered ``heading-autopilot`` holds the initial heading),
  ``waypoints`` (the registered ``los`` path follower on the legs from the
  initial position through the waypoints) or ``controller`` (any registered
  controller type and its table; with ``waypoints`` a ``los`` table for the route).
  With a ``colav`` table (the ``[colav]`` keys) the target's path follower runs its
  own avoidance layer on truth tracks of the own ship and the other targets
  (``reference["tracks"]`` at its controller ticks; no target sensors or tracker).
  Its controller is fed the target's true navigation state (``x, y, psi, u, v,
  r, sog, cog``) at its own rate (``controller.rate_hz``, default 10 Hz, or one
  step per tick when the run's tick is coarser than 0.1 s);
- a **kinematic** target (``ship = "kinematic"`` with ``length``, ``beam``):
  exact motion at constant speed, along a straight line of the initial heading
  or along the polyline from the initial position through the waypoints (the
  heading is the leg's direction; the last leg is continued beyond its end).

Every tick the engine logs each target's ``traffic.<name>.x``, ``.y``, ``.psi``,
``.u``, ``.v``, ``.r``, ``.sog``, ``.cog``; forms a
:class:`workbench.sim.traffic_sensors.TargetTruth` for each when target sensors or
truth tracks need them; calls each target sensor's ``reports``; and at observer
ticks runs the tracker (``tracker.predict(t)``, ``tracker.update(reports, own)``
with the own ship's estimate). The controller sees targets only through
``reference["tracks"]`` (a list of :class:`observers.tracker.Track`). The tracks
associated with a target (by MMSI, else the nearest unassociated track within
``max(5 L, 500 m)`` of its true position) are logged as ``track.<name>.x``, ``.y``,
``.sog``, ``.cog``, ``.dcpa``, ``.tcpa`` (NaN when there is none).

``[tracker] type``: ``"mtt"`` (:func:`observers.tracker.make_tracker`; the default
when a target sensor exists), ``"truth"`` (every target's true state as a
confirmed track, CPA/TCPA by :func:`plants.colreg.cpa_tcpa`; the default
without target sensors) or ``"none"`` (no tracks: a blind own ship).

Random traffic (``[traffic_random]``): ``count`` targets drawn from the run's
generator (after the environment and the own ship's sensors, so the own ship's
noise is the same with and without traffic): for each a bearing from the own
ship's bow (``bearing``, deg), a range (``range``, m), a speed (``speed``, m/s)
and a closest-point-of-approach distance (``cpa``, m, either side), each
uniform in its ``[low, high]``; the target's course is the one that, at that
speed, brings it to that CPA with the own ship on its initial straight course
and speed (draws without such a course, a target too slow to close, are drawn
again). Targets are ``ship`` (default ``"kinematic"``, of the own ship's length
and beam unless given) going straight.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plants.errors import InputError
from workbench.sim.metrics.context import TargetInfo

__all__ = ["Target", "traffic_tables", "traffic_plants", "random_traffic", "build_traffic",
           "TrafficRuntime",
           "ship_tracks",
           "KinematicTarget", "PlantTarget", "TruthTracker", "TRAFFIC_LOG_KEYS",
           "TRACK_LOG_KEYS"]

Array = NDArray[np.float64]

#: per-target log series ``traffic.<name>.<key>``
TRAFFIC_LOG_KEYS = ("x", "y", "psi", "u", "v", "r", "sog", "cog")
#: per-target track series ``track.<name>.<key>``
TRACK_LOG_KEYS = ("x", "y", "sog", "cog", "dcpa", "tcpa")


# ----------------------------------------------------------------------------- public
@dataclass(frozen=True)
class Target:
    """A target ship of a run (one ``[[traffic]]`` table), SI units and radians.

    Parameters
    ----------
    name : str
        Letters, digits, ``.``, ``_``, ``-``; the log series ``traffic.<name>.*``.
    x, y : float
        Initial position north and east, m.
    heading : float
        Initial heading, rad (clockwise from north).
    speed : float
        Speed, m/s (>= 0).
    ship : str or plants.core.Plant
        A ship name of :func:`workbench.load_ship` (a full plant), ``"kinematic"``,
        or a plant object (a ship with changed parameters, a model of one's own, under
        any name). The table records the object's ``name``; the scenario checks read
        the object's service speed, length and beam (never a ship file of that name:
        the name need not be a registered ship's); the run integrates the object
        given, and the traffic record (length, beam, outline) is the object's.
        Anything else is an InputError naming ``traffic[0].ship``.
    length, beam : float, optional
        m; required for a kinematic target, not allowed for a ship or a plant
        object (its own).
    mmsi : int, optional
        Default 200000001, 200000002, ... by position in the list.
    ais_class : str
        ``"A"``, ``"B"`` or ``"none"`` (no transponder).
    waypoints : sequence of (float, float), optional
        m, [north, east]: the target follows the legs from its initial position
        through them.
    controller : mapping, optional
        A ``[controller]`` table (``type`` = a registered controller) driving a
        full-plant target instead of the default heading autopilot.

    Examples
    --------
    >>> import math
    >>> import workbench as wb
    >>> tg = wb.Target("tanker", x=6000.0, y=0.0, heading=math.pi, speed=5.0,
    ...                ship="kinematic", length=320.0, beam=58.0)
    >>> tg.table()["heading"]
    180.0
    >>> wb.Target("bad", x=0.0, y=0.0, heading=0.0, speed=-1.0,
    ...           length=10.0, beam=3.0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    workbench.sim.scenario.ScenarioError: Target: traffic[0].speed = -1.0: expected ...
    """

    name: str
    x: float
    y: float
    heading: float
    speed: float
    ship: str | Any = "kinematic"
    length: float | None = None
    beam: float | None = None
    mmsi: int | None = None
    ais_class: str = "A"
    waypoints: Sequence[Sequence[float]] | None = None
    controller: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        from workbench.sim.scenario import TRAFFIC_SCHEMA, validate_table

        if not isinstance(self.ship, str):
            _ship_object(self.ship, "Target: traffic[0].ship")
        validate_table("Target", "traffic[0]", self.table(), TRAFFIC_SCHEMA)

    @property
    def plant(self) -> Any:
        """The plant object given as ``ship``, or None (a ship name or ``"kinematic"``)."""
        return None if isinstance(self.ship, str) else self.ship

    def table(self) -> dict[str, Any]:
        """The ``[[traffic]]`` table in file units (heading in degrees); a plant object
        as ``ship`` is recorded by its ``name``."""
        ship = self.ship if isinstance(self.ship, str) else self.ship.name
        out: dict[str, Any] = {"name": self.name, "ship": ship, "x": self.x, "y": self.y,
                               "heading": math.degrees(self.heading) if _finite(self.heading)
                               else self.heading, "speed": self.speed,
                               "ais_class": self.ais_class}
        for key in ("length", "beam", "mmsi", "controller"):
            val = getattr(self, key)
            if val is not None:
                out[key] = dict(val) if key == "controller" else val
        if self.waypoints is not None:
            out["waypoints"] = [[float(a), float(b)] for a, b in self.waypoints]
        return out


def _finite(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(float(v))


def _ship_object(obj: Any, argument: str) -> Any:
    """``obj`` when it is a :class:`plants.core.Plant` (:func:`plants.core.check_plant`).

    Raises
    ------
    InputError
        Naming ``argument``: what was given, and that a plant, a ship name or
        ``"kinematic"`` was expected.
    """
    from plants.core import check_plant

    try:
        return check_plant(obj, argument)
    except InputError as exc:
        raise InputError(f"{exc}, or a ship name (str) or \"kinematic\"") from None


def _is_plant(obj: Any) -> bool:
    if isinstance(obj, str):
        return False
    from plants.core import Plant

    return isinstance(obj, Plant)


def traffic_tables(traffic: Sequence[Any]) -> list[dict[str, Any]]:
    """``[[traffic]]`` tables from :class:`Target` objects or tables (file units).

    A plant object as ``ship`` (of a Target or a table) is recorded by its ``name``;
    :func:`traffic_plants` gives the objects.

    Raises
    ------
    InputError
        An entry that is neither.
    """
    out = []
    for i, tg in enumerate(traffic):
        if isinstance(tg, Target):
            out.append(tg.table())
        elif isinstance(tg, Mapping):
            tab = dict(tg)
            if _is_plant(tab.get("ship")):
                tab["ship"] = _ship_object(tab["ship"], f"traffic[{i}].ship").name
            out.append(tab)
        else:
            raise InputError(f"traffic[{i}] = {type(tg).__name__} object: expected a "
                             "workbench.Target or a [[traffic]] table (dict)")
    return out


def traffic_plants(traffic: Sequence[Any]) -> dict[str, Any]:
    """The plant objects given as ``ship`` of targets, by target name.

    They travel beside the scenario document (which records only their names,
    :func:`traffic_tables`): ``parts["traffic"]`` of :func:`workbench.sim.engine.build`,
    handed to :func:`build_traffic`, which integrates these objects in place of the
    registry's ships of those names.

    Parameters
    ----------
    traffic : sequence
        :class:`Target` objects or ``[[traffic]]`` tables, as for :func:`traffic_tables`.

    Returns
    -------
    dict of str to Plant
        Empty when every ship is a name.
    """
    out: dict[str, Any] = {}
    for tg in traffic:
        if isinstance(tg, Target):
            ship, name = tg.ship, tg.name
        elif isinstance(tg, Mapping):
            ship, name = tg.get("ship"), tg.get("name")
        else:
            continue
        if _is_plant(ship):
            out[str(name)] = ship
    return out


# ----------------------------------------------------------------------------- random
def random_traffic(tab: Mapping[str, Any], own: tuple[float, float, float, float],
                   own_size: tuple[float, float], rng: np.random.Generator,
                   first: int) -> list[dict[str, Any]]:
    """``[[traffic]]`` tables of ``[traffic_random]`` drawn from ``rng`` (module docstring).

    Parameters
    ----------
    tab : mapping
        The validated ``[traffic_random]`` table (deg, m, m/s).
    own : (float, float, float, float)
        Own ship's initial x, y (m), heading (rad) and speed (m/s).
    own_size : (float, float)
        Own ship's length and beam, m (the default size of kinematic targets).
    rng : numpy.random.Generator
        The run's generator.
    first : int
        Index of the first random target among all targets (its default MMSI).

    Returns
    -------
    list of dict
        Tables named ``random-1``, ``random-2`` ...

    Raises
    ------
    InputError
        No admissible course found in 1000 draws for a target (speeds too low for
        the bearings and ranges asked for).
    """
    x0, y0, psi0, U0 = own
    vo = np.array([U0 * math.cos(psi0), U0 * math.sin(psi0)])
    out: list[dict[str, Any]] = []
    for i in range(int(tab["count"])):
        for _ in range(1000):
            brg = math.radians(rng.uniform(*tab["bearing"])) + psi0
            rng_m = rng.uniform(*tab["range"])
            speed = rng.uniform(*tab["speed"])
            cpa = rng.uniform(*tab["cpa"]) * (1.0 if rng.random() < 0.5 else -1.0)
            r0 = rng_m * np.array([math.cos(brg), math.sin(brg)])
            # relative velocity along -r0 turned by asin(cpa / range): passes at |cpa|
            a = math.atan2(-r0[1], -r0[0]) + math.asin(cpa / rng_m)
            e = np.array([math.cos(a), math.sin(a)])
            b = float(vo @ e)
            disc = b * b - U0 * U0 + speed * speed
            if disc < 0.0:
                continue
            s = -b + math.sqrt(disc)  # relative speed > 0: the target closes
            if s <= 1e-6:
                continue
            vt = vo + s * e
            tg = {"name": f"random-{i + 1}", "ship": tab["ship"], "x": x0 + float(r0[0]),
                  "y": y0 + float(r0[1]),
                  "heading": math.degrees(math.atan2(vt[1], vt[0])) % 360.0,
                  "speed": float(np.hypot(*vt)), "mmsi": 200000001 + first + i,
                  "ais_class": tab["ais_class"]}
            if tab["ship"] == "kinematic":
                tg["length"] = float(tab.get("length") or own_size[0])
                tg["beam"] = float(tab.get("beam") or own_size[1])
            out.append(tg)
            break
        else:
            raise InputError(f"traffic_random: no target course found for target {i + 1} in "
                             f"1000 draws (speed {tab['speed']!r} m/s too low to close from "
                             f"bearings {tab['bearing']!r} deg at own speed {U0:.3g} m/s)")
    return out


# ----------------------------------------------------------------------------- targets
class KinematicTarget:
    """Exact constant-speed motion along a line or a polyline (module docstring).

    The whole trajectory is computed on the tick grid at build time.
    """

    kind = "kinematic"

    def __init__(self, info: TargetInfo, ais_class: str | None, x0: float, y0: float,
                 heading: float, speed: float, waypoints: Sequence[Sequence[float]] | None,
                 t: Array) -> None:
        self.info = info
        self.ais_class = ais_class
        pts = [(x0, y0)]
        for p in waypoints or []:
            if math.hypot(p[0] - pts[-1][0], p[1] - pts[-1][1]) > 1e-9:
                pts.append((float(p[0]), float(p[1])))
        P = np.array(pts, dtype=float)
        straight = len(P) < 2
        if straight:  # on the initial heading
            P = np.vstack([P, P[0] + [math.cos(heading), math.sin(heading)]])
        d = np.diff(P, axis=0)
        seg = np.hypot(d[:, 0], d[:, 1])
        e = d / seg[:, None]
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        s = speed * t
        k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
        pos = P[k] + (s - cum[k])[:, None] * e[k]
        psi = np.full_like(t, heading) if straight or speed == 0.0 else np.arctan2(e[k, 1],
                                                                                     e[k, 0])
        z = np.zeros_like(t)
        self.rows = np.column_stack([pos[:, 0], pos[:, 1], psi, np.full_like(t, speed), z, z])

    def nav(self, k: int) -> tuple[float, float, float, float, float, float]:
        """(x, y, psi, u, v, r) at tick ``k``, m, rad, m/s, rad/s."""
        x, y, psi, u, v, r = self.rows[k].tolist()
        return x, y, psi, u, v, r

    def advance(self, k: int, t: float) -> None:
        """Nothing to integrate: the motion is exact."""


class PlantTarget:
    """A full-plant target integrated with the own ship's tick and RK4 (module docstring)."""

    kind = "plant"
    #: runs its own avoidance layer (``[[traffic]] colav``): fed truth tracks of the others
    acting = False

    def __init__(self, info: TargetInfo, ais_class: str | None, plant: Any, x0: Array,
                 u0: Array, controller: Any, ctl_period: int, reference: dict[str, Any],
                 tick: float) -> None:
        from workbench.dynamics.actuators import build_actuators
        from workbench.dynamics.integrate import Stepper

        self.info = info
        self.ais_class = ais_class
        self.plant = plant
        self.x = np.array(x0, dtype=float)
        self.controller = controller
        self.ctl_period = int(ctl_period)
        self.reference = reference
        self.stepper = Stepper(plant)
        self.acts = build_actuators(plant, {}, tick, u0)
        self.cmd = np.array(u0, dtype=float)[None, :]
        self.ua = np.array(u0, dtype=float)
        self.h = float(tick)
        self.input_index = {n: i for i, n in enumerate(plant.input_names)}
        nav = plant.nav_indices()
        full = all(c in nav for c in ("x", "y", "psi", "u", "v", "r"))
        #: state indices of x, y, psi, u, v, r (None: the plant's own nav(), e.g. Nomoto)
        self.nav_idx = [nav[c] for c in ("x", "y", "psi", "u", "v", "r")] if full else None
        bx, _bu, bw, bh, _xn = self.stepper.buffers
        bw[:] = 0.0  # calm water
        bh[0] = self.h
        if hasattr(controller, "reset"):
            controller.reset()

    def nav(self, k: int) -> tuple[float, float, float, float, float, float]:
        """(x, y, psi, u, v, r) of the current state (tick ``k``), m, rad, m/s, rad/s."""
        xs = self.x
        i = self.nav_idx
        if i is None:
            return self.plant.nav(xs)
        return (float(xs[i[0]]), float(xs[i[1]]), float(xs[i[2]]), float(xs[i[3]]),
                float(xs[i[4]]), float(xs[i[5]]))

    def advance(self, k: int, t: float) -> None:
        """Controller (at its ticks), steering gear, one RK4 step to tick ``k + 1``.

        Raises
        ------
        InputError
            The target's controller returned a non-finite command, or its state
            became non-finite.
        """
        if self.controller is not None and k % self.ctl_period == 0:
            x, y, psi, u, v, r = self.nav(k)
            est = {"x": x, "y": y, "psi": psi, "u": u, "v": v, "r": r,
                   "sog": math.hypot(u, v), "cog": psi + math.atan2(v, u)}
            for key, val in self.controller.step(t, est, self.reference).items():
                if not math.isfinite(val):
                    raise InputError(f"target {self.info.name!r}: its controller returned "
                                     f"{key} = {val!r}")
                self.cmd[0, self.input_index[key]] = val
        self.acts.update(0, self.cmd, self.ua)
        bx, bu, _bw, _bh, xn = self.stepper.buffers
        bx[:] = self.x
        bu[:] = self.ua
        self.stepper.evaluate()
        sx = sum(xn.tolist())
        if sx - sx != 0.0:
            raise InputError(f"target {self.info.name!r} diverged (non-finite state) at "
                             f"t = {t + self.h:.6g} s")
        self.x[:] = xn


def build_traffic(tables: Sequence[Mapping[str, Any]], scenario: Any, t: Array,
                  own_tick: float, plants: Mapping[str, Any] | None = None
                  ) -> list[KinematicTarget | PlantTarget]:
    """The runtime targets of validated ``[[traffic]]`` tables (module docstring).

    Parameters
    ----------
    tables : sequence of mapping
        Validated tables (file units: heading in deg).
    scenario : Scenario
        The own ship's scenario (name, duration, tick for the targets' controllers).
    t : ndarray
        The run's tick times, s.
    own_tick : float
        The run's tick, s.
    plants : mapping of str to Plant, optional
        Plant objects by target name (:func:`traffic_plants`): such a target
        integrates that object, used as given like the own ship's ``parts["plant"]``
        (a run keeps its state in the target's stepper, never on the object),
        instead of :func:`plants.registry.load_ship` of its ``ship`` (which then need
        not be a registered ship); its :class:`TargetInfo` (length, beam, outline) is
        the object's.

    Returns
    -------
    list of KinematicTarget or PlantTarget

    Raises
    ------
    InputError
        A plant object for a name that is no full-plant target, or whose ``name``
        is not the target's ``ship``; a target whose ``ship`` is no registered ship
        and has no plant object.
    """
    from plants.registry import load_ship
    from workbench.sim.components import CONTROLLERS, resolve
    from workbench.sim.scenario import Scenario
    from workbench.sim.sensors import period_ticks

    plants = dict(plants or {})
    if plants:
        known = {tab["name"]: (i, tab["ship"]) for i, tab in enumerate(tables)}
        for key, obj in plants.items():
            if key not in known or known[key][1] == "kinematic":
                raise InputError(f"parts['traffic'][{key!r}]: no full-plant target of that "
                                 f"name (targets: {', '.join(map(repr, known)) or 'none'})")
            if obj.name != known[key][1]:
                raise InputError(f"traffic[{known[key][0]}].ship = {known[key][1]!r}: the "
                                 f"plant object given for target {key!r} is named "
                                 f"{obj.name!r}")
    out: list[KinematicTarget | PlantTarget] = []
    for i, tab in enumerate(tables):
        name = tab["name"]
        mmsi = int(tab.get("mmsi", 200000001 + i))
        ais = None if tab.get("ais_class", "A") == "none" else tab.get("ais_class", "A")
        psi0 = math.radians(float(tab["heading"]))
        speed = float(tab["speed"])
        x0, y0 = float(tab["x"]), float(tab["y"])
        if tab["ship"] == "kinematic":
            info = TargetInfo(name, "kinematic", "kinematic", float(tab["length"]),
                              float(tab["beam"]), mmsi)
            out.append(KinematicTarget(info, ais, x0, y0, psi0, speed, tab.get("waypoints"), t))
            continue
        given = plants.get(name)
        plant = given if given is not None else _registry_ship(i, name, tab["ship"], load_ship)
        info = TargetInfo(name, tab["ship"], "plant", float(plant.length), float(plant.beam),
                          mmsi, tuple((float(a), float(b)) for a, b in np.asarray(
                              plant.outline(), dtype=float)))
        xs, us = plant.straight_run(speed)
        xs = np.array(xs, dtype=float)
        xs[plant.state_index("x")] = x0
        xs[plant.state_index("y")] = y0
        xs[plant.state_index("psi")] = psi0
        if "waypoints" in tab:
            ctl: dict[str, Any] = dict(tab.get("controller") or {"type": "los"})
            ref: dict[str, Any] = {"waypoints": [[x0, y0]] + [list(p) for p in tab["waypoints"]]}
        elif "controller" in tab:
            ctl = dict(tab["controller"])
            ref = {"heading": float(tab["heading"])}
        else:
            ctl = {"type": "heading-autopilot"}
            ref = {"heading": float(tab["heading"])}
        # default 10 Hz, or the run's tick rate when the tick is coarser than 0.1 s
        rate = float(ctl.get("rate_hz", min(10.0, 1.0 / own_tick)))
        doc = {"scenario": {"name": f"{scenario.name}.{name}", "duration": scenario.duration,
                            "tick": own_tick},
               "ship": {"name": tab["ship"], "speed": speed},
               "controller": ctl, "reference": ref}
        if "colav" in tab:
            doc["colav"] = dict(tab["colav"])
        sub = Scenario.from_dict(doc, f"{scenario.source or scenario.name}: traffic[{i}]",
                                 plant=given)
        make = resolve(CONTROLLERS, f"traffic[{i}].controller.type", ctl["type"])
        try:
            controller = make(plant, sub.data["controller"], sub)
        except (ValueError, TypeError) as exc:  # InputError is a ValueError
            raise target_controller_error(i, name, ctl, exc) from exc
        for c in controller.commands:
            plant.input_index(c)
        reference: dict[str, Any] = {"psi_d": psi0}
        if "waypoints" in ref:
            reference = {"waypoints": np.array(ref["waypoints"], dtype=float)}
        tg = PlantTarget(info, ais, plant, xs, np.array(us, dtype=float), controller,
                         period_ticks(f"traffic[{i}].controller.rate_hz", rate, own_tick),
                         reference, own_tick)
        tg.acting = "colav" in tab
        out.append(tg)
    return out


def _registry_ship(index: int, name: str, ship: str, load: Any) -> Any:
    """``load(ship)``, or an InputError naming ``traffic[index].ship`` when no ship of the
    registry has that name (a plant object's name, the object not given)."""
    from plants.errors import UnknownShipError

    try:
        return load(ship)
    except UnknownShipError as exc:
        raise InputError(f"traffic[{index}].ship = {ship!r} (target {name!r}): no plant "
                         f"object given for it (parts['traffic'][{name!r}]) and {exc}; "
                         "expected a registered ship, \"kinematic\", or the plant object "
                         "(workbench.run(..., traffic=[workbench.Target(..., ship=plant)]))"
                         ) from None


#: argument names of the controllers' messages -> the ``[controller]`` key they come from
#: (in other units: the value in the message is converted)
_ARGUMENT_KEYS = {"delta_max": "limit"}


def _value_token(value: Any) -> re.Pattern[str]:
    """``repr(value)`` as a whole token of a message."""
    return re.compile(r"(?<![\w.])" + re.escape(repr(value)) + r"(?![\w.])")


def target_controller_error(index: int, name: str, table: Mapping[str, Any],
                            exc: Exception) -> InputError:
    """The error of a target's controller factory, naming ``traffic[index].controller.key``.

    The factories name their own arguments (``wn = -1.0: expected ...``); the key of
    the target's table is the argument's name when the table has it, the key it is
    converted from (``delta_max`` <- ``limit``), or else the one key whose value the
    message quotes; without one the message names the table.

    Parameters
    ----------
    index : int
        Position of the target in ``[[traffic]]``.
    name : str
        The target's name.
    table : mapping
        Its controller table (TOML units).
    exc : Exception
        What the factory raised.

    Returns
    -------
    InputError
        ``traffic[<index>].controller.<key> = <value> (target '<name>'): <expectation>``.
    """
    msg = str(exc)
    keys = [k for k in table if k != "type"]
    quoted = [k for k in keys if _value_token(table[k]).search(msg)]
    m = re.match(r"(\w+) = (.+?): ", msg)
    lead = m.group(1) if m else None
    key = None
    if lead in table and lead != "type" and (lead in quoted or not quoted):
        key = lead
    elif lead in _ARGUMENT_KEYS and _ARGUMENT_KEYS[lead] in table and not quoted:
        key = _ARGUMENT_KEYS[lead]
    elif len(quoted) == 1:
        key = quoted[0]
    if key is None:
        return InputError(f"traffic[{index}].controller (target {name!r}, type "
                          f"{table.get('type')!r}): {msg}")
    if m is not None and key == lead and key in quoted:
        msg = msg[m.end():]  # "key = value: " is said once, with the table's name
    return InputError(f"traffic[{index}].controller.{key} = {table[key]!r} (target "
                      f"{name!r}): {msg}")


def ship_tracks(t: float, me: tuple[float, float, float, float], others: Sequence[Any],
                track_cls: Any) -> list[Any]:
    """Truth tracks of ``others`` seen from a ship ``me`` = (x, y, sog, cog).

    ``others``: (name, mmsi, x, y, sog, cog, length, beam) tuples, m, m/s, rad.
    """
    from plants.colreg import cpa_tcpa

    po = np.array(me[:2])
    vo = np.array([me[2] * math.cos(me[3]), me[2] * math.sin(me[3])])
    out = []
    for name, mmsi, x, y, sog, cog, length, beam in others:
        vn, ve = sog * math.cos(cog), sog * math.sin(cog)
        dcpa, tcpa = cpa_tcpa(po, vo, np.array([x, y]), np.array([vn, ve]))
        out.append(track_cls(track_id=name, mmsi=mmsi, status="confirmed", x=x, y=y, vn=vn,
                             ve=ve, sog=sog, cog=cog, P=np.zeros((4, 4)), dcpa_m=float(dcpa),
                             tcpa_s=float(tcpa), length=length, beam=beam, t_update=t,
                             sources=frozenset({"truth"})))
    return out


# ----------------------------------------------------------------------------- tracking
class TruthTracker:
    """Every target's true state as a confirmed track (``[tracker] type = "truth"``).

    Tracks are :class:`observers.tracker.Track` with a zero covariance, the
    target's name as ``track_id``, its MMSI, and DCPA/TCPA against the own ship's
    estimate from :func:`plants.colreg.cpa_tcpa`.
    """

    measurements = ("truth",)

    def __init__(self) -> None:
        from observers.tracker import Track
        from plants.colreg import cpa_tcpa

        self._track_cls = Track
        self._cpa = cpa_tcpa
        self._tracks: list[Any] = []

    def reset(self) -> None:
        """No tracks."""
        self._tracks = []

    def predict(self, t: float) -> None:
        """Nothing to predict: the tracks are the truth at the last update."""

    def update_truth(self, t: float, truths: Sequence[Any], own: Mapping[str, float]) -> None:
        """Tracks of the true targets ``truths`` (:class:`TargetTruth`) at time ``t``."""
        po = np.array([own["x"], own["y"]])
        vo = np.array([own["sog"] * math.cos(own["cog"]), own["sog"] * math.sin(own["cog"])])
        out = []
        for tg in truths:
            vn, ve = tg.sog * math.cos(tg.cog), tg.sog * math.sin(tg.cog)
            dcpa, tcpa = self._cpa(po, vo, np.array([tg.x, tg.y]), np.array([vn, ve]))
            out.append(self._track_cls(
                track_id=tg.name, mmsi=tg.mmsi, status="confirmed", x=tg.x, y=tg.y, vn=vn,
                ve=ve, sog=tg.sog, cog=tg.cog, P=np.zeros((4, 4)), dcpa_m=float(dcpa),
                tcpa_s=float(tcpa), length=tg.length, beam=tg.beam, t_update=t,
                sources=frozenset({"truth"})))
        self._tracks = out

    def tracks(self) -> list[Any]:
        """The tracks of the last update."""
        return list(self._tracks)

    def diagnostics(self) -> dict[str, float]:
        """Number of tracks."""
        return {"tracks": float(len(self._tracks))}


@dataclass
class TrafficRuntime:
    """The targets, their sensors and the tracker of one run (stepped by the engine).

    Attributes
    ----------
    targets : list
        :class:`KinematicTarget` / :class:`PlantTarget`.
    sensors : list
        Target sensors (:func:`workbench.sim.traffic_sensors.build_target_sensors`).
    tracker : object or None
        A :class:`observers.tracker.MultiTargetTracker`, a :class:`TruthTracker`, or
        None (``type = "none"``).
    tracker_type : str
    plant : Plant
        The own ship's plant (its true navigation state for the sensors).
    tracks : list
        The tracker's tracks after its last update (``reference["tracks"]``).
    """

    targets: list[Any]
    sensors: list[Any]
    tracker: Any
    tracker_type: str
    plant: Any
    tracks: list[Any] = field(default_factory=list)
    pending: list[Any] = field(default_factory=list)
    _cols: list[list[Array]] = field(default_factory=list)
    _tcols: list[list[Array]] = field(default_factory=list)
    _tvals: list[tuple[float, ...]] = field(default_factory=list)
    _truth_cls: Any = None

    @property
    def needs_truth(self) -> bool:
        """Whether :class:`TargetTruth` objects are formed each tick."""
        return bool(self.sensors) or self.tracker_type == "truth"

    def start(self, log: Any) -> None:
        """Allocate the ``traffic.*`` and ``track.*`` series; fill the exact motions."""
        self._cols, self._tcols = [], []
        nan = (math.nan,) * len(TRACK_LOG_KEYS)
        self._tvals = [nan for _ in self.targets]
        for tg in self.targets:
            name = tg.info.name
            cols = [log.new_series(f"traffic.{name}.{k}") for k in TRAFFIC_LOG_KEYS]
            if isinstance(tg, KinematicTarget):
                rows = tg.rows
                for j in range(6):
                    cols[j][:] = rows[:, j]
                cols[6][:] = np.hypot(rows[:, 3], rows[:, 4])
                cols[7][:] = rows[:, 2] + np.arctan2(rows[:, 4], rows[:, 3])
            self._cols.append(cols)
            self._tcols.append([log.new_series(f"track.{name}.{k}") for k in TRACK_LOG_KEYS])
        if self.needs_truth:
            from workbench.sim.traffic_sensors import TargetTruth

            self._truth_cls = TargetTruth
        if self.tracker is not None and hasattr(self.tracker, "reset"):
            self.tracker.reset()
        self.tracks = []
        self.pending = []

    def own_truth(self, xk: Array) -> dict[str, float]:
        """The own ship's true x, y, psi, sog, cog of state row ``xk``."""
        x, y, psi, u, v, _r = self.plant.nav(xk)
        return {"x": x, "y": y, "psi": psi, "sog": math.hypot(u, v),
                "cog": psi + math.atan2(v, u)}

    def sense(self, k: int, t: float, xk: Array) -> None:
        """Log the targets at tick ``k``; collect the target sensors' reports."""
        truths = []
        need = self._truth_cls is not None
        for tg, cols in zip(self.targets, self._cols, strict=True):
            x, y, psi, u, v, r = tg.nav(k)
            sog, cog = math.hypot(u, v), psi + math.atan2(v, u)
            if tg.kind == "plant":
                for col, val in zip(cols, (x, y, psi, u, v, r, sog, cog), strict=True):
                    col[k] = val
            if need:
                info = tg.info
                truths.append(self._truth_cls(
                    name=info.name, mmsi=info.mmsi, x=x, y=y, psi=psi, u=u, v=v, r=r, sog=sog,
                    cog=cog, rot=r, length=info.length, beam=info.beam, ais_class=tg.ais_class))
        self._truths = truths
        if self.sensors:
            own = self.own_truth(xk)
            for s in self.sensors:
                self.pending.extend(s.reports(k, t, own, truths))

    def track(self, k: int, t: float, est: Mapping[str, float], xk: Array) -> None:
        """Run the tracker at an observer tick with the own ship's estimate."""
        if self.tracker is None:
            return
        own = self.own_truth(xk)
        for key in ("x", "y", "psi"):
            if key in est and math.isfinite(est[key]):
                own[key] = float(est[key])
        if "sog" in est and "cog" in est:
            own["sog"], own["cog"] = float(est["sog"]), float(est["cog"])
        elif "u" in est and "v" in est and "psi" in est:
            u, v = float(est["u"]), float(est["v"])
            own["sog"], own["cog"] = math.hypot(u, v), own["psi"] + math.atan2(v, u)
        if self.tracker_type == "truth":
            self.tracker.update_truth(t, self._truths, own)
        else:
            self.tracker.predict(t)
            self.tracker.update(list(self.pending), own)
        self.pending.clear()
        self.tracks = self.tracker.tracks()
        self._associate(k)

    def _associate(self, k: int) -> None:
        """Which track belongs to which target (MMSI, else the nearest within the gate)."""
        tracks = list(self.tracks)
        by_mmsi = {tr.mmsi: tr for tr in tracks if tr.mmsi is not None}
        used: set[int] = set()
        nan = (math.nan,) * len(TRACK_LOG_KEYS)
        vals: list[tuple[float, ...]] = []
        for tg in self.targets:
            tr = by_mmsi.get(tg.info.mmsi)
            if tr is None:
                x, y = tg.nav(k)[:2]
                gate = max(5.0 * tg.info.length, 500.0)
                best = None
                for j, cand in enumerate(tracks):
                    if cand.mmsi is not None or j in used:
                        continue
                    d = math.hypot(cand.x - x, cand.y - y)
                    if d <= gate and (best is None or d < best[0]):
                        best = (d, j)
                if best is not None:
                    used.add(best[1])
                    tr = tracks[best[1]]
            vals.append(nan if tr is None else (tr.x, tr.y, tr.sog, tr.cog, tr.dcpa_m,
                                                tr.tcpa_s))
        self._tvals = vals

    def log_tracks(self, k: int) -> None:
        """Write the associated tracks' values into row ``k``."""
        for cols, vals in zip(self._tcols, self._tvals, strict=True):
            for col, val in zip(cols, vals, strict=True):
                col[k] = val

    def advance(self, k: int, t: float, xk: Array | None = None) -> None:
        """Step every full-plant target to tick ``k + 1``.

        An acting target (``[[traffic]] colav``) gets, at its controller ticks,
        ``reference["tracks"]``: truth tracks of the own ship (state row ``xk``, name
        ``own``, MMSI 0) and of every other target.
        """
        if xk is not None and any(getattr(tg, "acting", False) for tg in self.targets):
            from observers.tracker import Track

            own = self.own_truth(xk)
            ships = [("own", 0, own["x"], own["y"], own["sog"], own["cog"],
                      float(self.plant.length), float(self.plant.beam))]
            for tg in self.targets:
                x, y, psi, u, v, _r = tg.nav(k)
                ships.append((tg.info.name, tg.info.mmsi, x, y, math.hypot(u, v),
                              psi + math.atan2(v, u), tg.info.length, tg.info.beam))
            for i, tg in enumerate(self.targets):
                if getattr(tg, "acting", False) and k % tg.ctl_period == 0:
                    me = ships[i + 1]
                    tg.reference["tracks"] = ship_tracks(
                        t, me[2:6], [s for j, s in enumerate(ships) if j != i + 1], Track)
        for tg in self.targets:
            tg.advance(k, t)

    def info(self) -> list[dict[str, Any]]:
        """``result.json``'s ``traffic`` list: name, ship, kind, length, beam, mmsi.

        A full-plant target also records ``outline``: :meth:`plants.core.Plant.outline`
        of the plant object that ran (body axes, x forward, y starboard, m; a list of
        ``[x, y]`` points), so that its figures draw the ship that ran, never the ship
        looked up again by name. A kinematic target has only its length and beam.
        """
        out = []
        for tg in self.targets:
            rec: dict[str, Any] = {"name": tg.info.name, "ship": tg.info.ship,
                                   "kind": tg.info.kind, "length": tg.info.length,
                                   "beam": tg.info.beam, "mmsi": tg.info.mmsi}
            if tg.info.outline is not None:  # a full-plant target (build_traffic)
                rec["outline"] = [list(point) for point in tg.info.outline]
            out.append(rec)
        return out
