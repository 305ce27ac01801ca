"""The guarded real-time scheme (``controllers.nmpc.factory.GUARDED_REALTIME``) in the
closed berthing loop of ``esso-berthing-nmpc``, on seeds 1-3.

Targets (those of ``tests/test_berthing_closed_loop.py`` and of the scheme's pages
``docs/rti_berthing_guarded.md``): final position within 0.02 L = 0.06 m of the berth,
heading within 2 deg, no quay contact, no safe-stop fallback; every command within the
plant's limits and the actuators' rates; at most ``rti_steps`` QPs per sample. Nothing
of the scheme was chosen on these seeds (its settings: seeds 11-40).

The scheme's own setting is ``compiled = true`` (generated C, built once per machine in
minutes); here it runs with ``compiled = false``, the same functions evaluated in
CasADi's virtual machine, so that no test pays the build. The two agree to rounding: on
seeds 1 and 2 the runs end at the same figures as on the page, on seed 3 the rounding
takes the loop elsewhere (0.039 against 0.055 m), both within the targets. Solve times
are machine figures: ``workbench bench nmpc-berthing`` (variant ``rti-guarded``)
measures them, never a test.
"""

from __future__ import annotations

import numpy as np
import pytest

from controllers.nmpc.factory import GUARDED_REALTIME
from tests.test_berthing_closed_loop import (
    SCENARIO,
    SEEDS,
    _check_constraints,
    assert_berthing_targets,
)
from workbench.sim.engine import run
from workbench.sim.scenario import load_scenario


@pytest.fixture(scope="module")
def guarded_runs():
    over = {f"controller.{k}": v for k, v in GUARDED_REALTIME.items()}
    over["controller.compiled"] = False
    sc = load_scenario(SCENARIO).with_overrides(over)
    return {seed: run(sc, seed=seed) for seed in SEEDS}


def test_guarded_realtime_meets_the_berthing_targets(guarded_runs):
    """Seeds 1-3: 0.06 m, 2 deg, no contact, no safe stop, at most 10 failed samples
    (the shifted plan applies), every run reproducible bit for bit."""
    assert_berthing_targets(guarded_runs)
    assert all(r.summary()["reproducible"] is True for r in guarded_runs.values())


@pytest.mark.parametrize("seed", SEEDS)
def test_guarded_realtime_holds_the_constraints(guarded_runs, seed):
    """Invariants: the plant's input limits and the actuators' rates at every control
    sample, the hull outside the quay at every tick, and the work per sample: at most
    ``rti_steps`` QPs, one in the median sample (the real-time iteration; samples that
    re-initialise with IPOPT after a failed one left out)."""
    r = guarded_runs[seed]
    assert np.all(_check_constraints(r) > 0.0)
    it = r.log.series("diag.iterations")
    valid = np.isfinite(it)
    it, ok = it[valid], r.log.series("diag.solver_ok")[valid]
    init = np.concatenate([[True], ok[:-1] == 0.0])
    assert np.all((it[~init] >= 1) & (it[~init] <= GUARDED_REALTIME["rti_steps"])), seed
    assert np.median(it[~init]) == 1.0, seed
