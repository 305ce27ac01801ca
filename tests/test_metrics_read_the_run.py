"""Metrics read the run that happened: the target plant's hull, the run's status, its
rudder input and the states it can score.

- colav: a full-plant target is scored with the outline of the plant that ran
  (``TargetInfo.outline``, its traffic record's ``outline``), not the hexagon of its
  length and beam; a kinematic target (no outline) keeps the hexagon.
- basic: ``completed`` is true only for a run that reached its duration with status
  ``"ok"`` (a run that diverged at its final row has every row logged).
- the rudder figures follow ``[actuators.rudder] input`` (a plant whose rudder is not
  named ``delta`` is scored like one that is; the keys stay the same).
- estimation: a state whose unit has no key suffix is left out; the other estimated
  states are scored and the run is not an error.
- a log whose last row is inf gives the figures of its finite rows without NumPy
  RuntimeWarnings.
"""

from __future__ import annotations

import math
import warnings
from types import SimpleNamespace

import numpy as np
import pytest

from workbench.sim.aftermath import finish_metrics
from workbench.sim.engine import RunLog
from workbench.sim.metrics.basic import basic, estimation, heading
from workbench.sim.metrics.berthing import berthing
from workbench.sim.metrics.colav import colav, hull_outline, outline_distances
from workbench.sim.metrics.context import RunContext, TargetInfo
from workbench.sim.metrics.dp import station_keeping
from workbench.sim.metrics.path import path_following, saturated_fraction
from workbench.sim.metrics.waves import wave_heading

#: the 8-point outline of esso-osaka-3m (plants.mmg_lowspeed), body axes, m:
#: shoulders at 0.42 L, stern corners chamfered
ESSO = np.array([[1.5, 0.0], [1.26, 0.244625], [-1.35, 0.244625], [-1.5, 0.1712375],
                 [-1.5, -0.1712375], [-1.35, -0.244625], [1.26, -0.244625], [1.5, 0.0]])
OWN_L, OWN_B = 320.0, 58.0


def _two_ship_ctx(target: TargetInfo, y0: float = 40.0) -> RunContext:
    """Own ship (hexagon of 320 m x 58 m) at the origin heading north; the target at
    (0, y0) m heading 135 deg, both at rest for three ticks."""
    n = 3
    t = np.arange(float(n))
    X = np.zeros((n, 3))
    log = RunLog(t=t, X=X, U_cmd=np.zeros((n, 0)), U_act=np.zeros((n, 0)),
                 W=np.zeros((n, 0)),
                 data={"traffic.m.x": np.zeros(n), "traffic.m.y": np.full(n, y0),
                       "traffic.m.psi": np.full(n, math.radians(135.0)),
                       "traffic.m.sog": np.zeros(n), "traffic.m.cog": np.zeros(n)},
                 state_names=["x", "y", "psi"], input_names=[], disturbance_names=[],
                 n_valid=n)
    own = SimpleNamespace(length=OWN_L, beam=OWN_B,
                          outline=lambda: hull_outline(OWN_L, OWN_B))
    return RunContext(log, SimpleNamespace(data={}), own, {}, {}, {}, (target,), {})


def test_a_target_plant_is_scored_with_its_own_hull():
    """Reference (analytic): the target heading 135 deg turns its stern quarter to the
    own ship's starboard side (the line y = B/2 = 29 m); a body point (bx, by) lies at
    east y0 + (bx - by) / sqrt 2. The nearest vertex of the esso-osaka-3m hull is the
    chamfer end (-1.5, 0.1712375) m: gap 40 - 29 - 1.6712375 / sqrt 2 m. The hexagon
    of the same length and beam has its square corner (-1.5, 0.244625) m there: a gap
    0.052 m smaller, which a kinematic target (no outline) keeps."""
    real = TargetInfo("m", "esso-osaka-3m", "plant", 3.0, 0.48925, 1,
                      tuple(map(tuple, ESSO)))
    m = colav(_two_ship_ctx(real))
    assert m["min_outline_distance_m.m"] == pytest.approx(11.0 - 1.6712375 / math.sqrt(2),
                                                          abs=1e-9)
    hexagon = colav(_two_ship_ctx(TargetInfo("m", "kinematic", "kinematic", 3.0, 0.48925,
                                             1)))
    assert hexagon["min_outline_distance_m.m"] == pytest.approx(
        11.0 - (1.5 + 0.244625) / math.sqrt(2), abs=1e-9)
    # the collision check reads the same hull: 1.2 m closer, the hexagon's corner is
    # inside the own ship, the real hull's chamfer still clear by 0.016 m
    assert colav(_two_ship_ctx(real, 40.0 - 9.8))["collision"] is False
    assert colav(_two_ship_ctx(TargetInfo("m", "kinematic", "kinematic", 3.0, 0.48925, 1),
                               40.0 - 9.8))["collision"] is True


