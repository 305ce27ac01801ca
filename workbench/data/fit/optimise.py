"""The optimisers of a fit: the checkpoint, CMA-ES, Gauss-Newton, the uncertainty, :func:`fit`.

Part of :mod:`workbench.data.fit` (the method is described there).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from plants.core import Plant, check_plant
from plants.errors import InputError
from workbench.data.checkpoint import (
    FitCheckpoint,
    check_best,
    check_not_worse,
    record_digest,
    replay_generations,
)
from workbench.data.fit.problem import FitProblem, FitResult, default_bounds, window_errors
from workbench.data.fit.regimes import regime_of, regime_weights
from workbench.data.fit.uncertainty import standard_errors
from workbench.data.fit.windows import Array, Window, check_disjoint, make_windows, noise_levels
from workbench.data.record_checks import check_is_record, check_record
from workbench.data.records import Record


# --------------------------------------------------------------------------- stages
def _cmaes(problem: FitProblem, z0: Array, sigma0: float, popsize: int, generations: int,
           seed: int, ck: FitCheckpoint, state: dict[str, Any], history: list[dict[str, Any]],
           progress: bool) -> Array:
    import cma
    from tqdm.auto import tqdm

    lo, hi = problem.z_bounds
    es = state.get("es")
    if es is None:
        es = cma.CMAEvolutionStrategy(np.clip(z0, lo, hi), sigma0, {
            "bounds": [lo.tolist(), hi.tolist()], "popsize": popsize, "seed": seed,
            "verbose": -9, "maxiter": generations})
        state["generation"] = replay_generations(es, state, ck.path)
    else:
        es.opts.set({"maxiter": generations})  # a resumed run may ask for more
    best_z = np.asarray(state.get("best_z", z0), dtype=float)
    best_f = float(problem.cost(problem.theta(best_z)[None])[0])
    check_best(state, best_f, ck.path)
    bar = tqdm(total=generations, initial=state["generation"], desc="CMA-ES",
               disable=not progress, leave=False)
    while state["generation"] < generations and not es.stop():
        Z = np.array(es.ask())
        f = problem.cost(problem.theta(Z))
        es.tell(list(Z), f.tolist())
        state.setdefault("generations_run", []).append([Z.tolist(), f.tolist()])
        k = int(np.argmin(f))
        if f[k] < best_f:
            best_f, best_z = float(f[k]), Z[k].copy()
        state["generation"] += 1
        history.append({"stage": "cmaes", "iteration": state["generation"], "cost": best_f,
                        "sigma": float(es.sigma)})
        state.update(es=es, best_z=best_z, best_f=best_f, history=history)
        ck.save(state)
        bar.update(1)
        bar.set_postfix(cost=f"{best_f:.4g}")
    bar.close()
    return best_z


def _gauss_newton(problem: FitProblem, z: Array, iterations: int, ck: FitCheckpoint,
                  state: dict[str, Any], history: list[dict[str, Any]], progress: bool
                  ) -> tuple[Array, Array, float, int]:
    from tqdm.auto import tqdm

    lo, hi = problem.z_bounds
    npar = z.size
    prior = problem.prior
    # cost = ssr/m * 6/nc + prior |z|^2: GN model scaled consistently
    nc = int(np.count_nonzero(problem.scale_c))
    mu = float(state.get("mu", 1e-2))
    it0 = int(state.get("gn_iteration", 0))
    ssr, JtJ, Jtr, m = problem.normal_equations(problem.theta(z))
    c = 6.0 / (nc * max(m, 1))
    f = ssr * c + prior * float(z @ z)
    bar = tqdm(total=iterations, initial=it0, desc="Gauss-Newton", disable=not progress,
               leave=False)
    for it in range(it0, iterations):
        g = c * Jtr + prior * z
        H = c * JtJ + prior * np.eye(npar)
        improved = False
        for _ in range(12):
            A = H + mu * np.diag(np.maximum(np.diag(H), 1e-12))
            try:
                dz = -np.linalg.solve(A, g)
            except np.linalg.LinAlgError:
                dz = -np.linalg.lstsq(A, g, rcond=None)[0]
            zn = np.clip(z + dz, lo, hi)
            fn = float(problem.cost(problem.theta(zn)[None])[0])
            if fn < f:
                z, f = zn, fn
                mu = max(mu / 3.0, 1e-7)
                improved = True
                break
            mu *= 4.0
        history.append({"stage": "gauss-newton", "iteration": it + 1, "cost": f, "mu": mu})
        state.update(gn_z=z, gn_iteration=it + 1, mu=mu, history=history)
        ck.save(state)
        bar.update(1)
        bar.set_postfix(cost=f"{f:.4g}")
        if not improved:
            break
        ssr, JtJ, Jtr, m = problem.normal_equations(problem.theta(z))
        if np.max(np.abs(dz)) < 1e-6:
            break
    bar.close()
    return z, JtJ, ssr, m


def _uncertainty(problem: FitProblem, JtJ: Array, ssr: float, m: int
                 ) -> tuple[Array, Array]:
    """Standard errors (parameter units) and correlations from J^T J in z coordinates."""
    return standard_errors(JtJ, ssr, m, problem.s)


@dataclass
class Solution:
    """Outcome of :func:`solve`.

    Attributes
    ----------
    theta : ndarray
        Estimates of ``problem.names``.
    standard_errors : ndarray
        Their standard errors (:func:`workbench.data.fit.uncertainty.standard_errors`).
    correlations : ndarray
    ssr : float
        Sum of squared weighted residuals at ``theta``.
    m : int
        Number of residuals.
    cost : float
        Total cost (:meth:`FitProblem.cost`) at ``theta``.
    history : list of dict
    resumed : bool
        Whether the run continued from a checkpoint.
    """

    theta: Array
    standard_errors: Array
    correlations: Array
    ssr: float
    m: int
    cost: float
    history: list[dict[str, Any]]
    resumed: bool = False


def solve(problem: FitProblem, method: str = "both", popsize: int = 16,
          generations: int = 60, sigma0: float = 0.3, iterations: int = 10, seed: int = 1,
          checkpoint: str | os.PathLike[str] | None = None, key: str = "",
          progress: bool = False, callback: Callable[[dict[str, Any]], None] | None = None
          ) -> Solution:
    """Minimise a problem's cost from its base values: CMA-ES, Gauss-Newton or both.

    The stages of :func:`fit` on any :class:`FitProblem`, e.g. one built on one
    window of a single record (the response models of :mod:`workbench.data.identify`).

    Parameters
    ----------
    problem : FitProblem
        Started from its base values (z = 0).
    method : {"cmaes", "gauss-newton", "both"}
    popsize, generations : int
        CMA-ES population and number of generations.
    sigma0 : float
        CMA-ES initial step in normalised coordinates.
    iterations : int
        Gauss-Newton iterations at most.
    seed : int
        CMA-ES seed.
    checkpoint : path, optional
        Checkpoint file, resumed when its ``key`` matches.
    key : str
        Identity of the settings in the checkpoint (another key starts afresh).
    progress : bool
        Show progress bars.
    callback : callable, optional
        Called with each history entry.

    Returns
    -------
    Solution
    """
    ck = FitCheckpoint(Path(checkpoint) if checkpoint else None, key)
    state = ck.load() or {}
    resumed = bool(state)
    history: list[dict[str, Any]] = list(state.get("history", []))

    class _Hist(list):  # forwards each new entry to the callback
        def append(self, item: Any) -> None:
            super().append(item)
            if callback is not None:
                callback(item)

    hist = _Hist(history)
    z = np.zeros(len(problem.names))
    if method in ("cmaes", "both"):
        z = np.asarray(state["gn_z"]) if "gn_z" in state else _cmaes(
            problem, z, sigma0, popsize, generations, seed, ck, state, hist, progress)
    if method in ("gauss-newton", "both"):
        z = np.asarray(state.get("gn_z", z), dtype=float)
        z, JtJ, ssr, m = _gauss_newton(problem, z, iterations, ck, state, hist, progress)
    else:
        ssr, JtJ, _, m = problem.normal_equations(problem.theta(z))
    theta = problem.theta(z)
    if math.isfinite(ssr):
        se, corr = _uncertainty(problem, JtJ, ssr, m)
    else:  # the simulation diverged at theta: nothing is determined
        se, corr = np.full(z.size, math.inf), np.full((z.size, z.size), math.nan)
    return Solution(theta, se, corr, float(ssr), int(m),
                    float(problem.cost(theta[None])[0]), list(hist), resumed)


def fit(
    plant: Plant,
    free: Sequence[str],
    train: Sequence[Record],
    validation: Sequence[Record] = (),
    method: str = "both",
    duration: float = 60.0,
    stride: float | None = None,
    max_windows_per_record: int | None = None,
    weights: Mapping[str, float] | None = None,
    prior: float = 1e-3,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    spread: float = 1.0,
    popsize: int = 16,
    generations: int = 60,
    sigma0: float = 0.3,
    iterations: int = 10,
    seed: int = 1,
    substeps: int | None = None,
    threads: int | None = None,
    checkpoint: str | os.PathLike[str] | None = None,
    progress: bool = False,
    callback: Callable[[dict[str, Any]], None] | None = None,
    input_offsets: Mapping[str, float] | None = None,
    validation_stride: float | None = None,
    window_weighting: str = "equal",
) -> FitResult:
    """Fit free parameters of a plant to free-running records.

    Parameters
    ----------
    plant : Plant
        Base ship (start values, prior centre and every fixed parameter).
    free : sequence of str
        Names of the parameters to estimate (see :func:`free_parameters`).
    train : sequence of Record
        Records the fit uses.
    validation : sequence of Record
        Records only scored (never seen by the fit); must not overlap ``train``.
    method : {"cmaes", "gauss-newton", "both"}
        Global stage, local stage, or the global then the local stage.
    duration : float
        Window length, s.
    stride : float, optional
        Spacing of window starts, s (default ``duration``).
    max_windows_per_record : int, optional
        Cap of training windows per record (validation always uses all windows).
    weights : mapping, optional
        Channel weights (x, y, psi, u, v, r; default 1).
    prior : float
        Weight of the pull toward the base (>= 0).
    bounds : mapping, optional
        Name -> (low, high) overriding :func:`default_bounds`.
    spread : float
        Relative half-width of the default bounds around the base.
    popsize, generations : int
        CMA-ES population and number of generations.
    sigma0 : float
        CMA-ES initial step in normalised coordinates (bounds are about +-1).
    iterations : int
        Gauss-Newton iterations at most.
    seed : int
        CMA-ES seed (same inputs, same result).
    substeps : int, optional
        RK4 sub-steps per record sample (default as replay).
    threads : int, optional
        Kernel threads.
    checkpoint : path, optional
        Checkpoint file; an existing one with the same settings is resumed.
    progress : bool
        Show progress bars (tqdm).
    callback : callable, optional
        Called with each history entry (stage, iteration, cost).
    input_offsets : mapping, optional
        Input name -> half-width of the bound of its constant offset, estimated with
        the parameters (see :class:`FitProblem`; e.g. ``{"delta": 0.05}`` for a
        rudder-angle sensor offset). Reported as ``<input>_offset`` among the
        result's ``free`` names; not written into the ship's parameters.
    validation_stride : float, optional
        Spacing of the validation window starts, s (default ``duration``: back to
        back; a shorter stride scores overlapping windows, every start of the
        validation records at that spacing).
    window_weighting : {"equal", "regime"}
        ``"equal"``: every training window weighs the same; ``"regime"``: each
        manoeuvre regime of the FRT-DS-ESSO record names carries the same share of
        the cost (:func:`workbench.data.fit.regimes.regime_weights`).

    Every window's rudder and propeller are clipped to the ship's limits as replay
    clips them (:func:`workbench.data.record_checks.clip_inputs`); the counts are in
    ``settings["clipped_samples"]`` and in each window's row.

    Returns
    -------
    FitResult

    Raises
    ------
    InputError
        Bad method, counts or options, overlapping records, unknown parameters.
    """
    if method not in ("cmaes", "gauss-newton", "both"):
        raise InputError(f"method = {method!r}: expected cmaes, gauss-newton or both")
    for name, v in (("popsize", popsize), ("generations", generations),
                    ("iterations", iterations)):
        if int(v) != v or v < (2 if name == "popsize" else 1):
            raise InputError(f"{name} = {v!r}: expected an integer >= "
                             f"{2 if name == 'popsize' else 1}")
    if not (math.isfinite(sigma0) and sigma0 > 0):
        raise InputError(f"sigma0 = {sigma0!r}: expected a finite number > 0")
    if window_weighting not in ("equal", "regime"):
        raise InputError(f"window_weighting = {window_weighting!r}: expected equal or regime")
    check_plant(plant)
    if isinstance(free, str | bytes):
        raise InputError(f"free = {free!r}: expected a list of parameter names")
    for arg, recs in (("train", train), ("validation", validation)):
        if isinstance(recs, str | bytes | os.PathLike | Record):
            raise InputError(f"{arg} = {recs!r:.60}: expected a list of Records "
                             "(workbench.read_records(paths))")
        for rec in recs:
            check_is_record(rec, f"{arg} item")
    check_disjoint(train, validation)
    for rec in (*train, *validation):
        check_record(rec, plant)
    free = list(free)
    missing = [f for f in free if f not in plant.PARAMETERS]
    if missing:
        raise InputError(f"free parameters {missing} are not parameters of {plant.name}")
    lower, upper = default_bounds(plant, free, spread, bounds)
    wins = make_windows(plant, train, duration, stride, max_windows_per_record)
    vstride = duration if validation_stride is None else float(validation_stride)
    vwins = make_windows(plant, validation, duration, vstride) if validation else []
    sigma = noise_levels(train)
    rw = regime_weights([w.record for w in wins]) if window_weighting == "regime" else {}
    problem = FitProblem(plant, free, wins, sigma, weights, lower, upper, prior, substeps,
                         threads, input_offsets=input_offsets,
                         window_weights=[rw[regime_of(w.record)] for w in wins] if rw
                         else None)
    settings = {
        "method": method, "window_duration_s": duration,
        "window_stride_s": duration if stride is None else stride,
        "max_windows_per_record": max_windows_per_record,
        "train_records": sorted({w.record for w in wins}),
        "validation_records": sorted({w.record for w in vwins}),
        "train_windows": len(wins), "validation_windows": len(vwins),
        "validation_window_stride_s": vstride, "window_weighting": window_weighting,
        **({"regime_weights": rw} if rw else {}),
        "clipped_samples": {"train": sum(sum(w.clipped.values()) for w in wins),
                            "validation": sum(sum(w.clipped.values()) for w in vwins)},
        "input_policy": "rudder and propeller clipped to the ship's limits as replay clips "
                        "them (refused beyond twice the limit)",
        "weights": dict(problem.weights or {}), "noise_sigma": sigma, "prior": prior,
        "spread": spread, "popsize": popsize, "generations": generations, "sigma0": sigma0,
        "gauss_newton_iterations": iterations, "seed": seed,
        **({"input_offsets": dict(input_offsets)} if input_offsets else {}),
        "substeps": problem.substeps, "cost": "mean squared noise-weighted residual "
        "(x, y, psi, u, v, r) over windows and samples + prior |(theta - base)/s|^2",
    }
    resumable = {k: v for k, v in settings.items()
                 if k not in ("generations", "gauss_newton_iterations")}
    key = hashlib.sha256(json.dumps(
        {**resumable, "ship": plant.name, "free": problem.names,
         "base": problem.theta0.tolist(),
         "lower": problem.lower.tolist(), "upper": problem.upper.tolist(),
         "starts": [[w.record, w.start_s] for w in wins],
         "contents": [record_digest(r) for r in (*train, *validation)]},
        sort_keys=True, default=str).encode()).hexdigest()[:16]
    if problem.step_choice is not None:  # reported, not part of the checkpoint key
        settings.update({"h_s": problem.step_choice.h, "step_source": "step doubling",
                         **problem.step_choice.report()})
    theta0 = problem.theta0
    cost_before = float(problem.cost(theta0[None])[0])
    sol = solve(problem, method, popsize, generations, sigma0, iterations, seed, checkpoint,
                key, progress, callback)
    theta, cost_after, se, corr = sol.theta, sol.cost, sol.standard_errors, sol.correlations
    check_not_worse(cost_before, cost_after, sol.resumed)

    def rows(windows: Sequence[Window]) -> list[dict[str, Any]]:
        before = window_errors(problem, theta0, windows)
        after = window_errors(problem, theta, windows)
        return [{**a, "clipped_samples": sum(w.clipped.values()),
                 "before": {k: b[k] for k in ("final_position_error_m",
                                              "heading_error_rms_deg")}}
                for a, b, w in zip(after, before, windows, strict=True)]

    return FitResult(plant.name, problem.names, theta0, theta, problem.lower, problem.upper,
                     se, corr, cost_before, cost_after, rows(wins), rows(vwins), sol.history,
                     settings)


