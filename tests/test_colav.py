"""Collision avoidance: SB-MPC and VO on synthetic encounters, the predictor, the protocol.

The encounters run in a small kinematic harness (below): the own ship is the
first-order Nomoto model of the KVLCC2 (K = 0.0183 1/s, T = 43.2 s at 15.5 kn, the
linearisation ``workbench.design.nomoto`` gives at wn = 0.05 rad/s) under the
pole-placed PD course law with the 35 deg rudder limit, its speed following the
quadratic-resistance surge response; the targets run on straight lines (or turn
as a test says) and reach the layer as tracks built in this file. Every encounter
is set up as in Imazu (1987): without avoidance all ships reach one point at the
same time, TCPA 25 min. The pass criteria are the layers' own parameters
(``safety_distance``), the COLREG rules (side of the pass, direction of the turn)
and the 0.5 NM the KVLCC2 must keep.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pytest

from controllers.colav.base import check_layer
from controllers.colav.prediction import NomotoPrediction
from controllers.colav.sbmpc import SBMPC
from controllers.colav.vo import VelocityObstacle
from controllers.pid import pole_placement
from plants.errors import InputError

K, T, WN = 0.0183, 43.2, 0.05     # KVLCC2 first-order Nomoto model, 1/s, s; autopilot rad/s
DMAX = math.radians(35.0)
U = 7.97                           # m/s (15.5 kn)
TU = 300.0                         # s, surge time constant of the harness ship
NM = 1852.0


@dataclass
class Track:
    """The fields of the contract's ``observers.tracker.Track`` the layers read."""

    x: float
    y: float
    vn: float
    ve: float
    track_id: str = "t0"
    mmsi: int | None = None
    P: np.ndarray = field(default_factory=lambda: np.diag([25.0, 25.0, 0.01, 0.01]))
    length: float | None = 320.0
    beam: float | None = 58.0

    @property
    def sog(self) -> float:
        return math.hypot(self.vn, self.ve)

    @property
    def cog(self) -> float:
        return math.atan2(self.ve, self.vn)


@dataclass
class Target:
    x: float
    y: float
    course: float
    speed: float
    steer: Callable[[float, Target], float] | None = None  # t, self -> course, rad


def imazu_target(heading_deg: float, speed: float = U, tcpa: float = 1500.0) -> Target:
    """A target reaching the own ship's position at ``tcpa`` s (own ship north at U)."""
    c = math.radians(heading_deg)
    return Target(U * tcpa - speed * tcpa * math.cos(c), -speed * tcpa * math.sin(c), c, speed)


def encounter(layer, targets: list[Target], duration: float = 2000.0, h: float = 1.0):
    """Run the harness; returns a dict of arrays: t, x, y, psi, u and per-target tx, ty, d."""
    g = pole_placement(K, T, WN, integral=False)
    x = y = psi = r = 0.0
    u = U
    period = 1.0 / layer.rate_hz
    k_next = 0
    chi_c, u_c = 0.0, U
    n = int(duration / h) + 1
    out = {k: np.empty(n) for k in ("t", "x", "y", "psi", "u")}
    tx = np.empty((len(targets), n))
    ty = np.empty((len(targets), n))
    layer.reset()
    for k in range(n):
        t = k * h
        if k >= k_next:
            tracks = [Track(a.x, a.y, a.speed * math.cos(a.course), a.speed * math.sin(a.course),
                            track_id=f"t{i}") for i, a in enumerate(targets)]
            dec = layer.decide(t, {"x": x, "y": y, "psi": psi, "cog": psi, "sog": u, "r": r},
                               tracks, {"course": 0.0, "speed": U})
            chi_c, u_c = dec["course"], dec["speed"]
            k_next = k + int(round(period / h))
        for key, val in (("t", t), ("x", x), ("y", y), ("psi", psi), ("u", u)):
            out[key][k] = val
        for i, a in enumerate(targets):
            tx[i, k], ty[i, k] = a.x, a.y
        e = (psi - chi_c + math.pi) % (2 * math.pi) - math.pi
        delta = max(-DMAX, min(DMAX, -g.Kp * e - g.Kd * r))
        r += h * (K * delta - r) / T
        psi += h * r
        u += h * (u_c * u_c - u * u) / (2.0 * U * TU)
        x += h * u * math.cos(psi)
        y += h * u * math.sin(psi)
        for a in targets:
            if a.steer is not None:
                a.course = a.steer(t, a)
            a.x += h * a.speed * math.cos(a.course)
            a.y += h * a.speed * math.sin(a.course)
    out["tx"], out["ty"] = tx, ty
    out["d"] = np.hypot(tx - out["x"], ty - out["y"])
    return out


