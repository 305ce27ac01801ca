"""The 5-state GNSS-only EKF for speed and course over ground (Fossen 2022).

State ``[x_n, y_n, U, chi, omega_chi]``: north and east position (m), speed
over ground SOG (m/s), course over ground COG (rad) and course rate (rad/s).
Process model (T. I. Fossen, "Line-of-sight path-following control utilizing
an extended Kalman filter for estimation of speed and course over ground from
GNSS positions", J. Mar. Sci. Technol. 27:806-813, 2022), Euler
step h:

    x_n+ = x_n + h U cos chi            y_n+ = y_n + h U sin chi
    U+   = U + h (-alpha1 U + w1)        chi+ = chi + h omega_chi
    omega_chi+ = omega_chi + h (-alpha2 omega_chi + w2)

with white ``w = [w1, w2]`` of covariance ``Q_d`` entering through
``E_d = h [0 0; 0 0; 1 0; 0 0; 0 1]``. Measurement: the GNSS position
``[x_n, y_n] + v``, ``cov(v) = R_d``, applied only when a fix arrives
(multi-rate: :meth:`GNSSEKF.predict` runs every observer sample,
:meth:`GNSSEKF.update` at the GNSS rate). The covariance update is in Joseph
form; COG is wrapped after every step, and a negative SOG after an update is
replaced by the equivalent ``(-U, chi + pi)`` (same track, covariance
transformed) so that SOG stays >= 0. The case-study values are
``h = 0.05 s``, 10 Hz GNSS, ``Q_d = diag(10, 10)``, ``R_d = diag(1000, 1000)``,
``alpha1 = alpha2 = 1e-5``; only the ratio of ``Q_d`` to ``R_d`` (and ``P0``)
shapes the estimate.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from observers.base import Observer
from observers.consistency import as_matrix
from observers.kalman import (
    CHANNELS,
    Buffers,
    all_finite,
    check_channel,
    check_dt,
    gate_of,
    joseph_buffers,
    joseph_update,
    measurement,
    thread_buffers,
)
from plants.angles import wrap_to_pi
from plants.core import compile_function
from plants.errors import InputError, ShapeError

__all__ = ["GNSSEKF", "GNSSHeadingObserver", "joseph_update", "check_channel", "CHANNELS",
           "make_gnss_ekf", "make_gnss_heading_ekf", "froude_scaled_q", "TUNED_Q_ACC_3M",
           "TUNED_Q_RATE_3M", "euler_expressions"]

Array = NDArray[np.float64]


def euler_expressions(x: Any, P: Any, h: Any, a1: Any, a2: Any,
                      Q: Any) -> tuple[Any, Any]:
    """One Euler step of the filter's model and its covariance as CasADi SX expressions
    (the arithmetic of :class:`GNSSEKF`'s compiled step, for any code that builds it
    into a larger function).

    Parameters
    ----------
    x : casadi.SX, shape (5,)
        ``[x, y, U, chi, w]`` (m, m, m/s, rad, rad/s).
    P : casadi.SX, shape (5, 5)
        Covariance.
    h : casadi.SX
        Step, s.
    a1, a2 : casadi.SX
        Decay rates of the speed and the course rate, 1/s.
    Q : casadi.SX, shape (2, 2)
        Discrete process noise of the speed and course-rate inputs.

    Returns
    -------
    tuple
        ``x+`` (COG not wrapped) and ``P+ = A P A^T + E_d Q E_d^T`` with ``A`` the
        Jacobian of the step.
    """
    U, chi, w = x[2], x[3], x[4]
    co, si = ca.cos(chi), ca.sin(chi)
    A = ca.SX.eye(5)
    A[0, 2] = h * co
    A[0, 3] = -h * U * si
    A[1, 2] = h * si
    A[1, 3] = h * U * co
    A[2, 2] = 1.0 - h * a1
    A[3, 4] = h
    A[4, 4] = 1.0 - h * a2
    Ed = ca.SX.zeros(5, 2)
    Ed[2, 0] = h
    Ed[4, 1] = h
    xn = ca.vertcat(x[0] + h * U * co, x[1] + h * U * si, U - h * a1 * U, chi + h * w,
                    w - h * a2 * w)
    return xn, A @ P @ A.T + Ed @ Q @ Ed.T


def _euler_function() -> ca.Function:
    """One Euler step of the model and its covariance, compiled.

    Inputs ``x`` (5), ``P`` (25, row-major), ``c = [h, alpha1, alpha2, Q_d (4,
    row-major)]``; outputs ``x+`` (COG not wrapped) and ``P+ = A P A^T + E_d Q_d E_d^T``
    (row-major) with ``A`` the Jacobian of the step.
    """
    x = ca.SX.sym("x", 5)
    p = ca.SX.sym("P", 25)
    c = ca.SX.sym("c", 7)
    xn, Pn = euler_expressions(x, ca.reshape(p, 5, 5).T, c[0], c[1], c[2],
                               ca.reshape(c[3:7], 2, 2).T)
    return compile_function(ca.Function("gnss_ekf_euler", [x, p, c],
                                        [xn, ca.reshape(Pn.T, 25, 1)]))


def _euler_buffers() -> Buffers:
    return Buffers(_euler_function(), ((5,), (5, 5), (7,)), ((5,), (5, 5)))


def _finite_pos(name: str, v: float) -> float:
    f = float(v)
    if not math.isfinite(f) or f <= 0:
        raise InputError(f"{name} = {v!r}: expected a finite number > 0")
    return f


class GNSSEKF(Observer):
    """SOG/COG estimation from GNSS positions only (Fossen 2022).

    Parameters
    ----------
    Q : array_like
        Process noise ``Q_d`` of ``[w1, w2]``: scalar, 2 diagonal values or
        (2, 2). Units (m/s^2)^2 and (rad/s^2)^2 per Euler step.
    R : array_like
        GNSS noise ``R_d``: scalar, 2 diagonal values or (2, 2), m^2.
    alpha1, alpha2 : float
        Decay rates of SOG and course rate, 1/s (>= 0).
    h : float
        Largest Euler step, s: :meth:`predict` splits longer intervals.
    P0 : array_like
        Initial covariance: scalar, 5 diagonal values or (5, 5).

    Attributes
    ----------
    x : ndarray, shape (5,)
        ``[x_n, y_n, U, chi, omega_chi]``.
    P : ndarray, shape (5, 5)
        Its covariance.
    """

    measurements = ("gnss",)
    outputs = ("x", "y", "sog", "cog", "course_rate")
    state_names = ("x", "y", "sog", "cog", "course_rate")

    def __init__(self, Q: ArrayLike = (10.0, 10.0), R: ArrayLike = (1000.0, 1000.0),
                 alpha1: float = 1e-5, alpha2: float = 1e-5, h: float = 0.05,
                 P0: ArrayLike = (100.0, 100.0, 1.0, 1.0, 0.01)) -> None:
        self.Qd = as_matrix("Q", Q, 2)
        self.Rd = as_matrix("R", R, 2)
        for n, a in (("alpha1", alpha1), ("alpha2", alpha2)):
            if not math.isfinite(float(a)) or float(a) < 0:
                raise InputError(f"{n} = {a!r}: expected a finite number >= 0")
        self.alpha1 = float(alpha1)
        self.alpha2 = float(alpha2)
        self.h = _finite_pos("h", h)
        self.P0 = as_matrix("P0", P0, 5)
        self._H = np.zeros((2, 5))
        self._H[0, 0] = self._H[1, 1] = 1.0
        self.reset({})

    @property
    def measurement_matrix(self) -> Array:
        """The position measurement's matrix ``H`` (2 x 5: x and y of the state), a copy."""
        return self._H.copy()

    def reset(self, initial: Mapping[str, float]) -> None:
        """Start from ``initial`` (keys x, y, sog, cog, course_rate; missing ones 0).

        Without ``sog``/``cog`` they are taken from ``u``, ``v``, ``psi`` when given
        (``sog = hypot(u, v)``, ``cog = psi + atan2(v, u)``), and ``course_rate``
        from ``r``.
        """
        init = dict(initial)
        if "sog" not in init and "u" in init:
            u, v = float(init["u"]), float(init.get("v", 0.0))
            init["sog"] = math.hypot(u, v)
            init.setdefault("cog", float(init.get("psi", 0.0)) + math.atan2(v, u))
        if "course_rate" not in init and "r" in init:
            init["course_rate"] = float(init["r"])
        self.x = np.array([float(init.get(k, 0.0)) for k in self.state_names])
        self.x[3] = wrap_to_pi(self.x[3])
        self.P = self.P0.copy()
        self.nis_log: list[float] = []
        self._last_nis = math.nan
        self._residual = np.full(2, math.nan)

    def predict(self, dt: float, inputs: Mapping[str, float] | None = None) -> None:
        """Propagate over ``dt`` s in Euler steps of at most ``h`` (inputs unused)."""
        dt = check_dt(dt)
        if dt == 0.0:
            return
        n = max(1, math.ceil(dt / self.h - 1e-9))
        b = thread_buffers("gnss_ekf_euler", _euler_buffers)
        bx, bP, bc = b.args
        xo, Po = b.res
        bc[0] = dt / n
        bc[1] = self.alpha1
        bc[2] = self.alpha2
        bc[3:] = self.Qd.ravel()
        bx[:] = self.x
        bP[:] = self.P
        for i in range(n):
            b.evaluate()
            if i + 1 < n:  # the next step starts from this one (COG wrapped)
                bx[:] = xo
                bx[3] = wrap_to_pi(float(xo[3]))
                bP[:] = Po
        x = xo.copy()
        x[3] = wrap_to_pi(float(xo[3]))
        self.x = x
        self.P = Po.copy()

    def update(self, channel: str, z: ArrayLike, t: float = math.nan) -> None:
        """Correct with a GNSS fix ``z = [x_n, y_n]`` (m) taken at ``t`` s.

        Other workbench channels are ignored; unknown channels raise InputError.
        """
        zz = measurement(self, channel, z, 2)
        if zz is None:
            return
        res = zz - self.x[:2]
        x, self.P, v = joseph_update(self.x, self.P, res, self._H, self.Rd, gate_of(self))
        if x[2] < 0.0:
            # (U, chi) and (-U, chi + pi) give the same track: keep SOG >= 0
            x[2] = -x[2]
            x[3] += math.pi
            P = self.P
            P[2, :] *= -1.0
            P[:, 2] *= -1.0
        x[3] = wrap_to_pi(float(x[3]))
        self.x = x
        self._residual = res
        self._last_nis = v
        self.nis_log.append(v)

    def estimate(self) -> dict[str, float]:
        """``x``, ``y`` (m), ``sog`` (m/s), ``cog`` (rad), ``course_rate`` (rad/s)."""
        return dict(zip(self.state_names, self.x.tolist(), strict=True))

    def restore(self, x: ArrayLike, P: ArrayLike, nis: list[float],
                residual: ArrayLike | None) -> None:
        """Set the state a loop that ran this filter elsewhere (the workbench's compiled
        tick) reached, as :meth:`predict` and :meth:`update` would have left it.

        Parameters
        ----------
        x : array_like, shape (5,)
            State (m, m, m/s, rad, rad/s).
        P : array_like, shape (5, 5)
            Covariance.
        nis : list of float
            The NIS of every fix since the reset, in order (:attr:`nis_log`).
        residual : array_like, shape (2,), or None
            The last fix's innovation, m (None: no fix).
        """
        self.x = np.array(x, dtype=float)
        self.P = np.array(P, dtype=float)
        self.nis_log = list(nis)
        self._last_nis = self.nis_log[-1] if self.nis_log else math.nan
        self._residual = (np.full(2, math.nan) if residual is None
                          else np.array(residual, dtype=float))

    def replay(self, t: ArrayLike, px: ArrayLike, py: ArrayLike,
               every: int = 1) -> tuple[Array, Array]:
        """SOG (m/s) and COG (rad) after each sample of a recorded replay, bit for bit
        the public loop ``predict(t[k] - t[k-1])``, ``update("gnss", [px[k], py[k]])``
        every ``every``-th sample, ``estimate()``.

        The record replay of ``workbench estimate`` runs through it. The compiled
        step and update run in buffers fetched once, the constant inputs (``Q_d``,
        ``alpha``, ``H``, ``R_d``) are written once, and a sample off the common path
        (an interval of no or several Euler steps or not valid, a non-finite value,
        a gated or singular update) goes through :meth:`predict` / :meth:`update`.

        Parameters
        ----------
        t : ndarray, shape (n,)
            Sample times, s.
        px, py : ndarray, shape (n,)
            GNSS north and east positions, m.
        every : int
            A fix every ``every`` samples (>= 1), from sample 0.

        Returns
        -------
        sog, cog : ndarray, shape (n,)
            The estimate after each sample, m/s and rad.

        Raises
        ------
        ShapeError
            ``t``, ``px``, ``py`` are not 1-D arrays of one length.
        InputError
            ``every`` is not an integer >= 1, or an interval is negative or not finite.
        """
        t, px, py = (np.asarray(a, dtype=float) for a in (t, px, py))
        if t.ndim != 1 or px.shape != t.shape or py.shape != t.shape:
            raise ShapeError(f"t, px, py: expected 1-D arrays of one length, got shapes "
                             f"{t.shape}, {px.shape}, {py.shape}")
        if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
            raise InputError(f"every = {every!r}: expected an integer >= 1")
        n = t.shape[0]
        sog = np.empty(n)
        cog = np.empty(n)
        tl, xl, yl = t.tolist(), px.tolist(), py.tolist()
        gate = gate_of(self)
        bound = gate.bound(2)
        fin = math.isfinite
        wrap_pi = wrap_to_pi
        pi = math.pi
        nis_log = self.nis_log
        eb = thread_buffers("gnss_ekf_euler", _euler_buffers)
        ex, eP, ec = eb.args
        exo, ePo = eb.res
        step = eb.evaluate
        jb = joseph_buffers(5, 2)
        jx, jP, jnu, jH, jR = jb.args
        jxo, jPo, jv, jdet = jb.res
        update = jb.evaluate
        h = self.h
        # the constant inputs, once (the public methods below write the same values)
        ec[1:3] = (self.alpha1, self.alpha2)
        ec[3:] = self.Qd.reshape(-1)
        jH[:] = self._H
        jR[:] = self.Rd
        for k in range(n):
            if k > 0:
                dt = tl[k] - tl[k - 1]
                if not (0.0 < dt < math.inf) or math.ceil(dt / h - 1e-9) > 1:
                    self.predict(dt)  # validation, several Euler steps, no step
                else:
                    ec[0] = dt
                    ex[:] = self.x
                    eP[:] = self.P
                    step()
                    x = exo.copy()
                    x[3] = wrap_pi(float(exo[3]))
                    self.x = x
                    self.P = ePo.copy()
            if k % every == 0:
                zx, zy = xl[k], yl[k]
                x = self.x
                x0, x1 = x[:2].tolist()
                rx, ry = zx - x0, zy - x1
                if not (fin(zx) and fin(zy) and fin(rx) and fin(ry)):
                    self.update("gnss", np.array([zx, zy]))
                else:
                    jx[:] = x
                    jP[:] = self.P
                    jnu[0] = rx
                    jnu[1] = ry
                    update()
                    v = float(jv[0])
                    if jdet[0] == 0.0 or not v <= bound or not (
                            all_finite(jxo) and all_finite(jPo)):
                        self.update("gnss", np.array([zx, zy]))  # off the common path
                    else:
                        gate.channel = "gnss"
                        gate.accept(v, 2)  # inside the gate: ends the channel's run of drops
                        x = jxo.copy()
                        P = jPo.copy()
                        if x[2] < 0.0:
                            x[2] = -x[2]
                            x[3] += pi
                            P[2, :] *= -1.0
                            P[:, 2] *= -1.0
                        x[3] = wrap_pi(float(x[3]))
                        self.x = x
                        self.P = P
                        self._residual = np.array([rx, ry])
                        self._last_nis = v
                        nis_log.append(v)
            sog[k], cog[k] = self.x[2:4].tolist()
        return sog, cog

    def diagnostics(self) -> dict[str, float]:
        """NIS of the last fix, standard deviations of SOG (m/s) and COG (rad)."""
        d = self.P.diagonal().tolist()
        return {
            "nis_gnss": self._last_nis,
            "sog_std": math.sqrt(max(d[2], 0.0)),
            "cog_std": math.sqrt(max(d[3], 0.0)),
            "trace_P": d[0] + d[1] + d[2] + d[3] + d[4],
            **gate_of(self).diagnostics(),
        }


