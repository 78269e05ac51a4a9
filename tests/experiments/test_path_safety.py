"""Names beside an output: the XDMF sidecar, the lock file, the temporary files. Nothing but
the output itself is ever written, never through a symbolic link, never into a device or a
FIFO, and never a name ``tumbler info`` could not read back (issue 32, items 2 and 9)."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

import tumbler
from subprocess_env import subprocess_env
from tumbler import sweeps
from tumbler.io import locking, xdmf_path
from tumbler.io.locking import OutputLock, check_writable, lock_path, partial_path

from .conftest import small_config

ENV = subprocess_env()
TIMEOUT = 120  # s, for each subprocess (the runs below take a few seconds)


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tumbler.cli", *args], env=ENV,
                          capture_output=True, text=True, timeout=TIMEOUT)  # fmt: skip


def tiny_config(seed: int = 1):
    """~250 beads (f = 0.25), 0.02 s of settling and 0.02 s of run: 2 samples."""
    cfg = small_config(fill=0.25, seed=seed)
    cfg.run.duration = 0.02
    cfg.settle.max_time = 0.02
    return cfg


def tiny_run(path: Path, seed: int = 1) -> None:
    experiment = tumbler.from_config(tiny_config(seed), threads=1)
    experiment.settle()
    experiment.run(output=path, progress=False)


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def one_error_line(r: subprocess.CompletedProcess, code: int = 1) -> str:
    assert r.returncode == code, (r.returncode, r.stdout[-500:], r.stderr[-2000:])
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    return lines[0]


# --------------------------------------------------------------------------- the sidecar
def test_sidecar_names_are_distinct_for_distinct_outputs():
    """RUN.h5 keeps RUN.xdmf; any other name gets NAME.xdmf appended, so a.h5 and a.hdf5 no
    longer share a.xdmf (before: both a.xdmf)."""
    assert xdmf_path("d/a.h5") == Path("d/a.xdmf")
    assert xdmf_path("d/a.hdf5") == Path("d/a.hdf5.xdmf")
    assert xdmf_path("d/a.h5md") == Path("d/a.h5md.xdmf")
    assert xdmf_path("d/a") == Path("d/a.xdmf")  # the one shared name: refused when it clashes
    assert xdmf_path("d/a.b.h5") == Path("d/a.b.xdmf")


@pytest.mark.parametrize("name", ["out.xdmf", "x.h5.xdmf", "OUT.XDMF", "run.h5.lock"])
def test_run_refuses_an_output_named_like_its_own_sidecar(tmp_path, name):
    """``-o out.xdmf`` used to write the run and then replace it by its own sidecar, exit 0.
    Refused in one line before anything is written: no file, no lock left behind."""
    tiny_config().write_toml(tmp_path / "c.toml")
    r = cli("run", str(tmp_path / "c.toml"), "-o", str(tmp_path / name), "--no-progress")
    line = one_error_line(r)
    assert "the name of a file tumbler writes beside an output" in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]


def test_h5_and_hdf5_keep_their_own_sidecars_and_a_clash_is_refused(tmp_path):
    """a.h5 and a.hdf5 in one folder: each sidecar names its own file (before, a.hdf5's
    replaced a.h5's). ``a`` (no suffix) would need a.xdmf, a.h5's: refused before anything
    runs, naming a.h5, and a.xdmf is left byte for byte."""
    tiny_run(tmp_path / "a.h5")
    tiny_run(tmp_path / "a.hdf5")
    h5_side, hdf5_side = tmp_path / "a.xdmf", tmp_path / "a.hdf5.xdmf"
    assert ">a.h5:/" in h5_side.read_text() and ">a.hdf5:" not in h5_side.read_text()
    assert ">a.hdf5:/" in hdf5_side.read_text() and ">a.h5:" not in hdf5_side.read_text()
    before = digest(h5_side)
    with pytest.raises(FileExistsError, match=r"a\.xdmf is the XDMF sidecar of .*a\.h5"):
        check_writable(tmp_path / "a", force=True)
    tiny_config().write_toml(tmp_path / "c.toml")
    r = cli("run", str(tmp_path / "c.toml"), "-o", str(tmp_path / "a"), "--no-progress")
    assert "is the XDMF sidecar of" in one_error_line(r)
    assert digest(h5_side) == before and not (tmp_path / "a").exists()
    # a sidecar whose file is gone is a stale one of this name: it is replaced
    (tmp_path / "a.h5").unlink()
    check_writable(tmp_path / "a", force=True)


def test_a_file_at_the_sidecar_name_that_is_not_a_sidecar_is_kept(tmp_path):
    """r.xdmf written by the user is not overwritten by a run into r.h5."""
    (tmp_path / "r.xdmf").write_text("my own XDMF, not tumbler's\n")
    with pytest.raises(FileExistsError, match="not a tumbler sidecar"):
        check_writable(tmp_path / "r.h5")


# --------------------------------------------------------------------------- links, devices
def link_to_victim(tmp_path: Path, name: str) -> Path:
    victim = tmp_path / "victim.txt"
    victim.write_text("precious data\n")
    (tmp_path / name).symlink_to(victim)
    return victim


@pytest.mark.parametrize("name", ["o.h5.lock", "o.xdmf.tmp", ".o.h5.partial"])
def test_a_run_never_writes_through_a_link_beside_its_output(tmp_path, name):
    """A link planted at the lock file's name, the sidecar's temporary name or the HDF5
    temporary name: the run is refused in one line naming the link; the victim keeps its
    bytes (before: the lock truncated it, the sidecar overwrote it) and no output appears."""
    victim = link_to_victim(tmp_path, name)
    tiny_config().write_toml(tmp_path / "c.toml")
    r = cli("run", str(tmp_path / "c.toml"), "-o", str(tmp_path / "o.h5"), "--no-progress")
    line = one_error_line(r)
    assert name in line and "symbolic link" in line, line
    assert victim.read_text() == "precious data\n"
    assert not (tmp_path / "o.h5").exists() and (tmp_path / name).is_symlink()


def test_the_lock_and_replace_file_refuse_links_in_the_api(tmp_path):
    """The same through the Python API: OutputLock and replace_file (the sidecar, records,
    tables) raise OSError; the victim is untouched; a regular stale temporary file is
    replaced, and the written file is complete."""
    victim = link_to_victim(tmp_path, "x.h5.lock")
    with pytest.raises(OSError, match="symbolic link"):
        OutputLock(tmp_path / "x.h5")
    (tmp_path / "y.tmp").symlink_to(victim)
    with pytest.raises(OSError, match="symbolic link"):
        locking.replace_file(tmp_path / "y", "new", tmp=tmp_path / "y.tmp")
    assert victim.read_text() == "precious data\n" and not (tmp_path / "y").exists()
    (tmp_path / "z.tmp").write_text("left by a killed writer")
    locking.replace_file(tmp_path / "z", "whole", tmp=tmp_path / "z.tmp")
    assert (tmp_path / "z").read_text() == "whole" and not (tmp_path / "z.tmp").exists()
    assert lock_path(tmp_path / "x.h5").is_symlink()  # refused, not removed
    assert partial_path(tmp_path / "x.h5") == tmp_path / ".x.h5.partial"


def test_the_sweep_lock_never_follows_a_link(tmp_path):
    """DIR/.sweep.lock as a link to a victim: the sweep is refused; before, the victim was
    truncated and overwritten with the sweep's pid."""
    victim = link_to_victim(tmp_path, sweeps.LOCK)
    with pytest.raises(sweeps.SweepLockedError, match="symbolic link"):
        with sweeps._DirectoryLock(tmp_path):
            pass
    assert victim.read_text() == "precious data\n"


def test_force_never_replaces_a_fifo_or_a_device(tmp_path):
    """``-o FIFO --force`` and ``-o LINK-TO-/dev/null --force``: refused in one line before
    the fill (before: the run replaced the node after the whole run); both are as they
    were."""
    fifo = tmp_path / "pipe.h5"
    os.mkfifo(fifo)
    device = tmp_path / "null.h5"
    device.symlink_to(os.devnull)
    tiny_config().write_toml(tmp_path / "c.toml")
    for target in (fifo, device):
        r = cli("run", str(tmp_path / "c.toml"), "-o", str(target), "--no-progress", "--force")
        assert "not a regular file" in one_error_line(r)
    assert fifo.is_fifo() and device.is_symlink() and os.readlink(device) == os.devnull
    assert not xdmf_path(fifo).exists() and not lock_path(fifo).exists()


# --------------------------------------------------------------------------- names
def test_a_newline_in_a_name_is_refused_before_anything_runs(tmp_path):
    """An output path, a config name or a sweep name with a newline: each refused in one line
    (before: the run wrote a file whose stored config `tumbler info` could not parse)."""
    cfg = tiny_config()
    cfg.write_toml(tmp_path / "c.toml")
    r = cli("run", str(tmp_path / "c.toml"), "-o", str(tmp_path / "a\nb.h5"), "--no-progress")
    assert "newline" in one_error_line(r)
    text = (tmp_path / "c.toml").read_text().replace('name = "test"', 'name = "two\\nlines"')
    (tmp_path / "nl.toml").write_text(text)
    r = cli("run", str(tmp_path / "nl.toml"), "-o", str(tmp_path / "nl.h5"), "--no-progress")
    line = one_error_line(r, 2)
    assert line.startswith("tumbler: config error: ") and "newline" in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml", "nl.toml"]
    with pytest.raises(sweeps.SweepError, match="newline"):
        sweeps.parse_sweep({"name": "a\nb", "base": "quick"})
