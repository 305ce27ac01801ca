"""The closed-loop engine: timing definitions, determinism, faults, results on disk, CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from controllers.base import Controller
from plants.errors import DisturbanceError
from workbench.sim import components
from workbench.sim.engine import run
from workbench.sim.results import load_result
from workbench.sim.scenario import Scenario, ScenarioError, load_scenario

NOMOTO1 = """
[scenario]
name = "step"
duration = 60.0
tick = 0.1
seed = 4

[ship]
name = "cargo-nomoto1"

[actuators.rudder]
dead_time = 1.0
rate = 1.0e6

[controller]
type = "test-const"
rate_hz = 10.0
"""


class _Const(Controller):
    commands = ("delta",)

    def __init__(self, value: float, fail_at: float | None = None) -> None:
        self.value, self.fail_at = value, fail_at

    def step(self, t: float, estimate: Any, reference: Any) -> dict[str, float]:
        if self.fail_at is not None and t >= self.fail_at - 1e-9:
            raise RuntimeError("boom")
        return {"delta": self.value}


def make_const(plant: Any, section: Any, scenario: Any) -> _Const:
    return _Const(math.radians(float(section.get("deg", 10.0))), section.get("fail_at"))


class _BadObserver:
    measurements = ("heading",)
    outputs = ("psi",)

    def reset(self, initial: Any) -> None:
        self.n = 0

    def predict(self, dt: float, inputs: Any) -> None:
        pass

    def update(self, channel: str, z: Any, t: float) -> None:
        if t >= 2.0:
            raise ZeroDivisionError("observer broke")

    def estimate(self) -> dict[str, float]:
        return {"psi": 0.0}

    def diagnostics(self) -> dict[str, float]:
        return {}


def make_bad_observer(plant: Any, section: Any, scenario: Any) -> _BadObserver:
    return _BadObserver()


@pytest.fixture(autouse=True)
def _register(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(components.CONTROLLERS, "test-const", f"{__name__}:make_const")
    monkeypatch.setitem(components.OBSERVERS, "test-bad", f"{__name__}:make_bad_observer")


def _scenario(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "scn.toml"
    p.write_text(text)
    return p


def test_dead_time_shifts_the_nomoto_step_response_by_exactly_d(tmp_path: Path) -> None:
    """Nomoto 1 with a 10 deg rudder step delayed 1.0 s: r = K d0 (1 - exp(-(t - 1)/T)).

    Analytic solution of T r' + r = K delta (seed eq. 1); RK4 at h = 0.1 s with
    T = 5.15 * 161/7.7 = 107.7 s is accurate to far below 1e-9 rad/s.
    """
    res = run(_scenario(tmp_path, NOMOTO1))
    assert res.status == "ok"
    K, T = 3.86 * 7.7 / 161.0, 5.15 * 161.0 / 7.7
    t = res.log.time
    r_exact = np.where(t >= 1.0, K * math.radians(10.0) * (1 - np.exp(-(t - 1.0) / T)), 0.0)
    assert np.max(np.abs(res.log.state("r") - r_exact)) < 1e-10
    act = res.log.series("act.delta")
    assert np.all(act[:10] == 0.0) and np.all(act[10:] == math.radians(10.0))


def test_same_seed_bit_identical_other_seed_differs() -> None:
    sc = load_scenario("cargo-nomoto2-heading").with_overrides({"scenario.duration": 120.0})
    a, b, c = run(sc, seed=3), run(sc, seed=3), run(sc, seed=4)
    # the metrics as JSON text (shortest round-trip reprs: bit for bit; NaN, the steady
    # figures of a run shorter than settle after its last step, equal to NaN)
    assert np.array_equal(a.log.X, b.log.X) and json.dumps(a.metrics, sort_keys=True) == \
        json.dumps(b.metrics, sort_keys=True)
    assert np.array_equal(a.log.series("meas.heading"), b.log.series("meas.heading"),
                          equal_nan=True)
    assert not np.array_equal(a.log.X, c.log.X)


def test_closed_loop_log_respects_rate_limit_and_latency() -> None:
    """Rudder rate <= 2.32 deg/s per tick; a reading at k is the state at k - latency plus error."""
    sc = load_scenario("kvlcc2-heading-autopilot").with_overrides({
        "scenario.duration": 300.0,
        "sensors.heading.latency": 0.3, "sensors.heading.noise": 0.0,
        "sensors.heading.bias": 0.5, "sensors.heading.oscillation": 0.0,
    })
    res = run(sc)
    assert res.status == "ok"
    d = res.log.series("act.delta")
    assert np.max(np.abs(np.diff(d))) <= math.radians(2.32) * 0.1 * (1 + 1e-9)
    m = res.log.series("meas.heading")
    psi = res.log.state("psi")
    k = np.flatnonzero(np.isfinite(m))
    assert k[0] == 3 and np.all(np.diff(k) == 1)
    err = np.degrees(np.asarray(m[k] - psi[k - 3]))
    assert np.allclose(err, 0.5, atol=1e-9)


def test_wind_on_a_plant_without_wind_is_an_error(tmp_path: Path) -> None:
    text = NOMOTO1 + "\n[environment.wind]\nspeed = 5.0\n"
    with pytest.raises(DisturbanceError, match=r"cargo-nomoto1 .* does not model disturbance "
                                               r"'wind_speed'"):
        run(_scenario(tmp_path, text))


def test_nan_command_stops_the_run_with_a_diagnostic_and_keeps_the_log(tmp_path: Path) -> None:
    text = NOMOTO1.replace("rate_hz = 10.0", "rate_hz = 10.0\ndeg = nan")
    out = tmp_path / "out"
    res = run(_scenario(tmp_path, text), out_dir=out)
    # the engine rejects the command before any actuator or the plant sees it
    assert res.status == "error"
    assert res.message == ("controller 'test-const' returned a non-finite command "
                           "delta = nan at t = 0 s")
    assert not np.isnan(res.log.X[: res.log.n_valid]).any()
    back = load_result(out)
    assert back.status == "error" and back.log.n_valid == res.log.n_valid
    assert back.metrics["completed"] is False


def test_controller_exception_is_reported_with_the_run_time(tmp_path: Path) -> None:
    text = NOMOTO1.replace("rate_hz = 10.0", "rate_hz = 10.0\nfail_at = 5.0")
    res = run(_scenario(tmp_path, text))
    assert res.status == "error"
    assert res.message == "controller 'test-const' raised RuntimeError: boom at t = 5 s"
    assert res.log.n_valid == 50 and np.all(np.isfinite(res.log.X[:50]))


def test_observer_exception_is_reported_with_the_run_time(tmp_path: Path) -> None:
    text = NOMOTO1 + "\n[observer]\ntype = \"test-bad\"\n[sensors.heading]\nrate_hz = 10.0\n"
    res = run(_scenario(tmp_path, text))
    assert res.status == "error"
    assert res.message == "observer 'test-bad' raised ZeroDivisionError: observer broke at t = 2 s"


def test_results_round_trip_and_plots(tmp_path: Path) -> None:
    sc = load_scenario("kvlcc2-heading-autopilot").with_overrides({"scenario.duration": 200.0})
    res = run(sc, out_dir=tmp_path, plot=True)
    names = {Path(f).name for f in res.files}
    assert {"log.npz", "result.json", "scenario.json", "scenario.toml", "track.png",
            "histories.png"} <= names
    back = load_result(tmp_path)
    assert np.array_equal(back.log.X, res.log.X)
    assert np.array_equal(back.log.series("meas.gnss.x"), res.log.series("meas.gnss.x"),
                          equal_nan=True)
    assert json.dumps(back.metrics, sort_keys=True) == json.dumps(res.metrics, sort_keys=True)
    summary = json.loads((tmp_path / "result.json").read_text())  # NaN metrics listed by name
    assert "heading_error_steady_rms_deg" in summary["undefined_metrics"]
    assert "heading_error_steady_rms_deg" not in summary["metrics"]
    # the machine and the library versions the figures came from
    import casadi
    assert summary["machine"]["versions"]["casadi"] == casadi.__version__
    assert summary["machine"]["versions"]["numpy"] == np.__version__
    # IPOPT as the library casadi loads reports itself: the version in its file name
    shipped = sorted(p.name for p in Path(casadi.__file__).parent.glob("libipopt.so.*.*.*"))
    if shipped:
        assert summary["machine"]["versions"]["ipopt"] == shipped[0][len("libipopt.so."):]
    assert summary["machine"]["cpu"] and summary["machine"]["python"]
    assert back.plant_model == "mmg"
    doc = json.loads((tmp_path / "scenario.json").read_text())
    assert doc["overrides"] == {"scenario.duration": 200.0}


def test_truth_feedback_pid_has_no_steady_heading_error() -> None:
    """Integral action: with perfect feedback and no disturbance the error decays to ~0.

    The slowest closed-loop pole is about wn/10 = 0.0048 rad/s (Ki = wn Kp/10), a
    210 s time constant, so 1500 s after the step the error is below e^-7 of it.
    """
    sc = load_scenario("cargo-nomoto2-heading").with_overrides({
        "observer.type": "truth", "reference.heading": [[0.0, 0.0], [10.0, 15.0]],
        "metrics.settle": 1500.0, "scenario.duration": 1800.0,
    })
    res = run(sc)
    assert res.metrics["heading_error_steady_max_deg"] < 0.05


def test_cli_run_and_scenarios_json(capsys: pytest.CaptureFixture[str]) -> None:
    from workbench.cli import main

    assert main(["scenarios", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {"name", "plant_model", "description"} == set(rows[0])
    assert main(["run", "cargo-nomoto2-heading", "--seed", "2", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {"scenario", "seed", "plant_model", "duration_s", "wall_s", "real_time_factor",
            "metrics"} <= set(doc)
    assert doc["seed"] == 2 and doc["duration_s"] == 600.0
    assert all(isinstance(v, int | float | bool) for v in doc["metrics"].values())
    assert main(["run", "nope", "--json"]) == 2
    assert "unknown" in json.loads(capsys.readouterr().out)["error"]


@pytest.mark.parametrize("spectrum", ["harris", "norsok"])
def test_gust_variance_equals_the_spectrum_integral(spectrum: str) -> None:
    """Sum of random-phase sinusoids: variance = sum a_i^2 / 2 -> integral of S over the band.

    Harris (1971) at U10 = 10 m/s over 0.001-0.5 Hz integrates to about 1.55 (m/s)^2,
    a turbulence intensity of about 12 %; quadrature of the spectrum is the reference.
    """
    from scipy.integrate import quad

    from workbench.sim.environment import gust_series, harris_spectrum, norsok_spectrum

    S = harris_spectrum if spectrum == "harris" else norsok_spectrum
    t = np.arange(0.0, 36000.0, 0.5)
    g = gust_series(t, 10.0, spectrum, np.random.default_rng(1), components=200)
    var = quad(lambda f: float(S(f, 10.0)), 1e-3, 0.5, limit=200)[0]
    assert g.var() == pytest.approx(var, rel=0.03)
    assert abs(g.mean()) < 0.02 * math.sqrt(var)


def test_uniform_current_carries_the_ship(tmp_path: Path) -> None:
    """1 m/s current towards east, heading held near north: the ground east speed is the
    current plus the east component of the water-relative velocity,
    ``1.0 + U sin(psi + beta)`` (kinematics of a uniform current, Fossen 2021 Sec. 10.3).

    Checked over 600-900 s, after the start-up transient; ``beta`` (a fraction of a
    degree in a steady straight run) is covered by the 0.03 m/s tolerance.
    """
    sc = load_scenario("kvlcc2-heading-autopilot").with_overrides({
        "scenario.duration": 900.0, "environment.wind.speed": 0.0,
        "environment.current.speed": 1.0, "environment.current.direction": 90.0,
        "reference.heading": 0.0,
    })
    res = run(sc)
    y, t, psi = res.log.state("y"), res.log.time, res.log.state("psi")
    east = (y[-1] - y[6000]) / (t[-1] - t[6000])
    own = 7.9732 * math.sin(float(np.mean(psi[6000:])))
    assert res.status == "ok"
    assert east == pytest.approx(1.0 + own, abs=0.03)
    assert abs(east - 1.0) > 0.05  # the heading offset (sensor bias) matters: not trivial
    assert res.log.series("env.current_speed")[0] == 1.0


def test_unphysical_state_stops_the_run(tmp_path: Path) -> None:
    """A surge speed beyond 10 U0 + 10 m/s is unphysical for a ship: the scenario check
    refuses it (3 U0, physics_bounds), and the engine's own guard, the last line for
    states that no file check sees, stops the run as diverged at t = 0."""
    base = load_scenario("kvlcc2-heading-autopilot")
    with pytest.raises(ScenarioError, match=r"ship\.initial\.u = 200\.0 m/s"):
        base.with_overrides({"scenario.duration": 10.0, "ship.initial.u": 200.0})
    sc = base.with_overrides({"scenario.duration": 10.0})
    sc.data["ship"].setdefault("initial", {})["u"] = 200.0  # past the file check
    res = run(sc)
    assert res.status == "diverged"
    assert "diverged at t = 0 s: state u non-finite or unphysical (bounds [-89.7, 89.7])" \
        in res.message


def test_demo_writes_the_headline_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                      ) -> None:
    """The demo's outputs (on the fast Nomoto scenario; ``make demo`` runs the headline)."""
    from workbench.cli import main
    from workbench.cli.demo import HEADLINES, headline
    from workbench.sim.scenario import SCENARIO_DIR

    first = next(h for h in HEADLINES if (SCENARIO_DIR / f"{h}.toml").is_file())
    assert headline() == first
    assert main(["demo", "--out", str(tmp_path), "--scenario", "cargo-nomoto2-heading",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["headline"] == "cargo-nomoto2-heading" and doc["status"] == "ok"
    for f in ("track.png", "histories.png", "log.npz", "metrics.json", "metrics.md"):
        assert (tmp_path / f).is_file()
    assert doc["metrics"]["completed"] is True


def test_a_controller_missing_its_estimate_is_told_which_and_why() -> None:
    """A heading PID with no heading sensor: the direct observer estimates nothing, so
    the controller's KeyError 'psi' at t = 0 is reported with what the observer held and
    the likely cause (a sensor missing from [sensors]); the run keeps its log."""
    sc = load_scenario("cargo-nomoto2-heading").with_overrides({"scenario.duration": 5.0})
    data = dict(sc.data)
    data["sensors"] = {}
    r = run(Scenario.from_dict(data))
    assert r.status == "error"
    assert r.message.startswith("controller 'heading-pid' raised KeyError: 'psi' at t = 0 s; "
                                "the observer 'direct' gave no estimate 'psi' (it holds "
                                "nothing): does the scenario have the sensors it needs")
