"""Triangle meshes for the mesh wall (docs/model.md, "Mesh walls"): read from STL (ASCII or
binary, through meshio) or from a text file of one triangle per row (``x1 y1 z1 x2 y2 z2 x3 y3
z3``, the community drum benchmark's ``walls.txt``), turned into tumbler's frame, or made here:
lifter bars along the wall of an analytic drum. Units: SI (m).

The file's frame is named as for coordinates files (:mod:`tumbler.setup.coordinates`): ``axis``
is the file's axis along the drum's axis (it becomes z), ``up`` the one against gravity (it
becomes y). ``scale`` multiplies the file's numbers (0.001 for a file in mm).

A mesh is a rigid body: :meth:`tumbler.Simulation.set_mesh` moves it with the drum (or at its
own rate about the axis, and/or at a constant velocity). The analytic drum stays the container:
every vertex must lie inside it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from tumbler.mesh import Mesh
from tumbler.setup.coordinates import frame_rotation, read_table

#: The formats :func:`read_mesh` reads: STL, and one triangle per row of a text file.
FORMATS = ("stl", "triangles")

__all__ = ["FORMATS", "Mesh", "lifters", "read_mesh"]


def _format_of(path: Path, fmt: str | None) -> str:
    if fmt is None:
        return "stl" if path.suffix.lower() == ".stl" else "triangles"
    if fmt not in FORMATS:
        raise ValueError(f"mesh format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    return fmt


def read_mesh(
    path: str | Path,
    format: str | None = None,
    axis: str = "z",
    up: str = "y",
    scale: float = 1.0,
    header: int = 1,
) -> Mesh:
    """The triangles of a mesh file, in tumbler's frame.

    Args:
        path: an STL file (ASCII or binary), or a text file of one triangle per row
            (9 numbers; ``header`` lines skipped).
        format: ``"stl"`` or ``"triangles"``; None: STL for a ``.stl`` suffix, else text.
        axis, up: the file's axes along the drum's axis and against gravity (the benchmark's
            walls.txt: ``axis="y", up="z"``).
        scale: multiplies every coordinate (the file's unit in m).

    FileNotFoundError for a missing file; ValueError naming the file (and the line of a text
    file) for anything that is not a set of finite triangles.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such mesh file")
    if not (isinstance(scale, int | float) and math.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be a finite number > 0, got {scale!r}")
    rotation = frame_rotation(axis, up)
    if _format_of(path, format) == "stl":
        triangles = _read_stl(path)
    else:
        table = read_table(path, header)
        if table.shape[0] == 0 or table.shape[1] != 9:
            raise ValueError(
                f"{path}: expected rows of 9 numbers (x1 y1 z1 x2 y2 z2 x3 y3 z3), "
                f"got {table.shape[1] if table.size else 0} columns"
            )
        bad = np.flatnonzero(~np.isfinite(table).all(axis=1))
        if bad.size:
            raise ValueError(f"{path}, line {bad[0] + header + 1}: a coordinate is not finite")
        triangles = table.reshape(-1, 3, 3)
    return Mesh(scale * triangles @ rotation.T, str(path))


def _read_stl(path: Path) -> np.ndarray:
    import meshio  # on first use: only STL needs it

    try:
        # meshio tells ASCII from binary by the size a binary header would give: on an ASCII
        # file that product overflows (a numpy warning, harmless).
        with np.errstate(over="ignore"):
            m = meshio.read(path, file_format="stl")
    except Exception as err:  # meshio raises many kinds for a malformed file
        raise ValueError(f"{path}: not a readable STL file ({err})") from None
    cells = [c.data for c in m.cells if c.type == "triangle"]
    if not cells:
        raise ValueError(f"{path}: the STL file has no triangles")
    return np.asarray(m.points, dtype=np.float64)[np.concatenate(cells)]


def lifters(
    radius: float, length: float, count: int, height: float, thickness: float, phase: float = 0.0
) -> Mesh:
    """``count`` lifter bars evenly spaced around the wall of a drum of ``radius`` [m], each
    along the whole ``length`` [m] (z in [-L/2, L/2]), ``height`` [m] from the wall into the
    drum and ``thickness`` [m] wide; the first centred at ``phase`` [rad] from +x
    (counter-clockwise). Each bar is its two sides and its top face (the face against the wall
    and the ends are never reached), as 6 triangles; its corners stay inside the cylinder."""
    for name, value in (
        ("radius", radius),
        ("length", length),
        ("height", height),
        ("thickness", thickness),
    ):
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            raise ValueError(f"lifters: {name} must be a finite length > 0 [m], got {value!r}")
    if not (isinstance(count, int) and count >= 1):
        raise ValueError(f"lifters: count must be an integer >= 1, got {count!r}")
    if not (thickness < 2 * radius and height < radius - 0.5 * thickness):
        raise ValueError(
            "lifters: the bars must fit inside the drum (thickness < 2 R, "
            "height < R - thickness / 2)"
        )
    half = 0.5 * thickness
    base = math.sqrt(radius * radius - half * half) * (1 - 1e-12)  # the corners inside R
    top = base - height
    lo, hi = -0.5 * length, 0.5 * length
    # One bar pointing along +x: the corners (radial, tangential) of its cross-section.
    corners = [(base, -half), (top, -half), (top, half), (base, half)]
    tris = []
    for k in range(count):
        phi = phase + 2 * math.pi * k / count
        c, s = math.cos(phi), math.sin(phi)
        p = [(u * c - w * s, u * s + w * c) for u, w in corners]
        for a, b in ((0, 1), (1, 2), (2, 3)):  # side, top, side
            pa, pb = p[a], p[b]
            tris += [((*pa, lo), (*pb, lo), (*pb, hi)), ((*pa, lo), (*pb, hi), (*pa, hi))]
    return Mesh(np.array(tris), f"{count} lifters {height * 1e3:g} x {thickness * 1e3:g} mm")
