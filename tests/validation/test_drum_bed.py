"""A settled bed in a slowly turning drum stays inside and is dragged in the sense of rotation."""

from __future__ import annotations

import numpy as np
import pytest

import tumbler

D, L = 0.04, 0.012


def loose_bed(rng, radius: float = 1.0e-3, n_max: int = 500) -> np.ndarray:
    """Centres on a jittered cubic grid in the lower part of the drum (a test-only filler)."""
    spacing = 2.2 * radius
    ticks = np.arange(-D / 2, D / 2, spacing)
    zs = np.arange(-L / 2 + spacing / 2, L / 2 - spacing / 2, spacing)
    x, y, z = np.meshgrid(ticks, ticks, zs, indexing="ij")
    points = np.c_[x.ravel(), y.ravel(), z.ravel()]
    inside = np.hypot(points[:, 0], points[:, 1]) < D / 2 - 1.5 * radius
    points = points[inside]
    points = points[np.argsort(points[:, 1], kind="stable")][:n_max]
    return points + rng.uniform(-0.05, 0.05, points.shape) * radius


@pytest.fixture(scope="module")
def settled() -> tumbler.Simulation:
    rng = np.random.default_rng(7)
    params = tumbler.ContactParams.paper()
    params.k_n = 600.0  # soft springs keep the test fast; overlaps stay below 1 %
    sim = tumbler.Simulation(tumbler.Drum(D, L), contact=params, gravity=(0, -9.81, 0))
    x = loose_bed(rng)
    radii = np.where(rng.uniform(size=len(x)) < 0.5, 0.75e-3, 1.0e-3)
    sim.add_particles(x, radii, species=(radii < 0.9e-3).astype(int))
    sim.run(0.4)
    return sim


def test_bed_settles(settled):
    assert settled.kinetic_energy() / settled.n_particles < 1e-9  # J per particle
    assert settled.positions[:, 1].max() < 0.0  # less than half full


@pytest.mark.parametrize("rpm", [6.0, -6.0])
def test_rotating_bed_stays_inside_and_follows_the_wall(settled, rpm):
    sim = tumbler.Simulation(
        tumbler.Drum(D, L, rpm=rpm), contact=settled.contact, gravity=(0, -9.81, 0)
    )
    sim.add_particles(settled.positions, settled.radii, settled.species)
    x0 = sim.positions[:, 0].mean()
    rho_max = 0.0
    for _ in range(10):
        sim.run(0.1)
        rho = np.hypot(sim.positions[:, 0], sim.positions[:, 1]) + sim.radii
        rho_max = max(rho_max, rho.max())
    assert rho_max < D / 2 * (1 + 1e-3)  # overlaps with the wall stay tiny
    shift = sim.positions[:, 0].mean() - x0
    # Counter-clockwise rotation (rpm > 0) lifts the bed on the +x side, clockwise on -x.
    assert np.sign(shift) == np.sign(rpm)
    assert abs(shift) > 1.0e-3
