"""Runs with several materials through files: each bead's material id and the resolved pair
table are stored (``particles/beads/material``, ``parameters/materials``), a checkpoint
restores both, and a resumed two-material run continues bitwise as the uninterrupted one."""

from __future__ import annotations

import numpy as np
import pytest

import tumbler
from tumbler.continuation import resume
from tumbler.io import Trajectory, load_checkpoint
from tumbler.materials import Material, PairOverride
from tumbler.presets import glass_in_steel


def two_materials(duration: float) -> tumbler.presets.Config:
    """The glass-in-steel preset, small, with the large beads of another material (rubber:
    other friction and restitution), so that the engine runs its tabled loop."""
    cfg = glass_in_steel()
    cfg.fill.filling_fraction = None
    cfg.fill.n_small, cfg.fill.n_large = 120, 40
    cfg.settle.max_time = 0.1
    cfg.run.duration = duration
    cfg.run.sample_interval = 0.05
    cfg.mixture.large_material = "rubber"
    cfg.materials["rubber"] = Material("rubber", 1200.0, restitution=0.5, friction=0.8)
    cfg.pairs = [*cfg.pairs, PairOverride(("rubber", "steel"), friction=0.9)]
    return cfg.validate()


def run(cfg, path):
    ex = tumbler.from_config(cfg)
    ex.settle()
    ex.run(output=path, progress=False)
    return ex


def test_the_beads_materials_and_the_table_are_stored_and_restored(tmp_path):
    cfg = two_materials(0.1)
    ex = run(cfg, tmp_path / "r.h5")
    assert not ex.simulation._engine.materials.uniform()
    with Trajectory(tmp_path / "r.h5") as tr:
        beads = tr.file["particles/beads"]
        species, material = beads["species"][()], beads["material"][()]
        # small glass = material 0, large rubber = material 1 (the species' order)
        np.testing.assert_array_equal(material, species)
        m = tr.file["parameters/materials"]
        assert m["pairs"].shape == (2, 2, 8) and m["walls"].shape == (2, 1, 8)
    sim = load_checkpoint(tmp_path / "r.h5")
    table = sim._engine.materials
    assert (table.n_materials, table.n_wall_materials) == (2, 1)
    assert table.wall(1, 0).mu == 0.9 and table.wall(0, 0).mu == 0.35
    assert table.pair(1, 1).restitution == 0.5
    np.testing.assert_array_equal(np.asarray(sim.material)[np.argsort(sim.ids)], species)


def test_a_two_material_run_resumes_bitwise(tmp_path):
    """0.1 s, then resumed to 0.2 s: the same last frame, bit for bit, as a 0.2 s run."""
    whole = tmp_path / "whole.h5"
    run(two_materials(0.2), whole)
    part = tmp_path / "part.h5"
    run(two_materials(0.1), part)
    resume(part, until=0.2, progress=False)
    with Trajectory(whole) as a, Trajectory(part) as b:
        assert a.n_frames == b.n_frames
        np.testing.assert_array_equal(a.position(a.n_frames - 1), b.position(b.n_frames - 1))


def test_a_run_without_materials_stores_material_zero_and_no_table(tmp_path):
    cfg = tumbler.presets.quick()
    cfg.fill.filling_fraction = None
    cfg.fill.n_small, cfg.fill.n_large = 60, 20
    cfg.settle.max_time = 0.05
    cfg.run.duration, cfg.run.sample_interval = 0.05, 0.05
    run(cfg.validate(), tmp_path / "q.h5")
    with Trajectory(tmp_path / "q.h5") as tr:
        assert not tr.file["particles/beads/material"][()].any()
        assert "parameters/materials" not in tr.file
    assert not load_checkpoint(tmp_path / "q.h5")._engine.has_materials


@pytest.mark.parametrize("field", ["pairs", "walls"])
def test_a_damaged_table_is_refused_on_load(tmp_path, field):
    import h5py

    run(two_materials(0.05), tmp_path / "r.h5")
    with h5py.File(tmp_path / "r.h5", "r+") as f:
        data = f[f"parameters/materials/{field}"]
        values = data[()]
        values[0, 0, 2] = 0.0  # a restitution of 0
        data[...] = values
    with pytest.raises(ValueError, match="restitution must be in"):
        load_checkpoint(tmp_path / "r.h5")


def test_a_run_from_a_settled_two_material_bed_keeps_each_beads_material(tmp_path):
    run(two_materials(0.05), tmp_path / "bed.h5")
    ex = tumbler.from_config(two_materials(0.05), start_from=tmp_path / "bed.h5")
    sim = ex.simulation
    np.testing.assert_array_equal(np.asarray(sim.material), np.asarray(sim.species))
    assert not sim._engine.materials.uniform()


def test_info_names_the_materials_and_counts_their_beads(tmp_path):
    import subprocess
    import sys

    from subprocess_env import subprocess_env

    run(two_materials(0.05), tmp_path / "r.h5")
    command = [sys.executable, "-m", "tumbler", "info", str(tmp_path / "r.h5")]
    r = subprocess.run(command, env=subprocess_env(), capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "materials: beads glass 120, rubber 40; walls steel" in r.stdout, r.stdout
