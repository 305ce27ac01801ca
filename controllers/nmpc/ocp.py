"""The berthing optimal control problem: decision and parameter vectors by name.

:func:`build_ocp` writes the multiple-shooting NLP of :mod:`controllers.nmpc` once
(CasADi SX). Both vectors of the problem are :class:`NamedLayout` s, so no code
outside this module (and none inside) unpacks them by offset arithmetic:

parameters ``p``
    ``x0`` (initial state), ``u_prev`` (input in force), ``target`` (x m, y m,
    psi rad), ``tolerance`` (terminal set: position m, heading rad, speed m/s),
    ``velocity_weight`` (factor on the velocity residuals) and ``bias`` (the
    offset-free acceleration bias on u', v', r').
decision vector ``z`` (stage-wise, as structure-exploiting QP solvers such as
HPIPM need it)
    per node k: ``("x", k)`` the state and ``("up", k)`` the input in force before
    stage k; per stage k < N: ``("u", k)`` the input, ``("s_speed", k)`` the three
    speed-limit slacks of node k and ``("s_margin", k)`` its keep-out margin slack;
    the last stage also carries ``("carry", N - 1)``, the terminal-set and margin
    slacks of node N, which reach ``("s_terminal", N)`` and ``("s_margin", N)``
    through the dynamics equality.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from controllers.nmpc.config import NMPCConfig
from plants.embedded import EmbeddedModel
from plants.errors import InputError

__all__ = ["NamedLayout", "BerthingOCP", "StructuredNLP", "build_ocp", "NAV_STATES"]

Array = NDArray[np.float64]

#: states the berthing problem needs in its embedded model
NAV_STATES = ("x", "y", "psi", "u", "v", "r")


class NamedLayout:
    """Named blocks of a flat vector, in order.

    Parameters
    ----------
    blocks : iterable of (name, size)
        Block names (any hashable: a string, or a tuple such as ``("x", 3)``) and
        their lengths, in the order they occupy the vector.

    Examples
    --------
    >>> lay = NamedLayout([("x0", 2), ("bias", 3)])
    >>> lay.size, lay["bias"]
    (5, slice(2, 5, None))
    >>> lay.pack({"x0": [1.0, 2.0], "bias": [0.0, 0.0, 3.0]}).tolist()
    [1.0, 2.0, 0.0, 0.0, 3.0]
    """

    def __init__(self, blocks: Iterable[tuple[Hashable, int]]) -> None:
        self._slices: dict[Hashable, slice] = {}
        off = 0
        for name, n in blocks:
            if name in self._slices:
                raise InputError(f"layout block {name!r} is given twice")
            if not (isinstance(n, int) and n >= 0):
                raise InputError(f"layout block {name!r} has size {n!r}; expected an int >= 0")
            self._slices[name] = slice(off, off + n)
            off += n
        self.size = off

    def __getitem__(self, name: Hashable) -> slice:
        try:
            return self._slices[name]
        except KeyError:
            raise InputError(f"no block {name!r} in this layout") from None

    def __contains__(self, name: Hashable) -> bool:
        return name in self._slices

    @property
    def names(self) -> list[Hashable]:
        """Block names in order."""
        return list(self._slices)

    def length(self, name: Hashable) -> int:
        """Length of a block."""
        s = self[name]
        return s.stop - s.start

    def split(self, vector: Any) -> dict[Hashable, Any]:
        """The blocks of ``vector`` (numpy or CasADi) by name."""
        return {n: vector[s] for n, s in self._slices.items()}

    def pack(self, values: Mapping[Hashable, ArrayLike], fill: float = 0.0) -> Array:
        """A numeric vector from blocks by name (absent blocks ``fill``).

        Raises
        ------
        InputError
            A block of the wrong length, or a name not in the layout.
        """
        out = np.full(self.size, float(fill))
        for name, val in values.items():
            s = self[name]
            v = np.atleast_1d(np.asarray(val, dtype=float)).ravel()
            if v.size != s.stop - s.start:
                raise InputError(
                    f"layout block {name!r} has length {s.stop - s.start}; got {v.size} values")
            out[s] = v
        return out


@dataclass
class StructuredNLP:
    """Decision and parameter symbols, cost, residuals and constraints (CasADi MX)."""

    z: ca.MX
    p: ca.MX
    f: ca.MX
    residuals: ca.MX
    g: ca.MX


@dataclass
class BerthingOCP:
    """The built problem: CasADi expressions, bounds and layouts.

    Attributes
    ----------
    z, p : casadi.SX
        Decision and parameter vectors (:attr:`zlay`, :attr:`play`).
    zlay, play : NamedLayout
        Their named blocks (module docstring).
    f : casadi.SX
        Cost: 1/2 |residuals|^2 plus the exact penalty ``slack_weight`` on the slacks.
    residuals : casadi.SX
        Least-squares residual vector of the cost.
    cost_linear : casadi.DM
        Linear cost vector of the slacks.
    g : casadi.SX
        Constraint vector with bounds :attr:`lbg`, :attr:`ubg`.
    lbz, ubz : ndarray
        Bounds of ``z``.
    slack_mask : ndarray
        Weight of each entry of ``z`` in the linear slack penalty (0: no slack).
    safety_rows : ndarray of int
        Rows of ``g`` that are the quay keep-out (hard safety constraints).
    stage_nx, stage_nu, stage_ng : list of int
        Stage structure (node, stage-control and constraint counts) for HPIPM.
    F : casadi.Function
        The discrete model ``F(x, u) -> x_next`` over one interval ``dt``.
    step : casadi.Function
        One RK4 step of variable length ``step(x, u, h)`` (delay prediction).
    cost_function, g_function : casadi.Function
        ``cost(z, p)``, ``g(z, p)``.
    structured : StructuredNLP or None
        The same problem in CasADi MX with the model ``F`` as one function called
        per stage (built with :attr:`NMPCConfig.compiled`): its derivatives hold
        each derivative of the model once, so generated code stays small.
    """

    z: ca.SX
    p: ca.SX
    zlay: NamedLayout
    play: NamedLayout
    f: ca.SX
    residuals: ca.SX
    cost_linear: ca.DM
    g: ca.SX
    lbg: Array
    ubg: Array
    lbz: Array
    ubz: Array
    slack_mask: Array
    safety_rows: Array
    stage_nx: list[int]
    stage_nu: list[int]
    stage_ng: list[int]
    F: ca.Function
    step: ca.Function
    cost_function: ca.Function
    g_function: ca.Function
    structured: StructuredNLP | None = None
    stage_F: list[ca.Function] | None = None

    def stage_model(self, k: int) -> ca.Function:
        """The discrete model over shooting interval ``k`` (``F`` on the uniform grid)."""
        return self.F if self.stage_F is None else self.stage_F[k]

    def unpack(self, z: Array, horizon: int) -> tuple[Array, Array]:
        """Node states (N+1, nx) and stage inputs (N, nu) of a decision vector
        (``horizon``: the number N of shooting intervals, :attr:`NMPCConfig.stages`)."""
        X = np.stack([z[self.zlay["x", k]] for k in range(horizon + 1)])
        U = np.stack([z[self.zlay["u", k]] for k in range(horizon)])
        return X, U


#: slacks of the terminal set (6: x, y, psi, u, v, r * L) and the terminal margin (1)
_N_TERMINAL = 7


def build_ocp(model: EmbeddedModel, cfg: NMPCConfig, lower: Array, upper: Array,
              rate: Array, hull: Array, symbolic: Any = ca.SX) -> BerthingOCP:
    """Build the berthing NLP (module docstring of :mod:`controllers.nmpc`).

    Parameters
    ----------
    model : EmbeddedModel
        With states :data:`NAV_STATES` (and possibly more).
    cfg : NMPCConfig
        Validated settings.
    lower, upper : ndarray, shape (nu,)
        Input bounds in the model's input order.
    rate : ndarray, shape (nu,)
        Input rate limits per second (inf: none).
    hull : ndarray, shape (m, 2)
        Body-frame hull points of the keep-out constraint, m.

    symbolic : casadi.SX or casadi.MX
        Symbol type of ``z`` and ``p``: SX (default) expands the model into every
        stage; MX calls it once per stage (:attr:`BerthingOCP.structured`, built
        from this when ``cfg.compiled``).

    Returns
    -------
    BerthingOCP
    """
    ocp = _build(model, cfg, lower, upper, rate, hull, symbolic)
    if symbolic is ca.SX and cfg.compiled:
        mx = _build(model, cfg, lower, upper, rate, hull, ca.MX)
        ocp.structured = StructuredNLP(mx.z, mx.p, mx.f, mx.residuals, mx.g)
    return ocp


def _build(model: EmbeddedModel, cfg: NMPCConfig, lower: Array, upper: Array,
           rate: Array, hull: Array, symbolic: Any) -> BerthingOCP:
    nx, nu, N = model.nx, model.nu, cfg.stages
    nav = {n: model.index(n) for n in NAV_STATES}
    F = model.discretize(cfg.dt, cfg.substeps)
    # a non-uniform grid (cfg.intervals): interval k spans m_k = samples[k] intervals dt,
    # integrated with m_k * substeps RK4 steps (the uniform grid's step length)
    samples = cfg.interval_samples
    models = {1: F}
    for m in sorted(set(samples) - {1}):
        xs_, us_ = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
        xm_ = xs_
        for _ in range(m):
            xm_ = F(xm_, us_)
        models[m] = ca.Function(f"F{m}", [xs_, us_], [xm_])
    stage_F = None if cfg.intervals is None else [models[m] for m in samples]
    L = cfg.length
    ulim, vlim, rlim = cfg.speed_limit
    scale_u = np.maximum(np.maximum(np.abs(lower), np.abs(upper)), 1e-9)
    rate_dt = np.where(np.isfinite(rate), rate * cfg.dt, np.inf)
    rate_scale = np.where(np.isfinite(rate_dt), rate_dt, scale_u)
    wu = np.array([cfg.input_weight.get(n, 0.01) for n in model.input_names])
    wdu = np.array([cfg.rate_weight.get(n, 0.01) for n in model.input_names])

    play = NamedLayout([("x0", nx), ("u_prev", nu), ("target", 3), ("tolerance", 3),
                        ("velocity_weight", 1), ("bias", 3)])
    blocks: list[tuple[Hashable, int]] = []
    stage_nx: list[int] = []
    stage_nu: list[int] = []
    for k in range(N):
        blocks += [(("x", k), nx), (("up", k), nu)]
        stage_nx.append(nx + nu)
        blocks += [(("u", k), nu), (("s_speed", k), 3), (("s_margin", k), 1)]
        if k == N - 1:
            blocks.append((("carry", k), _N_TERMINAL))
        stage_nu.append(nu + 4 + (_N_TERMINAL if k == N - 1 else 0))
    blocks += [(("x", N), nx), (("up", N), nu), (("s_terminal", N), 6), (("s_margin", N), 1)]
    stage_nx.append(nx + nu + _N_TERMINAL)
    stage_nu.append(0)
    zlay = NamedLayout(blocks)

    P = symbolic.sym("p", play.size)
    par = play.split(P)
    tgt, tol, wvel = par["target"], par["tolerance"], par["velocity_weight"]
    bias_full: list[Any] = [0] * nx
    for j, n in enumerate(("u", "v", "r")):
        bias_full[nav[n]] = par["bias"][j]
    bias_step = cfg.dt * ca.vertcat(*bias_full)
    z = symbolic.sym("z", zlay.size)
    Z = zlay.split(z)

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
            sw * cfg.position_weight * (xk[nav["x"]] - tgt[0]) / L,
            sw * cfg.position_weight * (xk[nav["y"]] - tgt[1]) / L,
            sw * cfg.heading_weight * (xk[nav["psi"]] - tgt[2]),
            wvel * sw * cfg.velocity_weight * xk[nav["u"]] / ulim,
            wvel * sw * cfg.velocity_weight * xk[nav["v"]] / ulim,
            wvel * sw * cfg.velocity_weight * xk[nav["r"]] * L / ulim,
        ]

    def keep_out(stage: int, xk: Any, slack: Any) -> None:
        # clearance + slack >= margin with 0 <= slack <= margin: the margin is soft
        # (heavily penalised), contact (clearance < 0) is excluded hard
        if cfg.quay is None:
            return
        c, s = ca.cos(xk[nav["psi"]]), ca.sin(xk[nav["psi"]])
        for hx, hy in hull:
            px = xk[nav["x"]] + c * hx - s * hy
            py = xk[nav["y"]] + s * hx + c * hy
            add(stage, cfg.quay.clearance_symbolic(px, py) + slack, cfg.quay.margin,
                np.inf, safe=True)

    finite = np.flatnonzero(np.isfinite(rate_dt))
    for k in range(N):
        xk, upk, uk, sv = Z["x", k], Z["up", k], Z["u", k], Z["s_speed", k]
        # stage weight m (the stage cost over m intervals dt; 1 on the uniform grid)
        m = samples[k]
        # m intervals dt with the input held: m calls of the one-interval model, the bias
        # added after each (one call on the uniform grid; in MX the model's derivatives
        # are held once)
        xm = xk
        for _ in range(m):
            xm = F(xm, uk) + bias_step
        nxt = [xm, uk]
        nxt_vars = [Z["x", k + 1], Z["up", k + 1]]
        if k == N - 1:
            nxt.append(Z["carry", k])
            nxt_vars += [Z["s_terminal", N], Z["s_margin", N]]
        add(k, ca.vertcat(*nxt) - ca.vertcat(*nxt_vars), 0.0, 0.0, gap=True)
        if k == 0:
            add(k, ca.vertcat(xk - par["x0"], upk - par["u_prev"]), 0.0, 0.0)
        else:
            keep_out(k, xk, Z["s_margin", k])
            res.extend(state_residual(xk, float(m)))
        du = uk - upk
        if finite.size:
            add(k, ca.vertcat(*[du[i] for i in finite]), -m * rate_dt[finite],
                m * rate_dt[finite])
        for j, (name, lim) in enumerate((("u", ulim), ("v", vlim), ("r", rlim))):
            add(k, xk[nav[name]] - sv[j], -np.inf, lim)
            add(k, xk[nav[name]] + sv[j], -lim, np.inf)
        res.extend([math.sqrt(wu[i] * m) * uk[i] / scale_u[i] for i in range(nu)])
        res.extend([math.sqrt(wdu[i] / m) * du[i] / rate_scale[i] for i in range(nu)])
    xN, sT = Z["x", N], Z["s_terminal", N]
    keep_out(N, xN, Z["s_margin", N])
    res.extend(state_residual(xN, cfg.terminal_weight))
    tp, th, ts = tol[0], tol[1], tol[2]
    term = [
        (xN[nav["x"]] - tgt[0], tp), (xN[nav["y"]] - tgt[1], tp),
        (xN[nav["psi"]] - tgt[2], th),
        (xN[nav["u"]], ts), (xN[nav["v"]], ts), (xN[nav["r"]] * L, ts),
    ]
    for j, (e, tl) in enumerate(term):
        add(N, e - sT[j] - tl, -np.inf, 0.0)
        add(N, e + sT[j] + tl, 0.0, np.inf)

    # bounds and the exact-penalty weights of the slacks, block by block
    margin = cfg.quay.margin if cfg.quay is not None else 0.0
    lbz = np.full(zlay.size, -np.inf)
    ubz = np.full(zlay.size, np.inf)
    mask = np.zeros(zlay.size)

    def slack(name: Hashable, hi: ArrayLike, weight: ArrayLike) -> None:
        s = zlay[name]
        lbz[s] = 0.0
        ubz[s] = hi
        mask[s] = weight

    terminal_hi = np.array([np.inf] * 6 + [margin])
    terminal_w = np.array([1.0] * 6 + [cfg.margin_weight])
    for k in range(N):
        lbz[zlay["u", k]] = lower
        ubz[zlay["u", k]] = upper
        slack(("s_speed", k), np.inf, 1.0)
        slack(("s_margin", k), margin, cfg.margin_weight)
    slack(("carry", N - 1), terminal_hi, terminal_w)
    slack(("s_terminal", N), np.inf, 1.0)
    slack(("s_margin", N), margin, cfg.margin_weight)

    rvec = ca.vertcat(*res)
    cost_lin = ca.DM(cfg.slack_weight * mask)
    f = 0.5 * ca.dot(rvec, rvec) + ca.dot(cost_lin, z)
    gvec = ca.vertcat(*g)
    xs, us, hs = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("h")
    step = ca.Function("rk", [xs, us, hs], [model.step_expression(xs, us, hs)])
    return BerthingOCP(
        z=z, p=P, zlay=zlay, play=play, f=f, residuals=rvec, cost_linear=cost_lin, g=gvec,
        lbg=np.array(lbg), ubg=np.array(ubg), lbz=lbz, ubz=ubz, slack_mask=mask,
        safety_rows=np.flatnonzero(safety), stage_nx=stage_nx, stage_nu=stage_nu,
        stage_ng=ng, F=F, step=step, cost_function=ca.Function("cost", [z, P], [f]),
        g_function=ca.Function("g", [z, P], [gvec]), stage_F=stage_F,
    )
