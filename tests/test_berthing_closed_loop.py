"""Closed-loop berthing (scenario ``esso-berthing-nmpc``): the NMPC on the reduced
embedded model against the full low-speed MMG of the Esso Osaka 3 m model, with
wind, sensor noise, actuator dead time and the model EKF.

Targets: final position within 0.02 L = 0.06 m of the berth pose, heading within
2 deg, no quay contact, on seeds 1-3: met by IPOPT and by the SQP with up to three
QPs per sample (the scenario's ``rti_steps``; a further QP only while the nonlinear
constraints are violated beyond its ``rti_tolerance``, so one QP in the median sample),
not by the real-time iteration proper (one QP per sample), which is pinned as falling
short. Seeds 1-10 of the SQP scheme: ``benchmarks/rti_berthing.py`` (not in CI,
``docs/rti_berthing.md``). The constraints (input bounds and rate
limits, quay keep-out) are checked at every step of every run. Each run is made
once per module and serves every assertion on it.

Solve time is machine-dependent: it is measured by ``workbench bench`` (case
``nmpc-berthing``), never asserted here. What bounds it, and is asserted, is the
work per sample: IPOPT's iteration counts against its cap, and the number of QPs
per sample of the SQP solver.

The reduced model is scored out of sample on seeds 4-6, which nothing else uses.

The IPOPT runs (seeds 1-3, and 4-6) go through the session's result cache
(:func:`workbench.sim.result_cache.cached_run`): the notebook ``mpc_berthing.ipynb``
runs seeds 1 and 4-6 too, and reads them back instead of computing them again.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from plants.embedded import EmbeddedModel
from plants.registry import load_ship
from workbench.design.reduction import fit_berthing_model, score_along_trajectories
from workbench.sim.engine import run
from workbench.sim.metrics.berthing import berth_geometry, clearance_series
from workbench.sim.result_cache import cached_run
from workbench.sim.scenario import load_scenario

SCENARIO = "esso-berthing-nmpc"
SEEDS = (1, 2, 3)
HELD_OUT_SEEDS = (4, 5, 6)
WIND = {"wind_speed": 0.7, "wind_dir": math.radians(280.0)}  # the scenario's forecast


@pytest.fixture(scope="module")
def ipopt_runs():
    return {seed: cached_run(SCENARIO, seed=seed) for seed in SEEDS}


@pytest.fixture(scope="module")
def rti_runs():
    """``solver = "rti"`` with the scenario's ``rti_steps = 3`` (up to 3 QPs per sample,
    a further one only beyond the scenario's ``rti_tolerance``)."""
    sc = load_scenario(SCENARIO).with_overrides({"controller.solver": "rti"})
    return {seed: run(sc, seed=seed) for seed in SEEDS}


@pytest.fixture(scope="module")
def rti1_runs():
    """The real-time iteration proper: one QP per sample (``rti_steps = 1``)."""
    sc = load_scenario(SCENARIO).with_overrides({"controller.solver": "rti",
                                                 "controller.rti_steps": 1})
    return {seed: run(sc, seed=seed) for seed in SEEDS}


@pytest.fixture(scope="module")
def reduced_model():
    plant = load_ship("esso-osaka-3m")
    return plant, fit_berthing_model(plant, plant.disturbance_vector(**WIND))


def test_reduced_model_fits_the_plant(reduced_model):
    """The embedded model's fit to the plant RHS: R^2 >= 0.97 for u', v' and r'.

    Reference: the plant's own right-hand side at 20000 seeded random points of
    the berthing envelope (the fit is least squares, so R^2 is its in-sample score).
    """
    _, model = reduced_model
    fit = model.info["fit"]
    assert min(fit["udot_r2"], fit["vdot_r2"], fit["rdot_r2"]) >= 0.97


def test_reduced_model_scored_out_of_sample(reduced_model):
    """Out-of-sample score along closed-loop berthing runs on seeds 4-6.

    Reference (an identity): the full plant embedded with the forecast wind scored
    against the plant's RHS at that wind has R^2 = 1 and zero RMS; with the logged
    (gusty) wind it does not, by the unforecast gusts. The reduced model's scores
    are reported in its ``info["held_out"]`` beside the in-sample ``fit`` and are
    lower (the notebook ``mpc_berthing.ipynb`` gives the figures); they are not a
    target, but each must be a defined score below its in-sample value.
    """
    plant, model = reduced_model
    logs = [cached_run(SCENARIO, seed=s).log for s in HELD_OUT_SEEDS]
    full = EmbeddedModel.from_plant(plant, plant.disturbance_vector(**WIND))
    ref = score_along_trajectories(full, plant, logs, runs=[str(s) for s in HELD_OUT_SEEDS])
    for n in ("u", "v", "r"):
        assert ref[f"{n}dot_r2_forecast"] == pytest.approx(1.0, abs=1e-12)
        assert ref[f"{n}dot_rms_forecast"] == pytest.approx(0.0, abs=1e-12)
        assert ref[f"{n}dot_r2"] < 1.0
    out = score_along_trajectories(model, plant, logs, runs=[str(s) for s in HELD_OUT_SEEDS])
    assert model.info["held_out"] is out
    assert out["samples"] == sum(lg.n_valid for lg in logs) == 3 * 2001
    for n in ("u", "v", "r"):
        assert math.isfinite(out[f"{n}dot_r2"]) and math.isfinite(out[f"{n}dot_r2_forecast"])
        assert out[f"{n}dot_r2_forecast"] < model.info["fit"][f"{n}dot_r2"]


