"""Steps chosen by accuracy: step doubling against a stated tolerance.

The seed paper asks that time steps be "chosen automatically and appropriately
according to the scale" (Section 6, berthing item 14). A fixed fraction of L/U
is a guess; here the step comes from an error estimate. A run at step h and the
same run at h/2 differ by about (1 - 2^-p) times the error of the h run (p the
order of convergence), so

    e(h/2) = d(h, h/2) / (2^p - 1)

estimates the error of the h/2 run (Richardson). ``p = 2`` is assumed: RK4 is
fourth order for inputs held constant, but inputs that vary within a step (a
rudder put over at its rate, a propeller reversed at its rate) enter as step
means, a second-order approximation, and events (a zig-zag reversal) are located
within a step; p = 2 makes the estimate conservative where the convergence is
faster. From the second pair on, the order observed from two successive
differences is used where it is lower (:func:`observed_order`).

:func:`choose_step` walks a halving ladder h_max, h_max/2, h_max/4, ... and
returns the first (largest) h/2 whose estimate is within the tolerance, with its
run; each run is made once (the h/2 run of one pair is the h run of the next), so
the estimate costs the runs at 2h, 4h, ... on top of the chosen one (less than
one more run). What ``d``
measures is the caller's: :func:`trajectory_difference` (positions relative to
the ship length and heading in rad, at the common instants) and
:func:`figure_difference` (relative change of named results) are the two the
manoeuvres, replays and fits use.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import numpy as np
from numpy.typing import NDArray

from plants.core import Plant
from plants.errors import InputError
from workbench.limits import MAX_STEPS, MAX_SUBSTEPS, check_size

__all__ = [
    "STEP_TOLERANCE",
    "ORDER",
    "StepChoice",
    "check_tolerance",
    "choose_step",
    "nice_step",
    "observed_order",
    "richardson_factor",
    "start_substeps",
    "substeps_by_accuracy",
    "trajectory_difference",
    "trajectory_kernel",
    "figure_difference",
]

Array = NDArray[np.float64]
R = TypeVar("R")

#: default tolerance of the estimated error of a run (relative: positions per ship
#: length, heading in rad, named results relative to their value)
STEP_TOLERANCE = 1e-3

#: order of convergence assumed by the estimate (held step means of varying inputs)
ORDER = 2


def nice_step(h: float) -> float:
    """Largest 1, 2 or 5 times a power of ten not above ``h`` (a round start of a ladder)."""
    if not (math.isfinite(h) and h > 0):
        raise InputError(f"h = {h!r} s: expected a finite number > 0")
    e = math.floor(math.log10(h))
    for m in (5.0, 2.0, 1.0):
        if m * 10.0**e <= h * (1 + 1e-12):
            return m * 10.0**e
    return 5.0 * 10.0 ** (e - 1)


def richardson_factor(order: int = ORDER) -> float:
    """2^p / (2^p - 1): the error of the h run per unit of its difference from h/2
    (the h/2 run: this over 2^p)."""
    return 2.0**order / (2.0**order - 1.0)


@dataclass(frozen=True)
class StepChoice:
    """The step a run uses and the error estimate behind it.

    Attributes
    ----------
    h : float
        Chosen step, s.
    error : float
        Estimated error of the run at ``h`` (relative, see the caller's measure).
    tolerance : float
        The tolerance it was chosen against.
    within : bool
        ``error <= tolerance`` (False only when the smallest step of the ladder
        still misses it; that step is then used).
    tried : tuple of (float, float)
        Each rung ``(h, estimated error)``, coarsest first.
    detail : dict
        The parts of the estimate at ``h`` (e.g. ``position_L``, ``heading_rad``).
    """

    h: float
    error: float
    tolerance: float
    within: bool
    tried: tuple[tuple[float, float], ...]
    detail: Mapping[str, float]

    def report(self) -> dict[str, Any]:
        """JSON-ready keys: ``step_error``, ``step_tolerance``, ``step_within_tolerance``,
        ``step_error_parts`` and ``step_ladder`` (h, error pairs)."""
        return {
            "step_error": _finite_or_none(self.error),
            "step_tolerance": self.tolerance,
            "step_within_tolerance": self.within,
            "step_error_parts": {k: _finite_or_none(v) for k, v in self.detail.items()},
            "step_ladder": [[h, _finite_or_none(e)] for h, e in self.tried],
        }


def _finite_or_none(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def check_tolerance(tol: float) -> float:
    """Return ``tol`` as float or raise :class:`InputError` unless 0 < tol < 1."""
    t = float(tol)
    if not (math.isfinite(t) and 0.0 < t < 1.0):
        raise InputError(f"step tolerance = {tol!r}: expected a number in (0, 1)")
    return t


@dataclass
class _Rung(Generic[R]):
    h: float
    result: R


def choose_step(
    run: Callable[[float], R],
    difference: Callable[[R, R], Mapping[str, float]],
    h_max: float,
    tol: float = STEP_TOLERANCE,
    order: int = ORDER,
    halvings: int = 8,
) -> tuple[StepChoice, R]:
    """Largest step of the ladder ``h_max / 2^k`` (k >= 1) whose estimated error is within
    ``tol``: the h/2 of the first pair (h, h/2) with d(h, h/2) / (2^p - 1) <= tol.

    Parameters
    ----------
    run : callable
        ``run(h) -> result``: the whole computation at step ``h`` s.
    difference : callable
        ``difference(result_h, result_h2) -> {part: d}``: how far the h run is from the
        h/2 run, per part (relative); the estimate of the h/2 run is the largest part
        over 2^p - 1. Non-finite parts count as infinite.
    h_max : float
        Coarsest step run, s (> 0); the largest step that can be chosen is h_max/2.
    tol : float
        Tolerance of the estimated error (default :data:`STEP_TOLERANCE`).
    order : int
        Order of convergence assumed (default :data:`ORDER`).
    halvings : int
        Rungs below ``h_max`` at most (default 8: h_max / 256); the walk also ends
        when three finer rungs in a row do not lower a finite estimate (no
        convergence). If none meets ``tol`` the rung with the smallest estimate is
        used and ``within`` is False.

    Returns
    -------
    StepChoice
    result
        The run at the chosen step (the same as ``run(choice.h)``).
    """
    if not (math.isfinite(h_max) and h_max > 0):
        raise InputError(f"h_max = {h_max!r} s: expected a finite number > 0")
    tol = check_tolerance(tol)
    tried: list[tuple[float, float]] = []
    coarse = _Rung(h_max, run(h_max))
    best: tuple[float, float, R, dict[str, float]] | None = None
    stalled = 0
    d_prev = math.nan
    for k in range(1, halvings + 1):
        fine = _Rung(h_max / 2.0**k, run(h_max / 2.0**k))
        raw = {name: float(d) if math.isfinite(float(d)) else math.inf
               for name, d in difference(coarse.result, fine.result).items()}
        d_max = max(raw.values(), default=0.0)
        p = observed_order(d_prev, d_max, order)
        d_prev = d_max
        factor = 1.0 / (2.0**p - 1.0)  # error of the h/2 run per unit of d
        parts = {name: factor * d for name, d in raw.items()}
        err = max(parts.values(), default=0.0)
        tried.append((fine.h, err))
        if err <= tol:
            return StepChoice(fine.h, err, tol, True, tuple(tried), parts), fine.result
        if best is None or err < best[1]:
            best = (fine.h, err, fine.result, parts)
            stalled = 0
        elif math.isfinite(best[1]):
            stalled += 1
            if stalled >= 3:
                break
        coarse = fine
    assert best is not None
    h, err, result, parts = best
    return StepChoice(h, err, tol, False, tuple(tried), parts), result


def observed_order(d_coarse: float, d_fine: float, order: int = ORDER) -> float:
    """Order the estimate uses: log2 of the ratio of two successive differences (d(2h, h)
    over d(h, h/2)) where both are finite and positive, clipped to [1, ``order``]
    (never more optimistic than assumed; 1 where the ratio shows no convergence yet);
    ``order`` when there is no earlier difference."""
    if not (math.isfinite(d_coarse) and math.isfinite(d_fine) and d_coarse > 0 and d_fine > 0):
        return float(order)
    return min(float(order), max(1.0, math.log2(d_coarse / d_fine)))


def trajectory_difference(
    Xh: Array,
    Xh2: Array,
    position: tuple[int, int],
    heading: int | None,
    length: float,
    stride: int = 2,
) -> dict[str, float]:
    """Position (per ship length) and heading (rad) difference of a run from its h/2 run.

    Parameters
    ----------
    Xh, Xh2 : ndarray, shape (n, nx) and (m, nx)
        States at the steps of h and of h/2 from the same instant (row ``stride`` k
        of ``Xh2`` is the instant of row k of ``Xh``); compared over the instants
        both hold.
    position : (int, int)
        Columns of x and y, m.
    heading : int or None
        Column of psi, rad.
    length : float
        Ship length, m.
    stride : int
        2 for states at every step; 1 for states at the same sample instants.

    Returns
    -------
    dict
        ``position_L``: largest distance between the two tracks / L; ``heading_rad``:
        largest heading difference (when ``heading`` is given).
    """
    n = min(Xh.shape[0], (Xh2.shape[0] + stride - 1) // stride)
    a, b = Xh[:n], Xh2[: stride * n: stride]
    ix, iy = position
    d = np.hypot(a[:, ix] - b[:, ix], a[:, iy] - b[:, iy])
    out = {"position_L": _max_or_inf(d) / length}
    if heading is not None:
        out["heading_rad"] = _max_or_inf(np.abs(a[:, heading] - b[:, heading]))
    return out


def figure_difference(a: Mapping[str, Any], b: Mapping[str, Any], names: Iterable[str],
                      scale: Mapping[str, float] | None = None) -> dict[str, float]:
    """Relative difference of named results, |a - b| / max(|b|, scale).

    Parameters
    ----------
    a, b : mapping
        Results of the h and the h/2 run.
    names : iterable of str
        Which results (one that is nan in both, or equal, e.g. infinite in both,
        differs by 0).
    scale : mapping, optional
        Name -> floor of the denominator (for results that may be near zero).

    Returns
    -------
    dict
        ``name`` -> relative difference (inf when one of the two is not finite).
    """
    out: dict[str, float] = {}
    for k in names:
        x, y = float(a[k]), float(b[k])
        if (math.isnan(x) and math.isnan(y)) or x == y:  # undefined in both, or equal
            out[k] = 0.0
            continue
        if not (math.isfinite(x) and math.isfinite(y)):
            out[k] = math.inf
            continue
        den = max(abs(y), float((scale or {}).get(k, 0.0)))
        out[k] = abs(x - y) / den if den > 0 else (0.0 if x == y else math.inf)
    return out


def _max_or_inf(v: Array) -> float:
    if v.size == 0:
        return 0.0
    m = float(np.max(v))
    return m if math.isfinite(m) and np.all(np.isfinite(v)) else math.inf


_KERNELS: weakref.WeakKeyDictionary[Plant, Any] = weakref.WeakKeyDictionary()  # per plant


def trajectory_kernel(plant: Plant) -> Any:
    """The plant's :class:`~workbench.dynamics.kernel.TrajectoryKernel` (one RK4 sub-step,
    chunks of 200 steps), built once per plant object: the sub-step choice of records
    and the manoeuvres' scheduled runs share it."""
    from workbench.dynamics.kernel import TrajectoryKernel

    if plant not in _KERNELS:
        _KERNELS[plant] = TrajectoryKernel(plant, chunk=200)
    return _KERNELS[plant]


