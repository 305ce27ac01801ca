"""Summary plots of a campaign: metric distributions, track envelope, the worst run.

matplotlib is imported inside the functions with the Agg backend (via
:func:`workbench.plots.common.new_figure`). The inputs are the run records of
:func:`workbench.campaign.runner.run_campaign` (each with a down-sampled ``track``:
``t`` s, ``x`` north m, ``y`` east m, ``psi`` rad) and its summary. The worst run
is simulated again (runs are deterministic in variant and seed) through
:func:`workbench.sim.engine.run` with its own plots.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["plot_distributions", "plot_track_envelope", "plot_worst_run", "plot_campaign",
           "worst_record", "headline_metric"]


def _numeric_metrics(summary: Mapping[str, Any]) -> list[str]:
    return [m for m, s in summary.items() if s.get("n")]


def plot_distributions(records: Sequence[Mapping[str, Any]], summary: Mapping[str, Any],
                       path: str | os.PathLike[str]) -> Path:
    """One histogram per metric, with the mean, p95 and worst value marked.

    Parameters
    ----------
    records : sequence of dict
        Run records (``metrics``, ``status``).
    summary : mapping
        :func:`workbench.campaign.runner.summarize` of the records.
    path : path
        PNG file to write.

    Returns
    -------
    Path
        The file written.
    """
    from workbench.plots.common import new_figure, save_figure

    names = _numeric_metrics(summary)
    n = max(1, len(names))
    cols = min(3, n)
    rows = math.ceil(n / cols)
    fig, axes = new_figure(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    for ax in axes.flat[len(names):]:
        ax.set_visible(False)
    for ax, name in zip(axes.flat, names, strict=False):
        s = summary[name]
        vals = [r["metrics"][name] for r in records
                if r.get("status") != "error" and isinstance((r.get("metrics") or {}).get(name),
                                                              int | float)]
        if s["kind"] == "bool":
            k_true = sum(bool(v) for v in vals)
            ax.bar(["false", "true"], [len(vals) - k_true, k_true], color=["C3", "C2"])
            ax.set_ylabel("runs")
        else:
            arr = np.asarray(vals, dtype=float)
            ax.hist(arr, bins=min(30, max(5, int(math.sqrt(arr.size)) + 1)), color="C0",
                    alpha=0.75)
            ax.axvline(s["mean"], color="k", lw=1, label=f"mean {s['mean']:.3g}")
            ax.axvline(s["p95"], color="C1", lw=1, ls="--", label=f"p95 {s['p95']:.3g}")
            ax.axvline(s["worst"]["value"], color="C3", lw=1, ls=":",
                       label=f"worst {s['worst']['value']:.3g} (seed {s['worst']['seed']})")
            ax.legend(fontsize=7)
            ax.set_ylabel("runs")
        ax.set_title(f"{name} (n = {s['n']})", fontsize=9)
    return save_figure(fig, path)


def headline_metric(summary: Mapping[str, Any]) -> str | None:
    """The metric that speaks for a campaign: the first numeric one with ``error``
    in its name, else with ``rms``, else the first numeric, else the first (None
    for an empty summary).

    Parameters
    ----------
    summary : mapping
        :func:`workbench.campaign.runner.summarize` output.
    """
    names = _numeric_metrics(summary)
    numeric = [m for m in names if summary[m].get("kind") == "number"]
    errors = [m for m in numeric if "error" in m]
    rms = [m for m in numeric if "rms" in m]
    pick = errors or rms or numeric or names
    return pick[0] if pick else None


def worst_record(records: Sequence[Mapping[str, Any]], summary: Mapping[str, Any],
                 metric: str | None = None) -> Mapping[str, Any] | None:
    """The record that is worst in ``metric`` (default: :func:`headline_metric`).

    Parameters
    ----------
    records : sequence of dict
        Run records.
    summary : mapping
        Their summary.
    metric : str, optional
        Metric that decides (default :func:`headline_metric`); an error run (if
        any) is the worst when no metric is summarised.
    """
    from plants.errors import InputError

    if metric is None:
        metric = headline_metric(summary)
        if metric is None:
            return next((r for r in records if r.get("status") == "error"), None)
    if metric not in summary:
        raise InputError(f"worst metric {metric!r}: not in the summary ({', '.join(summary)})")
    rid = summary[metric]["worst"]["run_id"]
    return next((r for r in records if r.get("run_id") == rid), None)


def plot_track_envelope(records: Sequence[Mapping[str, Any]], path: str | os.PathLike[str],
                        worst: Mapping[str, Any] | None = None) -> Path | None:
    """Every run's track (east right, north up), the worst one highlighted; the
    min-max and 5-95 % bands of the deviation from the median track (north,
    east) and of the heading over time.

    Parameters
    ----------
    records : sequence of dict
        Run records with ``track`` (runs without one are left out).
    path : path
        PNG file to write.
    worst : dict, optional
        Record to highlight.

    Returns
    -------
    Path or None
        The file, or None when no record has a track.
    """
    from workbench.plots.common import new_figure, save_figure

    tracks = [r for r in records if r.get("track")]
    if not tracks:
        return None
    t_ref = np.asarray(tracks[0]["track"]["t"], dtype=float)
    fig, axes = new_figure(1, 3, figsize=(16, 5.2))
    ax, axd, axh = axes
    grid: dict[str, list[np.ndarray]] = {k: [] for k in ("x", "y", "psi")}
    for r in tracks:
        tr = r["track"]
        t = np.asarray(tr["t"], dtype=float)
        ax.plot(tr["y"], tr["x"], color="0.6", lw=0.6, alpha=0.5)
        for k in grid:
            v = np.asarray(tr[k], dtype=float)
            if k == "psi":
                v = np.unwrap(v)
            grid[k].append(np.interp(t_ref, t, v, right=np.nan))
    if worst is not None and worst.get("track"):
        w = worst["track"]
        ax.plot(w["y"], w["x"], color="C3", lw=1.6,
                label=f"worst: seed {worst.get('seed')} {worst.get('variant') or ''}")
        ax.legend(fontsize=8)
    ax.set_xlabel("east y [m]")
    ax.set_ylabel("north x [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"tracks of {len(tracks)} runs")
    arrays = {k: np.asarray(v) for k, v in grid.items()}
    with np.errstate(all="ignore"):
        for k, color, label in (("x", "C0", "north x"), ("y", "C1", "east y")):
            a = arrays[k]
            _bands(axd, t_ref, a - np.nanmedian(a, axis=0), color, label)
    axd.set_xlabel("t [s]")
    axd.set_ylabel("deviation from the median track [m]")
    axd.legend(fontsize=8)
    axd.set_title("position envelope: min-max, 5-95 %, median")
    _bands(axh, t_ref, np.degrees(arrays["psi"]), "C2", "heading")
    axh.set_xlabel("t [s]")
    axh.set_ylabel("heading (unwrapped) [deg]")
    axh.set_title("heading envelope")
    return save_figure(fig, path)


def _bands(ax: Any, t: np.ndarray, a: np.ndarray, color: str, label: str) -> None:
    with np.errstate(all="ignore"):
        lo, hi = np.nanmin(a, axis=0), np.nanmax(a, axis=0)
        p5, p50, p95 = np.nanpercentile(a, [5, 50, 95], axis=0)
    ax.fill_between(t, lo, hi, color=color, alpha=0.15, lw=0)
    ax.fill_between(t, p5, p95, color=color, alpha=0.35, lw=0)
    ax.plot(t, p50, color=color, lw=1.0, label=label)


def plot_worst_run(scenario: Any, record: Mapping[str, Any],
                   out_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """Simulate the worst run again with the engine's plots into ``out_dir``.

    Parameters
    ----------
    scenario : Scenario or str
        The campaign's scenario (the record's variant is applied to it).
    record : mapping
        The worst run's record (``seed``, ``variant``).
    out_dir : path
        Directory for the engine's output.

    Returns
    -------
    dict
        ``out_dir``, ``seed``, ``variant``, ``metrics`` of the re-run, and
        ``identical`` (its metrics equal the stored ones: the run is
        deterministic).
    """
    from workbench.campaign.runner import _clean_metrics, _scenario_of
    from workbench.sim.engine import run as engine_run

    scen = _scenario_of(scenario)
    if record.get("variant"):
        scen = scen.with_overrides(dict(record["variant"]))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res = engine_run(scen, seed=int(record["seed"]), out_dir=out, plot=True)
    metrics = _clean_metrics(res.metrics)
    return {"out_dir": str(out), "seed": record["seed"], "variant": record.get("variant"),
            "metrics": metrics, "identical": metrics == record.get("metrics")}


def plot_campaign(records: Sequence[Mapping[str, Any]], summary: Mapping[str, Any],
                  out_dir: str | os.PathLike[str], scenario: Any = None,
                  worst_metric: str | None = None) -> dict[str, Path]:
    """All summary plots of a campaign into ``out_dir``.

    Parameters
    ----------
    records : sequence of dict
        Run records.
    summary : mapping
        Their summary.
    out_dir : path
        Directory (created).
    scenario : Scenario or str, optional
        Needed to re-run the worst run with the engine's plots.
    worst_metric : str, optional
        Metric that picks the worst run (default: :func:`headline_metric`).

    Returns
    -------
    dict
        ``distributions``, ``envelope`` and ``worst`` (directory) paths written.
    """
    out = Path(out_dir)
    paths: dict[str, Path] = {}
    paths["distributions"] = plot_distributions(records, summary, out / "distributions.png")
    worst = worst_record(records, summary, worst_metric)
    env = plot_track_envelope(records, out / "envelope.png", worst)
    if env is not None:
        paths["envelope"] = env
    if scenario is not None and worst is not None and worst.get("status") != "error":
        plot_worst_run(scenario, worst, out / "worst")
        paths["worst"] = out / "worst"
    return paths
