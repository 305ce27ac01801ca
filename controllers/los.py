"""Line-of-sight path following: LOS, ILOS, ALOS, waypoints and the LOS observer.

Geometry (Fossen 2021, Handbook, Sec. 12.4; Fossen 2022, J. Mar. Sci. Technol.
27:806-813): for the straight segment from waypoint ``p_k`` to ``p_k+1`` (north,
east) the path-tangential angle is ``pi_p = atan2(E_k+1 - E_k, N_k+1 - N_k)`` and

    s   =  (x - N_k) cos pi_p + (y - E_k) sin pi_p     (along-track distance),
    y_e = -(x - N_k) sin pi_p + (y - E_k) cos pi_p     (cross-track error),

``y_e > 0`` when the ship is to starboard of the path (east of a northbound leg).
Guidance laws, with lookahead ``Delta`` (m) and step ``h`` (s):

- LOS on course (proportional): ``chi_d = pi_p - atan(y_e / Delta)``.
- ILOS on heading (Borhaug, Pavlov & Pettersen 2008, CDC):
  ``psi_d = pi_p - atan(Kp (y_e + kappa y_int))`` with ``Kp = 1/Delta`` and
  ``y_int+ = y_int + h Delta y_e / (Delta^2 + (y_e + kappa y_int)^2)``.
- ALOS on heading (Fossen 2023, IEEE TCST 31(6)):
  ``psi_d = pi_p - beta_hat - atan(y_e / Delta)``,
  ``beta_hat+ = beta_hat + h gamma Delta y_e / sqrt(Delta^2 + y_e^2)``.

Waypoints (:class:`WaypointManager`): the active segment switches when the
along-track distance comes within ``radius`` of the segment end (along-track
switching, Fossen 2022), or when the ship enters the circle of acceptance of
radius ``radius`` around the next waypoint. After the last waypoint the ship
keeps following the extension of the last segment (its straight line, beyond
the final waypoint) and :attr:`WaypointManager.finished` is True.

Turns planned from the ship's turning behaviour (:class:`FilletWaypointManager`):
each course change ``theta_k`` at waypoint ``k`` is replaced by a circular arc of
radius ``R`` (the ship's turning radius at the rudder the guidance may use, a
datum of the ship passed in by the caller) tangent to both legs. The arc starts
``R tan(|theta_k|/2)`` before the waypoint; the wheel-over point lies a further
``lead`` m before it (the distance the ship runs while its yaw rate builds up).
The cross-track error is always that to the nearest part of the path: on the
arc, the circle's (curved-path LOS, Fossen 2021, Sec. 12.4.3): with centre
``c``, ``rho = |p - c|`` and the polar angle ``phi = atan2(E - E_c, N - N_c)``,
``y_e = sigma (R - rho)`` (``sigma = +1`` for a turn to starboard, -1 to port).
The path angle previews the path ``lead`` m ahead: it is the tangent of the arc
at the arc angle ``a + lead/R`` (clipped to ``[0, |theta_k|]``), with ``a`` the
arc angle run (``sigma wrap(phi - phi_0)`` from the arc's start ``phi_0``; on the
wheel-over run before the arc, minus the distance still to go over ``R``), so
the commanded course turns continuously from the wheel-over point on and the
turn is begun and ended ``lead`` m early.

Turning within the ship's means (``min_turn_radius`` of :class:`PathFollower`): the
command handed to the autopilot may be limited to the rate of turn ``U / R_min`` of a
steady turn of radius ``R_min`` at the present speed ``U`` (the turning radius at a
rudder well below the limit), so that a path the ship cannot follow at its present
speed leaves a cross-track error for LOS to correct rather than a course error that
holds the rudder at its limit.

Drift lead (``drift_lead`` of :class:`PathFollower`): in a turn the course over ground
lags the heading by the drift angle ``beta`` (the ship's stern swings out), which a
steady turn of curvature ``kappa`` holds at about ``beta = c kappa`` (``c = beta_ss R_ss``
of the ship's turning test, m). A course autopilot whose yaw rate follows the commanded
course rate leaves the course that far behind the command while the drift builds up. With
``c`` given, the rate handed to the autopilot is the commanded course rate plus the rate of
change of ``c chi_d' / U``: the heading is turned ahead of the course by the drift the
commanded turn will build up.

The LOS observer (:class:`LOSObserver`) smooths the commanded angle and gives
its rate: ``chi_hat+ = chi_hat + h (rate_hat + K_f wrap(chi_cmd - chi_hat))``,
with ``rate_hat`` from the dirty derivative ``s / (T_f s + 1)`` of ``chi_hat``
(exact discretisation) saturated at ``rate_max`` (Fossen 2021, Eqs. B.46-B.47;
Fossen 2022 uses ``K_f = 0.2`` and 1 deg/s).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from controllers.autopilot import CourseAutopilot, HeadingAutopilot
from controllers.base import Controller
from controllers.pid import require_positive
from plants.angles import wrap_to_pi
from plants.errors import InputError, ShapeError

__all__ = [
    "los_geometry",
    "WaypointManager",
    "FilletWaypointManager",
    "LOSGuidance",
    "ILOSGuidance",
    "ALOSGuidance",
    "LOSObserver",
    "PathFollower",
    "make_guidance",
    "make_path_follower",
    "waypoints_from",
]


def los_geometry(x: float, y: float, p0: ArrayLike, p1: ArrayLike) -> tuple[float, float, float]:
    """Path angle, along-track distance and cross-track error for one segment.

    Parameters
    ----------
    x, y : float
        Ship position north and east, m.
    p0, p1 : array_like, shape (2,)
        Segment start and end (north, east), m; must differ.

    Returns
    -------
    pi_p : float
        Path-tangential angle, rad, in [-pi, pi).
    s : float
        Along-track distance from ``p0``, m.
    y_e : float
        Cross-track error, m (positive to starboard of the path).

    Examples
    --------
    >>> pi_p, s, ye = los_geometry(3.0, 4.0, [0.0, 0.0], [10.0, 0.0])
    >>> round(pi_p, 6), round(s, 6), round(ye, 6)
    (0.0, 3.0, 4.0)
    """
    a = np.asarray(p0, dtype=float)
    b = np.asarray(p1, dtype=float)
    if a.shape != (2,) or b.shape != (2,):
        raise ShapeError(f"waypoints p0, p1: expected shape (2,), got {a.shape}, {b.shape}")
    d = b - a
    if not np.all(np.isfinite(d)) or math.hypot(d[0], d[1]) == 0.0:
        raise InputError(f"segment {a.tolist()} -> {b.tolist()}: expected distinct finite points")
    return _Segment(float(a[0]), float(a[1]), float(b[0]), float(b[1])).geometry(x, y)


class _Segment:
    """One validated segment with its path angle, cosine and sine precomputed."""

    __slots__ = ("n0", "e0", "pi_p", "c", "s")

    def __init__(self, n0: float, e0: float, n1: float, e1: float) -> None:
        self.n0, self.e0 = n0, e0
        pi_p = math.atan2(e1 - e0, n1 - n0)
        self.c, self.s = math.cos(pi_p), math.sin(pi_p)
        self.pi_p = float(wrap_to_pi(pi_p))

    def geometry(self, x: float, y: float) -> tuple[float, float, float]:
        """``(pi_p, s, y_e)`` of the point ``(x, y)``, rad, m, m."""
        dx, dy = float(x) - self.n0, float(y) - self.e0
        c, s_ = self.c, self.s
        return self.pi_p, dx * c + dy * s_, -dx * s_ + dy * c


class WaypointManager:
    """Active segment of a waypoint list, with switching.

    Parameters
    ----------
    waypoints : array_like, shape (n, 2)
        Waypoints (north, east), m; n >= 2, consecutive points distinct.
    radius : float
        Switching radius, m: along-track distance before a segment end at
        which the next segment becomes active, or the radius of the circle of
        acceptance.
    switching : {"along-track", "circle"}
        Switching rule. ``"circle"`` switches only inside the circle of
        acceptance (a ship passing wide of a waypoint keeps aiming at it);
        ``"along-track"`` switches when ``s >= L_k - radius`` whatever the
        cross-track error (Fossen 2022).

    Attributes
    ----------
    k : int
        Index of the active segment (from ``waypoints[k]`` to ``waypoints[k+1]``).
    finished : bool
        True once the last waypoint has been reached; the last segment's line
        is then followed beyond its end.
    switches : list of float
        Times (s) at which segments were switched.
    """

    def __init__(self, waypoints: ArrayLike, radius: float,
                 switching: str = "along-track") -> None:
        wp = np.asarray(waypoints, dtype=float)
        if wp.ndim != 2 or wp.shape[1] != 2 or wp.shape[0] < 2:
            raise ShapeError(f"waypoints: expected shape (n >= 2, 2), got {wp.shape}")
        if not np.all(np.isfinite(wp)):
            raise InputError("waypoints: expected finite coordinates")
        seg = np.hypot(*np.diff(wp, axis=0).T)
        if np.any(seg == 0.0):
            raise InputError(
                f"waypoints: consecutive points must differ (segment {int(np.argmin(seg))} "
                "has zero length)"
            )
        if switching not in ("along-track", "circle"):
            raise InputError(
                f"switching = {switching!r}: expected 'along-track' or 'circle'"
            )
        self.waypoints: NDArray[np.float64] = wp
        self.lengths = seg
        pts = wp.tolist()
        self._segments = [_Segment(*pts[i], *pts[i + 1]) for i in range(len(pts) - 1)]
        self._lengths = seg.tolist()
        self.radius = require_positive("radius", radius)
        self.switching = switching
        self.reset()

    def reset(self) -> None:
        """Back to the first segment."""
        self.k = 0
        self.finished = False
        self.switches: list[float] = []

    @property
    def n_segments(self) -> int:
        """Number of segments."""
        return len(self.lengths)

    def segment(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Start and end of the active segment, m."""
        return self.waypoints[self.k], self.waypoints[self.k + 1]

    def _reached(self, x: float, y: float, s: float) -> bool:
        if self.switching == "along-track":
            return s >= self._lengths[self.k] - self.radius
        end = self.waypoints[self.k + 1]
        return math.hypot(x - end[0], y - end[1]) <= self.radius

    def update(self, x: float, y: float, t: float = math.nan) -> tuple[float, float, float]:
        """Switch if due, then return ``(pi_p, s, y_e)`` of the active segment.

        Several switches may happen in one call (short segments).
        """
        while True:
            pi_p, s, ye = self._segments[self.k].geometry(x, y)
            if self.finished or not self._reached(x, y, s):
                return pi_p, s, ye
            if self.k + 1 < self.n_segments:
                self.k += 1
                self.switches.append(float(t))
            else:
                self.finished = True
                self.switches.append(float(t))


