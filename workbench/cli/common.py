"""Helpers shared by the subcommands: JSON output, tables, ship arguments."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from typing import Any

from workbench.jsonio import to_jsonable

__all__ = [
    "to_jsonable",
    "emit_json",
    "print_table",
    "add_json_flag",
    "add_ship_argument",
    "add_simulation_options",
    "add_progress_flag",
]

# the command line writes figures to files: a non-interactive backend unless the
# user chose one (the library itself never forces a backend)
os.environ.setdefault("MPLBACKEND", "Agg")


def emit_json(obj: Any) -> None:
    """Print exactly one JSON document on stdout."""
    json.dump(to_jsonable(obj), sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def add_json_flag(parser: Any) -> None:
    """Add the ``--json`` flag every subcommand has."""
    parser.add_argument("--json", action="store_true", help="print one JSON document on stdout")


def add_progress_flag(parser: Any) -> None:
    """Add ``--progress/--no-progress`` (default: a bar on a terminal, none with ``--json``)."""
    parser.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                        help="progress bar on stderr (default: when stderr is a terminal)")


def add_ship_argument(parser: Any, default: str | None = None, help: str | None = None) -> None:
    """Add ``--ship`` (a ship name or a ship TOML file).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    default : str, optional
        Default ship; without one the option is required.
    help : str, optional
        Help text (default: "ship name or ship TOML file", with the default named).
    """
    text = "ship name or ship TOML file"
    if default is None:
        parser.add_argument("--ship", required=True, help=help or text)
    else:
        parser.add_argument("--ship", default=default, help=help or f"{text} (default: {default})")


def add_simulation_options(
    parser: Any,
    step_help: str = "integration step in s (default: chosen from the ship's scale)",
    plot_help: str = "save track and histories",
) -> None:
    """Add ``--step`` (integration step, s; ``None``: from the ship's scale) and ``--plot``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    step_help, plot_help : str
        Help texts of ``--step`` and of ``--plot FILE.png`` (``None``: no plot).
    """
    parser.add_argument("--step", type=float, default=None, help=step_help)
    parser.add_argument("--plot", default=None, metavar="FILE.png", help=plot_help)


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "-" if not math.isfinite(v) else f"{v:.4g}"
    return str(v)


def print_table(rows: Sequence[Sequence[Any]], header: Sequence[str] | None = None) -> None:
    """Print an aligned plain-text table."""
    data = [[_fmt(c) for c in r] for r in rows]
    if header:
        data.insert(0, list(header))
    widths = [max(len(r[i]) for r in data) for i in range(len(data[0]))]
    for j, r in enumerate(data):
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
        if header and j == 0:
            print("  ".join("-" * w for w in widths))
