"""The CI's work units (``tests/conftest.py``): every unit named in ``LONGEST_FIRST``
exists, so a renamed test file or notebook cannot silently drop out of the order."""

from __future__ import annotations

from pathlib import Path

from conftest import LONGEST_FIRST

ROOT = Path(__file__).resolve().parents[1]


def test_longest_first_names_existing_units() -> None:
    # reference: the files on disk (test files under tests/, notebooks under notebooks/)
    missing = [u for u in LONGEST_FIRST
               if not (ROOT / "notebooks" / f"{u.removeprefix('notebook-')}.ipynb").is_file()
               and not (ROOT / u).is_file()]
    assert not missing
    assert len(set(LONGEST_FIRST)) == len(LONGEST_FIRST)
