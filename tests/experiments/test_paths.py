"""Paths of the command line, recorded runs, settling and filling that other tests do not take,
each against an exact expectation."""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import h5py
import numpy as np
import pytest

import tumbler
from subprocess_env import lines_within, subprocess_env
from tumbler.continuation import resume
from tumbler.io import HDF5Output, ResumeWarning, Trajectory
from tumbler.recording import run

from .conftest import small_config

ENV = subprocess_env()
CLI = [sys.executable, "-m", "tumbler.cli"]
TIMEOUT = 120  # s, for each subprocess (the runs below take a few seconds)


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *args], env=ENV, capture_output=True, text=True, timeout=TIMEOUT)


def tiny_config(duration: float = 0.02, **kwargs):
    cfg = small_config(**kwargs)
    cfg.run.duration = duration
    cfg.settle.max_time = 0.04
    return cfg


def test_cli_reports_a_blow_up_in_one_line(tmp_path):
    """k_n = 0.01 N/m: the beads sink into the wall during settling and the engine raises
    SimulationError. The CLI prints it as one line "tumbler: simulation blew up at step ..."
    and exits with 1, not with a traceback."""
    cfg = tiny_config()
    cfg.contact.k_n = 0.01
    cfg.write_toml(tmp_path / "soft.toml")
    r = cli("run", str(tmp_path / "soft.toml"), "-o", str(tmp_path / "o.h5"), "--no-progress")
    assert r.returncode == 1, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith("tumbler: simulation blew up at step ")
    assert "overlaps" in lines[0] or "left the drum" in lines[0]


def test_cli_force_replaces_and_info_json_describes_the_file(tmp_path):
    """--force replaces an existing output (here one of 2 samples by one of 3), and
    info --json prints the summary as JSON: frames, drum, status, particles."""
    out = tmp_path / "o.h5"
    for duration, name in ((0.02, "a.toml"), (0.04, "b.toml")):
        tiny_config(duration).write_toml(tmp_path / name)
    assert cli("run", str(tmp_path / "a.toml"), "-o", str(out), "--no-progress").returncode == 0
    r = cli("run", str(tmp_path / "b.toml"), "-o", str(out), "--no-progress", "--force")
    assert r.returncode == 0, r.stderr
    info = cli("info", str(out), "--json")
    assert info.returncode == 0, info.stderr
    summary = json.loads(info.stdout)
    assert summary["n_frames"] == 3  # the initial sample and two more: the second config's
    assert summary["status"] == "complete"
    assert summary["drum"]["rpm"] == 15.0 and summary["drum"]["diameter"] == 0.04
    with Trajectory(out) as tr:
        assert summary["n_particles"] == tr.n_particles
        assert tr.n_frames == 3


@pytest.mark.parametrize("frame_every, record_initial", [(2, True), (1, False)])
def test_frame_every_and_record_initial(settled_state, tmp_path, frame_every, record_initial):
    """Four sample intervals: 5 samples with the initial one (4 without); a frame every
    ``frame_every`` samples, counted from the first sample written."""
    sim = tumbler.from_config(small_config(), fill=False).simulation
    sim.add_particles(settled_state.positions, settled_state.radii, settled_state.species)
    out = tmp_path / "f.h5"
    res = run(sim, 0.08, sample_interval=0.02, output=HDF5Output(out), frame_every=frame_every,
              record_initial=record_initial, progress=False)  # fmt: skip
    n = 5 if record_initial else 4
    assert len(res.time) == n
    assert res.time[0] == (0.0 if record_initial else pytest.approx(sim.dt * round(0.02 / sim.dt)))
    with h5py.File(out) as f:
        frames = f["particles/beads/position/step"][()]
        samples = f["observables/kinetic_energy/step"][()]
        assert len(samples) == n
        assert np.array_equal(frames, samples[::frame_every])


