"""Baselines (save/check with per-metric tolerances) and the closed-loop pytest helper.

The campaign is the built-in ``kvlcc2-heading-autopilot`` scenario shortened to
10 s (runs are deterministic, so a baseline of a campaign checks against the
same campaign exactly). Tolerance arithmetic is checked against hand-computed
limits ``base +- (abs + rel |base|)``.
"""

from __future__ import annotations

import copy
import json

import pytest

from plants.errors import InputError
from workbench.campaign.baseline import (
    Tolerance,
    check_baseline,
    load_baseline,
    load_summary,
    make_baseline,
    parse_tolerance,
    save_baseline,
)
from workbench.campaign.runner import run_campaign
from workbench.sim.scenario import load_scenario
from workbench.testing import (
    assert_closed_loop,
    assert_matches_baseline,
    check_bounds,
    closed_loop_test,
)

SCENARIO = "kvlcc2-heading-autopilot"


@pytest.fixture(scope="module")
def scen():
    return load_scenario(SCENARIO).with_overrides({"scenario.duration": 10.0})


@pytest.fixture(scope="module")
def store(scen, tmp_path_factory):
    out = tmp_path_factory.mktemp("campaign")
    run_campaign(scen, 4, executor="serial", out_dir=out, progress=False)
    return out


# ----------------------------------------------------------------------------- tolerances


def test_tolerance_limits_are_abs_plus_rel_times_base():
    ok, lo, hi = Tolerance(rel=0.05, abs=0.1).allows(10.0, 10.55)
    assert (lo, hi) == pytest.approx((9.4, 10.6)) and ok
    assert not Tolerance(rel=0.05, abs=0.1).allows(-10.0, -10.7)[0]  # |base| for negatives
    up = Tolerance(rel=0.0, abs=1.0, side="upper")
    assert up.allows(5.0, -100.0)[0] and not up.allows(5.0, 6.5)[0]
    low = Tolerance(rel=0.0, abs=1.0, side="lower")
    assert low.allows(5.0, 100.0)[0] and not low.allows(5.0, 3.5)[0]


@pytest.mark.parametrize(
    "text, metric, tol",
    [
        ("e=rel:0.1", "e", Tolerance(rel=0.1, abs=1e-9)),
        ("e=abs:0.5,upper", "e", Tolerance(rel=0.05, abs=0.5, side="upper")),
        ("rel:0.2,abs:1,lower", None, Tolerance(rel=0.2, abs=1.0, side="lower")),
    ],
)
def test_parse_tolerance(text, metric, tol):
    assert parse_tolerance(text) == (metric, tol)


@pytest.mark.parametrize(
    "text, match",
    [("e=pct:3", "is not rel:X"), ("e=rel:x", "is not a number"), ("e=rel:-1", "rel = -1.0"),
     ("=rel:1", "metric name"), ("e=", "expected rel:X")],
)
def test_parse_tolerance_rejects(text, match):
    with pytest.raises(InputError, match=match):
        parse_tolerance(text)


# ----------------------------------------------------------------------------- save / check


def test_baseline_of_a_campaign_checks_against_itself(store, tmp_path):
    camp = load_summary(store)
    assert camp["runs"] == 4 and camp["scenario"] == SCENARIO
    path = save_baseline(make_baseline(camp), tmp_path / "b.json")
    base = load_baseline(path)
    assert base["metrics"]["rudder_rms_deg"]["mean"] == camp["summary"]["rudder_rms_deg"]["mean"]
    assert set(base["metrics"]["rudder_rms_deg"]) >= {"mean", "p95", "worst"}
    assert set(base["metrics"]["completed"]) == {"kind", "n", "mean"}  # bool: fraction only
    res = check_baseline(base, camp)
    assert res.passed and not res.failures() and not res.missing and not res.notes
    assert len(res.checks) > 10


def test_a_drifted_metric_fails_and_a_wider_tolerance_passes(store):
    camp = load_summary(store)
    base = make_baseline(camp, {"rudder_rms_deg": Tolerance(rel=0.05, abs=0.0)})
    drifted = copy.deepcopy(camp)
    mean = camp["summary"]["rudder_rms_deg"]["mean"]
    drifted["summary"]["rudder_rms_deg"]["mean"] = mean * 1.08  # +8 % > 5 %
    res = check_baseline(base, drifted)
    assert not res.passed
    (f,) = res.failures()
    assert (f["metric"], f["stat"]) == ("rudder_rms_deg", "mean")
    assert f["upper"] == pytest.approx(mean * 1.05)
    assert check_baseline(base, drifted, {"rudder_rms_deg": Tolerance(rel=0.1)}).passed
    # one-sided: an improvement (decrease) of an error-like metric passes
    better = copy.deepcopy(camp)
    better["summary"]["rudder_rms_deg"]["mean"] = mean * 0.5
    assert not check_baseline(base, better).passed
    assert check_baseline(base, better, {"rudder_rms_deg": Tolerance(side="upper")}).passed


def test_a_missing_metric_fails_and_a_new_one_is_listed(store):
    camp = load_summary(store)
    base = make_baseline(camp)
    fewer = copy.deepcopy(camp)
    del fewer["summary"]["rudder_rms_deg"]
    fewer["summary"]["brand_new"] = fewer["summary"]["final_x_m"]
    res = check_baseline(base, fewer)
    assert not res.passed and res.missing == ["rudder_rms_deg"] and res.new == ["brand_new"]


