"""Target ships in the closed loop: geometry, exact motion, seams, random and structured traffic.

DCPA/TCPA are checked against :func:`_cpa`, written here from first principles
(an independent computation, not the tracker's).
"""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

import workbench as wb
from workbench.sim.encounters import (
    IMAZU,
    IMAZU_T,
    imazu_toml,
    trafficgen_scenario,
    trafficgen_situation,
)
from workbench.sim.engine import build, execute, new_log
from workbench.sim.scenario import SCENARIO_DIR, Scenario, ScenarioError, load_scenario

L_KVLCC2 = 320.0


def _cpa(p_own, v_own, p_tgt, v_tgt):
    """DCPA, TCPA from first principles: relative position r, velocity w; t* = -r.w/|w|^2."""
    r = np.asarray(p_tgt, float) - np.asarray(p_own, float)
    w = np.asarray(v_tgt, float) - np.asarray(v_own, float)
    ww = float(w @ w)
    t = 0.0 if ww == 0.0 else -float(r @ w) / ww
    return float(np.hypot(*(r + t * w))), t


def _doc(traffic, duration=200.0, **extra):
    """A KVLCC2 on its straight run (no controller: the trim inputs held), with ``traffic``."""
    doc = {"scenario": {"name": "traffic-test", "duration": duration},
           "ship": {"name": "kvlcc2"}, "observer": {"type": "truth"},
           "traffic": traffic, "tracker": {"type": "none"}, "metrics": {"sets": ["basic"]}}
    doc.update(extra)
    return doc


def _kin(name="k1", **kw):
    tab = {"name": name, "ship": "kinematic", "length": 100.0, "beam": 20.0, "x": 3000.0,
           "y": 500.0, "heading": 200.0, "speed": 5.0}
    tab.update(kw)
    return tab


# ----------------------------------------------------------------------------- Imazu
def test_imazu_files_are_the_generated_ones():
    """The 22 built-in files are what workbench.sim.encounters writes (no hand edits)."""
    for case in IMAZU:
        path = SCENARIO_DIR / f"kvlcc2-imazu-{case:02d}.toml"
        assert path.read_text() == imazu_toml(case), path.name


@pytest.mark.parametrize("case", sorted(IMAZU))
def test_imazu_initial_conditions_meet_at_the_common_point(case):
    """All ships at C at t = T on straight lines from each file's initial conditions.

    Reference: p(T) = p0 + U T (cos chi, sin chi) for every ship; C = (U0 T, 0) is
    on the own ship's route. Target: within 0.1 L of C (met to the file's rounding).
    """
    sc = load_scenario(f"kvlcc2-imazu-{case:02d}")
    d = sc.data
    U0 = d["ship"]["speed"]
    C = np.array([U0 * IMAZU_T, 0.0])
    assert d["reference"]["waypoints"][1] == pytest.approx(list(C), abs=1e-3)
    assert len(d["traffic"]) == len(IMAZU[case])
    for tg, (hdg, tag) in zip(d["traffic"], IMAZU[case], strict=True):
        chi = math.radians(tg["heading"])
        assert tg["heading"] == pytest.approx(hdg % 360.0)
        assert (tg["speed"] < 0.5 * U0) == (tag == "slow")
        p = np.array([tg["x"], tg["y"]]) + tg["speed"] * IMAZU_T * np.array(
            [math.cos(chi), math.sin(chi)])
        assert float(np.hypot(*(p - C))) < 0.01 * L_KVLCC2, (case, tg["name"])
    assert "ais" in d["sensors"]


def _lean_imazu(case: int) -> Scenario:
    """Imazu ``case`` on a 0.5 s tick, 2 Hz controllers (own ship and targets), no AIS,
    no tracks, until 100 s past the meeting: the same ships and initial conditions."""
    sc = load_scenario(f"kvlcc2-imazu-{case:02d}")
    d = copy.deepcopy(sc.data)
    d["ship"].pop("_family")
    d["sensors"].pop("ais")
    d["tracker"] = {"type": "none"}
    d["scenario"].update(duration=IMAZU_T + 100.0, tick=0.5)
    d["controller"]["rate_hz"] = 2.0
    for tg in d["traffic"]:
        tg["controller"] = {"type": "heading-autopilot", "rate_hz": 2.0}
    return Scenario.from_dict(d)