def test_resume_with_another_thread_count(settled_state, tmp_path):
    """A 1-thread run resumed on 2 threads (sort_every = 0): the steps and samples of an
    uninterrupted run, its first frames bitwise, the continuation equal to round-off (the
    two worker counts sum the pair forces in another order; over 0.02 s the difference stays
    at 1.6e-17 m, checked to 1e-12 m). Rejects a resume that ignored the thread count (one
    worker) or continued from another state. With the relative rolling law: the own-spin law's
    per-contact cap makes the beads' spins chatter and amplifies round-off (the same bed's 1-
    and 2-thread runs 3e-7 m apart after 1400 steps, 4e-15 m with the relative law;
    docs/model.md, "Rolling resistance")."""

    def from_settled():
        cfg = small_config(sort_every=0)
        cfg.contact.rolling_law = "relative"
        experiment = tumbler.from_config(cfg, fill=False)
        experiment.simulation.add_particles(
            settled_state.positions, settled_state.radii, settled_state.species
        )
        return experiment

    whole = from_settled()
    whole.run(0.06, sample_interval=0.02, output=tmp_path / "a.h5", progress=False)
    part = from_settled()
    part.run(0.04, sample_interval=0.02, output=tmp_path / "b.h5", progress=False)
    with pytest.warns(ResumeWarning, match="run with 1 thread"):  # not bitwise: said so
        res = resume(tmp_path / "b.h5", threads=2, until=0.06, progress=False)
    assert res.simulation.step_count == whole.simulation.step_count
    assert len(res.simulation._engine.worker_busy()) == 2  # two workers
    with h5py.File(tmp_path / "a.h5") as fa, h5py.File(tmp_path / "b.h5") as fb:
        xa = fa["particles/beads/position/value"][()]
        xb = fb["particles/beads/position/value"][()]
    assert xa.shape == xb.shape == (4, whole.simulation.n_particles, 3)
    assert np.array_equal(xa[:3], xb[:3])
    np.testing.assert_allclose(xb[3], xa[3], rtol=0, atol=1e-12)


def test_different_seeds_give_different_fills():
    """The seed draws the placement: two seeds, the same counts and filling, different
    positions; the same seed, the same positions bitwise."""
    a = tumbler.from_config(small_config(seed=1), threads=1)
    b = tumbler.from_config(small_config(seed=2), threads=1)
    c = tumbler.from_config(small_config(seed=1), threads=1)
    assert a.fill_report.counts == b.fill_report.counts
    xa, xb = a.simulation.positions, b.simulation.positions
    assert np.array_equal(xa, c.simulation.positions)
    same = np.all(np.isclose(xa, xb, atol=1e-4), axis=1)
    assert same.mean() < 0.05  # hardly any bead at the same place


def test_settle_that_does_not_converge_says_so():
    """A cap of 0.01 s on a bed that has not even fallen: not converged, stopped at the cap
    (ceil(0.01 / dt) steps), and the report says NOT settled."""
    experiment = tumbler.from_config(small_config(), threads=1)
    sim = experiment.simulation
    report = experiment.settle(max_time=0.01, check_interval=0.005)
    n = int(np.ceil(0.01 / sim.dt))
    assert not report.converged
    assert report.steps == n and report.time == pytest.approx(n * sim.dt)
    assert report.energy_ratio > report.tolerance
    assert str(report).startswith("NOT settled (time cap reached)")


def test_settle_turns_the_drum_off_and_restores_its_rpm():
    """During settling the drum is at rest; afterwards its rpm (15) is back, also when the
    settling fails with a SimulationError."""
    experiment = tumbler.from_config(small_config(), threads=1)
    sim = experiment.simulation
    seen = []
    step = sim.step

    def watching(n):
        seen.append(sim._engine.omega)
        step(n)

    sim.step = watching
    experiment.settle(max_time=0.02, check_interval=0.01)
    assert seen and all(w == 0.0 for w in seen)
    assert sim.drum.rpm == 15.0 and sim._engine.omega == pytest.approx(15 * 2 * np.pi / 60)

    soft = small_config()
    soft.contact.k_n = 0.01  # sinks into the wall: a blow-up while settling
    experiment = tumbler.from_config(soft, threads=1)
    sim = experiment.simulation
    with pytest.raises(tumbler.SimulationError):
        experiment.settle(max_time=1.0)
    assert sim.drum.rpm == 15.0 and sim._engine.omega == pytest.approx(15 * 2 * np.pi / 60)


def test_sigterm_during_settling_says_the_output_was_not_touched(tmp_path):
    """SIGTERM (a scheduler's preemption) while the bed settles, before any file is written:
    before, the process died silently (killed by the signal, its lock file left behind). Now
    it exits 130 (as on Ctrl-C) with one line saying the output was not touched: the existing
    file that --force would have replaced keeps its bytes, and no lock file or temporary is
    left."""
    cfg = tiny_config()
    cfg.settle.max_time, cfg.settle.tolerance = 60.0, 1e-30  # settles until stopped
    cfg.write_toml(tmp_path / "c.toml")
    out = tmp_path / "o.h5"
    out.write_bytes(b"an earlier run\n")
    proc = subprocess.Popen([*CLI, "run", str(tmp_path / "c.toml"), "-o", str(out), "--force",
                             "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=ENV)  # fmt: skip
    try:
        for line in lines_within(proc, TIMEOUT):
            if " beads, dt = " in line:  # printed just before the settling starts
                break
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
    err = err.decode()
    assert proc.returncode == 130, (proc.returncode, err)
    assert err.strip().splitlines() == [
        f"tumbler: terminated (SIGTERM) during the set-up (fill and settling), before the run "
        f"started; {out} was not touched"
    ], err
    assert out.read_bytes() == b"an earlier run\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml", "o.h5"]
