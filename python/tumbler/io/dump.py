"""LAMMPS and LIGGGHTS text dumps read into a :class:`tumbler.io.frames.Frames`, and the opener
of any trajectory (:func:`open_frames`, ``tumbler.open``).

The format (docs.lammps.org/dump.html), one block per frame::

    ITEM: TIMESTEP              (optionally after ITEM: UNITS and ITEM: TIME, LAMMPS's
    <step>                       dump_modify units/time yes)
    ITEM: NUMBER OF ATOMS
    <n>
    ITEM: BOX BOUNDS xx yy zz   (the boundary flags: pp periodic, ff fixed, ss / mm shrink-wrapped)
    <xlo> <xhi>
    <ylo> <yhi>
    <zlo> <zhi>
    ITEM: ATOMS id type x y z ...
    <n rows, the columns in that order>

Columns are found by name, in any order, and rows in any order (they are sorted by id):
``id``, ``type`` and the centres are required; each coordinate as ``x`` (wrapped), ``xu``
(unwrapped), ``xs`` (scaled: x = xlo + xs (xhi - xlo)) or ``xsu`` (scaled, unwrapped); the bead
radius as ``radius`` or ``diameter`` (or, when the dump has neither, ``bead_radius=`` for all
beads or per type). Optional: ``vx vy vz``, ``omegax omegay omegaz`` (angular velocities),
``ix iy iz`` (periodic images), ``mass``; any other column (``fx``, ``tqx``, ...) is ignored,
and a column named twice (LIGGGHTS's examples dump ``type type``) must hold the same values
twice. Files compressed with gzip (``dump ... .gz``) are read as they are.

Into tumbler's conventions (:mod:`tumbler.io.frames`): the dump's drum axis ``axis`` (``"x"``,
``"y"``, ``"z"``, or ``"-x"``... to reverse it) becomes z and its ``gravity`` direction -y
(x completes a right-handed frame, so the rotation is proper: velocities and angular
velocities turn with the positions, and a rotation counter-clockwise seen from the tip of
``axis`` is omega > 0); ``centre``, the middle of the drum's axis, becomes the origin (default:
the axis at 0 in the two other coordinates, as the LAMMPS decks of benchmarks/peers and
tumbler's export have it, at the middle of the box along the axis). Along a periodic axis
(boundary ``pp``) the centres are wrapped into [-L/2, L/2) with L the box length, and the images
(``ix iy iz``, or the periods an unwrapped coordinate has crossed) are kept. Atom types become
species labels: type t -> t - 1 unless ``type_map`` says otherwise (tumbler's analyses take
species 0 as the small beads).

A frame's time is ``ITEM: TIME`` when the dump has it (what the code counted, right even if dt
changed), else step x ``dt``. A frame at the same step as the one before it is dropped (LAMMPS
dumps the step a ``run`` starts at, which the previous ``run`` dumped as its last). The atoms
must be the same in every frame: a dump whose atom count or ids change (LIGGGHTS inserting
beads) is refused; dump the frames after the insertion. Units: SI (LAMMPS ``units si``);
a dump in other units must be converted first.
"""

from __future__ import annotations

import gzip
import io
import math
import sys
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from itertools import islice
from pathlib import Path
from typing import IO, Any

import h5py
import numpy as np
from numpy.typing import NDArray

from tumbler import validation as check
from tumbler.io.export import parse_frames
from tumbler.io.frames import Frames

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "DRUM_KEYS",
    "drum_rotation",
    "is_tumbler_file",
    "open_frames",
    "read_drum_toml",
    "read_lammps_dump",
]

#: The keys of a drum TOML (see :func:`read_drum_toml`) and the arguments they become.
DRUM_KEYS = {
    "radius": "drum_radius",
    "length": "drum_length",
    "axis": "axis",
    "gravity": "gravity",
    "centre": "centre",
    "rpm": "rpm",
    "omega": "omega",
    "dt": "dt",
    "bead_radius": "bead_radius",
    "type_map": "type_map",
}
_GZIP_MAGIC = b"\x1f\x8b"
_AXES = "xyz"
#: The names a coordinate can have: wrapped, unwrapped, scaled, scaled unwrapped.
_VARIANTS = ("", "u", "s", "su")


