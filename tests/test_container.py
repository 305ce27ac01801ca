"""The 4-DOF container ship against an independent transcription of MSS ``container.m``.

The reference below is a plain numpy transcription, line by line, of
``VESSELS/container.m`` of the Marine Systems Simulator (cybergalactic/MSS,
commit 03a0385f3b0e82ce767639dcd61499ea69473919; Son & Nomoto 1982): its own
state order [u v r x y psi p phi delta n(rpm)], its own constants written out,
its own branches. It lives only here, as the test oracle of
:mod:`plants.container` (which is written from the equations in CasADi).
The one setting the workbench changes is the rudder limit (35 deg instead of
the source's 10 deg, see ``container.toml`` [assumptions]): the reference takes
it as an argument, default the source's 10 deg.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from plants.container import Container4DOF
from plants.errors import InputError
from plants.registry import load_ship
from workbench.design.maneuvers import turning_circle

# plant order x y psi u v r p phi delta_a n_a  <->  MSS order u v r x y psi p phi delta n
_TO_MSS = [3, 4, 5, 0, 1, 2, 6, 7, 8, 9]


def mss_container(x: np.ndarray, ui: np.ndarray, delta_max: float = 10.0) -> np.ndarray:
    """MSS container.m, transcribed: xdot of x = [u v r x y psi p phi delta n(rpm)]."""
    L = 175
    U = math.sqrt(x[0] ** 2 + x[1] ** 2)
    assert U > 0 and x[9] > 0
    Ddelta_max = 5
    n_max = 160
    delta_c = ui[0]
    n_c = ui[1] / 60 * L / U
    u = x[0] / U
    v = x[1] / U
    p = x[6] * L / U
    r = x[2] * L / U
    phi = x[7]
    psi = x[5]
    delta = x[8]
    n = x[9] / 60 * L / U
    m = 0.00792
    mx = 0.000238
    my = 0.007049
    Ix = 0.0000176
    alphay = 0.05
    lx = 0.0313
    ly = 0.0313
    Iz = 0.000456
    Jx = 0.0000034
    Jz = 0.000419
    g = 9.81
    nabla = 21222
    AR = 33.0376
    Delta = 1.8219
    D = 6.533
    GM = 0.3 / L
    rho = 1025
    t = 0.175
    W = rho * g * nabla / (rho * L**2 * U**2 / 2)
    Xuu, Xvr, Xrr, Xphiphi, Xvv = -0.0004226, -0.00311, 0.00020, -0.00020, -0.00386
    Kv, Kr, Kp, Kphi = 0.0003026, -0.000063, -0.0000075, -0.000021
    Kvvv, Krrr, Kvvr, Kvrr = 0.002843, -0.0000462, -0.000588, 0.0010565
    Kvvphi, Kvphiphi, Krrphi, Krphiphi = -0.0012012, -0.0000793, -0.000243, 0.00003569
    Yv, Yr, Yp, Yphi = -0.0116, 0.00242, 0, -0.000063
    Yvvv, Yrrr, Yvvr, Yvrr = -0.109, 0.00177, 0.0214, -0.0405
    Yvvphi, Yvphiphi, Yrrphi, Yrphiphi = 0.04605, 0.00304, 0.009325, -0.001368
    Nv, Nr, Np, Nphi = -0.0038545, -0.00222, 0.000213, -0.0001424
    Nvvv, Nrrr, Nvvr, Nvrr = 0.001492, -0.00229, -0.0424, 0.00156
    Nvvphi, Nvphiphi, Nrrphi, Nrphiphi = -0.019058, -0.0053766, -0.0038592, 0.0024195
    kk, epsilon, xR = 0.631, 0.921, -0.5
    wp, tau, xp = 0.184, 1.09, -0.526
    cpv, cpr, ga = 0.0, 0.0, 0.088
    cRr, cRrrr, cRrrv = -0.156, -0.275, 1.96
    cRX, aH, zR = 0.71, 0.237, 0.033
    xH = -0.48
    m11 = m + mx
    m22 = m + my
    m32 = -my * ly
    m42 = my * alphay
    m33 = Ix + Jx
    m44 = Iz + Jz
    if abs(delta_c) >= delta_max * math.pi / 180:
        delta_c = np.sign(delta_c) * delta_max * math.pi / 180
    delta_dot = delta_c - delta
    if abs(delta_dot) >= Ddelta_max * math.pi / 180:
        delta_dot = np.sign(delta_dot) * Ddelta_max * math.pi / 180
    n_c = n_c * U / L
    n = n * U / L
    if abs(n_c) >= n_max / 60:
        n_c = np.sign(n_c) * n_max / 60
    Tm = 5.65 / n if n > 0.3 else 18.83
    n_dot = 1 / Tm * (n_c - n) * 60
    vR = ga * v + cRr * r + cRrrr * r**3 + cRrrv * r**2 * v
    uP = u * ((1 - wp) + tau * ((v + xp * r) ** 2 + cpv * v + cpr * r))
    J = uP * U / (n * D)
    KT = 0.527 - 0.455 * J
    uR = uP * epsilon * math.sqrt(1 + 8 * kk * KT / (math.pi * J**2))
    alphaR = delta + math.atan(vR / uR)
    FN = -((6.13 * Delta) / (Delta + 2.25)) * (AR / L**2) * (uR**2 + vR**2) * math.sin(alphaR)
    T = 2 * rho * D**4 / (U**2 * L**2 * rho) * KT * n * abs(n)
    X = (Xuu * u**2 + (1 - t) * T + Xvr * v * r + Xvv * v**2 + Xrr * r**2
         + Xphiphi * phi**2 + cRX * FN * math.sin(delta) + (m + my) * v * r)
    Y = (Yv * v + Yr * r + Yp * p + Yphi * phi + Yvvv * v**3 + Yrrr * r**3 + Yvvr * v**2 * r
         + Yvrr * v * r**2 + Yvvphi * v**2 * phi + Yvphiphi * v * phi**2
         + Yrrphi * r**2 * phi + Yrphiphi * r * phi**2 + (1 + aH) * FN * math.cos(delta)
         - (m + mx) * u * r)
    K = (Kv * v + Kr * r + Kp * p + Kphi * phi + Kvvv * v**3 + Krrr * r**3 + Kvvr * v**2 * r
         + Kvrr * v * r**2 + Kvvphi * v**2 * phi + Kvphiphi * v * phi**2
         + Krrphi * r**2 * phi + Krphiphi * r * phi**2
         - (1 + aH) * zR * FN * math.cos(delta) + mx * lx * u * r - W * GM * phi)
    N = (Nv * v + Nr * r + Np * p + Nphi * phi + Nvvv * v**3 + Nrrr * r**3 + Nvvr * v**2 * r
         + Nvrr * v * r**2 + Nvvphi * v**2 * phi + Nvphiphi * v * phi**2
         + Nrrphi * r**2 * phi + Nrphiphi * r * phi**2 + (xR + aH * xH) * FN * math.cos(delta))
    detM = m22 * m33 * m44 - m32**2 * m44 - m42**2 * m33
    return np.array([
        X * (U**2 / L) / m11,
        -((-m33 * m44 * Y + m32 * m44 * K + m42 * m33 * N) / detM) * (U**2 / L),
        ((-m42 * m33 * Y + m32 * m42 * K + N * m22 * m33 - N * m32**2) / detM) * (U**2 / L**2),
        (math.cos(psi) * u - math.sin(psi) * math.cos(phi) * v) * U,
        (math.sin(psi) * u + math.cos(psi) * math.cos(phi) * v) * U,
        math.cos(phi) * r * (U / L),
        ((-m32 * m44 * Y + K * m22 * m44 - K * m42**2 + m32 * m42 * N) / detM) * (U**2 / L**2),
        p * (U / L),
        delta_dot,
        n_dot,
    ])


def mss_rhs_in_plant_order(x: np.ndarray, u: np.ndarray, delta_max: float = 10.0) -> np.ndarray:
    """The reference in the plant's order and units (shaft in rps, rudder rad)."""
    xm = np.asarray(x, float)[_TO_MSS].copy()
    xm[9] *= 60.0
    d = mss_container(xm, np.array([u[0], u[1] * 60.0]), delta_max)
    d[9] /= 60.0
    out = np.empty(10)
    out[_TO_MSS] = d
    return out


