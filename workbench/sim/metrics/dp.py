"""Station-keeping metrics of a dynamic-positioning run (registered as ``dp``).

All over the whole run, from the plant's low-frequency state (the wave-frequency
motion is only in the measurements) against ``[reference].position`` (m) and the
reference heading:

- ``position_error_rms_m``, ``position_error_max_m``, ``position_error_r95_m``: RMS,
  maximum and 95th percentile of the horizontal distance of the plant origin
  from the set point, m;
- ``heading_error_rms_deg``: RMS of wrap(psi - psi_d), deg;
- ``thrust_utilisation_max``: the largest |f_i| / f_max,i of any thruster over the
  run, from the actual shaft speeds (f = k n|n|) or azimuth forces, -;
- ``allocation_error_rms``: RMS of the allocation error |B f - tau_c| with each DOF
  divided by its thrust capacity (controller diagnostic ``alloc_error``), -.

Non-finite samples (the last row of a diverged run) are left out of every figure.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from plants.angles import wrap_to_pi
from workbench.sim.metrics.basic import finite_max, quiet_nonfinite, rms

__all__ = ["station_keeping"]


def _utilisation(log: Any, plant: Any) -> float:
    if not hasattr(plant, "thrusters"):
        return math.nan
    p = plant.p
    best = 0.0
    col = 0
    for i, kind in plant.thrusters:
        if kind == 1:
            n = log.series(f"act.{plant.input_names[col]}")
            lim = np.where(n >= 0, p[f"thr{i}_n_max"], -p[f"thr{i}_n_min"])
            best = max(best, float(np.nanmax((n / lim) ** 2)))
            col += 1
        else:
            F = p[f"thr{i}_F_max"]
            for _ in range(2):
                best = max(best, float(np.nanmax(np.abs(log.series(
                    f"act.{plant.input_names[col]}")) / F)))
                col += 1
    return best


@quiet_nonfinite
def station_keeping(ctx: Any) -> dict[str, float | bool]:
    """Position/heading errors, thrust utilisation and allocation error (module docstring).

    The thruster capacities are those of the plant object that ran (``ctx.plant``).
    """
    log = ctx.log
    out: dict[str, float | bool] = {}
    pos = ctx.reference.get("position")
    if pos is not None:
        d = np.hypot(log.state("x") - pos[0], log.state("y") - pos[1])
        out["position_error_rms_m"] = rms(d)
        out["position_error_max_m"] = finite_max(d)
        fin = d[np.isfinite(d)]
        out["position_error_r95_m"] = float(np.percentile(fin, 95.0)) if fin.size else math.nan
    if log.has("ref.psi_d"):
        e = np.asarray(wrap_to_pi(log.state("psi") - log.series("ref.psi_d")))
        out["heading_error_rms_deg"] = math.degrees(rms(e))
    out["thrust_utilisation_max"] = _utilisation(log, ctx.plant)
    if log.has("diag.alloc_error"):
        out["allocation_error_rms"] = rms(log.series("diag.alloc_error"))
    return out
