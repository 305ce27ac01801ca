"""Observers on real records (the library behind ``workbench estimate``).

Runs an observer over an FRT-DS-ESSO record, feeding it the record's midship
positions as GNSS fixes (every sample, or thinned to ``--gnss-rate`` Hz) and,
for observers that take it, the record's heading as a heading measurement.
The estimate is compared with the record's own speed ``sqrt(u^2 + v^2)``,
course ``psi + atan2(v, u)`` and heading over the samples where the ship moves
(record speed above ``--min-speed``, after a ``--warmup``).

Observers (``--observer``):

``gnss-ekf``
    the 5-state GNSS-only EKF (Fossen 2022), positions only;
``heading-ekf``
    Nomoto heading EKF on the record heading (no SOG/COG: those keys are null);
``model-ekf``, ``model-ukf``
    the model-based EKF/UKF on positions and heading; the embedded model is
    a constant-velocity body-frame model (u, v, r random walks with the
    planar kinematics), or with ``--ship NAME`` the full plant of that ship
    driven by the record's rudder and propeller.

JSON keys: ``observer``, ``record``, ``sog_rms_error_mps``,
``cog_rms_error_deg``, ``heading_rms_error_deg``, ``samples`` (compared
samples), ``mean_speed_mps``, ``nis_mean``.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from observers.base import Observer
from observers.kalman import InnovationGate
from plants.angles import wrap_to_pi
from plants.errors import InputError
from workbench.data.records import Record

__all__ = ["OBSERVER_NAMES", "TUNED_GATE_PROBABILITY", "make_observer", "plant_embedded_model",
           "estimate_record"]

#: innovation-gate probability of ``estimate_record``, tuned on the tuning records
#: together with the process noise (:func:`workbench.data.ekf_tuning.tune_gnss_ekf`)
TUNED_GATE_PROBABILITY = 0.9999

OBSERVER_NAMES = ("gnss-ekf", "heading-ekf", "model-ekf", "model-ukf")


def _kinematic_model() -> Any:
    """Constant-velocity body-frame model: u' = v' = r' = 0 (+ kinematics)."""
    from plants.embedded import EmbeddedModel

    return EmbeddedModel.linear("constant_velocity", np.zeros((3, 3)), np.zeros((3, 1)),
                                ["u", "v", "r"], ["delta"],
                                info={"method": "kinematic random walk"})


def plant_embedded_model(plant: Any) -> Any:
    """The full plant (disturbances zero) as an :class:`~plants.embedded.EmbeddedModel`."""
    from plants.embedded import EmbeddedModel

    model = EmbeddedModel.from_plant(plant)
    model.info["method"] = "full plant, no wind"
    return model


