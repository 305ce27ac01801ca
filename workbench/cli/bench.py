"""``workbench bench``: benchmark cases side by side in one process."""

from __future__ import annotations

import argparse
import sys

from plants.errors import InputError
from workbench.cli.common import add_json_flag, emit_json, print_table


def register(p: argparse.ArgumentParser) -> None:
    """Add the options of ``bench``."""
    p.add_argument("cases", nargs="*", help="case names (default: all); --list shows them")
    p.add_argument("--list", action="store_true", help="list the cases and exit")
    add_json_flag(p)


def run(args: argparse.Namespace) -> int:
    """Run the benchmark cases; JSON: ``{"cases": [...]}``."""
    from workbench.bench.cases import CASES, run_cases

    if args.list:
        names = list(CASES)
        emit_json({"cases": names}) if args.json else print("\n".join(names))
        return 0
    unknown = [c for c in args.cases if c not in CASES]
    if unknown:
        raise InputError(f"unknown benchmark case(s) {unknown}; known: {', '.join(CASES)}")
    progress = None if args.json else (lambda n: print(f"running {n} ...", file=sys.stderr))
    cases = run_cases(args.cases or None, progress)
    if args.json:
        emit_json({"cases": cases})
    else:
        rows = []
        for c in cases:
            if "error" in c:
                rows.append([c["name"], "error", c["error"], "", ""])
                continue
            rows.append([c["name"], f"{c['project_s'] * 1e6:.3f} us", c.get("peer", ""),
                         f"{c['peer_s'] * 1e6:.1f} us" if "peer_s" in c else "",
                         f"{c['peer_s'] / c['project_s']:.1f}x" if "peer_s" in c else ""])
        print_table(rows, ["case", "project", "peer", "peer time", "ratio"])
    return 0
