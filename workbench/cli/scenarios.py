"""``workbench scenarios``: the built-in closed-loop scenarios.

JSON (``--json``): a list of objects with ``name``, ``plant_model``, ``description``.
"""

from __future__ import annotations

import argparse

from workbench.cli.common import add_json_flag, emit_json, print_table


def register(p: argparse.ArgumentParser) -> None:
    """Add the options of ``scenarios``."""
    add_json_flag(p)


def run(args: argparse.Namespace) -> int:
    """List the scenarios shipped in ``workbench/scenarios``."""
    from workbench.sim.scenario import list_scenarios

    rows = list_scenarios()
    if args.json:
        emit_json(rows)
    else:
        print_table([[r["name"], r["plant_model"], r["description"][:90]] for r in rows],
                    ["name", "plant_model", "description"])
    return 0