# --------------------------------------------------------------------------- parsing
@dataclass
class _Block:
    """One frame of a dump as written (the dump's coordinates)."""

    step: int
    time: float | None
    bounds: NDArray[np.float64]  # (3, 2): lo, hi
    flags: tuple[str, str, str]
    columns: list[str]
    data: NDArray[np.float64]  # (n, m)
    line: int  # the line of its ITEM: ATOMS, 1-based
    path: str


class _Lines:
    """The lines of a dump, counted (for the messages), from a binary file object."""

    def __init__(self, fh: IO[bytes], path: str) -> None:
        self.fh, self.path, self.number = fh, path, 0

    def where(self, line: int | None = None) -> str:
        return f"{self.path}, line {self.number if line is None else line}"

    def next(self, what: str | None = None) -> str | None:
        """The next line as text; None at the end of the file (an error if ``what`` is
        expected there)."""
        raw = self.fh.readline()
        if not raw:
            if what is not None:
                raise ValueError(
                    f"{self.path} is truncated: it ends where {what} should follow "
                    f"(after line {self.number})"
                )
            return None
        self.number += 1
        return raw.decode("ascii", errors="replace").strip()

    def number_of(self, kind: type, what: str) -> Any:
        text = self.next(what)
        try:
            return kind(text)
        except ValueError:
            kind_text = "an integer" if kind is int else "a number"
            raise ValueError(
                f"{self.where()}: {what} must be {kind_text}, got {text[:60]!r}"
            ) from None

    def block(self) -> _Block | None:
        """The next frame, or None at the end of the file."""
        line = self.next()
        while line == "":  # blank lines between frames
            line = self.next()
        if line is None:
            return None
        step = time = n = bounds = flags = None
        while True:
            if not line.startswith("ITEM:"):
                first = "" if self.number > 1 else " (is it a LAMMPS text dump?)"
                raise ValueError(
                    f"{self.where()}: expected an 'ITEM:' line, got {line[:60]!r}{first}"
                )
            item = line[5:].strip()
            if item == "TIMESTEP":
                step = self.number_of(int, "the time step")
            elif item == "TIME":
                time = self.number_of(float, "the time")
            elif item == "UNITS":
                units = self.next("the units")
                if units.lower() != "si":
                    raise ValueError(
                        f"{self.where()}: the dump is in LAMMPS units {units!r}; "
                        "tumbler reads SI (units si) only"
                    )
            elif item == "NUMBER OF ATOMS":
                n = self.number_of(int, "the number of atoms")
                if n < 1:
                    raise ValueError(f"{self.where()}: the frame has {n} atoms")
            elif item.startswith("BOX BOUNDS"):
                flags = tuple(item.split()[2:])
                if any(f in ("xy", "xz", "yz") for f in flags):
                    raise ValueError(
                        f"{self.where()}: a triclinic box ({item!r}); a drum's box "
                        "is orthogonal, and only that is read"
                    )
                if len(flags) != 3:
                    flags = ("pp", "pp", "pp")  # LAMMPS before 2009 wrote no flags: periodic
                bounds = np.empty((3, 2))
                for k in range(3):
                    text = self.next("the box bounds")
                    try:
                        bounds[k] = [float(v) for v in text.split()[:2]]
                    except ValueError:
                        raise ValueError(
                            f"{self.where()}: box bounds must be two numbers, got {text[:60]!r}"
                        ) from None
                if not np.all(np.isfinite(bounds)) or np.any(bounds[:, 1] <= bounds[:, 0]):
                    raise ValueError(
                        f"{self.where()}: the box bounds {bounds.tolist()} are not "
                        "finite intervals lo < hi"
                    )
            elif item.startswith("ATOMS"):
                columns = item.split()[1:]
                break
            else:
                raise ValueError(f"{self.where()}: unknown item {line[:60]!r}")
            line = self.next("the next ITEM line")
        for value, name in (
            (step, "ITEM: TIMESTEP"),
            (n, "ITEM: NUMBER OF ATOMS"),
            (bounds, "ITEM: BOX BOUNDS"),
        ):
            if value is None:
                raise ValueError(f"{self.where()}: the frame has no {name} before its atoms")
        if not columns:
            raise ValueError(f"{self.where()}: ITEM: ATOMS names no column")
        header = self.number
        rows = self._rows(n, len(columns))
        return _Block(step, time, bounds, flags, columns, rows, header, self.path)

    def _rows(self, n: int, m: int) -> NDArray[np.float64]:
        """The frame's n rows of m numbers as an (n, m) array, parsed in one call."""
        first = self.number + 1
        rows = list(islice(self.fh, n))  # C-level: no Python loop over the beads
        self.number += len(rows)
        if len(rows) < n:
            raise ValueError(
                f"{self.path} is truncated: the frame whose atoms start at line "
                f"{first} announces {n} atoms, the file ends after "
                f"{len(rows)}"
            )
        try:  # numpy's C parser: no Python loop over the beads
            data = np.loadtxt(io.BytesIO(b"".join(rows)), dtype=np.float64, ndmin=2, comments=None)
        except ValueError:
            data = None
        if data is not None and data.shape == (n, m):
            return data
        raise self._bad_rows(rows, first, m)

    def _bad_rows(self, rows: list[bytes], first: int, m: int) -> ValueError:
        """What is wrong with rows that did not parse (the error path only)."""
        n = len(rows)
        counts = np.fromiter(map(len, map(bytes.split, rows)), dtype=np.int64, count=n)
        if np.any(counts != m):
            bad = int(np.nonzero(counts != m)[0][0])
            end = " (the file may be truncated)" if bad == n - 1 and counts[bad] < m else ""
            return ValueError(
                f"{self.where(first + bad)}: {counts[bad]} values, the ITEM: ATOMS "
                f"header names {m} columns{end}"
            )
        tokens = b"".join(rows).split()
        bad = _first_non_number(tokens)
        if bad is None:  # pragma: no cover - numpy refused what pandas reads
            return ValueError(f"{self.where(first)}: the atom rows could not be read as numbers")
        text = tokens[bad][:40].decode(errors="replace")
        return ValueError(
            f"{self.where(first + bad // m)}: {text!r} is not a number (column {bad % m + 1})"
        )


