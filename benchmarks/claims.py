"""The figures the README and docs state, from one script: docs/claims.json and claims.md.

Every closed-loop claim is a distribution over seeds that chose no parameter
(the seeds any parameter was chosen on are listed per study), with its margin to
the target. The JSON records the seeds, the versions of Python and of the
libraries, and the CPU; ``claims.md`` is rendered from the JSON only, so a
figure in the docs is never copied by hand.

Seeds. Every study scores seeds 101-110 (:data:`SCORED_SEEDS`, ten, the fewest the
project accepts for a closed-loop claim). They chose nothing: every built-in scenario
runs seed 1 by default, the suite's closed-loop tests use seeds 1-3 (and the LOS
test the held-out 101-102), the LOS fillet of ``kvlcc2-los-gnss-ekf`` (from the ship's
turning test, its ramp the build-up of the test's course curvature) has its one constant,
the fraction of the rudder limit, chosen on seeds 1-4 and 21-30 (the los study is scored
on seeds 501-510, never run before that design was frozen; seeds 101-110 were scored
before on the tuned fillet it replaced, whose lead, ramp and rate limit were tuned on
seeds 1-3 and 11-13, and the turning-test fillet with the yaw-rate ramp has its fraction
chosen on seeds 1-4), the DP,
wave-filter and heading gains come from published designs or from the Nomoto model
(no seed), and the DP heading blend's crossover from the sensor standards (seed 1 was
looked at once to see it run). No parameter anywhere was chosen on a seed of 100 or
more. Each study lists ``chosen_on`` and ``looked_at``.

Studies (``--studies``, default all):

- ``windup``: 40 deg heading steps (KVLCC2 +-40, cargo-nomoto2 +40, container +40)
  with the wind off and no compass bias: time to settle within 1 deg, target 3 T (T
  the Nomoto T of the design); seeds 101-110 of the sensor noise. The container's
  peak heel is scored against its scenario's roll limit (10 deg).
- ``los``: ``kvlcc2-los-gnss-ekf`` (the fillet from the plant's turning test with the
  ramp of the test's course curvature, its fraction chosen on seeds 1-4 and 21-30):
  path deviation RMS (target 0.1 L = 32 m), rudder saturated fraction (target 10 %),
  steady cross-track RMS (target 0.05 L = 16 m); and, built by overrides of the
  scenario's fillet keys, (``tuned``) the tuned fillet the scenario had before (lead,
  ramp and rate limit chosen on seeds 1-3 and 11-13), (``maneuver``) the turning-test
  fillet with the ramp of the test's yaw rate (``fillet_ramp = "yaw"``, its fraction
  chosen on seeds 1-4) and (``derived``) the fillet derived from the autopilot's model
  (``turn_design_rudder``, no seed; the linear model rather than the turning test's);
  ``--los-rows`` picks the rows.
- ``waves``: the heading PID in Hs = 3 m with the Kalman wave filter, the same
  estimator without wave states (the fair baseline), and the raw gyro, on seeds
  101-110; rudder-rate and low-frequency heading error over the whole run and over
  its steady part; the same sea off and omega0 moved to 0.6 / 1.2 rad/s on the
  first two seeds.
- ``dp``: ``supply-dp-gyro-dgnss`` for 3600 s (A.424 gyrocompass blended with an
  A.526 rate gyro, DGNSS) and the same without the blend on seeds 101-110; the
  sensitivity rows (DGNSS drift 0 / 1 m, standalone GNSS, no settle-point bias,
  rate-gyro bias) on the first ``--dp-few`` seeds; and ``supply-dp-dgnss2-hpr``
  (three weighted position references: two DGNSS and a hydroacoustic reference) on
  seeds 101-110 with its sensitivity rows (every reference with 1 m drift, a frozen
  or jumping reference, standalone-GNSS-grade references, compass bias) on the first
  ``--dp-prs-few``.
- ``turning``: 35 deg turning circles of ``kvlcc2`` and ``kvlcc2-r0-022``.
- ``berthing``: ``esso-berthing-nmpc`` (IPOPT) on seeds 101-110.
- ``los_tried``: the LOS fillets tried before the scenario's and rejected
  (:data:`LOS_TRIED`), each on the seeds it was judged on (a record of those choices,
  not held-out figures; ``--seeds`` does not apply).
- ``berthing_rti1``: ``esso-berthing-nmpc`` with the real-time iteration proper
  (``rti_steps = 1``) on seeds 101-110.
- ``requirements``: the README's table of every requirement item on every built-in ship
  (``workbench requirements --table``; no seed).

README blocks of other studies: :func:`study_blocks` renders the berthing schemes
(``benchmarks/rti_berthing.py``, ``benchmarks/ipopt_berthing.py``) and the identified
Esso Osaka set (``benchmarks/si_validation.py``) from their committed JSON
(:data:`STUDY_JSONS`); ``--render-only`` rewrites ``claims.md`` and every README block
from the committed JSON without running anything or writing a JSON.

Cost: each study prints its runs, wall and CPU seconds (printed only, not recorded in
the JSON); the one-hour DP runs dominate. Studies
run on ``--jobs`` processes; ``--runs-cache FILE`` keeps every finished run so an
interrupted invocation resumes, and ``--merge`` combines invocations run apart.

Usage::

    .venv/bin/python benchmarks/claims.py [--studies windup los ...] [--seeds 101-110]
        [--jobs 2] [--runs-cache runs.jsonl] [--json docs/claims.json] [--md docs/claims.md]
    .venv/bin/python benchmarks/claims.py --render-only
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import resource
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from workbench.sim import engine  # noqa: E402
from workbench.sim.results import machine_info  # noqa: E402
from workbench.sim.scenario import load_scenario  # noqa: E402

#: the scored seeds of every study (see the module docstring for why they chose nothing)
SCORED_SEEDS = "101-110"
STEP_AT = 50.0
KVLCC2_L = 320.0


def machine() -> dict[str, Any]:
    """Python, library versions and the CPU model of this machine (as in ``result.json``)."""
    return machine_info()


def stats(values: Sequence[float], target: float | None = None,
          sense: str = "max") -> dict[str, Any]:
    """Distribution of one figure over seeds, with the margin of its worst seed to the target.

    ``sense = "max"``: the target is an upper bound (margin = target - worst, > 0 met);
    ``"min"``: a lower bound.
    """
    a = np.asarray(values, dtype=float)
    out: dict[str, Any] = {"n": int(a.size), "mean": float(a.mean()), "std": float(a.std()),
                           "min": float(a.min()), "median": float(np.median(a)),
                           "p90": float(np.percentile(a, 90)), "max": float(a.max()),
                           "values": [float(v) for v in a]}
    if target is not None:
        worst = float(a.max() if sense == "max" else a.min())
        out.update({"target": target, "sense": sense,
                    "margin": (target - worst) if sense == "max" else (worst - target),
                    "met": bool(worst <= target if sense == "max" else worst >= target),
                    "met_fraction": float(np.mean(a <= target if sense == "max"
                                                  else a >= target))})
    return out


#: runs cache of this invocation (``--runs-cache``): one JSON line per finished run, keyed
#: by the study function and its arguments, so an interrupted study resumes where it stopped
RUNS_CACHE: Path | None = None
#: ``--cached-only``: summarise the cached runs, run nothing
CACHED_ONLY = False


def _key(fn: Callable[[Any], Any], item: Any) -> str:
    return f"{fn.__name__}:{json.dumps(item)}"


def _pool_map(fn: Callable[[Any], Any], items: Sequence[Any], jobs: int) -> list[Any]:
    """``[fn(i) for i in items]`` on ``jobs`` processes, through the runs cache when set.

    With ``CACHED_ONLY`` the items without a cached run are left out of the result.
    """
    done: dict[str, Any] = {}
    if RUNS_CACHE is not None and RUNS_CACHE.is_file():
        for line in RUNS_CACHE.read_text().splitlines():
            if line.strip():
                rec = json.loads(line)
                done[rec["key"]] = rec["run"]
    todo = [i for i in items if _key(fn, i) not in done]
    if todo and not CACHED_ONLY:
        def keep(item: Any, run: Any) -> None:
            done[_key(fn, item)] = run
            if RUNS_CACHE is not None:
                with RUNS_CACHE.open("a") as f:
                    f.write(json.dumps({"key": _key(fn, item), "run": run}) + "\n")

        if jobs <= 1:
            for i in todo:
                keep(i, fn(i))
        else:
            with ProcessPoolExecutor(jobs) as ex:
                futures = {ex.submit(fn, i): i for i in todo}
                for fut in as_completed(futures):
                    keep(futures[fut], fut.result())
    return [done[_key(fn, i)] for i in items if _key(fn, i) in done]


# ---------------------------------------------------------------- windup
def settle_time(t: np.ndarray, psi: np.ndarray, target: float, tol: float) -> float:
    """Time after the step of the last sample outside ``target +- tol``, s."""
    out = np.flatnonzero(np.abs(psi - target) > tol)
    return float(t[out[-1]] - STEP_AT) if out.size else 0.0


def _windup_one(args: tuple[str, float, int, float]) -> dict[str, Any]:
    name, step, seed, duration = args
    over: dict[str, Any] = {"reference.heading": [[0.0, 0.0], [STEP_AT, step]],
                            "scenario.duration": duration, "sensors.heading.bias": 0.0}
    if name.startswith("kvlcc2"):
        over["environment.wind.speed"] = 0.0
    cl = engine.build(load_scenario(name).with_overrides(over), seed=seed)
    T = float(cl.controller.gains.T)
    res = engine.execute(cl)
    psi = res.log.state("psi")
    ts = settle_time(res.log.time, psi, math.radians(step), math.radians(1.0))
    over_deg = math.degrees(float(np.max(np.sign(step) * (psi - math.radians(step)))))
    out = {"scenario": name, "step_deg": step, "seed": seed, "T_s": T, "settle_s": ts,
           "overshoot_deg": over_deg, "status": res.status,
           "settled_by_end": bool(ts < duration - STEP_AT - 1.0)}
    if "roll_max_deg" in res.metrics:   # a ship with roll: its heel and the run's limit
        out["heel_max_deg"] = float(res.metrics["roll_max_deg"])
        out["heel_limit_deg"] = float(res.metrics["roll_max_deg"]
                                      + res.metrics["roll_margin_deg"])
    return out


def study_windup(seeds: Sequence[int], jobs: int) -> dict[str, Any]:
    cases = [("kvlcc2-heading-autopilot", -40.0, 1500.0), ("kvlcc2-heading-autopilot", 40.0,
                                                             1500.0),
             ("cargo-nomoto2-heading", 40.0, 800.0), ("container-heading-roll", 40.0, 300.0)]
    items = [(n, s, seed, d) for n, s, d in cases for seed in seeds]
    rows = _pool_map(_windup_one, items, jobs)
    out: dict[str, Any] = {"seeds": list(seeds), "chosen_on": [],
                           "note": "integral band limit/Kp and tracking time sqrt(Ti Td) "
                                   "are derived from the design, no seed chose them; the "
                                   "container's wn is the ship's bang-bang 40 deg turn at its "
                                   "15 deg rudder limit (no seed), though seeds 101-110 were "
                                   "in view while the design route was explored",
                           "cases": {}}
    for n, s, _ in cases:
        sel = [r for r in rows if r["scenario"] == n and r["step_deg"] == s]
        T = sel[0]["T_s"]
        out["cases"][f"{n} {s:+.0f} deg"] = {
            "T_s": T, "settle_s": stats([r["settle_s"] for r in sel], 3.0 * T),
            "overshoot_deg": stats([r["overshoot_deg"] for r in sel])}
        if "heel_max_deg" in sel[0]:
            out["cases"][f"{n} {s:+.0f} deg"]["heel_max_deg"] = stats(
                [r["heel_max_deg"] for r in sel], sel[0]["heel_limit_deg"])
    return out


# ---------------------------------------------------------------- LOS
#: the scenario of the los study
LOS_SCENARIO = "kvlcc2-los-gnss-ekf"
#: the four keys of the tuned fillet the scenario had before the derived one (:data:`LOS_TUNED`)
LOS_TUNED_KEYS = ("turn_radius", "wheel_over_lead", "turn_rate_ramp", "min_turn_radius")
#: every key that defines the fillet (removed from the scenario before a variant's keys)
LOS_FILLET_KEYS = LOS_TUNED_KEYS + ("fillet_rudder_fraction", "fillet_ramp",
                                    "turn_design_rudder", "drift_lead")
#: the seeds the scenario's fillet (from the turning test, the ramp of its course
#: curvature) was chosen on: its one constant, the fraction, on seeds 1-4 and 21-30 (the
#: rest of the loop on seeds 1-3)
LOS_CHOSEN_ON = [1, 2, 3, 4, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30]
#: the derived design: the fillet from the autopilot's feed-forward model at 2/3 of the
#: 35 deg rudder limit (workbench.sim.factories.controllers.design_turn), no seed
LOS_DERIVED = {"controller.turn_design_rudder": 35.0 * 2.0 / 3.0}
#: the fillet from the plant's turning test at 0.625 of the rudder limit with the ramp of
#: the test's yaw rate (``fillet_ramp = "yaw"``); the fraction chosen on seeds 1-4
LOS_MANEUVER = {"controller.fillet_rudder_fraction": 0.625, "controller.fillet_ramp": "yaw"}
#: the tuned fillet (lead and ramp on seeds 1-3, rate limit on seeds 11-13), the
#: scenario's before the derived one; scored before on seeds 101-110
LOS_TUNED = {"controller.turn_radius": 615.0, "controller.wheel_over_lead": 525.0,
             "controller.turn_rate_ramp": 200.0, "controller.min_turn_radius": 887.0}
#: the rows of the study (``--los-rows``): the scenario as it is and the variants
LOS_ROWS = ("scenario", "tuned", "maneuver", "derived")


def _los_one(args: tuple[Any, ...]) -> dict[str, Any]:
    seed, over = args[0], args[1]
    sc = load_scenario(LOS_SCENARIO)
    if any(k.split(".", 1)[1] in LOS_FILLET_KEYS for k in over):
        sc = copy.deepcopy(sc)
        for k in LOS_FILLET_KEYS:
            sc.data["controller"].pop(k, None)
    if over:
        sc = sc.with_overrides(over)
    res = engine.run(sc, seed=seed)
    m = res.metrics
    return {"seed": seed, "status": res.status,
            **{k: float(m[k]) for k in ("path_deviation_rms_m", "path_deviation_max_m",
                                        "rudder_saturated_fraction",
                                        "cross_track_steady_rms_m")}}


def _los_scores(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    return {"path_deviation_rms_m": stats([r["path_deviation_rms_m"] for r in rows],
                                          0.1 * KVLCC2_L),
            "rudder_saturated_pct": stats([100 * r["rudder_saturated_fraction"]
                                           for r in rows], 10.0),
            "cross_track_steady_rms_m": stats([r["cross_track_steady_rms_m"] for r in rows],
                                              0.05 * KVLCC2_L)}


def study_los(seeds: Sequence[int], jobs: int) -> dict[str, Any]:
    rows = _pool_map(_los_one, [(s, {}) for s in seeds], jobs)
    sec = load_scenario(LOS_SCENARIO).data["controller"]
    out = {"scenario": LOS_SCENARIO, "seeds": list(seeds), "chosen_on": list(LOS_CHOSEN_ON),
           "looked_at": {"seeds": [101, 102, 103, 104, 105, 106, 107, 108, 109, 110],
                         "for": "the scores of the tuned fillet this design replaced, scored "
                         "on them before it (nothing was chosen on them)"},
           "fillet": "maneuver", "fillet_ramp": sec.get("fillet_ramp", "yaw"),
           "design": _los_design({}), "runs": rows, **_los_scores(rows)}
    if "tuned" in LOS_ROWS:
        t_rows = _pool_map(_los_one, [(s, dict(LOS_TUNED)) for s in seeds], jobs)
        out["tuned"] = {"overrides": dict(LOS_TUNED), "chosen_on": [1, 2, 3, 11, 12, 13],
                        "runs": t_rows, **_los_scores(t_rows)}
    if "maneuver" in LOS_ROWS:
        out["maneuver"] = _los_maneuver(seeds, jobs)
    if "derived" in LOS_ROWS:
        out["derived"] = _los_derived(seeds, jobs)
    return out


def _los_maneuver(seeds: Sequence[int], jobs: int) -> dict[str, Any]:
    """The runs with the whole fillet from the plant's turning test (:data:`LOS_MANEUVER`)."""
    rows = _pool_map(_los_one, [(s, dict(LOS_MANEUVER)) for s in seeds], jobs)

    return {"overrides": dict(LOS_MANEUVER), "replaces": list(LOS_TUNED_KEYS),
            "chosen_on": [1, 2, 3, 4], "design": _los_design(LOS_MANEUVER),
            "runs": rows, **_los_scores(rows)}


