"""Replay of free-running records: open-loop prediction against what the ship did.

The recorded state at the start time is the initial state; the recorded
propeller revolutions, rudder angle and true wind are fed to the plant, each
held over its sample interval (zero-order hold at the record's 0.1 s); the plant
is integrated with fixed RK4 sub-steps that divide each sample interval, so no
step crosses an input change. Uniformly sampled windows run as one call of the
compiled trajectory kernel (:class:`workbench.dynamics.kernel.TrajectoryKernel`), others
sample by sample; both take the same RK4 steps. The prediction is compared with the record at the
record's own sample times.

Records: FRT-DS-ESSO format (:mod:`workbench.data.records`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plants.angles import wrap_to_pi
from plants.core import Plant, check_number, check_plant
from plants.errors import InputError
from workbench.data.record_checks import (
    REFUSE_FACTOR,
    check_is_record,
    check_record,
    clip_inputs,
)
from workbench.data.records import Record
from workbench.dynamics.integrate import Stepper
from workbench.dynamics.kernel import TrajectoryKernel
from workbench.dynamics.stepsize import STEP_TOLERANCE, start_substeps, substeps_by_accuracy
from workbench.limits import MAX_STEPS, MAX_SUBSTEPS, check_size

__all__ = ["ReplayResult", "replay", "plot_replay", "HORIZONS_S", "REFUSE_FACTOR"]

Array = NDArray[np.float64]

#: Times after the start at which the position error is reported, s.
HORIZONS_S = (10, 30, 60)

_NAV = ("x", "y", "psi", "u", "v", "r")


@dataclass
class ReplayResult:
    """Prediction of a record window and its errors.

    Attributes
    ----------
    ship : str
    record : str
        Record name (file stem).
    t : ndarray, shape (n,)
        Record sample times of the window, s.
    predicted : ndarray, shape (n, 6)
        Predicted x, y [m], psi [rad, wrapped to [-pi, pi)], u, v [m/s], r [rad/s].
    recorded : ndarray, shape (n, 6)
        The record's x, y, psi, u, v, r at the same times.
    metrics : dict
        ``position_error_m`` (dict keyed "10", "30", "60" s where the window
        allows), ``final_position_error_m``, ``heading_error_rms_deg`` and RMS
        errors of u, v [m/s] and r [deg/s].
    settings : dict
        Start, duration, step and sub-steps per sample.
    """

    ship: str
    record: str
    t: Array
    predicted: Array
    recorded: Array
    metrics: dict[str, Any]
    settings: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The CLI document: metrics, settings and the predicted arrays."""
        pred = {"t": self.t}
        for i, name in enumerate(_NAV):
            pred[name] = self.predicted[:, i]
        return {"ship": self.ship, "record": self.record, **self.settings, **self.metrics,
                "predicted": pred}


def _plant_state(plant: Plant, rec: Record, k: int) -> Array:
    """Initial state vector from the record's sample ``k`` (extra states start at 0)."""
    x0 = np.zeros(plant.nx)
    idx = plant.nav_indices()
    for name in ("x", "y", "psi", "r"):
        if name not in idx:
            raise InputError(
                f"ship {plant.name} has no state {name!r}; replay needs x, y, psi and r "
                f"(states: {plant.state_names})"
            )
    for name, i in idx.items():
        x0[i] = float(getattr(rec, name)[k])
    return x0