class FilletWaypointManager(WaypointManager):
    """Waypoints joined by circular arcs of the ship's turning radius (curved-path LOS).

    The path is the polyline with each corner replaced by the arc of radius
    ``turn_radius`` tangent to both legs. The arc of corner ``k`` (at waypoint
    ``k + 1``) becomes active at the wheel-over point, ``lead`` m of along-track
    distance before the arc's start, and stays active until the ship passes the
    normal to the next leg through the arc's end; :attr:`k` is then already the
    next leg (the leg the turn leads onto). The last waypoint is reached, as in
    :class:`WaypointManager`, ``radius`` m of along-track distance before it.

    Parameters
    ----------
    waypoints : array_like, shape (n, 2)
        Waypoints (north, east), m.
    radius : float
        Along-track distance before the final waypoint at which it counts as
        reached, m (> 0).
    turn_radius : float
        Arc radius, m (> 0): the turning radius the ship achieves with the rudder
        the guidance may use.
    lead : float or sequence of float
        Wheel-over distance before each arc, m (>= 0): one for every corner, or one
        per corner (``n - 2`` values, in the order of the waypoints).
    ramp : float or sequence of float
        Distance over which the commanded rate of turn rises from 0 to U/R at the
        start of a turn and falls back to 0 at its end, m (0 <= ramp <= 2 lead, the
        smallest lead; 0: a step): one for every corner, or one per corner (each within
        twice its own lead). A command whose rate rises over ``ramp`` runs, once
        at the full rate, on the circle entered ``ramp / 2`` after the wheel-over point:
        with ``ramp <= 2 lead`` that circle starts no later than the arc. A ramp longer
        than the arc (``R |theta|``) is cut to it: the rate then rises to U/R over the
        arc's length and falls at once (a triangle).

    Attributes
    ----------
    on_arc : bool
        True while an arc is active.
    turn_sign : float
        +1 (starboard) or -1 (port) on an arc, 0 on a leg.

    Raises
    ------
    InputError
        Non-positive radius, negative lead, or arcs (with their lead) that do not
        fit on a leg.

    Examples
    --------
    >>> m = FilletWaypointManager([(0, 0), (1000, 0), (1000, 1000)], radius=50.0,
    ...                           turn_radius=200.0, lead=0.0)
    >>> _ = m.update(700.0, 0.0)
    >>> m.on_arc, m.k
    (False, 0)
    >>> pi_p, s, ye = m.update(850.0, 0.0)  # 50 m past the arc's start (800, 0)
    >>> m.on_arc, m.k, round(ye, 3)        # centre (800, 200): rho = 206.155 m, outside
    (True, 1, -6.155)
    >>> round(math.degrees(pi_p), 3)       # tangent at the polar angle atan(50/200) on
    14.036
    """

    def __init__(self, waypoints: ArrayLike, radius: float, turn_radius: float,
                 lead: float | Sequence[float] = 0.0,
                 ramp: float | Sequence[float] = 0.0) -> None:
        super().__init__(waypoints, radius, "along-track")
        self.turn_radius = require_positive("turn_radius", turn_radius)
        n_seg = self.n_segments
        leads = [float(v) for v in np.atleast_1d(np.asarray(lead, dtype=float))]
        if len(leads) == 1:
            leads = leads * max(1, n_seg - 1)
        if len(leads) != max(1, n_seg - 1):
            raise InputError(f"lead = {lead!r}: expected one distance or one per corner "
                             f"({n_seg - 1} values), m")
        for v in leads:
            if not (math.isfinite(v) and v >= 0.0):
                raise InputError(f"lead = {lead!r}: expected finite distances >= 0 m")
        #: wheel-over distance per corner, m (corner k at waypoint k + 1)
        self.leads = leads
        self.lead = max(leads)
        ramps = [float(v) for v in np.atleast_1d(np.asarray(ramp, dtype=float))]
        if len(ramps) == 1:
            if not (math.isfinite(ramps[0]) and 0.0 <= ramps[0] <= 2.0 * min(leads)):
                raise InputError(f"ramp = {ramp!r}: expected a finite distance in [0, 2 lead "
                                 f"= {2.0 * min(leads):g}] m")
            ramps = ramps * len(leads)
        if len(ramps) != len(leads):
            raise InputError(f"ramp = {ramp!r}: expected one distance or one per corner "
                             f"({len(leads)} values), m")
        for j, (v, ld) in enumerate(zip(ramps, leads, strict=True)):
            if not (math.isfinite(v) and 0.0 <= v <= 2.0 * ld + 1e-9):
                raise InputError(f"ramp = {ramp!r}: corner {j}: expected a finite distance in "
                                 f"[0, 2 lead = {2.0 * ld:g}] m")
        #: ramp per corner, m (corner k at waypoint k + 1)
        self.ramps = ramps
        self.ramp = max(ramps)
        wp = self.waypoints
        # per corner: (N_c, E_c, sigma, tangent distance, phi_0, sweep) or None
        self._arcs: list[tuple[float, float, float, float, float, float] | None] = []
        tang = np.zeros(n_seg + 1)
        for j in range(1, n_seg):
            a, b, c = wp[j - 1], wp[j], wp[j + 1]
            u1 = (b - a) / self.lengths[j - 1]
            u2 = (c - b) / self.lengths[j]
            theta = math.atan2(u1[0] * u2[1] - u1[1] * u2[0], float(u1 @ u2))
            if abs(theta) < 1e-9:
                self._arcs.append(None)
                continue
            sigma = 1.0 if theta > 0 else -1.0
            tdist = self.turn_radius * math.tan(abs(theta) / 2.0)
            tang[j] = tdist
            start = b - u1 * tdist
            normal = sigma * np.array([-u1[1], u1[0]])  # towards the inside of the turn
            centre = start + normal * self.turn_radius
            phi0 = math.atan2(start[1] - centre[1], start[0] - centre[0])
            self._arcs.append((float(centre[0]), float(centre[1]), sigma, float(tdist), phi0,
                               abs(theta)))
        for j in range(n_seg):
            lead_j = self.leads[j] if j + 1 < n_seg else 0.0
            need = tang[j] + tang[j + 1] + lead_j
            if need > self.lengths[j]:
                raise InputError(
                    f"turn_radius = {self.turn_radius:g} m, lead = {lead_j:g} m: the arcs "
                    f"need {need:.1f} m of leg {j} ({self.lengths[j]:.1f} m long); expected a "
                    "smaller turn radius or longer legs")
        self._tang = tang

    def path_polyline(self, arc_step: float = math.radians(0.5)) -> NDArray[np.float64]:
        """The path flown: the legs with each corner replaced by its arc, as vertices.

        Parameters
        ----------
        arc_step : float, optional
            Largest angle between arc vertices, rad (default 0.5 deg: the chord of an
            arc of radius R departs from it by at most ``R (1 - cos(arc_step / 2))``,
            1e-5 R).

        Returns
        -------
        ndarray, shape (n, 2)
            Vertices (north, east), m, from the first waypoint to the last.
        """
        wp = self.waypoints
        pts = [wp[0]]
        for j, arc in enumerate(self._arcs, start=1):
            if arc is None:
                pts.append(wp[j])
                continue
            nc, ec, sigma, _, phi0, sweep = arc
            n = max(1, math.ceil(sweep / arc_step))
            for a in np.linspace(0.0, sweep, n + 1):
                phi = phi0 + sigma * a
                pts.append(np.array([nc + self.turn_radius * math.cos(phi),
                                     ec + self.turn_radius * math.sin(phi)]))
        pts.append(wp[-1])
        return np.asarray(pts, dtype=float)

    def _preview_angle(self, run: float, sweep: float, corner: int | None = None) -> float:
        """Commanded arc angle, rad, after ``run`` m of path from the wheel-over point.

        ``run / R`` clipped to ``[0, sweep]``; with a ``ramp`` ``l`` (the corner's, else
        the largest) the rate of turn of the command rises linearly from 0 to 1/R over
        the first ``l`` m and falls back to 0 over the last ``l`` m (the total turn stays
        ``sweep``).
        """
        R = self.turn_radius
        ramp = min(self.ramp if corner is None else self.ramps[corner], R * sweep)
        if ramp <= 0.0:
            return max(0.0, min(run / R, sweep))
        end = R * sweep + ramp
        if run <= 0.0:
            return 0.0
        if run < ramp:
            return run * run / (2.0 * R * ramp)
        if run <= end - ramp:
            return (run - 0.5 * ramp) / R
        if run < end:
            return sweep - (end - run) ** 2 / (2.0 * R * ramp)
        return sweep

    def reset(self) -> None:
        """Back to the first leg."""
        super().reset()
        self.on_arc = False
        self.turn_sign = 0.0

    def update(self, x: float, y: float, t: float = math.nan) -> tuple[float, float, float]:
        """Switch if due, then return ``(pi_p, s, y_e)`` of the active leg or arc.

        On an arc ``s`` is the along-track distance on the leg the arc leads onto
        (negative until the arc ends).
        """
        while True:
            if self.on_arc:
                arc = self._arcs[self.k - 1]
                assert arc is not None
                nc, ec, sigma, tdist, phi0, sweep = arc
                _, s_next, _ = self._segments[self.k].geometry(x, y)
                if s_next < tdist:
                    R = self.turn_radius
                    lead = self.leads[self.k - 1]
                    _, s_prev, ye_prev = self._segments[self.k - 1].geometry(x, y)
                    to_start = self._lengths[self.k - 1] - tdist - s_prev
                    if to_start > 0.0:  # wheel-over run: still on the leg, previewing the arc
                        run, ye = lead - to_start, ye_prev
                    else:
                        rho = math.hypot(x - nc, y - ec)
                        a = sigma * float(wrap_to_pi(math.atan2(y - ec, x - nc) - phi0))
                        run, ye = lead + R * a, sigma * (R - rho)
                    a = self._preview_angle(run, sweep, self.k - 1)
                    pi_p = float(wrap_to_pi(phi0 + sigma * (a + math.pi / 2.0)))
                    return pi_p, s_next - tdist, ye
                self.on_arc = False
                self.turn_sign = 0.0
                continue
            pi_p, s, ye = self._segments[self.k].geometry(x, y)
            if self.finished:
                return pi_p, s, ye
            last = self.k + 1 >= self.n_segments
            if last:
                if s < self._lengths[self.k] - self.radius:
                    return pi_p, s, ye
                self.finished = True
                self.switches.append(float(t))
                return pi_p, s, ye
            arc = self._arcs[self.k]
            end = self._lengths[self.k] - (0.0 if arc is None else arc[3] + self.leads[self.k])
            if s < end:
                return pi_p, s, ye
            self.k += 1
            self.switches.append(float(t))
            if arc is not None:
                self.on_arc = True
                self.turn_sign = arc[2]


