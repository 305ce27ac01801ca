"""The LOS + GNSS/heading EKF tick in compiled code: one C call per tick.

The loop of scenario ``kvlcc2-los-gnss-ekf`` (GNSS, heading and rate-of-turn sensors,
the GNSS EKF and the heading EKF side by side, LOS guidance with its LOS observer and
rate-of-turn limit, the course autopilot with its command filter, the actuators and the
plant's RK4 step) costs about 70 RK4 steps per tick on the Python path, nearly all of it
the parts' own Python. Here one CasADi SX function, compiled once per plant, actuator
layout and path follower shape (:func:`plants.core.compile_function`, disk cache), runs
the tick from the controller sample on: guidance law, LOS observer, rate limit,
autopilot, actuators and the RK4 step of tick ``k``, then the readings, the two filters'
predictions and their gated Joseph updates of tick ``k + 1``. Between two calls Python
asks the scenario's own waypoint manager (``PathFollower.wpm.update``, its public
method: legs, fillet arcs, wheel-over) for the path angle, the
along- and cross-track distances at the new estimate, so the path logic is never
written twice. Sensor noise is what each sensor drew from the run's generator at build;
the wind gusts are the environment's disturbance series.

Covered (:func:`not_covered` names the first feature that is not): the built-in
``los`` path follower (:class:`controllers.los.PathFollower`) with the proportional LOS
law, its LOS observer, a :class:`~controllers.los.WaypointManager` or
:class:`~controllers.los.FilletWaypointManager`, with or without ``min_turn_radius``, a
:class:`~controllers.autopilot.CourseAutopilot` without a reference model or a turning
feed-forward map, no avoidance layer; the ``gnss-heading-ekf`` observer
(:class:`observers.gnss_ekf.GNSSHeadingObserver`: :class:`~observers.gnss_ekf.GNSSEKF` and
:class:`~observers.heading_ekf.HeadingEKF`, each with its own innovation gate) at the
tick, as is the controller; exactly the ``gnss``, ``heading`` and ``rot`` sensors,
without latency or waves; the built-in actuators; no waves, no target ships. The
parts may be built by the scenario's factories or handed in as objects: each of them
and of theirs exactly the built-in class, nothing replaced on the instance
(:func:`workbench.sim.compiled_tick.overridden`). The run resets them as the Python
path does and leaves them (:meth:`~controllers.los.PathFollower.restore` and the other
parts' ``restore``) in the state that path leaves.

Not covered: user objects (a subclass, another class, a method replaced on an instance,
nested parts too; HILS taps, an :class:`~workbench.sim.engine.ExternalPolicy`), other
guidance laws (ILOS, ALOS), autopilots and observers, one innovation gate shared by the
two filters (``[observer] gate_probability``: its count of drops is both filters'), a
controller or observer slower than the tick, a sensor latency, waves, traffic, and a
machine without a C compiler (``WORKBENCH_NO_COMPILE``).

Exactness: the same operations in the same order as the Python parts (every branch an
``if_else``; the heading EKF's prediction is written as plain sums in
:meth:`observers.heading_ekf.HeadingEKF.predict` and here alike, since numpy's BLAS
products round in another order), so the logs are the Python path's bit for bit, as
``tests/test_compiled_los.py`` pins (and on the whole 4000 s scenario: every array and
metric). A run in which a filter's innovation gate would re-initialise it (its drops in a
row), an innovation covariance is singular, or any value is non-finite or a state leaves
its physical bounds is run again on the Python path, which handles it with its own
diagnostics.
"""

from __future__ import annotations

import math
import os
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from observers.gnss_ekf import euler_expressions
from observers.kalman import joseph_expressions
from plants.core import Plant, casadi_name, compile_function
from workbench.dynamics.actuators import Actuators
from workbench.dynamics.integrate import Stepper
from workbench.sim.compiled_tick import (
    Uncovered,
    actuator_layout,
    actuator_params,
    actuators_sx,
    initial_accumulator,
    initial_estimate,
    plain_matrix,
    plain_number,
    quantise_sx,
    replaced,
    split_accumulator,
    wrap_sx,
)
from workbench.sim.protocols import reset_for_run
from workbench.sim.sensors import GnssSensor, HeadingSensor, RotSensor

__all__ = ["not_covered", "prepare", "run", "CTL_DIAG"]

Array = NDArray[np.float64]

#: the controller's diagnostics, in the order :class:`controllers.los.PathFollower` gives them
CTL_DIAG = ("cross_track", "along_track", "path_angle", "segment", "switched", "finished",
            "turn", "turn_radius", "chi_d_los", "chi_d", "chi_d_rate", "ap_chi_d_ref",
            "ap_chi_d_rate_ref", "ap_error", "ap_integral", "ap_delta_unsat", "ap_delta_ff")
#: the observer's estimate, in the order of ``GNSSHeadingObserver.estimate``
_EST = ("x", "y", "sog", "cog", "course_rate", "psi", "r", "gyro_bias")
#: per-tick inputs after the nw disturbances: the controller sample of tick k, then the
#: readings of tick k + 1
_INPUTS = ("pi_p", "s", "ye", "seg", "finished", "turn", "first", "dt", "a_cmd", "a_los",
           "g_flag", "g_ex", "g_ey", "h_flag", "h_err", "r_flag", "r_noise")
