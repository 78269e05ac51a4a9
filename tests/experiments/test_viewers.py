"""The XDMF sidecar opens in the tools physicists use: meshio (always) and ParaView's readers
(where ``pvpython`` is installed, e.g. Debian's ``python3-paraview``; the README's snippet renders,
under ``xvfb-run`` where there is no display), from any folder, moved with its HDF5 file."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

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


def _moved_pair(recorded_run, tmp_path):
    """The run file and its XDMF copied together into ``tmp_path/data`` (a moved pair), and an
    empty sibling folder ``tmp_path/other`` to open them from."""
    data, other = tmp_path / "data", tmp_path / "other"
    data.mkdir()
    other.mkdir()
    shutil.copy(recorded_run, data / "run.h5")
    shutil.copy(xdmf_path(recorded_run), data / "run.xdmf")
    return data, other


def test_xdmf_names_the_h5_beside_it(recorded_run, tmp_path, monkeypatch):
    """Every DataItem names the HDF5 file by its bare name, so the pair reads wherever it is
    moved and from any current directory (an absolute path would break a moved pair)."""
    meshio = pytest.importorskip("meshio")
    data, other = _moved_pair(recorded_run, tmp_path)
    items = ET.parse(data / "run.xdmf").getroot().findall(".//DataItem")
    assert {i.text.split(":")[0] for i in items} == {"run.h5"}
    with h5py.File(recorded_run, "r") as f:
        last = f["particles/beads/position/value"][-1]
    for cwd, name in ((other, "../data/run.xdmf"), (data, "run.xdmf"), (tmp_path, "data/run.xdmf")):
        monkeypatch.chdir(cwd)
        with meshio.xdmf.TimeSeriesReader(name) as reader:
            reader.read_points_cells()
            assert np.array_equal(reader.read_data(3)[1]["position"], last), (cwd, name)


def _pvpython() -> list[str]:
    """The command that runs pvpython; skips where it is not installed."""
    pvpython = shutil.which("pvpython")
    if pvpython is None:
        pytest.skip("pvpython not found (ParaView's Python, e.g. Debian's python3-paraview)")
    return [pvpython]


@pytest.fixture(scope="module")
def display_env():
    """The environment for a pvpython script that renders: this one where there is a display,
    else one X server (Xvfb, 24-bit, -noreset) started for the module. One server that never
    resets: an X server resets when its last client leaves, and a script connecting during the
    reset fails ("bad X server connection"), as one xvfb-run per script did on a loaded
    machine."""
    if os.environ.get("DISPLAY"):
        yield dict(os.environ)
        return
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        pytest.skip("no display and no Xvfb to render with pvpython")
    read, write = os.pipe()
    server = subprocess.Popen([xvfb, "-displayfd", str(write), "-screen", "0", "1280x1024x24",
                               "-nolisten", "tcp", "-noreset"], pass_fds=(write,),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()  # written once the server accepts connections
    if not number:
        server.kill()
        pytest.skip("Xvfb did not start")
    try:
        yield {**os.environ, "DISPLAY": f":{number}"}
    finally:
        server.terminate()
        server.wait(timeout=30)


PV_SCRIPT = r"""
import json, os, sys
from paraview import simple, servermanager
out = []
for cwd, name, filename in json.loads(sys.argv[1]):
    os.chdir(cwd)
    if name == "XDMFReader":
        reader = simple.XDMFReader(FileNames=[filename])
    else:
        reader = getattr(simple, name)(FileName=[filename])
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
        first = [list(pd.GetArray(a).GetTuple3(0)) if pd.GetArray(a) is not None else None
                 for a in ("position", "angular_velocity")]
        blocks.append([b.GetNumberOfPoints(), b.GetNumberOfCells(), arrays, *first])
        it.GoToNextItem()
    out.append({"case": [cwd, name, filename], "times": len(times), "blocks": sorted(blocks)})
    simple.Delete(reader)
print("RESULT " + json.dumps(out))
"""


def test_paraview_readers_show_beads_and_drum(recorded_run, tmp_path):
    """Each of ParaView's readers opens the XDMF given with its folder in every form (./name,
    dir/name, ../dir/name from another folder, an absolute path; the legacy reader also a bare
    name) and shows the wall and the last frame's beads with their arrays."""
    command = _pvpython()
    data, other = _moved_pair(recorded_run, tmp_path)
    script = tmp_path / "pv_check.py"
    script.write_text(PV_SCRIPT)
    forms = [(data, "./run.xdmf"), (tmp_path, "data/run.xdmf"), (other, "../data/run.xdmf"),
             ("/", str(data / "run.xdmf"))]  # fmt: skip
    readers = ("Xdmf3ReaderS", "Xdmf3ReaderT", "XDMFReader")
    cases = [(str(cwd), r, name) for cwd, name in forms for r in readers]
    cases.append((str(data), "XDMFReader", "run.xdmf"))
    run = subprocess.run(
        [*command, str(script), json.dumps(cases)], capture_output=True, text=True, timeout=300
    )
    lines = [ln for ln in run.stdout.splitlines() if ln.startswith("RESULT ")]
    assert run.returncode == 0 and lines, run.stdout + run.stderr
    result = json.loads(lines[-1][len("RESULT ") :])
    with h5py.File(recorded_run, "r") as f:
        n = f["particles/beads/radius"].shape[0]
        last = f["particles/beads/position/value"][-1, 0].tolist()
        last_w = f["particles/beads/angular_velocity/value"][-1, 0].tolist()
    arrays = ["angular_velocity", "position", "radius", "species", "velocity"]
    assert [got["case"] for got in result] == [list(c) for c in cases]
    for got in result:
        case = got["case"]
        assert got["times"] == 4, case
        drum, beads = got["blocks"]  # sorted: the wall has fewer points
        assert drum[:3] == [144, 72, []], case
        assert beads[:3] == [n, n, arrays], case
        assert beads[3] == pytest.approx(last, abs=1e-12), case  # the last frame's beads
        assert beads[4] == pytest.approx(last_w, rel=1e-12, abs=1e-12), case


