"""Standard manoeuvres: turning circle, zig-zag and crash stop; IMO MSC.137(76).

Definitions follow IMO MSC.137(76) "Standards for ship manoeuvrability" and its
explanatory notes MSC/Circ.1053 (and ITTC 7.5-04-02-01): the rudder is put over
at the ship's rudder rate from a straight run at the test speed; distances are
of the midship point (the plants' origin) from the execute point, along and
across the initial heading.

Every manoeuvre works for any plant with a rudder input ``delta``; other inputs
keep their straight-run (trimmed) values unless the manoeuvre changes them.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plants.core import Plant, check_number, check_plant
from plants.errors import InputError
from workbench.dynamics.integrate import Stepper, Trajectory, check_positive
from workbench.dynamics.stepsize import (
    STEP_TOLERANCE,
    StepChoice,
    check_tolerance,
    choose_step,
    figure_difference,
    nice_step,
    trajectory_difference,
    trajectory_kernel,
)
from workbench.limits import MAX_STEPS, check_size

__all__ = [
    "ManeuverResult",
    "turning_circle",
    "zigzag",
    "crash_stop",
    "imo_criteria",
    "imo_verdicts",
    "RateLimitedRudder",
    "forget_steps",
    "bang_bang_heading_change",
]

Array = NDArray[np.float64]


@dataclass
class ManeuverResult:
    """Outcome of a manoeuvre: its metrics and the trajectory behind them.

    Attributes
    ----------
    kind : str
        ``turning``, ``zigzag`` or ``stop``.
    ship : str
    metrics : dict
        Named results (keys as in the CLI contract), SI units or as named.
    trajectory : Trajectory
    settings : dict
        Rudder angle, speed, step and other inputs of the run.
    """

    kind: str
    ship: str
    metrics: dict[str, Any]
    trajectory: Trajectory
    settings: dict[str, Any] = field(default_factory=dict)

    def plot(self, plant: Any, path: Any = None) -> Any:
        """Track (with the outline to scale) and time histories as a matplotlib Figure.

        Parameters
        ----------
        plant : Plant
            The ship that sailed it (for the outline).
        path : str or Path, optional
            Also write the figure there.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from workbench.plots.common import maneuver_figure

        return maneuver_figure(self, plant, path=path)


class RateLimitedRudder:
    """Rudder that follows its command at the ship's rudder rate (held per step).

    Parameters
    ----------
    rate : float
        Rudder rate limit, rad/s.
    h : float
        Step, s.
    delta0 : float
        Initial angle, rad.
    """

    def __init__(self, rate: float, h: float, delta0: float = 0.0) -> None:
        self.max_step = rate * h
        self.delta = delta0

    def move(self, command: float) -> float:
        """Advance one step towards ``command`` and return the new angle, rad."""
        d = command - self.delta
        self.delta += min(max(d, -self.max_step), self.max_step)
        return self.delta


def _prepare(
    plant: Plant, speed: float | None, h: float | None
) -> tuple[Array, Array, float, float | None]:
    """Straight run at the approach speed; ``h`` checked (None: chosen by accuracy)."""
    if not plant.has_rudder:
        raise InputError(
            f"ship {plant.name} has no rudder input 'delta'; inputs: {plant.input_names}"
        )
    U = plant.service_speed if speed is None else check_positive("speed", speed, "m/s")
    trims = _TRIMS.setdefault(plant, {})
    if U not in trims:
        trims[U] = plant.straight_run(U)
    x0, u0 = (v.copy() for v in trims[U])
    if h is not None:
        h = check_positive("step h", h)
    return x0, u0, U, h


#: per plant object: approach speed -> its straight run (x0, u0)
_TRIMS: weakref.WeakKeyDictionary[Plant, dict[float, tuple[Array, Array]]] = (
    weakref.WeakKeyDictionary())

#: per plant object: (manoeuvre, its arguments, tolerance) -> StepChoice
_STEPS: weakref.WeakKeyDictionary[Plant, dict[tuple[Any, ...], StepChoice]] = (
    weakref.WeakKeyDictionary())


def forget_steps(plant: Plant) -> None:
    """Drop the step choices and straight runs cached for ``plant`` (the next
    default-step run estimates again; for a plant whose parameters were changed in
    place)."""
    _STEPS.pop(plant, None)
    _TRIMS.pop(plant, None)


def _h_max(plant: Plant, U: float) -> float:
    """Coarsest step of the ladder: half of L/U (the ship travels L/2 in it), rounded
    down to 1, 2 or 5 x 10^k s; the largest step chosen is half of that."""
    return nice_step(0.5 * plant.time_scale(U))


def _by_accuracy(
    plant: Plant, key: tuple[Any, ...], U: float, tol: float,
    run: Callable[[float], tuple[Trajectory, dict[str, Any]]], figures: tuple[str, ...],
    scale: dict[str, float] | None = None,
) -> tuple[StepChoice, tuple[Trajectory, dict[str, Any]] | None]:
    """The step of a manoeuvre by step doubling (:func:`choose_step`), cached per plant.

    The estimate compares the run at h with the run at h/2: the tracks (distance / L),
    the heading (rad) and the manoeuvre's figures (relative). A cached choice returns
    no result (the caller runs at its step: the same result as the first call).
    """
    tol = check_tolerance(tol)
    full = (*key, U, tol)
    cache = _STEPS.setdefault(plant, {})
    if full in cache:
        return cache[full], None
    pos = (plant.state_index("x"), plant.state_index("y"))
    ipsi = plant.state_index("psi")

    def difference(a: tuple[Trajectory, dict[str, Any]],
                   b: tuple[Trajectory, dict[str, Any]]) -> dict[str, float]:
        d = trajectory_difference(a[0].x, b[0].x, pos, ipsi, plant.length)
        d.update(figure_difference(a[1], b[1], figures, scale))
        return d

    choice, result = choose_step(run, difference, _h_max(plant, U), tol)
    cache[full] = choice
    return choice, result


