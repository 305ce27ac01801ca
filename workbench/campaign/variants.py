"""Campaign variants: ``--vary`` parsing, the Cartesian grid, variant and run ids, the run plan.

Run ids are ``<variant_id>-seed<seed>`` where ``variant_id`` is ``base``
without overrides, else ``v`` + the first 12 hex digits of the SHA-256 of the
overrides as canonical JSON (sorted keys); see :mod:`workbench.campaign.runner`.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from plants.errors import InputError
from workbench.limits import MAX_RUNS, MAX_VARIANTS, check_size
from workbench.options import check_seed, check_sweep_keys
from workbench.sim.metrics.registry import check_metric_names

#: largest number of values one ``--vary`` range may expand to
MAX_AXIS_VALUES = 100_000


def parse_value(text: str) -> Any:
    """A scalar from ``--vary`` text: int, float, ``true``/``false`` or a string.

    Quotes around a string are removed (``'"calm"'`` -> ``calm``).
    """
    s = text.strip()
    low = s.lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        return int(s)
    except ValueError:
        pass
    try:
        v = float(s)
    except ValueError:
        if len(s) >= 2 and s[0] == s[-1] and s[0] in "\"'":
            return s[1:-1]
        return s
    return v


def _range_values(key: str, spec: str) -> list[Any]:
    parts = spec.split(":")
    if len(parts) != 3:
        raise InputError(
            f"--vary {key}={spec!r}: a range is start:stop:step (three numbers, stop "
            f"included when the steps land on it), got {len(parts)} part(s)"
        )
    nums = []
    for name, p in zip(("start", "stop", "step"), parts, strict=True):
        v = parse_value(p)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise InputError(f"--vary {key}={spec!r}: {name} = {p!r} is not a finite number")
        nums.append(v)
    start, stop, step = nums
    if step == 0:
        raise InputError(f"--vary {key}={spec!r}: step = 0; expected a non-zero step")
    if (stop - start) * step < 0:
        raise InputError(
            f"--vary {key}={spec!r}: step {step} moves away from stop {stop}; expected a "
            f"step with the sign of stop - start"
        )
    # integer index, never a float arange: value_i = start + i * step
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > MAX_AXIS_VALUES:
        raise InputError(
            f"--vary {key}={spec!r} expands to {n} values; expected at most {MAX_AXIS_VALUES}"
        )
    if all(isinstance(v, int) for v in nums):
        return [start + i * step for i in range(n)]
    return [float(start + i * step) for i in range(n)]


def split_assignment(text: str, flag: str, form: str) -> tuple[str, str]:
    """The dotted key and the rest (both stripped) of a ``KEY=...`` text of ``flag``.

    Parameters
    ----------
    text : str
        ``KEY=...``.
    flag : str
        The option, for the message (``--vary``, ``--set``).
    form : str
        What was expected, for the message (``KEY=VALUE, e.g. ...``).

    Raises
    ------
    InputError
        No ``=``, an empty key or key part.
    """
    if "=" not in text:
        raise InputError(f"{flag} {text!r}: expected {form}")
    key, rest = (s.strip() for s in text.split("=", 1))
    if not key or any(not part for part in key.split(".")):
        raise InputError(f"{flag} {text!r}: expected a dotted scenario key before '='")
    return key, rest


def parse_list(spec: str, where: str) -> list[Any]:
    """The values of ``a,b,c`` (:func:`parse_value` each); ``where`` starts the message.

    Raises
    ------
    InputError
        An empty list item.
    """
    items = spec.split(",")
    if any(not s.strip() for s in items):
        raise InputError(f"{where}: empty list item; expected a,b,c")
    return [parse_value(s) for s in items]


def parse_vary(text: str) -> tuple[str, list[Any]]:
    """Parse one ``KEY=SPEC`` sweep.

    Parameters
    ----------
    text : str
        ``KEY=a,b,c`` (a list of values) or ``KEY=start:stop:step`` (a range,
        stop included when ``start + i*step`` lands on it within 1e-9 steps).
        KEY is a dotted scenario key, for example ``environment.wind.speed``;
        values are in the units of the scenario file (degrees where the TOML
        says degrees).

    Returns
    -------
    (str, list)
        The key and its values in order.

    Raises
    ------
    InputError
        No ``=``, an empty key or value, a malformed range, duplicate values.
    """
    key, spec = split_assignment(text, "--vary",
                                 "KEY=SPEC, e.g. environment.wind.speed=0,5,10")
    if not spec:
        raise InputError(f"--vary {text!r}: expected a list a,b,c or a range start:stop:step")
    if ":" in spec and "," not in spec:
        values = _range_values(key, spec)
    else:
        values = parse_list(spec, f"--vary {key}={spec!r}")
    seen = [json.dumps(v) for v in values]
    if len(set(seen)) != len(seen):
        raise InputError(f"--vary {key}={spec!r}: values repeat; expected distinct values")
    return key, values


def expand_variants(axes: Sequence[tuple[str, Sequence[Any]]]) -> list[dict[str, Any]]:
    """Cartesian product of the axes (first axis slowest), one overrides dict each.

    No axes give the single empty variant (the scenario as written).
    """
    keys = [k for k, _ in axes]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise InputError(f"--vary: key(s) {dup} given more than once; expected each key once")
    if not axes:
        return [{}]
    check_size("--vary " + " x ".join(f"{k} ({len(v)} values)" for k, v in axes),
               math.prod(len(v) for _, v in axes), MAX_VARIANTS, "variants")
    combos = itertools.product(*(v for _, v in axes))
    return [dict(zip(keys, combo, strict=True)) for combo in combos]


def _canonical(obj: Any) -> str:
    """Canonical JSON of ``obj`` (sorted keys, no spaces; other objects by ``str``)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


