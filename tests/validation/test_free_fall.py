"""Gravity reaches the engine as configured: a bead touching nothing falls as
x(t) = x0 + v0 t + g t^2 / 2, which velocity Verlet integrates exactly for a constant force (up
to rounding). Every way a user sets g up is followed to the positions: the Simulation's
argument, its default (the paper's -9.81 m/s^2 along y), ``from_config``, and
``Simulation.from_state`` (what a resume builds), so a factor lost or applied twice on any of
those ways fails here and not only when a resume happens to apply it twice."""

from __future__ import annotations

import numpy as np
import pytest

import tumbler

DRUM = tumbler.Drum(0.07, 0.025, 0.0)  # periodic along z: a fall along z never lands


def fall(sim: tumbler.Simulation, duration: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Step ``sim`` for about ``duration`` [s]; (time elapsed, displacement, velocity change)
    of every bead, the displacement from the unwrapped positions."""
    x0, v0, t0 = sim.unwrapped_positions.copy(), sim.velocities.copy(), sim.time
    sim.step(int(duration / sim.dt))
    t = sim.time - t0
    return t, sim.unwrapped_positions - x0 - v0 * t, sim.velocities - v0


@pytest.mark.parametrize("g", [(0.0, 0.0, -3.7), (0.4, -1.0, 2.5)])
def test_free_fall_follows_the_configured_gravity(g):
    """Two gravities (one along the axis, one oblique; no wall reached in 20 ms): displacement
    g t^2 / 2 and velocity g t to 1e-9; sim.gravity reads back g exactly."""
    sim = tumbler.Simulation(DRUM, gravity=g)
    sim.add_particles([[0.0, 0.0, 0.0]], [1.0e-3], velocities=[[0.01, 0.02, 0.0]])
    t, dx, dv = fall(sim, 0.02)
    assert np.allclose(dx[0], 0.5 * np.array(g) * t**2, rtol=1e-9, atol=1e-15)
    assert np.allclose(dv[0], np.array(g) * t, rtol=1e-9, atol=1e-15)
    assert np.array_equal(sim.gravity, g)


def test_default_gravity_is_the_papers():
    """No gravity given: -9.81 m/s^2 along y, followed to 1e-9 by a bead falling from the axis
    for 20 ms (2 mm, far from the wall)."""
    sim = tumbler.Simulation(DRUM)
    sim.add_particles([[0.0, 0.0, 0.0]], [1.0e-3])
    t, dx, dv = fall(sim, 0.02)
    assert np.allclose(dx[0], [0.0, -9.81 * t**2 / 2, 0.0], rtol=1e-9, atol=1e-15)
    assert np.allclose(dv[0], [0.0, -9.81 * t, 0.0], rtol=1e-9, atol=1e-15)


def test_from_state_keeps_falling_with_the_configured_gravity():
    """A Simulation rebuilt from the state of a falling one (the resume path) with the same g
    continues the fall: the total displacement after both legs is g T^2 / 2 to 1e-9, so the
    second leg applied g once, not twice or half."""
    g = (0.0, 0.0, -2.0)
    sim = tumbler.Simulation(DRUM, gravity=g)
    sim.add_particles([[0.0, 0.0, 0.0]], [1.0e-3])
    x0 = sim.unwrapped_positions.copy()
    fall(sim, 0.01)
    again = tumbler.Simulation.from_state(sim.state(), DRUM, gravity=g)
    fall(again, 0.01)
    total = again.time
    assert np.allclose(
        again.unwrapped_positions[0] - x0[0], 0.5 * np.array(g) * total**2, rtol=1e-9, atol=1e-15
    )
    assert np.allclose(again.velocities[0], np.array(g) * total, rtol=1e-9, atol=1e-15)


def test_a_configured_bed_falls_at_g_before_it_touches():
    """``from_config`` (the quick preset, freshly filled at rest): over the first 20 steps every
    bead that has touched nothing, neither bead nor wall, has gained velocity g t (-9.81 m/s^2
    along y) to 1e-9, and they are most of the bed."""
    experiment = tumbler.from_config(tumbler.presets.quick())
    sim = experiment.simulation
    n = sim.n_particles
    touched = np.zeros(n, dtype=bool)
    v0, t0 = sim.velocities.copy(), sim.time
    for _ in range(20):
        sim.step(1)
        touched[sim.contact_pairs().ravel()] = True
        r = np.hypot(sim.positions[:, 0], sim.positions[:, 1]) + sim.radii
        touched |= r >= 0.035  # at the cylinder
    free = ~touched
    assert free.sum() > 0.5 * n
    t = sim.time - t0
    dv = sim.velocities[free] - v0[free]
    assert np.allclose(dv, [0.0, -9.81 * t, 0.0], rtol=1e-9, atol=1e-12)
