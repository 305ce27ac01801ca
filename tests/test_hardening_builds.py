"""Bad configurations refused before any run, with messages that say where they are.

Bad input (the project's rule: the message names the argument, the value and what was
expected):

- a campaign none of whose variants builds is refused up front, naming each variant
  (its overrides and id) with the reason its build failed, and writes no run; a
  campaign in which some variant builds runs as before, the others stored as errors;
- a bad value in a target ship's controller table (``[[traffic]] controller``) names
  ``traffic[<index>].controller.<key>``, the value given there, the target and the
  expectation of the controller's factory.
"""

from __future__ import annotations

import copy
import json
import re

import pytest

from plants.errors import InputError
from workbench.campaign.runner import run_campaign, variant_id
from workbench.sim import engine
from workbench.sim.scenario import Scenario, load_scenario

SPIN = ('[scenario]\nname = "spin"\nduration = 2.0\ntick = 0.1\n\n'
        '[ship]\nname = "cargo-nomoto1"\n\n[controller]\ntype = "heading-pid"\n\n'
        '[reference]\nheading = 10.0\n')


def test_a_campaign_none_of_whose_variants_builds_is_refused_before_any_run(tmp_path):
    p = tmp_path / "spin.toml"
    p.write_text(SPIN)
    out = tmp_path / "store"
    axes = [("controller.zeta", [-1, -2])]
    with pytest.raises(InputError) as err:
        run_campaign(str(p), 3, axes, executor="serial", out_dir=out, progress=False)
    msg = str(err.value)
    assert "none of its 2 variant(s) builds" in msg
    for zeta in (-1, -2):  # each variant: its id, override, value and the expectation
        vid = variant_id({"controller.zeta": zeta})
        assert re.search(rf"variant {vid} \(controller\.zeta = {zeta}\): InputError: "
                         rf"zeta = {zeta}: expected a finite number > 0", msg), msg
    assert not list(out.glob("runs/*.json"))  # nothing ran, nothing stored


def test_a_campaign_with_one_variant_that_builds_stores_the_others_as_errors(tmp_path):
    sc = load_scenario("cargo-nomoto2-heading").with_overrides({"scenario.duration": 2.0})
    res = run_campaign(sc, 2, [("controller.zeta", [-1, 1])], executor="serial",
                       out_dir=tmp_path / "store", progress=False)
    assert res.counts == {"ok": 2, "diverged": 0, "error": 2}
    bad = [r for r in res.records if r["status"] == "error"]
    assert {r["variant"]["controller.zeta"] for r in bad} == {-1}
    assert "zeta = -1: expected a finite number > 0" in bad[0]["message"]


def test_the_cli_refuses_a_campaign_of_a_scenario_that_does_not_build(tmp_path, capsys):
    """No --vary: the one variant is the scenario as written (id ``base``)."""
    from workbench.cli import main

    p = tmp_path / "spin.toml"
    p.write_text(SPIN.replace('type = "heading-pid"', 'type = "heading-pid"\nwn = -0.5'))
    rc = main(["campaign", str(p), "--runs", "2", "--executor", "serial",
               "--out", str(tmp_path / "c"), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 2 and doc["type"] == "InputError"
    assert ("variant base (the scenario as written): InputError: wn = -0.5: expected a "
            "finite number > 0") in doc["error"]


@pytest.fixture(scope="module")
def encounter() -> dict:
    data = copy.deepcopy(dict(load_scenario("kvlcc2-imazu-01").data))
    data["scenario"]["duration"] = 1.0
    return data


@pytest.mark.parametrize("table, pattern", [
    ({"type": "heading-autopilot", "wn": -1.0},
     r"traffic\[0\]\.controller\.wn = -1\.0 \(target 'target-1'\): expected a finite "
     r"number > 0 \(rad/s\)"),
    # the factory's argument is delta_max in rad; the message names the table's key
    ({"type": "heading-autopilot", "limit": -5.0},
     r"traffic\[0\]\.controller\.limit = -5\.0 \(target 'target-1'\): delta_max = "
     r"-0\.0872\d*: expected a finite number > 0"),
    ({"type": "heading-autopilot", "reference_wn": -0.1},
     r"traffic\[0\]\.controller\.reference_wn = -0\.1 \(target 'target-1'\): wn = -0\.1: "
     r"expected a finite number > 0"),
    ({"type": "heading-autopilot", "limit": "hard"},
     r"traffic\[0\]\.controller\.limit = 'hard' \(target 'target-1'\): could not convert "
     r"string to float: 'hard'"),
    ({"type": "heading-pid", "Kp": 1.0},
     r"traffic\[0\]\.controller \(target 'target-1', type 'heading-pid'\): controller "
     r"\(heading-pid\): gains Kp given without Kd, Ki; expected all of Kp, Kd, Ki"),
])
def test_a_bad_target_controller_value_names_its_traffic_key(encounter, table, pattern):
    data = copy.deepcopy(encounter)
    data["traffic"][0]["controller"] = table
    with pytest.raises(InputError, match=pattern):
        engine.build(Scenario.from_dict(data))
