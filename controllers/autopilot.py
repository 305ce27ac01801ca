"""Heading and course PID autopilots tuned by pole placement on a Nomoto model.

The gains come from the one PID design of :mod:`controllers.pid`: pole
placement on the first-order Nomoto model ``T r' + r = K delta`` of the ship at
its operating speed (``workbench.design.nomoto.nomoto`` extracts K and T from any
plant, with an explicit policy at the straight-run kink), or gains given
directly. With the law ``delta = -(Kp e + Kd (r - r_d) + Ki int e)`` the
closed loop ``(T/K) e'' + (1/K + Kd) e' + Kp e = 0`` (integral neglected) has
the natural frequency ``wn`` and relative damping ``zeta`` when

    Kp = (T/K) wn^2,
    Td = T / (K Kp) (2 zeta wn - 1/T)      (Kd = Kp Td),
    Ti = 10 / wn                           (Ki = Kp / Ti),

for either sign of T (course-unstable ships have K < 0 and T < 0) (Fossen
2021, Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed., Sec.
15.3; Fossen 2022, J. Mar. Sci. Technol. 27:806-813, the course autopilot of
the LOS case study).

Both autopilots add

- a rate feed-forward from the inverse Nomoto model,
  ``delta_ff = (T r_d' + r_d) / K``, or, with :attr:`_NomotoPID.rate_rudder` set (a
  map ``(r, estimate) -> delta`` from a rate of turn, rad/s, at the estimated state to
  the rudder that holds it, rad: the ship's turning tests), the inverse of the
  first-order model with that static input nonlinearity, ``T r' + r = r_ss(delta)``:
  ``delta_ff = rate_rudder(r_d + T r_d', estimate)``,
- anti-windup (:func:`controllers.pid.integrator_step`): conditional
  integration (the integrator runs only while the command is not saturated and
  ``|e|`` is within ``integral_band``, default ``delta_max / Kp``, the error at
  which the proportional action alone reaches the limit; Astrom & Hagglund
  2006, Advanced PID Control, Sec. 3.5), held from an error beyond the band
  until the angle first reaches the set-point or stalls
  (:func:`controllers.pid.integrator_hold`),
- an optional third-order reference model (:class:`ReferenceModel3`) that turns a
  step in the set-point into a smooth ``(psi_d, r_d, r_d')``,
- an optional first-order filter of the rudder command (time constant
  ``command_filter_T``), as in Fossen's Mariner case study (1 s).

:attr:`HeadingAutopilot.structure` describes this law for the linear analysis.
Signs: positive rudder turns to starboard (positive r); the error is
``e = wrap(psi - psi_d)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from controllers.base import Controller
from controllers.pid import (
    DESIGN_KEYS,
    NomotoSource,
    PIDGains,
    PIDStructure,
    gains_from_section,
    integrator_hold,
    integrator_step,
    pole_placement,
    require_positive,
)
from plants.angles import wrap_to_pi
from plants.errors import InputError

__all__ = [
    "PIDGains",
    "ReferenceModel3",
    "HeadingAutopilot",
    "CourseAutopilot",
    "autopilot_kwargs",
    "make_heading_autopilot",
]


def _limit(name: str, value: float) -> float:
    v = float(value)
    if math.isnan(v) or v <= 0.0:
        raise InputError(f"{name} = {value!r}: expected a number > 0 (inf: no limit)")
    return v


def _nonneg(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v) or v < 0.0:
        raise InputError(f"{name} = {value!r}: expected a finite number >= 0")
    return v


class ReferenceModel3:
    """Third-order reference model of an angle set-point.

    ``(s + wn)(s^2 + 2 zeta wn s + wn^2) x_d = wn^3 r``: a first-order
    low-pass in series with a mass-spring-damper (Fossen 2021, Sec. 12.1.1,
    Eq. 12.12), discretised with explicit Euler sub-steps of at most 0.05 s.
    The error ``r - x_d`` is wrapped so that the set-point is approached the
    short way round; the rate and acceleration may be saturated.

    Parameters
    ----------
    wn : float
        Natural frequency, rad/s (> 0).
    zeta : float, optional
        Relative damping (> 0), default 1.
    rate_max : float, optional
        Saturation of the desired rate, rad/s (inf: none).
    acc_max : float, optional
        Saturation of the desired acceleration, rad/s^2 (inf: none).
    """

    #: Largest explicit-Euler sub-step, s.
    SUBSTEP = 0.05

    def __init__(self, wn: float, zeta: float = 1.0, rate_max: float = math.inf,
                 acc_max: float = math.inf) -> None:
        self.wn = require_positive("wn", wn)
        self.zeta = require_positive("zeta", zeta)
        self.rate_max = _limit("rate_max", rate_max)
        self.acc_max = _limit("acc_max", acc_max)
        self.x = 0.0
        self.v = 0.0
        self.a = 0.0

    def reset(self, x0: float, v0: float = 0.0, a0: float = 0.0) -> None:
        """Start at angle ``x0`` rad, rate ``v0`` rad/s, acceleration ``a0`` rad/s^2."""
        self.x, self.v, self.a = float(wrap_to_pi(x0)), float(v0), float(a0)

    def step(self, target: float, dt: float) -> tuple[float, float, float]:
        """Advance ``dt`` s towards ``target`` rad; returns ``(x_d, x_d', x_d'')``."""
        dt = _nonneg("dt", dt)
        # sub-step count robust to the rounding of dt (0.2 / 0.05 = 4.000000000000001)
        n = max(1, math.ceil(dt / self.SUBSTEP - 1e-9))
        h = dt / n
        wn, z = self.wn, self.zeta
        for _ in range(n):
            e = float(wrap_to_pi(target - self.x))
            jerk = wn**3 * e - (2 * z + 1) * wn**2 * self.v - (2 * z + 1) * wn * self.a
            self.x = float(wrap_to_pi(self.x + h * self.v))
            self.v = max(-self.rate_max, min(self.rate_max, self.v + h * self.a))
            self.a = max(-self.acc_max, min(self.acc_max, self.a + h * jerk))
        return self.x, self.v, self.a


class _NomotoPID(Controller):
    """Shared PID machinery of the heading and course autopilots."""

    commands = ("delta",)
    _angle_key = "psi"
    _rate_keys: tuple[str, ...] = ("r",)
    _ref_key = "psi_d"
    _ref_rate_key = "r_d"

    def __init__(
        self,
        K: float | None = None,
        T: float | None = None,
        wn: float = 0.05,
        zeta: float = 1.0,
        delta_max: float = math.radians(35.0),
        h: float = 0.1,
        feedforward: bool = True,
        integral: bool = True,
        reference_wn: float | None = None,
        reference_rate_max: float = math.inf,
        command_filter_T: float = 0.0,
        input_name: str = "delta",
        integral_band: float | None = None,
        gains: PIDGains | None = None,
    ) -> None:
        if gains is None:
            if K is None or T is None:
                raise InputError("autopilot: expected the Nomoto K and T, or gains "
                                 "(PIDGains with Kp, Kd, Ki)")
            gains = pole_placement(K, T, wn, zeta, integral=integral)
        elif not isinstance(gains, PIDGains):
            raise InputError(f"gains = {gains!r}: expected a PIDGains")
        elif K is not None or T is not None:
            raise InputError("autopilot: K, T and gains given; the gains carry their own "
                             "Nomoto model (PIDGains.given(Kp, Kd, Ki, K, T))")
        elif not integral and gains.Ki != 0.0:
            raise InputError(f"integral = False with gains Ki = {gains.Ki!r} 1/s: expected "
                             "Ki = 0 or integral = True")
        if feedforward and not gains.has_model:
            raise InputError("feedforward = True needs the Nomoto K and T, which the gains "
                             "given directly do not have; give K and T or feedforward = False")
        self.gains = gains
        self.delta_max = require_positive("delta_max", delta_max)
        self.integral_band = _limit("integral_band", self.delta_max / gains.Kp
                                    if integral_band is None else integral_band)
        # clamping (frozen while saturated in the direction e drives it), no tracking
        self.tracking_time = math.inf
        self.h = require_positive("h", h)
        self.feedforward = bool(feedforward)
        #: optional steady rate-to-rudder map ``(r, estimate) -> delta`` (rad/s -> rad)
        #: replacing the linear 1/K of the feed-forward (module docstring); None: linear
        self.rate_rudder: Callable[[float, Mapping[str, float]], float] | None = None
        self.command_filter_T = _nonneg("command_filter_T", command_filter_T)
        self.reference = (None if reference_wn is None else
                          ReferenceModel3(reference_wn, 1.0, rate_max=reference_rate_max))
        self.commands = (str(input_name),)
        self._diag_names = (f"{self._ref_key}_ref", f"{self._ref_rate_key}_ref")
        self.reset()

    @property
    def structure(self) -> PIDStructure:
        """The law as implemented, for the linear analysis (``workbench.design.analysis``)."""
        ref = self.reference
        return PIDStructure(
            self.gains, self.h,
            reference_wn=None if ref is None else ref.wn,
            reference_zeta=1.0 if ref is None else ref.zeta,
            reference_substep=ReferenceModel3.SUBSTEP,
            feedforward=self.feedforward, measurement_filter_T=0.0,
            command_filter_T=self.command_filter_T, limit=self.delta_max,
            integral_band=self.integral_band,
            reference_rate_max=math.inf if ref is None else ref.rate_max)

    def reset(self) -> None:
        """Zero the integrator and filters; the reference model restarts on the next step."""
        self._z = 0.0
        self._hold = False
        self._t_last: float | None = None
        self._cmd = 0.0
        self._ref_started = False
        self._diag: dict[str, float] = {}

    def _measured(self, estimate: Mapping[str, float]) -> tuple[float, float]:
        try:
            angle = float(estimate[self._angle_key])
        except KeyError:
            raise InputError(
                f"estimate has no {self._angle_key!r}; keys: {sorted(estimate)}"
            ) from None
        for k in self._rate_keys:
            if k in estimate:
                return angle, float(estimate[k])
        raise InputError(f"estimate has none of {self._rate_keys}; keys: {sorted(estimate)}")

    def step(self, t: float, estimate: Mapping[str, float],
             reference: Mapping[str, Any]) -> dict[str, float]:
        """One control sample.

        Parameters
        ----------
        t : float
            Time, s. The step size is the time since the previous call
            (``h`` on the first call).
        estimate : mapping
            Needs the angle (``psi`` or ``cog``) in rad and its rate (``r`` or
            ``course_rate``/``r``) in rad/s.
        reference : mapping
            The set-point ``psi_d`` (or ``chi_d``), rad; optionally its rate
            ``r_d`` (``chi_d_rate``), rad/s, and acceleration ``r_d_dot``
            (``chi_d_acc``), rad/s^2, used when there is no reference model.

        Returns
        -------
        dict
            ``{input_name: delta}``, rad, within ``+-delta_max``.
        """
        dt = self.h if self._t_last is None else max(0.0, float(t) - self._t_last)
        self._t_last = float(t)
        angle, rate = self._measured(estimate)
        try:
            target = float(reference[self._ref_key])
        except KeyError:
            raise InputError(
                f"reference has no {self._ref_key!r}; keys: {sorted(reference)}"
            ) from None
        if self.reference is not None:
            if not self._ref_started:
                self.reference.reset(angle, rate)
                self._ref_started = True
            xd, vd, ad = self.reference.step(target, dt)
        else:
            xd = target
            vd = float(reference.get(self._ref_rate_key, 0.0))
            ad = float(reference.get(self._ref_rate_key + "_dot", 0.0))
        g = self.gains
        e = float(wrap_to_pi(angle - xd))
        de = rate - vd
        if not self.feedforward:
            ff = 0.0
        elif self.rate_rudder is not None:
            ff = float(self.rate_rudder(vd + g.T * ad, estimate))
        else:
            ff = (g.T * ad + vd) / g.K
        u_unsat = -(g.Kp * e + g.Kd * de + g.Ki * self._z) + ff
        u = max(-self.delta_max, min(self.delta_max, u_unsat))
        # conditional integration and back-calculation (controllers.pid.integrator_step)
        self._hold = integrator_hold(self._hold, e, de, self.integral_band, g.Ti)
        if not self._hold:
            self._z = integrator_step(self._z, e, u_unsat, u, g.Ki, self.integral_band,
                                      self.tracking_time, dt)
        if self.command_filter_T > 0.0:
            a = 1.0 - math.exp(-dt / self.command_filter_T) if dt > 0 else 0.0
            self._cmd += a * (u - self._cmd)
        else:
            self._cmd = u
        ref_name, rate_name = self._diag_names
        self._diag = {
            ref_name: xd,
            rate_name: vd,
            "error": e,
            "integral": self._z,
            "delta_unsat": u_unsat,
            "delta_ff": ff,
        }
        return {self.commands[0]: self._cmd}

    def diagnostics(self) -> dict[str, float]:
        """Reference-model output, error (rad), integrator (rad s), unsaturated command."""
        return dict(self._diag)

    def restore(self, z: float, hold: bool, t: float, command: float,
                diagnostics: Mapping[str, float]) -> None:
        """Set the memory of the last sample a loop that ran this law elsewhere (the
        workbench's compiled tick, without a reference model) reached.

        Parameters
        ----------
        z : float
            Integrator, rad s.
        hold : bool
            Integrator hold.
        t : float
            Time of the last sample, s.
        command : float
            The (filtered) command, rad.
        diagnostics : mapping
            The sample's diagnostics (:meth:`diagnostics`: the reference values, error,
            integral, unsaturated command, feed-forward).
        """
        self._z, self._hold, self._t_last = float(z), bool(hold), float(t)
        self._cmd = float(command)
        self._diag = dict(diagnostics)


class HeadingAutopilot(_NomotoPID):
    """Heading PID autopilot on a first-order Nomoto model.

    Reads ``psi`` and ``r`` from the estimate and ``psi_d`` (optionally ``r_d``,
    ``r_d_dot``) from the reference. See :func:`controllers.pid.pole_placement` for
    the tuning and the module docstring for the law.

    Parameters
    ----------
    K : float, optional
        Nomoto gain, 1/s (negative for a course-unstable ship).
    T : float, optional
        Nomoto time constant, s (negative for a course-unstable ship).
    wn : float, optional
        Closed-loop natural frequency, rad/s (default 0.05, Fossen 2022); unused
        with ``gains``.
    zeta : float, optional
        Relative damping, default 1; unused with ``gains``.
    delta_max : float, optional
        Rudder saturation, rad (default 35 deg).
    h : float, optional
        Nominal sample time, s (step size of the first call).
    feedforward : bool, optional
        Add the inverse-Nomoto rate feed-forward (default True).
    integral : bool, optional
        Use integral action (default True).
    reference_wn : float or None, optional
        Natural frequency of the third-order reference model, rad/s; None
        uses the set-point directly.
    reference_rate_max : float, optional
        Rate saturation of the reference model, rad/s.
    command_filter_T : float, optional
        Time constant of a first-order filter on the rudder command, s (0: none).
    input_name : str, optional
        Plant input commanded, default ``"delta"``.
    integral_band : float, optional
        The integrator runs only while ``|e|`` is below this, rad (default
        ``delta_max / Kp``; inf: at any error): large transients (a course change
        at a waypoint) then do not wind it up.
    gains : PIDGains, optional
        Gains instead of ``K``, ``T``, ``wn``, ``zeta`` (e.g.
        ``PIDGains.given(Kp, Kd, Ki)``); the feed-forward needs their ``K`` and ``T``.

    Attributes
    ----------
    gains : PIDGains
    structure : PIDStructure
        The law as implemented, for the linear analysis.
    """


class CourseAutopilot(_NomotoPID):
    """Course (COG) PID autopilot on a first-order Nomoto model.

    Same law and parameters as :class:`HeadingAutopilot`, but on the course
    over ground: reads ``cog`` from the estimate and ``chi_d`` (optionally
    ``chi_d_rate``, ``chi_d_rate_dot``) from the reference. The derivative
    term uses the yaw rate ``r`` when the estimate has it (a rate gyro is far
    less noisy than a course rate differentiated from GNSS positions) and the
    estimated ``course_rate`` otherwise: at a steady drift angle the two are
    equal, so the Nomoto tuning carries over (Fossen 2022).
    """

    _angle_key = "cog"
    _rate_keys = ("r", "course_rate")
    _ref_key = "chi_d"
    _ref_rate_key = "chi_d_rate"


#: the ``[controller]`` keys of the autopilots (shared with the LOS factory)
AUTOPILOT_KEYS = {"limit", "feedforward", "integral", "reference_wn", "reference_rate_max",
            "command_filter_T", "integral_band"} | DESIGN_KEYS


def autopilot_kwargs(plant: Any, section: Mapping[str, Any], scenario: Any,
                     nomoto: NomotoSource | None = None) -> dict[str, Any]:
    """Keyword arguments of an autopilot from a scenario table (shared by the factories).

    Keys: the design keys of :func:`controllers.pid.gains_from_section` (``Kp``,
    ``Kd``, ``Ki`` directly; or ``K`` (1/s) and ``T`` (s); or neither, and
    ``nomoto(wn)`` supplies the model; ``wn`` rad/s, default 0.05, Fossen 2022;
    ``zeta``, default 1), ``limit`` (deg, default the ship's rudder limit),
    ``feedforward`` (bool, default True when a Nomoto model is known),
    ``integral`` (bool), ``reference_wn`` (rad/s), ``reference_rate_max``
    (deg/s), ``command_filter_T`` (s), ``integral_band`` (deg, default
    ``limit / Kp``), ``rate_hz``
    (sets ``h``).

    Parameters
    ----------
    plant : Plant
        For the default rudder limit.
    section : mapping
        The ``[controller]`` table (TOML units).
    scenario : Scenario
        Unused here (the factory signature).
    nomoto : callable, optional
        :data:`controllers.pid.NomotoSource` used when neither gains nor K and T are given.
    """
    del scenario
    wn = float(section.get("wn", 0.05))
    integral = bool(section.get("integral", True))
    gains = gains_from_section(section, "autopilot", 0.05, 1.0, nomoto, integral)
    limit = (math.radians(float(section["limit"])) if "limit" in section
             else float(plant.rudder_limit))
    return {
        "gains": gains, "wn": wn,
        "delta_max": limit, "h": 1.0 / float(section.get("rate_hz", 10.0)),
        "feedforward": bool(section.get("feedforward", gains.has_model)),
        "integral": integral,
        "reference_wn": (None if section.get("reference_wn") is None
                         else float(section["reference_wn"])),
        "reference_rate_max": math.radians(float(section.get("reference_rate_max", math.inf))),
        "command_filter_T": float(section.get("command_filter_T", 0.0)),
        "integral_band": (math.radians(float(section["integral_band"]))
                          if "integral_band" in section else None),
    }


def make_heading_autopilot(plant: Any, section: Mapping[str, Any], scenario: Any,
                           nomoto: NomotoSource | None = None) -> HeadingAutopilot:
    """Factory of ``heading-autopilot`` (keys: :func:`autopilot_kwargs`).

    The set-point is the scenario's ``[reference] heading`` (``psi_d``); by
    default a reference model of ``reference_wn = wn`` smooths its steps.
    ``nomoto`` supplies K and T when the table gives neither them nor the gains.
    """
    unknown = set(section) - AUTOPILOT_KEYS - {"type", "rate_hz"}
    if unknown:
        known = ", ".join(sorted(AUTOPILOT_KEYS))
        raise InputError(f"controller (heading-autopilot): unknown key(s) "
                         f"{', '.join(sorted(unknown))}; known: {known}")
    kw = autopilot_kwargs(plant, section, scenario, nomoto)
    if kw["reference_wn"] is None:
        kw["reference_wn"] = kw["wn"]
    return HeadingAutopilot(**kw)
