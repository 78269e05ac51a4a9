"""``tumbler export``: LAMMPS dump (read back with a parser of the format, MDAnalysis and OVITO),
VTU (meshio), VTP (a parser of the format and OVITO) and H5MD in nm (MDAnalysis's H5MD reader).
The readers that are not installed are skipped (OVITO: ``pip install ovito``)."""

from __future__ import annotations

import base64
import os
import shutil
import subprocess
import sys
import warnings
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

from subprocess_env import subprocess_env
from tumbler.io.export import export, parse_frames

ENV = subprocess_env()


def parse_lammps_dump(path):
    """A strict reader of LAMMPS text dumps (docs.lammps.org/dump.html): the ITEM blocks in
    their order, per frame (time or None, step, box bounds, {column: values})."""
    lines = path.read_text().splitlines()
    frames, i = [], 0
    while i < len(lines):
        time = None
        if lines[i] == "ITEM: TIME":
            time, i = float(lines[i + 1]), i + 2
        assert lines[i] == "ITEM: TIMESTEP", lines[i]
        step = int(lines[i + 1])
        assert lines[i + 2] == "ITEM: NUMBER OF ATOMS"
        n = int(lines[i + 3])
        assert lines[i + 4].startswith("ITEM: BOX BOUNDS ")
        flags = lines[i + 4].split()[3:]
        bounds = [tuple(map(float, lines[i + 5 + k].split())) for k in range(3)]
        assert lines[i + 8].startswith("ITEM: ATOMS ")
        names = lines[i + 8].split()[2:]
        rows = [lines[i + 9 + k].split() for k in range(n)]
        assert all(len(r) == len(names) for r in rows)
        table = {c: np.array([float(r[j]) for r in rows]) for j, c in enumerate(names)}
        frames.append({"time": time, "step": step, "flags": flags, "bounds": bounds, **table})
        i += 9 + n
    return frames


def _file_arrays(path):
    with h5py.File(path, "r") as f:
        b = f["particles/beads"]
        return {k: b[k][()] for k in ("position/value", "velocity/value", "image/value",
                                       "angular_velocity/value", "position/step",
                                       "position/time", "species", "radius",
                                       "mass")}  # fmt: skip