def _at_step(
    plant: Plant, h: float | None, key: tuple[Any, ...], U: float, tol: float,
    run: Callable[[float], tuple[Trajectory, dict[str, Any]]], figures: tuple[str, ...],
    scale: dict[str, float] | None = None,
) -> tuple[Trajectory, dict[str, Any], dict[str, Any]]:
    """The manoeuvre ``run`` at the step ``h``, or (None) at the step chosen by accuracy
    (:func:`_by_accuracy`, its run at that step reused): trajectory, figures and the
    settings keys of the step (:func:`_step_settings`)."""
    choice = None
    out = None
    if h is None:
        choice, out = _by_accuracy(plant, key, U, tol, run, figures, scale)
        h = choice.h
    traj, metrics = run(h) if out is None else out
    return traj, metrics, _step_settings(h, choice)


def _step_settings(h: float, choice: StepChoice | None) -> dict[str, Any]:
    """Settings keys of the step: ``h_s``, ``step_source`` and the estimate when chosen."""
    if choice is None:
        return {"h_s": h, "step_source": "given", "step_error": None, "step_tolerance": None}
    return {"h_s": h, "step_source": "step doubling", **choice.report()}


def _ramp(start: float, target: float, rate: float, T: float) -> tuple[float, float]:
    """A rate-limited move from ``start`` toward ``target`` over T s: (end value, mean).

    The actuator moves at ``rate`` until it reaches ``target``, then holds it.
    """
    if T <= 0.0:
        return start, start
    d = target - start
    tr = abs(d) / rate if rate > 0 else math.inf
    if tr >= T:
        end = start + math.copysign(rate * T, d)
        return end, 0.5 * (start + end)
    return target, (0.5 * (start + target) * tr + target * (T - tr)) / T


def _ramp_means(start: float, target: float, rate: float, h: float, n: int) -> Array:
    """Step means of ``start -> target`` at ``rate`` over n steps of h (then held), within
    [start, target] exactly (the held target is the target, not a rounded mean)."""
    R = rate * (1.0 if target >= start else -1.0)
    T = (target - start) / R if R != 0 else 0.0
    k = np.arange(n, dtype=float)
    a, b = k * h, (k + 1) * h
    # integral of the ramp over [a, min(b, T)], plus target over the rest of the step
    e = np.minimum(b, T)
    ramp = np.where(a < T, start * (e - a) + 0.5 * R * (e * e - a * a), 0.0)
    held = target * (b - np.maximum(a, np.minimum(b, T)))
    m = np.where(a >= T, target, (ramp + held) / h)
    return np.clip(m, min(start, target), max(start, target))


def _crossing(t: Array, y: Array, level: float) -> float:
    """First time y crosses ``level`` upwards (linear interpolation); nan if never."""
    idx = np.nonzero(y >= level)[0]
    if idx.size == 0:
        return math.nan
    k = int(idx[0])
    if k == 0:
        return float(t[0])
    y0, y1 = y[k - 1], y[k]
    return float(t[k - 1] + (level - y0) / (y1 - y0) * (t[k] - t[k - 1]))


def _interp_at(t: Array, series: Array, when: float) -> float:
    return float(np.interp(when, t, series)) if math.isfinite(when) else math.nan


def _speed(plant: Plant, X: Array) -> Array:
    idx = plant.nav_indices()
    if "u" in idx:
        u = X[:, idx["u"]]
        v = X[:, idx["v"]] if "v" in idx else 0.0
        return np.hypot(u, v)
    return np.full(X.shape[0], plant.service_speed)


def _turning_run(plant: Plant, x0: Array, u0: Array, rudder: float, T: float, h: float,
                 psi0: float, max_change: float, ipsi: int, ir: int, tl: float) -> Trajectory:
    """The turning run as one compiled kernel call (the rudder schedule is known ahead).

    The rudder moves from 0 toward ``rudder`` at the rudder rate; each step holds the
    mean angle of that motion over the step (a zero-order hold of the step mean is
    second order in h, so the step can follow the dynamics rather than the ramp).
    The run stops at the first state past the heading change whose yaw rate has
    settled, |r_k - r_{k-1}| / h * L/U < 2e-4 |r_k|.
    """
    n = check_size(f"duration = {T:g} s / h = {h:g} s", check_positive("duration", T) / h,
                   MAX_STEPS, "steps")
    if n < 1:
        raise InputError(f"duration = {T} s is shorter than one step h = {h} s")
    i_d = plant.input_index("delta")
    U = np.tile(u0, (n, 1))
    U[:, i_d] = np.sign(rudder) * _ramp_means(0.0, abs(rudder), plant.rudder_rate, h, n)
    side = 1.0 if rudder > 0 else -1.0

    def until(X: Array) -> int | None:
        r = X[:, ir]
        r_prev = np.concatenate([[0.0], r[:-1]])
        ok = (side * (X[:, ipsi] - psi0) >= max_change) & (
            np.abs(r - r_prev) / h * tl < 2e-4 * np.abs(r))
        ok[0] = False
        hit = np.nonzero(ok)[0]
        return int(hit[0]) if hit.size else None

    return _scheduled_run(plant, x0, U, h, until)


