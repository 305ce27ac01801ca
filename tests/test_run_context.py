"""Metrics read the run that happened: the plant object that ran and the limits applied.

Each per-ship metric of a run with a user plant (limits changed on the plant
object) is checked against an independent computation from the run's log with
the changed limits; the ship registered under the same name has other limits,
so a metric that looked the ship up again by name would report another number
(for the 20 deg rudder: 0 % saturation instead of the 38 % of the log).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import workbench as wb
from plants.geometry import Quay
from workbench.sim.metrics.berthing import berthing
from workbench.sim.metrics.context import RunContext, TargetInfo


def test_user_plant_rudder_limit_is_the_limit_scored():
    """KVLCC2 object with a 20 deg rudder (the registry's: 35 deg) on the LOS route.

    Reference: the share of logged ticks with |act.delta| >= 20 deg - 1e-6 rad,
    computed here from the log; and the run really saturates (a level above 20 %
    on the first 45 deg turn, which 20 deg of rudder cannot fly on the 615 m arc of the
    fixed fillet set here: the scenario's own fillet, derived from the turning test of
    the plant that runs, would widen its arcs for the smaller rudder).
    """
    import copy

    plant = wb.load_ship("kvlcc2")
    plant.p["delta_max"] = math.radians(20.0)
    sc = copy.deepcopy(wb.load_scenario("kvlcc2-los-gnss-ekf"))
    for k in ("fillet_rudder_fraction", "fillet_ramp"):
        sc.data["controller"].pop(k, None)
    sc = sc.with_overrides({"controller.turn_radius": 615.0,
                            "controller.wheel_over_lead": 525.0,
                            "controller.turn_rate_ramp": 200.0,
                            "controller.min_turn_radius": 887.0})
    res = wb.run(sc, plant=plant, duration=800.0, progress=False,
                 actuators=[wb.Actuator("rudder", dead_time=0.5, rate=2.32)])
    assert res.status == "ok"
    d = np.abs(res.log.series("act.delta"))
    expect = float(np.mean(d >= math.radians(20.0) - 1e-6))
    assert expect > 0.2  # the case is a saturating one
    assert res.metrics["rudder_saturated_fraction"] == pytest.approx(expect, abs=1e-12)
    assert res.metrics["max_abs_rudder_deg"] <= 20.0 + 1e-9
    # per-length metrics divide by the length of the plant that ran
    assert res.metrics["path_deviation_rms_L"] == pytest.approx(
        res.metrics["path_deviation_rms_m"] / plant.length, rel=1e-12)


def test_user_plant_thruster_capacity_is_the_capacity_scored():
    """Supply DP object with 80 % of the registry's shaft-speed limits.

    Reference: max over thrusters and ticks of (n / n_max)^2 with the object's
    n_max (f = k n|n|), from the logged actual shaft speeds.
    """
    plant = wb.load_ship("supply-dp")
    for i, _ in plant.thrusters:
        for key in (f"thr{i}_n_max", f"thr{i}_n_min"):
            plant.p[key] = 0.8 * plant.p[key]
    res = wb.run("supply-dp-station-keeping", plant=plant, duration=60.0, progress=False)
    assert res.status == "ok"
    best = 0.0
    for col, (i, _) in enumerate(plant.thrusters):
        n = res.log.series(f"act.{plant.input_names[col]}")
        lim = np.where(n >= 0, plant.p[f"thr{i}_n_max"], -plant.p[f"thr{i}_n_min"])
        best = max(best, float(np.max((n / lim) ** 2)))
    assert res.metrics["thrust_utilisation_max"] == pytest.approx(best, rel=1e-12)


class _Log:
    """A berthing log of three poses (north, east, heading) at rest."""

    def __init__(self, x, y, psi) -> None:
        self.time = np.arange(len(x)) * 1.0
        self.n_valid = len(x)
        self._s = {"x": np.asarray(x, float), "y": np.asarray(y, float),
                   "psi": np.asarray(psi, float), "u": np.zeros(len(x)),
                   "v": np.zeros(len(x))}

    def state(self, name):
        return self._s[name]

    def has(self, name):
        return False


def test_berthing_contact_uses_the_outline_of_the_plant_that_ran():
    """A quay along x = 0 ... 400 at y = 0 (keep-out: y > 0); ship heading north at
    y = -31 m. A beam of 58 m (half 29 m) clears by 2 m; a 70 m beam (half 35 m)
    reaches 4 m into the quay. Reference: the beam's half minus the offset."""
    sc = SimpleNamespace(data={"reference": {"berth": {
        "x": 200.0, "y": -31.0, "psi": 0.0, "quay": [[0.0, 0.0], [400.0, 0.0]],
        "water_point": [200.0, -100.0]}}})
    log = _Log([200.0] * 3, [-31.0] * 3, [0.0] * 3)
    wide = wb.load_ship("kvlcc2")
    wide.p["B"] = 70.0
    out = {}
    for key, plant in (("std", wb.load_ship("kvlcc2")), ("wide", wide)):
        ctx = RunContext(log, sc, plant, {}, {}, {}, (), {})
        out[key] = berthing(ctx)
    quay = Quay(np.array([[0.0, 0.0], [400.0, 0.0]]), water_point=np.array([200.0, -100.0]))
    ref = {}
    for key, plant in (("std", wb.load_ship("kvlcc2")), ("wide", wide)):
        pts = np.asarray(plant.outline()) + np.array([200.0, -31.0])
        ref[key] = float(np.min(quay.clearance(pts)))
    assert out["std"]["min_quay_clearance_m"] == pytest.approx(ref["std"], abs=1e-9)
    assert out["wide"]["min_quay_clearance_m"] == pytest.approx(ref["wide"], abs=1e-9)
    assert out["std"]["min_quay_clearance_m"] == pytest.approx(31.0 - 29.0, abs=0.5)
    assert not out["std"]["contact"] and out["wide"]["contact"]


def test_without_traffic_is_none_for_a_run_without_targets():
    """The fair baseline of a run without targets is the run itself (None)."""
    ctx = RunContext(None, None, None, {}, {}, {}, (), {}, rerun=lambda: 1 / 0)
    assert ctx.without_traffic() is None
    calls = []
    ctx2 = RunContext(None, None, None, {}, {}, {},
                      (TargetInfo("a", "kinematic", "kinematic", 10.0, 3.0, 200000001),), {},
                      rerun=lambda: calls.append(1) or "log")
    assert ctx2.without_traffic() == "log" and ctx2.without_traffic() == "log"
    assert calls == [1]  # computed once, cached
