"""The two rolling-resistance laws (docs/model.md, "Rolling resistance"), told apart where they
differ. "relative" opposes the relative rolling velocity of the two bodies (w_i - w_j, or
w_i - Omega at the wall) with equal and opposite torques r0 |F_n|; "own_spin", the paper's
appendix, gives each body a torque r0 |F_n| against its own spin perpendicular to n, capped
by its own I w / dt. Beads as in test_pair_friction.py (centres on the x axis, overlap 1 um),
mu = 0 so that the torques are the rolling resistance alone; first-step torques against the
closed form, then the spin's history."""

from __future__ import annotations

import numpy as np
import pytest

import tumbler
from theory import sphere_mass

R1, R2 = 1.0e-3, 1.5e-3
OVERLAP = 1.0e-6  # [m]
R0 = 2.5e-5  # [m]
G = 9.81


def inertia(r: float) -> float:
    return 0.4 * sphere_mass(r) * r * r


def spinning_pair(make_sim, rolling_law: str, w1: float, w2: float, dt: float = 1e-13):
    """Beads 1 (left) and 2 (right) touching, spinning about y at w1 and w2 [rad/s]; returns
    the simulation after one step (so short that the state is the initial one) and the
    normal force's magnitude."""
    params = tumbler.ContactParams.paper()
    params.mu = 0.0
    params.rolling_r0 = R0
    params.rolling_law = rolling_law
    sim = make_sim(contact=params)
    sim.add_particles(
        [[-R1 + 0.5 * OVERLAP, 0, 0], [R2 - 0.5 * OVERLAP, 0, 0]],
        [R1, R2],
        angular_velocities=[[0, w1, 0], [0, w2, 0]],
    )
    sim.dt = dt
    sim.step(1)
    return sim, params.k_n * OVERLAP


def assert_torques(sim, t1: float, t2: float, scale: float) -> None:
    np.testing.assert_allclose(sim.torques[0], [0, t1, 0], rtol=1e-6, atol=1e-9 * scale)
    np.testing.assert_allclose(sim.torques[1], [0, t2, 0], rtol=1e-6, atol=1e-9 * scale)


def test_co_rotating_beads_are_braked_only_by_the_own_spin_law(make_sim):
    """Both beads spin at the same w about y: no relative rolling, so "relative" gives no
    torque at all, while "own_spin" brakes each bead's own spin with -r0 F_n y^ (the same
    sign on both: the paper's law does not conserve angular momentum). Rejects either law
    acting on the other's angular velocity."""
    sim, f_n = spinning_pair(make_sim, "relative", 10.0, 10.0)
    assert_torques(sim, 0.0, 0.0, R0 * f_n)
    sim, f_n = spinning_pair(make_sim, "own_spin", 10.0, 10.0)
    assert_torques(sim, -R0 * f_n, -R0 * f_n, R0 * f_n)


def test_a_bead_on_a_spinning_bead(make_sim):
    """Bead 2 spins, bead 1 is at rest. "relative": bead 1 is dragged along with +r0 F_n y^
    and bead 2 braked with -r0 F_n y^; "own_spin": bead 1 feels nothing (it has no spin to
    lose) and bead 2 is braked with -r0 F_n y^."""
    sim, f_n = spinning_pair(make_sim, "relative", 0.0, 10.0)
    assert_torques(sim, R0 * f_n, -R0 * f_n, R0 * f_n)
    sim, f_n = spinning_pair(make_sim, "own_spin", 0.0, 10.0)
    assert_torques(sim, 0.0, -R0 * f_n, R0 * f_n)


def test_beads_rolling_on_each_other_agree_under_both_laws(make_sim):
    """Counter-rotating beads (w1 > 0 > w2): each bead's own spin has the sign of the relative
    rolling as seen from it, so both laws give -r0 F_n y^ on bead 1 and +r0 F_n y^ on bead 2."""
    for law in ("relative", "own_spin"):
        sim, f_n = spinning_pair(make_sim, law, 6.0, -4.0)
        assert_torques(sim, -R0 * f_n, R0 * f_n, R0 * f_n)


