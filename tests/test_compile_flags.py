"""The compile flags change speed, never values, and they are part of the cache key.

Reference: CasADi's virtual machine evaluates the same operations in the same
order as the generated C code (with the same C math library), so a library
compiled without value-changing flags (no fast-math, no fused multiply-adds)
gives bitwise the VM's results. The plant is the low-speed MMG with wind, whose
RK4 step uses every kind of operation the compiled kernels rely on (square
roots, ``acos``, ``exp``, ``sin``/``cos``, ``fmax``, branches).
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from plants import compile_cache
from plants.compile_cache import CFLAGS, LDLIBS, build_key
from plants.errors import InputError
from plants.registry import load_ship


def test_cache_key_includes_compiler_and_flags(monkeypatch: pytest.MonkeyPatch) -> None:
    key = "0123456789abcdef0123"
    base = build_key(key, "/usr/bin/cc")
    assert len(base) == 20 and base != key
    assert build_key(key, "/usr/bin/cc") == base
    assert build_key("0123456789abcdef0124", "/usr/bin/cc") != base
    assert build_key(key, "/opt/other/cc") != base
    monkeypatch.setattr(compile_cache, "CFLAGS", (*CFLAGS, "-ffast-math"))
    assert build_key(key, "/usr/bin/cc") != base
    monkeypatch.setattr(compile_cache, "CFLAGS", CFLAGS)
    monkeypatch.setattr(compile_cache, "LDLIBS", ())
    assert build_key(key, "/usr/bin/cc") != base
    monkeypatch.setattr(compile_cache, "LDLIBS", LDLIBS)
    assert build_key(key, "/usr/bin/cc") == base
    # an optimisation level other than the flags' -O3 is a different library
    assert build_key(key, "/usr/bin/cc", "-O3") == base
    assert len({build_key(key, "/usr/bin/cc", o) for o in ("-O1", "-O2", "-O3")}) == 3
    assert compile_cache.flags("-O1") == tuple("-O1" if f == "-O3" else f for f in CFLAGS)
    with pytest.raises(InputError, match="optimisation"):
        compile_cache.flags("-Ofast")


def test_no_flag_changes_a_value() -> None:
    for flag in CFLAGS:
        assert "fast-math" not in flag and "march" not in flag and "unsafe" not in flag
    assert "-ffp-contract=off" in CFLAGS


@pytest.mark.skipif(shutil.which("gcc") is None and shutil.which("cc") is None,
                    reason="no C compiler")
def test_compiled_rk4_step_equals_the_vm_bitwise(monkeypatch: pytest.MonkeyPatch) -> None:
    from workbench.dynamics.kernel import TrajectoryKernel

    monkeypatch.delenv("WORKBENCH_NO_COMPILE", raising=False)
    plant = load_ship("esso-osaka-3m")
    k = TrajectoryKernel(plant, free=("Nr",), compiled=False)
    vm = k.substep_function
    from plants.core import compile_function

    compiled = compile_function(vm)
    assert compiled.is_a("External")  # really the library, not the VM again
    rng = np.random.default_rng(7)
    theta = k.theta0
    for _ in range(100):
        x = np.array([0.0, 0.0, rng.uniform(-3.2, 3.2), rng.uniform(-0.5, 1.0),
                      rng.uniform(-0.2, 0.2), rng.uniform(-0.05, 0.05)])
        # rudder, propeller (both directions), thrusters, wind speed and direction, h
        c = np.array([rng.uniform(-0.6, 0.6), rng.uniform(-10, 10), rng.uniform(-5, 5),
                      rng.uniform(-5, 5), rng.uniform(0, 10), rng.uniform(-3.2, 3.2), 0.1])
        a = np.asarray(vm(x, c, theta)).ravel()
        b = np.asarray(compiled(x, c, theta)).ravel()
        assert np.all(np.isfinite(a))
        np.testing.assert_array_equal(b, a)
