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

from benchmarks.claims import chosen_inside, seed_list  # noqa: E402 - as the claims read them

JSON_PATH = ROOT / "docs" / "bench.json"
MD_PATH = ROOT / "docs" / "benchmarks.md"


# ---------------------------------------------------------------- measure
def _load() -> list[float] | None:
    """Load averages (1, 5, 15 min) of the machine, or None where the OS has none."""
    from workbench.bench.timing import load_average

    return load_average() or None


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


# ---------------------------------------------------------------- render
#: the page's generated blocks, between ``<!-- bench:NAME -->`` and ``<!-- /bench:NAME -->``
MARK = "<!-- bench:{} -->", "<!-- /bench:{} -->"
#: the berthing targets every NMPC verdict reads (benchmarks/berthing_study.py)
BERTH_POSITION_M = 0.06
BERTH_HEADING_DEG = 2.0


def _t(seconds: float | None) -> str:
    """A time with its unit, three significant figures."""
    if seconds is None:
        return "-"
    for scale, unit in ((1.0, "s"), (1e-3, "ms"), (1e-6, "us"), (1e-9, "ns")):
        if abs(seconds) >= scale:
            return f"{seconds / scale:.3g} {unit}"
    return f"{seconds:.3g} s"


def _g(v: float | None, nd: int = 3) -> str:
    return "-" if v is None else f"{v:.{nd}g}"


def _load_str(load: Sequence[float] | None) -> str:
    return "-" if not load else ", ".join(f"{v:.2f}" for v in load)


def _verdict(met: bool | None) -> str:
    return "-" if met is None else ("met" if met else "**NOT met**")


