"""Scenario factories of the heading and course controllers, with the plant's Nomoto model.

The controllers' own factories (:func:`controllers.heading_pid.make_heading_pid`,
:func:`controllers.autopilot.make_heading_autopilot`,
:func:`controllers.los.make_path_follower`) take gains (``Kp``, ``Kd``, ``Ki``) or
a Nomoto model (``K``, ``T``) from the ``[controller]`` table; the controllers
may not import the workbench, so when the table gives neither, these
factories supply the model from the plant with :func:`workbench.design.nomoto.nomoto_source`:
the linearisation at the scenario's straight run with the kink policy
``nomoto_kink`` (default ``"average"``) and the first-order fit ``nomoto_fit``
(default ``"wn"``: matched at the design frequency; ``"low-frequency"``: K and
T = T1 + T2 - T3). The controller's ``gains.source`` reports the model, the fit
and the policy used.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from workbench.design.nomoto import nomoto_source

__all__ = ["make_heading_pid", "make_heading_autopilot", "make_path_follower",
           "make_heading_wave_filter", "plant_nomoto", "turn_geometry", "steady_turn_radius",
           "SteadyTurnMap", "TURNING_FF_RUDDERS_DEG", "design_turn", "maneuver_turn",
           "corner_angles", "MANEUVER_TURN_KEYS"]

#: the ``[controller]`` keys :func:`maneuver_turn` sets
MANEUVER_TURN_KEYS = ("turn_radius", "wheel_over_lead", "turn_rate_ramp", "min_turn_radius",
                      "drift_lead")

#: rudder angles of the turning tests behind ``feedforward = "turning"``, deg (both sides)
TURNING_FF_RUDDERS_DEG = (2.0, 5.0, 10.0, 20.0, 35.0)


class SteadyTurnMap:
    """The rudder that holds a rate of turn, from the ship's turning tests.

    One turning circle (:func:`workbench.design.maneuvers.turning_circle`, at the
    approach speed) per rudder angle and side gives the steady turning radius
    ``R_ss(delta)``; the map is the inverse of the steady path curvature
    ``1 / R_ss(delta)``, so that a rate of turn ``r`` at the speed ``U`` asks the
    rudder of the curvature ``r / U``: the steady turning diameter of a displacement
    ship hardly depends on its approach speed (the steady yaw rate does, with the speed
    lost in the turn). It is interpolated linearly in the curvature on each side and
    held at the largest tested rudder beyond the tightest tested turn. Below the
    smallest tested rudder it is interpolated linearly to zero rudder at zero
    curvature: a course-unstable ship (the KVLCC2) has no single steady rudder there
    (the loop of its spiral curve, Fossen 2021, Sec. 7.2), and the feedback holds it.

    Parameters
    ----------
    plant : Plant
    rudders : sequence of float
        Rudder angles, rad (> 0, within the ship's limit); each is tested to port and
        to starboard.
    speed : float, optional
        Approach speed, m/s (default the service speed).

    Attributes
    ----------
    curvatures, rudders : ndarray
        The steady path curvatures (1/m, signed, increasing) and rudders (rad) of the
        tests, both sides and the origin.
    speed : float
        The approach speed, m/s: used when the estimate has no speed.
    """

    def __init__(self, plant: Any, rudders: Any, speed: float | None = None) -> None:
        import math

        import numpy as np

        from plants.errors import InputError
        from workbench.design.maneuvers import turning_circle

        angles = sorted({float(d) for d in rudders})
        if not angles or angles[0] <= 0.0:
            raise InputError(f"feedforward rudders = {rudders!r}: expected angles > 0 (rad)")
        pts = [(0.0, 0.0)]
        for d in angles:
            for side in (1.0, -1.0):
                m = turning_circle(plant, side * d, speed).metrics
                pts.append((math.copysign(2.0 / float(m["steady_diameter_m"]),
                                          float(m["steady_yaw_rate_deg_s"])), side * d))
        pts.sort()
        c = np.array([p[0] for p in pts])
        if np.any(np.diff(c) <= 0.0):
            raise InputError("feedforward: the steady path curvature of the turning tests "
                             f"does not grow with the rudder ({c.tolist()} 1/m)")
        self.curvatures = c
        self.rudders = np.array([p[1] for p in pts])
        self.speed = float(plant.service_speed if speed is None else speed)

    def __call__(self, rate: float, estimate: Mapping[str, float] | None = None) -> float:
        """Rudder, rad, that turns at ``rate`` (rad/s) at the estimate's speed.

        The speed is the estimate's ``sog`` (else ``u``; else the approach speed), m/s.
        """
        import numpy as np

        est = estimate or {}
        U = float(est.get("sog", est.get("u", self.speed)))
        if not U > 0.0:
            U = self.speed
        return float(np.interp(rate / U, self.curvatures, self.rudders))


def plant_nomoto(plant: Any, section: Mapping[str, Any], scenario: Any) -> Any:
    """The ``controllers.pid.NomotoSource`` of a ``[controller]`` table (keys above).

    Parameters
    ----------
    plant : Plant
    section : mapping
        The ``[controller]`` table: ``nomoto_kink``, ``nomoto_fit`` are read here.
    scenario : Scenario
        Its ``[ship] speed`` (m/s) is the straight run (default service speed).

    Returns
    -------
    callable
        ``source(wn) -> (K, T, description)``.
    """
    speed = getattr(scenario, "data", {}).get("ship", {}).get("speed")
    return nomoto_source(plant, speed, str(section.get("nomoto_kink", "average")),
                         str(section.get("nomoto_fit", "wn")))


def make_heading_pid(plant: Any, section: Mapping[str, Any], scenario: Any) -> Any:
    """``heading-pid`` (:func:`controllers.heading_pid.make_heading_pid`) with the plant's model."""
    from controllers.heading_pid import make_heading_pid as make

    return make(plant, section, scenario, plant_nomoto(plant, section, scenario))


def make_heading_autopilot(plant: Any, section: Mapping[str, Any], scenario: Any) -> Any:
    """``heading-autopilot`` (:func:`controllers.autopilot.make_heading_autopilot`) likewise."""
    from controllers.autopilot import make_heading_autopilot as make

    return make(plant, section, scenario, plant_nomoto(plant, section, scenario))


def turn_geometry(plant: Any, rudder: float, speed: float | None = None) -> dict[str, float]:
    """The fillet of a path follower from the ship's turning test at ``rudder``.

    A turning circle at the fillet's rudder on the plant itself
    (:func:`workbench.design.maneuvers.turning_circle`, the rudder at the steering
    gear's rate) gives the advance ``A`` and transfer ``Tr`` at 90 deg of heading
    change. The circle of radius ``Tr`` tangent to the approach course and entered
    ``A - Tr`` after the wheel-over passes the 90 deg point at the same advance and
    transfer (the navigator's wheel-over construction): hence

    - ``turn_radius = Tr``,
    - ``wheel_over_lead = A - Tr``,
    - ``turn_rate_ramp``: the run of the ship from the rudder order until its yaw
      rate reaches 63 % of the steady value (its yaw time constant as a distance),
      at most the lead;
    - ``min_turn_radius`` is not set here (see ``min_turn_rudder``).

    Parameters
    ----------
    plant : Plant
    rudder : float
        Fillet rudder angle, rad (> 0, within the ship's limit).
    speed : float, optional
        Approach speed, m/s (default the service speed).

    Returns
    -------
    dict
        ``turn_radius``, ``wheel_over_lead``, ``turn_rate_ramp`` (m), ``advance_m``,
        ``transfer_m``, ``steady_radius_m``, ``rudder_deg``.
    """
    import math

    import numpy as np

    from workbench.design.maneuvers import turning_circle

    m = turning_circle(plant, float(rudder), speed)
    tr = m.trajectory
    r = np.abs(tr.x[:, plant.state_index("r")])
    U = np.hypot(tr.x[:, plant.state_index("u")], tr.x[:, plant.state_index("v")])
    run = np.concatenate([[0.0], np.cumsum(0.5 * (U[1:] + U[:-1]) * np.diff(tr.t))])
    r_ss = float(r[-1])
    i63 = int(np.argmax(r >= (1.0 - math.exp(-1.0)) * r_ss))
    A, Tr = float(m.metrics["advance_m"]), float(m.metrics["transfer_m"])
    lead = max(0.0, A - Tr)
    return {"turn_radius": Tr, "wheel_over_lead": lead,
            "turn_rate_ramp": min(float(run[i63]), lead), "advance_m": A, "transfer_m": Tr,
            "steady_radius_m": 0.5 * float(m.metrics["steady_diameter_m"]),
            "rudder_deg": math.degrees(float(rudder))}


def design_turn(curvature: Any, T: float, design_rudder: float, rudder_limit: float,
                speed: float, lag: float) -> dict[str, float]:
    """The fillet that the autopilot's own feed-forward flies within a design rudder.

    The course autopilot's feed-forward is the inverse of the first-order model
    ``T r' + r = U kappa(delta)`` (``kappa``: the steady path curvature the model gives
    the rudder ``delta``; linear Nomoto: ``kappa = K delta / U``; turning tests:
    :class:`SteadyTurnMap`). A commanded turn asks the rudder ``kappa^-1((r + T r') / U)``.
    With the design rudder ``delta_d`` below the limit ``delta_max``:

    - the steady part of the turn holds ``delta_d``: ``turn_radius = min_turn_radius =
      1 / kappa(delta_d)``;
    - the commanded rate of turn rises linearly to ``U kappa(delta_d)`` in ``t_r``; the
      rise asks ``r + T r'`` up to ``U kappa(delta_d) (1 + T / t_r)``, within the limit's
      ``U kappa(delta_max)`` when ``t_r >= T kappa_d / (kappa_max - kappa_d)``:
      ``turn_rate_ramp = U t_r`` (m);
    - a command whose rate rises linearly over ``l`` m runs, once at the full rate, on the
      circle entered ``l/2`` m after the wheel-over (the clothoid's shift), and the ship
      follows it ``lag`` s later (the command chain: LOS observer, command filter, steering
      dead time): ``wheel_over_lead = l/2 + U lag`` beyond the arc's tangent distance
      ``R tan(|dchi|/2)`` (:class:`controllers.los.FilletWaypointManager`).

    Parameters
    ----------
    curvature : callable
        ``kappa(delta)``: steady path curvature, 1/m, of the rudder ``delta`` (rad, > 0).
    T : float
        Time constant of the feed-forward's model, s (> 0).
    design_rudder, rudder_limit : float
        ``delta_d`` and ``delta_max``, rad (0 < delta_d < delta_max).
    speed : float
        Approach speed ``U``, m/s (> 0).
    lag : float
        Lag of the command chain, s (>= 0).

    Returns
    -------
    dict
        ``turn_radius``, ``min_turn_radius``, ``wheel_over_lead``, ``turn_rate_ramp`` (m),
        ``ramp_time_s``, ``design_rudder_deg``, ``lag_s``.

    Examples
    --------
    >>> d = design_turn(lambda delta: 0.5 * delta / 320.0, 40.0, 0.4, 0.6, 8.0, 10.0)
    >>> round(d["turn_radius"]), round(d["ramp_time_s"]), round(d["wheel_over_lead"])
    (1600, 80, 400)
    """
    import math

    from plants.errors import InputError

    for name, v in (("T", T), ("speed", speed)):
        if not (math.isfinite(float(v)) and float(v) > 0.0):
            raise InputError(f"design_turn: {name} = {v!r}: expected a finite value > 0")
    if not (math.isfinite(float(lag)) and float(lag) >= 0.0):
        raise InputError(f"design_turn: lag = {lag!r}: expected a finite value >= 0 s")
    if not 0.0 < float(design_rudder) < float(rudder_limit):
        raise InputError(f"design_turn: design rudder = {math.degrees(design_rudder):g} deg: "
                         f"expected within (0, {math.degrees(rudder_limit):g}) deg, the limit")
    k_d, k_max = float(curvature(design_rudder)), float(curvature(rudder_limit))
    if not 0.0 < k_d < k_max:
        raise InputError(f"design_turn: curvatures {k_d!r}, {k_max!r} 1/m at the design rudder "
                         "and the limit: expected 0 < kappa_d < kappa_max")
    t_r = float(T) * k_d / (k_max - k_d)
    ramp = float(speed) * t_r
    return {"turn_radius": 1.0 / k_d, "min_turn_radius": 1.0 / k_d,
            "wheel_over_lead": 0.5 * ramp + float(speed) * float(lag), "turn_rate_ramp": ramp,
            "ramp_time_s": t_r, "design_rudder_deg": math.degrees(float(design_rudder)),
            "lag_s": float(lag)}


def corner_angles(waypoints: Any) -> list[float]:
    """Signed course change at each inner waypoint, rad (positive: to starboard)."""
    import math

    import numpy as np

    wp = np.asarray(waypoints, dtype=float)
    d = np.diff(wp, axis=0)
    out = []
    for a, b in zip(d[:-1], d[1:], strict=True):
        out.append(math.atan2(a[0] * b[1] - a[1] * b[0], float(a @ b)))
    return out


def maneuver_turn(plant: Any, design_rudder: float, corners: Any = (),
                  speed: float | None = None, yaw_fraction: float = 1.0 - 1.0 / math.e,
                  ramp: str = "yaw") -> dict[str, Any]:
    """The whole fillet of a path follower from the plant's turning test at ``delta_d``.

    One turning circle at the design rudder ``delta_d`` on each side
    (:func:`workbench.design.maneuvers.turning_circle` on the plant object, the rudder put
    over at the steering gear's rate from the straight run at ``speed``) gives, from its
    trajectory (the midship point from the execute point, ``x`` along and ``y`` across
    the approach course; ``U = hypot(u, v)``, drift angle ``beta = atan2(-v, u)`` signed
    into the turn):

    - ``turn_radius = R_ss``, the steady turning radius (half the steady diameter; the
      mean of the two sides);
    - ``min_turn_radius = U_0 / r_max``: the command turns no faster, at the approach
      speed ``U_0``, than the largest yaw rate ``r_max`` the test reaches (the path
      follower scales the limit with the speed over ground);
    - ``turn_rate_ramp`` (``ramp = "yaw"``): the distance run from the execute until
      ``|r|`` first reaches ``yaw_fraction`` of its steady value (default ``1 - 1/e``: the
      yaw time constant as a distance), at most twice the smallest lead;
    - ``turn_rate_ramp`` (``ramp = "course"``), one per corner: the distance run from the
      execute until the test's path curvature ``|d chi / ds|`` (``chi = psi + atan2(v,
      u)``, the course the autopilot steers) first reaches ``yaw_fraction`` of its steady
      value ``1 / R_ss`` (on the side of the turn), at most the arc's length ``R |theta|``
      and twice the corner's lead. The yaw rate of this ship peaks early but its course
      curvature builds up over the speed loss and the drift angle, far slower: a command
      whose curvature rises as fast as the yaw rate leads the course the ship can fly by
      15-20 deg in the turn, and the course autopilot holds the rudder at its limit to
      catch up, then again to check the overshoot. Where the course curvature's rise is
      longer than the arc (on this ship at every corner of up to 90 deg) the commanded
      rate rises over the whole arc and falls at once;
    - ``drift_lead = beta_ss R_ss`` (m, rad m): the drift angle per unit curvature of the
      steady turn (:class:`controllers.los.PathFollower`);
    - ``wheel_over_lead``, per corner of course change ``theta``: the navigator's
      wheel-over point lies ``d_WOP = A(theta) - Tr(theta) / tan(theta)`` before the
      waypoint (``A``, ``Tr``: advance and transfer of the test, on the side of the turn,
      when its heading has changed by ``|theta|``; the track then lies on the new leg,
      heading along it; IMO MSC.137(76) for ``A`` and ``Tr``), and the arc starts ``R
      tan(|theta| / 2)`` before it. The test's track is its course, which lags its
      heading by the drift angle: a distance ``beta_ss R`` along the arc, which the drift
      lead gives back (the heading is turned ahead by the drift). Hence ``lead = d_WOP -
      R tan(|theta| / 2) - beta_ss R`` (at 90 deg ``A - R - beta_ss R``), at least 0.

    Parameters
    ----------
    plant : Plant
        The plant that runs (its rudder limit bounds ``delta_d``).
    design_rudder : float
        ``delta_d``, rad (0 < delta_d <= the plant's rudder limit).
    corners : sequence of float
        Signed course changes of the path's corners, rad (:func:`corner_angles`);
        ``|theta| < 180 deg``. Empty: the leads at 90 deg.
    speed : float, optional
        Approach speed, m/s (default the service speed).
    yaw_fraction : float
        Fraction of the steady yaw rate (``ramp = "yaw"``) or path curvature (``"course"``)
        that ends the ramp (0 < f < 1).
    ramp : {"yaw", "course"}
        What the ramp is the build-up of (above); default ``"yaw"``.

    Returns
    -------
    dict
        The keys of :data:`MANEUVER_TURN_KEYS` (``wheel_over_lead`` a list, one per corner,
        m; ``turn_rate_ramp`` too with ``ramp = "course"``), ``course_ramp_m`` (the run to
        ``yaw_fraction`` of the steady path curvature per side, starboard then port, m), and
        ``steady_radius_m`` per side, ``drift_deg``, ``yaw_rate_max_deg_s``,
        ``steady_yaw_rate_deg_s``, ``design_rudder_deg``, ``speed``, ``corners_deg``,
        ``wop_distance_m`` (per corner).
    """
    import numpy as np

    from plants.errors import InputError
    from workbench.design.maneuvers import turning_circle

    d_d = float(design_rudder)
    if not (math.isfinite(d_d) and 0.0 < d_d <= float(plant.rudder_limit) + 1e-12):
        raise InputError(f"maneuver_turn: design rudder = {math.degrees(d_d)!r} deg: expected "
                         f"within (0, {math.degrees(float(plant.rudder_limit)):g}] deg, the "
                         "plant's rudder limit")
    if not 0.0 < float(yaw_fraction) < 1.0:
        raise InputError(f"maneuver_turn: yaw_fraction = {yaw_fraction!r}: expected in (0, 1)")
    if ramp not in ("yaw", "course"):
        raise InputError(f"maneuver_turn: ramp = {ramp!r}: expected 'yaw' or 'course'")
    thetas = [float(t) for t in corners] or [math.pi / 2.0]
    for t in thetas:
        if not (math.isfinite(t) and abs(t) < math.pi):
            raise InputError(f"maneuver_turn: corner {t!r} rad: expected |theta| < pi")
    U0 = float(plant.service_speed if speed is None else speed)
    ix, iy, iu, iv, ir, ipsi = (plant.state_index(k) for k in ("x", "y", "u", "v", "r", "psi"))
    sides: dict[float, dict[str, Any]] = {}
    for side in (1.0, -1.0):
        m = turning_circle(plant, side * d_d, speed)
        tr = m.trajectory
        u, v, r = tr.x[:, iu], tr.x[:, iv], tr.x[:, ir]
        U = np.hypot(u, v)
        run = np.concatenate([[0.0], np.cumsum(0.5 * (U[1:] + U[:-1]) * np.diff(tr.t))])
        r_ss = abs(float(r[-1]))
        R_side = 0.5 * float(m.metrics["steady_diameter_m"])
        chi = side * np.unwrap(tr.x[:, ipsi] + np.arctan2(v, u))
        kappa = np.gradient(chi, run)  # path curvature into the turn, 1/m
        sides[side] = {
            "R": R_side,
            "course_ramp": float(run[int(np.argmax(kappa >= yaw_fraction / R_side))]),
            "beta": abs(math.atan2(-float(v[-1]), float(u[-1]))),
            "r_max": float(np.max(np.abs(r))), "r_ss": r_ss,
            "ramp": float(run[int(np.argmax(np.abs(r) >= yaw_fraction * r_ss))]),
            "x": tr.x[:, ix] - tr.x[0, ix], "y": side * (tr.x[:, iy] - tr.x[0, iy]),
            "psi": side * (tr.x[:, ipsi] - tr.x[0, ipsi])}
    R = 0.5 * (sides[1.0]["R"] + sides[-1.0]["R"])
    beta = 0.5 * (sides[1.0]["beta"] + sides[-1.0]["beta"])
    beta_R = beta * R  # the drift lead's course gain as a distance along the arc, m
    wop, leads = [], []
    for t in thetas:
        sd = sides[1.0 if t >= 0.0 else -1.0]
        a = abs(t)
        if a < 1e-9:
            wop.append(0.0)
            leads.append(0.0)
            continue
        psi = np.maximum.accumulate(sd["psi"])
        if psi[-1] < a:
            raise InputError(f"maneuver_turn: the turning test turns {math.degrees(psi[-1]):.1f}"
                             f" deg, less than the corner's {math.degrees(a):.1f} deg")
        A, Tr = float(np.interp(a, psi, sd["x"])), float(np.interp(a, psi, sd["y"]))
        dw = A - Tr / math.tan(a)
        wop.append(dw)
        leads.append(max(0.0, dw - R * math.tan(0.5 * a) - beta_R))
    ramps: float | list[float]
    if ramp == "course":
        ramps = [min(sides[1.0 if t >= 0.0 else -1.0]["course_ramp"], R * abs(t), 2.0 * ld)
                 for t, ld in zip(thetas, leads, strict=True)]
    else:
        ramps = min(0.5 * (sides[1.0]["ramp"] + sides[-1.0]["ramp"]), 2.0 * min(leads))
    r_max = max(sides[1.0]["r_max"], sides[-1.0]["r_max"])
    return {"turn_radius": R, "wheel_over_lead": leads, "turn_rate_ramp": ramps,
            "course_ramp_m": [sides[1.0]["course_ramp"], sides[-1.0]["course_ramp"]],
            "min_turn_radius": U0 / r_max, "drift_lead": beta * R,
            "steady_radius_m": [sides[1.0]["R"], sides[-1.0]["R"]],
            "drift_deg": math.degrees(beta), "yaw_rate_max_deg_s": math.degrees(r_max),
            "steady_yaw_rate_deg_s": math.degrees(0.5 * (sides[1.0]["r_ss"]
                                                         + sides[-1.0]["r_ss"])),
            "design_rudder_deg": math.degrees(d_d), "speed": U0,
            "corners_deg": [math.degrees(t) for t in thetas], "wop_distance_m": wop}


def steady_turn_radius(plant: Any, rudder: float, speed: float | None = None) -> float:
    """Steady turning radius of the plant at ``rudder`` (rad), m (its turning test)."""
    from workbench.design.maneuvers import turning_circle

    return 0.5 * float(turning_circle(plant, float(rudder), speed).metrics["steady_diameter_m"])


def make_path_follower(plant: Any, section: Mapping[str, Any], scenario: Any) -> Any:
    """``los`` (:func:`controllers.los.make_path_follower`) likewise.

    With a ``[colav]`` table in the scenario the path follower gets that avoidance
    layer between guidance and autopilot (:func:`workbench.sim.factories.colav.make_colav`).
    Two keys are resolved here from the plant that runs: ``turn_rudder`` (deg) sets
    ``turn_radius``, ``wheel_over_lead`` and ``turn_rate_ramp`` from the ship's
    turning test at that rudder (:func:`turn_geometry`), ``min_turn_rudder`` (deg)
    sets ``min_turn_radius`` to the steady turning radius at that rudder. Either
    conflicts with the keys it sets. The values used are the follower's
    ``turn_design`` attribute. ``feedforward = "turning"`` gives the course autopilot
    the feed-forward of the ship's turning tests (:class:`SteadyTurnMap` at the rudders
    :data:`TURNING_FF_RUDDERS_DEG`, its ``rate_rudder``) instead of the linear Nomoto
    one (``controllers.autopilot``). ``fillet_rudder_fraction`` (of the autopilot's rudder
    limit) sets the whole fillet (``turn_radius``, ``wheel_over_lead`` per corner,
    ``turn_rate_ramp``, ``min_turn_radius``, ``drift_lead``) from the ship's turning test
    at that rudder (:func:`maneuver_turn`); with it ``fillet_ramp = "course"`` takes the
    ramp per corner from the build-up of the test's path curvature instead of its yaw rate
    (``maneuver_turn``'s ``ramp``; default ``"yaw"``).
    """

    from controllers.los import make_path_follower as make
    from plants.errors import InputError

    sec = dict(section)
    speed = getattr(scenario, "data", {}).get("ship", {}).get("speed")
    design: dict[str, float] = {}
    turning_ff = sec.get("feedforward") == "turning"
    if turning_ff:
        sec["feedforward"] = True
    elif isinstance(sec.get("feedforward"), str):
        raise InputError(f"controller (los): feedforward = {sec['feedforward']!r}: expected "
                         "true, false or 'turning'")
    if "turn_rudder" in sec:
        clash = [k for k in ("turn_radius", "wheel_over_lead", "turn_rate_ramp") if k in sec]
        if clash:
            raise InputError(f"controller (los): turn_rudder sets {', '.join(clash)} from the "
                             "ship's turning test; remove one or the other")
        design = turn_geometry(plant, math.radians(float(sec.pop("turn_rudder"))), speed)
        sec.update({k: design[k] for k in ("turn_radius", "wheel_over_lead",
                                           "turn_rate_ramp")})
    if "min_turn_rudder" in sec:
        if "min_turn_radius" in sec:
            raise InputError("controller (los): min_turn_rudder sets min_turn_radius from "
                             "the ship's turning test; remove one or the other")
        rmin = steady_turn_radius(plant, math.radians(float(sec.pop("min_turn_rudder"))), speed)
        sec["min_turn_radius"] = rmin
        design["min_turn_radius"] = rmin
    nomoto = plant_nomoto(plant, section, scenario)
    turn_map = (SteadyTurnMap(plant, [math.radians(d) for d in TURNING_FF_RUDDERS_DEG], speed)
                if turning_ff else None)
    if "turn_design_rudder" in sec:
        keys = ("turn_radius", "wheel_over_lead", "turn_rate_ramp", "min_turn_radius",
                "turn_rudder", "min_turn_rudder")
        clash = [k for k in keys if k in section]
        if clash:
            raise InputError(f"controller (los): turn_design_rudder sets {', '.join(clash)} "
                             "from the autopilot's feed-forward model; remove one or the other")
        design = _designed_fillet(plant, sec, scenario, nomoto, turn_map,
                                  math.radians(float(sec.pop("turn_design_rudder"))))
        sec.update({k: design[k] for k in ("turn_radius", "wheel_over_lead", "turn_rate_ramp",
                                           "min_turn_radius")})
    if "fillet_ramp" in sec and "fillet_rudder_fraction" not in sec:
        raise InputError(f"controller (los): fillet_ramp = {sec['fillet_ramp']!r} needs "
                         "fillet_rudder_fraction (the turning test it is read from)")
    if "fillet_rudder_fraction" in sec:
        keys = MANEUVER_TURN_KEYS + ("turn_rudder", "min_turn_rudder", "turn_design_rudder")
        clash = [k for k in keys if k in section]
        if clash:
            raise InputError(f"controller (los): fillet_rudder_fraction sets the fillet from "
                             f"the ship's turning test; remove {', '.join(clash)} or it")
        design = _maneuver_fillet(plant, sec, scenario, nomoto,
                                  float(sec.pop("fillet_rudder_fraction")),
                                  str(sec.pop("fillet_ramp", "yaw")))
        sec.update({k: design[k] for k in MANEUVER_TURN_KEYS})
    follower = make(plant, sec, scenario, nomoto)
    follower.turn_design = design
    if turn_map is not None:
        follower.autopilot.rate_rudder = turn_map
    colav = getattr(scenario, "data", {}).get("colav")
    if colav is not None:
        from workbench.sim.factories.colav import make_colav

        make_colav(plant, follower, colav, scenario)
    return follower


def _maneuver_fillet(plant: Any, sec: Mapping[str, Any], scenario: Any, nomoto: Any,
                     fraction: float, ramp: str = "yaw") -> dict[str, Any]:
    """:func:`maneuver_turn` at ``fraction`` of the autopilot's rudder limit, on the path.

    ``ramp`` (``fillet_ramp``) is :func:`maneuver_turn`'s: ``"yaw"`` or ``"course"``.
    The limit is the one the follower's autopilot commands within (``limit``, else the
    plant's rudder limit), the corners those of ``[reference] waypoints`` and the approach
    speed the straight run's (``[ship] speed``, else the service speed).
    """
    from controllers.los import make_path_follower as make
    from plants.errors import InputError

    if not (math.isfinite(fraction) and 0.0 < fraction <= 1.0):
        raise InputError(f"controller (los): fillet_rudder_fraction = {fraction!r}: expected "
                         "a fraction of the rudder limit in (0, 1]")
    probe = {k: v for k, v in sec.items() if k not in MANEUVER_TURN_KEYS}
    limit = min(float(make(plant, probe, scenario, nomoto).autopilot.delta_max),
                float(plant.rudder_limit))
    data = getattr(scenario, "data", {})
    speed = data.get("ship", {}).get("speed")
    corners = corner_angles(data.get("reference", {}).get("waypoints", []))
    d = maneuver_turn(plant, fraction * limit, [c for c in corners if abs(c) > 1e-9], speed,
                      ramp=ramp)
    # a straight corner has no arc: its lead (and ramp) is unused but the fillet wants one
    # per corner
    per_corner = ("wheel_over_lead",) + (("turn_rate_ramp",) if ramp == "course" else ())
    for key in per_corner:
        if corners:
            it = iter(d[key])
            d[key] = [next(it) if abs(c) > 1e-9 else 0.0 for c in corners]
        else:
            d[key] = d[key][0]
    return {**d, "fraction": fraction, "rudder_limit_deg": math.degrees(limit)}


def _designed_fillet(plant: Any, sec: Mapping[str, Any], scenario: Any, nomoto: Any,
                     turn_map: SteadyTurnMap | None, rudder: float) -> dict[str, float]:
    """:func:`design_turn` for the follower ``sec`` describes, at the design ``rudder`` (rad).

    The model is the autopilot's feed-forward: its Nomoto ``K``, ``T`` (linear, ``kappa =
    K delta / U``) or, with ``feedforward = "turning"``, the turning tests' curvatures with
    the Nomoto ``T``; the speed the straight run's (``[ship] speed``, else the service
    speed); the lag the LOS observer's ``1 / K_f`` (with the observer), the command
    filter's ``command_filter_T`` and the rudder's ``[actuators.rudder] dead_time``.
    """
    import math

    import numpy as np

    from controllers.los import make_path_follower as make

    probe = {k: v for k, v in sec.items() if k not in ("turn_radius", "wheel_over_lead",
                                                        "turn_rate_ramp", "min_turn_radius")}
    ap = make(plant, probe, scenario, nomoto).autopilot
    K, T = float(ap.gains.K), float(ap.gains.T)
    data = getattr(scenario, "data", {})
    U = float(data.get("ship", {}).get("speed") or plant.service_speed)
    if turn_map is not None:
        tm = turn_map

        def curvature(delta: float) -> float:
            return float(np.interp(delta, tm.rudders, tm.curvatures))
    else:
        def curvature(delta: float) -> float:
            return K * delta / U
    lag = (1.0 / float(sec.get("K_f", 0.2)) if bool(sec.get("observer", True)) else 0.0) \
        + float(sec.get("command_filter_T", 0.0)) \
        + float(data.get("actuators", {}).get("rudder", {}).get("dead_time", 0.0))
    d = design_turn(curvature, T, rudder, float(ap.delta_max), U, lag)
    return {**d, "K": K, "T": T, "speed": U, "rudder_limit_deg": math.degrees(ap.delta_max)}


def make_heading_wave_filter(plant: Any, section: Mapping[str, Any], scenario: Any) -> Any:
    """``heading-wave-filter`` (:func:`observers.wave_filter.make_heading_wave_filter`) likewise.

    The ``[observer]`` table has no kink or fit keys: the model is the ``[controller]``
    table's (the filter predicts with the same Nomoto model the autopilot is designed on).
    """
    from observers.wave_filter import make_heading_wave_filter as make

    ctl = getattr(scenario, "data", {}).get("controller", {})
    return make(plant, section, scenario, plant_nomoto(plant, ctl, scenario))
