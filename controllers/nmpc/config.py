"""Settings of the berthing NMPC (:class:`NMPCConfig`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from plants.errors import InputError
from plants.geometry import Quay

__all__ = ["NMPCConfig", "FATROP_OPTIONS", "CONDENSED_QP_SOLVERS"]

#: options FATROP 1.1 takes through CasADi (``fatrop_ocp_c_option_type``): integers,
#: the rest numbers
FATROP_OPTIONS = (
    "acceptable_iter", "alpha_min_frac", "alpha_red_factor", "barrier_tol_factor",
    "bound_frac", "bound_mult_reset_treshold", "bound_push", "compl_inf_tol",
    "constr_mult_reset_treshold", "constr_viol_tol", "delta", "delta_c_stripe", "delta_w0",
    "delta_wmin", "eta_phi", "filter_reset_trigger", "gamma_phi", "gamma_theta", "kappa_c",
    "kappa_soc", "kappa_wmin", "kappa_wplus", "kappa_wplusem", "lam_max",
    "linsol_lu_fact_tol", "linsol_perturbed_mode_param", "max_filter_resets", "max_iter",
    "max_soc", "max_soft_resto_iters", "mu_init", "mu_linear_decrease_factor",
    "mu_superlinear_decrease_power", "obj_max_incr", "print_level",
    "resto_failure_feasibility_treshold", "s_phi", "s_theta",
    "soft_rest_pd_error_reduction_factor", "tau_min", "theta_max", "theta_max_fact",
    "theta_min", "theta_min_fact", "tiny_step_tol", "tiny_step_y_tol", "tol",
    "tol_acceptable", "watchdog_shortened_iter_trigger", "watchdog_trial_iter_max",
)

#: dense QP solvers of CasADi accepted as ``condensed_qp_solver``
CONDENSED_QP_SOLVERS = ("qpoases", "daqp", "qrqp", "osqp", "proxqp")


@dataclass
class NMPCConfig:
    """Settings of :class:`BerthingNMPC` (SI units, rad).

    Parameters
    ----------
    dt : float
        Control interval, s (also the sample period the controller expects).
    horizon : int
        Length of the prediction horizon in control intervals ``dt`` (without
        ``intervals``: the number N of shooting intervals).
    substeps : int
        RK4 steps per interval in the prediction.
    solver : {"ipopt", "rti", "fatrop"}
        Full NLP solve (IPOPT, or FATROP: a stage-wise Riccati interior-point method)
        or real-time iteration.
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
    ipopt_warm_options : dict
        IPOPT options of the warm-started solves only, over ``ipopt_options`` (for
        instance looser ``acceptable_*`` termination): the cold solves (the first
        sample, a reset, the initialisation of the real-time iteration) keep
        ``ipopt_options``.
    ipopt_approach_options : dict
        IPOPT options of the warm solves of the approach (the target farther than
        ``reach``: a point on the way, no terminal set), over ``ipopt_warm_options``;
        the solves within ``reach`` of the berth keep ``ipopt_warm_options``.
    fatrop_options : dict
        Options of FATROP (``solver = "fatrop"``), by FATROP's names
        (:data:`FATROP_OPTIONS`), over the defaults of
        :class:`controllers.nmpc.solvers.FatropSolver`; its ``max_iter`` is FATROP's
        warm-solve cap (counted as IPOPT's ``max_iter``, which it replaces there).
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
    rti_steps : int
        Gauss-Newton SQP steps per sample of the ``rti`` solver: 1 (default) is the
        real-time iteration proper; more steps (each one QP, linearised at the last
        step's result) are taken until a step changes the decision vector by at
        most 1e-6 or a step fails (the last accepted step is kept).
    rti_slack_curvature : float
        Curvature added to the slack variables in the real-time-iteration QP.
    rti_damping : float
        Proximal (Levenberg-Marquardt) weight on the step of every input in the
        real-time-iteration QP, per input normalised by its bound: the QP Hessian
        gets ``rti_damping / scale_u**2`` on the inputs' diagonal, so that one step
        moves the plan towards the QP's optimum rather than jumping between vertices
        of its exact-penalty terms (0: off). It changes the step only, never the
        problem: a converged point is the same.
    rti_tolerance : float or None
        With ``rti_steps`` > 1: stop after the first step whose iterate satisfies
        the nonlinear keep-out rows (m) and the shooting gaps to this tolerance, so
        that a further SQP step (a QP each) is spent only where one step leaves a
        large violation. ``None`` (default): take the steps until a step changes the
        decision vector by at most 1e-6.
    rti_approach_tolerance : float or None
        The tolerance of ``rti_tolerance`` (m; gaps in state units) during the
        approach (the target farther than ``reach``: a point on the way, no terminal
        set), where the plan's accuracy matters least: a larger value spends the
        further QPs on the final phase. ``None`` (default): ``rti_tolerance``
        throughout. Needs ``rti_tolerance``.
    hessian : {"exact", "gauss-newton"}
        Hessian given to IPOPT: the exact Lagrangian Hessian (default) or the
        Gauss-Newton matrix of the least-squares cost (cheaper per iteration; in
        the berthing problem it converged far worse, so it is not the default).
    compiled : bool
        Evaluate the NLP functions (IPOPT: cost, constraints, their gradient and
        Jacobian, the Lagrangian Hessian; real-time iteration: the QP data and the
        constraints) as generated C (:func:`plants.core.compile_function`, cached
        on disk). They are derived from the problem written with the discrete model
        as one function called per stage (CasADi MX), so that the generated code
        holds each derivative of the model once rather than once per stage. The
        first build on a machine takes minutes (``workbench bench nmpc-berthing``);
        without a C compiler the functions stay in CasADi's virtual machine.
    compile_optimisation : {"-O1", "-O2", "-O3"}
        Optimisation level of that build.
    condensing : {"none", "full"}
        With ``solver = "rti"``: ``"full"`` eliminates the states from each QP
        (:mod:`controllers.nmpc.condensing`) and solves the dense QP in the controls
        (inputs and slacks) with ``condensed_qp_solver``; a QP it fails on is
        solved sparse by ``qp_solver``. ``"none"`` (default): the sparse QP.
    condensed_qp_solver : str
        CasADi conic solver of the condensed QP (:data:`CONDENSED_QP_SOLVERS`;
        default qpOASES, an active-set solver hot-started from the previous call).
    condensed_qp_options : dict
        Extra options of that solver, over its defaults here (qpOASES: ``printLevel =
        "none"``, so that it prints nothing, its messages on a QP it stops on
        included; ``sparse = false``); a key given here wins.
    inexact_tolerance : float
        Largest constraint violation (shooting gaps in state units, keep-out in m, the
        other rows in their units) with which an iterate of IPOPT or FATROP stopped at
        its iteration cap is still used as the plan (default 1e-4); above it the solve
        counts as failed (the shifted previous plan applies). The keep-out rows are
        hard: the plan's hull may enter the quay by at most this much.
    move_blocking : list of int or None
        With ``condensing = "full"``: the numbers of consecutive stages (summing to
        ``horizon``) over which the condensed QP holds each input's step ``du``
        (one QP variable per input and block instead of per stage; the slacks stay per
        stage). The step is blocked, not the plan: the linearisation point (the
        shifted previous plan) keeps its own inputs. None (default): no blocking.
        With ``compiled`` or blocking the QP data and the elimination are one CasADi
        function (:meth:`controllers.nmpc.condensing.CondensedQP.build`).
    slack_blocking : str
        With ``move_blocking``: ``"speed"`` holds the value of each speed-limit slack
        common over the stages of a block in the condensed QP (one QP variable per
        slack and block; the step of a stage's slack is that value less its own),
        ``"all"`` also the keep-out margin slacks; ``"none"`` (default): one QP
        variable per slack and stage.
    rti_fused_check : bool
        With ``move_blocking``: the recovery of each step from the condensed QP's
        solution, the new iterate and its check against the nonlinear constraints (the
        largest violation, m or state units; the keep-out rows, m) as one CasADi
        function (generated C with ``compiled``) instead of numpy operations on the
        step: the same quantities, rounded differently (products summed in another
        order), so a run is not bit for bit the one without. Default False.
    intervals : list of float or None
        Lengths of the shooting intervals, s, for a non-uniform grid over the same
        horizon: each a whole multiple of ``dt``, the first equal to ``dt`` (the
        applied input is the plan's first) and summing to ``horizon * dt``. An
        interval of m ``dt`` is m intervals of the uniform grid with the input held
        and the m - 1 nodes inside it eliminated: the one-interval model (``substeps``
        RK4 steps) applied m times, the acceleration bias added after each; its
        stage cost (state and input residuals) is weighted by m and its input-rate
        residual by 1 / m (the same change spread over m samples), its rate limit is
        ``rate * m * dt``; the speed limits and the keep-out hold at the nodes. The
        controller shifts the previous plan onto the new grid (states interpolated
        linearly in time, inputs as held). Not with ``condensing = "full"``.
        ``None`` (default): ``horizon`` intervals of ``dt``.
    rti_reject_early_stopped : bool
        With ``solver = "rti"``: a QP whose solver stopped early (an interior-point QP
        at its minimum step length or iteration limit) is a failed step even when its
        linearised constraints hold to 1e-4, so that its step never becomes the plan:
        a first step of a sample fails (the shifted previous plan applies, as for any
        failed solve), a further step is dropped (the last accepted step is kept).
        Such a step can leave the terminal set by its slacks (tenths of a metre) and
        command full thrust. Default False (the step is accepted and counted in
        ``inexact_qp``).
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
    fatrop_options: dict[str, Any] = field(default_factory=dict)
    hessian: str = "exact"
    reach: float | None = None
    rti_slack_curvature: float = 0.0
    rti_reinit_after: int = 1
    rti_steps: int = 1
    rti_damping: float = 0.0
    rti_tolerance: float | None = None
    rti_approach_tolerance: float | None = None
    margin_weight: float = 10.0
    qp_options: dict[str, Any] = field(default_factory=dict)
    bias_gain: float = 0.0
    bias_limit: tuple[float, float, float] = (2e-3, 2e-3, 1e-3)
    compiled: bool = False
    compile_optimisation: str = "-O2"
    condensing: str = "none"
    condensed_qp_solver: str = "qpoases"
    condensed_qp_options: dict[str, Any] = field(default_factory=dict)
    inexact_tolerance: float = 1e-4
    ipopt_warm_options: dict[str, Any] = field(default_factory=dict)
    ipopt_approach_options: dict[str, Any] = field(default_factory=dict)
    move_blocking: list[int] | None = None
    slack_blocking: str = "none"
    rti_fused_check: bool = False
    intervals: list[float] | None = None
    rti_reject_early_stopped: bool = False

    @property
    def stages(self) -> int:
        """Number N of shooting intervals (``horizon``, or the length of ``intervals``)."""
        return self.horizon if self.intervals is None else len(self.intervals)

    @property
    def interval_samples(self) -> tuple[int, ...]:
        """Length of each shooting interval in control intervals ``dt`` (all 1 by default)."""
        if self.intervals is None:
            return (1,) * self.horizon
        return tuple(int(round(h / self.dt)) for h in self.intervals)

    @property
    def reproducible(self) -> bool:
        """Whether runs are reproducible bit for bit: no wall-clock cap on any solve.

        False with a ``deadline`` or an IPOPT ``max_wall_time``: then whether a
        solve is cut short depends on the machine and its load.
        """
        wall = any(k.removeprefix("ipopt.") == "max_wall_time"
                   for k in (*self.ipopt_options, *self.ipopt_warm_options,
                             *self.ipopt_approach_options))
        return self.deadline is None and not wall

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
        if not (math.isfinite(self.rti_damping) and self.rti_damping >= 0):
            raise InputError(f"NMPC rti_damping = {self.rti_damping!r}; expected a finite "
                             "value >= 0")
        if self.rti_tolerance is not None:
            positive("rti_tolerance", self.rti_tolerance)
        if self.rti_approach_tolerance is not None:
            positive("rti_approach_tolerance", self.rti_approach_tolerance)
            if self.rti_tolerance is None:
                raise InputError(f"NMPC rti_approach_tolerance = "
                                 f"{self.rti_approach_tolerance!r} needs rti_tolerance (the "
                                 "tolerance of the final phase); got rti_tolerance = None")
        positive("inexact_tolerance", self.inexact_tolerance)
        if not (isinstance(self.rti_steps, int) and self.rti_steps >= 1):
            raise InputError(f"NMPC rti_steps = {self.rti_steps!r}; expected an integer >= 1")
        if self.compile_optimisation not in ("-O1", "-O2", "-O3"):
            raise InputError(f"NMPC compile_optimisation = {self.compile_optimisation!r}; "
                             "expected '-O1', '-O2' or '-O3'")
        if self.hessian not in ("gauss-newton", "exact"):
            raise InputError(
                f"NMPC hessian = {self.hessian!r}; expected 'gauss-newton' or 'exact'")
        if self.solver not in ("ipopt", "rti", "fatrop"):
            raise InputError(f"NMPC solver = {self.solver!r}; expected 'ipopt', 'rti' or "
                             "'fatrop'")
        if self.solver == "fatrop" and not ca.has_nlpsol("fatrop"):
            raise InputError("NMPC solver = 'fatrop' is not available in this CasADi build")
        for key, value in self.fatrop_options.items():
            if key not in FATROP_OPTIONS:
                raise InputError(f"NMPC fatrop_options names {key!r}; FATROP's options are "
                                 f"{', '.join(FATROP_OPTIONS)}")
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(f"NMPC fatrop_options[{key!r}] = {value!r}; expected a number")
        if self.solver == "rti" and not ca.has_conic(self.qp_solver):
            raise InputError(
                f"NMPC qp_solver = {self.qp_solver!r} is not available in this CasADi build"
            )
        if self.condensing not in ("none", "full"):
            raise InputError(f"NMPC condensing = {self.condensing!r}; expected 'none' or "
                             "'full'")
        if self.condensing == "full":
            if self.solver != "rti":
                raise InputError(f"NMPC condensing = 'full' needs solver = 'rti'; got solver "
                                 f"= {self.solver!r}")
            if self.move_blocking is not None:
                mb = self.move_blocking
                if (not isinstance(mb, list | tuple) or not mb
                        or not all(isinstance(b, int) and not isinstance(b, bool) and b >= 1
                                   for b in mb) or sum(mb) != self.horizon):
                    raise InputError(f"NMPC move_blocking = {mb!r}; expected a list of "
                                     f"integers >= 1 summing to horizon = {self.horizon}")
            if (self.condensed_qp_solver not in CONDENSED_QP_SOLVERS
                    or not ca.has_conic(self.condensed_qp_solver)):
                raise InputError(
                    f"NMPC condensed_qp_solver = {self.condensed_qp_solver!r}; expected one "
                    f"of {', '.join(CONDENSED_QP_SOLVERS)} (available in this CasADi build)")
        if self.slack_blocking not in ("none", "speed", "all"):
            raise InputError(f"NMPC slack_blocking = {self.slack_blocking!r}; expected "
                             "'none', 'speed' or 'all'")
        if self.slack_blocking != "none" and self.move_blocking is None:
            raise InputError(f"NMPC slack_blocking = {self.slack_blocking!r} needs "
                             "move_blocking (the blocks); got move_blocking = None")
        for name in ("rti_fused_check", "rti_reject_early_stopped"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"NMPC {name} = {getattr(self, name)!r}; expected true or "
                                 "false")
        if self.rti_fused_check and self.move_blocking is None:
            raise InputError("NMPC rti_fused_check = True needs move_blocking (the fused "
                             "condensed QP); got move_blocking = None")
        if self.move_blocking is not None and self.condensing != "full":
            raise InputError(f"NMPC move_blocking = {self.move_blocking!r} needs condensing = "
                             f"'full'; got condensing = {self.condensing!r}")
        if self.intervals is not None:
            self._validate_intervals()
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

    def _validate_intervals(self) -> None:
        iv = self.intervals
        expected = (f"expected a list of at least 2 interval lengths in s, each a whole "
                    f"multiple of dt = {self.dt:g} s, the first equal to dt, summing to "
                    f"horizon * dt = {self.horizon * self.dt:g} s")
        if (not isinstance(iv, list | tuple) or len(iv) < 2
                or not all(isinstance(h, int | float) and not isinstance(h, bool)
                           and math.isfinite(h) and h > 0 for h in iv)):
            raise InputError(f"NMPC intervals = {iv!r}; {expected}")
        m = [h / self.dt for h in iv]
        if (any(abs(q - round(q)) > 1e-9 * max(1.0, q) or round(q) < 1 for q in m)
                or round(m[0]) != 1 or sum(int(round(q)) for q in m) != self.horizon):
            raise InputError(f"NMPC intervals = {list(iv)!r}; {expected}")
        if self.condensing == "full":
            raise InputError(f"NMPC intervals = {list(iv)!r} needs condensing = 'none'; got "
                             f"condensing = {self.condensing!r}")
