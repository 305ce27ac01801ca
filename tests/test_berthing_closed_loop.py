"""Closed-loop berthing (scenario ``esso-berthing-nmpc``): the NMPC on the reduced
embedded model against the full low-speed MMG of the Esso Osaka 3 m model, with
wind, sensor noise, actuator dead time and the model EKF.

Targets (issue 7): final position within 0.02 L = 0.06 m of the berth pose,
heading within 2 deg, no quay contact. The constraints (input bounds and rate
limits, quay keep-out) are checked at every step of the run. The solve-time
targets (IPOPT p95 <= 50 ms, RTI median <= 5 ms) are machine-dependent and are
reported, not asserted.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from plants.registry import load_ship
from workbench.design.reduction import fit_berthing_model
from workbench.sim.engine import run
from workbench.sim.metrics.berthing import berth_geometry, clearance_series
from workbench.sim.scenario import load_scenario

SCENARIO = "esso-berthing-nmpc"


@pytest.fixture(scope="module")
def ipopt_run():
    return run(SCENARIO, seed=1)


def test_reduced_model_fits_the_plant():
    """The embedded model's fit to the plant RHS: R^2 >= 0.97 for u', v' and r'.

    Reference: the plant's own right-hand side at 20000 seeded random points of
    the berthing envelope (the fit is least squares, so R^2 is its score).
    """
    plant = load_ship("esso-osaka-3m")
    w = plant.disturbance_vector(wind_speed=0.7, wind_dir=math.radians(280.0))
    model = fit_berthing_model(plant, w)
    fit = model.info["fit"]
    assert min(fit["udot_r2"], fit["vdot_r2"], fit["rdot_r2"]) >= 0.97


def test_closed_loop_berths_without_contact(ipopt_run):
    """IPOPT, seed 1: within 0.02 L and 2 deg of the berth, at rest, no contact."""
    r = ipopt_run
    assert r.status == "ok", r.message
    m = r.metrics
    assert m["final_position_error_m"] <= 0.02 * 3.0
    assert m["final_heading_error_deg"] <= 2.0
    assert m["final_speed_mps"] <= 0.01
    assert m["contact"] is False and m["min_quay_clearance_m"] > 0.0
    assert m["fallback_stop"] == 0


def test_closed_loop_constraints_hold_at_every_step(ipopt_run):
    """Every command within the plant's limits and the actuators' rates, every tick.

    Invariants: the rudder limit (35 deg), the rpm limits (+-20 rps), the rates
    of the scenario's actuators (rudder 24.1 deg/s, propeller 5 rps/s, thrusters
    10 rps/s) over each 2 s control interval; the hull outline outside the quay.
    """
    r = ipopt_run
    log = r.log
    sc = load_scenario(SCENARIO)
    plant = load_ship("esso-osaka-3m")
    lo, hi = plant.input_bounds()
    period = round(1.0 / (sc.data["controller"]["rate_hz"] * sc.tick))
    rates = {"delta": math.radians(24.1), "n": 5.0, "n_bt": 10.0, "n_st": 10.0}
    dt = period * sc.tick
    for i, name in enumerate(plant.input_names):
        c = log.series(f"cmd.{name}")[::period]
        assert np.all(c >= lo[i] - 1e-9) and np.all(c <= hi[i] + 1e-9), name
        assert np.max(np.abs(np.diff(c))) <= rates[name] * dt + 1e-9, name
    _, quay = berth_geometry(sc)
    clear = clearance_series(quay, plant.outline(), log.state("x"), log.state("y"),
                             log.state("psi"))
    assert np.all(clear > 0.0)


@pytest.mark.slow
def test_three_seeds_meet_the_berthing_targets_with_ipopt():
    """IPOPT, seeds 1-3: 0.06 m, 2 deg, no contact, no safe-stop fallback (issue 7 targets).

    Measured with the 15 x 2 s horizon and the 15-iteration cap: 0.007 / 0.039 / 0.029 m,
    0.65 / 0.51 / 0.54 deg, clearance >= 0.057 m, 5 / 5 / 2 solves of 100 ended at the
    cap with an infeasible iterate (shifted plan applied), solve time p95 41-44 ms on the
    2-core machine (with 20 x 2 s and no cap: 0.047 / 0.043 / 0.051 m, p95 63-84 ms).
    At most 10 such failures per seed are allowed: the cap must stay a rare event.
    """
    for seed in (1, 2, 3):
        m = run(SCENARIO, seed=seed).metrics
        assert m["final_position_error_m"] <= 0.06, (seed, m)
        assert m["final_heading_error_deg"] <= 2.0, (seed, m)
        assert m["contact"] is False, (seed, m)
        assert m["fallback_stop"] == 0, (seed, m)
        assert m["solver_failures"] <= 10, (seed, m)


@pytest.mark.slow
def test_three_seeds_with_the_real_time_iteration():
    """RTI, seeds 1-3: within 0.1 m and 2 deg of the berth.

    This pins what the real-time iteration achieves, which is short of the issue's
    targets: with the 15 x 2 s horizon, 0.054 / 0.075 / 0.050 m and 0.01 / 1.36 /
    0.65 deg, median solve 2.9-3.0 ms, and seed 3 touched the quay (min clearance
    -0.033 m: the keep-out enters the QP linearised, and the plan-plant mismatch is not
    covered by the 5 cm margin). With 20 x 2 s it was 0.043 / 0.060 / 0.022 m, median
    3.8-4.3 ms, and seed 2 touched the quay (-0.016 m).
    Contact is therefore not asserted here; see the closing note of issue 7.
    """
    sc = load_scenario(SCENARIO).with_overrides({"controller.solver": "rti"})
    for seed in (1, 2, 3):
        m = run(sc, seed=seed).metrics
        assert m["final_position_error_m"] <= 0.1, (seed, m)
        assert m["final_heading_error_deg"] <= 2.0, (seed, m)
