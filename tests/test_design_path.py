"""The design path from a plant to a heading autopilot: Nomoto with a kink policy, one
pole placement, gains given directly, and the linear analysis of the controller as
implemented against the nonlinear closed loop.

References: Fossen (2021), Handbook of Marine Craft Hydrodynamics and Motion Control,
2nd ed., Sec. 7.2 (Nomoto models) and Sec. 15.3 (PID pole placement on the Nomoto
model); Yasukawa & Yoshimura (2015), J. Mar. Sci. Technol. 20:37-52 (the MMG model of
KVLCC2, whose flow-straightening coefficient gamma_R differs for the two signs of the
rudder's inflow angle: the kink at the straight run).
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from controllers.autopilot import HeadingAutopilot
from controllers.heading_pid import HeadingPID
from controllers.pid import PIDGains, pole_placement
from plants.errors import InputError
from plants.registry import load_ship
from workbench.design.analysis import (
    closed_loop,
    controller_model,
    heading_closed_loop,
    heading_loop,
    heading_step_prediction,
    loop_transfer,
    step_peak,
)
from workbench.design.linearize import dynamic_states, linearize, linearize_report, straight_run
from workbench.design.nomoto import nomoto
from workbench.sim.engine import build, run
from workbench.sim.scenario import Scenario, validate_scenario


@pytest.fixture(scope="module")
def kvlcc2():
    return load_ship("kvlcc2")


@pytest.fixture(scope="module")
def esso():
    return load_ship("esso-osaka-3m")


def _scenario(ship: str, controller: dict, duration: float, tick: float,
              heading: list | float = 0.0) -> Scenario:
    raw = {"scenario": {"name": "t", "duration": duration, "tick": tick, "seed": 1},
           "ship": {"name": ship}, "observer": {"type": "truth"},
           "controller": {"rate_hz": 10.0, **controller},
           "reference": {"heading": heading}, "metrics": {"sets": ["basic"]}}
    data = validate_scenario(raw, "test")
    return Scenario("t", data["ship"]["_family"], "", data)


# ----------------------------------------------------------------------------- Nomoto


def test_kvlcc2_nomoto_depends_on_the_side_of_the_kink(kvlcc2):
    """The two disagreeing extractions are the two sides of the kink: the AD value at
    v = r = 0 (the starboard side, gamma_R+ = 0.640) is course stable, K = +0.447 1/s,
    T = +1972 s; the mean of the sides (the ``workbench linearize`` figures) is course
    unstable, K = -0.220 1/s, T = -991 s. Every result reports its policy."""
    op = straight_run(kvlcc2)
    avg = nomoto(kvlcc2, op)
    stb = nomoto(kvlcc2, op, kink="starboard")
    ex = nomoto(kvlcc2, op, kink="exact")
    port = nomoto(kvlcc2, op, kink="port")
    assert (avg.K, avg.T) == pytest.approx((-0.2200, -991.1), rel=1e-3)
    assert (stb.K, stb.T) == pytest.approx((0.4466, 1972.4), rel=1e-3)
    # the same side; the one-sided value is taken 1e-7 (relative) off the point
    assert (ex.K, ex.T) == pytest.approx((stb.K, stb.T), rel=1e-5)
    assert port.K < 0 and port.T < 0
    assert [n.kink for n in (avg, stb, ex, port)] == ["average", "starboard", "exact", "port"]
    assert all(n.kink_found for n in (avg, stb, ex, port))
    assert linearize_report(kvlcc2)["nomoto"] == avg.as_dict()  # CLI figures unchanged


@pytest.mark.parametrize("ship", ["kvlcc2", "esso-osaka-3m"])
def test_one_sided_jacobians_are_the_sides_a_rudder_moves_to(ship):
    """Invariants: the average is the mean of the starboard and port Jacobians, and
    each one-sided Jacobian is the one-sided difference quotient of the RHS along the
    side it names (d = B[:, delta], the direction a starboard rudder starts)."""
    p = load_ship(ship)
    op = straight_run(p)
    dyn = dynamic_states(p)
    lin = {k: np.asarray(linearize(p, op, states=dyn, inputs=["delta"], kinks=k).A)
           for k in ("average", "starboard", "port")}
    scale = np.max(np.abs(lin["port"]))
    # equal up to the O(1e-7) offsets at which the one-sided Jacobians are taken
    np.testing.assert_allclose(lin["average"], 0.5 * (lin["starboard"] + lin["port"]),
                               rtol=1e-5, atol=1e-7 * scale)
    assert np.max(np.abs(lin["starboard"] - lin["port"])) > 1e-2 * scale
    idx = [p.state_index(n) for n in dyn]
    B = np.asarray(linearize(p, op, kinks="exact").B)[:, p.input_index("delta")]
    d = np.zeros(p.nx)
    d[idx] = B[idx] / np.max(np.abs(B[idx]))
    d[p.state_index("r")] *= 1.0 / p.length  # comparable magnitudes of v and r L
    eps = 1e-7 * p.service_speed
    f0 = p.rhs(op.x, op.u, op.w)[idx]
    # the sway and yaw rows (the surge row does not enter the yaw-rate response at a
    # straight run; the low-speed model's regularised surge terms curve within 1e-3 m/s)
    vr = [dyn.index("v"), dyn.index("r")]
    for side, sgn in (("starboard", 1.0), ("port", -1.0)):
        fd = (p.rhs(op.x + sgn * eps * d, op.u, op.w)[idx] - f0) / eps
        np.testing.assert_allclose(sgn * fd[vr], (lin[side] @ d[idx])[vr], rtol=1e-4,
                                   atol=1e-9 * np.max(np.abs(fd)))


def test_smooth_plant_gives_one_answer_and_frequency_fit_matches_the_response():
    """cargo-nomoto2 has no kink: every policy returns its own parameters (Fossen 2011
    Table 7.3, K' = 3.86); the first-order fit at omega has |G1(j w)| and arg G1(j w)
    equal to those of the second-order model there."""
    p = load_ship("cargo-nomoto2")
    noms = [nomoto(p, kink=k) for k in ("average", "starboard", "port", "exact")]
    assert all(not n.kink_found for n in noms)
    assert all(n.as_dict() == noms[0].as_dict() for n in noms)
    assert noms[0].K_prime == pytest.approx(3.86, rel=1e-9)
    w = 0.05
    K1, T1 = noms[0].first_order(w)
    g2 = complex(noms[0].transfer_function(2)(1j * w))
    assert K1 / (1 + 1j * w * T1) == pytest.approx(g2, rel=1e-9)
    assert noms[0].first_order() == (noms[0].K, noms[0].T)


def test_nomoto_rejects_bad_policy_and_plants_without_rudder():
    with pytest.raises(InputError, match=r"kink = 'left': expected one of average, starboard"):
        nomoto(load_ship("cargo-nomoto1"), kink="left")
    with pytest.raises(InputError, match=r"has no rudder input 'delta'"):
        nomoto(load_ship("supply-dp"))


# ----------------------------------------------------------------------------- pole placement


@pytest.mark.parametrize("K, T", [(0.1, 20.0), (0.1846, 107.68), (-0.0192, -154.26),
                                  (-0.2200, -991.06)])
@pytest.mark.parametrize("exact", [False, True])
def test_closed_loop_poles_are_the_designed_ones_for_either_sign(K, T, exact):
    """First-order Nomoto K/(s (T s + 1)) with delta = -(Kp e + Kd r + Ki int e):
    T s^3 + (1 + K Kd) s^2 + K Kp s + K Ki = 0 has the roots of
    (s^2 + 2 zeta wn s + wn^2)(s + wn/10) when exact, and of the PD pair with Fossen's
    Ki = wn Kp/10 for Ki = 0 (analytic, Fossen 2021 Sec. 15.3), course-unstable
    (K, T < 0) ships included; the as-implemented closed loop has the same poles."""
    wn, z = 0.05, 0.8
    g = pole_placement(K, T, wn, z, exact=exact)
    assert g.Kp > 0 and g.Kd > 0 and g.Ki > 0
    want_pd = np.roots([1.0, 2 * z * wn, wn**2])
    if exact:
        want = np.sort_complex(np.concatenate([want_pd, [-wn / 10]]))
        got = np.sort_complex(np.roots([T, 1 + K * g.Kd, K * g.Kp, K * g.Ki]))
        np.testing.assert_allclose(got, want, rtol=1e-9)
        G = control.tf([K], [T, 1.0])
        cl = heading_closed_loop(G, HeadingAutopilot(gains=g, feedforward=False).structure)
        np.testing.assert_allclose(np.sort_complex(cl.poles()), want, rtol=1e-6, atol=1e-12)
    else:
        got = np.sort_complex(np.roots([T, 1 + K * g.Kd, K * g.Kp]))
        np.testing.assert_allclose(got, np.sort_complex(want_pd), rtol=1e-9)
        assert g.Ki == pytest.approx(wn * g.Kp / 10, rel=1e-12)


def test_kvlcc2_linearisation_is_accepted_by_every_heading_controller(kvlcc2):
    """The library's own (kink-averaged) Nomoto model of KVLCC2, K = -0.22 1/s, once
    rejected ("K = -0.22: expected a finite number > 0"), now tunes both heading
    controllers, in code and from a scenario table, and the LOS course autopilot; the
    full linear loop is stable."""
    nom = nomoto(kvlcc2)
    g = pole_placement(nom.K, nom.T, 0.025, 1.0)
    pid = HeadingPID.from_gains(g, kvlcc2.rudder_limit)
    ap = HeadingAutopilot(nom.K, nom.T, wn=0.025)
    assert pid.gains == g and ap.gains.Kp == pytest.approx(g.Kp)
    G = linearize(kvlcc2, straight_run(kvlcc2), states=dynamic_states(kvlcc2),
                  inputs=["delta"], outputs=["r"])
    for ctl in (pid, ap):
        assert np.all(np.real(heading_closed_loop(G, ctl.structure).poles()) < 0)
    for kind in ("heading-pid", "heading-autopilot", "los"):
        sc = _scenario("kvlcc2", {"type": kind, "wn": 0.025,
                                  "nomoto_fit": "low-frequency"}, 1.0, 0.1)
        if kind == "los":
            sc = sc.with_overrides({"reference.waypoints": [[0.0, 0.0], [5000.0, 0.0]]})
        c = build(sc).controller
        c = c.autopilot if kind == "los" else c  # the LOS course autopilot
        assert c.gains.K == pytest.approx(nom.K) and c.gains.T == pytest.approx(nom.T)
        assert "kink 'average'" in c.gains.source and "low-frequency" in c.gains.source


def test_gains_given_directly_in_code_and_in_the_scenario():
    """Kp, Kd, Ki instead of a Nomoto model: the law uses exactly them."""
    g = PIDGains.given(2.0, 30.0, 0.02)
    ap = HeadingAutopilot(gains=g, feedforward=False, reference_wn=None, h=0.1)
    out = ap.step(0.0, {"psi": 0.1, "r": 0.002}, {"psi_d": 0.0})["delta"]
    assert out == pytest.approx(-(2.0 * 0.1 + 30.0 * 0.002), rel=1e-12)
    pid = HeadingPID(2.0, 30.0, 0.02, math.radians(35))
    assert pid.step(0.0, {"psi": 0.1, "r": 0.002}, {"psi_d": 0.0})["delta"] == pytest.approx(out)
    los_wp = {"waypoints": [[0.0, 0.0], [5000.0, 0.0]]}
    for kind in ("heading-pid", "heading-autopilot", "los"):
        sc = _scenario("cargo-nomoto2", {"type": kind, "Kp": 2.0, "Kd": 30.0, "Ki": 0.02},
                       1.0, 0.1)
        if kind == "los":
            sc = sc.with_overrides({"reference.waypoints": los_wp["waypoints"]})
        c = build(sc).controller
        gains = c.autopilot.gains if kind == "los" else c.gains
        assert (gains.Kp, gains.Kd, gains.Ki, gains.source) == (2.0, 30.0, 0.02, "given")


@pytest.mark.parametrize(
    ("section", "match"),
    [
        ({"Kp": 0.0, "Kd": 1.0, "Ki": 0.0}, r"Kp = 0\.0: expected a finite number > 0"),
        ({"Kp": 1.0, "Kd": -1.0, "Ki": 0.0}, r"Kd = -1\.0 s: expected a finite number >= 0"),
        ({"Kp": 1.0, "Kd": 1.0, "Ki": math.nan}, r"Ki = nan: expected a finite number"),
        ({"Kp": 1.0, "Kd": 1.0}, r"gains Kp, Kd given without Ki"),
        ({"Kp": 1.0, "Kd": 1.0, "Ki": 0.0, "zeta": 0.9}, r"zeta has no effect with Kp, Kd"),
        ({"K": 0.1}, r"K given without T"),
        ({"K": 0.1, "T": 20.0, "nomoto_kink": "port"}, r"nomoto_kink has no effect with K"),
        ({"nomoto_kink": "left"}, r"nomoto_kink = 'left': expected one of average"),
        ({"nomoto_fit": "best"}, r"nomoto_fit = 'best': expected one of wn, low-frequency"),
        ({"Kp": 1.0, "Kd": 1.0, "Ki": 0.0, "feedforward": True},
         r"feedforward = True needs the Nomoto K and T"),
    ],
)
def test_bad_gains_in_the_scenario_are_clear_errors(section, match):
    with pytest.raises(InputError, match=match):
        build(_scenario("cargo-nomoto2", {"type": "heading-autopilot", **section}, 1.0, 0.1))


# ----------------------------------------------------------------------------- as implemented


def _feed(ctl, model, n=400, seed=0):
    """Drive a controller and its discrete model with the same (psi_ref, psi, r), from rest
    (the controller starts its reference model and filters at the first sample's values)."""
    rng = np.random.default_rng(seed)
    w = np.cumsum(rng.normal(0.0, 1e-3, (n, 3)), axis=0)
    w[0] = 0.0
    h = ctl.structure.sample_time
    got = [ctl.step(k * h, {"psi": w[k, 1], "r": w[k, 2]}, {"psi_d": w[k, 0]})["delta"]
           for k in range(n)]
    sim = control.forced_response(model, np.arange(n) * h, w.T)
    return np.asarray(got), np.asarray(sim.outputs).ravel()


@pytest.mark.parametrize("kind", ["autopilot", "pid"])
def test_discrete_controller_model_is_the_controller(kind):
    """The discrete controller_model reproduces the controller's own output sample by
    sample (reference model, feed-forward, command filter; or the measurement filter of
    heading-pid), to rounding, while the rudder is not saturated."""
    g = pole_placement(0.1, 20.0, 0.1, 0.9)
    if kind == "autopilot":
        ctl = HeadingAutopilot(gains=g, reference_wn=0.08, command_filter_T=2.0, h=0.2,
                               delta_max=10.0)
    else:
        ctl = HeadingPID.from_gains(g, 10.0, Tf=3.0, h=0.2)
    got, model = _feed(ctl, controller_model(ctl.structure, discrete=True))
    np.testing.assert_allclose(got, model, rtol=1e-9, atol=1e-12)


def test_loop_at_the_rudder_is_the_textbook_loop_without_filters():
    """Derivative on the measured rate changes the set-point path only: the loop broken at
    the rudder equals C(s) G(s)/s of the error-derivative form (same return difference)."""
    G = control.tf([0.05], [35.0, 1.0])
    g = pole_placement(0.05, 35.0, 0.06, 1.0)
    L1 = heading_loop(G, HeadingAutopilot(gains=g, reference_wn=0.06).structure)
    L2 = loop_transfer(G, g)
    for w in (0.005, 0.06, 0.5):
        assert complex(L1(1j * w)) == pytest.approx(complex(L2(1j * w)), rel=1e-9)


#: The agreement this design path promises: before the rudder saturates, the linear
#: prediction of a 10 deg heading change and the nonlinear closed loop agree in peak time
#: and overshoot within 10 %.
TOLERANCE = 0.10


@pytest.mark.parametrize(("ship", "wn", "tick", "duration"),
                         [("kvlcc2", 0.025, 0.1, 700.0), ("esso-osaka-3m", 0.1, 0.05, 180.0)])
def test_linear_prediction_matches_the_nonlinear_closed_loop(ship, wn, tick, duration):
    """10 deg starboard heading change with heading-autopilot (reference model at wn,
    no feed-forward, designed on the low-frequency kink-averaged Nomoto model: KVLCC2
    course unstable, K, T < 0; Esso Osaka 3 m course stable), truth feedback, the ship's
    own steering gear. The rudder stays within its angle and rate limits (checked), so
    the linear model must hold: peak time and overshoot of the nonlinear run (engine,
    full MMG plant) and of the linear prediction (starboard-side linearisation,
    controller as implemented, continuous and sampled) agree within 10 %.

    The check can fail: the textbook loop with the derivative on the error (unity
    feedback) misses both figures by far more, and the port-side linearisation of
    KVLCC2 misses the overshoot by more than 10 %.
    """
    step = math.radians(10.0)
    sc = _scenario(ship, {"type": "heading-autopilot", "wn": wn, "feedforward": False,
                          "nomoto_fit": "low-frequency"}, duration, tick,
                   [[0.0, 0.0], [1.0, 10.0]])
    res = run(sc)
    assert res.status == "ok", res.message
    ctl = build(sc).controller
    plant = load_ship(ship)
    k0 = round(1.0 / tick)
    t = res.log.time[k0:] - 1.0
    nl = step_peak(t, res.log.state("psi")[k0:], step)
    act = res.log.series("act.delta")
    assert np.max(np.abs(act)) < 0.5 * plant.rudder_limit
    assert np.max(np.abs(np.diff(act))) / tick < 0.95 * plant.rudder_rate
    assert 0.01 < nl["overshoot_fraction"] < 0.2 and nl["peak_time"] < t[-1] - 10 * tick

    def err(pred):
        lp = step_peak(t, pred, step)
        return (abs(lp["peak_time"] / nl["peak_time"] - 1),
                abs(lp["overshoot"] / nl["overshoot"] - 1))

    for discrete in (False, True):
        pr = heading_step_prediction(plant, ctl.structure, step, t, discrete=discrete)
        assert pr["kink"] == "starboard" and pr["within_limits"]
        e_tp, e_os = err(pr["psi"])
        assert e_tp < TOLERANCE and e_os < TOLERANCE, (discrete, e_tp, e_os)
    G = linearize(plant, straight_run(plant), states=dynamic_states(plant), inputs=["delta"],
                  outputs=["r"], kinks="starboard")
    _, y = control.step_response(closed_loop(loop_transfer(G, ctl.gains)), t)
    e_tp, e_os = err(step * np.asarray(y).ravel())
    assert e_tp > 3 * TOLERANCE and e_os > 3 * TOLERANCE
    if ship == "kvlcc2":
        port = heading_step_prediction(plant, ctl.structure, step, t, kink="port")
        assert err(port["psi"])[1] > TOLERANCE
