"""Beads read from a coordinates file: a bed settled elsewhere, or another code's input (the
community drum benchmark's ``PartCoordinates.txt``). One row per bead, its radius and centre in
the file's frame, turned into tumbler's (the drum's axis along z, gravity along -y), checked
against the drum and added to a Simulation. Units: SI.

The file's frame is named by two of its axes: ``axis``, the one along the drum's axis (it
becomes z), and ``up``, the one gravity points against (it becomes y); x = y x z keeps the frame
right-handed. A rotation given in the file's frame, an angular velocity w along ``axis``, is
``w`` rad/s about tumbler's z (a Drum's rpm = 60 w / (2 pi)).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

#: The columns a coordinates file may have; ``radius``, ``x``, ``y`` and ``z`` are required,
#: ``species`` (integer labels) optional, anything else is named ``skip``.
COLUMNS = ("radius", "x", "y", "z", "species", "skip")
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


def read_coordinates(path: str | Path, columns: tuple[str, ...] = ("radius", "x", "y", "z"),
                     axis: str = "z", up: str = "y", header: int = 1) -> Coordinates:  # fmt: skip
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
    unknown = [c for c in columns if c not in COLUMNS]
    missing = [c for c in ("radius", "x", "y", "z") if c not in columns]
    if (
        unknown
        or missing
        or len(set(c for c in columns if c != "skip")) != len([c for c in columns if c != "skip"])
    ):
        raise ValueError(f"columns {columns!r}: each of radius, x, y, z once (and optionally "
                         f"species; 'skip' for any other), got unknown {unknown}, missing "
                         f"{missing}")  # fmt: skip
    rotation = frame_rotation(axis, up)
    try:
        table = np.loadtxt(path, skiprows=header, ndmin=2)
    except ValueError as err:
        raise ValueError(f"{path}: not a table of numbers after {header} header line(s): "
                         f"{err}") from None  # fmt: skip
    if table.shape[0] == 0:
        raise ValueError(f"{path}: no bead after {header} header line(s)")
    if table.shape[1] != len(columns):
        raise ValueError(f"{path}: {table.shape[1]} columns, but {len(columns)} are named "
                         f"({', '.join(columns)})")  # fmt: skip
    col = {name: table[:, k] for k, name in enumerate(columns) if name != "skip"}
    rows = np.arange(table.shape[0]) + header + 1
    radii = col["radius"]
    bad = np.flatnonzero(~(np.isfinite(radii) & (radii > 0)))
    if bad.size:
        raise ValueError(f"{path}, line {rows[bad[0]]}: radius {float(radii[bad[0]])!r} is not a "
                         "finite length > 0 [m]")  # fmt: skip
    xyz = np.column_stack([col["x"], col["y"], col["z"]])
    bad = np.flatnonzero(~np.isfinite(xyz).all(axis=1))
    if bad.size:
        raise ValueError(f"{path}, line {rows[bad[0]]}: a coordinate is not finite")
    if "species" in col:
        s = col["species"]
        bad = np.flatnonzero(s != np.round(s))
        if bad.size:
            raise ValueError(f"{path}, line {rows[bad[0]]}: species {float(s[bad[0]])!r} is not an "
                             "integer label")  # fmt: skip
        species = s.astype(np.int32)
    else:  # by radius: the k-th smallest radius is species k
        species = np.unique(radii, return_inverse=True)[1].astype(np.int32)
    return Coordinates(xyz @ rotation.T, radii.copy(), species, path, rows)


@dataclass
class DrumCheck:
    """What :func:`check_in_drum` measured: the largest overlap of a bead with the cylinder
    or an end wall, and of two beads, each as a fraction of the (smaller) bead's radius."""

    wall_overlap: float
    pair_overlap: float
    n_beads: int


def check_in_drum(beads: Coordinates, diameter: float, length: float, end_walls: bool,
                  max_overlap_fraction: float = 0.25) -> DrumCheck:  # fmt: skip
    """ValueError naming the file's line of the first bead that lies outside the drum by more
    than ``max_overlap_fraction`` of its radius (the engine's limit) and, with end walls,
    beyond them; a periodic axis takes z modulo the length. Returns the overlaps it found,
    for a report (two beads overlapping more than the limit are refused too)."""
    x, r = beads.positions, beads.radii
    radius = 0.5 * diameter
    wall = (np.hypot(x[:, 0], x[:, 1]) + r - radius) / r
    if end_walls:
        wall = np.maximum(wall, (np.abs(x[:, 2]) + r - 0.5 * length) / r)
    worst = int(np.argmax(wall))
    if wall[worst] > max_overlap_fraction:
        raise ValueError(
            f"{beads.path}, line {beads.rows[worst]}: the bead (radius {r[worst]:g} m) lies "
            f"{wall[worst] * 100:.3g} % of its radius beyond the drum (D = {diameter:g} m, L = "
            f"{length:g} m{', end walls' if end_walls else ''}); at most "
            f"{max_overlap_fraction * 100:g} % is allowed"
        )
    points = x.copy()
    box = None
    if not end_walls:  # periodic: z in [0, L)
        points[:, 2] = np.mod(points[:, 2], length)
        points[:, 0:2] += 2 * radius  # cKDTree's box needs coordinates in [0, box)
        box = [4 * radius, 4 * radius, length]
    tree = cKDTree(points, boxsize=box)
    pairs = tree.query_pairs(2.0 * float(r.max()), output_type="ndarray")
    pair = 0.0
    if len(pairs):
        d = points[pairs[:, 0]] - points[pairs[:, 1]]
        if box is not None:
            d[:, 2] -= length * np.round(d[:, 2] / length)
        overlap = r[pairs[:, 0]] + r[pairs[:, 1]] - np.linalg.norm(d, axis=1)
        fraction = overlap / np.minimum(r[pairs[:, 0]], r[pairs[:, 1]])
        k = int(np.argmax(fraction))
        pair = max(0.0, float(fraction[k]))
        if pair > max_overlap_fraction:
            i, j = pairs[k]
            raise ValueError(f"{beads.path}, lines {beads.rows[i]} and {beads.rows[j]}: two "
                             f"beads overlap by {pair * 100:.3g} % of the smaller radius; at "
                             f"most {max_overlap_fraction * 100:g} % is allowed")  # fmt: skip
    return DrumCheck(max(0.0, float(wall[worst])), pair, len(r))
