"""Non-uniform shooting grid of the berthing NMPC (``NMPCConfig.intervals``).

Invariants checked on the small embedded ship of ``tests/test_nmpc.py``:

- the grid of ``horizon`` intervals of ``dt`` given explicitly is the default problem
  (cost, constraints and bounds equal at any point);
- an interval of m ``dt`` is integrated with m times the substeps, i.e. its model is
  the uniform model composed m times (RK4 with the same step length), its rate limit
  is m times the per-interval one and its stage carries weight m;
- the warm start shifts the previous plan onto the grid: a node between two nodes of
  the old grid gets the state interpolated linearly in time, each stage the input
  the old plan held at its start, the end held beyond the horizon;
- bad grids are refused naming ``intervals``;
- the nominal closed loop (the plant is the embedded model) reaches the berth at rest
  on a grid of 8 intervals over the 20 s horizon, with the uniform grid's targets.
"""

from __future__ import annotations

import numpy as np
import pytest

from controllers.nmpc import BerthingNMPC, NMPCConfig, hull_points, quay_clearance
from plants.errors import InputError
from tests.test_nmpc import (
    BERTH,
    BOUNDS_HI,
    BOUNDS_LO,
    RATES,
    B,
    L,
    assert_berthed,
    closed_loop,
    make_controller,
    small_ship,
)


