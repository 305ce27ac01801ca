"""Ship registry: names to parameter files to plant classes.

Every ``plants/data/*.toml`` file is one ship. Its ``[ship].model`` key selects
the plant class from :data:`MODELS` (imported lazily, so listing ships is cheap).
A path to a TOML file works wherever a ship name does.
"""

from __future__ import annotations

import importlib
from functools import lru_cache
from pathlib import Path
from typing import Any

from plants.core import Plant
from plants.errors import ParameterError, UnknownShipError
from plants.parameters import load_parameter_file, read_ship_file

__all__ = [
    "MODELS", "DATA_DIR", "available_ships", "import_target", "load_ship", "plant_class",
    "ship_file",
]

DATA_DIR = Path(__file__).resolve().parent / "data"

#: Plant-class key -> "module:ClassName".
MODELS: dict[str, str] = {
    "nomoto1": "plants.nomoto:Nomoto1",
    "nomoto2": "plants.nomoto:Nomoto2",
    "norrbin": "plants.nomoto:Norrbin",
    "fossen3dof": "plants.fossen:Fossen3DOF",
    "fossen3dof-rudder": "plants.fossen:Fossen3DOFRudder",
    "mmg-standard": "plants.mmg_standard:StandardMMG",
    "mmg-lowspeed": "plants.mmg_lowspeed:LowSpeedMMG",
    "abkowitz": "plants.abkowitz:Abkowitz",
    "container4dof": "plants.container:Container4DOF",
}


def plant_class(model: str) -> type[Plant]:
    """The plant class registered under ``model``."""
    try:
        target = MODELS[model]
    except KeyError:
        raise ParameterError(
            f"plant model {model!r} is unknown; known models: {', '.join(sorted(MODELS))}"
        ) from None
    return import_target(target)


def import_target(target: str) -> Any:
    """The object a lazy ``"package.module:Name"`` registry entry names (imported now).

    Parameters
    ----------
    target : str
        ``"module:Name"``, as in :data:`MODELS` and the registries of
        :mod:`workbench.sim.components`.

    Returns
    -------
    object
        The attribute ``Name`` of the imported module.

    >>> import math
    >>> round(import_target("plants.angles:wrap_to_pi")(1.5 * math.pi), 6)  # -pi/2
    -1.570796
    """
    module, name = target.split(":")
    return getattr(importlib.import_module(module), name)


@lru_cache(maxsize=1)
def _index() -> dict[str, Path]:
    ships: dict[str, Path] = {}
    for path in sorted(DATA_DIR.glob("*.toml")):
        name = read_ship_file(path)["ship"]["name"]
        if name in ships:
            raise ParameterError(f"{path}: ship name {name!r} already defined in {ships[name]}")
        ships[name] = path
    return ships


def available_ships() -> list[str]:
    """Names of the built-in ships, sorted."""
    return sorted(_index())


def ship_file(name_or_path: str | Path) -> Path:
    """The parameter file of a ship name, or the path itself if it is a file."""
    p = Path(name_or_path)
    if p.suffix == ".toml" and p.is_file():
        return p
    try:
        return _index()[str(name_or_path)]
    except KeyError:
        raise UnknownShipError(
            f"ship {str(name_or_path)!r} is unknown; available ships: "
            f"{', '.join(available_ships())}"
        ) from None


def load_ship(name_or_path: str | Path) -> Plant:
    """Build the plant of a ship name or parameter file, parameters validated.

    Parameters
    ----------
    name_or_path : str or Path
        A name from :func:`available_ships` or a path to a ship TOML file.

    Returns
    -------
    Plant

    Raises
    ------
    UnknownShipError
        The name is neither a built-in ship nor a file; the message lists the ships.
    ParameterError
        The file is malformed or a value is missing, non-numeric or unphysical.
    """
    path = ship_file(name_or_path)
    doc = read_ship_file(path)
    cls = plant_class(doc["ship"]["model"])
    params = load_parameter_file(path, cls.PARAMETERS)
    return cls(params)
