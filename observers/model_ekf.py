"""Model-based EKF and UKF for (x, y, psi, u, v, r) on an embedded model.

The filters carry a :class:`plants.embedded.EmbeddedModel` (a linear 3-DOF
model from ``workbench.design.linearize``, a Nomoto model, or the full plant) and
never import a concrete plant. If the model has only the velocity states
``u, v, r`` it is augmented with the planar kinematics

    x' = u cos psi - v sin psi,   y' = u sin psi + v cos psi,   psi' = r

(Fossen 2021, Handbook, Eq. 2.37). The step over ``dt`` is one RK4 step of the
CasADi model with the inputs held (:meth:`EmbeddedModel.step_expression`), so the
EKF's transition Jacobian is exact (CasADi algorithmic differentiation). The
process noise is ``Q dt`` from a continuous-time diagonal ``Q``.

Measurements (channel -> z):

- ``gnss``: antenna position ``[x, y] + R(psi) [l_x, l_y]`` (lever arm in the
  body frame, m),
- ``heading``: ``[psi]`` (residual wrapped),
- ``rot``: ``[r]``, ``log``: ``[u]``.

The UKF is filterpy's :class:`~filterpy.kalman.UnscentedKalmanFilter`
(Merwe scaled sigma points) with angle-aware state and measurement residuals
and a circular mean for heading (Wan & van der Merwe 2000; filterpy docs,
"Unscented Kalman filter", custom mean and residual functions).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from observers.base import Observer
from observers.consistency import as_matrix, nis
from observers.kalman import check_dt, gate_of, inflate, joseph_update, measurement
from plants.angles import wrap_to_pi
from plants.core import FastFunction
from plants.embedded import EmbeddedModel
from plants.errors import InputError, ShapeError

__all__ = ["ModelEKF", "ModelUKF", "augment_kinematics", "linear_velocity_model",
           "make_model_ekf", "make_model_ukf"]

Array = NDArray[np.float64]
_NAV = ("x", "y", "psi", "u", "v", "r")
_S = TypeVar("_S")  # what a step cache holds per step length


def augment_kinematics(model: EmbeddedModel) -> EmbeddedModel:
    """The model with ``x, y, psi`` kinematics added if it lacks them.

    The same as :meth:`plants.embedded.EmbeddedModel.with_kinematics`.

    Parameters
    ----------
    model : EmbeddedModel
        Must have states ``u, v, r`` (m/s, m/s, rad/s); if it already has
        ``x, y, psi`` it is returned unchanged.
    """
    return model.with_kinematics()


def _robust_sqrt(P: Array) -> Array:
    """Upper factor U with U^T U = P: Cholesky, or symmetric eigen-decomposition with
    eigenvalues clipped at 1e-12 of the largest when P has lost definiteness."""
    from scipy.linalg import cholesky

    try:
        return cholesky(P)
    except np.linalg.LinAlgError:
        lam, V = np.linalg.eigh(0.5 * (P + P.T))
        lam = np.maximum(lam, 1e-12 * max(float(lam.max()), 1e-300))
        return np.sqrt(lam)[:, None] * V.T


class _ModelFilter(Observer):
    """Shared set-up of the model-based filters."""

    measurements = ("gnss", "heading", "rot", "log")
    outputs = ("x", "y", "psi", "u", "v", "r", "sog", "cog", "course_rate")

    def __init__(self, model: EmbeddedModel, Q: ArrayLike, R: Mapping[str, ArrayLike],
                 P0: ArrayLike, u0: Mapping[str, float] | None = None,
                 lever_arm: ArrayLike = (0.0, 0.0), h: float = 0.1) -> None:
        self.model = augment_kinematics(model)
        n = self.model.nx
        self.idx = {k: self.model.index(k) for k in _NAV}
        self.Q = as_matrix("Q", Q, n)
        self.P0 = as_matrix("P0", P0, n)
        defaults = {"gnss": (4.0, 4.0), "heading": math.radians(0.5) ** 2,
                    "rot": math.radians(0.1) ** 2, "log": 0.01}
        sizes = {"gnss": 2, "heading": 1, "rot": 1, "log": 1}
        unknown = set(R) - set(sizes)
        if unknown:
            raise InputError(f"R: unknown channels {sorted(unknown)}; expected {sorted(sizes)}")
        self.R = {c: as_matrix(f"R[{c!r}]", R.get(c, defaults[c]), sizes[c]) for c in sizes}
        la = np.asarray(lever_arm, dtype=float)
        if la.shape != (2,):
            raise ShapeError(f"lever_arm: expected shape (2,), got {la.shape}")
        self.lever_arm = la
        if not math.isfinite(float(h)) or float(h) <= 0:
            raise InputError(f"h = {h!r}: expected a finite number > 0 s")
        self.h = float(h)
        self.u_default = np.zeros(self.model.nu)
        for k, v in (u0 or {}).items():
            if k not in self.model.input_names:
                raise InputError(f"u0: {k!r} is not an input of {self.model.input_names}")
            self.u_default[self.model.input_names.index(k)] = float(v)
        self._steps: dict[float, tuple[FastFunction, FastFunction]] = {}
        self._steps_jac: dict[float, FastFunction] = {}
        self._build_measurements()
        self.reset({})

    def _build_measurements(self) -> None:
        n = self.model.nx
        xs = ca.SX.sym("x", n)
        i = self.idx
        psi = xs[i["psi"]]
        lx, ly = float(self.lever_arm[0]), float(self.lever_arm[1])
        exprs = {
            "gnss": ca.vertcat(xs[i["x"]] + lx * ca.cos(psi) - ly * ca.sin(psi),
                               xs[i["y"]] + lx * ca.sin(psi) + ly * ca.cos(psi)),
            "heading": xs[i["psi"]],
            "rot": xs[i["r"]],
            "log": xs[i["u"]],
        }
        self._h = {c: ca.Function(f"h_{c}", [xs], [ca.densify(e), ca.densify(ca.jacobian(e, xs))])
                   for c, e in exprs.items()}
        self._hfast = {c: FastFunction(ca.Function(f"hf_{c}", [xs], [ca.densify(e)]))
                       for c, e in exprs.items()}
        # the same functions through the buffer interface (the EKF's update, every sample)
        self._hbuf = {c: FastFunction(f) for c, f in self._h.items()}

    def _cached_step(self, cache: dict[float, _S], dt: float,
                     make: Callable[[ca.SX, ca.SX, ca.SX], _S]) -> _S:
        """``make(x, u, x+)`` of the RK4 step over ``dt`` (sub-steps of at most
        :attr:`h` s), kept in ``cache`` by ``dt`` rounded to 1 ns; a cache of more
        than 32 step lengths is emptied before the next one is added."""
        key = round(dt, 9)
        if key not in cache:
            nsub = max(1, math.ceil(dt / self.h - 1e-9))
            xs = ca.SX.sym("x", self.model.nx)
            us = ca.SX.sym("u", self.model.nu)
            xn = self.model.step_expression(xs, us, dt, nsub)
            if len(cache) > 32:
                cache.clear()
            cache[key] = make(xs, us, xn)
        return cache[key]

    def _step_functions(self, dt: float) -> tuple[FastFunction, FastFunction]:
        def make(xs: ca.SX, us: ca.SX, xn: ca.SX) -> tuple[FastFunction, FastFunction]:
            Fx = ca.Function("Fx", [xs, us], [ca.densify(ca.jacobian(xn, xs))])
            Fd = ca.Function("Fd", [xs, us], [ca.densify(xn)])
            return FastFunction(Fd), FastFunction(Fx)

        return self._cached_step(self._steps, dt, make)

    def _step_and_jacobian(self, dt: float) -> FastFunction:
        """The step over ``dt`` and its Jacobian in one function (outputs ``x+``, ``A``).

        The same expression graph as :meth:`_step_functions` (``Fd`` and ``Fx``), so
        each output is the same operations on the same values, bit for bit; the RK4
        step is evaluated once instead of twice.
        """
        def make(xs: ca.SX, us: ca.SX, xn: ca.SX) -> FastFunction:
            return FastFunction(ca.Function("Fdx", [xs, us], [ca.densify(xn),
                                                              ca.densify(ca.jacobian(xn, xs))]))

        return self._cached_step(self._steps_jac, dt, make)

    def _inputs(self, inputs: Mapping[str, float] | None) -> Array:
        u = self.u_default.copy()
        for j, name in enumerate(self.model.input_names):
            if inputs and name in inputs:
                u[j] = float(inputs[name])
        return u

    def _measurement(self, channel: str, z: ArrayLike) -> Array | None:
        m = self.R[channel].shape[0] if channel in self.R else 0  # else: not a channel of ours
        return measurement(self, channel, z, m)

    def _nav_estimate(self, x: Array) -> dict[str, float]:
        out = {k: float(x[j]) for k, j in self.idx.items()}
        out["psi"] = float(wrap_to_pi(out["psi"]))
        u, v = out["u"], out["v"]
        out["sog"] = math.hypot(u, v)
        out["cog"] = float(wrap_to_pi(out["psi"] + math.atan2(v, u)))
        out["course_rate"] = out["r"]
        return out

    def reset(self, initial: Mapping[str, float]) -> None:
        """Start from ``initial`` by state name (missing ones 0)."""
        self.x = np.array([float(initial.get(k, 0.0)) for k in self.model.state_names])
        self.x[self.idx["psi"]] = wrap_to_pi(self.x[self.idx["psi"]])
        self.P = self.P0.copy()
        self.nis_log: dict[str, list[float]] = {c: [] for c in self.R}
        self._last = {f"nis_{c}": math.nan for c in self.R}

    def estimate(self) -> dict[str, float]:
        """x, y (m), psi (rad), u, v (m/s), r (rad/s), sog (m/s), cog (rad), course_rate."""
        return self._nav_estimate(self.x)

    def diagnostics(self) -> dict[str, float]:
        """Last NIS per channel and the trace of P."""
        return {**self._last, "trace_P": float(np.trace(self.P)), **gate_of(self).diagnostics()}


class ModelEKF(_ModelFilter):
    """Extended Kalman filter on an embedded model (exact CasADi Jacobians).

    Parameters
    ----------
    model : EmbeddedModel
        States include ``u, v, r`` (and ``x, y, psi``, else added).
    Q : array_like
        Continuous process-noise density: scalar, n diagonal values or (n, n),
        in state units squared per second.
    R : mapping
        Measurement noise by channel (``gnss`` m^2, ``heading`` rad^2,
        ``rot`` (rad/s)^2, ``log`` (m/s)^2); missing channels get defaults.
    P0 : array_like
        Initial covariance.
    u0 : mapping, optional
        Values of model inputs not given to :meth:`predict` (e.g. propeller rps).
    lever_arm : array_like, shape (2,)
        GNSS antenna position in the body frame (forward, starboard), m.
    h : float
        Largest RK4 sub-step, s.
    """

    def predict(self, dt: float, inputs: Mapping[str, float] | None = None) -> None:
        """Propagate over ``dt`` s with the model inputs held."""
        dt = check_dt(dt)
        if dt == 0.0:
            return
        F = self._step_and_jacobian(dt)
        x = F(self.x, self._inputs(inputs)).copy()
        # the dense Jacobian comes out of the buffer column-major
        A = F.res[1].reshape(self.model.nx, self.model.nx, order="F").copy()
        self.x = x
        self.x[self.idx["psi"]] = wrap_to_pi(self.x[self.idx["psi"]])
        self.P = A @ self.P @ A.T + self.Q * dt

    def update(self, channel: str, z: ArrayLike, t: float = math.nan) -> None:
        """Correct with a measurement of ``channel`` (see module docstring)."""
        zz = self._measurement(channel, z)
        if zz is None:
            return
        hf = self._hbuf[channel]
        hz = hf(self.x).copy()
        # the dense Jacobian comes out of the buffer column-major
        H = hf.res[1].reshape(zz.size, self.model.nx, order="F").copy()
        res = zz - hz
        if channel == "heading":
            res = np.asarray(wrap_to_pi(res), dtype=float)
        self.x, self.P, v = joseph_update(self.x, self.P, res, H, self.R[channel],
                                          gate_of(self))
        self.x[self.idx["psi"]] = wrap_to_pi(self.x[self.idx["psi"]])
        self.nis_log[channel].append(v)
        self._last[f"nis_{channel}"] = v


def _ukf_attribute(name: str, before: str) -> tuple[Any, Any]:
    """Getter and setter of ``name`` on the filterpy object ``ukf`` (``before`` until built)."""

    def get(self: Any) -> Array:
        return getattr(self.ukf, name) if hasattr(self, "ukf") else getattr(self, before)

    def set_(self: Any, value: Array) -> None:
        if hasattr(self, "ukf"):
            setattr(self.ukf, name, value)
        else:
            setattr(self, before, value)

    return get, set_


class ModelUKF(_ModelFilter):
    """Unscented Kalman filter (filterpy) on an embedded model.

    Same parameters as :class:`ModelEKF`, plus the Merwe sigma-point
    parameters ``alpha``, ``beta``, ``kappa`` (defaults 0.1, 2, 0 for
    ``kappa = 3 - n`` style spread small enough for ship states).
    """

    def __init__(self, model: EmbeddedModel, Q: ArrayLike, R: Mapping[str, ArrayLike],
                 P0: ArrayLike, u0: Mapping[str, float] | None = None,
                 lever_arm: ArrayLike = (0.0, 0.0), h: float = 0.1, alpha: float = 0.1,
                 beta: float = 2.0, kappa: float = 0.0) -> None:
        from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

        self._alpha, self._beta, self._kappa = float(alpha), float(beta), float(kappa)
        self._ukf_cls = UnscentedKalmanFilter
        self._points_cls = MerweScaledSigmaPoints
        super().__init__(model, Q, R, P0, u0, lever_arm, h)

    def _residual_x(self, a: Array, b: Array) -> Array:
        d = np.asarray(a, dtype=float) - b
        d[self.idx["psi"]] = wrap_to_pi(d[self.idx["psi"]])
        return d

    def _mean_x(self, sigmas: Array, Wm: Array) -> Array:
        m = Wm @ sigmas
        j = self.idx["psi"]
        m[j] = math.atan2(Wm @ np.sin(sigmas[:, j]), Wm @ np.cos(sigmas[:, j]))
        return m

    def _add_x(self, x: Array, dx: Array) -> Array:
        y = x + dx
        y[self.idx["psi"]] = wrap_to_pi(y[self.idx["psi"]])
        return y

    def _fx(self, x: Array, dt: float, u: Array) -> Array:
        F, _ = self._step_functions(dt)
        return F(x, u).copy()

    def reset(self, initial: Mapping[str, float]) -> None:
        """Start from ``initial`` by state name (missing ones 0)."""
        super().reset(initial)
        n = self.model.nx
        pts = self._points_cls(n, self._alpha, self._beta, self._kappa,
                               sqrt_method=_robust_sqrt, subtract=self._residual_x)
        ukf = self._ukf_cls(dim_x=n, dim_z=2, dt=self.h, fx=self._fx,
                            hx=lambda x: x[:2], points=pts, x_mean_fn=self._mean_x,
                            residual_x=self._residual_x, state_add=self._add_x)
        ukf.x = self.x.copy()
        ukf.P = self.P.copy()
        self.ukf = ukf

    x = property(*_ukf_attribute("x", "_x0"), doc="State estimate (the filterpy object's "
                 "``x`` once built).")
    P = property(*_ukf_attribute("P", "_P0"), doc="Covariance (the filterpy object's ``P`` "
                 "once built).")

    def predict(self, dt: float, inputs: Mapping[str, float] | None = None) -> None:
        """Propagate the sigma points over ``dt`` s with the inputs held."""
        dt = check_dt(dt)
        if dt == 0.0:
            return
        self.ukf.Q = self.Q * dt
        self.ukf.predict(dt=dt, u=self._inputs(inputs))

    def update(self, channel: str, z: ArrayLike, t: float = math.nan) -> None:
        """Correct with a measurement of ``channel`` (see module docstring)."""
        zz = self._measurement(channel, z)
        if zz is None:
            return
        hf = self._hfast[channel]

        def hx(x: Array) -> Array:
            return np.atleast_1d(hf(x).copy())

        if channel == "heading":
            def res_z(a: Array, b: Array) -> Array:
                return np.atleast_1d(np.asarray(wrap_to_pi(np.asarray(a) - b), dtype=float))

            def mean_z(s: Array, w: Array) -> Array:
                return np.array([math.atan2(w @ np.sin(s[:, 0]), w @ np.cos(s[:, 0]))])
        else:
            def res_z(a: Array, b: Array) -> Array:
                return np.subtract(a, b)

            mean_z = None  # type: ignore[assignment]
        self.ukf.residual_z = res_z
        self.ukf.z_mean = mean_z
        prior = self.ukf.x.copy(), self.ukf.P.copy(), self.ukf.sigmas_f.copy()
        gate = gate_of(self)  # the shared innovation gate, applied after filterpy's update
        lost = gate.lost()  # max_consecutive drops in a row before this measurement
        v = _ukf_update_of(self, zz, channel, hx)

        def finite() -> bool:
            return bool(np.isfinite(self.ukf.x).all() and np.isfinite(self.ukf.P).all())

        if math.isnan(v):  # singular S: counted, not applied
            self.ukf.x, self.ukf.P, self.ukf.sigmas_f = prior
        elif not finite():
            gate.rejected_nonfinite += 1
            self.ukf.x, self.ukf.P, self.ukf.sigmas_f = prior
        elif not gate.accept(v, zz.size):
            alpha = None
            if lost:  # re-initialise with an inflated covariance (kalman.reinitialise)
                R = np.asarray(self.R[channel], dtype=float).reshape(zz.size, zz.size)
                alpha = gate.inflation(self.ukf.S - R, np.atleast_1d(self.ukf.y),
                                       np.eye(zz.size), R)
            self.ukf.x, self.ukf.P, self.ukf.sigmas_f = prior
            if alpha is not None:
                H = np.array(self._h[channel](prior[0])[1], dtype=float).reshape(
                    zz.size, self.model.nx)
                self.ukf.P = inflate(prior[1], H, alpha)
                self.ukf.sigmas_f = self.ukf.points_fn.sigma_points(prior[0], self.ukf.P)
                v = _ukf_update_of(self, zz, channel, hx)
                if math.isnan(v) or not finite():
                    self.ukf.x, self.ukf.P, self.ukf.sigmas_f = prior
                    gate.gated += 1
                else:
                    gate.reinitialised += 1
                    gate.accept(0.0, zz.size)  # the run of drops ends
            elif lost:
                gate.gated += 1
        self.nis_log[channel].append(v)
        self._last[f"nis_{channel}"] = v


def _ukf_update_of(obs: Any, zz: Array, channel: str, hx: Any) -> float:
    """filterpy's update of ``obs.ukf``; the NIS, NaN for a singular ``S`` (counted)."""
    try:
        obs.ukf.update(zz, R=obs.R[channel], hx=hx)
    except np.linalg.LinAlgError:
        gate_of(obs).rejected_singular += 1
        return math.nan
    obs.ukf.x[obs.idx["psi"]] = wrap_to_pi(obs.ukf.x[obs.idx["psi"]])
    obs.ukf.P = 0.5 * (obs.ukf.P + obs.ukf.P.T)
    try:
        return nis(np.atleast_1d(obs.ukf.y), obs.ukf.S)
    except (np.linalg.LinAlgError, ValueError):
        gate_of(obs).rejected_singular += 1
        return math.nan


