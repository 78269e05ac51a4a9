"""``tumbler.open`` (a run file or a LAMMPS/LIGGGHTS dump as one in-memory ``Frames``), the
dump reader and ``tumbler analyze``: round trips through tumbler's own export, dumps in the
layouts LAMMPS and LIGGGHTS write (columns and rows in any order, another drum axis, scaled and
unwrapped coordinates, gzip), faults injected into dumps, and the command on a run file and on
its dump. A last test runs LAMMPS itself when it is installed."""

from __future__ import annotations

import dataclasses
import gzip
import io
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from analysis.synthetic_beds import make_bed

import tumbler
from subprocess_env import subprocess_env
from tumbler.analysis import free_surface, order_parameter
from tumbler.cli import main
from tumbler.io import HDF5Output, Trajectory, read_checkpoint
from tumbler.io.dump import drum_rotation, open_frames, read_drum_toml, read_lammps_dump
from tumbler.io.export import export
from tumbler.io.frames import Frames
from tumbler.recording import run
from tumbler.simulation import Simulation

from .conftest import small_config

ROOT = Path(__file__).resolve().parents[2]
R, L, RPM = 0.02, 0.008, 15.0  # the drum of small_config


@pytest.fixture(scope="module")
def run_file(tmp_path_factory) -> Path:
    """A short recorded run of the small test drum: 0.3 s, a frame every 0.02 s (16 frames of
    490 beads), about 4 s of CPU with its settling."""
    out = tmp_path_factory.mktemp("open") / "run.h5"
    experiment = tumbler.from_config(small_config(), threads=1)
    experiment.settle(max_time=0.2)
    experiment.run(0.3, sample_interval=0.02, output=out, progress=False)
    return out


@pytest.fixture(scope="module")
def dumps(run_file) -> dict[str, Path]:
    """The run exported as LAMMPS dumps, without and with ITEM: TIME."""
    plain, timed = run_file.with_suffix(".dump"), run_file.with_name("timed.dump")
    export(run_file, plain)
    export(run_file, timed, time=True)
    return {"plain": plain, "timed": timed}


def _dt(run_file: Path) -> float:
    return Frames.from_trajectory(run_file).dt


# --------------------------------------------------------------------------- run files
def test_a_run_file_opens_with_its_drum_frames_and_observables(run_file):
    """tumbler.open of a run file: the file's frames (as Trajectory reads them), its drum in SI
    (15 rpm = pi/2 rad/s), its recorded observables as a DataFrame, an xarray view with the
    same numbers, and a frame selection."""
    frames = tumbler.open(run_file)
    assert isinstance(frames, Frames) and frames.format == "tumbler"
    with Trajectory(run_file) as tr:
        assert frames.n_frames == tr.n_frames == 16
        for k in (0, 7, -1):
            assert np.array_equal(frames.position(k), tr.position(k))
            assert np.array_equal(frames.velocity(k), tr.velocity(k))
        assert np.array_equal(frames.times, tr.frame_times)
        assert np.array_equal(frames.radii, tr.radii) and np.array_equal(frames.species, tr.species)
        t_q, q = tr.observable("q")
    assert (frames.drum_radius, frames.drum_length, frames.periodic) == (R, L, True)
    assert frames.omega == pytest.approx(math.pi / 2, rel=1e-15)
    assert frames.status == "complete" and frames.dt > 0
    # the engine keeps z in [-L/2, L/2); the file counts the periods crossed
    assert np.all(np.abs(frames.positions[..., 2]) <= L / 2)
    assert np.array_equal(
        frames.unwrapped_positions()[..., 2], frames.positions[..., 2] + L * frames.images[..., 2]
    )
    table = frames.observables()
    assert list(table.index) == list(t_q) and np.array_equal(table["q"].to_numpy(), q)
    assert {"angle_of_repose", "kinetic_energy"} <= set(table.columns)
    ds = frames.to_xarray()
    assert dict(ds.sizes) == {"time": 16, "particle": 490, "xyz": 3}
    assert np.array_equal(ds.position.sel(particle=5, xyz="y").values, frames.positions[:, 5, 1])
    assert np.array_equal(ds.step.values, frames.steps) and ds.attrs["drum_radius"] == R
    even = tumbler.open(run_file, frames="::2")
    assert np.array_equal(even.times, frames.times[::2])
    assert np.array_equal(even.positions, frames.positions[::2])


