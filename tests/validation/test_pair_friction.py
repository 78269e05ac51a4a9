"""The particle-particle tangential law (paper eq. 2; docs/model.md, "Tangential forces"):
viscous friction F_t = -gamma_s v_t below the Coulomb limit, -mu F_n v_t^ above it, acting at
the contact point of each bead (no rolling resistance here: test_wall_friction.py). Two
overlapping beads at rest in the normal direction, one sliding past the other; forces and
torques of the first evaluation against the closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tumbler
from theory import damping_ratio, sphere_mass

R1, R2 = 1.0e-3, 1.5e-3
OVERLAP = 1.0e-6  # [m]


def sliding_pair(make_sim, slip: float, gamma_s: float | None = None, threads: int = 1,
                 gamma_s_ratio: float = 1.0):  # fmt: skip
    """Bead 1 (left) slides along +y past bead 2 (right), centres on the x axis."""
    params = tumbler.ContactParams.paper()
    params.gamma_s = gamma_s
    params.gamma_s_ratio = gamma_s_ratio
    # Without rolling resistance: the friction's torque spins the beads at once, and their
    # relative rolling would add r0 F_n to the torques.
    params.rolling_r0 = 0.0
    sim = make_sim(contact=params, threads=threads)
    x1 = -R1 + 0.5 * OVERLAP
    x2 = R2 - 0.5 * OVERLAP
    sim.add_particles([[x1, 0, 0], [x2, 0, 0]], [R1, R2], velocities=[[0, slip, 0], [0, 0, 0]])
    # A step so short that the state the forces are evaluated at is the initial one
    # (relative change of the velocities below 1e-9).
    sim.dt = 1e-13
    sim.step(1)
    return sim, params


def pair_gamma_n(params: tumbler.ContactParams) -> float:
    m1, m2 = sphere_mass(R1), sphere_mass(R2)
    return 2.0 * damping_ratio(params.e_pp) * math.sqrt(params.k_n * m1 * m2 / (m1 + m2))


def check_pair(sim, params, friction: float) -> None:
    """Forces: normal k_n overlap apart, friction against bead 1's slip (on 2: reversed).
    Torques: the friction force at -R_i n on each bead (n from 2 to 1 = -x)."""
    normal = params.k_n * OVERLAP
    f1 = np.array([-normal, -friction, 0.0])
    np.testing.assert_allclose(sim.forces[0], f1, rtol=1e-7, atol=1e-12 * normal)
    np.testing.assert_allclose(sim.forces[1], -f1, rtol=1e-7, atol=1e-12 * normal)
    # (R1 x^) x (-f y^) = -R1 f z^ ; (-R2 x^) x (+f y^) = -R2 f z^
    np.testing.assert_allclose(sim.torques[0], [0, 0, -R1 * friction], rtol=1e-6, atol=1e-18)
    np.testing.assert_allclose(sim.torques[1], [0, 0, -R2 * friction], rtol=1e-6, atol=1e-18)


@pytest.mark.parametrize("threads", [1, 2])
def test_slow_slip_is_viscous_with_the_pairs_gamma_n(make_sim, threads):
    """F_t = gamma_n slip to 1e-7, at the contact point (torques -R_i F_t): rejects gamma_s
    from another mass than the pair's m_eff, Coulomb friction at low slip (mu F_n, 2000x), the
    force applied at the centre (no torque) or at the midpoint of the centres (torque
    (R1 + R2)/2 F_t on both)."""
    slip = 1e-4  # gamma_n slip ~ 5e-6 N, well below mu k_n overlap = 1.1e-2 N
    sim, params = sliding_pair(make_sim, slip, threads=threads)
    gamma = pair_gamma_n(params)
    assert gamma * slip < 0.01 * params.mu * params.k_n * OVERLAP
    check_pair(sim, params, gamma * slip)


def test_slow_slip_is_viscous_with_a_given_gamma_s(make_sim):
    slip, gamma_s = 1e-4, 0.02  # [m/s], [kg/s]
    sim, params = sliding_pair(make_sim, slip, gamma_s=gamma_s)
    assert gamma_s != pytest.approx(pair_gamma_n(params), rel=0.1)
    check_pair(sim, params, gamma_s * slip)


@pytest.mark.parametrize("ratio", [10.0, 0.25])
def test_gamma_s_ratio_scales_the_pairs_gamma_n(make_sim, ratio):
    """gamma_s = ratio x gamma_n of the pair (the calibration's "10 gamma_n"); a ratio that were
    ignored (1 x gamma_n) or applied as an absolute value (ratio kg/s) fails."""
    slip = 1e-5
    sim, params = sliding_pair(make_sim, slip, gamma_s_ratio=ratio)
    gamma = ratio * pair_gamma_n(params)
    assert gamma * slip < 0.01 * params.mu * params.k_n * OVERLAP
    check_pair(sim, params, gamma * slip)
    assert sim.contact.gamma_s is None and sim.contact.gamma_s_ratio == ratio


def test_a_huge_gamma_s_ratio_is_pure_coulomb(make_sim):
    """gamma_s_ratio = 1e4 (the calibration's pure Coulomb): already at 1 mm/s of slip the force
    sits at mu F_n."""
    sim, params = sliding_pair(make_sim, 1e-3, gamma_s_ratio=1e4)
    assert 1e4 * pair_gamma_n(params) * 1e-3 > params.mu * params.k_n * OVERLAP
    check_pair(sim, params, params.mu * params.k_n * OVERLAP)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("inf"), float("nan")])
def test_gamma_s_ratio_must_be_positive_and_finite(bad):
    params = tumbler.ContactParams.paper()
    with pytest.raises(ValueError, match="gamma_s_ratio"):
        params.gamma_s_ratio = bad
    assert params.gamma_s_ratio == 1.0


@pytest.mark.parametrize("gamma_s", [None, 0.02])
def test_fast_slip_is_capped_at_mu_times_the_normal_force(make_sim, gamma_s):
    """Fast slip: mu F_n to 1e-7: rejects an uncapped viscous force (5x and more) and a cap
    from the wall's mu_w (0.6 instead of 0.19)."""
    slip = 5.0  # viscous force 0.1-0.3 N, above mu k_n overlap = 1.1e-2 N
    sim, params = sliding_pair(make_sim, slip, gamma_s=gamma_s)
    gamma = pair_gamma_n(params) if gamma_s is None else gamma_s
    assert gamma * slip > 5 * params.mu * params.k_n * OVERLAP
    check_pair(sim, params, params.mu * params.k_n * OVERLAP)


def rolling_pair(make_sim, spin: float, r0: float, dt: float):
    """Beads 1 and 2 as above (overlap 1 um, at rest), counter-rotating about y so that their
    surfaces do not slip at the contact (R1 w1 + R2 w2 = 0) but roll on each other with the
    relative angular velocity u = w1 - w2 = spin y^. mu = 0: no tangential force at all, so the
    torques are the rolling resistance alone."""
    params = tumbler.ContactParams.paper()
    params.mu = 0.0
    params.rolling_r0 = r0
    params.rolling_law = (
        "relative"  # the law with the pair's I_eff cap (own spin: test_rolling_laws)
    )
    sim = make_sim(contact=params)
    w1 = spin * R2 / (R1 + R2)
    w2 = -spin * R1 / (R1 + R2)
    sim.add_particles(
        [[-R1 + 0.5 * OVERLAP, 0, 0], [R2 - 0.5 * OVERLAP, 0, 0]],
        [R1, R2],
        angular_velocities=[[0, w1, 0], [0, w2, 0]],
    )
    sim.dt = dt
    return sim, params


def inertia(r: float) -> float:
    return 0.4 * sphere_mass(r) * r * r


def test_pair_rolling_resistance_is_r0_times_the_normal_force(make_sim):
    """Torque -r0 F_n u^ on bead 1 and +r0 F_n u^ on bead 2 (paper appendix), to 1e-6. Rejects
    pair rolling resistance switched off (every other pair test has r0 = 0), and a torque on
    one bead only or of the same sign on both (angular momentum would not be conserved)."""
    r0 = 2.5e-5
    sim, params = rolling_pair(make_sim, 10.0, r0, 1e-13)  # the cap I_eff/dt is far above
    sim.step(1)
    torque = r0 * params.k_n * OVERLAP
    assert inertia(R1) * 10.0 / 1e-13 > 1e6 * torque
    np.testing.assert_allclose(sim.torques[0], [0, -torque, 0], rtol=1e-6, atol=1e-12 * torque)
    np.testing.assert_allclose(sim.torques[1], [0, +torque, 0], rtol=1e-6, atol=1e-12 * torque)
    # no tangential force: the forces are the normal ones alone
    np.testing.assert_allclose(sim.forces[0], [-params.k_n * OVERLAP, 0, 0], rtol=1e-6)


def test_pair_rolling_resistance_is_capped_by_the_pairs_effective_inertia(make_sim):
    """Slow relative rolling: the torque is capped at I_eff |u| / dt with
    I_eff = 1 / (1/I_1 + 1/I_2), which stops the relative rolling within one step and never
    reverses it. The forces of a step are evaluated after its first half kick, which (capped)
    halves u: the torques after step 1 are exactly -+I_eff (u0/2) / dt, and after the second
    half kick u = u0/4 (to 1e-6). Rejects a cap with the paper's I of one bead (I_1: the
    torque 2 % lower, I_2: the rolling reversed), no cap (r0 F_n, 6.7x the capped torque) and
    no rolling resistance."""
    r0, dt = 2.5e-5, 1e-7
    i_eff = 1.0 / (1.0 / inertia(R1) + 1.0 / inertia(R2))
    torque_limit = r0 * 6.0e4 * OVERLAP
    spin = 0.3 * torque_limit * dt / i_eff  # the cap is 0.3 r0 F_n
    sim, _ = rolling_pair(make_sim, spin, r0, dt)
    sim.step(1)
    capped = i_eff * 0.5 * spin / dt
    np.testing.assert_allclose(sim.torques[0], [0, -capped, 0], rtol=1e-6, atol=1e-9 * capped)
    np.testing.assert_allclose(sim.torques[1], [0, +capped, 0], rtol=1e-6, atol=1e-9 * capped)
    w = sim.angular_velocities
    assert w[0, 1] - w[1, 1] == pytest.approx(spin / 4, rel=1e-6)
    for wrong in (inertia(R1), inertia(R2)):  # a cap with one bead's inertia: after the kick
        u1 = spin * (1.0 - 0.5 * wrong / i_eff)  # u = 0.43 u0 (I_1), -3.8 u0 (I_2: reversed)
        assert abs(wrong * u1 / dt / capped - 1.0) > 0.01
    assert torque_limit > 6 * capped
    for _ in range(20):  # and it never turns back
        sim.step(1)
        assert 0.0 <= sim.angular_velocities[0, 1] - sim.angular_velocities[1, 1] <= spin / 4
