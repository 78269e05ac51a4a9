"""Fault injection: concurrent writers, failed start-ups and runs, kills during file creation and
during a checkpoint, a full disk, resumes to a shorter or a longer end.

What each fault is allowed to leave behind is in docs/experiments.md ("What a file's status
means"). Every subprocess has a timeout; no test depends on how fast the machine is: the moments
of the faults are fixed by the code (an observer, a patched write), not by sleeping.
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

import tumbler
import tumbler.recording
from subprocess_env import subprocess_env
from tumbler.continuation import resume
from tumbler.io import HDF5Output, Trajectory, load_checkpoint
from tumbler.io.locking import OutputBusyError, OutputLock, lock_path, partial_path

from .conftest import small_config

ENV = subprocess_env()
TESTS = str(Path(__file__).parent)
CLI = [sys.executable, "-m", "tumbler.cli"]
TIMEOUT = 120  # s, for any one subprocess


def _config(duration=0.04, **kw):
    """~290 beads, a short settle: a CLI run takes a few seconds."""
    cfg = small_config(fill=0.3, **kw)
    cfg.run.duration = duration
    cfg.settle.max_time = 0.05
    return cfg


def _sim(**kw):
    """The Experiment of :func:`_config`, filled."""
    return tumbler.from_config(_config(**kw), threads=1)


TIME = {"t": lambda s: s.time}


def _tiny_run(out: Path) -> None:
    """A recorded run of one bead: enough to reach the output."""
    sim = tumbler.Simulation(tumbler.Drum(0.04, 0.008), tumbler.ContactParams(k_n=200.0))
    sim.add_particles([[0.0, -0.01, 0.0]], [1e-3])
    tumbler.recording.run(
        sim, 0.02, sample_interval=0.01, observers=TIME, output=HDF5Output(out), progress=False
    )


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _status(path: Path) -> tuple[str, str]:
    with Trajectory(path) as tr:
        return tr.status, tr.error


def _watchdog(p: subprocess.Popen) -> threading.Timer:
    """Kills ``p`` after TIMEOUT s, so that a blocking read of its output cannot hang the test."""
    timer = threading.Timer(TIMEOUT, p.kill)
    timer.daemon = True
    timer.start()
    return timer


def _cli(*args, **kw):
    return subprocess.run(
        [*CLI, *map(str, args)], env=ENV, capture_output=True, text=True, timeout=TIMEOUT, **kw
    )


# The scripts of the subprocesses build the same system (conftest is importable, this module
# is not: it is part of a package).
PRELUDE = f"""
import os, signal, sys, tumbler
sys.path.insert(0, {TESTS!r})
from conftest import small_config
def _config(duration=0.04, **kw):
    cfg = small_config(fill=0.3, **kw)
    cfg.run.duration = duration
    cfg.settle.max_time = 0.05
    return cfg
"""


# ----------------------------------------------------------------- concurrent writers
WRITER = (
    PRELUDE
    + """
sim = tumbler.from_config(_config(), threads=1)
def tell(s):
    print("sample", flush=True)
    return s.time
sim.run(100.0, sample_interval=0.01, observers={{"t": tell}}, output={out!r}, progress=False)
"""
)


def _start_writer(out: Path) -> subprocess.Popen:
    """A run writing ``out``, returned once it has written a few samples."""
    code = WRITER.format(out=str(out))
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, env=ENV, text=True)
    _watchdog(p)  # the writer runs for at most TIMEOUT s
    seen = 0
    while seen < 4:
        line = p.stdout.readline()  # the writer prints a line per sample; EOF if it died
        if not line:
            p.kill()
            pytest.fail(f"the writer died: rc {p.wait(TIMEOUT)}")
        seen += line.startswith("sample")
    return p


def _stop(p: subprocess.Popen) -> None:
    p.send_signal(signal.SIGINT)
    try:
        p.wait(TIMEOUT)
    finally:
        p.kill()
        p.stdout.close()


def test_second_writer_is_refused_and_the_running_file_survives(tmp_path):
    out = tmp_path / "same.h5"
    _config().write_toml(tmp_path / "c.toml")
    first = _start_writer(out)
    try:
        r = _cli("run", tmp_path / "c.toml", "-o", out, "--no-progress", "--force")
        assert r.returncode == 1, r.stderr
        assert "being written by another tumbler run" in r.stderr, r.stderr
        assert "beads" not in r.stdout  # refused before filling the drum
        with pytest.raises(OutputBusyError):  # the API too
            _tiny_run(out)
        with pytest.raises(OutputBusyError):
            resume(out, progress=False)
    finally:
        _stop(first)
    assert first.returncode != 0  # interrupted
    with Trajectory(out) as tr:  # the first job's file, intact
        assert tr.status == "interrupted"
        assert tr.n_frames >= 4
        assert np.all(tr.radii > 0) and np.all(tr.masses > 0)
        assert len(np.unique(tr.species)) == 2
        assert np.all(np.abs(tr.position(tr.n_frames - 1)).max(axis=1) > 0)
        end = float(tr.frame_times[-1])
    assert not lock_path(out).exists()  # released
    res = resume(out, until=end + 0.02, observers={"t": lambda s: s.time}, progress=False)
    assert res.steps > 0


# A run whose observer, at its third sample, drops an object whose __del__ says so on stdout
# and then sleeps: a signal sent then arrives while Python code that ignores exceptions runs.
IN_DEL = (
    PRELUDE
    + """
