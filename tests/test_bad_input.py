"""Every bad input raises ValueError or TypeError naming the parameter, and changes nothing."""

from __future__ import annotations

import numpy as np
import pytest

import tumbler

GOOD_X = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]])
GOOD_R = np.array([1e-3, 1e-3])


@pytest.fixture
def sim(make_sim):
    s = make_sim()
    s.add_particles([[0.0, -0.02, 0.0]], [1.5e-3])
    return s


@pytest.mark.parametrize(
    "kwargs, error, words",
    [
        (dict(radii=[1e-3, 0.0]), ValueError, "radii[1]"),
        (dict(radii=[1e-3, -1e-3]), ValueError, "radii[1]"),
        (dict(radii=[1e-3, 0.05]), ValueError, "drum radius"),
        (dict(density=0.0), ValueError, "density"),
        (dict(density=[2500.0, -1.0]), ValueError, "density[1]"),
        (dict(positions=[[0.0, 0.0, 0.0], [0.04, 0.0, 0.0]]), ValueError, "outside the drum"),
        (dict(positions=[[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]]), ValueError, "positions[1]"),
        (dict(positions=[[0.0, 0.0, np.inf], [0.01, 0.0, 0.0]]), ValueError, "positions[0]"),
        (dict(positions=np.zeros((3, 3))), ValueError, "positions must have shape (2, 3)"),
        (dict(positions=np.zeros((2, 2))), ValueError, "positions"),
        (dict(positions=[["a", "b", "c"], ["d", "e", "f"]]), TypeError, "positions"),
        (dict(radii=np.ones((2, 2)) * 1e-3), ValueError, "radii"),
        (dict(velocities=np.zeros((2, 4))), ValueError, "velocities"),
        (dict(velocities=[[0, 0, 0], [0, np.nan, 0]]), ValueError, "velocities[1]"),
        (dict(angular_velocities=[[0, 0, np.inf], [0, 0, 0]]), ValueError, "angular_velocities[0]"),
        (dict(species=[0.5, 1.5]), TypeError, "species"),
        (dict(species=[0, 1, 2]), ValueError, "species"),
        (dict(positions=[[0.0, 0.0, 0.0], [0.0005, 0.0, 0.0]]), ValueError, "overlap"),
    ],
)
def test_add_particles_rejects(sim, kwargs, error, words):
    args = dict(positions=GOOD_X, radii=GOOD_R, species=0, density=2500.0)
    args.update(kwargs)
    before = sim.positions.copy(), sim.dt, sim.n_particles
    with pytest.raises(error) as info:
        sim.add_particles(**args)
    assert words in str(info.value)
    assert sim.n_particles == before[2]
    np.testing.assert_array_equal(sim.positions, before[0])
    assert sim.dt == before[1]


def test_overlap_with_existing_particle_is_rejected(sim):
    with pytest.raises(ValueError, match="overlap"):
        sim.add_particles([[0.0, -0.0205, 0.0]], [1.5e-3])
    assert sim.n_particles == 1


@pytest.mark.parametrize(
    "name, value, error",
    [
        ("mu", -0.1, ValueError),
        ("mu_wall", -1.0, ValueError),
        ("e_pp", 0.0, ValueError),
        ("e_pp", 1.2, ValueError),
        ("e_pw", -0.5, ValueError),
        ("k_n", 0.0, ValueError),
        ("k_n", np.nan, TypeError),
        ("rolling_r0", -1e-5, ValueError),
        ("gamma_s", -1.0, ValueError),
        ("k_s", np.inf, ValueError),
        ("mu", "0.2", TypeError),
    ],
)
def test_contact_params_reject(name, value, error):
    params = tumbler.ContactParams.paper()
    with pytest.raises(error, match=name):
        setattr(params, name, value)
    assert getattr(params, name) == getattr(tumbler.ContactParams.paper(), name)


def test_unknown_contact_param():
    with pytest.raises(AttributeError, match="no parameter"):
        tumbler.ContactParams.paper().friction = 0.3


def test_dt_above_safe_limit_is_refused(sim):
    limit = sim.max_safe_dt()
    dt = sim.dt
    with pytest.raises(ValueError, match="dt .* unsafe"):
        sim.dt = 1.01 * limit
    assert sim.dt == dt
    sim.dt = 0.99 * limit  # allowed
    with pytest.raises(ValueError, match="dt"):
        sim.dt = -1.0