#: scalar parameters (then Ad, Bd, Qd of the heading EKF, H and R of the three
#: channels, and lo, hi, step_max, alpha per plant input)
_PARAMS = ("h", "eu_h", "alpha1", "alpha2", "Qg00", "Qg01", "Qg10", "Qg11",
           "R_h", "R_r", "bound1", "bound2", "max_runs",
           "lx", "ly", "q_g", "q_h", "rot_gain", "rot_bias",
           "delta", "K_f", "T_f", "rate_max", "limit_on", "R_min",
           "Kp", "Kd", "Ki", "K", "T", "ff_on", "delta_max", "band", "Ti", "tt_finite", "Tt",
           "filter_on", "turn_radius", "drift_on", "drift_c")
#: state of the accumulator after x, a, uc and the dead-time registers
_STATE = (("xg", 5), ("Pg", 25), ("xh", 3), ("Ph", 9), ("run_g", 1), ("run_h", 1),
          ("run_r", 1), ("gated_g", 1), ("gated_h", 1), ("bad", 1), ("nis_g", 1),
          ("nis_h", 1), ("nis_r", 1), ("los_a", 1), ("los_w", 1), ("los_xi", 1),
          ("lim", 1), ("z", 1), ("hold", 1), ("cmd", 1), ("seg_prev", 1), ("drift", 1))
#: extra outputs per tick after the state: the controller's diagnostics of tick k, the
#: readings of tick k + 1 and the GNSS EKF's residual there (``GNSSEKF._residual``)
_EXTRA = CTL_DIAG + ("z_gx", "z_gy", "z_h", "z_r", "res_gx", "res_gy")


def _pymin(a: Any, b: Any) -> Any:
    """Python's ``min(a, b)``: ``b`` only when ``b < a``."""
    return ca.if_else(b < a, b, a)


def _pymax(a: Any, b: Any) -> Any:
    """Python's ``max(a, b)``: ``b`` only when ``b > a``."""
    return ca.if_else(b > a, b, a)


def _finite(v: Any) -> Any:
    s = ca.sum1(ca.vec(v))
    return s - s == 0.0


def _gated(S: dict[str, Any], run: str, gated: str, x: Any, P: Any, nu: Any, H: Any,
           R: Any, n: int, m: int, bound: Any, max_runs: Any, flag: Any
           ) -> tuple[Any, Any, Any, Any, Any, Any]:
    """The gated update of ``observers.kalman.joseph_update`` when ``flag`` (else the
    prior): ``x``, ``P``, NIS, runs, gated count and the fallback flag (a lost filter,
    a singular ``S``, a non-finite update: the Python path handles those)."""
    xp, Pp, v, det = joseph_expressions(x, P, nu, H, R, n, m)
    accept = v <= bound
    lost = S[run] >= max_runs
    apply = ca.logic_and(flag, accept)
    drop = ca.logic_and(flag, ca.logic_not(accept))
    bad = ca.logic_and(flag, ca.logic_or(
        det == 0.0, ca.logic_or(ca.logic_and(ca.logic_not(accept), lost),
                                ca.logic_and(accept, ca.logic_not(
                                    ca.logic_and(_finite(xp), _finite(Pp)))))))
    x1 = ca.if_else(apply, xp, x)
    P1 = ca.if_else(apply, Pp, P)
    runs = ca.if_else(apply, 0.0, ca.if_else(drop, S[run] + 1.0, S[run]))
    count = ca.if_else(drop, S[gated] + 1.0, S[gated])
    return x1, P1, v, runs, count, bad


