"""Nomoto-tuned heading and course autopilots (controllers.autopilot).

References: Fossen (2021), Handbook of Marine Craft Hydrodynamics and Motion
Control, 2nd ed., Sec. 15.3 (pole placement on the Nomoto model) and Sec.
12.1.1 (third-order reference model); Fossen (2022), J. Mar. Sci. Technol.
27:806-813 (the course autopilot of the LOS case study).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.autopilot import (
    CourseAutopilot,
    HeadingAutopilot,
    ReferenceModel3,
)
from controllers.pid import pole_placement
from plants.errors import InputError


def test_pole_placement_matches_fossen_formulas() -> None:
    """Kp = (T/K) wn^2, Td = T/(K Kp)(2 zeta wn - 1/T), Ti = 10/wn, hand-computed."""
    g = pole_placement(K=0.1, T=20.0, wn=0.1, zeta=1.0)
    assert g.Kp == pytest.approx(2.0, rel=1e-12)
    assert g.Td == pytest.approx(15.0, rel=1e-12)
    assert g.Kd == pytest.approx(30.0, rel=1e-12)
    assert g.Ti == pytest.approx(100.0, rel=1e-12)
    assert g.Ki == pytest.approx(0.02, rel=1e-12)


def test_closed_loop_poles_are_placed() -> None:
    """T s^2 + (1 + K Kd) s + K Kp = 0 has the double root -wn for zeta = 1."""
    K, T, wn = 0.05, 35.0, 0.06
    g = pole_placement(K, T, wn)
    roots = np.roots([T, 1.0 + K * g.Kd, K * g.Kp])
    assert np.allclose(roots, [-wn, -wn], atol=1e-6)


def _simulate_nomoto(ap: HeadingAutopilot, K: float, T: float, psi_d: float,
                     t_end: float, h: float = 0.01, delta0: float = 0.0,
                     psi0: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact-ZOH simulation of T r' + r = K delta, psi' = r, sampled at h."""
    n = int(round(t_end / h))
    psi, r = psi0, 0.0
    ts, ps, ds = np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1)
    a = math.exp(-h / T)
    for k in range(n + 1):
        t = k * h
        d = ap.step(t, {"psi": psi, "r": r}, {"psi_d": psi_d})["delta"]
        ts[k], ps[k], ds[k] = t, psi, d
        r_ss = K * d
        psi += r_ss * h + (r - r_ss) * T * (1.0 - a)
        r = r_ss + (r - r_ss) * a
    return ts, ps, ds


def test_step_response_is_critically_damped() -> None:
    """PD part (no integral, no feed-forward): psi = psi_d (1 - (1 + wn t) e^(-wn t))."""
    K, T, wn = 0.1, 20.0, 0.1
    ap = HeadingAutopilot(K, T, wn=wn, integral=False, feedforward=False,
                          delta_max=math.radians(80), h=0.01)
    psi_d = math.radians(10.0)
    ts, ps, _ = _simulate_nomoto(ap, K, T, psi_d, 60.0)
    exact = psi_d * (1 - (1 + wn * ts) * np.exp(-wn * ts))
    assert np.max(np.abs(ps - exact)) < 2e-3 * psi_d


def test_integral_removes_constant_rudder_offset() -> None:
    """A rudder bias of 2 deg (yaw moment) is cancelled in steady state by the integrator."""
    K, T = 0.1, 20.0
    ap = HeadingAutopilot(K, T, wn=0.1, feedforward=False, h=0.1)
    bias = math.radians(2.0)
    psi, r, h = 0.0, 0.0, 0.1
    for k in range(6000):
        d = ap.step(k * h, {"psi": psi, "r": r}, {"psi_d": 0.2})["delta"] + bias
        r += h * (K * d - r) / T
        psi += h * r
    assert psi == pytest.approx(0.2, abs=1e-3)
    # integrator holds the bias: -Ki z = -bias
    assert -ap.gains.Ki * ap.diagnostics()["integral"] == pytest.approx(-bias, rel=0.02)