@pytest.fixture(scope="module")
def ship() -> Container4DOF:
    plant = load_ship("container")
    assert isinstance(plant, Container4DOF)
    return plant


def _random_states(rng: np.random.Generator, k: int) -> tuple[np.ndarray, np.ndarray]:
    """States in the model's validity: ahead at 3-10 m/s, drift and turn moderate,
    heel within 15 deg, shaft 20-150 rpm (both sides of the 0.3 rps switch)."""
    X = np.column_stack([
        rng.uniform(-500, 500, k), rng.uniform(-500, 500, k), rng.uniform(-math.pi, math.pi, k),
        rng.uniform(3.0, 10.0, k), rng.uniform(-0.8, 0.8, k), rng.uniform(-0.02, 0.02, k),
        rng.uniform(-0.02, 0.02, k), rng.uniform(-0.26, 0.26, k),
        rng.uniform(-0.17, 0.17, k), rng.uniform(0.2, 2.5, k),
    ])
    U = np.column_stack([rng.uniform(-0.3, 0.3, k), rng.uniform(0.2, 3.0, k)])
    return X, U


def test_rhs_matches_the_mss_transcription_at_random_states(ship: Container4DOF) -> None:
    """Reference: the transcription of container.m; 40 random states, rtol 1e-10.

    Commanded rudder and shaft span both sides of the rate and angle limits and the
    shaft command exceeds n_max at some states; the rudder limit of the ship file
    (35 deg) is passed to the reference."""
    rng = np.random.default_rng(20260101)
    X, U = _random_states(rng, 40)
    dmax = math.degrees(ship.rudder_limit)
    for x, u in zip(X, U, strict=True):
        ref = mss_rhs_in_plant_order(x, u, dmax)
        got = ship.rhs(x, u)
        np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-14 * np.abs(ref).max())


