"""Registry of the run metrics: unit, definition and sense of every metric key.

One entry per metric key that a metric set of :data:`workbench.sim.components.METRICS`
can produce. Keys built from a state or input name (``est_<state>_rms_<unit>``,
``<input>_tracking_rms_<unit>``, ``<input>_max_rate_<unit>``) are entries with a
``{state}``/``{input}`` placeholder; :func:`describe` resolves a concrete key.

Each entry has

- ``unit``: the unit of the value (``"m"``, ``"deg"``, ``"deg/s"``, ``"m/s"``,
  ``"s"``, ``"ms"``, ``"L"`` (ship lengths), ``"1"`` (a fraction or a count),
  ``"bool"``); angles are always in degrees, never radians;
- ``definition``: what is measured, over which ticks (a subset says so in the
  key, e.g. ``steady``);
- ``sense``: ``"lower"`` (smaller is better), ``"higher"`` (larger is better),
  ``"true"``/``"false"`` (the good value of a flag) or ``"none"`` (a
  descriptive figure with no better direction).

"Over every tick of the run" means the logged ticks (``log.n_valid`` rows) whose
value is finite: a diverged run's last row (NaN or inf) is left out of every RMS,
maximum and minimum, and a figure with no finite tick is NaN; a figure "at
the end" is the last logged row as it is. A share (``*_fraction``) is 0-1, never a
percentage.

``workbench metrics --json`` lists the table.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Iterable
from typing import Any

from plants.errors import InputError

__all__ = ["REGISTRY", "PER_TARGET", "describe", "unit_suffix", "rate_suffix", "metric_table",
           "sense", "higher_is_better", "check_metric_names"]

#: SI unit of a plant signal -> (key suffix, factor to the reported unit, reported unit)
_SUFFIX: dict[str, tuple[str, float, str]] = {
    "m": ("m", 1.0, "m"),
    "m/s": ("mps", 1.0, "m/s"),
    "rad": ("deg", math.degrees(1.0), "deg"),
    "rad/s": ("deg_s", math.degrees(1.0), "deg/s"),
    "rad/s^2": ("deg_s2", math.degrees(1.0), "deg/s^2"),
    "rps": ("rps", 1.0, "rps"),
    "N": ("N", 1.0, "N"),
}

#: SI unit of a plant signal -> (suffix of its rate per second, reported unit)
_RATE: dict[str, tuple[str, str]] = {
    "m": ("mps", "m/s"),
    "m/s": ("mps2", "m/s^2"),
    "rad": ("deg_s", "deg/s"),
    "rad/s": ("deg_s2", "deg/s^2"),
    "rps": ("rps_s", "rps/s"),
    "N": ("N_s", "N/s"),
}


def unit_suffix(unit: str) -> tuple[str, float]:
    """Key suffix and conversion factor of a signal's SI unit (rad becomes deg).

    Parameters
    ----------
    unit : str
        SI unit of a plant state or input (``"m"``, ``"m/s"``, ``"rad"``,
        ``"rad/s"``, ``"rad/s^2"``, ``"rps"``, ``"N"``).

    Returns
    -------
    suffix : str
        E.g. ``"deg"`` for ``"rad"``, ``"mps"`` for ``"m/s"``.
    factor : float
        Multiply the SI value by it to get the reported unit.

    Raises
    ------
    InputError
        A unit without a registered suffix.

    Examples
    --------
    >>> unit_suffix("rad")[0], round(unit_suffix("rad")[1], 4)
    ('deg', 57.2958)
    """
    try:
        suffix, factor, _ = _SUFFIX[unit]
    except KeyError:
        raise InputError(f"unit = {unit!r}: no metric key suffix; expected one of "
                         f"{', '.join(_SUFFIX)}") from None
    return suffix, factor


def rate_suffix(unit: str) -> str:
    """Key suffix of the rate per second of a signal of SI unit ``unit`` (``rad`` -> ``deg_s``)."""
    try:
        return _RATE[unit][0]
    except KeyError:
        raise InputError(f"unit = {unit!r}: no rate suffix; expected one of "
                         f"{', '.join(_RATE)}") from None


def _e(unit: str, sense: str, definition: str) -> dict[str, str]:
    return {"unit": unit, "sense": sense, "definition": definition}


_WHOLE = "over every tick of the run"
_STEADY = ("over the steady parts of the legs (along-track distance from the active "
           "leg's start >= settle_distance, before the last waypoint)")

#: metric key -> {"unit", "definition", "sense"}
REGISTRY: dict[str, dict[str, str]] = {
    # basic
    "completed": _e("bool", "true", "the run reached the scenario's duration with status "
                    "ok (a run that diverged or failed at its final row did not)"),
    "sim_time_s": _e("s", "none", "simulated time at the last logged tick"),
    "final_x_m": _e("m", "none", "true north position of the plant origin at the end"),
    "final_y_m": _e("m", "none", "true east position of the plant origin at the end"),
    "distance_m": _e("m", "none", "length of the true track over the run"),
    "max_abs_r_deg_s": _e("deg/s", "none", f"maximum |yaw rate| {_WHOLE} (the manoeuvre asks "
                          "for it: not a cost)"),
    "max_abs_rudder_deg": _e("deg", "lower", f"maximum |actual rudder angle| {_WHOLE} (the "
                             "rudder: the [actuators.rudder] input, delta by default)"),
    # heading
    "heading_error_rms_deg": _e("deg", "lower",
                                f"RMS of wrap(psi - psi_d), true heading, {_WHOLE}"),
    "heading_error_max_deg": _e("deg", "lower",
                                f"maximum |wrap(psi - psi_d)|, true heading, {_WHOLE}"),
    "heading_error_steady_rms_deg": _e(
        "deg", "lower", "RMS of wrap(psi - psi_d) over the ticks at least [metrics] settle s "
        "after the latest reference change (the run's start counts as one)"),
    "heading_error_steady_max_deg": _e(
        "deg", "lower", "maximum |wrap(psi - psi_d)| over the ticks at least [metrics] settle "
        "s after the latest reference change (the run's start counts as one)"),
    "overshoot_deg": _e("deg", "lower", "largest excursion past a new heading set-point, in "
                        "the direction of the step, over all steps"),
    "rudder_rate_rms_deg_s": _e("deg/s", "lower",
                                f"RMS of the actual rudder rate (finite differences) {_WHOLE}"),
    "rudder_rms_deg": _e("deg", "lower", f"RMS of the actual rudder angle {_WHOLE}"),
    # roll (plants with a roll state phi)
    "roll_max_deg": _e("deg", "lower", f"maximum |roll angle phi| (true state) {_WHOLE}"),
    "roll_rms_deg": _e("deg", "lower", f"RMS of the roll angle phi (true state) {_WHOLE}"),
    "roll_margin_deg": _e("deg", "higher", "[metrics] roll_limit minus roll_max_deg (positive: "
                          "the heel stayed inside the stated limit)"),
    # estimation and actuators (templated)
    "est_{state}_rms_{unit}": _e("{unit}", "lower", "RMS of estimate minus truth of the state "
                                 f"(angles wrapped) {_WHOLE}; a state whose unit has no key "
                                 "suffix is left out"),
    "{input}_tracking_rms_{unit}": _e("{unit}", "lower",
                                      f"RMS of actual minus commanded input {_WHOLE}; an "
                                      "input whose unit has no key suffix is left out"),
    "{input}_max_rate_{rate}": _e("{rate}", "none",
                                  f"maximum |rate| of the actual input {_WHOLE}; an input "
                                  "whose unit has no key suffix is left out"),
    # path following
    "path_deviation_rms_m": _e(
        "m", "lower", "RMS distance of the true position to the nearest point of the waypoint "
        "polyline as given (corners not rounded), every tick from the start until the last "
        "waypoint is reached"),
    "path_deviation_max_m": _e("m", "lower", "maximum of the same distance on the same ticks"),
    "path_deviation_rms_L": _e("L", "lower", "path_deviation_rms_m over the ship length"),
    "cross_track_rms_m": _e("m", "lower", "RMS distance of the true position to the path the "
                            "follower flies (legs, its fillet arcs as logged, the last leg "
                            f"extended) {_WHOLE}"),
    "cross_track_max_m": _e("m", "lower", "maximum distance of the true position to the path "
                            f"the follower flies {_WHOLE}"),
    "cross_track_rms_L": _e("L", "lower", "cross_track_rms_m over the ship length"),
    "cross_track_steady_rms_m": _e("m", "lower", f"RMS of the cross-track error {_STEADY}"),
    "cross_track_steady_max_m": _e("m", "lower", f"maximum |cross-track error| {_STEADY}"),
    "cross_track_steady_rms_L": _e("L", "lower",
                                   "cross_track_steady_rms_m over the ship length"),
    "steady_fraction": _e("1", "none", "share of the run's ticks in the steady parts of the "
                          "legs"),
    "legs_completed": _e("1", "higher", "legs switched past (the last counts once the final "
                         "waypoint is reached)"),
    "path_finished": _e("bool", "true", "the path follower reached the final waypoint"),
    "sog_rms_error_mps": _e("m/s", "lower", "RMS of the observer's SOG minus hypot(u, v) "
                            f"{_WHOLE}"),
    "cog_rms_error_deg": _e("deg", "lower", "RMS of the observer's COG minus psi + atan2(v, u) "
                            f"{_WHOLE}"),
    "sog_rms_error_after_warmup_mps": _e("m/s", "lower", "the same SOG error on the ticks after "
                                         "[metrics] estimation_warmup s"),
    "cog_rms_error_after_warmup_deg": _e("deg", "lower", "the same COG error on the ticks after "
                                         "[metrics] estimation_warmup s"),
    "rudder_saturated_fraction": _e("1", "lower", "share of the run's ticks with the actual "
                                    "rudder at its limit (within 1e-6 rad)"),
    # berthing
    "final_position_error_m": _e("m", "lower", "midship to berth point at the end of the run"),
    "final_heading_error_deg": _e("deg", "lower", "|wrap(psi - psi_berth)| at the end"),
    "final_speed_mps": _e("m/s", "lower", "hypot(u, v) at the end"),
    "time_to_berth_s": _e("s", "lower", "first time from which position, heading and speed "
                          "stay within the berthing tolerances to the end (NaN if never)"),
    "min_quay_clearance_m": _e("m", "higher", f"smallest hull-outline clearance from the quay "
                               f"{_WHOLE}"),
    "contact": _e("bool", "false", "clearance <= 0 at any tick"),
    "solve_time_ms": _e("ms", "lower", "controller solve time: median, p95 and max over the "
                        "controller samples (machine-dependent)"),
    "solver_failures": _e("1", "lower", "failed or late solves over the run"),
    "fallback_shifted": _e("1", "lower", "samples that applied the shifted previous plan"),
    "fallback_stop": _e("1", "lower", "samples that applied the stop command"),
    "inexact_solves_accepted": _e("1", "lower", "solves stopped at the iteration cap whose "
                                  "iterate was feasible and was applied, over the run"),
    "solver_failures_by_reason": _e("1", "lower", "failed solves over the run by reason "
                                    "(iteration_cap, wall_time_cap, deadline, infeasible, "
                                    "keep_out_violated, qp_failed, evaluation_error, other)"),
    # heading in waves
    "heading_error_lf_rms_deg": _e("deg", "lower", "RMS of wrap(psi - psi_d) with psi the "
                                   f"plant's low-frequency (manoeuvring) heading, {_WHOLE}"),
    "heading_error_lf_steady_rms_deg": _e(
        "deg", "lower", "RMS of wrap(psi - psi_d), psi the LF heading, over the ticks at least "
        "[metrics] settle s after the latest reference change (the run's start counts as one)"),
    "rudder_rate_steady_rms_deg_s": _e(
        "deg/s", "lower", "RMS of the actual rudder rate over the ticks at least [metrics] "
        "settle s after the latest reference change (the run's start counts as one)"),
    "heading_wf_rms_deg": _e("deg", "none", "RMS of the wave-frequency heading the sea adds "
                             f"to the compass reading, {_WHOLE}"),
    # dynamic positioning
    "position_error_rms_m": _e("m", "lower", "RMS horizontal distance of the low-frequency "
                               f"position from the set point, {_WHOLE}"),
    "position_error_max_m": _e("m", "lower", "maximum horizontal distance of the low-frequency "
                               f"position from the set point, {_WHOLE}"),
    "position_error_r95_m": _e("m", "lower", "95th percentile of the horizontal distance of the "
                               f"low-frequency position from the set point, {_WHOLE}"),
    "thrust_utilisation_max": _e("1", "lower", "largest |f_i| / f_max,i of any thruster, from "
                                 f"the actual shaft speeds, {_WHOLE}"),
    "allocation_error_rms": _e("1", "lower", "RMS of |B f - tau_c| with each degree of freedom "
                               "divided by its thrust capacity, over the allocation samples"),
    # encounters with traffic (colav set; "<key>.<target>" is the figure for one target)
    "min_distance_m": _e("m", "higher", "smallest distance between the own ship's and a "
                         f"target's reference points (true tracks) {_WHOLE}"),
    "min_distance_L": _e("L", "higher", "min_distance_m over the own ship length"),
    "min_outline_distance_m": _e("m", "higher", "smallest distance between the own and a "
                                 "target's hull outlines as polygons (0 when they touch) "
                                 f"{_WHOLE}"),
    "collision": _e("bool", "false", "the own and a target's hull outlines intersect at some "
                    "tick"),
    "time_in_domain_s": _e("s", "lower", "time the own ship's reference point is inside a "
                           "target's ship domain (Fujii & Tanaka 1971 ellipse unless "
                           "[metrics] colav_domain names another)"),
    "first_manoeuvre_time_s": _e("s", "none", "first time in an encounter (from the first "
                                 "tick with collision risk) the own course or speed leaves "
                                 "its value at the start by the manoeuvre thresholds"),
    "tcpa_at_manoeuvre_s": _e("s", "higher", "true TCPA to the target at the first "
                              "manoeuvre (overall: of the earliest manoeuvre)"),
    "max_course_change_deg": _e("deg", "none", "largest |own course - course at the start "
                                "of the encounter| up to the closest approach"),
    "route_deviation_max_m": _e("m", "lower", "largest distance of the own track from the "
                                "planned route polyline, until arrival"),
    "time_lost_s": _e("s", "lower", "arrival time at the last waypoint minus that of the same "
                      "scenario and seed without traffic"),
    "colreg_rule8": _e("bool", "true", "COLREG Rule 8: a give-way manoeuvre readily apparent "
                       "(>= 30 deg or -50 % speed) and passing at >= 0.5 NM"),
    "colreg_rule13": _e("bool", "true", "COLREG Rule 13: an overtaking own ship keeps out of "
                        "the target's domain and passes at >= 0.5 NM"),
    "colreg_rule14": _e("bool", "true", "COLREG Rule 14: head-on, the own ship alters to "
                        "starboard and passes port to port"),
    "colreg_rule15": _e("bool", "true", "COLREG Rule 15: crossing give-way, the own ship does "
                        "not cross ahead of the target and does not alter to port"),
    "colreg_rule16": _e("bool", "true", "COLREG Rule 16: give-way action early (TCPA >= "
                        "300 s at its start) and substantial (as Rule 8)"),
    "colreg_rule17": _e("bool", "true", "COLREG Rule 17: stand-on, course and speed kept "
                        "until TCPA <= 120 s; no alteration to port for a crossing ship on "
                        "the port side"),
    "colreg_compliant": _e("bool", "true", "every applicable COLREG rule of every encounter "
                           "kept"),
    # fault counts
    "controller_held_samples": _e("1", "lower", "controller samples at which the estimate was "
                                  "not finite and the last command was held"),
    "meas_rejected_nonfinite": _e("1", "lower", "measurements the observer rejected as "
                                  "non-finite"),
    "meas_gated": _e("1", "lower", "measurements the observer's chi-square innovation gate "
                     "dropped as outliers"),
}

#: keys that the colav set also reports per target as ``<key>.<target name>``
PER_TARGET = frozenset({
    "min_distance_m", "min_distance_L", "min_outline_distance_m", "collision",
    "time_in_domain_s", "first_manoeuvre_time_s", "tcpa_at_manoeuvre_s",
    "max_course_change_deg", "colreg_rule8", "colreg_rule13", "colreg_rule14",
    "colreg_rule15", "colreg_rule16", "colreg_rule17"})

_UNITS_OF_SUFFIX = {s: u for s, _, u in _SUFFIX.values()}
_UNITS_OF_RATE = {s: u for s, u in _RATE.values()}


def _patterns() -> list[tuple[re.Pattern[str], str]]:
    units = "|".join(sorted(_UNITS_OF_SUFFIX, key=len, reverse=True))
    rates = "|".join(sorted(_UNITS_OF_RATE, key=len, reverse=True))
    return [
        (re.compile(rf"^est_(?P<state>\w+?)_rms_(?P<unit>{units})$"), "est_{state}_rms_{unit}"),
        (re.compile(rf"^(?P<input>\w+?)_tracking_rms_(?P<unit>{units})$"),
         "{input}_tracking_rms_{unit}"),
        (re.compile(rf"^(?P<input>\w+?)_max_rate_(?P<rate>{rates})$"), "{input}_max_rate_{rate}"),
    ]


def describe(key: str) -> dict[str, str]:
    """Unit, definition and sense of a concrete metric key.

    Parameters
    ----------
    key : str
        A metric key, e.g. ``"cross_track_steady_rms_m"`` or ``"est_x_rms_m"``.

    Returns
    -------
    dict
        ``{"key", "unit", "definition", "sense"}`` (templated entries filled in).

    Raises
    ------
    InputError
        The key is not registered.

    Examples
    --------
    >>> describe("delta_tracking_rms_deg")["unit"]
    'deg'
    """
    if key in REGISTRY and "{" not in key:
        return {"key": key, **REGISTRY[key]}
    head, _, target = key.partition(".")
    if target and head in PER_TARGET:
        info = dict(REGISTRY[head])
        info["definition"] = f"{info['definition']} (target {target})"
        return {"key": key, **info}
    for pat, template in _patterns():
        m = pat.match(key)
        if m is None:
            continue
        info = dict(REGISTRY[template])
        g = m.groupdict()
        if "unit" in g:
            info["unit"] = _UNITS_OF_SUFFIX[g["unit"]]
        if "rate" in g:
            info["unit"] = _UNITS_OF_RATE[g["rate"]]
        name = g.get("state") or g.get("input")
        info["definition"] = f"{info['definition']} ({name})"
        return {"key": key, **info}
    raise InputError(f"metric {key!r} is not in the metric registry "
                     "(workbench.sim.metrics.registry.REGISTRY)")


def metric_table() -> list[dict[str, Any]]:
    """Every registry entry as ``{"key", "unit", "definition", "sense"}``, by key."""
    return [{"key": k, **v} for k, v in sorted(REGISTRY.items())]


def _entry(metric: str, head: str) -> dict[str, str] | None:
    """:func:`describe` of ``metric``, else of its ``head`` (``solve_time_ms`` of
    ``solve_time_ms.p95``); None when neither is registered."""
    for key in (metric, head):
        try:
            return describe(key)
        except InputError:
            continue
    return None


#: registry sense -> the campaign analysis's direction ("lower": a larger value is
#: worse; "higher": a smaller value is worse; a flag that should be True counts as
#: "higher", one that should be False as "lower"); "none" has no worst run
_DIRECTION = {"lower": "lower", "higher": "higher", "true": "higher", "false": "lower"}


def sense(metric: str) -> str | None:
    """Which direction is better for ``metric``: ``"lower"``, ``"higher"`` or None.

    A nested metric (``solve_time_ms.p95``) is looked up under its head; a key
    that is not registered, or whose sense is ``"none"``, has no direction (and
    campaign analysis names no worst run for it).

    Examples
    --------
    >>> sense("heading_error_rms_deg"), sense("contact"), sense("final_x_m")
    ('lower', 'lower', None)
    >>> sense("est_u_rms_mps")
    'lower'
    """
    entry = _entry(metric, metric.split(".", 1)[0])
    return None if entry is None else _DIRECTION.get(entry["sense"])


def higher_is_better(metrics: list[str] | tuple[str, ...]) -> list[str]:
    """The metrics among ``metrics`` whose declared sense is ``higher``."""
    return [m for m in metrics if sense(m) == "higher"]


def check_metric_names(names: Iterable[str], option: str) -> list[str]:
    """Each name a registered metric key (a nested ``head.sub`` by its head).

    Raises
    ------
    InputError
        Naming the option, the unknown metric and the closest registered keys.
    """
    out = []
    for name in names:
        if _entry(name, str(name).split(".", 1)[0]) is None:
            close = difflib.get_close_matches(str(name), [k for k in REGISTRY if "{" not in k],
                                              n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise InputError(f"{option} {name!r}: not a metric (workbench metrics lists "
                             f"them){hint}")
        out.append(name)
    return out
