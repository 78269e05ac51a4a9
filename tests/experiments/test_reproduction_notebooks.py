"""The reproduction's notebooks (every notebook in notebooks/ but the quickstart): each runs
against the committed tables of reproduction/ and every cell that draws a figure shows it as an
image. They are stored without outputs."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from subprocess_env import python_path

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = sorted(p for p in (ROOT / "notebooks").glob("*.ipynb") if p.stem != "quickstart")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_is_stored_without_outputs(path):
    for cell in nbformat.read(path, as_version=4).cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, path.name


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_every_figure_cell_shows_an_image(path, tmp_path, monkeypatch):
    monkeypatch.setenv("TUMBLER_REPO", str(ROOT))
    monkeypatch.setenv("PYTHONPATH", python_path())
    monkeypatch.setenv("MPLBACKEND", "Agg")  # what a headless run has; the notebook must cope
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path)}}).execute()  # fmt: skip
    figure_cells = [c for c in nb.cells if c.cell_type == "code" and "plt.show()" in c.source]
    assert figure_cells, f"{path.name} draws no figure"
    for cell in figure_cells:
        images = [o for o in cell.outputs if "image/png" in o.get("data", {})]
        assert images, f"{path.name}: a figure cell shows no image:\n{cell.source[:200]}"
        for o in cell.outputs:
            assert o.get("output_type") != "error", o