def _first_non_number(tokens: list[bytes]) -> int | None:
    """Index of the first token that is not a number, None if all are (the error path only;
    vectorised by pandas, which reads "nan" and "inf" as numbers as numpy does)."""
    import pandas  # here only: slow to import, and needed only to point at a bad token

    text = pandas.Series(np.array(tokens).astype(str))
    values = pandas.to_numeric(text, errors="coerce")
    literal_nan = text.str.lower().str.lstrip("+-").eq("nan")
    bad = np.nonzero((values.isna() & ~literal_nan).to_numpy())[0]
    return int(bad[0]) if bad.size else None


def _open(path: Path) -> IO[bytes]:
    """The file as bytes, through gzip if it is compressed (told by its first two bytes)."""
    try:
        fh = open(path, "rb")
    except FileNotFoundError:
        raise FileNotFoundError(f"{path} does not exist") from None
    if fh.read(2) == _GZIP_MAGIC:
        fh.close()
        return gzip.open(path, "rb")
    fh.seek(0)
    return fh


def _blocks(path: Path) -> Iterator[_Block]:
    with _open(path) as fh:
        lines = _Lines(fh, str(path))
        try:
            while (block := lines.block()) is not None:
                yield block
        except EOFError:  # gzip: the compressed stream ends early
            raise ValueError(
                f"{path} is truncated (the gzip stream ends early, after line {lines.number})"
            ) from None


# --------------------------------------------------------------------------- one frame
def _columns(block: _Block) -> dict[str, NDArray[np.float64]]:
    """Column name -> values; a name given twice must hold the same values twice."""
    out: dict[str, NDArray[np.float64]] = {}
    for k, name in enumerate(block.columns):
        if name in out:
            if not np.array_equal(out[name], block.data[:, k], equal_nan=True):
                raise ValueError(
                    f"{block.path}, line {block.line}: the column {name!r} is "
                    "named twice with different values"
                )
            continue
        out[name] = block.data[:, k]
    return out


def _integers(block: _Block, name: str, values: NDArray[np.float64]) -> NDArray[np.int64]:
    if not np.all(np.isfinite(values) & (values == np.round(values))):
        raise ValueError(f"{block.path}, line {block.line}: column {name!r} must hold integers")
    return values.astype(np.int64)


