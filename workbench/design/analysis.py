"""Frequency analysis for autopilot design (through python-control).

The gains come from the one PID design, :func:`controllers.pid.pole_placement`
(T. I. Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd
ed., Wiley 2021, Sec. 15.3).

The controller as implemented (:class:`controllers.pid.PIDStructure`, the
``structure`` of every heading/course controller):

- :func:`controller_model`: the law as a linear system from (psi_ref, psi, r)
  to the rudder command, continuous or exactly as the controller computes it
  at its sample time (explicit-Euler reference model, exact first-order
  filters, forward-Euler integrator);
- :func:`heading_closed_loop`: with a linear plant G_r (rudder to yaw rate),
  the closed loop from psi_ref to (psi, r, delta): derivative on the measured
  yaw rate, reference model, rate feed-forward, filters; in discrete time the
  plant is sampled with a zero-order hold at the controller's rate; an
  optional rudder lag and dead time;
- :func:`heading_loop`: the loop broken at the rudder, L = C_psi G_psi + C_r G_r,
  for :func:`margins` and :func:`bode_data`;
- :func:`heading_step_prediction`: the linear prediction of a heading change for
  a plant at its straight run, linearised on the side of the turn;
  :func:`step_peak`: peak time and overshoot of a step response.

The textbook forms :func:`pid_controller`, :func:`loop_transfer` and
:func:`closed_loop` put the derivative on the error (unity feedback, C(s) =
Kp + Ki/s + Kd s on psi_ref - psi): the same loop, but a set-point step then
kicks the rudder through Kd s, which none of the workbench's controllers do.
:func:`bode_data`, :func:`margins`, :func:`root_locus`: Bode data, gain and
phase margins, closed-loop poles versus a loop gain.

Sign convention: the autopilot commands delta = -(Kp e + Kd r + Ki int e) with
e = psi - psi_d (wrapped), so in the loop-transfer form C(s) = Kp + Ki/s + Kd s
acts on -e (unity negative feedback).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from controllers.pid import PIDGains, PIDStructure
from plants.core import check_number
from plants.errors import InputError

__all__ = [
    "natural_frequency_from_bandwidth",
    "controller_model",
    "heading_closed_loop",
    "heading_loop",
    "heading_step_prediction",
    "step_peak",
    "heading_plant",
    "pid_controller",
    "loop_transfer",
    "closed_loop",
    "bode_data",
    "margins",
    "root_locus",
]

Array = NDArray[np.float64]


def _finite(name: str, value: float, positive: bool = False, nonzero: bool = False) -> float:
    check_number(value, name)  # a bool, a string or an array is refused, never converted
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0) or (nonzero and v == 0):
        want = "> 0" if positive else ("non-zero" if nonzero else "finite")
        raise InputError(f"{name} = {value!r}: expected a finite number {want}")
    return v


def natural_frequency_from_bandwidth(wb: float, zeta: float) -> float:
    """wn from the closed-loop bandwidth wb of a 2nd-order system (Fossen 2021, Sec. 15.3).

    wn = wb / sqrt(1 - 2 zeta^2 + sqrt(4 zeta^4 - 4 zeta^2 + 2)), rad/s.
    """
    wb = _finite("wb", wb, positive=True)
    z = _finite("zeta", zeta, positive=True)
    return wb / math.sqrt(1 - 2 * z**2 + math.sqrt(4 * z**4 - 4 * z**2 + 2))


def heading_plant(G_r: control.TransferFunction | control.StateSpace) -> control.TransferFunction:
    """Heading over rudder G_psi(s) = G_r(s)/s from a yaw-rate transfer function."""
    _check_siso(G_r, "G_r")
    G = control.tf(G_r) if isinstance(G_r, control.StateSpace) else G_r
    s = control.tf("s")
    return control.tf(G / s, inputs="delta", outputs="psi")


def pid_controller(gains: PIDGains, Tf: float = 0.0) -> control.TransferFunction:
    """C(s) = Kp + Ki/s + Kd s/(Tf s + 1) (Tf = 0: ideal derivative), rad/rad."""
    if not all(hasattr(gains, k) for k in ("Kp", "Ki", "Kd")):
        raise InputError(f"gains = {gains!r:.60}: expected PIDGains (Kp, Ki, Kd), e.g. "
                         "workbench.pole_placement(K, T, wn)")
    s = control.tf("s")
    check_number(Tf, "Tf", "s")
    Tf = float(Tf)
    if Tf < 0 or not math.isfinite(Tf):
        raise InputError(f"Tf = {Tf!r} s: expected a finite number >= 0")
    C = gains.Kp + gains.Ki / s + gains.Kd * s / (Tf * s + 1)
    return control.tf(C, inputs="e", outputs="delta")


def loop_transfer(
    G_r: control.TransferFunction | control.StateSpace, gains: PIDGains, Tf: float = 0.0
) -> control.TransferFunction:
    """Open loop L(s) = C(s) G_r(s)/s of the heading autopilot."""
    return control.minreal(pid_controller(gains, Tf) * heading_plant(G_r), verbose=False)


def closed_loop(L: control.TransferFunction) -> control.TransferFunction:
    """Unity negative feedback L/(1 + L) (heading reference to heading).

    With ``L`` from :func:`loop_transfer` this is the textbook loop with the derivative
    on the error; for the workbench's controllers (derivative on the measured yaw rate,
    reference model) use :func:`heading_closed_loop`.
    """
    _check_siso(L)
    return control.feedback(L, 1)


def _check_siso(L: Any, argument: str = "L") -> None:
    """Raise :class:`InputError` unless ``L`` is a SISO ``control`` linear system."""
    if not isinstance(L, control.LTI):
        raise InputError(f"{argument} = {type(L).__name__} object {L!r:.60}: expected a "
                         "control.TransferFunction or control.StateSpace")
    if (L.ninputs, L.noutputs) != (1, 1):
        raise InputError(f"{argument}: {L.ninputs} input(s), {L.noutputs} output(s); expected "
                         "a SISO loop (select one channel, e.g. sys[output, input])")


def bode_data(
    L: control.TransferFunction | control.StateSpace, omega: ArrayLike | None = None
) -> dict[str, Array]:
    """Magnitude, phase and frequency of L(j omega).

    Parameters
    ----------
    L : LTI system (SISO)
    omega : array_like, optional
        Frequencies, rad/s (default: 500 log-spaced points around the poles).

    Returns
    -------
    dict
        ``omega`` [rad/s], ``mag`` (absolute), ``mag_db`` [dB], ``phase_deg`` [deg,
        unwrapped: continuous in frequency, on the branch that puts the phase at
        the gain crossover in (-360, 0] deg, so the phase margin reads against the
        -180 deg line; without a crossover in ``omega``, the branch of the median].
    """
    _check_siso(L)
    if omega is None:
        p = np.abs(np.concatenate([np.atleast_1d(L.poles()), np.atleast_1d(L.zeros())]))
        p = p[p > 0]
        lo = 0.01 * p.min() if p.size else 1e-4
        hi = 100 * p.max() if p.size else 10.0
        omega = np.logspace(np.log10(lo), np.log10(hi), 500)
    try:
        w = np.asarray(omega, dtype=float)
    except (TypeError, ValueError):
        w = np.array([math.nan])
    if w.ndim != 1 or w.size == 0 or not (np.isfinite(w).all() and (w > 0).all()):
        raise InputError(f"omega = {omega!r:.80}: expected a 1-D array of finite frequencies "
                         "> 0, rad/s")
    resp = L(1j * w)
    resp = np.asarray(resp).reshape(-1)
    mag = np.abs(resp)
    phase = np.degrees(np.unwrap(np.angle(resp)))
    cross = np.nonzero(np.diff(np.sign(mag - 1.0)) != 0)[0]
    at = float(phase[cross[0]]) if cross.size else float(np.median(phase))
    phase = phase - 360.0 * np.ceil(at / 360.0)  # the branch with `at` in (-360, 0]
    return {"omega": w, "mag": mag, "mag_db": 20 * np.log10(mag), "phase_deg": phase}


def margins(L: control.TransferFunction | control.StateSpace) -> dict[str, float]:
    """Gain and phase margins of the loop ``L`` (python-control ``stability_margins``).

    Returns
    -------
    dict
        ``gain_margin`` (absolute; inf if the phase never crosses -180 deg),
        ``gain_margin_db``, ``phase_margin_deg``, ``w_phase_crossover`` and
        ``w_gain_crossover`` [rad/s], ``closed_loop_stable``.
    """
    _check_siso(L)
    gm, pm, _, wpc, wgc, _ = control.stability_margins(L)
    cl = closed_loop(L)
    stable = bool(np.all(np.real(cl.poles()) < 0))
    gm = float(gm)
    return {
        "gain_margin": gm,
        "gain_margin_db": 20 * math.log10(gm) if gm > 0 and math.isfinite(gm) else math.inf,
        "phase_margin_deg": float(pm),
        "w_phase_crossover": float(wpc),
        "w_gain_crossover": float(wgc),
        "closed_loop_stable": stable,
    }


def root_locus(L: control.TransferFunction, gains: Sequence[float] | ArrayLike) -> NDArray:
    """Closed-loop poles of 1 + k L(s) = 0 for each loop gain k.

    Computed as the roots of den(s) + k num(s) (no plotting).

    Parameters
    ----------
    L : control.TransferFunction (SISO)
    gains : array_like
        Loop-gain multipliers k (k = 1 is the design).

    Returns
    -------
    ndarray of complex, shape (len(gains), n)
        Poles sorted by real part for each k, 1/s.
    """
    num = np.asarray(L.num[0][0], dtype=float)
    den = np.asarray(L.den[0][0], dtype=float)
    n = den.size - 1
    num = np.concatenate([np.zeros(den.size - num.size), num]) if num.size < den.size else num
    out = np.empty((len(np.atleast_1d(gains)), n), dtype=complex)
    for i, k in enumerate(np.atleast_1d(np.asarray(gains, dtype=float))):
        r = np.roots(den + k * num)
        out[i] = np.sort_complex(r) if r.size == n else np.nan
    return out


# ----------------------------------------------------------------------------- as implemented
def _signal_rows(st: PIDStructure, discrete: bool) -> tuple[list[str], Array, Array, Array]:
    """State names, next-state/derivative rows, output row of the law (module docstring).

    Rows are over ``[states..., psi_ref, psi, r]``. Continuous: ``x' = A x + B w``,
    ``delta = C x + D w``. Discrete (period h, state = the values of the last
    sample): ``x[k+1] = A x[k] + B w[k]``, ``delta[k] = C x[k] + D w[k]``.
    """
    g = st.gains
    h = float(st.sample_time)
    names: list[str] = []
    if st.reference_wn is not None:
        names += ["psi_d", "r_d", "r_d_dot"]
    if st.measurement_filter_T > 0:
        names += ["e_f", "r_f"]
    names.append("z")
    if st.command_filter_T > 0:
        names.append("delta_f")
    n = len(names)
    m = n + 3
    iw = {"psi_ref": n, "psi": n + 1, "r": n + 2}

    def unit(j: int) -> Array:
        v = np.zeros(m)
        v[j] = 1.0
        return v

    nxt = {k: unit(names.index(k)) for k in names}  # discrete: next state; cont.: derivative
    if not discrete:
        nxt = {k: np.zeros(m) for k in names}
    # reference model: current psi_d, r_d, r_d'
    if st.reference_wn is not None:
        wr, zr = float(st.reference_wn), float(st.reference_zeta)
        Ar = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0],
                       [-wr**3, -(2 * zr + 1) * wr**2, -(2 * zr + 1) * wr]])
        br = np.array([0.0, 0.0, wr**3])
        ir = [names.index(k) for k in ("psi_d", "r_d", "r_d_dot")]
        rows = np.zeros((3, m))
        if discrete:
            ns = max(1, math.ceil(h / st.reference_substep - 1e-9))  # as the controller
            M = np.eye(3) + (h / ns) * Ar
            mb = (h / ns) * br
            Mn, G = np.eye(3), np.zeros(3)
            for _ in range(ns):
                Mn, G = M @ Mn, M @ G + mb
            rows[:, ir] = Mn
            rows[:, iw["psi_ref"]] = G
            for j, k in enumerate(("psi_d", "r_d", "r_d_dot")):
                nxt[k] = rows[j].copy()
        else:
            rows[:, ir] = np.eye(3)
            for j, k in enumerate(("psi_d", "r_d", "r_d_dot")):
                d = np.zeros(m)
                d[ir] = Ar[j]
                d[iw["psi_ref"]] = br[j]
                nxt[k] = d
        psi_d, r_d, a_d = rows
    else:
        psi_d, r_d, a_d = unit(iw["psi_ref"]), np.zeros(m), np.zeros(m)
    e = unit(iw["psi"]) - psi_d
    r = unit(iw["r"])
    # measurement filter on e and r
    if st.measurement_filter_T > 0:
        Tm = float(st.measurement_filter_T)
        ie, irf = names.index("e_f"), names.index("r_f")
        if discrete:
            a = -math.expm1(-h / Tm)
            e_f = (1 - a) * unit(ie) + a * e
            r_f = (1 - a) * unit(irf) + a * r
            nxt["e_f"], nxt["r_f"] = e_f, r_f
        else:
            e_f, r_f = unit(ie), unit(irf)
            nxt["e_f"], nxt["r_f"] = (e - e_f) / Tm, (r - r_f) / Tm
    else:
        e_f, r_f = e, r
    iz = names.index("z")
    nxt["z"] = (unit(iz) + h * e_f) if discrete else e_f
    u = -(g.Kp * e_f + g.Kd * (r_f - r_d) + g.Ki * unit(iz))
    if st.feedforward:
        if not g.has_model:
            raise InputError("the structure has feedforward but its gains have no Nomoto K, T")
        u = u + (g.T * a_d + r_d) / g.K
    if st.command_filter_T > 0:
        Tc = float(st.command_filter_T)
        ic = names.index("delta_f")
        if discrete:
            a = -math.expm1(-h / Tc)
            out = (1 - a) * unit(ic) + a * u
            nxt["delta_f"] = out
        else:
            out = unit(ic)
            nxt["delta_f"] = (u - out) / Tc
    else:
        out = u
    AB = np.array([nxt[k] for k in names]).reshape(n, m)
    return names, AB[:, :n], AB[:, n:], out


def controller_model(structure: PIDStructure, discrete: bool = False) -> control.StateSpace:
    """The heading/course law as implemented, as a linear system.

    Parameters
    ----------
    structure : PIDStructure
        ``controller.structure`` of a heading/course controller.
    discrete : bool, optional
        False: continuous time. True: the difference equations the controller
        executes every ``structure.sample_time`` seconds.

    Returns
    -------
    control.StateSpace
        Inputs ``psi_ref``, ``psi``, ``r`` (rad, rad/s), output ``delta`` (rad).
    """
    if not isinstance(structure, PIDStructure):
        raise InputError(f"structure = {structure!r}: expected a PIDStructure "
                         "(the .structure of a heading/course controller)")
    names, A, B, out = _signal_rows(structure, discrete)
    n = len(names)
    dt = float(structure.sample_time) if discrete else 0
    return control.ss(A, B, out[:n].reshape(1, n), out[n:].reshape(1, 3), dt, states=names,
                      inputs=["psi_ref", "psi", "r"], outputs=["delta"], name="controller")


def _siso_ss(G_r: Any) -> tuple[Array, Array, Array]:
    if not isinstance(G_r, control.LTI):
        _check_siso(G_r, "G_r")  # raises, naming what was given
    G = G_r if isinstance(G_r, control.StateSpace) else control.ss(G_r)
    if G.ninputs != 1 or G.noutputs != 1:
        raise InputError(f"G_r: expected a SISO system (rudder to yaw rate), got "
                         f"{G.ninputs} inputs and {G.noutputs} outputs")
    if G.isdtime(strict=True):
        raise InputError("G_r: expected a continuous-time system")
    if np.any(np.asarray(G.D) != 0):
        raise InputError("G_r: expected a strictly proper system (D = 0)")
    return np.asarray(G.A, float), np.asarray(G.B, float), np.asarray(G.C, float)


def _heading_plant_ss(G_r: Any, rudder_lag: float, dead_time: float, pade_order: int,
                      h: float | None) -> control.StateSpace:
    """Plant with psi, rudder lag and (continuous) Pade dead time: delta_c -> (psi, r)."""
    A, B, C = _siso_ss(G_r)
    n = A.shape[0]
    Aa = np.zeros((n + 1, n + 1))
    Aa[:n, :n] = A
    Aa[n, :n] = C[0]
    Ba = np.vstack([B, np.zeros((1, 1))])
    Ca = np.zeros((2, n + 1))
    Ca[0, n] = 1.0
    Ca[1, :n] = C[0]
    P = control.ss(Aa, Ba, Ca, np.zeros((2, 1)), inputs=["delta"], outputs=["psi", "r"])
    check_number(rudder_lag, "rudder_lag", "s")
    lag = float(rudder_lag)
    if not math.isfinite(lag) or lag < 0:
        raise InputError(f"rudder_lag = {rudder_lag!r} s: expected a finite number >= 0")
    if lag > 0:
        P = P * control.ss([[-1.0 / lag]], [[1.0 / lag]], [[1.0]], [[0.0]])
    check_number(dead_time, "dead_time", "s")
    d = float(dead_time)
    if not math.isfinite(d) or d < 0:
        raise InputError(f"dead_time = {dead_time!r} s: expected a finite number >= 0")
    if d > 0 and h is None:
        num, den = control.pade(d, int(pade_order))
        P = P * control.ss(control.tf(num, den))
    return P


def heading_closed_loop(
    G_r: Any, structure: PIDStructure, *, discrete: bool = False, rudder_lag: float = 0.0,
    dead_time: float = 0.0, pade_order: int = 3,
) -> control.StateSpace:
    """Closed loop of a linear ship and a heading/course controller as implemented.

    Parameters
    ----------
    G_r : control.StateSpace or TransferFunction
        Rudder (rad) to yaw rate (rad/s), continuous, strictly proper, e.g.
        ``linearize(plant, op, states=dynamic_states(plant), inputs=["delta"],
        outputs=["r"])``; the heading is its integral.
    structure : PIDStructure
        ``controller.structure``.
    discrete : bool, optional
        True: the plant sampled with a zero-order hold at ``structure.sample_time``
        and the controller's own difference equations (:func:`controller_model`).
    rudder_lag : float, optional
        First-order steering-gear time constant, s.
    dead_time : float, optional
        Command dead time, s (continuous: Pade approximant of ``pade_order``;
        discrete: an exact shift, a multiple of the sample time).
    pade_order : int, optional

    Returns
    -------
    control.StateSpace
        Input ``psi_ref`` (rad), outputs ``psi`` (rad), ``r`` (rad/s), ``delta`` (rad,
        the command); continuous or with ``dt = sample_time``.
    """
    h = float(structure.sample_time) if discrete else None
    P = _heading_plant_ss(G_r, rudder_lag, dead_time, pade_order, h)
    if discrete:
        P = control.sample_system(P, h, method="zoh")
        nd = round(float(dead_time) / h)
        if abs(nd * h - float(dead_time)) > 1e-9 * max(1.0, float(dead_time)):
            raise InputError(f"dead_time = {dead_time!r} s: expected a multiple of the sample "
                             f"time {h!r} s in discrete time")
        if nd > 0:
            Ad = np.diag(np.ones(nd - 1), -1)
            Bd = np.zeros((nd, 1))
            Bd[0, 0] = 1.0
            Cd = np.zeros((1, nd))
            Cd[0, -1] = 1.0
            P = P * control.ss(Ad, Bd, Cd, np.zeros((1, 1)), h)
    Ccl = controller_model(structure, discrete)
    Ap, Bp, Cp = (np.asarray(P.A, float), np.asarray(P.B, float), np.asarray(P.C, float))
    Ac, Bc, Cc, Dc = (np.asarray(M, float) for M in (Ccl.A, Ccl.B, Ccl.C, Ccl.D))
    npl, nc = Ap.shape[0], Ac.shape[0]
    # controller inputs w = [psi_ref, psi, r] = E psi_ref + F x_p
    E = np.array([[1.0], [0.0], [0.0]])
    F = np.vstack([np.zeros((1, npl)), Cp])
    # delta = Cc x_c + Dc (E psi_ref + F x_p)
    Kx_p, Kx_c, Kref = Dc @ F, Cc, Dc @ E
    A = np.block([[Ap + Bp @ Kx_p, Bp @ Kx_c], [Bc @ F, Ac]])
    B = np.vstack([Bp @ Kref, Bc @ E])
    C = np.vstack([np.hstack([Cp, np.zeros((2, nc))]), np.hstack([Kx_p, Kx_c])])
    D = np.vstack([np.zeros((2, 1)), Kref])
    dt = h if discrete else 0
    return control.ss(A, B, C, D, dt, inputs=["psi_ref"], outputs=["psi", "r", "delta"],
                      name="heading_closed_loop")


def heading_loop(G_r: Any, structure: PIDStructure, *, rudder_lag: float = 0.0,
                 dead_time: float = 0.0, pade_order: int = 3) -> control.StateSpace:
    """The loop broken at the rudder, L(s) = C_psi(s) G_psi(s) + C_r(s) G_r(s).

    With ``delta = -(C_psi psi + C_r r)`` the feedback part of the controller
    (reference input at zero), ``1 + L`` is the return difference: the margins
    of :func:`margins` are those of the loop as implemented (filters, command
    filter, rudder lag and dead time included; continuous time).

    Parameters
    ----------
    G_r : control.StateSpace or TransferFunction
        Rudder (rad) to yaw rate (rad/s), as :func:`heading_closed_loop`.
    structure : PIDStructure
        ``controller.structure``.
    rudder_lag : float, optional
        Steering-gear time constant, s.
    dead_time : float, optional
        Command dead time, s (Pade approximant).
    pade_order : int, optional

    Returns
    -------
    control.StateSpace
        SISO, rudder command to minus the controller's response, rad/rad.
    """
    P = _heading_plant_ss(G_r, rudder_lag, dead_time, pade_order, None)
    Cc = controller_model(structure, False)
    fb = control.ss(Cc.A, np.asarray(Cc.B)[:, 1:], -np.asarray(Cc.C), -np.asarray(Cc.D)[:, 1:])
    return control.ss(fb * P, inputs="delta", outputs="L")


def heading_step_prediction(
    plant: Any, structure: PIDStructure, amplitude: float, t: ArrayLike, *,
    op: Any = None, kink: str | None = None, discrete: bool = False,
    rudder_lag: float = 0.0, dead_time: float = 0.0,
) -> dict[str, Any]:
    """Linear prediction of a heading change from a straight run.

    The plant is linearised (dynamic states, rudder input) at ``op`` with the
    kink policy of the turn's side (``"starboard"`` for ``amplitude > 0``,
    ``"port"`` otherwise, unless ``kink`` says; see
    :func:`workbench.design.linearize.linearize`) and closed with the controller
    as implemented (:func:`heading_closed_loop`).

    Parameters
    ----------
    plant : Plant
    structure : PIDStructure
        ``controller.structure``.
    amplitude : float
        Heading change, rad (a step of the set-point at t = 0).
    t : array_like
        Times from the step, s (increasing, from 0; in discrete time the samples
        are at multiples of the sample time and psi, r are interpolated between
        them).
    op : OperatingPoint, optional
        Default: the straight run at service speed.
    kink : str, optional
        Override of the kink policy.
    discrete : bool, optional
        Sampled prediction, as :func:`heading_closed_loop`.
    rudder_lag : float, optional
        Steering-gear time constant, s.
    dead_time : float, optional
        Command dead time, s.

    Returns
    -------
    dict
        ``t`` (s), ``psi`` (rad, change), ``r`` (rad/s), ``delta`` (rad, command change),
        ``kink`` (policy used), ``closed_loop`` (the system), ``within_limits`` (the
        predicted command stays below ``structure.limit``, the error to the reference
        model's output within the integral band and that output's rate below its rate
        limit: the prediction is self-consistent; the steering gear's rate is not checked).
    """
    from workbench.design.linearize import dynamic_states, linearize, straight_run

    check_number(amplitude, "amplitude", "rad")
    amp = float(amplitude)
    if not math.isfinite(amp) or amp == 0.0:
        raise InputError(f"amplitude = {amplitude!r} rad: expected a finite non-zero number")
    policy = kink if kink is not None else ("starboard" if amp > 0 else "port")
    if op is None:
        op = straight_run(plant)
    G = linearize(plant, op, states=dynamic_states(plant), inputs=["delta"], outputs=["r"],
                  kinks=policy)
    cl = heading_closed_loop(G, structure, discrete=discrete, rudder_lag=rudder_lag,
                             dead_time=dead_time)
    tt = np.asarray(t, dtype=float)
    if tt.ndim != 1 or tt.size < 2 or not np.all(np.diff(tt) > 0):
        raise InputError("t: expected an increasing 1-D array of at least 2 times, s")
    if discrete:
        h = float(structure.sample_time)
        tk = np.arange(0.0, tt[-1] + h, h)
        yk = np.asarray(control.forced_response(cl, tk, amp * np.ones_like(tk)).outputs)
        # psi and r between samples: linear interpolation; the command is held (ZOH)
        idx = np.clip(np.searchsorted(tk, tt + 1e-9 * h, side="right") - 1, 0, tk.size - 1)
        y = np.vstack([np.interp(tt, tk, yk[0]), np.interp(tt, tk, yk[1]), yk[2][idx]])
    else:
        y = np.asarray(control.forced_response(cl, tt, amp * np.ones_like(tt)).outputs)
    if structure.reference_wn is None:
        psi_d = amp * np.ones_like(tt)
    else:
        wr, zr = float(structure.reference_wn), float(structure.reference_zeta)
        R = control.tf([wr**3], np.polymul([1.0, wr], [1.0, 2 * zr * wr, wr**2]))
        psi_d = np.asarray(control.forced_response(R, tt, amp * np.ones_like(tt)).outputs)
    linear = bool(np.max(np.abs(y[2])) < structure.limit
                  and np.max(np.abs(y[0] - psi_d)) < structure.integral_band
                  and np.max(np.abs(np.gradient(psi_d, tt))) < structure.reference_rate_max)
    return {"t": tt, "psi": y[0], "r": y[1], "delta": y[2], "kink": policy, "closed_loop": cl,
            "within_limits": linear}


def step_peak(t: ArrayLike, y: ArrayLike, target: float) -> dict[str, float]:
    """Peak time and overshoot of a step response towards ``target`` (either sign).

    Parameters
    ----------
    t, y : array_like
        Times (s) and response (any unit), same length.
    target : float
        The step's final value (non-zero), same unit as ``y``.

    Returns
    -------
    dict
        ``peak_time`` (s, time of the largest excursion in the step's direction),
        ``peak`` (value there), ``overshoot`` (``peak - target`` in the step's
        direction, >= 0 means beyond), ``overshoot_fraction`` (of ``|target|``).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 10, 1001)
    >>> d = step_peak(t, 1 - np.exp(-t) * np.cos(2 * t), 1.0)
    >>> round(d["peak_time"], 2), round(d["overshoot"], 3)
    (1.34, 0.234)
    """
    try:
        tt, yy = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
        tgt = float(target)
    except (TypeError, ValueError):
        raise InputError(f"t = {t!r:.40}, y = {y!r:.40}, target = {target!r:.40}: expected "
                         "arrays of numbers and a number") from None
    if tt.shape != yy.shape or tt.ndim != 1 or tt.size == 0:
        raise InputError(f"t, y: expected 1-D arrays of one length, got {tt.shape}, {yy.shape}")
    if not (np.isfinite(tt).all() and np.isfinite(yy).all()):
        raise InputError("t, y: non-finite values; expected a finite step response")
    if not math.isfinite(tgt) or tgt == 0.0:
        raise InputError(f"target = {target!r}: expected a finite non-zero number")
    sgn = 1.0 if tgt > 0 else -1.0
    k = int(np.argmax(sgn * yy))
    over = sgn * (yy[k] - tgt)
    return {"peak_time": float(tt[k]), "peak": float(yy[k]), "overshoot": float(over),
            "overshoot_fraction": float(over / abs(tgt))}
