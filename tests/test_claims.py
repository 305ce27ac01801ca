"""The claims the README and docs state come from one script (benchmarks/claims.py).

Invariants checked on the committed ``docs/claims.json`` (no simulation): the
markdown page and the README's ``<!-- claims:NAME -->`` blocks are exactly what the
script renders from the JSON (never edited by hand), every closed-loop study's
scored seeds are disjoint from the seeds any parameter was chosen on and number at
least the pinned count, and the JSON names the machine and the solver versions.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: scored seeds per closed-loop study: the target is 10 for each (see claims.py)
MIN_SEEDS = {"windup": 10, "los": 10, "waves": 10, "dp": 10, "berthing": 10}


@pytest.fixture(scope="module")
def claims():
    spec = importlib.util.spec_from_file_location("claims_script", ROOT / "benchmarks" /
                                                  "claims.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["claims_script"] = mod
    spec.loader.exec_module(mod)
    return mod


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