@pytest.fixture(scope="module")
def esso_target_run():
    """A 2 s run of a KVLCC2 with an esso-osaka-3m target plant 40 m to starboard."""
    from workbench.sim.engine import build, execute
    from workbench.sim.scenario import Scenario

    doc = {"scenario": {"name": "hull-of-the-target", "duration": 2.0, "tick": 0.1,
                        "seed": 1},
           "ship": {"name": "kvlcc2", "speed": 1.0},
           "observer": {"type": "truth"},
           "controller": {"type": "heading-autopilot"},
           "reference": {"heading": 0.0},
           "traffic": [{"name": "model", "ship": "esso-osaka-3m", "x": 0.0, "y": 40.0,
                        "heading": 135.0, "speed": 0.5}],
           "metrics": {"sets": ["basic", "colav"]}}
    cl = build(Scenario.from_dict(doc))
    return cl, execute(cl)


def test_the_engine_carries_the_target_plants_outline_into_the_metrics(esso_target_run):
    """Invariant: the target's TargetInfo.outline is its plant's outline() (the record's
    ``outline``), and the run's outline distance is the one of that hull on the logged
    tracks (the hexagon of its length and beam gives another)."""
    cl, res = esso_target_run
    tg = cl.traffic[0]
    assert np.array_equal(np.asarray(tg.info.outline), tg.plant.outline())
    assert np.array_equal(np.asarray(res.traffic[0]["outline"]), tg.plant.outline())
    log = res.log
    own = SimpleNamespace(x=log.state("x"), y=log.state("y"), psi=log.state("psi"),
                          polygon=cl.plant.outline)
    idx = np.arange(log.n_valid)

    def target(outline):
        return SimpleNamespace(x=log.series("traffic.model.x"),
                               y=log.series("traffic.model.y"),
                               psi=log.series("traffic.model.psi"), polygon=lambda: outline)

    real = float(np.min(outline_distances(own, target(tg.plant.outline()), idx)[0]))
    hexagon = float(np.min(outline_distances(own, target(hull_outline(3.0, 0.48925)), idx)[0]))
    assert res.metrics["min_outline_distance_m.model"] == real
    assert abs(real - hexagon) > 0.05


def test_completed_needs_status_ok(esso_target_run):
    """Invariant: a run whose every row is logged is complete only with status "ok";
    the same log finished as "diverged" (divergence found at the final row) is not."""
    from workbench.sim.engine import finish

    cl, res = esso_target_run
    assert res.status == "ok" and res.log.n_valid == res.log.t.size
    assert res.metrics["completed"] is True
    again = finish(cl, res.log, "diverged", "diverged at t = 2 s: state x")
    assert again.metrics["completed"] is False and again.status == "diverged"
    # a context built elsewhere (context_from's default) is an "ok" run
    ctx = RunContext(res.log, cl.scenario, cl.plant, {}, {}, {})
    assert basic(ctx)["completed"] is True
    assert basic(RunContext(res.log, cl.scenario, cl.plant, {}, {}, {},
                            status="error"))["completed"] is False


N = 11