def _scheduled_run(plant: Plant, x0: Array, U: Array, h: float,
                   until: Callable[[Array], int | None]) -> Trajectory:
    """A run whose inputs are known ahead, as one compiled kernel call (early stop by
    ``until``); the trajectory is that of :func:`simulate` with the same stop."""
    X = trajectory_kernel(plant).simulate(x0, U, h, until=until)
    last = X.shape[0] - 1
    Uo = np.vstack([U[:last], U[last - 1: last]])
    return Trajectory(np.arange(last + 1) * h, X, Uo, plant.state_names, plant.input_names,
                      {"method": "rk4", "h": h, "kernel": True, "inputs": "step means"})


def turning_circle(
    plant: Plant,
    rudder: float,
    speed: float | None = None,
    h: float | None = None,
    max_heading_change: float = 2 * math.pi + math.pi,
    max_time: float | None = None,
    step_tolerance: float = STEP_TOLERANCE,
) -> ManeuverResult:
    """Turning-circle test.

    Parameters
    ----------
    plant : Plant
    rudder : float
        Rudder angle, rad (negative = port). Must be within the ship's limit.
    speed : float, optional
        Approach speed, m/s (default: service speed).
    h : float, optional
        Step, s. Default: chosen by accuracy, the largest step of the ladder
        h_max / 2^k (h_max: L/U / 2 rounded down to 1, 2 or 5 x 10^j s) whose
        step-doubling error estimate (tracks per L, heading in rad, the figures
        relative) is within ``step_tolerance``
        (:func:`workbench.dynamics.stepsize.choose_step`; cached per plant object,
        speed, rudder and duration).
    max_heading_change : float
        The run stops once past this heading change, rad (default 540 deg), and the
        yaw rate has settled (|dr/dt| L/U < 2e-4 |r|), so that the steady values are steady.
    max_time : float, optional
        Time limit, s (default 60 L/U).
    step_tolerance : float
        Tolerance of the estimated error when the step is chosen (default
        :data:`workbench.dynamics.stepsize.STEP_TOLERANCE`, 1e-3).

    Returns
    -------
    ManeuverResult
        Metrics: ``advance_L``, ``transfer_L``, ``tactical_diameter_L``,
        ``steady_diameter_L`` and the same with ``_m``, ``speed_loss`` (1 -
        U_steady/U0, fraction), ``time_to_90_s``, ``time_to_180_s``,
        ``steady_yaw_rate_deg_s``, ``steady_speed_mps``; a plant with a roll
        state ``phi`` also ``heel_max_deg`` (largest |phi| of the run) and
        ``heel_steady_deg`` (phi at the settled end, signed: negative = to port).
        Settings: ``h_s``, ``step_source`` (``step doubling`` or ``given``),
        ``step_error`` (the estimate at ``h_s``), ``step_tolerance`` and, when
        chosen, ``step_error_parts`` and ``step_ladder``.
    """
    check_plant(plant)
    plant.check_rudder(rudder)
    if rudder == 0.0:
        raise InputError("rudder = 0 deg: a turning circle needs a non-zero rudder angle")
    x0, u0, U, h = _prepare(plant, speed, h)
    T = max_time if max_time is not None else 60.0 * plant.time_scale(U)

    def run(hh: float) -> tuple[Trajectory, dict[str, Any]]:
        return _turning(plant, rudder, x0, u0, U, hh, max_heading_change, T)

    traj, metrics, step = _at_step(plant, h, ("turning", rudder, max_heading_change, T), U,
                                   step_tolerance, run, _TURNING_FIGURES)
    return ManeuverResult(
        "turning", plant.name, metrics, traj,
        {"rudder_deg": math.degrees(rudder), "speed_mps": U, **step},
    )


#: the figures whose step-doubling change is part of the turning circle's estimate
_TURNING_FIGURES = ("advance_L", "transfer_L", "tactical_diameter_L", "time_to_90_s",
                    "time_to_180_s", "steady_diameter_L", "speed_loss")


