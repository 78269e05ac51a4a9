"""The Python API: zero-copy views, their lifetime, parameters, determinism."""

from __future__ import annotations

import gc

import h5py
import numpy as np
import pytest

import tumbler
from tumbler.io import HDF5Output
from tumbler.recording import KineticEnergy, run


@pytest.fixture
def two(make_sim):
    sim = make_sim(gravity=(0, -9.81, 0))
    sim.add_particles([[0, -0.03, 0], [0.01, -0.02, 0.005]], [1e-3, 1.5e-3], species=[0, 1],
                      velocities=[[0.1, 0, 0], [0, 0, 0]])  # fmt: skip
    return sim


def test_views_are_zero_copy_and_follow_the_run(two):
    x = two.positions
    assert x.shape == (2, 3) and x.dtype == np.float64
    assert not x.flags.writeable
    assert np.shares_memory(x, two.positions)
    before = x.copy()
    two.step(100)
    assert not np.array_equal(x, before)  # the same memory, updated by the engine
    np.testing.assert_array_equal(x, two.positions)


def test_views_outlive_their_simulation(make_sim):
    sim = make_sim()
    sim.add_particles([[0, 0, 0]], [1e-3], velocities=[[0.2, 0, 0]])
    v, x = sim.velocities, sim.positions
    del sim
    gc.collect()
    assert v[0, 0] == 0.2 and x.shape == (1, 3)


def test_views_stay_valid_when_particles_are_added(two):
    old = two.positions
    copy = old.copy()
    two.add_particles([[-0.01, -0.02, 0]], [1e-3])
    np.testing.assert_array_equal(old, copy)  # stale but valid memory
    assert two.positions.shape == (3, 3)


def test_masses_radii_species(two):
    np.testing.assert_allclose(two.masses, 2500 * 4 / 3 * np.pi * two.radii**3)
    np.testing.assert_array_equal(two.species, [0, 1])
    assert two.n_particles == 2


def test_contact_params_are_copied_and_changeable(two):
    params = two.contact
    assert params == tumbler.ContactParams.paper()
    params.mu = 0.3
    assert two.contact.mu == pytest.approx(0.19)
    two.contact = params
    assert two.contact.mu == pytest.approx(0.3)
    assert two.contact.gamma_s is None and two.contact.k_s is None


def test_paper_preset_values():
    p = tumbler.ContactParams.paper()
    assert (p.k_n, p.e_pp, p.e_pw, p.mu, p.mu_wall, p.rolling_r0) == (
        6e4,
        0.831,
        0.97,
        0.19,
        0.6,
        2.5e-5,
    )


def test_drum_units():
    drum = tumbler.Drum(diameter=0.07, length=0.025, rpm=15.0)
    assert drum.radius == 0.035
    assert drum.omega == pytest.approx(15 * 2 * np.pi / 60)
    assert tumbler.Drum.from_omega(0.07, 0.025, drum.omega).rpm == pytest.approx(15.0)


def test_run_rounds_to_whole_steps(two):
    n = two.run(1e-3)
    assert n == round(1e-3 / two.dt)
    assert two.time == pytest.approx(n * two.dt)
    assert two.step_count == n


def test_bitwise_deterministic(make_sim, rng):
    def trajectory(threads=1, steps=3000):
        sim = make_sim(gravity=(0, -9.81, 0), diameter=0.03, length=0.012, threads=threads)
        r = np.random.default_rng(3)
        x = np.c_[r.uniform(-0.008, 0.008, (40, 2)), r.uniform(-0.006, 0.006, 40)]
        keep = [0]
        for i in range(1, 40):
            if np.all(np.linalg.norm(x[keep] - x[i], axis=1) > 2.2e-3):
                keep.append(i)
        sim.add_particles(
            x[keep], np.full(len(keep), 1e-3), velocities=r.normal(0, 0.1, (len(keep), 3))
        )
        sim.step(steps)
        return np.array(sim.positions), np.array(sim.angular_velocities)

    a, b = trajectory(), trajectory()
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    # Two workers: bitwise reproducible too, and the same physics as one worker (the sums
    # differ in order only, so before chaos sets in the runs agree to round-off).
    c, d = trajectory(threads=2), trajectory(threads=2)
    assert np.array_equal(c[0], d[0]) and np.array_equal(c[1], d[1])
    np.testing.assert_allclose(c[0], a[0], rtol=0, atol=1e-9)


