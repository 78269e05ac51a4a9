"""Faults injected at a chosen write of a real `tumbler run` (strace, tests/fault_injection.py),
each file then compared dataset by dataset with an uninterrupted run of the same seed: a full
disk at one frame chunk and for good, kills and SIGTERM inside the final close, a torn status
record, flipped bits in a checkpoint and in a frame, resumes with an edited config, of files that
are no run, with another thread count; fsync before renames and before a checkpoint is made
active. docs/experiments.md ("Faults") states what each may leave behind, as tested here.
"""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import h5py
import numpy as np
import pytest

from fault_injection import inject, require_strace, trace
from subprocess_env import subprocess_env
from tumbler.continuation import resume
from tumbler.io.hdf5 import CorruptDataError, ResumeWarning, Trajectory

from .conftest import small_config

ENV = subprocess_env()
CLI = [sys.executable, "-m", "tumbler.cli"]
N_SAMPLES = 13  # samples 0..12, a frame at each
FRAME = 9  # the frame whose chunk write fails
SERIES = ("position", "velocity", "angular_velocity", "image")


def _config_file(where: Path, **kw) -> Path:
    """~226 beads, 0.3 s sampled every 0.025 s (1225 steps; sort_every 1000: a checkpoint
    between every two samples), a 0.05 s settle: a run takes about a second."""
    cfg = small_config(fill=0.23, **kw)
    cfg.run.duration, cfg.run.sample_interval = 0.3, 0.025
    cfg.settle.max_time = 0.05
    path = where / "c.toml"
    cfg.write_toml(path)
    return path


def _run(cfg: Path, out: Path, *extra) -> list[str]:
    return [*CLI, "run", str(cfg), "-o", str(out), "--no-progress", *extra]


def _cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *map(str, args)], env=ENV, capture_output=True, text=True,
                          timeout=300)  # fmt: skip


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run, traced: (config, its file, its pwrite64/fsync/rename calls)."""
    require_strace()
    where = tmp_path_factory.mktemp("reference")
    cfg = _config_file(where)
    out = where / "ref.h5"
    r, calls = trace(_run(cfg, out), out, env=ENV)
    assert r.returncode == 0, r.stderr[-2000:]
    return cfg, out, calls


@pytest.fixture(scope="module")
def killed(reference, tmp_path_factory):
    """The run SIGKILLed on entering its last status write: "running", every sample there."""
    cfg, ref, calls = reference
    out = tmp_path_factory.mktemp("killed") / "o.h5"
    r = inject(_run(cfg, out), _status_writes(ref, calls)[-1], "signal=KILL", env=ENV)
    assert r.returncode == -9, r.stderr[-2000:]
    with Trajectory(out) as tr:  # the kill came before "complete" was written
        assert tr.status == "running" and tr.n_frames == N_SAMPLES
    return out


def _copy(path: Path, where: Path) -> Path:
    out = where / path.name
    out.write_bytes(path.read_bytes())
    return out


def _chunk_writes(ref: Path, calls, quantity: str) -> list[int]:
    """The numbers of the pwrite64 calls that wrote the frame chunks of ``quantity``, frame by
    frame: the writes at each chunk's address in the reference file, of its size."""
    with h5py.File(ref, "r") as f:
        ds = f[f"particles/beads/{quantity}/value"]
        chunks = [ds.id.get_chunk_info(k) for k in range(ds.id.get_num_chunks())]
    where = {(c.byte_offset, c.size): c.chunk_offset[0] for c in chunks}
    numbers: dict[int, int] = {}
    for c in calls:
        frame = where.get((c.offset, c.size)) if c.name == "pwrite64" else None
        if frame is not None:
            assert frame not in numbers, (quantity, frame)  # each chunk is written once
            numbers[frame] = c.number
    assert sorted(numbers) == list(range(N_SAMPLES))
    return [numbers[k] for k in range(N_SAMPLES)]


def _status_writes(ref: Path, calls) -> list[int]:
    """The pwrite64 calls that wrote the status record (the 16 bytes at its fixed address)."""
    with h5py.File(ref, "r") as f:
        where = f["tumbler/status"].id.get_offset()
    return [c.number for c in calls if c.name == "pwrite64" and c.offset == where]


