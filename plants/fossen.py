"""Fossen's matrix-vector 3-DOF manoeuvring model (surge, sway, yaw).

Sources
-------
- T. I. Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*,
  2nd ed., Wiley (2021): rigid-body kinetics with the origin CO away from the CG
  (Ch. 3), added mass, Coriolis-centripetal matrices C_RB and C_A, linear and
  nonlinear damping and the cross-flow drag strip integral (Ch. 6), the
  relative-velocity model of an irrotational constant current (Ch. 10, ocean
  currents), thruster configuration tau = T(alpha) K u (Ch. 11.2), rudder
  forces (Ch. 9.5).
- Seed paper (Sawada et al., "Perspective on the Marine Simulator for Autonomous
  Vessel Development"), Section 4, modular-type models, "Fossen's matrix-vector
  representation model": M nu' + C(nu) nu + D(nu) nu = tau, azimuth thrusters as
  tau = B u, and the rudder-propeller form tau = [(1 - t) T - X_dd delta^2, -Y_d delta,
  -N_d delta] with the MMG rudder inflow speed u_R.

The model
---------
States ``x, y, psi, u, v, r`` (earth x north, y east, psi clockwise from north;
body x forward, y starboard; origin CO at midship, the CG at ``x_G`` forward of
it). ``u, v`` are the velocities over ground in the body frame; the water moves
with the current, which flows TOWARDS the direction ``current_dir`` (rad, from
north, clockwise) at ``current_speed`` m/s, so the velocity relative to water is
nu_r = nu - nu_c with u_c = V_c cos(beta_c - psi), v_c = V_c sin(beta_c - psi).
Kinetics (Fossen 2021, Ch. 10, for an irrotational constant current)::

    M_RB nu' + C_RB(nu) nu + M_A nu_r' + C_A(nu_r) nu_r + D(nu_r) nu_r = tau

with nu_r' = nu' - nu_c' and nu_c' = (r v_c, -r u_c, 0). In full:

- M_RB = [[m, 0, 0], [0, m, m x_G], [0, m x_G, I_z + m x_G^2]] (I_z about the CG);
- M_A = -[[X_udot, 0, 0], [0, Y_vdot, Y_rdot], [0, Y_rdot, N_rdot]] (symmetric);
- C_RB(nu) nu = (-m (v + x_G r) r, m u r, m x_G u r) (Fossen Ch. 6, the
  parametrisation independent of the linear velocity);
- C_A(nu_r) nu_r = (-(a22 v_r + a23 r) r, a11 u_r r, k_munk [(a22 - a11) u_r v_r
  + a23 u_r r]), with a_ij the entries of M_A; ``munk`` = k_munk in [0, 1] keeps
  or removes the yaw row (the Munk moment), as Fossen does for the Otter when
  the measured N_v already contains it. With ``munk = 1`` C is skew-symmetric;
- D(nu_r) nu_r = D_L nu_r (constant, or scaled by U_r/``D_speed_ref`` in sway and
  yaw when that reference speed is > 0) - X_|u|u |u_r| u_r in surge -
  N_|r|r |r| r in yaw + the cross-flow drag (Fossen Ch. 6)::

      Y_cf = -1/2 rho T Cd_2D int_{-L/2}^{L/2} |v_r + x r| (v_r + x r) dx
      N_cf = -1/2 rho T Cd_2D int_{-L/2}^{L/2} x |v_r + x r| (v_r + x r) dx

  evaluated exactly in closed form (``crossflow_strips = 0``, the default) or,
  as Fossen's strip sum, by the midpoint rule over ``crossflow_strips`` strips.
- ``coriolis`` in [0, 1] scales C_RB and C_A together (as C(nu_r) nu_r of the
  equivalent relative form M nu_r' + C(nu_r) nu_r + D(nu_r) nu_r = tau, which by
  Fossen's property of an irrotational constant current, Ch. 10, is the
  same model): 0 gives Fossen's low-speed
  (dynamic-positioning) model M nu_r' + D nu_r = tau (Ch. 7), linear when the
  nonlinear damping terms are zero.

Environmental loads (:meth:`_FossenBase.with_environment_loads`, a copy of the plant
with more disturbance channels; the plant as loaded keeps the current only): wind on a
set with wind areas ``A_Fw``/``A_Lw`` > 0 by Fossen's coefficients for craft at rest
(Fossen 2021 Sec. 10.1, :meth:`_FossenBase.wind_forces`; the ship's own velocity is
left out of the apparent wind), and external body-frame forces ``X_ext``, ``Y_ext``,
``N_ext`` (wave drift) added to tau.

Actuators
---------
:class:`Fossen3DOF` - thrusters, tau = B(alpha) f (Fossen 2021 Ch. 11.2):

- kind 1, a fixed-direction propeller or tunnel thruster at (x_i, y_i) pushing
  along the body-frame angle alpha_i (0 = ahead, pi/2 = to starboard); input its
  shaft speed n_i [rad/s]; thrust f_i = (1 - t_i) k_pos n_i |n_i| for n_i >= 0
  and (1 - t_i) k_neg n_i |n_i| for n_i < 0 (bollard-pull fit, Fossen 2021
  Ch. 9; t_i the thrust deduction, default 0);
- kind 2, an azimuth thruster as in the seed (its eq. for u = (u_1, u_2)):
  inputs are its force components Fx_i, Fy_i [N] in the body frame, so that
  tau = B u with B's columns (1, 0, -y_i) and (0, 1, x_i). The azimuth angle
  and speed follow as atan2(Fy, Fx) and from |F| = (1 - t) T_|n|n |n| n; the
  seed's velocity-dependent loss term d_loss is not modelled.

The moment of a force (F_x, F_y) at (x_i, y_i) is N = x_i F_y - y_i F_x.

:class:`Fossen3DOFRudder` - one propeller on the centre line and one rudder
behind it, the seed's rudder-propeller form with the MMG inflow (Yasukawa and
Yoshimura 2015, propeller and rudder model; Kijima et al. 1990 for t_R, a_H, x_H):
inputs ``delta`` [rad] and ``n`` [rps; K_T(J) is a first-quadrant fit, so astern
thrust (crash stop) is its extrapolation, indicative only]. Thrust
T = rho D_p^2 (k0 D_p^2 n^2 + k1 D_p n u_P + k2 |u_P| u_P) = rho n^2 D_p^4 K_T(J)
with K_T = k0 + k1 J + k2 J^2, J = u_P/(n D_p), u_P = (1 - w_P0) u_r (the odd
extension |u_P| u_P makes a windmilling propeller resist motion either way);
X_P = (1 - t_P) T. Rudder inflow (seed eq. for u_R, written without 1/J):
u_R = eps sqrt(eta (u_P (1 - kappa) + kappa sqrt(u_P^2 + 8 K_T n^2 D_p^2/pi))^2
+ (1 - eta) u_P^2), eta = D_p/H_R; lateral inflow v_R = -gamma_R (v_r + l_R r)
(flow straightening; gamma_R = 0 gives the seed's alpha_R = delta);
F_N = 1/2 rho A_R f_alpha U_R (u_R sin delta - v_R cos delta) = 1/2 rho A_R
f_alpha U_R^2 sin(alpha_R); X_R = -(1 - t_R) F_N sin delta,
Y_R = -(1 + a_H) F_N cos delta, N_R = -(x_R + a_H x_H) F_N cos delta.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from plants.core import Array, Plant, Signal, bracketed_root
from plants.errors import InputError, ParameterError
from plants.parameters import ParameterSet, ParamSpec
from plants.signals import (
    CURRENT_SIGNALS,
    FORCE_SIGNALS,
    RUDDER,
    WIND_SIGNALS,
    earth_rates,
    planar_states,
)
from plants.wind import apparent_wind_components

__all__ = ["Fossen3DOF", "Fossen3DOFRudder", "MAX_THRUSTERS"]

#: Number of thruster slots a :class:`Fossen3DOF` parameter set can fill.
MAX_THRUSTERS = 6

#: Regularisation of square roots at zero speed, m/s (keeps Jacobians finite at rest).
_EPS_SPEED = 1e-6

_STATES = planar_states("CO (midship)")

_DISTURBANCES = CURRENT_SIGNALS

_BASE: dict[str, ParamSpec] = {
    "L": ParamSpec("m", "length between perpendiculars (strip-integral length)", "positive"),
    "B": ParamSpec("m", "beam (outline; the Hoerner curve argument)", "positive"),
    "T": ParamSpec("m", "draft used in the cross-flow drag", "positive"),
    "U0": ParamSpec("m/s", "service (design) speed", "positive"),
    "rho": ParamSpec("kg/m^3", "water density", "positive", 1025.0),
    "m": ParamSpec("kg", "mass", "positive"),
    "x_G": ParamSpec("m", "CG forward of the origin CO (midship)", "any", 0.0),
    "I_z": ParamSpec("kg m^2", "yaw moment of inertia about the CG", "positive"),
    "X_udot": ParamSpec("kg", "surge added mass derivative X_u'", "nonpositive"),
    "Y_vdot": ParamSpec("kg", "sway added mass derivative Y_v'", "nonpositive"),
    "Y_rdot": ParamSpec("kg m", "sway-yaw added mass Y_r' = N_v' (M_A symmetric)", "any", 0.0),
    "N_rdot": ParamSpec("kg m^2", "yaw added inertia derivative N_r'", "nonpositive"),
    "X_u": ParamSpec("kg/s", "linear surge damping derivative", "nonpositive", 0.0),
    "Y_v": ParamSpec("kg/s", "linear sway damping derivative", "nonpositive", 0.0),
    "Y_r": ParamSpec("kg m/s", "linear sway-yaw damping derivative", "any", 0.0),
    "N_v": ParamSpec("kg m/s", "linear yaw-sway damping derivative", "any", 0.0),
    "N_r": ParamSpec("kg m^2/s", "linear yaw damping derivative", "nonpositive", 0.0),
    "D_speed_ref": ParamSpec(
        "m/s", "speed the sway/yaw linear derivatives hold at (0: constant D)", "nonnegative", 0.0
    ),
    "X_uu": ParamSpec("kg/m", "quadratic surge damping X_|u|u", "nonpositive", 0.0),
    "N_rr": ParamSpec("kg m^2", "quadratic yaw damping N_|r|r", "nonpositive", 0.0),
    "Cd_2D": ParamSpec("-", "2-D cross-flow drag coefficient (Hoerner)", "nonnegative", 0.0),
    "crossflow_strips": ParamSpec(
        "-", "cross-flow integral: 0 exact, else midpoint rule on this many strips", "nonnegative",
        0.0,
    ),
    "munk": ParamSpec("-", "factor on the yaw row of C_A (Munk moment)", "fraction", 1.0),
    "coriolis": ParamSpec("-", "factor on C_RB and C_A (0: low-speed DP model)", "fraction", 1.0),
    # wind (Fossen 2021 Sec. 10.1: C_X = -c_x cos g, C_Y = c_y sin g, C_N = c_n sin 2g);
    # a plant with A_Fw = A_Lw = 0 (the default) does not model wind
    "A_Fw": ParamSpec("m^2", "frontal projected wind area (0: no wind model)", "nonnegative", 0.0),
    "A_Lw": ParamSpec("m^2", "lateral projected wind area (0: no wind model)", "nonnegative",
                      0.0),
    "wind_cx": ParamSpec("-", "wind surge coefficient c_x (Fossen: 0.50-0.90)", "nonnegative",
                         0.0),
    "wind_cy": ParamSpec("-", "wind sway coefficient c_y (Fossen: 0.70-0.95)", "nonnegative",
                         0.0),
    "wind_cn": ParamSpec("-", "wind yaw coefficient c_n (Fossen: 0.05-0.20)", "any", 0.0),
    "rho_air": ParamSpec("kg/m^3", "air density", "positive", 1.225),
}


def _thruster_specs() -> dict[str, ParamSpec]:
    specs: dict[str, ParamSpec] = {}
    for i in range(1, MAX_THRUSTERS + 1):
        specs |= {
            f"thr{i}_kind": ParamSpec(
                "-", f"thruster {i}: 0 absent, 1 fixed direction (input n{i}), 2 azimuth "
                f"(inputs Fx{i}, Fy{i})", "nonnegative", 0.0,
            ),
            f"thr{i}_x": ParamSpec("m", f"thruster {i} position forward of CO", "any", 0.0),
            f"thr{i}_y": ParamSpec("m", f"thruster {i} position to starboard of CO", "any", 0.0),
            f"thr{i}_angle": ParamSpec(
                "rad", f"thruster {i} thrust direction from body x towards starboard", "any", 0.0
            ),
            f"thr{i}_k_pos": ParamSpec(
                "N s^2/rad^2", f"thruster {i} thrust/(n|n|) for n >= 0", "nonnegative", 0.0
            ),
            f"thr{i}_k_neg": ParamSpec(
                "N s^2/rad^2", f"thruster {i} thrust/(n|n|) for n < 0", "nonnegative", 0.0
            ),
            f"thr{i}_t": ParamSpec("-", f"thruster {i} thrust deduction t: f = (1 - t) k n|n|",
                                   "fraction", 0.0),
            f"thr{i}_n_max": ParamSpec("rad/s", f"thruster {i} maximum shaft speed", "nonnegative",
                                       0.0),
            f"thr{i}_n_min": ParamSpec("rad/s", f"thruster {i} minimum (astern) shaft speed",
                                       "nonpositive", 0.0),
            f"thr{i}_F_max": ParamSpec("N", f"azimuth {i}: maximum force per component",
                                       "nonnegative", 0.0),
        }
    return specs


class _FossenBase(Plant):
    """Hull, added mass, damping, current and kinematics shared by both actuator forms."""

    FAMILY = "fossen"
    STATES = _STATES
    DISTURBANCES = _DISTURBANCES
    ORIGIN = "CO at midship on the centre line; CG at x_G forward of it"

    def __init__(self, params: ParameterSet) -> None:
        super().__init__(params)
        strips = self.p["crossflow_strips"]
        if strips != int(strips):
            raise ParameterError(
                f"{params.source_file}: parameters.crossflow_strips = {strips!r} is not an "
                f"integer; expected a positive whole number of strips"
            )

    def with_environment_loads(self) -> _FossenBase:
        """A copy that also takes wind (when the set has wind areas) and external forces.

        Disturbances of the copy: ``current_speed``, ``current_dir``, then ``wind_speed``,
        ``wind_dir`` (only with ``A_Fw`` or ``A_Lw`` > 0), then ``X_ext``, ``Y_ext``,
        ``N_ext`` (body-frame forces, e.g. wave drift). The plant as loaded keeps the
        current-only vector of the published model.
        """
        new = type(self)(self.params)
        wind = WIND_SIGNALS if (self.p["A_Fw"] > 0.0 or self.p["A_Lw"] > 0.0) else ()
        new.DISTURBANCES = (*CURRENT_SIGNALS, *wind, *FORCE_SIGNALS)
        return new

    # ------------------------------------------------------------ matrices
    def mass_matrices(self) -> tuple[Array, Array]:
        """(M_RB, M_A), each shape (3, 3), kg / kg m / kg m^2, in (u, v, r) order."""
        p = self.p
        m, xg = p["m"], p["x_G"]
        mrb = np.array([[m, 0.0, 0.0], [0.0, m, m * xg], [0.0, m * xg, p["I_z"] + m * xg**2]])
        ma = -np.array(
            [[p["X_udot"], 0.0, 0.0], [0.0, p["Y_vdot"], p["Y_rdot"]],
             [0.0, p["Y_rdot"], p["N_rdot"]]]
        )
        return mrb, ma

    @property
    def mass_matrix(self) -> Array:
        """M = M_RB + M_A, shape (3, 3), symmetric positive definite."""
        mrb, ma = self.mass_matrices()
        return mrb + ma

    def linear_damping(self) -> Array:
        """D_L = -[[X_u, 0, 0], [0, Y_v, Y_r], [0, N_v, N_r]], shape (3, 3) (at D_speed_ref)."""
        p = self.p
        return -np.array(
            [[p["X_u"], 0.0, 0.0], [0.0, p["Y_v"], p["Y_r"]], [0.0, p["N_v"], p["N_r"]]]
        )

    def kinetic_energy(self, x: Array) -> float:
        """0.5 nu^T M nu of a state (ground velocities), J."""
        nu = np.asarray(x, dtype=float)[3:6]
        return float(0.5 * nu @ self.mass_matrix @ nu)

    # ------------------------------------------------------------ hull terms
    def _crossflow(self, vr: Any, r: Any, p: Mapping[str, Any]) -> tuple[Any, Any]:
        """Cross-flow drag (Y, N), N and N m: exact integral, or midpoint rule over strips.

        With s(x) = v_r + x r, Y = -k int |s| s dx and N = -k int x |s| s dx over
        [-L/2, L/2], k = rho T Cd_2D / 2. Exact (``crossflow_strips = 0``): where s keeps
        its sign (|v_r| >= |r| L/2), |s| s = sign(v_r) s^2 and the integrals are the
        polynomials Y = -k (|v_r| v_r L + sign(v_r) r^2 L^3/12), N = -k |v_r| r L^3/6;
        otherwise, substituting x = (s - v_r)/r, Y = -k [|s|^3/3] / r and
        N = -k [|s|^3 s/4 - v_r |s|^3/3] / r^2 between s(-L/2) and s(L/2). Both
        branches are exact and meet with continuous first derivatives.
        """
        L = p["L"]
        k = 0.5 * p["rho"] * p["T"] * p["Cd_2D"]
        n = int(self.p["crossflow_strips"])
        if n > 0:
            dx = L / n
            Y = 0.0
            N = 0.0
            for i in range(n):
                xi = -0.5 * L + (i + 0.5) * dx
                s = vr + xi * r
                q = ca.fabs(s) * s
                Y = Y + q
                N = N + xi * q
            return -k * dx * Y, -k * dx * N
        av = ca.fabs(vr)
        Y_poly = -k * (av * vr * L + ca.sign(vr) * r**2 * L**3 / 12.0)
        N_poly = -k * av * r * L**3 / 6.0
        sa, sb = vr - 0.5 * L * r, vr + 0.5 * L * r
        ca3, cb3 = ca.fabs(sa) * sa * sa, ca.fabs(sb) * sb * sb  # |s|^3 without pow
        crosses = av < 0.5 * L * ca.fabs(r)
        rs = ca.if_else(crosses, r, 1.0)  # r != 0 wherever this branch is taken
        Y_cross = -k * (cb3 - ca3) / (3.0 * rs)
        N_cross = -k * ((cb3 * sb - ca3 * sa) / 4.0 - vr * (cb3 - ca3) / 3.0) / rs**2
        return ca.if_else(crosses, Y_cross, Y_poly), ca.if_else(crosses, N_cross, N_poly)

    @cached_property
    def _crossflow_function(self) -> ca.Function:
        vr, r = ca.SX.sym("v_r"), ca.SX.sym("r")
        Y, N = self._crossflow(vr, r, self.p)
        return ca.Function("crossflow", [vr, r], [ca.vertcat(Y, N)])

    def crossflow_drag(self, v_r: float, r: float) -> tuple[float, float]:
        """Cross-flow drag sway force and yaw moment at (v_r, r).

        Parameters
        ----------
        v_r : float
            Sway velocity relative to the water, m/s.
        r : float
            Yaw rate, rad/s.

        Returns
        -------
        (float, float)
            Y [N] and N [N m] (Fossen 2021 Ch. 6).
        """
        out = np.array(self._crossflow_function(v_r, r), dtype=float).ravel()
        return float(out[0]), float(out[1])

    def actuator_forces(self, nu_r: Any, u: Any, p: Mapping[str, Any]) -> Any:
        """Actuator forces tau = (X, Y, N); implemented by each actuator form.

        Parameters
        ----------
        nu_r : casadi
            (u_r, v_r, r): velocity relative to the water, m/s, m/s, rad/s.
        u : casadi
            Input vector of the plant.
        p : mapping
            Parameter values.

        Returns
        -------
        list
            [X (N), Y (N), N (N m)].
        """
        raise NotImplementedError

    def wind_forces(self, u: Any, v: Any, psi: Any, speed: Any, direction: Any,
                    p: Mapping[str, Any] | None = None) -> list[Any]:
        """Wind force on the hull above water, body frame (Fossen 2021 Sec. 10.1).

        X = -q A_Fw c_x cos g, Y = -q A_Lw c_y sin g, N = -q A_Lw L c_n sin 2g with
        q = rho_air U_A^2 / 2 and g the apparent wind angle (from, relative to the
        bow, clockwise): Fossen's C_X = -c_x cos, C_Y = c_y sin, C_N = c_n sin 2 in
        his angle, which is -g. Written in the apparent-wind components (U_A^2 cos g
        = U_A a), so forces stay smooth at zero wind.

        Parameters
        ----------
        u, v : float or casadi
            Ship velocity over ground, body frame, m/s.
        psi : float or casadi
            Heading, rad.
        speed : float or casadi
            True wind speed, m/s.
        direction : float or casadi
            Direction the true wind comes FROM, rad, clockwise from north.
        p : mapping, optional
            Parameter values (default: the plant's own).

        Returns
        -------
        list
            [X (N), Y (N), N (N m)].
        """
        p = self.p if p is None else p
        a, b = apparent_wind_components(u, v, psi, speed, direction)
        q = 0.5 * p["rho_air"]
        UA = ca.sqrt(a * a + b * b + _EPS_SPEED**2)
        return [-q * p["A_Fw"] * p["wind_cx"] * UA * a,
                -q * p["A_Lw"] * p["wind_cy"] * UA * b,
                -q * p["A_Lw"] * p["L"] * p["wind_cn"] * 2.0 * a * b]

    def dynamics(self, x: Any, u: Any, w: Any, p: Mapping[str, Any]) -> Any:
        psi, uu, v, r = x[2], x[3], x[4], x[5]
        Vc, bc = w[0], w[1]
        wi = {nm: i for i, nm in enumerate(self.disturbance_names)}
        ext: list[Any] = [0.0, 0.0, 0.0]
        if "X_ext" in wi:
            ext = [w[wi["X_ext"]], w[wi["Y_ext"]], w[wi["N_ext"]]]
        if "wind_speed" in wi:
            # the craft-at-rest form: the ship's own velocity is left out of the apparent
            # wind (DP speeds are small against the wind), so calm air adds no drag and the
            # linear DP model stays linear
            wf = self.wind_forces(0.0, 0.0, psi, w[wi["wind_speed"]], w[wi["wind_dir"]], p)
            ext = [ext[i] + wf[i] for i in range(3)]
        uc = Vc * ca.cos(bc - psi)
        vc = Vc * ca.sin(bc - psi)
        ur, vr = uu - uc, v - vc
        m, xg = p["m"], p["x_G"]
        a11, a22, a23, a33 = -p["X_udot"], -p["Y_vdot"], -p["Y_rdot"], -p["N_rdot"]
        kc = p["coriolis"]
        # rigid-body Coriolis with ground velocities, added-mass Coriolis with relative ones
        crb = [-m * (v + xg * r) * r, m * uu * r, m * xg * uu * r]
        ca_ = [
            -(a22 * vr + a23 * r) * r,
            a11 * ur * r,
            p["munk"] * ((a22 - a11) * ur * vr + a23 * ur * r),
        ]
        # damping on relative velocities: -D(nu_r) nu_r (derivatives X_u, ... are <= 0)
        if self.p["D_speed_ref"] > 0.0:  # structure from the numeric set, value from p
            sc = ca.sqrt(ur**2 + vr**2 + _EPS_SPEED**2) / p["D_speed_ref"]
        else:
            sc = 1.0
        Ycf, Ncf = self._crossflow(vr, r, p)
        damp = [
            p["X_u"] * ur + p["X_uu"] * ca.fabs(ur) * ur,
            sc * (p["Y_v"] * vr + p["Y_r"] * r) + Ycf,
            sc * (p["N_v"] * vr + p["N_r"] * r) + p["N_rr"] * ca.fabs(r) * r + Ncf,
        ]
        tau = self.actuator_forces(ca.vertcat(ur, vr, r), u, p)
        # M_A nu_c' moves to the right-hand side (nu_r' = nu' - nu_c'); with coriolis = kc < 1
        # also (1 - kc) M_RB nu_c', so that kc scales C(nu_r) nu_r of the relative form
        # M nu_r' + kc C(nu_r) nu_r + D nu_r = tau (Fossen Ch. 10: C_RB(nu) nu =
        # C_RB(nu_r) nu_r - M_RB nu_c'); kc = 0 is Fossen's DP model M nu_r' + D nu_r = tau.
        nucdot = [r * vc, -r * uc]
        mac = [
            (a11 + (1.0 - kc) * m) * nucdot[0],
            (a22 + (1.0 - kc) * m) * nucdot[1],
            (a23 + (1.0 - kc) * m * xg) * nucdot[1],
        ]
        rhs = [tau[i] + ext[i] + damp[i] - kc * (crb[i] + ca_[i]) + mac[i] for i in range(3)]
        nudot = self._solve3(
            m + a11, m + a22, m * xg + a23, p["I_z"] + m * xg**2 + a33, rhs
        )
        return ca.vertcat(*earth_rates(psi, uu, v, r), nudot[0], nudot[1], nudot[2])

    @staticmethod
    def _solve3(m11: Any, m22: Any, m23: Any, m33: Any, b: list[Any]) -> list[Any]:
        """Solve M z = b for M = [[m11, 0, 0], [0, m22, m23], [0, m23, m33]] (closed form)."""
        det = m22 * m33 - m23 * m23
        return [
            b[0] / m11,
            (m33 * b[1] - m23 * b[2]) / det,
            (m22 * b[2] - m23 * b[1]) / det,
        ]

    # ------------------------------------------------------------ trim
    def _solve_surge(self, speed: float, u_of: Any, lo: float, hi: float, what: str) -> float:
        """Root of the surge acceleration in the scalar propulsion input on [lo, hi]."""
        x = np.zeros(self.nx)
        x[3] = speed

        def g(z: float) -> float:
            return float(self.rhs(x, u_of(z))[3])

        def unreachable(glo: float, ghi: float) -> str:
            return (
                f"speed = {speed!r} m/s is not reachable by {self.name}: the {what} in "
                f"[{lo:.6g}, {hi:.6g}] gives surge accelerations {glo:.3g} .. {ghi:.3g} m/s^2 "
                f"(no balance of thrust and resistance)"
            )

        return bracketed_root(g, lo, hi, unreachable, xtol=1e-14, rtol=1e-14, maxiter=200)

    def _check_speed(self, speed: float) -> float:
        s = float(speed)
        if not math.isfinite(s) or s < 0.0:
            raise InputError(f"speed = {speed!r} m/s: expected a finite speed >= 0 (ahead)")
        return s


class Fossen3DOF(_FossenBase):
    """Fossen 3-DOF plant actuated by thrusters, tau = B(alpha) f (see module docstring).

    The inputs depend on the parameter set: ``n<i>`` [rad/s] for each fixed-direction
    thruster and ``Fx<i>``, ``Fy<i>`` [N] for each azimuth thruster, in slot order.

    Parameters
    ----------
    params : ParameterSet
        Parameters of :data:`PARAMETERS` (thruster slots ``thr<i>_*``, i = 1..6).

    Examples
    --------
    >>> from plants.registry import load_ship
    >>> otter = load_ship("otter")
    >>> otter.input_names
    ['n1', 'n2']
    """

    MODEL = "fossen3dof"
    INPUTS = (
        Signal("n1", "rad/s", "shaft speed of thruster 1"),
        Signal("n2", "rad/s", "shaft speed of thruster 2"),
    )
    PARAMETERS = {**_BASE, **_thruster_specs()}

    def __init__(self, params: ParameterSet) -> None:
        super().__init__(params)
        p = self.p
        self._slots: list[tuple[int, int]] = []  # (slot, kind)
        inputs: list[Signal] = []
        for i in range(1, MAX_THRUSTERS + 1):
            kind = p[f"thr{i}_kind"]
            if kind not in (0.0, 1.0, 2.0):
                raise ParameterError(
                    f"{params.source_file}: parameters.thr{i}_kind = {kind!r} is not a "
                    f"thruster kind; expected 0 (absent), 1 (fixed direction) or 2 (azimuth)"
                )
            if kind == 1.0:
                if p[f"thr{i}_k_pos"] <= 0 or p[f"thr{i}_n_max"] <= 0:
                    raise ParameterError(
                        f"{params.source_file}: thruster {i} (kind 1) needs thr{i}_k_pos > 0 and "
                        f"thr{i}_n_max > 0; got {p[f'thr{i}_k_pos']!r} and {p[f'thr{i}_n_max']!r}"
                    )
                inputs.append(Signal(f"n{i}", "rad/s", f"shaft speed of thruster {i}",
                                     p[f"thr{i}_n_min"], p[f"thr{i}_n_max"]))
            elif kind == 2.0:
                F = p[f"thr{i}_F_max"]
                if F <= 0:
                    raise ParameterError(
                        f"{params.source_file}: azimuth thruster {i} needs thr{i}_F_max > 0; "
                        f"got {F!r}"
                    )
                inputs.append(Signal(f"Fx{i}", "N", f"azimuth {i} force, body x", -F, F))
                inputs.append(Signal(f"Fy{i}", "N", f"azimuth {i} force, body y", -F, F))
            if kind:
                self._slots.append((i, int(kind)))
        if not inputs:
            raise ParameterError(
                f"{params.source_file}: no thruster defined; set thr1_kind = 1 or 2 (and its data)"
            )
        self.INPUTS = tuple(inputs)

    @property
    def thrusters(self) -> list[tuple[int, int]]:
        """(slot, kind) of each defined thruster in input order (kind 1 fixed, 2 azimuth)."""
        return list(self._slots)

    @property
    def rudder_limit(self) -> float:
        """A thruster vessel has no rudder: :class:`InputError` (not a bare KeyError)."""
        raise InputError(
            f"ship {self.name} ({self.MODEL}) has no rudder input 'delta'; its inputs are "
            f"{', '.join(self.input_names)} (rudder manoeuvres need a rudder ship)"
        )

    @property
    def rudder_rate(self) -> float:
        """A thruster vessel has no rudder: :class:`InputError`."""
        return self.rudder_limit

    def thrust(self, n: Any, i: int, p: Mapping[str, Any] | None = None) -> Any:
        """Thrust of fixed-direction thruster ``i`` at shaft speed ``n``.

        f = (1 - t) k_pos n|n| for n >= 0 and (1 - t) k_neg n|n| for n < 0 (Fossen
        2021 Ch. 9; the seed's (1 - t) T_|n|n |n| n), t the thrust deduction.

        Parameters
        ----------
        n : float or casadi
            Shaft speed, rad/s.
        i : int
            Thruster slot (1-based, as in the ``thr<i>_*`` parameters).
        p : mapping, optional
            Parameter values (default: the plant's own).

        Returns
        -------
        float or casadi
            Thrust, N.
        """
        p = self.p if p is None else p
        nn = (1.0 - p[f"thr{i}_t"]) * n * ca.fabs(n)
        return ca.if_else(n >= 0, p[f"thr{i}_k_pos"] * nn, p[f"thr{i}_k_neg"] * nn)

    def configuration_matrix(self) -> Array:
        """B of tau = B f, shape (3, number of inputs), with f the thrusts/forces, N.

        Column of a fixed-direction thruster: (cos a, sin a, x sin a - y cos a);
        columns of an azimuth: (1, 0, -y) and (0, 1, x) (seed's B for u = (Fx, Fy)).
        """
        p = self.p
        cols = []
        for i, kind in self._slots:
            xi, yi = p[f"thr{i}_x"], p[f"thr{i}_y"]
            if kind == 1:
                a = p[f"thr{i}_angle"]
                cols.append([math.cos(a), math.sin(a), xi * math.sin(a) - yi * math.cos(a)])
            else:
                cols.append([1.0, 0.0, -yi])
                cols.append([0.0, 1.0, xi])
        return np.array(cols, dtype=float).T

    def actuator_forces(self, nu_r: Any, u: Any, p: Mapping[str, Any]) -> Any:
        X = 0.0
        Y = 0.0
        N = 0.0
        k = 0
        for i, kind in self._slots:
            xi, yi = p[f"thr{i}_x"], p[f"thr{i}_y"]
            if kind == 1:
                a = self.p[f"thr{i}_angle"]
                f = self.thrust(u[k], i, p)
                fx, fy = f * math.cos(a), f * math.sin(a)
                k += 1
            else:
                fx, fy = u[k], u[k + 1]
                k += 2
            X = X + fx
            Y = Y + fy
            N = N + xi * fy - yi * fx
        return [X, Y, N]

    def straight_run(self, speed: float) -> tuple[Array, Array]:
        """Straight run at ``speed`` m/s ahead, heading 0: (state, inputs).

        All thrusters pointing ahead (|alpha| < 1e-9) turn at one shaft speed, found
        by Brent's root of the surge balance on [0, min n_max]; with none, the
        azimuths share the surge force equally (same root in the force). Others are 0.

        Raises
        ------
        InputError
            Negative speed, a speed beyond the thrusters' maximum, or a thrust
            arrangement that leaves a sway force or yaw moment at the trim.
        """
        speed = self._check_speed(speed)
        p = self.p
        ahead = [
            (k, i) for k, (i, kind) in enumerate(self._kidx()) if kind == 1
            and abs(p[f"thr{i}_angle"]) < 1e-9
        ]
        uvec = np.zeros(self.nu)
        if ahead:
            hi = min(p[f"thr{i}_n_max"] for _, i in ahead)
            shared = ahead
            what = "shaft speed of the thrusters " + ", ".join(f"n{i}" for _, i in ahead)
        else:
            az = [(k, i) for k, (i, kind) in enumerate(self._kidx()) if kind == 2]
            hi = min(p[f"thr{i}_F_max"] for _, i in az)
            shared = az
            what = "azimuth surge force"

        def u_of(z: float) -> Array:
            """Inputs with ``z`` in every shared slot (shaft speed or surge force), 0 elsewhere."""
            uu = np.zeros(self.nu)
            for k, _ in shared:
                uu[k] = z
            return uu

        z = self._solve_surge(speed, u_of, 0.0, hi, what)
        uvec = u_of(z)
        x = np.zeros(self.nx)
        x[3] = speed
        xd = self.rhs(x, uvec)
        if abs(xd[4]) > 1e-9 * max(1.0, speed) or abs(xd[5]) > 1e-9:
            raise InputError(
                f"speed = {speed!r} m/s: the thrusters of {self.name} at equal speed leave "
                f"v' = {xd[4]:.3g} m/s^2, r' = {xd[5]:.3g} rad/s^2 (asymmetric arrangement)"
            )
        return x, uvec

    def _kidx(self) -> list[tuple[int, int]]:
        """(slot, kind) per input index (an azimuth's Fx; its Fy index is skipped)."""
        out: list[tuple[int, int]] = []
        for i, kind in self._slots:
            out.append((i, kind))
            if kind == 2:
                out.append((i, -1))
        return out


_RUDDER_SPECS: dict[str, ParamSpec] = {
    "delta_max": ParamSpec("rad", "rudder angle limit", "positive"),
    "delta_rate": ParamSpec("rad/s", "rudder rate limit", "positive"),
    "n_max": ParamSpec("rps", "maximum propeller speed (ahead)", "positive"),
    "D_p": ParamSpec("m", "propeller diameter", "positive"),
    "k0": ParamSpec("-", "K_T(J) = k0 + k1 J + k2 J^2", "any"),
    "k1": ParamSpec("-", "K_T(J) linear coefficient", "any"),
    "k2": ParamSpec("-", "K_T(J) quadratic coefficient", "any"),
    "t_P": ParamSpec("-", "thrust deduction factor", "fraction"),
    "w_P0": ParamSpec("-", "wake fraction at the propeller in straight motion", "fraction"),
    "A_R": ParamSpec("m^2", "rudder area", "positive"),
    "H_R": ParamSpec("m", "rudder span", "positive"),
    "f_alpha": ParamSpec("-", "rudder lift gradient coefficient (C_N of the seed)", "positive"),
    "t_R": ParamSpec("-", "steering resistance deduction factor", "fraction"),
    "a_H": ParamSpec("-", "rudder force increase factor", "nonnegative"),
    "x_H": ParamSpec("m", "longitudinal position of the additional lateral force", "any"),
    "x_R": ParamSpec("m", "longitudinal position of the rudder", "any"),
    "epsilon": ParamSpec("-", "wake ratio (1 - w_R)/(1 - w_P)", "positive"),
    "kappa": ParamSpec("-", "propeller slipstream factor", "nonnegative"),
    "l_R": ParamSpec("m", "effective longitudinal rudder position (flow straightening)", "any",
                     0.0),
    "gamma_R_minus": ParamSpec("-", "flow straightening coefficient for beta_R < 0",
                               "nonnegative", 0.0),
    "gamma_R_plus": ParamSpec("-", "flow straightening coefficient for beta_R > 0",
                              "nonnegative", 0.0),
}


class Fossen3DOFRudder(_FossenBase):
    """Fossen 3-DOF plant with one propeller and one rudder (seed's rudder-propeller form).

    Inputs ``delta`` [rad, positive turns to starboard] and ``n`` [rps, ahead; astern
    thrust is the extrapolated first-quadrant K_T(J)].
    The propeller and rudder forces are in the module docstring.

    Parameters
    ----------
    params : ParameterSet
        Hull parameters as :class:`Fossen3DOF` plus propeller and rudder data.
    """

    MODEL = "fossen3dof-rudder"
    INPUTS = (
        RUDDER,
        Signal("n", "rps", "propeller speed"),
    )
    PARAMETERS = {**_BASE, **_RUDDER_SPECS}

    def __init__(self, params: ParameterSet) -> None:
        super().__init__(params)
        self.INPUTS = (
            self.INPUTS[0],
            Signal("n", "rps", "propeller speed (astern: K_T(J) extrapolated)",
                   -self.p["n_max"], self.p["n_max"]),
        )

    def propeller_thrust(self, u_r: Any, n: Any, p: Mapping[str, Any] | None = None) -> Any:
        """Propeller thrust T = rho n^2 D^4 K_T(J), N (odd extension in the inflow).

        Parameters
        ----------
        u_r : float or casadi
            Surge velocity relative to the water, m/s.
        n : float or casadi
            Propeller speed, rps.
        p : mapping, optional
            Parameter values (default: the plant's own).

        Returns
        -------
        float or casadi
            Thrust, N.
        """
        p = self.p if p is None else p
        D = p["D_p"]
        uP = (1.0 - p["w_P0"]) * u_r
        return p["rho"] * D**2 * (
            p["k0"] * D**2 * n * ca.fabs(n) + p["k1"] * D * n * uP + p["k2"] * ca.fabs(uP) * uP
        )

    def actuator_forces(self, nu_r: Any, u: Any, p: Mapping[str, Any]) -> Any:
        ur, vr, r = nu_r[0], nu_r[1], nu_r[2]
        delta, n = u[0], u[1]
        D = p["D_p"]
        rho = p["rho"]
        uP = (1.0 - p["w_P0"]) * ur
        T = self.propeller_thrust(ur, n, p)
        # 8 K_T n^2 D^2 / pi = 8 T / (pi rho D^2)
        jet = ca.sqrt(ca.fmax(uP**2 + 8.0 * T / (math.pi * rho * D**2), 0.0) + _EPS_SPEED**2)
        eta = D / p["H_R"]
        kap = p["kappa"]
        uR = p["epsilon"] * ca.sqrt(
            eta * (uP * (1.0 - kap) + kap * jet) ** 2 + (1.0 - eta) * uP**2 + _EPS_SPEED**2
        )
        s = vr + p["l_R"] * r  # beta_R has the sign of -s
        gam = ca.if_else(s > 0, p["gamma_R_minus"], p["gamma_R_plus"])
        vR = -gam * s
        UR = ca.sqrt(uR**2 + vR**2)
        FN = 0.5 * rho * p["A_R"] * p["f_alpha"] * UR * (uR * ca.sin(delta) - vR * ca.cos(delta))
        X = (1.0 - p["t_P"]) * T - (1.0 - p["t_R"]) * FN * ca.sin(delta)
        Y = -(1.0 + p["a_H"]) * FN * ca.cos(delta)
        N = -(p["x_R"] + p["a_H"] * p["x_H"]) * FN * ca.cos(delta)
        return [X, Y, N]

    def straight_run(self, speed: float) -> tuple[Array, Array]:
        """Straight run at ``speed`` m/s ahead, rudder amidships: self-propulsion rps.

        The propeller speed is Brent's root of the surge balance on [0, n_max].

        Raises
        ------
        InputError
            Negative speed, or a speed that needs more than ``n_max``.
        """
        speed = self._check_speed(speed)
        n = self._solve_surge(
            speed, lambda z: np.array([0.0, z]), 0.0, self.p["n_max"], "propeller speed n [rps]"
        )
        x = np.zeros(self.nx)
        x[3] = speed
        return x, np.array([0.0, n])
