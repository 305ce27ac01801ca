"""Benchmark case of the GNSS EKF's record replay (:meth:`observers.gnss_ekf.GNSSEKF.replay`).

``gnss-ekf-replay``: a 10 Hz record of a noisy constant turn (seeded, 3000 samples)
through the GNSS EKF with the tuned settings of ``workbench estimate``, once in the
public loop (``predict``, ``update``, ``estimate`` per sample, as the record replay
ran before) and once through ``replay``, side by side in one process, best of
``repeat``. The two give the same estimates bit for bit (``identical``).
"""

from __future__ import annotations

import math
import os
import time
from typing import Any

import numpy as np

__all__ = ["gnss_ekf_replay_case"]


def gnss_ekf_replay_case(samples: int = 3000, repeat: int = 3) -> dict[str, Any]:
    """Public per-sample loop against :meth:`GNSSEKF.replay` on one synthetic record.

    Returns
    -------
    dict
        ``project_s`` (replay), ``peer_s`` (the public loop), ``ratio``
        (``peer_s / project_s``) and the same as CPU time (``cpu_ratio``),
        ``identical``, ``samples``, ``goal`` and ``load_avg``.
    """
    from observers.gnss_ekf import GNSSEKF

    rng = np.random.default_rng(3)
    h = 0.1
    t = h * np.arange(samples)
    th = 0.3 + 0.02 * t
    px = 2.0 / 0.02 * (np.sin(th) - math.sin(0.3)) + 0.01 * rng.standard_normal(samples)
    py = 2.0 / 0.02 * (math.cos(0.3) - np.cos(th)) + 0.01 * rng.standard_normal(samples)

    def make() -> GNSSEKF:
        q = 0.005  # the tuned stds of workbench estimate, m/s^2 and rad/s^2
        ekf = GNSSEKF(Q=(q**2 / h, q**2 / h), R=(1e-4, 1e-4), h=h, alpha1=0.0,
                      alpha2=0.0, P0=(1e-4, 1e-4, 0.04, 1.0, 1e-4))
        ekf.gate_probability = 0.9999
        ekf.reset({"x": px[0], "y": py[0], "sog": 2.0, "cog": 0.3})
        return ekf

    def public() -> list[float]:
        ekf = make()
        out = []
        for k in range(samples):
            if k > 0:
                ekf.predict(float(t[k] - t[k - 1]), {})
            ekf.update("gnss", np.array([px[k], py[k]]), float(t[k]))
            out.append(ekf.estimate()["sog"])
        return out

    def replay() -> list[float]:
        return list(make().replay(t, px, py)[0].tolist())

    best: dict[str, tuple[float, float]] = {}
    results = {}
    for _ in range(repeat):
        for name, fn in (("public", public), ("replay", replay)):
            w0, c0 = time.perf_counter(), time.process_time()
            results[name] = fn()
            w, c = time.perf_counter() - w0, time.process_time() - c0
            old = best.get(name)
            best[name] = (min(w, old[0]), min(c, old[1])) if old else (w, c)
    return {
        "name": "gnss-ekf-replay",
        "project_s": best["replay"][0],
        "peer_s": best["public"][0],
        "ratio": best["public"][0] / best["replay"][0],
        "cpu_ratio": best["public"][1] / max(best["replay"][1], 1e-9),
        "identical": results["public"] == results["replay"],
        "samples": samples,
        "goal": "ratio >= 2 with identical estimates",
        "load_avg": [round(v, 2) for v in os.getloadavg()],
    }