def _same_as_reference(out: Path, ref: Path, frames: int | None = None) -> None:
    """Every frame series and observable of ``out`` equals the reference's, bitwise (the first
    ``frames`` frames and their samples, else all, and the file says complete)."""
    with Trajectory(out) as a, Trajectory(ref) as b:
        n = b.n_frames if frames is None else frames
        assert a.n_frames == n
        if frames is None:
            assert a.status == "complete"
        for k in range(n):
            for q in SERIES:
                assert np.array_equal(a._frame(q, k), b._frame(q, k)), (q, k)
        for name in b.observable_names:
            ta, va = a.observable(name)
            tb, vb = b.observable(name)
            assert np.array_equal(ta, tb[: len(ta)]) and np.array_equal(va, vb[: len(va)])
            assert len(ta) == (len(tb) if frames is None else frames)


# ----------------------------------------------------------------- a full disk
@pytest.mark.parametrize("quantity", ["position", pytest.param("image", marks=pytest.mark.slow)])
def test_enospc_on_one_frame_chunk_loses_no_earlier_frame(tmp_path, reference, quantity):
    """One ENOSPC on frame 17's chunk: the file vouched for 17 frames of which frame 16 read as
    zeros (closing the handle flushed HDF5's broken index), and the resume appended to it in
    place and called the zero frame complete. Now the run stops (exit 1, no traceback), the
    file says "failed" and holds only frames that are on disk, and the resume (which copies
    the file first) gives the uninterrupted run bitwise."""
    cfg, ref, calls = reference
    out = tmp_path / "o.h5"
    number = _chunk_writes(ref, calls, quantity)[FRAME]
    r = inject(_run(cfg, out), number, "error=ENOSPC", env=ENV)
    assert r.returncode == 1, r.stderr[-2000:]
    assert "the disk is full" in r.stderr and "Traceback" not in r.stderr, r.stderr[-2000:]
    with Trajectory(out) as tr:
        assert tr.status == "failed" and "No space left" in tr.error
        assert tr.n_frames == FRAME  # every frame before the failed one, none after
    _same_as_reference(out, ref, frames=FRAME)
    r = _cli("run", cfg, "-o", out, "--resume", "--no-progress")
    assert r.returncode == 0, r.stderr[-2000:]
    _same_as_reference(out, ref)


def test_a_disk_that_stays_full_is_a_clear_error_not_a_segfault(tmp_path, reference):
    """Every write from frame 17's chunk on fails (even HDF5's writes into /dev/null, where the
    failed handle is sent): the run exited with a segfault (rc 139). Now exit 1 with the error
    on one line, the file "failed" with its good frames, and a resume once there is space
    gives the uninterrupted run."""
    cfg, ref, calls = reference
    out = tmp_path / "o.h5"
    number = _chunk_writes(ref, calls, "position")[FRAME]
    r = inject(_run(cfg, out), number, "error=ENOSPC", persistent=True, env=ENV)
    assert r.returncode == 1, r.stderr[-2000:]
    assert "Traceback" not in r.stderr and "the disk is full" in r.stderr, r.stderr[-2000:]
    with Trajectory(out) as tr:
        assert tr.status in ("failed", "running")  # never "complete"
        assert tr.n_frames == FRAME
    _same_as_reference(out, ref, frames=FRAME)
    assert resume(out, progress=False).steps > 0
    _same_as_reference(out, ref)


# ----------------------------------------------------------------- the final close
def _kill_in_close(tmp_path, reference, numbers) -> set[str]:
    cfg, ref, _ = reference
    statuses = set()
    for number in numbers:
        out = tmp_path / f"k{number}.h5"
        r = inject(_run(cfg, out), number, "signal=KILL", env=ENV)
        assert r.returncode == -9, (number, r.stderr[-2000:])
        with Trajectory(out) as tr:
            status, frames = tr.status, tr.n_frames
        statuses.add(status)
        assert status in ("running", "complete"), (number, status)
        if status == "complete":
            _same_as_reference(out, ref)
        steps = resume(out, progress=False).steps
        assert (steps == 0) == (status == "complete" and frames == N_SAMPLES), number
        _same_as_reference(out, ref)
    return statuses


