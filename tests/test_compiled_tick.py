"""The compiled tick (:mod:`workbench.sim.compiled_tick`) gives the log of the Python path.

The built-in heading loop (heading and rate-of-turn sensors, direct observer, heading
PID, actuators, RK4) runs many ticks per call in generated C, whether the scenario's
factories built the parts or they were handed in as objects; the same parts on the
engine's object path (the compiled tick held off) run one Python call per part and
tick. Same arithmetic in the same order, so the invariant is identity: every logged
array bit for bit (NaN where NaN), every metric (the module states the one exception, a
negative zero selected by a branch, which these runs do not meet) and the parts' state
after the run. The tests also pin which path a run takes: user objects (a subclass, a
method replaced on the instance) keep the object path, and their law is the one run.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
from run_identity import as_objects, identical_runs, same_state

from controllers.heading_pid import HeadingPID
from workbench.sim import compiled_los, compiled_tick, engine
from workbench.sim.engine import build
from workbench.sim.scenario import load_scenario


def _object_path(sc: Any) -> tuple[Any, Any]:
    """``sc`` with its parts as objects on the engine's object path (compiled held off)."""
    with pytest.MonkeyPatch.context() as m:
        m.setattr(compiled_tick, "run", lambda *args: None)
        m.setattr(compiled_los, "run", lambda *args: None)
        cl = as_objects(sc)
        res = engine.execute(cl)
    assert cl.tick_path == "objects"
    return cl, res


def _runs(scenario: str, overrides: dict[str, Any]) -> tuple[Any, Any]:
    sc = load_scenario(scenario).with_overrides(overrides)
    cl = build(sc)
    fast = engine.execute(cl)
    return (cl, fast), _object_path(sc)[1]


@pytest.mark.parametrize("scenario,overrides", [
    # the bench case's loop: MMG KVLCC2, gusty wind, heading bias, GNSS with latency and
    # lever arm, log and wind sensors (read afterwards), 0.5 s rudder dead time
    ("kvlcc2-heading-autopilot", {"scenario.duration": 130.0}),
    # Nomoto cargo ship, heading and rate-of-turn only
    ("cargo-nomoto2-heading", {"scenario.duration": 120.0}),
    # a controller slower than the tick (the observer at the tick), no filter, a rudder
    # lag, a slower steering gear, a quantised heading with an outage
    ("cargo-nomoto2-heading", {"scenario.duration": 90.0, "controller.rate_hz": 2.0,
                               "observer.rate_hz": 10.0, "controller.Tf": 0.0,
                               "actuators.rudder.lag": 1.5, "actuators.rudder.rate": 1.0,
                               "sensors.heading.quantisation": 0.1,
                               "sensors.heading.outages": [[20.0, 30.0]]}),
])
def test_compiled_equals_objects_path(scenario: str, overrides: dict[str, Any]) -> None:
    """Invariant: the compiled tick and the object path give identical logs and metrics,
    and the compiled path is the one the built-in parts took."""
    (cl, fast), slow = _runs(scenario, overrides)
    assert cl.tick_path == "compiled"
    assert fast.status == "ok" and fast.metrics["controller_held_samples"] == 0
    identical_runs(fast, slow)


def test_builtin_objects_take_the_compiled_tick_with_the_object_paths_results() -> None:
    """Invariant: the bench case's loop (``closed-loop-kvlcc2-10hz-objects``: the
    scenario's plant, heading PID and direct observer handed in as objects, 60 s) runs
    compiled and gives the object path's log, metrics and the parts' end state (the
    PID's integrator, hold, filter states and factor, last sample; the observer's
    estimate; the actuators) bit for bit. The objects had run a loop before: both paths
    reset them, so they start alike."""
    sc = load_scenario("kvlcc2-heading-autopilot").with_overrides({"scenario.duration": 60.0})
    used = build(sc)
    engine.execute(used)  # parts that carry the state of an earlier run
    cl = as_objects(sc, controller=used.controller, observer=used.observer)
    assert compiled_tick.not_covered(cl) is None
    res = engine.execute(cl)
    assert cl.tick_path == "compiled" and res.status == "ok"
    ref_cl, ref = _object_path(sc)
    identical_runs(res, ref)
    assert cl.controller._rf is not None and math.isfinite(cl.controller._a_dt)  # filtered
    for part, ref_part in ((cl.controller, ref_cl.controller), (cl.observer, ref_cl.observer),
                           (cl.actuators, ref_cl.actuators)):
        same_state(part, ref_part)


class _Amidships(HeadingPID):
    """A user's subclass of the built-in PID: its own law, the rudder amidships."""

    def step(self, t: float, estimate: Any, reference: Any) -> dict[str, float]:
        self.samples = getattr(self, "samples", 0) + 1
        return {"delta": 0.0}


