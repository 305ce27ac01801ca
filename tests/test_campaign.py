"""Campaigns: executors agree run by run, the store resumes, failures are recorded.

The closed loop used throughout is the built-in ``kvlcc2-heading-autopilot``
scenario (KVLCC2 MMG, Harris-gust wind, noisy biased heading sensor) shortened
to 10 s: cheap (tens of ms a run) but every seed draws different gusts and
noise, so "identical metrics on every executor" is a real check (the tests also
assert that seeds and variants do change the metrics).
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from plants.errors import InputError, WorkbenchError
from workbench.campaign.runner import (
    CampaignStore,
    auto_chunk_size,
    expand_variants,
    parse_vary,
    plan_runs,
    run_campaign,
    run_id_for,
    run_one,
    summarize,
)
from workbench.sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = "kvlcc2-heading-autopilot"
AXES = [("environment.wind.speed", [5.0, 12.0])]
RUNS = 5


@pytest.fixture(scope="module")
def scen():
    return load_scenario(SCENARIO).with_overrides({"scenario.duration": 10.0})


@pytest.fixture(scope="module")
def reference(scen, tmp_path_factory):
    """The serial campaign every other executor is compared with."""
    out = tmp_path_factory.mktemp("ref")
    return run_campaign(scen, RUNS, AXES, executor="serial", out_dir=out, progress=False)


@pytest.fixture(scope="module")
def dask_cluster():
    """One plain two-worker ``LocalCluster`` and a client of it for the tests that hand a
    cluster to the campaign (a pool given, or its address): started once for the file.
    The campaigns that start their own private cluster (``executor="dask"`` without a
    pool) are tested with it in :func:`test_interrupting_a_parallel_campaign_keeps_finished_runs`."""
    pytest.importorskip("distributed")
    import logging

    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR,
                      host="127.0.0.1") as cluster, Client(cluster) as client:
        yield cluster, client


def _metrics(res):
    return [(r["run_id"], r["status"], r["metrics"]) for r in res.records]


# ----------------------------------------------------------------------------- --vary


def test_vary_range_includes_stop_and_uses_an_integer_index():
    # start + i*step for i = 0..n-1 (not a float arange): 0.1 steps land on 1.0
    key, vals = parse_vary("environment.wind.speed=0:1:0.1")
    assert key == "environment.wind.speed"
    assert len(vals) == 11
    assert vals[-1] == pytest.approx(1.0, abs=1e-15)
    assert parse_vary("ship.initial.psi=0:90:45")[1] == [0, 45, 90]
    assert parse_vary("ship.initial.psi=90:0:-45")[1] == [90, 45, 0]
    assert parse_vary("a=0:10:3")[1] == [0, 3, 6, 9]  # stop not on the grid: not included


def test_vary_list_values_are_typed():
    assert parse_vary("a=1, 2.5,calm,true")[1] == [1, 2.5, "calm", True]


@pytest.mark.parametrize(
    "text, match",
    [
        ("environment.wind.speed", "expected KEY=SPEC"),
        ("a=", "expected a list"),
        ("=1,2", "dotted scenario key"),
        ("a=1:2", "three numbers"),
        ("a=0:1:0", "non-zero step"),
        ("a=0:1:-0.5", "sign of stop - start"),
        ("a=0:x:1", "stop = 'x' is not a finite number"),
        ("a=1,,2", "empty list item"),
        ("a=1,2,1", "values repeat"),
        ("a=0:1e9:1", "expected at most"),
    ],
)
def test_vary_rejects_malformed_specs(text, match):
    with pytest.raises(InputError, match=match):
        parse_vary(text)


def test_grid_is_cartesian_and_keys_unique():
    v = expand_variants([("a", [1, 2]), ("b", ["x", "y", "z"])])
    assert len(v) == 6 and v[0] == {"a": 1, "b": "x"} and v[-1] == {"a": 2, "b": "z"}
    with pytest.raises(InputError, match="more than once"):
        expand_variants([("a", [1]), ("a", [2])])


def test_run_ids_and_seeds_are_deterministic():
    # ids do not depend on dict order; seeds are base + k for every variant
    assert run_id_for({"a": 1, "b": 2}, 7) == run_id_for({"b": 2, "a": 1}, 7)
    assert run_id_for({}, 3) == "base-seed3"
    specs = plan_runs([{"a": 1}, {"a": 2}], 3, 10)
    assert [s.seed for s in specs] == [10, 11, 12, 10, 11, 12]
    assert len({s.run_id for s in specs}) == 6
    with pytest.raises(InputError, match="runs = 0"):
        plan_runs([{}], 0, 1)
    assert auto_chunk_size(200, 2) == 16 and auto_chunk_size(6, 2) == 1
    assert auto_chunk_size(200, 2, ticks_per_run=100) == 16  # 10 s at 0.1 s: batched
    assert auto_chunk_size(200, 2, ticks_per_run=18_000) == 1  # 1800 s: one run a task


# ----------------------------------------------------------------------------- summary


def test_summary_statistics_against_hand_computed_values():
    vals = [1.0, 2.0, 3.0, 4.0, 10.0]
    recs = [{"run_id": f"r{i}", "seed": i, "variant": {"k": i % 2}, "status": "ok",
             "metrics": {"e": v, "ok": v < 5}} for i, v in enumerate(vals)]
    recs.append({"run_id": "bad", "seed": 99, "variant": {}, "status": "error",
                 "metrics": {"e": 1e9}})
    s = summarize(recs)
    e = s["e"]
    assert e["n"] == 5
    assert e["mean"] == pytest.approx(4.0)
    assert e["std"] == pytest.approx(math.sqrt(50.0 / 4.0))  # sample std, ddof = 1
    assert e["p95"] == pytest.approx(4.0 + 0.8 * 6.0)  # linear: position 0.95 * 4 = 3.8
    assert e["worst"] == {"value": 10.0, "seed": 4, "variant": {"k": 0}, "run_id": "r4"}
    assert s["ok"]["mean"] == pytest.approx(0.8) and s["ok"]["worst"]["seed"] == 4
    assert summarize(recs, higher_is_better=["e"])["e"]["worst"]["value"] == 1.0


# ----------------------------------------------------------------------------- executors


def test_seeds_and_variants_change_the_metrics(reference):
    # otherwise "identical on every executor" would prove nothing
    m = {r["run_id"]: r["metrics"]["rudder_rms_deg"] for r in reference.records}
    assert reference.counts["ok"] == 2 * RUNS
    assert len(set(m.values())) == len(m)
    assert set(reference.summary) >= {"rudder_rms_deg", "max_abs_rudder_deg"}


def test_store_files_match_returned_records(reference):
    store = CampaignStore(reference.out_dir)
    manifest = store.read_manifest()
    assert manifest["state"] == "complete" and manifest["finished"] == 2 * RUNS
    ondisk = store.records(manifest["run_ids"])
    assert [r["metrics"] for r in ondisk] == [r["metrics"] for r in reference.records]
    assert not list(store.runs_dir.glob(".*.tmp"))


# ----------------------------------------------------------------------------- resume


def test_resume_after_an_interrupted_campaign(scen, reference, tmp_path):
    seen = []

    def stop_after_four(rec):
        seen.append(rec["run_id"])
        if len(seen) == 4:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(scen, RUNS, AXES, executor="serial", out_dir=tmp_path,
                     on_record=stop_after_four, progress=False)
    store = CampaignStore(tmp_path)
    m = store.read_manifest()
    assert m["state"] == "interrupted" and m["finished"] == 4
    assert sorted(p.stem for p in store.runs_dir.glob("*.json")) == sorted(seen)
    res = run_campaign(scen, RUNS, AXES, executor="processes", workers=2, out_dir=tmp_path,
                       progress=False)
    assert (res.skipped, res.executed) == (4, 2 * RUNS - 4)
    assert _metrics(res) == _metrics(reference)
    again = run_campaign(scen, RUNS, AXES, executor="serial", out_dir=tmp_path, progress=False)
    assert (again.skipped, again.executed) == (2 * RUNS, 0)


def test_more_runs_on_the_same_store_add_seeds(scen, reference, tmp_path):
    run_campaign(scen, 2, AXES, executor="serial", out_dir=tmp_path, progress=False)
    res = run_campaign(scen, RUNS, AXES, executor="serial", out_dir=tmp_path, progress=False)
    assert (res.skipped, res.executed) == (4, 2 * RUNS - 4)
    assert _metrics(res) == _metrics(reference)


def test_store_refuses_a_different_campaign(scen, tmp_path):
    run_campaign(scen, 1, executor="serial", out_dir=tmp_path, progress=False)
    with pytest.raises(InputError, match="holds another campaign"):
        run_campaign(scen, 1, AXES, executor="serial", out_dir=tmp_path, progress=False)


def test_leftover_temp_files_are_removed_and_unreadable_runs_rerun(scen, reference, tmp_path):
    res = run_campaign(scen, RUNS, AXES, executor="serial", out_dir=tmp_path, progress=False)
    store = CampaignStore(tmp_path)
    (store.runs_dir / ".x.json.123.ab.tmp").write_text("{partial")
    victim = store.run_path(res.records[3]["run_id"])
    victim.write_text('{"run_id": "trunc')  # as if written by a non-atomic tool
    again = run_campaign(scen, RUNS, AXES, executor="serial", out_dir=tmp_path, progress=False)
    assert again.executed == 1 and _metrics(again) == _metrics(reference)
    assert not list(store.runs_dir.glob(".*.tmp"))


@pytest.mark.parametrize("executor", ["processes"])
def test_ctrl_c_leaves_a_consistent_store_and_the_command_resumes(tmp_path, executor):
    text = (ROOT / "workbench" / "sim" / "scenarios" / f"{SCENARIO}.toml").read_text()
    text = text.replace("duration = 1800.0", "duration = 20.0")
    assert "duration = 20.0" in text
    scen_file = tmp_path / "short.toml"
    scen_file.write_text(text)
    out = tmp_path / "store"
    # 20 seeds x 2 variants: chunks of 5 runs (auto_chunk_size), so the first chunk stored
    # leaves seven to interrupt
    runs = 20
    cmd = [sys.executable, "-m", "workbench", "campaign", str(scen_file), "--runs", str(runs),
           "--vary", "environment.wind.speed=5,12", "--executor", executor, "--workers", "2",
           "--out", str(out), "--json"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    # the command starts with SIGINT at its default: a test runner's worker may ignore
    # SIGINT, and an ignored signal is inherited (Python then raises no KeyboardInterrupt)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            cwd=tmp_path, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # the signal goes once two runs are stored; the bound only guards against a hang (on a
    # loaded machine the start-up alone can outlast a short bound, and a signal sent before
    # the first runs are stored leaves nothing to check)
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline and proc.poll() is None and len(
            list((out / "runs").glob("*.json")) if (out / "runs").is_dir() else []) < 2:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert json.loads(stdout)["type"] == "KeyboardInterrupt"
    store = CampaignStore(out)
    manifest = store.read_manifest()
    assert manifest["state"] == "interrupted"
    files = sorted(store.runs_dir.glob("*.json"))
    finished = len(files)
    assert 2 <= finished < 2 * runs  # enough runs that the signal lands mid-campaign
    for f in files:  # every stored record is complete
        rec = json.loads(f.read_text())
        assert rec["run_id"] == f.stem and rec["status"] == "ok"
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["skipped"] == finished and doc["executed"] == 2 * runs - finished
    assert doc["counts"]["ok"] == 2 * runs and store.read_manifest()["state"] == "complete"


# ----------------------------------------------------------------------------- failures


def fail_on_seed_3(scenario, overrides, seed):
    """A worker whose run of seed 3 raises (top level: picklable for processes)."""
    if seed == 3:
        raise RuntimeError("injected failure for seed 3")
    return run_one(scenario, overrides, seed)


def die_on_seed_2(scenario, overrides, seed):
    """A worker whose process dies on seed 2 (as a segfault in a native library would)."""
    if seed == 2:
        os._exit(3)
    return run_one(scenario, overrides, seed)


@pytest.mark.parametrize("executor", ["serial", "processes"])
def test_a_failing_run_is_recorded_and_the_others_go_on(scen, reference, tmp_path, executor):
    res = run_campaign(scen, RUNS, AXES, executor=executor, workers=2, out_dir=tmp_path,
                       worker=fail_on_seed_3, progress=False, chunk_size=2)
    base = reference.records[0]["seed"]
    assert base == 1  # [scenario].seed of the built-in scenario
    failed = [r for r in res.records if r["status"] == "error"]
    assert [r["seed"] for r in failed] == [3, 3]  # one per variant
    assert "RuntimeError: injected failure for seed 3" in failed[0]["message"]
    assert "fail_on_seed_3" in failed[0]["traceback"]
    ok_ref = [x for x in _metrics(reference) if not x[0].endswith("-seed3")]
    assert [x for x in _metrics(res) if not x[0].endswith("-seed3")] == ok_ref
    assert res.counts == {"ok": 2 * RUNS - 2, "diverged": 0, "error": 2}
    assert res.summary["rudder_rms_deg"]["n"] == 2 * RUNS - 2
    # a recorded error is deterministic: not re-run on resume unless asked
    assert run_campaign(scen, RUNS, AXES, executor="serial", out_dir=tmp_path,
                        worker=fail_on_seed_3, progress=False).executed == 0
    fixed = run_campaign(scen, RUNS, AXES, executor="serial", out_dir=tmp_path,
                         retry_errors=True, progress=False)
    assert fixed.executed == 2 and _metrics(fixed) == _metrics(reference)


def test_runs_lost_with_a_dead_worker_are_recorded_then_rerun(scen, reference, tmp_path):
    res = run_campaign(scen, RUNS, AXES, executor="processes", workers=2, out_dir=tmp_path,
                       worker=die_on_seed_2, progress=False, chunk_size=1)
    lost = [r for r in res.records if r["status"] == "error"]
    assert lost and all(r.get("executor_failure") for r in lost)
    assert any("seed2" in r["run_id"] for r in lost)
    assert all(r["status"] == "ok" for r in res.records if r not in lost)
    again = run_campaign(scen, RUNS, AXES, executor="processes", workers=2, out_dir=tmp_path,
                         progress=False)
    assert again.executed == len(lost) and _metrics(again) == _metrics(reference)


def test_bad_arguments_are_rejected(scen, tmp_path):
    with pytest.raises(InputError, match="executor = 'threads'"):
        run_campaign(scen, 1, executor="threads", out_dir=tmp_path)
    with pytest.raises(InputError, match="workers = 0"):
        run_campaign(scen, 1, workers=0, out_dir=tmp_path)
    with pytest.raises(InputError, match="needs executor = 'dask'"):
        run_campaign(scen, 1, executor="processes", scheduler="tcp://x:1", out_dir=tmp_path)
    with pytest.raises(WorkbenchError, match="environment.wind.speed = -3.0"):  # scenario says no
        run_campaign(scen, 1, [("environment.wind.speed", [-3.0])], out_dir=tmp_path)


# ----------------------------------------------------------------------------- CLI


def test_cli_json_contract_plots_and_quiet_progress(tmp_path, capsys):
    from workbench.cli import main

    out = tmp_path / "c"
    rc = main(["campaign", SCENARIO, "--runs", "2", "--vary", "scenario.duration=10,20",
               "--executor", "serial", "--out", str(out), "--json", "--plot"])
    cap = capsys.readouterr()
    assert rc == 0 and cap.err == ""  # no progress bar under --json
    doc = json.loads(cap.out)
    assert doc["scenario"] == SCENARIO and len(doc["runs"]) == 4
    assert {"seed", "variant", "metrics", "status"} <= set(doc["runs"][0])
    assert [r["seed"] for r in doc["runs"]] == [1, 2, 1, 2]
    assert doc["runs"][2]["variant"] == {"scenario.duration": 20}
    assert doc["runs"][2]["metrics"]["sim_time_s"] == pytest.approx(20.0)
    s = doc["summary"]["rudder_rms_deg"]
    assert {"mean", "std", "p95", "worst"} <= set(s)
    assert {"value", "seed", "variant"} <= set(s["worst"])
    vals = [r["metrics"]["rudder_rms_deg"] for r in doc["runs"]]
    assert s["mean"] == pytest.approx(np.mean(vals)) and s["worst"]["value"] == max(vals)
    for key in ("distributions", "envelope"):
        assert Path(doc["plots"][key]).stat().st_size > 10_000
    assert any(Path(doc["plots"]["worst"]).iterdir())
    # per-variant summaries: each over its own two seeds
    assert [v["variant"] for v in doc["variants"]] == [{"scenario.duration": 10},
                                                       {"scenario.duration": 20}]
    v20 = doc["variants"][1]["summary"]["rudder_rms_deg"]
    assert v20["n"] == 2 and v20["mean"] == pytest.approx(np.mean(vals[2:]))


def test_progress_bar_shows_rate_and_eta(scen, tmp_path, capsys):
    run_campaign(scen, 3, executor="serial", out_dir=tmp_path, progress=True)
    err = capsys.readouterr().err
    assert "3/3" in err and "run/s" in err and "<00:00" in err  # count, rate, ETA


def test_worst_run_replot_is_identical(scen, reference, tmp_path):
    # determinism: the worst run simulated again gives its stored metrics
    from workbench.plots.campaign import plot_worst_run, worst_record

    worst = worst_record(reference.records, reference.summary, "rudder_rms_deg")
    assert worst["run_id"] == reference.summary["rudder_rms_deg"]["worst"]["run_id"]
    out = plot_worst_run(scen, worst, tmp_path)
    assert out["identical"] is True


def test_serial_processes_and_dask_give_identical_metrics(scen, reference, tmp_path,
                                                         dask_cluster):
    procs = run_campaign(scen, RUNS, AXES, executor="processes", workers=2,
                         out_dir=tmp_path / "p", progress=False)
    # on the file's two-worker cluster (the executor's own private cluster gives the
    # reference's metrics too: test_interrupting_a_parallel_campaign_keeps_finished_runs)
    dask = run_campaign(scen, RUNS, AXES, executor="dask", pool=dask_cluster[1],
                        out_dir=tmp_path / "d", progress=False)
    assert _metrics(procs) == _metrics(reference)
    assert _metrics(dask) == _metrics(reference)
    # the work really was spread over two worker processes
    assert len({r["worker"] for r in procs.records}) == 2
    assert len({r["worker"] for r in dask.records}) == 2
    assert procs.summary == reference.summary == dask.summary


def test_an_existing_dask_cluster_by_address_and_a_reused_client(scen, reference, tmp_path,
                                                                 dask_cluster):
    # regression: a scattered scenario with a content-hashed key was released by the
    # first campaign while the second one's tasks depended on it
    cluster, client = dask_cluster
    for i in range(2):
        res = run_campaign(scen, RUNS, AXES, executor="dask", pool=client,
                           out_dir=tmp_path / str(i), progress=False)
        assert _metrics(res) == _metrics(reference)
    assert client.status == "running"  # a pool given is not closed
    res = run_campaign(scen, RUNS, AXES, executor="dask",
                       scheduler=cluster.scheduler_address, out_dir=tmp_path / "addr",
                       progress=False)
    assert _metrics(res) == _metrics(reference)
    assert len(cluster.scheduler_info["workers"]) == 2  # the cluster outlives the campaign


@pytest.mark.parametrize("executor", ["processes", "dask"])
def test_interrupting_a_parallel_campaign_keeps_finished_runs(scen, reference, tmp_path,
                                                             executor):
    # a KeyboardInterrupt in the parent while workers are busy: queued tasks are
    # cancelled, the pool/cluster is shut down, every stored run stays valid
    seen = []

    def stop_after_three(rec):
        seen.append(rec["run_id"])
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(scen, RUNS, AXES, executor=executor, workers=2, out_dir=tmp_path,
                     on_record=stop_after_three, progress=False, chunk_size=1)
    store = CampaignStore(tmp_path)
    assert store.read_manifest()["state"] == "interrupted"
    assert sorted(p.stem for p in store.runs_dir.glob("*.json")) == sorted(seen)
    res = run_campaign(scen, RUNS, AXES, executor="serial", out_dir=tmp_path, progress=False)
    assert (res.skipped, res.executed) == (3, 2 * RUNS - 3)
    assert _metrics(res) == _metrics(reference)
