"""The collision-avoidance study: every figure of ``docs/colav_results.md`` comes from here.

Parts (``--parts``, default all):

- ``imazu``: the 22 ``kvlcc2-imazu-NN`` situations with SB-MPC and VO (``[colav] type``),
  the own ship's multi-target tracker on AIS (the scenarios' ``[sensors.ais]``
  defaults), the targets KVLCC2 MMG ships going straight;
- ``fidelity``: the same 22 with SB-MPC (a) predicting with the full MMG
  (``colav.model = "plant"``) instead of K-T, (b) on a first-order Nomoto own ship
  (K, T of the KVLCC2 from ``wb.nomoto`` at the autopilot bandwidth) instead of the MMG;
- ``random``: ``kvlcc2-random-traffic`` with SB-MPC, AIS position noise and message
  loss, seeds ``1..N`` (five targets each: 5 N encounters; N = 41 by default);
- ``reciprocal``: a head-on and a crossing where the target runs its own SB-MPC on
  truth tracks of the other ships, and a head-on target that turns to port.

Run settings common to every run (stated in the results): tick 0.5 s and path
follower 2 Hz (the scenarios have 0.1 s and 10 Hz; chosen for the cost of 140 runs,
compared on Imazu case 1 in ``docs/colav_results.md``); the scenarios' own ALOS
adaptation gain (``gamma = 2e-6``, ``docs/colav.md``); the Imazu route ends 17 km
north (the scenarios' straight route through the common point, shortened so that the
own ship can arrive within the 2400 s run and the time lost is measured). Parameters of
the layers are their defaults (chosen in ``controllers/colav`` from the algorithm's
sources and the KVLCC2's manoeuvring data); nothing here was tuned on the situations or
the scored seeds (no tuning seeds were needed: no parameter was chosen here).

Writes ``<out>/colav_results.md``, ``<out>/colav_results.json`` (seeds, library
versions, CPU, every figure), ``<out>/img/colav_*.png`` and the ``<!-- colav:KEY -->``
blocks of ``<out>/colav.md`` (:func:`page_blocks`, from the JSON's summary only;
``--render`` rewrites them from the committed JSON without running anything); with
``--readme`` also the ``<!-- colav:results -->`` block of that README.

Usage: ``python benchmarks/colav_study.py [--parts imazu,fidelity] [--workers 2]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

import workbench as wb

NM = 1852.0
C = 11959.8  # m, the common point of the Imazu scenarios
CASES = list(range(1, 23))
COMMON = {"scenario.tick": 0.5, "controller.rate_hz": 2.0,
          "metrics.sets": ["basic"]}
#: runs that need only distances, paths and rudder (no COLREG scoring, no rerun without
#: traffic for the time lost): the fidelity comparison and random traffic
LIGHT = {"metrics.sets": ["basic"]}
IMAZU_ROUTE = [[0.0, 0.0], [C, 0.0], [17000.0, 0.0]]
RULES = ("colreg_rule8", "colreg_rule13", "colreg_rule14", "colreg_rule15", "colreg_rule16",
         "colreg_rule17")
KEYS = ("collision", "min_distance_m", "min_distance_L", "time_in_domain_s",
        "tcpa_at_manoeuvre_s", "max_course_change_deg", "route_deviation_max_m",
        "time_lost_s", "colreg_compliant", *RULES)


def imazu_overrides(algo: str, model: str = "nomoto") -> dict[str, Any]:
    """Overrides of one Imazu run (module docstring)."""
    return {**COMMON, "reference.waypoints": IMAZU_ROUTE, "colav.type": algo,
            **({"colav.model": model} if algo == "sbmpc" else {})}


def nomoto_ship(path: Path) -> Path:
    """A first-order Nomoto ship TOML of the KVLCC2 (K, T at the autopilot's wn)."""
    kv = wb.load_ship("kvlcc2")
    U = 7.9732
    K, T = wb.nomoto(kv, speed=U).first_order(0.05)
    L = float(kv.length)
    text = f"""[ship]
name = "kvlcc2-nomoto1"
model = "nomoto1"
family = "nomoto"
description = "KVLCC2 first-order Nomoto model at 7.9732 m/s (wb.nomoto, first_order(0.05))"

[provenance]
paper = "fitted to the KVLCC2 MMG of this workbench by benchmarks/colav_study.py"

[parameters]
L = {L!r}
B = {float(kv.beam)!r}
U0 = {U!r}
K_prime = {K * L / U!r}
T_prime = {T * U / L!r}
delta_max = {float(kv.rudder_limit)!r}
delta_rate = {math.radians(2.32)!r}
"""
    path.write_text(text)
    return path


def head_on_sides(res: Any) -> dict[str, str]:
    """For every target head-on at the start (plants.colreg.assess on the initial geometry,
    the watch range lifted to the start distances), the side it passes at the closest
    approach: "port" (Rule 14) or "starboard" (a failure)."""
    from plants.colreg import ColregThresholds, ShipState, Situation, assess

    log = res.log
    t = log.time
    x, y, psi = log.state("x"), log.state("y"), log.state("psi")
    vn, ve = np.gradient(x, t), np.gradient(y, t)
    th = ColregThresholds(assessment_range_m=50e3)
    me = ShipState(float(x[0]), float(y[0]), float(psi[0]), float(math.hypot(vn[0], ve[0])))
    out = {}
    names = sorted({n.split(".")[1] for n in log.names() if n.startswith("traffic.")})
    for name in names:
        tx, ty = log.series(f"traffic.{name}.x"), log.series(f"traffic.{name}.y")
        other = ShipState(float(tx[0]), float(ty[0]),
                          float(log.series(f"traffic.{name}.cog")[0]),
                          float(log.series(f"traffic.{name}.sog")[0]))
        if assess(me, other, th).situation is not Situation.HEAD_ON:
            continue
        k = int(np.argmin(np.hypot(tx - x, ty - y)))
        side = -(tx[k] - x[k]) * math.sin(psi[k]) + (ty[k] - y[k]) * math.cos(psi[k])
        out[name] = "starboard" if side > 0 else "port"
    return out


def summarise(res: Any, keep_path: bool = True) -> dict[str, Any]:
    """The figures of one run (and its path every 10 s for the figures)."""
    m = {**dict(res.metrics), **getattr(res, "metrics_study", {})}
    log = res.log
    t = log.time
    names = sorted({n.split(".")[1] for n in log.names() if n.startswith("traffic.")})
    if "min_distance_m" not in m:  # a light run (no colav set): distances from the log
        x, y = log.state("x"), log.state("y")
        L = float(res.plant.length) if hasattr(res, "plant") else 320.0
        for n in names:
            d = np.hypot(log.series(f"traffic.{n}.x") - x, log.series(f"traffic.{n}.y") - y)
            m[f"min_distance_m.{n}"] = float(d.min())
        m["min_distance_m"] = min(v for k, v in m.items() if k.startswith("min_distance_m."))
        m["min_distance_L"] = m["min_distance_m"] / L
        # centres further apart than one length: the hulls (half-lengths L/2) cannot touch
        m["collision"] = math.nan if m["min_distance_m"] < L else False
    out: dict[str, Any] = {}
    for k in KEYS:
        v = m.get(k, math.nan)
        out[k] = bool(v) if isinstance(v, bool | np.bool_) else float(v)
    delta = log.series("act.delta")
    out["rudder_rms_deg"] = float(np.degrees(np.sqrt(np.mean(delta ** 2))))
    out["rudder_travel_deg"] = float(np.degrees(np.sum(np.abs(np.diff(delta)))))
    out["head_on_sides"] = head_on_sides(res)
    out["stbd_to_stbd"] = sum(v == "starboard" for v in out["head_on_sides"].values())
    out["targets"] = {k.split(".", 1)[1]: float(v) for k, v in m.items()
                      if k.startswith("min_distance_m.")}
    if keep_path:
        s = slice(0, len(t), max(1, int(round(10.0 / (t[1] - t[0])))))
        out["path"] = {"t": t[s].tolist(), "x": log.state("x")[s].tolist(),
                       "y": log.state("y")[s].tolist(), "delta": delta[s].tolist()}
        out["path"]["targets"] = {n: [log.series(f"traffic.{n}.x")[s].tolist(),
                                      log.series(f"traffic.{n}.y")[s].tolist()] for n in names}
    return out


def encounter_figures(res: Any, plant: Any, route: Any, arrival: float | None) -> dict:
    """The ``colav`` metric set's figures of a run (its pure core on the run's log), with
    the arrival time of the run without traffic computed once for all runs that share it."""
    from workbench.sim.metrics.colav import ShipTrack, encounter_metrics

    log = res.log
    t = log.time
    x, y, psi = log.state("x"), log.state("y"), log.state("psi")
    vn, ve = np.gradient(x, t), np.gradient(y, t)
    own = ShipTrack("own", t, x, y, psi, np.hypot(vn, ve), np.arctan2(ve, vn),
                    float(plant.length), float(plant.beam),
                    plant.outline() if hasattr(plant, "outline") else None)
    names = sorted({n.split(".")[1] for n in log.names() if n.startswith("traffic.")})
    info = {tg["name"]: tg for tg in res.traffic} if hasattr(res, "traffic") else {}
    tgs = []
    for n in names:
        L = float(info.get(n, {}).get("length", plant.length))
        B = float(info.get(n, {}).get("beam", plant.beam))
        tgs.append(ShipTrack(n, t, *(log.series(f"traffic.{n}.{k}")
                                     for k in ("x", "y", "psi", "sog", "cog")), L, B))
    return dict(encounter_metrics(own, tgs, None if route is None else np.asarray(route),
                                  arrival))


def baseline_arrival(scenario: str, overrides: dict[str, Any], plant: str | None) -> float:
    """Arrival time (s) of the run without traffic (the fair baseline of the time lost)."""
    from workbench.sim.metrics.colav import arrival_time

    sc = wb.load_scenario(scenario).with_overrides({**overrides, "metrics.sets": ["basic"]})
    kw = {"plant": wb.load_ship(plant)} if plant else {}
    res = wb.run(sc, traffic=[], **kw)
    log = res.log
    return arrival_time(log.time, log.state("x"), log.state("y"),
                        np.asarray(overrides["reference.waypoints"]))


def job(spec: dict[str, Any]) -> dict[str, Any]:
    """One run of the study (picklable for the process pool)."""
    sc = wb.load_scenario(spec["scenario"]).with_overrides(spec["overrides"])
    kw: dict[str, Any] = {}
    if spec.get("plant"):
        kw["plant"] = wb.load_ship(spec["plant"])
    if spec.get("seed") is not None:
        kw["seed"] = spec["seed"]
    if spec.get("traffic") is not None:
        kw["traffic"] = spec["traffic"]
    res = wb.run(sc, **kw)
    if res.status != "ok":
        raise RuntimeError(f"{spec['part']} {spec['label']} {spec['case']}: {res.message}")
    plant = kw.get("plant") or wb.load_ship(sc.data["ship"]["name"])
    res.metrics_study = encounter_figures(res, plant, spec.get("route"), spec.get("arrival"))
    out = summarise(res, keep_path=spec.get("path", True))
    out.update({k: spec[k] for k in ("part", "label", "case") if k in spec})
    out["seed"] = spec.get("seed")
    return out


def specs(parts: list[str], n_random: int, ship_dir: Path,
          first_random: int = 1) -> list[dict[str, Any]]:
    """Every run of the parts asked for."""
    out: list[dict[str, Any]] = []
    if "imazu" in parts:
        for algo in ("sbmpc", "vo"):
            for c in CASES:
                out.append({"part": "imazu", "label": algo, "case": c,
                            "scenario": f"kvlcc2-imazu-{c:02d}",
                            "overrides": imazu_overrides(algo)})
    if "fidelity" in parts:
        kt = str(nomoto_ship(ship_dir / "kvlcc2-nomoto1.toml"))
        for c in CASES:
            out.append({"part": "fidelity", "label": "mmg-predictor", "case": c,
                        "scenario": f"kvlcc2-imazu-{c:02d}",
                        "overrides": {**imazu_overrides("sbmpc", "plant"), **LIGHT}})
            out.append({"part": "fidelity", "label": "kt-plant", "case": c,
                        "scenario": f"kvlcc2-imazu-{c:02d}", "plant": kt,
                        "overrides": {**imazu_overrides("sbmpc"), **LIGHT,
                                      "colav.speed_factors": [1.0]}})
    if "random" in parts:
        for s in range(first_random, n_random + 1):
            out.append({"part": "random", "label": "sbmpc", "case": s, "seed": s,
                        "scenario": "kvlcc2-random-traffic", "path": False,
                        "overrides": {**COMMON, **LIGHT, "colav.type": "sbmpc",
                                      "traffic_random.count": 5,
                                      "sensors.ais.loss_probability": 0.3,
                                      "sensors.ais.position_noise": 10.0}})
    if "reciprocal" in parts:
        out.extend(reciprocal_specs())
    if "tick" in parts:  # the scenarios' own tick and rate against the study's 0.5 s, 2 Hz
        out.append({"part": "tick", "label": "sbmpc tick 0.1 s, 10 Hz", "case": 1,
                    "scenario": "kvlcc2-imazu-01",
                    "overrides": {**imazu_overrides("sbmpc"), "scenario.tick": 0.1,
                                  "controller.rate_hz": 10.0}})
    arrivals: dict[Any, float] = {}
    for sp in out:
        if sp["part"] == "random":
            sp["route"] = [[0.0, 0.0], [24000.0, 0.0]]  # not reached in 1800 s: no time lost
            continue
        sp["route"] = sp["overrides"]["reference.waypoints"]
        key = sp.get("plant")
        if key not in arrivals:
            arrivals[key] = baseline_arrival("kvlcc2-imazu-01", sp["overrides"], key)
        sp["arrival"] = arrivals[key]
    return out


def reciprocal_specs() -> list[dict[str, Any]]:
    """Both ships acting (each target its own SB-MPC on truth tracks) and a rule breaker."""
    U = 7.9732
    T = 1500.0
    route = [[0.0, 0.0], [C, 0.0], [17000.0, 0.0]]

    def acting(heading_deg: float) -> dict[str, Any]:
        c = math.radians(heading_deg)
        x0, y0 = C - U * T * math.cos(c), -U * T * math.sin(c)
        end = [C + 8000.0 * math.cos(c), 8000.0 * math.sin(c)]
        return {"name": "target-1", "ship": "kvlcc2", "x": x0, "y": y0,
                "heading": heading_deg % 360.0, "speed": U, "waypoints": [[C, 0.0], end],
                "controller": {"type": "los", "rate_hz": 2.0, "guidance": "alos", "gamma": 1e-6,
                               "lookahead": 700.0, "radius": 800.0, "wn": 0.05,
                               "zeta": 1.0},
                "colav": {"type": "sbmpc"}}

    port_turner = {"name": "target-1", "ship": "kvlcc2", "x": 2 * C, "y": 0.0,
                   "heading": 180.0, "speed": U,
                   "waypoints": [[2 * C - U * 700.0, 0.0], [2 * C - U * 700.0 - 6000.0,
                                                            4000.0]]}
    out = []
    for label, tg in (("head-on, both SB-MPC", acting(180.0)),
                      ("crossing, both SB-MPC", acting(270.0)),
                      ("head-on, target turns to port", port_turner)):
        out.append({"part": "reciprocal", "label": label, "case": label,
                    "scenario": "kvlcc2-imazu-01", "traffic": [tg],
                    "overrides": {**COMMON, "reference.waypoints": route,
                                  "colav.type": "sbmpc"}})
    return out


# ----------------------------------------------------------------------------- report
def fmt(v: Any, nd: int = 0) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{nd}f}"


