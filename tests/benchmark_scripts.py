"""The scripts of ``benchmarks/`` imported as modules, for the tests that check what they
render or state (their ``main`` is not run).

Not a test module: the tests import :func:`load` (the tests directory is on the import
path, as for every test module without a package).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]


def load(name: str) -> ModuleType:
    """``benchmarks/<name>.py`` as a module, imported once per process.

    Parameters
    ----------
    name : str
        The script's file name without ``.py``.

    Returns
    -------
    module
        Registered in :data:`sys.modules` as ``benchmarks_script_<name>`` (dataclasses and
        pickling need a registered module); the scripts import their siblings by name, so
        ``benchmarks/`` is put on the import path.
    """
    key = f"benchmarks_script_{name}"
    if key in sys.modules:
        return sys.modules[key]
    bench = str(ROOT / "benchmarks")
    if bench not in sys.path:
        sys.path.insert(0, bench)
    path = ROOT / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(key, path)
    if spec is None or spec.loader is None:
        raise FileNotFoundError(f"no script {path}")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[key] = mod
    spec.loader.exec_module(mod)
    return mod
