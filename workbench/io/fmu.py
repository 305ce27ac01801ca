"""Export a ship plant as an FMI 2.0 co-simulation FMU (PythonFMU).

The FMU holds the slave script (:mod:`workbench.io.fmu_slave`, class renamed
after the ship so that several ships can be loaded side by side), the ship's
parameter file and ``ship.json`` (ship name, service speed, step). Like every
PythonFMU, it runs in a host with Python 3 and the imported packages installed
(here ``ship-workbench`` with numpy and casadi, and the PythonFMU runtime, which
is packed); Python hosts (FMPy, libcosimpy) reuse their interpreter.
"""

from __future__ import annotations

import json
import re
import shutil
import tempfile
from pathlib import Path
from typing import Any

from plants.errors import InputError
from plants.registry import load_ship, ship_file

__all__ = ["export_fmu", "model_identifier"]

_SLAVE = Path(__file__).with_name("fmu_slave.py")


def model_identifier(ship: str) -> str:
    """FMU model identifier of a ship: ``Ship_`` + the name with non-alphanumerics as ``_``."""
    return "Ship_" + re.sub(r"[^A-Za-z0-9]", "_", Path(ship).stem)


def export_arguments(ship: str, out: str | Path, max_step: float | None,
                     stop_time: float) -> tuple[Path, Any, float, float]:
    """The checked arguments of an FMU export (:func:`export_fmu`,
    :func:`workbench.io.fmu_native.export_native_fmu`).

    Returns
    -------
    (Path, Plant, float, float)
        The ``.fmu`` path, the plant of ``ship``, the step (s; default
        :func:`workbench.dynamics.integrate.auto_step`) and the stop time (s).

    Raises
    ------
    InputError
        An output name not ending in ``.fmu``, an unknown ship, a bad step or stop time.
    """
    from workbench.dynamics.integrate import auto_step, check_positive

    out = Path(out)
    if out.suffix != ".fmu":
        raise InputError(f"out = {str(out)!r}: expected a file name ending in .fmu")
    plant = load_ship(ship)
    h = auto_step(plant)[0] if max_step is None else check_positive("max_step", max_step, "s")
    stop_time = check_positive("stop_time", stop_time, "s")
    return out, plant, h, stop_time


def export_fmu(ship: str, out: str | Path, max_step: float | None = None,
               stop_time: float = 100.0) -> Path:
    """Build ``out`` (.fmu), a co-simulation FMU of ``ship``.

    Parameters
    ----------
    ship : str
        Ship name or ship TOML file.
    out : str or Path
        FMU file to write (must end in ``.fmu``).
    max_step : float, optional
        Default of the ``max_step`` parameter and the default experiment's step,
        s (default :func:`workbench.dynamics.integrate.auto_step`).
    stop_time : float
        Stop time of the default experiment, s.

    Returns
    -------
    Path
        The FMU written.

    Raises
    ------
    InputError
        Unknown ship, bad step, or an output name not ending in ``.fmu``.
    """
    from pythonfmu.builder import FmuBuilder

    out, plant, h, stop_time = export_arguments(ship, out, max_step, stop_time)
    src = ship_file(ship)
    ident = model_identifier(ship)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="workbench_fmu_") as tmp:
        d = Path(tmp)
        script = d / f"{ident.lower()}.py"
        text = _SLAVE.read_text(encoding="utf-8").replace("class WorkbenchShip(",
                                                          f"class {ident}(")
        script.write_text(text, encoding="utf-8")
        shutil.copy2(src, d / src.name)
        meta = {"ship": plant.name, "ship_file": src.name, "speed": plant.service_speed,
                "max_step": h, "stop_time": stop_time}
        (d / "ship.json").write_text(json.dumps(meta, indent=1), encoding="utf-8")
        FmuBuilder.build_FMU(script, dest=out, project_files=[d / src.name, d / "ship.json"],
                             needsExecutionTool="true",
                             canHandleVariableCommunicationStepSize="true")
    return out