def _log(rudder: str = "delta", last: float = np.nan) -> RunLog:
    """Ten finite ticks (t = 0 ... 9 s) and a failed row (``last``); the rudder input
    named ``rudder``, -5 ... 5 deg; heading error psi = PSI_DEG deg against psi_d = 0."""
    states = ["x", "y", "psi", "u", "v", "r"]
    X = np.full((N, len(states)), last)
    k = np.arange(N - 1, dtype=float)
    X[:-1] = 0.0
    X[:-1, 0], X[:-1, 1] = k, np.array([0.0, 1.0, -2.0, 0.5, 3.0, -1.0, 0.0, 2.5, -0.5, 1.5])
    X[:-1, 2] = np.radians(np.linspace(-4.0, 5.0, N - 1))
    X[:-1, 3] = 1.0
    U = np.zeros((N, 2))
    U[:, 0] = np.radians(np.linspace(-5.0, 5.0, N))
    U[:, 1] = 1.0
    U[-1] = last
    return RunLog(t=np.arange(N) * 1.0, X=X, U_cmd=U.copy(), U_act=U.copy(),
                  W=np.zeros((N, 0)), data={"ref.psi_d": np.zeros(N),
                                            "diag.segment": np.zeros(N)},
                  state_names=states, input_names=[rudder, "n"], disturbance_names=[],
                  n_valid=N)


def _ctx(log, scenario_data=None, limits=None, plant=None, options=None):
    plant = plant or SimpleNamespace(length=1.0)
    return RunContext(log, SimpleNamespace(data=scenario_data or {}), plant, limits or {},
                      {}, {"waypoints": np.array([[0.0, 0.0], [1000.0, 0.0]])}, (),
                      options or {})


def test_rudder_figures_follow_the_runs_rudder_input():
    """Invariant: naming the rudder input ``rudder`` ([actuators.rudder] input) gives
    the figures of the same log with it named ``delta``, under the same keys; the
    maximum |rudder| is 5 deg (reference: the tabled -5 ... 4 deg of the ten finite
    rows); limits +-4 deg: the ticks at -5, -4 and 4 deg (3 of the 10) sit at the limit."""
    lim = math.radians(4.0)
    named = _ctx(_log("rudder"), {"actuators": {"rudder": {"input": "rudder"}}},
                 {"rudder": (-lim, lim)}, options={"settle": 3.0})
    plain = _ctx(_log("delta"), {"actuators": {"rudder": {"input": "delta"}}},
                 {"delta": (-lim, lim)}, options={"settle": 3.0})
    assert named.rudder == "rudder" and plain.rudder == "delta"
    for fn in (basic, heading, path_following, wave_heading):
        a, b = fn(named), fn(plain)
        assert a == b or all(a[k] == b[k] or (a[k] != a[k] and b[k] != b[k]) for k in b)
        assert set(a) == set(b)
    b = basic(named)
    assert b["max_abs_rudder_deg"] == pytest.approx(5.0, abs=1e-12)
    assert "rudder_rms_deg" in heading(named) and "rudder_rate_rms_deg_s" in wave_heading(named)
    p = path_following(named)
    assert p["rudder_saturated_fraction"] == pytest.approx(3.0 / 10.0, abs=1e-15)
    assert saturated_fraction(named) == p["rudder_saturated_fraction"]
    # a log without the named rudder input has no rudder figures (a plant without a rudder)
    none = _ctx(_log("delta"), {"actuators": {"rudder": {"input": "rudder"}}})
    assert none.rudder is None and "max_abs_rudder_deg" not in basic(none)
    assert math.isnan(saturated_fraction(none))


def test_estimation_leaves_out_a_state_without_a_unit_suffix():
    """A plant with an extra state ``m_fuel`` (kg, no metric key suffix) and an
    estimate of it: the set scores x (estimate 0.5 m off everywhere: RMS 0.5 m) and
    psi, leaves m_fuel out, and the guarded metric pass keeps the run "ok"."""
    log = _log()
    log.state_names = ["x", "y", "psi", "u", "v", "r", "m_fuel"]
    log.X = np.column_stack([log.X, np.full(N, 1000.0)])
    log.data["est.x"] = log.X[:, 0] + 0.5
    log.data["est.psi"] = log.X[:, 2].copy()
    log.data["est.m_fuel"] = np.full(N, 990.0)
    units = {"x": "m", "y": "m", "psi": "rad", "u": "m/s", "v": "m/s", "r": "rad/s",
             "m_fuel": "kg"}
    plant = SimpleNamespace(length=1.0, STATES=[SimpleNamespace(name=k, unit=u)
                                                for k, u in units.items()])
    ctx = _ctx(log, plant=plant)
    m = estimation(ctx)
    assert m == {"est_x_rms_m": pytest.approx(0.5, abs=1e-12), "est_psi_rms_deg": 0.0}
    sc = SimpleNamespace(data={"metrics": {"sets": ["basic", "estimation"]}})
    ctx = RunContext(log, sc, plant, {}, {}, {}, (), {})
    metrics, status, message = finish_metrics(ctx, "ok", "", dict)
    assert status == "ok" and message == "" and set(m) <= set(metrics)


