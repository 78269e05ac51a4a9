import json
import signal
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

import tumbler
import tumbler.recording
from subprocess_env import lines_within, subprocess_env
from tumbler.analysis import free_surface
from tumbler.continuation import resume
from tumbler.io import HDF5Output, Trajectory, load_checkpoint
from tumbler.presets import Config
from tumbler.recording import run as record

from .conftest import small_config

ROOT = Path(__file__).resolve().parents[2]
ENV = subprocess_env()
TIMEOUT = 300  # s, for each subprocess: a hang fails, a loaded machine does not


def _fresh(threads=1, sort_every=0, dt=None, start=None):
    """The Experiment of a small drum, filled and settled from scratch, or (``start``: a settled
    Simulation, the session's ``settled_state``) started from that bed's state without settling
    again."""
    cfg = small_config(sort_every=sort_every, dt=dt)
    if start is None:
        experiment = tumbler.from_config(cfg, threads=threads)
        experiment.settle(max_time=0.3)
        return experiment
    experiment = tumbler.from_config(cfg, threads=threads, fill=False)
    experiment.simulation.add_particles(
        start.positions,
        start.radii,
        start.species,
        velocities=start.velocities,
        angular_velocities=start.angular_velocities,
    )
    return experiment


def _by_id(sim, values):
    return np.asarray(values)[np.argsort(sim.ids)]


def _state(sim):
    return [
        np.array(a)
        for a in (
            sim.positions,
            sim.velocities,
            sim.angular_velocities,
            sim.forces,
            sim.torques,
            sim.wall_springs,
            *sim.end_wall_springs,
            sim.images,
        )
    ]


# Sorted: 982 steps per sample and a sort every 1000 steps, so that the checkpoints fall between
# samples (at steps 1000, 2000, ...) and the resume starts with a partial interval. With two
# threads too: the checkpoint is at a sort step, where the restarted engine rebuilds its
# neighbour list and worker split exactly as the uninterrupted run does.
@pytest.mark.parametrize("sort_every, threads", [(0, 1), (1000, 1), (1000, 2)])
def test_restart_is_bitwise_exact(settled_state, tmp_path, sort_every, threads):
    ea = _fresh(threads, sort_every, start=settled_state)
    ra = ea.run(0.08, sample_interval=0.02, output=tmp_path / "a.h5", progress=False)
    a = ea.simulation
    _fresh(threads, sort_every, start=settled_state).run(
        0.04, sample_interval=0.02, output=tmp_path / "b.h5", progress=False
    )
    if sort_every:
        assert load_checkpoint(tmp_path / "b.h5").step_count == 1000  # between samples
        assert not np.array_equal(a.ids, np.arange(a.n_particles))  # the rows were sorted
    rb = resume(tmp_path / "b.h5", threads=threads, until=0.08, progress=False)
    assert rb.simulation.step_count == a.step_count
    assert rb.simulation.sort_every == sort_every
    assert np.array_equal(a.ids, rb.simulation.ids)
    for x, y in zip(_state(a), _state(rb.simulation), strict=True):
        assert np.array_equal(x, y)
    with h5py.File(tmp_path / "a.h5") as fa, h5py.File(tmp_path / "b.h5") as fb:
        for name in (
            "particles/beads/position/value",
            "particles/beads/velocity/value",
            "observables/q/value",
            "observables/kinetic_energy/time",
            "observables/kinetic_energy/value",
        ):
            assert np.array_equal(fa[name][()], fb[name][()]), name
        assert fb["tumbler/status"][()].decode() == "complete"
        assert fb["particles/beads/position/value"].shape[0] == 5
    assert len(ra.time) == 5


@pytest.mark.parametrize("sort_every", [0, 1000])
def test_checkpoint_restores_everything(settled_state, tmp_path, sort_every):
    ea = _fresh(
        sort_every=sort_every, dt=2e-5, start=settled_state
    )  # 1000 steps per sample: a checkpoint at each
    ea.run(0.04, sample_interval=0.02, output=tmp_path / "c.h5", progress=False)
    a = ea.simulation
    b = load_checkpoint(tmp_path / "c.h5")
    assert (b.time, b.step_count, b.dt, b.sort_every) == (a.time, a.step_count, a.dt, sort_every)
    assert np.array_equal(a.ids, b.ids)  # the engine's row order, not only the particles
    for x, y in zip(_state(a), _state(b), strict=True):
        assert np.array_equal(x, y)
    for x, y in ((a.masses, b.masses), (a.radii, b.radii), (a.species, b.species)):
        assert np.array_equal(x, y)