import time
class Slow:
    def __init__(self, t):
        self.t = t
    def __del__(self):
        print("in del", repr(self.t), flush=True)
        time.sleep(1.0)
calls = []
def obs(s):
    calls.append(1)
    if len(calls) == 3:
        x = Slow(s.time)
        del x
    return s.time
sim = tumbler.from_config(_config(), threads=1)
sim.run(100.0, sample_interval=0.01, observers={{"t": obs}}, output={out!r}, progress=False)
"""
)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_python_code_that_ignores_exceptions_still_stops_the_run(tmp_path, signum):
    """Python raises KeyboardInterrupt wherever it is; in a __del__ it is printed as "ignored"
    and lost, and the run went on with its file "running" (seen in CI: the signal hit h5py's
    weakref callbacks). The run must stop at the end of that sample, its file "interrupted"."""
    out = tmp_path / "o.h5"
    p = subprocess.Popen([sys.executable, "-c", IN_DEL.format(out=str(out))], env=ENV,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    _watchdog(p)
    try:
        for line in p.stdout:
            if line.startswith("in del"):
                p.send_signal(signum)
                t_signal = float(line.split()[-1])
                break
        else:
            pytest.fail(f"the run died before its third sample: {p.stderr.read()}")
        _, stderr = p.communicate(timeout=TIMEOUT)
    finally:
        p.kill()
    assert p.returncode != 0, stderr
    assert "Exception ignored" not in stderr, stderr
    assert f"interrupted by {signum.name}" in stderr, stderr
    with Trajectory(out) as tr:
        assert tr.status == "interrupted"
        times, _ = tr.observable("t")
        assert times[-1] == t_signal  # stopped after the sample in which the signal came
        end = float(times[-1])
    assert not lock_path(out).exists()
    res = resume(out, until=end + 0.02, observers={"t": lambda s: s.time}, progress=False)
    assert res.steps > 0
    assert _status(out)[0] == "complete"


def test_signal_handlers_are_put_back_after_a_run(tmp_path):
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    _tiny_run(tmp_path / "o.h5")
    assert {s: signal.getsignal(s) for s in before} == before


def test_two_runs_started_together_on_a_new_file(tmp_path):
    """Both pass no existence check while the other settles: exactly one writes the file."""
    out = tmp_path / "new.h5"
    _config().write_toml(tmp_path / "c.toml")
    args = [*CLI, "run", str(tmp_path / "c.toml"), "-o", str(out), "--no-progress"]
    procs = [
        subprocess.Popen(args, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    results = []
    for p in procs:
        try:
            stdout, stderr = p.communicate(timeout=TIMEOUT)
        finally:
            p.kill()
        results.append((p.returncode, stderr))
    assert sorted(rc for rc, _ in results) == [0, 1], results
    loser = next(err for rc, err in results if rc == 1)
    assert "being written by another tumbler run" in loser or "exists" in loser, loser
    with Trajectory(out) as tr:
        assert tr.status == "complete" and tr.n_frames == 3
        assert np.all(tr.radii > 0) and len(np.unique(tr.species)) == 2


def test_a_locked_output_is_refused_before_anything_touches_it(tmp_path):
    out = tmp_path / "o.h5"
    _tiny_run(out)
    before = _digest(out)
    with OutputLock(out):
        with pytest.raises(OutputBusyError, match="being written"):
            _tiny_run(out)
        with pytest.raises(OutputBusyError):
            OutputLock(out)  # in the same process too
    assert _digest(out) == before
    OutputLock(out).release()  # free again


# ----------------------------------------------------------------- failed start-ups and runs
def test_a_run_that_fails_at_start_up_leaves_the_existing_file(tmp_path):
    out = tmp_path / "o.h5"
    _sim().run(0.02, output=out, progress=False)
    before = _digest(out)

    def broken(s):
        raise RuntimeError("observer is broken")

    with pytest.raises(RuntimeError, match="observer is broken"):
        _sim().run(0.02, observers={"x": broken}, output=out, progress=False)
    assert _digest(out) == before
    assert not partial_path(out).exists() and not lock_path(out).exists()


def test_the_output_is_checked_before_fill_and_settle(tmp_path):
    (tmp_path / "plain_file").write_text("")
    _config().write_toml(tmp_path / "c.toml")
    r = _cli("run", tmp_path / "c.toml", "-o", tmp_path / "plain_file" / "o.h5")
    assert r.returncode == 1 and "plain_file" in r.stderr, r.stderr
    assert "beads" not in r.stdout  # no fill, no settle


def _wait_until_caught(pid: int, signum: int) -> None:
    """Until process ``pid`` has a handler of ``signum`` (Linux: /proc/PID/status SigCgt), so
    that a signal sent then is not the default action (for SIGTERM: death, exit 143)."""
    status = Path(f"/proc/{pid}/status")
    if not status.exists():
        pytest.skip("needs /proc/PID/status (Linux)")
    deadline = time.monotonic() + TIMEOUT
    while time.monotonic() < deadline:
        fields = dict(line.split(":", 1) for line in status.read_text().splitlines() if ":" in line)
        if int(fields["SigCgt"], 16) >> (signum - 1) & 1:
            return
        time.sleep(0.01)  # polls a state, does not guess a duration
    pytest.fail(f"the process never caught signal {signum}")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_while_settling_says_no_file_was_written(tmp_path, signum):
    """Ctrl-C, or a scheduler's SIGTERM (which exited 143 without a word), while settling."""
    cfg = _config()
    cfg.settle.max_time, cfg.settle.tolerance = 5.0, 1e-300  # settles for the whole 5 s
    cfg.write_toml(tmp_path / "c.toml")
    out = tmp_path / "o.h5"
    p = subprocess.Popen([*CLI, "run", str(tmp_path / "c.toml"), "-o", str(out)],
                         env=subprocess_env(PYTHONUNBUFFERED="1"), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)  # fmt: skip
    watchdog = _watchdog(p)
    try:
        # the resolved config comes first; "... beads, dt = ..." just before settling starts
        for line in p.stdout:
            if "beads" in line:
                break
        else:
            pytest.fail("the run ended before it printed its bead count")
        if signum == signal.SIGTERM:
            _wait_until_caught(p.pid, signum)  # the settle's handler: not before it is there
        p.send_signal(signum)
        _, stderr = p.communicate(timeout=TIMEOUT)
    finally:
        watchdog.cancel()
        p.kill()
    assert p.returncode == 130
    assert "before the run started" in stderr and "intact" not in stderr, stderr
    assert not out.exists()


