"""Berthing NMPC on its own embedded model (no engine): reaching the berth, the
constraints at every step, and the fallback of an infeasible start.

The embedded model here is a small low-speed 3-DOF ship of L = 3 m written in the
test (rigid-body plus added masses of the Esso Osaka 3 m model's order,
m11 = 287 kg, m22 = 478 kg, m33 = 232 kg m^2; quadratic and linear damping;
thrust 0.015 n|n| N; rudder force proportional to delta times the inflow dynamic
pressure; two side thrusters at +-1.2 m). Nominal case: the plant IS the
embedded model, so the reference is exact: the controller must bring the ship
to the berth pose with zero speed (terminal set), and every command it issues
must respect the bounds and rate limits it was given.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from controllers.nmpc import BerthingNMPC, NMPCConfig, Quay, hull_points, quay_clearance
from plants.embedded import EmbeddedModel
from plants.errors import InputError

L, B = 3.0, 0.49
BOUNDS_LO = {"delta": -0.61, "n": -15.0, "bow": -1.0, "stern": -1.0}
BOUNDS_HI = {"delta": 0.61, "n": 15.0, "bow": 1.0, "stern": 1.0}
RATES = {"delta": 0.42, "n": 5.0, "bow": 0.5, "stern": 0.5}
QUAY_Y = 0.345  # quay face y (east), m
BERTH = (10.0, QUAY_Y - 0.5 * B - 0.10, 0.0)


def small_ship() -> EmbeddedModel:
    """Low-speed 3-DOF ship with rudder, propeller and two thrusters (see module doc)."""
    m11, m22, m33 = 287.0, 478.0, 232.0
    x = ca.SX.sym("x", 6)
    u = ca.SX.sym("u", 4)
    psi, uu, vv, r = x[2], x[3], x[4], x[5]
    delta, n, fb, fs = u[0], u[1], u[2], u[3]
    thrust = 0.015 * n * ca.fabs(n)
    x_h = -6.3 * uu * ca.fabs(uu) - 2.0 * uu
    y_r = 40.0 * delta * (uu * ca.fabs(uu) + 0.002 * n * ca.fabs(n))
    y_h = -120.0 * vv * ca.fabs(vv) - 20.0 * vv
    n_h = -60.0 * r * ca.fabs(r) - 15.0 * r
    xdot = ca.vertcat(
        uu * ca.cos(psi) - vv * ca.sin(psi),
        uu * ca.sin(psi) + vv * ca.cos(psi),
        r,
        (thrust + x_h + m22 * vv * r) / m11,
        (y_h + y_r + fb + fs - m11 * uu * r) / m22,
        (n_h - 1.5 * y_r + 1.2 * fb - 1.2 * fs) / m33,
    )
    f = ca.Function("f_small", [x, u], [xdot], ["x", "u"], ["xdot"])
    return EmbeddedModel("small", f, ["x", "y", "psi", "u", "v", "r"],
                         ["delta", "n", "bow", "stern"])


def make_controller(solver: str = "ipopt", horizon: int = 20,
                    ipopt_options: dict | None = None, **extra: float) -> BerthingNMPC:
    quay = Quay(np.array([[-20.0, QUAY_Y], [40.0, QUAY_Y]]), margin=0.05,
                water_point=np.array([0.0, -5.0]))
    cfg = NMPCConfig(dt=1.0, horizon=horizon, solver=solver, qp_solver="hpipm", length=L,
                     beam=B, quay=quay, input_lower=BOUNDS_LO, input_upper=BOUNDS_HI,
                     input_rate=RATES, speed_limit=(0.3, 0.1, 0.05),
                     terminal_tolerance=(0.01, 0.01, 0.005), stop_propeller=-5.0,
                     ipopt_options=dict(ipopt_options or {}), **extra)
    c = BerthingNMPC(small_ship(), BERTH, cfg)
    c.set_last_command({"n": 6.6})  # self-propulsion rpm of 0.2 m/s: 0.015 n^2 = 6.3 u^2 + 2 u
    return c


def closed_loop(c: BerthingNMPC, x0: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Run the controller at 1 Hz on its own model (RK4, 0.1 s); states and commands."""
    m = c.model
    F = m.discretize(0.1, 1)
    xs, us = [x0.copy()], []
    x = x0.copy()
    for k in range(steps):
        cmd = c.step(float(k), dict(zip(m.state_names, x, strict=True)), {})
        u = np.array([cmd[n] for n in m.input_names])
        us.append(u)
        for _ in range(10):
            x = np.asarray(F(x, u), dtype=float).ravel()
        xs.append(x.copy())
    return np.array(xs), np.array(us)


