"""The run file against H5MD 1.1 (https://www.nongnu.org/h5md/), read with h5py and pyh5md."""

from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest

import tumbler
from tumbler.continuation import resume
from tumbler.io import Trajectory, h5md
from tumbler.io.export import export

from .conftest import small_config

SERIES = ("velocity", "angular_velocity", "image", "box/edges")


def _is_fixed_string(attrs, name):
    dtype = attrs.get_id(name).dtype
    info = h5py.check_string_dtype(dtype)
    return info is not None and info.length is not None


def test_step_and_time_are_hard_links_to_position(recorded_run):
    with h5py.File(recorded_run, "r") as f:
        beads = f["particles/beads"]
        for name in SERIES:
            for part in ("step", "time"):
                assert beads[f"{name}/{part}"] == beads[f"position/{part}"], (name, part)
        n = beads["position/step"].shape[0]
        assert n == 4
        for name in SERIES:
            assert beads[f"{name}/value"].shape[0] == n
        assert np.all(beads["box/edges/value"][()] == [0.04, 0.04, 0.008])


def test_h5md_group_units_and_fixed_length_strings(recorded_run):
    with h5py.File(recorded_run, "r") as f:
        h = f["h5md"]
        assert list(h.attrs["version"]) == [1, 1]
        assert h["author"].attrs["name"] == b"Ada Lovelace"
        assert h["author"].attrs["email"] == b"ada@example.org"
        assert h["creator"].attrs["name"] == b"tumbler"
        units = h["modules/units"]
        assert list(units.attrs["version"]) == [1, 0] and units.attrs["system"] == b"SI"
        for obj, name in (
            (h["author"], "name"),
            (h["creator"], "version"),
            (f["particles/beads/box"], "boundary"),
        ):
            assert _is_fixed_string(obj.attrs, name), name
        assert list(f["particles/beads/box"].attrs["boundary"]) == [b"none", b"none", b"periodic"]
        units_seen = {}

        def collect(name, obj):  # returns None: visititems goes on
            if "unit" in obj.attrs:
                units_seen[name] = obj.attrs["unit"]

        f.visititems(collect)
        assert units_seen["particles/beads/position/value"] == b"m"
        assert units_seen["particles/beads/velocity/value"] == b"m s-1"
        assert f["particles/beads/position/time"].attrs["unit"] == b"s"  # visited once, linked
        for name in units_seen:
            assert _is_fixed_string(f[name].attrs, "unit"), name


def test_pyh5md_opens_the_file(recorded_run):
    pyh5md = pytest.importorskip("pyh5md")
    with h5py.File(recorded_run, "r") as raw:
        x = raw["particles/beads/position/value"][()]
        t = raw["particles/beads/position/time"][()]
    f = pyh5md.File(str(recorded_run), "r")  # checks the h5md, author and creator groups
    try:
        beads = f.particles_group("beads")
        pos = pyh5md.element(beads, "position")
        vel = pyh5md.element(beads, "velocity")
        edges = pyh5md.element(beads["box"], "edges")
        assert pos.element_type == vel.element_type == edges.element_type == "TimeElement"
        assert np.array_equal(pos.value[()], x)
        assert np.array_equal(vel.time[()], t) and np.array_equal(pos.step[()], vel.step[()])
        assert edges.value.shape == (4, 3)
        assert pyh5md.element(beads, "species").element_type == "FixedElement"
    finally:
        f.close()


@pytest.mark.parametrize(
    "text, expected",
    [
        ("Ada Lovelace <ada@example.org>", ("Ada Lovelace", "ada@example.org")),
        ("  Emmy Noether ", ("Emmy Noether", None)),
        ("<solo@example.org>", ("solo@example.org", "solo@example.org")),
    ],
)
def test_author_parsing(text, expected):
    assert h5md.parse_author(text) == expected


def test_default_author_from_the_environment(monkeypatch):
    monkeypatch.setenv("TUMBLER_AUTHOR", "Lise Meitner <lise@example.org>")
    assert h5md.parse_author(None) == ("Lise Meitner", "lise@example.org")
    monkeypatch.delenv("TUMBLER_AUTHOR")
    name, _ = h5md.parse_author(None)
    assert name and name != "tumbler user"
    with pytest.raises(ValueError, match="author"):
        h5md.parse_author("  ")


