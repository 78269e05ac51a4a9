"""The contact law's parts chosen independently (docs/model.md, "Contact laws" and "Cohesion"):
the tangential part between beads (``tangential_law``) and the adhesive part (``cohesion``),
each against its closed form.

- The static spring between beads with the linear law: the tangential force is -k_s times the
  accumulated shear (k_s = 2/7 k_n) until it slides at mu F_n; viscous Coulomb with
  Hertz-Mindlin: the force is gamma_s times the slip speed, whatever the displacement.
- DMT cohesion: a pull 2 pi w R* while two bodies touch. A bead hangs under the top of the drum
  at the overlap where its repulsion balances pull-off minus weight (linear: (F - m g) / k_n;
  Hertz: ((F - m g) / k_hz)^{2/3}) and falls when its weight exceeds the pull-off force; a bead
  hangs under another while its weight is below the pair's pull-off force pi w R (R* = R / 2)
  and, heavier, leaves it when the overlap reaches zero, pulled at that moment by the pull-off
  force.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import tumbler
from theory import hertz_effective_modulus, sphere_mass
from tumbler import _core

R = 1.0e-3
G = 9.81
DRUM = 0.07
HEAVY = 1.0e9  # kg/m^3: beads so heavy that a shear is displacement-controlled (the forces
# change their speeds by < 1e-6 over the test)


def pressed_pair(contact: tumbler.ContactParams, overlap: float, speed: float):
    """Two heavy beads overlapping by ``overlap`` along x, bead 0 moving at ``speed`` along z,
    no gravity."""
    sim = tumbler.Simulation(tumbler.Drum(DRUM, 0.025, 0.0), contact=contact,
                             gravity=(0.0, 0.0, 0.0), dt=1.0e-6)  # fmt: skip
    half = R - overlap / 2
    sim.add_particles([[-half, 0, 0], [half, 0, 0]], [R, R], density=HEAVY,
                      velocities=[[0, 0, speed], [0, 0, 0]])  # fmt: skip
    return sim


def pair_contact(sim):
    """(overlap, normal force, tangential force signed along z) on bead 0."""
    x, f = sim.positions, sim.forces
    d = x[0] - x[1]
    n = d / np.linalg.norm(d)
    f_n = float(f[0] @ n)
    t = f[0] - f_n * n
    return 2 * R - float(np.linalg.norm(d)), f_n, float(np.copysign(np.linalg.norm(t), t[2]))


def test_the_linear_law_with_the_static_spring_between_beads():
    """tangential_law = "static_spring": F_t = -(2/7 k_n) x (evaluations x v dt) to 1e-4 at
    two displacements (viscous friction would give the same force at both), then sliding at
    mu F_n; the pairs' springs are part of the state (the default linear law keeps none)."""
    p = tumbler.ContactParams.paper()
    p.e_pp, p.mu, p.tangential_law = 1.0, 0.5, "static_spring"
    speed, dt, overlap = 1.0e-3, 1.0e-6, 2.0e-6
    sim = pressed_pair(p, overlap, speed)
    k_s = 2 / 7 * p.k_n
    for steps in (20, 100):
        sim.step(steps - sim.step_count)
        delta, f_n, f_t = pair_contact(sim)
        assert f_n == pytest.approx(p.k_n * delta, rel=1e-9)
        # (1e-4: the shear spins both beads up a little, which adds to the slip)
        assert f_t == pytest.approx(-k_s * (steps + 1) * speed * dt, rel=1e-4)
    assert len(sim.state().pair_springs) == 1
    # slides once k_s s > mu F_n: s = 0.5 x 0.12 N / 17143 N/m = 3.5 um, ~3500 steps
    sim.step(5000 - sim.step_count)
    delta, f_n, f_t = pair_contact(sim)
    assert f_t == pytest.approx(-p.mu * f_n, rel=1e-9)
    plain = tumbler.ContactParams.paper()
    assert len(pressed_pair(plain, overlap, speed).state().pair_springs) == 0


def test_hertz_mindlin_with_viscous_coulomb_between_beads():
    """tangential_law = "viscous_coulomb" with Hertz-Mindlin and gamma_s = 2e-3 kg/s: F_t =
    -gamma_s v_t (to 1e-6) at 20 and 200 steps (Mindlin's spring would grow with the
    displacement), and no spring in the state."""
    p = tumbler.ContactParams.hertz_mindlin(e_pp=1.0, mu=0.5, tangential_law="viscous_coulomb")
    p.gamma_s = 2.0e-3
    sim = pressed_pair(p, 2.0e-6, 1.0e-3)
    for steps in (20, 200):
        sim.step(steps - sim.step_count)
        _, f_n, f_t = pair_contact(sim)
        assert abs(f_t) < p.mu * f_n
        v_t = sim.velocities[0, 2] - sim.velocities[1, 2]
        assert f_t == pytest.approx(-p.gamma_s * v_t, rel=1e-6)
    assert len(sim.state().pair_springs) == 0


def cohesive(law: str, surface_energy: float) -> tumbler.ContactParams:
    p = (tumbler.ContactParams.paper() if law == "linear"
         else tumbler.ContactParams.hertz_mindlin())  # fmt: skip
    p.cohesion, p.surface_energy, p.mu_wall, p.rolling_r0 = "dmt", surface_energy, 0.0, 0.0
    return p


