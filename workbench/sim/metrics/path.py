"""Path-following metric set ``path`` (registered in :data:`workbench.sim.components.METRICS`).

Definitions (true state of the plant, not the estimate):

- The active leg at each tick is the one the path follower was on
  (``diag.segment``); the cross-track error is the signed distance of the true
  position (plant origin, midship) to that leg's line (Fossen 2021, Sec. 12.4).
- **Path deviation** (whole path): the distance from the true position to the
  nearest point of the waypoint polyline exactly as given (straight legs meeting
  at the waypoints, no rounding of the corners), at every tick from the start
  until the tick the last waypoint is reached (the true position passes the
  normal to the last leg through its end while that leg is active; the whole run
  if it never does: the path follower's own switching radius plays no part).
  A ship that cuts a corner is scored by how far it is from the legs.
  ``path_deviation_rms_m``, ``path_deviation_max_m``: its RMS and
  maximum; ``path_deviation_rms_L``: the RMS over the ship length.
- ``cross_track_rms_m``, ``cross_track_max_m``: RMS and maximum distance of
  the true position to the path the follower flies, over every tick of the run:
  the legs with each corner replaced by the follower's arc (its turn radius as
  it logged it, ``diag.turn_radius``; the polyline as given without arcs), and
  the last leg extended beyond the final waypoint (the follower keeps to that
  line); ``cross_track_rms_L``: that RMS over the ship length. (The distance to
  the infinite line of the active leg is no measure over a whole run: after a
  switch it counts the next leg's line far behind or ahead of the ship.)
- **Steady parts of the legs** (a subset, named ``steady`` in the keys): ticks
  whose true along-track distance from the start of the active leg is at least
  ``settle_distance`` m (``[metrics]`` option; default 5 L) and before the last
  waypoint has been reached. ``cross_track_steady_rms_m``,
  ``cross_track_steady_max_m``: RMS and maximum |y_e| on them;
  ``cross_track_steady_rms_L``: that RMS over the ship length;
  ``steady_fraction``: share of the run's ticks counted.
- ``rudder_saturated_fraction``: share of the run's ticks at which the actual
  rudder angle is at its limit (within 1e-6 rad; the limit is the one the
  run's rudder actuator applied, ``ctx.limits[ctx.rudder]``: ``[actuators.rudder]
  limit`` or the rudder limit of the plant object that ran; the rudder is the
  input ``[actuators.rudder] input`` names, ``delta`` by default).
- ``sog_rms_error_mps``, ``cog_rms_error_deg``: RMS of the observer's SOG and
  COG (``est.sog``, ``est.cog``) against the true ``hypot(u, v)`` and
  ``psi + atan2(v, u)`` over the whole run; with ``estimation_warmup`` s > 0
  (default 0) also ``sog_rms_error_after_warmup_mps`` and
  ``cog_rms_error_after_warmup_deg`` on the ticks after it.
- ``rudder_rate_rms_deg_s``: RMS of the actual rudder rate (finite differences
  of ``act.<rudder>``, ``act.delta`` by default).
- ``legs_completed``: legs whose end was switched past; ``path_finished``:
  the last waypoint was reached.

Non-finite samples (the last row of a diverged run) are left out of every RMS and
maximum (NaN when no sample is finite).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from plants.angles import wrap_to_pi
from workbench.sim.metrics.basic import finite_max, quiet_nonfinite, rudder_input
from workbench.sim.series import forward_fill

__all__ = ["path_following", "cross_track_series", "polyline_distance", "saturated_fraction",
           "flown_path_distance"]


def cross_track_series(x: np.ndarray, y: np.ndarray, segment: np.ndarray,
                       waypoints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Along-track distance and cross-track error to the active leg, m.

    Parameters
    ----------
    x, y : ndarray, shape (n,)
        Positions north and east, m.
    segment : ndarray, shape (n,)
        Index of the active leg (NaN where unknown: the result is NaN).
    waypoints : ndarray, shape (m, 2)
        Waypoints (north, east), m.

    Returns
    -------
    s, y_e : ndarray, shape (n,)
        Along-track distance from the leg start and cross-track error (positive
        to starboard of the leg), m.
    """
    s = np.full(x.shape, np.nan)
    ye = np.full(x.shape, np.nan)
    ok = np.isfinite(segment)
    k = np.where(ok, segment, 0).astype(int)
    k = np.clip(k, 0, len(waypoints) - 2)
    p0 = waypoints[k]
    p1 = waypoints[k + 1]
    ang = np.arctan2(p1[:, 1] - p0[:, 1], p1[:, 0] - p0[:, 0])
    dx, dy = x - p0[:, 0], y - p0[:, 1]
    s[ok] = (dx * np.cos(ang) + dy * np.sin(ang))[ok]
    ye[ok] = (-dx * np.sin(ang) + dy * np.cos(ang))[ok]
    return s, ye