@pytest.mark.parametrize("case", [4, 17])
def test_imazu_full_plants_meet_at_the_common_point(case):
    """Own ship on its route and KVLCC2 MMG targets on their autopilots, from the logs.

    Target: every ship within 0.1 L (32 m) of C at t = T (case 4: one crossing target;
    case 17: a slower overtaken target and two crossing ones).
    """
    sc = _lean_imazu(case)
    res = wb.run(sc, progress=False)
    assert res.status == "ok", res.message
    log = res.log
    k = int(round(IMAZU_T / sc.tick))
    C = np.array(sc.data["reference"]["waypoints"][1])
    pos = [(log.state("x")[k], log.state("y")[k])]
    pos += [(log.series(f"traffic.{t['name']}.x")[k], log.series(f"traffic.{t['name']}.y")[k])
            for t in sc.data["traffic"]]
    dist = [float(np.hypot(x - C[0], y - C[1])) for x, y in pos]
    assert max(dist) < 0.1 * L_KVLCC2, dist
    assert [t["kind"] for t in res.traffic] == ["plant"] * len(sc.data["traffic"])


# ----------------------------------------------------------------------------- motion
def test_kinematic_targets_move_exactly():
    """Straight: p0 + U t (cos chi, sin chi). Waypoints: along the polyline at U, the
    last leg continued (reference: the arc length U t laid off on the legs)."""
    wps = [[3000.0, 1500.0], [3000.0, 2500.0]]  # 1000 m north-east-ish, then 1000 m east
    res = wb.run(Scenario.from_dict(_doc([_kin(), _kin("k2", x=2200.0, y=900.0, heading=0.0,
                                                       waypoints=wps)], duration=400.0)),
                 progress=False)
    log = res.log
    t = log.time
    chi = math.radians(200.0)
    assert np.allclose(log.series("traffic.k1.x"), 3000.0 + 5.0 * t * math.cos(chi),
                       atol=1e-9)
    assert np.allclose(log.series("traffic.k1.y"), 500.0 + 5.0 * t * math.sin(chi), atol=1e-9)
    assert np.allclose(log.series("traffic.k1.cog"), chi, atol=1e-12)  # as given, unwrapped
    # k2: leg 1 from (2200, 900) to (3000, 1500) is 1000 m long: 200 s at 5 m/s
    i = np.searchsorted(t, 100.0)
    assert log.series("traffic.k2.x")[i] == pytest.approx(2200.0 + 400.0, abs=1e-9)
    assert log.series("traffic.k2.y")[i] == pytest.approx(900.0 + 300.0, abs=1e-9)
    j = np.searchsorted(t, 200.0 + 60.0)  # 300 m along leg 2 (east)
    assert log.series("traffic.k2.x")[j] == pytest.approx(3000.0, abs=1e-9)
    assert log.series("traffic.k2.y")[j] == pytest.approx(1800.0, abs=1e-9)
    assert log.series("traffic.k2.psi")[j] == pytest.approx(math.pi / 2)


def test_traffic_leaves_the_own_ship_alone_and_without_traffic_is_the_baseline():
    """Targets seen by nobody change nothing of the own ship, bit for bit; the context's
    without_traffic() is the run without them (invariants)."""
    doc = _doc([_kin()], duration=100.0,
               sensors={"heading": {"rate_hz": 10.0, "noise": 0.2}, "rot": {"rate_hz": 10.0}},
               observer={"type": "direct"})
    doc["controller"] = {"type": "heading-autopilot"}
    doc["reference"] = {"heading": 0.0}
    with_tr = wb.run(Scenario.from_dict(doc), progress=False)
    doc.pop("traffic")
    doc.pop("tracker")
    without = wb.run(Scenario.from_dict(doc), progress=False)
    assert with_tr.status == without.status == "ok", with_tr.message
    assert np.array_equal(with_tr.log.X, without.log.X)
    assert np.array_equal(with_tr.log.series("meas.heading"), without.log.series("meas.heading"),
                          equal_nan=True)
    assert json.dumps(with_tr.metrics, sort_keys=True) == json.dumps(without.metrics, sort_keys=True)
    cl = build(Scenario.from_dict(_doc([_kin()], duration=100.0)))
    res = execute(cl)
    from workbench.sim.engine import run_context

    base = run_context(cl, res.log).without_traffic()
    assert not any(k.startswith("traffic.") for k in base.data)
    assert np.array_equal(base.X[: base.n_valid], res.log.X[: res.log.n_valid])