def test_rhs_with_the_source_rudder_limit_saturates_like_mss(ship: Container4DOF) -> None:
    """Reference: container.m with its own 10 deg limit; commands beyond it (20-30 deg)."""
    plant = Container4DOF(ship.params.replace(delta_max=math.radians(10.0)))
    rng = np.random.default_rng(7)
    X, U = _random_states(rng, 20)
    U[:, 0] = rng.choice([-1.0, 1.0], 20) * rng.uniform(0.35, 0.52, 20)
    for x, u in zip(X, U, strict=True):
        np.testing.assert_allclose(plant.rhs(x, u), mss_rhs_in_plant_order(x, u), rtol=1e-10,
                                   atol=1e-16)


def _rk4(f, x0: np.ndarray, U: np.ndarray, h: float) -> np.ndarray:  # type: ignore[no-untyped-def]
    X = np.empty((U.shape[0] + 1, x0.size))
    X[0] = x0
    for k, u in enumerate(U):
        x = X[k]
        k1 = f(x, u)
        k2 = f(x + 0.5 * h * k1, u)
        k3 = f(x + 0.5 * h * k2, u)
        k4 = f(x + h * k3, u)
        X[k + 1] = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return X


def test_turning_circle_20_deg_matches_the_mss_transcription(ship: Container4DOF) -> None:
    """Reference: the same RK4 steps and rudder schedule on the transcription.

    The workbench's turning run (compiled kernel) and RK4 on container.m from the
    same straight run at 8 m/s, 20 deg rudder, agree to 1e-11 of each state's range
    over the whole run (measured: at most 1e-14): the only differences are round-off
    (CasADi's generated C against numpy's order of operations)."""
    res = turning_circle(ship, math.radians(20.0), h=0.5)
    tr = res.trajectory
    dmax = math.degrees(ship.rudder_limit)
    ref = _rk4(lambda x, u: mss_rhs_in_plant_order(x, u, dmax), tr.x[0], tr.u[:-1], 0.5)
    scale = np.maximum(np.abs(ref).max(axis=0), 1e-12)
    err = np.abs(tr.x - ref).max(axis=0) / scale
    assert err.max() < 1e-11, dict(zip(ship.state_names, err, strict=True))
    # the ship heels outward (to port, phi < 0) in a starboard turn
    assert tr.x[-1, ship.state_index("phi")] < 0


