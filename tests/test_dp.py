"""Thrust allocation, DP station keeping, the DP capability plot and heading keeping in waves."""

from __future__ import annotations

import io
import json
import math
from contextlib import redirect_stdout

import numpy as np
import pytest

from controllers.allocation import QPAllocator, pseudo_inverse
from plants.errors import InputError
from plants.registry import load_ship
from workbench.design.capability import capability, environment_load
from workbench.sim.result_cache import cached_run


@pytest.fixture(scope="module")
def supply():
    return load_ship("supply-dp")


def _limits(plant):
    p = plant.p
    fmax = np.array([p[f"thr{i}_k_pos"] * p[f"thr{i}_n_max"] ** 2 for i, _ in plant.thrusters])
    return -fmax, fmax


def test_pseudo_inverse_exact_and_minimum_norm(supply) -> None:
    """B f = tau exactly; f is the weighted least-norm solution (Fossen 2021 Sec. 11.2.2):
    any null-space change increases f^T W f."""
    B = supply.configuration_matrix()
    rng = np.random.default_rng(0)
    Wt = rng.uniform(0.5, 2.0, B.shape[1])
    for _ in range(20):
        tau = rng.normal(size=3) * [1e5, 1e5, 1e6]
        f = pseudo_inverse(B, tau, Wt)
        np.testing.assert_allclose(B @ f, tau, rtol=1e-10, atol=1e-6)
        null = np.linalg.svd(B)[2][-1]
        for eps in (1e3, -1e3):
            g = f + eps * null
            assert g @ (Wt * g) > f @ (Wt * f)


def test_qp_reproduces_feasible_commands(supply) -> None:
    """Any command inside the attainable set is reproduced (normalised error < 1e-6)."""
    B = supply.configuration_matrix()
    lo, hi = _limits(supply)
    alloc = QPAllocator(B, lo, hi)
    rng = np.random.default_rng(1)
    for _ in range(50):
        f_true = rng.uniform(0.7 * lo, 0.7 * hi)  # a feasible command by construction
        tau = B @ f_true
        res = alloc.allocate(tau)
        assert res.error_norm < 1e-6
        np.testing.assert_allclose(res.tau, tau, atol=1e-6 * np.abs(B * hi).sum(axis=1).max())
        assert np.all(res.f <= hi * (1 + 1e-9)) and np.all(res.f >= lo * (1 + 1e-9))
    # inside the limits the QP is the weighted pseudo-inverse with W = 1/f_max^2
    tau = B @ (0.05 * hi)
    np.testing.assert_allclose(alloc.allocate(tau).f, pseudo_inverse(B, tau, 1.0 / hi**2),
                               rtol=1e-5, atol=1e-3)


def test_qp_saturates_gracefully(supply) -> None:
    """A sway command beyond capacity puts both tunnels at their limit, with a finite error
    equal to the shortfall; rate limits hold between samples."""
    B = supply.configuration_matrix()
    lo, hi = _limits(supply)
    alloc = QPAllocator(B, lo, hi, f_rate=0.1 * hi)
    Ymax = hi[0] + hi[1]
    res = alloc.allocate(np.array([0.0, 3.0 * Ymax, 0.0]))
    assert res.saturated
    np.testing.assert_allclose(res.f[:2], hi[:2], rtol=1e-6)
    assert np.all(np.abs(res.f) <= hi * (1 + 1e-9))
    assert res.tau[1] == pytest.approx(Ymax, rel=1e-4)
    assert res.error[1] == pytest.approx(-2.0 * Ymax, rel=1e-3)
    prev = res.f
    res2 = alloc.allocate(np.array([0.0, -3.0 * Ymax, 0.0]), h=0.5)
    assert np.all(np.abs(res2.f - prev) <= 0.1 * hi * 0.5 * (1 + 1e-9))
    with pytest.raises(InputError, match="tau"):
        alloc.allocate(np.array([np.nan, 0.0, 0.0]))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_station_keeping_footprint(seed: int) -> None:
    """Hs 2.5 m, 10 m/s wind, 0.5 m/s current: 95 % of the run within 2 m of the set point
    and heading RMS <= 1 deg (the DP target), on the LF state over the whole run."""

    # through the session's result cache: the notebook dp_station_keeping runs seeds 1-3 too
    res = cached_run("supply-dp-station-keeping", seed=seed)
    m = res.metrics
    assert res.status == "ok" and m["completed"]
    assert m["position_error_r95_m"] <= 2.0
    assert m["heading_error_rms_deg"] <= 1.0
    assert m["position_error_max_m"] <= 3.0
    assert m["thrust_utilisation_max"] <= 1.0
    assert 0.0 < m["allocation_error_rms"] < 0.1
    # the measurements carry the WF motion, the plant state does not
    log = res.log
    assert float(np.std(log.series("env.wave_x"))) > 0.05
    gnss = log.series("meas.gnss.x")
    ok = np.isfinite(gnss)
    assert not np.allclose(gnss[ok], log.state("x")[ok], atol=0.05)


def test_heading_waves_filter_targets() -> None:
    """Same autopilot, sea and seed: the wave filter cuts the rudder-rate RMS by >= 50 %
    while the LF heading-error RMS grows by at most 20 %.

    Seed 101 through the session's result cache: the notebook ``wave_filtering`` runs
    both scenarios on it too and reads them back."""

    for seed in (1, 101):
        f = cached_run("kvlcc2-heading-waves", seed=seed).metrics
        u = cached_run("kvlcc2-heading-waves-unfiltered", seed=seed).metrics
        assert f["heading_wf_rms_deg"] == pytest.approx(u["heading_wf_rms_deg"], rel=0.05)
        assert f["rudder_rate_rms_deg_s"] <= 0.5 * u["rudder_rate_rms_deg_s"]
        assert f["heading_error_lf_rms_deg"] <= 1.2 * u["heading_error_lf_rms_deg"]


def test_capability_consistent(supply) -> None:
    """At each limiting speed the load is just held: 2 % above it is not."""
    from workbench.design.capability import _allocator

    res = capability(supply, step_deg=45.0)
    alloc = _allocator(supply, 1.0)
    supply = supply.with_environment_loads()
    for d, v in zip(res["directions_deg"], res["wind_speed_max_m_s"], strict=True):
        th = math.radians(d)
        assert alloc.allocate(-environment_load(supply, v, th, 0.5)).error_norm < 1e-6
        if v < 60.0:
            assert alloc.allocate(-environment_load(supply, 1.02 * v, th, 0.5)).error_norm > 1e-6
    v = dict(zip(res["directions_deg"], res["wind_speed_max_m_s"], strict=True))
    assert v[90.0] < v[0.0] and v[270.0] < v[180.0]  # beam is the weak direction


def test_capability_cli_json(tmp_path) -> None:
    from workbench.cli import main

    buf = io.StringIO()
    png = tmp_path / "cap.png"
    with redirect_stdout(buf):
        code = main(["capability", "--ship", "supply-dp", "--step", "30", "--plot", str(png),
                     "--json"])
    assert code == 0
    doc = json.loads(buf.getvalue())
    assert len(doc["directions_deg"]) == 12 and len(doc["wind_speed_max_m_s"]) == 12
    assert png.stat().st_size > 0
    buf = io.StringIO()
    with redirect_stdout(buf):
        code = main(["capability", "--ship", "kvlcc2", "--json"])
    assert code == 2 and "not a thruster vessel" in json.loads(buf.getvalue())["error"]
