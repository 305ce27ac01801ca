"""Per-process caches of a run's build change no result.

A campaign builds one run after another in the same process; the parsed TOML
files, the plant's CasADi right-hand side, the straight-run Nomoto design and
the thread-pool controller are kept between runs, keyed by content. The
invariant tested here: a run that hits every cache is bit-identical to the same
run built with all caches empty, and a changed input (new file bytes, another
parameter value) is never served a kept result.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import plants.core as core
import plants.parameters as parameters
import workbench.design.nomoto as nomoto_mod
import workbench.sim.threads as threads
from plants.registry import load_ship, ship_file
from workbench.campaign.worker import run_one

SCENARIO = "kvlcc2-heading-autopilot"


def _clear_caches() -> None:
    parameters._TOML_CACHE.clear()
    core._FUNCTIONS.clear()
    nomoto_mod._NOMOTO.clear()
    threads._CONTROLLER.clear()


def _physics(record: dict) -> tuple:
    return (record["status"], record["message"], record["metrics"], record["track"],
            record["threads"], record["physics_sha256"])


@pytest.mark.parametrize("wind", [5.0, 15.0])
def test_cached_run_is_bit_identical_to_uncached(wind: float) -> None:
    """Invariant: every metric, the track and the physics digest of a run built
    from the caches equal those of the same run built with all caches empty."""
    overrides = {"environment.wind.speed": wind, "scenario.duration": 10.0}
    _clear_caches()
    cold = run_one(SCENARIO, overrides, 3)
    assert cold["status"] == "ok", cold["message"]
    assert core._FUNCTIONS and nomoto_mod._NOMOTO and parameters._TOML_CACHE
    warm = run_one(SCENARIO, overrides, 3)
    assert _physics(warm) == _physics(cold)
    # a second variant and seed in between does not disturb the first
    run_one(SCENARIO, {"environment.wind.speed": 20.0, "scenario.duration": 10.0}, 4)
    assert _physics(run_one(SCENARIO, overrides, 3)) == _physics(cold)


def test_returned_ship_document_is_a_copy() -> None:
    """Invariant: changing the dict a read returns does not change the next read."""
    path = ship_file("kvlcc2")
    first = parameters.read_ship_file(path)
    key = next(iter(first["parameters"]))
    original = first["parameters"][key]
    first["parameters"][key] = "changed"
    first["ship"]["name"] = "other"
    again = parameters.read_ship_file(path)
    assert again["parameters"][key] == original
    assert again["ship"]["name"] == "kvlcc2"


def test_edited_file_is_read_again(tmp_path: Path) -> None:
    """Invariant: a file rewritten with new bytes gives the new document."""
    f = tmp_path / "x.toml"
    f.write_text("a = 1.0\n")
    assert parameters.read_toml(f, "a TOML file") == {"a": 1.0}
    f.write_text("a = 2.0\n")
    assert parameters.read_toml(f, "a TOML file") == {"a": 2.0}
    f.write_text("a = [")
    with pytest.raises(parameters.ParameterError, match="not valid TOML"):
        parameters.read_toml(f, "a TOML file")


def _changed(plant: core.Plant, name: str, factor: float) -> core.Plant:
    values = dict(plant.params.values)
    values[name] = values[name] * factor
    return type(plant)(dataclasses.replace(plant.params, values=values))


def test_changed_parameters_get_their_own_function_and_design() -> None:
    """Reference: the right-hand side and Nomoto design of a plant whose caches
    are empty. A plant with one parameter changed gets neither the function nor
    the Nomoto design of the original; an equal plant shares the function."""
    base = load_ship("kvlcc2")
    same = load_ship("kvlcc2")
    assert core.plant_key(base) == core.plant_key(same)
    assert base.f is same.f
    name = "N_v" if "N_v" in base.p else next(k for k, v in base.p.items() if v)
    other = _changed(base, name, 1.3)
    assert core.plant_key(other) != core.plant_key(base)
    assert other.f is not base.f
    x = np.array([0.0, 0.0, 0.0, 7.0, 0.3, 0.01])
    u = np.array([0.1, 1.5])
    _clear_caches()
    fresh = _changed(load_ship("kvlcc2"), name, 1.3)
    np.testing.assert_array_equal(other.rhs(x, u), fresh.rhs(x, u))
    assert not np.array_equal(other.rhs(x, u), base.rhs(x, u))
    k_base = nomoto_mod.nomoto_source(base)(0.05)
    k_other = nomoto_mod.nomoto_source(other)(0.05)
    assert k_other != k_base
    _clear_caches()
    assert nomoto_mod.nomoto_source(_changed(load_ship("kvlcc2"), name, 1.3))(0.05) == k_other


def test_kept_controller_sees_the_pools_a_new_one_finds() -> None:
    """Reference: threadpoolctl's own discovery (``threadpool_info``) at the same moment."""
    from threadpoolctl import threadpool_info

    first = threads._controller()
    assert threads._controller() is first
    record: dict = {}
    with threads.pinned_threads(record):
        pass
    expected = [(p["internal_api"], p["prefix"]) for p in threadpool_info()]
    assert [(p["api"], p["library"]) for p in record["pools"]] == expected
    assert all(p["threads"] == threads.RUN_THREADS for p in record["pools"])
