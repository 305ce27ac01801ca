"""Hostile inputs at the public surface that used to end in a raw traceback or a silent NaN.

Each case is one probe of a careless user (a ship name where a plant object goes, a string
where a number goes, a NaN option, a list where a table goes). Invariant asserted: the
error is the workbench's own (:class:`plants.errors.WorkbenchError`: ``InputError``,
``ScenarioError``, ``ShapeError``) and its message names the argument and the value given;
nothing runs a simulation first.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

import workbench as wb
from plants.errors import InputError, ShapeError, WorkbenchError
from workbench.sim.scenario import ScenarioError, load_scenario

SCENARIO = "cargo-nomoto2-heading"


@pytest.fixture(scope="module")
def ships():
    return {name: wb.load_ship(name) for name in ("kvlcc2", "cargo-nomoto2", "supply-dp")}


# ------------------------------------------------------------------ scenario tables
@pytest.mark.parametrize(("key", "value", "expected"), [
    ("metrics.settle", math.nan, "expected a finite number >= 0"),
    ("metrics.settle", -1.0, "expected a finite number >= 0"),
    ("metrics.settle", "abc", "expected a finite number >= 0"),
    ("metrics.settle_distance", math.inf, "expected a finite number >= 0"),
    ("metrics.estimation_warmup", [1, 2], "expected a finite number >= 0"),
    ("metrics.roll_limit", 0.0, "expected a finite number > 0"),
])
def test_numeric_metric_options_are_checked_when_the_scenario_loads(key, value, expected):
    """A NaN settle time used to run and leave the steady metrics undefined (a silent NaN);
    a string one failed only after the simulation."""
    base = load_scenario(SCENARIO)
    with pytest.raises(ScenarioError) as exc:
        base.with_overrides({key: value})
    assert f"{key} = {value!r}" in str(exc.value) and expected in str(exc.value)


def test_a_valid_metric_option_is_kept_as_written():
    """Invariant: the check does not convert the value (scenario.json stays bit for bit)."""
    sc = load_scenario(SCENARIO).with_overrides({"metrics.settle": 150})
    assert sc.data["metrics"]["settle"] == 150 and isinstance(sc.data["metrics"]["settle"], int)


def test_a_heading_reference_error_says_a_number_is_accepted_too():
    with pytest.raises(ScenarioError, match=r"reference.heading = nan: expected a number "
                                            r"\(deg\) or a list of \[t s, heading deg\] pairs"):
        load_scenario(SCENARIO).with_overrides({"reference.heading": math.nan})


@pytest.mark.parametrize("value", [None, 1, {"scenario": {}}, ["cargo-nomoto2-heading"]])
def test_a_scenario_that_is_not_a_name_or_path_is_refused(value):
    """Used to be a TypeError of pathlib (wb.load_scenario, wb.run, wb.build; ``wb.run(None)``
    is the run without a scenario, its own message)."""
    for fn in (wb.load_scenario, wb.build) + ((wb.run,) if value is not None else ()):
        with pytest.raises(ScenarioError) as exc:
            fn(value)
        assert f"scenario = {type(value).__name__} object {value!r}" in str(exc.value)


@pytest.mark.parametrize(("kwargs", "fragment"), [
    ({"reference": [1, 2]}, "reference = [1, 2]: expected a mapping"),
    ({"reference": "heading"}, "reference = 'heading': expected a mapping"),
    # used to split into the sets 'b', 'a', 's', 'i', 'c', each failing after the run
    ({"metrics": "basic"}, "metrics = 'basic': expected a sequence of metric set names"),
    # used to fail only after the simulation
    ({"metrics": ["basic", "bogus"]}, "metrics.sets entry = 'bogus' is not registered"),
])
def test_run_arguments_of_the_wrong_kind_are_refused_before_the_run(kwargs, fragment):
    with pytest.raises(InputError) as exc:
        wb.run(SCENARIO, duration=10.0, progress=False, **kwargs)
    assert fragment in str(exc.value)


def test_build_parts_must_be_a_mapping():
    with pytest.raises(InputError, match=r"parts = \[1\]: expected a mapping"):
        wb.build(SCENARIO, parts=[1])


# ------------------------------------------------------------------ plants and numbers
PLANT_CALLS = {
    "straight_run": lambda p: wb.straight_run(p, 7.0),
    "linearize": lambda p: wb.linearize(p),
    "nomoto": lambda p: wb.nomoto(p, check_amplitude=False),
    "course_stability": lambda p: wb.course_stability(p),
    "turning_circle": lambda p: wb.turning_circle(p, 0.5),
    "zigzag": lambda p: wb.zigzag(p, 0.17),
    "crash_stop": lambda p: wb.crash_stop(p),
    "imo_criteria": lambda p: wb.imo_criteria(p),
    "capability": lambda p: wb.capability(p),
    "requirements": lambda p: wb.requirements(p, "berthing"),
    "design_autopilot": lambda p: wb.design_autopilot(p),
    "free_parameters": lambda p: wb.free_parameters(p, ["Y*"]),
    "synthetic_record": lambda p: wb.synthetic_record(p, np.arange(3.0), np.zeros(3)),
    "dynamic_states": lambda p: wb.dynamic_states(p),
}


@pytest.mark.parametrize("call", sorted(PLANT_CALLS))
def test_a_ship_name_where_a_plant_goes_is_named(call):
    """Used to be an AttributeError ('str' object has no attribute ...)."""
    with pytest.raises(InputError) as exc:
        PLANT_CALLS[call]("kvlcc2")
    assert "plant = str object" in str(exc.value)
    assert "workbench.load_ship('kvlcc2')" in str(exc.value)


@pytest.mark.parametrize(("call", "fragment"), [
    (lambda s: wb.turning_circle(s["cargo-nomoto2"], "0.6"), "rudder = '0.6': expected a number"),
    (lambda s: wb.turning_circle(s["cargo-nomoto2"], [0.6]), "rudder = [0.6]: expected a number"),
    (lambda s: wb.zigzag(s["cargo-nomoto2"], "0.17"), "angle = '0.17': expected a number"),
    (lambda s: wb.zigzag(s["cargo-nomoto2"], 0.17, heading_angle=[0.1]),
     "heading_angle = [0.1]: expected a number"),
    (lambda s: wb.straight_run(s["kvlcc2"], [7.0]), "speed = [7.0]: expected a finite number"),
    (lambda s: wb.linearize(s["kvlcc2"], "x"), "op = str object 'x': expected an OperatingPoint"),
    (lambda s: wb.capability(s["supply-dp"], step_deg="10"), "step = '10': expected a number"),
    (lambda s: wb.capability(s["supply-dp"], current_speed=None),
     "current = None: expected a number"),
    (lambda s: wb.to_nlsys(s["kvlcc2"], disturbances=True, w="abc"),
     "w = 'abc': expected a 1-D array of 4 numbers"),
    (lambda s: wb.default_bounds(s["kvlcc2"], ["bogus"]),
     "free = ['bogus']: ['bogus'] not parameters of kvlcc2"),
    (lambda s: wb.free_parameters(s["kvlcc2"], "Y*"), "patterns = 'Y*': expected a list"),
    (lambda s: wb.synthetic_record(s["cargo-nomoto2"], np.arange(4.0), [0.0, math.nan, 0, 0]),
     "delta: 1 non-finite value(s), the first nan at sample 1"),
    (lambda s: wb.synthetic_record(s["cargo-nomoto2"], "abc", "def"),
     "t = 'abc', delta = 'def': expected 1-D arrays of numbers"),
])
def test_a_value_of_the_wrong_kind_is_named(ships, call, fragment):
    """Used to be TypeError / ValueError / KeyError from numpy, float() or a dict lookup,
    or (synthetic_record with a NaN rudder) a record of NaN positions."""
    with pytest.raises(WorkbenchError) as exc:
        call(ships)
    assert fragment in str(exc.value)


def test_to_nlsys_disturbance_error_is_a_shape_error(ships):
    with pytest.raises(ShapeError):
        wb.to_nlsys(ships["kvlcc2"], disturbances=True, w=["a", "b", "c", "d"])


# ------------------------------------------------------------------ paths, records, LTI
@pytest.mark.parametrize(("call", "fragment"), [
    (lambda: wb.load_result(None), "out_dir = None: expected a run directory path"),
    (lambda: wb.read_record(None), "record = None: expected a CSV file path"),
    (lambda: wb.read_records("a.csv"), "paths = 'a.csv': expected a list of record files"),
    (lambda: wb.read_records([1]), "paths: item 1: expected a file or folder path"),
    (lambda: wb.run(SCENARIO, duration=10.0, out=1, progress=False),
     "out_dir = 1: expected a folder path"),
    (lambda: wb.identify("x"), "record = str object 'x': expected a Record"),
    (lambda: wb.replay(wb.load_ship("esso-osaka-3m"), None),
     "record = NoneType object None: expected a Record"),
    (lambda: wb.replay("esso-osaka-3m", None), "plant = str object"),
    (lambda: wb.estimate_record("run.csv"), "record = str object 'run.csv': expected a Record"),
])
def test_paths_and_records_of_the_wrong_type_are_named(call, fragment):
    """Used to be TypeError of pathlib, or AttributeError ('str' has no attribute 't')."""
    with pytest.raises(InputError) as exc:
        call()
    assert fragment in str(exc.value)


LOOP = control.tf([1.0], [1.0, 0.0])


@pytest.mark.parametrize(("call", "fragment"), [
    (lambda: wb.bode("x"), "L = str object 'x': expected a control.TransferFunction"),
    (lambda: wb.margins("x"), "L = str object 'x': expected a control.TransferFunction"),
    (lambda: wb.closed_loop("x"), "L = str object 'x': expected a control.TransferFunction"),
    (lambda: wb.heading_loop("x", None), "G_r = str object 'x': expected a control"),
    (lambda: wb.margins(control.ss(np.eye(2), np.eye(2), np.eye(2), 0)),
     "L: 2 input(s), 2 output(s); expected a SISO loop"),
    # a NaN frequency used to give a NaN response; a negative one a mirrored phase
    (lambda: wb.bode(LOOP, [math.nan]), "omega = [nan]: expected a 1-D array of finite"),
    (lambda: wb.bode(LOOP, [-1.0, 1.0]), "omega = [-1.0, 1.0]: expected a 1-D array"),
])
def test_loop_analysis_checks_its_system_and_frequencies(call, fragment):
    with pytest.raises(InputError) as exc:
        call()
    assert fragment in str(exc.value)


@pytest.mark.parametrize(("call", "fragment"), [
    (lambda: wb.jonswap("x", 2.0, 10.0), "omega = 'x': expected an array of frequencies"),
    (lambda: wb.jonswap(np.ones(3), "abc", 10.0), "Hs = 'abc': expected a finite number > 0"),
    # mismatched lengths used to broadcast to a wrong moment without a word
    (lambda: wb.spectral_moment(np.array([1.0, 2.0]), np.array([1.0])),
     "omega, S: shapes (2,) and (1,)"),
    (lambda: wb.peak_period(np.array([]), np.array([])), "omega, S: shapes (0,) and (0,)"),
    (lambda: wb.spectral_moment(np.array([1.0, 2.0]), np.array([1.0, math.nan])),
     "omega, S: non-finite values"),
])
def test_wave_spectra_check_their_arrays(call, fragment):
    with pytest.raises(InputError) as exc:
        call()
    assert fragment in str(exc.value)


def test_valid_spectra_and_loops_give_the_reference_values():
    """Reference: analytic. The trapezoid of S = 1 on [0, 1] is 1 (m0) and 1/2 (m1); the
    integrator 1/s has unit gain and -90 deg at 1 rad/s."""
    w = np.linspace(0.0, 1.0, 11)
    assert wb.spectral_moment(w, np.ones_like(w)) == pytest.approx(1.0, abs=1e-12)
    assert wb.spectral_moment(w, np.ones_like(w), 1) == pytest.approx(0.5, abs=1e-12)
    b = wb.bode(LOOP, [1.0])
    assert b["mag_db"][0] == pytest.approx(0.0, abs=1e-12)
    assert b["phase_deg"][0] == pytest.approx(-90.0, abs=1e-12)


# ------------------------------------------------------------------ part tables
@pytest.mark.parametrize(("key", "value"), [("controller.Tf", "abc")])
def test_a_table_value_a_factory_cannot_use_is_named(key, value):
    """Used to be an internal error (ValueError: could not convert string to float)."""
    sc = load_scenario(SCENARIO).with_overrides({key: value})
    with pytest.raises(InputError) as exc:
        wb.build(sc)
    assert f"{key} = {value!r}: not usable by the controller 'heading-pid'" in str(exc.value)


@pytest.mark.parametrize("given", ["K", "T"])
def test_the_wave_filter_refuses_half_a_nomoto_model(given):
    """K or T alone used to be ignored without a word (the plant's model was used)."""
    from observers.wave_filter import make_heading_wave_filter

    section = {"type": "heading-wave-filter", "omega0": 0.9, given: 30.0}
    with pytest.raises(InputError, match=rf"observer.{given} = 30.0 given alone: expected K"):
        make_heading_wave_filter(None, section, None, nomoto=lambda wn: (0.1, 30.0, ""))


# ------------------------------------------------------------------ results
@pytest.fixture(scope="module")
def short_run():
    return wb.run(SCENARIO, duration=10.0, progress=False)


@pytest.mark.parametrize(("call", "fragment"), [
    (lambda r: r.plot(path="figure.txt"), "path 'figure.txt': expected a file name ending in"),
    # used to be KeyError: 'berth'
    (lambda r: r.plot(kind="berthing"), "scenario cargo-nomoto2-heading: no [reference.berth]"),
    (lambda r: r.log.series(1), "series name = 1: expected a string"),
    (lambda r: r.log.has(None), "series name = None: expected a string"),
])
def test_a_run_result_checks_what_it_is_asked(short_run, call, fragment):
    """Used to be FileExistsError / ValueError of matplotlib after drawing, a KeyError, or an
    AttributeError ('int' object has no attribute 'startswith')."""
    with pytest.raises(InputError) as exc:
        call(short_run)
    assert fragment in str(exc.value)


def test_a_plot_path_under_a_file_is_refused_before_drawing(short_run, tmp_path):
    """Used to be FileExistsError from mkdir after the figure was drawn."""
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match=r"path .*file.*is a file, not a folder"):
        short_run.plot(path=tmp_path / "file" / "x.png")


