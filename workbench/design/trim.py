"""Operating points (trim) and exact linearisation of any plant.

The Jacobians come from the plant's one CasADi definition (automatic
differentiation, no finite differences), the operating points from a Newton
solve on those Jacobians. :mod:`workbench.design.linearize` re-exports every
public name here and adds the steady turn, modes and course stability;
:mod:`workbench.design.nomoto` builds on this module only, so the two do not
import each other.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from plants.core import Plant, as_vector, check_plant
from plants.errors import InputError, WorkbenchError

__all__ = [
    "TrimError",
    "OperatingPoint",
    "trim",
    "straight_run",
    "user_point",
    "linearize",
    "dynamic_states",
    "KINK_POLICIES",
    "KINEMATIC_STATES",
    "PROPULSION_INPUTS",
]

Array = NDArray[np.float64]

#: States that are ignorable at a straight run (position and heading).
KINEMATIC_STATES = ("x", "y", "psi")
#: Input names tried, in order, as the propulsion input of a straight run.
PROPULSION_INPUTS = ("n", "n_prop", "rpm", "tau_X", "X", "thrust")


class TrimError(WorkbenchError):
    """An operating point could not be found (the message gives the residual)."""


@dataclass
class OperatingPoint:
    """A trimmed operating point of a plant.

    Attributes
    ----------
    x : ndarray, shape (nx,)
        State, SI units.
    u : ndarray, shape (nu,)
        Inputs, SI units.
    w : ndarray, shape (nw,)
        Disturbances.
    residual : ndarray
        Derivatives of the trimmed states at the solution (should be ~0), SI/s.
    kind : str
        ``straight``, ``turn`` or ``user``.
    info : dict
        Speed, rudder, iterations, which variables were free.
    """

    x: Array
    u: Array
    w: Array
    residual: Array
    kind: str
    info: dict[str, Any] = field(default_factory=dict)


def dynamic_states(plant: Plant) -> list[str]:
    """Names of the states that are not position or heading (x, y, psi)."""
    check_plant(plant)
    return [n for n in plant.state_names if n not in KINEMATIC_STATES]


def _propulsion_input(plant: Plant) -> str | None:
    for name in PROPULSION_INPUTS:
        if name in plant.input_names:
            return name
    return None


def trim(
    plant: Plant,
    x0: ArrayLike,
    u0: ArrayLike,
    free_states: Sequence[str],
    free_inputs: Sequence[str] = (),
    zero_derivatives: Sequence[str] | None = None,
    w: ArrayLike | None = None,
    tol: float = 1e-10,
    max_iter: int = 50,
    kind: str = "user",
) -> OperatingPoint:
    """Newton solve f_z(x, u) = 0 for the free states and inputs (exact Jacobian).

    Parameters
    ----------
    plant : Plant
    x0, u0 : array_like
        Initial guess; the values of the fixed states and inputs are kept.
    free_states, free_inputs : sequence of str
        Names of the unknowns.
    zero_derivatives : sequence of str, optional
        States whose derivative must vanish (default: :func:`dynamic_states`).
        Their number must equal the number of unknowns.
    w : array_like, optional
        Disturbance vector held fixed.
    tol : float
        Convergence tolerance on the scaled residual max |f_z| (L/U)-scaled.
    max_iter : int
        Newton iterations (with step halving).
    kind : str
        Label stored in the result.

    Returns
    -------
    OperatingPoint

    Raises
    ------
    InputError
        Unknown names or a non-square system.
    TrimError
        No convergence; the message gives the residual per state.
    """
    x = as_vector(x0, plant.nx, "x0").copy()
    u = as_vector(u0, plant.nu, "u0").copy()
    wv = as_vector(w, plant.nw, "w")
    zs = list(dynamic_states(plant) if zero_derivatives is None else zero_derivatives)
    ix = [plant.state_index(n) for n in free_states]
    iu = [plant.input_index(n) for n in free_inputs]
    iz = [plant.state_index(n) for n in zs]
    if len(ix) + len(iu) != len(iz):
        raise InputError(
            f"trim: {len(ix) + len(iu)} unknowns ({list(free_states) + list(free_inputs)}) "
            f"but {len(iz)} equations ({zs}); expected as many unknowns as zero derivatives"
        )
    scale = plant.time_scale()

    def resid(xx: Array, uu: Array) -> Array:
        return plant.rhs(xx, uu, wv)[iz]

    r = resid(x, u)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007
        if np.max(np.abs(r), initial=0.0) * scale < tol:
            break
        _, A, B, _ = (np.asarray(m) for m in _jac(plant, x, u, wv))
        J = np.hstack([A[np.ix_(iz, ix)], B[np.ix_(iz, iu)]])
        try:
            step = np.linalg.lstsq(J, -r, rcond=None)[0]
        except np.linalg.LinAlgError as exc:  # pragma: no cover - lstsq rarely fails
            raise TrimError(f"trim of {plant.name}: singular Jacobian ({exc})") from None
        lam = 1.0
        n0 = np.linalg.norm(r)
        while lam > 1e-4:
            xn, un = x.copy(), u.copy()
            xn[ix] += lam * step[: len(ix)]
            un[iu] += lam * step[len(ix):]
            rn = resid(xn, un)
            if np.all(np.isfinite(rn)) and np.linalg.norm(rn) < n0 * (1 - 1e-4 * lam) + 1e-300:
                break
            lam *= 0.5
        x, u, r = xn, un, rn
    ok = np.all(np.isfinite(r)) and np.max(np.abs(r), initial=0.0) * scale < max(tol, 1e-8)
    if not ok:
        detail = ", ".join(f"d{n}/dt = {v:.3g}" for n, v in zip(zs, r, strict=True))
        raise TrimError(
            f"trim ({kind}) of {plant.name} did not converge in {max_iter} iterations: "
            f"residual {detail} (free: {list(free_states) + list(free_inputs)})"
        )
    return OperatingPoint(
        x, u, wv, r, kind,
        {"iterations": it, "free_states": list(free_states), "free_inputs": list(free_inputs)},
    )


def _jac(plant: Plant, x: Array, u: Array, w: Array) -> tuple[Array, Array, Array, Array]:
    xd, A, B, E = plant.jacobian_function(x, u, w)
    return (
        np.array(xd, dtype=float).ravel(),
        np.array(A, dtype=float).reshape(plant.nx, plant.nx),
        np.array(B, dtype=float).reshape(plant.nx, plant.nu),
        np.array(E, dtype=float).reshape(plant.nx, plant.nw),
    )


#: Policies at a kink of a piecewise-smooth model (see :func:`linearize`).
KINK_POLICIES = ("average", "starboard", "port", "exact")


def _kink_step(plant: Plant, op: OperatingPoint) -> Array:
    """A hair (1e-7 relative) in every dynamic state, the direction the averaging uses."""
    nav = plant.nav_indices()
    U = abs(op.x[nav["u"]]) if "u" in nav else plant.service_speed
    U = max(U, 1e-3)
    step = np.zeros(plant.nx)
    for n in dynamic_states(plant):
        i = plant.state_index(n)
        char = {"v": U, "r": U / plant.length, "u": max(U, abs(op.x[i]))}.get(n, 1.0)
        step[i] = 1e-7 * max(char, abs(op.x[i]))
    return step


def _rudder_side_step(plant: Plant, op: OperatingPoint, B: Array) -> Array:
    """A hair along the state direction a starboard (positive) rudder starts: B[:, delta]."""
    if not plant.has_rudder:
        raise InputError(f"kinks = 'starboard'/'port' need a rudder input 'delta'; "
                         f"{plant.name} has inputs {plant.input_names}")
    scale = _kink_step(plant, op)  # 1e-7 times each state's characteristic size
    d = np.zeros(plant.nx)
    for n in dynamic_states(plant):
        i = plant.state_index(n)
        d[i] = B[i, plant.input_index("delta")] / scale[i]
    m = np.max(np.abs(d), initial=0.0)
    if m == 0.0:
        raise InputError(f"the rudder of {plant.name} does not act on its dynamic states at "
                         "this point: no starboard/port side")
    return scale * d / m


def _jacobian_at(plant: Plant, op: OperatingPoint, policy: str) -> tuple[Array, Array, bool]:
    """(A, B, kink found) with the Jacobians chosen by ``policy`` (:data:`KINK_POLICIES`)."""
    _, A, B, _ = _jac(plant, op.x, op.u, op.w)
    step = _kink_step(plant, op)
    _, Ap, Bp, _ = _jac(plant, op.x + step, op.u, op.w)
    _, Am, Bm, _ = _jac(plant, op.x - step, op.u, op.w)
    sa = np.max(np.abs(A), initial=0.0) + 1e-300
    sb = np.max(np.abs(B), initial=0.0) + 1e-300
    kink = bool(np.max(np.abs(Ap - Am)) > 1e-5 * sa or np.max(np.abs(Bp - Bm)) > 1e-5 * sb)
    if policy == "exact" or not kink:
        return A, B, kink
    if policy == "average":
        return 0.5 * (Ap + Am), 0.5 * (Bp + Bm), True
    side = _rudder_side_step(plant, op, B) * (1.0 if policy == "starboard" else -1.0)
    _, As, Bs, _ = _jac(plant, op.x + side, op.u, op.w)
    return As, Bs, True


def straight_run(plant: Plant, speed: float | None = None, tol: float = 1e-10) -> OperatingPoint:
    """Straight run at ``speed`` m/s, polished by Newton and checked.

    Starts from :meth:`Plant.straight_run` (each plant's own trim, e.g. the
    self-propulsion rpm) and solves again with the exact Jacobian: unknowns are
    the dynamic states except ``u`` (held at ``speed``) plus the propulsion input
    (``n`` etc., :data:`PROPULSION_INPUTS`) when the plant has one.

    Parameters
    ----------
    plant : Plant
    speed : float, optional
        Speed, m/s (default: service speed).
    tol : float
        Scaled residual tolerance.

    Returns
    -------
    OperatingPoint
    """
    check_plant(plant)
    try:
        U = plant.service_speed if speed is None else float(speed)
    except (TypeError, ValueError):
        raise InputError(f"speed = {speed!r:.80}: expected a finite number > 0 (m/s)") from None
    if not math.isfinite(U) or U <= 0:
        raise InputError(f"speed = {speed!r} m/s: expected a finite number > 0")
    x0, u0 = plant.straight_run(U)
    dyn = dynamic_states(plant)
    prop = _propulsion_input(plant)
    free = [n for n in dyn if n != "u"] if (prop and "u" in dyn) else dyn
    free_in = [prop] if (prop and "u" in dyn) else []
    op = trim(plant, x0, u0, free, free_in, dyn, tol=tol, kind="straight")
    op.info["speed"] = U
    return op


def user_point(
    plant: Plant, x: ArrayLike, u: ArrayLike, w: ArrayLike | None = None
) -> OperatingPoint:
    """An arbitrary point (not trimmed): the residual is simply the RHS there."""
    xv = as_vector(x, plant.nx, "x").copy()
    uv = as_vector(u, plant.nu, "u").copy()
    wv = as_vector(w, plant.nw, "w")
    return OperatingPoint(xv, uv, wv, plant.rhs(xv, uv, wv), "user", {})


def linearize(
    plant: Plant,
    op: OperatingPoint | None = None,
    states: Sequence[str] | None = None,
    inputs: Sequence[str] | None = None,
    outputs: Sequence[str] | None = None,
    kinks: str = "average",
) -> control.StateSpace:
    """Exact linearisation as a named ``control.StateSpace``.

    MMG models are only piecewise smooth at a straight run (|v|, |r| terms; the
    flow-straightening coefficient gamma_R differs for beta_R < 0 and > 0,
    Yasukawa & Yoshimura 2015), so their Jacobian at v = r = 0 depends on the
    side. A kink is detected by comparing the exact Jacobians a hair (1e-7
    relative) to either side of the point in the dynamic states. The policy:

    - ``"average"`` (default): their mean, the equivalent gain of a kink for
      small symmetric oscillations (describing function, A. Gelb and
      W. E. Vander Velde, Multiple-input describing functions, 1968), equal to
      the central difference: heading keeping, turns both ways;
    - ``"starboard"`` / ``"port"``: the one-sided Jacobian on the side a
      starboard (positive) / port rudder moves the ship to, i.e. along
      ``+-B[:, delta]``: the linear model of a turn of that sign;
    - ``"exact"``: the AD value at the point itself, i.e. whichever branch the
      model's ``if_else`` takes at exactly v = r = 0 (KVLCC2: the starboard side;
      Esso Osaka: the port side), kept for reference.

    Smooth points give the same matrices under every policy.

    Parameters
    ----------
    plant : Plant
    op : OperatingPoint, optional
        Where to linearise (default: :func:`straight_run` at service speed).
    states : sequence of str, optional
        Keep only these states (rows/columns of A); default all. Dropping a
        state is exact only if the kept states do not depend on it (true for
        x, y at any point and for psi without wind).
    inputs : sequence of str, optional
        Inputs to keep (default all).
    outputs : sequence of str, optional
        States measured (C selects them; D = 0). Default: the kept states.
    kinks : str
        ``average`` (default), ``starboard``, ``port`` or ``exact``, see above.

    Returns
    -------
    control.StateSpace
        Continuous time, with ``state_labels``, ``input_labels``,
        ``output_labels`` set to the plant's names (deviations from ``op``).
    """
    check_plant(plant)
    if op is None:
        op = straight_run(plant)
    elif not all(hasattr(op, a) for a in ("x", "u", "w", "info")):
        raise InputError(f"op = {type(op).__name__} object {op!r:.60}: expected an "
                         "OperatingPoint (workbench.straight_run(plant, speed))")
    if kinks not in KINK_POLICIES:
        raise InputError(f"kinks = {kinks!r}: expected one of {', '.join(KINK_POLICIES)}")
    A, B, kink = _jacobian_at(plant, op, kinks)
    sn = list(plant.state_names if states is None else states)
    inn = list(plant.input_names if inputs is None else inputs)
    on = list(sn if outputs is None else outputs)
    ix = [plant.state_index(n) for n in sn]
    iu = [plant.input_index(n) for n in inn]
    for n in on:
        if n not in sn:
            raise InputError(f"output {n!r} is not among the kept states {sn}")
    As = A[np.ix_(ix, ix)]
    Bs = B[np.ix_(ix, iu)]
    C = np.zeros((len(on), len(sn)))
    for i, n in enumerate(on):
        C[i, sn.index(n)] = 1.0
    D = np.zeros((len(on), len(inn)))
    sys = control.ss(As, Bs, C, D, states=sn, inputs=inn, outputs=on,
                     name=f"{plant.name}_lin")
    op.info["kink"] = kink
    op.info["kink_policy"] = kinks
    return sys
