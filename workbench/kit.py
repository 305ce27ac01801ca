"""The design kit of ``import workbench as wb``: analysis, manoeuvres, data, waves, berthing.

Each function here is public (listed in :data:`workbench.__all__`, documented in
``docs/api.md``) and forwards to the module that implements it, imported on first
call, so the notebooks, the README and ``docs/`` need only ``workbench``. SI units
and radians at every boundary (degrees only where a name says ``_deg``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import control
    from matplotlib.figure import Figure
    from numpy.typing import ArrayLike, NDArray

    from controllers.autopilot import HeadingAutopilot
    from controllers.pid import PIDGains, PIDStructure
    from plants.core import Plant
    from plants.embedded import EmbeddedModel
    from plants.geometry import Quay
    from workbench.data.fit import FitResult
    from workbench.data.identify import IdentifiedModel
    from workbench.data.records import Record
    from workbench.data.replay import ReplayResult
    from workbench.design.linearize import CourseStability, OperatingPoint
    from workbench.design.maneuvers import ManeuverResult
    from workbench.sim.engine import ClosedLoop
    from workbench.sim.scenario import Scenario

    LTI = control.TransferFunction | control.StateSpace

__all__ = [
    "bode", "margins", "pole_placement", "design_autopilot", "heading_loop", "loop_transfer",
    "closed_loop", "heading_step_prediction", "step_peak", "course_stability",
    "dynamic_states", "turning_circle", "zigzag", "crash_stop", "imo_criteria",
    "capability", "plot_capability", "requirements", "build", "read_record", "read_records",
    "shared_data_dir", "synthetic_record", "identify", "fit", "free_parameters",
    "default_bounds", "write_ship_file", "plot_correlations", "plot_window_errors",
    "replay", "estimate_record", "ekf_records", "tune_gnss_ekf", "score_gnss_ekf",
    "fit_berthing_model", "score_along_trajectories", "berth_geometry", "clearance_series",
    "outline_at", "jonswap", "pierson_moskowitz", "peak_period", "spectral_moment",
]

# ------------------------------------------------------------------------ linear analysis


def bode(L: LTI, omega: ArrayLike | None = None) -> dict[str, NDArray[Any]]:
    """Frequency response of a SISO loop, phase unwrapped (continuous in frequency).

    Parameters
    ----------
    L : control.TransferFunction or control.StateSpace
        The loop (or any SISO system).
    omega : array_like, optional
        Frequencies, rad/s (default: a log grid around the crossover).

    Returns
    -------
    dict
        ``omega`` (rad/s), ``mag`` (absolute), ``mag_db`` (dB), ``phase_deg`` (deg,
        unwrapped: no jump of 360 deg between neighbouring frequencies).

    Examples
    --------
    An integrator has -90 deg and unit gain at 1 rad/s:

    >>> import numpy as np, control, workbench as wb
    >>> b = wb.bode(control.tf([1.0], [1.0, 0.0]), np.array([0.1, 1.0, 10.0]))
    >>> [round(float(v), 6) for v in b["mag_db"]], [round(float(v), 6) for v in b["phase_deg"]]
    ([20.0, 0.0, -20.0], [-90.0, -90.0, -90.0])
    """
    from workbench.design.analysis import bode_data

    return bode_data(L, omega)


def margins(L: LTI) -> dict[str, float]:
    """Gain, phase and delay margins of a loop transfer ``L`` (negative feedback).

    Parameters
    ----------
    L : control.TransferFunction or control.StateSpace
        The open loop, for example :func:`heading_loop`.

    Returns
    -------
    dict
        ``gain_margin`` (absolute), ``gain_margin_db`` (dB), ``phase_margin_deg``
        (deg), ``w_gain_crossover``, ``w_phase_crossover`` (rad/s) and
        ``closed_loop_stable``.

    Examples
    --------
    The loop 1/s crosses 0 dB at 1 rad/s with 90 deg of phase margin:

    >>> import control, workbench as wb
    >>> m = wb.margins(control.tf([1.0], [1.0, 0.0]))
    >>> round(m["phase_margin_deg"], 6), round(m["w_gain_crossover"], 6), m["closed_loop_stable"]
    (90.0, 1.0, True)
    """
    from workbench.design.analysis import margins as _margins

    return _margins(L)


def pole_placement(K: float, T: float, wn: float, zeta: float = 1.0,
                   **options: Any) -> PIDGains:
    """PID gains placing the poles of a first-order Nomoto loop (course-unstable too).

    Parameters
    ----------
    K : float
        Nomoto gain, 1/s (negative for a course-unstable ship).
    T : float
        Nomoto time constant, s (negative for a course-unstable ship).
    wn : float
        Closed-loop natural frequency, rad/s.
    zeta : float
        Relative damping.
    **options
        ``integral``, ``integral_ratio``, ``exact`` ... of
        :func:`controllers.pid.pole_placement`.

    Returns
    -------
    PIDGains
        ``Kp`` (rad/rad), ``Kd`` (s), ``Ki`` (1/s) with the model they were placed on.

    Examples
    --------
    The proportional gain of Fossen's rule, Kp = T wn^2 / K:

    >>> import workbench as wb
    >>> g = wb.pole_placement(0.1, 50.0, wn=0.05, zeta=1.0)
    >>> round(g.Kp, 6)
    1.25
    """
    from controllers.pid import pole_placement as _pp

    return _pp(K, T, wn, zeta, **options)


def design_autopilot(plant: Plant, *, wn: float = 0.05, zeta: float = 1.0,
                     speed: float | None = None, kink: str = "average", fit: str = "wn",
                     **options: Any) -> HeadingAutopilot:
    """A heading autopilot designed on the plant's own Nomoto model by pole placement.

    The plant is linearised at the straight run (:func:`workbench.nomoto`, with the
    kink policy given), reduced to the first-order model matched at ``wn``, and the
    PID gains placed (:func:`pole_placement`); the rudder limit is the ship's.

    Parameters
    ----------
    plant : Plant
        With a rudder input ``delta`` and a yaw rate ``r``.
    wn : float
        Closed-loop natural frequency, rad/s.
    zeta : float
        Relative damping.
    speed : float, optional
        Straight-run speed, m/s (default the service speed).
    kink : str
        ``"average"``, ``"starboard"``, ``"port"`` or ``"exact"``.
    fit : str
        ``"wn"`` (first order matched at ``wn``) or ``"low-frequency"``.
    **options
        Further arguments of :class:`controllers.autopilot.HeadingAutopilot`
        (``reference_wn``, ``feedforward``, ``integral_band`` ...).

    Returns
    -------
    HeadingAutopilot
        A controller object for :func:`workbench.run`; ``.structure`` for the loop
        analysis (:func:`heading_loop`).

    Examples
    --------
    >>> import workbench as wb
    >>> ship = wb.load_ship("cargo-nomoto2")
    >>> ap = wb.design_autopilot(ship, wn=0.05)
    >>> ap.commands, ap.gains.Kp > 0
    (('delta',), True)
    """
    from controllers.autopilot import HeadingAutopilot
    from workbench.design.nomoto import nomoto_source

    K, T, _ = nomoto_source(plant, speed, kink, fit)(wn)
    options.setdefault("delta_max", float(plant.rudder_limit))
    return HeadingAutopilot(K=K, T=T, wn=wn, zeta=zeta, **options)


def heading_loop(G_r: Any, structure: PIDStructure, **options: Any) -> control.StateSpace:
    """The heading loop as implemented: rudder-to-yaw-rate model and the PID structure.

    Parameters
    ----------
    G_r : control.StateSpace or control.TransferFunction
        Rudder (rad) to yaw rate (rad/s), e.g. :func:`workbench.linearize` with
        ``states=wb.dynamic_states(plant), inputs=["delta"], outputs=["r"]``.
    structure : PIDStructure
        A controller's ``.structure`` (derivative filter, feed-forward ...).
    **options
        ``rudder_lag`` (s), ``dead_time`` (s), ``pade_order``.

    Returns
    -------
    control.StateSpace
        The open loop from heading error to heading, for :func:`margins`, :func:`bode`.

    Examples
    --------
    >>> import workbench as wb
    >>> ship = wb.load_ship("cargo-nomoto2")
    >>> G = wb.linearize(ship, wb.straight_run(ship), states=wb.dynamic_states(ship),
    ...                  inputs=["delta"], outputs=["r"])
    >>> L = wb.heading_loop(G, wb.design_autopilot(ship, wn=0.05).structure)
    >>> wb.margins(L)["phase_margin_deg"] > 30
    True
    """
    from workbench.design.analysis import heading_loop as _hl

    return _hl(G_r, structure, **options)


def loop_transfer(G_r: LTI, gains: PIDGains, Tf: float = 0.0) -> control.TransferFunction:
    """The textbook loop ``PID(s) G_r(s) / s`` of ideal PID gains (no implementation details).

    Parameters
    ----------
    G_r : control.TransferFunction or control.StateSpace
        Rudder (rad) to yaw rate (rad/s).
    gains : PIDGains
        ``Kp``, ``Kd`` (s), ``Ki`` (1/s).
    Tf : float
        Derivative filter time constant, s (0: none).

    Returns
    -------
    control.TransferFunction

    Examples
    --------
    >>> import control, workbench as wb
    >>> L = wb.loop_transfer(control.tf([0.1], [50.0, 1.0]), wb.pole_placement(0.1, 50.0, 0.05))
    >>> L.ninputs, L.noutputs
    (1, 1)
    """
    from workbench.design.analysis import loop_transfer as _lt

    return _lt(G_r, gains, Tf)


def closed_loop(L: control.TransferFunction) -> control.TransferFunction:
    """The unity-feedback closed loop ``L / (1 + L)``.

    Parameters
    ----------
    L : control.TransferFunction
        Open loop.

    Returns
    -------
    control.TransferFunction

    Examples
    --------
    >>> import control, workbench as wb
    >>> T = wb.closed_loop(control.tf([1.0], [1.0, 0.0]))  # 1/(s + 1)
    >>> round(float(control.dcgain(T)), 9)
    1.0
    """
    from workbench.design.analysis import closed_loop as _cl

    return _cl(L)


def heading_step_prediction(plant: Plant, structure: PIDStructure, amplitude: float,
                            t: ArrayLike, **options: Any) -> dict[str, Any]:
    """The linear prediction of a heading set-point step on the plant's own model.

    Parameters
    ----------
    plant : Plant
        The ship.
    structure : PIDStructure
        The controller's ``.structure``.
    amplitude : float
        Step, rad.
    t : array_like
        Times after the step, s.
    **options
        ``op``, ``kink``, ``discrete``, ``rudder_lag``, ``dead_time`` of
        :func:`workbench.design.analysis.heading_step_prediction`.

    Returns
    -------
    dict
        ``t`` (s), ``psi`` (rad), ``r`` (rad/s), ``delta`` (rad), ``kink``,
        ``closed_loop``, ``within_limits``.

    Examples
    --------
    >>> import math, numpy as np, workbench as wb
    >>> ship = wb.load_ship("cargo-nomoto2")
    >>> ap = wb.design_autopilot(ship, wn=0.05)
    >>> t = np.linspace(0.0, 600.0, 601)
    >>> p = wb.heading_step_prediction(ship, ap.structure, math.radians(10.0), t)
    >>> abs(math.degrees(float(p["psi"][-1])) - 10.0) < 0.1  # settles on the set-point
    True
    """
    from workbench.design.analysis import heading_step_prediction as _hsp

    return _hsp(plant, structure, amplitude, t, **options)


def step_peak(t: ArrayLike, y: ArrayLike, target: float) -> dict[str, float]:
    """Peak time, peak value and overshoot of a step response.

    Parameters
    ----------
    t : array_like
        Times, s.
    y : array_like
        Response.
    target : float
        The set-point (same unit as ``y``).

    Returns
    -------
    dict
        ``peak_time`` (s), ``peak``, ``overshoot`` (unit of ``y``) and
        ``overshoot_fraction`` (of ``target``).

    Examples
    --------
    >>> import workbench as wb
    >>> s = wb.step_peak([0.0, 1.0, 2.0, 3.0], [0.0, 1.1, 1.0, 1.0], 1.0)
    >>> s["peak_time"], round(s["overshoot_fraction"], 6)
    (1.0, 0.1)
    """
    from workbench.design.analysis import step_peak as _sp

    return _sp(t, y, target)


def course_stability(plant: Plant, op: OperatingPoint | None = None) -> CourseStability:
    """Straight-line (course) stability of the plant at ``op`` (sway-yaw eigenvalues).

    Parameters
    ----------
    plant : Plant
        The ship.
    op : OperatingPoint, optional
        Default the straight run at the service speed.

    Returns
    -------
    CourseStability
        ``stable`` and the stability index (Clarke's C), the eigenvalues.

    Examples
    --------
    The Nomoto cargo ship (Astrom and Kallstrom 1976) is course stable:

    >>> import workbench as wb
    >>> wb.course_stability(wb.load_ship("cargo-nomoto2")).stable
    True
    """
    from workbench.design.linearize import course_stability as _cs

    return _cs(plant, op)


def dynamic_states(plant: Plant) -> list[str]:
    """The plant's states without the pose (``x``, ``y``, ``psi``): those of a rudder-to-r model.

    Parameters
    ----------
    plant : Plant
        The ship.

    Returns
    -------
    list of str

    Examples
    --------
    >>> import workbench as wb
    >>> wb.dynamic_states(wb.load_ship("kvlcc2"))
    ['u', 'v', 'r']
    """
    from workbench.design.linearize import dynamic_states as _ds

    return _ds(plant)


# ------------------------------------------------------------------------ manoeuvres


def turning_circle(plant: Plant, rudder: float, speed: float | None = None,
                   **options: Any) -> ManeuverResult:
    """The turning-circle test (IMO MSC.137(76)): advance, transfer, tactical diameter.

    Parameters
    ----------
    plant : Plant
        The ship.
    rudder : float
        Rudder angle, rad (positive to starboard).
    speed : float, optional
        Approach speed, m/s (default service speed).
    **options
        ``h``, ``max_heading_change``, ``max_time``, ``step_tolerance`` of
        :func:`workbench.design.maneuvers.turning_circle` (without ``h`` the step
        is chosen by accuracy; ``.settings`` reports it and its error estimate).

    Returns
    -------
    ManeuverResult
        ``.metrics`` (``advance_L``, ``tactical_diameter_L`` ...), ``.log``.

    Examples
    --------
    >>> import math, workbench as wb
    >>> tc = wb.turning_circle(wb.load_ship("kvlcc2"), math.radians(35.0))
    >>> 2.0 < tc.metrics["advance_L"] < 4.5
    True
    """
    from workbench.design.maneuvers import turning_circle as _tc

    return _tc(plant, rudder, speed, **options)


def zigzag(plant: Plant, angle: float, speed: float | None = None,
           **options: Any) -> ManeuverResult:
    """The zig-zag test (IMO MSC.137(76)): overshoots, initial turning, period.

    Parameters
    ----------
    plant : Plant
        The ship.
    angle : float
        Rudder angle, rad (the heading angle is the same unless given).
    speed : float, optional
        Approach speed, m/s.
    **options
        ``heading_angle`` (rad), ``h``, ``executes``, ``max_time``, ``step_tolerance``
        (without ``h`` the step is chosen by accuracy).

    Returns
    -------
    ManeuverResult
        ``.metrics`` (``first_overshoot_deg``, ``second_overshoot_deg`` ...), ``.log``.

    Examples
    --------
    >>> import math, workbench as wb
    >>> z = wb.zigzag(wb.load_ship("kvlcc2"), math.radians(10.0))
    >>> 0.0 < z.metrics["first_overshoot_deg"] < 20.0
    True
    """
    from workbench.design.maneuvers import zigzag as _zz

    return _zz(plant, angle, speed=speed, **options)


def crash_stop(plant: Plant, speed: float | None = None, **options: Any) -> ManeuverResult:
    """The crash-stop test: full astern from the approach speed; track and head reach.

    Parameters
    ----------
    plant : Plant
        A ship with a propeller (input ``n``).
    speed : float, optional
        Approach speed, m/s.
    **options
        ``astern_rps``, ``h``, ``rpm_rate``, ``max_time``, ``stop_speed``,
        ``step_tolerance`` (without ``h`` the step is chosen by accuracy).

    Returns
    -------
    ManeuverResult
        ``.metrics`` (``track_reach_L``, ``head_reach_L``, ``time_to_stop_s`` ...), ``.log``.

    Examples
    --------
    >>> import workbench as wb
    >>> cs = wb.crash_stop(wb.load_ship("kvlcc2"))
    >>> cs.metrics["stopped"], cs.metrics["track_reach_L"] < 15.0
    (True, True)
    """
    from workbench.design.maneuvers import crash_stop as _cs

    return _cs(plant, speed, **options)


def imo_criteria(plant: Plant, speed: float | None = None) -> list[dict[str, Any]]:
    """The IMO MSC.137(76) manoeuvring criteria as a verdict table (turning, zig-zag, stop).

    Parameters
    ----------
    plant : Plant
        A ship with a rudder (``delta``); the stopping criterion needs a propeller.
    speed : float, optional
        Test speed, m/s (default the service speed).

    Returns
    -------
    list of dict
        ``criterion``, ``value``, ``limit``, ``unit`` (``L`` or ``deg``), ``verdict``
        (``pass``/``fail``).

    Examples
    --------
    >>> import workbench as wb
    >>> rows = wb.imo_criteria(wb.load_ship("kvlcc2"))
    >>> rows[0]["criterion"], rows[0]["limit"], rows[0]["verdict"]
    ('turning: advance', 4.5, 'pass')
    """
    from workbench.design.maneuvers import imo_criteria as _imo

    return _imo(plant, speed)


def capability(plant: Plant, step_deg: float = 10.0, current_speed: float = 0.5,
               **options: Any) -> dict[str, Any]:
    """DP capability: the limiting mean wind speed per direction (IMCA M 140 style).

    Parameters
    ----------
    plant : Plant
        A DP vessel with thrusters.
    step_deg : float
        Direction step, deg.
    current_speed : float
        Collinear current, m/s.
    **options
        ``thrust_fraction``, ``wind_max`` (m/s).

    Returns
    -------
    dict
        ``directions_deg``, ``wind_speed_max_m_s`` (limiting mean wind; ``wind_max``
        where the search cap is reached: ``limiting_dof`` is then ``"none"``),
        ``limiting_dof`` and the settings.

    Examples
    --------
    >>> import workbench as wb
    >>> cap = wb.capability(wb.load_ship("supply-dp"), step_deg=90.0)
    >>> cap["directions_deg"], cap["limiting_dof"][1]  # beam wind limits the sway thrust
    ([0.0, 90.0, 180.0, 270.0], 'Y')
    """
    from workbench.design.capability import capability as _cap

    return _cap(plant, step_deg, current_speed, **options)


def plot_capability(result: Mapping[str, Any], path: str | os.PathLike[str] | None = None,
                    ) -> Figure:
    """The polar DP capability plot of :func:`capability` (a file only when ``path`` is given).

    Parameters
    ----------
    result : mapping
        :func:`capability`'s result.
    path : path, optional
        PNG/SVG/PDF to write.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    The limit curve is the result's wind speeds, bow up, closed at the first direction:

    >>> import workbench as wb
    >>> cap = wb.capability(wb.load_ship("supply-dp"), step_deg=90.0)
    >>> line = wb.plot_capability(cap).axes[0].lines[0]
    >>> list(line.get_ydata()) == cap["wind_speed_max_m_s"] + cap["wind_speed_max_m_s"][:1]
    True
    >>> [round(float(a), 6) for a in line.get_xdata()]  # 0, 90, 180, 270 and 0 deg, in rad
    [0.0, 1.570796, 3.141593, 4.712389, 0.0]
    """
    from workbench.design.capability import plot_capability as _pc

    return _pc(dict(result), path)


def requirements(plant: Plant, task: str) -> list[dict[str, Any]]:
    """The seed paper's functional requirements (Section 6) checked on the ship's data.

    Parameters
    ----------
    plant : Plant
        The ship.
    task : str
        ``"collision-avoidance"`` or ``"berthing"``.

    Returns
    -------
    list of dict
        ``id``, ``text``, ``scope``, ``verdict`` (``pass``/``fail``/``n/a``), ``evidence``.

    Examples
    --------
    A response model has no propeller: the rpm item fails with its evidence.

    >>> import workbench as wb
    >>> items = wb.requirements(wb.load_ship("cargo-nomoto1"), "collision-avoidance")
    >>> {i["verdict"] for i in items} <= {"fail", "n/a", "pass"}, len(items)
    (True, 11)
    """
    from workbench.design.requirements import check_requirements

    return check_requirements(plant, task)


def build(scenario: Scenario | str, seed: int | None = None,
          parts: Mapping[str, Any] | None = None) -> ClosedLoop:
    """The closed loop of a scenario, built but not run: its plant, controller, observer.

    Parameters
    ----------
    scenario : Scenario or str
        A scenario, a built-in name or a TOML path.
    seed : int, optional
        Overrides the scenario's seed.
    parts : mapping, optional
        ``plant``, ``controller``, ``observer`` objects (checked as in :func:`workbench.run`).

    Returns
    -------
    ClosedLoop
        ``.plant``, ``.controller`` (gains ``Kp``, ``Kd``, ``Ki``, ``.structure``),
        ``.observer``, ``.sensors``, ``.actuators``, ``.env``.

    Examples
    --------
    >>> import workbench as wb
    >>> ctl = wb.build("cargo-nomoto2-heading").controller
    >>> ctl.commands, ctl.Kp > 0
    (('delta',), True)
    """
    from workbench.sim.engine import build as _build

    return _build(scenario, seed, parts)


# ------------------------------------------------------------------------ records


def read_record(path: str | os.PathLike[str]) -> Record:
    """A free-running record (CSV of the FRT-DS-ESSO layout), checked.

    Parameters
    ----------
    path : path
        The CSV file.

    Returns
    -------
    Record
        ``t`` (s) and the channels in SI units and rad.

    Examples
    --------
    >>> import workbench as wb
    >>> try:
    ...     wb.read_record("no-such-record.csv")
    ... except Exception as exc:
    ...     print(type(exc).__name__)
    InputError
    """
    from workbench.data.records import read_record as _rr

    return _rr(path)


def read_records(paths: Sequence[str | os.PathLike[str]]) -> list[Record]:
    """Several records (:func:`read_record`), for :func:`fit`.

    Parameters
    ----------
    paths : sequence of path
        CSV files.

    Returns
    -------
    list of Record

    Examples
    --------
    >>> import workbench as wb
    >>> try:
    ...     wb.read_records([])
    ... except Exception as exc:
    ...     print(exc)
    no records given
    """
    from workbench.data.fit import read_records as _rr

    return _rr(paths)


def shared_data_dir() -> Path | None:
    """The folder of the FRT-DS-ESSO records (``$WORKBENCH_FRT_DATA`` or the shared copy).

    Returns
    -------
    Path or None
        None when the records are absent (the data are CC BY-NC, never copied here).

    Examples
    --------
    >>> import workbench as wb
    >>> d = wb.shared_data_dir()
    >>> d is None or d.is_dir()
    True
    """
    from workbench.data.records import shared_data_dir as _sd

    return _sd()


def synthetic_record(plant: Plant, t: NDArray[Any], delta: NDArray[Any],
                     **options: Any) -> Record:
    """A record simulated on the plant from given inputs (with optional sensor noise).

    Parameters
    ----------
    plant : Plant
        The ship.
    t : ndarray
        Times, s.
    delta : ndarray
        Rudder angle, rad, at ``t``.
    **options
        ``n`` (rps), ``wind_speed``, ``wind_dir``, ``x0``, ``noise``, ``seed``, ``name``.

    Returns
    -------
    Record

    Examples
    --------
    >>> import numpy as np, workbench as wb
    >>> ship = wb.load_ship("esso-osaka-3m")
    >>> t = np.arange(0.0, 20.0, 0.1)
    >>> rec = wb.synthetic_record(ship, t, np.full(t.size, 0.1), n=np.full(t.size, 10.0))
    >>> len(rec.t) == t.size
    True
    """
    from workbench.data.fit import synthetic_record as _sr

    return _sr(plant, t, delta, **options)


def identify(record: Any, model: str = "kt", **options: Any) -> IdentifiedModel:
    """A K-T, Norrbin or ARX yaw model identified from a record.

    Parameters
    ----------
    record : Record or YawData
        The record (rudder and yaw rate).
    model : str
        ``"kt"``, ``"norrbin"`` or ``"arx"``.
    **options
        ``validation`` (a second record), ``ship`` (for L and U), ``facts``, ``arx_dt``.

    Returns
    -------
    IdentifiedModel
        Parameters, fit and validation errors.

    Examples
    --------
    A record of the first-order Nomoto ship gives back its K (reference: its data file):

    >>> import numpy as np, workbench as wb
    >>> ship = wb.load_ship("cargo-nomoto1")
    >>> t = np.arange(0.0, 600.0, 0.5)
    >>> delta = np.radians(10.0) * np.sign(np.sin(2 * np.pi * t / 200.0))
    >>> m = wb.identify(wb.synthetic_record(ship, t, delta), "kt", ship=None)
    >>> m.model
    'kt'
    """
    from workbench.data.identify import identify as _id

    return _id(record, model, **options)


def fit(plant: Plant, free: Sequence[str], train: Sequence[Record],
        validation: Sequence[Record] = (), **options: Any) -> FitResult:
    """Whole-ship system identification: CMA-ES then Gauss-Newton on open-loop windows.

    Parameters
    ----------
    plant : Plant
        The ship whose parameters start the search.
    free : sequence of str
        Parameter names to estimate (:func:`free_parameters`).
    train : sequence of Record
        Records to fit.
    validation : sequence of Record
        Unseen records to score.
    **options
        ``method`` (``"both"``, ``"cmaes"``, ``"gauss-newton"``), ``duration`` (s),
        ``generations``, ``iterations``, ``seed`` ... (``docs/system_identification.md``).

    Returns
    -------
    FitResult
        ``.free``, ``.base``, ``.theta`` (fitted), ``.standard_errors``,
        ``.cost_before``/``.cost_after``, per-window ``.train``/``.validation`` errors.

    Examples
    --------
    A full fit takes a while (``notebooks/system_identification.ipynb``,
    ``tests/test_fit.py``); its arguments are checked first:

    >>> import numpy as np, workbench as wb
    >>> base = wb.load_ship("esso-osaka-3m")
    >>> t = np.arange(0.0, 40.0, 0.1)
    >>> rec = wb.synthetic_record(base, t, np.full(t.size, 0.1), n=np.full(t.size, 10.0))
    >>> try:
    ...     wb.fit(base, ["Nr"], [rec], method="newton")
    ... except Exception as exc:
    ...     print(exc)
    method = 'newton': expected cmaes, gauss-newton or both
    """
    from workbench.data.fit import fit as _fit

    return _fit(plant, free, train, validation, **options)


def free_parameters(plant: Plant, patterns: Sequence[str]) -> list[str]:
    """The plant's parameter names matching glob patterns (``"Y*"``, ``"Nr"``).

    Parameters
    ----------
    plant : Plant
        The ship.
    patterns : sequence of str
        Glob patterns.

    Returns
    -------
    list of str

    Examples
    --------
    >>> import workbench as wb
    >>> wb.free_parameters(wb.load_ship("esso-osaka-3m"), ["Nr"])
    ['Nr']
    """
    from workbench.data.fit import free_parameters as _fp

    return _fp(plant, patterns)


def default_bounds(plant: Plant, free: Sequence[str], **options: Any,
                   ) -> tuple[NDArray[Any], NDArray[Any]]:
    """Search bounds of the free parameters (around the published values).

    Parameters
    ----------
    plant : Plant
        The ship.
    free : sequence of str
        Parameter names.
    **options
        ``spread``, ``overrides``.

    Returns
    -------
    (ndarray, ndarray)
        Lower and upper bounds.

    Examples
    --------
    >>> import workbench as wb
    >>> lo, hi = wb.default_bounds(wb.load_ship("esso-osaka-3m"), ["Nr"])
    >>> bool(lo[0] < hi[0])
    True
    """
    from workbench.data.fit import default_bounds as _db

    return _db(plant, free, **options)


def write_ship_file(path: str | os.PathLike[str], base: Any, result: FitResult,
                    name: str | None = None, notes: str = "") -> Path:
    """A ship TOML of the fitted parameters with provenance (usable wherever a ship name is).

    Parameters
    ----------
    path : path
        The file to write.
    base : ParameterSet
        The plant's ``.params``.
    result : FitResult
        :func:`fit`'s result.
    name : str, optional
        The ship name.
    notes : str
        Free text for the provenance.

    Returns
    -------
    Path

    Examples
    --------
    A zig-zag record of the cargo ship, fitted from K' and T' set 20 % low and 25 % high
    (the set-up of ``tests/test_fit.py``; the record is noise-free, so the fit returns
    the published K' = 3.86 and T' = 5.15):

    >>> import numpy as np, workbench as wb
    >>> ship = wb.load_ship("cargo-nomoto1")
    >>> base = type(ship)(ship.params.replace(K_prime=3.86 * 0.8, T_prime=5.15 * 1.25))
    >>> t = np.arange(0.0, 240.5, 1.0)
    >>> delta = np.radians(10.0) * np.sign(np.sin(2 * np.pi * t / 60.0))
    >>> res = wb.fit(base, ["K_prime", "T_prime"], [wb.synthetic_record(ship, t, delta)],
    ...              method="gauss-newton", duration=120.0)

    The file loads as a ship carrying the fitted values (the folder is removed after):

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     fitted = wb.load_ship(wb.write_ship_file(f"{d}/cargo-fitted.toml", base.params, res))
    >>> fitted.name, round(fitted.params["K_prime"], 4), round(fitted.params["T_prime"], 4)
    ('cargo-fitted', 3.86, 5.15)
    """
    from workbench.data.fit import write_ship_file as _w

    return _w(path, base, result, name=name, notes=notes)


def plot_correlations(result: FitResult, path: str | os.PathLike[str] | None = None) -> Figure:
    """The parameter correlation matrix of a fit.

    Parameters
    ----------
    result : FitResult
        :func:`fit`'s result.
    path : path, optional
        File to write.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    A zig-zag record of the cargo ship, fitted from K' and T' set 20 % low and 25 % high
    (the set-up of ``tests/test_fit.py``; the record is noise-free, so the fit returns
    the published K' = 3.86 and T' = 5.15):

    >>> import numpy as np, workbench as wb
    >>> ship = wb.load_ship("cargo-nomoto1")
    >>> base = type(ship)(ship.params.replace(K_prime=3.86 * 0.8, T_prime=5.15 * 1.25))
    >>> t = np.arange(0.0, 240.5, 1.0)
    >>> delta = np.radians(10.0) * np.sign(np.sin(2 * np.pi * t / 60.0))
    >>> res = wb.fit(base, ["K_prime", "T_prime"], [wb.synthetic_record(ship, t, delta)],
    ...              method="gauss-newton", duration=120.0)

    The image is the result's correlation matrix, labelled by parameter; K' and T' of
    one zig-zag are nearly collinear (above the 0.95 that marks them poorly determined):

    >>> import matplotlib.pyplot as plt
    >>> fig = wb.plot_correlations(res)
    >>> ax = fig.axes[0]
    >>> [t.get_text() for t in ax.get_xticklabels()]
    ['K_prime', 'T_prime']
    >>> bool(np.array_equal(ax.images[0].get_array(), res.correlations))
    True
    >>> bool(res.correlations[0, 1] > 0.95), sorted(res.poorly_determined())
    (True, ['K_prime', 'T_prime'])
    >>> plt.close(fig)
    """
    from workbench.plots.fit import plot_correlations as _pc

    return _pc(result, path)


def plot_window_errors(result: FitResult, path: str | os.PathLike[str] | None = None) -> Figure:
    """Per-window errors of a fit, training and validation.

    Parameters
    ----------
    result : FitResult
        :func:`fit`'s result.
    path : path, optional
        File to write.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    A zig-zag record of the cargo ship, fitted from K' and T' set 20 % low and 25 % high
    (the set-up of ``tests/test_fit.py``; the record is noise-free, so the fit returns
    the published K' = 3.86 and T' = 5.15):

    >>> import numpy as np, workbench as wb
    >>> ship = wb.load_ship("cargo-nomoto1")
    >>> base = type(ship)(ship.params.replace(K_prime=3.86 * 0.8, T_prime=5.15 * 1.25))
    >>> t = np.arange(0.0, 240.5, 1.0)
    >>> delta = np.radians(10.0) * np.sign(np.sin(2 * np.pi * t / 60.0))
    >>> res = wb.fit(base, ["K_prime", "T_prime"], [wb.synthetic_record(ship, t, delta)],
    ...              method="gauss-newton", duration=120.0)

    One panel (no validation records): the base's bars, then the fitted ones, in m; the
    fitted windows end on the noise-free record:

    >>> import matplotlib.pyplot as plt
    >>> fig = wb.plot_window_errors(res)
    >>> len(fig.axes), fig.axes[0].get_title()
    (1, 'train: 2 windows of 120 s')
    >>> h = [bar.get_height() for bar in fig.axes[0].patches]
    >>> len(h), bool(min(h[:2]) > 1.0 and max(h[2:]) < 1e-3)
    (4, True)
    >>> plt.close(fig)
    """
    from workbench.plots.fit import plot_window_errors as _pw

    return _pw(result, path)


def replay(plant: Plant, record: Record, start: float | None = None,
           duration: float | None = None, **options: Any) -> ReplayResult:
    """The plant driven by a record's measured inputs, compared with the measured motion.

    Parameters
    ----------
    plant : Plant
        The ship.
    record : Record
        A free-running record.
    start : float, optional
        Start time, s.
    duration : float, optional
        Length, s.
    **options
        ``h`` (step, s).

    Returns
    -------
    ReplayResult
        Simulated and measured series, errors.

    Examples
    --------
    The model replaying its own record reproduces it (reference: the record itself):

    >>> import numpy as np, workbench as wb
    >>> ship = wb.load_ship("esso-osaka-3m")
    >>> t = np.arange(0.0, 20.0, 0.1)
    >>> rec = wb.synthetic_record(ship, t, np.full(t.size, 0.1), n=np.full(t.size, 10.0))
    >>> rp = wb.replay(ship, rec)
    >>> rp.predicted.shape, bool(rp.metrics["final_position_error_m"] < 1e-6)
    ((200, 6), True)
    """
    from workbench.data.replay import replay as _rp

    return _rp(plant, record, start, duration, **options)


def estimate_record(record: Record, observer: str = "gnss-ekf", **options: Any,
                    ) -> dict[str, Any]:
    """An observer (``gnss-ekf``, ``heading-ekf``, ``model-ekf``, ``model-ukf``) run on a record.

    Parameters
    ----------
    record : Record
        A free-running record.
    observer : str
        The observer.
    **options
        ``q_acc``, ``q_rate``, ``r_pos``, ``gate_probability``, ``gnss_rate_hz`` ...

    Returns
    -------
    dict
        Errors (``sog_rms_error_mps``, ``cog_rms_error_deg`` ...), ``nis_mean`` and
        the estimate ``series``.

    Examples
    --------
    On a noise-free record of the model the GNSS EKF's speed over ground is exact
    to a few mm/s (reference: the record's own sqrt(u^2 + v^2)):

    >>> import numpy as np, workbench as wb
    >>> ship = wb.load_ship("esso-osaka-3m")
    >>> t = np.arange(0.0, 20.0, 0.1)
    >>> rec = wb.synthetic_record(ship, t, np.full(t.size, 0.1), n=np.full(t.size, 10.0))
    >>> out = wb.estimate_record(rec, "gnss-ekf", warmup=5.0)
    >>> bool(out["sog_rms_error_mps"] < 0.005)
    True
    """
    from workbench.data.estimate import estimate_record as _er

    return _er(record, observer, **options)


def ekf_records() -> dict[str, tuple[str, ...]]:
    """The disjoint tuning and scoring records of the GNSS EKF (paths in the data folder).

    Returns
    -------
    dict
        ``tuning`` and ``scoring``: record paths relative to :func:`shared_data_dir`.

    Examples
    --------
    >>> import workbench as wb
    >>> r = wb.ekf_records()
    >>> set(r["tuning"]) & set(r["scoring"])
    set()
    """
    from workbench.data.ekf_tuning import SCORING_RECORDS, TUNING_RECORDS

    return {"tuning": tuple(TUNING_RECORDS), "scoring": tuple(SCORING_RECORDS)}


def tune_gnss_ekf(data_dir: str | os.PathLike[str], **options: Any) -> dict[str, Any]:
    """Grid search of the GNSS EKF's process noise and gate on the tuning records.

    Parameters
    ----------
    data_dir : path
        :func:`shared_data_dir`.
    **options
        ``records``, ``grid_q_acc``, ``grid_q_rate``, ``grid_gate``.

    Returns
    -------
    dict
        ``q_acc``, ``q_rate``, ``gate_probability``, ``records``, ``grid``.

    Examples
    --------
    Without the FRT-DS-ESSO records the call says what is missing:

    >>> import workbench as wb
    >>> try:
    ...     wb.tune_gnss_ekf("no-such-folder")
    ... except Exception as exc:
    ...     print(type(exc).__name__, "not found" in str(exc))
    InputError True
    """
    from workbench.data.ekf_tuning import tune_gnss_ekf as _t

    return _t(Path(data_dir), **options)


def score_gnss_ekf(data_dir: str | os.PathLike[str], q_acc: float, q_rate: float,
                   **options: Any) -> dict[str, Any]:
    """The GNSS EKF scored on the scoring records (disjoint from the tuning ones).

    Parameters
    ----------
    data_dir : path
        :func:`shared_data_dir`.
    q_acc : float
        Acceleration noise, m^2/s^3.
    q_rate : float
        Yaw-acceleration noise, rad^2/s^3.
    **options
        ``records``, ``gate_probability``.

    Returns
    -------
    dict
        ``per_record`` and the mean errors.

    Examples
    --------
    >>> import workbench as wb
    >>> try:
    ...     wb.score_gnss_ekf("no-such-folder", 0.005, 0.005)
    ... except Exception as exc:
    ...     print(type(exc).__name__, "not found" in str(exc))
    InputError True
    """
    from workbench.data.ekf_tuning import score_gnss_ekf as _s

    return _s(Path(data_dir), q_acc, q_rate, **options)


# ------------------------------------------------------------------------ berthing


def fit_berthing_model(plant: Plant, w: ArrayLike | None = None, **options: Any,
                       ) -> EmbeddedModel:
    """A reduced model for the berthing NMPC, fitted over the low-speed envelope.

    Parameters
    ----------
    plant : Plant
        The full ship model.
    w : array_like, optional
        Disturbance vector (default zero).
    **options
        ``envelope``, ``samples``, ``seed``.

    Returns
    -------
    EmbeddedModel

    Examples
    --------
    On 1000 points (the NMPC's model takes the default 20000): the in-sample R^2 of
    u', v', r' (``tests/test_berthing_closed_loop.py`` asks 0.97 of the default fit) and
    the exact kinematics (heading east, psi = pi/2, at u = 0.2 m/s: x' = 0, y' = 0.2 m/s):

    >>> import math, numpy as np, workbench as wb
    >>> model = wb.fit_berthing_model(wb.load_ship("esso-osaka-3m"), samples=1000)
    >>> fit = model.info["fit"]
    >>> bool(min(fit["udot_r2"], fit["vdot_r2"], fit["rdot_r2"]) > 0.97)
    True
    >>> xdot = np.asarray(model.f([0.0, 0.0, math.pi / 2, 0.2, 0.0, 0.0], np.zeros(4)))
    >>> [round(float(v), 9) for v in xdot[:3, 0]]
    [0.0, 0.2, 0.0]
    """
    from workbench.design.reduction import fit_berthing_model as _f

    return _f(plant, w, **options)


def score_along_trajectories(model: EmbeddedModel, plant: Plant, logs: Sequence[Any],
                             **options: Any) -> dict[str, Any]:
    """How well a reduced model predicts the plant's accelerations along run logs.

    Parameters
    ----------
    model : EmbeddedModel
        :func:`fit_berthing_model`'s model.
    plant : Plant
        The full model.
    logs : sequence of RunLog
        Run logs (``RunResult.log``).
    **options
        ``label``, ``forecast``, ``runs``.

    Returns
    -------
    dict
        ``udot_r2``, ``vdot_r2``, ``rdot_r2`` ..., ``samples``.

    Examples
    --------
    Scoring needs closed-loop runs (``tests/test_berthing_closed_loop.py`` scores the
    berthing runs of seeds 4-6); without any, the call says so:

    >>> import workbench as wb
    >>> ship = wb.load_ship("esso-osaka-3m")
    >>> model = wb.fit_berthing_model(ship, samples=1000)
    >>> try:
    ...     wb.score_along_trajectories(model, ship, [])
    ... except Exception as exc:
    ...     print(exc)
    logs is empty; expected at least one closed-loop run
    """
    from workbench.design.reduction import score_along_trajectories as _s

    return _s(model, plant, logs, **options)


def berth_geometry(scenario: Scenario | str) -> tuple[NDArray[Any], Quay]:
    """The berth pose (x, y, psi; m, rad) and the quay of a berthing scenario.

    Parameters
    ----------
    scenario : Scenario or str
        A scenario with ``[reference] berth``.

    Returns
    -------
    (ndarray, Quay)

    Examples
    --------
    >>> import workbench as wb
    >>> pose, quay = wb.berth_geometry(wb.load_scenario("esso-berthing-nmpc"))
    >>> pose.shape
    (3,)
    """
    from workbench.sim.metrics.berthing import berth_geometry as _bg
    from workbench.sim.scenario import load_scenario

    return _bg(load_scenario(scenario))


def clearance_series(quay: Quay, outline: NDArray[Any], x: NDArray[Any], y: NDArray[Any],
                     psi: NDArray[Any]) -> NDArray[Any]:
    """Distance (m) from the hull outline to the quay line along a track (negative: contact).

    Parameters
    ----------
    quay : Quay
        :func:`berth_geometry`'s quay.
    outline : ndarray
        Hull outline in body axes (m), ``plant.outline()``.
    x, y, psi : ndarray
        Track, m and rad.

    Returns
    -------
    ndarray
        Clearance, m.

    Examples
    --------
    At the Esso berthing scenario's berth pose the hull is clear of the quay:

    >>> import numpy as np, workbench as wb
    >>> pose, quay = wb.berth_geometry(wb.load_scenario("esso-berthing-nmpc"))
    >>> hull = wb.load_ship("esso-osaka-3m").outline()
    >>> c = wb.clearance_series(quay, hull, *(np.array([v]) for v in pose))
    >>> bool(0.0 < c[0] < 0.2)
    True
    """
    from workbench.sim.metrics.berthing import clearance_series as _cs

    return _cs(quay, outline, x, y, psi)


def outline_at(outline: NDArray[Any], x: float, y: float, psi: float) -> NDArray[Any]:
    """A body-axis outline placed at pose (x, y, psi): (east, north) points, m, for plotting.

    Parameters
    ----------
    outline : ndarray
        Body-axis points, m (columns x forward, y starboard).
    x, y : float
        Position, m (north, east).
    psi : float
        Heading, rad.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> import math, numpy as np, workbench as wb
    >>> p = wb.outline_at(np.array([[1.0, 0.0]]), 10.0, 0.0, math.pi / 2)
    >>> [round(float(v), 9) for v in p[0]]  # bow of a ship heading east: (east, north)
    [1.0, 10.0]
    """
    from workbench.plots.common import outline_at as _oa

    return _oa(outline, x, y, psi)


# ------------------------------------------------------------------------ waves


def jonswap(omega: ArrayLike, Hs: float, Tp: float, gamma: float = 3.3) -> NDArray[Any]:
    """JONSWAP wave spectrum S(omega), m^2 s/rad.

    Parameters
    ----------
    omega : array_like
        Frequencies, rad/s.
    Hs : float
        Significant wave height, m.
    Tp : float
        Peak period, s.
    gamma : float
        Peak enhancement.

    Returns
    -------
    ndarray

    Examples
    --------
    The spectrum's Hs = 4 sqrt(m0) (its definition), here within 2 %:

    >>> import numpy as np, workbench as wb
    >>> w = np.linspace(0.05, 4.0, 4000)
    >>> bool(abs(4 * np.sqrt(wb.spectral_moment(w, wb.jonswap(w, 3.0, 9.0))) - 3.0) < 0.06)
    True
    """
    from workbench.dynamics.waves import jonswap as _j

    return _j(omega, Hs, Tp, gamma)


def pierson_moskowitz(omega: ArrayLike, Hs: float, Tp: float) -> NDArray[Any]:
    """Pierson-Moskowitz (modified, two-parameter) wave spectrum, m^2 s/rad.

    Parameters
    ----------
    omega : array_like
        Frequencies, rad/s.
    Hs : float
        Significant wave height, m.
    Tp : float
        Peak period, s.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> import numpy as np, workbench as wb
    >>> w = np.linspace(0.05, 4.0, 4000)
    >>> round(wb.peak_period(w, wb.pierson_moskowitz(w, 3.0, 9.0)), 1)
    9.0
    """
    from workbench.dynamics.waves import pierson_moskowitz as _pm

    return _pm(omega, Hs, Tp)


def peak_period(omega: NDArray[Any], S: NDArray[Any]) -> float:
    """The period of the spectrum's peak, s.

    Parameters
    ----------
    omega : ndarray
        Frequencies, rad/s.
    S : ndarray
        Spectrum.

    Returns
    -------
    float

    Examples
    --------
    >>> import numpy as np, workbench as wb
    >>> w = np.linspace(0.05, 4.0, 4000)
    >>> round(wb.peak_period(w, wb.jonswap(w, 3.0, 9.0)), 1)
    9.0
    """
    from workbench.dynamics.waves import peak_period as _pp

    return _pp(omega, S)


def spectral_moment(omega: NDArray[Any], S: NDArray[Any], order: int = 0) -> float:
    """The spectral moment m_k = integral of omega^k S(omega).

    Parameters
    ----------
    omega : ndarray
        Frequencies, rad/s.
    S : ndarray
        Spectrum.
    order : int
        k.

    Returns
    -------
    float

    Examples
    --------
    >>> import numpy as np, workbench as wb
    >>> w = np.linspace(0.0, 1.0, 1001)
    >>> round(wb.spectral_moment(w, np.ones_like(w), order=1), 6)  # integral of w on [0, 1]
    0.5
    """
    from workbench.dynamics.waves import spectral_moment as _sm

    return _sm(omega, S, order)
