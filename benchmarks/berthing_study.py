"""What the berthing studies of ``benchmarks/`` share: the targets, the per-run figures
read from a run's metrics and log, and the guard of the selection studies' seeds.

Used by ``rti_berthing.py``, ``ipopt_berthing.py``, ``rti_realtime_selection.py``,
``rti_guard_selection.py`` and ``rti_step_profile.py`` (imported as
``benchmarks.berthing_study``, with the repository's root on ``sys.path``).

Examples
--------
>>> targets_met("ok", {"final_position_error_m": 0.05, "final_heading_error_deg": 1.0,
...                    "contact": False, "fallback_stop": 0})
True
>>> selection_seeds_refused([11, 12, 205], ((1, 10), (201, 210)))
True
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

SCENARIO = "esso-berthing-nmpc"
#: the berthing targets of the tests and the claims: final position within 0.02 L = 0.06 m
#: of the berth (m), heading within 2 deg (deg)
TARGETS = {"final_position_error_m": 0.06, "final_heading_error_deg": 2.0}
#: the seeds that score the chosen design (``rti_berthing.py``): a selection never runs them
SCORING_SEEDS: tuple[tuple[int, int], ...] = ((1, 10),)


def solved_samples(log: Any) -> tuple[np.ndarray, np.ndarray]:
    """The controller's samples in a run's log, and the warm ones among them.

    Parameters
    ----------
    log : RunLog
        With the NMPC's ``diag.iterations`` (finite at the ticks the controller solved)
        and ``diag.solver_ok`` (1 for a solve that succeeded).

    Returns
    -------
    solved : ndarray of bool, shape (ticks,)
        The ticks at which the controller solved.
    warm : ndarray of bool, shape (solved.sum(),)
        Over those samples: not an IPOPT (re)initialisation, i.e. neither the first
        sample nor one right after a failed sample.
    """
    solved = np.isfinite(log.series("diag.iterations"))
    ok = log.series("diag.solver_ok")[solved]
    warm = ~np.concatenate([[True], ok[:-1] == 0.0])
    return solved, warm


def targets_met(status: str, figures: Mapping[str, Any]) -> bool:
    """Whether a run met the berthing targets.

    Parameters
    ----------
    status : str
        The run's status (``"ok"`` for a run that ran to its end).
    figures : mapping
        The run's metrics, or a study's row of them: ``contact`` (bool),
        ``fallback_stop`` (count of safe stops) and the :data:`TARGETS` figures
        (m, deg).

    Returns
    -------
    bool
        Status ok, no contact, no safe stop and each :data:`TARGETS` figure at most its
        target.
    """
    return bool(status == "ok" and not figures["contact"] and figures["fallback_stop"] == 0
                and all(figures[k] <= v for k, v in TARGETS.items()))


def berthing_figures(metrics: Mapping[str, Any], extra: Sequence[str] = ()) -> dict[str, Any]:
    """A run's berthing figures as the studies' rows hold them.

    Parameters
    ----------
    metrics : mapping
        The run's metrics (the ``berthing`` set).
    extra : sequence of str
        Further metrics given as floats, after ``min_quay_clearance_m``.

    Returns
    -------
    dict
        ``final_position_error_m`` (m), ``final_heading_error_deg`` (deg),
        ``min_quay_clearance_m`` (m) and ``extra`` as floats, ``contact`` (bool) and
        ``fallback_stop`` (int), in this order.
    """
    return {**{k: float(metrics[k]) for k in ("final_position_error_m",
                                              "final_heading_error_deg",
                                              "min_quay_clearance_m", *extra)},
            "contact": bool(metrics["contact"]), "fallback_stop": int(metrics["fallback_stop"])}


def warm_cpu_figures(cpu_ms: np.ndarray) -> dict[str, float]:
    """Median and 95th percentile of the solve CPU time over the warm samples.

    Parameters
    ----------
    cpu_ms : ndarray
        CPU time of the solving thread per warm sample, ms.

    Returns
    -------
    dict
        ``solve_cpu_ms_warm_median`` and ``solve_cpu_ms_warm_p95``, ms.
    """
    return {"solve_cpu_ms_warm_median": float(np.median(cpu_ms)),
            "solve_cpu_ms_warm_p95": float(np.percentile(cpu_ms, 95))}


def selection_seeds_refused(seeds: Sequence[int],
                            scoring: Sequence[tuple[int, int]] = SCORING_SEEDS) -> bool:
    """Whether any of ``seeds`` lies in one of the ``scoring`` ranges (inclusive)."""
    return any(a <= s <= b for s in seeds for a, b in scoring)


def refuse_scoring_seeds(ap: argparse.ArgumentParser, seeds: Sequence[int], study: str,
                         scoring: Sequence[tuple[int, int]] = SCORING_SEEDS) -> None:
    """Exit through ``ap.error`` when a selection study is given a seed that scores the
    chosen design.

    Parameters
    ----------
    ap : argparse.ArgumentParser
        The study's parser (its ``error`` prints the usage and exits with status 2).
    seeds : sequence of int
        The seeds asked for.
    study : str
        What runs on the other seeds ("selection", "profile"), for the message.
    scoring : sequence of (int, int)
        The scoring seed ranges, inclusive.
    """
    if selection_seeds_refused(seeds, scoring):
        ranges = " and ".join(f"{a}-{b}" for a, b in scoring)
        ap.error(f"seeds {ranges} score the chosen design; the {study} runs on others")