def _observe(xk: Any, S: dict[str, Any], I: dict[str, Any], P: dict[str, Any],  # noqa: E741
             M: dict[str, Any], delta: Any, predict: bool, ipos: tuple[int, int, int, int]
             ) -> tuple[dict[str, Any], tuple[Any, ...]]:
    """Readings at the true state ``xk``, the filters' prediction (when ``predict``,
    with the rudder ``delta`` held) and their updates, in the engine's order."""
    ix, iy, ipsi, ir = ipos
    N = dict(S)
    # readings (workbench.sim.sensors: GnssSensor, HeadingSensor, RotSensor .read)
    psi = xk[ipsi]
    c, s = ca.cos(psi), ca.sin(psi)
    z_gx = quantise_sx(xk[ix] + 0.0 + P["lx"] * c - P["ly"] * s + I["g_ex"], P["q_g"])
    z_gy = quantise_sx(xk[iy] + 0.0 + P["lx"] * s + P["ly"] * c + I["g_ey"], P["q_g"])
    z_h = wrap_sx(quantise_sx(psi + I["h_err"], P["q_h"]))
    z_r = P["rot_gain"] * xk[ir] + P["rot_bias"] + I["r_noise"]
    xg, Pg = S["xg"], ca.reshape(S["Pg"], 5, 5).T
    xh, Ph = S["xh"], ca.reshape(S["Ph"], 3, 3).T
    if predict:
        # GNSSEKF.predict: one Euler step (the gnss_ekf_euler arithmetic), COG wrapped
        Q = ca.reshape(ca.vertcat(P["Qg00"], P["Qg01"], P["Qg10"], P["Qg11"]), 2, 2).T
        xg, Pg = euler_expressions(xg, Pg, P["eu_h"], P["alpha1"], P["alpha2"], Q)
        xg = ca.vertcat(xg[0:3], wrap_sx(xg[3]), xg[4])
        # HeadingEKF.predict: x = Ad x + Bd delta, heading wrapped; P = Ad P Ad^T + Qd
        A3, B3, Q3 = M["Ad"], M["Bd"], M["Qd"]
        xs = [(A3[i, 0] * xh[0] + A3[i, 1] * xh[1]) + A3[i, 2] * xh[2] + B3[i] * delta
              for i in range(3)]
        xh = ca.vertcat(wrap_sx(xs[0]), xs[1], xs[2])
        AP = [[(A3[i, 0] * Ph[0, j] + A3[i, 1] * Ph[1, j]) + A3[i, 2] * Ph[2, j]
               for j in range(3)] for i in range(3)]
        Ph = ca.vertcat(*[ca.horzcat(*[(AP[i][0] * A3[j, 0] + AP[i][1] * A3[j, 1])
                                       + AP[i][2] * A3[j, 2] + Q3[i, j] for j in range(3)])
                          for i in range(3)])
    # GNSSEKF.update
    res = ca.vertcat(z_gx, z_gy) - xg[:2]
    xg1, Pg1, v_g, N["run_g"], N["gated_g"], bad_g = _gated(
        S, "run_g", "gated_g", xg, Pg, res, M["Hg"], M["Rg"], 5, 2, P["bound2"], P["max_runs"],
        I["g_flag"])
    flip = xg1[2] < 0.0
    xg1 = ca.vertcat(xg1[0], xg1[1], ca.if_else(flip, -xg1[2], xg1[2]),
                     wrap_sx(ca.if_else(flip, xg1[3] + math.pi, xg1[3])), xg1[4])
    sign = ca.SX.ones(5, 5)
    sign[2, :] = -1.0
    sign[:, 2] = -1.0
    sign[2, 2] = 1.0
    Pg1 = ca.if_else(flip, Pg1 * sign, Pg1)
    gf = I["g_flag"]
    xg = ca.if_else(gf, xg1, xg)
    Pg = ca.if_else(gf, Pg1, Pg)
    N["nis_g"] = ca.if_else(gf, v_g, S["nis_g"])
    # HeadingEKF.update: heading, then rate of turn (the gate's runs per channel)
    gated_h = S["gated_h"]
    bad = ca.logic_or(S["bad"], bad_g)
    for ch, z, run, Hm, Rm, nis in (("h", z_h, "run_h", M["Hh"], P["R_h"], "nis_h"),
                                    ("r", z_r, "run_r", M["Hr"], P["R_r"], "nis_r")):
        flag = I[f"{ch}_flag"]
        nu = wrap_sx(z - xh[0]) if ch == "h" else z - (Hm @ xh)
        xh1, Ph1, v, N[run], gated_h, bad_c = _gated(
            {**S, "gated_h": gated_h}, run, "gated_h", xh, Ph, nu, Hm, Rm, 3, 1, P["bound1"],
            P["max_runs"], flag)
        xh1 = ca.vertcat(wrap_sx(xh1[0]), xh1[1], xh1[2])
        xh = ca.if_else(flag, xh1, xh)
        Ph = ca.if_else(flag, Ph1, Ph)
        N[nis] = ca.if_else(flag, v, S[nis])
        bad = ca.logic_or(bad, bad_c)
    N["gated_h"] = gated_h
    N["bad"] = bad
    N["xg"], N["Pg"] = xg, ca.reshape(Pg.T, 25, 1)
    N["xh"], N["Ph"] = xh, ca.reshape(Ph.T, 9, 1)
    return N, (z_gx, z_gy, z_h, z_r, res[0], res[1])


def _control(S: dict[str, Any], I: dict[str, Any], P: dict[str, Any]  # noqa: E741
             ) -> tuple[dict[str, Any], Any, tuple[Any, ...]]:
    """PathFollower.step after the waypoint manager: LOS law, LOS observer, rate limit,
    course autopilot with its command filter. Returns the state, the command and the
    diagnostics (:data:`CTL_DIAG`)."""
    N = dict(S)
    first, h = I["first"], I["dt"]
    sog, cog = S["xg"][2], S["xg"][3]
    r = S["xh"][1]
    pi_p, ye = I["pi_p"], I["ye"]
    cmd = wrap_sx(pi_p - ca.atan(ye / P["delta"]))  # LOSGuidance.command
    # LOSObserver: reset to the first command, then step
    a0 = wrap_sx(cmd)
    xi0 = wrap_sx(a0 - P["T_f"] * 0.0)
    ang = wrap_sx(S["los_a"] + h * (S["los_w"] + P["K_f"] * wrap_sx(cmd - S["los_a"])))
    xi = wrap_sx(S["los_xi"] + I["a_los"] * wrap_sx(ang - S["los_xi"]))
    w = wrap_sx(ang - xi) / P["T_f"]
    rm = P["rate_max"]
    rate = _pymax(-rm, _pymin(rm, w))
    moves = h > 0.0
    ang = ca.if_else(moves, ang, S["los_a"])
    xi = ca.if_else(moves, xi, S["los_xi"])
    rate = ca.if_else(moves, rate, S["los_w"])
    ref_a = ca.if_else(first, a0, ang)
    ref_w = ca.if_else(first, 0.0, rate)
    N["los_a"], N["los_w"] = ref_a, ref_w
    N["los_xi"] = ca.if_else(first, xi0, xi)
    # PathFollower._rate_limited
    r_max = ca.fabs(sog) / P["R_min"]
    stp = _pymax(-r_max * h, _pymin(r_max * h, wrap_sx(ref_a - S["lim"])))
    lim = ca.if_else(first, ref_a, wrap_sx(S["lim"] + stp))
    w_lim = _pymax(-r_max, _pymin(r_max, ref_w))
    on = P["limit_on"]
    chi_d = ca.if_else(on, lim, ref_a)
    chi_rate = ca.if_else(on, w_lim, ref_w)
    N["lim"] = ca.if_else(on, lim, S["lim"])
    # PathFollower._drift_led: the drift angle's rate added to the course rate
    beta = P["drift_c"] * chi_rate / sog
    led = ca.if_else(ca.logic_or(first, h <= 0.0), chi_rate,
                     chi_rate + (beta - S["drift"]) / h)
    chi_rate = ca.if_else(P["drift_on"], led, chi_rate)
    N["drift"] = ca.if_else(P["drift_on"], beta, S["drift"])
    # CourseAutopilot.step (no reference model): e on the COG, de on the yaw rate
    e = wrap_sx(cog - chi_d)
    de = r - chi_rate
    ff = ca.if_else(P["ff_on"], (P["T"] * 0.0 + chi_rate) / P["K"], 0.0)
    z = S["z"]
    u_unsat = -(P["Kp"] * e + P["Kd"] * de + P["Ki"] * z) + ff
    dm = P["delta_max"]
    u = _pymax(-dm, _pymin(dm, u_unsat))
    band = P["band"]
    hold = ca.logic_or(ca.fabs(e) >= band,
                       ca.logic_and(ca.logic_and(S["hold"], e * de < 0.0),
                                    ca.fabs(e) < ca.fabs(de) * P["Ti"]))
    inside = ca.if_else(ca.fabs(e) < band, e, 0.0)
    z_track = z + h * (inside - (u - u_unsat) / (P["Ki"] * P["Tt"]))
    z_clamp = ca.if_else(ca.logic_or(u_unsat == u, -e * (u_unsat - u) < 0.0), z + h * inside, z)
    z_step = ca.if_else(ca.logic_or(P["Ki"] <= 0.0, h <= 0.0), z,
                        ca.if_else(P["tt_finite"], z_track, z_clamp))
    N["z"] = ca.if_else(hold, z, z_step)
    N["hold"] = hold
    prev = ca.if_else(first, 0.0, S["cmd"])
    out = ca.if_else(P["filter_on"], prev + I["a_cmd"] * (u - prev), u)
    N["cmd"] = out
    N["seg_prev"] = I["seg"]
    switched = ca.if_else(I["seg"] != S["seg_prev"], 1.0, 0.0)
    diag = (ye, I["s"], pi_p, I["seg"], switched, I["finished"], I["turn"], P["turn_radius"],
            cmd, chi_d, chi_rate, chi_d, chi_rate, e, N["z"], u_unsat, ff)
    return N, out, diag


