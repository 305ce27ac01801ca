"""Time integration: fixed-step Runge-Kutta with held inputs, adaptive with restarts.

Fixed-step methods are Butcher tableaus (:mod:`plants.discretize`, the one
Runge-Kutta definition the embedded models share); one step of a tableau is built
symbolically from the plant's CasADi function and compiled once, and evaluated
through :class:`plants.core.FastFunction` without per-call conversion.
Inputs are held over each step (zero-order hold). The adaptive integrator
(:func:`simulate_adaptive`) integrates segment by segment between input changes,
restarting at each, so it never steps across a discontinuity.

:func:`auto_step` chooses a step from the ship's time scale, the fastest
eigenvalue at the operating point and the actuator rates: the seed paper's
requirement "time steps chosen automatically and appropriately according to
the scale" (Section 6, berthing item 14).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from plants.core import (
    FastFunction,
    Plant,
    as_finite_vector,
    as_vector,
    check_number,
    compile_function,
)
from plants.discretize import EULER, HEUN, RK4, ButcherTableau, rk_step
from plants.errors import InputError
from workbench.limits import MAX_STEPS, check_size

__all__ = [
    "ButcherTableau",
    "RK4",
    "EULER",
    "HEUN",
    "Stepper",
    "Trajectory",
    "auto_step",
    "simulate",
    "simulate_adaptive",
    "check_positive",
]

Array = NDArray[np.float64]


def check_positive(name: str, value: float, unit: str = "s") -> float:
    """``value`` as float, or an :class:`InputError` naming ``name``.

    Parameters
    ----------
    name : str
        The argument's name in the message.
    value : float
        The value given: a real number (:func:`plants.core.check_number`: a bool, a
        string, None or an array is refused, never converted), finite and > 0.
    unit : str
        Its unit, named in the message.

    Raises
    ------
    InputError
        Not a number, or not finite and > 0.
    """
    check_number(value, name, unit)
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise InputError(f"{name} = {value!r} {unit}: expected a finite number > 0")
    return v


def _build_step(f: ca.Function, nx: int, nu: int, nw: int, tab: ButcherTableau) -> ca.Function:
    x = ca.SX.sym("x", nx)
    u = ca.SX.sym("u", nu)
    w = ca.SX.sym("w", nw)
    h = ca.SX.sym("h")
    xn = rk_step(lambda xi: f(xi, u, w), x, h, tab)
    return ca.Function(f"step_{tab.name}", [x, u, w, h], [xn], ["x", "u", "w", "h"], ["xn"])


@lru_cache(maxsize=64)
def _step_function(plant: Plant, tab: ButcherTableau) -> ca.Function:
    return _build_step(plant.f, plant.nx, plant.nu, plant.nw, tab)


@lru_cache(maxsize=64)
def _compiled_step(plant: Plant, tab: ButcherTableau) -> ca.Function:
    return compile_function(_step_function(plant, tab))


class Stepper:
    """One compiled fixed step of a tableau for one plant.

    Parameters
    ----------
    plant : Plant
        The plant to integrate.
    tableau : ButcherTableau
        Method (default :data:`RK4`).
    compiled : bool
        Evaluate generated C code (:func:`plants.core.compile_function`, cached on
        disk) instead of CasADi's virtual machine; same results, faster
        (``workbench bench``).

    Examples
    --------
    >>> from plants.registry import load_ship
    >>> s = Stepper(load_ship("cargo-nomoto1"))
    >>> x1 = s.step([0, 0, 0, 0], [0.1], None, 1.0)
    >>> bool(x1[3] > 0)
    True
    """

    def __init__(self, plant: Plant, tableau: ButcherTableau = RK4, compiled: bool = True) -> None:
        self.plant = plant
        self.tableau = tableau
        self.function = (_compiled_step if compiled else _step_function)(plant, tableau)
        self._fast = FastFunction(self.function)
        self._x, self._u, self._w, self._h = self._fast.args
        self._xn = self._fast.res[0]
        #: run one step on the current contents of :attr:`buffers` (hot loops)
        self.evaluate: Callable[[], None] = self._fast.evaluate

    @property
    def buffers(self) -> tuple[Array, Array, Array, Array, Array]:
        """The step function's own arrays ``(x, u, w, h, x_next)``.

        A hot loop writes the state, inputs, disturbances and step (``h[0]``, s)
        into the first four, calls :attr:`evaluate`, and reads the new state from
        the fifth; nothing is allocated per step. Results are valid until the
        next evaluation.
        """
        return self._x, self._u, self._w, self._h, self._xn

    def step(self, x: ArrayLike, u: ArrayLike, w: ArrayLike | None, h: float) -> Array:
        """State after one step of ``h`` s with ``u`` and ``w`` held; a new array.

        Raises
        ------
        ShapeError, InputError
            ``x``, ``u`` or ``w`` of the wrong shape (never broadcast) or not
            finite; ``h`` not finite and > 0.
        """
        p = self.plant
        self._x[:] = as_finite_vector(x, p.nx, "x")
        self._u[:] = as_finite_vector(u, p.nu, "u")
        self._w[:] = as_finite_vector(w, p.nw, "w")
        self._h[0] = check_positive("step h", h)
        self._fast.evaluate()
        return self._xn.copy()

    def step_into(self, x: Array, u: Array, w: Array, h: float, out: Array) -> None:
        """Same as :meth:`step`, writing into ``out`` (no allocation; hot loops)."""
        self._x[:] = x
        self._u[:] = u
        self._w[:] = w
        self._h[0] = h
        self._fast.evaluate()
        out[:] = self._xn


@dataclass
class Trajectory:
    """A simulated time history.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time, s (built from an integer index: t[k] = t0 + k h).
    x : ndarray, shape (n, nx)
        States (SI).
    u : ndarray, shape (n, nu)
        Inputs applied from t[k] to t[k+1] (the last row repeats the last input).
    state_names, input_names : list of str
    info : dict
        Method, step and anything the producer wants to record.
    """

    t: Array
    x: Array
    u: Array
    state_names: list[str]
    input_names: list[str]
    info: dict[str, object] = field(default_factory=dict)

    def state(self, name: str) -> Array:
        """Column of a state by name."""
        return self.x[:, self.state_names.index(name)]

    def input(self, name: str) -> Array:
        """Column of an input by name."""
        return self.u[:, self.input_names.index(name)]


def _nice(h: float) -> float:
    """Largest 1, 2 or 5 times a power of ten not above ``h``."""
    e = math.floor(math.log10(h))
    for m in (5.0, 2.0, 1.0):
        if m * 10**e <= h * (1 + 1e-12):
            return m * 10**e
    return 10 ** (e - 1) * 5.0


def auto_step(
    plant: Plant,
    speed: float | None = None,
    x0: ArrayLike | None = None,
    u0: ArrayLike | None = None,
) -> tuple[float, dict[str, float]]:
    """Choose a fixed step from the ship's scale, dynamics and actuator rates.

    Three limits, the smallest wins, rounded down to 1, 2 or 5 x 10^k s:

    - time scale: h <= (L/U)/40 (about 40 steps per ship length travelled);
    - dynamics: h <= 0.5/|lambda|max of the Jacobian at the operating point
      (well inside RK4's stability limit 2.78/|lambda| and accurate);
    - rudder: h <= (2 delta_max/rudder rate)/50, so a hard-over-to-hard-over
      rudder sweep is resolved in about 50 steps.

    Parameters
    ----------
    plant : Plant
    speed : float, optional
        Speed of the operating point, m/s (default: service speed).
    x0, u0 : array_like, optional
        Operating point (default: :meth:`Plant.straight_run` at ``speed``).

    Returns
    -------
    h : float
        Step, s.
    limits : dict
        The three candidate limits, s, for reporting.
    """
    U = plant.service_speed if speed is None else float(speed)
    if x0 is None or u0 is None:
        xs, us = plant.straight_run(U)
        x0 = xs if x0 is None else x0
        u0 = us if u0 is None else u0
    limits = {"time_scale": plant.time_scale(U) / 40.0}
    A, _, _ = plant.jacobians(x0, u0)
    lam = np.abs(np.linalg.eigvals(A))
    if lam.max() > 0:
        limits["dynamics"] = 0.5 / float(lam.max())
    if plant.has_rudder:
        limits["rudder"] = 2.0 * plant.rudder_limit / plant.rudder_rate / 50.0
    h = _nice(min(limits.values()))
    return h, limits


InputFunction = Callable[[int, float, Array], ArrayLike]


def simulate(
    plant: Plant,
    x0: ArrayLike,
    inputs: InputFunction | ArrayLike,
    duration: float,
    h: float | None = None,
    w: ArrayLike | None = None,
    tableau: ButcherTableau = RK4,
    stop: Callable[[int, float, Array], bool] | None = None,
) -> Trajectory:
    """Fixed-step simulation with inputs held over each step.

    Parameters
    ----------
    plant : Plant
    x0 : array_like, shape (nx,)
        Initial state.
    inputs : callable or array_like
        Either ``inputs(k, t, x) -> u`` called at the start of every step (for
        feedback such as a zig-zag), or a constant input vector of shape (nu,).
    duration : float
        Simulated time, s (> 0).
    h : float, optional
        Step, s; chosen by :func:`auto_step` when omitted.
    w : array_like, shape (nw,), optional
        Constant disturbance vector.
    tableau : ButcherTableau
        Method (default RK4).
    stop : callable, optional
        ``stop(k, t, x) -> bool`` ends the run early (the trajectory is truncated).

    Returns
    -------
    Trajectory
        Truncated at the first non-finite state, which is kept as the last
        row; then ``info["status"] = "diverged"`` and ``info["message"]`` says
        when, which states and the inputs.

    Raises
    ------
    InputError
        Non-positive step or duration, non-finite ``x0``, ``w`` or constant inputs.
    ShapeError
        ``x0``, ``w`` or the inputs of the wrong shape.
    """
    duration = check_positive("duration", duration)
    if h is None:
        h, _ = auto_step(plant)
    h = check_positive("step h", h)
    x = as_finite_vector(x0, plant.nx, "x0").copy()
    wv = as_finite_vector(w, plant.nw, "w")
    n = check_size(f"duration = {duration:g} s / h = {h:g} s", duration / h, MAX_STEPS,
                   "steps")
    if n < 1:
        raise InputError(f"duration = {duration} s is shorter than one step h = {h} s")
    stepper = Stepper(plant, tableau)
    X = np.empty((n + 1, plant.nx))
    U = np.empty((n + 1, plant.nu))
    X[0] = x
    if callable(inputs):
        get_u = inputs
    else:
        uc = as_finite_vector(inputs, plant.nu, "inputs")

        def get_u(k: int, t: float, x: Array) -> Array:  # noqa: ARG001
            return uc

    last = n
    status, message = "ok", ""
    # The step function's own buffers carry the state from step to step: per step one
    # copy of the input in and one of the new state out (w and h are set once).
    bx, bu, bw, bh, xn = stepper.buffers
    evaluate = stepper.evaluate
    bx[:] = x
    bw[:] = wv
    bh[0] = h
    xk = X[0]
    for k in range(n):
        uk = get_u(k, k * h, xk)
        if k == 0:  # the shape is checked once, not on every step
            uk = as_vector(uk, plant.nu, "inputs(k, t, x)")
        U[k] = uk
        bu[:] = uk
        evaluate()
        xk = X[k + 1]
        xk[:] = xn
        bx[:] = xn
        sx = sum(xn.tolist())
        if sx - sx != 0.0:  # NaN or inf: stop here, as the closed-loop engine does
            last = k + 1
            bad = [nm for nm, v in zip(plant.state_names, xn.tolist(), strict=True)
                   if not math.isfinite(v)]
            status = "diverged"
            message = (f"diverged at t = {last * h:.6g} s: state {', '.join(bad)} non-finite; "
                       "inputs: " + ", ".join(f"{nm} = {v:.6g}" for nm, v in
                                              zip(plant.input_names, U[k].tolist(), strict=True)))
            break
        if stop is not None and stop(k + 1, (k + 1) * h, xk):
            last = k + 1
            break
    U[last] = U[last - 1]
    t = np.arange(last + 1) * h
    info: dict[str, object] = {"method": tableau.name, "h": h}
    if status != "ok":
        info.update(status=status, message=message)
    return Trajectory(t, X[: last + 1], U[: last + 1], plant.state_names, plant.input_names,
                      info)


def simulate_adaptive(
    plant: Plant,
    x0: ArrayLike,
    switch_times: ArrayLike,
    input_values: ArrayLike,
    duration: float,
    w: ArrayLike | None = None,
    method: str = "DOP853",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    output_dt: float | None = None,
) -> Trajectory:
    """Adaptive integration, restarted at every input change.

    Parameters
    ----------
    plant : Plant
    x0 : array_like, shape (nx,)
    switch_times : array_like, shape (m,)
        Increasing times, s, at which the input changes; the first must be 0.
    input_values : array_like, shape (m, nu)
        Input held from ``switch_times[i]`` to the next switch.
    duration : float
        End time, s.
    w : array_like, optional
        Constant disturbance.
    method, rtol, atol : str, float, float
        Passed to :func:`scipy.integrate.solve_ivp`.
    output_dt : float, optional
        Output grid spacing, s (default: duration/1000).

    Returns
    -------
    Trajectory
    """
    duration = check_positive("duration", duration)
    ts = np.asarray(switch_times, dtype=float)
    uv = np.asarray(input_values, dtype=float)
    if ts.ndim != 1 or ts.size == 0 or ts[0] != 0.0 or np.any(np.diff(ts) <= 0):
        raise InputError("switch_times must be a 1-D increasing array starting at 0")
    if uv.shape != (ts.size, plant.nu):
        raise InputError(f"input_values must have shape ({ts.size}, {plant.nu}); got {uv.shape}")
    wv = as_vector(w, plant.nw, "w")
    dt = duration / 1000.0 if output_dt is None else check_positive("output_dt", output_dt)
    n = check_size(f"duration = {duration:g} s / output_dt = {dt:g} s", duration / dt,
                   MAX_STEPS, "output points")
    t_out = np.arange(n + 1) * dt
    X = np.empty((n + 1, plant.nx))
    x = as_vector(x0, plant.nx, "x0").copy()
    edges = np.append(ts[ts < duration], duration)
    for i in range(edges.size - 1):
        a, b = edges[i], edges[i + 1]
        ui = uv[i]
        mask = (t_out >= a) & (t_out <= b)
        sol = solve_ivp(
            lambda _t, xx, ui=ui: plant.rhs(xx, ui, wv),
            (a, b), x, method=method, rtol=rtol, atol=atol, dense_output=True,
        )
        if not sol.success:
            raise RuntimeError(f"adaptive integration failed on [{a}, {b}] s: {sol.message}")
        if mask.any():
            X[mask] = sol.sol(t_out[mask]).T
        x = sol.y[:, -1]
    idx = np.searchsorted(ts, t_out, side="right") - 1
    return Trajectory(
        t_out, X, uv[idx], plant.state_names, plant.input_names,
        {"method": method, "rtol": rtol, "atol": atol},
    )
