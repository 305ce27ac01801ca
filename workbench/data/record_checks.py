"""One check of a record against the ship it is fed to, for every reader.

Replay, identify, fit and estimate call :func:`check_record` before they use a
record (after :func:`workbench.data.records.read_record` has checked the file);
replay and the fit's windows feed the plant through :func:`clip_inputs`, the one
input policy they share.
Each failure is an :class:`~plants.errors.InputError` naming the record, the
first offending data row, its time, the value and the bound. The bounds:

- inputs within the ship's limits (:func:`workbench.data.records.check_inputs`,
  5 % margin); replay applies its own input policy and skips this one;
- states within the ship's scale: ``|u|, |v| <= 10 U0 + 10 m/s`` and
  ``|r| <= 2 + 20 U0 / L rad/s`` (the engine's divergence bounds), positions
  within :data:`MAX_POSITION_M`, heading within :data:`MAX_HEADING_RAD`, wind
  speeds within :data:`MAX_WIND_MPS`;
- sampling: the median interval between :data:`MIN_SAMPLE_S` and
  ``min(MAX_SAMPLE_S, L / (2 U0))`` (a record in milliseconds read as seconds is
  refused, not integrated for hours);
- gaps: no interval longer than :data:`MAX_GAP_FACTOR` times the median (a
  1000 s gap is not one held-input interval);
- length: at most :data:`workbench.limits.MAX_STEPS` samples.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from plants.core import check_plant
from plants.errors import InputError
from workbench.data.records import Record, check_inputs
from workbench.limits import MAX_STEPS

__all__ = ["check_record", "clip_inputs", "REFUSE_FACTOR", "MAX_POSITION_M", "MAX_HEADING_RAD",
           "MAX_WIND_MPS", "MIN_SAMPLE_S", "MAX_SAMPLE_S", "MAX_GAP_FACTOR"]

#: Largest |x|, |y| of a record, m (10 000 km: a quarter of the Earth's circumference).
MAX_POSITION_M = 1e7
#: Largest |psi| of a record, rad (an unwrapped heading of 1500 turns).
MAX_HEADING_RAD = 1e4
#: Largest wind speed of a record, m/s (above every recorded gust on Earth).
MAX_WIND_MPS = 120.0
#: Shortest median sample interval, s (10 kHz).
MIN_SAMPLE_S = 1e-4
#: Longest median sample interval, s (also at most half the ship's time scale L / U0).
MAX_SAMPLE_S = 10.0
#: Longest interval, in median intervals.
MAX_GAP_FACTOR = 5.0
#: A recorded input beyond this multiple of the ship's limit is refused, not clipped:
#: no steering gear or engine reaches twice its limit (a unit slip, or another ship).
REFUSE_FACTOR = 2.0


def _first(bad: np.ndarray) -> int:
    return int(np.argmax(bad))


def check_is_record(record: Any, argument: str = "record") -> Record:
    """``record``, after checking it is a :class:`~workbench.data.records.Record`.

    Raises
    ------
    InputError
        Another object (a path string, None ...), named with the argument.
    """
    if not isinstance(record, Record):
        raise InputError(f"{argument} = {type(record).__name__} object {record!r:.60}: expected "
                         "a Record (workbench.read_record(path))")
    return record


def check_record(record: Record, plant: Any, inputs: bool = True) -> None:
    """Refuse a record that is not a record of this ship (see the module docstring).

    Parameters
    ----------
    record : Record
        The record (or a window of it).
    plant : Plant
        The ship it is fed to (limits, length, service speed).
    inputs : bool
        Also check the rudder and propeller against the ship's limits.

    Raises
    ------
    InputError
        Naming the record, the row, the time, the value and the bound.
    """
    check_is_record(record)
    check_plant(plant)
    where = f"record {record.path}"
    t = np.asarray(record.t, dtype=float)
    if t.size > MAX_STEPS:
        raise InputError(f"{where}: {t.size} samples; expected at most {MAX_STEPS}")
    U = float(plant.service_speed)
    L = float(plant.length)
    vmax = 10.0 * U + 10.0
    rmax = 2.0 + 20.0 * U / L
    bounds = (("u", vmax, "m/s", "10 U0 + 10 m/s"), ("v", vmax, "m/s", "10 U0 + 10 m/s"),
              ("r", rmax, "rad/s", "2 + 20 U0 / L rad/s"),
              ("x", MAX_POSITION_M, "m", "MAX_POSITION_M"),
              ("y", MAX_POSITION_M, "m", "MAX_POSITION_M"),
              ("psi", MAX_HEADING_RAD, "rad", "MAX_HEADING_RAD"),
              ("wind_speed", MAX_WIND_MPS, "m/s", "MAX_WIND_MPS"),
              ("wind_speed_rel", MAX_WIND_MPS, "m/s", "MAX_WIND_MPS"))
    for attr, lim, unit, rule in bounds:
        a = np.asarray(getattr(record, attr), dtype=float)
        bad = ~(np.abs(a) <= lim)
        if bad.any():
            j = _first(bad)
            raise InputError(
                f"{where}: {attr} = {float(a[j])!r} {unit} at data row {record.file_row(j)} "
                f"(t = {t[j]:g} s) is beyond the scale of ship {plant.name} "
                f"(|{attr}| <= {lim:.6g} {unit}, {rule})")
    if t.size >= 2:
        dt = np.diff(t)
        med = float(np.median(dt))
        top = min(MAX_SAMPLE_S, 0.5 * L / U) if U > 0 else MAX_SAMPLE_S
        if not (MIN_SAMPLE_S <= med <= top):
            raise InputError(
                f"{where}: median sample interval {med:.6g} s; expected between "
                f"{MIN_SAMPLE_S:g} and {top:.4g} s for ship {plant.name} (is the time "
                "column in seconds?)")
        gap = dt > MAX_GAP_FACTOR * med
        if gap.any():
            j = _first(gap)
            raise InputError(
                f"{where}: gap of {float(dt[j]):.6g} s after data row {record.file_row(j)} "
                f"(t = {t[j]:g} s); expected intervals of at most {MAX_GAP_FACTOR:g} x the "
                f"median {med:.4g} s (cut the record at the gap)")
    if inputs:
        check_inputs(record, plant)
    if not math.isfinite(U):  # pragma: no cover - ship files are validated
        raise InputError(f"ship {plant.name}: service speed {U!r} is not finite")


def clip_inputs(record: Record, plant: Any) -> dict[str, int]:
    """Clip a record's (or window's) rudder and propeller to the ship's limits, in place.

    The one input policy of replay and fit: both feed the plant what this returns
    leaves in the record, so a fit scores a window exactly as replay predicts it.
    Measured inputs overshoot the nominal limit (the Esso Osaka records reach
    37 deg of rudder against 35 deg); the plant is fed the limit and the clipped
    samples are counted. Values beyond :data:`REFUSE_FACTOR` times the limit are
    refused, naming the file's data row (:meth:`Record.file_row`).

    Parameters
    ----------
    record : Record
        Modified in place (``delta`` [rad], ``n`` [rps]).
    plant : Plant
        The ship (:meth:`~plants.core.Plant.input_bounds`; inputs ``delta`` and
        ``n`` or ``n_p``).

    Returns
    -------
    dict
        Record attribute (``delta``, ``n``) -> number of clipped samples.

    Raises
    ------
    InputError
        An input beyond :data:`REFUSE_FACTOR` times the limit (record, value, file row,
        time and the limits).
    """
    lo, hi = plant.input_bounds()
    out: dict[str, int] = {}
    for attr, name in (("delta", "delta"), ("n", "n"), ("n", "n_p")):
        if name not in plant.input_names:
            continue
        i = plant.input_names.index(name)
        a = getattr(record, attr)
        lo_i, hi_i = float(lo[i]), float(hi[i])
        far = ((a < REFUSE_FACTOR * lo_i) if math.isfinite(lo_i) and lo_i < 0 else
               np.zeros(a.shape, bool)) | ((a > REFUSE_FACTOR * hi_i)
                                           if math.isfinite(hi_i) and hi_i > 0
                                           else np.zeros(a.shape, bool))
        if far.any():
            j = _first(far)
            raise InputError(
                f"record {record.path}: {attr} = {float(a[j])!r} at data row "
                f"{record.file_row(j)} (t = {record.t[j]:g} s) is beyond the limits of ship "
                f"{plant.name} ([{lo_i:.6g}, {hi_i:.6g}] {'rad' if attr == 'delta' else 'rps'};"
                f" more than {REFUSE_FACTOR:g} times the limit is not clipped)")
        low, high = a < lo_i, a > hi_i
        out[attr] = int(np.count_nonzero(low | high))
        setattr(record, attr, np.clip(a, lo_i, hi_i))
    return out