def _recorder():
    """A controller class that holds the rudder and records what its reference carried
    (in a class attribute: the engine runs a copy of the object)."""

    class Recorder:
        commands = ("delta",)
        seen: list = []

        def step(self, t, estimate, reference):
            self.seen.append((t, sorted(reference), list(reference.get("tracks", []))))
            return {"delta": 0.0}

    return Recorder()



    pass


def test_controller_sees_targets_only_through_tracks():
    """[tracker] type = "truth": reference["tracks"] holds the true target as a confirmed
    track with DCPA/TCPA (reference: first principles); without traffic no "tracks" key."""
    rec = _recorder()
    doc = _doc([_kin(x=4000.0, y=0.0, heading=180.0, speed=4.0)], duration=20.0,
               tracker={"type": "truth"})
    res = wb.run(Scenario.from_dict(doc), controller=rec, progress=False)
    assert res.status == "ok", res.message
    t, keys, tracks = rec.seen[-1]
    assert "tracks" in keys and len(tracks) == 1
    tr = tracks[0]
    assert tr.mmsi == 200000001 and tr.status == "confirmed"
    assert tr.x == pytest.approx(4000.0 - 4.0 * t, abs=1e-9)
    log = res.log
    k = int(round(t / 0.1))
    U = math.hypot(log.state("u")[k], log.state("v")[k])
    psi = log.state("psi")[k]
    cog = psi + math.atan2(log.state("v")[k], log.state("u")[k])
    dcpa, tcpa = _cpa([log.state("x")[k], log.state("y")[k]],
                      [U * math.cos(cog), U * math.sin(cog)], [tr.x, tr.y], [-4.0, 0.0])
    assert tr.dcpa_m == pytest.approx(dcpa, abs=1e-6)
    assert tr.tcpa_s == pytest.approx(tcpa, abs=1e-6)
    assert log.series("track.k1.tcpa")[k] == pytest.approx(tcpa, abs=1e-6)
    rec2 = _recorder()
    doc.pop("traffic")
    doc.pop("tracker")
    wb.run(Scenario.from_dict(doc), controller=rec2, progress=False)
    assert all("tracks" not in keys for _, keys, _ in rec2.seen)


def test_target_sensor_and_tracker_seam():
    """The engine calls every target sensor at every tick with the TRUE own state and
    the true targets, and the tracker at observer ticks with the reports since then."""
    calls: dict[str, list] = {"reports": [], "predict": [], "update": []}

    class Sensor:
        channel = "ais"

        def reports(self, k, t, own, targets):
            calls["reports"].append((k, t, dict(own), [tg.name for tg in targets]))
            return [("report", k)]

    class Tracker:
        def reset(self):
            pass

        def predict(self, t):
            calls["predict"].append(t)

        def update(self, reports, own):
            calls["update"].append(list(reports))

        def tracks(self):
            return []

    doc = _doc([_kin(), _kin("k2", x=-2000.0)], duration=2.0,
               observer={"type": "truth", "rate_hz": 2.0})
    cl = build(Scenario.from_dict(doc))
    cl.traffic_runtime.sensors = [Sensor()]
    cl.traffic_runtime.tracker = Tracker()
    cl.traffic_runtime.tracker_type = "mtt"
    from workbench.sim.traffic_sensors import TargetTruth

    cl.traffic_runtime._truth_cls = TargetTruth
    log = new_log(cl)
    res = execute(cl, log=log)
    assert res.status == "ok", res.message
    assert [c[0] for c in calls["reports"]] == list(range(cl.n + 1))  # every tick
    k, t, own, names = calls["reports"][7]
    assert names == ["k1", "k2"]
    assert own["x"] == log.state("x")[7] and own["psi"] == log.state("psi")[7]
    assert calls["predict"] == pytest.approx([0.0, 0.5, 1.0, 1.5, 2.0])
    # at each observer tick: the reports of the ticks since the previous one
    assert [len(u) for u in calls["update"]] == [1, 5, 5, 5, 5]


