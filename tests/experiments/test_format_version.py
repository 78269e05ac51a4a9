"""The format version of tumbler's HDF5 files (tumbler.io.format): every writer stamps it; a file
of version 0 (what every file was before the version was recorded) reads as the current one and
resumes into a current-version file that ends bitwise as the current file's resume; a file of a
newer version is refused in one line by every reader, by a resume and by the command line.

Version-0 files are made here from current ones by hand, the way their writers left them: the
attribute removed and what version 0 lacked deleted or written the old way. "yesterday": the
layout just before the version (checkpoints without the fields fixed in time, whose checksum is
computed here as that writer did). "oldest": also the counts as an attribute, a variable-length
status, no error record, no materials, no sort_every (a run that never sorted), a fixed box,
step/time copied per series, no angular velocities in the frames, checkpoints without row ids,
pair springs and checksums.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest

import tumbler
import tumbler.cli
from subprocess_env import subprocess_env
from tumbler.continuation import resume
from tumbler.io import Trajectory, export_frames, read_checkpoint, recorded_observers, write_xdmf
from tumbler.io.format import ATTRIBUTE, FORMAT_VERSION, FormatVersionError
from tumbler.io.hdf5 import resume_point
from tumbler.simulation import STATE_FIELDS

from .conftest import small_config

#: What a version-0 checkpoint slot held, and the order of its checksum (that writer's).
V0_SLOT = ("position", "velocity", "angular_velocity", "force", "torque", "wall_spring",
           "end_spring0", "end_spring1", "image", "row_ids", "pair_spring_ids", "pair_spring",
           "time", "dt", "step", "n_samples", "n_frames")  # fmt: skip


def _v0_digest(g: h5py.Group) -> bytes:
    """The checksum of a slot as the version-0 writer computed it."""
    h = hashlib.sha256()
    for name in V0_SLOT:
        if name in g:
            a = np.ascontiguousarray(g[name][()])
            h.update(f"{name}:{a.dtype.str}:{a.shape};".encode())
            h.update(a.tobytes())
    return h.hexdigest().encode("ascii")


def to_version_0(path, oldest: bool) -> None:
    """Rewrite the current file ``path`` as its version-0 writer would have left it (module
    docstring)."""
    with h5py.File(path, "r+") as f:
        del f.attrs[ATTRIBUTE]
        for slot in (0, 1):
            g = f[f"tumbler/checkpoint/slot{slot}"]
            for name in list(g):
                if name not in (*V0_SLOT, "sha256"):  # radius, mass, species, material...
                    del g[name]
            if oldest:
                for name in ("row_ids", "pair_spring_ids", "pair_spring", "sha256"):
                    del g[name]
            elif bytes(g["sha256"][()]):
                g["sha256"][()] = np.bytes_(_v0_digest(g))
        if not oldest:
            return
        tb = f["tumbler"]
        counts = tb["committed"][()]
        del tb["committed"]
        tb.attrs["committed"] = counts
        status = tb["status"][()].rstrip(b"\0").decode()
        del tb["status"]
        tb.create_dataset("status", data=status, dtype=h5py.string_dtype())
        del tb["error"]
        beads = f["particles/beads"]
        del beads["material"]
        assert f["parameters/simulation"].attrs["sort_every"] == 0
        del f["parameters/simulation"].attrs["sort_every"]
        edges = beads["box/edges/value"][0]
        del beads["box/edges"]
        beads["box"].create_dataset("edges", data=edges)
        for name in ("velocity", "image"):
            for part in ("step", "time"):
                data = beads[f"{name}/{part}"][()]
                del beads[f"{name}/{part}"]
                beads[name].create_dataset(part, data=data, maxshape=(None,), chunks=(256,))
        del beads["angular_velocity"]
        del f["tumbler/xdmf"]


def _run(tmp_path, sort_every: int, settled) -> object:
    """A 0.06 s run of the settled bed (4 samples and frames), its file."""
    cfg = small_config(sort_every=sort_every)
    cfg.run.duration = 0.1
    experiment = tumbler.from_config(cfg, threads=1, fill=False)
    experiment.simulation.add_particles(settled.positions, settled.radii, settled.species,
                                        velocities=settled.velocities,
                                        angular_velocities=settled.angular_velocities)  # fmt: skip
    path = tmp_path / f"sort{sort_every}.h5"
    experiment.run(0.06, sample_interval=0.02, output=path, progress=False)
    if sort_every:
        assert not np.array_equal(experiment.simulation.ids, np.arange(len(settled.radii)))
    return path


@pytest.fixture(scope="module")
def runs(tmp_path_factory, settled_state):
    """{variant: the current file it is made from}: "yesterday" from a run that sorts its rows
    (every 100 steps), "oldest" from one that never does (version 0 had no row ids then)."""
    tmp = tmp_path_factory.mktemp("format")
    return {"yesterday": _run(tmp, 100, settled_state), "oldest": _run(tmp, 0, settled_state)}


def _copy(src, dst):
    shutil.copy(src, dst)
    return dst


def _info_json(path, capsys) -> dict:
    assert tumbler.cli.main(["info", str(path), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_every_writer_stamps_the_version(runs, tmp_path, capsys):
    """A run file, a resumed (rebuilt) file and an h5md-nm export carry format_version =
    FORMAT_VERSION on their root group; the readers and `tumbler info` report it."""
    path = _copy(runs["yesterday"], tmp_path / "r.h5")
    nm = export_frames(path, tmp_path / "r.h5md", "h5md-nm")[0]
    for p in (path, nm):
        with h5py.File(p, "r") as f:
            assert f.attrs[ATTRIBUTE] == FORMAT_VERSION and f.attrs[ATTRIBUTE].dtype.kind == "i"
    with Trajectory(path) as tr:
        assert tr.format_version == FORMAT_VERSION
        assert tr.summary()["format_version"] == FORMAT_VERSION
    assert _info_json(path, capsys)["format_version"] == FORMAT_VERSION
    with h5py.File(path, "r+") as f:  # a killed writer's file: the resume rebuilds it
        f["tumbler/status"][()] = np.bytes_(b"running")
    resume(path, until=0.08, progress=False)
    with h5py.File(path, "r") as f:
        assert f.attrs[ATTRIBUTE] == FORMAT_VERSION


def _frames_equal(a, b, spin: bool) -> None:
    for name in ("times", "steps", "positions", "velocities", "images", "radii", "species",
                 "masses", "ids"):  # fmt: skip
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    if spin:
        np.testing.assert_array_equal(a.angular_velocities, b.angular_velocities)
    else:
        assert b.angular_velocities is None
    assert a.observable_series.keys() == b.observable_series.keys()
    for name, (t, v) in a.observable_series.items():
        np.testing.assert_array_equal(t, b.observable_series[name][0])
        np.testing.assert_array_equal(v, b.observable_series[name][1])


def _states_equal(a, b) -> None:
    for name in ("wall_springs", "end_wall_springs", "pair_spring_pairs", "pair_springs"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert (a.time, a.step, a.dt) == (b.time, b.step, b.dt)
    for f in STATE_FIELDS:
        x, y = getattr(a, f.view), getattr(b, f.view)
        if y is None:  # declared after version 0: the engine's default, zero in these runs
            assert not np.any(x), f.name
        else:
            np.testing.assert_array_equal(x, y, err_msg=f.name)


@pytest.mark.parametrize("variant", ["yesterday", "oldest"])
def test_a_version_0_file_reads_as_the_original(runs, tmp_path, capsys, variant):
    """Through Trajectory, tumbler.open, tumbler info and read_checkpoint a version-0 copy
    gives the original's arrays and facts (the oldest without angular velocities in its
    frames: they were not recorded then)."""
    original = runs[variant]
    old = _copy(original, tmp_path / "old.h5")
    to_version_0(old, oldest=variant == "oldest")
    with h5py.File(old, "r") as f:
        assert ATTRIBUTE not in f.attrs
    spin = variant != "oldest"
    _frames_equal(tumbler.open(original), tumbler.open(old), spin)
    with Trajectory(original) as a, Trajectory(old) as b:
        assert b.format_version == 0 and a.format_version == FORMAT_VERSION
        assert (b.n_frames, b.status, b.error) == (a.n_frames, a.status, a.error)
        assert (a.n_frames, a.status, a.error) == (4, "complete", "")
        np.testing.assert_array_equal(a.box_edges(), b.box_edges())
        assert a.box_edges().shape == (4, 3)
        assert b.has_angular_velocities == spin
        summary_a, summary_b = a.summary(), b.summary()
    assert summary_b.pop("format_version") == 0
    assert summary_a.pop("format_version") == FORMAT_VERSION
    assert summary_a == {**summary_b, "file": summary_a["file"]}
    info_a, info_b = _info_json(original, capsys), _info_json(old, capsys)
    assert (info_a.pop("format_version"), info_b.pop("format_version")) == (FORMAT_VERSION, 0)
    assert info_a == {**info_b, "file": info_a["file"]}
    state_a, options_a = read_checkpoint(original)
    state_b, options_b = read_checkpoint(old)
    _states_equal(state_a, state_b)
    assert options_a.keys() == options_b.keys()
    assert options_a["sort_every"] == options_b["sort_every"]
    observers = [recorded_observers(p) for p in (original, old)]
    assert [vars(o) for o in observers[0]] == [vars(o) for o in observers[1]]


@pytest.mark.parametrize("variant", ["yesterday", "oldest"])
def test_a_version_0_file_resumes_to_a_current_version_file(runs, tmp_path, variant):
    """A resume of a version-0 file rewrites it into a current-version one (counts, status and
    error records, materials, sort_every, a box per frame, linked step/time, checkpoints with
    every field and a checksum) and continues bitwise as the resume of the original does."""
    oldest = variant == "oldest"
    current = _copy(runs[variant], tmp_path / "current.h5")
    old = _copy(runs[variant], tmp_path / "old.h5")
    to_version_0(old, oldest)
    resume(current, until=0.1, progress=False)
    resume(old, until=0.1, progress=False)
    with h5py.File(old, "r") as f, h5py.File(current, "r") as g:
        assert f.attrs[ATTRIBUTE] == FORMAT_VERSION
        tb = f["tumbler"]
        assert isinstance(tb.get("committed"), h5py.Dataset) and "committed" not in tb.attrs
        assert tb["status"].dtype.kind == "S" and tb["error"].dtype.kind == "S"
        assert np.array_equal(tb["committed"][()], g["tumbler/committed"][()])
        beads = f["particles/beads"]
        np.testing.assert_array_equal(beads["material"][()], g["particles/beads/material"][()])
        assert f["parameters/simulation"].attrs["sort_every"] == g["parameters/simulation"].attrs[
            "sort_every"]  # fmt: skip
        assert isinstance(beads["box/edges"], h5py.Group)
        np.testing.assert_array_equal(beads["box/edges/value"][()],
                                      g["particles/beads/box/edges/value"][()])  # fmt: skip
        for name in ("velocity", "image", "box/edges"):
            assert beads[f"{name}/step"].id == beads["position/step"].id  # hard links
        assert ("angular_velocity" in beads) != oldest
        for slot in (0, 1):  # both slots written since: the current layout, checksummed
            s, t = f[f"tumbler/checkpoint/slot{slot}"], g[f"tumbler/checkpoint/slot{slot}"]
            assert set(s) == set(t), slot
    for path in (current, old):  # complete: its last sample at its planned end, its checkpoint
        with h5py.File(path, "r") as f:  # valid (at the end, or at the last sort before it)
            plan = resume_point(path, f)
            end = int(f["parameters/run"].attrs["end_step"])
            assert plan["complete"] and end - 100 < plan["active"][1] <= end
        with Trajectory(path) as tr:
            assert tr.status == "complete" and tr.n_frames == 6
    _frames_equal(tumbler.open(current), tumbler.open(old), not oldest)
    _states_equal(read_checkpoint(current)[0], read_checkpoint(old)[0])


def test_the_upgrade_keeps_the_checkpoint_of_a_file_killed_after_it(runs, tmp_path):
    """The upgrade happens in the resume's copy, before it takes the file's name: the file
    then on disk (a run killed right after, before a step) is of the current version and
    resumes from the same checkpoint, verified by its new checksum."""
    from tumbler.io.hdf5 import TrajectoryWriter

    old = _copy(runs["yesterday"], tmp_path / "old.h5")
    to_version_0(old, oldest=False)
    before, _ = read_checkpoint(old)
    writer = TrajectoryWriter.reopen(old, recorded_observers(old))
    writer.file.close()  # killed: nothing more written, status "running"
    writer._release()
    with h5py.File(old, "r") as f:
        assert f.attrs[ATTRIBUTE] == FORMAT_VERSION
    after, _ = read_checkpoint(old)
    _states_equal(after, before)


def _newer(src, tmp_path):
    path = _copy(src, tmp_path / "newer.h5")
    with h5py.File(path, "r+") as f:
        f.attrs[ATTRIBUTE] = np.int64(FORMAT_VERSION + 1)
    return path


def test_a_newer_version_is_refused_in_one_line(runs, tmp_path):
    """Every reader and a resume refuse a file of version FORMAT_VERSION + 1 with one line
    naming both versions, and leave it as it was."""
    path = _newer(runs["yesterday"], tmp_path)
    before = path.read_bytes()
    readers = {
        "Trajectory": lambda: Trajectory(path),
        "open": lambda: tumbler.open(path),
        "read_checkpoint": lambda: read_checkpoint(path),
        "resume": lambda: resume(path, until=0.1, progress=False),
        "recorded_observers": lambda: recorded_observers(path),
        "write_xdmf": lambda: write_xdmf(path),
        "export": lambda: export_frames(path, tmp_path / "x.dump", "lammps-dump"),
    }
    for name, read in readers.items():
        with pytest.raises(FormatVersionError) as err:
            read()
        text = str(err.value)
        assert "\n" not in text, name
        assert f"version {FORMAT_VERSION + 1}" in text and f"0 to {FORMAT_VERSION}" in text, text
        assert str(path) in text, name
    assert path.read_bytes() == before
    assert not (tmp_path / "x.dump").exists()
    with h5py.File(path, "r+") as f:  # not a number at all: refused in one line too
        f.attrs[ATTRIBUTE] = "one"
    with pytest.raises(FormatVersionError, match="not a format version"):
        Trajectory(path)


def test_the_command_line_refuses_a_newer_version_with_exit_1(runs, tmp_path):
    """`tumbler info`, `tumbler run --resume`, `tumbler analyze` and `tumbler export` exit 1
    with one line on stderr naming both versions, no traceback."""
    path = _newer(runs["yesterday"], tmp_path)
    cfg = tmp_path / "cfg.toml"
    with Trajectory(runs["yesterday"]) as tr:
        cfg.write_text(tr.config_toml)
    commands = [
        ["info", path],
        ["run", cfg, "-o", path, "--resume", "--no-progress"],
        ["analyze", path],
        ["export", path, "--format", "lammps-dump", "-o", tmp_path / "x.dump"],
    ]
    for args in commands:
        r = subprocess.run([sys.executable, "-m", "tumbler.cli", *map(str, args)],
                           env=subprocess_env(), capture_output=True, text=True,
                           timeout=300)  # fmt: skip
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 1 and len(lines) == 1, (args, r.stderr)
        assert "Traceback" not in r.stderr and f"version {FORMAT_VERSION + 1}" in lines[0]
        assert f"versions 0 to {FORMAT_VERSION}" in lines[0], lines[0]
