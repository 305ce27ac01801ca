"""Functional-requirements checker: the seed paper's Section 6 lists as executable checks.

Sawada et al. (seed paper, Section 6.2) propose functional requirements for a
simulator used to develop feedback controllers: 11 items for collision
avoidance by heading control and 14 for berthing; Section 6.1 quotes IEC
62065's requirements for track-control test models. Each item here carries the
paper's wording and a check that runs the plant (free decay, speed and rpm
sweeps, turning at several rudder angles and speeds, thruster steps at several
forward speeds, propeller reversal, wind drift, actuator delay and rate limits,
automatic step choice, real-time factor, random-input sweeps) and returns a
verdict ``pass``, ``fail`` or ``n/a`` with its evidence (numbers).

The verdicts discriminate on purpose: a response model has no sway, no
propeller and no thrusters, so berthing items that need them fail; a standard
MMG made for service speed is tested at low speed and at rest, where it shows
where it stops being valid.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plants.core import Plant
from plants.errors import InputError, WorkbenchError
from workbench.design.maneuvers import crash_stop, turning_circle
from workbench.sim.integrate import Stepper, auto_step, simulate

__all__ = ["Item", "ITEMS", "TASKS", "check_requirements", "Context", "report_markdown",
           "comparison_table", "SIMULATOR_CHECKS"]

Array = NDArray[np.float64]

TASKS = ("collision-avoidance", "berthing", "iec62065")


@dataclass
class Context:
    """What the checks of one plant share: the plant, its service point and caches.

    Parameters
    ----------
    plant : Plant
    task : str
        The task the checks are run for (settings differ: berthing tests at rest).
    """

    plant: Plant
    task: str
    cache: dict[str, Any] = field(default_factory=dict)

    @property
    def U0(self) -> float:
        """Service speed, m/s."""
        return self.plant.service_speed

    def straight(self, speed: float | None = None) -> tuple[Array, Array]:
        """Trimmed straight run (cached)."""
        U = self.U0 if speed is None else speed
        key = ("straight", round(U, 12))
        if key not in self.cache:
            self.cache[key] = self.plant.straight_run(U)
        x, u = self.cache[key]
        return x.copy(), u.copy()

    def h(self) -> float:
        """Automatic step at the service point, s."""
        if "h" not in self.cache:
            self.cache["h"] = auto_step(self.plant)[0]
        return self.cache["h"]


Verdict = tuple[str, dict[str, Any]]


@dataclass(frozen=True)
class Item:
    """One functional requirement.

    Attributes
    ----------
    id : str
        ``CA-1`` .. ``CA-11``, ``B-1`` .. ``B-14``, ``IEC-1a`` .. ``IEC-4``.
    text : str
        The paper's wording.
    check : callable
        ``check(ctx) -> (verdict, evidence)``.
    scope : str
        ``"model"``: a property of the ship model and its data; ``"simulator"``: a
        property of the simulator running it (step choice, computing time), checked
        on this ship but not a verdict on the model.
    """

    id: str
    text: str
    check: Callable[[Context], Verdict]
    scope: str = "model"


# ----------------------------------------------------------------- helpers
def _has_states(plant: Plant, *names: str) -> list[str]:
    return [n for n in names if n not in plant.state_names]


def _thruster_inputs(plant: Plant) -> list[str]:
    return [n for n in plant.input_names if n not in ("delta", "n")]


def _run(plant: Plant, x0: Array, u: Array, T: float, h: float, w: Array | None = None):
    """Constant-input run that stops at the first non-finite state."""
    return simulate(plant, x0, u, T, h, w=w, stop=lambda k, t, x: not np.all(np.isfinite(x)))


def _missing(what: str, names: list[str]) -> Verdict:
    return "fail", {"reason": f"the model has no {what} ({', '.join(names)})"}


# ------------------------------------------------------------------ checks
def check_resistance(ctx: Context) -> Verdict:
    """Damping in surge, sway and yaw: d(u')/du, d(v')/dv, d(r')/dr < 0 at U0 and U0/2."""
    p = ctx.plant
    miss = _has_states(p, "u", "v", "r")
    if miss:
        return _missing("velocity states", miss)
    ev: dict[str, Any] = {}
    ok = True
    for frac in (1.0, 0.5):
        try:
            x0, u0 = ctx.straight(frac * ctx.U0)
        except WorkbenchError as exc:
            return "fail", {"reason": f"no straight run at {frac:.2g} U0: {exc}"}
        A, _, _ = p.jacobians(x0, u0)
        for n in ("u", "v", "r"):
            i = p.state_index(n)
            ev[f"d{n}dot_d{n}_at_{frac:g}U0"] = float(A[i, i])
            ok &= bool(A[i, i] < 0)
    return ("pass" if ok else "fail"), ev


def _sway_yaw_eigs(plant: Plant, x0: Array, u0: Array) -> Array:
    A, _, _ = plant.jacobians(x0, u0)
    keep = [i for i, n in enumerate(plant.state_names) if n not in ("x", "y", "psi")]
    return np.linalg.eigvals(A[np.ix_(keep, keep)])


def check_stability_varies(ctx: Context) -> Verdict:
    """Course stability computed at 0.5, 0.75 and 1.0 U0; the dynamics must depend on speed."""
    p = ctx.plant
    rows = []
    eig_sets = []
    for frac in (0.5, 0.75, 1.0):
        try:
            x0, u0 = ctx.straight(frac * ctx.U0)
        except WorkbenchError as exc:
            return "fail", {"reason": f"model valid at one speed only: {exc}"}
        lam = _sway_yaw_eigs(p, x0, u0)
        eig_sets.append(lam)
        re = float(np.max(lam.real))
        # also non-dimensional (per L/U) for comparison across scales
        rows.append({"speed_mps": frac * ctx.U0, "max_real_part_1_s": re,
                     "max_real_part_nondim": re * p.length / (frac * ctx.U0),
                     "course_stable": bool(re < 0)})
    # the (dimensional) eigenvalues must change with speed by more than 1 %
    spectra = [np.sort_complex(e) for e in eig_sets]
    ref = max(float(np.linalg.norm(spectra[-1])), 1e-12)
    varies = any(float(np.linalg.norm(e - spectra[-1])) > 0.01 * ref for e in spectra[:-1])
    return ("pass" if varies else "fail"), {"speeds": rows, "depends_on_speed": varies}


def check_improbable_motion(ctx: Context) -> Verdict:
    """Seeded random-input sweeps within the actuator limits: finite, bounded motion."""
    p = ctx.plant
    rng = np.random.default_rng(62065)
    x0, u0 = ctx.straight()
    lo, hi = p.input_bounds()
    h = ctx.h()
    tl = p.time_scale()
    n_seg, seg = 8, 2.0 * tl
    maxima = {"speed_over_U0": 0.0, "abs_r_L_over_U0": 0.0}
    for run in range(4):
        x = x0.copy()
        for _ in range(n_seg):
            u = u0.copy()
            for i, name in enumerate(p.input_names):
                if name == "delta":
                    u[i] = rng.uniform(-p.rudder_limit, p.rudder_limit)
                elif name == "n":
                    low = -abs(u0[i]) if ctx.task == "berthing" else 0.3 * u0[i]
                    u[i] = rng.uniform(low, 1.2 * u0[i])
                else:
                    a = hi[i] if np.isfinite(hi[i]) else 1.0
                    u[i] = rng.uniform(-a, a) if ctx.task == "berthing" else 0.0
            tr = _run(p, x, u, seg, h)
            X = tr.x
            if not np.all(np.isfinite(X)):
                return "fail", {"reason": f"non-finite state in random sweep {run}", **maxima}
            idx = p.nav_indices()
            if "u" in idx:
                spd = np.hypot(X[:, idx["u"]], X[:, idx["v"]] if "v" in idx else 0.0)
                maxima["speed_over_U0"] = max(maxima["speed_over_U0"], float(spd.max() / ctx.U0))
            maxima["abs_r_L_over_U0"] = max(
                maxima["abs_r_L_over_U0"],
                float(np.abs(X[:, idx["r"]]).max() * p.length / ctx.U0))
            x = X[-1]
    ok = maxima["speed_over_U0"] <= 2.0 and maxima["abs_r_L_over_U0"] <= 4.0
    return ("pass" if ok else "fail"), {**maxima, "bounds": "speed <= 2 U0, |r| L/U0 <= 4",
                                        "runs": 4, "segments": n_seg}


def check_turning_by_rudder(ctx: Context) -> Verdict:
    """Turning at 10, 20 and hard-over rudder: yaw rate grows with rudder and follows its sign."""
    p = ctx.plant
    if not p.has_rudder:
        return _missing("rudder input", ["delta"])
    angles = [math.radians(10), math.radians(20), min(math.radians(35), p.rudder_limit)]
    rates = []
    for a in angles:
        res = turning_circle(p, a, max_heading_change=2 * math.pi)
        rates.append(res.metrics["steady_yaw_rate_deg_s"])
    port = turning_circle(p, -angles[1], max_heading_change=2 * math.pi)
    r_port = port.metrics["steady_yaw_rate_deg_s"]
    ok = all(b > a for a, b in zip(rates, rates[1:], strict=False)) and rates[0] > 0 and r_port < 0
    return ("pass" if ok else "fail"), {
        "rudder_deg": [math.degrees(a) for a in angles], "steady_yaw_rate_deg_s": rates,
        "port_20deg_yaw_rate_deg_s": r_port}


def _steady_speed(ctx: Context, n: float, x0: Array, u0: Array) -> float:
    p = ctx.plant
    u = u0.copy()
    u[p.input_index("n")] = n
    tr = _run(p, x0, u, 40.0 * p.time_scale(), ctx.h())
    return float(tr.state("u")[-1])


def check_speed_with_rpm(ctx: Context) -> Verdict:
    """Steady speed after rpm steps to 0.5, 0.75, 1.0, 1.2 n0: increasing with rpm."""
    p = ctx.plant
    if "n" not in p.input_names or "u" not in p.state_names:
        return _missing("propeller input and surge state", ["n", "u"])
    x0, u0 = ctx.straight()
    n0 = float(u0[p.input_index("n")])
    fr = [0.5, 0.75, 1.0, 1.2]
    speeds = [_steady_speed(ctx, f * n0, x0, u0) for f in fr]
    ok = all(np.isfinite(speeds)) and all(b > a for a, b in zip(speeds, speeds[1:], strict=False))
    return ("pass" if ok else "fail"), {"rpm_rps": [f * n0 for f in fr], "steady_u_mps": speeds}


def check_steering_varies(ctx: Context) -> Verdict:
    """20 deg turning from 0.6 U0 and U0: the steady yaw rate changes with speed and rpm."""
    p = ctx.plant
    if "n" not in p.input_names:
        return _missing("propeller input (the response cannot vary with rpm)", ["n"])
    try:
        slow = turning_circle(p, math.radians(20), speed=0.6 * ctx.U0,
                              max_heading_change=2 * math.pi)
    except WorkbenchError as exc:
        return "fail", {"reason": f"no turning at 0.6 U0: {exc}"}
    fast = turning_circle(p, math.radians(20), max_heading_change=2 * math.pi)
    r1, r2 = slow.metrics["steady_yaw_rate_deg_s"], fast.metrics["steady_yaw_rate_deg_s"]
    n1 = slow.trajectory.input("n")[0]
    n2 = fast.trajectory.input("n")[0]
    ok = abs(r2 - r1) > 0.05 * abs(r2)
    return ("pass" if ok else "fail"), {"speeds_mps": [0.6 * ctx.U0, ctx.U0],
                                        "rpm_rps": [n1, n2], "steady_yaw_rate_deg_s": [r1, r2]}


def check_wind_drift(ctx: Context) -> Verdict:
    """Beam wind from starboard (2.5 U0, at least 1 m/s): the ship drifts to port or turns."""
    p = ctx.plant
    if "wind_speed" not in p.disturbance_names:
        return _missing("wind disturbance channel", ["wind_speed", "wind_dir"])
    speed = 0.25 * ctx.U0 if ctx.task == "berthing" else ctx.U0
    x0, u0 = ctx.straight(speed)
    psi0 = x0[p.state_index("psi")]
    Vw = max(2.5 * ctx.U0, 1.0)
    w = p.disturbance_vector(wind_speed=Vw, wind_dir=psi0 + math.pi / 2)
    T = 10.0 * p.time_scale()
    calm = _run(p, x0, u0, T, ctx.h())
    windy = _run(p, x0, u0, T, ctx.h(), w=w)
    c, s = math.cos(psi0), math.sin(psi0)

    def lateral(tr):
        return -s * (tr.state("x")[-1] - x0[0]) + c * (tr.state("y")[-1] - x0[1])

    dy = (lateral(windy) - lateral(calm)) / p.length
    dpsi = math.degrees(windy.state("psi")[-1] - calm.state("psi")[-1])
    ok = dy < -0.01 or abs(dpsi) > 2.0
    return ("pass" if ok else "fail"), {
        "wind_speed_mps": Vw, "wind_from": "starboard beam", "leeward_drift_L": -dy,
        "heading_change_vs_calm_deg": dpsi, "duration_s": T}


def _ship_actuators(p: Plant, tables: dict[str, Any], tick: float):
    """The workbench's actuator model of ``p`` built from the ship's own figures."""
    from workbench.sim.actuators import build_actuators

    return build_actuators(p, tables, tick, np.zeros(p.nu))


def _main_actuator(p: Plant) -> tuple[str, str]:
    """(input, kind): the rudder when there is one, else the first thruster/propeller."""
    if p.has_rudder:
        return "delta", "steering"
    th = [n for n in p.input_names if n != "n"]
    return (th[0] if th else p.input_names[0]), "thruster"


def _tick_for(d: float, fallback: float) -> float:
    """A tick that divides the dead time ``d`` exactly (20 ticks), else ``fallback``."""
    return d / 20.0 if d > 0 else fallback


def check_delay(ctx: Context) -> Verdict:
    """The ship's actuator dead time (from its data) is applied: a step moves after exactly d s.

    The dead time is the ship's figure (``steering_dead_time_s``, or
    ``thruster_dead_time_s`` without a rudder, in the file's ``[actuators]`` table);
    a ship whose data give none fails with that reason.
    """
    from workbench.design.ship_actuators import missing_reason, ship_actuator_data

    p = ctx.plant
    name, kind = _main_actuator(p)
    key = f"{kind}_dead_time_s"
    data = ship_actuator_data(p)
    if key not in data:
        return "fail", {"reason": missing_reason(p, key), "actuator": name}
    d = data[key]["value"]
    tick = _tick_for(d, ctx.h())
    table = {"rudder": {"dead_time": d}} if kind == "steering" else {
        "thrusters": {"inputs": [name], "dead_time": d}}
    act = _ship_actuators(p, table, tick)
    i = p.input_index(name)
    lo, hi = p.input_bounds()
    step = float(hi[i]) if np.isfinite(hi[i]) else 1.0
    cmd = np.zeros((60, p.nu))
    cmd[:, i] = step
    out = act.respond(cmd)[:, i]
    moving = np.nonzero(np.abs(out) > 0)[0]
    first = int(moving[0]) if moving.size else None
    ok = first is not None and abs(first * tick - d) <= 1e-9 * max(1.0, d)
    return ("pass" if ok else "fail"), {"actuator": name, "dead_time_s": d,
                                        "source": data[key]["source"],
                                        "first_motion_s": None if first is None else first * tick,
                                        "tick_s": tick}


def check_limits(ctx: Context) -> Verdict:
    """The ship's actuator limit and rate (from its data) bound the actual actuator.

    Rudder: ``delta_max`` and ``delta_rate`` with their sources; without a rudder the
    first thruster's input bound and its ``thruster_rate`` or ``thruster_lag_s``.
    Commanding twice the limit, the actuator built from these figures never exceeds
    the limit and moves at no more than the rate (or, with a lag, reaches 1 - 1/e of a
    step after one time constant). Missing figures fail with that reason.
    """
    from workbench.design.ship_actuators import missing_reason, ship_actuator_data

    p = ctx.plant
    name, kind = _main_actuator(p)
    data = ship_actuator_data(p)
    h = ctx.h()
    i = p.input_index(name)
    if kind == "steering":
        need = [k for k in ("rudder_limit_rad", "rudder_rate_rad_s") if k not in data]
        if need:
            return "fail", {"reason": missing_reason(p, *need)}
        limit, rate_lim = data["rudder_limit_rad"]["value"], data["rudder_rate_rad_s"]["value"]
        act = _ship_actuators(p, {}, h)
        n = int(3 * limit / rate_lim / h) + 5
        cmd = np.zeros((n, p.nu))
        cmd[:, i] = np.where(np.arange(n) < n // 2, 2 * limit, -2 * limit)
        out = act.respond(cmd)[:, i]
        rate = float(np.max(np.abs(np.diff(out))) / h)
        ok = (np.max(np.abs(out)) <= limit + 1e-12 and rate <= rate_lim * (1 + 1e-9)
              and abs(np.max(np.abs(out)) - limit) <= 1e-9 * limit)
        return ("pass" if ok else "fail"), {
            "limit_deg": math.degrees(limit), "max_angle_deg": math.degrees(np.abs(out).max()),
            "rate_limit_deg_s": math.degrees(rate_lim), "max_rate_deg_s": math.degrees(rate),
            "sources": [data["rudder_limit_rad"]["source"], data["rudder_rate_rad_s"]["source"]]}
    lo, hi = p.input_bounds()
    if not np.isfinite(hi[i]):
        return "fail", {"reason": f"the ship's data give no limit of {name}"}
    limit = float(hi[i])  # commanded beyond the upper bound
    if "thruster_rate" in data:
        rate_lim = data["thruster_rate"]["value"]
        act = _ship_actuators(p, {"thrusters": {"inputs": [name], "rate": rate_lim}}, h)
        n = int(3 * limit / rate_lim / h) + 5
        cmd = np.zeros((n, p.nu))
        cmd[:, i] = np.where(np.arange(n) < n // 2, 2 * limit, -2 * limit)
        out = act.respond(cmd)[:, i]
        rate = float(np.max(np.abs(np.diff(out))) / h)
        ok = np.max(np.abs(out)) <= limit * (1 + 1e-12) and rate <= rate_lim * (1 + 1e-9)
        return ("pass" if ok else "fail"), {"actuator": name, "limit": limit,
                                            "max_value": float(np.abs(out).max()),
                                            "rate_limit": rate_lim, "max_rate": rate,
                                            "source": data["thruster_rate"]["source"]}
    if "thruster_lag_s" in data:
        T = data["thruster_lag_s"]["value"]
        tick = T / 50.0
        act = _ship_actuators(p, {"thrusters": {"inputs": [name], "lag": T}}, tick)
        cmd = np.zeros((400, p.nu))
        cmd[:, i] = 2 * limit
        out = act.respond(cmd)[:, i]
        at_T = float(out[49])  # the value held over the 50th tick: one time constant in
        expect = limit * (1.0 - math.exp(-1.0))
        ok = (np.max(np.abs(out)) <= limit * (1 + 1e-12)
              and abs(at_T - expect) <= 0.02 * limit)
        return ("pass" if ok else "fail"), {"actuator": name, "limit": limit,
                                            "max_value": float(np.abs(out).max()), "lag_s": T,
                                            "value_after_lag": at_T, "expected": expect,
                                            "source": data["thruster_lag_s"]["source"]}
    return "fail", {"reason": missing_reason(p, "thruster_rate", "thruster_lag_s"),
                    "actuator": name}


def check_auto_step(ctx: Context) -> Verdict:
    """The automatic step resolves the ship's response: h and h/4 agree within 0.5 %.

    With a rudder: the tactical diameter of a 20 deg turn. Without one: the
    position change after 2 L/U of a step of the first bounded input to half its
    limit from rest (a thruster-driven response).
    """
    p = ctx.plant
    h, limits = auto_step(p)
    if p.has_rudder:
        a = turning_circle(p, math.radians(20), h=h, max_heading_change=math.pi * 1.5)
        b = turning_circle(p, math.radians(20), h=h / 4, max_heading_change=math.pi * 1.5)
        da, db = a.metrics["tactical_diameter_m"], b.metrics["tactical_diameter_m"]
        rel = abs(da - db) / abs(db)
        return ("pass" if rel < 5e-3 else "fail"), {"h_s": h, "limits_s": limits,
                                                    "response": "20 deg turn, tactical diameter",
                                                    "rel_diff": rel}
    lo, hi = p.input_bounds()
    bounded = [k for k in range(p.nu) if np.isfinite(hi[k]) and hi[k] > 0]
    if not bounded:
        return "fail", {"reason": "no bounded input to excite the response with"}
    u = np.zeros(p.nu)
    u[bounded[0]] = 0.5 * hi[bounded[0]]
    x0 = np.zeros(p.nx)
    T = 2.0 * p.time_scale()
    ends = []
    for step in (h, h / 4):
        tr = _run(p, x0, u, T, step)
        ends.append(np.array([tr.state("x")[-1], tr.state("y")[-1]]))
    dist = float(np.linalg.norm(ends[1]))
    if dist <= 0:
        return "fail", {"reason": f"input {p.input_names[bounded[0]]} moves nothing in 2 L/U"}
    rel = float(np.linalg.norm(ends[0] - ends[1])) / dist
    return ("pass" if rel < 5e-3 else "fail"), {
        "h_s": h, "limits_s": limits,
        "response": f"step of {p.input_names[bounded[0]]} to half its limit, position after 2 L/U",
        "rel_diff": rel}


def check_real_time(ctx: Context) -> Verdict:
    """Each step completes in real time: h / (wall time per step) >= 1 (measured)."""
    p = ctx.plant
    x0, u0 = ctx.straight()
    s = Stepper(p)
    w = np.zeros(p.nw)
    out = np.empty(p.nx)
    h = ctx.h()
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        s.step_into(x0, u0, w, h, out)
    wall = (time.perf_counter() - t0) / n
    rtf = h / wall
    return ("pass" if rtf >= 1.0 else "fail"), {"h_s": h, "wall_per_step_s": wall,
                                                "real_time_factor": rtf}


def check_origin_stable(ctx: Context) -> Verdict:
    """No inputs, no wind: from (u, v, r) = (0.2 U0, 0.1 U0, 0.1 U0/L) the velocities decay to 0.

    The normalised velocity norm must never grow (a Lyapunov-like check) and keep
    falling; a decay like 1/t, as quadratic damping gives, passes.
    """
    p = ctx.plant
    miss = _has_states(p, "u", "v", "r")
    if miss:
        return _missing("velocity states", miss)
    x0 = np.zeros(p.nx)
    u = np.zeros(p.nu)
    for n, val in (("u", 0.2 * ctx.U0), ("v", 0.1 * ctx.U0), ("r", 0.1 * ctx.U0 / p.length)):
        x0[p.state_index(n)] = val
    T = 100.0 * p.time_scale()
    tr = _run(p, x0, u, T, ctx.h())
    X = tr.x
    if not np.all(np.isfinite(X)) or len(tr.t) < round(T / ctx.h()) + 1:
        return "fail", {"reason": f"non-finite state at t = {tr.t[-1]:.4g} s (model singular at "
                                  "low speed)"}
    iv = [p.state_index(n) for n in ("u", "v", "r")]
    scale = np.array([ctx.U0, ctx.U0, ctx.U0 / p.length])
    norm = np.linalg.norm(X[:, iv] / scale, axis=1)
    half = norm[len(norm) // 2]
    # asymptotic, not necessarily exponential: quadratic damping decays like 1/t, so the
    # test is a norm that never grows (beyond round-off) and keeps falling: the second
    # half of the run still removes at least 20 % of what is left, and half is gone.
    grows = float(np.max(np.diff(norm))) if len(norm) > 1 else 0.0
    ok = grows <= 1e-9 * norm[0] and norm[-1] < 0.8 * half and norm[-1] < 0.5 * norm[0]
    return ("pass" if ok else "fail"), {
        "initial_norm": float(norm[0]), "half_time_norm": float(half),
        "final_norm": float(norm[-1]), "largest_increase": grows, "duration_s": T,
        "criterion": "normalised |(u, v, r)| never grows, halves, and still falls by 20 % "
                     "over the second half"}


def check_thruster_speed(ctx: Context) -> Verdict:
    """Bow-thruster step at 0, 0.25 and 0.5 U0: the yaw response falls with forward speed."""
    p = ctx.plant
    th = _thruster_inputs(p)
    if not th or "u" not in p.state_names:
        return _missing("side-thruster inputs", ["bow/stern thrusters"])
    lo, hi = p.input_bounds()
    i = p.input_index(th[0])
    T = 2.0 * p.time_scale()
    rows = []
    for frac in (0.0, 0.25, 0.5):
        if frac == 0.0:
            x0, u0 = np.zeros(p.nx), np.zeros(p.nu)
        else:
            x0, u0 = ctx.straight(frac * ctx.U0)
        base = _run(p, x0, u0, T, ctx.h())
        u = u0.copy()
        u[i] = hi[i] if np.isfinite(hi[i]) else 1.0
        tr = _run(p, x0, u, T, ctx.h())
        dr = float(tr.state("r")[-1] - base.state("r")[-1])
        rows.append({"speed_mps": frac * ctx.U0, "yaw_rate_change_deg_s": math.degrees(dr)})
    r0 = abs(rows[0]["yaw_rate_change_deg_s"])
    r2 = abs(rows[2]["yaw_rate_change_deg_s"])
    ok = r0 > 0 and r2 < 0.9 * r0
    return ("pass" if ok else "fail"), {"thruster": th[0], "step": float(u[i]), "rows": rows,
                                        "after_s": T}


def check_reversal_turn(ctx: Context) -> Verdict:
    """Crash astern, rudder amidships: a right-handed propeller swings the bow to starboard."""
    p = ctx.plant
    if "n" not in p.input_names or "u" not in p.state_names:
        return _missing("propeller input and surge state", ["n", "u"])
    try:
        res = crash_stop(p)
    except WorkbenchError as exc:
        return "fail", {"reason": str(exc)}
    psi = res.trajectory.state("psi")
    dpsi = math.degrees(psi[-1] - psi[0])
    hand = float(p.p.get("propeller_handedness", 1.0))
    ok = abs(dpsi) > 2.0 and np.sign(dpsi) == np.sign(hand)
    return ("pass" if ok else "fail"), {
        "heading_change_deg": dpsi, "expected_sign": "+ (starboard)" if hand > 0 else "- (port)",
        "propeller": "right-handed" if hand > 0 else "left-handed",
        "track_reach_L": res.metrics["track_reach_L"]}


def check_propulsion_response(ctx: Context) -> Verdict:
    """Propulsion responds to command at the ship's own rate, and the ship to the propulsion.

    The propeller's rate (``propeller_rate_rps_s``) or lag (``propeller_lag_s``) is
    the ship's figure from its ``[actuators]`` table (missing: fail). The actuator
    built from it follows a step from rest to the service rpm n0 in n0/rate (or
    reaches 1 - 1/e of it after one lag), and the plant driven by that actuator
    output gains speed from rest.
    """
    from workbench.design.ship_actuators import missing_reason, ship_actuator_data

    p = ctx.plant
    if "n" not in p.input_names or "u" not in p.state_names:
        return _missing("propeller input and surge state", ["n", "u"])
    data = ship_actuator_data(p)
    _, u0 = ctx.straight()
    i = p.input_index("n")
    n0 = float(u0[i])
    h = ctx.h()
    if "propeller_rate_rps_s" in data:
        rate = data["propeller_rate_rps_s"]["value"]
        if rate <= 0:
            return "fail", {"reason": "propeller_rate_rps_s = 0: the propeller never moves"}
        table, src = {"propeller": {"rate": rate}}, data["propeller_rate_rps_s"]["source"]
        expected = abs(n0) / rate
    elif "propeller_lag_s" in data:
        T = data["propeller_lag_s"]["value"]
        table, src = {"propeller": {"lag": T}}, data["propeller_lag_s"]["source"]
        expected = T * math.log(1.0 / 0.001)  # time to within 0.1 % of n0
    else:
        return "fail", {"reason": missing_reason(p, "propeller_rate_rps_s", "propeller_lag_s")}
    tick = min(h, expected / 50.0) if expected > 0 else h
    act = _ship_actuators(p, table, tick)
    n_ticks = int(1.5 * expected / tick) + 5
    cmd = np.zeros((n_ticks, p.nu))
    cmd[:, i] = n0
    out = act.respond(cmd)[:, i]
    hit = np.nonzero(np.abs(out) >= 0.999 * abs(n0))[0]
    reached = float((hit[0] + 1) * tick) if hit.size else math.nan
    ok_act = math.isfinite(reached) and abs(reached - expected) <= 0.05 * expected + 2 * tick
    x0 = np.zeros(p.nx)
    t_run = max(expected, 0.5 * p.time_scale())
    steps = int(t_run / tick)
    cmd = np.zeros((steps, p.nu))
    cmd[:, i] = n0
    n_act = act.respond(cmd)[:, i] if steps > 0 else np.zeros(0)

    def inputs(kk: int, t: float, x: Array) -> Array:
        uu = np.zeros(p.nu)
        uu[i] = n_act[min(kk, n_act.size - 1)] if n_act.size else 0.0
        return uu

    tr = simulate(p, x0, inputs, steps * tick, tick)
    u_end = float(tr.state("u")[-1])
    ok_ship = u_end > 0 if n0 > 0 else u_end < 0
    return ("pass" if ok_act and ok_ship else "fail"), {
        "n0_rps": n0, "time_to_n0_s": reached, "expected_s": expected, "source": src,
        "surge_speed_after_mps": u_end, "after_s": steps * tick}


def check_straight_resistance(ctx: Context) -> Verdict:
    """Straight-line resistance: with the propeller stopped at U0 the ship slows down."""
    p = ctx.plant
    if "u" not in p.state_names:
        return _missing("surge state", ["u"])
    x0, u0 = ctx.straight()
    u = u0.copy()
    if "n" in p.input_names:
        u[p.input_index("n")] = 0.0
    T = 10.0 * p.time_scale()
    tr = _run(p, x0, u, T, ctx.h())
    us = tr.state("u")
    if "n" not in p.input_names:
        return "fail", {"reason": "no propeller input: the trim holds speed, resistance cannot "
                                  "be separated from propulsion", "u_end_mps": float(us[-1])}
    ok = np.all(np.diff(us) <= 1e-12) and us[-1] < 0.9 * us[0]
    return ("pass" if ok else "fail"), {"u0_mps": float(us[0]), "u_end_mps": float(us[-1]),
                                        "after_s": T}


def check_lateral_in_turn(ctx: Context) -> Verdict:
    """Lateral motion when turning: drift angle in a 20 deg steady turn exceeds 1 deg."""
    p = ctx.plant
    if "v" not in p.state_names:
        return _missing("sway state", ["v"])
    res = turning_circle(p, math.radians(20), max_heading_change=2 * math.pi)
    u, v = res.trajectory.state("u")[-1], res.trajectory.state("v")[-1]
    beta = math.degrees(math.atan2(-v, u))
    return ("pass" if abs(beta) > 1.0 else "fail"), {"drift_angle_deg": beta}


def check_unstable_capable(ctx: Context) -> Verdict:
    """Unstable straight-line motion: neutral rudder turns a course-unstable ship.

    The verdict at U0 comes from :func:`workbench.design.linearize.course_stability` (the
    same as ``workbench linearize``: Jacobians averaged across the kinks of MMG
    models at v = r = 0). A course-unstable ship must then turn away from a small
    yaw-rate disturbance with the rudder held neutral (the disturbance grows at
    least twofold in 40 L/U); a course-stable ship cannot show the effect (n/a),
    nor can a marginal one whose averaged linearisation is unstable by less than
    0.05 U/L while the nonlinear model returns to straight running (n/a, said so).
    """
    from workbench.design.linearize import course_stability

    p = ctx.plant
    cs = course_stability(p)
    re = float(cs.slowest.real)
    ev = {"max_real_part_1_s": re, "stability_index": cs.stability_index}
    if re <= 1e-9 * ctx.U0 / p.length:
        return "n/a", {"reason": "course-stable (or neutral) at U0, so it cannot show the "
                                 "effect; the requirement concerns unstable ships", **ev}
    x0, u0 = ctx.straight()
    r0 = 1e-3 * ctx.U0 / p.length
    x = x0.copy()
    x[p.state_index("r")] += r0
    tr = _run(p, x, u0, 40.0 * p.time_scale(), ctx.h())
    r_end = float(tr.state("r")[-1])
    ev.update({"initial_yaw_rate_deg_s": math.degrees(r0),
               "yaw_rate_after_40_L_over_U_deg_s": math.degrees(r_end)})
    if abs(r_end) > 2.0 * r0:
        return "pass", ev
    if re * p.length / ctx.U0 < 0.05:
        # marginal: the averaged Jacobian is unstable but each side of the kink is not,
        # and the nonlinear model returns to straight running
        ev["reason"] = ("marginal: linearisation across the kink is unstable by less than "
                        "0.05 U/L but the nonlinear model returns to straight running")
        return "n/a", ev
    return "fail", ev


def check_standard_interfaces(ctx: Context) -> Verdict:
    """Inputs are standard actuator commands; outputs include position, heading, rate of turn."""
    p = ctx.plant
    standard_in = {"delta", "n"} | set(_thruster_inputs(p))
    outputs = {"x", "y", "psi", "r"}
    ok = set(p.input_names) <= standard_in and outputs <= set(p.state_names) and p.has_rudder
    return ("pass" if ok else "fail"), {"inputs": p.input_names, "states": p.state_names}


def check_unambiguous(ctx: Context) -> Verdict:
    """Simple and unambiguous: equations in closed form, every figure locatable in a source.

    Passes when (1) the parameters come from a file on disk (not an in-memory set),
    (2) its provenance names the source (``paper``) and where in it the figures are
    (``table`` or ``page``), (3) every ``[assumptions]`` entry names a parameter of the
    set (no stale notes), and (4) the equations are one closed-form expression: the
    plant's right-hand side exports as a CasADi graph of elementary operations with
    no free symbol beyond the states, inputs and disturbances. Each failed condition
    is named.
    """
    import casadi as ca

    p = ctx.plant
    prs = p.params
    prov = prs.provenance
    problems = []
    if prs.source_file in (None, "", "<memory>") or not __import__("pathlib").Path(
            str(prs.source_file)).is_file():
        problems.append("the parameters are not in a data file")
    if not prov.get("paper"):
        problems.append("provenance.paper (the source) is missing")
    if not (prov.get("table") or prov.get("page")):
        problems.append("provenance names no table or page where the figures are")
    stale = sorted(k for k in prs.assumptions if k not in prs.values)
    n_ops = 0
    try:
        x = ca.SX.sym("x", p.nx)
        u = ca.SX.sym("u", p.nu)
        w = ca.SX.sym("w", p.nw)
        f = ca.Function("f", [x, u, w], [p.symbolic(x, u, w)])
        n_ops = int(f.n_nodes())
        if f.has_free():
            problems.append("the right-hand side has free symbols")
    except Exception as exc:  # a model that cannot be written as one expression
        problems.append(f"no closed-form right-hand side: {type(exc).__name__}: {exc}")
    ev = {"parameters": len(prs.values), "source": prs.citation, "file": str(prs.source_file),
          "assumptions": sorted(prs.assumptions), "assumptions_not_parameters": stale,
          "expression_nodes": n_ops}
    if problems:
        ev["reason"] = "; ".join(problems)
        return "fail", ev
    return "pass", ev


# -------------------------------------------------------------------- items
_CA = [
    ("That the hull is subjected to hydrodynamic resistance in the surge, sway, and yaw "
     "directional hydrodynamic resistance acts on the hull due to the change in each velocity.",
     check_resistance),
    ("Model tends to be stable or unstable depending on the hull form and velocity.",
     check_stability_varies),
    ("Theoretically or physically improbable motion does not occur.", check_improbable_motion),
    ("According to the rudder angle and hull form, turning motion is generated.",
     check_turning_by_rudder),
    ("Ship velocities appropriately vary with propeller revolution number.", check_speed_with_rpm),
    ("The response of the ship generated by steering varies with ship velocity and propeller "
     "revolution.", check_steering_varies),
    ("When wind and wave disturbance is present, the ship drifts to leeward or turns.",
     check_wind_drift),
    ("The delay between control commands and the actuator is taken into account.", check_delay),
    ("The maximum values of the actuator and its rate can be considered.", check_limits),
    ("The time steps of the differential equation are chosen automatically and appropriately "
     "according to the scale, etc.", check_auto_step),
    ("The calculation of each step must be completed in real-time.", check_real_time),
]
_B = [
    ("In the absence of external forces and control inputs, etc., the system origin "
     "(u, v, r) = 0 has asymptotic stability.", check_origin_stable),
    _CA[0], _CA[1], _CA[2], _CA[3], _CA[4], _CA[5],
    ("The response of the ship generated by side thrusters varies with the ship's forward "
     "velocity.", check_thruster_speed),
    ("In the case of propeller reversing, a turning motion is generated according to the "
     "direction of rotation of the individual ship's propeller.", check_reversal_turn),
    ("When wind disturbance is present, the ship drifts to leeward and/or turns.",
     check_wind_drift),
    _CA[7], _CA[8], _CA[9], _CA[10],
]
_IEC = [
    ("1a", "Representing the essential characteristics of ship motion: response of propulsion "
     "system to command.", check_propulsion_response),
    ("1b", "Response to propulsive force.", check_speed_with_rpm),
    ("1c", "Straight line resistance.", check_straight_resistance),
    ("1d", "Rudder response to a command.", check_limits),
    ("1e", "Response of the hull to the actual steering angle.", check_turning_by_rudder),
    ("1f", "Lateral motion of the hull when turning.", check_lateral_in_turn),
    ("2", "The model should be able to represent the behavior of a vessel with unstable "
     "straight-line motion, i.e., it should produce a turning motion even when the rudder is "
     "neutral, and require rudder operation to suppress it.", check_unstable_capable),
    ("3", "The model should be able to connect to commercial ship control systems without any "
     "special modifications: inputs from standard equipment, outputs suitable as direct inputs "
     "to standard equipment.", check_standard_interfaces),
    ("4", "The model should be simple enough that test houses around the world can interpret "
     "the equations without ambiguity and incorporate the formulas into computer simulators "
     "with minimum difficulty.", check_unambiguous),
]

#: checks of properties of the simulator rather than of the ship model
SIMULATOR_CHECKS = (check_auto_step, check_real_time)


def _scope(check: Callable[[Context], Verdict]) -> str:
    return "simulator" if check in SIMULATOR_CHECKS else "model"


#: task -> list of items
ITEMS: dict[str, list[Item]] = {
    "collision-avoidance": [Item(f"CA-{i + 1}", t, c, _scope(c))
                            for i, (t, c) in enumerate(_CA)],
    "berthing": [Item(f"B-{i + 1}", t, c, _scope(c)) for i, (t, c) in enumerate(_B)],
    "iec62065": [Item(f"IEC-{k}", t, c, _scope(c)) for k, t, c in _IEC],
}


def check_requirements(
    plant: Plant, task: str, progress: Callable[[str], None] | None = None
) -> list[dict[str, Any]]:
    """Run every item of ``task`` on ``plant``.

    Parameters
    ----------
    plant : Plant
    task : str
        ``collision-avoidance``, ``berthing`` or ``iec62065``.
    progress : callable, optional
        Called with each item id before it runs.

    Returns
    -------
    list of dict
        ``id``, ``text``, ``scope`` (``model`` or ``simulator``), ``verdict``
        (``pass``/``fail``/``n/a``), ``evidence``. A check that raises is a ``fail``
        whose evidence holds the error.
    """
    if task not in ITEMS:
        raise InputError(f"task = {task!r}: expected one of {', '.join(TASKS)}")
    ctx = Context(plant, task)
    out = []
    for item in ITEMS[task]:
        if progress:
            progress(item.id)
        try:
            verdict, evidence = item.check(ctx)
        except (WorkbenchError, ArithmeticError, np.linalg.LinAlgError) as exc:
            verdict, evidence = "fail", {"reason": f"{type(exc).__name__}: {exc}"}
        out.append({"id": item.id, "text": item.text, "scope": item.scope, "verdict": verdict,
                    "evidence": evidence})
    return out


def _evidence_text(ev: dict[str, Any]) -> str:
    parts = []
    for k, v in ev.items():
        if isinstance(v, float):
            parts.append(f"{k} = {v:.4g}")
        elif isinstance(v, list) and v and isinstance(v[0], float):
            parts.append(f"{k} = [{', '.join(f'{x:.3g}' for x in v)}]")
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            parts.append(f"{k}: " + "; ".join(
                ", ".join(f"{a}={b:.3g}" if isinstance(b, float) else f"{a}={b}"
                          for a, b in d.items()) for d in v))
        else:
            parts.append(f"{k} = {v}")
    return "; ".join(parts)


def report_markdown(ship: str, task: str, items: list[dict[str, Any]]) -> str:
    """A markdown report of one checker run."""
    lines = [f"# Functional requirements: {task} on {ship}", "",
             "Checks from Sawada et al., Section 6 (IEC 62065 as the paper quotes it).", "",
             "| id | requirement | scope | verdict | evidence |", "|---|---|---|---|---|"]
    for it in items:
        ev = _evidence_text(it["evidence"]).replace("|", "/")
        lines.append(f"| {it['id']} | {it['text']} | {it.get('scope', 'model')} | "
                     f"**{it['verdict']}** | {ev} |")
    counts = {v: sum(1 for it in items if it["verdict"] == v) for v in ("pass", "fail", "n/a")}
    lines += ["", f"{counts['pass']} pass, {counts['fail']} fail, {counts['n/a']} n/a"]
    return "\n".join(lines) + "\n"


def comparison_table(ships: list[str], progress: Callable[[str], None] | None = None) -> str:
    """Markdown table: every item of every task (rows) against ``ships`` (columns).

    Parameters
    ----------
    ships : list of str
        Ship names (see :func:`plants.registry.available_ships`).
    progress : callable, optional
        Called with each ship name before its checks run.

    Returns
    -------
    str
        The table, with ``pass``/``fail``/``n/a`` per cell.
    """
    from plants.registry import load_ship

    verdicts: dict[str, dict[str, str]] = {}
    for name in ships:
        if progress:
            progress(name)
        plant = load_ship(name)
        for task in TASKS:
            for it in check_requirements(plant, task):
                verdicts.setdefault(it["id"], {})[name] = it["verdict"]
    mark = {"pass": "pass", "fail": "**fail**", "n/a": "n/a"}
    lines = ["| item | scope | " + " | ".join(ships) + " |", "|---" * (len(ships) + 2) + "|"]
    for task in TASKS:
        for item in ITEMS[task]:
            row = verdicts[item.id]
            lines.append(f"| {item.id} | {item.scope} | "
                         + " | ".join(mark[row[s]] for s in ships) + " |")
    return "\n".join(lines) + "\n"
