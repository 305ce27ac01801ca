"""Solvers of the berthing problem, one interface: :meth:`NLPSolver.solve`.

:class:`IpoptSolver`
    IPOPT with exact Hessian (or the Gauss-Newton matrix of the least-squares cost)
    on the NLP, warm-started from the shifted previous primal solution and its
    multipliers; a cold start (no previous solution) gets IPOPT's default barrier
    start and more iterations.
:class:`RTISolver`
    The real-time iteration (Diehl et al. 2005): one Gauss-Newton SQP step per
    sample, the QP solved by a CasADi conic solver (HPIPM by default, given the
    stage structure), linearised at the shifted previous solution; a cold start is
    one full IPOPT solve. With ``rti_steps`` > 1, up to that many SQP steps per
    sample (an SQP method cut short rather than the real-time iteration proper).

:class:`FatropSolver`
    FATROP (Vanroye et al. 2023), the interior-point method that factorises the
    KKT system stage by stage (a Riccati recursion), on the same NLP with exact
    Hessian. CasADi's interface takes the primal warm start only (no initial
    multipliers), so a warm solve starts its multipliers afresh; iteration cap,
    feasible-iterate acceptance and failure handling as :class:`IpoptSolver`.

With :attr:`NMPCConfig.compiled` both evaluate their derivatives (IPOPT) or QP
data (RTI) as generated C, derived from :attr:`BerthingOCP.structured`.

Every solve returns a :class:`SolveOutcome`. A solve cut short (IPOPT at its
iteration or wall-time cap, an interior-point QP stopped early) is accepted only
when its iterate satisfies the constraints to 1e-4 (IPOPT and FATROP:
:attr:`NMPCConfig.inexact_tolerance`); each acceptance is counted
(:attr:`NLPSolver.inexact`), so a run reports how many of its plans were inexact.
With :attr:`NMPCConfig.rti_reject_early_stopped` an early-stopped QP is a failed step.
"""

from __future__ import annotations

import hashlib
import threading
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from controllers.nmpc.config import NMPCConfig
from controllers.nmpc.ocp import BerthingOCP
from plants.core import compile_function
from plants.errors import InputError
from plants.lru import BoundedCache

__all__ = ["SolveOutcome", "NLPSolver", "IpoptSolver", "RTISolver", "make_solver",
           "bound_violation", "FAILURE_REASONS", "failure_reason", "FatropSolver"]

Array = NDArray[np.float64]

#: categories of a failed solve (the keys of the run's failure counts)
FAILURE_REASONS = ("iteration_cap", "wall_time_cap", "deadline", "infeasible", "qp_failed",
                   "keep_out_violated", "evaluation_error", "other")


def failure_reason(status: str) -> str:
    """The category (:data:`FAILURE_REASONS`) of a failed solve's status text."""
    s = status.removeprefix("init ")
    if s.startswith("late"):
        return "deadline"
    if s.startswith("Maximum_Iterations_Exceeded"):
        return "iteration_cap"
    if s.startswith("Maximum_WallTime_Exceeded"):
        return "wall_time_cap"
    if "Infeasible" in s or s.startswith("Restoration_Failed"):
        return "infeasible"
    if s.startswith("QP failed"):
        return "qp_failed"
    if s.startswith("keep-out violated"):
        return "keep_out_violated"
    if s.startswith("error"):
        return "evaluation_error"
    return "other"


@dataclass
class SolveOutcome:
    """Result of one solve.

    Attributes
    ----------
    z : ndarray
        Decision vector (the solution, or the last iterate of a failed solve).
    ok : bool
        Whether ``z`` is a usable plan.
    iterations : int
        IPOPT iterations, or the number of SQP steps (1 for a real-time iteration).
    status : str
        Solver status text.
    inexact : bool
        Accepted although the solver stopped short (iteration or wall-time cap,
        early-stopped QP) because the iterate is feasible.
    """

    z: Array
    ok: bool
    iterations: int
    status: str
    inexact: bool = False


