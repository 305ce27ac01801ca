"""The requirement checks discriminate: each fails on a plant built to violate it
and passes on one built to satisfy it.

The test plant ``Toy`` is a deliberately simple 3-DOF model (unit mass,
dimensional coefficients) whose features are switched by parameters: damping
signs, propulsion, a rudder, a bow thruster whose yaw moment falls with speed
as 1/(1 + (u/u_t)^2), a reversed-propeller side force, beam-wind drift.
Expected verdicts follow from its equations, stated per case.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np
import pytest

from plants.core import Plant, Signal
from plants.parameters import ParameterSet, ParamSpec
from plants.registry import load_ship
from workbench.cli import main
from workbench.design.requirements import ITEMS, Context, check_requirements

GOOD = {
    "L": 5.0, "U0": 1.0, "delta_max": math.radians(35), "delta_rate": math.radians(10),
    "du": 1.0, "dv": 2.0, "dr": 1.0, "dv_lin": 0.5, "du_lin": 0.2, "dr_lin": 0.2,
    "kn": 1.0, "kd": 0.05, "kt": 0.05, "ut": 0.3, "kp": 0.6, "kw": 0.02, "nvr": 0.0,
    "kv": 0.3,
}


class Toy(Plant):
    """Test plant: u' = kn n|n| - du u|u| - du_lin u; v' = -dv v|v| - dv_lin v - kv u r + wind;
    r' = -dr r|r| - dr_lin r + nvr v + kd u|u| delta + kt n_bt/(1 + (u/ut)^2) + kp n^2 [n<0]."""

    MODEL = "toy"
    FAMILY = "mmg"
    STATES = tuple(Signal(n, "-", n) for n in ("x", "y", "psi", "u", "v", "r"))
    INPUTS = (Signal("delta", "rad", "rudder"), Signal("n", "rps", "propeller", -2, 2),
              Signal("n_bt", "-", "bow thruster", -1, 1))
    DISTURBANCES = (Signal("wind_speed", "m/s", "w"), Signal("wind_dir", "rad", "w"))
    PARAMETERS = {k: ParamSpec("-", k) for k in GOOD}

    def dynamics(self, x: Any, u: Any, w: Any, p: Mapping[str, Any]) -> Any:
        psi, uu, v, r = x[2], x[3], x[4], x[5]
        d, n, nb = u[0], u[1], u[2]
        rel = w[1] - psi
        du = p["kn"] * n * ca.fabs(n) - p["du"] * uu * ca.fabs(uu) - p["du_lin"] * uu
        dv = (-p["dv"] * v * ca.fabs(v) - p["dv_lin"] * v - p["kv"] * uu * r
              - p["kw"] * w[0] ** 2 * ca.sin(rel))
        dr = (-p["dr"] * r * ca.fabs(r) - p["dr_lin"] * r + p["nvr"] * v
              + p["kd"] * uu * ca.fabs(uu) * d + p["kt"] * nb / (1 + (uu / p["ut"]) ** 2)
              + p["kp"] * ca.if_else(n < 0, n**2, 0))
        return ca.vertcat(uu * ca.cos(psi) - v * ca.sin(psi), uu * ca.sin(psi) + v * ca.cos(psi),
                          r, du, dv, dr)

    def straight_run(self, speed: float):
        p = self.p
        # kn n^2 = du U^2 + du_lin U  (exact trim of the surge equation)
        drag = max(0.0, p["du"] * speed**2 + p["du_lin"] * speed)
        n = math.sqrt(drag / p["kn"]) if p["kn"] > 0 else 0.0
        x = np.zeros(6)
        x[3] = speed
        return x, np.array([0.0, n, 0.0])


def toy(**changes: float) -> Toy:
    vals = dict(GOOD)
    vals.update(changes)
    return Toy(ParameterSet("toy", "toy", "mmg", vals, {"paper": "test plant"},
                            source_file="toy.toml"))


def verdict(plant: Plant, item_id: str, task: str = "berthing") -> tuple[str, dict]:
    item = next(i for t in ITEMS.values() for i in t if i.id == item_id)
    return item.check(Context(plant, task))


