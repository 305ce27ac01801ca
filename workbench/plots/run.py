"""Plots of a closed-loop run: track with scaled ship outlines, time histories.

Uses :func:`workbench.plots.common.draw_track` (outlines at true scale, east right,
north up). :func:`track_figure` and :func:`histories_figure` return Figures and
write a file only when given a path; :func:`plot_track`, :func:`plot_histories`
and :func:`plot_run` write files (the command line's ``--plot``) and close them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from plants.angles import wrap_to_pi
from workbench.plots.common import draw_track, finish_figure, new_figure, save_figure

__all__ = ["plot_run", "plot_track", "plot_histories", "track_figure", "histories_figure",
           "run_figure", "task_of", "dp_figure", "berthing_figure"]

#: figure kinds of :func:`run_figure`
KINDS = ("auto", "histories", "track", "dp", "berthing", "encounter")


def task_of(scenario: Any) -> str:
    """The task a run's figure shows: ``encounter``, ``dp``, ``berthing`` or ``histories``.

    ``encounter`` for a scenario with target ships (``[[traffic]]`` or
    ``[traffic_random]``); else from the scenario's metric sets (``dp``,
    ``berthing``); any other run (heading and course autopilots, path following)
    gets the time histories.

    Parameters
    ----------
    scenario : Scenario or None

    Returns
    -------
    str

    Examples
    --------
    >>> from workbench.sim.scenario import load_scenario
    >>> task_of(load_scenario("supply-dp-station-keeping")), task_of(None)
    ('dp', 'histories')
    """
    data = getattr(scenario, "data", None) or {}
    if data.get("traffic") or data.get("traffic_random"):
        return "encounter"
    sets = data.get("metrics", {}).get("sets", [])
    for task in ("berthing", "dp"):
        if task in sets:
            return task
    return "histories"


def plot_track(result: Any, plant: Any, path: str | Path, scenario: Any = None) -> Path:
    """Write :func:`track_figure` to ``path`` and close it; returns the path."""
    return save_figure(track_figure(result, plant, scenario), path, dpi=120)


def plot_histories(result: Any, path: str | Path) -> Path:
    """Write :func:`histories_figure` to ``path`` and close it; returns the path."""
    return save_figure(histories_figure(result), path)


def run_figure(result: Any, kind: str = "histories", plant: Any = None, scenario: Any = None,
               path: str | Path | None = None) -> Any:
    """A Figure of a run: ``kind`` = ``auto`` (the task's layout: :func:`task_of`),
    ``histories``, ``track``, ``dp``, ``berthing`` (these three need ``plant``) or
    ``encounter`` (a run with target ships: :func:`workbench.plots.encounter.encounter_figure`).

    Raises
    ------
    InputError
        Unknown kind, a track of a plant without position, or an empty log.
    """
    from plants.errors import InputError

    if result.log.n_valid < 2:
        raise InputError(f"run {result.scenario}: the log has {result.log.n_valid} row(s); "
                         "nothing to plot")
    if kind == "auto":
        kind = task_of(scenario)
    if kind == "histories":
        return histories_figure(result, path)
    if kind in ("track", "dp", "berthing"):
        if "x" not in result.log.state_names or plant is None:
            raise InputError(f"kind = {kind!r}: run {result.scenario} has no position states "
                             "or no plant for the outline")
        if kind == "track":
            return track_figure(result, plant, scenario, path)
        if scenario is None:
            raise InputError(f"kind = {kind!r}: the run's scenario is needed (its reference)")
        return (dp_figure if kind == "dp" else berthing_figure)(result, plant, scenario, path)
    if kind == "encounter":
        from workbench.plots.encounter import encounter_figure

        return encounter_figure(result, plant, scenario, path)
    raise InputError(f"kind = {kind!r}: expected one of {', '.join(KINDS)}")


def _actual(log: Any, name: str) -> Any:
    return log.series(f"act.{name}") if log.has(f"act.{name}") else log.series(f"cmd.{name}")


def dp_figure(result: Any, plant: Any, scenario: Any, path: str | Path | None = None) -> Any:
    """Station keeping: track around the set point, position and heading errors, thrust.

    Panels: the track (east right, north up) with the ship outline and the set
    point; the position error (north, east, horizontal distance) and the heading
    error over time; each thruster's actual command; each thruster's utilisation
    ``|command| / limit`` (1 = saturated).

    Parameters
    ----------
    result : RunResult
    plant : Plant
        The plant that ran (outline, input limits).
    scenario : Scenario
        Its ``[reference] position`` (m) and heading.
    path : str or Path, optional
        Also write the figure there.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    log, t = result.log, result.log.time
    x, y, psi = log.state("x"), log.state("y"), log.state("psi")
    ref = scenario.data.get("reference", {})
    x0, y0 = (float(v) for v in ref.get("position", [0.0, 0.0]))
    fig = plt.figure(figsize=(13, 8))
    gs = fig.add_gridspec(4, 2, width_ratios=[1.0, 1.4])
    ax = fig.add_subplot(gs[:, 0])
    draw_track(ax, plant.outline(), x, y, psi, n_outlines=6, label="true track")
    ax.plot([y0], [x0], "r+", ms=14, mew=2, label="set point")
    ax.set_title("track (outlines to scale)", fontsize=9)
    ax.legend(fontsize=7, loc="best")
    a1 = fig.add_subplot(gs[0, 1])
    a1.plot(t, x - x0, lw=0.9, label="north")
    a1.plot(t, y - y0, lw=0.9, label="east")
    a1.plot(t, np.hypot(x - x0, y - y0), "k", lw=1.1, label="distance")
    a1.set_ylabel("position error [m]", fontsize=8)
    a2 = fig.add_subplot(gs[1, 1], sharex=a1)
    psi_d = log.series("ref.psi_d") if log.has("ref.psi_d") else np.zeros_like(psi)
    a2.plot(t, np.degrees(np.asarray(wrap_to_pi(psi - psi_d))), lw=0.9, label="true - reference")
    a2.set_ylabel("heading error [deg]", fontsize=8)
    a3 = fig.add_subplot(gs[2, 1], sharex=a1)
    a4 = fig.add_subplot(gs[3, 1], sharex=a1)
    lo, hi = plant.input_bounds()
    units = {i.name: i.unit for i in getattr(plant, "INPUTS", ())}
    unit = sorted({units.get(n, "") for n in plant.input_names}) if units else [""]
    for i, name in enumerate(plant.input_names):
        a = _actual(log, name)
        a3.plot(t, a, lw=0.8, label=name)
        limit = max(abs(float(lo[i])), abs(float(hi[i])))
        if np.isfinite(limit) and limit > 0:
            a4.plot(t, np.abs(a) / limit, lw=0.8, label=name)
    a3.set_ylabel(f"thruster command [{', '.join(u for u in unit if u) or 'input unit'}]",
                  fontsize=8)
    a4.axhline(1.0, color="r", ls="--", lw=0.8, label="limit")
    a4.set_ylabel("utilisation |n| / n_max [1]", fontsize=8)
    a4.set_xlabel("time [s]")
    for a in (a1, a2, a3, a4):
        a.grid(True, lw=0.3)
        a.legend(fontsize=7, loc="upper right", ncol=4)
    for a in (a1, a2, a3):
        a.tick_params(labelbottom=False)
    status = "" if result.status == "ok" else f" [{result.status}]"
    fig.suptitle(f"{result.scenario} (seed {result.seed}){status}: station keeping", fontsize=10)
    return finish_figure(fig, path)


def berthing_figure(result: Any, plant: Any, scenario: Any,
                    path: str | Path | None = None) -> Any:
    """Berthing: the approach to the quay with outlines, distance to berth, actuators.

    Panels: the track with the hull outline at intervals, the quay line, the berth
    pose (dashed) and the final pose; distance to the berth (log scale) and the
    hull's clearance from the quay; rudder and propeller (command and actual); bow
    and stern thrusters (actual).

    Parameters
    ----------
    result : RunResult
    plant : Plant
        The plant that ran (outline).
    scenario : Scenario
        Its ``[reference.berth]`` (pose and quay).
    path : str or Path, optional
        Also write the figure there.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    from workbench.plots.common import outline_at
    from workbench.sim.metrics.berthing import berth_geometry, clearance_series

    log, t = result.log, result.log.time
    n = log.n_valid
    x, y, psi = log.state("x")[:n], log.state("y")[:n], log.state("psi")[:n]
    t = t[:n]
    pose, quay = berth_geometry(scenario)
    outline = plant.outline()
    fig = plt.figure(figsize=(13, 8))
    gs = fig.add_gridspec(4, 2, width_ratios=[1.0, 1.3])
    ax = fig.add_subplot(gs[:, 0])
    draw_track(ax, outline, x, y, psi, n_outlines=8, label="true track")
    q = np.asarray(quay.vertices, dtype=float)
    ax.plot(q[:, 1], q[:, 0], "k-", lw=3, label="quay")
    ob = outline_at(outline, *pose)
    ax.plot(np.r_[ob[:, 0], ob[:1, 0]], np.r_[ob[:, 1], ob[:1, 1]], "r--", lw=1, label="berth")
    of = outline_at(outline, x[-1], y[-1], psi[-1])
    ax.fill(of[:, 0], of[:, 1], fc="C1", alpha=0.5, label="final")
    ax.set_title("approach (outlines to scale)", fontsize=9)
    ax.legend(fontsize=7, loc="best")
    a1 = fig.add_subplot(gs[0, 1])
    a1.semilogy(t, np.maximum(np.hypot(x - pose[0], y - pose[1]), 1e-4), lw=1,
                label="distance to berth")
    a1.set_ylabel("distance [m]", fontsize=8)
    a1b = a1.twinx()
    a1b.plot(t, clearance_series(quay, outline, x, y, psi), "C2", lw=0.9, label="quay clearance")
    a1b.set_ylabel("clearance [m]", fontsize=8, color="C2")
    a2 = fig.add_subplot(gs[1, 1], sharex=a1)
    a3 = fig.add_subplot(gs[2, 1], sharex=a1)
    a4 = fig.add_subplot(gs[3, 1], sharex=a1)
    names = plant.input_names
    if "delta" in names:
        a2.plot(t, np.degrees(log.series("cmd.delta")[:n]), lw=0.8, label="command")
        a2.plot(t, np.degrees(_actual(log, "delta")[:n]), lw=1.1, label="actual")
    a2.set_ylabel("rudder [deg]", fontsize=8)
    prop = next((nm for nm in ("n", "n_p") if nm in names), None)
    if prop is not None:
        a3.plot(t, log.series(f"cmd.{prop}")[:n], lw=0.8, label="command")
        a3.plot(t, _actual(log, prop)[:n], lw=1.1, label="actual")
    a3.set_ylabel("propeller [rps]", fontsize=8)
    others = [nm for nm in names if nm not in ("delta", prop)]
    for nm in others:
        a4.plot(t, _actual(log, nm)[:n], lw=0.9, label=nm)
    a4.set_ylabel("thrusters [rps]", fontsize=8)
    a4.set_xlabel("time [s]")
    for a in (a1, a2, a3, a4):
        a.grid(True, lw=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7, loc="upper right")
    for a in (a1, a2, a3):
        a.tick_params(labelbottom=False)
    status = "" if result.status == "ok" else f" [{result.status}]"
    fig.suptitle(f"{result.scenario} (seed {result.seed}){status}: berthing", fontsize=10)
    return finish_figure(fig, path)


def track_figure(result: Any, plant: Any, scenario: Any = None,
                 path: str | Path | None = None) -> Any:
    """Track of the true position with ship outlines, GNSS fixes and waypoints.

    Parameters
    ----------
    result : RunResult
    plant : Plant
        For the outline (true scale).
    scenario : Scenario, optional
        For the waypoints of ``[reference]``.
    path : str or Path, optional
        Also write the figure there.

    Returns
    -------
    matplotlib.figure.Figure
    """
    log = result.log
    fig, ax = new_figure(figsize=(7, 7))
    x, y, psi = log.state("x"), log.state("y"), log.state("psi")
    draw_track(ax, plant.outline(), x, y, psi, n_outlines=14, label="true track")
    if log.has("meas.gnss.x"):
        gx, gy = log.series("meas.gnss.x"), log.series("meas.gnss.y")
        ok = np.isfinite(gx)
        ax.plot(gy[ok], gx[ok], ".", ms=1.5, color="C1", label="GNSS fixes (antenna)")
    if log.has("est.x") and log.has("est.y"):
        ax.plot(log.series("est.y"), log.series("est.x"), "--", lw=0.8, color="C2",
                label="estimate")
    if scenario is not None and "waypoints" in scenario.data.get("reference", {}):
        wp = np.array(scenario.data["reference"]["waypoints"])
        ax.plot(wp[:, 1], wp[:, 0], "k--o", ms=4, lw=0.8, label="waypoints")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east y [m]")
    ax.set_ylabel("north x [m]")
    ax.set_title(f"{result.scenario} (seed {result.seed}): track, outlines to scale")
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    return finish_figure(fig, path, dpi=120)


def _true_and_measured(ax: Any, log: Any, state: str, reading: str, ylabel: str) -> None:
    """The true ``state`` (rad or rad/s) in degrees and its sensor's finite readings."""
    t = log.time
    ax.plot(t, np.degrees(log.state(state)), label="true")
    if log.has(reading):
        m = log.series(reading)
        ok = np.isfinite(m)
        ax.plot(t[ok], np.degrees(m[ok]), ".", ms=1, alpha=0.3, label="measured")
    ax.set_ylabel(ylabel)


def histories_figure(result: Any, path: str | Path | None = None) -> Any:
    """Stacked time histories: heading (true, measured, estimated, reference or
    desired course), yaw rate, rudder (commanded, actual), the roll angle when the
    plant has one (true, measured), speed, the heading error and, when the
    controller reports ``cross_track``, the cross-track error.

    Parameters
    ----------
    result : RunResult
    path : str or Path, optional
        Also write the figure there.

    Returns
    -------
    matplotlib.figure.Figure
    """
    log = result.log
    t = log.time
    rows = [r for r in ("psi", "r", "delta", "phi", "u", "err", "xte") if
            (r in log.state_names or r == "err" and log.has("ref.psi_d")
             or r == "delta" and "delta" in log.input_names
             or r == "xte" and log.has("diag.cross_track"))]
    fig, axes = new_figure(len(rows), 1, figsize=(9, 2.0 * len(rows) + 0.6), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, row in zip(axes, rows, strict=True):
        if row == "psi":
            ax.plot(t, np.degrees(np.unwrap(log.state("psi"))), label="true")
            if log.has("meas.heading"):
                m = log.series("meas.heading")
                ok = np.isfinite(m)
                ax.plot(t[ok], np.degrees(np.unwrap(m[ok])), ".", ms=1, alpha=0.4,
                        label="measured")
            if log.has("est.psi"):
                ax.plot(t, np.degrees(np.unwrap(np.nan_to_num(log.series("est.psi")))), lw=0.8,
                        label="estimate")
            if log.has("ref.psi_d"):
                ax.plot(t, np.degrees(log.series("ref.psi_d")), "k--", lw=1, label="reference")
            if log.has("diag.chi_d"):
                chi = log.series("diag.chi_d")
                ok = np.isfinite(chi)
                ax.plot(t[ok], np.degrees(np.unwrap(chi[ok])), "k--", lw=1,
                        label="desired course")
            ax.set_ylabel("heading [deg]")
        elif row == "r":
            _true_and_measured(ax, log, "r", "meas.rot", "yaw rate [deg/s]")
        elif row == "delta":
            ax.plot(t, np.degrees(log.series("cmd.delta")), lw=0.8, label="commanded")
            ax.plot(t, np.degrees(log.series("act.delta")), lw=1.2, label="actual")
            if "delta_a" in log.state_names:
                ax.plot(t, np.degrees(log.state("delta_a")), lw=0.8,
                        label="rudder angle (plant state)")
            ax.set_ylabel("rudder [deg]")
        elif row == "phi":
            _true_and_measured(ax, log, "phi", "meas.roll.phi", "roll [deg]")
        elif row == "u":
            ax.plot(t, log.state("u"), label="u true")
            if log.has("meas.log"):
                m = log.series("meas.log")
                ok = np.isfinite(m)
                ax.plot(t[ok], m[ok], ".", ms=2, label="log")
            ax.set_ylabel("surge [m/s]")
        elif row == "xte":
            ax.plot(t, log.series("diag.cross_track"), label="cross-track error (controller)")
            ax.set_ylabel("cross-track [m]")
        else:
            e = np.degrees(np.asarray(wrap_to_pi(log.state("psi") - log.series("ref.psi_d"))))
            ax.plot(t, e, label="true heading - reference")
            if log.has("est.psi"):
                ee = np.degrees(np.asarray(wrap_to_pi(log.series("est.psi") - log.state("psi"))))
                ax.plot(t, ee, lw=0.8, label="estimate - true")
            ax.set_ylabel("error [deg]")
            lim = max(2.0, float(np.nanpercentile(np.abs(e), 75)) * 2.5)
            ax.set_ylim(-lim, lim)
        ax.grid(True, lw=0.3)
        ax.legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("time [s]")
    status = "" if result.status == "ok" else f" [{result.status}]"
    axes[0].set_title(f"{result.scenario} (seed {result.seed}){status}")
    return finish_figure(fig, path)


def plot_run(result: Any, plant: Any, out_dir: str | Path, scenario: Any = None) -> list[Path]:
    """Write ``track.png`` and ``histories.png`` of a run into ``out_dir`` (and
    ``encounter.png`` for a run with target ships).

    Parameters
    ----------
    result : RunResult
    plant : Plant
    out_dir : str or Path
    scenario : Scenario, optional

    Returns
    -------
    list of Path
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    if result.log.n_valid > 1:
        if "x" in result.log.state_names:
            files.append(plot_track(result, plant, out / "track.png", scenario))
        files.append(plot_histories(result, out / "histories.png"))
        task = task_of(scenario)
        if (task not in ("histories", "encounter") and "x" in result.log.state_names
                and plant is not None):
            files.append(save_figure(run_figure(result, task, plant, scenario),
                                     out / f"{task}.png"))
        if getattr(result, "traffic", None):
            from workbench.plots.encounter import encounter_figure

            files.append(save_figure(encounter_figure(result, plant, scenario),
                                     out / "encounter.png", dpi=110))
    return files