# --------------------------------------------------------------------------- round trips
def test_the_export_reads_back_exactly(run_file, dumps):
    """tumbler's own LAMMPS export read back: every array as the run file holds it (17
    digits: bitwise), ids + 1, types - 1 = species; times from step x dt agree to round-off
    (the engine sums its dt), those of ITEM: TIME exactly; the box gives L and periodicity."""
    ref = Frames.from_trajectory(run_file)
    for name, path in dumps.items():
        dt = None if name == "timed" else ref.dt
        got = read_lammps_dump(path, drum_radius=R, rpm=RPM, dt=dt)
        assert got.format == "lammps-dump" and got.n_frames == 16
        for field in ("positions", "velocities", "angular_velocities", "images", "radii",
                      "species", "masses", "steps"):  # fmt: skip
            assert np.array_equal(getattr(got, field), getattr(ref, field)), field
        assert np.array_equal(got.ids, ref.ids + 1)
        assert (got.drum_length, got.periodic) == (L, True)
        assert got.omega == pytest.approx(ref.omega, rel=1e-15)
        if name == "timed":
            assert np.array_equal(got.times, ref.times)
        else:
            assert np.allclose(got.times, ref.times, rtol=1e-12, atol=0)


def _frames_of(text: str) -> list[tuple[list[str], list[str], np.ndarray]]:
    """(header lines, column names, rows as an array of strings) of each frame of a dump."""
    lines = text.splitlines()
    out, i = [], 0
    while i < len(lines):
        j = lines.index("ITEM: NUMBER OF ATOMS", i)
        n = int(lines[j + 1])
        k = next(m for m in range(j, len(lines)) if lines[m].startswith("ITEM: ATOMS"))
        rows = np.loadtxt(io.StringIO("\n".join(lines[k + 1 : k + 1 + n])), dtype=str, ndmin=2)
        out.append((lines[i:k], lines[k].split()[2:], rows))
        i = k + 1 + n
    return out


def _write_frames(path: Path, frames, opener=open) -> None:
    with opener(path, "wt") as fh:
        for head, columns, rows in frames:
            fh.write("\n".join([*head, "ITEM: ATOMS " + " ".join(columns)]) + "\n")
            np.savetxt(fh, rows, fmt="%s")


def test_permuted_columns_rows_extra_columns_and_gzip_read_the_same(run_file, dumps, tmp_path):
    """The export rewritten with its columns in another order per frame, its rows shuffled, a
    force column and a repeated ``type`` column added (as LIGGGHTS's examples dump), gzip'd:
    read the same, bitwise."""
    rng = np.random.default_rng(7)
    ref = read_lammps_dump(dumps["plain"], drum_radius=R, rpm=RPM, dt=_dt(run_file))
    shuffled = []
    for head, columns, rows in _frames_of(dumps["plain"].read_text()):
        columns = [*columns, "fx", "type"]
        rows = np.column_stack([rows, np.full(len(rows), "1.5e-3"), rows[:, 1]])
        order = rng.permutation(len(columns))
        shuffled.append(
            (head, [columns[c] for c in order], rows[rng.permutation(len(rows))][:, order])
        )
    target = tmp_path / "shuffled.dump.gz"
    _write_frames(target, shuffled, gzip.open)
    got = tumbler.open(target, drum_radius=R, rpm=RPM, dt=_dt(run_file))
    for field in ("times", "positions", "velocities", "angular_velocities", "images", "radii",
                  "species", "ids", "masses", "steps"):  # fmt: skip
        assert np.array_equal(getattr(got, field), getattr(ref, field)), field


