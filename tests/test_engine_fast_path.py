"""The engine's fast path for its own parts gives the log of the objects path, bit for bit.

The workbench's own sensors, observers, controllers and actuators run in the tick
loop on plain floats with their estimates and diagnostics written in blocks; the
same parts handed over as objects (``parts=``, the path of a user's objects) are
called exactly as before, with every log row written as the tick runs. Same arithmetic in the same order, so the invariant is
identity of every logged array (NaN where NaN) and of every metric.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from workbench.dynamics.actuators import Actuators, ActuatorSpec
from workbench.sim import compiled_los, compiled_tick
from workbench.sim.engine import build, execute, run
from workbench.sim.scenario import load_scenario


def _same_runs(scenario: str, duration: float) -> None:
    sc = load_scenario(scenario).with_overrides({"scenario.duration": duration})
    fast_cl = build(sc)
    fast = execute(fast_cl)
    assert fast_cl.tick_path == "fast"
    cl = build(sc)
    slow = run(sc, parts={"plant": cl.plant, "controller": cl.controller,
                          "observer": cl.observer})
    assert fast.status == slow.status == "ok"
    # every estimate was finite and reached the controller (a broken fast path that fed
    # NaN inputs or states to the observer would hold every command instead)
    assert fast.metrics["controller_held_samples"] == 0
    a, b = fast.log, slow.log
    assert a.n_valid == b.n_valid
    for arr_a, arr_b in ((a.X, b.X), (a.U_cmd, b.U_cmd), (a.U_act, b.U_act)):
        assert arr_a.tobytes() == arr_b.tobytes()
    assert sorted(a.data) == sorted(b.data)
    for key in a.data:  # every series, NaN pattern included
        assert a.data[key].tobytes() == b.data[key].tobytes(), key
    for key, val in fast.metrics.items():
        other = slow.metrics[key]
        assert val == other or (isinstance(val, float) and math.isnan(val)
                                and math.isnan(other)), key


@pytest.mark.parametrize("scenario,duration", [
    ("cargo-nomoto2-heading", 120.0),          # heading + rot sensors, direct, heading PID
    ("kvlcc2-los-gnss-ekf", 30.0),             # GNSS/heading EKF, LOS path follower
    ("supply-dp-station-keeping", 20.0),       # waves, wind sensor, passive DP, DP PID
])
def test_fast_path_equals_objects_path(scenario: str, duration: float,
                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """Invariant: the two paths give identical logs and metrics (the compiled ticks,
    which would take the own parts of some of these loops, held off)."""
    monkeypatch.setattr(compiled_tick, "run", lambda *args: None)
    monkeypatch.setattr(compiled_los, "run", lambda *args: None)
    _same_runs(scenario, duration)


def test_update_rows_equals_update() -> None:
    """Invariant: the actuators on rows of floats give the values of the array path
    (dead time, saturation, lag and rate limit exercised on a random command)."""
    specs = [ActuatorSpec("delta", 5, -0.6, 0.6, 0.04, 0.0),
             ActuatorSpec("n", 2, 0.0, 2.0, math.inf, 3.0)]
    cmd = np.random.default_rng(3).normal(size=(400, 2))
    a = Actuators(specs, 0.1, [0.1, 1.0])
    b = Actuators(specs, 0.1, [0.1, 1.0])
    ref = a.respond(cmd)
    rows = cmd.tolist()
    got = np.array([b.update_rows(k, rows) for k in range(cmd.shape[0])])
    assert got.tobytes() == ref.tobytes()


def test_build_then_execute_runs_the_loop_run_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    """Invariant: ``execute(build(sc, seed))`` gives the log of ``run(sc, seed)`` bit for
    bit, also for a part fitted by least squares while it is built (the berthing NMPC's
    reduced embedded model: with the factory's 20000 points its least-squares round-off
    depends on the BLAS thread count, so both paths build it with the thread pools
    pinned; an unpinned build ended this log differently). The fits are made afresh (an
    empty store) and the loop runs 2 s (one controller sample)."""
    from workbench.sim.factories import berthing_nmpc as factory

    monkeypatch.setattr(factory, "_FITS", factory.BoundedCache(8))
    sc = load_scenario("esso-berthing-nmpc").with_overrides({"scenario.duration": 2.0})
    a = execute(build(sc, seed=3)).log
    b = run(sc, seed=3).log
    assert a.n_valid == b.n_valid and sorted(a.data) == sorted(b.data)
    assert a.X.tobytes() == b.X.tobytes() and a.U_cmd.tobytes() == b.U_cmd.tobytes()
    for key in a.data:
        if "time" not in key and "cpu" not in key:  # solve times are machine figures
            assert a.data[key].tobytes() == b.data[key].tobytes(), key


@pytest.mark.parametrize("scenario", ["kvlcc2-heading-autopilot", "cargo-nomoto2-heading"])
def test_every_path_starts_the_observer_from_the_plants_initial_estimate(
        scenario: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Definition of ``Plant.initial_estimate``: the navigation states of the initial
    state by name, and for a plant without a ``u`` state (the Nomoto cargo ship)
    ``u = U0`` (its ``nav``) and ``v = 0``. Invariant: the compiled tick (with the
    scenario's observer or the built-in one handed in) and the engine's object path (a
    user's subclass handed in) reset the observer with exactly that."""
    from observers.direct import DirectObserver

    sc = load_scenario(scenario).with_overrides({"scenario.duration": 1.0})
    cl = build(sc)
    plant, x0 = cl.plant, cl.x0
    nav = [n for n in ("x", "y", "psi", "u", "v", "r") if n in plant.state_names]
    expected = {n: float(x0[plant.state_index(n)]) for n in nav}
    if "u" not in nav:
        expected |= {"u": float(plant.p["U0"]), "v": 0.0}
    assert plant.initial_estimate(x0) == expected
    assert compiled_tick.initial_estimate(cl) == expected
    seen: list[dict[str, float]] = []
    reset = DirectObserver.reset

    def recording(self: DirectObserver, initial: dict[str, float]) -> None:
        seen.append(dict(initial))
        reset(self, initial)

    monkeypatch.setattr(DirectObserver, "reset", recording)

    class Mine(DirectObserver):
        """A user's subclass (same law)."""

    given = build(sc, parts={"observer": build(sc).observer})
    mine = Mine()
    mine.__dict__.update(vars(build(sc).observer))
    objects = build(sc, parts={"observer": mine})
    for loop, path in ((cl, "compiled"), (given, "compiled"), (objects, "objects")):
        seen.clear()
        execute(loop)
        assert loop.tick_path == path
        # the first reset of the run (the compiled tick leaves its final estimate after)
        assert seen[0] == expected, path
