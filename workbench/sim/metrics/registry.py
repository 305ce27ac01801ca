"""One place that declares, per metric, which direction is better (its *sense*).

``lower``: a larger value is worse (errors, overshoots, effort, times);
``higher``: a smaller value is worse (clearances, fractions achieved). For a
boolean, ``higher`` means ``True`` is good (``completed``) and ``lower`` that
``True`` is bad (``contact``). A metric without a declared sense (final
position, distance sailed, simulated time) has no "worst" run: campaign
analysis reports its spread only.

Names are matched exactly first, then by the ``fnmatch`` patterns in
:data:`PATTERNS` (in order); a nested metric ``solve_time_ms.p95`` is looked up
under its full dotted name, then its head ``solve_time_ms``.
"""

from __future__ import annotations

from fnmatch import fnmatchcase

__all__ = ["SENSE", "PATTERNS", "sense", "higher_is_better"]

#: metric -> "lower" | "higher"
SENSE: dict[str, str] = {
    # basic
    "completed": "higher",
    "max_abs_r_deg_s": "lower",
    "max_abs_rudder_deg": "lower",
    # heading
    "heading_error_rms_deg": "lower",
    "heading_error_max_deg": "lower",
    "overshoot_deg": "lower",
    "rudder_rate_rms_deg_s": "lower",
    "rudder_rms_deg": "lower",
    # estimation
    "est_psi_rms_deg": "lower",
    "est_r_rms_deg_s": "lower",
    # path following
    "cross_track_rms_m": "lower",
    "cross_track_max_m": "lower",
    "cross_track_rms_L": "lower",
    "steady_fraction": "higher",
    "legs_completed": "higher",
    "path_finished": "higher",
    "sog_rms_error_mps": "lower",
    "cog_rms_error_deg": "lower",
    # berthing
    "final_position_error_m": "lower",
    "final_heading_error_deg": "lower",
    "final_speed_mps": "lower",
    "time_to_berth_s": "lower",
    "min_quay_clearance_m": "higher",
    "contact": "lower",
    "solve_time_ms": "lower",
    "solver_failures": "lower",
}

#: (fnmatch pattern, sense) for metric families named by a plant input or state
PATTERNS: tuple[tuple[str, str], ...] = (
    ("est_*_rms", "lower"),
    ("*_tracking_rms", "lower"),
    ("*_max_rate", "lower"),
)


def sense(metric: str) -> str | None:
    """The declared sense of a metric (``lower`` / ``higher``), or None.

    Examples
    --------
    >>> sense("heading_error_rms_deg"), sense("min_quay_clearance_m"), sense("final_x_m")
    ('lower', 'higher', None)
    >>> sense("solve_time_ms.p95"), sense("est_u_rms")
    ('lower', 'lower')
    """
    for name in (metric, metric.split(".", 1)[0]):
        if name in SENSE:
            return SENSE[name]
        for pat, s in PATTERNS:
            if fnmatchcase(name, pat):
                return s
    return None


def higher_is_better(metrics: list[str] | tuple[str, ...]) -> list[str]:
    """The numeric metrics among ``metrics`` whose declared sense is ``higher``."""
    return [m for m in metrics if sense(m) == "higher"]
