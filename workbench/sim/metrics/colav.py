"""Encounter metric set ``colav`` (registered in :data:`workbench.sim.components.METRICS`).

The core, :func:`encounter_metrics`, is a pure function of arrays: the own ship's
true track and each target's true track (:class:`ShipTrack`), the planned route
and the arrival time of the run without traffic. :func:`colav` is the adapter
that reads them from the run context (``ctx.log`` series ``traffic.<name>.x``
etc., ``ctx.plant``, ``ctx.traffic``, ``ctx.reference["waypoints"]``,
``ctx.without_traffic()``, options from ``ctx.options``, the ``[metrics]`` table).

Keys: each per-target figure is ``<key>.<target name>``; the key without a
suffix is the figure over all targets (minimum, maximum, total or "all rules
passed", as stated). Distances are between the ships' reference points
(midship on the centre line) unless "outline". A tick at which either ship's
pose is not finite (the last row of a diverged run) is left out of the distances,
the closest approach and the outline check; a figure with no such tick is NaN. An
inf sample is read as NaN (its row never counts as an arrival, and the SOG and COG
of the neighbouring ticks, from central differences, are those of a NaN row).

- ``min_distance_m``, ``min_distance_L`` (over the own length).
- ``min_outline_distance_m``: the smallest distance between the two hull
  outlines as polygons (``shapely``; the outline of
  :meth:`plants.core.Plant.outline` of the plant object that ran, for the own
  ship (``ctx.plant``) and for a full-plant target (its ``TargetInfo.outline``);
  a kinematic target's from its length and beam, :func:`hull_outline`);
  ``collision``: the outlines intersect at some tick.
- ``time_in_domain_s``: time the own ship's reference point is inside the
  target's ship domain (Fujii & Tanaka 1971 ellipse, :mod:`plants.colreg`; the
  ``colav_domain`` option names another); overall: inside any target's domain.
- Encounter: starts at the first tick with collision risk inside the assessment
  range ``colav_assessment_range_m`` (12 NM; risk: DCPA < 1 NM, 0 <= TCPA <= 20 min,
  the :func:`plants.colreg.assess` thresholds), where the situation and the own
  ship's role are classified once and fixed; ends at the closest approach (minimum
  distance after the start). Own course and speed at the start are the reference
  of every rule's window (Rules 8, 13-17 are scored from the start on). This is the
  entry of Woerner et al. (2019), Sec. 4, and Minne (2017): the encounter is
  classified when the contact comes within the range at which the ship assesses the
  situation, before either ship acts, and the manoeuvres are judged against the
  courses held then. The range must therefore reach beyond the range at which an
  avoidance acts: 12 NM, the range out to which radar must track targets (IMO
  MSC.192(79) 5.25.1.3), and beyond the 20 min risk horizon of two ships closing at
  2 x 16 kn (10.7 NM). (With the 6 NM watch range of :mod:`plants.colreg` a layer that
  acts 15 min ahead has turned before the encounter starts: its reference course is
  the avoiding one and a head-on target then reads as a crossing.)
- ``first_manoeuvre_time_s``: first tick of the encounter with
  ``|course - reference| >= colav_manoeuvre_deg`` (5 deg) or
  ``|speed - reference| >= colav_speed_change`` (10 %) of the reference speed;
  ``tcpa_at_manoeuvre_s``: the true TCPA then; overall: the earliest, with its
  TCPA. ``max_course_change_deg``: largest ``|course - reference|`` in the
  encounter.
- ``route_deviation_max_m``: largest distance of the own track from the route
  polyline (``reference["waypoints"]``) until arrival; ``time_lost_s``: arrival time minus the
  arrival time of the run without traffic (arrival: the track passes the normal
  to the last leg through the last waypoint).
- COLREG compliance from the recorded tracks, per rule, true when kept, only for
  encounters where the rule applies (after the rule-by-rule scoring of Minne 2017
  and Woerner et al. 2019; the thresholds are the options below, assumptions of
  this workbench where the sources leave a number open):

  - Rule 8 (a give-way ship that manoeuvres): the action is readily apparent,
    ``max_course_change >= colav_apparent_deg`` (30 deg) or a speed reduction of
    ``colav_apparent_speed`` (50 %), and the ships pass at
    ``>= colav_safe_distance_m`` (0.5 NM; Rule 8(d)).
  - Rule 13 (overtaking): the own ship never enters the target's domain and
    passes at the safe distance.
  - Rule 14 (head-on): the alteration is to starboard and the ships pass port to
    port (target on the own port side at the closest approach).
  - Rule 15 (crossing, give-way): the own ship does not cross ahead of the
    target (no change of side of the target's course line while ahead of its
    bow, inside the assessment range) and does not alter to port.
  - Rule 16 (give-way): early and substantial action: a manoeuvre with TCPA >=
    ``colav_early_tcpa_s`` (300 s) at its start, readily apparent as in Rule 8.
  - Rule 17 (stand-on): course and speed kept (within the manoeuvre thresholds)
    until TCPA <= ``colav_stand_on_tcpa_s`` (120 s), and no alteration to port
    for a crossing ship on the own port side (17(c)).

  ``colreg_ruleN`` overall: every applicable encounter kept rule N;
  ``colreg_compliant``: every applicable rule of every encounter kept.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plants.colreg import (
    NM,
    ColregThresholds,
    ShipState,
    Situation,
    assess,
    cpa_tcpa,
    ship_domain,
)
from plants.errors import InputError
from plants.geometry import hull_outline
from workbench.sim.metrics.basic import finite_max, quiet_nonfinite
from workbench.sim.metrics.path import polyline_distance

__all__ = ["ShipTrack", "ColavOptions", "encounter_metrics", "colav", "hull_outline",
           "arrival_time", "outline_distances", "RULES"]

Array = NDArray[np.float64]
RULES = (8, 13, 14, 15, 16, 17)


@dataclass(frozen=True)
class ShipTrack:
    """A ship's true track on the run's ticks.

    Attributes
    ----------
    name : str
    t : ndarray, shape (n,)
        Time, s.
    x, y : ndarray, shape (n,)
        Reference point north and east, m.
    psi : ndarray, shape (n,)
        Heading, rad.
    sog, cog : ndarray, shape (n,)
        Speed (m/s) and course (rad) over ground.
    length, beam : float
        m.
    outline : ndarray or None
        Body-frame hull polygon, m; None: :func:`hull_outline`.
    """

    name: str
    t: Array
    x: Array
    y: Array
    psi: Array
    sog: Array
    cog: Array
    length: float
    beam: float
    outline: Array | None = None

    def polygon(self) -> Array:
        """The body-frame outline used (m)."""
        return hull_outline(self.length, self.beam) if self.outline is None else np.asarray(
            self.outline, dtype=float)


@dataclass(frozen=True)
class ColavOptions:
    """Thresholds of the encounter metrics ([metrics] keys ``colav_<name>``; module docstring).

    Attributes
    ----------
    domain : str
        Ship domain name (:data:`plants.colreg.DOMAINS`).
    manoeuvre_deg : float
        Course deviation that counts as a manoeuvre, deg.
    speed_change : float
        Relative speed change that counts as a manoeuvre.
    apparent_deg : float
        Course change readily apparent (Rule 8), deg.
    apparent_speed : float
        Relative speed reduction readily apparent.
    safe_distance_m : float
        Passing distance of Rules 8(d) and 13, m.
    early_tcpa_s : float
        TCPA at the start of an early manoeuvre (Rule 16), s.
    stand_on_tcpa_s : float
        TCPA until which a stand-on ship keeps course and speed (Rule 17), s.
    assessment_range_m : float
        Range inside which an encounter can start, m (12 NM; module docstring); it
        replaces the ``assessment_range_m`` of ``thresholds``.
    thresholds : ColregThresholds
        Risk and sector thresholds of the situation assessment.
    """

    domain: str = "fujii"
    manoeuvre_deg: float = 5.0
    speed_change: float = 0.10
    apparent_deg: float = 30.0
    apparent_speed: float = 0.5
    safe_distance_m: float = 0.5 * NM
    early_tcpa_s: float = 300.0
    stand_on_tcpa_s: float = 120.0
    assessment_range_m: float = 12.0 * NM
    thresholds: ColregThresholds = field(default_factory=ColregThresholds)

    @classmethod
    def from_options(cls, options: Mapping[str, Any]) -> ColavOptions:
        """Options from a ``[metrics]`` table (keys ``colav_<attribute>``)."""
        kw: dict[str, Any] = {}
        for name in ("domain", "manoeuvre_deg", "speed_change", "apparent_deg",
                     "apparent_speed", "safe_distance_m", "early_tcpa_s", "stand_on_tcpa_s",
                     "assessment_range_m"):
            key = f"colav_{name}"
            if key in options:
                kw[name] = str(options[key]) if name == "domain" else float(options[key])
        for name, v in kw.items():
            if name != "domain" and not (math.isfinite(v) and v > 0):
                raise InputError(f"metrics.colav_{name} = {v!r}: expected a number > 0")
        if "domain" in kw:
            ship_domain(kw["domain"])
        return cls(**kw)


def _poses(outline: Array, x: Array, y: Array, psi: Array) -> Array:
    c, s = np.cos(psi)[:, None], np.sin(psi)[:, None]
    px = x[:, None] + c * outline[None, :, 0] - s * outline[None, :, 1]
    py = y[:, None] + s * outline[None, :, 0] + c * outline[None, :, 1]
    return np.stack([px, py], axis=-1)


def outline_distances(own: ShipTrack, tgt: ShipTrack, idx: Array) -> tuple[Array, Array]:
    """Distance between the two hull polygons at ticks ``idx`` (shapely), and intersection.

    Returns
    -------
    distance_m : ndarray
        0 where the outlines touch or overlap.
    intersects : ndarray of bool
    """
    import shapely

    a = shapely.polygons(_poses(own.polygon(), own.x[idx], own.y[idx], own.psi[idx]))
    b = shapely.polygons(_poses(tgt.polygon(), tgt.x[idx], tgt.y[idx], tgt.psi[idx]))
    return np.asarray(shapely.distance(a, b), dtype=float), np.asarray(shapely.intersects(a, b))


def arrival_time(t: Array, x: Array, y: Array, waypoints: Array) -> float:
    """First time the track passes the normal to the last leg through the last waypoint, s.

    NaN if it never does.
    """
    wp = np.asarray(waypoints, dtype=float)
    a, b = wp[-2], wp[-1]
    e = b - a
    ll = float(np.hypot(*e))
    if ll == 0.0:
        return math.nan
    s = ((x - a[0]) * e[0] + (y - a[1]) * e[1]) / ll
    k = np.flatnonzero(np.isfinite(s) & (s >= ll))  # a non-finite row never arrives
    return float(t[k[0]]) if k.size else math.nan


def _wrap(a: Array) -> Array:
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def _state(tr: ShipTrack, k: int) -> ShipState:
    return ShipState(float(tr.x[k]), float(tr.y[k]), float(tr.cog[k]), float(tr.sog[k]),
                     float(tr.psi[k]), tr.length, tr.beam)


def _encounter(own: ShipTrack, tgt: ShipTrack, dist: Array, opt: ColavOptions,
               dom_ratio: Array) -> dict[str, float | bool]:
    """Manoeuvre figures and COLREG rules of one target (module docstring)."""
    th = dataclasses.replace(opt.thresholds, assessment_range_m=opt.assessment_range_m)
    po = np.column_stack([own.x, own.y])
    pt = np.column_stack([tgt.x, tgt.y])
    vo = np.column_stack([own.sog * np.cos(own.cog), own.sog * np.sin(own.cog)])
    vt = np.column_stack([tgt.sog * np.cos(tgt.cog), tgt.sog * np.sin(tgt.cog)])
    dcpa, tcpa = cpa_tcpa(po, vo, pt, vt)
    risk = (dist <= th.assessment_range_m) & (dcpa < th.risk_dcpa_m) & (tcpa >= 0) & (
        tcpa <= th.risk_tcpa_s)
    out: dict[str, float | bool] = {}
    ks = np.flatnonzero(risk)
    if not ks.size:
        return out
    k0 = int(ks[0])
    enc = assess(_state(own, k0), _state(tgt, k0), th)
    if enc.situation is Situation.NONE:
        return out
    kc = k0 + int(np.argmin(dist[k0:]))
    win = slice(k0, kc + 1)
    dev = _wrap(own.cog[win] - own.cog[k0])
    sog0 = float(own.sog[k0])
    dsp = (own.sog[win] - sog0) / max(sog0, 1e-9)
    man = np.flatnonzero((np.abs(dev) >= math.radians(opt.manoeuvre_deg)) |
                         (np.abs(dsp) >= opt.speed_change))
    k_man = k0 + int(man[0]) if man.size else None
    j_max = int(np.argmax(np.where(np.isfinite(dev), np.abs(dev), -1.0)))
    max_dev = float(abs(dev[j_max]))
    to_port = man.size > 0 and float(dev[j_max]) < 0.0 and max_dev >= math.radians(
        opt.manoeuvre_deg)
    to_stbd = man.size > 0 and float(dev[j_max]) > 0.0 and max_dev >= math.radians(
        opt.manoeuvre_deg)
    out["max_course_change_deg"] = math.degrees(max_dev)
    out["first_manoeuvre_time_s"] = float(own.t[k_man]) if k_man is not None else math.nan
    out["tcpa_at_manoeuvre_s"] = float(tcpa[k_man]) if k_man is not None else math.nan
    dsp_fin = dsp[np.isfinite(dsp)]
    apparent = max_dev >= math.radians(opt.apparent_deg) or bool(
        dsp_fin.size and float(np.min(dsp_fin)) <= -opt.apparent_speed)
    safe = float(np.min(dist[k0:])) >= opt.safe_distance_m
    sit = enc.situation
    if enc.role == "give-way":
        if k_man is not None:
            out["colreg_rule8"] = bool(apparent and safe)
        out["colreg_rule16"] = bool(k_man is not None and float(tcpa[k_man]) >= opt.early_tcpa_s
                                    and apparent)
    if sit is Situation.OVERTAKING:
        out["colreg_rule13"] = bool(safe and float(np.min(dom_ratio[k0:])) >= 1.0)
    if sit is Situation.HEAD_ON:
        rb = (math.atan2(tgt.y[kc] - own.y[kc], tgt.x[kc] - own.x[kc]) - own.psi[kc]) % (
            2 * math.pi)
        out["colreg_rule14"] = bool(to_stbd and rb > math.pi)
    if sit is Situation.CROSSING_GIVE_WAY:
        beyond = np.flatnonzero(dist[k0:] > th.assessment_range_m)
        near = np.arange(k0, k0 + int(beyond[0]) if beyond.size else dist.size)
        c, s = np.cos(tgt.cog[near]), np.sin(tgt.cog[near])
        dx, dy = own.x[near] - tgt.x[near], own.y[near] - tgt.y[near]
        along = dx * c + dy * s
        side = np.sign(-dx * s + dy * c)
        flips = np.flatnonzero(side[1:] * side[:-1] < 0)
        ahead = bool(np.any(along[flips] > 0) | np.any(along[flips + 1] > 0)) if flips.size \
            else False
        out["colreg_rule15"] = bool(not ahead and not to_port)
    if enc.role == "stand-on":
        hold = np.flatnonzero(tcpa[win] > opt.stand_on_tcpa_s)
        n_hold = int(hold[-1]) + 1 if hold.size else 0
        kept = bool(np.all(np.abs(dev[:n_hold]) < math.radians(opt.manoeuvre_deg)) and np.all(
            np.abs(dsp[:n_hold]) < opt.speed_change))
        port_ok = not (sit is Situation.CROSSING_STAND_ON and to_port)
        out["colreg_rule17"] = bool(kept and port_ok)
    return out


@quiet_nonfinite
def encounter_metrics(own: ShipTrack, targets: Sequence[ShipTrack],
                      route: Array | None = None, baseline_arrival_s: float | None = None,
                      options: ColavOptions | None = None) -> dict[str, float | bool]:
    """The ``colav`` metrics of recorded tracks (module docstring for every key).

    Parameters
    ----------
    own : ShipTrack
        The own ship.
    targets : sequence of ShipTrack
        The targets, on the own ship's ticks.
    route : ndarray, shape (m, 2), optional
        Planned route (north, east), m.
    baseline_arrival_s : float, optional
        Arrival time of the same run without traffic, s (for ``time_lost_s``).
    options : ColavOptions, optional

    Returns
    -------
    dict
        Per-target keys ``<key>.<name>`` and overall keys.

    Raises
    ------
    InputError
        A target's arrays do not match the own ship's ticks, or a length is not > 0.
    """
    opt = options or ColavOptions()
    dom = ship_domain(opt.domain)
    n = own.t.size
    if not own.length > 0:
        raise InputError(f"own ship length = {own.length!r}: expected > 0 m")
    out: dict[str, float | bool] = {}
    dt = np.diff(own.t, append=own.t[-1]) if n > 1 else np.zeros(n)
    inside_any = np.zeros(n, dtype=bool)
    per: dict[str, dict[str, float | bool]] = {}
    for tg in targets:
        if tg.x.shape != (n,):
            raise InputError(f"target {tg.name!r}: {tg.x.shape[0]} samples, the own ship has {n}")
        if not tg.length > 0:
            raise InputError(f"target {tg.name!r} length = {tg.length!r}: expected > 0 m")
        # both positions known (a diverged own ship's last row is not)
        ok = np.isfinite(tg.x) & np.isfinite(tg.y) & np.isfinite(own.x) & np.isfinite(own.y)
        dist = np.where(ok, np.hypot(tg.x - own.x, tg.y - own.y), np.inf)
        m: dict[str, float | bool] = {}
        dmin = float(np.min(dist[ok])) if ok.any() else math.nan
        m["min_distance_m"] = dmin
        m["min_distance_L"] = dmin / own.length
        r_own = float(np.max(np.hypot(*own.polygon().T)))
        r_tgt = float(np.max(np.hypot(*tg.polygon().T)))
        cand = np.flatnonzero(ok & np.isfinite(own.psi) & np.isfinite(tg.psi)
                              & (dist - r_own - r_tgt <= dmin))
        d_out, hit = outline_distances(own, tg, cand)
        m["min_outline_distance_m"] = float(np.min(d_out)) if cand.size else math.nan
        m["collision"] = bool(np.any(hit))
        ratio = np.where(ok, dom.ratio(own.x - tg.x, own.y - tg.y, tg.psi, tg.length), np.inf)
        inside = ratio < 1.0
        inside_any |= inside
        m["time_in_domain_s"] = float(np.sum(dt[inside]))
        m.update(_encounter(own, tg, dist, opt, ratio))
        per[tg.name] = m
        for k, v in m.items():
            out[f"{k}.{tg.name}"] = v
    if per:
        vals = list(per.values())
        dd = [float(v["min_distance_m"]) for v in vals
              if math.isfinite(float(v["min_distance_m"]))]
        out["min_distance_m"] = min(dd) if dd else math.nan
        out["min_distance_L"] = out["min_distance_m"] / own.length
        od = [float(v["min_outline_distance_m"]) for v in vals
              if math.isfinite(float(v["min_outline_distance_m"]))]
        out["min_outline_distance_m"] = min(od) if od else math.nan
        out["collision"] = any(bool(v["collision"]) for v in vals)
        out["time_in_domain_s"] = float(np.sum(dt[inside_any]))
        man = [(float(v["first_manoeuvre_time_s"]), float(v["tcpa_at_manoeuvre_s"]))
               for v in vals if math.isfinite(float(v.get("first_manoeuvre_time_s", math.nan)))]
        if man:
            first = min(man)
            out["first_manoeuvre_time_s"], out["tcpa_at_manoeuvre_s"] = first
        cc = [float(v["max_course_change_deg"]) for v in vals if "max_course_change_deg" in v]
        if cc:
            out["max_course_change_deg"] = max(cc)
        allrules = []
        for r in RULES:
            got = [bool(v[f"colreg_rule{r}"]) for v in vals if f"colreg_rule{r}" in v]
            if got:
                out[f"colreg_rule{r}"] = all(got)
                allrules.append(all(got))
        if allrules:
            out["colreg_compliant"] = all(allrules)
    if route is not None and len(route) >= 2:
        wp = np.asarray(route, dtype=float)
        t_arr = arrival_time(own.t, own.x, own.y, wp)
        upto = own.t <= t_arr if math.isfinite(t_arr) else np.ones(n, dtype=bool)
        out["route_deviation_max_m"] = finite_max(polyline_distance(own.x[upto], own.y[upto],
                                                                    wp))
        if baseline_arrival_s is not None:
            out["time_lost_s"] = t_arr - float(baseline_arrival_s)
    return out


def _nan_if_not_finite(a: Array) -> Array:
    """``a`` as floats with inf entries made NaN: a diverged row is left out whether it
    failed to inf or to NaN (its inf would reach the neighbours' SOG and COG)."""
    a = np.asarray(a, dtype=float)
    return np.where(np.isfinite(a), a, np.nan)


def _over_ground(t: Array, x: Array, y: Array) -> tuple[Array, Array]:
    """SOG and COG from positions (central differences), m/s and rad."""
    if t.size < 2:
        return np.zeros_like(t), np.zeros_like(t)
    vn, ve = np.gradient(x, t), np.gradient(y, t)
    return np.hypot(vn, ve), np.arctan2(ve, vn)


@quiet_nonfinite
def colav(ctx: Any, scenario: Any = None) -> dict[str, float | bool]:
    """The ``colav`` metric set of a run context (module docstring).

    Parameters
    ----------
    ctx : RunContext
        ``log``, ``plant``, ``traffic``, ``reference``, ``options`` and
        ``without_traffic()`` are read.
    scenario : Scenario, optional
        Given only by an engine that calls metric sets as ``fn(log, scenario)``:
        such an engine has no traffic, so the set has nothing to measure (empty).
    """
    if scenario is not None or not getattr(ctx, "traffic", ()):
        return {}
    log = ctx.log
    n = int(getattr(log, "n_valid", log.time.size))
    t = np.asarray(log.time[:n], dtype=float)
    x, y, psi = (_nan_if_not_finite(log.state(s)[:n]) for s in ("x", "y", "psi"))
    sog, cog = _over_ground(t, x, y)
    plant = ctx.plant
    outline = plant.outline() if hasattr(plant, "outline") else None
    own = ShipTrack("own", t, x, y, psi, sog, cog, float(plant.length), float(plant.beam),
                    outline)
    targets = []
    for info in ctx.traffic:
        pre = f"traffic.{info.name}."
        tx, ty = (_nan_if_not_finite(log.series(pre + s)[:n]) for s in ("x", "y"))
        tpsi = _nan_if_not_finite(log.series(pre + "psi")[:n])
        if log.has(pre + "sog") and log.has(pre + "cog"):
            tsog = _nan_if_not_finite(log.series(pre + "sog")[:n])
            tcog = _nan_if_not_finite(log.series(pre + "cog")[:n])
        else:
            tsog, tcog = _over_ground(t, tx, ty)
        shape = getattr(info, "outline", None)  # the target plant's hull, None: L and B
        targets.append(ShipTrack(str(info.name), t, tx, ty, tpsi, tsog, tcog,
                                 float(info.length), float(info.beam),
                                 None if shape is None else np.asarray(shape, dtype=float)))
    ref = ctx.reference or {}
    route = ref.get("waypoints")
    route = None if route is None else np.asarray(route, dtype=float)
    base = None
    if route is not None and len(route) >= 2:
        other = ctx.without_traffic()
        if other is not None:
            m = int(getattr(other, "n_valid", other.time.size))
            base = arrival_time(np.asarray(other.time[:m]), np.asarray(other.state("x")[:m]),
                                np.asarray(other.state("y")[:m]), route)
    opts = ColavOptions.from_options(ctx.options or {})
    return encounter_metrics(own, targets, route, base, opts)
