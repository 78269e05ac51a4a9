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
    params = tumbler.ContactParams.hertz_mindlin(
        youngs_modulus=Y, poisson_ratio=NU, mu=0.0, mu_wall=0.0, rolling_r0=0.0
    )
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
    sim.add_particles(
        [[-R - gap / 2, 0, 0], [R + gap / 2, 0, 0]],
        [R, R],
        velocities=[[speed / 2, 0, 0], [-speed / 2, 0, 0]],
    )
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


def collide_with(make_sim, contact: tumbler.ContactParams, speed: float) -> float:
    """The restitution of two equal spheres meeting head-on at ``speed`` under ``contact``."""
    m_eff, r_eff = sphere_mass(R) / 2, R / 2
    t_c = hertz_contact_time(m_eff, r_eff, hertz_effective_modulus(Y, NU), speed)
    sim = make_sim(contact=contact, dt=t_c / STEPS_PER_CONTACT)
    gap = 20.5 * speed * sim.dt
    sim.add_particles([[-R - gap / 2, 0, 0], [R + gap / 2, 0, 0]], [R, R],
                      velocities=[[speed / 2, 0, 0], [-speed / 2, 0, 0]])  # fmt: skip
    sim.step(3 * STEPS_PER_CONTACT)
    v = sim.velocities
    return (v[1, 0] - v[0, 0]) / speed


@pytest.mark.parametrize("e", [0.831, 0.5])
def test_the_peers_damping_is_their_closed_form_and_restitutes_what_it_predicts(make_sim, e):
    """hertz_damping = "peers": alpha = 2 sqrt(5/6) |beta| sqrt(S_n m*) / sqrt(k_hz m*) with
    beta = ln e / sqrt(ln^2 e + pi^2), S_n = 2 E* sqrt(R* delta), k_hz = (4/3) E* sqrt(R*),
    i.e. sqrt(5) |beta| (to 1e-14); its collisions restitute what an independent integration
    of the clamped collision with that alpha gives (0.3 %, at two speeds), more than e (0.550
    for e = 0.5): the exact inversion's e is not the peers'."""
    beta = math.log(e) / math.sqrt(math.log(e) ** 2 + math.pi**2)
    alpha = 2 * math.sqrt(5 / 6) * abs(beta) * math.sqrt(2 / (4 / 3))
    assert tumbler._core.hertz_peers_damping(e) == pytest.approx(alpha, rel=1e-14)
    predicted = tsuji_collision(alpha)[0]
    assert predicted > e * 1.006  # 0.837 for 0.831, 0.550 for 0.5: beyond the 0.3 % below
    contact = hertz(e_pp=e, hertz_damping="peers")
    for speed in (0.1, 1.0):
        assert collide_with(make_sim, contact, speed) == pytest.approx(predicted, rel=3e-3)
    assert collide_with(make_sim, hertz(e_pp=e), 0.5) == pytest.approx(e, rel=3e-3)
    with pytest.raises(ValueError, match="hertz_damping must be one of 'exact', 'peers'"):
        contact.hertz_damping = "liggghts"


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
    sim = tumbler.Simulation(
        tumbler.Drum(0.07, 0.025, 0.0), contact=params, gravity=(0, -g_n, -g_t)
    )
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
    """The quick preset with the law switched (a softer solid, Y = 1e7 Pa, so that 7500 steps
    of the automatic dt, 0.025 s, let the loose fill fall into contact): finite energies, no energy
    gained beyond the rotating wall's work, every bead inside the drum, overlaps below 5 % of a
    radius, no blow-up."""
    cfg = tumbler.presets.quick()
    cfg.contact = tumbler.ContactParams.hertz_mindlin(youngs_modulus=1e7)
    sim = tumbler.from_config(cfg).simulation
    n = len(sim.radii)
    assert n > 1000
    e_before = sim.total_energy()
    sim.step(int(0.025 / sim.dt))  # some 7500 steps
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


