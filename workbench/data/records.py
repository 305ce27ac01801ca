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

import numpy as np
from numpy.typing import NDArray

from plants.errors import InputError

__all__ = ["Record", "read_record", "shared_data_dir", "COLUMNS"]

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
        return Record(self.path, meta=dict(self.meta), **kw)

    @property
    def speed(self) -> Array:
        """Speed through water at midship sqrt(u^2 + v^2), m/s."""
        return np.hypot(self.u, self.v)


def read_record(path: str | os.PathLike[str]) -> Record:
    """Read an FRT-DS-ESSO CSV file.

    Raises
    ------
    InputError
        Missing file, missing columns, or non-numeric/non-finite values.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"record {str(p)!r} does not exist")
    with p.open(newline="") as fh:
        reader = csv.reader(fh)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise InputError(f"record {p}: empty file") from None
        missing = [c for c in COLUMNS if c not in header]
        if missing:
            raise InputError(f"record {p}: columns missing: {missing} (FRT-DS-ESSO format)")
        rows = list(reader)
    try:
        # rows with every field empty (some published files end with such padding) are skipped
        data = np.array([[float(v) for v in row] for row in rows
                         if row and any(v.strip() for v in row)], dtype=float)
    except ValueError as exc:
        raise InputError(f"record {p}: non-numeric value: {exc}") from None
    if data.ndim != 2 or data.shape[0] < 2:
        raise InputError(f"record {p}: fewer than two samples")
    cols = {COLUMNS[h]: data[:, i] for i, h in enumerate(header) if h in COLUMNS}
    bad = [k for k, v in cols.items() if not np.all(np.isfinite(v))]
    if bad:
        raise InputError(f"record {p}: non-finite values in {bad}")
    return Record(p, **cols)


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
