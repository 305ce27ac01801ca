"""The layout's import rules, as ARCHITECTURE.md states them, checked on the source.

- ``plants`` imports only ``plants``; ``controllers`` and ``observers`` import
  ``plants`` and themselves, never ``workbench`` and never each other.
- Inside ``workbench`` the library subpackages never import the CLI.
- No module imports another module's underscore names or reaches into another
  object's underscore attributes (``self``/``cls`` aside); an underscore module is
  imported only by its own package.
- Nothing in code, docs or notebooks refers to issue numbers or to files outside
  the repository.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("plants", "controllers", "observers", "workbench")
ALLOWED = {
    "plants": {"plants"},
    "controllers": {"plants", "controllers"},
    "observers": {"plants", "observers"},
    "workbench": {"plants", "controllers", "observers", "workbench"},
}


def _modules() -> list[tuple[str, Path]]:
    out = []
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            out.append((".".join(f.relative_to(ROOT).with_suffix("").parts), f))
    return out


def _imports(tree: ast.AST) -> list[tuple[int, str, list[str]]]:
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.extend((node.lineno, a.name, []) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.lineno, node.module, [a.name for a in node.names]))
    return out


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


@pytest.mark.parametrize("module,path", _modules(), ids=lambda v: str(v))
def test_import_rules(module: str, path: Path) -> None:
    """Each module imports only what its package may import (see the module docstring)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    top = module.split(".")[0]
    package = module.rsplit(".", 1)[0]
    bad = []
    for line, target, names in _imports(tree):
        root = target.split(".")[0]
        if root in PACKAGES and root not in ALLOWED[top]:
            bad.append(f"line {line}: {top} may not import {target}")
        if (top == "workbench" and not module.startswith(("workbench.cli", "workbench.__main__"))
                and target.startswith("workbench.cli")):
            bad.append(f"line {line}: library module imports the CLI ({target})")
        parts = target.split(".")
        if root in PACKAGES and any(_private(p) for p in parts):
            if target.rsplit(".", 1)[0] != package:
                bad.append(f"line {line}: imports the private module {target}")
        bad.extend(f"line {line}: imports the private name {target}.{n}"
                   for n in names if _private(n))
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _private(node.attr):
            # self/cls, and the standard library's documented underscore API (os._exit)
            if not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls", "os")):
                bad.append(f"line {node.lineno}: reaches into {ast.unparse(node)}")
    assert not bad, f"{module}:\n" + "\n".join(bad)


TEXT_GLOBS = ("**/*.py", "**/*.md", "**/*.ipynb", "**/*.toml", "Makefile", ".ci/run")
OUTSIDE = re.compile(r"\b(issue\s*#?\d+|closing note|DESIGN\.md|STYLE\.md|shared/reference|"
                     r"shared/seed)", re.IGNORECASE)


def _text_files() -> list[Path]:
    files: set[Path] = set()
    for g in TEXT_GLOBS:
        for f in ROOT.glob(g):
            rel = f.relative_to(ROOT).parts
            if rel[0] in (".venv", ".git", "demo_out", "campaigns", "build") or "egg-info" in rel[0]:
                continue
            if f.is_file():
                files.add(f)
    return sorted(files)


def test_text_is_self_contained() -> None:
    """No file refers to issue numbers, closing notes or notes outside the repository."""
    hits = []
    for f in _text_files():
        if f == Path(__file__).resolve():
            continue
        for i, line in enumerate(f.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            if OUTSIDE.search(line):
                hits.append(f"{f.relative_to(ROOT)}:{i}: {line.strip()[:100]}")
    assert not hits, "\n".join(hits)