def mindlin_period(m: float, r: float, speed: float) -> float:
    """pi sqrt((2/7) m / k_t) of Mindlin's spring at the peak overlap of an elastic Hertz impact
    at ``speed`` (effective mass m, radius r)."""
    k_hz = 4 / 3 * hertz_effective_modulus(Y, NU) * math.sqrt(r)
    peak = (5 * m * speed**2 / (4 * k_hz)) ** 0.4
    g_star = Y / (2 * (1 + NU)) / (2 * (2 - NU))
    return math.pi * math.sqrt(2 / 7 * m / (8 * g_star * math.sqrt(r * peak)))


def test_automatic_dt_resolves_the_hertz_contact_at_the_drum_speed_scale(make_sim):
    """dt = t_c / 25 at the impact speed sqrt(4 g R_d) (a fall across the drum), t_c the
    shortest of the normal contact times (pair, wall) and the periods of Mindlin's spring (wall,
    pair): here that of a pair of the particles present, 0.45 of the pair's Hertz time."""
    sim = make_sim(contact=hertz(), gravity=(0, -G, 0))
    sim.add_particles([[0, 0, 0]], [R])
    speed = math.sqrt(4 * G * 0.035)
    t_wall = hertz_contact_time(sphere_mass(R), R, hertz_effective_modulus(Y, NU), speed)
    t_pair = hertz_contact_time(sphere_mass(R) / 2, R / 2, hertz_effective_modulus(Y, NU), speed)
    tangential = mindlin_period(sphere_mass(R) / 2, R / 2, speed)
    assert tangential < mindlin_period(sphere_mass(R), R, speed) < min(t_wall, t_pair)
    assert sim.contact_time() == pytest.approx(tangential, rel=1e-9)
    assert sim.dt == pytest.approx(sim.contact_time() / 25, rel=1e-12)


# --- Mindlin's spring between beads (per-pair tangential history) ---------------------------

HEAVY = 1.0e15  # kg/m^3: beads this heavy keep their imposed velocities within 1e-9


def pressed_pair(overlap: float, speed: float, mu: float = 0.5):
    """Two heavy beads overlapping by ``overlap`` along x, bead 0 moving at ``speed`` along z
    (tangentially), bead 1 at rest, no gravity, elastic normal law (e = 1: no dashpot)."""
    sim = tumbler.Simulation(tumbler.Drum(0.07, 0.025, 0.0), contact=hertz(mu=mu, e_pp=1.0),
                             gravity=(0.0, 0.0, 0.0), dt=1.0e-6)  # fmt: skip
    half = R - overlap / 2
    sim.add_particles(
        [[-half, 0, 0], [half, 0, 0]], [R, R], density=HEAVY, velocities=[[0, 0, speed], [0, 0, 0]]
    )
    return sim


def mindlin_stiffness(overlap: float) -> float:
    """k_t = 8 G* sqrt(R* delta), G* = G / (2 (2 - nu)) of two equal beads of radius R."""
    g_star = Y / (2 * (1 + NU)) / (2 * (2 - NU))
    return 8 * g_star * math.sqrt(R / 2 * overlap)


def pair_contact(sim):
    """(overlap, normal force, tangential force) on bead 0, from positions and forces: the
    tangential force as its magnitude signed along z (the direction of the shear)."""
    x, f = sim.positions, sim.forces
    d = x[0] - x[1]
    dist = np.linalg.norm(d)
    n = d / dist
    f_n = float(f[0] @ n)
    t = f[0] - f_n * n
    return 2 * R - dist, f_n, float(np.copysign(np.linalg.norm(t), t[2]))


