"""The compile cache never loads a library it did not build and verify.

Each load runs in a subprocess: a truncated shared library that were mapped
would kill the process with SIGBUS, and that must not take pytest with it.
The reference is the function itself: ``f(x) = 2 x + 1`` must give 7 at x = 3
whichever way it is evaluated, and a planted library's constructor (which
writes a marker file when it is loaded) must never run.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

CHILD = textwrap.dedent("""
    import json, sys, warnings
    import casadi as ca
    from plants.core import compile_function
    x = ca.SX.sym("x")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        f = compile_function(ca.Function("cachetest", [x], [2 * x + 1]))
    print(json.dumps({"value": float(f(3)), "external": f.is_a("External"),
                      "warnings": [str(w.message) for w in caught]}))
""")

PLANTED = r"""
#include <stdio.h>
__attribute__((constructor)) static void planted(void) {
    FILE *f = fopen(MARKER, "w"); if (f) { fputs("ran", f); fclose(f); }
}
"""


def _child(cache: Path) -> dict:
    env = dict(os.environ, WORKBENCH_CACHE=str(cache), PYTHONPATH=str(ROOT))
    env.pop("WORKBENCH_NO_COMPILE", None)
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, f"child died ({out.returncode}): {out.stderr[-2000:]}"
    return json.loads(out.stdout.strip().splitlines()[-1])


def _planted_library(tmp: Path, marker: Path) -> bytes:
    src = tmp / "planted.c"
    src.write_text(PLANTED)
    lib = tmp / "planted.so"
    subprocess.run(["gcc", "-shared", "-fPIC", f'-DMARKER="{marker}"', str(src), "-o", str(lib)],
                   check=True, capture_output=True)
    return lib.read_bytes()


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """A private cache with the test function built once; returns (folder, lib, pointer)."""
    import shutil
    if shutil.which("gcc") is None:
        pytest.skip("no C compiler: the cache is not used")
    cache = tmp_path_factory.mktemp("cache") / "wb"
    first = _child(cache)
    assert first == {"value": 7.0, "external": True, "warnings": []}
    assert (cache.stat().st_mode & 0o777) == 0o700
    (pointer,) = cache.glob("cachetest_*.sha256")
    (lib,) = cache.glob("cachetest_*.so")
    return cache, lib.read_bytes(), pointer.read_text()


def _fresh(tmp_path: Path, built) -> tuple[Path, Path, Path]:
    import shutil
    cache0, lib_bytes, ptr_text = built
    cache = tmp_path / "wb"
    shutil.copytree(cache0, cache)
    os.chmod(cache, 0o700)
    (pointer,) = cache.glob("cachetest_*.sha256")
    (lib,) = cache.glob("cachetest_*.so")
    return cache, lib, pointer


def _forge(lib: Path, pointer: Path, planted: bytes) -> Path:
    """Put ``planted`` where a forged pointer says the library is; returns its path."""
    import hashlib
    digest = hashlib.sha256(planted).hexdigest()
    lib.unlink()
    target = lib.with_name(pointer.stem + f"-{digest[:16]}.so")
    target.write_bytes(planted)
    pointer.write_text(digest)
    return target


def _tamper(case: str, cache: Path, lib: Path, pointer: Path, planted: bytes) -> None:
    if case == "truncated":
        lib.write_bytes(lib.read_bytes()[:4096])
    elif case == "empty":
        lib.write_bytes(b"")
    elif case == "planted, pointer unchanged":
        lib.write_bytes(planted)
    elif case == "planted, pointer forged, folder group-writable":
        _forge(lib, pointer, planted)
        os.chmod(cache, 0o770)
    elif case == "planted, pointer forged, folder other-writable":
        _forge(lib, pointer, planted)
        os.chmod(cache, 0o777)
    elif case == "planted, pointer forged, library other-writable":
        os.chmod(_forge(lib, pointer, planted), 0o777)
    elif case == "planted, pointer forged, library owned by another user":
        if os.getuid() != 0:
            pytest.skip("chown to another user needs root")
        os.chown(_forge(lib, pointer, planted), 65534, 65534)
    elif case == "library is a symbolic link to a planted file":
        target = _forge(lib, pointer, planted)
        other = cache.parent / "elsewhere.so"
        target.rename(other)
        target.symlink_to(other)
    elif case == "library missing":
        lib.unlink()
    elif case == "pointer garbage":
        pointer.write_bytes(b"\xff\xfe not a digest")
    else:  # pragma: no cover
        raise AssertionError(case)


REBUILT = ["truncated", "empty", "planted, pointer unchanged",
           "planted, pointer forged, library other-writable",
           "planted, pointer forged, library owned by another user",
           "library is a symbolic link to a planted file", "pointer garbage",
           "library missing"]
REFUSED = ["planted, pointer forged, folder group-writable",
           "planted, pointer forged, folder other-writable"]


@pytest.mark.parametrize("case", REBUILT + REFUSED)
def test_tampered_library_is_never_loaded(case, built, tmp_path):
    cache, lib, pointer = _fresh(tmp_path, built)
    marker = tmp_path / "marker"
    planted = _planted_library(tmp_path, marker)
    _tamper(case, cache, lib, pointer, planted)
    out = _child(cache)
    assert not marker.exists(), "a planted library's code ran"
    assert out["value"] == 7.0
    assert len(out["warnings"]) == 1, out["warnings"]
    if case in REFUSED:
        assert not out["external"]  # CasADi's VM
        assert "refused" in out["warnings"][0] and "writable by group or others" in out["warnings"][0]
    else:
        assert out["external"]
        assert "rebuilt" in out["warnings"][0]
        again = _child(cache)  # the rebuilt library is then loaded without a word
        assert again == {"value": 7.0, "external": True, "warnings": []}


def test_foreign_cache_folder_is_refused(built, tmp_path):
    if os.getuid() != 0:
        pytest.skip("chown to another user needs root")
    cache, lib, pointer = _fresh(tmp_path, built)
    os.chown(cache, 65534, 65534)
    out = _child(cache)
    assert out["external"] is False and out["value"] == 7.0
    assert "owned by uid 65534" in out["warnings"][0]