def test_sigkill_after_the_status_write_of_the_final_close(tmp_path, reference, killed):
    """SIGKILL on the write after that of "complete" (on entering it: the fixture ``killed``):
    "complete" was written before the last sample's count (40 of 41 samples said complete,
    and the resume then did 0 steps). Now the file says "complete" only with every sample
    (then the resume does 0 steps); otherwise it is "running" and the resume completes it,
    bitwise the uninterrupted run."""
    status = _status_writes(reference[1], reference[2])[-1]
    assert _kill_in_close(tmp_path, reference, [status + 1]) == {"complete"}
    out = _copy(killed, tmp_path)
    assert resume(out, progress=False).steps > 0
    _same_as_reference(out, reference[1])


@pytest.mark.slow
def test_sigkill_at_every_write_of_the_final_close(tmp_path, reference):
    """As above, at each write from the last sample's last chunk to the end of the close (the
    counts, the status, the sidecar's views)."""
    _, ref, calls = reference
    last_chunk = _chunk_writes(ref, calls, "image")[-1]
    last = max(c.number for c in calls if c.name == "pwrite64")
    statuses = _kill_in_close(tmp_path, reference, range(last_chunk + 1, last + 1))
    assert statuses == {"running", "complete"}


def test_sigterm_inside_the_final_close_waits_for_the_close(tmp_path, reference):
    """A batch scheduler's SIGTERM while the file is closed: the handlers were removed before
    the close, so the signal killed the process with the file half-closed. Now it waits: the
    file is closed complete with every sample, then the run reports the interrupt (130)."""
    cfg, ref, calls = reference
    out = tmp_path / "o.h5"
    number = _status_writes(ref, calls)[-1]  # the write of "complete"
    r = inject(_run(cfg, out), number, "signal=TERM", env=ENV)
    assert r.returncode == 130, r.stderr[-2000:]
    assert "SIGTERM" in r.stderr and "Traceback" not in r.stderr, r.stderr[-2000:]
    _same_as_reference(out, ref)


def test_the_status_is_overwritten_in_place(reference):
    """A variable-length status lived in a heap block of its own, rewritten at each change; a
    kill inside that write made every command fail on the file ("bad heap index"). Now it is
    16 bytes at one address, each change one write of those bytes."""
    _, ref, calls = reference
    with h5py.File(ref, "r") as f:
        ds = f["tumbler/status"]
        assert ds.dtype == np.dtype("S16") and ds.id.get_offset() is not None
        assert f["tumbler/committed"].dtype == np.int64  # the counts too: in place
    writes = [c for c in calls if c.name == "pwrite64" and c.number in _status_writes(ref, calls)]
    assert len(writes) >= 2 and all(c.size == 16 for c in writes)  # "running", "complete"


def test_a_torn_status_record_leaves_a_readable_resumable_file(tmp_path, reference, killed):
    """Garbage in the status bytes (a torn write): every reader still opens the file (status
    "unknown"), `tumbler info` prints it, and a resume rebuilds and completes it."""
    cfg, ref, _ = reference
    out = _copy(killed, tmp_path)
    with h5py.File(out, "r") as f:
        where = f["tumbler/status"].id.get_offset()
    with open(out, "r+b") as fh:
        fh.seek(where)
        fh.write(b"\xffcomp\x00\x13")
    with Trajectory(out) as tr:
        assert tr.status == "unknown" and tr.n_frames == N_SAMPLES
    r = _cli("info", out)
    assert r.returncode == 0 and "unknown" in r.stdout, r.stderr[-2000:]
    assert _cli("run", cfg, "-o", out, "--resume", "--no-progress").returncode == 0
    _same_as_reference(out, ref)


