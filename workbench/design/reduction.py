"""Reduced (embedded) models derived from a full plant, with their fit error.

The model a controller or observer carries is chosen by the requirement, and
is usually not the plant (seed paper, Section 4): a Nomoto model or a linear
Fossen 3-DOF model derived from the full plant

- by **linearisation** at the straight run (:func:`nomoto_model`,
  :func:`linear_3dof`, exact Jacobians from :mod:`workbench.design.linearize`), or
- by **fit** to a simulated standard manoeuvre (:func:`fitted_nomoto`, the
  zig-zag of the full plant identified with :func:`workbench.data.identify.fit_kt`),
- by **fit** to the full plant's right-hand side over an envelope
  (:func:`fit_berthing_model`, the low-speed 3-DOF model the berthing NMPC carries).

:func:`departure` reports how far a reduced model departs from the full plant
on a standard manoeuvre: the full plant's zig-zag rudder history is replayed on
the reduced model (open loop, the same rudder at the same instants) and the
heading and yaw-rate RMS and maximum errors are reported, together with both
models' zig-zag overshoots when the reduced model is itself a plant.

Each result is a :class:`ReducedModel`: the reduced model as a plant (for
simulation) and as a :class:`plants.embedded.EmbeddedModel` (its CasADi
expression for NMPC and EKF), with the departure in ``embedded.info``.

Linear Fossen 3-DOF model (Fossen 2021, Sec. 7.3): with nu = (u, v, r) and the
straight run nu0 = (U, 0, 0), delta0,

    nu' = A (nu - nu0) + B (tau - tau0),
    x' = u cos psi - v sin psi,  y' = u sin psi + v cos psi,  psi' = r,

where A = -M^-1 N and B = M^-1 b are the exact Jacobians of the full plant.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from plants.core import FastFunction, Plant, as_finite_vector, check_plant
from plants.embedded import EmbeddedModel
from plants.errors import InputError
from plants.nomoto import Nomoto1, Nomoto2
from plants.parameters import ParameterSet
from workbench.design.maneuvers import zigzag

__all__ = ["ReducedModel", "nomoto_model", "fitted_nomoto", "linear_3dof", "departure",
           "fit_berthing_model", "score_along_trajectories"]

Array = NDArray[np.float64]


@dataclass
class ReducedModel:
    """A reduced model of a full plant.

    Attributes
    ----------
    plant : Plant or None
        The reduced model as a plant (Nomoto models), for simulation.
    embedded : EmbeddedModel
        Its CasADi expression; ``info`` holds source, method, operating point,
        parameters and (after :func:`departure`) the fit error.
    parameters : dict
        Parameters of the reduced model (SI).
    """

    plant: Plant | None
    embedded: EmbeddedModel
    parameters: dict[str, Any]


def _cname(name: str) -> str:
    """A valid CasADi function name (letters, digits, single underscores)."""
    out = "".join(c if c.isalnum() else "_" for c in name)
    while "__" in out:
        out = out.replace("__", "_")
    return out if out[:1].isalpha() else f"m_{out}"


def _nomoto_plant(full: Plant, order: int, values: dict[str, float], method: str) -> Plant:
    base = {"L": full.length, "B": full.beam, "U0": values.pop("U0"),
            "delta_max": full.rudder_limit, "delta_rate": full.rudder_rate}
    model = "nomoto1" if order == 1 else "nomoto2"
    ps = ParameterSet(
        name=f"{full.name}-{model}", model=model, family="nomoto", values={**base, **values},
        provenance={"paper": f"derived from {full.name} ({full.params.citation}) by {method}"},
        description=f"{model} reduction of {full.name} by {method}",
    )
    return (Nomoto1 if order == 1 else Nomoto2)(ps)


def nomoto_model(full: Plant, speed: float | None = None, order: int = 1) -> ReducedModel:
    """Nomoto model of ``full`` by exact linearisation at a straight run.

    Parameters
    ----------
    full : Plant
        Any plant with a rudder ``delta`` and yaw rate ``r``.
    speed : float, optional
        Straight-run speed, m/s (default service speed).
    order : int
        1 (T r' + r = K delta with T = T1 + T2 - T3) or 2 (K, T1, T2, T3).

    Returns
    -------
    ReducedModel
    """
    if order not in (1, 2):
        raise InputError(f"order = {order!r}: expected 1 or 2")
    from workbench.design.linearize import nomoto_from_plant  # python-control: on use

    nom = nomoto_from_plant(full, speed)
    U = nom.speed
    tl = full.length / U
    if order == 1:
        vals = {"U0": U, "K_prime": nom.K_prime, "T_prime": nom.T_prime}
    else:
        if not (math.isfinite(nom.T1) and math.isfinite(nom.T2)) or nom.T2 == 0:
            raise InputError(f"{full.name} at {U} m/s has no real second-order Nomoto form "
                             f"(T1 = {nom.T1}, T2 = {nom.T2})")
        vals = {"U0": U, "K_prime": nom.K_prime, "T1_prime": nom.T1 / tl,
                "T2_prime": nom.T2 / tl, "T3_prime": nom.T3 / tl}
    plant = _nomoto_plant(full, order, dict(vals), "linearisation")
    emb = EmbeddedModel.from_plant(plant)
    emb.name = _cname(plant.name)
    emb.info.update({"source": full.name, "method": f"linearisation, Nomoto order {order}",
                     "speed": U, "parameters": nom.as_dict()})
    return ReducedModel(plant, emb, {**nom.as_dict(), "speed": U})


def fitted_nomoto(full: Plant, angle: float = math.radians(10.0),
                  speed: float | None = None) -> ReducedModel:
    """First-order Nomoto model fitted to the full plant's zig-zag (``angle``/``angle``).

    Parameters
    ----------
    full : Plant
    angle : float
        Zig-zag rudder and switching angle, rad (default 10 deg).
    speed : float, optional
        Approach speed, m/s.

    Returns
    -------
    ReducedModel
        Nomoto1 with K, T from :func:`workbench.data.identify.fit_kt` (the fitted
        rudder offset, 0 for a symmetric plant, is in ``parameters``).
    """
    res = zigzag(full, angle, speed=speed)
    tr = res.trajectory
    nav = full.nav_indices()
    X = tr.x
    if "u" in nav:
        v = X[:, nav["v"]] if "v" in nav else 0.0
        U = float(np.mean(np.hypot(X[:, nav["u"]], v)))
    else:
        U = full.service_speed
    from workbench.data.identify import YawData, fit_kt  # python-control: imported on use

    d = YawData(tr.t, X[:, nav["psi"]], X[:, nav["r"]], tr.input("delta"), U, full.name,
                (0.0, float(tr.t[-1])))
    fit = fit_kt(d)
    K, T = fit["K"], fit["T"]
    vals = {"U0": U, "K_prime": K * full.length / U, "T_prime": T * U / full.length}
    plant = _nomoto_plant(full, 1, dict(vals), f"fit to a {math.degrees(angle):.3g} deg zig-zag")
    emb = EmbeddedModel.from_plant(plant)
    emb.name = _cname(plant.name)
    emb.info.update({"source": full.name, "method": "fit to simulated zig-zag", "speed": U,
                     "parameters": {"K": K, "T": T}})
    return ReducedModel(plant, emb, {"K": K, "T": T, **vals, "delta0": fit["delta0"]})


def linear_3dof(full: Plant, speed: float | None = None) -> ReducedModel:
    """Linear Fossen 3-DOF model of ``full`` at a straight run (module docstring).

    Parameters
    ----------
    full : Plant
        A plant with states u, v, r (and x, y, psi).
    speed : float, optional
        m/s.

    Returns
    -------
    ReducedModel
        ``plant`` is None; ``embedded`` has states x, y, psi, u, v, r and the
        full plant's inputs; ``parameters`` holds A, B, nu0 and tau0.
    """
    for n in ("u", "v", "r"):
        full.state_index(n)
    from workbench.design.linearize import linearize, straight_run  # python-control: on use

    op = straight_run(full, speed)
    vel = ["u", "v", "r"]
    sysl = linearize(full, op, states=vel)
    A = np.asarray(sysl.A)
    B = np.asarray(sysl.B)
    nu0 = np.array([op.x[full.state_index(n)] for n in vel])
    tau0 = op.u.copy()
    info = {"source": full.name, "method": "linearisation, linear Fossen 3-DOF",
            "speed": op.info["speed"]}
    emb = EmbeddedModel.linear_velocity(_cname(f"{full.name}_lin3dof"), A, B, nu0, tau0,
                                        list(full.input_names), kinematics=True, info=info)
    return ReducedModel(None, emb, {"A": A, "B": B, "nu0": nu0, "tau0": tau0})


def _replay(emb: EmbeddedModel, x0: Array, U: Array, h: float) -> Array:
    """Integrate an embedded model with a held input sequence (RK4, step h)."""
    F = emb.discretize(h)
    X = np.empty((U.shape[0], emb.nx))
    X[0] = x0
    fast = FastFunction(F)
    for k in range(U.shape[0] - 1):
        X[k + 1] = fast(X[k], U[k])
    return X


def departure(full: Plant, reduced: ReducedModel, angle: float = math.radians(10.0),
              speed: float | None = None) -> dict[str, float]:
    """How far ``reduced`` departs from ``full`` on the ``angle``/``angle`` zig-zag.

    The full plant's zig-zag rudder history is replayed on the reduced model
    from the same initial heading and yaw rate; the errors are stored in
    ``reduced.embedded.info["departure"]`` as well.

    Parameters
    ----------
    full : Plant
    reduced : ReducedModel
    angle : float
        Zig-zag angle, rad (default 10 deg: the IMO 10/10 test).
    speed : float, optional
        Approach speed, m/s.

    Returns
    -------
    dict
        ``rmse_psi`` and ``max_err_psi`` [rad], ``rmse_r`` [rad/s], ``duration``
        [s]; with a reduced plant also ``first_overshoot_deg`` of both
        (``full_first_overshoot_deg``, ``reduced_first_overshoot_deg``).
    """
    res = zigzag(full, angle, speed=speed)
    tr = res.trajectory
    h = float(tr.t[1] - tr.t[0])
    emb = reduced.embedded
    x0 = np.zeros(emb.nx)
    for i, n in enumerate(emb.state_names):
        if n in full.state_names:
            x0[i] = tr.x[0, full.state_index(n)]
    U = np.zeros((tr.u.shape[0], emb.nu))
    for j, n in enumerate(emb.input_names):
        if n in full.input_names:
            U[:, j] = tr.u[:, full.input_index(n)]
        else:
            raise InputError(f"reduced model input {n!r} is not an input of {full.name}")
    X = _replay(emb, x0, U, h)
    psi_f = tr.x[:, full.state_index("psi")]
    r_f = tr.x[:, full.state_index("r")]
    psi_r = X[:, emb.index("psi")]
    r_r = X[:, emb.index("r")]
    out = {
        "rmse_psi": float(np.sqrt(np.mean((psi_r - psi_f) ** 2))),
        "max_err_psi": float(np.max(np.abs(psi_r - psi_f))),
        "rmse_r": float(np.sqrt(np.mean((r_r - r_f) ** 2))),
        "duration": float(tr.t[-1]),
        "full_first_overshoot_deg": float(res.metrics["first_overshoot_deg"]),
    }
    if reduced.plant is not None:
        rz = zigzag(reduced.plant, angle, h=h)
        out["reduced_first_overshoot_deg"] = float(rz.metrics["first_overshoot_deg"])
    emb.info["departure"] = {"manoeuvre": f"zigzag {math.degrees(angle):.3g}/"
                             f"{math.degrees(angle):.3g}", **out}
    return out


def _sabs(a: Any, eps: float) -> Any:
    """Smooth |a| = sqrt(a^2 + eps^2) (CasADi or numpy)."""
    if isinstance(a, ca.SX | ca.MX | ca.DM):
        return ca.sqrt(a * a + eps * eps)
    return np.sqrt(a * a + eps * eps)


def _features(nu_: Sequence[Any], inp: Sequence[Any], gamma: Any, scale: Sequence[float],
              trig: Any) -> list[Any]:
    """Regressors of the reduced berthing model (CasADi or numpy, elementwise).

    Hull (Yoshimura's low-speed form: linear-in-|u| and cross-flow quadratic terms),
    propeller (n|n| and n u of K_T(J) multiplied out), rudder (delta times the inflow
    dynamic pressure of propeller slipstream and ship speed), thrusters (n|n| and their
    loss with forward speed, Chislett & Bjorheden 1966) and the mean wind (Fujiwara's
    regression is a short Fourier series in the relative wind angle gamma).
    """
    u, v, r = nu_
    delta, n, nb, ns = inp
    su, sv, sr, sn = scale
    au, av, ar = _sabs(u, 1e-3 * su), _sabs(v, 1e-3 * sv), _sabs(r, 1e-3 * sr)
    an, anb, ans = _sabs(n, 1e-2 * sn), _sabs(nb, 1e-2 * sn), _sabs(ns, 1e-2 * sn)
    cg, sg = trig(gamma)
    c2, s2 = trig(2 * gamma)
    c3, s3 = trig(3 * gamma)
    return [
        u + 0 * v, v, r, u * au, v * av, r * ar, au * v, au * r, u * r, v * r, av * r, v * ar,
        u * v, au * av,
        n * an, n * u, n * au, delta * n * an, delta * u * au, delta * an * u, delta * v * au,
        nb * anb, ns * ans, nb / _sabs(nb, 1.0) * u * u, ns / _sabs(ns, 1.0) * u * u,
        nb * anb * u * u, ns * ans * u * u, delta, delta * au, delta * an, n * an * v,
        n * an * r, r * au * au,
        cg + 0 * u, sg + 0 * u, c2 + 0 * u, s2 + 0 * u, c3 + 0 * u, s3 + 0 * u,
        1.0 + 0 * u,
    ]


def fit_berthing_model(plant: Any, w: ArrayLike | None = None, envelope: Sequence[float] = (
        0.3, 0.1, 0.06), samples: int = 20000, seed: int = 0) -> EmbeddedModel:
    """Reduced low-speed 3-DOF model fitted to the plant's own right-hand side.

    The accelerations (u', v', r') are linear in the regressors of
    :func:`_features` (hull, propeller, rudder, thrusters, mean wind), fitted by
    least squares to the plant's x' = f(x, u, w) at ``samples`` random points of
    the berthing envelope (|u|, |v| in m/s and |r| in rad/s up to ``envelope``;
    every input over its full range; every heading, so that the relative wind
    angle is covered). The kinematics are exact. Absolute values are smoothed
    (sqrt(a^2 + eps^2)), so the model is smooth and its thrust terms keep a
    gradient at zero rpm. ``info["fit"]`` records the fit error on the fitting
    points (in sample); :func:`score_along_trajectories` adds the out-of-sample
    score along closed-loop runs as ``info["held_out"]``.

    Parameters
    ----------
    plant : Plant
        A ship plant with states x, y, psi, u, v, r and inputs delta, n, n_bt, n_st
        (any order) and optional disturbances wind_speed, wind_dir.
    w : array_like or None
        Disturbance vector held over the fit (the forecast mean wind), plant units.
    envelope : sequence of 3 floats
        Speed envelope (u m/s, v m/s, r rad/s).
    samples : int
        Number of fit points.
    seed : int
        Seed of the sampling (the fit is deterministic).

    Returns
    -------
    EmbeddedModel
        States ``x, y, psi, u, v, r``; inputs as the plant's.
    """
    check_plant(plant)
    need_x = ("x", "y", "psi", "u", "v", "r")
    need_u = ("delta", "n", "n_bt", "n_st")
    for n_ in need_x:
        plant.state_index(n_)
    for n_ in need_u:
        plant.input_index(n_)
    wv = as_finite_vector(w, plant.nw, "w")
    wind_dir = float(wv[plant.disturbance_names.index("wind_dir")]) \
        if "wind_dir" in plant.disturbance_names else 0.0
    rng = np.random.Generator(np.random.PCG64(seed))
    lo, hi = plant.input_bounds()
    X = np.zeros((samples, plant.nx))
    Ui = np.zeros((samples, plant.nu))
    for j, n_ in enumerate(("u", "v", "r")):
        X[:, plant.state_index(n_)] = rng.uniform(-1, 1, samples) * envelope[j]
    # mostly ahead at low speed: half of the points in the forward approach band
    fwd = rng.random(samples) < 0.5
    X[fwd, plant.state_index("u")] = rng.uniform(0.0, envelope[0], int(fwd.sum()))
    X[:, plant.state_index("psi")] = rng.uniform(-math.pi, math.pi, samples)
    for i in range(plant.nu):
        Ui[:, i] = rng.uniform(lo[i], hi[i], samples)
    Fm = plant.f.map(samples)
    Xd = np.asarray(Fm(X.T, Ui.T, np.tile(wv[:, None], (1, samples))), dtype=float).T
    iu, iv, ir = (plant.state_index(n_) for n_ in ("u", "v", "r"))
    inp = [Ui[:, plant.input_index(n_)] for n_ in need_u]
    gamma = wind_dir - X[:, plant.state_index("psi")]
    scale = (envelope[0], envelope[1], envelope[2], float(hi[plant.input_index("n")]))

    def np_trig(a: Any) -> tuple[Any, Any]:
        return np.cos(a), np.sin(a)

    Phi = np.column_stack(_features([X[:, iu], X[:, iv], X[:, ir]], inp, gamma, scale, np_trig))
    coef = []
    errors = {}
    for name, k in (("u", iu), ("v", iv), ("r", ir)):
        y = Xd[:, k]
        c, *_ = np.linalg.lstsq(Phi, y, rcond=None)
        coef.append(c)
        resid = y - Phi @ c
        errors[f"{name}dot_rms"] = float(np.sqrt(np.mean(resid**2)))
        errors[f"{name}dot_r2"] = float(1.0 - np.var(resid) / max(np.var(y), 1e-300))
    xs = ca.SX.sym("x", 6)
    us = ca.SX.sym("u", plant.nu)
    psi, u, v, r = xs[2], xs[3], xs[4], xs[5]
    uin = [us[plant.input_index(n_)] for n_ in need_u]

    def ca_trig(a: Any) -> tuple[Any, Any]:
        return ca.cos(a), ca.sin(a)

    phi = ca.vertcat(*_features([u, v, r], uin, wind_dir - psi, scale, ca_trig))
    acc = [ca.dot(ca.DM(c), phi) for c in coef]
    xdot = ca.vertcat(u * ca.cos(psi) - v * ca.sin(psi), u * ca.sin(psi) + v * ca.cos(psi), r,
                      *acc)
    f = ca.Function("emb_reduced_berthing", [xs, us], [xdot], ["x", "u"], ["xdot"])
    return EmbeddedModel("reduced_berthing", f, list(need_x), plant.input_names,
                         {"source": plant.name, "method": "least-squares fit to the plant RHS",
                          "envelope": list(envelope), "samples": samples, "seed": seed,
                          "fit": errors, "disturbances": wv.tolist()})


def _r2(y: Array, yhat: Array) -> tuple[float, float]:
    resid = y - yhat
    return (float(1.0 - np.sum(resid**2) / max(float(np.sum((y - np.mean(y)) ** 2)), 1e-300)),
            float(np.sqrt(np.mean(resid**2))))


def score_along_trajectories(model: EmbeddedModel, plant: Plant, logs: Sequence[Any],
                             label: str = "held_out", forecast: ArrayLike | None = None,
                             runs: Sequence[str] | None = None) -> dict[str, Any]:
    """Out-of-sample score of an embedded model along logged runs of the full plant.

    At every tick of every run, the model's accelerations u', v', r' at the true
    state and the actual (post-actuator) inputs are compared with the full plant's
    right-hand side there. Two references:

    - ``udot_r2`` ... with the plant's disturbances as logged (the wind the ship
      actually felt, gusts included): how well the model predicts the motion;
    - ``udot_r2_forecast`` ... with the disturbances held at ``forecast`` (the
      model's own wind): the model-form error alone.

    R^2 = 1 - sum (y - y_model)^2 / sum (y - mean y)^2 over all ticks of all runs;
    RMS in m/s^2 (u', v') and rad/s^2 (r'). The result is stored in
    ``model.info[label]`` as well, beside the in-sample ``fit``.

    Parameters
    ----------
    model : EmbeddedModel
        With states x, y, psi, u, v, r (in any order) and the plant's inputs.
    plant : Plant
        The full plant the runs simulated.
    logs : sequence of RunLog
        Closed-loop runs (:attr:`workbench.sim.engine.RunResult.log`) the model
        was not fitted on.
    label : str
        Key in ``model.info``.
    forecast : array_like, optional
        Disturbance vector of the model-form reference (default
        ``model.info["disturbances"]``, else zeros).
    runs : sequence of str, optional
        Names of the runs (for instance the seeds), recorded with the score.

    Returns
    -------
    dict
        ``udot_r2``, ``vdot_r2``, ``rdot_r2``, ``udot_rms`` ..., the same with the
        suffix ``_forecast``, ``samples`` and ``runs``.
    """
    if not logs:
        raise InputError("logs is empty; expected at least one closed-loop run")
    if list(model.input_names) != list(plant.input_names):
        raise InputError(f"model inputs {model.input_names} differ from the plant's "
                         f"{plant.input_names}")
    if forecast is None:
        d = model.info.get("disturbances")
        if isinstance(d, Mapping):
            d = [d[n] for n in plant.disturbance_names]
        forecast = np.zeros(plant.nw) if d is None else d
    wf = np.asarray(forecast, dtype=float)
    if wf.shape != (plant.nw,):
        raise InputError(f"forecast has shape {wf.shape}; expected ({plant.nw},)")
    Xs, Us, Ws = [], [], []
    for log in logs:
        n = log.n_valid
        if list(log.state_names) != list(plant.state_names):
            raise InputError(f"a log has states {log.state_names}; the plant {plant.state_names}")
        Xs.append(log.X[:n])
        Us.append(log.U_act[:n])
        Ws.append(log.W[:n])
    X, U, W = np.vstack(Xs), np.vstack(Us), np.vstack(Ws)
    ns = X.shape[0]
    if ns < 2:
        raise InputError(f"logs hold {ns} valid tick(s) in all; expected at least 2 "
                         "(R^2 needs a spread)")
    fp = plant.f.map(ns)
    true = np.asarray(fp(X.T, U.T, W.T), dtype=float).T
    ref_fc = np.asarray(fp(X.T, U.T, np.tile(wf[:, None], (1, ns))), dtype=float).T
    Xm = np.column_stack([X[:, plant.state_index(n)] for n in model.state_names])
    pred = np.asarray(model.f.map(ns)(Xm.T, U.T), dtype=float).T
    out: dict[str, Any] = {}
    for name in ("u", "v", "r"):
        ip, im = plant.state_index(name), model.index(name)
        out[f"{name}dot_r2"], out[f"{name}dot_rms"] = _r2(true[:, ip], pred[:, im])
        out[f"{name}dot_r2_forecast"], out[f"{name}dot_rms_forecast"] = _r2(ref_fc[:, ip],
                                                                           pred[:, im])
    out["samples"] = ns
    out["runs"] = list(runs) if runs is not None else len(logs)
    model.info[label] = out
    return out
