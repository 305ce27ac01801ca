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
           if k not in ("turn_radius", "wheel_over_lead", "turn_rate_ramp",
                        "fillet_rudder_fraction", "fillet_ramp")}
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
    tuned = ("turn_radius", "wheel_over_lead", "turn_rate_ramp", "min_turn_radius",
             "fillet_rudder_fraction", "fillet_ramp")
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


def test_maneuver_turn_reproduces_the_turning_test(kvlcc2) -> None:
    """maneuver_turn against the turning circles it is derived from (invariants of the
    construction, on the plant object): the arc radius is the mean steady turning radius of
    the two sides at delta_d; at a 90 deg corner the navigator's wheel-over point lies the
    advance before the waypoint (d_WOP = A - Tr / tan 90 deg = A), so lead + R + beta_ss R
    (the drift lead's course gain as a distance on the arc) equals the turning test's
    advance at 90 deg on the side of the turn; the rate limit is the test's largest yaw
    rate at the approach speed; the drift lead beta_ss R_ss."""
    from workbench.sim.factories.controllers import maneuver_turn

    d_d = 2.0 / 3.0 * kvlcc2.rudder_limit
    corners = [math.radians(45.0), -math.pi / 2.0]
    g = maneuver_turn(kvlcc2, d_d, corners)
    stb, port = (turning_circle(kvlcc2, s * d_d) for s in (1.0, -1.0))
    R = 0.25 * (stb.metrics["steady_diameter_m"] + port.metrics["steady_diameter_m"])
    assert g["turn_radius"] == pytest.approx(R, rel=5e-3)
    assert g["wheel_over_lead"][1] + g["turn_radius"] + g["drift_lead"] == pytest.approx(
        port.metrics["advance_m"], rel=5e-3)
    r_max = max(float(abs(m.trajectory.x[:, kvlcc2.state_index("r")]).max())
                for m in (stb, port))
    assert g["min_turn_radius"] == pytest.approx(kvlcc2.service_speed / r_max, rel=5e-3)
    assert g["drift_lead"] == pytest.approx(math.radians(g["drift_deg"]) * R, rel=5e-3)
    assert 0.0 < g["turn_rate_ramp"] <= 2.0 * min(g["wheel_over_lead"])
    # the 45 deg corner: d_WOP = A(45) - Tr(45) / tan 45 lies between the arc's tangent
    # distance and the 90 deg advance
    assert g["turn_radius"] * math.tan(math.radians(22.5)) < g["wop_distance_m"][0] \
        < stb.metrics["advance_m"]


def test_maneuver_turn_follows_the_plant_and_its_limit(kvlcc2) -> None:
    """The factory key derives the fillet from the plant that runs: a lower rudder limit
    (the autopilot's ``limit``) gives a lower design rudder, hence a wider arc and a lower
    rate limit (a larger min_turn_radius); another MMG ship (esso-osaka-3m, model scale)
    gets its own, scaled fillet (radius within 1-5 L, as turning circles at 23 deg are)."""
    from workbench.sim.factories.controllers import maneuver_turn

    sc = load_scenario("kvlcc2-los-gnss-ekf")
    tuned = ("turn_radius", "wheel_over_lead", "turn_rate_ramp", "min_turn_radius",
             "fillet_rudder_fraction", "fillet_ramp")
    sec = {k: v for k, v in sc.data["controller"].items() if k not in tuned}
    f35 = make_path_follower(kvlcc2, {**sec, "fillet_rudder_fraction": 2 / 3}, sc)
    f25 = make_path_follower(kvlcc2, {**sec, "fillet_rudder_fraction": 2 / 3, "limit": 25.0},
                             sc)
    assert f35.turn_design["design_rudder_deg"] == pytest.approx(35.0 * 2 / 3)
    assert f25.turn_design["design_rudder_deg"] == pytest.approx(25.0 * 2 / 3)
    assert f25.wpm.turn_radius > 1.05 * f35.wpm.turn_radius
    assert f25.min_turn_radius > f35.min_turn_radius
    assert len(f35.wpm.leads) == 4
    with pytest.raises(InputError, match="fillet_rudder_fraction sets the fillet"):
        make_path_follower(kvlcc2, {**sec, "fillet_rudder_fraction": 0.5,
                                    "turn_radius": 600.0}, sc)
    with pytest.raises(InputError, match="fillet_rudder_fraction = 1.5"):
        make_path_follower(kvlcc2, {**sec, "fillet_rudder_fraction": 1.5}, sc)
    esso = load_ship("esso-osaka-3m")
    g = maneuver_turn(esso, 2 / 3 * esso.rudder_limit, [math.pi / 2.0])
    assert 1.0 * esso.length < g["turn_radius"] < 5.0 * esso.length
    with pytest.raises(InputError, match="design rudder"):
        maneuver_turn(esso, 1.5 * esso.rudder_limit)


