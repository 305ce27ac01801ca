"""Campaign stores that adopt nothing that is not theirs, and survive their workers.

Invariants: a store never summarises a run of another scenario, variant or
seed, nor an edited record (edited records are computed again and come back
with their true values); a store without a manifest is refused; two campaigns
never share a store; a killed worker process does not fail the campaign (the
pool is rebuilt and the run resubmitted, a bounded number of times); a
campaign with failed runs exits non-zero; workers die with the campaign.
"""

from __future__ import annotations

import functools
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from plants.errors import InputError
from workbench.campaign import executors, runner
from workbench.campaign.guard import intact, store_lock
from workbench.campaign.runner import CampaignStore, run_campaign, run_one
from workbench.sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SCEN = "cargo-nomoto2-heading"


@pytest.fixture(scope="module")
def scen():
    return load_scenario(SCEN).with_overrides({"scenario.duration": 5.0})


def _campaign(scen, out, **kw):
    kw.setdefault("executor", "serial")
    return run_campaign(scen, kw.pop("runs", 2), kw.pop("axes", []), out_dir=out,
                        progress=False, **kw)


def test_records_are_sealed_and_attributed(scen, tmp_path):
    res = _campaign(scen, tmp_path / "c")
    fp = runner.scenario_fingerprint(scen)
    for rec in res.records:
        assert intact(rec) and rec["scenario_fingerprint"] == fp
        on_disk = json.loads((tmp_path / "c" / "runs" / f"{rec['run_id']}.json").read_text())
        assert intact(on_disk)


@pytest.mark.parametrize(("field", "value", "match"), [
    ("scenario_fingerprint", "0123456789abcdef", r"is of scenario data '0123456789abcdef'"),
    ("scenario_fingerprint", None, r"carries no scenario fingerprint"),
    ("seed", 99, r"is of seed 99, expected"),
    ("variant", {"scenario.duration": 7.0}, r"is of variant"),
])
def test_a_record_of_another_run_refuses_the_store(scen, tmp_path, field, value, match):
    out = tmp_path / "c"
    res = _campaign(scen, out)
    p = out / "runs" / f"{res.records[0]['run_id']}.json"
    rec = json.loads(p.read_text())
    if value is None:
        rec.pop(field)
    else:
        rec[field] = value
    p.write_text(json.dumps(rec))
    with pytest.raises(InputError, match=match):
        _campaign(scen, out)


def test_an_edited_record_is_computed_again(scen, tmp_path):
    out = tmp_path / "c"
    res = _campaign(scen, out)
    truth = res.records[0]["metrics"]
    key = next(k for k, v in truth.items() if isinstance(v, float))
    p = out / "runs" / f"{res.records[0]['run_id']}.json"
    rec = json.loads(p.read_text())
    rec["metrics"][key] = -12345.0  # a nicer number, edited in
    p.write_text(json.dumps(rec))
    again = _campaign(scen, out)
    assert again.executed == 1 and again.skipped == 1
    assert again.records[0]["metrics"][key] == truth[key]


def test_a_baseline_never_summarises_an_edited_record(scen, tmp_path):
    from workbench.campaign.baseline import load_summary

    out = tmp_path / "c"
    res = _campaign(scen, out)
    assert load_summary(out)["runs"] == 2
    p = out / "runs" / f"{res.records[1]['run_id']}.json"
    rec = json.loads(p.read_text())
    rec["status"] = "ok" if rec["status"] != "ok" else "error"
    p.write_text(json.dumps(rec))
    with pytest.raises(InputError, match=r"was edited or is not of this campaign"):
        load_summary(out)


def test_a_foreign_run_file_outside_the_plan_refuses_the_store(scen, tmp_path):
    out = tmp_path / "c"
    _campaign(scen, out)
    (out / "runs" / "base-seed77.json").write_text(json.dumps(
        {"run_id": "base-seed77", "seed": 77, "variant": {}, "status": "ok", "metrics": {"x": 1},
         "scenario_fingerprint": "ffffffffffffffff"}))
    with pytest.raises(InputError, match=r"base-seed77.json is of scenario data 'ffff"):
        _campaign(scen, out)


def test_a_store_without_manifest_is_refused(scen, tmp_path):
    out = tmp_path / "c"
    _campaign(scen, out)
    (out / "manifest.json").unlink()
    with pytest.raises(InputError, match=r"holds run records but no manifest.json"):
        _campaign(scen, out)


