"""Frequency analysis for autopilot design (through python-control).

- :func:`pid_by_pole_placement`: PID heading autopilot for a first-order Nomoto
  model, the formulas of T. I. Fossen, *Handbook of Marine Craft Hydrodynamics
  and Motion Control*, 2nd ed. (Wiley 2021), Section 15.3 (PID pole placement
  for the Nomoto model; also Sec. 16.3 "autopilots" in the 1st ed.).
- :func:`heading_plant`, :func:`pid_controller`, :func:`loop_transfer`: the
  open loop L(s) = C(s) G_psi(s), with G_psi = G_r(s)/s (heading over rudder).
- :func:`bode_data`, :func:`margins`, :func:`root_locus`: Bode data, gain and
  phase margins, closed-loop poles versus a loop gain.

Sign convention: the autopilot commands delta = -(Kp e + Kd r + Ki int e) with
e = psi - psi_d (wrapped), so in the loop-transfer form C(s) = Kp + Ki/s + Kd s
acts on -e (unity negative feedback).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from plants.errors import InputError

__all__ = [
    "PIDGains",
    "pid_by_pole_placement",
    "natural_frequency_from_bandwidth",
    "heading_plant",
    "pid_controller",
    "loop_transfer",
    "closed_loop",
    "bode_data",
    "margins",
    "root_locus",
]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PIDGains:
    """PID heading-autopilot gains, delta = -(Kp e + Kd r + Ki int e).

    Attributes
    ----------
    Kp : float
        Proportional gain, rad rudder per rad heading error.
    Kd : float
        Derivative gain, s (rad rudder per rad/s yaw rate).
    Ki : float
        Integral gain, 1/s.
    wn, zeta : float
        Design natural frequency (rad/s) and relative damping.
    """

    Kp: float
    Kd: float
    Ki: float
    wn: float
    zeta: float

    def as_dict(self) -> dict[str, float]:
        """The gains and design values by name."""
        return {"Kp": self.Kp, "Kd": self.Kd, "Ki": self.Ki, "wn": self.wn, "zeta": self.zeta}


def _finite(name: str, value: float, positive: bool = False, nonzero: bool = False) -> float:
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


def pid_by_pole_placement(
    K: float, T: float, wn: float, zeta: float, integral_ratio: float = 0.1,
    exact: bool = False,
) -> PIDGains:
    """PID heading gains for T r' + r = K delta by pole placement.

    Fossen (2021), Section 15.3: writing the Nomoto model as a mass-damper
    system m psi'' + d psi' = delta with m = T/K, d = 1/K, the PD part places
    the closed-loop poles at s^2 + 2 zeta wn s + wn^2 and the integral action is
    ten times slower:

        Kp = m wn^2 = T wn^2 / K,
        Kd = 2 zeta wn m - d = (2 zeta wn T - 1) / K,
        Ki = (wn / 10) Kp = wn^3 T / (10 K).

    With ``exact=True`` the third pole is placed exactly at
    -p = -integral_ratio * wn as well: matching
    T s^3 + (1 + K Kd) s^2 + K Kp s + K Ki = T (s^2 + 2 zeta wn s + wn^2)(s + p)
    gives Kd = (T (2 zeta wn + p) - 1)/K, Kp = T (wn^2 + 2 zeta wn p)/K,
    Ki = T wn^2 p/K.

    Parameters
    ----------
    K : float
        Nomoto gain, 1/s (negative with T < 0 for a course-unstable ship).
    T : float
        Nomoto time constant, s.
    wn : float
        Closed-loop natural frequency, rad/s.
    zeta : float
        Relative damping (typically 0.8-1).
    integral_ratio : float
        p / wn for the integral pole (Fossen's rule: 0.1).
    exact : bool
        Place all three poles exactly (see above).

    Returns
    -------
    PIDGains

    Raises
    ------
    InputError
        Non-finite or zero K, non-finite T, wn <= 0 or zeta <= 0.
    """
    K = _finite("K", K, nonzero=True)
    T = _finite("T", T, nonzero=True)
    wn = _finite("wn", wn, positive=True)
    zeta = _finite("zeta", zeta, positive=True)
    ratio = _finite("integral_ratio", integral_ratio, positive=True)
    if exact:
        p = ratio * wn
        Kd = (T * (2 * zeta * wn + p) - 1.0) / K
        Kp = T * (wn**2 + 2 * zeta * wn * p) / K
        Ki = T * wn**2 * p / K
    else:
        Kp = T * wn**2 / K
        Kd = (2 * zeta * wn * T - 1.0) / K
        Ki = ratio * wn * Kp
    return PIDGains(Kp, Kd, Ki, wn, zeta)


def heading_plant(G_r: control.TransferFunction | control.StateSpace) -> control.TransferFunction:
    """Heading over rudder G_psi(s) = G_r(s)/s from a yaw-rate transfer function."""
    G = control.tf(G_r) if isinstance(G_r, control.StateSpace) else G_r
    s = control.tf("s")
    return control.tf(G / s, inputs="delta", outputs="psi")


def pid_controller(gains: PIDGains, Tf: float = 0.0) -> control.TransferFunction:
    """C(s) = Kp + Ki/s + Kd s/(Tf s + 1) (Tf = 0: ideal derivative), rad/rad."""
    s = control.tf("s")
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
    """Unity negative feedback L/(1 + L) (heading reference to heading)."""
    return control.feedback(L, 1)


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
        unwrapped].
    """
    if omega is None:
        p = np.abs(np.concatenate([np.atleast_1d(L.poles()), np.atleast_1d(L.zeros())]))
        p = p[p > 0]
        lo = 0.01 * p.min() if p.size else 1e-4
        hi = 100 * p.max() if p.size else 10.0
        omega = np.logspace(np.log10(lo), np.log10(hi), 500)
    w = np.asarray(omega, dtype=float)
    resp = L(1j * w)
    resp = np.asarray(resp).reshape(-1)
    mag = np.abs(resp)
    phase = np.degrees(np.unwrap(np.angle(resp)))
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
