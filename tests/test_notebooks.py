"""The tutorial notebooks are present and committed without outputs.

They are executed once, by the documentation build of ``tests/test_docs.py`` (myst-nb, a
fresh ``python3`` kernel per notebook, in a temporary working directory; a failing cell fails
the build with its traceback), which also checks that every code cell ran in order and that
the figures are on the published pages. The notebooks' own checks (cells that assert the
claims their text makes) run as part of that build.
"""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK_DIR = REPO_ROOT / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))


def test_the_three_tutorials_are_present():
    names = [p.name for p in NOTEBOOKS]
    assert names[:3] == ["01_learning_the_road.ipynb", "02_dr_cvar_constraints.ipynb",
                         "03_closed_loop_comparison.ipynb"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_is_committed_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    dirty = [i for i, cell in enumerate(nb.cells) if cell.cell_type == "code"
             and (cell.get("outputs") or cell.get("execution_count") is not None)]
    assert not dirty, f"{path.name}: clear the outputs of cells {dirty}"
