"""Full condensing of the real-time iteration's QP (``[controller] condensing = "full"``).

The QP of a Gauss-Newton SQP step of :class:`controllers.nmpc.solvers.RTISolver` is
stage-structured (the HPIPM layout of :class:`controllers.nmpc.ocp.BerthingOCP`:
per stage k its "states" ``s_k`` then its "controls" ``w_k``). Its equality rows are
the initial-value rows (``s_0`` fixed) and the shooting gaps, which give every
state step as an affine function of the earlier control steps::

    ds_0 = e_0,    ds_{k+1} = A_k ds_k + B_k dw_k + e_{k+1}

(``A_k``, ``B_k`` the gap rows' Jacobian blocks, ``e`` the gaps). Eliminating the
states (``ds = G dw + c``) leaves a dense QP in the controls only: 127 variables
instead of 294 and the 267 inequality rows instead of 434 rows in the berthing
problem. Its Hessian is ``R'R + G' diag(reg_s) G + diag(reg_w)`` with ``R = J_s G +
J_w`` the condensed residual Jacobian of the Gauss-Newton cost, so only the
controls that enter the dynamics or the residuals (the inputs and the terminal
carry slacks) form its dense block; the other slacks (linear cost, inequality rows
only) keep their diagonal. Bounds on states that a gap row copies from a control
(the terminal slacks carried to the last node) are merged into that control's
bounds, so the dense QP has no duplicated constraint. Every slack, bound and row
of the sparse QP is kept: the condensed QP is the same problem.

The data (residuals, the Jacobian blocks, constraint values) come from one CasADi
function called through :meth:`casadi.Function.buffer` into preallocated numpy
arrays; the elimination is a numpy recursion over the stages. The dense QP is
solved by a CasADi conic solver (``condensed_qp_solver``, default qpOASES, which the
CasADi interface hot-starts from the previous call's active set); a QP it fails on
is solved sparse by the scheme's ``qp_solver`` (HPIPM).

With ``compiled`` or ``move_blocking`` the data and the elimination are one CasADi
function instead, compiled with ``compiled``, whose outputs are the QP solver's
input buffers (the Hessian's dense block ``stack' stack`` by one BLAS product).
``move_blocking`` holds each input's step over blocks of stages: one QP variable per
input and block, the input-rate rows inside a block (which such a step cannot move)
left out. With ``rti_fused_check`` the step's recovery from the QP solution, the new
iterate and its check against the nonlinear constraints are one more such function
(:meth:`CondensedQP.check_step`) instead of numpy operations. ``docs/benchmarks.md`` has
the figures: the same steps as the sparse QP, and where the time of a step goes.
"""

from __future__ import annotations

import contextlib
import ctypes
import io
import math
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import casadi as ca
import numpy as np
import scipy.sparse as sps
from numpy.typing import NDArray

from controllers.nmpc.config import CONDENSED_QP_SOLVERS, NMPCConfig
from controllers.nmpc.ocp import BerthingOCP
from controllers.nmpc.solvers import RTISolver, SolveOutcome, bound_violation
from plants.core import FastFunction, compile_function
from plants.errors import InputError

__all__ = ["CondensedQP", "CondensedRTISolver", "CONDENSED_QP_SOLVERS"]

Array = NDArray[np.float64]


def rti_regularisation(ocp: BerthingOCP, cfg: NMPCConfig) -> Array:
    """The diagonal :class:`RTISolver` adds to the Gauss-Newton Hessian: 1e-6 on every
    entry, ``rti_slack_curvature`` on the slacks, ``rti_damping / scale_u**2`` on the
    inputs (scale: the larger bound magnitude of each input)."""
    damp = np.zeros(ocp.zlay.size)
    for k in range(cfg.horizon):
        s = ocp.zlay["u", k]
        scale = np.maximum(np.maximum(np.abs(ocp.lbz[s]), np.abs(ocp.ubz[s])), 1e-9)
        damp[s] = 1.0 / scale**2
    return 1e-6 + cfg.rti_slack_curvature * ocp.slack_mask + cfg.rti_damping * damp


@contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Discard what native code prints to standard output inside the block (qpOASES
    prints its licence banner when a solver is built; it would precede a command's
    JSON output)."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # no file descriptor (captured)
        fd = -1
    if fd < 0:
        with contextlib.redirect_stdout(io.StringIO()):
            yield
        return
    sys.stdout.flush()
    saved = os.dup(fd)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, fd)
    try:
        yield
    finally:
        ctypes.CDLL(None).fflush(None)
        os.dup2(saved, fd)
        os.close(saved)
        os.close(null)


def _csc(expr: Any) -> sps.csc_matrix:
    """An all-zero scipy CSC matrix with the sparsity of a CasADi expression (the
    same compressed-column storage, so CasADi's non-zeros fill ``.data`` as is)."""
    s = expr.sparsity()
    return sps.csc_matrix((np.zeros(s.nnz()), np.asarray(s.row(), dtype=np.int32),
                           np.asarray(s.colind(), dtype=np.int32)), shape=s.shape)


def _stage_blocks(cfg: NMPCConfig) -> Array:
    """Block index of each stage (:attr:`NMPCConfig.move_blocking`; one block per stage
    without it)."""
    blocks = cfg.move_blocking if cfg.move_blocking is not None else [1] * cfg.horizon
    return np.repeat(np.arange(len(blocks)), blocks)


