"""The LOS fillet from the ship's own turning test (workbench.sim.factories.controllers.turn_geometry).

Reference: the navigator's wheel-over construction. A circle of radius Tr tangent to the
approach course, entered A - Tr after the wheel-over point, passes the 90 deg point of
the turn at advance A and transfer Tr; so the factory must give radius = transfer and
lead = advance - transfer of the turning circle at the fillet's rudder, on the plant that
runs. The ramp is the run to 63 % of the steady yaw rate, at most the lead.
"""

from __future__ import annotations

import math

import pytest

from plants.errors import InputError
from plants.registry import load_ship
from workbench.design.maneuvers import turning_circle
from workbench.sim.factories.controllers import make_path_follower, turn_geometry
from workbench.sim.scenario import load_scenario


@pytest.fixture(scope="module")
def kvlcc2():
    return load_ship("kvlcc2")


def test_turn_geometry_is_the_wheel_over_construction(kvlcc2) -> None:
    g = turn_geometry(kvlcc2, math.radians(20.0))
    m = turning_circle(kvlcc2, math.radians(20.0)).metrics
    assert g["turn_radius"] == pytest.approx(m["transfer_m"], rel=1e-12)
    assert g["wheel_over_lead"] == pytest.approx(m["advance_m"] - m["transfer_m"], rel=1e-12)
    assert 0.0 < g["turn_rate_ramp"] <= g["wheel_over_lead"]
    # the equivalent circle passes the 90 deg point at the turning test's advance
    assert g["wheel_over_lead"] + g["turn_radius"] == pytest.approx(m["advance_m"], rel=1e-12)


def test_los_factory_takes_the_fillet_from_the_plant_and_refuses_both(kvlcc2) -> None:
    sc = load_scenario("kvlcc2-los-gnss-ekf")
    sec = {k: v for k, v in sc.data["controller"].items()
           if k not in ("turn_radius", "wheel_over_lead", "turn_rate_ramp")}
    f = make_path_follower(kvlcc2, {**sec, "turn_rudder": 20.0}, sc)
    assert f.wpm.turn_radius == pytest.approx(f.turn_design["transfer_m"])
    assert f.wpm.lead == pytest.approx(f.turn_design["wheel_over_lead"])
    with pytest.raises(InputError, match="turn_rudder sets turn_radius"):
        make_path_follower(kvlcc2, {**sec, "turn_rudder": 20.0, "turn_radius": 600.0}, sc)


def test_design_turn_keeps_the_inverse_model_within_the_limit() -> None:
    """design_turn against its first-order model: a commanded rate rising linearly to
    U kappa(delta_d) in t_r asks the inverse model's rudder kappa^-1((r + T r') / U), which at
    the end of the rise is exactly the limit (linear kappa: delta_d (1 + T / t_r) =
    delta_max); the steady part holds delta_d on the circle of radius 1 / kappa(delta_d);
    the lead is half the ramp (the clothoid's shift) plus the chain's lag run at U."""
    from workbench.sim.factories.controllers import design_turn

    K, T, U = 0.0183, 43.2, 7.97
    d_d, d_max, lag = math.radians(23.0), math.radians(35.0), 13.5
    g = design_turn(lambda d: K * d / U, T, d_d, d_max, U, lag)
    assert g["turn_radius"] == pytest.approx(U / (K * d_d), rel=1e-12)
    assert g["min_turn_radius"] == g["turn_radius"]
    t_r = g["turn_rate_ramp"] / U
    r = K * d_d
    assert (r + T * r / t_r) / K == pytest.approx(d_max, rel=1e-12)
    assert g["wheel_over_lead"] == pytest.approx(0.5 * g["turn_rate_ramp"] + U * lag, rel=1e-12)
    assert g["turn_rate_ramp"] <= 2.0 * g["wheel_over_lead"]  # what the fillet accepts
    # a nonlinear curvature (tighter at the limit): a shorter ramp than the linear one
    g2 = design_turn(lambda d: K * d / U * (1.0 + d), T, d_d, d_max, U, lag)
    assert g2["turn_rate_ramp"] < g["turn_rate_ramp"]
    for bad in (0.0, d_max, 1.2 * d_max):
        with pytest.raises(InputError, match="design rudder"):
            design_turn(lambda d: K * d / U, T, bad, d_max, U, lag)


def test_los_factory_designs_the_fillet_from_the_autopilot_model(kvlcc2) -> None:
    """turn_design_rudder: the fillet from the autopilot's own Nomoto K, T (the one its
    feed-forward inverts) at the straight-run speed, and the lag of the scenario's chain
    (LOS observer 1/K_f, command filter, rudder dead time)."""
    sc = load_scenario("kvlcc2-los-gnss-ekf")
    tuned = ("turn_radius", "wheel_over_lead", "turn_rate_ramp", "min_turn_radius")
    sec = {k: v for k, v in sc.data["controller"].items() if k not in tuned}
    f = make_path_follower(kvlcc2, {**sec, "turn_design_rudder": 35.0 * 2 / 3}, sc)
    d, g = f.turn_design, f.autopilot.gains
    U = kvlcc2.service_speed
    lag = 1.0 / sec["K_f"] + sec["command_filter_T"] + \
        sc.data["actuators"]["rudder"]["dead_time"]
    assert d["lag_s"] == pytest.approx(lag)
    assert f.wpm.turn_radius == pytest.approx(U / (g.K * math.radians(35.0 * 2 / 3)))
    assert f.min_turn_radius == pytest.approx(f.wpm.turn_radius)
    assert f.wpm.ramp == pytest.approx(U * g.T * 2.0)  # delta_d = 2/3 limit: t_r = 2 T
    assert f.wpm.lead == pytest.approx(0.5 * f.wpm.ramp + U * lag)
    with pytest.raises(InputError, match="turn_design_rudder sets turn_radius"):
        make_path_follower(kvlcc2, {**sec, "turn_design_rudder": 20.0, "turn_radius": 600.0},
                           sc)