def assert_berthed(c: BerthingNMPC, x_end: np.ndarray) -> None:
    """The nominal case's targets: final pose within 0.02 L = 6 cm and 2 deg of the
    berth, at rest (below 5 mm/s), no failed solve (the terminal set of the problem)."""
    assert math.hypot(x_end[0] - BERTH[0], x_end[1] - BERTH[1]) < 0.02 * L
    assert abs(math.degrees(x_end[2] - BERTH[2])) < 2.0
    assert math.hypot(x_end[3], x_end[4]) < 0.005
    assert c.failures == 0


@pytest.fixture(scope="module")
def nominal_run() -> tuple[BerthingNMPC, np.ndarray, np.ndarray]:
    c = make_controller("ipopt")
    xs, us = closed_loop(c, np.array([-2.0, -4.0, 0.3, 0.2, 0.0, 0.0]), 90)
    return c, xs, us


def test_nmpc_reaches_berth_on_its_own_model(nominal_run):
    """Nominal case: final pose within 0.02 L = 6 cm and 2 deg of the berth, at rest.

    Reference: the berth pose and zero speed (the terminal set of the problem).
    """
    c, xs, _ = nominal_run
    assert_berthed(c, xs[-1])


def test_nmpc_constraints_hold_at_every_step(nominal_run):
    """Every command within its bounds and rate limit; hull never inside quay + 0.5 margin.

    Invariants: the bounds and rate limits given to the controller; the hull points'
    clearance from the quay line (the hard keep-out constraint, margin 5 cm).
    """
    c, xs, us = nominal_run
    names = c.model.input_names
    lo = np.array([BOUNDS_LO[n] for n in names])
    hi = np.array([BOUNDS_HI[n] for n in names])
    rate = np.array([RATES[n] for n in names])
    assert np.all(us >= lo - 1e-9) and np.all(us <= hi + 1e-9)
    prev = np.concatenate([[np.array([0.0, 6.6, 0.0, 0.0])], us[:-1]])
    assert np.all(np.abs(us - prev) <= rate * 1.0 + 1e-9)
    hull = hull_points(L, B)
    clear = [quay_clearance(c.cfg.quay, hull, x[0], x[1], x[2]) for x in xs]
    assert min(clear) > 0.5 * c.cfg.quay.margin


def test_rti_reaches_berth_with_one_qp_per_sample():
    """Real-time iteration (one GN-SQP step per sample, HPIPM): berths within 0.02 L.

    Reference: the same berth pose. The cost of a sample is asserted as work, not
    wall time (which depends on the machine): after the IPOPT initialisation every
    sample is one QP, and no sample failed.
    """
    c = make_controller("rti")
    m = c.model
    F = m.discretize(0.1, 1)
    x = np.array([-2.0, -4.0, 0.3, 0.2, 0.0, 0.0])
    iterations = []
    for k in range(90):
        cmd = c.step(float(k), dict(zip(m.state_names, x, strict=True)), {})
        iterations.append(c.diagnostics()["iterations"])
        u = np.array([cmd[n] for n in m.input_names])
        for _ in range(10):
            x = np.asarray(F(x, u), dtype=float).ravel()
    assert math.hypot(x[0] - BERTH[0], x[1] - BERTH[1]) < 0.02 * L
    assert abs(math.degrees(x[2])) < 2.0
    assert c.failures == 0 and iterations[0] > 1 and all(i == 1 for i in iterations[1:])


