"""Abkowitz whole-ship model of the Mariner class cargo ship.

Source
------
M. S. Chislett, J. Strom-Tejsen, "Planar motion mechanism tests and full-scale
steering and manoeuvring predictions for a Mariner class vessel", Int.
Shipbuilding Progress 12:201-224 (1965); coefficients as tabulated by T. I.
Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed.
(Wiley 2021), and in his Marine Systems Simulator. The seed paper's Abkowitz equation is this form.

Model (prime system, L = 160.93 m, nominal U0 = 7.7175 m/s):

    m11 u_dot'                  = X(u', v', r', delta')
    m22 v_dot' + m23 r_dot'     = Y(u', v', r', delta')
    m32 v_dot' + m33 r_dot'     = N(u', v', r', delta')

with u' = (u - U0)/U the PERTURBATION surge speed, v' = v/U, r' = r L/U,
U = sqrt(u^2 + v^2), forces by 0.5 rho L^2 U^2, moments by 0.5 rho L^3 U^2,
m11 = m - X_udot, m22 = m - Y_vdot, m23 = m x_G - Y_rdot, m32 = m x_G - N_vdot,
m33 = I_z - N_rdot; dimensional accelerations follow as
u_dot = X' U^2/(L m11) etc. (r_dot with U^2/L^2). Y_r and N_r already contain
the centripetal terms (no m u r is added). X, Y, N are the third-order Taylor
polynomials of Chislett & Strom-Tejsen including the constant terms
Y_0 + Y_0u u' + Y_0uu u'^2 and N_0 + ... (propeller asymmetry): at zero rudder
the ship turns slowly, and a straight run needs a small trim rudder.

Sign convention: in Chislett & Strom-Tejsen's coefficients a positive rudder
angle gives a NEGATIVE yaw moment (N_delta < 0). The workbench convention is
positive rudder -> starboard turn (positive r), so the polynomial is evaluated
at delta' = -delta; all other signs (v, r positive to starboard) are the
source's. The constant terms are not affected: N_0 > 0 turns the ship slowly to
starboard at zero rudder.

The model has no propeller input: thrust is implicit in X (zero at u' = 0),
so the model is valid near U0 only.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np
from scipy.optimize import fsolve

from plants.core import Array, Plant
from plants.errors import InputError
from plants.parameters import ParamSpec
from plants.signals import RUDDER, earth_rates, planar_states

__all__ = ["Abkowitz", "X_TERMS", "Y_TERMS", "N_TERMS"]

#: Polynomial terms: coefficient name -> exponents of (u', v', r', delta').
X_TERMS: dict[str, tuple[int, int, int, int]] = {
    "X_u": (1, 0, 0, 0), "X_uu": (2, 0, 0, 0), "X_uuu": (3, 0, 0, 0),
    "X_vv": (0, 2, 0, 0), "X_rr": (0, 0, 2, 0), "X_dd": (0, 0, 0, 2),
    "X_udd": (1, 0, 0, 2), "X_rv": (0, 1, 1, 0), "X_vd": (0, 1, 0, 1),
    "X_uvd": (1, 1, 0, 1),
}
Y_TERMS: dict[str, tuple[int, int, int, int]] = {
    "Y_v": (0, 1, 0, 0), "Y_r": (0, 0, 1, 0), "Y_vvv": (0, 3, 0, 0), "Y_vvr": (0, 2, 1, 0),
    "Y_vu": (1, 1, 0, 0), "Y_ru": (1, 0, 1, 0), "Y_d": (0, 0, 0, 1), "Y_ddd": (0, 0, 0, 3),
    "Y_ud": (1, 0, 0, 1), "Y_uud": (2, 0, 0, 1), "Y_vdd": (0, 1, 0, 2), "Y_vvd": (0, 2, 0, 1),
    "Y_0": (0, 0, 0, 0), "Y_0u": (1, 0, 0, 0), "Y_0uu": (2, 0, 0, 0),
}
N_TERMS: dict[str, tuple[int, int, int, int]] = {
    "N" + k[1:]: e for k, e in Y_TERMS.items()
}

_P = ParamSpec
_PARAMS: dict[str, ParamSpec] = {
    "L": _P("m", "length between perpendiculars (prime-system length)", "positive"),
    "B": _P("m", "beam (outline only)", "positive"),
    "U0": _P("m/s", "nominal speed of the prime system (15 kn)", "positive"),
    "delta_max": _P("rad", "rudder angle limit", "positive"),
    "delta_rate": _P("rad/s", "rudder rate limit", "positive"),
    "m": _P("-", "mass m' (by 0.5 rho L^3)", "positive"),
    "I_z": _P("-", "yaw moment of inertia I'_z (by 0.5 rho L^5)", "positive"),
    "x_G": _P("-", "centre of gravity x'_G (in L, forward positive)", "any"),
    "X_udot": _P("-", "X'_udot", "any"),
    "Y_vdot": _P("-", "Y'_vdot", "any"),
    "Y_rdot": _P("-", "Y'_rdot", "any"),
    "N_vdot": _P("-", "N'_vdot", "any"),
    "N_rdot": _P("-", "N'_rdot", "any"),
    **{k: _P("-", f"{k}' (Chislett & Strom-Tejsen 1965)", "any")
       for k in (*X_TERMS, *Y_TERMS, *N_TERMS)},
}


def _poly(p: Mapping[str, Any], terms: Mapping[str, tuple[int, int, int, int]],
          u: Any, v: Any, r: Any, d: Any) -> Any:
    out = 0
    for name, (a, b, c, e) in terms.items():
        out = out + p[name] * u**a * v**b * r**c * d**e
    return out


class Abkowitz(Plant):
    """Abkowitz 3-DOF whole-ship plant (Mariner), states x, y, psi, u, v, r at the origin.

    ``u`` is the total surge speed over ground [m/s] (the polynomial uses the
    perturbation (u - U0)/U), ``v`` the sway speed [m/s], ``r`` the yaw rate
    [rad/s]; one input ``delta`` [rad], positive turns to starboard. No
    disturbance channels.

    Parameters
    ----------
    params : ParameterSet
        A ship file with ``model = "abkowitz"`` (e.g. ``mariner``).
    """

    MODEL = "abkowitz"
    FAMILY = "abkowitz"
    ORIGIN = "origin of the PMM coefficients (midship, x_G = -0.023 L)"
    STATES = planar_states(
        "the PMM coefficients' origin", u="total surge speed over ground", v="sway speed"
    )
    INPUTS = (RUDDER,)
    PARAMETERS = _PARAMS

    def inertia(self, p: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """Prime-system inertia terms m11, m22, m23, m32, m33 (Fossen's table notes)."""
        p = self.p if p is None else p
        m, xG = p["m"], p["x_G"]
        return {
            "m11": m - p["X_udot"],
            "m22": m - p["Y_vdot"],
            "m23": m * xG - p["Y_rdot"],
            "m32": m * xG - p["N_vdot"],
            "m33": p["I_z"] - p["N_rdot"],
        }

    def prime_forces(self, up: Any, vp: Any, rp: Any, delta: Any,
                     p: Mapping[str, Any] | None = None) -> tuple[Any, Any, Any]:
        """X', Y', N' of the Abkowitz polynomials.

        Parameters
        ----------
        up, vp, rp : float or CasADi
            u' = (u - U0)/U, v' = v/U, r' = r L/U (non-dimensional).
        delta : float or CasADi
            Rudder angle in the WORKBENCH convention, rad (evaluated at -delta).
        p : mapping, optional
            Parameters (default the plant's).

        Returns
        -------
        X, Y, N : float or CasADi
            Non-dimensional forces and moment (prime system).
        """
        p = self.p if p is None else p
        d = -delta  # source convention: positive rudder -> port turn
        return (_poly(p, X_TERMS, up, vp, rp, d), _poly(p, Y_TERMS, up, vp, rp, d),
                _poly(p, N_TERMS, up, vp, rp, d))

    def dynamics(self, x: Any, u: Any, w: Any, p: Mapping[str, Any]) -> Any:
        psi, uu, vv, r = x[2], x[3], x[4], x[5]
        L, U0 = p["L"], p["U0"]
        U = ca.sqrt(uu**2 + vv**2 + (1e-3 * U0) ** 2)  # regularised at rest
        up, vp, rp = (uu - U0) / U, vv / U, r * L / U
        X, Y, N = self.prime_forces(up, vp, rp, u[0], p)
        M = self.inertia(p)
        det = M["m22"] * M["m33"] - M["m23"] * M["m32"]
        u_dot = X * U**2 / L / M["m11"]
        v_dot = (M["m33"] * Y - M["m23"] * N) / det * U**2 / L
        r_dot = (-M["m32"] * Y + M["m22"] * N) / det * U**2 / L**2
        return ca.vertcat(*earth_rates(psi, uu, vv, r), u_dot, v_dot, r_dot)

    def trim(self) -> dict[str, float]:
        """Straight-run equilibrium: X' = Y' = N' = 0 at r = 0, solved for (u', v', delta).

        The constant terms Y_0, N_0 make the straight run need a small rudder
        angle and a small drift; the surge perturbation u' that balances the
        rudder and drift drag is solved with them (the model has no propeller).

        Returns
        -------
        dict
            ``u`` [m/s], ``v`` [m/s], ``delta`` [rad, workbench sign], the prime
            values ``u_p``, ``v_p`` and the residual norm of (X', Y', N').
        """
        U0 = self.p["U0"]

        def res(z: Array) -> Array:
            up, vp, d = z
            return np.array([float(f) for f in self.prime_forces(up, vp, 0.0, d)])

        z, info, ier, msg = fsolve(res, np.zeros(3), xtol=1e-14, full_output=True)
        if ier != 1:
            raise RuntimeError(f"Abkowitz trim of {self.name} did not converge: {msg}")
        up, vp, d = (float(c) for c in z)
        # u' = (u - U0)/U, v' = v/U with U = sqrt(u^2 + v^2): solve for u, v
        c = math.sqrt(max(1.0 - vp**2, 0.0))
        # u = U0 + up U and u = U c  ->  U = U0/(c - up)
        U = U0 / (c - up)
        return {"u": U * c, "v": vp * U, "delta": d, "u_p": up, "v_p": vp,
                "residual": float(np.linalg.norm(res(z)))}

    def straight_run(self, speed: float) -> tuple[Array, Array]:
        """Trimmed straight run (zero yaw rate): state and the trim rudder angle.

        The Abkowitz model has no propeller and is valid near U0; its only
        straight-run equilibrium is :meth:`trim` (speed within 0.1 % of U0 for
        the Mariner, with the trim rudder that cancels Y_0 and N_0 and a drift
        of v'). ``speed`` must lie within 1 % of that equilibrium speed.

        Raises
        ------
        InputError
            ``speed`` farther than 1 % from the equilibrium speed.
        """
        t = self.trim()
        U_eq = math.hypot(t["u"], t["v"])
        if not (math.isfinite(speed) and abs(speed - U_eq) <= 0.01 * U_eq):
            raise InputError(
                f"speed = {speed!r} m/s: the Abkowitz model {self.name} has no propeller; its "
                f"straight run is the equilibrium at {U_eq:.4f} m/s (U0 = {self.p['U0']} m/s), "
                f"expected a speed within 1 % of it"
            )
        return np.array([0.0, 0.0, 0.0, t["u"], t["v"], 0.0]), np.array([t["delta"]])
