"""Observers: GNSS EKF, heading EKF, model EKF/UKF, NIS/NEES consistency.

Truths are analytic tracks (straight line, constant turn) or samples of the
filter's own stochastic model, so a consistent filter must give NEES/NIS
inside the chi-square interval (Bar-Shalom, Li & Kirubarajan 2001, Sec. 5.4).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from observers.consistency import chi2_bounds, consistency, nees, nis
from observers.gnss_ekf import GNSSEKF, joseph_update
from observers.heading_ekf import HeadingEKF
from observers.model_ekf import ModelEKF, ModelUKF, augment_kinematics
from plants.angles import wrap_to_pi
from plants.embedded import EmbeddedModel
from plants.errors import InputError, ShapeError


def _turn(t: np.ndarray | float, U: float, chi0: float, w: float) -> tuple:
    """Constant-speed, constant-course-rate track from the origin (analytic)."""
    th = chi0 + w * t
    return U / w * (np.sin(th) - math.sin(chi0)), U / w * (math.cos(chi0) - np.cos(th)), th


def test_gnss_ekf_recovers_straight_constant_velocity_track() -> None:
    """Noise-free fixes of x = U t cos chi, y = U t sin chi: SOG and COG recovered."""
    U, chi = 4.0, math.radians(-120.0)
    ekf = GNSSEKF(Q=(1e-4, 1e-8), R=(1.0, 1.0), h=0.1, P0=(1, 1, 25, 4, 1e-4))
    ekf.reset({"x": 0.0, "y": 0.0, "sog": 1.0, "cog": 0.0})
    for k in range(1, 1201):
        ekf.predict(0.1, {})
        t = 0.1 * k
        ekf.update("gnss", np.array([U * t * math.cos(chi), U * t * math.sin(chi)]), t)
    e = ekf.estimate()
    assert e["sog"] == pytest.approx(U, abs=1e-3)
    assert wrap_to_pi(e["cog"] - chi) == pytest.approx(0.0, abs=1e-4)
    assert e["course_rate"] == pytest.approx(0.0, abs=1e-5)


def test_gnss_ekf_constant_turn_with_noise_multi_rate() -> None:
    """1 Hz fixes with 2 m noise, 10 Hz prediction: SOG, COG and course rate of a turn."""
    rng = np.random.default_rng(7)
    U, chi0, w = 5.0, 0.7, 0.01
    ekf = GNSSEKF(Q=(1e-3, 1e-6), R=(4.0, 4.0), h=0.1, P0=(10, 10, 25, 1, 1e-3))
    ekf.reset({"x": 0.0, "y": 0.0})
    errs = []
    for k in range(1, 6001):
        ekf.predict(0.1, {})
        if k % 10 == 0:
            t = 0.1 * k
            x, y, th = _turn(t, U, chi0, w)
            ekf.update("gnss", np.array([x, y]) + 2.0 * rng.standard_normal(2), t)
            if t > 200:
                errs.append((ekf.x[2] - U, wrap_to_pi(ekf.x[3] - th), ekf.x[4] - w))
    e = np.array(errs)
    assert np.sqrt(np.mean(e[:, 0] ** 2)) < 0.1          # m/s
    assert np.degrees(np.sqrt(np.mean(e[:, 1] ** 2))) < 2.0  # deg
    assert abs(np.mean(e[:, 2])) < 0.1 * w                # course rate unbiased to 10 %


def test_gnss_ekf_nees_and_nis_within_chi_square_bounds() -> None:
    """Seeded Monte Carlo on the filter's own model: mean NEES (5 dof) and NIS (2 dof)
    of 40 runs inside the 95 % interval."""
    rng = np.random.default_rng(2022)
    h, Q, R = 0.1, np.diag([1e-2, 1e-5]), np.diag([4.0, 4.0])
    P0 = np.diag([4.0, 4.0, 0.25, 0.01, 1e-6])
    n_runs, n_steps = 40, 600
    nees_end, nis_all = [], []
    for _ in range(n_runs):
        truth = np.array([0.0, 0.0, 5.0, 0.3, 0.0])
        ekf = GNSSEKF(Q=Q, R=R, h=h, P0=P0, alpha1=0.0, alpha2=0.0)
        ekf.reset(dict(zip(ekf.state_names, truth + rng.multivariate_normal(np.zeros(5), P0),
                           strict=True)))
        for k in range(n_steps):
            xn, yn, U, chi, w = truth
            wk = rng.multivariate_normal(np.zeros(2), Q)
            truth = np.array([xn + h * U * math.cos(chi), yn + h * U * math.sin(chi),
                              U + h * wk[0], chi + h * w, w + h * wk[1]])
            ekf.predict(h, {})
            if k % 5 == 4:
                ekf.update("gnss", truth[:2] + rng.multivariate_normal(np.zeros(2), R))
        nees_end.append(nees(ekf.x - truth, ekf.P, angle_indices=[3]))
        nis_all.extend(ekf.nis_log[-20:])
    rep = consistency(nees_end, 5)
    assert rep["inside"], rep
    lo, hi = chi2_bounds(2, len(nis_all))
    assert lo <= np.mean(nis_all) <= hi


def test_joseph_form_equals_standard_form_for_optimal_gain() -> None:
    """For the Kalman gain, Joseph (I-KH)P(I-KH)^T + KRK^T equals (I-KH)P."""
    rng = np.random.default_rng(3)
    A = rng.standard_normal((5, 5))
    P = A @ A.T + np.eye(5)
    H = rng.standard_normal((2, 5))
    R = np.diag([0.5, 2.0])
    nu = rng.standard_normal(2)
    x1, P1, v = joseph_update(np.zeros(5), P, nu, H, R)
    S = H @ P @ H.T + R
    K = P @ H.T @ np.linalg.inv(S)
    assert np.allclose(P1, (np.eye(5) - K @ H) @ P, atol=1e-10)
    assert np.allclose(x1, K @ nu)
    assert v == pytest.approx(float(nu @ np.linalg.solve(S, nu)))


def test_heading_ekf_estimates_gyro_bias() -> None:
    """Nomoto ship under a rudder sine, gyro bias 0.1 deg/s: bias and heading recovered."""
    rng = np.random.default_rng(11)
    K, T, h = 0.1, 20.0, 0.1
    b = math.radians(0.1)
    sp, sr = math.radians(0.5), math.radians(0.05)
    f = HeadingEKF(K=K, T=T, q_r=1e-8, q_b=1e-12, R_heading=sp**2, R_rot=sr**2,
                   P0=(0.01, 1e-4, 1e-4))
    f.reset({"psi": 0.0})
    psi, r = 0.0, 0.0
    for k in range(6000):
        d = math.radians(10.0) * math.sin(2 * math.pi * k * h / 300.0)
        f.predict(h, {"delta": d})
        rn = K * d + (r - K * d) * math.exp(-h / T)
        psi += (r + rn) / 2 * h   # trapezoid is exact enough at h = 0.1 s
        r = rn
        f.update("heading", np.array([wrap_to_pi(psi + sp * rng.standard_normal())]))
        f.update("rot", np.array([r + b + sr * rng.standard_normal()]))
    e = f.estimate()
    assert e["gyro_bias"] == pytest.approx(b, abs=0.05 * b)
    assert wrap_to_pi(e["psi"] - psi) == pytest.approx(0.0, abs=math.radians(0.2))
    assert consistency(f.nis_log["heading"][1000:], 1)["mean"] < 1.5


def test_heading_residual_is_wrapped() -> None:
    """At psi = 179 deg a fix of -179 deg moves the estimate towards 180, not through 0."""
    f = HeadingEKF(P0=(0.01, 1e-6, 1e-8))
    f.reset({"psi": math.radians(179.0)})
    f.update("heading", np.array([math.radians(-179.0)]))
    assert abs(f.estimate()["psi"]) > math.radians(179.0)


def _linear_ship(K: float = 0.1, T: float = 20.0) -> EmbeddedModel:
    """u, v, r linear model about U0 = 5 m/s (a Nomoto yaw with a sway coupling)."""
    A = np.array([[-0.01, 0.0, 0.0], [0.0, -0.1, -1.0], [0.0, 0.0, -1.0 / T]])
    B = np.array([[0.0], [0.0], [K / T]])
    return EmbeddedModel.linear("lin3", A, B, ["u", "v", "r"], ["delta"],
                                x0=[5.0, 0.0, 0.0], u0=[0.0])


def _simulate_truth(model: EmbeddedModel, n: int, h: float, rng: np.random.Generator):
    F = model.discretize(h, 2)
    x = np.array([0.0, 0.0, 0.2, 5.0, 0.0, 0.0])
    xs, us = [], []
    for k in range(n):
        d = math.radians(15.0) * math.sin(2 * math.pi * k * h / 200.0)
        x = np.array(F(x, [d])).ravel()
        xs.append(x.copy())
        us.append(d)
    return np.array(xs), np.array(us)


@pytest.mark.parametrize("cls", [ModelEKF, ModelUKF])
def test_model_filters_recover_velocities_from_gnss_and_heading(cls) -> None:
    """Truth from the same (augmented) model; 1 Hz GNSS (1 m) and 10 Hz heading (0.5 deg):
    u, v, r estimated to within a few times their posterior std."""
    rng = np.random.default_rng(5)
    model = augment_kinematics(_linear_ship())
    h, n = 0.1, 3000
    xs, us = _simulate_truth(model, n, h, rng)
    Q = np.array([1e-4, 1e-4, 1e-8, 1e-6, 1e-6, 1e-8])
    f = cls(_linear_ship(), Q=Q, R={"gnss": (1.0, 1.0), "heading": math.radians(0.5) ** 2},
            P0=(4, 4, 0.01, 1, 1, 1e-4), h=h)
    f.reset({"x": 1.0, "y": -1.0, "psi": 0.2, "u": 4.0})
    err = []
    for k in range(n):
        f.predict(h, {"delta": us[k]})
        x = xs[k]
        f.update("heading", np.array([x[2] + math.radians(0.5) * rng.standard_normal()]))
        if k % 10 == 9:
            f.update("gnss", x[:2] + rng.standard_normal(2))
        if k > 1000:
            e = f.estimate()
            err.append([e["u"] - x[3], e["v"] - x[4], e["r"] - x[5]])
    rms = np.sqrt(np.mean(np.array(err) ** 2, axis=0))
    assert rms[0] < 0.05 and rms[1] < 0.05 and rms[2] < math.radians(0.05)
    e = f.estimate()
    assert e["sog"] == pytest.approx(math.hypot(e["u"], e["v"]))
    assert consistency(f.nis_log["gnss"][50:], 2)["mean"] < 3.0


def test_augment_keeps_full_models_and_rejects_missing_velocities() -> None:
    full = augment_kinematics(_linear_ship())
    assert augment_kinematics(full) is full
    assert full.state_names == ["x", "y", "psi", "u", "v", "r"]
    bad = EmbeddedModel.linear("yaw", [[-0.05]], [[0.005]], ["r"], ["delta"])
    with pytest.raises(InputError, match=r"no states \['u', 'v'\]"):
        augment_kinematics(bad)


def test_bad_channels_and_shapes_are_rejected() -> None:
    ekf = GNSSEKF()
    with pytest.raises(InputError, match="channel = 'sonar'"):
        ekf.update("sonar", np.array([0.0]))
    x_before = ekf.x.copy()
    ekf.update("heading", np.array([1.0]))  # a known channel it does not use: ignored
    assert np.array_equal(ekf.x, x_before)
    with pytest.raises(ShapeError, match=r"expected shape \(2,\)"):
        ekf.update("gnss", np.array([0.0, 1.0, 2.0]))
    with pytest.raises(InputError, match="dt = -1.0"):
        ekf.predict(-1.0, {})
    with pytest.raises(ShapeError, match="R: expected a scalar, 2 diagonal"):
        GNSSEKF(R=(1.0, 2.0, 3.0))
    with pytest.raises(ShapeError, match="innovation shape"):
        nis(np.zeros(2), np.eye(3))


def test_model_ekf_buffer_evaluation_is_bit_identical_to_the_plain_casadi_call() -> None:
    """The EKF evaluates its step, its Jacobians and h through CasADi's buffer interface
    (one function for the step and its Jacobian). Reference: the same filter written
    with the plain calls of the separate CasADi functions (step, step Jacobian, h and
    its Jacobian); state and covariance must agree bit for bit over a noisy run of the
    full low-speed MMG with a GNSS lever arm (every channel, gated and wrapped)."""
    from observers.kalman import gate_of, joseph_update
    from plants.registry import load_ship

    plant = load_ship("esso-osaka-3m")
    model = EmbeddedModel.from_plant(plant)
    kw = {"Q": [1e-6, 1e-6, 1e-8, 1e-6, 1e-6, 1e-7],
          "R": {"gnss": (1e-4, 1e-4), "heading": 1e-5}, "P0": (1e-3, 1e-3, 1e-3, 1e-2, 1e-2,
                                                                1e-4),
          "lever_arm": (0.5, 0.1), "h": 0.1}
    fast, plain = ModelEKF(model, **kw), ModelEKF(model, **kw)
    start = {"x": 1.0, "y": -0.5, "psi": 3.1, "u": 0.15, "v": 0.01, "r": 0.02}
    fast.reset(start)
    plain.reset(start)
    Fd, Fx = (f.function for f in plain._step_functions(0.1))
    n = plain.model.nx
    rng = np.random.default_rng(11)
    for k in range(60):
        inputs = {"delta": 0.3 * math.sin(0.1 * k), "n": 8.0, "n_bt": 5.0 * math.cos(0.2 * k)}
        fast.predict(0.1, inputs)
        u = plain._inputs(inputs)
        A = np.array(Fx(plain.x, u), dtype=float)
        plain.x = np.array(Fd(plain.x, u), dtype=float).ravel()
        plain.x[plain.idx["psi"]] = wrap_to_pi(plain.x[plain.idx["psi"]])
        plain.P = A @ plain.P @ A.T + plain.Q * 0.1
        for channel, z in (("gnss", plain.x[:2] + 0.01 * rng.standard_normal(2)),
                           ("heading", [wrap_to_pi(plain.x[2] + 0.01 * rng.standard_normal())]),
                           ("rot", [plain.x[5]]), ("log", [plain.x[3] + 1.0 * (k == 30)])):
            fast.update(channel, z)
            zz = np.asarray(z, dtype=float)
            hz, Hj = plain._h[channel](plain.x)
            res = zz - np.array(hz, dtype=float).ravel()
            if channel == "heading":
                res = np.asarray(wrap_to_pi(res), dtype=float)
            gate = gate_of(plain)
            gate.channel = channel
            plain.x, plain.P, _ = joseph_update(
                plain.x, plain.P, res, np.array(Hj, dtype=float).reshape(zz.size, n),
                plain.R[channel], gate)
            plain.x[plain.idx["psi"]] = wrap_to_pi(plain.x[plain.idx["psi"]])
            assert np.array_equal(fast.x, plain.x) and np.array_equal(fast.P, plain.P), (k,
                                                                                        channel)
    assert gate_of(fast).gated == gate_of(plain).gated >= 1  # the jump of the log at k = 30


def test_gnss_ekf_replay_is_bit_for_bit_the_public_loop() -> None:
    """The record replay's own loop (:meth:`GNSSEKF.replay`) gives the public loop's
    estimates, NIS log, covariance and gate counts exactly (invariant: the same
    arithmetic), also off its common path: a time gap of several Euler steps, a
    repeated time, a NaN fix, outliers that a tight gate drops until it
    re-initialises, and a fix every second sample."""
    rng = np.random.default_rng(11)
    n = 400
    t = 0.1 * np.arange(n)
    t[200:] += 0.35  # a gap: four Euler steps
    t[300] = t[299]  # a repeated time: no step
    x, y, _ = _turn(t + 1.0, 2.0, 0.3, 0.02)
    x = x + 0.05 * rng.standard_normal(n)
    y = y + 0.05 * rng.standard_normal(n)
    x[120] = math.nan
    x[250:262] += 30.0  # outliers: gated, then a re-initialisation
    y[40:200:20] += 30.0  # single outliers: each drop run ends at the next fix
    for every, gate in ((1, 0.999), (2, 1.0)):
        a, b = (GNSSEKF(Q=(1e-3, 1e-5), R=(0.01, 0.01), h=0.1) for _ in range(2))
        for o in (a, b):
            o.gate_probability = gate
            o.reset({"x": x[0], "y": y[0], "sog": 1.0, "cog": 0.0})
        sog, cog = a.replay(t, x, y, every)
        ref = []
        for k in range(n):
            if k > 0:
                b.predict(float(t[k] - t[k - 1]))
            if k % every == 0:
                b.update("gnss", np.array([x[k], y[k]]))
            ref.append((b.estimate()["sog"], b.estimate()["cog"]))
        assert sog.tolist() == [r[0] for r in ref] and cog.tolist() == [r[1] for r in ref]
        assert a.x.tolist() == b.x.tolist() and a.P.tolist() == b.P.tolist()
        # repr: exact for floats, and NaN equals NaN
        assert repr(a.nis_log) == repr(b.nis_log) and len(a.nis_log) > 100
        assert repr(a.diagnostics()) == repr(b.diagnostics())
        d = a.diagnostics()
        assert d["meas_rejected_nonfinite"] == 1
        if gate < 1.0:  # the uncommon paths were taken
            assert d["meas_gated"] > 0 and d["meas_reinitialised"] > 0


def test_gnss_ekf_replay_rejects_bad_input() -> None:
    """``GNSSEKF.replay`` validates what the public loop validates: array shapes,
    ``every`` and each interval (a clear error naming the argument)."""
    ekf = GNSSEKF()
    t = np.array([0.0, 0.1, 0.2])
    with pytest.raises(ShapeError, match="t, px, py"):
        ekf.replay(t, np.zeros(2), np.zeros(3))
    with pytest.raises(InputError, match="every = 0"):
        ekf.replay(t, np.zeros(3), np.zeros(3), every=0)
    with pytest.raises(InputError, match="dt = "):
        ekf.replay(np.array([0.0, 0.1, 0.05]), np.zeros(3), np.zeros(3))
