"""Head-on collisions against the analytic linear spring-dashpot (docs/model.md, "Normal force").

Each test names the plausible wrong law it must reject and checks that its tolerance does: the
textbook damping ratio x = -ln e / sqrt(pi^2 + ln^2 e) (right only for an attractive dashpot),
an unclamped normal force (the contact ends with the overlap, not with the force), an undamped
or wrongly damped contact, a wrong effective mass.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import tumbler
from theory import (
    clamped_restitution,
    contact_duration,
    damping_ratio,
    damping_ratio_by_integration,
    frictionless,
    integrated_collision,
    sphere_mass,
    textbook_damping_ratio,
    unclamped_restitution,
)

# Restitution of one collision at dt = t_c/100 depends on where in a step the contact starts:
# the error is first order in dt and changes sign with that phase (max 2.07e-3 over 8 phases,
# measured for the three pairs below). Its mean over 8 evenly spaced phases is within 3.9e-4.
DT_FRACTION = 1 / 100
PHASES = 8
TOL_MEAN = 1.0e-3
TOL_ONE = 2.5e-3
# The durations are counted in whole steps of t_c/2000: resolution 5e-4.
DURATION_FRACTION = 1 / 2000
TOL_DURATION = 2.0e-3


def collide_pair(make_sim, r1: float, r2: float, speed: float, dt_fraction: float,
                 phase: float = 0.0, contact: tumbler.ContactParams | None = None):  # fmt: skip
    """Two spheres approaching head-on along x, the contact starting at ``phase`` (a fraction
    of a step) after a whole number of steps."""
    sim = make_sim(contact=contact or frictionless(), dt_fraction=dt_fraction)
    sim.add_particles([[-r1 - 1e-4, 0, 0], [r2 + 1e-4, 0, 0]], [r1, r2])  # only to get dt
    gap = (40 + phase) * 2 * speed * sim.dt
    sim = make_sim(contact=contact or frictionless(), dt_fraction=dt_fraction)
    x1, x2 = -(r1 + 0.5 * gap), r2 + 0.5 * gap
    sim.add_particles(
        [[x1, 0, 0], [x2, 0, 0]], [r1, r2], velocities=[[speed, 0, 0], [-speed, 0, 0]]
    )
    return sim


def pair_restitution(make_sim, r1, r2, speed=0.5, contact=None, dt_fraction=DT_FRACTION):
    """Measured restitution for PHASES contact onsets spread over one step."""
    out = []
    for k in range(PHASES):
        sim = collide_pair(make_sim, r1, r2, speed, dt_fraction, k / PHASES, contact)
        sim.step(int(2 * contact_time_steps(sim)) + 60)
        for _ in range(1000):  # until apart (slowly, when overdamped): a free flight
            if len(sim.contact_pairs()) == 0:
                break
            sim.step(int(contact_time_steps(sim)))
        assert len(sim.contact_pairs()) == 0
        v = sim.velocities
        out.append((v[1, 0] - v[0, 0]) / (2 * speed))
    return np.array(out)


def contact_time_steps(sim) -> float:
    return sim.contact_time() / sim.dt


def test_wrong_laws_are_outside_the_restitution_tolerances():
    """The two plausible wrong laws for e_pp = 0.831 move it by +0.70 % and -0.75 %."""
    e = 0.831
    textbook = clamped_restitution(textbook_damping_ratio(e)) / e - 1.0
    unclamped = unclamped_restitution(damping_ratio(e)) / e - 1.0
    assert textbook == pytest.approx(+6.96e-3, abs=1e-5)
    assert unclamped == pytest.approx(-7.48e-3, abs=1e-5)
    for wrong in (textbook, unclamped):
        assert abs(wrong) > TOL_ONE + 0.002  # beyond one collision's time-step error too
        assert abs(wrong) > 5 * TOL_MEAN


@pytest.mark.parametrize("r1, r2", [(1.0e-3, 1.0e-3), (1.0e-3, 1.5e-3), (0.75e-3, 1.5e-3)])
def test_particle_particle_restitution(make_sim, r1, r2):
    """e_pp = 0.831 at dt = t_c/100: the mean over contact onsets to 1e-3, each to 2.5e-3.
    Rejects the textbook damping ratio (+7.0e-3) and an unclamped dashpot (-7.5e-3)."""
    e = pair_restitution(make_sim, r1, r2)
    print(f"{r1} {r2}: mean {e.mean() / 0.831 - 1:+.2e}, worst {np.abs(e / 0.831 - 1).max():.2e}")
    assert e.mean() == pytest.approx(0.831, rel=TOL_MEAN)
    np.testing.assert_allclose(e, 0.831, rtol=TOL_ONE)


def wall_rebound(make_sim, speed: float, phase: float, rpm: float = 0.0) -> float:
    """Restitution of a normal impact on the cylinder at the bottom, the contact starting at
    ``phase`` of a step."""
    r = 1.0e-3
    probe = make_sim(contact=frictionless(), dt_fraction=DT_FRACTION)
    probe.add_particles([[0, 0, 0]], [r])
    gap = (40 + phase) * speed * probe.dt
    sim = make_sim(contact=frictionless(), rpm=rpm, dt_fraction=DT_FRACTION)
    sim.add_particles([[0, -(0.035 - r - gap), 0]], [r], velocities=[[0, -speed, 0]])
    sim.step(int(3 * contact_time_steps(sim)) + 60)
    assert sim.positions[0, 1] > -(0.035 - r)  # it came back off the wall
    return sim.velocities[0, 1] / speed


def test_particle_wall_restitution(make_sim):
    """e_pw = 0.97 at dt = t_c/100, the mean over onsets to 1e-3 and each to 2.5e-3. Rejects a
    wall damped with the mass of a pair of equal spheres (m/2 instead of m: e = 0.979), and an
    undamped wall (e = 1). (At the wall the textbook ratio and the clamp change e by 2e-4
    only: the contact duration below rejects the unclamped law.)"""
    e = np.array([wall_rebound(make_sim, 0.4, k / PHASES) for k in range(PHASES)])
    print(f"wall: mean {e.mean() / 0.97 - 1:+.2e}, worst {np.abs(e / 0.97 - 1).max():.2e}")
    assert e.mean() == pytest.approx(0.97, rel=TOL_MEAN)
    np.testing.assert_allclose(e, 0.97, rtol=TOL_ONE)
    pair_mass = clamped_restitution(damping_ratio(0.97) / math.sqrt(2.0))
    assert abs(pair_mass / 0.97 - 1.0) > 3 * TOL_ONE and 1.0 / 0.97 - 1.0 > 3 * TOL_ONE


def end_wall_rebound(phase: float, speed: float = 0.4) -> float:
    """Restitution of a normal impact on the end wall at z = -L/2 of a turning drum."""
    r, half = 1.0e-3, 0.0125
    drum = tumbler.Drum(0.07, 2 * half, rpm=30.0, end_walls=True)
    probe = tumbler.Simulation(
        drum, contact=frictionless(), gravity=(0, 0, 0), dt_fraction=DT_FRACTION
    )
    probe.add_particles([[0, 0, 0]], [r])
    gap = (40 + phase) * speed * probe.dt
    sim = tumbler.Simulation(
        drum, contact=frictionless(), gravity=(0, 0, 0), dt_fraction=DT_FRACTION
    )
    sim.add_particles([[0.01, 0, -(half - r - gap)]], [r], velocities=[[0, 0, -speed]])
    sim.step(int(3 * contact_time_steps(sim)) + 60)
    assert sim.positions[0, 2] > -(half - r)  # back off the wall
    return sim.velocities[0, 2] / speed


def test_end_wall_restitution():
    """The flat end walls have the cylinder's normal law: e_pw = 0.97 at dt = t_c/100, the mean
    over 8 onsets to 1e-3, each to 2.5e-3 (off the axis of a turning drum: the wall's in-plane
    motion must not leak into the normal law). Rejects an undamped end wall (e = 1) and one
    damped with m/2 (0.979)."""
    e = np.array([end_wall_rebound(k / PHASES) for k in range(PHASES)])
    assert e.mean() == pytest.approx(0.97, rel=TOL_MEAN)
    np.testing.assert_allclose(e, 0.97, rtol=TOL_ONE)


@pytest.mark.parametrize("rpm", [-30.0, 30.0])
def test_rotating_wall_restitution_is_unchanged_head_on(make_sim, rpm):
    """A normal impact on a turning, frictionless wall rebounds with e_pw as well (to 2.5e-3):
    a wall whose motion leaked into the normal law (e.g. its surface velocity taken along n)
    would change it by far more."""
    e = [wall_rebound(make_sim, 0.4, phase, rpm=rpm) for phase in (0.0, 0.5)]
    np.testing.assert_allclose(e, 0.97, rtol=TOL_ONE)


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
    """The force-carrying duration of the clamped law with the pair's m_eff, to 2e-3 (steps of
    t_c/2000). Rejects the unclamped law (the contact lasts until the overlap ends: +4.1 %),
    an undamped one (+3.9 %), and the mass of the smaller bead for m_eff (+14 % and more)."""
    sim = collide_pair(make_sim, r1, r2, 0.5, DURATION_FRACTION)
    sim.step(35)  # the gap closes after 40 steps
    measured = force_duration(sim, 3000)
    m1, m2 = sphere_mass(r1), sphere_mass(r2)
    m_eff = m1 * m2 / (m1 + m2)
    expected = contact_duration(6.0e4, m_eff, 0.831)
    assert measured == pytest.approx(expected, rel=TOL_DURATION)
    x = damping_ratio(0.831)
    w0 = math.sqrt(6.0e4 / m_eff)
    unclamped, undamped = math.pi / (w0 * math.sqrt(1 - x * x)), math.pi / w0
    for wrong in (unclamped, undamped):
        assert abs(wrong / expected - 1.0) > 10 * TOL_DURATION


def test_particle_wall_contact_duration(make_sim):
    """Against the wall (x = 0.0098) the clamped, the unclamped and the undamped durations
    differ by 0.62 %: measured to 2e-3 at steps of t_c/2000, the wrong two are rejected."""
    sim = make_sim(contact=frictionless(), dt_fraction=DURATION_FRACTION)
    r = 1.0e-3
    sim.add_particles([[0.035 - r - 1e-6, 0, 0]], [r], velocities=[[0.4, 0, 0]])
    measured = force_duration(sim, 4000)
    expected = contact_duration(6.0e4, sphere_mass(r), 0.97)
    assert measured == pytest.approx(expected, rel=TOL_DURATION)
    x = damping_ratio(0.97)
    w0 = math.sqrt(6.0e4 / sphere_mass(r))
    for wrong in (math.pi / (w0 * math.sqrt(1 - x * x)), math.pi / w0):
        assert abs(wrong / expected - 1.0) > 3 * TOL_DURATION


def test_damping_ratio_matches_independent_inversion():
    for e in (0.3, 0.831, 0.97, 1.0):
        assert tumbler.contact.damping_ratio(e) == pytest.approx(
            damping_ratio(e), rel=1e-9, abs=1e-12
        )


@pytest.mark.parametrize("e", [0.02, 0.05, 0.1, 0.13, 0.2, 0.5])
def test_damping_ratio_on_both_branches_matches_a_numerical_collision(e):
    """Below e ~ 0.135 (exp(-2), critical damping) the clamped law is overdamped: the engine's
    closed form must agree with a collision integrated numerically (theory.integrated_collision),
    to 1e-9. An inversion confined to x < 1 (the underdamped formula) could not go below
    e = 0.1353; the textbook ratio gives x < 1 for every e."""
    x = tumbler.contact.damping_ratio(e)
    assert x == pytest.approx(damping_ratio_by_integration(e), rel=1e-9)
    assert (x > 1.0) == (e < math.exp(-2.0))
    assert textbook_damping_ratio(e) < 1.0


@pytest.mark.parametrize("e", [0.05, 0.1])
def test_overdamped_collision(make_sim, e):
    """A head-on collision with e_pp in the overdamped range: the rebound and the contact time
    (the clamped force-carrying duration, which sets dt there) against the numerical
    collision. The underdamped formula would give NaN or e(x = 1) = 0.135 (+35 % and +170 %).
    The dashpot's force jumps to gamma v0 at the onset, so the time-step error is first order
    and large here: -2.0 % at dt = t_c/100, -0.52 % and -0.34 % (mean over onsets) at
    t_c/400, the dt used, checked to 1 %."""
    r1, r2 = 1.0e-3, 1.5e-3
    contact = frictionless(e_pp=e)
    x = damping_ratio_by_integration(e)
    m1, m2 = sphere_mass(r1), sphere_mass(r2)
    duration = integrated_collision(x)[1] * math.sqrt(m1 * m2 / (m1 + m2) / 6.0e4)
    probe = make_sim(contact=contact)
    probe.add_particles([[-0.002, 0, 0], [0.002, 0, 0]], [r1, r2])
    assert probe.contact_time() == pytest.approx(duration, rel=1e-9)
    measured = pair_restitution(make_sim, r1, r2, contact=contact, dt_fraction=1 / 400)
    print(f"e = {e}: mean {measured.mean() / e - 1:+.2e}")
    assert measured.mean() == pytest.approx(e, rel=1e-2)
    assert abs(math.exp(-2.0) / e - 1) > 0.3


def test_contact_time_and_default_dt(make_sim):
    """dt defaults to contact_time / 25; contact_time is the smallest pair's (docs/model.md,
    "Time step and blow-ups")."""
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
    docs/model.md), so this test runs at dt = t_c/100 to resolve the contacts well. Rejects any
    damping left at e = 1 (the clamp or a dashpot: a collision at x = 0.001 loses 1e-3), an
    integrator of lower order (explicit Euler gains (1 + (pi/100)^2)^100 - 1 = 10 % per
    collision here) and a wall that is not elastic.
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
    """A cluster colliding far from the wall, with the full paper law: momentum to round-off
    (1e-13 of sum m |v|). Rejects pair forces that are not equal and opposite (a force given
    to one partner only, or a halo entry lost between workers)."""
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


def angular_momentum(sim) -> np.ndarray:
    """Total angular momentum about the origin, sum m x cross v + I w [kg m^2/s]."""
    x, v = sim.unwrapped_positions, np.asarray(sim.velocities)
    m = np.asarray(sim.masses)
    inertia = 0.4 * m * np.asarray(sim.radii) ** 2
    return (m[:, None] * np.cross(x, v)).sum(axis=0) + (
        inertia[:, None] * sim.angular_velocities
    ).sum(axis=0)


def colliding_cluster(make_sim, rng, contact):
    sim = make_sim(diameter=0.2, length=0.05, contact=contact)
    n = 12
    radii = rng.uniform(0.75e-3, 1.5e-3, n)
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    positions = np.c_[0.006 * np.cos(angles), 0.006 * np.sin(angles), rng.uniform(-2e-3, 2e-3, n)]
    velocities = -positions / 0.006 * 0.5 + rng.normal(0, 0.05, (n, 3))
    sim.add_particles(
        positions, radii, velocities=velocities, angular_velocities=rng.normal(0, 200.0, (n, 3))
    )
    return sim


@pytest.mark.parametrize("law", ["frictionless", "paper"])
def test_angular_momentum_in_particle_collisions(make_sim, rng, law):
    """A cluster colliding far from the walls (about 120 contacts over 5000 steps).

    frictionless, with rolling resistance: normal forces are central and the rolling torques
    equal and opposite, so the angular momentum is conserved to round-off: measured 1.4e-12 of
    the spin angular momentum the contacts exchange, checked to 1e-9.
    paper (viscous Coulomb friction too): the friction acts at -R_i n on i and +R_j n on j, two
    points an overlap apart, so the angular momentum changes by the overlap times the friction
    impulse: measured 3.0e-4 of the spin exchanged, checked to 1e-2. Rejects a tangential force
    applied at the centres (no lever arm: the orbital angular momentum it changes is not given
    back to the spins, a change of order 1 of the exchange) and rolling torques that are not
    equal and opposite. Both with the relative rolling law: the own-spin law does not conserve
    the angular momentum (the next test)."""
    if law == "frictionless":
        contact = frictionless(rolling_r0=2.5e-5, rolling_law="relative")
    else:
        contact = tumbler.ContactParams.paper()
        contact.rolling_law = "relative"
    change = _angular_momentum_change(make_sim, rng, contact)
    print(f"{law}: |dL| / exchanged spin = {change:.1e}")
    assert change < (1e-9 if law == "frictionless" else 1e-2)


def test_the_own_spin_law_does_not_conserve_angular_momentum(make_sim, rng):
    """The paper's own-spin rolling law brakes each bead's own spin, so the two torques of a
    pair are not equal and opposite (docs/model.md, "Rolling resistance"): the same frictionless
    cluster changes its angular momentum by a measured 8.9e-2 of the spin exchanged, where the
    relative law keeps it to 1e-12 (above). Rejects an own-spin law that gave the partner minus
    the bead's torque."""
    change = _angular_momentum_change(
        make_sim, rng, frictionless(rolling_r0=2.5e-5, rolling_law="own_spin")
    )
    print(f"own spin: |dL| / exchanged spin = {change:.1e}")
    assert change > 1e-2


def _angular_momentum_change(make_sim, rng, contact) -> float:
    """|change of the cluster's angular momentum| over 5000 steps / the spin it exchanged."""
    sim = colliding_cluster(make_sim, rng, contact)
    inertia = 0.4 * np.asarray(sim.masses) * np.asarray(sim.radii) ** 2
    l0, w0 = angular_momentum(sim), np.array(sim.angular_velocities)
    touched = 0
    for _ in range(1000):
        sim.step(5)
        touched += len(sim.contact_pairs())
    assert touched > 50
    exchanged = np.sum(inertia[:, None] * np.abs(sim.angular_velocities - w0))
    assert exchanged > 1e-3 * np.sum(inertia[:, None] * np.abs(w0))  # the contacts did turn them
    return float(np.abs(angular_momentum(sim) - l0).max() / exchanged)