def test_two_campaigns_cannot_share_a_store(scen, tmp_path):
    out = tmp_path / "c"
    with store_lock(out):
        with pytest.raises(InputError, match=rf"campaign store {out} is in use by another "
                                             rf"campaign \(pid {os.getpid()}\)"):
            _campaign(scen, out)
    assert _campaign(scen, out).executed == 2  # the lock is gone with its holder


def _crash_once(marker, scenario, overrides, seed):
    """A worker that kills its own process the first time it sees seed 2 (a marker file
    outside the store remembers it)."""
    marker = Path(marker)
    if seed == 2 and not marker.exists():
        marker.write_text(str(os.getpid()))
        os._exit(9)
    return run_one(scenario, overrides, seed)


def _crash_always(scenario, overrides, seed):
    if seed == 2:
        os._exit(9)
    return run_one(scenario, overrides, seed)


def test_a_killed_worker_is_survived_by_rebuilding_the_pool(scen, tmp_path):
    # the marker travels with the task (workers fork from a server started earlier, so
    # they do not see environment variables set now)
    res = _campaign(scen, tmp_path / "c", runs=4, executor="processes", workers=2,
                    worker=functools.partial(_crash_once, str(tmp_path / "crashed")),
                    chunk_size=1)
    assert (tmp_path / "crashed").exists()
    assert res.counts["ok"] == 4 and res.counts["error"] == 0
    ref = _campaign(scen, tmp_path / "ref", runs=4)
    assert [r["metrics"] for r in res.records] == [r["metrics"] for r in ref.records]


def test_a_worker_that_always_dies_is_bounded(scen, tmp_path, monkeypatch):
    monkeypatch.setattr(executors, "MAX_POOL_REBUILDS", 1)
    res = _campaign(scen, tmp_path / "c", runs=3, executor="processes", workers=1,
                    worker=_crash_always, chunk_size=1)
    bad = [r for r in res.records if r["seed"] == 2]
    assert bad[0]["status"] == "error" and bad[0]["executor_failure"]
    assert "worker process" in bad[0]["message"]


def test_a_campaign_with_a_failed_run_exits_non_zero(tmp_path, capsys):
    from workbench.cli import main

    p = tmp_path / "s.toml"
    # a swept damping of -1 passes the sweep's parsing and fails when the run builds its
    # controller: the run is stored as an error (an initial state beyond the physics is
    # refused by the scenario check before any run, so it cannot serve here); the damping
    # of 1 builds (a campaign none of whose variants builds is refused before any run)
    # and its run fails at its first step (the table gives the PID no heading to read)
    p.write_text('[scenario]\nname = "spin"\nduration = 2.0\ntick = 0.1\n\n'
                 '[ship]\nname = "cargo-nomoto1"\n\n[controller]\ntype = "heading-pid"\n\n'
                 '[reference]\nheading = 10.0\n')
    rc = main(["campaign", str(p), "--runs", "1", "--executor", "serial",
               "--out", str(tmp_path / "c"), "--json", "--vary", "controller.zeta=-1,1"])
    doc = json.loads(capsys.readouterr().out)
    assert doc["runs"][0]["status"] != "ok"
    assert rc == 1


WATCH_CHILD = textwrap.dedent("""
    import os, sys, time
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor
    from workbench.campaign.guard import worker_init

    def pid_then_sleep(_):
        return os.getpid()

    if __name__ == "__main__":
        ex = ProcessPoolExecutor(1, mp_context=mp.get_context("forkserver"),
                                 initializer=worker_init, initargs=(os.getpid(),))
        print(ex.submit(pid_then_sleep, 0).result(), flush=True)
        time.sleep(120)
""")


def test_workers_end_when_the_campaign_process_dies(tmp_path):
    script = tmp_path / "child.py"
    script.write_text(WATCH_CHILD)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True,
                            env=env)
    try:
        worker = int(proc.stdout.readline())
        os.kill(worker, 0)  # alive while the campaign lives
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        for _ in range(100):
            try:
                os.kill(worker, 0)
            except ProcessLookupError:
                break
            time.sleep(0.05)
        else:
            pytest.fail(f"worker {worker} outlived its campaign")
    finally:
        if proc.poll() is None:
            proc.kill()


def test_store_refuses_names_that_leave_it(scen, tmp_path):
    """Run files are named by run ids (hex digests and seeds): nothing outside runs/."""
    out = tmp_path / "c"
    _campaign(scen, out, axes=[("scenario.duration", [3.0, 4.0])], runs=1)
    files = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert files[0] == ".lock" and files[1] == "manifest.json"
    assert all(f.startswith("runs/v") and f.endswith(".json") for f in files[2:])
    assert CampaignStore(out).read_manifest()["state"] == "complete"
