"""The berthing NMPC at run time: :class:`BerthingNMPC` (see :mod:`controllers.nmpc`)."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from controllers.base import Controller
from controllers.nmpc.condensing import CondensedRTISolver
from controllers.nmpc.config import NMPCConfig
from controllers.nmpc.ocp import NAV_STATES, build_ocp
from controllers.nmpc.solvers import (
    FAILURE_REASONS,
    NLPSolver,
    RTISolver,
    SolveOutcome,
    failure_reason,
    make_solver,
)
from plants.angles import wrap_to_pi
from plants.embedded import EmbeddedModel
from plants.errors import InputError
from plants.geometry import hull_points

__all__ = ["BerthingNMPC", "STATUS_OK", "STATUS_SHIFTED", "STATUS_STOP"]

Array = NDArray[np.float64]

#: status codes of :meth:`BerthingNMPC.diagnostics` ``status``
STATUS_OK, STATUS_SHIFTED, STATUS_STOP = 0, 1, 2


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
        missing = [n for n in NAV_STATES if n not in model.state_names]
        if missing:
            raise InputError(
                f"embedded model {model.name!r} lacks states {missing}; the berthing NMPC "
                f"needs {list(NAV_STATES)}"
            )
        config.validate(model.input_names)
        b = np.asarray(berth, dtype=float)
        if b.shape != (3,) or not np.isfinite(b).all():
            raise InputError(f"berth = {berth!r}; expected (x m, y m, psi rad), finite")
        self.model = model
        self.cfg = config
        self.berth = b
        self.commands = tuple(model.input_names)
        self._nav = {n: model.index(n) for n in NAV_STATES}
        self._lo = np.array([config.input_lower[n] for n in model.input_names])
        self._hi = np.array([config.input_upper[n] for n in model.input_names])
        self._rate = np.array([config.input_rate.get(n, np.inf) for n in model.input_names])
        hull = hull_points(config.length, config.beam) if config.hull is None else config.hull
        self._hull = np.asarray(hull, dtype=float)
        self._u_init = np.zeros(model.nu)
        # node offsets of the shooting grid in control intervals dt (0, 1, ..., N uniform)
        self._nodes = np.concatenate([[0], np.cumsum(config.interval_samples)]).astype(int)
        self.ocp = build_ocp(model, config, self._lo, self._hi, self._rate, self._hull)
        if config.solver == "rti" and config.condensing == "full":
            self.solver: NLPSolver = CondensedRTISolver(self.ocp, config)
        else:
            self.solver = make_solver(self.ocp, config)
        self.reset()

    # ----------------------------------------------------------------- runtime
    def reset(self) -> None:
        """Forget the plan, the warm start, the command history and the counters."""
        self._z: Array | None = None
        self._plan_U: Array | None = None
        self._plan_X: Array | None = None
        self._plan_t = -np.inf
        self._z_t = -np.inf
        self._t_last: float | None = None
        self._u_last = np.clip(self._u_init.copy(), self._lo, self._hi)
        self._history: list[tuple[float, Array]] = []
        self.failures = 0
        self.fallback_shifted = 0
        self.fallback_stop = 0
        self.solves = 0
        self.solver.reset()
        self.failure_counts = dict.fromkeys(FAILURE_REASONS, 0)
        self.last_parameters: Array | None = None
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
            x0[:] = self._state_at(self._plan_X, min(max(k, 0), self.cfg.horizon))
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
                    x0 = np.asarray(self.ocp.step(x0, u, h / n_sub), dtype=float).ravel()
                s = nxt
        return x0

    def _pack(self, X: Array, U: Array) -> Array:
        """Decision vector from states (N+1, nx) and inputs (N, nu); slacks zero."""
        lay = self.ocp.zlay
        z = np.zeros(lay.size)
        up = self._u_last
        for k in range(self.cfg.stages + 1):
            z[lay["x", k]] = X[k]
            z[lay["up", k]] = up
            if k < self.cfg.stages:
                z[lay["u", k]] = U[k]
                up = U[k]
        return z

    def _guess(self, x0: Array, t: float) -> Array:
        nx, N = self.model.nx, self.cfg.stages
        if self._z is None:
            # cold start: roll the model out with the command in force (dynamically feasible).
            # Inputs exactly at zero are nudged by 1 % of their range: thrust laws in
            # n |n| have a zero gradient there, a stationary point a solver cannot leave.
            u0 = np.where(self._u_last == 0.0, 0.01 * self._hi, self._u_last)
            U = np.tile(np.clip(u0, self._lo, self._hi), (N, 1))
            X = np.empty((N + 1, nx))
            X[0] = x0
            for k in range(N):
                X[k + 1] = np.asarray(self.ocp.stage_model(k)(X[k], U[k]), dtype=float).ravel()
            if not np.isfinite(X).all():
                X = np.tile(x0, (N + 1, 1))
            return self._pack(X, U)
        Xp, Up = self.ocp.unpack(self._z, N)
        k = max(1, int(round((t - self._z_t) / self.cfg.dt))) if self._t_last is not None else 0
        # the previous plan shifted by k samples onto the grid: node j sits k + nodes[j]
        # samples into it (on the uniform grid the nodes k, k + 1, ..., the last node and
        # input held beyond the horizon)
        k = min(k, self.cfg.horizon)
        X = np.stack([self._state_at(Xp, min(k + int(o), self.cfg.horizon))
                      for o in self._nodes])
        U = np.stack([self._input_at(Up, k + int(o)) for o in self._nodes[:-1]])
        X[0] = x0
        return self._pack(X, U)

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
        target, tolerance, velocity_weight = self._horizon_target(x0, tgt)
        p = self.ocp.play.pack({"x0": x0, "u_prev": self._u_last, "target": target,
                                "tolerance": tolerance, "velocity_weight": velocity_weight,
                                "bias": self._bias})
        z0 = self._guess(x0, t)
        self.last_parameters = p
        cold = self._z is None
        t0 = time.perf_counter()
        c0 = time.thread_time()
        try:
            out = self.solver.solve(z0, p, cold)
        except RuntimeError as exc:  # CasADi evaluation errors (NaN in model etc.)
            out = SolveOutcome(z0, False, 0, f"error: {exc}")
        elapsed = time.perf_counter() - t0
        cpu = time.thread_time() - c0
        z, ok, iters, status = out.z, out.ok, out.iterations, out.status
        self.solves += 1
        self.solve_times.append(elapsed)
        late = self.cfg.deadline is not None and elapsed > self.cfg.deadline
        ok = ok and not late and bool(np.isfinite(z).all())
        self._last_ok = ok
        mode = STATUS_OK
        if ok:
            X, U = self.ocp.unpack(z, self.cfg.stages)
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
            reason = failure_reason("late" if late else status)
            self.failure_counts[reason] += 1
            self._consecutive += 1
            warm = self.solver.warm_start_after_failure(out, z0, self._consecutive, late)
            if warm is None:
                self._z = None  # cold start next sample
            elif warm is not True:
                self._z, self._z_t = warm, t
            k = int(round((t - self._plan_t) / self.cfg.dt)) if self._plan_U is not None else -1
            if self._plan_U is not None and 0 < k < self.cfg.horizon:
                u_cmd = self._input_at(self._plan_U, k).copy()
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
            "solve_cpu_s": cpu,
            "iterations": float(iters),
            "status": float(mode),
            "solver_ok": float(ok),
            "failures": float(self.failures),
            "fallback_shifted": float(self.fallback_shifted),
            "fallback_stop": float(self.fallback_stop),
            "inexact": float(ok and out.inexact),
            "inexact_solves": float(self.solver.inexact),
            **{f"failures_{k}": float(v) for k, v in self.failure_counts.items()},
            "approach_mode": float(self._mode_far),
            "bias_u": float(self._bias[0]),
            "bias_v": float(self._bias[1]),
            "bias_r": float(self._bias[2]),
        }
        if ok:
            self._diag["cost"] = float(self.ocp.cost_function(z, p))
            X = self._plan_X
            assert X is not None
            ix, iy = self._nav["x"], self._nav["y"]
            self._diag["terminal_position_error_m"] = float(
                np.hypot(X[-1, ix] - tgt[0], X[-1, iy] - tgt[1]))
        self.last_status = status
        return {n: float(u_cmd[i]) for i, n in enumerate(self.model.input_names)}

    def _state_at(self, X: Array, k: int) -> Array:
        """State of a plan (nodes ``X``) ``k`` control intervals after its start: the node
        there, else linear in time between the two nodes around it (non-uniform grid)."""
        j = int(np.searchsorted(self._nodes, k, side="right")) - 1
        if self._nodes[j] == k:
            return X[j]
        w = (k - self._nodes[j]) / (self._nodes[j + 1] - self._nodes[j])
        return (1.0 - w) * X[j] + w * X[j + 1]

    def _input_at(self, U: Array, k: int) -> Array:
        """Input of a plan (stages ``U``) in force ``k`` control intervals after its start
        (the last stage's beyond the horizon)."""
        j = int(np.searchsorted(self._nodes, k, side="right")) - 1
        return U[min(j, len(U) - 1)]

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

    def _horizon_target(self, x0: Array, berth: Array) -> tuple[Array, Array, float]:
        """Target, terminal tolerances and velocity weight of this solve (parameters).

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
                self.solver.forget()  # other active set: drop the multipliers
            self._mode_far = self.solver.approach = False
            return berth, tol, 1.0
        self._mode_far = self.solver.approach = True
        carrot = np.array([x0[ix], x0[iy]]) + d / dist * reach
        return np.array([carrot[0], carrot[1], berth[2]]), np.full(3, 1e3), 0.0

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

    @property
    def warm_start(self) -> Array | None:
        """Decision vector the next solve starts from (the last accepted plan's, or
        the best iterate after a failure), None before the first solve."""
        return self._z

    @property
    def inexact_nlp(self) -> int:
        """IPOPT solves stopped at a cap whose feasible iterate was used as the plan."""
        s = self.solver
        return s.init.inexact if isinstance(s, RTISolver) else s.inexact

    @property
    def inexact_qp(self) -> int:
        """Real-time iterations whose early-stopped QP step was used (0 for IPOPT)."""
        return self.solver.inexact_qp if isinstance(self.solver, RTISolver) else 0

    @property
    def reproducible(self) -> bool:
        """Whether a run with this controller is reproducible bit for bit (no wall-clock
        cap on any solve, :attr:`NMPCConfig.reproducible`)."""
        return self.cfg.reproducible

    def diagnostics(self) -> dict[str, float]:
        """Solve time (wall s; ``solve_cpu_s`` the CPU time of the solving thread),
        iterations, status (0 solved, 1 shifted plan, 2 safe stop), counters."""
        return dict(self._diag)