def _end_wall_drum(seed=3):
    """28 beads of R = 1 mm in a turning drum with end walls 1.998 mm apart (fill places beads
    on a periodic axis only): each bead is pinched between both end walls (1 um overlap with
    each), so the walls' friction drags them round and both walls hold stretched springs."""
    sim = tumbler.Simulation(
        tumbler.Drum(0.03, 1.998e-3, rpm=20.0, end_walls=True), gravity=(0.0, -9.81, 0.0)
    )
    g = np.mgrid[-0.007:0.007:7j, -0.010:-0.002:4j, 0:0:1j].reshape(3, -1).T
    v = np.random.default_rng(seed).normal(0.0, 0.05, g.shape) * [1, 1, 0]
    sim.add_particles(g, np.full(len(g), 1.0e-3), velocities=v)
    return sim


def test_restart_with_end_walls_is_bitwise_exact(tmp_path):
    """The end walls' static-friction springs are part of the checkpoint: a run resumed from
    it continues bitwise. A checkpoint that dropped them (or restored them to the wrong wall)
    would restart those contacts from zero and the runs would differ at once."""
    a = _end_wall_drum()
    record(a, 0.06, sample_interval=0.02, output=HDF5Output(tmp_path / "a.h5"), progress=False)
    b = _end_wall_drum()
    record(b, 0.04, sample_interval=0.02, output=HDF5Output(tmp_path / "b.h5"), progress=False)
    c = load_checkpoint(tmp_path / "b.h5")
    for springs, restored in zip(b.end_wall_springs, c.end_wall_springs, strict=True):
        assert np.count_nonzero(np.any(springs != 0.0, axis=1)) >= 3  # each wall holds some
        assert np.array_equal(springs, restored)
    rb = resume(tmp_path / "b.h5", until=0.06, progress=False)
    assert rb.simulation.drum.end_walls and rb.simulation.step_count == a.step_count
    for x, y in zip(_state(a), _state(rb.simulation), strict=True):
        assert np.array_equal(x, y)


def test_file_rows_are_particle_ids(tmp_path):
    """A sorted run writes every per-particle array in id order (row k = the k-th added)."""
    experiment = _fresh(sort_every=100, dt=2e-5)  # 1000 steps per sample: ends at a checkpoint
    sim = experiment.simulation
    placed = experiment.fill_report.placement  # the inputs of add_particles, in id order
    seen = {}

    def by_id(s):  # each sample's positions in id order, to compare with the frames
        seen[s.step_count] = (_by_id(s, s.positions), _by_id(s, s.velocities))
        return seen[s.step_count][0]

    experiment.run(
        0.04, sample_interval=0.02, observers={"x": by_id}, output=tmp_path / "s.h5", progress=False
    )
    assert not np.array_equal(sim.ids, np.arange(sim.n_particles))
    with h5py.File(tmp_path / "s.h5") as f:
        beads = f["particles/beads"]
        assert np.array_equal(beads["radius"][()], placed.radii)
        assert np.array_equal(beads["species"][()], placed.species)
        assert np.array_equal(beads["mass"][()], _by_id(sim, sim.masses))
        x, v = beads["position/value"][()], beads["velocity/value"][()]
        assert np.array_equal(beads["position/step"][()], f["observables/x/step"][()])
        assert np.array_equal(x, f["observables/x/value"][()])
        for k, step in enumerate(beads["position/step"][()]):
            assert np.array_equal(x[k], seen[step][0]) and np.array_equal(v[k], seen[step][1])
        assert np.array_equal(x[-1], _by_id(sim, sim.positions))
        assert np.array_equal(beads["image/value"][-1, :, 2], _by_id(sim, sim.images))
        slot = f["tumbler/checkpoint/active"][0]
        ck = f[f"tumbler/checkpoint/slot{slot}"]
        assert np.array_equal(ck["row_ids"][()], sim.ids)
        assert np.array_equal(ck["position"][()], x[-1])
        assert f["parameters/simulation"].attrs["sort_every"] == 100
    with Trajectory(tmp_path / "s.h5") as tr:  # the reader needs no permutation
        assert np.array_equal(tr.position(tr.n_frames - 1), _by_id(sim, sim.positions))
        assert np.array_equal(tr.radii, placed.radii)


def test_checkpoint_of_a_file_without_row_ids(settled_state, tmp_path):
    """Files written before row_ids and sort_every were recorded (format version 0) still load
    (rows were ids)."""
    ea = _fresh(start=settled_state)
    ea.run(0.02, sample_interval=0.02, output=tmp_path / "o.h5", progress=False)
    a = ea.simulation
    with h5py.File(tmp_path / "o.h5", "a") as f:
        del f.attrs["format_version"]  # such a file has no version (tumbler.io.format)
        del f["parameters/simulation"].attrs["sort_every"]
        for slot in (0, 1):
            del f[f"tumbler/checkpoint/slot{slot}/row_ids"]
            # files from before row ids had no checksum either (it would refuse the edit)
            del f[f"tumbler/checkpoint/slot{slot}/sha256"]
    b = load_checkpoint(tmp_path / "o.h5")
    assert b.sort_every == 0 and b.step_count == a.step_count
    for x, y in zip(_state(a), _state(b), strict=True):
        assert np.array_equal(x, y)
    rb = resume(tmp_path / "o.h5", until=0.04, progress=False)  # writes row_ids anew
    assert rb.simulation.step_count == 2 * a.step_count


