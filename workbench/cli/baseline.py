"""``workbench baseline save|check SOURCE``: campaign summaries as regression baselines."""

from __future__ import annotations

import argparse
from pathlib import Path

from workbench.cli.common import add_json_flag, emit_json, print_table


def register(p: argparse.ArgumentParser) -> None:
    """Add the options of ``baseline``."""
    p.add_argument("action", choices=["save", "check"],
                   help="save: store the campaign's summary; check: compare it with the stored one")
    p.add_argument("source", metavar="CAMPAIGN",
                   help="a campaign store directory (campaign --out) or campaign --json output")
    p.add_argument("--baseline", default=None, metavar="FILE",
                   help="baseline file (default: baselines/<scenario>.json)")
    p.add_argument("--tolerance", action="append", default=[], metavar="METRIC=SPEC",
                   help="per-metric tolerance: rel:X and/or abs:X (metric units), optionally "
                        "upper|lower (fail only on increase|decrease), e.g. "
                        "max_heading_error=rel:0.1,abs:0.01,upper")
    p.add_argument("--default-tolerance", default=None, metavar="SPEC",
                   help="save: tolerance of the other metrics (default rel:0.05,abs:1e-9)")
    p.add_argument("--stats", default="mean,p95,worst",
                   help="save: statistics stored (of mean,std,p95,min,max,worst)")
    p.add_argument("--metrics", default=None,
                   help="save: comma-separated metrics to store (default: all but the "
                        "wall-clock ones)")
    p.add_argument("--include-wall-clock", action="store_true",
                   help="save: also store wall-clock metrics (solve times), which differ "
                        "between identical runs")
    add_json_flag(p)


def _tolerances(specs: list[str]) -> dict:
    from plants.errors import InputError
    from workbench.campaign.baseline import parse_tolerance

    out = {}
    for s in specs:
        metric, tol = parse_tolerance(s)
        if metric is None:
            raise InputError(f"--tolerance {s!r}: expected METRIC=SPEC")
        out[metric] = tol
    return out


def run(args: argparse.Namespace) -> int:
    """Save or check a baseline; ``check`` returns 1 when it fails."""
    from workbench.campaign.baseline import (
        DEFAULT_TOLERANCE,
        check_baseline,
        load_baseline,
        load_summary,
        make_baseline,
        parse_tolerance,
        save_baseline,
    )

    campaign = load_summary(args.source)
    from workbench.sim.scenario import check_name

    if args.baseline:
        path = Path(args.baseline)
    else:  # the name comes from a file: it must not lead out of baselines/
        path = Path("baselines") / f"{check_name(campaign['scenario'], 'scenario')}.json"
    if args.action == "save":
        from workbench.outputs import check_output_file

        check_output_file(path, "--baseline")
    tols = _tolerances(args.tolerance)
    if args.action == "save":
        default = DEFAULT_TOLERANCE
        if args.default_tolerance:
            _, default = parse_tolerance(args.default_tolerance)
        metrics = [m.strip() for m in args.metrics.split(",")] if args.metrics else None
        doc = make_baseline(campaign, tols, default, [s.strip() for s in args.stats.split(",")],
                            metrics, include_wall_clock=args.include_wall_clock)
        save_baseline(doc, path)
        if args.json:
            emit_json({"baseline": str(path), "saved": True, **doc})
        else:
            print(f"baseline of {doc['scenario']} ({doc['runs']} runs, "
                  f"{len(doc['metrics'])} metrics) saved to {path}")
        return 0
    base = load_baseline(path)
    res = check_baseline(base, campaign, tols)
    if args.json:
        emit_json({"baseline": str(path), "scenario": campaign["scenario"], "passed": res.passed,
                   "checks": res.checks, "missing": res.missing, "new": res.new,
                   "notes": res.notes})
    else:
        rows = [[c["metric"] + (f" [{c['variant']}]" if c.get("variant") else ""), c["stat"],
                 c["baseline"], c["value"], c["lower"], c["upper"],
                 "ok" if c["passed"] else "FAIL"] for c in res.checks]
        print_table(rows, ["metric", "stat", "baseline", "now", "lower", "upper", ""])
        for m in res.missing:
            print(f"missing metric {m}: FAIL")
        for n in res.notes:
            print(f"note: {n}")
        print(f"baseline {path}: {'passed' if res.passed else 'FAILED'}")
    return 0 if res.passed else 1