def _triple(block: _Block, cols: dict, names: Sequence[str], what: str) -> NDArray | None:
    """The (n, 3) array of three columns, None if none of them is there."""
    present = [n in cols for n in names]
    if not any(present):
        return None
    if not all(present):
        missing = [n for n, p in zip(names, present, strict=True) if not p]
        raise ValueError(
            f"{block.path}, line {block.line}: {what} needs the columns "
            f"{' '.join(names)}; {' '.join(missing)} missing"
        )
    return np.column_stack([cols[n] for n in names])


@dataclass
class _Frame:
    """One frame in the dump's coordinates, rows in id order."""

    step: int
    time: float | None
    bounds: NDArray[np.float64]
    flags: tuple[str, str, str]
    ids: NDArray[np.int64]
    types: NDArray[np.int64]
    positions: NDArray[np.float64]
    unwrapped: tuple[bool, bool, bool]
    images: NDArray[np.int64] | None
    velocities: NDArray[np.float64] | None
    angular_velocities: NDArray[np.float64] | None
    radii: NDArray[np.float64] | None
    masses: NDArray[np.float64] | None
    where: str


def _frame(block: _Block) -> _Frame:
    where = f"{block.path}, line {block.line} (step {block.step})"
    cols = _columns(block)
    for name in ("id", "type"):
        if name not in cols:
            raise ValueError(f"{where}: no {name!r} column (ITEM: ATOMS {' '.join(block.columns)})")
    ids = _integers(block, "id", cols["id"])
    order = np.argsort(ids, kind="stable")
    ids = ids[order]
    if len(ids) > 1 and np.any(ids[1:] == ids[:-1]):
        dup = int(ids[1:][ids[1:] == ids[:-1]][0])
        raise ValueError(f"{where}: atom id {dup} appears twice")
    positions = np.empty((len(ids), 3))
    unwrapped = []
    for d, axis in enumerate(_AXES):
        name = next((axis + v for v in _VARIANTS if axis + v in cols), None)
        if name is None:
            raise ValueError(
                f"{where}: no {axis} coordinate (a column {axis}, {axis}u, {axis}s or {axis}su)"
            )
        values = cols[name]
        if "s" in name[1:]:  # scaled: a fraction of the box
            lo, hi = block.bounds[d]
            values = lo + values * (hi - lo)
        positions[:, d] = values[order]
        unwrapped.append("u" in name[1:])
    radius = cols.get("radius")
    if radius is None and "diameter" in cols:
        radius = 0.5 * cols["diameter"]
    arrays = {
        "velocities": _triple(block, cols, ("vx", "vy", "vz"), "a velocity"),
        "angular_velocities": _triple(
            block, cols, ("omegax", "omegay", "omegaz"), "an angular velocity"
        ),
        "radii": radius,
        "masses": cols.get("mass"),
    }
    for name, arr in (("positions", positions), *arrays.items()):
        if arr is not None and not np.all(np.isfinite(arr)):
            bad = np.nonzero(~np.isfinite(arr.reshape(len(arr), -1)).all(axis=1))[0][0]
            row = int(ids[bad]) if name == "positions" else int(cols["id"][bad])
            raise ValueError(f"{where}: atom {row} has a non-finite {name[:-1]} (NaN or inf)")
    images = _triple(block, cols, ("ix", "iy", "iz"), "the periodic images")
    return _Frame(
        step=block.step,
        time=block.time,
        bounds=block.bounds,
        flags=block.flags,
        ids=ids,
        types=_integers(block, "type", cols["type"])[order],
        positions=positions,
        unwrapped=tuple(unwrapped),
        images=None if images is None else _integers(block, "ix iy iz", images)[order],
        **{k: None if a is None else a[order] for k, a in arrays.items()},
        where=where,
    )


# --------------------------------------------------------------------------- the drum frame
def _direction(name: str, text: object) -> NDArray[np.float64]:
    """The unit vector of an axis name: "x", "+y", "-z"..."""
    if not isinstance(text, str) or text not in [s + a for s in ("", "+", "-") for a in _AXES]:
        raise ValueError(
            f"{name} must be one of x, y, z, optionally signed (-x, +y...); got {text!r}"
        )
    out = np.zeros(3)
    out[_AXES.index(text[-1])] = -1.0 if text.startswith("-") else 1.0
    return out


