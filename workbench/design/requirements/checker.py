"""The requirements checker: runs a task's items on a plant; markdown report and ship comparison.

Part of :mod:`workbench.design.requirements` (the items are in
:mod:`~workbench.design.requirements.items`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from plants.core import Plant, check_plant
from plants.errors import InputError, WorkbenchError
from workbench.design.requirements.context import TASKS, Context
from workbench.design.requirements.items import ITEMS

__all__ = ["check_requirements", "report_markdown", "comparison_table"]


def check_requirements(
    plant: Plant, task: str, progress: Callable[[str], None] | None = None
) -> list[dict[str, Any]]:
    """Run every item of ``task`` on ``plant``.

    Parameters
    ----------
    plant : Plant
    task : str
        ``collision-avoidance``, ``berthing`` or ``iec62065``.
    progress : callable, optional
        Called with each item id before it runs.

    Returns
    -------
    list of dict
        ``id``, ``text``, ``scope`` (``model`` or ``simulator``), ``verdict``
        (``pass``/``fail``/``n/a``), ``evidence``. A check that raises is a ``fail``
        whose evidence holds the error.
    """
    if task not in ITEMS:
        raise InputError(f"task = {task!r}: expected one of {', '.join(TASKS)}")
    ctx = Context(check_plant(plant), task)
    out = []
    for item in ITEMS[task]:
        if progress:
            progress(item.id)
        try:
            verdict, evidence = item.check(ctx)
        except (WorkbenchError, ArithmeticError, np.linalg.LinAlgError) as exc:
            verdict, evidence = "fail", {"reason": f"{type(exc).__name__}: {exc}"}
        out.append({"id": item.id, "text": item.text, "scope": item.scope, "verdict": verdict,
                    "evidence": evidence})
    return out


def _evidence_text(ev: dict[str, Any]) -> str:
    parts = []
    for k, v in ev.items():
        if isinstance(v, float):
            parts.append(f"{k} = {v:.4g}")
        elif isinstance(v, list) and v and isinstance(v[0], float):
            parts.append(f"{k} = [{', '.join(f'{x:.3g}' for x in v)}]")
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            parts.append(f"{k}: " + "; ".join(
                ", ".join(f"{a}={b:.3g}" if isinstance(b, float) else f"{a}={b}"
                          for a, b in d.items()) for d in v))
        else:
            parts.append(f"{k} = {v}")
    return "; ".join(parts)


def report_markdown(ship: str, task: str, items: list[dict[str, Any]]) -> str:
    """A markdown report of one checker run."""
    lines = [f"# Functional requirements: {task} on {ship}", "",
             "Checks from Sawada et al., Section 6 (IEC 62065 as the paper quotes it).", "",
             "| id | requirement | scope | verdict | evidence |", "|---|---|---|---|---|"]
    for it in items:
        ev = _evidence_text(it["evidence"]).replace("|", "/")
        lines.append(f"| {it['id']} | {it['text']} | {it.get('scope', 'model')} | "
                     f"**{it['verdict']}** | {ev} |")
    counts = {v: sum(1 for it in items if it["verdict"] == v) for v in ("pass", "fail", "n/a")}
    lines += ["", f"{counts['pass']} pass, {counts['fail']} fail, {counts['n/a']} n/a"]
    return "\n".join(lines) + "\n"


def comparison_table(ships: list[str], progress: Callable[[str], None] | None = None) -> str:
    """Markdown table: every item of every task (rows) against ``ships`` (columns).

    Parameters
    ----------
    ships : list of str
        Ship names (see :func:`plants.registry.available_ships`).
    progress : callable, optional
        Called with each ship name before its checks run.

    Returns
    -------
    str
        The table, with ``pass``/``fail``/``n/a`` per cell.
    """
    from plants.registry import load_ship

    verdicts: dict[str, dict[str, str]] = {}
    for name in ships:
        if progress:
            progress(name)
        plant = load_ship(name)
        for task in TASKS:
            for it in check_requirements(plant, task):
                verdicts.setdefault(it["id"], {})[name] = it["verdict"]
    mark = {"pass": "pass", "fail": "**fail**", "n/a": "n/a"}
    lines = ["| item | scope | " + " | ".join(ships) + " |", "|---" * (len(ships) + 2) + "|"]
    for task in TASKS:
        for item in ITEMS[task]:
            row = verdicts[item.id]
            lines.append(f"| {item.id} | {item.scope} | "
                         + " | ".join(mark[row[s]] for s in ships) + " |")
    return "\n".join(lines) + "\n"