def test_infeasible_start_uses_fallback_and_does_not_crash():
    """A start with the hull across the quay face: the keep-out is infeasible.

    The solver must report failure, the controller must apply the safe stop
    (no plan exists yet): rudder midship, thrusters zero, propeller astern while
    moving ahead, within the rate limits, and count it.
    """
    c = make_controller("ipopt", horizon=10)
    x = {"x": 5.0, "y": QUAY_Y, "psi": 0.0, "u": 0.1, "v": 0.0, "r": 0.0}
    cmd = c.step(0.0, x, {})
    d = c.diagnostics()
    assert d["solver_ok"] == 0.0 and d["status"] == 2.0
    assert c.failures == 1 and c.fallback_stop == 1
    assert cmd["delta"] == 0.0 and cmd["bow"] == 0.0 and cmd["stern"] == 0.0
    # astern from 6.6 rps, limited by the 5 rps/s rate over the 1 s interval
    assert cmd["n"] == pytest.approx(6.6 - 5.0)


def test_failed_solve_after_success_applies_shifted_plan():
    """After a successful plan, a failed solve applies the plan's next input (counted)."""
    c = make_controller("ipopt", horizon=10)
    est = {"x": 0.0, "y": -3.0, "psi": 0.0, "u": 0.2, "v": 0.0, "r": 0.0}
    c.step(0.0, est, {})
    assert c.failures == 0
    _, U = c.plan
    bad = dict(est, x=5.0, y=QUAY_Y)  # now across the quay: infeasible
    cmd = c.step(1.0, bad, {})
    assert c.fallback_shifted == 1 and c.diagnostics()["status"] == 1.0
    expected = np.clip(U[1], U[0] - np.array([RATES[n] for n in c.model.input_names]),
                       U[0] + np.array([RATES[n] for n in c.model.input_names]))
    assert [cmd[n] for n in c.model.input_names] == pytest.approx(expected.tolist())


def test_wall_time_cap_spares_the_cold_start_and_keeps_only_feasible_iterates():
    """An IPOPT ``max_wall_time`` in ipopt_options caps the warm solves only.

    Invariants: the cold first solve (no plan to fall back on) runs to convergence
    despite a cap of 1 microsecond; a warm solve stopped by the cap is used only when
    its iterate satisfies every constraint to 1e-4, else the shifted plan applies.
    """
    c = make_controller("ipopt", horizon=10, ipopt_options={"max_wall_time": 1e-6})
    est = {"x": 0.0, "y": -3.0, "psi": 0.0, "u": 0.2, "v": 0.0, "r": 0.0}
    c.step(0.0, est, {})
    assert c.last_status == "Solve_Succeeded" and c.failures == 0
    c.step(1.0, dict(est, x=0.2, y=-2.95), {})
    assert c.last_status.startswith("Maximum_WallTime_Exceeded")
    if c.diagnostics()["solver_ok"] == 1.0:
        assert c.last_status.endswith("(feasible iterate used)") and c.inexact_nlp == 1
        g = np.asarray(c.ocp.g_function(c.warm_start, c.last_parameters), dtype=float).ravel()
        assert np.all(g >= c.ocp.lbg - 1e-4) and np.all(g <= c.ocp.ubg + 1e-4)
    else:
        assert c.failures == 1 and c.fallback_shifted == 1


def test_adaptive_sqp_steps_only_while_the_constraints_are_violated():
    """``rti_steps = 3`` with ``rti_tolerance``: a further QP only while the nonlinear
    constraints are violated beyond the tolerance; berths within 0.02 L.

    Invariants (the definition of the scheme): every warm sample takes 1 to 3 QPs;
    one that stops before the third has its iterate within the tolerance (shooting
    gaps and keep-out, evaluated on the nonlinear constraints); the damping of the
    step (``rti_damping``) leaves the berth pose the reference.
    """
    tol = 1e-3
    c = make_controller("rti", rti_steps=3, rti_tolerance=tol, rti_damping=0.1)
    m = c.model
    F = m.discretize(0.1, 1)
    x = np.array([-2.0, -4.0, 0.3, 0.2, 0.0, 0.0])
    steps = []
    for k in range(90):
        cmd = c.step(float(k), dict(zip(m.state_names, x, strict=True)), {})
        it = int(c.diagnostics()["iterations"])
        if k > 0:
            steps.append(it)
            assert 1 <= it <= 3
            if it < 3:
                assert c.solver.violation <= tol, (k, c.solver.violation)
        u = np.array([cmd[n] for n in m.input_names])
        for _ in range(10):
            x = np.asarray(F(x, u), dtype=float).ravel()
    assert math.hypot(x[0] - BERTH[0], x[1] - BERTH[1]) < 0.02 * L
    assert abs(math.degrees(x[2])) < 2.0
    assert c.failures == 0
    assert np.median(steps) == 1  # one QP per sample in the median