def rule_cell(r: dict[str, Any]) -> str:
    bad = [k.replace("colreg_rule", "") for k in RULES
           if isinstance(r.get(k), bool) and not r[k]]
    return "all kept" if not bad else "breaks " + ", ".join(bad)


def lost_cell(v: float, slack: float | None) -> str:
    """Time lost, s; a run that has not arrived lost more than the slack of the run."""
    if math.isfinite(v):
        return f"{v:.0f}"
    return f"> {slack:.0f} (not arrived)" if slack is not None else "-"


def imazu_table(rows: list[dict[str, Any]], slack: float | None = None) -> list[str]:
    out = ["| case | collision | min distance m | min distance L | >= 0.5 NM | time in domain s "
           "| COLREG | head-on stbd-stbd | TCPA first action s | max course change deg "
           "| route deviation m | time lost s |", "|" + "---|" * 12]
    for r in sorted(rows, key=lambda r: r["case"]):
        out.append(f"| {r['case']} | {fmt(r['collision'])} | {fmt(r['min_distance_m'])} | "
                   f"{fmt(r['min_distance_L'], 2)} | "
                   f"{'yes' if r['min_distance_m'] >= 0.5 * NM else '**no**'} | "
                   f"{fmt(r['time_in_domain_s'])} | {rule_cell(r)} | {r['stbd_to_stbd']} | "
                   f"{fmt(r['tcpa_at_manoeuvre_s'])} | {fmt(r['max_course_change_deg'])} | "
                   f"{fmt(r['route_deviation_max_m'])} | "
                   f"{lost_cell(r['time_lost_s'], slack)} |")
    return out


