"""IPOPT settings of the berthing NMPC on the small ship of ``test_nmpc.py``: the
warm-solve options (``ipopt_warm_options``) and the tolerance up to which an iterate
stopped at the iteration cap is used (``inexact_tolerance``)."""

from __future__ import annotations

import numpy as np
import pytest
from test_nmpc import BERTH, BOUNDS_HI, BOUNDS_LO, make_controller

from controllers.nmpc import NMPCConfig
from controllers.nmpc.solvers import bound_violation
from plants.errors import InputError

EST = {"x": 0.0, "y": -3.0, "psi": 0.0, "u": 0.2, "v": 0.0, "r": 0.0}
MOVED = dict(EST, x=0.5, y=-2.6, psi=0.2)  # far from the shifted plan: a hard warm solve


def test_warm_options_reach_the_warm_solves_only():
    """``ipopt_warm_options`` ``max_iter = 1`` over the scenario cap of 15.

    Invariants: the cold first solve keeps its own cap (it converges in more than one
    iteration); the warm solve stops after one iteration at the cap.
    """
    c = make_controller("ipopt", horizon=10, max_iter=15, ipopt_warm_options={"max_iter": 1})
    c.step(0.0, EST, {})
    assert c.last_status == "Solve_Succeeded" and c.diagnostics()["iterations"] > 1
    c.step(1.0, MOVED, {})
    assert c.diagnostics()["iterations"] == 1
    assert c.last_status.startswith("Maximum_Iterations_Exceeded")


@pytest.mark.parametrize(("tolerance", "used"), [(1e-12, False), (1e3, True)])
def test_capped_iterate_used_up_to_the_inexact_tolerance(tolerance, used):
    """A warm solve capped at 2 iterations is used as the plan exactly when its
    iterate's largest constraint violation is within ``inexact_tolerance``.

    Reference: the violation recomputed from the iterate (``g`` and its bounds);
    1e-12 is below that of a 2-iteration iterate here (about 4e-4), 1e3 above any.
    """
    c = make_controller("ipopt", horizon=10, max_iter=2, inexact_tolerance=tolerance)
    c.step(0.0, EST, {})  # the cold solve has its own, larger cap
    c.step(1.0, MOVED, {})
    d = c.diagnostics()
    assert c.last_status.startswith("Maximum_Iterations_Exceeded")
    g = np.asarray(c.ocp.g_function(c.warm_start, c.last_parameters), dtype=float).ravel()
    viol = bound_violation(c.ocp.lbg, g, c.ocp.ubg)
    assert (d["solver_ok"] == 1.0) == (viol <= tolerance) == used, (viol, d["solver_ok"])
    assert d["inexact"] == d["solver_ok"]
    assert d["failures_iteration_cap"] + d["inexact_solves"] == 1


def test_inexact_tolerance_is_checked():
    cfg = NMPCConfig(input_lower=BOUNDS_LO, input_upper=BOUNDS_HI, inexact_tolerance=0.0)
    with pytest.raises(InputError, match="inexact_tolerance = 0.0"):
        cfg.validate(list(BOUNDS_LO))


def test_approach_options_reach_the_approach_solves_only():
    """``ipopt_approach_options`` ``max_iter = 1``: the warm solves with the target
    farther than ``reach`` (the berth 10 m ahead, reach 1.5 m) stop after one
    iteration; near the berth (within reach) the warm solves keep the cap of 15.

    Invariants: the iteration counts against the two caps; the controller's flag
    follows its approach mode.
    """
    c = make_controller("ipopt", horizon=10, max_iter=15,
                        ipopt_approach_options={"max_iter": 1})
    c.step(0.0, EST, {})
    assert c.solver.approach and c.diagnostics()["iterations"] > 1  # cold: its own cap
    c.step(1.0, MOVED, {})
    assert c.diagnostics()["iterations"] == 1
    near = make_controller("ipopt", horizon=10, max_iter=15,
                           ipopt_approach_options={"max_iter": 1})
    est = dict(EST, x=BERTH[0] - 1.0, y=BERTH[1] - 0.3, u=0.05)
    near.step(0.0, est, {})
    near.step(1.0, dict(est, x=BERTH[0] - 0.9, u=0.05, psi=0.05), {})
    assert not near.solver.approach
    assert near.diagnostics()["iterations"] > 1