def test_a_failed_run_is_marked_failed_and_stays_resumable(tmp_path):
    out = tmp_path / "f.h5"
    experiment = _sim(dt=2e-5, sort_every=0)  # 1000 steps per sample, a checkpoint at each
    sim = experiment.simulation
    real_step = sim.step

    def step(n):  # after the checkpoint of step 2000, a bead is flung through the wall
        if sim.step_count == 2000:
            v = np.array(sim.velocities)
            v[0] = (1e4, 0.0, 0.0)
            sim.set_velocities(v)
        real_step(n)

    sim.step = step
    with pytest.raises(tumbler.SimulationError):
        experiment.run(0.1, sample_interval=0.02, output=out, progress=False)
    status, error = _status(out)
    assert status == "failed"
    assert "SimulationError at step 20" in error and "blew up" in error
    assert not lock_path(out).exists()
    assert load_checkpoint(out).step_count == 2000  # the last good one
    res = resume(out, until=0.08, progress=False)
    assert res.simulation.step_count == 4000
    assert _status(out) == ("complete", "")
    with Trajectory(out) as tr:
        assert tr.n_frames == 5
        assert np.allclose(tr.frame_times, np.arange(5) * 1000 * 2e-5, rtol=1e-12, atol=0)


def test_an_observer_that_raises_marks_the_file_failed(tmp_path):
    out = tmp_path / "o.h5"

    def flaky(s):
        if s.step_count > 1500:
            raise ValueError("flaky observer gave up")
        return 0.0

    with pytest.raises(ValueError, match="flaky"):
        _sim(dt=2e-5, sort_every=0).run(
            0.1, sample_interval=0.02, observers={"v": flaky}, output=out, progress=False
        )
    status, error = _status(out)
    assert status == "failed" and "ValueError" in error and "flaky observer gave up" in error
    assert load_checkpoint(out).step_count == 1000
    r = _cli("info", out)
    assert r.returncode == 0 and "(failed)" in r.stdout and "flaky" in r.stdout, r.stdout


