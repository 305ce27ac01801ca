"""Heading keeping in waves (registered as ``wave-heading``).

The plant state is the low-frequency (LF, manoeuvring) motion; the wave-frequency
(WF) motion exists only in the measurements (``env.wave_*`` series of the log).

- ``heading_error_lf_rms_deg``: RMS over the whole run of wrap(psi - psi_d) with psi
  the plant's LF heading, deg;
- ``heading_wf_rms_deg``: RMS of the WF heading added to the compass, deg (the
  disturbance the wave filter is to remove);
- ``rudder_rate_rms_deg_s``: RMS of the actual rudder rate over the whole run,
  deg/s (the same definition as the ``heading`` set);
- ``rudder_rate_steady_rms_deg_s``, ``heading_error_lf_steady_rms_deg``: the same
  two over the steady ticks, at least ``[metrics] settle`` s (default 120) after
  the latest heading-reference change, the run's start counting as one (what the
  wave filter does while holding a course, without the step manoeuvres that
  dominate the whole-run figures); left out when no tick is steady.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from plants.angles import wrap_to_pi
from workbench.sim.metrics.basic import quiet_nonfinite, rms, rudder_input

__all__ = ["wave_heading"]


@quiet_nonfinite
def wave_heading(ctx: Any) -> dict[str, float | bool]:
    """LF heading error, WF heading and rudder-rate RMS of a run (see the module docstring)."""
    log = ctx.log
    out: dict[str, float | bool] = {}
    t = log.time
    if log.has("ref.psi_d"):
        e = np.asarray(wrap_to_pi(log.state("psi") - log.series("ref.psi_d")))
        out["heading_error_lf_rms_deg"] = math.degrees(rms(e))
    if log.has("env.wave_psi"):
        out["heading_wf_rms_deg"] = math.degrees(rms(log.series("env.wave_psi")))
    steady = None
    if log.has("ref.psi_d"):
        ref = log.series("ref.psi_d")
        settle = ctx.option("settle", 120.0)
        last_change = np.zeros_like(t)
        for c in np.flatnonzero(np.abs(np.diff(ref)) > 0) + 1:
            last_change[c:] = t[c]
        steady = t - last_change >= settle
        if steady.any():
            out["heading_error_lf_steady_rms_deg"] = math.degrees(rms(e[steady]))
    rudder = rudder_input(ctx)
    if rudder is not None and t.size > 1:
        d = log.series(f"act.{rudder}")
        rate = np.diff(d) / np.diff(t)
        out["rudder_rate_rms_deg_s"] = math.degrees(rms(rate))
        if steady is not None and steady[1:].any():
            out["rudder_rate_steady_rms_deg_s"] = math.degrees(rms(rate[steady[1:]]))
    return out