def test_energy_bookkeeping(two):
    ke = 0.5 * two.masses[0] * 0.1**2
    assert two.kinetic_energy() == pytest.approx(ke)
    assert two.potential_energy() == pytest.approx(9.81 * (two.masses * two.positions[:, 1]).sum())
    assert two.elastic_energy() == 0.0


def test_spatial_sort_reorders_rows_consistently(make_sim):
    """sort_every reorders every per-particle array together; ids say which row is which,
    and the physics is the same as without sorting (to round-off over a short run)."""
    r = np.random.default_rng(5)
    grid = np.mgrid[-0.012:0.012:9j, -0.025:-0.005:7j, -0.01:0.01:6j].reshape(3, -1).T
    grid = r.permutation(grid + r.uniform(-1e-4, 1e-4, grid.shape))
    radii = r.choice([0.75e-3, 1.0e-3], len(grid))
    species = (radii > 0.9e-3).astype(int)
    runs = []
    for sort_every in (0, 40):
        sim = make_sim(gravity=(0, -9.81, 0), rpm=10.0, sort_every=sort_every)
        sim.add_particles(grid, radii, species)
        sim.step(200)
        runs.append(sim)
    plain, sorted_ = runs
    np.testing.assert_array_equal(plain.ids, np.arange(len(grid)))
    assert not np.array_equal(sorted_.ids, np.arange(len(grid)))  # rows really moved
    rows = np.argsort(sorted_.ids)  # row of each id
    np.testing.assert_array_equal(sorted_.species[rows], species)
    np.testing.assert_array_equal(sorted_.radii[rows], radii)
    np.testing.assert_allclose(sorted_.positions[rows], plain.positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sorted_.velocities[rows], plain.velocities, rtol=0, atol=1e-9)


def test_fewer_threads_than_workers_give_the_same_result(tmp_path):
    """If OpenMP grants fewer threads than asked (here a limit of 1), each thread runs several
    workers' shares: the result is bitwise that of the full team (which here is kept for
    every step: adaptive_threads=False)."""
    import os
    import subprocess
    import sys

    script = tmp_path / "run.py"
    script.write_text(
        "import numpy as np, sys, tumbler\n"
        "sim = tumbler.Simulation(tumbler.Drum(0.03, 0.012, rpm=20), gravity=(0, -9.81, 0),"
        " threads=2, adaptive_threads=sys.argv[2] == 'adaptive')\n"
        "g = np.mgrid[-0.008:0.008:7j, -0.01:-0.004:3j, -0.003:0.003:3j].reshape(3, -1).T\n"
        "sim.add_particles(g, np.full(len(g), 1.0e-3))\n"
        "sim.step(2000)\n"
        "np.save(sys.argv[1], np.asarray(sim.positions))\n"
    )
    results = []
    for limit, mode in ((None, "fixed"), ("1", "adaptive")):
        env = dict(os.environ)
        env.pop("OMP_THREAD_LIMIT", None)
        if limit:
            env["OMP_THREAD_LIMIT"] = limit
        out = tmp_path / f"x{limit}.npy"
        subprocess.run(
            [sys.executable, str(script), str(out), mode], check=True, env=env, timeout=120
        )
        results.append(np.load(out))
    assert np.array_equal(results[0], results[1])