def verdict(rows: list[dict[str, Any]]) -> dict[str, Any]:
    d = [r["min_distance_m"] for r in rows]
    lost = [r["time_lost_s"] for r in rows if math.isfinite(r["time_lost_s"])]
    return {"runs": len(rows), "collisions": sum(bool(r["collision"]) for r in rows),
            "domain_violations": sum(r["time_in_domain_s"] > 0 for r in rows),
            "below_half_nm": [r["case"] for r in rows if r["min_distance_m"] < 0.5 * NM],
            "stbd_to_stbd": sum(r["stbd_to_stbd"] for r in rows),
            "min_distance_m": min(d) if d else math.nan,
            "min_distance_case": min(rows, key=lambda r: r["min_distance_m"])["case"]
            if rows else None,
            "colreg_compliant": sum(r["colreg_compliant"] is True for r in rows),
            "rules": {k.replace("colreg_rule", ""): [
                sum(r.get(k) is True for r in rows),
                sum(isinstance(r.get(k), bool) for r in rows)] for k in RULES},
            "arrived": len(lost),
            "time_lost_median_s": float(np.median(lost)) if lost else math.nan}


def path_difference(a: dict[str, Any], b: dict[str, Any]) -> float:
    """Largest distance between two own-ship paths at the same times, m."""
    n = min(len(a["path"]["x"]), len(b["path"]["x"]))
    return float(np.max(np.hypot(np.subtract(a["path"]["x"][:n], b["path"]["x"][:n]),
                                 np.subtract(a["path"]["y"][:n], b["path"]["y"][:n]))))