def test_damped_step_from_a_solution_stays_there():
    """The proximal damping changes the step, not the problem: from a converged
    IPOPT solution the damped Gauss-Newton QP step is (to IPOPT's tolerance) zero.

    Reference: a KKT point of the NLP is a KKT point of its QP at zero step for any
    positive definite QP Hessian.
    """
    c = make_controller("rti", rti_damping=1.0, ipopt_options={"tol": 1e-10})
    m = c.model
    x = np.array([-2.0, -4.0, 0.3, 0.2, 0.0, 0.0])
    c.step(0.0, dict(zip(m.state_names, x, strict=True)), {})  # cold: the IPOPT solve
    assert c.diagnostics()["solver_ok"] == 1.0
    z = c.warm_start
    z1, ok, _ = c.solver._sqp_step(z, c.last_parameters)
    assert ok
    # the plan's first command (the one applied) moves by less than 0.1 % of each
    # input's bound (IPOPT's solution is only as exact as its tolerances)
    names = m.input_names
    scale = np.array([max(abs(BOUNDS_LO[n]), abs(BOUNDS_HI[n])) for n in names])
    u0 = c.ocp.unpack(z, c.cfg.horizon)[1][0]
    u1 = c.ocp.unpack(z1, c.cfg.horizon)[1][0]
    assert np.all(np.abs(u1 - u0) / scale < 1e-3), (u1 - u0) / scale


def test_quay_clearance_of_a_line_and_a_polygon():
    """Exact distances: a point 1 m off a line; inside/outside a unit square."""
    line = Quay(np.array([[0.0, 0.0], [10.0, 0.0]]), water_point=np.array([0.0, -1.0]))
    assert line.clearance([[3.0, -1.0], [3.0, 0.5]]) == pytest.approx([1.0, -0.5])
    sq = Quay(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]))
    assert sq.clearance([[2.0, 0.5], [0.5, 0.5], [2.0, 2.0]]) == pytest.approx(
        [1.0, -0.5, math.sqrt(2.0)])


def test_structured_problem_has_the_derivatives_of_the_expanded_one(monkeypatch):
    """Invariant: the MX problem with one model call per stage (the source of the
    compiled NLP and QP functions, ``compiled = True``) is the same function as the
    SX problem, so its constraint Jacobian and Lagrangian Hessian agree to rounding
    at any point. No C compiler is used (``WORKBENCH_NO_COMPILE``): the solvers
    then keep CasADi's virtual machine."""
    monkeypatch.setenv("WORKBENCH_NO_COMPILE", "1")
    c = make_controller(horizon=4, compiled=True)
    ocp, st = c.ocp, c.ocp.structured
    assert st is not None and isinstance(st.z, ca.MX) and isinstance(ocp.z, ca.SX)
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
    sx = ca.nlpsol("sx", "ipopt", {"x": ocp.z, "p": ocp.p, "f": ocp.f, "g": ocp.g}, opts)
    mx = ca.nlpsol("mx", "ipopt", {"x": st.z, "p": st.p, "f": st.f, "g": st.g}, opts)
    rng = np.random.default_rng(7)
    z = 0.3 * rng.standard_normal(ocp.z.numel())
    p = c.ocp.play.pack({"x0": [0.0, 0.0, 0.1, 0.2, 0.0, 0.0], "target": BERTH,
                         "tolerance": [0.01, 0.01, 0.005], "velocity_weight": 1.0})
    lam = rng.standard_normal(ocp.g.numel())
    for name, args in (("nlp_jac_g", (z, p)), ("nlp_hess_l", (z, p, 1.0, lam)),
                       ("nlp_grad_f", (z, p))):
        a = sx.get_function(name)(*args)
        b = mx.get_function(name)(*args)
        a, b = (a[-1], b[-1]) if isinstance(a, tuple | list) else (a, b)
        assert a.sparsity() == b.sparsity(), name
        np.testing.assert_allclose(np.asarray(ca.densify(b)), np.asarray(ca.densify(a)),
                                   rtol=1e-12, atol=1e-12, err_msg=name)
    assert not hasattr(c.solver, "_qpdata")  # IPOPT, on the expanded functions


