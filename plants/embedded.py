"""Embedded models: the symbolic model a controller or observer carries.

An embedded model is usually not the plant: a Nomoto or linear 3-DOF model
derived from the full plant (by linearisation or fit, in
``workbench.design.linearize``/``workbench.design.reduction``), with its fit error recorded in
:attr:`EmbeddedModel.info`. It can also be the full plant itself
(:meth:`EmbeddedModel.from_plant`). Controllers and observers receive one of
these and never import a concrete plant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from plants.core import FastFunction, Plant, as_vector, casadi_name
from plants.discretize import RK4, ButcherTableau, rk_step
from plants.errors import InputError

__all__ = ["EmbeddedModel"]

Array = NDArray[np.float64]


@dataclass
class EmbeddedModel:
    """A continuous-time model x' = f(x, u) in CasADi form.

    Attributes
    ----------
    name : str
    f : casadi.Function
        ``f(x, u) -> xdot`` (SX or MX arguments both work).
    state_names, input_names : list of str
    info : dict
        Where it comes from (source plant, method, operating point, fit error).
    """

    name: str
    f: ca.Function
    state_names: list[str]
    input_names: list[str]
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def nx(self) -> int:
        """Number of states."""
        return len(self.state_names)

    @property
    def nu(self) -> int:
        """Number of inputs."""
        return len(self.input_names)

    @classmethod
    def from_plant(cls, plant: Plant, w: ArrayLike | None = None) -> EmbeddedModel:
        """The full plant as an embedded model, disturbances fixed at ``w``.

        ``info`` records the source, the method and the disturbance values used.
        """
        x = ca.SX.sym("x", plant.nx)
        u = ca.SX.sym("u", plant.nu)
        wn = as_vector(w, plant.nw, "w")
        f = ca.Function(casadi_name("emb", plant.MODEL), [x, u], [plant.f(x, u, ca.DM(wn))],
                        ["x", "u"], ["xdot"])
        return cls(plant.name, f, plant.state_names, plant.input_names,
                   {"source": plant.name, "method": "full plant",
                    "disturbances": dict(zip(plant.disturbance_names, wn.tolist(),
                                             strict=True))})

    @classmethod
    def linear(cls, name: str, A: ArrayLike, B: ArrayLike, state_names: list[str],
               input_names: list[str], x0: ArrayLike | None = None, u0: ArrayLike | None = None,
               info: dict[str, Any] | None = None) -> EmbeddedModel:
        """Linear model x' = A (x - x0) + B (u - u0) as an embedded model."""
        A_ = np.asarray(A, dtype=float)
        B_ = np.asarray(B, dtype=float)
        nx, nu = B_.shape
        x = ca.SX.sym("x", nx)
        u = ca.SX.sym("u", nu)
        xo = ca.DM(as_vector(x0, nx, "x0"))
        uo = ca.DM(as_vector(u0, nu, "u0"))
        f = ca.Function(casadi_name("emb", name), [x, u], [ca.mtimes(ca.DM(A_), x - xo)
                                                + ca.mtimes(ca.DM(B_), u - uo)],
                        ["x", "u"], ["xdot"])
        return cls(name, f, list(state_names), list(input_names), dict(info or {}))

    def index(self, name: str) -> int:
        """Index of a state by name."""
        return self.state_names.index(name)

    def step_expression(self, x: Any, u: Any, h: Any, substeps: int = 1,
                        tableau: ButcherTableau = RK4) -> Any:
        """Symbolic state after ``h`` s with ``u`` held (:func:`plants.discretize.rk_step`).

        Parameters
        ----------
        x, u : CasADi expressions
            State and held input.
        h : float or CasADi expression
            Step length, s (a symbol gives a step of variable length).
        substeps : int
            Equal sub-steps within ``h``.
        tableau : ButcherTableau
            Method (default RK4).
        """
        return rk_step(lambda xi: self.f(xi, u), x, h, tableau, substeps)

    def discretize(self, h: float, substeps: int = 1,
                   tableau: ButcherTableau = RK4) -> ca.Function:
        """One step of ``h`` s with held input: ``F(x, u) -> x_next`` (symbolic, default RK4).

        Raises
        ------
        InputError
            ``h`` not finite and > 0, or ``substeps`` not an integer in [1, 10000]
            (each sub-step adds four copies of the model to the expression).
        """
        if not (isinstance(h, int | float | np.floating) and math.isfinite(h) and h > 0):
            raise InputError(f"discretize h = {h!r} s: expected a finite number > 0")
        if isinstance(substeps, bool) or not isinstance(substeps, int | np.integer) or not (
                1 <= substeps <= 10_000):
            raise InputError(f"discretize substeps = {substeps!r}: expected an integer in "
                             "[1, 10000]")
        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        xn = self.step_expression(x, u, h, substeps, tableau)
        return ca.Function(casadi_name("F", self.name), [x, u], [xn], ["x", "u"], ["xn"])

    def with_kinematics(self) -> EmbeddedModel:
        """The model with the planar kinematics ``x, y, psi`` added if it lacks them.

        x' = u cos psi - v sin psi,  y' = u sin psi + v cos psi,  psi' = r (Fossen
        2021, Eq. 2.37) on a model with the velocity states ``u, v, r`` (m/s, m/s,
        rad/s); a model that already has ``x, y, psi`` is returned unchanged.
        """
        names = list(self.state_names)
        missing = [n for n in ("u", "v", "r") if n not in names]
        if missing:
            raise InputError(
                f"embedded model {self.name!r} has no states {missing}; expected u, v, r "
                f"(states: {names})"
            )
        if all(n in names for n in ("x", "y", "psi")):
            return self
        if any(n in names for n in ("x", "y", "psi")):
            raise InputError(
                f"embedded model {self.name!r} has only some of x, y, psi (states: {names})")
        xs = ca.SX.sym("x", 3 + self.nx)
        us = ca.SX.sym("u", self.nu)
        inner = xs[3:]
        d = self.f(inner, us)
        u_, v_, r_ = (inner[names.index(n)] for n in ("u", "v", "r"))
        psi = xs[2]
        kin = ca.vertcat(u_ * ca.cos(psi) - v_ * ca.sin(psi),
                         u_ * ca.sin(psi) + v_ * ca.cos(psi), r_)
        f = ca.Function("kinematic_model", [xs, us], [ca.vertcat(kin, d)], ["x", "u"], ["xdot"])
        info = dict(self.info)
        info["augmented"] = "planar kinematics x, y, psi added"
        return EmbeddedModel(self.name, f, ["x", "y", "psi", *names], list(self.input_names),
                             info)

    @classmethod
    def linear_velocity(cls, name: str, A: ArrayLike, B: ArrayLike, nu0: ArrayLike,
                        tau0: ArrayLike, input_names: list[str], kinematics: bool = False,
                        info: dict[str, Any] | None = None) -> EmbeddedModel:
        """Linear velocity model nu' = A (nu - nu0) + B (tau - tau0), nu = (u, v, r).

        The one builder of linear velocity models (the linear Fossen 3-DOF model,
        Fossen 2021, Sec. 7.3, about a straight run): the caller supplies the
        linearisation (A: 3 x 3 in 1/s, B: 3 x nu, nu0 in m/s, m/s, rad/s, tau0 in
        input units).

        Parameters
        ----------
        name : str
        A, B : array_like
        nu0, tau0 : array_like
            Velocities and inputs of the operating point.
        input_names : list of str
        kinematics : bool
            Add the planar kinematics (states ``x, y, psi, u, v, r``, see
            :meth:`with_kinematics`); else the states are ``u, v, r``.
        info : dict, optional
        """
        A_ = np.asarray(A, dtype=float)
        B_ = np.asarray(B, dtype=float)
        if A_.shape != (3, 3) or B_.ndim != 2 or B_.shape != (3, len(input_names)):
            raise InputError(
                f"linear velocity model {name!r}: A has shape {A_.shape}, B {B_.shape}; "
                f"expected (3, 3) and (3, {len(input_names)}) for nu = (u, v, r)")
        model = cls.linear(name, A_, B_, ["u", "v", "r"], list(input_names), x0=nu0, u0=tau0,
                           info={**dict(info or {}), "A": A_.tolist(), "B": B_.tolist(),
                                 "nu0": np.asarray(nu0, dtype=float).tolist(),
                                 "tau0": np.asarray(tau0, dtype=float).tolist()})
        if not kinematics:
            return model
        out = model.with_kinematics()
        out.info.pop("augmented", None)
        return out

    def jacobian_functions(self) -> ca.Function:
        """``J(x, u) -> (xdot, A, B)`` exact Jacobians."""
        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        xd = self.f(x, u)
        return ca.Function("J", [x, u], [xd, ca.jacobian(xd, x), ca.jacobian(xd, u)])

    def fast(self) -> FastFunction:
        """Buffered numeric evaluation of f."""
        return FastFunction(self.f)

    def rhs(self, x: ArrayLike, u: ArrayLike) -> Array:
        """Numeric x' (convenience; not for hot loops)."""
        return np.array(self.f(as_vector(x, self.nx, "x"), as_vector(u, self.nu, "u")),
                        dtype=float).ravel()
