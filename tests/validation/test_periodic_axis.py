"""Contacts across the periodic boundary along z behave exactly as the unwrapped pair."""

from __future__ import annotations

import numpy as np
import pytest

L = 0.025


def oblique_pair(make_sim, z_centre: float):
    sim = make_sim(length=L)
    r1, r2 = 1.0e-3, 1.5e-3
    sep = 0.98 * (r1 + r2)  # already touching
    offset = np.array([0.3e-3, -0.2e-3, 0.0])
    dz = np.sqrt(sep**2 - offset @ offset)
    positions = np.array([[0, 0, z_centre - dz / 2], [0, 0, z_centre + dz / 2]]) + [
        0 * offset,
        offset,
    ]
    velocities = [[0.02, 0.0, 0.3], [-0.01, 0.03, -0.2]]
    spins = [[50.0, -20.0, 10.0], [0.0, 30.0, -40.0]]
    sim.add_particles(positions, [r1, r2], velocities=velocities, angular_velocities=spins)
    return sim


def test_pair_across_boundary_matches_unwrapped_pair(make_sim):
    """An oblique, spinning pair across z = +-L/2 against the same pair inside, to 1e-9: rejects
    a separation without the minimum image (no contact at all) or with the image applied to
    the wrong partner (the normal reversed)."""
    inside = oblique_pair(make_sim, 0.0)
    across = oblique_pair(make_sim, L / 2)  # centred on the boundary: one is wrapped to -L/2
    assert across.positions[1, 2] < 0 < across.positions[0, 2]
    assert len(across.contact_pairs()) == 1
    for _ in range(20):
        inside.step(10)
        across.step(10)
        np.testing.assert_allclose(across.velocities, inside.velocities, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(
            across.angular_velocities, inside.angular_velocities, rtol=1e-9, atol=1e-9
        )
        np.testing.assert_allclose(across.forces, inside.forces, rtol=1e-7, atol=1e-10)
    shift = across.unwrapped_positions - inside.unwrapped_positions
    np.testing.assert_allclose(shift[:, 2], L / 2, rtol=1e-9)
    np.testing.assert_allclose(shift[:, :2], 0.0, atol=1e-12)
    assert abs(inside.velocities[0, 2] - 0.3) > 0.1  # they really collided


def test_particle_crossing_boundary_keeps_moving(make_sim):
    """Wrapped and unwrapped positions to 1e-12 m: rejects a wrap that loses the image count or
    shifts by anything but L."""
    sim = make_sim(length=L)
    sim.add_particles([[0, 0, L / 2 - 1e-4]], [1e-3], velocities=[[0, 0, 1.0]])
    sim.run(1e-3)
    travelled = 1.0 * sim.time
    assert sim.positions[0, 2] == pytest.approx(-L / 2 - 1e-4 + travelled, abs=1e-12)
    assert sim.unwrapped_positions[0, 2] == pytest.approx(L / 2 - 1e-4 + travelled, abs=1e-12)
