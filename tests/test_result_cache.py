"""The session cache of closed-loop runs (``workbench.sim.result_cache``): a run read back
from the cache is the run a fresh call computes, field for field and bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from workbench.sim import result_cache
from workbench.sim.engine import run
from workbench.sim.result_cache import RESULT_CACHE_ENV, cached_run, run_key
from workbench.sim.results import StoredPlant
from workbench.sim.scenario import load_scenario

#: cheap cases: a Nomoto autopilot with seeded noise, and an Imazu situation (target
#: ships, AIS sensors, a tracker, undefined metrics), both shortened to 60 s
CASES = [("cargo-nomoto2-heading", 3), ("kvlcc2-imazu-01", 2)]


def _same(a: object, b: object) -> bool:
    """Equal, NaN equal to NaN, nested mappings and sequences compared element-wise."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, bool | np.bool_) or isinstance(b, bool | np.bool_):
        return type(a) is type(b) and a == b  # a flag stays a flag
    return bool(a == b)


def _same_log(a, b) -> None:
    assert a.names() == b.names()
    assert (a.state_names, a.input_names, a.disturbance_names) == (
        b.state_names, b.input_names, b.disturbance_names)
    assert a.n_valid == b.n_valid and a.held_ticks == b.held_ticks
    for name in ("t", "X", "U_cmd", "U_act", "W"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and np.array_equal(x, y, equal_nan=True), name
    for name in a.data:
        x, y = a.data[name], b.data[name]
        assert x.dtype == y.dtype and np.array_equal(x, y, equal_nan=True), name


#: fields of a run that depend on the machine (timings), not on the physics
TIMED = ("wall_s", "setup_s", "real_time_factor")


@pytest.mark.parametrize(("name", "seed"), CASES)
def test_a_cached_run_is_the_fresh_run(name, seed, tmp_path, monkeypatch):
    # reference: a fresh run.run() of the same scenario and seed, cache unset
    sc = load_scenario(name).with_overrides({"scenario.duration": 60.0})
    monkeypatch.delenv(RESULT_CACHE_ENV, raising=False)
    fresh = run(sc, seed=seed)
    assert cached_run(sc, seed).status == "ok" and not list(tmp_path.iterdir())

    folder = tmp_path / "cache"
    folder.mkdir(mode=0o700)
    monkeypatch.setenv(RESULT_CACHE_ENV, str(folder))
    first = cached_run(sc, seed)  # computed and stored
    assert len(list(folder.glob("run-*/cache.json"))) == 1

    def no_run(*args, **kwargs):
        raise AssertionError("the cached run was computed again")

    monkeypatch.setattr("workbench.sim.engine.run", no_run)
    again = cached_run(sc, seed)  # read back
    assert again is not first
    _same_log(again.log, first.log)
    _same_log(again.log, fresh.log)
    assert _same(again.metrics, fresh.metrics)
    assert _same(again.summary(), first.summary())  # timings included: the same run
    s_again, s_fresh = again.summary(), fresh.summary()
    for k in TIMED:
        s_again.pop(k), s_fresh.pop(k)
    assert _same(s_again, s_fresh)
    assert (again.status, again.message, again.seed, again.scenario) == (
        fresh.status, fresh.message, fresh.seed, fresh.scenario)
    assert again.plant.name == fresh.plant.name and again.source is sc
    # the plant as the run recorded it (result.json), not the ship looked up again
    assert isinstance(again.plant, StoredPlant)
    assert np.array_equal(again.plant.outline(), fresh.plant.outline())
    assert again.plant.input_names == fresh.plant.input_names
    for a, b in zip(again.plant.input_bounds(), fresh.plant.input_bounds(), strict=True):
        assert np.array_equal(a, b)


def test_the_key_names_scenario_seed_and_ship():
    # invariants: a different override, seed or default seed gives another key
    sc = load_scenario("cargo-nomoto2-heading")
    k = run_key(sc, 1)
    assert k == run_key(load_scenario("cargo-nomoto2-heading"), 1)
    assert run_key(sc, None) == run_key(sc, sc.seed)
    assert k != run_key(sc, 2)
    assert k != run_key(sc.with_overrides({"scenario.duration": 61.0}), 1)
    assert len(k) == 64 and int(k, 16) >= 0
    assert result_cache._code_digest.cache_info().currsize == 1  # hashed once per process