# ----------------------------------------------------------------- checksums, cross-checks
def _poke(path: Path, dataset: str, index, change) -> None:
    """Change raw bytes of ``dataset[index]`` on disk, as a flipped bit would (no checksum
    updated)."""
    with h5py.File(path, "r+") as f:
        ds = f[dataset]
        if ds.chunks:
            info = ds.id.get_chunk_info_by_coord(index)
            offset, size = info.byte_offset, info.size
        else:
            offset, size = ds.id.get_offset(), ds.id.get_storage_size()
    with open(path, "r+b") as fh:
        fh.seek(offset)
        data = bytearray(fh.read(size))
        change(data)
        fh.seek(offset)
        fh.write(bytes(data))


@pytest.mark.parametrize("name", ["position", "velocity", "step", "time"])
def test_a_flipped_bit_in_the_checkpoint_is_refused(tmp_path, reference, killed, name):
    """A 1-ulp change of one position or velocity, a flipped bit of the step or the time: the
    resume went on (diverging, or dropping samples) with exit 0. Now the checkpoint's checksum
    fails and the resume is refused, naming the slot and the step, the file unchanged."""
    cfg, out = reference[0], _copy(killed, tmp_path)
    with h5py.File(out, "r") as f:
        slot = int(f["tumbler/checkpoint/active"][0])

    def flip(data: bytearray) -> None:
        data[0] ^= 1  # the lowest bit of the first element: 1 ulp of a double

    _poke(out, f"tumbler/checkpoint/slot{slot}/{name}", None, flip)
    before = out.read_bytes()
    with pytest.raises(CorruptDataError, match=f"slot{slot}"):
        resume(out, progress=False)
    if name == "position":  # the command line says so in one line
        r = _cli("run", cfg, "-o", out, "--resume", "--no-progress")
        assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr[-2000:]
        assert "checkpoint" in r.stderr and "not resumed" in r.stderr, r.stderr
    assert out.read_bytes() == before


def test_checkpoint_step_and_time_are_cross_checked_without_a_checksum(tmp_path, killed):
    """A file without checkpoint checksums (written before them, format version 0): a flipped
    step still fails the cross-check time = step * dt, and a dt that is not the run's is
    refused."""
    out = _copy(killed, tmp_path)
    with h5py.File(out, "r+") as f:
        del f.attrs["format_version"]  # such a file has no version (tumbler.io.format)
        slot = int(f["tumbler/checkpoint/active"][0])
        g = f[f"tumbler/checkpoint/slot{slot}"]
        del g["sha256"]
        g["step"][()] = int(g["step"][()]) ^ 4
    with pytest.raises(CorruptDataError, match="step"):
        resume(out, progress=False)
    with h5py.File(out, "r+") as f:
        g = f[f"tumbler/checkpoint/slot{slot}"]
        g["step"][()] = int(g["step"][()]) ^ 4
        g["dt"][()] = float(g["dt"][()]) * (1 + 2**-40)
    with pytest.raises(CorruptDataError, match="dt"):
        resume(out, progress=False)


def test_a_flipped_bit_in_a_frame_is_an_error_naming_the_frame(tmp_path, reference):
    """A flipped bit in frame 5's positions exported a bead at x = 3.5e305 m. Now the chunk
    fails its fletcher32 checksum on read: CorruptDataError naming the frame; the other
    frames read as before."""
    _, ref, _ = reference
    out = tmp_path / "o.h5"
    out.write_bytes(ref.read_bytes())

    def flip(data: bytearray) -> None:
        data[7] ^= 0x40  # an exponent bit of the first coordinate

    _poke(out, "particles/beads/position/value", (5, 0, 0), flip)
    with Trajectory(out) as tr, Trajectory(ref) as good:
        with pytest.raises(CorruptDataError, match="frame 5 "):
            tr.position(5)
        assert np.array_equal(tr.position(4), good.position(4))
        assert np.array_equal(tr.position(6), good.position(6))