def replay(
    plant: Plant,
    record: Record,
    start: float | None = None,
    duration: float | None = None,
    h: float | None = None,
    step_tolerance: float = STEP_TOLERANCE,
) -> ReplayResult:
    """Predict a record window open loop from its initial state and recorded inputs.

    Parameters
    ----------
    plant : Plant
        Must have states x, y, psi, r (u, v used where present) and a rudder
        ``delta``; a propeller ``n`` and the wind disturbances are fed when the
        plant has them.
    record : Record
        From :func:`workbench.data.records.read_record`.
    start : float, optional
        Start time in the record, s (default: its first sample).
    duration : float, optional
        Window length, s (default: to the end of the record).
    h : float, optional
        Largest integration step, s; the step used divides the record's sample
        interval. Default: chosen by accuracy, the fewest sub-steps per sample
        (1, 2, 4, ...; at least 2) whose step-doubling error estimate on this
        window (positions per ship length, heading in rad) is within
        ``step_tolerance`` (:func:`workbench.dynamics.stepsize.substeps_by_accuracy`).
    step_tolerance : float
        Tolerance of that estimate (default 1e-3).

    Returns
    -------
    ReplayResult

    Raises
    ------
    InputError
        Window outside the record, fewer than two samples, a plant without the
        states the comparison needs, or a recorded input beyond twice the ship's
        limit (naming the file's data row). Inputs beyond the limit but within
        that are clipped to it; ``settings["clipped_samples"]`` counts them.
    """
    check_plant(plant)
    check_is_record(record)
    for arg, value in (("start", start), ("duration", duration)):
        if value is not None:
            check_number(value, arg, "s")
    t0 = float(record.t[0]) if start is None else float(start)
    win = record.window(t0, duration)
    n = win.t.size
    if n < 2:
        raise InputError(f"window start = {t0} s, duration = {duration} s holds fewer than "
                         f"two samples of {record.name}")
    if not plant.has_rudder:
        raise InputError(f"ship {plant.name} has no rudder input 'delta'; replay feeds the "
                         "recorded rudder angle")
    clipped = clip_inputs(win, plant)  # the fit's windows clip with the same function
    if h is not None and not (math.isfinite(h) and h > 0):
        raise InputError(f"h = {h!r} s: expected a finite number > 0")
    dts = np.diff(win.t)
    x = _plant_state(plant, win, 0)
    uvec = np.zeros(plant.nu)
    i_d = plant.input_index("delta")
    i_n = plant.input_names.index("n") if "n" in plant.input_names else None
    has_wind = {"wind_speed", "wind_dir"} <= set(plant.disturbance_names)
    if i_n is None:
        # plants without a propeller keep their straight-run value of other inputs
        _, u_trim = plant.straight_run(plant.service_speed)
        uvec[:] = u_trim
    iws = plant.disturbance_names.index("wind_speed") if has_wind else 0
    iwd = plant.disturbance_names.index("wind_dir") if has_wind else 0
    # sub-steps bounded before anything runs: the given step, or the coarse end of the
    # accuracy ladder (equal sub-steps per sample)
    h0 = h if h is not None else float(dts.max()) / start_substeps(plant, float(dts.max()))
    subs = np.maximum(1, np.ceil(dts / h0 - 1e-9)).astype(int)
    if h is None:
        subs[:] = int(subs.max())
    k_big = int(np.argmax(subs))
    check_size(f"record interval {dts[k_big]:g} s at t = {win.t[k_big]:g} s / h = {h0:g} s",
               int(subs[k_big]), MAX_SUBSTEPS, "sub-steps")
    check_size(f"record {record.name}: {n} samples / h = {h0:g} s", float(subs.sum()),
               MAX_STEPS, "sub-steps in all")
    check_record(win, plant, inputs=False)
    U = np.tile(uvec, (n - 1, 1))
    U[:, i_d] = win.delta[:-1]
    if i_n is not None:
        U[:, i_n] = win.n[:-1]
    W = np.zeros((n - 1, plant.nw))
    if has_wind:
        W[:, iws] = win.wind_speed[:-1]
        W[:, iwd] = win.wind_dir[:-1]
    step: dict[str, Any] = {"step_source": "given", "step_error": None, "step_tolerance": None}
    if h is None:
        # sub-steps chosen by accuracy: step doubling on this window's own schedule
        choice, max_sub, X = substeps_by_accuracy(plant, x, U, dts, W, step_tolerance)
        step = {"step_source": "step doubling", **choice.report()}
    else:
        max_sub = int(subs.max())
        if np.all(subs == max_sub):
            # uniform sampling: the whole window in one compiled kernel call (same RK4 steps)
            X = _kernel(plant, max_sub).simulate(x, U, dts, W)
        else:
            X = _step_loop(plant, x, U, W, dts, subs, win)
    bad = np.nonzero(~np.all(np.isfinite(X), axis=1))[0]
    if bad.size:
        raise RuntimeError(f"replay of {record.name} diverged at t = {win.t[bad[0]]:.1f} s "
                           f"(data row {win.file_row(int(bad[0]))})")
    idx = plant.nav_indices()
    pred = np.zeros((n, 6))
    for j, name in enumerate(_NAV):
        if name in idx:
            pred[:, j] = X[:, idx[name]]
        elif name == "u":
            pred[:, j] = plant.service_speed
    pred[:, 2] = wrap_to_pi(pred[:, 2])
    rec = np.column_stack([getattr(win, a) for a in _NAV])
    return ReplayResult(plant.name, record.name, win.t.copy(), pred, rec,
                        _metrics(win.t, pred, rec),
                        {"start_s": float(win.t[0]), "duration_s": float(win.t[-1] - win.t[0]),
                         "h_s": float(dts.max() / max_sub), "substeps": max_sub,
                         "clipped_samples": clipped, **step})


