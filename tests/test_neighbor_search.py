"""The engine's cell + Verlet list finds exactly the pairs an O(N^2) search finds."""

from __future__ import annotations

import numpy as np
import pytest

import tumbler


def brute_force_pairs(x: np.ndarray, r: np.ndarray, length: float, extra: float) -> set:
    d = x[:, None, :] - x[None, :, :]
    if length > 0:  # periodic along z (0: not)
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


def separated_bed(rng) -> tuple[np.ndarray, np.ndarray]:
    """About 300 beads in a drum of radius 15 mm and length 12 mm, none touching another (one
    of each touching pair of a random bed is dropped)."""
    x, r = random_bed(rng, 400, 0.015, 0.012, 0.5e-3, 1.0e-3)
    keep = np.ones(len(r), bool)
    for a, b in sorted(brute_force_pairs(x, r, 0.012, 0.0)):
        if keep[a]:
            keep[b] = False
    return x[keep], r[keep]


@pytest.mark.parametrize(
    "n, length, r_min, r_max, end_walls",
    [
        (1500, 0.025, 0.75e-3, 1.5e-3, False),  # the paper's 2:1 size ratio
        (800, 0.0135, 1.0e-3, 1.5e-3, False),  # only 3 cells along z
        (600, 0.0081, 0.5e-3, 1.0e-3, False),  # 2 cells along z: the periodic stencil folds
        (3000, 0.05, 0.2e-3, 2.0e-3, False),  # 10:1 polydisperse
        (2500, 0.03, 1.0e-3, 2.0e-3, True),  # end walls: the z cells do not wrap
    ],
)
def test_verlet_pairs_equal_brute_force(rng, n, length, r_min, r_max, end_walls):
    """Also where the cells of the stencil lie beyond a small particle's reach and are skipped
    (cells are sized for the largest pair): the list is still exact."""
    sim = tumbler.Simulation(
        tumbler.Drum(0.07, length, end_walls=end_walls), gravity=(0, 0, 0),
        max_overlap_fraction=0.99,
    )  # fmt: skip
    x, r = random_bed(rng, n, 0.035, length, r_min, r_max)
    if end_walls:  # inside the end walls
        x[:, 2] = np.clip(x[:, 2], -length / 2 + r, length / 2 - r)
    # keep only particles that do not overlap by more than the engine accepts
    keep = np.ones(n, bool)
    period = 0.0 if end_walls else length
    for a, b in sorted(brute_force_pairs(x, r, period, 0.0)):
        if keep[a] and keep[b]:
            d = x[a] - x[b]
            if period:
                d[2] -= period * np.round(d[2] / period)
            if r[a] + r[b] - np.linalg.norm(d) > 0.9 * min(r[a], r[b]):
                keep[b] = False
    x, r = x[keep], r[keep]
    sim.add_particles(x, r)
    found = {tuple(p) for p in sim.neighbor_pairs().tolist()}
    expected = brute_force_pairs(sim.positions, sim.radii, period, sim.skin)
    assert found == expected
    assert len(expected) > n // 20
    touching = {tuple(p) for p in sim.contact_pairs().tolist()}
    assert touching == brute_force_pairs(sim.positions, sim.radii, period, 0.0)


def test_pairs_stay_complete_while_particles_move(rng):
    """After many steps (and list rebuilds) the contacts still match the brute force."""
    params = tumbler.ContactParams.paper()
    params.k_n = 600.0
    sim = tumbler.Simulation(tumbler.Drum(0.03, 0.012), contact=params, gravity=(0, -9.81, 0))
    x, r = separated_bed(rng)
    sim.add_particles(x, r, velocities=rng.normal(0, 0.2, (len(r), 3)))
    builds = sim._engine.neighbor_builds
    for _ in range(5):
        sim.step(400)
        touching = {tuple(p) for p in sim.contact_pairs().tolist()}
        assert touching == brute_force_pairs(sim.positions, sim.radii, 0.012, 0.0)
    assert sim._engine.neighbor_builds > builds  # the list was rebuilt on the way


