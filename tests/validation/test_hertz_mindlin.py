"""The Hertz-Mindlin contact law against its closed forms (docs/model.md, "Contact laws").

Head-on collisions: Hertz's contact time t_c = 2.868 (m*^2 / (R* E*^2 v))^{1/5} and peak
overlap (15 m* v^2 / (16 E* sqrt(R*)))^{2/5} (elastic), and the restitution of Tsuji's
viscoelastic dashpot, which the model makes independent of the impact speed, at three speeds
spanning a factor 40. Tangential: a sphere on a tilted wall rolls without slip below the
Coulomb limit tan(theta) = 7/2 mu_wall and slips above it; a sliding sphere decelerates at
mu_wall g. Each test names the plausible wrong law its tolerance rejects.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import tumbler
from theory import (
    hertz_contact_time,
    hertz_effective_modulus,
    hertz_peak_overlap,
    hertz_time_coefficient,
    sphere_mass,
    tsuji_collision,
    tsuji_damping,
)

Y = 5.0e8
NU = 0.25
R = 1.0e-3
G = 9.81
# Steps per contact in the collisions: the duration is resolved to 1/1000 of it.
STEPS_PER_CONTACT = 1000


def hertz(**values: float) -> tumbler.ContactParams:
    """Hertz-Mindlin without friction or rolling resistance unless asked for."""
    params = tumbler.ContactParams.hertz_mindlin(youngs_modulus=Y, poisson_ratio=NU, mu=0.0,
                                                  mu_wall=0.0, rolling_r0=0.0)  # fmt: skip
    for name, value in values.items():
        setattr(params, name, value)
    return params


def collide(make_sim, speed: float, e: float = 1.0):
    """Two equal spheres approaching head-on at relative speed ``speed``: (contact duration,
    peak overlap, restitution) as measured from the positions step by step."""
    m_eff, r_eff = sphere_mass(R) / 2, R / 2
    t_c = hertz_contact_time(m_eff, r_eff, hertz_effective_modulus(Y, NU), speed)
    dt = t_c / STEPS_PER_CONTACT
    sim = make_sim(contact=hertz(e_pp=e), dt=dt)
    gap = 20.5 * speed * dt  # the contact starts mid-step, after some 20 steps
    sim.add_particles([[-R - gap / 2, 0, 0], [R + gap / 2, 0, 0]], [R, R],
                      velocities=[[speed / 2, 0, 0], [-speed / 2, 0, 0]])  # fmt: skip
    touching, peak = 0, 0.0
    for _ in range(3 * STEPS_PER_CONTACT):
        sim.step(1)
        x = sim.positions
        overlap = 2 * R - (x[1, 0] - x[0, 0])
        if overlap > 0:
            touching += 1
            peak = max(peak, overlap)
        elif touching:
            break
    v = sim.velocities
    return touching * dt, peak, (v[1, 0] - v[0, 0]) / speed


def test_the_closed_forms_are_the_textbook_ones():
    """The Beta-function coefficient of t_c is the textbook 2.868, and the engine's
    dimensionless elastic duration is the same number (to 1e-9) as theory's."""
    assert hertz_time_coefficient() == pytest.approx(2.868, abs=5e-4)
    assert tumbler._core.hertz_elastic_duration() == pytest.approx(
        hertz_time_coefficient() / (9 / 16) ** 0.2, rel=1e-9
    )


@pytest.mark.parametrize("speed", [0.05, 0.5, 2.0])
def test_elastic_collision_lasts_hertz_contact_time(make_sim, speed):
    """Duration and peak overlap to 0.3 % at three speeds. t_c falls as v^{-1/5} (a linear
    spring would give one duration; 2.0 vs 0.05 m/s differ by 52 %), and an effective modulus
    Y / (1 - nu^2) instead of Y / (2 (1 - nu^2)) would shorten t_c by 24 %."""
    m_eff, r_eff = sphere_mass(R) / 2, R / 2
    e_star = hertz_effective_modulus(Y, NU)
    duration, peak, e = collide(make_sim, speed)
    assert duration == pytest.approx(hertz_contact_time(m_eff, r_eff, e_star, speed), rel=3e-3)
    assert peak == pytest.approx(hertz_peak_overlap(m_eff, r_eff, e_star, speed), rel=3e-3)
    assert e == pytest.approx(1.0, abs=1e-3)


