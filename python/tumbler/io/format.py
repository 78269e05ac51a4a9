"""The format version of tumbler's HDF5 files, and the one way from an older version to the
current one.

Every HDF5 file tumbler writes carries the integer attribute ``format_version`` on its root
group (``/``): a run's file (:class:`tumbler.io.HDF5Output`) and an ``h5md-nm`` export
(:mod:`tumbler.io.export`) alike, so that a reader finds it without knowing what kind of file
it opened. The numbers count the layouts of those files, one sequence for all of them:

- **0**: no attribute. Every file written before the version was recorded. Their layout grew
  over time, and what a version-0 file holds is told by its content. Against version 1 it may:

  - lack ``particles/beads/angular_velocity`` (frames from before they held spins: the frames
    have none, which is never made up; its checkpoints hold them);
  - hold ``particles/beads/box/edges`` as a fixed (3,) dataset instead of a time series (the
    same box at every frame), and ``step``/``time`` of velocity and image as copies instead of
    hard links to position's;
  - lack ``particles/beads/material`` (every bead of material 0) and the ``sort_every``
    attribute of ``parameters/simulation`` (0: rows never sorted);
  - lack the ``rolling_law`` attribute of ``parameters/contact`` (the run had the relative law,
    the only one then);
  - keep ``tumbler/committed`` as an attribute of ``/tumbler``, or not at all (then the
    datasets' extents are the counts), ``tumbler/status`` as a variable-length string, and
    lack ``tumbler/error`` or keep it variable-length ("": none);
  - record q (``observables/q``, :class:`tumbler.recording.OrderParameter`) with no
    ``parameters`` (then it was taken with the config's ``run.n_shells`` and the filling
    fraction settling measured, else the config's) or parameters without ``reference``
    ("filling_fraction": q was computed so before the reference could be chosen);
  - hold checkpoint slots without ``row_ids`` (rows were ids: never sorted), without
    ``pair_spring_ids``/``pair_spring`` (no springs between beads), without ``sha256`` (not
    verified; the cross-checks of step, time and dt still hold), and without the per-particle
    fields fixed in time (radius, mass, species, material: those of ``particles/beads``).

- **1** (current, :data:`FORMAT_VERSION`): the layout of :mod:`tumbler.io.hdf5`'s docstring.
  Every item above is present as the writer makes it; a checkpoint slot holds every
  per-particle field the engine declares with role state or evaluation
  (:data:`tumbler.simulation.STATE_FIELDS`), each under its declared name (the ids as
  ``row_ids``, the engine's row order), in id order, with the declared dtype and shape (N,) or
  (N, components). The frames lack angular velocities only in a file upgraded from version 0
  whose frames had none. An ``h5md-nm`` export of version 1 has the layout
  :mod:`tumbler.io.export` describes (tumbler does not read those files back).

The config recorded with a run (``parameters``' ``config_toml``) is read by
:meth:`tumbler.presets.Config.from_record`: in files of every version, a recorded config
without ``contact.rolling_law`` is of the relative law (the default until it became
"own_spin"; configs written since always hold the key).

A per-particle field declared in C++ after a file was written is simply absent from that
file's checkpoints: it then takes the value the engine gives an added particle (the
:class:`tumbler.SimulationState` attribute is None). A new field needs no new version, and
the checksum of a slot covers every dataset it holds, whatever their names.

Readers see every version in the current layout through this module (the counts, the error
text, the materials, the box, q's parameters, the checkpoint's arrays with the defaults a
version-0 file implies). A resume rewrites an older file into a fresh current-version one
(:func:`upgrade`, applied by :func:`tumbler.io.rebuild.rebuild` to its copy before the copy
replaces the file), so writers only ever append to files of the current version. A file of a
version newer than :data:`FORMAT_VERSION` is refused, by every reader and by a resume, with one
line naming both versions (:class:`FormatVersionError`).

A change of layout that a reader of today would misread (a dataset renamed, moved or given
another meaning) makes the next version: :data:`FORMAT_VERSION` one up, the differences of the
previous one listed above, the reading functions here taught them, and :func:`upgrade` taught to
rewrite them.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from tumbler._provenance import VERSION
from tumbler.contact import RECORDED_ROLLING_LAW
from tumbler.io import h5md
from tumbler.recording import usable_filling_fraction
from tumbler.simulation import STATE_FIELDS, ParticleField

#: The format version this tumbler writes, and the newest it reads.
FORMAT_VERSION = 1
#: The root group's attribute holding it.
ATTRIBUTE = "format_version"
#: The group of the beads in /particles.
GROUP = "beads"
#: Bytes of the fixed-length status (``tumbler/status``).
STATUS_BYTES = 16
#: Bytes kept for the error text of a failed run (``tumbler/error``; longer texts are cut).
ERROR_BYTES = 2048
#: The statuses a run file can have.
STATUSES = ("running", "complete", "interrupted", "failed")


class FormatVersionError(ValueError):
    """A file of a format version newer than this tumbler reads (or an unreadable version)."""


class CorruptDataError(OSError):
    """Data in a run file fails its checksum or its cross-checks: it changed after it was
    written (a flipped bit, a torn write). The message names what and where."""


def _name(f: h5py.File, path: str | Path | None) -> str:
    return str(path) if path is not None else str(f.filename)


def stamp(f: h5py.File, version: int = FORMAT_VERSION) -> None:
    """Record ``version`` in ``f`` (the root group's ``format_version``)."""
    f.attrs.create(ATTRIBUTE, np.int64(version))


def version_of(f: h5py.File, path: str | Path | None = None) -> int:
    """The format version of ``f``: its ``format_version`` (0 without one). ValueError for a
    value that is no version number."""
    raw = f.attrs.get(ATTRIBUTE)
    if raw is None:
        return 0
    value = np.asarray(raw)
    if value.shape != () or value.dtype.kind not in "iu" or int(value) < 1:
        raise FormatVersionError(
            f"{_name(f, path)}: format_version = {raw!r} is not a format "
            "version (a whole number from 1)"
        )
    return int(value)


def check_version(f: h5py.File, path: str | Path | None = None) -> int:
    """:func:`version_of`, refusing a version newer than this tumbler reads
    (:class:`FormatVersionError`, one line naming both)."""
    version = version_of(f, path)
    if version > FORMAT_VERSION:
        raise FormatVersionError(
            f"{_name(f, path)} has file format version {version}, newer than this tumbler "
            f"({VERSION}) reads (versions 0 to {FORMAT_VERSION}): update tumbler to read it"
        )
    return version


def _damaged(f: h5py.File, what: str, version: int) -> CorruptDataError:
    return CorruptDataError(
        f"{_name(f, None)}: {what} is missing, which every file of format "
        f"version {version} holds: the file is damaged"
    )


def _text(value: Any) -> str:
    """A string value as str (h5py gives bytes for some string types)."""
    return value.decode("utf-8", errors="replace") if isinstance(value, bytes) else str(value)


# --------------------------------------------------------------------------- the run file
def committed(f: h5py.File) -> tuple[int, int] | None:
    """(samples, frames) the writer committed, or None (a version-0 file from before it
    counted: the datasets' extents)."""
    tb = f["tumbler"]
    if isinstance(tb.get("committed"), h5py.Dataset):
        n_samples, n_frames = (int(v) for v in tb["committed"][()])
        return n_samples, n_frames
    version = version_of(f)
    if version >= 1:
        raise _damaged(f, "tumbler/committed", version)
    counts = tb.attrs.get("committed")  # version 0: an attribute, or none
    return None if counts is None else (int(counts[0]), int(counts[1]))


def error_text(f: h5py.File) -> str:
    """Why a "failed" run stopped ("" otherwise, and for a version-0 file without the
    record)."""
    tb = f["tumbler"]
    if "error" not in tb:
        version = version_of(f)
        if version >= 1:
            raise _damaged(f, "tumbler/error", version)
        return ""
    value = tb["error"][()]
    return _text(value.rstrip(b"\0") if isinstance(value, bytes) else value)


def material(f: h5py.File) -> np.ndarray:
    """(N,) int32 material id of each bead, in id order (a version-0 file without them:
    every bead of material 0)."""
    beads = f[f"particles/{GROUP}"]
    if "material" in beads:
        return beads["material"][()].astype(np.int32)
    version = version_of(f)
    if version >= 1:
        raise _damaged(f, f"particles/{GROUP}/material", version)
    return np.zeros(beads["radius"].shape[0], dtype=np.int32)


def sort_every(f: h5py.File) -> int:
    """The run's ``sort_every`` (a version-0 file without it: 0, never sorted)."""
    attrs = f["parameters/simulation"].attrs
    if "sort_every" in attrs:
        return int(attrs["sort_every"])
    version = version_of(f)
    if version >= 1:
        raise _damaged(f, "parameters/simulation's sort_every", version)
    return 0


def contact_parameters(f: h5py.File) -> dict[str, Any]:
    """``parameters/contact`` as :class:`tumbler.ContactParams` keywords: numbers (None for the
    stored NaN of an unset one) and names. Without ``rolling_law`` (files from before it could
    be chosen) the run had the relative law, :data:`tumbler.contact.RECORDED_ROLLING_LAW`; a
    parameter added later is absent from older files and takes its default, which has not
    changed."""
    values: dict[str, Any] = {}
    for key, raw in f["parameters/contact"].attrs.items():
        if isinstance(raw, bytes | str):
            values[key] = _text(raw)
        else:
            value = float(raw)
            values[key] = None if math.isnan(value) else value
    values.setdefault("rolling_law", RECORDED_ROLLING_LAW)
    return values


#: The per-frame time series of /particles/beads a run file may hold.
FRAME_SERIES = ("position", "velocity", "angular_velocity", "image", "box/edges")


def frame_series(beads: h5py.Group) -> list[str]:
    """The per-frame time series this beads group holds (angular_velocity: not in the frames
    of a file from before they held it; box/edges: a fixed box in a version-0 file)."""
    return [name for name in FRAME_SERIES if isinstance(beads.get(name), h5py.Group)]


def has_angular_velocity_frames(beads: h5py.Group) -> bool:
    """Whether the frames hold angular velocities (not those of a file from before they did,
    nor of one upgraded from it: what was not recorded is not made up)."""
    return isinstance(beads.get("angular_velocity"), h5py.Group)


def box_edges(beads: h5py.Group, frames: Any = slice(None)) -> np.ndarray:
    """(k, 3) box edges [m] of the frames ``frames`` (an index array or a slice; a fixed box of
    a version-0 file: the same at each)."""
    edges = beads["box/edges"]
    if isinstance(edges, h5py.Group):
        return np.asarray(edges["value"][()])[frames]
    steps = np.arange(beads["position/step"].shape[0])[frames]
    return np.broadcast_to(np.asarray(edges[()], dtype=np.float64), (len(steps), 3)).copy()


def _earlier_q(par: h5py.Group) -> dict[str, Any]:
    """The parameters of q in a version-0 file from before they were recorded: the config's
    ``run.n_shells``, and the filling fraction measured by settling (else the config's)."""

    def attr(group: str, key: str):
        return par[group].attrs.get(key) if group in par else None

    params: dict[str, Any] = {}
    settled, target = attr("settle", "filling_fraction"), attr("config/fill", "filling_fraction")
    if settled is not None and math.isfinite(settled):
        params["filling_fraction"] = usable_filling_fraction(float(settled))
    elif target is not None:
        params["filling_fraction"] = float(target)
    if attr("config/run", "n_shells") is not None:
        params["n_shells"] = int(attr("config/run", "n_shells"))
    return params


def observer_class(f: h5py.File, name: str) -> str:
    """The class name the file records for observable ``name`` ("" if none)."""
    return _text(f[f"observables/{name}"].attrs.get("observer", ""))


def observer_parameters(f: h5py.File, name: str) -> dict[str, Any]:
    """The parameters of observable ``name`` as the file recorded them, with the defaults a
    version-0 file implies for q (module docstring)."""
    attrs = f[f"observables/{name}"].attrs
    params = json.loads(attrs["parameters"]) if "parameters" in attrs else {}
    if version_of(f) == 0 and observer_class(f, name) == "OrderParameter":
        if not params:
            params = _earlier_q(f["parameters"])
        params.setdefault("reference", "filling_fraction")
    return params


# --------------------------------------------------------------------------- checkpoints
#: The checkpoint datasets that are not per-particle fields of the engine's declaration: the
#: springs at the walls (per wall), between beads (as pairs of ids), the clock and the counts.
WALL_SPRINGS = ("wall_spring", "end_spring0", "end_spring1")
PAIR_SPRINGS = {"pair_spring_ids": (2, np.int64), "pair_spring": (3, np.float64)}
SCALARS = {
    "time": np.float64,
    "dt": np.float64,
    "step": np.int64,
    "n_samples": np.int64,
    "n_frames": np.int64,
}
#: The checksum's first datasets, in this order: those of version 0 (whose checksums are
#: computed so); any other dataset of a slot follows in the order of the names.
_DIGEST_FIRST = (
    "position",
    "velocity",
    "angular_velocity",
    "force",
    "torque",
    *WALL_SPRINGS,
    "image",
    "row_ids",
    *PAIR_SPRINGS,
    *SCALARS,
)


def checkpoint_name(field: ParticleField) -> str:
    """The dataset a checkpoint slot keeps ``field`` in: its declared name, and ``row_ids``
    for the ids (in id order they would be 0..N-1: the slot keeps the id of each engine row,
    the row order to restore)."""
    return "row_ids" if field.name == "id" else field.name


def _check_names() -> None:
    names = [checkpoint_name(f) for f in STATE_FIELDS]
    clash = set(names) & {*WALL_SPRINGS, *PAIR_SPRINGS, *SCALARS, "sha256"}
    if clash or len(set(names)) != len(names):
        raise ImportError(
            "the engine declares per-particle fields whose checkpoint names clash with the "
            f"checkpoint's other datasets: {sorted(clash) or names}"
        )


_check_names()


def slot_values(g: h5py.Group) -> dict[str, np.ndarray]:
    """Every dataset of a checkpoint slot but its checksum, as read."""
    return {
        name: np.asarray(g[name][()])
        for name in g
        if name != "sha256" and isinstance(g.get(name), h5py.Dataset)
    }


def slot_digest(values: dict[str, np.ndarray]) -> bytes:
    """The sha256 of a checkpoint slot: every dataset's name, type, shape and bytes (those of
    version 0 first, in their order; then the others by name)."""
    h = hashlib.sha256()
    rest = sorted(set(values) - set(_DIGEST_FIRST))
    for name in (*(n for n in _DIGEST_FIRST if n in values), *rest):
        a = np.ascontiguousarray(values[name])
        h.update(f"{name}:{a.dtype.str}:{a.shape};".encode())
        h.update(a.tobytes())
    return h.hexdigest().encode("ascii")


def stored_digest(f: h5py.File, g: h5py.Group) -> bytes | None:
    """A slot's stored checksum; None for a version-0 slot without one (not verified)."""
    if "sha256" in g:
        return bytes(g["sha256"][()])
    version = version_of(f)
    if version >= 1:
        raise _damaged(f, f"{g.name}/sha256", version)
    return None


def checkpoint_arrays(f: h5py.File, values: dict[str, np.ndarray]) -> dict[str, Any]:
    """A checkpoint slot's datasets (``values``, id order) in the current layout: every
    per-particle field by its checkpoint name (:func:`checkpoint_name`), None for one the slot
    does not hold (declared after the file was written), the wall springs, the pair springs,
    the clock and the counts. A version-0 slot's absent datasets get the defaults that version
    implies (module docstring): row_ids 0..N-1, no pair springs, the fields fixed in time from
    ``particles/beads``."""
    beads = f[f"particles/{GROUP}"]
    n = int(beads["radius"].shape[0])
    out: dict[str, Any] = dict(values)
    v0 = version_of(f) == 0
    for field in STATE_FIELDS:
        name = checkpoint_name(field)
        if name in out:
            continue
        if v0 and name == "row_ids":
            out[name] = np.arange(n, dtype=np.int64)
        elif v0 and isinstance(beads.get(field.name), h5py.Dataset):  # fixed in time
            out[name] = beads[field.name][()].astype(field.dtype)
        else:
            out[name] = None
    for name, (width, dtype) in PAIR_SPRINGS.items():
        if name not in out:
            if not v0:
                raise _damaged(f, f"a checkpoint's {name}", version_of(f))
            out[name] = np.zeros((0, width), dtype=dtype)
    return out


def _slot_dataset(g: h5py.Group, name: str, value: np.ndarray) -> None:
    """Create dataset ``name`` of a checkpoint slot for ``value`` (the pair springs: rows that
    grow and shrink from checkpoint to checkpoint)."""
    if name in PAIR_SPRINGS:
        width, dtype = PAIR_SPRINGS[name]
        g.create_dataset(
            name,
            shape=(len(value), width),
            maxshape=(None, width),
            dtype=dtype,
            chunks=(256, width),
            data=value if len(value) else None,
        )
    else:
        g.create_dataset(name, data=value, dtype=value.dtype)


def require_slot_datasets(g: h5py.Group, state: dict[str, np.ndarray]) -> None:
    """Give checkpoint slot ``g`` a dataset for each array of ``state`` it does not hold yet (a
    field declared after the file was written)."""
    for name, value in state.items():
        if name not in g:
            _slot_dataset(g, name, np.asarray(value))


def create_slot(g: h5py.Group, n: int) -> None:
    """The datasets of an empty checkpoint slot for ``n`` beads (current layout)."""
    for field in STATE_FIELDS:
        g.create_dataset(checkpoint_name(field), shape=field.shape(n), dtype=field.dtype)
    for name in WALL_SPRINGS:
        g.create_dataset(name, shape=(n, 3), dtype=np.float64)
    for name, (width, dtype) in PAIR_SPRINGS.items():
        _slot_dataset(g, name, np.zeros((0, width), dtype=dtype))
    for name, dtype in SCALARS.items():
        g.create_dataset(name, shape=(), dtype=dtype)
    g.create_dataset("sha256", data=np.bytes_(b""), dtype="S64")


def checkpoint_bytes(n: int) -> int:
    """Bytes of one checkpoint slot of ``n`` beads, roughly."""
    per = sum(f.components * f.dtype.itemsize for f in STATE_FIELDS) + 8 * 3 * len(WALL_SPRINGS)
    return n * per + 8 * len(SCALARS) + 64


# --------------------------------------------------------------------------- the upgrade
def _fixed_string(tb: h5py.Group, name: str, text: str, size: int) -> None:
    if name in tb:
        del tb[name]
    data = np.bytes_(text.encode("utf-8", errors="replace")[:size])
    tb.create_dataset(name, data=data, dtype=f"S{size}")


def upgrade(f: h5py.File, point: tuple[int, int, int, int]) -> None:
    """Rewrite ``f``, a fresh writable copy of an older run file, into the current layout, as
    the file to continue from checkpoint ``point`` = (slot, step, n_samples, n_frames)
    (:func:`tumbler.io.hdf5.resume_point`'s, already verified; the copy's series cut to its
    counts). :func:`tumbler.io.rebuild.rebuild` calls it on its copy before the copy replaces
    the file, so a kill leaves the old file or the upgraded one, never a mixture.

    The checkpoint continued from is checked against its checksum again (OSError if it fails
    in the copy), given the datasets version 0 lacked (their defaults,
    :func:`checkpoint_arrays`) and a new checksum; the other slot is marked unwritten (the
    next checkpoint goes there). The version is stamped last."""
    version = check_version(f)
    if version == FORMAT_VERSION:
        return
    slot, _, n_samples, n_frames = point
    beads = f[f"particles/{GROUP}"]
    position = beads["position"]
    for name in ("velocity", "angular_velocity", "image"):  # hard links to position's
        if isinstance(beads.get(name), h5py.Group):
            h5md.link_step_time(beads[name], position)
    edges = beads.get("box/edges")
    if isinstance(edges, h5py.Dataset):  # a fixed box: the same edges at every frame
        value = box_edges(beads)
        del beads["box/edges"]
        g = h5md.time_series(beads["box"], "edges", (3,), np.float64, "m")
        g["value"].resize(len(value), axis=0)
        if len(value):
            g["value"][...] = value
        h5md.link_step_time(g, position)
    if "material" not in beads:
        beads.create_dataset("material", data=material(f))
    sim = f["parameters/simulation"].attrs
    if "sort_every" not in sim:
        sim["sort_every"] = 0
    names = json.loads(f["parameters/run"].attrs["observers"])
    for name in names:
        if observer_class(f, name) == "OrderParameter":
            f[f"observables/{name}"].attrs["parameters"] = json.dumps(observer_parameters(f, name))
    tb = f["tumbler"]
    if "committed" in tb.attrs:
        del tb.attrs["committed"]
    if not isinstance(tb.get("committed"), h5py.Dataset):
        tb.create_dataset("committed", data=np.array([n_samples, n_frames], dtype=np.int64))
    else:
        tb["committed"][...] = np.array([n_samples, n_frames], dtype=np.int64)
    if tb["status"].dtype.kind != "S":
        status = _text(tb["status"][()])
        _fixed_string(tb, "status", status if status in STATUSES else "running", STATUS_BYTES)
    if "error" not in tb or tb["error"].dtype.kind != "S":
        _fixed_string(tb, "error", error_text(f), ERROR_BYTES)
    ck = tb["checkpoint"]
    g = ck[f"slot{slot}"]
    values = slot_values(g)
    stored = stored_digest(f, g)
    if stored is not None and stored != slot_digest(values):
        raise OSError(
            f"{f.filename}: checkpoint slot{slot} fails its checksum in the copy made "
            "to upgrade the file; the file was left as it was"
        )
    arrays = checkpoint_arrays(f, values)
    for name, a in arrays.items():
        if name not in g and a is not None:
            _slot_dataset(g, name, np.asarray(a))
    if "sha256" not in g:
        g.create_dataset("sha256", data=np.bytes_(b""), dtype="S64")
    g["sha256"][()] = np.bytes_(slot_digest(slot_values(g)))
    other = ck[f"slot{1 - slot}"]
    if "sha256" in other:
        other["sha256"][()] = np.bytes_(b"")
    else:
        other.create_dataset("sha256", data=np.bytes_(b""), dtype="S64")
    ck["active"][...] = np.array(point, dtype=np.int64)
    stamp(f)