# --------------------------------------------------------------------------- other layouts
def _dump_text(step, bounds, flags, columns: dict[str, np.ndarray], fmt="%.10g", head=()) -> str:
    """One frame of a dump as LAMMPS writes it; ``columns`` name -> (N,) values."""
    lines = [*head, "ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS",
             str(len(next(iter(columns.values())))), f"ITEM: BOX BOUNDS {flags}"]  # fmt: skip
    lines += [f"{lo!r} {hi!r}" for lo, hi in bounds]
    lines.append("ITEM: ATOMS " + " ".join(columns))
    buf = io.StringIO()
    np.savetxt(buf, np.column_stack(list(columns.values())), fmt=fmt)
    return "\n".join(lines) + "\n" + buf.getvalue()


def _bed(seed=3, filling=0.5, angle_deg=30.0):
    """A segregated synthetic bed in tumbler's frame (drum R = 3.5 cm, L = 2.5 cm, z centred),
    with random velocities and angular velocities, as known answers."""
    rng = np.random.default_rng(seed)
    pos, radii, small, _, _ = make_bed(rng, filling, angle_deg=angle_deg, kind="ideal", skin=True)
    pos[:, 2] -= 0.0125  # make_bed's z is in [0, L)
    return pos, radii, small, rng.normal(0, 0.1, pos.shape), rng.normal(0, 5.0, pos.shape)


def test_a_liggghts_dump_with_the_drum_along_x_and_gravity_along_minus_z(tmp_path):
    """A LIGGGHTS-style dump (``id type type x y z ix iy iz vx vy vz fx fy fz omegax omegay
    omegaz radius``, rows shuffled) of a known segregated bed whose drum axis is the dump's x,
    periodic in [0, L), gravity along -z, the large beads type 1 and the small type 2. Read
    with axis="x", gravity="-z" and the type map, it is the bed in tumbler's frame: positions,
    velocities, angular velocities and images to the 10 printed digits, small beads species 0,
    the free surface rising at +30 deg (a mirrored frame would give -30 deg) and q of the
    segregated bed (near 1) equal to the original's."""
    pos, radii, small, vel, spin = _bed()
    n, length = len(radii), 0.025
    # two frames; in the second every bead has moved 0.4 L along the axis, crossing the seam
    second = pos + [0.0, 0.0, 0.4 * length]
    expect_images = np.floor((second[:, 2] + length / 2) / length).astype(int)
    text = ""
    rng = np.random.default_rng(11)
    for step, p in ((0, pos), (1000, second)):
        order = rng.permutation(n)
        # dump (x, y, z) = drum (z + L/2, x, y): axis x, up +z; wrapped into the box [0, L)
        x_dump = p[:, 2] + length / 2
        image = np.floor(x_dump / length)
        cols = {"id": np.arange(1, n + 1), "type": np.where(small, 2, 1)}
        cols["type2"] = cols["type"]
        cols |= {"x": x_dump - image * length, "y": p[:, 0], "z": p[:, 1], "ix": image,
                 "iy": 0 * image, "iz": 0 * image, "vx": vel[:, 2], "vy": vel[:, 0],
                 "vz": vel[:, 1], "fx": 0 * image, "fy": 0 * image, "fz": 0 * image,
                 "omegax": spin[:, 2], "omegay": spin[:, 0], "omegaz": spin[:, 1],
                 "radius": radii}  # fmt: skip
        block = _dump_text(step, [(0.0, length), (-0.04, 0.04), (-0.04, 0.04)], "pp ff ff",
                           {k: v[order] for k, v in cols.items()})  # fmt: skip
        text += block.replace(" type2 ", " type ")
    path = tmp_path / "drum.liggghts"
    path.write_text(text)
    got = read_lammps_dump(
        path, drum_radius=0.035, axis="x", gravity="-z", rpm=10.0, dt=1e-5, type_map={1: 1, 2: 0}
    )
    wrapped = second.copy()
    wrapped[:, 2] -= expect_images * length
    # 10 digits of a coordinate up to L = 2.5 cm along the dump's x: 5e-12 m
    assert np.allclose(got.positions, [pos, wrapped], rtol=1e-9, atol=1e-11)
    assert np.array_equal(got.images[1, :, 2], expect_images) and np.any(expect_images == 1)
    assert not np.any(got.images[0]) and not np.any(got.images[1, :, :2])
    assert np.allclose(got.velocities, [vel, vel], rtol=1e-9, atol=1e-12)
    assert np.allclose(got.angular_velocities, [spin, spin], rtol=1e-9, atol=1e-12)
    assert np.array_equal(got.species == 0, small) and np.array_equal(got.ids, np.arange(1, n + 1))
    assert got.drum_length == length and got.omega == pytest.approx(10 * math.pi / 30)
    assert np.allclose(got.times, [0.0, 0.01], rtol=1e-15)
    angle = free_surface(got.position(0), got.radii, 0.035).angle_deg
    assert angle == pytest.approx(free_surface(pos, radii, 0.035).angle_deg, abs=1e-6)
    assert 28.0 < angle < 32.0
    q = order_parameter(got.position(1), got.radii, 0.035, small=got.species == 0)
    assert q == pytest.approx(order_parameter(pos, radii, 0.035, small=small), abs=1e-9)
    assert q > 0.8


