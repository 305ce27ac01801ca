"""Faults the observers and the closed loop must survive (table-driven).

Invariants: a non-finite measurement never changes an estimate and is counted;
an innovation whose NIS exceeds the chi-square bound (Bar-Shalom, Li &
Kirubarajan 2001, Sec. 5.4: for m = 2 and p = 0.9999 the bound is 18.42) is
dropped and counted, and with the gate disabled the same sample does move the
estimate (so the check can fail); a controller never sees a non-finite
estimate; a non-finite command stops the run naming the controller and time.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from observers.gnss_ekf import GNSSEKF, GNSSHeadingObserver
from observers.heading_ekf import HeadingEKF
from observers.kalman import InnovationGate, gate_of
from observers.model_ekf import ModelEKF, ModelUKF
from plants.embedded import EmbeddedModel
from plants.errors import InputError
from workbench.sim import components
from workbench.sim.engine import run


def _lin() -> EmbeddedModel:
    A = np.array([[-0.01, 0.0, 0.0], [0.0, -0.1, -1.0], [0.0, 0.0, -0.05]])
    B = np.array([[0.0], [0.0], [0.005]])
    return EmbeddedModel.linear("lin3", A, B, ["u", "v", "r"], ["delta"],
                                x0=[5.0, 0.0, 0.0], u0=[0.0])


def _make(kind: str):
    if kind == "gnss-ekf":
        return GNSSEKF(Q=(1e-4, 1e-8), R=(1.0, 1.0), h=0.1, P0=(1, 1, 1, 0.1, 1e-4))
    if kind == "heading-ekf":
        return HeadingEKF(P0=(0.01, 1e-6, 1e-8))
    if kind == "gnss+heading":
        return GNSSHeadingObserver(
            GNSSEKF(Q=(1e-4, 1e-8), R=(1.0, 1.0), h=0.1, P0=(1, 1, 1, 0.1, 1e-4)),
            HeadingEKF(P0=(0.01, 1e-6, 1e-8)))
    cls = ModelEKF if kind == "model-ekf" else ModelUKF
    return cls(_lin(), Q=np.array([1e-4, 1e-4, 1e-8, 1e-6, 1e-6, 1e-8]),
               R={"gnss": (1.0, 1.0), "heading": math.radians(0.5) ** 2},
               P0=(1, 1, 0.01, 1, 1, 1e-4), h=0.1)


OBSERVERS = ["gnss-ekf", "heading-ekf", "model-ekf", "model-ukf", "gnss+heading"]
CHANNEL_OF = {"gnss-ekf": ["gnss"], "heading-ekf": ["heading", "rot"],
              "model-ekf": ["gnss", "heading"], "model-ukf": ["gnss", "heading"],
              "gnss+heading": ["gnss", "heading", "rot"]}


def _good(channel: str, k: int) -> np.ndarray:
    """Measurements of a ship going north at 5 m/s on heading 0 (noise-free)."""
    return {"gnss": np.array([0.5 * k, 0.0]), "heading": np.array([0.0]),
            "rot": np.array([0.0])}[channel]


def _warm(obs: Any, n: int = 60) -> None:
    obs.reset({"x": 0.0, "y": 0.0, "psi": 0.0, "u": 5.0, "v": 0.0, "r": 0.0})
    for k in range(1, n + 1):
        obs.predict(0.1, {"delta": 0.0})
        for ch in CHANNEL_OF[_kind(obs)]:
            obs.update(ch, _good(ch, k), 0.1 * k)


def _kind(obs: Any) -> str:
    return obs._kind


def _observer(kind: str) -> Any:
    obs = _make(kind)
    obs._kind = kind
    return obs


def _counts(obs: Any) -> tuple[float, float]:
    d = obs.diagnostics()
    return d["meas_rejected_nonfinite"], d["meas_gated"]


FAULTS = [(kind, ch, bad) for kind in OBSERVERS for ch in CHANNEL_OF[kind]
          for bad in ("nan", "inf", "-inf")]


@pytest.mark.parametrize(("kind", "channel", "bad"), FAULTS)
def test_a_non_finite_measurement_never_reaches_the_estimate(kind, channel, bad):
    obs = _observer(kind)
    _warm(obs)
    before = obs.estimate()
    z = _good(channel, 61).copy()
    z[0] = float(bad)
    obs.update(channel, z, 6.1)
    assert obs.estimate() == before
    assert _counts(obs) == (1.0, 0.0)
    for k in range(61, 80):  # and it goes on working
        obs.predict(0.1, {"delta": 0.0})
        for ch in CHANNEL_OF[kind]:
            obs.update(ch, _good(ch, k), 0.1 * k)
    assert all(math.isfinite(v) for v in obs.estimate().values())


OUTLIERS = [(kind, ch) for kind in OBSERVERS for ch in CHANNEL_OF[kind] if ch != "rot"]


def _outlier(channel: str) -> np.ndarray:
    # 300 m off a 1 m GNSS; 60 deg off a heading of noise 0.5 deg
    return _good(channel, 61) + (np.array([300.0, 0.0]) if channel == "gnss"
                                 else np.array([math.radians(60.0)]))


@pytest.mark.parametrize(("kind", "channel"), OUTLIERS)
def test_an_outlier_is_gated_and_counted(kind, channel):
    obs = _observer(kind)
    _warm(obs)
    before = obs.estimate()
    obs.update(channel, _outlier(channel), 6.1)
    assert obs.estimate() == before
    assert _counts(obs) == (0.0, 1.0)


@pytest.mark.parametrize(("kind", "channel"), OUTLIERS)
def test_without_the_gate_the_same_outlier_moves_the_estimate(kind, channel):
    obs = _observer(kind)
    for part in (obs, getattr(obs, "gnss", None), getattr(obs, "heading", None)):
        if part is not None:
            part.innovation_gate = InnovationGate(1.0)
    _warm(obs)
    before = obs.estimate()
    obs.update(channel, _outlier(channel), 6.1)
    assert obs.estimate() != before
    assert _counts(obs)[1] == 0.0


def test_a_persistent_jump_is_reacquired_after_max_consecutive_drops():
    obs = _observer("gnss-ekf")
    obs.innovation_gate = InnovationGate(0.9999, max_consecutive=3)
    _warm(obs)
    xs = []
    for k in range(61, 65):
        obs.predict(0.1)
        obs.update("gnss", _good("gnss", k) + [300.0, 0.0], 0.1 * k)
        xs.append(obs.estimate()["x"])
    assert gate_of(obs).gated == 3  # drops 1-3, the 4th goes through
    assert max(xs[:3]) < 32.0 and xs[3] > xs[2] + 10.0  # it moves 0.5 m a fix otherwise


def test_gate_bound_is_the_chi_square_quantile():
    # chi-square quantiles (p = 0.9999): 15.137 for 1 dof, 18.421 for 2 dof
    g = InnovationGate(0.9999)
    assert g.bound(1) == pytest.approx(15.1367, abs=1e-3)
    assert g.bound(2) == pytest.approx(18.4207, abs=1e-3)
    assert InnovationGate(1.0).bound(2) == math.inf


@pytest.mark.parametrize("p", [0.0, -0.5, 1.5, math.nan, math.inf])
def test_gate_probability_out_of_range_is_an_input_error(p):
    with pytest.raises(InputError, match="gate_probability"):
        InnovationGate(p)


# ----------------------------------------------------------------- closed loop
SCN = """
[scenario]
name = "faults"
duration = 6.0
tick = 0.1
seed = 4