@pytest.mark.parametrize("value", [[("scenario.duration", 1.0)], "scenario.duration=1"])
def test_overrides_must_be_a_mapping(value):
    """Used to be AttributeError: 'list' object has no attribute 'items'."""
    with pytest.raises(ScenarioError, match=r"overrides = .*: expected a mapping of dotted keys"):
        load_scenario(SCENARIO).with_overrides(value)


# ------------------------------------------------------------------ learning environment
@pytest.mark.parametrize(("kwargs", "fragment"), [
    ({"reward": [1]}, "reward = [1]: expected a mapping of term names to weights"),
    ({"reward": "x"}, "reward = 'x': expected a mapping"),
    ({"inputs": "delta"}, "inputs = 'delta': expected a list of input names"),
    # used to be accepted and ignored by the actuators slot
    ({"course_offset_max": math.nan}, "course_offset_max = nan: not used by action = "
                                      "'actuators'"),
    ({"plant": "kvlcc2"}, "plant = str object: expected a plants.core.Plant instance"),
])
def test_environment_arguments_of_the_wrong_kind_are_named(kwargs, fragment):
    """Used to be TypeError / ValueError of dict(), AttributeError ('str' object has no
    attribute 'input_names'), an input list of single letters, or an option ignored."""
    pytest.importorskip("gymnasium")
    from workbench.gym import ScenarioEnv

    with pytest.raises(InputError) as exc:
        ScenarioEnv(SCENARIO, **kwargs)
    assert fragment in str(exc.value)