@pytest.mark.parametrize("threads", [1, 2])
def test_list_is_rebuilt_exactly_when_a_particle_has_moved_half_the_skin(rng, threads):
    """The engine skips the exact displacement check while a bound (each step's fastest speed
    x dt, summed since the build) proves that no particle has moved half the skin. The list
    must still be rebuilt at the first step where one has, and never at another step."""
    params = tumbler.ContactParams.paper()
    params.k_n = 600.0
    sim = tumbler.Simulation(
        tumbler.Drum(0.03, 0.012), contact=params, gravity=(0, -9.81, 0), threads=threads,
        sort_every=0, adaptive_threads=False, skin=0.3e-3, max_overlap_fraction=0.5,
    )  # fmt: skip
    x, r = separated_bed(rng)
    v = rng.normal(0, 0.2, (len(r), 3))
    v[::97] *= 3.0  # a few fast particles: the fastest one changes as they collide
    sim.add_particles(x, r, velocities=v)
    sim.neighbor_pairs()  # builds the list at the initial positions
    at_build = sim.unwrapped_positions.copy()
    builds = sim._engine.neighbor_builds
    rebuilds = 0
    for _ in range(400):
        sim.step(1)
        moved = np.linalg.norm(sim.unwrapped_positions - at_build, axis=1).max()
        rebuilt = sim._engine.neighbor_builds > builds
        assert rebuilt == (moved > sim.skin / 2), (sim.step_count, moved / sim.skin)
        if rebuilt:
            at_build = sim.unwrapped_positions.copy()
            builds = sim._engine.neighbor_builds
            rebuilds += 1
    assert rebuilds >= 8


def test_one_particle_with_thousands_of_partners():
    """A large sphere among tiny ones: its Verlet row is longer than a contact batch."""
    big, small, skin = 8.0e-3, 0.3e-3, 2.0e-3
    a = 2.05 * small
    ticks = np.arange(-0.011, 0.011, a)
    g = np.stack(np.meshgrid(ticks, ticks, ticks, indexing="ij"), -1).reshape(-1, 3)
    d = np.linalg.norm(g, axis=1)
    g = g[(d > big + small * 0.95) & (d < big + small + skin)]  # a shell touching the big one
    x = np.vstack([[0.0, 0.0, 0.0], g])
    r = np.r_[big, np.full(len(g), small)]
    sim = tumbler.Simulation(tumbler.Drum(0.07, 0.04), gravity=(0, 0, 0), skin=skin)
    sim.add_particles(x, r)
    pairs = sim.neighbor_pairs()
    row = np.sort(pairs[pairs[:, 0] == 0, 1])
    dz = x[:, 2] - 0.04 * np.round(x[:, 2] / 0.04)
    dist = np.sqrt(x[:, 0] ** 2 + x[:, 1] ** 2 + dz**2)
    expected = np.nonzero(dist[1:] < big + small + skin)[0] + 1
    assert len(row) > 3000  # far beyond one batch of contacts
    np.testing.assert_array_equal(row, expected)
    p0 = sim.momentum()
    sim.step(50)
    assert np.all(np.isfinite(sim.positions))
    np.testing.assert_allclose(sim.momentum(), p0, atol=1e-15)
    assert np.linalg.norm(sim.velocities[1:], axis=1).max() > 0  # the shell was pushed out


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_list_built_by_threads_equals_brute_force(rng, threads):
    """Inside the step loop the list is built by all threads (rows in shares, joined in
    order), after a spatial sort. At a sort step the list is built from the positions the step
    ends with, so the list in use must equal the brute force at those positions."""
    params = tumbler.ContactParams.paper()
    params.k_n = 600.0
    sim = tumbler.Simulation(
        tumbler.Drum(0.03, 0.012), contact=params, gravity=(0, -9.81, 0), threads=threads,
        sort_every=50, adaptive_threads=False, skin=0.8e-3,  # a generous skin: many pairs
    )  # fmt: skip
    x, r = separated_bed(rng)
    sim.add_particles(x, r, velocities=rng.normal(0, 0.2, (len(r), 3)))
    sim.step(201)  # the last step is step 200: sort and build
    in_use = {tuple(p) for p in sim._engine.list_pairs().tolist()}
    assert in_use == brute_force_pairs(sim.positions, sim.radii, 0.012, sim.skin)
    assert len(in_use) > 150  # not a trivially small list
