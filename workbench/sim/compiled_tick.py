"""The closed-loop tick in compiled code: many ticks per call for the built-in heading loop.

When every part of a run is one the workbench knows the law of, the tick loop of
:func:`workbench.sim.engine.ticks` need not call Python per tick. This module writes
one whole tick as a CasADi SX function (the heading and rate-of-turn readings, the
direct observer, the heading PID, the actuators, the plant's RK4 step), maps it over
a chunk of :data:`CHUNK` ticks (``mapaccum``) and compiles the chunk once per plant
and actuator layout (:func:`plants.core.compile_function`, cached on disk: no compile
per run). Sensor noise is the noise each sensor drew from the run's generator at
build (nothing is drawn here), so the run stays reproducible.

Covered (:func:`not_covered` names the first feature that is not, and the engine
then runs its ordinary path):

- controller: the built-in ``heading-pid`` (:class:`controllers.heading_pid.HeadingPID`,
  built by the scenario's factory or handed in as an object; any gains, filter, band,
  tracking time, rate);
- observer: the built-in ``direct`` (:class:`observers.direct.DirectObserver`, built or
  handed in) at the base tick (``rate_hz`` = 1 / tick), estimating ``psi`` and ``r``;
- sensors: the built-in ``heading`` and ``rot`` (both required, no latency) are read
  in the compiled tick; ``gnss``, ``log`` and ``wind`` (what the direct observer
  estimates from them, ``x``, ``y``, ``u``, is logged but never read by the heading
  PID) are read afterwards from the logged true states with their own ``read``;
  outages are honoured; no wave-frequency motion;
- actuators: the built-in ones (dead time, saturation, lag, rate limit, any input);
- no waves, no target ships, a heading reference (``ref.psi_d``).

Parts handed in as objects (``wb.run(sc, controller=obj, observer=obj)``,
``engine.build(sc, parts=...)``) are covered when each is exactly the built-in class
(``type(obj) is HeadingPID``, its gains a :class:`~controllers.pid.PIDGains`) and
carries no attribute of its own over one of its class's (:func:`overridden`: a
method or property replaced on the instance, class data such as ``measurements``
replaced): the run resets them as the ordinary path does, so a part that ran before
starts from the same state, and leaves them in the state that path leaves.

Not covered: user objects (a subclass of a built-in class, another class, a built-in
instance with a method replaced on it, HILS taps, an
:class:`~workbench.sim.engine.ExternalPolicy`), other controllers and observers (LOS,
the EKFs: :mod:`workbench.sim.compiled_los` covers the LOS + GNSS/heading EKF
loop, DP), a heading or rate-of-turn latency, an observer slower than the tick,
waves, traffic, and a machine without a C compiler (``WORKBENCH_NO_COMPILE``).

Exactness: the tick is the same arithmetic in the same order as the Python parts
(every branch an ``if_else``), so the logs agree with the ordinary path to the last
bit except where a branch selects a negative zero (``if_else`` adds the unselected
branch's zero: ``-0.0`` becomes ``+0.0``, equal as a number); the reference scenarios
are pinned by ``tests/test_compiled_tick.py``. A run that reaches a non-finite or
unphysical state, or a non-finite estimate or command, is not finished here: it is
run again on the ordinary path, which stops it with its own diagnostic.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from plants.core import Plant, casadi_name, compile_function
from workbench.dynamics.actuators import Actuators
from workbench.dynamics.integrate import Stepper
from workbench.sim.protocols import reset_for_run
from workbench.sim.sensors import GnssSensor, HeadingSensor, LogSensor, RotSensor, WindSensor
from workbench.sim.series import forward_fill

__all__ = ["CHUNK", "actuator_layout", "actuator_params", "actuators_sx", "initial_accumulator",
           "initial_estimate", "not_covered", "overridden", "prepare", "quantise_sx", "replaced",
           "run", "split_accumulator", "wrap_sx"]

Array = NDArray[np.float64]

#: ticks per call of the compiled chunk
CHUNK = 500

#: per-tick input rows (after the nw disturbances)
_INPUTS = ("psi_d", "h_err", "h_flag", "r_noise", "r_flag", "ctl", "first", "dt", "af")
#: parameters (then lo, hi, step_max, alpha per plant input)
_PARAMS = ("h", "q_h", "rot_gain", "rot_bias", "Kp", "Kd", "Ki", "limit", "tf_on", "band",
           "Ti", "tt_finite", "Tt", "ki_pos", "r_d")
#: scalar states of the accumulator (after x, a, uc and the dead-time registers)
_SCALARS = ("z", "hold", "rf", "ef", "e", "est_psi", "est_r", "z_h", "z_r")
_OTHER_SENSORS = (GnssSensor, LogSensor, WindSensor)
_NAV = ("x", "y", "psi", "u", "v", "r")


def wrap_sx(a: Any) -> Any:
    """:func:`plants.angles.wrap_to_pi` of a float, as Python computes it
    (``(a + pi) % (2 pi) - pi``, the remainder of Python's float ``%``)."""
    w = 2.0 * math.pi
    m = ca.fmod(a + math.pi, w)
    return ca.if_else(m < 0, m + w, m) - math.pi


def quantise_sx(v: Any, q: Any) -> Any:
    """A reading ``v`` rounded to its resolution ``q`` (none when ``q <= 0``), as the
    sensors round it."""
    return ca.if_else(q > 0, q * ca.floor(v / q + 0.5), v)


def split_accumulator(acc: Any, nx: int, nu: int, D: int) -> tuple[Any, list[Any], list[Any], Any]:
    """The head of a tick's accumulator: the plant state, the actual and the commanded
    inputs of the previous tick (one entry per plant input) and the ``D`` dead-time
    registers."""
    x = acc[:nx]
    a_prev = [acc[nx + i] for i in range(nu)]
    uc_prev = [acc[nx + nu + i] for i in range(nu)]
    regs = acc[nx + 2 * nu: nx + 2 * nu + D]
    return x, a_prev, uc_prev, regs


def actuators_sx(uc: list[Any], a_prev: list[Any], regs: Any, dead: tuple[int, ...], p: Any,
                 base: int) -> tuple[Any, list[Any]]:
    """:meth:`workbench.dynamics.actuators.Actuators.update_rows` of the commands ``uc``
    as SX: the actual inputs and the new dead-time registers. ``p[base:]`` holds lo, hi,
    step_max, alpha per plant input (:func:`actuator_params`)."""
    a_new, regs_new, off = [], [], 0
    for i in range(len(uc)):
        lo, hi, sm, al = (p[base + 4 * i + j] for j in range(4))
        d = dead[i]
        c = uc[i] if d == 0 else regs[off + d - 1]
        regs_new += [uc[i]] + [regs[off + j] for j in range(d - 1)] if d else []
        off += d
        c = ca.if_else(c < lo, lo, ca.if_else(c > hi, hi, c))
        a = a_prev[i]
        target = ca.if_else(al == 1.0, c, a + al * (c - a))
        stp = target - a
        a_new.append(ca.if_else(stp > sm, a + sm, ca.if_else(stp < -sm, a - sm, target)))
    return ca.vertcat(*a_new), regs_new


class Uncovered(Exception):
    """A value a compiled tick would read is not what the Python path computes with: a
    number of another type (a ``numpy.float32``, a string, a bool), a matrix of another
    shape or kind. The run takes the Python path instead."""


def plain_number(value: Any, name: str) -> float:
    """``value`` as float when it is a plain real number (``int``, ``float``,
    ``numpy.float64``, ``numpy.int64``); else :class:`Uncovered` (the Python path then
    computes with the value as it is, or refuses it)."""
    if type(value) not in (int, float, np.float64, np.int64):
        raise Uncovered(f"{name} = {value!r} ({type(value).__name__}): not a plain number")
    return float(value)


def plain_matrix(value: Any, name: str, shape: tuple[int, ...]) -> Array:
    """``value`` when it is a float64 array of ``shape``; else :class:`Uncovered`."""
    if type(value) is not np.ndarray or value.dtype != np.float64 or value.shape != shape:
        raise Uncovered(f"{name}: expected a float64 array of shape {shape}")
    return value


def actuator_params(acts: Actuators) -> list[float]:
    """The actuators' lo, hi, step_max, alpha per plant input, as :func:`actuators_sx`
    reads them."""
    out: list[float] = []
    for lo, hi, sm, al in zip(acts.lower, acts.upper, acts.step_max, acts.alpha, strict=True):
        out += [float(lo), float(hi), float(sm), float(al)]
    return out


def initial_estimate(cl: Any) -> dict[str, Any]:
    """The navigation values the observer is reset with at the start of a run: the
    plant's :meth:`~plants.core.Plant.initial_estimate` of the initial state, as on
    the engine's Python path."""
    return cl.plant.initial_estimate(cl.x0)


def initial_accumulator(cl: Any, dead: tuple[int, ...], size: int) -> tuple[Array, int]:
    """The accumulator of tick 0 (``size`` zeros, then the initial state, the actuators'
    actual inputs, the initial commands and the filled dead-time registers) and the
    offset at which the parts' states begin."""
    plant, acts = cl.plant, cl.actuators
    nx, nu = plant.nx, plant.nu
    acc0 = np.zeros(size)
    acc0[:nx] = cl.x0
    acc0[nx: nx + nu] = acts.a
    acc0[nx + nu: nx + 2 * nu] = cl.u0
    off = nx + 2 * nu
    for d, a0 in zip(dead, acts.initial, strict=True):
        acc0[off: off + d] = a0
        off += d
    return acc0, off


def _tick_function(step: ca.Function, nx: int, nu: int, nw: int, dead: tuple[int, ...],
                   i_delta: int, ipsi: int, ir: int) -> ca.Function:
    """One tick ``(acc_k, in_k, p) -> acc_{k+1}`` as an SX function."""
    D = sum(dead)
    na = nx + 2 * nu + D + len(_SCALARS)
    acc = ca.SX.sym("acc", na)
    inp = ca.SX.sym("in", nw + len(_INPUTS))
    p = ca.SX.sym("p", len(_PARAMS) + 4 * nu)
    P = {name: p[i] for i, name in enumerate(_PARAMS)}
    I = {name: inp[nw + i] for i, name in enumerate(_INPUTS)}  # noqa: E741
    x, a_prev, uc_prev, regs = split_accumulator(acc, nx, nu, D)
    S = {name: acc[nx + 2 * nu + D + i] for i, name in enumerate(_SCALARS)}
    w = inp[:nw]
    # 1. readings of the heading and rate-of-turn sensors (state at tick k, no latency)
    z_h = wrap_sx(quantise_sx(x[ipsi] + I["h_err"], P["q_h"]))
    z_r = P["rot_gain"] * x[ir] + P["rot_bias"] + I["r_noise"]
    # 2. the direct observer: the latest reading
    est_psi = ca.if_else(I["h_flag"], z_h, S["est_psi"])
    est_r = ca.if_else(I["r_flag"], z_r, S["est_r"])
    # 3. the heading PID (controllers.heading_pid.HeadingPID.step), at controller ticks
    first, dt, af = I["first"], I["dt"], I["af"]
    e_raw = wrap_sx(est_psi - I["psi_d"])
    rf1 = ca.if_else(first, est_r, S["rf"] + (est_r - S["rf"]) * af)
    ef1 = ca.if_else(first, e_raw, S["ef"] + wrap_sx(e_raw - S["ef"]) * af)
    r_use = ca.if_else(P["tf_on"], rf1, est_r)
    e_use = ca.if_else(P["tf_on"], ef1, e_raw)
    r_e = r_use - P["r_d"]
    z = S["z"]
    u = -(P["Kp"] * e_use + P["Kd"] * r_e + P["Ki"] * z)
    lim = P["limit"]
    m = ca.if_else(-lim > u, -lim, u)
    sat = ca.if_else(lim < m, lim, m)
    band = P["band"]
    hold1 = ca.logic_or(ca.fabs(e_raw) >= band,
                        ca.logic_and(ca.logic_and(S["hold"], e_raw * r_e < 0.0),
                                     ca.fabs(e_raw) < ca.fabs(r_e) * P["Ti"]))
    inside = ca.if_else(ca.fabs(e_use) < band, e_use, 0.0)
    z_track = z + dt * (inside - (sat - u) / (P["Ki"] * P["Tt"]))
    z_clamp = ca.if_else(ca.logic_or(u == sat, -e_use * (u - sat) < 0.0), z + dt * inside, z)
    z_step = ca.if_else(P["ki_pos"], ca.if_else(P["tt_finite"], z_track, z_clamp), z)
    z1 = ca.if_else(first, z, ca.if_else(hold1, z, z_step))
    hold2 = ca.if_else(first, S["hold"], hold1)
    ctl = I["ctl"]
    z_new = ca.if_else(ctl, z1, z)
    hold_new = ca.if_else(ctl, hold2, S["hold"])
    rf_new = ca.if_else(ctl, ca.if_else(P["tf_on"], rf1, S["rf"]), S["rf"])
    ef_new = ca.if_else(ctl, ca.if_else(P["tf_on"], ef1, S["ef"]), S["ef"])
    e_new = ca.if_else(ctl, e_use, S["e"])
    uc = list(uc_prev)
    uc[i_delta] = ca.if_else(ctl, sat, uc_prev[i_delta])
    # 4. actuators (workbench.dynamics.actuators.Actuators.update_rows)
    ua, regs_new = actuators_sx(uc, a_prev, regs, dead, p, len(_PARAMS))
    # 5. the plant's RK4 step over the tick, inputs and disturbances held
    xn = step(x, ua, w, P["h"])
    out = ca.vertcat(xn, ua, *uc, *regs_new, z_new, hold_new, rf_new, ef_new, e_new,
                     est_psi, est_r, z_h, z_r)
    return ca.Function("tick", [acc, inp, p], [out])


def _chunk(plant: Plant, dead: tuple[int, ...], i_delta: int) -> ca.Function | None:
    """The compiled chunk of :data:`CHUNK` ticks for ``plant`` (None: not compiled).

    Kept per process by the plant's own function (its serialisation: every run builds
    a new plant object of the same ship) and the actuator layout.
    """
    if os.environ.get("WORKBENCH_NO_COMPILE"):
        return None
    nav = plant.nav_indices()
    key = (plant.f.serialize(), dead, i_delta, nav["psi"], nav["r"])
    if key not in _CHUNKS:
        if len(_CHUNKS) >= 16:
            _CHUNKS.pop(next(iter(_CHUNKS)))
        _CHUNKS[key] = _build_chunk(plant, dead, i_delta, nav["psi"], nav["r"])
    return _CHUNKS[key]


#: compiled chunks of this process by plant function and layout (at most 16)
_CHUNKS: dict[tuple[Any, ...], ca.Function | None] = {}


def _build_chunk(plant: Plant, dead: tuple[int, ...], i_delta: int, ipsi: int, ir: int
                 ) -> ca.Function | None:
    step = Stepper(plant, compiled=False).function
    tick = _tick_function(step, plant.nx, plant.nu, plant.nw, dead, i_delta, ipsi, ir)
    acc = tick.mapaccum("acc", CHUNK)
    a0 = ca.MX.sym("acc0", tick.nnz_in(0))
    inp = ca.MX.sym("inputs", tick.nnz_in(1), CHUNK)
    p = ca.MX.sym("p", tick.nnz_in(2))
    out = acc(a0, inp, ca.repmat(p, 1, CHUNK))
    f = ca.Function(casadi_name("ctick", plant.name), [a0, inp, p], [out])
    compiled = compile_function(f)
    return None if compiled is f else compiled


#: attributes the covered classes' constructors set over their class's default (their
#: values are checked by the coverage tests)
_OWN_OVER_CLASS = frozenset({"commands", "outputs"})


def overridden(obj: Any) -> str | None:
    """The first attribute of ``obj``'s own ``__dict__`` that stands over an attribute
    of its class (a method or property replaced on the instance, ``pid.step = f``, or
    class data replaced, ``obs.measurements = (...)``), or None.

    The compiled ticks write out the class's law; an instance that replaces part of it
    takes the ordinary path. Not counted: ``commands`` and ``outputs`` (set by the
    constructors, their values checked where they matter) and a dataclass's fields.

    Parameters
    ----------
    obj : object
        A part of the loop (controller, observer, or one of theirs).

    Returns
    -------
    str or None
        The attribute's name.
    """
    try:
        own = vars(obj)
    except TypeError:  # no instance dictionary: nothing can stand over the class
        return None
    mro = type(obj).__mro__
    fields = {f.name for f in dataclasses.fields(obj)} if dataclasses.is_dataclass(obj) else ()
    for name in own:
        if name in _OWN_OVER_CLASS or name in fields:
            continue
        if any(name in vars(c) for c in mro):
            return name
    return None


def replaced(parts: Any) -> str | None:
    """Why parts of a loop take the ordinary path: the first ``(role, obj)`` of ``parts``
    with an attribute over its class's (:func:`overridden`), as a reason; None: none."""
    for role, obj in parts:
        name = overridden(obj)
        if name is not None:
            return f"{role} with {name!r} replaced on the instance"
    return None


def not_covered(cl: Any) -> str | None:
    """The first feature of a built loop the compiled tick does not cover, or None.

    Parameters
    ----------
    cl : workbench.sim.engine.ClosedLoop

    Returns
    -------
    str or None
    """
    from controllers.heading_pid import HeadingPID
    from controllers.pid import PIDGains
    from observers.direct import DirectObserver

    if type(cl.controller) is not HeadingPID:
        return f"controller {cl.controller_type!r}"
    if type(cl.observer) is not DirectObserver or cl.obs_period != 1:
        return f"observer {cl.observer_type!r} (or not at the base tick)"
    if type(cl.controller.gains) is not PIDGains:
        return "controller gains of another type than PIDGains"
    why = replaced((("controller", cl.controller), ("controller gains", cl.controller.gains),
                    ("observer", cl.observer)))
    if why is not None:
        return why
    if type(cl.actuators) is not Actuators:
        return "actuators of another type"
    if cl.traffic_runtime is not None or cl.env.waves is not None:
        return "target ships or waves"
    if cl.psi_d is None or "delta" not in cl.plant.input_names:
        return "no heading reference or no rudder"
    r_d = cl.reference.get("r_d", 0.0)
    if type(r_d) is not float:
        return "reference r_d not a number"
    kinds = [type(s) for s in cl.sensors]
    if kinds.count(HeadingSensor) != 1 or kinds.count(RotSensor) != 1:
        return "not exactly one heading and one rate-of-turn sensor"
    for s in cl.sensors:
        if s.waves is not None:
            return "sensors with wave-frequency motion"
        if isinstance(s, HeadingSensor | RotSensor):
            if s.latency != 0:
                return f"a {s.channel} latency"
        elif type(s) not in _OTHER_SENSORS:
            return f"sensor {s.channel!r}"
    if GnssSensor in kinds and kinds.index(GnssSensor) > kinds.index(HeadingSensor):
        return "a GNSS reading queued after the heading"
    if not {"psi", "r"} <= set(cl.observer.outputs) <= {"x", "y", "psi", "u", "r"}:
        return "observer outputs not psi, r and some of x, y, u"
    if tuple(cl.controller.commands) != ("delta",):
        return "controller commands other than delta"
    return None


def actuator_layout(cl: Any) -> tuple[tuple[int, ...], int]:
    """The actuators' dead-time lengths (ticks) and the rudder's input index."""
    return tuple(int(d) for d in cl.actuators.d), cl.plant.input_index("delta")


def prepare(cl: Any) -> bool:
    """Build (or load from the disk cache) the compiled chunk of a covered loop.

    :func:`workbench.sim.engine.execute` calls it before the timed loop, as it builds
    the plant's step function there.

    Parameters
    ----------
    cl : workbench.sim.engine.ClosedLoop

    Returns
    -------
    bool
        Whether the loop is covered and its chunk is compiled.
    """
    if not_covered(cl) is not None:
        return False
    return _chunk(cl.plant, *actuator_layout(cl)) is not None


def _params(cl: Any) -> Array:
    pid, acts = cl.controller, cl.actuators
    hs = next(s for s in cl.sensors if isinstance(s, HeadingSensor))
    rs = next(s for s in cl.sensors if isinstance(s, RotSensor))
    plain_number(pid.tracking_time, "tracking_time")  # read by math.isfinite below
    vals = {"h": cl.tick, "q_h": hs.q, "rot_gain": rs.gain, "rot_bias": rs.bias,
            "Kp": pid.Kp, "Kd": pid.Kd, "Ki": pid.Ki, "limit": pid.limit,
            "tf_on": float(pid.Tf > 0.0), "band": pid.integral_band, "Ti": pid.gains.Ti,
            "tt_finite": float(math.isfinite(pid.tracking_time)), "Tt": pid.tracking_time,
            "ki_pos": float(pid.Ki > 0.0), "r_d": cl.reference.get("r_d", 0.0)}
    out = [plain_number(vals[k], k) for k in _PARAMS] + actuator_params(acts)
    return np.array(out, dtype=float)


def run(cl: Any, log: Any, limits: tuple[Array, Array]) -> tuple[str, str] | None:
    """Run the ticks of ``cl`` in compiled chunks and fill ``log``.

    Parameters
    ----------
    cl : workbench.sim.engine.ClosedLoop
    log : workbench.sim.engine.RunLog
    limits : tuple of ndarray
        Lower and upper bounds of a physical state (the engine's divergence test).

    Returns
    -------
    tuple of str, or None
        ``(status, message)`` of a complete run; None when the loop is not covered
        (:func:`not_covered`), nothing could be compiled, or the run met a non-finite
        or unphysical value: then nothing was written and the ordinary path must run.
    """
    if not_covered(cl) is not None:
        return None
    plant, n, h = cl.plant, cl.n, cl.tick
    dead, i_delta = actuator_layout(cl)
    fn = _chunk(plant, dead, i_delta)
    if fn is None:
        return None
    pid, obs = cl.controller, cl.observer
    initial = initial_estimate(cl)
    reset_for_run(obs, pid, initial)  # as the Python path resets them
    nx, nu, nw = plant.nx, plant.nu, plant.nw
    D = sum(dead)
    na = nx + 2 * nu + D + len(_SCALARS)
    N = n + 1
    K = CHUNK
    chunks = -(-N // K)
    # per-tick inputs, one row per tick (a column of the chunk's input matrix)
    ni = nw + len(_INPUTS)
    inp = np.zeros((chunks * K, ni))
    inp[:N, :nw] = cl.env.W[:N]
    inp[N:, :nw] = cl.env.W[n]
    col = {name: nw + i for i, name in enumerate(_INPUTS)}
    inp[:N, col["psi_d"]] = cl.psi_d[:N]
    for s, flag, val in ((next(s for s in cl.sensors if isinstance(s, HeadingSensor)),
                          "h_flag", "h_err"),
                         (next(s for s in cl.sensors if isinstance(s, RotSensor)),
                          "r_flag", "r_noise")):
        pairs = s.delivery_ticks(n)
        kd = np.array([q[0] for q in pairs], dtype=np.int64)
        js = np.array([q[1] for q in pairs], dtype=np.int64)
        noise = s.error if isinstance(s, HeadingSensor) else s.white
        inp[kd, col[flag]] = 1.0
        inp[kd, col[val]] = noise[js]
        if flag == "h_flag":
            h_ticks = kd
        else:
            r_ticks = kd
    kc = np.arange(0, N, cl.ctl_period)
    tc = [k * h for k in kc.tolist()]
    dts = [0.0] + [b - a for a, b in zip(tc[:-1], tc[1:], strict=True)]
    memo: dict[float, float] = {}
    try:
        Tf = plain_number(pid.Tf, "Tf")
        p = _params(cl)
    except Uncovered:
        return None  # nothing written yet: the Python path runs the loop
    afs = [0.0 if Tf <= 0.0 or dt <= 0.0 else
           memo.setdefault(dt, -math.expm1(-dt / Tf)) for dt in dts]
    inp[kc, col["ctl"]] = 1.0
    inp[kc[0], col["first"]] = 1.0
    inp[kc, col["dt"]] = dts
    inp[kc, col["af"]] = afs
    acc0, s0 = initial_accumulator(cl, dead, na)
    start = {k: float(initial.get(k, 0.0)) for k in _NAV}  # DirectObserver.reset
    acc0[s0 + _SCALARS.index("est_psi")] = start["psi"]
    acc0[s0 + _SCALARS.index("est_r")] = start["r"]
    out = np.empty((chunks * K, na))
    buf, evaluate = fn.buffer()
    lo, hi = limits
    if not ((cl.x0 >= lo) & (cl.x0 <= hi)).all():
        return None
    report = cl.progress
    buf.set_arg(2, memoryview(p))
    for c in range(chunks):
        a, b = c * K, (c + 1) * K
        buf.set_arg(0, memoryview(acc0 if c == 0 else out[a - 1]))
        buf.set_arg(1, memoryview(inp[a:b]))
        buf.set_res(0, memoryview(out[a:b]))
        evaluate()
        rows = out[a: min(b, n)]  # X[k + 1] of the valid ticks
        xs = rows[:, :nx]
        if not ((xs >= lo) & (xs <= hi)).all():
            return None  # the ordinary path stops the run with its diagnostic
        if report is not None and b < N:
            report.tick(b)
    out = out[:N]
    if not np.isfinite(out[:, nx:]).all():
        return None
    # everything else the direct observer estimates, from the true states (nothing is
    # written into the log before every value is known to be finite)
    X = np.empty((N, nx))
    X[0] = cl.x0
    X[1:N] = out[: n, :nx]
    est_psi = out[:, s0 + _SCALARS.index("est_psi")]
    psi_before = np.concatenate(([initial["psi"]], est_psi[:-1]))
    held: dict[str, list[tuple[int, float]]] = {"x": [], "y": [], "u": []}
    meas: list[tuple[Any, NDArray[np.int64], Array]] = []
    for s in cl.sensors:
        if isinstance(s, HeadingSensor):
            meas.append((s, h_ticks, out[h_ticks, s0 + _SCALARS.index("z_h")][:, None]))
            continue
        if isinstance(s, RotSensor):
            meas.append((s, r_ticks, out[r_ticks, s0 + _SCALARS.index("z_r")][:, None]))
            continue
        pairs = s.delivery_ticks(n)
        kd = np.array([q[0] for q in pairs], dtype=np.int64)
        xrows = X[kd - s.latency].tolist()  # the states as lists, as the Python path reads
        zs = [s.read(j, xr, k - s.latency) for (k, j), xr in zip(pairs, xrows, strict=True)]
        meas.append((s, kd, np.array(zs, dtype=float).reshape(len(pairs), len(s.names))))
        if isinstance(s, GnssSensor):
            for (k, _j), z in zip(pairs, zs, strict=True):
                psi = float(psi_before[k])
                cs, sn = math.cos(psi), math.sin(psi)
                held["x"].append((k, float(z[0]) - (obs.lx * cs - obs.ly * sn)))
                held["y"].append((k, float(z[1]) - (obs.lx * sn + obs.ly * cs)))
        elif isinstance(s, LogSensor):
            held["u"].extend((k, float(z[0])) for (k, _j), z in zip(pairs, zs, strict=True))
    per_tick = {"psi": est_psi, "r": out[:, s0 + _SCALARS.index("est_r")]}
    for name, events in held.items():
        arr = np.full(N, np.nan)
        arr[0] = start[name]
        if events:
            arr[[q[0] for q in events]] = [q[1] for q in events]
        forward_fill(arr)
        per_tick[name] = arr
    outputs = tuple(obs.outputs)
    if not all(np.isfinite(per_tick[nm][kc]).all() for nm in outputs) or not all(
            np.isfinite(vals).all() for _s, _kd, vals in meas):
        return None  # a non-finite estimate: the ordinary path holds the command
    # the log, in the order the ordinary path writes it
    log.X[:N] = X
    for s, kd, vals in meas:
        cols = ([log.new_series(f"meas.{s.channel}")] if len(s.names) == 1 else
                [log.new_series(f"meas.{s.channel}.{nm}") for nm in s.names])
        for c, colv in enumerate(cols):
            colv[kd] = vals[:, c]
    for nm in outputs:
        log.new_series(f"est.{nm}")[kc] = per_tick[nm][kc]
    log.new_series("diag.heading_error")[kc] = out[kc, s0 + _SCALARS.index("e")]
    log.new_series("diag.integrator")[kc] = out[kc, s0 + _SCALARS.index("z")]
    log.U_act[:N] = out[:, nx: nx + nu]
    log.U_cmd[:N] = out[:, nx + nu: nx + 2 * nu]
    _leave_parts(cl, out[-1], s0, per_tick, start, kc, tc)
    log.n_valid = N
    return "ok", ""


def _leave_parts(cl: Any, last: Array, s0: int, per_tick: Mapping[str, Array],
                 start: Mapping[str, float], kc: np.ndarray, tc: list[float]) -> None:
    """Leave the controller, observer and actuators in their state after the last tick."""
    plant, pid = cl.plant, cl.controller
    nx, nu = plant.nx, plant.nu
    S = {name: float(last[s0 + i]) for i, name in enumerate(_SCALARS)}
    cl.actuators.a = last[nx: nx + nu]
    cl.observer.reset({**start, **{name: float(arr[-1]) for name, arr in per_tick.items()}})
    filtered = pid.Tf > 0.0
    # the low-pass factor was last computed for the last positive interval between samples
    steps = [b - a for a, b in zip(tc[:-1], tc[1:], strict=True) if b - a > 0.0]
    pid.restore(z=S["z"], hold=bool(S["hold"]), t=tc[-1],
                psi=float(per_tick["psi"][int(kc[-1])]), e=S["e"],
                command=float(last[nx + nu + plant.input_index("delta")]),
                r_filtered=S["rf"] if filtered else None,
                e_filtered=S["ef"] if filtered else None,
                interval=steps[-1] if filtered and steps else None)
