"""The engine with a pair table of several materials (docs/model.md, "Materials and the pair
table"): each pair of materials and each bead at a wall takes its own entry's restitution,
stiffness, friction and rolling length; a table whose entries are all equal runs bitwise as a
run without materials; bad tables and ids are refused with the pair or bead named.

The tables here are built directly (``_core.MaterialTable``), independent of the mixing rules of
``tumbler.materials`` (tested in tests/test_materials.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import tumbler
from theory import sphere_mass
from tumbler import _core

G = 9.81
R = 1.0e-3


def entry(contact: tumbler.ContactParams, wall: bool = False, **changes) -> _core.PairCoefficients:
    """The one-material entry of ``contact`` (its pairs', or at a wall its walls'), changed."""
    single = _core.MaterialTable.single(contact.to_core())
    c = single.wall(0, 0) if wall else single.pair(0, 0)
    for name, value in changes.items():
        setattr(c, name, value)
    return c


def table(contact: tumbler.ContactParams, pairs: dict | None = None,
          walls: dict | None = None, n: int = 2) -> _core.MaterialTable:  # fmt: skip
    """n materials, every entry the one-material entry of ``contact`` except ``pairs``
    {(a, b): changes} and ``walls`` {a: changes} (one wall material)."""
    t = _core.MaterialTable(n, 1)
    for a in range(n):
        for b in range(a, n):
            t.set_pair(a, b, entry(contact, **(pairs or {}).get((a, b), {})))
        t.set_wall(a, 0, entry(contact, wall=True, **(walls or {}).get(a, {})))
    return t


def test_equal_entries_are_uniform_and_a_changed_one_is_not():
    p = tumbler.ContactParams.paper()
    assert _core.MaterialTable.single(p.to_core()).uniform()
    assert table(p).uniform()
    assert not table(p, pairs={(0, 1): {"mu": 0.3}}).uniform()
    assert not table(p, walls={1: {"mu": 0.3}}).uniform()
    # One stiffness for pairs and walls is what the one-material loop has.
    assert not table(p, pairs={(0, 0): {"k_n": 2e4}, (0, 1): {"k_n": 2e4},
                               (1, 1): {"k_n": 2e4}}).uniform()  # fmt: skip


def test_the_single_table_holds_the_contact_parameters():
    p = tumbler.ContactParams.paper()
    p.k_s = 1234.0
    t = _core.MaterialTable.single(p.to_core())
    pp, pw = t.pair(0, 0), t.wall(0, 0)
    assert (pp.k_n, pp.restitution, pp.mu, pp.rolling_r0) == (p.k_n, p.e_pp, p.mu, p.rolling_r0)
    assert (pw.k_n, pw.k_s, pw.restitution, pw.mu) == (p.k_n, 1234.0, p.e_pw, p.mu_wall)
    nu, y = p.poisson_ratio, p.youngs_modulus
    assert pp.e_star == y / (2 * (1 - nu * nu))
    assert pp.g_star == y / (2 * (1 + nu)) / (2 * (2 - nu))


def drum_bed(contact, materials=None, material=0, seed=3, dt=None):
    """A block of 125 touching beads at the bottom of a rotating drum, with random velocities:
    hundreds of pair contacts and a few at the wall from the first step."""
    sim = tumbler.Simulation(tumbler.Drum(0.03, 0.016, 30.0), contact=contact, seed=seed,
                             materials=materials, dt=dt)  # fmt: skip
    rng = np.random.default_rng(seed)
    grid = np.stack(np.meshgrid(*[np.arange(5)] * 3, indexing="ij"), -1).reshape(-1, 3) - 2.0
    x = grid * 1.99 * R
    x[:, 1] -= 0.015 - 0.995 * R - 4 * 1.99 * R  # the bottom row's middle bead at the wall
    ids = material if np.ndim(material) else np.full(len(x), material)
    sim.add_particles(x, np.full(len(x), R), velocities=rng.normal(0, 0.05, (len(x), 3)),
                      material=ids)  # fmt: skip
    return sim


@pytest.mark.parametrize("law", ["linear", "hertz_mindlin"])
def test_a_uniform_table_runs_bitwise_as_one_material(law):
    """Two materials with equal entries, beads of both: the same trajectory bit for bit as
    the run without materials (the one-material loop runs)."""
    p = tumbler.ContactParams.paper() if law == "linear" else tumbler.ContactParams.hertz_mindlin()
    ids = np.arange(125) % 2
    plain, two = drum_bed(p), drum_bed(p, table(p), material=ids)
    assert two.dt == plain.dt
    plain.step(1)
    assert len(plain.contact_pairs()) > 200  # every neighbour of the block touches
    plain.step(1499)
    two.step(1500)
    np.testing.assert_array_equal(two.positions, plain.positions)
    np.testing.assert_array_equal(two.angular_velocities, plain.angular_velocities)


@pytest.mark.parametrize("law", ["linear", "hertz_mindlin"])
def test_the_tabled_loop_equals_the_one_material_loop_on_equal_coefficients(law):
    """A table made non-uniform by a material no bead has runs the tabled loop: on beads of
    material 0 it gives the one-material forces (linear law: bitwise; Hertz-Mindlin's pair
    spring is 8 G* sqrt(R*) instead of (6 G*/E*) k_hz, equal to rounding)."""
    p = tumbler.ContactParams.paper() if law == "linear" else tumbler.ContactParams.hertz_mindlin()
    plain = drum_bed(p)
    tabled = drum_bed(p, table(p, pairs={(1, 1): {"mu": 0.5}}), dt=plain.dt)
    plain.step(1)
    assert len(plain.contact_pairs()) > 200
    plain.step(299)
    tabled.step(300)
    if law == "linear":
        np.testing.assert_array_equal(tabled.forces, plain.forces)
        np.testing.assert_array_equal(tabled.positions, plain.positions)
    else:
        scale = np.abs(plain.forces).max()
        np.testing.assert_allclose(tabled.forces, plain.forces, rtol=0, atol=1e-9 * scale)


def test_each_bead_slides_on_the_wall_with_its_own_friction():
    """Two beads sliding along the bottom of a resting drum, of materials whose wall entries
    have mu 0.2 and 0.6: each decelerates at its own mu g (1 %)."""
    p = tumbler.ContactParams.paper()
    t = table(p, walls={0: {"mu": 0.2}, 1: {"mu": 0.6}})
    sim = tumbler.Simulation(tumbler.Drum(0.07, 0.025, 0.0), contact=p, gravity=(0, -G, 0),
                             materials=t)  # fmt: skip
    sag = sphere_mass(R) * G / p.k_n
    y = -(0.035 - R + sag)
    # One behind the other along the axis, the less braked one ahead: they never meet.
    sim.add_particles([[0.0, y, 0.004], [0.0, y, -0.004]], [R, R],
                      velocities=[[0, 0, 0.3], [0, 0, 0.3]], material=[0, 1])  # fmt: skip
    t_, v = [], []
    for _ in range(100):
        sim.step(50)
        t_.append(sim.time)
        v.append(np.array(sim.velocities[:, 2]))
    t_, v = np.array(t_), np.array(v)
    for bead, mu in ((0, 0.2), (1, 0.6)):
        sliding = v[:, bead] > (5 / 7) * 0.3 * 1.02
        assert sliding.sum() > 10
        deceleration = -np.polyfit(t_[sliding], v[sliding, bead], 1)[0]
        assert deceleration == pytest.approx(mu * G, rel=0.01)


def test_each_bead_rolls_on_the_wall_against_its_own_rolling_length():
    """Two beads rolling along the bottom, wall entries r0 = 5e-5 m and 1e-4 m: each slows at
    (5/7) r0 g / R (1 %), as in test_wall_friction for one material."""
    p = tumbler.ContactParams.paper()
    t = table(p, walls={0: {"rolling_r0": 5e-5}, 1: {"rolling_r0": 1e-4}})
    sim = tumbler.Simulation(tumbler.Drum(0.07, 0.025, 0.0), contact=p, gravity=(0, -G, 0),
                             materials=t)  # fmt: skip
    y = -(0.035 - R + sphere_mass(R) * G / p.k_n)
    v0 = 0.05
    sim.add_particles([[0.0, y, 0.004], [0.0, y, -0.004]], [R, R],
                      velocities=[[0, 0, v0]] * 2, angular_velocities=[[v0 / R, 0, 0]] * 2,
                      material=[0, 1])  # fmt: skip
    t_, v = [], []
    for _ in range(300):
        sim.step(100)
        t_.append(sim.time)
        v.append(np.array(sim.velocities[:, 2]))
    t_, v = np.array(t_), np.array(v)
    for bead, r0 in ((0, 5e-5), (1, 1e-4)):
        rolling = v[:, bead] > 0.01
        assert rolling.sum() > 20
        slope = -np.polyfit(t_[rolling], v[rolling, bead], 1)[0]
        assert slope == pytest.approx((5 / 7) * r0 * G / R, rel=0.01)


def head_on(materials, contact, ids, speed=0.5):
    """Two beads of materials ids[0], ids[1] meeting head-on in free space: the restitution and
    the largest overlap [m]."""
    sim = tumbler.Simulation(tumbler.Drum(0.07, 0.025, 0.0), contact=contact, gravity=(0, 0, 0),
                             materials=materials, dt_fraction=1 / 200)  # fmt: skip
    sim.add_particles([[-R - 2e-4, 0, 0], [R + 2e-4, 0, 0]], [R, R],
                      velocities=[[speed, 0, 0], [-speed, 0, 0]], material=ids)  # fmt: skip
    peak = 0.0
    for _ in range(20000):
        sim.step(1)
        gap = sim.positions[1, 0] - sim.positions[0, 0] - 2 * R
        peak = max(peak, -gap)
        if gap > 0 and sim.velocities[1, 0] > 0:
            break
    v = sim.velocities
    return (v[1, 0] - v[0, 0]) / (2 * speed), peak


def test_a_pair_of_materials_collides_with_its_own_restitution_and_stiffness():
    """Restitution 0.9 / 0.5 / 0.7 and k_n 6e4 / 1.5e4 / 6e4 for the pairs (0, 0), (0, 1),
    (1, 1): a 0-1 collision comes out with e = 0.5 (to the 2.5e-3 of a step's phase, as in
    test_collisions) and, undamped, its peak overlap v sqrt(m*/k) is that of k_n = 1.5e4; a
    0-0 collision with e = 0.9."""
    p = tumbler.ContactParams.paper()
    p.mu = 0.0
    pairs = {(0, 0): {"restitution": 0.9}, (0, 1): {"restitution": 0.5, "k_n": 1.5e4},
             (1, 1): {"restitution": 0.7}}  # fmt: skip
    t = table(p, pairs=pairs)
    assert head_on(t, p, [0, 1])[0] == pytest.approx(0.5, abs=2.5e-3)
    assert head_on(t, p, [0, 0])[0] == pytest.approx(0.9, abs=2.5e-3)
    assert head_on(t, p, [1, 1])[0] == pytest.approx(0.7, abs=2.5e-3)
    elastic = table(p, pairs={(0, 1): {"restitution": 1.0, "k_n": 1.5e4}})
    e, peak = head_on(elastic, p, [1, 0], speed=0.2)
    m_eff = sphere_mass(R) / 2
    assert e == pytest.approx(1.0, abs=2.5e-3)
    assert peak == pytest.approx(2 * 0.2 * math.sqrt(m_eff / 1.5e4), rel=2e-3)


def test_the_stiffest_pair_of_materials_sets_the_time_step():
    """Undamped entries (e = 1), one pair four times stiffer: the contact time is
    pi sqrt(m*/(4 k_n)), half the one-material one."""
    p = tumbler.ContactParams.paper()
    p.e_pp = p.e_pw = 1.0
    plain = tumbler.Simulation(tumbler.Drum(0.07, 0.025, 0.0), contact=p)
    stiff = tumbler.Simulation(tumbler.Drum(0.07, 0.025, 0.0), contact=p,
                               materials=table(p, pairs={(1, 1): {"k_n": 4 * p.k_n}}))  # fmt: skip
    for sim in (plain, stiff):
        sim.add_particles([[-0.01, 0, 0], [0.01, 0, 0]], [R, R], material=[0, 1]
                          if sim is stiff else 0)  # fmt: skip
    m_eff = sphere_mass(R) / 2
    assert plain.contact_time() == pytest.approx(math.pi * math.sqrt(m_eff / p.k_n), rel=1e-12)
    assert stiff.contact_time() == pytest.approx(
        math.pi * math.sqrt(m_eff / (4 * p.k_n)), rel=1e-12
    )


def test_bad_ids_and_tables_are_refused_with_the_bead_or_pair_named():
    p = tumbler.ContactParams.paper()
    sim = tumbler.Simulation(tumbler.Drum(0.07, 0.025, 0.0), contact=p, materials=table(p))
    with pytest.raises(ValueError, match=r"material\[1\] = 2 is not a material"):
        sim.add_particles([[-0.01, 0, 0], [0.01, 0, 0]], [R, R], material=[0, 2])
    with pytest.raises(TypeError, match="material must be integer ids"):
        sim.add_particles([[-0.01, 0, 0]], [R], material=0.5)
    assert sim.n_particles == 0
    sim.add_particles([[-0.01, 0, 0], [0.01, 0, 0]], [R, R], material=[0, 1])
    np.testing.assert_array_equal(sim.material, [0, 1])
    # A table without the material of bead 1: refused, the old table kept.
    with pytest.raises(ValueError, match="particle 1 has material 1, not in a table of 1"):
        sim.materials = _core.MaterialTable.single(p.to_core())
    assert sim._engine.materials.n_materials == 2
    bad = table(p, pairs={(0, 1): {"restitution": 0.0}})
    with pytest.raises(ValueError, match=r"pair of materials 0 and 1: restitution must be in"):
        sim.materials = bad
    bad = table(p, walls={1: {"mu": -1.0}})
    with pytest.raises(ValueError, match=r"material 1 at wall material 0: mu must be"):
        sim.materials = bad
    with pytest.raises(TypeError, match="materials must be"):
        sim.materials = "glass"
    with pytest.raises(IndexError):
        _core.MaterialTable(2, 1).set_pair(0, 2, entry(p))


def test_state_round_trip_keeps_the_materials():
    """state() / from_state() carry each bead's material; the continuation is bitwise."""
    p = tumbler.ContactParams.paper()
    t = table(p, pairs={(0, 1): {"mu": 0.4}}, walls={1: {"mu": 0.3}})
    ids = np.arange(125) % 2
    sim = drum_bed(p, t, material=ids)
    sim.step(500)
    state = sim.state()
    np.testing.assert_array_equal(state.material[np.argsort(state.ids)], ids)
    again = tumbler.Simulation.from_state(state, sim.drum, p, materials=t, seed=3)
    sim.step(300)
    again.step(300)
    np.testing.assert_array_equal(again.positions, sim.positions)