class _Layout:
    """Offsets of the accumulator: plant state, actuators, commands, dead time, parts."""

    def __init__(self, nx: int, nu: int, dead: tuple[int, ...]) -> None:
        self.nx, self.nu, self.dead = nx, nu, dead
        self.D = sum(dead)
        off = nx + 2 * nu + self.D
        self.slots: dict[str, slice] = {}
        for name, size in _STATE:
            self.slots[name] = slice(off, off + size)
            off += size
        self.ns = off
        self.extra = {name: off + i for i, name in enumerate(_EXTRA)}
        self.nrow = off + len(_EXTRA)

    def unpack(self, acc: Any) -> dict[str, Any]:
        return {name: (acc[sl] if sl.stop - sl.start > 1 else acc[sl.start])
                for name, sl in self.slots.items()}

    def pack(self, S: dict[str, Any]) -> list[Any]:
        return [S[name] for name, _size in _STATE]


def _functions(plant: Plant, dead: tuple[int, ...], i_delta: int
               ) -> tuple[ca.Function, ca.Function]:
    """The tick ``(acc_k, in_k, p) -> (row_k, est_xy)`` and the first observation
    ``(acc_0, in_0, p) -> row_0`` as SX functions."""
    nx, nu, nw = plant.nx, plant.nu, plant.nw
    lay = _Layout(nx, nu, dead)
    nav = plant.nav_indices()
    ipos = (nav["x"], nav["y"], nav["psi"], nav["r"])
    step = Stepper(plant, compiled=False).function
    acc = ca.SX.sym("acc", lay.ns)
    inp = ca.SX.sym("in", nw + len(_INPUTS))
    np_ = len(_PARAMS) + 9 + 3 + 9 + 10 + 4 + 3 + 3 + 4 * nu
    p = ca.SX.sym("p", np_)
    P = {name: p[i] for i, name in enumerate(_PARAMS)}
    o = len(_PARAMS)
    M = {}
    for name, (r_, c_) in (("Ad", (3, 3)), ("Bd", (3, 1)), ("Qd", (3, 3)), ("Hg", (2, 5)),
                           ("Rg", (2, 2)), ("Hh", (1, 3)), ("Hr", (1, 3))):
        M[name] = ca.reshape(p[o: o + r_ * c_], c_, r_).T
        o += r_ * c_
    act_base = o
    I = {name: inp[nw + i] for i, name in enumerate(_INPUTS)}  # noqa: E741
    x, a_prev, uc_prev, regs = split_accumulator(acc, nx, nu, lay.D)
    S = lay.unpack(acc)
    # the observation of tick 0 (no prediction)
    S0, z0 = _observe(x, S, I, P, M, 0.0, False, ipos)
    row0 = ca.vertcat(acc[: nx + 2 * nu + lay.D], *lay.pack(S0), *([0.0] * len(CTL_DIAG)), *z0)
    f0 = ca.Function(casadi_name("closs0", plant.name), [acc, inp, p], [row0])
    # the controller sample of tick k
    S1, cmd, diag = _control(S, I, P)
    uc = list(uc_prev)
    uc[i_delta] = cmd
    # actuators (workbench.dynamics.actuators.Actuators.update_rows)
    ua, regs_new = actuators_sx(uc, a_prev, regs, dead, p, act_base)
    # the plant's RK4 step over the tick, inputs and disturbances held
    xn = step(x, ua, inp[:nw], P["h"])
    # readings and filters of tick k + 1 (the rudder of tick k held in the prediction)
    S2, z1 = _observe(xn, S1, I, P, M, ua[i_delta], True, ipos)
    row = ca.vertcat(xn, ua, *uc, *regs_new, *lay.pack(S2), *diag, *z1)
    exy = ca.vertcat(S2["xg"][0], S2["xg"][1])
    f = ca.Function(casadi_name("closs", plant.name), [acc, inp, p], [row, exy])
    return f, f0