# ----------------------------------------------------------------- what a resume checks
def test_a_resume_with_an_edited_config_is_refused_naming_the_keys(tmp_path, killed):
    """rpm, k_n and the seed edited before --resume were silently ignored. Now refused with
    each key, its new and its recorded value; the duration (the new end) may change."""
    from tumbler.presets import Config

    out = _copy(killed, tmp_path)
    cfg = Config.from_trajectory(out)
    edited = cfg.copy()
    edited.drum.rpm, edited.contact.k_n, edited.seed = 20.0, 300.0, 7
    before = out.read_bytes()
    with pytest.raises(ValueError) as err:
        resume(out, progress=False, config=edited)
    for text in ("drum.rpm = 20.0 (the file: 15.0)", "contact.k_n = 300.0 (the file: 200.0)",
                 "seed = 7 (the file: 1)"):  # fmt: skip
        assert text in str(err.value)
    assert out.read_bytes() == before
    longer = cfg.copy()
    longer.run.duration = 0.325
    assert resume(out, progress=False, config=longer).steps > 0


def test_resume_of_a_file_that_is_no_run_is_a_clear_error(tmp_path):
    """A file missing the run's records gave a raw KeyError ("Unable to open object")."""
    out = tmp_path / "x.h5"
    with h5py.File(out, "w") as f:
        f.create_group("particles/beads")
    with pytest.raises(ValueError, match="not a resumable tumbler run file.*parameters/run"):
        resume(out, progress=False)
    r = _cli("run", _config_file(tmp_path), "-o", out, "--resume")
    assert r.returncode == 1 and "not a resumable tumbler run file" in r.stderr, r.stderr


def test_a_resume_with_another_thread_count_warns(tmp_path, killed):
    """The thread count was not stored: a resume with another one silently lost bitwise
    reproducibility. Each continuation records its count; another count warns."""
    out = _copy(killed, tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ResumeWarning)
        resume(out, until=0.325, threads=1, progress=False)  # recorded 1, or none: no warning
    with h5py.File(out, "r") as f:
        assert int(f["parameters/simulation"].attrs["threads"]) == 1
    with pytest.warns(ResumeWarning, match="1 thread.*resumed with 2"):
        resume(out, until=0.35, threads=2, progress=False)


def test_a_resume_that_must_copy_the_file_checks_the_space_first(tmp_path, killed, monkeypatch):
    """The copy a resume makes of a file not closed cleanly needs the file's size free: too
    little is a clear error before anything is written, the file unchanged."""
    import shutil

    from tumbler.io import rebuild

    out = _copy(killed, tmp_path)
    before = out.read_bytes()
    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr(rebuild.shutil, "disk_usage",
                        lambda p: usage._replace(free=len(before) // 2))  # fmt: skip
    with pytest.raises(OSError, match="must be copied before it is resumed.*free some space"):
        resume(out, progress=False)
    assert out.read_bytes() == before and not (tmp_path / f".{out.name}.partial").exists()


# ----------------------------------------------------------------- fsync
def test_the_file_is_fsynced_before_its_rename_and_each_checkpoint(reference):
    """No fsync at all in a whole run: a node crash could lose what the file said it held. Now
    the new file is fsynced before its rename and its directory after, each sample before the
    counts vouch for it, and each checkpoint before it is made active."""
    _, ref, calls = reference
    names = [c.name for c in calls]
    rename = names.index("rename")
    assert "fsync" in names[:rename] and names[rename + 1] == "fsync"
    assert names.count("fsync") >= 2 * N_SAMPLES
    with h5py.File(ref, "r") as f:
        active = f["tumbler/checkpoint/active"].id.get_offset()
    # between two writes of the active record after the rename, an fsync (the slot's data)
    writes = [k for k, c in enumerate(calls) if c.name == "pwrite64" and c.offset == active]
    writes = [k for k in writes if k > rename]
    assert len(writes) >= N_SAMPLES - 1
    for a, b in zip(writes, writes[1:], strict=False):
        assert "fsync" in names[a + 1 : b]
    # and none of the slot's writes between that fsync and the active record
    for b in writes:
        last_fsync = max(k for k in range(b) if names[k] == "fsync")
        sizes = {calls[k].size for k in range(last_fsync, b) if names[k] == "pwrite64"}
        assert all(size < 1000 for size in sizes), sizes  # metadata only, no state arrays