def _turning(plant: Plant, rudder: float, x0: Array, u0: Array, U: float, h: float,
             max_heading_change: float, T: float) -> tuple[Trajectory, dict[str, Any]]:
    """One turning run at step ``h`` and its metrics."""
    side = 1.0 if rudder > 0 else -1.0
    ipsi = plant.state_index("psi")
    psi0 = float(x0[ipsi])
    ir = plant.state_index("r")
    tl = plant.time_scale(U)
    traj = _turning_run(plant, x0, u0, rudder, T, h, psi0, max_heading_change, ipsi, ir, tl)
    t, X = traj.t, traj.x
    L = plant.length
    dpsi = side * (X[:, ipsi] - psi0)
    xs, ys = X[:, plant.state_index("x")], X[:, plant.state_index("y")]
    # along / across the initial heading
    c, s = math.cos(psi0), math.sin(psi0)
    along = c * (xs - xs[0]) + s * (ys - ys[0])
    across = side * (-s * (xs - xs[0]) + c * (ys - ys[0]))
    t90 = _crossing(t, dpsi, math.pi / 2)
    t180 = _crossing(t, dpsi, math.pi)
    advance = _interp_at(t, along, t90)
    transfer = _interp_at(t, across, t90)
    tactical = _interp_at(t, across, t180)
    Us = _speed(plant, X)
    r = X[:, plant.state_index("r")]
    # steady values: the end of the run, where the yaw rate has settled
    U_ss = float(Us[-1])
    r_ss = float(abs(r[-1]))
    D_ss = 2.0 * U_ss / r_ss if r_ss > 0 else math.inf
    metrics = {
        "advance_m": advance,
        "transfer_m": transfer,
        "tactical_diameter_m": tactical,
        "steady_diameter_m": D_ss,
        "advance_L": advance / L,
        "transfer_L": transfer / L,
        "tactical_diameter_L": tactical / L,
        "steady_diameter_L": D_ss / L,
        "speed_loss": 1.0 - U_ss / U,
        "time_to_90_s": t90,
        "time_to_180_s": t180,
        "steady_yaw_rate_deg_s": math.degrees(r_ss) * side,
        "steady_speed_mps": U_ss,
        "max_heading_change_deg": math.degrees(float(dpsi.max())),
    }
    if "phi" in plant.state_names:
        phi = X[:, plant.state_index("phi")]
        metrics["heel_max_deg"] = math.degrees(float(np.abs(phi).max()))
        metrics["heel_steady_deg"] = math.degrees(float(phi[-1]))
    return traj, metrics


def zigzag(
    plant: Plant,
    angle: float,
    heading_angle: float | None = None,
    speed: float | None = None,
    h: float | None = None,
    executes: int = 5,
    max_time: float | None = None,
    step_tolerance: float = STEP_TOLERANCE,
) -> ManeuverResult:
    """Zig-zag test (angle/heading_angle, first rudder to starboard).

    The rudder moves at the ship's rudder rate (each step holds the mean angle of
    that motion over the step); each reversal happens at the instant the heading
    deviation reaches ``heading_angle``, located within the step (cubic Hermite
    interpolation of the heading with the plant's own heading rate), the step then
    recomputed with the reversed command from that instant. The overshoots and
    the time to check are the extremes of the heading between reversals
    (parabola through the three samples at the largest, so they do not depend on
    where the samples fall).

    Parameters
    ----------
    plant : Plant
    angle : float
        Rudder angle, rad (> 0).
    heading_angle : float, optional
        Heading deviation that triggers each rudder reversal, rad (default: ``angle``).
    speed : float, optional
        Approach speed, m/s.
    h : float, optional
        Step, s. Default: chosen by accuracy (as :func:`turning_circle`, the
        figures below in the estimate, each relative to itself).
    executes : int
        Number of rudder reversals before the run ends (>= 3).
    max_time : float, optional
        Time limit, s (default 80 L/U).
    step_tolerance : float
        Tolerance of the estimated error when the step is chosen (default 1e-3).

    Returns
    -------
    ManeuverResult
        Metrics: ``first_overshoot_deg``, ``second_overshoot_deg``,
        ``initial_turning_time_s`` (time to the first reversal), ``period_s``
        (first to third reversal), ``distance_at_first_execute_L`` and
        ``time_to_check_s``. Settings: the step keys of :func:`turning_circle`.
    """
    check_plant(plant)
    check_number(angle, "angle", "rad")
    if heading_angle is not None:
        check_number(heading_angle, "heading_angle", "rad")
    if not (angle > 0):
        raise InputError(f"angle = {math.degrees(angle):.6g} deg: expected a positive rudder angle")
    plant.check_rudder(angle, "angle")
    psi_sw = angle if heading_angle is None else heading_angle
    if not psi_sw > 0:
        raise InputError(f"heading_angle = {psi_sw!r} rad: expected > 0")
    x0, u0, U, h = _prepare(plant, speed, h)
    T = max_time if max_time is not None else 80.0 * plant.time_scale(U)

    def run(hh: float) -> tuple[Trajectory, dict[str, Any]]:
        return _zigzag(plant, angle, psi_sw, x0, u0, hh, executes, T)

    a_deg = math.degrees(psi_sw)
    # overshoots relative to themselves (floor: a tenth of the heading angle)
    scale = {"first_overshoot_deg": 0.1 * a_deg, "second_overshoot_deg": 0.1 * a_deg}
    traj, metrics, step = _at_step(plant, h, ("zigzag", angle, psi_sw, executes, T), U,
                                   step_tolerance, run, _ZIGZAG_FIGURES, scale)
    return ManeuverResult(
        "zigzag", plant.name, metrics, traj,
        {"angle_deg": math.degrees(angle), "heading_angle_deg": math.degrees(psi_sw),
         "speed_mps": U, **step},
    )


#: the figures whose step-doubling change is part of the zig-zag's estimate
_ZIGZAG_FIGURES = ("first_overshoot_deg", "second_overshoot_deg", "initial_turning_time_s",
                   "period_s", "time_to_check_s", "distance_at_first_execute_L")


