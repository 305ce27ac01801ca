"""Every notebook in ``notebooks/`` runs top to bottom without error (nbclient, python3 kernel).

Each notebook is its own test; it runs with ``notebooks/`` as working directory so that
``../shared`` (records, references) is found when present. Notebooks assert their own
results (e.g. the autopilot notebook checks the heading is reached on the nonlinear plant),
so an executed notebook is a check, not a smoke run.

No notebook may force a matplotlib backend (a forced ``Agg`` shows no figure in
Jupyter). The backend is set from outside, in the kernel's environment: Jupyter's
own non-interactive inline backend, which renders each figure as a PNG output,
whatever ``MPLBACKEND`` the test process has. Each notebook must produce at least
one image (a notebook whose data are absent, metadata ``workbench.requires_data``,
is excused from the image check only then).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NB_DIR = Path(__file__).resolve().parents[1] / "notebooks"
NOTEBOOKS = sorted(NB_DIR.glob("*.ipynb"))


def test_notebooks_are_present():
    """The design notebooks of the issues exist (autopilot design at least)."""
    assert (NB_DIR / "autopilot_design.ipynb") in NOTEBOOKS


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path: Path):
    nb = nbformat.read(path, as_version=4)
    forced = [c.source for c in nb.cells if c.cell_type == "code" and "matplotlib.use(" in c.source]
    assert not forced, f"{path.name} forces a matplotlib backend"
    client = nbclient.NotebookClient(
        nb, timeout=600, kernel_name="python3",
        resources={"metadata": {"path": str(path.parent)}},
    )
    env = {**os.environ, "MPLBACKEND": INLINE}
    client.execute(env=env)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors, f"{path.name}: {errors[0].get('ename')}: {errors[0].get('evalue')}"
    images = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if "image/png" in (o.get("data") or {})]
    needs = nb.metadata.get("workbench", {}).get("requires_data")
    if not images and needs:
        from workbench.data.records import shared_data_dir

        if shared_data_dir() is None:
            pytest.skip(f"{path.name}: data {needs!r} absent, so no figure to check")
    assert images, f"{path.name}: no figure was shown (expected at least one image output)"


#: Jupyter's inline backend: non-interactive, renders figures as PNG outputs
INLINE = "module://matplotlib_inline.backend_inline"


def test_new_user_notebook_uses_only_the_public_api():
    # the notebook a new user starts from: `workbench`, `workbench.testing` and python-control
    nb = nbformat.read(NB_DIR / "bring_your_own_controller.ipynb", as_version=4)
    imports = [line.strip() for c in nb.cells if c.cell_type == "code"
               for line in c.source.splitlines() if line.startswith(("import ", "from "))]
    assert imports == ["import math", "import control", "import workbench as wb",
                       "from workbench.testing import assert_closed_loop, closed_loop_test"]
