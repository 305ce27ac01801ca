"""The berthing NMPC from a scenario's tables (the embedded model is given).

Controllers never import ``workbench``: the choice and fit of the embedded model is
the scenario factory's (``workbench.sim.factories.berthing_nmpc``), which calls
:func:`berthing_nmpc_from_scenario` with it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from controllers.nmpc.config import NMPCConfig
from controllers.nmpc.controller import BerthingNMPC
from plants.embedded import EmbeddedModel
from plants.errors import InputError
from plants.geometry import Quay

__all__ = ["berthing_nmpc_from_scenario", "berthing_pose_and_quay", "forecast_disturbance",
           "EMBEDDED_CHOICES", "GUARDED_REALTIME"]

#: The guarded real-time scheme of the berthing NMPC, as ``[controller]`` keys over a
#: scenario's own (``esso-berthing-nmpc``): the Gauss-Newton SQP (``solver = "rti"``, at
#: most 3 QPs per sample, further ones only beyond the scenario's ``rti_tolerance``, m;
#: during the approach only beyond ``rti_approach_tolerance`` = 1 m), each QP condensed
#: (``condensing = "full"``) and built by one compiled function (``compiled``), the input
#: steps held over blocks of 1, 2, 4 and 8 stages and the slacks with them
#: (``move_blocking``, ``slack_blocking = "all"``), the step's recovery and check fused
#: (``rti_fused_check``), an early-stopped QP a failed step
#: (``rti_reject_early_stopped``). Opt-in: chosen on seeds 11-40 of
#: ``esso-berthing-nmpc`` and scored on seeds 1-10 and 201-210
#: (``docs/rti_berthing_guarded.md``, ``docs/rti_berthing_guarded_201_210.md``; the solve
#: times there are machine figures); the scenario's default stays IPOPT.
GUARDED_REALTIME: dict[str, Any] = {
    "solver": "rti", "rti_steps": 3, "compiled": True, "condensing": "full",
    "move_blocking": [1, 2, 4, 8], "slack_blocking": "all", "rti_approach_tolerance": 1.0,
    "rti_fused_check": True, "rti_reject_early_stopped": True,
}

Array = NDArray[np.float64]

_FACTORY_KEYS = {
    "type", "rate_hz", "horizon", "substeps", "solver", "qp_solver", "max_iter", "deadline",
    "embedded", "position_weight", "heading_weight", "velocity_weight", "terminal_weight",
    "input_weight", "rate_weight", "speed_limit", "terminal_tolerance", "slack_weight",
    "delay", "stop_propeller", "stop_speed", "ipopt_options", "hessian", "reach", "bias_gain",
    "qp_options", "margin_weight", "rti_steps", "rti_damping", "rti_tolerance",
    "rti_slack_curvature", "compiled", "compile_optimisation",
    "condensing", "condensed_qp_solver", "condensed_qp_options",
}
_FACTORY_KEYS |= {"fatrop_options", "inexact_tolerance", "ipopt_warm_options",
                  "ipopt_approach_options", "move_blocking", "slack_blocking",
                  "rti_approach_tolerance", "rti_fused_check", "intervals",
                  "rti_reject_early_stopped"}


def berthing_pose_and_quay(data: Mapping[str, Any]) -> tuple[tuple[float, float, float], Quay]:
    """Berth pose (x m, y m, psi rad) and quay of a scenario's ``[reference.berth]``.

    Keys ``x``, ``y`` (m), ``psi`` (deg), ``quay`` (list of [x, y] points, m),
    ``margin`` (m, default 0.05) and ``water_point`` (default: the berth point).
    """
    berth = dict(data.get("reference", {}).get("berth", {}))
    for key in ("x", "y", "psi", "quay"):
        if key not in berth:
            raise InputError(f"reference.berth.{key} is missing (x, y m; psi deg; quay points m)")
    pose = (float(berth["x"]), float(berth["y"]), math.radians(float(berth["psi"])))
    quay = Quay(np.asarray(berth["quay"], dtype=float), margin=float(berth.get("margin", 0.05)),
                water_point=np.asarray(berth.get("water_point", pose[:2]), dtype=float))
    return pose, quay


#: values of ``[controller] embedded``
EMBEDDED_CHOICES = ("reduced", "reduced-calm", "plant-wind", "plant-calm")


def forecast_disturbance(plant: Any, section: Mapping[str, Any],
                         data: Mapping[str, Any]) -> Array | None:
    """The disturbance vector the embedded model is built with, or None (calm).

    The forecast mean wind of ``[environment.wind]`` (``speed`` m/s, ``direction``
    deg) unless ``[controller] embedded`` ends in ``-calm`` or the plant has no wind.
    """
    embedded = str(section.get("embedded", "reduced"))
    if embedded not in EMBEDDED_CHOICES:
        raise InputError(f"controller.embedded = {embedded!r}; expected one of "
                         f"{EMBEDDED_CHOICES}")
    wind = data.get("environment", {}).get("wind", {})
    if embedded.endswith("calm") or "wind_speed" not in plant.disturbance_names:
        return None
    return np.asarray(plant.disturbance_vector(
        wind_speed=float(wind.get("speed", 0.0)),
        wind_dir=math.radians(float(wind.get("direction", 0.0)))), dtype=float)


def berthing_nmpc_from_scenario(plant: Any, section: Mapping[str, Any], scenario: Any,
                                model: EmbeddedModel) -> BerthingNMPC:
    """The ``nmpc-berthing`` controller of a scenario, on a given embedded model.

    The scenario factory (``workbench.sim.components.CONTROLLERS``) picks the
    embedded model named by ``embedded`` (a reduced model fitted to the plant, or
    the plant itself: :data:`EMBEDDED_CHOICES`) and calls this.

    Parameters
    ----------
    plant : Plant
        The simulated plant: its input bounds, rudder rate, length, beam, outline
        and straight run set the limits and the command in force at the start; the
        controller itself never sees the plant.
    section : mapping
        ``[controller]`` table. Keys: ``rate_hz`` (the control interval is its
        inverse), ``horizon``, ``substeps``, ``solver`` ("ipopt" | "rti"),
        ``qp_solver``, ``max_iter``, ``deadline`` (s), ``embedded`` (used by the
        caller), ``hessian``, weights (``position_weight``, ``heading_weight``,
        ``velocity_weight``, ``terminal_weight``, ``slack_weight``, tables
        ``input_weight``/``rate_weight`` by input), ``speed_limit`` [m/s, m/s,
        deg/s], ``terminal_tolerance`` [m, deg, m/s], ``margin_weight``,
        ``qp_options``, ``rti_steps``, ``rti_damping``, ``rti_tolerance`` (m),
        ``rti_approach_tolerance`` (m), ``rti_slack_curvature``, ``reach`` (m),
        ``bias_gain``, ``delay`` (s, default: the largest actuator dead time),
        ``stop_propeller`` (rps), ``stop_speed`` (m/s),
        ``ipopt_options``, ``compiled`` (bool), ``compile_optimisation``, ``condensing``
        ("none" | "full"), ``condensed_qp_solver``, ``condensed_qp_options``,
        ``fatrop_options`` (``solver = "fatrop"``), ``move_blocking`` (stages per block),
        ``slack_blocking``, ``rti_fused_check`` (bool), ``rti_reject_early_stopped``
        (bool), ``intervals`` (shooting interval lengths, s).
    scenario : Scenario
        For ``[reference.berth]`` (:func:`berthing_pose_and_quay`) and the
        actuator rates.
    model : EmbeddedModel
        Prediction model with states x, y, psi, u, v, r and the plant's inputs.

    Returns
    -------
    BerthingNMPC
    """
    unknown = set(section) - _FACTORY_KEYS
    if unknown:
        raise InputError(
            f"controller (nmpc-berthing): unknown key(s) {', '.join(sorted(unknown))}; known: "
            f"{', '.join(sorted(_FACTORY_KEYS))}"
        )
    data = scenario.data
    pose, quay = berthing_pose_and_quay(data)
    lo, hi = plant.input_bounds()
    names = plant.input_names
    acts = data.get("actuators", {})
    rates: dict[str, float] = {}
    delays: list[float] = [0.0]
    if "delta" in names:
        rud = acts.get("rudder", {})
        rates["delta"] = math.radians(float(rud.get("rate", math.degrees(plant.rudder_rate))))
        if "limit" in rud:
            i = names.index("delta")
            lo[i], hi[i] = -math.radians(float(rud["limit"])), math.radians(float(rud["limit"]))
        delays.append(float(rud.get("dead_time", 0.0)))
    prop = acts.get("propeller", {})
    if "n" in names and "rate" in prop:
        rates["n"] = float(prop["rate"])
    delays.append(float(prop.get("dead_time", 0.0)))
    thr = acts.get("thrusters", {})
    for inp in thr.get("inputs", []):
        if "rate" in thr:
            rates[inp] = float(thr["rate"])
    delays.append(float(thr.get("dead_time", 0.0)))
    rate_hz = float(section.get("rate_hz", 1.0))
    sl = section.get("speed_limit", [0.25, 0.08, 3.0])
    tt = section.get("terminal_tolerance", [0.01, 0.5, 0.005])
    cfg = NMPCConfig(
        dt=1.0 / rate_hz,
        horizon=int(section.get("horizon", 20)),
        substeps=int(section.get("substeps", 1)),
        solver=str(section.get("solver", "ipopt")),
        qp_solver=str(section.get("qp_solver", "hpipm")),
        max_iter=int(section.get("max_iter", 150)),
        deadline=None if section.get("deadline") is None else float(section["deadline"]),
        input_lower=dict(zip(names, lo.tolist(), strict=True)),
        input_upper=dict(zip(names, hi.tolist(), strict=True)),
        input_rate=rates,
        input_weight={k: float(v) for k, v in section.get("input_weight", {}).items()},
        rate_weight={k: float(v) for k, v in section.get("rate_weight", {}).items()},
        position_weight=float(section.get("position_weight", 1.0)),
        heading_weight=float(section.get("heading_weight", 1.0)),
        velocity_weight=float(section.get("velocity_weight", 0.3)),
        terminal_weight=float(section.get("terminal_weight", 5.0)),
        speed_limit=(float(sl[0]), float(sl[1]), math.radians(float(sl[2]))),
        terminal_tolerance=(float(tt[0]), math.radians(float(tt[1])), float(tt[2])),
        slack_weight=float(section.get("slack_weight", 100.0)),
        length=plant.length,
        beam=plant.beam,
        hull=_unique_rows(plant.outline()),
        quay=quay,
        delay=float(section.get("delay", max(delays))),
        stop_propeller=float(section.get("stop_propeller", lo[names.index("n")] / 4
                                         if "n" in names else 0.0)),
        stop_speed=float(section.get("stop_speed", 0.02)),
        ipopt_options=dict(section.get("ipopt_options", {})),
        hessian=str(section.get("hessian", "exact")),
        reach=None if section.get("reach") is None else float(section["reach"]),
        bias_gain=float(section.get("bias_gain", 0.0)),
        qp_options=dict(section.get("qp_options", {})),
        margin_weight=float(section.get("margin_weight", 10.0)),
        rti_steps=int(section.get("rti_steps", 1)),
        rti_damping=float(section.get("rti_damping", 0.0)),
        rti_tolerance=None if section.get("rti_tolerance") is None
        else float(section["rti_tolerance"]),
        rti_slack_curvature=float(section.get("rti_slack_curvature", 0.0)),
        rti_approach_tolerance=None if section.get("rti_approach_tolerance") is None
        else float(section["rti_approach_tolerance"]),
        compiled=bool(section.get("compiled", False)),
        compile_optimisation=str(section.get("compile_optimisation", "-O2")),
        condensing=str(section.get("condensing", "none")),
        condensed_qp_solver=str(section.get("condensed_qp_solver", "qpoases")),
        condensed_qp_options=dict(section.get("condensed_qp_options", {})),
    )
    cfg.fatrop_options = dict(section.get("fatrop_options", {}))
    if "inexact_tolerance" in section:
        cfg.inexact_tolerance = float(section["inexact_tolerance"])
    cfg.ipopt_warm_options = dict(section.get("ipopt_warm_options", {}))
    cfg.ipopt_approach_options = dict(section.get("ipopt_approach_options", {}))
    if section.get("move_blocking") is not None:
        cfg.move_blocking = list(section["move_blocking"])
    cfg.slack_blocking = str(section.get("slack_blocking", "none"))
    cfg.rti_fused_check = section.get("rti_fused_check", False)
    if section.get("intervals") is not None:
        iv = section["intervals"]
        if not isinstance(iv, list | tuple):
            raise InputError(f"NMPC intervals = {iv!r}; expected a list of interval lengths "
                             "in s")
        cfg.intervals = list(iv)
    cfg.rti_reject_early_stopped = section.get("rti_reject_early_stopped", False)
    ctl = BerthingNMPC(model, pose, cfg)
    x0, u0 = plant.straight_run(float(data["ship"].get("speed", plant.service_speed)))
    ctl.set_last_command(dict(zip(names, np.asarray(u0, dtype=float).tolist(), strict=True)))
    return ctl


def _unique_rows(a: Array) -> Array:
    out: list[Array] = []
    for row in np.asarray(a, dtype=float):
        if not any(np.allclose(row, o) for o in out):
            out.append(row)
    return np.array(out)