def test_closed_loop_berths_without_contact(ipopt_runs):
    """IPOPT, seed 1: within 0.02 L and 2 deg of the berth, at rest, no contact."""
    r = ipopt_runs[1]
    assert r.status == "ok", r.message
    m = r.metrics
    assert m["final_position_error_m"] <= 0.02 * 3.0
    assert m["final_heading_error_deg"] <= 2.0
    assert m["final_speed_mps"] <= 0.01
    assert m["contact"] is False and m["min_quay_clearance_m"] > 0.0
    assert m["fallback_stop"] == 0


def _check_constraints(r):
    """Assert every command of run ``r`` within the limits of that run, at every control
    sample; return the hull's clearance from the quay at every tick, m.

    Reads the run that happened, never a ship or scenario looked up again by name: the
    plant that ran (``r.plant``: its inputs and hull outline), the limits and rate
    limits its actuators applied (``r.settings["actuators"]``, recorded by the run; deg
    and deg/s for the rudder) and the scenario that ran (``r.source``: the control
    period, the quay). The scenario rate-limits every input, so every rate must be
    finite (a check against no limit could not fail).
    """
    assert r.plant is not None and r.source is not None, "run without its plant or scenario"
    log, sc, plant = r.log, r.source, r.plant
    period = round(1.0 / (sc.data["controller"]["rate_hz"] * sc.tick))
    dt = period * sc.tick
    for name in plant.input_names:
        act = r.settings["actuators"][name]
        si = math.radians if name == "delta" else float
        lo, hi = si(act["lower"]), si(act["upper"])
        assert act["rate"] is not None, (name, act)
        rate = si(act["rate"])
        c = log.series(f"cmd.{name}")[::period]
        assert np.all(c >= lo - 1e-9) and np.all(c <= hi + 1e-9), name
        assert np.max(np.abs(np.diff(c))) <= rate * dt + 1e-9, name
    _, quay = berth_geometry(sc)
    return clearance_series(quay, plant.outline(), log.state("x"), log.state("y"),
                            log.state("psi"))


@pytest.mark.parametrize("seed", SEEDS)
def test_closed_loop_constraints_hold_at_every_step(ipopt_runs, seed):
    """Every command within the plant's limits and the actuators' rates, every tick.

    Invariants: the rudder limit (35 deg), the rpm limits (+-20 rps), the rates
    of the scenario's actuators (rudder 24.1 deg/s, propeller 5 rps/s, thrusters
    10 rps/s) over each 2 s control interval; the hull outline outside the quay.
    """
    clear = _check_constraints(ipopt_runs[seed])
    assert np.all(clear > 0.0)


@pytest.mark.parametrize("seed", SEEDS)
def test_rti_commands_hold_the_input_constraints(rti_runs, rti1_runs, seed):
    """The SQP solvers' commands respect the same bounds and rates (every tick)."""
    _check_constraints(rti_runs[seed])
    _check_constraints(rti1_runs[seed])


@pytest.mark.parametrize("solver", ["ipopt", "rti"])
def test_three_seeds_meet_the_berthing_targets(ipopt_runs, rti_runs, solver):
    """IPOPT, and the SQP with up to 3 QPs per sample, seeds 1-3: 0.06 m, 2 deg, no
    contact, no safe-stop fallback.

    At most 10 failed solves per seed are allowed (the shifted plan applies): a
    failed solve must stay a rare event.
    """
    assert_berthing_targets(ipopt_runs if solver == "ipopt" else rti_runs)


def assert_berthing_targets(runs):
    """Each run of ``runs`` (seed: result): status ok, within 0.06 m and 2 deg of the
    berth, no contact, no safe-stop fallback, at most 10 failed solves."""
    for seed, r in runs.items():
        m = r.metrics
        assert r.status == "ok", (seed, r.message)
        assert m["final_position_error_m"] <= 0.06, (seed, m)
        assert m["final_heading_error_deg"] <= 2.0, (seed, m)
        assert m["contact"] is False, (seed, m)
        assert m["fallback_stop"] == 0, (seed, m)
        assert m["solver_failures"] <= 10, (seed, m)