class LOSGuidance:
    """Proportional LOS on course: ``chi_d = pi_p - atan(y_e / Delta)``.

    Parameters
    ----------
    delta : float
        Lookahead distance Delta, m (> 0).
    """

    output = "chi_d"

    def __init__(self, delta: float) -> None:
        self.delta = require_positive("delta", delta)

    def reset(self) -> None:
        """No internal state."""

    def command(self, pi_p: float, y_e: float, h: float) -> float:
        """Desired course, rad (``h`` unused)."""
        return float(wrap_to_pi(pi_p - math.atan(y_e / self.delta)))

    def state(self) -> dict[str, float]:
        """Internal state for logging."""
        return {}


class _StatefulLOS(LOSGuidance):
    """A LOS law on heading with one internal state (attribute ``_state``), zeroed by reset."""

    output = "psi_d"
    _state = ""

    def reset(self) -> None:
        """Zero the internal state."""
        setattr(self, self._state, 0.0)

    def state(self) -> dict[str, float]:
        """The internal state by name, for logging."""
        return {self._state: getattr(self, self._state)}


class ILOSGuidance(_StatefulLOS):
    """Integral LOS on heading (Borhaug, Pavlov & Pettersen 2008).

    ``psi_d = pi_p - atan(Kp (y_e + kappa y_int))``, ``Kp = 1/Delta``,
    ``y_int+ = y_int + h Delta y_e / (Delta^2 + (y_e + kappa y_int)^2)``.

    Parameters
    ----------
    delta : float
        Lookahead distance, m.
    kappa : float
        Integral gain (dimensionless, > 0).
    """

    _state = "y_int"

    def __init__(self, delta: float, kappa: float) -> None:
        super().__init__(delta)
        self.kappa = require_positive("kappa", kappa)
        self.y_int = 0.0

    def command(self, pi_p: float, y_e: float, h: float) -> float:
        """Desired heading, rad; advances ``y_int`` by one step of ``h`` s."""
        D = self.delta
        arg = y_e + self.kappa * self.y_int
        psi_d = float(wrap_to_pi(pi_p - math.atan(arg / D)))
        self.y_int += h * D * y_e / (D**2 + arg**2)
        return psi_d