def make_observer(name: str, rec: Record, r_pos: float, q_acc: float, q_rate: float,
                  ship: str | None = None) -> Observer:
    """Build observer ``name`` with noise settings for a record.

    Parameters
    ----------
    name : str
        One of :data:`OBSERVER_NAMES`.
    rec : Record
        The record (its first sample initialises the filter).
    r_pos : float
        GNSS position noise std per axis, m.
    q_acc : float
        Surge/sway acceleration noise std, m/s^2 (process noise).
    q_rate : float
        Yaw/course acceleration noise std, rad/s^2.
    ship : str, optional
        Ship whose full plant is the embedded model of ``model-ekf``/``model-ukf``.
    """
    from observers.gnss_ekf import GNSSEKF
    from observers.heading_ekf import HeadingEKF
    from observers.model_ekf import ModelEKF, ModelUKF

    h = rec.dt
    if name == "gnss-ekf":
        # Fossen's discrete form: P += (h E) Q_d (h E)^T, so Q_d = q^2 / h gives a
        # random walk of acceleration density q^2 independent of h.
        return GNSSEKF(Q=(q_acc**2 / h, q_rate**2 / h), R=(r_pos**2, r_pos**2), h=h,
                       alpha1=0.0, alpha2=0.0, P0=(r_pos**2, r_pos**2, 0.04, 1.0, 1e-4))
    if name == "heading-ekf":
        return HeadingEKF(K=0.0, T=30.0, q_r=q_rate**2, q_b=1e-12,
                          R_heading=math.radians(0.5) ** 2, P0=(0.01, 1e-4, 1e-12))
    if name in ("model-ekf", "model-ukf"):
        if ship:
            from plants.registry import load_ship

            model = plant_embedded_model(load_ship(ship))
        else:
            model = _kinematic_model()
        cls = ModelEKF if name == "model-ekf" else ModelUKF
        n = 6
        q = np.zeros(n)
        q[:3] = (1e-6, 1e-6, 1e-8)  # kinematics: small modelling error
        q[3:5] = q_acc**2
        q[5] = q_rate**2
        if len(model.state_names) > 3 and len(model.state_names) != n:
            raise InputError(f"ship {ship!r}: embedded model states {model.state_names} "
                             "are not (x, y, psi, u, v, r)")
        return cls(model, Q=q, R={"gnss": r_pos**2, "heading": math.radians(0.5) ** 2},
                   P0=(r_pos**2, r_pos**2, 0.01, 0.04, 0.04, 1e-4), h=h)
    raise InputError(f"--observer {name!r}: expected one of {', '.join(OBSERVER_NAMES)}")


