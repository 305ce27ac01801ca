"""Thrust allocation: tau = B f for a set of thrusters (Fossen 2021 Ch. 11.2).

``B`` (3 x m) maps the actuator forces f (N) to the generalised force tau =
(X N, Y N, N N m). Fixed-direction thrusters contribute one column each; an
azimuth thruster enters in the extended-thrust form as two force components
(Fx, Fy) (columns (1, 0, -y) and (0, 1, x); T. A. Sordalen, "Optimal thrust
allocation for marine vessels", Control Eng. Practice 5(9), 1997), its azimuth
angle is atan2(Fy, Fx).

- :func:`pseudo_inverse` - the weighted least-norm solution f = W^-1 B^T (B W^-1
  B^T)^-1 tau (Fossen 2021 Sec. 11.2.2), unconstrained.
- :class:`QPAllocator` - the constrained problem of Johansen, Fossen and Berge
  (2004, IEEE TCST 12(1)) without the angle terms: min f^T W f + s^T Q s subject
  to B f = tau + s, saturation f_min <= f <= f_max and the rate limit |f - f_prev|
  <= f_rate h, Q >> W. Eliminating the slack s = B f - tau it is a bounded linear
  least-squares problem in the normalised forces f/f_max, solved exactly by
  scipy's bounded-variable least squares (Stark and Parker 1995). A feasible tau
  is reproduced to within the relative weight W/Q; an infeasible one leaves the
  smallest weighted error s (graceful saturation), reported as the allocation error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from plants.errors import InputError, ShapeError

__all__ = ["pseudo_inverse", "QPAllocator", "AllocationResult"]

Array = NDArray[np.float64]


def _matrix(B: ArrayLike) -> Array:
    Bm = np.asarray(B, dtype=float)
    if Bm.ndim != 2 or Bm.shape[0] != 3 or Bm.shape[1] < 3:
        raise ShapeError(f"B must be a 3 x m configuration matrix with m >= 3; got shape "
                         f"{Bm.shape}")
    if not np.all(np.isfinite(Bm)) or np.linalg.matrix_rank(Bm) < 3:
        raise InputError("B: expected a finite configuration matrix of rank 3 (the thrusters "
                         "must span surge, sway and yaw)")
    return Bm


def pseudo_inverse(B: ArrayLike, tau: ArrayLike, W: ArrayLike | None = None) -> Array:
    """Weighted least-norm allocation f = W^-1 B^T (B W^-1 B^T)^-1 tau.

    Parameters
    ----------
    B : array_like, shape (3, m)
        Configuration matrix (columns in N -> N, N, N m).
    tau : array_like, shape (3,)
        Commanded generalised force (N, N, N m).
    W : array_like, shape (m,), optional
        Positive weights (default ones).

    Returns
    -------
    ndarray, shape (m,)
        Forces, N; B f = tau exactly (no limits).

    Examples
    --------
    >>> B = np.array([[1.0, 0, 0, 1], [0, 1, 1, 0], [0, 10, -10, 0]])
    >>> f = pseudo_inverse(B, [1.0, 2.0, 0.0])
    >>> bool(np.allclose(B @ f, [1.0, 2.0, 0.0]))
    True
    """
    Bm = _matrix(B)
    t = np.asarray(tau, dtype=float)
    if t.shape != (3,):
        raise ShapeError(f"tau must be a 1-D array of length 3; got shape {t.shape}")
    w = np.ones(Bm.shape[1]) if W is None else np.asarray(W, dtype=float)
    if w.shape != (Bm.shape[1],) or np.any(~(w > 0)):
        raise InputError(f"W = {W!r}: expected {Bm.shape[1]} positive weights")
    Wi = 1.0 / w
    BW = Bm * Wi
    return BW.T @ np.linalg.solve(BW @ Bm.T, t)


@dataclass
class AllocationResult:
    """Outcome of one allocation.

    Attributes
    ----------
    f : ndarray
        Forces, N.
    tau : ndarray
        Achieved generalised force B f.
    error : ndarray
        tau_achieved - tau_commanded.
    error_norm : float
        Norm of the error with each component divided by the capacity of its DOF
        (the largest |tau_i| the thrusters give alone), -.
    saturated : bool
        Any force at a saturation or rate bound.
    """

    f: Array
    tau: Array
    error: Array
    error_norm: float
    saturated: bool


@dataclass
class QPAllocator:
    """Constrained allocation with saturation and rate limits (see the module docstring).

    Parameters
    ----------
    B : array_like, shape (3, m)
        Configuration matrix.
    f_min, f_max : array_like, shape (m,)
        Force limits, N (f_min < 0 < f_max).
    f_rate : array_like, shape (m,), optional
        Largest force change per second, N/s (default unlimited).
    W : array_like, shape (m,), optional
        Weights on the normalised forces f/f_max (default ones).
    Q : float
        Weight of the normalised slack relative to W.
    """

    B: ArrayLike
    f_min: ArrayLike
    f_max: ArrayLike
    f_rate: ArrayLike | None = None
    W: ArrayLike | None = None
    Q: float = 1e8
    _prev: Array | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        self.B = _matrix(self.B)
        m = self.B.shape[1]
        self.f_min = np.asarray(self.f_min, dtype=float)
        self.f_max = np.asarray(self.f_max, dtype=float)
        for name, v in (("f_min", self.f_min), ("f_max", self.f_max)):
            if v.shape != (m,) or not np.all(np.isfinite(v)):
                raise ShapeError(f"{name}: expected {m} finite forces; got {v!r}")
        if np.any(self.f_min >= 0) or np.any(self.f_max <= 0):
            raise InputError(f"f_min = {self.f_min!r}, f_max = {self.f_max!r}: expected "
                             "f_min < 0 < f_max for every thruster")
        self.f_rate = None if self.f_rate is None else np.asarray(self.f_rate, dtype=float)
        if self.f_rate is not None and (self.f_rate.shape != (m,) or np.any(~(self.f_rate > 0))):
            raise InputError(f"f_rate = {self.f_rate!r}: expected {m} positive rates (N/s)")
        w = np.ones(m) if self.W is None else np.asarray(self.W, dtype=float)
        if w.shape != (m,) or np.any(~(w > 0)):
            raise InputError(f"W = {self.W!r}: expected {m} positive weights")
        if not (math.isfinite(self.Q) and self.Q > 0):
            raise InputError(f"Q = {self.Q!r}: expected a finite weight > 0")
        self._scale = np.maximum(self.f_max, -self.f_min)
        Bs = self.B * self._scale  # B in normalised forces
        self._cap = np.abs(Bs).sum(axis=1)  # capacity per DOF, N / N m
        Bn = Bs / self._cap[:, None]
        self._A = np.vstack([math.sqrt(self.Q) * Bn, np.diag(np.sqrt(w))])
        self._Bn = Bn
        self._prev = None

    @property
    def capacity(self) -> Array:
        """Largest |tau_i| per DOF with every thruster at its limit, (N, N, N m)."""
        return self._cap.copy()

    def reset(self, f: ArrayLike | None = None) -> None:
        """Forget (or set) the previous forces used by the rate limit."""
        self._prev = None if f is None else np.asarray(f, dtype=float).copy()

    def allocate(self, tau: ArrayLike, h: float | None = None) -> AllocationResult:
        """Forces for the command ``tau`` over a sample of ``h`` s (rate limit when given).

        Parameters
        ----------
        tau : array_like, shape (3,)
            Commanded generalised force (N, N, N m).
        h : float, optional
            Time since the previous allocation, s (None: no rate limit this call).

        Returns
        -------
        AllocationResult
        """
        from scipy.optimize import lsq_linear

        t = np.asarray(tau, dtype=float)
        if t.shape != (3,) or not np.all(np.isfinite(t)):
            raise InputError(f"tau = {tau!r}: expected 3 finite numbers (N, N, N m)")
        lo, hi = self.f_min.copy(), self.f_max.copy()
        if self.f_rate is not None and self._prev is not None and h is not None:
            if not (math.isfinite(h) and h > 0):
                raise InputError(f"h = {h!r} s: expected a finite sample time > 0")
            lo = np.maximum(lo, self._prev - self.f_rate * h)
            hi = np.minimum(hi, self._prev + self.f_rate * h)
            lo = np.minimum(lo, hi)
        lo_n, hi_n = lo / self._scale, hi / self._scale
        rhs = np.concatenate([math.sqrt(self.Q) * t / self._cap, np.zeros(self.B.shape[1])])
        fixed = hi_n - lo_n < 1e-12
        if fixed.all():
            z = lo_n
        else:
            hi_n = np.where(fixed, lo_n + 1e-12, hi_n)
            z = lsq_linear(self._A, rhs, bounds=(lo_n, hi_n), method="bvls",
                           tol=1e-14).x
        f = z * self._scale
        ach = self.B @ f
        err = ach - t
        self._prev = f.copy()
        sat = bool(np.any(np.isclose(z, lo_n, atol=1e-9) & (lo_n > -1 + 1e-9))
                   or np.any(np.isclose(z, hi_n, atol=1e-9) & (hi_n < 1 - 1e-9))
                   or np.any(np.abs(z) >= 1 - 1e-9))
        return AllocationResult(f, ach, err, float(np.linalg.norm(err / self._cap)), sat)