#: compiled functions of this process by plant function and layout (at most 16)
_FUNCS: dict[tuple[Any, ...], tuple[ca.Function, ca.Function] | None] = {}


def _compiled(plant: Plant, dead: tuple[int, ...], i_delta: int
              ) -> tuple[ca.Function, ca.Function] | None:
    if os.environ.get("WORKBENCH_NO_COMPILE"):
        return None
    key = (plant.f.serialize(), dead, i_delta)
    if key not in _FUNCS:
        if len(_FUNCS) >= 16:
            _FUNCS.pop(next(iter(_FUNCS)))
        f, f0 = _functions(plant, dead, i_delta)
        fc, f0c = compile_function(f), compile_function(f0)
        _FUNCS[key] = None if (fc is f or f0c is f0) else (fc, f0c)
    return _FUNCS[key]


def not_covered(cl: Any) -> str | None:
    """The first feature of a built loop this compiled tick does not cover, or None.

    Parameters
    ----------
    cl : workbench.sim.engine.ClosedLoop

    Returns
    -------
    str or None
    """
    from controllers.autopilot import CourseAutopilot
    from controllers.los import (
        FilletWaypointManager,
        LOSGuidance,
        LOSObserver,
        PathFollower,
        WaypointManager,
    )
    from controllers.pid import PIDGains
    from observers.gnss_ekf import GNSSEKF, GNSSHeadingObserver
    from observers.heading_ekf import HeadingEKF
    from observers.kalman import InnovationGate, gate_of

    ctl, obs = cl.controller, cl.observer
    if type(ctl) is not PathFollower:
        return f"controller {cl.controller_type!r}"
    if ctl.avoidance is not None:
        return "an avoidance layer"
    if type(ctl.guidance) is not LOSGuidance or type(ctl.observer) is not LOSObserver:
        return "a guidance law other than LOS with its LOS observer"
    ap = ctl.autopilot
    if type(ap) is not CourseAutopilot or ap.reference is not None or \
            ap.rate_rudder is not None or tuple(ap.commands) != ("delta",) or \
            tuple(ctl.commands) != ("delta",):
        return "an autopilot other than the course autopilot without a reference model"
    if type(obs) is not GNSSHeadingObserver or type(obs.gnss) is not GNSSEKF or \
            type(obs.heading) is not HeadingEKF or obs.heading.input_name != "delta":
        return f"observer {cl.observer_type!r}"
    if type(ctl.wpm) not in (WaypointManager, FilletWaypointManager) or \
            type(ap.gains) is not PIDGains:
        return "a waypoint manager or autopilot gains of another type"
    gates = (gate_of(obs.gnss), gate_of(obs.heading))
    if any(type(g) is not InnovationGate for g in gates):
        return "an innovation gate of another type"
    if gates[0] is gates[1]:
        return "one innovation gate shared by the two filters"
    why = replaced((("controller", ctl), ("waypoint manager", ctl.wpm),
                    ("guidance", ctl.guidance), ("LOS observer", ctl.observer),
                    ("autopilot", ap), ("autopilot gains", ap.gains), ("observer", obs),
                    ("GNSS EKF", obs.gnss), ("heading EKF", obs.heading),
                    ("GNSS EKF gate", gates[0]), ("heading EKF gate", gates[1])))
    if why is not None:
        return why
    if cl.obs_period != 1 or cl.ctl_period != 1:
        return "an observer or controller slower than the tick"
    if max(1, math.ceil(cl.tick / obs.gnss.h - 1e-9)) != 1:
        return "more than one GNSS EKF Euler step per tick"
    if type(cl.actuators) is not Actuators:
        return "actuators of another type"
    if cl.traffic_runtime is not None or cl.env.waves is not None:
        return "target ships or waves"
    if "delta" not in cl.plant.input_names:
        return "no rudder"
    if [type(s) for s in cl.sensors] != [GnssSensor, HeadingSensor, RotSensor]:
        return "sensors other than exactly gnss, heading, rot"
    for s in cl.sensors:
        if s.latency != 0 or s.waves is not None:
            return f"a {s.channel} latency or wave-frequency motion"
    if gate_of(obs.gnss).max_consecutive != gate_of(obs.heading).max_consecutive:
        return "innovation gates of different lengths"
    if ctl.h != ap.h:
        return "a path follower and autopilot of different nominal steps"
    return None


def prepare(cl: Any) -> bool:
    """Build (or load from the disk cache) the compiled tick of a covered loop.

    Parameters
    ----------
    cl : workbench.sim.engine.ClosedLoop

    Returns
    -------
    bool
        Whether the loop is covered and its functions are compiled.
    """
    if not_covered(cl) is not None:
        return False
    return _compiled(cl.plant, *actuator_layout(cl)) is not None