def linear_velocity_model(plant: Any, speed: float | None = None) -> EmbeddedModel:
    """The plant's exact linearisation in (u, v, r) at a straight run, all inputs.

    ``nu' = A (nu - nu0) + B (tau - tau0)`` from the plant's CasADi Jacobians at
    the straight run of ``speed`` m/s (default service speed), built by
    :meth:`EmbeddedModel.linear_velocity`; the planar kinematics are added by the
    filters (:func:`augment_kinematics`).
    """
    U = plant.service_speed if speed is None else float(speed)
    x0, u0 = plant.straight_run(U)
    A, B, _ = plant.jacobians(x0, u0)
    keep = [plant.state_index(n) for n in ("u", "v", "r")]
    return EmbeddedModel.linear_velocity(
        "linear_uvr", np.asarray(A)[np.ix_(keep, keep)], np.asarray(B)[keep, :],
        np.asarray(x0)[keep], u0, list(plant.input_names),
        info={"source": plant.name, "method": "exact linearisation at the straight run",
              "speed": U})


def _make(cls: type, plant: Any, section: Mapping[str, Any], scenario: Any) -> _ModelFilter:
    known = {"model", "Q", "R_gnss", "R_heading", "R_rot", "R_log", "P0", "type", "rate_hz"}
    unknown = set(section) - known
    if unknown:
        raise InputError(f"observer ({section.get('type')}): unknown key(s) "
                         f"{', '.join(sorted(unknown))}; known: {', '.join(sorted(known))}")
    data = getattr(scenario, "data", {})
    speed = data.get("ship", {}).get("speed")
    kind = str(section.get("model", "linear"))
    if kind == "linear":
        model = linear_velocity_model(plant, speed)
    elif kind == "full":
        model = EmbeddedModel.from_plant(plant)
    else:
        raise InputError(f"observer model = {kind!r}: expected 'linear' or 'full'")
    sensors = data.get("sensors", {})
    g = sensors.get("gnss", {})
    r_g = float(g.get("noise", 0.5)) ** 2 + float(g.get("drift", 1.94)) ** 2
    R = {"gnss": section.get("R_gnss", r_g),
         "heading": section.get("R_heading",
                                math.radians(float(sensors.get("heading", {}).get("noise", 0.1)))
                                ** 2),
         "rot": section.get("R_rot", math.radians(0.5 / 60.0) ** 2),
         "log": section.get("R_log", 0.05**2)}
    L = float(plant.length)
    U = float(plant.service_speed if speed is None else speed)
    Q = section.get("Q", [1e-4, 1e-4, 1e-10, (1e-3 * U) ** 2, (1e-3 * U) ** 2,
                          (1e-3 * U / L) ** 2])
    P0 = section.get("P0", [r_g, r_g, 1e-3, 0.1, 0.1, (0.01 * U / L) ** 2])
    la = g.get("lever_arm", [0.0, 0.0])
    _, u0 = plant.straight_run(U)
    return cls(model, Q=Q, R=R, P0=P0, u0=dict(zip(plant.input_names, u0, strict=True)),
               lever_arm=la, h=min(0.1, 1.0 / float(section.get("rate_hz", 10.0))))


def make_model_ekf(plant: Any, section: Mapping[str, Any], scenario: Any) -> ModelEKF:
    """Factory of ``model-ekf``: keys ``model`` ("linear", the exact linearisation in
    u, v, r at the scenario speed, or "full"), ``Q`` (6 continuous densities),
    ``R_gnss`` (m^2), ``R_heading`` (rad^2), ``R_rot``, ``R_log``, ``P0``."""
    return _make(ModelEKF, plant, section, scenario)  # type: ignore[return-value]


def make_model_ukf(plant: Any, section: Mapping[str, Any], scenario: Any) -> ModelUKF:
    """Factory of ``model-ukf`` (keys as :func:`make_model_ekf`)."""
    return _make(ModelUKF, plant, section, scenario)  # type: ignore[return-value]
