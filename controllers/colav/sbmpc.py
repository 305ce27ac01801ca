"""Scenario-based MPC collision avoidance (Johansen, Perez & Cristofaro 2016).

A finite set of behaviours, course offsets ``chi_ca`` (default -90..+90 deg in
15 deg steps) times speed factors ``P`` (default 0, 0.5, 1), each held over the
horizon and predicted with the ship's own response model
(:mod:`controllers.colav.prediction`); the targets move on straight lines from
their tracks with a position uncertainty that grows with time from the track
covariance. The behaviour of least cost is flown until the next decision.

Cost of a behaviour (every term dimensionless, so that none swamps the others
whatever the ship's size; Johansen et al. 2016, Eq. (3)-(9), re-scaled):

``H = max_i [ k_coll max_t (C_i R_i(t)) + kappa mu_i ] + kappa_so S
+ k_chi (chi_ca / 90 deg)^2 + k_P (1 - P) + k_dchi |chi_ca - chi_last| / 90 deg
+ k_dP |P - P_last|``

- ``R_i(t) = w(t) max(0, d_plan,i(t) / d_i(t) - 1)``: zero outside the planning
  distance ``d_plan,i(t) = (1 + margin) d_safe + n_sigma sigma_i(t)`` (``sigma_i``
  the per-axis position standard deviation of the target predicted from ``P``:
  ``sigma^2 = sigma_pos^2 + t^2 sigma_vel^2``), 1 at half of it; ``w(t) =
  (t_w / max(t, t_w))^p`` discounts distant events (``p = 0.5``, ``t_w = 120 s``).
  The distance is centre to centre.
- ``C_i = (1 + (|v_own - v_i| / (2 U_ref))^2) / 2``: the relative speed over the
  head-on closing speed of two ships at the reference speed (``C = 1`` in a
  head-on at equal speeds), floored at 1/2 so that a slowly converging pair
  (parallel courses, overtaking) still counts. Neither the lengths nor the squared
  speed in m/s enter (the public NTNU SB-MPC scales by both lengths, and its
  collision term then swamps the COLREG and switching terms for 320 m ships).
- ``mu_i`` (COLREG, from :func:`plants.colreg.assess`, frozen at engagement):
  head-on: 1 for a turn to port or a starboard-to-starboard pass at the CPA
  (Rule 14); crossing give-way: 1 for passing ahead of the target (Rule 15), 0.5
  for a turn to port; crossing stand-on engaged (give-way ship not acting, TCPA
  below ``stand_on_tcpa``): 1 for a turn to port (Rule 17(c)); the side rules count
  only where the pass is within ``colreg_range`` (a distant pass breaks no rule).
  A give-way course change (head-on, crossing give-way, overtaking) smaller than
  ``apparent_turn`` (default 30 deg, Rule 8(b): large enough to be readily apparent)
  adds 0.5 (no change at all adds nothing:
  where it is safe no action is needed).
- ``S`` (stand-on, Rule 17(a)(i)): ``|chi_ca| / 90 deg + (1 - P)`` while a stand-on
  target is held (keep course and speed).
- asymmetric deviation: ``k_chi`` is ``k_chi_starboard`` for ``chi_ca >= 0`` and
  ``k_chi_port`` for ``chi_ca < 0``.

Defaults for a 320 m, 15.5 kn tanker (KVLCC2): ``safety_distance`` 1000 m (above
the 0.5 NM = 926 m the ship must keep), planning margin 0.4 (it covers the K-T
prediction's position error 600 s ahead, 330-345 m on the KVLCC2 loop after a
30 deg offset), horizon 900 s in 10 s
steps (the CPA of a target engaged at TCPA 900 s lies inside it), activation at
DCPA < 2 d_safe and less than 900 s before the planning distance is reached (15 min:
the KVLCC2 needs about 3 min and 1 km to
turn 60 deg), stand-on hold until 480 s before it, one decision every 5 s
(Johansen et al. re-plan every 5 s). Weights: ``k_coll = 10`` (a pass at the safety
distance, ``R = margin``, costs 4 with ``C = 1``: more than the deviation of the
widest turn), ``kappa = 3``, ``kappa_so = 1.5``, ``k_chi_starboard = 1``,
``k_chi_port = 1.5``, ``k_P = 2`` (a loaded tanker regains speed slowly and loses
steerage), ``k_dchi = 0.5``, ``k_dP = 0.5``.

Activation is by DCPA and TCPA together (the public NTNU SB-MPC gates by distance
only and a head-on pair reacts a minute before contact), and the prediction has
the ship's course response (its prediction assumed an instant course change).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from controllers.colav.prediction import OwnPrediction
from controllers.colav.targets import EncounterMemory, TargetView
from plants.colreg import ColregThresholds, Situation
from plants.errors import InputError

__all__ = ["SBMPC", "default_offsets", "DEFAULT_SPEED_FACTORS"]

#: speed factors of Johansen et al. (2016)
DEFAULT_SPEED_FACTORS = (0.0, 0.5, 1.0)

_HALF_PI = math.pi / 2.0


def default_offsets() -> np.ndarray:
    """Course offsets -90..+90 deg in 15 deg steps (Johansen et al. 2016), rad."""
    return np.radians(np.arange(-90.0, 90.0 + 1e-9, 15.0))


def _positive(name: str, value: Any, unit: str = "") -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise InputError(f"{name} = {value!r}: expected a finite number > 0 {unit}".rstrip())
    return v


def _nonneg(name: str, value: Any) -> float:
    v = float(value)
    if not (math.isfinite(v) and v >= 0.0):
        raise InputError(f"{name} = {value!r}: expected a finite number >= 0")
    return v


class SBMPC:
    """Scenario-based MPC avoidance layer (module docstring for the cost and defaults).

    Parameters
    ----------
    predictor : NomotoPrediction or PlantPrediction
        Own-ship model (``predict(own, course, speed, offsets, factors, dt, n)``).
    course_offsets : array_like, optional
        rad (default :func:`default_offsets`); must contain 0.
    speed_factors : array_like, optional
        Fractions of the nominal speed (default 0, 0.5, 1); must contain 1.
    horizon : float
        s.
    dt : float
        Prediction step, s.
    rate_hz : float
        Decision rate, Hz.
    safety_distance : float
        m, centre to centre: the distance the layer plans to keep.
    margin : float
        Planning distance is ``(1 + margin) safety_distance`` plus ``n_sigma``
        standard deviations of the target position.
    n_sigma : float
    activation_dcpa, activation_tcpa : float, optional
        m (default ``2 safety_distance``), s (default 900).
    stand_on_tcpa : float
        s.
    colreg_range : float, optional
        m (default ``3 safety_distance``): side rules count for passes closer than this.
    thresholds : ColregThresholds, optional
    weights : mapping, optional
        Any of ``k_coll``, ``kappa``, ``kappa_so``, ``k_chi_starboard``,
        ``k_chi_port``, ``k_P``, ``k_dchi``, ``k_dP``, ``p``, ``t_w`` (module docstring).
    speed_reference : float, optional
        ``U_ref``, m/s, of the collision cost (default the nominal speed of each decision).
    apparent_turn : float
        rad: smaller give-way course changes are penalised (Rule 8(b)).
    return_angle : float
        rad: the path follower's intercept angle back to the route after an avoidance
        (``AvoidanceLayer.return_angle``; 0: the guidance's own).
    """

    WEIGHTS = {"k_coll": 10.0, "kappa": 3.0, "kappa_so": 1.5, "k_chi_starboard": 1.0,
               "k_chi_port": 1.5, "k_P": 2.0, "k_dchi": 1.0, "k_dP": 0.5, "p": 0.5,
               "t_w": 120.0}

    def __init__(self, predictor: Any, course_offsets: ArrayLike | None = None,
                 speed_factors: ArrayLike | None = None, horizon: float = 900.0,
                 dt: float = 10.0, rate_hz: float = 0.2, safety_distance: float = 1000.0,
                 margin: float = 0.4, n_sigma: float = 2.0,
                 activation_dcpa: float | None = None, activation_tcpa: float = 900.0,
                 stand_on_tcpa: float = 480.0, colreg_range: float | None = None,
                 thresholds: ColregThresholds | None = None,
                 weights: Mapping[str, float] | None = None,
                 speed_reference: float | None = None,
                 apparent_turn: float = math.radians(30.0),
                 return_angle: float = math.radians(30.0)) -> None:
        if not callable(getattr(predictor, "predict", None)):
            raise InputError(f"predictor = {predictor!r}: expected an own-ship predictor "
                             "(controllers.colav.prediction)")
        self.predictor = predictor
        off = default_offsets() if course_offsets is None else np.asarray(
            course_offsets, dtype=float).ravel()
        fac = np.asarray(DEFAULT_SPEED_FACTORS if speed_factors is None else speed_factors,
                         dtype=float).ravel()
        if off.size == 0 or not np.all(np.isfinite(off)) or np.any(np.abs(off) > math.pi) \
                or not np.any(np.abs(off) < 1e-12):
            raise InputError(f"course_offsets = {np.degrees(off).tolist()} deg: expected "
                             "finite offsets within +-180 deg including 0")
        if fac.size == 0 or not np.all(np.isfinite(fac)) or np.any(fac < 0) or np.any(
                fac > 1.5) or not np.any(np.abs(fac - 1.0) < 1e-12):
            raise InputError(f"speed_factors = {fac.tolist()}: expected factors in [0, 1.5] "
                             "including 1")
        self.offsets, self.factors = off, fac
        self.horizon = _positive("horizon", horizon, "s")
        self.dt = _positive("dt", dt, "s")
        self.n = max(1, int(round(self.horizon / self.dt)))
        self.rate_hz = _positive("rate_hz", rate_hz, "Hz")
        self.safety_distance = _positive("safety_distance", safety_distance, "m")
        self.margin = _nonneg("margin", margin)
        self.n_sigma = _nonneg("n_sigma", n_sigma)
        self.activation_dcpa = (2.0 * self.safety_distance if activation_dcpa is None
                                else _positive("activation_dcpa", activation_dcpa, "m"))
        self.activation_tcpa = _positive("activation_tcpa", activation_tcpa, "s")
        self.stand_on_tcpa = _nonneg("stand_on_tcpa", stand_on_tcpa)
        self.colreg_range = (3.0 * self.safety_distance if colreg_range is None
                             else _positive("colreg_range", colreg_range, "m"))
        w = dict(self.WEIGHTS)
        for k, v in dict(weights or {}).items():
            if k not in w:
                raise InputError(f"weights: unknown key {k!r}; known: {', '.join(w)}")
            w[k] = _nonneg(f"weights.{k}", v)
        self.weights = w
        self.speed_reference = (None if speed_reference is None
                                else _positive("speed_reference", speed_reference, "m/s"))
        self.memory = EncounterMemory(self.activation_dcpa, self.activation_tcpa,
                                      (1.0 + self.margin) * self.safety_distance,
                                      self.stand_on_tcpa, thresholds)
        t = np.arange(self.n + 1) * self.dt
        self._t = t
        self._tw = (w["t_w"] / np.maximum(t, w["t_w"])) ** w["p"] if w["t_w"] > 0 else \
            np.ones_like(t)
        on, fa = np.meshgrid(off, fac, indexing="ij")
        k_chi = np.where(on >= 0.0, w["k_chi_starboard"], w["k_chi_port"])
        self._deviation = k_chi * (on / _HALF_PI) ** 2 + w["k_P"] * (1.0 - fa)
        self._stand_on = np.abs(on) / _HALF_PI + (1.0 - fa)
        self.apparent_turn = _nonneg("apparent_turn", apparent_turn)
        self.return_angle = _nonneg("return_angle", return_angle)
        #: a commanded course within this of the start course is no course change, rad
        #: (the 5 deg manoeuvre threshold of the encounter metrics)
        self.manoeuvre_tolerance = math.radians(5.0)
        self._buffers: tuple[Any, tuple[np.ndarray, ...]] | None = None
        self.reset()

    # ------------------------------------------------------------------ protocol
    def reset(self) -> None:
        """Forget the last behaviour and the encounters."""
        self.memory.reset()
        self.last = (0.0, 1.0)
        self._course_ref: float | None = None  # own course when the encounter began, rad
        self._diag: dict[str, float] = {"colav_active": 0.0, "colav_offset": 0.0,
                                        "colav_speed_factor": 1.0, "colav_cost": 0.0,
                                        "colav_targets": 0.0, "colav_held": 0.0,
                                        "colav_min_pred_distance": math.nan}
        self.last_costs: np.ndarray | None = None

    def diagnostics(self) -> dict[str, float]:
        """Offset (rad), speed factor, cost, engaged targets, least predicted distance (m)."""
        return dict(self._diag)

    def decide(self, t: float, own: Mapping[str, float], tracks: Sequence[Any],
               nominal: Mapping[str, float]) -> dict[str, float]:
        """The course (rad) and speed (m/s) to fly (``AvoidanceLayer.decide``)."""
        course_nom = float(nominal["course"])
        speed_nom = float(nominal["speed"])
        views = self.memory.update(own, tracks)
        engaged = [v for v in views if v.engaged]
        held = [v for v in views if v.held]
        if not engaged:
            self.last = (0.0, 1.0)
            self.last_costs = None
            self._course_ref = None
            self._diag = {"colav_active": 0.0, "colav_offset": 0.0, "colav_speed_factor": 1.0,
                          "colav_cost": 0.0, "colav_targets": 0.0,
                          "colav_held": float(len(held)),
                          "colav_min_pred_distance": math.nan}
            return {"course": course_nom, "speed": speed_nom}
        if self._course_ref is None:
            self._course_ref = float(own.get("cog", own.get("psi", course_nom)))
        pred = self.predictor.predict(own, course_nom, speed_nom, self.offsets, self.factors,
                                      self.dt, self.n)
        cost, dmin = self.costs(pred, engaged, held, speed_nom, course_nom)
        i, j = np.unravel_index(int(np.argmin(cost)), cost.shape)
        off, fac = float(self.offsets[i]), float(self.factors[j])
        self.last = (off, fac)
        self.last_costs = cost
        course = float((course_nom + off + math.pi) % (2.0 * math.pi) - math.pi)
        self._diag = {"colav_active": 1.0, "colav_offset": off, "colav_speed_factor": fac,
                      "colav_cost": float(cost[i, j]), "colav_targets": float(len(engaged)),
                      "colav_held": float(len(held)),
                      "colav_min_pred_distance": float(dmin[i, j])}
        return {"course": course, "speed": fac * speed_nom}

    # ------------------------------------------------------------------ cost
    def costs(self, pred: OwnPrediction, engaged: Sequence[TargetView],
              held: Sequence[TargetView], speed_nom: float,
              course_nom: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Cost of every behaviour, shape (n_offsets, n_factors), and the least predicted
        distance to an engaged target, m.

        ``course_nom`` (rad): the nominal course of the decision; the course-change rules
        (to port, readily apparent) are measured on the commanded course ``course_nom +
        chi_ca`` from the own course at the encounter's start; without it, on the offsets.
        """
        w = self.weights
        t = self._t
        ref = 0.0 if course_nom is None or self._course_ref is None else self._course_ref
        cmd = self.offsets if course_nom is None else course_nom + self.offsets
        turn = (cmd - ref + math.pi) % (2.0 * math.pi) - math.pi       # from the start course
        tol = self.manoeuvre_tolerance
        port = (turn < -tol)[:, None]
        small = ((np.abs(turn) > tol) & (np.abs(turn) < self.apparent_turn - 1e-9))[:, None]
        tx = np.array([[v.x, v.y, v.vn, v.ve, v.sigma_pos, v.sigma_vel] for v in engaged])
        px = tx[:, 0:1] + tx[:, 2:3] * t[None, :]                      # (T, N+1)
        py = tx[:, 1:2] + tx[:, 3:4] * t[None, :]
        sig = np.sqrt(tx[:, 4:5] ** 2 + (tx[:, 5:6] * t[None, :]) ** 2)
        d_plan = (1.0 + self.margin) * self.safety_distance + self.n_sigma * sig  # (T, N+1)
        nc, ns, m = pred.x.shape
        nt = len(engaged)
        nb = nc * ns
        dx, dy, d, tmp, row, own_row = self._work(nb, nt, m)          # (nc ns, T, N+1)
        np.subtract(px, pred.x.reshape(nb, 1, m), out=dx)
        np.subtract(py, pred.y.reshape(nb, 1, m), out=dy)
        np.multiply(dx, dx, out=d)
        d += np.multiply(dy, dy, out=tmp)
        np.sqrt(d, out=d)
        np.maximum(d, 1.0, out=d)
        # the closest predicted approach per behaviour and target: one flat gather each
        k = np.argmin(d, axis=-1).ravel()                               # (nc ns T,)
        at = k + row
        shape = (nc, ns, nt)
        dmin = d.ravel().take(at).reshape(shape)
        rx = dx.ravel().take(at).reshape(shape)                         # target - own at CPA
        ry = dy.ravel().take(at).reshape(shape)
        k += own_row
        chi = np.ascontiguousarray(pred.course).ravel().take(k).reshape(shape)
        risk = np.divide(d_plan, d, out=tmp)
        risk -= 1.0
        np.maximum(risk, 0.0, out=risk)
        if risk.any():
            risk *= self._tw
            u_ref = self.speed_reference or max(speed_nom, 0.5)
            # relative velocity on the buffers of dx, dy (read above), from the
            # prediction's own velocity (speed cos(course), speed sin(course))
            C = np.subtract(pred.vn.reshape(nb, 1, m), tx[:, 2:3], out=dx)
            C *= C
            rve = np.subtract(pred.ve.reshape(nb, 1, m), tx[:, 3:4], out=dy)
            rve *= rve
            C += rve
            C *= 0.5 / (2.0 * u_ref) ** 2
            C += 0.5
            C *= risk
            coll = w["k_coll"] * np.max(C, axis=-1).reshape(shape)    # (nc, ns, T)
        else:
            coll = np.zeros(shape)
        mu = self._colreg(engaged, rx, ry, chi, dmin, port, small)     # (nc, ns, T)
        cost = np.max(coll + w["kappa"] * mu, axis=-1)
        if held:
            cost = cost + w["kappa_so"] * self._stand_on
        off_l, fac_l = self.last
        cost = cost + self._deviation + w["k_dchi"] * np.abs(self.offsets[:, None] - off_l) \
            / _HALF_PI + w["k_dP"] * np.abs(self.factors[None, :] - fac_l)
        return cost, np.min(dmin, axis=-1)

    def _work(self, nb: int, nt: int, m: int) -> tuple[np.ndarray, ...]:
        """Buffers of the cost, (nb, nt, m) each, kept across decisions, and the flat
        offsets of row (b, i) in them and of row b in the prediction, (nb nt,)."""
        key = (nb, nt, m)
        if self._buffers is None or self._buffers[0] != key:
            bufs = tuple(np.empty(key) for _ in range(4))
            row = np.arange(nb * nt) * m
            own_row = np.repeat(np.arange(nb) * m, nt)
            self._buffers = (key, (*bufs, row, own_row))
        return self._buffers[1]

    def _colreg(self, engaged: Sequence[TargetView], rx: np.ndarray, ry: np.ndarray,
                chi: np.ndarray, dmin: np.ndarray, port: np.ndarray,
                small: np.ndarray) -> np.ndarray:
        """COLREG indicator ``mu`` per behaviour and target (module docstring).

        ``rx``, ``ry``: target minus own position at the predicted CPA, m; ``chi``: own
        course there, rad; all (n_offsets, n_factors, n_targets). ``port``, ``small``:
        (n_offsets, 1), the commanded course to port of the start course, and a course
        change that is not readily apparent.
        """
        mu = np.zeros(rx.shape)
        near = dmin < self.colreg_range
        for i, v in enumerate(engaged):
            if v.situation is Situation.HEAD_ON:
                starboard_pass = (np.cos(chi[..., i]) * ry[..., i]
                                  - np.sin(chi[..., i]) * rx[..., i]) > 0.0
                mu[..., i] = np.maximum(port, near[..., i] & starboard_pass) + 0.5 * small
            elif v.situation is Situation.CROSSING_GIVE_WAY:
                ahead = (-rx[..., i] * v.vn - ry[..., i] * v.ve) > 0.0  # own ahead at the CPA
                mu[..., i] = np.maximum(port, near[..., i] & ahead) + 0.5 * small
            elif v.situation is Situation.CROSSING_STAND_ON:
                mu[..., i] = port
            elif v.situation is Situation.OVERTAKING:
                mu[..., i] = 0.5 * small
        return mu
