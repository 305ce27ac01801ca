"""Own-ship prediction for the avoidance layers: the Nomoto K-T model or the full plant.

Both predictors answer the same question: with the course command
``chi_c = chi_nominal + offset`` and the speed command ``U_c = factor * U_nominal``
held from now on, where is the own ship at the times ``t_k = k dt``, ``k = 0..N``?
They return positions for every (offset, factor) pair at once.

:class:`NomotoPrediction` (default). The ship under its course autopilot, on the
first-order Nomoto model ``T r' + r = K delta`` (Nomoto 1957; Fossen 2021,
Sec. 7.2) and a quadratic-resistance speed response:

- the course loop asks for the rate ``r_d = clip(wrap(chi_c - chi_d) / T_c, -r_max,
  r_max)`` of a course reference ``chi_d`` (rate-limited first order, closed form):
  ``r_max = K delta_turn`` is the steady turn rate of the rudder the autopilot uses
  in a turn (default the rudder limit: a pole-placed PD saturates on any course
  change of more than a few degrees), ``T_c = 1 / (2 wn)`` from the autopilot's
  design bandwidth ``wn`` (with the lag below this matches the pole-placed PD on the
  K-T ship within 3.5 deg of course on 15-90 deg course changes; a test pins it);
- the reference starts after ``delay`` s (the steering gear's dead time and the
  time it needs to lay the rudder, ``delta_turn / (2 rate)``, plus the smoothing of
  the command, set by the workbench's factory);
- the ship follows that rate through its own lag: ``r' = (r_d - r) / T``, from the
  present yaw rate (exact discretisation on the prediction grid), so the turn
  starts late by about ``T`` and ends on ``chi_c`` (the lag keeps the integral of
  the rate);
- speed: ``u' = (U_c^2 - u^2) / (2 U_ref T_u)`` (thrust ~ n^2, resistance ~ u^2;
  linearised at ``U_ref`` it is the first order with time constant ``T_u``), solved
  in closed form; a factor 0 is the propeller stopped (the ship coasts down
  hyperbolically).

The course is a function of the distance run (Nomoto's ``K ~ U``, ``T ~ 1/U``:
``K' = K L / U`` and ``T' = T U / L`` are constants, Fossen 2021, Sec. 7.2), so a
ship slowing down turns over the same distance, later in time. The prediction
then costs one course profile per offset (at the present speed), one speed profile
per factor, the distance run as one profile per factor plus one per offset (the
speed lost in the turn; one per behaviour where the speed floor acts), one
interpolation from time to distance for all behaviours, and one cumulative sum for
the positions (numpy over offsets x factors x time). The velocity direction is
evaluated in single precision (vectorised cosine and sine): within 3e-7 rad of the
double-precision one, positions within 3e-7 of the distance run (a few millimetres
over 900 s; a test pins the bound).

:class:`PlantPrediction` (option). The embedded model of the full plant (for
example the MMG plant, :meth:`plants.embedded.EmbeddedModel.from_plant`), closed
with a PD course law of the autopilot's gains and the rudder limit and driven with
the propeller command ``factor * n_0``; one RK4 step per prediction step, mapped over
all behaviours in one compiled CasADi call (:func:`plants.core.compile_function`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import lfilter

from plants.errors import InputError

__all__ = ["NomotoPrediction", "PlantPrediction", "OwnPrediction"]

Array = NDArray[np.float64]




def _positive(name: str, value: Any, unit: str) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise InputError(f"{name} = {value!r}: expected a finite number > 0 {unit}".rstrip())
    return v


class OwnPrediction:
    """Predicted own-ship motion for every behaviour.

    Attributes
    ----------
    t : ndarray, shape (N + 1,)
        Times from now, s.
    x, y : ndarray, shape (n_offsets, n_factors, N + 1)
        Positions north, east, m.
    course : ndarray, shape (n_offsets, n_factors, N + 1)
        Course over ground, rad (continuous, not wrapped).
    speed : ndarray, shape (n_offsets, n_factors, N + 1)
        Speed over ground, m/s.
    vn, ve : ndarray, shape (n_offsets, n_factors, N + 1)
        Velocity over ground north, east, m/s (``speed cos(course)``, ``speed
        sin(course)``; computed from them when not given).
    """

    __slots__ = ("t", "x", "y", "course", "speed", "vn", "ve")

    def __init__(self, t: Array, x: Array, y: Array, course: Array, speed: Array,
                 vn: Array | None = None, ve: Array | None = None) -> None:
        self.t, self.x, self.y, self.course, self.speed = t, x, y, course, speed
        self.vn = np.cos(course) * speed if vn is None else vn
        self.ve = np.sin(course) * speed if ve is None else ve


def _cumtrapz(v: Array, dt: float) -> Array:
    """Cumulative trapezoid along the last axis, starting at 0."""
    out = np.empty_like(v)
    out[..., 0] = 0.0
    np.cumsum(0.5 * dt * (v[..., 1:] + v[..., :-1]), axis=-1, out=out[..., 1:])
    return out


class NomotoPrediction:
    """Own-ship prediction on the first-order Nomoto model (module docstring).

    Parameters
    ----------
    K : float
        Nomoto gain, 1/s (> 0).
    T : float
        Nomoto time constant, s (> 0: the lag of the yaw rate).
    delta_turn : float
        Rudder angle the autopilot holds in a turn, rad (> 0; default 35 deg).
    wn : float
        Bandwidth of the course loop, rad/s (default 0.05, Fossen 2022); ``T_c = 1/(2 wn)``.
    speed_time_constant : float
        ``T_u``, s: the surge time constant at the reference speed (> 0).
    turn_rate_max : float, optional
        An upper bound of the turn rate (rad/s) besides ``K delta_turn`` (for
        example the LOS observer's rate limit, or ``U / R_min``).
    turn_speed_loss : float
        ``a`` of the speed lost in a turn, ``u' = ... - a L r^2`` (dimensionless;
        default 0: none). From a steady turn at speed ``U_t`` and rate ``r_t``:
        ``a = (U_0^2 - U_t^2) / (2 U_0 T_u L r_t^2)``.
    length : float
        Ship length ``L``, m (with ``turn_speed_loss``).
    delay : float
        s before the course reference starts to move (steering-gear dead time and
        rate, command smoothing); default 0.

    Examples
    --------
    >>> p = NomotoPrediction(K=0.0183, T=43.2, speed_time_constant=300.0)
    >>> pr = p.predict({"x": 0.0, "y": 0.0, "cog": 0.0, "sog": 8.0}, 0.0, 8.0,
    ...                np.radians([0.0, 30.0]), np.array([1.0]), 5.0, 120)
    >>> pr.x.shape, round(float(pr.x[0, 0, -1]), 3)
    ((2, 1, 121), 4800.0)
    >>> round(math.degrees(float(pr.course[1, 0, -1])), 2)  # on the new course after 600 s
    30.0
    """

    def __init__(self, K: float, T: float, delta_turn: float = math.radians(35.0),
                 wn: float = 0.05, speed_time_constant: float = 300.0,
                 turn_rate_max: float | None = None, turn_speed_loss: float = 0.0,
                 length: float = 0.0, delay: float = 0.0) -> None:
        self.K = _positive("K", K, "1/s")
        self.T = _positive("T", T, "s (the yaw-rate lag; the predictor needs T > 0)")
        self.delta_turn = _positive("delta_turn", delta_turn, "rad")
        self.wn = _positive("wn", wn, "rad/s")
        self.course_time_constant = 0.5 / self.wn
        self.speed_time_constant = _positive("speed_time_constant", speed_time_constant, "s")
        r_max = self.K * self.delta_turn
        if turn_rate_max is not None:
            r_max = min(r_max, _positive("turn_rate_max", turn_rate_max, "rad/s"))
        self.turn_rate_max = r_max
        self.turn_speed_loss = float(turn_speed_loss)
        self.length = float(length)
        self.delay = float(delay)
        if not (math.isfinite(self.delay) and self.delay >= 0.0):
            raise InputError(f"delay = {delay!r}: expected a finite number >= 0 s")
        if not (math.isfinite(self.turn_speed_loss) and self.turn_speed_loss >= 0.0
                and math.isfinite(self.length) and self.length >= 0.0):
            raise InputError(f"turn_speed_loss = {turn_speed_loss!r}, length = {length!r}: "
                             "expected finite numbers >= 0")
        self._grids: tuple[Any, tuple[Array, Array, Array]] | None = None

    def _grid(self, dt: float, n: int) -> tuple[Array, Array, Array]:
        """Times ``t_k`` (N+1,), the reference's times ``max(t - delay, 0)`` (1, N+1) and
        the ramp ``r_max`` times them, kept for the settings they were made with."""
        key = (dt, n, self.delay, self.turn_rate_max)
        if self._grids is None or self._grids[0] != key:
            t = np.arange(n + 1) * dt
            tt = np.maximum(t[None, :] - self.delay, 0.0)
            self._grids = (key, (t, tt, self.turn_rate_max * tt))
        return self._grids[1]

    def _course_steps(self, delta: Array, r0: float, dt: float, n: int) -> tuple[Array, Array]:
        """Course change from now (nc, N+1) and its increment over each step (nc, N), rad."""
        t, tt, ramp = self._grid(dt, n)
        Tc = self.course_time_constant
        rm = self.turn_rate_max
        a = np.abs(delta)[:, None]
        s = np.sign(delta)[:, None]
        # rate-limited first order, closed form: ramp at rm until |chi_c - chi_d| = rm Tc
        # (time t1), then the exponential approach with time constant Tc
        t1 = np.maximum(a - rm * Tc, 0.0) / rm
        rest = np.minimum(a, rm * Tc)                  # what is left for the exponential
        x = np.subtract(tt, t1)
        np.maximum(x, 0.0, out=x)
        np.negative(x, out=x)
        x /= Tc
        np.exp(x, out=x)
        x *= rest
        np.subtract(a, x, out=x)
        chi_d = np.where(tt < t1, ramp, x)
        chi_d *= s
        # yaw-rate lag of the ship, exact for the mean rate held over each step
        r_mid = np.subtract(chi_d[:, 1:], chi_d[:, :-1])
        r_mid /= dt                                    # the mean rate of each step, exact
        e = math.exp(-dt / self.T)
        r = np.empty_like(chi_d)
        r[:, 0] = r0
        if n > 0:
            r[:, 1:] = lfilter([1.0 - e], [1.0, -e], r_mid, axis=1,
                               zi=np.full((len(delta), 1), e * r0))[0]
        # exact course increment of each step: int r = r_mid dt + T (r_k - r_k+1)
        inc = np.subtract(r[:, :-1], r[:, 1:])
        inc *= self.T
        r_mid *= dt
        inc += r_mid
        out = np.empty_like(chi_d)
        out[:, 0] = 0.0
        np.cumsum(inc, axis=1, out=out[:, 1:])
        return out, inc

    def course_profile(self, delta: Array, r0: float, dt: float, n: int) -> Array:
        """Course change from now, rad, shape (len(delta), n + 1), for commanded changes ``delta``.

        ``delta``: ``wrap(chi_c - chi_0)`` per behaviour, rad; ``r0``: present yaw
        rate, rad/s.
        """
        return self._course_steps(np.asarray(delta, dtype=float), r0, dt, n)[0]

    def speed_profile(self, u0: float, u_c: Array, u_ref: float, dt: float, n: int) -> Array:
        """Speed, m/s, shape (len(u_c), n + 1), from ``u0`` towards each ``u_c`` (m/s)."""
        t = self._grid(dt, n)[0]
        k = 2.0 * max(u_ref, 1e-3) * self.speed_time_constant
        a = np.asarray(u_c, dtype=float)[:, None]
        u0 = max(float(u0), 0.0)
        th = a * t
        th /= k
        np.tanh(th, out=th)
        den = u0 * th
        den += a
        np.maximum(den, 1e-12, out=den)              # > 0: no division by zero
        moving = a * th
        moving += u0
        moving *= a
        moving /= den
        coast = u0 * t
        coast /= k
        coast += 1.0
        np.divide(u0, coast, out=coast)
        return np.where(a > 1e-6, moving, coast)

    def predict(self, own: Any, course_nominal: float, speed_nominal: float,
                offsets: Array, factors: Array, dt: float, n: int) -> OwnPrediction:
        """Positions for every (offset, factor), :class:`OwnPrediction`.

        Parameters
        ----------
        own : mapping
            ``x``, ``y`` (m), ``cog`` (or ``psi``) rad, ``sog`` m/s, optionally ``r`` rad/s.
        course_nominal, speed_nominal : float
            rad, m/s.
        offsets, factors : ndarray
            Course offsets, rad; speed factors (-).
        dt : float
            Prediction step, s.
        n : int
            Number of steps.
        """
        chi0 = float(own.get("cog", own.get("psi")))
        u0 = float(own.get("sog", speed_nominal))
        r0 = float(own.get("r", 0.0))
        d = (course_nominal + offsets - chi0 + math.pi) % (2.0 * math.pi) - math.pi
        dchi, inc = self._course_steps(d, r0, dt, n)                     # (nc, N+1), (nc, N)
        spd = self.speed_profile(u0, factors * speed_nominal, speed_nominal, dt, n)  # (ns, N+1)
        nc, ns, m = len(offsets), len(factors), n + 1
        # the course as a function of the distance run: K ~ U and T ~ 1/U (K' = K L/U and
        # T' = T U/L are constants), so a slower ship turns over the same distance; the
        # profile above is at the present speed u0
        run = _cumtrapz(spd, dt)[None, :, :]                            # distance, m
        aL = self.turn_speed_loss * self.length
        if aL > 0.0 and n > 0:
            # speed lost in the turn (the turn at u0), linear about u0 (local surge time
            # constant T_u U_ref / u0 of the quadratic model), exact for r^2 held over
            # each step, added to every speed factor's profile
            r2 = inc / dt
            r2 *= r2
            T_loc = self.speed_time_constant * max(speed_nominal, 1e-3) / max(u0, 1e-3)
            e = math.exp(-dt / T_loc)
            du = np.empty(dchi.shape)
            du[:, 0] = 0.0
            du[:, 1:] = lfilter([-(1.0 - e) * T_loc * aL], [1.0, -e], r2, axis=-1)
            spd_b = spd[None, :, :] + du[:, None, :]
            floor = 0.05 * max(u0, 1e-3)
            if spd_b.min() < floor:
                np.maximum(spd_b, floor, out=spd_b)
                run = _cumtrapz(spd_b, dt)
            else:  # the integral of a sum: one profile per factor plus one per offset
                run = run + _cumtrapz(du, dt)[:, None, :]
        else:
            spd_b = np.broadcast_to(spd[None, :, :], (nc, ns, m))
        chi = self._on_distance(dchi, run, u0, dt, n)                   # (nc, ns, N+1)
        chi += chi0
        # the direction of the velocity in single precision (float32 cos and sin are
        # vectorised, the float64 ones are not): within 3e-7 rad of the double-precision
        # direction, a few millimetres over the 900 s horizon (a test pins it)
        v = np.empty((2, nc, ns, m))
        c32 = chi.astype(np.float32)
        np.cos(c32, out=v[0])
        np.sin(c32, out=v[1])
        v *= spd_b
        xy = _cumtrapz(v, dt)                                           # (2, nc, ns, N+1)
        xy[0] += float(own["x"])
        xy[1] += float(own["y"])
        return OwnPrediction(self._grid(dt, n)[0].copy(), xy[0], xy[1], chi, spd_b, v[0],
                             v[1])

    @staticmethod
    def _on_distance(dchi: Array, run: Array, u0: float, dt: float, n: int) -> Array:
        """Course changes ``dchi`` (nc, N+1; on the grid of the distance run at the speed
        u0) at the distances ``run`` (m; (nc, ns, N+1), or (1, ns, N+1) for every offset
        alike), linear between grid points, shape (nc, ns, N+1)."""
        nc, m = dchi.shape
        # one interpolation on the rows laid end to end: row r of dchi starts at r (N + 1),
        # the distance in steps at u0 held within its row (beyond N: the last point)
        tau = run * (1.0 / (max(u0, 1e-3) * dt))
        np.minimum(tau, float(n), out=tau)
        tau = tau + (np.arange(nc) * float(m))[:, None, None]
        return np.interp(tau, np.arange(nc * m, dtype=float), dchi.ravel())


class PlantPrediction:
    """Own-ship prediction on the embedded full plant under a PD course law (module docstring).

    Parameters
    ----------
    model : EmbeddedModel
        States must include ``x, y, psi, u, v, r``; inputs the rudder ``delta`` and
        the propeller ``propeller``.
    x_nominal : array_like
        A full state of the plant (the straight run); the predicted start state
        takes the own ship's ``x, y, psi, u, v, r`` from the estimate and the
        rest from here.
    u_nominal : array_like
        Inputs of the straight run (the propeller's rpm ``n_0`` is the factor 1).
    Kp, Kd : float
        Gains of the course law ``delta = clip(-Kp wrap(chi - chi_c) - Kd r)``,
        rad/rad and rad s/rad (the autopilot's).
    delta_max : float
        Rudder limit, rad.
    propeller : str
        Name of the propeller input.
    n_behaviours : int
        Offsets x factors evaluated per call (the map size).
    dt : float
        Prediction step, s (one RK4 step each).
    compiled : bool
        Compile the mapped step (generated C, cached) instead of CasADi's VM.
    """

    def __init__(self, model: Any, x_nominal: ArrayLike, u_nominal: ArrayLike, Kp: float,
                 Kd: float, delta_max: float, propeller: str, n_behaviours: int, dt: float,
                 compiled: bool = True) -> None:
        import casadi as ca

        from plants.core import FastFunction, compile_function
        from plants.discretize import RK4, rk_step

        names = list(model.state_names)
        need = [s for s in ("x", "y", "psi", "u", "v", "r") if s not in names]
        if need:
            raise InputError(f"PlantPrediction: the model has no states {need} "
                             f"(states: {names})")
        for inp in ("delta", propeller):
            if inp not in model.input_names:
                raise InputError(f"PlantPrediction: the model has no input {inp!r} "
                                 f"(inputs: {list(model.input_names)})")
        self.dt = _positive("dt", dt, "s")
        self.n_behaviours = int(n_behaviours)
        self.idx = {s: names.index(s) for s in ("x", "y", "psi", "u", "v", "r")}
        self.x_nominal = np.asarray(x_nominal, dtype=float).copy()
        self.u_nominal = np.asarray(u_nominal, dtype=float).copy()
        i_d = list(model.input_names).index("delta")
        i_n = list(model.input_names).index(propeller)
        self.n0 = float(self.u_nominal[i_n])
        xs = ca.SX.sym("x", model.nx)
        cmd = ca.SX.sym("c", 2)  # course command rad, propeller command
        chi = xs[self.idx["psi"]] + ca.atan2(xs[self.idx["v"]], xs[self.idx["u"]])
        e = ca.atan2(ca.sin(chi - cmd[0]), ca.cos(chi - cmd[0]))
        delta = ca.fmin(ca.fmax(-Kp * e - Kd * xs[self.idx["r"]], -delta_max), delta_max)
        u = [ca.DM(float(v)) for v in self.u_nominal]
        u[i_d] = delta
        u[i_n] = cmd[1]
        uvec = ca.vertcat(*u)
        xn = rk_step(lambda xi: model.f(xi, uvec), xs, self.dt, RK4, 1)
        step = ca.Function("colav_closed_step", [xs, cmd], [xn])
        mapped = step.map(self.n_behaviours)
        self._fast = FastFunction(compile_function(mapped) if compiled else mapped)

    def predict(self, own: Any, course_nominal: float, speed_nominal: float,
                offsets: Array, factors: Array, dt: float, n: int) -> OwnPrediction:
        """Positions for every (offset, factor), as :meth:`NomotoPrediction.predict`."""
        if abs(dt - self.dt) > 1e-9:
            raise InputError(f"PlantPrediction: dt = {dt!r} s; built for {self.dt!r} s")
        nc, ns = len(offsets), len(factors)
        if nc * ns != self.n_behaviours:
            raise InputError(f"PlantPrediction: {nc} x {ns} behaviours; built for "
                             f"{self.n_behaviours}")
        x0 = self.x_nominal.copy()
        psi = float(own.get("psi", own.get("cog")))
        sog = float(own.get("sog", speed_nominal))
        cog = float(own.get("cog", psi))
        beta = cog - psi
        for key, val in (("x", float(own["x"])), ("y", float(own["y"])), ("psi", psi),
                         ("u", float(own.get("u", sog * math.cos(beta)))),
                         ("v", float(own.get("v", sog * math.sin(beta)))),
                         ("r", float(own.get("r", 0.0)))):
            x0[self.idx[key]] = val
        X = np.repeat(x0[:, None], self.n_behaviours, axis=1)  # (nx, B), column-major map
        cmd = np.empty((2, self.n_behaviours))
        cmd[0] = np.repeat(course_nominal + np.asarray(offsets, float), ns)
        cmd[1] = np.tile(np.asarray(factors, float) * self.n0, nc)
        out = np.empty((n + 1, 3, self.n_behaviours))
        ix, iy, ipsi, iu, iv = (self.idx[k] for k in ("x", "y", "psi", "u", "v"))
        args, res = self._fast.args, self._fast.res[0]
        args[1][:] = cmd.ravel(order="F")
        for k in range(n + 1):
            out[k, 0], out[k, 1] = X[ix], X[iy]
            out[k, 2] = X[ipsi] + np.arctan2(X[iv], X[iu])
            if k == n:
                break
            args[0][:] = X.ravel(order="F")
            self._fast.evaluate()
            X = res.reshape(X.shape, order="F").copy()
        spd = None
        shape = (nc, ns, n + 1)
        xs = out[:, 0, :].T.reshape(shape)
        ys = out[:, 1, :].T.reshape(shape)
        chi = out[:, 2, :].T.reshape(shape)
        spd = np.empty(shape)
        spd[..., 1:] = np.hypot(np.diff(xs, axis=-1), np.diff(ys, axis=-1)) / dt
        spd[..., 0] = sog
        return OwnPrediction(np.arange(n + 1) * dt, xs, ys, chi, spd)

    @staticmethod
    def behaviours(offsets: Sequence[float], factors: Sequence[float]) -> int:
        """Number of behaviours of a grid (the map size to build for)."""
        return len(offsets) * len(factors)
