"""The compiled LOS + GNSS/heading EKF tick (:mod:`workbench.sim.compiled_los`) gives
the log of the Python path.

Same arithmetic in the same order (the heading EKF's prediction too: plain sums in
Python, the same sums in C), so the invariant is identity: every logged array bit for
bit, every metric and the parts' state after the run, on the scenario's loop through a
wheel-over, its arc and a switch, with the parts built by the scenario's factories or
handed in as objects. The tests also pin which path a run takes (user objects keep the
Python path, and their law is the one run) and that a run the compiled tick cannot
finish is the Python path's.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
from run_identity import as_objects, identical_runs, same_state

from workbench.sim import compiled_los, compiled_tick, engine
from workbench.sim.engine import build
from workbench.sim.scenario import load_scenario


def _scenario(**more: Any) -> Any:
    # the scenario's loop from 1000 m before its first corner: wheel-over, the 45 deg
    # arc and the switch to the second leg within 120 s
    return load_scenario("kvlcc2-los-gnss-ekf").with_overrides(
        {"scenario.duration": 120.0, "ship.initial": {"x": 4000.0}, **more})


def _python_run(sc: Any, monkeypatch: pytest.MonkeyPatch) -> tuple[Any, Any]:
    with monkeypatch.context() as m:
        m.setattr(compiled_los, "run", lambda *args: None)
        cl = build(sc)
        return cl, engine.execute(cl)


def _fillet(sc: Any, over: dict[str, Any]) -> Any:
    """The scenario with its fillet keys replaced by ``over``."""
    import copy

    sc = copy.deepcopy(sc)
    for k in ("turn_radius", "wheel_over_lead", "turn_rate_ramp", "min_turn_radius",
              "fillet_rudder_fraction", "fillet_ramp"):
        sc.data["controller"].pop(k, None)
    return sc.with_overrides(over)


#: the fillets run: the scenario's (from the turning test, one ramp per corner from the
#: test's course curvature), the tuned one it replaced (one lead and ramp, no drift
#: lead) and the turning test's with the yaw-rate ramp (per-corner leads, one ramp)
FILLETS = {"scenario": None,
           "tuned": {"controller.turn_radius": 615.0, "controller.wheel_over_lead": 525.0,
                     "controller.turn_rate_ramp": 200.0, "controller.min_turn_radius": 887.0},
           "turning-test": {"controller.fillet_rudder_fraction": 0.625}}


@pytest.mark.parametrize("fillet", list(FILLETS))
def test_compiled_equals_python_path_bit_for_bit(monkeypatch: pytest.MonkeyPatch,
                                                 fillet: str) -> None:
    """Invariant: the compiled tick's log and metrics are the Python fast path's, every
    array bit for bit (NaN where NaN), and the parts are left in the same state; with
    the scenario's fillet (per-corner leads and ramps, the drift lead on the course
    rate), the tuned one it replaced and the turning test's with the yaw-rate ramp."""
    over = FILLETS[fillet]
    sc = _scenario() if over is None else _fillet(_scenario(), over)
    if fillet == "scenario":
        assert len(set(build(sc).controller.wpm.ramps)) == 4
    if fillet != "tuned":
        assert build(sc).controller.drift_lead is not None
    else:
        assert build(sc).controller.drift_lead is None
    cl = build(sc)
    fast = engine.execute(cl)
    ref_cl, ref = _python_run(sc, monkeypatch)
    assert cl.tick_path == "compiled" and ref_cl.tick_path == "fast"
    assert fast.status == ref.status == "ok"
    assert fast.metrics["controller_held_samples"] == 0
    a = fast.log
    assert a.n_valid == len(a.X)  # the whole log is compared below
    seg = a.series("diag.segment")
    assert seg[0] == 0.0 and seg[-1] == 1.0 and a.series("diag.switched").sum() == 1.0
    assert a.series("diag.turn").max() == 1.0  # the arc was flown
    identical_runs(fast, ref)
    for name in ("gnss", "heading"):
        obs, ref_obs = getattr(cl.observer, name), getattr(ref_cl.observer, name)
        assert obs.x.tobytes() == ref_obs.x.tobytes() and obs.P.tobytes() == ref_obs.P.tobytes()
        assert obs.innovation_gate.gated == ref_obs.innovation_gate.gated
    assert cl.controller.wpm.k == ref_cl.controller.wpm.k == 1
    assert cl.actuators.a.tobytes() == ref_cl.actuators.a.tobytes()
    # every attribute of the parts (the follower's LOS observer, rate limit, drift lead
    # and autopilot, the filters' NIS logs, residual and gates)
    for part, ref_part in ((cl.controller, ref_cl.controller), (cl.observer, ref_cl.observer),
                           (cl.actuators, ref_cl.actuators)):
        same_state(part, ref_part)


