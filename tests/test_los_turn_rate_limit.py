"""The turn-rate limit of the path follower's command (``min_turn_radius``).

References: a steady turn of radius R at speed U has the rate of turn U/R
(kinematics); the limit R_min of the scenario is the steady turning radius of the
ship at 12 deg rudder from its own turning-circle test.
"""

from __future__ import annotations

import math

import pytest

from controllers.autopilot import CourseAutopilot
from controllers.los import LOSGuidance, PathFollower, WaypointManager
from plants.errors import InputError


def _follower(min_turn_radius: float | None) -> PathFollower:
    wpm = WaypointManager([(0.0, 0.0), (10000.0, 0.0)], radius=100.0)
    ap = CourseAutopilot(K=0.02, T=50.0, wn=0.05, h=0.1)
    return PathFollower(wpm, LOSGuidance(500.0), ap, observer=None, h=0.1,
                        min_turn_radius=min_turn_radius)


def _est(y: float, sog: float = 8.0) -> dict[str, float]:
    return {"x": 100.0, "y": y, "cog": 0.0, "course_rate": 0.0, "sog": sog}


def test_command_turns_at_most_at_sog_over_min_turn_radius() -> None:
    """A 45 deg step of the LOS command (500 m to port, lookahead 500 m) reaches the
    autopilot as a ramp of slope U/R_min = 8/800 rad/s, then holds at 45 deg; the rate
    fed forward is clipped to U/R_min."""
    pf = _follower(800.0)
    pf.step(0.0, _est(0.0))
    assert pf.diagnostics()["chi_d"] == pytest.approx(0.0)
    r_max = 8.0 / 800.0
    for k in range(1, 101):
        pf.step(0.1 * k, _est(-500.0))
        assert pf.diagnostics()["chi_d"] == pytest.approx(min(k * 0.1 * r_max, math.pi / 4))
        assert abs(pf.diagnostics()["chi_d_rate"]) <= r_max
    for k in range(101, 800):
        pf.step(0.1 * k, _est(-500.0))
    assert pf.diagnostics()["chi_d"] == pytest.approx(math.pi / 4)


def test_without_the_limit_the_step_passes_at_once() -> None:
    pf = _follower(None)
    pf.step(0.0, _est(0.0))
    pf.step(0.1, _est(-500.0))
    assert pf.diagnostics()["chi_d"] == pytest.approx(math.pi / 4)


def test_limit_needs_a_positive_radius_and_the_sog() -> None:
    with pytest.raises(InputError, match="min_turn_radius"):
        _follower(0.0)
    pf = _follower(800.0)
    est = _est(0.0)
    del est["sog"]
    with pytest.raises(InputError, match="sog"):
        pf.step(0.0, est)
    with pytest.raises(InputError, match="sog"):
        _follower(800.0).step(0.0, _est(0.0, sog=math.nan))


def test_tuned_min_turn_radius_is_the_ships_turning_radius_at_12_deg() -> None:
    """The tuned fillet (the claims row ``tuned``, kvlcc2-los-gnss-ekf's before the
    turning-test one) limits the command's rate of turn to U/887 m: half the steady
    turning diameter of the MMG KVLCC2 at 12 deg rudder from the service speed
    (turning-circle test, workbench.design.maneuvers), within 1 %."""
    from benchmark_scripts import load

    from plants.registry import load_ship
    from workbench.design.maneuvers import turning_circle

    R = float(load("claims").LOS_TUNED["controller.min_turn_radius"])
    tc = turning_circle(load_ship("kvlcc2"), math.radians(12.0))
    assert R == pytest.approx(0.5 * tc.metrics["steady_diameter_m"], rel=0.01)
