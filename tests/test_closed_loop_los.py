"""Closed-loop regressions of the path-following scenarios (fixed seeds).

Bounds come from the design requirement, not from a recorded run:

- deviation of the true track from the waypoint polyline as given, over the
  whole path (turns and corner cutting included), RMS <= 0.1 L (KVLCC2
  L = 320 m: 32 m);
- cross-track RMS over the steady legs <= 0.05 L (16 m), maximum <= 3 x that;
- SOG error <= 2 % of the service speed: the accuracy of a speed log, IMO
  MSC.96(72) (2 % of speed or 0.2 kn, whichever is greater);
- COG error: a steady course error eps moves the LOS equilibrium to
  y_e = Delta tan(eps) (chi_d = pi_p - atan(y_e/Delta)), so keeping y_e
  within 0.05 L with the lookahead Delta needs eps <= atan(0.05 L / Delta);
- rudder rate RMS <= half the SOLAS steering-gear rate (2.32 deg/s): the gear
  is not driven at its rate limit by sensor noise;
- every waypoint reached within the scenario duration;
- rudder at its limit <= 10 % of the run, asserted at the target on seed 1 and on
  the held-out seeds 101 and 102 (no parameter of the scenario was chosen on seeds
  >= 100).

The fillet of ``kvlcc2-los-gnss-ekf`` is derived wholly from the plant's turning test
at 0.65 of the rudder limit with the commanded rate of turn built up over the run of the
test's COURSE curvature (``fillet_rudder_fraction = 0.65``, ``fillet_ramp = "course"``;
``maneuver_turn``; the fraction chosen on seeds 1-4 and 21-30, the design frozen before
the held-out seeds 501-510 were run). Its held-out distribution, and those of the
fillets it was compared with (the tuned fillet it replaced, the turning-test fillet with
the yaw-rate ramp, the one from the course autopilot's own model, the plain
``turn_rudder = 20`` construction), each on the seeds it was judged on, are written by
``benchmarks/claims.py`` (studies ``los`` and ``los_tried``) to ``docs/claims.json``
and ``docs/claims.md``. The tests below pin the scenario at its targets on fixed seeds
and the alternatives at the level the study shows for them.
"""

from __future__ import annotations

import math

import pytest

from workbench.sim.engine import run
from workbench.sim.result_cache import cached_run
from workbench.sim.scenario import load_scenario

KVLCC2_L = 320.0


@pytest.fixture(scope="module")
def kvlcc2_seed1():
    # through the session's result cache: the notebook los_path_following runs it too
    return cached_run("kvlcc2-los-gnss-ekf", seed=1)


def _check_kvlcc2(res) -> None:
    sc = load_scenario("kvlcc2-los-gnss-ekf")
    m = res.metrics
    lookahead = float(sc.data["controller"]["lookahead"])
    assert res.status == "ok", res.message
    assert m["path_finished"] is True
    assert m["path_deviation_rms_m"] <= 0.1 * KVLCC2_L
    assert m["cross_track_steady_rms_m"] <= 0.05 * KVLCC2_L
    assert m["cross_track_steady_max_m"] <= 3 * 0.05 * KVLCC2_L
    assert m["steady_fraction"] > 0.3  # the steady parts are a real share of the run
    assert m["sog_rms_error_mps"] <= 0.02 * 7.97
    assert m["cog_rms_error_deg"] <= math.degrees(math.atan(0.05 * KVLCC2_L / lookahead))
    assert m["rudder_rate_rms_deg_s"] <= 0.5 * 2.32
    assert m["rudder_saturated_fraction"] <= 0.10


def test_kvlcc2_los_gnss_ekf_meets_the_cross_track_target(kvlcc2_seed1) -> None:
    """KVLCC2 full scale, wind, 2 m GNSS, heading noise, 0.5 s dead time (seed 1)."""
    _check_kvlcc2(kvlcc2_seed1)


def test_kvlcc2_metrics_keys_are_the_contract(kvlcc2_seed1) -> None:
    keys = {"path_deviation_rms_m", "path_deviation_max_m", "rudder_saturated_fraction",
            "cross_track_rms_m", "cross_track_max_m", "cross_track_steady_rms_m",
            "cross_track_steady_max_m", "sog_rms_error_mps", "cog_rms_error_deg",
            "rudder_rate_rms_deg_s"}
    assert keys <= set(kvlcc2_seed1.metrics)


@pytest.mark.parametrize("seed", [101, 102])
def test_kvlcc2_los_gnss_ekf_other_seeds(seed) -> None:
    """The same bounds, each at its target, on held-out noise and gust realisations (seeds
    that chose nothing): the fillet from the turning test with the course-curvature ramp
    (scored on seeds 501-510: benchmarks/claims.py, study ``los``)."""
    _check_kvlcc2(cached_run("kvlcc2-los-gnss-ekf", seed=seed))


