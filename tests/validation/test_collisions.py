"""Head-on collisions against the analytic linear spring-dashpot (SPEC 2)."""

from __future__ import annotations

import numpy as np
import pytest

import tumbler
from theory import contact_duration, damping_ratio, frictionless, sphere_mass


def collide_pair(make_sim, r1: float, r2: float, speed: float, dt_fraction: float | None = None):
    """Two spheres approaching head-on along x; returns (sim, approach speed, force trace)."""
    sim = make_sim(contact=frictionless())
    gap = 0.2e-3
    x1, x2 = -(r1 + 0.5 * gap), r2 + 0.5 * gap
    sim.add_particles([[x1, 0, 0], [x2, 0, 0]], [r1, r2],
                      velocities=[[speed, 0, 0], [-speed, 0, 0]])  # fmt: skip
    if dt_fraction is not None:
        sim.dt = sim.contact_time() * dt_fraction
    return sim


@pytest.mark.parametrize("r1, r2", [(1.0e-3, 1.0e-3), (1.0e-3, 1.5e-3), (0.75e-3, 1.5e-3)])
def test_particle_particle_restitution(make_sim, r1, r2):
    speed = 0.5
    sim = collide_pair(make_sim, r1, r2, speed)
    sim.run(2e-3)  # the gap closes in 0.2 ms; the contact lasts ~30 us
    assert len(sim.contact_pairs()) == 0
    v = sim.velocities
    e = (v[1, 0] - v[0, 0]) / (2 * speed)
    assert e == pytest.approx(0.831, rel=0.01)


def test_particle_wall_restitution(make_sim):
    sim = make_sim(contact=frictionless())
    r, speed = 1.0e-3, 0.4
    start = 0.035 - r - 0.1e-3
    sim.add_particles([[start, 0, 0]], [r], velocities=[[speed, 0, 0]])
    sim.run(2e-3)
    assert sim.positions[0, 0] < start  # it came back
    e = -sim.velocities[0, 0] / speed
    assert e == pytest.approx(0.97, rel=0.01)


def test_rotating_wall_restitution_is_unchanged_head_on(make_sim):
    """A normal impact on a turning, frictionless wall rebounds with e_pw as well."""
    sim = make_sim(contact=frictionless(), rpm=-30.0)
    r, speed = 1.0e-3, 0.4
    sim.add_particles([[0, -(0.035 - r - 0.1e-3), 0]], [r], velocities=[[0, -speed, 0]])
    sim.run(2e-3)
    assert sim.velocities[0, 1] / speed == pytest.approx(0.97, rel=0.01)


def force_duration(sim, n_max: int) -> float:
    """Time during which particle 0 feels a non-zero force, resolved to one step."""
    steps = 0
    for _ in range(n_max):
        sim.step(1)
        if np.any(sim.forces[0] != 0.0):
            steps += 1
        elif steps:
            break
    return steps * sim.dt


@pytest.mark.parametrize("r1, r2", [(1.0e-3, 1.0e-3), (1.0e-3, 1.5e-3)])
def test_particle_particle_contact_duration(make_sim, r1, r2):
    sim = collide_pair(make_sim, r1, r2, 0.5, dt_fraction=1 / 400)
    sim.step(int(0.1e-3 / 0.5 / 2 / sim.dt) - 20)  # fly until just before touching
    measured = force_duration(sim, 2000)
    m_eff = sphere_mass(r1) * sphere_mass(r2) / (sphere_mass(r1) + sphere_mass(r2))
    assert measured == pytest.approx(contact_duration(6.0e4, m_eff, 0.831), rel=0.02)


def test_particle_wall_contact_duration(make_sim):
    sim = make_sim(contact=frictionless())
    r = 1.0e-3
    sim.add_particles([[0.035 - r - 1e-6, 0, 0]], [r], velocities=[[0.4, 0, 0]])
    sim.dt = sim.contact_time() / 400
    measured = force_duration(sim, 3000)
    assert measured == pytest.approx(contact_duration(6.0e4, sphere_mass(r), 0.97), rel=0.02)


