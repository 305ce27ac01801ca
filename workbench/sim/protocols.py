"""Checks of user objects that take a plant's, controller's or observer's place in the loop.

The checks run when the run is built (:func:`workbench.sim.engine.build`),
before any simulation time: a missing or wrong method is one
:class:`plants.errors.InputError` naming the object, the method and the
protocol.

Controller protocol: ``commands`` (plant input names it sets) and
``step(t, estimate, reference) -> dict``; optional ``reset()``,
``diagnostics() -> dict`` and ``rate_hz`` (Hz). Observer protocol:
``measurements`` (sensor channels it consumes), ``predict(dt, inputs)``,
``update(channel, z, t)`` and ``estimate() -> dict``; optional
``reset(initial)``, ``diagnostics() -> dict`` and ``rate_hz``. An optional
method that is absent is simply not called (no ``diag.*``/``obs.*`` columns, no
reset: the per-run copy of the object is its starting state). Base classes with
these methods: :class:`controllers.base.Controller`,
:class:`observers.base.Observer` (subclassing them is not required). A plant
object must be a :class:`plants.core.Plant` (for example
``workbench.load_ship(name)``).
"""

from __future__ import annotations

import copy
import inspect
from collections.abc import Sequence
from typing import Any

from plants.errors import InputError

__all__ = ["check_controller", "check_observer", "check_plant", "reset_for_run",
           "CONTROLLER_PROTOCOL", "OBSERVER_PROTOCOL", "CHANNELS"]

#: method -> (argument names, required?) of each protocol
CONTROLLER_PROTOCOL: dict[str, tuple[tuple[str, ...], bool]] = {
    "step": (("t", "estimate", "reference"), True),
    "reset": ((), False),
    "diagnostics": ((), False),
}
OBSERVER_PROTOCOL: dict[str, tuple[tuple[str, ...], bool]] = {
    "predict": (("dt", "inputs"), True),
    "update": (("channel", "z", "t"), True),
    "estimate": ((), True),
    "reset": (("initial",), False),
    "diagnostics": ((), False),
}
#: sensor channels an observer may consume
CHANNELS = ("gnss", "heading", "rot", "log", "wind", "truth", "gnss2", "hpr")


def _copy(obj: Any, role: str) -> Any:
    try:
        return copy.deepcopy(obj)
    except Exception as exc:
        raise InputError(
            f"{role} = {type(obj).__name__} object: cannot be copied for a run "
            f"({type(exc).__name__}: {exc}); keep open files, locks and sockets out of it, "
            f"or create them in reset()"
        ) from None


def _signature(args: Sequence[str]) -> str:
    return f"({', '.join(args)})"


def _check_methods(obj: Any, role: str, protocol: dict[str, tuple[tuple[str, ...], bool]],
                   base: str) -> None:
    """Every required method present and callable with its arguments; optional ones, if
    present, callable with theirs."""
    name = type(obj).__name__
    expected = "; ".join(f"{m}{_signature(a)}{'' if req else ' (optional)'}"
                         for m, (a, req) in protocol.items())
    for method, (args, required) in protocol.items():
        if not hasattr(obj, method):
            if required:
                raise InputError(f"{role} = {name} object: no method {method}{_signature(args)} "
                                 f"of the {role} protocol ({base}: {expected})")
            continue
        fn = getattr(obj, method)
        if not callable(fn):
            raise InputError(f"{role} = {name} object: {method} = {fn!r} is not a method; the "
                             f"{role} protocol ({base}) expects {method}{_signature(args)}")
        try:
            sig = inspect.signature(fn)
        except (TypeError, ValueError):  # builtins without a signature: accept
            continue
        try:
            sig.bind(*args)
        except TypeError as exc:
            raise InputError(f"{role} = {name} object: {method}{sig} cannot be called as "
                             f"{method}{_signature(args)} ({exc}); the {role} protocol "
                             f"({base}) expects {method}{_signature(args)}") from None