# ----------------------------------------------------------------- kills
KILLED_WHILE_CREATING = (
    PRELUDE
    + """
from tumbler.io import hdf5
real = hdf5._time_series
def dying(*args, **kw):  # killed in the middle of laying out the new file
    if args[1] == "velocity":
        os.kill(os.getpid(), signal.SIGKILL)
    return real(*args, **kw)
hdf5._time_series = dying
tumbler.from_config(_config(), threads=1).run(0.02, output={out!r}, progress=False)
"""
)


def test_sigkill_while_the_file_is_created(tmp_path):
    out = tmp_path / "o.h5"
    _sim().run(0.04, output=out, progress=False)
    before = _digest(out)
    code = KILLED_WHILE_CREATING.format(out=str(out))
    r = subprocess.run([sys.executable, "-c", code], env=ENV, timeout=TIMEOUT)
    assert r.returncode == -signal.SIGKILL
    assert _digest(out) == before  # the old file, untouched
    assert partial_path(out).exists()  # the killed writer's leftover...
    with Trajectory(out) as tr:
        assert tr.status == "complete" and tr.n_frames == 3
    assert resume(out, until=0.06, progress=False).steps > 0  # ...never in the way
    _sim().run(0.02, output=out, progress=False)
    assert not partial_path(out).exists()  # removed by the next writer


KILLED_IN_CHECKPOINT = (
    PRELUDE
    + """
from tumbler.io import hdf5
real = hdf5._write
seen = []
def dying(ds, index, value):
    if ds.name == "/tumbler/checkpoint/slot1/velocity":
        seen.append(1)
        if len(seen) == 2:  # the checkpoint of step 3000 (steps 0, 2000: slot 0; 1000: slot 1)
            os.kill(os.getpid(), signal.SIGKILL)  # half written
    return real(ds, index, value)
hdf5._write = dying
sim = tumbler.from_config(_config(dt=2e-5, sort_every=0), threads=1)
sim.run(0.08, sample_interval=0.02, output={out!r}, progress=False)
"""
)


def test_sigkill_during_a_checkpoint(tmp_path):
    out, ref = tmp_path / "k.h5", tmp_path / "ref.h5"
    code = KILLED_IN_CHECKPOINT.format(out=str(out))
    r = subprocess.run([sys.executable, "-c", code], env=ENV, timeout=TIMEOUT)
    assert r.returncode == -signal.SIGKILL
    assert _status(out)[0] == "running"
    assert load_checkpoint(out).step_count == 2000  # the slot being written was not active
    resume(out, progress=False)
    _sim(dt=2e-5, sort_every=0).run(0.08, sample_interval=0.02, output=ref, progress=False)
    with h5py.File(out, "r") as a, h5py.File(ref, "r") as b:
        assert a["tumbler/status"][()] == b"complete"
        for name in (
            "particles/beads/position/value",
            "observables/kinetic_energy/value",
            "observables/q/time",
        ):
            assert np.array_equal(a[name][()], b[name][()]), name


