"""The plant core: one definition, three uses.

A plant subclass writes its right-hand side once, :meth:`Plant.dynamics`, in
CasADi operations on column vectors ``x`` (state), ``u`` (inputs) and ``w``
(disturbances). From that one definition the workbench derives

1. a compiled numeric function (:attr:`Plant.f`, evaluated through
   :class:`FastFunction` without per-call conversion),
2. exact Jacobians (:meth:`Plant.jacobians`) for trim and linearisation,
3. the symbolic expression for embedding in NMPC and EKF
   (:meth:`Plant.symbolic`, which accepts SX or MX arguments).

Conventions (the workbench's, everywhere): SI units and rad; earth frame x north, y east, psi from
north clockwise positive; body frame x forward, y starboard; positive rudder
angle turns the ship to starboard (positive yaw rate). Ship plants have the
states ``x``, ``y``, ``psi`` and a yaw rate ``r``; 3-DOF plants also ``u`` and
``v``. Each plant says where its origin is in :attr:`Plant.ORIGIN`. Those shared
signals (and the rudder, wind and current channels) and the planar kinematics are
written once in :mod:`plants.signals`; :func:`bracketed_root` is the straight-run
solvers' one bracket check and Brent root.
"""

from __future__ import annotations

import hashlib
import math
import numbers
import os
import pickle
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, ClassVar

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from plants.errors import DisturbanceError, InputError, ShapeError
from plants.lru import BoundedCache
from plants.parameters import ParameterSet, ParamSpec, validate_parameters

__all__ = [
    "Signal",
    "Plant",
    "FastFunction",
    "as_vector",
    "as_finite_vector",
    "casadi_name",
    "compile_function",
    "bracketed_root",
    "plant_key",
]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Signal:
    """A named scalar signal of a plant.

    Parameters
    ----------
    name : str
        Identifier used everywhere (logs, StateSpace names, scenario keys).
    unit : str
        SI unit.
    description : str
        One line.
    lower, upper : float
        Admissible range (inputs: actuator limits; states: physical bounds used
        by divergence checks). ``-inf``/``inf`` when unbounded.
    """

    name: str
    unit: str
    description: str
    lower: float = -np.inf
    upper: float = np.inf


def bracketed_root(
    g: Callable[[float], float],
    lo: float,
    hi: float,
    unreachable: Callable[[float, float], str],
    **brentq_options: Any,
) -> float:
    """Root of a scalar balance ``g`` on [lo, hi] by Brent's method (trim solvers).

    The straight-run solvers find the propulsion input (rps, shaft speed, force)
    that zeroes the surge balance; this is their one bracket check and root.

    Parameters
    ----------
    g : callable
        Balance as a function of the input (surge acceleration in m/s^2, or force in N).
    lo, hi : float
        Bracket of the input, in its unit.
    unreachable : callable
        ``unreachable(g(lo), g(hi))`` -> message of the :class:`InputError` raised
        when ``g`` has the same sign at both ends (no balance within the bracket).
    **brentq_options
        Passed to :func:`scipy.optimize.brentq` (``xtol``, ``rtol``, ``maxiter``).

    Returns
    -------
    float
        The root, in the input's unit (``lo`` itself when ``g(lo) == 0``).

    Raises
    ------
    InputError
        ``g(lo)`` and ``g(hi)`` have the same sign.

    >>> bracketed_root(lambda z: z * z - 2.0, 0.0, 2.0, lambda a, b: "none", xtol=1e-14)
    1.414213562373095
    """
    from scipy.optimize import brentq

    glo, ghi = g(lo), g(hi)
    if glo == 0.0:
        return lo
    if glo * ghi > 0:
        raise InputError(unreachable(glo, ghi))
    return float(brentq(g, lo, hi, **brentq_options))


def casadi_name(*parts: str) -> str:
    """A valid CasADi Function name from parts (non-alphanumerics become ``_``).

    >>> casadi_name("f", "mmg-standard")
    'f_mmg_standard'
    """
    s = "_".join(parts)
    s = "".join(c if c.isalnum() or c == "_" else "_" for c in s)
    return s if s[:1].isalpha() else "f_" + s