def _hermite_crossing(y0: float, y1: float, m0: float, m1: float, h: float,
                      level: float) -> float:
    """First s in [0, h] where the cubic Hermite through (0, y0, m0), (h, y1, m1) is
    ``level`` (y0 < level <= y1); linear interpolation if the cubic has none there."""
    # p(z) = y0 + m0 h z + (3 (y1 - y0) - (2 m0 + m1) h) z^2 + (2 (y0 - y1) + (m0 + m1) h) z^3
    if y0 >= level:
        return 0.0
    c = [2 * (y0 - y1) + (m0 + m1) * h, 3 * (y1 - y0) - (2 * m0 + m1) * h, m0 * h, y0 - level]
    roots = [z.real for z in np.roots(c) if abs(z.imag) < 1e-9 and -1e-9 <= z.real <= 1 + 1e-9]
    if roots:
        return min(max(min(roots), 0.0), 1.0) * h
    return (level - y0) / (y1 - y0) * h


def _peak(t: Array, y: Array, k: int) -> tuple[float, float]:
    """Vertex (t, y) of the parabola through samples k - 1, k, k + 1 (the sample itself at
    an end or when the three are collinear)."""
    if k <= 0 or k >= y.size - 1:
        return float(t[k]), float(y[k])
    ya, yb, yc = float(y[k - 1]), float(y[k]), float(y[k + 1])
    ha, hc = float(t[k] - t[k - 1]), float(t[k + 1] - t[k])
    den = ha * hc * (ha + hc)
    a2 = (hc * (ya - yb) + ha * (yc - yb)) / den  # y = yb + a1 s + a2 s^2 around t[k]
    a1 = (ha * ha * (yc - yb) - hc * hc * (ya - yb)) / den
    if a2 == 0.0:
        return float(t[k]), yb
    s = min(max(-a1 / (2 * a2), -ha), hc)
    return float(t[k]) + s, yb + a1 * s + a2 * s * s


def _zigzag(plant: Plant, angle: float, psi_sw: float, x0: Array, u0: Array, h: float,
            executes: int, T: float) -> tuple[Trajectory, dict[str, Any]]:
    """One zig-zag run at step ``h`` (per-step compiled RK4 from Python) and its metrics."""
    i_d = plant.input_index("delta")
    ipsi = plant.state_index("psi")
    psi0 = float(x0[ipsi])
    n = check_size(f"duration = {T:g} s / h = {h:g} s", check_positive("duration", T) / h,
                   MAX_STEPS, "steps")
    if n < 1:
        raise InputError(f"duration = {T} s is shorter than one step h = {h} s")
    stepper = Stepper(plant)
    bx, bu, bw, bh, xn = stepper.buffers
    evaluate = stepper.evaluate
    bw[:] = 0.0
    bh[0] = h
    rate = plant.rudder_rate
    X = np.empty((n + 1, plant.nx))
    Uh = np.empty((n + 1, plant.nu))
    X[0] = x0
    uk = u0.copy()
    cmd, delta = angle, 0.0
    switches: list[float] = []
    w0 = np.zeros(plant.nw)
    last = n
    status = ""
    for k in range(n):
        delta_end, mean = _ramp(delta, cmd, rate, h)
        uk[i_d] = mean
        bx[:] = X[k]
        bu[:] = uk
        evaluate()
        y0 = float(X[k, ipsi] - psi0) * (1.0 if cmd > 0 else -1.0)
        y1 = float(xn[ipsi] - psi0) * (1.0 if cmd > 0 else -1.0)
        if y1 >= psi_sw:
            sign = 1.0 if cmd > 0 else -1.0
            m0 = sign * float(plant.rhs(X[k], uk, w0)[ipsi])
            m1 = sign * float(plant.rhs(xn.copy(), uk, w0)[ipsi])
            s = _hermite_crossing(y0, y1, m0, m1, h, psi_sw)
            switches.append(k * h + s)
            d_s, m_a = _ramp(delta, cmd, rate, s)
            cmd = -cmd
            delta_end, m_b = _ramp(d_s, cmd, rate, h - s)
            uk[i_d] = (m_a * s + m_b * (h - s)) / h
            bx[:] = X[k]
            bu[:] = uk
            evaluate()
        delta = delta_end
        Uh[k] = uk
        X[k + 1] = xn
        sx = float(xn.sum())
        if sx - sx != 0.0:  # NaN or inf
            last, status = k + 1, "diverged"
            break
        if len(switches) >= executes:
            last = k + 1
            break
    Uh[last] = Uh[last - 1]
    info: dict[str, object] = {"method": "rk4", "h": h, "inputs": "step means"}
    if status:
        info["status"] = status
    traj = Trajectory(np.arange(last + 1) * h, X[: last + 1], Uh[: last + 1],
                      plant.state_names, plant.input_names, info)
    sw = switches
    t = traj.t
    dpsi = np.degrees(traj.x[:, ipsi] - psi0)
    a_deg = math.degrees(psi_sw)
    if len(sw) < 3:
        raise InputError(
            f"zig-zag {math.degrees(angle):.3g}/{a_deg:.3g} on {plant.name}: only {len(sw)} "
            f"rudder reversals within {T:.1f} s (the ship does not answer the rudder enough)"
        )
    seg1 = np.nonzero((t >= sw[0]) & (t <= sw[1]))[0]
    seg2 = np.nonzero((t >= sw[1]) & (t <= sw[2]))[0]
    t_check, top = _peak(t, dpsi, int(seg1[np.argmax(dpsi[seg1])]))
    _, bottom = _peak(t, -dpsi, int(seg2[np.argmax(-dpsi[seg2])]))
    Us = _speed(plant, traj.x)
    dist = np.concatenate([[0.0], np.cumsum(0.5 * (Us[1:] + Us[:-1]) * np.diff(t))])
    metrics = {
        "first_overshoot_deg": top - a_deg,
        "second_overshoot_deg": bottom - a_deg,
        "initial_turning_time_s": float(sw[0]),
        "period_s": float(sw[2] - sw[0]),
        "time_to_check_s": t_check,
        "distance_at_first_execute_L": float(np.interp(sw[0], t, dist)) / plant.length,
        "reversal_times_s": [float(v) for v in sw],
    }
    return traj, metrics


