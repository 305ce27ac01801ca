"""The encounter figure of a run with target ships (``RunResult.plot(kind="encounter")``).

Panels, all from the logged TRUE states (``x``, ``y``, ``psi``, ``u``, ``v`` of the
own ship; ``traffic.<name>.*`` of the targets):

1. tracks of all ships, east right, north up, with their outlines to scale at even
   intervals, marked with the time in minutes. The outlines are those of the ships
   that ran, never ships looked up again by name: the own ship's is the ``plant``
   given, else the run's ``result.plant`` (the plant object, or the
   :class:`~workbench.sim.results.StoredPlant` of a stored run); a full-plant
   target's is the ``outline`` its traffic record carries (the target plant that
   ran); a kinematic target's is the hexagon of its recorded length and beam (the
   shape of :meth:`plants.core.Plant.outline`). Fallbacks for runs stored before
   these were recorded: a target record without ``outline`` is drawn with the
   outline of the registry ship of its ``ship`` name (as the registry has it now),
   else the hexagon of its length and beam; an own ship without either plant, the
   hexagon of 320 m x 58 m;
2. distance from the own ship to each target against time, with the safety
   distance (``[metrics] safety_distance`` m, default 0.5 NM = 926 m);
3. DCPA and TCPA of each target against time (:func:`plants.colreg.cpa_tcpa` on
   the true states; where that module is not installed, the tracker's logged
   ``track.<name>.dcpa`` / ``.tcpa``);
4. the COLREG situation of each target over time (:func:`plants.colreg.assess`
   on the true states), when :mod:`plants.colreg` is installed.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

import numpy as np

from plants.geometry import hull_outline
from workbench.plots.common import finish_figure, new_figure, outline_at

__all__ = ["encounter_figure", "target_names", "SAFETY_DISTANCE_M"]

#: default safety distance of the distance panel, m (0.5 NM)
SAFETY_DISTANCE_M = 926.0


def target_names(log: Any) -> list[str]:
    """Names of the targets logged as ``traffic.<name>.x``, in log order."""
    return [k[len("traffic."):-2] for k in log.data if k.startswith("traffic.")
            and k.endswith(".x")]


def _outline(info: dict[str, Any]) -> np.ndarray:
    """A target's outline, body axes, m: the recorded one, else as the module says."""
    if "outline" in info:  # the target plant that ran
        return np.asarray(info["outline"], dtype=float)
    if info.get("kind") == "plant":  # stored before targets recorded their outline
        try:
            from plants.registry import load_ship

            return np.asarray(load_ship(info["ship"]).outline(), dtype=float)
        except Exception:  # noqa: BLE001 - a ship file gone since the run: the hexagon
            pass
    return hull_outline(float(info.get("length", 100.0)), float(info.get("beam", 20.0)))


def _own_outline(result: Any, plant: Any) -> np.ndarray:
    """The own ship's outline, body axes, m: ``plant``, else ``result.plant``, else the
    hexagon of 320 m x 58 m (module docstring)."""
    for p in (plant, getattr(result, "plant", None)):
        if p is None:
            continue
        if hasattr(p, "outline"):
            return np.asarray(p.outline(), dtype=float)
        if hasattr(p, "length") and hasattr(p, "beam"):
            return hull_outline(float(p.length), float(p.beam))
    return hull_outline(320.0, 58.0)


