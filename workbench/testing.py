"""Closed-loop regression tests in one line: a scenario, seeds and metric bounds.

Bounds: a number is an upper bound, a ``(lower, upper)`` pair bounds both sides
(None for an open side), a boolean is a required value. Metric names are those
of the scenario's ``[metrics].sets`` (``workbench run NAME --json`` lists them).

Examples
--------
>>> from workbench.testing import assert_closed_loop
>>> records = assert_closed_loop("cargo-nomoto2-heading", seeds=[1],
...                              bounds={"heading_error_steady_rms_deg": 4.0,  # upper bound
...                                      "rudder_rms_deg": (0.5, 10.0),  # [lower, upper]
...                                      "completed": True})  # required value
>>> records[0]["status"]
'ok'

A violated bound raises AssertionError naming the seed, the metric and the value:

>>> assert_closed_loop("cargo-nomoto2-heading", seeds=[1],
...                    bounds={"heading_error_steady_rms_deg": 0.5})  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
AssertionError: closed loop cargo-nomoto2-heading: 1 violation(s)
  seed 1: heading_error_steady_rms_deg = 2.66... > upper bound 0.5

One pytest case per seed (assign to a module-level ``test_*`` name); a
controller object replaces the scenario's:

>>> from workbench.testing import closed_loop_test
>>> test_autopilot = closed_loop_test("cargo-nomoto2-heading", seeds=[1, 2],
...                                   bounds={"heading_error_steady_rms_deg": 4.0})
>>> test_autopilot.pytestmark[0].args
('seed', [1, 2])

A whole campaign against a stored baseline (``workbench baseline save``, or
:func:`workbench.campaign.baseline.make_baseline` as here):

>>> import tempfile
>>> import workbench as wb
>>> from workbench.campaign.baseline import make_baseline, save_baseline
>>> from workbench.testing import assert_matches_baseline
>>> tmp = tempfile.TemporaryDirectory()
>>> d = tmp.name
>>> sc = wb.load_scenario("cargo-nomoto2-heading").with_overrides({"scenario.duration": 200.0})
>>> camp = wb.campaign(sc, runs=2, vary={"sensors.heading.noise": [0.1, 0.3]},
...                    executor="serial", progress=False)
>>> path = save_baseline(make_baseline({"scenario": camp.scenario, "runs": len(camp.records),
...                                     "summary": camp.summary,
...                                     "variants": camp.by_variant()}), d + "/noise.json")
>>> assert_matches_baseline(sc, path, runs=2, axes=[("sensors.heading.noise", [0.1, 0.3])],
...                         out_dir=d + "/store").passed
True
>>> tmp.cleanup()

Each run goes through :func:`workbench.campaign.runner.run_one` (the same function the
campaign executors call), so a regression test and a campaign of the same
scenario and seed give the same metrics. pytest is imported only by
:func:`closed_loop_test`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from plants.errors import InputError

__all__ = ["Bound", "check_bounds", "assert_closed_loop", "closed_loop_test",
           "assert_matches_baseline"]

#: an upper bound, a ``(lower, upper)`` pair (None for an open side) or a required bool
Bound = float | int | bool | tuple[float | None, float | None]


def _normalise(metric: str, bound: Any) -> tuple[str, Any]:
    if isinstance(bound, bool):
        return "bool", bound
    if isinstance(bound, int | float):
        if not math.isfinite(bound):
            raise InputError(f"bounds[{metric!r}] = {bound!r}: expected a finite upper bound")
        return "range", (None, float(bound))
    if isinstance(bound, tuple | list) and len(bound) == 2:
        lo, hi = bound
        for v in (lo, hi):
            if v is not None and (isinstance(v, bool) or not isinstance(v, int | float)
                                  or not math.isfinite(v)):
                raise InputError(f"bounds[{metric!r}] = {bound!r}: expected numbers or None")
        if lo is not None and hi is not None and lo > hi:
            raise InputError(f"bounds[{metric!r}] = {bound!r}: lower bound above upper bound")
        if lo is None and hi is None:
            raise InputError(f"bounds[{metric!r}] = {bound!r}: expected at least one bound")
        return "range", (None if lo is None else float(lo), None if hi is None else float(hi))
    raise InputError(
        f"bounds[{metric!r}] = {bound!r}: expected an upper bound, a (lower, upper) pair or "
        f"a required true/false"
    )


def check_bounds(record: Mapping[str, Any], bounds: Mapping[str, Bound],
                 statuses: Iterable[str] = ("ok",)) -> list[str]:
    """Violations of one run record, as readable lines (empty when it passes).

    Parameters
    ----------
    record : mapping
        A record of :func:`workbench.campaign.runner.run_one` (``seed``, ``variant``,
        ``status``, ``message``, ``metrics``).
    bounds : mapping
        Metric -> upper bound, ``(lower, upper)`` (inclusive; None for an open
        side) or a required boolean.
    statuses : iterable of str
        Accepted run statuses (default only ``ok``).
    """
    checks = {m: _normalise(m, b) for m, b in bounds.items()}
    where = f"seed {record.get('seed')}"
    if record.get("variant"):
        where += f" {record['variant']}"
    out = []
    status = record.get("status")
    if status not in tuple(statuses):
        out.append(f"{where}: status {status!r} ({record.get('message', '')}); "
                   f"expected {', '.join(statuses)}")
        if status == "error":
            return out
    metrics = record.get("metrics") or {}
    for m, (kind, b) in checks.items():
        if m not in metrics:
            out.append(f"{where}: metric {m!r} missing; the run has {sorted(metrics)}")
            continue
        v = metrics[m]
        if kind == "bool":
            if not isinstance(v, bool) or v is not b:
                out.append(f"{where}: {m} = {v!r}, expected {b!r}")
            continue
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            out.append(f"{where}: {m} = {v!r}, expected a finite number")
            continue
        lo, hi = b
        if lo is not None and v < lo:
            out.append(f"{where}: {m} = {v:.6g} < lower bound {lo:.6g}")
        if hi is not None and v > hi:
            out.append(f"{where}: {m} = {v:.6g} > upper bound {hi:.6g}")
    return out


def assert_closed_loop(
    scenario: Any,
    seeds: Iterable[int],
    bounds: Mapping[str, Bound],
    overrides: Mapping[str, Any] | None = None,
    statuses: Iterable[str] = ("ok",),
    *,
    controller: Any = None,
    observer: Any = None,
    plant: Any = None,
) -> list[dict[str, Any]]:
    """Run the scenario for every seed and assert the metric bounds.

    Parameters
    ----------
    scenario : Scenario or str
        Scenario object, name or TOML path.
    seeds : iterable of int
        Seeds to run (each one run of :func:`workbench.campaign.runner.run_one`).
    bounds : mapping
        Metric -> bound (see :func:`check_bounds`).
    overrides : mapping, optional
        Dotted scenario keys to set first (a variant).
    statuses : iterable of str
        Accepted run statuses (default only ``ok``).
    controller, observer, plant : object, optional
        Objects replacing the scenario's (as in :func:`workbench.run`).

    Returns
    -------
    list of dict
        The run records, for further assertions.

    Raises
    ------
    AssertionError
        Listing every violation with its seed.
    InputError
        Malformed bounds or no seeds.
    """
    from workbench.campaign.runner import run_one

    seeds = [int(s) for s in seeds]
    if not seeds:
        raise InputError("seeds = []: expected at least one seed")
    if not bounds:
        raise InputError("bounds = {}: expected at least one metric bound")
    for m, b in bounds.items():
        _normalise(m, b)
    statuses = tuple(statuses)
    parts = {k: v for k, v in (("controller", controller), ("observer", observer),
                               ("plant", plant)) if v is not None}
    records = [run_one(scenario, dict(overrides or {}), s, parts=parts or None) for s in seeds]
    problems = [p for r in records for p in check_bounds(r, bounds, statuses)]
    if problems:
        name = getattr(scenario, "name", scenario)
        raise AssertionError(f"closed loop {name}: {len(problems)} violation(s)\n  "
                             + "\n  ".join(problems))
    return records


def closed_loop_test(
    scenario: Any,
    seeds: Iterable[int],
    bounds: Mapping[str, Bound],
    overrides: Mapping[str, Any] | None = None,
    statuses: Iterable[str] = ("ok",),
    slow: bool = False,
    *,
    controller: Any = None,
    observer: Any = None,
    plant: Any = None,
) -> Callable[[int], None]:
    """A pytest test function, parametrised over ``seeds``, that asserts the bounds.

    Assign it to a module-level name starting with ``test_``.

    Parameters
    ----------
    scenario : Scenario or str
        Scenario object, name or TOML path.
    seeds : iterable of int
        One pytest case per seed.
    bounds : mapping
        Metric -> bound (see :func:`check_bounds`).
    overrides : mapping, optional
        Dotted scenario keys to set first.
    statuses : iterable of str
        Accepted run statuses.
    slow : bool
        Mark the cases ``slow`` (run with ``--runslow``).
    controller, observer, plant : object, optional
        Objects replacing the scenario's.
    """
    import pytest

    seeds = [int(s) for s in seeds]
    for m, b in bounds.items():
        _normalise(m, b)
    bounds = dict(bounds)
    statuses = tuple(statuses)

    @pytest.mark.parametrize("seed", seeds)
    def test(seed: int) -> None:
        assert_closed_loop(scenario, [seed], bounds, overrides, statuses,
                           controller=controller, observer=observer, plant=plant)

    if slow:
        test = pytest.mark.slow(test)
    test.__doc__ = f"Closed loop {getattr(scenario, 'name', scenario)}: bounds {bounds}."
    return test


def assert_matches_baseline(
    scenario: Any,
    baseline: Any,
    runs: int,
    axes: Iterable[tuple[str, Iterable[Any]]] = (),
    out_dir: Any = None,
    executor: str = "serial",
    tolerances: Mapping[str, Any] | None = None,
) -> Any:
    """Run a campaign and assert that its summary is within a stored baseline.

    Parameters
    ----------
    scenario : Scenario or str
        Scenario object, name or TOML path.
    baseline : path or dict
        A baseline file of ``workbench baseline save`` (or its loaded document).
    runs : int
        Seeds per variant (use the baseline's count for an exact comparison).
    axes : iterable of (key, values)
        Sweeps, as for :func:`workbench.campaign.runner.run_campaign`.
    out_dir : path, optional
        Campaign store (a pytest ``tmp_path`` keeps runs out of the project).
    executor : str
        ``serial`` (default), ``processes`` or ``dask``.
    tolerances : mapping, optional
        Metric -> :class:`workbench.campaign.baseline.Tolerance` overriding the stored ones.

    Returns
    -------
    BaselineCheck
        The passed check.

    Raises
    ------
    AssertionError
        Listing each statistic outside its tolerance and each missing metric.
    """
    from workbench.campaign.baseline import check_baseline, load_baseline
    from workbench.campaign.runner import run_campaign

    base = baseline if isinstance(baseline, Mapping) else load_baseline(baseline)
    res = run_campaign(scenario, runs, [(k, list(v)) for k, v in axes], executor=executor,
                       out_dir=out_dir, progress=False)
    check = check_baseline(base, {"scenario": res.scenario, "runs": len(res.records),
                                  "summary": res.summary, "variants": res.by_variant()},
                           tolerances)
    if not check.passed:
        lines = [f"{c['metric']}{' [' + c['variant'] + ']' if c.get('variant') else ''} "
                 f"{c['stat']} = {c['value']!r} outside [{c['lower']:.6g}, "
                 f"{c['upper']:.6g}] (baseline {c['baseline']:.6g})" for c in check.failures()]
        lines += [f"metric {m} missing" for m in check.missing]
        raise AssertionError(f"campaign {res.scenario} vs baseline: {len(lines)} failure(s)\n  "
                             + "\n  ".join(lines))
    return check