def crash_stop(
    plant: Plant,
    speed: float | None = None,
    astern_rps: float | None = None,
    h: float | None = None,
    rpm_rate: float | None = None,
    max_time: float | None = None,
    stop_speed: float = 0.0,
    step_tolerance: float = STEP_TOLERANCE,
) -> ManeuverResult:
    """Crash-stop (full astern) test from a straight run.

    The propeller is reversed from the self-propulsion rpm to ``astern_rps`` at
    ``rpm_rate`` rps/s (through zero; each step holds the mean rate of that
    motion over the step), rudder amidships; the run ends when the surge speed
    reaches ``stop_speed``, at the instant located within the last step (linear
    interpolation), where the reaches are read.

    Parameters
    ----------
    plant : Plant
        Must have an input ``n`` (propeller, rps) and states ``u``, ``v``.
    speed : float, optional
        Approach speed, m/s.
    astern_rps : float, optional
        Astern rpm in rps (negative); default minus the approach rpm.
    h : float, optional
        Step, s. Default: chosen by accuracy (as :func:`turning_circle`, the
        reaches and the time to stop in the estimate).
    rpm_rate : float, optional
        Propeller rate limit, rps/s (default: reversal in 0.5 L/U).
    max_time : float, optional
        Time limit, s (default 100 L/U).
    stop_speed : float
        Surge speed that ends the run, m/s.
    step_tolerance : float
        Tolerance of the estimated error when the step is chosen (default 1e-3).

    Returns
    -------
    ManeuverResult
        Metrics: ``track_reach_L`` and ``_m`` (distance along the track),
        ``head_reach_L`` and ``_m`` (along the initial heading), ``lateral_deviation_L``,
        ``time_to_stop_s``, ``stopped`` (bool). Settings: the step keys of
        :func:`turning_circle`.
    """
    check_plant(plant)
    if "n" not in plant.input_names or "u" not in plant.state_names:
        raise InputError(
            f"ship {plant.name} has no propeller input 'n' and surge state 'u'; a crash stop "
            f"needs both (inputs: {plant.input_names})"
        )
    x0, u0, U, h = _prepare(plant, speed, h)
    i_n = plant.input_index("n")
    n0 = float(u0[i_n])
    n_ast = -abs(n0) if astern_rps is None else float(astern_rps)
    if n_ast >= 0:
        raise InputError(f"astern_rps = {n_ast!r} rps: expected a negative (astern) value")
    rate = rpm_rate if rpm_rate is not None else (n0 - n_ast) / (0.5 * plant.time_scale(U))
    rate = check_positive("rpm_rate", rate, "rps/s")
    T = max_time if max_time is not None else 100.0 * plant.time_scale(U)
    check_positive("duration", T)

    def run(hh: float) -> tuple[Trajectory, dict[str, Any]]:
        return _crash_stop(plant, x0, u0, hh, n0, n_ast, rate, T, stop_speed)

    traj, metrics, step = _at_step(plant, h, ("stop", n_ast, rate, T, stop_speed), U,
                                   step_tolerance, run, _STOP_FIGURES,
                                   {"lateral_deviation_L": 1.0})
    return ManeuverResult(
        "stop", plant.name, metrics, traj,
        {"speed_mps": U, "n0_rps": n0, "astern_rps": n_ast, "rpm_rate": rate, **step},
    )


#: the figures whose step-doubling change is part of the crash stop's estimate
_STOP_FIGURES = ("track_reach_L", "head_reach_L", "lateral_deviation_L", "time_to_stop_s")


def _crash_stop(plant: Plant, x0: Array, u0: Array, h: float, n0: float, n_ast: float,
                rate: float, T: float, stop_speed: float
                ) -> tuple[Trajectory, dict[str, Any]]:
    """One crash-stop run at step ``h`` (one kernel call) and its metrics."""
    i_n = plant.input_index("n")
    iu = plant.state_index("u")
    n_steps = check_size(f"duration = {T:g} s / h = {h:g} s", T / h, MAX_STEPS, "steps")
    if n_steps < 1:
        raise InputError(f"duration = {T} s is shorter than one step h = {h} s")
    sched = np.tile(u0, (n_steps, 1))
    sched[:, i_n] = _ramp_means(n0, n_ast, rate, h, n_steps)

    def until(X: Array) -> int | None:
        hit = np.nonzero(X[1:, iu] <= stop_speed)[0]
        return int(hit[0]) + 1 if hit.size else None

    traj = _scheduled_run(plant, x0, sched, h, until)
    X, t = traj.x, traj.t
    L = plant.length
    xs, ys = X[:, plant.state_index("x")], X[:, plant.state_index("y")]
    psi0 = x0[plant.state_index("psi")]
    c, s = math.cos(psi0), math.sin(psi0)
    along = c * (xs - xs[0]) + s * (ys - ys[0])
    lateral = -s * (xs - xs[0]) + c * (ys - ys[0])
    seg = np.hypot(np.diff(xs), np.diff(ys))
    stopped = bool(X[-1, iu] <= stop_speed)
    f = 1.0  # fraction of the last step before the surge speed reached stop_speed
    if stopped and X.shape[0] > 1:
        ua, ub = float(X[-2, iu]), float(X[-1, iu])
        f = (ua - stop_speed) / (ua - ub) if ua > ub else 1.0
    track = float(np.sum(seg[:-1]) + f * seg[-1]) if seg.size else 0.0

    def at_stop(v: Array) -> float:
        return float(v[-2] + f * (v[-1] - v[-2])) if v.size > 1 else float(v[-1])

    metrics = {
        "track_reach_m": track,
        "track_reach_L": track / L,
        "head_reach_m": at_stop(along),
        "head_reach_L": at_stop(along) / L,
        "lateral_deviation_L": at_stop(lateral) / L,
        "time_to_stop_s": at_stop(t) if stopped else math.nan,
        "stopped": stopped,
    }
    return traj, metrics


