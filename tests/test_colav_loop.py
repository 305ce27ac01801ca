"""The avoidance layer in the closed loop: path follower, [colav] table, --set, predictors.

One KVLCC2 (MMG) run of the ``kvlcc2-los-gnss-ekf`` loop on a straight leg without
wind, with a user layer that orders a 30 deg course offset: the layer's answer
reaches the autopilot and the propeller, and the two own-ship predictors of the
SB-MPC are scored against the run that happened. Target of the predictors: their
position error 600 s ahead stays inside the SB-MPC's planning margin
(``margin * safety_distance`` = 400 m with the defaults), the room the cost keeps
beyond the safety distance.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import workbench as wb
from controllers.colav.prediction import NomotoPrediction, PlantPrediction
from controllers.colav.sbmpc import SBMPC
from controllers.colav.vo import VelocityObstacle
from workbench.cli.run import parse_overrides
from workbench.sim.engine import build
from workbench.sim.scenario import ScenarioError


class FixedCourse:
    """A user layer: from t = 10 s the course ``course`` and ``factor`` times the speed."""

    rate_hz = 1.0

    def __init__(self, course: float, factor: float) -> None:
        self.course, self.factor = course, factor

    def reset(self) -> None:
        pass

    def decide(self, t, own, tracks, nominal):
        course = self.course if t >= 10.0 else nominal["course"]
        return {"course": course, "speed": self.factor * nominal["speed"]}


def _straight(duration: float):
    return wb.load_scenario("kvlcc2-los-gnss-ekf").with_overrides({
        "scenario.duration": duration, "environment.wind.speed": 0.0,
        "reference.waypoints": [[0.0, 0.0], [30000.0, 0.0]]})


@pytest.fixture(scope="module")
def offset_run():
    return wb.run(_straight(620.0), colav=FixedCourse(math.radians(30.0), 1.0), progress=False)


def test_user_layer_steers_the_path_follower(offset_run):
    """The layer's course reaches the autopilot: the ship settles on 30 deg (within 2 deg,
    the overshoot of the course loop included) and the propeller keeps the straight-run
    rpm (factor 1)."""
    log = offset_run.log
    assert offset_run.status == "ok"
    cog = np.degrees(log.state("psi") + np.arctan2(log.state("v"), log.state("u")))
    assert abs(cog[-1] - 30.0) < 2.0
    plant = wb.load_ship("kvlcc2")
    _, u0 = plant.straight_run(plant.service_speed)
    assert np.allclose(log.series("cmd.n"), u0[plant.input_index("n")])
    off = log.series("diag.colav_course_offset")
    assert np.all(off[: 99] == 0.0) and np.degrees(off[200]) > 1.0


def test_speed_factor_acts_on_the_propeller():
    """A speed factor 0.5 commands half the straight-run rpm."""
    res = wb.run(_straight(20.0), colav=FixedCourse(0.0, 0.5), progress=False)
    plant = wb.load_ship("kvlcc2")
    _, u0 = plant.straight_run(plant.service_speed)
    assert np.allclose(res.log.series("cmd.n"), 0.5 * u0[plant.input_index("n")])


def test_predictors_against_the_mmg_loop(offset_run):
    """K-T (with the factory's speed-loss and delay calibration) and full-plant
    predictions of the 30 deg offset from t = 10 s, against the run, 600 s ahead, within
    the planning margin (400 m). The measured errors of this run are in
    docs/data/colav-prediction.json (benchmarks/colav_prediction.py; the K-T model keeps
    too much speed through the turn; with the first default margin, 300 m, it failed, and
    the default was raised to cover it)."""
    log = offset_run.log
    sc = _straight(620.0).with_overrides({"colav.type": "sbmpc"})
    layer = build(sc).controller.avoidance
    kt = layer.predictor
    assert isinstance(kt, NomotoPrediction) and kt.turn_speed_loss > 0.0
    k0 = 100                                   # t = 10 s (tick 0.1 s)
    own = {k: float(log.state(k)[k0]) for k in ("x", "y", "psi", "u", "v", "r")}
    own["cog"] = own["psi"] + math.atan2(own["v"], own["u"])
    own["sog"] = math.hypot(own["u"], own["v"])
    plant = wb.load_ship("kvlcc2")
    x0, u0 = plant.straight_run(plant.service_speed)
    g = build(sc).controller.autopilot.gains
    from plants.embedded import EmbeddedModel
    full = PlantPrediction(EmbeddedModel.from_plant(plant), x0, u0, g.Kp, g.Kd,
                           plant.rudder_limit, "n", 1, 10.0, compiled=False)
    ks = k0 + 6000                             # 600 s later
    margin = layer.margin * layer.safety_distance
    for pred in (kt, full):
        p = pred.predict(own, 0.0, plant.service_speed, np.array([math.radians(30.0)]),
                         np.array([1.0]), 10.0, 60)
        err = math.hypot(p.x[0, 0, -1] - log.state("x")[ks], p.y[0, 0, -1] - log.state("y")[ks])
        assert err < margin, type(pred).__name__


def test_colav_table_builds_the_layer_into_the_los_follower():
    sc = _straight(10.0).with_overrides({"colav.type": "vo", "colav.safety_distance": 1200.0,
                                         "colav.speed_factors": [0.5, 1.0]})
    c = build(sc).controller
    assert isinstance(c.avoidance, VelocityObstacle)
    assert c.avoidance.safety_distance == 1200.0
    assert c.commands == ("delta", "n")
    sb = build(_straight(10.0).with_overrides({
        "colav.type": "sbmpc", "colav.course_offsets": [-30.0, 0.0, 30.0]})).controller
    assert isinstance(sb.avoidance, SBMPC)
    assert np.allclose(np.degrees(sb.avoidance.offsets), [-30.0, 0.0, 30.0])


@pytest.mark.parametrize("over,match", [
    ({"colav.type": "mpc"}, "colav.type"),
    ({"colav.type": "vo", "colav.horizon": 600.0}, "unknown key"),
    ({"colav.type": "sbmpc", "colav.safety_distance": -5.0}, "safety_distance"),
    ({"colav.type": "sbmpc", "colav.model": "rk4"}, "colav.model"),
])
def test_colav_table_is_validated_on_load(over, match):
    with pytest.raises(ScenarioError, match=match):
        _straight(10.0).with_overrides(over)


def test_parse_overrides_values_and_errors():
    assert parse_overrides(["a.b=1", "a.c=2.5", "a.d=true", "a.e=vo", "a.f=0.5,1"]) == {
        "a.b": 1, "a.c": 2.5, "a.d": True, "a.e": "vo", "a.f": [0.5, 1]}
    from plants.errors import InputError
    for bad in (["a.b"], ["=1"], ["a..b=1"], ["a.b="], ["a.b=1", "a.b=2"], ["a.b=1,,2"]):
        with pytest.raises(InputError):
            parse_overrides(bad)
    # a bracketed value is a TOML array (nested lists, which a,b,c cannot express)
    assert parse_overrides(["reference.heading=[[0, 20], [300, -10.5]]"]) == {
        "reference.heading": [[0, 20], [300, -10.5]]}
    with pytest.raises(InputError, match=r"--set 'a.b=\[\[0, 20\]': '\[\[0, 20\]' is not a "
                                         r"TOML array .*; expected e.g. \[\[0, 20\], \[300, -10\]\]"):
        parse_overrides(["a.b=[[0, 20]"])


def test_cli_run_set_reports_a_bad_override_as_one_json_document():
    out = subprocess.run([sys.executable, "-m", "workbench", "run", "kvlcc2-los-gnss-ekf",
                          "--set", "colav.type=sbmp", "--json"], capture_output=True, text=True,
                         check=False)
    assert out.returncode == 2
    doc = json.loads(out.stdout)
    assert "colav.type" in doc["error"]


def test_follower_reads_tracks_from_the_reference_and_holds_the_decision():
    """The path follower hands ``reference["tracks"]`` to the layer at its rate (0.2 Hz)
    and holds the answer in between: a head-on target at 6 km gives a starboard offset
    that stays while the next 5 s pass, even with the target gone from the list."""
    from dataclasses import dataclass, field

    @dataclass
    class Tr:
        x: float
        y: float
        vn: float
        ve: float
        track_id: str = "a"
        mmsi: int | None = None
        P: np.ndarray = field(default_factory=lambda: np.zeros((4, 4)))
        length: float | None = 320.0
        beam: float | None = 58.0

    c = build(_straight(10.0).with_overrides({"colav.type": "sbmpc"})).controller
    c.reset()
    U = 7.9732
    est = {"x": 0.0, "y": 0.0, "psi": 0.0, "cog": 0.0, "sog": U, "r": 0.0, "u": U, "v": 0.0,
           "course_rate": 0.0}
    out = c.step(0.0, est, {"tracks": [Tr(6000.0, 0.0, -U, 0.0)], "speed": U})
    off = c.diagnostics()["colav_course_offset"]
    assert math.degrees(off) >= 30.0 and set(out) == {"delta", "n"}
    for k in range(1, 50):
        c.step(0.1 * k, est, {"speed": U})
        assert c.diagnostics()["colav_course_offset"] == off
    c.step(5.0, est, {"speed": U})                      # next decision: no tracks
    assert c.diagnostics()["colav_course_offset"] == 0.0


def test_return_on_the_layers_intercept_with_the_alos_integral_frozen():
    """After an avoidance the ALOS follower of ``kvlcc2-imazu-01`` (lookahead 700 m)
    regains the route on the layer's ``return_angle`` (30 deg) instead of the lookahead's
    atan(1500 / 700) = 65 deg, and its crab-angle estimate stays frozen while the ship
    closes the route; once the cross-track error is inside 1 % of the lookahead and no
    longer closing, the integral runs again (ALOS: beta_hat += h gamma Delta y_e /
    sqrt(Delta^2 + y_e^2), Fossen 2023)."""

    class Away:
        rate_hz = 1.0
        return_angle = math.radians(30.0)

        def reset(self) -> None:
            pass

        def decide(self, t, own, tracks, nominal):
            off = math.radians(60.0) if t < 5.0 else 0.0
            return {"course": nominal["course"] + off, "speed": nominal["speed"]}

    c = build(wb.load_scenario("kvlcc2-imazu-01").with_overrides(
        {"scenario.duration": 10.0})).controller
    c.attach_avoidance(Away())
    c.reset()
    U = 7.9732

    def est(y: float) -> dict[str, float]:
        return {"x": 1000.0, "y": y, "psi": 0.0, "cog": 0.0, "sog": U, "r": 0.0, "u": U,
                "v": 0.0}

    for k in range(5):                                   # avoiding: offset held
        c.step(float(k), est(0.0), {"speed": U})
    for k in range(5, 20):                               # back: closing 10 m/s from 1500 m
        c.step(float(k), est(1500.0 - 10.0 * (k - 5)), {"speed": U})
        d = c.diagnostics()
        assert abs(d["psi_d_los"]) == pytest.approx(math.radians(30.0), abs=1e-12)
        assert d["beta_hat"] == 0.0
    gamma, D, h = c.guidance.gamma, c.guidance.delta, 0.1
    c.step(20.0, est(3.0), {"speed": U})                 # inside 7 m, closing fast: frozen
    assert c.diagnostics()["beta_hat"] == 0.0
    c.step(20.1, est(3.0), {"speed": U})                 # no longer closing: integrates
    assert c.diagnostics()["beta_hat"] == pytest.approx(h * gamma * D * 3.0 / math.hypot(D, 3.0))