class GNSSHeadingObserver(Observer):
    """The GNSS EKF and the heading EKF side by side (independent filters).

    SOG, COG and course rate (and the position) come from :class:`GNSSEKF`;
    heading, yaw rate and gyro bias from
    :class:`~observers.heading_ekf.HeadingEKF`. The two are uncoupled, as in
    Fossen (2022), where the heading is not used by the SOG/COG filter.
    """

    measurements = ("gnss", "heading", "rot")
    outputs = GNSSEKF.outputs + ("psi", "r", "gyro_bias")

    def __init__(self, gnss: GNSSEKF, heading: Observer) -> None:
        self.gnss = gnss
        self.heading = heading

    def reset(self, initial: Mapping[str, float]) -> None:
        """Reset both filters from the same initial estimate."""
        self.gnss.reset(initial)
        self.heading.reset(initial)

    def predict(self, dt: float, inputs: Mapping[str, float] | None = None) -> None:
        """Propagate both filters over ``dt`` s."""
        self.gnss.predict(dt, inputs)
        self.heading.predict(dt, inputs)

    def update(self, channel: str, z: ArrayLike, t: float = math.nan) -> None:
        """``gnss`` to the GNSS EKF, ``heading``/``rot`` to the heading EKF."""
        if not check_channel(self, channel):
            return
        (self.gnss if channel == "gnss" else self.heading).update(channel, z, t)

    def estimate(self) -> dict[str, float]:
        """Both estimates merged (x, y, sog, cog, course_rate, psi, r, gyro_bias)."""
        return {**self.gnss.estimate(), **self.heading.estimate()}

    def diagnostics(self) -> dict[str, float]:
        """Both filters' diagnostics (their measurement counts summed)."""
        a, b = self.gnss.diagnostics(), self.heading.diagnostics()
        out = {**a, **b}
        for key in gate_of(self.gnss).diagnostics():
            out[key] = a[key] + b[key]
        return out

    @property
    def nis_log(self) -> dict[str, list[float]]:
        """NIS values by channel."""
        return {"gnss": self.gnss.nis_log, **self.heading.nis_log}  # type: ignore[attr-defined]