def test_unfinished_store_and_bad_files_are_rejected(scen, tmp_path):
    (tmp_path / "x.json").write_text('{"no": 1}')
    with pytest.raises(InputError, match="key 'summary'"):
        load_summary(tmp_path / "x.json")
    with pytest.raises(InputError, match="format"):
        load_baseline(tmp_path / "x.json")
    with pytest.raises(InputError, match="does not exist"):
        load_baseline(tmp_path / "none.json")
    with pytest.raises(InputError, match="no manifest"):
        load_summary(tmp_path)

    def stop(rec):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(scen, 3, executor="serial", out_dir=tmp_path / "s", on_record=stop,
                     progress=False)
    with pytest.raises(InputError, match="2 of 3 planned runs are not finished"):
        load_summary(tmp_path / "s")


def test_cli_save_and_check_exit_codes(store, tmp_path, capsys):
    from workbench.cli import main

    b = tmp_path / "base.json"
    assert main(["baseline", "save", str(store), "--baseline", str(b), "--json",
                 "--tolerance", "rudder_rms_deg=rel:0.01,upper"]) == 0
    saved = json.loads(capsys.readouterr().out)
    assert saved["tolerances"]["rudder_rms_deg"] == {"rel": 0.01, "abs": 1e-9, "side": "upper"}
    assert main(["baseline", "check", str(store), "--baseline", str(b), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["passed"] is True and doc["missing"] == []
    # a campaign JSON document (campaign --json) whose worst rudder rms grew 2 %
    camp = load_summary(store)
    camp["summary"]["rudder_rms_deg"]["worst"]["value"] *= 1.02
    f = tmp_path / "campaign.json"
    f.write_text(json.dumps({"scenario": camp["scenario"], "runs": [{}] * 4,
                             "summary": camp["summary"]}))
    assert main(["baseline", "check", str(f), "--baseline", str(b), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert [(c["metric"], c["stat"]) for c in doc["checks"] if not c["passed"]] == [
        ("rudder_rms_deg", "worst")]


# ----------------------------------------------------------------------------- pytest helper

#: bounds that follow from the scenario itself: the rudder limit is 35 deg
#: ([actuators.rudder].limit), the run covers its 10 s, and the direct observer's
#: heading error is the sensor's white noise (0.1 deg std) plus its 0.5 deg bias
#: (rms = sqrt(0.5^2 + 0.1^2) = 0.51 deg, bounded here by 0.45 .. 0.6 deg).
BOUNDS = {"max_abs_rudder_deg": (0.0, 35.0), "completed": True, "sim_time_s": (10.0, 10.0),
          "est_psi_rms_deg": (0.45, 0.6)}

test_generated_closed_loop_case = closed_loop_test(
    load_scenario(SCENARIO).with_overrides({"scenario.duration": 10.0}), seeds=[1, 2],
    bounds=BOUNDS)


def test_assert_closed_loop_passes_and_reports_violations_with_seed(scen):
    recs = assert_closed_loop(scen, [1, 2], BOUNDS)
    assert [r["seed"] for r in recs] == [1, 2]
    with pytest.raises(AssertionError, match=r"seed 2: max_abs_rudder_deg = .* > upper bound"):
        assert_closed_loop(scen, [1, 2], {"max_abs_rudder_deg": 1e-3})
    with pytest.raises(AssertionError, match="metric 'nope' missing"):
        assert_closed_loop(scen, [1], {"nope": 1.0})


def test_check_bounds_cases():
    rec = {"seed": 5, "variant": {"k": 1}, "status": "ok",
           "metrics": {"a": 2.0, "b": False, "c": None}}
    assert check_bounds(rec, {"a": (1.0, 3.0)}) == []
    (msg,) = check_bounds(rec, {"a": (2.5, None)})
    assert msg == "seed 5 {'k': 1}: a = 2 < lower bound 2.5"
    assert check_bounds(rec, {"b": True}) == ["seed 5 {'k': 1}: b = False, expected True"]
    assert "expected a finite number" in check_bounds(rec, {"c": 1.0})[0]
    err = {"seed": 1, "status": "error", "message": "boom", "metrics": {}}
    assert check_bounds(err, {"a": 1.0}) == ["seed 1: status 'error' (boom); expected ok"]
    with pytest.raises(InputError, match="lower bound above upper bound"):
        check_bounds(rec, {"a": (3.0, 1.0)})
    with pytest.raises(InputError, match="expected an upper bound"):
        check_bounds(rec, {"a": "small"})


def test_assert_matches_baseline_passes_on_the_same_campaign_and_fails_on_drift(
        scen, store, tmp_path):
    path = save_baseline(make_baseline(load_summary(store)), tmp_path / "b.json")
    check = assert_matches_baseline(scen, path, runs=4, out_dir=tmp_path / "same")
    assert check.passed and check.checks
    # 4x the wind (10 -> 40 m/s) moves the rudder statistics far outside 5 %
    windy = scen.with_overrides({"environment.wind.speed": 40.0})
    with pytest.raises(AssertionError, match=r"rudder_rms_deg mean = .* outside"):
        assert_matches_baseline(windy, path, runs=4, out_dir=tmp_path / "windy")