#: ships shorter than this are outside the scope of MSC.137(76) (Section 1.2), m
IMO_MIN_LENGTH = 100.0


def _overshoot_limits(LV: float) -> tuple[float, float]:
    """10/10 first and second overshoot limits, deg, at L/V (s) (MSC.137(76) 5.3.3)."""
    lim1 = 10.0 if LV < 10 else 20.0 if LV >= 30 else 5.0 + 0.5 * LV
    lim2 = 25.0 if LV < 10 else 40.0 if LV >= 30 else 17.5 + 0.75 * LV
    return lim1, lim2


def imo_verdicts(plant: Plant, result: ManeuverResult) -> list[dict[str, Any]]:
    """The IMO MSC.137(76) verdicts of one manoeuvre, read from the run that happened.

    A turning circle at 35 deg (or the ship's maximum rudder, if smaller) gives the
    advance and tactical-diameter criteria; a 10/10 zig-zag gives the initial turning
    and both overshoots, a 20/20 zig-zag its first overshoot; a crash stop the track
    reach. Another rudder or zig-zag angle gives rows with verdict ``n/a`` (the
    criteria are defined at those angles only). The overshoot limits use L/V at the
    run's approach speed.

    Parameters
    ----------
    plant : Plant
        The ship that sailed it (its length and rudder limit).
    result : ManeuverResult
        A turning circle, zig-zag or crash stop.

    Returns
    -------
    list of dict
        ``criterion``, ``value``, ``limit``, ``unit`` (``L`` or ``deg``), ``verdict``
        (``pass``/``fail``/``n/a``) and ``note`` (why ``n/a``; or that the ship is
        shorter than the 100 m of the standard's scope, so the verdict is indicative).

    Examples
    --------
    >>> import math, workbench as wb
    >>> from workbench.design.maneuvers import imo_verdicts
    >>> ship = wb.load_ship("kvlcc2")
    >>> rows = imo_verdicts(ship, wb.zigzag(ship, math.radians(20)))
    >>> [(r["criterion"], r["verdict"]) for r in rows]
    [('20/20 zig-zag: first overshoot', 'pass')]
    """
    rows: list[dict[str, Any]] = []
    scope = "" if plant.length >= IMO_MIN_LENGTH else (
        f"L = {plant.length:g} m < {IMO_MIN_LENGTH:g} m: outside the standard's scope, indicative")
    m, st = result.metrics, result.settings

    def row(name: str, value: float, limit: float, unit: str, note: str = "") -> None:
        ok = math.isfinite(value) and value <= limit
        verdict = "n/a" if note else "pass" if ok else "fail"
        rows.append({"criterion": name, "value": value, "limit": limit, "unit": unit,
                     "verdict": verdict, "note": note or scope})

    U = float(st.get("speed_mps", plant.service_speed))
    LV = plant.length / U
    if result.kind == "turning":
        hard = math.degrees(min(math.radians(35.0), plant.rudder_limit))
        rudder = abs(float(st.get("rudder_deg", math.nan)))
        note = "" if abs(rudder - hard) < 1e-6 else (
            f"defined at {hard:g} deg rudder; this run: {rudder:g} deg")
        row("turning: advance", m["advance_L"], 4.5, "L", note)
        row("turning: tactical diameter", m["tactical_diameter_L"], 5.0, "L", note)
    elif result.kind == "zigzag":
        angle = float(st.get("angle_deg", math.nan))
        same = abs(float(st.get("heading_angle_deg", angle)) - angle) < 1e-9
        lim1, lim2 = _overshoot_limits(LV)
        if same and abs(angle - 10.0) < 1e-9:
            row("initial turning: distance at 10 deg", m["distance_at_first_execute_L"], 2.5, "L")
            row("10/10 zig-zag: first overshoot", m["first_overshoot_deg"], lim1, "deg")
            row("10/10 zig-zag: second overshoot", m["second_overshoot_deg"], lim2, "deg")
        elif same and abs(angle - 20.0) < 1e-9:
            row("20/20 zig-zag: first overshoot", m["first_overshoot_deg"], 25.0, "deg")
        else:
            note = (f"defined for the 10/10 and 20/20 zig-zags; this run: "
                    f"{angle:g}/{float(st.get('heading_angle_deg', angle)):g}")
            row("zig-zag: first overshoot", m["first_overshoot_deg"], math.nan, "deg", note)
    elif result.kind == "stop":
        row("crash stop: track reach", m["track_reach_L"], 15.0, "L")
    return rows