def _los_design(over: Mapping[str, Any]) -> dict[str, Any]:
    """The fillet figures of :func:`maneuver_turn` for the scenario with ``over``."""
    from plants.registry import load_ship
    from workbench.sim.factories.controllers import make_path_follower

    sc = copy.deepcopy(load_scenario(LOS_SCENARIO))
    sec = dict(sc.data["controller"])
    if over:
        for k in LOS_FILLET_KEYS:
            sec.pop(k, None)
        sec.update({k.split(".", 1)[1]: v for k, v in over.items()})
    d = make_path_follower(load_ship("kvlcc2"), sec, sc).turn_design
    return {k: d[k] for k in ("turn_radius", "wheel_over_lead", "turn_rate_ramp",
                              "min_turn_radius", "drift_lead", "design_rudder_deg",
                              "drift_deg", "corners_deg", "wop_distance_m", "course_ramp_m",
                              "fraction") if k in d}


def _los_derived(seeds: Sequence[int], jobs: int) -> dict[str, Any]:
    """The same runs with the fillet derived from the autopilot's model (:data:`LOS_DERIVED`)."""
    rows = _pool_map(_los_one, [(s, dict(LOS_DERIVED)) for s in seeds], jobs)
    from plants.registry import load_ship
    from workbench.sim.factories.controllers import make_path_follower

    sc = copy.deepcopy(load_scenario(LOS_SCENARIO))
    for k in LOS_FILLET_KEYS:
        sc.data["controller"].pop(k, None)
    sec = {**sc.data["controller"], "turn_design_rudder": LOS_DERIVED[
        "controller.turn_design_rudder"]}
    design = make_path_follower(load_ship("kvlcc2"), sec, sc).turn_design
    return {"overrides": dict(LOS_DERIVED), "replaces": list(LOS_TUNED_KEYS),
            "chosen_on": [1, 2, 3, 4], "turn_radius_m": design["turn_radius"],
            "wheel_over_lead_m": design["wheel_over_lead"],
            "turn_rate_ramp_m": design["turn_rate_ramp"], "runs": rows,
            "path_deviation_rms_m": stats([r["path_deviation_rms_m"] for r in rows],
                                          0.1 * KVLCC2_L),
            "rudder_saturated_pct": stats([100 * r["rudder_saturated_fraction"]
                                           for r in rows], 10.0),
            "cross_track_steady_rms_m": stats([r["cross_track_steady_rms_m"] for r in rows],
                                              0.05 * KVLCC2_L)}


#: fillets of ``kvlcc2-los-gnss-ekf`` tried before the scenario's and rejected, each on the
#: seeds it was judged on (records of those choices, not held-out claims): ``tuned`` (the
#: tuned fillet, :data:`LOS_TUNED`) on seeds 101-110, where it was scored before the
#: turning-test design; ``plain`` (``turn_rudder = 20``: lead = advance - transfer, radius =
#: transfer, ramp = the run to 63 % of the steady yaw rate; the tuned rate limit kept) on
#: seeds 101-102 against ``tuned`` there; ``derived-turning`` (:data:`LOS_DERIVED` with the
#: feed-forward of the turning tests, ``feedforward = "turning"``) on seeds 1-4
LOS_TRIED: dict[str, tuple[dict[str, Any], tuple[int, ...]]] = {
    "tuned": (dict(LOS_TUNED), tuple(range(101, 111))),
    "plain": ({"controller.turn_rudder": 20.0, "controller.min_turn_radius": 887.0},
              (101, 102)),
    "derived-turning": ({**LOS_DERIVED, "controller.feedforward": "turning"}, (1, 2, 3, 4)),
}


def study_los_tried(seeds: Sequence[int], jobs: int) -> dict[str, Any]:
    """The rejected fillets of :data:`LOS_TRIED` on the seeds each was judged on (``seeds``
    is not used: these seeds are the record of the choices, not scored seeds)."""
    del seeds
    rows: dict[str, Any] = {}
    md = ["## LOS fillets tried and rejected (`kvlcc2-los-gnss-ekf`)", "",
          "Each on the seeds it was judged on before the scenario's fillet (from the turning "
          "test, the ramp of its course curvature) was chosen; these are the record of those "
          "choices, not held-out figures. Targets as in the LOS study: path deviation RMS "
          "0.1 L = 32 m, rudder at its limit 10 % of the run.", "",
          "| fillet | overrides | seeds | path deviation RMS (m) | rudder at limit (%) |",
          "|---|---|---|---|---|"]
    for name, (over, tried) in LOS_TRIED.items():
        runs = _pool_map(_los_one, [(s, dict(over)) for s in tried], jobs)
        rows[name] = {"overrides": dict(over), "seeds": list(tried), "runs": runs,
                      **_los_scores(runs)}
        d, r = rows[name]["path_deviation_rms_m"], rows[name]["rudder_saturated_pct"]
        md.append(f"| {name} | " + ", ".join(
            f"`{k} = {v:g}`" if isinstance(v, float) else f"`{k} = {v!r}`"
            for k, v in over.items())
                  + f" | {seed_list(tried)} | {d['median']:.1f} ({d['min']:.1f}-"
                  f"{d['max']:.1f}) | {r['median']:.1f} ({r['min']:.1f}-{r['max']:.1f}) |")
    return {"scenario": LOS_SCENARIO, "seeds": [], "chosen_on": [], "rows": rows,
            "markdown": md}


# ---------------------------------------------------------------- wave filtering
WAVE_KEYS = ("rudder_rate_rms_deg_s", "rudder_rate_steady_rms_deg_s",
             "heading_error_lf_rms_deg", "heading_error_lf_steady_rms_deg")


def _wave_scenario(variant: str, sea: bool) -> Any:
    """The wave-heading twin of ``variant``: filter / no-wave-states / raw-gyro, sea on/off."""
    from workbench.sim.scenario import Scenario

    name = "kvlcc2-heading-waves-unfiltered" if variant == "raw-gyro" else "kvlcc2-heading-waves"
    sc = load_scenario(name)
    over: dict[str, Any] = {}
    if variant == "no-wave-states":
        over["observer.wave_states"] = False
    elif variant.startswith("omega0="):
        over["observer.omega0"] = float(variant.split("=")[1])
    if over:
        sc = sc.with_overrides(over)
    if not sea:
        doc = copy.deepcopy(sc.data)
        doc["ship"].pop("_family", None)
        doc["environment"].pop("waves")
        doc["scenario"]["name"] = f"{sc.name}-calm"
        sc = Scenario.from_dict(doc, f"{sc.name} without the sea")
    return sc


