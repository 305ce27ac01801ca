"""Low-speed four-quadrant MMG model (the seed paper's Appendix; Miyauchi et al. 2022).

Sources
-------
- Seed paper (Sawada et al., "Perspective on the Marine Simulator for Autonomous
  Vessel Development"), Appendix, eqs. for the 3-DOF motion, hull, propeller,
  rudder and wind; identical to Y. Miyauchi et al., J. Mar. Sci. Technol. 27
  (2022), doi:10.1007/s00773-022-00889-3.
- Hull: Y. Yoshimura, "Mathematical model for manoeuvring ship motion in
  shallow water (2nd report)", J. Kansai Soc. Nav. Archit. Japan 200 (1986);
  low-speed form with cross-flow drag integrals (Yoshimura 2009).
- Propeller four quadrants: Hasegawa (1994) / Kobayashi (1994) polynomials in
  J_s = u/(n D_p); side force and moment of the reversed propeller (Ueno 2001).
- Rudder: Yasukawa & Yoshimura (2015) standard MMG with Yoshimura (1978)
  low-speed inflow, Kitagawa et al. (2015) inflow behind a reversed propeller,
  atan2 inflow angle and Fujii's normal-force gradient 6.13 lambda/(2.25+lambda).
- Wind: Fujiwara, Ueno & Ikeda (1998) via :mod:`plants.wind`.
- Side thrusters: see :meth:`LowSpeedMMG.thruster_forces` (Chislett & Bjorheden 1966).

States ``x, y, psi, u, v, r`` (midship; v is v_m), inputs ``delta`` [rad], ``n``
[rps], ``n_bt`` and ``n_st`` (bow and stern thruster revolutions [rps], positive
pushes to starboard), disturbances ``wind_speed`` [m/s] and ``wind_dir`` [rad,
true, FROM which it blows, clockwise from north].

Where the Appendix is implicit or misprinted, this module follows the choices
below (each marked ``[resolved]`` in the code):

1. Drift angle beta in [0, pi] for the ahead/astern resistance blend: |beta| =
   acos(u/U), 0 going ahead, pi/2 in pure sway, pi going astern (the atan2 drift
   angle of the public implementation; the printed beta/pi would extrapolate).
2. 1 - w_P is clipped to [1e-3, 1] and is 1 for u <= 0 (Appendix: w_P = 0 for u < 0).
3. J_s = u/(n D_p) is never formed: every propeller term is written as n^2
   times a polynomial in J_s, i.e. as a polynomial in (n, u), and the J_s
   branch conditions are multiplied out by n D_p. At n = 0 the forces take their
   limits (continuous from n > 0 in the first quadrant).
4. Y_R = -(1 + a_H) F_N cos(delta) (standard MMG, Yasukawa & Yoshimura 2015 and
   the public implementation; the Appendix prints 1 - a_H).
5. Kitagawa's u_Rsq carries C_PR u^2 (dimensionally consistent, as implemented
   publicly; the Appendix prints C_PR u).
6. Y_P of the second quadrant is scaled by 0.5 rho L d (a force), N_P by
   0.5 rho L^2 d (the Appendix prints L^2 for both).
7. Square roots and the signed root of Kitagawa's model are regularised at
   1e-5 m/s and 1e-3 m/s so that values and Jacobians are finite at u = n = U = 0;
   F_N is written as U_R (u_R sin(delta) - v_R cos(delta)), which is the atan2
   form U_R^2 sin(delta - atan2(v_R, u_R)) exactly, without the atan2 singularity.
8. Yoshimura's inflow for n >= 0 is printed for u >= 0. In the second quadrant
   (u < 0, n >= 0) its squares are taken as signed squares x|x| and its root as
   the signed root, as in Kitagawa's form: identical for u >= 0; going astern
   with a weak jet the inflow stays astern-going (at n = 0, u_R = -1.11 |u|,
   near the fourth quadrant's u_R = u) instead of flipping to ahead-going.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from plants.core import Array, Plant, Signal, bracketed_root
from plants.errors import InputError
from plants.parameters import ParamSpec
from plants.signals import RUDDER, WIND_SIGNALS, earth_rates, planar_states
from plants.wind import FujiwaraCoefficients, fujiwara_coefficients, wind_forces

__all__ = ["LowSpeedMMG", "crossflow_integrals"]

_EPS_U = 1e-6  # m/s, speed regularisation sqrt(u^2 + v^2 + eps^2)
_EPS_SQRT = 1e-5  # m/s, sqrt(max(x, 0) + eps^2) - eps
_EPS_SGN = 1e-3  # m/s, signed root s / (s^2 + eps^4)^(1/4)
_EPS_T = 1e-9  # N, thrust regularisation of the jet-speed ratio


def _ssqrt(x: Any, eps: float = _EPS_SQRT) -> Any:
    """sqrt(max(x, 0)) with a finite slope at 0 (exact to eps^2/(2 sqrt x))."""
    return ca.sqrt(ca.fmax(x, 0.0) + eps**2) - eps


def _sgnsqrt(s: Any, eps: float = _EPS_SGN) -> Any:
    """sgn(s) sqrt(|s|) with a finite slope 1/eps at 0: s / (s^2 + eps^4)^(1/4).

    The fourth root is taken as two square roots (a hardware instruction each,
    several times cheaper than ``pow`` in compiled code; equal to round-off).
    """
    return s / ca.sqrt(ca.sqrt(s**2 + eps**4))


def crossflow_integrals(a: Any, c_Y: Any, c_N: Any, L: Any) -> tuple[Any, Any]:
    """Exact cross-flow drag integrals of Yoshimura's hull model.

    I = int_{-L/2}^{L/2} |a + b x| (a + b x) dx with b = 2 c_Y / L, and
    J = int_{-L/2}^{L/2} |a + b x| (a + b x) x dx with b = 2 c_N / L.

    Parameters
    ----------
    a : float or CasADi
        Sway velocity at midship v_m, m/s.
    c_Y, c_N : float or CasADi
        Half-length cross-flow velocity C_rY r L/2 and C_rN r L/2, m/s.
    L : float or CasADi
        Ship length L_pp, m.

    Returns
    -------
    I : same type
        (m/s)^2 m.
    J : same type
        (m/s)^2 m^2.

    Notes
    -----
    With s = a + b x the integrand is sgn(s) s^2 and sgn(s) s^2 (s - a)/b, whose
    antiderivatives are sgn(s) s^3/3 and sgn(s) s^4/4. When s keeps its sign
    along the hull (|a| >= |c|), I = sgn(a) L (a^2 + c^2/3) and J = |a| c L^2/3
    (no division: exact at r = 0); when it changes sign (|a| < |c|),
    I = a L (a^2 + 3 c^2)/(3 |c|) and J = sgn(c) L^2 (3 c^4 + 6 a^2 c^2 - a^4)/(24 c^2),
    where |c| > |a| >= 0. Both pieces agree in value and slope at |a| = |c|.
    """
    cs = any(isinstance(z, ca.SX | ca.MX | ca.DM) for z in (a, c_Y, c_N, L))
    if not cs:
        a, c_Y, c_N, L = (ca.DM(float(z)) for z in (a, c_Y, c_N, L))
    same_Y = ca.fabs(a) >= ca.fabs(c_Y)
    cY = ca.fmax(ca.fabs(c_Y), 1e-300)
    I_same = ca.sign(a) * L * (a**2 + c_Y**2 / 3.0)
    I_cross = a * L * (a**2 + 3.0 * c_Y**2) / (3.0 * cY)
    I = ca.if_else(same_Y, I_same, I_cross)
    same_N = ca.fabs(a) >= ca.fabs(c_N)
    cN2 = ca.fmax(c_N**2, 1e-300)
    J_same = ca.fabs(a) * c_N * L**2 / 3.0
    J_cross = ca.sign(c_N) * L**2 * (3.0 * c_N**4 + 6.0 * a**2 * c_N**2 - a**4) / (24.0 * cN2)
    J = ca.if_else(same_N, J_same, J_cross)
    if not cs:
        return float(I), float(J)
    return I, J


def _spec(unit: str, text: str, check: str = "any", default: float | None = None) -> ParamSpec:
    return ParamSpec(unit, text, check, default)  # type: ignore[arg-type]


_PARAMS: dict[str, ParamSpec] = {
    # principal particulars
    "L": _spec("m", "length between perpendiculars L_pp", "positive"),
    "B": _spec("m", "breadth", "positive"),
    "d": _spec("m", "draught", "positive"),
    "rho": _spec("kg/m^3", "water density", "positive"),
    "m_nd": _spec("-", "mass m' = m/(0.5 rho L^2 d)", "positive"),
    "xG_nd": _spec("-", "centre of gravity x_G/L, forward of midship", "any"),
    "mx_nd": _spec("-", "surge added mass m'_x", "nonnegative"),
    "my_nd": _spec("-", "sway added mass m'_y", "nonnegative"),
    "IJz_nd": _spec("-", "(I_zG + J_z)' by 0.5 rho L^4 d", "positive"),
    # hull (Yoshimura)
    "X0F": _spec("-", "ahead resistance X'_0(F)", "nonpositive"),
    "X0A": _spec("-", "astern resistance X'_0(A)", "nonpositive"),
    "Xvr": _spec("-", "X'_vr", "any"),
    "Yv": _spec("-", "Y'_v", "any"),
    "Yr": _spec("-", "Y'_r", "any"),
    "Nv": _spec("-", "N'_v", "any"),
    "Nr": _spec("-", "N'_r", "any"),
    "C_D": _spec("-", "cross-flow drag coefficient C_D", "nonnegative"),
    "C_rY": _spec("-", "cross-flow correction C_rY", "any"),
    "C_rN": _spec("-", "cross-flow correction C_rN", "any"),
    # propeller
    "D_p": _spec("m", "propeller diameter", "positive"),
    "pitch_ratio": _spec("-", "pitch ratio P/D", "positive"),
    "k0": _spec("-", "K_T(J) = k0 + k1 J + k2 J^2", "any"),
    "k1": _spec("-", "K_T polynomial k1", "any"),
    "k2": _spec("-", "K_T polynomial k2", "any"),
    "t_P": _spec("-", "thrust deduction (n >= 0)", "fraction"),
    "w_P0": _spec("-", "wake fraction at v = r = 0", "fraction"),
    "tau_P": _spec("-", "wake vs drift, linear (tau)", "any"),
    "C_P": _spec("-", "wake vs drift, quadratic C'_P", "any"),
    "xP_nd": _spec("-", "propeller position x'_P", "any"),
    **{f"A{i}": _spec("-", f"propeller side-force coefficient A{i}") for i in range(1, 9)},
    **{f"B{i}": _spec("-", f"propeller yaw-moment coefficient B{i}") for i in range(1, 9)},
    "C3": _spec("-", "reverse thrust K_T for J_s < C10", "any"),
    "C6": _spec("-", "reverse thrust C6 + C7 J_s for J_s >= C10", "any"),
    "C7": _spec("-", "reverse thrust slope C7", "any"),
    "C10": _spec("-", "reverse thrust J_s breakpoint C10", "nonpositive"),
    # rudder
    "A_R": _spec("m^2", "rudder area", "positive"),
    "lambda_R": _spec("-", "rudder aspect ratio", "positive"),
    "xR_nd": _spec("-", "rudder position x_R/L", "any"),
    "t_R": _spec("-", "steering resistance deduction t_R", "fraction"),
    "a_H": _spec("-", "rudder-hull interaction a_H", "any"),
    "xH_nd": _spec("-", "position of the hull's additional force x'_H", "any"),
    "lR_nd": _spec("-", "effective rudder position l'_R", "any"),
    "k_x": _spec("-", "propeller-induced rudder inflow k_x (n >= 0)", "any"),
    "k_xPR": _spec("-", "rudder inflow factor, propeller reversed", "any"),
    "epsilon": _spec("-", "wake ratio epsilon", "positive"),
    "C_PR": _spec("-", "Kitagawa's correction C_PR", "any"),
    "gamma_N": _spec("-", "flow straightening for v_m + x_R r < 0", "nonnegative"),
    "gamma_P": _spec("-", "flow straightening for v_m + x_R r >= 0", "nonnegative"),
    # wind geometry (Fujiwara)
    "A_T": _spec("m^2", "transverse projected wind area", "positive"),
    "A_L": _spec("m^2", "lateral projected wind area", "positive"),
    "A_OD": _spec("m^2", "lateral area of superstructure", "positive"),
    "LCW": _spec("m", "midship to centre of A_L (C), forward positive", "any"),
    "LCBR": _spec("m", "midship to centre of superstructure (C_BR)", "any"),
    "H_BR": _spec("m", "height of superstructure top", "positive"),
    "H_C": _spec("m", "height of centre of A_L", "positive"),
    "L_OA": _spec("m", "length overall", "positive"),
    "rho_air": _spec("kg/m^3", "air density", "positive", 1.225),
    # side thrusters (assumptions, see the ship file)
    "D_bt": _spec("m", "bow thruster diameter", "positive"),
    "D_st": _spec("m", "stern thruster diameter", "positive"),
    "xbt_nd": _spec("-", "bow thruster position x/L", "any"),
    "xst_nd": _spec("-", "stern thruster position x/L", "any"),
    "KT0_bt": _spec("-", "bow thruster bollard thrust coefficient", "nonnegative"),
    "KT0_st": _spec("-", "stern thruster bollard thrust coefficient", "nonnegative"),
    "thr_fmin": _spec("-", "minimum thruster effectiveness vs speed", "fraction"),
    "thr_smin": _spec("-", "u/V_jet at the minimum effectiveness", "positive"),
    "n_bt_max": _spec("rps", "bow thruster revolution limit", "positive"),
    "n_st_max": _spec("rps", "stern thruster revolution limit", "positive"),
    # operation
    "U0": _spec("m/s", "representative service speed of the model tests", "positive"),
    "n_max": _spec("rps", "propeller revolution limit (both directions)", "positive"),
    "delta_max": _spec("rad", "rudder angle limit", "positive"),
    "delta_rate": _spec("rad/s", "rudder rate limit", "positive"),
}


class LowSpeedMMG(Plant):
    """Low-speed 4-quadrant MMG model with wind and side thrusters (seed Appendix).

    Parameters
    ----------
    params : ParameterSet
        Validated parameters (``plants/data/esso-osaka-3m.toml``).

    Notes
    -----
    Equations of motion at midship (seed Appendix, eq. MMGdynamics):
    (m + m_x) u' - (m + m_y) v r - x_G m r^2 = X,
    (m + m_y) v' + (m + m_x) u r + x_G m r' = Y,
    (I_zG + J_z + x_G^2 m) r' + x_G m (v' + u r) = N.
    """

    MODEL = "mmg-lowspeed"
    FAMILY = "mmg"
    ORIGIN = "midship"
    STATES = planar_states("midship", u="surge velocity", v="sway velocity at midship v_m")
    INPUTS = (
        RUDDER,
        Signal("n", "rps", "propeller revolutions (negative astern)"),
        Signal("n_bt", "rps", "bow thruster revolutions (positive pushes the bow to starboard)"),
        Signal("n_st", "rps", "stern thruster revolutions (positive pushes to starboard)"),
    )
    DISTURBANCES = WIND_SIGNALS
    PARAMETERS = _PARAMS

    @cached_property
    def wind_coefficients(self) -> FujiwaraCoefficients:
        """Fujiwara coefficients from the ship's wind geometry."""
        p = self.p
        return fujiwara_coefficients(p["A_T"], p["A_L"], p["A_OD"], p["LCW"], p["LCBR"],
                                     p["H_BR"], p["H_C"], p["B"], p["L_OA"])

    def input_bounds(self) -> tuple[Array, Array]:
        """Rudder, propeller and thruster limits from the parameters."""
        p = self.p
        hi = np.array([p["delta_max"], p["n_max"], p["n_bt_max"], p["n_st_max"]])
        return -hi, hi

    # ----------------------------------------------------------- components
    def hull_forces(self, u: Any, v: Any, r: Any, p: Mapping[str, Any]) -> tuple[Any, Any, Any]:
        """Yoshimura's low-speed hull forces X_H, Y_H [N] and N_H [N m] (seed Appendix)."""
        L, d, rho = p["L"], p["d"], p["rho"]
        U = ca.sqrt(u**2 + v**2 + _EPS_U**2)
        beta_abs = ca.acos(u / U)  # [resolved 1] |beta| in [0, pi]
        X0 = p["X0F"] + (p["X0A"] - p["X0F"]) * beta_abs / math.pi
        I, _ = crossflow_integrals(v, p["C_rY"] * r * L / 2, p["C_rY"] * r * L / 2, L)
        _, J = crossflow_integrals(v, p["C_rN"] * r * L / 2, p["C_rN"] * r * L / 2, L)
        q = 0.5 * rho * L * d
        XH = q * (X0 * u * U + p["Xvr"] * L * v * r)
        YH = q * (p["Yv"] * v * ca.fabs(u) + p["Yr"] * L * r * u - p["C_D"] / L * I)
        NH = q * L * (p["Nv"] * v * u + p["Nr"] * L * r * ca.fabs(u) - p["C_D"] / L**2 * J)
        return XH, YH, NH

    def propeller_forces(
        self, u: Any, v: Any, r: Any, n: Any, p: Mapping[str, Any]
    ) -> tuple[Any, Any, Any, Any]:
        """Four-quadrant propeller forces X_P, Y_P [N], N_P [N m] and 1 - w_P.

        First and second quadrants (n >= 0): X_P = rho n^2 D^4 (1 - t_P) K_T(J_P),
        J_P = (1 - w_P) u/(n D); Y_P, N_P = 0 for u >= 0 and Ueno's polynomials
        in J_s for u < 0. Third and fourth (n < 0): Hasegawa's C3/C6/C7/C10 thrust
        (t_P = 0) and the A1..A5, B1..B5 pieces in J_s. All as polynomials in
        (n, u) [resolved 3].
        """
        L, d, rho, D = p["L"], p["d"], p["rho"], p["D_p"]
        P = p["pitch_ratio"] * D
        U = ca.sqrt(u**2 + v**2 + _EPS_U**2)
        vp = (v + p["xP_nd"] * r * L) / U  # v'_m + x'_P r'
        omw = 1.0 - p["w_P0"] + p["tau_P"] * ca.fabs(vp) + p["C_P"] * vp**2
        omw = ca.if_else(u > 0, ca.fmin(ca.fmax(omw, 1e-3), 1.0), 1.0)  # [resolved 2]
        up = omw * u
        nD = n * D
        # n >= 0: rho D^4 n^2 (1 - t_P) K_T(J_P) with n^2 K_T = k0 n^2 + k1 n up/D + k2 up^2/D^2
        n2KT_D2 = p["k0"] * nD**2 + p["k1"] * nD * up + p["k2"] * up**2  # n^2 D^2 K_T, (m/s)^2
        XP_ahead = rho * D**2 * (1.0 - p["t_P"]) * n2KT_D2
        # n < 0: J_s >= C10  <=>  u <= C10 n D (n D < 0)
        XP_rev = rho * D**2 * ca.if_else(
            u <= p["C10"] * nD, p["C6"] * nD**2 + p["C7"] * nD * u, p["C3"] * nD**2
        )
        XP = ca.if_else(n >= 0, XP_ahead, XP_rev)
        # Y_P, N_P, second quadrant: (nP)^2 (A6 Js^2 + A7 Js + A8), Js = u/(nD)
        ratio = P / D
        qY, qN = 0.5 * rho * L * d, 0.5 * rho * L**2 * d  # [resolved 6]
        poly2_A = p["A6"] * ratio**2 * u**2 + p["A7"] * ratio * P * n * u + p["A8"] * (n * P) ** 2
        poly2_B = p["B6"] * ratio**2 * u**2 + p["B7"] * ratio * P * n * u + p["B8"] * (n * P) ** 2
        YP_fwd = ca.if_else(u >= 0, 0.0, qY * poly2_A)
        NP_fwd = ca.if_else(u >= 0, 0.0, qN * poly2_B)
        # reversed propeller: Js < -0.35 <=> u > 0.35 |n| D;  Js > -0.06 <=> u < 0.06 |n| D
        aD = ca.fabs(nD)

        def rev(c1: Any, c2: Any, c3: Any, c4: Any, c5: Any) -> Any:
            mid = c1 * nD**2 + c2 * nD * u
            low = c3 * nD**2 + c4 * nD * u
            return ca.if_else(u > 0.35 * aD, low, ca.if_else(u < 0.06 * aD, c5 * nD**2, mid))

        YP_rev = qY * rev(p["A1"], p["A2"], p["A3"], p["A4"], p["A5"])
        NP_rev = qN * rev(p["B1"], p["B2"], p["B3"], p["B4"], p["B5"])
        YP = ca.if_else(n >= 0, YP_fwd, YP_rev)
        NP = ca.if_else(n >= 0, NP_fwd, NP_rev)
        return XP, YP, NP, omw

    def rudder_forces(
        self, u: Any, v: Any, r: Any, delta: Any, n: Any, XP: Any, omw: Any,
        p: Mapping[str, Any],
    ) -> tuple[Any, Any, Any]:
        """Rudder forces X_R, Y_R [N], N_R [N m] (seed Appendix, item 3)."""
        L, rho, D = p["L"], p["rho"], p["D_p"]
        eps = p["epsilon"]
        H_R = ca.sqrt(p["A_R"] * p["lambda_R"])
        eta = D / H_R
        x_R, l_R, x_H = p["xR_nd"] * L, p["lR_nd"] * L, p["xH_nd"] * L
        up = omw * u
        # n >= 0: Yoshimura's low-speed inflow; 8 K_T (nD)^2 = 8 X_P/(rho D^2 (1 - t_P))
        n2KT_D2 = XP / (rho * D**2 * (1.0 - p["t_P"]))
        kappa = p["k_x"] / eps
        jet = _ssqrt(up**2 + 8.0 * n2KT_D2 / math.pi) - up
        core = up + kappa * jet
        # [resolved 8] signed squares and signed root: the printed formula for u >= 0
        uR_ahead = eps * _sgnsqrt(eta * core * ca.fabs(core) + (1.0 - eta) * up * ca.fabs(up),
                                  1e-4)
        # n < 0, u >= 0: Kitagawa; n D sqrt(8|K_T|/pi) = -sqrt(8 |X_P| / (pi rho D^2))
        u2 = u * eps * omw
        u1 = u2 - p["k_xPR"] * _ssqrt(8.0 * ca.fabs(XP) / (math.pi * rho * D**2))
        uRsq = eta * u1 * ca.fabs(u1) + (1.0 - eta) * u2 * ca.fabs(u2) + p["C_PR"] * u**2
        uR_kit = _sgnsqrt(uRsq)  # [resolved 5, 7]
        uR = ca.if_else(n >= 0, uR_ahead, ca.if_else(u >= 0, uR_kit, u))  # 4th quadrant: u
        vR = ca.if_else(v + x_R * r >= 0, -p["gamma_P"] * (v + l_R * r),
                        -p["gamma_N"] * (v + l_R * r))
        UR = _ssqrt(uR**2 + vR**2)
        f_alpha = 6.13 * p["lambda_R"] / (2.25 + p["lambda_R"])  # Fujii
        # F_N = 0.5 rho A_R U_R^2 f_alpha sin(delta - atan2(v_R, u_R))  [resolved 7]
        FN = 0.5 * rho * p["A_R"] * f_alpha * UR * (uR * ca.sin(delta) - vR * ca.cos(delta))
        XR = -(1.0 - p["t_R"]) * FN * ca.sin(delta)
        YR = -(1.0 + p["a_H"]) * FN * ca.cos(delta)  # [resolved 4]
        NR = -(x_R + p["a_H"] * x_H) * FN * ca.cos(delta)
        return XR, YR, NR

    def thruster_forces(
        self, u: Any, n_bt: Any, n_st: Any, p: Mapping[str, Any]
    ) -> tuple[Any, Any]:
        """Side force Y_T [N] and yaw moment N_T [N m] of the bow and stern thrusters.

        Bollard thrust T_0 = rho D^4 K_T0 n |n| (positive n pushes to starboard).
        Effectiveness falls with forward speed and recovers at higher speed
        (Chislett & Bjorheden 1966, Int. Shipbuild. Prog. 13(145) 1967: the
        turning moment of a bow thruster fell to about 50 % at 4 knots and
        regained its zero-speed value by 15 knots; Beveridge 1972 plots the
        same against u/V_jet). Modelled as

            T = T_0 [1 - (1 - f_min) s^2 exp(1 - s^2)],  s = |u| / (s_min V_jet),

        with V_jet = sqrt(|T_0| / (rho pi D^2/4)) (momentum theory): the factor is 1
        at u = 0, f_min at u = s_min V_jet and back to 1 for u >> s_min V_jet. The
        same factor scales force and moment; f_min, s_min and K_T0 are assumptions
        (the ship file says so).
        """
        rho = p["rho"]
        out_Y, out_N = 0.0, 0.0
        for nn, D, KT0, xnd in ((n_bt, p["D_bt"], p["KT0_bt"], p["xbt_nd"]),
                                (n_st, p["D_st"], p["KT0_st"], p["xst_nd"])):
            T0 = rho * D**4 * KT0 * nn * ca.fabs(nn)
            area = math.pi * D**2 / 4.0
            s2 = u**2 * rho * area / (p["thr_smin"] ** 2 * (ca.fabs(T0) + _EPS_T))
            T = T0 * (1.0 - (1.0 - p["thr_fmin"]) * s2 * ca.exp(1.0 - s2))
            out_Y = out_Y + T
            out_N = out_N + xnd * p["L"] * T
        return out_Y, out_N

    # -------------------------------------------------------------- dynamics
    def dynamics(self, x: Any, u: Any, w: Any, p: Mapping[str, Any]) -> Any:
        psi, uu, v, r = x[2], x[3], x[4], x[5]
        delta, n, n_bt, n_st = u[0], u[1], u[2], u[3]
        L, d, rho = p["L"], p["d"], p["rho"]
        XH, YH, NH = self.hull_forces(uu, v, r, p)
        XP, YP, NP, omw = self.propeller_forces(uu, v, r, n, p)
        XR, YR, NR = self.rudder_forces(uu, v, r, delta, n, XP, omw, p)
        YT, NT = self.thruster_forces(uu, n_bt, n_st, p)
        if isinstance(p.get("A_T"), float) and p is self.p:
            coeffs = self.wind_coefficients
        else:
            coeffs = fujiwara_coefficients(p["A_T"], p["A_L"], p["A_OD"], p["LCW"], p["LCBR"],
                                           p["H_BR"], p["H_C"], p["B"], p["L_OA"])
        XA, YA, NA = wind_forces(uu, v, psi, w[0], w[1], coeffs, p["A_T"], p["A_L"],
                                 p["L_OA"], p["rho_air"])
        X = XH + XP + XR + XA
        Y = YH + YP + YR + YA + YT
        N = NH + NP + NR + NA + NT
        qm = 0.5 * rho * L**2 * d
        m, mx, my = p["m_nd"] * qm, p["mx_nd"] * qm, p["my_nd"] * qm
        Iz = p["IJz_nd"] * qm * L**2
        xG = p["xG_nd"] * L
        udot = (X + (m + my) * v * r + xG * m * r**2) / (m + mx)
        # [[m+my, xG m], [xG m, Iz + xG^2 m]] [v', r'] = [Y - (m+mx) u r, N - xG m u r]
        a11, a12, a22 = m + my, xG * m, Iz + xG**2 * m
        b1 = Y - (m + mx) * uu * r
        b2 = N - xG * m * uu * r
        det = a11 * a22 - a12**2
        vdot = (a22 * b1 - a12 * b2) / det
        rdot = (a11 * b2 - a12 * b1) / det
        return ca.vertcat(*earth_rates(psi, uu, v, r), udot, vdot, rdot)

    # ------------------------------------------------------------- helpers
    def surge_force(self, speed: float, n: float) -> float:
        """Net surge force X, N, in a straight run at ``speed`` m/s with ``n`` rps."""
        xdot = self.rhs([0, 0, 0, speed, 0, 0], [0.0, n, 0.0, 0.0])
        qm = 0.5 * self.p["rho"] * self.p["L"] ** 2 * self.p["d"]
        return float(xdot[3] * (self.p["m_nd"] + self.p["mx_nd"]) * qm)

    def straight_run(self, speed: float) -> tuple[Array, Array]:
        """Self-propulsion point: the rpm that holds ``speed`` m/s ahead, no wind.

        Raises
        ------
        InputError
            ``speed`` not finite and > 0, or not reachable within ``n_max``.
        """
        U = float(speed)
        if not math.isfinite(U) or U <= 0:
            raise InputError(f"speed = {speed!r} m/s: expected a finite number > 0")
        nmax = self.p["n_max"]
        msg = f"speed = {U} m/s cannot be held by {self.name} with n <= n_max = {nmax} rps"
        n0 = bracketed_root(lambda n: self.surge_force(U, n), 0.0, nmax, lambda *_: msg,
                            xtol=1e-12)
        return np.array([0.0, 0.0, 0.0, U, 0.0, 0.0]), np.array([0.0, n0, 0.0, 0.0])

    def outline(self) -> Array:
        """Tanker outline (full block), body coordinates, m."""
        L, B = self.length, self.beam
        xs = np.array([0.5, 0.42, -0.45, -0.5, -0.5, -0.45, 0.42, 0.5]) * L
        ys = np.array([0.0, 0.5, 0.5, 0.35, -0.35, -0.5, -0.5, 0.0]) * B
        return np.column_stack([xs, ys])
