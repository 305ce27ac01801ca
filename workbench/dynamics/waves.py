"""Irregular waves: spectra, directional spreading, seeded realisations, ship responses.

Spectra (omega in rad/s, S in m^2 s)
------------------------------------
- Two-parameter Pierson-Moskowitz (Bretschneider / ITTC / modified PM), the form
  S = A omega^-5 exp(-B omega^-4) with A = (5/16) Hs^2 wp^4 and B = (5/4) wp^4,
  wp = 2 pi / Tp. Then m0 = A/(4B) = Hs^2/16 and the peak is at wp exactly. This is
  the ITTC (1978) spectrum written in the peak period (ITTC in T1: A = 173 Hs^2/T1^4,
  B = 691/T1^4, the same curve with T1 = 0.772 Tp); T. I. Fossen, Handbook of
  Marine Craft Hydrodynamics and Motion Control, 2nd ed., Wiley (2021), Sec. 10.2.
- JONSWAP (DNV-RP-C205, Sec. 3.5.5): S_J = A_g S_PM gamma^exp(-(w - wp)^2 /
  (2 sigma^2 wp^2)), sigma = 0.07 for w <= wp and 0.09 above, A_g = 1 - 0.287 ln gamma
  (the normalising factor that keeps 4 sqrt(m0) = Hs within about 1 % for
  gamma in [1, 7]).

Directional spreading
---------------------
cos-2s: D(theta) = 2^(2s-1) s! (s-1)! / (pi (2s-1)!) cos^(2s)(theta - theta0) for
|theta - theta0| <= pi/2 (zero outside), s = 1, 2, ...; s = 1 is Fossen's
(2/pi) cos^2 (Fossen 2021 Sec. 10.2; DNV-RP-C205 Sec. 3.5.8 writes it cos^n with
n = 2s). On the discrete direction bins the weights are normalised to sum to
one, so the realisation keeps m0 exactly.

Realisation
-----------
Double summation (Fossen 2021 Eq. 10.83): zeta(x, y, t) = sum_ij a_ij cos(w_ij t -
k_ij (x cos chi_j + y sin chi_j) + eps_ij), a_ij = sqrt(2 S(w_i) D(theta_j) dw dtheta),
random phases and, to avoid a repeating record, a random frequency inside each
frequency bin per component; deep water, k = w^2/g. ``direction`` is where the
waves come FROM (clockwise from north, like the wind); they travel TOWARDS
chi = direction + pi.

First-order (wave-frequency) motion of a 3-DOF ship
----------------------------------------------------
Horizontal-plane motions have no restoring, and for waves longer than the beam
the body moves with the water it displaces (the long-wave approximation of the
wave exciting force, F = (rho V + A) u', in which the body acceleration equals the
water particle acceleration when m = rho V: J. N. Newman, Marine Hydrodynamics,
MIT Press 1977, Sec. 6.17; O. M. Faltinsen, Sea Loads on Ships and Offshore
Structures, Cambridge 1990, Ch. 3). We apply it section by section to a
wall-sided, uniform-section hull of length L and draft T and fit a rigid-body
surge, sway and yaw to the horizontal water-particle displacement (amplitude
zeta_a e^(kz) at depth z, averaged over the draft: G = (1 - e^(-kT)) / (kT)) along
the length. With beta = chi - psi the wave travel direction relative to the bow
(0 following, pi head) and q = k L cos(beta) / 2, for one component of phase phi
at the origin (the ship's position, so the phase runs at the encounter
frequency):

    x_w = a G cos(beta) sinc(q) sin(phi)       (surge, body x)
    y_w = a G sin(beta) sinc(q) sin(phi)       (sway, body y)
    psi_w = -a G sin(beta) k cos(beta) F(q) cos(phi),  F(q) = 3 (sin q - q cos q) / q^3

(sinc(q) = sin q / q; F -> 1 as q -> 0, i.e. long waves turn the ship with the
orbital velocity field; psi_w is the least-squares rigid rotation, which is the
yaw moment balance of a uniform mass distribution). These are our derivation
from the cited approximation (stated assumptions: deep water, no resonance or
radiation damping, no roll coupling, beam averaging neglected, forward speed
only through the encounter phase); they are not an RAO database.

Second-order drift loads
------------------------
Mean drift in a regular wave of amplitude a: the wall-sided short-wave formula
(Faltinsen 1990, Ch. 5): F = (1/2) rho g a^2 int_L1 sin^2(theta + beta) n dl over the
illuminated part of the waterline, evaluated on a polygonal waterline (parallel
midbody, elliptic entrance and run; :func:`waterline`), times the squared
reflection coefficient of a fixed vertical barrier of depth T in deep water
(F. Ursell, "The effect of a fixed vertical barrier on surface waves in deep
water", Proc. Camb. Phil. Soc. 43 (1947) 374-382): R^2 = pi^2 I1(kT)^2 / (pi^2
I1(kT)^2 + K1(kT)^2), which takes the full-reflection value of short waves to zero
in long waves (the combination is our approximation). Slowly varying drift by
Newman's approximation Q_ij = (Q_ii + Q_jj)/2 (J. N. Newman, "Second-order,
slowly-varying forces on vessels in irregular waves", Int. Symp. Dynamics of
Marine Vehicles and Structures in Waves, London 1974): F(t) = Re[A_C(t) conj(A(t))]
with A = sum a_i e^(i phi_i) and A_C = sum a_i C_i e^(i phi_i), whose mean is
sum a_i^2 C_i, the irregular-sea mean drift 2 int S C dw.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from plants.core import check_number
from plants.errors import InputError

__all__ = [
    "G",
    "pierson_moskowitz",
    "jonswap",
    "ittc_spectrum",
    "wave_spectrum",
    "spreading_cos2s",
    "spectral_moment",
    "peak_period",
    "reflection_coefficient",
    "waterline",
    "drift_coefficients",
    "mean_drift_load",
    "SeaState",
    "WaveField",
    "sea_state_from_table",
]

Array = NDArray[np.float64]

G = 9.81
"""Acceleration of gravity, m/s^2."""
RHO_WATER = 1025.0
"""Sea-water density, kg/m^3."""

SPECTRA = ("jonswap", "pierson-moskowitz")


def _check(name: str, value: float, lo: float = 0.0, strict: bool = True) -> float:
    try:
        check_number(value, name)  # a bool, a string or an array is refused, never converted
        v = float(value)
    except InputError:
        v = math.nan
    if not math.isfinite(v) or (v <= lo if strict else v < lo):
        rel = ">" if strict else ">="
        raise InputError(f"{name} = {value!r}: expected a finite number {rel} {lo}")
    return v


def _frequencies(omega: ArrayLike, name: str = "omega") -> Array:
    """``omega`` as a float array, or an :class:`InputError` naming it."""
    try:
        return np.asarray(omega, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {omega!r:.80}: expected an array of frequencies, "
                         "rad/s") from None


def _spectrum(omega: ArrayLike, S: ArrayLike) -> tuple[Array, Array]:
    """A sampled spectrum: ``omega`` and ``S`` finite 1-D float arrays of one length >= 1."""
    w, s = _frequencies(omega), _frequencies(S, "S")
    if w.ndim != 1 or w.shape != s.shape or w.size == 0:
        raise InputError(f"omega, S: shapes {w.shape} and {s.shape}; expected two 1-D arrays "
                         "of one length >= 1 (a spectrum sampled at omega)")
    if not (np.isfinite(w).all() and np.isfinite(s).all()):
        raise InputError("omega, S: non-finite values; expected a finite sampled spectrum")
    return w, s


def pierson_moskowitz(omega: ArrayLike, Hs: float, Tp: float) -> Array:
    """Two-parameter Pierson-Moskowitz (Bretschneider/ITTC) spectrum in Hs and Tp.

    Parameters
    ----------
    omega : array_like
        Wave frequency, rad/s (> 0).
    Hs : float
        Significant wave height, m.
    Tp : float
        Peak period, s.

    Returns
    -------
    ndarray
        S(omega), m^2 s.

    Examples
    --------
    >>> w = np.linspace(0.05, 6.0, 20000)
    >>> round(4.0 * float(np.sqrt(np.trapezoid(pierson_moskowitz(w, 2.0, 8.0), w))), 3)
    2.0
    """
    Hs, Tp = _check("Hs", Hs), _check("Tp", Tp)
    w = _frequencies(omega)
    wp = 2.0 * math.pi / Tp
    A = 5.0 / 16.0 * Hs**2 * wp**4
    B = 1.25 * wp**4
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        out = A * w**-5 * np.exp(-B * w**-4)
    return np.where(w > 0.0, out, 0.0)


def ittc_spectrum(omega: ArrayLike, Hs: float, T1: float) -> Array:
    """ITTC (1978) two-parameter spectrum in the mean period T1: A = 173 Hs^2/T1^4, B = 691/T1^4.

    The same curve as :func:`pierson_moskowitz` with Tp = T1 / 0.772 (Fossen 2021
    Sec. 10.2; Lloyd 1998, Seakeeping).

    Parameters
    ----------
    omega : array_like
        Wave frequency, rad/s.
    Hs : float
        Significant wave height, m.
    T1 : float
        Mean (centroid) period 2 pi m0 / m1, s.

    Returns
    -------
    ndarray
        S(omega), m^2 s.
    """
    Hs, T1 = _check("Hs", Hs), _check("T1", T1)
    w = _frequencies(omega)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        out = 173.0 * Hs**2 / T1**4 * w**-5 * np.exp(-691.0 / T1**4 * w**-4)
    return np.where(w > 0.0, out, 0.0)


def jonswap(omega: ArrayLike, Hs: float, Tp: float, gamma: float = 3.3) -> Array:
    """JONSWAP spectrum (DNV-RP-C205 form with the normalising factor 1 - 0.287 ln gamma).

    Parameters
    ----------
    omega : array_like
        Wave frequency, rad/s.
    Hs : float
        Significant wave height, m.
    Tp : float
        Peak period, s.
    gamma : float
        Peak enhancement factor, in [1, 7] (1 gives Pierson-Moskowitz).

    Returns
    -------
    ndarray
        S(omega), m^2 s.
    """
    gamma = float(gamma)
    if not (math.isfinite(gamma) and 1.0 <= gamma <= 7.0):
        raise InputError(f"gamma = {gamma!r}: expected a peak enhancement factor in [1, 7]")
    w = _frequencies(omega)
    wp = 2.0 * math.pi / _check("Tp", Tp)
    sigma = np.where(w <= wp, 0.07, 0.09)
    peak = gamma ** np.exp(-((w - wp) ** 2) / (2.0 * sigma**2 * wp**2))
    return (1.0 - 0.287 * math.log(gamma)) * pierson_moskowitz(w, Hs, Tp) * peak


def wave_spectrum(kind: str, omega: ArrayLike, Hs: float, Tp: float,
                  gamma: float = 3.3) -> Array:
    """S(omega) of ``kind`` in :data:`SPECTRA` (``"jonswap"`` or ``"pierson-moskowitz"``)."""
    if kind == "jonswap":
        return jonswap(omega, Hs, Tp, gamma)
    if kind == "pierson-moskowitz":
        return pierson_moskowitz(omega, Hs, Tp)
    raise InputError(f"spectrum = {kind!r}: expected one of {', '.join(SPECTRA)}")


def spreading_cos2s(theta: ArrayLike, s: int) -> Array:
    """cos-2s directional spreading function D(theta), 1/rad (integrates to 1).

    Parameters
    ----------
    theta : array_like
        Direction relative to the mean direction, rad.
    s : int
        Spreading exponent, >= 1 (1: (2/pi) cos^2).

    Returns
    -------
    ndarray
        D(theta), zero for |theta| > pi/2.

    Examples
    --------
    >>> th = np.linspace(-np.pi / 2, np.pi / 2, 20001)
    >>> round(float(np.trapezoid(spreading_cos2s(th, 3), th)), 6)
    1.0
    """
    if isinstance(s, bool) or int(s) != s or s < 1:
        raise InputError(f"spreading exponent s = {s!r}: expected an integer >= 1")
    s = int(s)
    th = np.asarray(theta, dtype=float)
    c = math.ldexp(1.0, 2 * s - 1) * math.factorial(s) * math.factorial(s - 1) / (
        math.pi * math.factorial(2 * s - 1))
    return np.where(np.abs(th) <= 0.5 * math.pi, c * np.cos(th) ** (2 * s), 0.0)


def spectral_moment(omega: Array, S: Array, order: int = 0) -> float:
    """m_n = int omega^n S(omega) d omega (trapezoid), m^2 rad^n / s^n."""
    omega, S = _spectrum(omega, S)
    return float(np.trapezoid(omega**order * S, omega))


def peak_period(omega: Array, S: Array) -> float:
    """Peak period 2 pi / omega_peak, s, from the maximum of S (parabolic refinement)."""
    omega, S = _spectrum(omega, S)
    i = int(np.argmax(S))
    if 0 < i < len(S) - 1:
        y0, y1, y2 = S[i - 1], S[i], S[i + 1]
        den = y0 - 2.0 * y1 + y2
        off = 0.5 * (y0 - y2) / den if den != 0 else 0.0
        w = omega[i] + off * (omega[i + 1] - omega[i - 1]) / 2.0
    else:
        w = omega[i]
    return 2.0 * math.pi / float(w)


def reflection_coefficient(kT: ArrayLike) -> Array:
    """|R| of a fixed thin vertical barrier of depth T in deep water (Ursell 1947).

    R = pi I1(kT) / sqrt(pi^2 I1(kT)^2 + K1(kT)^2): 0 for long waves, 1 for short.

    Parameters
    ----------
    kT : array_like
        Wave number times draft, -.
    """
    from scipy.special import i1e, k1e

    x = np.maximum(np.asarray(kT, dtype=float), 1e-12)
    # scaled Bessel functions: I1 = i1e e^x, K1 = k1e e^-x; ratio K1/I1 = k1e/i1e e^-2x
    ratio = k1e(x) / (math.pi * i1e(x)) * np.exp(-2.0 * x)
    return 1.0 / np.sqrt(1.0 + ratio**2)


def waterline(L: float, B: float, entrance: float = 0.25, run: float = 0.2,
              panels: int = 400) -> tuple[Array, Array]:
    """Polygonal waterline: parallel midbody with elliptic entrance and run.

    Parameters
    ----------
    L, B : float
        Length and beam, m.
    entrance, run : float
        Lengths of the bow and stern ends as fractions of L (assumed shape).
    panels : int
        Points per side.

    Returns
    -------
    x, y : ndarray
        Closed counter-clockwise polygon (x forward, y starboard), origin at midship, m.
    """
    L, B = _check("L", L), _check("B", B)
    xs = np.linspace(-0.5 * L, 0.5 * L, panels)
    xb, xa = 0.5 * L - entrance * L, -0.5 * L + run * L
    half = np.full_like(xs, 0.5 * B)
    fwd = xs > xb
    half[fwd] = 0.5 * B * np.sqrt(np.clip(1.0 - ((xs[fwd] - xb) / (entrance * L)) ** 2, 0, 1))
    aft = xs < xa
    half[aft] = 0.5 * B * np.sqrt(np.clip(1.0 - ((xa - xs[aft]) / (run * L)) ** 2, 0, 1))
    # starboard side aft -> fore, then port side fore -> aft
    x = np.concatenate([xs, xs[::-1]])
    y = np.concatenate([half, -half[::-1]])
    return x, y


def drift_coefficients(L: float, B: float, beta: ArrayLike, entrance: float = 0.25,
                       run: float = 0.2) -> Array:
    """Short-wave mean drift per unit (1/2) rho g a^2, wall-sided formula (Faltinsen 1990).

    Parameters
    ----------
    L, B : float
        Waterline length and beam, m.
    beta : array_like
        Wave travel direction relative to the bow, rad (0 following, pi head).
    entrance, run : float
        Waterline shape (:func:`waterline`).

    Returns
    -------
    ndarray, shape (len(beta), 3)
        (f_X [m], f_Y [m], f_N [m^2]): the drift force is (1/2) rho g a^2 f in full
        reflection; surge negative in head seas, sway to leeward.
    """
    x, y = waterline(L, B, entrance, run)
    xm, ym = 0.5 * (x + np.roll(x, -1)), 0.5 * (y + np.roll(y, -1))
    dx, dy = np.roll(x, -1) - x, np.roll(y, -1) - y
    dl = np.hypot(dx, dy)
    keep = dl > 0
    xm, ym, dx, dy, dl = xm[keep], ym[keep], dx[keep], dy[keep], dl[keep]
    # outward normal of the polygon traversed starboard aft->fore, then port fore->aft
    nx, ny = -dy / dl, dx / dl
    b = np.atleast_1d(np.asarray(beta, dtype=float))
    kx, ky = np.cos(b)[:, None], np.sin(b)[:, None]
    cosinc = -(kx * nx + ky * ny)  # cos of the incidence angle on the illuminated side
    w = np.where(cosinc > 0.0, cosinc**2, 0.0) * dl  # sin^2(theta + beta) dl
    fx = -(w * nx).sum(axis=1)
    fy = -(w * ny).sum(axis=1)
    fn = -(w * (xm * ny - ym * nx)).sum(axis=1)
    return np.stack([fx, fy, fn], axis=1)


def mean_drift_load(sea: SeaState, L: float, B: float, T: float, psi: float = 0.0,
                    rho: float = RHO_WATER, points: int = 400) -> Array:
    """Expected mean drift load of a sea on a ship at heading ``psi`` (no realisation).

    F = 2 int int S(w) D(theta) C(w, theta) dw dtheta, C = (1/2) rho g R^2(kT) f(beta)
    (module docstring), integrated by the trapezoid rule.

    Parameters
    ----------
    sea : SeaState
    L, B, T : float
        Waterline length, beam and draft, m.
    psi : float
        Heading, rad.
    rho : float
        Water density, kg/m^3.
    points : int
        Frequency points.

    Returns
    -------
    ndarray, shape (3,)
        (X N, Y N, N N m), body frame.
    """
    lo, hi = sea.band()
    w = np.linspace(lo, hi, points)
    S = sea.spectral_density(w)
    R2 = reflection_coefficient(w**2 / G * T) ** 2
    if sea.spreading > 0:
        th = np.linspace(-0.5 * math.pi, 0.5 * math.pi, 91)
        D = spreading_cos2s(th, sea.spreading)
        D = D / np.trapezoid(D, th)
    else:
        th, D = np.zeros(1), np.ones(1)
    beta = sea.direction + math.pi + th - psi
    f = drift_coefficients(L, B, beta)  # (ndir, 3)
    per_dir = f * D[:, None]
    fd = np.trapezoid(per_dir, th, axis=0) if th.size > 1 else per_dir[0]
    return 2.0 * 0.5 * rho * G * np.trapezoid(S * R2, w) * fd


@dataclass(frozen=True)
class SeaState:
    """Parameters of a short- or long-crested irregular sea.

    Attributes
    ----------
    Hs : float
        Significant wave height, m.
    Tp : float
        Peak period, s.
    direction : float
        Mean direction the waves come FROM, rad, clockwise from north.
    spectrum : str
        ``"jonswap"`` or ``"pierson-moskowitz"``.
    gamma : float
        JONSWAP peak factor.
    spreading : int
        cos-2s exponent s (0: long-crested).
    frequencies, directions : int
        Frequency and direction bins of the realisation.
    omega_min, omega_max : float
        Frequency band, rad/s (0: from the peak, 0.4 wp to 3.5 wp).
    """

    Hs: float
    Tp: float
    direction: float = 0.0
    spectrum: str = "jonswap"
    gamma: float = 3.3
    spreading: int = 2
    frequencies: int = 60
    directions: int = 9
    omega_min: float = 0.0
    omega_max: float = 0.0

    def band(self) -> tuple[float, float]:
        """Frequency band of the realisation, rad/s."""
        wp = 2.0 * math.pi / self.Tp
        lo = self.omega_min if self.omega_min > 0 else 0.4 * wp
        hi = self.omega_max if self.omega_max > 0 else 3.5 * wp
        if not 0 < lo < hi:
            raise InputError(f"omega_min = {lo!r}, omega_max = {hi!r} rad/s: expected "
                             "0 < omega_min < omega_max")
        return lo, hi

    def spectral_density(self, omega: ArrayLike) -> Array:
        """S(omega) of this sea, m^2 s."""
        return wave_spectrum(self.spectrum, omega, self.Hs, self.Tp, self.gamma)


@dataclass
class WaveField:
    """A seeded realisation of a :class:`SeaState` and the responses of one ship.

    Built by :meth:`realise`; :meth:`evaluate` gives, for the ship at tick ``k``,
    its wave-frequency motion and the drift load, cached per tick.

    Attributes
    ----------
    omega, chi, amp, phase, k : ndarray, shape (N,)
        Components: frequency (rad/s), travel direction (rad, towards, clockwise
        from north), amplitude (m), phase (rad), wave number (rad/m).
    """

    sea: SeaState
    omega: Array
    chi: Array
    amp: Array
    phase: Array
    k: Array
    hull: dict[str, float] = field(default_factory=dict)
    tick: float = 0.1
    n_ticks: int = 0
    drift: bool = True
    motion: bool = True
    force_columns: list[int] = field(default_factory=list)

    @classmethod
    def realise(cls, sea: SeaState, rng: np.random.Generator) -> WaveField:
        """Draw a realisation (consumes ``2 N`` uniforms of ``rng``, N = bins)."""
        lo, hi = sea.band()
        nf = sea.frequencies
        nd = sea.directions if sea.spreading > 0 else 1
        edges = np.linspace(lo, hi, nf + 1)
        dw = np.diff(edges)
        if nd > 1:
            dth = math.pi / nd
            th = -0.5 * math.pi + (np.arange(nd) + 0.5) * dth
            wdir = spreading_cos2s(th, sea.spreading)
            wdir = wdir / wdir.sum()
        else:
            th = np.zeros(1)
            wdir = np.ones(1)
        n = nf * nd
        u = rng.uniform(size=n)
        phase = rng.uniform(0.0, 2.0 * math.pi, size=n)
        w = np.repeat(edges[:-1], nd) + np.repeat(dw, nd) * u
        S = sea.spectral_density(np.repeat(0.5 * (edges[:-1] + edges[1:]), nd))
        amp = np.sqrt(2.0 * S * np.repeat(dw, nd) * np.tile(wdir, nf))
        chi = sea.direction + math.pi + np.tile(th, nf)
        return cls(sea, w, chi, amp, phase, w**2 / G)

    def elevation(self, t: ArrayLike, x: float = 0.0, y: float = 0.0) -> Array:
        """Surface elevation at the earth point (x, y), m, at times ``t`` s."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros_like(t)
        kx = self.k * (x * np.cos(self.chi) + y * np.sin(self.chi))
        for a, w, e in zip(self.amp, self.omega, self.phase - kx, strict=True):
            out += a * np.cos(w * t + e)
        return out

    # ------------------------------------------------------------ ship responses
    def attach(self, L: float, B: float, T: float, tick: float, n_ticks: int,
               rho: float = RHO_WATER) -> None:
        """Set the hull (waterline L, B, draft T, m) and allocate the per-tick records."""
        self.hull = {"L": _check("L", L), "B": _check("B", B), "T": _check("T", T),
                     "rho": rho}
        self.tick, self.n_ticks = float(tick), int(n_ticks)
        kT = self.k * T
        self._G = -np.expm1(-kT) / kT
        self._R2 = reflection_coefficient(kT) ** 2
        grid = np.linspace(-math.pi, math.pi, 361)
        self._beta_grid = grid
        self._fgrid = drift_coefficients(L, B, grid)
        # per component, independent of the ship: computed once (the same values as
        # computing them at every tick); the directions are a few distinct values
        # (one per direction bin), so the direction terms are evaluated once per bin
        self._cos_chi, self._sin_chi = np.cos(self.chi), np.sin(self.chi)
        self._aG = self.amp * self._G
        self._chi_bins, self._chi_bin = np.unique(self.chi, return_inverse=True)
        rows = n_ticks + 1
        self.records = {name: np.full(rows, np.nan) for name in
                        ("x", "y", "psi", "r", "X", "Y", "N", "elevation")}
        self._done = np.zeros(rows, dtype=bool)

    def _compute(self, t: float, x: float, y: float, psi: float, u: float = 0.0,
                 v: float = 0.0) -> tuple[float, ...]:
        h = self.hull
        L = h["L"]
        cchi, schi, ib = self._cos_chi, self._sin_chi, self._chi_bin
        phi = self.omega * t - self.k * (x * cchi + y * schi) + self.phase
        beta_bins = self._chi_bins - psi
        cb, sb = np.cos(beta_bins)[ib], np.sin(beta_bins)[ib]
        c, s = np.cos(phi), np.sin(phi)
        aG = self._aG
        q = 0.5 * self.k * L * cb
        sinc = np.sinc(q / math.pi)
        qs = np.where(np.abs(q) < 1e-3, 1e-3, q)
        Fq = np.where(np.abs(q) < 1e-3, 1.0 - q * q / 10.0,
                      3.0 * (np.sin(qs) - qs * np.cos(qs)) / qs**3)
        disp = aG * sinc * s
        xe = float(disp @ cchi)
        ye = float(disp @ schi)
        yaw = -aG * sb * self.k * cb * Fq
        psi_w = float(yaw @ c)
        # yaw rate: d phi/dt = omega_e = omega - k (x' cos chi + y' sin chi), the
        # encounter frequency of the ship moving at (u, v) (body) over ground
        cp, sp = math.cos(psi), math.sin(psi)
        xd, yd = u * cp - v * sp, u * sp + v * cp
        we = self.omega - self.k * (xd * cchi + yd * schi)
        r_w = float(-(yaw * we) @ s)
        if self.drift:
            bw = np.mod(beta_bins + math.pi, 2.0 * math.pi) - math.pi
            fb = np.empty((bw.shape[0], 3))
            for j in range(3):
                fb[:, j] = np.interp(bw, self._beta_grid, self._fgrid[:, j])
            fr = fb[ib]
            C = 0.5 * h["rho"] * G * self._R2[:, None] * fr  # N/m^2 per a^2 (N/m for N)
            A = self.amp * (c + 1j * s)
            Ac = (self.amp[:, None] * C * (c + 1j * s)[:, None]).sum(axis=0)
            F = (Ac * np.conj(A.sum())).real
            X, Y, N = float(F[0]), float(F[1]), float(F[2])
        else:
            X = Y = N = 0.0
        return xe, ye, psi_w, r_w, X, Y, N, float(self.amp @ c)

    def evaluate(self, k: int, state: ArrayLike) -> tuple[float, ...]:
        """Responses at tick ``k`` of the ship in ``state``, cached.

        ``state`` is (x, y, psi) or (x, y, psi, u, v) (m, rad, body velocities m/s; the
        velocity sets the encounter frequency of the WF yaw rate).

        Returns
        -------
        tuple of float
            Wave-frequency motion (x_w, y_w earth frame m, psi_w rad, r_w rad/s), drift
            load (X, Y body frame N, N N m) and the elevation at the ship, m.
        """
        rec = self.records
        if not self._done[k]:
            st = np.asarray(state, dtype=float)
            vel = (float(st[3]), float(st[4])) if st.shape[0] >= 5 else (0.0, 0.0)
            vals = self._compute(k * self.tick, float(st[0]), float(st[1]), float(st[2]), *vel)
            for name, v in zip(("x", "y", "psi", "r", "X", "Y", "N", "elevation"), vals,
                               strict=True):
                rec[name][k] = v
            self._done[k] = True
        return (rec["x"][k], rec["y"][k], rec["psi"][k], rec["r"][k], rec["X"][k],
                rec["Y"][k], rec["N"][k], rec["elevation"][k])

    def apply(self, k: int, state: ArrayLike, w_row: Array) -> None:
        """Write the drift load at tick ``k`` into the plant disturbance row ``w_row``."""
        vals = self.evaluate(k, state)
        if self.drift:
            for col, v in zip(self.force_columns, vals[4:7], strict=True):
                w_row[col] = v

    def mean_drift(self, psi: float) -> Array:
        """Mean drift load (X, Y N; N N m) on the ship at heading ``psi`` rad: sum a^2 C."""
        beta = np.mod(self.chi - psi + math.pi, 2.0 * math.pi) - math.pi
        fr = np.stack([np.interp(beta, self._beta_grid, self._fgrid[:, j]) for j in range(3)],
                      axis=1)
        C = 0.5 * self.hull["rho"] * G * self._R2[:, None] * fr
        return (self.amp[:, None] ** 2 * C).sum(axis=0)


def sea_state_from_table(table: Mapping[str, Any]) -> SeaState:
    """A :class:`SeaState` from a validated ``[environment.waves]`` table (degrees)."""
    return SeaState(
        Hs=float(table["hs"]), Tp=float(table["tp"]),
        direction=math.radians(float(table["direction"])), spectrum=str(table["spectrum"]),
        gamma=float(table["gamma"]), spreading=int(table["spreading"]),
        frequencies=int(table["frequencies"]), directions=int(table["directions"]),
        omega_min=float(table.get("omega_min", 0.0)), omega_max=float(table.get("omega_max", 0.0)),
    )