# ------------------------------------------------------------------ records, fits, figures
def _record(ship, n=40):
    t = np.arange(n) * 0.5
    return wb.synthetic_record(ship, t, 0.1 * np.sign(np.sin(t / 5.0)))


@pytest.mark.parametrize(("call", "fragment"), [
    # used to identify with the Esso Osaka facts in place of the unknown ship
    (lambda s: wb.identify(_record(s["cargo-nomoto2"]), ship="cargo-nomoto"),
     "ship 'cargo-nomoto' is unknown"),
    (lambda s: wb.identify(_record(s["cargo-nomoto2"]), facts={"L": 161.0}),
     "delta_max, delta_rate missing"),
    # arx_dt = 0 was read as the record's interval, NaN a ValueError of int()
    (lambda s: wb.identify(_record(s["cargo-nomoto2"]), model="arx", arx_dt=0.0),
     "arx_dt = 0.0: expected a finite sample interval > 0"),
    (lambda s: wb.identify(_record(s["cargo-nomoto2"]), model="arx", arx_dt=math.nan),
     "arx_dt = nan"),
    (lambda s: wb.replay(s["cargo-nomoto2"], _record(s["cargo-nomoto2"]), start="x"),
     "start = 'x': expected a number (s)"),
    (lambda s: wb.replay(s["cargo-nomoto2"], _record(s["cargo-nomoto2"]), duration="10"),
     "duration = '10': expected a number (s)"),
    (lambda s: wb.fit("kvlcc2", ["Y*"], []), "plant = str object"),
    (lambda s: wb.fit(s["cargo-nomoto2"], ["K_prime"], "a.csv"),
     "train = 'a.csv': expected a list of Records"),
    (lambda s: wb.fit(s["cargo-nomoto2"], "K_prime", []), "free = 'K_prime': expected a list"),
    (lambda s: wb.synthetic_record(s["cargo-nomoto2"], np.arange(3.0), np.zeros(3), seed=-1),
     "seed = -1: expected a non-negative integer"),
    (lambda s: wb.synthetic_record(s["cargo-nomoto2"], np.arange(3.0), np.zeros(3),
                                   noise={"x": math.nan}), "noise['x'] = nan"),
    (lambda s: wb.synthetic_record(s["cargo-nomoto2"], np.arange(3.0), np.zeros(3),
                                   noise={"heading": 0.1}), "noise['heading'] = 0.1"),
    (lambda s: wb.synthetic_record(s["kvlcc2"], np.arange(3.0), np.zeros(3),
                                   n=[1.0, math.nan, 1.0]), "n: shape (3,), finite False"),
    (lambda s: wb.write_ship_file("never-written.toml", s["kvlcc2"], None),
     "base = StandardMMG object (a plant: give its .params)"),
    (lambda s: wb.step_peak("abc", "def", 1.0), "expected arrays of numbers and a number"),
    (lambda s: wb.step_peak([0.0, 1.0], [0.0, math.nan], 1.0), "t, y: non-finite values"),
    (lambda s: wb.loop_transfer(control.tf([0.1], [100.0, 1.0]), "x"),
     "gains = 'x': expected PIDGains"),
    (lambda s: wb.plot_capability({}), "result = {}: expected the dict of workbench.capability"),
    (lambda s: wb.outline_at(np.zeros(3), 0.0, 0.0, 0.0), "outline: shape (3,); expected (k, 2)"),
    (lambda s: wb.outline_at(s["kvlcc2"].outline(), math.nan, 0.0, 0.0),
     "pose (x, y, psi) = (nan, 0.0, 0.0): expected finite numbers"),
    (lambda s: wb.clearance_series(None, s["kvlcc2"].outline(), [0.0], [0.0], [0.0]),
     "quay = NoneType object: expected a plants.geometry.Quay"),
    (lambda s: wb.fit_berthing_model("esso-osaka-3m"), "plant = str object"),
])
def test_records_fits_and_figures_check_their_arguments(ships, call, fragment):
    """Used to be AttributeError / KeyError / TypeError / ValueError from inside, a record
    of NaN (a NaN propeller rate or noise), a NaN peak, or (identify with an unknown ship)
    a model in another ship's prime system."""
    with pytest.raises(WorkbenchError) as exc:
        call(ships)
    assert fragment in str(exc.value)


