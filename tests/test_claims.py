"""The claims the README and docs state come from one script (benchmarks/claims.py).

Invariants checked on the committed ``docs/claims.json`` (no simulation): the
markdown page and the README's ``<!-- claims:NAME -->`` blocks are exactly what the
script renders from the JSON (never edited by hand), every closed-loop study's
scored seeds are disjoint from the seeds any parameter was chosen on and number at
least the pinned count, and the JSON names the machine and the solver versions.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from benchmark_scripts import load

ROOT = Path(__file__).resolve().parents[1]

#: scored seeds per closed-loop study: the target is 10 for each (see claims.py)
MIN_SEEDS = {"windup": 10, "los": 10, "waves": 10, "dp": 10, "berthing": 10,
             "berthing_rti1": 10}


@pytest.fixture(scope="module")
def claims():
    return load("claims")


@pytest.fixture(scope="module")
def doc():
    return json.loads((ROOT / "docs" / "claims.json").read_text())


def test_stats_margin_is_the_worst_seed_against_the_target(claims) -> None:
    """Hand-computed: values 1, 2, 4 against an upper bound of 3 -> worst 4, margin -1,
    met on 2 of 3 seeds; against a lower bound of 0.5 -> worst 1, margin +0.5."""
    st = claims.stats([1.0, 2.0, 4.0], 3.0)
    assert (st["n"], st["median"], st["max"]) == (3, 2.0, 4.0)
    assert st["margin"] == -1.0 and st["met"] is False
    assert st["met_fraction"] == pytest.approx(2 / 3)
    lo = claims.stats([1.0, 2.0, 4.0], 0.5, sense="min")
    assert lo["margin"] == 0.5 and lo["met"] is True


def test_docs_page_and_readme_blocks_are_rendered_from_the_json(claims, doc) -> None:
    assert (ROOT / "docs" / "claims.md").read_text() == claims.render(doc)
    readme = (ROOT / "README.md").read_text()
    blocks = claims.readme_blocks(doc)
    assert blocks, "no claims block rendered"
    for name, body in blocks.items():
        a, b = f"<!-- claims:{name} -->", f"<!-- /claims:{name} -->"
        assert a in readme and b in readme, name
        inside = readme[readme.index(a) + len(a):readme.index(b)]
        assert inside.strip() == body.strip(), name
    # every claims mark of the README is rendered (a block whose study left the JSON would
    # otherwise keep its old text unchecked)
    marks = set(re.findall(r"<!-- claims:([\w-]+) -->", readme))
    assert marks == set(blocks) | set(claims.study_blocks(ROOT)), marks ^ (
        set(blocks) | set(claims.study_blocks(ROOT)))


def test_scored_seeds_chose_nothing_and_are_enough(doc) -> None:
    for name, least in MIN_SEEDS.items():
        st = doc["studies"][name]
        seeds = set(st["seeds"])
        assert len(seeds) >= least, (name, sorted(seeds))
        assert not seeds & set(st.get("chosen_on", [])), name
        assert not seeds & set(st.get("looked_at", {}).get("seeds", [])) or name == "los", name
        assert min(seeds) > 100, name  # no parameter was chosen on a seed above 100
        for sub in (v for v in st.values() if isinstance(v, dict) and "runs" in v):
            assert not seeds & set(sub.get("chosen_on", [])), name  # a variant's choices
            assert {r["seed"] for r in sub["runs"]} == seeds, name  # scored on the same seeds


def test_the_json_names_the_machine_and_the_solver_versions(doc) -> None:
    m = doc["machine"]
    assert m["cpu"] and m["python"]
    for lib in ("numpy", "scipy", "casadi", "ipopt"):
        assert m["versions"].get(lib), lib


def _block(readme: str, name: str) -> str:
    a, b = f"<!-- claims:{name} -->", f"<!-- /claims:{name} -->"
    assert a in readme and b in readme, name
    return readme[readme.index(a) + len(a):readme.index(b)]


def test_readme_blocks_of_the_other_studies_are_rendered_from_their_json(claims) -> None:
    """The README's blocks from the committed JSON of the berthing and identification
    study scripts (``claims.STUDY_JSONS``) are exactly the render (never edited by hand),
    and each JSON names its machine (CPU count; the CPU where the script records it; the
    CPU model and the versions for the guarded real-time and IPOPT studies, repeated with
    ``machine_info``)."""
    readme = (ROOT / "README.md").read_text()
    blocks = claims.study_blocks(ROOT)
    assert {"berthing-schemes", "berthing-summary", "si"} <= set(blocks)
    for name, body in blocks.items():
        assert _block(readme, name).strip() == body.strip(), name
    for key, path in claims.STUDY_JSONS.items():
        doc = json.loads((ROOT / path).read_text())
        m = doc["machine"] if "cpu_count" in doc.get("machine", {}) else doc
        assert m["cpu_count"] >= 1, key
        if key.startswith(("rti", "guarded")):
            assert m["cpu"] and m["jobs"] >= 1 and len(m["load_average_start"]) == 3, key
        info = {"guarded": m.get("info"), "guarded_held_out": m.get("info"),
                "ipopt": doc.get("machine")}.get(key)
        if key in ("guarded", "guarded_held_out", "ipopt"):
            assert info and info["cpu"] and info["versions"]["casadi"], key
            assert info["versions"]["ipopt"], key


def test_berthing_row_margins_are_the_worst_seed_against_the_targets(claims) -> None:
    """Hand-computed on two made-up runs against the targets 0.06 m and 2 deg: the worst
    position 0.05 m (seed 2) leaves +0.0100 m, the worst heading 1.5 deg (seed 1) +0.50
    deg, the least clearance 0.010 m (seed 2); the run with contact misses the targets."""
    runs = [{"seed": 1, "status": "ok", "final_position_error_m": 0.03,
             "final_heading_error_deg": 1.5, "min_quay_clearance_m": 0.02, "contact": False,
             "fallback_stop": 0},
            {"seed": 2, "status": "ok", "final_position_error_m": 0.05,
             "final_heading_error_deg": 0.5, "min_quay_clearance_m": 0.01, "contact": True,
             "fallback_stop": 1}]
    row = claims._berth_row("x", runs, "1-2", "w", "c", "m")
    assert "| 1 of 2; contact in 1, safe stops 1 |" in row
    assert "+0.0100 m (seed 2) / +0.50 deg (seed 1) / +0.010 m (seed 2)" in row


def test_los_tried_runs_are_on_the_seeds_each_fillet_was_judged_on(claims, doc) -> None:
    """The rejected LOS fillets (study ``los_tried``) are scored on the seeds listed in
    ``claims.LOS_TRIED`` with those overrides, every run ok, and none of them on the los
    study's scored seeds (they are records of choices, not held-out claims)."""
    st = doc["studies"]["los_tried"]
    assert set(st["rows"]) == set(claims.LOS_TRIED)
    scored = set(doc["studies"]["los"]["seeds"])
    for name, (over, seeds) in claims.LOS_TRIED.items():
        row = st["rows"][name]
        assert row["overrides"] == over and row["seeds"] == list(seeds), name
        assert [r["seed"] for r in row["runs"]] == list(seeds), name
        assert all(r["status"] == "ok" for r in row["runs"]), name
        assert not set(seeds) & scored, name