def test_the_drum_rotation_is_proper():
    """The rotation into tumbler's frame for each axis and gravity: det +1, e_z along the
    axis, e_y against gravity; an axis along y needs gravity, and gravity along the axis is
    refused."""
    for axis, gravity, e_x in (("z", None, (1, 0, 0)), ("x", "-z", (0, 1, 0)),
                               ("y", "-x", (0, 0, 1)), ("-z", "-y", (-1, 0, 0))):  # fmt: skip
        rot = drum_rotation(axis, gravity)
        assert np.linalg.det(rot) == pytest.approx(1.0)
        assert np.array_equal(rot[0], e_x)
    with pytest.raises(ValueError, match="axis is along y"):
        drum_rotation("y")
    with pytest.raises(ValueError, match="perpendicular"):
        drum_rotation("x", "-x")
    for bad in ("w", "xy", "", "+-x"):
        with pytest.raises(ValueError, match="axis must be one of"):
            drum_rotation(bad)


def test_scaled_unwrapped_coordinates_diameters_time_and_several_files(tmp_path):
    """Three LAMMPS layouts of one bed: ``dump atom``'s scaled ``xs ys zs`` (no radius: one
    ``bead_radius``... here per type), ``xu yu zu diameter`` unwrapped across the seam (the
    images follow from the box), and ITEM: UNITS / ITEM: TIME headers (the times are TIME's),
    as one file per step given in any order (LIGGGHTS's habit); a frame repeated at the same
    step (where a second ``run`` starts) is read once."""
    pos, radii, small, _, _ = _bed(seed=5)
    n, length = len(radii), 0.025
    types = np.where(small, 1, 2)
    box = [(-0.035, 0.035), (-0.04, 0.036), (0.0, length)]  # z from 0 to L: centre at L/2
    lo, hi = np.array(box).T
    dump_pos = pos + [0.0, 0.0, length / 2]
    scaled = {
        "id": np.arange(1, n + 1),
        "type": types,
        **{a: (dump_pos[:, k] - lo[k]) / (hi[k] - lo[k]) for k, a in enumerate(("xs", "ys", "zs"))},
    }
    path = tmp_path / "atom.dump"
    text = _dump_text(0, box, "ff ff pp", scaled, fmt="%.15g")
    path.write_text(text + text)  # the same step twice: read once
    got = read_lammps_dump(path, drum_radius=0.035, dt=1e-5, bead_radius={1: 1.0e-3, 2: 1.5e-3})
    assert got.n_frames == 1 and got.images is None
    assert np.allclose(got.positions[0], pos, rtol=0, atol=1e-14)
    assert np.array_equal(got.radii, radii) and np.array_equal(got.species == 0, small)

    # unwrapped: frame 2 moved by 1.3 L along z (one seam or two crossed)
    shift = 1.3 * length
    files = []
    for step, time, dz in ((2000, 0.5, shift), (1000, 0.25, 0.0)):
        cols = {"id": np.arange(1, n + 1), "type": types, "xu": dump_pos[:, 0],
                "yu": dump_pos[:, 1], "zu": dump_pos[:, 2] + dz, "diameter": 2 * radii}  # fmt: skip
        files.append(tmp_path / f"dump.{step}")
        head = ("ITEM: UNITS", "si", "ITEM: TIME", repr(time))
        files[-1].write_text(_dump_text(step, box, "ff ff pp", cols, fmt="%.15g", head=head))
    got = tumbler.open(files, drum_radius=0.035)
    assert list(got.steps) == [1000, 2000] and list(got.times) == [0.25, 0.5]
    moved = pos[:, 2] + shift
    images = np.floor((moved + length / 2) / length).astype(int)
    assert set(np.unique(images)) == {1, 2}
    assert np.array_equal(got.images[1, :, 2], images) and not np.any(got.images[0])
    assert np.allclose(got.positions[1, :, 2], moved - images * length, rtol=0, atol=1e-14)
    assert np.allclose(got.unwrapped_positions()[1, :, 2], moved, rtol=0, atol=1e-14)
    assert np.array_equal(got.radii, radii)