def estimate_record(rec: Record, observer: str = "gnss-ekf", gnss_rate_hz: float | None = None,
                    r_pos: float = 0.01, q_acc: float = 0.005, q_rate: float = 0.005,
                    min_speed: float = 0.1, warmup: float = 20.0,
                    ship: str | None = None,
                    gate_probability: float = TUNED_GATE_PROBABILITY) -> dict[str, Any]:
    """Run an observer over a record and compare with the record's own motion.

    Parameters
    ----------
    rec : Record
        FRT-DS-ESSO record.
    observer : str
        Observer name (:data:`OBSERVER_NAMES`).
    gnss_rate_hz : float, optional
        GNSS fix rate, Hz (default: every record sample, 10 Hz).
    r_pos : float
        Position noise std per axis assumed by the filter, m.
    q_acc, q_rate : float
        Process-noise std of the accelerations, m/s^2 and rad/s^2. The defaults
        are the GNSS EKF's best grid point on the tuning records
        :data:`workbench.data.ekf_tuning.TUNING_RECORDS`; they are scored on the
        disjoint :data:`workbench.data.ekf_tuning.SCORING_RECORDS`
        (:func:`workbench.data.ekf_tuning.score_gnss_ekf`).
    min_speed : float
        Samples with record speed below this (m/s) are not compared (COG is
        undefined at rest).
    warmup : float
        Seconds from the start not compared (filter convergence).
    ship : str, optional
        Full-plant embedded model for the model-based filters.
    gate_probability : float
        Chi-square innovation gate of the filter's updates
        (:class:`observers.kalman.InnovationGate`), in (0, 1]; 1 disables it. The
        default is tuned with ``q_acc`` and ``q_rate`` on the tuning records.

    Returns
    -------
    dict
        ``observer``, ``record``, ``sog_rms_error_mps``, ``cog_rms_error_deg``,
        ``heading_rms_error_deg``, ``samples``, ``mean_speed_mps``, ``nis_mean``,
        ``wall_s``, and the estimate series under ``series`` (t, sog, cog, psi).
    """
    for n, v in (("r_pos", r_pos), ("q_acc", q_acc), ("q_rate", q_rate)):
        if not math.isfinite(v) or v <= 0:
            raise InputError(f"{n} = {v!r}: expected a finite number > 0")
    if not math.isfinite(min_speed) or min_speed < 0:
        raise InputError(f"--min-speed = {min_speed!r}: expected a number >= 0 m/s")
    if not math.isfinite(warmup) or warmup < 0:
        raise InputError(f"--warmup = {warmup!r}: expected a number >= 0 s")
    from plants.registry import load_ship
    from workbench.data.record_checks import check_record

    check_record(rec, load_ship(ship or "esso-osaka-3m"))  # the FRT-DS-ESSO records' ship
    every = 1
    if gnss_rate_hz is not None:
        if not math.isfinite(gnss_rate_hz) or gnss_rate_hz <= 0:
            raise InputError(f"--gnss-rate = {gnss_rate_hz!r}: expected a number > 0 Hz")
        every = max(1, int(round(1.0 / (gnss_rate_hz * rec.dt))))
    obs = make_observer(observer, rec, r_pos, q_acc, q_rate, ship)
    obs.innovation_gate = InnovationGate(gate_probability)  # type: ignore[attr-defined]
    sog_ref = np.hypot(rec.u, rec.v)
    cog_ref = np.asarray(wrap_to_pi(rec.psi + np.arctan2(rec.v, rec.u)))
    init = {"x": rec.x[0], "y": rec.y[0], "psi": rec.psi[0], "u": rec.u[0], "v": rec.v[0],
            "r": rec.r[0], "sog": sog_ref[0], "cog": cog_ref[0]}
    obs.reset(init)
    uses_gnss = "gnss" in obs.measurements
    uses_heading = "heading" in obs.measurements
    n = rec.t.size
    sog = np.full(n, np.nan)
    cog = np.full(n, np.nan)
    psi = np.full(n, np.nan)
    t0 = time.perf_counter()
    from observers.gnss_ekf import GNSSEKF

    steps = n
    if type(obs) is GNSSEKF:  # its own loop: the same arithmetic, less overhead
        sog, cog = obs.replay(rec.t, rec.x, rec.y, every)
        steps = 0
    for k in range(steps):
        if k > 0:
            obs.predict(float(rec.t[k] - rec.t[k - 1]),
                        {"delta": float(rec.delta[k - 1]), "n": float(rec.n[k - 1]),
                         "n_p": float(rec.n[k - 1])})
        if uses_gnss and k % every == 0:
            obs.update("gnss", np.array([rec.x[k], rec.y[k]]), float(rec.t[k]))
        if uses_heading:
            obs.update("heading", np.array([rec.psi[k]]), float(rec.t[k]))
        e = obs.estimate()
        sog[k] = e.get("sog", np.nan)
        cog[k] = e.get("cog", np.nan)
        psi[k] = e.get("psi", np.nan)
    wall = time.perf_counter() - t0
    mask = (sog_ref > min_speed) & (rec.t >= rec.t[0] + warmup)
    m = int(mask.sum())

    def rms(a: np.ndarray) -> float | None:
        a = a[mask]
        if m == 0 or not np.all(np.isfinite(a)):
            return None
        return float(np.sqrt(np.mean(a**2)))

    sog_e = rms(sog - sog_ref)
    cog_e = rms(np.asarray(wrap_to_pi(cog - cog_ref)))
    psi_e = rms(np.asarray(wrap_to_pi(psi - rec.psi)))
    logs = getattr(obs, "nis_log", None)
    nis_vals: list[float] = []
    if isinstance(logs, dict):
        for v in logs.values():
            nis_vals.extend(v)
    elif isinstance(logs, list):
        nis_vals = logs
    return {
        "observer": observer,
        "record": rec.name,
        "sog_rms_error_mps": sog_e,
        "cog_rms_error_deg": None if cog_e is None else math.degrees(cog_e),
        "heading_rms_error_deg": None if psi_e is None else math.degrees(psi_e),
        "samples": m,
        "mean_speed_mps": float(sog_ref[mask].mean()) if m else None,
        "nis_mean": float(np.mean(nis_vals)) if nis_vals else None,
        "wall_s": wall,
        "series": {"t": rec.t, "sog": sog, "cog": cog, "psi": psi,
                   "sog_ref": sog_ref, "cog_ref": cog_ref, "mask": mask},
    }