class ALOSGuidance(_StatefulLOS):
    """Adaptive LOS on heading (Fossen 2023, IEEE TCST 31(6)).

    ``psi_d = pi_p - beta_hat - atan(y_e / Delta)``,
    ``beta_hat+ = beta_hat + h gamma Delta y_e / sqrt(Delta^2 + y_e^2)``:
    ``beta_hat`` estimates the crab (drift) angle.

    Parameters
    ----------
    delta : float
        Lookahead distance, m.
    gamma : float
        Adaptation gain, rad/(m s) scale (> 0, about 0.001).
    """

    _state = "beta_hat"

    def __init__(self, delta: float, gamma: float = 0.001) -> None:
        super().__init__(delta)
        self.gamma = require_positive("gamma", gamma)
        self.beta_hat = 0.0

    def command(self, pi_p: float, y_e: float, h: float) -> float:
        """Desired heading, rad; advances ``beta_hat`` by one step of ``h`` s."""
        D = self.delta
        psi_d = float(wrap_to_pi(pi_p - self.beta_hat - math.atan(y_e / D)))
        self.beta_hat += h * self.gamma * D * y_e / math.sqrt(D**2 + y_e**2)
        return psi_d


class LOSObserver:
    """Smooths a LOS command and estimates its rate.

    ``a+ = a + h (w + K_f wrap(a_cmd - a))``; ``w = wrap(a - xi) / T_f`` with
    ``xi+ = xi + (1 - exp(-h/T_f)) wrap(a - xi)`` (the dirty derivative
    ``s/(T_f s + 1)``, exact discretisation), saturated at ``rate_max``.

    Parameters
    ----------
    K_f : float
        Observer gain, 1/s (Fossen 2022: 0.2).
    T_f : float or None
        Time constant of the derivative filter, s; None gives ``1/K_f``.
    rate_max : float
        Rate saturation, rad/s (Fossen 2022: 1 deg/s).
    """

    def __init__(self, K_f: float = 0.2, T_f: float | None = None,
                 rate_max: float = math.radians(1.0)) -> None:
        self.K_f = require_positive("K_f", K_f)
        self.T_f = 1.0 / self.K_f if T_f is None else require_positive("T_f", T_f)
        self.rate_max = require_positive("rate_max", rate_max)
        self.angle = 0.0
        self.rate = 0.0
        self._xi = 0.0
        self._a_key, self._a = (math.nan, math.nan), math.nan  # 1 - exp(-h/T_f), last (h, T_f)

    def reset(self, angle: float, rate: float = 0.0) -> None:
        """Start at ``angle`` rad with rate ``rate`` rad/s."""
        self.angle = float(wrap_to_pi(angle))
        self.rate = float(rate)
        self._xi = float(wrap_to_pi(self.angle - self.T_f * self.rate))

    def step(self, command: float, h: float) -> tuple[float, float]:
        """Advance ``h`` s towards ``command`` rad; returns ``(angle, rate)`` (rad, rad/s)."""
        if h <= 0.0:
            return self.angle, self.rate
        self.angle = float(wrap_to_pi(
            self.angle + h * (self.rate + self.K_f * float(wrap_to_pi(command - self.angle)))))
        if (h, self.T_f) != self._a_key:
            self._a_key, self._a = (h, self.T_f), 1.0 - math.exp(-h / self.T_f)
        a = self._a
        self._xi = float(wrap_to_pi(self._xi + a * float(wrap_to_pi(self.angle - self._xi))))
        w = float(wrap_to_pi(self.angle - self._xi)) / self.T_f
        self.rate = max(-self.rate_max, min(self.rate_max, w))
        return self.angle, self.rate

    def restore(self, angle: float, rate: float, xi: float, h: float | None) -> None:
        """Set the state a loop that ran this observer elsewhere (the workbench's compiled
        tick) reached, as :meth:`step` would have left it.

        Parameters
        ----------
        angle, rate : float
            Smoothed angle (rad) and its rate (rad/s).
        xi : float
            State of the derivative filter, rad.
        h : float or None
            The last step's length, s (its filter factor is kept for the next step of
            that length; None: no step since the reset, the factor stays).
        """
        self.angle, self.rate, self._xi = float(angle), float(rate), float(xi)
        if h is not None:
            self._a_key, self._a = (float(h), self.T_f), 1.0 - math.exp(-float(h) / self.T_f)


