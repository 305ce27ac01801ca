"""The approach tolerance of the adaptive real-time iteration (``rti_approach_tolerance``).

With ``rti_steps`` > 1 and ``rti_tolerance``, a further QP of a sample is taken only
while the nonlinear constraints (shooting gaps, keep-out) are violated beyond the
tolerance after the step; ``rti_approach_tolerance`` replaces that tolerance while the
target is the approach point (farther than ``reach`` from the berth). The small ship
and settings are those of ``tests/test_nmpc.py``.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_nmpc import BOUNDS_HI, BOUNDS_LO, make_controller

from controllers.nmpc import NMPCConfig
from plants.errors import InputError


def test_approach_tolerance_governs_the_further_qps_of_the_approach_only():
    """Invariants (the definition of the scheme): a warm sample takes 1 to 3 QPs; one
    that stops before the third has its iterate within the tolerance of its phase,
    ``rti_approach_tolerance`` while the controller is in approach mode (the target
    farther than ``reach``), ``rti_tolerance`` within ``reach``; and with an approach
    tolerance of 1 km every approach sample takes exactly one QP (a further one only
    for a keep-out violation, far from the quay here)."""
    tol, loose = 1e-3, 1e3
    c = make_controller("rti", rti_steps=3, rti_tolerance=tol, rti_approach_tolerance=loose,
                        rti_damping=0.1, reach=2.0)
    m = c.model
    F = m.discretize(0.1, 1)
    x = np.array([7.0, -2.5, 0.3, 0.2, 0.0, 0.0])  # 3.9 m from the berth
    phases = []
    for k in range(16):
        cmd = c.step(float(k), dict(zip(m.state_names, x, strict=True)), {})
        d = c.diagnostics()
        it, far = int(d["iterations"]), bool(d["approach_mode"])
        if k > 0 and d["solver_ok"] == 1.0:
            phases.append(far)
            assert 1 <= it <= 3
            if far:
                assert it == 1, (k, it)
            elif it < 3:
                assert c.solver.violation <= tol, (k, c.solver.violation)
        u = np.array([cmd[n] for n in m.input_names])
        for _ in range(10):
            x = np.asarray(F(x, u), dtype=float).ravel()
    assert any(phases) and not all(phases)  # both phases were exercised


def test_bad_approach_tolerance_is_rejected_with_the_name():
    """``rti_approach_tolerance`` must be a finite number > 0 and needs
    ``rti_tolerance`` (the tolerance of the final phase)."""
    base = {"input_lower": BOUNDS_LO, "input_upper": BOUNDS_HI, "solver": "rti",
            "rti_steps": 3}
    names = list(BOUNDS_LO)
    with pytest.raises(InputError, match="rti_approach_tolerance = -1.0"):
        NMPCConfig(rti_tolerance=0.002, rti_approach_tolerance=-1.0, **base).validate(names)
    with pytest.raises(InputError, match="rti_approach_tolerance = 0.05 needs rti_tolerance"):
        NMPCConfig(rti_approach_tolerance=0.05, **base).validate(names)
    NMPCConfig(rti_tolerance=0.002, rti_approach_tolerance=0.05, **base).validate(names)


def test_fused_check_is_the_numpy_recovery_and_check():
    """``rti_fused_check``: the new iterate, the largest constraint violation and the
    largest keep-out violation from the one function equal the numpy recovery of the
    step (:meth:`CondensedQP.solve`) and the check of :meth:`RTISolver._step` on it, to
    rounding (1e-12 relative; the products are summed in another order), at 6
    linearisation points of a slack-blocked closed loop of the small ship."""
    from test_nmpc_condensing import _loop

    from controllers.nmpc.solvers import bound_violation

    blocks = {"condensing": "full", "move_blocking": [1, 2, 4, 8, 5],
              "slack_blocking": "all"}
    record: list = []
    _loop(make_controller("rti", **blocks), 20, record)
    c = make_controller("rti", rti_fused_check=True, **blocks)
    cqp, ocp = c.solver.cqp, c.ocp
    rows = ocp.safety_rows
    assert rows.size > 0
    for i in np.linspace(1, len(record) - 1, 6).astype(int):
        z, p = record[i]
        dz, ok, _ = cqp.solve(z, p, warm=False, check=False)
        assert ok
        z_new, viol, keep_out, finite = cqp.check_step()
        ref = z + dz
        g = np.asarray(ocp.g_function(ref, p), dtype=float).ravel()
        assert finite
        np.testing.assert_allclose(z_new, ref, rtol=1e-12, atol=1e-12)
        assert viol == pytest.approx(bound_violation(ocp.lbg, g, ocp.ubg), rel=1e-9, abs=1e-12)
        assert keep_out == pytest.approx(float(np.max(ocp.lbg[rows] - g[rows])), rel=1e-9,
                                         abs=1e-12)


def test_bad_fused_check_is_rejected_with_the_name():
    """``rti_fused_check`` is a bool and needs ``move_blocking`` (the fused QP)."""
    base = {"input_lower": BOUNDS_LO, "input_upper": BOUNDS_HI, "solver": "rti",
            "condensing": "full"}
    names = list(BOUNDS_LO)
    with pytest.raises(InputError, match="rti_fused_check = 'yes'"):
        NMPCConfig(rti_fused_check="yes", move_blocking=[10, 10], **base).validate(names)
    with pytest.raises(InputError, match="rti_fused_check = True needs move_blocking"):
        NMPCConfig(rti_fused_check=True, **base).validate(names)
