"""The berthing NMPC with FATROP (``solver = "fatrop"``) on the small ship of
``test_nmpc.py``: the same solution as IPOPT, the same iteration-cap semantics and
failure handling, the option checks, and the nominal berthing on its own model.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_nmpc import (
    BOUNDS_HI,
    BOUNDS_LO,
    QUAY_Y,
    assert_berthed,
    closed_loop,
    make_controller,
)

from controllers.nmpc import NMPCConfig
from controllers.nmpc.solvers import gap_signs
from plants.errors import InputError

EST = {"x": 0.0, "y": -3.0, "psi": 0.0, "u": 0.2, "v": 0.0, "r": 0.0}
TIGHT_IPOPT = {"tol": 1e-10, "acceptable_tol": 1e-10}
TIGHT_FATROP = {"tol": 1e-10, "tol_acceptable": 1e-10}


def test_fatrop_and_ipopt_agree_on_the_same_problems():
    """Two samples (a cold, then a warm solve) by both solvers, tolerances 1e-10.

    Reference: IPOPT's solution of the identical problem (same parameters, same
    start). Tolerance: decision vectors within 1e-5 (inf-norm, SI units and rad;
    the solutions' own accuracy is far finer, the margin covers the two methods'
    different last steps); costs within 1e-7 relative plus 1e-8 times the sum of
    the slack penalty weights: IPOPT relaxes every bound by 1e-8
    (``bound_relax_factor``), so its slacks end at -1e-8 and its cost lower by up
    to that much.
    """
    ip = make_controller("ipopt", horizon=10, ipopt_options=TIGHT_IPOPT)
    fa = make_controller("fatrop", horizon=10, fatrop_options=TIGHT_FATROP)
    for t, est in ((0.0, EST), (1.0, dict(EST, x=0.2, y=-2.98, u=0.19))):
        ip.step(t, est, {})
        fa.step(t, est, {})
        assert ip.last_status == "Solve_Succeeded"
        assert fa.last_status == "Solve_Succeeded"
        np.testing.assert_allclose(fa.last_parameters, ip.last_parameters, atol=1e-7)
        z_ip, z_fa = ip.warm_start, fa.warm_start
        assert np.max(np.abs(z_fa - z_ip)) < 1e-5
        p = ip.last_parameters
        f_ip = float(ip.ocp.cost_function(z_ip, p))
        f_fa = float(ip.ocp.cost_function(z_fa, p))
        relaxation = 1e-8 * float(np.sum(ip.ocp.cost_linear))
        assert abs(f_fa - f_ip) <= 1e-7 * abs(f_ip) + relaxation


def test_gap_signs_flip_exactly_the_shooting_gaps():
    """Invariant: at a roll-out of the model (every gap closed exactly) the flipped rows
    are zero, and they are as many as the states of stages 1..N."""
    c = make_controller("fatrop", horizon=10)
    c.step(0.0, EST, {})
    ocp, z, p = c.ocp, c.warm_start, c.last_parameters
    sign = gap_signs(ocp, 10)
    assert int(np.sum(sign < 0)) == sum(ocp.stage_nx[1:])
    g = np.asarray(ocp.g_function(z, p), dtype=float).ravel()
    assert np.max(np.abs(g[sign < 0])) < 1e-6  # a converged plan closes its gaps


@pytest.mark.parametrize("caps", [{"max_iter": 2},
                                  {"max_iter": 15, "fatrop_options": {"max_iter": 2}}])
def test_fatrop_iteration_cap_as_ipopt(caps):
    """The cap (``max_iter``, or ``fatrop_options`` ``max_iter`` in its place) counts
    iterations as IPOPT does, and a capped iterate is used only when it satisfies every
    constraint to 1e-4 (else the shifted plan applies).

    Invariants: at most 2 iterations on a warm solve; the status files the solve as an
    iteration-cap one.
    """
    c = make_controller("fatrop", horizon=10, **caps)
    c.step(0.0, EST, {})  # the cold solve has its own, larger cap
    assert c.last_status == "Solve_Succeeded"
    c.step(1.0, dict(EST, x=0.5, y=-2.6, psi=0.2), {})
    d = c.diagnostics()
    assert d["iterations"] <= 2
    assert c.last_status.startswith("Maximum_Iterations_Exceeded")
    assert d["failures_iteration_cap"] + d["inexact_solves"] == 1
    if d["solver_ok"] == 1.0:
        g = np.asarray(c.ocp.g_function(c.warm_start, c.last_parameters), dtype=float).ravel()
        assert np.all(g >= c.ocp.lbg - 1e-4) and np.all(g <= c.ocp.ubg + 1e-4)


def test_fatrop_failures_fall_back_as_ipopt():
    """An infeasible start (hull across the quay face): safe stop without a plan, the
    plan's next input after a successful one (the behaviour of the IPOPT path)."""
    c = make_controller("fatrop", horizon=10)
    cmd = c.step(0.0, {"x": 5.0, "y": QUAY_Y, "psi": 0.0, "u": 0.1, "v": 0.0, "r": 0.0}, {})
    assert c.failures == 1 and c.fallback_stop == 1 and c.diagnostics()["status"] == 2.0
    assert cmd["n"] == pytest.approx(6.6 - 5.0)
    c = make_controller("fatrop", horizon=10)
    c.step(0.0, EST, {})
    assert c.failures == 0
    c.step(1.0, dict(EST, x=5.0, y=QUAY_Y), {})
    assert c.fallback_shifted == 1 and c.diagnostics()["status"] == 1.0


def test_fatrop_berths_on_its_own_model():
    """Nominal case as ``test_nmpc_reaches_berth_on_its_own_model``, with FATROP:
    final pose within 0.02 L and 2 deg of the berth, at rest, no failed solve."""
    c = make_controller("fatrop")
    xs, _ = closed_loop(c, np.array([-2.0, -4.0, 0.3, 0.2, 0.0, 0.0]), 90)
    assert_berthed(c, xs[-1])


def test_fatrop_settings_are_checked():
    def cfg(**kw: object) -> None:
        NMPCConfig(input_lower=BOUNDS_LO, input_upper=BOUNDS_HI, **kw).validate(
            list(BOUNDS_LO))

    cfg(solver="fatrop", fatrop_options={"tol": 1e-6, "max_iter": 20})
    with pytest.raises(InputError, match="solver = 'fatropp'"):
        cfg(solver="fatropp")
    with pytest.raises(InputError, match="max_wall_time"):
        cfg(solver="fatrop", fatrop_options={"max_wall_time": 1.0})
    with pytest.raises(InputError, match=r"fatrop_options\['tol'\]"):
        cfg(solver="fatrop", fatrop_options={"tol": "small"})