def _params(cl: Any) -> Array:
    from observers.kalman import gate_of

    ctl, obs = cl.controller, cl.observer
    g, he, ap, lo_ = obs.gnss, obs.heading, ctl.autopilot, ctl.observer
    gs, hs, rs = cl.sensors
    gate = gate_of(g)
    gains = ap.gains
    plain_number(ap.tracking_time, "tracking_time")  # read by math.isfinite below
    Qg = plain_matrix(g.Qd, "Qd", (2, 2))
    vals = {"h": cl.tick, "eu_h": cl.obs_period * cl.tick / 1, "alpha1": g.alpha1,
            "alpha2": g.alpha2,
            "Qg00": Qg[0, 0], "Qg01": Qg[0, 1], "Qg10": Qg[1, 0], "Qg11": Qg[1, 1],
            "R_h": plain_matrix(he.R_heading, "R_heading", (1, 1))[0, 0],
            "R_r": plain_matrix(he.R_rot, "R_rot", (1, 1))[0, 0],
            "bound1": gate_of(he).bound(1), "bound2": gate.bound(2),
            "max_runs": gate.max_consecutive,
            "lx": gs.lx, "ly": gs.ly, "q_g": gs.q, "q_h": hs.q, "rot_gain": rs.gain,
            "rot_bias": rs.bias, "delta": ctl.guidance.delta, "K_f": lo_.K_f, "T_f": lo_.T_f,
            "rate_max": lo_.rate_max, "limit_on": float(ctl.min_turn_radius is not None),
            "R_min": ctl.min_turn_radius if ctl.min_turn_radius is not None else 1.0,
            "Kp": gains.Kp, "Kd": gains.Kd, "Ki": gains.Ki,
            "K": gains.K if ap.feedforward else 1.0, "T": gains.T if ap.feedforward else 0.0,
            "ff_on": float(ap.feedforward), "delta_max": ap.delta_max,
            "band": ap.integral_band, "Ti": gains.Ti,
            "tt_finite": float(math.isfinite(ap.tracking_time)), "Tt": ap.tracking_time,
            "filter_on": float(ap.command_filter_T > 0.0),
            "turn_radius": float(getattr(ctl.wpm, "turn_radius", 0.0)),
            "drift_on": float(ctl.drift_lead is not None),
            "drift_c": ctl.drift_lead if ctl.drift_lead is not None else 0.0}
    out = [plain_number(vals[k], k) for k in _PARAMS]
    # the heading EKF's discretisation over the observer period, as its predict computes
    # (and keeps) it
    Ad, Bd, Qd = he.discrete(cl.obs_period * cl.tick)
    Hg = np.zeros((2, 5))
    Hg[0, 0] = Hg[1, 1] = 1.0
    Hh, Hr = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 1.0])
    # the compiled filters are written for these measurement matrices: any other is the
    # Python path's
    H = he.measurement_matrices
    if not (np.array_equal(g.measurement_matrix, Hg) and np.array_equal(H["heading"], Hh[None])
            and np.array_equal(H["rot"], Hr[None])):
        raise Uncovered("measurement matrices other than the filters' own")
    for arr in (Ad, Bd, Qd, Hg, plain_matrix(g.Rd, "Rd", (2, 2)), Hh, Hr):
        out += np.asarray(arr, dtype=float).reshape(-1).tolist()
    out += actuator_params(cl.actuators)
    return np.array(out, dtype=float)


def _inputs(cl: Any, N: int) -> Array:
    """Per-tick inputs: the disturbances, the sample times and coefficients of the
    controller at tick k, the readings' flags and noise at tick k + 1."""
    nw = cl.plant.nw
    h = cl.tick
    ctl = cl.controller
    for name, v in (("h", ctl.h), ("command_filter_T", ctl.autopilot.command_filter_T),
                    ("T_f", ctl.observer.T_f)):
        plain_number(v, name)  # the coefficients below are computed with them
    col = {name: nw + i for i, name in enumerate(_INPUTS)}
    inp = np.zeros((N, nw + len(_INPUTS)))
    inp[:, :nw] = cl.env.W[:N]
    inp[0, col["first"]] = 1.0
    # the sample intervals as PathFollower.step and the autopilot compute them
    dts = [ctl.h] + [max(0.0, float(k * h) - float((k - 1) * h)) for k in range(1, N)]
    T = ctl.autopilot.command_filter_T
    T_f = ctl.observer.T_f
    memo: dict[float, tuple[float, float]] = {}
    coef = [memo.setdefault(dt, ((1.0 - math.exp(-dt / T) if dt > 0 else 0.0) if T > 0.0
                                 else 0.0, 1.0 - math.exp(-dt / T_f))) for dt in dts]
    inp[:, col["dt"]] = dts
    inp[:, col["a_cmd"]] = [c[0] for c in coef]
    inp[:, col["a_los"]] = [c[1] for c in coef]
    for s, flag, vals in ((cl.sensors[0], "g_flag", ("g_ex", "g_ey")),
                          (cl.sensors[1], "h_flag", ("h_err",)),
                          (cl.sensors[2], "r_flag", ("r_noise",))):
        pairs = s.delivery_ticks(cl.n)
        kd = np.array([q[0] for q in pairs], dtype=np.int64)
        js = np.array([q[1] for q in pairs], dtype=np.int64)
        noise = s.white if isinstance(s, RotSensor) else s.error
        rows = kd - 1  # the reading of tick k + 1 enters the call of tick k
        inp[rows[rows >= 0], col[flag]] = 1.0
        e = noise[js].reshape(len(js), -1)
        for c, name in enumerate(vals):
            inp[rows[rows >= 0], col[name]] = e[rows >= 0, c]
    return inp