def test_damping_ratio_matches_independent_inversion():
    for e in (0.3, 0.831, 0.97, 1.0):
        assert tumbler.contact.damping_ratio(e) == pytest.approx(
            damping_ratio(e), rel=1e-9, abs=1e-12
        )


def test_contact_time_and_default_dt(make_sim):
    """dt defaults to contact_time / 25; contact_time is the smallest pair's (SPEC 2)."""
    sim = make_sim()
    sim.add_particles([[0, 0, 0], [0.01, 0, 0]], [1.0e-3, 1.5e-3])
    m1, m2 = sphere_mass(1.0e-3), sphere_mass(1.5e-3)
    x = damping_ratio(0.831)
    m_eff = m1 * m2 / (m1 + m2)
    expected = np.pi / np.sqrt(6.0e4 / m_eff * (1 - x * x))
    assert sim.contact_time() == pytest.approx(expected, rel=1e-9)
    assert sim.dt == pytest.approx(expected / 25, rel=1e-9)


def test_energy_conserved_without_dissipation(make_sim, rng):
    """e = 1, no friction, no rolling resistance: energy is conserved over > 100 collisions.

    Checked at every sample, during contacts too. Velocity Verlet's error per collision falls
    as dt^3 (2e-4 of the pair's energy at most at dt = t_c/25, 3e-6 at t_c/100, see
    docs/model.md), so this test runs at dt = t_c/100 to resolve the contacts well.
    """
    contact = frictionless(e_pp=1.0, e_pw=1.0)
    sim = make_sim(diameter=0.02, length=0.01, contact=contact)
    n, r = 60, 1.0e-3
    positions: list[np.ndarray] = []
    while len(positions) < n:  # random, non-overlapping, away from the wall
        p = np.array([*rng.uniform(-0.008, 0.008, 2), rng.uniform(-0.005, 0.005)])
        if np.hypot(p[0], p[1]) > 0.0085:
            continue
        gaps = [np.r_[p[:2] - q[:2], (p[2] - q[2] + 0.005) % 0.01 - 0.005] for q in positions]
        if all(np.linalg.norm(g) > 2.1 * r for g in gaps):
            positions.append(p)
    sim.add_particles(np.array(positions), np.full(n, r), velocities=rng.normal(0, 0.3, (n, 3)))
    sim.dt = sim.contact_time() / 100
    e0 = sim.total_energy()
    p0 = sim.momentum()
    collisions, previous, worst = 0, set(), 0.0
    while collisions < 150:
        sim.step(10)
        current = {tuple(p) for p in sim.contact_pairs()}
        collisions += len(current - previous)
        previous = current
        worst = max(worst, abs(sim.total_energy() - e0) / e0)
    assert worst < 1e-4
    assert not np.allclose(sim.momentum(), p0)  # the walls took part (they take momentum)


def test_momentum_conserved_in_particle_collisions(make_sim, rng):
    """A cluster colliding far from the wall, with the full paper law: momentum to round-off."""
    sim = make_sim(diameter=0.2, length=0.05)
    n = 12
    radii = rng.uniform(0.75e-3, 1.5e-3, n)
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    positions = np.c_[0.006 * np.cos(angles), 0.006 * np.sin(angles), rng.uniform(-2e-3, 2e-3, n)]
    velocities = -positions / 0.006 * 0.5 + rng.normal(0, 0.05, (n, 3))
    spins = rng.normal(0, 200.0, (n, 3))
    sim.add_particles(positions, radii, velocities=velocities, angular_velocities=spins)
    p0 = sim.momentum()
    scale = np.sum(sim.masses[:, None] * np.abs(velocities))
    touched = 0
    for _ in range(1000):
        sim.step(5)
        touched += len(sim.contact_pairs())
    assert touched > 20
    assert np.all(np.abs(sim.momentum() - p0) < 1e-13 * scale)