class NLPSolver:
    """Interface of a solver of :class:`controllers.nmpc.ocp.BerthingOCP`.

    Parameters
    ----------
    ocp : BerthingOCP
    cfg : NMPCConfig
    """

    name = "base"
    #: set by the controller: the target is the approach point, not the berth
    approach = False

    def __init__(self, ocp: BerthingOCP, cfg: NMPCConfig) -> None:
        self.ocp = ocp
        self.cfg = cfg
        self.inexact = 0

    def solve(self, z0: Array, p: Array, cold: bool) -> SolveOutcome:
        """Solve from the guess ``z0`` with parameters ``p``.

        Parameters
        ----------
        z0 : ndarray
            Initial guess (the shifted previous solution, or a roll-out when cold).
        p : ndarray
            Parameter vector (:attr:`BerthingOCP.play`).
        cold : bool
            No previous solution exists (first sample, or after a reset).
        """
        raise NotImplementedError

    def forget(self) -> None:
        """Drop the warm-start information (multipliers) but keep the counters."""

    def reset(self) -> None:
        """Forget everything, counters included."""
        self.forget()
        self.inexact = 0

    def warm_start_after_failure(self, outcome: SolveOutcome, z0: Array, consecutive: int,
                                 late: bool) -> Array | None | bool:
        """Warm start of the next sample after a failed solve.

        Returns
        -------
        ndarray, None or True
            A vector to start from next time, ``None`` for a cold start, ``True``
            to keep the previous warm start unchanged.
        """
        raise NotImplementedError


#: IPOPT solvers kept per thread (:func:`_shared_nlpsol`)
_SOLVERS = threading.local()


def _shared_nlpsol(name: str, nlp: dict[str, Any], opts: dict[str, Any]) -> ca.Function:
    """``ca.nlpsol(name, "ipopt", nlp, opts)``, shared with earlier identical problems.

    Every run of a scenario builds the same problem; a campaign or a test session makes
    many runs in one process. The key is the content: the serialised CasADi function
    of ``x, p -> f, g`` (the whole expression graph) with the name and the options,
    so an equal key builds an equal solver (``nlpsol`` is a deterministic function of
    them, and each solve is one of its arguments: a warm start is passed in, the
    statistics are read after each call). Kept per thread (a solver's statistics are
    those of its last call) and at most four per thread; options with a CasADi
    function (the compiled or Gauss-Newton derivatives) are not shared.
    """
    if not all(isinstance(v, str | int | float | bool) for v in opts.values()):
        return ca.nlpsol(name, "ipopt", nlp, opts)
    graph = ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]]).serialize()
    key = hashlib.sha256((name + repr(sorted(opts.items())) + graph).encode()).hexdigest()
    kept = getattr(_SOLVERS, "cache", None)
    if kept is None:
        kept = _SOLVERS.cache = BoundedCache(4)
    solver = kept.get(key)
    if solver is None:
        solver = ca.nlpsol(name, "ipopt", nlp, opts)
        kept.put(key, solver)
    return solver


def _ipopt_keys(options: dict[str, Any]) -> dict[str, Any]:
    """``options`` as ``nlpsol`` options of IPOPT (each key ``ipopt.``-prefixed once)."""
    return {k if k.startswith("ipopt.") else f"ipopt.{k}": v for k, v in options.items()}


def bound_violation(lo: Array, v: Array, hi: Array) -> float:
    """Largest amount by which ``v`` leaves ``[lo, hi]`` (0 inside)."""
    return max(float(np.max(lo - v, initial=0.0)), float(np.max(v - hi, initial=0.0)))