class CondensedQP:
    """The Gauss-Newton QP of :class:`BerthingOCP` at ``(z, p)``, condensed.

    Parameters
    ----------
    ocp : BerthingOCP
        The problem (stage layout ``stage_nx``, ``stage_nu``).
    reg : ndarray
        Diagonal added to the Gauss-Newton Hessian (per entry of ``z``).
    cfg : NMPCConfig
        ``condensed_qp_solver``, ``condensed_qp_options``, ``move_blocking``. Without
        ``compiled`` and blocking, the QP data come from one SX function and the
        elimination is the numpy recursion of :meth:`build`; with either, the data and
        the elimination are one function (:meth:`_fused_function`; generated C with
        ``compiled``, built from :attr:`BerthingOCP.structured`).

    Raises
    ------
    InputError
        When the problem does not have the stage structure the elimination needs
        (each state defined by one equality row, with -1 on it).
    """

    def __init__(self, ocp: BerthingOCP, reg: Array, cfg: NMPCConfig) -> None:
        self.ocp = ocp
        z, P = ocp.z, ocp.p
        nz = z.numel()
        n_st, n_ct = ocp.stage_nx, ocp.stage_nu
        N = len(n_st) - 1
        st: list[Array] = []
        ct: list[Array] = []
        off = 0
        for k in range(N + 1):
            st.append(np.arange(off, off + n_st[k]))
            off += n_st[k]
            ct.append(np.arange(off, off + n_ct[k]))
            off += n_ct[k]
        if off != nz:
            raise InputError(f"condensing: stage sizes add up to {off}; the problem has {nz} "
                             "variables")
        S = np.concatenate(st)
        spos = np.full(nz, -1)
        spos[S] = np.arange(S.size)
        stage_of = np.empty(nz, dtype=int)
        for k in range(N + 1):
            stage_of[st[k]] = stage_of[ct[k]] = k
        eq = ocp.lbg == ocp.ubg
        Jg = ca.jacobian(ocp.g, z)
        pat = sps.csc_matrix((np.ones(Jg.nnz()), np.asarray(Jg.sparsity().row()),
                              np.asarray(Jg.sparsity().colind())), shape=Jg.shape).tocsr()
        Jg_fun = ca.Function("jg", [z, P], [Jg])
        zr = np.random.default_rng(0).standard_normal(nz)
        Jnum = sps.csr_matrix(Jg_fun(zr, np.zeros(P.numel())).full())
        # the equality rows: those touching only stage 0 fix the initial states; those
        # reaching stage k + 1 are the gaps of stage k, each defining one state of k + 1
        defines: dict[int, int] = {}
        init_rows: list[int] = []
        for r in np.flatnonzero(eq):
            cols = pat.indices[pat.indptr[r]:pat.indptr[r + 1]]
            top = int(stage_of[cols].max())
            row = Jnum.getrow(r).toarray().ravel()
            own = [j for j in cols if spos[j] >= 0 and stage_of[j] == top]
            if top == 0:
                if len(cols) != 1 or row[cols[0]] != 1.0:
                    raise InputError("condensing: an initial-value row is not x - x0")
                init_rows.append(int(r))
                defines[int(cols[0])] = -1
                continue
            if len(own) != 1 or row[own[0]] != -1.0 or any(
                    stage_of[j] < top - 1 or (stage_of[j] == top and j != own[0])
                    for j in cols):
                raise InputError(f"condensing: equality row {r} is no shooting gap of stage "
                                 f"{top - 1} (one -1 on a state of stage {top})")
            if int(own[0]) in defines:
                raise InputError(f"condensing: state {own[0]} is defined twice")
            defines[int(own[0])] = int(r)
        if sorted(defines) != S.tolist():
            raise InputError("condensing: the equality rows do not define every state once")
        self.init_pos = spos[[int(pat.indices[pat.indptr[r]]) for r in init_rows]]
        self.init_rows = np.asarray(init_rows)
        # the controls that enter the dynamics or the residuals come first (the dense
        # block of the condensed Hessian), the others (slacks of inequality rows) after
        Jr = ca.jacobian(ocp.residuals, z)
        used = np.zeros(nz, dtype=bool)
        rs = Jr.sparsity()
        used[np.repeat(np.arange(nz), np.diff(rs.colind()))] = True
        for j in S:
            r = defines[int(j)]
            if r >= 0:
                used[pat.indices[pat.indptr[r]:pat.indptr[r + 1]]] = True
        W = np.concatenate(ct)
        Wd, Ws = W[used[W]], W[~used[W]]
        self.W = np.concatenate([Wd, Ws])
        self.nd, self.nw = Wd.size, self.W.size
        self.S = S
        wpos = np.full(nz, -1)
        wpos[self.W] = np.arange(self.nw)
        # per stage: the gap rows in the order of the states they define, and the
        # Jacobian block over (states of k, dynamic controls of k)
        blocks: list[Any] = []
        self._stages: list[tuple[slice, slice, Array]] = []
        for k in range(N):
            rows = [defines[int(j)] for j in st[k + 1]]
            cd = np.array([j for j in ct[k] if used[j]], dtype=int)
            cols = np.concatenate([st[k], cd]).tolist()
            blocks.append(ca.densify(ca.jacobian(ocp.g[rows], z[cols])))
            s0, s1 = int(spos[st[k][0]]), int(spos[st[k + 1][0]])
            self._stages.append((slice(s0, s0 + st[k].size), slice(s1, s1 + st[k + 1].size),
                                 wpos[cd]))
        self._gap_rows = np.array([defines[int(j)] for j in S if defines[int(j)] >= 0])
        self._gap_pos = np.array([spos[j] for j in S if defines[int(j)] >= 0])
        ineq = np.flatnonzero(~eq)
        self.ineq = ineq
        g_in = ocp.g[ineq.tolist()]
        Sl, Wl = S.tolist(), self.W.tolist()
        outs = [ocp.residuals, ca.jacobian(ocp.residuals, z[Sl]),
                ca.jacobian(ocp.residuals, z[Wl[:self.nd]]), ocp.g,
                ca.jacobian(g_in, z[Sl]), ca.jacobian(g_in, z[Wl])] + blocks
        # CasADi's virtual machine also with ``compiled``: written on the expanded SX
        # problem, the function's generated C took gcc more than 6 min (stopped)
        fun = ca.Function("rti_condensing_data", [z, P], outs)
        self._fun = fun
        self._buf, self._eval = fun.buffer()
        self._z = np.zeros(nz)
        self._p = np.zeros(P.numel())
        self._buf.set_arg(0, memoryview(self._z))
        self._buf.set_arg(1, memoryview(self._p))
        self.res = np.zeros(ocp.residuals.numel())
        self.Jrs, self.Jrw = _csc(outs[1]), _csc(outs[2])
        self.gv = np.zeros(ocp.g.numel())
        self.Ais, self.Aiw = _csc(outs[4]), _csc(outs[5])
        # dense outputs arrive column-major: a C array of the transposed shape
        self.blocks = [np.zeros(b.shape[::-1]) for b in blocks]
        for i, arr in enumerate([self.res, self.Jrs.data, self.Jrw.data, self.gv,
                                 self.Ais.data, self.Aiw.data, *self.blocks]):
            self._buf.set_res(i, memoryview(arr))
        self.reg_s = np.asarray(reg, dtype=float)[S]
        self.reg_w = np.asarray(reg, dtype=float)[self.W]
        lin = np.asarray(ocp.cost_linear, dtype=float).ravel()
        self.lin_s, self.lin_w = lin[S], lin[self.W]
        self.sqrt_reg_s = np.sqrt(self.reg_s)
        # bounds of states: merged into a control's bounds when the gap row copies
        # that control (ds = dw + gap), else kept as rows of the dense QP
        lbs, ubs = ocp.lbz[S], ocp.ubz[S]
        bounded = np.flatnonzero(np.isfinite(lbs) | np.isfinite(ubs))
        merge_s, merge_w, rows_s = [], [], []
        zr2 = np.random.default_rng(1).standard_normal(nz)
        Jnum2 = sps.csr_matrix(Jg_fun(zr2, np.zeros(P.numel())).full())
        for i in bounded:
            r = defines[int(S[i])]
            cols = pat.indices[pat.indptr[r]:pat.indptr[r + 1]] if r >= 0 else []
            others = [j for j in cols if j != S[i]]
            if (r >= 0 and len(others) == 1 and wpos[others[0]] >= 0
                    and Jnum[r, others[0]] == 1.0 and Jnum2[r, others[0]] == 1.0):
                merge_s.append(int(i))
                merge_w.append(int(wpos[others[0]]))
            else:
                rows_s.append(int(i))
        self._merge_s, self._merge_w = np.array(merge_s, dtype=int), np.array(merge_w, dtype=int)
        self._rows_s = np.array(rows_s, dtype=int)
        self.lbs, self.ubs = lbs, ubs
        self.lbw, self.ubw = ocp.lbz[self.W], ocp.ubz[self.W]
        self.lbi, self.ubi = ocp.lbg[ineq], ocp.ubg[ineq]
        self.na = ineq.size + self._rows_s.size
        # work arrays; the QP solver reads H and A in place (column-major A: the
        # C array of its transpose)
        self.G = np.zeros((S.size, self.nd))
        self.c = np.zeros(S.size)
        self.H = np.zeros((self.nw, self.nw))
        self._diag_d = (np.arange(self.nd), np.arange(self.nd))
        self.H[np.arange(self.nd, self.nw), np.arange(self.nd, self.nw)] = self.reg_w[self.nd:]
        self._AT = np.zeros((self.nw, self.na))
        self.A = self._AT.T
        nr = self.res.size
        self._stack = np.zeros((nr + S.size, self.nd))
        self._R = self._stack[:nr]
        # where the non-zeros of J_w (residuals) and of the inequality rows' control
        # Jacobian land in the dense R and A (flat indices; the patterns are fixed)
        jr_row, jr_col = self._nz_positions(self.Jrw)
        self._jrw_at = np.ravel_multi_index((jr_row, jr_col), self._R.shape)
        ai_row, ai_col = self._nz_positions(self.Aiw)
        flat = np.ravel_multi_index((ai_col, ai_row), self._AT.shape)
        dyn = ai_col < self.nd
        self._aiw_dyn, self._aiw_sta = flat[dyn], flat[~dyn]
        self._aiw_dyn_nz, self._aiw_sta_nz = np.flatnonzero(dyn), np.flatnonzero(~dyn)
        self._rows_s_set = self._rows_s.size > 0
        # per stage: views of the Jacobian blocks and of G and c (filled in place)
        self._views = []
        col = 0
        for (cur, nxt, wd), blk in zip(self._stages, self.blocks, strict=True):
            M = blk.T
            ns = cur.stop - cur.start
            e = col  # controls of earlier stages: G's non-zero columns at this stage
            w0, w1 = (int(wd[0]), int(wd[-1]) + 1) if wd.size else (col, col)
            if wd.size and not np.array_equal(wd, np.arange(w0, w1)):
                raise InputError("condensing: the controls of a stage are not contiguous")
            self._views.append((M[:, :ns], M[:, ns:], self.G[cur, :e], self.G[nxt, :e],
                                self.G[nxt, w0:w1], self.c[cur], self.c[nxt]))
            col = max(col, w1)
        self._ni = ineq.size
        self._Ais_csr = self.Ais.tocsr()
        self._ais_perm = self._csr_permutation(self.Ais)
        self._Jrs_csr = self.Jrs.tocsr()
        self._jrs_perm = self._csr_permutation(self.Jrs)
        # move blocking of the input step and the fused (one-function) construction
        self.Tb = self._blocking_matrix(ocp, cfg, wpos)
        self.nd_b = self.Tb.shape[1]
        self.Ts, self._ws_ref = self._slack_blocking_matrix(ocp, cfg, stage_of)
        self._slack_blocked = cfg.slack_blocking != "none"
        self.nw_b = self.nd_b + self.Ts.shape[1]
        self.fused = bool(cfg.compiled) or cfg.move_blocking is not None
        if self.fused:
            self.nw, self.nd, self._nw_full, self._nd_full = (self.nw_b, self.nd_b,
                                                              self.nw, self.nd)
            self._fused_fun = self._fused_function(ocp, cfg)  # sets na (rows kept)
        self._ret_is_status = cfg.condensed_qp_solver == "qpoases"
        with _quiet_stdout():
            self._qp = self._conic(cfg)
            self._qbuf, self._qeval = self._qp.buffer()
        self._q_in = {n: np.zeros(self._qp.nnz_in(n)) for n in
                      ("g", "lba", "uba", "lbx", "ubx", "x0", "lam_x0", "lam_a0")}
        if self.fused:
            self._q_in["h"] = np.zeros(self.nw * self.nw)
            self._q_in["a"] = np.zeros(self.na * self.nw)
            self.H = self._q_in["h"].reshape(self.nw, self.nw)
            self.A = self._q_in["a"].reshape(self.nw, self.na).T
            self.G = np.zeros((self.nd, S.size)).T
            self.c = np.zeros(S.size)
            # H = [stack' stack + diag(Tb' reg_wd Tb), 0; 0, diag(reg_ws)]
            self._stack_T = np.zeros((self.nd, self.res.size + S.size))
            self._hdd = np.zeros((self.nd, self.nd))
            self._hdd_diag = self.Tb.T @ self.reg_w[:self._nd_full]
            self.H[np.arange(self.nd, self.nw), np.arange(self.nd, self.nw)] = \
                self.Ts.T @ self.reg_w[self._nd_full:]
            self._fbuf, self._feval = self._fused_fun.buffer()
            self._fbuf.set_arg(0, memoryview(self._z))
            self._fbuf.set_arg(1, memoryview(self._p))
            for i, arr in enumerate([self._stack_T.reshape(-1), self._q_in["g"], self._q_in["a"],
                                     self._q_in["lba"], self._q_in["uba"], self._q_in["lbx"],
                                     self._q_in["ubx"], self.G.T.reshape(-1), self.c]):
                self._fbuf.set_res(i, memoryview(arr))
        else:
            self._q_in["h"] = self.H.reshape(-1)  # symmetric: row- and column-major alike
            self._q_in["a"] = self._AT.reshape(-1)
        self._q_out = {n: np.zeros(self._qp.nnz_out(n)) for n in ("x", "lam_a", "lam_x")}
        for n, arr in self._q_in.items():
            self._qbuf.set_arg(self._qp.index_in(n), memoryview(arr))
        for n, arr in self._q_out.items():
            self._qbuf.set_res(self._qp.index_out(n), memoryview(arr))
        if self.fused and cfg.rti_fused_check:
            self._setup_check(ocp, cfg)

    def _blocking_matrix(self, ocp: BerthingOCP, cfg: NMPCConfig, wpos: Array) -> Array:
        """``Tb`` (dynamic controls x reduced controls, 0/1): the input step of every
        stage of a block of :attr:`NMPCConfig.move_blocking` is one reduced variable;
        the other dynamic controls (terminal carry slacks) keep their own. The identity
        without blocking. Columns in the order of first appearance."""
        nd = self.nd
        owner = [-1] * nd  # (block, input) id per dynamic control, or -1
        stage_block = _stage_blocks(cfg)
        nu = ocp.zlay.length(("u", 0))
        for k in range(cfg.horizon):
            pos = wpos[np.arange(ocp.zlay["u", k].start, ocp.zlay["u", k].stop)]
            for i, j in enumerate(pos):
                if 0 <= j < nd:
                    owner[int(j)] = int(stage_block[k]) * nu + i
        cols: dict[Any, int] = {}
        T = np.zeros((nd, nd))
        for j in range(nd):
            key = ("u", owner[j]) if owner[j] >= 0 else ("own", j)
            col = cols.setdefault(key, len(cols))
            T[j, col] = 1.0
        return T[:, :len(cols)]

    def _slack_blocking_matrix(self, ocp: BerthingOCP, cfg: NMPCConfig,
                               stage_of: Array) -> tuple[Array, Array]:
        """``Ts`` (other controls x reduced slacks, 0/1) and, per other control, the
        one whose value its group takes (``slack_blocking``: the i-th blocked slack of
        every stage of a block of :attr:`NMPCConfig.move_blocking` is one reduced
        variable, the value of the block's first stage's; ``"speed"`` blocks the
        speed slacks, ``"all"`` also the keep-out margin slacks; else the identity)."""
        mode = cfg.slack_blocking
        blockable = np.zeros(ocp.zlay.size, dtype=bool)
        for k in range(cfg.horizon):
            names = [("s_speed", k)] + ([("s_margin", k)] if mode == "all" else [])
            for name in names:
                blockable[ocp.zlay[name]] = mode != "none"
        ws = self.W[self.nd:]
        stage_block = _stage_blocks(cfg)
        seen: dict[int, int] = {}
        cols: dict[Any, int] = {}
        first: dict[int, int] = {}
        T = np.zeros((ws.size, ws.size))
        ref = np.arange(ws.size)
        for j, zj in enumerate(ws):
            k = int(stage_of[zj])
            i = seen.get(k, 0)
            seen[k] = i + 1
            key: Any = (int(stage_block[k]), i) if blockable[zj] and k < cfg.horizon \
                else ("own", j)
            col = cols.setdefault(key, len(cols))
            first.setdefault(col, j)
            T[j, col] = 1.0
            ref[j] = first[col]
        return T[:, :len(cols)], ref

    def _fused_function(self, ocp: BerthingOCP, cfg: NMPCConfig) -> ca.Function:
        """One function ``(z, p) -> (stack, g, A, lba, uba, lbx, ubx, G, c)`` of the
        condensed (and move-blocked) QP: the elimination of :meth:`build` written
        symbolically on the problem with one model call per stage
        (:attr:`BerthingOCP.structured`) and compiled with
        :func:`plants.core.compile_function` (``compiled``; else the SX problem in
        CasADi's virtual machine: the SX data, the elimination in MX). Dense outputs,
        column-major, as the QP solver reads them; the Hessian's dense block as the
        factor ``stack`` of ``stack' stack``."""
        st = ocp.structured if cfg.compiled else None
        if st is not None:
            z, P, res_e, g_e = st.z, st.p, st.residuals, st.g
            Jr = ca.jacobian(res_e, z)
            Jg = ca.jacobian(g_e, z)
        else:
            # the data as one SX function, the elimination on its outputs in MX (an
            # elimination written in SX would expand every product into scalars)
            data = ca.Function("rti_fused_data", [ocp.z, ocp.p], [
                ocp.residuals, ocp.g, ca.jacobian(ocp.residuals, ocp.z),
                ca.jacobian(ocp.g, ocp.z)])
            z, P = ca.MX.sym("z", ocp.z.numel()), ca.MX.sym("p", ocp.p.numel())
            res_e, g_e, Jr, Jg = data(z, P)
        Tb = ca.DM(self.Tb)
        nd_f, nd, nw_f = self._nd_full, self.nd, self._nw_full
        S, W = self.S.tolist(), self.W.tolist()
        Wd, Ws = W[:nd_f], W[nd_f:]
        lbg = self.ocp.lbg
        init_of = {int(self.S[int(pos)]): int(r)
                   for pos, r in zip(self.init_pos, self.init_rows, strict=True)}
        # node 0: the initial-value rows, in the order of the states of node 0
        cur0 = self._stages[0][0]
        rows0 = [init_of[int(self.S[i])] for i in range(cur0.start, cur0.stop)]
        c_k = ca.DM(lbg[rows0]) - g_e[rows0]
        G_k = ca.MX(len(rows0), nd)
        Gs, cs = [G_k], [c_k]
        gap_of_pos = dict(zip(self._gap_pos.tolist(), self._gap_rows.tolist(), strict=True))
        for cur, nxt, wd in self._stages:
            rows = [gap_of_pos[i] for i in range(nxt.start, nxt.stop)]
            cur_cols = [S[i] for i in range(cur.start, cur.stop)]
            A_k = Jg[rows, cur_cols]
            if wd.size:
                B_k = ca.mtimes(Jg[rows, [W[int(j)] for j in wd]], Tb[wd.tolist(), :])
                G_k = ca.mtimes(A_k, G_k) + B_k
            else:
                G_k = ca.mtimes(A_k, G_k)
            c_k = ca.mtimes(A_k, c_k) + g_e[rows] - ca.DM(lbg[rows])
            Gs.append(G_k)
            cs.append(c_k)
        G = ca.vertcat(*Gs)
        c = ca.vertcat(*cs)
        Jrs = Jr[:, S]
        R = ca.mtimes(Jrs, G) + ca.mtimes(Jr[:, Wd], Tb)
        r0 = res_e + ca.mtimes(Jrs, c)
        reg_s = ca.DM(self.reg_s)
        # the Hessian's dense block is stack' stack (+ a diagonal): the product is left
        # to BLAS (:meth:`build`), which is faster at it than the generated loops
        stack = ca.vertcat(R, ca.mtimes(ca.diag(ca.DM(self.sqrt_reg_s)), G))
        grad_d = (ca.mtimes(Tb.T, ca.DM(self.lin_w[:nd_f])) + ca.mtimes(R.T, r0)
                  + ca.mtimes(G.T, reg_s * c + ca.DM(self.lin_s)))
        ineq = self.ineq.tolist()
        Ais = Jg[ineq, S]
        gi = g_e[ineq] + ca.mtimes(Ais, c)
        if self._slack_blocked:
            # the slacks' step: the group's value less the own (dws = Ts s + d)
            Ts, zws = ca.DM(self.Ts), z[Ws]
            d_ws = zws[self._ws_ref.tolist()] - zws
            Aws = Jg[ineq, Ws]
            grad = ca.vertcat(grad_d, ca.mtimes(Ts.T, ca.DM(self.lin_w[nd_f:])
                                                + ca.DM(self.reg_w[nd_f:]) * d_ws))
            A_top = ca.horzcat(ca.mtimes(Ais, G) + ca.mtimes(Jg[ineq, Wd], Tb),
                               ca.mtimes(Aws, Ts))
            gi = gi + ca.mtimes(Aws, d_ws)
        else:
            grad = ca.vertcat(grad_d, ca.DM(self.lin_w[nd_f:]))
            A_top = ca.horzcat(ca.mtimes(Ais, G) + ca.mtimes(Jg[ineq, Wd], Tb), Jg[ineq, Ws])
        lba, uba = ca.DM(self.lbi) - gi, ca.DM(self.ubi) - gi
        zs = z[S] + c
        A_all = A_top
        if self._rows_s_set:
            rs = self._rows_s.tolist()
            A_all = ca.vertcat(A_top, ca.horzcat(G[rs, :], ca.DM(len(rs), self.Ts.shape[1])))
            lba = ca.vertcat(lba, ca.DM(self.lbs[rs]) - zs[rs])
            uba = ca.vertcat(uba, ca.DM(self.ubs[rs]) - zs[rs])
        # rows that are zero in the controls at two random points are left out: the
        # input rate rows inside a block (u_k - u_{k-1} with one step for both), which
        # a blocked step cannot move and the shifted plan satisfies
        a_fun = ca.Function("a_rows", [z, P], [A_all])
        rng = np.random.default_rng(2)
        nz_rows = np.zeros(A_all.shape[0], dtype=bool)
        for _ in range(2):
            a_num = np.asarray(a_fun(rng.standard_normal(z.numel()),
                                     rng.standard_normal(P.numel())))
            nz_rows |= np.any(a_num != 0.0, axis=1)
        keep = np.flatnonzero(nz_rows)
        self._kept_rows = keep
        self.na = int(keep.size)
        kl = keep.tolist()
        A_all, lba, uba = A_all[kl, :], lba[kl], uba[kl]
        zw = z[W]
        lbx = [ca.DM(self.lbw[i]) - zw[i] for i in range(nw_f)]
        ubx = [ca.DM(self.ubw[i]) - zw[i] for i in range(nw_f)]
        for i, j in zip(self._merge_s.tolist(), self._merge_w.tolist(), strict=True):
            lbx[j] = ca.fmax(lbx[j], ca.DM(self.lbs[i]) - zs[i])
            ubx[j] = ca.fmin(ubx[j], ca.DM(self.ubs[i]) - zs[i])
        # a blocked input: the intersection of its stages' bounds
        lbr: list[Any] = [None] * nd
        ubr: list[Any] = [None] * nd
        for j in range(nd_f):
            col = int(np.flatnonzero(self.Tb[j])[0])
            lbr[col] = lbx[j] if lbr[col] is None else ca.fmax(lbr[col], lbx[j])
            ubr[col] = ubx[j] if ubr[col] is None else ca.fmin(ubr[col], ubx[j])
        # (the stages' bounds can cross by rounding where the plan sits on a bound)
        ubr = [ub if ub is lb else ca.fmax(ub, lb) for lb, ub in zip(lbr, ubr, strict=True)]
        lbs_v, ubs_v = lbx[nd_f:], ubx[nd_f:]
        if self._slack_blocked:
            # a blocked slack: the intersection of its stages' bounds on the group value
            ns_b = self.Ts.shape[1]
            lbg_: list[Any] = [None] * ns_b
            ubg_: list[Any] = [None] * ns_b
            merged = set(self._merge_w.tolist())
            for j in range(nw_f - nd_f):
                if nd_f + j in merged:
                    raise InputError("condensing: slack_blocking of a merged state bound")
                col = int(np.flatnonzero(self.Ts[j])[0])
                lo = ca.DM(self.lbw[nd_f + j]) - zw[nd_f + self._ws_ref[j]]
                hi = ca.DM(self.ubw[nd_f + j]) - zw[nd_f + self._ws_ref[j]]
                lbg_[col] = lo if lbg_[col] is None else ca.fmax(lbg_[col], lo)
                ubg_[col] = hi if ubg_[col] is None else ca.fmin(ubg_[col], hi)
            lbs_v, ubs_v = lbg_, ubg_
        lbx_v = ca.vertcat(*lbr, *lbs_v)
        ubx_v = ca.vertcat(*ubr, *ubs_v)
        fun = ca.Function("rti_condensed_qp_data", [z, P],
                          [ca.densify(stack), ca.densify(grad), ca.densify(A_all),
                           ca.densify(lba),
                           ca.densify(uba), ca.densify(lbx_v), ca.densify(ubx_v),
                           ca.densify(G), ca.densify(c)])
        if st is not None:
            return compile_function(fun, cfg.compile_optimisation)
        return fun

    @staticmethod
    def _nz_positions(m: sps.csc_matrix) -> tuple[Array, Array]:
        """Row and column of each entry of a CSC matrix's data, in data order."""
        return (np.asarray(m.indices), np.repeat(np.arange(m.shape[1]), np.diff(m.indptr)))

    @staticmethod
    def _csr_permutation(m: sps.csc_matrix) -> Array:
        """Positions in the CSC data of each CSR non-zero (the same pattern)."""
        probe = m.copy()
        probe.data = np.arange(m.nnz, dtype=float)
        return np.asarray(probe.tocsr().data, dtype=int)

    def _conic(self, cfg: NMPCConfig) -> ca.Function:
        """The dense QP solver: ``cfg.condensed_qp_solver`` with quiet defaults (qpOASES
        ``printLevel = "none"``: no "Premature homotopy termination" line on a QP it
        stops on; the printing changes no result), ``cfg.condensed_qp_options`` over them.
        qpOASES's message handler is one per process: a qpOASES solver built there with
        another ``printLevel`` makes this one's messages visible too."""
        opts: dict[str, Any] = {"error_on_fail": False}
        name = cfg.condensed_qp_solver
        if name == "qpoases":
            opts.update({"printLevel": "none", "sparse": False})
        elif name == "qrqp":
            opts.update({"print_iter": False, "print_header": False, "print_info": False})
        elif name == "osqp":
            opts.update({"osqp": {"verbose": False, "eps_abs": 1e-8, "eps_rel": 1e-8,
                                  "polish": True, "max_iter": 20000}})
        if cfg.condensed_qp_options:
            if isinstance(opts.get(name), dict):
                opts[name].update(cfg.condensed_qp_options)
            else:
                opts.update(cfg.condensed_qp_options)
        return ca.conic("rti_condensed_qp", name,
                        {"h": ca.Sparsity.dense(self.nw, self.nw),
                         "a": ca.Sparsity.dense(self.na, self.nw)}, opts)

    def build(self, z: Array, p: Array) -> None:
        """Evaluate the QP data at ``(z, p)`` and condense it into :attr:`H`, the
        gradient, :attr:`A` and the bounds (held in the QP solver's inputs)."""
        self._z[:] = z
        self._p[:] = p
        if self.fused:
            self._feval()
            X, hdd, nd = self._stack_T, self._hdd, self.nd
            np.matmul(X, X.T, out=hdd)
            hdd.reshape(-1)[::nd + 1] += self._hdd_diag
            self.H[:nd, :nd] = hdd
            return
        self._eval()
        G, c, gv, lbg = self.G, self.c, self.gv, self.ocp.lbg
        nd, ni = self.nd, self._ni
        c[self.init_pos] = lbg[self.init_rows] - gv[self.init_rows]
        # a gap row g + J dz = lbg: ds_{k+1} = A_k ds_k + B_k dw_k + (g - lbg)
        c[self._gap_pos] = gv[self._gap_rows] - lbg[self._gap_rows]
        for A, B, Gc, Gn, Gnw, cc, cn in self._views:
            np.matmul(A, Gc, out=Gn)
            Gnw[:] = B
            cn += A @ cc
        Jrs = self._Jrs_csr
        Jrs.data[:] = self.Jrs.data[self._jrs_perm]
        R = self._R
        R[:] = Jrs @ G
        R.reshape(-1)[self._jrw_at] += self.Jrw.data
        self._stack[R.shape[0]:] = self.sqrt_reg_s[:, None] * G
        H = self.H
        H[:nd, :nd] = self._stack.T @ self._stack
        H[self._diag_d] += self.reg_w[:nd]
        q = self._q_in
        r0 = self.res + Jrs @ c
        grad = q["g"]
        grad[:] = self.lin_w
        grad[:nd] += R.T @ r0 + G.T @ (self.reg_s * c + self.lin_s)
        Ais = self._Ais_csr
        Ais.data[:] = self.Ais.data[self._ais_perm]
        A_ = self.A
        A_[:ni, :nd] = Ais @ G
        AT = self._AT.reshape(-1)
        AT[self._aiw_dyn] += self.Aiw.data[self._aiw_dyn_nz]
        AT[self._aiw_sta] = self.Aiw.data[self._aiw_sta_nz]
        gi = gv[self.ineq] + Ais @ c
        q["lba"][:ni] = self.lbi - gi
        q["uba"][:ni] = self.ubi - gi
        zs = z[self.S] + c
        if self._rows_s_set:
            rs = self._rows_s
            A_[ni:, :nd] = G[rs]
            q["lba"][ni:] = self.lbs[rs] - zs[rs]
            q["uba"][ni:] = self.ubs[rs] - zs[rs]
        zw = z[self.W]
        lbx, ubx = q["lbx"], q["ubx"]
        np.subtract(self.lbw, zw, out=lbx)
        np.subtract(self.ubw, zw, out=ubx)
        if self._merge_s.size:
            ms, mw = self._merge_s, self._merge_w
            np.maximum.at(lbx, mw, self.lbs[ms] - zs[ms])
            np.minimum.at(ubx, mw, self.ubs[ms] - zs[ms])

    def solve(self, z: Array, p: Array, warm: bool, check: bool = True,
              recover: bool = True) -> tuple[Array | None, bool, float]:
        """The step ``dz`` of the QP at ``(z, p)``.

        Parameters
        ----------
        z, p : ndarray
            Linearisation point and parameters.
        warm : bool
            Start the QP solver from the previous call's multipliers (solvers that
            keep their own active set, such as qpOASES, hot-start regardless).
        check : bool
            Compute ``violation`` (else NaN: the scheme checks the nonlinear
            constraints itself).
        recover : bool
            Recover the full step (else ``dz`` is None: :meth:`check_step` recovers it
            from the QP solution left in the solver's output).

        Returns
        -------
        dz : ndarray or None
            The full step (states recovered from the controls).
        ok : bool
            The QP solver reported success.
        violation : float
            Largest violation of the condensed constraints and bounds by the step
            (NaN without ``check``).
        """
        self.build(z, p)
        q, o = self._q_in, self._q_out
        if warm:
            q["lam_x0"][:] = o["lam_x"]
            q["lam_a0"][:] = o["lam_a"]
            q["x0"][:] = o["x"]
        else:
            q["lam_x0"][:] = 0.0
            q["lam_a0"][:] = 0.0
            q["x0"][:] = 0.0
        self._qeval()
        if self._ret_is_status:
            ok = self._qbuf.ret() == 0  # qpOASES: nonzero unless solved (no stats dict)
        else:
            ok = bool(self._qbuf.stats().get("success", False))
        w = o["x"]
        viol = np.nan
        if check:
            a = self.A @ w
            viol = max(bound_violation(q["lba"], a, q["uba"]),
                       bound_violation(q["lbx"], w, q["ubx"]))
        if not recover:
            return None, ok, viol
        dz = np.empty(self._z.size)
        if self.fused:
            nd = self.nd
            ws = w[nd:]
            if self._slack_blocked:
                zws = self._z[self.W[self._nd_full:]]
                ws = self.Ts @ ws + (zws[self._ws_ref] - zws)
            dz[self.W] = np.concatenate([self.Tb @ w[:nd], ws])
        else:
            dz[self.W] = w
        dz[self.S] = self.G @ w[:self.nd] + self.c
        return dz, ok, viol

    def _check_function(self, ocp: BerthingOCP, cfg: NMPCConfig) -> ca.Function:
        """One function ``(z, p, w, G, c) -> (z + dz, violation, keep_out, probe)``
        (:attr:`NMPCConfig.rti_fused_check`): the full step ``dz`` recovered from the
        fused QP's solution ``w`` as :meth:`solve` recovers it (blocked inputs and
        slacks expanded, the states ``G w + c``), the new iterate, the largest violation
        of the nonlinear constraints there (:func:`bound_violation` over all rows of
        ``g``), the largest violation of the keep-out rows (``lbg - g`` there; -inf
        without any) and ``probe``, the sum of ``|z + dz|`` (finite exactly when the
        iterate is). Generated C with ``compiled`` (the constraints from
        :attr:`BerthingOCP.structured`), else CasADi's virtual machine."""
        st = ocp.structured if cfg.compiled else None
        nz, ns = ocp.z.numel(), self.S.size
        z, P = ca.MX.sym("z", nz), ca.MX.sym("p", ocp.p.numel())
        w, c = ca.MX.sym("w", self.nw), ca.MX.sym("c", ns)
        G = ca.MX.sym("G", ns, self.nd)
        nd, nd_f = self.nd, self._nd_full
        W = self.W
        wd = w[:nd]
        d_wd = ca.mtimes(ca.sparsify(ca.DM(self.Tb)), wd)
        if self._slack_blocked:
            zws = z[W[nd_f:].tolist()]
            d_ws = (ca.mtimes(ca.sparsify(ca.DM(self.Ts)), w[nd:])
                    + (zws[self._ws_ref.tolist()] - zws))
        else:
            d_ws = w[nd:]
        d_s = ca.mtimes(G, wd) + c
        order = np.concatenate([W, self.S])
        inv = np.empty(nz, dtype=int)
        inv[order] = np.arange(nz)
        z_new = z + ca.vertcat(d_wd, d_ws, d_s)[inv.tolist()]
        if st is not None:
            g_fun = ca.Function("rti_check_g", [st.z, st.p], [st.g])
        else:
            g_fun = ca.Function("rti_check_g", [ocp.z, ocp.p], [ocp.g])
        g = g_fun(z_new, P)
        lbg, ubg = ca.DM(ocp.lbg), ca.DM(ocp.ubg)
        viol = ca.fmax(ca.mmax(ca.fmax(lbg - g, g - ubg)), 0.0)
        rows = ocp.safety_rows.tolist()
        keep_out = ca.mmax(lbg[rows] - g[rows]) if rows else ca.MX(-np.inf)
        probe = ca.sum1(ca.fabs(z_new))
        fun = ca.Function("rti_fused_check", [z, P, w, G, c], [z_new, viol, keep_out, probe])
        if st is not None:
            return compile_function(fun, cfg.compile_optimisation)
        return fun

    def check_step(self) -> tuple[Array, float, float, bool]:
        """The new iterate of the last :meth:`solve` and its check (the function of
        :meth:`_check_function`, with :attr:`NMPCConfig.rti_fused_check`).

        Returns
        -------
        z : ndarray
            ``z + dz`` (a new array).
        violation : float
            Largest violation of the nonlinear constraints at ``z`` (m; gaps in state
            units).
        keep_out : float
            Largest violation of the keep-out rows at ``z``, m (-inf without any).
        finite : bool
            Whether ``z`` is finite.
        """
        self._ceval()
        r = self._check_out
        return r[0].copy(), float(r[1][0]), float(r[2][0]), math.isfinite(r[3][0])

    def _setup_check(self, ocp: BerthingOCP, cfg: NMPCConfig) -> None:
        """Build the fused check and bind its buffers to the QP's arrays."""
        fun = self._check_function(ocp, cfg)
        self._cbuf, self._ceval = fun.buffer()
        for i, arr in enumerate([self._z, self._p, self._q_out["x"], self.G.T.reshape(-1),
                                 self.c]):
            self._cbuf.set_arg(i, memoryview(arr))
        self._check_out = [np.zeros(fun.nnz_out(i)) for i in range(fun.n_out())]
        for i, arr in enumerate(self._check_out):
            self._cbuf.set_res(i, memoryview(arr))

    @property
    def stats(self) -> dict[str, Any]:
        """The QP solver's statistics of the last call."""
        return dict(self._qbuf.stats())