#: canonical JSON of an object (sorted keys): the key of variant ids and fingerprints
canonical = _canonical


def variant_id(overrides: Mapping[str, Any]) -> str:
    """``base`` for no overrides, else ``v`` + 12 hex digits of their SHA-256."""
    if not overrides:
        return "base"
    return "v" + hashlib.sha256(_canonical(dict(overrides)).encode()).hexdigest()[:12]


def run_id_for(overrides: Mapping[str, Any], seed: int) -> str:
    """The run id ``<variant_id>-seed<seed>`` (file name of the run's record)."""
    return f"{variant_id(overrides)}-seed{int(seed)}"


@dataclass(frozen=True)
class RunSpec:
    """One planned run.

    Attributes
    ----------
    index : int
        Position in the plan (variants outer, seeds inner).
    variant : dict
        Scenario overrides (dotted keys).
    seed : int
        Seed given to :func:`workbench.sim.engine.run`.
    run_id : str
        :func:`run_id_for` of variant and seed.
    """

    index: int
    variant: dict[str, Any]
    seed: int
    run_id: str


def plan_runs(variants: Sequence[Mapping[str, Any]], runs: int, base_seed: int) -> list[RunSpec]:
    """Every (variant, seed) pair: seeds ``base_seed + k``, ``k < runs``, per variant."""
    if isinstance(runs, bool) or not isinstance(runs, int | np.integer) or runs < 1:
        raise InputError(f"runs = {runs!r}: expected an integer >= 1")
    if isinstance(base_seed, bool) or not isinstance(base_seed, int | np.integer) or base_seed < 0:
        raise InputError(f"seed = {base_seed!r}: expected an integer >= 0")
    check_size(f"{len(variants)} variant(s) x runs = {int(runs)}", len(variants) * int(runs),
               MAX_RUNS, "runs")
    specs = []
    for variant in variants:
        for k in range(int(runs)):
            seed = int(base_seed) + k
            specs.append(RunSpec(len(specs), dict(variant), seed, run_id_for(variant, seed)))
    return specs


def check_campaign_options(axes: Sequence[tuple[str, Sequence[Any]]],
                           higher_is_better: Iterable[str], base_seed: Any) -> None:
    """The options of :func:`workbench.campaign.runner.run_campaign` that the runs cannot check.

    Raises
    ------
    InputError
        A sweep of a campaign key, an unknown metric in ``higher_is_better``, a bad seed.
    """
    check_sweep_keys(axes)
    check_metric_names(higher_is_better, "higher_is_better / --higher-is-better")
    if base_seed is not None:
        check_seed(base_seed, "base_seed / --seed")
