"""Operating points, exact linearisation, course stability and Nomoto extraction.

Everything here works for any :class:`plants.core.Plant`: the Jacobians come from
the plant's one CasADi definition (automatic differentiation, no finite
differences), the operating points from a Newton solve on those Jacobians.

Course stability (straight-line dynamic stability): a ship is course stable when
every eigenvalue of its linearised *dynamic* subsystem (all states except the
position x, y and heading psi, which are ignorable at a straight run) lies in the
open left half-plane. For the linear sway-yaw model M nu' + N nu = b delta this
is Abkowitz's criterion C = Y_v (N_r - m x_G U) - N_v (Y_r - m U) > 0 together
with a positive damping trace (M. A. Abkowitz, "Lectures on ship hydrodynamics:
steering and manoeuvrability", Hy-5, Hydro- og Aerodynamisk Laboratorium, 1964;
Fossen 2021, Section 7.3 "straight-line stability"). Since C = det(N) and
A = -M^-1 N, sign(C) = sign(det A_vr) for the 2x2 sway-yaw block; for a
Nomoto model det = 1/(T1 T2), so C > 0 and T1 T2 > 0 coincide. The
non-dimensional index reported here is ``det(A_vr) (L/U)^2`` (= C'/det(M')),
``det(-A_b) (L/U)^n`` for an n-state yaw block (1/T' for first-order Nomoto).

Nomoto extraction: the yaw-rate-over-rudder transfer function of the linear
dynamic subsystem, reduced to its minimal realisation, written as
K (1 + T3 s)/((1 + T1 s)(1 + T2 s)) with T1, T2 the two slowest poles and T3
the slowest zero (Nomoto et al. 1956; Fossen 2021, Section 7.2), K = G(0).
A course-unstable ship has a pole in the right half-plane, hence T1 < 0 and,
since G(0) = K, a negative K for a positive rudder gain, as the literature
writes it (e.g. the fully loaded tanker of Fossen 2011 Table 7.3).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from plants.core import Plant, as_vector
from plants.errors import InputError, WorkbenchError

__all__ = [
    "TrimError",
    "OperatingPoint",
    "trim",
    "straight_run",
    "steady_turn",
    "user_point",
    "linearize",
    "dynamic_states",
    "Modes",
    "modes",
    "CourseStability",
    "course_stability",
    "NomotoParameters",
    "nomoto_from_statespace",
    "nomoto_from_plant",
    "stability_sweep",
    "linearize_report",
    "nomoto",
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


def _jacobian_at(plant: Plant, op: OperatingPoint, average: bool) -> tuple[Array, Array, bool]:
    """(A, B, kink): exact Jacobians, averaged across a kink when ``average``."""
    _, A, B, _ = _jac(plant, op.x, op.u, op.w)
    if not average:
        return A, B, False
    nav = plant.nav_indices()
    U = abs(op.x[nav["u"]]) if "u" in nav else plant.service_speed
    U = max(U, 1e-3)
    step = np.zeros(plant.nx)
    for n in dynamic_states(plant):
        i = plant.state_index(n)
        char = {"v": U, "r": U / plant.length, "u": max(U, abs(op.x[i]))}.get(n, 1.0)
        step[i] = 1e-7 * max(char, abs(op.x[i]))
    _, Ap, Bp, _ = _jac(plant, op.x + step, op.u, op.w)
    _, Am, Bm, _ = _jac(plant, op.x - step, op.u, op.w)
    sa = np.max(np.abs(A), initial=0.0) + 1e-300
    sb = np.max(np.abs(B), initial=0.0) + 1e-300
    if np.max(np.abs(Ap - Am)) > 1e-5 * sa or np.max(np.abs(Bp - Bm)) > 1e-5 * sb:
        return 0.5 * (Ap + Am), 0.5 * (Bp + Bm), True
    return A, B, False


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
    U = plant.service_speed if speed is None else float(speed)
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


def steady_turn(
    plant: Plant, rudder: float, speed: float | None = None, tol: float = 1e-10,
    r_guess: float | None = None,
) -> OperatingPoint:
    """Steady turn at a held rudder angle from the straight run at ``speed``.

    The other inputs (propeller rpm, ...) keep their straight-run values; all
    dynamic states are free, so the speed drops in the turn as it does at sea.

    Parameters
    ----------
    plant : Plant
    rudder : float
        Rudder angle, rad (positive: starboard).
    speed : float, optional
        Approach speed, m/s (default: service speed).
    tol : float
        Scaled residual tolerance.
    r_guess : float, optional
        Initial yaw rate, rad/s (default: from the linear model, clipped to
        0.5 U/L). Unstable ships have three turns at small rudder; the guess
        selects the branch.

    Returns
    -------
    OperatingPoint
        ``info["yaw_rate"]`` (rad/s), ``info["speed"]`` (m/s) and
        ``info["turning_diameter"]`` U/r (m, x2) of the turn.
    """
    plant.check_rudder(rudder)
    base = straight_run(plant, speed)
    U = base.info["speed"]
    x, u = base.x.copy(), base.u.copy()
    u[plant.input_index("delta")] = rudder
    dyn = dynamic_states(plant)
    ir = plant.state_index("r")
    if r_guess is None:
        nom = nomoto_from_plant(plant, U, base)
        rg = nom.K * rudder
        lim = 0.5 * U / plant.length
        r_guess = float(np.clip(rg, -lim, lim))
    x[ir] = r_guess
    op = trim(plant, x, u, dyn, (), dyn, w=base.w, tol=tol, kind="turn")
    nav = plant.nav_indices()
    sp = math.hypot(op.x[nav["u"]], op.x[nav["v"]]) if "u" in nav else U
    r = op.x[ir]
    op.info.update({"rudder": rudder, "approach_speed": U, "speed": sp, "yaw_rate": r,
                    "turning_diameter": 2 * sp / abs(r) if r != 0 else math.inf})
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
    side. With ``kinks="average"`` (default) a kink is detected by comparing the
    exact Jacobians a hair (1e-7 relative) to either side of the point in the
    dynamic states, and their mean is returned: the equivalent gain of a kink
    for small symmetric oscillations (describing function, A. Gelb and
    W. E. Vander Velde, Multiple-input describing functions, 1968), equal to the
    central difference. ``kinks="exact"`` returns the AD value at the point itself.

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
        ``average`` (default) or ``exact``, see above.

    Returns
    -------
    control.StateSpace
        Continuous time, with ``state_labels``, ``input_labels``,
        ``output_labels`` set to the plant's names (deviations from ``op``).
    """
    if op is None:
        op = straight_run(plant)
    if kinks not in ("average", "exact"):
        raise InputError(f"kinks = {kinks!r}: expected 'average' or 'exact'")
    A, B, kink = _jacobian_at(plant, op, kinks == "average")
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
    return sys


