"""Plots: tracks with scaled ship outlines, and time histories.

matplotlib is imported inside the functions (never at package import) with the
non-interactive Agg backend, so plotting works on machines without a screen.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plants.errors import InputError

__all__ = ["outline_at", "draw_track", "plot_maneuver", "maneuver_figure", "new_figure",
           "save_figure", "finish_figure"]

Array = NDArray[np.float64]


def outline_at(outline: Array, x: float, y: float, psi: float) -> Array:
    """Earth-frame polygon of a body-frame outline at pose (x north, y east, psi).

    Returns
    -------
    ndarray, shape (n, 2)
        Columns (east, north) for plotting with east to the right.
    """
    outline = np.asarray(outline, dtype=float)
    if outline.ndim != 2 or outline.shape[1] != 2:
        raise InputError(f"outline: shape {outline.shape}; expected (k, 2) body-axis points, m")
    if not all(math.isfinite(float(v)) for v in (x, y, psi)):
        raise InputError(f"pose (x, y, psi) = ({x!r}, {y!r}, {psi!r}): expected finite numbers")
    c, s = math.cos(psi), math.sin(psi)
    xn = x + c * outline[:, 0] - s * outline[:, 1]
    ye = y + s * outline[:, 0] + c * outline[:, 1]
    return np.column_stack([ye, xn])


def new_figure(*args: Any, **kwargs: Any) -> tuple[Any, Any]:
    """``plt.subplots`` on whatever backend is active (no backend is forced).

    In Jupyter the figure shows inline; the command line sets ``MPLBACKEND=Agg``
    when it is unset, and matplotlib falls back to Agg without a display.
    """
    import matplotlib.pyplot as plt

    return plt.subplots(*args, **kwargs)


def finish_figure(fig: Any, path: str | Path | None = None, dpi: int = 110) -> Any:
    """Lay out a figure and, when ``path`` is given, write it there; returns the figure.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or Path, optional
        Image file to write (format from the suffix; folder created). None: no file.
    dpi : int
        Resolution of the file, dots per inch.

    Returns
    -------
    matplotlib.figure.Figure
        The same figure (left open, so a notebook shows it).
    """
    if getattr(fig, "_suptitle", None) is not None:  # keep the figure title off the panels
        fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.45 / fig.get_size_inches()[1]))
    else:
        fig.tight_layout()
    if path is not None:
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=dpi)
    return fig


def save_figure(fig: Any, path: str | Path, dpi: int = 110) -> Path:
    """Lay out, write (creating the folder) and close a figure; returns the path.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or Path
        Image file to write (format from the suffix).
    dpi : int
        Resolution, dots per inch.

    Returns
    -------
    Path
    """
    import matplotlib.pyplot as plt

    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def draw_track(
    ax: Any,
    outline: Array,
    x: Array,
    y: Array,
    psi: Array,
    n_outlines: int = 12,
    label: str | None = None,
    color: str = "C0",
) -> None:
    """Track (east right, north up) with ship outlines at even intervals."""
    ax.plot(y, x, color=color, lw=1.2, label=label)
    idx = np.linspace(0, len(x) - 1, max(2, n_outlines)).astype(int)
    for k in idx:
        poly = outline_at(outline, x[k], y[k], psi[k])
        ax.fill(poly[:, 0], poly[:, 1], facecolor="none", edgecolor=color, lw=0.8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east y [m]")
    ax.set_ylabel("north x [m]")
    ax.grid(True, alpha=0.3)


def plot_maneuver(result: Any, plant: Any, path: str | Path, extra: Sequence[str] = ()) -> Path:
    """Write :func:`maneuver_figure` to ``path`` and close it; returns the path."""
    return save_figure(maneuver_figure(result, plant, extra), path)


def maneuver_figure(result: Any, plant: Any, extra: Sequence[str] = (),
                    path: str | Path | None = None) -> Any:
    """Track and time histories of a :class:`~workbench.design.maneuvers.ManeuverResult`.

    Parameters
    ----------
    result : ManeuverResult
    plant : Plant
        For the outline (true scale).
    extra : sequence of str
        Further state names to plot.
    path : str or Path, optional
        Also write the figure there.

    Returns
    -------
    matplotlib.figure.Figure
    """
    traj = result.trajectory
    t = traj.t
    import matplotlib.pyplot as plt

    psi = traj.state("psi")
    heading = np.degrees(psi - psi[0])
    rudder = np.degrees(traj.input("delta")) if "delta" in traj.input_names else None
    panels: list[tuple[str, Any]] = []
    if result.kind == "zigzag" and rudder is not None:  # the test's classic overlay
        panels.append(("heading, rudder [deg]", [(heading, "heading change"),
                                                 (rudder, "rudder")]))
    else:
        panels.append(("heading change [deg]", heading))
        moving = rudder is not None and float(np.ptp(rudder)) > 1e-9
        if rudder is not None and (moving or result.kind != "stop"):
            panels.append(("rudder [deg]", rudder))
    panels.append(("yaw rate [deg/s]", np.degrees(traj.state("r"))))
    if result.kind == "stop" and "n" in traj.input_names:
        panels.append(("propeller [rps]", traj.input("n")))
    if "u" in traj.state_names:
        panels.append(("surge u [m/s]", traj.state("u")))
    elif "n" in traj.input_names and result.kind != "stop":
        panels.append(("propeller [rps]", traj.input("n")))
    if result.kind == "stop":  # straight ahead: the reach, not flat heading panels
        x0, y0 = traj.state("x")[0], traj.state("y")[0]
        reach = np.hypot(traj.state("x") - x0, traj.state("y") - y0)
        panels = [pn for pn in panels if not pn[0].startswith(("heading", "yaw"))
                  or float(np.ptp(pn[1])) > 0.01]
        panels.append(("distance from the execute [m]", reach))
    for name in extra:
        panels.append((name, traj.state(name)))
    panels = panels[:4]
    fig = plt.figure(figsize=(13, 6))
    gs = fig.add_gridspec(max(3, len(panels)), 2, width_ratios=[1.1, 1.0])
    ax = fig.add_subplot(gs[:, 0])
    # outlines over the first full turn (later laps repeat it)
    turned = np.abs(psi - psi[0]) <= 2 * np.pi + 1e-9
    k_end = int(np.nonzero(turned)[0][-1]) + 1
    draw_track(ax, plant.outline(), traj.state("x")[:k_end], traj.state("y")[:k_end],
               psi[:k_end], n_outlines=10)
    if k_end < len(t):
        ax.plot(traj.state("y")[k_end - 1:], traj.state("x")[k_end - 1:], color="C0", lw=0.6,
                alpha=0.5)
    ax.set_title(f"{result.ship}: {result.kind} track (midship)")
    for i, (label, series) in enumerate(panels):
        a = fig.add_subplot(gs[i, 1])
        if isinstance(series, list):
            for j, (ys, name) in enumerate(series):
                a.plot(t, ys, lw=1.1, color=f"C{j}", ls="-" if j == 0 else "--", label=name)
            a.legend(fontsize=7, loc="upper right")
        else:
            a.plot(t, series, lw=1.1)
        a.set_ylabel(label, fontsize=8)
        a.grid(True, alpha=0.3)
        if i < len(panels) - 1:
            a.tick_params(labelbottom=False)
        else:
            a.set_xlabel("t [s]")
    return finish_figure(fig, path)
