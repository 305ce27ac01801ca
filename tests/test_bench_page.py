"""The figures of docs/benchmarks.md come from one script (benchmarks/bench_page.py).

Checked on the committed ``docs/bench.json`` without measuring anything: the page's
``<!-- bench:NAME -->`` blocks are exactly what the script renders from that JSON and
the committed study JSONs (never edited by hand), the JSON names the machine, the
library versions, the load and the commit of every run, every ``workbench bench`` case
was measured, and the page carries no timing outside a generated block. The verdicts
are computed from the figures: a hand-made case on each side of a goal's bound checks
the rule against the goal as stated.
"""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import pytest
from benchmark_scripts import load

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def page():
    return load("bench_page")


@pytest.fixture(scope="module")
def doc():
    return json.loads((ROOT / "docs" / "bench.json").read_text())


def test_page_blocks_are_rendered_from_the_json(page, doc) -> None:
    text = (ROOT / "docs" / "benchmarks.md").read_text()
    assert page.render_page(text, doc, page.read_studies()) == text
    for name in page.blocks(doc, page.read_studies()):
        assert text.count(f"<!-- bench:{name} -->") == 1, name
        assert text.count(f"<!-- /bench:{name} -->") == 1, name


def test_the_json_names_machine_versions_load_and_commit(doc) -> None:
    assert doc["runs"], "no run recorded"
    for run in doc["runs"]:
        assert run["cpu"] and run["python"] and run["cores"] >= 1
        for lib in ("numpy", "scipy", "casadi", "control"):
            assert run["versions"].get(lib), lib
        assert len(run["load_before"]) == 3 and len(run["load_after"]) == 3
        assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", run["utc_start"])
        assert re.fullmatch(r"[0-9a-f]{40}", run["git"]["commit"])
    for case in doc["cases"]:
        assert 0 <= case["run"] < len(doc["runs"]), case["name"]
        assert case["name"] in doc["runs"][case["run"]]["cases"], case["name"]


def test_every_bench_case_was_measured(doc) -> None:
    from workbench.bench.cases import CASES

    measured = {c["name"] for c in doc["cases"] if "error" not in c}
    assert set(CASES) <= measured, sorted(set(CASES) - measured)


def test_no_timing_outside_the_generated_blocks(page) -> None:
    """Prose may state goals ("at most 2 ms"), never a measured time, ratio or load."""
    text = (ROOT / "docs" / "benchmarks.md").read_text()
    prose = re.sub(r"<!-- bench:([a-z-]+) -->.*?<!-- /bench:\1 -->", "", text, flags=re.S)
    bad = [m.group(0) for m in re.finditer(
        r"(?<!at most )\b\d+(\.\d+)?\s?(ms|us|ns)\b|\b\d+(\.\d+)?x\b|load average \d"
        r"|Measured 20\d\d", prose)]
    assert not bad, bad


def _goal(page, doc, case: str, text: str) -> dict:
    rows = [r for r in page.goal_rows(doc) if r["case"] == case and text in r["goal"]]
    assert len(rows) == 1, (case, text)
    return rows[0]