def _wave_one(args: tuple[str, bool, int]) -> dict[str, Any]:
    variant, sea, seed = args
    res = engine.run(_wave_scenario(variant, sea), seed=seed)
    return {"variant": variant, "sea": sea, "seed": seed, "status": res.status,
            **{k: float(res.metrics.get(k, math.nan)) for k in WAVE_KEYS}}


def study_waves(seeds: Sequence[int], jobs: int) -> dict[str, Any]:
    few = list(seeds)[:2]
    items = [(v, True, s) for v in WAVE_MAIN for s in seeds]
    items += [(v, False, s) for v in WAVE_MAIN for s in few]
    items += [(v, True, s) for v in ("omega0=0.6", "omega0=1.2") for s in few]
    return waves_summary(_pool_map(_wave_one, items, jobs))


WAVE_MAIN = ("wave-filter", "no-wave-states", "raw-gyro")


def _wave_label(r: Mapping[str, Any]) -> str:
    return f"{r['variant']}{'' if r['sea'] else ' (no sea)'}"


def waves_summary(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Table, per-seed cuts and the markdown of the waves study from its runs."""
    seeds = sorted({r["seed"] for r in rows if r["variant"] == "wave-filter" and r["sea"]})
    few = sorted({r["seed"] for r in rows if not r["sea"]})
    labels = [f"{v}" for v in WAVE_MAIN] + [f"{v} (no sea)" for v in WAVE_MAIN] + [
        "omega0=0.6", "omega0=1.2"]
    table: dict[str, Any] = {}
    for lab in labels:
        sel = [r for r in rows if _wave_label(r) == lab]
        if sel:
            table[lab] = {"seeds": [r["seed"] for r in sel],
                          **{k: stats([r[k] for r in sel]) for k in WAVE_KEYS}}

    def cut(a: str, b: str, key: str) -> dict[str, Any]:
        """Per-seed reduction of ``key`` of ``a`` relative to ``b``, %."""
        ra = {r["seed"]: r[key] for r in rows if _wave_label(r) == a}
        rb = {r["seed"]: r[key] for r in rows if _wave_label(r) == b}
        common = sorted(set(ra) & set(rb))
        return stats([100.0 * (1.0 - ra[s] / rb[s]) for s in common])

    cuts = {f"{k} cut, wave filter vs {b}{suffix}": cut("wave-filter" + suffix, b + suffix, k)
            for suffix in ("", " (no sea)") for b in ("no-wave-states", "raw-gyro")
            for k in ("rudder_rate_steady_rms_deg_s", "rudder_rate_rms_deg_s")}
    md = ["## Wave filtering (`kvlcc2-heading-waves`, Hs = 3 m)", "",
          f"Seeds {seeds[0]}-{seeds[-1]} for the three estimators in the sea; seeds "
          f"{', '.join(map(str, few))} without the sea (the waves table removed: no drift "
          "loads, no wave-frequency motion) and for omega0 moved (0.95 rad/s in the "
          "scenario). No parameter was chosen on these seeds. `wave-filter`: the Kalman "
          "wave filter; `no-wave-states`: the same Kalman filter (ship model, bias, compass "
          "noise) without the wave states, the fair baseline; `raw-gyro`: compass and rate "
          "gyro fed to the PID directly. Steady: at least `settle` = 300 s after a set-point "
          "change. Cells: median (range).", "",
          "| estimator | rudder rate RMS, run (deg/s) | steady (deg/s) | LF heading err RMS, "
          "run (deg) | steady (deg) |", "|---|---|---|---|---|"]
    for name, row in table.items():
        md.append(f"| {name} | " + " | ".join(
            f"{row[k]['median']:.3f} ({row[k]['min']:.3f}-{row[k]['max']:.3f})"
            for k in WAVE_KEYS) + " |")
    md += ["", "Per-seed reductions by the wave filter (median, range):", ""]
    for k, st in cuts.items():
        md.append(f"- {k}: {st['median']:.0f} % ({st['min']:.0f} to {st['max']:.0f} %, "
                  f"n = {st['n']})")
    return {"scenario": "kvlcc2-heading-waves", "seeds": seeds, "chosen_on": [],
            "table": table, "cuts": cuts, "runs": list(rows), "markdown": md}


# ---------------------------------------------------------------- DP
DP_SCENARIO = "supply-dp-gyro-dgnss"
#: rows of the DP table: overrides of ``supply-dp-gyro-dgnss`` (file units: m, deg;
#: None deletes the key). The scenario: gyrocompass at the IMO A.424(XI) / ISO 8728
#: bounds (0.75 deg settle-point bias, 1.0 deg dynamic error as a 60 s oscillation,
#: 0.1 deg white), rate gyro at the A.526(13) bound, blended above 0.021 rad/s, DGNSS
#: 0.2 m white + 0.5 m drift (an assumption, see the scenario). Standalone GNSS: about
#: 2 m std per axis (GPS SPS Performance Standard 2020) as 0.5 m white + 1.94 m drift.
#: The first two rows are scored on every seed; the sensitivity rows on ``DP_FEW``.
DP_ROWS: dict[str, dict[str, Any]] = {
    "A.424 gyro + A.526 rate gyro, DGNSS 0.5 m drift (the scenario)": {},
    "A.424 gyro alone (no rate-gyro blend), DGNSS 0.5 m drift": {
        "observer.heading_crossover": None, "sensors.rot": None},
    "DGNSS without drift (0.2 m white)": {"sensors.gnss.drift": 0.0},
    "DGNSS 1 m drift": {"sensors.gnss.drift": 1.0},
    "standalone GNSS (0.5 m white + 1.94 m drift)": {
        "sensors.gnss.noise": 0.5, "sensors.gnss.drift": 1.94},
    "gyro without settle-point bias (oscillation kept)": {"sensors.heading.bias": 0.0},
    "rate gyro with 0.5 deg/min bias (the A.526(13) bound as a bias)": {
        "sensors.rot.bias": 0.5 / 60.0},
}
DP_MAIN = tuple(list(DP_ROWS)[:2])
#: rows of the position-reference table: overrides of ``supply-dp-dgnss2-hpr`` (two
#: DGNSS, 0.2 m white + 0.5 m drift each, drifts correlated 0.5; an SSBL hydroacoustic
#: reference, 0.25 m white + 0.1 m drift; weighted by 1/sigma^2 after the freeze, median
#: and prediction tests of observers.posref). The first row is scored on every seed.
DP_PRS_SCENARIO = "supply-dp-dgnss2-hpr"
_ALL_1M = {f"sensors.{c}.drift": 1.0 for c in ("gnss", "gnss2", "hpr")}
_SPS = {"noise": 0.5, "drift": 1.94}
DP_PRS_ROWS: dict[str, dict[str, Any]] = {
    "3 references: 2 DGNSS (0.5 m drift, correlated 0.5) + HPR, weighted (the scenario)": {},
    "3 references, every one with 1 m drift": _ALL_1M,
    "3 references, HPR frozen from 600 s (freeze test)": {"sensors.hpr.freeze": 600.0},
    "3 references at standalone-GNSS grade (0.5 m + 1.94 m drift each)": {
        **{f"sensors.{c}.{k}": v for c in ("gnss", "gnss2", "hpr") for k, v in _SPS.items()}},
    "3 references, compass bias 1.5 deg (twice the A.424 bound)": {
        "sensors.heading.bias": 1.5},
    "3 references, HPR jumps 5 m at 1800 s (median test)": {
        "sensors.hpr.step": [1800.0, 5.0, 0.0]},
    "3 references, HPR jumps 5 m at 1800 s, no median test": {
        "sensors.hpr.step": [1800.0, 5.0, 0.0], "observer.reject_sigma": 1e6},
    "2 standalone GNSS (0.5 m + 1.94 m drift) + HPR": {
        **{f"sensors.{c}.{k}": v for c in ("gnss", "gnss2") for k, v in _SPS.items()}},
    "2 DGNSS only (no HPR)": {"sensors.hpr": None,
                              "observer.position_references": ["gnss", "gnss2"]},
    "3 references, DGNSS B frozen from 600 s (freeze test)": {"sensors.gnss2.freeze": 600.0},
    "3 references, compass without settle-point bias": {"sensors.heading.bias": 0.0},
}
DP_PRS_MAIN = tuple(list(DP_PRS_ROWS)[:1])
#: seeds of the position-reference sensitivity rows (the first of the scored seeds)
DP_PRS_FEW = 3
#: seeds of the sensitivity rows (the first of the scored seeds; one-hour runs are costly)
DP_FEW = 1
DP_KEYS = ("position_error_r95_m", "position_error_max_m", "heading_error_rms_deg")
DP_TARGETS = {"position_error_r95_m": 2.0, "heading_error_rms_deg": 1.0}


def _dp_scenario(row: str, duration: float) -> Any:
    """``supply-dp-gyro-dgnss`` (or ``supply-dp-dgnss2-hpr``) with the row's sensors,
    run for ``duration`` s."""
    from workbench.sim.scenario import Scenario

    base, rows = ((DP_PRS_SCENARIO, DP_PRS_ROWS) if row in DP_PRS_ROWS
                  else (DP_SCENARIO, DP_ROWS))
    doc = copy.deepcopy(load_scenario(base).data)
    doc["ship"].pop("_family", None)
    doc["scenario"]["duration"] = duration
    for key, value in rows[row].items():
        *path, leaf = key.split(".")
        node = doc
        for part in path:
            node = node.setdefault(part, {})
        if value is None:
            node.pop(leaf, None)
        else:
            node[leaf] = value
    return Scenario.from_dict(doc, f"{base}: {row}")


def _dp_one(args: tuple[str, int, float]) -> dict[str, Any]:
    row, seed, duration = args
    res = engine.run(_dp_scenario(row, duration), seed=seed)
    out = {"row": row, "seed": seed, "status": res.status,
           **{k: float(res.metrics.get(k, math.nan)) for k in DP_KEYS}}
    if row in DP_PRS_ROWS:
        out["meas_gated"] = float(res.metrics.get("meas_gated", math.nan))
    return out


def study_dp(seeds: Sequence[int], jobs: int, duration: float = 3600.0,
             few: int = DP_FEW, part: str = "all", prs_few: int = DP_PRS_FEW
             ) -> dict[str, Any]:
    """The DP tables; ``part``: ``all``, ``main`` (the two scored rows), ``sensitivity``
    or ``posrefs`` (the rows of ``supply-dp-dgnss2-hpr``)."""
    few_seeds = list(seeds)[:few]
    rows = [r for r in DP_ROWS if part == "all" or (part == "main") == (r in DP_MAIN)]
    rows = [] if part == "posrefs" else rows
    # the claim's row on every seed first, then its baseline, then the sensitivity rows
    items = [(r, s, duration) for r in rows if r in DP_MAIN for s in seeds]
    items += [(r, s, duration) for r in rows if r not in DP_MAIN for s in few_seeds]
    if part in ("all", "posrefs"):
        items += [(r, s, duration) for r in DP_PRS_MAIN for s in seeds]
        # seed by seed: an interrupted invocation leaves every row on its first seeds
        items += [(r, s, duration) for s in list(seeds)[:prs_few] for r in DP_PRS_ROWS
                  if r not in DP_PRS_MAIN]
    return dp_summary(_pool_map(_dp_one, items, jobs), duration)


def dp_summary(rows: Sequence[Mapping[str, Any]], duration: float) -> dict[str, Any]:
    """Table, per-seed blend gain and markdown of the DP study from its runs."""
    names = [r for r in (*DP_ROWS, *DP_PRS_ROWS) if any(x["row"] == r for x in rows)]
    if not names:
        raise ValueError("dp: no runs to summarise")
    table = {r: {"seeds": [x["seed"] for x in rows if x["row"] == r],
                 **{k: stats([x[k] for x in rows if x["row"] == r], DP_TARGETS.get(k))
                    for k in DP_KEYS}} for r in names}
    seeds = max((t["seeds"] for t in table.values()), key=len)
    single = {r: t for r, t in table.items() if r in DP_ROWS}
    blend, alone = ({x["seed"]: x["heading_error_rms_deg"] for x in rows if x["row"] == r}
                    for r in DP_MAIN)
    common = sorted(set(blend) & set(alone))
    gain = stats([alone[s] - blend[s] for s in common]) if common else None
    md = [f"## DP station keeping (`{DP_SCENARIO}`, {duration:.0f} s runs)", "",
          f"Scored seeds {', '.join(map(str, seeds))} for the first two rows, the first "
          f"{min((len(t['seeds']) for t in single.values()), default=0)} of them for the "
          "sensitivity rows; "
          "no parameter "
          "was chosen on them (the gains are those of `supply-dp-station-keeping`, the "
          "crossover of the compass / rate-gyro blend comes from MSC.116(73)'s 30 s bound). "
          "Targets: position r95 <= 2 m, heading RMS <= 1 deg (true heading; the "
          "gyrocompass's settle-point bias, unobservable while holding station, stays in "
          "it). Gyrocompass at the IMO A.424(XI) / ISO 8728 bounds: 0.75 deg settle-point "
          "bias, 1.0 deg dynamic error as a 60 s oscillation, 0.1 deg white; rate gyro at "
          "the A.526(13) bound; DGNSS 0.2 m white + 0.5 m Gauss-Markov drift (300 s), an "
          "assumption (MSC.112(73) bounds DGPS at 10 m (95 %)); standalone GNSS: GPS SPS "
          "2020. A single position reference's drift passes to the ship: a drift of std "
          "s per axis alone gives r95 = 2.45 s. Cells: median (range).", "",
          "| sensors | seeds | position r95 (m) | position max (m) | heading RMS (deg) |",
          "|---|---|---|---|---|"]
    def line(r: str, t: Mapping[str, Any]) -> str:
        cells = []
        for k in DP_KEYS:
            st = t[k]
            c = f"{st['median']:.2f} ({st['min']:.2f}-{st['max']:.2f})"
            if "target" in st:
                c += "" if st["met"] else " **NOT met**"
            cells.append(c)
        return f"| {r} | {len(t['seeds'])} | " + " | ".join(cells) + " |"

    md += [line(r, t) for r, t in single.items()]
    if gain is not None:
        md += ["", f"- heading RMS removed by the rate-gyro blend (per seed, compass alone "
               f"minus blend): {_fmt(gain, 'deg', 2)}"]
    for r in (r for r in DP_MAIN if r in table):
        for k in ("position_error_r95_m", "heading_error_rms_deg"):
            md.append(f"- {r}, {k}: {_fmt(table[r][k], 'm' if k.endswith('_m') else 'deg', 2)}")
    prs = {r: t for r, t in table.items() if r in DP_PRS_ROWS}
    if prs:
        gated = {r: [x.get("meas_gated", math.nan) for x in rows if x["row"] == r] for r in prs}
        few = sorted({len(t["seeds"]) for r, t in prs.items() if r not in DP_PRS_MAIN})
        n_few = "-".join(map(str, sorted({few[0], few[-1]}))) if few else "0"
        md += ["", f"### Several position references (`{DP_PRS_SCENARIO}`, "
               f"{duration:.0f} s runs)", "",
               "A DP vessel of class 2 or 3 carries at least three position reference "
               "systems (IMO MSC/Circ.645 and MSC.1/Circ.1580, section 3.4), not all of one "
               "type. Here: DGNSS A and B, each 0.2 m white + 0.5 m Gauss-Markov drift "
               "(300 s) per axis (the assumption of the single-reference table), their "
               "drifts correlated 0.5 (common satellites and atmosphere; an assumption), and "
               "an SSBL hydroacoustic reference to a seabed transponder in 100 m of water, "
               "0.25 m white (100 m x the 0.14 deg 1-sigma angular accuracy of the Kongsberg "
               "HiPAP product description 317748/F) + 0.1 m drift (600 s; roll/pitch-sensor "
               "and ray-bending residuals, an assumption) at 0.5 Hz. The observer weights "
               "them by 1/sigma^2 (sigma = sqrt(white^2 + drift^2) as stated, not "
               "estimated) after a timeout, a freeze test (3 equal readings), a median test "
               "(4 sigma from the median of three) and a prediction test (two left). The "
               "weighted mean of n references of equal, independent drift s carries s / "
               "sqrt(n); the correlation of the two DGNSS is not removed by averaging. "
               f"Seeds {', '.join(map(str, max((t['seeds'] for t in prs.values()), key=len)))} "
               f"for the first row, the first {n_few} of them for the others; nothing was "
               "chosen on a seed. Same gyrocompass, rate gyro, environment, gains as above. "
               "Rejected: readings the tests rejected per run (median over the seeds).", "",
               "| sensors | seeds | position r95 (m) | position max (m) | heading RMS (deg) "
               "| rejected |", "|---|---|---|---|---|---|"]
        md += [line(r, t) + f" {float(np.nanmedian(gated[r])):.0f} |" for r, t in prs.items()]
        for r in (r for r in DP_PRS_MAIN if r in table):
            for k in ("position_error_r95_m", "heading_error_rms_deg"):
                md.append(f"- {r}, {k}: "
                          f"{_fmt(table[r][k], 'm' if k.endswith('_m') else 'deg', 2)}")
    return {"scenario": DP_SCENARIO, "duration_s": duration, "seeds": seeds,
            "chosen_on": [], "looked_at": {"seeds": [1], "for": "checking that the blend "
                                           "runs (600 s, before the crossover was fixed "
                                           "from the standard)"},
            "table": table, "blend_gain_deg": gain, "runs": list(rows), "markdown": md}


# ---------------------------------------------------------------- KVLCC2 turning, R'0
def study_turning(seeds: Sequence[int], jobs: int) -> dict[str, Any]:
    """35 deg turning circles of kvlcc2 (R'0 = 0.013787) and kvlcc2-r0-022 (YY2015's R'0)."""
    del seeds, jobs
    from plants.registry import load_ship
    from workbench.design.maneuvers import turning_circle

    keys = ("advance_L", "transfer_L", "tactical_diameter_L", "steady_diameter_L",
            "speed_loss")
    out: dict[str, Any] = {}
    for ship in ("kvlcc2", "kvlcc2-r0-022"):
        p = load_ship(ship)
        for side, rud in (("starboard", 35.0), ("port", -35.0)):
            m = turning_circle(p, math.radians(rud)).metrics
            out[f"{ship} {side}"] = {k: float(m[k]) for k in keys} | {
                "R0_p": float(p.p["R0_p"])}
    md = ["## KVLCC2 full scale: 35 deg turning circles and R'0", "",
          "`kvlcc2` uses the ITTC-1978 full-scale R'0 = 0.013787; `kvlcc2-r0-022` the "
          "model-scale R'0 = 0.022 that YY2015 print (every other coefficient equal). "
          "Deterministic (no seed).", "",
          "| ship, side | R'0 | advance (L) | transfer (L) | tactical diameter (L) | "
          "steady diameter (L) | speed loss |", "|---|---|---|---|---|---|---|"]
    for name, m in out.items():
        md.append(f"| {name} | {m['R0_p']:.6g} | " + " | ".join(
            f"{m[k]:.3f}" for k in keys) + " |")
    for side in ("starboard", "port"):
        a, b = out[f"kvlcc2 {side}"], out[f"kvlcc2-r0-022 {side}"]
        md.append("")
        md.append(f"- {side}: kvlcc2 / kvlcc2-r0-022 - 1: advance "
                  f"{100 * (a['advance_L'] / b['advance_L'] - 1):+.1f} %, tactical diameter "
                  f"{100 * (a['tactical_diameter_L'] / b['tactical_diameter_L'] - 1):+.1f} %")
    return {"cases": out, "markdown": md, "seeds": [], "chosen_on": []}


# ---------------------------------------------------------------- requirements table
def study_requirements(seeds: Sequence[int], jobs: int) -> dict[str, Any]:
    """The README's comparison table: every item of the requirement lists on every built-in
    ship (``workbench requirements --table``; deterministic, no seed; the ``simulator``
    rows time the simulator on this machine)."""
    del seeds, jobs
    from plants.registry import available_ships
    from workbench.design.requirements.checker import comparison_table

    ships = list(available_ships())
    return {"ships": ships, "table_markdown": comparison_table(ships), "seeds": [],
            "chosen_on": []}


# ---------------------------------------------------------------- berthing (slow)
BERTH_KEYS = ("final_position_error_m", "final_heading_error_deg", "min_quay_clearance_m")


def _berth_one(seed: int) -> dict[str, Any]:
    res = engine.run("esso-berthing-nmpc", seed=seed)
    m = res.metrics
    return {"seed": seed, "status": res.status, "contact": bool(m.get("contact", True)),
            **{k: float(m.get(k, math.nan)) for k in BERTH_KEYS}}


def study_berthing(seeds: Sequence[int], jobs: int) -> dict[str, Any]:
    rows = _pool_map(_berth_one, list(seeds), jobs)
    seeds = [r["seed"] for r in rows]  # the runs there are (a cached-only summary may lack some)
    pos = stats([r["final_position_error_m"] for r in rows], 0.06)
    hd = stats([r["final_heading_error_deg"] for r in rows], 2.0)
    contacts = sum(r["contact"] for r in rows)
    md = ["## Berthing NMPC (`esso-berthing-nmpc`, IPOPT)", "",
          f"Seeds {', '.join(map(str, seeds))} (chosen on none). Targets: final position within "
          "0.02 L = 0.06 m, heading within 2 deg, no contact.", "",
          f"- final position error: {_fmt(pos, 'm', 4)}",
          f"- final heading error: {_fmt(hd, 'deg', 2)}",
          f"- runs with quay contact: {contacts} of {len(rows)}"]
    return {"scenario": "esso-berthing-nmpc", "seeds": list(seeds), "chosen_on": [],
            "runs": rows, "final_position_error_m": pos, "final_heading_error_deg": hd,
            "contacts": contacts, "markdown": md}


#: the real-time iteration proper: one Gauss-Newton QP per sample over the scenario's own
#: settings (``solver = "rti"``, ``rti_steps = 1``; nothing of it chosen on a seed)
BERTH_RTI1 = {"controller.solver": "rti", "controller.rti_steps": 1}


def _berth_rti1_one(seed: int) -> dict[str, Any]:
    res = engine.run(load_scenario("esso-berthing-nmpc").with_overrides(BERTH_RTI1), seed=seed)
    m = res.metrics
    return {"seed": seed, "status": res.status, "contact": bool(m.get("contact", True)),
            "fallback_stop": int(m.get("fallback_stop", 0)),
            **{k: float(m.get(k, math.nan)) for k in BERTH_KEYS}}


def study_berthing_rti1(seeds: Sequence[int], jobs: int) -> dict[str, Any]:
    """``esso-berthing-nmpc`` with the real-time iteration proper (:data:`BERTH_RTI1`)."""
    from benchmarks.berthing_study import targets_met

    rows = _pool_map(_berth_rti1_one, list(seeds), jobs)
    seeds = [r["seed"] for r in rows]
    pos = stats([r["final_position_error_m"] for r in rows], 0.06)
    hd = stats([r["final_heading_error_deg"] for r in rows], 2.0)
    clear = stats([r["min_quay_clearance_m"] for r in rows], 0.0, sense="min")
    met = sum(targets_met(r["status"], r) for r in rows)
    contacts = sum(r["contact"] for r in rows)
    md = ["## Berthing NMPC, real-time iteration proper (`esso-berthing-nmpc`, "
          "`rti_steps = 1`)", "",
          f"Seeds {', '.join(map(str, seeds))} (chosen on none). One Gauss-Newton QP per "
          "sample over the scenario's settings. Targets: final position within 0.02 L = "
          "0.06 m, heading within 2 deg, no contact, no safe stop.", "",
          f"- targets met on {met} of {len(rows)} seeds; contact in {contacts}",
          f"- final position error: {_fmt(pos, 'm', 4)}",
          f"- final heading error: {_fmt(hd, 'deg', 2)}",
          f"- least clearance to the quay: {_fmt(clear, 'm', 4)}"]
    return {"scenario": "esso-berthing-nmpc", "overrides": dict(BERTH_RTI1),
            "seeds": list(seeds), "chosen_on": [], "runs": rows, "targets_met": met,
            "final_position_error_m": pos, "final_heading_error_deg": hd,
            "min_quay_clearance_m": clear, "contacts": contacts, "markdown": md}


STUDIES: dict[str, Callable[[Sequence[int], int], dict[str, Any]]] = {
    "turning": study_turning, "windup": study_windup, "los": study_los, "waves": study_waves,
    "berthing": study_berthing, "dp": study_dp, "los_tried": study_los_tried,
    "requirements": study_requirements, "berthing_rti1": study_berthing_rti1,
}


# ---------------------------------------------------------------- render
def _fmt(st: Mapping[str, Any], unit: str, nd: int = 1) -> str:
    s = (f"median {st['median']:.{nd}f} {unit}, range {st['min']:.{nd}f}-{st['max']:.{nd}f}, "
         f"p90 {st['p90']:.{nd}f} (n = {st['n']})")
    if "target" in st:
        frac = f"{100 * st['met_fraction']:.0f} % of the seeds"
        word = f"met on {frac}" if st["met"] else f"**NOT met** (met on {frac})"
        s += (f"; target {'<=' if st['sense'] == 'max' else '>='} {st['target']:.{nd}f}: {word}"
              f", worst-seed margin {st['margin']:+.{nd}f}")
    return s


def render(doc: Mapping[str, Any]) -> str:
    """``docs/claims.md`` from the JSON document."""
    m = doc["machine"]
    lines = ["# Claims: the measured figures", "",
             "Generated by `benchmarks/claims.py` from `docs/claims.json`; do not edit by hand.",
             "Every closed-loop figure is a distribution over seeds that chose no parameter, "
             "except the section of the LOS fillets tried and rejected (each on the seeds it "
             "was judged on, its own selection seeds among them).", "",
             f"Machine: {m['cpu']}; Python {m['python']}; "
             + ", ".join(f"{k} {v}" for k, v in m["versions"].items()), ""]
    st = doc["studies"]
    if "windup" in st:
        w = st["windup"]
        lines += ["## Heading PID anti-windup: 40 deg steps", "",
                  f"Seeds {w['seeds'][0]}-{w['seeds'][-1]} (sensor noise); {w['note']}.",
                  "Wind off, compass bias 0. Settling: within 1 deg of the set-point, target 3 T.",
                  ""]
        for case, c in w["cases"].items():
            lines.append(f"- {case} (T = {c['T_s']:.1f} s): settle {_fmt(c['settle_s'], 's', 0)}"
                         f"; overshoot {_fmt(c['overshoot_deg'], 'deg', 2)}"
                         + (f"; peak heel {_fmt(c['heel_max_deg'], 'deg', 2)}"
                            if "heel_max_deg" in c else ""))
        lines.append("")
    if "los" in st:
        s = st["los"]
        lines += ["## LOS path following (`kvlcc2-los-gnss-ekf`)", "",
                  f"Scored seeds {s['seeds'][0]}-{s['seeds'][-1]}; parameters chosen on seeds "
                  f"{seed_list(s['chosen_on'])}"
                  + (f"; seeds {seed_list(s['looked_at']['seeds'])} were in view for "
                     f"{s['looked_at']['for']}" if "looked_at" in s else "") + ".", "",
                  f"- path deviation RMS: {_fmt(s['path_deviation_rms_m'], 'm')}",
                  f"- rudder saturated: {_fmt(s['rudder_saturated_pct'], '%')}",
                  f"- steady cross-track RMS: {_fmt(s['cross_track_steady_rms_m'], 'm')}", ""]
        if "design" in s:
            g = s["design"]
            ramp = (f"ramps {_nums(g['turn_rate_ramp'])} m" if s.get("fillet_ramp") != "course"
                    else "`fillet_ramp = \"course\"`: the commanded rate of turn builds up "
                    "over the run in which the test's course curvature reaches 63 % of its "
                    f"steady value ({_nums(g['course_ramp_m'])} m to starboard and port), cut "
                    f"to each arc's length: ramps {_nums(g['turn_rate_ramp'])} m")
            lines[-4:-4] = [
                "The fillet is derived from the plant's turning test (`fillet_rudder_fraction "
                f"= {g['fraction']:.3f}` of the limit, {g['design_rudder_deg']:.2f} deg; "
                f"`maneuver_turn`; {ramp}): radius {g['turn_radius']:.0f} m, wheel-over leads "
                f"{_nums(g['wheel_over_lead'])} m, rate limit U/{g['min_turn_radius']:.0f} m, "
                f"drift lead {g['drift_lead']:.0f} m; the fraction chosen on seeds "
                f"{seed_list(s['chosen_on'])}, the design frozen before the scored seeds "
                "were run.", ""]
        if "tuned" in s:
            d = s["tuned"]
            tov = d["overrides"]
            lines += ["The tuned fillet it replaced "
                      f"({tov['controller.turn_radius']:.0f} m arcs, lead "
                      f"{tov['controller.wheel_over_lead']:.0f} m, ramp "
                      f"{tov['controller.turn_rate_ramp']:.0f} m, rate limit "
                      f"U/{tov['controller.min_turn_radius']:.0f} m; chosen on seeds 1-3 and "
                      "11-13; overrides of the scenario's fillet keys), same seeds:", "",
                      f"- path deviation RMS: {_fmt(d['path_deviation_rms_m'], 'm')}",
                      f"- rudder saturated: {_fmt(d['rudder_saturated_pct'], '%')}",
                      f"- steady cross-track RMS: {_fmt(d['cross_track_steady_rms_m'], 'm')}",
                      ""]
        if "maneuver" in s:
            d, g = s["maneuver"], s["maneuver"]["design"]
            lines += ["The same fillet from the plant's turning test with the ramp of the "
                      "test's yaw rate instead (`fillet_ramp = \"yaw\"`, "
                      "`fillet_rudder_fraction = "
                      f"{d['overrides']['controller.fillet_rudder_fraction']:.3f}` of the "
                      f"limit, {g['design_rudder_deg']:.2f} deg; `maneuver_turn`: radius "
                      f"{g['turn_radius']:.0f} m, wheel-over leads "
                      + ", ".join(f"{v:.0f}" for v in g["wheel_over_lead"])
                      + f" m, ramp {g['turn_rate_ramp']:.0f} m, rate limit U/"
                      f"{g['min_turn_radius']:.0f} m, drift lead {g['drift_lead']:.0f} m; "
                      f"fraction chosen on seeds {', '.join(map(str, d['chosen_on']))}), "
                      "same seeds:", "",
                      f"- path deviation RMS: {_fmt(d['path_deviation_rms_m'], 'm')}",
                      f"- rudder saturated: {_fmt(d['rudder_saturated_pct'], '%')}",
                      f"- steady cross-track RMS: {_fmt(d['cross_track_steady_rms_m'], 'm')}",
                      ""]
        if "derived" in s:
            d = s["derived"]
            lines += ["The fillet derived from the autopilot's feed-forward model instead of "
                      "the turning test (`turn_design_rudder = "
                      f"{d['overrides']['controller.turn_design_rudder']:.2f}` deg, 2/3 of the "
                      "limit; `design_turn`), same seeds:", "",
                      f"- path deviation RMS: {_fmt(d['path_deviation_rms_m'], 'm')}",
                      f"- rudder saturated: {_fmt(d['rudder_saturated_pct'], '%')}",
                      f"- steady cross-track RMS: {_fmt(d['cross_track_steady_rms_m'], 'm')}",
                      ""]
    for key in ("los_tried", "waves", "dp", "turning", "berthing", "berthing_rti1"):
        if key in st and "markdown" in st[key]:
            lines += st[key]["markdown"] + [""]
    return "\n".join(lines).rstrip() + "\n"


def _nums(values: Sequence[float]) -> str:
    """``[416.6, 562.8]`` -> ``"417, 563"``."""
    return ", ".join(f"{v:.0f}" for v in values)


def seed_list(seeds: Sequence[int]) -> str:
    """``[1, 2, 3, 4, 21, 22, 23]`` -> ``"1-4, 21-23"``."""
    parts: list[str] = []
    for s in sorted(seeds):
        if parts and parts[-1][1] == s - 1:
            parts[-1][1] = s
        else:
            parts.append([s, s])
    return ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in parts)


def _range_pct(st: Mapping[str, Any]) -> str:
    return f"{st['min']:.1f}-{st['max']:.1f}"


def _los_fillet_block(s: Mapping[str, Any], tried: Mapping[str, Any] | None) -> str:
    """The README's account of the LOS fillet, its figures from the los study's design
    (``maneuver_turn`` of the plant) and from the ``los_tried`` study when present."""
    g, m, t, d = s["design"], s["maneuver"]["design"], s["tuned"], s["derived"]
    tov = t["overrides"]
    text = (
        "The scenario's fillet is derived wholly from the ship's own turning test "
        f"(`fillet_rudder_fraction = {g['fraction']:g}` of the rudder limit, "
        f"`fillet_ramp = \"{s['fillet_ramp']}\"`; `maneuver_turn`, run on the plant that "
        "runs): the arcs have the steady turning radius at that rudder "
        f"({g['turn_radius']:.0f} m at {g['design_rudder_deg']:.2f} deg), each corner's "
        "wheel-over lead comes from the navigator's wheel-over point `A - Tr / tan(theta)` "
        "of the test (less the arc's tangent distance and the drift lead's course gain "
        f"`beta_ss R`: {_nums(g['wheel_over_lead'])} m for the corners of "
        f"{_nums(g['corners_deg'])} deg), the command turns no faster than the test's peak "
        f"yaw rate (U/{g['min_turn_radius']:.0f} m), and the course rate handed to the "
        "autopilot leads by the drift angle the turn builds up (`drift_lead = beta_ss R` = "
        f"{g['drift_lead']:.0f} m, beta_ss = {g['drift_deg']:.1f} deg in the test): without "
        "it the course lags the heading by up to that angle at the start of each turn and "
        "the autopilot's proportional gain holds the rudder at its limit. The commanded rate "
        "of turn builds up over the run in which the turning test's course curvature (not "
        "its yaw rate) reaches 63 % of its steady value, cut to each arc's length (ramps "
        f"{_nums(g['turn_rate_ramp'])} m): in the test at {m['design_rudder_deg']:g} deg (the "
        "rudder of the `fillet_ramp = \"yaw\"` variant) this "
        f"ship's yaw rate builds up in {m['turn_rate_ramp']:.0f} m but its course curvature, "
        "with the drift angle and the speed loss, only in "
        f"{_nums(m['course_ramp_m'])} m (starboard, port), and a ramp as fast as the yaw "
        "rate (`fillet_ramp = \"yaw\"`, the default) leads the course the ship can fly (the "
        "`fillet_ramp = \"yaw\"` figures in the block above). Its one constant "
        f"({g['fraction']:g} of the limit) was chosen on seeds {seed_list(s['chosen_on'])}, "
        f"the design frozen before the scored seeds {seed_list(s['seeds'])} were run.\n\n")
    miss = sum(v > t["rudder_saturated_pct"]["target"]
               for v in t["rudder_saturated_pct"]["values"])
    text += (
        f"It replaced a tuned fillet ({tov['controller.turn_radius']:.0f} m arcs, chosen as "
        "the steady turning radius at 20 deg rudder; wheel-over lead "
        f"{tov['controller.wheel_over_lead']:.0f} m and ramp "
        f"{tov['controller.turn_rate_ramp']:.0f} m, chosen on seeds 1-3; rate limit "
        f"U/{tov['controller.min_turn_radius']:.0f} m, chosen as the steady turning radius at "
        "12 deg on seeds 11-13), which misses the saturation target on "
        f"{miss} of the {t['rudder_saturated_pct']['n']} scored seeds (the `tuned` figures in "
        "the block above)")
    rows = (tried or {}).get("rows", {})
    if "tuned" in rows:
        tr = rows["tuned"]["rudder_saturated_pct"]
        over = [r["seed"] for r in rows["tuned"]["runs"]
                if 100 * r["rudder_saturated_fraction"] > tr["target"]]
        text += (f"; on seeds {seed_list(rows['tuned']['seeds'])}, where it was scored "
                 f"before, its rudder is at its limit {_range_pct(tr)} % of the run, over "
                 f"the target on {len(over)}"
                 + (f" (seed{'s' if len(over) > 1 else ''} {seed_list(over)})" if over
                    else ""))
    text += ". "
    if "plain" in rows and "tuned" in rows:
        p = rows["plain"]
        same = [r for r in rows["tuned"]["runs"] if r["seed"] in p["seeds"]]
        td = _los_scores(same)
        text += (
            "Deriving the fillet from the turning test with the plain construction "
            "(`turn_rudder = 20`: lead = advance - transfer, radius = transfer, ramp = the "
            "run to 63 % of the steady yaw rate; the tuned rate limit kept) was tried on "
            f"seeds {seed_list(p['seeds'])}: path deviation RMS "
            f"{_range_pct(p['path_deviation_rms_m'])} m against "
            f"{_range_pct(td['path_deviation_rms_m'])} m with the tuned fillet, rudder at its "
            f"limit {_range_pct(p['rudder_saturated_pct'])} % against "
            f"{_range_pct(td['rudder_saturated_pct'])} % of the run: the closed loop (course "
            "autopilot with feed-forward, LOS observer) lags the command less than the "
            "open-loop rudder step of a turning test, so that construction overstates the "
            "lead; the key stays available. ")
    mv = s["maneuver"]
    both = mv["path_deviation_rms_m"]["met"] and mv["rudder_saturated_pct"]["met"]
    text += (
        "The turning-test fillet with the yaw-rate ramp at "
        f"{mv['overrides']['controller.fillet_rudder_fraction']:g} of the limit (the fraction "
        f"chosen on seeds {seed_list(mv['chosen_on'])}) "
        + ("meets both targets on every held-out seed" if both
           else "does not meet both targets on every held-out seed")
        + " (the figures in the block above).\n\n")
    text += (
        "`turn_design_rudder` (deg) derives the fillet from the course autopilot's own model "
        "instead (`design_turn`): the steady turn of its linear Nomoto model at the design "
        "rudder as radius and rate limit, the rate ramped in slowly enough that the inverse "
        "model `(T r' + r) / K` stays within the limit, the wheel-over half the ramp plus the "
        "command chain's lag (LOS observer, command filter, dead time) before the arc. At "
        "2/3 of the limit its arcs are "
        f"{d['turn_radius_m']:.0f} m (the derived figures in the block above: the linear "
        "model under-states how tightly this ship turns)")
    if "derived-turning" in rows:
        dt = rows["derived-turning"]
        text += (
            "; with the turning tests' curvature instead (`feedforward = \"turning\"`) the "
            f"path deviation RMS is {_range_pct(dt['path_deviation_rms_m'])} m and the rudder "
            f"is at its limit {_range_pct(dt['rudder_saturated_pct'])} % of the run (seeds "
            f"{seed_list(dt['seeds'])}, where it was tried; "
            + " and ".join(f"{w} target {'met' if dt[k]['met'] else 'NOT met'}"
                           for w, k in (("deviation", "path_deviation_rms_m"),
                                        ("saturation", "rudder_saturated_pct")))
            + ")")
    return text + "."


def readme_blocks(doc: Mapping[str, Any]) -> dict[str, str]:
    """Short README paragraphs by study, from the JSON (between ``<!-- claims:NAME -->`` marks)."""
    st = doc["studies"]
    out: dict[str, str] = {}
    if "los" in st:
        s = st["los"]
        d, r, c = (s["path_deviation_rms_m"], s["rudder_saturated_pct"],
                   s["cross_track_steady_rms_m"])
        out["los"] = (
            f"On `{s['scenario']}`, over the held-out seeds {s['seeds'][0]}-"
            f"{s['seeds'][-1]} (its parameters were chosen on seeds "
            f"{seed_list(s['chosen_on'])}), the path deviation RMS is "
            f"{d['min']:.1f}-{d['max']:.1f} m (median {d['median']:.1f} m; target 0.1 L = "
            f"{d['target']:.0f} m: met on {100 * d['met_fraction']:.0f} % of the seeds"
            f"{'' if d['met'] else ', so NOT met'}, worst-seed margin {d['margin']:+.1f} m), "
            f"the rudder is at its limit {r['min']:.1f}-{r['max']:.1f} % of the run (median "
            f"{r['median']:.1f} %; target {r['target']:.0f} %: met on "
            f"{100 * r['met_fraction']:.0f} % of the seeds"
            f"{'' if r['met'] else ', so NOT met'}, worst-seed margin "
            f"{r['margin']:+.1f} points) and the steady cross-track RMS "
            f"{c['min']:.1f}-{c['max']:.1f} m (target {c['target']:.0f} m: met on "
            f"{100 * c['met_fraction']:.0f} % of the seeds).")
        if "design" in s:
            ramp = ("; `fillet_ramp = \"course\"`: the commanded rate of turn built up over "
                    "the run of the test's course curvature rather than its yaw rate"
                    if s.get("fillet_ramp") == "course" else "")
            out["los"] = out["los"].replace(
                " (its parameters were chosen on seeds",
                " with the fillet derived from the ship's turning test at "
                f"{s['design']['fraction']:.3f} of the rudder limit (`maneuver_turn`{ramp}; its "
                "one constant and the other parameters chosen on seeds")
        if "tuned" in s:
            dd, dr = s["tuned"]["path_deviation_rms_m"], s["tuned"]["rudder_saturated_pct"]
            out["los"] += (
                " The tuned fillet it replaced has the rudder at its limit "
                f"{dr['min']:.1f}-{dr['max']:.1f} % of the run (met on "
                f"{100 * dr['met_fraction']:.0f} % of the seeds"
                f"{'' if dr['met'] else ', so NOT met'}) and the path deviation RMS "
                f"{dd['min']:.1f}-{dd['max']:.1f} m on the same seeds.")
        if "maneuver" in s:
            dd, dr = s["maneuver"]["path_deviation_rms_m"], s["maneuver"]["rudder_saturated_pct"]
            out["los"] += (
                " With the ramp of the test's yaw rate instead (`fillet_ramp = \"yaw\"`) at "
                f"{s['maneuver']['design']['fraction']:.3f} of the rudder limit the rudder is at "
                f"its limit {dr['min']:.1f}-"
                f"{dr['max']:.1f} % of the run (met on {100 * dr['met_fraction']:.0f} % of the "
                f"seeds{'' if dr['met'] else ', so NOT met'}) and the path deviation RMS is "
                f"{dd['min']:.1f}-{dd['max']:.1f} m (met on {100 * dd['met_fraction']:.0f} %"
                f"{'' if dd['met'] else ', so NOT met'}).")
        if "derived" in s:
            dd, dr = s["derived"]["path_deviation_rms_m"], s["derived"]["rudder_saturated_pct"]
            out["los"] += (
                " With the fillet derived from the autopilot's own model at 2/3 of the rudder "
                f"limit instead of the turning test, the rudder is at its limit {dr['min']:.1f}-"
                f"{dr['max']:.1f} % of the run (met on {100 * dr['met_fraction']:.0f} % of the "
                f"seeds{'' if dr['met'] else ', so NOT met'}) and the path deviation RMS is "
                f"{dd['min']:.1f}-{dd['max']:.1f} m (met on {100 * dd['met_fraction']:.0f} %"
                + ("" if dd["met"] else "; NOT met: the model's steady radius at that rudder, "
                   f"{s['derived']['turn_radius_m']:.0f} m, cuts the corners") + ").")
        if {"design", "tuned", "maneuver", "derived"} <= set(s):
            out["los-fillet"] = _los_fillet_block(s, st.get("los_tried"))
    if "windup" in st:
        parts = []
        for case, c in st["windup"]["cases"].items():
            v = c["settle_s"]
            parts.append(f"{case}: {v['min']:.0f}-{v['max']:.0f} s against 3 T = "
                         f"{v['target']:.0f} s ({'met' if v['met'] else 'NOT met'})"
                         + (f", peak heel {c['heel_max_deg']['min']:.1f}-"
                            f"{c['heel_max_deg']['max']:.1f} deg against "
                            f"{c['heel_max_deg']['target']:.0f} deg "
                            f"({'met' if c['heel_max_deg']['met'] else 'NOT met'})"
                            if "heel_max_deg" in c else ""))
        out["windup"] = ("After a 40 deg heading step (wind off, no compass bias, seeds "
                         f"{st['windup']['seeds'][0]}-{st['windup']['seeds'][-1]}) the "
                         "heading-pid settles within 1 deg in " + "; ".join(parts) + ".")
    if "waves" in st:
        cuts = st["waves"]["cuts"]
        a = cuts["rudder_rate_steady_rms_deg_s cut, wave filter vs no-wave-states"]
        b = cuts["rudder_rate_rms_deg_s cut, wave filter vs no-wave-states"]
        g = cuts["rudder_rate_steady_rms_deg_s cut, wave filter vs raw-gyro"]
        n = cuts["rudder_rate_steady_rms_deg_s cut, wave filter vs no-wave-states (no sea)"]
        t = st["waves"]["table"]
        o6 = st["waves"]["table"].get("omega0=0.6", {}).get("rudder_rate_steady_rms_deg_s")
        o12 = st["waves"]["table"].get("omega0=1.2", {}).get("rudder_rate_steady_rms_deg_s")
        out["waves"] = (
            "Against the same Kalman filter without wave states (the fair baseline), the wave "
            f"filter cuts the rudder-rate RMS while holding a course by {a['min']:.0f}-"
            f"{a['max']:.0f} % (median {a['median']:.0f} %), and over the whole run, steps "
            f"included, by {b['min']:.0f}-{b['max']:.0f} %; against the raw gyro the steady "
            f"cut is {g['min']:.0f}-{g['max']:.0f} %. Without the sea the steady cut against "
            f"the same baseline is {n['min']:.0f}-{n['max']:.0f} % (n = {n['n']} seeds; what "
            "remains is the filter's smoothing of sensor noise, not wave filtering)"
            + (f"; with the filter's omega0 moved from 0.95 to 0.6 / 1.2 rad/s the steady "
               f"rudder-rate RMS is {o6['median']:.3f} / {o12['median']:.3f} deg/s (n = "
               f"{o6['n']} / {o12['n']} seeds)"
               if o6 and o12 else "") + ". Low-frequency heading error RMS, steady (whole "
            "run, steps included), median over the seeds: " + "; ".join(
                f"{v} {t[v]['heading_error_lf_steady_rms_deg']['median']:.2f} deg "
                f"({t[v]['heading_error_lf_rms_deg']['median']:.2f} deg)"
                for v in WAVE_MAIN if v in t)
            + f" (n = {t['wave-filter']['heading_error_lf_rms_deg']['n']} seeds).")
    if "dp" in st:
        t = st["dp"]["table"]
        rows = []
        for name, row in t.items():
            if name in DP_PRS_ROWS and name not in DP_PRS_MAIN:
                continue
            r95, hd = row["position_error_r95_m"], row["heading_error_rms_deg"]
            miss = [w for w, x in (("r95", r95), ("heading", hd)) if not x["met"]]
            where = f"`{DP_PRS_SCENARIO}`, " if name in DP_PRS_ROWS else ""
            rows.append(f"{where}{name} (n = {r95['n']}): r95 {r95['min']:.2f}-{r95['max']:.2f} m, "
                        f"heading RMS {hd['min']:.2f}-{hd['max']:.2f} deg"
                        + (f" ({' and '.join(miss)} target NOT met)" if miss else ""))
        sens = [r for r in t if r in DP_PRS_ROWS and r not in DP_PRS_MAIN]
        if sens:
            short = [r for r in sens if not (t[r]["position_error_r95_m"]["met"]
                                             and t[r]["heading_error_rms_deg"]["met"])]
            ns = sorted({t[r]["position_error_r95_m"]["n"] for r in sens})
            rows.append(f"of the {len(sens)} sensitivity rows of `{DP_PRS_SCENARIO}` ("
                        f"{'-'.join(map(str, sorted({ns[0], ns[-1]})))} "
                        f"seed{'s' if ns[-1] > 1 else ''} each) "
                        f"{len(sens) - len(short)} meet both targets"
                        + (f", NOT met: {', '.join(short)}" if short else "")
                        + " (docs/claims.md)")
        g = st["dp"].get("blend_gain_deg")
        out["dp"] = (f"`{st['dp']['scenario']}`, {st['dp']['duration_s']:.0f} s runs, seeds "
                     f"{st['dp']['seeds'][0]}-{st['dp']['seeds'][-1]} (targets r95 <= 2 m, "
                     "heading RMS <= 1 deg, true heading): " + "; ".join(rows) + "."
                     + (f" Blending the rate gyro removes {g['min']:.2f}-{g['max']:.2f} deg "
                        "of heading RMS per seed (median "
                        f"{g['median']:.2f} deg) against the compass alone." if g else ""))
    if "turning" in st:
        c = st["turning"]["cases"]
        a, b = c["kvlcc2 starboard"], c["kvlcc2-r0-022 starboard"]
        out["turning"] = (
            f"35 deg starboard turn of `kvlcc2` (R'0 = {a['R0_p']:g}, the ITTC-1978 "
            f"full-scale value): advance {a['advance_L']:.2f} L, tactical diameter "
            f"{a['tactical_diameter_L']:.2f} L; of `kvlcc2-r0-022` (YY2015's printed R'0 = "
            f"{b['R0_p']:g}, all else equal): {b['advance_L']:.2f} L and "
            f"{b['tactical_diameter_L']:.2f} L. R'0 is the only difference: with the lower "
            "full-scale resistance the propeller turns slower at self-propulsion, so the "
            "rudder sees less of its slipstream (speed loss in the turn "
            f"{a['speed_loss']:.2f} vs {b['speed_loss']:.2f}).")
    if "berthing_rti1" in st:
        b = st["berthing_rti1"]
        pos, hd, cl = (b["final_position_error_m"], b["final_heading_error_deg"],
                       b["min_quay_clearance_m"])
        out["berthing-rti1"] = (
            "The real-time iteration proper (`rti_steps = 1`, one QP per sample) on held-out "
            f"seeds {seed_list(b['seeds'])} ({b['machine']['cpu']}): targets met on "
            f"{b['targets_met']} of {len(b['runs'])}, contact in {b['contacts']}; final "
            f"position error {pos['min']:.4f}-{pos['max']:.4f} m (median {pos['median']:.4f} m; "
            f"worst-seed margin {pos['margin']:+.4f} m), heading {hd['min']:.2f}-"
            f"{hd['max']:.2f} deg, least clearance to the quay {cl['min']:+.4f} m.")
    if "requirements" in st:
        out["requirements"] = st["requirements"]["table_markdown"].rstrip("\n")
    if "berthing" in st:
        b = st["berthing"]
        pos, hd = b["final_position_error_m"], b["final_heading_error_deg"]
        out["berthing"] = (
            f"IPOPT on held-out seeds {b['seeds'][0]}-{b['seeds'][-1]} "
            f"({doc['machine']['cpu']}): final position error {pos['min']:.4f}-"
            f"{pos['max']:.4f} m (target 0.06 m, worst-seed margin {pos['margin']:+.4f} m), "
            f"heading {hd['min']:.2f}-{hd['max']:.2f} deg, contact in {b['contacts']} of "
            f"{len(b['runs'])} runs.")
    return out


#: the committed JSON of other study scripts whose figures README blocks carry (rendered by
#: :func:`study_blocks`, checked by ``tests/test_claims.py``), relative to the repository:
#: ``benchmarks/rti_berthing.py`` (the SQP of up to 3 QPs; the guarded real-time scheme on
#: seeds 1-10 and 201-210), ``benchmarks/ipopt_berthing.py`` and
#: ``benchmarks/si_validation.py``
STUDY_JSONS = {"rti": "docs/rti_berthing.json", "guarded": "docs/rti_berthing_guarded.json",
               "realtime": "docs/rti_berthing_realtime.json",
               "guarded_held_out": "docs/rti_berthing_guarded_201_210.json",
               "ipopt": "docs/ipopt_berthing.json", "si": "docs/data/si-validation.json"}


def _berth_row(label: str, runs: Sequence[Mapping[str, Any]], seeds_text: str, work: str,
               cpu: str, machine_text: str) -> str:
    """One row of the berthing table: targets met, the worst seed's margins (target less
    figure, m / deg; the least clearance to the quay, m), work and solve CPU per sample."""
    from benchmarks.berthing_study import TARGETS, targets_met

    met = sum(bool(r["targets_met"]) if "targets_met" in r else targets_met(r["status"], r)
              for r in runs)
    pos = min(runs, key=lambda r: TARGETS["final_position_error_m"]
              - r["final_position_error_m"])
    hdg = min(runs, key=lambda r: TARGETS["final_heading_error_deg"]
              - r["final_heading_error_deg"])
    clr = min(runs, key=lambda r: r["min_quay_clearance_m"])
    stops = sum(int(r["fallback_stop"]) for r in runs)
    return (f"| {label} | {seeds_text} | {met} of {len(runs)}; contact in "
            f"{sum(bool(r['contact']) for r in runs)}, safe stops {stops} | "
            f"{TARGETS['final_position_error_m'] - pos['final_position_error_m']:+.4f} m "
            f"(seed {pos['seed']}) / "
            f"{TARGETS['final_heading_error_deg'] - hdg['final_heading_error_deg']:+.2f} deg "
            f"(seed {hdg['seed']}) / {clr['min_quay_clearance_m']:+.3f} m (seed {clr['seed']})"
            f" | {work} | {cpu} | {machine_text} |")


def chosen_inside(chosen: Any, seeds: Sequence[int]) -> list[int]:
    """The ``seeds`` that some setting was chosen on, by a study JSON's ``chosen_on`` (a
    list of seeds, or lists by setting)."""
    lists = chosen.values() if isinstance(chosen, Mapping) else [chosen]
    return sorted({int(s) for v in lists for s in v} & set(seeds))


def _held_out_text(doc: Mapping[str, Any], seen: Sequence[int] = ()) -> str:
    """The seeds of an ``rti_berthing.py`` JSON, whether any setting was chosen on them and
    whether ``seen`` of them were run before with an earlier scheme."""
    inside = chosen_inside(doc["chosen_on"], doc["seeds"])
    before = sorted(set(seen) & set(doc["seeds"]))
    notes = ([f"`rti_tolerance` chosen on {seed_list(inside)}"] if inside else [])
    notes += ([f"{seed_list(before)} run before with the unguarded real-time scheme"]
              if before else [])
    return f"{seed_list(doc['seeds'])} (" + ("; ".join(notes) or "held out") + ")"


def _rti_machine(*docs: Mapping[str, Any]) -> str:
    """The machine of ``rti_berthing.py`` JSON documents as recorded: CPU, CPU count, runs at
    a time, the 1-min load average at their starts and ends."""
    ms = [d["machine"] for d in docs]
    loads = [v for m in ms for v in (m["load_average_start"][0], m["load_average_end"][0])]
    return (" / ".join(sorted({f"{_cpu_versions(m.get('info')) or m['cpu']}, "
                               f"{m['cpu_count']} CPUs shared, {m['jobs']} at a time"
                               for m in ms}))
            + f", load {_span(loads, 1)}")


def _cpu_versions(info: Mapping[str, Any] | None) -> str:
    """``CPU model (casadi X, IPOPT Y)`` of a :func:`machine_info` record ('' without one:
    the scripts' older JSON recorded neither)."""
    if not info:
        return ""
    v = info.get("versions", {})
    return f"{info['cpu']} (casadi {v.get('casadi')}, IPOPT {v.get('ipopt')})"


def _span(values: Sequence[float], nd: int) -> str:
    """``min-max`` of ``values`` to ``nd`` decimals (one figure when they agree)."""
    lo, hi = f"{min(values):.{nd}f}", f"{max(values):.{nd}f}"
    return lo if lo == hi else f"{lo}-{hi}"


def study_blocks(root: Path = ROOT) -> dict[str, str]:
    """README blocks from the committed JSON of other study scripts (:data:`STUDY_JSONS`).

    ``berthing-schemes``: the berthing NMPC's schemes against the berthing targets, per
    scheme its seeds, the worst seed's margins, the work and solve CPU per warm sample and
    the machine as its script recorded it; ``berthing-summary``: the guarded real-time
    scheme's verdict and the IPOPT solve-time goal's; ``si``: the identified Esso Osaka set
    against the published one on held-out records.
    """
    from benchmarks.berthing_study import TARGETS

    docs = {k: json.loads((root / p).read_text()) for k, p in STUDY_JSONS.items()}
    out: dict[str, str] = {}
    rti, ipopt = docs["rti"], docs["ipopt"]
    guarded = [docs["guarded"], docs["guarded_held_out"]]
    ip_rows = {v: [r for r in ipopt["runs"] if r["variant"] == v] for v in ipopt["variants"]}
    ip_load = [r["load_average_1min"] for r in ipopt["runs"]]
    ip_cpu = _cpu_versions(ipopt.get("machine"))
    ip_machine = ((f"{ip_cpu}, " if ip_cpu else "")
                  + f"{ipopt['cpu_count']} CPUs shared, {ipopt['jobs']} at a time, load "
                  f"{min(ip_load):.1f}-{max(ip_load):.1f}")
    lines = [
        "Targets: final position within "
        f"{TARGETS['final_position_error_m']:g} m, heading within "
        f"{TARGETS['final_heading_error_deg']:g} deg, no contact, no safe stop. Margins: the "
        "target less the worst seed's figure (> 0: met) and the least clearance to the quay. "
        "Work: per warm sample (the cold first solve and re-initialisations left out), median "
        "over the run, range over the seeds; solve CPU: the solving thread, ms, range over the "
        "seeds of each run's median and p95 (machine figures, with the CPU, the CPU count, "
        "the load and, where the script recorded them, the library versions).", "",
        "| scheme | seeds | targets met | worst-seed margin: position / heading / clearance "
        "| work per warm sample | solve CPU median; p95 (ms) | machine |",
        "|---|---|---|---|---|---|---|"]
    for v, rows in ip_rows.items():
        over = ipopt["variants"][v]
        label = ("IPOPT, `compiled = true` (`ipopt_berthing.py`, variant `" + v + "`"
                 + "".join(f"; `{k.split('.', 1)[1]} = {val}`" for k, val in over.items())
                 + ")")
        lines.append(_berth_row(
            label, rows, f"{seed_list(ipopt['seeds'])} (held out; variants chosen on "
            f"{seed_list(ipopt['chosen_on'])})" if ipopt.get("held_out")
            else seed_list(ipopt["seeds"]),
            f"iterations {_span([r['iterations_median'] for r in rows], 1)} (cap "
            f"{rows[0]['max_iter']}); inexact plans used "
            f"{_span([r['inexact_solves_accepted'] for r in rows], 0)} per run",
            f"{_span([r['solve_cpu_ms_warm_median'] for r in rows], 1)}; "
            f"{_span([r['solve_cpu_ms_warm_p95'] for r in rows], 1)}", ip_machine))
    lines.append(_berth_row(
        f"SQP, up to {rti['rti_steps']} QPs per sample beyond `rti_tolerance = "
        f"{rti['rti_tolerance']:g}` (`solver = \"rti\"`, the scenario's `rti_*` keys; "
        "`rti_berthing.py`)", rti["runs"], _held_out_text(rti),
        f"QPs {_span([r['qps_per_sample_median'] for r in rti['runs']], 0)} (mean "
        f"{_span([r['qps_per_sample_mean'] for r in rti['runs']], 2)})",
        f"{_span([r['solve_cpu_ms_warm_median'] for r in rti['runs']], 2)}; not recorded",
        _rti_machine(rti)))
    seen = docs["realtime"]["seeds"]  # the unguarded real-time scheme's scored seeds
    for g in guarded:
        lines.append(_berth_row(
            "guarded real-time (`GUARDED_REALTIME`; `rti_berthing.py ... "
            "--reject-early-stopped`)", g["runs"], _held_out_text(g, seen),
            f"QPs {_span([r['qps_per_sample_median'] for r in g['runs']], 0)} (mean "
            f"{_span([r['qps_per_sample_mean'] for r in g['runs']], 2)})",
            f"{_span([r['solve_cpu_ms_warm_median'] for r in g['runs']], 2)}; "
            f"{_span([r['solve_cpu_ms_warm_p95'] for r in g['runs']], 2)}", _rti_machine(g)))
    out["berthing-schemes"] = "\n".join(lines)

    from benchmarks.berthing_study import targets_met

    goal = 2.0  # ms: the median solve goal of the real-time schemes (rti_berthing.py)

    def verdict(g: Mapping[str, Any]) -> str:
        runs = g["runs"]
        worst = min(runs, key=lambda r: TARGETS["final_position_error_m"]
                    - r["final_position_error_m"])
        slow = max(runs, key=lambda r: r["solve_cpu_ms_warm_median"])
        return (f"the targets on {sum(targets_met(r['status'], r) for r in runs)} of "
                f"{len(runs)}, contact in {sum(bool(r['contact']) for r in runs)}, safe stops "
                f"{sum(int(r['fallback_stop']) for r in runs)}, worst-seed position margin "
                f"{TARGETS['final_position_error_m'] - worst['final_position_error_m']:+.4f} m "
                f"(seed {worst['seed']}), median warm solve CPU at most "
                f"{slow['solve_cpu_ms_warm_median']:.2f} ms (seed {slow['seed']}; goal "
                f"{goal:g} ms, met on {sum(r['solve_cpu_ms_warm_median'] <= goal for r in runs)}"
                f" of {len(runs)})")

    held = [g for g in guarded if not chosen_inside(g["chosen_on"], g["seeds"])
            and not set(seen) & set(g["seeds"])]
    other = [g for g in guarded if g not in held]
    p95 = [r["solve_cpu_ms_warm_p95"] for rows in ip_rows.values() for r in rows]
    ip_goal = 20.0  # ms: the p95 solve goal of IPOPT (ipopt_berthing.py)
    parts = [f"on the held-out seeds {seed_list(g['seeds'])} (no setting chosen on them, "
             f"never run before) the guarded real-time scheme meets {verdict(g)}"
             for g in held]
    parts += [f"on seeds {_held_out_text(g, seen)} it meets {verdict(g)}" for g in other]
    out["berthing-summary"] = (
        "; ".join(parts)[:1].upper() + "; ".join(parts)[1:]
        + f" ({_rti_machine(*guarded)}). IPOPT's warm solve CPU p95 is "
        f"{_span(p95, 1)} ms over its variants and seeds: its real-time goal of at most "
        f"{ip_goal:g} ms is "
        + ("met." if max(p95) <= ip_goal else "NOT met."))

    si = docs["si"]
    a, b = si["regimes"]["all"], si["regimes"]["berthing"]
    out["si"] = (
        f"the identified set `{si['ship']}` has {a['ratio_of_sums']:.2f} x the published "
        f"set's summed validation error over {a['windows']} windows of its validation records "
        f"(median per-window ratio {a['median_ratio']:.2f}, {a['windows_worse']} windows "
        f"worse); berthing {b['ratio_of_sums']:.2f} x over {b['windows']} overlapping windows "
        f"(target {si['berthing_target']:g} x: "
        + ("met" if b["ratio_of_sums"] <= si["berthing_target"] else "NOT met")
        + f"; {si['cpu']}); per regime and per window in `docs/system_identification.md`")
    return out


def update_readme(path: Path, blocks: Mapping[str, str]) -> None:
    """Replace the text between ``<!-- claims:NAME -->`` and ``<!-- /claims:NAME -->``."""
    if not path.is_file():
        return
    text = path.read_text()
    for name, body in blocks.items():
        a, b = f"<!-- claims:{name} -->", f"<!-- /claims:{name} -->"
        if a in text and b in text:
            i, j = text.index(a) + len(a), text.index(b)
            ind = text[text.rfind("\n", 0, i - len(a)) + 1:i - len(a)]
            text = text[:i] + "\n" + ind + body + "\n" + ind + text[j:]
    path.write_text(text)


def _cpu_s() -> float:
    """CPU seconds of this process and of its finished worker processes."""
    me, kids = (resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def parse_seeds(text: str) -> list[int]:
    """``"101-110"`` or ``"1,2,5"`` -> list of seeds."""
    out: list[int] = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            out.extend(range(int(a), int(b) + 1))
        else:
            out.append(int(part))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--studies", nargs="*", default=list(STUDIES))
    ap.add_argument("--seeds", default=SCORED_SEEDS)
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--los-rows", default="scenario,tuned,maneuver,derived",
                    help="rows of the los study: scenario and any of tuned, maneuver, "
                    "derived")
    ap.add_argument("--dp-duration", type=float, default=3600.0, help="s, DP run length")
    ap.add_argument("--dp-few", type=int, default=DP_FEW,
                    help="seeds of the DP sensitivity rows (the first of --seeds)")
    ap.add_argument("--dp-prs-few", type=int, default=DP_PRS_FEW,
                    help="seeds of the position-reference sensitivity rows")
    ap.add_argument("--dp-part", choices=("all", "main", "sensitivity", "posrefs"),
                    default="all",
                    help="DP rows to run (pieces combine through --merge)")
    ap.add_argument("--readme", default=str(ROOT / "README.md"),
                    help="README whose claims blocks are rewritten ('' : none)")
    ap.add_argument("--merge", nargs="*", default=[],
                    help="claims JSON files of other invocations whose studies to take over")
    ap.add_argument("--runs-cache", default="",
                    help="JSON-lines file of finished runs: resume an interrupted invocation")
    ap.add_argument("--cached-only", action="store_true",
                    help="summarise the runs in --runs-cache, run nothing")
    ap.add_argument("--json", default=str(ROOT / "docs" / "claims.json"))
    ap.add_argument("--md", default=str(ROOT / "docs" / "claims.md"))
    ap.add_argument("--render-only", action="store_true",
                    help="rewrite --md and the README blocks from the committed --json and "
                    "the other studies' JSON (STUDY_JSONS); run nothing, write no JSON")
    a = ap.parse_args(argv)
    if a.render_only:
        doc = json.loads(Path(a.json).read_text())
        Path(a.md).write_text(render(doc))
        if a.readme:
            update_readme(Path(a.readme), {**readme_blocks(doc), **study_blocks()})
        return 0
    global RUNS_CACHE, CACHED_ONLY, LOS_ROWS
    LOS_ROWS = tuple(r for r in a.los_rows.split(",") if r)
    RUNS_CACHE = Path(a.runs_cache) if a.runs_cache else None
    CACHED_ONLY = bool(a.cached_only)
    seeds = parse_seeds(a.seeds)
    path = Path(a.json)
    doc = json.loads(path.read_text()) if path.is_file() else {"studies": {}}
    doc = copy.deepcopy(doc)
    doc["machine"] = machine()
    for other in a.merge:
        for name, study in json.loads(Path(other).read_text())["studies"].items():
            mine = doc["studies"].get(name)
            if name == "dp" and mine and mine.get("scenario") == study.get("scenario") \
                    and mine.get("duration_s") == study.get("duration_s"):
                # DP rows run in pieces: the runs of both, the other's replacing equal keys
                theirs = {(r["row"], r["seed"]) for r in study["runs"]}
                study = {**study, "runs": [r for r in mine["runs"]
                                           if (r["row"], r["seed"]) not in theirs]
                         + study["runs"]}
            doc["studies"][name] = study
    if "dp" in doc["studies"] and doc["studies"]["dp"].get("scenario") == DP_SCENARIO:
        d = doc["studies"]["dp"]
        doc["studies"]["dp"] = {**d, **dp_summary(d["runs"], d["duration_s"])}
    if "waves" in doc["studies"]:   # summaries are recomputed from the stored runs
        doc["studies"]["waves"] = {**doc["studies"]["waves"],
                                   **waves_summary(doc["studies"]["waves"]["runs"])}
    path.write_text(json.dumps(doc, indent=1) + "\n")
    Path(a.md).write_text(render(doc))
    if a.readme:
        update_readme(Path(a.readme), {**readme_blocks(doc), **study_blocks()})
    for name in a.studies:
        if name not in STUDIES:
            ap.error(f"unknown study {name!r}; known: {', '.join(STUDIES)}")
        fn = STUDIES[name]
        wall, cpu = time.perf_counter(), _cpu_s()
        res = (study_dp(seeds, a.jobs, a.dp_duration, a.dp_few, a.dp_part, a.dp_prs_few)
               if name == "dp"
               else fn(seeds, a.jobs))
        doc["studies"][name] = {**res, "machine": doc["machine"]}
        path.write_text(json.dumps(doc, indent=1) + "\n")
        Path(a.md).write_text(render(doc))
        if a.readme:
            update_readme(Path(a.readme), {**readme_blocks(doc), **study_blocks()})
        runs = len(res.get("runs", ())) or sum(
            len(r["runs"]) for r in res.get("rows", {}).values()) or sum(
            c["settle_s"]["n"] for c in res.get("cases", {}).values() if "settle_s" in c)
        print(f"{name}: done, {runs} runs in {time.perf_counter() - wall:.0f} s wall, "
              f"{_cpu_s() - cpu:.0f} s CPU on {a.jobs} process(es)", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