def test_actuators_leave_out_an_input_without_a_unit_suffix():
    """As the estimation set: a plant whose second input is a valve opening in %
    (no metric key suffix) keeps its rudder figures (commanded = actual: tracking RMS
    0; -5 ... 5 deg in 1 deg steps per s over the ten finite ticks: rate 1 deg/s) and
    leaves the valve out, and the guarded metric pass keeps the run "ok"."""
    from workbench.sim.metrics.basic import actuators

    log = _log()
    log.input_names = ["delta", "valve"]
    plant = SimpleNamespace(length=1.0, INPUTS=[SimpleNamespace(name="delta", unit="rad"),
                                                SimpleNamespace(name="valve", unit="%")])
    m = actuators(_ctx(log, plant=plant))
    assert set(m) == {"delta_tracking_rms_deg", "delta_max_rate_deg_s"}
    assert m["delta_tracking_rms_deg"] == 0.0
    assert m["delta_max_rate_deg_s"] == pytest.approx(1.0, rel=1e-12)
    sc = SimpleNamespace(data={"metrics": {"sets": ["basic", "actuators"]}})
    ctx = RunContext(log, sc, plant, {}, {}, {}, (), {})
    metrics, status, message = finish_metrics(ctx, "ok", "", dict)
    assert status == "ok" and message == "" and set(m) <= set(metrics)


def test_an_inf_last_row_gives_the_finite_figures_without_warnings():
    """Reference: the figures of the same log with a NaN last row (both rows are left
    out); no RuntimeWarning is raised while computing them (warnings are errors here)."""
    box = np.array([[0.5, -0.1], [0.5, 0.1], [-0.5, 0.1], [-0.5, -0.1]])
    plant = SimpleNamespace(length=1.0, beam=0.2, outline=lambda: box)
    berth = {"reference": {"berth": {"x": 5.0, "y": -3.0, "psi": 0.0,
                                     "quay": [[0.0, 0.0], [20.0, 0.0]],
                                     "water_point": [5.0, -10.0]}}}
    out = {}
    for last in (np.nan, np.inf, -np.inf):
        log = _log(last=last)
        n = N
        log.data.update({"traffic.b.x": np.linspace(50.0, 40.0, n),
                         "traffic.b.y": np.full(n, 30.0), "traffic.b.psi": np.zeros(n)})
        ctx = RunContext(log, SimpleNamespace(data=berth), plant, {}, {},
                         {"waypoints": np.array([[0.0, 0.0], [1000.0, 0.0]]),
                          "position": (0.0, 0.0)},
                         (TargetInfo("b", "kinematic", "kinematic", 1.0, 0.2, 1),),
                         {"settle": 3.0})
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            got = {}
            for fn in (path_following, colav, berthing, heading, station_keeping,
                       wave_heading):
                got.update({k: v for k, v in fn(ctx).items() if "final" not in k})
        out[last] = got
    ref = out[np.nan]
    # own ship at (k, Y_k), target at (50 - k, 30) m: closest at k = 9, (9, 1.5) m to (41, 30) m
    assert ref["min_distance_m.b"] == pytest.approx(math.hypot(32.0, 28.5), abs=1e-9)
    for last in (np.inf, -np.inf):
        assert set(out[last]) == set(ref)
        for k, v in ref.items():
            w = out[last][k]
            assert w == v or (isinstance(v, float) and math.isnan(v) and math.isnan(w)), k