# --------------------------------------------------------------------------- faults
def _small_dump(frames=2, n=3, columns="id type x y z radius") -> str:
    """A tiny valid dump: n beads near the bottom of the 2 cm drum (n: a count, or one per
    frame), ``frames`` frames."""
    text = ""
    for k, count in enumerate(np.broadcast_to(n, frames)):
        cols = {"id": np.arange(1, count + 1), "type": np.ones(count),
                "x": 1e-3 * np.arange(count), "y": np.full(count, -0.015),
                "z": np.zeros(count), "radius": np.full(count, 1e-3),
                "vx": np.zeros(count)}  # fmt: skip
        cols = {c: cols[c] for c in columns.split()}
        text += _dump_text(100 * k, [(-R, R), (-R, R), (-L / 2, L / 2)], "ff ff pp", cols)
    return text


# Each fault, what read_lammps_dump must say. The valid dump: 2 frames of 3 beads, 9 header
# lines each: frame 1's rows are lines 10-12, frame 2's header lines 13-21, rows 22-24.
FAULTS = {
    "truncated rows": (lambda t: "\n".join(t.splitlines()[:-2]) + "\n",
                       r"is truncated: the frame whose atoms start at line 22 announces 3 atoms, "
                       r"the file ends after 1"),
    "truncated header": (lambda t: "\n".join(t.splitlines()[:17]) + "\n",
                         r"is truncated: it ends where the box bounds should follow"),
    "cut in a row": (lambda t: t[: t.rindex(" ")] + "\n",
                     r"line 24: 5 values, the ITEM: ATOMS header names 6 columns \(the file may "
                     r"be truncated\)"),
    "non-numeric": (lambda t: t.replace("-0.015", "abc", 4),
                    r"line 10: 'abc' is not a number \(column 4\)"),
    "non-numeric header": (lambda t: t.replace("NUMBER OF ATOMS\n3", "NUMBER OF ATOMS\nthree", 1),
                           r"line 4: the number of atoms must be an integer, got 'three'"),
    "missing type": (lambda t: t.replace("ATOMS id type", "ATOMS id kind"),
                     r"no 'type' column"),
    "missing z": (lambda t: t.replace(" z radius", " q radius"),
                  r"no z coordinate \(a column z, zu, zs or zsu\)"),
    "changing atom count": (lambda t: _small_dump(n=(3, 2)),
                            r"2 atoms, the first frame .* 3: the atom count changes between "
                            r"frames"),
    "duplicate id": (lambda t: t.replace("\n3 1 ", "\n2 1 "), r"atom id 2 appears twice"),
    "not a dump": (lambda t: "x y z\n1 2 3\n", r"line 1: expected an 'ITEM:' line, got 'x y z' "
                   r"\(is it a LAMMPS text dump\?\)"),
    "triclinic": (lambda t: t.replace("BOX BOUNDS ff ff pp", "BOX BOUNDS xy xz yz ff ff pp"),
                  r"a triclinic box"),
    "nan position": (lambda t: t.replace("-0.015", "nan", 1), r"atom 1 has a non-finite position"),
}  # fmt: skip


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_a_faulty_dump_is_refused_with_a_clear_error(fault, tmp_path):
    inject, message = FAULTS[fault]
    path = tmp_path / "bad.dump"
    path.write_text(inject(_small_dump()))
    with pytest.raises(ValueError, match=message):
        read_lammps_dump(path, drum_radius=R, dt=1e-5)