def test_builtin_objects_take_the_compiled_tick_with_the_object_paths_results(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Invariant: the bench case's loop (``closed-loop-kvlcc2-los-gnss-ekf-objects``: the
    scenario's plant, path follower and GNSS/heading EKF handed in as objects; here the
    120 s through a wheel-over, its arc and a switch) runs compiled and gives the object
    path's log, metrics and the parts' end state bit for bit. The objects had run a loop
    before: both paths reset them, so they start alike."""
    sc = _scenario()
    used = build(sc)
    engine.execute(used)  # parts that carry the state of an earlier run
    cl = as_objects(sc, controller=used.controller, observer=used.observer)
    assert compiled_los.not_covered(cl) is None
    res = engine.execute(cl)
    with monkeypatch.context() as m:
        m.setattr(compiled_los, "run", lambda *args: None)
        ref_cl = as_objects(sc)
        ref = engine.execute(ref_cl)
    assert cl.tick_path == "compiled" and ref_cl.tick_path == "objects"
    assert res.status == ref.status == "ok" and res.metrics["controller_held_samples"] == 0
    a = res.log
    assert a.n_valid == len(a.X) and a.series("diag.switched").sum() == 1.0
    identical_runs(res, ref)
    # the state compared below is a run's (the filters updated, the LOS observer stepped)
    assert cl.observer.gnss.nis_log and math.isfinite(cl.controller.observer._a)
    for part, ref_part in ((cl.controller, ref_cl.controller), (cl.observer, ref_cl.observer),
                           (cl.actuators, ref_cl.actuators)):
        same_state(part, ref_part)


def test_user_objects_keep_the_python_path_and_their_law() -> None:
    """A path follower whose autopilot has ``step`` replaced on the instance (a nested
    part) takes the object path, and its law is the one run: the rudder commanded
    amidships throughout (the built-in autopilot steers into the turn); a subclass of the
    observer and a gate shared by the two filters are refused too, each named."""
    from observers.gnss_ekf import GNSSHeadingObserver

    sc = _scenario(**{"scenario.duration": 20.0})
    follower = build(sc).controller
    follower.autopilot.step = lambda t, estimate, reference: {"delta": 0.0}
    cl = as_objects(sc, controller=follower)
    assert compiled_los.not_covered(cl) == "autopilot with 'step' replaced on the instance"
    res = engine.execute(cl)
    assert cl.tick_path == "objects" and res.status == "ok"
    i = cl.plant.input_index("delta")
    assert not res.log.U_cmd[:, i].any()
    assert engine.execute(build(sc)).log.U_cmd[:, i].any()

    class Mine(GNSSHeadingObserver):
        """A user's subclass (same law)."""

    base = build(sc).observer
    assert compiled_los.not_covered(as_objects(sc, observer=Mine(base.gnss, base.heading))) \
        == "observer 'Mine'"
    # [observer] gate_probability gives both filters one gate: its count of drops is both
    # filters' (the compiled tick counts them per filter), so the Python path runs it
    shared = build(sc.with_overrides({"observer.gate_probability": 0.999}))
    assert compiled_los.not_covered(shared) == "one innovation gate shared by the two filters"


