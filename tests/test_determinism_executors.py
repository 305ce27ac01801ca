"""Same scenario, same seed: the same physics on every executor, bit for bit.

For every built-in scenario (the NMPC berthing included), short runs
(``scenario.duration`` overridden) go through a campaign on the serial,
local-processes and Dask executors; the SHA-256 of every run's true states and
actual inputs (``physics_sha256``) and every metric must be identical, and
each run records that its BLAS/OpenMP pools were pinned to one thread.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import pytest

from workbench.campaign.runner import run_campaign
from workbench.campaign.wallclock import physics_metrics
from workbench.sim.scenario import load_scenario

DURATION_S = 6.0
RUNS = 2


def _builtin() -> list[str]:
    from conftest import suite_scenarios

    return suite_scenarios()


@pytest.fixture(scope="module")
def pools():
    pytest.importorskip("distributed")
    from workbench.campaign.dask_local import local_cluster
    from workbench.campaign.executors import _process_context

    # the campaign's own context: forkserver workers forked with the engine imported
    procs = ProcessPoolExecutor(2, mp_context=_process_context())
    cluster, client = local_cluster(2)
    yield {"processes": procs, "dask": client}
    client.close()
    cluster.close()
    procs.shutdown()


def _physics(res) -> dict:
    # wall-clock metrics (solve times) depend on the machine's load, not on the physics
    return {r["seed"]: (r["status"], r["physics_sha256"], physics_metrics(r["metrics"]))
            for r in res.records}


@pytest.mark.parametrize("name", _builtin())
def test_every_builtin_scenario_gives_identical_physics_on_every_executor(name, pools, tmp_path):
    axes = [("scenario.duration", [DURATION_S])]
    out = {}
    for ex in ("serial", "processes", "dask"):
        res = run_campaign(name, RUNS, axes, executor=ex, pool=pools.get(ex),
                           out_dir=tmp_path / ex, progress=False)
        assert all(r["status"] == "ok" for r in res.records), [r["message"] for r in res.records]
        assert all(r["threads"]["pinned"] and r["threads"]["limit"] == 1 for r in res.records)
        assert all(p["threads"] == 1 for r in res.records for p in r["threads"]["pools"])
        out[ex] = _physics(res)
    assert len(out["serial"]) == RUNS
    assert out["serial"] == out["processes"] == out["dask"]
    # and the seeds do differ (the digest is not a constant), unless nothing random acts
    # on the truth: no environment, no random traffic, the controller fed the true state
    # (the Imazu situations: their noise is in the AIS reports, which no controller reads)
    data = load_scenario(name).data
    seeded_truth = bool(data.get("environment") or data.get("traffic_random")
                        or data.get("observer", {}).get("type") != "truth")
    assert len({v[1] for v in out["serial"].values()}) == (RUNS if seeded_truth else 1)
