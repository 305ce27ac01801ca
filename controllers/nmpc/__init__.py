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

over N intervals of ``dt`` s (or a non-uniform grid over the same horizon,
:attr:`NMPCConfig.intervals`: intervals of m ``dt`` with the input held, F applied
m times; multiple shooting: the states of every node are
decision variables tied by equality constraints, Bock & Plitt 1984; Diehl et al.
2005 for the real-time iteration). The terminal set is softened with an exact L1
penalty (``rho`` large: it holds exactly whenever it is reachable within the
horizon; far from the berth it becomes an attraction instead of an infeasible
problem). Quay contact is excluded hard (the safety margin is soft with a heavy
exact penalty): a start across the quay face is infeasible on purpose and goes to
the fallback.

The package: :mod:`~controllers.nmpc.config` (:class:`NMPCConfig`),
:mod:`~controllers.nmpc.ocp` (the problem, its decision and parameter vectors by
name), :mod:`~controllers.nmpc.solvers` (one class per solver, one interface),
:mod:`~controllers.nmpc.controller` (:class:`BerthingNMPC`, the run-time loop with
its fallbacks) and :mod:`~controllers.nmpc.factory` (the controller from a
scenario's tables and a given embedded model). The quay geometry is
:mod:`plants.geometry`, shared with the berthing metrics.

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
so that the command constraints still hold; each case is counted, by reason
(:data:`~controllers.nmpc.solvers.FAILURE_REASONS`), and so is every inexact solve
accepted (a capped IPOPT solve or an early-stopped QP whose iterate is feasible).

Sign conventions: earth x north, y east, psi clockwise from north;
body x forward, y starboard; SI units and rad.
"""

from controllers.nmpc.config import NMPCConfig
from controllers.nmpc.controller import STATUS_OK, STATUS_SHIFTED, STATUS_STOP, BerthingNMPC
from controllers.nmpc.factory import berthing_nmpc_from_scenario, berthing_pose_and_quay
from controllers.nmpc.ocp import BerthingOCP, NamedLayout, build_ocp
from controllers.nmpc.solvers import FAILURE_REASONS, IpoptSolver, RTISolver, SolveOutcome
from plants.geometry import Quay, hull_points, quay_clearance

__all__ = [
    "Quay", "NMPCConfig", "BerthingNMPC", "hull_points", "quay_clearance",
    "berthing_nmpc_from_scenario", "berthing_pose_and_quay", "BerthingOCP", "NamedLayout",
    "build_ocp", "IpoptSolver", "RTISolver", "SolveOutcome", "FAILURE_REASONS", "STATUS_OK",
    "STATUS_SHIFTED", "STATUS_STOP",
]