def test_lammps_dump_of_a_frame_range(recorded_run, tmp_path):
    out = tmp_path / "run.dump"
    run = subprocess.run(
        [sys.executable, "-m", "tumbler", "export", str(recorded_run), "--format", "lammps-dump",
         "-o", str(out), "--frames", "1:3", "--time"],
        env=ENV, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    a = _file_arrays(recorded_run)
    frames = parse_lammps_dump(out)
    assert [fr["step"] for fr in frames] == list(a["position/step"][1:3])
    for k, fr in zip((1, 2), frames, strict=True):
        assert fr["time"] == a["position/time"][k]
        assert fr["flags"] == ["ff", "ff", "pp"]
        assert fr["bounds"] == [(-0.02, 0.02), (-0.02, 0.02), (-0.004, 0.004)]
        assert np.array_equal(fr["id"], np.arange(1, len(a["radius"]) + 1))
        assert np.array_equal(fr["type"], a["species"] + 1)
        x = np.column_stack([fr["x"], fr["y"], fr["z"]])
        assert np.array_equal(x, a["position/value"][k])  # %.17g: exact
        v = np.column_stack([fr["vx"], fr["vy"], fr["vz"]])
        assert np.array_equal(v, a["velocity/value"][k])
        w = np.column_stack([fr["omegax"], fr["omegay"], fr["omegaz"]])
        assert np.array_equal(w, a["angular_velocity/value"][k])
        assert np.array_equal(fr["iz"], a["image/value"][k, :, 2])
        assert np.array_equal(fr["radius"], a["radius"]) and np.array_equal(fr["mass"], a["mass"])


def test_mdanalysis_reads_the_lammps_dump(recorded_run, tmp_path):
    """MDAnalysis's dump reader: every frame, the types and masses (its dump topology), the
    velocities, and radius and angular velocity as additional columns."""
    mda = pytest.importorskip("MDAnalysis")
    out = export(recorded_run, tmp_path / "run.dump", "lammps-dump")[0]
    a = _file_arrays(recorded_run)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # MDAnalysis warns that it guesses dt, masses...
        u = mda.Universe(str(out), format="LAMMPSDUMP", additional_columns=True)
        assert len(u.atoms) == len(a["radius"]) and len(u.trajectory) == 4
        ts = u.trajectory[3]
    assert ts.data["step"] == a["position/step"][3]
    # MDAnalysis takes lengths as Angstrom (it knows no metre), stores float32 and puts the
    # origin at the box corner (xlo, ylo, zlo)
    corner = np.array([-0.02, -0.02, -0.004])
    assert np.allclose(ts.positions, a["position/value"][3] - corner, rtol=0, atol=1e-8)
    assert np.array_equal(u.atoms.types, (a["species"] + 1).astype(str))
    assert np.array_equal(u.atoms.masses, a["mass"])
    assert np.allclose(ts.velocities, a["velocity/value"][3], rtol=1e-6, atol=1e-12)
    assert np.array_equal(ts.data["radius"], a["radius"])
    w = np.column_stack([ts.data[f"omega{c}"] for c in "xyz"])
    assert np.array_equal(w, a["angular_velocity/value"][3])


def test_mdanalysis_reads_the_h5md_nm_export(recorded_run, tmp_path):
    """``--format h5md-nm``: MDAnalysis's H5MD reader opens the file alone, converts nm, m/s and
    s to its Angstrom, Angstrom/ps and ps, reads the observables of each frame, and takes the
    species and radii from the same file (add_TopologyAttr); its minimum image (every axis
    periodic for it) does not join beads across the drum's wall."""
    mda = pytest.importorskip("MDAnalysis")
    from MDAnalysis.lib.distances import distance_array

    out = export(recorded_run, tmp_path / "run.h5md", "h5md-nm")[0]
    a = _file_arrays(recorded_run)
    with h5py.File(recorded_run, "r") as f:
        q = f["observables/q/value"][()]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # MDAnalysis warns that it has no types to guess from
        u = mda.Universe(str(out))
    assert len(u.atoms) == len(a["radius"]) and len(u.trajectory) == 4
    with h5py.File(out, "r") as f:  # the recipe of docs/experiments.md
        g = f["particles/trajectory"]
        u.add_TopologyAttr("types", (g["species"][()] + 1).astype(str))
        u.add_TopologyAttr("radii", 10.0 * g["radius"][()])  # nm -> Angstrom
        omega = g["angular_velocity/value"][2]
    ts = u.trajectory[2]
    x = a["position/value"][2] * 1e10  # m -> Angstrom
    eps = np.finfo(np.float32).eps  # MDAnalysis holds float32
    assert np.allclose(ts.positions, x, rtol=0, atol=2 * eps * np.abs(x).max())
    v = a["velocity/value"][2] * 1e-2  # m/s -> Angstrom/ps
    assert np.allclose(ts.velocities, v, rtol=0, atol=2 * eps * np.abs(v).max())
    assert ts.time == pytest.approx(a["position/time"][2] * 1e12, rel=1e-12)  # s -> ps
    assert ts.data["step"] == a["position/step"][2] and ts.data["q"] == q[2]
    assert np.allclose(ts.dimensions, [8e8, 8e8, 8e7, 90, 90, 90])  # 2 D, 2 D, L [Angstrom]
    assert np.array_equal(u.atoms.types, (a["species"] + 1).astype(str))
    assert np.allclose(u.atoms.radii, a["radius"] * 1e10, rtol=1e-6)
    assert np.array_equal(omega, a["angular_velocity/value"][2])
    assert u.select_atoms("type 2").n_atoms == np.count_nonzero(a["species"] == 1) > 0
    ends = u.atoms[[int(np.argmin(x[:, 0])), int(np.argmax(x[:, 0]))]].positions
    across = distance_array(ends[:1], ends[1:], box=ts.dimensions)[0, 0]
    assert across == pytest.approx(np.linalg.norm(ends[1] - ends[0]), rel=1e-6)


def test_export_refuses_what_would_not_open(recorded_run, tmp_path):
    with pytest.raises(ValueError, match=r"\.h5md"):
        export(recorded_run, tmp_path / "run_nm.h5", "h5md-nm")
    with pytest.raises(ValueError, match="run file itself"):
        export(recorded_run, recorded_run, "lammps-dump")
    assert not (tmp_path / "run_nm.h5").exists()


def test_vtu_frames_and_collection(recorded_run, tmp_path):
    meshio = pytest.importorskip("meshio")
    written = export(recorded_run, tmp_path / "vtu" / "run.pvd", "vtu", frames="::2")
    assert [p.name for p in written] == ["run_000000.vtu", "run_000002.vtu", "run.pvd"]
    a = _file_arrays(recorded_run)
    for k, p in zip((0, 2), written, strict=False):
        m = meshio.read(p)
        assert np.array_equal(m.points, a["position/value"][k])
        assert m.cells[0].type == "vertex" and len(m.cells[0].data) == len(a["radius"])
        assert np.array_equal(m.point_data["velocity"], a["velocity/value"][k])
        assert np.array_equal(m.point_data["angular_velocity"], a["angular_velocity/value"][k])
        assert np.array_equal(m.point_data["radius"], a["radius"])
        assert np.array_equal(m.point_data["species"], a["species"])
    pvd = written[-1].read_text()
    assert 'file="run_000002.vtu"' in pvd and f'timestep="{float(a["position/time"][2])!r}"' in pvd
    single = export(recorded_run, tmp_path / "last.vtu", "vtu", frames="-1")
    assert single == [tmp_path / "last.vtu"]
    assert np.array_equal(meshio.read(single[0]).points, a["position/value"][-1])


@pytest.mark.parametrize(
    "text, expected",
    [(None, [0, 1, 2, 3]), ("1:3", [1, 2]), ("::2", [0, 2]), ("-1", [3]), ("2:", [2, 3])],
)
def test_parse_frames(text, expected):
    assert parse_frames(text, 4) == expected


@pytest.mark.parametrize("text", ["7", "5:9", "a:b", "::0", "1:2:3:4"])
def test_parse_frames_rejects(text):
    with pytest.raises(ValueError, match="frame"):
        parse_frames(text, 4)


def _vtk_arrays(path):
    """The point arrays of a VTK XML file written by tumbler (binary, UInt64 headers, little
    endian), by name, and its root element."""
    root = ET.parse(path).getroot()
    assert root.get("header_type") == "UInt64" and root.get("byte_order") == "LittleEndian"
    types = {"Float64": "<f8", "Int32": "<i4", "Int64": "<i8", "UInt8": "u1"}
    arrays = {}
    for item in root.iter("DataArray"):
        raw = base64.b64decode(item.text)
        size = int(np.frombuffer(raw[:8], "<u8")[0])
        data = np.frombuffer(raw[8 : 8 + size], types[item.get("type")])
        arrays[item.get("Name")] = data.reshape(-1, int(item.get("NumberOfComponents", "1")))
    return root, {k: v[:, 0] if v.shape[1] == 1 else v for k, v in arrays.items()}


def test_vtp_frames_hold_what_ovito_maps(recorded_run, tmp_path):
    """VTP PolyData of vertices with the arrays named as DEM codes name them (v, omega,
    radius, shapetype, mass, id), bitwise the file's, and a .pvd with the frame times."""
    written = export(recorded_run, tmp_path / "vtp" / "run.pvd", "vtp", frames="1:")
    assert [p.name for p in written] == [f"run_00000{k}.vtp" for k in (1, 2, 3)] + ["run.pvd"]
    a = _file_arrays(recorded_run)
    n = len(a["radius"])
    for k, p in zip((1, 2, 3), written, strict=False):
        root, arrays = _vtk_arrays(p)
        piece = root.find("PolyData/Piece")
        assert piece.get("NumberOfPoints") == piece.get("NumberOfVerts") == str(n)
        assert piece.get("NumberOfPolys") == piece.get("NumberOfLines") == "0"
        assert np.array_equal(arrays["connectivity"], np.arange(n))
        assert np.array_equal(arrays["offsets"], np.arange(1, n + 1))
        assert np.array_equal(arrays["Points"], a["position/value"][k])
        assert np.array_equal(arrays["v"], a["velocity/value"][k])
        assert np.array_equal(arrays["omega"], a["angular_velocity/value"][k])
        assert np.array_equal(arrays["radius"], a["radius"])
        assert np.array_equal(arrays["shapetype"], a["species"])
        assert np.array_equal(arrays["mass"], a["mass"]) and np.array_equal(arrays["id"], range(n))
    pvd = ET.parse(written[-1]).getroot().findall("Collection/DataSet")
    assert [d.get("file") for d in pvd] == [p.name for p in written[:-1]]
    assert [float(d.get("timestep")) for d in pvd] == list(a["position/time"][1:])


@pytest.mark.parametrize("fmt", ["lammps-dump", "vtp"])
def test_ovito_reads_every_frame(recorded_run, tmp_path, fmt):
    """OVITO (its Python module) reads the LAMMPS dump and the VTP collection: every frame, its
    time, the beads with their standard properties (Particle Type, Radius, Velocity, Angular
    Velocity, Mass). OVITO reads no VTU file (its VTK importers take VTP particles)."""
    io = pytest.importorskip("ovito.io")
    out = tmp_path / ("run.dump" if fmt == "lammps-dump" else "run.pvd")
    export(recorded_run, out, fmt, time=fmt == "lammps-dump")
    a = _file_arrays(recorded_run)
    pipeline = io.import_file(str(out))
    assert pipeline.source.num_frames == 4
    data = pipeline.compute(2)
    p = data.particles
    assert p.count == len(a["radius"])
    assert data.attributes["Time"] == a["position/time"][2]
    order = np.argsort(p["Particle Identifier"])  # OVITO keeps the file's order; ids say whose
    assert np.array_equal(np.asarray(p["Particle Identifier"])[order] - (fmt == "lammps-dump"),
                          np.arange(p.count))  # fmt: skip
    offset = 1 if fmt == "lammps-dump" else 0  # LAMMPS types are species + 1
    assert np.array_equal(np.asarray(p["Particle Type"])[order], a["species"] + offset)
    # VTP is binary (bitwise); OVITO parses the dump's 17 digits to within a unit of the last
    # place (2.2e-16 relative), not always to the nearest double
    rtol = 0.0 if fmt == "vtp" else 4.5e-16
    for name, key in (("Position", "position"), ("Velocity", "velocity"),
                      ("Angular Velocity", "angular_velocity")):  # fmt: skip
        assert np.allclose(np.asarray(p[name])[order], a[f"{key}/value"][2], rtol=rtol, atol=0)
    assert np.allclose(np.asarray(p["Radius"])[order], a["radius"], rtol=1e-7)  # float32
    assert np.allclose(np.asarray(p["Mass"])[order], a["mass"], rtol=rtol, atol=0)
    if fmt == "lammps-dump":
        assert tuple(data.cell.pbc) == (False, False, True)


def test_export_cli_errors(recorded_run, tmp_path):
    run = subprocess.run(
        [sys.executable, "-m", "tumbler", "export", str(recorded_run), "--format", "vtu",
         "-o", str(tmp_path / "x.vtu"), "--frames", "9"],
        env=ENV, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert run.returncode == 1 and "out of range" in run.stderr


def _export_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tumbler", "export", *args], env=ENV,
                          capture_output=True, text=True, timeout=120)  # fmt: skip


def test_export_refuses_to_overwrite_unless_force_and_never_its_input(recorded_run, tmp_path):
    """Before: ``export -o other.h5`` wrote VTU text or a dump over any file, exit 0. Now an
    existing file is refused unless --force (naming it, nothing written); the run file itself
    is refused even with --force, as are a FIFO and a frame file of a collection; --force
    replaces a regular file."""
    source, other = tmp_path / "e.h5", tmp_path / "other.h5"
    shutil.copyfile(recorded_run, source)
    shutil.copyfile(recorded_run, other)
    kept = {p: p.read_bytes() for p in (source, other)}
    for fmt in ("lammps-dump", "vtu"):
        r = _export_cli(str(source), "--format", fmt, "-o", str(other), "--frames", "-1")
        assert r.returncode == 1 and "use --force to replace" in r.stderr, r.stderr
        assert "Traceback" not in r.stderr
        r = _export_cli(str(source), "--format", fmt, "-o", str(source), "--force",
                        "--frames", "-1")  # fmt: skip
        assert r.returncode == 1 and "is the run file itself" in r.stderr, r.stderr
    (tmp_path / "vtu").mkdir()
    mine = tmp_path / "vtu" / "e_000001.vtu"
    mine.write_text("the user's own file\n")
    r = _export_cli(str(source), "--format", "vtu", "-o", str(tmp_path / "vtu" / "e.pvd"))
    assert r.returncode == 1 and "e_000001.vtu" in r.stderr, r.stderr
    assert mine.read_text() == "the user's own file\n"
    assert sorted(p.name for p in (tmp_path / "vtu").iterdir()) == ["e_000001.vtu"]
    fifo = tmp_path / "pipe.dump"
    os.mkfifo(fifo)
    r = _export_cli(str(source), "--format", "lammps-dump", "-o", str(fifo), "--force")
    assert r.returncode == 1 and "not a regular file" in r.stderr and fifo.is_fifo()
    assert {p: p.read_bytes() for p in (source, other)} == kept
    r = _export_cli(str(source), "--format", "lammps-dump", "-o", str(other), "--force")
    assert r.returncode == 0, r.stderr
    assert [fr["step"] for fr in parse_lammps_dump(other)] == list(
        _file_arrays(source)["position/step"]
    )
    assert other.stat().st_mode & 0o777 == 0o666 & ~_umask()  # a new file's permissions


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def test_a_failed_export_leaves_the_old_file_and_no_temporary(recorded_run, tmp_path,
                                                              monkeypatch):  # fmt: skip
    """Every export is written under a temporary name and renamed: a failure in the middle of
    a dump (here the second frame) leaves the replaced file byte for byte and no temporary
    file (before: the dump was truncated at once and left half written)."""
    from tumbler.io import export as export_module

    out = tmp_path / "run.dump"
    out.write_text("an older dump\n")
    real, calls = export_module._lammps_frame, []

    def failing(*args):
        calls.append(1)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(*args)

    monkeypatch.setattr(export_module, "_lammps_frame", failing)
    with pytest.raises(OSError, match="No space left"):
        export(recorded_run, out, "lammps-dump", force=True)
    assert out.read_text() == "an older dump\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.dump"]