# ----------------------------------------------------------------- resume to another end
def test_resume_never_shortens_a_file(tmp_path):
    out = tmp_path / "r.h5"
    sim = _sim()  # sort_every 1000, 982 steps per sample: checkpoints between samples
    sim.run(0.08, sample_interval=0.02, output=out, progress=False)
    before = _digest(out)
    with pytest.raises(ValueError) as err:
        resume(out, until=0.04, progress=False)
    assert "0.04" in str(err.value) and "0.08" in str(err.value)
    assert "never shortens" in str(err.value)
    assert _digest(out) == before
    assert resume(out, until=0.08, progress=False).steps == 0  # already there: untouched
    assert _digest(out) == before
    cfg = _config(duration=0.04)
    cfg.write_toml(tmp_path / "short.toml")
    r = _cli("run", tmp_path / "short.toml", "-o", out, "--resume", "--no-progress")
    assert r.returncode == 1 and "0.04" in r.stderr and "0.08" in r.stderr, r.stderr
    assert _digest(out) == before
    # a longer end continues the file
    assert resume(out, until=0.12, progress=False).steps > 0
    with Trajectory(out) as tr:
        assert tr.n_frames == 7 and tr.status == "complete"
        assert np.all(np.diff(tr.frame_times) > 0)


# ----------------------------------------------------------------- a full disk
def _mount_tmpfs(where: Path, size: str) -> None:
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    where.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                       capture_output=True, text=True, timeout=30)  # fmt: skip
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")


@pytest.fixture
def small_disk(tmp_path):
    disk = tmp_path / "disk"
    _mount_tmpfs(disk, "1m")
    yield disk
    subprocess.run(["umount", "-l", str(disk)], timeout=30)


FILLS_THE_DISK = (
    PRELUDE
    + """
from tumbler.io.hdf5 import OutputWriteError
def fill_disk(s):  # once the run is under way, another program takes the rest of the disk
    if s.step_count == 3000:
        fd = os.open({filler!r}, os.O_WRONLY | os.O_CREAT)
        while os.statvfs({filler!r}).f_bavail * os.statvfs({filler!r}).f_frsize > 100_000:
            os.write(fd, b"x" * 4096)  # leaves less than a sample and its checkpoint
        os.close(fd)
    return s.time
sim = tumbler.from_config(_config(dt=2e-5, sort_every=0), threads=1)
try:
    sim.run(0.12, sample_interval=0.02, observers={{"t": fill_disk}}, output={out!r},
            progress=False)
except OutputWriteError as err:
    print("OutputWriteError:", err)
"""
)


def test_a_full_disk_stops_the_run_and_the_file_says_so(tmp_path, small_disk):
    out, filler = small_disk / "o.h5", small_disk / "filler"
    code = FILLS_THE_DISK.format(out=str(out), filler=str(filler))
    r = subprocess.run(
        [sys.executable, "-c", code], env=ENV, capture_output=True, text=True, timeout=TIMEOUT
    )
    assert r.returncode == 0, r.stderr[-2000:]  # no crash at exit
    assert "OutputWriteError" in r.stdout and "the disk is full" in r.stdout, r.stdout
    status, error = _status(out)
    assert status == "failed" and "the disk is full" in error
    with Trajectory(out) as tr:  # only what the last good checkpoint vouches for
        ck = tr.summary()["checkpoint"]
        assert tr.n_frames == ck["n_samples"] and tr.n_frames >= 3
        for k in range(tr.n_frames):
            assert np.all(np.abs(tr.position(k)).max(axis=1) > 0)  # no zeroed frame
    filler.unlink()  # space again: the resume continues from the last good checkpoint
    resume(out, until=0.12, observers={"t": lambda s: s.time}, progress=False)
    ref = _sim(dt=2e-5, sort_every=0)
    ref.run(0.12, sample_interval=0.02, observers={"t": lambda s: s.time},
            output=tmp_path / "ref.h5", progress=False)  # fmt: skip
    with h5py.File(out, "r") as a, h5py.File(tmp_path / "ref.h5", "r") as b:
        assert a["tumbler/status"][()] == b"complete"
        name = "particles/beads/position/value"
        assert np.array_equal(a[name][()], b[name][()])


