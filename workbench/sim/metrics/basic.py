"""Basic metric sets of a closed-loop run (registered in :data:`workbench.sim.components.METRICS`).

Each function takes the run's :class:`~workbench.sim.metrics.context.RunContext`
and returns a flat dict of floats and booleans whose names carry their unit
(``_deg``, ``_m``, ``_s`` ...). Units and limits are those of the plant object
that ran (``ctx.plant``). Options come from the ``[metrics]`` table: ``settle``
(s, default 120) is the time after each heading-reference change excluded from
the steady heading error (the start of the run counts as a change: the first
``settle`` s are never steady).

Non-finite samples (the last row of a diverged run) are left out of every RMS,
maximum and minimum: :func:`rms` and :func:`finite_max` are over the finite
entries, NaN when there are none. A figure "at the end" is the last logged
sample as it is (NaN when that sample is). NumPy's invalid-value warnings that
such a row raises on its way to the NaN that is left out (``inf - inf``,
``inf * 0``, ``cos(inf)``) are silenced where the sets compute
(:func:`quiet_nonfinite`); the values are the same.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

from plants.angles import wrap_to_pi

__all__ = ["basic", "heading", "estimation", "actuators", "rms", "finite_max"]

Array = NDArray[np.float64]
F = TypeVar("F", bound=Callable[..., Any])


def quiet_nonfinite(fn: F) -> F:
    """``fn`` run under ``np.errstate(invalid="ignore")``.

    A diverged run's last row is inf or NaN; arithmetic on it gives NaN (which the
    metrics leave out) and NumPy's "invalid value encountered" RuntimeWarning. The
    warning says nothing about the run, so a metric set is wrapped in this; no
    value changes (the error state only decides whether NumPy warns).
    """
    @functools.wraps(fn)
    def quiet(*args: Any, **kwargs: Any) -> Any:
        with np.errstate(invalid="ignore"):
            return fn(*args, **kwargs)

    return cast(F, quiet)


def rms(a: Array) -> float:
    """Root mean square of the finite entries (NaN when there are none)."""
    a = np.asarray(a, dtype=float)
    a = a[np.isfinite(a)]
    return float(np.sqrt(np.mean(a * a))) if a.size else math.nan


def finite_max(a: Array) -> float:
    """Maximum of the finite entries (NaN when there are none).

    Examples
    --------
    >>> finite_max(np.array([1.0, 3.0, np.nan])), finite_max(np.array([np.nan]))
    (3.0, nan)
    """
    a = np.asarray(a, dtype=float)
    a = a[np.isfinite(a)]
    return float(np.max(a)) if a.size else math.nan


def rudder_input(ctx: Any) -> str | None:
    """The run's rudder input (:attr:`~workbench.sim.metrics.context.RunContext.rudder`),
    None without one; for a context object without that attribute, ``delta`` when the
    log has it."""
    if hasattr(ctx, "rudder"):
        return ctx.rudder
    return "delta" if "delta" in ctx.log.input_names else None


def basic(ctx: Any) -> dict[str, float | bool]:
    """Completion, simulated time, final position, distance run, max yaw rate and rudder.

    ``completed`` is true when the run reached the scenario's duration with status
    ``"ok"`` (``ctx.status``): a run that diverged or failed at its final row has
    every row logged but did not complete. The rudder is the run's rudder input
    (``ctx.rudder``, the ``[actuators.rudder] input``).
    """
    log = ctx.log
    t = log.time
    out: dict[str, float | bool] = {
        "completed": bool(log.n_valid == log.t.shape[0]
                          and getattr(ctx, "status", "ok") == "ok"),
        "sim_time_s": float(t[-1]) if t.size else 0.0,
    }
    if "x" in log.state_names and "y" in log.state_names:
        x, y = log.state("x"), log.state("y")
        out["final_x_m"] = float(x[-1])
        out["final_y_m"] = float(y[-1])
        out["distance_m"] = float(np.sum(np.hypot(np.diff(x), np.diff(y))))
    if "r" in log.state_names:
        out["max_abs_r_deg_s"] = math.degrees(finite_max(np.abs(log.state("r"))))
    rudder = rudder_input(ctx)
    if rudder is not None:
        out["max_abs_rudder_deg"] = math.degrees(finite_max(np.abs(log.series(
            f"act.{rudder}"))))
    return out


@quiet_nonfinite
def heading(ctx: Any) -> dict[str, float | bool]:
    """Heading tracking: error RMS and maximum (whole run and steady), overshoot, rudder.

    - ``heading_error_rms_deg``, ``heading_error_max_deg``: RMS and maximum
      absolute value of wrap(psi - psi_d) (true heading against the logged
      reference) over every tick of the run;
    - ``heading_error_steady_rms_deg``, ``heading_error_steady_max_deg``: the
      same over the steady subset, the ticks at least ``settle`` s after the
      latest reference change (NaN when there are none);
    - ``overshoot_deg``: the largest excursion past a new set-point after a
      step, measured in the direction of the step;
    - ``rudder_rate_rms_deg_s``: RMS of the actual rudder rate (finite differences);
    - ``rudder_rms_deg``: RMS of the actual rudder angle.
    """
    log = ctx.log
    if not log.has("ref.psi_d"):
        return {}
    t = log.time
    psi = log.state("psi")
    ref = log.series("ref.psi_d")
    e = np.asarray(wrap_to_pi(psi - ref))
    settle = ctx.option("settle", 120.0)
    change = np.flatnonzero(np.abs(np.diff(ref)) > 0) + 1
    last_change = np.zeros_like(t)
    for c in change:
        last_change[c:] = t[c]
    steady = t - last_change >= settle
    out: dict[str, float | bool] = {
        "heading_error_rms_deg": math.degrees(rms(e)),
        "heading_error_max_deg": math.degrees(finite_max(np.abs(e))),
        "heading_error_steady_rms_deg": math.degrees(rms(e[steady])),
        "heading_error_steady_max_deg": math.degrees(finite_max(np.abs(e[steady]))),
    }
    over = 0.0
    bounds = list(change) + [t.shape[0]]
    for i, c in enumerate(change):
        step = wrap_to_pi(ref[c] - ref[c - 1])
        seg = e[c:bounds[i + 1]]
        if seg.size and step != 0:
            over = max(over, float(np.max(np.sign(step) * seg)))
    out["overshoot_deg"] = math.degrees(over)
    rudder = rudder_input(ctx)
    if rudder is not None:
        d = log.series(f"act.{rudder}")
        out["rudder_rate_rms_deg_s"] = math.degrees(rms(np.diff(d) / np.diff(t)))
        out["rudder_rms_deg"] = math.degrees(rms(d))
    return out


def _units(plant: Any, kind: str) -> dict[str, str]:
    """SI unit of each state (``kind="STATES"``) or input of the plant that ran."""
    return {sig.name: sig.unit for sig in getattr(plant, kind)}


@quiet_nonfinite
def estimation(ctx: Any) -> dict[str, float | bool]:
    """RMS of estimate minus truth over the whole run for every estimated state.

    Key ``est_<name>_rms_<unit>`` with the state's unit suffix
    (:func:`workbench.sim.metrics.registry.unit_suffix`): angles in deg
    (``est_psi_rms_deg``, wrapped), angular rates in deg/s (``est_r_rms_deg_s``),
    positions in m, speeds in m/s (``_mps``).

    A state whose unit has no key suffix (a unit other than those of
    :func:`~workbench.sim.metrics.registry.unit_suffix`, or a state the plant's
    ``STATES`` do not list) is left out: every key the set reports is one the
    registry describes with its unit; the other estimated states are scored.
    """
    from plants.errors import InputError
    from workbench.sim.metrics.registry import unit_suffix

    log = ctx.log
    units = _units(ctx.plant, "STATES")
    out: dict[str, float | bool] = {}
    for name in log.state_names:
        key = f"est.{name}"
        if not log.has(key):
            continue
        unit = units.get(name, "")
        try:
            suffix, factor = unit_suffix(unit)
        except InputError:  # no key suffix: left out (docstring)
            continue
        err = log.series(key) - log.state(name)
        if unit == "rad":
            err = np.asarray(wrap_to_pi(err))
        out[f"est_{name}_rms_{suffix}"] = factor * rms(err)
    return out


def actuators(ctx: Any) -> dict[str, float | bool]:
    """Per input over the whole run: RMS of (actual - commanded), maximum actual rate.

    Keys ``<input>_tracking_rms_<unit>`` and ``<input>_max_rate_<rate unit>`` with
    the input's unit suffixes (rad shown in deg: ``delta_tracking_rms_deg``,
    ``delta_max_rate_deg_s``; rps: ``n_tracking_rms_rps``, ``n_max_rate_rps_s``);
    the rate is the finite difference over each tick (NaN with fewer than two samples).

    An input whose unit has no key suffix (as in :func:`estimation`) is left out; the
    other inputs are scored.
    """
    from plants.errors import InputError
    from workbench.sim.metrics.registry import rate_suffix, unit_suffix

    log = ctx.log
    units = _units(ctx.plant, "INPUTS")
    out: dict[str, float | bool] = {}
    t = log.time
    for name in log.input_names:
        unit = units.get(name, "")
        try:
            suffix, factor = unit_suffix(unit)
            rate = rate_suffix(unit)
        except InputError:  # no key suffix: left out (docstring)
            continue
        c, a = log.series(f"cmd.{name}"), log.series(f"act.{name}")
        out[f"{name}_tracking_rms_{suffix}"] = factor * rms(a - c)
        out[f"{name}_max_rate_{rate}"] = factor * finite_max(
            np.abs(np.diff(a) / np.diff(t)))
    return out
