"""LOS geometry, guidance laws, waypoint switching and the LOS observer.

References: Fossen (2021) Handbook, Sec. 12.4 (LOS geometry, along-track and
cross-track errors, circle of acceptance); Fossen (2022) J. Mar. Sci. Technol.
27:806-813 (LOS on course, LOS observer); Borhaug, Pavlov & Pettersen (2008)
CDC (ILOS); Fossen (2023) IEEE TCST 31(6) (ALOS).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.autopilot import CourseAutopilot, HeadingAutopilot
from controllers.los import (
    ALOSGuidance,
    ILOSGuidance,
    LOSGuidance,
    LOSObserver,
    PathFollower,
    WaypointManager,
    los_geometry,
)
from plants.errors import InputError, ShapeError


@pytest.mark.parametrize(
    ("pos", "p0", "p1", "expected"),
    [
        # northbound leg, ship 4 m east (starboard): y_e = +4
        ((3.0, 4.0), (0, 0), (10, 0), (0.0, 3.0, 4.0)),
        # eastbound leg, ship 2 m north (port side): y_e = -2
        ((2.0, 5.0), (0, 0), (0, 10), (math.pi / 2, 5.0, -2.0)),
        # diagonal NE leg, point on the path at distance 10*sqrt(2)
        ((10.0, 10.0), (0, 0), (20, 20), (math.pi / 4, 10 * math.sqrt(2), 0.0)),
        # southbound leg, ship behind the start and to the west (starboard of southbound)
        ((5.0, -3.0), (0, 0), (-10, 0), (-math.pi, -5.0, 3.0)),
    ],
)
def test_geometry_known_cases(pos, p0, p1, expected) -> None:
    """Along/cross-track by the path-frame rotation of Fossen (2021) Sec. 12.4, by hand."""
    pi_p, s, ye = los_geometry(pos[0], pos[1], p0, p1)
    assert pi_p == pytest.approx(expected[0], abs=1e-12)
    assert s == pytest.approx(expected[1], abs=1e-12)
    assert ye == pytest.approx(expected[2], abs=1e-12)


def test_los_course_at_one_lookahead_is_45_degrees_off_path() -> None:
    """y_e = Delta gives chi_d = pi_p - atan(1) = pi_p - 45 deg (steer back to port)."""
    g = LOSGuidance(500.0)
    assert g.command(0.3, 500.0, 0.1) == pytest.approx(0.3 - math.pi / 4, abs=1e-12)
    assert g.command(0.3, 0.0, 0.1) == pytest.approx(0.3, abs=1e-12)


def test_ilos_and_alos_single_step_formulas() -> None:
    """One step of the integrator/adaptation laws against hand computation."""
    D, k, h, ye = 100.0, 0.5, 0.2, 20.0
    il = ILOSGuidance(D, k)
    il.y_int = 4.0
    psi = il.command(0.0, ye, h)
    assert psi == pytest.approx(-math.atan((ye + k * 4.0) / D), abs=1e-12)
    assert il.y_int == pytest.approx(4.0 + h * D * ye / (D**2 + (ye + k * 4.0) ** 2), rel=1e-12)
    al = ALOSGuidance(D, gamma=0.002)
    al.beta_hat = 0.05
    psi = al.command(0.1, ye, h)
    assert psi == pytest.approx(0.1 - 0.05 - math.atan(ye / D), abs=1e-12)
    assert al.beta_hat == pytest.approx(0.05 + h * 0.002 * D * ye / math.hypot(D, ye), rel=1e-12)


def _crab_run(guidance, current: float, U: float = 5.0, t_end: float = 3000.0,
              h: float = 0.5) -> tuple[float, object]:
    """Kinematic ship holding psi = psi_d on a northbound path, eastward current."""
    wpm = WaypointManager([(0.0, 0.0), (1e6, 0.0)], radius=10.0)
    x, y = 0.0, 50.0
    for k in range(int(t_end / h)):
        pi_p, _, ye = wpm.update(x, y, k * h)
        psi = guidance.command(pi_p, ye, h)
        x += h * U * math.cos(psi)
        y += h * (U * math.sin(psi) + current)
    return y, guidance


def test_heading_los_has_the_analytic_crab_offset() -> None:
    """Plain LOS on heading in a cross current settles at y_e = Delta tan(asin(Vc/U))."""
    D, U, Vc = 200.0, 5.0, 0.5
    y, _ = _crab_run(LOSGuidance(D), Vc, U)
    assert y == pytest.approx(D * math.tan(math.asin(Vc / U)), rel=1e-3)


def test_ilos_removes_the_crab_offset() -> None:
    """ILOS: y_e -> 0 in the same current (Borhaug et al. 2008, Theorem 1)."""
    y, _ = _crab_run(ILOSGuidance(200.0, kappa=0.5), 0.5, 5.0, t_end=6000.0)
    assert abs(y) < 0.5


def test_alos_estimates_the_crab_angle() -> None:
    """ALOS: y_e -> 0 and beta_hat -> asin(Vc/U) (Fossen 2023)."""
    y, g = _crab_run(ALOSGuidance(200.0, gamma=0.001), 0.5, 5.0, t_end=6000.0)
    assert abs(y) < 0.5
    assert g.beta_hat == pytest.approx(math.asin(0.5 / 5.0), rel=0.01)


def test_along_track_switching_at_radius_before_the_end() -> None:
    """Switch when s >= L_k - R, whatever the cross-track error."""
    wpm = WaypointManager([(0, 0), (2000, 0), (2000, 3000)], radius=400.0)
    wpm.update(1599.0, 900.0, 1.0)
    assert wpm.k == 0
    pi_p, s, ye = wpm.update(1601.0, 900.0, 2.0)
    assert wpm.k == 1 and wpm.switches == [2.0]
    # now on the eastbound leg from (2000, 0): s = 900, y_e = -(1601 - 2000) = 399
    assert (pi_p, s, ye) == pytest.approx((math.pi / 2, 900.0, 399.0))


def test_circle_of_acceptance_needs_to_be_inside() -> None:
    """Passing 500 m wide of the waypoint does not switch with a 400 m circle."""
    wpm = WaypointManager([(0, 0), (2000, 0), (2000, 3000)], radius=400.0, switching="circle")
    wpm.update(2100.0, -500.0)
    assert wpm.k == 0
    wpm.update(1800.0, 300.0)
    assert wpm.k == 1


def test_after_last_waypoint_the_last_line_is_followed() -> None:
    """After the final waypoint: finished, same segment, s beyond its length."""
    wpm = WaypointManager([(0, 0), (1000, 0), (1000, 1000)], radius=100.0)
    wpm.update(950.0, 0.0)
    assert wpm.k == 1 and not wpm.finished
    wpm.update(1000.0, 950.0)
    assert wpm.finished and wpm.k == 1
    pi_p, s, ye = wpm.update(1010.0, 1500.0)
    assert (pi_p, s, ye) == pytest.approx((math.pi / 2, 1500.0, -10.0))
    assert len(wpm.switches) == 2


def test_los_observer_tracks_a_ramp_and_saturates() -> None:
    """Ramp of 0.5 deg/s -> rate 0.5 deg/s; ramp of 3 deg/s -> rate held at 1 deg/s."""
    for slope, expect in ((0.5, 0.5), (3.0, 1.0)):
        obs = LOSObserver(K_f=0.2, rate_max=math.radians(1.0))
        obs.reset(0.0)
        h = 0.1
        for k in range(1, 3001):
            obs.step(math.radians(slope) * k * h, h)
        assert math.degrees(obs.rate) == pytest.approx(expect, rel=0.01)


def test_los_observer_crosses_pi_the_short_way() -> None:
    """From 179 deg to a command of -179 deg: the estimate goes through 180, not 0."""
    obs = LOSObserver(K_f=0.2)
    obs.reset(math.radians(179.0))
    seen = []
    for _ in range(400):
        seen.append(obs.step(math.radians(-179.0), 0.1)[0])
    assert min(abs(np.asarray(seen))) > math.radians(170.0)
    assert obs.angle == pytest.approx(math.radians(-179.0), abs=math.radians(0.05))


def test_path_follower_rejects_mismatched_guidance_and_autopilot() -> None:
    wpm = WaypointManager([(0, 0), (100, 0)], radius=10.0)
    with pytest.raises(InputError, match="expects 'psi_d'"):
        PathFollower(wpm, LOSGuidance(50.0), HeadingAutopilot(0.1, 20.0, 0.1))
    with pytest.raises(InputError, match="expects 'chi_d'"):
        PathFollower(wpm, ALOSGuidance(50.0), CourseAutopilot(0.1, 20.0, 0.1))


def test_path_follower_on_nomoto_ship_converges_to_the_path() -> None:
    """Nomoto ship (K = 0.1 1/s, T = 20 s, U = 5 m/s), LOS + course autopilot:
    the cross-track error of a 100 m offset start decays below 1 m within 1500 s
    (LOS is UGAS for Delta > 0; Fossen 2021 Sec. 12.4)."""
    K, T, U, h = 0.1, 20.0, 5.0, 0.1
    pf = PathFollower(WaypointManager([(0, 0), (20000, 0)], radius=100.0), LOSGuidance(300.0),
                      CourseAutopilot(K, T, wn=0.1, h=h), LOSObserver(0.2), h=h)
    x, y, psi, r = 0.0, 100.0, 0.0, 0.0
    for k in range(int(1500 / h)):
        est = {"x": x, "y": y, "cog": psi, "course_rate": r}
        d = pf.step(k * h, est)["delta"]
        r += h * (K * d - r) / T
        psi += h * r
        x += h * U * math.cos(psi)
        y += h * U * math.sin(psi)
    assert abs(pf.diagnostics()["cross_track"]) < 1.0


def test_bad_waypoints_rejected() -> None:
    with pytest.raises(ShapeError, match="waypoints"):
        WaypointManager([(0, 0)], radius=1.0)
    with pytest.raises(InputError, match="zero length"):
        WaypointManager([(0, 0), (0, 0), (1, 1)], radius=1.0)
    with pytest.raises(InputError, match="radius = -5"):
        WaypointManager([(0, 0), (1, 1)], radius=-5)
    with pytest.raises(InputError, match="switching = 'nearest'"):
        WaypointManager([(0, 0), (1, 1)], radius=1.0, switching="nearest")


# ------------------------------------------------------------------ fillet arcs
def test_fillet_arc_is_tangent_to_both_legs_and_ends_on_the_next_leg():
    """90 deg starboard corner at (1000, 0), R = 200 m: the arc runs from (800, 0) to
    (1000, 200) about the centre (800, 200) (tangent distance R tan(45 deg) = R); on it
    the cross-track error is R - rho, the path angle the circle's tangent; after it
    the next leg is active with its own geometry."""
    from controllers.los import FilletWaypointManager

    m = FilletWaypointManager([(0, 0), (1000, 0), (1000, 1000)], radius=50.0,
                              turn_radius=200.0)
    assert m.update(799.0, 0.0)[2] == pytest.approx(0.0) and not m.on_arc
    c = (800.0, 200.0)
    for ang in (10.0, 45.0, 80.0):  # points 5 m outside the circle at polar angle -90 + ang
        a = math.radians(-90.0 + ang)
        x, y = c[0] + 205.0 * math.cos(a), c[1] + 205.0 * math.sin(a)
        pi_p, _, ye = m.update(x, y)
        assert m.on_arc and m.k == 1 and m.turn_sign == 1.0
        assert ye == pytest.approx(-5.0, abs=1e-9)
        assert math.degrees(pi_p) == pytest.approx(ang, abs=1e-9)
    pi_p, s, ye = m.update(1001.0, 201.0)
    assert not m.on_arc and m.k == 1
    assert (math.degrees(pi_p), s, ye) == pytest.approx((90.0, 201.0, -1.0))


def test_fillet_wheel_over_lead_previews_the_turn_without_a_jump():
    """With a lead of 100 m the arc becomes active 100 m before its start; there the
    cross-track error is still the leg's (continuous) and the path angle turns by
    (lead - distance to go)/R: 0 at the wheel-over point, 100/R rad at the arc start."""
    from controllers.los import FilletWaypointManager

    m = FilletWaypointManager([(0, 0), (1000, 0), (1000, 1000)], radius=50.0,
                              turn_radius=200.0, lead=100.0)
    assert not m.on_arc and m.update(699.0, 3.0)[2] == pytest.approx(3.0)
    pi_p, _, ye = m.update(700.0, 3.0)
    assert m.on_arc and ye == pytest.approx(3.0) and pi_p == pytest.approx(0.0, abs=1e-12)
    pi_p, _, ye = m.update(750.0, 3.0)
    assert ye == pytest.approx(3.0) and pi_p == pytest.approx(50.0 / 200.0)


def test_fillet_arcs_that_do_not_fit_are_refused():
    from controllers.los import FilletWaypointManager

    with pytest.raises(InputError, match="turn_radius = 900 m"):
        FilletWaypointManager([(0, 0), (1000, 0), (1000, 1000)], radius=50.0,
                              turn_radius=900.0, lead=200.0)
    with pytest.raises(InputError, match="lead"):
        FilletWaypointManager([(0, 0), (1000, 0)], radius=50.0, turn_radius=100.0, lead=-1.0)


def _los_tuned_row() -> dict:
    """The tuned fillet's overrides: the row ``tuned`` of the claims study (the fillet
    kvlcc2-los-gnss-ekf had before the one from the turning test)."""
    from benchmark_scripts import load

    return dict(load("claims").LOS_TUNED)


def test_tuned_turn_radius_is_the_ships_turning_radius_at_20_deg():
    """The tuned fillet (the claims row ``tuned``, kvlcc2-los-gnss-ekf's before the
    turning-test one) plans its arcs with R = 615 m: half the steady turning diameter of
    the MMG KVLCC2 at 20 deg rudder from the service speed (turning-circle test,
    workbench.design.maneuvers), within 1 %."""
    from plants.registry import load_ship
    from workbench.design.maneuvers import turning_circle

    R = float(_los_tuned_row()["controller.turn_radius"])
    tc = turning_circle(load_ship("kvlcc2"), math.radians(20.0))
    assert R == pytest.approx(0.5 * tc.metrics["steady_diameter_m"], rel=0.01)


def test_fillet_turn_rate_ramp_keeps_the_command_continuous_and_the_total_turn():
    """With a ramp l the commanded arc angle is run^2/(2 R l) for run < l, then
    (run - l/2)/R, and reaches the full sweep exactly at run = R sweep + l; angle and
    rate are continuous (no step in the commanded rate of turn)."""
    from controllers.los import FilletWaypointManager

    m = FilletWaypointManager([(0, 0), (1000, 0), (1000, 1000)], radius=50.0,
                              turn_radius=200.0, lead=150.0, ramp=100.0)
    sweep = math.pi / 2
    R, l = 200.0, 100.0
    end = R * sweep + l
    assert m._preview_angle(50.0, sweep) == pytest.approx(50.0**2 / (2 * R * l))
    assert m._preview_angle(200.0, sweep) == pytest.approx(150.0 / R)
    assert m._preview_angle(end, sweep) == pytest.approx(sweep)
    assert m._preview_angle(end + 10.0, sweep) == sweep
    run = np.linspace(-10.0, end + 10.0, 20001)
    a = np.array([m._preview_angle(float(s), sweep) for s in run])
    rate = np.diff(a) / np.diff(run)
    assert np.max(np.abs(np.diff(rate))) < 1e-3 / R  # no jump in the rate of turn
    assert np.max(rate) == pytest.approx(1.0 / R, rel=1e-6)
    # up to twice the lead: the command's circle (entered ramp/2 after the wheel-over)
    # starts no later than the arc
    FilletWaypointManager([(0, 0), (1000, 0), (1000, 1000)], radius=50.0,
                          turn_radius=200.0, lead=50.0, ramp=100.0)
    with pytest.raises(InputError, match="ramp"):
        FilletWaypointManager([(0, 0), (1000, 0), (1000, 1000)], radius=50.0,
                              turn_radius=200.0, lead=40.0, ramp=100.0)


def test_fillet_ramp_per_corner_is_each_corners_own():
    """One ramp per corner: each corner's command rises over its own ramp (the angle is
    run^2/(2 R l_k) on the ramp), still reaching the full sweep of that corner at
    R sweep + l_k; each ramp within twice its own corner's lead, one value or one per
    corner."""
    from controllers.los import FilletWaypointManager

    wp = [(0, 0), (1000, 0), (1000, 1000), (0, 1000)]
    m = FilletWaypointManager(wp, radius=50.0, turn_radius=200.0, lead=[150.0, 60.0],
                              ramp=[250.0, 100.0])
    assert m.ramps == [250.0, 100.0] and m.ramp == 250.0
    sweep, R = math.pi / 2, 200.0
    for k, l in enumerate((250.0, 100.0)):
        assert m._preview_angle(50.0, sweep, k) == pytest.approx(50.0**2 / (2 * R * l))
        assert m._preview_angle(R * sweep + l, sweep, k) == pytest.approx(sweep)
    # a ramp longer than the arc is cut to it: the rate rises over the arc, falls at once
    # (a triangle of peak 1/R, total turn the sweep)
    t = FilletWaypointManager(wp, radius=50.0, turn_radius=200.0, lead=[300.0, 300.0],
                              ramp=[600.0, 100.0])
    arc = R * sweep
    assert t._preview_angle(arc, sweep, 0) == pytest.approx(0.5 * sweep)
    assert t._preview_angle(2 * arc, sweep, 0) == pytest.approx(sweep)
    with pytest.raises(InputError, match="corner 1"):
        FilletWaypointManager(wp, radius=50.0, turn_radius=200.0, lead=[150.0, 40.0],
                              ramp=[100.0, 100.0])
    with pytest.raises(InputError, match="one per corner"):
        FilletWaypointManager(wp, radius=50.0, turn_radius=200.0, lead=150.0,
                              ramp=[100.0, 100.0, 100.0])
