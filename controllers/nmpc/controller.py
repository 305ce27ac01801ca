"""Nonlinear model predictive berthing control (CasADi, multiple shooting).

The controller carries an :class:`plants.embedded.EmbeddedModel` (the full
low-speed MMG or a reduced model; it never imports a plant) and solves, every
sample, the optimal control problem

    min  sum_k 1/2 |r_k(X_k, U_k, U_k - U_{k-1})|^2 + 1/2 |r_N(X_N)|^2 + rho 1's
    s.t. X_0 = x_hat(t + tau)                          (estimate, delay-compensated)
         X_{k+1} = F(X_k, U_k)                         (RK4 of the embedded model)
         u_lo <= U_k <= u_hi,  |U_k - U_{k-1}| <= rate dt   (rudder, rpm incl. reversal,
                                                        thrusters)
         hull points of X_k outside the quay keep-out region: by a margin (soft,
                                   heavily penalised), outside at all (hard)
         |u|, |v|, |r| <= limits + s_v                 (approach speed, soft)
         |X_N - berth pose|, |u_N|, |v_N|, |r_N| <= tol + s_T   (terminal set, soft)

over N intervals of ``dt`` s (multiple shooting: the states of every node are
decision variables tied by equality constraints, Bock & Plitt 1984; Diehl et al.
2005 for the real-time iteration). The terminal set is softened with an exact L1
penalty (``rho`` large: it holds exactly whenever it is reachable within the
horizon; far from the berth it becomes an attraction instead of an infeasible
problem). Quay contact is excluded hard (the safety margin is soft with a heavy
exact penalty): a start across the quay face is infeasible on purpose and goes to
the fallback.

Two solvers:

``ipopt``
    IPOPT with exact Hessian on the NLP, warm-started from the shifted previous
    primal solution and multipliers (the robust default).
``rti``
    The real-time iteration: one Gauss-Newton SQP step per sample, the QP solved
    with a CasADi conic solver (``hpipm`` by default, given the stage structure
    of the problem; ``qrqp``, ``osqp``, ``qpoases`` ... where the CasADi build
    has them), linearised at the shifted previous solution. Without a previous
    solution (first sample, after a failure) it initialises with IPOPT.

A failed or late solve never raises: the controller applies the shifted
previous plan while one remains, else a safe stop command (rudder midship,
thrusters zero, propeller astern while moving ahead, else zero), rate-limited
so that the command constraints still hold; each case is counted.

Sign conventions (DESIGN.md): earth x north, y east, psi clockwise from north;
body x forward, y starboard; SI units and rad.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from controllers.base import Controller
from plants.angles import wrap_to_pi
from plants.embedded import EmbeddedModel
from plants.errors import InputError

__all__ = [
    "Quay", "NMPCConfig", "BerthingNMPC", "hull_points", "quay_clearance", "make_berthing_nmpc",
    "embedded_from_plant",
]

Array = NDArray[np.float64]

_NAV = ("x", "y", "psi", "u", "v", "r")

#: status codes of :meth:`BerthingNMPC.diagnostics` ``status``
STATUS_OK, STATUS_SHIFTED, STATUS_STOP = 0, 1, 2


@dataclass(frozen=True)
class Quay:
    """A quay as a keep-out region in the earth frame.

    Parameters
    ----------
    vertices : array_like, shape (m, 2)
        (x north, y east) in m. Two points: the quay face as an infinite line,
        the keep-out being the half-plane on the side away from ``water_point``.
        Three or more: a convex polygon (the quay body) to stay out of.
    margin : float
        Safety margin every hull point keeps from the region, m.
    water_point : array_like, shape (2,)
        Any point on the water side (needed for a line; for a polygon it is unused).
    smoothing : float
        Sharpness of the smooth maximum over the polygon edges, 1/m (polygon only).
        The constraint is made conservative by ``log(m) / smoothing``.
    """

    vertices: Array
    margin: float = 0.0
    water_point: Array | None = None
    smoothing: float = 40.0

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 2:
            raise InputError(
                f"quay vertices must have shape (m >= 2, 2) in m; got shape {v.shape}"
            )
        if not np.isfinite(v).all():
            raise InputError(f"quay vertices must be finite; got {v.tolist()}")
        if not (math.isfinite(self.margin) and self.margin >= 0.0):
            raise InputError(f"quay margin = {self.margin!r} m; expected a finite value >= 0")
        object.__setattr__(self, "vertices", v)
        if v.shape[0] == 2:
            if self.water_point is None:
                raise InputError("quay given as a line needs water_point (a point on the water)")
            wp = np.asarray(self.water_point, dtype=float)
            if wp.shape != (2,):
                raise InputError(f"water_point must have shape (2,); got {wp.shape}")
            object.__setattr__(self, "water_point", wp)
            if abs(self._line_distance(wp[0], wp[1], side=1.0)) < 1e-9:
                raise InputError(f"water_point {wp.tolist()} lies on the quay line")
        else:
            # orient counter-clockwise in (x, y) so outward normals are consistent
            area = 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
            if abs(area) < 1e-12:
                raise InputError("quay polygon has zero area")
            if area < 0:
                object.__setattr__(self, "vertices", v[::-1].copy())

    @property
    def is_line(self) -> bool:
        """Whether the quay is a line (half-plane) rather than a polygon."""
        return self.vertices.shape[0] == 2

    def _line_distance(self, px: Any, py: Any, side: float | None = None) -> Any:
        p0, p1 = self.vertices
        d = p1 - p0
        nrm = float(np.hypot(*d))
        cross = (d[0] * (py - p0[1]) - d[1] * (px - p0[0])) / nrm
        if side is None:
            wp = self.water_point
            assert wp is not None
            side = float(np.sign(self._line_distance(wp[0], wp[1], side=1.0)))
        return side * cross

    def _edge_distances(self, px: Any, py: Any) -> list[Any]:
        v = self.vertices
        out = []
        for i in range(v.shape[0]):
            a, b = v[i], v[(i + 1) % v.shape[0]]
            e = b - a
            nrm = float(np.hypot(*e))
            # counter-clockwise polygon in (x, y): outward normal is (e_y, -e_x)
            out.append((e[1] * (px - a[0]) - e[0] * (py - a[1])) / nrm)
        return out

    def clearance_symbolic(self, px: Any, py: Any) -> Any:
        """Smooth, conservative clearance of a point (CasADi), m (>= 0 outside)."""
        if self.is_line:
            return self._line_distance(px, py)
        d = self._edge_distances(px, py)
        k = self.smoothing
        m = len(d)
        return ca.log(sum(ca.exp(k * di) for di in d)) / k - math.log(m) / k

    def clearance(self, points: ArrayLike) -> Array:
        """Exact clearance of points, m: distance outside the region, negative inside.

        Parameters
        ----------
        points : array_like, shape (n, 2)
            (x, y) earth-frame points, m.
        """
        p = np.atleast_2d(np.asarray(points, dtype=float))
        if self.is_line:
            return np.asarray(self._line_distance(p[:, 0], p[:, 1]), dtype=float)
        d = np.array(self._edge_distances(p[:, 0], p[:, 1]))  # (m, n)
        inside = np.max(d, axis=0)
        # outside: Euclidean distance to the polygon boundary
        v = self.vertices
        dist = np.full(p.shape[0], np.inf)
        for i in range(v.shape[0]):
            a, b = v[i], v[(i + 1) % v.shape[0]]
            e = b - a
            s = np.clip(((p - a) @ e) / (e @ e), 0.0, 1.0)
            dist = np.minimum(dist, np.hypot(*(p - (a + s[:, None] * e)).T))
        return np.where(inside < 0.0, inside, dist)


def hull_points(length: float, beam: float) -> Array:
    """Body-frame points that bound the hull for the keep-out constraint, m, shape (6, 2).

    Bow, the four shoulders of a box of ``0.8 length`` by ``beam`` and the stern
    centre; a convex hull of an ordinary waterplane lies inside their convex hull
    to within the bow taper.
    """
    L, B = float(length), float(beam)
    return np.array(
        [
            [0.5 * L, 0.0],
            [0.35 * L, 0.5 * B],
            [0.35 * L, -0.5 * B],
            [-0.5 * L, 0.5 * B],
            [-0.5 * L, -0.5 * B],
            [-0.5 * L, 0.0],
        ]
    )


def quay_clearance(quay: Quay, outline: ArrayLike, x: float, y: float, psi: float) -> float:
    """Minimum clearance of a hull outline at pose (x, y, psi) from the quay, m.

    Parameters
    ----------
    quay : Quay
    outline : array_like, shape (n, 2)
        Hull polygon in body coordinates (x forward, y starboard), m.
    x, y, psi : float
        Pose of the body origin, m, m, rad.

    Returns
    -------
    float
        Smallest distance of the outline vertices to the keep-out region, m
        (negative: the hull is inside, i.e. contact). For a line quay this is
        exact for any polygon outline; for a polygon quay it is the vertex
        distance (the hull sides between vertices are not checked against quay
        corners).
    """
    o = np.asarray(outline, dtype=float)
    c, s = math.cos(psi), math.sin(psi)
    px = x + c * o[:, 0] - s * o[:, 1]
    py = y + s * o[:, 0] + c * o[:, 1]
    return float(np.min(quay.clearance(np.column_stack([px, py]))))


@dataclass
class NMPCConfig:
    """Settings of :class:`BerthingNMPC` (SI units, rad).

    Parameters
    ----------
    dt : float
        Control interval, s (also the sample period the controller expects).
    horizon : int
        Number of intervals N.
    substeps : int
        RK4 steps per interval in the prediction.
    solver : {"ipopt", "rti"}
        Full NLP solve or real-time iteration.
    qp_solver : str
        CasADi conic solver of the real-time iteration.
    max_iter : int
        IPOPT iteration cap (keeps runs deterministic and bounded).
    deadline : float or None
        Wall-time budget of a solve, s; a later solve counts as failed and the
        fallback is applied. ``None`` (default): no deadline, so that a run is
        reproducible bit for bit on any machine.
    input_lower, input_upper : dict
        Bounds of each commanded input by name (rad, rps, thruster units).
    input_rate : dict
        Rate limit of each input per second.
    input_weight, rate_weight : dict
        Weights of the normalised input (by its bound) and input rate (by its
        rate limit), per input name.
    position_weight, heading_weight, velocity_weight : float
        Stage weights of position error (per ship length), heading error (per
        rad) and velocities (u, v per ``speed_limit``, r per ``speed_limit/L``).
    terminal_weight : float
        Factor on the same residuals at the final node.
    speed_limit : tuple of float
        Soft limits on |u|, |v| (m/s) and |r| (rad/s) over the horizon.
    terminal_tolerance : tuple of float
        Terminal set: position (m), heading (rad), speeds (m/s; r in rad/s as
        speed / L).
    slack_weight : float
        Exact-penalty weight of the soft constraints.
    length : float
        Ship length for normalising, m.
    hull : array_like or None
        Body-frame hull points for the keep-out constraint (default
        :func:`hull_points` of ``length`` and ``beam``).
    beam : float
        Ship beam, m.
    quay : Quay or None
        Keep-out region.
    delay : float
        Actuator dead time to compensate, s: the estimate is predicted over it
        with the commands already issued.
    stop_propeller : float
        Propeller command of the safe stop while moving ahead (rps, usually < 0).
    stop_speed : float
        Forward speed above which the safe stop reverses the propeller, m/s.
    ipopt_options : dict
        Extra IPOPT options.
    reach : float or None
        Distance to the berth within which the berth and its terminal set are the
        target, m; farther away the target is a point this far along the line to
        the berth (default: half the distance at the speed limit over the horizon).
    bias_gain : float
        Gain of the offset-free acceleration-bias estimate (0: off).
    bias_limit : tuple of float
        Bounds of that bias on u', v' (m/s^2) and r' (rad/s^2).
    qp_options : dict
        Extra options of the QP solver (for HPIPM: its own option table).
    margin_weight : float
        Factor on ``slack_weight`` for entering the quay's safety margin (the margin
        is soft; contact itself is a hard constraint).
    rti_reinit_after : int
        Consecutive failed real-time iterations after which the next sample
        re-initialises with IPOPT (before that, it retries from the shifted guess).
        Default 1: in the berthing scenario the retries failed more often than not.
    rti_slack_curvature : float
        Curvature added to the slack variables in the real-time-iteration QP.
    hessian : {"exact", "gauss-newton"}
        Hessian given to IPOPT: the exact Lagrangian Hessian (default) or the
        Gauss-Newton matrix of the least-squares cost (cheaper per iteration; in
        the berthing problem it converged far worse, so it is not the default).
    """

    dt: float = 1.0
    horizon: int = 20
    substeps: int = 1
    solver: str = "ipopt"
    qp_solver: str = "hpipm"
    max_iter: int = 150
    deadline: float | None = None
    input_lower: dict[str, float] = field(default_factory=dict)
    input_upper: dict[str, float] = field(default_factory=dict)
    input_rate: dict[str, float] = field(default_factory=dict)
    input_weight: dict[str, float] = field(default_factory=dict)
    rate_weight: dict[str, float] = field(default_factory=dict)
    position_weight: float = 1.0
    heading_weight: float = 1.0
    velocity_weight: float = 0.3
    terminal_weight: float = 5.0
    speed_limit: tuple[float, float, float] = (0.3, 0.1, 0.1)
    terminal_tolerance: tuple[float, float, float] = (0.02, 0.02, 0.005)
    slack_weight: float = 100.0
    length: float = 1.0
    beam: float = 0.2
    hull: Any = None
    quay: Quay | None = None
    delay: float = 0.0
    stop_propeller: float = 0.0
    stop_speed: float = 0.02
    ipopt_options: dict[str, Any] = field(default_factory=dict)
    hessian: str = "exact"
    reach: float | None = None
    rti_slack_curvature: float = 0.0
    rti_reinit_after: int = 1
    margin_weight: float = 10.0
    qp_options: dict[str, Any] = field(default_factory=dict)
    bias_gain: float = 0.0
    bias_limit: tuple[float, float, float] = (2e-3, 2e-3, 1e-3)

    def validate(self, inputs: Sequence[str]) -> None:
        """Raise :class:`InputError` naming the setting when a value is unusable."""
        def positive(name: str, value: float) -> None:
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InputError(f"NMPC {name} = {value!r}; expected a finite number > 0")

        positive("dt", self.dt)
        positive("length", self.length)
        positive("beam", self.beam)
        if not (isinstance(self.horizon, int) and self.horizon >= 2):
            raise InputError(f"NMPC horizon = {self.horizon!r}; expected an integer >= 2")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise InputError(f"NMPC substeps = {self.substeps!r}; expected an integer >= 1")
        if self.hessian not in ("gauss-newton", "exact"):
            raise InputError(
                f"NMPC hessian = {self.hessian!r}; expected 'gauss-newton' or 'exact'")
        if self.solver not in ("ipopt", "rti"):
            raise InputError(f"NMPC solver = {self.solver!r}; expected 'ipopt' or 'rti'")
        if self.solver == "rti" and not ca.has_conic(self.qp_solver):
            raise InputError(
                f"NMPC qp_solver = {self.qp_solver!r} is not available in this CasADi build"
            )
        if self.deadline is not None:
            positive("deadline", self.deadline)
        if not (math.isfinite(self.delay) and self.delay >= 0):
            raise InputError(f"NMPC delay = {self.delay!r} s; expected a finite value >= 0")
        for table in ("input_lower", "input_upper", "input_rate", "input_weight", "rate_weight"):
            for key in getattr(self, table):
                if key not in inputs:
                    raise InputError(
                        f"NMPC {table} names input {key!r}; the embedded model's inputs are "
                        f"{', '.join(inputs)}"
                    )
        for name in inputs:
            lo = self.input_lower.get(name, -np.inf)
            hi = self.input_upper.get(name, np.inf)
            if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
                raise InputError(
                    f"NMPC bounds of input {name!r} = [{lo}, {hi}]; expected finite lower < upper"
                )
            rate = self.input_rate.get(name, np.inf)
            if not rate > 0:
                raise InputError(f"NMPC input_rate[{name!r}] = {rate!r}; expected > 0")
        if len(self.speed_limit) != 3 or min(self.speed_limit) <= 0:
            raise InputError(
                f"NMPC speed_limit = {self.speed_limit!r}; expected three positive numbers"
            )
        if len(self.terminal_tolerance) != 3 or min(self.terminal_tolerance) < 0:
            raise InputError(
                f"NMPC terminal_tolerance = {self.terminal_tolerance!r}; expected three "
                "numbers >= 0"
            )


class BerthingNMPC(Controller):
    """Multiple-shooting NMPC that brings the ship to a berth pose at rest.

    Parameters
    ----------
    model : EmbeddedModel
        Prediction model; must have states ``x``, ``y``, ``psi``, ``u``, ``v``, ``r``.
        Every model input is a command of this controller.
    berth : sequence of 3 floats
        Berth pose (x north m, y east m, psi rad) of the body origin.
    config : NMPCConfig
        Horizon, solver, constraints and weights.

    Notes
    -----
    ``reference`` in :meth:`step` may override the berth with a ``berth`` entry:
    a sequence (x m, y m, psi rad), or a mapping with ``x``, ``y`` (m) and ``psi``
    (deg: the scenario's ``[reference.berth]`` table as the engine passes it);
    or ``berth_x``/``berth_y``/``berth_psi`` entries (m, m, rad). Otherwise the
    constructor's berth holds.
    """

    def __init__(self, model: EmbeddedModel, berth: Sequence[float], config: NMPCConfig) -> None:
        missing = [n for n in _NAV if n not in model.state_names]
        if missing:
            raise InputError(
                f"embedded model {model.name!r} lacks states {missing}; the berthing NMPC "
                f"needs {list(_NAV)}"
            )
        config.validate(model.input_names)
        b = np.asarray(berth, dtype=float)
        if b.shape != (3,) or not np.isfinite(b).all():
            raise InputError(f"berth = {berth!r}; expected (x m, y m, psi rad), finite")
        self.model = model
        self.cfg = config
        self.berth = b
        self.commands = tuple(model.input_names)
        self._nav = {n: model.index(n) for n in _NAV}
        self._lo = np.array([config.input_lower[n] for n in model.input_names])
        self._hi = np.array([config.input_upper[n] for n in model.input_names])
        self._rate = np.array([config.input_rate.get(n, np.inf) for n in model.input_names])
        hull = hull_points(config.length, config.beam) if config.hull is None else config.hull
        self._hull = np.asarray(hull, dtype=float)
        self._u_init = np.zeros(model.nu)
        self._build()
        self.reset()

    # ----------------------------------------------------------------- problem
    def _build(self) -> None:
        cfg, m = self.cfg, self.model
        nx, nu, N = m.nx, m.nu, cfg.horizon
        F = m.discretize(cfg.dt, cfg.substeps)
        self._F = F
        ix, iy, ipsi = self._nav["x"], self._nav["y"], self._nav["psi"]
        iu, iv, ir = self._nav["u"], self._nav["v"], self._nav["r"]
        L = cfg.length
        ulim, vlim, rlim = cfg.speed_limit
        scale_u = np.maximum(np.maximum(np.abs(self._lo), np.abs(self._hi)), 1e-9)
        rate_dt = np.where(np.isfinite(self._rate), self._rate * cfg.dt, np.inf)
        rate_scale = np.where(np.isfinite(rate_dt), rate_dt, scale_u)
        wu = np.array([cfg.input_weight.get(n, 0.01) for n in m.input_names])
        wdu = np.array([cfg.rate_weight.get(n, 0.01) for n in m.input_names])

        # Stage-wise layout (what structure-exploiting QP solvers such as HPIPM need):
        # node state w_k = [x_k, up_k] (up: the input in force before stage k),
        # stage control v_k = [u_k, sv_k] (sv: speed-limit slacks of node k), and the
        # terminal-set slacks sT carried by the last control into w_N = [x_N, up_N, sT].
        # v_k = [u_k, speed slacks (3), keep-out margin slack (1)]; the last control also
        # carries the terminal node's 6 terminal-set slacks and its margin slack
        nw, nv, ne = nx + nu, nu + 4, 7
        # parameters: initial state, input in force, target pose, terminal-set
        # tolerances (position m, heading rad, speed m/s) and the velocity-weight factor
        # ... and the estimated acceleration bias (u', v', r') of the offset-free scheme
        P = ca.SX.sym("P", nx + nu + 10)
        x0p, uprev = P[:nx], P[nx:nx + nu]
        tgt, tolp, wvel = P[nx + nu:nx + nu + 3], P[nx + nu + 3:nx + nu + 6], P[nx + nu + 6]
        bias = P[nx + nu + 7:]
        bias_full = [0] * nx
        bias_full[iu], bias_full[iv], bias_full[ir] = bias[0], bias[1], bias[2]
        bias_step = cfg.dt * ca.vertcat(*bias_full)
        W = [ca.SX.sym(f"w{k}", nw) for k in range(N)] + [ca.SX.sym(f"w{N}", nw + ne)]
        V = [ca.SX.sym(f"v{k}", nv) for k in range(N - 1)] + [ca.SX.sym(f"v{N - 1}", nv + ne)]

        res: list[Any] = []
        g: list[Any] = []
        lbg: list[float] = []
        ubg: list[float] = []
        ng = [0] * (N + 1)

        safety: list[bool] = []

        def add(stage: int, expr: Any, lo: Any, hi: Any, gap: bool = False,
                safe: bool = False) -> None:
            n = expr.shape[0]
            g.append(expr)
            safety.extend([safe] * n)
            lbg.extend(np.broadcast_to(lo, (n,)).tolist())
            ubg.extend(np.broadcast_to(hi, (n,)).tolist())
            if not gap:
                ng[stage] += n

        def state_residual(xk: Any, w: float) -> list[Any]:
            sw = math.sqrt(w)
            return [
                sw * cfg.position_weight * (xk[ix] - tgt[0]) / L,
                sw * cfg.position_weight * (xk[iy] - tgt[1]) / L,
                sw * cfg.heading_weight * (xk[ipsi] - tgt[2]),
                wvel * sw * cfg.velocity_weight * xk[iu] / ulim,
                wvel * sw * cfg.velocity_weight * xk[iv] / ulim,
                wvel * sw * cfg.velocity_weight * xk[ir] * L / ulim,
            ]

        def keep_out(stage: int, xk: Any, slack: Any) -> None:
            # clearance + slack >= margin with 0 <= slack <= margin: the margin is soft
            # (heavily penalised), contact (clearance < 0) is excluded hard
            if cfg.quay is None:
                return
            c, s = ca.cos(xk[ipsi]), ca.sin(xk[ipsi])
            for hx, hy in self._hull:
                px = xk[ix] + c * hx - s * hy
                py = xk[iy] + s * hx + c * hy
                add(stage, cfg.quay.clearance_symbolic(px, py) + slack, cfg.quay.margin,
                    np.inf, safe=True)

        finite = np.flatnonzero(np.isfinite(rate_dt))
        for k in range(N):
            xk, upk = W[k][:nx], W[k][nx:nx + nu]
            uk, sv = V[k][:nu], V[k][nu:nu + 3]
            nxt = [F(xk, uk) + bias_step, uk]
            if k == N - 1:
                nxt.append(V[k][nv:])
            add(k, ca.vertcat(*nxt) - W[k + 1], 0.0, 0.0, gap=True)
            if k == 0:
                add(k, ca.vertcat(xk - x0p, upk - uprev), 0.0, 0.0)
            else:
                keep_out(k, xk, V[k][nu + 3])
                res.extend(state_residual(xk, 1.0))
            du = uk - upk
            if finite.size:
                add(k, ca.vertcat(*[du[i] for i in finite]), -rate_dt[finite], rate_dt[finite])
            for j, (idx, lim) in enumerate(((iu, ulim), (iv, vlim), (ir, rlim))):
                add(k, xk[idx] - sv[j], -np.inf, lim)
                add(k, xk[idx] + sv[j], -lim, np.inf)
            res.extend([math.sqrt(wu[i]) * uk[i] / scale_u[i] for i in range(nu)])
            res.extend([math.sqrt(wdu[i]) * du[i] / rate_scale[i] for i in range(nu)])
        xN, sT = W[N][:nx], W[N][nw:nw + 6]
        keep_out(N, xN, W[N][nw + 6])
        res.extend(state_residual(xN, cfg.terminal_weight))
        tp, th, ts = tolp[0], tolp[1], tolp[2]
        term = [
            (xN[ix] - tgt[0], tp), (xN[iy] - tgt[1], tp), (xN[ipsi] - tgt[2], th),
            (xN[iu], ts), (xN[iv], ts), (xN[ir] * L, ts),
        ]
        for j, (e, tol) in enumerate(term):
            add(N, e - sT[j] - tol, -np.inf, 0.0)
            add(N, e + sT[j] + tol, 0.0, np.inf)

        parts: list[Any] = []
        lbz: list[Array] = []
        ubz: list[Array] = []
        slack_mask: list[Array] = []
        margin = cfg.quay.margin if cfg.quay is not None else 0.0
        ext_hi = np.array([np.inf] * 6 + [margin])  # terminal-set slacks, margin slack
        ext_w = np.array([1.0] * 6 + [cfg.margin_weight])
        for k in range(N):
            parts += [W[k], V[k]]
            lbz.append(-np.inf * np.ones(nw))
            ubz.append(np.inf * np.ones(nw))
            slack_mask.append(np.zeros(nw))
            hi = [self._hi, np.inf * np.ones(3), [margin]] + ([ext_hi] if k == N - 1 else [])
            w = [np.zeros(nu), np.ones(3), [cfg.margin_weight]] + ([ext_w] if k == N - 1 else [])
            lbz.append(np.concatenate([self._lo, np.zeros(V[k].numel() - nu)]))
            ubz.append(np.concatenate(hi))
            slack_mask.append(np.concatenate(w))
        parts.append(W[N])
        lbz.append(np.concatenate([-np.inf * np.ones(nw), np.zeros(ne)]))
        ubz.append(np.concatenate([np.inf * np.ones(nw), ext_hi]))
        slack_mask.append(np.concatenate([np.zeros(nw), ext_w]))
        z = ca.vertcat(*parts)
        self._lbz, self._ubz = np.concatenate(lbz), np.concatenate(ubz)
        mask = np.concatenate(slack_mask)
        # offsets of x_k and u_k in z (the last control is longer by ne)
        stride = nw + nv
        self._ox = np.array([k * stride for k in range(N)] + [N * stride + ne])
        self._ou = np.array([k * stride + nw for k in range(N)])
        self._stage = (nw, nv, stride)
        self._nx_list = [nw] * N + [nw + ne]
        self._nu_list = [nv] * (N - 1) + [nv + ne, 0]
        self._ng_list = ng

        rvec = ca.vertcat(*res)
        cost_lin = ca.DM(cfg.slack_weight * mask)
        f = 0.5 * ca.dot(rvec, rvec) + ca.dot(cost_lin, z)
        gvec = ca.vertcat(*g)
        self._nz, self._np = z.numel(), P.numel()
        self._lbg = np.array(lbg)
        self._ubg = np.array(ubg)
        self._safety_rows = np.flatnonzero(safety)
        self._cost = ca.Function("cost", [z, P], [f])
        self._gfun = ca.Function("g", [z, P], [gvec])
        # IPOPT: the solver of "ipopt", and the (re-)initialisation of "rti"
        opts = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.max_iter": cfg.max_iter,
            "ipopt.tol": 1e-6,
            "ipopt.acceptable_tol": 1e-4,
            "ipopt.acceptable_iter": 3,
            "ipopt.mu_strategy": "adaptive",
            "ipopt.warm_start_init_point": "yes",
            "ipopt.warm_start_bound_push": 1e-6,
            "ipopt.warm_start_mult_bound_push": 1e-6,
            "ipopt.mu_init": 1e-3,
            "ipopt.linear_solver": "mumps",
            "error_on_fail": False,
        }
        if cfg.deadline is not None:
            opts["ipopt.max_wall_time"] = float(cfg.deadline)
        opts.update({k if k.startswith("ipopt.") else f"ipopt.{k}": v
                     for k, v in cfg.ipopt_options.items()})
        nlp = {"x": z, "p": P, "f": f, "g": gvec}
        Jr = ca.jacobian(rvec, z)
        if cfg.hessian == "gauss-newton":
            # Gauss-Newton Hessian of the least-squares cost; constraint curvature left out
            # (positive semi-definite, and far cheaper than the exact Lagrangian Hessian)
            lam_f = ca.SX.sym("lam_f")
            lam_g = ca.SX.sym("lam_g", gvec.numel())
            opts["hess_lag"] = ca.Function(
                "nlp_hess_l", [z, P, lam_f, lam_g], [ca.triu(lam_f * ca.mtimes(Jr.T, Jr))],
                ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
        self._nlp = ca.nlpsol("nmpc", "ipopt", nlp, opts)
        # cold starts (no previous solution): IPOPT's default barrier start, more iterations
        cold = {k: v for k, v in opts.items() if "warm_start" not in k and k != "ipopt.mu_init"}
        cold["ipopt.max_iter"] = max(3 * cfg.max_iter, 300)
        if cfg.deadline is None:
            # a wall-time cap of ipopt_options bounds the warm solves only: a cold start
            # has no previous plan to fall back on
            cold.pop("ipopt.max_wall_time", None)
        self._nlp_cold = ca.nlpsol("nmpc_cold", "ipopt", nlp, cold)
        if cfg.solver == "rti":
            # regularised Gauss-Newton Hessian; the slacks (linear cost only) get a small
            # curvature so that the interior-point QP stays well conditioned
            reg = ca.DM(1e-6 + cfg.rti_slack_curvature * mask)
            H = ca.mtimes(Jr.T, Jr) + ca.diag(reg)
            grad = ca.mtimes(Jr.T, rvec) + cost_lin
            Jg = ca.jacobian(gvec, z)
            self._qpdata = ca.Function("qpdata", [z, P], [H, grad, Jg, gvec])
            qp_opts: dict[str, Any] = {"error_on_fail": False}
            if cfg.qp_solver == "hpipm":
                qp_opts.update({"N": N, "nx": self._nx_list, "nu": self._nu_list,
                                "ng": self._ng_list, "inf": 1e6,
                                "hpipm": {"iter_max": 100, "mode": "robust"}})
            elif cfg.qp_solver == "qrqp":
                qp_opts.update({"print_iter": False, "print_header": False, "print_info": False})
            elif cfg.qp_solver == "osqp":
                qp_opts.update({"osqp": {"verbose": False, "eps_abs": 1e-6, "eps_rel": 1e-6,
                                         "polish": True, "max_iter": 4000}})
            elif cfg.qp_solver == "qpoases":
                qp_opts.update({"printLevel": "none", "sparse": True})
            if cfg.qp_options:
                if cfg.qp_solver in qp_opts and isinstance(qp_opts[cfg.qp_solver], dict):
                    qp_opts[cfg.qp_solver].update(cfg.qp_options)
                else:
                    qp_opts.update(cfg.qp_options)
            self._qp = ca.conic("rti_qp", cfg.qp_solver, {"h": H.sparsity(), "a": Jg.sparsity()},
                                qp_opts)
        # delay prediction: one RK4 step of variable length
        xs, us, hs = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("h")
        k1 = m.f(xs, us)
        k2 = m.f(xs + hs / 2 * k1, us)
        k3 = m.f(xs + hs / 2 * k2, us)
        k4 = m.f(xs + hs * k3, us)
        self._rk = ca.Function("rk", [xs, us, hs], [xs + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])

    def _unpack(self, z: Array) -> tuple[Array, Array]:
        nx, nu = self.model.nx, self.model.nu
        X = np.stack([z[o:o + nx] for o in self._ox])
        U = np.stack([z[o:o + nu] for o in self._ou])
        return X, U

    # ----------------------------------------------------------------- runtime
    def reset(self) -> None:
        """Forget the plan, the warm start, the command history and the counters."""
        self._z: Array | None = None
        self._lam_g: Array | None = None
        self._lam_x: Array | None = None
        self._plan_U: Array | None = None
        self._plan_X: Array | None = None
        self._plan_t = -np.inf
        self._qp_lam: tuple[Any, Any] | None = None
        self._z_t = -np.inf
        self._t_last: float | None = None
        self._u_last = np.clip(self._u_init.copy(), self._lo, self._hi)
        self._history: list[tuple[float, Array]] = []
        self.failures = 0
        self.fallback_shifted = 0
        self.fallback_stop = 0
        self.solves = 0
        self.inexact_qp = 0
        self.inexact_nlp = 0
        self._consecutive = 0
        self.failure_reasons: dict[str, int] = {}
        self.solve_times: list[float] = []
        self._diag: dict[str, float] = {}
        self._mode_far = False
        self._bias = np.zeros(3)
        self._last_ok = False

    def set_last_command(self, command: Mapping[str, float]) -> None:
        """Tell the controller the command in force before its first sample (by name)."""
        for i, n in enumerate(self.model.input_names):
            if n in command:
                self._u_init[i] = float(command[n])
        self._u_last = np.clip(self._u_init.copy(), self._lo, self._hi)

    def _target(self, reference: Mapping[str, Any]) -> Array:
        if "berth" in reference and isinstance(reference["berth"], Mapping):
            # the scenario's [reference.berth] table as the engine passes it (psi in deg)
            b = reference["berth"]
            return np.array([float(b["x"]), float(b["y"]), math.radians(float(b["psi"]))])
        if "berth" in reference:
            b = np.asarray(reference["berth"], dtype=float)
            if b.shape != (3,):
                raise InputError(f"reference berth = {reference['berth']!r}; expected (x, y, psi)")
            return b
        if "berth_x" in reference:
            return np.array([reference["berth_x"], reference["berth_y"], reference["berth_psi"]],
                            dtype=float)
        return self.berth

    def _initial_state(self, estimate: Mapping[str, float], t: float, tgt: Array) -> Array:
        m = self.model
        x0 = np.zeros(m.nx)
        if self._plan_X is not None and self._t_last is not None:
            k = int(round((t - self._plan_t) / self.cfg.dt))
            x0[:] = self._plan_X[min(max(k, 0), self.cfg.horizon)]
        for i, n in enumerate(m.state_names):
            if n in estimate:
                x0[i] = float(estimate[n])
        ipsi = self._nav["psi"]
        x0[ipsi] = tgt[2] + wrap_to_pi(x0[ipsi] - tgt[2])
        # actuator dead time: predict over it with the commands already issued
        tau = self.cfg.delay
        if tau > 0:
            s, t_end = t, t + tau
            while s < t_end - 1e-12:
                u = self._u_last
                nxt = t_end
                for ti, ui in self._history:
                    if ti + tau <= s + 1e-12:
                        u = ui
                    elif ti + tau < nxt:
                        nxt = ti + tau
                h = nxt - s
                n_sub = max(1, int(math.ceil(h / (self.cfg.dt / 4))))
                for _ in range(n_sub):
                    x0 = np.asarray(self._rk(x0, u, h / n_sub), dtype=float).ravel()
                s = nxt
        return x0

    def _pack(self, X: Array, U: Array, x0: Array) -> Array:
        """Decision vector from states (N+1, nx) and inputs (N, nu); slacks zero."""
        nx, nu, N = self.model.nx, self.model.nu, self.cfg.horizon
        z = np.zeros(self._nz)
        up = self._u_last
        for k in range(N + 1):
            o = self._ox[k]
            z[o:o + nx] = X[k]
            z[o + nx:o + nx + nu] = up
            if k < N:
                z[self._ou[k]:self._ou[k] + nu] = U[k]
                up = U[k]
        return z

    def _guess(self, x0: Array, t: float) -> Array:
        nx, N = self.model.nx, self.cfg.horizon
        if self._z is None:
            # cold start: roll the model out with the command in force (dynamically feasible).
            # Inputs exactly at zero are nudged by 1 % of their range: thrust laws in
            # n |n| have a zero gradient there, a stationary point a solver cannot leave.
            u0 = np.where(self._u_last == 0.0, 0.01 * self._hi, self._u_last)
            U = np.tile(np.clip(u0, self._lo, self._hi), (N, 1))
            X = np.empty((N + 1, nx))
            X[0] = x0
            for k in range(N):
                X[k + 1] = np.asarray(self._F(X[k], U[k]), dtype=float).ravel()
            if not np.isfinite(X).all():
                X = np.tile(x0, (N + 1, 1))
            return self._pack(X, U, x0)
        Xp, Up = self._unpack(self._z)
        k = max(1, int(round((t - self._z_t) / self.cfg.dt))) if self._t_last is not None else 0
        k = min(k, N)
        X = np.vstack([Xp[k:], np.repeat(Xp[-1:], k, axis=0)])
        U = np.vstack([Up[k:], np.repeat(Up[-1:], k, axis=0)]) if k < N else np.tile(Up[-1], (N, 1))
        X[0] = x0
        return self._pack(X, U, x0)

    def _solve_ipopt(self, z0: Array, p: Array) -> tuple[Array, bool, int, str]:
        args: dict[str, Any] = {"x0": z0, "p": p, "lbx": self._lbz, "ubx": self._ubz,
                                "lbg": self._lbg, "ubg": self._ubg}
        solver = self._nlp_cold if self._z is None else self._nlp
        if self._lam_g is not None and self._z is not None:
            args["lam_g0"] = self._lam_g
            args["lam_x0"] = self._lam_x
        sol = solver(**args)
        st = solver.stats()
        status = str(st.get("return_status", "unknown"))
        ok = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        z = np.asarray(sol["x"], dtype=float).ravel()
        capped = status in ("Maximum_Iterations_Exceeded", "Maximum_WallTime_Exceeded")
        if not ok and capped and np.isfinite(z).all():
            # as in a real-time iteration, an unconverged iterate (iteration cap, or the
            # wall-time cap of ipopt_options max_wall_time) is a usable plan when it is
            # feasible: constraints to 1e-4, the keep-out to its margin
            gv = np.asarray(sol["g"], dtype=float).ravel()
            viol = max(float(np.max(self._lbg - gv, initial=0.0)),
                       float(np.max(gv - self._ubg, initial=0.0)))
            if viol <= 1e-4:
                ok = True
                status = f"{status} (feasible iterate used)"
                self.inexact_nlp += 1
        if ok:
            self._lam_g = np.asarray(sol["lam_g"], dtype=float).ravel()
            self._lam_x = np.asarray(sol["lam_x"], dtype=float).ravel()
        else:
            self._lam_g = self._lam_x = None
        return z, ok, int(st.get("iter_count", -1)), status

    def _sqp_step(self, z: Array, p: Array) -> tuple[Array, bool]:
        H, grad, Jg, gv = self._qpdata(z, p)
        gv = np.asarray(gv, dtype=float).ravel()
        args: dict[str, Any] = {"h": H, "g": grad, "a": Jg, "lba": self._lbg - gv,
                                "uba": self._ubg - gv, "lbx": self._lbz - z,
                                "ubx": self._ubz - z}
        if self._qp_lam is not None and self.cfg.qp_solver != "hpipm":
            args["lam_x0"], args["lam_a0"] = self._qp_lam
        sol = self._qp(**args)
        ok = bool(self._qp.stats().get("success", False))
        dz = np.asarray(sol["x"], dtype=float).ravel()
        if not np.isfinite(dz).all():
            return z, False
        if not ok:
            # An interior-point QP stopped early (HPIPM: minimum step length, iteration
            # limit) can still hold a usable step: accept it when the linearised
            # constraints and bounds hold to 1e-4 (the safety check follows).
            a = np.asarray(ca.mtimes(Jg, ca.DM(dz)), dtype=float).ravel()
            viol = max(float(np.max(self._lbg - gv - a, initial=0.0)),
                       float(np.max(a - (self._ubg - gv), initial=0.0)),
                       float(np.max(self._lbz - z - dz, initial=0.0)),
                       float(np.max(dz - (self._ubz - z), initial=0.0)))
            ok = viol <= 1e-4
            self.inexact_qp += int(ok)
        self._qp_lam = (sol["lam_x"], sol["lam_a"]) if ok else None
        return z + dz, ok

    def _solve_rti(self, z0: Array, p: Array) -> tuple[Array, bool, int, str]:
        if self._z is None:
            # no previous solution to linearise at: initialise with a full IPOPT solve
            z, ok, iters, status = self._solve_ipopt(z0, p)
            return z, ok, iters, f"init {status}"
        iters = 1
        z, ok = self._sqp_step(z0, p)
        if not ok:
            return z, ok, iters, f"QP failed ({self._qp.stats().get('return_status', '?')})"
        if ok and self._safety_rows.size:
            # one SQP step leaves a linearisation error; the keep-out (safety) rows must
            # still hold to within a quarter of the margin (1 cm if there is no margin)
            gv = np.asarray(self._gfun(z, p), dtype=float).ravel()[self._safety_rows]
            viol = float(np.max(self._lbg[self._safety_rows] - gv))
            tol = 0.25 * self.cfg.quay.margin if self.cfg.quay and self.cfg.quay.margin else 0.01
            if viol > tol:
                return z, False, iters, "keep-out violated"
        return z, ok, iters, "QP solved" if ok else "QP failed"

    def step(self, t: float, estimate: Mapping[str, float],
             reference: Mapping[str, Any]) -> dict[str, float]:
        """One sample: solve (or fall back) and return the first command, by input name.

        Parameters
        ----------
        t : float
            Time, s.
        estimate : mapping
            ``x``, ``y`` (m), ``psi`` (rad), ``u``, ``v`` (m/s), ``r`` (rad/s); other
            embedded-model states by name when the observer has them.
        reference : mapping
            Optional berth override (see the class notes).

        Returns
        -------
        dict
            Commands by input name (SI units).
        """
        tgt = self._target(reference)
        tgt = np.array([tgt[0], tgt[1], float(tgt[2])])
        x0 = self._initial_state(estimate, t, tgt)
        self._update_bias(x0, t)
        p = np.concatenate([x0, self._u_last, self._horizon_target(x0, tgt), self._bias])
        z0 = self._guess(x0, t)
        self._last_p = p
        t0 = time.perf_counter()
        try:
            if self.cfg.solver == "ipopt":
                z, ok, iters, status = self._solve_ipopt(z0, p)
            else:
                z, ok, iters, status = self._solve_rti(z0, p)
        except RuntimeError as exc:  # CasADi evaluation errors (NaN in model etc.)
            z, ok, iters, status = z0, False, 0, f"error: {exc}"
        elapsed = time.perf_counter() - t0
        self.solves += 1
        self.solve_times.append(elapsed)
        late = self.cfg.deadline is not None and elapsed > self.cfg.deadline
        ok = ok and not late and bool(np.isfinite(z).all())
        self._last_ok = ok
        mode = STATUS_OK
        if ok:
            X, U = self._unpack(z)
            u_cmd = U[0].copy()
            self._z = z
            self._plan_X, self._plan_U, self._plan_t = X, U, t
            self._z_t = t
            self._consecutive = 0
        else:
            self.failures += 1
            key = "late" if late else status.split(" ")[0] if status.startswith("init") \
                else status
            self.failure_reasons[key] = self.failure_reasons.get(key, 0) + 1
            self._consecutive += 1
            if self.cfg.solver == "rti":
                if self._consecutive >= self.cfg.rti_reinit_after or self._z is None:
                    self._z = None  # re-initialise the real-time iteration with IPOPT
                else:
                    # retry next sample from the shifted guess (keeps the time of a sample)
                    self._z, self._z_t = z0, t
            elif np.isfinite(z).all() and not late:
                # the unconverged iterate is no plan, but still the best warm start
                self._z, self._z_t = z, t
            k = int(round((t - self._plan_t) / self.cfg.dt)) if self._plan_U is not None else -1
            if self._plan_U is not None and 0 < k < self.cfg.horizon:
                u_cmd = self._plan_U[k].copy()
                mode = STATUS_SHIFTED
                self.fallback_shifted += 1
            else:
                u_cmd = self._stop_command(estimate)
                mode = STATUS_STOP
                self.fallback_stop += 1
        # the command constraints hold for every command, fallbacks included
        u_cmd = np.clip(u_cmd, self._lo, self._hi)
        lim = self._rate * self.cfg.dt
        u_cmd = np.clip(u_cmd, self._u_last - lim, self._u_last + lim)
        self._u_last = u_cmd
        self._history.append((t, u_cmd.copy()))
        horizon_keep = t - self.cfg.delay - 2 * self.cfg.dt
        self._history = [h for h in self._history if h[0] >= horizon_keep]
        self._t_last = t
        self._diag = {
            "solve_time_s": elapsed,
            "iterations": float(iters),
            "status": float(mode),
            "solver_ok": float(ok),
            "failures": float(self.failures),
            "fallback_shifted": float(self.fallback_shifted),
            "fallback_stop": float(self.fallback_stop),
            "approach_mode": float(self._mode_far),
            "bias_u": float(self._bias[0]),
            "bias_v": float(self._bias[1]),
            "bias_r": float(self._bias[2]),
        }
        if ok:
            self._diag["cost"] = float(self._cost(z, p))
            X = self._plan_X
            assert X is not None
            ix, iy = self._nav["x"], self._nav["y"]
            self._diag["terminal_position_error_m"] = float(
                np.hypot(X[-1, ix] - tgt[0], X[-1, iy] - tgt[1]))
        self.last_status = status
        return {n: float(u_cmd[i]) for i, n in enumerate(self.model.input_names)}

    def _update_bias(self, x0: Array, t: float) -> None:
        """Offset-free NMPC: integrate the one-step prediction error of u, v, r.

        The error between the (delay-compensated) estimate and the last plan's
        prediction for this instant, divided by the elapsed time, is the
        acceleration the embedded model misses (model error, unforecast wind);
        a fraction ``bias_gain`` of it is added to a constant acceleration bias
        in the prediction each sample (a disturbance model with integral action,
        Pannocchia & Rawlings 2003), clipped to ``bias_limit``.
        """
        if self.cfg.bias_gain <= 0 or self._plan_X is None or not self._last_ok:
            return
        k = int(round((t - self._plan_t) / self.cfg.dt))
        if k != 1:
            return
        idx = [self._nav["u"], self._nav["v"], self._nav["r"]]
        err = (x0[idx] - self._plan_X[1, idx]) / self.cfg.dt
        lim = np.asarray(self.cfg.bias_limit, dtype=float)
        self._bias = np.clip(self._bias + self.cfg.bias_gain * err, -lim, lim)

    def _horizon_target(self, x0: Array, berth: Array) -> Array:
        """Target, terminal tolerances and velocity weight of this solve (parameter tail).

        Within ``reach`` of the berth the target is the berth with the terminal set at
        rest. Farther away (the berth cannot be reached at rest within the horizon) the
        target is the point ``reach`` along the straight line to the berth, with no
        terminal set and no velocity penalty: the ship keeps its approach speed
        (bounded by the soft speed limit) instead of braking for an unreachable stop.
        """
        cfg = self.cfg
        reach = cfg.reach if cfg.reach is not None else \
            0.5 * cfg.speed_limit[0] * cfg.horizon * cfg.dt
        ix, iy = self._nav["x"], self._nav["y"]
        d = np.array([berth[0] - x0[ix], berth[1] - x0[iy]])
        dist = float(np.hypot(*d))
        tol = np.array(cfg.terminal_tolerance, dtype=float)
        if dist <= reach:
            if self._mode_far:
                self._lam_g = self._lam_x = None  # other active set: drop the multipliers
            self._mode_far = False
            return np.concatenate([berth, tol, [1.0]])
        self._mode_far = True
        carrot = np.array([x0[ix], x0[iy]]) + d / dist * reach
        return np.concatenate([carrot, [berth[2]], [1e3, 1e3, 1e3], [0.0]])

    def _named(self, u: Array) -> dict[str, float]:
        return {n: float(u[i]) for i, n in enumerate(self.model.input_names)}

    def _stop_command(self, estimate: Mapping[str, float]) -> Array:
        u = np.zeros(self.model.nu)
        names = self.model.input_names
        if "n" in names:
            moving_ahead = float(estimate.get("u", 0.0)) > self.cfg.stop_speed
            u[names.index("n")] = self.cfg.stop_propeller if moving_ahead else 0.0
        return np.clip(u, self._lo, self._hi)

    @property
    def plan(self) -> tuple[Array, Array] | None:
        """The last successful plan (X of shape (N+1, nx), U of shape (N, nu)), or None."""
        if self._plan_X is None or self._plan_U is None:
            return None
        return self._plan_X, self._plan_U

    def diagnostics(self) -> dict[str, float]:
        """Solve time (s), iterations, status (0 solved, 1 shifted plan, 2 safe stop), counters."""
        return dict(self._diag)


# ----------------------------------------------------------------------------- factory
_FACTORY_KEYS = {
    "type", "rate_hz", "horizon", "substeps", "solver", "qp_solver", "max_iter", "deadline",
    "embedded", "position_weight", "heading_weight", "velocity_weight", "terminal_weight",
    "input_weight", "rate_weight", "speed_limit", "terminal_tolerance", "slack_weight",
    "delay", "stop_propeller", "stop_speed", "ipopt_options", "hessian", "reach", "bias_gain",
    "qp_options", "margin_weight",
}


def make_berthing_nmpc(plant: Any, section: Mapping[str, Any], scenario: Any) -> BerthingNMPC:
    """Factory of the ``nmpc-berthing`` controller (``workbench.sim.components.CONTROLLERS``).

    Parameters
    ----------
    plant : Plant
        The simulated plant; the embedded model is derived from it and the
        controller never sees the plant itself.
    section : mapping
        ``[controller]`` table. Keys: ``rate_hz`` (the control interval is its
        inverse), ``horizon``, ``substeps``, ``solver`` ("ipopt" | "rti"),
        ``qp_solver``, ``max_iter``, ``deadline`` (s), ``embedded``
        ("reduced": :func:`fit_berthing_model` fitted with the forecast mean wind
        of ``[environment.wind]``, default; "reduced-calm": fitted without wind;
        "plant-wind"/"plant-calm": the full plant with/without that wind),
        ``hessian``, weights (``position_weight``, ``heading_weight``,
        ``velocity_weight``, ``terminal_weight``, ``slack_weight``, tables
        ``input_weight``/``rate_weight`` by input), ``speed_limit`` [m/s, m/s,
        deg/s], ``terminal_tolerance`` [m, deg, m/s], ``margin_weight``,
        ``qp_options``, ``reach`` (m), ``bias_gain``, ``delay`` (s, default: the
        largest actuator dead time), ``stop_propeller`` (rps), ``stop_speed`` (m/s).
    scenario : Scenario
        For ``[reference.berth]`` (``x``, ``y`` m, ``psi`` deg, ``quay`` list of
        [x, y] points m, ``margin`` m, optional ``water_point``), the actuator
        rates and the wind forecast.

    Returns
    -------
    BerthingNMPC
    """
    unknown = set(section) - _FACTORY_KEYS
    if unknown:
        raise InputError(
            f"controller (nmpc-berthing): unknown key(s) {', '.join(sorted(unknown))}; known: "
            f"{', '.join(sorted(_FACTORY_KEYS))}"
        )
    data = scenario.data
    berth = dict(data.get("reference", {}).get("berth", {}))
    for key in ("x", "y", "psi", "quay"):
        if key not in berth:
            raise InputError(f"reference.berth.{key} is missing (x, y m; psi deg; quay points m)")
    pose = (float(berth["x"]), float(berth["y"]), math.radians(float(berth["psi"])))
    quay = Quay(np.asarray(berth["quay"], dtype=float), margin=float(berth.get("margin", 0.05)),
                water_point=np.asarray(berth.get("water_point", pose[:2]), dtype=float))
    embedded = str(section.get("embedded", "reduced"))
    wind = data.get("environment", {}).get("wind", {})
    choices = ("reduced", "reduced-calm", "plant-wind", "plant-calm")
    if embedded not in choices:
        raise InputError(f"controller.embedded = {embedded!r}; expected one of {choices}")
    w = None
    if not embedded.endswith("calm") and "wind_speed" in plant.disturbance_names:
        w = plant.disturbance_vector(wind_speed=float(wind.get("speed", 0.0)),
                                     wind_dir=math.radians(float(wind.get("direction", 0.0))))
    if embedded.startswith("reduced"):
        model = fit_berthing_model(plant, w)
    else:
        model = embedded_from_plant(plant, w)
    lo, hi = plant.input_bounds()
    names = plant.input_names
    acts = data.get("actuators", {})
    rates: dict[str, float] = {}
    delays: list[float] = [0.0]
    if "delta" in names:
        rud = acts.get("rudder", {})
        rates["delta"] = math.radians(float(rud.get("rate", math.degrees(plant.rudder_rate))))
        if "limit" in rud:
            i = names.index("delta")
            lo[i], hi[i] = -math.radians(float(rud["limit"])), math.radians(float(rud["limit"]))
        delays.append(float(rud.get("dead_time", 0.0)))
    prop = acts.get("propeller", {})
    if "n" in names and "rate" in prop:
        rates["n"] = float(prop["rate"])
    delays.append(float(prop.get("dead_time", 0.0)))
    thr = acts.get("thrusters", {})
    for inp in thr.get("inputs", []):
        if "rate" in thr:
            rates[inp] = float(thr["rate"])
    delays.append(float(thr.get("dead_time", 0.0)))
    rate_hz = float(section.get("rate_hz", 1.0))
    sl = section.get("speed_limit", [0.25, 0.08, 3.0])
    tt = section.get("terminal_tolerance", [0.01, 0.5, 0.005])
    cfg = NMPCConfig(
        dt=1.0 / rate_hz,
        horizon=int(section.get("horizon", 20)),
        substeps=int(section.get("substeps", 1)),
        solver=str(section.get("solver", "ipopt")),
        qp_solver=str(section.get("qp_solver", "hpipm")),
        max_iter=int(section.get("max_iter", 150)),
        deadline=None if section.get("deadline") is None else float(section["deadline"]),
        input_lower=dict(zip(names, lo.tolist(), strict=True)),
        input_upper=dict(zip(names, hi.tolist(), strict=True)),
        input_rate=rates,
        input_weight={k: float(v) for k, v in section.get("input_weight", {}).items()},
        rate_weight={k: float(v) for k, v in section.get("rate_weight", {}).items()},
        position_weight=float(section.get("position_weight", 1.0)),
        heading_weight=float(section.get("heading_weight", 1.0)),
        velocity_weight=float(section.get("velocity_weight", 0.3)),
        terminal_weight=float(section.get("terminal_weight", 5.0)),
        speed_limit=(float(sl[0]), float(sl[1]), math.radians(float(sl[2]))),
        terminal_tolerance=(float(tt[0]), math.radians(float(tt[1])), float(tt[2])),
        slack_weight=float(section.get("slack_weight", 100.0)),
        length=plant.length,
        beam=plant.beam,
        hull=_unique_rows(plant.outline()),
        quay=quay,
        delay=float(section.get("delay", max(delays))),
        stop_propeller=float(section.get("stop_propeller", lo[names.index("n")] / 4
                                         if "n" in names else 0.0)),
        stop_speed=float(section.get("stop_speed", 0.02)),
        ipopt_options=dict(section.get("ipopt_options", {})),
        hessian=str(section.get("hessian", "exact")),
        reach=None if section.get("reach") is None else float(section["reach"]),
        bias_gain=float(section.get("bias_gain", 0.0)),
        qp_options=dict(section.get("qp_options", {})),
        margin_weight=float(section.get("margin_weight", 10.0)),
    )
    ctl = BerthingNMPC(model, pose, cfg)
    x0, u0 = plant.straight_run(float(data["ship"].get("speed", plant.service_speed)))
    ctl.set_last_command(dict(zip(names, np.asarray(u0, dtype=float).tolist(), strict=True)))
    return ctl


def embedded_from_plant(plant: Any, w: ArrayLike | None = None) -> EmbeddedModel:
    """The full plant as an embedded model with the disturbances fixed at ``w``.

    The same as :meth:`EmbeddedModel.from_plant` (kept as this module's name for it).

    Parameters
    ----------
    plant : Plant
    w : array_like or None
        Disturbance vector (plant units), zeros if None.
    """
    return EmbeddedModel.from_plant(plant, w)


def _unique_rows(a: Array) -> Array:
    out: list[Array] = []
    for row in np.asarray(a, dtype=float):
        if not any(np.allclose(row, o) for o in out):
            out.append(row)
    return np.array(out)


# ------------------------------------------------------------------ reduced model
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
    gradient at zero rpm. ``info`` records the fit error.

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
    need_x = ("x", "y", "psi", "u", "v", "r")
    need_u = ("delta", "n", "n_bt", "n_st")
    for n_ in need_x:
        plant.state_index(n_)
    for n_ in need_u:
        plant.input_index(n_)
    wv = np.zeros(plant.nw) if w is None else np.asarray(w, dtype=float)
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
