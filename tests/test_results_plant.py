"""A run read back (:func:`workbench.sim.results.load_result`) carries the plant that ran:
its name, outline, length, beam, inputs and limits as ``result.json`` recorded them
(:func:`workbench.sim.save.plant_record`), never the ship looked up again by name; a
directory written before runs recorded their plant still reads (the registry's ship)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

import plants.registry
import workbench as wb
from plants.errors import InputError
from workbench.sim.results import StoredPlant, load_result


@pytest.fixture(scope="module")
def mine_run(tmp_path_factory):
    """A 10 s run of a plant object unlike the registry's ``cargo-nomoto2`` (1.5 times
    the length, 0.8 times the beam, a 20 deg rudder limit), written with ``out=``."""
    base = wb.load_ship("cargo-nomoto2")
    vals = dict(base.params.values)
    vals.update(L=1.5 * base.length, B=0.8 * base.beam, delta_max=math.radians(20.0))
    mine = type(base)(dataclasses.replace(base.params, values=vals))
    out = tmp_path_factory.mktemp("mine")
    res = wb.run("cargo-nomoto2-heading", plant=mine, duration=10.0, out=out, progress=False)
    assert res.status == "ok", res.message
    return base, mine, out


def test_a_stored_run_has_the_plant_that_ran(mine_run, monkeypatch):
    """Reference: the plant object's own outline, length, beam and input limits (which
    differ from the registry ship of the same name), read back exactly (JSON floats
    round-trip); the registry is not asked for the ship."""
    base, mine, out = mine_run
    assert mine.name == base.name and mine.length != base.length  # a test that can fail

    def no_lookup(name):
        raise AssertionError(f"load_ship({name!r}) called while reading a stored run")

    monkeypatch.setattr(plants.registry, "load_ship", no_lookup)
    p = load_result(out).plant
    assert isinstance(p, StoredPlant)
    assert (p.name, p.MODEL) == (mine.name, mine.MODEL)
    assert (p.length, p.beam) == (mine.length, mine.beam) == (241.5, 0.8 * 23.17)
    assert np.array_equal(p.outline(), mine.outline())
    assert not np.array_equal(p.outline(), base.outline())
    assert p.state_names == mine.state_names and p.input_names == mine.input_names
    for a, b in zip(p.input_bounds(), mine.input_bounds(), strict=True):
        assert np.array_equal(a, b)
    assert p.input_bounds()[1][0] == math.radians(20.0) != base.rudder_limit
    assert [s.unit for s in p.INPUTS] == [s.unit for s in mine.INPUTS]


def test_an_old_run_directory_still_reads(mine_run, tmp_path):
    """A ``result.json`` without ``plant`` (written before runs recorded it) loads with
    the ship of the registry named in ``scenario.json`` (the documented fallback: the
    registry's outline, not the run's); without ``scenario.json`` no plant."""
    base, mine, out = mine_run
    old = tmp_path / "old"
    old.mkdir()
    for f in ("log.npz", "scenario.json"):
        (old / f).write_bytes((out / f).read_bytes())
    doc = json.loads((out / "result.json").read_text())
    del doc["plant"]
    (old / "result.json").write_text(json.dumps(doc))
    back = load_result(old)
    assert not isinstance(back.plant, StoredPlant) and back.plant.name == base.name
    assert np.array_equal(back.plant.outline(), base.outline()) and back.plant.length == 161.0
    assert np.array_equal(back.log.X, load_result(out).log.X)
    (old / "scenario.json").unlink()
    assert load_result(old).plant is None


def test_a_malformed_plant_record_is_an_error_naming_it(mine_run, tmp_path):
    base, mine, out = mine_run
    for f in ("log.npz", "scenario.json"):
        (tmp_path / f).write_bytes((out / f).read_bytes())
    doc = json.loads((out / "result.json").read_text())
    doc["plant"]["outline"] = [[0.0, 0.0]]
    (tmp_path / "result.json").write_text(json.dumps(doc))
    with pytest.raises(InputError, match=r"result.json: 'plant' outline: expected 3 or more"):
        load_result(tmp_path)
    doc["plant"] = {"name": "x"}
    (tmp_path / "result.json").write_text(json.dumps(doc))
    with pytest.raises(InputError, match=r"'plant' = dict: expected an object with keys"):
        load_result(tmp_path)
