"""Closed-loop regression tests in one line: a scenario, seeds and metric bounds.

::

    from workbench.testing import assert_closed_loop, closed_loop_test

    def test_heading_autopilot_holds_course():
        assert_closed_loop("kvlcc2-heading-autopilot", seeds=range(3),
                           bounds={"heading_error_rms_deg": 2.0,        # upper bound
                                   "rudder_saturated_fraction": (0, 0.2), # [lower, upper]
                                   "settled": True})                    # required value

    # or, one pytest case per seed:
    test_berthing = closed_loop_test("esso-osaka-berthing", seeds=[1, 2],
                                     bounds={"berth_position_error": 2.0})

    # or a whole campaign against a stored baseline (workbench baseline save):
    def test_wind_sweep_regression(tmp_path):
        assert_matches_baseline("kvlcc2-heading-autopilot", "baselines/wind.json", runs=20,
                                axes=[("environment.wind.speed", [0, 10])],
                                out_dir=tmp_path)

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
    records = [run_one(scenario, dict(overrides or {}), s) for s in seeds]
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
    """
    import pytest

    seeds = [int(s) for s in seeds]
    for m, b in bounds.items():
        _normalise(m, b)
    bounds = dict(bounds)
    statuses = tuple(statuses)

    @pytest.mark.parametrize("seed", seeds)
    def test(seed: int) -> None:
        assert_closed_loop(scenario, [seed], bounds, overrides, statuses)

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
                                  "summary": res.summary}, tolerances)
    if not check.passed:
        lines = [f"{c['metric']} {c['stat']} = {c['value']!r} outside [{c['lower']:.6g}, "
                 f"{c['upper']:.6g}] (baseline {c['baseline']:.6g})" for c in check.failures()]
        lines += [f"metric {m} missing" for m in check.missing]
        raise AssertionError(f"campaign {res.scenario} vs baseline: {len(lines)} failure(s)\n  "
                             + "\n  ".join(lines))
    return check
