"""Which metrics are measured with a clock rather than computed from the physics.

A solve time, a wall time or a real-time factor depends on the machine and its
load: two runs of the same scenario and seed give the same physics (bit for bit)
but not the same timings. Determinism checks compare everything else, and
baselines leave these out unless asked for.
"""

from __future__ import annotations

__all__ = ["is_wall_clock_metric", "physics_metrics"]

_EXACT = {"wall_s", "cpu_s", "setup_s", "real_time_factor"}
_PREFIXES = ("solve_time", "step_time", "wall_", "cpu_")


def is_wall_clock_metric(key: str) -> bool:
    """True for a metric measured with a clock (``solve_time_ms``, ``wall_s`` ...).

    >>> is_wall_clock_metric("solve_time_ms"), is_wall_clock_metric("rudder_rms_deg")
    (True, False)
    """
    k = str(key).lower()
    return k in _EXACT or k.startswith(_PREFIXES) or k.endswith(("_wall_s", "_cpu_s"))


def physics_metrics(metrics: dict) -> dict:
    """``metrics`` without the wall-clock ones (:func:`is_wall_clock_metric`)."""
    return {k: v for k, v in metrics.items() if not is_wall_clock_metric(k)}
