"""The closed-loop engine: one base tick, multi-rate components, delays as buffers.

Per tick ``k`` (time ``t_k = k h`` from the integer index):

1. sensor readings due at ``k`` are formed from the logged true state at
   ``k - latency`` (the log is the latency buffer) and queued for the observer;
2. at observer ticks: ``observer.predict(dt_obs, applied inputs)``, then
   ``observer.update(channel, z, t_sample)`` for each queued reading of a channel
   in ``observer.measurements`` (the true navigation state on channel ``truth``
   for observers that list it);
3. at controller ticks: ``controller.step(t_k, observer.estimate(), reference)``;
   the commands are written into the command log row ``k`` (held between samples).
   A non-finite estimate is never given to the controller: the last command is
   held and the tick counted (``controller_held_samples`` in the metrics); a
   non-finite command stops the run with status ``error`` naming the controller
   and the time;
4. actuators: actual inputs at ``k`` from the command log (dead time = rows back),
   saturation, lag, rate limit (:mod:`workbench.dynamics.actuators`);
5. the plant is integrated over ``[t_k, t_{k+1}]`` with the actual inputs and the
   disturbances of tick ``k`` held (compiled RK4, :class:`workbench.dynamics.integrate.Stepper`);
6. the new state is checked: NaN, infinity or an unphysical value (outside the
   plant's state bounds, a speed above 10 times the service speed plus 10 m/s,
   a yaw rate above 2 rad/s plus 20 U/L) stops the run with a diagnostic.

The loop is the generator :func:`ticks`: :func:`execute` drives it to its end for
every ordinary controller; with an :class:`ExternalPolicy` in the controller slot it
hands each sample of step 3 out and takes the commands back (``workbench.gym``).

``[observer] gate_probability`` (a probability in (0, 1]; 1 disables) sets the
chi-square innovation gate of the Kalman observers (:mod:`observers.kalman`);
their counts of rejected and gated measurements are the run metrics
``meas_rejected_nonfinite`` and ``meas_gated``. The BLAS/OpenMP thread pools are
pinned to one thread during the run (:mod:`workbench.sim.threads`).

All randomness comes from one ``numpy.random.Generator(PCG64(seed))`` per run,
drawn in a fixed order (environment, then sensors), so the same scenario and
seed give bit-identical logs. Logs are preallocated (:class:`RunLog`). An
exception raised by a controller or observer is reported with the run time and
the log up to that tick is kept.

Log series names (``RunLog.series``): ``cmd.<input>``, ``act.<input>``,
``meas.<channel>`` or ``meas.<channel>.<component>`` (NaN where no reading was
delivered; gnss ``x``/``y``, wind ``speed``/``direction``), ``est.<name>``
(held between controller samples), ``ref.psi_d``, ``diag.<key>`` (controller
diagnostics), ``obs.<key>`` (observer diagnostics), ``env.wind_speed``,
``env.wind_dir``, ``env.current_speed``, ``env.current_dir``; with waves also
``env.wave_x``, ``env.wave_y`` (m, earth), ``env.wave_psi`` (rad), ``env.wave_r``
(rad/s) (the wave-frequency motion added to the measurements), ``env.wave_X``,
``env.wave_Y`` (N), ``env.wave_N`` (N m) (drift loads) and ``env.wave_elevation`` (m).
With target ships (:mod:`workbench.sim.traffic`): ``traffic.<name>.x``, ``.y``, ``.psi``,
``.u``, ``.v``, ``.r``, ``.sog``, ``.cog`` (true) and ``track.<name>.x``, ``.y``, ``.sog``,
``.cog``, ``.dcpa``, ``.tcpa`` (the associated track; NaN when none); the targets are
stepped after the own ship in step 5, their sensors report in step 1 and the tracker
runs after the observer in step 2; the controller sees them only as
``reference["tracks"]``. Metric sets are called with the run's
:class:`~workbench.sim.metrics.context.RunContext` (:func:`run_context`).
"""

from __future__ import annotations

import copy
import gc
import math
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plants.core import Plant
from plants.errors import InputError, WorkbenchError
from plants.registry import load_ship
from workbench.dynamics.actuators import Actuators, build_actuators
from workbench.dynamics.integrate import Stepper
from workbench.limits import MAX_TICKS, check_size
from workbench.options import check_seed, command_error
from workbench.sim.aftermath import finish_files, finish_metrics
from workbench.sim.components import CONTROLLERS, METRICS, OBSERVERS, resolve
from workbench.sim.environment import Environment, build_environment
from workbench.sim.metrics.context import RunContext, context_from
from workbench.sim.protocols import reset_for_run
from workbench.sim.scenario import Scenario, load_scenario
from workbench.sim.sensors import (
    GnssSensor,
    HeadingSensor,
    LogSensor,
    RollSensor,
    RotSensor,
    Sensor,
    WindSensor,
    build_sensors,
    period_ticks,
)
from workbench.sim.series import forward_fill as _ffill
from workbench.sim.settings import effective_settings
from workbench.sim.threads import pinned_threads

__all__ = ["RunLog", "RunResult", "run", "build", "execute", "new_log", "ClosedLoop",
           "run_context", "compute_metrics", "without_traffic", "ExternalPolicy", "ticks",
           "finish"]

Array = NDArray[np.float64]

_ANGLE_STATES = {"psi": "deg", "r": "deg/s", "phi": "deg", "p": "deg/s", "delta": "deg"}


# ----------------------------------------------------------------------------- log
@dataclass
class RunLog:
    """Preallocated time series of one run (rows = ticks 0..n).

    Attributes
    ----------
    t : ndarray, shape (n + 1,)
        Time, s (``k * tick``).
    X : ndarray, shape (n + 1, nx)
        True state, SI.
    U_cmd, U_act : ndarray, shape (n + 1, nu)
        Commanded and actual inputs held over ``[t_k, t_{k+1}]``.
    W : ndarray, shape (n + 1, nw)
        Plant disturbance vector.
    data : dict of str to ndarray, shape (n + 1,)
        Named series (see the module docstring).
    state_names, input_names, disturbance_names : list of str
    n_valid : int
        Rows actually computed (``n + 1`` for a complete run).
    held_ticks : list of int
        Controller ticks at which the estimate was not finite: the controller
        was not called and the last command was held.
    """

    t: Array
    X: Array
    U_cmd: Array
    U_act: Array
    W: Array
    data: dict[str, Array]
    state_names: list[str]
    input_names: list[str]
    disturbance_names: list[str]
    n_valid: int = 0
    held_ticks: list[int] = field(default_factory=list)

    def state(self, name: str) -> Array:
        """True state column by name (valid rows only)."""
        if name not in self.state_names:
            raise InputError(f"state {name!r} is not logged; states: {', '.join(self.state_names)}")
        return self.X[: self.n_valid, self.state_names.index(name)]

    def series(self, name: str) -> Array:
        """Named series (valid rows only); ``cmd.*``, ``act.*``, ``meas.*``, ``est.*`` ..."""
        if not isinstance(name, str):
            raise InputError(f"series name = {name!r}: expected a string (log.names() lists "
                             "them)")
        if name.startswith(("cmd.", "act.")) and name[4:] in self.input_names:
            arr = self.U_cmd if name.startswith("cmd.") else self.U_act
            return arr[: self.n_valid, self.input_names.index(name[4:])]
        if name not in self.data:
            raise InputError(f"series {name!r} is not logged; logged: {', '.join(self.names())}")
        return self.data[name][: self.n_valid]

    def has(self, name: str) -> bool:
        """Whether a series (or ``cmd.``/``act.`` input) is logged."""
        if not isinstance(name, str):
            raise InputError(f"series name = {name!r}: expected a string")
        return name in self.data or (name[4:] in self.input_names
                                     and name.startswith(("cmd.", "act.")))

    def names(self) -> list[str]:
        """All series names."""
        return ([f"cmd.{n}" for n in self.input_names] + [f"act.{n}" for n in self.input_names]
                + sorted(self.data))

    @property
    def time(self) -> Array:
        """Valid times, s."""
        return self.t[: self.n_valid]

    def new_series(self, name: str) -> Array:
        """Allocate a NaN series (for diagnostics discovered during the run)."""
        arr = np.full(self.t.shape[0], np.nan)
        self.data[name] = arr
        return arr


