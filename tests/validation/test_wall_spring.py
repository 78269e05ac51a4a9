"""The walls' static-friction spring (paper eq. 3) in its sticking regime, its reset when a
contact ends, and the walls' surface speed, on the cylinder and on the flat end walls.

A sphere resting on a wall (gravity pressing it on) and given a small tangential velocity v0
sticks: its contact point is held by the spring k_s, whose effective mass is that of the
contact point, m_t = 1 / (1/m + R^2/I) = 2/7 m (solid sphere). The stretch is
u(t) = (v0 / w_t) sin(w_t t) with w_t = sqrt(k_s / m_t) = sqrt(7 k_s / (2 m)), as long as
k_s |u| < mu_w m g. With the default k_s = 2/7 k_n, w_t = sqrt(k_n / m).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import curve_fit

import tumbler
from theory import sphere_mass

G = 9.81
R = 1.0e-3
R_D = 0.035
L = 0.025
M = sphere_mass(R)


def resting_sphere(wall: str, rpm: float = 0.0, k_s: float | None = None, at=(0.0, 0.0),
                   velocity=(0.0, 0.0, 0.0), dt_fraction: float = 1 / 100):  # fmt: skip
    """A sphere at rest on the cylinder's bottom ("cylinder": gravity -y, ``at`` = (z, unused))
    or on the end wall at z = -L/2 ("end": gravity -z, ``at`` = (x, y)), placed at its static
    overlap so that it does not bounce."""
    params = tumbler.ContactParams.paper()
    params.rolling_r0 = 0.0
    params.k_s = k_s
    sag = M * G / params.k_n
    if wall == "cylinder":
        drum = tumbler.Drum(2 * R_D, L, rpm)
        gravity, x = (0, -G, 0), [0.0, -(R_D - R + sag), at[0]]
    else:
        drum = tumbler.Drum(2 * R_D, L, rpm, end_walls=True)
        gravity, x = (0, 0, -G), [at[0], at[1], -(L / 2 - R + sag)]
    sim = tumbler.Simulation(drum, contact=params, gravity=gravity, dt_fraction=dt_fraction)
    sim.add_particles([x], [R], velocities=[velocity])
    return sim, params


def spring_of(sim, wall: str) -> np.ndarray:
    return np.array(
        sim.wall_springs[0] if wall == "cylinder" else sim._engine.end_wall_springs[0][0]
    )


@pytest.mark.parametrize("wall", ["cylinder", "end"])
@pytest.mark.parametrize("k_s", [None, 3.0e4])
def test_sticking_spring_oscillates_at_the_contact_points_frequency(wall, k_s):
    """Frequency and amplitude of the stretch to 2e-3 (dt = t_c/100, 2.5 periods). Rejects
    k_s = k_n (w_t 1.87 x), the force applied at the centre instead of the contact point (no
    torque: m_t = m, w_t 0.53 x), a given k_s ignored (3e4 N/m: w_t 1.32 x the default's), an
    end wall without its spring (u stays 0) and a spring without history (no oscillation).
    The Coulomb limit mu_w m g / k_s is more than 4 amplitudes away: it must not act."""
    v0 = 5.0e-5
    velocity = (0.0, 0.0, v0) if wall == "cylinder" else (v0, 0.0, 0.0)
    sim, params = resting_sphere(wall, k_s=k_s, velocity=velocity)
    stiffness = 2 / 7 * params.k_n if k_s is None else k_s
    w_t = math.sqrt(7 * stiffness / (2 * M))
    amplitude = v0 / w_t
    assert 4 * stiffness * amplitude < params.mu_wall * M * G  # well inside sticking
    t, u = [], []
    axis = 2 if wall == "cylinder" else 0
    while sim.time < 2.5 * 2 * math.pi / w_t:
        sim.step(1)
        t.append(sim.time)
        u.append(spring_of(sim, wall)[axis])
    t, u = np.array(t), np.array(u)

    def model(t, a, w, phase):
        return a * np.sin(w * t + phase)

    (a, w, _), _ = curve_fit(model, t, u, p0=(amplitude, w_t, 0.0))
    print(
        f"{wall} k_s={stiffness:.4g}: w/w_t - 1 = {w / w_t - 1:+.1e}, a/a_t - 1 = "
        f"{abs(a) / amplitude - 1:+.1e}"
    )
    assert w == pytest.approx(w_t, rel=2e-3)
    assert abs(a) == pytest.approx(amplitude, rel=2e-3)
    # The centre's velocity oscillates between v0 and 3/7 v0 (the spring's impulse shared by
    # the translation and the rotation), its mean is the rolling speed 5/7 v0.
    v = sim.velocities[0, axis]
    assert 3 / 7 * v0 * (1 - 1e-3) < v < v0 * (1 + 1e-3)


@pytest.mark.parametrize("wall", ["cylinder", "end"])
def test_spring_is_forgotten_when_the_contact_ends(wall):
    """A sticking sphere is lifted off the wall in one step: its spring, stretched by the slip,
    must be exactly zero from the step the contact ends, and a new contact starts from zero
    (its stretch after the first step is one step's slip at most). A spring never reset would
    keep its stretch (here 1e-9 m) and carry it into the next contact.

    The lift must not end the contact through the Coulomb truncation instead (a clamped F_n = 0
    truncates the spring to zero in the contact's last evaluation, reset or not): the upward
    speed is 2 overlaps per step, so the sphere is off within one drift while the last
    evaluation still has F_n = k xi - gamma v > 0 (gamma v / k xi = 2 gamma / (k dt) = 0.44
    at the default dt)."""
    v0 = 5.0e-5
    velocity = (0.0, 0.0, v0) if wall == "cylinder" else (v0, 0.0, 0.0)
    sim, params = resting_sphere(wall, velocity=velocity, dt_fraction=1 / 25)
    sim.step(17)  # about a quarter period: the spring near its largest stretch
    stretched = spring_of(sim, wall)
    assert np.linalg.norm(stretched) > 0.5e-9
    x = sim.positions[0]
    overlap = math.hypot(x[0], x[1]) + R - R_D if wall == "cylinder" else R - (x[2] + L / 2)
    up = 1 if wall == "cylinder" else 2  # away from the wall
    v = np.array(sim.velocities)
    v[0, up] = 2.0 * overlap / sim.dt
    gamma = 2 * tumbler.contact.damping_ratio(params.e_pw) * math.sqrt(params.k_n * M)
    assert gamma * v[0, up] < 0.6 * params.k_n * overlap  # F_n > 0 in the last evaluation
    sim.set_velocities(v)
    sim.step(1)
    assert np.array_equal(spring_of(sim, wall), [0.0, 0.0, 0.0])
    while np.all(spring_of(sim, wall) == 0.0):  # falls back
        sim.step(1)
        assert sim.time < 0.1
    speed = np.linalg.norm(sim.velocities[0]) + R * np.linalg.norm(sim.angular_velocities[0])
    assert np.linalg.norm(spring_of(sim, wall)) <= 1.01 * speed * sim.dt
    assert np.linalg.norm(spring_of(sim, wall)) < 0.1 * np.linalg.norm(stretched)


def contact_point_slip(sim, wall: str, omega: float) -> tuple[np.ndarray, float]:
    """Velocity of the sphere's surface at its wall contact relative to the wall's, and the
    wall's surface speed there, from the state (independent of the engine's kinematics)."""
    x, v, w = (np.array(a[0]) for a in (sim.positions, sim.velocities, sim.angular_velocities))
    if wall == "cylinder":
        out = np.array([x[0], x[1], 0.0]) / math.hypot(x[0], x[1])  # centre to contact point
        point = out * R_D
    else:
        out = np.array([0.0, 0.0, -1.0])
        point = np.array([x[0], x[1], -L / 2])
    surface = v + np.cross(w, R * out)
    wall_v = np.cross([0.0, 0.0, omega], point)
    return surface - wall_v, float(np.linalg.norm(wall_v))


@pytest.mark.parametrize("wall, rpm", [("cylinder", 14.0), ("cylinder", -14.0), ("end", 14.0)])
def test_sphere_dropped_on_a_turning_wall_is_taken_along_at_its_surface_speed(wall, rpm):
    """A sphere at rest on a wall turning at Omega: friction mu_w m g drags it until its contact
    point moves with the wall at |Omega z^ x r| (Omega R_d on the cylinder). From rest the
    friction impulse J gives v = J/m and R w = 5/2 J/m, so the slip ends at t* = V / (7/2
    mu_w g) with the centre at 2/7 V. Checked: the contact point's mean velocity after t*
    against the wall's to 1e-4 (measured 1e-5), and the centre's speed against 2/7 V to 5e-3
    (measured 2e-3: the sphere climbs the wall a little). Rejects a wall speed halved (the
    contact point at V/2), a wrong sign, an end wall standing still or without friction (the
    sphere stays at rest)."""
    omega = rpm * 2 * math.pi / 60
    at = (0.0, 0.0) if wall == "cylinder" else (0.02, 0.01)
    sim, params = resting_sphere(wall, rpm=rpm, at=at)
    _, speed = contact_point_slip(sim, wall, omega)
    t_star = speed / (3.5 * params.mu_wall * G)
    sim.run(1.5 * t_star)
    slips, centre = [], []
    while sim.time < 3 * t_star:
        sim.step(5)
        slip, wall_speed = contact_point_slip(sim, wall, omega)
        slips.append(slip / wall_speed)
        centre.append(np.linalg.norm(sim.velocities[0]) / wall_speed)
    print(
        f"{wall} {rpm} rpm: |mean slip| / V = {np.linalg.norm(np.mean(slips, axis=0)):.1e}, "
        f"centre / V = {np.mean(centre):.5f} (2/7 = {2 / 7:.5f})"
    )
    assert np.linalg.norm(np.mean(slips, axis=0)) < 1e-4  # the spring's micro-slip averages out
    assert np.mean(centre) == pytest.approx(2 / 7, rel=5e-3)