@dataclass
class Modes:
    """Eigen-decomposition of a linear system.

    Attributes
    ----------
    eigenvalues : ndarray of complex
        Sorted by real part, descending (least stable first), 1/s.
    vectors : ndarray, shape (n, n)
        Right eigenvectors in columns, each scaled to unit max-modulus.
    state_names : list of str
    time_constants : ndarray
        -1/Re(lambda), s (negative: unstable; inf for a zero eigenvalue).
    dominant_states : list of str
        For each mode, the state with the largest eigenvector component.
    """

    eigenvalues: NDArray[np.complex128]
    vectors: NDArray[np.complex128]
    state_names: list[str]
    time_constants: Array
    dominant_states: list[str]


def modes(sys: control.StateSpace) -> Modes:
    """Eigenvalues, eigenvectors and time constants of ``sys.A``."""
    A = np.asarray(sys.A, dtype=float)
    lam, V = np.linalg.eig(A)
    order = np.argsort(-lam.real, kind="stable")
    lam, V = lam[order], V[:, order]
    for j in range(V.shape[1]):
        k = int(np.argmax(np.abs(V[:, j])))
        if abs(V[k, j]) > 0:
            V[:, j] = V[:, j] / V[k, j]
    with np.errstate(divide="ignore"):
        tc = np.where(lam.real != 0, -1.0 / np.where(lam.real != 0, lam.real, 1.0), np.inf)
    names = list(sys.state_labels)
    dom = [names[int(np.argmax(np.abs(V[:, j])))] for j in range(V.shape[1])]
    return Modes(lam, V, names, tc, dom)