@dataclass
class RunResult:
    """Outcome of :func:`run`.

    Attributes
    ----------
    scenario : str
    seed : int
    plant_model : str
    duration_s : float
        Simulated time reached, s.
    wall_s : float
        Wall time of the tick loop, s.
    real_time_factor : float
        ``duration_s / wall_s``.
    metrics : dict
        Numbers and booleans from the scenario's metric sets.
    status : str
        ``"ok"``, ``"diverged"`` or ``"error"``.
    message : str
        Diagnostic for a stopped run (time, state, last inputs), else empty.
    log : RunLog
    setup_s : float
        Wall time of building the loop (plant compile, noise draws), s.
    files : list of str
        Files written (``out_dir``/``plot``).
    plant : Plant or None
        The plant of the run (for the track's outline); for a run read back, a
        :class:`workbench.sim.results.StoredPlant` of the plant that ran.
    source : Scenario or None
        The scenario that ran.
    threads : dict
        The native thread pools during the run (:func:`workbench.sim.threads.pinned_threads`):
        ``limit``, ``pinned`` and ``pools``.
    reproducible : bool
        False when a component's result depends on the wall clock (a solve-time
        deadline or an IPOPT ``max_wall_time`` of the NMPC): then the same scenario
        and seed need not give the same log on another machine or under load.
    traffic : list of dict
        The target ships of the run (``name``, ``ship``, ``kind``, ``length``,
        ``beam``, ``mmsi``; a full-plant target also ``outline``, the hull polygon of
        the target plant that ran, body axes, m); empty without traffic.
    settings : dict
        The sensor, actuator and environment settings in effect, defaults and the
        sensor preset included (:func:`workbench.sim.settings.effective_settings`).

    Examples
    --------
    >>> import workbench as wb
    >>> res = wb.run("cargo-nomoto2-heading", duration=60.0, progress=False)
    >>> res.status, res.log.n_valid, res.log.state_names
    ('ok', 601, ['x', 'y', 'psi', 'r', 'q'])
    >>> fig = res.plot()  # a matplotlib Figure: heading, yaw rate, rudder, errors
    >>> len(fig.axes) >= 3
    True
    """

    scenario: str
    seed: int
    plant_model: str
    duration_s: float
    wall_s: float
    real_time_factor: float
    metrics: dict[str, float | bool]
    status: str
    message: str
    log: RunLog
    setup_s: float = 0.0
    files: list[str] = field(default_factory=list)
    plant: Any = field(default=None, repr=False, compare=False)
    source: Any = field(default=None, repr=False, compare=False)
    threads: dict[str, Any] = field(default_factory=dict)
    reproducible: bool = True
    traffic: list[dict[str, Any]] = field(default_factory=list)
    settings: dict[str, Any] = field(default_factory=dict)

    def plot(self, kind: str = "auto", path: str | Path | None = None) -> Any:
        """A matplotlib Figure of the run; written to ``path`` only when given.

        Parameters
        ----------
        kind : str
            ``auto`` (default: the task's layout, from the scenario: ``encounter``
            with target ships, ``dp``, ``berthing``, else ``histories``),
            ``histories`` (heading, yaw rate, rudder, speed, errors over time),
            ``track`` (true track with the ship outline to scale, fixes, waypoints),
            ``dp`` (position and heading errors, thrust and utilisation per
            thruster), ``berthing`` (quay, outlines, distance and clearance, rudder,
            propeller, thrusters) or ``encounter`` (a run with traffic: tracks of all
            ships with outlines and time marks, distance to each target, CPA/TCPA,
            COLREG situation).
        path : str or Path, optional
            Image file to write as well.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from workbench.outputs import FIGURE_SUFFIXES, check_output_file
        from workbench.plots.run import run_figure

        if path is not None:  # before drawing: a folder under a file, a wrong ending
            check_output_file(path, "path",
                              FIGURE_SUFFIXES if Path(str(path)).suffix else ())
        return run_figure(self, kind, self.plant, self.source, path)

    def summary(self) -> dict[str, Any]:
        """The JSON document of ``workbench run --json``.

        ``metrics`` holds only finite numbers and booleans; metrics that are
        undefined for this run (NaN, for example a steady-state error when the run
        has no steady window) are listed by name in ``undefined_metrics``.
        """
        def defined(v: Any) -> bool:
            if isinstance(v, bool | np.bool_):
                return True
            if isinstance(v, Mapping):  # a nested object of numbers (e.g. solve_time_ms)
                return all(defined(x) for x in v.values())
            return math.isfinite(float(v))

        good = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in self.metrics.items()
                if defined(v)}
        out = {
            "scenario": self.scenario,
            "seed": self.seed,
            "plant_model": self.plant_model,
            "duration_s": self.duration_s,
            "wall_s": self.wall_s,
            "real_time_factor": self.real_time_factor,
            "metrics": good,
            "undefined_metrics": [k for k in self.metrics if k not in good],
            "status": self.status,
            "message": self.message,
            "setup_s": self.setup_s,
            "files": self.files,
            "threads": self.threads,
            "reproducible": self.reproducible,
            "settings": self.settings,
        }
        if self.traffic:
            out["traffic"] = [dict(tg) for tg in self.traffic]
        return out


# ----------------------------------------------------------------------------- build
def _make_part(registry: dict[str, str], table: str, section: Mapping[str, Any], plant: Any,
               sc: Scenario) -> Any:
    """The part ``registry`` builds from the ``[table]`` section.

    A value of the wrong kind in the table (a string or NaN where the factory reads a
    number) that makes the factory fail with a ``TypeError`` / ``ValueError`` is an
    :class:`InputError` naming the key and the value; any other failure propagates.
    """
    kind = section["type"]
    make = resolve(registry, f"{table}.type", kind)
    try:
        return make(plant, section, sc)
    except WorkbenchError:
        raise
    except (TypeError, ValueError) as exc:
        text = str(exc)
        keys = [k for k, v in section.items() if k != "type" and (
            (isinstance(v, str) and repr(v) in text)
            or (isinstance(v, float) and not math.isfinite(v)))]
        if not keys:
            raise
        where = ", ".join(f"{table}.{k} = {section[k]!r}" for k in keys)
        raise InputError(f"{where}: not usable by the {table} {kind!r} ({type(exc).__name__}: "
                         f"{exc}); expected the kind of value its table documents (a finite "
                         "number for a numeric key)") from None


def _reference_heading(ref: Mapping[str, Any], t: Array, psi0: float) -> Array | None:
    h = ref.get("heading")
    if h is None:
        return None
    if isinstance(h, float):
        return np.full(t.shape[0], math.radians(h))
    times = np.array([p[0] for p in h])
    vals = np.radians([p[1] for p in h])
    idx = np.searchsorted(times, t + 1e-9 * max(1.0, t[-1]), side="right") - 1
    out = np.where(idx >= 0, vals[np.maximum(idx, 0)], psi0)
    return out.astype(float)


@dataclass
class ClosedLoop:
    """Everything a run needs, built from a scenario (see :func:`build`)."""

    scenario: Scenario
    seed: int
    plant: Plant
    x0: Array
    u0: Array
    n: int
    tick: float
    env: Environment
    actuators: Actuators
    sensors: list[Sensor]
    observer: Any
    controller: Any
    obs_period: int
    ctl_period: int
    reference: dict[str, Any]
    psi_d: Array | None
    controller_type: str
    observer_type: str
    progress: Any = None
    traffic: list[Any] = field(default_factory=list)
    traffic_runtime: Any = None
    parts: dict[str, Any] = field(default_factory=dict)
    #: the path the tick loop took: ``compiled`` (:mod:`workbench.sim.compiled_tick`),
    #: ``fast`` (the own parts in Python) or ``objects``; empty before the loop ran
    tick_path: str = ""


def build(scenario: Scenario | str, seed: int | None = None,
          parts: Mapping[str, Any] | None = None) -> ClosedLoop:
    """Build plant, environment, actuators, sensors, observer and controller.

    Parameters
    ----------
    scenario : Scenario or str
        A scenario, a built-in name or a TOML path.
    seed : int, optional
        Overrides ``[scenario].seed``.
    parts : mapping, optional
        Objects replacing the scenario's parts: ``plant`` (a
        :class:`plants.core.Plant`), ``controller`` and ``observer`` (objects
        of the protocols of :class:`controllers.base.Controller` and
        :class:`observers.base.Observer`; deep-copied per run, so every run
        starts from the object as given). An optional ``rate_hz`` attribute of
        a controller or observer object sets its rate (else the scenario's
        ``rate_hz``, else 10 Hz / the controller's rate). ``traffic``: plant
        objects by target name (:func:`workbench.sim.traffic.traffic_plants`),
        integrated in place of the registry's ships their targets name.

    Returns
    -------
    ClosedLoop

    Notes
    -----
    The native thread pools (BLAS, OpenMP) are limited to one thread while the parts
    are built, as in :func:`run`: a part fitted by least squares (the berthing NMPC's
    reduced embedded model) has round-off that depends on the thread count, so
    ``execute(build(...))`` runs exactly the loop :func:`run` runs.
    """
    with pinned_threads({}):
        return _build(scenario, seed, parts)


def _build(scenario: Scenario | str, seed: int | None,
           parts: Mapping[str, Any] | None) -> ClosedLoop:
    from workbench.sim.protocols import check_controller, check_observer, check_plant

    if parts is not None and not isinstance(parts, Mapping):
        raise InputError(f"parts = {parts!r:.80}: expected a mapping of plant, controller, "
                         "observer objects")
    parts = dict(parts or {})
    given_parts = dict(parts)
    unknown = sorted(set(parts) - {"plant", "controller", "observer", "traffic"})
    if unknown:
        raise InputError(f"parts {unknown}: expected only plant, controller, observer, "
                         "traffic")
    if parts.get("traffic") is not None:
        if not isinstance(parts["traffic"], Mapping):
            raise InputError(f"parts['traffic'] = {parts['traffic']!r:.80}: expected a "
                             "mapping of target names to plants.core.Plant objects")
        for key, obj in parts["traffic"].items():
            check_plant(obj, f"parts['traffic'][{key!r}]")
    sc = load_scenario(scenario)
    d = sc.data
    for name in d.get("metrics", {}).get("sets", []):  # a typo found before the simulation
        if name not in METRICS:
            resolve(METRICS, "metrics.sets entry", name)  # raises, listing the registered sets
    seed = sc.seed if seed is None else check_seed(seed, "seed")
    if seed < 0:
        raise InputError(f"seed = {seed!r}: expected an integer >= 0")
    rng = np.random.Generator(np.random.PCG64(seed))
    plant = check_plant(parts["plant"]) if parts.get("plant") is not None \
        else load_ship(d["ship"]["name"])
    env_tab = d.get("environment", {})
    needs_wind = "wind" in env_tab and "wind_speed" not in plant.disturbance_names
    if hasattr(plant, "with_environment_loads") and ("waves" in env_tab or needs_wind):
        plant = plant.with_environment_loads()  # wave-drift (and wind) channels
    speed = d["ship"].get("speed", plant.service_speed)
    x0, u0 = plant.straight_run(speed)
    x0 = np.array(x0, dtype=float)
    for key, val in d["ship"].get("initial", {}).items():
        conv = math.radians if key in _ANGLE_STATES else float
        x0[plant.state_index(key)] = conv(val)
    tick = sc.tick
    n = check_size(f"scenario.duration = {sc.duration:g} s / scenario.tick = {tick:g} s",
                   sc.duration / tick, MAX_TICKS, "ticks")
    t = np.arange(n + 1) * tick
    env = build_environment(plant, d.get("environment", {}), t, rng)
    acts = build_actuators(plant, d.get("actuators", {}), tick, u0)
    sensors = build_sensors(plant, d.get("sensors", {}), tick, n, rng)
    for s in sensors:
        if isinstance(s, WindSensor):
            s.attach(env.wind_speed, env.wind_dir)
        if env.waves is not None and env.waves.motion:
            s.attach_waves(env.waves)
    ctl_sec = d.get("controller")
    controller = None
    ctl_rate = 1.0 / tick
    ctl_type = "none"
    if parts.get("controller") is not None:
        controller = check_controller(parts["controller"], plant)
        ctl_type = type(controller).__name__
        ctl_rate = float(getattr(controller, "rate_hz", None)
                         or (ctl_sec or {}).get("rate_hz", 10.0))
    elif ctl_sec is not None:
        ctl_type = ctl_sec["type"]
        controller = _make_part(CONTROLLERS, "controller", ctl_sec, plant, sc)
        ctl_rate = float(ctl_sec.get("rate_hz", 10.0))
        for c in controller.commands:
            plant.input_index(c)
    obs_sec = d.get("observer", {"type": "direct"})
    gate_p = obs_sec.get("gate_probability")
    if gate_p is not None:  # the engine's key, like rate_hz: the factories never see it
        obs_sec = {k: v for k, v in obs_sec.items() if k != "gate_probability"}
    if parts.get("observer") is not None:
        observer = check_observer(parts["observer"])
        obs_type = type(observer).__name__
        obs_rate = float(getattr(observer, "rate_hz", None) or obs_sec.get("rate_hz", ctl_rate))
    else:
        obs_type = obs_sec["type"]
        observer = _make_part(OBSERVERS, "observer", obs_sec, plant, sc)
        obs_rate = float(obs_sec.get("rate_hz", ctl_rate))
    if gate_p is not None:
        from observers.kalman import InnovationGate

        if isinstance(gate_p, bool) or not isinstance(gate_p, int | float):
            raise InputError(f"observer.gate_probability = {gate_p!r}: expected a number in (0, 1]")
        gate = InnovationGate(gate_p)
        for part in (observer, *(getattr(observer, a, None) for a in ("gnss", "heading"))):
            if part is not None:
                part.innovation_gate = gate
    ctl_period = period_ticks("controller.rate_hz", ctl_rate, tick)
    obs_period = period_ticks("observer.rate_hz", obs_rate, tick)
    ref = dict(d.get("reference", {}))
    psi_d = _reference_heading(ref, t, float(x0[plant.state_index("psi")])) \
        if "psi" in plant.state_names else None
    reference: dict[str, Any] = {}
    if "waypoints" in ref:
        reference["waypoints"] = np.array(ref["waypoints"], dtype=float)
    if "speed" in ref:
        reference["speed"] = float(ref["speed"])
    if "berth" in ref:
        reference["berth"] = dict(ref["berth"])
    for k, v in ref.items():
        if k not in ("heading", "waypoints", "speed", "berth"):
            reference[k] = v
    cl = ClosedLoop(sc, seed, plant, x0, np.array(u0, dtype=float), n, tick, env, acts,
                    sensors, observer, controller, obs_period, ctl_period, reference, psi_d,
                    ctl_type, obs_type, parts=given_parts)
    if "traffic" in d or d.get("traffic_random", {}).get("count", 0) > 0:
        _build_traffic(cl, t, rng)
    return cl


def _build_traffic(cl: ClosedLoop, t: Array, rng: np.random.Generator) -> None:
    """Targets, target sensors and tracker of ``[[traffic]]`` / ``[traffic_random]``.

    Drawn from the run's generator after the environment and the own ship's sensors,
    so the own ship's noise is the same with and without traffic.
    """
    from workbench.sim.traffic import TrafficRuntime, TruthTracker, build_traffic, random_traffic

    d, plant = cl.scenario.data, cl.plant
    tables = list(d.get("traffic", []))
    if "traffic_random" in d:
        nav = plant.nav(cl.x0)
        own = (nav[0], nav[1], nav[2], math.hypot(nav[3], nav[4]))
        tables += random_traffic(d["traffic_random"], own, (plant.length, plant.beam), rng,
                                 len(tables))
    targets = build_traffic(tables, cl.scenario, t, cl.tick, cl.parts.get("traffic"))
    if not targets:
        return
    sensors: list[Any] = []
    if any(ch in d.get("sensors", {}) for ch in ("ais", "radar")):
        from workbench.sim.traffic_sensors import build_target_sensors

        sensors = list(build_target_sensors(d["sensors"], cl.tick, rng))
    kind = d.get("tracker", {}).get("type", "mtt" if sensors else "truth")
    tracker: Any = None
    if kind == "mtt":
        from observers.tracker import make_tracker

        tracker = make_tracker(dict(d.get("tracker", {"type": "mtt"})))
    elif kind == "truth":
        tracker = TruthTracker()
    cl.traffic = targets
    cl.traffic_runtime = TrafficRuntime(targets, sensors, tracker, kind, plant)


def without_traffic(scenario: Scenario) -> Scenario:
    """The scenario with its target ships, target sensors and tracker removed."""
    from workbench.sim.scenario import validate_scenario

    raw = copy.deepcopy(scenario.data)
    raw["ship"].pop("_family", None)
    for key in ("traffic", "traffic_random", "tracker"):
        raw.pop(key, None)
    for ch in ("ais", "radar"):
        raw.get("sensors", {}).pop(ch, None)
    src = f"{scenario.source or scenario.name} (without traffic)"
    data = validate_scenario(raw, src, scenario.plant_info, None, scenario.plant_scale)
    return Scenario(scenario.name, data["ship"]["_family"], scenario.description, data,
                    scenario.source, dict(scenario.overrides), scenario.plant_info,
                    plant_scale=scenario.plant_scale)


def _hold_estimates(log: RunLog) -> None:
    """Hold the ``est.*`` series between controller samples (forward fill, valid rows)."""
    for key, col in log.data.items():
        if key.startswith("est."):
            _ffill(col[: log.n_valid])


def _log_without_traffic(cl: ClosedLoop) -> RunLog:
    """The log of ``cl``'s scenario and seed without traffic (same parts as given)."""
    with pinned_threads({}):
        base = build(without_traffic(cl.scenario), cl.seed, cl.parts)
        log = new_log(base)
        _loop(base, log)
    _hold_estimates(log)
    return log


# ----------------------------------------------------------------------------- loop
def _state_limits(plant: Plant) -> tuple[Array, Array]:
    lo = np.array([s.lower for s in plant.STATES], dtype=float)
    hi = np.array([s.upper for s in plant.STATES], dtype=float)
    lo[~np.isfinite(lo)] = -1e12
    hi[~np.isfinite(hi)] = 1e12
    U = plant.service_speed
    vmax = 10.0 * U + 10.0
    rmax = 2.0 + 20.0 * U / plant.length
    for name, lim in (("u", vmax), ("v", vmax), ("r", rmax)):
        if name in plant.state_names:
            i = plant.state_index(name)
            lo[i], hi[i] = max(lo[i], -lim), min(hi[i], lim)
    return lo, hi


def _describe_state(plant: Plant, x: Array) -> str:
    return ", ".join(f"{n} = {v:.6g}" for n, v in zip(plant.state_names, x, strict=True))


class ExternalPolicy:
    """Marker for the controller slot: the commands come from outside the loop.

    With this object as ``ClosedLoop.controller``, :func:`ticks` hands each
    controller sample out as ``(t, estimate, reference)`` and takes the command
    dict back through ``send`` (an environment steps the loop one sample at a
    time, :mod:`workbench.gym`); :func:`execute` refuses it. ``diagnostics()``
    returns :attr:`diag` (set by the caller), logged as ``diag.<key>``.

    Parameters
    ----------
    commands : sequence of str
        Plant input names the caller commands.
    rate_hz : float or None
        Sample rate, Hz (None: the scenario's ``[controller] rate_hz``, else 10 Hz).
    """

    def __init__(self, commands: tuple[str, ...] | list[str], rate_hz: float | None = None
                 ) -> None:
        self.commands = tuple(commands)
        self.rate_hz = rate_hz
        self.diag: dict[str, float] = {}

    def step(self, t: float, estimate: Mapping[str, float], reference: Mapping[str, Any]
             ) -> dict[str, float]:
        """Never called: the commands are sent into :func:`ticks` (raises InputError)."""
        raise InputError("an ExternalPolicy controller is driven through engine.ticks(), "
                         "not called; use workbench.gym.ScenarioEnv")

    def diagnostics(self) -> dict[str, float]:
        """The caller's diagnostics of the last sample (:attr:`diag`)."""
        return self.diag


def _loop(cl: ClosedLoop, log: RunLog) -> tuple[str, str]:
    """Run the ticks; returns (status, message). Fills ``log`` and ``log.n_valid``."""
    if isinstance(cl.controller, ExternalPolicy):
        raise InputError("controller = ExternalPolicy: its commands come from outside the "
                         "loop; step it with engine.ticks() (workbench.gym.ScenarioEnv)")
    try:
        next(ticks(cl, log))
    except StopIteration as done:
        return done.value
    raise AssertionError("unreachable: the tick loop yields only to an ExternalPolicy")


def ticks(cl: ClosedLoop, log: RunLog) -> Any:
    """The tick loop as a generator (:func:`execute` runs it to its end).

    With an :class:`ExternalPolicy` in the controller slot it yields
    ``(t, estimate, reference)`` at each controller sample (finite estimates
    only) and expects the command dict (plant input names, SI) by ``send``; for
    any other controller it never yields. Its return value (``StopIteration.value``)
    is ``(status, message)``; ``log`` and ``log.n_valid`` are filled as it runs.

    The workbench's own parts (built by the scenario's factories) take a faster
    path with the same arithmetic in the same order: sensor readings as tuples of
    floats from the state as a list, readings, estimates, diagnostics and inputs
    written into the log in blocks (:class:`_Rows`), the actuators on plain floats,
    the cyclic garbage collector paused; objects given as parts (and an
    :class:`ExternalPolicy`) are called exactly as before, every row written as the
    tick runs. When every part is a built-in one whose law
    :mod:`workbench.sim.compiled_tick` covers (the heading PID on the direct observer,
    see :func:`~workbench.sim.compiled_tick.not_covered`), the ticks run in compiled
    chunks instead, with the same logs (``ClosedLoop.tick_path`` names the path taken);
    the LOS path follower on the GNSS/heading EKF runs one compiled call per tick
    (:mod:`workbench.sim.compiled_los`, with the same logs). Built-in parts handed in as
    objects take the compiled path too when they are exactly the built-in classes with
    nothing replaced on the instance (the modules' ``not_covered``), with the logs and
    the parts' end state of the object path.
    """
    plant, n, h = cl.plant, cl.n, cl.tick
    X, Uc, Ua, W = log.X, log.U_cmd, log.U_act, cl.env.W
    stepper = Stepper(plant)
    acts = cl.actuators
    lo, hi = _state_limits(plant)
    input_index = {nm: i for i, nm in enumerate(plant.input_names)}
    observer, controller = cl.observer, cl.controller
    external = isinstance(controller, ExternalPolicy)
    own_obs = cl.parts.get("observer") is None and _builtin(observer)
    own_ctl = cl.parts.get("controller") is None and _builtin(controller) and not external
    if not external:  # compiled code, when it covers the loop (built-in parts, built or given)
        from workbench.sim import compiled_los, compiled_tick

        done = compiled_tick.run(cl, log, _state_limits(plant))
        if done is None:
            done = compiled_los.run(cl, log, _state_limits(plant))
        if done is not None:
            cl.tick_path = "compiled"
            return done
    cl.tick_path = "fast" if own_obs and own_ctl else "objects"
    # readings as tuples of floats: only to the workbench's observers that take them
    tuple_z = own_obs and type(observer).__name__ in _TUPLE_OBSERVERS
    # delivery schedule: tick -> [(sensor, sample index, columns, channel, latency, fast)]
    deliveries: list[list[tuple[Any, ...]]] = [[] for _ in range(n + 1)]
    sinks: list[tuple[list[int], list[tuple[float, ...]], list[Array]]] = []  # readings held
    for s in cl.sensors:
        if len(s.names) == 1:
            cols = [log.new_series(f"meas.{s.channel}")]
        else:
            cols = [log.new_series(f"meas.{s.channel}.{c}") for c in s.names]
        read = s.read if type(s) in _LIST_SENSORS else None
        sink: tuple[list[int], list[tuple[float, ...]], list[Array]] = ([], [], cols)
        sinks.append(sink)
        for kd, j in s.delivery_ticks(n):
            deliveries[kd].append((s, j, cols, s.channel, s.latency, read, sink))
    consumed = set(getattr(observer, "measurements", ()))
    truth = "truth" in consumed
    nav = plant.nav_indices()
    nav_idx = np.array(list(nav.values()), dtype=np.int64)
    reset_for_run(observer, controller, plant.initial_estimate(cl.x0))
    ctl_diag = getattr(controller, "diagnostics", None)
    obs_diag = getattr(observer, "diagnostics", None)
    declared = frozenset(getattr(controller, "commands", None) or plant.input_names)
    report = cl.progress
    next_report = report.every if report is not None else n + 2
    est_cols: dict[str, Array] = {}
    diag_cols: dict[str, Array] = {}
    obs_cols: dict[str, Array] = {}
    # in blocks only when the loop runs to its end here (an external policy's caller
    # may stop stepping and finish the run without closing the generator)
    est_rows = _Rows(log, est_cols, "est.") if own_obs and not external else None
    obs_rows = _Rows(log, obs_cols, "obs.") if own_obs and not external else None
    diag_rows = _Rows(log, diag_cols, "diag.") if own_ctl else None
    reference = cl.reference
    psi_d = cl.psi_d.tolist() if cl.psi_d is not None else None
    queue: list[tuple[str, Any, float]] = []
    inputs_map = dict.fromkeys(plant.input_names, 0.0)
    predicts = not (own_obs and type(observer).__name__ == "DirectObserver")  # a no-op there
    obs_dt = cl.obs_period * h
    obs_p, ctl_p = cl.obs_period, cl.ctl_period
    X[0] = cl.x0
    Uc[0] = cl.u0
    bx, bu, bw, bh, xn = stepper.buffers
    step = stepper.evaluate
    bx[:] = X[0]
    bh[0] = h
    # a second buffer set of the same step function with the states swapped: the ticks
    # alternate between them, so the new state is never copied back into the input
    keep2, step2 = stepper.function.buffer()
    for i, arr in enumerate((xn, bu, bw, bh)):
        keep2.set_arg(i, memoryview(arr))
    keep2.set_res(0, memoryview(bx))
    steps = ((step, xn), (step2, bx))
    bits = np.ascontiguousarray(W).view(np.uint8).reshape(W.shape[0], W.shape[1] * 8)
    w_held = bool((bits == bits[:1]).all())  # one disturbance for the run, bit for bit
    if w_held:
        bw[:] = W[0]
    names = plant.input_names
    status, message = "ok", ""
    waves = cl.env.waves
    pose_idx = [nav[c] for c in ("x", "y", "psi", "u", "v") if c in nav] \
        if all(c in nav for c in ("x", "y", "psi", "u", "v")) else \
        [nav[c] for c in ("x", "y", "psi") if c in nav]
    # the true states as lists of floats (the sensors' latency buffer) and the
    # commands per tick as lists (the actuators' dead-time buffer): same values as X, Uc
    xrows: list[list[float]] = [X[0].tolist()]
    uc = Uc[0].tolist()
    ucrows: list[list[float]] = []
    uarows: list[list[float]] = []
    fast_acts = type(acts) is Actuators
    # the input log in one block at the end (an external policy's caller reads it as it fills)
    bulk = fast_acts and own_obs and own_ctl
    need_xk = cl.traffic_runtime is not None or truth or cl.env.waves is not None

    def flush_inputs() -> None:
        if bulk and uarows:
            Uc[: len(ucrows)] = ucrows
            Ua[: len(uarows)] = uarows
    k = 0
    checked = 0
    stage = "sensor"
    est: Any = None
    trt = cl.traffic_runtime
    # the own parts make no reference cycles per tick: the cyclic collector, which would
    # rescan the growing row lists, is paused during their loop (refcounting frees the rest)
    paused = bulk and gc.isenabled()
    if paused:
        gc.disable()
    try:
        for k in range(n + 1):
            t = k * h
            xk = X[k] if need_xk else None
            stage = "sensor"
            if k >= next_report:
                next_report = report.tick(k)
            # 1. sensor readings due now
            for s, j, cols, channel, lat, read, sink in deliveries[k]:
                ks = k - lat
                if read is not None:
                    zt = read(j, xrows[ks], ks)
                    if bulk:
                        sink[0].append(k)
                        sink[1].append(zt)
                    else:
                        for c, col in enumerate(cols):
                            col[k] = zt[c]
                    queue.append((channel, zt if tuple_z else np.array(zt), ks * h))
                else:
                    z = s.measure(j, X[ks], ks)
                    for c, col in enumerate(cols):
                        col[k] = z[c]
                    queue.append((channel, z.copy(), ks * h))
            if trt is not None:  # targets at tick k and their sensors' reports
                stage = "traffic"
                trt.sense(k, t, xk)
            # 2. observer
            if k % obs_p == 0:
                stage = "observer"
                if k > 0 and predicts:
                    inputs_map.update(zip(names, uarows[k - 1] if fast_acts else
                                          Ua[k - 1].tolist(), strict=True))
                    observer.predict(obs_dt, inputs_map)
                if truth:
                    observer.update("truth", xk[nav_idx], t)
                for ch, z, ts in queue:
                    if ch in consumed:
                        observer.update(ch, z, ts)
                queue.clear()
                if obs_diag is not None:
                    if obs_rows is not None:
                        obs_rows.add(obs_diag(), k)
                    else:
                        _record(log, obs_cols, "obs.", obs_diag(), k)
                if trt is not None:  # the tracker, on the own ship's estimate
                    stage = "traffic"
                    trt.track(k, t, observer.estimate(), xk)
            if trt is not None:
                trt.log_tracks(k)
            # 3. controller
            if controller is not None and k % ctl_p == 0:
                stage = "observer"
                est = observer.estimate()
                if est_rows is not None:
                    est_rows.add(est, k)
                else:
                    _record(log, est_cols, "est.", est, k)
                if psi_d is not None:
                    reference["psi_d"] = psi_d[k]
                if trt is not None:
                    reference["tracks"] = trt.tracks
                stage = "controller"
                if _finite_values(est):
                    cmd = (yield t, est, reference) if external else \
                        controller.step(t, est, reference)
                    plain = type(cmd) is dict and cmd.keys() <= declared
                    if plain:
                        for val in cmd.values():
                            if type(val) is not float:
                                plain = False
                                break
                    if not plain:
                        why = command_error(cmd, declared, cl.controller_type, t)
                        if why is not None:  # undeclared, boolean or non-numeric commands
                            log.n_valid = k
                            return "error", why
                    uc = uc.copy()
                    for key, val in cmd.items():
                        if not math.isfinite(val):
                            log.n_valid = k
                            return "error", (
                                f"controller {cl.controller_type!r} returned a non-finite command "
                                f"{key} = {val!r} at t = {t:.6g} s")
                        uc[input_index[key]] = val
                    if ctl_diag is not None:
                        if diag_rows is not None:
                            diag_rows.add(ctl_diag(), k)
                        else:
                            _record(log, diag_cols, "diag.", ctl_diag(), k)
                else:  # one bad estimate never reaches the controller: hold the last command
                    log.held_ticks.append(k)
            ucrows.append(uc)  # held between samples
            # 4. actuators
            if fast_acts:
                ua = acts.update_rows(k, ucrows)
                uarows.append(ua)
                if not bulk:
                    Uc[k] = uc
                    Ua[k] = ua
            else:
                Uc[k] = uc
                acts.update(k, Uc, Ua[k])
                ua = Ua[k]
            if k == n:
                break
            # 5. plant (the step function's buffers carry the state: X[k] is in the input)
            bu[:] = ua
            if waves is not None:  # drift loads at the ship's pose (wave-frequency record)
                waves.apply(k, xk[pose_idx], W[k])
                bw[:] = W[k]
            elif not w_held:
                bw[:] = W[k]
            evaluate, xnew = steps[k & 1]
            evaluate()
            X[k + 1] = xnew
            if trt is not None:
                stage = "traffic"
                trt.advance(k, t, xk)
            # 6. divergence: NaN/inf every tick (one sum), state bounds every 10 ticks
            xl = xnew.tolist()
            xrows.append(xl)
            sx = sum(xl)
            if sx - sx != 0.0 or k % 10 == 9 or k == n - 1:
                bad_row = _first_bad(X, checked, k + 2, lo, hi)
                checked = k + 2
                if bad_row is not None:
                    flush_inputs()
                    Ua[k + 1], Uc[k + 1] = Ua[k], Uc[k]
                    log.n_valid = bad_row + 1
                    return "diverged", _diverged_message(plant, X, Ua, Uc, bad_row, h, lo, hi)
    except Exception as exc:  # a component's failure is reported with the run time
        kind = {"controller": cl.controller_type, "observer": cl.observer_type,
                "traffic": "target ships"}.get(stage, "")
        log.n_valid = k
        why = f"{stage} {kind!r} raised {type(exc).__name__}: {exc} at t = {k * h:.6g} s"
        return "error", why + _missing_estimate_hint(cl, stage, exc, est)
    finally:
        if paused:
            gc.enable()
        for rows in (est_rows, obs_rows, diag_rows):
            if rows is not None:
                rows.flush()
        flush_inputs()
        for at, vals, cols in sinks:
            if vals:
                idx, block = np.array(at, dtype=np.int64), np.array(vals, dtype=float)
                for c, col in enumerate(cols):
                    col[idx] = block[:, c]
    log.n_valid = n + 1
    return status, message


#: observers of the workbench whose ``update`` takes a reading as any sequence of floats
_TUPLE_OBSERVERS = frozenset({"DirectObserver", "PassiveDPObserver", "GNSSHeadingObserver",
                              "GNSSEKF", "HeadingEKF"})
#: sensors whose :meth:`~workbench.sim.sensors.Sensor.read` takes the state as a list
_LIST_SENSORS = frozenset({GnssSensor, HeadingSensor, RotSensor, LogSensor, WindSensor,
                           RollSensor})


def _builtin(part: Any) -> bool:
    """Whether ``part`` is one of the workbench's own controllers or observers."""
    return part is not None and type(part).__module__.split(".")[0] in ("controllers",
                                                                        "observers")


def _finite_values(values: Mapping[str, float]) -> bool:
    """All values finite (one sum: a NaN or infinity makes it NaN or infinite; an
    overflowing sum of finite values falls back to the value-by-value test)."""
    try:
        s = sum(values.values())
        if s - s == 0.0:
            return True
    except TypeError:
        pass
    return all(math.isfinite(v) for v in values.values())


class _Rows:
    """Named values of the workbench's own parts, one row per call, written into the log
    in blocks (same columns, created in the same order, as :func:`_record` makes)."""

    __slots__ = ("log", "cols", "prefix", "keys", "targets", "ticks", "rows")

    def __init__(self, log: RunLog, cols: dict[str, Array], prefix: str) -> None:
        self.log, self.cols, self.prefix = log, cols, prefix
        self.keys: tuple[str, ...] | None = None
        self.targets: list[Array] = []
        self.ticks: list[int] = []
        self.rows: list[tuple[float, ...]] = []

    def add(self, values: Mapping[str, float], k: int) -> None:
        """Row ``k`` of ``values`` (held until :meth:`flush`)."""
        keys = tuple(values)
        if keys != self.keys:
            self.flush()
            self.keys = keys
            self.targets = []
            for key in keys:
                col = self.cols.get(key)
                if col is None:
                    col = self.cols[key] = self.log.new_series(self.prefix + key)
                self.targets.append(col)
        self.ticks.append(k)
        self.rows.append(tuple(values.values()))

    def flush(self) -> None:
        """Write the held rows into their columns."""
        if not self.rows:
            return
        idx = np.array(self.ticks, dtype=np.int64)
        block = np.array(self.rows, dtype=float)
        for c, col in enumerate(self.targets):
            col[idx] = block[:, c]
        self.ticks.clear()
        self.rows.clear()


def _fault_counts(cl: ClosedLoop, log: RunLog) -> dict[str, float | bool]:
    """Counts of the faults the loop survived: measurements the observer rejected as
    non-finite or gated as outliers, controller samples held on a non-finite estimate."""
    out: dict[str, float | bool] = {"controller_held_samples": len(log.held_ticks)}
    obs_diag = getattr(cl.observer, "diagnostics", None)  # optional in the protocol
    diag = obs_diag() if obs_diag is not None and log.n_valid > 0 else {}
    for key in ("meas_rejected_nonfinite", "meas_gated"):
        if key in diag:
            out[key] = int(diag[key])
    return out


def _record(log: RunLog, cols: dict[str, Array], prefix: str, values: Mapping[str, float],
            k: int) -> None:
    """Write ``values`` into row ``k`` of the series ``prefix + key`` (created when new)."""
    for key, val in values.items():
        col = cols.get(key)
        if col is None:
            col = cols[key] = log.new_series(prefix + key)
        col[k] = val


def _first_bad(X: Array, a: int, b: int, lo: Array, hi: Array) -> int | None:
    """First row in ``X[a:b]`` outside ``[lo, hi]`` or not finite (NaN fails both tests)."""
    block = X[a:b]
    good = ((block >= lo) & (block <= hi)).all(axis=1)
    if good.all():
        return None
    return a + int(np.argmin(good))


def _missing_estimate_hint(cl: ClosedLoop, stage: str, exc: Exception, est: Any) -> str:
    """What a controller's ``KeyError`` on an estimate key means: the observer gave no
    such estimate (typically a sensor it needs is missing from the scenario)."""
    if stage != "controller" or not isinstance(exc, KeyError) or not exc.args \
            or not isinstance(est, Mapping) or exc.args[0] in est:
        return ""
    held = ", ".join(str(key) for key in est) or "nothing"
    return (f"; the observer {cl.observer_type!r} gave no estimate {exc.args[0]!r} (it holds "
            f"{held}): does the scenario have the sensors it needs ([sensors])?")


def _diverged_message(plant: Plant, X: Array, Ua: Array, Uc: Array, row: int, h: float,
                      lo: Array, hi: Array) -> str:
    xn = X[row]
    bad = np.flatnonzero(~((xn >= lo) & (xn <= hi)))
    names = plant.input_names
    prev = max(row - 1, 0)
    return (
        f"diverged at t = {row * h:.6g} s: state {', '.join(plant.state_names[i] for i in bad)} "
        "non-finite or unphysical (bounds "
        + ", ".join(f"[{lo[i]:.3g}, {hi[i]:.3g}]" for i in bad)
        + f"); state: {_describe_state(plant, xn)}; last inputs (actual): "
        + ", ".join(f"{nm} = {v:.6g}" for nm, v in zip(names, Ua[prev], strict=True))
        + "; commanded: "
        + ", ".join(f"{nm} = {v:.6g}" for nm, v in zip(names, Uc[prev], strict=True))
    )


def new_log(cl: ClosedLoop) -> RunLog:
    """An empty, preallocated log of a built loop (NaN rows; filled tick by tick)."""
    plant, n = cl.plant, cl.n
    t = np.arange(n + 1) * cl.tick
    log = RunLog(
        t=t,
        X=np.full((n + 1, plant.nx), np.nan),
        U_cmd=np.full((n + 1, plant.nu), np.nan),
        U_act=np.full((n + 1, plant.nu), np.nan),
        W=cl.env.W,
        data={},
        state_names=plant.state_names,
        input_names=plant.input_names,
        disturbance_names=plant.disturbance_names,
    )
    log.data["env.wind_speed"] = cl.env.wind_speed
    log.data["env.wind_dir"] = cl.env.wind_dir
    log.data["env.current_speed"] = cl.env.current_speed
    log.data["env.current_dir"] = cl.env.current_dir
    if cl.psi_d is not None:
        log.data["ref.psi_d"] = cl.psi_d
    if cl.env.waves is not None:
        for key, arr in cl.env.waves.records.items():
            log.data[f"env.wave_{key}"] = arr
    if cl.traffic_runtime is not None:
        cl.traffic_runtime.start(log)
    return log


def run_context(cl: ClosedLoop, log: RunLog, status: str = "ok") -> RunContext:
    """The :class:`~workbench.sim.metrics.context.RunContext` of a run of ``cl``: the
    plant that ran, the limits its actuators applied, its reference and traffic, and
    ``status``, how its tick loop ended."""
    rerun = None
    if cl.traffic:
        def rerun() -> RunLog:
            return _log_without_traffic(cl)
    return context_from(log, cl.scenario, cl.plant, cl.actuators, cl.reference,
                        tuple(tg.info for tg in cl.traffic), rerun, status)


def compute_metrics(ctx: RunContext) -> dict[str, float | bool]:
    """Metrics of every set in ``[metrics].sets`` (``basic`` always first), each
    called as ``fn(ctx)``."""
    sets = ["basic"] + [s for s in ctx.options.get("sets", []) if s != "basic"]
    out: dict[str, float | bool] = {}
    for name in sets:
        fn = resolve(METRICS, "metrics.sets entry", name)
        out.update(fn(ctx))
    return out


def run(scenario: Scenario | str, seed: int | None = None, out: str | Path | None = None,
        plot: bool = False, parts: Mapping[str, Any] | None = None,
        progress: bool | None = False, *, out_dir: str | Path | None = None) -> RunResult:
    """Run one scenario in closed loop.

    Parameters
    ----------
    scenario : Scenario or str
        A scenario, a built-in name or a TOML path.
    seed : int, optional
        Seed of the run's generator (default ``[scenario].seed``).
    out : str or Path, optional
        Write the results there (:mod:`workbench.sim.results`), partial runs too
        (the keyword of :func:`workbench.run` too).
    plot : bool
        Also write plots to ``out`` (requires ``out``).
    parts : mapping, optional
        Objects replacing the scenario's plant, controller or observer (see :func:`build`).
    progress : bool or None
        Progress bar of the simulated time (``tqdm.auto``); None: on a terminal
        or in Jupyter when the run is long (see :mod:`workbench.progress`).
    out_dir : str or Path, optional
        Deprecated alias of ``out`` (a DeprecationWarning; still honoured).

    Returns
    -------
    RunResult
        Same scenario and seed give bit-identical logs and metrics (unless a
        component caps its work by wall time: then ``reproducible`` is False).
    """
    if out_dir is not None:
        if out is not None:
            raise InputError(f"out = {str(out)!r} and out_dir = {str(out_dir)!r}: give only "
                             "out (out_dir is its deprecated alias)")
        warnings.warn("run(out_dir=...) is deprecated: use out=... (as workbench.run does)",
                      DeprecationWarning, stacklevel=2)
        out = out_dir
    out_dir = out
    _check_outputs(out_dir, plot)
    t0 = time.perf_counter()
    threads: dict[str, Any] = {}
    with pinned_threads(threads):  # BLAS/OpenMP pools: one thread, on every executor
        cl = build(scenario, seed, parts)
    return execute(cl, out_dir, plot, progress, threads=threads, started=t0)


def _check_outputs(out_dir: str | Path | None, plot: bool) -> None:
    if plot and out_dir is None:
        raise InputError("plot = True needs out_dir (where to write the plots)")
    if out_dir is not None:  # before the simulation, not after it
        from workbench.outputs import check_output_dir

        check_output_dir(out_dir, "out_dir")


def execute(cl: ClosedLoop, out_dir: str | Path | None = None, plot: bool = False,
            progress: bool | None = False, *, log: RunLog | None = None,
            threads: dict[str, Any] | None = None, started: float | None = None) -> RunResult:
    """Run a built closed loop to its end: the tick loop, metrics, result files.

    :func:`run` is :func:`build` followed by this. A caller that replaces parts of
    the built loop (an external controller in the controller's slot, a tap in the
    observer's) runs it here and gets the same result, metrics and files as a
    :func:`run` would.

    Parameters
    ----------
    cl : ClosedLoop
        From :func:`build`; run once (the log is new, the parts keep their state).
    out_dir : str or Path, optional
        Write the results there, as :func:`run` does.
    plot : bool
        Also write plots to ``out_dir``.
    progress : bool or None
        Progress bar of the simulated time, as in :func:`run`.
    log : RunLog, optional
        The run's log, made beforehand by :func:`new_log` when a replaced part must
        read it as it fills (default: a new one).
    threads : dict, optional
        Filled with the native thread pools of the run (``RunResult.threads``).
    started : float, optional
        ``time.perf_counter()`` when building began (for ``setup_s``).

    Returns
    -------
    RunResult
    """
    from workbench.progress import TickProgress

    _check_outputs(out_dir, plot)
    threads = {} if threads is None else threads
    t0 = time.perf_counter() if started is None else started
    with pinned_threads(threads):  # pools the components loaded
        log = new_log(cl) if log is None else log
        Stepper(cl.plant)  # compile outside the timed loop
        from workbench.sim import compiled_los, compiled_tick

        if not compiled_tick.prepare(cl):
            compiled_los.prepare(cl)
        cl.progress = TickProgress.maybe(progress, cl.n, cl.tick, cl.scenario.name)
        t1 = time.perf_counter()
        try:
            status, message = _loop(cl, log)
        finally:
            if cl.progress is not None:
                cl.progress.close(log.n_valid)
        wall = time.perf_counter() - t1
    res = finish(cl, log, status, message, wall=wall, setup_s=t1 - t0, threads=threads)
    if out_dir is not None:
        from workbench.sim.save import save_result

        def draw() -> list[Any]:
            from workbench.plots.run import plot_run

            return plot_run(res, cl.plant, out_dir, cl.scenario)

        finish_files(res, out_dir, plot, lambda: save_result(res, out_dir, cl.scenario), draw)
    return res


def finish(cl: ClosedLoop, log: RunLog, status: str, message: str, *, wall: float = 0.0,
           setup_s: float = 0.0, threads: dict[str, Any] | None = None) -> RunResult:
    """The result of a loop whose ticks have run (:func:`execute`'s; an environment's).

    Estimates are held between controller samples, then the metrics of the
    scenario's sets and the fault counts are computed on ``log``, each guarded
    (:func:`workbench.sim.aftermath.finish_metrics`: a part that fails after the
    simulation makes the run an ``error`` naming it, and keeps the rest).

    Parameters
    ----------
    cl : ClosedLoop
        The loop that ran.
    log : RunLog
        Its log (``n_valid`` rows).
    status, message : str
        From the tick loop.
    wall : float
        Wall time of the tick loop, s.
    setup_s : float
        Wall time of building, s.
    threads : dict, optional
        The native thread pools of the run.

    Returns
    -------
    RunResult
    """
    _hold_estimates(log)
    sim = max(0, log.n_valid - 1) * cl.tick
    metrics, status, message = finish_metrics(run_context(cl, log, status), status, message,
                                              lambda: _fault_counts(cl, log))
    res = RunResult(
        scenario=cl.scenario.name,
        seed=cl.seed,
        plant_model=cl.scenario.plant_model,
        duration_s=sim,
        wall_s=wall,
        real_time_factor=sim / wall if wall > 0 else math.inf,
        metrics=metrics,
        status=status,
        message=message,
        log=log,
        setup_s=setup_s,
        plant=cl.plant,
        source=cl.scenario,
        threads={} if threads is None else threads,
        reproducible=all(bool(getattr(c, "reproducible", True))
                         for c in (cl.controller, cl.observer) if c is not None),
        traffic=cl.traffic_runtime.info() if cl.traffic_runtime is not None else [],
        settings=effective_settings(cl.scenario, cl.plant),
    )
    return res
