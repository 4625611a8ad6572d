"""The notebooks run from top to bottom (quick mode, headless plots); their committed outputs are empty."""

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).parents[2] / "notebooks").glob("*.ipynb"))
SLOW_NOTEBOOKS = {"02_allocation_walkthrough.ipynb", "04_accepting_measured_parts.ipynb"}
"""Run under ``-m slow`` (46 s and 14 s of the default suite's 10 min in quick mode)."""


@pytest.mark.notebook
@pytest.mark.parametrize("path", [pytest.param(p, marks=pytest.mark.slow) if p.name in SLOW_NOTEBOOKS else p
                                  for p in NOTEBOOKS], ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs(path, monkeypatch, tmp_path):
    nb = nbformat.read(path, as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), "commit notebooks stripped"
    monkeypatch.setenv("WAVETOL_QUICK", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    errors = [o for c in nb.cells for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors


ALLOWED_IMPORTS = {"import allocator", "import surrogate", "import os", "import numpy as np",
                   "import matplotlib.pyplot as plt"}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebooks_use_the_public_api(path):
    """One import per package: a notebook reaches wavetol through ``allocator`` and ``surrogate`` only."""
    nb = nbformat.read(path, as_version=4)
    lines = [ln.strip() for c in nb.cells if c.cell_type == "code" for ln in c.source.splitlines()]
    imports = {ln for ln in lines if ln.startswith(("import ", "from "))}
    assert imports <= ALLOWED_IMPORTS, imports - ALLOWED_IMPORTS
    assert imports & {"import allocator", "import surrogate"}