def test_a_campaign_store_is_never_a_run_directory(tmp_path):
    """``workbench campaign --out`` naming a ``workbench run --out`` directory used to turn it
    into a campaign store beside the run's files; nothing is written there now."""
    from workbench.campaign.store import CampaignStore

    run_dir = tmp_path / "run"
    wb.run(SCENARIO, duration=10.0, out=run_dir, progress=False)
    before = sorted(p.name for p in run_dir.iterdir())
    with pytest.raises(InputError, match=r"is the directory of a single run"):
        CampaignStore(run_dir).open({"scenario": SCENARIO})
    assert sorted(p.name for p in run_dir.iterdir()) == before


# ------------------------------------------------------------------ numbers of the wrong kind
def _simulate(**kwargs):
    from workbench.dynamics.integrate import simulate

    return simulate(wb.load_ship("cargo-nomoto1"), np.zeros(4), [0.0], **kwargs)


def _ais(**kwargs):
    from workbench.sim.traffic_sensors import AISSensor

    return AISSensor(0.1, np.random.default_rng(0), **kwargs)


@pytest.mark.parametrize(("call", "fragment"), [
    # a string used to pass as the number it spells, a word to end in a bare ValueError,
    # a bool to pass as 1.0 or 0.0, an array of one element as its element
    (lambda: _simulate(duration="5"), "duration = '5': expected a number (s)"),
    (lambda: _simulate(duration="abc"), "duration = 'abc': expected a number (s)"),
    (lambda: _simulate(duration=True), "duration = True: expected a number (s)"),
    (lambda: _simulate(duration=None), "duration = None: expected a number (s)"),
    (lambda: _simulate(duration=10.0, h=np.array([0.5, 0.5])),
     "step h = array([0.5, 0.5]): expected a number (s)"),
    (lambda: _simulate(duration=10.0, h=[0.5]), "step h = [0.5]: expected a number (s)"),
    (lambda: wb.zigzag(wb.load_ship("cargo-nomoto1"), 0.1745, speed="7"),
     "speed = '7': expected a number (m/s)"),
    (lambda: wb.jonswap(np.ones(3), "5", 10.0), "Hs = '5': expected a finite number > 0"),
    (lambda: wb.jonswap(np.ones(3), True, 10.0), "Hs = True: expected a finite number > 0"),
    (lambda: wb.heading_step_prediction(wb.load_ship("kvlcc2"), None, "0.1", [0.0]),
     "amplitude = '0.1': expected a number (rad)"),
    (lambda: _ais(position_noise_m="2"),
     "sensors.ais.position_noise_m = '2': expected a number"),
    (lambda: _ais(loss_probability=True), "sensors.ais.loss_probability = True: expected a number"),
    (lambda: _ais(origin_lat_deg="x"), "sensors.ais.origin_lat_deg = 'x': expected a number (deg)"),
    # 0-d arrays of another kind and complex numbers (converted silently before)
    (lambda: _simulate(duration=10.0, h=np.array(True)),
     "step h = array(True): expected a number (s)"),
    (lambda: _simulate(duration=10.0, h=np.array("0.5")), "expected a number (s)"),
    (lambda: _simulate(duration=10.0, h=np.complex128(0.5 + 7j)), "expected a number (s)"),
    (lambda: _simulate(duration=10.0, h=0.5 + 0j), "expected a number (s)"),
])
def test_a_number_of_the_wrong_kind_is_refused_not_converted(call, fragment):
    """Invariant: every value is checked for its kind (:func:`plants.core.check_number`)
    before it is converted; the InputError names the argument, the value and a number."""
    with pytest.raises(InputError) as exc:
        call()
    assert fragment in str(exc.value)


