"""Sensor models against their definitions (workbench.sim.sensors module docstring).

Noise statistics are checked for a fixed seed against sampling bounds: the mean
within 4 standard errors, the standard deviation within 4 standard errors of a
sample standard deviation (sigma / sqrt(2 N)).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from plants.errors import InputError
from plants.registry import load_ship
from workbench.sim.sensors import KNOT, build_sensors

H = 0.1
N_TICKS = 20_000


def _one(plant, channel, table, n=N_TICKS, seed=11):
    return build_sensors(plant, {channel: table}, H, n, np.random.default_rng(seed))[0]


@pytest.fixture(scope="module")
def nomoto():
    return load_ship("cargo-nomoto2")


@pytest.fixture(scope="module")
def kvlcc2():
    return load_ship("kvlcc2")


def test_heading_white_noise_statistics(nomoto) -> None:
    """Only white noise of 0.1 deg: sample mean and std within sampling bounds."""
    s = _one(nomoto, "heading", {"noise": 0.1, "bias": 0.0, "oscillation": 0.0})
    x = np.zeros(nomoto.nx)
    x[2] = 0.3
    err = np.array([s.measure(j, x, 0)[0] - 0.3 for j in range(s.n_samples)])
    sig = math.radians(0.1)
    n = err.size
    assert abs(err.mean()) < 4 * sig / math.sqrt(n)
    assert abs(err.std(ddof=1) - sig) < 4 * sig / math.sqrt(2 * n)


def test_heading_bias_and_slow_oscillation(nomoto) -> None:
    """Bias b and oscillation A sin(2 pi t/P + phi): mean b, RMS about b of A/sqrt(2)."""
    s = _one(nomoto, "heading", {"noise": 0.0, "bias": 0.75, "oscillation": 1.0,
                                 "oscillation_period": 50.0})
    x = np.zeros(nomoto.nx)
    err = np.degrees([s.measure(j, x, 0)[0] for j in range(s.n_samples - 1)])  # 200 periods
    assert err.mean() == pytest.approx(0.75, abs=1e-3)
    assert np.sqrt(np.mean((err - 0.75) ** 2)) == pytest.approx(1.0 / math.sqrt(2), rel=1e-3)


def test_rate_and_latency_schedule(nomoto) -> None:
    """GNSS at 2 Hz with 0.3 s latency: samples every 5 ticks, delivered 3 ticks later."""
    s = _one(nomoto, "gnss", {"rate_hz": 2.0, "latency": 0.3}, n=100)
    sched = s.delivery_ticks(100)
    assert [kd for kd, _ in sched] == [5 * j + 3 for j in range(20)]
    assert [j for _, j in sched] == list(range(20))


def test_outages_remove_fixes(nomoto) -> None:
    s = _one(nomoto, "gnss", {"rate_hz": 1.0, "outages": [[10.0, 20.0]]}, n=400)
    times = [(kd - s.latency) * H for kd, _ in s.delivery_ticks(400)]
    assert not any(10.0 <= t <= 20.0 for t in times)
    assert len(times) == 41 - 11  # 0..40 s minus 10..20 s inclusive


def test_gnss_lever_arm_and_quantisation(nomoto) -> None:
    """Antenna 100 m forward, heading 90 deg (east): fix 100 m east of the origin."""
    s = _one(nomoto, "gnss", {"noise": 0.0, "drift": 0.0, "lever_arm": [100.0, 5.0],
                              "quantisation": 0.5})
    x = np.zeros(nomoto.nx)
    x[:3] = [10.2, 20.0, math.pi / 2]
    z = s.measure(0, x, 0)
    # x = 10.2 + 100 cos - 5 sin = 5.2 ; y = 20 + 100 sin + 5 cos = 120 (then 0.5 m steps)
    assert z[0] == pytest.approx(5.0) and z[1] == pytest.approx(120.0)


def test_gnss_drift_is_a_gauss_markov_process(nomoto) -> None:
    """Stationary std sigma, lag-1 correlation exp(-Ts/tau) (first-order Gauss-Markov)."""
    s = _one(nomoto, "gnss", {"noise": 0.0, "drift": 2.0, "drift_time": 20.0}, n=400_000)
    e = s.drift[:, 0]
    n = e.size  # 40 001 fixes, correlation time 20 samples: about 1000 independent ones
    n_eff = n / (2 * 20)
    assert e.std() == pytest.approx(2.0, abs=4 * 2.0 / math.sqrt(2 * n_eff))
    rho = np.corrcoef(e[:-1], e[1:])[0, 1]
    rho0 = math.exp(-1.0 / 20.0)
    # standard error of the lag-1 estimate of an AR(1) process: sqrt((1 - rho^2) / n)
    assert rho == pytest.approx(rho0, abs=4 * math.sqrt((1 - rho0**2) / n))


def test_rot_scale_error_and_noise(nomoto) -> None:
    s = _one(nomoto, "rot", {"noise": 0.0, "scale_error": 0.05, "bias": 0.01})
    x = np.zeros(nomoto.nx)
    x[3] = 0.002
    assert s.measure(0, x, 0)[0] == pytest.approx(1.05 * 0.002 + math.radians(0.01), rel=1e-12)
    s = _one(nomoto, "rot", {"noise": 0.5 / 60.0, "scale_error": 0.0})
    z = np.array([s.measure(j, np.zeros(nomoto.nx), 0)[0] for j in range(s.n_samples)])
    sig = math.radians(0.5 / 60.0)
    assert abs(z.std(ddof=1) - sig) < 4 * sig / math.sqrt(2 * z.size)


def test_speed_log_quantisation_is_a_tenth_of_a_knot(kvlcc2) -> None:
    """IMO MSC.96(72): display step 0.1 kn; the default quantisation."""
    s = _one(kvlcc2, "log", {})
    x, _ = kvlcc2.straight_run(7.9732)
    z = s.measure(0, x, 0)[0]
    assert z / (0.1 * KNOT) == pytest.approx(round(z / (0.1 * KNOT)), abs=1e-9)
    assert abs(z - 7.9732) <= 0.05 * KNOT + 1e-12


def test_wind_sensor_apparent_wind(kvlcc2) -> None:
    """Heading north at u in a north wind W: apparent W + u from dead ahead."""
    s = _one(kvlcc2, "wind", {"noise_speed": 0.0, "noise_direction": 0.0}, n=10)
    s.attach(np.full(11, 10.0), np.zeros(11))
    x, _ = kvlcc2.straight_run(7.9732)
    z = s.measure(0, x, 0)
    assert z[0] == pytest.approx(10.0 + x[kvlcc2.state_index("u")], rel=1e-9)
    assert min(z[1], 2 * math.pi - z[1]) == pytest.approx(0.0, abs=1e-9)


def test_same_seed_same_noise_other_seed_other_noise(nomoto) -> None:
    a = _one(nomoto, "heading", {}, seed=5).error
    b = _one(nomoto, "heading", {}, seed=5).error
    c = _one(nomoto, "heading", {}, seed=6).error
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_bad_outage_interval_is_an_error(nomoto) -> None:
    with pytest.raises(InputError, match=r"sensors.heading.outages: \[5.0, 1.0\]: expected "
                                         r"start <= end"):
        _one(nomoto, "heading", {"outages": [[5.0, 1.0]]})


def test_default_rate_must_fit_the_tick(nomoto) -> None:
    """The 10 Hz heading default on a 0.3 s tick has no whole-tick period: an error."""
    with pytest.raises(InputError, match=r"sensors.heading.rate_hz = 10.0 Hz: its period 0.1 s "
                                         r"is not a whole multiple of the tick 0.3 s"):
        build_sensors(nomoto, {"heading": {}}, 0.3, 100, np.random.default_rng(0))
