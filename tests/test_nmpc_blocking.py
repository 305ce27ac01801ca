"""The fused condensed QP and move blocking of the real-time iteration's step.

With ``compiled`` or ``move_blocking`` the condensed QP of
:class:`controllers.nmpc.condensing.CondensedQP` comes from one CasADi function
(QP data and elimination together); without blocking it must be the QP that the
numpy elimination builds (the reference, itself tested against the sparse QP in
``tests/test_nmpc_condensing.py``). With blocking the step of each input is one
variable per block: the blocked QP is the unblocked one restricted to such steps,
so its solution is feasible for the unblocked QP and costs at least the unblocked
optimum. The small ship and settings are those of ``tests/test_nmpc.py``; the
closed loop is the berthing scenario's seed 1.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_nmpc import BOUNDS_HI, BOUNDS_LO, make_controller
from test_nmpc_condensing import _loop

from controllers.nmpc import NMPCConfig
from controllers.nmpc.condensing import CondensedQP, rti_regularisation
from plants.errors import InputError
from workbench.sim.result_cache import cached_run
from workbench.sim.scenario import load_scenario

BLOCKS = [1, 2, 4, 8, 5]  # horizon 20 of tests/test_nmpc.make_controller


@pytest.fixture(scope="module")
def points():
    """A condensed real-time iteration on the small ship: its controller and the
    linearisation points of 8 of its QPs."""
    c = make_controller("rti", condensing="full")
    record: list = []
    _loop(c, 25, record)
    picks = np.linspace(1, len(record) - 1, 8).astype(int)
    return c, [record[i] for i in picks]


def _qp(c, **change):
    s = c.solver
    return CondensedQP(s.ocp, rti_regularisation(s.ocp, s.cfg),
                       dataclasses.replace(s.cfg, **change))


def _objective(q, w):
    return 0.5 * w @ q.H @ w + q._q_in["g"] @ w


def _assert_feasible_and_no_better(ref, z, p, dz):
    """The step ``dz`` satisfies the unblocked condensed QP ``ref``'s constraints and
    bounds to 1e-8 and costs in it at least its optimum (less 1e-9 relative)."""
    dz_r, ok_r, _ = ref.solve(z, p, warm=False)
    assert ok_r
    w = dz[ref.W]
    ref.build(z, p)
    q = ref._q_in
    a = ref.A @ w
    assert float(np.max(np.concatenate([q["lba"] - a, a - q["uba"], q["lbx"] - w,
                                        w - q["ubx"]]))) <= 1e-8
    f_blk, f_opt = _objective(ref, w), _objective(ref, dz_r[ref.W])
    assert f_blk >= f_opt - 1e-9 * max(1.0, abs(f_opt))


def test_fused_qp_equals_the_numpy_condensed_qp(points):
    """Unblocked (``move_blocking`` of one stage per block), the fused function's
    Hessian, gradient, constraint matrix, bounds and state map ``G``, ``c`` equal the
    numpy elimination's to 1e-12 relative to each array's largest entry (rounding;
    measured 2e-15 absolute on the berthing scenario), and so do the steps (1e-9)."""
    c, pts = points
    ref = c.solver.cqp
    fused = _qp(c, move_blocking=[1] * c.cfg.horizon)
    assert fused.fused and not ref.fused
    assert (fused.nw, fused.na) == (ref.nw, ref.na)
    for z, p in pts:
        fused.build(z, p)
        ref.build(z, p)
        for a, b in ((fused.H, ref.H), (fused.A, ref.A), (fused.G, ref.G), (fused.c, ref.c),
                     *((fused._q_in[k], ref._q_in[k]) for k in
                       ("g", "lba", "uba", "lbx", "ubx"))):
            fin = np.isfinite(b)
            assert np.array_equal(fin, np.isfinite(a))
            scale = max(float(np.max(np.abs(b[fin]), initial=0.0)), 1e-300)
            assert float(np.max(np.abs(a[fin] - b[fin]), initial=0.0)) <= 1e-12 * scale
        dz_f, ok_f, _ = fused.solve(z, p, warm=False)
        dz_r, ok_r, _ = ref.solve(z, p, warm=False)
        assert ok_f and ok_r
        assert float(np.max(np.abs(dz_f - dz_r))) <= 1e-9


def test_blocked_step_is_the_unblocked_qp_restricted(points):
    """With ``move_blocking`` [1, 2, 4, 8, 5]: the step of every input is the same
    over the stages of a block (invariant), it satisfies the unblocked condensed
    QP's constraints and bounds to 1e-8, and its cost in that QP is at least the
    unblocked optimum (less 1e-9 relative; optimality of the reference). The QP has
    one input step per block instead of per stage and leaves out the rate rows
    inside the blocks."""
    c, pts = points
    ref = c.solver.cqp
    blk = _qp(c, move_blocking=BLOCKS)
    nu = c.model.nu
    assert blk.nw == ref.nw - nu * (c.cfg.horizon - len(BLOCKS))
    n_rate = int(np.isfinite(c._rate).sum())
    assert blk.na == ref.na - n_rate * (c.cfg.horizon - len(BLOCKS))
    lay = c.solver.ocp.zlay
    stage_block = np.repeat(np.arange(len(BLOCKS)), BLOCKS)
    for z, p in pts:
        dz, ok, viol = blk.solve(z, p, warm=False)
        assert ok and viol <= 1e-8
        du = np.array([dz[lay["u", k]] for k in range(c.cfg.horizon)])
        for b in range(len(BLOCKS)):
            rows = du[stage_block == b]
            assert float(np.max(np.abs(rows - rows[0]))) <= 1e-12
        _assert_feasible_and_no_better(ref, z, p, dz)


def test_slack_blocked_step_is_the_unblocked_qp_restricted(points):
    """With ``move_blocking`` [1, 2, 4, 8, 5] and ``slack_blocking = "all"``: the value
    (plan plus step) of every speed and margin slack is the same over the stages of a
    block (invariant, 1e-12), the step satisfies the unblocked condensed QP's
    constraints and bounds to 1e-8, and its cost in that QP is at least the unblocked
    optimum (less 1e-9 relative; optimality of the reference). The QP has one
    variable per slack and block instead of per stage."""
    c, pts = points
    ref = c.solver.cqp
    blk = _qp(c, move_blocking=BLOCKS)
    sblk = _qp(c, move_blocking=BLOCKS, slack_blocking="all")
    lay = c.solver.ocp.zlay
    H = c.cfg.horizon
    n_sl = lay.length(("s_speed", 0)) + lay.length(("s_margin", 0))
    assert sblk.nw == blk.nw - n_sl * (H - len(BLOCKS))
    assert sblk.na == blk.na
    stage_block = np.repeat(np.arange(len(BLOCKS)), BLOCKS)
    for z, p in pts:
        dz, ok, viol = sblk.solve(z, p, warm=False)
        assert ok and viol <= 1e-8
        zn = z + dz
        for name in ("s_speed", "s_margin"):
            val = np.array([zn[lay[name, k]] for k in range(H)])
            for b in range(len(BLOCKS)):
                rows = val[stage_block == b]
                assert float(np.max(np.abs(rows - rows[0]))) <= 1e-12
        _assert_feasible_and_no_better(ref, z, p, dz)


def test_bad_slack_blocking_is_rejected_with_the_name():
    """An unknown mode, and slack blocking without move blocking: InputError naming
    ``slack_blocking``."""
    base = {"input_lower": BOUNDS_LO, "input_upper": BOUNDS_HI, "horizon": 10,
            "solver": "rti", "condensing": "full"}
    names = list(BOUNDS_LO)
    with pytest.raises(InputError, match="slack_blocking = 'margin'"):
        NMPCConfig(move_blocking=[5, 5], slack_blocking="margin", **base).validate(names)
    with pytest.raises(InputError, match="slack_blocking = 'all' needs move_blocking"):
        NMPCConfig(slack_blocking="all", **base).validate(names)


def test_bad_move_blocking_is_rejected_with_the_name():
    """Blocks that do not sum to the horizon, a block of 0, and blocking without
    condensing: InputError naming ``move_blocking``."""
    base = {"input_lower": BOUNDS_LO, "input_upper": BOUNDS_HI, "horizon": 10,
            "solver": "rti"}
    names = list(BOUNDS_LO)
    with pytest.raises(InputError, match="move_blocking = \\[1, 2\\]"):
        NMPCConfig(condensing="full", move_blocking=[1, 2], **base).validate(names)
    with pytest.raises(InputError, match="move_blocking = \\[0, 10\\]"):
        NMPCConfig(condensing="full", move_blocking=[0, 10], **base).validate(names)
    with pytest.raises(InputError, match="needs condensing = 'full'"):
        NMPCConfig(move_blocking=[5, 5], **base).validate(names)


def _assert_berths(r):
    """The berthing targets: final position within 0.06 m (0.02 L) and heading within
    2 deg, no contact, no safe stop, the hull outside the quay."""
    m = r.metrics
    assert r.status == "ok"
    assert m["final_position_error_m"] <= 0.06
    assert m["final_heading_error_deg"] <= 2.0
    assert not m["contact"] and m["fallback_stop"] == 0
    assert m["min_quay_clearance_m"] > 0.0


def test_blocked_rti_berths_seed_1():
    """``esso-berthing-nmpc``, seed 1, the real-time scheme with condensed QPs and
    ``move_blocking = [1, 2, 4, 8]`` (the QP data in CasADi's virtual machine: the
    same QP as the compiled scheme of ``benchmarks/rti_berthing.py``, whose seeds
    1-10 are in ``docs/rti_berthing_blocked.md``): the berthing targets, final
    position within 0.06 m and heading within 2 deg, no contact, no safe stop
    (measured: 0.027 m, 0.62 deg, clearance 0.059 m)."""
    sc = load_scenario("esso-berthing-nmpc").with_overrides({
        "controller.solver": "rti", "controller.condensing": "full",
        "controller.move_blocking": [1, 2, 4, 8]})
    _assert_berths(cached_run(sc, seed=1))


def test_slack_blocked_rti_berths_seed_1():
    """``esso-berthing-nmpc``, seed 1, the blocked scheme with ``slack_blocking =
    "all"`` (QP data in CasADi's virtual machine; seeds 1-10 of the compiled scheme in
    ``docs/rti_berthing_slack_blocked.md``, where seed 2 misses the position target):
    the berthing targets, final position within 0.06 m and heading within 2 deg, no
    contact, no safe stop (measured: 0.034 m, 0.67 deg, clearance 0.042 m)."""
    sc = load_scenario("esso-berthing-nmpc").with_overrides({
        "controller.solver": "rti", "controller.condensing": "full",
        "controller.move_blocking": [1, 2, 4, 8], "controller.slack_blocking": "all"})
    _assert_berths(cached_run(sc, seed=1))
