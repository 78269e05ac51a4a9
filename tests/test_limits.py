"""Values at the edges of what the engine and its files can hold: refused with a message naming
the value, never wrapped around, truncated or passed on to crash later."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import tumbler
import tumbler.recording
from subprocess_env import subprocess_env
from tumbler.presets import Config, ConfigError

ENV = subprocess_env()
TIMEOUT = 120


@pytest.fixture
def two(make_sim):
    sim = make_sim(gravity=(0, -9.81, 0))
    sim.add_particles([[0.0, -0.02, 0.0], [0.005, -0.02, 0.0]], [1e-3, 1e-3])
    return sim


@pytest.mark.parametrize("label", [2**32 + 1, 2**40, -(2**31) - 1, 2**63])
def test_species_that_do_not_fit_are_refused(make_sim, label):
    sim = make_sim()
    species = np.array([0, label], dtype=np.uint64 if label >= 2**63 else np.int64)
    with pytest.raises(ValueError, match=r"species\[1\] = .* does not fit"):
        sim.add_particles([[0.0, 0.0, 0.0], [0.005, 0.0, 0.0]], [1e-3, 1e-3], species=species)
    assert sim.n_particles == 0
    sim.add_particles([[0.0, 0.0, 0.0]], [1e-3], species=2**31 - 1)  # the largest that fits
    assert sim.species[0] == 2**31 - 1


def test_a_zero_automatic_time_step_is_refused(make_sim):
    """Masses of 1e-209 kg: the pair's reduced mass underflows, the contact time is 0."""
    sim = make_sim()
    x = [[0.0, -0.02, 0.0], [0.005, -0.02, 0.0]]
    with pytest.raises(ValueError, match="not a usable time step"):
        sim.add_particles(x, [1e-3, 1e-3], density=1e-200)
    assert sim.n_particles == 0
    sim.add_particles(x, [1e-3, 1e-3])
    sim.step(10)
    assert sim.time == pytest.approx(10 * sim.dt) and sim.dt > 0


def test_an_empty_simulation_says_add_particles(make_sim):
    with pytest.raises(ValueError, match="add particles"):
        make_sim().run(1.0)


def test_numpy_scalars_are_numbers():
    drum = tumbler.Drum(np.float32(0.03), np.float64(0.012), np.int64(10))
    assert (drum.diameter, drum.length, drum.rpm) == (float(np.float32(0.03)), 0.012, 10.0)
    contact = tumbler.ContactParams(k_n=np.int64(200), mu=np.float32(0.25))
    assert contact.k_n == 200.0 and isinstance(contact.k_n, float)
    sim = tumbler.Simulation(drum, contact, seed=np.int64(3), threads=np.int64(1))
    sim.add_particles([[0.0, -0.01, 0.0]], [1e-3])
    n = sim.run(np.float32(1e-3))
    assert n == round(float(np.float32(1e-3)) / sim.dt) and sim.step_count == n
    res = tumbler.recording.run(sim, np.float32(2e-3), sample_interval=np.float64(1e-3),
                                observers={"t": lambda s: s.time}, progress=False)  # fmt: skip
    assert len(res.time) == 3


def test_huge_numbers_get_messages(two):
    with pytest.raises(ValueError, match=r"duration = 1e\+30 s .* more than the engine can count"):
        two.run(1e30)
    with pytest.raises(ValueError, match="n_steps = 9223372036854775808 .* step count"):
        two.step(2**63)
    with pytest.raises(ValueError, match="more than the engine and the file can count"):
        tumbler.recording.run(two, 1e30, sample_interval=1.0, progress=False)
    with pytest.raises(ValueError, match="sample_interval = 1e-300 s is shorter than the time"):
        tumbler.recording.run(two, 1.0, sample_interval=1e-300, progress=False)
    assert two.step_count == 0
    with pytest.raises(ValueError, match="seed must be an integer >= 0"):
        tumbler.Simulation(tumbler.Drum(0.03, 0.012), seed=-1)
    with pytest.raises(ValueError, match="sort_every"):
        tumbler.Simulation(tumbler.Drum(0.03, 0.012), sort_every=10**20)
    with pytest.raises(TypeError, match="drum must be a tumbler.Drum"):
        two.drum = "x"


