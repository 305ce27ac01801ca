"""Signals and planar kinematics shared by the ship plants.

The rudder input, the wind and current disturbance channels, the six 3-DOF
states ``x, y, psi, u, v, r`` and their earth-frame kinematics, written once in
the workbench conventions: earth frame x north, y east, psi
clockwise from north; body frame x forward, y starboard; positive rudder turns
the ship to starboard (positive yaw rate).
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from plants.core import Signal

__all__ = [
    "RUDDER",
    "WIND_SIGNALS",
    "CURRENT_SIGNALS",
    "FORCE_SIGNALS",
    "pose_signals",
    "planar_states",
    "earth_rates",
]

#: The rudder input of every rudder plant, rad (its limit is the ``delta_max`` parameter).
RUDDER = Signal("delta", "rad", "rudder angle, positive turns to starboard")

#: Wind disturbance channels: true wind speed (m/s) and the direction it comes FROM (rad).
WIND_SIGNALS = (
    Signal("wind_speed", "m/s", "true wind speed", 0.0),
    Signal("wind_dir", "rad", "true wind direction the wind comes FROM, clockwise from north"),
)

#: Current disturbance channels: uniform current speed (m/s) and the direction it flows TO (rad).
CURRENT_SIGNALS = (
    Signal("current_speed", "m/s", "speed of a uniform, constant current", 0.0),
    Signal("current_dir", "rad", "direction the current flows TOWARDS, clockwise from north"),
)

#: External body-frame force channels (wave drift loads, or any other force computed
#: outside the plant): surge force (N), sway force (N, to starboard), yaw moment (N m,
#: positive to starboard) about the plant origin; zero when not driven.
FORCE_SIGNALS = (
    Signal("X_ext", "N", "external surge force, body frame (wave drift)"),
    Signal("Y_ext", "N", "external sway force to starboard, body frame (wave drift)"),
    Signal("N_ext", "N m", "external yaw moment about the origin (wave drift)"),
)


def pose_signals(point: str) -> tuple[Signal, Signal, Signal]:
    """The earth-frame pose states ``x``, ``y``, ``psi`` of a plant.

    Parameters
    ----------
    point : str
        The body point whose position the states hold (e.g. ``"midship"``).

    Returns
    -------
    tuple of Signal
        ``x`` [m, north], ``y`` [m, east], ``psi`` [rad, clockwise from north].

    >>> [s.name for s in pose_signals("midship")]
    ['x', 'y', 'psi']
    """
    return (
        Signal("x", "m", f"north position of {point}"),
        Signal("y", "m", f"east position of {point}"),
        Signal("psi", "rad", "heading, clockwise from north"),
    )


def planar_states(
    point: str = "midship",
    u: str = "surge velocity over ground",
    v: str = "sway velocity over ground (to starboard)",
) -> tuple[Signal, ...]:
    """The six states ``x, y, psi, u, v, r`` of a 3-DOF ship plant, in that order.

    Parameters
    ----------
    point : str
        The body point of the position states (the plant's :attr:`Plant.ORIGIN`).
    u, v : str
        Descriptions of the surge and sway velocities [m/s] (over ground or
        relative, at which point).

    Returns
    -------
    tuple of Signal
        :func:`pose_signals` of ``point``, then ``u`` [m/s], ``v`` [m/s] and the
        yaw rate ``r`` [rad/s, positive to starboard].

    >>> [s.name for s in planar_states()]
    ['x', 'y', 'psi', 'u', 'v', 'r']
    """
    return (
        *pose_signals(point),
        Signal("u", "m/s", u),
        Signal("v", "m/s", v),
        Signal("r", "rad/s", "yaw rate (positive to starboard)"),
    )


def earth_rates(psi: Any, u: Any, v: Any, r: Any) -> list[Any]:
    """Planar kinematics: earth-frame rates of ``x``, ``y``, ``psi`` from body velocities.

    x' = u cos psi - v sin psi, y' = u sin psi + v cos psi, psi' = r (Fossen 2021,
    Ch. 2, the 3-DOF rotation about the vertical), in the workbench frames: earth x
    north, y east, psi clockwise from north; body x forward, y starboard.

    Parameters
    ----------
    psi : float or casadi
        Heading, rad.
    u, v : float or casadi
        Body-frame surge and sway velocities over ground, m/s.
    r : float or casadi
        Yaw rate, rad/s.

    Returns
    -------
    list
        [x', y', psi'] in m/s, m/s, rad/s (CasADi expressions for CasADi input).

    >>> [round(float(c), 12) for c in earth_rates(0.5 * 3.141592653589793, 2.0, 1.0, 0.1)]
    [-1.0, 2.0, 0.1]
    """
    c, s = ca.cos(psi), ca.sin(psi)
    return [u * c - v * s, u * s + v * c, r]