def encounter_figure(result: Any, plant: Any = None, scenario: Any = None,
                     path: str | Path | None = None, n_marks: int = 8) -> Any:
    """The encounter figure (module docstring).

    Parameters
    ----------
    result : RunResult
        A run with target ships.
    plant : Plant, optional
        The own ship that ran (for its outline); default ``result.plant``.
    scenario : Scenario, optional
        For ``[metrics] safety_distance`` and the waypoints.
    path : str or Path, optional
        Also write the figure there.
    n_marks : int
        Outlines and time marks per track.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    InputError
        The run has no target ships.
    """
    from plants.errors import InputError

    log = result.log
    names = target_names(log)
    if not names:
        raise InputError(f"kind = 'encounter': run {result.scenario} has no target ships "
                         "([[traffic]] or [traffic_random])")
    has_colreg = importlib.util.find_spec("plants.colreg") is not None
    info = {tg["name"]: tg for tg in getattr(result, "traffic", [])}
    t = log.time
    x, y, psi = log.state("x"), log.state("y"), log.state("psi")
    u, v = log.state("u"), log.state("v")
    sog, cog = np.hypot(u, v), psi + np.arctan2(v, u)
    own_outline = _own_outline(result, plant)
    L_own = float(own_outline[:, 0].max() - own_outline[:, 0].min())
    safety = SAFETY_DISTANCE_M
    if scenario is not None:
        safety = float(scenario.data.get("metrics", {}).get("safety_distance", safety))
    rows = 4 if has_colreg else 3
    fig, first = new_figure(figsize=(11, 3.0 * rows + 2.5))
    first.remove()
    gs = fig.add_gridspec(rows, 2, width_ratios=[1.15, 1.0])
    ax_tr = fig.add_subplot(gs[:, 0])
    axes = [fig.add_subplot(gs[i, 1]) for i in range(rows)]
    for ax in axes[1:]:
        ax.sharex(axes[0])
    idx = np.linspace(0, len(t) - 1, max(2, n_marks)).astype(int)

    def track(xs: Any, ys: Any, ps: Any, outline: Any, color: str, label: str) -> None:
        ax_tr.plot(ys, xs, color=color, lw=1.2, label=label)
        for k in idx:
            poly = outline_at(outline, xs[k], ys[k], ps[k])
            ax_tr.fill(poly[:, 0], poly[:, 1], facecolor="none", edgecolor=color, lw=0.8)
            ax_tr.annotate(f"{t[k] / 60:.0f}", (ys[k], xs[k]), fontsize=6, color=color,
                           xytext=(3, 3), textcoords="offset points")

    track(x, y, psi, own_outline, "C0", "own ship")
    dist: dict[str, np.ndarray] = {}
    for j, name in enumerate(names):
        c = f"C{j + 1}"
        tx, ty = log.series(f"traffic.{name}.x"), log.series(f"traffic.{name}.y")
        tp = log.series(f"traffic.{name}.psi")
        track(tx, ty, tp, _outline(info.get(name, {})), c, name)
        dist[name] = np.hypot(tx - x, ty - y)
    if scenario is not None and "waypoints" in scenario.data.get("reference", {}):
        wp = np.asarray(scenario.data["reference"]["waypoints"], dtype=float)
        ax_tr.plot(wp[:, 1], wp[:, 0], "k--o", ms=3, lw=0.6, label="route")
    ax_tr.set_aspect("equal", adjustable="datalim")
    ax_tr.set_xlabel("east y [m]")
    ax_tr.set_ylabel("north x [m]")
    ax_tr.grid(True, lw=0.3)
    ax_tr.legend(loc="best", fontsize=7)
    ax_tr.set_title(f"{result.scenario} (seed {result.seed}): tracks, outlines to scale, "
                    "time marks in min", fontsize=9)
    ax = axes[0]
    for j, name in enumerate(names):
        ax.plot(t, dist[name], color=f"C{j + 1}", label=name)
        k = int(np.nanargmin(dist[name]))
        ax.plot(t[k], dist[name][k], "o", ms=3, color=f"C{j + 1}")
    ax.axhline(safety, color="r", ls="--", lw=0.8, label=f"safety {safety:.0f} m")
    ax.axhline(L_own, color="k", ls=":", lw=0.8, label=f"1 L = {L_own:.0f} m")
    ax.set_ylabel("distance [m]")
    ax.set_yscale("log")
    ax.set_ylim(bottom=max(1.0, 0.05 * L_own))
    ax.legend(fontsize=7, loc="upper right")
    ax_d, ax_t = axes[1], axes[1].twinx()
    src = "no tracks"
    for j, name in enumerate(names):
        c = f"C{j + 1}"
        if has_colreg:
            from plants.colreg import cpa_tcpa

            p_own = np.column_stack([x, y])
            v_own = np.column_stack([sog * np.cos(cog), sog * np.sin(cog)])
            ts, tc = log.series(f"traffic.{name}.sog"), log.series(f"traffic.{name}.cog")
            p_t = np.column_stack([log.series(f"traffic.{name}.x"),
                                   log.series(f"traffic.{name}.y")])
            v_t = np.column_stack([ts * np.cos(tc), ts * np.sin(tc)])
            dcpa, tcpa = cpa_tcpa(p_own, v_own, p_t, v_t)
            src = "true states"
        elif log.has(f"track.{name}.dcpa"):
            dcpa, tcpa = log.series(f"track.{name}.dcpa"), log.series(f"track.{name}.tcpa")
            src = "tracker"
        else:
            src = "no tracks"
            continue
        ax_d.plot(t, np.asarray(dcpa), color=c, label=f"{name} DCPA")
        ax_t.plot(t, np.asarray(tcpa) / 60.0, color=c, ls=":", lw=0.8)
    ax_d.set_ylabel("DCPA [m] (solid)")
    ax_t.set_ylabel("TCPA [min] (dotted)")
    ax_d.set_title(f"DCPA / TCPA ({src})", fontsize=8)
    ax_d.axhline(safety, color="r", ls="--", lw=0.8)
    if has_colreg:
        _situations(axes[2], log, names, t, x, y, psi, sog, cog, info, L_own)
    ax = axes[-1]
    ax.plot(t, np.degrees(np.unwrap(psi)), color="C0", label="own heading")
    if log.has("diag.chi_d"):
        chi = log.series("diag.chi_d")
        ok = np.isfinite(chi)
        ax.plot(t[ok], np.degrees(np.unwrap(chi[ok])), "k--", lw=0.8, label="desired course")
    ax.set_ylabel("heading [deg]")
    ax.legend(fontsize=7)
    axes[-1].set_xlabel("time [s]")
    for a in axes:
        a.grid(True, lw=0.3)
    return finish_figure(fig, path, dpi=110)