def _length(plant: object) -> float | None:
    L = getattr(plant, "length", None)
    return float(L) if isinstance(L, (int, float)) and math.isfinite(L) and L > 0 else None


def _keys(section: Mapping[str, object], known: set[str], what: str) -> None:
    unknown = set(section) - known - {"type", "rate_hz"}
    if unknown:
        raise InputError(f"observer ({what}): unknown key(s) {', '.join(sorted(unknown))}; "
                         f"known: {', '.join(sorted(known | {'type', 'rate_hz'}))}")


#: process-noise stds of the GNSS EKF tuned on the 3 m Esso Osaka model records
#: (FRT-DS-ESSO, Wakita et al. 2022): along-track acceleration (m/s^2) and course
#: acceleration (rad/s^2). Tuned on the records of
#: ``workbench.data.ekf_tuning.TUNING_RECORDS`` (one turning, zig-zag, random and
#: berthing run), scored on the disjoint ``SCORING_RECORDS``; the same values are
#: the defaults of ``workbench estimate`` (a test keeps them equal).
TUNED_Q_ACC_3M = 0.005
TUNED_Q_RATE_3M = 0.005
#: length of the model the values were tuned on, m
TUNED_LENGTH_M = 3.0


def froude_scaled_q(length: float, h: float) -> tuple[float, float]:
    """Default ``Q_d`` per Euler step of a ship ``length`` m long: tuned 3 m values, Froude-scaled.

    With length ratio ``lam = length / 3 m`` Froude similarity scales time by
    ``sqrt(lam)``, speed by ``sqrt(lam)`` and angular rate by ``1/sqrt(lam)``, so the
    density of a speed random walk scales by ``sqrt(lam)`` and that of a
    course-rate random walk by ``lam^-1.5``. ``Q_d = density / h`` (Fossen's
    discrete form ``P += (h E) Q_d (h E)^T``).

    Parameters
    ----------
    length : float
        Ship length, m (> 0).
    h : float
        Euler step, s (> 0).

    Returns
    -------
    tuple of float
        ``(Q_U, Q_omega)`` per Euler step, (m/s^2)^2 and (rad/s^2)^2.

    Examples
    --------
    >>> q = froude_scaled_q(3.0, 0.1)        # the model itself: q^2 / h
    >>> round(q[0], 9), round(q[1], 9)       # 0.005^2 / 0.1 each
    (0.00025, 0.00025)
    """
    if not (math.isfinite(length) and length > 0 and math.isfinite(h) and h > 0):
        raise InputError(f"length = {length!r} m, h = {h!r} s: expected finite numbers > 0")
    lam = length / TUNED_LENGTH_M
    return (TUNED_Q_ACC_3M**2 * math.sqrt(lam) / h, TUNED_Q_RATE_3M**2 * lam**-1.5 / h)