def test_files_of_the_earlier_layout_still_resume(recorded_run, tmp_path):
    """Files written before (format version 0): step/time copied per series, a fixed box, no
    XDMF views."""
    old = tmp_path / "old.h5"
    shutil.copy(recorded_run, old)
    with h5py.File(old, "a") as f:
        del f.attrs["format_version"]  # such a file has no version (tumbler.io.format)
        beads = f["particles/beads"]
        for name in ("velocity", "image"):
            for part in ("step", "time"):
                data = beads[f"{name}/{part}"][()]
                del beads[f"{name}/{part}"]
                beads[name].create_dataset(part, data=data, maxshape=(None,), chunks=(256,))
        del beads["box/edges"]
        beads["box"].create_dataset("edges", data=[0.04, 0.04, 0.008])
        del beads["angular_velocity"]  # frames without angular velocities
        del f["tumbler/xdmf"]
    res = resume(old, until=0.1, progress=False)
    assert res.simulation.time == pytest.approx(0.1, abs=1e-4)
    with h5py.File(old, "r") as f:
        beads = f["particles/beads"]
        steps = beads["position/step"][()]
        assert len(steps) == 6 and np.array_equal(beads["velocity/step"][()], steps)
        assert np.array_equal(beads["image/time"][()], beads["position/time"][()])
        assert beads["velocity/value"].shape[0] == 6 and "frame5" in f["tumbler/xdmf"]
        assert (
            "angular_velocity" not in beads and "angular_velocity" not in f["tumbler/xdmf/frame5"]
        )
    assert "angular_velocity" not in old.with_suffix(".xdmf").read_text()
    with Trajectory(old) as tr:
        assert not tr.has_angular_velocities
        with pytest.raises(ValueError, match="before frames held angular velocities"):
            tr.angular_velocity(0)
    dump = export(old, tmp_path / "old.dump", "lammps-dump", frames="-1")[0]
    assert "omegax" not in dump.read_text()
    assert "omega" not in export(old, tmp_path / "old.vtp", "vtp", frames="-1")[0].read_text()
    nm = export(old, tmp_path / "old.h5md", "h5md-nm", frames="::2")[0]  # a fixed box, no spin
    with h5py.File(nm, "r") as f:
        g = f["particles/trajectory"]
        assert "angular_velocity" not in g and g["position/value"].shape[0] == 3
        assert np.array_equal(g["box/edges/value"][()], np.tile([8e7, 8e7, 8e6], (3, 1)))


def test_frames_hold_the_angular_velocities(tmp_path):
    """Every frame holds the beads' angular velocities [rad/s] in id order: the last frame is
    the simulation's state at the end of the run (rows permuted back by their ids), the drum's
    rotation spins the beads, and the XDMF sidecar lists them."""
    experiment = tumbler.from_config(small_config(), threads=1)
    experiment.settle(max_time=0.2)
    out = tmp_path / "run.h5"
    experiment.run(0.04, sample_interval=0.02, output=out, progress=False)
    sim = experiment.simulation
    expected = np.empty((sim.n_particles, 3))
    expected[np.asarray(sim.ids)] = sim.angular_velocities
    with Trajectory(out) as tr:
        assert tr.has_angular_velocities and tr.n_frames == 3
        assert np.array_equal(tr.angular_velocity(-1), expected)
        assert np.abs(tr.angular_velocity(-1)).max() > 0.1  # the beads turn [rad/s]
        g = tr.beads["angular_velocity"]
        assert g["value"].attrs["unit"] in (b"rad s-1", "rad s-1")
        assert g["step"].id == tr.beads["position/step"].id  # hard links, as the others
    assert 'Name="angular_velocity"' in out.with_suffix(".xdmf").read_text()


def _is_text_unit(obj):
    """A unit attribute MDAnalysis reads: variable-length ASCII, read back as str."""
    info = h5py.check_string_dtype(obj.attrs.get_id("unit").dtype)
    return info is not None and info.length is None and info.encoding == "ascii"


