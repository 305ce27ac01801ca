"""The figures of ``docs/roll.md``: the 4-DOF container ship, its roll and its autopilot.

Design figures (no simulation of a closed loop, no seed): the roll mode and the Nomoto
model of ``workbench linearize --ship container``; the heel of the turning circles at
8 m/s for 5, 10, 20 and 35 deg of rudder (``turning_circle``, 0.5 s steps, as
``workbench maneuver turning``); the settled 20 deg turn (``steady_turn``); the
first-order Nomoto fit at 0.05 rad/s the autopilot is designed on
(``nomoto_source(ship)(0.05)``); and the bang-bang 40 deg heading change at the
autopilot's 15 deg rudder limit that sets its bandwidth (full rudder, then full opposite
rudder from the switch that brings the yaw rate to 0 at 40 deg; 0.05 s held inputs).

Closed loop, on seeds 101-110 (the seeds set only the sensor noise; no parameter of the
scenario or its autopilot was chosen on them): ``container-heading-roll`` (a 90 deg
heading change with the autopilot's rudder limited to 15 deg) and the same with the
ship's full 35 deg (the baseline): peak heel against the IS Code's 10 deg; and the
rudder's standard deviation on the steady course (from the scenario's ``[metrics]
settle`` to the end) with the scenario's wn and with the earlier wn = 0.05 rad/s design.

Writes ``docs/data/roll-figures.json`` (with the machine and the library versions) and
the ``<!-- roll:KEY -->`` blocks of ``docs/roll.md`` (:func:`blocks`, from the JSON only;
``--render`` rewrites them from the committed JSON without running).

Usage::

    python benchmarks/roll_figures.py [--seeds 101-110] [--json docs/data/roll-figures.json]
        [--docs docs/roll.md] [--render]
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.claims import parse_seeds  # noqa: E402 - the seed ranges as the claims read them

SCENARIO = "container-heading-roll"
#: the turning-circle rudder angles of the heel table, deg
RUDDERS = (5.0, 10.0, 20.0, 35.0)
#: the speed of the turning circles and the steady turn, m/s
SPEED = 8.0
#: the earlier design frequency the page compares the rudder's noise response with, rad/s
WN_EARLIER = 0.05


def design() -> dict[str, Any]:
    """The figures without a closed loop (see the module docstring)."""
    from plants.registry import load_ship
    from workbench.design.linearize import linearize_report, steady_turn
    from workbench.design.maneuvers import bang_bang_heading_change, turning_circle
    from workbench.design.nomoto import nomoto_source
    from workbench.sim.scenario import load_scenario

    ship = load_ship("container")
    rep = linearize_report(ship)
    lam = [complex(re, im) for re, im in rep["eigenvalues"]]
    pair = [z for z in lam if z.imag > 0.05]
    assert len(pair) == 1, lam
    z = pair[0]
    turns = {}
    for deg in RUDDERS:
        m = turning_circle(ship, math.radians(deg), speed=SPEED, h=0.5).metrics
        turns[f"{deg:g}"] = {"heel_max_deg": float(m["heel_max_deg"]),
                             "heel_steady_deg": float(m["heel_steady_deg"])}
    op = steady_turn(ship, math.radians(20.0), speed=SPEED)
    x = dict(zip(ship.state_names, op.x, strict=True))
    K, T, _ = nomoto_source(ship)(0.05)
    ctl = load_scenario(SCENARIO).data["controller"]
    t_bb, heel_bb = bang_bang_heading_change(ship, math.radians(40.0), math.radians(ctl["limit"]))
    return {"linearize_speed_mps": float(rep["speed"]),
            "roll_mode": {"re": z.real, "im": z.imag, "period_s": 2 * math.pi / z.imag,
                          "damping_ratio": -z.real / abs(z)},
            "nomoto": {"K": float(rep["nomoto"]["K"]), "T": float(rep["nomoto"]["T"])},
            "turning": turns,
            "steady_turn_20": {"heel_deg": math.degrees(x["phi"]),
                               "yaw_rate_deg_s": math.degrees(x["r"]),
                               "speed_mps": math.hypot(x["u"], x["v"])},
            "nomoto_fit_005": {"K": float(K), "T": float(T)},
            "scenario_controller": {k: ctl[k] for k in ("K", "T", "wn", "limit")},
            "bang_bang_40": {"rudder_deg": float(ctl["limit"]), "time_s": t_bb,
                             "heel_max_deg": heel_bb}}


def _stats(v: list[float]) -> dict[str, Any]:
    a = np.asarray(v, dtype=float)
    return {"n": int(a.size), "min": float(a.min()), "median": float(np.median(a)),
            "max": float(a.max()), "values": [float(x) for x in a]}


def closed_loop(seeds: list[int]) -> dict[str, Any]:
    """Peak heel and steady rudder deviation over ``seeds`` (see the module docstring)."""
    import workbench as wb
    from workbench.sim.scenario import Scenario, load_scenario

    sc = load_scenario(SCENARIO)
    settle = float(sc.data["metrics"]["settle"])
    limit = float(sc.data["metrics"]["roll_limit"])

    def variant(**ctl: float) -> Scenario:
        d = copy.deepcopy(dict(sc.data))
        d["controller"] = {**d["controller"], **ctl}
        return Scenario.from_dict(d)

    out: dict[str, Any] = {"seeds": seeds, "roll_limit_deg": limit, "steady_from_s": settle}
    for key, s in (("scenario", sc), ("full_rudder", variant(limit=35.0)),
                   ("earlier_wn", variant(wn=WN_EARLIER))):
        heel, rud, status = [], [], []
        for seed in seeds:
            res = wb.run(s, seed=seed, progress=False)
            heel.append(float(res.metrics["roll_max_deg"]))
            t = np.asarray(res.log.time)
            d = np.degrees(np.asarray(res.log.series("act.delta"), dtype=float))
            rud.append(float(np.std(d[t >= settle])))
            status.append(res.status)
        out[key] = {"heel_max_deg": _stats(heel), "rudder_steady_std_deg": _stats(rud),
                    "margin_deg": limit - max(heel), "status": sorted(set(status))}
    return out


def _r(st: dict[str, Any], nd: int) -> str:
    return f"{st['min']:.{nd}f}-{st['max']:.{nd}f} (median {st['median']:.{nd}f})"


def blocks(doc: dict[str, Any]) -> dict[str, str]:
    """The ``<!-- roll:KEY -->`` blocks of ``docs/roll.md``, from the JSON only."""
    d, c, m = doc["design"], doc["closed_loop"], doc["machine"]
    rm, tr = d["roll_mode"], d["turning"]
    src = (f"(`benchmarks/roll_figures.py`, `docs/data/roll-figures.json`; CPU {m['cpu']}, "
           f"Python {m['python']}, casadi {m['versions'].get('casadi')}, numpy "
           f"{m['versions'].get('numpy')})")
    lin = (f"the roll mode is the lightly damped pair {rm['re']:.4f} +- {rm['im']:.3f}i 1/s "
           f"(period {rm['period_s']:.1f} s, damping ratio {rm['damping_ratio']:.3f}) at "
           f"{d['linearize_speed_mps']:.4g} m/s; the Nomoto model is K = {d['nomoto']['K']:.3f} "
           f"1/s, T = {d['nomoto']['T']:.1f} s {src}.")
    turn = ("At 8 m/s the heel peaks at " + " / ".join(
        f"{tr[k]['heel_max_deg']:.1f}" for k in tr) + " deg for " + " / ".join(tr) +
        " deg rudder (settled heel " + " / ".join(
            f"{tr[k]['heel_steady_deg']:.1f}" for k in tr) + " deg).")
    sc, full, early = c["scenario"], c["full_rudder"], c["earlier_wn"]
    n = len(c["seeds"])
    loop = (f"On seeds {c['seeds'][0]}-{c['seeds'][-1]} (they set only the sensor noise; no "
            "parameter was chosen on them, though they were in view while the autopilot's "
            "design route was explored, as `docs/claims.md` records) the heel peaks at "
            f"{_r(sc['heel_max_deg'], 2)} deg, a worst-seed "
            f"margin of {sc['margin_deg']:+.2f} deg to the {c['roll_limit_deg']:g} deg limit "
            f"(n = {n}); the same autopilot with the full 35 deg heels "
            f"{_r(full['heel_max_deg'], 2)} deg (worst-seed margin {full['margin_deg']:+.2f} "
            f"deg) {src}.")
    bb, fit = d["bang_bang_40"], d["nomoto_fit_005"]
    bang = (f"The Nomoto fit at 0.05 rad/s gives K = {fit['K']:.5f} 1/s, T = {fit['T']:.2f} s "
            f"(the scenario's K = {d['scenario_controller']['K']:g}, T = "
            f"{d['scenario_controller']['T']:g}); the bang-bang 40 deg turn with "
            f"{bb['rudder_deg']:g} deg of rudder takes {bb['time_s']:.1f} s (heel "
            f"{bb['heel_max_deg']:.1f} deg), so wn = 7.225 / {bb['time_s']:.1f} s = "
            f"{7.225 / bb['time_s']:.4f} rad/s (the scenario's "
            f"{d['scenario_controller']['wn']:g}).")
    noise = (f"On the steady course after the 90 deg change (from {c['steady_from_s']:g} s to "
             f"the end) the rudder's standard deviation is {_r(sc['rudder_steady_std_deg'], 2)} "
             f"deg with the scenario's wn = {d['scenario_controller']['wn']:g} rad/s against "
             f"{_r(early['rudder_steady_std_deg'], 2)} deg with wn = {WN_EARLIER:g} rad/s on "
             f"the same seeds.")
    st = d["steady_turn_20"]
    steady = (f"(20 deg: heel {st['heel_deg']:.3f} deg, {st['yaw_rate_deg_s']:.3f} deg/s, "
              f"{st['speed_mps']:.3f} m/s)")
    return {"linearize": lin, "turning": turn, "loop": loop, "bang-bang": bang,
            "noise": noise, "steady-turn": steady}


def update(path: Path, body: dict[str, str]) -> None:
    """Replace each ``<!-- roll:KEY -->`` ... ``<!-- /roll:KEY -->`` block of ``path``
    (inline: the blocks are sentences inside the page's paragraphs and list items)."""
    text = path.read_text()
    for key, b in body.items():
        a, e = f"<!-- roll:{key} -->", f"<!-- /roll:{key} -->"
        i, j = text.index(a) + len(a), text.index(e)
        text = text[:i] + b + text[j:]
    path.write_text(text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="101-110")
    ap.add_argument("--json", default=str(ROOT / "docs" / "data" / "roll-figures.json"))
    ap.add_argument("--docs", default=str(ROOT / "docs" / "roll.md"))
    ap.add_argument("--render", action="store_true",
                    help="run nothing: rewrite the blocks from the committed JSON")
    args = ap.parse_args(argv)
    if args.render:
        doc = json.loads(Path(args.json).read_text())
    else:
        from workbench.sim.save import machine_info

        doc = {"design": design(), "closed_loop": closed_loop(parse_seeds(args.seeds)),
               "machine": machine_info()}
        Path(args.json).write_text(json.dumps(doc, indent=1) + "\n")
    update(Path(args.docs), blocks(doc))
    for v in blocks(doc).values():
        print(v)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
