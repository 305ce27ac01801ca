"""``workbench scenarios [list]`` and ``workbench scenarios show NAME``.

``list`` (default) JSON (``--json``): a list of objects with ``name``,
``plant_model``, ``description``. ``show NAME`` prints the built-in scenario's
TOML file as it is, to copy and edit (``--json``: ``name``, ``path``, ``toml``).
"""

from __future__ import annotations

import argparse

from workbench.cli.common import add_json_flag, emit_json, print_table


def register(p: argparse.ArgumentParser) -> None:
    """Add the options of ``scenarios``."""
    p.add_argument("action", nargs="?", choices=["list", "show"], default="list",
                   help="list the scenarios (default) or show one's TOML")
    p.add_argument("name", nargs="?", default=None, help="show: the scenario name (or TOML path)")
    add_json_flag(p)


def run(args: argparse.Namespace) -> int:
    """List the scenarios shipped in ``workbench/sim/scenarios``, or print one."""
    from plants.errors import InputError
    from workbench.sim.scenario import list_scenarios, scenario_path

    if args.action == "show":
        if not args.name:
            names = ", ".join(r["name"] for r in list_scenarios())
            raise InputError(f"scenarios show: expected a scenario NAME; built-in: {names}")
        path = scenario_path(args.name)
        text = path.read_text(encoding="utf-8")
        if args.json:
            emit_json({"name": path.stem, "path": str(path), "toml": text})
        else:
            print(text, end="" if text.endswith("\n") else "\n")
        return 0
    if args.name:
        raise InputError(f"scenarios list takes no NAME (got {args.name!r}); "
                         f"use: workbench scenarios show {args.name}")
    rows = list_scenarios()
    if args.json:
        emit_json(rows)
    else:
        print_table([[r["name"], r["plant_model"], r["description"][:90]] for r in rows],
                    ["name", "plant_model", "description"])
    return 0