def test_straight_run_balances_the_surge_equation(ship: Container4DOF) -> None:
    """Invariant: the straight run is an equilibrium of the reference (all rates zero
    but the position); MSS's example pairs 8 m/s with about 80 rpm."""
    x, u = ship.straight_run(8.0)
    d = mss_rhs_in_plant_order(x, u, 35.0)
    np.testing.assert_allclose(d[2:], 0.0, atol=1e-12)
    assert 70.0 < u[1] * 60.0 < 80.0
    with pytest.raises(InputError, match="speed"):
        ship.straight_run(-1.0)
    with pytest.raises(InputError, match="no shaft speed"):
        ship.straight_run(40.0)


def test_turning_reports_the_heel_of_the_run(ship: Container4DOF) -> None:
    """Invariant: heel_max_deg is the largest |phi| of the run and heel_steady_deg the
    settled roll angle, where the roll equation balances (p and p_dot near zero)."""
    res = turning_circle(ship, math.radians(20.0), h=0.5)
    X = res.trajectory.x
    iphi, ip = ship.state_index("phi"), ship.state_index("p")
    assert res.metrics["heel_max_deg"] == pytest.approx(math.degrees(np.abs(X[:, iphi]).max()))
    assert res.metrics["heel_steady_deg"] == pytest.approx(math.degrees(X[-1, iphi]))
    assert res.metrics["heel_steady_deg"] < -1.0  # outward heel, to port
    assert abs(X[-1, ip]) < 1e-5
    assert abs(ship.rhs(X[-1], res.trajectory.u[-1])[ip]) < 1e-6


def test_linearisation_names_roll_and_nomoto_keeps_the_yaw_gain(ship: Container4DOF) -> None:
    """Invariant: the Nomoto gain K is the static gain r/delta of the linearised
    sway-roll-yaw-steering-gear subsystem (-C A^-1 B over v, r, p, phi, delta_a),
    and the linearisation has a lightly damped roll pair (damping ratio < 0.1)."""
    from workbench.design.nomoto import nomoto
    from workbench.design.trim import linearize

    sub = ["v", "r", "p", "phi", "delta_a"]
    sys = linearize(ship, states=sub, inputs=["delta"], outputs=["r"])
    assert list(sys.state_labels) == sub
    A, B, C = np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C)
    dc = float((-C @ np.linalg.solve(A, B))[0, 0])
    nm = nomoto(ship)
    assert nm.K == pytest.approx(dc, rel=1e-6)
    lam = np.linalg.eigvals(A)
    pair = lam[np.abs(lam.imag) > 0.05]
    assert pair.size == 2
    zeta = -pair[0].real / abs(pair[0])
    assert 0.0 < zeta < 0.1


def test_roll_limited_heading_change_keeps_heel_under_the_is_code_limit() -> None:
    """Target: heel under 10 deg (IMO 2008 IS Code, heel on account of turning) in the
    90 deg heading change of ``container-heading-roll``, on seeds 1-3 (the seeds set
    only the sensor noise), with at least 2 deg margin. Baseline: the same autopilot with
    the ship's full 35 deg rudder heels at least 2 deg more, beyond the limit (the
    measured heels, seeds 101-110: docs/roll.md, from docs/data/roll-figures.json)."""
    import copy

    import workbench as wb
    from workbench.sim.scenario import Scenario, load_scenario

    sc = load_scenario("container-heading-roll")
    full = copy.deepcopy(dict(sc.data))
    full["controller"] = {**full["controller"], "limit": 35.0}
    for seed in (1, 2, 3):
        m = wb.run(sc, seed=seed).metrics
        phi = m["roll_max_deg"]
        assert m["roll_margin_deg"] == pytest.approx(10.0 - phi)
        assert m["roll_margin_deg"] >= 2.0, (seed, phi)
        base = wb.run(Scenario.from_dict(full), seed=seed).metrics["roll_max_deg"]
        assert base - phi >= 2.0, (seed, phi, base)


