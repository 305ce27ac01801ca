"""The campaign store: ``manifest.json`` + ``runs/<run_id>.json``, atomic writes.

See :mod:`workbench.campaign.runner` for the format; the seals and the lock are
in :mod:`workbench.campaign.guard`.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from plants.errors import InputError
from workbench.campaign.variants import canonical as _canonical
from workbench.jsonio import atomic_write_json

#: format tag of manifests and run files
FORMAT = "workbench-campaign/1"


def scenario_fingerprint(scenario: Any) -> str:
    """SHA-256 (16 hex digits) of the scenario's validated data as canonical JSON."""
    data = getattr(scenario, "data", scenario)
    return hashlib.sha256(_canonical(data).encode()).hexdigest()[:16]


class CampaignStore:
    """One directory: ``manifest.json`` + ``runs/<run_id>.json`` (atomic writes).

    Parameters
    ----------
    root : str or Path
        The store directory (created if missing).
    """

    def __init__(self, root: str | os.PathLike[str]) -> None:
        self.root = Path(root)
        self.runs_dir = self.root / "runs"
        self.manifest_path = self.root / "manifest.json"

    # manifest ---------------------------------------------------------------
    def read_manifest(self) -> dict[str, Any] | None:
        """The manifest, or None if the store has none yet."""
        if not self.manifest_path.is_file():
            return None
        try:
            doc = json.loads(self.manifest_path.read_text(encoding="utf-8"))
        except (OSError, ValueError, RecursionError) as exc:  # ValueError: JSON and UTF-8
            raise InputError(f"campaign store {self.root}: manifest {self.manifest_path} "
                             f"unreadable ({exc})") from None
        if not isinstance(doc, dict):
            raise InputError(f"campaign store {self.root}: manifest {self.manifest_path} is not "
                             "a JSON object")
        return doc

    def open(self, manifest: Mapping[str, Any]) -> None:
        """Create the store or check that it holds this campaign; write the manifest.

        Raises
        ------
        InputError
            The directory holds a campaign of other scenario data or other axes.
        """
        old = self.read_manifest()
        if old is None and any((self.root / f).is_file() for f in ("result.json", "log.npz")):
            raise InputError(
                f"campaign store {self.root} is the directory of a single run (result.json, "
                "log.npz of workbench run --out), not a campaign store: writing the campaign "
                "there would mix the two; choose another --out directory")
        if old is None and self.runs_dir.is_dir() and any(self.runs_dir.glob("*.json")):
            raise InputError(
                f"campaign store {self.root} holds run records but no manifest.json: its runs "
                "cannot be attributed to this campaign; choose another --out directory")
        if old is not None:
            for key in ("scenario_fingerprint", "axes"):
                if _canonical(old.get(key)) != _canonical(manifest.get(key)):
                    raise InputError(
                        f"campaign store {self.root} holds another campaign ({key} differs: "
                        f"{old.get(key)!r} there, {manifest.get(key)!r} now); expected the "
                        f"same scenario and --vary axes, or another --out directory"
                    )
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        for tmp in self.runs_dir.glob(".*.tmp"):  # left by an interrupted write
            with contextlib.suppress(OSError):
                tmp.unlink()
        self.write_manifest(manifest)

    def write_manifest(self, manifest: Mapping[str, Any]) -> None:
        """Write the manifest atomically (``updated`` set to now, UTC)."""
        m = dict(manifest)
        m["format"] = FORMAT
        m["updated"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        self.root.mkdir(parents=True, exist_ok=True)
        atomic_write_json(self.manifest_path, m)

    # runs -------------------------------------------------------------------
    def run_path(self, run_id: str) -> Path:
        """File of one run's record."""
        return self.runs_dir / f"{run_id}.json"

    def write_run(self, record: Mapping[str, Any]) -> None:
        """Write one record atomically (temp file + :func:`os.replace`)."""
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_json(self.run_path(str(record["run_id"])), record)

    def read_run(self, run_id: str) -> dict[str, Any] | None:
        """One record, or None if missing or unreadable (then it is run again)."""
        p = self.run_path(run_id)
        try:
            rec = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, ValueError, RecursionError):  # ValueError: JSON and UTF-8 errors
            return None
        return rec if isinstance(rec, dict) and rec.get("run_id") == run_id else None

    def records(self, run_ids: Iterable[str] | None = None) -> list[dict[str, Any]]:
        """Records of the given run ids (those present), else of every run file."""
        if run_ids is None:
            run_ids = sorted(p.stem for p in self.runs_dir.glob("*.json"))
        out = []
        for rid in run_ids:
            rec = self.read_run(rid)
            if rec is not None:
                out.append(rec)
        return out


def default_out_dir(scenario_name: str, fingerprint: str, axes: Any, base_seed: int) -> Path:
    """``campaigns/<scenario>-<8 hex>``: the same command finds the same store."""
    key = _canonical({"f": fingerprint, "axes": axes, "seed": base_seed})
    return Path("campaigns") / f"{scenario_name}-{hashlib.sha256(key.encode()).hexdigest()[:8]}"
