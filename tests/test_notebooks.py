"""The tutorial notebooks execute top to bottom without error.

Each notebook in ``notebooks/`` runs in a fresh ``python3`` kernel (ipykernel of the running
interpreter: jupyter_client substitutes ``sys.executable`` for the kernelspec's ``python``),
with the kernel's working directory, IPython profile and Jupyter runtime files in a
temporary directory, ``MPLBACKEND=Agg``, and the repository root on ``PYTHONPATH`` so that
the packages import whether or not the project is pip-installed. A failing cell fails the
test with that cell's traceback. The notebooks' own checks (cells that assert the claims
their text makes) run as part of it.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError, CellTimeoutError

REPO_ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK_DIR = REPO_ROOT / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
CELL_TIMEOUT = 300
"""Seconds allowed per cell: catches a hang, not a slow machine (no timing is asserted)."""


def _snapshot(directory: Path) -> dict[str, float]:
    """Files under ``directory`` and their modification times."""
    return {str(p.relative_to(directory)): p.stat().st_mtime
            for p in directory.rglob("*") if p.is_file()}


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


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_top_to_bottom_without_error(path, tmp_path, monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("IPYTHONDIR", str(tmp_path / "ipython"))
    monkeypatch.setenv("JUPYTER_RUNTIME_DIR", str(tmp_path / "runtime"))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(
        [str(REPO_ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    workdir = tmp_path / "cwd"
    workdir.mkdir()
    nb = nbformat.read(path, as_version=4)
    before = _snapshot(NOTEBOOK_DIR)
    client = NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                            resources={"metadata": {"path": str(workdir)}})
    try:
        client.execute()
    except (CellExecutionError, CellTimeoutError) as err:
        message = re.sub(r"\x1b\[[0-9;]*m", "", str(err))      # drop ANSI colours
        pytest.fail(f"{path.name}: a cell failed\n{message}", pytrace=False)
    assert _snapshot(NOTEBOOK_DIR) == before, f"{path.name} wrote into notebooks/"
    n_code = sum(cell.cell_type == "code" for cell in nb.cells)
    executed = [cell.execution_count for cell in nb.cells if cell.cell_type == "code"]
    assert executed == list(range(1, n_code + 1)), "not every code cell ran, in order"