@lru_cache(maxsize=32)
def _kernel(plant: Plant, substeps: int) -> TrajectoryKernel:
    return TrajectoryKernel(plant, substeps=substeps, chunk=100)


def _step_loop(plant: Plant, x: Array, U: Array, W: Array, dts: Array, subs: NDArray[np.int_],
               win: Record) -> Array:
    """Per-sample loop of the stepper (non-uniform sampling: sub-steps vary per sample)."""
    stepper = Stepper(plant)
    X = np.empty((dts.size + 1, plant.nx))
    X[0] = x
    x = x.copy()
    xn = np.empty(plant.nx)
    for k in range(dts.size):
        hk = dts[k] / subs[k]
        for _ in range(int(subs[k])):
            stepper.step_into(x, U[k], W[k], hk, xn)
            x, xn = xn, x
        if not np.all(np.isfinite(x)):
            raise RuntimeError(f"replay of {win.name} diverged at t = {win.t[k + 1]:.1f} s "
                               f"(data row {win.file_row(k + 1)})")
        X[k + 1] = x
    return X


def _metrics(t: Array, pred: Array, rec: Array) -> dict[str, Any]:
    dpos = np.hypot(pred[:, 0] - rec[:, 0], pred[:, 1] - rec[:, 1])
    elapsed = t - t[0]
    at: dict[str, float] = {}
    for hz in HORIZONS_S:
        if elapsed[-1] >= hz - 1e-6:
            at[str(hz)] = float(np.interp(hz, elapsed, dpos))
    dpsi = wrap_to_pi(pred[:, 2] - rec[:, 2])
    return {
        "position_error_m": at,
        "final_position_error_m": float(dpos[-1]),
        "heading_error_rms_deg": math.degrees(float(np.sqrt(np.mean(dpsi**2)))),
        "surge_error_rms_mps": float(np.sqrt(np.mean((pred[:, 3] - rec[:, 3]) ** 2))),
        "sway_error_rms_mps": float(np.sqrt(np.mean((pred[:, 4] - rec[:, 4]) ** 2))),
        "yaw_rate_error_rms_deg_s": math.degrees(
            float(np.sqrt(np.mean((pred[:, 5] - rec[:, 5]) ** 2)))),
    }


def plot_replay(result: ReplayResult, plant: Plant, path: str | Path) -> Path:
    """Track (recorded and predicted, with outlines) and histories of psi, u, v, r.

    Parameters
    ----------
    result : ReplayResult
    plant : Plant
        For the outline.
    path : str or Path
        PNG file to write.

    Returns
    -------
    Path
    """
    from workbench.plots.common import draw_track, new_figure, save_figure

    fig, axes = new_figure(2, 3, figsize=(14, 7))
    ax = axes[0, 0]
    P, R = result.predicted, result.recorded
    draw_track(ax, plant.outline(), R[:, 0], R[:, 1], R[:, 2], label="record", color="k")
    draw_track(ax, plant.outline(), P[:, 0], P[:, 1], P[:, 2], label="prediction", color="C1")
    ax.set_xlabel("east y [m]")
    ax.set_ylabel("north x [m]")
    ax.set_aspect("equal")
    ax.legend()
    ax.set_title(f"{result.record}: replay on {result.ship}")
    panels = [(axes[0, 1], 2, "psi [deg]", True), (axes[0, 2], 5, "r [deg/s]", True),
              (axes[1, 0], 3, "u [m/s]", False), (axes[1, 1], 4, "v [m/s]", False)]
    for a, j, lab, deg in panels:
        f = np.degrees if deg else (lambda z: z)
        rr, pp = R[:, j], P[:, j]
        if j == 2:
            rr, pp = np.unwrap(rr), np.unwrap(pp)
        a.plot(result.t, f(rr), "k", lw=1, label="record")
        a.plot(result.t, f(pp), "C1", lw=1, label="prediction")
        a.set_ylabel(lab)
        a.set_xlabel("t [s]")
    dpos = np.hypot(P[:, 0] - R[:, 0], P[:, 1] - R[:, 1])
    axes[1, 2].plot(result.t, dpos, "C3")
    axes[1, 2].set_ylabel("position error [m]")
    axes[1, 2].set_xlabel("t [s]")
    return save_figure(fig, path)