@dataclass
class CourseStability:
    """Course-stability verdict at one operating point.

    Attributes
    ----------
    stable : bool
        All eigenvalues of the dynamic subsystem in the open left half-plane.
    eigenvalues : ndarray of complex
        Of the dynamic subsystem, 1/s, least stable first.
    slowest : complex
        The least stable eigenvalue, 1/s.
    stability_index : float
        ``det(-A_b) (L/U)^n`` of the n x n sway-yaw block A_b (states v, r), or
        of the yaw block (r and auxiliary states) of a pure yaw model; > 0 on the
        stable side of Abkowitz's criterion (1/(T1' T2') for Nomoto).
    speed : float
        m/s.
    """

    stable: bool
    eigenvalues: NDArray[np.complex128]
    slowest: complex
    stability_index: float
    speed: float


def course_stability(plant: Plant, op: OperatingPoint | None = None) -> CourseStability:
    """Course-stability verdict and index of ``plant`` at ``op`` (module docstring).

    Parameters
    ----------
    plant : Plant
    op : OperatingPoint, optional
        Default: straight run at service speed.

    Returns
    -------
    CourseStability
    """
    if op is None:
        op = straight_run(plant)
    dyn = dynamic_states(plant)
    sys = linearize(plant, op, states=dyn, inputs=plant.input_names)
    lam = np.linalg.eigvals(np.asarray(sys.A))
    lam = lam[np.argsort(-lam.real, kind="stable")]
    nav = plant.nav_indices()
    U = math.hypot(op.x[nav["u"]], op.x[nav["v"]]) if "u" in nav else plant.service_speed
    tl = plant.length / max(U, 1e-9)
    A = np.asarray(sys.A)
    block = [dyn.index(n) for n in ("v", "r") if n in dyn]
    if "v" not in dyn:
        # pure yaw model: the yaw block is every dynamic state but surge
        block = [i for i, n in enumerate(dyn) if n != "u"]
    sub = A[np.ix_(block, block)]
    index = float(np.linalg.det(-sub) * tl ** len(block))
    stable = bool(np.all(lam.real < 0))
    return CourseStability(stable, lam, complex(lam[0]), index, U)


@dataclass
class NomotoParameters:
    """Nomoto parameters of a yaw-rate-over-rudder transfer function.

    Attributes
    ----------
    K : float
        Gain, 1/s (r per rad of rudder in steady state).
    T1, T2, T3 : float
        Time constants, s (T2 = T3 = 0 for a first-order response).
    T : float
        First-order equivalent T1 + T2 - T3, s.
    K_prime, T_prime : float
        K L/U and T U/L.
    speed, length : float
        U (m/s) and L (m) used for the prime system.
    poles, zeros : ndarray of complex
        Of the minimal yaw-rate transfer function, 1/s.
    """

    K: float
    T1: float
    T2: float
    T3: float
    T: float
    K_prime: float
    T_prime: float
    speed: float
    length: float
    poles: NDArray[np.complex128] = field(default_factory=lambda: np.zeros(0, complex))
    zeros: NDArray[np.complex128] = field(default_factory=lambda: np.zeros(0, complex))

    def as_dict(self) -> dict[str, float]:
        """The CLI keys: K, T1, T2, T3, T, K_prime, T_prime (SI units)."""
        return {k: getattr(self, k) for k in ("K", "T1", "T2", "T3", "T", "K_prime", "T_prime")}

    def transfer_function(self, order: int = 2) -> control.TransferFunction:
        """Yaw rate over rudder, r [rad/s] per delta [rad].

        ``order=2``: K (1 + T3 s)/((1 + T1 s)(1 + T2 s)); ``order=1``: K/(1 + T s).
        """
        if order == 1:
            return control.tf([self.K], [self.T, 1.0], inputs="delta", outputs="r")
        if order != 2:
            raise InputError(f"order = {order!r}: expected 1 or 2")
        num = self.K * np.array([self.T3, 1.0])
        den = np.polymul([self.T1, 1.0], [self.T2, 1.0])
        return control.tf(np.trim_zeros(num, "f") if self.T3 else [self.K],
                          np.trim_zeros(den, "f"), inputs="delta", outputs="r")