def kt_predictor() -> NomotoPrediction:
    return NomotoPrediction(K, T, DMAX, WN, TU)


LAYERS = {
    "sbmpc": lambda: SBMPC(kt_predictor()),
    "vo": lambda: VelocityObstacle(),
}


def at_cpa(run, i: int = 0):
    """Index of the closest approach to target ``i`` and the target's offset from the own
    ship there, in own-ship axes: (ahead m, to starboard m)."""
    k = int(np.argmin(run["d"][i]))
    dx, dy = run["tx"][i, k] - run["x"][k], run["ty"][i, k] - run["y"][k]
    c, s = math.cos(run["psi"][k]), math.sin(run["psi"][k])
    return k, dx * c + dy * s, -dx * s + dy * c


# ------------------------------------------------------------------ prediction
def test_nomoto_prediction_matches_the_kt_ship_under_its_autopilot():
    """The closed-form prediction against the K-T ship with the pole-placed PD (the harness
    law) on course changes of 15-90 deg: within 4 deg of course over 600 s (3.5 deg
    measured; the prediction lags slightly, which errs on the safe side)."""
    g = pole_placement(K, T, WN, integral=False)
    pred = kt_predictor()
    for deg in (15.0, 30.0, 60.0, 90.0):
        psi = r = 0.0
        truth = []
        h = 0.5
        for k in range(1201):
            if k % 10 == 0:
                truth.append(psi)
            e = psi - math.radians(deg)
            delta = max(-DMAX, min(DMAX, -g.Kp * e - g.Kd * r))
            r += h * (K * delta - r) / T
            psi += h * r
        got = pred.course_profile(np.array([math.radians(deg)]), 0.0, 5.0, 120)[0]
        assert np.max(np.abs(np.degrees(got - np.array(truth)))) < 4.0, deg
        assert abs(math.degrees(got[-1]) - deg) < 0.05  # ends on the commanded course