def test_uncovered_loops_take_the_python_paths() -> None:
    """The compiled LOS tick only for the built-in parts it covers (built or handed in as
    objects), each refusal named."""
    sc = load_scenario("kvlcc2-los-gnss-ekf").with_overrides({"scenario.duration": 2.0})
    base = build(sc)
    assert compiled_los.not_covered(base) is None
    assert compiled_tick.not_covered(base) == "controller 'los'"
    objs = build(sc, parts={"controller": base.controller})
    assert compiled_los.not_covered(objs) is None
    engine.execute(objs)
    assert objs.tick_path == "compiled"
    late = build(sc.with_overrides({"sensors.gnss.latency": 0.2}))
    assert compiled_los.not_covered(late) == "a gnss latency or wave-frequency motion"
    engine.execute(late)
    assert late.tick_path == "fast"
    ilos = build(sc.with_overrides({"controller.guidance": "ilos", "controller.kappa": 0.01}))
    assert compiled_los.not_covered(ilos) == \
        "a guidance law other than LOS with its LOS observer"
    slow = build(sc.with_overrides({"controller.rate_hz": 2.0}))
    assert compiled_los.not_covered(slow) is not None
    pid = build(load_scenario("cargo-nomoto2-heading").with_overrides(
        {"scenario.duration": 2.0}))
    assert compiled_los.not_covered(pid) == "controller 'heading-pid'"


def test_diverging_run_is_stopped_as_by_the_python_path(monkeypatch: pytest.MonkeyPatch
                                                         ) -> None:
    """A run that leaves the state bounds is handed to the Python path, which stops it
    with its diagnostic: same status, message and valid length as the Python path alone
    (bounds narrowed below the yaw rate of the turn, for both paths alike)."""
    real = engine._state_limits

    def narrow(plant: Any) -> Any:
        lo, hi = real(plant)
        hi = hi.copy()
        hi[plant.state_index("r")] = 2e-3  # rad/s: passed in the 45 deg turn
        return lo, hi

    monkeypatch.setattr(engine, "_state_limits", narrow)
    sc = _scenario()
    cl = build(sc)
    fast = engine.execute(cl)
    ref_cl, ref = _python_run(sc, monkeypatch)
    assert fast.status == ref.status == "diverged" and cl.tick_path == "fast"
    assert fast.message == ref.message and fast.log.n_valid == ref.log.n_valid


def test_lost_filter_is_left_to_the_python_path(monkeypatch: pytest.MonkeyPatch) -> None:
    """A run in which a filter's gate re-initialises it (Fossen's mariner case: the GNSS
    EKF's fifth drop in a row at 211.5 s) is covered, but finished on the Python path:
    the fast path's log, its re-initialisation counted."""
    sc = load_scenario("mariner-los-fossen2022").with_overrides({"scenario.duration": 215.0})
    cl = build(sc)
    assert compiled_los.not_covered(cl) is None
    res = engine.execute(cl)
    ref_cl, ref = _python_run(sc, monkeypatch)
    assert cl.tick_path == ref_cl.tick_path == "fast"
    assert res.log.series("obs.meas_reinitialised")[-1] >= 1.0
    assert res.log.X.tobytes() == ref.log.X.tobytes()


def test_values_and_matrices_of_another_kind_take_the_python_path() -> None:
    """The compiled LOS tick is written for the filters' own measurement matrices and reads
    plain numbers and float64 matrices: a heading EKF whose rate-of-turn row is changed in
    place (no gyro bias), a scalar where a 1 x 1 noise matrix is expected, or a
    ``numpy.float32`` lookahead sends the run to the object path (which runs them as
    given) instead of a compiled run that would ignore or round them."""
    import numpy as np

    sc = _scenario(**{"scenario.duration": 20.0})
    obs = build(sc).observer
    obs.heading._H["rot"][0, 2] = 0.0
    cl = as_objects(sc, observer=obs)
    assert engine.execute(cl).status == "ok" and cl.tick_path == "objects"
    obs = build(sc).observer
    obs.heading.R_rot = float(obs.heading.R_rot[0, 0])
    cl = as_objects(sc, observer=obs)
    assert engine.execute(cl).status == "ok" and cl.tick_path == "objects"
    follower = build(sc).controller
    follower.guidance.delta = np.float32(follower.guidance.delta)
    cl = as_objects(sc, controller=follower)
    assert engine.execute(cl).status == "ok" and cl.tick_path == "objects"
