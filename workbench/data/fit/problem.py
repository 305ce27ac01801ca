"""The fit problem: free parameters, bounds, the batched residuals on the kernel, the result.

Part of :mod:`workbench.data.fit` (the cost and the uncertainty are described there).
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from plants.core import Plant, check_number, check_plant
from plants.errors import InputError
from workbench.data.fit.windows import (
    CHANNELS,
    HIGH_CORRELATION,
    POORLY_DETERMINED_REL_SE,
    Array,
    Window,
)
from workbench.data.free_checks import check_fittable
from workbench.dynamics.kernel import TrajectoryKernel
from workbench.dynamics.stepsize import STEP_TOLERANCE, StepChoice, substeps_by_accuracy

_PENALTY = 1e6  # cost of a diverged candidate (the cost of the base is O(1..1e3))


# --------------------------------------------------------------------------- parameters
def free_parameters(plant: Plant, patterns: Sequence[str]) -> list[str]:
    """Parameter names matching the glob patterns (``fnmatch``), in the plant's order.

    Raises
    ------
    InputError
        A pattern that matches no parameter (the message lists them).
    """
    check_plant(plant)
    if isinstance(patterns, str | bytes):
        raise InputError(f"patterns = {patterns!r}: expected a list of glob patterns, e.g. "
                         "['Y*', 'N_r']")
    names = list(plant.PARAMETERS)
    out: list[str] = []
    for pat in patterns:
        hits = [n for n in names if fnmatch.fnmatchcase(n, pat)]
        if not hits:
            raise InputError(f"--free {pat!r} matches no parameter of {plant.name} "
                             f"({plant.MODEL}); parameters: {', '.join(names)}")
        out.extend(h for h in hits if h not in out)
    check_fittable(plant, out, patterns)
    return [n for n in names if n in out]


def default_bounds(plant: Plant, free: Sequence[str], spread: float = 1.0,
                   overrides: Mapping[str, tuple[float, float]] | None = None
                   ) -> tuple[Array, Array]:
    """Bounds of the free parameters: base +- spread |base|, within the physical sign.

    Parameters
    ----------
    plant : Plant
    free : sequence of str
    spread : float
        Relative half-width around the base value (> 0); a base of 0 gets +- spread.
    overrides : mapping, optional
        Name -> (low, high) replacing the default.

    Returns
    -------
    lo, hi : ndarray

    Raises
    ------
    InputError
        An override with low >= high, or a base value outside its bounds.
    """
    if not (math.isfinite(spread) and spread > 0):
        raise InputError(f"bound spread = {spread!r}: expected a finite number > 0")
    check_plant(plant)
    if isinstance(free, str | bytes):
        raise InputError(f"free = {free!r}: expected a list of parameter names")
    missing = [n for n in free if n not in plant.PARAMETERS]
    if missing:
        raise InputError(f"free = {list(free)!r}: {missing} not parameters of {plant.name} "
                         f"({plant.MODEL}); parameters: {', '.join(plant.PARAMETERS)}")
    overrides = dict(overrides or {})
    unknown = sorted(set(overrides) - set(free))
    if unknown:
        raise InputError(f"bounds given for {unknown}, which are not free ({list(free)})")
    lo, hi = np.empty(len(free)), np.empty(len(free))
    for i, name in enumerate(free):
        v = float(plant.p[name])
        half = spread * (abs(v) if v != 0 else 1.0)
        a, b = v - half, v + half
        check = plant.PARAMETERS[name].check
        if check in ("positive", "nonnegative"):
            a = max(a, 0.0 if check == "nonnegative" else 1e-6 * abs(v))
        elif check in ("negative", "nonpositive"):
            b = min(b, 0.0 if check == "nonpositive" else -1e-6 * abs(v))
        elif check == "fraction":
            a, b = max(a, 0.0), min(b, 1.0)
        elif check == "nonzero":  # keep the sign of the base
            a, b = (max(a, 1e-6 * abs(v)), b) if v > 0 else (a, min(b, -1e-6 * abs(v)))
        if name in overrides:
            a, b = (float(z) for z in overrides[name])
            if not (math.isfinite(a) and math.isfinite(b) and a < b):
                raise InputError(f"bound of {name} = [{a}, {b}]: expected finite low < high")
            if not a <= v <= b:
                raise InputError(f"bound of {name} = [{a}, {b}] excludes the base value {v}")
        lo[i], hi[i] = a, b
    return lo, hi


# --------------------------------------------------------------------------- problem
@dataclass
class FitProblem:
    """Residuals and cost of a set of windows as functions of the free parameters.

    Parameters
    ----------
    plant : Plant
        The base ship.
    free : sequence of str
        Free parameter names.
    windows : sequence of Window
    sigma : mapping
        Channel -> noise level (:func:`noise_levels`).
    weights : mapping, optional
        Channel -> weight (default 1 each; 0 drops a channel).
    lower, upper : ndarray, optional
        Bounds (default :func:`default_bounds`).
    prior : float
        Weight of the pull toward the base values (>= 0).
    substeps : int, optional
        RK4 sub-steps per sample. Default: as :func:`workbench.data.replay.replay`
        chooses, by accuracy (:func:`workbench.dynamics.stepsize.substeps_by_accuracy`
        on all windows at the base values, ``step_tolerance``); the estimate is kept
        in :attr:`step_choice`.
    threads : int, optional
        Threads of the kernel.
    input_offsets : mapping, optional
        Input name -> half-width a of its bound: a constant offset b of that input
        in [-a, a] (input units) is estimated with the parameters; the plant is
        driven by the recorded input minus b (a recorded rudder angle that reads b
        more than the one acting: sensor offset, propeller asymmetry, a steady
        wind moment). Named ``<input>_offset``, after the free parameters.
    free_initial : mapping, optional
        State name (one of x, y, psi, u, v, r) -> half-width a: each window's initial
        value of that state is estimated within the recorded value +- a (instead of
        starting exactly from the recorded, noisy sample). Named
        ``<state>_initial_<window index>``, last; a prior pulls them to the record.
    chunk : int, optional
        Kernel steps per compiled call (default: the largest of 200, 150, ... 10 that
        divides the window length, else 100; the last chunk is then padded with
        zero-length steps, which change nothing).
    kernel : TrajectoryKernel, optional
        A kernel built before for a plant of the same model and fixed parameter
        values, with these free parameters, input offsets, sub-steps and chunk
        (reused: no building or loading of compiled code; checked for those).
    wrap_heading : bool
        Wrap heading differences to [-pi, pi) (records hold psi wrapped, the
        simulation does not). False for records whose heading is unwrapped
        (continuous): errors beyond half a turn then count in full, so a
        diverging candidate is not scored by the remainder of whole turns.
    step_tolerance : float
        Tolerance of the sub-step estimate when ``substeps`` is not given (1e-3).
    window_weights : sequence of float, optional
        One weight >= 0 per window multiplying its squared residuals (default 1 each),
        scaled to a mean of 1 so that the cost keeps its size (e.g.
        :func:`workbench.data.fit.regimes.regime_weights`: each manoeuvre regime
        carries the same share of the cost).

    Attributes
    ----------
    names : list of str
        The estimated quantities in theta order: ``free``, the input offsets, the
        initial states.
    """

    plant: Plant
    free: Sequence[str]
    windows: Sequence[Window]
    sigma: Mapping[str, float]
    weights: Mapping[str, float] | None = None
    lower: Array | None = None
    upper: Array | None = None
    prior: float = 1e-3
    substeps: int | None = None
    threads: int | None = None
    input_offsets: Mapping[str, float] | None = None
    free_initial: Mapping[str, float] | None = None
    chunk: int | None = None
    kernel: TrajectoryKernel | None = None
    wrap_heading: bool = True
    step_tolerance: float = STEP_TOLERANCE
    window_weights: Sequence[float] | None = None

    def __post_init__(self) -> None:
        if not self.windows:
            raise InputError("no windows to fit")
        if self.window_weights is None:
            ww = np.ones(len(self.windows))
        else:
            ww = np.asarray(self.window_weights, dtype=float)
            if ww.shape != (len(self.windows),) or not (np.all(np.isfinite(ww))
                                                       and np.all(ww >= 0) and ww.sum() > 0):
                raise InputError(f"window_weights: expected {len(self.windows)} finite weights "
                                 f">= 0, not all 0 (one per window), got shape {ww.shape}")
        #: per-window weights, mean 1
        self.ww = ww / ww.mean()
        self._sqrt_ww = np.sqrt(self.ww)
        if not self.free:
            raise InputError("no free parameters: give at least one --free pattern")
        check_number(self.prior, "prior")  # a bool or a string is refused, never converted
        if not (math.isfinite(self.prior) and self.prior >= 0):
            raise InputError(f"prior = {self.prior!r}: expected a finite number >= 0")
        w = {c: 1.0 for c in CHANNELS}
        for c, v in (self.weights or {}).items():
            if c not in w:
                raise InputError(f"weight for {c!r}: channels are {', '.join(CHANNELS)}")
            check_number(v, f"weight {c}")
            if not (math.isfinite(v) and v >= 0):
                raise InputError(f"weight {c} = {v!r}: expected a finite number >= 0")
            w[c] = float(v)
        idx = self.plant.nav_indices()
        for c in ("u", "v"):
            if c not in idx:
                w[c] = 0.0  # the plant has no such state: nothing to compare
        self.weights = w
        self.scale_c = np.array([w[c] / float(self.sigma[c]) for c in CHANNELS])
        self.nav_cols = [idx.get(c, -1) for c in CHANNELS]
        if self.lower is None or self.upper is None:
            self.lower, self.upper = default_bounds(self.plant, self.free)
        offsets = dict(self.input_offsets or {})
        initial = dict(self.free_initial or {})
        for what, table, allowed in (("input_offsets", offsets, self.plant.input_names),
                                     ("free_initial", initial, [c for c in CHANNELS
                                                                if c in idx])):
            for k, a in table.items():
                if k not in allowed:
                    raise InputError(f"{what}: {k!r} is not one of {', '.join(allowed)}")
                if not (math.isfinite(a) and a > 0):
                    raise InputError(f"{what}[{k!r}] = {a!r}: expected a half-width > 0")
        self.offset_names = list(offsets)
        self.initial_names = list(initial)
        self.initial_cols = [idx[c] for c in initial]
        nwin = len(self.windows)
        half = ([float(a) for a in offsets.values()]
                + [float(a) for _ in range(nwin) for a in initial.values()])
        self.names = (list(self.free) + [f"{k}_offset" for k in offsets]
                      + [f"{c}_initial_{i}" for i in range(nwin) for c in initial])
        self.lower = np.concatenate([np.asarray(self.lower, dtype=float)[:len(self.free)],
                                     -np.array(half)])
        self.upper = np.concatenate([np.asarray(self.upper, dtype=float)[:len(self.free)],
                                     np.array(half)])
        self.theta0 = np.concatenate([[self.plant.p[f] for f in self.free],
                                      np.zeros(len(half))]).astype(float)
        self.s = 0.5 * (self.upper - self.lower)
        n_steps = {win.inputs.shape[0] for win in self.windows}
        if len(n_steps) != 1:
            raise InputError(f"windows of different lengths {sorted(n_steps)} samples: "
                             "use one window duration")
        self.step_choice: StepChoice | None = None
        if self.substeps is None:
            # by accuracy: step doubling on the windows' own schedules at the base values
            self.step_choice, self.substeps, _ = substeps_by_accuracy(
                self.plant, np.array([win.x0 for win in self.windows]),
                np.array([win.inputs for win in self.windows]),
                np.array([win.h for win in self.windows]),
                np.array([win.disturbances for win in self.windows]), self.step_tolerance)
        n = n_steps.pop()
        chunk = self.chunk or next(
            (c for c in (200, 150, 120, 100, 60, 50, 40, 30, 20, 10) if n % c == 0), 100)
        if self.kernel is None:
            self.kernel = TrajectoryKernel(self.plant, self.free, substeps=self.substeps,
                                           chunk=chunk, threads=self.threads,
                                           input_offsets=self.offset_names)
        else:
            k = self.kernel
            if (k.plant.MODEL, k.free, k.input_offsets, k.substeps, k.chunk) != (
                    self.plant.MODEL, tuple(self.free), tuple(self.offset_names),
                    self.substeps, chunk):
                raise InputError(
                    f"kernel: built for {k.plant.MODEL} with free {list(k.free)}, offsets "
                    f"{list(k.input_offsets)}, substeps {k.substeps}, chunk {k.chunk}; the "
                    f"problem needs {self.plant.MODEL}, {list(self.free)}, "
                    f"{self.offset_names}, {self.substeps}, {chunk}")
        self.X0 = np.array([win.x0 for win in self.windows])
        self.U = np.array([win.inputs for win in self.windows])
        self.W = np.array([win.disturbances for win in self.windows])
        self.H = np.array([win.h for win in self.windows])
        self.T = np.array([win.target for win in self.windows])
        self.n_res = len(self.windows) * (n + 1) * int(np.count_nonzero(self.scale_c))

    # ---- coordinates
    def theta(self, z: Array) -> Array:
        """Parameters from normalised coordinates z = (theta - theta0)/s."""
        return self.theta0 + self.s * np.asarray(z, dtype=float)

    def z(self, theta: Array) -> Array:
        """Normalised coordinates of parameter values."""
        return (np.asarray(theta, dtype=float) - self.theta0) / self.s

    @property
    def z_bounds(self) -> tuple[Array, Array]:
        """Bounds in normalised coordinates."""
        return self.z(self.lower), self.z(self.upper)

    # ---- simulation and residuals
    def kernel_inputs(self, thetas: Array, windows: slice | None = None
                      ) -> tuple[Array, Array]:
        """Initial states and kernel parameters of windows for parameter sets.

        Parameters
        ----------
        thetas : ndarray, shape (P, len(names))
        windows : slice, optional
            Of the problem's windows (default all).

        Returns
        -------
        X0 : ndarray, shape (P * nW, nx)
            Recorded initial states, plus the estimated initial-state corrections.
        TH : ndarray, shape (P * nW, kernel.np)
            Free parameters and input offsets (candidate-major).
        """
        thetas = np.atleast_2d(np.asarray(thetas, dtype=float))
        sl = slice(None) if windows is None else windows
        X0w = self.X0[sl]
        nW, P = X0w.shape[0], thetas.shape[0]
        nf, no = len(self.free), len(self.offset_names)
        TH = np.repeat(thetas[:, :nf + no], nW, axis=0)
        X0 = np.concatenate([X0w] * P, axis=0)
        if self.initial_names:
            ni = len(self.initial_names)
            w0 = range(len(self.windows))[sl]
            cols = [nf + no + w * ni for w in w0]
            for j, col in enumerate(self.initial_cols):
                X0[:, col] += thetas[:, [c + j for c in cols]].reshape(-1)
        return X0, TH

    def predict(self, thetas: Array) -> Array:
        """Navigation states of every window for each parameter set.

        Parameters
        ----------
        thetas : ndarray, shape (P, np)

        Returns
        -------
        ndarray, shape (P, n_windows, N + 1, 6)
        """
        P, nW = thetas.shape[0], len(self.windows)
        rep = lambda a: np.concatenate([a] * P, axis=0)  # noqa: E731
        X0, TH = self.kernel_inputs(thetas)
        X = self.kernel.simulate(X0, rep(self.U), rep(self.H), rep(self.W), TH)
        return self.nav(X).reshape(P, nW, *X.shape[1:2], 6)

    def nav(self, X: Array) -> Array:
        """The (x, y, psi, u, v, r) columns of simulated states ``X`` (zeros where absent)."""
        out = np.zeros((*X.shape[:-1], 6))
        for j, col in enumerate(self.nav_cols):
            if col >= 0:
                out[..., j] = X[..., col]
        return out

    def residuals_of(self, nav: Array, target: Array) -> Array:
        """Weighted residuals (same shape as ``nav``), heading difference wrapped
        unless :attr:`wrap_heading` is False."""
        d = nav - target
        if self.wrap_heading:
            d[..., 2] = (d[..., 2] + math.pi) % (2 * math.pi) - math.pi
        return d * self.scale_c

    def data_cost(self, thetas: Array) -> Array:
        """Mean squared weighted residual of each parameter set (diverged: penalty)."""
        nav = self.predict(np.atleast_2d(thetas))
        r = self.residuals_of(nav, self.T[None]) * self._sqrt_ww[None, :, None, None]
        with np.errstate(over="ignore", invalid="ignore"):  # diverged: penalty below
            c = np.mean(r.reshape(r.shape[0], -1) ** 2, axis=1) * (6.0 / max(
                1, int(np.count_nonzero(self.scale_c))))
        c[~np.isfinite(c)] = _PENALTY
        return np.minimum(c, _PENALTY)

    def prior_cost(self, thetas: Array) -> Array:
        """prior * sum of squared normalised distances from the base."""
        z = (np.atleast_2d(thetas) - self.theta0) / self.s
        return self.prior * np.sum(z**2, axis=1)

    def cost(self, thetas: Array) -> Array:
        """Total cost of each parameter set, shape (P,)."""
        return self.data_cost(thetas) + self.prior_cost(thetas)

    def normal_equations(self, theta: Array, group: int = 32
                         ) -> tuple[float, Array, Array, int]:
        """Data part of the Gauss-Newton system at ``theta`` in normalised coordinates.

        Returns
        -------
        ssr : float
            Sum of squared weighted residuals (window weights included).
        JtJ : ndarray, shape (np, np)
        Jtr : ndarray, shape (np,)
        m : int
            Number of residuals.
        """
        npar = len(self.names)
        nf, no, ni = len(self.free), len(self.offset_names), len(self.initial_names)
        ng = nf + no  # parameters shared by all windows
        JtJ = np.zeros((npar, npar))
        Jtr = np.zeros(npar)
        ssr, m = 0.0, 0
        active = self.scale_c != 0
        for a in range(0, len(self.windows), group):
            sl = slice(a, a + group)
            X0, TH = self.kernel_inputs(theta, sl)
            B = X0.shape[0]
            s0 = None
            if ni:
                s0 = np.zeros((B, self.plant.nx, ni))
                for j, col in enumerate(self.initial_cols):
                    s0[:, col, j] = 1.0
            X, S = self.kernel.sensitivities(X0, self.U[sl], self.H[sl], self.W[sl], TH,
                                             initial=s0)
            nav = self.nav(X)
            r = self.residuals_of(nav, self.T[sl])[..., active]
            Sn = np.zeros((*S.shape[:-2], 6, ng + ni))
            for j, col in enumerate(self.nav_cols):
                if col >= 0:
                    Sn[..., j, :] = S[..., col, :]
            # d r / d z: shared columns, then each window's own initial-state columns
            sw = self._sqrt_ww[sl]
            J = ((Sn * self.scale_c[:, None])[..., active, :].reshape(B, -1, ng + ni)
                 * sw[:, None, None])
            rv = r.reshape(B, -1) * sw[:, None]
            if not (np.all(np.isfinite(J)) and np.all(np.isfinite(rv))):
                return math.inf, JtJ, Jtr, m
            for b in range(B):
                w = a + b
                cols = [*range(ng), *range(ng + w * ni, ng + (w + 1) * ni)]
                Jb = J[b] * self.s[cols]
                JtJ[np.ix_(cols, cols)] += Jb.T @ Jb
                Jtr[cols] += Jb.T @ rv[b]
            ssr += float(np.sum(rv**2))
            m += rv.size
        return ssr, JtJ, Jtr, m


# --------------------------------------------------------------------------- metrics
def window_errors(problem: FitProblem, theta: Array,
                  windows: Sequence[Window] | None = None) -> list[dict[str, Any]]:
    """Per-window final position error and RMS heading error at ``theta``.

    Parameters
    ----------
    problem : FitProblem
        Supplies the kernel and the channel layout.
    theta : ndarray
        Values of ``problem.names`` (free parameters, input offsets, initial states).
    windows : sequence of Window, optional
        Default: the problem's own windows (started from their estimated initial
        states when some are free); other windows start from their records.

    Returns
    -------
    list of dict
        ``record``, ``start_s``, ``duration_s``, ``final_position_error_m``,
        ``heading_error_rms_deg`` (as :func:`workbench.data.replay.replay` reports them),
        ``yaw_rate_error_rms_deg_s``.
    """
    own = windows is None or windows is problem.windows
    wins = list(problem.windows if own else windows)
    if not wins:
        return []
    # the problem's own windows start from their estimated initial states (if any are
    # free), other windows from their records
    X0, TH = problem.kernel_inputs(theta) if own else (np.array([w.x0 for w in wins]),
                                                       problem.kernel_inputs(theta, slice(0, 1))[1])
    X = problem.kernel.simulate(X0, np.array([w.inputs for w in wins]),
                                np.array([w.h for w in wins]),
                                np.array([w.disturbances for w in wins]),
                                np.tile(TH[0], (len(wins), 1)))
    nav = problem.nav(X)
    out = []
    for w, p in zip(wins, nav, strict=True):
        dpos = float(np.hypot(p[-1, 0] - w.target[-1, 0], p[-1, 1] - w.target[-1, 1]))
        dpsi = p[:, 2] - w.target[:, 2]
        if problem.wrap_heading:
            dpsi = (dpsi + math.pi) % (2 * math.pi) - math.pi
        dr = p[:, 5] - w.target[:, 5]
        out.append({"record": w.record, "start_s": w.start_s, "duration_s": w.duration_s,
                    "final_position_error_m": dpos if math.isfinite(dpos) else math.inf,
                    "heading_error_rms_deg": math.degrees(float(np.sqrt(np.mean(dpsi**2)))),
                    "yaw_rate_error_rms_deg_s": math.degrees(float(np.sqrt(np.mean(dr**2))))})
    return out


# --------------------------------------------------------------------------- result
@dataclass
class FitResult:
    """Outcome of :func:`fit`.

    Attributes
    ----------
    ship : str
        Base ship name.
    free : list of str
    base, theta : ndarray
        Base and fitted values of the free parameters.
    lower, upper : ndarray
        Bounds used.
    standard_errors : ndarray
        Gauss-Newton standard errors (inf where the data do not determine a
        combination the parameter takes part in).
    correlations : ndarray, shape (np, np)
    cost_before, cost_after : float
        Total cost at the base and at the result.
    train, validation : list of dict
        Per-window errors: ``record``, ``start_s``, ``duration_s``,
        ``final_position_error_m``, ``heading_error_rms_deg``, ``before`` (the
        same two errors of the base).
    history : list of dict
        Stage, iteration and cost.
    settings : dict
        Method, windows, weights, noise levels, prior, seeds.
    """

    ship: str
    free: list[str]
    base: Array
    theta: Array
    lower: Array
    upper: Array
    standard_errors: Array
    correlations: Array
    cost_before: float
    cost_after: float
    train: list[dict[str, Any]]
    validation: list[dict[str, Any]]
    history: list[dict[str, Any]]
    settings: dict[str, Any]

    @property
    def parameters(self) -> dict[str, float]:
        """Fitted free parameters by name (input offsets, ``<input>_offset``, included)."""
        return {n: float(v) for n, v in zip(self.free, self.theta, strict=True)}

    @property
    def plant_parameters(self) -> dict[str, float]:
        """Fitted parameters of the plant (without the input offsets)."""
        off = {f"{k}_offset" for k in self.settings.get("input_offsets", {})}
        return {n: v for n, v in self.parameters.items() if n not in off}

    def poorly_determined(self) -> dict[str, str]:
        """Parameters the data do not determine, with the reason."""
        out = {}
        for i, n in enumerate(self.free):
            se = self.standard_errors[i]
            ref = max(abs(self.theta[i]), abs(self.base[i]))  # a fit may end at 0
            rel = se / ref if ref > 0 else math.inf
            others = [(abs(self.correlations[i, j]), self.free[j])
                      for j in range(len(self.free)) if j != i]
            cmax = max(others, default=(0.0, ""))
            if not math.isfinite(se) or rel > POORLY_DETERMINED_REL_SE:
                out[n] = f"relative standard error {rel:.3g} > {POORLY_DETERMINED_REL_SE}"
            elif cmax[0] > HIGH_CORRELATION:
                out[n] = f"correlation {cmax[0]:.3f} with {cmax[1]} > {HIGH_CORRELATION}"
        return out

    def at_bounds(self, rel: float = 1e-6) -> list[str]:
        """Free parameters that ended on a bound (the bound, not the data, limits them;
        their standard errors then describe a constrained estimate)."""
        width = self.upper - self.lower
        return [n for n, v, a, b, w in zip(self.free, self.theta, self.lower, self.upper, width,
                                           strict=True)
                if v - a <= rel * w or b - v <= rel * w]

    def summary(self, split: str) -> dict[str, float]:
        """Sums over the windows of ``split`` ("train" or "validation"), before and after."""
        rows = self.train if split == "train" else self.validation
        return {
            "windows": len(rows),
            "final_position_error_sum_m_before": float(sum(
                r["before"]["final_position_error_m"] for r in rows)),
            "final_position_error_sum_m_after": float(sum(
                r["final_position_error_m"] for r in rows)),
        }

    def to_json(self) -> dict[str, Any]:
        """The CLI document."""
        return {
            "ship": self.ship,
            "parameters": self.parameters,
            "standard_errors": {n: float(s) for n, s in zip(self.free, self.standard_errors,
                                                            strict=True)},
            "base_parameters": {n: float(v) for n, v in zip(self.free, self.base, strict=True)},
            "bounds": {n: [float(a), float(b)] for n, a, b in zip(self.free, self.lower,
                                                                  self.upper, strict=True)},
            "correlations": {"names": self.free, "matrix": self.correlations},
            "poorly_determined": self.poorly_determined(),
            "at_bounds": self.at_bounds(),
            "train": self.train,
            "validation": self.validation,
            "train_summary": self.summary("train"),
            "validation_summary": self.summary("validation"),
            "cost_before": self.cost_before,
            "cost_after": self.cost_after,
            "history": self.history,
            "settings": self.settings,
        }