def test_a_truncated_gzip_and_missing_arguments_are_refused(tmp_path):
    path = tmp_path / "cut.dump.gz"
    path.write_bytes(gzip.compress(_small_dump(frames=3).encode())[:-30])
    with pytest.raises(ValueError, match="is truncated"):
        read_lammps_dump(path, drum_radius=R, dt=1e-5)
    good = tmp_path / "good.dump"
    good.write_text(_small_dump())
    with pytest.raises(ValueError, match="no ITEM: TIME: give dt"):
        read_lammps_dump(good, drum_radius=R)
    with pytest.raises(ValueError, match="outside the drum of radius 0.01 m: check drum_radius"):
        read_lammps_dump(good, drum_radius=0.01, dt=1e-5)
    with pytest.raises(ValueError, match="periodic along the axis with length 0.008"):
        read_lammps_dump(good, drum_radius=R, dt=1e-5, drum_length=0.01)
    with pytest.raises(ValueError, match=r"atom type\(s\) \[1\] are not in type_map"):
        read_lammps_dump(good, drum_radius=R, dt=1e-5, type_map={2: 0})
    with pytest.raises(ValueError, match="bead_radius is for dumps without one"):
        read_lammps_dump(good, drum_radius=R, dt=1e-5, bead_radius=1e-3)
    bare = tmp_path / "bare.dump"
    bare.write_text(_small_dump(columns="id type x y z"))
    with pytest.raises(ValueError, match="no radius or diameter column: give bead_radius"):
        read_lammps_dump(bare, drum_radius=R, dt=1e-5)
    partial = tmp_path / "partial.dump"
    partial.write_text(_small_dump(columns="id type x y z radius vx"))
    with pytest.raises(ValueError, match="a velocity needs the columns vx vy vz; vy vz missing"):
        read_lammps_dump(partial, drum_radius=R, dt=1e-5)
    with pytest.raises(ValueError, match="a dump does not record its drum"):
        open_frames(good, dt=1e-5)


def test_drum_toml_files(tmp_path, run_file):
    """The drum of a dump from a small TOML (types table included), from a tumbler config's
    [drum] (D -> R), unknown keys refused; drum arguments refused for a run file."""
    toml = tmp_path / "drum.toml"
    toml.write_text('radius = 0.02\nrpm = 15\ndt = 1e-5\naxis = "z"\n[type_map]\n1 = 1\n2 = 0\n')
    assert read_drum_toml(toml) == {"drum_radius": 0.02, "rpm": 15, "dt": 1e-5, "axis": "z",
                                    "type_map": {1: 1, 2: 0}}  # fmt: skip
    config = tmp_path / "config.toml"
    small_config().write_toml(config)
    assert read_drum_toml(config) == {"drum_radius": 0.02, "drum_length": 0.008, "rpm": 15.0}
    (tmp_path / "bad.toml").write_text("radius = 0.02\nwidth = 3\n")
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['width'\]"):
        read_drum_toml(tmp_path / "bad.toml")
    with pytest.raises(ValueError, match="tumbler run file: it records its drum.*drum_radius"):
        tumbler.open(run_file, drum_radius=0.02)


# --------------------------------------------------------------------------- tumbler analyze
def _analyze(*args) -> int:
    return main(["analyze", *map(str, args)])


