"""Metrics over the finite ticks of a run, and the rudder limits as the actuator applied them.

A diverged run's log ends with the row that failed (NaN or inf; ``log.n_valid``
includes it). The registry's convention (:mod:`workbench.sim.metrics.registry`):
every RMS, maximum and minimum is over the ticks whose value is finite, NaN when
none is. Each case below is a synthetic log whose answer is worked out by hand on
its finite rows; the failed row must neither turn a maximum into NaN nor hide a
contact or a collision that happened before it.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from workbench.sim.engine import RunLog
from workbench.sim.metrics.basic import basic, heading
from workbench.sim.metrics.berthing import berthing
from workbench.sim.metrics.colav import ShipTrack, encounter_metrics
from workbench.sim.metrics.context import RunContext
from workbench.sim.metrics.dp import station_keeping
from workbench.sim.metrics.path import path_following, saturated_fraction
from workbench.sim.metrics.roll import roll

#: ten finite ticks (t = 0 ... 9 s) and the diverged row (t = 10 s)
N = 11
STATES = ["x", "y", "psi", "u", "v", "r", "phi"]
Y = np.array([0.0, 1.0, -2.0, 0.5, 3.0, -1.0, 0.0, 2.5, -0.5, 1.5])  # m off the x axis
PSI_DEG = np.array([12.0, -9.0, 4.0, -3.0, 2.0, 1.0, -1.5, 0.5, -0.25, 0.75])
R_DEG_S = np.array([0.0, 0.2, -0.4, 0.3, -0.6, 0.1, 0.0, 0.05, -0.1, 0.2])
PHI_DEG = np.array([0.0, 1.0, 2.0, -4.0, 3.0, -2.0, 1.0, 0.0, -1.0, 0.5])


def _log() -> RunLog:
    """x = k m, y = Y, psi, r, phi as tabled at t = k s (k = 0 ... 9), row 10 all NaN."""
    X = np.full((N, len(STATES)), np.nan)
    k = np.arange(N - 1, dtype=float)
    X[:-1, 0], X[:-1, 1] = k, Y
    X[:-1, 2], X[:-1, 5] = np.radians(PSI_DEG), np.radians(R_DEG_S)
    X[:-1, 3], X[:-1, 4], X[:-1, 6] = 1.0, 0.0, np.radians(PHI_DEG)
    delta = np.radians(np.linspace(-5.0, 5.0, N))[:, None]
    return RunLog(t=np.arange(N) * 1.0, X=X, U_cmd=delta.copy(), U_act=delta.copy(),
                  W=np.zeros((N, 0)), data={"ref.psi_d": np.zeros(N),
                                            "diag.segment": np.zeros(N)},
                  state_names=STATES, input_names=["delta"], disturbance_names=[], n_valid=N)


def _ctx(log, options=None, reference=None, limits=None, plant=None):
    plant = plant or SimpleNamespace(length=1.0)
    return RunContext(log, SimpleNamespace(data={}), plant, limits or {}, {},
                      reference or {}, (), options or {})


def test_maxima_are_over_the_finite_ticks_of_a_diverged_run():
    """Reference: the maxima of the tabled values over rows 0-9 (row 10 is NaN)."""
    log = _log()
    b = basic(_ctx(log))
    assert b["max_abs_r_deg_s"] == pytest.approx(0.6, abs=1e-12)
    assert math.isnan(b["final_x_m"])  # "at the end" is the last row as it is
    # steady: t >= settle = 3 s after the latest change, the run's start counting
    # as one (the first ticks, 12 and -9 deg off, are not steady)
    h = heading(_ctx(log, {"settle": 3.0}))
    assert h["heading_error_max_deg"] == pytest.approx(12.0, abs=1e-12)
    assert h["heading_error_steady_max_deg"] == pytest.approx(3.0, abs=1e-12)
    assert h["heading_error_steady_rms_deg"] == pytest.approx(
        math.sqrt(np.mean(PSI_DEG[3:] ** 2)), abs=1e-12)
    assert roll(_ctx(log, {"roll_limit": 10.0}))["roll_max_deg"] == pytest.approx(4.0, abs=1e-12)
    assert roll(_ctx(log, {"roll_limit": 10.0}))["roll_margin_deg"] == pytest.approx(6.0,
                                                                                     abs=1e-12)


def test_station_keeping_maxima_skip_the_diverged_row():
    """Set point (0, 0), ship at (k, 0): distances 0 ... 9 m; max 9 m; the 95th
    percentile (linear interpolation) 8 + 0.55 = 8.55 m."""
    log = _log()
    log.X[:-1, 1] = 0.0
    m = station_keeping(_ctx(log, reference={"position": (0.0, 0.0)}))
    assert m["position_error_max_m"] == pytest.approx(9.0, abs=1e-12)
    assert m["position_error_r95_m"] == pytest.approx(8.55, abs=1e-12)
    assert m["position_error_rms_m"] == pytest.approx(math.sqrt(np.mean(np.arange(10.0) ** 2)))


def test_path_maxima_skip_the_diverged_row():
    """One 1000 m leg along x; the ship at y = Y: deviation and flown-path distance |Y|,
    maximum 3 m."""
    m = path_following(_ctx(_log(), reference={"waypoints": np.array([[0.0, 0.0],
                                                                      [1000.0, 0.0]])}))
    assert m["path_deviation_max_m"] == pytest.approx(3.0, abs=1e-12)
    assert m["cross_track_max_m"] == pytest.approx(3.0, abs=1e-12)
    assert m["path_deviation_rms_m"] == pytest.approx(math.sqrt(np.mean(Y ** 2)), abs=1e-12)


def test_rudder_saturation_counts_either_limit_of_an_asymmetric_saturation():
    """Limits (-0.2, 0.3) rad; actual rudder -0.2, 0.3, 0, -0.2, 0.1 rad: three of the
    five ticks sit at a limit (3/5), though only one reaches the larger magnitude."""
    log = _log()
    log.n_valid = 5
    log.U_act[:5, 0] = [-0.2, 0.3, 0.0, -0.2, 0.1]
    ctx = _ctx(log, limits={"delta": (-0.2, 0.3)})
    assert saturated_fraction(ctx) == pytest.approx(3.0 / 5.0, abs=1e-15)
    # symmetric limits: |delta| >= limit - 1e-6 rad, as before
    assert saturated_fraction(_ctx(log, limits={"delta": (-0.3, 0.3)})) == pytest.approx(0.2)


class _BerthLog:
    """A berthing log of poses (north, east, heading) at rest."""

    def __init__(self, x, y, psi) -> None:
        self.time = np.arange(len(x)) * 1.0
        self.n_valid = len(x)
        self._s = {"x": np.asarray(x, float), "y": np.asarray(y, float),
                   "psi": np.asarray(psi, float), "u": np.zeros(len(x)), "v": np.zeros(len(x))}

    def state(self, name):
        return self._s[name]

    def has(self, name):
        return False


def test_berth_contact_before_a_diverged_row_is_contact():
    """Quay along y = 0 (keep-out y > 0), a 100 m x 20 m box heading north. At y = -31 m
    the side clears by 21 m; at y = -5 m it reaches 5 m into the quay: minimum
    clearance -5 m, contact; the last pose is NaN."""
    sc = SimpleNamespace(data={"reference": {"berth": {
        "x": 200.0, "y": -31.0, "psi": 0.0, "quay": [[0.0, 0.0], [400.0, 0.0]],
        "water_point": [200.0, -100.0]}}})
    box = np.array([[50.0, -10.0], [50.0, 10.0], [-50.0, 10.0], [-50.0, -10.0]])
    plant = SimpleNamespace(length=100.0, outline=lambda: box)
    log = _BerthLog([200.0, 200.0, 200.0, np.nan], [-31.0, -5.0, -31.0, np.nan],
                    [0.0, 0.0, 0.0, np.nan])
    m = berthing(RunContext(log, sc, plant, {}, {}, {}, (), {}))
    assert m["min_quay_clearance_m"] == pytest.approx(-5.0, abs=1e-9)
    assert m["contact"] is True


def _straight(name, x0, course_deg, speed, n=201, length=100.0, beam=20.0) -> ShipTrack:
    t = np.arange(float(n))
    c = math.radians(course_deg)
    return ShipTrack(name, t, x0 + speed * t * math.cos(c), speed * t * math.sin(c),
                     np.full(n, c), np.full(n, speed), np.full(n, c), length, beam)


def test_collision_before_the_own_ship_diverged_is_a_collision():
    """Own ship north at 5 m/s from x = 0, target south at 5 m/s from x = 1000 m on
    the same line: the reference points meet at t = 100 s (distance 0, outlines
    overlap). The own ship's last row is NaN (diverged at t = 200 s). A second target
    whose track is all NaN (listed first) has no distance (NaN), and the overall minimum
    is the first target's 0 m."""
    own = _straight("own", 0.0, 0.0, 5.0)
    for arr in (own.x, own.y, own.psi, own.sog, own.cog):
        arr[-1] = np.nan
    tgt = _straight("b", 1000.0, 180.0, 5.0)
    ghost = _straight("g", 5000.0, 180.0, 5.0)
    for arr in (ghost.x, ghost.y):
        arr[:] = np.nan
    m = encounter_metrics(own, [ghost, tgt])
    assert m["min_distance_m.b"] == pytest.approx(0.0, abs=1e-9)
    assert m["collision.b"] is True and m["min_outline_distance_m.b"] == 0.0
    assert math.isnan(m["min_distance_m.g"]) and m["collision.g"] is False
    assert m["min_distance_m"] == pytest.approx(0.0, abs=1e-9)
    assert m["collision"] is True