def test_speed_profile_solves_the_quadratic_surge_model():
    """Closed form against RK4 of u' = (U_c^2 - u^2) / (2 U_ref T_u), factors 0, 0.5, 1."""
    pred = kt_predictor()
    got = pred.speed_profile(U, np.array([0.0, 0.5 * U, U]), U, 10.0, 90)
    k = 2.0 * U * TU
    for j, uc in enumerate((0.0, 0.5 * U, U)):
        u, h = U, 0.5
        f = lambda v, uc=uc: (uc * uc - v * v) / k  # noqa: E731
        for step in range(1, 1801):
            k1 = f(u)
            k2 = f(u + 0.5 * h * k1)
            k3 = f(u + 0.5 * h * k2)
            u += h / 6 * (k1 + 2 * k2 + 2 * k3 + f(u + h * k3))
            if step % 20 == 0:
                assert got[j, step // 20] == pytest.approx(u, rel=1e-6)


# ------------------------------------------------------------------ encounters
@pytest.mark.parametrize("kind", sorted(LAYERS))
def test_head_on_turns_to_starboard_and_passes_port_to_port(kind):
    """Rule 14: an alteration to starboard, the target passing on the own port side, no
    closer than the layer's safety distance."""
    layer = LAYERS[kind]()
    run = encounter(layer, [imazu_target(180.0)])
    k, ahead, starboard = at_cpa(run)
    assert run["psi"].max() > math.radians(10.0)          # a turn to starboard ...
    assert run["psi"].min() > -math.radians(1.0)          # ... and never to port
    assert starboard < 0.0                                 # target on the port side
    assert run["d"][0].min() >= layer.safety_distance


@pytest.mark.parametrize("kind", sorted(LAYERS))
def test_crossing_from_starboard_gives_way_astern(kind):
    """Rule 15: the own ship gives way to the target on her starboard side with a turn to
    starboard and does not cross ahead of it (at the closest approach the target is
    ahead of the own ship's beam and moving away from her bow)."""
    layer = LAYERS[kind]()
    tgt = imazu_target(270.0)
    run = encounter(layer, [tgt])
    k = int(np.argmin(run["d"][0]))
    # own ship relative to the target, along the target's course: < 0 = astern of it
    rel = ((run["x"][k] - run["tx"][0, k]) * math.cos(tgt.course)
           + (run["y"][k] - run["ty"][0, k]) * math.sin(tgt.course))
    assert rel < 0.0
    assert run["psi"].max() > math.radians(10.0)
    assert run["psi"].min() > -math.radians(1.0)
    assert run["d"][0].min() >= layer.safety_distance


@pytest.mark.parametrize("kind", sorted(LAYERS))
def test_stand_on_keeps_course_and_speed_while_the_give_way_ship_acts(kind):
    """Rule 17(a)(i): the target crossing from port gives way (a 60 deg turn to starboard
    at TCPA 20 min); the own ship keeps her course within 0.5 deg and her speed."""
    def steer(t: float, a: Target) -> float:
        return a.course if t < 300.0 else min(a.course + math.radians(0.5), math.radians(105))
    tgt = imazu_target(45.0)
    tgt.steer = steer
    layer = LAYERS[kind]()
    run = encounter(layer, [tgt])
    assert np.max(np.abs(run["psi"])) < math.radians(0.5)
    assert run["u"].min() > 0.999 * U
    assert run["d"][0].min() >= layer.safety_distance


@pytest.mark.parametrize("kind", sorted(LAYERS))
def test_stand_on_acts_when_the_give_way_ship_does_not(kind):
    """Rule 17(a)(ii), (b), (c): the target from port never acts; the own ship stands on
    until it is ``stand_on_tcpa`` from coming within the planning distance, then avoids
    it without turning to port, keeping the safety distance."""
    layer = LAYERS[kind]()
    tgt = imazu_target(45.0)
    w = math.hypot(tgt.speed * math.cos(tgt.course) - U, tgt.speed * math.sin(tgt.course))
    # the straight-line encounter comes within the planning distance at this time:
    t_close = 1500.0 - layer.memory.close_range / w
    run = encounter(layer, [tgt], duration=2500.0)
    k_act = int(np.argmax(np.abs(run["psi"]) > math.radians(1.0)))
    assert k_act > 0
    # stood on until that time was within stand_on_tcpa
    assert run["t"][k_act] >= t_close - layer.memory.stand_on_tcpa - 1.0 / layer.rate_hz
    assert run["psi"].min() > -math.radians(1.0)
    assert run["d"][0].min() >= layer.safety_distance


@pytest.mark.parametrize("kind", sorted(LAYERS))
def test_overtaking_keeps_clear(kind):
    """Rule 13: overtaking a target at 0.4 U on the same course (Imazu case 3), the own
    ship keeps out of the way by the safety distance."""
    layer = LAYERS[kind]()
    run = encounter(layer, [imazu_target(0.0, 0.4 * U)], duration=2200.0)
    assert run["d"][0].min() >= layer.safety_distance
    assert np.max(np.abs(run["psi"])) > math.radians(10.0)  # it did act


@pytest.mark.parametrize("kind", sorted(LAYERS))
@pytest.mark.parametrize("t_turn,final_deg", [(900.0, 120.0), (1100.0, 140.0)])
def test_head_on_target_turning_to_port_is_avoided(kind, t_turn, final_deg):
    """A head-on target that turns to port (towards the own ship's escape side, against
    Rule 14) at 0.5 deg/s, at TCPA 10 min to heading 120 deg or at TCPA 6.7 min to
    140 deg, after the own ship has begun her starboard turn: the layer re-plans and
    keeps its safety distance."""
    def steer(t: float, a: Target) -> float:
        if t < t_turn:
            return a.course
        return max(a.course - math.radians(0.5), math.radians(final_deg))
    tgt = imazu_target(180.0)
    tgt.steer = steer
    layer = LAYERS[kind]()
    run = encounter(layer, [tgt], duration=2200.0)
    assert run["d"][0].min() >= layer.safety_distance


def test_sbmpc_decision_holds_without_risk_and_reports():
    """No target with DCPA below the activation distance: the nominal course and speed
    come back unchanged and the layer says it is inactive."""
    layer = SBMPC(kt_predictor())
    far = Track(10000.0, 5000.0, 0.0, 0.0)  # at rest, DCPA 5 km
    out = layer.decide(0.0, {"x": 0.0, "y": 0.0, "psi": 0.0, "cog": 0.0, "sog": U},
                       [far], {"course": 0.3, "speed": U})
    assert out == {"course": 0.3, "speed": U}
    assert layer.diagnostics()["colav_active"] == 0.0


def test_sbmpc_collision_term_does_not_swamp_the_others():
    """Scaling: in a head-on at 8 km every starboard turn of 30 deg or more is safe; the
    chosen offset is the smallest of them (deviation and Rule 8 decide), not one of
    the extremes a swamping collision term picks."""
    layer = SBMPC(kt_predictor())
    tr = Track(8000.0, 0.0, -U, 0.0)
    layer.decide(0.0, {"x": 0.0, "y": 0.0, "psi": 0.0, "cog": 0.0, "sog": U, "r": 0.0},
                 [tr], {"course": 0.0, "speed": U})
    assert math.degrees(layer.last[0]) == pytest.approx(30.0)
    assert layer.last[1] == 1.0


def test_protocol_check_names_the_missing_member():
    class NoRate:
        def reset(self): ...
        def decide(self, t, own, tracks, nominal): ...
    with pytest.raises(InputError, match="rate_hz"):
        check_layer(NoRate())
    with pytest.raises(InputError, match="decide"):
        check_layer(type("X", (), {"rate_hz": 1.0, "reset": lambda self: None})())


@pytest.mark.parametrize("case,headings", [(12, (180.0, -45.0, -10.0)),
                                           (21, (-15.0, 15.0, -90.0))])
def test_sbmpc_three_target_imazu_cases(case, headings):
    """Imazu cases 12 and 21 (three targets, headings from Imazu 1987 / Sawada et al.
    2021, all through one point at 25 min): every target passed beyond the safety
    distance, and no turn to port."""
    layer = SBMPC(kt_predictor())
    run = encounter(layer, [imazu_target(h) for h in headings], duration=2600.0, h=2.0)
    assert run["d"].min() >= layer.safety_distance, case
    assert run["psi"].min() > -math.radians(1.0), case


def test_tentative_tracks_are_left_out():
    """A head-on track the tracker has not confirmed starts no manoeuvre; confirmed, it does."""
    layer = SBMPC(kt_predictor())
    own = {"x": 0.0, "y": 0.0, "psi": 0.0, "cog": 0.0, "sog": U, "r": 0.0}
    tr = Track(8000.0, 0.0, -U, 0.0)
    tr.status = "tentative"
    assert layer.decide(0.0, own, [tr], {"course": 0.0, "speed": U})["course"] == 0.0
    tr.status = "confirmed"
    assert layer.decide(5.0, own, [tr], {"course": 0.0, "speed": U})["course"] > 0.0


def test_engagement_beyond_the_assessment_range_keeps_the_rule():
    """A crossing target from starboard (Imazu case 2 geometry) is engaged 15 min before it
    comes within the planning distance, 11.5 km away: beyond the 6 NM watch range of
    ``plants.colreg.ColregThresholds``. Its situation must still be frozen as crossing
    give-way (Rule 15), not "none" (engaged without any COLREG term)."""
    from controllers.colav.targets import EncounterMemory
    from plants.colreg import Situation

    mem = EncounterMemory(2000.0, 900.0, 1400.0, 480.0)
    tgt = imazu_target(270.0)
    t = 480.0  # s after the start: TCPA 1020 s, range U sqrt(2) 1020 s = 11.5 km
    x_own = U * t
    tr = Track(tgt.x + tgt.speed * t * math.cos(tgt.course),
               tgt.y + tgt.speed * t * math.sin(tgt.course), 0.0, -U)
    (view,) = mem.update({"x": x_own, "y": 0.0, "psi": 0.0, "cog": 0.0, "sog": U}, [tr])
    assert view.range_m > 6 * NM
    assert view.engaged
    assert view.situation is Situation.CROSSING_GIVE_WAY and view.role == "give-way"


def test_sbmpc_port_rule_reads_the_commanded_course_not_the_offset():
    """Crossing from starboard (target 6 km north and 6 km east, heading west at U: TCPA
    753 s, engaged). The first decision fixes the start course (000). When the nominal
    (LOS) course has swung to 320 deg, as it does off the route, a starboard offset of
    15 or 30 deg still commands a course to port of the start course (335, 350 deg):
    Rule 15 (Johansen et al. 2016: no port turn when giving way) is judged on that
    commanded course, so the layer commands no course to port of 000 by more than the
    5 deg manoeuvre threshold, nor a change under 30 deg (Rule 8(b))."""
    layer = SBMPC(NomotoPrediction(K, T, DMAX, WN, TU))
    own = {"x": 0.0, "y": 0.0, "psi": 0.0, "cog": 0.0, "sog": U, "r": 0.0}
    tr = [Track(6000.0, 6000.0, 0.0, -U)]
    first = layer.decide(0.0, own, tr, {"course": 0.0, "speed": U})
    assert layer.diagnostics()["colav_active"] == 1.0
    assert math.degrees(first["course"]) >= 30.0 - 1e-9
    out = layer.decide(5.0, own, tr, {"course": math.radians(-40.0), "speed": U})
    turn = math.degrees(out["course"])
    assert turn >= 30.0 - 1e-9 or abs(turn) <= 5.0, turn
    assert math.degrees(layer.last[0]) >= 45.0 - 1e-9


def _three_tracks() -> list[Track]:
    """Head-on, crossing from starboard, and a slower ship ahead (the bench's decision)."""
    return [Track(9000.0, 300.0, -U, 0.0, "head-on"),
            Track(5000.0, 5000.0, 0.0, -U, "starboard"),
            Track(3000.0, 100.0, 0.4 * U, 0.0, "overtaken")]


def test_prediction_velocity_direction_in_single_precision_is_bounded():
    """The velocity direction is evaluated in float32: against float64 cos and sin of the
    predicted course (the reference), the direction is within 3e-7 rad (float32 rounding
    of an angle below 8 rad, half an ulp 2.4e-7, plus the function's ulp) and every
    position within 3e-7 times the distance run (the trapezoid of a velocity error of at
    most 3e-7 of the speed), on turns to both sides, a slowed ship and a turning start."""
    pred = NomotoPrediction(K, T, speed_time_constant=TU, turn_speed_loss=0.8, length=320.0,
                            delay=18.0)
    off = np.radians(np.arange(-90.0, 91.0, 15.0))
    fac = np.array([0.0, 0.5, 1.0])
    for own in ({"x": 100.0, "y": -50.0, "cog": 3.0, "sog": U, "r": 0.0},
                {"x": 0.0, "y": 0.0, "cog": -2.9, "sog": 0.6 * U, "r": -0.004}):
        p = pred.predict(own, own["cog"], U, off, fac, 10.0, 90)
        vn = p.speed * np.cos(p.course)
        ve = p.speed * np.sin(p.course)
        ang = np.arctan2(p.ve * vn - p.vn * ve, p.vn * vn + p.ve * ve)
        assert np.max(np.abs(ang)) <= 3e-7
        run = np.concatenate([np.zeros(p.speed.shape[:-1] + (1,)), np.cumsum(
            5.0 * (p.speed[..., 1:] + p.speed[..., :-1]), axis=-1)], axis=-1)
        x = own["x"] + np.concatenate([np.zeros(vn.shape[:-1] + (1,)), np.cumsum(
            5.0 * (vn[..., 1:] + vn[..., :-1]), axis=-1)], axis=-1)
        y = own["y"] + np.concatenate([np.zeros(ve.shape[:-1] + (1,)), np.cumsum(
            5.0 * (ve[..., 1:] + ve[..., :-1]), axis=-1)], axis=-1)
        err = np.hypot(p.x - x, p.y - y)
        assert np.all(err <= 3e-7 * run + 1e-9), float(np.max(err - 3e-7 * run))


def _reference_costs(layer: SBMPC, pred, engaged, held, speed_nom, course_nom):
    """The cost of the module docstring written out directly on the full arrays
    (behaviour x target x time, no buffers, CPA by take_along_axis): the reference."""
    w, t = layer.weights, layer._t
    ref = layer._course_ref
    turn = (course_nom + layer.offsets - ref + math.pi) % (2 * math.pi) - math.pi
    tol = layer.manoeuvre_tolerance
    port = (turn < -tol)[:, None]
    small = ((np.abs(turn) > tol) & (np.abs(turn) < layer.apparent_turn - 1e-9))[:, None]
    tx = np.array([[v.x, v.y, v.vn, v.ve, v.sigma_pos, v.sigma_vel] for v in engaged])
    px = tx[:, 0:1] + tx[:, 2:3] * t
    py = tx[:, 1:2] + tx[:, 3:4] * t
    d_plan = (1 + layer.margin) * layer.safety_distance + layer.n_sigma * np.sqrt(
        tx[:, 4:5] ** 2 + (tx[:, 5:6] * t) ** 2)
    dx = px - pred.x[:, :, None, :]
    dy = py - pred.y[:, :, None, :]
    d = np.maximum(np.hypot(dx, dy), 1.0)
    risk = np.maximum(d_plan / d - 1.0, 0.0) * layer._tw
    u_ref = max(speed_nom, 0.5)
    rvn = pred.vn[:, :, None, :] - tx[:, 2:3]    # the predicted own velocity (its direction
    rve = pred.ve[:, :, None, :] - tx[:, 3:4]    # bounded against float64 in the test above)
    C = 0.5 + 0.5 * (rvn ** 2 + rve ** 2) / (2 * u_ref) ** 2
    coll = w["k_coll"] * np.max(C * risk, axis=-1)
    k = np.argmin(d, axis=-1)[..., None]
    dmin = np.take_along_axis(d, k, -1)[..., 0]
    rx = np.take_along_axis(dx, k, -1)[..., 0]
    ry = np.take_along_axis(dy, k, -1)[..., 0]
    chi = np.take_along_axis(np.broadcast_to(pred.course[:, :, None, :], d.shape), k, -1)[..., 0]
    mu = layer._colreg(engaged, rx, ry, chi, dmin, port, small)
    cost = np.max(coll + w["kappa"] * mu, axis=-1)
    if held:
        cost = cost + w["kappa_so"] * layer._stand_on
    off_l, fac_l = layer.last
    cost = cost + layer._deviation + w["k_dchi"] * np.abs(layer.offsets[:, None] - off_l) \
        / (math.pi / 2) + w["k_dP"] * np.abs(layer.factors[None, :] - fac_l)
    return cost, np.min(dmin, axis=-1)


def test_sbmpc_costs_equal_the_cost_written_out():
    """The buffered cost (kept across decisions, CPA by flat gathers, the prediction's own
    velocity) equals the docstring's cost on the full arrays (the reference above) within
    1e-9 and the least predicted distance within 1e-6 m: three targets, then one (the
    buffers change shape), then three again, at two own states."""
    pred = NomotoPrediction(K, T, speed_time_constant=TU, turn_speed_loss=0.8, length=320.0)
    layer = SBMPC(pred)
    tracks = _three_tracks()
    for own, tr in (({"x": 0.0, "y": 0.0, "cog": 0.0, "sog": U, "r": 0.0}, tracks),
                    ({"x": 0.0, "y": 0.0, "cog": 0.0, "sog": U, "r": 0.0}, tracks[:1]),
                    ({"x": 800.0, "y": 150.0, "cog": 0.2, "sog": 0.9 * U, "r": 0.002}, tracks)):
        views = layer.memory.update(own, tr)
        engaged = [v for v in views if v.engaged]
        held = [v for v in views if v.held]
        assert engaged
        layer._course_ref = 0.0
        p = pred.predict(own, 0.0, U, layer.offsets, layer.factors, layer.dt, layer.n)
        cost, dmin = layer.costs(p, engaged, held, U, 0.0)
        ref_cost, ref_dmin = _reference_costs(layer, p, engaged, held, U, 0.0)
        assert np.max(np.abs(cost - ref_cost)) <= 1e-9
        assert np.max(np.abs(dmin - ref_dmin)) <= 1e-6
        assert np.argmin(cost) == np.argmin(ref_cost)
