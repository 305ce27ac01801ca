"""Kalman-filter building blocks shared by the observers (hot path, no allocation games).

- :func:`joseph_update`: the measurement update with the Joseph-form
  covariance, with closed-form inverses of the 1x1 and 2x2 innovation
  covariance (exact formulas; ``numpy.linalg`` is used for larger ``S``),
- :func:`check_dt`: validation of a prediction interval,
- :func:`check_channel` and :func:`measurement`: the channel, shape and
  finiteness check of a measurement, common to every observer,
- :class:`InnovationGate` (:func:`gate_of`): the chi-square innovation gate
  that :func:`joseph_update` applies, and the counts of rejected (non-finite)
  and gated (outlier) measurements of each observer.

Bucy & Joseph (1968), *Filtering for Stochastic Processes with Applications
to Guidance*, for the Joseph form; Bar-Shalom, Li & Kirubarajan (2001),
Sec. 5.4, for the NIS ``nu^T S^-1 nu``.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from observers.consistency import nis as _nis_checked
from plants.core import compile_function
from plants.errors import InputError, ShapeError

__all__ = ["CHANNELS", "check_channel", "check_dt", "all_finite", "measurement",
           "joseph_update", "Buffers", "thread_buffers", "InnovationGate", "gate_of",
           "reinitialise", "inflate", "joseph_buffers", "joseph_expressions",
           "DEFAULT_GATE_PROBABILITY", "MAX_INFLATION"]

Array = NDArray[np.float64]

#: Measurement channels of the workbench (``workbench.sim.sensors``) plus ``truth``.
#: An observer ignores the known channels it does not use (so one observer
#: works in any sensor set) and rejects unknown ones.
CHANNELS = ("gnss", "heading", "rot", "log", "wind", "truth")


def check_channel(observer: Any, channel: str) -> bool:
    """True if ``observer`` uses ``channel``; False for another known channel.

    Parameters
    ----------
    observer : Observer
        Any object with a ``measurements`` tuple of channel names.
    channel : str
        Channel of the measurement.

    Raises
    ------
    InputError
        ``channel`` is not a workbench channel.
    """
    if channel in observer.measurements:
        return True
    if channel in CHANNELS:
        return False
    raise InputError(
        f"channel = {channel!r}: expected one of {', '.join(CHANNELS)} "
        f"({type(observer).__name__} uses {', '.join(observer.measurements)})"
    )


#: Largest covariance inflation of a re-initialisation (:class:`InnovationGate`).
MAX_INFLATION = 1e12

#: Default probability of the chi-square innovation gate: a measurement whose
#: NIS exceeds the ``p``-quantile of chi-square with ``m`` degrees of freedom is
#: dropped (for m = 2 the bound is 18.4; a consistent filter drops 1 in 10^4).
DEFAULT_GATE_PROBABILITY = 0.9999


class InnovationGate:
    """Chi-square gate on the innovation, with the counts of what it kept out.

    A measurement whose normalised innovation squared ``nu^T S^-1 nu`` exceeds
    the ``probability`` quantile of the chi-square distribution with ``m``
    degrees of freedom is an outlier for a consistent filter (Bar-Shalom, Li &
    Kirubarajan 2001, Sec. 5.4) and is dropped. After ``max_consecutive``
    drops in a row the filter is taken to be lost (a real jump, a bad prior)
    and re-initialised on the next measurement: the covariance of the measured
    states is inflated (:func:`inflate`) by
    the smallest power of ten (at most :data:`MAX_INFLATION`) that brings that
    measurement's NIS inside the gate, and the update is applied with the
    inflated covariance, so the estimate re-acquires with an honest
    uncertainty (never with the old, overconfident one). A measurement that no
    inflation brings inside the gate is dropped. A singular innovation
    covariance is a rejected update (``rejected_singular``), never an error.

    Parameters
    ----------
    probability : float
        In (0, 1]; 1 disables the gate (the bound is infinite).
    max_consecutive : int
        Drops in a row (per channel) after which one measurement is let through (>= 1).

    Attributes
    ----------
    rejected_nonfinite : int
        Measurements with a NaN or infinite component (never applied).
    gated : int
        Measurements dropped by the gate.
    rejected_singular : int
        Updates whose innovation covariance was singular (not applied).
    reinitialised : int
        Re-initialisations with an inflated covariance after ``max_consecutive`` drops.
    """

    def __init__(self, probability: float = DEFAULT_GATE_PROBABILITY,
                 max_consecutive: int = 5) -> None:
        p = float(probability)
        if not (0.0 < p <= 1.0):
            raise InputError(f"gate_probability = {probability!r}: expected a probability "
                             "in (0, 1] (1 disables the innovation gate)")
        if int(max_consecutive) < 1:
            raise InputError(f"max_consecutive = {max_consecutive!r}: expected an integer >= 1")
        self.probability = p
        self.max_consecutive = int(max_consecutive)
        self._bounds: dict[int, float] = {}
        self.rejected_nonfinite = 0
        self.gated = 0
        self.rejected_singular = 0
        self.reinitialised = 0
        self.channel = ""  # set by measurement(): drops in a row are counted per channel
        self._runs: dict[str, int] = {}

    def bound(self, m: int) -> float:
        """The NIS bound for ``m`` measurements (chi-square ``probability`` quantile)."""
        b = self._bounds.get(m)
        if b is None:
            if self.probability >= 1.0:
                b = math.inf
            else:
                from scipy.stats import chi2

                b = float(chi2.ppf(self.probability, m))
            self._bounds[m] = b
        return b

    def accept(self, nis: float, m: int) -> bool:
        """True if an innovation of NIS ``nis`` (m components) is inside the gate.

        Outside it, the measurement is dropped and counted, unless the channel has
        had ``max_consecutive`` drops in a row (:meth:`lost` is then True and the
        caller re-initialises, :func:`reinitialise`).
        """
        if nis <= self.bound(m):
            self._runs[self.channel] = 0
            return True
        if not self.lost():
            self._runs[self.channel] = self._runs.get(self.channel, 0) + 1
            self.gated += 1
        return False

    def lost(self) -> bool:
        """True when the current channel has had ``max_consecutive`` drops in a row."""
        return self._runs.get(self.channel, 0) >= self.max_consecutive

    def inflation(self, P: Array, residual: Array, H: Array, R: Array) -> float | None:
        """The smallest ``10**k`` (k = 1 .. 12) putting the innovation inside the gate.

        None when none does (the measurement is inconsistent even with an
        uncertain state) or ``S`` stays singular.
        """
        m = residual.shape[0]
        HPH = H @ P @ H.T
        for k in range(1, int(round(math.log10(MAX_INFLATION))) + 1):
            S = 10.0 ** k * HPH + R
            try:
                v = float(residual @ np.linalg.solve(S, residual))
            except np.linalg.LinAlgError:
                return None
            if math.isfinite(v) and v <= self.bound(m):
                return 10.0 ** k
        return None

    def reset(self) -> None:
        """Zero the counts (the bound and probability stay)."""
        self.rejected_nonfinite = 0
        self.gated = 0
        self.rejected_singular = 0
        self.reinitialised = 0
        self._runs.clear()

    def restore(self, gated: int, runs: Mapping[str, int], channel: str | None) -> None:
        """Set the counts a loop that ran its filter elsewhere (the workbench's compiled
        tick) reached from a reset, as :meth:`accept` would have left them.

        Parameters
        ----------
        gated : int
            Measurements dropped.
        runs : mapping
            Drops in a row per channel, the channels in the order of their first
            measurement.
        channel : str or None
            The channel of the last measurement (None: none, the channel stays).
        """
        self.gated = int(gated)
        self._runs = {str(ch): int(v) for ch, v in runs.items()}
        if channel is not None:
            self.channel = channel

    def diagnostics(self) -> dict[str, float]:
        """``meas_rejected_nonfinite``, ``meas_gated``, ``meas_rejected_singular`` and
        ``meas_reinitialised`` (counts since the last reset)."""
        return {"meas_rejected_nonfinite": float(self.rejected_nonfinite),
                "meas_gated": float(self.gated),
                "meas_rejected_singular": float(self.rejected_singular),
                "meas_reinitialised": float(self.reinitialised)}


def gate_of(observer: Any) -> InnovationGate:
    """The :class:`InnovationGate` of ``observer`` (created with the default on first use).

    Set ``observer.gate_probability`` before the first update, or replace
    ``observer.innovation_gate``, to configure it.
    """
    g = getattr(observer, "innovation_gate", None)
    if g is None:
        g = InnovationGate(getattr(observer, "gate_probability", DEFAULT_GATE_PROBABILITY))
        observer.innovation_gate = g
    return g


def measurement(observer: Any, channel: str, z: ArrayLike, m: int) -> Array | None:
    """``z`` as a float array of shape ``(m,)``, or None if ``observer`` ignores ``channel``.

    A measurement with a NaN or infinite component is rejected (None) and
    counted in the observer's gate (:func:`gate_of`): one bad sample never
    reaches the estimate.

    Parameters
    ----------
    observer : Observer
        The observer (its ``measurements`` decide which channels it uses).
    channel : str
        Channel of the measurement.
    z : array_like, shape (m,)
        The measurement, SI units.
    m : int
        Expected size of ``z``.

    Raises
    ------
    InputError
        Unknown channel.
    ShapeError
        ``z`` is not of shape ``(m,)``.
    """
    if not check_channel(observer, channel):
        return None
    zz = np.asarray(z, dtype=float)
    if zz.shape != (m,):
        raise ShapeError(f"{channel} measurement z: expected shape ({m},), got {zz.shape}")
    gate = gate_of(observer)
    gate.channel = channel
    if not all_finite(zz):
        gate.rejected_nonfinite += 1
        return None
    return zz


def all_finite(a: Array) -> bool:
    """Whether every element of the float array ``a`` is finite (``np.isfinite(a).all()``).

    One sum of the elements as plain floats (a NaN or infinity makes it NaN or
    infinite); a sum of finite elements that overflows falls back to numpy's test.
    Cheaper than the ufunc for the few elements of a filter's state and covariance.
    """
    s = sum(a.ravel().tolist())
    return s - s == 0.0 or bool(np.isfinite(a).all())


def check_dt(dt: float) -> float:
    """``dt`` as a float, checked finite and >= 0 (s).

    Raises
    ------
    InputError
        ``dt`` is negative, NaN or infinite.
    """
    d = float(dt)
    if not math.isfinite(d) or d < 0:
        raise InputError(f"dt = {d!r}: expected a finite number >= 0 s")
    return d


def joseph_expressions(x: Any, P: Any, nu: Any, H: Any, R: Any, n: int,
                       m: int) -> tuple[Any, Any, Any, Any]:
    """The Joseph-form update as CasADi SX expressions (the arithmetic of
    :func:`joseph_update`'s compiled function, for any code that builds it into a larger
    function).

    Parameters
    ----------
    x, P, nu, H, R : casadi.SX
        State (n), covariance (n, n), residual (m), measurement matrix (m, n) and
        measurement noise (m, m), in the filter's units.
    n, m : int
        Number of states and of measurements (m = 1 or 2: ``S^-1`` in closed form,
        the reciprocal or the adjugate over the determinant).

    Returns
    -------
    tuple
        ``x+``, ``P+`` (symmetrised), the NIS and ``det S``.
    """
    PHt = P @ H.T
    S = H @ PHt + R
    if m == 1:
        det = S[0, 0]
        Sinv = 1.0 / det
    else:
        det = S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]
        Sinv = ca.vertcat(ca.horzcat(S[1, 1], -S[0, 1]),
                          ca.horzcat(-S[1, 0], S[0, 0])) / det
    K = PHt @ Sinv
    IKH = ca.SX.eye(n) - K @ H
    Pn = IKH @ P @ IKH.T + K @ R @ K.T
    Pn = 0.5 * (Pn + Pn.T)
    return x + K @ nu, Pn, nu.T @ Sinv @ nu, det


def _joseph_function(n: int, m: int) -> ca.Function:
    """The Joseph update for n states and m = 1 or 2 measurements as a compiled function.

    Inputs ``x`` (n), ``P`` (n*n, row-major), ``nu`` (m), ``H`` (m*n, row-major),
    ``R`` (m*m, row-major); outputs ``x+`` (n), ``P+`` (n*n, row-major), the NIS
    and ``det S``. ``S^-1`` is the exact closed form (reciprocal; adjugate over
    determinant).
    """
    key = (n, m)
    f = _FUNCTIONS.get(key)
    if f is None:
        x = ca.SX.sym("x", n)
        p = ca.SX.sym("P", n * n)
        nu = ca.SX.sym("nu", m)
        hh = ca.SX.sym("H", m * n)
        rr = ca.SX.sym("R", m * m)
        P = ca.reshape(p, n, n).T  # CasADi reshapes column-major: the transpose is row-major
        H = ca.reshape(hh, n, m).T
        R = ca.reshape(rr, m, m).T
        xn, Pn, nis, det = joseph_expressions(x, P, nu, H, R, n, m)
        f = compile_function(ca.Function(
            f"joseph_{n}x{m}", [x, p, nu, hh, rr],
            [xn, ca.reshape(Pn.T, n * n, 1), nis, det],
            ["x", "P", "nu", "H", "R"], ["x_post", "P_post", "nis", "det_S"]))
        _FUNCTIONS[key] = f
    return f


_FUNCTIONS: dict[tuple[int, int], ca.Function] = {}
_LOCAL = threading.local()  # evaluation buffers per thread (a filter may run in any thread)


class Buffers:
    """Preallocated argument and result arrays of a compiled CasADi function.

    Matrices are passed row-major (the function reshapes them); ``evaluate()``
    reads :attr:`args` and writes :attr:`res` in place.

    Parameters
    ----------
    function : casadi.Function
        Dense inputs and outputs.
    shapes_in, shapes_out : sequence of tuple
        numpy shapes of the arguments and results (sizes must match the function's).
    """

    def __init__(self, function: ca.Function, shapes_in: tuple[tuple[int, ...], ...],
                 shapes_out: tuple[tuple[int, ...], ...]) -> None:
        self._keep, self.evaluate = function.buffer()
        self.args = [np.zeros(sh) for sh in shapes_in]
        self.res = [np.zeros(sh) for sh in shapes_out]
        for i, a in enumerate(self.args):
            self._keep.set_arg(i, memoryview(a.reshape(-1)))
        for i, a in enumerate(self.res):
            self._keep.set_res(i, memoryview(a.reshape(-1)))


def thread_buffers(key: Any, make: Any) -> Buffers:
    """The :class:`Buffers` of ``key`` for the calling thread (``make()`` builds them once)."""
    cache = getattr(_LOCAL, "buffers", None)
    if cache is None:
        cache = _LOCAL.buffers = {}
    b = cache.get(key)
    if b is None:
        b = cache[key] = make()
    return b


def joseph_update(x: Array, P: Array, residual: Array, H: Array,
                  R: Array, gate: InnovationGate | None = None) -> tuple[Array, Array, float]:
    """Kalman measurement update with the Joseph-form covariance.

    ``K = P H^T S^-1``, ``x+ = x + K nu``,
    ``P+ = (I - K H) P (I - K H)^T + K R K^T`` (symmetric and positive
    semi-definite for any gain; Bucy & Joseph 1968). For one or two
    measurements (every workbench channel) the update is one compiled CasADi
    function (:func:`plants.core.compile_function`) with the exact closed-form
    ``S^-1`` (reciprocal; adjugate over determinant), evaluated in preallocated
    buffers; larger ``m`` go through ``numpy.linalg.solve``.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Prior state.
    P : ndarray, shape (n, n)
        Prior covariance.
    residual : ndarray, shape (m,)
        Innovation ``z - h(x)``, angle components already wrapped.
    H : ndarray, shape (m, n)
        Measurement Jacobian.
    R : ndarray, shape (m, m)
        Measurement noise covariance.
    gate : InnovationGate, optional
        Innovation gate: when it drops the measurement (NIS above its bound),
        ``S`` is singular or the update is not finite, the prior ``x``, ``P`` are
        returned unchanged (copies) with the NIS (NaN for a singular ``S``); after
        its ``max_consecutive`` drops in a row the update is applied with the
        inflated covariance of :meth:`InnovationGate.inflation`. Without a gate
        every finite update is applied.

    Returns
    -------
    x_post, P_post, nis : ndarray, ndarray, float
        Posterior state and covariance, and the NIS ``nu^T S^-1 nu`` of this
        innovation (dimensionless).

    Raises
    ------
    numpy.linalg.LinAlgError
        ``S`` is singular and no gate was given.
    """
    m = residual.shape[0]
    if gate is not None:
        if not all_finite(residual):
            gate.rejected_nonfinite += 1
            return x.copy(), P.copy(), math.nan
        try:
            xp, Pp, v = _joseph_plain(x, P, residual, H, R)
        except np.linalg.LinAlgError:
            gate.rejected_singular += 1
            return x.copy(), P.copy(), math.nan
        lost = gate.lost()  # max_consecutive drops in a row before this measurement
        if not gate.accept(v, m):
            if not lost:
                return x.copy(), P.copy(), v
            return reinitialise(x, P, residual, H, R, gate, v)
        if not (all_finite(xp) and all_finite(Pp)):
            gate.rejected_nonfinite += 1
            return x.copy(), P.copy(), v
        return xp, Pp, v
    return _joseph_plain(x, P, residual, H, R)


def _joseph_buffers(n: int, m: int) -> Buffers:
    return Buffers(_joseph_function(n, m), ((n,), (n, n), (m,), (m, n), (m, m)),
                   ((n,), (n, n), (1,), (1,)))


def joseph_buffers(n: int, m: int) -> Buffers:
    """The calling thread's :class:`Buffers` of the compiled Joseph update (m = 1 or 2).

    Arguments ``x`` (n), ``P`` (n, n), ``nu`` (m), ``H`` (m, n), ``R`` (m, m); results
    ``x+``, ``P+``, the NIS and ``det S`` (:func:`joseph_update` uses the same ones,
    so a filter's own loop can write its constant ``H`` and ``R`` once).
    """
    return thread_buffers(("joseph", n, m), lambda: _joseph_buffers(n, m))


def _joseph_plain(x: Array, P: Array, residual: Array, H: Array,
                  R: Array) -> tuple[Array, Array, float]:
    """:func:`joseph_update` without a gate (raises LinAlgError on a singular ``S``)."""
    m = residual.shape[0]
    n = x.shape[0]
    if m > 2:
        return _joseph_numpy(x, P, residual, H, R)
    cache = getattr(_LOCAL, "buffers", None)
    b = cache.get(("joseph", n, m)) if cache is not None else None
    if b is None:
        b = thread_buffers(("joseph", n, m), lambda: _joseph_buffers(n, m))
    bx, bP, bnu, bH, bR = b.args
    bx[:] = x
    bP[:] = P
    bnu[:] = residual
    bH[:] = H
    bR[:] = R
    b.evaluate()
    x_post, P_post, v, det = b.res
    if det[0] == 0.0:
        raise np.linalg.LinAlgError("Singular matrix")
    return x_post.copy(), P_post.copy(), float(v[0])


def inflate(P: Array, H: Array, alpha: float) -> Array:
    """``D P D`` with ``D = sqrt(alpha)`` on the states the measurement sees, 1 elsewhere.

    The variances of the measured states (non-zero columns of ``H``) grow by
    ``alpha``, their covariances with the others by ``sqrt(alpha)``; the rest of
    ``P`` is kept (an unmeasured heading is not blown up by a position fix).
    ``H (D P D) H^T = alpha H P H^T``, so the NIS of the search in
    :meth:`InnovationGate.inflation` is that of the inflated update.

    >>> inflate(np.eye(2), np.array([[1.0, 0.0]]), 100.0).tolist()
    [[100.0, 0.0], [0.0, 1.0]]
    """
    d = np.where(np.any(H != 0.0, axis=0), math.sqrt(alpha), 1.0)
    return P * np.outer(d, d)


def reinitialise(x: Array, P: Array, residual: Array, H: Array, R: Array,
                 gate: InnovationGate, nis: float) -> tuple[Array, Array, float]:
    """The update of a lost filter: the covariance inflated, then the Joseph update.

    Parameters
    ----------
    x, P, residual, H, R : ndarray
        As :func:`joseph_update`.
    gate : InnovationGate
        Lost on its current channel (:meth:`InnovationGate.lost`); counts the outcome.
    nis : float
        The NIS with the prior covariance (returned when nothing is applied).

    Returns
    -------
    x_post, P_post, nis : ndarray, ndarray, float
        The update with :func:`inflate` ``(P, H, alpha)`` (``alpha`` from
        :meth:`InnovationGate.inflation`),
        or the prior unchanged (the measurement counted as gated) when no inflation
        brings it inside the gate.
    """
    alpha = gate.inflation(P, residual, H, R)
    if alpha is not None:
        try:
            xp, Pp, v = joseph_update(x, inflate(P, H, alpha), residual, H, R)
        except np.linalg.LinAlgError:
            alpha = None
    if alpha is None or not (np.isfinite(xp).all() and np.isfinite(Pp).all()):
        gate.gated += 1
        return x.copy(), P.copy(), nis
    gate.reinitialised += 1
    gate.accept(0.0, residual.shape[0])  # the run of drops on this channel ends
    return xp, Pp, v


def _joseph_numpy(x: Array, P: Array, residual: Array, H: Array,
                  R: Array) -> tuple[Array, Array, float]:
    """:func:`joseph_update` for any measurement size (``numpy.linalg.solve``)."""
    PHt = P @ H.T
    S = H @ PHt + R
    K = np.linalg.solve(S.T, PHt.T).T
    IKH = np.eye(P.shape[0]) - K @ H
    Pn = IKH @ P @ IKH.T + K @ R @ K.T
    return x + K @ residual, 0.5 * (Pn + Pn.T), _nis_checked(residual, S)