def test_pair_spring_follows_mindlin_then_coulomb_and_remembers():
    """Displacement-controlled shear of a Hertz contact (delta = 1 um): the tangential force is
    -k_t(delta) times the accumulated displacement (one v dt per evaluation), to 1e-4, at two
    displacements and two overlaps (k_t ~ sqrt(delta): a constant stiffness fails); above mu F_n
    it slides at |F_t| = mu F_n (to 1e-9); when the motion reverses the force unloads along the
    spring from mu F_n, still opposing the original displacement. Viscous friction (the law
    between beads before) gives a force set by the speed, the same at every displacement and
    reversed at once with the motion; a spring without the Coulomb cap never slides."""
    mu, speed, dt = 0.5, 1.0e-3, 1.0e-6
    for overlap in (1.0e-6, 4.0e-6):
        sim = pressed_pair(overlap, speed, mu)
        for steps in (20, 100):
            sim.step(steps - sim.step_count)
            delta, f_n, f_t = pair_contact(sim)
            # evaluations: the first forces (step 0), then one per step
            displacement = (steps + 1) * speed * dt
            assert f_t == pytest.approx(-mindlin_stiffness(delta) * displacement, rel=1e-4)
            assert f_n == pytest.approx(
                4 / 3 * hertz_effective_modulus(Y, NU) * math.sqrt(R / 2) * delta**1.5, rel=1e-9
            )
            assert abs(f_t) < mu * f_n  # still sticking
    # delta = 4 um slides once k_t s > mu F_n: s = mu F_n / k_t = 1.56 um, after ~1560 steps
    sim.step(2000 - sim.step_count)
    delta, f_n, f_t = pair_contact(sim)
    assert f_t == pytest.approx(-mu * f_n, rel=1e-9)
    k_t = mindlin_stiffness(delta)
    sim.set_velocities([[0, 0, -speed], [0, 0, 0]])  # reverse: the spring unloads
    sim.step(300)
    delta, f_n, f_t = pair_contact(sim)
    # 301 evaluations back (the first one re-evaluates the forces at the new velocities)
    assert f_t == pytest.approx(-(mu * f_n - k_t * 301 * speed * dt), rel=2e-3)
    assert f_t < -0.5 * mu * f_n  # still pointing the way it did, unlike viscous friction


def test_pair_spring_resets_when_the_contact_ends():
    """A loaded spring is gone once the beads separate (while still on the Verlet list), so a
    new contact of the same pair starts from zero."""
    sim = pressed_pair(2.0e-6, 1.0e-3)
    sim.step(50)
    pairs, springs = sim.state().pair_spring_pairs, sim.state().pair_springs
    assert pairs.tolist() == [[0, 1]]
    assert springs[0, 2] == pytest.approx(51 * 1.0e-3 * 1.0e-6, rel=1e-6)
    sim.set_velocities([[-1.0e-3, 0, 0], [0, 0, 0]])  # apart by 2 um in 2000 steps
    sim.step(4000)
    assert pair_contact(sim)[0] < 0 and np.array_equal(sim.contact_pairs(), np.zeros((0, 2)))
    assert [[0, 1]] == sim.neighbor_pairs().tolist()  # still listed
    assert len(sim.state().pair_spring_pairs) == 0


def hertz_bed(threads: int = 1, sort_every: int = 0, seed: int = 3) -> tumbler.Simulation:
    """135 beads (R = 1 mm) of a soft Hertz-Mindlin solid falling into a turning periodic drum
    (D = 30 mm, L = 6 mm): enough contacts that stick and slide, in a second of steps."""
    contact = tumbler.ContactParams.hertz_mindlin(youngs_modulus=1.0e7)
    sim = tumbler.Simulation(tumbler.Drum(0.03, 0.006, rpm=20.0), contact=contact,
                             gravity=(0.0, -9.81, 0.0), threads=threads,
                             sort_every=sort_every)  # fmt: skip
    g = np.mgrid[-0.008:0.008:9j, -0.011:-0.003:5j, -0.002:0.002:3j].reshape(3, -1).T
    v = np.random.default_rng(seed).normal(0.0, 0.05, g.shape)
    sim.add_particles(g, np.full(len(g), 1.0e-3), velocities=v)
    return sim


def springs_by_id(sim) -> dict[tuple[int, int], np.ndarray]:
    """The pair springs keyed by particle ids (i < j), as seen from the smaller id."""
    st = sim.state()
    out = {}
    for (i, j), s in zip(st.ids[st.pair_spring_pairs], st.pair_springs, strict=True):
        out[(min(i, j), max(i, j))] = s if i < j else -s
    return out


