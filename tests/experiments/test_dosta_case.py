"""The community drum benchmark as configs (examples/dosta2024: Dosta et al. 2024, case 2): the
published inputs, read into tumbler's frame, give the benchmark's zone counts and centres of
mass at t = 0 as the benchmark's own frame does; the pair table is the published one; the
faceted drum is the mesh of walls.txt with the analytic end walls, and the first steps run with
every bead in contact where the published bed puts it. Units: SI."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tumbler.experiment import from_config
from tumbler.presets.config import Config

CASE = Path(__file__).resolve().parents[2] / "examples" / "dosta2024"


def benchmark_row() -> dict[str, float]:
    """The observables at t = 0 in the benchmark's frame (axis y, up z), from the file."""
    beads = np.loadtxt(CASE / "PartCoordinates.txt", skiprows=1)
    r, x = beads[:, 0], beads[:, 1:]
    row = {}
    for name, radius in (("M1", 0.001), ("M2", 0.002)):
        sel = r == radius
        row[f"zone_1_{name}"] = int(np.sum(sel & (x[:, 0] > 0) & (x[:, 2] > 0)))
        row[f"zone_2_{name}"] = int(np.sum(sel & (x[:, 0] < 0) & (x[:, 2] < 0)))
        row[f"com_{name}"] = x[sel].mean(axis=0)
    return row


@pytest.mark.parametrize("variant", ["faceted", "soft", "smooth"])
def test_the_case_starts_as_published(variant):
    cfg = Config.from_toml(CASE / f"{variant}.toml")
    experiment = from_config(cfg)
    sim = experiment.simulation
    assert sim.n_particles == 38000
    assert np.bincount(sim.species).tolist() == [30000, 8000]
    assert sim.drum.omega == pytest.approx(-2.0)  # (0, -2, 0) about the benchmark's y
    assert sim.gravity.tolist() == [0.0, -9.8, 0.0]
    table = sim.materials
    published = {("M1", "M1"): (0.5, 0.3), ("M1", "M2"): (0.45, 0.2), ("M2", "M2"): (0.4, 0.4)}
    for (a, b), (e, mu) in published.items():
        entry = table.pair(a, b)
        assert (entry.restitution, entry.mu) == (e, mu)
    for a, (e, mu) in {"M1": (0.4, 0.2), "M2": (0.4, 0.2)}.items():
        for wall in ("cylinder", "end_low"):
            assert (table.at_wall(a, wall).restitution, table.at_wall(a, wall).mu) == (e, mu)
    youngs = {"M1": 1e9, "M2": 5e8} if variant != "soft" else {"M1": 2e6, "M2": 1e6}
    y1, nu = youngs["M1"], 0.2
    assert table.pair("M1", "M1").e_star == pytest.approx(1 / (2 * (1 - nu**2) / y1))
    g1 = y1 / (2 * (1 + nu))
    assert table.pair("M1", "M1").g_star == pytest.approx(1 / (2 * (2 - nu) / g1))
    # The zones and centres of mass at t = 0, recorded as a run records them.
    counts = experiment.observers()
    values = {o.name: o(sim) for o in counts if o.name in ("region_counts", "centre_of_mass")}
    want = benchmark_row()
    zone = values["region_counts"]  # (region, material): zone_1, zone_2 x M1, M2
    assert zone.tolist() == [[want["zone_1_M1"], want["zone_1_M2"]],
                             [want["zone_2_M1"], want["zone_2_M2"]]]  # fmt: skip
    assert want["zone_2_M1"] == 15047 and want["zone_2_M2"] == 3963
    for k, name in enumerate(("M1", "M2")):
        b = want[f"com_{name}"]  # (x, y, z) there is (-x, z, y) here
        assert values["centre_of_mass"][k] == pytest.approx([-b[0], b[2], b[1]], abs=1e-12)
    if variant == "smooth":
        assert sim.mesh is None
        return
    info = sim.mesh_info
    assert (info["triangles"], info["vertices"], info["boundary_edges"]) == (1200, 604, 0)
    assert info["omega"] == pytest.approx(-2.0)
    assert sim.materials.wall_materials[info["wall_material"]] == "steel"
    # The published bed lies on the plates: the beads at the wall touch the mesh (not the
    # container cylinder), by at most a few um.
    depths = sim.mesh_depths(sim.positions, sim.radii)
    assert 1000 < np.count_nonzero(depths > 0) < 3000
    assert depths.max() < 2.5e-6
    rho = np.hypot(sim.positions[:, 0], sim.positions[:, 1]) + sim.radii
    assert rho.max() < 0.1 and 0.5 * cfg.drum.diameter == pytest.approx(0.103)
    sim.step(20)
    assert sim._engine.mesh_contacts_dropped == 0
    assert math.isfinite(sim.kinetic_energy())


def test_a_jittered_start_moves_every_bead_by_at_most_the_jitter():
    cfg = Config.from_toml(CASE / "smooth.toml")
    plain = from_config(cfg).simulation.positions.copy()
    cfg.fill.jitter = 1e-9
    cfg.seed = 3
    first = from_config(cfg.copy()).simulation.positions
    again = from_config(cfg.copy()).simulation.positions
    cfg.seed = 4
    other = from_config(cfg.copy()).simulation.positions
    shift = np.abs(first - plain)
    assert 0 < shift.max() <= 1e-9 and np.median(shift) > 1e-10
    assert np.array_equal(first, again) and not np.array_equal(first, other)