def _time_constant(p: complex) -> float:
    return float(-1.0 / p.real) if abs(p.imag) < 1e-9 * max(1.0, abs(p)) else math.nan


def _minimal_siso(
    A: Array, b: Array, c: Array, rtol: float = 1e-6
) -> tuple[NDArray[np.complex128], NDArray[np.complex128], float]:
    """Poles, zeros and G(0) of c (sI - A)^-1 b after pole-zero cancellation.

    The invariant zeros (finite generalised eigenvalues of the Rosenbrock pencil)
    include the decoupling zeros of uncontrollable or unobservable modes; every
    pole matched by such a zero is cancelled, which leaves the minimal
    realisation's poles and zeros (no slycot needed).
    """
    from scipy.linalg import eigvals

    n = A.shape[0]
    poles = list(np.linalg.eigvals(A))
    M = np.block([[A, b], [c, np.zeros((1, 1))]])
    N = np.zeros((n + 1, n + 1))
    N[:n, :n] = np.eye(n)
    with np.errstate(divide="ignore", invalid="ignore"):
        zz = eigvals(M, N)
    zeros = [z for z in zz if np.isfinite(z) and abs(z) < 1e12]
    kept_p, kept_z = [], list(zeros)
    for p in poles:
        match = [j for j, z in enumerate(kept_z) if abs(z - p) <= rtol * max(1.0, abs(p))]
        if match:
            kept_z.pop(match[0])
        else:
            kept_p.append(p)
    pr, zr = np.array(kept_p, complex), np.array(kept_z, complex)
    # gain from one evaluation of the full transfer function at s0
    s0 = 1j * (1.0 + np.max(np.abs(poles), initial=0.0))
    g0 = complex((c @ np.linalg.solve(s0 * np.eye(n) - A, b))[0, 0])
    if g0 == 0 or pr.size == 0:
        return pr, zr, 0.0
    k = g0 * np.prod(s0 - pr) / np.prod(s0 - zr)
    if np.any(np.abs(pr) == 0):
        return pr, zr, math.inf
    dc = k * np.prod(-zr) / np.prod(-pr)
    return pr, zr, float(np.real(dc))


def nomoto_from_statespace(
    sys: control.StateSpace, speed: float, length: float, rudder: str = "delta",
    yaw_rate: str = "r",
) -> NomotoParameters:
    """Nomoto K, T1, T2, T3 of the r/delta channel of a linear system.

    Parameters
    ----------
    sys : control.StateSpace
        Linear system with an input named ``rudder``; ``yaw_rate`` must be a state.
        Position and heading should already be removed (they add integrators).
    speed, length : float
        U (m/s) and L (m) for the prime system.
    rudder, yaw_rate : str
        Signal names.

    Returns
    -------
    NomotoParameters
        T1, T2 from the two slowest poles, T3 from the slowest zero (0 if none),
        K = G(0). Complex slow poles give T1 = T2 = nan, T from the sum.
    """
    names = list(sys.state_labels)
    if yaw_rate not in names:
        raise InputError(f"yaw_rate = {yaw_rate!r} is not a state of the system ({names})")
    ins = list(sys.input_labels)
    if rudder not in ins:
        raise InputError(f"rudder = {rudder!r} is not an input of the system ({ins})")
    A = np.asarray(sys.A, dtype=float)
    b = np.asarray(sys.B, dtype=float)[:, [ins.index(rudder)]]
    c = np.zeros((1, A.shape[0]))
    c[0, names.index(yaw_rate)] = 1.0
    poles, zeros, gain0 = _minimal_siso(A, b, c)
    if poles.size == 0:
        raise InputError("the rudder does not reach the yaw rate: no Nomoto model")
    poles = poles[np.argsort(np.abs(poles))]
    zeros = zeros[np.argsort(np.abs(zeros))] if zeros.size else zeros
    K = gain0
    T1 = _time_constant(poles[0])
    T2 = _time_constant(poles[1]) if poles.size > 1 else 0.0
    T3 = _time_constant(zeros[0]) if zeros.size else 0.0
    if poles.size > 1 and not math.isfinite(T1):
        Tsum = float(np.real(-1 / poles[0] - 1 / poles[1]))
    else:
        Tsum = T1 + T2
    T = Tsum - T3
    return NomotoParameters(K, T1, T2, T3, T, K * length / speed, T * speed / length,
                            speed, length, poles, zeros)