def test_analyze_gives_the_same_for_a_run_file_and_its_dump(run_file, dumps, tmp_path, capsys):
    """``tumbler analyze`` on the run file and on its dump exports (the drum as options for the
    plain dump, as a TOML for the one with ITEM: TIME): the same q(t), angle and mixing indices
    per frame (17 digits: equal to round-off), and so the same angle of repose and layer; the
    same fit with the times of ITEM: TIME, and within a thousandth of its standard errors with
    times step x dt (they differ from the engine's summed times by 1e-14, which moves the
    least-squares solution within the solver's tolerance). q(t) and the angle per frame are
    the q and angle the run recorded (the same functions on the same frames); the tables and
    the PNG are written."""
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    assert _analyze(run_file, "-o", a) == 0
    printed = capsys.readouterr().out
    assert "saturation fit q_inf = " in printed and "angle of repose: " in printed
    dt = _dt(run_file)
    assert _analyze(dumps["plain"], "--radius", R, "--rpm", RPM, "--dt", repr(dt), "-o", b) == 0
    toml = tmp_path / "drum.toml"
    toml.write_text(f"radius = {R}\nrpm = {RPM}\ndt = {dt!r}\n")
    assert _analyze(dumps["timed"], "--drum", toml, "-o", c) == 0
    capsys.readouterr()
    summary = {d: pd.read_csv(d / "summary.csv").iloc[0] for d in (a, b, c)}
    table = {d: pd.read_csv(d / "frames.csv") for d in (a, b, c)}
    for d in (b, c):
        for column in ("angle_of_repose", "layer_depth", "q_final", "q_random_start"):
            assert summary[d][column] == pytest.approx(summary[a][column], rel=1e-12), column
        for column in ("q", "angle_deg", "lacey", "entropy", "radial_segregation"):
            assert np.allclose(table[d][column], table[a][column], rtol=1e-12, atol=1e-15)
    for column in ("q_inf", "t_c"):
        assert summary[c][column] == pytest.approx(summary[a][column], rel=1e-12), column
        # times step x dt: the fit moves within the solver's tolerance, far inside its errors
        # (where it has one: 0.3 s is no saturation, and t_c may end at the solver's bound
        # with no error to compare with, as it does with the own-spin law)
        error = summary[a][f"{column}_err"]
        if column == "q_inf" or error > 0:
            assert abs(summary[b][column] - summary[a][column]) < 1e-3 * error, column
    assert np.isfinite(summary[a]["q_inf"]) and np.isfinite(summary[a]["layer_depth"])
    assert 0.0 < summary[a]["angle_of_repose"] < 40.0
    with Trajectory(run_file) as tr:
        assert np.allclose(table[a]["q"], tr.observable("q")[1], rtol=1e-12, atol=1e-15)
        assert np.allclose(
            table[a]["angle_deg"], tr.observable("angle_of_repose")[1], rtol=1e-12, atol=1e-12
        )
    assert (a / "q.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_analyze_refuses_to_overwrite_and_a_missing_parent(run_file, dumps, tmp_path, capsys):
    """Existing tables without --force, a missing OUTDIR parent, drum options for a run file
    and a dump without its drum: exit 1 with one line; --force replaces."""
    out = tmp_path / "out"
    assert _analyze(run_file, "-o", out) == 0
    capsys.readouterr()
    for args, message in (
        ((run_file, "-o", out), "exist(s): use --force"),
        ((run_file, "-o", tmp_path / "no" / "out"), "does not exist"),
        ((run_file, "--radius", R), "apply to dumps only"),
        ((dumps["plain"], "--dt", "1e-5"), "does not record its drum"),
        ((dumps["plain"], "--radius", R, "--dt", "1e-5", "--type-map", "1:0"), "--type-map"),
    ):
        assert _analyze(*args) == 1
        err = capsys.readouterr().err
        assert err.startswith("tumbler: error: ") and message in err and err.count("\n") == 1
    assert _analyze(run_file, "-o", out, "--force") == 0
    # the installed command: exit code and one line, no traceback
    command = [sys.executable, "-m", "tumbler", "analyze", str(dumps["plain"])]
    r = subprocess.run(command, env=subprocess_env(), capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines() == [
        f"tumbler: error: {dumps['plain']}: a dump does not record its drum: give drum_radius "
        "(tumbler analyze --radius) or a drum TOML with radius"
    ]


# --------------------------------------------------------------------------- LAMMPS itself
LAMMPS = next((shutil.which(n) for n in ("lmp", "lmp_serial", "lammps") if shutil.which(n)), None)
LAMMPS_STEPS, LAMMPS_EVERY = 3000, 1000


@pytest.mark.skipif(
    LAMMPS is None,
    reason="no LAMMPS (lmp, lmp_serial, lammps) on PATH; Debian: apt-get install lammps",
)
def test_lammps_turns_the_same_drum_and_its_dump_reads_like_tumbler(run_file, tmp_path):
    """LAMMPS (benchmarks/peers/decks.py's deck: the parameter matching of its README, no
    rolling resistance) and tumbler continue the run file's last checkpoint for 3000 steps
    (0.06 s, 1/70 of a revolution), tumbler without rolling resistance too; LAMMPS's dump
    (``id type radius x y z vx vy vz``) read with tumbler.open.

    Loose agreement, because the codes differ (wall model, force order) and granular flow is
    chaotic: the same beads (ids, count, species); every bead inside the drum (its surface at
    most 0.1 small radius beyond the wall: soft springs at k_n = 200 N/m overlap by about
    0.03 mm under the bed's weight); the beads where tumbler put them, the median distance
    below half the median distance tumbler's beads travel in these steps (0.9 mm: the wall
    carries the bed round, 1.9 mm at the rim; a dump read with a wrong axis, sense of rotation
    or id order, or a bed that did not turn, is off by that distance or twice it); and q of the
    last frames within the largest change of q between two consecutive frames of the run
    (0.04 over 0.02 s: q's own noise from frame to frame, since q of a mixed bed is a sum of
    positive parts of counting noise)."""
    sys.path.insert(0, str(ROOT / "benchmarks" / "peers"))
    from decks import lammps_deck, write_data

    state, options = read_checkpoint(run_file)
    contact = dataclasses.replace(options.pop("contact"), rolling_r0=0.0)
    order = np.argsort(state.ids)  # rows -> particle ids, the dump's ids - 1
    volumes = 4.0 / 3.0 * math.pi * state.radii[order] ** 3
    write_data(tmp_path / "bed.data", state.positions[order], state.radii[order],
               state.species[order], state.masses[order] / volumes, state.velocities[order],
               state.angular_velocities[order], R, L)  # fmt: skip
    cfg = small_config()
    omega = RPM * 2 * math.pi / 60
    deck = lammps_deck("bed.data", contact.k_n, state.dt, omega, R, cfg.mixture.r_small,
                       cfg.mixture.r_large, cfg.mixture.density, contact.e_pp, contact.e_pw,
                       contact.mu, contact.mu_wall, [LAMMPS_STEPS],
                       dump=("drum.dump", LAMMPS_EVERY), thermo=LAMMPS_EVERY)  # fmt: skip
    (tmp_path / "in.drum").write_text(deck)
    r = subprocess.run([LAMMPS, "-in", "in.drum", "-log", "log.lammps"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=600)  # fmt: skip
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    theirs = tumbler.open(tmp_path / "drum.dump", drum_radius=R, rpm=RPM, dt=state.dt)

    sim = Simulation.from_state(state, contact=contact, **options)
    run(sim, LAMMPS_STEPS * state.dt, sample_interval=LAMMPS_EVERY * state.dt,
        output=HDF5Output(tmp_path / "tumbler.h5"), progress=False)  # fmt: skip
    ours = tumbler.open(tmp_path / "tumbler.h5")

    assert theirs.n_frames == ours.n_frames == LAMMPS_STEPS // LAMMPS_EVERY + 1
    assert np.array_equal(theirs.ids, ours.ids + 1) and np.array_equal(theirs.species, ours.species)
    assert np.allclose(theirs.times, ours.times - ours.times[0], rtol=1e-9, atol=1e-12)
    r_small = cfg.mixture.r_small
    rim = np.hypot(theirs.positions[..., 0], theirs.positions[..., 1]) + theirs.radii
    assert float(rim.max()) <= R + 0.1 * r_small

    def distance(a, b):
        d = a - b
        d[:, 2] -= L * np.round(d[:, 2] / L)  # the same bead across the seam
        return float(np.median(np.linalg.norm(d, axis=1)))

    travelled = distance(ours.position(-1), ours.position(0))
    assert travelled > 0.5 * r_small  # the bed turned
    assert distance(theirs.position(-1), ours.position(-1)) < 0.5 * travelled
    q = [order_parameter(f.position(-1), f.radii, R, small=f.species == 0) for f in (theirs, ours)]
    with Trajectory(run_file) as tr:
        jump = float(np.abs(np.diff(tr.observable("q")[1])).max())
    assert abs(q[0] - q[1]) <= jump, (q, jump)
