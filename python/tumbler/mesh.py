"""The mesh wall's triangles as a value (docs/model.md, "Mesh walls"): a :class:`Mesh` holds
them in tumbler's frame (the drum's axis z, gravity -y), validated, read-only. Readers and
generators (STL, the benchmark's walls.txt, lifter bars) are in :mod:`tumbler.setup.meshes`;
:meth:`tumbler.Simulation.set_mesh` gives one to the engine. Units: SI (m)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Mesh"]


@dataclass(frozen=True)
class Mesh:
    """Triangles in tumbler's frame.

    Attributes:
        triangles: (T, 3, 3) [m]: triangle, vertex, coordinate.
        source: where they came from (a path, or what made them), for messages and files.
    """

    triangles: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        t = np.ascontiguousarray(self.triangles, dtype=np.float64)
        if t.ndim != 3 or t.shape[1:] != (3, 3) or t.shape[0] == 0:
            raise ValueError(f"a mesh needs triangles of shape (T, 3, 3), got {t.shape}")
        if not np.isfinite(t).all():
            bad = int(np.flatnonzero(~np.isfinite(t).all(axis=(1, 2)))[0])
            raise ValueError(f"{self.source or 'mesh'}: triangle {bad} has a non-finite vertex")
        t.setflags(write=False)
        object.__setattr__(self, "triangles", t)

    def __len__(self) -> int:
        return self.triangles.shape[0]

    @property
    def lower(self) -> np.ndarray:
        """The corner of the bounding box with the smallest coordinates [m]."""
        return self.triangles.reshape(-1, 3).min(axis=0)

    @property
    def upper(self) -> np.ndarray:
        return self.triangles.reshape(-1, 3).max(axis=0)

    @property
    def max_axis_distance(self) -> float:
        """The largest distance of a vertex from the drum's axis (z) [m]."""
        v = self.triangles.reshape(-1, 3)
        return float(np.hypot(v[:, 0], v[:, 1]).max())

    def __add__(self, other: Mesh) -> Mesh:
        """Both meshes' triangles as one body."""
        return Mesh(
            np.concatenate([self.triangles, other.triangles]), f"{self.source} + {other.source}"
        )

    def write_stl(self, path: str | Path, binary: bool = False) -> Path:
        """Write the triangles as an STL file (meshio); refuses to replace an existing file."""
        import meshio  # on first use: only writers need it

        path = Path(path)
        if path.exists():
            raise FileExistsError(f"{path} exists: not replaced")
        points = self.triangles.reshape(-1, 3)
        cells = np.arange(points.shape[0]).reshape(-1, 3)
        meshio.write(
            path, meshio.Mesh(points, [("triangle", cells)]), file_format="stl", binary=binary
        )
        return path