@pytest.mark.parametrize("threads", [1, 2])
def test_pair_springs_are_deterministic(threads):
    """The same bed run twice on the same thread count, with spatial sorts and list rebuilds
    along the way, gives bitwise the same positions, spins and pair springs (the springs of a
    row belong to its worker; rebuilds and sorts carry them over in a fixed order)."""
    runs = []
    for _ in range(2):
        sim = hertz_bed(threads=threads, sort_every=2000)
        sim.step(15000)
        runs.append(sim.state())
    a, b = runs
    assert len(a.pair_springs) > 100  # the bed holds loaded contacts
    for name in ("positions", "angular_velocities", "pair_spring_pairs", "pair_springs", "ids"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_pair_springs_follow_the_spatial_sort():
    """A sort renumbers the beads: the springs must move with their pairs (and change sign when
    a pair's order flips). Two runs identical up to step 10000, where one sorts: 4 steps later
    every spring by particle ids agrees to 1e-9 of the largest (they differ only by the order
    of the force sums). Springs left at their old slots, or not negated, differ by their own
    size."""
    a, b = hertz_bed(sort_every=0), hertz_bed(sort_every=10000)
    for sim in (a, b):
        sim.set_clock(0.0, 1)  # no sort at step 0: the runs are the same until step 10000
        sim.step(10004)
    assert np.count_nonzero(b.ids != np.arange(len(b.ids))) > 50  # b is sorted
    sa, sb = springs_by_id(a), springs_by_id(b)
    scale = max(np.abs(s).max() for s in sa.values())
    assert len(sa) > 50
    for pair in set(sa) | set(sb):
        diff = sa.get(pair, np.zeros(3)) - sb.get(pair, np.zeros(3))
        assert np.abs(diff).max() < 1e-9 * scale, pair


@pytest.mark.parametrize("sort_every", [0, 2000])
def test_resumed_hertz_run_continues_bitwise(sort_every):
    """N steps straight vs N/2, state() -> from_state(), N/2: identical arrays. A state without
    the pair springs restarts every contact's spring from zero and differs at once."""
    a = hertz_bed(sort_every=sort_every)
    a.step(20000)
    b = hertz_bed(sort_every=sort_every)
    b.step(10000)
    half = b.state()
    assert len(half.pair_springs) > 50
    c = tumbler.Simulation.from_state(
        half, b.drum, b.contact, gravity=(0.0, -9.81, 0.0), sort_every=sort_every
    )
    c.step(10000)
    sa, sc = a.state(), c.state()
    for name in ("positions", "velocities", "angular_velocities", "pair_spring_pairs",
                 "pair_springs", "wall_springs", "ids"):  # fmt: skip
        assert np.array_equal(getattr(sa, name), getattr(sc, name)), name


def test_hertz_checkpoint_resumes_bitwise(tmp_path):
    """The HDF5 checkpoint stores the pair springs (as particle ids): a run resumed from the
    file ends bitwise where the uninterrupted one does."""
    from tumbler.continuation import resume
    from tumbler.io import HDF5Output, load_checkpoint
    from tumbler.recording import run as record

    a = hertz_bed()
    record(a, 0.09, sample_interval=0.03, output=HDF5Output(tmp_path / "a.h5"), progress=False)
    b = hertz_bed()
    record(b, 0.06, sample_interval=0.03, output=HDF5Output(tmp_path / "b.h5"), progress=False)
    c = load_checkpoint(tmp_path / "b.h5")
    assert len(b.state().pair_springs) > 50
    assert springs_by_id(b).keys() == springs_by_id(c).keys()
    for key, s in springs_by_id(b).items():
        assert np.array_equal(s, springs_by_id(c)[key])
    rb = resume(tmp_path / "b.h5", until=0.09, progress=False)
    sa, sr = a.state(), rb.simulation.state()
    assert rb.simulation.step_count == a.step_count
    for name in ("positions", "velocities", "angular_velocities", "pair_springs"):
        assert np.array_equal(getattr(sa, name), getattr(sr, name)), name
