"""Beads read from a coordinates file: a bed settled elsewhere, or another code's input (the
community drum benchmark's ``PartCoordinates.txt``). One row per bead, its radius and centre in
the file's frame, turned into tumbler's (the drum's axis along z, gravity along -y), checked
against the drum and added to a Simulation. Units: SI.

The file's frame is named by two of its axes: ``axis``, the one along the drum's axis (it
becomes z), and ``up``, the one gravity points against (it becomes y); x = y x z keeps the frame
right-handed. A rotation given in the file's frame, an angular velocity w along ``axis``, is
``w`` rad/s about tumbler's z (a Drum's rpm = 60 w / (2 pi)).

A config fills its drum from such a file (``[fill] from_file``): :func:`load_bed` reads it,
gives each bead the species of the mixture its radius belongs to (or the file's ``species``
column, checked against the same radii), checks it against the drum, and caches the result
for the config's repeated validations; :func:`relax` lets a bed that was compressed in another
geometry (or by softer contacts) expand before it settles.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from tumbler import validation as check

#: The columns a coordinates file may have; ``radius``, ``x``, ``y`` and ``z`` are required,
#: ``species`` (integer labels) optional, anything else is named ``skip``.
COLUMNS = ("radius", "x", "y", "z", "species", "skip")
#: The columns of a file without a header naming them: radius, then the centre.
DEFAULT_COLUMNS = ("radius", "x", "y", "z")
#: The names of the file's axes (``axis``, ``up``): a letter, with a sign allowed.
AXES = ("x", "y", "z", "-x", "-y", "-z")
_UNIT = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}


@dataclass
class Coordinates:
    """Beads read by :func:`read_coordinates`, in tumbler's frame.

    Attributes:
        positions: (N, 3) centres [m]. radii: (N,) [m].
        species: (N,) int32 labels: the file's ``species`` column, or by radius (0 for the
            smallest radius, 1 for the next, ...).
        path: the file. rows: (N,) the 1-based line of each bead in the file (for messages).
    """

    positions: np.ndarray
    radii: np.ndarray
    species: np.ndarray
    path: Path
    rows: np.ndarray


def _direction(name: str, what: str) -> np.ndarray:
    sign, letter = (-1.0, name[1:]) if name.startswith("-") else (1.0, name)
    if letter not in _UNIT:
        raise ValueError(f"{what} must be one of x, y, z (or -x, -y, -z), got {name!r}")
    return sign * _UNIT[letter]


def frame_rotation(axis: str = "z", up: str = "y") -> np.ndarray:
    """The 3x3 rotation taking a file's coordinates to tumbler's: rows x', y', z' with z' the
    file's ``axis``, y' its ``up`` and x' = y' x z'."""
    z, y = _direction(axis, "axis"), _direction(up, "up")
    if abs(float(z @ y)) > 0.5:
        raise ValueError(f"axis {axis!r} and up {up!r} must be different axes")
    return np.stack([np.cross(y, z), y, z])


def check_columns(columns: Sequence[str]) -> None:
    """ValueError unless ``columns`` names each of radius, x, y, z once, species at most once,
    and nothing but :data:`COLUMNS`."""
    columns = tuple(columns)
    unknown = [c for c in columns if c not in COLUMNS]
    missing = [c for c in DEFAULT_COLUMNS if c not in columns]
    named = [c for c in columns if c != "skip"]
    if unknown or missing or len(set(named)) != len(named):
        raise ValueError(
            f"columns {list(columns)!r}: each of radius, x, y, z once (and "
            f"optionally species; 'skip' for any other), got unknown {unknown}, "
            f"missing {missing}"
        )


def read_table(path: Path, header: int) -> np.ndarray:
    """A whitespace-separated table of numbers, (rows, columns), after ``header`` lines;
    ValueError naming the file for anything else (coordinates and mesh files alike)."""
    try:
        return np.loadtxt(path, skiprows=header, ndmin=2)
    except ValueError as err:
        raise ValueError(
            f"{path}: not a table of numbers after {header} header line(s): {err}"
        ) from None


