from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from subprocess_env import python_path
from tumbler.io import Trajectory

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "notebooks" / "quickstart.ipynb"


def test_notebook_is_stored_without_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None


@pytest.mark.parametrize("duration", ["0.4"])
def test_notebook_runs(tmp_path, duration, monkeypatch):
    """The quickstart notebook with a 0.4 s run (the full one: ``-m slow``)."""
    monkeypatch.setenv("TUMBLER_QUICKSTART_DURATION", duration)
    monkeypatch.setenv("PYTHONPATH", python_path())
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    ).execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if o.output_type == "error"]  # fmt: skip
    assert not errors
    with Trajectory(tmp_path / "quickstart.h5") as tr:  # the run it made is complete
        info = tr.summary()
    assert info["status"] == "complete" and info["n_frames"] >= 2
    assert info["time_range"][1] == pytest.approx(float(duration), rel=0.05)


@pytest.mark.slow
def test_notebook_full_run(tmp_path, monkeypatch):
    monkeypatch.delenv("TUMBLER_QUICKSTART_DURATION", raising=False)
    monkeypatch.setenv("PYTHONPATH", python_path())
    nb = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(
        nb, timeout=1200, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    ).execute()