def test_anti_windup_freezes_integrator_while_saturated() -> None:
    """A 90 deg error saturates a 5 deg rudder: the integrator must not move."""
    ap = HeadingAutopilot(0.1, 20.0, wn=0.1, delta_max=math.radians(5.0), h=0.1)
    for k in range(100):
        d = ap.step(k * 0.1, {"psi": 0.0, "r": 0.0}, {"psi_d": math.radians(90.0)})["delta"]
        assert d == pytest.approx(math.radians(5.0))
    assert ap.diagnostics()["integral"] == 0.0
    # unsaturated: integral is the sum of h * e (3 s of e = -0.01 rad)
    ap2 = HeadingAutopilot(0.1, 20.0, wn=0.1, delta_max=math.radians(35.0), h=0.1)
    for k in range(31):
        ap2.step(k * 0.1, {"psi": 0.0, "r": 0.0}, {"psi_d": 0.01})
    assert ap2.diagnostics()["integral"] == pytest.approx(-0.01 * 3.1, rel=1e-9)


def test_rate_feedforward_is_inverse_nomoto() -> None:
    """On the reference (e = 0, r = r_d): delta = (T r_d' + r_d)/K exactly."""
    K, T = 0.08, 25.0
    ap = HeadingAutopilot(K, T, wn=0.08, h=0.1)
    out = ap.step(0.0, {"psi": 0.3, "r": 0.01}, {"psi_d": 0.3, "r_d": 0.01, "r_d_dot": 1e-4})
    assert out["delta"] == pytest.approx((T * 1e-4 + 0.01) / K, rel=1e-12)


def test_error_is_wrapped_across_north() -> None:
    """psi = 179 deg, psi_d = -179 deg: the short way is +2 deg, a starboard (positive) rudder."""
    ap = HeadingAutopilot(0.1, 20.0, wn=0.1, feedforward=False, h=0.1)
    d = ap.step(0.0, {"psi": math.radians(179), "r": 0.0}, {"psi_d": math.radians(-179)})
    assert d["delta"] == pytest.approx(ap.gains.Kp * math.radians(2.0), rel=1e-9)


def test_reference_model_step_matches_third_order_solution() -> None:
    """(s + wn)^3 x = wn^3 r, unit step: x = 1 - e^(-wn t)(1 + wn t + (wn t)^2/2)."""
    wn = 0.1
    ref = ReferenceModel3(wn)
    ref.reset(0.0)
    t = np.arange(1, 601) * 0.1
    xs = np.array([ref.step(0.5, 0.1)[0] for _ in t])
    exact = 0.5 * (1 - np.exp(-wn * t) * (1 + wn * t + (wn * t) ** 2 / 2))
    assert np.max(np.abs(xs - exact)) < 5e-3 * 0.5


def test_reference_model_rate_saturation() -> None:
    """With rate_max = 0.5 deg/s a 90 deg step never moves faster than that."""
    ref = ReferenceModel3(0.2, rate_max=math.radians(0.5))
    ref.reset(0.0)
    rates = [ref.step(math.radians(90), 0.1)[1] for _ in range(2000)]
    assert max(rates) <= math.radians(0.5) + 1e-12
    assert max(rates) == pytest.approx(math.radians(0.5))


def test_course_autopilot_reads_cog_and_the_best_rate() -> None:
    """Course autopilot: error from cog (not psi); D-term on r if given, else course_rate."""
    ap = CourseAutopilot(0.1, 20.0, wn=0.1, feedforward=False, h=0.1,
                         delta_max=math.radians(80))
    g = ap.gains
    out = ap.step(0.0, {"cog": 0.1, "course_rate": 0.0, "psi": 5.0, "r": 0.002}, {"chi_d": 0.0})
    assert out["delta"] == pytest.approx(-(g.Kp * 0.1 + g.Kd * 0.002), rel=1e-9)
    ap.reset()
    out = ap.step(0.0, {"cog": 0.1, "course_rate": 0.003}, {"chi_d": 0.0})
    assert out["delta"] == pytest.approx(-(g.Kp * 0.1 + g.Kd * 0.003), rel=1e-9)
    with pytest.raises(InputError, match="estimate has no 'cog'"):
        ap.step(0.1, {"psi": 0.0, "r": 0.0}, {"chi_d": 0.0})


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"K": 0.0, "T": 10.0, "wn": 0.1}, "K = 0.0"),
        ({"K": 0.1, "T": -1.0, "wn": 0.1}, "T = -1.0"),
        ({"K": 0.1, "T": 10.0, "wn": 0.01}, "negative derivative gain"),
        ({"K": 0.1, "T": 10.0, "wn": math.nan}, "wn = nan"),
    ],
)
def test_bad_gains_are_rejected(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(InputError, match=match):
        pole_placement(**kwargs)