def test_fixed_dt_refuses_particles_that_make_it_unsafe(make_sim):
    sim = make_sim()
    sim.add_particles([[0, 0, 0]], [1.5e-3])
    sim.dt = 0.9 * sim.max_safe_dt()
    with pytest.raises(ValueError, match="unsafe"):
        sim.add_particles([[0.01, 0, 0]], [0.3e-3])  # much lighter: shorter contacts
    assert sim.n_particles == 1


@pytest.mark.parametrize(
    "kwargs, error, words",
    [
        (dict(diameter=0.0), ValueError, "diameter"),
        (dict(length=-1.0), ValueError, "length"),
        (dict(rpm=np.inf), ValueError, "rpm"),
        (dict(diameter="7 cm"), TypeError, "diameter"),
    ],
)
def test_drum_rejects(kwargs, error, words):
    with pytest.raises(error, match=words):
        tumbler.Drum(**kwargs)


def test_simulation_rejects_bad_arguments():
    drum = tumbler.Drum(0.07, 0.025)
    with pytest.raises(ValueError, match="gravity"):
        tumbler.Simulation(drum, gravity=(0, -9.81))
    with pytest.raises(ValueError, match="gravity"):
        tumbler.Simulation(drum, gravity=(0, np.nan, 0))
    with pytest.raises(ValueError, match="threads"):
        tumbler.Simulation(drum, threads=0)
    with pytest.raises(TypeError, match="drum"):
        tumbler.Simulation("drum")
    with pytest.raises(ValueError, match="max_overlap_fraction"):
        tumbler.Simulation(drum, max_overlap_fraction=1.5)
    with pytest.raises(TypeError, match="adaptive_threads"):
        tumbler.Simulation(drum, adaptive_threads="yes")


def test_short_periodic_drum_is_refused(make_sim):
    sim = make_sim(length=0.005)
    with pytest.raises(ValueError, match="too short"):
        sim.add_particles([[0, 0, 0]], [1.5e-3])
    assert sim.n_particles == 0


def test_step_arguments(sim):
    with pytest.raises(ValueError, match="n_steps"):
        sim.step(-1)
    with pytest.raises(ValueError, match="duration"):
        sim.run(np.nan)
    with pytest.raises(ValueError, match="add particles"):
        tumbler.Simulation(tumbler.Drum()).step(1)


def test_blow_up_is_reported_with_step_and_particle(make_sim):
    params = tumbler.ContactParams.paper()
    sim = make_sim(contact=params)
    sim.add_particles(
        [[-0.0011, 0, 0], [0.0011, 0, 0]], [1e-3, 1e-3], velocities=[[30.0, 0, 0], [-30.0, 0, 0]]
    )
    with pytest.raises(tumbler.SimulationError, match=r"step \d+ .*particle 0 overlaps particle 1"):
        sim.run(1e-4)
    assert np.all(np.isfinite(sim.positions))  # state is kept and readable
    assert sim.step_count > 0


def test_particle_leaving_drum_is_reported(make_sim):
    params = tumbler.ContactParams.paper()
    params.k_n = 1.0  # far too soft: the wall cannot hold it
    sim = make_sim(contact=params, max_overlap_fraction=0.99)
    sim.add_particles([[0.03, 0, 0]], [1e-3], velocities=[[50.0, 0, 0]])
    with pytest.raises(
        tumbler.SimulationError, match="particle 0 (left the drum|overlaps the cylinder)"
    ):
        sim.run(0.01)


@pytest.mark.parametrize("speed", [1e13, 1e18])
def test_particles_flung_far_in_one_step_are_reported_not_a_crash(make_sim, speed):
    # After one drift their centres are 1e7 m and more away: the neighbour rebuild that comes
    # first bins them into cells, and an index past INT_MAX once crashed the process.
    rng = np.random.default_rng(1)
    sim = make_sim()
    x = np.stack([np.linspace(-0.02, 0.02, 10), np.zeros(10), np.zeros(10)], axis=1)
    sim.add_particles(x, np.full(10, 1e-3), velocities=rng.normal(size=(10, 3)) * speed)
    with pytest.raises(tumbler.SimulationError, match=r"step 1 .*left the drum"):
        sim.step(5)


def test_dt_fraction(make_sim):
    sim = make_sim(dt_fraction=0.01)
    sim.add_particles([[0, 0, 0]], [1e-3])
    assert sim.dt == pytest.approx(0.01 * sim.contact_time())
    with pytest.raises(ValueError, match="dt_fraction"):
        make_sim(dt_fraction=0.3)