class IpoptSolver(NLPSolver):
    """IPOPT on the full NLP (module docstring)."""

    name = "ipopt"

    def __init__(self, ocp: BerthingOCP, cfg: NMPCConfig) -> None:
        super().__init__(ocp, cfg)
        opts: dict[str, Any] = {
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
        opts.update(_ipopt_keys(cfg.ipopt_options))
        nlp = {"x": ocp.z, "p": ocp.p, "f": ocp.f, "g": ocp.g}
        if cfg.compiled and cfg.hessian == "exact":
            compiled = compiled_nlp(ocp, cfg)
            if compiled is not None:
                opts.update(compiled)
        if cfg.hessian == "gauss-newton":
            # Gauss-Newton Hessian of the least-squares cost; constraint curvature left out
            # (positive semi-definite, and far cheaper than the exact Lagrangian Hessian)
            Jr = ca.jacobian(ocp.residuals, ocp.z)
            lam_f = ca.SX.sym("lam_f")
            lam_g = ca.SX.sym("lam_g", ocp.g.numel())
            opts["hess_lag"] = ca.Function(
                "nlp_hess_l", [ocp.z, ocp.p, lam_f, lam_g],
                [ca.triu(lam_f * ca.mtimes(Jr.T, Jr))],
                ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
        warm = dict(opts)
        warm.update(_ipopt_keys(cfg.ipopt_warm_options))
        self._warm = _shared_nlpsol("nmpc", nlp, warm)
        # the warm solves of the approach (NMPCConfig.ipopt_approach_options)
        self._approach = self._warm
        if cfg.ipopt_approach_options:
            warm.update(_ipopt_keys(cfg.ipopt_approach_options))
            self._approach = _shared_nlpsol("nmpc_approach", nlp, warm)
        # cold starts (no previous solution): IPOPT's default barrier start, more iterations
        cold = {k: v for k, v in opts.items() if "warm_start" not in k and k != "ipopt.mu_init"}
        cold["ipopt.max_iter"] = max(3 * cfg.max_iter, 300)
        if cfg.deadline is None:
            # a wall-time cap of ipopt_options bounds the warm solves only: a cold start
            # has no previous plan to fall back on
            cold.pop("ipopt.max_wall_time", None)
        self._cold = _shared_nlpsol("nmpc_cold", nlp, cold)
        self._lam_g: Array | None = None
        self._lam_x: Array | None = None
        #: IPOPT's statistics of the last solve (``casadi.Function.stats``: iterations,
        #: return status, CPU time per NLP function ``t_proc_nlp_*``, s)
        self.last_stats: dict[str, Any] = {}

    @property
    def multipliers(self) -> tuple[Array, Array] | None:
        """Multipliers of the constraints and bounds the next warm solve starts from
        (those of the last usable solution), or None (the next solve starts without)."""
        if self._lam_g is None or self._lam_x is None:
            return None
        return self._lam_g.copy(), self._lam_x.copy()

    @multipliers.setter
    def multipliers(self, value: tuple[ArrayLike, ArrayLike] | None) -> None:
        if value is None:
            self.forget()
            return
        lam_g, lam_x = (np.asarray(v, dtype=float).ravel() for v in value)
        ng, nz = self.ocp.lbg.size, self.ocp.lbz.size
        if lam_g.shape != (ng,) or lam_x.shape != (nz,) or not (
                np.isfinite(lam_g).all() and np.isfinite(lam_x).all()):
            raise InputError(f"multipliers of shapes {lam_g.shape}, {lam_x.shape}; expected "
                             f"finite ({ng},) for the constraints and ({nz},) for the bounds")
        self._lam_g, self._lam_x = lam_g, lam_x

    def forget(self) -> None:
        """Drop the multipliers of the last solution."""
        self._lam_g = self._lam_x = None

    def solve(self, z0: Array, p: Array, cold: bool) -> SolveOutcome:
        """One IPOPT solve, warm-started unless ``cold`` (see :meth:`NLPSolver.solve`)."""
        ocp = self.ocp
        args: dict[str, Any] = {"x0": z0, "p": p, "lbx": ocp.lbz, "ubx": ocp.ubz,
                                "lbg": ocp.lbg, "ubg": ocp.ubg}
        solver = self._cold if cold else self._approach if self.approach else self._warm
        if self._lam_g is not None and not cold:
            args["lam_g0"] = self._lam_g
            args["lam_x0"] = self._lam_x
        sol = solver(**args)
        st = self.last_stats = solver.stats()
        status = str(st.get("return_status", "unknown"))
        ok = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        z = np.asarray(sol["x"], dtype=float).ravel()
        capped = status in ("Maximum_Iterations_Exceeded", "Maximum_WallTime_Exceeded")
        inexact = False
        if not ok and capped and np.isfinite(z).all():
            # as in a real-time iteration, an unconverged iterate (iteration cap, or the
            # wall-time cap of ipopt_options max_wall_time) is a usable plan when it is
            # feasible: constraints to inexact_tolerance (1e-4 by default)
            gv = np.asarray(sol["g"], dtype=float).ravel()
            if bound_violation(ocp.lbg, gv, ocp.ubg) <= self.cfg.inexact_tolerance:
                ok = inexact = True
                status = f"{status} (feasible iterate used)"
                self.inexact += 1
        if ok:
            self._lam_g = np.asarray(sol["lam_g"], dtype=float).ravel()
            self._lam_x = np.asarray(sol["lam_x"], dtype=float).ravel()
        else:
            self.forget()
        return SolveOutcome(z, ok, int(st.get("iter_count", -1)), status, inexact)

    def warm_start_after_failure(self, outcome: SolveOutcome, z0: Array, consecutive: int,
                                 late: bool) -> Array | None | bool:
        """The unconverged iterate is no plan, but still the best warm start."""
        if np.isfinite(outcome.z).all() and not late:
            return outcome.z
        return True


class RTISolver(NLPSolver):
    """The real-time iteration (module docstring); cold starts by :class:`IpoptSolver`."""

    name = "rti"

    def __init__(self, ocp: BerthingOCP, cfg: NMPCConfig) -> None:
        super().__init__(ocp, cfg)
        self.init = IpoptSolver(ocp, cfg)
        self.inexact_qp = 0
        self.violation = np.inf
        # one SQP step leaves a linearisation error; the keep-out (safety) rows must still
        # hold to within a quarter of the margin (1 cm if there is no margin), m
        q = cfg.quay
        self.keep_out_tolerance = 0.25 * q.margin if q is not None and q.margin else 0.01
        # regularised Gauss-Newton Hessian; the slacks (linear cost only) get a small
        # curvature so that the interior-point QP stays well conditioned
        z, P = ocp.z, ocp.p
        Jr = ca.jacobian(ocp.residuals, z)
        reg = ca.DM(1e-6 + cfg.rti_slack_curvature * ocp.slack_mask
                    + cfg.rti_damping * _input_curvature(ocp, cfg.stages))
        H = ca.mtimes(Jr.T, Jr) + ca.diag(reg)
        grad = ca.mtimes(Jr.T, ocp.residuals) + ocp.cost_linear
        Jg = ca.jacobian(ocp.g, z)
        self._qpdata = ca.Function("qpdata", [z, P], [H, grad, Jg, ocp.g])
        self._g = ocp.g_function
        if cfg.compiled and ocp.structured is not None:
            # the same QP data from the problem with one model call per stage, compiled
            zm, pm = ocp.structured.z, ocp.structured.p
            Jrm = ca.jacobian(ocp.structured.residuals, zm)
            qpdata = ca.Function("rti_qpdata", [zm, pm], [
                ca.mtimes(Jrm.T, Jrm) + ca.diag(reg),
                ca.mtimes(Jrm.T, ocp.structured.residuals) + ocp.cost_linear,
                ca.jacobian(ocp.structured.g, zm), ocp.structured.g])
            g_fun = ca.Function("rti_g", [zm, pm], [ocp.structured.g])
            opt = cfg.compile_optimisation
            qc, gc = compile_function(qpdata, opt), compile_function(g_fun, opt)
            if qc is not qpdata and gc is not g_fun:
                self._qpdata, self._g = qc, gc
        qp_opts: dict[str, Any] = {"error_on_fail": False}
        if cfg.qp_solver == "hpipm":
            qp_opts.update({"N": cfg.stages, "nx": ocp.stage_nx, "nu": ocp.stage_nu,
                            "ng": ocp.stage_ng, "inf": 1e6,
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
        self._qp_lam: tuple[Any, Any] | None = None

    def forget(self) -> None:
        """Drop the multipliers of the initialising IPOPT solve."""
        self.init.forget()

    def reset(self) -> None:
        """Forget everything, counters included."""
        super().reset()
        self.init.reset()
        self._qp_lam = None
        self.inexact_qp = 0

    def _sqp_step(self, z: Array, p: Array) -> tuple[Array, bool, bool]:
        ocp = self.ocp
        H, grad, Jg, gv = self._qpdata(z, p)
        gv = np.asarray(gv, dtype=float).ravel()
        args: dict[str, Any] = {"h": H, "g": grad, "a": Jg, "lba": ocp.lbg - gv,
                                "uba": ocp.ubg - gv, "lbx": ocp.lbz - z, "ubx": ocp.ubz - z}
        if self._qp_lam is not None and self.cfg.qp_solver != "hpipm":
            args["lam_x0"], args["lam_a0"] = self._qp_lam
        sol = self._qp(**args)
        ok = bool(self._qp.stats().get("success", False))
        dz = np.asarray(sol["x"], dtype=float).ravel()
        if not np.isfinite(dz).all():
            return z, False, False
        inexact = False
        if not ok:
            # An interior-point QP stopped early (HPIPM: minimum step length, iteration
            # limit) can still hold a usable step: accept it when the linearised
            # constraints and bounds hold to 1e-4 (the safety check follows), unless
            # NMPCConfig.rti_reject_early_stopped: then it is a failed step.
            a = np.asarray(ca.mtimes(Jg, ca.DM(dz)), dtype=float).ravel()
            viol = max(bound_violation(ocp.lbg - gv, a, ocp.ubg - gv),
                       bound_violation(ocp.lbz - z, dz, ocp.ubz - z))
            ok = inexact = viol <= 1e-4 and not self.cfg.rti_reject_early_stopped
        self._qp_lam = (sol["lam_x"], sol["lam_a"]) if ok else None
        return z + dz, ok, inexact

    def _step(self, z0: Array, p: Array) -> SolveOutcome:
        """One Gauss-Newton SQP step from ``z0`` with the keep-out check.

        Sets :attr:`violation`: the largest violation of the nonlinear constraints
        (shooting gaps, keep-out, ...) at the new iterate (inf if the QP failed).
        """
        self.violation = np.inf
        z, ok, inexact = self._sqp_step(z0, p)
        if not ok:
            return SolveOutcome(
                z, False, 1, f"QP failed ({self._qp.stats().get('return_status', '?')})")
        ocp = self.ocp
        g_all = np.asarray(self._g(z, p), dtype=float).ravel()
        self.violation = bound_violation(ocp.lbg, g_all, ocp.ubg)
        if ocp.safety_rows.size:
            # within keep_out_tolerance of the keep-out (safety) rows
            gv = g_all[ocp.safety_rows]
            viol = float(np.max(ocp.lbg[ocp.safety_rows] - gv))
            if viol > self.keep_out_tolerance:
                return SolveOutcome(z, False, 1, "keep-out violated")
        return SolveOutcome(z, True, 1, "QP solved (early-stopped QP used)" if inexact
                            else "QP solved", inexact)

    def solve(self, z0: Array, p: Array, cold: bool) -> SolveOutcome:
        """``rti_steps`` SQP steps (at most) from ``z0``; a cold start is a full IPOPT solve.

        ``iterations`` of the outcome is the number of accepted SQP steps (a QP each).
        """
        if cold:
            # no previous solution to linearise at: initialise with a full IPOPT solve
            out = self.init.solve(z0, p, cold=True)
            out.status = f"init {out.status}"
            self.inexact += int(out.inexact)
            return out
        tol = self.cfg.rti_tolerance
        if self.approach and self.cfg.rti_approach_tolerance is not None:
            tol = self.cfg.rti_approach_tolerance  # the approach: a looser tolerance
        out = self._step(z0, p)
        taken = 1
        while (not out.ok and out.status == "keep-out violated"
               and taken < self.cfg.rti_steps and tol is not None):
            # the linearised keep-out let the plan through the quay: a further SQP step
            # from that iterate, relinearised there, instead of a failure
            out = self._step(out.z, p)
            taken += 1
            out.iterations = taken
        while out.ok and out.iterations < self.cfg.rti_steps:
            if tol is not None and self.violation <= tol:
                break  # one step was enough: the nonlinear constraints hold
            nxt = self._step(out.z, p)
            if not nxt.ok:
                break  # keep the last accepted step
            moved = float(np.max(np.abs(nxt.z - out.z), initial=0.0))
            out = SolveOutcome(nxt.z, True, out.iterations + 1, nxt.status,
                               out.inexact or nxt.inexact)
            if moved <= 1e-6:
                break
        if out.ok and out.inexact:
            self.inexact += 1
            self.inexact_qp += 1
        return out

    def warm_start_after_failure(self, outcome: SolveOutcome, z0: Array, consecutive: int,
                                 late: bool) -> Array | None | bool:
        """Re-initialise with IPOPT after ``rti_reinit_after`` failures, else retry from
        the shifted guess (keeps the time of a sample)."""
        if consecutive >= self.cfg.rti_reinit_after or outcome.status.startswith("init"):
            return None
        return z0


def _input_curvature(ocp: BerthingOCP, horizon: int) -> Array:
    """1 / bound**2 on the inputs' entries of the decision vector, 0 elsewhere."""
    out = np.zeros(ocp.zlay.size)
    for k in range(horizon):
        s = ocp.zlay["u", k]
        scale = np.maximum(np.maximum(np.abs(ocp.lbz[s]), np.abs(ocp.ubz[s])), 1e-9)
        out[s] = 1.0 / scale**2
    return out


def compiled_nlp(ocp: BerthingOCP, cfg: NMPCConfig) -> dict[str, Any] | None:
    """The NLP functions of IPOPT as compiled code (:attr:`NMPCConfig.compiled`).

    Derived from :attr:`BerthingOCP.structured` (one model call per stage) by
    CasADi's own derivative construction (``nlpsol``), then compiled with
    :func:`plants.core.compile_function`. The cost and constraints themselves stay
    the SX expressions in CasADi's virtual machine (a small share of a solve).

    Returns
    -------
    dict or None
        The ``grad_f``, ``jac_g`` and ``hess_lag`` options of ``nlpsol``; None
        without a structured problem or when any of them could not be compiled (no
        C compiler, ``WORKBENCH_NO_COMPILE``): then IPOPT keeps the SX functions.
    """
    st = ocp.structured
    if st is None:
        return None
    nlp = {"x": st.z, "p": st.p, "f": st.f, "g": st.g}
    oracle = ca.nlpsol("nmpc_structure", "ipopt", nlp, {"ipopt.print_level": 0,
                                                         "print_time": False,
                                                         "ipopt.sb": "yes"})
    funs = {"grad_f": oracle.get_function("nlp_grad_f"),
            "jac_g": oracle.get_function("nlp_jac_g"),
            "hess_lag": oracle.get_function("nlp_hess_l")}
    out: dict[str, Any] = {k: compile_function(f, cfg.compile_optimisation)
                           for k, f in funs.items()}
    if any(out[k] is funs[k] for k in funs):
        return None
    return out


def make_solver(ocp: BerthingOCP, cfg: NMPCConfig) -> NLPSolver:
    """The solver named by ``cfg.solver`` (``"ipopt"``, ``"rti"`` or ``"fatrop"``)."""
    return {"ipopt": IpoptSolver, "rti": RTISolver,
            "fatrop": FatropSolver}[cfg.solver](ocp, cfg)


#: FATROP's return flags (``stats()["fatrop"]["return_flag"]``) as IPOPT's status
#: texts, so that :func:`failure_reason` files them alike
_FATROP_STATUS = {0: "Solve_Succeeded", 1: "Maximum_Iterations_Exceeded",
                  2: "Solved_To_Acceptable_Level"}


def gap_signs(ocp: BerthingOCP, horizon: int) -> Array:
    """-1 on the rows of ``g`` that close the shooting gaps, +1 elsewhere.

    :func:`controllers.nmpc.ocp.build_ocp` writes a gap as ``F(x_k, u_k) - x_{k+1}``;
    FATROP's interface expects ``x_{k+1} - F(x_k, u_k)``. Per stage k the rows are the
    ``stage_nx[k + 1]`` gap rows, then the ``stage_ng[k]`` stage constraints.
    """
    sign: list[float] = []
    for k in range(horizon):
        sign += [-1.0] * ocp.stage_nx[k + 1] + [1.0] * ocp.stage_ng[k]
    sign += [1.0] * ocp.stage_ng[horizon]
    out = np.array(sign)
    if out.size != ocp.g.numel():
        raise InputError(f"stage structure covers {out.size} constraint rows; the problem "
                         f"has {ocp.g.numel()}")
    return out


class FatropSolver(NLPSolver):
    """FATROP on the full NLP (module docstring).

    The problem handed to FATROP is the same one in scaled variables: each slack
    divided by its exact-penalty weight (``slack_weight`` times
    :attr:`BerthingOCP.slack_mask`), so that the multiplier of its bound is 1 where
    the soft constraint holds, FATROP's initial value (it takes no initial
    multipliers); the constraint rows are ``gap_signs * g``, the gap rows scaled
    with the states they define (FATROP needs ``x_{k+1}`` with coefficient 1). The
    stage structure is that of HPIPM (:attr:`BerthingOCP.stage_nx`, ...). Options:
    tolerances as IPOPT's defaults here (``tol`` 1e-6, ``tol_acceptable`` 1e-4
    over ``acceptable_iter`` 3), ``mu_init`` 1e-3 on warm solves, then
    :attr:`NMPCConfig.fatrop_options`, whose ``max_iter`` (counted as IPOPT counts)
    replaces :attr:`NMPCConfig.max_iter` as the warm-solve cap. There is no
    wall-time cap in FATROP: with a ``deadline``, a late solve is rejected by the
    controller after the fact.
    """

    name = "fatrop"

    def __init__(self, ocp: BerthingOCP, cfg: NMPCConfig) -> None:
        super().__init__(ocp, cfg)
        sign = gap_signs(ocp, cfg.stages)
        weight = cfg.slack_weight * ocp.slack_mask
        self._scale = np.where(weight > 0, 1.0 / np.where(weight > 0, weight, 1.0), 1.0)
        rows = np.ones(sign.size)
        col = row = 0
        for k in range(cfg.stages):
            col += ocp.stage_nx[k] + ocp.stage_nu[k]
            n = ocp.stage_nx[k + 1]
            rows[row:row + n] = 1.0 / self._scale[col:col + n]
            row += n + ocp.stage_ng[k]
        self._rows = sign * rows
        zs = ca.SX.sym("z_scaled", ocp.z.numel())
        z_of = ca.DM(self._scale) * zs
        nlp = {"x": zs, "p": ocp.p, "f": ca.substitute(ocp.f, ocp.z, z_of),
               "g": ca.substitute(ca.DM(self._rows) * ocp.g, ocp.z, z_of)}
        neg = self._rows < 0
        self._lbg = np.where(neg, ocp.ubg, ocp.lbg) * self._rows
        self._ubg = np.where(neg, ocp.lbg, ocp.ubg) * self._rows
        self._lbz, self._ubz = ocp.lbz / self._scale, ocp.ubz / self._scale
        # the warm-solve cap: fatrop_options' max_iter, else max_iter; FATROP stops after
        # its max_iter + 1 steps, so it gets one fewer (IPOPT's count of the cap)
        cap = int(cfg.fatrop_options.get("max_iter", cfg.max_iter))
        warm: dict[str, Any] = {"print_level": 0, "tol": 1e-6, "tol_acceptable": 1e-4,
                                "acceptable_iter": 3, "mu_init": 1e-3}
        warm.update(cfg.fatrop_options)
        warm["max_iter"] = max(cap - 1, 0)
        cold = {k: v for k, v in warm.items() if k != "mu_init"}
        cold["max_iter"] = max(3 * cap, 300) - 1
        if "mu_init" in cfg.fatrop_options:
            cold["mu_init"] = cfg.fatrop_options["mu_init"]
        base: dict[str, Any] = {"print_time": False, "error_on_fail": False,
                                "structure_detection": "manual", "N": cfg.stages,
                                "nx": ocp.stage_nx, "nu": ocp.stage_nu, "ng": ocp.stage_ng}
        self._warm = ca.nlpsol("nmpc_fatrop", "fatrop", nlp, {**base, "fatrop": warm})
        self._cold = ca.nlpsol("nmpc_fatrop_cold", "fatrop", nlp, {**base, "fatrop": cold})

    def solve(self, z0: Array, p: Array, cold: bool) -> SolveOutcome:
        """One FATROP solve from ``z0`` (see :meth:`NLPSolver.solve`)."""
        ocp = self.ocp
        solver = self._cold if cold else self._warm
        sol = solver(x0=z0 / self._scale, p=p, lbx=self._lbz, ubx=self._ubz, lbg=self._lbg,
                     ubg=self._ubg)
        st = solver.stats()
        flag = int(st.get("fatrop", {}).get("return_flag", -1))
        status = _FATROP_STATUS.get(flag, f"fatrop return flag {flag}")
        ok = flag in (0, 2)
        z = self._scale * np.asarray(sol["x"], dtype=float).ravel()
        inexact = False
        if not ok and flag == 1 and np.isfinite(z).all():
            # as IpoptSolver: an iterate at the iteration cap is a usable plan when it is
            # feasible (constraints to inexact_tolerance, 1e-4 by default)
            gv = np.asarray(sol["g"], dtype=float).ravel() / self._rows
            if bound_violation(ocp.lbg, gv, ocp.ubg) <= self.cfg.inexact_tolerance:
                ok = inexact = True
                status = f"{status} (feasible iterate used)"
                self.inexact += 1
        return SolveOutcome(z, ok, int(st.get("iter_count", -1)), status, inexact)

    #: as IPOPT: the unconverged iterate is no plan, but still the best warm start
    warm_start_after_failure = IpoptSolver.warm_start_after_failure