def test_numbers_of_every_real_kind_still_integrate_alike():
    """Invariant: an int, a NumPy scalar and a 0-d array are numbers; the run is the one of
    the same floats, bit for bit."""
    ref = _simulate(duration=5.0, h=0.5)
    for d, h in ((5, np.float64(0.5)), (np.array(5.0), np.float32(0.5))):
        assert np.array_equal(_simulate(duration=d, h=h).x, ref.x)


def test_the_bang_bang_turn_needs_a_rudder_and_reports_what_it_reached():
    """A plant without a rudder input is refused (the turn used to drive its first input,
    a propeller, and return a time); a run that cannot reach the change is an InputError
    naming the duration; a turn whose early probes never bring the yaw rate back still
    finds its switch (tanker-nomoto2, 20 deg at 30 deg: it arrives within the run)."""
    from workbench.design.maneuvers import bang_bang_heading_change

    with pytest.raises(InputError, match="no input 'delta'"):
        bang_bang_heading_change(wb.load_ship("otter"), 0.5, 0.3)
    with pytest.raises(InputError, match="duration = 20.0 s"):
        bang_bang_heading_change(wb.load_ship("container"), np.radians(40.0),
                                 np.radians(15.0), duration=20.0)
    t, _ = bang_bang_heading_change(wb.load_ship("tanker-nomoto2"), np.radians(20.0),
                                    np.radians(30.0))
    assert 0.0 < t < 200.0


@pytest.mark.parametrize("value", ["kvlcc2", None, 3.0])
def test_traffic_plant_objects_are_checked_where_they_enter(value):
    """``Scenario.from_dict(traffic=...)`` names a target whose value is not a plant."""
    from workbench.sim.scenario import traffic_facts

    with pytest.raises(InputError, match=r"traffic\['target-1'\]"):
        traffic_facts({"target-1": value})
    with pytest.raises(InputError, match="expected a mapping"):
        traffic_facts(["kvlcc2"])