def read_coordinates(
    path: str | Path,
    columns: tuple[str, ...] = ("radius", "x", "y", "z"),
    axis: str = "z",
    up: str = "y",
    header: int = 1,
) -> Coordinates:
    """The beads of a whitespace-separated text file, ``header`` lines skipped.

    Args:
        path: the file.
        columns: the name of each column (:data:`COLUMNS`), in the file's order.
        axis, up: the file's axes along the drum's axis and against gravity (module
            docstring); the Dosta et al. drum: ``axis="y", up="z"``.
        header: lines before the first bead.

    ValueError naming the line for a row that is not numbers, a radius that is not positive and
    finite, a species that is not an integer; FileNotFoundError for a missing file.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such coordinates file")
    check_columns(columns)
    rotation = frame_rotation(axis, up)
    table = read_table(path, header)
    if table.shape[0] == 0:
        raise ValueError(f"{path}: no bead after {header} header line(s)")
    if table.shape[1] != len(columns):
        raise ValueError(
            f"{path}: {table.shape[1]} columns, but {len(columns)} are named ({', '.join(columns)})"
        )
    col = {name: table[:, k] for k, name in enumerate(columns) if name != "skip"}
    rows = np.arange(table.shape[0]) + header + 1
    radii = col["radius"]
    bad = np.flatnonzero(~(np.isfinite(radii) & (radii > 0)))
    if bad.size:
        raise ValueError(
            f"{path}, line {rows[bad[0]]}: radius {float(radii[bad[0]])!r} is not a "
            "finite length > 0 [m]"
        )
    xyz = np.column_stack([col["x"], col["y"], col["z"]])
    bad = np.flatnonzero(~np.isfinite(xyz).all(axis=1))
    if bad.size:
        raise ValueError(f"{path}, line {rows[bad[0]]}: a coordinate is not finite")
    if "species" in col:
        s = col["species"]
        bad = np.flatnonzero(s != np.round(s))
        if bad.size:
            raise ValueError(
                f"{path}, line {rows[bad[0]]}: species {float(s[bad[0]])!r} is not an integer label"
            )
        species = s.astype(np.int32)
    else:  # by radius: the k-th smallest radius is species k
        species = np.unique(radii, return_inverse=True)[1].astype(np.int32)
    return Coordinates(xyz @ rotation.T, radii.copy(), species, path, rows)


@dataclass
class DrumCheck:
    """What :func:`check_in_drum` measured: the largest overlap of a bead with the cylinder
    or an end wall, and of two beads, each as a fraction of the (smaller) bead's radius, and
    how many beads press into a wall and how many pairs overlap at all (a settled bed's
    contacts all overlap a little)."""

    wall_overlap: float
    pair_overlap: float
    n_beads: int
    n_wall_overlaps: int = 0
    n_pair_overlaps: int = 0

    def __str__(self) -> str:
        return (
            f"{self.n_beads} beads; pairs overlap by at most {self.pair_overlap * 100:.3g} % "
            f"of the smaller radius ({self.n_pair_overlaps} pairs overlap), the walls by "
            f"{self.wall_overlap * 100:.3g} % of a radius ({self.n_wall_overlaps} "
            "beads)"
        )


@dataclass(frozen=True)
class _Overlaps:
    wall: np.ndarray  # (N,) each bead's overlap with the walls / its radius (< 0: clear)
    pairs: np.ndarray  # (P, 2) the pairs of beads within 2 r_max
    pair: np.ndarray  # (P,) their overlap / the smaller radius (< 0: apart)


def _overlaps(
    x: np.ndarray, r: np.ndarray, diameter: float, length: float, end_walls: bool
) -> _Overlaps:
    radius = 0.5 * diameter
    wall = (np.hypot(x[:, 0], x[:, 1]) + r - radius) / r
    if end_walls:
        wall = np.maximum(wall, (np.abs(x[:, 2]) + r - 0.5 * length) / r)
    points = np.array(x, dtype=float)
    box = None
    if not end_walls:  # periodic: z in [0, L)
        points[:, 2] = np.mod(points[:, 2], length)
        points[:, 0:2] += 2 * radius  # cKDTree's box needs coordinates in [0, box)
        # a bead beyond the drum (refused by the caller) must not fall out of the box
        points[:, 0:2] = np.clip(points[:, 0:2], 0.0, np.nextafter(4 * radius, 0.0))
        box = [4 * radius, 4 * radius, length]
    tree = cKDTree(points, boxsize=box)
    pairs = tree.query_pairs(2.0 * float(r.max()), output_type="ndarray").reshape(-1, 2)
    fraction = np.empty(0)
    if len(pairs):
        d = points[pairs[:, 0]] - points[pairs[:, 1]]
        if box is not None:
            d[:, 2] -= length * np.round(d[:, 2] / length)
        overlap = r[pairs[:, 0]] + r[pairs[:, 1]] - np.linalg.norm(d, axis=1)
        fraction = overlap / np.minimum(r[pairs[:, 0]], r[pairs[:, 1]])
    return _Overlaps(wall, pairs, fraction)


def _report(o: _Overlaps, wall: float, pair: float) -> DrumCheck:
    n_wall, n_pair = int(np.count_nonzero(o.wall > 0)), int(np.count_nonzero(o.pair > 0))
    return DrumCheck(wall, pair, len(o.wall), n_wall, n_pair)


def measure_overlaps(
    positions: np.ndarray, radii: np.ndarray, diameter: float, length: float, end_walls: bool
) -> DrumCheck:
    """The overlaps of beads (N, 3) [m] with radii (N,) [m] in a drum (a :class:`DrumCheck`),
    without refusing any: a bed in an engine, before and after :func:`relax`."""
    x, r = np.asarray(positions, dtype=float), np.asarray(radii, dtype=float)
    o = _overlaps(x, r, diameter, length, end_walls)
    return _report(
        o, max(0.0, float(o.wall.max(initial=0.0))), max(0.0, float(o.pair.max(initial=0.0)))
    )


def check_in_drum(
    beads: Coordinates,
    diameter: float,
    length: float,
    end_walls: bool,
    max_overlap_fraction: float = 0.25,
) -> DrumCheck:
    """ValueError naming the file's line of the first bead that lies outside the drum by more
    than ``max_overlap_fraction`` of its radius (the engine's limit) and, with end walls,
    beyond them; a periodic axis takes z modulo the length. Returns the overlaps it found,
    for a report (two beads overlapping more than the limit are refused too)."""
    r = beads.radii
    o = _overlaps(beads.positions, r, diameter, length, end_walls)
    worst = int(np.argmax(o.wall))
    if o.wall[worst] > max_overlap_fraction:
        raise ValueError(
            f"{beads.path}, line {beads.rows[worst]}: the bead (radius {r[worst]:g} m) lies "
            f"{o.wall[worst] * 100:.3g} % of its radius beyond the drum (D = {diameter:g} m, "
            f"L = {length:g} m{', end walls' if end_walls else ''}); at most "
            f"{max_overlap_fraction * 100:g} % is allowed"
        )
    pair = 0.0
    if len(o.pairs):
        k = int(np.argmax(o.pair))
        pair = max(0.0, float(o.pair[k]))
        if pair > max_overlap_fraction:
            i, j = o.pairs[k]
            n = int(np.count_nonzero(o.pair > max_overlap_fraction))
            raise ValueError(
                f"{beads.path}, lines {beads.rows[i]} and {beads.rows[j]}: two "
                f"beads overlap by {pair * 100:.3g} % of the smaller radius; at "
                f"most {max_overlap_fraction * 100:g} % is allowed ({n} pair(s) "
                "overlap more)"
            )
    return _report(o, max(0.0, float(o.wall[worst])), pair)


# --------------------------------------------------------------------------- species
def _range_text(low: float, high: float) -> str:
    return f"{low:g} m" if low == high else f"{low:g} .. {high:g} m"


def species_by_radius(
    beads: Coordinates,
    radii: Sequence[tuple[float, float]],
    tolerance: float = 1e-3,
    names: Sequence[str] | None = None,
) -> np.ndarray:
    """The species label of each bead from its radius: label k for a radius within
    ``radii[k]`` = (smallest, largest) [m] widened by the relative ``tolerance`` (r_low (1 -
    tol) <= r <= r_high (1 + tol)). ValueError naming the file's line of the first bead whose
    radius fits no species, or fits two (the species' radii overlap within the tolerance).
    ``names``: the species in messages (default "species k")."""
    r = beads.radii
    names = [f"species {k}" for k in range(len(radii))] if names is None else list(names)
    fits = np.stack([(r >= lo * (1 - tolerance)) & (r <= hi * (1 + tolerance)) for lo, hi in radii])
    known = ", ".join(
        f"{n} {_range_text(lo, hi)}" for n, (lo, hi) in zip(names, radii, strict=True)
    )
    within = f"within {tolerance * 100:.3g} %"
    none = np.flatnonzero(~fits.any(axis=0))
    if none.size:
        k = none[0]
        raise ValueError(
            f"{beads.path}, line {beads.rows[k]}: radius {r[k]:g} m is none of the "
            f"mixture's ({known}, {within}; {none.size} bead(s) of "
            f"{len(r)} fit none)"
        )
    both = np.flatnonzero(fits.sum(axis=0) > 1)
    if both.size:
        k = both[0]
        raise ValueError(
            f"{beads.path}, line {beads.rows[k]}: radius {r[k]:g} m fits more than "
            f"one species ({known}, {within}): their radii must be told "
            "apart"
        )
    return np.argmax(fits, axis=0).astype(np.int32)


def check_species_radii(
    beads: Coordinates,
    radii: Sequence[tuple[float, float]],
    tolerance: float = 1e-3,
    names: Sequence[str] | None = None,
) -> None:
    """ValueError naming the file's line of the first bead whose ``species`` label is not one
    of 0 .. len(radii) - 1, or whose radius is not within its species' ``radii`` (as
    :func:`species_by_radius`): a file's species column must agree with the mixture."""
    s, r = beads.species, beads.radii
    names = [f"species {k}" for k in range(len(radii))] if names is None else list(names)
    bad = np.flatnonzero((s < 0) | (s >= len(radii)))
    if bad.size:
        k = bad[0]
        raise ValueError(
            f"{beads.path}, line {beads.rows[k]}: species {int(s[k])} is not a "
            f"species of the mixture (0 .. {len(radii) - 1}: "
            f"{', '.join(names)})"
        )
    lo = np.array([a for a, _ in radii])[s] * (1 - tolerance)
    hi = np.array([b for _, b in radii])[s] * (1 + tolerance)
    bad = np.flatnonzero((r < lo) | (r > hi))
    if bad.size:
        k = bad[0]
        low, high = radii[s[k]]
        raise ValueError(
            f"{beads.path}, line {beads.rows[k]}: a bead of species {int(s[k])} "
            f"({names[s[k]]}) has radius {r[k]:g} m, not the species' "
            f"{_range_text(low, high)} (within {tolerance * 100:.3g} %; "
            f"{bad.size} bead(s) disagree)"
        )


# --------------------------------------------------------------------------- a config's bed
@dataclass(frozen=True)
class FileBed:
    """The beads of a coordinates file as a config fills a drum with them (:func:`load_bed`).

    Attributes:
        beads: the :class:`Coordinates` (read-only arrays), their ``species`` the mixture's
            labels. check: their overlaps (:class:`DrumCheck`). species_from: "radius" or
            "column". counts: beads per species label 0, 1, ...
    """

    beads: Coordinates
    check: DrumCheck
    species_from: str
    counts: tuple[int, ...]


def _file_key(path: Path) -> tuple:
    st = path.stat()
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)


