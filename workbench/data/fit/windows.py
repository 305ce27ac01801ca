"""Records and windows of a fit: reading, checking, cutting, noise levels, synthetic records.

Part of :mod:`workbench.data.fit` (the method is described there).
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plants.core import Plant, check_plant
from plants.errors import InputError
from workbench.data.record_checks import clip_inputs
from workbench.data.records import Record, read_record
from workbench.dynamics.integrate import auto_step
from workbench.dynamics.kernel import TrajectoryKernel

Array = NDArray[np.float64]


#: Compared channels, in residual order.
CHANNELS = ("x", "y", "psi", "u", "v", "r")


#: Relative standard error above which a parameter counts as poorly determined.
POORLY_DETERMINED_REL_SE = 0.5


#: |correlation| above which a pair of parameters counts as not separable.
HIGH_CORRELATION = 0.95


# --------------------------------------------------------------------------- records
def read_records(paths: Sequence[str | os.PathLike[str]]) -> list[Record]:
    """Read records from files and folders (a folder: its ``*.csv``, sorted).

    Raises
    ------
    InputError
        A path that does not exist, a folder without CSV files, or no records.
    """
    if isinstance(paths, str | bytes | os.PathLike):
        raise InputError(f"paths = {paths!r}: expected a list of record files or folders "
                         "(one path: [path], or read_record(path))")
    out: list[Record] = []
    for raw in paths:
        if not isinstance(raw, str | os.PathLike):
            raise InputError(f"paths: item {raw!r:.60}: expected a file or folder path")
        p = Path(raw)
        if p.is_dir():
            files = sorted(p.glob("*.csv"))
            if not files:
                raise InputError(f"record folder {str(p)!r} holds no *.csv files")
            out.extend(read_record(f) for f in files)
        elif p.is_file():
            out.append(read_record(p))
        else:
            raise InputError(f"record {str(p)!r}: no such file or folder")
    if not out:
        raise InputError("no records given")
    return out


def _identity(name: str) -> str:
    """Record identity for the train/validation overlap check (a cut is its source)."""
    return name.replace("_cut_", "_")


def check_disjoint(train: Sequence[Record], validation: Sequence[Record]) -> None:
    """Raise when a validation record is also a training record (or a cut of one).

    Raises
    ------
    InputError
        Names the shared records.
    """
    t = {_identity(r.name) for r in train}
    both = sorted(r.name for r in validation if _identity(r.name) in t)
    if both:
        raise InputError(f"validation records {both} are also training records (or cuts of "
                         "them): the fit must never see a validation record")


# --------------------------------------------------------------------------- windows
@dataclass
class Window:
    """One stretch of a record as the kernel runs it.

    Attributes
    ----------
    record : str
    start_s, duration_s : float
        Start time in the record and length, s.
    x0 : ndarray, shape (nx,)
        Initial plant state from the record.
    inputs : ndarray, shape (N, nu)
    disturbances : ndarray, shape (N, nw)
    h : ndarray, shape (N,)
        Sample intervals, s.
    target : ndarray, shape (N + 1, 6)
        Recorded x, y, psi, u, v, r at the sample times.
    clipped : dict
        Input -> samples of the window clipped to the ship's limits (the inputs are
        clipped as :func:`workbench.data.replay.replay` clips them, by the same
        :func:`workbench.data.record_checks.clip_inputs`).
    """

    record: str
    start_s: float
    duration_s: float
    x0: Array
    inputs: Array
    disturbances: Array
    h: Array
    target: Array
    clipped: dict[str, int] = field(default_factory=dict)


def _check_plant(plant: Plant) -> None:
    check_plant(plant)
    idx = plant.nav_indices()
    missing = [c for c in ("x", "y", "psi", "r") if c not in idx]
    if missing:
        raise InputError(f"ship {plant.name} has no state(s) {missing}; fitting to records "
                         f"needs x, y, psi and r (states: {plant.state_names})")
    if not plant.has_rudder:
        raise InputError(f"ship {plant.name} has no rudder input 'delta'; the records drive "
                         "the rudder")


def make_windows(
    plant: Plant,
    records: Sequence[Record],
    duration: float = 60.0,
    stride: float | None = None,
    max_per_record: int | None = None,
) -> list[Window]:
    """Windows of ``duration`` s of each record, every ``stride`` s from its start.

    Each window is cut as :func:`workbench.data.replay.replay` cuts it (the record's
    samples from the start time to start + duration) and its rudder and propeller are
    clipped to the ship's limits by the same function
    (:func:`workbench.data.record_checks.clip_inputs`), so the fit scores exactly what
    replay predicts: a window's fit error is its replay error.

    Parameters
    ----------
    plant : Plant
        States x, y, psi, r (u, v used where present) and a rudder.
    records : sequence of Record
    duration : float
        Window length, s (> 0).
    stride : float, optional
        Spacing of the window starts, s (default ``duration``: back to back).
    max_per_record : int, optional
        At most this many windows per record, evenly spread over it (default all).

    Returns
    -------
    list of Window

    Raises
    ------
    InputError
        Bad duration, stride or count, a record shorter than one window, or a
        recorded input beyond twice the ship's limit (naming the file's data row).
    """
    _check_plant(plant)
    if not (math.isfinite(duration) and duration > 0):
        raise InputError(f"window duration = {duration!r} s: expected a finite number > 0")
    stride = duration if stride is None else float(stride)
    if not (math.isfinite(stride) and stride > 0):
        raise InputError(f"window stride = {stride!r} s: expected a finite number > 0")
    if max_per_record is not None and max_per_record < 1:
        raise InputError(f"max windows per record = {max_per_record!r}: expected >= 1")
    idx = plant.nav_indices()
    i_d = plant.input_index("delta")
    i_n = plant.input_names.index("n") if "n" in plant.input_names else None
    has_wind = {"wind_speed", "wind_dir"} <= set(plant.disturbance_names)
    u_base = np.zeros(plant.nu)
    if i_n is None:  # plants without a propeller keep their straight-run inputs (as replay)
        u_base[:] = plant.straight_run(plant.service_speed)[1]
    out: list[Window] = []
    for rec in records:
        dt = rec.dt
        n = int(round(duration / dt))
        total = rec.t.size - 1
        if n > total:
            raise InputError(f"record {rec.name} lasts {rec.t[-1] - rec.t[0]:.1f} s, shorter "
                             f"than one window of {duration} s")
        step = max(1, int(round(stride / dt)))
        starts = list(range(0, total - n + 1, step))
        if max_per_record is not None and len(starts) > max_per_record:
            pick = np.linspace(0, len(starts) - 1, max_per_record).round().astype(int)
            starts = [starts[i] for i in pick]
        for k in starts:
            t0 = float(rec.t[k])
            win = rec.window(t0, float(rec.t[k + n]) - t0)  # the samples replay takes
            if win.t.size != n + 1:  # pragma: no cover - window() is exact on sample times
                raise InputError(f"record {rec.name}: window at {t0} s holds {win.t.size} "
                                 f"samples; expected {n + 1}")
            clipped = clip_inputs(win, plant)
            x0 = np.zeros(plant.nx)
            for name, i in idx.items():
                x0[i] = float(getattr(win, name)[0])
            U = np.tile(u_base, (n, 1))
            U[:, i_d] = win.delta[:-1]
            if i_n is not None:
                U[:, i_n] = win.n[:-1]
            W = np.zeros((n, plant.nw))
            if has_wind:
                W[:, plant.disturbance_names.index("wind_speed")] = win.wind_speed[:-1]
                W[:, plant.disturbance_names.index("wind_dir")] = win.wind_dir[:-1]
            target = np.column_stack([getattr(win, c) for c in CHANNELS])
            out.append(Window(rec.name, t0, float(win.t[-1] - win.t[0]), x0, U, W,
                              np.diff(win.t), target, clipped))
    return out


#: Smallest noise level of each channel (m, m, rad, m/s, m/s, rad/s): the
#: resolution below which an error is not worth fitting (1 cm, 0.2 deg,
#: 5 mm/s, 0.1 deg/s at model scale); records with filtered, very smooth
#: signals would otherwise get weights of unbounded size.
NOISE_FLOOR = {"x": 0.01, "y": 0.01, "psi": math.radians(0.2), "u": 0.005, "v": 0.005,
               "r": math.radians(0.1)}


def noise_levels(records: Sequence[Record], floor: Mapping[str, float] | None = None
                 ) -> dict[str, float]:
    """Noise standard deviation of each channel, from the records themselves.

    The noise is what remains after a centred 1 s moving average (11 samples at
    0.1 s): for a signal that is smooth over a second, that remainder is the
    measurement noise (and the fast part of the motion, which a 3-DOF model
    should not chase either). The median absolute deviation keeps the estimate
    robust to jumps; :data:`NOISE_FLOOR` (or ``floor``) bounds it from below.

    Parameters
    ----------
    records : sequence of Record
    floor : mapping, optional
        Channel -> smallest level (default :data:`NOISE_FLOOR`).

    Returns
    -------
    dict
        Channel -> standard deviation in the channel's unit (m, rad, m/s, rad/s).
    """
    fl = dict(NOISE_FLOOR if floor is None else floor)
    out = {}
    kern = np.ones(11) / 11.0
    for c in CHANNELS:
        parts = []
        for r in records:
            y = np.unwrap(getattr(r, c)) if c == "psi" else getattr(r, c)
            if y.size > 11:
                parts.append((y - np.convolve(y, kern, mode="same"))[5:-5])
        d = np.concatenate(parts) if parts else np.zeros(1)
        mad = float(np.median(np.abs(d - np.median(d))))
        out[c] = max(1.4826 * mad, float(fl.get(c, 0.0)))
    return out


# --------------------------------------------------------------------------- synthetic
def synthetic_record(
    plant: Plant,
    t: Array,
    delta: Array,
    n: Array | None = None,
    wind_speed: Array | None = None,
    wind_dir: Array | None = None,
    x0: Array | None = None,
    noise: Mapping[str, float] | None = None,
    seed: int = 0,
    name: str = "synthetic",
) -> Record:
    """A record of what ``plant`` does under given inputs, with white measurement noise.

    For identifiability studies: fit a record of a known parameter set and see
    whether the fit gives the parameters back.

    Parameters
    ----------
    plant : Plant
        The "true" ship (states x, y, psi, r; u, v where present; a rudder).
    t : ndarray, shape (m,)
        Sample times, s (increasing).
    delta : ndarray, shape (m,)
        Rudder angle held from each sample to the next, rad.
    n : ndarray, optional
        Propeller revolutions, rps (plants with an input ``n``; default: the
        straight-run value at the service speed).
    wind_speed, wind_dir : ndarray, optional
        True wind speed [m/s] and direction it blows from [rad] (default calm).
    x0 : ndarray, optional
        Initial state (default: the straight run at the service speed).
    noise : mapping, optional
        Channel (x, y, psi, u, v, r) -> standard deviation of the added noise.
    seed : int
        Noise seed.
    name : str
        Record name.

    Returns
    -------
    Record
    """
    from workbench.data.records import Record

    _check_plant(plant)
    try:
        t = np.asarray(t, dtype=float)
        delta = np.asarray(delta, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"t = {t!r:.60}, delta = {delta!r:.60}: expected 1-D arrays of "
                         "numbers (s, rad)") from None
    m = t.size
    if t.ndim != 1 or m < 2 or not np.all(np.diff(t) > 0):
        raise InputError("t: expected an increasing 1-D array of at least two sample times")
    if delta.shape != (m,):
        raise InputError(f"delta: expected shape ({m},), got {delta.shape}")
    if not np.all(np.isfinite(delta)):
        bad = np.flatnonzero(~np.isfinite(delta))
        raise InputError(f"delta: {bad.size} non-finite value(s), the first "
                         f"{float(delta[bad[0]])!r} "
                         f"at sample {int(bad[0])}; expected finite rudder angles, rad")
    for arg, series in (("n", n), ("wind_speed", wind_speed), ("wind_dir", wind_dir)):
        if series is not None:
            arr = np.asarray(series, dtype=float)
            if arr.shape not in ((), (m,)) or not np.all(np.isfinite(arr)):
                raise InputError(f"{arg}: shape {arr.shape}, finite {bool(np.isfinite(arr).all())}"
                                 f"; expected finite values, one per sample ({m},)")
    for channel, s in (noise or {}).items():
        if channel not in CHANNELS or isinstance(s, bool) or not isinstance(s, numbers.Real) \
                or not (math.isfinite(s) and s >= 0):
            raise InputError(f"noise[{channel!r}] = {s!r}: expected a channel of "
                             f"{', '.join(CHANNELS)} and a finite standard deviation >= 0")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise InputError(f"seed = {seed!r}: expected a non-negative integer")
    xs, us = plant.straight_run(plant.service_speed)
    x0 = xs if x0 is None else np.asarray(x0, dtype=float)
    U = np.tile(us, (m, 1))
    U[:, plant.input_index("delta")] = delta
    if "n" in plant.input_names:
        U[:, plant.input_index("n")] = us[plant.input_index("n")] if n is None else n
    W = np.zeros((m, plant.nw))
    ws = np.zeros(m) if wind_speed is None else np.asarray(wind_speed, dtype=float)
    wd = np.zeros(m) if wind_dir is None else np.asarray(wind_dir, dtype=float)
    if {"wind_speed", "wind_dir"} <= set(plant.disturbance_names):
        W[:, plant.disturbance_names.index("wind_speed")] = ws
        W[:, plant.disturbance_names.index("wind_dir")] = wd
    h, _ = auto_step(plant)
    sub = max(1, math.ceil(float(np.max(np.diff(t))) / h - 1e-9))
    k = TrajectoryKernel(plant, substeps=sub, chunk=100)
    X = k.simulate(x0, U[:-1], np.diff(t), W[:-1])
    idx = plant.nav_indices()
    rng = np.random.default_rng(seed)
    cols: dict[str, Any] = {}
    for c in CHANNELS:
        y = X[:, idx[c]].copy() if c in idx else (np.full(m, plant.service_speed) if c == "u"
                                                   else np.zeros(m))
        s = float((noise or {}).get(c, 0.0))
        cols[c] = y + s * rng.standard_normal(m) if s > 0 else y
    cols["psi"] = (cols["psi"] + math.pi) % (2 * math.pi) - math.pi
    nn = U[:, plant.input_index("n")] if "n" in plant.input_names else np.zeros(m)
    return Record(Path(f"{name}.csv"), t=t, n=nn, delta=delta, wind_speed=ws, wind_dir=wd,
                  wind_speed_rel=ws, wind_dir_rel=wd, **cols)


def write_record(record: Record, path: str | os.PathLike[str]) -> Path:
    """Write a record in the FRT-DS-ESSO CSV format (readable by :func:`read_record`).

    Parameters
    ----------
    record : Record
    path : path

    Returns
    -------
    Path
    """
    from workbench.data.records import COLUMNS

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    header = list(COLUMNS)
    data = np.column_stack([getattr(record, COLUMNS[h]) for h in header])
    np.savetxt(out, data, delimiter=",", header=",".join(header), comments="", fmt="%.12g")
    return out
