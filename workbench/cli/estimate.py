"""``workbench estimate RECORD.csv --observer NAME``: observers on real records.

Thin front end of :mod:`workbench.data.estimate`; JSON keys are listed there.
"""

from __future__ import annotations

import argparse

from workbench.cli.common import add_json_flag, emit_json, print_table
from workbench.data.estimate import OBSERVER_NAMES, TUNED_GATE_PROBABILITY, estimate_record
from workbench.data.records import read_record

__all__ = ["register", "run"]


def register(p: argparse.ArgumentParser) -> None:
    """Add the options of ``estimate``."""
    p.add_argument("record", help="FRT-DS-ESSO record (CSV)")
    p.add_argument("--observer", required=True, choices=OBSERVER_NAMES,
                   help="observer to run")
    p.add_argument("--gnss-rate", type=float, default=None, metavar="HZ",
                   help="GNSS fix rate in Hz (default: every record sample)")
    p.add_argument("--r-pos", type=float, default=0.01, metavar="M",
                   help="GNSS position noise std per axis assumed by the filter, m "
                   "(default 0.01)")
    p.add_argument("--q-acc", type=float, default=0.005, metavar="M/S2",
                   help="process noise std of surge/sway acceleration, m/s^2 (default 0.005, "
                   "tuned on the records of workbench.data.ekf_tuning.TUNING_RECORDS)")
    p.add_argument("--q-rate", type=float, default=0.005, metavar="RAD/S2",
                   help="process noise std of the course/yaw acceleration, rad/s^2 "
                   "(default 0.005, tuned on the same records)")
    p.add_argument("--gate-probability", type=float, default=TUNED_GATE_PROBABILITY,
                   metavar="P", help="chi-square innovation gate of the filter's updates, in "
                   f"(0, 1]; 1 disables it (default {TUNED_GATE_PROBABILITY}, tuned with the "
                   "process noise)")
    p.add_argument("--min-speed", type=float, default=0.1, metavar="M/S",
                   help="compare only where the record speed exceeds this, m/s (default 0.1)")
    p.add_argument("--warmup", type=float, default=20.0, metavar="S",
                   help="seconds at the start not compared (default 20)")
    p.add_argument("--ship", default=None,
                   help="model-ekf/model-ukf: use this ship's full plant as the embedded model")
    add_json_flag(p)


def run(args: argparse.Namespace) -> int:
    """Run the observer on the record and print the comparison."""
    rec = read_record(args.record)
    out = estimate_record(rec, args.observer, args.gnss_rate, args.r_pos, args.q_acc,
                          args.q_rate, args.min_speed, args.warmup, args.ship,
                          args.gate_probability)
    out.pop("series")
    if args.json:
        emit_json(out)
    else:
        print(f"{args.observer} on {rec.name} ({out['samples']} samples compared)")
        print_table([[k, v] for k, v in out.items() if k not in ("observer", "record")],
                    ["metric", "value"])
    return 0
