"""Filter consistency: NIS and NEES with chi-square acceptance bounds.

For a consistent Kalman filter the normalised innovation squared
``NIS = nu^T S^-1 nu`` of an m-dimensional measurement is chi-square with m
degrees of freedom, and the normalised estimation error squared
``NEES = e^T P^-1 e`` of an n-state filter is chi-square with n degrees of
freedom. Averaged over N independent samples (or N Monte Carlo runs) the sum
``N * mean`` is chi-square with ``N m`` (``N n``) degrees of freedom, which gives
the two-sided acceptance interval of the mean (Bar-Shalom, Li & Kirubarajan,
Estimation with Applications to Tracking and Navigation, Wiley 2001, Sec. 5.4).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.stats import chi2

from plants.angles import wrap_to_pi
from plants.errors import InputError, ShapeError

__all__ = ["nis", "nees", "chi2_bounds", "ConsistencyReport", "consistency"]


def nis(innovation: ArrayLike, S: ArrayLike) -> float:
    """Normalised innovation squared ``nu^T S^-1 nu`` (dimensionless).

    Parameters
    ----------
    innovation : array_like, shape (m,)
        Innovation (residual) with angles already wrapped.
    S : array_like, shape (m, m)
        Innovation covariance.
    """
    nu = np.asarray(innovation, dtype=float)
    Sm = np.asarray(S, dtype=float)
    if nu.ndim != 1 or Sm.shape != (nu.size, nu.size):
        raise ShapeError(
            f"innovation shape {nu.shape} and S shape {Sm.shape}: expected (m,) and (m, m)")
    return float(nu @ np.linalg.solve(Sm, nu))


def nees(error: ArrayLike, P: ArrayLike, angle_indices: Sequence[int] = ()) -> float:
    """Normalised estimation error squared ``e^T P^-1 e`` (dimensionless).

    Parameters
    ----------
    error : array_like, shape (n,)
        Estimate minus truth.
    P : array_like, shape (n, n)
        Covariance of the estimate.
    angle_indices : sequence of int
        Components of ``error`` that are angles (wrapped to [-pi, pi) first).
    """
    e = np.array(error, dtype=float)
    Pm = np.asarray(P, dtype=float)
    if e.ndim != 1 or Pm.shape != (e.size, e.size):
        raise ShapeError(f"error shape {e.shape} and P shape {Pm.shape}: expected (n,), (n, n)")
    for i in angle_indices:
        e[i] = wrap_to_pi(e[i])
    return float(e @ np.linalg.solve(Pm, e))


def chi2_bounds(dof: int, n_samples: int = 1, confidence: float = 0.95) -> tuple[float, float]:
    """Two-sided acceptance interval of the mean of ``n_samples`` chi-square(dof) values.

    Parameters
    ----------
    dof : int
        Degrees of freedom of one sample (measurement or state dimension).
    n_samples : int
        Number of independent samples averaged.
    confidence : float
        Probability mass inside the interval, in (0, 1).

    Returns
    -------
    (low, high) : tuple of float
        Bounds on the sample mean.

    Examples
    --------
    >>> lo, hi = chi2_bounds(2, 50)
    >>> round(lo, 3), round(hi, 3)
    (1.484, 2.591)
    """
    if int(dof) < 1:
        raise InputError(f"dof = {dof!r}: expected an integer >= 1")
    if int(n_samples) < 1:
        raise InputError(f"n_samples = {n_samples!r}: expected an integer >= 1")
    if not 0.0 < confidence < 1.0:
        raise InputError(f"confidence = {confidence!r}: expected a number in (0, 1)")
    k = int(dof) * int(n_samples)
    a = (1.0 - confidence) / 2.0
    return float(chi2.ppf(a, k) / n_samples), float(chi2.ppf(1.0 - a, k) / n_samples)


class ConsistencyReport(dict):
    """``mean``, ``low``, ``high``, ``inside`` (bool), ``dof``, ``n`` of a NIS/NEES series."""


def consistency(values: ArrayLike, dof: int, confidence: float = 0.95) -> ConsistencyReport:
    """Mean of a NIS or NEES series against its chi-square interval.

    The samples are treated as independent (true for NEES across Monte Carlo
    runs at one time; approximately true for NIS at well-separated times).

    Parameters
    ----------
    values : array_like, shape (N,)
        NIS or NEES values (non-finite entries are dropped).
    dof : int
        Dimension of one sample.
    confidence : float
        Two-sided confidence of the interval.
    """
    v = np.asarray(values, dtype=float).ravel()
    v = v[np.isfinite(v)]
    if v.size == 0:
        raise InputError("values: expected at least one finite NIS/NEES sample")
    lo, hi = chi2_bounds(dof, v.size, confidence)
    m = float(v.mean())
    return ConsistencyReport(mean=m, low=lo, high=hi, inside=bool(lo <= m <= hi),
                             dof=int(dof), n=int(v.size))


def as_matrix(name: str, value: ArrayLike, n: int) -> NDArray[np.float64]:
    """A (n, n) covariance from a scalar, a length-n diagonal or a matrix."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        m = np.eye(n) * float(a)
    elif a.ndim == 1 and a.size == n:
        m = np.diag(a)
    elif a.shape == (n, n):
        m = a.copy()
    else:
        raise ShapeError(f"{name}: expected a scalar, {n} diagonal values or ({n}, {n}); "
                         f"got shape {a.shape}")
    if not np.all(np.isfinite(m)) or np.any(np.diag(m) < 0):
        raise InputError(f"{name}: expected finite values with a non-negative diagonal")
    return m