def _first_inputs(cl: Any, nin: int) -> Array:
    """The readings of tick 0 in the input layout (the first observation)."""
    nw = cl.plant.nw
    col = {name: nw + i for i, name in enumerate(_INPUTS)}
    row = np.zeros(nin)
    for s, flag, vals in ((cl.sensors[0], "g_flag", ("g_ex", "g_ey")),
                          (cl.sensors[1], "h_flag", ("h_err",)),
                          (cl.sensors[2], "r_flag", ("r_noise",))):
        pairs = dict(s.delivery_ticks(cl.n))
        if 0 in pairs:
            noise = s.white if isinstance(s, RotSensor) else s.error
            e = np.atleast_1d(noise[pairs[0]])
            row[col[flag]] = 1.0
            for c, name in enumerate(vals):
                row[col[name]] = e[c]
    return row


def run(cl: Any, log: Any, limits: tuple[Array, Array]) -> tuple[str, str] | None:
    """Run the ticks of ``cl`` with one compiled call per tick and fill ``log``.

    Parameters
    ----------
    cl : workbench.sim.engine.ClosedLoop
    log : workbench.sim.engine.RunLog
    limits : tuple of ndarray
        Lower and upper bounds of a physical state (the engine's divergence test).

    Returns
    -------
    tuple of str, or None
        ``(status, message)`` of a complete run; None when the loop is not covered,
        nothing could be compiled, or the run met what the Python path must handle
        (module docstring): then nothing was written into the log.
    """
    if not_covered(cl) is not None:
        return None
    plant, n = cl.plant, cl.n
    dead, i_delta = actuator_layout(cl)
    fns = _compiled(plant, dead, i_delta)
    if fns is None:
        return None
    f, f0 = fns
    ctl, obs = cl.controller, cl.observer
    reset_for_run(obs, ctl, initial_estimate(cl))  # as the Python path resets them
    lo, hi = limits
    if not ((cl.x0 >= lo) & (cl.x0 <= hi)).all():
        return None
    nx, nu = plant.nx, plant.nu
    lay = _Layout(nx, nu, dead)
    N = n + 1
    try:
        inp = _inputs(cl, N)
        p = _params(cl)
    except Uncovered:
        return None  # nothing written yet: the Python path runs the loop
    acc0, _ = initial_accumulator(cl, dead, lay.ns)
    sl = lay.slots
    acc0[sl["xg"]] = obs.gnss.x
    acc0[sl["Pg"]] = obs.gnss.P.reshape(-1)
    acc0[sl["xh"]] = obs.heading.x
    acc0[sl["Ph"]] = obs.heading.P.reshape(-1)
    for name in ("nis_g", "nis_h", "nis_r"):
        acc0[sl[name]] = math.nan
    row0 = np.empty(lay.nrow)
    keep0, ev0 = f0.buffer()
    keep0.set_arg(0, memoryview(acc0))
    first_in = _first_inputs(cl, inp.shape[1])
    keep0.set_arg(1, memoryview(first_in))
    keep0.set_arg(2, memoryview(p))
    keep0.set_res(0, memoryview(row0))
    ev0()
    out = np.empty((N, lay.nrow))
    exy = np.empty(2)
    keep, evaluate = f.buffer()
    keep.set_arg(2, memoryview(p))
    keep.set_res(1, memoryview(exy))
    wpm = ctl.wpm
    update = wpm.update
    col = {name: plant.nw + i for i, name in enumerate(_INPUTS)}
    c0 = col["pi_p"]
    h = cl.tick
    ns = lay.ns
    bad = sl["bad"].start
    ex, ey = float(row0[sl["xg"].start]), float(row0[sl["xg"].start + 1])
    report = cl.progress
    next_report = report.every if report is not None else N + 1
    prev = row0[:ns]
    try:
        for k in range(N):
            t = k * h
            if k >= next_report:
                next_report = report.tick(k)
            pi_p, s, ye = update(ex, ey, t)
            r = inp[k]
            r[c0: c0 + 6] = (pi_p, s, ye, float(wpm.k), float(wpm.finished),
                             float(getattr(wpm, "turn_sign", 0.0)))
            keep.set_arg(0, memoryview(prev))
            keep.set_arg(1, memoryview(r))
            row = out[k]
            keep.set_res(0, memoryview(row))
            evaluate()
            prev = row[:ns]
            ex, ey = exy.tolist()
            if k & 255 == 255 and row[bad]:
                return None  # a lost filter: the Python path re-initialises it

    except (ValueError, ArithmeticError):
        return None  # a non-finite estimate: the Python path holds the command
    # row k holds the controller sample of tick k and the state and estimate of k + 1
    X = np.empty((N, nx))
    X[0] = cl.x0
    X[1:] = out[:n, :nx]
    if not ((X >= lo) & (X <= hi)).all():
        return None
    # finite, and nothing the Python path must handle (the last row's plant step and
    # observation lie beyond the run: not read)
    if not (np.isfinite(out[:n, :ns]).all() and np.isfinite(out[n, nx: nx + 2 * nu]).all()
            and np.isfinite(out[:, ns:]).all() and np.isfinite(row0[:ns]).all()) or \
            out[:n, sl["bad"].start].any() or row0[sl["bad"].start]:
        return None
    # the observer's state at tick k: row0, then row k - 1
    obs_rows = np.vstack((row0[None, :], out[:n]))
    _fill_log(cl, log, lay, out, obs_rows, X)
    _leave_parts(cl, lay, out, obs_rows, inp[:, col["dt"]].tolist())
    log.n_valid = N
    return "ok", ""