# ----------------------------------------------------------------------------- random
def test_random_traffic_draws_the_asked_geometry_per_seed():
    """Each seed: 3 targets whose bearing, range, speed and CPA (first principles, own
    ship straight at its initial velocity) lie in the asked ranges; seeds differ, a seed
    repeats exactly."""
    d = copy.deepcopy(load_scenario("kvlcc2-random-traffic").data)
    d["ship"].pop("_family")
    d["sensors"].pop("ais")  # the draws come before the target sensors: the same targets
    d["tracker"] = {"type": "none"}
    sc = Scenario.from_dict(d)
    tab = sc.data["traffic_random"]
    draws = {}
    for seed in (1, 2, 1):
        cl = build(sc, seed=seed)
        U = cl.plant.straight_run(cl.plant.service_speed)[0][cl.plant.state_index("u")]
        tg = [(t.rows[0], t.info) for t in cl.traffic]
        assert len(tg) == tab["count"]
        for row, info in tg:
            x, y, psi, u = row[:4]
            rng_m = math.hypot(x, y)
            brg = math.degrees(math.atan2(y, x)) % 360.0
            assert tab["range"][0] - 1e-6 <= rng_m <= tab["range"][1] + 1e-6
            assert tab["bearing"][0] <= brg <= tab["bearing"][1]
            assert tab["speed"][0] - 1e-9 <= u <= tab["speed"][1] + 1e-9
            dcpa, tcpa = _cpa([0.0, 0.0], [U, 0.0], [x, y],
                              [u * math.cos(psi), u * math.sin(psi)])
            assert dcpa <= tab["cpa"][1] + 1e-6 and tcpa > 0.0
            assert info.kind == "kinematic" and info.length == cl.plant.length
        draws.setdefault(seed, []).append([tuple(r[:4]) for r, _ in tg])
    assert draws[1][0] == draws[1][1]
    assert draws[1][0] != draws[2][0]


# ----------------------------------------------------------------------------- API
def test_target_objects_equal_tables_and_the_result_lists_the_traffic(tmp_path):
    """wb.Target (SI, rad) and the [[traffic]] table (deg) are the same run."""
    tg = wb.Target("k1", x=3000.0, y=500.0, heading=math.radians(200.0), speed=5.0,
                   length=100.0, beam=20.0)
    doc = _doc([], duration=30.0)
    a = wb.run(Scenario.from_dict(doc), traffic=[tg], progress=False, out=tmp_path)
    b = wb.run(Scenario.from_dict(_doc([_kin()], duration=30.0)), progress=False)
    assert np.array_equal(a.log.series("traffic.k1.y"), b.log.series("traffic.k1.y"))
    summary = json.loads((tmp_path / "result.json").read_text())
    assert summary["traffic"] == [{"name": "k1", "ship": "kinematic", "kind": "kinematic",
                                   "length": 100.0, "beam": 20.0, "mmsi": 200000001}]
    assert wb.load_result(tmp_path).traffic == summary["traffic"]
    none = wb.run(Scenario.from_dict(_doc([_kin()], duration=30.0)), traffic=[],
                  progress=False)
    assert not any(k.startswith("traffic.") for k in none.log.data)


@pytest.mark.parametrize(("change", "match"), [
    ({"color": "red"}, r"\[traffic\[0\]\] has unknown key\(s\) color"),
    ({"length": None}, r"traffic\[0\]\.length is missing"),
    ({"ship": "no-such-ship"}, r"traffic\[0\]\.ship: .*no-such-ship"),
    ({"speed": -1.0}, r"traffic\[0\]\.speed = -1\.0: expected"),
    ({"ais_class": "C"}, r"traffic\[0\]\.ais_class = 'C'"),
    ({"controller": {"type": "los"}}, r"traffic\[0\]\.controller: a kinematic target"),
])
def test_traffic_tables_are_validated_naming_file_and_key(change, match):
    tab = _kin()
    for k, v in change.items():
        if v is None:
            tab.pop(k)
        else:
            tab[k] = v
    with pytest.raises(ScenarioError, match=match) as err:
        Scenario.from_dict(_doc([tab]), "my-file.toml")
    assert str(err.value).startswith("my-file.toml:")
    with pytest.raises(ScenarioError, match=r"traffic\[1\]\.name = 'k1'"):
        Scenario.from_dict(_doc([_kin(), _kin()]))
    with pytest.raises(ScenarioError, match="tracker.type = 'kalman'"):
        Scenario.from_dict(_doc([_kin()], tracker={"type": "kalman"}))
    with pytest.raises(ScenarioError, match=r"\[sensors.ais\] has unknown key\(s\) noise"):
        Scenario.from_dict(_doc([_kin()], sensors={"ais": {"noise": 1.0}}))
    with pytest.raises(ScenarioError, match=r"sensors.radar.detection_probability = 1.5"):
        Scenario.from_dict(_doc([_kin()], sensors={"radar": {"detection_probability": 1.5}}))
    with pytest.raises(ScenarioError, match=r"traffic_random.cpa = \[0.0, 9000.0\]"):
        Scenario.from_dict(_doc([], traffic_random={"count": 1, "cpa": [0.0, 9000.0]}))


