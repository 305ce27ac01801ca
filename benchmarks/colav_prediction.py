"""The SB-MPC's own-ship predictors against the KVLCC2 loop: the table of ``docs/colav.md``.

One run of ``kvlcc2-los-gnss-ekf`` on a straight leg without wind (seed 1, the
scenario's default; the run chose no parameter) with a user layer that orders a
30 deg course offset from t = 10 s (the run of ``tests/test_colav_loop.py``). At
t = 10 s both predictors of the SB-MPC (``colav.model = "nomoto"``, the K-T model
with the factory's speed-loss and delay calibration, and ``"plant"``, the embedded
MMG under the autopilot's PD) predict the same offset 600 s ahead; their position
error against the run that happened, and the speed the run and the K-T prediction
reach in the turn, go to ``docs/data/colav-prediction.json`` (with the machine and
the library versions) and into the ``<!-- colav:prediction -->`` block of
``docs/colav.md`` (:func:`block`, from the JSON only; ``--render`` rewrites it from
the committed JSON without running).

Usage::

    python benchmarks/colav_prediction.py [--json docs/data/colav-prediction.json]
        [--docs docs/colav.md] [--render]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

#: the course offset the user layer orders, rad, and when, s
OFFSET = math.radians(30.0)
T_OFFSET = 10.0
#: how far ahead the predictions are scored, s
AHEAD = 600.0


class FixedCourse:
    """A user layer: from ``T_OFFSET`` the course ``course``, the nominal speed."""

    rate_hz = 1.0

    def __init__(self, course: float) -> None:
        self.course = course

    def reset(self) -> None:
        pass

    def decide(self, t: float, own: Any, tracks: Any, nominal: Any) -> dict[str, float]:
        return {"course": self.course if t >= T_OFFSET else nominal["course"],
                "speed": nominal["speed"]}


def measure() -> dict[str, Any]:
    """Run the loop once and score both predictors (see the module docstring)."""
    import workbench as wb
    from controllers.colav.prediction import NomotoPrediction, PlantPrediction
    from plants.embedded import EmbeddedModel
    from workbench.sim.engine import build
    from workbench.sim.save import machine_info

    sc = wb.load_scenario("kvlcc2-los-gnss-ekf").with_overrides({
        "scenario.duration": T_OFFSET + AHEAD + 10.0, "environment.wind.speed": 0.0,
        "reference.waypoints": [[0.0, 0.0], [30000.0, 0.0]]})
    res = wb.run(sc, colav=FixedCourse(OFFSET), progress=False)
    log = res.log
    t = np.asarray(log.time)
    k0 = int(np.argmin(np.abs(t - T_OFFSET)))
    ks = int(np.argmin(np.abs(t - (T_OFFSET + AHEAD))))
    own = {k: float(log.state(k)[k0]) for k in ("x", "y", "psi", "u", "v", "r")}
    own["cog"] = own["psi"] + math.atan2(own["v"], own["u"])
    own["sog"] = math.hypot(own["u"], own["v"])
    layer = build(sc.with_overrides({"colav.type": "sbmpc"})).controller.avoidance
    kt = layer.predictor
    assert isinstance(kt, NomotoPrediction)
    plant = wb.load_ship("kvlcc2")
    x0, u0 = plant.straight_run(plant.service_speed)
    g = build(sc).controller.autopilot.gains
    full = PlantPrediction(EmbeddedModel.from_plant(plant), x0, u0, g.Kp, g.Kd,
                           plant.rudder_limit, "n", 1, 10.0, compiled=False)
    sog = np.hypot(log.state("u"), log.state("v"))
    out: dict[str, Any] = {
        "scenario": "kvlcc2-los-gnss-ekf", "seed": res.seed if hasattr(res, "seed") else 1,
        "offset_deg": math.degrees(OFFSET), "offset_at_s": T_OFFSET, "ahead_s": AHEAD,
        "status": res.status, "margin_m": layer.margin * layer.safety_distance,
        "margin": layer.margin, "safety_distance_m": layer.safety_distance,
        "run_speed_start_mps": float(sog[k0]), "run_speed_min_mps": float(sog[k0:ks + 1].min()),
        "predictors": {}, "machine": machine_info()}
    n = int(round(AHEAD / 10.0))
    for name, pred in (("plant", full), ("nomoto", kt)):
        p = pred.predict(own, 0.0, plant.service_speed, np.array([OFFSET]), np.array([1.0]),
                         10.0, n)
        err = math.hypot(p.x[0, 0, -1] - log.state("x")[ks], p.y[0, 0, -1] - log.state("y")[ks])
        out["predictors"][name] = {"error_m": err,
                                   "speed_min_mps": float(np.min(p.speed[0, 0]))}
    return out


def block(doc: dict[str, Any]) -> str:
    """The ``<!-- colav:prediction -->`` block: the table and the speeds, from the JSON."""
    m = doc["machine"]
    kt, pl = doc["predictors"]["nomoto"], doc["predictors"]["plant"]
    cover = "covered" if kt["error_m"] < doc["margin_m"] else "**not covered**"
    return "\n".join([
        f"Run of `{doc['scenario']}` (straight leg, no wind, seed {doc['seed']}, status "
        f"{doc['status']}), a {doc['offset_deg']:.0f} deg offset ordered at "
        f"t = {doc['offset_at_s']:g} s; position error {doc['ahead_s']:.0f} s ahead against "
        f"the run that happened (`benchmarks/colav_prediction.py`, "
        f"`docs/data/colav-prediction.json`; CPU {m['cpu']}, Python {m['python']}, casadi "
        f"{m['versions'].get('casadi')}, numpy {m['versions'].get('numpy')}):", "",
        f"| predictor | error at {doc['ahead_s']:.0f} s | lowest predicted speed | planning "
        "margin |", "|---|---|---|---|",
        f"| full plant (`model = \"plant\"`) | {pl['error_m']:.0f} m | "
        f"{pl['speed_min_mps']:.2f} m/s | |",
        f"| K-T (`model = \"nomoto\"`) | {kt['error_m']:.0f} m | {kt['speed_min_mps']:.2f} m/s | "
        f"default {doc['margin']:g} x {doc['safety_distance_m']:.0f} m = "
        f"{doc['margin_m']:.0f} m: {cover} |", "",
        f"The ship itself drops from {doc['run_speed_start_mps']:.2f} to "
        f"{doc['run_speed_min_mps']:.2f} m/s in the {doc['offset_deg']:.0f} deg change."])


def update(path: Path, body: str) -> None:
    """Replace the ``<!-- colav:prediction -->`` block of ``path``."""
    text = path.read_text()
    a, b = "<!-- colav:prediction -->", "<!-- /colav:prediction -->"
    i, j = text.index(a) + len(a), text.index(b)
    path.write_text(text[:i] + "\n" + body + "\n" + text[j:])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(ROOT / "docs" / "data" / "colav-prediction.json"))
    ap.add_argument("--docs", default=str(ROOT / "docs" / "colav.md"))
    ap.add_argument("--render", action="store_true",
                    help="run nothing: rewrite the block from the committed JSON")
    args = ap.parse_args(argv)
    if args.render:
        doc = json.loads(Path(args.json).read_text())
    else:
        doc = measure()
        Path(args.json).write_text(json.dumps(doc, indent=1) + "\n")
    update(Path(args.docs), block(doc))
    print(block(doc))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