def test_config_sort_every_reaches_the_engine():
    cfg = small_config()
    assert cfg.engine.sort_every == 1000  # the default of configs and presets
    assert tumbler.from_config(cfg, fill=False).simulation.sort_every == 1000
    cfg.engine.sort_every = 0
    assert tumbler.from_config(cfg, fill=False).simulation.sort_every == 0
    assert tumbler.presets.quick().engine.sort_every == 1000
    assert "sort_every = 1000" in tumbler.presets.paper().to_toml()


def test_same_seed_same_trajectory():
    a, b = _fresh().simulation, _fresh().simulation
    assert a.run(0.04) == b.run(0.04) == round(0.04 / a.dt)
    for x, y in zip(_state(a), _state(b), strict=True):
        assert np.array_equal(x, y)


def test_run_records_observables(settled_state, tmp_path):
    """Each observable's last sample is its value on the final state, exactly, and the file
    holds the same samples as the result (a sample taken before the step or written with
    another's name fails)."""
    experiment = _fresh(start=settled_state)  # the shared bed itself stays untouched
    sim = experiment.simulation
    seen = []
    res = experiment.run(
        0.04,
        sample_interval=0.02,
        observers=[
            *experiment.observers(),
            tumbler.recording.FunctionObserver("n_contacts", lambda s: len(s.contact_pairs())),
        ],
        output=tmp_path / "r.h5",
        progress=False,
    )
    seen.append(res)
    assert set(res.observables) == {"kinetic_energy", "q", "angle_of_repose", "n_contacts"}
    assert len(res.time) == 3 and np.all(np.isfinite(res["q"]))
    assert res["kinetic_energy"][-1] == sim.kinetic_energy()
    assert res["n_contacts"][-1] == len(sim.contact_pairs()) > 0
    surface = free_surface(sim.positions, sim.radii, drum_radius=sim.drum.radius)
    assert res["angle_of_repose"][-1] == surface.angle_deg
    assert res.time[-1] == sim.time
    with h5py.File(tmp_path / "r.h5") as f:
        for name in res.observables:
            assert np.array_equal(f[f"observables/{name}/value"][()], res[name]), name
    with Trajectory(tmp_path / "r.h5") as tr:
        info = tr.summary()
        assert Config.from_trajectory(tr).fill.arrangement == "mixed"
    assert info["n_frames"] == 3 and info["git_commit"] and info["tumbler_version"]
    assert (tmp_path / "r.xdmf").read_text().count("<Time ") == 2 * 3  # the drum and the beads


KILL_SCRIPT = """
import sys, tumbler
sys.path.insert(0, {tests!r})
from conftest import small_config
experiment = tumbler.from_config(small_config(), threads=1)
def tell(s):
    print("sample", flush=True)
    return s.time
experiment.run(100.0, sample_interval=0.01, observers={{"t": tell}}, output={out!r},
               progress=False)
"""


def test_sigkill_leaves_readable_file(tmp_path):
    out = tmp_path / "k.h5"
    code = KILL_SCRIPT.format(tests=str(Path(__file__).parent), out=str(out))
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, env=ENV)
    seen = 0
    try:
        for line in lines_within(p, 120.0):  # a sample every ~0.5 s; no line in 120 s fails
            seen += line.startswith("sample")
            if seen >= 5:
                break
    finally:
        p.send_signal(signal.SIGKILL)
        p.wait(timeout=60)
        p.stdout.close()
    assert seen >= 5
    with Trajectory(out) as tr:
        n = tr.n_frames
        # "sample" is printed when an observer runs: once to probe shapes at creation, and
        # before each write; every frame flushed before the kill must be there
        assert n >= seen - 2
        assert tr.position(n - 1).shape == (tr.n_particles, 3)
        assert tr.status == "running"
    sim = load_checkpoint(out)
    assert sim.step_count > 0