def test_xdmf3_readers_misread_a_bare_file_name(recorded_run, tmp_path):
    """What the README works around (VTK builds Xdmf3 with XDMF_NO_REALPATH): given a bare
    "run.xdmf", ParaView's Xdmf3 readers look for "run.xdmfrun.h5" and abort. If this fails,
    a ParaView has mended it: drop the warning from README.md and tumbler/io/xdmf.py."""
    command = _pvpython()
    data, _ = _moved_pair(recorded_run, tmp_path)
    script = tmp_path / "bare.py"
    script.write_text(
        "from paraview import simple\nsimple.Xdmf3ReaderT(FileName=['run.xdmf']).UpdatePipeline()\n"
    )
    run = subprocess.run(
        [*command, str(script)], cwd=data, capture_output=True, text=True, timeout=120
    )
    assert run.returncode != 0 and "run.xdmfrun.h5" in run.stdout + run.stderr


def readme_pvpython_snippet() -> str:
    """The README's pvpython code block, as written."""
    text = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    snippets = [b for b in blocks if "paraview.simple" in b]
    assert len(snippets) == 1, "README.md should hold one pvpython snippet"
    return snippets[0]


def _species_colours(png):
    """Pixels coloured as each species (ParaView's default map: blue for 0, red for 1)."""
    import matplotlib.image

    rgb = matplotlib.image.imread(png)[..., :3]
    r, b = rgb[..., 0], rgb[..., 2]
    return int(np.count_nonzero(b > r + 0.3)), int(np.count_nonzero(r > b + 0.3))


@pytest.mark.parametrize("where", ["beside", "elsewhere"])
def test_readme_pvpython_snippet_runs(recorded_run, tmp_path, where, display_env):
    """The README's snippet, pasted as written next to run.xdmf (and, from another folder,
    with the relative path to it): rc 0 and a picture of both species."""
    command = _pvpython()
    data, other = _moved_pair(recorded_run, tmp_path)
    snippet = readme_pvpython_snippet()
    assert '"run.xdmf"' in snippet
    cwd = data if where == "beside" else other
    if where == "elsewhere":
        snippet = snippet.replace('"run.xdmf"', '"../data/run.xdmf"')
    script = tmp_path / "readme_snippet.py"
    script.write_text(snippet)
    run = subprocess.run([*command, str(script)], cwd=cwd, capture_output=True, text=True,
                         timeout=300, env=display_env)  # fmt: skip
    assert run.returncode == 0, run.stdout + run.stderr
    small, large = _species_colours(cwd / "run.png")
    assert small > 1000 and large > 1000, (small, large)


PV_VTU = r"""
import json, sys
from paraview import simple, servermanager
out = []
for name, filename in json.loads(sys.argv[1]):
    reader = getattr(simple, name)(FileName=[filename])
    reader.UpdatePipelineInformation()
    times = list(reader.TimestepValues)
    reader.UpdatePipeline(times[-1] if times else 0.0)
    data = servermanager.Fetch(reader)
    pd = data.GetPointData()
    arrays = sorted(pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays()))
    out.append([data.GetNumberOfPoints(), arrays, list(data.GetPoint(0)), len(times)])
print("RESULT " + json.dumps(out))
"""


def test_paraview_reads_the_vtu_export(recorded_run, tmp_path):
    """The VTU files meshio writes (tumbler export --format vtu) open in ParaView's own
    readers, a frame alone and the .pvd collection of every frame: every bead, every array,
    the last frame's first bead where the run file has it."""
    from tumbler.io.export import export

    command = _pvpython()
    single = export(recorded_run, tmp_path / "last.vtu", "vtu", frames="-1")[0]
    collection = export(recorded_run, tmp_path / "all" / "run.pvd", "vtu")[-1]
    script = tmp_path / "pv_vtu.py"
    script.write_text(PV_VTU)
    cases = [("XMLUnstructuredGridReader", str(single)), ("PVDReader", str(collection))]
    run = subprocess.run([*command, str(script), json.dumps(cases)], capture_output=True,
                         text=True, timeout=300)  # fmt: skip
    lines = [ln for ln in run.stdout.splitlines() if ln.startswith("RESULT ")]
    assert run.returncode == 0 and lines, run.stdout + run.stderr
    result = json.loads(lines[-1][len("RESULT ") :])
    with h5py.File(recorded_run, "r") as f:
        n = f["particles/beads/radius"].shape[0]
        frames = f["particles/beads/position/value"].shape[0]
        first = f["particles/beads/position/value"][-1, 0].tolist()
    arrays = ["angular_velocity", "id", "mass", "radius", "species", "velocity"]
    (points, got, point, _), (points_c, got_c, point_c, times) = result
    assert (points, got, points_c, got_c) == (n, arrays, n, arrays)
    assert point == pytest.approx(first, abs=1e-12) and point_c == pytest.approx(first, abs=1e-12)
    assert times == frames
