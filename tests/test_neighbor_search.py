"""The engine's cell + Verlet list finds exactly the pairs an O(N^2) search finds."""

from __future__ import annotations

import numpy as np
import pytest

import tumbler


def brute_force_pairs(x: np.ndarray, r: np.ndarray, length: float, extra: float) -> set:
    d = x[:, None, :] - x[None, :, :]
    d[..., 2] -= length * np.round(d[..., 2] / length)
    dist = np.sqrt((d**2).sum(-1))
    i, j = np.nonzero(dist < r[:, None] + r[None, :] + extra)
    return {(a, b) for a, b in zip(i.tolist(), j.tolist(), strict=True) if a < b}


def random_bed(rng, n: int, radius: float, length: float, r_min: float, r_max: float):
    radii = rng.uniform(r_min, r_max, n)
    rho = np.sqrt(rng.uniform(0, 1, n)) * (radius - radii)
    phi = rng.uniform(0, 2 * np.pi, n)
    z = rng.uniform(-length / 2, length / 2, n)
    return np.c_[rho * np.cos(phi), rho * np.sin(phi), z], radii


@pytest.mark.parametrize(
    "n, length, r_min, r_max",
    [
        (1500, 0.025, 0.75e-3, 1.5e-3),  # the paper's 2:1 size ratio
        (800, 0.0135, 1.0e-3, 1.5e-3),  # only 3 cells along z
        (600, 0.0081, 0.5e-3, 1.0e-3),  # 2 cells along z: the periodic stencil folds
        (3000, 0.05, 0.2e-3, 2.0e-3),  # 10:1 polydisperse
    ],
)
def test_verlet_pairs_equal_brute_force(rng, n, length, r_min, r_max):
    sim = tumbler.Simulation(
        tumbler.Drum(0.07, length), gravity=(0, 0, 0), max_overlap_fraction=0.99
    )
    x, r = random_bed(rng, n, 0.035, length, r_min, r_max)
    # keep only particles that do not overlap by more than the engine accepts
    keep = np.ones(n, bool)
    for a, b in sorted(brute_force_pairs(x, r, length, 0.0)):
        if keep[a] and keep[b]:
            d = x[a] - x[b]
            d[2] -= length * np.round(d[2] / length)
            if r[a] + r[b] - np.linalg.norm(d) > 0.9 * min(r[a], r[b]):
                keep[b] = False
    x, r = x[keep], r[keep]
    sim.add_particles(x, r)
    found = {tuple(p) for p in sim.neighbor_pairs().tolist()}
    expected = brute_force_pairs(sim.positions, sim.radii, length, sim.skin)
    assert found == expected
    assert len(expected) > n // 20
    touching = {tuple(p) for p in sim.contact_pairs().tolist()}
    assert touching == brute_force_pairs(sim.positions, sim.radii, length, 0.0)


def test_pairs_stay_complete_while_particles_move(rng):
    """After many steps (and list rebuilds) the contacts still match the brute force."""
    params = tumbler.ContactParams.paper()
    params.k_n = 600.0
    sim = tumbler.Simulation(tumbler.Drum(0.03, 0.012), contact=params, gravity=(0, -9.81, 0))
    x, r = random_bed(rng, 400, 0.015, 0.012, 0.5e-3, 1.0e-3)
    keep = np.ones(len(r), bool)
    for a, b in sorted(brute_force_pairs(x, r, 0.012, 0.0)):
        if keep[a]:
            keep[b] = False  # drop one of each touching pair
    sim.add_particles(x[keep], r[keep], velocities=rng.normal(0, 0.2, (keep.sum(), 3)))
    builds = sim._engine.neighbor_builds
    for _ in range(5):
        sim.step(400)
        touching = {tuple(p) for p in sim.contact_pairs().tolist()}
        assert touching == brute_force_pairs(sim.positions, sim.radii, 0.012, 0.0)
    assert sim._engine.neighbor_builds > builds  # the list was rebuilt on the way
