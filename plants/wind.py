"""Wind forces on a ship: Fujiwara's regression and true-to-apparent wind conversion.

Sources
-------
- T. Fujiwara, M. Ueno, Y. Ikeda, "A new estimation method of wind forces and
  moments acting on ships on the basis of physical component models", J. Kansai
  Soc. Nav. Archit. Japan 230 (1998) 77-90 (regression coefficients of the
  Fourier terms X0..X5, Y1..Y5, N1..N3 on the ship's geometry, Table 3 of the
  paper; the same numbers are printed in later papers of the Osaka University
  group and in its public MMG simulator).
- Seed paper (Sawada et al.), Appendix, "Force by wind": X = 0.5 rho_A U_A^2 A_T
  C_X, Y = 0.5 rho_A U_A^2 A_L C_Y, N = 0.5 rho_A U_A^2 A_L L_OA C_N with the
  Fourier series in (2 pi - gamma_A).

Conventions (pinned against the FRT-DS-ESSO records, which carry true and
apparent wind together with u, v_m and psi; see ``tests/test_wind.py``):

- true wind direction ``dir_T``: the direction the wind blows FROM, earth frame,
  clockwise from north (0 = a north wind, blowing towards the south);
- apparent wind angle ``gamma_A``: the direction the apparent wind comes FROM
  relative to the bow, clockwise (to starboard) positive, in [0, 2 pi);
  ``gamma_A = 0`` is a head wind, ``pi/2`` a wind on the starboard beam.
- Fujiwara's angle is counter-clockwise, hence the seed's ``2 pi - gamma_A``.

All functions accept floats, numpy arrays or CasADi symbols (SX/MX/DM); with
CasADi arguments they return CasADi expressions. :func:`wind_forces` is written
in the components of the apparent wind, not in ``atan2``, so that forces and
their Jacobians stay finite at zero apparent wind (see its notes).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import casadi as ca
import numpy as np

from plants.errors import InputError

__all__ = [
    "FujiwaraCoefficients",
    "fujiwara_coefficients",
    "apparent_wind",
    "apparent_wind_components",
    "wind_coefficients",
    "wind_forces",
    "RHO_AIR",
]

RHO_AIR = 1.225
"""Density of air at 15 deg C, sea level (ISO 2533), kg/m^3."""

#: Small speed in the regularised apparent-wind magnitude, m/s (see wind_forces).
_EPS_WIND = 1e-4


@dataclass(frozen=True)
class FujiwaraCoefficients:
    """Fourier coefficients of the wind force and moment (Fujiwara et al. 1998).

    C_X = X0 + X1 cos(g) + X3 cos(3 g) + X5 cos(5 g),
    C_Y = Y1 sin(g) + Y3 sin(3 g) + Y5 sin(5 g),
    C_N = N1 sin(g) + N2 sin(2 g) + N3 sin(3 g),

    with g = 2 pi - gamma_A the counter-clockwise apparent wind angle. All
    non-dimensional; C_X by 0.5 rho_A U_A^2 A_T, C_Y by 0.5 rho_A U_A^2 A_L,
    C_N by 0.5 rho_A U_A^2 A_L L_OA.
    """

    X0: float
    X1: float
    X3: float
    X5: float
    Y1: float
    Y3: float
    Y5: float
    N1: float
    N2: float
    N3: float

    def as_dict(self) -> dict[str, float]:
        """The ten coefficients by name."""
        return asdict(self)


# Regression coefficients of Fujiwara, Ueno & Ikeda (1998), Table 3: each Fourier
# coefficient is c0 + sum_i c_i * (explanatory variable i). The variables are
# named after the geometry: AT, AL, AOD [m^2], C (= LCW), CBR (= LCBR), HBR, HC,
# B, L (= L_OA) [m].
_REGRESSION: dict[str, tuple[float, tuple[tuple[float, str], ...]]] = {
    "X0": (-0.330, ((0.293, "B*HBR/AT"), (0.0193, "C/HC"), (0.682, "AOD/L^2"))),
    "X1": (-1.353, (
        (1.700, "AL/(L*B)"), (2.870, "L*HC/AL"), (-0.463, "L*HBR/AL"), (-0.570, "AOD/AL"),
        (-6.640, "AT/(L*B)"), (-0.0123, "L^2/AT"), (0.0202, "L/HC"),
    )),
    "X3": (0.830, (
        (-0.413, "AL/(L*HBR)"), (-0.0827, "AL/AT"), (-0.563, "L*HC/AL"), (0.804, "AOD/AL"),
        (-5.670, "AOD/L^2"), (0.0401, "C/HC"), (-0.132, "CBR/L"),
    )),
    "X5": (0.0372, ((-0.0075, "AL/AOD"), (-0.103, "CBR/L"), (0.0921, "AL/(L*B)"))),
    "Y1": (0.684, (
        (0.717, "CBR/L"), (-3.220, "C/L"), (0.0281, "AL/AOD"), (0.0661, "C/HC"),
        (0.298, "AT/(B*HBR)"),
    )),
    "Y3": (-0.400, (
        (0.282, "AL/(L*B)"), (0.307, "L*HC/AL"), (0.0519, "CBR/L"), (0.0526, "B/HBR"),
        (-0.0814, "AOD/AL"), (0.0582, "AT/(B*HBR)"),
    )),
    "Y5": (0.122, (
        (-0.166, "AL/(L*B)"), (-0.0054, "L/HBR"), (-0.0481, "CBR/L"), (-0.0136, "B^2/AT"),
        (0.0864, "C/L"), (-0.0297, "C*HC/AL"),
    )),
    "N1": (0.299, (
        (1.710, "C/L"), (0.183, "L*HC/AL"), (-1.09, "AT/AL"), (-0.0442, "C/HC"),
        (-0.289, "AL/(L*B)"), (4.24, "AT/L^2"), (-0.0646, "B^2/AT"), (0.0306, "CBR/L"),
    )),
    "N2": (0.117, (
        (0.123, "CBR/L"), (-0.323, "C/L"), (0.0041, "AL/AOD"), (-0.166, "AT/B^2"),
        (-0.0109, "L/HBR"), (0.174, "AT/(B*HBR)"), (0.214, "AL/(L*B)"), (-1.06, "AL/L^2"),
    )),
    "N3": (0.023, ((0.0385, "CBR/L"), (-0.0339, "AT/(B*HBR)"), (0.0023, "AL/AT"))),
}


def _explanatory(g: dict[str, float]) -> dict[str, float]:
    AT, AL, AOD = g["AT"], g["AL"], g["AOD"]
    C, CBR, HBR, HC, B, L = g["C"], g["CBR"], g["HBR"], g["HC"], g["B"], g["L"]
    return {
        "B*HBR/AT": B * HBR / AT,
        "C/HC": C / HC,
        "AOD/L^2": AOD / L**2,
        "AL/(L*B)": AL / (L * B),
        "L*HC/AL": L * HC / AL,
        "L*HBR/AL": L * HBR / AL,
        "AOD/AL": AOD / AL,
        "AT/(L*B)": AT / (L * B),
        "L^2/AT": L**2 / AT,
        "L/HC": L / HC,
        "AL/(L*HBR)": AL / (L * HBR),
        "AL/AT": AL / AT,
        "CBR/L": CBR / L,
        "AL/AOD": AL / AOD,
        "C/L": C / L,
        "AT/(B*HBR)": AT / (B * HBR),
        "B/HBR": B / HBR,
        "L/HBR": L / HBR,
        "B^2/AT": B**2 / AT,
        "C*HC/AL": C * HC / AL,
        "AT/AL": AT / AL,
        "AT/L^2": AT / L**2,
        "AT/B^2": AT / B**2,
        "AL/L^2": AL / L**2,
    }


def fujiwara_coefficients(
    A_T: float,
    A_L: float,
    A_OD: float,
    C: float,
    C_BR: float,
    H_BR: float,
    H_C: float,
    B: float,
    L_OA: float,
) -> FujiwaraCoefficients:
    """Fourier coefficients of wind force and moment from the ship's geometry.

    Fujiwara, Ueno & Ikeda (1998) regression (wind-tunnel data of many ship
    models).

    Parameters
    ----------
    A_T : float
        Transverse projected area above the waterline, m^2.
    A_L : float
        Lateral projected area above the waterline, m^2.
    A_OD : float
        Lateral projected area of the superstructure and deck cargo, m^2.
    C : float
        Distance from midship to the centre of A_L (LCW), m, forward positive.
    C_BR : float
        Distance from midship to the centre of the superstructure area (LCBR), m,
        forward positive.
    H_BR : float
        Height of the top of the superstructure (bridge) above the waterline, m.
    H_C : float
        Height of the centre of A_L above the waterline, m.
    B : float
        Breadth, m.
    L_OA : float
        Length overall, m.

    Returns
    -------
    FujiwaraCoefficients

    Raises
    ------
    InputError
        A non-finite value, or a non-positive area, height, breadth or length.

    Examples
    --------
    Esso Osaka 3 m model (Miyauchi et al. 2022, L_OA = L_pp):

    >>> c = fujiwara_coefficients(0.13544, 0.52038, 0.1423, -0.01299, -0.06209,
    ...                           0.294, 0.10359, 0.48925, 3.0)
    >>> round(c.X1, 3), round(c.Y1, 3), round(c.N2, 3)
    (-0.822, 1.058, 0.104)
    """
    raw = {"A_T": A_T, "A_L": A_L, "A_OD": A_OD, "C": C, "C_BR": C_BR, "H_BR": H_BR,
           "H_C": H_C, "B": B, "L_OA": L_OA}
    for name, value in raw.items():
        v = float(value)
        if not math.isfinite(v):
            raise InputError(f"{name} = {value!r}: expected a finite number")
        if name not in ("C", "C_BR") and v <= 0.0:
            raise InputError(f"{name} = {value!r}: expected a positive area, height or length")
    g = {"AT": A_T, "AL": A_L, "AOD": A_OD, "C": C, "CBR": C_BR, "HBR": H_BR, "HC": H_C,
         "B": B, "L": L_OA}
    ev = _explanatory({k: float(v) for k, v in g.items()})
    out = {
        key: c0 + sum(ci * ev[var] for ci, var in terms)
        for key, (c0, terms) in _REGRESSION.items()
    }
    return FujiwaraCoefficients(**out)


def _is_casadi(*args: Any) -> bool:
    return any(isinstance(a, ca.SX | ca.MX | ca.DM) for a in args)


def apparent_wind_components(u: Any, v: Any, psi: Any, U_T: Any, dir_T: Any) -> tuple[Any, Any]:
    """Apparent wind in the body frame as the velocity of the air it comes with, m/s.

    Parameters
    ----------
    u, v : float, array or CasADi
        Surge and sway velocity of the ship (at the point of interest), m/s.
    psi : float, array or CasADi
        Heading, rad, clockwise from north.
    U_T : float, array or CasADi
        True wind speed, m/s (>= 0).
    dir_T : float, array or CasADi
        Direction the true wind blows FROM, rad, clockwise from north.

    Returns
    -------
    a, b : same type as the inputs
        Components of the vector pointing from the ship TO where the apparent wind
        comes from, body frame (a forward, b starboard), m/s: a head wind has
        a > 0, b = 0. Apparent speed U_A = hypot(a, b), angle gamma_A = atan2(b, a).
    """
    cs = _is_casadi(u, v, psi, U_T, dir_T)
    cos, sin = (ca.cos, ca.sin) if cs else (np.cos, np.sin)
    # air velocity relative to the ship, body frame: true air velocity (towards
    # dir_T + pi) rotated into the body frame, minus the ship's own velocity.
    # cos/sin(dir_T - psi) by the difference formulas: cos psi and sin psi are the
    # ones of the kinematics, and those of dir_T stay the same over a held step,
    # so compiled code evaluates no trigonometric function here per RK4 stage.
    cd, sd, cp, sp = cos(dir_T), sin(dir_T), cos(psi), sin(psi)
    wx = -U_T * (cd * cp + sd * sp) - u
    wy = -U_T * (sd * cp - cd * sp) - v
    return -wx, -wy


def apparent_wind(u: Any, v: Any, psi: Any, U_T: Any, dir_T: Any) -> tuple[Any, Any]:
    """Apparent (relative) wind speed and angle from ship motion and true wind.

    Parameters
    ----------
    u, v, psi, U_T, dir_T : float, array or CasADi
        Ship motion and true wind as in :func:`apparent_wind_components`: surge and
        sway velocity [m/s, body frame; the records give them at midship], heading
        [rad], true wind speed [m/s] and the direction it blows FROM [rad, clockwise
        from north].

    Returns
    -------
    U_A : same type
        Apparent wind speed, m/s.
    gamma_A : same type
        Direction the apparent wind comes FROM, relative to the bow, clockwise,
        rad in [0, 2 pi) (the convention of the FRT-DS-ESSO column
        ``wind_dir_relative_mid``). 0 at zero apparent wind.

    Examples
    --------
    A ship heading north at 1 m/s in calm air feels a 1 m/s head wind:

    >>> U_A, g = apparent_wind(1.0, 0.0, 0.0, 0.0, 0.0)
    >>> float(U_A), float(g)
    (1.0, 0.0)
    """
    a, b = apparent_wind_components(u, v, psi, U_T, dir_T)
    if _is_casadi(a, b):
        U_A = ca.sqrt(a**2 + b**2)
        g = ca.atan2(b, a)
        return U_A, ca.if_else(g < 0, g + 2 * ca.pi, g)
    U_A = np.hypot(a, b)
    g = np.mod(np.arctan2(b, a), 2 * np.pi)
    if np.ndim(g) == 0:
        return float(U_A), float(g)
    return U_A, g


def wind_coefficients(gamma_A: Any, coeffs: FujiwaraCoefficients) -> tuple[Any, Any, Any]:
    """C_X, C_Y, C_N at apparent wind angle ``gamma_A`` (seed Appendix, Fujiwara 1998).

    Parameters
    ----------
    gamma_A : float, array or CasADi
        Apparent wind FROM-direction relative to the bow, clockwise, rad.
    coeffs : FujiwaraCoefficients

    Returns
    -------
    C_X, C_Y, C_N : same type
        Non-dimensional coefficients (see :class:`FujiwaraCoefficients`).
    """
    cs = _is_casadi(gamma_A)
    cos, sin = (ca.cos, ca.sin) if cs else (np.cos, np.sin)
    g = 2 * math.pi - gamma_A
    c = coeffs
    CX = c.X0 + c.X1 * cos(g) + c.X3 * cos(3 * g) + c.X5 * cos(5 * g)
    CY = c.Y1 * sin(g) + c.Y3 * sin(3 * g) + c.Y5 * sin(5 * g)
    CN = c.N1 * sin(g) + c.N2 * sin(2 * g) + c.N3 * sin(3 * g)
    return CX, CY, CN


def wind_forces(
    u: Any,
    v: Any,
    psi: Any,
    U_T: Any,
    dir_T: Any,
    coeffs: FujiwaraCoefficients,
    A_T: float,
    A_L: float,
    L_OA: float,
    rho_air: float = RHO_AIR,
) -> tuple[Any, Any, Any]:
    """Wind surge force, sway force and yaw moment on the ship (seed Appendix).

    Parameters
    ----------
    u, v, psi, U_T, dir_T : float, array or CasADi
        Ship motion and true wind as in :func:`apparent_wind_components`: surge and
        sway velocity [m/s], heading [rad], true wind speed [m/s] and the direction
        it blows FROM [rad, clockwise from north].
    coeffs : FujiwaraCoefficients
        From :func:`fujiwara_coefficients`.
    A_T, A_L : float
        Transverse and lateral projected areas, m^2.
    L_OA : float
        Length overall (the moment's reference length), m.
    rho_air : float
        Air density, kg/m^3.

    Returns
    -------
    X, Y, N : same type
        Forces in N (body x forward, y starboard) and moment in N m (about the
        point whose velocity ``u``, ``v`` are; positive turns the bow to starboard).

    Notes
    -----
    With z = a + i b the apparent wind vector (:func:`apparent_wind_components`),
    U_A = |z| and gamma_A = arg z, each term U_A^2 cos(k (2 pi - gamma_A)) equals
    Re(z^k)/U_A^(k-2) and U_A^2 sin(k (2 pi - gamma_A)) equals -Im(z^k)/U_A^(k-2).
    The forces are evaluated this way with U_A replaced by
    sqrt(U_A^2 + eps^2), eps = 1e-4 m/s: identical to the atan2 form to a relative
    1e-8 at U_A = 1 mm/s, and unlike ``atan2`` finite with finite Jacobians at
    U_A = 0 (where the forces vanish).
    """
    a, b = apparent_wind_components(u, v, psi, U_T, dir_T)
    cs = _is_casadi(a, b)
    sqrt = ca.sqrt if cs else np.sqrt
    U2 = a**2 + b**2
    Us = sqrt(U2 + _EPS_WIND**2)
    # powers of z = a + i b
    re2, im2 = a * a - b * b, 2 * a * b
    re3, im3 = re2 * a - im2 * b, re2 * b + im2 * a
    re5, im5 = re3 * re2 - im3 * im2, re3 * im2 + im3 * re2
    c = coeffs
    # U_A^2 C_X etc., with g = 2 pi - gamma_A: cos(k g) = cos(k gamma), sin(k g) = -sin(k gamma)
    u2cx = c.X0 * U2 + c.X1 * a * Us + c.X3 * re3 / Us + c.X5 * re5 / Us**3
    u2cy = -(c.Y1 * b * Us + c.Y3 * im3 / Us + c.Y5 * im5 / Us**3)
    u2cn = -(c.N1 * b * Us + c.N2 * im2 + c.N3 * im3 / Us)
    q = 0.5 * rho_air
    return q * A_T * u2cx, q * A_L * u2cy, q * A_L * L_OA * u2cn
