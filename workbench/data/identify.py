"""Identification of response models from records (simulated or real).

Three models of the yaw rate r [rad/s] driven by the rudder delta [rad]:

- ``kt``: Nomoto's first-order model T r' + r = K (delta - delta0), the
  quantities of Nomoto's Z-test analysis (K. Nomoto et al., "On the steering
  qualities of ships", J. Zosen Kiokai 99, 1956; ITTC 7.5-04-02-01 (2017)
  "Full scale manoeuvring trials", Z-test). delta0 is the rudder offset
  (propeller asymmetry, wind) that a real record always has.
- ``norrbin``: T r' + n1 r + n3 r^3 = K (delta - delta0), n1 = +1 (course
  stable) or -1 (unstable) chosen by fit; n3 is Norrbin's cubic coefficient
  (called c3 in some texts). N. H. Norrbin, SSPA report 104 (1963); seed
  Section 4.1.1 eq. (3).
- ``arx``: r_k = sum a_i r_{k-i} + sum b_j delta_{k-j} + c, the orders
  (na, nb) chosen by Akaike's information criterion AIC = N ln V + 2 d
  (V the simulation error by default, see :func:`fit_arx`)
  (H. Akaike, IEEE Trans. Autom. Control 19(6):716-723, 1974; L. Ljung,
  System Identification, 2nd ed. 1999, Sec. 16.4).

The kt and Norrbin fits start from an equation-error estimate (the model
integrated once in time, so it needs no differentiated data:
T (r - r0) + n1 (psi - psi0) + n3 int r^3 = K int delta - K delta0 t) and then
minimise the output error of the simulated heading and yaw rate with the
whole-ship fit's machinery (:mod:`workbench.data.fit`): the response model is a
plant on the compiled trajectory kernel, the rudder offset delta0 is the
``FitProblem`` input offset of ``delta``, the initial yaw rate a free initial
state, the optimiser its Gauss-Newton stage (exact sensitivities), the
standard errors and the validation (:func:`validate`, through ``window_errors``)
its own. ARX stays a linear least-squares regression: its equation error is
linear in the coefficients, so the global minimum is one ``lstsq`` solve, and
the model is a difference equation, not a plant; its standard errors come from
the same definition (:func:`workbench.data.fit.uncertainty.standard_errors`) and
its validation error from the same :func:`validate`. The results are returned as plants
(:class:`plants.nomoto.Nomoto1`, :class:`plants.nomoto.Norrbin`, built from
an in-memory :class:`plants.parameters.ParameterSet`) or, for ARX, as a
discrete ``control.StateSpace``, with the fit error on a second record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from plants.errors import InputError
from plants.nomoto import Nomoto1, Norrbin
from plants.parameters import ParameterSet
from workbench.data.fit.optimise import Solution, solve
from workbench.data.fit.problem import FitProblem, window_errors
from workbench.data.fit.uncertainty import standard_errors
from workbench.data.fit.windows import Window
from workbench.data.records import Record
from workbench.dynamics.kernel import TrajectoryKernel

__all__ = [
    "YawData",
    "yaw_data",
    "ship_facts",
    "fit_kt",
    "fit_norrbin",
    "ARXModel",
    "fit_arx",
    "IdentifiedModel",
    "identify",
    "validate",
    "from_plant",
]

Array = NDArray[np.float64]

#: Esso Osaka 3 m model facts used when the ship file ``esso-osaka-3m`` is not
#: available: L_pp and B of the Esso Osaka 3 m model (Miyauchi et al. 2022); 35 deg rudder.
ESSO_3M = {"L": 3.0, "B": 0.48925, "delta_max": math.radians(35.0)}


@dataclass
class YawData:
    """The yaw channel of a record on a uniform grid.

    Attributes
    ----------
    t : ndarray
        Time from the window start, s.
    psi : ndarray
        Heading, unwrapped, rad.
    r : ndarray
        Yaw rate, rad/s.
    delta : ndarray
        Rudder angle, rad (held from t[k] to t[k+1]).
    speed : float
        Mean speed through water over the window, m/s.
    name : str
    window : tuple of float
        Start and end in record time, s.
    """

    t: Array
    psi: Array
    r: Array
    delta: Array
    speed: float
    name: str = ""
    window: tuple[float, float] = (0.0, 0.0)

    @property
    def dt(self) -> float:
        """Sample interval, s."""
        return float(self.t[1] - self.t[0])


def yaw_data(
    record: Record, start: float | None = None, end: float | None = None, margin: float = 5.0
) -> YawData:
    """Cut the manoeuvre out of a record.

    Default window: from ``margin`` s before the first time the rudder is held
    for 3 s or more at 80 % of the test angle (the 90th percentile of |delta|),
    at 60 % of the test speed or more,
    to the end of the last such hold or the propeller stop, whichever is first:
    the zig-zag proper, without the acceleration run-in and the stop at the end.

    Parameters
    ----------
    record : Record
    start, end : float, optional
        Window in record time, s.
    margin : float
        Lead-in before the first large rudder angle, s.

    Returns
    -------
    YawData
    """
    t = record.t
    dt = float(np.median(np.diff(t)))
    amp = np.abs(record.delta)
    big = amp >= 0.8 * np.quantile(amp, 0.9)
    # runs of large rudder lasting >= 3 s: the zig-zag proper (not short spikes)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], big.astype(int), [0]])))
    runs = [(a, b - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)
            if (b - a) * dt >= 3.0]
    if runs:
        # ... at test speed (not during the acceleration run-in)
        u_test = float(np.median(record.speed[big]))
        runs = [ab for ab in runs if record.speed[ab[0]] >= 0.6 * u_test]
    if not runs:
        raise InputError(f"record {record.name}: no rudder held for 3 s or more at test "
                         "speed (no manoeuvre found); give the window explicitly")
    if start is None:
        start = max(float(t[0]), float(t[runs[0][0]]) - margin)
    if end is None:
        end = float(t[runs[-1][1]])
        # the propeller stops at the end of a test: cut there
        i0 = runs[0][0]
        n_test = float(np.median(record.n[i0:runs[-1][1] + 1]))
        low = np.flatnonzero(np.abs(record.n[i0:]) < 0.9 * abs(n_test))
        if low.size:
            end = min(end, float(t[i0 + low[0] - 1]))
    if not (t[0] <= start < end <= t[-1] + 1e-9):
        raise InputError(
            f"window [{start}, {end}] s is not inside the record {record.name} "
            f"([{t[0]:.1f}, {t[-1]:.1f}] s) or is empty"
        )
    m = (t >= start - 1e-9) & (t <= end + 1e-9)
    if m.sum() < 20:
        raise InputError(f"window [{start}, {end}] s of {record.name} has fewer than 20 samples")
    tt = t[m]
    dt = float(np.median(np.diff(tt)))
    n = int(round((tt[-1] - tt[0]) / dt)) + 1
    grid = tt[0] + np.arange(n) * dt
    psi = np.unwrap(record.psi[m])
    return YawData(
        grid - grid[0],
        np.interp(grid, tt, psi),
        np.interp(grid, tt, record.r[m]),
        np.interp(grid, tt, record.delta[m]),
        float(np.mean(record.speed[m])),
        record.name,
        (float(tt[0]), float(tt[-1])),
    )


def ship_facts(ship: str | None = "esso-osaka-3m") -> dict[str, float]:
    """L, B, rudder limit and rate of the ship the records come from.

    From the ship file when registered, else :data:`ESSO_3M` (rudder rate
    then 5 deg/s as a placeholder for plants built from the fit).
    """
    if ship:
        from plants.registry import load_ship

        p = load_ship(ship)  # an unknown name is an error, never replaced by the Esso facts
        return {"L": p.length, "B": p.beam, "delta_max": p.rudder_limit,
                "delta_rate": p.rudder_rate}
    return {**ESSO_3M, "delta_rate": math.radians(5.0)}


def _cumtrapz(y: Array, dt: float) -> Array:
    return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * dt)])


def _cumhold(y: Array, dt: float) -> Array:
    """Integral of a zero-order-held signal."""
    return np.concatenate([[0.0], np.cumsum(y[:-1] * dt)])


def _problem(d: YawData, model: str, values: dict[str, float], free: list[str],
             lower: Array, upper: Array, initial: bool) -> FitProblem:
    """The K-T or Norrbin fit of one record as a :class:`FitProblem` on the kernel.

    The plant is the response model with L = 1 m and U0 = 1 m/s, so that its prime
    parameters are the dimensional K [1/s], T [s], n3 [s^2] and one compiled kernel
    serves every record. One window, the whole record, from the recorded heading
    and yaw rate; residuals of heading and yaw rate divided by their standard
    deviations over the record (x, y weighted 0, no prior); the rudder offset delta0
    is the input offset of ``delta`` (|delta0| at most the record's largest
    |delta|); with ``initial`` the initial yaw rate is estimated too (within the
    record's largest |r| of the first sample).
    """
    plant = _unit_plant(model, values)
    n = d.t.size - 1
    psi, r = d.psi, d.r
    target = np.column_stack([np.zeros(n + 1), np.zeros(n + 1), psi, np.full(n + 1, d.speed),
                              np.zeros(n + 1), r])
    win = Window(d.name, d.window[0], float(d.t[-1] - d.t[0]),
                 np.array([0.0, 0.0, psi[0], r[0]]), d.delta[:-1, None],
                 np.zeros((n, plant.nw)), np.diff(d.t), target)
    sp, sr = _weights(d)
    T = abs(float(values.get("T_prime", 1.0)))
    # RK4 steps of at most T/20 (one per sample for the usual T >> dt)
    sub = max(1, math.ceil(20.0 * float(np.max(np.diff(d.t))) / max(T, 1e-9) - 1e-9))
    sigma = {c: 1.0 for c in ("x", "y", "u", "v")} | {"psi": sp, "r": sr}
    sub = min(sub, 50)
    return FitProblem(plant, free, [win], sigma, {"x": 0.0, "y": 0.0}, lower, upper,
                      prior=0.0, substeps=sub, threads=1,
                      input_offsets={"delta": max(float(np.max(np.abs(d.delta))), 1e-3)},
                      free_initial={"r": max(float(np.max(np.abs(d.r))), 1e-6)} if initial
                      else None, chunk=_CHUNK,
                      kernel=_kernel(model, tuple(free), float(values.get("n1", 1.0)), sub),
                      wrap_heading=False)  # YawData headings are unwrapped


_CHUNK = 100  # kernel steps per compiled call (records of any length: the last is padded)


def _unit_plant(model: str, values: dict[str, float]) -> Nomoto1 | Norrbin:
    """The response model with L = 1 m, U0 = 1 m/s (prime = dimensional parameters)."""
    vals = {"L": 1.0, "B": 0.2, "U0": 1.0, "delta_max": math.pi / 2, "delta_rate": 1.0,
            **values}
    cls = Nomoto1 if model == "nomoto1" else Norrbin
    return cls(ParameterSet(f"{model}-unit", model, "nomoto", vals))


@lru_cache(maxsize=16)
def _kernel(model: str, free: tuple[str, ...], n1: float, substeps: int) -> TrajectoryKernel:
    """One kernel per model, branch of n1 and sub-steps, shared by every fit and validation
    (the free parameters are kernel inputs; the fixed ones are those of :func:`_unit_plant`)."""
    vals = {f: 1.0 for f in free} | ({"n1": n1, "n3": 0.0} if model == "norrbin" else {})
    return TrajectoryKernel(_unit_plant(model, vals), free, substeps=substeps, chunk=_CHUNK,
                            threads=1, input_offsets=("delta",))


def _weights(d: YawData) -> tuple[float, float]:
    return max(float(np.std(d.psi)), 1e-6), max(float(np.std(d.r)), 1e-9)


def _span(v: float) -> tuple[float, float]:
    """Bounds of a signed parameter started at v: v/20 to 20 v (sign kept)."""
    a, b = v / 20.0, 20.0 * v
    return (min(a, b), max(a, b))


def _solve(d: YawData, model: str, values: dict[str, float], free: list[str],
           bounds: list[tuple[float, float]], iterations: int = 100
           ) -> tuple[FitProblem, Solution]:
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    for i, f in enumerate(free):  # the start inside its bounds
        values[f] = float(np.clip(values[f], lo[i], hi[i]))
    prob = _problem(d, model, values, free, lo, hi, initial=True)
    return prob, solve(prob, "gauss-newton", iterations=iterations)


def fit_kt(d: YawData) -> dict[str, float]:
    """Fit T r' + r = K (delta - delta0) to a yaw record (see module docstring).

    Parameters
    ----------
    d : YawData

    Returns
    -------
    dict
        ``K`` [1/s], ``T`` [s], ``delta0`` [rad], ``r0`` [rad/s], ``cost`` (half the
        sum of squared weighted residuals) and the standard errors ``se_K``,
        ``se_T``, ``se_delta0`` (same units; see
        :func:`workbench.data.fit.uncertainty.standard_errors`).
    """
    dt = d.dt
    # equation error: psi - psi0 = -T (r - r0) + K int delta - c t
    Phi = np.column_stack([-(d.r - d.r[0]), _cumhold(d.delta, dt), -d.t])
    y = d.psi - d.psi[0]
    (T0, K0, c0), *_ = np.linalg.lstsq(Phi, y, rcond=None)
    if not (math.isfinite(T0) and abs(T0) > dt):
        T0 = 10.0 * dt
    if not (math.isfinite(K0) and K0 != 0):
        K0 = 1e-3
    _, sol = _solve(d, "nomoto1", {"K_prime": K0, "T_prime": T0}, ["K_prime", "T_prime"],
                    [_span(K0), _span(T0)])
    K, T, delta0, dr0 = sol.theta
    se = sol.standard_errors
    return {"K": float(K), "T": float(T), "delta0": float(delta0), "r0": float(d.r[0] + dr0),
            "cost": 0.5 * sol.ssr, "se_K": float(se[0]), "se_T": float(se[1]),
            "se_delta0": float(se[2])}


def fit_norrbin(d: YawData, n1: float | None = None) -> dict[str, float]:
    """Fit T r' + n1 r + n3 r^3 = K (delta - delta0) with n1 = +1 or -1.

    Parameters
    ----------
    d : YawData
    n1 : float, optional
        +1 or -1; default: both are fitted and the better kept. Each branch starts
        from the equation-error estimate and, when the signs agree, from the
        linear :func:`fit_kt` result with n3 = 0; the best output-error fit wins.

    Returns
    -------
    dict
        ``K`` [1/s], ``T`` [s], ``n1``, ``n3`` [s^2], ``delta0`` [rad], ``r0``, ``cost``
        and the standard errors ``se_K``, ``se_T``, ``se_n3``, ``se_delta0``.
    """
    cands = (1.0, -1.0) if n1 is None else (float(n1),)
    if any(c not in (1.0, -1.0) for c in cands):
        raise InputError(f"n1 = {n1!r}: expected +1 (course stable) or -1 (unstable)")
    dt = d.dt
    kt = fit_kt(d)
    rmax = max(float(np.max(np.abs(d.r))), 1e-6)
    n3_bound = (-100.0 / rmax**2, 100.0 / rmax**2)  # cubic term within 100 x the linear one
    best: dict[str, float] | None = None
    for c1 in cands:
        # start 1: equation error n1 (psi - psi0) = -T (r - r0) - n3 int r^3 + K int delta - c t
        Phi = np.column_stack([-(d.r - d.r[0]), -_cumtrapz(d.r**3, dt),
                               _cumhold(d.delta, dt), -d.t])
        (T0, n30, K0, _), *_ = np.linalg.lstsq(Phi, c1 * (d.psi - d.psi[0]), rcond=None)
        T0 = abs(T0) if abs(T0) > dt else 10 * dt
        starts = [(K0 if K0 != 0 else 1e-3, T0, n30)]
        # start 2: the linear K-T fit, when its sign of T matches this branch (n3 = 0)
        if kt["T"] * c1 > 0:
            starts.append((c1 * kt["K"], c1 * kt["T"], 0.0))
        for K_s, T_s, n3_s in starts:
            # a wrong branch of n1 converges slowly to a poor fit: cap the effort (the
            # right one converges in fewer than 30 iterations on the shared zig-zags)
            _, sol = _solve(d, "norrbin", {"K_prime": K_s, "T_prime": T_s, "n1": c1,
                                           "n3": n3_s}, ["K_prime", "T_prime", "n3"],
                            [_span(K_s), _span(T_s), n3_bound], iterations=40)
            K, T, n3, delta0, dr0 = sol.theta
            out = {"K": float(K), "T": float(T), "n1": c1, "n3": float(n3),
                   "delta0": float(delta0), "r0": float(d.r[0] + dr0), "cost": 0.5 * sol.ssr}
            if best is None or out["cost"] < best["cost"]:
                se = sol.standard_errors
                out.update({"se_K": float(se[0]), "se_T": float(se[1]),
                            "se_n3": float(se[2]), "se_delta0": float(se[3])})
                best = out
    assert best is not None
    return best


@dataclass
class ARXModel:
    """ARX model r_k = sum_i a_i r_{k-i} + sum_j b_j delta_{k-j} + c.

    Attributes
    ----------
    a : ndarray, shape (na,)
    b : ndarray, shape (nb,)
        b[0] multiplies delta_{k-1} (one-sample delay).
    c : float
        Constant (rudder offset effect), rad/s.
    dt : float
        Sample interval, s.
    aic : dict
        AIC of every (na, nb) tried.
    se : dict
        Standard errors of ``a1..``, ``b1..``, ``c`` (units of each), from the
        regression by the shared definition
        (:func:`workbench.data.fit.uncertainty.standard_errors`: sigma^2 (Phi^T Phi)^-1
        with sigma^2 the equation error's SSR over N - p).
    """

    a: Array
    b: Array
    c: float
    dt: float
    aic: dict[str, float] = field(default_factory=dict)
    se: dict[str, float] = field(default_factory=dict)

    @property
    def na(self) -> int:
        """Autoregressive order."""
        return int(self.a.size)

    @property
    def nb(self) -> int:
        """Input order."""
        return int(self.b.size)

    def simulate(self, delta: ArrayLike, r_init: ArrayLike) -> Array:
        """Output-error simulation on the model's grid.

        Parameters
        ----------
        delta : array_like
            Rudder, rad, sampled at :attr:`dt`.
        r_init : array_like
            The first max(na, nb) yaw-rate samples (taken as given), rad/s.
        """
        u = np.asarray(delta, dtype=float)
        n0 = max(self.na, self.nb)
        r = np.empty(u.size)
        r[:n0] = np.asarray(r_init, dtype=float)[:n0]
        for k in range(n0, u.size):
            r[k] = (self.a @ r[k - self.na:k][::-1] + self.b @ u[k - self.nb:k][::-1] + self.c)
        return r

    def statespace(self) -> control.StateSpace:
        """Discrete ``control.StateSpace`` (dt) from delta [rad] to r [rad/s], c dropped."""
        den = np.concatenate([[1.0], -self.a])
        num = np.concatenate([[0.0], self.b])
        n = max(den.size, num.size)
        den = np.concatenate([den, np.zeros(n - den.size)])
        num = np.concatenate([num, np.zeros(n - num.size)])
        return control.ss(control.tf(num, den, self.dt), inputs="delta", outputs="r")

    def continuous(self) -> control.StateSpace:
        """Continuous-time equivalent: the exact inverse of the zero-order hold.

        With the discrete realisation (A, B, C, D) the matrix logarithm of
        [[A, B], [0, I]] divided by dt is [[Ac, Bc], [0, 0]] (Franklin, Powell &
        Workman, Digital Control of Dynamic Systems, 3rd ed., Sec. 4.3.3).

        Raises
        ------
        InputError
            A discrete pole on the negative real axis (no real continuous equivalent).
        """
        from scipy.linalg import logm

        sysd = self.statespace()
        A, B = np.asarray(sysd.A), np.asarray(sysd.B)
        n, m = B.shape
        M = np.block([[A, B], [np.zeros((m, n)), np.eye(m)]])
        Lg = logm(M) / self.dt
        if np.max(np.abs(np.imag(Lg)), initial=0.0) > 1e-8 * (1 + np.max(np.abs(Lg))):
            raise InputError("ARX model has a pole on the negative real axis: "
                             "no real continuous-time equivalent")
        Lg = np.real(Lg)
        return control.ss(Lg[:n, :n], Lg[:n, n:], np.asarray(sysd.C), np.asarray(sysd.D),
                          inputs="delta", outputs="r")

    def dc_gain(self) -> float:
        """Steady-state r per rad of rudder, 1/s (the Nomoto K of the ARX model)."""
        return float(self.b.sum() / (1.0 - self.a.sum()))


def fit_arx(d: YawData, dt: float = 1.0, max_order: int = 4,
            criterion: str = "simulation") -> ARXModel:
    """ARX fit with orders chosen by AIC among the stable fits (module docstring).

    Parameters
    ----------
    d : YawData
    dt : float
        Resampling interval, s (a multiple of the record's).
    max_order : int
        Largest na and nb tried.
    criterion : str
        ``simulation`` (default): V in the AIC is the mean squared *simulation*
        (output) error of each least-squares ARX fit, which selects the model
        for its use as a plant; ``prediction``: the classical one-step
        prediction error (Akaike 1974), which on smooth, oversampled ship
        records tends to pick high orders that simulate poorly.

    Raises
    ------
    InputError
        Too few samples, or no stable fit.

    Returns
    -------
    ARXModel
    """
    if criterion not in ("simulation", "prediction"):
        raise InputError(f"criterion = {criterion!r}: expected 'simulation' or 'prediction'")
    if isinstance(dt, bool) or not isinstance(dt, int | float) or not (
            math.isfinite(dt) and dt > 0):
        raise InputError(f"arx_dt = {dt!r}: expected a finite sample interval > 0, s")
    step = max(1, int(round(dt / d.dt)))
    r = d.r[::step]
    u = d.delta[::step]
    h = d.dt * step
    n0 = max_order
    N = r.size - n0
    if N < 4 * (2 * max_order + 1):
        raise InputError(f"record {d.name}: {r.size} samples at {h} s are too few for ARX")
    best = None
    table: dict[str, float] = {}
    y = r[n0:]
    for na in range(1, max_order + 1):
        for nb in range(1, max_order + 1):
            cols = [r[n0 - i:r.size - i] for i in range(1, na + 1)]
            cols += [u[n0 - j:u.size - j] for j in range(1, nb + 1)]
            Phi = np.column_stack([*cols, np.ones(N)])
            th, *_ = np.linalg.lstsq(Phi, y, rcond=None)
            stable = np.all(np.abs(np.roots(np.concatenate([[1.0], -th[:na]]))) < 1.0)
            if criterion == "simulation":
                sim = ARXModel(th[:na], th[na:na + nb], float(th[-1]), h).simulate(u, r)
                V = float(np.mean((sim[n0:] - y) ** 2))
            else:
                V = float(np.mean((y - Phi @ th) ** 2))
            aic = N * math.log(max(V, 1e-300)) + 2 * (na + nb + 1)
            table[f"{na},{nb}"] = aic
            if stable and (best is None or aic < best[0]):
                best = (aic, na, nb, th)
    if best is None:
        raise InputError(f"record {d.name}: no stable ARX model up to order {max_order}")
    _, na, nb, th = best
    cols = [r[n0 - i:r.size - i] for i in range(1, na + 1)]
    cols += [u[n0 - j:u.size - j] for j in range(1, nb + 1)]
    Phi = np.column_stack([*cols, np.ones(N)])
    res = y - Phi @ th
    se_v, _ = standard_errors(Phi.T @ Phi, float(res @ res), N)
    names = [f"a{i + 1}" for i in range(na)] + [f"b{j + 1}" for j in range(nb)] + ["c"]
    return ARXModel(th[:na], th[na:na + nb], float(th[-1]), h, table,
                    {k: float(v) for k, v in zip(names, se_v, strict=True)})


@dataclass
class IdentifiedModel:
    """Result of :func:`identify`.

    Attributes
    ----------
    model : str
        ``kt``, ``norrbin`` or ``arx``.
    parameters : dict
        Dimensional and prime parameters.
    plant : Plant or None
        A plant built from the fit (``kt``: Nomoto1, ``norrbin``: Norrbin).
    arx : ARXModel or None
    fit_rmse : float
        RMS yaw-rate error of the simulated model, rad/s, on the validation
        record if one was given, else on the identification record.
    info : dict
        Records, windows, heading RMS error, speeds.
    """

    model: str
    parameters: dict[str, float]
    plant: Any = None
    arx: ARXModel | None = None
    fit_rmse: float = math.nan
    info: dict[str, Any] = field(default_factory=dict)

    def as_json(self) -> dict[str, Any]:
        """The CLI document: ``model``, ``parameters``, ``fit_rmse`` and details."""
        out = {"model": self.model, "parameters": self.parameters, "fit_rmse": self.fit_rmse}
        out.update(self.info)
        return out


def _params_at(model: IdentifiedModel, U: float) -> dict[str, float]:
    p = model.parameters
    L = p["L"]
    return {"K": p["K_prime"] * U / L, "T": p["T_prime"] * L / U,
            "n3": p.get("n3_prime", 0.0) * (L / U) ** 2}


def validate(model: IdentifiedModel, d: YawData) -> dict[str, float]:
    """Simulate an identified model on another record's rudder and compare.

    Every fitted parameter is used unchanged, the rudder offset delta0 (ARX: the
    constant c) included: nothing is estimated on the validation record.
    Response models are carried over in the prime system (K', T', n3' at the
    record's mean speed) and simulated by the fit's kernel, scored by
    :func:`workbench.data.fit.window_errors`; the initial yaw rate and heading
    are the record's first samples. ARX models (a difference equation, no plant)
    are simulated by :meth:`ARXModel.simulate`.

    Parameters
    ----------
    model : IdentifiedModel
    d : YawData

    Returns
    -------
    dict
        ``rmse_r`` [rad/s], ``rmse_psi`` [rad] and ``offset`` (the fitted one: rad,
        or rad/s for ARX).
    """
    if model.arx is not None:
        m = model.arx
        step = max(1, int(round(m.dt / d.dt)))
        r_meas = d.r[::step]
        r = m.simulate(d.delta[::step], r_meas)
        psi = d.psi[0] + _cumtrapz(r, m.dt)
        return {"rmse_r": float(np.sqrt(np.mean((r - r_meas) ** 2))),
                "rmse_psi": float(np.sqrt(np.mean((psi - d.psi[::step]) ** 2))),
                "offset": m.c}
    off = model.parameters["delta0"]
    q = _params_at(model, d.speed)
    if model.model == "kt":
        kind, vals, free = "nomoto1", {"K_prime": q["K"], "T_prime": q["T"]}, ["K_prime",
                                                                                "T_prime"]
    else:
        kind, free = "norrbin", ["K_prime", "T_prime", "n3"]
        vals = {"K_prime": q["K"], "T_prime": q["T"], "n1": model.parameters["n1"],
                "n3": q["n3"]}
    theta = np.array([*(vals[f] for f in free), off])
    wide = np.abs(theta[:-1]) + 1.0
    prob = _problem(d, kind, vals, free, -wide, wide, initial=False)
    (row,) = window_errors(prob, theta)
    return {"rmse_r": math.radians(row["yaw_rate_error_rms_deg_s"]),
            "rmse_psi": math.radians(row["heading_error_rms_deg"]), "offset": off}


def from_plant(plant: Any, delta0: float) -> IdentifiedModel:
    """A stored identified response model (a ``nomoto1`` or ``norrbin`` ship) for :func:`validate`.

    Parameters
    ----------
    plant : Nomoto1 or Norrbin
        The ship, e.g. ``load_ship("esso-osaka-3m-norrbin")``.
    delta0 : float
        The rudder offset fitted with it, rad (its file's provenance names it).

    Returns
    -------
    IdentifiedModel
        ``kt`` or ``norrbin`` with the plant's prime parameters.

    Raises
    ------
    InputError
        A plant that is not a first-order response model.
    """
    p = plant.p
    kind = {"nomoto1": "kt", "norrbin": "norrbin"}.get(plant.params.model)
    if kind is None:
        raise InputError(f"plant {plant.name!r} (model {plant.params.model!r}): expected a "
                         "'nomoto1' or 'norrbin' response model")
    params = {"K_prime": float(p["K_prime"]), "T_prime": float(p["T_prime"]),
              "L": float(p["L"]), "U": float(p["U0"]), "delta0": float(delta0)}
    if kind == "norrbin":
        params.update({"n1": float(p["n1"]), "n3_prime": float(p["n3"])})
    return IdentifiedModel(kind, params, plant=plant)


def _plant_parameters(name: str, model: str, values: dict[str, float], source: str
                      ) -> ParameterSet:
    return ParameterSet(
        name=name, model=model, family="nomoto", values=values,
        provenance={"paper": f"identified by workbench.data.identify from record {source}"},
        description=f"{model} model identified from {source}",
    )


def identify(
    record: Record | YawData,
    model: str = "kt",
    validation: Record | YawData | None = None,
    ship: str | None = "esso-osaka-3m",
    facts: dict[str, float] | None = None,
    arx_dt: float = 1.0,
) -> IdentifiedModel:
    """Identify a response model from a record and score it on another.

    Parameters
    ----------
    record : Record or YawData
        Identification record (a Record is windowed by :func:`yaw_data`).
    model : str
        ``kt``, ``norrbin`` or ``arx``.
    validation : Record or YawData, optional
        Second record for ``fit_rmse``, simulated with every fitted parameter
        (rudder offset included) unchanged, see :func:`validate`; without it the
        identification record.
    ship : str, optional
        Ship whose L, B and rudder limits make the prime system and the plant.
    facts : dict, optional
        ``L``, ``B``, ``delta_max``, ``delta_rate`` overriding ``ship``.
    arx_dt : float
        ARX sample interval, s.

    Returns
    -------
    IdentifiedModel
    """
    if model not in ("kt", "norrbin", "arx"):
        raise InputError(f"model = {model!r}: expected 'kt', 'norrbin' or 'arx'")
    for arg, value in (("record", record), ("validation", validation)):
        if not (isinstance(value, Record | YawData) or (arg == "validation" and value is None)):
            raise InputError(f"{arg} = {type(value).__name__} object {value!r:.60}: expected a "
                             "Record (workbench.read_record(path)) or YawData")
    d = record if isinstance(record, YawData) else yaw_data(record)
    f = dict(facts) if facts is not None else ship_facts(ship)
    missing = [k for k in ("L", "delta_max", "delta_rate") if k not in f]
    if missing:
        raise InputError(f"facts = {facts!r}: {', '.join(missing)} missing; expected L (m), "
                         "delta_max (rad) and delta_rate (rad/s), optionally B (m)")
    L, U = f["L"], d.speed
    base = {"L": L, "B": f.get("B", L / 6), "U0": U, "delta_max": f["delta_max"],
            "delta_rate": f["delta_rate"]}
    info: dict[str, Any] = {"record": d.name, "window_s": list(d.window), "speed": U}
    if model == "kt":
        fit = fit_kt(d)
        params = {"K": fit["K"], "T": fit["T"], "K_prime": fit["K"] * L / U,
                  "T_prime": fit["T"] * U / L, "delta0": fit["delta0"], "L": L, "U": U}
        plant = Nomoto1(_plant_parameters(f"{d.name}-kt", "nomoto1",
                                          {**base, "K_prime": params["K_prime"],
                                           "T_prime": params["T_prime"]}, d.name))
        res = IdentifiedModel("kt", params, plant=plant)
    elif model == "norrbin":
        fit = fit_norrbin(d)
        params = {"K": fit["K"], "T": fit["T"], "n1": fit["n1"], "n3": fit["n3"],
                  "c3": fit["n3"], "K_prime": fit["K"] * L / U, "T_prime": fit["T"] * U / L,
                  "n3_prime": fit["n3"] * (U / L) ** 2, "delta0": fit["delta0"], "L": L, "U": U}
        plant = Norrbin(_plant_parameters(
            f"{d.name}-norrbin", "norrbin",
            {**base, "K_prime": params["K_prime"], "T_prime": params["T_prime"],
             "n1": fit["n1"], "n3": params["n3_prime"]}, d.name))
        res = IdentifiedModel("norrbin", params, plant=plant)
    else:
        arx = fit_arx(d, arx_dt)
        params = {"na": arx.na, "nb": arx.nb, "dt": arx.dt, "c": arx.c,
                  **{f"a{i + 1}": float(v) for i, v in enumerate(arx.a)},
                  **{f"b{j + 1}": float(v) for j, v in enumerate(arx.b)},
                  "K": arx.dc_gain(), "K_prime": arx.dc_gain() * L / U, "L": L, "U": U}
        res = IdentifiedModel("arx", params, arx=arx)
        info["aic"] = arx.aic
    info["standard_errors"] = (dict(arx.se) if model == "arx" else
                               {k[3:]: v for k, v in fit.items() if k.startswith("se_")})
    own = validate(res, d)
    info["fit_rmse_identification"] = own["rmse_r"]
    from workbench.data.identify_checks import degeneracy

    info["degenerate"] = degeneracy(res, d, own)  # empty for a usable model
    info["fit_rmse_psi_identification"] = own["rmse_psi"]
    if validation is not None:
        dv = validation if isinstance(validation, YawData) else yaw_data(validation)
        val = validate(res, dv)
        # validation_offset and fit_rmse_fixed_offset are kept for the JSON contract: the
        # offset is the fitted one, so the latter equals fit_rmse
        info.update({"validation_record": dv.name, "validation_window_s": list(dv.window),
                     "validation_speed": dv.speed, "fit_rmse_psi": val["rmse_psi"],
                     "validation_offset": val["offset"],
                     "fit_rmse_fixed_offset": val["rmse_r"]})
        res.fit_rmse = val["rmse_r"]
    else:
        info.update({"validation_record": None, "fit_rmse_psi": own["rmse_psi"]})
        res.fit_rmse = own["rmse_r"]
    res.info = info
    return res
