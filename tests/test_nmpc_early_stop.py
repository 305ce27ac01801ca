"""Early-stopped QPs of the real-time iteration (``rti_reject_early_stopped``).

An interior-point QP solver that stops early (HPIPM at its minimum step length or
iteration limit) reports no success; by default its step is still used when the
linearised constraints and bounds hold to 1e-4 (counted in ``inexact_qp``), with
``rti_reject_early_stopped`` it is a failed step. The small ship and settings are those
of ``tests/test_nmpc.py``; the QP solver is wrapped so that it reports an early stop on
the QPs it in fact solves, so the step it returns satisfies the linearised
constraints and only the acceptance rule decides.
"""

from __future__ import annotations

from typing import Any

import pytest
from test_nmpc import BOUNDS_HI, BOUNDS_LO, make_controller

from controllers.nmpc import NMPCConfig
from controllers.nmpc.controller import STATUS_OK, STATUS_SHIFTED
from plants.errors import InputError


class _EarlyStopped:
    """A CasADi conic solver whose every solve reports no success (an early stop)."""

    def __init__(self, qp: Any) -> None:
        self._qp = qp

    def __call__(self, **args: Any) -> Any:
        return self._qp(**args)

    def stats(self) -> dict[str, Any]:
        return {**self._qp.stats(), "success": False, "return_status": "early stop"}


def _two_samples(reject: bool) -> tuple[dict[str, float], Any]:
    c = make_controller("rti", rti_reject_early_stopped=reject)
    m = c.model
    x = dict(zip(m.state_names, [8.0, -2.5, 0.3, 0.2, 0.0, 0.0], strict=True))
    c.step(0.0, x, {})  # the cold start: an IPOPT solve
    assert c.diagnostics()["solver_ok"] == 1.0
    c.solver._qp = _EarlyStopped(c.solver._qp)
    c.step(1.0, x, {})
    return c.diagnostics(), c


def test_early_stopped_qp_is_accepted_by_default_and_rejected_on_request():
    """The definition of the setting: the same warm sample, its QP solved but reported
    stopped early, is a plan counted as inexact by default (``inexact_qp`` 1, status
    ok) and a failed solve with ``rti_reject_early_stopped`` (no inexact plan, the
    shifted previous plan applied: status shifted, one failure)."""
    d, c = _two_samples(False)
    assert d["solver_ok"] == 1.0 and d["status"] == STATUS_OK and d["inexact"] == 1.0
    assert c.inexact_qp == 1
    d, c = _two_samples(True)
    assert d["solver_ok"] == 0.0 and d["status"] == STATUS_SHIFTED
    assert d["failures"] == 1.0 and c.inexact_qp == 0
    assert c.failure_counts["qp_failed"] == 1


def test_bad_reject_early_stopped_is_rejected_with_the_name():
    """``rti_reject_early_stopped`` is a bool."""
    base = {"input_lower": BOUNDS_LO, "input_upper": BOUNDS_HI, "solver": "rti"}
    with pytest.raises(InputError, match="rti_reject_early_stopped = 'yes'"):
        NMPCConfig(rti_reject_early_stopped="yes", **base).validate(list(BOUNDS_LO))
    NMPCConfig(rti_reject_early_stopped=True, **base).validate(list(BOUNDS_LO))


def test_guarded_realtime_is_the_bench_variant_and_valid():
    """The named setting ``GUARDED_REALTIME`` is the bench variant ``rti-guarded`` key for
    key, every key is a known ``[controller]`` key, and its values pass the
    configuration's checks (on the small ship's inputs)."""
    from controllers.nmpc.factory import _FACTORY_KEYS, GUARDED_REALTIME
    from workbench.bench.nmpc import VARIANTS

    assert VARIANTS["rti-guarded"][0] == {f"controller.{k}": v
                                          for k, v in GUARDED_REALTIME.items()}
    assert set(GUARDED_REALTIME) <= _FACTORY_KEYS
    g = dict(GUARDED_REALTIME)
    g["move_blocking"] = [1, 2, 4, 8, 5]  # the small ship's horizon of 20 stages
    NMPCConfig(input_lower=BOUNDS_LO, input_upper=BOUNDS_HI, rti_tolerance=0.002,
               **g).validate(list(BOUNDS_LO))