def polyline_distance(x: np.ndarray, y: np.ndarray, waypoints: np.ndarray) -> np.ndarray:
    """Distance of each point to the nearest point of a polyline, m.

    Parameters
    ----------
    x, y : ndarray, shape (n,)
        Positions north and east, m.
    waypoints : ndarray, shape (m, 2)
        Polyline vertices (north, east), m; m >= 2.

    Returns
    -------
    ndarray, shape (n,)
        ``min_k`` of the distance to the closed segment ``k`` (projection clipped
        to the segment ends), m.

    Examples
    --------
    >>> wp = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    >>> polyline_distance(np.array([5.0, 12.0, 8.0]), np.array([-3.0, 5.0, 2.0]), wp).tolist()
    [3.0, 2.0, 2.0]
    """
    wp = np.asarray(waypoints, dtype=float)
    px, py = np.asarray(x, dtype=float)[:, None], np.asarray(y, dtype=float)[:, None]
    a, b = wp[:-1], wp[1:]
    d = b - a
    ll = np.sum(d * d, axis=1)
    ll = np.where(ll > 0.0, ll, 1.0)
    tt = ((px - a[:, 0]) * d[:, 0] + (py - a[:, 1]) * d[:, 1]) / ll
    tt = np.clip(tt, 0.0, 1.0)
    qx, qy = a[:, 0] + tt * d[:, 0], a[:, 1] + tt * d[:, 1]
    return np.asarray(np.min(np.hypot(px - qx, py - qy), axis=1), dtype=float)


def saturated_fraction(ctx: Any) -> float:
    """Share of ticks with the actual rudder at its limit (NaN without a rudder).

    The limits are the saturation the run's rudder actuator applied
    (``ctx.limits[rudder]`` = (lower, upper), rad, ``rudder`` the run's rudder
    input ``ctx.rudder``, ``delta`` by default); a tick counts when
    ``act.<rudder> >= upper - 1e-6`` or ``act.<rudder> <= lower + 1e-6`` rad (for the
    symmetric limits of :func:`workbench.dynamics.actuators.build_actuators`:
    ``|act.<rudder>| >= limit - 1e-6``). Ticks without a finite rudder angle are
    left out of the share.
    """
    log = ctx.log
    rudder = rudder_input(ctx)
    if rudder is None:
        return math.nan
    lo, hi = (float(v) for v in ctx.limits.get(rudder, (-math.inf, math.inf)))
    d = np.asarray(log.series(f"act.{rudder}"), dtype=float)
    d = d[np.isfinite(d)]
    return float(np.mean((d >= hi - 1e-6) | (d <= lo + 1e-6))) if d.size else math.nan


def _logged_turn_radius(log: Any) -> float:
    """The follower's arc radius as it logged it, m (0: no arcs, or not logged)."""
    if not log.has("diag.turn_radius"):
        return 0.0
    r = log.series("diag.turn_radius")
    r = r[np.isfinite(r)]
    return float(r[0]) if r.size else 0.0


def flown_path_distance(x: np.ndarray, y: np.ndarray, waypoints: np.ndarray,
                        turn_radius: float = 0.0, chunk: int = 4096) -> np.ndarray:
    """Distance of each point to the path a waypoint follower flies, m.

    The path: the legs with each corner replaced by the arc of ``turn_radius``
    tangent to both legs (:meth:`controllers.los.FilletWaypointManager.path_polyline`;
    0: the polyline as given), the last leg extended beyond the final waypoint.

    Examples
    --------
    >>> wp = np.array([[0.0, 0.0], [1000.0, 0.0], [1000.0, 1000.0]])
    >>> d = flown_path_distance(np.array([1000.0, 1000.0, 1000.0]), np.array([0.0, 0.0, 1500.0]),
    ...                         wp, 200.0)
    >>> [round(float(v), 2) for v in d]   # corner: R (sqrt 2 - 1); beyond the end: 0
    [82.84, 82.84, 0.0]
    """
    wp = np.asarray(waypoints, dtype=float)
    if turn_radius > 0.0 and len(wp) > 2:
        from controllers.los import FilletWaypointManager

        poly = FilletWaypointManager(wp, 1.0, turn_radius).path_polyline()
    else:
        poly = wp.copy()
    d = poly[-1] - poly[-2]
    ext = poly[-1] + d / max(float(np.hypot(*d)), 1e-9) * 1e7  # the last leg's line ahead
    poly = np.vstack([poly[:-1], ext])
    out = np.empty(x.shape)
    for a in range(0, x.size, chunk):
        out[a:a + chunk] = polyline_distance(x[a:a + chunk], y[a:a + chunk], poly)
    return out