def _check_rate(obj: Any, role: str) -> None:
    rate = getattr(obj, "rate_hz", None)
    if rate is not None and (isinstance(rate, bool) or not isinstance(rate, int | float)
                             or not rate > 0):
        raise InputError(f"{role} = {type(obj).__name__} object: rate_hz = {rate!r}; expected a "
                         "number > 0 (Hz) or no rate_hz attribute (optional)")


def check_plant(obj: Any, argument: str = "plant") -> Any:
    """The plant object, after checking it is a :class:`plants.core.Plant` (an error
    names ``argument``).

    Raises
    ------
    InputError
        Not a plant (a class, a name string, another object).
    """
    from plants.core import check_plant as _check

    return _check(obj, argument)


def check_controller(obj: Any, plant: Any) -> Any:
    """A per-run copy of a controller object, after checking its protocol.

    Parameters
    ----------
    obj : object
        With ``commands`` and ``step``.
    plant : Plant
        Every command must be one of its inputs.

    Raises
    ------
    InputError
        A missing or uncallable method, a method that does not take the protocol's
        arguments, a command that is not a plant input, a bad ``rate_hz``.
    """
    name = type(obj).__name__
    if isinstance(obj, type):
        raise InputError(f"controller = class {obj.__name__}: expected an instance "
                         f"(call it: {obj.__name__}(...))")
    _check_methods(obj, "controller", CONTROLLER_PROTOCOL, "controllers.base.Controller")
    commands = getattr(obj, "commands", None)
    if isinstance(commands, str) or not commands or not all(isinstance(c, str) for c in commands):
        raise InputError(f"controller = {name} object: commands = {commands!r}; expected a "
                         f"non-empty tuple of plant input names of {plant.name} "
                         f"({', '.join(plant.input_names)})")
    bad = [c for c in commands if c not in plant.input_names]
    if bad:
        raise InputError(f"controller = {name} object: commands {bad} are not inputs of "
                         f"{plant.name}; its inputs: {', '.join(plant.input_names)}")
    _check_rate(obj, "controller")
    return _copy(obj, "controller")


def check_observer(obj: Any) -> Any:
    """A per-run copy of an observer object, after checking its protocol.

    Raises
    ------
    InputError
        A missing or uncallable method, a method that does not take the protocol's
        arguments, ``measurements`` not a tuple of channels, a bad ``rate_hz``.
    """
    name = type(obj).__name__
    if isinstance(obj, type):
        raise InputError(f"observer = class {obj.__name__}: expected an instance "
                         f"(call it: {obj.__name__}(...))")
    _check_methods(obj, "observer", OBSERVER_PROTOCOL, "observers.base.Observer")
    meas = getattr(obj, "measurements", None)
    if isinstance(meas, str) or meas is None or not all(isinstance(c, str) for c in meas):
        raise InputError(f"observer = {name} object: measurements = {meas!r}; expected a "
                         f"tuple of sensor channels ({', '.join(CHANNELS)})")
    bad = [c for c in meas if c not in CHANNELS]
    if bad:
        raise InputError(f"observer = {name} object: measurements {bad} are not sensor "
                         f"channels; expected some of {', '.join(CHANNELS)}")
    _check_rate(obj, "observer")
    return _copy(obj, "observer")


def reset_for_run(observer: Any, controller: Any, initial: dict[str, Any]) -> None:
    """Reset the parts at the start of a run, as every path of the tick loop does: the
    observer with the plant's initial estimate (``reset(initial)``, when it has one), the
    innovation gates of the observer and of its ``gnss`` / ``heading`` filters (their
    counts are per run), then the controller (``reset()``, when it has one).

    Parameters
    ----------
    observer : object
        The loop's observer (protocol above).
    controller : object or None
        The loop's controller (None: an external policy's slot).
    initial : dict
        The navigation values of the initial state (``Plant.initial_estimate``).
    """
    if callable(getattr(observer, "reset", None)):  # optional for objects
        observer.reset(initial)
    for part in (observer, *(getattr(observer, a, None) for a in ("gnss", "heading"))):
        gate = getattr(part, "innovation_gate", None)
        if gate is not None:
            gate.reset()  # counts per run
    if controller is not None and hasattr(controller, "reset"):
        controller.reset()
