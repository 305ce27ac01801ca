"""The GNSS EKF defaults of ``workbench estimate`` are tuned on named records and
scored on other named records (FRT-DS-ESSO, Wakita et al. 2022; skipped without
the data folder)."""

from __future__ import annotations

import inspect

import pytest

from workbench.data.ekf_tuning import (
    SCORING_RECORDS,
    TUNING_RECORDS,
    score_gnss_ekf,
    tune_gnss_ekf,
)
from workbench.data.estimate import estimate_record
from workbench.data.records import shared_data_dir

DATA = shared_data_dir()
needs_data = pytest.mark.skipif(DATA is None, reason="FRT-DS-ESSO records not found "
                                "(../shared/data/frt-ds-esso or $WORKBENCH_FRT_DATA)")


def test_tuning_and_scoring_records_are_disjoint_and_cover_every_kind() -> None:
    assert not set(TUNING_RECORDS) & set(SCORING_RECORDS)
    kinds = {n.split("/")[0] for n in TUNING_RECORDS}
    assert kinds == {n.split("/")[0] for n in SCORING_RECORDS} == {
        "turning", "zigzag", "random", "berthing"}


@needs_data
def test_estimate_defaults_are_the_tuning_optimum() -> None:
    """Re-running the grid search on the tuning records gives the CLI/library defaults."""
    sig = inspect.signature(estimate_record).parameters
    best = tune_gnss_ekf(DATA)
    assert (best["q_acc"], best["q_rate"], best["gate_probability"]) == (
        sig["q_acc"].default, sig["q_rate"].default, sig["gate_probability"].default)


@needs_data
def test_tuned_defaults_on_the_scoring_records_beat_differentiation() -> None:
    """On every scoring record (none used in the tuning) the EKF with the defaults has
    under half the SOG error and less COG error than central differences of the same
    positions, and under half their COG error on average over the records."""
    sig = inspect.signature(estimate_record).parameters
    out = score_gnss_ekf(DATA, sig["q_acc"].default, sig["q_rate"].default)
    assert [r["record"] for r in out["per_record"]] == list(SCORING_RECORDS)
    for r in out["per_record"]:
        assert r["sog_rms_error_mps"] < 0.5 * r["sog_fd_mps"], r
        assert r["cog_rms_error_deg"] < r["cog_fd_deg"], r
    ratios = [r["cog_rms_error_deg"] / r["cog_fd_deg"] for r in out["per_record"]]
    assert sum(ratios) / len(ratios) < 0.5, ratios


def test_simulation_defaults_are_the_tuned_values_froude_scaled() -> None:
    """The observers' defaults carry the same tuned values (observers cannot import the
    workbench), and on a 3 m ship they are the record densities q^2 / h unscaled."""
    from observers.gnss_ekf import TUNED_Q_ACC_3M, TUNED_Q_RATE_3M, froude_scaled_q

    sig = inspect.signature(estimate_record).parameters
    assert (TUNED_Q_ACC_3M, TUNED_Q_RATE_3M) == (sig["q_acc"].default, sig["q_rate"].default)
    qa, qr = froude_scaled_q(3.0, 0.05)
    assert qa == pytest.approx(TUNED_Q_ACC_3M**2 / 0.05, rel=1e-12)
    assert qr == pytest.approx(TUNED_Q_RATE_3M**2 / 0.05, rel=1e-12)
    # 100x longer: speed random walk density x sqrt(100), course-rate density x 100^-1.5
    qa2, qr2 = froude_scaled_q(300.0, 0.05)
    assert qa2 / qa == pytest.approx(10.0, rel=1e-12)
    assert qr2 / qr == pytest.approx(1e-3, rel=1e-12)


@needs_data
def test_result_cache_returns_the_computed_grid_search(tmp_path, monkeypatch) -> None:
    """With ``WORKBENCH_RESULT_CACHE`` set, a second search with the same records, grid
    and code reads the first one's result, equal to a search computed without the cache
    (reference); another grid is another entry; a folder others may write is not used."""
    from workbench.data.ekf_tuning import RESULT_CACHE_ENV

    one = ("berthing/berthing_12-Nov-2020_13_37_05.csv",)
    grid = {"grid_q_acc": (0.005,), "grid_q_rate": (0.005, 0.01), "grid_gate": (0.9999,)}
    monkeypatch.delenv(RESULT_CACHE_ENV, raising=False)
    fresh = tune_gnss_ekf(DATA, one, **grid)
    cache = tmp_path / "results"
    monkeypatch.setenv(RESULT_CACHE_ENV, str(cache))
    first = tune_gnss_ekf(DATA, one, **grid)
    files = sorted(cache.glob("*.json"))
    assert len(files) == 1
    assert tune_gnss_ekf(DATA, one, **grid) == first == fresh
    tune_gnss_ekf(DATA, one, **{**grid, "grid_gate": (1.0,)})
    assert len(list(cache.glob("*.json"))) == 2
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    monkeypatch.setenv(RESULT_CACHE_ENV, str(shared))
    assert tune_gnss_ekf(DATA, one, **grid) == fresh
    assert not list(shared.iterdir())
    # the scoring likewise; its mean NIS per record is estimate_record's
    monkeypatch.delenv(RESULT_CACHE_ENV)
    sc = ("berthing/berthing_12-Nov-2020_11_07_23.csv",)
    scored = score_gnss_ekf(DATA, 0.005, 0.005, sc)
    monkeypatch.setenv(RESULT_CACHE_ENV, str(cache))
    assert score_gnss_ekf(DATA, 0.005, 0.005, sc) == scored
    assert score_gnss_ekf(DATA, 0.005, 0.005, sc) == scored
    assert len(list(cache.glob("score_gnss_ekf-*.json"))) == 1
    from workbench.data.records import read_record

    ref = estimate_record(read_record(DATA / sc[0]), "gnss-ekf", q_acc=0.005, q_rate=0.005)
    assert scored["per_record"][0]["nis_mean"] == ref["nis_mean"]
