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

    def discretize(self, h: float, substeps: int = 1) -> ca.Function:
        """One RK4 step of ``h`` s with held input: ``F(x, u) -> x_next`` (symbolic).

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
        xn = x
        dt = h / substeps
        for _ in range(substeps):
            k1 = self.f(xn, u)
            k2 = self.f(xn + dt / 2 * k1, u)
            k3 = self.f(xn + dt / 2 * k2, u)
            k4 = self.f(xn + dt * k3, u)
            xn = xn + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return ca.Function(casadi_name("F", self.name), [x, u], [xn], ["x", "u"], ["xn"])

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