def test_maneuver_turn_course_ramp_is_the_build_up_of_the_tests_course_curvature(
        kvlcc2) -> None:
    """``ramp = "course"`` against the turning circles it is read from: the run to 63 % of
    the steady path curvature recomputed from the test's positions alone (the track's
    direction by finite differences of x and y, not the ``psi + atan2(v, u)`` the
    construction uses), within 2 %; on this ship the course curvature builds up far slower
    than the yaw rate (drift and speed loss), so the course ramp is longer than the yaw
    ramp; each corner's ramp is that run cut to the arc's length and to twice the
    corner's lead."""
    import numpy as np

    from workbench.sim.factories.controllers import maneuver_turn

    d_d = 0.65 * kvlcc2.rudder_limit
    corners = [math.radians(45.0), -math.pi / 2.0]
    g = maneuver_turn(kvlcc2, d_d, corners, ramp="course")
    yaw = maneuver_turn(kvlcc2, d_d, corners)
    ix, iy = kvlcc2.state_index("x"), kvlcc2.state_index("y")
    for k, side in enumerate((1.0, -1.0)):
        m = turning_circle(kvlcc2, side * d_d)
        x, y = m.trajectory.x[:, ix], m.trajectory.x[:, iy]
        run = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
        chi = side * np.unwrap(np.arctan2(np.diff(y), np.diff(x)))
        mid = 0.5 * (run[1:] + run[:-1])
        kappa = np.diff(chi) / np.diff(mid)
        R_side = 0.5 * m.metrics["steady_diameter_m"]
        s63 = float(0.5 * (mid[1:] + mid[:-1])[np.argmax(kappa >= (1 - math.exp(-1)) / R_side)])
        assert g["course_ramp_m"][k] == pytest.approx(s63, rel=0.02)
        assert g["course_ramp_m"][k] > 2.0 * yaw["turn_rate_ramp"]
    for t, lead, ramp in zip(corners, g["wheel_over_lead"], g["turn_rate_ramp"], strict=True):
        cs = g["course_ramp_m"][0 if t > 0 else 1]
        assert ramp == pytest.approx(min(cs, g["turn_radius"] * abs(t), 2.0 * lead))
    with pytest.raises(InputError, match="ramp = 'heading'"):
        maneuver_turn(kvlcc2, d_d, corners, ramp="heading")


def test_fillet_ramp_key_reads_the_course_ramp_and_needs_the_fraction(kvlcc2) -> None:
    """``fillet_ramp = "course"`` (kvlcc2-los-gnss-ekf) gives the follower one ramp per
    corner (those of maneuver_turn); without ``fillet_rudder_fraction`` it is an error
    naming the key."""
    sc = load_scenario("kvlcc2-los-gnss-ekf")
    sec = dict(sc.data["controller"])
    f = make_path_follower(kvlcc2, sec, sc)
    assert f.wpm.ramps == pytest.approx(f.turn_design["turn_rate_ramp"])
    assert len(f.wpm.ramps) == 4 and len(set(f.wpm.ramps)) == 4
    sec.pop("fillet_rudder_fraction")
    with pytest.raises(InputError, match="fillet_ramp = 'course' needs fillet_rudder_fraction"):
        make_path_follower(kvlcc2, sec, sc)