def test_own_spin_is_capped_per_bead_and_never_reverses(make_sim):
    """Slow spins (cap below r0 F_n): each bead's torque is capped at its own I_i |w_i| / dt,
    not at the pair's I_eff. The forces of a step are evaluated after its first half kick,
    which (capped) halves each spin: after step 1 the torques are exactly -I_i (w_i/2) / dt and
    after its second half kick w_i = w_i0 / 4 (to 1e-6); then the spins decay to zero and never
    change sign. Rejects the relative law's I_eff cap (bead 2 would reverse) and no cap."""
    dt = 1e-7
    limit = R0 * 6.0e4 * OVERLAP
    w1 = 0.3 * limit * dt / inertia(R1)  # the caps are 0.3 and 0.2 r0 F_n
    w2 = 0.2 * limit * dt / inertia(R2)
    sim, _ = spinning_pair(make_sim, "own_spin", w1, w2, dt)
    assert_torques(sim, -inertia(R1) * 0.5 * w1 / dt, -inertia(R2) * 0.5 * w2 / dt, limit)
    w = sim.angular_velocities
    assert w[0, 1] == pytest.approx(w1 / 4, rel=1e-6)
    assert w[1, 1] == pytest.approx(w2 / 4, rel=1e-6)
    for _ in range(20):
        sim.step(1)
        w = sim.angular_velocities
        assert 0.0 <= w[0, 1] <= w1 / 4 and 0.0 <= w[1, 1] <= w2 / 4


def bead_carried_by_the_wall(rolling_law: str, rpm: float = 30.0):
    """One bead at the bottom of a rotating drum, moving with the wall as a rigid body (its
    centre at Omega x r, its spin Omega z^): no slip and no rolling relative to the wall."""
    params = tumbler.ContactParams.paper()
    params.rolling_r0 = R0
    params.rolling_law = rolling_law
    drum = tumbler.Drum(0.07, 0.025, rpm)
    sim = tumbler.Simulation(drum, contact=params, gravity=(0, -G, 0))
    omega = rpm * 2 * np.pi / 60
    y = -(0.035 - R1 + sphere_mass(R1) * G / params.k_n)  # at its static overlap
    sim.add_particles(
        [[0.0, y, 0.0]], [R1], velocities=[[-omega * y, 0, 0]], angular_velocities=[[0, 0, omega]]
    )
    sim.step(1)
    return sim


def test_a_bead_carried_by_the_rotating_wall():
    """At the wall the relative law sees no rolling (w - Omega = 0), the own-spin law brakes
    the bead's spin Omega z^ with -r0 F_n z^, to 1e-3 of r0 F_n. F_n is the weight m g: the
    bead starts at its static overlap, and in one step the overlap changes by 1e-4 of it."""
    f_n = sphere_mass(R1) * G
    for law, factor in (("relative", 0.0), ("own_spin", -1.0)):
        sim = bead_carried_by_the_wall(law)
        # The tangential force acts at the contact point -R y^ (the forces include gravity,
        # which, like the normal force, is parallel to the lever and adds no torque).
        lever = np.cross([0.0, -R1, 0.0], sim.forces[0])
        rolling = sim.torques[0] - lever
        np.testing.assert_allclose(rolling, [0, 0, factor * R0 * f_n], atol=1e-3 * R0 * f_n)


def test_rolling_law_is_validated_and_recorded():
    params = tumbler.ContactParams.paper()
    with pytest.raises(ValueError, match="rolling_law"):
        params.rolling_law = "paper"
    assert params.rolling_law == "own_spin"  # the default (docs/reproduction.md, Fig. 12)
    params.rolling_law = "relative"
    assert params.to_core().rolling_law == "relative"
    assert tumbler.ContactParams.from_core(params.to_core()).rolling_law == "relative"