# (item, violating change, why it must fail)
CASES = [
    ("B-1", {"du": -0.2, "du_lin": -0.5}, "negative surge damping: the origin is unstable"),
    ("B-2", {"dv_lin": -0.5, "dv": 0.0}, "negative linear sway damping"),
    ("B-4", {"du": -1.0, "du_lin": 0.0}, "quadratic surge 'thrust' grows without bound"),
    ("B-5", {"kd": 0.0}, "a rudder without effect turns nothing"),
    ("B-6", {"kn": 0.0}, "speed does not change with rpm"),
    ("B-8", {"ut": 1e6}, "thruster effect independent of forward speed"),
    ("B-9", {"kp": -0.6}, "reversed propeller turns the bow to port (left-handed behaviour)"),
    ("B-10", {"kw": 0.0}, "wind has no effect"),
    ("IEC-1c", {"du": 0.0, "du_lin": 0.0}, "no straight-line resistance"),
    ("IEC-1f", {"kv": 0.0, "dv": 1.0}, "no sway in a turn"),
]


@pytest.mark.parametrize("item_id, change, why", CASES, ids=[c[0] for c in CASES])
def test_check_fails_on_a_violating_plant_and_passes_on_a_good_one(item_id, change, why):
    good, ev_good = verdict(toy(), item_id)
    assert good == "pass", (item_id, ev_good)
    bad, ev_bad = verdict(toy(**change), item_id)
    assert bad == "fail", (item_id, why, ev_bad)


def test_stability_check_needs_speed_dependent_dynamics():
    # Toy with quadratic damping: linearised damping grows with speed -> depends on speed
    assert verdict(toy(), "B-3")[0] == "pass"
    # purely speed-independent linear damping and no u-coupling: same eigenvalues at any speed
    flat = toy(du=0.0, dv=0.0, dr=0.0, kv=0.0, kd=0.0)
    assert verdict(flat, "B-3")[0] == "fail"


def test_unstable_capability_is_na_on_stable_ship_and_pass_on_unstable():
    assert verdict(toy(), "IEC-2")[0] == "n/a"
    # positive yaw feedback r' = +0.2 r at small r: course unstable, neutral rudder turns
    unstable = toy(dr_lin=-0.2)
    v, ev = verdict(unstable, "IEC-2")
    assert v == "pass", ev


def test_delay_and_limit_checks_measure_the_actuator_definitions():
    plant = load_ship("cargo-nomoto2")
    v, ev = verdict(plant, "CA-8", "collision-avoidance")
    # dead time of 20 ticks: the first motion is exactly 20 h later (actuators.py definition)
    assert v == "pass" and ev["first_motion_s"] == pytest.approx(ev["dead_time_s"])
    v, ev = verdict(plant, "CA-9", "collision-avoidance")
    assert v == "pass" and ev["max_angle_deg"] == pytest.approx(35.0)
    assert ev["max_rate_deg_s"] == pytest.approx(2.32, rel=1e-6)


def test_response_model_lacks_what_berthing_needs():
    items = {i["id"]: i["verdict"] for i in check_requirements(load_ship("cargo-nomoto2"),
                                                               "berthing")}
    # no sway, no propeller, no thrusters, no wind: these berthing items fail
    for k in ("B-1", "B-2", "B-6", "B-8", "B-9", "B-10"):
        assert items[k] == "fail", k
    # rudder turning, actuator delay/limits, step choice and real time are satisfied
    for k in ("B-5", "B-11", "B-12", "B-13", "B-14"):
        assert items[k] == "pass", k


def test_cli_json_keys(capsys):
    import json

    code = main(["requirements", "--ship", "cargo-nomoto1", "--task", "iec62065", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0 and doc["ship"] == "cargo-nomoto1" and doc["task"] == "iec62065"
    assert len(doc["items"]) == 9
    for it in doc["items"]:
        assert {"id", "text", "verdict", "evidence"} <= set(it)
        assert it["verdict"] in ("pass", "fail", "n/a")


def test_item_counts_match_the_paper():
    # Section 6.2: 11 collision-avoidance items, 14 berthing items
    assert len(ITEMS["collision-avoidance"]) == 11
    assert len(ITEMS["berthing"]) == 14
