"""System identification from records: kernel, identifiability, CLI, committed set.

References: the kernel is checked against the project's own RK4 stepper
(:class:`workbench.dynamics.integrate.Stepper`, same tableau) and its sensitivities
against central finite differences; the identifiability tests fit records
simulated from a known parameter set with white noise back to that set; the
committed identified set is checked by the independent replay tool.
"""

from __future__ import annotations

import json
import math
import re
import shlex
import tomllib
from pathlib import Path

import numpy as np
import pytest
from benchmark_scripts import load

from plants.errors import InputError
from plants.registry import DATA_DIR, available_ships, load_ship
from workbench.cli import main
from workbench.data.fit import (
    fit,
    free_parameters,
    read_records,
    synthetic_record,
    write_record,
)
from workbench.data.records import read_record, shared_data_dir
from workbench.dynamics.integrate import Stepper
from workbench.dynamics.kernel import TrajectoryKernel

NOISE_NOMOTO = {"x": 0.5, "y": 0.5, "psi": math.radians(0.2), "r": math.radians(0.01)}


def _nomoto_records(true, seeds=(1, 2), duration=1200.0):
    t = np.arange(0.0, duration + 0.01, 1.0)
    out = []
    for s in seeds:
        rng = np.random.default_rng(10 + s)
        delta = np.repeat(rng.uniform(-0.35, 0.35, t.size // 60 + 1), 60)[: t.size]
        out.append(synthetic_record(true, t, delta, noise=NOISE_NOMOTO, seed=s, name=f"syn{s}"))
    return out


def test_kernel_matches_stepper_and_finite_differences(monkeypatch):
    """Batched kernel = the RK4 stepper to rounding; sensitivities = central differences.

    CasADi's virtual machine evaluates the kernel here (no C compile in CI); the
    generated C code evaluates the same expression graph.
    """
    monkeypatch.setenv("WORKBENCH_NO_COMPILE", "1")
    plant = load_ship("esso-osaka-3m")
    x0, u0 = plant.straight_run(0.3)
    N = 120
    U = np.tile(u0, (N, 1))
    U[:, 0] = 0.3 * np.sin(0.05 * np.arange(N))
    W = np.tile([0.8, 1.0], (N, 1))
    k = TrajectoryKernel(plant, free=("Nr",), substeps=2, chunk=40)
    X = k.simulate(np.tile(x0, (3, 1)), U, 0.1, W)
    s = Stepper(plant)
    x = x0.copy()
    for i in range(N):
        for _ in range(2):
            x = s.step(x, U[i], W[i], 0.05)
    np.testing.assert_allclose(X[:, -1], np.tile(x, (3, 1)), rtol=0, atol=1e-11)
    # lanes (trajectories stepped together) give the same results, padding included
    th = k.theta0 * np.array([[1.0], [1.1], [0.9]])
    X1 = k.simulate(np.tile(x0, (3, 1)), U, 0.1, W, th)
    kl = TrajectoryKernel(plant, free=("Nr",), substeps=2, chunk=40, lanes=2)
    np.testing.assert_array_equal(kl.simulate(np.tile(x0, (3, 1)), U, 0.1, W, th), X1)
    Xs, S = k.sensitivities(x0, U, 0.1, W)
    d = 1e-5
    Xp = k.simulate(x0, U, 0.1, W, k.theta0 + d)
    Xm = k.simulate(x0, U, 0.1, W, k.theta0 - d)
    fd = (Xp - Xm) / (2 * d)
    assert np.max(np.abs(S[:, :, 0] - fd)) < 1e-5 * max(1.0, np.max(np.abs(fd)))


def test_fit_recovers_nomoto_parameters_from_noisy_records():
    """K', T' of a first-order Nomoto ship, from 0.8 K' and 1.25 T', back to within 2 %.

    Noise: 0.5 m position, 0.2 deg heading (Froude-scaled FRT-DS-ESSO levels at
    L = 161 m); windows start from the noisy recorded state, so the estimate
    carries an errors-in-variables bias, of well under the 2 % tolerance here.
    """
    true = load_ship("cargo-nomoto1")
    base = type(true)(true.params.replace(K_prime=3.86 * 0.8, T_prime=5.15 * 1.25))
    recs = _nomoto_records(true)
    res = fit(base, ["K_prime", "T_prime"], recs[:1], recs[1:], method="both", duration=120,
              popsize=8, generations=8, iterations=6, seed=3)
    assert res.parameters["K_prime"] == pytest.approx(3.86, rel=0.02)
    assert res.parameters["T_prime"] == pytest.approx(5.15, rel=0.02)
    assert res.cost_after < 0.01 * res.cost_before
    assert np.all(np.isfinite(res.standard_errors)) and res.poorly_determined() == {}
    assert res.at_bounds() == []
    # validation windows were not fitted, yet improve
    v = res.summary("validation")
    assert v["final_position_error_sum_m_after"] < 0.2 * v["final_position_error_sum_m_before"]


def test_fit_reports_undetermined_parameter_and_recovers_mmg(monkeypatch):
    """Low-speed MMG: Y'_v and N'_r come back within 3 %; C3 (reverse thrust, acting
    only when the propeller turns astern) is undetermined by ahead-only records and
    reported as such (infinite standard error), not silently kept."""
    monkeypatch.setenv("WORKBENCH_NO_COMPILE", "1")  # VM: no C compile of the Jacobian in CI
    true0 = load_ship("esso-osaka-3m")
    true = type(true0)(true0.params.replace(Yv=-0.3728 * 0.8, Nr=-0.04849 * 1.3))
    t = np.arange(0.0, 240.0 + 1e-9, 0.1)
    rng = np.random.default_rng(5)
    delta = np.repeat(rng.uniform(-0.6, 0.6, t.size // 100 + 1), 100)[: t.size]
    noise = {"x": 0.005, "y": 0.005, "psi": math.radians(0.1), "u": 0.002, "v": 0.002,
             "r": math.radians(0.05)}
    rec = synthetic_record(true, t, delta, n=np.full(t.size, 10.0),
                           wind_speed=np.full(t.size, 0.5), wind_dir=np.full(t.size, 1.0),
                           noise=noise, seed=7, name="syn-mmg")
    res = fit(true0, ["Yv", "Nr", "C3"], [rec], method="gauss-newton", duration=30,
              iterations=8)
    assert res.parameters["Yv"] == pytest.approx(-0.3728 * 0.8, rel=0.03)
    assert res.parameters["Nr"] == pytest.approx(-0.04849 * 1.3, rel=0.03)
    assert math.isinf(res.standard_errors[2])
    assert "C3" in res.poorly_determined() and "Yv" not in res.poorly_determined()


def test_cli_fit_writes_loadable_ship_and_resumes(tmp_path, capsys):
    """``workbench fit --json``: the contract keys, a loadable TOML, resume, disjointness."""
    true = load_ship("cargo-nomoto1")
    recs = _nomoto_records(true, seeds=(1, 2), duration=600.0)
    files = [write_record(r, tmp_path / f"{r.name}.csv") for r in recs]
    assert np.allclose(read_record(files[0]).x, recs[0].x, atol=1e-6)
    out = tmp_path / "nomoto-si.toml"
    argv = ["fit", str(files[0]), "--ship", "cargo-nomoto1", "--free", "K_*", "T_*",
            "--validate", str(files[1]), "--out", str(out), "--method", "cmaes",
            "--window", "120", "--popsize", "6", "--generations", "3",
            "--validation-stride", "30", "--json"]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    for key in ("parameters", "standard_errors", "train", "validation", "cost_before",
                "cost_after"):
        assert key in doc
    assert set(doc["train"][0]) >= {"record", "start_s", "duration_s",
                                    "final_position_error_m", "heading_error_rms_deg"}
    # 120 s validation windows every 30 s of a 600 s record: starts 0, 30, ... 480 s
    assert len(doc["validation"]) == 17 and doc["validation"][0]["record"] == "syn2"
    ship = load_ship(out)
    assert ship.p["K_prime"] == pytest.approx(doc["parameters"]["K_prime"])
    # every setting of the run is in [fit], bound parameters get no standard error, and
    # the stored command reproduces the set (same seed: the same parameters)
    f = tomllib.loads(out.read_text())["fit"]
    assert (f["method"], f["window_duration_s"], f["popsize"], f["generations"],
            f["gauss_newton_iterations"], f["seed"], f["prior"], f["sigma0"]) == (
        "cmaes", 120.0, 6, 3, 10, 1, 1e-3, 0.3)
    # the Nomoto plant has no u, v states: weight 0 (the fit's rule), the others default 1
    assert f["weights"] == {"x": 1.0, "y": 1.0, "psi": 1.0, "u": 0.0, "v": 0.0, "r": 1.0}
    assert set(f["noise_sigma"]) >= {"x", "psi"}
    assert (f["validation_window_stride_s"], f["window_weighting"]) == (30.0, "equal")
    assert set(f["on_bound"]) == set(doc["at_bounds"])
    assert set(f["standard_errors"]) == set(f["free"]) - set(f["on_bound"])
    cmd = shlex.split(f["command"])
    assert cmd[:2] == ["workbench", "fit"] and "--generations" in cmd
    assert cmd[cmd.index("--validation-stride") + 1] == "30"
    again = tmp_path / "again.toml"
    cmd[cmd.index("--out") + 1] = str(again)
    assert main([*cmd[1:], "--json"]) == 0
    capsys.readouterr()
    assert load_ship(again).p["K_prime"] == ship.p["K_prime"]
    # resume: more generations continue the checkpointed run (3 generations kept)
    argv[argv.index("3")] = "5"
    assert main(argv) == 0
    doc2 = json.loads(capsys.readouterr().out)
    assert [h["cost"] for h in doc2["history"][:3]] == [h["cost"] for h in doc["history"]]
    assert len(doc2["history"]) == 5
    # the fit must never see a validation record
    bad = argv[:]
    bad[bad.index("--validate") + 1] = str(files[0])
    assert main(bad) == 2
    # regime weighting needs FRT-DS-ESSO record names (berthing_, turn, zigzag_, random_)
    assert main([*argv, "--window-weighting", "regime"]) == 2
    assert "record = 'syn1': expected a name starting with one of" in capsys.readouterr().out
    with pytest.raises(InputError, match="matches no parameter"):
        free_parameters(true, ["nothing*"])


SI = DATA_DIR / "esso-osaka-3m-si.toml"
ROOT = Path(__file__).resolve().parents[1]
#: Honest levels of the committed set on its validation windows (replayed), pinned where
#: the targets are not the figure: median per-window ratio, berthing ratio of sums.
MEDIAN_LEVEL = 0.66
BERTHING_LEVEL = 0.8


def _split_by_rule(names: set[str]) -> set[str]:
    """The documented split rule, applied to record names (independent of the file):
    per type, the last complete run of each test day (not a cut, not a part ``_N``, with
    no cut of it in the set); a type run on one day only gives its last two."""
    def key(n):  # (type, day, start time) from e.g. turn_14-Sep-2020_15_47_33
        m = re.fullmatch(r"(berthing|turn|zigzag|random)_(\d\d-\w{3}-\d{4})_(\d\d_\d\d_\d\d)", n)
        return m and (m[1], m[2], m[3])
    cut_of = {n.replace("turn_cut_", "turn_") for n in names if n.startswith("turn_cut_")}
    runs = [key(n) for n in names if key(n) and n not in cut_of]
    out = set()
    for kind in {k[0] for k in runs}:
        days = sorted({k[1] for k in runs if k[0] == kind})
        for day in days:
            last = sorted(k for k in runs if k[:2] == (kind, day))[-(2 if len(days) == 1 else 1):]
            out |= {f"{k[0]}_{k[1]}_{k[2]}" for k in last}
    return out


def test_committed_set_is_registered_with_disjoint_split():
    """The split is the documented rule on the record names (two per type, rule in
    [fit].split_rule), training = the rest but the duplicate cut, and disjoint."""
    doc = tomllib.loads(SI.read_text())
    assert "esso-osaka-3m-si" in available_ships()
    tr = {r.replace("_cut_", "_") for r in doc["fit"]["train_records"]}
    va = {r.replace("_cut_", "_") for r in doc["fit"]["validation_records"]}
    assert tr and va and not (tr & va)
    excluded = "turn_cut_14-Sep-2020_15_58_08"  # a cut of a training record (the rule)
    names = set(doc["fit"]["train_records"]) | set(doc["fit"]["validation_records"]) | {
        excluded}
    if shared_data_dir() is not None:
        assert names == {p.stem for p in shared_data_dir().glob("*/*.csv")}
    assert _split_by_rule(names) == set(doc["fit"]["validation_records"])
    assert set(doc["fit"]["train_records"]) == names - _split_by_rule(names) - {excluded}
    assert "last complete run" in doc["fit"]["split_rule"] and excluded in doc["fit"]["split_rule"]
    # the rule's remark, checked on the dates: the parts of the 6 Aug random run and
    # turn_14-Sep-2020_15_58_08 (training) are later than validation records of their type
    from datetime import datetime

    def when(n):
        m = re.search(r"(\d\d-\w{3}-\d{4})_(\d\d_\d\d_\d\d)", n)
        return datetime.strptime(f"{m[1]} {m[2]}", "%d-%b-%Y %H_%M_%S")

    va_names = doc["fit"]["validation_records"]
    for later in ("random_06-Aug-2020_16_24_25_1", "turn_14-Sep-2020_15_58_08"):
        assert later in doc["fit"]["train_records"]
        kind = later.split("_")[0]
        assert any(when(later) > when(v) for v in va_names if v.startswith(kind))
    # the script that made the set holds the same lists
    fit_si = load("fit_esso_si")
    assert {Path(v).stem for v in fit_si.VALIDATION} == set(doc["fit"]["validation_records"])
    assert fit_si.SPLIT_RULE == doc["fit"]["split_rule"]


def test_committed_set_stores_its_settings_and_bounds():
    """[fit] holds every argument benchmarks/fit_esso_si.py passes (its SETTINGS), the
    command, the input clipping, the regime weights (recomputed here: N / (G n_g) over
    the training windows), and the parameters on a bound (recomputed here from
    [parameters] and [fit.bounds]) with no standard error; the docs list the same
    command and bound set."""
    from workbench.data.fit.regimes import regime_of, regime_weights

    doc = tomllib.loads(SI.read_text())
    f, par = doc["fit"], doc["parameters"]
    st = load("fit_esso_si").SETTINGS
    assert (f["method"], f["window_duration_s"], f["window_stride_s"],
            f["max_windows_per_record"], f["weights"], f["prior"], f["spread"], f["popsize"],
            f["generations"], f["sigma0"], f["gauss_newton_iterations"], f["seed"],
            f["validation_window_stride_s"], f["window_weighting"]) == (
        st["method"], st["duration"], st["duration"], st["max_windows_per_record"],
        st["weights"], st["prior"], st["spread"], st["popsize"], st["generations"],
        st["sigma0"], st["iterations"], st["seed"], st["validation_stride"],
        st["window_weighting"])
    assert f["command"] == "python benchmarks/fit_esso_si.py"
    assert "clipped to the ship's limits as replay clips them" in f["input_policy"]
    assert f["clipped_train_samples"] == sum(w["clipped_samples"] for w in f["train_windows"])
    assert f["clipped_train_samples"] > 0  # the records overshoot the rudder limit
    assert f["regime_weights"] == pytest.approx(
        regime_weights([w["record"] for w in f["train_windows"]]))
    assert {regime_of(w["record"]) for w in f["train_windows"]} == set(f["regime_weights"])
    on = [n for n in f["free"] if min(abs(par[n] - b) for b in f["bounds"][n])
          <= 1e-6 * (f["bounds"][n][1] - f["bounds"][n][0])]
    assert f["on_bound"] == on
    assert set(f["standard_errors"]) == set(f["free"]) - set(on)
    assert set(f.get("poorly_determined", {})) <= set(f["free"])
    text = (ROOT / "docs" / "system_identification.md").read_text()
    assert f["command"] in text
    assert f"On a bound ({len(on)} of {len(f['free'])}; no standard error" in text
    assert ", ".join(on) in text


@pytest.mark.skipif(shared_data_dir() is None, reason="FRT-DS-ESSO records not available")
def test_committed_set_halves_validation_error_by_replay():
    """On every 60 s validation window (listed in the file; starts every 10 s), replayed
    independently: the identified set's summed final position error is at most half the
    published set's, the replayed figures equal the ones the fit wrote into the file on
    every window (the fit's windows clip their inputs as replay does, so clipped windows
    agree too, with the same clipped-sample counts), and the per-regime section of the
    docs is the one this replay generates.

    Berthing target: summed error at most 0.8x the published set's, on the held-out
    berthing records' windows (8 overlapping windows of 2 records): met (0.712). The
    median per-window ratio has no target; MEDIAN_LEVEL pins it (0.656)."""
    from workbench.data.fit.regimes import regime_report, replay_windows

    doc = tomllib.loads(SI.read_text())
    wins = doc["fit"]["validation_windows"]
    rows = replay_windows(load_ship(SI), load_ship("esso-osaka-3m"), wins, shared_data_dir())
    assert sum(r["clipped_samples"] > 0 for r in rows) >= 10  # clipped windows are checked
    for w, r in zip(wins, rows, strict=True):
        assert r["clipped_samples"] == w["clipped_samples"]
        assert r["fitted_m"] == pytest.approx(w["final_position_error_m"], rel=1e-6, abs=1e-9)
        assert r["reference_m"] == pytest.approx(w["final_position_error_m_base"], rel=1e-6,
                                                 abs=1e-9)
    rep = regime_report(rows)
    assert len(wins) >= 200
    assert rep["all"]["ratio_of_sums"] <= 0.5
    assert set(rep) == {"berthing", "turning", "zigzag", "random", "all"}
    assert rep["berthing"]["windows"] >= 8
    # honest levels of the median and the berthing regime (targets: see the docstring)
    assert rep["all"]["median_ratio"] <= MEDIAN_LEVEL
    assert rep["berthing"]["ratio_of_sums"] <= BERTHING_LEVEL
    val = load("si_validation")
    text = (ROOT / "docs" / "system_identification.md").read_text()
    assert val.section(rep, rows, "esso-osaka-3m-si", "esso-osaka-3m", doc) in text


@pytest.mark.skipif(shared_data_dir() is None, reason="FRT-DS-ESSO records not available")
def test_berthing_refit_validation_by_replay():
    """The berthing-specific refit (docs/data/esso-osaka-3m-si-berthing.toml, a study
    set), replayed on the berthing validation windows of the committed file (none of
    which either fit saw): the replay equals the per-window figures of
    docs/data/si-berthing.json, and the docs' generated section is the one those figures
    give.

    Berthing target: summed final position error at most 0.8x the published set's. NOT
    met by this study set: refitted from the current committed set it gives 1.011 over
    the 8 berthing windows (the committed set itself gives 0.712); the test pins that
    level (<= 1.02)."""
    from workbench.data.fit.regimes import regime_report, replay_windows

    path = ROOT / "docs" / "data" / "esso-osaka-3m-si-berthing.toml"
    f = tomllib.loads(path.read_text())["fit"]
    si = tomllib.loads(SI.read_text())["fit"]
    assert not {r for r in f["train_records"]} & set(si["validation_records"])
    assert all(r.startswith("berthing_") for r in f["train_records"])
    stored = json.loads((ROOT / "docs" / "data" / "si-berthing.json").read_text())["windows"]
    assert [(w["record"], w["start_s"]) for w in stored] == [
        (w["record"], w["start_s"]) for w in si["validation_windows"]]
    # the berthing windows replayed (inputs clipped at the ship's limits), as the script does
    bw = [w for w in si["validation_windows"] if w["record"].startswith("berthing_")]
    rows = replay_windows(load_ship(path), load_ship("esso-osaka-3m"), bw, shared_data_dir())
    sb = [w for w in stored if w["regime"] == "berthing"]
    for r, w in zip(rows, sb, strict=True):
        assert r["fitted_m"] == pytest.approx(w["fitted_m"], rel=1e-9)
        assert r["reference_m"] == pytest.approx(w["reference_m"], rel=1e-9)
    assert regime_report(rows)["berthing"]["ratio_of_sums"] <= 1.02
    rep = regime_report(stored)
    text = (ROOT / "docs" / "system_identification.md").read_text()
    assert load("fit_esso_si_berthing").section(rep, path.stem, f, stored) in text
    assert set(f["standard_errors"]) == set(f["free"]) - set(f["on_bound"])


def test_read_records_rejects_missing(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_records([tmp_path / "none.csv"])


def test_bad_inputs_name_the_argument():
    """Hostile inputs: each error names the argument, the value and what was expected."""
    plant = load_ship("cargo-nomoto1")
    with pytest.raises(InputError, match="not parameters of"):
        TrajectoryKernel(plant, free=("nope",), compiled=False)
    with pytest.raises(InputError, match="substeps"):
        TrajectoryKernel(plant, substeps=0, compiled=False)
    k = TrajectoryKernel(plant, compiled=False, chunk=5)
    with pytest.raises(InputError, match="h: expected finite"):
        k.simulate([0, 0, 0, 0], [[0.1]] * 10, np.full(9, 1.0))
    rec = _nomoto_records(plant, seeds=(1,), duration=100.0)[0]
    with pytest.raises(InputError, match="shorter than one window"):
        fit(plant, ["K_prime"], [rec], duration=200.0)
    with pytest.raises(InputError, match="method"):
        fit(plant, ["K_prime"], [rec], method="newton")
    with pytest.raises(InputError, match="bound of K_prime"):
        fit(plant, ["K_prime"], [rec], bounds={"K_prime": (5.0, 6.0)})


def test_kernel_input_offset_and_initial_state_sensitivities(monkeypatch):
    """Invariant: a kernel offset b of the rudder gives the trajectory of the inputs
    shifted by -b (to rounding); the sensitivities to b and to initial states given
    through ``initial`` equal central finite differences."""
    monkeypatch.setenv("WORKBENCH_NO_COMPILE", "1")
    plant = load_ship("cargo-nomoto1")
    N = 80
    U = (0.2 * np.sin(0.05 * np.arange(N)))[:, None]
    x0 = np.array([0.0, 0.0, 0.1, 0.002])
    k = TrajectoryKernel(plant, free=("K_prime",), chunk=30, input_offsets=("delta",))
    b = 0.03
    X = k.simulate(x0, U, 1.0, theta=[3.86, b])
    Xref = TrajectoryKernel(plant, chunk=30).simulate(x0, U - b, 1.0)
    np.testing.assert_allclose(X, Xref, rtol=0, atol=1e-12)
    e = np.zeros((4, 1))
    e[3, 0] = 1.0  # the initial yaw rate
    _, S = k.sensitivities(x0, U, 1.0, theta=[3.86, b], initial=e)
    assert S.shape == (N + 1, 4, 3)
    d = 1e-6
    fd_b = (k.simulate(x0, U, 1.0, theta=[3.86, b + d])
            - k.simulate(x0, U, 1.0, theta=[3.86, b - d])) / (2 * d)
    fd_r = (k.simulate(x0 + d * e[:, 0], U, 1.0, theta=[3.86, b])
            - k.simulate(x0 - d * e[:, 0], U, 1.0, theta=[3.86, b])) / (2 * d)
    for j, fd in ((1, fd_b), (2, fd_r)):
        assert np.max(np.abs(S[..., j] - fd)) < 1e-6 * max(1.0, np.max(np.abs(fd)))
    with pytest.raises(InputError, match=r"input_offsets = \['n'\]: expected distinct inputs"):
        TrajectoryKernel(plant, input_offsets=("n",))


def test_fit_recovers_rudder_offset_with_nomoto_parameters(monkeypatch):
    """Known K' = 3.86, T' = 5.15 (cargo-nomoto1) and a rudder-sensor offset: the
    recorded rudder reads 0.02 rad more than the one acting. Fitted with the input
    offset of ``delta`` from 0.8 K', 1.25 T' and no offset: K', T' back within 2 %
    (as without an offset), the offset within 1e-3 rad; it is no ship parameter. The
    same fit without the offset is biased: K' more than 10 % off."""
    monkeypatch.setenv("WORKBENCH_NO_COMPILE", "1")
    import dataclasses

    true = load_ship("cargo-nomoto1")
    base = type(true)(true.params.replace(K_prime=3.86 * 0.8, T_prime=5.15 * 1.25))
    (rec,) = _nomoto_records(true, seeds=(1,), duration=600.0)
    rec = dataclasses.replace(rec, delta=rec.delta + 0.02)
    res = fit(base, ["K_prime", "T_prime"], [rec], method="gauss-newton", duration=120,
              iterations=10, input_offsets={"delta": 0.1})
    assert res.free == ["K_prime", "T_prime", "delta_offset"]
    assert res.parameters["K_prime"] == pytest.approx(3.86, rel=0.02)
    assert res.parameters["T_prime"] == pytest.approx(5.15, rel=0.02)
    assert res.parameters["delta_offset"] == pytest.approx(0.02, abs=1e-3)
    assert set(res.plant_parameters) == {"K_prime", "T_prime"}
    assert np.all(np.isfinite(res.standard_errors))
    biased = fit(base, ["K_prime", "T_prime"], [rec], method="gauss-newton", duration=120,
                 iterations=10)
    assert abs(biased.parameters["K_prime"] / 3.86 - 1) > 0.10