def _fill_log(cl: Any, log: Any, lay: _Layout, out: Array, obs_rows: Array, X: Array) -> None:
    """Write the log in the order the Python path does (meas, obs, est, diag, inputs)."""
    nx, nu = lay.nx, lay.nu
    n = cl.n
    sl = lay.slots
    ex = lay.extra
    zcols = [ex["z_gx"], ex["z_gy"], ex["z_h"], ex["z_r"]]
    rd = obs_rows[:, zcols]  # the readings of tick k: the first observation, then row k - 1
    log.X[: n + 1] = X
    for s, cols in zip(cl.sensors, ((0, 1), (2,), (3,)), strict=True):
        kd = np.array([q[0] for q in s.delivery_ticks(n)], dtype=np.int64)
        names = [f"meas.{s.channel}.{c}" for c in s.names] if len(s.names) > 1 else \
            [f"meas.{s.channel}"]
        for name, c in zip(names, cols, strict=True):
            log.new_series(name)[kd] = rd[kd, c]
    P = obs_rows[:, sl["Pg"]]
    dg = P[:, [0, 6, 12, 18, 24]]
    Ph0 = obs_rows[:, sl["Ph"].start]
    gated = obs_rows[:, sl["gated_g"].start] + obs_rows[:, sl["gated_h"].start]
    zero = np.zeros(n + 1)
    obs_vals = {"nis_gnss": obs_rows[:, sl["nis_g"].start],
                "sog_std": np.sqrt(np.maximum(dg[:, 2], 0.0)),
                "cog_std": np.sqrt(np.maximum(dg[:, 3], 0.0)),
                "trace_P": dg[:, 0] + dg[:, 1] + dg[:, 2] + dg[:, 3] + dg[:, 4],
                "meas_rejected_nonfinite": zero, "meas_gated": gated,
                "meas_rejected_singular": zero, "meas_reinitialised": zero,
                "nis_heading": obs_rows[:, sl["nis_h"].start],
                "nis_rot": obs_rows[:, sl["nis_r"].start],
                "psi_std": np.sqrt(np.maximum(Ph0, 0.0))}
    for name, vals in obs_vals.items():
        log.new_series("obs." + name)[:] = vals
    xg, xh = obs_rows[:, sl["xg"]], obs_rows[:, sl["xh"]]
    est = np.hstack((xg, xh))
    for i, name in enumerate(_EST):
        log.new_series("est." + name)[:] = est[:, i]
    for name in CTL_DIAG:
        log.new_series("diag." + name)[:] = out[:, ex[name]]
    log.U_act[: n + 1] = out[:, nx: nx + nu]
    log.U_cmd[: n + 1] = out[:, nx + nu: nx + 2 * nu]


def _leave_parts(cl: Any, lay: _Layout, out: Array, obs_rows: Array, dts: list[float]
                 ) -> None:
    """Leave the actuators, the filters, their gates and the path follower's parts in the
    state the Python path leaves them in after the last tick (the waypoint manager ran in
    Python and is so already)."""
    from observers.kalman import gate_of

    nx, nu, n = lay.nx, lay.nu, cl.n
    sl, ex = lay.slots, lay.extra
    last = out[-1]
    cl.actuators.a = last[nx: nx + nu].copy()
    g, he = cl.observer.gnss, cl.observer.heading
    fin = obs_rows[-1]
    # every update's NIS, the GNSS residual of the last fix; the gates' drops, the runs of
    # drops per channel and the channel of the last update
    ticks = {s.channel: np.array([q[0] for q in s.delivery_ticks(n)], dtype=np.int64)
             for s in cl.sensors}
    nis = {ch: obs_rows[ticks[ch], sl[slot].start].tolist()
           for ch, slot in (("gnss", "nis_g"), ("heading", "nis_h"), ("rot", "nis_r"))}
    res = obs_rows[ticks["gnss"][-1], [ex["res_gx"], ex["res_gy"]]] if nis["gnss"] else None
    g.restore(fin[sl["xg"]], fin[sl["Pg"]].reshape(5, 5), nis["gnss"], res)
    he.restore(fin[sl["xh"]], fin[sl["Ph"]].reshape(3, 3), nis)
    for part, gated, channels in ((g, "gated_g", (("gnss", "run_g"),)),
                                  (he, "gated_h", (("heading", "run_h"), ("rot", "run_r")))):
        # the channels in the order of their first update (heading before rot in a tick)
        seen = sorted((int(ticks[ch][0]), i, ch, run) for i, (ch, run) in enumerate(channels)
                      if len(ticks[ch]))
        last_ch = max((int(ticks[ch][-1]), i, ch) for _k, i, ch, _r in seen)[2] if seen \
            else None
        gate_of(part).restore(int(fin[sl[gated].start]),
                              {ch: int(fin[sl[run].start]) for _k, _i, ch, run in seen}, last_ch)
    # the path follower, its LOS observer and autopilot at the last controller sample
    ctl = cl.controller
    t_last = float(n * cl.tick)
    diag = dict(zip(CTL_DIAG, last[[ex[name] for name in CTL_DIAG]].tolist(), strict=True))
    moved = [dt for dt in dts[1:] if dt > 0.0]  # the LOS observer's steps after its start
    ctl.observer.restore(float(last[sl["los_a"].start]), float(last[sl["los_w"].start]),
                         float(last[sl["los_xi"].start]), moved[-1] if moved else None)
    ctl.autopilot.restore(float(last[sl["z"].start]), bool(last[sl["hold"].start]), t_last,
                          float(last[sl["cmd"].start]),
                          {k[3:]: v for k, v in diag.items() if k.startswith("ap_")})
    ctl.restore(t_last, diag,
                float(last[sl["lim"].start]) if ctl.min_turn_radius is not None else None,
                float(last[sl["drift"].start]) if ctl.drift_lead is not None else None)
