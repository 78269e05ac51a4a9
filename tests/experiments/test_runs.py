import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

import tumbler
from subprocess_env import subprocess_env
from tumbler.io import Trajectory, load_checkpoint, resume

from .conftest import small_config

ROOT = Path(__file__).resolve().parents[2]
ENV = subprocess_env()


def _fresh(threads=1):
    sim = tumbler.Simulation.from_config(small_config(), threads=threads)
    sim.settle(max_time=0.3)
    return sim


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
            sim._engine.images,
        )
    ]


def test_restart_is_bitwise_exact(tmp_path):
    a = _fresh()
    ra = a.run(0.08, sample_interval=0.02, output=tmp_path / "a.h5", progress=False)
    b = _fresh()
    b.run(0.04, sample_interval=0.02, output=tmp_path / "b.h5", progress=False)
    rb = resume(tmp_path / "b.h5", threads=1, until=0.08, progress=False)
    assert rb.simulation.step_count == a.step_count
    for x, y in zip(_state(a), _state(rb.simulation), strict=True):
        assert np.array_equal(x, y)
    with h5py.File(tmp_path / "a.h5") as fa, h5py.File(tmp_path / "b.h5") as fb:
        for name in (
            "particles/beads/position/value",
            "particles/beads/velocity/value",
            "observables/q/value",
            "observables/kinetic_energy/time",
        ):
            assert np.array_equal(fa[name][()], fb[name][()]), name
        assert fb["tumbler/status"][()].decode() == "complete"
    assert len(ra.time) == 5


def test_checkpoint_restores_everything(tmp_path):
    a = _fresh()
    a.run(0.02, sample_interval=0.02, output=tmp_path / "c.h5", progress=False)
    b = load_checkpoint(tmp_path / "c.h5")
    assert (b.time, b.step_count, b.dt) == (a.time, a.step_count, a.dt)
    for x, y in zip(_state(a), _state(b), strict=True):
        assert np.array_equal(x, y)
    assert np.array_equal(a.masses, b.masses)


def test_same_seed_same_trajectory():
    a, b = _fresh(), _fresh()
    a.run(0.04)
    b.run(0.04)
    for x, y in zip(_state(a), _state(b), strict=True):
        assert np.array_equal(x, y)


def test_run_records_observables(settled_state, tmp_path):
    sim = settled_state
    seen = []
    res = sim.run(
        0.04,
        sample_interval=0.02,
        observers=[
            *tumbler.runner.default_observers(sim),
            tumbler.runner.FunctionObserver("n_contacts", lambda s: len(s.contact_pairs())),
        ],
        output=tmp_path / "r.h5",
        progress=False,
    )
    seen.append(res)
    assert set(res.observables) == {"kinetic_energy", "q", "angle_of_repose", "n_contacts"}
    assert len(res.time) == 3 and np.all(np.isfinite(res["q"]))
    with Trajectory(tmp_path / "r.h5") as tr:
        info = tr.summary()
        assert tr.config.fill.arrangement == "mixed"
    assert info["n_frames"] == 3 and info["git_commit"] and info["tumbler_version"]
    assert (tmp_path / "r.xdmf").read_text().count("<Time ") == 3


KILL_SCRIPT = """
import sys, tumbler
sys.path.insert(0, {tests!r})
from conftest import small_config
sim = tumbler.Simulation.from_config(small_config(), threads=1)
def tell(s):
    print("sample", flush=True)
    return s.time
sim.run(100.0, sample_interval=0.01, observers={{"t": tell}}, output={out!r}, progress=False)
"""


def test_sigkill_leaves_readable_file(tmp_path):
    out = tmp_path / "k.h5"
    code = KILL_SCRIPT.format(tests=str(Path(__file__).parent), out=str(out))
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, env=ENV, text=True)
    seen = 0
    deadline = time.time() + 60
    while seen < 5 and time.time() < deadline:
        if p.stdout.readline().startswith("sample"):
            seen += 1
    p.send_signal(signal.SIGKILL)
    p.wait()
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
        ],
        env=ENV,
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    again = subprocess.run(
        [*cli, "run", str(tmp_path / "c.toml"), "-o", str(tmp_path / "o.h5")],
        env=ENV,
        capture_output=True,
        text=True,
    )
    assert again.returncode == 1 and "--resume" in again.stderr
    info = subprocess.run(
        [*cli, "info", str(tmp_path / "o.h5")], env=ENV, capture_output=True, text=True
    )
    assert info.returncode == 0 and "3 frames" in info.stdout, info.stdout + info.stderr
    snap = subprocess.run(
        [*cli, "snapshot", str(tmp_path / "o.h5"), "--time", "0.02", "-o", str(tmp_path / "s.png")],
        env=ENV,
        capture_output=True,
        text=True,
    )
    assert snap.returncode == 0, snap.stderr
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"
    helped = subprocess.run([*cli, "--help"], env=ENV, capture_output=True, text=True)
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
    )
    assert res.returncode == 0, res.stderr
    with Trajectory(tmp_path / "o.h5") as tr:
        assert tr.n_frames == 4


@pytest.mark.parametrize(
    "text, words",
    [
        ("[fill]\narangement = 'mixed'\n", ["fill.arangement", "arrangement"]),
        ("[fill]\narrangement = 'layered'\n", ["fill.arrangement", "'mixed'", "'split'"]),
        ("[drum]\ndiameter = -1.0\n", ["drum.diameter", "> 0"]),
        ("speed = 3\n", ["speed", "allowed keys"]),
        ("[contact]\nmu = 'high'\n", ["mu"]),
        ("[fill]\nn_small = 10\n", ["n_large"]),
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
    )
    assert r.returncode == 2 and "config error" in r.stderr and not out.exists()


@pytest.mark.parametrize("name", sorted(tumbler.presets.EXAMPLES))
def test_example_toml_matches_preset(name):
    cfg = tumbler.presets.Config.from_toml(ROOT / "examples" / f"{name}.toml")
    assert cfg == tumbler.presets.EXAMPLES[name]()
