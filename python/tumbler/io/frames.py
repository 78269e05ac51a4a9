"""One in-memory trajectory for the analyses, whatever code wrote it: :class:`Frames`.

A :class:`Frames` holds the frames of a run in tumbler's conventions, so that the analysis
functions (``tumbler.analysis``), ``tumbler analyze`` and a notebook take a tumbler file and a
LAMMPS/LIGGGHTS dump (:func:`tumbler.io.dump.read_lammps_dump`) alike:

- SI units (m, s, m/s, rad/s);
- drum axis z through x = y = 0, cross-section x-y, gravity -y (a dump with another axis or
  gravity is rotated into this frame by its reader);
- positions wrapped into the periodic length along z, [-L/2, L/2), as the engine and tumbler's
  files keep them (a drum with end walls: as written); ``images`` (when the source has them:
  tumbler files, dumps with ``ix iy iz`` or unwrapped ``xu yu zu``) count the periods crossed,
  and :meth:`Frames.unwrapped_positions` adds them back;
- particles in id order (row k: the k-th smallest id; ``ids`` keeps the source's ids);
- species labels 0, 1, ... (tumbler: 0 small, 1 large; a dump's LAMMPS type t is species t - 1
  unless its reader is given another map).

Frames also offers the reading interface of :class:`tumbler.io.Trajectory` (``frame_times``,
``n_frames``, ``n_particles``, ``position(k)``, ``velocity(k)``, ``radii``, ``species``,
``drum_radius``), so that code written for a run file runs on it unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from tumbler import validation as check
from tumbler.io.export import pick_frames
from tumbler.io.hdf5 import Trajectory

if TYPE_CHECKING:
    import pandas
    import xarray

__all__ = ["FORMATS", "Frames"]

#: Where a Frames came from.
FORMATS = ("tumbler", "lammps-dump")


def _per_frame(name: str, value, f: int, n: int, dtype=np.float64) -> NDArray | None:
    """``value`` as an (F, N, 3) array of ``dtype`` (None stays None)."""
    if value is None:
        return None
    arr = check.as_array(name, value, dtype)
    return check.shape(name, arr, (f, n, 3), "(frames, particles, xyz)")


@dataclass(frozen=True, eq=False)
class Frames:
    """The frames of one run in memory, in tumbler's conventions (see the module docstring).

    Attributes:
        times: (F,) frame times [s], strictly increasing.
        positions: (F, N, 3) centres [m], wrapped into [-L/2, L/2) along a periodic axis z.
        velocities: (F, N, 3) [m/s], or None (the source has none).
        angular_velocities: (F, N, 3) [rad/s], or None.
        radii: (N,) [m]. species: (N,) labels 0, 1, ... ids: (N,) the source's particle ids
            (tumbler: 0..N-1; a dump: its atom ids), increasing.
        drum_radius: R [m]. drum_length: L [m] (the periodic length when ``periodic``).
        omega: drum angular velocity [rad/s], > 0 counter-clockwise seen from +z; None: not
            known (a dump read without rpm/omega).
        periodic: the axis z is periodic (no end walls).
        images: (F, N, 3) periodic images crossed (int64), or None (not known).
        steps: (F,) the source's time-step counts, or None.
        masses: (N,) [kg], or None.
        source: the file(s) read. format: "tumbler" or "lammps-dump".
        dt: the source's time step [s], or None.
        status: a tumbler file's status ("complete", ...); "" for a dump.
        observable_series: a tumbler file's recorded observables, name -> (times [s], values);
            empty for a dump (see :meth:`observables`).
    """

    times: NDArray[np.float64]
    positions: NDArray[np.float64]
    radii: NDArray[np.float64]
    species: NDArray[np.int64]
    ids: NDArray[np.int64]
    drum_radius: float
    drum_length: float
    omega: float | None = None
    velocities: NDArray[np.float64] | None = None
    angular_velocities: NDArray[np.float64] | None = None
    periodic: bool = True
    images: NDArray[np.int64] | None = None
    steps: NDArray[np.int64] | None = None
    masses: NDArray[np.float64] | None = None
    source: str = ""
    format: str = "tumbler"
    dt: float | None = None
    status: str = ""
    observable_series: Mapping[str, tuple[NDArray, NDArray]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        set_ = object.__setattr__  # frozen: the checked, converted arrays replace the inputs
        pos = check.as_array("positions", self.positions)
        if pos.ndim != 3 or pos.shape[2] != 3 or pos.shape[0] == 0 or pos.shape[1] == 0:
            raise ValueError(f"positions must have shape (F, N, 3) with F, N >= 1, got {pos.shape}")
        f, n = pos.shape[:2]
        check.finite_rows("positions", pos.reshape(f * n, 3))
        set_(self, "positions", pos)
        times = check.shape("times", check.as_array("times", self.times), (f,), "(one per frame)")
        check.finite_rows("times", times)
        if f > 1 and not np.all(np.diff(times) > 0):
            k = int(np.nonzero(np.diff(times) <= 0)[0][0])
            raise ValueError(
                f"times must increase strictly: frame {k + 1} at t = "
                f"{times[k + 1]!r} s follows t = {times[k]!r} s"
            )
        set_(self, "times", times)
        for name in ("velocities", "angular_velocities"):
            arr = _per_frame(name, getattr(self, name), f, n)
            if arr is not None:
                check.finite_rows(name, arr.reshape(f * n, 3))
            set_(self, name, arr)
        set_(self, "images", _per_frame("images", self.images, f, n, np.int64))
        radii = check.shape("radii", check.as_array("radii", self.radii), (n,), "(one per bead)")
        if not np.all(np.isfinite(radii) & (radii > 0)):
            raise ValueError("radii must be finite and > 0 [m]")
        set_(self, "radii", radii)
        for name in ("species", "ids"):
            arr = check.shape(
                name,
                check.as_array(name, self.species if name == "species" else self.ids, np.int64),
                (n,),
            )
            set_(self, name, arr)
        if np.any(self.species < 0):
            raise ValueError("species must be labels >= 0")
        if n > 1 and not np.all(np.diff(self.ids) > 0):
            raise ValueError("ids must increase strictly (particles in id order)")
        if self.masses is not None:
            masses = check.shape("masses", check.as_array("masses", self.masses), (n,))
            set_(self, "masses", masses)
        if self.steps is not None:
            steps = check.shape("steps", check.as_array("steps", self.steps, np.int64), (f,))
            set_(self, "steps", steps)
        set_(self, "drum_radius", check.real("drum_radius", self.drum_radius, 0.0, unit="m"))
        set_(self, "drum_length", check.real("drum_length", self.drum_length, 0.0, unit="m"))
        if self.omega is not None:
            set_(self, "omega", check.real("omega", self.omega, unit="rad/s"))
        if self.dt is not None:
            set_(self, "dt", check.real("dt", self.dt, 0.0, unit="s"))
        set_(self, "periodic", check.boolean("periodic", self.periodic))
        check.choice("format", self.format, FORMATS)

    # ----------------------------------------------------------- the Trajectory interface
    @property
    def n_frames(self) -> int:
        return int(self.positions.shape[0])

    @property
    def n_particles(self) -> int:
        return int(self.positions.shape[1])

    @property
    def frame_times(self) -> NDArray[np.float64]:
        """(F,) frame times [s] (:attr:`times`; the name :class:`tumbler.io.Trajectory` uses)."""
        return self.times

    def position(self, index: int) -> NDArray[np.float64]:
        """(N, 3) centres [m] of frame ``index`` (negative counts from the end)."""
        return self.positions[self._index(index)]

    def velocity(self, index: int) -> NDArray[np.float64]:
        """(N, 3) velocities [m/s] of frame ``index``; ValueError if the source has none."""
        if self.velocities is None:
            raise ValueError(
                f"{self.source or 'these frames'} hold no velocities (a dump without vx vy vz)"
            )
        return self.velocities[self._index(index)]

    def _index(self, index: int) -> int:
        index = check.integer("index", index)
        if not -self.n_frames <= index < self.n_frames:
            raise IndexError(f"frame {index}: there are {self.n_frames} frames")
        return index % self.n_frames

    # ----------------------------------------------------------- derived quantities
    @property
    def revolution(self) -> float | None:
        """Period of one drum revolution 2 pi / |omega| [s]; None if omega is 0 or unknown."""
        return 2.0 * math.pi / abs(self.omega) if self.omega else None

    def unwrapped_positions(self) -> NDArray[np.float64]:
        """(F, N, 3) positions with the periodic images added back: x + images * (0, 0, L)
        [m] (ValueError if the source recorded no images)."""
        if self.images is None:
            raise ValueError(
                f"{self.source or 'these frames'} hold no periodic images (a dump "
                "without ix iy iz or unwrapped xu yu zu)"
            )
        box = np.array([0.0, 0.0, self.drum_length if self.periodic else 0.0])
        return self.positions + self.images * box

    def species_counts(self) -> dict[int, int]:
        """How many beads of each species label."""
        labels, counts = np.unique(self.species, return_counts=True)
        return {int(s): int(c) for s, c in zip(labels, counts, strict=True)}

    # ----------------------------------------------------------- tables
    def to_xarray(self) -> xarray.Dataset:
        """The frames as an ``xarray.Dataset``: dims ``time`` (coordinate: the frame times [s],
        with ``step`` beside it when known), ``particle`` (coordinate: the ids) and ``xyz``;
        variables ``position``, ``velocity``, ``angular_velocity``, ``image`` (time,
        particle, xyz) when present, ``radius``, ``species``, ``mass`` (particle); the drum
        (``drum_radius``, ``drum_length``, ``omega``, ``periodic``), ``source`` and
        ``format`` as attributes. Units in each variable's ``units`` attribute."""
        import xarray  # on first use: xarray loads pandas, slow to import for the CLI

        coords: dict[str, Any] = {
            "time": ("time", self.times, {"units": "s"}),
            "particle": ("particle", self.ids),
            "xyz": ("xyz", ["x", "y", "z"]),
        }
        if self.steps is not None:
            coords["step"] = ("time", self.steps)
        dims = ("time", "particle", "xyz")
        data: dict[str, Any] = {"position": (dims, self.positions, {"units": "m"})}
        for name, arr, unit in (
            ("velocity", self.velocities, "m s-1"),
            ("angular_velocity", self.angular_velocities, "rad s-1"),
            ("image", self.images, ""),
        ):
            if arr is not None:
                data[name] = (dims, arr, {"units": unit} if unit else {})
        data["radius"] = ("particle", self.radii, {"units": "m"})
        data["species"] = ("particle", self.species)
        if self.masses is not None:
            data["mass"] = ("particle", self.masses, {"units": "kg"})
        attrs = {
            "drum_radius": self.drum_radius,
            "drum_length": self.drum_length,
            "periodic": int(self.periodic),
            "source": self.source,
            "format": self.format,
            "conventions": "SI; drum axis z through x = y = 0, gravity -y",
        }
        if self.omega is not None:
            attrs["omega"] = self.omega
        if self.dt is not None:
            attrs["dt"] = self.dt
        return xarray.Dataset(data, coords=coords, attrs=attrs)

    def observables(self) -> pandas.DataFrame:
        """A tumbler file's recorded observables (q, angle_of_repose, kinetic_energy, ... as
        the run recorded them, at every sample) as a DataFrame indexed by time [s]; an
        observable with several components becomes the columns ``name[0]``, ``name[1]``...
        ValueError for a dump: it records none (compute them from the frames, e.g. with
        ``tumbler analyze``)."""
        import pandas  # on first use: slow to import, and only the tables need it

        if not self.observable_series:
            raise ValueError(
                f"{self.source or 'these frames'} ({self.format}) record no "
                "observables: compute them from the frames (tumbler "
                "analyze)"
            )
        columns = []
        for name, (t, values) in self.observable_series.items():
            values = np.asarray(values)
            flat = values.reshape(len(t), -1) if values.ndim > 1 else values[:, None]
            names = [name] if values.ndim == 1 else [f"{name}[{j}]" for j in range(flat.shape[1])]
            index = pandas.Index(np.asarray(t), name="time")
            columns.append(pandas.DataFrame(flat, columns=names, index=index))
        # samples are recorded together: the join is one index (outer: series not sampled together)
        return pandas.concat(columns, axis=1, join="outer").sort_index()

    # ----------------------------------------------------------- readers
    @classmethod
    def from_trajectory(cls, path: str | Path, frames: str | Sequence[int] | None = None) -> Frames:
        """The frames of a tumbler HDF5 run file (read with :class:`tumbler.io.Trajectory`; a
        killed run's file too: its committed frames), with its drum, dt, status and recorded
        observables. ``frames``: which frames, a slice text ``"a:b:c"`` or indices (see
        :func:`tumbler.io.export.parse_frames`); default all. A file of an older format
        version reads as the current one (:mod:`tumbler.io.format`); where its frames hold no
        angular velocities (written before they did: only its checkpoints have them), None."""
        with Trajectory(path) as tr:
            n_frames = tr.n_frames
            picked = pick_frames(frames, n_frames, path)
            if np.any(np.diff(picked) <= 0):
                raise ValueError(f"frames {frames!r} must select increasing frame indices")
            # one read per dataset: h5py reads a list of increasing indices in one call
            index = picked if len(picked) < n_frames else slice(0, n_frames)
            beads = tr.beads
            drum = tr.file["parameters/drum"].attrs
            sim = tr.file["parameters/simulation"].attrs
            rpm = float(drum["rpm"])
            spin = beads["angular_velocity/value"][index] if tr.has_angular_velocities else None
            return cls(
                times=beads["position/time"][index],
                positions=beads["position/value"][index],
                velocities=beads["velocity/value"][index],
                angular_velocities=spin,
                images=beads["image/value"][index].astype(np.int64),
                steps=beads["position/step"][index],
                radii=tr.radii,
                species=tr.species.astype(np.int64),
                ids=np.arange(tr.n_particles, dtype=np.int64),
                masses=tr.masses,
                drum_radius=tr.drum_radius,
                drum_length=float(drum["length"]),
                omega=rpm * 2.0 * math.pi / 60.0,
                periodic=not bool(drum["end_walls"]),
                source=str(path),
                format="tumbler",
                dt=float(sim["dt"]),
                status=tr.status,
                observable_series={name: tr.observable(name) for name in tr.observable_names},
            )
