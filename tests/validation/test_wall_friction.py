"""A sphere on the bottom of a resting drum, moving along the (straight) axis: the wall acts
as a plane. Sliding obeys mu_w g; rolling resistance decelerates a rolling sphere at
(5/7) r0 g / R and stops it without turning it back (paper eq. 3 and appendix)."""

from __future__ import annotations

import numpy as np
import pytest

import tumbler
from theory import sphere_mass

G = 9.81
R = 1.0e-3


def sphere_on_wall(mu_wall: float = 0.6, r0: float = 0.0, v0: float = 0.2, rolling: bool = False,
                   rolling_law: str = "relative"):  # fmt: skip
    params = tumbler.ContactParams.paper()
    params.mu_wall = mu_wall
    params.rolling_r0 = r0
    params.rolling_law = rolling_law
    sim = tumbler.Simulation(tumbler.Drum(0.07, 0.025, 0.0), contact=params, gravity=(0, -G, 0))
    sag = sphere_mass(R) * G / params.k_n  # start at the static overlap: no bounce
    spin = [[v0 / R, 0.0, 0.0]] if rolling else None  # w x (-R y^) = -v: no slip
    sim.add_particles(
        [[0.0, -(0.035 - R + sag), 0.0]], [R], velocities=[[0, 0, v0]], angular_velocities=spin
    )
    return sim


def trace(sim, samples: int, every: int):
    t, v, z = [], [], []
    for _ in range(samples):
        sim.step(every)
        t.append(sim.time)
        v.append(sim.velocities[0, 2])
        z.append(sim.unwrapped_positions[0, 2])
    return np.array(t), np.array(v), np.array(z)


def test_sliding_sphere_decelerates_at_mu_wall_g():
    """Sliding: -mu_w g to 1 %; then rolling at 5/7 v0 to 1 %. Rejects the particles' mu (0.19)
    at the wall (3x slower), a viscous law (deceleration falling with the slip), and the
    friction applied at the centre (no spin-up: it would slide to rest instead of rolling)."""
    v0 = 0.2
    sim = sphere_on_wall(v0=v0)
    t, v, _ = trace(sim, 400, 50)
    sliding = v > (5 / 7) * v0 * 1.02
    deceleration = -np.polyfit(t[sliding], v[sliding], 1)[0]
    assert deceleration == pytest.approx(0.6 * G, rel=0.01)
    # Friction spins it up until it rolls, at 5/7 of the initial speed (solid sphere).
    assert v[-1] == pytest.approx((5 / 7) * v0, rel=0.01)
    assert sim.angular_velocities[0, 0] * R == pytest.approx(v[-1], rel=0.01)


@pytest.mark.parametrize("mu_wall", [0.2, 0.6])
def test_sliding_scales_with_mu_wall(mu_wall):
    """mu_w g for two mu_w, to 1 %: rejects a Coulomb limit that ignored mu_wall."""
    sim = sphere_on_wall(mu_wall=mu_wall, v0=0.3)
    t, v, _ = trace(sim, 100, 50)
    sliding = v > (5 / 7) * 0.3 * 1.02
    assert -np.polyfit(t[sliding], v[sliding], 1)[0] == pytest.approx(mu_wall * G, rel=0.01)


@pytest.mark.parametrize("rolling_law", ["relative", "own_spin"])
def test_rolling_resistance_decelerates_stops_and_never_reverses(rolling_law):
    """Deceleration (5/7) r0 g / R and stopping time to 1 %; at rest afterwards. Rejects no
    rolling resistance (rolls on), the resistance applied as a force r0 F_n / R on the centre
    (r0 g / R: 40 % more), and an uncapped torque (it would turn the sphere back once
    stopped). The wall is at rest, so the sphere's own spin is its spin relative to the wall
    and both rolling laws must agree."""
    r0, v0 = 1.0e-4, 0.05
    sim = sphere_on_wall(r0=r0, v0=v0, rolling=True, rolling_law=rolling_law)
    t, v, z = trace(sim, 1000, 100)
    predicted = (5 / 7) * r0 * G / R
    rolling = v > 0.01
    assert -np.polyfit(t[rolling], v[rolling], 1)[0] == pytest.approx(predicted, rel=0.01)
    stopped = np.argmax(v <= 1e-6)
    assert stopped > 0
    assert t[stopped] == pytest.approx(v0 / predicted, rel=0.01)
    after = slice(stopped, None)
    assert np.all(np.abs(v[after]) < 1e-5)  # at rest, up to the spring's micro-rocking
    assert np.all(np.diff(z[after]) > -1e-9)  # never rolls back (1e-9 m = 1e-6 R)
    assert np.abs(sim.angular_velocities[0, 0]) < 1e-2


def test_rolling_without_resistance_rolls_on():
    """r0 = 0: the rolling speed is kept to 1e-6 (a spurious wall friction on rolling fails)."""
    sim = sphere_on_wall(r0=0.0, v0=0.05, rolling=True)
    _, v, _ = trace(sim, 50, 100)
    assert np.allclose(v, 0.05, rtol=1e-6)


def test_rolling_resistance_torque_is_r0_times_normal_force():
    """The rolling torque at the wall is r0 F_n = r0 m g to 1e-3: rejects the particle's
    weight times another lever (R, or a torque proportional to the spin), to 1e-3."""
    r0 = 2.5e-5
    sim = sphere_on_wall(r0=r0, v0=0.05, rolling=True)
    sim.step(10)
    weight = sphere_mass(R) * G
    # Total torque = friction lever (-R y^) x F + rolling resistance, which is r0 |F_n|
    # opposing the spin (+x).
    friction_torque = np.cross([0.0, -R, 0.0], sim.forces[0])
    assert sim.torques[0, 0] - friction_torque[0] == pytest.approx(-r0 * weight, rel=1e-3)