def _situations(ax: Any, log: Any, names: list[str], t: Any, x: Any, y: Any, psi: Any,
                sog: Any, cog: Any, info: dict[str, Any], L_own: float) -> None:
    """COLREG situation of each target over time (plants.colreg.assess), one row each."""
    from plants.colreg import ShipState, Situation, assess

    levels = list(Situation)
    step = max(1, len(t) // 400)
    for j, name in enumerate(names):
        tx, ty = log.series(f"traffic.{name}.x"), log.series(f"traffic.{name}.y")
        tp = log.series(f"traffic.{name}.psi")
        ts, tc = log.series(f"traffic.{name}.sog"), log.series(f"traffic.{name}.cog")
        tg_info = info.get(name, {})
        ks = np.arange(0, len(t), step)
        code = np.full(ks.shape, np.nan)
        risk = np.zeros(ks.shape, dtype=bool)
        for i, k in enumerate(ks):
            own = ShipState(float(x[k]), float(y[k]), float(cog[k]), float(sog[k]),
                            float(psi[k]), L_own, 0.0)
            tgt = ShipState(float(tx[k]), float(ty[k]), float(tc[k]), float(ts[k]),
                            float(tp[k]), float(tg_info.get("length", 0.0)),
                            float(tg_info.get("beam", 0.0)))
            enc = assess(own, tgt)
            code[i] = levels.index(enc.situation)
            risk[i] = bool(enc.risk)
        c = f"C{j + 1}"
        ax.plot(t[ks], code + 0.08 * j, ".", ms=1.5, color=c, label=name)
        ax.plot(t[ks][risk], code[risk] + 0.08 * j, "s", ms=2.5, color=c, alpha=0.5)
    ax.set_yticks(range(len(levels)))
    ax.set_yticklabels([s.value for s in levels], fontsize=6)
    ax.set_title("COLREG situation (plants.colreg.assess, true states; squares: risk)",
                 fontsize=8)
    ax.legend(fontsize=6, loc="upper right")
