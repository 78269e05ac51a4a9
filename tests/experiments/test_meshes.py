"""Meshes from files (tumbler.setup.meshes): STL (ASCII and binary) and the benchmark's
walls.txt read into tumbler's frame, round trips through STL, lifter bars, the mesh wall's
material in the pair table, and the errors for bad files. Units: SI."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import tumbler
from tumbler import _core
from tumbler.materials import Material, PairTable
from tumbler.setup import lifters, read_mesh
from tumbler.setup.meshes import Mesh

WALLS = Path(__file__).resolve().parents[2] / "examples" / "dosta2024"


def test_the_benchmark_drum_reads_into_tumblers_frame():
    path = WALLS / "walls.txt"
    if not path.is_file():
        pytest.skip("examples/dosta2024 is not in this checkout")
    mesh = read_mesh(path, axis="y", up="z")
    assert len(mesh) == 1200
    # The drum's axis (the file's y) is our z; its ends at y = +-0.032 m, its plates' corners
    # 0.100 and 0.102 m from the axis (100 plates, 2 mm thick).
    assert mesh.lower[2] == pytest.approx(-0.032) and mesh.upper[2] == pytest.approx(0.032)
    rho = np.hypot(mesh.triangles[..., 0], mesh.triangles[..., 1])
    assert sorted(set(np.round(rho.ravel(), 6))) == [0.1, 0.102]
    raw = np.loadtxt(path, skiprows=1).reshape(-1, 3, 3)
    # x' = up x axis = z x y = -x; y' = z; z' = y
    assert np.array_equal(mesh.triangles[..., 0], -raw[..., 0])
    assert np.array_equal(mesh.triangles[..., 1], raw[..., 2])
    assert np.array_equal(mesh.triangles[..., 2], raw[..., 1])
    e = _core.Engine(radius=0.103, length=0.066, omega=-2.0, end_walls=True,
                     contact=tumbler.ContactParams.hertz_mindlin().to_core(),
                     gravity=(0.0, -9.81, 0.0), skin=-1.0, dt_fraction=0.02,
                     max_overlap_fraction=0.2, threads=1, sort_every=0,
                     adaptive_threads=False)  # fmt: skip
    e.set_mesh(mesh.triangles)
    info = e.mesh_info
    # A closed surface: every edge shared by two triangles, vertices welded (604 distinct).
    assert (info["triangles"], info["vertices"], info["edges"]) == (1200, 604, 1800)
    assert info["boundary_edges"] == 0


@pytest.mark.parametrize("binary", [False, True])
def test_stl_round_trip(tmp_path, binary):
    bars = lifters(0.03, 0.02, 4, 0.005, 0.002)
    path = bars.write_stl(tmp_path / "bars.stl", binary=binary)
    back = read_mesh(path)  # tumbler's frame: axis z, up y
    # STL stores float32: the vertices come back to single precision.
    assert back.triangles.shape == bars.triangles.shape
    assert np.abs(back.triangles - bars.triangles).max() < 1e-8
    with pytest.raises(FileExistsError):
        bars.write_stl(path)
    # A file in mm with its axis along x and y up: scaled and turned.
    mm = Mesh(bars.triangles[..., [2, 1, 0]] * 1e3, "mm")
    path_mm = mm.write_stl(tmp_path / "mm.stl", binary=binary)
    turned = read_mesh(path_mm, axis="x", up="y", scale=1e-3)
    # z' = the file's x = the bars' z; y' = y; x' = y' x z' = the file's -z = the bars' -x
    assert np.abs(turned.triangles[..., 2] - bars.triangles[..., 2]).max() < 1e-8
    assert np.abs(turned.triangles[..., 1] - bars.triangles[..., 1]).max() < 1e-8
    assert np.abs(turned.triangles[..., 0] + bars.triangles[..., 0]).max() < 1e-8


def test_lifters_stand_on_the_wall_and_stay_inside():
    radius, length = 0.035, 0.025
    bars = lifters(radius, length, 6, 0.006, 0.003, phase=0.1)
    assert len(bars) == 6 * 6
    assert bars.max_axis_distance < radius
    rho = np.hypot(bars.triangles[..., 0], bars.triangles[..., 1])
    assert rho.max() > radius - 1e-9  # their feet on the wall
    inner = math.sqrt(radius**2 - 0.0015**2) - 0.006
    assert rho.min() == pytest.approx(math.hypot(inner, 0.0015), rel=1e-9)
    angles = np.degrees(np.arctan2(bars.triangles[..., 1], bars.triangles[..., 0])) % 360
    centres = sorted({round(float(a)) for a in np.round(angles.ravel() / 60) * 60 % 360})
    assert centres == [0, 60, 120, 180, 240, 300]
    e = _core.Engine(radius=radius, length=length, omega=1.0, end_walls=False,
                     contact=tumbler.ContactParams.paper().to_core(), gravity=(0.0, -9.81, 0.0),
                     skin=-1.0, dt_fraction=0.02, max_overlap_fraction=0.2, threads=1,
                     sort_every=0, adaptive_threads=False)  # fmt: skip
    e.set_mesh(bars.triangles)  # inside the drum: accepted
    with pytest.raises(ValueError, match="fit inside"):
        lifters(radius, length, 6, 0.04, 0.003)
    with pytest.raises(ValueError, match="count"):
        lifters(radius, length, 0, 0.004, 0.003)


def test_bad_mesh_files_are_refused_with_one_line(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such mesh file"):
        read_mesh(tmp_path / "missing.stl")
    text = tmp_path / "walls.txt"
    text.write_text("header\n0 0 0 1 0 0 0 1\n")
    with pytest.raises(ValueError, match="9 numbers"):
        read_mesh(text)
    text.write_text("header\n0 0 0 1 0 0 0 1 0\n0 0 0 1 0 0 0 nan 0\n")
    with pytest.raises(ValueError, match="line 3: a coordinate is not finite"):
        read_mesh(text)
    text.write_text("header\n0 0 0 1 0 0 zero 1 0\n")
    with pytest.raises(ValueError, match="not a table of numbers"):
        read_mesh(text)
    stl = tmp_path / "broken.stl"
    stl.write_text("solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0\n")
    with pytest.raises(ValueError, match="not a readable STL"):
        read_mesh(stl)
    with pytest.raises(ValueError, match="scale"):
        read_mesh(text, scale=-1.0)
    with pytest.raises(ValueError, match="format"):
        read_mesh(text, format="obj")


def test_the_mesh_walls_material_enters_the_pair_table():
    contact = tumbler.ContactParams.hertz_mindlin()
    glass = Material("glass", 2500.0, youngs_modulus=6e10, poisson_ratio=0.2, friction=0.3)
    steel = Material("steel", 7800.0, youngs_modulus=2.1e11, poisson_ratio=0.3, friction=0.1)
    rubber = Material("rubber", 1100.0, youngs_modulus=1e7, poisson_ratio=0.45, friction=0.9)
    table = PairTable.build(contact, [glass, steel, rubber], ["glass", "glass"], "steel",
                            mesh="rubber")  # fmt: skip
    assert table.wall_materials == ("steel", "rubber")
    assert table.mesh_assignment == 1
    assert "rubber (mesh)" in table.format()
    assert not table.uniform
    core = table.to_core()
    assert core.mesh_material == 1
    rubber_entry = table.wall("glass", "rubber")
    assert rubber_entry.mu == pytest.approx(math.sqrt(0.3 * 0.9))
    # The engine takes the mesh's coefficients from that entry: its wall contact time is the
    # rubber's (softer), so the automatic dt does not change, but the mesh's material does.
    e = _core.Engine(radius=0.05, length=0.04, omega=0.0, end_walls=True, contact=contact.to_core(),
                     gravity=(0.0, 0.0, -9.81), skin=-1.0, dt_fraction=0.02,
                     max_overlap_fraction=0.2, threads=1, sort_every=0,
                     adaptive_threads=False)  # fmt: skip
    e.set_materials(core)
    e.set_mesh(np.array([[[-0.01, -0.01, -0.01], [0.01, -0.01, -0.01], [0.0, 0.01, -0.01]]]),
               wall_material=1)  # fmt: skip
    assert e.mesh_info["wall_material"] == 1
    with pytest.raises(tumbler.materials.MaterialError, match="mesh wall"):
        PairTable.build(contact, [glass, steel], ["glass"], "steel", mesh="rubbr")


# ------------------------------------------------------------------- [mesh] in a config
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_a_config_with_lifters_fills_around_them_and_runs(tmp_path):
    from tumbler.experiment import from_config
    from tumbler.presets.config import Config

    cfg = Config.from_toml(EXAMPLES / "lifters_quick.toml")
    assert cfg.mesh.lifters == 4 and cfg.to_toml() == (EXAMPLES / "lifters_quick.toml").read_text()
    cfg.run.duration = 0.3
    cfg.settle.max_time = 0.3
    cfg.fill.filling_fraction = 0.3
    plain = cfg.copy()
    plain.mesh.lifters, plain.mesh.lifter_height, plain.mesh.lifter_thickness = 0, None, None
    with_lifters, without = from_config(cfg), from_config(plain)
    sim = with_lifters.simulation
    assert sim.mesh_info["triangles"] == 4 * 6
    # The same placement, less the beads the fill put inside a lifter.
    n, n0 = sim.n_particles, without.simulation.n_particles
    assert 0 < n0 - n < 0.1 * n0
    assert (sim.mesh_depths(sim.positions, sim.radii) <= 0).all()
    with_lifters.settle()
    result = with_lifters.run(output=tmp_path / "lifters.h5", progress=False)
    assert result is not None
    touching = sum(bool(sim.mesh_contacts(i)) for i in range(sim.n_particles))
    assert touching > 0 and sim.mesh_info["omega"] == pytest.approx(sim.drum.omega)
    assert sim._engine.mesh_contacts_dropped == 0


def test_mesh_keys_are_checked_and_a_mesh_file_is_read_from_the_configs_folder(tmp_path):
    from tumbler.presets.config import Config, ConfigError

    bars = lifters(0.035, 0.008, 3, 0.004, 0.002)
    bars.write_stl(tmp_path / "bars.stl")
    text = (EXAMPLES / "quick_mixed.toml").read_text() + '\n[mesh]\nfile = "bars.stl"\n'
    (tmp_path / "c.toml").write_text(text)
    cfg = Config.from_toml(tmp_path / "c.toml")
    assert cfg.mesh.file == str(tmp_path / "bars.stl")
    mesh = cfg.mesh.build(cfg.drum)
    assert len(mesh) == 18 and np.abs(mesh.triangles - bars.triangles).max() < 1e-8
    for bad, word in [('lifters = 2', "lifter_height"), ('rpm = 3.0', "follows_drum"),
                      ('velocity = [1, 2]', "velocity"), ('format = "obj"', "format"),
                      ('lifter_height = 0.01', "lifters = 0"), ('axis = "y"\nup = "y"', "axis"),
                      ('material = "steel"', "materials.steel")]:  # fmt: skip
        (tmp_path / "bad.toml").write_text((EXAMPLES / "quick_mixed.toml").read_text()
                                           + f"\n[mesh]\n{bad}\n")  # fmt: skip
        with pytest.raises(ConfigError, match=word):
            Config.from_toml(tmp_path / "bad.toml")


def test_a_run_with_a_mesh_resumes_bitwise(tmp_path):
    # The mesh's triangles, motion and pose and the beads' mesh histories are in the
    # checkpoint: a resumed run ends where the uninterrupted one does, to the last bit.
    from tumbler.continuation import resume
    from tumbler.experiment import from_config
    from tumbler.presets.config import Config
    from tumbler.recording import KineticEnergy

    cfg = Config.from_toml(EXAMPLES / "lifters_quick.toml")
    cfg.settle.max_time = 0.05
    cfg.fill.filling_fraction = 0.25  # fewer beads: the resume is the point
    cfg.run.duration = 0.2
    cfg.run.sample_interval = 0.05

    def settled():
        e = from_config(cfg)
        e.settle()
        return e

    whole = settled()
    quiet = [KineticEnergy()]  # the resume is the point, not the observables
    whole.run(output=tmp_path / "whole.h5", observers=quiet, progress=False)
    cut = settled()
    cut.run(output=tmp_path / "cut.h5", duration=0.1, observers=[KineticEnergy()], progress=False)
    state = cut.simulation.state()
    assert state.mesh_triangles.shape == (24, 3, 3) and state.mesh_pose[0] != 0.0
    assert np.count_nonzero(state.mesh_normals) > 0  # beads were touching the lifters
    end, ref = resume(tmp_path / "cut.h5", until=0.2, progress=False).simulation, whole.simulation
    assert end.mesh_pose == ref.mesh_pose
    for name in ("positions", "velocities", "mesh_springs", "mesh_normals"):
        assert np.array_equal(getattr(end._engine, name), getattr(ref._engine, name)), name
