"""The pieces the berthing studies of ``benchmarks/`` share (``benchmarks/berthing_study.py``),
on small hand-made inputs whose figures are counted by hand (no closed loop)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pytest
from benchmark_scripts import load

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def study():
    return load("berthing_study")


class _Log:
    """A log of six ticks: the controller solved at ticks 0, 2, 4 and 5, failed at 2."""

    def series(self, name: str) -> np.ndarray:
        return {"diag.iterations": np.array([1.0, np.nan, 2.0, np.nan, 3.0, 1.0]),
                "diag.solver_ok": np.array([1.0, np.nan, 0.0, np.nan, 1.0, 1.0])}[name]


def test_warm_samples_leave_out_the_first_and_those_after_a_failure(study) -> None:
    """By hand: solved at ticks 0, 2, 4, 5; of those, the first (cold) and the one after the
    failed tick 2 re-initialise with IPOPT, so the warm samples are the 2nd and the 4th."""
    solved, warm = study.solved_samples(_Log())
    assert solved.tolist() == [True, False, True, False, True, True]
    assert warm.tolist() == [False, True, False, True]


def test_targets_met_at_the_targets_and_not_beyond(study) -> None:
    """The targets of the tests (0.06 m, 2 deg) are inclusive; contact, a safe stop or a
    run that did not end ok each miss them."""
    ok = {"final_position_error_m": 0.06, "final_heading_error_deg": 2.0,
          "contact": False, "fallback_stop": 0}
    assert study.targets_met("ok", ok) is True
    assert study.targets_met("ok", {**ok, "fallback_stop": 0.0}) is True
    for bad in ({"final_position_error_m": 0.0601}, {"final_heading_error_deg": 2.01},
                {"final_position_error_m": math.nan}, {"contact": True},
                {"fallback_stop": 1}):
        assert study.targets_met("ok", {**ok, **bad}) is False, bad
    assert study.targets_met("diverged", ok) is False


def test_row_figures_in_order_and_types(study) -> None:
    """A run's berthing figures as the study pages read them: floats, then contact (bool)
    and fallback_stop (int), the extra figures after the clearance."""
    m = {"final_position_error_m": np.float64(0.05), "final_heading_error_deg": 1,
         "min_quay_clearance_m": 0.2, "final_speed_mps": 0.003, "contact": 0,
         "fallback_stop": 2.0, "solver_failures": 3.0}
    f = study.berthing_figures(m, extra=("final_speed_mps",))
    assert list(f) == ["final_position_error_m", "final_heading_error_deg",
                       "min_quay_clearance_m", "final_speed_mps", "contact", "fallback_stop"]
    assert f == {"final_position_error_m": 0.05, "final_heading_error_deg": 1.0,
                 "min_quay_clearance_m": 0.2, "final_speed_mps": 0.003, "contact": False,
                 "fallback_stop": 2}
    assert type(f["final_heading_error_deg"]) is float and type(f["fallback_stop"]) is int
    cpu = study.warm_cpu_figures(np.array([5.0, 1.0, 4.0, 2.0, 3.0]))
    # median 3; 95th percentile by linear interpolation: 4 + 0.8 * (5 - 4) = 4.8
    assert cpu == {"solve_cpu_ms_warm_median": 3.0,
                   "solve_cpu_ms_warm_p95": pytest.approx(4.8, abs=1e-12)}


def test_selection_refuses_the_scoring_seeds(study, capsys) -> None:
    """Seeds 1-10 (and 201-210 where given) score the chosen design: a selection given
    one exits with argparse's status 2 and says so; other seeds pass."""
    ap = argparse.ArgumentParser(prog="study")
    study.refuse_scoring_seeds(ap, [0, 11, 200, 211], "selection", ((1, 10), (201, 210)))
    for seeds, scoring, ranges in (([10, 11], study.SCORING_SEEDS, "1-10"),
                                   ([1], study.SCORING_SEEDS, "1-10"),
                                   ([12, 201], ((1, 10), (201, 210)), "1-10 and 201-210")):
        with pytest.raises(SystemExit) as e:
            study.refuse_scoring_seeds(ap, seeds, "profile", scoring)
        assert e.value.code == 2
        assert (f"seeds {ranges} score the chosen design; the profile runs on others"
                in capsys.readouterr().err)
    assert study.selection_seeds_refused([205]) is False
    assert study.selection_seeds_refused([205], ((201, 210),)) is True