def _rms(a: np.ndarray) -> float:
    a = a[np.isfinite(a)]
    return float(np.sqrt(np.mean(a * a))) if a.size else math.nan


@quiet_nonfinite
def path_following(ctx: Any) -> dict[str, float | bool]:
    """The ``path`` metric set (see the module docstring for the definitions)."""
    log = ctx.log
    ref = ctx.reference
    if ref.get("waypoints") is None or not log.has("diag.segment"):
        return {}
    wp = np.asarray(ref["waypoints"], dtype=float)
    L = ctx.length
    t = log.time
    x, y = log.state("x"), log.state("y")
    seg = log.series("diag.segment").copy()
    # hold the controller's segment between its samples
    forward_fill(seg)
    fin = log.series("diag.finished").copy() if log.has("diag.finished") else np.zeros_like(seg)
    forward_fill(fin, 0.0)
    s, ye = cross_track_series(x, y, seg, wp)
    flown = flown_path_distance(x, y, wp, _logged_turn_radius(log))
    settle = ctx.option("settle_distance", 5.0 * L)
    steady = np.isfinite(ye) & (s >= settle) & (fin < 0.5)
    last_leg = len(wp) - 2
    done = np.flatnonzero((seg == last_leg) & (s >= float(np.hypot(*(wp[-1] - wp[-2])))))
    n_path = int(done[0]) + 1 if done.size else x.size
    dev = polyline_distance(x[:n_path], y[:n_path], wp)
    out: dict[str, float | bool] = {
        "path_deviation_rms_m": _rms(dev),
        "path_deviation_max_m": finite_max(dev),
        "cross_track_rms_m": _rms(flown),
        "cross_track_max_m": finite_max(flown),
        "cross_track_steady_rms_m": _rms(ye[steady]),
        "cross_track_steady_max_m": float(np.max(np.abs(ye[steady]))) if steady.any()
        else math.nan,
        "steady_fraction": float(steady.mean()) if steady.size else 0.0,
        "legs_completed": float(np.nanmax(seg) + (1 if fin[-1] > 0.5 else 0)) if seg.size
        else 0.0,
        "path_finished": bool(fin[-1] > 0.5) if fin.size else False,
    }
    out["path_deviation_rms_L"] = out["path_deviation_rms_m"] / L  # type: ignore[operator]
    out["cross_track_rms_L"] = out["cross_track_rms_m"] / L  # type: ignore[operator]
    out["cross_track_steady_rms_L"] = out["cross_track_steady_rms_m"] / L  # type: ignore[operator]
    warm = ctx.option("estimation_warmup", 0.0)
    u, v, psi = log.state("u"), log.state("v"), log.state("psi")
    after = t >= warm
    if log.has("est.sog"):
        e_sog = log.series("est.sog") - np.hypot(u, v)
        out["sog_rms_error_mps"] = _rms(e_sog)
        if warm > 0:
            out["sog_rms_error_after_warmup_mps"] = _rms(e_sog[after])
    if log.has("est.cog"):
        e_cog = np.asarray(wrap_to_pi(log.series("est.cog") - (psi + np.arctan2(v, u))))
        out["cog_rms_error_deg"] = math.degrees(_rms(e_cog))
        if warm > 0:
            out["cog_rms_error_after_warmup_deg"] = math.degrees(_rms(e_cog[after]))
    rudder = rudder_input(ctx)
    if rudder is not None:
        d = log.series(f"act.{rudder}")
        out["rudder_rate_rms_deg_s"] = math.degrees(_rms(np.diff(d) / np.diff(t)))
        out["rudder_saturated_fraction"] = saturated_fraction(ctx)
    return out