def test_two_workers_run_many_short_steps_without_deadlock(tmp_path):
    """Workers meet at only some points of a step (the first worker never waits for the second
    between its pair forces and its next drift). On a tiny bed, whose steps take microseconds,
    the threads' relative timing varies most: a flag read by one thread while the other has run
    ahead into the next step once hung this within ten runs. A hang shows as a trial that does
    not end: each trial prints a line, and 120 s without one fails (a trial takes about 0.2 s
    on an idle machine). A loaded machine only slows the trials down; the whole run is capped
    at 900 s."""
    import subprocess
    import sys

    from subprocess_env import lines_within, subprocess_env

    script = tmp_path / "run.py"
    script.write_text(
        "import numpy as np, tumbler\n"
        "g = np.mgrid[-0.008:0.008:7j, -0.01:-0.004:3j, -0.003:0.003:3j].reshape(3, -1).T\n"
        "for trial in range(40):\n"
        "    sim = tumbler.Simulation(tumbler.Drum(0.03, 0.012, rpm=20), gravity=(0, -9.81, 0),"
        " threads=2, adaptive_threads=False, skin=2e-5)\n"
        "    sim.add_particles(g, np.full(len(g), 1.0e-3))\n"
        "    sim.step(20000)\n"
        "    assert sim._engine.neighbor_builds > 10  # the rebuild decision was taken often\n"
        "    print('trial', trial, flush=True)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, str(script)], stdout=subprocess.PIPE, env=subprocess_env()
    )
    try:
        trials = [line for line in lines_within(proc, 120.0) if line.startswith("trial")]
        assert proc.wait(timeout=900) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=60)
        proc.stdout.close()
    assert len(trials) == 40


def test_adaptive_threads_never_change_the_result(make_sim):
    """The engine may run its workers on one OS thread or on the full team, chunk by chunk
    (timed; a probe of the other choice every few chunks): bitwise the same trajectory as a
    run that always uses the full team. The steps are accounted to one choice or the other."""
    runs = []
    for adaptive in (True, False):
        sim = make_sim(gravity=(0, -9.81, 0), rpm=20.0, threads=2, adaptive_threads=adaptive)
        g = np.mgrid[-0.008:0.008:7j, -0.01:-0.004:3j, -0.003:0.003:3j].reshape(3, -1).T
        sim.add_particles(g, np.full(len(g), 1.0e-3))
        sim.step(2500)  # chunks of 1000: a team chunk, a one-thread probe, more chunks
        e = sim._engine
        assert e.steps_single_thread + e.steps_full_team == 2500
        runs.append((sim, e.steps_single_thread))
    (adaptive, probed), (fixed, never) = runs
    assert probed >= 100 and never == 0  # the adaptive run did try one thread
    assert np.array_equal(adaptive.positions, fixed.positions)
    assert np.array_equal(adaptive.angular_velocities, fixed.angular_velocities)


def test_recorded_run_with_reordered_rows_writes_particle_ids(make_sim, tmp_path):
    sim = make_sim(sort_every=1)  # a recorded run used to refuse sort_every > 0
    x = np.array([[0.01, 0.01, 0.005], [0.0, 0.0, 0.0], [-0.01, -0.01, -0.005]])
    radii, species = np.array([1.0e-3, 1.1e-3, 1.2e-3]), np.array([0, 1, 2])
    sim.add_particles(x, radii, species=species, velocities=[[0.0, 0.0, 0.1]] * 3)
    run(sim, 2e-4, sample_interval=1e-4, observers=[KineticEnergy()],
        output=HDF5Output(tmp_path / "run.h5"), progress=False)  # fmt: skip
    assert np.array_equal(sim.ids, [2, 1, 0])  # sorted by cell: rows are no longer ids
    with h5py.File(tmp_path / "run.h5") as f:
        beads = f["particles/beads"]
        assert np.array_equal(beads["radius"][()], radii)
        assert np.array_equal(beads["species"][()], species)
        frames = beads["position/value"][()]
    assert np.array_equal(frames[0], x)
    assert np.array_equal(frames[-1], np.asarray(sim.positions)[np.argsort(sim.ids)])


def test_setting_velocities_keeps_contact_bookkeeping(make_sim):
    sim = make_sim()
    sim.add_particles([[0.0, 0.0, 0.0], [1.9e-3, 0.0, 0.0]], [1e-3, 1e-3])  # overlapping by 0.1 mm
    elastic = sim.elastic_energy()
    assert elastic == pytest.approx(0.5 * 6e4 * (0.1e-3) ** 2)
    sim.set_velocities(np.zeros((2, 3)))
    assert sim.elastic_energy() == elastic
    assert len(sim.contact_pairs()) == 1


