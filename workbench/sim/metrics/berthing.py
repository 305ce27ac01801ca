"""Berthing metrics of a closed-loop run (metric set ``berthing``).

Registered in :data:`workbench.sim.components.METRICS`. The berth and the quay come
from the scenario's ``[reference.berth]`` table (``x``, ``y`` m, ``psi`` deg,
``quay`` points m, ``margin`` m, optional ``water_point``), the hull outline
from the plant object that ran (``ctx.plant``, :meth:`plants.core.Plant.outline`),
the NMPC statistics from the controller diagnostics logged as ``diag.solve_time_s``
and ``diag.failures``.
Options from ``[metrics]``: ``position_tolerance`` (m, default 0.02 L),
``heading_tolerance`` (deg, default 2) and ``speed_tolerance`` (m/s, default
0.005): the berthed condition of ``time_to_berth_s``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plants.angles import wrap_to_pi
from plants.errors import InputError
from plants.geometry import Quay
from workbench.sim.metrics.basic import quiet_nonfinite

__all__ = ["berthing", "berth_geometry", "clearance_series", "TimingStats"]

Array = NDArray[np.float64]


def berth_geometry(scenario: Any) -> tuple[Array, Quay]:
    """Berth pose (x m, y m, psi rad) and quay of a scenario's ``[reference.berth]``.

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    pose : ndarray, shape (3,)
    quay : Quay
    """
    b = scenario.data.get("reference", {}).get("berth")
    if b is None:
        raise InputError(f"scenario {scenario.name}: no [reference.berth] table; expected a "
                         "berthing scenario (its berth pose and quay)")
    pose = np.array([float(b["x"]), float(b["y"]), math.radians(float(b["psi"]))])
    quay = Quay(np.asarray(b["quay"], dtype=float), margin=float(b.get("margin", 0.0)),
                water_point=np.asarray(b.get("water_point", pose[:2]), dtype=float))
    return pose, quay


def clearance_series(quay: Quay, outline: Array, x: Array, y: Array, psi: Array) -> Array:
    """Smallest clearance of the hull outline from the quay at every sample, m.

    Parameters
    ----------
    quay : Quay
    outline : ndarray, shape (m, 2)
        Hull polygon, body frame (x forward, y starboard), m.
    x, y, psi : ndarray, shape (n,)
        Pose of the body origin, m, m, rad.

    Returns
    -------
    ndarray, shape (n,)
        Negative values are contact (hull vertex inside the keep-out region).
    """
    if not isinstance(quay, Quay):
        raise InputError(f"quay = {type(quay).__name__} object: expected a plants.geometry.Quay "
                         "(workbench.berth_geometry(scenario)[1])")
    outline, x, y, psi = (np.asarray(a, dtype=float) for a in (outline, x, y, psi))
    if outline.ndim != 2 or outline.shape[1] != 2 or not (x.shape == y.shape == psi.shape) \
            or x.ndim != 1:
        raise InputError(f"outline, x, y, psi: shapes {outline.shape}, {x.shape}, {y.shape}, "
                         f"{psi.shape}; expected (k, 2) and three of (n,)")
    c, s = np.cos(psi)[:, None], np.sin(psi)[:, None]
    px = x[:, None] + c * outline[None, :, 0] - s * outline[None, :, 1]
    py = y[:, None] + s * outline[None, :, 0] + c * outline[None, :, 1]
    pts = np.column_stack([px.ravel(), py.ravel()])
    return quay.clearance(pts).reshape(px.shape).min(axis=1)


class TimingStats(dict):
    """Solve-time statistics ``{"median", "p95", "max"}`` in ms (a JSON object).

    Run summaries keep it as a nested object; campaigns summarise its entries as
    ``solve_time_ms.median`` and so on.
    """


def _stats_ms(values: Array) -> TimingStats:
    v = values[np.isfinite(values)] * 1e3
    if v.size == 0:
        return TimingStats(median=math.nan, p95=math.nan, max=math.nan)
    return TimingStats(median=float(np.median(v)), p95=float(np.percentile(v, 95)),
                       max=float(np.max(v)))


@quiet_nonfinite
def berthing(ctx: Any) -> dict[str, Any]:
    """Final pose error, time to berth, quay clearance, contact and NMPC statistics.

    Returns
    -------
    dict
        ``final_position_error_m`` (midship to berth point at the end),
        ``final_heading_error_deg``, ``final_speed_mps`` (sqrt(u^2 + v^2)),
        ``time_to_berth_s`` (first time from which position, heading and speed
        stay within the tolerances to the end; NaN if never),
        ``min_quay_clearance_m`` (hull outline to quay over the ticks with a
        finite pose; NaN without one), ``contact`` (clearance <= 0 at any such
        tick), ``solve_time_ms`` (``median``, ``p95``, ``max`` over the controller
        samples), ``solver_failures`` (failed or late solves), the fallback
        counts ``fallback_shifted`` (shifted previous plan applied) and
        ``fallback_stop`` (safe stop applied), ``inexact_solves_accepted`` (solves
        stopped short, at an iteration or wall-time cap or by an early-stopped QP,
        whose feasible iterate was used as the plan) and
        ``solver_failures_by_reason`` (failed solves by category:
        ``iteration_cap``, ``wall_time_cap``, ``deadline``, ``infeasible``,
        ``qp_failed``, ``keep_out_violated``, ``evaluation_error``, ``other``).
    """
    log = ctx.log
    pose, quay = berth_geometry(ctx.scenario)
    ship = ctx.plant  # the plant object that ran: its length and hull outline
    L = ship.length
    m = ctx.options
    tol_p = float(m.get("position_tolerance", 0.02 * L))
    tol_h = math.radians(float(m.get("heading_tolerance", 2.0)))
    tol_s = float(m.get("speed_tolerance", 0.005))
    t = log.time
    x, y, psi = log.state("x"), log.state("y"), log.state("psi")
    u, v = log.state("u"), log.state("v")
    pos_err = np.hypot(x - pose[0], y - pose[1])
    head_err = np.abs(np.asarray(wrap_to_pi(psi - pose[2]), dtype=float))
    speed = np.hypot(u, v)
    inside = (pos_err <= tol_p) & (head_err <= tol_h) & (speed <= tol_s)
    if inside.size and inside[-1]:
        outside = np.flatnonzero(~inside)
        k = 0 if outside.size == 0 else int(outside[-1]) + 1
        t_berth = float(t[k])
    else:
        t_berth = math.nan
    outline = np.asarray(ship.outline(), dtype=float)
    clear = clearance_series(quay, outline, x, y, psi)
    clear = clear[np.isfinite(clear)]  # a pose that is not finite has no clearance
    min_clear = float(np.min(clear)) if clear.size else math.nan
    out: dict[str, Any] = {
        "final_position_error_m": float(pos_err[-1]),
        "final_heading_error_deg": float(np.degrees(head_err[-1])),
        "final_speed_mps": float(speed[-1]),
        "time_to_berth_s": t_berth,
        "min_quay_clearance_m": min_clear,
        "contact": bool(min_clear <= 0.0),
    }
    if log.has("diag.solve_time_s"):
        out["solve_time_ms"] = _stats_ms(log.series("diag.solve_time_s"))
    if log.has("diag.failures"):
        f = log.series("diag.failures")
        f = f[np.isfinite(f)]
        out["solver_failures"] = int(f[-1]) if f.size else 0
        for key in ("fallback_shifted", "fallback_stop"):
            out[key] = _last_count(log, f"diag.{key}")
    if log.has("diag.inexact_solves"):
        out["inexact_solves_accepted"] = _last_count(log, "diag.inexact_solves")
        prefix = "diag.failures_"
        out["solver_failures_by_reason"] = {
            name[len(prefix):]: _last_count(log, name) for name in log.names()
            if name.startswith(prefix)}
    return out


def _last_count(log: Any, name: str) -> int:
    """Last finite value of a cumulative counter series (0 if none)."""
    s = log.series(name)
    s = s[np.isfinite(s)]
    return int(s[-1]) if s.size else 0
