"""A settled bed in a slowly turning drum stays inside and is dragged in the sense of rotation."""

from __future__ import annotations

import math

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


def centroid_angle(sim) -> float:
    """Angle [deg] by which the bed's centre of mass has turned about the drum axis from the
    bottom, counter-clockwise positive. For a bed shaped as a circular segment it is the free
    surface's angle (the segment is symmetric about the radius through its centroid)."""
    m = np.asarray(sim.masses)
    c = (m[:, None] * np.asarray(sim.positions)[:, :2]).sum(axis=0) / m.sum()
    return math.degrees(math.atan2(c[0], -c[1]))


@pytest.mark.parametrize("rpm", [6.0, -6.0])
def test_rotating_bed_stays_inside_and_follows_the_wall(settled, rpm):
    """The wall drags the bed round as a solid body at first: its centroid (hence its surface)
    turns at Omega, the independent number here. Measured at 6 rpm: 10.21 deg at t = 0.3 s
    against Omega t = 10.8 deg (the soft bed creeps: -5.5 %), checked to 10 %. Then
    avalanches hold the surface near its dynamic angle: 22.9 deg at t = 1 s (Omega t = 36
    deg), checked to lie in 15-28.8 deg. Rejects a wall that lets the bed slide
    (mu_wall = 0.05: 5.5 deg at 0.3 s, 5.6 deg at 1 s), a wall speed halved (5.4 deg at 0.3 s),
    the wrong sense of rotation, and a bed turning rigidly for ever (36 deg)."""
    sim = tumbler.Simulation(
        tumbler.Drum(D, L, rpm=rpm), contact=settled.contact, gravity=(0, -9.81, 0)
    )
    sim.add_particles(settled.positions, settled.radii, settled.species)
    omega_deg = abs(rpm) * 6.0  # deg/s
    start = centroid_angle(sim)
    rho_max, angles = 0.0, {}
    for k in range(10):
        sim.run(0.1)
        rho = np.hypot(sim.positions[:, 0], sim.positions[:, 1]) + sim.radii
        rho_max = max(rho_max, rho.max())
        angles[k + 1] = math.copysign(1.0, rpm) * (centroid_angle(sim) - start)
    print(f"{rpm} rpm: centroid {angles[3]:.2f} deg at 0.3 s, {angles[10]:.2f} deg at 1 s")
    assert rho_max < D / 2 * (1 + 1e-3)  # overlaps with the wall stay tiny
    assert angles[3] == pytest.approx(omega_deg * 0.3, rel=0.1)
    assert 15.0 < angles[10] < 0.8 * omega_deg * 1.0