def wall_overlap(law: str, p: tumbler.ContactParams, force: float) -> float:
    """The overlap at which the law's elastic force at a wall (R* = R) is ``force``."""
    if law == "linear":
        return force / p.k_n
    k_hz = 4 / 3 * hertz_effective_modulus(p.youngs_modulus, p.poisson_ratio) * math.sqrt(R)
    return (force / k_hz) ** (2 / 3)


@pytest.mark.parametrize("law", ["linear", "hertz_mindlin"])
@pytest.mark.parametrize("ratio", [0.5, 1.05])
def test_a_bead_hangs_under_the_wall_while_its_weight_is_below_pull_off(law, ratio):
    """DMT at the wall: pull-off F = 2 pi w R, w = 2 gamma. With m g = F / 2 the bead hangs at
    the top of the drum at the overlap of repulsion F - m g (to 1e-3); with m g = 1.05 F it
    falls. Without cohesion it would fall at any weight; a pull-off with R* = R / 2 (the pair
    rule) or w = gamma would drop the bead at m g = F / 2."""
    m = sphere_mass(R)
    pull_off = m * G / ratio
    gamma = pull_off / (2 * math.pi * 2 * R)
    p = cohesive(law, gamma)
    sim = tumbler.Simulation(tumbler.Drum(DRUM, 0.025, 0.0), contact=p, gravity=(0, -G, 0))
    hang = wall_overlap(law, p, max(pull_off - m * G, 0.0))
    sim.add_particles([[0.0, DRUM / 2 - R + hang, 0.0]], [R])
    sim.step(int(0.02 / sim.dt))
    y = sim.positions[0, 1]
    if ratio < 1:
        assert y - (DRUM / 2 - R) == pytest.approx(hang, rel=1e-3)
    else:
        assert y < DRUM / 2 - R - 1e-4  # gone: falling


def hanging_pair(weight_over_pull_off: float, squeeze: float = 0.0, e_pp: float = 0.831):
    """Bead 0 held at the top by a strong wall adhesion, bead 1 hanging under it by the pair's:
    the pair's work of adhesion w set so that m g = weight_over_pull_off x pi w R; they start
    at the overlap of a repulsion max(F - m g, squeeze F)."""
    m = sphere_mass(R)
    p = cohesive("linear", 0.0)
    p.e_pp = e_pp
    pair_pull = m * G / weight_over_pull_off
    w_pair = pair_pull / (math.pi * R)  # 2 pi w R*, R* = R / 2
    table = _core.MaterialTable.single(p.to_core())
    pair, wall = table.pair(0, 0), table.wall(0, 0)
    pair.work_of_adhesion = w_pair
    wall.work_of_adhesion = 10 * w_pair  # the top bead never lets go
    table.set_pair(0, 0, pair)
    table.set_wall(0, 0, wall)
    sim = tumbler.Simulation(tumbler.Drum(DRUM, 0.025, 0.0), contact=p, gravity=(0, -G, 0),
                             materials=table)  # fmt: skip
    top_load = 10 * 2 * math.pi * w_pair * R - m * G - m * G  # repulsion at the wall, both hung
    y0 = DRUM / 2 - R + max(top_load, 0.0) / p.k_n
    gap = max(pair_pull - m * G, squeeze * pair_pull) / p.k_n
    sim.add_particles([[0.0, y0, 0.0], [0.0, y0 - 2 * R + gap, 0.0]], [R, R])
    return sim, pair_pull, gap


def test_a_bead_hangs_under_another_while_its_weight_is_below_the_pair_pull_off():
    """The pair's pull-off is 2 pi w R* with R* = R / 2: at m g = 0.8 pi w R the lower bead
    hangs, at the overlap (F - m g) / k_n (1e-3)."""
    sim, pull, gap = hanging_pair(0.8)
    sim.step(int(0.02 / sim.dt))
    overlap = 2 * R - (sim.positions[0, 1] - sim.positions[1, 1])
    assert overlap == pytest.approx(gap, rel=1e-3)


def test_a_heavier_bead_leaves_at_zero_overlap_pulled_by_the_pull_off_force():
    """At m g = 1.2 pi w R the lower bead falls: it leaves the upper one when the overlap
    reaches zero (DMT's range is the contact), and in the last step in contact the pair pulls
    it with the pull-off force less the repulsion k_n delta of that step (to 1e-9)."""
    sim, pull, _ = hanging_pair(1.2, squeeze=0.5, e_pp=1.0)  # no dashpot: repulsion k_n delta
    p = sim.contact
    last = None
    for _ in range(20000):
        sim.step(1)
        overlap = 2 * R - (sim.positions[0, 1] - sim.positions[1, 1])
        if overlap <= 0:
            break
        # the pair's force on bead 1 along +y (towards bead 0): its total force less gravity
        last = (overlap, sim.forces[1, 1] + sphere_mass(R) * G)
    assert overlap <= 0 and last is not None
    delta, pulled = last
    assert pulled == pytest.approx(pull - p.k_n * delta, rel=1e-9)
    sim.step(int(0.02 / sim.dt))
    assert sim.positions[0, 1] - sim.positions[1, 1] > 2 * R + 1e-3  # falling away
    assert sim.positions[0, 1] > DRUM / 2 - R - 1e-5  # the upper bead still hangs


def test_cohesion_and_tangential_choices_are_validated():
    p = tumbler.ContactParams.paper()
    with pytest.raises(ValueError, match="cohesion must be one of 'none', 'dmt'"):
        p.cohesion = "jkr"
    with pytest.raises(ValueError, match="tangential_law must be None"):
        p.tangential_law = "spring"
    with pytest.raises(ValueError, match="surface_energy must be >= 0"):
        p.surface_energy = -1.0