@pytest.mark.parametrize(
    "text, words",
    [
        ("[run]\nduration = 1e300\n", ["run.duration / run.sample_interval", "samples"]),
        ("[run]\nsample_interval = 1e-300\n", ["run.sample_interval", "samples"]),
        ("[engine]\nsort_every = 100000000000000000000\n", ["engine.sort_every", "<= 4611"]),
        (
            "dt = 1e-5\n[run]\nduration = 0.1\nsample_interval = 1e-7\n",
            ["run.sample_interval", "time step"],
        ),
    ],
)
def test_config_ranges_fit_the_engine_and_the_file(tmp_path, text, words):
    (tmp_path / "c.toml").write_text(text)
    with pytest.raises(ConfigError) as err:
        Config.from_toml(tmp_path / "c.toml")
    for w in [*words, "c.toml"]:
        assert w in str(err.value)


def test_a_binary_config_file_is_a_config_error_naming_the_file(tmp_path):
    bad = tmp_path / "garbage.toml"
    bad.write_bytes(bytes(range(256)) * 8)
    with pytest.raises(ConfigError, match="garbage.toml: not a TOML text file"):
        Config.from_toml(bad)
    r = subprocess.run(
        [sys.executable, "-m", "tumbler.cli", "run", str(bad), "-o", str(tmp_path / "o.h5"),
         "--threads", "4096"],
        env=ENV, capture_output=True, text=True, timeout=TIMEOUT,
    )  # fmt: skip
    assert r.returncode == 2 and "config error" in r.stderr and "garbage.toml" in r.stderr
    assert not (tmp_path / "o.h5").exists()


def test_more_threads_than_cores_warns_on_the_command_line(tmp_path):
    cfg = Config()
    cfg.write_toml(tmp_path / "c.toml")
    (tmp_path / "file").write_text("")
    r = subprocess.run(
        [sys.executable, "-m", "tumbler.cli", "run", str(tmp_path / "c.toml"), "-o",
         str(tmp_path / "file" / "o.h5"), "--threads", "4096"],
        env=ENV, capture_output=True, text=True, timeout=TIMEOUT,
    )  # fmt: skip
    assert "warning: --threads 4096 is more than the" in r.stderr, r.stderr
    assert r.returncode == 1  # and the output (under a plain file) is refused at once


INTERRUPTED = """
import numpy as np, tumbler
sim = tumbler.Simulation(tumbler.Drum(0.03, 0.012), tumbler.ContactParams(k_n=200.0),
                         threads=256, adaptive_threads=False)
g = (np.arange(11) - 5) * 2.2e-3
x, y, z = np.meshgrid(g, g, g[3:8], indexing="ij")
x = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
x = x[np.hypot(x[:, 0], x[:, 1]) < 0.0125]
sim.add_particles(x, np.full(len(x), 1e-3))  # ~400 beads: 256 workers
print("stepping", flush=True)
sim.step(10**12)
"""


def test_ctrl_c_answers_promptly_with_more_threads_than_cores():
    """256 workers on this machine's cores: once the run spent ~33k steps between two looks
    at Ctrl-C (minutes with 256 OS threads on 2 cores); now the team is capped at the cores
    and the steps come in chunks of about half a second."""
    p = subprocess.Popen([sys.executable, "-c", INTERRUPTED], env=ENV, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)  # fmt: skip
    watchdog = threading.Timer(TIMEOUT, p.kill)  # a blocking read cannot hang the test
    watchdog.daemon = True
    watchdog.start()
    try:
        assert p.stdout.readline().startswith("stepping")
        start = time.monotonic()
        p.send_signal(signal.SIGINT)
        _, stderr = p.communicate(timeout=60)
        waited = time.monotonic() - start
    finally:
        watchdog.cancel()
        p.kill()
    assert "KeyboardInterrupt" in stderr, stderr
    assert waited < 30  # ~0.5 s on an idle machine; generous for a loaded one


def test_add_particles_builds_messages_only_for_a_failure():
    """Validating 100k beads used to cost 30 times a neighbour build (a message string built
    per bead); now about the build itself (add_particles builds the list too)."""
    g = (np.arange(50) - 25) * 2.2e-3
    x, y, z = np.meshgrid(g, g, g[:40], indexing="ij")
    pos = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    r = np.full(len(pos), 1e-3)
    ratios = []
    for _ in range(3):
        sim = tumbler.Simulation(
            tumbler.Drum(0.3, 0.2), tumbler.ContactParams(k_n=200.0), gravity=(0, 0, 0)
        )
        start = time.perf_counter()
        sim.add_particles(pos, r)
        added = time.perf_counter() - start
        start = time.perf_counter()
        sim.neighbor_pairs()
        ratios.append(added / (time.perf_counter() - start))
    assert min(ratios) < 8, ratios
    bad = r.copy()
    bad[76543] = -1.0
    with pytest.raises(ValueError, match=r"radii\[76543\] = -1 must be finite and > 0"):
        tumbler.Simulation(tumbler.Drum(0.3, 0.2)).add_particles(pos, bad)