class CondensedRTISolver(RTISolver):
    """:class:`RTISolver` with each QP condensed and solved dense (module docstring).

    When the dense solver fails on a QP (an active-set solver can stop on a
    degenerate working set), the same QP is solved sparse by ``qp_solver``
    (HPIPM), :class:`RTISolver`'s own step; :attr:`sparse_fallbacks` counts those
    QPs and :attr:`dense_qps` all QPs given to the dense solver.
    """

    name = "rti-condensed"

    def __init__(self, ocp: BerthingOCP, cfg: NMPCConfig) -> None:
        super().__init__(ocp, cfg)
        self.cqp = CondensedQP(ocp, rti_regularisation(ocp, cfg), cfg)
        self.sparse_fallbacks = 0
        self.dense_qps = 0
        # the SQP step of RTISolver stays at hand for the fallback; this instance's
        # steps are the condensed ones
        self._sparse_sqp_step = self._sqp_step
        self._sqp_step = self._condensed_sqp_step
        # the constraint check of each step through the buffer interface (no DM
        # conversions); it returns a (reused) array as the ordinary call's values
        self._g_fast = FastFunction(self._g)
        self._g = self._g_fast
        # rti_fused_check: this instance's steps are the fused ones, RTISolver's own step
        # (numpy check) stays at hand for a QP the dense solver fails on
        self._numpy_step = self._step
        if cfg.rti_fused_check and self.cqp.fused:
            self._step = self._fused_step

    def reset(self) -> None:
        """Forget everything, counters included."""
        super().reset()
        self.sparse_fallbacks = 0
        self.dense_qps = 0

    def _fused_step(self, z0: Array, p: Array) -> SolveOutcome:
        """:meth:`RTISolver._step` with :attr:`NMPCConfig.rti_fused_check`: the new
        iterate and its check come from one function (:meth:`CondensedQP.check_step`)
        instead of numpy operations (the same quantities, rounded differently)."""
        self.violation = np.inf
        _, ok, _ = self.cqp.solve(z0, p, warm=True, check=False, recover=False)
        self.dense_qps += 1
        if ok:
            z, viol, keep_out, finite = self.cqp.check_step()
            if finite:
                self.violation = viol
                if keep_out > self.keep_out_tolerance:
                    return SolveOutcome(z, False, 1, "keep-out violated")
                return SolveOutcome(z, True, 1, "QP solved")
        # the dense QP failed: the sparse QP and the numpy check, as without the option
        self.sparse_fallbacks += 1
        self._sqp_step = self._sparse_sqp_step
        try:
            return self._numpy_step(z0, p)
        finally:
            self._sqp_step = self._condensed_sqp_step

    def _condensed_sqp_step(self, z: Array, p: Array) -> tuple[Array, bool, bool]:
        dz, ok, _ = self.cqp.solve(z, p, warm=True, check=False)
        self.dense_qps += 1
        if ok and np.isfinite(dz).all():
            return z + dz, True, False
        self.sparse_fallbacks += 1
        return self._sparse_sqp_step(z, p)