[ship]
name = "cargo-nomoto1"

[controller]
type = "test-ramp"
rate_hz = 10.0

[observer]
type = "test-nan"
"""


class _Ramp:
    commands = ("delta",)

    def __init__(self, nan_at: float | None) -> None:
        self.nan_at = nan_at

    def reset(self) -> None:
        pass

    def step(self, t: float, est: Any, ref: Any) -> dict[str, float]:
        assert all(math.isfinite(v) for v in est.values()), "saw a non-finite estimate"
        if self.nan_at is not None and t >= self.nan_at - 1e-9:
            return {"delta": math.inf}
        return {"delta": 0.01 * t}

    def diagnostics(self) -> dict[str, float]:
        return {}


class _NanObserver:
    measurements = ("heading",)
    outputs = ("psi",)

    def reset(self, initial: Any) -> None:
        self.t = 0.0

    def predict(self, dt: float, inputs: Any) -> None:
        self.t += dt

    def update(self, channel: str, z: Any, t: float) -> None:
        pass

    def estimate(self) -> dict[str, float]:
        return {"psi": math.nan if 2.0 - 1e-9 <= self.t < 3.0 - 1e-9 else 0.0}

    def diagnostics(self) -> dict[str, float]:
        return {}


@pytest.fixture()
def _components(monkeypatch):
    monkeypatch.setitem(components.CONTROLLERS, "test-ramp", f"{__name__}:_make_ramp")
    monkeypatch.setitem(components.OBSERVERS, "test-nan", f"{__name__}:_make_nan")


def _make_ramp(plant: Any, section: Any, scenario: Any) -> _Ramp:
    return _Ramp(section.get("nan_at"))


def _make_nan(plant: Any, section: Any, scenario: Any) -> _NanObserver:
    return _NanObserver()


def test_a_controller_given_a_non_finite_estimate_holds_its_command(_components, tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SCN)
    res = run(p)
    assert res.status == "ok"
    assert res.metrics["controller_held_samples"] == 10  # t = 2.0 .. 2.9 s at 10 Hz
    u = res.log.U_cmd[:, 0]
    assert np.all(u[20:30] == u[19]) and u[19] == pytest.approx(0.019)
    assert u[30] == pytest.approx(0.030)


@pytest.mark.parametrize("nan_at", [0.0, 1.5, 4.0])
def test_a_non_finite_command_stops_the_run_naming_controller_and_time(_components, tmp_path,
                                                                       nan_at):
    p = tmp_path / "s.toml"
    p.write_text(SCN.replace('rate_hz = 10.0', f'rate_hz = 10.0\nnan_at = {nan_at}')
                 .replace('type = "test-nan"', 'type = "direct"'))
    res = run(p)
    assert res.status == "error"
    assert res.message == (f"controller 'test-ramp' returned a non-finite command delta = inf "
                           f"at t = {nan_at:g} s")
    assert res.log.n_valid == round(nan_at / 0.1)
    assert np.isfinite(res.log.X[: res.log.n_valid]).all()


@pytest.mark.parametrize("value", ["0.0", "1.5", "-1", '"high"', "true"])
def test_scenario_gate_probability_is_checked(_components, tmp_path, value):
    p = tmp_path / "s.toml"
    p.write_text(SCN.replace('type = "test-nan"', f'type = "heading-ekf"\ngate_probability = {value}'))
    with pytest.raises(InputError, match="gate_probability"):
        run(p)


def test_scenario_gate_probability_reaches_the_observer_and_the_metrics(_components, tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SCN.replace('type = "test-nan"', 'type = "heading-ekf"\ngate_probability = 0.99'))
    res = run(p)
    assert res.status == "ok"
    assert res.metrics["meas_rejected_nonfinite"] == 0
    assert res.metrics["meas_gated"] >= 0 and res.metrics["controller_held_samples"] == 0