def test_mariner_fossen2022_case_follows_all_legs() -> None:
    """Fossen (2022) case on the Mariner (L = 160.93 m, U = 7.72 m/s): all five legs
    completed in 2900 s (20.4 km of path), steady cross-track RMS within 0.25 L
    (|y_e| << Delta = 500 m: the LOS equilibrium is reached on each leg), SOG within
    2 % of U (MSC.96(72)), rudder within the 40 deg limit."""
    res = run("mariner-los-fossen2022", seed=1)
    m = res.metrics
    assert res.status == "ok", res.message
    assert m["path_finished"] is True
    assert m["cross_track_steady_rms_m"] <= 0.25 * 160.93
    assert m["sog_rms_error_mps"] <= 0.02 * 7.7175
    assert m["max_abs_rudder_deg"] <= 40.0 + 1e-9


def test_kvlcc2_fillet_derived_from_the_autopilot_model() -> None:
    """The fillet derived from the course autopilot's own model (``turn_design_rudder`` =
    2/3 of the 35 deg limit; ``workbench.sim.factories.controllers.design_turn``) instead
    of the scenario's turning-test one, seed 1. Saturation at the target (<= 10 %). The
    deviation target (0.1 L) is NOT reached by this design and is pinned at its honest level, 0.2 L: the
    linear model's steady radius at that rudder (1068 m) is a fillet whose own path lies
    more than 0.1 L RMS from the waypoint polyline (asserted below, geometry only), so no
    tracking reaches 0.1 L on it."""
    import copy

    import numpy as np

    from controllers.los import FilletWaypointManager
    from workbench.sim.metrics.path import polyline_distance

    sc = copy.deepcopy(load_scenario("kvlcc2-los-gnss-ekf"))
    for k in ("turn_radius", "wheel_over_lead", "turn_rate_ramp", "min_turn_radius",
              "fillet_rudder_fraction", "fillet_ramp"):
        sc.data["controller"].pop(k, None)
    sc = sc.with_overrides({"controller.turn_design_rudder": 35.0 * 2 / 3})
    res = run(sc, seed=1)
    m = res.metrics
    assert res.status == "ok", res.message
    assert m["path_finished"] is True
    assert m["rudder_saturated_fraction"] <= 0.10
    assert m["path_deviation_rms_m"] <= 0.2 * KVLCC2_L
    wp = np.asarray(sc.data["reference"]["waypoints"], dtype=float)
    R = float(np.max(res.log.series("diag.turn_radius")))
    path = FilletWaypointManager(wp, 800.0, R).path_polyline(math.radians(0.1))
    seg = np.hypot(*np.diff(path, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    grid = np.linspace(0.0, s[-1], 20001)
    d = polyline_distance(np.interp(grid, s, path[:, 0]), np.interp(grid, s, path[:, 1]), wp)
    assert float(np.sqrt(np.mean(d**2))) > 0.1 * KVLCC2_L


def test_kvlcc2_fillet_derived_from_the_turning_test() -> None:
    """The whole fillet derived from the plant's own turning test
    (``fillet_rudder_fraction = 0.625``: ``workbench.sim.factories.controllers.maneuver_turn``,
    with the drift lead) with the ramp of the test's yaw rate (``fillet_ramp = "yaw"``,
    the default) instead of the scenario's, on the held-out seed 301 (the first of
    the seeds 301-310 it is scored on; its one constant was chosen on seeds 1-4). The
    deviation and steady cross-track targets are asserted at the target (0.1 L, 0.05 L).
    The saturation target (10 %) is NOT met on this seed (10.16 %) and is pinned at its
    honest level, 10.5 %."""
    import copy

    sc = copy.deepcopy(load_scenario("kvlcc2-los-gnss-ekf"))
    for k in ("turn_radius", "wheel_over_lead", "turn_rate_ramp", "min_turn_radius",
              "fillet_rudder_fraction", "fillet_ramp"):
        sc.data["controller"].pop(k, None)
    sc = sc.with_overrides({"controller.fillet_rudder_fraction": 0.625})
    res = run(sc, seed=301)
    m = res.metrics
    assert res.status == "ok", res.message
    assert m["path_finished"] is True
    assert m["path_deviation_rms_m"] <= 0.1 * KVLCC2_L
    assert m["cross_track_steady_rms_m"] <= 0.05 * KVLCC2_L
    assert m["rudder_saturated_fraction"] <= 0.105

