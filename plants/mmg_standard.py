"""Standard MMG model of a single-screw, single-rudder ship (Yasukawa & Yoshimura 2015).

Source
------
H. Yasukawa, Y. Yoshimura, "Introduction of MMG standard method for ship
maneuvering predictions", J. Mar. Sci. Technol. 20:37-52 (2015),
doi:10.1007/s00773-014-0293-y (below "YY2015"); coefficients of the KVLCC2 in
their Tables 1-3. Comments cite the
equations: eq. (4) (motion equations) and eq. (16) (wake change) by number, as
the reference file gives them; the other terms by the name of the YY2015
sub-model they belong to ("hull force", "propeller force", "rudder force"),
because their printed equation numbers could not be re-checked for this
implementation (no copy of the paper's text at hand).

Model (3 DOF, origin at midship, body x forward, y starboard, z down):

- motion equations with added masses on the left-hand side, eq. (4);
- hull forces: polynomials in v'_m = v_m/U and r' = r L/U, the KVLCC2 set of
  Table 3 (R'_0 the straight-run resistance);
- propeller: X_P = (1 - t_P) rho n^2 D_P^4 K_T(J_P), K_T a quadratic in J_P,
  with the wake change in manoeuvring motion of eq. (16),
  (1 - w_P)/(1 - w_P0) = 1 + (1 - exp(-C1 |beta_P|)) (C2 - 1),
  beta_P = beta - x'_P r', C1 = 2.0, C2 = 1.6 (beta_P > 0) or 1.1 (beta_P < 0).
  The simplified wake w_P = w_P0 exp(-4 beta_P^2) of some implementations is
  NOT used; nor are the variants x'_P = -0.69/-0.65, w_P0 = 0.35, k2 = -0.1359;
- rudder: normal force F_N = 0.5 rho A_R U_R^2 f_alpha sin(alpha_R), inflow
  u_R from the propeller slipstream (momentum theory with kappa, eta, epsilon),
  v_R = U gamma_R beta_R with the flow-straightening coefficient gamma_R chosen
  by the sign of beta_R = beta - l'_R r'.

Sign convention: positive rudder angle delta gives a positive (starboard) yaw
moment, as in YY2015 and the workbench. Drift angle beta = atan(-v_m/u).

Environment (workbench additions, not part of YY2015):

- current (uniform, constant in the earth frame): the hydrodynamic forces are
  functions of the velocity relative to the water; for a uniform current the
  rigid-body plus added-mass equations hold in the relative velocity (Fossen,
  Handbook of Marine Craft Hydrodynamics, 2nd ed. 2021, Sect. 10.3), so the
  plant solves eq. (4) in (u_r, v_r, r) and adds the rotation of the current
  vector in the body frame, d(u_c, v_c)/dt = (r v_c, -r u_c);
- wind: Fujiwara et al. (1998) via :mod:`plants.wind`, acting at midship, from
  the ship's velocity relative to the air (ground velocity and true wind).
- external forces (only on the copy from :meth:`StandardMMG.with_environment_loads`):
  ``X_ext``, ``Y_ext``, ``N_ext`` at midship added to X, Y, N (wave drift loads).

Numerical choices (documented, not in YY2015): U is regularised as
sqrt(u^2 + v^2 + eps^2) with eps = 1e-3 U0 so that the polynomials stay finite
when the ship stops; thrust is written as
rho D^4 (k0 n|n| + k1 |n| u_P/D + k2 u_P^2/D^2), which equals YY2015's
rho n^2 D^4 K_T(J_P) for n >= 0 and is a continuous (unvalidated) extension
for the astern propeller of the crash stop; the slipstream term uses the
equivalent form sqrt(u_P^2 + 8 T/(pi rho D^2)) (clipped at 0) instead of
sqrt(1 + 8 K_T/(pi J^2)), finite at J = 0.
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
from plants.signals import (
    CURRENT_SIGNALS,
    FORCE_SIGNALS,
    RUDDER,
    WIND_SIGNALS,
    earth_rates,
    planar_states,
)
from plants.wind import FujiwaraCoefficients, fujiwara_coefficients, wind_forces

__all__ = ["StandardMMG", "ittc57_cf", "full_scale_resistance"]


def ittc57_cf(reynolds: float) -> float:
    """ITTC-1957 model-ship correlation line C_F = 0.075/(log10 Re - 2)^2.

    Parameters
    ----------
    reynolds : float
        Reynolds number U L / nu (> 100).

    Returns
    -------
    float
        Frictional resistance coefficient (by 0.5 rho S U^2), non-dimensional.
    """
    if not reynolds > 100.0:
        raise InputError(f"reynolds = {reynolds!r}: expected a Reynolds number > 100")
    return 0.075 / (math.log10(reynolds) - 2.0) ** 2


def full_scale_resistance(
    R0_model: float,
    scale: float,
    L_model: float,
    d_model: float,
    S_model: float,
    U_model: float,
    form_factor: float,
    nu_model: float,
    nu_ship: float,
    delta_cf: float = 0.0,
) -> float:
    """Full-scale R'_0 from a model-scale R'_0 by the ITTC-1978 form-factor method.

    C_T,s = C_T,m - (1 + k)(C_F,m - C_F,s) + Delta C_F, with C_T = R'_0 L d / S and
    C_F from :func:`ittc57_cf`; Froude scaling U_s = U_m sqrt(scale).

    Parameters
    ----------
    R0_model : float
        Model-scale R'_0 = R/(0.5 rho L d U^2), non-dimensional.
    scale : float
        Geometric scale ratio L_s/L_m.
    L_model, d_model : float
        Model length and draught, m.
    S_model : float
        Model wetted surface, m^2.
    U_model : float
        Model speed, m/s.
    form_factor : float
        Form factor k (1 + k multiplies C_F), non-dimensional.
    nu_model, nu_ship : float
        Kinematic viscosities of tank and sea water, m^2/s.
    delta_cf : float
        Roughness allowance Delta C_F, non-dimensional.

    Returns
    -------
    float
        Full-scale R'_0 (by 0.5 rho L_s d_s U_s^2), non-dimensional.
    """
    ct_m = R0_model * L_model * d_model / S_model
    re_m = U_model * L_model / nu_model
    re_s = U_model * math.sqrt(scale) * L_model * scale / nu_ship
    ct_s = ct_m - (1.0 + form_factor) * (ittc57_cf(re_m) - ittc57_cf(re_s)) + delta_cf
    # S/(L d) is scale invariant
    return ct_s * S_model / (L_model * d_model)


_P = ParamSpec
_PARAMS: dict[str, ParamSpec] = {
    # principal particulars (YY2015 Table 1)
    "L": _P("m", "length between perpendiculars L_pp", "positive"),
    "B": _P("m", "breadth B", "positive"),
    "d": _P("m", "draught d", "positive"),
    "volume": _P("m^3", "displacement volume nabla", "positive"),
    "x_G": _P("m", "longitudinal centre of gravity from midship, forward positive", "any"),
    "D_P": _P("m", "propeller diameter D_P", "positive"),
    "H_R": _P("m", "rudder span H_R", "positive"),
    "A_R": _P("m^2", "rudder profile area A_R", "positive"),
    "rho": _P("kg/m^3", "water density", "positive"),
    "k_zz": _P("-", "yaw radius of gyration in L (I_zG = m (k_zz L)^2)", "positive", 0.25),
    # added masses (Table 3)
    "m_x_p": _P("-", "added mass m'_x (by 0.5 rho L^2 d)", "nonnegative"),
    "m_y_p": _P("-", "added mass m'_y (by 0.5 rho L^2 d)", "nonnegative"),
    "J_z_p": _P("-", "added yaw moment of inertia J'_z (by 0.5 rho L^4 d)", "nonnegative"),
    # hull (Table 3)
    "R0_p": _P("-", "straight-run resistance R'_0 (by 0.5 rho L d U^2)", "positive"),
    "X_vv": _P("-", "X'_vv", "any"), "X_vr": _P("-", "X'_vr", "any"),
    "X_rr": _P("-", "X'_rr", "any"), "X_vvvv": _P("-", "X'_vvvv", "any"),
    "Y_v": _P("-", "Y'_v", "any"), "Y_r": _P("-", "Y'_r", "any"),
    "Y_vvv": _P("-", "Y'_vvv", "any"), "Y_vvr": _P("-", "Y'_vvr", "any"),
    "Y_vrr": _P("-", "Y'_vrr", "any"), "Y_rrr": _P("-", "Y'_rrr", "any"),
    "N_v": _P("-", "N'_v", "any"), "N_r": _P("-", "N'_r", "any"),
    "N_vvv": _P("-", "N'_vvv", "any"), "N_vvr": _P("-", "N'_vvr", "any"),
    "N_vrr": _P("-", "N'_vrr", "any"), "N_rrr": _P("-", "N'_rrr", "any"),
    # propeller (Table 3, eq. 16)
    "t_P": _P("-", "thrust deduction t_P", "fraction"),
    "w_P0": _P("-", "wake fraction in straight run w_P0", "fraction"),
    "x_P_p": _P("-", "x'_P, propeller position in beta_P = beta - x'_P r'", "any"),
    "k0": _P("-", "K_T = k0 + k1 J + k2 J^2: k0", "any"),
    "k1": _P("-", "K_T: k1", "any"),
    "k2": _P("-", "K_T: k2", "any"),
    "C1": _P("-", "wake-change coefficient C1 of eq. (16)", "nonnegative"),
    "C2_plus": _P("-", "wake-change coefficient C2 for beta_P > 0", "positive"),
    "C2_minus": _P("-", "wake-change coefficient C2 for beta_P < 0", "positive"),
    # rudder (Table 3)
    "t_R": _P("-", "steering resistance deduction t_R", "fraction"),
    "a_H": _P("-", "rudder force increase factor a_H", "any"),
    "x_H_p": _P("-", "x'_H, position of the additional lateral force", "any"),
    "x_R_p": _P("-", "x'_R, rudder position", "any"),
    "epsilon": _P("-", "wake ratio epsilon = (1 - w_R)/(1 - w_P)", "positive"),
    "kappa": _P("-", "slipstream coefficient kappa", "positive"),
    "l_R_p": _P("-", "l'_R, effective rudder position in beta_R", "any"),
    "f_alpha": _P("-", "rudder lift gradient f_alpha", "positive"),
    "gamma_R_plus": _P("-", "flow straightening gamma_R for beta_R > 0", "nonnegative"),
    "gamma_R_minus": _P("-", "flow straightening gamma_R for beta_R < 0", "nonnegative"),
    # operation
    "U0": _P("m/s", "service speed", "positive"),
    "delta_max": _P("rad", "rudder angle limit", "positive"),
    "delta_rate": _P("rad/s", "rudder rate limit", "positive"),
    "n_max": _P("rps", "propeller rate limit (magnitude)", "positive"),
    # above-water geometry for Fujiwara's wind model
    "L_OA": _P("m", "length overall (wind moment reference)", "positive"),
    "A_T": _P("m^2", "transverse projected area above water", "positive"),
    "A_L": _P("m^2", "lateral projected area above water", "positive"),
    "A_OD": _P("m^2", "lateral area of superstructure", "positive"),
    "C_wind": _P("m", "centre of A_L from midship, forward positive", "any"),
    "C_BR": _P("m", "centre of the superstructure area from midship", "any"),
    "H_BR": _P("m", "height of the superstructure top above water", "positive"),
    "H_C": _P("m", "height of the centre of A_L above water", "positive"),
}


class StandardMMG(Plant):
    """Standard MMG 3-DOF plant (YY2015) with current and Fujiwara wind.

    States ``x, y, psi, u, v, r`` (midship; ``v`` is v_m), inputs ``delta``
    [rad] and ``n`` [rps], disturbances ``wind_speed`` [m/s], ``wind_dir``
    [rad, direction the true wind comes FROM, clockwise from north],
    ``current_speed`` [m/s] and ``current_dir`` [rad, direction the current
    flows TOWARDS, clockwise from north].

    Parameters
    ----------
    params : ParameterSet
        A ship file with ``model = "mmg-standard"`` (e.g. ``kvlcc2``).
    """

    MODEL = "mmg-standard"
    FAMILY = "mmg"
    ORIGIN = "midship"
    STATES = planar_states("midship", v="sway velocity of midship over ground (v_m)")
    INPUTS = (
        RUDDER,
        Signal("n", "rps", "propeller revolutions per second"),
    )
    DISTURBANCES = (*WIND_SIGNALS, *CURRENT_SIGNALS)
    PARAMETERS = _PARAMS

    def with_environment_loads(self) -> StandardMMG:
        """A copy that also takes the external body-frame forces ``X_ext``, ``Y_ext``,
        ``N_ext`` at midship (after wind and current; e.g. wave drift loads)."""
        new = type(self)(self.params)
        new.DISTURBANCES = (*WIND_SIGNALS, *CURRENT_SIGNALS, *FORCE_SIGNALS)
        return new

    def input_bounds(self) -> tuple[Array, Array]:
        """Rudder within +-delta_max, propeller within +-n_max."""
        lo, hi = super().input_bounds()
        i = self.input_index("n")
        lo[i], hi[i] = -self.p["n_max"], self.p["n_max"]
        return lo, hi

    @cached_property
    def wind_coefficients(self) -> FujiwaraCoefficients:
        """Fujiwara (1998) coefficients of this ship's above-water geometry."""
        p = self.p
        return fujiwara_coefficients(p["A_T"], p["A_L"], p["A_OD"], p["C_wind"], p["C_BR"],
                                     p["H_BR"], p["H_C"], p["B"], p["L_OA"])

    def mass_properties(self, p: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """Dimensional m, I_zG, m_x, m_y, J_z (kg, kg m^2) from YY2015 Tables 1-3."""
        p = self.p if p is None else p
        L, d, rho = p["L"], p["d"], p["rho"]
        m = rho * p["volume"]
        return {
            "m": m,
            "I_zG": m * (p["k_zz"] * L) ** 2,
            "m_x": p["m_x_p"] * 0.5 * rho * L**2 * d,
            "m_y": p["m_y_p"] * 0.5 * rho * L**2 * d,
            "J_z": p["J_z_p"] * 0.5 * rho * L**4 * d,
        }

    # ----------------------------------------------------------- forces
    def forces(self, u: Any, v: Any, r: Any, delta: Any, n: Any,
               p: Mapping[str, Any]) -> dict[str, Any]:
        """Hull, propeller and rudder forces at midship (relative-to-water velocities).

        Parameters
        ----------
        u, v, r : float or CasADi
            Surge [m/s], sway at midship [m/s] relative to the water, yaw rate [rad/s].
        delta, n : float or CasADi
            Rudder angle [rad], propeller rate [rps].
        p : mapping
            Parameters.

        Returns
        -------
        dict
            ``X_H, Y_H, N_H, X_P, X_R, Y_R, N_R`` [N, N m] and the intermediate
            ``U, beta, w_P, J_P, T, u_R, v_R, alpha_R, F_N``.
        """
        L, d, rho, D = p["L"], p["d"], p["rho"], p["D_P"]
        eps = 1e-3 * p["U0"]
        U = ca.sqrt(u**2 + v**2 + eps**2)  # U = sqrt(u^2 + v_m^2), regularised
        beta = ca.atan2(-v, u)  # drift angle beta = tan^-1(-v_m/u), YY2015 eq. (4) notation
        vp = v / U  # v'_m = v_m/U
        rp = r * L / U  # r' = r L_pp/U
        q = 0.5 * rho * L * d * U**2
        # YY2015 hull force: X_H = 0.5 rho L d U^2 X'_H(v', r'), N_H with L^2; polynomials:
        XHp = (-p["R0_p"] + p["X_vv"] * vp**2 + p["X_vr"] * vp * rp + p["X_rr"] * rp**2
               + p["X_vvvv"] * vp**4)
        YHp = (p["Y_v"] * vp + p["Y_r"] * rp + p["Y_vvv"] * vp**3 + p["Y_vvr"] * vp**2 * rp
               + p["Y_vrr"] * vp * rp**2 + p["Y_rrr"] * rp**3)
        NHp = (p["N_v"] * vp + p["N_r"] * rp + p["N_vvv"] * vp**3 + p["N_vvr"] * vp**2 * rp
               + p["N_vrr"] * vp * rp**2 + p["N_rrr"] * rp**3)
        X_H, Y_H, N_H = q * XHp, q * YHp, q * L * NHp
        # YY2015 propeller force, geometric inflow angle at the propeller beta_P = beta - x'_P r'
        beta_P = beta - p["x_P_p"] * rp
        C2 = ca.if_else(beta_P > 0, p["C2_plus"], p["C2_minus"])
        # wake change in manoeuvring motion, YY2015 eq. (16)
        one_m_wP = (1.0 - p["w_P0"]) * (1.0 + (1.0 - ca.exp(-p["C1"] * ca.fabs(beta_P)))
                                         * (C2 - 1.0))
        uP = u * one_m_wP  # u (1 - w_P): propeller inflow
        # thrust T = rho n^2 D^4 K_T(J_P), K_T = k0 + k1 J + k2 J^2, J_P = u(1-w_P)/(n D_P)
        # (YY2015 propeller force), written without 1/n (see module notes for n < 0)
        T = rho * D**4 * (p["k0"] * n * ca.fabs(n) + p["k1"] * ca.fabs(n) * uP / D
                          + p["k2"] * uP**2 / D**2)
        X_P = (1.0 - p["t_P"]) * T  # X_P = (1 - t_P) T, YY2015 propeller force
        J_P = uP / ca.fmax(ca.fabs(n), 1e-9) / D
        # YY2015 rudder force, longitudinal inflow from the propeller slipstream:
        # u_R = eps u_P sqrt(eta {1 + kappa (sqrt(1 + 8 K_T/(pi J^2)) - 1)}^2 + 1 - eta),
        # multiplied through by u_P: sqrt(1 + 8K_T/(pi J^2)) u_P = sqrt(u_P^2 + 8T/(pi rho D^2))
        eta = D / p["H_R"]
        slip = ca.sqrt(ca.fmax(uP**2 + 8.0 * T / (math.pi * rho * D**2), 0.0))
        u_R = p["epsilon"] * ca.sqrt(eta * (uP + p["kappa"] * (slip - uP)) ** 2
                                     + (1.0 - eta) * uP**2)
        # YY2015 rudder force, lateral inflow: v_R = U gamma_R beta_R, beta_R = beta - l'_R r',
        # flow straightening gamma_R chosen by the sign of beta_R
        beta_R = beta - p["l_R_p"] * rp
        gamma_R = ca.if_else(beta_R < 0, p["gamma_R_minus"], p["gamma_R_plus"])
        v_R = U * gamma_R * beta_R
        U_R2 = u_R**2 + v_R**2  # U_R = sqrt(u_R^2 + v_R^2)
        alpha_R = delta - ca.atan2(v_R, u_R)  # alpha_R = delta - tan^-1(v_R/u_R)
        F_N = 0.5 * rho * p["A_R"] * U_R2 * p["f_alpha"] * ca.sin(alpha_R)  # rudder normal force
        # YY2015 rudder force: X_R, Y_R, N_R from F_N with t_R, a_H, x_H, x_R
        X_R = -(1.0 - p["t_R"]) * F_N * ca.sin(delta)
        Y_R = -(1.0 + p["a_H"]) * F_N * ca.cos(delta)
        N_R = -(p["x_R_p"] + p["a_H"] * p["x_H_p"]) * L * F_N * ca.cos(delta)
        return {"X_H": X_H, "Y_H": Y_H, "N_H": N_H, "X_P": X_P, "X_R": X_R, "Y_R": Y_R,
                "N_R": N_R, "U": U, "beta": beta, "w_P": 1.0 - one_m_wP, "J_P": J_P, "T": T,
                "u_R": u_R, "v_R": v_R, "alpha_R": alpha_R, "F_N": F_N}

    def dynamics(self, x: Any, u: Any, w: Any, p: Mapping[str, Any]) -> Any:
        psi, uu, vv, r = x[2], x[3], x[4], x[5]
        delta, n = u[0], u[1]
        Vw, dir_w, Vc, dir_c = w[0], w[1], w[2], w[3]
        # current in the body frame and velocities relative to the water
        u_c = Vc * ca.cos(dir_c - psi)
        v_c = Vc * ca.sin(dir_c - psi)
        ur, vr = uu - u_c, vv - v_c
        f = self.forces(ur, vr, r, delta, n, p)
        # wind (Fujiwara 1998) from the velocity over ground and the true wind
        XW, YW, NW = wind_forces(uu, vv, psi, Vw, dir_w, self.wind_coefficients, p["A_T"],
                                 p["A_L"], p["L_OA"])
        X = f["X_H"] + f["X_R"] + f["X_P"] + XW  # total force X_H + X_R + X_P (+ wind), YY2015
        Y = f["Y_H"] + f["Y_R"] + YW
        N = f["N_H"] + f["N_R"] + NW
        if len(self.DISTURBANCES) > 4:  # external forces (wave drift) at midship
            X, Y, N = X + w[4], Y + w[5], N + w[6]
        mp = self.mass_properties(p)
        m, xG = mp["m"], p["x_G"]
        mx, my = mp["m_x"], mp["m_y"]
        Izz = mp["I_zG"] + xG**2 * m + mp["J_z"]
        # YY2015 eq. (4) at midship, in velocities relative to the water:
        # (m + m_x) u' - (m + m_y) v r - x_G m r^2 = X
        # (m + m_y) v' + (m + m_x) u r + x_G m r' = Y
        # (I_zG + x_G^2 m + J_z) r' + x_G m (v' + u r) = N_m
        ur_dot = (X + (m + my) * vr * r + xG * m * r**2) / (m + mx)
        b1 = Y - (m + mx) * ur * r
        b2 = N - xG * m * ur * r
        det = (m + my) * Izz - (xG * m) ** 2
        vr_dot = (Izz * b1 - xG * m * b2) / det
        r_dot = ((m + my) * b2 - xG * m * b1) / det
        # ground velocities: d(u_c, v_c)/dt = (r v_c, -r u_c) for a current fixed in the earth
        u_dot = ur_dot + r * v_c
        v_dot = vr_dot - r * u_c
        return ca.vertcat(*earth_rates(psi, uu, vv, r), u_dot, v_dot, r_dot)

    # -------------------------------------------------------------- trim
    def surge_balance(self, speed: float, n: float, w: Array | None = None) -> float:
        """Surge acceleration at u = speed, v = r = delta = 0, psi = 0, m/s^2.

        Includes hull resistance, thrust and the air drag of the ship's own motion
        (Fujiwara wind model in calm air unless ``w`` is given).

        Parameters
        ----------
        speed : float
            Surge speed, m/s.
        n : float
            Propeller rate, rps.
        w : array_like, optional
            Disturbance vector (default calm).
        """
        x = np.array([0.0, 0.0, 0.0, float(speed), 0.0, 0.0])
        return float(self.rhs(x, np.array([0.0, float(n)]), w)[3])

    def self_propulsion_rps(self, speed: float) -> float:
        """Propeller rate that balances the resistance at ``speed`` (brentq), rps.

        Solves the surge balance X_H + X_P + X_R (+ air drag) = 0 at
        v = r = delta = 0 for n in [0, n_max]; the thrust increases monotonically
        with n there, so the root is unique.

        Parameters
        ----------
        speed : float
            Straight-run speed, m/s (> 0).

        Raises
        ------
        InputError
            Non-positive speed, or no rate within ``n_max`` balances the resistance.
        """
        if not (math.isfinite(speed) and speed > 0):
            raise InputError(f"speed = {speed!r} m/s: expected a finite speed > 0")
        nmax = self.p["n_max"]

        def unreachable(_: float, at_max: float) -> str:
            return (f"speed = {speed!r} m/s: {self.name} cannot reach it with n <= n_max = "
                    f"{nmax} rps (surge acceleration {at_max:.4g} m/s^2 at n_max)")

        return bracketed_root(lambda n: self.surge_balance(speed, n), 0.0, nmax, unreachable,
                              xtol=1e-12, rtol=1e-14, maxiter=200)

    def straight_run(self, speed: float) -> tuple[Array, Array]:
        """Straight run at ``speed`` m/s: u = speed, v = r = 0, delta = 0, n self-propelled.

        The self-propulsion rate solves the surge balance X(u, n) = 0 at
        v = r = delta = 0 (:meth:`self_propulsion_rps`); the sway and yaw balances
        hold by symmetry.
        """
        n = self.self_propulsion_rps(speed)
        x0 = np.array([0.0, 0.0, 0.0, float(speed), 0.0, 0.0])
        return x0, np.array([0.0, n])

    def describe(self) -> dict[str, Any]:
        """Facts for listings (adds the self-propulsion rate at U0)."""
        out = super().describe()
        out["n_service_rps"] = self.self_propulsion_rps(self.service_speed)
        return out