def as_vector(value: ArrayLike | None, n: int, name: str) -> Array:
    """Return ``value`` as a 1-D float array of length ``n``, or raise.

    ``None`` gives zeros. Wrong shapes are rejected with a message, never reshaped.
    """
    if value is None:
        return np.zeros(n)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(f"{name} = {value!r:.80}: expected a 1-D array of {n} numbers") from None
    if arr.ndim != 1 or arr.shape[0] != n:
        raise ShapeError(f"{name} must be a 1-D array of length {n}; got shape {arr.shape}")
    return arr


def as_finite_vector(value: ArrayLike | None, n: int, name: str) -> Array:
    """:func:`as_vector`, and every element finite (NaN and inf are rejected).

    >>> as_finite_vector([1.0, 2.0], 2, "x")
    array([1., 2.])
    """
    arr = as_vector(value, n, name)
    if not np.isfinite(arr).all():
        bad = [i for i, v in enumerate(arr.tolist()) if not math.isfinite(v)]
        raise InputError(f"{name} = {arr.tolist()!r}: element(s) {bad} not finite; expected "
                         "finite numbers")
    return arr


def check_number(value: Any, argument: str, unit: str = "") -> None:
    """Raise :class:`InputError` unless ``value`` is a real number (NaN passes: the
    caller's range check names it): an ``int``, a ``float``, a real NumPy scalar or a
    0-d array of integers or floats. Booleans, complex numbers, strings, sequences,
    arrays of one or more dimensions (or of another kind: booleans, strings) and None are
    refused.

    Parameters
    ----------
    value : object
        The value given.
    argument : str
        Its name in the error message.
    unit : str
        Its unit, named in the message.
    """
    if isinstance(value, np.ndarray | np.generic):
        ok = value.ndim == 0 and value.dtype.kind in "iuf"
    else:
        ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if not ok:
        raise InputError(f"{argument} = {value!r:.80}: expected a number"
                         + (f" ({unit})" if unit else ""))


def check_plant(obj: Any, argument: str = "plant") -> Plant:
    """``obj``, after checking it is a :class:`Plant` instance.

    Parameters
    ----------
    obj : object
        The value given.
    argument : str
        Its name in the error message.

    Raises
    ------
    InputError
        Not a plant (a class, a ship name string, another object); the message
        names the argument and what was given.
    """
    if isinstance(obj, Plant):
        return obj
    hint = (f"workbench.load_ship({obj!r})" if isinstance(obj, str)
            else "workbench.load_ship(name)")
    what = f"class {obj.__name__}" if isinstance(obj, type) else f"{type(obj).__name__} object"
    raise InputError(f"{argument} = {what}: expected a plants.core.Plant instance (for example "
                     f"{hint})")


def compile_function(function: ca.Function, optimisation: str | None = None) -> ca.Function:
    """The same CasADi Function as generated C, compiled and loaded (cached on disk).

    The generated C code compiled with :data:`plants.compile_cache.CFLAGS` (``-O3``,
    no fast-math) replaces CasADi's virtual machine
    (``workbench bench`` measures both; figures in ``docs/benchmarks.md``). The
    shared library is keyed by a hash of the serialised function, the compiler and
    its flags, and kept in
    ``$WORKBENCH_CACHE`` (default ``~/.cache/ship-workbench``), so each distinct
    function compiles once per machine. The cache is private and verified
    (:mod:`plants.compile_cache`): a folder or file not owned by the user or
    writable by others is refused, and each library's SHA-256 is checked before
    it is loaded. Without a C compiler, with ``WORKBENCH_NO_COMPILE=1``, or when
    the cache is refused, the function is returned unchanged (CasADi's VM).

    Parameters
    ----------
    function : casadi.Function
        An SX function (or an MX function of SX calls).
    optimisation : str or None
        ``"-O1"``, ``"-O2"`` or ``"-O3"`` instead of the ``-O3`` of the flags (a
        large function builds faster at a lower level); part of the cache key.

    Returns
    -------
    casadi.Function
        A ``casadi.external`` function with the same signature, or ``function``.
    """
    from plants.compile_cache import load_or_build

    if os.environ.get("WORKBENCH_NO_COMPILE"):
        return function
    key = hashlib.sha256((function.serialize() + ca.__version__).encode()).hexdigest()[:20]
    return load_or_build(function, key, optimisation)