def test_roll_metrics_read_the_logged_roll_state() -> None:
    """Invariant: roll_max_deg and roll_rms_deg are max |phi| and RMS phi of the log."""
    import workbench as wb

    res = wb.run("container-heading-roll", duration=60.0)
    phi = np.degrees(res.log.state("phi"))
    assert res.metrics["roll_max_deg"] == pytest.approx(np.abs(phi).max(), rel=1e-12)
    assert res.metrics["roll_rms_deg"] == pytest.approx(np.sqrt(np.mean(phi**2)), rel=1e-12)
    assert res.metrics["roll_max_deg"] > 0.5


def test_roll_sensor_reads_roll_with_its_stated_noise() -> None:
    """Invariant: meas.roll.phi / meas.roll.p minus the true phi / p (latency 0) has the
    default white noise, 0.05 deg and 0.05 deg/s std (1501 samples: within 10 %)."""
    import workbench as wb

    res = wb.run("container-heading-roll")
    log = res.log
    for name, state in (("meas.roll.phi", "phi"), ("meas.roll.p", "p")):
        z = np.asarray(log.series(name), dtype=float)
        ok = np.isfinite(z)
        assert ok.sum() == 1501
        err = np.degrees(z[ok] - np.asarray(log.state(state))[ok])
        assert np.std(err) == pytest.approx(0.05, rel=0.1)
        assert abs(np.mean(err)) < 0.01


def test_roll_sensor_needs_a_plant_with_roll() -> None:
    """Bad input: a roll sensor on a 3-DOF ship is refused, naming the sensor."""
    import workbench as wb
    from plants.errors import InputError as PlantInputError

    with pytest.raises(PlantInputError, match="sensors.roll"):
        wb.run("kvlcc2-heading-autopilot", duration=10.0, sensors=[wb.Sensor("roll")])


def test_run_figure_has_a_roll_panel_for_a_plant_with_roll(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Invariant: the histories figure of a 4-DOF run has a roll panel whose true line
    is the logged phi in degrees; a 3-DOF run has none."""
    pytest.importorskip("matplotlib")
    import workbench as wb
    from workbench.plots.run import histories_figure

    res = wb.run("container-heading-roll", duration=20.0)
    fig = histories_figure(res)
    labels = [ax.get_ylabel() for ax in fig.axes]
    ax = fig.axes[labels.index("roll [deg]")]
    np.testing.assert_allclose(ax.lines[0].get_ydata(), np.degrees(res.log.state("phi")))
    res3 = wb.run("kvlcc2-heading-autopilot", duration=10.0)
    assert "roll [deg]" not in [a.get_ylabel() for a in histories_figure(res3).axes]


def test_steady_turn_trim_gives_the_heel_the_turning_circle_settles_at(ship: Container4DOF) -> None:
    """Reference: the simulated turning circle's settled end. The trimmed steady turn
    at 20 deg rudder (all dynamic states free, shaft command held) has the same heel,
    yaw rate and speed to 2e-4 relative (measured 4e-5; the run stops once
    |dr/dt| L/U < 2e-4 |r|)."""
    from workbench.design.linearize import steady_turn

    op = steady_turn(ship, math.radians(20.0))
    res = turning_circle(ship, math.radians(20.0), h=0.5)
    assert math.degrees(op.x[ship.state_index("phi")]) == pytest.approx(
        res.metrics["heel_steady_deg"], rel=2e-4)
    assert math.degrees(op.info["yaw_rate"]) == pytest.approx(
        res.metrics["steady_yaw_rate_deg_s"], rel=2e-4)
    assert op.info["speed"] == pytest.approx(res.metrics["steady_speed_mps"], rel=2e-4)