def drum_rotation(axis: str = "z", gravity: str | None = None) -> NDArray[np.float64]:
    """The rotation R from a dump's coordinates into tumbler's (x' = R x): its rows are the
    new axes in the dump's coordinates, e_z = ``axis``, e_y = -``gravity`` (up), e_x = e_y x
    e_z (right-handed, det R = +1). ``gravity`` default "-y" (ValueError for an axis along y:
    give it)."""
    e_z = _direction("axis", axis)
    if gravity is None:
        if e_z[1] != 0:
            raise ValueError(
                "axis is along y: give the direction of gravity (gravity='-z', '-x'...)"
            )
        gravity = "-y"
    e_y = -_direction("gravity", gravity)
    if abs(float(e_y @ e_z)) > 0:
        raise ValueError(f"gravity ({gravity!r}) must be perpendicular to the drum axis ({axis!r})")
    return np.stack([np.cross(e_y, e_z), e_y, e_z])


def _type_species(types: NDArray[np.int64], type_map: Mapping | None, where: str) -> NDArray:
    if type_map is None:
        if np.any(types < 1):
            raise ValueError(
                f"{where}: atom types must be >= 1 (LAMMPS types), got {int(types.min())}"
            )
        return types - 1
    if not isinstance(type_map, Mapping) or not type_map:
        raise TypeError(f"type_map must be a mapping atom type -> species label, got {type_map!r}")
    keys = np.array([check.integer("type_map key", k, 1) for k in type_map], dtype=np.int64)
    values = np.array(
        [check.integer(f"type_map[{k}]", v, 0) for k, v in type_map.items()], dtype=np.int64
    )
    order = np.argsort(keys)
    keys, values = keys[order], values[order]
    slot = np.minimum(np.searchsorted(keys, types), len(keys) - 1)
    missing = np.unique(types[keys[slot] != types])
    if missing.size:
        raise ValueError(
            f"{where}: atom type(s) {missing.tolist()} are not in type_map ({dict(type_map)})"
        )
    return values[slot]


def _bead_radii(frame: _Frame, bead_radius) -> NDArray[np.float64]:
    if frame.radii is not None:
        if bead_radius is not None:
            raise ValueError(
                f"{frame.where}: the dump has a radius (or diameter) column; "
                "bead_radius is for dumps without one"
            )
        radii = frame.radii
    elif bead_radius is None:
        raise ValueError(
            f"{frame.where}: the dump has no radius or diameter column: give "
            "bead_radius (one radius [m] for all beads, or a mapping type -> "
            "radius)"
        )
    elif isinstance(bead_radius, Mapping):
        by_type = {
            check.integer("bead_radius key", k, 1): check.real(
                f"bead_radius[{k}]", r, 0.0, unit="m"
            )
            for k, r in bead_radius.items()
        }
        missing = sorted(set(np.unique(frame.types).tolist()) - set(by_type))
        if missing:
            raise ValueError(f"{frame.where}: atom type(s) {missing} have no bead_radius")
        keys = np.array(sorted(by_type))
        radii = np.array([by_type[k] for k in keys])[np.searchsorted(keys, frame.types)]
    else:
        radii = np.full(len(frame.ids), check.real("bead_radius", bead_radius, 0.0, unit="m"))
    if np.any(radii <= 0):
        raise ValueError(f"{frame.where}: bead radii must be > 0")
    return radii


def _same_atoms(first: _Frame, frame: _Frame) -> None:
    if len(frame.ids) != len(first.ids):
        raise ValueError(
            f"{frame.where}: {len(frame.ids)} atoms, the first frame ({first.where}) "
            f"{len(first.ids)}: the atom count changes between frames (inserted "
            "or lost beads); read the frames after the change only"
        )
    if not np.array_equal(frame.ids, first.ids):
        raise ValueError(
            f"{frame.where}: other atom ids than in the first frame ({first.where}) "
            "(beads replaced); read the frames after the change only"
        )
    for name in ("types", "radii"):
        a, b = getattr(first, name), getattr(frame, name)
        if a is not None and not np.array_equal(a, b):
            raise ValueError(
                f"{frame.where}: the atoms' {name} differ from the first frame's: "
                "a drum study takes fixed beads"
            )
    for name in ("velocities", "angular_velocities", "images", "masses"):
        if (getattr(first, name) is None) != (getattr(frame, name) is None):
            raise ValueError(f"{frame.where}: the frame has other columns than the first frame")
    if frame.unwrapped != first.unwrapped:
        raise ValueError(f"{frame.where}: the frame has other columns than the first frame")