def figures(res: dict[str, list[dict[str, Any]]], img: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    made = []
    im = res.get("imazu", [])
    if im:
        fig, axs = plt.subplots(4, 6, figsize=(18, 12))
        for ax in axs.ravel():
            ax.set_visible(False)
        for r in im:
            if r["label"] != "sbmpc":
                continue
            ax = axs.ravel()[r["case"] - 1]
            ax.set_visible(True)
            p = r["path"]
            ax.plot(p["y"], p["x"], "k-", lw=1.2, label="own (SB-MPC)")
            vo = next((q for q in im if q["label"] == "vo" and q["case"] == r["case"]), None)
            if vo:
                ax.plot(vo["path"]["y"], vo["path"]["x"], "b--", lw=0.8, label="own (VO)")
            for _n, (tx, ty) in p["targets"].items():
                ax.plot(ty, tx, "r-", lw=0.8)
            ax.set_title(f"case {r['case']}: {r['min_distance_m']:.0f} m")
            ax.set_aspect("equal")
            ax.tick_params(labelsize=6)
        axs.ravel()[0].legend(fontsize=6)
        fig.suptitle("Imazu situations: own ship (SB-MPC black, VO blue) and targets "
                     "(red); east (m) across, north (m) up")
        fig.tight_layout()
        fig.savefig(img / "colav_imazu_paths.png", dpi=80)
        plt.close(fig)
        made.append("colav_imazu_paths.png")
    rnd = res.get("random", [])
    if rnd:
        d = np.array([v for r in rnd for v in r["targets"].values()])
        fig, ax = plt.subplots(figsize=(7, 4))
        ax.hist(d / NM, bins=30)
        ax.axvline(0.5, color="r", ls="--", label="0.5 NM")
        ax.set_xlabel("minimum distance per encounter, NM")
        ax.set_ylabel("encounters")
        ax.set_title(f"Random traffic, SB-MPC, AIS loss: {d.size} encounters")
        ax.legend()
        fig.tight_layout()
        fig.savefig(img / "colav_random_min_distance.png", dpi=90)
        plt.close(fig)
        made.append("colav_random_min_distance.png")
    fid = res.get("fidelity", [])
    base = {r["case"]: r for r in im if r["label"] == "sbmpc"}
    if fid and base:
        fig, axs = plt.subplots(1, 2, figsize=(12, 4))
        for lab, mk in (("mmg-predictor", "o"), ("kt-plant", "s")):
            rows = sorted((r for r in fid if r["label"] == lab and r["case"] in base),
                          key=lambda r: r["case"])
            cs = [r["case"] for r in rows]
            axs[0].plot(cs, [r["min_distance_m"] - base[r["case"]]["min_distance_m"]
                             for r in rows], mk, label=lab)
            axs[1].plot(cs, [path_difference(r, base[r["case"]]) for r in rows], mk,
                        label=lab)
        axs[0].set_ylabel("min distance minus reference run, m")
        axs[1].set_ylabel("largest path difference to reference run, m")
        for ax in axs:
            ax.set_xlabel("Imazu case")
            ax.axhline(0.0, color="k", lw=0.5)
            ax.legend()
        fig.suptitle("Model fidelity: reference = MMG own ship, SB-MPC predicting with K-T")
        fig.tight_layout()
        fig.savefig(img / "colav_fidelity.png", dpi=90)
        plt.close(fig)
        made.append("colav_fidelity.png")
    return made


def versions() -> dict[str, str]:
    import importlib.metadata as md

    out = {"python": sys.version.split()[0]}
    for p in ("numpy", "scipy", "casadi", "shapely", "pyais", "matplotlib"):
        try:
            out[p] = md.version(p)
        except md.PackageNotFoundError:
            out[p] = "absent"
    return out


def cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def sides_from_path(r: dict[str, Any]) -> dict[str, str]:
    """:func:`head_on_sides` from a stored path (10 s samples): the same test, for runs
    stored by an earlier version of the study."""
    from plants.colreg import ColregThresholds, ShipState, Situation, assess

    p = r["path"]
    t, x, y = (np.asarray(p[k], dtype=float) for k in ("t", "x", "y"))
    th = ColregThresholds(assessment_range_m=50e3)
    psi = np.arctan2(np.gradient(y, t), np.gradient(x, t))
    me = ShipState(float(x[0]), float(y[0]), float(psi[0]),
                   float(math.hypot(x[1] - x[0], y[1] - y[0]) / (t[1] - t[0])))
    out = {}
    for name, (tx, ty) in p["targets"].items():
        tx, ty = np.asarray(tx), np.asarray(ty)
        other = ShipState(float(tx[0]), float(ty[0]), math.atan2(ty[1] - ty[0], tx[1] - tx[0]),
                          float(math.hypot(tx[1] - tx[0], ty[1] - ty[0]) / (t[1] - t[0])))
        if assess(me, other, th).situation is not Situation.HEAD_ON:
            continue
        k = int(np.argmin(np.hypot(tx - x, ty - y)))
        side = -(tx[k] - x[k]) * math.sin(psi[k]) + (ty[k] - y[k]) * math.cos(psi[k])
        out[name] = "starboard" if side > 0 else "port"
    return out


def report(res: dict[str, list[dict[str, Any]]], out: Path, n_random: int,
           readme: Path | None = None, previous: dict[str, Any] | None = None) -> None:
    for rows in res.values():
        for r in rows:
            if "path" in r:
                r["head_on_sides"] = sides_from_path(r)
                r["stbd_to_stbd"] = sum(v == "starboard" for v in r["head_on_sides"].values())
    img = out / "img"
    img.mkdir(parents=True, exist_ok=True)
    made = figures(res, img)
    summary: dict[str, Any] = {"settings": {**COMMON, "imazu_route": IMAZU_ROUTE,
                                            "random_seeds": [1, n_random],
                                            "random_ais": {"loss_probability": 0.3,
                                                           "position_noise_m": 10.0}},
                               "versions": versions(), "cpu": cpu(), "figures": made}
    L: list[str] = ["# Collision-avoidance results", "",
                    "Written by `benchmarks/colav_study.py` (do not edit by hand). Settings: "
                    "tick 0.5 s, path follower 2 Hz, the scenarios' ALOS adaptation gain 2e-6, "
                    "layer defaults of `controllers/colav` "
                    "(none tuned on these situations or seeds), own ship KVLCC2 MMG with its "
                    "multi-target tracker on AIS, targets KVLCC2 MMG ships going straight, "
                    "Imazu route shortened to end 17 km north (arrival inside the run). "
                    f"CPU: {summary['cpu']}.", ""]
    im = res.get("imazu", [])
    slack = None
    if im:
        arr = baseline_arrival("kvlcc2-imazu-01", imazu_overrides("sbmpc"), None)
        slack = 2400.0 - arr
        summary["settings"]["baseline_arrival_s"] = arr
        L += ["Metric definitions: `workbench/sim/metrics/colav.py` (the `colav` set, run "
              "on each run's log). An encounter starts at the first tick with collision "
              "risk (DCPA < 1 NM, 0 <= TCPA <= 20 min) inside the 12 NM assessment range, "
              "where its situation is classified once and the own course and speed are "
              "the reference of every rule (Woerner et al. 2019, Minne 2017: before either "
              "ship acts; the SB-MPC engages up to 15 min before the planning distance, "
              "beyond 6 NM). Rule 17 asks the stand-on ship to keep course and speed "
              "until TCPA 120 s; the layers stand on until 480 s before the planning "
              "distance (TCPA about 600 s in the crossings) and then act under Rule "
              "17(a)(ii): the two defaults disagree, and a stand-on target next to a "
              "give-way one (cases 10, 11, 13, 16, 17, 21) cannot have both rules kept. "
              "The starboard-to-starboard count is independent of the metric: the side "
              "of every target that is head-on in the initial geometry, at its closest "
              f"approach. Time lost: arrival at the route's end minus {arr:.0f} s (the run "
              "without traffic); a run that has not arrived by 2400 s lost more than "
              f"{slack:.0f} s.", ""]
    for algo in ("sbmpc", "vo"):
        rows = [r for r in im if r["label"] == algo]
        if not rows:
            continue
        v = verdict(rows)
        summary[f"imazu_{algo}"] = {"verdict": v, "rows": [
            {k: r[k] for k in r if k != "path"} for r in rows]}
        L += [f"## Imazu situations, {algo.upper()} ({len(rows)} of 22 run)", "",
              f"Collisions: {v['collisions']}; runs with time in a ship domain: "
              f"{v['domain_violations']}; below 0.5 NM (926 m): "
              f"{v['below_half_nm'] or 'none'}; head-on targets passed starboard to "
              f"starboard: {v['stbd_to_stbd']}; least distance {v['min_distance_m']:.0f} m; "
              f"all COLREG rules kept in {v['colreg_compliant']} of {len(rows)}; per rule, "
              "kept in / applies in: " + ", ".join(
                  f"Rule {k} {a}/{b}" for k, (a, b) in v["rules"].items() if b) +
              f"; arrived within the run: {v['arrived']} of {len(rows)}"
              + (f" (time lost median {v['time_lost_median_s']:.0f} s)" if v["arrived"]
                 else "") + ".", ""]
        L += imazu_table(rows, slack) + [""]
    fid = res.get("fidelity", [])
    base = {r["case"]: r for r in im if r["label"] == "sbmpc"}
    if fid:
        L += ["## Model fidelity (SB-MPC)", "",
              "Reference: MMG own ship, SB-MPC predicting with K-T (the table above). "
              "`mmg-predictor`: the SB-MPC predicts with the full MMG (`colav.model = "
              "\"plant\"`). `kt-plant`: the own ship itself is a first-order Nomoto ship "
              "with the KVLCC2's K, T (constant speed, so speed factor 1 only). "
              "Differences are the variant minus the reference.", "",
              "| case | variant | min distance m | difference m | path difference m | "
              "rudder rms deg (ref) | rudder travel deg (ref) | collision |",
              "|---|---|---|---|---|---|---|---|"]
        frows = []
        for r in sorted(fid, key=lambda r: (r["case"], r["label"])):
            b = base.get(r["case"])
            dd = r["min_distance_m"] - b["min_distance_m"] if b else math.nan
            pd = path_difference(r, b) if b else math.nan
            L.append(f"| {r['case']} | {r['label']} | {fmt(r['min_distance_m'])} | "
                     f"{fmt(dd)} | {fmt(pd)} | {fmt(r['rudder_rms_deg'], 1)} "
                     f"({fmt(b['rudder_rms_deg'], 1) if b else '-'}) | "
                     f"{fmt(r['rudder_travel_deg'])} "
                     f"({fmt(b['rudder_travel_deg']) if b else '-'}) | "
                     f"{fmt(r['collision'])} |")
            frows.append({"case": r["case"], "label": r["label"],
                          "min_distance_m": r["min_distance_m"], "difference_m": dd,
                          "path_difference_m": pd, "rudder_rms_deg": r["rudder_rms_deg"],
                          "rudder_travel_deg": r["rudder_travel_deg"],
                          "collision": r["collision"]})
        summary["fidelity"] = frows
        L.append("")
    elif previous and previous.get("fidelity"):
        # not rerun: the previous study's rows, labelled as such (its figure is that run's)
        L += ["## Model fidelity (SB-MPC), from the previous run of the study", "",
              "Not rerun with this version of the layers: the rows below are those of "
              "the study's previous run (its reference was that version's SB-MPC table, "
              "with the ALOS gain 1e-6 and without the COLREG terms on the commanded "
              "course and the 30 deg return). `mmg-predictor`: the SB-MPC predicts with "
              "the full MMG; `kt-plant`: the own ship is a first-order Nomoto ship.", "",
              "| case | variant | min distance m | difference m | path difference m | "
              "rudder rms deg | rudder travel deg | collision |",
              "|---|---|---|---|---|---|---|---|"]
        for r in previous["fidelity"]:
            L.append(f"| {r['case']} | {r['label']} | {fmt(r['min_distance_m'])} | "
                     f"{fmt(r['difference_m'])} | {fmt(r['path_difference_m'])} | "
                     f"{fmt(r['rudder_rms_deg'], 1)} | {fmt(r['rudder_travel_deg'])} | "
                     f"{fmt(r['collision'])} |")
        L += ["", "![colav_fidelity.png (previous run)](img/colav_fidelity.png)", ""]
        summary["fidelity"] = previous["fidelity"]
        summary["fidelity_from_previous_run"] = True
    rnd = res.get("random", [])
    if rnd:
        d = np.array([v for r in rnd for v in r["targets"].values()])
        pct = {p: float(np.percentile(d, p)) for p in (0, 1, 5, 10, 25, 50)}
        col = sum(bool(r["collision"]) for r in rnd)
        summary["random"] = {"seeds": len(rnd), "encounters": int(d.size), "collisions": col,
                             "percentiles_m": pct, "below_half_nm": int(np.sum(d < 0.5 * NM)),
                             "runs": [{k: r[k] for k in r if k != "path"} for r in rnd]}
        L += ["## Random traffic (SB-MPC, AIS noise 10 m and 30 % message loss)", "",
              f"Seeds 1-{len(rnd)}, five targets each: {d.size} encounters; collisions: "
              f"{col}; encounters closer than 0.5 NM: {int(np.sum(d < 0.5 * NM))}.", "",
              "| percentile | 0 | 1 | 5 | 10 | 25 | 50 |", "|---|---|---|---|---|---|---|",
              "| min distance m | " + " | ".join(f"{pct[p]:.0f}" for p in pct) + " |", ""]
    elif previous and previous.get("random"):
        # not rerun: the previous study's figures, labelled as such
        pr = previous["random"]
        pp = pr["percentiles_m"]
        L += ["## Random traffic (SB-MPC), from the previous run of the study", "",
              "Not rerun with this version of the layers: the figures of the study's "
              f"previous run. Seeds 1-{pr['seeds']}, five targets each: {pr['encounters']} "
              f"encounters; collisions: {pr['collisions']}; encounters closer than 0.5 NM: "
              f"{pr['below_half_nm']}.", "",
              "| percentile | " + " | ".join(str(k) for k in pp) + " |",
              "|---|" + "---|" * len(pp),
              "| min distance m | " + " | ".join(f"{v:.0f}" for v in pp.values()) + " |", ""]
        summary["random"] = pr
        summary["random_from_previous_run"] = True
    rec = res.get("reciprocal", [])
    if rec:
        L += ["## Both ships acting, and a target breaking the rules", "",
              "| situation | collision | min distance m | stbd-stbd head-on | max course "
              "change deg |", "|---|---|---|---|---|"]
        for r in rec:
            L.append(f"| {r['label']} | {fmt(r['collision'])} | {fmt(r['min_distance_m'])} | "
                     f"{r['stbd_to_stbd']} | {fmt(r['max_course_change_deg'])} |")
        summary["reciprocal"] = [{k: r[k] for k in r if k != "path"} for r in rec]
        L.append("")
    elif previous and previous.get("reciprocal"):
        L += ["## Both ships acting, and a target breaking the rules, from the previous run "
              "of the study", "", "Not rerun with this version of the layers.", "",
              "| situation | collision | min distance m | stbd-stbd head-on | max course "
              "change deg |", "|---|---|---|---|---|"]
        for r in previous["reciprocal"]:
            L.append(f"| {r['label']} | {fmt(r['collision'])} | {fmt(r['min_distance_m'])} | "
                     f"{r['stbd_to_stbd']} | {fmt(r['max_course_change_deg'])} |")
        summary["reciprocal"] = previous["reciprocal"]
        summary["reciprocal_from_previous_run"] = True
        L.append("")
    tk = res.get("tick", [])
    if tk and 1 in base:
        r, b = tk[0], base[1]
        L += ["## Tick and rate", "",
              "Imazu case 1, SB-MPC, with the scenarios' tick 0.1 s and path follower 10 Hz "
              "against the study's 0.5 s and 2 Hz: minimum distance "
              f"{r['min_distance_m']:.0f} m against {b['min_distance_m']:.0f} m, largest path "
              f"difference {path_difference(r, b):.0f} m, route deviation "
              f"{r['route_deviation_max_m']:.0f} m against {b['route_deviation_max_m']:.0f} m.",
              ""]
        summary["tick"] = {"tick_0.1": {k: r[k] for k in r if k != "path"},
                           "path_difference_m": path_difference(r, b)}
    elif previous and previous.get("tick"):
        r = previous["tick"]["tick_0.1"]
        L += ["## Tick and rate, from the previous run of the study", "",
              "Not rerun with this version of the layers: Imazu case 1, SB-MPC, with the "
              f"scenarios' tick 0.1 s and path follower 10 Hz: minimum distance "
              f"{r['min_distance_m']:.0f} m, largest path difference to that run's 0.5 s, "
              f"2 Hz run {previous['tick']['path_difference_m']:.0f} m.", ""]
        summary["tick"] = previous["tick"]
        summary["tick_from_previous_run"] = True
    for f in made:
        L += [f"![{f}](img/{f})", ""]
    (out / "colav_results.md").write_text("\n".join(L))
    (out / "colav_results.json").write_text(json.dumps(summary, indent=1, default=float))
    if readme is not None:
        update_readme(readme, readme_block(summary))
    if (out / "colav.md").is_file():
        update_page(out / "colav.md", page_blocks(summary))


def readme_block(summary: dict[str, Any]) -> str:
    """The README's paragraph of the Imazu and random-traffic figures (from the summary)."""
    parts = []
    for algo, name in (("sbmpc", "SB-MPC"), ("vo", "VO")):
        s = summary.get(f"imazu_{algo}")
        if not s:
            continue
        v = s["verdict"]
        parts.append(
            f"{name}: {v['collisions']} collisions, {v['domain_violations']} runs with time "
            f"in a target's ship domain, {v['stbd_to_stbd']} head-on passed starboard to "
            f"starboard, every target passed at {v['min_distance_m']:.0f} m or more (case "
            f"{v['min_distance_case']}; target 0.5 NM = 926 m), all COLREG rules kept in "
            f"{v['colreg_compliant']} of {v['runs']}, arrived within the run in "
            f"{v['arrived']} of {v['runs']}")
    text = ("On the 22 Imazu situations (KVLCC2 MMG own ship and targets, tracker on AIS, "
            "layer defaults): " + "; ".join(parts) + ".")
    rnd = summary.get("random")
    if rnd:
        pm = rnd["percentiles_m"]
        text += (" Random traffic (the study's previous run, not rerun; " if summary.get(
            "random_from_previous_run") else " Random traffic (")
        text += (f"{rnd['encounters']} encounters, AIS noise and 30 % loss, "
                 f"SB-MPC): {rnd['collisions']} collisions, minimum distance "
                 f"{pm.get(0, pm.get('0')):.0f} m at the least, 5th percentile "
                 f"{pm.get(5, pm.get('5')):.0f} m.")
    return text


def _span(values: list[float], scale: float = 1.0, nd: int = 0) -> str:
    """``lo-hi`` of finite values (divided by ``scale``), ``nd`` decimals."""
    v = [x / scale for x in values if math.isfinite(x)]
    return f"{min(v):.{nd}f}-{max(v):.{nd}f}" if v else "-"


def _imazu_bullet(name: str, s: dict[str, Any]) -> list[str]:
    """One bullet of the page's findings: an algorithm on the 22 Imazu situations."""
    v, rows = s["verdict"], s["rows"]
    d = [r["min_distance_m"] for r in rows]
    lost = [r["time_lost_s"] for r in rows if math.isfinite(r["time_lost_s"])]
    dev = [r["route_deviation_max_m"] for r in rows]
    far = [r["case"] for r in sorted(rows, key=lambda r: r["case"])
           if r["route_deviation_max_m"] > 5000.0]
    rules = ", ".join(f"{k} {a}/{b}" for k, (a, b) in v["rules"].items() if b)
    text = (f"- **{name}, {v['runs']} Imazu situations** (MMG own ship and targets, tracker "
            f"on AIS): {v['collisions']} collisions, {v['domain_violations']} runs with time in "
            f"a ship domain, {v['stbd_to_stbd']} head-on targets passed starboard to starboard, "
            f"least distance {v['min_distance_m']:.0f} m (case {v['min_distance_case']}; every "
            f"situation between {min(d):.0f} and {max(d):.0f} m, target 926 m). All COLREG "
            f"rules of the `colav` metric set kept in {v['colreg_compliant']} of {v['runs']}; "
            f"per rule, kept in / applies in: Rule {rules}.")
    broken = sorted(r["case"] for r in rows if r.get("colreg_rule8") is False
                    or r.get("colreg_rule16") is False)
    if broken:
        under = [r for r in sorted(rows, key=lambda r: r["case"]) if r["case"] in broken
                 and r["max_course_change_deg"] < 30.0]
        over = [r["case"] for r in sorted(rows, key=lambda r: r["case"])
                if r["case"] in broken and r["max_course_change_deg"] >= 30.0]
        text += (" Rule 8 or 16 broken in cases " + ", ".join(map(str, broken)) + ": "
                 + (("the largest course change under 30 deg in cases " + ", ".join(
                     f"{r['case']} ({r['max_course_change_deg']:.1f} deg)" for r in under))
                    if under else "no largest course change under 30 deg")
                 + (("; 30 deg or more in cases " + ", ".join(map(str, over))) if over else "")
                 + ".")
    k17 = v["rules"].get("17", [0, 0])
    if k17[1]:
        text += f" Rule 17 kept in {k17[0]} of the {k17[1]} runs it applies in."
    text += (f" Arrived within the run: {v['arrived']} of {v['runs']}"
             + (f" (time lost {_span(lost)} s)" if lost else "")
             + f"; route deviations {_span(dev, 1000.0, 1)} km"
             + (f" (above 5 km in case{'s' if len(far) > 1 else ''} "
                + ", ".join(map(str, far)) + ")" if far else "") + ".")
    return [text]


def page_blocks(summary: dict[str, Any]) -> dict[str, str]:
    """The generated blocks of ``docs/colav.md`` (``<!-- colav:KEY -->``), from the summary
    that ``colav_results.json`` holds: ``findings`` (Imazu, random traffic, both ships
    acting, tick) and ``fidelity`` (the K-T model as predictor and as plant)."""
    L: list[str] = []
    st = summary.get("settings", {})
    L.append(f"Settings: tick {st.get('scenario.tick', 0.5):g} s, path follower "
             f"{st.get('controller.rate_hz', 2.0):g} Hz; CPU {summary.get('cpu', '?')}, "
             "Python " + summary.get("versions", {}).get("python", "?") + ", " + ", ".join(
                 f"{k} {v}" for k, v in summary.get("versions", {}).items() if k != "python")
             + ".")
    L.append("")
    for algo, name in (("sbmpc", "SB-MPC"), ("vo", "VO")):
        if summary.get(f"imazu_{algo}"):
            L += _imazu_bullet(name, summary[f"imazu_{algo}"])
    rnd = summary.get("random")
    if rnd:
        pm = {str(k): v for k, v in rnd["percentiles_m"].items()}
        ais = st.get("random_ais", {})
        seeds = st.get("random_seeds", [1, rnd["seeds"]])
        L.append(f"- **Random traffic** (`kvlcc2-random-traffic`, seeds {seeds[0]}-{seeds[1]}: "
                 f"{rnd['encounters']} encounters, AIS position noise "
                 f"{ais.get('position_noise_m', 10.0):g} m and "
                 f"{100 * ais.get('loss_probability', 0.3):.0f} % message loss"
                 + ("; the study's previous run, not rerun" if summary.get(
                     "random_from_previous_run") else "")
                 + f"): {rnd['collisions']} collisions; minimum distance per encounter "
                 f"{pm['0']:.0f} m at the least, 5th percentile {pm['5']:.0f} m, median "
                 f"{pm['50']:.0f} m; {rnd['below_half_nm']} below 0.5 NM.")
    rec = summary.get("reciprocal")
    if rec:
        L.append("- **Both ships acting** (`[[traffic]] colav`): " + "; ".join(
            f"{r['label']}: {r['min_distance_m']:.0f} m, collision {fmt(r['collision'])}, "
            f"{r['stbd_to_stbd']} head-on passed starboard to starboard" for r in rec) + ".")
    tk = summary.get("tick")
    if tk and summary.get("imazu_sbmpc"):
        b = next(r for r in summary["imazu_sbmpc"]["rows"] if r["case"] == 1)
        r = tk["tick_0.1"]
        L.append(f"- **Tick**: case 1 with the scenarios' 0.1 s and 10 Hz: "
                 f"{r['min_distance_m']:.0f} m against {b['min_distance_m']:.0f} m, paths "
                 f"within {tk['path_difference_m']:.0f} m.")
    blocks = {"findings": "\n".join(L)}
    fid = summary.get("fidelity")
    if fid:
        out = []
        for label in ("mmg-predictor", "kt-plant"):
            rows = [r for r in fid if r["label"] == label]
            if not rows:
                continue
            least = min(rows, key=lambda r: r["min_distance_m"])
            close = [r["case"] for r in rows if r["min_distance_m"] < 0.5 * NM]
            diff = [r["difference_m"] for r in rows]
            out.append(
                f"- `{label}` ({len(rows)} situations): minimum distance changed by "
                f"{min(diff):+.0f} to {max(diff):+.0f} m (least {least['min_distance_m']:.0f} m, "
                f"case {least['case']}; "
                + (f"{len(close)} below 0.5 NM: cases " + ", ".join(map(str, close))
                   if close else "none below 0.5 NM")
                + f"; {sum(bool(r['collision']) for r in rows)} collisions), paths differing "
                f"by {_span([r['path_difference_m'] for r in rows])} m.")
        blocks["fidelity"] = "\n".join(out)
    return blocks


def update_page(path: Path, blocks: dict[str, str]) -> None:
    """Replace each ``<!-- colav:KEY -->`` ... ``<!-- /colav:KEY -->`` block of ``path``."""
    text = path.read_text()
    for key, body in blocks.items():
        a, b = f"<!-- colav:{key} -->", f"<!-- /colav:{key} -->"
        if a in text and b in text:
            i, j = text.index(a) + len(a), text.index(b)
            text = text[:i] + "\n" + body + "\n" + text[j:]
    path.write_text(text)


def update_readme(path: Path, body: str) -> None:
    """Replace the text between ``<!-- colav:results -->`` and ``<!-- /colav:results -->``."""
    text = path.read_text()
    a, b = "<!-- colav:results -->", "<!-- /colav:results -->"
    if a in text and b in text:
        i, j = text.index(a) + len(a), text.index(b)
        path.write_text(text[:i] + "\n" + body + "\n" + text[j:])


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default="imazu,fidelity,random,reciprocal,tick")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--random-seeds", type=int, default=41)
    ap.add_argument("--random-first", type=int, default=1,
                    help="first random seed (to split the seeds over several processes)")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "docs"))
    ap.add_argument("--raw", default=None, help="JSON of raw runs to resume / merge")
    ap.add_argument("--previous", default=None,
                    help="a previous colav_results.json whose fidelity, random, reciprocal "
                         "and tick figures are carried over "
                         "(labelled) when that part is not rerun")
    ap.add_argument("--readme", action="store_true",
                    help="also write the colav block of the repository's README.md")
    ap.add_argument("--render", action="store_true",
                    help="run nothing: write the colav.md blocks from <out>/colav_results.json")
    a = ap.parse_args(argv)
    parts = a.parts.split(",")
    out = Path(a.out)
    if a.render:
        update_page(out / "colav.md",
                    page_blocks(json.loads((out / "colav_results.json").read_text())))
        return
    raw_path = Path(a.raw) if a.raw else Path(tempfile.gettempdir()) / "colav_study_raw.json"
    done: dict[str, list[dict[str, Any]]] = {}
    if raw_path.exists():
        done = json.loads(raw_path.read_text())
    with tempfile.TemporaryDirectory() as tmp:
        todo = specs(parts, a.random_seeds, Path(tmp), a.random_first)
        have = {(r["part"], r["label"], r["case"]) for rs in done.values() for r in rs}
        todo = [s for s in todo if (s["part"], s["label"], s["case"]) not in have]
        with ProcessPoolExecutor(max(1, a.workers)) as ex:
            for r in ex.map(job, todo):
                done.setdefault(r["part"], []).append(r)
                raw_path.write_text(json.dumps(done, default=float))
                print(r["part"], r["label"], r["case"], f"{r['min_distance_m']:.0f} m",
                      flush=True)
    report(done, out, a.random_seeds,
           Path(__file__).resolve().parents[1] / "README.md" if a.readme else None,
           json.loads(Path(a.previous).read_text()) if a.previous else None)


if __name__ == "__main__":
    os.environ.setdefault("MPLBACKEND", "Agg")
    main()
