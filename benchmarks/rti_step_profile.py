"""Where a step of the slack-blocked real-time scheme goes, and what asks for a second QP.

On seeds of the selection set (default 11-13; never 1-10, which score the chosen
design), ``esso-berthing-nmpc`` with the slack-blocked scheme (``solver = "rti"``,
``rti_steps = 3``, ``compiled``, ``condensing = "full"``, ``move_blocking = [1, 2, 4,
8]``, ``slack_blocking = "all"``) and the real-time scheme (the same with
``rti_approach_tolerance = 1`` and ``rti_fused_check``), one closed loop each per seed
in one process:

- per SQP step, the CPU time of the solving thread (``time.thread_time``) in the
  compiled QP function, the QP solver, the constraint check (the numpy path: the
  compiled constraint function; the fused check: its one function) and the rest (the
  Hessian's BLAS product, copies, the step's recovery, Python), median over the steps;
- for the slack-blocked scheme, after the first QP of each warm sample: which rows of
  the nonlinear constraints exceed ``rti_tolerance`` (shooting gaps or keep-out), in the
  approach (target farther than ``reach``) or in the final phase.

Writes ``docs/rti_step_profile.json`` and ``.md``; not in CI.

Usage::

    .venv/bin/python benchmarks/rti_step_profile.py [--seeds 11-13] [--out docs]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.berthing_study import refuse_scoring_seeds  # noqa: E402
from benchmarks.claims import parse_seeds  # noqa: E402
from benchmarks.rti_realtime_selection import BASE, SCENARIO  # noqa: E402

SCHEMES: dict[str, dict[str, Any]] = {
    "slack-blocked": {},
    "realtime": {"controller.rti_approach_tolerance": 1.0, "controller.rti_fused_check": True},
}
PARTS = ("qp_function", "qp_solver", "check", "rest")


def _timed(fn: Any, acc: dict[str, float], key: str) -> Any:
    """``fn`` adding its CPU time to ``acc[key]``."""
    def call(*a: Any, **k: Any) -> Any:
        t = time.thread_time()
        out = fn(*a, **k)
        acc[key] += time.thread_time() - t
        return out
    return call


def profile(seed: int, overrides: dict[str, Any]) -> dict[str, Any]:
    """One closed loop with the step's parts timed and the first steps' violations."""
    import controllers.nmpc.condensing as cond
    from workbench.sim.engine import run
    from workbench.sim.scenario import load_scenario

    times: dict[str, list[float]] = defaultdict(list)
    acc: dict[str, float] = defaultdict(float)
    first: list[tuple[bool, float, float]] = []  # (approach, gap, keep-out) violation
    init = cond.CondensedRTISolver.__init__

    def patched(self: Any, ocp: Any, cfg: Any) -> None:
        init(self, ocp, cfg)
        cq = self.cqp
        cq._feval = _timed(cq._feval, acc, "qp_function")
        cq._qeval = _timed(cq._qeval, acc, "qp_solver")
        if hasattr(cq, "_ceval"):
            cq._ceval = _timed(cq._ceval, acc, "check")
        self._g = _timed(self._g, acc, "check")
        step = self._step
        eq = ocp.lbg == ocp.ubg

        def timed_step(z0: Any, p: Any) -> Any:
            acc.clear()
            t = time.thread_time()
            out = step(z0, p)
            total = time.thread_time() - t
            was_first, self._first = self._first, False
            if acc["qp_function"] == 0.0 or acc["qp_solver"] == 0.0:
                return out  # no dense QP (a sparse fallback): not a timed step
            times["step"].append(total)
            for k in ("qp_function", "qp_solver", "check"):
                times[k].append(acc[k])
            if was_first:
                g = np.asarray(ocp.g_function(out.z, p), dtype=float).ravel()
                v = np.maximum(ocp.lbg - g, g - ocp.ubg)
                first.append((bool(self.approach), float(np.max(v[eq], initial=0.0)),
                              float(np.max(v[ocp.safety_rows], initial=0.0))))
            return out

        self._step = timed_step
        solve = self.solve

        def marked_solve(z0: Any, p: Any, cold: bool) -> Any:
            self._first = not cold
            return solve(z0, p, cold)

        self.solve = marked_solve

    cond.CondensedRTISolver.__init__ = patched
    try:
        run(load_scenario(SCENARIO).with_overrides({**BASE, **overrides}), seed=seed)
    finally:
        cond.CondensedRTISolver.__init__ = init
    n = len(times["step"])
    qf, qs, ck, st = (np.array(times[k]) for k in ("qp_function", "qp_solver", "check",
                                                   "step"))
    parts = {"qp_function": qf, "qp_solver": qs, "check": ck, "rest": st - qf - qs - ck}
    out: dict[str, Any] = {"seed": seed, "steps": int(n),
                           "step_ms_median": 1e3 * float(np.median(st)),
                           **{f"{k}_ms_median": 1e3 * float(np.median(v))
                              for k, v in parts.items()}}
    tol = 0.002
    f = np.array(first) if first else np.zeros((0, 3))
    for phase, mask in (("approach", f[:, 0] == 1), ("final", f[:, 0] == 0)):
        out[f"{phase}_samples"] = int(mask.sum())
        out[f"{phase}_gap_over_tol"] = int(np.sum(mask & (f[:, 1] > tol)))
        out[f"{phase}_keep_out_over_tol"] = int(np.sum(mask & (f[:, 2] > tol)))
    return out


def main(argv: list[str] | None = None) -> int:
    """Profile the schemes on the seeds; write the JSON and Markdown."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="11-13")
    ap.add_argument("--out", default=str(ROOT / "docs"))
    args = ap.parse_args(argv)
    seeds = parse_seeds(args.seeds)
    refuse_scoring_seeds(ap, seeds, "profile")
    load0 = os.getloadavg()
    rows = [dict(profile(s, over), scheme=name) for s in seeds
            for name, over in SCHEMES.items()]
    load1 = os.getloadavg()
    out = Path(args.out)
    doc = {"scenario": SCENARIO, "base": BASE, "schemes": SCHEMES, "seeds": seeds,
           "rows": rows, "load_average_start": load0, "load_average_end": load1}
    (out / "rti_step_profile.json").write_text(json.dumps(doc, indent=2) + "\n")
    md = [f"# Where a real-time SQP step goes (seeds {args.seeds})", "",
          f"`python benchmarks/rti_step_profile.py --seeds {args.seeds}`: CPU time of the "
          "solving thread per SQP step (one QP), median over the steps of a closed loop; "
          "the constraint check is the compiled constraint function called from numpy "
          "(slack-blocked) or the fused check function (realtime); the rest is the "
          "Hessian's BLAS product, copies, the step's recovery and Python. Load average "
          f"(1, 5, 15 min) {', '.join(f'{v:.1f}' for v in load0)} at the start, "
          f"{', '.join(f'{v:.1f}' for v in load1)} at the end.", "",
          "| seed | scheme | steps | step (ms) | QP function (ms) | QP solver (ms) | check "
          "(ms) | rest (ms) |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['seed']} | {r['scheme']} | {r['steps']} | {r['step_ms_median']:.3f} | "
                  + " | ".join(f"{r[f'{k}_ms_median']:.3f}" for k in PARTS) + " |")
    md += ["", "After the first QP of a warm sample (slack-blocked scheme): samples whose "
           "shooting gaps or keep-out rows exceed `rti_tolerance` = 0.002, by phase.", "",
           "| seed | approach samples | gaps > tol | keep-out > tol | final-phase samples | "
           "gaps > tol | keep-out > tol |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["scheme"] == "slack-blocked":
            md.append(f"| {r['seed']} | {r['approach_samples']} | {r['approach_gap_over_tol']} "
                      f"| {r['approach_keep_out_over_tol']} | {r['final_samples']} | "
                      f"{r['final_gap_over_tol']} | {r['final_keep_out_over_tol']} |")
    (out / "rti_step_profile.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    sys.exit(main())