def test_a_run_too_big_for_the_disk_is_refused_before_it_starts(tmp_path, small_disk):
    out = small_disk / "o.h5"
    with pytest.raises(OSError, match="would write about"):
        _sim().run(10.0, sample_interval=0.02, output=out, progress=False)
    assert list(small_disk.iterdir()) == []
    _config(duration=10.0).write_toml(tmp_path / "c.toml")
    r = _cli("run", tmp_path / "c.toml", "-o", out)
    assert r.returncode == 1 and "would write about" in r.stderr, r.stderr
    assert "beads" not in r.stdout and list(small_disk.iterdir()) == []


def test_rows_beyond_the_committed_count_are_not_read(tmp_path):
    """A run killed inside a sample can leave a dataset one row longer than its data on disk
    (HDF5 writes its metadata in no fixed order; seen under load as "addr overflow" on the last
    frame after SIGKILL). Readers use the writer's committed counts, so such a torn row is never
    returned as data; a resume cuts it off."""
    out = tmp_path / "torn.h5"
    _tiny_run(out)
    with Trajectory(out) as tr:
        n_frames, frame_times = tr.n_frames, tr.frame_times
        names = tr.observable_names
        samples = {name: tr.observable(name) for name in names}
        last = tr.position(n_frames - 1)
    assert n_frames >= 2 and names
    with h5py.File(out, "a") as f:  # the torn write: one more row announced, none written
        assert list(f["tumbler/committed"][()]) == [len(samples[names[0]][0]), n_frames]
        beads = f["particles/beads"]
        for group in [
            "particles/beads/position",
            "particles/beads/velocity",
            *(f"observables/{name}" for name in names),
        ]:
            for part in ("value", "step", "time"):
                ds = f[group][part]
                if ds.shape[0] == (
                    n_frames if group.startswith("particles") else len(samples[names[0]][0])
                ):
                    ds.resize(ds.shape[0] + 1, axis=0)
        assert beads["position/value"].shape[0] == n_frames + 1
    with Trajectory(out) as tr:
        assert tr.n_frames == n_frames
        np.testing.assert_array_equal(tr.frame_times, frame_times)
        np.testing.assert_array_equal(tr.position(-1), last)
        with pytest.raises(IndexError, match=f"holds {n_frames} frames"):
            tr.position(n_frames)
        for name in names:
            for got, want in zip(tr.observable(name), samples[name], strict=True):
                np.testing.assert_array_equal(got, want)


def test_a_killed_file_is_rebuilt_exactly_before_a_resume(tmp_path):
    """A resume of a killed run (status still "running") first copies the file's complete part
    into a fresh file: a kill inside a sample can leave HDF5's end of allocation behind a chunk
    already indexed, and appending to that file fails ("addr overflow"). The copy keeps every
    dataset (series cut to the checkpoint's counts), the attributes' exact types and the H5MD
    hard links."""
    from tumbler.io.rebuild import rebuild

    out = tmp_path / "run.h5"
    _tiny_run(out)

    def tree(path):
        items = {}
        with h5py.File(path, "r") as f:

            def visit(name, obj):
                if isinstance(obj, h5py.Dataset) and obj.is_virtual:
                    return
                attrs = {
                    k: (obj.attrs.get_id(k).dtype.str, np.asarray(obj.attrs[k]).tobytes())
                    for k in obj.attrs
                }
                data = obj[()] if isinstance(obj, h5py.Dataset) else None
                raw = None if data is None else np.asarray(data).tobytes()
                links = h5py.h5o.get_info(obj.id).rc
                items[name] = (attrs, raw, getattr(obj, "dtype", None), links)

            f.visititems(visit)
            links = f["particles/beads/position/step"] == f["particles/beads/velocity/step"]
        return items, links

    with Trajectory(out) as tr:
        first_time, first_position = tr.frame_times[0], tr.position(0)
    before, linked = tree(out)
    assert linked  # H5MD: velocity's step is a hard link to position's
    rebuild(out, lambda group: None)
    after, still_linked = tree(out)
    assert still_linked and after == before
    with h5py.File(out, "r") as f:
        n = f["particles/beads/position/value"].shape[0]
    rebuild(out, lambda group: 1 if group.startswith("/particles/beads") else None)
    with Trajectory(out) as tr:
        assert tr.n_frames == 1 and n > 1
        assert tr.frame_times[0] == first_time
        np.testing.assert_array_equal(tr.position(0), first_position)