def _gnss_from_section(section: Mapping[str, object], scenario: object,
                       length: float | None = None) -> GNSSEKF:
    h = 1.0 / float(section.get("rate_hz", 10.0))  # type: ignore[arg-type]
    sensors = getattr(scenario, "data", {}).get("sensors", {})
    noise = float(sensors.get("gnss", {}).get("noise", 2.0))
    drift = float(sensors.get("gnss", {}).get("drift", 0.0))
    r_default = noise**2 + drift**2
    h_euler = float(section.get("h", min(h, 0.1)))  # type: ignore[arg-type]
    q_default = (froude_scaled_q(length, h_euler) if length is not None
                 else (1e-3 / h, 1e-6 / h))
    return GNSSEKF(
        Q=section.get("Q", q_default),  # type: ignore[arg-type]
        R=section.get("R", (r_default, r_default)),  # type: ignore[arg-type]
        alpha1=float(section.get("alpha1", 1e-5)),  # type: ignore[arg-type]
        alpha2=float(section.get("alpha2", 1e-5)),  # type: ignore[arg-type]
        h=h_euler,
        P0=section.get("P0", (r_default, r_default, 1.0, 0.1, 1e-4)),  # type: ignore[arg-type]
    )


def make_gnss_ekf(plant: object, section: Mapping[str, object], scenario: object) -> GNSSEKF:
    """Factory of ``gnss-ekf`` from the ``[observer]`` table.

    Keys: ``Q`` (2 values, Fossen's ``Q_d`` per Euler step; default
    :func:`froude_scaled_q` of the ship's length: the values tuned on named
    FRT-DS-ESSO records, Froude-scaled; ``(1e-3, 1e-6) / h`` for a plant without a
    length), ``R`` (m^2; default the scenario's
    GNSS ``noise^2 + drift^2``), ``alpha1``, ``alpha2`` (1/s, default 1e-5),
    ``h`` (s, largest Euler step, default the observer period capped at 0.1 s),
    ``P0`` (5 values).
    """
    _keys(section, {"Q", "R", "alpha1", "alpha2", "h", "P0"}, "gnss-ekf")
    return _gnss_from_section(section, scenario, _length(plant))


