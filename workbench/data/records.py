"""Reader of free-running records in the FRT-DS-ESSO format.

Format (``../shared/data/frt-ds-esso/README.md``): CSV, 0.1 s sampling, header
``t [s], x_position_mid [m], u_velo [m/s], y_position_mid [m], vm_velo [m/s],
psi_hat [rad], r_angvelo [rad/s], n_prop [rps], delta_rudder [rad],
wind_velo_relative_mid [m/s], wind_dir_relative_mid [rad], wind_velo_true [m/s],
wind_dir_true [rad]``. Positions are of midship in the earth frame; u, v_m body
frame at midship. The records are CC BY-NC 4.0: read them from ``../shared``,
never copy them into the project.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plants.errors import InputError

__all__ = ["Record", "read_record", "check_inputs", "shared_data_dir", "COLUMNS"]

Array = NDArray[np.float64]

#: CSV header -> attribute name
COLUMNS: dict[str, str] = {
    "t [s]": "t",
    "x_position_mid [m]": "x",
    "u_velo [m/s]": "u",
    "y_position_mid [m]": "y",
    "vm_velo [m/s]": "v",
    "psi_hat [rad]": "psi",
    "r_angvelo [rad/s]": "r",
    "n_prop [rps]": "n",
    "delta_rudder [rad]": "delta",
    "wind_velo_relative_mid [m/s]": "wind_speed_rel",
    "wind_dir_relative_mid [rad]": "wind_dir_rel",
    "wind_velo_true [m/s]": "wind_speed",
    "wind_dir_true [rad]": "wind_dir",
}


@dataclass
class Record:
    """One free-running record, SI units, 1-D arrays of equal length.

    Attributes
    ----------
    path : Path
    t, x, y, psi, u, v, r, n, delta : ndarray
        Time [s], midship position [m], heading [rad, wrapped], surge and sway
        at midship [m/s], yaw rate [rad/s], propeller [rps], rudder [rad].
    wind_speed, wind_dir : ndarray
        True wind speed [m/s] and direction [rad] (direction the wind comes from).
    wind_speed_rel, wind_dir_rel : ndarray
        Apparent wind at midship.
    """

    path: Path
    t: Array
    x: Array
    y: Array
    psi: Array
    u: Array
    v: Array
    r: Array
    n: Array
    delta: Array
    wind_speed: Array
    wind_dir: Array
    wind_speed_rel: Array
    wind_dir_rel: Array
    meta: dict[str, object] = field(default_factory=dict)

    @property
    def dt(self) -> float:
        """Median sample interval, s."""
        return float(np.median(np.diff(self.t)))

    @property
    def name(self) -> str:
        """File stem."""
        return self.path.stem

    def window(self, start: float, duration: float | None = None) -> Record:
        """Sub-record from ``start`` s for ``duration`` s (to the end if None)."""
        if not (self.t[0] <= start <= self.t[-1]):
            raise InputError(
                f"start = {start!r} s is outside the record {self.name} "
                f"([{self.t[0]:.1f}, {self.t[-1]:.1f}] s)"
            )
        end = self.t[-1] if duration is None else start + duration
        if duration is not None and (not math.isfinite(duration) or duration <= 0):
            raise InputError(f"duration = {duration!r} s: expected a finite number > 0")
        if end > self.t[-1] + 1e-9:
            raise InputError(
                f"start + duration = {end:.1f} s runs past the end of {self.name} "
                f"({self.t[-1]:.1f} s)"
            )
        m = (self.t >= start - 1e-9) & (self.t <= end + 1e-9)
        kw = {a: getattr(self, a)[m] for a in COLUMNS.values()}
        meta = dict(self.meta)
        meta["row0"] = int(self.meta.get("row0", 0)) + int(np.argmax(m))
        return Record(self.path, meta=meta, **kw)

    def file_row(self, j: int) -> int:
        """Data row of the file (1-based, as :func:`read_record` counts) of sample ``j``.

        A window (:meth:`window`) keeps the offset of its first sample, so errors
        about a window's sample name the row of the file, not of the window.
        """
        return int(self.meta.get("row0", 0)) + int(j) + 1

    @property
    def speed(self) -> Array:
        """Speed through water at midship sqrt(u^2 + v^2), m/s."""
        return np.hypot(self.u, self.v)


def read_record(path: str | os.PathLike[str]) -> Record:
    """Read an FRT-DS-ESSO CSV file.

    Checks, each failing with the file and the first bad row (1-based data row
    and its line in the file): UTF-8 text, the header's columns, numeric and
    finite values, every row as long as the header, time strictly increasing.

    Raises
    ------
    InputError
        Missing or unreadable file, not UTF-8 text, missing columns, ragged,
        non-numeric or non-finite rows, time not strictly increasing.
    """
    if not isinstance(path, str | os.PathLike):
        raise InputError(f"record = {path!r:.80}: expected a CSV file path (str or Path)")
    p = Path(path)
    if not p.is_file():
        raise InputError(f"record {str(p)!r} does not exist")
    try:
        with p.open(newline="", encoding="utf-8") as fh:
            lines = list(csv.reader(fh))
    except UnicodeDecodeError as exc:
        raise InputError(f"record {p}: not UTF-8 text (byte {exc.start}: {exc.reason}); "
                         "expected an FRT-DS-ESSO CSV file") from None
    except csv.Error as exc:
        raise InputError(f"record {p}: not a CSV file ({exc})") from None
    except OSError as exc:
        raise InputError(f"record {p}: cannot be read ({exc.strerror or exc})") from None
    if not lines:
        raise InputError(f"record {p}: empty file")
    header = [h.strip() for h in lines[0]]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise InputError(f"record {p}: columns missing: {missing} (FRT-DS-ESSO format)")
    rows: list[list[float]] = []
    line_of: list[int] = []
    for line, row in enumerate(lines[1:], start=2):
        # rows with every field empty (some published files end with such padding) are skipped
        if not row or not any(v.strip() for v in row):
            continue
        where = f"record {p}: data row {len(rows) + 1} (line {line})"
        if len(row) != len(header):
            raise InputError(f"{where} has {len(row)} fields; the header has {len(header)}")
        try:
            vals = [float(v) for v in row]
        except ValueError as exc:
            raise InputError(f"{where}: non-numeric value: {exc}") from None
        bad = [header[i] for i, v in enumerate(vals) if not math.isfinite(v)]
        if bad:
            raise InputError(f"{where}: non-finite values in {bad}")
        rows.append(vals)
        line_of.append(line)
    if len(rows) < 2:
        raise InputError(f"record {p}: fewer than two samples")
    data = np.array(rows, dtype=float)
    cols = {COLUMNS[h]: data[:, i] for i, h in enumerate(header) if h in COLUMNS}
    steps = np.diff(cols["t"])
    if not np.all(steps > 0):
        j = int(np.argmin(steps > 0)) + 1  # first row whose time does not increase
        raise InputError(
            f"record {p}: time not strictly increasing at data row {j + 1} (line {line_of[j]}): "
            f"t = {float(cols['t'][j])!r} s after {float(cols['t'][j - 1])!r} s")
    return Record(p, **cols)


def check_inputs(record: Record, plant: Any, tolerance: float = 0.05) -> None:
    """Reject a record whose rudder or propeller exceeds the ship's physical limits.

    Parameters
    ----------
    record : Record
        The record.
    plant : Plant
        The ship the record is fed to (its :meth:`~plants.core.Plant.input_bounds`).
    tolerance : float
        Relative margin on the limit: a measured angle may overshoot the
        nominal limit a little (the Esso Osaka records reach 35.3 deg against
        35 deg); a value far beyond it is not this ship.

    Raises
    ------
    InputError
        Naming the record, the input, the first offending row, its value and the limit.
    """
    lo, hi = plant.input_bounds()
    for attr, name in (("delta", "delta"), ("n", "n"), ("n", "n_p")):
        if name not in plant.input_names:
            continue
        i = plant.input_names.index(name)
        a = getattr(record, attr)
        lo_i, hi_i = float(lo[i]), float(hi[i])
        slack_lo = tolerance * abs(lo_i) if math.isfinite(lo_i) else 0.0
        slack_hi = tolerance * abs(hi_i) if math.isfinite(hi_i) else 0.0
        out = (a < lo_i - slack_lo) | (a > hi_i + slack_hi)
        if out.any():
            j = int(np.argmax(out))
            raise InputError(
                f"record {record.path}: {attr} = {float(a[j])!r} at data row {record.file_row(j)} "
                f"(t = {record.t[j]:g} s) is beyond the limits of ship {plant.name} "
                f"([{lo_i:.6g}, {hi_i:.6g}] {'rad' if attr == 'delta' else 'rps'}, "
                f"{tolerance:.0%} margin)")


def shared_data_dir() -> Path | None:
    """``../shared/data/frt-ds-esso`` next to the project checkout, if present.

    The environment variable ``WORKBENCH_FRT_DATA`` overrides the location.
    """
    env = os.environ.get("WORKBENCH_FRT_DATA")
    if env:
        p = Path(env)
        return p if p.is_dir() else None
    here = Path(__file__).resolve().parents[2]
    for base in (here, Path.cwd()):
        p = base.parent / "shared" / "data" / "frt-ds-esso"
        if p.is_dir():
            return p
    return None