# ----------------------------------------------------------------------------- trafficgen
@pytest.mark.parametrize("kind", ["head-on", "overtaking-give-way", "crossing-give-way",
                                  "crossing-stand-on"])
def test_trafficgen_encounters_become_scenarios(kind):
    """trafficgen's situation as a scenario: the target meets the own ship (CPA from
    first principles, own ship straight) within 0.5 L about trafficgen's vector time
    (15 min; trafficgen rounds positions to metres and speeds to 0.1 kn)."""
    sit = trafficgen_situation([kind], seed=1)
    doc = trafficgen_scenario(sit, name=f"tg-{kind}")
    sc = Scenario.from_dict(doc)
    own_u = sc.data["ship"]["speed"]
    (tg,) = sc.data["traffic"]
    chi = math.radians(tg["heading"])
    dcpa, tcpa = _cpa([0.0, 0.0], [own_u, 0.0], [tg["x"], tg["y"]],
                      [tg["speed"] * math.cos(chi), tg["speed"] * math.sin(chi)])
    assert dcpa < 0.5 * L_KVLCC2, (kind, dcpa)
    assert tcpa == pytest.approx(900.0, abs=120.0), (kind, tcpa)
    assert load_scenario(f"trafficgen:{kind}@1").data["traffic"] == sc.data["traffic"]


def test_encounter_figure_and_the_run_plots(tmp_path):
    """--plot of a run with traffic writes encounter.png; the figure has the track, the
    distance, the DCPA/TCPA, the heading and the COLREG panels."""
    from workbench.sim.engine import run as engine_run

    res = engine_run(Scenario.from_dict(_doc([_kin(), _kin("k2", x=-2000.0, heading=10.0)],
                                             duration=60.0)), out_dir=tmp_path, plot=True)
    assert (tmp_path / "encounter.png").is_file()
    assert str(tmp_path / "encounter.png") in res.files
    fig = res.plot("encounter")
    assert len(fig.axes) == 5 + 1  # five panels and the TCPA twin axis
    from plants.errors import InputError

    with pytest.raises(InputError, match="no target ships"):
        wb.run(Scenario.from_dict(_doc([], duration=5.0)), progress=False).plot("encounter")


def _patch_polygons(fig):
    """The outline polygons of the track panel (the figure's first axes), (n, 2) each."""
    return [np.asarray(pt.get_xy(), dtype=float) for pt in fig.axes[0].patches]


def _drawn(polys, outline, x, y, psi):
    """Whether ``outline`` at pose (x, y, psi) is among ``polys`` (closed or open)."""
    from workbench.plots.common import outline_at

    want = outline_at(np.asarray(outline, dtype=float), x, y, psi)
    return any(p.shape[0] >= want.shape[0] and np.allclose(p[:want.shape[0]], want,
                                                           rtol=0.0, atol=1e-9)
               for p in polys)