class PathFollower(Controller):
    """Waypoint path following: guidance law + LOS observer + Nomoto autopilot.

    Each step: the waypoint manager gives ``(pi_p, y_e)`` of the active
    segment at the estimated position; the guidance law gives the desired
    course (LOS) or heading (ILOS, ALOS); the LOS observer smooths it and
    gives its rate; the autopilot (a :class:`~controllers.autopilot.CourseAutopilot`
    for LOS, a :class:`~controllers.autopilot.HeadingAutopilot` for ILOS/ALOS)
    turns it into a rudder command.

    Parameters
    ----------
    waypoints : WaypointManager
        The path.
    guidance : LOSGuidance
        LOS, ILOS or ALOS law; its ``output`` (``chi_d`` or ``psi_d``) must
        match the autopilot.
    autopilot : HeadingAutopilot or CourseAutopilot
        Inner loop.
    observer : LOSObserver or None
        Smoothing of the command; None passes it through with zero rate.
    h : float
        Nominal sample time, s.
    min_turn_radius : float or None
        With a value (m, > 0) the command handed to the autopilot turns no faster than
        ``U / min_turn_radius`` (``U``: the estimate's ``sog``, m/s), and its rate is
        clipped to that: the path is then asked only for turning that the ship makes
        with the rudder whose steady turning radius this is, leaving the rest of the
        rudder to the feedback. None: no limit.
    drift_lead : float or None
        ``c``, m (> 0): the drift angle per unit path curvature of a steady turn
        (``beta_ss R_ss`` of the ship's turning test, rad m); the course rate handed to
        a course autopilot gets ``d(c chi_d' / U)/dt`` added (module docstring). None:
        no drift lead.
    avoidance : AvoidanceLayer, optional
        Collision avoidance (:mod:`controllers.colav.base`) asked between guidance and
        the LOS observer every ``1 / avoidance.rate_hz`` s with the tracks
        ``reference["tracks"]`` and the nominal ``{"course": guidance command,
        "speed": reference speed or speed}``; its answer is held as a course offset
        from the guidance command and a speed ratio until the next decision (for
        ILOS/ALOS the offset acts on the desired heading).
    propeller : (str, float), optional
        The propeller input and its rpm at the nominal speed (the straight run): with
        an avoidance layer the path follower then also commands ``rpm * ratio``.
    speed : float, optional
        Nominal speed, m/s, when the reference has no ``speed``.
    """

    def __init__(self, waypoints: WaypointManager, guidance: LOSGuidance,
                 autopilot: HeadingAutopilot | CourseAutopilot,
                 observer: LOSObserver | None = None, h: float = 0.1,
                 min_turn_radius: float | None = None, avoidance: Any = None,
                 propeller: tuple[str, float] | None = None,
                 speed: float | None = None, drift_lead: float | None = None) -> None:
        self.min_turn_radius = (None if min_turn_radius is None
                                else require_positive("min_turn_radius", min_turn_radius))
        self.drift_lead = (None if drift_lead is None
                           else require_positive("drift_lead", drift_lead))
        want = "chi_d" if isinstance(autopilot, CourseAutopilot) else "psi_d"
        if guidance.output != want:
            raise InputError(
                f"guidance {type(guidance).__name__} gives {guidance.output!r} but autopilot "
                f"{type(autopilot).__name__} expects {want!r}"
            )
        self.wpm = waypoints
        self.guidance = guidance
        self.autopilot = autopilot
        self.observer = observer
        self.h = require_positive("h", h)
        self.commands = autopilot.commands
        self.avoidance = None
        self._return_angle: float | None = None
        self.propeller: tuple[str, float] | None = None
        self.speed = None if speed is None else float(speed)
        if avoidance is not None:
            self.attach_avoidance(avoidance, propeller, speed)
        self.reset()

    def attach_avoidance(self, layer: Any, propeller: tuple[str, float] | None = None,
                         speed: float | None = None) -> None:
        """Put an avoidance layer between guidance and autopilot (class docstring)."""
        from controllers.colav.base import check_layer

        self.avoidance = check_layer(layer)
        ra = getattr(layer, "return_angle", None)
        self._return_angle = None if ra is None or not float(ra) > 0.0 else float(ra)
        if propeller is not None:
            name, rpm = str(propeller[0]), float(propeller[1])
            if not math.isfinite(rpm):
                raise InputError(f"propeller rpm = {rpm!r}: expected a finite number")
            self.propeller = (name, rpm)
            self.commands = tuple(self.autopilot.commands) + (name,)
        if speed is not None:
            self.speed = require_positive("speed", speed)

    def reset(self) -> None:
        """Restart at the first segment with fresh guidance and autopilot state."""
        self.wpm.reset()
        self.guidance.reset()
        self.autopilot.reset()
        self._t_last: float | None = None
        self._obs_started = False
        self._diag: dict[str, float] = {}
        self._ap_names: dict[str, str] = {}  # autopilot diagnostic -> "ap_" name
        self._limited: float | None = None
        self._drift: float | None = None  # drift angle the command asks for, rad
        self._colav_k = 0
        self._colav_hold = (0.0, 1.0)  # course offset, rad; speed ratio
        self._colav_away = False  # avoiding, or back from it and still off the path
        self._colav_ye = 0.0  # |cross-track error| at the last step, m
        self._colav_back = False  # |y_e| has been closing since the layer let go
        if self.avoidance is not None:
            self.avoidance.reset()

    def _avoid(self, t: float, estimate: Mapping[str, float], reference: Mapping[str, Any],
               cmd: float) -> float:
        """The guidance command with the avoidance layer's offset (held between decisions)."""
        from controllers.colav.base import check_decision

        layer = self.avoidance
        assert layer is not None
        speed = float(reference.get("speed", self.speed if self.speed is not None else
                                    estimate.get("sog", 0.0)))
        period = 1.0 / float(layer.rate_hz)
        if float(t) >= self._colav_k * period - 1e-9:
            self._colav_k = int(math.floor(float(t) / period + 1e-9)) + 1
            own = dict(estimate)
            if "sog" not in own and "u" in own:
                own["sog"] = math.hypot(own["u"], own.get("v", 0.0))
            if "cog" not in own and "psi" in own:
                own["cog"] = own["psi"] + (math.atan2(own.get("v", 0.0), own["u"])
                                           if "u" in own else 0.0)
            course, spd = check_decision(layer.decide(float(t), own, reference.get(
                "tracks", []), {"course": cmd, "speed": speed}), type(layer).__name__)
            self._colav_hold = (float(wrap_to_pi(course - cmd)),
                                spd / speed if speed > 0.0 else 1.0)
        return float(wrap_to_pi(cmd + self._colav_hold[0]))

    def step(self, t: float, estimate: Mapping[str, float],
             reference: Mapping[str, Any] | None = None) -> dict[str, float]:
        """One sample: needs ``x``, ``y`` (m) and what the autopilot reads.

        Parameters
        ----------
        t : float
            Time, s.
        estimate : mapping
            ``x``, ``y`` (m), and ``psi``/``r`` or ``cog``/``course_rate``.
        reference : mapping, optional
            The path is the reference; with an avoidance layer its ``tracks`` (list of
            target tracks) and ``speed`` (m/s) are read.

        Returns
        -------
        dict
            Rudder command by input name, rad.
        """
        h = self.h if self._t_last is None else max(0.0, float(t) - self._t_last)
        self._t_last = float(t)
        try:
            x, y = float(estimate["x"]), float(estimate["y"])
        except KeyError:
            raise InputError(f"estimate needs 'x' and 'y'; keys: {sorted(estimate)}") from None
        k_before = self.wpm.k
        pi_p, s, ye = self.wpm.update(x, y, t)
        # ILOS/ALOS: the integral state must not integrate a deliberate avoidance (the
        # cross-track error is no drift): frozen while the layer holds an offset or a
        # speed change, and after it until the return to the path is over: within the
        # lookahead and |y_e| closing at less than 1 % of the speed (what is left then is
        # the drift's steady offset, which the integral is there to remove)
        state = getattr(self.guidance, "_state", None) if self.avoidance is not None else None
        if self.avoidance is not None:
            closing = (self._colav_ye - abs(ye)) / h if h > 0.0 else math.inf
            self._colav_ye = abs(ye)
            slow = 0.01 * abs(float(estimate.get("sog", estimate.get("u", 0.0))))
            delta = float(getattr(self.guidance, "delta", math.inf))
            if self._colav_hold != (0.0, 1.0):
                self._colav_away, self._colav_back = True, False
            elif self._colav_away:
                self._colav_back = self._colav_back or closing > slow  # on the way back
                if abs(ye) < delta and closing < slow and (self._colav_back
                                                            or abs(ye) < 0.01 * delta):
                    self._colav_away = False
        frozen = getattr(self.guidance, state) if state is not None and self._colav_away \
            else None
        cmd = self.guidance.command(pi_p, ye, h)
        if state is not None and frozen is not None:
            setattr(self.guidance, state, frozen)
        if self._colav_away and self._return_angle is not None:
            # away from the path because of an avoidance: the guidance's intercept angle
            # limited to the layer's return_angle (the route is regained on a shallow
            # intercept, not on the lookahead's up to 90 deg)
            a = self._return_angle
            cmd = float(wrap_to_pi(pi_p + max(-a, min(a, float(wrap_to_pi(cmd - pi_p))))))
        if self.avoidance is not None:
            cmd = self._avoid(t, estimate, reference or {}, cmd)
        key = self.guidance.output
        rate_key = "chi_d_rate" if key == "chi_d" else "r_d"
        if self.observer is None:
            ref = {key: cmd, rate_key: 0.0}
        else:
            if not self._obs_started:
                self.observer.reset(cmd)
                self._obs_started = True
                a, w = self.observer.angle, self.observer.rate
            else:
                a, w = self.observer.step(cmd, h)
            ref = {key: a, rate_key: w}
        if self.min_turn_radius is not None:
            ref = self._rate_limited(ref, key, rate_key, estimate, h)
        if self.drift_lead is not None and key == "chi_d":
            ref = self._drift_led(ref, rate_key, estimate, h)
        out = self.autopilot.step(t, estimate, ref)
        self._diag = {
            "cross_track": ye,
            "along_track": s,
            "path_angle": pi_p,
            "segment": float(self.wpm.k),
            "switched": float(self.wpm.k != k_before),
            "finished": float(self.wpm.finished),
            "turn": float(getattr(self.wpm, "turn_sign", 0.0)),
            "turn_radius": float(getattr(self.wpm, "turn_radius", 0.0)),
            f"{key}_los": cmd,
            key: ref[key],
            rate_key: ref[rate_key],
            **self.guidance.state(),
        }
        names = self._ap_names
        for k, v in self.autopilot.diagnostics().items():
            name = names.get(k)
            if name is None:
                name = names[k] = "ap_" + k
            self._diag[name] = v
        if self.avoidance is not None:
            self._diag["colav_course_offset"], self._diag["colav_speed_ratio"] = \
                self._colav_hold
            diag = getattr(self.avoidance, "diagnostics", None)
            if callable(diag):
                self._diag.update(diag())
            if self.propeller is not None:
                out = {**out, self.propeller[0]: self.propeller[1] * self._colav_hold[1]}
        return out

    def restore(self, t: float, diagnostics: Mapping[str, float], limited: float | None,
                drift: float | None) -> None:
        """Set the memory of the last sample a loop that ran this law elsewhere (the
        workbench's compiled tick) reached; the waypoint manager, guidance, LOS observer
        and autopilot keep theirs (restore the autopilot first: its diagnostics' names
        are taken from it).

        Parameters
        ----------
        t : float
            Time of the last sample, s.
        diagnostics : mapping
            Its diagnostics (:meth:`diagnostics`).
        limited : float or None
            The rate-limited command, rad (None: no ``min_turn_radius``).
        drift : float or None
            The drift angle the command asked for, rad (None: no ``drift_lead``).
        """
        self._t_last = float(t)
        self._obs_started = self.observer is not None
        self._diag = dict(diagnostics)
        self._ap_names = {k: "ap_" + k for k in self.autopilot.diagnostics()}
        self._limited = None if limited is None else float(limited)
        self._drift = None if drift is None else float(drift)

    def _rate_limited(self, ref: dict[str, float], key: str, rate_key: str,
                      estimate: Mapping[str, float], h: float) -> dict[str, float]:
        """The command with its rate of turn limited to ``U / min_turn_radius``, rad, rad/s.

        The limited angle moves towards the smoothed command by at most ``h U / R_min``
        per step (``U``: the estimated speed over ground), and the rate fed forward is
        clipped to ``U / R_min``.
        """
        assert self.min_turn_radius is not None
        try:
            U = float(estimate["sog"])
        except KeyError:
            raise InputError("min_turn_radius needs the speed over ground 'sog' (m/s) in the "
                             f"estimate; keys: {sorted(estimate)}") from None
        if not math.isfinite(U):
            raise InputError(f"estimate sog = {U!r}: expected a finite speed, m/s")
        r_max = abs(U) / self.min_turn_radius
        prev = self._limited
        if prev is None:
            self._limited = ref[key]
            return {key: ref[key], rate_key: max(-r_max, min(r_max, ref[rate_key]))}
        step = max(-r_max * h, min(r_max * h, float(wrap_to_pi(ref[key] - prev))))
        self._limited = float(wrap_to_pi(prev + step))
        return {key: self._limited, rate_key: max(-r_max, min(r_max, ref[rate_key]))}

    def _drift_led(self, ref: dict[str, float], rate_key: str,
                   estimate: Mapping[str, float], h: float) -> dict[str, float]:
        """The command with the drift angle's rate added to its course rate, rad/s.

        ``beta = c chi_d' / U`` (``U``: the estimate's ``sog``, else ``u``); the rate
        handed on is ``chi_d' + (beta - beta_prev) / h`` (the first step adds nothing).
        """
        assert self.drift_lead is not None
        U = float(estimate.get("sog", estimate.get("u", math.nan)))
        if not (math.isfinite(U) and U > 0.0):
            raise InputError(f"drift_lead needs a finite speed over ground 'sog' > 0 (m/s) in "
                             f"the estimate; got {U!r}")
        beta = self.drift_lead * ref[rate_key] / U
        prev, self._drift = self._drift, beta
        if prev is None or h <= 0.0:
            return ref
        return {**ref, rate_key: ref[rate_key] + (beta - prev) / h}

    def diagnostics(self) -> dict[str, float]:
        """Cross-track and along-track distance (m), path angle, commands (rad), segment."""
        return dict(self._diag)


