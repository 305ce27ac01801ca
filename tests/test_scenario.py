"""Scenario files: built-ins, loading by path, validation errors naming file, key, expectation."""

from __future__ import annotations

from pathlib import Path

import pytest

from workbench.sim.scenario import ScenarioError, list_scenarios, load_scenario

BASE = """
[scenario]
name = "t"
duration = 10.0
tick = 0.1

[ship]
name = "cargo-nomoto2"
"""


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


def test_builtin_scenarios_are_listed_with_their_plant_model() -> None:
    rows = {r["name"]: r for r in list_scenarios()}
    assert rows["kvlcc2-heading-autopilot"]["plant_model"] == "mmg"
    assert rows["cargo-nomoto2-heading"]["plant_model"] == "nomoto"
    assert all(set(r) == {"name", "plant_model", "description"} for r in rows.values())


def test_a_path_works_like_a_name_and_defaults_are_filled(tmp_path: Path) -> None:
    sc = load_scenario(_write(tmp_path, BASE))
    assert sc.name == "t" and sc.plant_model == "nomoto"
    assert sc.data["scenario"]["seed"] == 0 and sc.tick == 0.1 and sc.duration == 10.0


@pytest.mark.parametrize(
    "extra, match",
    [
        ('[sensors.gnss]\nrate_hz = "fast"\n',
         r"s.toml: sensors.gnss.rate_hz = 'fast': expected a finite number > 0"),
        ("[actuators.rudder]\nrate = -2.0\n",
         r"s.toml: actuators.rudder.rate = -2.0: expected a finite number > 0"),
        ("[actuators.rudder]\nspeed = 1.0\n",
         r"s.toml: \[actuators.rudder\] has unknown key\(s\) speed"),
        ("[sensors.gyro]\nrate_hz = 1.0\n",
         r"s.toml: \[sensors\] has unknown table\(s\) gyro"),
        ("[sensors.heading]\nlatency = 0.05\n",
         r"s.toml: sensors.heading.latency = 0.05 s: expected a multiple of the tick 0.1 s"),
        ("[sensors.gnss]\nrate_hz = 3.0\n",
         r"sensors.gnss.rate_hz \(period 1/rate_hz\) = 0.333.* expected a multiple of the tick"),
        ("[environment.wind]\nspectrum = \"kaimal\"\n",
         r"environment.wind.spectrum = 'kaimal': expected one of 'none', 'harris', 'norsok'"),
        ("[reference]\nheading = [[10.0, 5.0], [5.0, 0.0]]\n",
         r"reference.heading = .*non-decreasing times"),
        ("[controller]\nrate_hz = 10.0\n",
         r"s.toml: controller.type = None: expected a string"),
        ("[ship.initial]\nw = 1.0\n",
         r"s.toml: ship.initial.w: not a state of cargo-nomoto2 \(states: x, y, psi, r, q\)"),
        ("[bogus]\na = 1\n", r"s.toml: unknown table\(s\) bogus"),
    ],
)
def test_validation_errors_name_file_key_and_expectation(tmp_path: Path, extra: str,
                                                         match: str) -> None:
    with pytest.raises(ScenarioError, match=match):
        load_scenario(_write(tmp_path, BASE + extra))


def test_missing_required_keys_and_bad_ship(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"scenario.duration is missing; expected a finite"):
        load_scenario(_write(tmp_path, BASE.replace("duration = 10.0\n", "")))
    with pytest.raises(ScenarioError, match=r"ship.name: ship 'nope' is unknown"):
        load_scenario(_write(tmp_path, BASE.replace('"cargo-nomoto2"', '"nope"')))
    with pytest.raises(ScenarioError, match=r"table \[ship\] is missing"):
        load_scenario(_write(tmp_path, BASE.split("[ship]")[0]))
    with pytest.raises(ScenarioError, match=r"scenario.duration = 10.05 s: expected a multiple"):
        load_scenario(_write(tmp_path, BASE.replace("10.0", "10.05")))
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(_write(tmp_path, "[scenario\n"))


def test_unknown_name_lists_the_builtins() -> None:
    with pytest.raises(ScenarioError, match=r"scenario 'nope' is unknown; built-in scenarios: "
                                            r".*kvlcc2-heading-autopilot"):
        load_scenario("nope")
    with pytest.raises(ScenarioError, match=r"scenario file '/no/such.toml' does not exist"):
        load_scenario("/no/such.toml")


def test_overrides_are_validated_again() -> None:
    sc = load_scenario("kvlcc2-heading-autopilot")
    s2 = sc.with_overrides({"environment.wind.speed": 5.0, "scenario.duration": 100.0})
    assert s2.data["environment"]["wind"]["speed"] == 5.0 and s2.duration == 100.0
    assert sc.data["environment"]["wind"]["speed"] == 10.0  # original untouched
    with pytest.raises(ScenarioError, match=r"environment.wind.speed = -1.0: expected a finite "
                                            r"number >= 0"):
        sc.with_overrides({"environment.wind.speed": -1.0})
    with pytest.raises(ScenarioError, match=r"override 'scenario.name.x': 'name' is not a table"):
        sc.with_overrides({"scenario.name.x": 1})


def test_an_unknown_gym_key_is_refused_at_load():
    """[gym] is the learning environment's table; a misspelt key fails when the scenario
    loads (a plain run would ignore it), naming the key and the known ones."""
    with pytest.raises(ScenarioError, match=r"\[gym\] has unknown key\(s\) tracs; known: "
                                            r"action, course_offset_max_deg, inputs"):
        load_scenario("cargo-nomoto2-heading").with_overrides({"gym.tracs": 2})
    ok = load_scenario("cargo-nomoto2-heading").with_overrides({"gym.tracks": 2})
    assert ok.data["gym"] == {"tracks": 2}