def test_user_objects_keep_the_object_path_and_their_law() -> None:
    """A subclass of the built-in PID and a built-in PID with ``step`` replaced on the
    instance take the object path (named by ``not_covered``), and the law they run is
    theirs: the rudder commanded amidships at every one of the 101 samples of 10 s at
    10 Hz (the built-in law would turn the ship)."""
    sc = load_scenario("kvlcc2-heading-autopilot").with_overrides({"scenario.duration": 10.0})
    base = build(sc)
    sub = _Amidships.__new__(_Amidships)
    sub.__dict__.update(vars(base.controller))
    calls: list[float] = []

    def amidships(t: float, estimate: Any, reference: Any) -> dict[str, float]:
        calls.append(t)
        return {"delta": 0.0}

    patched = build(sc).controller
    patched.step = amidships
    i = base.plant.input_index("delta")
    for obj, reason in ((sub, "controller '_Amidships'"),
                        (patched, "controller with 'step' replaced on the instance")):
        cl = as_objects(sc, controller=obj)
        assert compiled_tick.not_covered(cl) == reason
        res = engine.execute(cl)
        assert cl.tick_path == "objects" and res.status == "ok"
        assert not res.log.U_cmd[:, i].any()
    assert len(calls) == 101 and cl.controller is not patched  # the run's own copy
    assert engine.execute(build(sc)).log.U_cmd[:, i].any()  # the built-in law steers
    # class data replaced on the instance (the channels it reads): refused alike
    obs = build(sc).observer
    obs.measurements = ("heading",)
    assert compiled_tick.not_covered(as_objects(sc, observer=obs)) == \
        "observer with 'measurements' replaced on the instance"


def test_user_objects_and_uncovered_parts_take_the_python_paths() -> None:
    """The compiled path only for the built-in parts it covers: a built-in object given
    as a part takes it too, the LOS/EKF and DP loops the Python fast path (each named by
    :func:`~workbench.sim.compiled_tick.not_covered`)."""
    sc = load_scenario("cargo-nomoto2-heading").with_overrides({"scenario.duration": 5.0})
    base = build(sc)
    objs = build(sc, parts={"controller": base.controller})
    assert compiled_tick.not_covered(objs) is None
    engine.execute(objs)
    assert objs.tick_path == "compiled"
    for name, reason, path in (
            # the LOS/EKF loop has its own compiled tick (workbench.sim.compiled_los)
            ("kvlcc2-los-gnss-ekf", "controller 'los'", "compiled"),
            ("supply-dp-station-keeping", "controller 'dp-pid'", "fast")):
        cl = build(load_scenario(name).with_overrides({"scenario.duration": 2.0}))
        assert compiled_tick.not_covered(cl) == reason
        engine.execute(cl)
        assert cl.tick_path == path
    late = build(sc.with_overrides({"sensors.heading.latency": 0.2}))
    assert compiled_tick.not_covered(late) == "a heading latency"
    engine.execute(late)
    assert late.tick_path == "fast"


def test_diverging_run_is_stopped_as_by_the_python_path(monkeypatch: pytest.MonkeyPatch
                                                         ) -> None:
    """A run that leaves the state bounds is handed to the ordinary path, which stops it
    with its diagnostic: same status, message and log as the object path (bounds
    narrowed below the surge speed the ship reaches, for both paths alike)."""
    real = engine._state_limits

    def narrow(plant: Any) -> Any:
        lo, hi = real(plant)
        hi = hi.copy()
        hi[plant.state_index("r")] = 1e-3  # rad/s: passed in the 20 deg turn
        return lo, hi

    monkeypatch.setattr(engine, "_state_limits", narrow)
    (cl, fast), slow = _runs("cargo-nomoto2-heading", {"scenario.duration": 120.0})
    assert fast.status == "diverged" and cl.tick_path == "fast"
    identical_runs(fast, slow)


def test_values_of_another_kind_take_the_object_path_with_its_results() -> None:
    """A setting the compiled tick would read as float but the Python path computes with
    as given (a ``numpy.float32`` gain, a ``float32`` filter time) sends the run to the
    object path: its logs and metrics are that path's bit for bit (the compiled tick would
    round the gain to float64 and differ at 1e-9). A string tracking time gives the object
    path's error, not a compiled run that converted it."""
    import numpy as np

    sc = load_scenario("kvlcc2-heading-autopilot").with_overrides({"scenario.duration": 30.0})
    for name in ("Kp", "Tf"):
        pid = build(sc).controller
        setattr(pid, name, np.float32(getattr(pid, name)))
        cl = as_objects(sc, controller=pid)
        res = engine.execute(cl)
        assert cl.tick_path == "objects", name
        with pytest.MonkeyPatch.context() as m:
            m.setattr(compiled_tick, "run", lambda *args: None)
            pid2 = build(sc).controller
            setattr(pid2, name, np.float32(getattr(pid2, name)))
            ref = engine.execute(as_objects(sc, controller=pid2))
        identical_runs(res, ref)
    pid = build(sc).controller
    pid.tracking_time = "100"
    cl = as_objects(sc, controller=pid)
    res = engine.execute(cl)
    assert cl.tick_path == "objects" and res.status == "error"