def make_gnss_heading_ekf(plant: object, section: Mapping[str, object],
                          scenario: object) -> GNSSHeadingObserver:
    """Factory of ``gnss-heading-ekf``: :func:`make_gnss_ekf` keys plus the heading
    EKF's ``K`` (1/s), ``T`` (s), ``q_r``, ``q_b``, ``R_heading`` (rad^2),
    ``R_rot`` ((rad/s)^2). K and T default to 0 and 30 s (no rudder model).

    ``R_heading`` defaults to the compass's whole error variance, as ``R`` of the
    GNSS does (``noise^2 + drift^2``): white noise, bias and slow oscillation,
    ``noise^2 + bias^2 + oscillation^2 / 2`` (deg, the scenario's
    ``[sensors.heading]``, with the sensor model's defaults 0.1, 0.75 and 1.0 deg).
    A filter that assumed the white noise alone would see the bias as an outlier
    at every fix and its innovation gate would drop most of them.
    """
    from observers.heading_ekf import HeadingEKF

    hk = {"K", "T", "q_r", "q_b", "R_heading", "R_rot"}
    _keys(section, {"Q", "R", "alpha1", "alpha2", "h", "P0"} | hk, "gnss-heading-ekf")
    g = _gnss_from_section({k: v for k, v in section.items() if k not in hk}, scenario,
                           _length(plant))
    sensors = getattr(scenario, "data", {}).get("sensors", {})
    hs = sensors.get("heading", {})
    hn = math.radians(math.sqrt(float(hs.get("noise", 0.1)) ** 2 + float(hs.get("bias", 0.75)) ** 2
                                + float(hs.get("oscillation", 1.0)) ** 2 / 2.0))
    rn = math.radians(float(sensors.get("rot", {}).get("noise", 0.5 / 60.0)))
    he = HeadingEKF(K=float(section.get("K", 0.0)), T=float(section.get("T", 30.0)),  # type: ignore[arg-type]
                    q_r=float(section.get("q_r", 1e-8)),  # type: ignore[arg-type]
                    q_b=float(section.get("q_b", 1e-12)),  # type: ignore[arg-type]
                    R_heading=float(section.get("R_heading", max(hn, 1e-4) ** 2)),  # type: ignore[arg-type]
                    R_rot=float(section.get("R_rot", max(rn, 1e-6) ** 2)))  # type: ignore[arg-type]
    return GNSSHeadingObserver(g, he)