def test_damping_coefficient_matches_an_independent_integration():
    """The engine's alpha(e) (fixed-step RK4) against scipy's adaptive integration, to 1e-5;
    and alpha inverted for the unclamped dashpot (the contact ending with the overlap) would
    give the clamped law a restitution 0.70 % too high at e = 0.831: outside the 0.3 % of the
    restitution tests."""
    for e in (0.97, 0.831, 0.5, 0.2):
        assert tumbler._core.hertz_damping_for_restitution(e) == pytest.approx(
            tsuji_damping(e), rel=1e-5
        )
    wrong = tsuji_collision(tsuji_damping(0.831, clamped=False))[0]
    assert wrong / 0.831 - 1 == pytest.approx(6.96e-3, abs=2e-4)


@pytest.mark.parametrize("e", [0.831, 0.5])
def test_restitution_is_e_at_every_impact_speed(make_sim, e):
    """Restitution to 0.3 % of e at 0.05, 0.5 and 2 m/s: Tsuji's dashpot (delta^{1/4}) keeps the
    collision self-similar. A constant dashpot (gamma v_n) would make e rise with the speed, and
    the unclamped alpha(e) would miss it by 0.70 % at e = 0.831 (test above)."""
    measured = [collide(make_sim, v, e)[2] for v in (0.05, 0.5, 2.0)]
    assert measured == pytest.approx([e] * 3, rel=3e-3)
    # The damped contact is shorter than the elastic one, as the model predicts.
    alpha = tumbler._core.hertz_damping_for_restitution(e)
    assert tsuji_collision(alpha)[1] < tsuji_collision(0.0)[1]


def test_wall_restitution_at_two_speeds(make_sim):
    """A sphere hitting the resting cylinder (a wall: R* = R, m* = m) rebounds with e_pw, to
    0.3 %, at 0.1 and 1 m/s."""
    for speed in (0.1, 1.0):
        t_c = hertz_contact_time(sphere_mass(R), R, hertz_effective_modulus(Y, NU), speed)
        sim = make_sim(contact=hertz(e_pw=0.7), dt=t_c / STEPS_PER_CONTACT)
        y0 = -(0.035 - R) + 20.5 * speed * sim.dt
        sim.add_particles([[0, y0, 0]], [R], velocities=[[0, -speed, 0]])
        sim.step(3 * STEPS_PER_CONTACT)
        assert sim.velocities[0, 1] / speed == pytest.approx(0.7, rel=3e-3)


def sphere_on_tilted_wall(theta: float, mu_wall: float, v0: float = 0.0):
    """A sphere resting on the drum's bottom, gravity tilted by theta along the (straight) axis,
    starting at its static Hertz overlap so that it does not bounce."""
    params = hertz(mu_wall=mu_wall)
    g_n, g_t = G * math.cos(theta), G * math.sin(theta)
    sim = tumbler.Simulation(tumbler.Drum(0.07, 0.025, 0.0), contact=params,
                             gravity=(0, -g_n, -g_t))  # fmt: skip
    k_hz = 4 / 3 * hertz_effective_modulus(Y, NU) * math.sqrt(R)
    sag = (sphere_mass(R) * g_n / k_hz) ** (2 / 3)
    sim.add_particles([[0.0, -(0.035 - R + sag), 0.0]], [R], velocities=[[0, 0, v0]])
    return sim


@pytest.mark.parametrize("ratio", [0.8, 1.25])
def test_rolling_sticks_below_the_coulomb_limit_and_slips_above(ratio):
    """Rolling without slip needs a friction force (2/7) m g sin(theta): Mindlin's spring holds
    it (slip speed below 1e-3 of the speed, acceleration (5/7) g sin(theta) to 1 %) while
    tan(theta) < (7/2) mu_wall, and above it the sphere slips, at g (sin - mu cos) to 1 %. A
    Coulomb cap on the spring's force missing (no slip) or at mu_wall of the tangential
    weight only would fail one side."""
    mu = 0.1
    theta = math.atan(ratio * 3.5 * mu)
    sim = sphere_on_tilted_wall(theta, mu)
    sim.step(int(0.005 / sim.dt))  # the spring loads
    t0, v0 = sim.time, sim.velocities[0, 2]
    sim.step(int(0.03 / sim.dt))
    a = -(sim.velocities[0, 2] - v0) / (sim.time - t0)  # along -z
    v = -sim.velocities[0, 2]
    slip = v - sim.angular_velocities[0, 0] * -R  # surface speed at the contact point
    if ratio < 1:
        assert a == pytest.approx(5 / 7 * G * math.sin(theta), rel=0.01)
        assert abs(slip) < 1e-3 * v
    else:
        assert a == pytest.approx(G * (math.sin(theta) - mu * math.cos(theta)), rel=0.01)
        assert slip > 0.1 * v