def make_guidance(kind: str, delta: float, kappa: float | None = None,
                  gamma: float | None = None) -> LOSGuidance:
    """Guidance law by name: ``"los"``, ``"ilos"`` (needs ``kappa``) or ``"alos"``."""
    k = kind.lower()
    if k == "los":
        return LOSGuidance(delta)
    if k == "ilos":
        if kappa is None:
            raise InputError("guidance 'ilos' needs kappa (> 0)")
        return ILOSGuidance(delta, kappa)
    if k == "alos":
        return ALOSGuidance(delta, 0.001 if gamma is None else gamma)
    raise InputError(f"guidance = {kind!r}: expected 'los', 'ilos' or 'alos'")


def waypoints_from(seq: Sequence[Sequence[float]]) -> NDArray[np.float64]:
    """Waypoint list as an (n, 2) array, validated like :class:`WaypointManager`."""
    return WaypointManager(seq, radius=1.0).waypoints


_LOS_KEYS = {"guidance", "lookahead", "kappa", "gamma", "radius", "switching", "K_f", "T_f",
             "los_rate_max", "observer", "turn_radius", "wheel_over_lead", "turn_rate_ramp",
             "min_turn_radius", "drift_lead"}


def _lead_value(value: Any) -> float | list[float]:
    """``wheel_over_lead`` or ``turn_rate_ramp`` of a table: one distance or one per
    corner, m."""
    if isinstance(value, (list, tuple, np.ndarray)):
        return [float(v) for v in value]
    return float(value)


