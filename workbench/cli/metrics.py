"""``workbench metrics``: the metric registry (unit, definition, sense of every key).

JSON (``--json``): a list of objects ``{"key", "unit", "definition", "sense"}``
sorted by key (templated keys carry ``{state}``, ``{input}``, ``{unit}`` or
``{rate}`` placeholders). ``--key NAME`` describes one concrete key instead
(one object; an unknown key is an error).
"""

from __future__ import annotations

import argparse

from workbench.cli.common import add_json_flag, emit_json, print_table


def register(p: argparse.ArgumentParser) -> None:
    """Add the options of ``metrics``."""
    p.add_argument("--key", default=None, help="describe one metric key (e.g. est_x_rms_m)")
    add_json_flag(p)


def run(args: argparse.Namespace) -> int:
    """Print the registry, or one key's entry."""
    from workbench.sim.metrics.registry import describe, metric_table

    rows = [describe(args.key)] if args.key else metric_table()
    if args.json:
        emit_json(rows[0] if args.key else rows)
    else:
        print_table([[r["key"], r["unit"], r["sense"], r["definition"][:80]] for r in rows],
                    ["key", "unit", "sense", "definition"])
    return 0
