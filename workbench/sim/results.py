"""Results of a closed-loop run on disk, and loading them back.

Format (one directory per run; every file is plain, none is pickled):

``log.npz``
    numpy ``.npz`` archive (``numpy.load(path)`` without ``allow_pickle``):
    ``t`` (n,) s; ``X`` (n, nx) true states SI; ``U_cmd``, ``U_act`` (n, nu)
    commanded and actual inputs; ``W`` (n, nw) disturbance vector;
    ``state_names``, ``input_names``, ``disturbance_names`` (unicode string
    arrays); and one (n,) array per named series under its own name
    (``meas.gnss.x``, ``est.psi``, ``ref.psi_d``, ``diag.*``, ``obs.*``, ``env.*``;
    see :mod:`workbench.sim.engine`). Only the rows the run computed are stored
    (a diverged run keeps its partial log).
``result.json``
    The run summary of ``workbench run --json``: ``scenario``, ``seed``,
    ``plant_model``, ``duration_s``, ``wall_s``, ``real_time_factor``,
    ``metrics`` (finite numbers and booleans), ``undefined_metrics`` (names of
    metrics that are NaN for this run), ``status``, ``message``, ``setup_s``, ``files``;
    with target ships also ``traffic`` (a list of ``name``, ``ship``, ``kind``,
    ``length``, ``beam``, ``mmsi`` and, for a full-plant target, ``outline``: the hull
    polygon of the target plant that ran, body axes, m, a list of ``[x, y]`` points,
    absent from directories written before targets recorded it; their series are
    ``traffic.<name>.*`` and ``track.<name>.*`` in ``log.npz``).
    Every result also records ``machine`` (:func:`workbench.sim.save.machine_info`:
    Python, library and solver versions, CPU) and ``plant``, what the figures and
    checks read of the plant object that ran (:func:`workbench.sim.save.plant_record`:
    ``name``, ``model``, ``length``, ``beam``, ``outline``, ``state_names``, ``inputs``
    with their units and limits); it is read back as a :class:`StoredPlant`.
``scenario.json``
    The validated scenario (TOML units, degrees for angles) and its overrides.
``scenario.toml``
    A byte copy of the scenario file the run came from (when there was one).
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plants.core import Signal
from plants.errors import InputError
from workbench.jsonio import read_json
from workbench.sim.save import machine_info, save_result

__all__ = ["save_result", "load_result", "machine_info", "StoredPlant"]


@dataclass(frozen=True, eq=False)
class StoredPlant:
    """The plant of a run read back: what its figures and checks read, as it ran.

    Written at run time from the plant object that ran (``result.json``'s ``plant``,
    :func:`workbench.sim.save.plant_record`), never looked up again by name, so a run of
    a user's plant with other limits or another outline reads back its own. Not a
    model: it has the names, geometry and limits of the plant, not its dynamics.

    Attributes
    ----------
    name : str
        Ship name.
    MODEL : str
        Registry key of the plant class (``plants.core.Plant.MODEL``).
    length, beam : float
        m.
    state_names : list of str
    INPUTS : tuple of Signal
        The inputs in vector order; ``lower`` and ``upper`` are the plant's
        :meth:`plants.core.Plant.input_bounds` (SI; the rudder limit included).
    hull : ndarray
        The outline, body coordinates (x forward, y starboard), m, shape (n, 2).
    """

    name: str
    MODEL: str
    length: float
    beam: float
    state_names: list[str]
    INPUTS: tuple[Signal, ...]
    hull: NDArray[np.float64] = field(repr=False)

    @property
    def input_names(self) -> list[str]:
        """Input names in vector order."""
        return [s.name for s in self.INPUTS]

    def outline(self) -> NDArray[np.float64]:
        """The ship outline as it ran (a copy of :attr:`hull`), m, shape (n, 2)."""
        return self.hull.copy()

    def input_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lower and upper input limits as the plant that ran had them (SI)."""
        return (np.array([s.lower for s in self.INPUTS], dtype=float),
                np.array([s.upper for s in self.INPUTS], dtype=float))

    @classmethod
    def from_record(cls, rec: Any, where: str) -> StoredPlant:
        """The plant of ``result.json``'s ``plant`` record ``rec`` (``where``: the file).

        Raises
        ------
        InputError
            ``rec`` is not such a record (naming the file and what was expected).
        """
        def bad(what: str) -> InputError:
            return InputError(f"run result {where}: 'plant' {what}")

        def number(v: Any, key: str, unbounded: float | None = None) -> float:
            if v is None and unbounded is not None:
                return unbounded
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise bad(f"{key} = {v!r}: expected a finite number")
            return float(v)

        keys = ("name", "model", "length", "beam", "outline", "state_names", "inputs")
        if not isinstance(rec, dict) or any(k not in rec for k in keys):
            raise bad(f"= {type(rec).__name__}: expected an object with keys {', '.join(keys)}")
        if not _outline_points(rec["outline"]):
            raise bad("outline: expected 3 or more finite [x, y] points, m")
        hull = np.array(rec["outline"], dtype=float)
        inputs, names = rec["inputs"], rec["state_names"]
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise bad(f"state_names = {names!r}: expected a list of names")
        if not isinstance(inputs, list) or not all(
                isinstance(i, dict) and isinstance(i.get("name"), str)
                and isinstance(i.get("unit"), str) for i in inputs):
            raise bad("inputs: expected a list of objects with name, unit, lower, upper")
        signals = tuple(Signal(i["name"], i["unit"], str(i.get("description", "")),
                               number(i.get("lower"), f"inputs.{i['name']}.lower", -math.inf),
                               number(i.get("upper"), f"inputs.{i['name']}.upper", math.inf))
                        for i in inputs)
        return cls(name=str(rec["name"]), MODEL=str(rec["model"]),
                   length=number(rec["length"], "length"), beam=number(rec["beam"], "beam"),
                   state_names=list(names), INPUTS=signals, hull=hull)


