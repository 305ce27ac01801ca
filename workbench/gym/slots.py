"""Action slots: which part of the loop a learned policy takes, by name.

Every action is a vector in [-1, 1] (clipped), mapped to plant commands:

``actuators``
    The plant inputs directly (rudder, propeller, thrusters): input ``i`` is
    ``mid_i + half_i a_i`` over the actuator limits ``[lo_i, hi_i]`` of the plant
    that runs (the ship's own limits, or the scenario's tighter ones). Default
    inputs: those the scenario gives an actuator table (``[actuators.rudder]``
    and the ship's steering gear, ``propeller``, ``thrusters``), else all.
    The scenario's controller is not run.
``course-speed``
    A course (heading) and speed command on top of the scenario's autopilot:
    ``a_0 pi`` rad is the set-point of the scenario's heading autopilot
    (``heading-pid``, ``heading-autopilot``: ``psi_d``) or of the path
    follower's inner autopilot (``los``: its course or heading autopilot, with
    zero set-point rate); ``a_1`` sets the speed ``U = (a_1 + 1) / 2 U_s``
    (``U_s`` the service speed) through the engine telegraph: the propeller
    rate of the plant's straight run at that speed (interpolated on 11
    speeds from 0 to ``U_s``). Plants without a propeller input get no speed
    component.
``colav``
    Course and speed offsets on top of route guidance (the scenario's ``los``
    path follower): the path follower runs as in the scenario (waypoints,
    guidance law, LOS observer, turn-rate limit) and its smoothed command
    ``chi_d`` (or ``psi_d``) plus ``a_0 course_offset_max`` goes to a copy of
    its autopilot, whose rudder is applied (the path follower's own autopilot
    output is discarded); the speed is the scenario's initial speed plus
    ``a_1 speed_offset_max`` through the telegraph, as a change of the trim
    propeller rate. The offsets enter between guidance and autopilot inside the
    slot, where an avoidance layer would act; with a zero action the slot
    gives the scenario's own run bit for bit.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plants.errors import InputError

__all__ = ["ActionSlot", "ActuatorSlot", "CourseSpeedSlot", "ColavSlot", "Telegraph",
           "make_slot", "SLOTS", "default_inputs", "as_action"]

Array = NDArray[np.float64]

#: the slot names
SLOTS = ("actuators", "course-speed", "colav")


def default_inputs(cl: Any) -> list[str]:
    """The inputs the scenario gives an actuator (rudder, propeller, thrusters), else all."""
    from workbench.dynamics.actuators import PROPELLER_INPUTS, rudder_input

    plant = cl.plant
    names = plant.input_names
    tabs = cl.scenario.data.get("actuators", {})
    out: list[str] = []
    rud = rudder_input(tabs)
    if rud in names:
        out.append(rud)
    if "propeller" in tabs:
        inp = tabs["propeller"].get("input") or next(
            (n for n in PROPELLER_INPUTS if n in names), None)
        if inp is not None:
            out.append(inp)
    if "thrusters" in tabs:
        out += list(tabs["thrusters"].get("inputs", []))
    out = [n for n in names if n in out]  # plant order
    return out or list(names)


class Telegraph:
    """Propeller rate for a speed: the plant's straight run, interpolated.

    Parameters
    ----------
    plant : Plant
        With a propeller input.
    name : str
        The propeller input.
    points : int
        Speeds from 0 to the service speed.
    """

    def __init__(self, plant: Any, name: str, points: int = 11) -> None:
        us = float(plant.service_speed)
        i = plant.input_index(name)
        self.speeds = np.linspace(0.0, us, points)
        rates = [0.0]
        for U in self.speeds[1:]:
            _, u0 = plant.straight_run(float(U))
            rates.append(float(u0[i]))
        self.rates = np.array(rates)
        self.service_speed = us

    def rate(self, speed: float) -> float:
        """Propeller rate (input units) of the straight run at ``speed`` (m/s, clipped)."""
        return float(np.interp(speed, self.speeds, self.rates))


class ActionSlot:
    """Base: maps an action in [-1, 1] to plant commands.

    Attributes
    ----------
    name : str
    commands : tuple of str
        Plant inputs the slot commands.
    action_names, action_units : list of str
        Meaning of each action component.
    lo, hi : ndarray
        Actuator limits of ``commands`` (input units).
    last_scaled : list of float
        The last command of each input, scaled to [-1, 1] over ``lo, hi``.
    diag : dict
        Diagnostics of the last sample (logged as ``diag.<key>``).
    """

    name = ""

    def __init__(self, cl: Any, commands: Sequence[str]) -> None:
        names = cl.plant.input_names
        bad = [c for c in commands if c not in names]
        if bad or not commands:
            raise InputError(f"action inputs {list(commands)!r}: expected a non-empty list of "
                             f"inputs of {cl.plant.name} ({', '.join(names)})")
        self.commands = tuple(commands)
        idx = [names.index(c) for c in self.commands]
        self.lo = np.array([cl.actuators.lower[i] for i in idx], dtype=float)
        self.hi = np.array([cl.actuators.upper[i] for i in idx], dtype=float)
        unbounded = [c for c, a, b in zip(self.commands, self.lo, self.hi, strict=True)
                     if not (math.isfinite(a) and math.isfinite(b)) or b <= a]
        if unbounded:
            raise InputError(f"action inputs {unbounded}: no finite actuator limits on "
                             f"{cl.plant.name}; give [actuators] limits to scale the action")
        self.mid = [(float(a) + float(b)) / 2.0 for a, b in zip(self.lo, self.hi, strict=True)]
        self.half = [(float(b) - float(a)) / 2.0 for a, b in zip(self.lo, self.hi, strict=True)]
        self.u0 = [float(cl.u0[i]) for i in idx]
        self.action_names: list[str] = []
        self.action_units: list[str] = []
        self.last_scaled: list[float] = []
        self.diag: dict[str, float] = {}
        self.reset()

    @property
    def size(self) -> int:
        """Number of action components."""
        return len(self.action_names)

    def reset(self) -> None:
        """Start of an episode: the last command is the trim input."""
        self.last_scaled = [(u - m) / h for u, m, h in zip(self.u0, self.mid, self.half,
                                                            strict=True)]
        self.diag = {}

    def _record(self, cmd: dict[str, float]) -> dict[str, float]:
        self.last_scaled = [(cmd[c] - m) / h for c, m, h in zip(self.commands, self.mid,
                                                                 self.half, strict=True)]
        return cmd

    def command(self, t: float, est: Mapping[str, float], ref: Mapping[str, Any],
                action: Array, task_diag: Mapping[str, float]) -> dict[str, float]:
        """Commands (plant input names, SI) for ``action`` at the sample ``t`` (s)."""
        raise NotImplementedError


def as_action(value: Any, who: str) -> Array:
    """``value`` as a float64 array, refusing what is not a real number (bool, complex, text).

    Parameters
    ----------
    value : array_like
        An action (or a policy's return value).
    who : str
        Named in the message (``"action"``, ``"policy returned"``).

    Raises
    ------
    InputError
        A ragged or non-numeric value, or a boolean, complex or object dtype.
    """
    try:
        a = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{who} {_shown(value)}: {exc}; expected real numbers in [-1, 1]"
                         ) from None
    if a.dtype.kind not in "iuf":
        raise InputError(f"{who} {_shown(value)} (dtype {a.dtype}): expected real numbers in "
                         "[-1, 1] (not booleans, complex numbers, text or objects)")
    return a.astype(np.float64)


def _shown(value: Any) -> str:
    """``repr(value)`` cut to 120 characters, for a message (only made when one is raised:
    the repr of an array costs more than the rest of a step)."""
    text = repr(value)
    return text if len(text) <= 120 else text[:115] + " ..."


def _clip(a: float) -> float:
    if not math.isfinite(a):
        raise InputError(f"action component = {a!r}: expected a finite number in [-1, 1]")
    return -1.0 if a < -1.0 else 1.0 if a > 1.0 else a


class ActuatorSlot(ActionSlot):
    """``actuators``: the plant inputs, scaled over their actuator limits.

    Parameters
    ----------
    cl : ClosedLoop
        A built loop of the scenario.
    inputs : sequence of str, optional
        Inputs to command (default :func:`default_inputs`).
    """

    name = "actuators"

    def __init__(self, cl: Any, inputs: Sequence[str] | None = None) -> None:
        super().__init__(cl, list(inputs) if inputs is not None else default_inputs(cl))
        self.action_names = list(self.commands)
        self.action_units = ["-"] * len(self.commands)

    def command(self, t: float, est: Mapping[str, float], ref: Mapping[str, Any],
                action: Array, task_diag: Mapping[str, float]) -> dict[str, float]:
        """``{input: mid + half a}`` for each commanded input (``a`` clipped to [-1, 1])."""
        cmd: dict[str, float] = {}
        scaled: list[float] = []
        for c, m, h, a in zip(self.commands, self.mid, self.half, action.tolist(), strict=True):
            if not -1.0 <= a <= 1.0:
                a = _clip(a)
            cmd[c] = m + h * a
            scaled.append(a)
        self.last_scaled = scaled
        self.diag = task_diag  # type: ignore[assignment]
        return cmd


def _propeller(cl: Any) -> str | None:
    from workbench.dynamics.actuators import PROPELLER_INPUTS

    tab = cl.scenario.data.get("actuators", {}).get("propeller", {})
    names = cl.plant.input_names
    inp = tab.get("input") or next((n for n in PROPELLER_INPUTS if n in names), None)
    return inp if inp in names else None


def _autopilot_of(inner: Any) -> tuple[Any, str, str]:
    """(autopilot, set-point key, set-point rate key) of a scenario controller."""
    from controllers.autopilot import CourseAutopilot, HeadingAutopilot
    from controllers.heading_pid import HeadingPID
    from controllers.los import PathFollower

    if isinstance(inner, PathFollower):
        ap = inner.autopilot
        if isinstance(ap, CourseAutopilot):
            return ap, "chi_d", "chi_d_rate"
        return ap, "psi_d", "r_d"
    if isinstance(inner, HeadingPID | HeadingAutopilot):
        return inner, "psi_d", "r_d"
    raise InputError(f"action = 'course-speed' needs a heading autopilot (heading-pid, "
                     f"heading-autopilot) or a path follower (los) in the scenario's "
                     f"[controller]; it has {type(inner).__name__}")


class CourseSpeedSlot(ActionSlot):
    """``course-speed``: set-points of the scenario's autopilot and the telegraph.

    Parameters
    ----------
    cl : ClosedLoop
        A built loop of the scenario.
    inner : Controller
        The scenario's controller (``heading-pid``, ``heading-autopilot`` or ``los``),
        copied per episode.
    """

    name = "course-speed"

    def __init__(self, cl: Any, inner: Any) -> None:
        ap, self.key, self.rate_key = _autopilot_of(inner)
        self.template = ap
        self.prop = _propeller(cl)
        self.telegraph = Telegraph(cl.plant, self.prop) if self.prop else None
        rudder = ap.commands[0]
        super().__init__(cl, [rudder] + ([self.prop] if self.prop else []))
        self.action_names = ["course" if self.key == "chi_d" else "heading"] + (
            ["speed"] if self.prop else [])
        self.action_units = ["pi rad"] + (["U_s/2 m/s, from U_s/2"] if self.prop else [])
        self.ap: Any = None
        self.reset()

    def reset(self) -> None:
        """A fresh copy of the autopilot."""
        super().reset()
        if hasattr(self, "template"):
            self.ap = copy.deepcopy(self.template)
            self.ap.reset()

    def command(self, t: float, est: Mapping[str, float], ref: Mapping[str, Any],
                action: Array, task_diag: Mapping[str, float]) -> dict[str, float]:
        """Rudder from the autopilot at the set-point ``pi a_0``; propeller from the speed."""
        a = action.tolist()
        sp = {**ref, self.key: math.pi * _clip(float(a[0])), self.rate_key: 0.0}
        cmd = dict(self.ap.step(t, est, sp))
        if self.telegraph is not None:
            assert self.prop is not None
            U = (_clip(float(a[1])) + 1.0) / 2.0 * self.telegraph.service_speed
            cmd[self.prop] = self.telegraph.rate(U)
            self.diag = {**task_diag, "speed_command": U, self.key: sp[self.key]}
        else:
            self.diag = {**task_diag, self.key: sp[self.key]}
        return self._record(cmd)


class ColavSlot(ActionSlot):
    """``colav``: course and speed offsets between route guidance and autopilot.

    Parameters
    ----------
    cl : ClosedLoop
        A built loop of the scenario.
    inner : PathFollower
        The scenario's ``los`` controller, copied per episode.
    course_offset_max : float
        Course offset at ``|a_0| = 1``, rad (default 60 deg).
    speed_offset_max : float or None
        Speed offset at ``|a_1| = 1``, m/s (default half the initial speed).
    """

    name = "colav"

    def __init__(self, cl: Any, inner: Any, course_offset_max: float = math.radians(60.0),
                 speed_offset_max: float | None = None) -> None:
        from controllers.los import PathFollower

        if not isinstance(inner, PathFollower):
            raise InputError(f"action = 'colav' needs route guidance (a los path follower) in "
                             f"the scenario's [controller]; it has {type(inner).__name__}")
        if not (math.isfinite(course_offset_max) and course_offset_max > 0):
            raise InputError(f"course_offset_max = {course_offset_max!r}: expected a number "
                             "> 0, rad")
        self.template = inner
        self.key = inner.guidance.output
        self.rate_key = "chi_d_rate" if self.key == "chi_d" else "r_d"
        self.course_offset_max = float(course_offset_max)
        self.prop = _propeller(cl)
        self.telegraph = Telegraph(cl.plant, self.prop) if self.prop else None
        sp = cl.scenario.data["ship"].get("speed", cl.plant.service_speed)
        self.speed0 = float(sp)
        self.speed_offset_max = (0.5 * self.speed0 if speed_offset_max is None
                                 else float(speed_offset_max))
        if not (math.isfinite(self.speed_offset_max) and self.speed_offset_max >= 0):
            raise InputError(f"speed_offset_max = {speed_offset_max!r}: expected a number "
                             ">= 0, m/s")
        rudder = inner.autopilot.commands[0]
        super().__init__(cl, [rudder] + ([self.prop] if self.prop else []))
        self.n0 = self.u0[1] if self.prop else 0.0
        self.rate0 = self.telegraph.rate(self.speed0) if self.telegraph is not None else 0.0
        self.action_names = ["course_offset"] + (["speed_offset"] if self.prop else [])
        self.action_units = ["course_offset_max rad"] + (
            ["speed_offset_max m/s"] if self.prop else [])
        self.pf: Any = None
        self.ap: Any = None
        self.reset()

    def reset(self) -> None:
        """Fresh copies of the path follower and of its autopilot."""
        super().reset()
        if hasattr(self, "template"):
            self.pf = copy.deepcopy(self.template)
            self.pf.reset()
            self.ap = copy.deepcopy(self.template.autopilot)
            self.ap.reset()

    def command(self, t: float, est: Mapping[str, float], ref: Mapping[str, Any],
                action: Array, task_diag: Mapping[str, float]) -> dict[str, float]:
        """The path follower's command plus the offsets, through the autopilot copy."""
        a = action.tolist()
        self.pf.step(t, est, ref)
        pd = self.pf.diagnostics()
        off = self.course_offset_max * _clip(float(a[0]))
        cmd = dict(self.ap.step(t, est, {self.key: pd[self.key] + off,
                                         self.rate_key: pd[self.rate_key]}))
        diag = {k: v for k, v in pd.items() if not k.startswith("ap_")}
        for k, v in self.ap.diagnostics().items():
            diag["ap_" + k] = v
        diag["course_offset"] = off
        if self.telegraph is not None:
            assert self.prop is not None
            dU = self.speed_offset_max * _clip(float(a[1]))
            cmd[self.prop] = self.n0 + (self.telegraph.rate(self.speed0 + dU) - self.rate0)
            diag["speed_offset"] = dU
        self.diag = diag
        return self._record(cmd)


def make_slot(name: str, cl: Any, inner: Any, options: Mapping[str, Any]) -> ActionSlot:
    """The action slot ``name`` (:data:`SLOTS`) of a built loop.

    Parameters
    ----------
    name : str
    cl : ClosedLoop
    inner : Controller or None
        The scenario's controller (needed by ``course-speed`` and ``colav``).
    options : mapping
        ``inputs`` (actuators), ``course_offset_max`` (rad), ``speed_offset_max`` (m/s).
    """
    used = {"actuators": {"inputs"}, "course-speed": set(),
            "colav": {"course_offset_max", "speed_offset_max"}}.get(name, set(options))
    unused = sorted(set(options) - used)
    if unused:  # an option the slot would ignore without a word
        raise InputError(f"{', '.join(f'{k} = {options[k]!r}' for k in unused)}: not used by "
                         f"action = {name!r}; its options: {', '.join(sorted(used)) or 'none'}")
    if name == "actuators":
        return ActuatorSlot(cl, options.get("inputs"))
    if inner is None and name in ("course-speed", "colav"):
        raise InputError(f"action = {name!r} needs the scenario's [controller] (an autopilot "
                         "or route guidance); this scenario has none")
    if name == "course-speed":
        return CourseSpeedSlot(cl, inner)
    if name == "colav":
        return ColavSlot(cl, inner, float(options.get("course_offset_max", math.radians(60.0))),
                         options.get("speed_offset_max"))
    raise InputError(f"action = {name!r}: expected one of {', '.join(SLOTS)}")