def test_h5md_nm_export_layout(recorded_run, tmp_path):
    """``h5md-nm``: the run's H5MD layout for the frames chosen, lengths in nm (box placeholders
    along the walls: twice the drum), text units, step and time hard links, the observables at
    those frames; pyh5md opens it."""
    out = export(recorded_run, tmp_path / "run.h5md", "h5md-nm", frames="1:3")[0]
    with h5py.File(recorded_run, "r") as f:
        b = f["particles/beads"]
        run = {k: b[k][()] for k in ("position/value", "velocity/value", "angular_velocity/value",
                                     "image/value", "position/step", "position/time", "radius",
                                     "mass", "species")}  # fmt: skip
        q_steps, q = f["observables/q/step"][()], f["observables/q/value"][()]
        names = sorted(f["observables"])
    with h5py.File(out, "r") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert f["h5md/author"].attrs["name"] == b"Ada Lovelace"
        assert _is_fixed_string(f["h5md/creator"].attrs, "version")
        g = f["particles/trajectory"]
        assert np.array_equal(g["position/value"][()], run["position/value"][1:3] * 1e9)
        assert np.array_equal(g["velocity/value"][()], run["velocity/value"][1:3])
        assert np.array_equal(g["angular_velocity/value"][()], run["angular_velocity/value"][1:3])
        assert np.array_equal(g["image/value"][()], run["image/value"][1:3])
        assert np.array_equal(g["position/step"][()], run["position/step"][1:3])
        assert np.array_equal(g["position/time"][()], run["position/time"][1:3])
        for name in ("velocity", "angular_velocity", "image", "box/edges"):
            for part in ("step", "time"):
                assert g[f"{name}/{part}"] == g[f"position/{part}"], (name, part)
        units = {"position/value": "nm", "velocity/value": "m s-1", "position/time": "s",
                 "angular_velocity/value": "rad s-1", "box/edges/value": "nm", "radius": "nm",
                 "mass": "kg"}  # fmt: skip
        for name, unit in units.items():
            assert g[name].attrs["unit"] == unit and _is_text_unit(g[name]), name
        assert np.array_equal(g["radius"][()], run["radius"] * 1e9)
        assert np.array_equal(g["mass"][()], run["mass"])
        assert np.array_equal(g["species"][()], run["species"])
        assert list(g["box"].attrs["boundary"]) == [b"none", b"none", b"periodic"]
        assert np.array_equal(g["box/edges/value"][()], [[8e7, 8e7, 8e6]] * 2)
        assert sorted(f["observables"]) == names
        rows = np.searchsorted(q_steps, run["position/step"][1:3])
        assert np.array_equal(f["observables/q/value"][()], q[rows])
        assert np.array_equal(f["observables/q/step"][()], run["position/step"][1:3])
        assert "config_toml" in f["parameters"].attrs
    pyh5md = pytest.importorskip("pyh5md")
    h = pyh5md.File(str(out), "r")
    try:
        pos = pyh5md.element(h.particles_group("trajectory"), "position")
        assert pos.element_type == "TimeElement" and pos.value.shape[0] == 2
    finally:
        h.close()


def test_h5md_nm_export_drops_observables_off_the_frames(recorded_run, tmp_path):
    """MDAnalysis gives row k of every observable with frame k: an observable not sampled at
    every exported frame is left out rather than misaligned."""
    copy = tmp_path / "copy.h5"
    shutil.copy(recorded_run, copy)
    with h5py.File(copy, "a") as f:
        for part in ("value", "step", "time"):
            f[f"observables/kinetic_energy/{part}"].resize(3, axis=0)  # no row at frame 3
    out = export(copy, tmp_path / "copy.h5md", "h5md-nm")[0]
    with h5py.File(out, "r") as f:
        assert "kinetic_energy" not in f["observables"] and "q" in f["observables"]
    out = export(copy, tmp_path / "first.h5md", "h5md-nm", frames=":3")[0]
    with h5py.File(out, "r") as f:
        assert f["observables/kinetic_energy/value"].shape == (3,)