def test_sliding_sphere_decelerates_at_mu_wall_g():
    """A sphere launched sliding along a level wall: -mu_wall g to 1 % (the Coulomb limit of the
    Mindlin spring), then rolling at 5/7 v0 to 1 %."""
    v0, mu = 0.2, 0.6
    sim = sphere_on_tilted_wall(0.0, mu, v0=v0)
    t, v = [], []
    for _ in range(200):
        sim.step(max(1, int(1e-4 / sim.dt)))
        t.append(sim.time)
        v.append(sim.velocities[0, 2])
    t, v = np.array(t), np.array(v)
    sliding = v > (5 / 7) * v0 * 1.02
    assert -np.polyfit(t[sliding], v[sliding], 1)[0] == pytest.approx(mu * G, rel=0.01)
    assert v[-1] == pytest.approx((5 / 7) * v0, rel=0.01)


def test_quick_drum_runs_with_hertz_mindlin():
    """The quick preset with the law switched (a softer solid, Y = 1e7 Pa, so that 6000 steps
    of the automatic dt let the loose fill fall into contact): finite energies, no energy
    gained beyond the rotating wall's work, every bead inside the drum, overlaps below 5 % of a
    radius, no blow-up."""
    cfg = tumbler.presets.quick()
    cfg.contact = tumbler.ContactParams.hertz_mindlin(youngs_modulus=1e7)
    sim = tumbler.from_config(cfg).simulation
    n = len(sim.radii)
    assert n > 1000
    e_before = sim.total_energy()
    sim.step(6000)
    energies = [sim.kinetic_energy(), sim.potential_energy(), sim.elastic_energy()]
    assert all(math.isfinite(x) for x in energies)
    assert sim.elastic_energy() > 0
    assert sim.total_energy() < e_before + 1e-3 * abs(e_before)
    x, r = sim.positions, sim.radii
    assert np.all(np.hypot(x[:, 0], x[:, 1]) + r < 0.035 * (1 + 0.05 * r.min() / 0.035))
    pairs = sim.contact_pairs()
    assert len(pairs) > n / 2  # the beads have met
    d = x[pairs[:, 0]] - x[pairs[:, 1]]
    d[:, 2] -= cfg.drum.length * np.round(d[:, 2] / cfg.drum.length)  # periodic along z
    ri, rj = r[pairs[:, 0]], r[pairs[:, 1]]
    assert np.max((ri + rj - np.linalg.norm(d, axis=1)) / np.minimum(ri, rj)) < 0.05


def test_bad_material_parameters_raise_clear_errors():
    with pytest.raises(ValueError, match="law must be one of"):
        tumbler.ContactParams(law="hertz")
    with pytest.raises(ValueError, match="youngs_modulus must be > 0"):
        tumbler.ContactParams.hertz_mindlin(youngs_modulus=0.0)
    with pytest.raises(TypeError, match="youngs_modulus must be a finite number"):
        tumbler.ContactParams.hertz_mindlin(youngs_modulus=float("nan"))
    for nu in (0.5, -1.0, 0.7):
        with pytest.raises(ValueError, match=r"poisson_ratio must be in \(-1, 0.5\)"):
            tumbler.ContactParams.hertz_mindlin(poisson_ratio=nu)
    # The engine's own checks, the last line of defence.
    core = tumbler.ContactParams.hertz_mindlin().to_core()
    core.poisson_ratio = 0.5
    with pytest.raises(ValueError, match="poisson_ratio"):
        tumbler._core.Engine(0.035, 0.025, 0.0, False, core, (0.0, 0.0, 0.0))
    core = tumbler.ContactParams.hertz_mindlin().to_core()
    core.youngs_modulus = float("inf")
    with pytest.raises(ValueError, match="youngs_modulus"):
        tumbler._core.Engine(0.035, 0.025, 0.0, False, core, (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="law must be 'linear' or 'hertz_mindlin'"):
        core.law = "hooke"


def test_automatic_dt_resolves_the_hertz_contact_at_the_drum_speed_scale(make_sim):
    """dt = t_c / 25 at the impact speed sqrt(4 g R_d) (a fall across the drum), for a wall
    contact of the particle present (the shorter of pair and wall times here)."""
    sim = make_sim(contact=hertz(), gravity=(0, -G, 0))
    sim.add_particles([[0, 0, 0]], [R])
    speed = math.sqrt(4 * G * 0.035)
    t_wall = hertz_contact_time(sphere_mass(R), R, hertz_effective_modulus(Y, NU), speed)
    t_pair = hertz_contact_time(sphere_mass(R) / 2, R / 2, hertz_effective_modulus(Y, NU), speed)
    # the wall's tangential (Mindlin) period may be shorter still; never longer than these
    assert sim.contact_time() <= min(t_wall, t_pair) * (1 + 1e-9)
    assert sim.contact_time() > 0.5 * min(t_wall, t_pair)
    assert sim.dt == pytest.approx(sim.contact_time() / 25, rel=1e-12)