def _user_plant_run(monkeypatch, out):
    """A short run of a user's own ship object (the KVLCC2 of 1.3 times the registry's
    beam) with one full-plant target ``c1`` whose plant object (the
    registry's ``cargo-nomoto2`` of other length and beam) is what the run built; the
    registry is given back before the run's figures are drawn. Returns (result, own
    object, target object, registry ship)."""
    import plants.registry as registry

    reg = registry.load_ship("cargo-nomoto2")
    kv = registry.load_ship("kvlcc2")
    own = type(kv)(kv.params.replace(B=1.3 * kv.beam))
    ran = type(reg)(reg.params.replace(L=1.5 * reg.length, B=0.6 * reg.beam))
    real = registry.load_ship

    def load_ship(name):
        return ran if name == "cargo-nomoto2" else real(name)

    doc = {"scenario": {"name": "outline-test", "duration": 6.0},
           "ship": {"name": "kvlcc2"}, "observer": {"type": "truth"},
           "traffic": [{"name": "c1", "ship": "cargo-nomoto2", "x": 3000.0, "y": 500.0,
                        "heading": 200.0, "speed": 7.7},
                       _kin("k1", x=-2500.0)],
           "tracker": {"type": "none"}, "metrics": {"sets": ["basic"]}}
    with monkeypatch.context() as m:
        m.setattr(registry, "load_ship", load_ship)
        res = wb.run(Scenario.from_dict(doc), plant=own, progress=False, out=out)
    assert res.status == "ok", res.message
    return res, own, ran, reg


def test_encounter_figure_draws_the_ships_that_ran(tmp_path, monkeypatch):
    """Invariant: the encounter figure draws the ships of the run that happened, never
    ships looked up again by name. A full-plant target's traffic record carries the
    outline of the target plant object that ran (here 1.5 L, 0.6 B of the registry ship
    of the same name, which the registry gives again at plot time): the figure draws
    that outline at the target's logged pose, not the registry's. The own ship, with no
    ``plant`` given, is ``result.plant`` (a user's KVLCC2 object of 1.3 B), not the
    hexagon of 320 m x 58 m nor the registry's KVLCC2."""
    from workbench.plots.encounter import _outline, encounter_figure

    res, own, ran, reg = _user_plant_run(monkeypatch, tmp_path)
    c1 = {tg["name"]: tg for tg in res.traffic}["c1"]
    assert np.array_equal(np.asarray(c1["outline"]), ran.outline())
    assert np.array_equal(_outline(c1), ran.outline())
    assert not np.allclose(ran.outline(), reg.outline())
    assert "outline" not in {tg["name"]: tg for tg in res.traffic}["k1"]  # length, beam only
    log = res.log
    pose = [float(log.series(f"traffic.c1.{k}")[0]) for k in ("x", "y", "psi")]
    own_pose = [float(log.state(k)[0]) for k in ("x", "y", "psi")]
    polys = _patch_polygons(encounter_figure(res))
    assert _drawn(polys, ran.outline(), *pose)
    assert not _drawn(polys, reg.outline(), *pose)
    assert _drawn(polys, own.outline(), *own_pose)
    assert not _drawn(polys, wb.load_ship("kvlcc2").outline(), *own_pose)


def test_stored_runs_draw_the_same_outlines_and_old_records_still_plot(tmp_path,
                                                                     monkeypatch):
    """Invariant: a saved and loaded run gives the same traffic records (outlines to the
    last bit: JSON floats round-trip) and the same outline polygons in its figure as the
    run in memory. A result.json written before targets recorded their outline (and
    before runs recorded their plant) still plots: its full-plant target falls back to
    the registry ship of its name as the registry has it now (the documented fallback),
    its kinematic target to the hexagon of its length and beam. A malformed recorded
    outline is an InputError naming the key."""
    from plants.errors import InputError
    from plants.geometry import hull_outline
    from workbench.plots.encounter import encounter_figure

    res, own, ran, reg = _user_plant_run(monkeypatch, tmp_path)
    loaded = wb.load_result(tmp_path)
    assert loaded.traffic == res.traffic
    assert np.array_equal(loaded.plant.outline(), own.outline())
    a, b = _patch_polygons(encounter_figure(res)), _patch_polygons(encounter_figure(loaded))
    assert len(a) == len(b) and all(np.array_equal(p, q) for p, q in zip(a, b, strict=True))

    doc = json.loads((tmp_path / "result.json").read_text())
    for tg in doc["traffic"]:
        tg.pop("outline", None)
    doc.pop("plant")
    (tmp_path / "result.json").write_text(json.dumps(doc))
    old = wb.load_result(tmp_path)
    assert all("outline" not in tg for tg in old.traffic)
    log = old.log
    polys = _patch_polygons(encounter_figure(old))
    c1 = [float(log.series(f"traffic.c1.{k}")[0]) for k in ("x", "y", "psi")]
    k1 = [float(log.series(f"traffic.k1.{k}")[0]) for k in ("x", "y", "psi")]
    assert _drawn(polys, reg.outline(), *c1)
    assert _drawn(polys, hull_outline(100.0, 20.0), *k1)

    doc["traffic"][0]["outline"] = [[1.0, 0.0], [0.0, float("nan")]]
    (tmp_path / "result.json").write_text(json.dumps(doc))
    with pytest.raises(InputError, match=r"'traffic'\[0\]\.outline: expected 3 or more"):
        wb.load_result(tmp_path)