def test_cli_round_trip(tmp_path):
    cfg = small_config()
    cfg.run.duration = 0.04
    cfg.settle.max_time = 0.2
    cfg.write_toml(tmp_path / "c.toml")
    cli = [sys.executable, "-m", "tumbler.cli"]
    run = subprocess.run(
        [
            *cli,
            "run",
            str(tmp_path / "c.toml"),
            "-o",
            str(tmp_path / "o.h5"),
            "--threads",
            "1",
            "--no-progress",
            "--author",
            "Emmy Noether <emmy@example.org>",
        ],
        env=ENV,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert run.returncode == 0, run.stderr
    # the resolved config is printed first (every default filled in) and stored
    assert "[engine]\n    sort_every = 1000" in run.stdout and "[settle]" in run.stdout
    with h5py.File(tmp_path / "o.h5", "r") as f:
        assert f["h5md/author"].attrs["name"] == b"Emmy Noether"
        assert f["h5md/author"].attrs["email"] == b"emmy@example.org"
    stored = subprocess.run(
        [*cli, "info", str(tmp_path / "o.h5"), "--config"], env=ENV, capture_output=True, text=True
    )
    assert tumbler.presets.Config.from_toml_string(stored.stdout) == cfg
    again = subprocess.run(
        [*cli, "run", str(tmp_path / "c.toml"), "-o", str(tmp_path / "o.h5")],
        env=ENV,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert again.returncode == 1 and "--resume" in again.stderr
    info = subprocess.run(
        [*cli, "info", str(tmp_path / "o.h5")],
        env=ENV,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert info.returncode == 0 and "3 frames" in info.stdout, info.stdout + info.stderr
    assert "q fit: not fitted (3 samples" in info.stdout
    snap = subprocess.run(
        [*cli, "snapshot", str(tmp_path / "o.h5"), "--time", "0.02", "-o", str(tmp_path / "s.png")],
        env=ENV,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert snap.returncode == 0, snap.stderr
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"
    helped = subprocess.run(
        [*cli, "--help"], env=ENV, capture_output=True, text=True, timeout=TIMEOUT
    )
    assert helped.returncode == 0 and "snapshot" in helped.stdout
    # resume of a complete run to a longer end
    cfg.run.duration = 0.06
    cfg.write_toml(tmp_path / "c2.toml")
    res = subprocess.run(
        [
            *cli,
            "run",
            str(tmp_path / "c2.toml"),
            "-o",
            str(tmp_path / "o.h5"),
            "--resume",
            "--no-progress",
        ],
        env=ENV,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert res.returncode == 0, res.stderr
    with Trajectory(tmp_path / "o.h5") as tr:
        assert tr.n_frames == 4
    info = subprocess.run(
        [*cli, "info", str(tmp_path / "o.h5"), "--json"], env=ENV, capture_output=True, text=True
    )
    fit = json.loads(info.stdout)["q_fit"]  # 0.06 s of rotation: no fit to trust
    assert fit["reliable"] is False and fit["problems"] and "t_c" in fit


@pytest.mark.parametrize(
    "text, words",
    [
        ("[fill]\narangement = 'mixed'\n", ["fill.arangement", "arrangement"]),
        ("[fill]\narrangement = 'layered'\n", ["fill.arrangement", "'mixed'", "'split'"]),
        ("[drum]\ndiameter = -1.0\n", ["drum.diameter", "> 0"]),
        ("speed = 3\n", ["speed", "allowed keys"]),
        ("[contact]\nmu = 'high'\n", ["mu"]),
        ("[fill]\nn_small = 10\n", ["n_large"]),
        ("[engine]\nsort_every = -1\n", ["engine.sort_every", ">= 0"]),
        ("[engine]\nsort_every = 2.5\n", ["engine.sort_every", "integer"]),
        ("[engine]\nsort = 10\n", ["engine.sort", "sort_every"]),
        # beads that could only be placed overlapping (the fill's own check, before any run)
        ("[fill]\nfilling_fraction = 0.95\npacking = 0.66\n", ["[fill]", "cannot be placed"]),
        ("[drum]\nlength = 0.002\n", ["[fill]", "shorter than a bead diameter"]),
    ],
)
def test_bad_config_names_key_and_nothing_runs(tmp_path, text, words):
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(tumbler.presets.ConfigError) as err:
        tumbler.presets.Config.from_toml(tmp_path / "bad.toml")
    for w in words:
        assert w in str(err.value)
    out = tmp_path / "never.h5"
    r = subprocess.run(
        [sys.executable, "-m", "tumbler.cli", "run", str(tmp_path / "bad.toml"), "-o", str(out)],
        env=ENV,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert r.returncode == 2 and "config error" in r.stderr and not out.exists()


@pytest.mark.parametrize("name", sorted(tumbler.presets.EXAMPLES))
def test_example_toml_matches_preset(name):
    cfg = tumbler.presets.Config.from_toml(ROOT / "examples" / f"{name}.toml")
    assert cfg == tumbler.presets.EXAMPLES[name]()
