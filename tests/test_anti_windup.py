"""Anti-windup of the heading PID on a 40 deg heading step (controllers.pid.integrator_step).

Target: after a 40 deg set-point step the true heading settles within 1 deg of the
set-point in at most 3 T, T the Nomoto time constant the PID was designed on
(the controller's own ``gains.T``). The scenarios are the built-in heading loops
with the wind off and the compass bias 0 (a bias moves the true heading's final
value by the bias, which is not the controller's doing); sensor noise, the 0.5 s
rudder dead time and the SOLAS rudder rate stay. Before the anti-windup the
KVLCC2 step had not settled within 1 deg 960 s after the step. Ships: every ship
with a built-in heading-PID scenario (``workbench scenarios``): cargo-nomoto2,
kvlcc2, container. A step within the band (no saturation) never holds the
integrator, so those runs are the linear loop's, bit for bit.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from controllers.pid import PIDGains, integrator_step
from workbench.design.maneuvers import bang_bang_heading_change
from workbench.sim import engine
from workbench.sim.scenario import load_scenario

STEP_AT = 50.0


def settle_time(t: np.ndarray, psi: np.ndarray, target: float, tol: float) -> float:
    """Time after the step of the last sample outside ``target +- tol`` (rad), s."""
    out = np.flatnonzero(np.abs(psi - target) > tol)
    return float(t[out[-1]] - STEP_AT) if out.size else 0.0


def step_run(name: str, step_deg: float, duration: float,
             band_deg: float | None = None) -> tuple[float, float]:
    """Settling time (s) of a ``step_deg`` step and the design T (s) of the loop's PID."""
    ts, T, _ = step_result(name, step_deg, duration, band_deg)
    return ts, T


def step_result(name: str, step_deg: float, duration: float,
                band_deg: float | None = None) -> tuple[float, float, Any]:
    """:func:`step_run` and the run's result (its metrics and log)."""
    over = {"reference.heading": [[0.0, 0.0], [STEP_AT, step_deg]],
            "scenario.duration": duration, "sensors.heading.bias": 0.0}
    if name.startswith("kvlcc2"):
        over["environment.wind.speed"] = 0.0
    if band_deg is not None:
        over["controller.integral_band"] = band_deg
    sc = load_scenario(name).with_overrides(over)
    cl = engine.build(sc, seed=1)
    T = cl.controller.gains.T
    res = engine.execute(cl)
    assert res.status == "ok"
    ts = settle_time(res.log.time, res.log.state("psi"), math.radians(step_deg),
                     math.radians(1.0))
    return ts, T, res


def test_integrator_step_clamps_and_tracks() -> None:
    """Invariants of the two mechanisms: clamped while saturated outward, tracking towards u_sat."""
    g = PIDGains.given(2.0, 30.0, 0.02)
    # clamping (Tt = inf): saturated high and e pushes u further up (e < 0) -> frozen
    assert integrator_step(1.0, -0.1, 0.8, 0.6, g.Ki, math.inf, math.inf, 0.1) == 1.0
    # back-calculation: u - u_sat decays with time constant Tt (here e = 0)
    z, Tt = 0.0, 40.0
    u_pd = 0.8
    for _ in range(4000):
        u = u_pd - g.Ki * z
        z = integrator_step(z, 0.0, u, min(u, 0.6), g.Ki, math.inf, Tt, 0.01)
    assert u_pd - g.Ki * z == pytest.approx(0.6 + 0.2 * math.exp(-1.0), rel=1e-3)


@pytest.mark.parametrize("step_deg", [40.0, -40.0])
def test_kvlcc2_40deg_step_settles_within_3T(step_deg: float) -> None:
    """KVLCC2 (standard MMG), heading-pid designed on T = 108 s: settles within 1 deg in <= 3 T.

    Seed 1: 209 s (+40 deg) and 322 s (-40 deg) against 3 T = 323 s; the -40 deg step's
    1.4 deg overshoot is the PD loop's own on this ship (the integrator is held through
    the step), its margin 1 s.
    """
    ts, T = step_run("kvlcc2-heading-autopilot", step_deg, STEP_AT + 400.0)
    assert T > 0
    assert ts <= 3.0 * T, f"settled {ts:.0f} s after the step, target 3 T = {3 * T:.0f} s"