def load_bed(
    path: str | Path,
    *,
    columns: Sequence[str] = DEFAULT_COLUMNS,
    axis: str = "z",
    up: str = "y",
    header: int = 1,
    radii: Sequence[tuple[float, float]],
    tolerance: float = 1e-3,
    diameter: float,
    length: float,
    end_walls: bool,
    max_overlap: float = 0.25,
    names: Sequence[str] | None = None,
) -> FileBed:
    """A coordinates file read (:func:`read_coordinates`), each bead given the species of the
    mixture whose ``radii`` (one (smallest, largest) pair per label [m]) it fits (the file's
    ``species`` column, if it has one, checked against them instead: :func:`check_species_radii`;
    else :func:`species_by_radius`), and checked against the drum (:func:`check_in_drum`, at
    most ``max_overlap`` of a radius). The result is cached while the file is unchanged (its
    size, time and inode), for a config validated several times. The errors are ValueError
    naming the file's line (FileNotFoundError for a missing file)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such coordinates file")
    radii = tuple((float(lo), float(hi)) for lo, hi in radii)
    names = None if names is None else tuple(names)
    return _load_bed(
        path,
        _file_key(path),
        tuple(columns),
        axis,
        up,
        int(header),
        radii,
        float(tolerance),
        float(diameter),
        float(length),
        bool(end_walls),
        float(max_overlap),
        names,
    )


@functools.lru_cache(maxsize=8)
def _load_bed(
    path,
    key,
    columns,
    axis,
    up,
    header,
    radii,
    tolerance,
    diameter,
    length,
    end_walls,
    max_overlap,
    names,
) -> FileBed:
    beads = read_coordinates(path, columns, axis=axis, up=up, header=header)
    if "species" in columns:
        check_species_radii(beads, radii, tolerance, names)
        species_from = "column"
    else:
        beads = replace(beads, species=species_by_radius(beads, radii, tolerance, names))
        species_from = "radius"
    measured = check_in_drum(beads, diameter, length, end_walls, max_overlap)
    for a in (beads.positions, beads.radii, beads.species, beads.rows):
        a.setflags(write=False)  # shared by every config that reads the file: read only
    counts = tuple(int(c) for c in np.bincount(beads.species, minlength=len(radii)))
    return FileBed(beads, measured, species_from, counts)


# --------------------------------------------------------------------------- relaxation
@dataclass(frozen=True)
class RelaxReport:
    """What :func:`relax` did: ``time`` [s] and ``steps`` of relaxation, the bead speeds capped
    at ``speed`` [m/s] every ``every`` steps, and the overlaps before and after
    (:class:`DrumCheck`)."""

    time: float
    steps: int
    every: int
    speed: float
    before: DrumCheck
    after: DrumCheck

    def __str__(self) -> str:
        b, a = self.before, self.after
        return (
            f"relaxed {self.time:.3g} s ({self.steps} steps, speeds capped at "
            f"{self.speed:.3g} m/s): largest pair overlap {b.pair_overlap * 100:.3g} -> "
            f"{a.pair_overlap * 100:.3g} % of the smaller radius, wall "
            f"{b.wall_overlap * 100:.3g} -> {a.wall_overlap * 100:.3g} %"
        )


#: :func:`relax`'s speed cap, as a share of the smallest radius per contact time, and how
#: often it is applied, as a share of the contact time (measured on a bed compressed to 17 %
#: overlaps, 0.05 s: 0.02 left 4 % overlaps, 0.05 reached 0.7 % within 0.01 s, 0.2 let the top
#: beads jump 1 cm).
RELAX_SPEED = 0.05
RELAX_EVERY = 1.0 / 12.5


def relax(
    sim,
    duration: float,
    speed: float | None = None,
    every: int | None = None,
    allow_large: bool = False,
) -> RelaxReport:
    """Let a bed whose beads overlap (one settled in another geometry, or with softer contacts
    than this engine's) expand before it is settled: ``duration`` [s] of steps with the drum at
    rest (its rotation is restored afterwards) and every bead's speed capped, then every
    velocity and angular velocity set to zero and the clock back to 0.

    The cap: every ``every`` steps (default round(``RELAX_EVERY`` contact time / dt), at least
    1: 2 steps at the default dt), a bead faster than ``speed`` [m/s] (default
    ``RELAX_SPEED`` x the smallest radius / contact time) is slowed to it, and its spin to
    speed / its radius. Why: an overlap of a fraction x of a radius stores elastic energy that
    its contact releases as speed within half a contact time; set free, the beads of a
    compressed bed crash into their neighbours (measured: a bed at 17 % overlaps blew up past
    the engine's 25 % within 65 steps) and those at the top fly off. Zeroing the velocities at
    fixed intervals instead freezes the slow collective expansion of a compressed bed (the same
    bed kept 10 % overlaps after 0.05 s, zeroed every 12 steps; 19 %, every 2). Capped, each
    bead moves by at most ``speed`` x the contact time per contact time, the stored energy
    leaves as a slow flow, and the bed expands through its free surface. A bed whose overlaps
    come near the engine's limit (above some 20 % of a radius) can still blow up while
    relaxing: a bead squeezed by several neighbours is pushed further into one of them.
    The bed is left at rest, ready for :func:`tumbler.setup.settle`.
    """
    duration = check.real(
        "relax duration",
        duration,
        0.0,
        low_open=False,
        unit="s",
        kind="a finite time",
        type_error=ValueError,
    )
    if sim.n_particles == 0:
        raise ValueError("nothing to relax: add beads first")
    d = sim.drum
    before = measure_overlaps(sim.positions, sim.radii, d.diameter, d.length, d.end_walls)
    dt, t_c = sim.dt, sim.contact_time()
    r = np.asarray(sim.radii).copy()  # rows move with a sort: re-read at each cap
    if speed is None:
        speed = RELAX_SPEED * float(r.min()) / t_c
    speed = check.real("speed", speed, 0.0, unit="m/s", type_error=ValueError)
    if every is None:
        every = max(1, int(round(RELAX_EVERY * t_c / dt)))
    every = check.integer("every", every, 1, type_error=ValueError)
    n_total = int(math.ceil(duration / dt - 1e-9)) if duration > 0 else 0
    sim.check_step_budget(n_total, f"relaxing for {duration!r} s", allow_large)
    if d.rpm != 0.0:
        sim.drum = type(d)(d.diameter, d.length, 0.0, d.end_walls)
    try:
        done = 0
        while done < n_total:
            k = min(every, n_total - done)
            sim.step(k)
            done += k
            sim.set_velocities(_capped(np.asarray(sim.velocities), speed))
            spin_cap = speed / np.asarray(sim.radii)  # the rows of this moment
            sim.set_angular_velocities(_capped(np.asarray(sim.angular_velocities), spin_cap))
    finally:
        sim.drum = d
    zeros = np.zeros((sim.n_particles, 3))
    sim.set_velocities(zeros)
    sim.set_angular_velocities(zeros)
    sim.set_clock(0.0, 0)
    after = measure_overlaps(sim.positions, sim.radii, d.diameter, d.length, d.end_walls)
    return RelaxReport(n_total * dt, n_total, every, float(speed), before, after)


def _capped(v: np.ndarray, cap: float | np.ndarray) -> np.ndarray:
    """Each row of ``v`` (N, 3) shortened to at most ``cap`` (a number or (N,))."""
    norm = np.linalg.norm(v, axis=1)
    scale = np.minimum(1.0, np.divide(cap, norm, out=np.ones_like(norm), where=norm > 0))
    return v * scale[:, None]


@dataclass(frozen=True)
class FileFillReport:
    """What a config's fill from a file (``[fill] from_file``) placed.

    Attributes:
        path: the file. counts: beads per species label. n_particles: total.
        species_from: "radius" (matched to the mixture's radii) or "column" (the file's).
        check: the overlaps as read (:class:`DrumCheck`: largest and how many, of pairs and
            with the walls). relaxation: :class:`RelaxReport` of ``[fill] relax``, or None.
    """

    path: str
    counts: tuple[int, ...]
    n_particles: int
    species_from: str
    check: DrumCheck
    relaxation: RelaxReport | None = None

    def __str__(self) -> str:
        text = (
            f"{self.n_particles} beads from {self.path} (per species {list(self.counts)}, by "
            f"{self.species_from}); as read: {self.check}"
        )
        return text + (f"; {self.relaxation}" if self.relaxation is not None else "")
