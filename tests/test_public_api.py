"""The public API of ``import workbench as wb``: objects in the loop, campaigns by variant.

Each check compares the object path with the scenario path it replaces (the same
loop, so bit-identical metrics are the reference), or an executor with another
(a run depends only on its variant and seed), or a figure/table with the records
it summarises.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import workbench as wb
from plants.errors import InputError
from workbench.sim.scenario import SCENARIO_DIR, ScenarioError

ROOT = Path(__file__).resolve().parents[1]
FAST = "cargo-nomoto2-heading"  # Nomoto cargo ship: the fast development loop

# A controller class as a notebook cell defines it: its module is __main__, so
# pickle cannot import it by name; cloudpickle must carry it by value.
NOTEBOOK_CELL = '''
import math
class HoldHeading:
    commands = ("delta",)
    rate_hz = 5.0
    def __init__(self, kp, kd):
        self.kp, self.kd = kp, kd
        self.calls = 0
    def reset(self):
        self.calls = 0
    def step(self, t, estimate, reference):
        self.calls += 1
        e = (estimate["psi"] - reference["psi_d"] + math.pi) % (2 * math.pi) - math.pi
        return {"delta": max(-0.6, min(0.6, -self.kp * e - self.kd * estimate["r"]))}
'''


def _notebook_class():
    ns: dict = {"__name__": "__main__"}
    exec(compile(NOTEBOOK_CELL, "<notebook cell>", "exec"), ns)
    return ns["HoldHeading"]


def test_import_workbench_is_light():
    # the CLI's start-up: the package must not import numpy/casadi/matplotlib
    code = ("import sys, workbench; print(sorted(m for m in ('numpy', 'casadi', 'matplotlib', "
            "'control') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, check=True)
    assert out.stdout.strip() == "[]"


def test_every_public_name_resolves_and_campaign_is_callable():
    for name in wb.__all__:
        assert getattr(wb, name) is not None, name
    import workbench.campaign.runner  # noqa: F401 - importing the subpackage must not hide wb.campaign

    assert callable(wb.campaign) and callable(wb.run)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        wb.nope  # noqa: B018


def test_registered_controller_as_object_gives_the_same_run():
    # the object path is the scenario path with the parts handed in: same metrics, same log
    from workbench.sim.engine import build

    sc = wb.load_scenario(FAST).with_overrides({"scenario.duration": 200.0})
    ref = wb.run(sc, seed=3, progress=False)
    cl = build(sc, 3)
    obj = wb.run(sc, seed=3, controller=cl.controller, observer=cl.observer, plant=cl.plant,
                 progress=False)
    assert json.dumps(obj.metrics, sort_keys=True) == json.dumps(ref.metrics, sort_keys=True)
    np.testing.assert_array_equal(obj.log.X, ref.log.X)
    # the given object is copied per run, not consumed
    again = wb.run(sc, seed=3, controller=cl.controller, progress=False)
    assert json.dumps(again.metrics, sort_keys=True) == json.dumps(ref.metrics, sort_keys=True)


def test_run_without_a_scenario_file_equals_the_same_scenario_from_a_dict():
    Hold = _notebook_class()
    kw = dict(plant="kvlcc2", duration=120.0, reference={"heading": [[0.0, 0.0], [10.0, 5.0]]},
              sensors=[wb.Sensor("heading", noise=0.1, rate_hz=10.0), wb.Sensor("rot")],
              actuators=[wb.Actuator("rudder", dead_time=0.5)],
              environment=wb.Environment(wind=wb.Wind(8.0, 30.0)))
    a = wb.run(None, controller=Hold(2.0, 60.0), seed=4, progress=False, **kw)
    sc = wb.Scenario.from_dict({
        "scenario": {"name": "kvlcc2-run", "duration": 120.0},
        "ship": {"name": "kvlcc2"},
        "reference": {"heading": [[0.0, 0.0], [10.0, 5.0]]},
        "sensors": {"heading": {"noise": 0.1, "rate_hz": 10.0}, "rot": {}},
        "actuators": {"rudder": {"dead_time": 0.5}},
        "environment": {"wind": {"speed": 8.0, "direction": 30.0}},
        "metrics": {"sets": ["basic", "heading"]}})
    b = wb.run(sc, controller=Hold(2.0, 60.0), seed=4, progress=False)
    # bit for bit, a NaN figure (no steady tick in 120 s) equal to itself
    assert a.status == "ok" and json.dumps(a.metrics, sort_keys=True) == \
        json.dumps(b.metrics, sort_keys=True)
    assert a.log.has("meas.heading") and a.log.has("env.wind_speed")
    # the wind reached the plant: its mean is the given 8 m/s within the gust spread
    assert abs(float(np.mean(a.log.series("env.wind_speed"))) - 8.0) < 2.0
    # controller at its own rate_hz (5 Hz): one command change at most every 2 ticks
    d = a.log.series("cmd.delta")
    assert np.all(d[1::2] == d[0:-1:2])


def test_scenario_from_dict_validates_like_a_file():
    path = SCENARIO_DIR / "kvlcc2-heading-autopilot.toml"
    with path.open("rb") as fh:
        raw = tomllib.load(fh)
    assert wb.Scenario.from_dict(raw).data == wb.load_scenario(path).data
    raw["sensors"]["heading"]["noise"] = -1.0
    with pytest.raises(ScenarioError, match=r"sensors\.heading\.noise = -1\.0: expected"):
        wb.Scenario.from_dict(raw)
    with pytest.raises(ScenarioError, match="Sensor"):
        wb.Sensor("sonar")


def test_bad_objects_are_refused_with_what_to_change():
    class NoStep:
        commands = ("delta",)

    class WrongInput:
        commands = ("rudder",)

        def step(self, t, est, ref):
            return {"rudder": 0.0}

    with pytest.raises(InputError, match="no method step"):
        wb.run(FAST, controller=NoStep(), duration=10.0)
    with pytest.raises(InputError, match=r"commands \['rudder'\] are not inputs of cargo-nomoto2"):
        wb.run(FAST, controller=WrongInput(), duration=10.0)
    with pytest.raises(InputError, match="expected an instance"):
        wb.run(FAST, controller=WrongInput, duration=10.0)
    with pytest.raises(InputError, match="expected a plants.core.Plant"):
        wb.run(FAST, plant=object(), duration=10.0)
    with pytest.raises(InputError, match="give plant="):
        wb.run(None, duration=10.0)


def test_a_notebook_controller_gives_the_same_metrics_on_every_executor(tmp_path):
    # objects travel by cloudpickle to worker processes and Dask workers; a run depends
    # only on its variant and seed, so the metrics are identical on each executor
    pytest.importorskip("distributed")
    Hold = _notebook_class()
    kw = dict(runs=2, duration=120.0, vary={"sensors.heading.noise": [0.1, 0.4]},
              controller=Hold(2.0, 60.0), progress=False, workers=2)
    runs = {ex: wb.campaign(FAST, executor=ex, out=tmp_path / ex, **kw)
            for ex in ("serial", "processes", "dask")}
    metrics = {ex: [r["metrics"] for r in c.records] for ex, c in runs.items()}
    assert all(c.counts["ok"] == 4 for c in runs.values())
    assert metrics["processes"] == metrics["serial"] == metrics["dask"]
    assert len({r["worker"] for r in runs["processes"].records}) >= 1
    # noise matters: the variants differ (else the comparison proves nothing)
    assert metrics["serial"][0] != metrics["serial"][2]
    # a store of another controller is refused, not mixed
    with pytest.raises(InputError, match="holds another campaign"):
        wb.campaign(FAST, executor="serial", out=tmp_path / "serial",
                    **{**kw, "controller": Hold(3.0, 60.0)})


def test_sweeping_a_table_an_object_replaces_is_refused():
    Hold = _notebook_class()
    with pytest.raises(InputError, match="'controller.zeta': the controller is an object"):
        wb.campaign(FAST, controller=Hold(1.0, 1.0), runs=1, duration=10.0,
                    vary={"controller.zeta": [0.7, 1.0]}, executor="serial")


def test_a_script_without_main_guard_is_told_what_to_change(tmp_path):
    # worker processes import the main script again; a campaign at import time kills
    # them, and the error names the fix instead of a bare BrokenProcessPool
    script = tmp_path / "study.py"
    script.write_text(NOTEBOOK_CELL + (
        "import workbench as wb\n"
        f"wb.campaign({FAST!r}, controller=HoldHeading(1.0, 1.0), runs=1, duration=10.0,\n"
        "            executor='processes', workers=1, progress=False)\n"))
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         cwd=tmp_path, timeout=300)
    assert out.returncode != 0
    assert 'if __name__ == "__main__":' in out.stderr and "InputError" in out.stderr


def test_an_object_that_cannot_travel_is_named():
    import threading

    Hold = _notebook_class()
    bad = Hold(1.0, 1.0)
    bad.lock = threading.Lock()
    with pytest.raises(InputError, match="cannot be (copied|sent)"):
        wb.campaign(FAST, controller=bad, runs=1, duration=10.0, executor="processes")


def test_plant_to_nlsys_linearises_to_the_exact_jacobian():
    # python-control's numerical linearisation of the named NonlinearIOSystem equals
    # the plant's exact (AD) Jacobians at a turning point (away from the MMG kinks)
    import control

    plant = wb.load_ship("mariner")
    sys_ = plant.to_nlsys()
    assert sys_.state_labels == plant.state_names and sys_.input_labels == plant.input_names
    x, u = (np.array(v, dtype=float) for v in plant.straight_run(plant.service_speed))
    x[plant.state_index("v")] = 0.3
    x[plant.state_index("r")] = 0.004
    lin = control.linearize(sys_, x, u)
    A, B, _ = plant.jacobians(x, u)
    np.testing.assert_allclose(lin.A, A, rtol=1e-4, atol=1e-7)
    np.testing.assert_allclose(lin.B, B, rtol=1e-4, atol=1e-7)
    with_w = wb.to_nlsys(wb.load_ship("kvlcc2"), disturbances=True)
    assert with_w.input_labels[2:] == wb.load_ship("kvlcc2").disturbance_names


def test_run_plot_returns_a_figure_and_writes_only_with_a_path(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    res = wb.run("kvlcc2-heading-autopilot", duration=60.0, progress=False)
    before = set(tmp_path.iterdir())
    fig = res.plot()
    assert isinstance(fig, Figure) and len(fig.axes) >= 4 and set(tmp_path.iterdir()) == before
    track = res.plot("track", path=tmp_path / "track.png")
    assert isinstance(track, Figure) and (tmp_path / "track.png").stat().st_size > 0
    with pytest.raises(InputError, match="kind = 'bode'"):
        res.plot("bode")
    loaded = wb.load_result(_saved(res, tmp_path / "run"))
    assert isinstance(loaded.plot("track"), Figure)
    from workbench.design.maneuvers import turning_circle

    ship = wb.load_ship("cargo-nomoto2")
    turn = turning_circle(ship, math.radians(35.0))
    assert isinstance(turn.plot(ship), Figure) and set(tmp_path.iterdir()) == before | {
        tmp_path / "track.png", tmp_path / "run"}


def _saved(res, path):
    from workbench.sim.results import save_result

    save_result(res, path, res.source)
    return path


@pytest.fixture(scope="module")
def sweep():
    return wb.campaign(FAST, runs=3, duration=200.0, executor="serial", progress=False,
                       vary={"sensors.heading.noise": [0.05, 0.2, 0.5]})


def test_table_per_variant_leaves_constants_out_and_writes_csv(sweep, tmp_path):
    rows = sweep.table(tmp_path / "t.csv")
    assert [r["sensors.heading.noise"] for r in rows] == [0.05, 0.2, 0.5]
    assert all(r["runs"] == 3 and r["ok"] == 3 for r in rows)
    # constants (same value in every run) are left out: completed, sim_time_s
    assert not any(k.startswith(("completed", "sim_time_s")) for k in rows[0])
    # the median over a variant's seeds, checked against the records
    recs = [r for r in sweep.records if r["variant"]["sensors.heading.noise"] == 0.5]
    med = float(np.median([r["metrics"]["est_psi_rms_deg"] for r in recs]))
    assert rows[2]["est_psi_rms_deg median"] == pytest.approx(med, rel=1e-12)
    # estimation error follows the heading noise (0.05 -> 0.5 deg): the sweep means something
    assert rows[0]["est_psi_rms_deg median"] < rows[2]["est_psi_rms_deg median"]
    text = (tmp_path / "t.csv").read_text().splitlines()
    assert len(text) == 4 and text[0].startswith("sensors.heading.noise,variant,runs")


def test_worst_only_where_the_sense_is_declared(sweep):
    worst = sweep.worst("est_psi_rms_deg", 2)
    vals = [r["metrics"]["est_psi_rms_deg"] for r in sweep.records]
    assert worst[0]["value"] == max(vals) and worst[0]["variant_label"] == "noise=0.5"
    assert worst[0]["value"] >= worst[1]["value"]
    with pytest.raises(InputError, match="no declared sense"):
        sweep.worst("final_y_m")


def test_campaign_figures_by_variant(sweep, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from workbench.campaign.analysis import varying_metrics

    fig = sweep.plot()  # metric vs swept noise, median and 5-95 % band
    n = len(varying_metrics(sweep.records))
    assert len([a for a in fig.axes if a.get_visible()]) == n
    ax = next(a for a in fig.axes if a.get_ylabel() == "est_psi_rms_deg [deg]")  # with its unit
    x, med = ax.lines[0].get_data()
    recs = [r for r in sweep.records if r["variant"]["sensors.heading.noise"] == 0.2]
    assert list(x) == [0.05, 0.2, 0.5]
    assert med[1] == pytest.approx(np.median([r["metrics"]["est_psi_rms_deg"] for r in recs]))
    hist = sweep.plot("hist", metrics=["est_psi_rms_deg", "final_y_m"], path=tmp_path / "h.png")
    titles = [a.get_title() for a in hist.axes if a.get_visible()]
    assert titles == ["est_psi_rms_deg", "final_y_m (no declared sense)"]
    labels = [t.get_text() for t in hist.axes[0].get_legend().get_texts()]
    assert labels[:3] == ["noise=0.05", "noise=0.2", "noise=0.5"] and "seed" in labels[3]
    assert (tmp_path / "h.png").stat().st_size > 0


def test_per_variant_baseline_catches_what_the_pooled_numbers_hide(sweep):
    # swap two variants' runs: pooled statistics are unchanged, per-variant ones are not
    from workbench.campaign.baseline import check_baseline, make_baseline

    doc = {"scenario": sweep.scenario, "runs": len(sweep.records), "summary": sweep.summary,
           "variants": sweep.by_variant()}
    base = make_baseline(doc, metrics=["est_psi_rms_deg"])
    assert set(base["variants"]) == {v["variant_id"] for v in doc["variants"]}
    assert check_baseline(base, doc).passed
    swapped = [dict(v) for v in doc["variants"]]
    swapped[0]["summary"], swapped[2]["summary"] = swapped[2]["summary"], swapped[0]["summary"]
    res = check_baseline(base, {**doc, "variants": swapped})
    assert not res.passed
    assert all(c["passed"] for c in res.checks if "variant" not in c)
    assert {c["variant"] for c in res.failures()} == {"sensors.heading.noise=0.05",
                                                     "sensors.heading.noise=0.5"}


def test_scenarios_show_prints_the_file(capsys):
    from workbench.cli import main

    assert main(["scenarios", "show", FAST]) == 0
    out = capsys.readouterr().out
    text = (SCENARIO_DIR / f"{FAST}.toml").read_text()
    # the file as it is, then the settings in effect as TOML comments: still the same file
    assert out.startswith(text) and "# ---- settings in effect" in out[len(text):]
    assert all(not line or line.startswith("#") for line in out[len(text):].splitlines())
    assert tomllib.loads(out) == tomllib.loads(text)
    assert main(["scenarios", "show"]) == 2
    assert "expected a scenario NAME" in capsys.readouterr().err


def test_progress_flag_forces_a_bar_with_redirected_output(capsys, tmp_path):
    from workbench.cli import main

    args = ["campaign", FAST, "--runs", "2", "--executor", "serial", "--out", str(tmp_path / "c"),
            "--vary", "scenario.duration=30,60"]
    assert main(args + ["--progress"]) == 0
    err = capsys.readouterr().err
    assert "campaign" in err and "4/4" in err
    args[args.index("--out") + 1] = str(tmp_path / "d")
    assert main(args + ["--no-progress"]) == 0
    assert "4/4" not in capsys.readouterr().err


def test_long_run_progress_bar(capsys):
    res = wb.run(FAST, duration=60.0, progress=True)
    err = capsys.readouterr().err
    assert res.status == "ok" and "60/60" in err and "run cargo-nomoto2-heading" in err


def test_readme_example_controller_runs():
    # the README's own-controller example, extracted and executed as written
    text = (ROOT / "README.md").read_text()
    start = text.index("<!-- example: own-controller -->")
    block = text[start:].split("```python\n", 1)[1].split("```", 1)[0]
    ns: dict = {"__name__": "__main__"}
    exec(compile(block, "README.md", "exec"), ns)
    res = ns["res"]
    assert res.status == "ok"
    # the heading steps are reached on the full MMG plant: steady error well under a degree
    assert res.metrics["heading_error_steady_rms_deg"] < 1.0
    assert math.isfinite(res.metrics["rudder_rms_deg"])
    cls = next(v for v in ns.values() if isinstance(v, type) and hasattr(v, "commands"))
    lines = block[block.index(f"class {cls.__name__}"):].splitlines()
    end = next(i for i, line in enumerate(lines[1:], 1) if line and not line[0].isspace())
    body = [line for line in lines[:end] if line.strip()]
    assert len(body) <= 15, f"the README promises a 15-line controller, it has {len(body)}"


def test_api_md_lists_every_public_name_with_a_runnable_example():
    import doctest

    doc = (ROOT / "docs" / "api.md").read_text()
    finder = doctest.DocTestFinder(recurse=False)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for name in wb.__all__:
        assert f"`wb.{name}" in doc, f"docs/api.md does not list wb.{name}"
        obj = getattr(wb, name)
        assert obj.__doc__ and ">>>" in obj.__doc__, f"wb.{name}: no example in its docstring"
        tests = [t for t in finder.find(obj, name) if t.examples]
        assert tests, name
        for t in tests:
            runner.run(t)
    assert runner.failures == 0


def test_readme_design_path_example_runs():
    """The README's design-path block, executed as written: the KVLCC2 (course
    unstable, K and T < 0) design gives a peaked 10 deg response with a small
    overshoot (a few per cent; tests/test_design_path.py checks it against the
    nonlinear closed loop)."""
    text = (ROOT / "README.md").read_text()
    start = text.index("## Design path: Nomoto to heading PID")
    block = text[start:].split("```python\n", 1)[1].split("```", 1)[0]
    ns: dict = {"__name__": "__main__"}
    exec(compile(block, "README.md", "exec"), ns)
    assert ns["nom"].K < 0 and ns["nom"].T < 0
    peak = ns["wb"].step_peak(ns["t"], ns["pred"]["psi"], math.radians(10.0))
    assert 0.0 < peak["overshoot_fraction"] < 0.1