def test_full_plant_targets_hold_course_and_follow_waypoints():
    """Full-plant targets (Nomoto cargo ship, the same RK4 Stepper as the own ship):
    `straight` keeps its heading and speed (reference: p0 + U t on the heading, to
    1e-6 m); `waypoints` turns onto its second leg (x = 2000 m, eastwards) and ends
    on it within 0.1 L."""
    doc = _doc([{"name": "c1", "ship": "cargo-nomoto2", "x": 0.0, "y": 2000.0,
                 "heading": 0.0, "speed": 7.7,
                 "waypoints": [[2000.0, 2000.0], [2000.0, 5000.0]]},
                {"name": "c2", "ship": "cargo-nomoto2", "x": 0.0, "y": -2000.0,
                 "heading": 30.0, "speed": 7.7}], duration=700.0)
    res = wb.run(Scenario.from_dict(doc), progress=False)
    assert res.status == "ok", res.message
    log = res.log
    t = log.time[-1]
    chi = math.radians(30.0)
    assert log.series("traffic.c2.x")[-1] == pytest.approx(7.7 * t * math.cos(chi), abs=1e-6)
    assert log.series("traffic.c2.y")[-1] == pytest.approx(-2000.0 + 7.7 * t * math.sin(chi),
                                                           abs=1e-6)
    L = wb.load_ship("cargo-nomoto2").length
    assert abs(log.series("traffic.c1.x")[-1] - 2000.0) < 0.1 * L
    assert log.series("traffic.c1.y")[-1] > 4000.0
    assert math.cos(log.series("traffic.c1.psi")[-1] - math.pi / 2) > math.cos(
        math.radians(5.0))


def test_acting_target_runs_its_own_avoidance_on_truth_tracks():
    """A ``[[traffic]]`` target with a ``colav`` table (its los follower asks SB-MPC, fed
    truth tracks of the other ships): head-on with a KVLCC2 that does nothing (trim
    inputs held), the target (Nomoto cargo ship) alters to its own starboard (Rule 14),
    leaves the own ship on its port side and keeps its layer's safety distance, 1000 m
    (the run without the table closes to under 10 m, one tick of closing: the target's route
    is the own line)."""
    tg = {"name": "c1", "ship": "cargo-nomoto2", "x": 12000.0, "y": 0.0, "heading": 180.0,
          "speed": 7.7, "waypoints": [[-8000.0, 0.0]],
          "controller": {"type": "los", "guidance": "los", "lookahead": 700.0,
                         "radius": 800.0},
          "colav": {"type": "sbmpc"}}
    sc = {"scenario": {"name": "traffic-test", "duration": 1000.0, "tick": 0.5}}
    res = wb.run(Scenario.from_dict(_doc([tg], **sc)), progress=False)
    assert res.status == "ok", res.message
    log = res.log
    x, y = log.state("x"), log.state("y")
    tx, ty = log.series("traffic.c1.x"), log.series("traffic.c1.y")
    d = np.hypot(tx - x, ty - y)
    k = int(np.argmin(d))
    assert d.min() >= 1000.0
    assert ty.min() < -500.0 and ty.max() < 1.0  # turned west: starboard of a ship heading 180
    psi_t = log.series("traffic.c1.psi")[k]
    # own ship relative to the target, target's body y (starboard positive): port side < 0
    assert -(x[k] - tx[k]) * math.sin(psi_t) + (y[k] - ty[k]) * math.cos(psi_t) < 0.0
    plain = copy.deepcopy(tg)
    del plain["colav"]
    base = wb.run(Scenario.from_dict(_doc([plain], **sc)), progress=False).log
    assert np.min(np.hypot(base.series("traffic.c1.x") - base.state("x"),
                           base.series("traffic.c1.y") - base.state("y"))) < 10.0
