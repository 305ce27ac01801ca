"""Actuators of a closed-loop run: dead time, angle/rpm limit, lag and rate limit.

Every plant input passes through an actuator; an input without a scenario table
gets an ideal one (no delay, no lag, no rate limit; the plant's own input
bounds). The rudder always gets the ship's steering gear (its ``delta_max`` and
``delta_rate`` unless the scenario says otherwise).

Model, per input, on the base tick ``h`` (tick index ``k``, command ``c``, actual ``a``):

1. dead time of ``d`` ticks: the command that acts at tick ``k`` is ``c[k - d]``
   (the initial command before the run began), so a delay of ``d h`` seconds
   shifts the signal by exactly that;
2. saturation: ``c_s = clip(c[k - d], lower, upper)``;
3. optional first-order lag of time constant ``T`` (zero-order-hold exact):
   ``a* = a + (1 - exp(-h/T)) (c_s - a)``; without lag ``a* = c_s``;
4. rate limit: ``a[k] = a[k-1] + clip(a* - a[k-1], -R h, R h)``.

``a[k]`` is held over ``[t_k, t_{k+1}]`` by the plant step. A propeller
reversal therefore passes through zero at the rate limit. Defaults:
steering gear 2.32 deg/s (SOLAS II-1/29: 35 deg to 30 deg the other side in
28 s) and 35 deg, the ship's parameter file; dead time, propeller rate and lag
have no standard value and are scenario parameters.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from plants.core import Plant
from plants.errors import InputError

__all__ = ["ActuatorSpec", "Actuators", "build_actuators", "rudder_input", "PROPELLER_INPUTS"]

Array = NDArray[np.float64]

#: plant input names taken as the propeller rpm (first match), rps.
PROPELLER_INPUTS = ("n_p", "n", "rps", "n_prop")


@dataclass(frozen=True)
class ActuatorSpec:
    """One actuator (SI units, rad for angles).

    Parameters
    ----------
    input : str
        Plant input name.
    dead_ticks : int
        Dead time in ticks (>= 0).
    lower, upper : float
        Saturation limits, input units.
    rate : float
        Rate limit, input units per s (``inf``: none).
    lag : float
        First-order time constant, s (0: none).
    """

    input: str
    dead_ticks: int = 0
    lower: float = -math.inf
    upper: float = math.inf
    rate: float = math.inf
    lag: float = 0.0


class Actuators:
    """All actuators of a plant, vectorised over its inputs.

    Parameters
    ----------
    specs : sequence of ActuatorSpec
        One per plant input, in input order.
    tick : float
        Base tick h, s.
    initial : array_like, shape (nu,)
        Initial actual values (and the command before the run began).
    """

    def __init__(self, specs: list[ActuatorSpec], tick: float, initial: ArrayLike) -> None:
        self.specs = list(specs)
        self.names = [s.input for s in specs]
        self.tick = float(tick)
        self.d = np.array([s.dead_ticks for s in specs], dtype=np.int64)
        self.cols = np.arange(len(specs))
        self.lower = np.array([s.lower for s in specs], dtype=float)
        self.upper = np.array([s.upper for s in specs], dtype=float)
        self.step_max = np.array([s.rate * self.tick for s in specs], dtype=float)
        self.alpha = np.array(
            [1.0 if s.lag <= 0.0 else -math.expm1(-self.tick / s.lag) for s in specs]
        )
        self.initial = np.array(initial, dtype=float)
        self.max_dead = int(self.d.max()) if len(specs) else 0
        # plain-float copies for the per-tick loop (a few inputs: scalar code is fastest)
        self._rows = [
            (i, int(s.dead_ticks), float(lo), float(hi), float(sm), float(al), float(a0))
            for i, (s, lo, hi, sm, al, a0) in enumerate(
                zip(specs, self.lower, self.upper, self.step_max, self.alpha, self.initial,
                    strict=True))
        ]
        self._a = [float(v) for v in self.initial]

    @property
    def a(self) -> Array:
        """The actual values of the last update (the initial ones before any), a copy."""
        return np.array(self._a, dtype=float)

    @a.setter
    def a(self, values: ArrayLike) -> None:
        """Set the actual values (a loop run elsewhere leaves the state it reached)."""
        self._a = [float(v) for v in np.asarray(values, dtype=float)]

    def reset(self) -> None:
        """Back to the initial actual values."""
        self._a = [float(v) for v in self.initial]

    def update(self, k: int, commands: Array, out: Array) -> None:
        """Actual values at tick ``k`` from the command log; written to ``out`` and kept.

        Parameters
        ----------
        k : int
            Tick index.
        commands : ndarray, shape (n, nu)
            Command log; rows ``<= k`` are read (row ``k - d`` per input).
        out : ndarray, shape (nu,)
            Destination of the actual values.
        """
        out[:] = self.update_rows(k, commands)  # one law for both paths

    def update_rows(self, k: int, commands: list[list[float]] | Array) -> list[float]:
        """:meth:`update` on the commands as rows of plain floats (the engine's loop).

        Parameters
        ----------
        k : int
            Tick index.
        commands : list of list of float, or ndarray of shape (n, nu)
            Command per tick and input; rows ``<= k`` are read (row ``k - d`` per
            input).

        Returns
        -------
        list of float
            Actual values at tick ``k`` (kept, as by :meth:`update`).
        """
        acts = self._a
        for i, d, lo, hi, sm, al, a0 in self._rows:
            row = k - d
            c = commands[row][i] if row >= 0 else a0
            if c < lo:
                c = lo
            elif c > hi:
                c = hi
            a = acts[i]
            target = c if al == 1.0 else a + al * (c - a)
            step = target - a
            if step > sm:
                a += sm
            elif step < -sm:
                a -= sm
            else:
                a = target  # exact: a dead time alone shifts the command bit for bit
            acts[i] = a
        return acts[:]

    def respond(self, commands: ArrayLike) -> Array:
        """Actual values for a whole command sequence (for tests and studies).

        Parameters
        ----------
        commands : array_like, shape (n, nu)
            Command per tick.

        Returns
        -------
        ndarray, shape (n, nu)
            Actual value per tick.
        """
        cmd = np.asarray(commands, dtype=float)
        if cmd.ndim != 2 or cmd.shape[1] != len(self.specs):
            raise InputError(
                f"commands must have shape (n, {len(self.specs)}); got {cmd.shape}"
            )
        self.reset()
        out = np.empty_like(cmd)
        for k in range(cmd.shape[0]):
            self.update(k, cmd, out[k])
        return out


def _ticks(key: str, seconds: float, tick: float) -> int:
    n = round(seconds / tick)
    if abs(n * tick - seconds) > 1e-9 * max(1.0, seconds):
        raise InputError(f"{key} = {seconds!r} s: expected a multiple of the tick {tick!r} s")
    return int(n)


def rudder_input(tables: Mapping[str, Any]) -> str:
    """The input the steering gear drives: ``[actuators.rudder] input`` of the scenario's
    ``[actuators]`` ``tables``, ``"delta"`` by default (whether the plant has it is the
    caller's question)."""
    return str(tables.get("rudder", {}).get("input", "delta"))


def build_actuators(plant: Plant, tables: Mapping[str, Mapping[str, Any]], tick: float,
                    initial: ArrayLike) -> Actuators:
    """Actuators for a scenario's ``[actuators]`` tables.

    Parameters
    ----------
    plant : Plant
    tables : mapping
        Validated ``actuators`` tables (``rudder``: rate deg/s, limit deg;
        ``propeller``/``thrusters``: SI input units).
    tick : float
        Base tick, s.
    initial : array_like
        Initial inputs (trim), input units.

    Returns
    -------
    Actuators

    Raises
    ------
    InputError
        A table names an input the plant does not have, or a limit above the
        plant's physical limit of that input.
    """
    names = plant.input_names
    lo, hi = plant.input_bounds()
    per: dict[str, ActuatorSpec] = {
        n: ActuatorSpec(n, 0, float(lo[i]), float(hi[i])) for i, n in enumerate(names)
    }

    def spec(key: str, inp: str, t: Mapping[str, Any], deg: bool) -> None:
        if inp not in names:
            raise InputError(
                f"actuators.{key}: input {inp!r} is not an input of {plant.name} "
                f"({', '.join(names)})"
            )
        i = names.index(inp)
        conv = math.radians if deg else float
        limit = t.get("limit")
        if limit is not None:
            physical = max(abs(float(lo[i])), abs(float(hi[i])))
            lim = conv(limit)
            if not math.isfinite(lim) or lim <= 0 or lim > physical * (1 + 1e-9):
                shown = (f"{math.degrees(physical):.6g} deg" if deg else f"{physical:.6g}")
                raise InputError(
                    f"actuators.{key}.limit = {limit!r}{' deg' if deg else ''}: expected a "
                    f"number > 0 and at most the physical limit of {plant.name}'s {inp} "
                    f"({shown}; an actuator cannot exceed the ship it drives)")
        lower, upper = (float(lo[i]), float(hi[i])) if limit is None else (-conv(limit),
                                                                              conv(limit))
        rate = t.get("rate")
        per[inp] = ActuatorSpec(
            inp,
            _ticks(f"actuators.{key}.dead_time", float(t.get("dead_time", 0.0)), tick),
            lower,
            upper,
            math.inf if rate is None else conv(rate),
            float(t.get("lag", 0.0)),
        )

    rud = dict(tables.get("rudder", {}))
    rin = rudder_input(tables)
    if rin in names or "rudder" in tables:
        rud.setdefault("limit", math.degrees(plant.rudder_limit))
        rud.setdefault("rate", math.degrees(plant.rudder_rate))
        spec("rudder", rin, rud, deg=True)
    if "propeller" in tables:
        t = tables["propeller"]
        inp = t.get("input") or next((n for n in PROPELLER_INPUTS if n in names), None)
        if inp is None:
            raise InputError(
                f"actuators.propeller: {plant.name} has no propeller input "
                f"(looked for {', '.join(PROPELLER_INPUTS)}; inputs: {', '.join(names)})"
            )
        spec("propeller", inp, t, deg=False)
    if "thrusters" in tables:
        t = tables["thrusters"]
        if not t.get("inputs"):
            raise InputError("actuators.thrusters.inputs: expected a non-empty list of inputs")
        for inp in t["inputs"]:
            spec("thrusters", inp, t, deg=False)
    return Actuators([per[n] for n in names], tick, initial)
