"""Nomoto models of a plant at a straight run: one extraction with an explicit kink policy.

:func:`nomoto` linearises a plant exactly at an operating point (the Jacobians
of its one CasADi definition), takes the yaw-rate-over-rudder transfer function
of the dynamic subsystem (all states but x, y, psi), reduces it to its minimal
realisation and writes it as

    G(s) = K (1 + T3 s) / ((1 + T1 s)(1 + T2 s)),   T = T1 + T2 - T3,

with T1, T2 the two slowest poles and T3 the slowest zero (Nomoto et al. 1956;
Fossen 2021, Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd
ed., Sec. 7.2), K = G(0). A course-unstable ship has a pole in the right
half-plane, hence T1 < 0 and a negative K for a positive rudder gain, as the
literature writes it (e.g. the fully loaded tanker of Fossen 2011 Table 7.3).

The kink. MMG models are only piecewise smooth at the straight run: the
rudder's flow-straightening coefficient gamma_R and the propeller wake change
with the sign of the local drift angles (Yasukawa & Yoshimura 2015), so the
Jacobian at v = r = 0 depends on the side. For a near-neutral ship the side
decides the sign of K and T: KVLCC2 at 15.5 kn has K = +0.447 1/s, T = +1972 s
on the starboard-turn side (gamma_R+ = 0.640, course stable), K = -0.088 1/s,
T = -405 s on the port side (gamma_R- = 0.395) and K = -0.220 1/s, T = -991 s
for the mean of the two (slightly unstable). The policy is therefore an
explicit argument, reported in the result (:data:`KINK_POLICIES`):

- ``"average"`` (default, the ``workbench linearize`` figures): the mean of the
  two one-sided Jacobians, the describing-function gain for small symmetric
  oscillations: heading keeping, turns both ways;
- ``"starboard"`` / ``"port"``: the one-sided Jacobian on the side a starboard /
  port rudder moves the ship to: the linear model of a turn of that sign (a
  10 deg starboard heading change of KVLCC2 follows the starboard model);
- ``"exact"``: the automatic-differentiation value at the point, i.e. whichever
  branch the model's code takes at exactly zero (KVLCC2: starboard; Esso
  Osaka: port). Kept for reference only.

There is no kink in the rudder angle itself (the rudder force is smooth in
delta at delta = 0), only in the sway and yaw velocities.

First-order models for design. :meth:`NomotoParameters.first_order` gives the
low-frequency model (K, T above) or, with ``omega``, the first-order model with
the same frequency response as G at ``omega`` (``G(j omega) = |g| e^(j phi)``:
``K = |g| / cos(phi)``, ``T = tan(-phi) / omega``), which for a near-neutral
ship is much less sensitive to the kink than K and T at zero frequency.
:func:`nomoto_source` turns either into the Nomoto model a controller factory
asks for (``controllers.pid.NomotoSource``).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from plants.core import Plant, check_plant, plant_key
from plants.errors import InputError
from plants.lru import BoundedCache
from workbench.design.trim import (
    KINK_POLICIES,
    OperatingPoint,
    dynamic_states,
    linearize,
    straight_run,
)

__all__ = [
    "KINK_POLICIES",
    "FITS",
    "NomotoParameters",
    "nomoto",
    "nomoto_from_statespace",
    "nomoto_source",
    "large_amplitude",
    "AMPLITUDE_RATIO",
]

Array = NDArray[np.float64]

#: First-order fits a controller factory can ask for (:func:`nomoto_source`).
FITS = ("wn", "low-frequency")


@dataclass
class NomotoParameters:
    """Nomoto parameters of a yaw-rate-over-rudder transfer function.

    Attributes
    ----------
    K : float
        Gain, 1/s (r per rad of rudder in steady state).
    T1, T2, T3 : float
        Time constants, s (T2 = T3 = 0 for a first-order response).
    T : float
        First-order equivalent T1 + T2 - T3, s.
    K_prime, T_prime : float
        K L/U and T U/L.
    speed, length : float
        U (m/s) and L (m) used for the prime system.
    poles, zeros : ndarray of complex
        Of the minimal yaw-rate transfer function, 1/s.
    kink : str
        The kink policy the linearisation used (:data:`KINK_POLICIES`).
    kink_found : bool
        Whether the operating point is at a kink (else every policy gives the same).
    """

    K: float
    T1: float
    T2: float
    T3: float
    T: float
    K_prime: float
    T_prime: float
    speed: float
    length: float
    poles: NDArray[np.complex128] = field(default_factory=lambda: np.zeros(0, complex))
    zeros: NDArray[np.complex128] = field(default_factory=lambda: np.zeros(0, complex))
    kink: str = "average"
    kink_found: bool = False
    #: frequencies (rad/s) over which the low-frequency first-order model K/(1 + T s)
    #: matches the linearisation's G(j omega) within 10 % (complex relative error)
    fit_band_rad_s: tuple[float, float] = (0.0, math.nan)
    #: K, T of the same plant in a 20/20 zig-zag (:func:`large_amplitude`), when checked
    large_amplitude: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict[str, float]:
        """The CLI keys: K, T1, T2, T3, T, K_prime, T_prime (SI units)."""
        return {k: getattr(self, k) for k in ("K", "T1", "T2", "T3", "T", "K_prime", "T_prime")}

    def transfer_function(self, order: int = 2) -> control.TransferFunction:
        """Yaw rate over rudder, r [rad/s] per delta [rad].

        ``order=2``: K (1 + T3 s)/((1 + T1 s)(1 + T2 s)); ``order=1``: K/(1 + T s).
        """
        if order == 1:
            return control.tf([self.K], [self.T, 1.0], inputs="delta", outputs="r")
        if order != 2:
            raise InputError(f"order = {order!r}: expected 1 or 2")
        num = self.K * np.array([self.T3, 1.0])
        den = np.polymul([self.T1, 1.0], [self.T2, 1.0])
        return control.tf(np.trim_zeros(num, "f") if self.T3 else [self.K],
                          np.trim_zeros(den, "f"), inputs="delta", outputs="r")

    def frequency_response(self, omega: float) -> complex:
        """G(j omega) of the minimal yaw-rate transfer function, rad/s per rad.

        ``G(s) = K prod(1 - s/z) / prod(1 - s/p)`` over all its poles p and zeros z.
        """
        w = float(omega)
        if not math.isfinite(w) or w <= 0:
            raise InputError(f"omega = {omega!r} rad/s: expected a finite number > 0")
        s = 1j * w
        return complex(self.K * np.prod(1.0 - s / self.zeros) / np.prod(1.0 - s / self.poles))

    def first_order(self, omega: float | None = None) -> tuple[float, float]:
        """First-order Nomoto ``K/(1 + T s)`` for design, (K [1/s], T [s]).

        Parameters
        ----------
        omega : float, optional
            None: the low-frequency model (``K``, ``T = T1 + T2 - T3``). A frequency
            (rad/s): the first-order model with the same response as G there,
            ``K = |g|/cos(phi)``, ``T = tan(-phi)/omega`` for ``g = G(j omega)``.

        Raises
        ------
        InputError
            The phase of G at ``omega`` is outside (-90, 0) deg: no first-order
            model with K, T > 0 matches there.
        """
        if omega is None:
            return self.K, self.T
        g = self.frequency_response(omega)
        phi = math.atan2(g.imag, g.real)
        if not -math.pi / 2 < phi < 0.0:
            raise InputError(
                f"the yaw-rate response at omega = {omega!r} rad/s has phase "
                f"{math.degrees(phi):.3g} deg; a first-order fit there needs (-90, 0) deg; "
                "use the low-frequency model (omega = None) or give K and T")
        return abs(g) / math.cos(phi), math.tan(-phi) / float(omega)

    def describe(self, omega: float | None = None) -> str:
        """One line: the first-order model, the fit and the kink policy."""
        K, T = self.first_order(omega)
        fit = "low-frequency" if omega is None else f"matched at {float(omega):.4g} rad/s"
        kink = f"kink {self.kink!r}" if self.kink_found else "no kink"
        return (f"Nomoto K = {K:.6g} 1/s, T = {T:.6g} s ({fit}, {kink}, "
                f"U = {self.speed:.4g} m/s)")


def _time_constant(p: complex) -> float:
    return float(-1.0 / p.real) if abs(p.imag) < 1e-9 * max(1.0, abs(p)) else math.nan


def _minimal_siso(
    A: Array, b: Array, c: Array, rtol: float = 1e-6
) -> tuple[NDArray[np.complex128], NDArray[np.complex128], float]:
    """Poles, zeros and G(0) of c (sI - A)^-1 b after pole-zero cancellation.

    The invariant zeros (finite generalised eigenvalues of the Rosenbrock pencil)
    include the decoupling zeros of uncontrollable or unobservable modes; every
    pole matched by such a zero is cancelled, which leaves the minimal
    realisation's poles and zeros (no slycot needed).
    """
    from scipy.linalg import eigvals

    n = A.shape[0]
    poles = list(np.linalg.eigvals(A))
    M = np.block([[A, b], [c, np.zeros((1, 1))]])
    N = np.zeros((n + 1, n + 1))
    N[:n, :n] = np.eye(n)
    with np.errstate(divide="ignore", invalid="ignore"):
        zz = eigvals(M, N)
    zeros = [z for z in zz if np.isfinite(z) and abs(z) < 1e12]
    kept_p, kept_z = [], list(zeros)
    for p in poles:
        match = [j for j, z in enumerate(kept_z) if abs(z - p) <= rtol * max(1.0, abs(p))]
        if match:
            kept_z.pop(match[0])
        else:
            kept_p.append(p)
    pr, zr = np.array(kept_p, complex), np.array(kept_z, complex)
    # gain from one evaluation of the full transfer function at s0
    s0 = 1j * (1.0 + np.max(np.abs(poles), initial=0.0))
    g0 = complex((c @ np.linalg.solve(s0 * np.eye(n) - A, b))[0, 0])
    if g0 == 0 or pr.size == 0:
        return pr, zr, 0.0
    k = g0 * np.prod(s0 - pr) / np.prod(s0 - zr)
    if np.any(np.abs(pr) == 0):
        return pr, zr, math.inf
    dc = k * np.prod(-zr) / np.prod(-pr)
    return pr, zr, float(np.real(dc))


def nomoto_from_statespace(
    sys: control.StateSpace, speed: float, length: float, rudder: str = "delta",
    yaw_rate: str = "r",
) -> NomotoParameters:
    """Nomoto K, T1, T2, T3 of the r/delta channel of a linear system.

    Parameters
    ----------
    sys : control.StateSpace
        Linear system with an input named ``rudder``; ``yaw_rate`` must be a state.
        Position and heading should already be removed (they add integrators).
    speed, length : float
        U (m/s) and L (m) for the prime system.
    rudder, yaw_rate : str
        Signal names.

    Returns
    -------
    NomotoParameters
        T1, T2 from the two slowest poles, T3 from the slowest zero (0 if none),
        K = G(0). Complex slow poles give T1 = T2 = nan, T from the sum.
    """
    names = list(sys.state_labels)
    if yaw_rate not in names:
        raise InputError(f"yaw_rate = {yaw_rate!r} is not a state of the system ({names})")
    ins = list(sys.input_labels)
    if rudder not in ins:
        raise InputError(f"rudder = {rudder!r} is not an input of the system ({ins})")
    A = np.asarray(sys.A, dtype=float)
    b = np.asarray(sys.B, dtype=float)[:, [ins.index(rudder)]]
    c = np.zeros((1, A.shape[0]))
    c[0, names.index(yaw_rate)] = 1.0
    poles, zeros, gain0 = _minimal_siso(A, b, c)
    if poles.size == 0:
        raise InputError("the rudder does not reach the yaw rate: no Nomoto model")
    poles = poles[np.argsort(np.abs(poles))]
    zeros = zeros[np.argsort(np.abs(zeros))] if zeros.size else zeros
    K = gain0
    T1 = _time_constant(poles[0])
    T2 = _time_constant(poles[1]) if poles.size > 1 else 0.0
    T3 = _time_constant(zeros[0]) if zeros.size else 0.0
    if poles.size > 1 and not math.isfinite(T1):
        Tsum = float(np.real(-1 / poles[0] - 1 / poles[1]))
    else:
        Tsum = T1 + T2
    T = Tsum - T3
    return NomotoParameters(K, T1, T2, T3, T, K * length / speed, T * speed / length,
                            speed, length, poles, zeros)




def nomoto(plant: Plant, op: OperatingPoint | None = None, *, kink: str = "average",
           speed: float | None = None) -> NomotoParameters:
    """Nomoto parameters of ``plant`` linearised at ``op`` with an explicit kink policy.

    Parameters
    ----------
    plant : Plant
        Must have a rudder input ``delta`` and a yaw-rate state ``r``.
    op : OperatingPoint, optional
        Where to linearise, e.g. :func:`workbench.design.linearize.straight_run`
        (default: the straight run at ``speed``).
    kink : str, optional
        ``"average"`` (default), ``"starboard"``, ``"port"`` or ``"exact"`` (module
        docstring); the result reports it and whether there was a kink.
    speed : float, optional
        Straight-run speed, m/s (default service speed); only without ``op``.

    Returns
    -------
    NomotoParameters

    Raises
    ------
    InputError
        No rudder or yaw rate, an unknown policy, or ``speed`` together with ``op``.

    Examples
    --------
    >>> from plants.registry import load_ship
    >>> nom = nomoto(load_ship("cargo-nomoto1"))
    >>> round(nom.K_prime, 6), round(nom.T_prime, 6), nom.kink_found
    (3.86, 5.15, False)
    """
    check_plant(plant)
    if not plant.has_rudder:
        raise InputError(f"ship {plant.name} has no rudder input 'delta'")
    if "r" not in plant.state_names:
        raise InputError(f"ship {plant.name} has no yaw-rate state 'r'")
    if kink not in KINK_POLICIES:
        raise InputError(f"kink = {kink!r}: expected one of {', '.join(KINK_POLICIES)}")
    if op is None:
        op = straight_run(plant, speed)
    elif speed is not None:
        raise InputError(f"speed = {speed!r} given with op: the operating point fixes the speed")
    U = float(op.info.get("speed", plant.service_speed))
    sys = linearize(plant, op, states=dynamic_states(plant), inputs=["delta"], kinks=kink)
    nom = nomoto_from_statespace(sys, U, plant.length)
    nom.kink, nom.kink_found = kink, bool(op.info.get("kink", False))
    nom.fit_band_rad_s = (0.0, _fit_band(nom))
    return nom


#: straight-run and large-amplitude K or T differing by more than this factor (or in
#: sign) are reported as a warning by ``workbench.nomoto``
AMPLITUDE_RATIO = 2.0


def _fit_band(nom: NomotoParameters, tol: float = 0.1) -> float:
    """Highest frequency (rad/s) up to which K/(1 + T s) matches G within ``tol``."""
    K, T = nom.K, nom.T
    for w in np.logspace(-5, 1, 601):
        g = nom.frequency_response(float(w))
        g1 = K / (1.0 + 1j * w * T)
        if abs(g1 - g) > tol * abs(g):
            return float(w)
    return math.inf


def large_amplitude(plant: Plant, speed: float | None = None,
                    angle: float = math.radians(20.0)) -> dict[str, float]:
    """K and T of the plant in a zig-zag (default 20/20), fitted as a record would be.

    The zig-zag is simulated on the plant itself
    (:func:`workbench.design.maneuvers.zigzag`) and its yaw channel fitted with the
    K-T identification of records (:func:`workbench.data.identify.fit_kt`): the
    first-order model of large rudder angles and yaw rates, where the straight-run
    linearisation (small amplitude, and for a near-neutral ship a very long T at low
    frequency) does not hold.

    Parameters
    ----------
    plant : Plant
    speed : float, optional
        Approach speed, m/s (default service speed).
    angle : float, optional
        Rudder and heading-check angle, rad (default 20 deg).

    Returns
    -------
    dict
        ``K`` (1/s), ``T`` (s), ``angle_deg``, ``speed_mps``.
    """
    from workbench.data.identify import YawData, fit_kt
    from workbench.design.maneuvers import zigzag

    z = zigzag(plant, angle, speed=speed)
    tr = z.trajectory
    U = float(z.settings.get("speed_mps", plant.service_speed if speed is None else speed))
    dt = min(1.0, 0.1 * plant.time_scale(U))
    tg = np.arange(tr.t[0], tr.t[-1], dt)
    d = YawData(tg - tg[0], np.interp(tg, tr.t, np.unwrap(tr.x[:, plant.state_index("psi")])),
                np.interp(tg, tr.t, tr.x[:, plant.state_index("r")]),
                np.interp(tg, tr.t, tr.u[:, plant.input_index("delta")]), U)
    f = fit_kt(d)
    return {"K": float(f["K"]), "T": float(f["T"]), "angle_deg": math.degrees(angle),
            "speed_mps": U}


#: Straight-run Nomoto designs kept per process (least recently used dropped beyond).
NOMOTO_CACHE_SIZE = 64

_NOMOTO: BoundedCache[NomotoParameters] = BoundedCache(NOMOTO_CACHE_SIZE)


def _shared_nomoto(plant: Plant, kink: str, speed: float | None) -> NomotoParameters:
    """``nomoto(plant, kink=kink, speed=speed)``, computed once per process per plant content.

    Keyed by :func:`plants.core.plant_key` (class, dynamics, every parameter), the
    kink policy and the speed, so a campaign that loads the same ship for every
    run linearises it once; a plant with any parameter changed gets its own. A
    deep copy is returned: the caller cannot change the kept design.
    """
    pk = plant_key(plant)
    if pk is None:
        return nomoto(plant, kink=kink, speed=speed)
    key = (pk, kink, None if speed is None else float(speed))
    nom = _NOMOTO.get(key)
    if nom is None:
        nom = nomoto(plant, kink=kink, speed=speed)
        _NOMOTO.put(key, nom)
    return copy.deepcopy(nom)


def nomoto_source(plant: Plant, speed: float | None = None, kink: str = "average",
                  fit: str = "wn") -> Any:
    """The Nomoto model a controller factory asks for (``controllers.pid.NomotoSource``).

    Parameters
    ----------
    plant : Plant
    speed : float, optional
        Straight-run speed, m/s (default service speed).
    kink : str, optional
        Kink policy of :func:`nomoto` (default ``"average"``).
    fit : str, optional
        ``"wn"`` (default): the first-order model matched at the design frequency;
        ``"low-frequency"``: K and T = T1 + T2 - T3.

    Returns
    -------
    callable
        ``source(wn) -> (K, T, description)``; the linearisation is done once, on the
        first call.
    """
    check_plant(plant)
    if fit not in FITS:
        raise InputError(f"nomoto_fit = {fit!r}: expected one of {', '.join(FITS)}")
    if kink not in KINK_POLICIES:
        raise InputError(f"nomoto_kink = {kink!r}: expected one of {', '.join(KINK_POLICIES)}")
    cache: list[NomotoParameters] = []

    def source(wn: float) -> tuple[float, float, str]:
        if not cache:
            cache.append(_shared_nomoto(plant, kink, speed))
        nom = cache[0]
        omega = float(wn) if fit == "wn" else None
        K, T = nom.first_order(omega)
        return K, T, f"{plant.name}: {nom.describe(omega)}"

    return source
