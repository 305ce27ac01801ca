"""Writing a closed-loop run to disk (the format is described in :mod:`workbench.sim.results`).

Kept apart from the loading side so that the engine, which saves, and the
results module, which builds run objects back, do not import each other.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from workbench.jsonio import to_jsonable

__all__ = ["save_result", "machine_info", "plant_record"]

#: distributions whose versions a result records (the solvers come with casadi)
VERSIONED = ("numpy", "scipy", "casadi", "control", "cma", "threadpoolctl")


def ipopt_version() -> str | None:
    """Version of the IPOPT library casadi ships (``GetIpoptVersion``), None if not loadable."""
    import ctypes
    import importlib.util

    spec = importlib.util.find_spec("casadi")
    if spec is None or spec.origin is None:
        return None
    try:
        lib = ctypes.CDLL(str(Path(spec.origin).parent / "libipopt.so"))
        v = [ctypes.c_int() for _ in range(3)]
        lib.GetIpoptVersion(*(ctypes.byref(x) for x in v))
    except (OSError, AttributeError):
        return None
    return ".".join(str(x.value) for x in v)


def machine_info() -> dict[str, Any]:
    """Python, library versions (casadi carries IPOPT and HPIPM) and the CPU of this machine.

    Returns
    -------
    dict
        ``python``, ``platform``, ``cpu`` (the model name from ``/proc/cpuinfo`` when
        readable, else :func:`platform.processor`), ``versions`` (distribution ->
        version or None; ``ipopt``: the IPOPT library inside casadi, :func:`ipopt_version`).
    """
    import platform
    from importlib import metadata

    versions: dict[str, str | None] = {}
    for pkg in VERSIONED:
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    versions["ipopt"] = ipopt_version()
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"python": platform.python_version(), "platform": platform.platform(),
            "cpu": cpu, "versions": versions}


def plant_record(plant: Any) -> dict[str, Any] | None:
    """What the figures and checks of a stored run read of the plant that ran.

    ``result.json``'s ``plant``: ``name``, ``model`` (the class's ``MODEL``),
    ``length`` and ``beam`` (m), ``outline`` (:meth:`plants.core.Plant.outline`, body
    coordinates, m, shape (n, 2)), ``state_names`` and ``inputs`` (each ``name``,
    ``unit``, ``description`` and the limits of :meth:`plants.core.Plant.input_bounds`
    as ``lower``, ``upper``, SI, ``null`` when unbounded), taken from the plant object
    itself, so that a run of a user's plant reads back its own geometry and limits.

    Parameters
    ----------
    plant : Plant, StoredPlant or None
        The run's ``plant`` (a run read back carries a
        :class:`workbench.sim.results.StoredPlant`, which gives the same record).

    Returns
    -------
    dict or None
        None without a plant.
    """
    if plant is None:
        return None
    lo, hi = plant.input_bounds()
    return {"name": str(plant.name), "model": str(plant.MODEL),
            "length": float(plant.length), "beam": float(plant.beam),
            "outline": np.asarray(plant.outline(), dtype=float),
            "state_names": [str(s) for s in plant.state_names],
            "inputs": [{"name": s.name, "unit": s.unit, "description": s.description,
                        "lower": float(lo[i]), "upper": float(hi[i])}
                       for i, s in enumerate(plant.INPUTS)]}


def save_result(result: Any, out_dir: str | Path, scenario: Any) -> list[str]:
    """Write ``log.npz``, ``result.json``, ``scenario.json`` (and ``scenario.toml``).

    ``result.json`` is the run's summary plus ``machine`` and, when the run has a plant,
    ``plant`` (:func:`plant_record` of the plant object that ran).

    Parameters
    ----------
    result : RunResult
    out_dir : str or Path
        Created if missing.
    scenario : Scenario

    Returns
    -------
    list of str
        The files written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    log = result.log
    m = log.n_valid
    arrays: dict[str, Any] = {
        "t": log.t[:m], "X": log.X[:m], "U_cmd": log.U_cmd[:m], "U_act": log.U_act[:m],
        "W": log.W[:m],
        "state_names": np.array(log.state_names, dtype=str),
        "input_names": np.array(log.input_names, dtype=str),
        "disturbance_names": np.array(log.disturbance_names, dtype=str),
    }
    for name, arr in log.data.items():
        arrays[name] = arr[:m]
    files = [out / "log.npz", out / "result.json", out / "scenario.json"]
    np.savez_compressed(files[0], **arrays)
    summary = result.summary()
    summary["files"] = [str(f) for f in files]
    summary["machine"] = machine_info()
    record = plant_record(getattr(result, "plant", None))
    if record is not None:
        summary["plant"] = record
    if scenario.source is not None and Path(scenario.source).is_file():
        dst = out / "scenario.toml"
        if Path(scenario.source).resolve() != dst.resolve():
            shutil.copyfile(scenario.source, dst)
        files.append(dst)
        summary["files"].append(str(dst))
    files[1].write_text(json.dumps(to_jsonable(summary), indent=2, allow_nan=False))
    doc = {"name": scenario.name, "plant_model": scenario.plant_model,
           "description": scenario.description, "source": str(scenario.source),
           "overrides": scenario.overrides, "data": scenario.data}
    files[2].write_text(json.dumps(to_jsonable(doc), indent=2, allow_nan=False))
    return [str(f) for f in files]
