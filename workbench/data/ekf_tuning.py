"""Tuning of the GNSS-only EKF on named records, scoring on other named records.

The process-noise defaults of ``workbench estimate``
(:func:`workbench.data.estimate.estimate_record`: ``q_acc`` m/s^2, ``q_rate`` rad/s^2)
are the grid point that minimises
:func:`tuning_cost` on :data:`TUNING_RECORDS`, and are reported on the disjoint
:data:`SCORING_RECORDS` (:func:`score_gnss_ekf`). Both lists are FRT-DS-ESSO records
of the 3 m Esso Osaka model (Wakita et al. 2022, CC BY-NC 4.0), named by their path
under the dataset folder (read from ``../shared/data/frt-ds-esso/``, never copied):
one of each kind (turning, zig-zag, random, berthing) to tune, two of each kind
to score. The position noise stays at 1 cm (RTK-grade records).

The grid search is the expensive step (75 points times the tuning records). When
the environment variable :data:`RESULT_CACHE_ENV` names a folder, :func:`tune_gnss_ekf`
keeps its result there as JSON, keyed by a SHA-256 of the records' bytes, the grid
and the source of the modules that compute it, and a later call with the same key
reads it back (JSON floats round-trip exactly, so the result is the same). The test
suite sets it to a fresh private folder for one session, so that the test and the
notebook that both run the search compute it once; unset (the default), every call
computes.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from plants.errors import InputError
from workbench.jsonio import atomic_write_json

__all__ = ["TUNING_RECORDS", "SCORING_RECORDS", "GRID_Q_ACC", "GRID_Q_RATE", "GRID_GATE",
           "RESULT_CACHE_ENV", "tuning_cost", "tune_gnss_ekf", "score_gnss_ekf",
           "finite_difference_errors"]

#: records the defaults are tuned on (paths under the FRT-DS-ESSO folder)
TUNING_RECORDS: tuple[str, ...] = (
    "turning/turn_14-Sep-2020_13_51_45.csv",
    "zigzag/zigzag_31-Jul-2020_13_22_52.csv",
    "random/random_31-Jul-2020_14_52_18.csv",
    "berthing/berthing_12-Nov-2020_13_37_05.csv",
)

#: records the tuned defaults are scored on (disjoint from :data:`TUNING_RECORDS`)
SCORING_RECORDS: tuple[str, ...] = (
    "turning/turn_14-Oct-2020_14_08_51.csv",
    "turning/turn_14-Sep-2020_15_47_33.csv",
    "zigzag/zigzag_31-Jul-2020_13_14_21.csv",
    "zigzag/zigzag_31-Jul-2020_14_03_39.csv",
    "random/random_03-Aug-2020_11_04_37.csv",
    "random/random_31-Jul-2020_12_29_58.csv",
    "berthing/berthing_12-Nov-2020_11_07_23.csv",
    "berthing/berthing_12-Nov-2020_13_09_11.csv",
)

#: grid of the along-track acceleration noise std, m/s^2
GRID_Q_ACC: tuple[float, ...] = (0.001, 0.002, 0.003, 0.005, 0.01)
#: grid of the course acceleration noise std, rad/s^2
GRID_Q_RATE: tuple[float, ...] = (0.001, 0.002, 0.005, 0.01, 0.02)
#: grid of the innovation-gate probability (1: no gate)
GRID_GATE: tuple[float, ...] = (0.9999, 0.999999, 1.0)


#: environment variable: a folder where :func:`tune_gnss_ekf` keeps its results (optional)
RESULT_CACHE_ENV = "WORKBENCH_RESULT_CACHE"


def _cache_file(kind: str, root: Path, records: Sequence[str],
                grids: Sequence[Sequence[float]]) -> Path | None:
    """The cache file of one grid search or scoring (``kind``), or None when
    :data:`RESULT_CACHE_ENV` is unset.

    The key hashes the records' names and bytes, the grid values and the source of
    the modules the result depends on (the tuning, the record reader and checks,
    ``estimate_record``, the EKF and its Kalman update). A folder that is not private
    to this user (:func:`plants.compile_cache.check_private`) is not used.
    """
    folder = os.environ.get(RESULT_CACHE_ENV)
    if not folder:
        return None
    from plants.compile_cache import check_private

    if check_private(Path(folder)) is not None:
        return None
    import observers.gnss_ekf
    import observers.kalman
    import workbench.data.estimate
    import workbench.data.record_checks
    import workbench.data.records

    h = hashlib.sha256()
    for n in records:
        h.update(n.encode() + b"\0" + (root / n).read_bytes())
    h.update(json.dumps([[float(v) for v in g] for g in grids]).encode())
    for mod in (observers.gnss_ekf, observers.kalman, workbench.data.estimate,
                workbench.data.record_checks, workbench.data.records):
        h.update(inspect.getsource(mod).encode())
    h.update(Path(__file__).read_bytes())
    return Path(folder) / f"{kind}-{h.hexdigest()[:24]}.json"


def _cached(cache: Path | None) -> dict[str, Any] | None:
    """The result kept in ``cache``, or None."""
    if cache is None or not cache.is_file():
        return None
    return dict(json.loads(cache.read_text()))


def _keep(cache: Path | None, out: dict[str, Any]) -> None:
    """Write ``out`` to ``cache`` whole, then rename: a reader never sees half a file
    (:func:`workbench.jsonio.atomic_write_json`, on one line)."""
    if cache is not None:
        atomic_write_json(cache, out, indent=None)


def _records(data_dir: str | Path, names: Sequence[str]) -> list[Any]:
    from workbench.data.records import read_record

    root = Path(data_dir)
    missing = [n for n in names if not (root / n).is_file()]
    if missing:
        raise InputError(f"data_dir = {str(root)!r}: record(s) {', '.join(missing)} not found "
                         "(expected the FRT-DS-ESSO folder)")
    return [read_record(root / n) for n in names]


def finite_difference_errors(rec: Any, mask: Any) -> tuple[float, float]:
    """SOG (m/s) and COG (deg) RMS errors of central differences of the record's positions.

    The baseline an observer must beat: ``np.gradient`` of the positions against
    the record's ``hypot(u, v)`` and ``psi + atan2(v, u)`` on the samples ``mask``.
    """
    vx, vy = np.gradient(rec.x, rec.t), np.gradient(rec.y, rec.t)
    es = np.hypot(vx, vy) - np.hypot(rec.u, rec.v)
    ec = (np.arctan2(vy, vx) - rec.psi - np.arctan2(rec.v, rec.u) + np.pi) % (2 * np.pi) - np.pi
    return (float(np.sqrt(np.mean(es[mask] ** 2))),
            math.degrees(float(np.sqrt(np.mean(ec[mask] ** 2)))))


def _errors(records: Sequence[Any], q_acc: float, q_rate: float, gate: float,
            fd: list[tuple[float, float]] | None = None,
            nis: list[float | None] | None = None) -> tuple[list[float], list[float]]:
    from workbench.data.estimate import estimate_record

    sog, cog = [], []
    for rec in records:
        out = estimate_record(rec, "gnss-ekf", q_acc=q_acc, q_rate=q_rate,
                              gate_probability=gate)
        if out["sog_rms_error_mps"] is None or out["cog_rms_error_deg"] is None:
            raise InputError(f"record {rec.name}: no samples to compare (the ship never moves "
                             "faster than min_speed after the warm-up)")
        sog.append(float(out["sog_rms_error_mps"]))
        cog.append(float(out["cog_rms_error_deg"]))
        if fd is not None:
            fd.append(finite_difference_errors(rec, out["series"]["mask"]))
        if nis is not None:
            nis.append(out["nis_mean"])
    return sog, cog


def tuning_cost(sog_mean: Sequence[float], cog_mean: Sequence[float]) -> np.ndarray:
    """Cost of each grid point: mean SOG and COG errors, each over its best on the grid.

    ``J = sog_mean / min(sog_mean) + cog_mean / min(cog_mean)`` (dimensionless; 2 at a
    point that is best for both).
    """
    s = np.asarray(sog_mean, dtype=float)
    c = np.asarray(cog_mean, dtype=float)
    return np.asarray(s / np.min(s) + c / np.min(c), dtype=float)


def tune_gnss_ekf(data_dir: str | Path, records: Sequence[str] = TUNING_RECORDS,
                  grid_q_acc: Sequence[float] = GRID_Q_ACC,
                  grid_q_rate: Sequence[float] = GRID_Q_RATE,
                  grid_gate: Sequence[float] = GRID_GATE) -> dict[str, Any]:
    """Grid search of ``(q_acc, q_rate, gate_probability)`` on the tuning records.

    Parameters
    ----------
    data_dir : str or Path
        The FRT-DS-ESSO folder.
    records : sequence of str
        Record paths under it (default :data:`TUNING_RECORDS`).
    grid_q_acc, grid_q_rate : sequence of float
        Candidate stds, m/s^2 and rad/s^2.
    grid_gate : sequence of float
        Candidate innovation-gate probabilities (1: no gate).

    Returns
    -------
    dict
        ``q_acc``, ``q_rate``, ``gate_probability`` (the minimiser of
        :func:`tuning_cost`), ``records`` and
        ``grid``: one row per point with the mean SOG (m/s) and COG (deg) errors and
        the cost. With :data:`RESULT_CACHE_ENV` set, a result of the same records,
        grid and code is read from that folder instead of computed again.
    """
    recs = _records(data_dir, records)
    cache = _cache_file("tune_gnss_ekf", Path(data_dir), records,
                        (grid_q_acc, grid_q_rate, grid_gate))
    kept = _cached(cache)
    if kept is not None:
        return kept
    rows = []
    for qa in grid_q_acc:
        for qr in grid_q_rate:
            for g in grid_gate:
                sog, cog = _errors(recs, float(qa), float(qr), float(g))
                rows.append({"q_acc": float(qa), "q_rate": float(qr),
                             "gate_probability": float(g),
                             "sog_rms_error_mps": float(np.mean(sog)),
                             "cog_rms_error_deg": float(np.mean(cog))})
    cost = tuning_cost([r["sog_rms_error_mps"] for r in rows],
                       [r["cog_rms_error_deg"] for r in rows])
    for r, j in zip(rows, cost, strict=True):
        r["cost"] = float(j)
    best = rows[int(np.argmin(cost))]
    out = {"q_acc": best["q_acc"], "q_rate": best["q_rate"],
           "gate_probability": best["gate_probability"], "records": list(records),
           "grid": rows}
    _keep(cache, out)
    return out


def score_gnss_ekf(data_dir: str | Path, q_acc: float, q_rate: float,
                   records: Sequence[str] = SCORING_RECORDS,
                   gate_probability: float | None = None) -> dict[str, Any]:
    """SOG and COG errors of the GNSS EKF on the scoring records.

    Parameters
    ----------
    data_dir : str or Path
        The FRT-DS-ESSO folder.
    q_acc, q_rate : float
        Process-noise stds, m/s^2 and rad/s^2.
    records : sequence of str
        Default :data:`SCORING_RECORDS`.
    gate_probability : float, optional
        Innovation gate (default: the tuned one of ``workbench estimate``).

    Returns
    -------
    dict
        ``per_record`` (record, ``sog_rms_error_mps``, ``cog_rms_error_deg``, the
        finite-difference baseline ``sog_fd_mps``, ``cog_fd_deg`` and the mean NIS of
        the fixes ``nis_mean``) and the means ``sog_rms_error_mps``,
        ``cog_rms_error_deg``. With :data:`RESULT_CACHE_ENV` set, a scoring of the same
        records, values and code is read from that folder instead of computed again.
    """
    for n, v in (("q_acc", q_acc), ("q_rate", q_rate)):
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"{n} = {v!r}: expected a finite number > 0")
    from workbench.data.estimate import TUNED_GATE_PROBABILITY

    gate = TUNED_GATE_PROBABILITY if gate_probability is None else float(gate_probability)
    recs = _records(data_dir, records)
    cache = _cache_file("score_gnss_ekf", Path(data_dir), records,
                        ((float(q_acc),), (float(q_rate),), (gate,)))
    kept = _cached(cache)
    if kept is not None:
        return kept
    fd: list[tuple[float, float]] = []
    nis: list[float | None] = []
    sog, cog = _errors(recs, q_acc, q_rate, gate, fd, nis)
    out = {"per_record": [{"record": n, "sog_rms_error_mps": s, "cog_rms_error_deg": c,
                           "sog_fd_mps": f[0], "cog_fd_deg": f[1], "nis_mean": v}
                          for n, s, c, f, v in zip(records, sog, cog, fd, nis, strict=True)],
           "sog_rms_error_mps": float(np.mean(sog)), "cog_rms_error_deg": float(np.mean(cog))}
    _keep(cache, out)
    return out