def test_solver_accounting_adds_up(ipopt_runs, rti_runs, rti1_runs):
    """Every failed solve is counted once by reason and once by the fallback applied;
    every capped IPOPT solve whose iterate was used is counted as inexact.

    Invariants: sum of ``solver_failures_by_reason`` = ``solver_failures`` =
    ``fallback_shifted + fallback_stop``; ``inexact_solves_accepted`` is the number of
    samples flagged inexact, each of them a warm IPOPT solve that ran to the
    15-iteration cap and was used.
    """
    cap = load_scenario(SCENARIO).data["controller"]["max_iter"]
    for runs in (ipopt_runs, rti_runs, rti1_runs):
        for seed, r in runs.items():
            m = r.metrics
            by_reason = m["solver_failures_by_reason"]
            assert sum(by_reason.values()) == m["solver_failures"], (seed, by_reason)
            assert m["solver_failures"] == m["fallback_shifted"] + m["fallback_stop"], seed
            assert r.summary()["reproducible"] is True
    for seed, r in ipopt_runs.items():
        it = r.log.series("diag.iterations")
        valid = np.isfinite(it)
        it = it[valid]
        ok = r.log.series("diag.solver_ok")[valid]
        inexact = r.log.series("diag.inexact")[valid]
        assert r.metrics["inexact_solves_accepted"] == int(inexact.sum()), seed
        # an inexact IPOPT plan is a warm solve stopped at the cap and used
        assert np.all(it[1:][inexact[1:] == 1.0] == cap) and np.all(ok[inexact == 1.0] == 1.0)
        # a solve counted as failed at the iteration cap ran to the cap
        assert r.metrics["solver_failures_by_reason"]["iteration_cap"] <= int(
            np.sum((it[1:] == cap) & (ok[1:] == 0.0))), seed


def test_solve_work_is_bounded_by_iterations(ipopt_runs, rti_runs, rti1_runs):
    """The solve-time claim as machine-independent work per sample.

    IPOPT: warm-started solves never exceed the scenario's cap of 15 iterations,
    their median is at most 8, and at most a fifth of them reach the cap (measured:
    median 6-7, 9-18 % at the cap on seeds 1-3). Real-time iteration: every sample
    is exactly one QP (one SQP step), and with ``rti_steps = 3`` at most three,
    except the first sample and those right after a failed one, which re-initialise
    with IPOPT (``rti_reinit_after = 1``). References: the scenario's ``max_iter``
    and ``rti_steps``, and the definition of the real-time iteration (Diehl et al.
    2005).
    """
    cap = load_scenario(SCENARIO).data["controller"]["max_iter"]
    for seed, r in ipopt_runs.items():
        it = r.log.series("diag.iterations")
        warm = it[np.isfinite(it)][1:]
        assert warm.max() <= cap, seed
        assert np.median(warm) <= 8, (seed, np.median(warm))
        assert np.mean(warm == cap) <= 0.20, (seed, np.mean(warm == cap))
    steps = load_scenario(SCENARIO).data["controller"]["rti_steps"]
    for runs, most in ((rti1_runs, 1), (rti_runs, steps)):
        for seed, r in runs.items():
            valid = np.isfinite(r.log.series("diag.iterations"))
            it = r.log.series("diag.iterations")[valid]
            ok = r.log.series("diag.solver_ok")[valid]
            init = np.concatenate([[True], ok[:-1] == 0.0])
            assert np.all((it[~init] >= 1) & (it[~init] <= most)), (seed, it[~init].max())
            if most == 1:
                assert np.all(it[~init] == 1), seed
            else:
                # the adaptive scheme: the median sample is one QP (the real-time
                # iteration), the further steps only where the violation is large
                assert np.median(it[~init]) == 1, (seed, np.median(it[~init]))


def test_real_time_iteration_falls_short_as_documented(rti1_runs):
    """RTI proper (one QP per sample), seeds 1-3: short of the targets, as the README
    and the scenario file say.

    Why it falls short: the keep-out enters the QP linearised, one SQP step per sample
    leaves the plan-plant mismatch uncorrected, and after contact the re-initialising
    IPOPT solves are infeasible; the outcome is also sensitive to rounding-level changes
    of the prediction model. Its figures on held-out seeds 101-110 are the README's
    ``claims:berthing-rti1`` block (``docs/claims.json``). This test fails when the
    real-time iteration meets the targets on all three seeds, so that the documentation
    is updated with it.
    """
    meets = []
    for seed, r in rti1_runs.items():
        m = r.metrics
        assert r.status == "ok", (seed, r.message)
        meets.append(m["final_position_error_m"] <= 0.06 and m["final_heading_error_deg"] <= 2.0
                     and not m["contact"])
    assert not all(meets), "RTI now meets the targets on seeds 1-3: update README and scenario"
    assert load_scenario(SCENARIO).data["controller"]["rti_steps"] > 1


def test_wall_time_cap_marks_the_run_not_reproducible():
    """An IPOPT ``max_wall_time`` makes the result depend on the machine: the run's
    JSON says ``"reproducible": false`` (the default scenario says true)."""
    sc = load_scenario(SCENARIO).with_overrides({
        "scenario.duration": 2.0,
        "controller.ipopt_options": {"max_wall_time": 10.0, "tol": 1e-4}})
    r = run(sc, seed=1)
    assert r.summary()["reproducible"] is False
