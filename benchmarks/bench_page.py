"""The figures of docs/benchmarks.md from one script: docs/bench.json and the page's blocks.

Runs the ``workbench bench`` cases (all by default, or ``--cases``) in one process
through the same function as ``workbench --json bench`` (:func:`workbench.bench.cases.
run_cases`), and writes ``docs/bench.json``: every case's output as the CLI prints it,
the machine (CPU model, cores, load averages before and after, UTC start and end), the
versions of Python and of the libraries (:func:`workbench.sim.save.machine_info`) and
the git commit of the checkout. Then it renders the generated blocks of
``docs/benchmarks.md``, the text between ``<!-- bench:NAME -->`` and
``<!-- /bench:NAME -->``, from that JSON (and from the committed JSONs of the study
scripts for the blocks that cite them). Nothing on the page between those marks is
typed by hand; ``tests/test_bench_page.py`` checks, without measuring, that the
committed blocks are the render of the committed JSON.

Each goal's verdict is computed here from the figures of the JSON
(:data:`GOALS`), never typed. The speed goals are ratios measured side by side in one
process (the loop's tick over the plant's RK4 step, the workbench over its peer), or
solve times with their berthing targets; on a shared machine the absolute times move
with the load, which the JSON records for the run and per case where the case reads it.

With ``--cases``, the named cases are measured and replace their entries of the
existing JSON; the others keep theirs, each case naming the run (machine, load, time,
commit) that measured it.

Usage::

    .venv/bin/python benchmarks/bench_page.py [--cases NAME ...] [--json docs/bench.json]
        [--md docs/benchmarks.md]
    .venv/bin/python benchmarks/bench_page.py --render-only
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from collections.abc import Callable, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

JSON_PATH = ROOT / "docs" / "bench.json"
MD_PATH = ROOT / "docs" / "benchmarks.md"


# ---------------------------------------------------------------- measure
def _load() -> list[float] | None:
    """Load averages (1, 5, 15 min) of the machine, or None where the OS has none."""
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return None


def _utc() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def git_commit(root: Path = ROOT) -> dict[str, Any] | None:
    """The checkout's commit and whether its tracked files differ from it (None: no git)."""
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                             text=True, timeout=30, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=root, capture_output=True, text=True, timeout=30,
                               check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": sha, "modified_files": bool(dirty)}


def measure(cases: Sequence[str] | None,
            progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run ``cases`` (all when None) as ``workbench --json bench`` does; one run record.

    Returns
    -------
    dict
        ``run`` (machine with versions, ``cores``, ``load_before`` / ``load_after``
        (1, 5, 15 min), ``utc_start`` / ``utc_end``, ``git``, ``cases``) and ``cases``
        (the list the CLI prints under ``cases``).
    """
    from workbench.bench.cases import CASES, run_cases
    from workbench.jsonio import to_jsonable
    from workbench.sim.save import machine_info

    names = list(cases) if cases else list(CASES)
    unknown = [c for c in names if c not in CASES]
    if unknown:
        raise SystemExit(f"unknown benchmark case(s) {unknown}; known: {', '.join(CASES)}")
    run: dict[str, Any] = {**machine_info(), "cores": os.cpu_count(),
                           "git": git_commit(), "cases": names,
                           "command": "workbench --json bench " + " ".join(names),
                           "utc_start": _utc(), "load_before": _load()}
    out = to_jsonable(run_cases(names, progress))
    run.update({"utc_end": _utc(), "load_after": _load()})
    return {"run": run, "cases": out}


def merge(doc: Mapping[str, Any] | None, new: Mapping[str, Any]) -> dict[str, Any]:
    """The JSON document with the cases of ``new`` replacing their earlier entries.

    Every case carries ``run`` (index into ``runs``); runs no case names any more are
    dropped.
    """
    runs = list((doc or {}).get("runs", []))
    cases = {c["name"]: c for c in (doc or {}).get("cases", [])}
    runs.append(dict(new["run"]))
    for c in new["cases"]:
        cases[c["name"]] = {**c, "run": len(runs) - 1}
    used = sorted({c["run"] for c in cases.values()})
    renumber = {old: i for i, old in enumerate(used)}
    from workbench.bench.cases import CASES

    order = [n for n in CASES if n in cases] + [n for n in cases if n not in CASES]
    return {"runs": [runs[i] for i in used],
            "cases": [{**cases[n], "run": renumber[cases[n]["run"]]} for n in order]}


# ---------------------------------------------------------------- main
def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--cases", nargs="*", default=None,
                    help="case names of workbench bench (default: all)")
    ap.add_argument("--render-only", action="store_true",
                    help="re-render the page from the committed JSON, measure nothing")
    ap.add_argument("--json", default=str(JSON_PATH))
    ap.add_argument("--md", default=str(MD_PATH))
    a = ap.parse_args(argv)
    path = Path(a.json)
    doc = json.loads(path.read_text()) if path.is_file() else None
    if not a.render_only:
        new = measure(a.cases, lambda n: print(f"running {n} ...", file=sys.stderr, flush=True))
        doc = merge(doc, new)
        path.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n")
    if doc is None:
        raise SystemExit(f"{path}: no JSON to render (run without --render-only first)")
    md = Path(a.md)
    if md.is_file() and "render_page" in globals():
        md.write_text(globals()["render_page"](md.read_text(), doc))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
