"""``workbench linearize --ship NAME --speed M/S [--json]``."""

from __future__ import annotations

import argparse

import numpy as np

from plants.registry import load_ship
from workbench.cli.common import add_json_flag, add_ship_argument, emit_json, print_table
from workbench.design.linearize import linearize_report


def register(p: argparse.ArgumentParser) -> None:
    """Add the options of ``linearize``."""
    add_ship_argument(p)
    p.add_argument("--speed", type=float, default=None,
                   help="straight-run speed in m/s (default: the ship's service speed)")
    add_json_flag(p)


def run(args: argparse.Namespace) -> int:
    """Linearise at the straight run and print A, B, eigenvalues, stability and Nomoto."""
    plant = load_ship(args.ship)
    rep = linearize_report(plant, args.speed)
    if args.json:
        emit_json(rep)
        return 0
    print(f"{plant.name} linearised at a straight run of {rep['speed']:.4g} m/s")
    print(f"states: {rep['states']}; inputs: {rep['inputs']}")
    with np.printoptions(precision=4, suppress=False, linewidth=120):
        print("A =\n", np.array(rep["A"]))
        print("B =\n", np.array(rep["B"]))
    print_table([[f"{re:.5g}", f"{im:.5g}"] for re, im in rep["eigenvalues"]],
                ["Re lambda [1/s]", "Im lambda [1/s]"])
    verdict = "stable" if rep["course_stable"] else "UNSTABLE"
    print(f"course {verdict}, stability index {rep['stability_index']:.4g}")
    if rep["nomoto"]:
        print_table([[k, v] for k, v in rep["nomoto"].items()], ["Nomoto", "value (SI)"])
    return 0
