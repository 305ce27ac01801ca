"""A ship's actuator dynamics from its parameter file, each figure with its source.

The rudder limit and rate are the parameters ``delta_max`` (rad) and ``delta_rate``
(rad/s), sourced by their ``[assumptions]`` entry (or the set's citation). The rest
lives in the file's optional ``[actuators]`` table, one number per key, each with a
source string in ``[actuators.provenance]``::

    [actuators]
    thruster_lag_s = 1.0

    [actuators.provenance]
    thruster_lag_s = "first-order shaft-speed lag T_n = 1 s of the source's model"

Keys (SI): ``steering_dead_time_s``, ``propeller_dead_time_s``,
``propeller_rate_rps_s`` (rps/s), ``propeller_lag_s``, ``thruster_dead_time_s``,
``thruster_rate`` (input units per s), ``thruster_lag_s``. A key that is absent is a
figure the ship's data do not give; checks that need it fail with that reason.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from plants.errors import ParameterError
from plants.parameters import read_toml

__all__ = ["ACTUATOR_KEYS", "ship_actuator_data", "missing_reason"]

#: keys of an ``[actuators]`` table and their units
ACTUATOR_KEYS: dict[str, str] = {
    "steering_dead_time_s": "s",
    "propeller_dead_time_s": "s",
    "propeller_rate_rps_s": "rps/s",
    "propeller_lag_s": "s",
    "thruster_dead_time_s": "s",
    "thruster_rate": "input unit/s",
    "thruster_lag_s": "s",
}


def ship_actuator_data(plant: Any) -> dict[str, dict[str, Any]]:
    """The actuator figures a ship's data give, with their sources.

    Parameters
    ----------
    plant : Plant

    Returns
    -------
    dict
        ``name -> {"value", "unit", "source"}``: ``rudder_limit_rad`` and
        ``rudder_rate_rad_s`` (when the set has a rudder) and every key of the file's
        ``[actuators]`` table.

    Raises
    ------
    ParameterError
        An unknown key, a value that is not a finite number >= 0, or a key without
        a source in ``[actuators.provenance]``.
    """
    params = plant.params
    out: dict[str, dict[str, Any]] = {}
    for key, name, unit in (("delta_max", "rudder_limit_rad", "rad"),
                            ("delta_rate", "rudder_rate_rad_s", "rad/s")):
        if key in params.values:
            src = params.assumptions.get(key) or params.citation
            out[name] = {"value": float(params.values[key]), "unit": unit, "source": src}
    path = Path(params.source_file) if params.source_file else None
    if path is None or not path.is_file():
        return out
    doc = read_toml(path, "a TOML parameter file")
    table = doc.get("actuators", {})
    if not isinstance(table, dict):
        raise ParameterError(f"{path}: [actuators] must be a table")
    prov = table.get("provenance", {})
    for key, raw in table.items():
        if key == "provenance":
            continue
        if key not in ACTUATOR_KEYS:
            raise ParameterError(f"{path}: actuators.{key} is unknown; known: "
                                 f"{', '.join(ACTUATOR_KEYS)}")
        if isinstance(raw, bool) or not isinstance(raw, (int, float)) or not (
                math.isfinite(raw) and raw >= 0):
            raise ParameterError(f"{path}: actuators.{key} = {raw!r}: expected a finite number "
                                 f">= 0 ({ACTUATOR_KEYS[key]})")
        if not str(prov.get(key, "")).strip():
            raise ParameterError(f"{path}: actuators.{key} has no source in "
                                 "[actuators.provenance]")
        out[key] = {"value": float(raw), "unit": ACTUATOR_KEYS[key], "source": str(prov[key])}
    return out


def missing_reason(plant: Any, *keys: str) -> str:
    """The fail reason of a check whose figures ``keys`` the ship's data do not give."""
    src = Path(plant.params.source_file).name if plant.params.source_file else "in memory"
    return (f"the ship's data ({src}) give no {' or '.join(keys)}: the check needs the "
            "ship's own figure, with its source, and does not pick one")