def test_verdicts_follow_the_figures(page, doc) -> None:
    """The goals as stated, each flipped at its bound: tick <= 6x the RK4 step; rti-guarded
    median <= 2 ms with the berthing targets (status ok, 0.06 m, 2 deg, no contact, no safe
    stop); IPOPT's p95 <= 20 ms; an environment step <= 1.5x the scenario's own loop
    sample; a CMA-ES generation <= 50 ms; turning >= 10x shipmmg with both sides within
    0.1 % of their converged references."""
    d = copy.deepcopy(doc)
    cs = page.cases_by_name(d)
    loop = cs["closed-loop-kvlcc2-10hz"]
    loop["tick_over_rk4_step"], loop["status"] = 5.99, "ok"
    assert _goal(page, d, "closed-loop-kvlcc2-10hz", "6x")["met"] is True
    loop["tick_over_rk4_step"] = 6.01
    assert _goal(page, d, "closed-loop-kvlcc2-10hz", "6x")["met"] is False
    v = cs["nmpc-berthing"]["rti-guarded"]
    v["solve_time_ms"]["median"], v["final_position_error_m"] = 1.9, 0.05
    v["final_heading_error_deg"], v["contact"] = 1.0, False
    v["status"], v["fallback_stop"] = "ok", 0
    assert _goal(page, d, "nmpc-berthing", "rti-guarded")["met"] is True
    v["fallback_stop"] = 1                       # fast and on the berth, but a safe stop
    assert _goal(page, d, "nmpc-berthing", "rti-guarded")["met"] is False
    v["fallback_stop"], v["status"] = 0, "diverged"
    assert _goal(page, d, "nmpc-berthing", "rti-guarded")["met"] is False
    v["status"], v["final_position_error_m"] = "ok", 0.061  # fast, but off the berth
    assert _goal(page, d, "nmpc-berthing", "rti-guarded")["met"] is False
    v["final_position_error_m"], v["solve_time_ms"]["median"] = 0.05, 2.1
    assert _goal(page, d, "nmpc-berthing", "rti-guarded")["met"] is False
    ip = cs["nmpc-berthing"]["ipopt-compiled-grid7"]   # IPOPT: the p95 is the goal's figure
    ip.update(final_position_error_m=0.05, final_heading_error_deg=1.0, contact=False,
              status="ok", fallback_stop=0)
    ip["solve_time_ms"]["median"], ip["solve_time_ms"]["p95"] = 10.0, 19.9
    assert _goal(page, d, "nmpc-berthing", "grid7")["met"] is True
    ip["solve_time_ms"]["median"], ip["solve_time_ms"]["p95"] = 5.0, 20.1
    assert _goal(page, d, "nmpc-berthing", "grid7")["met"] is False
    gym = cs["gym-step-kvlcc2-10hz"]   # against the scenario's own loop, not the Python path
    gym["env_over_loop"], gym["env_over_python_loop"] = 1.6, 1.1
    assert _goal(page, d, "gym-step-kvlcc2-10hz", "1.5x")["met"] is False
    gym["env_over_loop"], gym["env_over_python_loop"] = 1.4, 1.6
    assert _goal(page, d, "gym-step-kvlcc2-10hz", "1.5x")["met"] is True
    cma = cs["cmaes-generation-lowspeed"]
    cma["project_s"], cma["target_s"] = 0.049, 0.05
    assert _goal(page, d, "cmaes-generation-lowspeed", "50 ms")["met"] is True
    cma["project_s"] = 0.051
    assert _goal(page, d, "cmaes-generation-lowspeed", "50 ms")["met"] is False
    t = cs["turning-kvlcc2-default-1500s"]
    t["ratio"], t["target_ratio"] = 10.5, 10.0
    t["project_error_vs_h_over_16"] = {"advance_L": 9e-4, "tactical_diameter_L": 1e-5}
    t["peer_error_vs_rtol_1e-9"] = {"advance_L": 1e-5, "tactical_diameter_L": 1e-5}
    assert _goal(page, d, "turning-kvlcc2-default-1500s", "default path")["met"] is True
    t["project_error_vs_h_over_16"]["advance_L"] = 1.1e-3  # fast, but not converged
    assert _goal(page, d, "turning-kvlcc2-default-1500s", "default path")["met"] is False


def test_committed_verdicts_agree_with_the_cases_own_targets(page, doc) -> None:
    """Where a case judges its own target (``target_met``), the page's verdict on the
    solve time agrees with it; a verdict met also needs the berthing targets."""
    nmpc = page.cases_by_name(doc)["nmpc-berthing"]
    for variant, text in (("rti-guarded", "rti-guarded"), ("ipopt", "(`ipopt`)"),
                          ("ipopt-compiled-grid7", "grid7")):
        row = _goal(page, doc, "nmpc-berthing", text)
        if nmpc[variant]["target_met"] is False:
            assert row["met"] is False, variant
        if row["met"]:
            assert nmpc[variant]["target_met"] and not nmpc[variant]["contact"], variant


def test_readme_summary_is_rendered_from_the_json(page, doc) -> None:
    """The README's speed summary is the render of the committed JSON (never typed), names
    every goal the page counts as NOT met, and the page's study JSONs all exist (a missing
    one would drop its rows silently)."""
    readme = (ROOT / "README.md").read_text()
    a, b = "<!-- bench:summary -->", "<!-- /bench:summary -->"
    assert readme.count(a) == 1 and readme.count(b) == 1
    body = readme[readme.index(a) + len(a):readme.index(b)]
    assert body.strip() == page.readme_block(doc, page.read_studies()).strip()
    for r in page.goal_rows(doc):
        assert (f"(`{r['case']}`): {r['figure']}" in body) is (not r["met"]), r["goal"]
    for name, _ in page.BERTHING_STUDIES:
        assert (ROOT / "docs" / name).is_file(), name
