"""Checks of user objects that take a controller's or an observer's place in the loop.

A controller object needs ``commands`` (plant input names it sets) and
``step(t, estimate, reference) -> dict``; ``reset()`` and ``diagnostics()``
are optional. An observer object needs ``reset(initial)``, ``predict(dt,
inputs)``, ``update(channel, z, t)``, ``estimate() -> dict`` and
``measurements`` (channels it consumes); ``diagnostics()`` is optional. Base
classes with these methods: :class:`controllers.base.Controller`,
:class:`observers.base.Observer` (subclassing them is not required).
"""

from __future__ import annotations

import copy
from typing import Any

from plants.errors import InputError

__all__ = ["check_controller", "check_observer"]


def _copy(obj: Any, role: str) -> Any:
    try:
        return copy.deepcopy(obj)
    except Exception as exc:
        raise InputError(
            f"{role} = {type(obj).__name__} object: cannot be copied for a run "
            f"({type(exc).__name__}: {exc}); keep open files, locks and sockets out of it, "
            f"or create them in reset()"
        ) from None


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
        A missing method or attribute, or a command that is not a plant input.
    """
    name = type(obj).__name__
    if isinstance(obj, type):
        raise InputError(f"controller = class {obj.__name__}: expected an instance "
                         f"(call it: {obj.__name__}(...))")
    if not callable(getattr(obj, "step", None)):
        raise InputError(f"controller = {name} object: it has no method "
                         "step(t, estimate, reference) -> dict of commands")
    commands = getattr(obj, "commands", None)
    if isinstance(commands, str) or not commands or not all(isinstance(c, str) for c in commands):
        raise InputError(f"controller = {name} object: commands = {commands!r}; expected a "
                         f"non-empty tuple of plant input names of {plant.name} "
                         f"({', '.join(plant.input_names)})")
    bad = [c for c in commands if c not in plant.input_names]
    if bad:
        raise InputError(f"controller = {name} object: commands {bad} are not inputs of "
                         f"{plant.name}; its inputs: {', '.join(plant.input_names)}")
    rate = getattr(obj, "rate_hz", None)
    if rate is not None and (isinstance(rate, bool) or not isinstance(rate, int | float)
                             or not rate > 0):
        raise InputError(f"controller = {name} object: rate_hz = {rate!r}; expected a "
                         "number > 0 (Hz)")
    return _copy(obj, "controller")


def check_observer(obj: Any) -> Any:
    """A per-run copy of an observer object, after checking its protocol.

    Raises
    ------
    InputError
        A missing method or ``measurements`` attribute.
    """
    name = type(obj).__name__
    if isinstance(obj, type):
        raise InputError(f"observer = class {obj.__name__}: expected an instance "
                         f"(call it: {obj.__name__}(...))")
    missing = [m for m in ("reset", "predict", "update", "estimate")
               if not callable(getattr(obj, m, None))]
    if missing:
        raise InputError(f"observer = {name} object: missing method(s) {', '.join(missing)}; "
                         "expected reset(initial), predict(dt, inputs), update(channel, z, t), "
                         "estimate() -> dict")
    meas = getattr(obj, "measurements", None)
    if isinstance(meas, str) or meas is None or not all(isinstance(c, str) for c in meas):
        raise InputError(f"observer = {name} object: measurements = {meas!r}; expected a "
                         "tuple of sensor channels (gnss, heading, rot, log, wind, truth)")
    return _copy(obj, "observer")