def nomoto_from_plant(
    plant: Plant, speed: float | None = None, op: OperatingPoint | None = None
) -> NomotoParameters:
    """Nomoto parameters of ``plant`` linearised at a straight run (or ``op``).

    Parameters
    ----------
    plant : Plant
        Must have a rudder input ``delta`` and a yaw-rate state ``r``.
    speed : float, optional
        Straight-run speed, m/s (default service speed); ignored when ``op`` given.
    op : OperatingPoint, optional

    Returns
    -------
    NomotoParameters
    """
    if not plant.has_rudder:
        raise InputError(f"ship {plant.name} has no rudder input 'delta'")
    if op is None:
        op = straight_run(plant, speed)
    U = op.info.get("speed", plant.service_speed if speed is None else speed)
    sys = linearize(plant, op, states=dynamic_states(plant), inputs=["delta"])
    return nomoto_from_statespace(sys, float(U), plant.length)


def stability_sweep(plant: Plant, speeds: ArrayLike) -> list[dict[str, Any]]:
    """Course stability and Nomoto parameters at a set of straight-run speeds.

    Parameters
    ----------
    plant : Plant
    speeds : array_like
        Speeds, m/s.

    Returns
    -------
    list of dict
        Per speed: ``speed``, ``course_stable``, ``stability_index``,
        ``slowest_eigenvalue`` [re, im] and the Nomoto keys.
    """
    out = []
    for U in np.asarray(speeds, dtype=float).ravel():
        op = straight_run(plant, float(U))
        cs = course_stability(plant, op)
        nom = nomoto_from_plant(plant, op=op)
        out.append({"speed": float(U), "course_stable": cs.stable,
                    "stability_index": cs.stability_index,
                    "slowest_eigenvalue": [cs.slowest.real, cs.slowest.imag],
                    **nom.as_dict()})
    return out


def linearize_report(plant: Plant, speed: float | None = None) -> dict[str, Any]:
    """Everything ``workbench linearize`` prints (JSON keys of the CLI contract).

    Parameters
    ----------
    plant : Plant
    speed : float, optional
        Straight-run speed, m/s.

    Returns
    -------
    dict
        ``ship``, ``speed``, ``states``, ``inputs``, ``outputs``, ``A``, ``B``,
        ``C``, ``D``, ``eigenvalues`` ([re, im] pairs), ``course_stable``,
        ``stability_index``, ``kink_averaged``, ``operating_point`` and ``nomoto``
        (None for a plant without rudder).
    """
    op = straight_run(plant, speed)
    sys = linearize(plant, op)
    lam = np.linalg.eigvals(np.asarray(sys.A))
    lam = lam[np.argsort(-lam.real, kind="stable")]
    cs = course_stability(plant, op)
    out: dict[str, Any] = {
        "ship": plant.name,
        "speed": op.info["speed"],
        "states": list(sys.state_labels),
        "inputs": list(sys.input_labels),
        "outputs": list(sys.output_labels),
        "A": np.asarray(sys.A).tolist(),
        "B": np.asarray(sys.B).tolist(),
        "C": np.asarray(sys.C).tolist(),
        "D": np.asarray(sys.D).tolist(),
        "eigenvalues": [[float(v.real), float(v.imag)] for v in lam],
        "course_stable": cs.stable,
        "stability_index": cs.stability_index,
        "kink_averaged": bool(op.info.get("kink", False)),
        "operating_point": {"x": op.x.tolist(), "u": op.u.tolist()},
    }
    has = plant.has_rudder and "r" in plant.state_names
    out["nomoto"] = nomoto_from_plant(plant, op=op).as_dict() if has else None
    return out


#: Short alias of :func:`nomoto_from_plant` (referred to as ``workbench.design.linearize.nomoto``).
nomoto = nomoto_from_plant
