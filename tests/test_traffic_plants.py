"""Target ships given as plant objects (``wb.Target(..., ship=plant)``).

Invariants: the document records the object's name and stays a file; the run integrates
the object given (the same track, bit for bit, as a run whose registry returns that
object for the name), never the registry's ship looked up again by name; the traffic
record carries the object's length, beam and outline; a wrong object is an InputError
naming ``traffic[i].ship``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import workbench as wb
from plants.errors import InputError
from workbench.sim.engine import build
from workbench.sim.scenario import Scenario, ScenarioError
from workbench.sim.traffic import TRAFFIC_LOG_KEYS


def _doc():
    """A KVLCC2 on its straight run (trim inputs held), no target sensors, 6 s."""
    return {"scenario": {"name": "plant-target", "duration": 6.0},
            "ship": {"name": "kvlcc2"}, "observer": {"type": "truth"},
            "tracker": {"type": "none"}, "metrics": {"sets": ["basic"]}}


def _ships():
    """The registry's cargo-nomoto2 and a user's object of the same name with 1.5 L and
    0.6 B (its Nomoto K = K' U / L and T = T' L / U differ too)."""
    import plants.registry as registry

    reg = registry.load_ship("cargo-nomoto2")
    own = type(reg)(reg.params.replace(L=1.5 * reg.length, B=0.6 * reg.beam))
    return reg, own


def _target(ship):
    """Target c1 turning onto a leg 90 deg off its heading (los): its track depends on
    the plant's dynamics within the run."""
    return wb.Target("c1", x=3000.0, y=500.0, heading=math.radians(200.0), speed=7.7,
                     ship=ship, waypoints=[[2000.0, 2500.0]])


def test_a_plant_object_target_is_the_object_that_runs(monkeypatch):
    """Reference: the run whose registry returns the object for its name (the path every
    named target takes). The target's logged series equal it bit for bit, and differ
    from the registry ship's (so the object, not the name, is what ran); during the
    object run the registry is never asked for the target's ship; the traffic record's
    ship is the object's name, its length, beam and outline the object's."""
    import plants.registry as registry

    reg, obj = _ships()
    real = registry.load_ship
    with monkeypatch.context() as m:
        def no_lookup(name):
            assert name != "cargo-nomoto2", "the target's ship was looked up by name"
            return real(name)

        m.setattr(registry, "load_ship", no_lookup)
        a = wb.run(Scenario.from_dict(_doc()), traffic=[_target(obj)], progress=False)
    with monkeypatch.context() as m:
        m.setattr(registry, "load_ship",
                  lambda name: obj if name == "cargo-nomoto2" else real(name))
        b = wb.run(Scenario.from_dict(_doc()), traffic=[_target("cargo-nomoto2")],
                   progress=False)
    c = wb.run(Scenario.from_dict(_doc()), traffic=[_target("cargo-nomoto2")],
               progress=False)
    assert a.status == b.status == c.status == "ok"
    for k in TRAFFIC_LOG_KEYS:
        key = f"traffic.c1.{k}"
        assert np.array_equal(a.log.series(key), b.log.series(key)), key
    assert not np.array_equal(a.log.series("traffic.c1.psi"), c.log.series("traffic.c1.psi"))
    assert np.array_equal(a.log.state("x"), c.log.state("x"))  # the own ship is untouched
    rec = a.traffic[0]
    assert (rec["ship"], rec["kind"]) == ("cargo-nomoto2", "plant")
    assert (rec["length"], rec["beam"]) == (obj.length, obj.beam) != (reg.length, reg.beam)
    assert np.array_equal(np.asarray(rec["outline"]), obj.outline())
    assert rec == b.traffic[0]
    doc = a.source.data  # the scenario that ran: a file's document, the object's name
    assert doc["traffic"][0]["ship"] == "cargo-nomoto2"
    assert doc["traffic"] == b.source.data["traffic"]
    json.dumps([doc["traffic"], a.source.overrides], allow_nan=False)  # serialisable


def test_a_bad_plant_target_is_refused_naming_the_key():
    """A non-plant object (or a class) as ``ship`` is an InputError naming
    ``traffic[0].ship`` (a Target alone is traffic[0], as for its other keys; a table in
    the list names its index); length and beam stay refused for a plant target; a plant
    object handed to the engine under a target whose ship is another name is refused."""
    reg, obj = _ships()
    with pytest.raises(InputError, match=r"traffic\[0\]\.ship = object object: expected a "
                                         r"plants\.core\.Plant"):
        _target(object())
    with pytest.raises(InputError, match=r"traffic\[0\]\.ship = class Nomoto2"):
        _target(type(obj))
    tab = _target("cargo-nomoto2").table()
    with pytest.raises(ScenarioError, match=r"traffic\[1\]: length and beam come from ship "
                                            r"'cargo-nomoto2'"):
        wb.run(Scenario.from_dict(_doc()), progress=False,
               traffic=[tab | {"name": "c0", "y": -3000.0},
                        tab | {"ship": obj, "length": 100.0, "beam": 20.0}])
    doc = _doc() | {"traffic": [tab | {"ship": "kvlcc2"}]}
    with pytest.raises(InputError, match=r"traffic\[0\]\.ship = 'kvlcc2': the plant object "
                                         r"given for target 'c1' is named 'cargo-nomoto2'"):
        build(Scenario.from_dict(doc), parts={"traffic": {"c1": obj}})
    with pytest.raises(InputError, match=r"parts\['traffic'\]\['c1'\] = str object"):
        build(Scenario.from_dict(doc), parts={"traffic": {"c1": "kvlcc2"}})