@pytest.mark.parametrize("threads", [2, 3, 4])
def test_workers_split_along_a_long_periodic_drum_agree_with_one(make_sim, threads):
    """A drum much longer than wide is split along its periodic axis, so the first worker's
    rows also read the last worker's particles across the periodic boundary, and every worker
    but the last has rows reading the next one's: the shared particles must wait for those
    sweeps and take their halos. The same physics as one worker (to round-off over a short
    run) and bitwise repeatable, with more workers than cores too."""
    r = np.random.default_rng(11)
    # 2 mm apart, radii 0.9 and 1 mm: within the skin of their neighbours from the start
    grid = np.mgrid[-0.006:0.006:7j, -0.012:-0.002:6j, -0.03:0.03:31j].reshape(3, -1).T
    grid = grid + r.uniform(-2e-5, 2e-5, grid.shape)
    radii = r.choice([0.9e-3, 1.0e-3], len(grid))
    velocities = r.normal(0, 0.05, grid.shape)

    def run(threads):
        sim = make_sim(
            diameter=0.03, length=0.062, rpm=30.0, gravity=(0, -9.81, 0), threads=threads,
            sort_every=50, adaptive_threads=False,
        )  # fmt: skip
        sim.add_particles(grid, radii, velocities=velocities)
        sim.step(400)
        return sim

    one = run(1)
    a, b = run(threads), run(threads)
    assert len(a.neighbor_pairs()) > 2 * len(grid)  # a dense bed: pairs cross every split
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.angular_velocities, b.angular_velocities)
    rows_one, rows_a = np.argsort(one.ids), np.argsort(a.ids)
    np.testing.assert_allclose(a.positions[rows_a], one.positions[rows_one], rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.velocities[rows_a], one.velocities[rows_one], rtol=0, atol=1e-7)
    assert a.kinetic_energy() > 0.0


def test_state_round_trip_continues_bitwise(make_sim, rng):
    """``Simulation.from_state(sim.state())`` is the same simulation: after 600 more steps of
    each (crossing sorts, rebuilds, the wall contacts of 12 beads, each across the periodic
    boundary once), every array agrees
    bitwise. A state that dropped the forces, the wall springs, the images or the row order, or
    rounded the masses, would differ."""
    options = {"gravity": (0.0, -9.81, 0.0), "sort_every": 50, "threads": 2}
    contact = tumbler.ContactParams(k_n=2000.0, e_pw=0.3)  # the beads come to rest on the wall
    sim = make_sim(diameter=0.03, length=0.012, rpm=30.0, contact=contact, **options)
    # 12 beads along the bottom of the wall (10 degrees apart), all drifting along +z across
    # the periodic boundary, added in a random order (the first sort reorders the rows)
    phi = np.radians(np.arange(-145.0, -34.0, 10.0))
    x = np.column_stack([0.01395 * np.cos(phi), 0.01395 * np.sin(phi), np.full(len(phi), 5.5e-3)])
    order = rng.permutation(len(x))
    v = np.tile([0.0, 0.0, 0.3], (len(x), 1))
    sim.add_particles(x[order], np.full(len(x), 1.0e-3), species=order % 2,
                      density=rng.uniform(2000.0, 3000.0, len(x)), velocities=v)  # fmt: skip
    sim.step(1500)
    state = sim.state()
    assert state.n_particles == len(x) and state.step == 1500 and state.time == sim.time
    assert not np.array_equal(state.ids, np.arange(len(x)))  # rows were sorted
    assert np.all(np.any(state.wall_springs != 0.0, axis=1)) and np.all(state.images == 1)
    copy = tumbler.Simulation.from_state(state, sim.drum, sim.contact, **options)
    assert copy.dt == sim.dt and copy.step_count == 1500
    assert np.array_equal(copy.masses, sim.masses)
    sim.step(600)
    copy.step(600)
    for name in ("positions", "velocities", "angular_velocities", "forces", "torques",
                 "wall_springs", "images", "ids"):  # fmt: skip
        assert np.array_equal(getattr(copy, name), getattr(sim, name)), name
    bad = sim.state()
    bad.ids = np.zeros_like(bad.ids)
    with pytest.raises(ValueError, match="permutation"):
        tumbler.Simulation.from_state(bad, sim.drum)