def read_lammps_dump(
    path: str | Path | Sequence[str | Path],
    *,
    drum_radius: float,
    drum_length: float | None = None,
    axis: str = "z",
    gravity: str | None = None,
    centre: Sequence[float] | None = None,
    rpm: float | None = None,
    omega: float | None = None,
    dt: float | None = None,
    type_map: Mapping[int, int] | None = None,
    bead_radius: float | Mapping[int, float] | None = None,
    frames: str | Sequence[int] | None = None,
) -> Frames:
    """Read a LAMMPS or LIGGGHTS text dump (see the module docstring for what is read and how).

    Args:
        path: the dump (plain or gzip'd), or several dumps (LIGGGHTS's one file per step),
            read in the order of their first steps.
        drum_radius: R [m].
        drum_length: L [m]; default the box length along the axis (required for a
            shrink-wrapped axis, ``ss`` / ``mm``). Along a periodic axis it must be the box
            length.
        axis: the dump's drum axis ("x", "y", "z"; "-x"... reverses it); it becomes z.
        gravity: the dump's direction of gravity; it becomes -y (default "-y").
        centre: the middle of the drum's axis in the dump's coordinates [m] (default: 0 in
            the coordinates across the axis, the middle of the box along it).
        rpm, omega: the drum's rotation, counter-clockwise seen from the tip of ``axis`` (at
            most one; none: ``Frames.omega`` is None).
        dt: the time step [s]: a frame's time is step x dt, unless the dump has ITEM: TIME.
        type_map: atom type -> species label (default type t -> t - 1).
        bead_radius: for a dump without a radius or diameter column: one radius [m], or a
            mapping type -> radius.
        frames: which frames, a slice text ``"a:b:c"`` or indices (after duplicates are
            dropped; see :func:`tumbler.io.export.parse_frames`); default all.

    Returns:
        a :class:`tumbler.io.frames.Frames` (``format="lammps-dump"``, ``ids``: the dump's).
    """
    paths = [Path(path)] if isinstance(path, str | Path) else [Path(p) for p in path]
    if not paths:
        raise ValueError("path: give at least one dump file")
    drum_radius = check.real("drum_radius", drum_radius, 0.0, unit="m")
    rotation = drum_rotation(axis, gravity)
    if rpm is not None and omega is not None:
        raise ValueError("give the drum's rotation as rpm or as omega, not both")
    if rpm is not None:
        omega = check.real("rpm", rpm, unit="rpm") * 2.0 * math.pi / 60.0
    elif omega is not None:
        omega = check.real("omega", omega, unit="rad/s")
    dt = None if dt is None else check.real("dt", dt, 0.0, unit="s")

    per_file = []
    for p in paths:
        read = [_frame(block) for block in _blocks(p)]
        if not read:
            raise ValueError(f"{p} holds no frame (an empty file)")
        per_file.append(read)
    per_file.sort(key=lambda read: read[0].step)
    all_frames = [f for read in per_file for f in read]
    kept = [all_frames[0]]
    for fr in all_frames[1:]:
        if fr.step == kept[-1].step:  # the first step of a run, dumped by the run before too
            continue
        if fr.step < kept[-1].step:
            raise ValueError(
                f"{fr.where}: step {fr.step} comes after step {kept[-1].step}: the "
                "frames are out of order (a reset_timestep?)"
            )
        kept.append(fr)
    first = kept[0]
    for fr in kept[1:]:
        _same_atoms(first, fr)
    if frames is not None:
        picked = parse_frames(frames, len(kept)) if isinstance(frames, str) else list(frames)
        if not picked or any(not -len(kept) <= int(k) < len(kept) for k in picked):
            raise ValueError(f"frames {frames!r}: the dump has {len(kept)} frames")
        kept = [kept[int(k)] for k in picked]

    # the times
    if all(fr.time is not None for fr in kept):
        times = np.array([fr.time for fr in kept])
    elif dt is not None:
        times = np.array([fr.step for fr in kept], dtype=np.float64) * dt
    else:
        raise ValueError(
            f"{first.where}: the dump has no ITEM: TIME: give dt (the time step "
            "[s]) so that a frame's time is step x dt"
        )

    # the box along the axis
    a = int(np.argmax(np.abs(rotation[2])))
    periodic = first.flags[a] == "pp"
    lo, hi = (float(b) for b in first.bounds[a])
    box = hi - lo
    for fr in kept:
        length = float(fr.bounds[a, 1] - fr.bounds[a, 0])
        if periodic and not math.isclose(length, box, rel_tol=1e-12):
            raise ValueError(
                f"{fr.where}: the periodic box length along the axis changes "
                f"({length!r} m, first {box!r} m)"
            )
    if drum_length is None:
        if first.flags[a] != "pp" and first.flags[a] != "ff":
            raise ValueError(
                f"{first.where}: the box is shrink-wrapped along the axis "
                f"({first.flags[a]}): give drum_length"
            )
        drum_length = box
    drum_length = check.real("drum_length", drum_length, 0.0, unit="m")
    if periodic and not math.isclose(drum_length, box, rel_tol=1e-9):
        raise ValueError(
            f"drum_length = {drum_length!r} m, but the dump's box is periodic along "
            f"the axis with length {box!r} m"
        )

    # into the drum frame: x' = R (x - c), wrapped into [-L/2, L/2) along a periodic axis
    if centre is None:
        c = np.zeros(3)
        c[a] = 0.5 * (lo + hi)
    else:
        c = check.as_array("centre", centre)
        check.shape("centre", c, (3,), "(a point in the dump's coordinates)")
        check.finite_rows("centre", c[None])
    positions = (np.stack([fr.positions for fr in kept]) - c) @ rotation.T
    images = None
    if first.images is not None:
        images = np.rint(np.stack([fr.images for fr in kept]) @ rotation.T).astype(np.int64)
    elif first.unwrapped[a]:
        images = np.zeros(positions.shape, dtype=np.int64)
    if periodic:
        half = 0.5 * drum_length
        z = positions[..., 2]
        outside = (z < -half) | (z >= half)
        shift = np.where(outside, np.floor((z + half) / drum_length), 0.0)
        positions[..., 2] = z - shift * drum_length
        if images is not None:
            images[..., 2] += shift.astype(np.int64)

    def turned(name: str) -> NDArray | None:
        arr = getattr(first, name)
        return None if arr is None else np.stack([getattr(fr, name) for fr in kept]) @ rotation.T

    radii = _bead_radii(first, bead_radius)
    rho = np.hypot(positions[..., 0], positions[..., 1])
    if float(rho.max()) > drum_radius + float(radii.max()):
        k, i = np.unravel_index(int(np.argmax(rho)), rho.shape)
        raise ValueError(
            f"{kept[k].where}: atom {int(first.ids[i])} lies {float(rho[k, i])!r} m "
            f"from the drum axis, outside the drum of radius {drum_radius!r} m: "
            "check drum_radius, axis and centre"
        )
    return Frames(
        times=times,
        positions=positions,
        velocities=turned("velocities"),
        angular_velocities=turned("angular_velocities"),
        images=images,
        steps=np.array([fr.step for fr in kept], dtype=np.int64),
        radii=radii,
        species=_type_species(first.types, type_map, first.where),
        ids=first.ids,
        masses=first.masses,
        drum_radius=drum_radius,
        drum_length=drum_length,
        omega=omega,
        periodic=periodic,
        source=", ".join(str(p) for p in paths),
        format="lammps-dump",
        dt=dt,
    )