class FastFunction:
    """Evaluate a CasADi Function through its buffer interface.

    CasADi's ordinary call converts every argument (tens of microseconds); the
    buffer interface reads and writes preallocated numpy arrays in place
    (a fraction of a microsecond). The returned arrays are reused on every
    call: copy them if you keep them.

    Parameters
    ----------
    function : casadi.Function
        Dense inputs and outputs, each a column vector.
    """

    def __init__(self, function: ca.Function) -> None:
        self.function = function
        self._buf, self._eval = function.buffer()
        self.args = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        self.res = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        for i, a in enumerate(self.args):
            self._buf.set_arg(i, memoryview(a))
        for i, r in enumerate(self.res):
            self._buf.set_res(i, memoryview(r))

    def __call__(self, *args: Array | float) -> Array:
        """Copy ``args`` into the buffers, evaluate, return the first output (reused)."""
        for dst, src in zip(self.args, args, strict=False):
            dst[:] = src
        self._eval()
        return self.res[0]

    def evaluate(self) -> None:
        """Evaluate with whatever is in :attr:`args` now (no copy at all)."""
        self._eval()


def plant_key(plant: Plant) -> tuple[Any, ...] | None:
    """A key equal for two plants that compute the same thing, or None.

    The plant's class, its :meth:`Plant.dynamics` function and a SHA-256 of its
    pickled state (:meth:`Plant.__getstate__`: every parameter value, the
    parameter set's name and provenance, and any attribute a subclass adds;
    without the compiled caches). Two plants loaded from the same file have equal
    keys; a plant with any parameter changed has another one. None for a plant
    whose state cannot be pickled (then nothing is shared).

    Examples
    --------
    >>> from plants.registry import load_ship
    >>> plant_key(load_ship("kvlcc2")) == plant_key(load_ship("kvlcc2"))
    True
    """
    try:
        state = pickle.dumps(plant.__getstate__(), protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:  # noqa: BLE001 - any unpicklable attribute: no key, no sharing
        return None
    return (type(plant), type(plant).dynamics, hashlib.sha256(state).digest())


#: Right-hand-side functions kept per process (least recently used dropped beyond this).
FUNCTION_CACHE_SIZE = 64

#: :func:`plant_key` -> the plant's ``f``: plants with equal keys share one
#: CasADi Function (each still has its own :class:`FastFunction` buffers).
_FUNCTIONS: BoundedCache[ca.Function] = BoundedCache(FUNCTION_CACHE_SIZE)


class Plant(ABC):
    """Base class of all plants: x' = f(x, u, w; p).

    Subclasses set the class attributes and implement :meth:`dynamics` and
    :meth:`straight_run`.

    Parameters
    ----------
    params : ParameterSet
        Validated parameters of one ship.
    """

    MODEL: ClassVar[str]
    """Registry key of the class (``[ship].model`` in parameter files)."""
    FAMILY: ClassVar[str]
    """Family word: nomoto, fossen, mmg, abkowitz."""
    STATES: ClassVar[tuple[Signal, ...]]
    INPUTS: ClassVar[tuple[Signal, ...]]
    DISTURBANCES: ClassVar[tuple[Signal, ...]] = ()
    PARAMETERS: ClassVar[Mapping[str, ParamSpec]]
    ORIGIN: ClassVar[str] = "midship"
    """Where the body-frame origin of the state lies."""

    def __init__(self, params: ParameterSet) -> None:
        validate_parameters(params.values, self.PARAMETERS, params.source_file)
        self.params = params
        self.p: Mapping[str, float] = params.values

    # ------------------------------------------------------------------ naming
    @property
    def name(self) -> str:
        """Ship name."""
        return self.params.name

    @property
    def state_names(self) -> list[str]:
        """State names in vector order."""
        return [s.name for s in self.STATES]

    @property
    def input_names(self) -> list[str]:
        """Input names in vector order."""
        return [s.name for s in self.INPUTS]

    @property
    def disturbance_names(self) -> list[str]:
        """Disturbance names in vector order (empty if the plant models none)."""
        return [s.name for s in self.DISTURBANCES]

    @property
    def nx(self) -> int:
        """Number of states."""
        return len(self.STATES)

    @property
    def nu(self) -> int:
        """Number of inputs."""
        return len(self.INPUTS)

    @property
    def nw(self) -> int:
        """Number of disturbance channels."""
        return len(self.DISTURBANCES)

    def state_index(self, name: str) -> int:
        """Index of a state by name, or :class:`InputError` listing the states."""
        try:
            return self.state_names.index(name)
        except ValueError:
            raise InputError(
                f"state {name!r} is not a state of {self.name} ({', '.join(self.state_names)})"
            ) from None

    def input_index(self, name: str) -> int:
        """Index of an input by name, or :class:`InputError` listing the inputs."""
        try:
            return self.input_names.index(name)
        except ValueError:
            raise InputError(
                f"input {name!r} is not an input of {self.name} ({', '.join(self.input_names)})"
            ) from None

    def disturbance_vector(self, **values: float) -> Array:
        """Disturbance vector from named values; unknown names are an error.

        Raises
        ------
        DisturbanceError
            A disturbance this plant does not model (never silently ignored).
        """
        w = np.zeros(self.nw)
        for key, val in values.items():
            if key not in self.disturbance_names:
                have = ", ".join(self.disturbance_names) or "none"
                raise DisturbanceError(
                    f"plant {self.name} ({self.MODEL}) does not model disturbance {key!r}; "
                    f"it models: {have}"
                )
            w[self.disturbance_names.index(key)] = float(val)
        return w

    # ------------------------------------------------------------ ship facts
    @property
    def length(self) -> float:
        """Reference length L (L_pp for ships), m."""
        return float(self.p["L"])

    @property
    def beam(self) -> float:
        """Beam B, m (L/6 when the parameter set has none)."""
        return float(self.p.get("B", self.length / 6.0))

    @property
    def service_speed(self) -> float:
        """Service (design) speed, m/s."""
        return float(self.p["U0"])

    @property
    def rudder_limit(self) -> float:
        """Maximum rudder angle, rad."""
        return float(self.p["delta_max"])

    @property
    def rudder_rate(self) -> float:
        """Maximum rudder rate, rad/s."""
        return float(self.p["delta_rate"])

    @property
    def has_rudder(self) -> bool:
        """Whether the plant has an input named ``delta``."""
        return "delta" in self.input_names

    def input_bounds(self) -> tuple[Array, Array]:
        """Lower and upper input limits (the rudder limit comes from parameters)."""
        lo = np.array([s.lower for s in self.INPUTS], dtype=float)
        hi = np.array([s.upper for s in self.INPUTS], dtype=float)
        if self.has_rudder:
            i = self.input_index("delta")
            lo[i], hi[i] = -self.rudder_limit, self.rudder_limit
        return lo, hi

    def check_rudder(self, delta: float, argument: str = "rudder") -> None:
        """Raise :class:`InputError` when a rudder angle exceeds the ship's limit (or no rudder)."""
        if not self.has_rudder:
            raise InputError(
                f"{argument}: ship {self.name} has no rudder input 'delta'; inputs: "
                f"{', '.join(self.input_names)}"
            )
        check_number(delta, argument, "rad")
        if not np.isfinite(delta) or abs(delta) > self.rudder_limit + 1e-12:
            raise InputError(
                f"{argument} = {np.degrees(delta):.6g} deg is beyond the rudder limit of "
                f"{self.name} (|delta| <= {np.degrees(self.rudder_limit):.6g} deg)"
            )

    # ------------------------------------------------------------- dynamics
    @abstractmethod
    def dynamics(self, x: Any, u: Any, w: Any, p: Mapping[str, Any]) -> Any:
        """Right-hand side x' = f(x, u, w; p) in CasADi operations.

        Parameters
        ----------
        x, u, w : casadi.SX or casadi.MX
            Column vectors of states, inputs and disturbances.
        p : mapping
            Parameter values (floats, or CasADi symbols for identification).

        Returns
        -------
        casadi.SX or casadi.MX
            Column vector of state derivatives, same units per second.
        """

    @abstractmethod
    def straight_run(self, speed: float) -> tuple[Array, Array]:
        """Trimmed straight run at ``speed`` m/s: (state, inputs).

        Plants with a propeller solve the self-propulsion rpm for ``speed``.
        """

    def nav(self, x: Array) -> tuple[float, float, float, float, float, float]:
        """(x, y, psi, u, v, r) of a state vector, in m, rad, m/s, rad/s."""
        names = self.state_names
        get = {n: float(x[i]) for i, n in enumerate(names)}
        return (get["x"], get["y"], get["psi"], get["u"], get["v"], get["r"])

    def nav_indices(self) -> dict[str, int]:
        """Indices of the navigation states the plant has (subset of x, y, psi, u, v, r)."""
        nav = ("x", "y", "psi", "u", "v", "r")
        return {n: i for i, n in enumerate(self.state_names) if n in nav}

    def initial_estimate(self, x: Array) -> dict[str, float]:
        """The navigation values an observer is reset with at state ``x``.

        The navigation states of ``x`` by name (:meth:`nav_indices`, m, rad, m/s,
        rad/s); a plant without a ``u`` state adds ``u`` from :meth:`nav` and
        ``v = 0``. Every path of a closed-loop run starts its observer from this.
        """
        initial = {k: float(x[i]) for k, i in self.nav_indices().items()}
        if "u" not in initial:
            initial["u"] = self.nav(x)[3]
            initial["v"] = 0.0
        return initial

    @cached_property
    def _symbols(self) -> tuple[ca.SX, ca.SX, ca.SX]:
        return (ca.SX.sym("x", self.nx), ca.SX.sym("u", self.nu), ca.SX.sym("w", self.nw))

    @cached_property
    def f(self) -> ca.Function:
        """Compiled CasADi Function ``f(x, u, w) -> xdot``.

        Built once per process for plants with equal :func:`plant_key` (a campaign
        loads a new plant object per run from the same file).
        """
        key = plant_key(self)
        cached = _FUNCTIONS.get(key) if key is not None else None
        if cached is not None:
            return cached
        x, u, w = self._symbols
        xdot = self.dynamics(x, u, w, self.p)
        function = ca.Function(
            casadi_name("f", self.MODEL), [x, u, w], [ca.vertcat(xdot)], ["x", "u", "w"],
            ["xdot"],
        )
        if key is not None:
            _FUNCTIONS.put(key, function)
        return function

    @cached_property
    def jacobian_function(self) -> ca.Function:
        """CasADi Function ``(x, u, w) -> (xdot, A, B, E)`` with exact Jacobians."""
        x, u, w = self._symbols
        xdot = self.f(x, u, w)
        return ca.Function(
            casadi_name("jac", self.MODEL),
            [x, u, w],
            [xdot, ca.jacobian(xdot, x), ca.jacobian(xdot, u), ca.jacobian(xdot, w)],
            ["x", "u", "w"],
            ["xdot", "A", "B", "E"],
        )

    @cached_property
    def fast_f(self) -> FastFunction:
        """The compiled right-hand side as a buffered :class:`FastFunction` (hot loops)."""
        return FastFunction(self.f)

    def rhs(self, x: ArrayLike, u: ArrayLike, w: ArrayLike | None = None) -> Array:
        """Numeric x' = f(x, u, w) as a new array (fast buffered evaluation).

        Raises
        ------
        ShapeError, InputError
            An argument of the wrong shape or with a non-finite element.
        """
        xv = as_finite_vector(x, self.nx, "x")
        uv = as_finite_vector(u, self.nu, "u")
        wv = as_finite_vector(w, self.nw, "w")
        return self.fast_f(xv, uv, wv).copy()

    def jacobians(
        self, x: ArrayLike, u: ArrayLike, w: ArrayLike | None = None
    ) -> tuple[Array, Array, Array]:
        """Exact Jacobians (A = df/dx, B = df/du, E = df/dw) at a point (finite arguments)."""
        xv = as_finite_vector(x, self.nx, "x")
        uv = as_finite_vector(u, self.nu, "u")
        wv = as_finite_vector(w, self.nw, "w")
        _, A, B, E = self.jacobian_function(xv, uv, wv)
        return (
            np.array(A, dtype=float).reshape(self.nx, self.nx),
            np.array(B, dtype=float).reshape(self.nx, self.nu),
            np.array(E, dtype=float).reshape(self.nx, self.nw),
        )

    def symbolic(self, x: Any, u: Any, w: Any | None = None) -> Any:
        """The plant's expression for embedding (SX or MX arguments)."""
        if w is None:
            w = ca.DM.zeros(self.nw)
        return self.f(x, u, w)

    # ------------------------------------------------------- python-control
    def to_nlsys(self, disturbances: bool = False, w: ArrayLike | None = None,
                 name: str | None = None, saturate: bool = True) -> Any:
        """The plant as a ``control.NonlinearIOSystem`` with named signals.

        States, inputs and outputs carry the plant's names (outputs = the full
        state), so python-control's ``input_output_response``, ``find_eqpt``,
        ``linearize`` and ``interconnect`` work on any ship. python-control is
        imported only here.

        Parameters
        ----------
        disturbances : bool
            Also expose the disturbance channels (:attr:`disturbance_names`,
            SI) as inputs after the control inputs; otherwise they are held at ``w``.
        w : array_like, optional
            Disturbance vector held when ``disturbances`` is False (default zeros).
        name : str, optional
            System name (default the ship name).
        saturate : bool
            Clip the control inputs to the ship's limits (:meth:`input_bounds`: the
            rudder at ``delta_max``, propeller and thruster speeds at theirs) before
            the dynamics, as the actuators of the closed loop do (default True);
            False evaluates the model at any input (outside its validity).

        Returns
        -------
        control.NonlinearIOSystem
            Continuous time; ``dx/dt = f(x, sat(u), w)`` in SI units and rad.

        Examples
        --------
        >>> import control
        >>> from plants.registry import load_ship
        >>> sys = load_ship("kvlcc2").to_nlsys()
        >>> sys.input_labels, sys.nstates
        (['delta', 'n'], 6)

        A rudder command beyond the 35 deg limit acts as 35 deg:

        >>> import numpy as np
        >>> x = np.array([0.0, 0.0, 0.0, 7.0, 0.0, 0.0])
        >>> bool(np.allclose(sys.dynamics(0.0, x, [1.0, 1.5]),
        ...                  sys.dynamics(0.0, x, [np.radians(35.0), 1.5])))
        True
        """
        import control

        nu = self.nu
        w_fixed = as_vector(w, self.nw, "w")
        rhs = self.rhs
        lo, hi = self.input_bounds()
        clip = (lambda u: np.minimum(np.maximum(u, lo), hi)) if saturate else (lambda u: u)

        if disturbances:
            def update(t: float, x: Array, u: Array, params: Any) -> Array:
                u = np.asarray(u, dtype=float)
                return rhs(x, clip(u[:nu]), u[nu:])
            inputs = self.input_names + self.disturbance_names
        else:
            def update(t: float, x: Array, u: Array, params: Any) -> Array:
                return rhs(x, clip(np.asarray(u, dtype=float)), w_fixed)
            inputs = self.input_names

        def output(t: float, x: Array, u: Array, params: Any) -> Array:
            return np.asarray(x, dtype=float)

        return control.NonlinearIOSystem(
            update, output, inputs=inputs, outputs=self.state_names,
            states=self.state_names, name=name or self.name)

    def __getstate__(self) -> dict[str, Any]:
        """Pickle state without the compiled CasADi caches (rebuilt on first use).

        Lets a plant travel to worker processes (campaigns with plant objects).
        """
        cached = {k for cls in type(self).__mro__ for k, v in vars(cls).items()
                  if isinstance(v, cached_property)}
        return {k: v for k, v in self.__dict__.items() if k not in cached}

    # ---------------------------------------------------------------- misc
    def time_scale(self, speed: float | None = None) -> float:
        """L / U, s: the natural time unit of the ship at ``speed`` (default service)."""
        U = self.service_speed if speed is None else float(speed)
        return self.length / max(abs(U), 1e-3 * self.length)

    def outline(self) -> Array:
        """Ship outline polygon in body coordinates (x forward, y starboard), m, shape (n, 2)."""
        from plants.geometry import hull_outline

        return hull_outline(self.length, self.beam)

    def describe(self) -> dict[str, Any]:
        """Facts for listings: name, model, family, L, source."""
        return {
            "name": self.name,
            "model": self.params.family,
            "plant_class": self.MODEL,
            "L": self.length,
            "U0": self.service_speed,
            "source": self.params.citation,
            "description": self.params.description,
            "states": self.state_names,
            "inputs": self.input_names,
            "disturbances": self.disturbance_names,
        }

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r}: states {self.state_names}>"


def names_of(signals: Sequence[Signal]) -> list[str]:
    """Names of a sequence of signals."""
    return [s.name for s in signals]
