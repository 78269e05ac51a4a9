"""The XDMF sidecar opens in the tools physicists use: meshio (always) and ParaView's readers
(where ``pvpython`` is installed, e.g. Debian's ``python3-paraview``)."""

from __future__ import annotations

import json
import shutil
import subprocess
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

from tumbler.io import write_xdmf, xdmf_path


def test_xdmf_has_plain_hdf_items_and_the_drum(recorded_run):
    root = ET.parse(xdmf_path(recorded_run)).getroot()
    items = root.findall(".//DataItem")
    assert items and all(i.get("Format") == "HDF" for i in items)  # no HyperSlab
    grids = root.find("Domain").findall("Grid")
    assert [g.get("Name") for g in grids] == ["drum", "beads"]
    assert all(g.get("CollectionType") == "Temporal" for g in grids)
    assert len(grids[0]) == len(grids[1]) == 4  # the wall at every frame time


def test_meshio_reads_every_frame(recorded_run):
    meshio = pytest.importorskip("meshio")
    with h5py.File(recorded_run, "r") as f:
        beads = f["particles/beads"]
        x, v = beads["position/value"][()], beads["velocity/value"][()]
        t, radius, species = beads["position/time"][()], beads["radius"][()], beads["species"][()]
    with meshio.xdmf.TimeSeriesReader(xdmf_path(recorded_run)) as reader:
        points, cells = reader.read_points_cells()
        assert reader.num_steps == len(t) == 4
        assert np.array_equal(points, x[0])
        assert cells[0].type == "vertex" and len(cells[0].data) == len(radius)
        for k in range(reader.num_steps):
            time, point_data, _ = reader.read_data(k)
            assert time == t[k]
            assert np.array_equal(point_data["position"], x[k])
            assert np.array_equal(point_data["velocity"], v[k])
            assert np.array_equal(point_data["radius"], radius)
            assert np.array_equal(point_data["species"], species)


def test_xdmf_views_follow_a_truncated_file(recorded_run, tmp_path):
    """After a resume truncates the frames, the sidecar lists only the frames the file has."""
    copy = tmp_path / "copy.h5"
    shutil.copy(recorded_run, copy)
    with h5py.File(copy, "a") as f:
        for name in ("position", "velocity", "image"):
            for part in ("value", "step", "time"):
                f[f"particles/beads/{name}/{part}"].resize(2, axis=0)
    write_xdmf(copy)
    assert xdmf_path(copy).read_text().count("<Time ") == 2 * 2  # drum + beads
    with h5py.File(copy, "r") as f:
        assert sorted(k for k in f["tumbler/xdmf"] if k.startswith("frame")) == [
            "frame0",
            "frame1",
        ]
        assert np.array_equal(
            f["tumbler/xdmf/frame1/position"][()], f["particles/beads/position/value"][1]
        )


PV_SCRIPT = r"""
import json, sys
from paraview import simple, servermanager
out = {}
for name in ("Xdmf3ReaderS", "Xdmf3ReaderT", "XDMFReader"):
    if name == "XDMFReader":
        reader = simple.XDMFReader(FileNames=[sys.argv[1]])
    else:
        reader = getattr(simple, name)(FileName=[sys.argv[1]])
    reader.UpdatePipelineInformation()
    times = list(reader.TimestepValues)
    reader.UpdatePipeline(times[-1])
    data = servermanager.Fetch(reader)
    blocks = []
    it = data.NewIterator()
    it.InitTraversal()
    while not it.IsDoneWithTraversal():
        b = it.GetCurrentDataObject()
        pd = b.GetPointData()
        arrays = sorted(pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays()))
        pos = pd.GetArray("position")
        first = list(pos.GetTuple3(0)) if pos is not None else None
        blocks.append([b.GetNumberOfPoints(), b.GetNumberOfCells(), arrays, first])
        it.GoToNextItem()
    out[name] = {"times": len(times), "blocks": sorted(blocks)}
    simple.Delete(reader)
print("RESULT " + json.dumps(out))
"""


def test_paraview_readers_show_beads_and_drum(recorded_run, tmp_path):
    pvpython = shutil.which("pvpython")
    if pvpython is None:
        pytest.skip("pvpython not found (ParaView's Python, e.g. Debian's python3-paraview)")
    script = tmp_path / "pv_check.py"
    script.write_text(PV_SCRIPT)
    run = subprocess.run([pvpython, str(script), str(xdmf_path(recorded_run))],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    lines = [ln for ln in run.stdout.splitlines() if ln.startswith("RESULT ")]
    assert run.returncode == 0 and lines, run.stdout + run.stderr
    result = json.loads(lines[-1][len("RESULT ") :])
    with h5py.File(recorded_run, "r") as f:
        n = f["particles/beads/radius"].shape[0]
        last = f["particles/beads/position/value"][-1, 0].tolist()
    arrays = ["position", "radius", "species", "velocity"]
    for reader in ("Xdmf3ReaderS", "Xdmf3ReaderT", "XDMFReader"):
        got = result[reader]
        assert got["times"] == 4, reader
        drum, beads = got["blocks"]  # sorted: the wall has fewer points
        assert drum[:3] == [144, 72, []], reader
        assert beads[:3] == [n, n, arrays], reader
        assert beads[3] == pytest.approx(last, abs=1e-12), reader  # the last frame's beads
