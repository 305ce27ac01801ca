"""A minimal heading PID autopilot tuned by Nomoto pole placement.

The law ``delta = -(Kp e + Kd r_e + Ki int e)``, ``e = wrap(psi - psi_d)``,
``r_e = r - r_d`` (``r_d = 0`` for a set-point), with the gains of the one PID
design (:func:`controllers.pid.pole_placement`: Fossen 2021, Handbook of Marine
Craft Hydrodynamics and Motion Control, 2nd ed., Sec. 15.3; course-unstable
ships with K, T < 0 included) or given directly (``Kp``, ``Kd``, ``Ki``).
Anti-windup (:func:`controllers.pid.integrator_step`, Astrom & Hagglund 2006,
Sec. 3.5): conditional integration, the integrator runs only while the command
is not saturated and ``|e|`` is within ``integral_band`` (default ``limit / Kp``,
the error at which the proportional action alone reaches the rudder limit: a
large set-point step is then not integrated, which on a ship, an integrating
plant, would otherwise force an overshoot of the same area), held from an error
beyond the band until the heading first reaches the set-point or stalls
(:func:`controllers.pid.integrator_hold`), and back-calculation while saturated
(tracking time ``sqrt(Ti Td)``). The derivative
uses the estimated yaw rate ``r``
(finite difference of psi when the estimate has no ``r``), optionally through a
first-order low-pass of time constant ``Tf`` (s) on both the heading error and
the yaw rate, against sensor noise (at 10 Hz a 0.1 deg heading noise times Kp
alone would keep a 2.3 deg/s steering gear at its rate limit); the integrator
integrates the filtered error.

K and T come from the scenario section or, through the workbench's factory, from
the plant (``workbench.design.nomoto``: the linearisation at the straight run,
first-order model matched at ``wn`` by default).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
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
)
from controllers.pid import tracking_time as pid_tracking_time
from plants.angles import wrap_to_pi
from plants.errors import InputError

__all__ = ["HeadingPID", "make_heading_pid"]


class HeadingPID(Controller):
    """Heading PID: ``delta = clip(-(Kp e + Kd (r - r_d) + Ki z))``, SI units.

    Parameters
    ----------
    Kp, Kd, Ki : float
        Gains (-, s, 1/s), validated as :class:`controllers.pid.PIDGains`.
    limit : float
        Rudder command limit, rad.
    Tf : float
        Time constant of the low-pass on the heading error and the yaw rate, s
        (0: none).
    h : float
        Nominal sample time, s (for :attr:`structure`; the law uses the time
        between calls).
    gains : PIDGains, optional
        The design the gains come from (its Kp, Kd, Ki must equal the ones given);
        see :meth:`from_gains`.
    integral_band : float, optional
        Conditional-integration band on ``|e|``, rad (default ``limit / Kp``; inf:
        integrate at any error).
    tracking_time : float, optional
        Back-calculation time constant, s (default
        :func:`controllers.pid.tracking_time`, ``sqrt(Ti Td)``; inf: clamping, the
        integrator frozen while saturated in the direction ``e`` drives it).
    """

    commands = ("delta",)

    def __init__(self, Kp: float, Kd: float, Ki: float, limit: float, Tf: float = 0.0,
                 h: float = 0.1, gains: PIDGains | None = None,
                 integral_band: float | None = None,
                 tracking_time: float | None = None) -> None:
        g = PIDGains.given(Kp, Kd, Ki) if gains is None else gains
        if (g.Kp, g.Kd, g.Ki) != (float(Kp), float(Kd), float(Ki)):
            raise InputError(f"heading-pid: Kp, Kd, Ki = {Kp!r}, {Kd!r}, {Ki!r} differ from "
                             f"gains {g.Kp!r}, {g.Kd!r}, {g.Ki!r}; use HeadingPID.from_gains")
        self.gains = g
        self.Kp, self.Kd, self.Ki = g.Kp, g.Kd, g.Ki
        self.limit = float(limit)
        if not self.limit > 0:
            raise InputError(f"heading-pid: limit = {limit!r} rad: expected a number > 0")
        self.Tf = float(Tf)
        if not math.isfinite(self.Tf) or self.Tf < 0:
            raise InputError(f"heading-pid: Tf = {Tf!r} s: expected a finite number >= 0")
        self.h = float(h)
        if not math.isfinite(self.h) or self.h <= 0:
            raise InputError(f"heading-pid: h = {h!r} s: expected a finite number > 0")
        self.integral_band = (self.limit / g.Kp if integral_band is None
                              else float(integral_band))
        if not self.integral_band > 0:
            raise InputError(f"heading-pid: integral_band = {integral_band!r} rad: expected "
                             "a number > 0 (inf: integrate at any error)")
        self.tracking_time = pid_tracking_time(g) if tracking_time is None else float(
            tracking_time)
        if not self.tracking_time > 0:
            raise InputError(f"heading-pid: tracking_time = {tracking_time!r} s: expected a "
                             "number > 0 (inf: no back-calculation)")
        self.reset()

    @classmethod
    def from_gains(cls, gains: PIDGains, limit: float, Tf: float = 0.0,
                   h: float = 0.1, integral_band: float | None = None) -> HeadingPID:
        """The controller of a :class:`~controllers.pid.PIDGains` design."""
        if not isinstance(gains, PIDGains):
            raise InputError(f"gains = {gains!r}: expected a PIDGains")
        return cls(gains.Kp, gains.Kd, gains.Ki, limit, Tf, h, gains, integral_band)

    @property
    def structure(self) -> PIDStructure:
        """The law as implemented, for the linear analysis (``workbench.design.analysis``)."""
        return PIDStructure(self.gains, self.h, measurement_filter_T=self.Tf, limit=self.limit,
                            integral_band=self.integral_band)

    def reset(self) -> None:
        """Zero the integrator and the memory of the last sample."""
        self.z = 0.0
        self._hold = False
        self._t: float | None = None
        self._psi = 0.0
        self._e = 0.0
        self._cmd = 0.0
        self._rf: float | None = None
        self._ef: float | None = None
        self._a_dt, self._a = math.nan, math.nan

    def step(self, t: float, estimate: Mapping[str, float],
             reference: Mapping[str, Any]) -> dict[str, float]:
        """Rudder command, rad, from ``estimate['psi']`` (and ``r``) and ``reference['psi_d']``."""
        psi = estimate["psi"]
        psi_d = reference.get("psi_d", psi)
        e = e_raw = wrap_to_pi(psi - psi_d)
        dt = 0.0 if self._t is None else t - self._t
        if "r" in estimate:
            r = estimate["r"]
        else:
            r = wrap_to_pi(psi - self._psi) / dt if dt > 0 else 0.0
        if self.Tf > 0.0:
            if self._rf is None or self._ef is None:
                self._rf, self._ef = r, e
            elif dt > 0:
                if dt != self._a_dt:  # the filter factor of the last interval, reused
                    self._a_dt, self._a = dt, -math.expm1(-dt / self.Tf)
                a = self._a
                self._rf += (r - self._rf) * a
                self._ef += wrap_to_pi(e - self._ef) * a
            r, e = self._rf, self._ef
        r_e = r - reference.get("r_d", 0.0)
        u = -(self.Kp * e + self.Kd * r_e + self.Ki * self.z)
        sat = min(max(u, -self.limit), self.limit)
        if dt > 0:
            # the unfiltered error: a set-point step starts the hold at once
            self._hold = integrator_hold(self._hold, e_raw, r_e, self.integral_band,
                                         self.gains.Ti)
            if not self._hold:
                self.z = integrator_step(self.z, e, u, sat, self.Ki, self.integral_band,
                                         self.tracking_time, dt)
        self._t, self._psi, self._e, self._cmd = t, psi, e, sat
        return {"delta": sat}

    def restore(self, z: float, hold: bool, t: float, psi: float, e: float, command: float,
                r_filtered: float | None, e_filtered: float | None, *,
                interval: float | None = None) -> None:
        """Set the memory of the last sample (a loop that ran this law elsewhere, the
        workbench's compiled tick, leaves the state it reached).

        Parameters
        ----------
        z : float
            Integrator, rad s.
        hold : bool
            Integrator hold.
        t : float
            Time of the last sample, s.
        psi, e, command : float
            Its heading (rad), heading error (filtered, rad) and command (rad).
        r_filtered, e_filtered : float or None
            The low-pass states (rad/s, rad; None: no sample yet or no filter).
        interval : float, optional
            The last interval between samples the low-pass ran over, s (its factor is
            kept for the next interval of that length; None: none yet).
        """
        self.z, self._hold, self._t = float(z), bool(hold), float(t)
        self._psi, self._e, self._cmd = float(psi), float(e), float(command)
        self._rf, self._ef = r_filtered, e_filtered
        if interval is None:
            self._a_dt, self._a = math.nan, math.nan
        else:
            self._a_dt, self._a = float(interval), -math.expm1(-float(interval) / self.Tf)

    def diagnostics(self) -> dict[str, float]:
        """Heading error e (rad) and integrator state (rad s)."""
        return {"heading_error": self._e, "integrator": self.z}


def make_heading_pid(plant: Any, section: Mapping[str, Any], scenario: Any,
                     nomoto: NomotoSource | None = None) -> HeadingPID:
    """Factory of ``heading-pid`` from the ``[controller]`` table.

    Keys: the design keys of :func:`controllers.pid.gains_from_section` (``Kp``,
    ``Kd``, ``Ki`` directly; or ``K`` (1/s) and ``T`` (s); or neither, and
    ``nomoto(wn)`` supplies them; ``wn`` rad/s, default U/L, one rad per
    ship-length time; ``zeta``, default 0.9), ``limit`` (deg, default the ship's
    rudder limit), ``Tf`` (s, low-pass on error and yaw rate, default 0),
    ``rate_hz`` (sets the nominal sample time), ``integral_band`` (deg, default
    ``limit / Kp``).
    """
    del scenario
    known = {"type", "rate_hz", "limit", "Tf", "integral_band"} | DESIGN_KEYS
    unknown = set(section) - known
    if unknown:
        raise InputError(f"controller (heading-pid): unknown key(s) "
                         f"{', '.join(sorted(unknown))}; known: {', '.join(sorted(known))}")
    gains = gains_from_section(section, "heading-pid", 1.0 / plant.time_scale(), 0.9, nomoto)
    limit = math.radians(float(section["limit"])) if "limit" in section else plant.rudder_limit
    h = 1.0 / float(section.get("rate_hz", 10.0))
    band = (math.radians(float(section["integral_band"])) if "integral_band" in section
            else None)
    return HeadingPID.from_gains(gains, limit, float(section.get("Tf", 0.0)), h, band)
