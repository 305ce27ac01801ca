"""The public API: ships, operating points, linear models, scenarios, runs, campaigns.

Everything here is re-exported by ``import workbench as wb`` (lazily: importing
the package loads nothing heavy). Objects replace a scenario's parts: a
controller or observer written in a notebook cell, a plant object, sensors,
actuators and environment built with :class:`~workbench.sim.parts.Sensor`,
:class:`~workbench.sim.parts.Actuator`, :class:`~workbench.sim.parts.Wind`,
:class:`~workbench.sim.parts.Current`. Campaigns send those objects to worker
processes and Dask workers with cloudpickle, so classes defined in a notebook
or a script work on every executor, and a seed gives the same metrics on each.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from plants.errors import InputError
from workbench.campaign.objects import ObjectWorker, campaign  # re-exported: wb.campaign

if TYPE_CHECKING:
    import control

    from plants.core import Plant
    from workbench.design.linearize import OperatingPoint
    from workbench.design.nomoto import NomotoParameters
    from workbench.sim.engine import RunResult
    from workbench.sim.scenario import Scenario

__all__ = ["load_ship", "straight_run", "linearize", "nomoto", "to_nlsys", "load_scenario",
           "run", "campaign", "load_result", "ObjectWorker"]

# --------------------------------------------------------------------------- ships


def load_ship(name_or_path: str | os.PathLike[str]) -> Plant:
    """A plant by ship name (``workbench ships``) or parameter-file path.

    Parameters
    ----------
    name_or_path : str or Path
        A registered ship (``kvlcc2``, ``esso-osaka-3m`` ...) or a ship TOML file.

    Returns
    -------
    Plant

    Examples
    --------
    >>> import workbench as wb
    >>> plant = wb.load_ship("kvlcc2")
    >>> plant.state_names, plant.input_names
    (['x', 'y', 'psi', 'u', 'v', 'r'], ['delta', 'n'])
    """
    from plants.registry import load_ship as _load

    return _load(str(name_or_path))


def straight_run(plant: Plant, speed: float | None = None) -> OperatingPoint:
    """The trimmed straight run at ``speed`` m/s (default: service speed).

    Returns
    -------
    OperatingPoint
        ``x`` (state), ``u`` (inputs), ``w`` (disturbances), SI and rad.

    Examples
    --------
    >>> import workbench as wb
    >>> op = wb.straight_run(wb.load_ship("kvlcc2"), speed=7.0)
    >>> round(float(op.x[3]), 6)
    7.0
    """
    from workbench.design.linearize import straight_run as _sr

    return _sr(plant, speed)


def linearize(plant: Plant, op: OperatingPoint | None = None,
              **kwargs: Any) -> control.StateSpace:
    """Exact linearisation at ``op`` as a named ``control.StateSpace``.

    Keyword arguments (``states``, ``inputs``, ``outputs``, ``kinks``) as in
    :func:`workbench.design.linearize.linearize`.

    Examples
    --------
    >>> import workbench as wb
    >>> plant = wb.load_ship("kvlcc2")
    >>> sys = wb.linearize(plant, wb.straight_run(plant))
    >>> sys.input_labels, sys.nstates
    (['delta', 'n'], 6)
    """
    from workbench.design.linearize import linearize as _lin

    return _lin(plant, op, **kwargs)


def nomoto(plant: Plant, op: OperatingPoint | None = None, *, kink: str = "average",
           speed: float | None = None, check_amplitude: bool = True) -> NomotoParameters:
    """Nomoto parameters (``K``, ``T1``, ``T2``, ``T3``, ``T``) of the plant at ``op``.

    The one Nomoto extraction, :func:`workbench.design.nomoto.nomoto`: the plant
    linearised at ``op`` with an explicit policy at the straight run's kink
    (flow straightening switches with the sign of the rudder inflow angle in the
    MMG), reported in the result.

    Parameters
    ----------
    plant : Plant
        With a rudder input ``delta`` and a yaw-rate state ``r``.
    op : OperatingPoint, optional
        Default: straight run at ``speed``.
    kink : str
        ``"average"`` (default: the mean of the two one-sided linearisations),
        ``"starboard"``, ``"port"`` or ``"exact"``.
    speed : float, optional
        Straight-run speed, m/s, when ``op`` is not given (default service speed).

    check_amplitude : bool
        Also fit K and T to a 20/20 zig-zag of the same plant
        (:func:`workbench.design.nomoto.large_amplitude`, kept as
        ``.large_amplitude``) and warn (``UserWarning``) when the straight-run
        model's K or T differs from it by more than 2x or in sign: the
        linearisation is a small-amplitude model, valid over ``.fit_band_rad_s``;
        design on ``.first_order(wn)``, the model matched at the design frequency.

    Returns
    -------
    NomotoParameters
        ``K`` (1/s), ``T1``, ``T2``, ``T3``, ``T`` (s), the prime values, the policy,
        ``fit_band_rad_s``, ``large_amplitude``.

    Examples
    --------
    The 3 m Esso Osaka model at 0.3 m/s is course stable (T > 0); the
    effective time constant is T = T1 + T2 - T3 by definition:

    >>> import workbench as wb
    >>> plant = wb.load_ship("esso-osaka-3m")
    >>> nom = wb.nomoto(plant, wb.straight_run(plant, speed=0.3))
    >>> nom.K > 0 and nom.T > 0, round(nom.T - (nom.T1 + nom.T2 - nom.T3), 9)
    (True, 0.0)
    """
    import warnings

    from workbench.design.nomoto import AMPLITUDE_RATIO, large_amplitude
    from workbench.design.nomoto import nomoto as _nomoto

    nom = _nomoto(plant, op, kink=kink, speed=speed)
    if check_amplitude:
        la = large_amplitude(plant, nom.speed)
        nom.large_amplitude = la
        bad = [f"{k} = {getattr(nom, k):.4g} vs {la[k]:.4g}" for k in ("K", "T")
               if getattr(nom, k) * la[k] <= 0
               or max(abs(getattr(nom, k) / la[k]), abs(la[k] / getattr(nom, k)))
               > AMPLITUDE_RATIO]
        if bad:
            warnings.warn(
                f"{plant.name} at {nom.speed:.4g} m/s: the straight-run Nomoto model differs "
                f"from the 20/20 zig-zag's by more than {AMPLITUDE_RATIO:g}x ("
                + "; ".join(bad) + "): the linearisation is a small-amplitude model, valid "
                f"up to {nom.fit_band_rad_s[1]:.3g} rad/s; design on nom.first_order(wn), the "
                "model matched at the design frequency", UserWarning, stacklevel=2)
    return nom


def to_nlsys(plant: Plant, disturbances: bool = False, w: Any = None,
             saturate: bool = True) -> control.NonlinearIOSystem:
    """The plant as a named ``control.NonlinearIOSystem`` (see :meth:`plants.core.Plant.to_nlsys`).

    The control inputs are clipped to the ship's limits (rudder angle, propeller and
    thruster speeds) unless ``saturate=False``.

    Examples
    --------
    >>> import numpy as np, control, workbench as wb
    >>> plant = wb.load_ship("kvlcc2")
    >>> op = wb.straight_run(plant)
    >>> sys = wb.to_nlsys(plant)
    >>> r = control.input_output_response(sys, [0.0, 10.0], np.tile(op.u[:, None], 2), op.x)
    >>> round(float(r.states[0, -1] - op.x[0]) / (10.0 * float(op.x[3])), 6)  # x = U t
    1.0
    """
    return plant.to_nlsys(disturbances=disturbances, w=w, saturate=saturate)


# --------------------------------------------------------------------------- scenarios


def load_scenario(name_or_path: Scenario | str | os.PathLike[str]) -> Scenario:
    """A built-in scenario by name (``workbench scenarios``) or a scenario TOML file.

    Returns
    -------
    Scenario

    Examples
    --------
    >>> import workbench as wb
    >>> sc = wb.load_scenario("kvlcc2-heading-autopilot")
    >>> sc.data["ship"]["name"], sc.duration > 0
    ('kvlcc2', True)
    """
    from workbench.sim.scenario import load_scenario as _ls

    return _ls(name_or_path)


# --------------------------------------------------------------------------- runs


def run(scenario: Any = None, *, controller: Any = None, observer: Any = None,
        plant: Any = None, seed: int | None = None, duration: float | None = None,
        tick: float | None = None, sensors: Any = None, actuators: Any = None,
        environment: Any = None, reference: Mapping[str, Any] | None = None,
        metrics: Sequence[str] | None = None, name: str | None = None,
        out: str | os.PathLike[str] | None = None, progress: bool | None = None,
        traffic: Sequence[Any] | None = None, colav: Any = None) -> RunResult:
    """Run one closed loop; objects and tables given here replace the scenario's.

    Parameters
    ----------
    scenario : Scenario, str or None
        A scenario, a built-in name or a TOML path; None builds one from
        ``plant``, ``duration`` and the other arguments.
    controller : object, optional
        With ``commands`` (plant input names) and ``step(t, estimate,
        reference) -> dict``; optional ``reset()``, ``diagnostics()`` and
        ``rate_hz`` (default the scenario's rate, else 10 Hz). Copied per run.
    observer : object, optional
        With ``measurements``, ``reset(initial)``, ``predict(dt, inputs)``,
        ``update(channel, z, t)``, ``estimate()``. Default: the scenario's, else
        ``direct`` (the latest reading of each sensor).
    plant : Plant or str, optional
        A plant object or ship name replacing the scenario's ship.
    seed : int, optional
        Seed of the run's noise (default the scenario's).
    duration, tick : float, optional
        s.
    sensors, actuators, environment : optional
        :class:`~workbench.sim.parts.Sensor` / :class:`~workbench.sim.parts.Actuator`
        objects (a list or a dict by kind), an :class:`~workbench.sim.parts.Environment`
        (or a Wind / Current); each replaces the scenario's whole group.
    reference : mapping, optional
        The ``[reference]`` table in file units (``heading`` deg or [t, deg]
        steps, ``waypoints`` m, ``speed`` m/s).
    metrics : sequence of str, optional
        Metric sets (default without a scenario: basic, plus heading / path
        when the reference has a heading / waypoints).
    name : str, optional
        Scenario name of the run.
    out : path, optional
        Write ``log.npz``, ``result.json``, ``scenario.json`` there.
    progress : bool or None
        Progress bar for long runs (:mod:`workbench.progress`).
    traffic : sequence, optional
        Target ships (:class:`~workbench.sim.traffic.Target` objects or
        ``[[traffic]]`` tables); they replace the scenario's ``[[traffic]]`` and
        ``[traffic_random]`` (an empty list: no targets). A target's ``ship`` may be
        a :class:`plants.core.Plant` object: the document records its name, the run
        integrates the object (``parts["traffic"]`` of the engine).
    colav : object, optional
        An avoidance layer (:class:`controllers.colav.base.AvoidanceLayer`: ``rate_hz``,
        ``reset()``, ``decide(t, own, tracks, nominal)``) put between the guidance and
        the autopilot of the path follower (the scenario's ``los`` controller, or a
        ``controller`` object that has ``attach_avoidance``); it replaces the
        scenario's ``[colav]`` table. Copied per run.

    Returns
    -------
    RunResult
        ``.metrics``, ``.log``, ``.status``, ``.plot()``.

    Examples
    --------
    >>> import workbench as wb
    >>> class Hold:
    ...     commands = ("delta",)
    ...     def step(self, t, estimate, reference):
    ...         return {"delta": -2.0 * (estimate["psi"] - reference["psi_d"])}
    >>> res = wb.run(None, plant="kvlcc2", controller=Hold(), duration=60.0,
    ...              sensors=[wb.Sensor("heading", noise=0.0)],
    ...              reference={"heading": 0.0}, progress=False)
    >>> res.status, res.metrics["completed"]
    ('ok', True)
    """
    from workbench.sim.compose import compose_scenario, object_parts
    from workbench.sim.engine import run as engine_run

    sc = compose_scenario(scenario, plant, sensors, actuators, environment, reference, duration,
                          tick, metrics, name, traffic)
    if colav is not None:
        controller = _with_colav(sc, plant, controller, colav)
    return engine_run(sc, seed=seed, out=out,
                      parts=object_parts(plant, controller, observer, traffic),
                      progress=progress)


def _with_colav(sc: Any, plant: Any, controller: Any, layer: Any) -> Any:
    """The path follower (the object given, or the scenario's) with ``layer`` attached."""
    import copy

    from controllers.colav.base import check_layer
    from workbench.sim.components import CONTROLLERS, resolve
    from workbench.sim.factories.colav import attach_layer

    check_layer(layer)
    ship = plant if plant is not None and not isinstance(plant, str | os.PathLike) else \
        load_ship(sc.data["ship"]["name"])
    if controller is None:
        sec = sc.data.get("controller")
        if sec is None:
            raise InputError("colav: the scenario has no [controller]; expected the 'los' path "
                             "follower or a controller object")
        controller = resolve(CONTROLLERS, "controller.type", sec["type"])(ship, sec, sc)
    else:
        controller = copy.deepcopy(controller)
    try:
        layer = copy.deepcopy(layer)
    except Exception as exc:
        raise InputError(f"colav = {type(layer).__name__} object: cannot be copied for a run "
                         f"({type(exc).__name__}: {exc}); build compiled parts (a "
                         "PlantPrediction) in reset(), or use the scenario's [colav] "
                         "table") from None
    attach_layer(ship, controller, layer, sc)
    return controller


def load_result(path: str | os.PathLike[str]) -> RunResult:
    """A run written with ``out=`` (or ``workbench run --out``) loaded back.

    Examples
    --------
    >>> import tempfile, workbench as wb
    >>> tmp = tempfile.TemporaryDirectory()
    >>> res = wb.run("cargo-nomoto2-heading", duration=30.0, out=tmp.name, progress=False)
    >>> back = wb.load_result(tmp.name)
    >>> back.summary()["metrics"] == res.summary()["metrics"], back.log.n_valid
    (True, 301)
    >>> tmp.cleanup()
    """
    from workbench.sim.results import load_result as _lr

    return _lr(path)