def _renamed(plant, name, **params):
    """A user's plant: ``plant``'s class and parameters (``params`` changed) under ``name``,
    a name no ship file has."""
    import dataclasses

    return type(plant)(dataclasses.replace(plant.params.replace(**params), name=name)
                       if params else dataclasses.replace(plant.params, name=name))


def _head_on(ship, x=1000.0):
    """A target ``x`` m ahead of the own KVLCC2 on the reciprocal course, 7 m/s."""
    return wb.Target("t1", x=x, y=0.0, heading=math.pi, speed=7.0, ship=ship)


def _same(a, b):
    """Equal bit for bit, a NaN equal to a NaN."""
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def test_a_plant_under_an_unregistered_name_runs_as_the_registered_one():
    """Reference: the run of the registry's KVLCC2 object as the target (a registered
    name). A copy of it under a name no ship file has runs as a target (the limit that a
    plant target be named as a registered ship is gone: the checks read the object), and
    its tracks, traffic record (length, beam, outline) and the colav metrics (closest
    approach, outline distance, time in the target's domain) equal the reference bit for
    bit; the record and the document name the object."""
    reg = wb.load_ship("kvlcc2")
    mine = _renamed(reg, "my-tanker")
    doc = _doc() | {"metrics": {"sets": ["basic", "colav"]}}
    a = wb.run(Scenario.from_dict(doc), traffic=[_head_on(mine)], progress=False)
    b = wb.run(Scenario.from_dict(doc), traffic=[_head_on(reg)], progress=False)
    assert a.status == b.status == "ok"
    for k in TRAFFIC_LOG_KEYS:
        assert np.array_equal(a.log.series(f"traffic.t1.{k}"), b.log.series(f"traffic.t1.{k}"))
    keys = [k for k in a.metrics if k.split(".")[0] in ("min_distance_m", "min_outline_distance_m",
                                                        "time_in_domain_s")]
    assert len(keys) == 6 and a.metrics["time_in_domain_s"] > 0.0  # an encounter was measured
    assert _same(a.metrics, b.metrics)
    assert (a.traffic[0]["ship"], b.traffic[0]["ship"]) == ("my-tanker", "kvlcc2")
    assert _same({**a.traffic[0], "ship": "kvlcc2"}, b.traffic[0])
    assert a.source.data["traffic"][0]["ship"] == "my-tanker"
    # the scenario that ran, run again without the object: no ship of that name to integrate
    with pytest.raises(InputError, match=r"traffic\[0\]\.ship = 'my-tanker' \(target 't1'\): "
                                         r"no plant object given for it"):
        wb.run(a.source, progress=False)
    # a document naming a ship no file has, without the object: refused when it loads
    with pytest.raises(ScenarioError, match=r"traffic\[0\]\.ship: ship 'my-tanker' is unknown"):
        Scenario.from_dict(doc | {"traffic": [_head_on(mine).table()]})


def test_the_traffic_checks_read_the_plant_object_not_a_ship_file():
    """Invariant (the checks read the ship that runs): a target's speed limit is 3 x the
    service speed of the object given (a copy of KVLCC2 with U0 = 2 m/s: at most 6 m/s,
    where the KVLCC2 file allows 23.9 m/s), and its hull at t = 0 is the object's (1.5 L:
    380 m ahead overlaps the own ship's hull, the 320 m KVLCC2 there does not)."""
    reg = wb.load_ship("kvlcc2")
    with pytest.raises(ScenarioError, match=r"traffic\[0\]\.speed = 7\.0 m/s: expected at "
                                            r"most 6 m/s \(3 x the service speed of slow"):
        wb.run(Scenario.from_dict(_doc()), traffic=[_head_on(_renamed(reg, "slow", U0=2.0))],
               progress=False)
    ok = wb.run(Scenario.from_dict(_doc() | {"scenario": {"name": "x", "duration": 0.2}}),
                traffic=[_head_on(reg, 380.0)], progress=False)  # the registry's ship: apart
    assert ok.status == "ok"
    with pytest.raises(ScenarioError, match=r"traffic\[0\] \('t1'\) starts at x = 380\.0, "
                                            r"y = 0\.0 m inside the own ship"):
        wb.run(Scenario.from_dict(_doc()), progress=False,
               traffic=[_head_on(_renamed(reg, "long", L=1.5 * reg.length), 380.0)])


def test_the_own_ship_checks_read_the_plant_object_given():
    """Invariant (the checks read the ship that runs), for the own ship: an initial surge
    within 3 x the service speed of the object given (a KVLCC2 copy with U0 = 2 m/s:
    at most 6 m/s, where the KVLCC2 file allows 23.9 m/s) is refused beyond it; the
    registry's KVLCC2 object at the same speed runs, and the bound follows the object
    through ``with_overrides``."""
    reg = wb.load_ship("kvlcc2")
    doc = _doc() | {"scenario": {"name": "x", "duration": 0.2}}
    doc["ship"] = {"name": "slow", "initial": {"u": 7.0}}
    slow = _renamed(reg, "slow", U0=2.0)
    with pytest.raises(ScenarioError, match=r"ship\.initial\.u = 7\.0 m/s: expected within "
                                            r"\+-6 m/s \(3 x the service speed"):
        Scenario.from_dict(doc, plant=slow)
    doc["ship"] = {"name": "kvlcc2", "initial": {"u": 7.0}}
    sc = Scenario.from_dict(doc, plant=reg)
    assert wb.run(sc, plant=reg, progress=False).status == "ok"
    sc = Scenario.from_dict(doc | {"ship": {"name": "slow"}}, plant=slow)
    with pytest.raises(ScenarioError, match=r"ship\.initial\.u = 7\.0 m/s"):
        sc.with_overrides({"ship.initial.u": 7.0})
