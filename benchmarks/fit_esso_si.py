"""Fit the committed identified set ``plants/data/esso-osaka-3m-si.toml`` (offline).

Training/validation split of the shared FRT-DS-ESSO records (by record, chosen
by date before any fit: of each manoeuvre type, the last records of the
campaign are held out for validation):

- validation: random_03-Aug-2020_11_04_37, random_31-Jul-2020_14_52_18,
  turn_14-Oct-2020_15_21_57, turn_14-Sep-2020_15_47_33,
  zigzag_31-Jul-2020_13_57_45, zigzag_31-Jul-2020_14_03_39,
  berthing_12-Nov-2020_13_09_11, berthing_12-Nov-2020_13_37_05;
- training: every other record, except turn_cut_14-Sep-2020_15_58_08 (a cut
  of turn_14-Sep-2020_15_58_08, which is in the training set already).

Run from the repository root (needs the records next to the checkout, or
``WORKBENCH_FRT_DATA``)::

    python benchmarks/fit_esso_si.py [--out plants/data/esso-osaka-3m-si.toml]

It writes the TOML, ``fit-esso-si.json`` and the checkpoint into the output
file's folder (or ``--work``); rerunning resumes from the checkpoint.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from plants.registry import load_ship
from workbench.data.fit import fit, free_parameters, read_records, write_ship_file
from workbench.data.records import shared_data_dir
from workbench.jsonio import to_jsonable

VALIDATION = [
    "random/random_03-Aug-2020_11_04_37.csv", "random/random_31-Jul-2020_14_52_18.csv",
    "turning/turn_14-Oct-2020_15_21_57.csv", "turning/turn_14-Sep-2020_15_47_33.csv",
    "zigzag/zigzag_31-Jul-2020_13_57_45.csv", "zigzag/zigzag_31-Jul-2020_14_03_39.csv",
    "berthing/berthing_12-Nov-2020_13_09_11.csv", "berthing/berthing_12-Nov-2020_13_37_05.csv",
]
EXCLUDED = ["turning/turn_cut_14-Sep-2020_15_58_08.csv"]
FREE = ["mx_nd", "my_nd", "IJz_nd", "X0F", "X0A", "Xvr", "Yv", "Yr", "Nv", "Nr", "C_D",
        "C_rY", "C_rN", "t_P", "w_P0", "tau_P", "C_P", "t_R", "a_H", "xH_nd", "lR_nd", "k_x",
        "k_xPR", "epsilon", "gamma_N", "gamma_P", "C3", "C6", "C7"]


def split(root: Path) -> tuple[list[Path], list[Path]]:
    """Training and validation files of the documented split."""
    val = [root / v for v in VALIDATION]
    skip = {root / e for e in EXCLUDED} | set(val)
    train = sorted(p for p in root.glob("*/*.csv") if p not in skip)
    return train, val


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="plants/data/esso-osaka-3m-si.toml")
    ap.add_argument("--work", default=None, help="folder for checkpoint and JSON report")
    ap.add_argument("--generations", type=int, default=40)
    ap.add_argument("--iterations", type=int, default=8)
    ap.add_argument("--windows-per-record", type=int, default=8)
    args = ap.parse_args(argv)
    root = shared_data_dir()
    if root is None:
        print("records not found: set WORKBENCH_FRT_DATA", file=sys.stderr)
        return 2
    train_files, val_files = split(root)
    base = load_ship("esso-osaka-3m")
    free = free_parameters(base, FREE)
    work = Path(args.work) if args.work else Path(args.out).parent
    res = fit(base, free, read_records(train_files), read_records(val_files), method="both",
              duration=60.0, max_windows_per_record=args.windows_per_record,
              weights={"x": 1.0, "y": 1.0, "psi": 1.0, "u": 0.5, "v": 0.5, "r": 0.5},
              prior=1e-3, popsize=16, generations=args.generations,
              iterations=args.iterations, seed=1,
              checkpoint=work / "fit-esso-si.ckpt", progress=True)
    va = res.summary("validation")
    ratio = va["final_position_error_sum_m_after"] / va["final_position_error_sum_m_before"]
    notes = (f"Split by record (benchmarks/fit_esso_si.py): validation = "
             f"{', '.join(Path(v).stem for v in VALIDATION)}; training = all other shared "
             f"records except {', '.join(Path(e).stem for e in EXCLUDED)} (a cut of a "
             f"training record). On the {va['windows']} validation windows of 60 s the summed "
             f"final position error is {va['final_position_error_sum_m_after']:.4g} m against "
             f"{va['final_position_error_sum_m_before']:.4g} m of esso-osaka-3m "
             f"(ratio {ratio:.3f}).")
    write_ship_file(args.out, base.params, res, name="esso-osaka-3m-si", notes=notes)
    (work / "fit-esso-si.json").write_text(json.dumps(to_jsonable(res.to_json()), indent=1))
    print(json.dumps(to_jsonable({"validation": va, "train": res.summary("train"),
                                  "ratio": ratio, "cost_before": res.cost_before,
                                  "cost_after": res.cost_after,
                                  "poorly_determined": res.poorly_determined()}), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
