"""DP capability: the largest mean wind speed a thruster vessel holds, per direction.

A quasi-static capability analysis in the style of IMCA M 140 (Rev. 1, "Specification
for DP capability plots"): wind, waves and current are collinear and come from
the same direction relative to the bow; for each direction the mean
environmental load is balanced against the thrusters, and the result is the
limiting mean wind speed, drawn as a polar plot.

Rule used here (stated; IMCA leaves the wind-wave relation to the analyst):

- wind: the plant's own wind model at the mean 10 m wind speed U (no gusts);
- waves: a fully developed Pierson-Moskowitz sea of that wind, Hs = 0.21 U^2 / g
  and wp = 0.877 g / U (Pierson and Moskowitz 1964, as in Fossen 2021 Sec. 10.2;
  the relation is for the wind at 19.5 m and is applied to U10 here),
  long-crested, mean drift by :func:`workbench.dynamics.waves.mean_drift_load`;
- current: a constant speed (default 0.5 m/s, about 1 kn) from the same direction.

The ship is at rest at heading 0; the environmental load is read from the plant's
right-hand side, tau_env = M nu' at rest with zero thrust (so every load the plant
models enters), plus the wave drift. The thrusters hold a load when the
constrained allocation (:class:`controllers.allocation.QPAllocator`, saturation
only, each thruster up to ``thrust_fraction`` of its maximum) reproduces it with a
normalised error below 1e-6; the limiting speed is found by bisection.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plants.core import check_number, check_plant
from plants.errors import InputError

__all__ = ["capability", "environment_load", "plot_capability"]

Array = NDArray[np.float64]

G = 9.81


def _allocator(plant: Any, fraction: float) -> Any:
    from controllers.allocation import QPAllocator

    p = plant.p
    fmin, fmax = [], []
    for i, kind in plant.thrusters:
        if kind == 1:
            k = 1.0 - p[f"thr{i}_t"]
            fmax.append(fraction * k * p[f"thr{i}_k_pos"] * p[f"thr{i}_n_max"] ** 2)
            fmin.append(-fraction * k * p[f"thr{i}_k_neg"] * p[f"thr{i}_n_min"] ** 2)
        else:
            fmax += [fraction * p[f"thr{i}_F_max"]] * 2
            fmin += [-fraction * p[f"thr{i}_F_max"]] * 2
    return QPAllocator(plant.configuration_matrix(), np.array(fmin), np.array(fmax))


def environment_load(plant: Any, wind_speed: float, direction: float,
                     current_speed: float) -> Array:
    """Mean environmental load (X N, Y N, N N m) on the ship at rest, heading 0.

    Parameters
    ----------
    plant : Plant
        A thruster plant with ``mass_matrix`` and wind and current channels.
    wind_speed : float
        Mean wind speed at 10 m, m/s (the sea follows the rule of the module docstring).
    direction : float
        Direction wind, waves and current come FROM relative to the bow, rad.
    current_speed : float
        Current speed, m/s.
    """
    from workbench.dynamics.waves import SeaState, mean_drift_load

    if "wind_speed" not in plant.disturbance_names:
        raise InputError(f"ship {plant.name}: the plant has no wind channels; use "
                         "plant.with_environment_loads() (a ship with wind areas)")
    x = np.zeros(plant.nx)
    w = plant.disturbance_vector(wind_speed=wind_speed, wind_dir=direction,
                                 current_speed=current_speed, current_dir=direction + math.pi)
    tau = plant.mass_matrix @ plant.rhs(x, np.zeros(plant.nu), w)[3:6]
    if wind_speed > 0.5:
        Hs = 0.21 * wind_speed**2 / G
        Tp = 2.0 * math.pi * wind_speed / (0.877 * G)
        sea = SeaState(Hs, Tp, direction, "pierson-moskowitz", spreading=0)
        p = plant.p
        tau = tau + mean_drift_load(sea, p["L"], p["B"], p["T"], 0.0, p.get("rho", 1025.0))
    return tau


def capability(plant: Any, step_deg: float = 10.0, current_speed: float = 0.5,
               thrust_fraction: float = 1.0, wind_max: float = 60.0) -> dict[str, Any]:
    """Limiting mean wind speed per direction (see the module docstring).

    Parameters
    ----------
    plant : Plant
        Thruster vessel (``configuration_matrix``, ``thrusters``, wind and current).
    step_deg : float
        Direction step, deg (divides 360).
    current_speed : float
        Collinear current, m/s.
    thrust_fraction : float
        Usable fraction of each thruster's maximum thrust, in (0, 1].
    wind_max : float
        Upper end of the search, m/s.

    Returns
    -------
    dict
        ``directions_deg``, ``wind_speed_max_m_s`` (per direction; ``wind_max`` when
        held at the top of the search, 0 when not even calm is held),
        ``limiting_dof`` and the rule (``current_speed_m_s``, ``wave_rule``,
        ``thrust_fraction``).
    """
    check_plant(plant)
    check_number(step_deg, "step", "deg")
    check_number(current_speed, "current", "m/s")
    check_number(thrust_fraction, "thrust_fraction")
    for need in ("configuration_matrix", "thrusters", "mass_matrix"):
        if not hasattr(plant, need):
            raise InputError(f"ship {plant.name}: not a thruster vessel (no {need}); "
                             "capability needs a DP model such as supply-dp")
    if "wind_speed" not in plant.disturbance_names and hasattr(plant, "with_environment_loads"):
        plant = plant.with_environment_loads()
    if "wind_speed" not in plant.disturbance_names:
        raise InputError(f"ship {plant.name}: its plant has no wind model (wind areas); "
                         "a capability plot needs one")
    if not (math.isfinite(step_deg) and 0 < step_deg <= 90 and
            abs(360.0 / step_deg - round(360.0 / step_deg)) < 1e-9):
        raise InputError(f"step = {step_deg!r} deg: expected a divisor of 360 in (0, 90]")
    from workbench.limits import MAX_DIRECTIONS, check_size
    from workbench.physics_bounds import SCENARIO_BOUNDS

    check_size(f"step = {step_deg!r} deg", 360.0 / step_deg, MAX_DIRECTIONS, "directions")
    cmax = SCENARIO_BOUNDS["environment.current.speed"][1]
    if not (math.isfinite(current_speed) and 0 <= current_speed <= cmax):
        raise InputError(f"current = {current_speed!r} m/s: expected a finite number in "
                         f"[0, {cmax:g}] m/s")
    if not (math.isfinite(thrust_fraction) and 0 < thrust_fraction <= 1):
        raise InputError(f"thrust_fraction = {thrust_fraction!r}: expected in (0, 1]")
    alloc = _allocator(plant, thrust_fraction)
    dirs = np.arange(0.0, 360.0, step_deg)
    vmax: list[float] = []
    limiting: list[str] = []

    def holds(v: float, th: float) -> tuple[bool, Array]:
        res = alloc.allocate(environment_load(plant, v, th, current_speed) * -1.0)
        return res.error_norm < 1e-6, res.error

    for d in dirs:
        th = math.radians(float(d))
        ok, err = holds(0.0, th)
        if not ok:
            vmax.append(0.0)
            limiting.append("XYN"[int(np.argmax(np.abs(err) / alloc.capacity))])
            continue
        lo, hi = 0.0, float(wind_max)
        ok_hi, err_hi = holds(hi, th)
        if ok_hi:
            vmax.append(hi)
            limiting.append("none")
            continue
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            ok_mid, err_mid = holds(mid, th)
            if ok_mid:
                lo = mid
            else:
                hi, err_hi = mid, err_mid
            if hi - lo < 1e-3:
                break
        vmax.append(lo)
        limiting.append("XYN"[int(np.argmax(np.abs(err_hi) / alloc.capacity))])
    return {
        "ship": plant.name,
        "directions_deg": dirs.tolist(),
        "wind_speed_max_m_s": vmax,
        "limiting_dof": limiting,
        "current_speed_m_s": float(current_speed),
        "thrust_fraction": float(thrust_fraction),
        "wave_rule": "fully developed Pierson-Moskowitz: Hs = 0.21 U^2/g, wp = 0.877 g/U, "
                     "long-crested, collinear",
        "heading_deg": 0.0,
    }


def plot_capability(result: dict[str, Any], path: str | Path | None = None) -> Any:
    """Polar DP capability plot (limiting wind speed per direction, bow up).

    Parameters
    ----------
    result : dict
        From :func:`capability`.
    path : str or Path, optional
        Also write the figure there.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    need = ("directions_deg", "wind_speed_max_m_s")
    if not isinstance(result, Mapping) or any(k not in result for k in need):
        raise InputError(f"result = {result!r:.80}: expected the dict of "
                         f"workbench.capability (keys {', '.join(need)} ...)")
    fig = Figure(figsize=(5.5, 5.5))
    ax = fig.add_subplot(projection="polar")
    th = np.radians(np.asarray(result["directions_deg"] + result["directions_deg"][:1]))
    v = np.asarray(result["wind_speed_max_m_s"] + result["wind_speed_max_m_s"][:1])
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)
    capped = np.array([d == "none" for d in result.get("limiting_dof", [])]
                      + [result.get("limiting_dof", ["x"])[:1] == ["none"]], dtype=bool)
    ax.plot(th, v, "C0-", lw=1.2)
    ax.fill(th, v, alpha=0.2)
    if capped.size == th.size:  # the search stopped at wind_max: a bound, not a limit found
        ax.plot(th[~capped], v[~capped], "C0o", ms=4, label="limiting wind found")
        ax.plot(th[capped], v[capped], "^", mfc="none", mec="C3", ms=6,
                label=f">= {np.max(v[capped], initial=0.0):.0f} m/s (search cap, no limit found)")
        ax.legend(loc="lower left", bbox_to_anchor=(-0.1, -0.16), fontsize=7)
    else:
        ax.plot(th, v, "C0o", ms=3)
    ax.set_title(f"DP capability, {result['ship']}: limiting mean wind speed [m/s]\n"
                 f"current {result['current_speed_m_s']:.2g} m/s, PM sea of the wind, "
                 f"{100 * result['thrust_fraction']:.0f} % thrust", fontsize=9)
    if path is not None:
        fig.tight_layout()
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=110)
    return fig