def _outline_points(rec: Any) -> bool:
    """Whether ``rec`` is 3 or more finite ``[x, y]`` points (an outline, m)."""
    try:
        hull = np.array(rec, dtype=float)
    except (TypeError, ValueError):
        return False
    return hull.ndim == 2 and hull.shape[0] >= 3 and hull.shape[1] == 2 and bool(
        np.isfinite(hull).all())


def _traffic_records(raw: Any, where: str) -> list[dict[str, Any]]:
    """``result.json``'s ``traffic`` list, each recorded ``outline`` checked.

    Raises
    ------
    InputError
        Not a list of objects, or an ``outline`` that is not 3 or more finite points.
    """
    if not isinstance(raw, list) or not all(isinstance(tg, dict) for tg in raw):
        raise InputError(f"run result {where}: 'traffic' = {type(raw).__name__}: expected a "
                         "list of objects")
    for i, tg in enumerate(raw):
        if "outline" in tg and not _outline_points(tg["outline"]):
            raise InputError(f"run result {where}: 'traffic'[{i}].outline: expected 3 or "
                             "more finite [x, y] points, m")
    return list(raw)


def load_result(out_dir: str | Path) -> Any:
    """Load a run written by :func:`save_result` back into a ``RunResult``.

    Parameters
    ----------
    out_dir : str or Path

    Returns
    -------
    RunResult
        With a :class:`~workbench.sim.engine.RunLog` of the stored rows
        (``n_valid`` = stored rows), ``source`` the stored scenario and ``plant`` a
        :class:`StoredPlant` of the plant that ran (``result.json``'s ``plant``).
        A directory written before runs recorded their plant (no ``plant`` key) falls
        back to the ship of the registry named in ``scenario.json`` (the plant as the
        registry has it now, which need not be the plant that ran), or None when that
        name is not a registry ship (a user's plant object) or there is no
        ``scenario.json``. ``traffic`` is the stored list as the run made it (a
        full-plant target's ``outline`` included, when the run recorded it).

    Raises
    ------
    InputError
        The directory lacks ``log.npz`` or ``result.json``, or a file is malformed.
    """
    from workbench.sim.engine import RunLog, RunResult

    if not isinstance(out_dir, str | os.PathLike):
        raise InputError(f"out_dir = {out_dir!r:.80}: expected a run directory path (str or "
                         "Path)")
    d = Path(out_dir)
    for f in ("log.npz", "result.json"):
        if not (d / f).is_file():
            raise InputError(f"out_dir = {str(d)!r}: {f} is missing; not a run directory")
    summary = read_json(d / "result.json", "run result")
    need = ("scenario", "seed", "plant_model", "duration_s", "wall_s", "real_time_factor",
            "metrics", "status", "message")
    if not isinstance(summary, dict) or any(k not in summary for k in need) or not isinstance(
            summary["metrics"], dict):
        raise InputError(f"run result {d / 'result.json'}: expected the JSON of a run with keys "
                         f"{', '.join(need)}")
    fixed = {"t", "X", "U_cmd", "U_act", "W", "state_names", "input_names", "disturbance_names"}
    try:
        with np.load(d / "log.npz", allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise InputError(f"run log {d / 'log.npz'}: not a readable NPZ archive ({exc})") from None
    missing = sorted(fixed - set(arrays))
    if missing:
        raise InputError(f"run log {d / 'log.npz'}: arrays missing: {', '.join(missing)}")
    log = RunLog(
        t=arrays["t"], X=arrays["X"], U_cmd=arrays["U_cmd"], U_act=arrays["U_act"],
        W=arrays["W"], data={k: v for k, v in arrays.items() if k not in fixed},
        state_names=[str(s) for s in arrays["state_names"]],
        input_names=[str(s) for s in arrays["input_names"]],
        disturbance_names=[str(s) for s in arrays["disturbance_names"]],
        n_valid=int(arrays["t"].shape[0]),
    )
    metrics = dict(summary["metrics"])
    for k in summary.get("undefined_metrics", []):
        metrics[k] = float("nan")
    plant = scen = None
    if "plant" in summary:  # the plant that ran, as recorded by the run
        plant = StoredPlant.from_record(summary["plant"], str(d / "result.json"))
    if (d / "scenario.json").is_file():  # for the waypoints (and an old run's outline)
        from plants.errors import WorkbenchError
        from plants.registry import load_ship
        from workbench.sim.scenario import Scenario

        doc = json.loads((d / "scenario.json").read_text())
        data = doc.get("data") or {}
        scen = Scenario(str(doc.get("name")), str(doc.get("plant_model")),
                        str(doc.get("description", "")), data, None,
                        dict(doc.get("overrides") or {}))
        if plant is None:  # written before runs recorded their plant: the registry's
            try:
                plant = load_ship(data["ship"]["name"])
            except (WorkbenchError, KeyError, TypeError):  # a plant object's run: no outline
                plant = None
    return RunResult(
        scenario=summary["scenario"], seed=summary["seed"], plant_model=summary["plant_model"],
        duration_s=summary["duration_s"], wall_s=summary["wall_s"],
        real_time_factor=summary["real_time_factor"], metrics=metrics,
        status=summary["status"], message=summary["message"], log=log,
        setup_s=summary.get("setup_s", 0.0), files=summary.get("files", []),
        plant=plant, source=scen,
        threads=summary.get("threads", {}),
        reproducible=bool(summary.get("reproducible", True)),
        traffic=_traffic_records(summary.get("traffic", []), str(d / "result.json")),
        settings=summary.get("settings", {}),
    )