def _point(c: BerthingNMPC, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A decision and a parameter vector near the berth (seeded)."""
    rng = np.random.default_rng(seed)
    z = 0.1 * rng.standard_normal(c.ocp.zlay.size)
    p = c.ocp.play.pack({"x0": [9.0, -0.2, 0.1, 0.1, 0.0, 0.0], "u_prev": [0.0, 5.0, 0.0, 0.0],
                         "target": BERTH, "tolerance": [0.01, 0.01, 0.005],
                         "velocity_weight": 1.0, "bias": [1e-3, -1e-3, 1e-4]})
    return z, p


def test_explicit_uniform_grid_is_the_default_problem():
    ref = make_controller(horizon=4)
    uni = make_controller(horizon=4, intervals=[1.0] * 4)
    z, p = _point(ref, 1)
    assert uni.cfg.stages == ref.cfg.stages == 4
    assert float(uni.ocp.cost_function(z, p)) == float(ref.ocp.cost_function(z, p))
    assert np.array_equal(np.asarray(uni.ocp.g_function(z, p)),
                          np.asarray(ref.ocp.g_function(z, p)))
    for a in ("lbg", "ubg", "lbz", "ubz"):
        assert np.array_equal(getattr(uni.ocp, a), getattr(ref.ocp, a))


def test_long_interval_is_the_uniform_model_composed():
    c = make_controller(horizon=4, intervals=[1.0, 1.0, 2.0])
    assert c.cfg.stages == 3 and c.cfg.interval_samples == (1, 1, 2)
    F = c.ocp.F
    x = np.array([9.0, -0.2, 0.1, 0.15, 0.01, 0.002])
    u = np.array([0.1, 6.0, 0.2, -0.1])
    # RK4 over 2 s in two steps of 1 s, written independently of the grid
    two = np.asarray(c.model.discretize(2.0, 2)(x, u)).ravel()
    assert np.allclose(np.asarray(c.ocp.stage_model(2)(x, u)).ravel(), two,
                       rtol=1e-13, atol=1e-15)
    assert c.ocp.stage_model(0) is F
    # rate rows: stage 2's input step may be twice a one-interval step (rate * 2 dt)
    ref = make_controller(horizon=4)
    rate_dt = np.array([RATES[n] for n in ("delta", "n", "bow", "stern")]) * c.cfg.dt
    assert np.isin(2 * rate_dt, c.ocp.ubg).all() and not np.isin(2 * rate_dt, ref.ocp.ubg).any()
    # one stage fewer than the uniform grid over the same 4 s: one node's variables fewer
    n_node = c.model.nx + c.model.nu + 4 + c.model.nu
    assert ref.ocp.zlay.size - c.ocp.zlay.size == n_node


def test_stage_weights_follow_the_interval_length():
    """Cost of the 2 s stage's input = twice that of a 1 s stage (rectangle rule)."""
    c = make_controller(horizon=4, intervals=[1.0, 1.0, 2.0])
    lay = c.ocp.zlay
    z0, p = _point(c, 2)
    z0[:] = 0.0
    p = c.ocp.play.pack({"target": [0.0, 0.0, 0.0], "tolerance": [1e3] * 3})
    costs = []
    for k in (1, 2):
        z = z0.copy()
        z[lay["u", k]] = [0.3, 0.0, 0.0, 0.0]
        z[lay["up", k]] = [0.3, 0.0, 0.0, 0.0]  # no input step: the input residual alone
        costs.append(float(c.ocp.cost_function(z, p)))
    assert costs[1] == pytest.approx(2 * costs[0], rel=1e-12)


def test_warm_start_shifts_the_plan_onto_the_grid():
    c = make_controller(horizon=4, intervals=[1.0, 1.0, 2.0])
    rng = np.random.default_rng(3)
    X = rng.standard_normal((4, 6))
    U = rng.uniform(-0.5, 0.5, (3, 4))
    c._z, c._z_t, c._t_last = c._pack(X, U), 0.0, 0.0
    x0 = X[0] + 1.0
    Xn, Un = c.ocp.unpack(c._guess(x0, 1.0), 3)
    # new nodes at 1, 2, 3 and 5 (held at 4) s into the old plan, whose nodes are 0, 1, 2, 4 s
    assert np.array_equal(Xn[0], x0)
    assert np.array_equal(Xn[1], X[2])
    assert np.allclose(Xn[2], 0.5 * (X[2] + X[3]), rtol=0, atol=1e-15)
    assert np.array_equal(Xn[3], X[3])
    assert np.array_equal(Un, np.stack([U[1], U[2], U[2]]))


@pytest.mark.parametrize("intervals", [[1.0, 1.0], [2.0, 2.0], [1.0, 1.5, 1.5],
                                       [1.0, -1.0, 4.0], [1.0, 3.0, True], [4.0]])
def test_bad_grids_are_refused_naming_the_key(intervals):
    cfg = NMPCConfig(dt=1.0, horizon=4, input_lower=BOUNDS_LO, input_upper=BOUNDS_HI,
                     intervals=intervals)
    with pytest.raises(InputError, match=r"NMPC intervals = .*multiple of dt = 1 s, the "
                                         r"first equal to dt, summing to horizon \* dt = 4 s"):
        BerthingNMPC(small_ship(), BERTH, cfg)


def test_condensed_qp_refuses_a_non_uniform_grid():
    cfg = NMPCConfig(dt=1.0, horizon=4, solver="rti", condensing="full",
                     input_lower=BOUNDS_LO, input_upper=BOUNDS_HI, intervals=[1.0, 1.0, 2.0])
    with pytest.raises(InputError, match="intervals .* needs condensing = 'none'"):
        cfg.validate(list(BOUNDS_LO))


def test_nominal_berthing_on_a_non_uniform_grid():
    """The nominal case of ``tests/test_nmpc.py`` (the plant is the embedded model) on
    8 intervals over the same 20 s horizon: the same targets (final pose within
    0.02 L = 6 cm and 2 deg of the berth, at rest, no failed solve) and the same
    invariants (every command within its bounds and rate limit, the hull outside the
    quay's half margin) as on the uniform grid."""
    c = make_controller(intervals=[1.0, 1.0, 1.0, 2.0, 2.0, 4.0, 4.0, 5.0])
    xs, us = closed_loop(c, np.array([-2.0, -4.0, 0.3, 0.2, 0.0, 0.0]), 90)
    assert_berthed(c, xs[-1])
    names = c.model.input_names
    lo = np.array([BOUNDS_LO[n] for n in names])
    hi = np.array([BOUNDS_HI[n] for n in names])
    rate = np.array([RATES[n] for n in names])
    prev = np.concatenate([[np.array([0.0, 6.6, 0.0, 0.0])], us[:-1]])
    assert np.all(us >= lo - 1e-9) and np.all(us <= hi + 1e-9)
    assert np.all(np.abs(us - prev) <= rate * 1.0 + 1e-9)
    hull = hull_points(L, B)
    assert min(quay_clearance(c.cfg.quay, hull, x[0], x[1], x[2]) for x in xs) \
        > 0.5 * c.cfg.quay.margin