def test_a_refused_change_of_table_changes_nothing():
    """dt fixed at 0.19 of the contact time (the limit is 0.2): a table with pairs 100 times
    stiffer is refused, and the engine keeps its one material and dt; a table that changes only
    a friction is taken; with a table, the contact parameters' k_n is not the pairs' (the
    table's is), so a stiffer k_n is accepted, but going back to one material with it is
    refused; None goes back to the one material."""
    p = tumbler.ContactParams.paper()
    sim = tumbler.Simulation(tumbler.Drum(0.07, 0.025, 0.0), contact=p)
    sim.add_particles([[-0.01, 0, 0], [0.01, 0, 0]], [R, R])
    contact_time = sim.contact_time()
    sim._engine.set_dt(0.19 * contact_time)
    dt = sim.dt
    stiff = {"k_n": 100 * p.k_n}
    with pytest.raises(ValueError, match="unsafe"):
        sim.materials = table(p, pairs={(0, 0): stiff, (0, 1): stiff, (1, 1): stiff},
                              walls={0: stiff, 1: stiff})  # fmt: skip
    assert not sim._engine.has_materials and sim.materials is None
    assert sim.dt == dt and sim.contact_time() == contact_time
    sim.materials = table(p, pairs={(0, 1): {"mu": 0.4}})
    assert sim._engine.has_materials and sim.dt == dt
    harder = tumbler.ContactParams.paper()
    harder.k_n = 100 * p.k_n
    sim.contact = harder
    assert sim._engine.has_materials and sim.contact_time() == contact_time
    with pytest.raises(ValueError, match="unsafe"):  # one material again: the stiff k_n's
        sim.materials = None
    assert sim._engine.has_materials and sim.materials is not None
    sim.contact = p
    sim.materials = None
    assert not sim._engine.has_materials and sim.dt == dt