def cases_by_name(doc: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """The JSON's cases by name (cases that failed keep their ``error``)."""
    return {c["name"]: c for c in doc.get("cases", [])}


def _berthed(v: Mapping[str, Any]) -> bool:
    """Berthing targets of an NMPC variant's run: status ok, position, heading, no contact,
    no safe stop (``berthing_study.targets_met``; a record without the status and the safe
    stops counts as not met)."""
    if "status" not in v or "fallback_stop" not in v:
        return False
    return bool(v["status"] == "ok" and v["final_position_error_m"] <= BERTH_POSITION_M
                and v["final_heading_error_deg"] <= BERTH_HEADING_DEG and not v["contact"]
                and not v["fallback_stop"])


def _nmpc_goal(c: Mapping[str, Any], variant: str, stat: str, limit_ms: float
               ) -> tuple[str, bool]:
    v = c[variant]
    st, cpu = v["solve_time_ms"], v["solve_cpu_ms"]
    ok = _berthed(v)
    fig = (f"`{variant}`: solve wall {stat} {st[stat]:.3g} ms (CPU of the solving thread "
           f"{cpu[stat]:.3g} ms); final position {v['final_position_error_m']:.4f} m, heading "
           f"{v['final_heading_error_deg']:.2f} deg, contact {'yes' if v['contact'] else 'no'}"
           f": targets {'met' if ok else 'missed'}")
    return fig, bool(st[stat] <= limit_ms and ok)


def _accuracy(c: Mapping[str, Any]) -> tuple[float, float]:
    return (max(c["project_error_vs_h_over_16"].values()),
            max(c["peer_error_vs_rtol_1e-9"].values()))


def _g_turning(c: Mapping[str, Any], key: str, label: str) -> tuple[str, bool]:
    pe, qe = _accuracy(c)
    t = c["project_s"] if key == "ratio" else c["first_call_s"]
    fig = (f"{label} {_t(t)} against shipmmg {_t(c['peer_s'])}: {c[key]:.3g}x; largest error "
           f"of advance / tactical diameter {pe:.2g} (workbench, against a sixteenth of its "
           f"step), {qe:.2g} (shipmmg, against rtol 1e-9)")
    return fig, bool(c[key] >= c["target_ratio"] and pe <= 1e-3 and qe <= 1e-3)


def _g_tick(c: Mapping[str, Any], limit: float) -> tuple[str, bool]:
    fig = (f"{c['us_per_tick']:.3g} us per tick, RK4 step {_t(c['rk4_step_s'])}: "
           f"{c['tick_over_rk4_step']:.3g}x (status {c['status']})")
    return fig, bool(c["tick_over_rk4_step"] <= limit and c["status"] == "ok")


def _g_kernel(c: Mapping[str, Any]) -> tuple[str, bool]:
    fig = (f"{_t(c['project_s'])} against shipmmg {_t(c['peer_s'])}: {c['ratio']:.3g}x; "
           f"converged to 0.1 %: {'yes' if c['converged_0_1_percent'] else 'no'}")
    return fig, bool(c["ratio"] >= 10.0 and c["converged_0_1_percent"])


def _g_cmaes(c: Mapping[str, Any]) -> tuple[str, bool]:
    fig = (f"{_t(c['project_s'])} ({c['trajectories']} x {c['steps']} steps, "
           f"{c['threads']} threads); the Stepper loop {_t(c['reference_s'])}")
    return fig, bool(c["project_s"] <= c["target_s"])


def _g_sbmpc(c: Mapping[str, Any]) -> tuple[str, bool]:
    fig = (f"{_t(c['project_s'])} per decision ({c['behaviours']} behaviours, "
           f"{c['targets_engaged']} targets), {c['decision_per_rk4_step']:.3g} RK4 steps of "
           f"{_t(c['rk4_step_s'])}")
    return fig, bool(c["project_s"] <= c["target_s"])


def _g_gym(c: Mapping[str, Any]) -> tuple[str, bool]:
    fig = (f"env step {_t(c['project_s'])} against the scenario's own loop (compiled tick) "
           f"{_t(c['loop_sample_s'])}: {c['env_over_loop']:.3g}x wall "
           f"({c['cpu_env_over_loop']:.3g}x CPU); against the same loop on the tick's Python "
           f"path, the one the environment drives, {_t(c['python_loop_sample_s'])}: "
           f"{c['env_over_python_loop']:.3g}x")
    return fig, bool(c["env_over_loop"] <= 1.5)


def _g_ekf(c: Mapping[str, Any]) -> tuple[str, bool]:
    fig = (f"replay {_t(c['project_s'])} against the public loop {_t(c['peer_s'])}: "
           f"{c['ratio']:.3g}x wall ({c['cpu_ratio']:.3g}x CPU); estimates identical: "
           f"{'yes' if c['identical'] else 'no'}")
    return fig, bool(c["ratio"] >= 2.0 and c["identical"])


#: the speed goals: (case, goal as stated, function of the case's output -> (figure, met));
#: the first seven are the project's speed goals, the rest the goals the other cases state
GOALS: tuple[tuple[str, str, Callable[[Mapping[str, Any]], tuple[str, bool]]], ...] = (
    ("turning-kvlcc2-default-1500s", "at least 10x shipmmg at rtol 1e-6, advance and tactical "
     "diameter within 0.1 % of each side's converged reference (default path, step cached)",
     lambda c: _g_turning(c, "ratio", "default path")),
    ("turning-kvlcc2-default-1500s", "the same for the first call (the step's estimate "
     "included)", lambda c: _g_turning(c, "ratio_first_call", "first call")),
    ("closed-loop-kvlcc2-10hz", "tick at most 6x the plant's RK4 step "
     "(`tick_over_rk4_step`)", lambda c: _g_tick(c, 6.0)),
    ("closed-loop-kvlcc2-los-gnss-ekf", "tick at most 20x the plant's RK4 step "
     "(`tick_over_rk4_step`)", lambda c: _g_tick(c, 20.0)),
    ("nmpc-berthing", "real-time scheme (`rti-guarded`): median solve at most 2 ms, berthing "
     "targets met (0.06 m, 2 deg), no contact",
     lambda c: _nmpc_goal(c, "rti-guarded", "median", 2.0)),
    ("nmpc-berthing", "IPOPT compiled on the 7-interval grid (`ipopt-compiled-grid7`): p95 "
     "solve at most 20 ms, berthing targets met",
     lambda c: _nmpc_goal(c, "ipopt-compiled-grid7", "p95", 20.0)),
    ("nmpc-berthing", "IPOPT with the scenario's settings (`ipopt`): p95 solve at most 20 ms, "
     "berthing targets met", lambda c: _nmpc_goal(c, "ipopt", "p95", 20.0)),
    ("turning-kvlcc2-kernel-1500s", "at least 10x shipmmg, both converged to 0.1 %", _g_kernel),
    ("cmaes-generation-lowspeed", "one CMA-ES generation at most 50 ms", _g_cmaes),
    ("sbmpc-decision", "one SB-MPC decision (K-T prediction) at most 2 ms", _g_sbmpc),
    ("gym-step-kvlcc2-10hz", "an environment step at most 1.5x a controller sample of the "
     "scenario's own loop", _g_gym),
    ("gnss-ekf-replay", "the filter's replay at least 2x the public loop, estimates identical",
     _g_ekf),
)
#: how many of :data:`GOALS` are the project's speed goals (the rest: the cases' own)
SPEED_GOALS = 7


def _run_of(doc: Mapping[str, Any], c: Mapping[str, Any]) -> Mapping[str, Any]:
    return doc["runs"][c["run"]]


def goal_rows(doc: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Each goal with its figure and verdict, computed from the JSON (``met`` None: not run)."""
    cases = cases_by_name(doc)
    rows = []
    for name, goal, fn in GOALS:
        c = cases.get(name)
        if c is None or "error" in c:
            rows.append({"case": name, "goal": goal, "met": None,
                         "figure": "not measured" if c is None else f"error: {c['error']}"})
            continue
        fig, met = fn(c)
        rows.append({"case": name, "goal": goal, "figure": fig, "met": met,
                     "load": _run_of(doc, c)["load_before"]})
    return rows


def block_goals(doc: Mapping[str, Any]) -> str:
    rows = goal_rows(doc)
    out = ["| goal | case | measured | verdict |", "|---|---|---|---|"]
    for i, r in enumerate(rows):
        if i == SPEED_GOALS:
            out.append("| *the other cases' goals* | | | |")
        out.append(f"| {r['goal']} | `{r['case']}` | {r['figure']} | {_verdict(r['met'])} |")
    met = sum(1 for r in rows[:SPEED_GOALS] if r["met"])
    out += ["", f"{met} of the {SPEED_GOALS} speed goals met in this run. Every verdict is "
            "computed by `benchmarks/bench_page.py` from `docs/bench.json`; the machine and its "
            "load are in the next table. NMPC solve times are the wall times the case judges "
            "its own targets by (`solve_time_ms`), the CPU time of the solving thread beside."]
    return "\n".join(out)


def readme_block(doc: Mapping[str, Any], studies: Mapping[str, Any] | None = None) -> str:
    """The README's summary of the speed goals (``<!-- bench:summary -->``): how many are
    met in the committed runs, on which machine, and every goal that is NOT met with its
    figure (the ``workbench bench`` cases' and the campaign executors' efficiency)."""
    studies = read_studies() if studies is None else studies
    rows = goal_rows(doc)
    runs = doc["runs"]
    loads = [r["load_before"][0] for r in runs]
    days = sorted({r["utc_start"][:10] for r in runs})
    met = sum(1 for r in rows[:SPEED_GOALS] if r["met"])
    missed = [f"{r['goal']} (`{r['case']}`): {r['figure']}" for r in rows if not r["met"]]
    camp = studies.get("campaign_efficiency.json")
    if camp is not None:
        missed += [f"campaign efficiency at least 85 % (`{mode}`, {camp['runs']} runs, "
                   f"{camp['workers']} workers): {100 * v['efficiency']:.0f} %"
                   for mode, v in camp.items()
                   if isinstance(v, dict) and "efficiency" in v and v["efficiency"] < 0.85]
    out = [f"Speed goals, each case measured side by side in one process by "
           f"`benchmarks/bench_page.py` ({len(runs)} run(s) on {', '.join(days)}, "
           f"{runs[0]['cpu']}, {runs[0]['cores']} cores, 1-min load {_span(loads, '.2f')} at the "
           f"start): {met} of the {SPEED_GOALS} speed goals met, and "
           f"{sum(1 for r in rows[SPEED_GOALS:] if r['met'])} of the "
           f"{len(rows) - SPEED_GOALS} goals of the other cases."]
    if missed:
        out.append(" NOT met:")
        out += [f"\n- {m}" for m in missed]
    out.append("\n\nEvery goal and figure, with each run's machine and load: "
               "`docs/benchmarks.md`.")
    return "".join(out)



def block_machine(doc: Mapping[str, Any]) -> str:
    out = ["| run | cases | UTC | machine | load average (1, 5, 15 min) before / after | "
           "versions | commit |", "|---|---|---|---|---|---|---|"]
    for i, r in enumerate(doc["runs"]):
        vers = ", ".join(f"{k} {v}" for k, v in r["versions"].items() if v)
        git = r.get("git")
        commit = ("-" if not git else f"`{git['commit'][:10]}`"
                  + (" (with local changes)" if git["modified_files"] else ""))
        names = r["cases"]
        cases = "all" if len(names) == len(doc["cases"]) and i == 0 and len(doc["runs"]) == 1 \
            else ", ".join(f"`{n}`" for n in names)
        out.append(f"| {i} | {cases} | {r['utc_start']} to {r['utc_end']} | {r['cpu']}, "
                   f"{r['cores']} cores, {r['platform']} | {_load_str(r['load_before'])} / "
                   f"{_load_str(r['load_after'])} | Python {r['python']}; {vers} | {commit} |")
    return "\n".join(out)


def _headline(c: Mapping[str, Any]) -> str:
    """The ratio a case is read by, from its own keys."""
    for key, label in (("tick_over_rk4_step", "tick / RK4 step"), ("ratio", "peer / project"),
                       ("env_over_loop", "env step / loop sample"),
                       ("decision_per_rk4_step", "decision / RK4 step"),
                       ("ratio_reference_over_project", "reference / project")):
        if key in c:
            return f"{label} {c[key]:.3g}"
    if "rk4_step_s" in c:
        return f"RK4 step {_t(c['rk4_step_s'])}"
    return "-"


def block_cases(doc: Mapping[str, Any]) -> str:
    out = ["| case | `project_s` | read by | load (1 min) at the case | run |",
           "|---|---|---|---|---|"]
    for c in doc["cases"]:
        if "error" in c:
            out.append(f"| `{c['name']}` | error: {c['error']} | - | - | {c['run']} |")
            continue
        load = c.get("load_avg") or c.get("load_average_start")
        out.append(f"| `{c['name']}` | {_t(c['project_s'])} | {_headline(c)} | "
                   f"{_load_str(load[:1]) if load else '-'} | {c['run']} |")
    return "\n".join(out)


def block_rhs(doc: Mapping[str, Any]) -> str:
    out = ["| case | ship | one RHS evaluation (buffered) | one compiled RK4 step | "
           "CasADi's plain call |", "|---|---|---|---|---|"]
    for c in doc["cases"]:
        if c["name"].startswith("rhs-") and "error" not in c:
            out.append(f"| `{c['name']}` | {c['ship']} | {_t(c['project_s'])} | "
                       f"{_t(c['rk4_step_s'])} | {_t(c['casadi_plain_call_s'])} |")
    return "\n".join(out)


def block_turning(doc: Mapping[str, Any]) -> str:
    cs = cases_by_name(doc)
    out: list[str] = []
    c = cs.get("turning-kvlcc2-default-1500s")
    if c and "error" not in c:
        pe, qe = _accuracy(c)
        out += ["| `turning-kvlcc2-default-1500s` | |", "|---|---|",
                f"| default path (step cached) | {_t(c['project_s'])} |",
                f"| first call (the estimate included) | {_t(c['first_call_s'])} |",
                f"| shipmmg, RK45 rtol 1e-6 | {_t(c['peer_s'])} |",
                f"| ratio, default path / first call | {c['ratio']:.3g}x / "
                f"{c['ratio_first_call']:.3g}x |",
                f"| the former fixed 0.5 s step | {_t(c['fixed_0_5s_s'])} "
                f"({c['ratio_fixed_0_5s_over_project']:.3g}x the default path) |",
                f"| chosen step, RK4 steps, estimated error (tolerance) | {c['h_s']:g} s, "
                f"{c['steps']}, {c['step_error']:.2g} ({c['step_tolerance']:g}) |",
                f"| advance / tactical diameter (L), workbench | "
                f"{c['project_results']['advance_L']:.4f} / "
                f"{c['project_results']['tactical_diameter_L']:.4f} |",
                f"| the same, shipmmg | {c['peer_results']['advance_L']:.4f} / "
                f"{c['peer_results']['tactical_diameter_L']:.4f} |",
                f"| largest relative error against the converged reference, workbench / "
                f"shipmmg | {pe:.2g} / {qe:.2g} |",
                f"| load (1, 5, 15 min) | {_load_str(c['load_avg'])} |", ""]
    c = cs.get("turning-kvlcc2-1500s")
    if c and "error" not in c:
        out += [f"`turning-kvlcc2-1500s`: `turning_circle` {_t(c['project_s'])} (step "
                f"{c['project_settings']['h_s']:g} s) against shipmmg at its defaults "
                f"{_t(c['peer_s'])} ({c['ratio']:.3g}x) and at rtol 1e-6 "
                f"{_t(c['peer_tight_s'])} ({c['peer_tight_s'] / c['project_s']:.3g}x).", ""]
    c = cs.get("turning-nomoto2-1500s")
    if c and "error" not in c:
        out += [f"`turning-nomoto2-1500s`: {_t(c['project_s'])} ({c['steps']} steps of "
                f"{c['h_s']:g} s).", ""]
    return "\n".join(out).rstrip()


def block_kernel(doc: Mapping[str, Any]) -> str:
    cs = cases_by_name(doc)
    out = ["| case | project | comparison in the same process | ratio | load (1 min) |",
           "|---|---|---|---|---|"]
    c = cs.get("turning-kvlcc2-kernel-1500s")
    if c and "error" not in c:
        conv = max(c["project_convergence_h_vs_h2"].values())
        out.append(f"| `turning-kvlcc2-kernel-1500s` ({c['project_settings']['steps']} RK4 "
                   f"steps of {c['project_settings']['h_s']:g} s, one call; step against half "
                   f"of it: {conv:.2g}) | {_t(c['project_s'])} | shipmmg rtol 1e-6 "
                   f"{_t(c['peer_s'])}; {c['reference']} {_t(c['reference_s'])} | "
                   f"{c['ratio']:.3g}x, {c['ratio_reference_over_project']:.3g}x | "
                   f"{_load_str(c['load_avg'][:1])} |")
    c = cs.get("cmaes-generation-lowspeed")
    if c and "error" not in c:
        out.append(f"| `cmaes-generation-lowspeed` ({c['trajectories']} trajectories x "
                   f"{c['steps']} steps, {c['threads']} threads) | {_t(c['project_s'])} "
                   f"(target {_t(c['target_s'])}) | {c['reference']} {_t(c['reference_s'])} | "
                   f"{c['ratio_reference_over_project']:.3g}x | "
                   f"{_load_str(c['load_avg'][:1])} |")
    return "\n".join(out)


def block_closed_loop(doc: Mapping[str, Any]) -> str:
    out = ["| case | scenario | parts | us per tick | RK4 step | tick / RK4 step | "
           "real-time factor | status |", "|---|---|---|---|---|---|---|---|"]
    for c in doc["cases"]:
        if c["name"].startswith("closed-loop-") and "error" not in c:
            out.append(f"| `{c['name']}` | `{c['scenario']}` | "
                       f"{'objects' if c['objects'] else 'scenario'} | {c['us_per_tick']:.3g} | "
                       f"{_t(c['rk4_step_s'])} | {c['tick_over_rk4_step']:.3g} | "
                       f"{c['real_time_factor']:.4g} | {c['status']} |")
    return "\n".join(out)


def block_ekf(doc: Mapping[str, Any]) -> str:
    c = cases_by_name(doc).get("gnss-ekf-replay")
    if not c or "error" in c:
        return "Not measured."
    return (f"{c['samples']} samples: public loop {_t(c['peer_s'])}, replay "
            f"{_t(c['project_s'])}: {c['ratio']:.3g}x wall, {c['cpu_ratio']:.3g}x CPU; "
            f"estimates identical bit for bit: {'yes' if c['identical'] else 'no'} (load "
            f"{_load_str(c['load_avg'])}).")


def block_gym(doc: Mapping[str, Any]) -> str:
    c = cases_by_name(doc).get("gym-step-kvlcc2-10hz")
    if not c or "error" in c:
        return "Not measured."
    return (f"`{c['scenario']}`, {c['samples']} controller samples: the scenario's own loop "
            f"(compiled tick) per sample {_t(c['loop_sample_s'])}, the same loop on the tick's "
            f"Python path (parts as objects) {_t(c['python_loop_sample_s'])}, env step "
            f"{_t(c['project_s'])} ({c['env_over_python_loop']:.3g}x the Python path, "
            f"{c['cpu_env_over_python_loop']:.3g}x CPU; {c['env_over_loop']:.3g}x the compiled "
            f"loop, {c['cpu_env_over_loop']:.3g}x CPU), through `gymnasium.make` "
            f"{_t(c['make_step_s'])} ({c['make_over_loop']:.3g}x wall, "
            f"{c['cpu_make_over_loop']:.3g}x CPU); load {_load_str(c['load_avg'])}.")


def block_sbmpc(doc: Mapping[str, Any]) -> str:
    c = cases_by_name(doc).get("sbmpc-decision")
    if not c or "error" in c:
        return "Not measured."
    return (f"{c['behaviours']} behaviours, {c['targets_engaged']} engaged targets, "
            f"{c['horizon_s']:g} s horizon in {c['prediction_steps']} steps: one decision "
            f"{_t(c['project_s'])} (K-T prediction), {c['decision_per_rk4_step']:.3g} RK4 steps "
            f"of {_t(c['rk4_step_s'])}; with the full-plant prediction "
            f"{_t(c['plant_model_decision_s'])}.")


def block_nmpc(doc: Mapping[str, Any]) -> str:
    c = cases_by_name(doc).get("nmpc-berthing")
    if not c or "error" in c:
        return "Not measured."
    out = [f"`{c['scenario']}`, seed {c['seed']}, one closed-loop run per variant in turn in "
           "one process; statistics over every controller sample (the cold first solve "
           "included).", "",
           "| variant | wall median / p95 (ms) | CPU median / p95 (ms) | iterations or QPs "
           "median (mean) | final position (m) | heading (deg) | min clearance (m) | contact | "
           "process CPU per sample (ms) | load at its start | the case's target |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, v in c.items():
        if not (isinstance(v, dict) and "solve_time_ms" in v):
            continue
        st, cpu = v["solve_time_ms"], v["solve_cpu_ms"]
        out.append(f"| `{name}` | {st['median']:.3g} / {st['p95']:.3g} | {cpu['median']:.3g} / "
                   f"{cpu['p95']:.3g} | {v['median_iterations']:g} ({v['mean_iterations']:.3g}) "
                   f"| {v['final_position_error_m']:.4f} | {v['final_heading_error_deg']:.2f} | "
                   f"{v['min_quay_clearance_m']:.3f} | {'yes' if v['contact'] else 'no'} | "
                   f"{v['process_cpu_ms_per_sample']:.3g} | {_load_str(v['load_average'])} | "
                   f"{v['target']}: {_verdict(v['target_met'])} |")
    out += ["", "Ratios of the solving thread's CPU time, measured side by side (`ratios`):", "",
            "| pair | median | p95 |", "|---|---|---|"]
    for pair, r in c["ratios"].items():
        a, b = pair.split("/")
        out.append(f"| `{a}` / `{b}` | {r['median']:.3g} | {r['p95']:.3g} |")
    return "\n".join(out)


#: the per-seed berthing studies whose committed JSONs the page summarises: (file in docs/,
#: what the scheme is); each JSON and its page are written by the script named in it
BERTHING_STUDIES = (
    ("rti_berthing.json", "adaptive RTI, sparse HPIPM QPs (`rti_berthing.py`)"),
    ("rti_berthing_condensed.json", "condensed QPs, qpOASES (`--condensing full`)"),
    ("rti_berthing_blocked.json", "condensed, compiled, move-blocked (`--move-blocking 1,2,4,8`)"),
    ("rti_berthing_slack_blocked.json", "the same with slack blocking (`--slack-blocking all`)"),
    ("rti_berthing_realtime.json", "real-time scheme (`--approach-tolerance 1 --fused-check`)"),
    ("rti_berthing_guarded.json", "guarded real-time scheme (`--reject-early-stopped`)"),
    ("rti_berthing_guarded_201_210.json", "guarded real-time scheme, held-out seeds"),
    ("ipopt_berthing.json", "IPOPT compiled, per variant (`ipopt_berthing.py`)"),
)


def _span(values: Sequence[float], fmt: str) -> str:
    vals = [v for v in values if v is not None]
    if not vals:
        return "-"
    lo, hi = min(vals), max(vals)
    return format(lo, fmt) if lo == hi else f"{format(lo, fmt)}-{format(hi, fmt)}"


def _chosen_note(chosen: Any, seeds: Sequence[int]) -> str:
    """`` (settings chosen on S)`` when the study's JSON names scored seeds some setting was
    chosen on (``chosen_on``: a list, or lists by setting), else ``" (held out)"``."""
    if chosen is None:
        return ""
    inside = chosen_inside(chosen, seeds)
    return f" (settings chosen on {seed_list(inside)})" if inside else " (held out)"


def block_berthing_studies(studies: Mapping[str, Mapping[str, Any]]) -> str:
    """Per-seed berthing studies, summarised from their committed JSONs."""
    from benchmarks.berthing_study import targets_met

    out = ["| study (page) | scheme | seeds | targets met | final position (m) | solve CPU "
           "median, warm (ms) | solve CPU p95, warm (ms) | load (1 min) |",
           "|---|---|---|---|---|---|---|---|"]
    for fname, label in BERTHING_STUDIES:
        d = studies.get(fname)
        if d is None:
            continue
        page = fname.replace(".json", ".md")
        groups: dict[str, list[Mapping[str, Any]]] = {}
        for r in d["runs"]:
            groups.setdefault(r.get("variant", ""), []).append(r)
        for variant, runs in groups.items():
            met = sum(1 for r in runs if (r["targets_met"] if "targets_met" in r
                                          else targets_met(r["status"], r)))
            if "load_average_1min" in runs[0]:
                load = _span([r["load_average_1min"] for r in runs], ".1f")
            else:
                m = d.get("machine", {})
                load = _span([m["load_average_start"][0], m["load_average_end"][0]], ".1f")
            name = f"{label}, `{variant}`" if variant else label
            seeds = [r["seed"] for r in runs]
            out.append(f"| [{page}]({page}) | {name} | {seed_list(seeds)}"
                       f"{_chosen_note(d.get('chosen_on'), seeds)} | "
                       f"{met} of {len(runs)} | "
                       f"{_span([r['final_position_error_m'] for r in runs], '.4f')} | "
                       f"{_span([r.get('solve_cpu_ms_warm_median') for r in runs], '.3g')} | "
                       f"{_span([r.get('solve_cpu_ms_warm_p95') for r in runs], '.3g')} | "
                       f"{load} |")
    return "\n".join(out)


def block_campaign(camp: Mapping[str, Any] | None) -> str:
    """The campaign-efficiency study, from ``docs/campaign_efficiency.json``."""
    if camp is None:
        return ("Not recorded: run `benchmarks/campaign_efficiency.py --out "
                "docs/campaign_efficiency.json`, then `benchmarks/bench_page.py --render-only`.")
    m = camp.get("machine", {})
    out = [f"`{camp.get('command', 'benchmarks/campaign_efficiency.py')}`: {camp['runs']} runs of "
           f"`{camp['scenario']}` ({camp['duration_s']:g} s), {camp['workers']} workers, best of "
           f"{camp['repeat']} round(s); {m.get('cpu', '-')}, {camp['cpu_count']} cores, load "
           f"average {_load_str(camp['loadavg_before'])} before and "
           f"{_load_str(camp['loadavg_after'])} after ({camp.get('utc', '-')}).", "",
           "| executor | wall | per run | CPU per run in its worker | efficiency "
           "`T_serial / (workers T)`, goal at least 85 % | overhead per run | no-op worker, "
           "per run | metrics identical to serial |", "|---|---|---|---|---|---|---|---|",
           f"| serial | {_t(camp['serial_s'])} | {camp['serial_per_run_ms']:.3g} ms | "
           f"{camp['serial_cpu_per_run_ms']:.3g} ms | - | - | "
           f"{_g(camp.get('serial_framework_overhead_ms'))} ms | - |"]
    for mode, v in camp.items():
        if isinstance(v, dict) and "efficiency" in v:
            out.append(f"| `{mode}` | {_t(v['wall_s'])} | {v['wall_s'] / camp['runs'] * 1e3:.3g} "
                       f"ms | {v['cpu_per_run_ms']:.3g} ms | {100 * v['efficiency']:.0f} %: "
                       f"{_verdict(v['efficiency'] >= 0.85)} | "
                       f"{v['overhead_per_run_ms']:.3g} ms | "
                       f"{_g(v.get('framework_overhead_ms'))} ms | "
                       f"{'yes' if v['identical_metrics'] else '**no**'} |")
    return "\n".join(out)


def read_studies(docs: Path = ROOT / "docs") -> dict[str, Any]:
    """The committed study JSONs the page cites (absent ones left out)."""
    names = [f for f, _ in BERTHING_STUDIES] + ["campaign_efficiency.json"]
    return {n: json.loads((docs / n).read_text()) for n in names if (docs / n).is_file()}


def blocks(doc: Mapping[str, Any], studies: Mapping[str, Any]) -> dict[str, str]:
    """Every generated block of the page, by name."""
    return {"goals": block_goals(doc), "machine": block_machine(doc),
            "cases": block_cases(doc), "rhs": block_rhs(doc),
            "turning": block_turning(doc), "kernel": block_kernel(doc),
            "closed-loop": block_closed_loop(doc), "gnss-ekf-replay": block_ekf(doc),
            "gym": block_gym(doc), "sbmpc": block_sbmpc(doc), "nmpc": block_nmpc(doc),
            "berthing-studies": block_berthing_studies(studies),
            "campaign": block_campaign(studies.get("campaign_efficiency.json"))}


def replace_blocks(text: str, bodies: Mapping[str, str], where: str = "docs/benchmarks.md"
                   ) -> str:
    """``text`` with the body between each ``<!-- bench:NAME -->`` pair replaced.

    A mark pair missing from ``text`` is an error (the page and the script disagree).
    """
    for name, body in bodies.items():
        a, b = MARK[0].format(name), MARK[1].format(name)
        if a not in text or b not in text:
            raise ValueError(f"{where} has no {a} ... {b} block")
        i, j = text.index(a) + len(a), text.index(b)
        text = text[:i] + "\n" + body.strip() + "\n" + text[j:]
    return text


def render_page(text: str, doc: Mapping[str, Any],
                studies: Mapping[str, Any] | None = None) -> str:
    """The page ``text`` with every generated block rendered from ``doc`` and the studies."""
    return replace_blocks(text, blocks(doc, read_studies() if studies is None else studies))


# ---------------------------------------------------------------- main
def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--cases", nargs="*", default=None,
                    help="case names of workbench bench (default: all)")
    ap.add_argument("--render-only", action="store_true",
                    help="re-render the page from the committed JSON, measure nothing")
    ap.add_argument("--json", default=str(JSON_PATH))
    ap.add_argument("--md", default=str(MD_PATH))
    ap.add_argument("--readme", default=str(ROOT / "README.md"),
                    help="README whose bench:summary block is rewritten ('': none)")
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
    md.write_text(render_page(md.read_text(), doc))
    readme = Path(a.readme)
    if a.readme:
        readme.write_text(replace_blocks(readme.read_text(), {"summary": readme_block(doc)},
                                         readme.name))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
