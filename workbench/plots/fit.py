"""Figures of a parameter fit: per-window errors, correlations, one window's prediction.

Each function returns a :class:`matplotlib.figure.Figure` and writes it only when
given a path (the figure is then closed).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["plot_window_errors", "plot_correlations", "plot_fit_window"]


def _finish(fig: Any, path: str | Path | None) -> Any:
    if path is not None:
        from workbench.plots.common import save_figure

        save_figure(fig, path)
    return fig


def plot_window_errors(result: Any, path: str | Path | None = None) -> Any:
    """Final position error of every window before and after the fit.

    Parameters
    ----------
    result : workbench.data.fit.FitResult
    path : str or Path, optional
        Image file to write.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per split (train, validation), windows in order, errors in m.
    """
    import matplotlib.pyplot as plt

    splits = [(s, getattr(result, s)) for s in ("train", "validation") if getattr(result, s)]
    fig, axes = plt.subplots(len(splits) or 1, 1, figsize=(11, 3.2 * max(1, len(splits))),
                             squeeze=False)
    for ax, (name, rows) in zip(axes[:, 0], splits, strict=False):
        k = np.arange(len(rows))
        before = [r["before"]["final_position_error_m"] for r in rows]
        after = [r["final_position_error_m"] for r in rows]
        ax.bar(k - 0.2, before, 0.4, label=f"{result.ship} (sum {sum(before):.3g} m)",
               color="0.6")
        ax.bar(k + 0.2, after, 0.4, label=f"fitted (sum {sum(after):.3g} m)", color="C0")
        ax.set_ylabel("final position error [m]")
        ax.set_title(f"{name}: {len(rows)} windows of {rows[0]['duration_s']:.0f} s")
        recs = [r["record"] for r in rows]
        edges = [i for i in range(1, len(recs)) if recs[i] != recs[i - 1]]
        for e in edges:
            ax.axvline(e - 0.5, color="0.85", lw=0.8)
        ax.set_xlabel("window (grouped by record)")
        ax.legend(loc="upper right")
    return _finish(fig, path)


def plot_correlations(result: Any, path: str | Path | None = None) -> Any:
    """Correlation matrix of the fitted parameters (Gauss-Newton covariance).

    Parameters
    ----------
    result : workbench.data.fit.FitResult
    path : str or Path, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    n = len(result.free)
    fig, ax = plt.subplots(figsize=(1.2 + 0.35 * n, 0.8 + 0.35 * n))
    im = ax.imshow(result.correlations, vmin=-1, vmax=1, cmap="RdBu_r")
    ax.set_xticks(range(n), result.free, rotation=90)
    ax.set_yticks(range(n), result.free)
    fig.colorbar(im, ax=ax, label="correlation")
    ax.set_title("parameter correlations")
    return _finish(fig, path)


def plot_fit_window(problem: Any, theta_before: Any, theta_after: Any, index: int = 0,
                    path: str | Path | None = None) -> Any:
    """Track of one window: record, base prediction and fitted prediction.

    Parameters
    ----------
    problem : workbench.data.fit.FitProblem
    theta_before, theta_after : array_like
        Free parameter values of the base and of the fit.
    index : int
        Window index in ``problem.windows``.
    path : str or Path, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    w = problem.windows[index]
    nav = problem.predict(np.array([theta_before, theta_after], dtype=float))[:, index]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.5))
    a1.plot(w.target[:, 1], w.target[:, 0], "k", label="record")
    a1.plot(nav[0, :, 1], nav[0, :, 0], "0.5", ls="--", label="base")
    a1.plot(nav[1, :, 1], nav[1, :, 0], "C0", label="fitted")
    a1.set_xlabel("east y [m]")
    a1.set_ylabel("north x [m]")
    a1.set_aspect("equal", adjustable="datalim")
    a1.legend()
    a1.set_title(f"{w.record} from {w.start_s:.0f} s")
    t = w.start_s + np.concatenate([[0.0], np.cumsum(w.h)])
    a2.plot(t, np.degrees(np.unwrap(w.target[:, 2])), "k", label="record")
    a2.plot(t, np.degrees(np.unwrap(nav[0, :, 2])), "0.5", ls="--", label="base")
    a2.plot(t, np.degrees(np.unwrap(nav[1, :, 2])), "C0", label="fitted")
    a2.set_xlabel("t [s]")
    a2.set_ylabel("heading [deg]")
    return _finish(fig, path)
