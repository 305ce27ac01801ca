"""``workbench estimate``: observers on FRT-DS-ESSO records.

Synthetic records test the plumbing against an analytic track; the real
records (skipped without ../shared/data) test the GNSS EKF against the
baseline it must beat: SOG/COG from central differences of the same positions.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from workbench.cli import main
from workbench.data.estimate import estimate_record
from workbench.data.records import COLUMNS, read_record, shared_data_dir

KEYS = {"observer", "sog_rms_error_mps", "cog_rms_error_deg", "samples"}


def _write_turn_record(path, U=0.3, w=0.017453292519943295, n=3000, noise=0.005, seed=4):
    """Analytic constant turn (default 1 deg/s) of a 3 m model (no drift: v = 0) at 10 Hz."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.1
    psi = 0.2 + w * t
    x = U / w * (np.sin(psi) - math.sin(0.2)) + noise * rng.standard_normal(n)
    y = U / w * (math.cos(0.2) - np.cos(psi)) + noise * rng.standard_normal(n)
    cols = {"t": t, "x": x, "y": y, "u": np.full(n, U), "v": np.zeros(n),
            "psi": (psi + np.pi) % (2 * np.pi) - np.pi, "r": np.full(n, w),
            "n": np.full(n, 10.0), "delta": np.full(n, 0.1), "wind_speed": np.zeros(n),
            "wind_dir": np.zeros(n), "wind_speed_rel": np.zeros(n), "wind_dir_rel": np.zeros(n)}
    header = list(COLUMNS)
    data = np.column_stack([cols[COLUMNS[h]] for h in header])
    np.savetxt(path, data, delimiter=",", header=",".join(header), comments="")
    return path


@pytest.mark.parametrize("observer", ["gnss-ekf", "model-ekf", "model-ukf"])
def test_estimate_json_on_analytic_turn(tmp_path, capsys, observer) -> None:
    """0.3 m/s turn at 1 deg/s, 5 mm fixes: SOG within 5 mm/s and COG within 1 deg rms."""
    path = _write_turn_record(tmp_path / "turn.csv")
    code = main(["estimate", str(path), "--observer", observer, "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0 and KEYS <= set(doc)
    assert doc["observer"] == observer
    assert doc["samples"] == 3000 - 200  # 20 s warm-up at 10 Hz
    assert doc["sog_rms_error_mps"] < 0.005
    assert doc["cog_rms_error_deg"] < 1.0


def test_heading_ekf_on_analytic_turn(tmp_path) -> None:
    """Heading EKF on a noise-free heading: error far below the assumed 0.5 deg noise."""
    rec = read_record(_write_turn_record(tmp_path / "turn.csv"))
    out = estimate_record(rec, "heading-ekf")
    assert out["sog_rms_error_mps"] is None
    assert out["heading_rms_error_deg"] < 0.05


def test_estimate_bad_record_is_a_json_error(tmp_path, capsys) -> None:
    code = main(["estimate", str(tmp_path / "nope.csv"), "--observer", "gnss-ekf", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 2 and "does not exist" in doc["error"]


DATA = shared_data_dir()
needs_data = pytest.mark.skipif(DATA is None, reason="FRT-DS-ESSO records not found "
                                "(../shared/data/frt-ds-esso); set WORKBENCH_FRT_DATA")


def _finite_difference_errors(rec, mask):
    vx, vy = np.gradient(rec.x, rec.t), np.gradient(rec.y, rec.t)
    sog_ref = np.hypot(rec.u, rec.v)
    cog_ref = rec.psi + np.arctan2(rec.v, rec.u)
    e_s = np.hypot(vx, vy) - sog_ref
    e_c = (np.arctan2(vy, vx) - cog_ref + np.pi) % (2 * np.pi) - np.pi
    return (float(np.sqrt(np.mean(e_s[mask] ** 2))),
            float(np.degrees(np.sqrt(np.mean(e_c[mask] ** 2)))))


@needs_data
@pytest.mark.parametrize("name", ["turning/turn_14-Sep-2020_13_51_45.csv",
                                  "zigzag/zigzag_31-Jul-2020_13_22_52.csv",
                                  "random/random_31-Jul-2020_14_52_18.csv"])
def test_gnss_ekf_beats_differentiated_positions_on_real_records(name) -> None:
    """SOG and COG of the GNSS EKF vs the record's own u, v, psi: the errors must be at
    most half those of central differences of the same positions, and SOG error below
    10 % of the mean speed (the issue's 'small against 0.2-0.6 m/s')."""
    rec = read_record(DATA / name)
    out = estimate_record(rec, "gnss-ekf")
    mask = out["series"]["mask"]
    fd_sog, fd_cog = _finite_difference_errors(rec, mask)
    assert out["samples"] > 500
    assert out["sog_rms_error_mps"] < 0.5 * fd_sog
    assert out["cog_rms_error_deg"] < 0.5 * fd_cog
    assert out["sog_rms_error_mps"] < 0.1 * out["mean_speed_mps"]