def make_path_follower(plant: Any, section: Mapping[str, Any], scenario: Any,
                       nomoto: Any = None) -> PathFollower:
    """Factory of ``los`` (LOS/ILOS/ALOS path following) from ``[controller]``.

    Keys: ``guidance`` ("los" on course with a course autopilot, "ilos" or
    "alos" on heading with a heading autopilot; default "los"),
    ``lookahead`` (m, default 3.1 L as in Fossen 2022), ``kappa`` (ILOS),
    ``gamma`` (ALOS, default 0.001), ``radius`` (m, default 2.5 L),
    ``switching`` ("along-track" or "circle"), ``observer`` (bool, default
    True: the LOS observer), ``K_f`` (1/s, default 0.2), ``T_f`` (s),
    ``los_rate_max`` (deg/s, default 1), ``turn_radius`` (m: with it the corners
    become arcs of that radius, :class:`FilletWaypointManager`, and ``radius``
    only marks the final waypoint as reached), ``wheel_over_lead`` (m, default 0,
    with ``turn_radius``; one value, or a list of one per corner),
    ``turn_rate_ramp`` (m, default 0, at most twice the lead; one value, or a list of one
    per corner), ``min_turn_radius`` (m: the
    command's rate of turn limited to ``sog / min_turn_radius``, see
    :class:`PathFollower`), ``drift_lead`` (m, ``beta_ss R_ss``: see :class:`PathFollower`),
    and the autopilot keys of :func:`controllers.autopilot.autopilot_kwargs` (``nomoto``
    supplies K and T when the table gives neither them nor the gains). The waypoints are
    ``[reference] waypoints`` (m, [north, east]).
    """
    from controllers.autopilot import AUTOPILOT_KEYS, autopilot_kwargs

    unknown = set(section) - _LOS_KEYS - AUTOPILOT_KEYS - {"type", "rate_hz"}
    if unknown:
        raise InputError(f"controller (los): unknown key(s) {', '.join(sorted(unknown))}; "
                         f"known: {', '.join(sorted(_LOS_KEYS | AUTOPILOT_KEYS))}")
    ref = getattr(scenario, "data", {}).get("reference", {})
    if "waypoints" not in ref:
        raise InputError("controller (los): the scenario needs [reference] waypoints "
                         "([[north, east], ...] in m)")
    L = float(plant.length)
    wpm: WaypointManager
    if "turn_radius" in section:
        if section.get("switching", "along-track") != "along-track":
            raise InputError(f"controller (los): switching = {section['switching']!r} with "
                             "turn_radius: expected 'along-track' (arcs are entered at the "
                             "wheel-over point)")
        wpm = FilletWaypointManager(ref["waypoints"], float(section.get("radius", 2.5 * L)),
                                    float(section["turn_radius"]),
                                    _lead_value(section.get("wheel_over_lead", 0.0)),
                                    _lead_value(section.get("turn_rate_ramp", 0.0)))
    elif "wheel_over_lead" in section or "turn_rate_ramp" in section:
        raise InputError("controller (los): wheel_over_lead and turn_rate_ramp need "
                         "turn_radius (m)")
    else:
        wpm = WaypointManager(ref["waypoints"], float(section.get("radius", 2.5 * L)),
                              str(section.get("switching", "along-track")))
    kind = str(section.get("guidance", "los"))
    guidance = make_guidance(kind, float(section.get("lookahead", 3.1 * L)),
                             None if "kappa" not in section else float(section["kappa"]),
                             None if "gamma" not in section else float(section["gamma"]))
    ap_kw = autopilot_kwargs(plant, {k: v for k, v in section.items() if k in AUTOPILOT_KEYS
                                     or k == "rate_hz"}, scenario, nomoto)
    ap = CourseAutopilot(**ap_kw) if guidance.output == "chi_d" else HeadingAutopilot(**ap_kw)
    obs = None
    if bool(section.get("observer", True)):
        obs = LOSObserver(float(section.get("K_f", 0.2)),
                          None if "T_f" not in section else float(section["T_f"]),
                          math.radians(float(section.get("los_rate_max", 1.0))))
    return PathFollower(wpm, guidance, ap, obs, h=ap_kw["h"],
                        min_turn_radius=None if "min_turn_radius" not in section
                        else float(section["min_turn_radius"]),
                        drift_lead=None if "drift_lead" not in section
                        else float(section["drift_lead"]))
