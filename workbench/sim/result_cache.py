"""Closed-loop runs kept for one session in a content-keyed folder (``WORKBENCH_RESULT_CACHE``).

:func:`cached_run` is :func:`workbench.sim.engine.run` of a scenario and a seed. When
the environment variable :data:`RESULT_CACHE_ENV` is unset (the default) it is only
that: every call computes. When it names a folder private to this user, a complete
run is kept there under a key, the SHA-256 of

- the scenario document (name, plant model, the validated data with every override,
  the overrides),
- the ship's parameter file (its bytes),
- the seed (``[scenario].seed`` when none is given),
- the source of the packages that compute a run (``plants``, ``controllers``,
  ``observers``, ``workbench``: every ``.py``, ``.toml`` and ``.c`` file),

and a later call with the same key reads the run back instead of computing it: the
log arrays bit for bit (``log.npz`` keeps float64 as is), the metrics, status, message
and summary (JSON floats round-trip exactly). The stored form is that of
:mod:`workbench.sim.results` plus ``cache.json`` (the key and the held controller
ticks, written with :func:`workbench.jsonio.atomic_write_json`); the run folder is
written under a temporary name and renamed whole, and a lock per key makes a second
process that asks for a run being computed wait for it and read it back.

The test suite sets the variable to a fresh private folder for one session
(``tests/conftest.py``), so that tests and notebooks that run the same closed loops
(the NMPC berthing runs, Imazu situations) compute each once. Runs with replaced
parts (objects) or that stopped early are not kept.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from workbench.jsonio import atomic_write_json, to_jsonable

__all__ = ["RESULT_CACHE_ENV", "cache_folder", "run_key", "cached_run"]

#: environment variable: a folder where :func:`cached_run` keeps runs (optional); the
#: same variable as :data:`workbench.data.ekf_tuning.RESULT_CACHE_ENV`
RESULT_CACHE_ENV = "WORKBENCH_RESULT_CACHE"

#: version of the stored form (part of every key)
_FORMAT = "run-cache-1"


def cache_folder() -> Path | None:
    """The folder :data:`RESULT_CACHE_ENV` names, or None (unset, or not private to this
    user: :func:`plants.compile_cache.check_private`)."""
    folder = os.environ.get(RESULT_CACHE_ENV)
    if not folder:
        return None
    from plants.compile_cache import check_private

    if check_private(Path(folder)) is not None:
        return None
    return Path(folder)


@functools.lru_cache(maxsize=1)
def _code_digest() -> str:
    """SHA-256 of the source files of the packages a run depends on (once per process)."""
    import controllers
    import observers
    import plants
    import workbench

    h = hashlib.sha256()
    for pkg in (plants, controllers, observers, workbench):
        root = Path(pkg.__file__).resolve().parent
        files = sorted(p for p in root.rglob("*") if p.suffix in (".py", ".toml", ".c")
                       and "__pycache__" not in p.parts and p.is_file())
        for p in files:
            h.update(f"{pkg.__name__}/{p.relative_to(root).as_posix()}".encode() + b"\0")
            h.update(p.read_bytes() + b"\0")
    return h.hexdigest()


def run_key(scenario: Any, seed: int | None = None) -> str:
    """The cache key of a run of ``scenario`` with ``seed`` (hex SHA-256).

    Parameters
    ----------
    scenario : Scenario or str
        A scenario, a built-in name or a TOML path.
    seed : int, optional
        Seed of the run (default ``[scenario].seed``).

    Returns
    -------
    str
    """
    from plants.errors import WorkbenchError
    from plants.registry import ship_file
    from workbench.sim.scenario import load_scenario

    sc = load_scenario(scenario)
    doc = {"format": _FORMAT, "name": sc.name, "plant_model": sc.plant_model,
           "data": sc.data, "overrides": sc.overrides,
           "seed": sc.seed if seed is None else int(seed)}
    h = hashlib.sha256(json.dumps(to_jsonable(doc), sort_keys=True).encode())
    try:
        h.update(ship_file(sc.data["ship"]["name"]).read_bytes())
    except (WorkbenchError, KeyError, TypeError, OSError):
        h.update(b"no ship file")
    h.update(_code_digest().encode())
    return h.hexdigest()


@contextlib.contextmanager
def _locked(path: Path) -> Iterator[None]:
    """An exclusive ``fcntl`` lock on ``path`` (created) while the block runs."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock (a run may be made twice)
        yield
        return
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


def _load(folder: Path, scenario: Any) -> Any:
    """The run stored in ``folder`` as :func:`cached_run` returns it."""
    from workbench.sim.results import load_result

    res = load_result(folder)
    meta = json.loads((folder / "cache.json").read_text())
    res.log.held_ticks = [int(k) for k in meta["held_ticks"]]
    res.files = []  # the caller wrote no file
    res.source = scenario
    return res


def _store(folder: Path, key: str, res: Any, scenario: Any) -> None:
    """Write ``res`` to ``folder`` whole: into a temporary folder, then one rename."""
    from workbench.sim.save import save_result

    tmp = Path(tempfile.mkdtemp(prefix=f".{key[:16]}.", dir=folder.parent))
    try:
        save_result(res, tmp, scenario)
        atomic_write_json(tmp / "cache.json", {"key": key, "held_ticks": res.log.held_ticks})
        os.rename(tmp, folder)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def cached_run(scenario: Any, seed: int | None = None) -> Any:
    """:func:`workbench.sim.engine.run` of ``scenario`` and ``seed``, read back from the
    session's cache folder when it holds the same run (see the module docstring).

    Parameters
    ----------
    scenario : Scenario or str
        A scenario, a built-in name or a TOML path.
    seed : int, optional
        Seed of the run's generator (default ``[scenario].seed``).

    Returns
    -------
    RunResult
        A fresh run's, or the stored one's: the same log, metrics, status, message and
        summary. A stored run has ``files = []``, ``source`` the scenario given and as
        ``plant`` the :class:`~workbench.sim.results.StoredPlant` the run recorded (its
        name, outline, length, beam, inputs and limits).

    Examples
    --------
    >>> import os, tempfile
    >>> import workbench as wb
    >>> sc = wb.load_scenario("cargo-nomoto2-heading").with_overrides({"scenario.duration": 5.0})
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     os.environ["WORKBENCH_RESULT_CACHE"] = folder
    ...     try:
    ...         a, b = wb.cached_run(sc, seed=3), wb.cached_run(sc, seed=3)
    ...     finally:
    ...         del os.environ["WORKBENCH_RESULT_CACHE"]
    >>> bool((a.log.X == b.log.X).all())
    True
    >>> a.metrics["heading_error_rms_deg"] == b.metrics["heading_error_rms_deg"]
    True
    """
    from workbench.sim.engine import run
    from workbench.sim.scenario import load_scenario

    root = cache_folder()
    if root is None:
        return run(scenario, seed=seed)
    sc = load_scenario(scenario)
    key = run_key(sc, seed)
    folder = root / f"run-{key[:32]}"
    with _locked(root / f"run-{key[:32]}.lock"):
        if (folder / "cache.json").is_file():
            return _load(folder, sc)
        res = run(sc, seed=seed)
        if res.status == "ok" and res.log.n_valid == res.log.t.shape[0]:
            _store(folder, key, res, sc)
        return res