def test_bad_settings_are_rejected_with_the_name():
    with pytest.raises(InputError, match="horizon"):
        NMPCConfig(horizon=1, input_lower=BOUNDS_LO, input_upper=BOUNDS_HI).validate(
            list(BOUNDS_LO))
    with pytest.raises(InputError, match="solver"):
        NMPCConfig(solver="magic", input_lower=BOUNDS_LO, input_upper=BOUNDS_HI).validate(
            list(BOUNDS_LO))
    with pytest.raises(InputError, match="rti_damping"):
        NMPCConfig(rti_damping=-1.0, input_lower=BOUNDS_LO, input_upper=BOUNDS_HI).validate(
            list(BOUNDS_LO))
    with pytest.raises(InputError, match="rti_tolerance"):
        NMPCConfig(rti_tolerance=0.0, input_lower=BOUNDS_LO, input_upper=BOUNDS_HI).validate(
            list(BOUNDS_LO))
    with pytest.raises(InputError, match="compile_optimisation"):
        NMPCConfig(compile_optimisation="-Ofast", input_lower=BOUNDS_LO,
                   input_upper=BOUNDS_HI).validate(list(BOUNDS_LO))
    with pytest.raises(InputError, match="water_point"):
        Quay(np.array([[0.0, 0.0], [1.0, 0.0]]))
    with pytest.raises(InputError, match="berth"):
        BerthingNMPC(small_ship(), (0.0, 0.0), NMPCConfig(input_lower=BOUNDS_LO,
                                                            input_upper=BOUNDS_HI))


def test_identical_problems_share_one_ipopt_solver_with_the_same_results():
    """Controllers built alike (each with its own symbols) share their IPOPT solvers
    (``solvers._shared_nlpsol``: keyed by the problem's content and the options); any
    other option gets its own. Reference: a solver built afresh (the per-thread store
    emptied), so the shared solver, already used by another run, must give the same
    closed loop bit for bit: the same commands, states and last iteration count."""
    from controllers.nmpc import solvers

    x0 = np.array([-2.0, -4.0, 0.3, 0.2, 0.0, 0.0])
    solvers._SOLVERS.cache = None
    fresh = make_controller("ipopt")
    xs_fresh, us_fresh = closed_loop(fresh, x0, 4)
    shared = make_controller("ipopt")
    assert shared.solver._warm is fresh.solver._warm
    assert shared.solver._cold is fresh.solver._cold
    assert make_controller("ipopt", ipopt_options={"max_iter": 7}).solver._warm \
        is not fresh.solver._warm
    xs_shared, us_shared = closed_loop(shared, x0, 4)
    assert np.array_equal(us_shared, us_fresh) and np.array_equal(xs_shared, xs_fresh)
    assert shared.solves == fresh.solves == 4 and shared.failures == fresh.failures
    assert shared.diagnostics()["iterations"] == fresh.diagnostics()["iterations"]


def test_ipopt_multipliers_round_trip_and_restart_a_converged_solve():
    """The warm-start multipliers are readable and settable (checked shapes).

    Invariant: a converged solve started again from its own solution and its own
    multipliers (set through ``multipliers``) stops at once (at most 2 iterations) at
    the same plan; ``last_stats`` holds IPOPT's count of that solve.
    """
    c = make_controller("ipopt", horizon=10)
    est = {"x": 0.0, "y": -3.0, "psi": 0.0, "u": 0.2, "v": 0.0, "r": 0.0}
    c.step(0.0, est, {})
    solver = c.solver
    lam = solver.multipliers
    assert lam is not None and c.failures == 0
    assert lam[0].shape == c.ocp.lbg.shape and lam[1].shape == c.ocp.lbz.shape
    z, p = c.warm_start.copy(), c.last_parameters
    solver.forget()
    assert solver.multipliers is None
    solver.multipliers = lam
    out = solver.solve(z, p, cold=False)
    assert out.ok and out.iterations <= 2
    assert solver.last_stats["iter_count"] == out.iterations
    assert np.max(np.abs(out.z - z)) < 1e-4
    with pytest.raises(InputError, match="multipliers"):
        solver.multipliers = (lam[0][:-1], lam[1])
    with pytest.raises(InputError, match="finite"):
        solver.multipliers = (np.full_like(lam[0], np.nan), lam[1])