def imo_criteria(plant: Plant, speed: float | None = None) -> list[dict[str, Any]]:
    """IMO MSC.137(76) manoeuvring criteria as a verdict table.

    Criteria (MSC.137(76) Section 5.3), with L/V in s at the test speed:
    advance <= 4.5 L and tactical diameter <= 5 L (35 deg turning, or the
    ship's maximum angle); initial turning: <= 2.5 L travelled by the first
    execute of the 10/10 zig-zag; 10/10 first overshoot <= 10 deg (L/V < 10 s),
    <= 20 deg (L/V >= 30 s), else 5 + 0.5 L/V deg; 10/10 second overshoot
    <= that + 15 deg; 20/20 first overshoot <= 25 deg; crash-stop track reach
    <= 15 L (where the plant has a propeller).

    Returns
    -------
    list of dict
        Rows with ``criterion``, ``value``, ``limit``, ``unit``, ``verdict``
        (``pass``/``fail``/``n/a``) and ``note`` (:func:`imo_verdicts`, one definition).
    """
    check_plant(plant)
    U = plant.service_speed if speed is None else speed
    hard = min(math.radians(35.0), plant.rudder_limit)
    rows = imo_verdicts(plant, turning_circle(plant, hard, U))
    rows += imo_verdicts(plant, zigzag(plant, math.radians(10.0), speed=U))
    rows += imo_verdicts(plant, zigzag(plant, math.radians(20.0), speed=U))
    if "n" in plant.input_names and "u" in plant.state_names:
        rows += imo_verdicts(plant, crash_stop(plant, U))
    else:
        rows.append({"criterion": "crash stop: track reach", "value": math.nan, "limit": 15.0,
                     "unit": "L", "verdict": "n/a", "note": "the plant has no propeller"})
    return rows


def bang_bang_heading_change(plant: Plant, change: float, rudder: float, h: float = 0.05,
                             duration: float = 200.0) -> tuple[float, float]:
    """The fastest rest-to-rest heading change at a rudder limit: the bang-bang turn.

    From the plant's straight run at its service speed: full ``rudder`` to starboard,
    then full opposite rudder from the switch step that brings the yaw rate back to 0
    once the heading has changed by ``change`` (bisection on the switch step; inputs
    held over steps of ``h``, the plant's own steering gear). It bounds how fast any
    autopilot with that rudder limit can turn the ship (the design rule of a heading
    reference model's bandwidth).

    Parameters
    ----------
    plant : Plant
        A plant with ``psi`` and ``r`` states and a rudder input ``delta``; a
        ``phi`` state (roll), if present, gives the peak heel.
    change : float
        Heading change, rad (> 0).
    rudder : float
        Rudder limit, rad (> 0).
    h : float
        Step of the held inputs, s.
    duration : float
        Longest run simulated, s.

    Returns
    -------
    time : float
        Arrival time, s: the step at which the yaw rate returns to 0.
    heel : float
        Peak heel up to the arrival, deg (``nan`` without a ``phi`` state).

    Raises
    ------
    InputError
        A non-positive or non-finite argument, a plant without ``psi``/``r``, or a
        change the turn does not reach within ``duration``.
    """
    from workbench.dynamics.kernel import TrajectoryKernel

    check_plant(plant, "plant")
    change = check_positive("change", change, "rad")
    rudder = check_positive("rudder", rudder, "rad")
    h = check_positive("h", h)
    duration = check_positive("duration", duration)
    names = list(plant.state_names)
    for s in ("psi", "r"):
        if s not in names:
            raise InputError(f"plant {plant.name!r} has no state {s!r}: expected the "
                             "heading and yaw-rate states")
    if "delta" not in plant.input_names:
        raise InputError(f"plant {plant.name!r} has no input 'delta': expected a rudder")
    x0, u0 = plant.straight_run(plant.service_speed)
    kern = TrajectoryKernel(plant, chunk=400)
    ipsi, ir = plant.state_index("psi"), plant.state_index("r")
    idelta = plant.input_index("delta")
    iphi = plant.state_index("phi") if "phi" in names else None
    n = int(round(duration / h))

    def arrival(k: int) -> tuple[int | None, Array]:
        """The step at which the yaw rate returns to 0 after a switch at step ``k`` (None:
        not within the run), and the trajectory."""
        u = np.tile(u0, (n, 1))
        u[:k, idelta], u[k:, idelta] = rudder, -rudder
        x = kern.simulate(x0, u, h)
        back = np.flatnonzero(x[k:, ir] <= 0.0)
        return (k + int(back[0]) if back.size else None), x

    # bisection on the switch step: a switch too late overshoots the change (or never
    # brings the yaw rate back within the run), one too early stops short of it
    lo, hi = 1, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        j, x = arrival(mid)
        short = j is not None and x[j, ipsi] - x0[ipsi] < change
        lo, hi = (mid, hi) if short else (lo, mid)
    j, x = arrival(hi)
    if j is None or x[j, ipsi] - x0[ipsi] < change:
        raise InputError(f"duration = {duration!r} s: the heading change of {change!r} rad "
                         "is not reached with that rudder within the run; expected a longer "
                         "run or a larger rudder")
    heel = (math.degrees(float(np.max(np.abs(x[: j + 1, iphi])))) if iphi is not None
            else float("nan"))
    return j * h, heel