# --------------------------------------------------------------------------- the drum TOML
def read_drum_toml(path: str | Path) -> dict[str, Any]:
    """The drum of a dump from a small TOML file, as :func:`read_lammps_dump` arguments::

        radius = 0.035        # m (or diameter = 0.07)
        length = 0.025        # m (default: the box)
        axis = "z"            # the dump's drum axis
        gravity = "-y"
        centre = [0.0, 0.0, 0.0]
        rpm = 15.0            # or omega [rad/s]
        dt = 1e-5             # s
        bead_radius = 1e-3    # m, for a dump without radius (or a [bead_radius] table by type)
        [type_map]            # atom type = species label
        1 = 0
        2 = 1

    The keys may also sit in a ``[drum]`` table with ``dt`` at the top: a tumbler config
    (``examples/*.toml``: ``[drum] diameter, length, rpm``) is such a file, and its other
    tables are ignored. Unknown keys are refused."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise FileNotFoundError(f"drum file {path} does not exist") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ValueError(f"drum file {path} is not valid TOML: {err}") from None
    if isinstance(data.get("drum"), dict):  # a tumbler config: its [drum], its dt
        table = dict(data["drum"])
        table.pop("end_walls", None)  # the dump's box flags say whether the axis is periodic
        for key in ("dt", "type_map", "bead_radius"):
            if key in data and key not in table:
                table[key] = data[key]
        if table.get("dt") is None:
            table.pop("dt", None)
    else:
        table = dict(data)
    out: dict[str, Any] = {}
    if "diameter" in table:
        if "radius" in table:
            raise ValueError(f"drum file {path}: give radius or diameter, not both")
        out["drum_radius"] = 0.5 * check.real("diameter", table.pop("diameter"), 0.0, unit="m")
    unknown = sorted(set(table) - set(DRUM_KEYS))
    if unknown:
        raise ValueError(
            f"drum file {path}: unknown key(s) {unknown}; known: {sorted([*DRUM_KEYS, 'diameter'])}"
        )
    for key, value in table.items():
        if key in ("type_map", "bead_radius") and isinstance(value, dict):
            try:
                value = {int(k): v for k, v in value.items()}
            except ValueError:
                raise ValueError(
                    f"drum file {path}: [{key}] keys must be atom types "
                    f"(integers), got {sorted(value)}"
                ) from None
        out[DRUM_KEYS[key]] = value
    return out


# --------------------------------------------------------------------------- any trajectory
def is_tumbler_file(path: str | Path) -> bool:
    """Whether ``path`` is an HDF5 file (tumbler's run files are; dumps are text)."""
    path = Path(path)
    return path.is_file() and h5py.is_hdf5(path)


def open_frames(
    path: str | Path | Sequence[str | Path],
    drum: str | Path | Mapping[str, Any] | None = None,
    **options: Any,
) -> Frames:
    """Any trajectory as a :class:`tumbler.io.frames.Frames` (``tumbler.open``).

    - a tumbler HDF5 run file (told by its content): its frames, drum, dt and recorded
      observables (:meth:`Frames.from_trajectory`); only ``frames=`` is taken;
    - anything else is read as LAMMPS/LIGGGHTS text dump(s) (:func:`read_lammps_dump`),
      with the drum from ``drum`` (a drum TOML, :func:`read_drum_toml`, or a mapping of
      :func:`read_lammps_dump` arguments) and ``options`` (the same arguments; they win over
      ``drum``'s, and None means "not given").

    >>> frames = tumbler.open("run.h5")
    >>> frames = tumbler.open("drum.dump", drum_radius=0.035, rpm=15, dt=1e-5)
    >>> frames = tumbler.open("drum.dump.gz", drum="drum.toml")
    """
    options = {k: v for k, v in options.items() if v is not None}
    single = isinstance(path, str | Path)
    if single and is_tumbler_file(path):
        extra = sorted(set(options) - {"frames"}) + (["drum"] if drum is not None else [])
        if extra:
            raise ValueError(
                f"{path} is a tumbler run file: it records its drum and time step; "
                f"{', '.join(extra)} apply to dumps only"
            )
        return Frames.from_trajectory(path, frames=options.get("frames"))
    if not single and any(is_tumbler_file(p) for p in path):
        raise ValueError(
            "several files are read as LAMMPS dumps only; open a tumbler run file alone"
        )
    if drum is None:
        settings: dict[str, Any] = {}
    elif isinstance(drum, Mapping):
        settings = dict(drum)
    else:
        settings = read_drum_toml(drum)
    settings.update(options)
    if "drum_radius" not in settings:
        raise ValueError(
            f"{path}: a dump does not record its drum: give drum_radius (tumbler "
            "analyze --radius) or a drum TOML with radius"
        )
    return read_lammps_dump(path, **settings)