@pytest.mark.parametrize("step_deg", [40.0, -40.0])
def test_cargo_40deg_step_settles_within_3T(step_deg: float) -> None:
    """cargo-nomoto2 (heading-pid designed on T = 35 s), default band: settles in <= 3 T.

    The hold of :func:`controllers.pid.integrator_hold` keeps the integrator through the
    step (92 s on seed 1 against 3 T = 105 s). Without it the integrator integrated the
    last 34 deg of the step (the band ``limit / Kp``), which on this type-2 loop came back
    as a 5.5 deg overshoot paid back at the integral pole: 376 s.
    """
    ts, T = step_run("cargo-nomoto2-heading", step_deg, STEP_AT + 200.0)
    assert T > 0
    assert ts <= 3.0 * T, f"settled {ts:.0f} s after the step, target 3 T = {3 * T:.0f} s"


#: 2.5 % (1 deg of a 40 deg step) band of the critically damped third-order reference:
#: ``(1 + x + x^2 / 2) exp(-x) = 0.025``
X_REF3 = 7.224687667723961


def test_container_design_bandwidth_is_the_rudder_limited_turn() -> None:
    """The container autopilot's design (scenario comments): K, T are the ship's Nomoto fit
    at 0.05 rad/s and wn = 7.225 / t_bb, t_bb the bang-bang 40 deg turn at the 15 deg
    rudder limit computed on the plant itself (83.1 s; heel 7.5 deg). The same turn is the
    bound of any autopilot with that rudder: it is below 3 T = 102 s, so the target is
    physically reachable, with 19 s to spare.
    """
    from plants.registry import load_ship
    from workbench.design.nomoto import nomoto_source

    sec = load_scenario("container-heading-roll").data["controller"]
    plant = load_ship("container")
    K, T, _ = nomoto_source(plant)(0.05)
    assert (sec["K"], sec["T"]) == (pytest.approx(K, rel=1e-3), pytest.approx(T, rel=1e-3))
    t_bb, heel = bang_bang_heading_change(plant, math.radians(40.0), math.radians(sec["limit"]))
    assert t_bb == pytest.approx(83.1, abs=0.2)
    assert heel < 10.0  # the turn itself keeps the IS Code heel limit
    assert t_bb < 3.0 * sec["T"]
    assert sec["wn"] == pytest.approx(X_REF3 / t_bb, rel=2e-3)


def test_container_40deg_step_settles_within_3T() -> None:
    """container (heading-autopilot, T = 34.05 s, rudder limited to 15 deg for the heel):
    the 40 deg step settles within 1 deg in <= 3 T = 102 s with the heel under 10 deg.

    With the earlier wn = 0.05 rad/s (3 T below the linear design's own 5.57 / wn = 111 s
    and the reference model's 7.225 / wn = 144 s) it took 133 s. With wn = 0.0869 rad/s
    (:func:`test_container_design_bandwidth_is_the_rudder_limited_turn`): 95 s on seed 1,
    heel 7.7 deg; 95-98 s on the scored seeds 101-110 (docs/claims.md), 96-99 s on seeds
    111-120; the bang-bang turn's 83 s is the floor.
    """
    ts, T, res = step_result("container-heading-roll", 40.0, STEP_AT + 250.0)
    assert T == pytest.approx(34.05)
    assert ts <= 3.0 * T, f"settled {ts:.0f} s after the step, target 3 T = {3 * T:.0f} s"
    # the scenario's heel limit (IMO IS Code, [metrics] roll_limit = 10 deg) is kept
    assert res.metrics["roll_max_deg"] + res.metrics["roll_margin_deg"] == pytest.approx(10.0)
    assert res.metrics["roll_margin_deg"] > 0.0


def test_bang_bang_heading_change_refuses_bad_input_naming_it() -> None:
    """Every input is checked where it enters: a non-positive change or rudder, a string,
    and a run too short for the yaw rate to come back are InputErrors naming the
    argument."""
    from plants.errors import InputError
    from plants.registry import load_ship

    plant = load_ship("container")
    for kw, name in (({"change": -0.1}, "change"), ({"rudder": 0.0}, "rudder"),
                     ({"h": "0.05"}, "h"), ({"duration": 5.0}, "duration")):
        args = {"change": math.radians(40.0), "rudder": math.radians(15.0), **kw}
        with pytest.raises(InputError, match=name):
            bang_bang_heading_change(plant, **args)