def substeps_by_accuracy(
    plant: Plant,
    x0: Any,
    inputs: Any,
    dt: Any,
    disturbances: Any | None = None,
    tol: float = STEP_TOLERANCE,
    max_substeps: int = 1024,
) -> tuple[StepChoice, int, Array]:
    """RK4 sub-steps per sample of a held-input schedule (a record window or a batch).

    The schedule (inputs held over each sample interval, as recorded) runs with s
    equal sub-steps per sample for s = s0, 2 s0, 4 s0, ... (s0 of
    :func:`start_substeps`: 1 unless a sample is longer than L/U / 2); the first s
    whose step-doubling estimate against s/2 (positions per ship length, heading in
    rad, at the samples, over every trajectory) is within ``tol`` is chosen (so
    s >= 2 s0).

    Parameters
    ----------
    plant : Plant
    x0 : array_like, shape (nx,) or (B, nx)
        Initial states.
    inputs : array_like, shape (N, nu) or (B, N, nu)
        Inputs held over each sample interval.
    dt : array_like, shape (N,) or (B, N)
        Sample intervals, s (> 0).
    disturbances : array_like, shape (N, nw) or (B, N, nw), optional
    tol : float
        Tolerance of the estimate (default :data:`STEP_TOLERANCE`).
    max_substeps : int
        Largest s tried.

    Returns
    -------
    choice : StepChoice
        ``h`` is the largest sub-step, max(dt) / s, s.
    substeps : int
    X : ndarray, shape (N + 1, nx) or (B, N + 1, nx)
        States at the samples with ``substeps`` sub-steps (the same RK4 steps as a
        :class:`~workbench.dynamics.kernel.TrajectoryKernel` with that many sub-steps,
        to rounding).
    """
    U = np.asarray(inputs, dtype=float)
    H = np.asarray(dt, dtype=float)
    if not (H.size and np.all(np.isfinite(H)) and np.all(H > 0)):
        raise InputError("dt: expected finite sample intervals > 0 s")
    W = None if disturbances is None else np.asarray(disturbances, dtype=float)
    axis = U.ndim - 2
    dt_max = float(np.max(H))
    s0 = start_substeps(plant, dt_max)
    check_size(f"record interval {dt_max:g} s / h = {dt_max / s0:g} s", s0, MAX_SUBSTEPS,
               "sub-steps")
    kernel = trajectory_kernel(plant)
    idx = plant.nav_indices()
    pos = (idx["x"], idx["y"]) if {"x", "y"} <= set(idx) else None
    ipsi = idx.get("psi")

    def run(h: float) -> Array:
        s = max(1, int(round(dt_max / h)))
        check_size(f"{H.shape[-1]} samples x {s} sub-steps", float(H.shape[-1] * s),
                   MAX_STEPS, "steps")
        Us = np.repeat(U, s, axis=axis)
        Hs = np.repeat(H / s, s, axis=H.ndim - 1)
        Ws = None if W is None else np.repeat(W, s, axis=axis)
        X = kernel.simulate(x0, Us, Hs, Ws)
        return X[..., ::s, :]

    def difference(a: Array, b: Array) -> dict[str, float]:
        a2 = a.reshape(-1, a.shape[-1]) if a.ndim == 3 else a
        b2 = b.reshape(-1, b.shape[-1]) if b.ndim == 3 else b
        if pos is None:
            d = {"heading_rad": _max_or_inf(np.abs(a2[:, ipsi] - b2[:, ipsi]))} if (
                ipsi is not None) else {}
            return d
        return trajectory_difference(a2, b2, pos, ipsi, plant.length, stride=1)

    halvings = max(1, int(math.log2(max(max_substeps // s0, 2))))
    choice, X = choose_step(run, difference, dt_max / s0, tol, halvings=halvings)
    return choice, max(1, int(round(dt_max / choice.h))), X


def start_substeps(plant: Plant, dt: float) -> int:
    """Sub-steps per sample of ``dt`` s at the coarse end of the ladder: a step of at most
    L/U / 2 (the coarsest step of the manoeuvres' ladder), at least one per sample."""
    h_max = nice_step(0.5 * plant.time_scale())
    return max(1, math.ceil(dt / h_max - 1e-9))
