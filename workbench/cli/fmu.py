"""``workbench fmu export --ship NAME --out NAME.fmu``: a plant as an FMI 2.0 co-simulation FMU.

JSON (``--json``): ``fmu`` (path written), ``ship``, ``model_identifier``,
``fmi_version``, ``inputs``, ``outputs``, ``parameters`` (variable names),
``max_step_s``.
"""

from __future__ import annotations

import argparse

from workbench.cli import common
from workbench.cli.common import add_json_flag, emit_json


def register(p: argparse.ArgumentParser) -> None:
    """Add the ``fmu`` actions (``export``)."""
    sub = p.add_subparsers(dest="action", metavar="ACTION")
    sub.required = True
    e = sub.add_parser("export", help="build an FMU of a ship plant (PythonFMU)")
    common.add_ship_argument(e)
    e.add_argument("--out", required=True, help="FMU file to write (NAME.fmu)")
    e.add_argument("--max-step", type=float, default=None,
                   help="longest integration sub-step in s (default: from the ship's scale)")
    e.add_argument("--stop-time", type=float, default=100.0,
                   help="stop time of the FMU's default experiment, s (default 100)")
    add_json_flag(e)


def run(args: argparse.Namespace) -> int:
    """Build the FMU and describe its interface."""
    import json
    import zipfile

    from workbench.io.fmu import export_fmu, model_identifier

    path = export_fmu(args.ship, args.out, args.max_step, args.stop_time)
    with zipfile.ZipFile(path) as z:
        xml = z.read("modelDescription.xml").decode("utf-8")
        meta = json.loads(z.read("resources/ship.json"))
    import xml.etree.ElementTree as ET

    root = ET.fromstring(xml)
    by = {"input": [], "output": [], "parameter": []}
    for v in root.iter("ScalarVariable"):
        by.setdefault(v.get("causality", "local"), []).append(v.get("name"))
    doc = {"fmu": str(path), "ship": meta["ship"], "model_identifier": model_identifier(args.ship),
           "fmi_version": root.get("fmiVersion"), "inputs": by["input"],
           "outputs": by["output"], "parameters": by["parameter"],
           "max_step_s": meta["max_step"]}
    if args.json:
        emit_json(doc)
    else:
        print(f"wrote {path}: FMI {doc['fmi_version']} co-simulation, {doc['ship']}")
        for k in ("inputs", "outputs", "parameters"):
            print(f"{k}: {', '.join(doc[k])}")
    return 0
