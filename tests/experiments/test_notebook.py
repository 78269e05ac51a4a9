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
    errors = [
        o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"
    ]
    assert not errors
    with Trajectory(tmp_path / "quickstart.h5") as tr:  # the run it made is complete
        info = tr.summary()
    assert info["status"] == "complete" and info["n_frames"] >= 2
    assert info["time_range"][1] == pytest.approx(float(duration), rel=0.05)
    check_outputs(nb)


def _text(cell) -> str:
    out = []
    for o in cell.outputs:
        if o.output_type == "stream":
            out.append(o.text)
        elif "data" in o:
            out.append(o.data.get("text/plain", ""))
    return "".join(out)


def check_outputs(nb) -> None:
    """Every cell that draws shows an image; no progress bar printed as text; no warnings."""
    code = [c for c in nb.cells if c.cell_type == "code"]
    # cells that draw: a plot function called outside the import lines
    plotting = [c for c in code if any(("plot_" in ln or "_figure(" in ln) and "import" not in ln
                                       for ln in c.source.splitlines())]  # fmt: skip
    assert len(plotting) == 2
    for cell in plotting:
        images = [o for o in cell.outputs if "image/png" in o.get("data", {})]
        assert images, f"no image output from the cell:\n{cell.source}\n{_text(cell)}"
    for cell in code:
        text = _text(cell)
        assert "IProgress" not in text and "TqdmWarning" not in text, text
        assert "Warning" not in text, text
        # a text bar in a notebook prints every refresh on a new line
        assert text.count("%|") <= 2, text


@pytest.mark.slow
def test_notebook_full_run(tmp_path, monkeypatch):
    monkeypatch.delenv("TUMBLER_QUICKSTART_DURATION", raising=False)
    monkeypatch.setenv("PYTHONPATH", python_path())
    nb = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(
        nb, timeout=1200, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    ).execute()
    check_outputs(nb)
