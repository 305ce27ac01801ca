"""Roll (heel) of a run (registered as ``roll``), for plants with a roll state ``phi``.

- ``roll_max_deg``: maximum |phi| over every tick of the run, deg;
- ``roll_rms_deg``: RMS of phi over every tick of the run, deg;
- ``roll_margin_deg``: ``[metrics] roll_limit`` (deg) minus ``roll_max_deg``,
  only when the scenario states that limit (positive: the heel stayed inside it).

The roll angle is the true state of the plant that ran (``ctx.log``), never an
estimate or a sensor reading. A plant without ``phi`` gives no roll keys.
Non-finite samples (the last row of a diverged run) are left out.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from workbench.sim.metrics.basic import finite_max, rms

__all__ = ["roll"]


def roll(ctx: Any) -> dict[str, float | bool]:
    """Maximum and RMS roll angle, and the margin to a stated roll limit (module docstring)."""
    log = ctx.log
    if "phi" not in log.state_names:
        return {}
    phi = np.asarray(log.state("phi"), dtype=float)
    out: dict[str, float | bool] = {
        "roll_max_deg": math.degrees(finite_max(np.abs(phi))),
        "roll_rms_deg": math.degrees(rms(phi)),
    }
    if "roll_limit" in ctx.options:
        out["roll_margin_deg"] = ctx.option("roll_limit", math.nan) - out["roll_max_deg"]
    return out
