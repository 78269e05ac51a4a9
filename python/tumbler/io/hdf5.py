"""HDF5 trajectories in the H5MD layout, with checkpoints for an exact restart.

Layout (H5MD 1.1, https://www.nongnu.org/h5md/)::

    /                          attrs: format_version = 1 (tumbler.io.format: the versions, and
                               how a file of an older one is read and upgraded)
    /h5md                      version, author, creator, modules/units (see tumbler.io.h5md)
    /particles/beads/box       dimension = 3, boundary = (none, none, periodic),
                               edges/{value (T, 3) [m], step, time}
    /particles/beads/position/{value (T, N, 3) [m], step (T,), time (T,) [s]}
    /particles/beads/velocity/{value (T, N, 3) [m/s], step, time}
    /particles/beads/angular_velocity/{value (T, N, 3) [rad/s], step, time}  (absent only in a
                               file upgraded from one whose frames did not hold it)
    /particles/beads/image/{value (T, N, 3) periodic images crossed (z only), step, time}
    (the step and time of velocity, angular_velocity, image and box/edges are hard links to
    position's)
    /particles/beads/{species (N,), material (N,), radius (N,) [m], mass (N,) [kg]}   fixed in
                               time (material: an index into parameters/materials)
    (every per-particle array, frames and checkpoints included, is in particle-id order: row k
    is the particle added k-th, whatever order the engine keeps its rows in, see sort_every)
    /observables/<name>/{value (M, ...), step (M,), time (M,) [s]}      every sample
    /parameters                attrs: tumbler_version, git_commit, config_toml, created
    /parameters/{drum, contact, simulation, run, settle}                attrs (SI)
    /parameters/start_from     attrs: the bed a run started from (source file, frame, time,
                               the source's git commit...; only such runs, see
                               tumbler.experiment.from_config's start_from)
    /tumbler/checkpoint/slot0|slot1/...  the full state at the last samples (two slots, so
                               that a kill while writing one leaves the other valid), in id
                               order: every per-particle field the engine declares with role
                               state or evaluation (tumbler.simulation.STATE_FIELDS: position,
                               velocity, ..., radius, mass, species, material, image), each
                               under its declared name, (N,) or (N, components) of its dtype,
                               except the ids: row_ids (N,), the engine's row order at that
                               step; wall_spring, end_spring0, end_spring1 (N, 3) [m]: the
                               springs at the cylinder and the end walls; pair_spring_ids
                               (m, 2), pair_spring (m, 3) [m]: the tangential springs between
                               beads (Hertz-Mindlin; m = 0 for the linear law); time, dt, step,
                               n_samples, n_frames; and sha256: the checksum of every other
                               dataset of the slot, written last, checked on every load
    /tumbler/checkpoint/active  [slot, step, n_samples, n_frames], written after the slot
    /tumbler/committed          [n_samples, n_frames] complete on disk
    /tumbler/status             "running" | "complete" | "interrupted" | "failed", a fixed-length
                               string overwritten in place
    /tumbler/error              why a "failed" run stopped ("" otherwise), fixed length
    /tumbler/xdmf               per-frame views for the XDMF sidecar (see tumbler.io.xdmf)

Files of an older format version (tumbler.io.format) are read through the same functions, which
present them in this layout; a resume rewrites such a file into a fresh one of this layout first.
A file of a newer version is refused, in one line.

The frame and observable series carry HDF5's fletcher32 checksum per chunk: a chunk changed on
disk after it was written is an error on read (:class:`CorruptDataError`), never data.

The file is flushed after every sample and fsynced before the counts that vouch for the sample
and before a checkpoint is made active: a run killed at any time (SIGKILL, a power loss) leaves
a readable file holding every sample committed before, and ``resume`` continues it bitwise
exactly. Every record a writer changes in place (status, counts, active checkpoint) has a fixed
size, so that a write torn by a kill cannot damage the file's structure. After a failed write
(a full disk) the writer's HDF5 handle is abandoned without writing anything more through it
(what HDF5 still held could overwrite good data); the file is reopened to record "failed" and
the counts of the rows verified on disk, and a resume copies it into a fresh file first.

With ``sort_every > 0`` the engine reorders its rows in memory; the checkpoint keeps that row
order (``row_ids``) and the restart rebuilds it, because the next sort (a stable sort by cell)
and the order of the force sums depend on it. Checkpoints are then taken only at steps that are
multiples of ``sort_every`` (the last such step at or before each sample): the restarted engine
sorts and rebuilds its neighbour list at its first step exactly as the uninterrupted run does,
so that even the split of the particles between several threads (reset at each rebuild) is the
same. See docs/experiments.md for what holds with several threads and ``sort_every = 0``.
"""

from __future__ import annotations

import atexit
import datetime
import json
import math
import os
import shutil
import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from tumbler._provenance import VERSION, git_commit
from tumbler.contact import ContactParams
from tumbler.drum import Drum
from tumbler.io import format as fmt
from tumbler.io import h5md
from tumbler.io.format import (
    ERROR_BYTES,
    FORMAT_VERSION,
    STATUS_BYTES,
    CorruptDataError,
    FormatVersionError,
    check_version,
)
from tumbler.io.locking import (
    OutputLock,
    check_free_space,
    check_writable,
    partial_path,
    remove_stale_partial,
)
from tumbler.io.rebuild import rebuild
from tumbler.io.xdmf import write_xdmf
from tumbler.materials import COEFFICIENTS, table_arrays, table_from_arrays
from tumbler.recording import Observer, OutputWriteError, RunPlan, rebuild_observer
from tumbler.setup.filling import SettleReport
from tumbler.simulation import STATE_FIELDS, Simulation, SimulationState

GROUP = fmt.GROUP


def _by_id(values, ids: np.ndarray, dtype=None) -> np.ndarray:
    """A copy of the per-row array ``values`` in particle-id order: ``out[ids[k]] = values[k]``."""
    a = np.asarray(values, dtype=dtype)
    out = np.empty_like(a)
    out[ids] = a
    return out


_frame_series = fmt.frame_series


def _row_ids(sim: Simulation) -> np.ndarray:
    """The id of the particle in each engine row (a copy)."""
    return np.array(sim.ids, dtype=np.int64)


def _frame(sim: Simulation, ids: np.ndarray) -> dict[str, np.ndarray]:
    """Positions, velocities, angular velocities and images in id order."""
    return {
        "position": _by_id(sim.positions, ids),
        "velocity": _by_id(sim.velocities, ids),
        "angular_velocity": _by_id(sim.angular_velocities, ids),
        "image": _by_id(sim.images, ids, np.int64),
    }


def _state(sim: Simulation) -> dict[str, np.ndarray]:
    """The checkpoint: the full state (:meth:`Simulation.state`) in id order: every
    per-particle field of :data:`tumbler.simulation.STATE_FIELDS` by its checkpoint name
    (:func:`tumbler.io.format.checkpoint_name`; the ids as ``row_ids``, the engine's row order),
    the wall springs and the springs between beads."""
    st = sim.state()
    ids = np.asarray(st.ids, dtype=np.int64)
    state: dict[str, np.ndarray] = {}
    for field in STATE_FIELDS:
        rows = getattr(st, field.view)
        name = fmt.checkpoint_name(field)
        state[name] = ids if name == "row_ids" else _by_id(rows, ids, field.dtype)
    for name, rows in zip(fmt.WALL_SPRINGS, (st.wall_springs, *st.end_wall_springs), strict=True):
        state[name] = _by_id(rows, ids)
    # The springs between beads (Hertz-Mindlin), their pairs as particle ids.
    state["pair_spring_ids"] = ids[st.pair_spring_pairs].reshape(-1, 2)
    state["pair_spring"] = st.pair_springs.reshape(-1, 3)
    for name in MESH_STATE:  # the mesh wall, if the drum has one (no rows: not by id)
        if getattr(st, name) is not None:
            state[name] = np.asarray(getattr(st, name), dtype=np.float64)
    return state


#: The mesh wall's checkpoint datasets (SimulationState's attributes of the same names).
MESH_STATE = ("mesh_triangles", "mesh_motion", "mesh_pose")


_time_series = h5md.time_series


def _append_row(group: h5py.Group, value: Any, step: int, time: float) -> None:
    ds = group["value"]
    n = ds.shape[0]
    ds.resize(n + 1, axis=0)
    _write(ds, n, value)
    h5md.extend_step_time(group, step, time)  # step, time: unless hard links already extended


def _write(ds: h5py.Dataset, index: Any, value: Any) -> None:
    """``ds[index] = value``, then flush the dataset, so that a failed write (a full disk)
    raises here. Without the flush, chunked data waits in the dataset's cache and a failure
    surfaces only when the Dataset object is freed, where h5py can only print it."""
    ds[index] = value
    ds.flush()


#: What ``Trajectory.status`` says of a status record that cannot be read (a file of format
#: version 0, whose status had no fixed length, killed inside its write).
UNKNOWN_STATUS = "unknown"


class ResumeWarning(UserWarning):
    """A resume that continues the file, but not bitwise as the original run would have."""


def fsync_file(f: h5py.File) -> None:
    """Flush ``f`` and fsync its file: what was written is on the disk, not only in the
    operating system's cache (a power loss keeps it)."""
    f.flush()
    if f.driver == "sec2":  # its handle is the file descriptor
        os.fsync(f.id.get_vfd_handle())
        return
    fd = os.open(f.filename, os.O_RDONLY)  # fsync covers the file, whichever descriptor
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def fsync_dir(path: Path) -> None:
    """fsync the directory holding ``path``: a rename into it survives a power loss."""
    try:
        fd = os.open(Path(path).parent, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems cannot fsync a directory; nothing more can be done there
    finally:
        os.close(fd)


def _abandon(f: h5py.File, name: str | None = None) -> None:
    """Close ``f`` without letting HDF5 write anything more into its file. After a failed write
    HDF5's cached metadata may describe chunks that never reached the disk, and flushing it
    (which closing does) has overwritten the index of good rows (a frame read back as zeros).
    So the file descriptor is first pointed at /dev/null: whatever HDF5 still writes goes
    nowhere, and the file keeps what the last successful flush put there."""
    name = str(f.filename) if name is None else name
    try:
        if f.driver != "sec2":
            raise OSError("no file descriptor")
        fd = f.id.get_vfd_handle()
        null = os.open(os.devnull, os.O_RDWR)
        try:
            os.dup2(null, fd)
        finally:
            os.close(null)
    except Exception:  # noqa: BLE001 - closing must go on whatever state h5py is in
        pass
    try:
        opened = {oid.id for oid in h5py.h5f.get_obj_ids(f.id, h5py.h5f.OBJ_ALL)}
    except Exception:  # noqa: BLE001
        opened = set()
    opened.add(f.id.id)
    try:
        f.close()
        return
    except Exception:  # noqa: BLE001 - HDF5 reports the writes that failed
        pass
    # The close failed (even /dev/null refused the writes). HDF5 then holds objects it could
    # not close, and closing one of them again (h5py does when its Python object is freed,
    # e.g. with the error's traceback) crashed the interpreter: a segfault after a persistent
    # ENOSPC. So every h5py object of those ids is locked (h5py never releases a locked id)
    # and the file is kept; the process leaves them to the operating system.
    import gc

    stuck = opened  # those h5py tried to close and could not (listed before, not after)
    for obj in gc.get_objects():  # the h5py objects (their ids are not tracked by gc)
        if isinstance(obj, h5py._objects.ObjectID):
            oid = obj
        elif isinstance(obj, h5py._hl.base.CommonStateObject):
            oid = getattr(obj, "_id", None)
        else:
            continue
        if isinstance(oid, h5py._objects.ObjectID) and oid.id in stuck:
            oid.locked = True
    if not _ABANDONED:  # HDF5's own clean-up at exit would close them, and crash
        atexit.register(_exit_without_hdf5_cleanup)
    _ABANDONED.append(f)
    _ABANDONED_NAMES.append(name)


def _exit_without_hdf5_cleanup() -> None:
    """At exit after a close that failed (see :func:`_abandon`): end the process before HDF5's
    clean-up touches the objects it could not close (a segfault), with exit status 1."""
    names = ", ".join(sorted(set(_ABANDONED_NAMES)))
    print(
        f"tumbler: HDF5 could not close {names} after its writes failed; exiting without "
        "HDF5's clean-up (exit status 1)",
        file=sys.stderr,
    )
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(1)


#: Files whose close failed after a failed write (see :func:`_abandon`).
_ABANDONED: list[h5py.File] = []
_ABANDONED_NAMES: list[str] = []


def _set_status(tb: h5py.Group, status: str) -> None:
    """Overwrite ``tumbler/status`` in place (fixed length)."""
    ds = tb["status"]
    _write(ds, (), np.bytes_(status.encode("ascii")[: ds.dtype.itemsize]))


def read_status(f: h5py.File) -> str:
    """The file's status; :data:`UNKNOWN_STATUS` if its record cannot be read."""
    try:
        value = f["tumbler/status"][()]
    except (OSError, KeyError, RuntimeError, ValueError):
        return UNKNOWN_STATUS
    if isinstance(value, bytes):
        value = value.rstrip(b"\0").decode("ascii", errors="replace")
    text = str(value)
    return text if text in fmt.STATUSES else UNKNOWN_STATUS


#: (samples, frames) the writer committed, or None (a version-0 file from before it counted).
read_committed = fmt.committed


def _set_error(tb: h5py.Group, text: str) -> None:
    """Record ``text`` in ``tumbler/error`` (in place)."""
    _write(tb["error"], (), np.bytes_(text.encode("utf-8", errors="replace")[:ERROR_BYTES]))


def _text(value: Any) -> str:
    """A string dataset's value as str (h5py gives bytes for some string types)."""
    return value.decode() if isinstance(value, bytes) else str(value)


def stored_config(f: h5py.File) -> str:
    """The TOML text of the config a run file was made with ("" if it was made without)."""
    return _text(f["parameters"].attrs.get("config_toml", ""))


def _commit(f: h5py.File, n_samples: int, n_frames: int) -> None:
    """Record how many samples and frames the file holds complete, after an fsync that put them
    on disk. Readers trust these counts, not the datasets' extents: HDF5 writes its metadata in
    no fixed order, so a run killed half-way through a sample can leave a dataset one row
    longer than the data on disk (its last chunk past the file's end). The counts reach the
    disk with a later flush, so after a kill they can lag the data but never lead it. They are
    kept in a dataset overwritten in place (a torn write cannot move anything)."""
    _write(f["tumbler/committed"], ..., np.array([n_samples, n_frames], dtype=np.int64))


_slot_digest = fmt.slot_digest
_slot_values = fmt.slot_values


def check_slot(path: Path, f: h5py.File, slot: int) -> dict[str, np.ndarray]:
    """The datasets of checkpoint ``slot``, verified: its checksum (a version-0 slot without
    one: not) and its dt against the run's (its step and time: :func:`_check_grid`).
    CorruptDataError naming what does not hold."""
    g = f[f"tumbler/checkpoint/slot{slot}"]
    where = f"{path}: checkpoint slot{slot}"
    try:
        values = _slot_values(g)
        stored = fmt.stored_digest(f, g)
    except CorruptDataError:
        raise
    except (OSError, RuntimeError) as err:
        raise CorruptDataError(
            f"{where} cannot be read ({err}): the file is damaged; it is not resumed"
        ) from None
    if stored is not None and stored != _slot_digest(values):
        raise CorruptDataError(
            f"{where} (step {int(values['step'])}) fails its checksum: the file changed after "
            "it was written (a flipped bit, a torn write); it is not resumed. Start the run "
            "again, or read its frames (each checked on read)"
        )
    dt = float(values["dt"])
    run_dt = float(f["parameters/simulation"].attrs["dt"])
    if dt != run_dt:
        raise CorruptDataError(
            f"{where}: dt = {dt!r} s, but the run's is {run_dt!r} s; it is not resumed"
        )
    return values


def _truncate(group: h5py.Group, n: int) -> None:
    for name in ("value", "step", "time"):
        group[name].resize(n, axis=0)


def estimated_size(n_particles: int, n_samples: int, frame_every: int, n_observers: int) -> float:
    """Bytes a run's file will take, roughly: frames (positions, velocities, angular
    velocities: float64; images: int32), scalar observables with their step and time, the two
    checkpoint slots, headers."""
    frames = math.ceil(n_samples / frame_every)
    per_frame = n_particles * 3 * (8 + 8 + 8 + 4) + 3 * 16
    per_sample = (n_observers + 1) * (8 + 8 + 8)
    checkpoints = 2 * fmt.checkpoint_bytes(n_particles)
    return float(frames) * per_frame + float(n_samples) * per_sample + checkpoints + 2e5


def _allocated_rows(ds: h5py.Dataset, n: int) -> int:
    """How many of the first ``n`` rows of the series ``ds`` lie in chunks allocated on disk
    (a chunk missing from the index reads as the fill value: zeros, not data)."""
    rows = ds.chunks[0]
    starts = set()
    for i in range(ds.id.get_num_chunks()):
        info = ds.id.get_chunk_info(i)
        if info.byte_offset is not None and info.size > 0:
            starts.add(info.chunk_offset[0])
    for k in range(n):
        if (k // rows) * rows not in starts:
            return k
    return n


def _readable_rows(ds: h5py.Dataset, start: int, n: int) -> int:
    """How many of the first ``n`` rows can be read, those from ``start`` on read and checked
    (fletcher32) row by row; the rows before are taken as they are."""
    for k in range(start, n):
        try:
            ds[k]
        except (OSError, RuntimeError):
            return k
    return n


def verified_counts(f: h5py.File, check_from: tuple[int, int] = (0, 0)) -> tuple[int, int]:
    """(samples, frames) of ``f`` whose rows are on disk: the committed counts, cut to the rows
    every series holds allocated, and readable with their checksums from ``check_from``
    (samples, frames) on."""
    beads = f[f"particles/{GROUP}"]
    committed = read_committed(f)
    names = json.loads(f["parameters/run"].attrs["observers"])
    series = [(f"observables/{name}", 0) for name in names]
    series += [(f"particles/{GROUP}/{name}", 1) for name in _frame_series(beads)]
    counts = list(committed) if committed is not None else [None, None]
    for group, which in series:
        for part in ("value", "step", "time"):
            ds = f[group][part]
            n = ds.shape[0] if counts[which] is None else min(counts[which], ds.shape[0])
            n = _allocated_rows(ds, n)
            counts[which] = _readable_rows(ds, min(check_from[which], n), n)
    return tuple(int(c or 0) for c in counts)  # type: ignore[return-value]


class TrajectoryWriter:
    """Writes one run into an H5MD file; see the module docstring for the layout."""

    def __init__(
        self, path: Path, handle: h5py.File, observers: list, lock: OutputLock | None = None
    ) -> None:
        self.path = path
        self.file = handle
        self.observers = observers
        self._frames_since_xdmf = 0
        self.write_failed = False
        self.lock = lock  #: released by close (None: the caller holds the output's lock)

    # ----------------------------------------------------------------- creation
    @classmethod
    def create(
        cls,
        path,
        sim,
        observers,
        steps_per_sample: int,
        frame_every: int = 1,
        end_step: int | None = None,
        author: str | None = None,
        config=None,
        settle_report: SettleReport | None = None,
        start_from: dict[str, Any] | None = None,
    ) -> TrajectoryWriter:
        """Create (replace) ``path`` for a run of ``sim`` recording ``observers``. ``author``:
        the H5MD author, "Name" or "Name <email>" (default ``$TUMBLER_AUTHOR``, else the login
        name). ``config``: the experiment's config (anything with ``to_toml()`` and
        ``to_dict()``, a :class:`tumbler.presets.Config`), stored in ``parameters``;
        ``settle_report``: how the bed was settled, stored in ``parameters/settle``;
        ``start_from``: where the bed came from (scalar attributes), ``parameters/start_from``.

        The observers are called once first (their values give the datasets' shapes), before
        any file is touched. The file is then written under a temporary name in the same
        directory (:func:`tumbler.io.locking.partial_path`) and renamed onto ``path`` only once
        complete and flushed: an existing ``path`` is never truncated, and a kill during
        creation leaves it as it was. The caller holds the output's lock
        (:class:`tumbler.io.locking.OutputLock`)."""
        path = Path(path)
        probe = {o.name: np.asarray(o(sim)) for o in observers}
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = partial_path(path)
        remove_stale_partial(path)  # a killed writer's (the caller holds the lock)
        f = h5py.File(partial, "x")  # exclusively: never through a link planted there
        try:
            cls._layout(
                f,
                sim,
                observers,
                probe,
                steps_per_sample,
                frame_every,
                end_step,
                author,
                config,
                settle_report,
                start_from,
            )
            fsync_file(f)  # on disk before its name says it exists
            os.replace(partial, path)
            fsync_dir(path)
        except BaseException:
            f.close()
            partial.unlink(missing_ok=True)
            raise
        writer = cls(path, f, observers)
        writer.write_xdmf()
        return writer

    @staticmethod
    def _layout(
        f,
        sim,
        observers,
        probe,
        steps_per_sample,
        frame_every,
        end_step,
        author=None,
        config=None,
        settle_report=None,
        start_from=None,
    ) -> None:
        """The groups, datasets and parameters of a new file (see the module docstring)."""
        n = sim.n_particles
        fmt.stamp(f)
        h5md.write_header(f, author)

        beads = f.create_group(f"particles/{GROUP}")
        box = beads.create_group("box")
        box.attrs["dimension"] = 3
        box.attrs["boundary"] = h5md.fixed_strings(
            ["none", "none", "none" if sim.drum.end_walls else "periodic"]
        )
        position = _time_series(beads, "position", (n, 3), np.float64, "m")
        for name, shape, dtype, unit in (
            ("velocity", (n, 3), np.float64, "m s-1"),
            ("angular_velocity", (n, 3), np.float64, "rad s-1"),
            ("image", (n, 3), np.int32, ""),
            ("box/edges", (3,), np.float64, "m"),
        ):
            h5md.link_step_time(_time_series(beads, name, shape, dtype, unit), position)
        ids = _row_ids(sim)
        beads.create_dataset("species", data=_by_id(sim.species, ids, np.int32))
        # each bead's material id: an index into parameters/materials
        beads.create_dataset("material", data=_by_id(sim.material, ids, np.int32))
        h5md.set_unit(beads.create_dataset("radius", data=_by_id(sim.radii, ids)), "m")
        h5md.set_unit(beads.create_dataset("mass", data=_by_id(sim.masses, ids)), "kg")

        obs_group = f.create_group("observables")
        for o in observers:
            value = probe[o.name]
            dtype = (
                np.float64 if value.dtype.kind in "fc" or value.dtype.kind == "b" else value.dtype
            )
            g = _time_series(obs_group, o.name, value.shape, dtype, getattr(o, "unit", ""))
            g.attrs["observer"] = type(o).__name__
            params = o.parameters() if isinstance(o, Observer) else {}
            if params:
                g.attrs["parameters"] = json.dumps(params)

        par = f.create_group("parameters")
        par.attrs["tumbler_version"] = VERSION
        par.attrs["git_commit"] = git_commit()
        par.attrs["created"] = datetime.datetime.now(datetime.timezone.utc).isoformat()
        cfg = config
        par.attrs["config_toml"] = cfg.to_toml() if cfg is not None else ""
        if cfg is not None:
            for section, values in cfg.to_dict().items():
                if isinstance(values, dict):
                    g = par.require_group(f"config/{section}")
                    for k, v in values.items():  # a material is a table of its own: JSON
                        g.attrs[k] = json.dumps(v) if isinstance(v, (dict, list)) else v
                elif isinstance(values, list):
                    par.require_group("config").attrs[section] = json.dumps(values)
                else:
                    par.require_group("config").attrs[section] = values
        d = par.create_group("drum")
        for k in ("diameter", "length", "rpm", "end_walls"):
            d.attrs[k] = getattr(sim.drum, k)
        c = par.create_group("contact")
        for k, v in asdict(sim.contact).items():
            c.attrs[k] = np.nan if v is None else v
        if sim._engine.has_materials:  # the pair table, resolved, as the engine has it
            m = par.create_group("materials")
            for k, v in table_arrays(sim._engine.materials).items():
                m.create_dataset(k, data=v)
            m.attrs["coefficients"] = json.dumps(COEFFICIENTS)
        s = par.create_group("simulation")
        s.attrs["gravity"] = sim.gravity
        s.attrs["seed"] = sim.seed
        s.attrs["dt"] = sim.dt
        s.attrs["skin"] = sim.skin
        s.attrs["n_particles"] = n
        s.attrs["sort_every"] = int(sim.sort_every)
        if getattr(sim, "threads", None) is not None:  # a resume with another count warns
            s.attrs["threads"] = int(sim.threads)
        r = par.create_group("run")
        r.attrs["steps_per_sample"] = int(steps_per_sample)
        r.attrs["sample_interval"] = steps_per_sample * sim.dt
        r.attrs["frame_every"] = int(frame_every)
        r.attrs["start_step"] = sim.step_count
        r.attrs["end_step"] = int(end_step) if end_step is not None else -1
        r.attrs["observers"] = json.dumps([o.name for o in observers])
        if settle_report is not None:
            st = par.create_group("settle")
            for k, v in asdict(settle_report).items():
                st.attrs[k] = v
        if start_from is not None:
            par.create_group("start_from").attrs.update(start_from)

        tb = f.create_group("tumbler")
        # Fixed sizes, overwritten in place: a kill inside one of these writes tears at most
        # its own bytes (a variable-length string lives in a heap block of its own, and a torn
        # update of it made the whole file unreadable).
        tb.create_dataset("committed", data=np.zeros(2, dtype=np.int64))
        tb.create_dataset("status", data=np.bytes_(b"running"), dtype=f"S{STATUS_BYTES}")
        # Fixed size and written now, so that recording an error later needs no new space in
        # the file (the disk may be full by then).
        tb.create_dataset("error", data=np.bytes_(b""), dtype=f"S{ERROR_BYTES}")
        ck = tb.create_group("checkpoint")
        for slot in (0, 1):
            fmt.create_slot(ck.create_group(f"slot{slot}"), n)
        ck.create_dataset("active", data=np.array([-1, -1, 0, 0], dtype=np.int64))

    @classmethod
    def reopen(cls, path, observers, threads: int | None = None) -> TrajectoryWriter:
        """Open an existing file to append, dropping samples newer than its checkpoint. A file
        its writer did not close cleanly ("running", "failed", a "complete" one short of its
        samples, an unreadable status) or of an older format version is first copied into a
        fresh file (:func:`tumbler.io.rebuild.rebuild`; an older one upgraded to the current
        layout in that copy, :func:`tumbler.io.format.upgrade`): appending in place to a file
        whose last writes failed has failed again ("free block size is zero?") and corrupted
        groups. ``threads``: the continuation's thread count, recorded."""
        path = Path(path)
        with h5py.File(path, "r", locking=False) as f:
            plan = resume_point(path, f)  # refuses a newer format version
            old = fmt.version_of(f) < FORMAT_VERSION
        slot, step, n_samples, n_frames = plan["active"]
        if plan["rebuild"] or old:
            status = np.array(b"running", dtype=f"S{STATUS_BYTES}")  # the old may be unreadable
            rebuild(
                path,
                lambda group: (
                    n_samples
                    if group.startswith("/observables/")
                    else n_frames
                    if group.startswith(f"/particles/{GROUP}")
                    else None
                ),
                replace={"/tumbler/status": status},
                finish=lambda copy: fmt.upgrade(copy, plan["active"]),
            )
        f = h5py.File(path, "a")
        try:
            names = json.loads(f["parameters/run"].attrs["observers"])
            if [o.name for o in observers] != names:
                raise ValueError(
                    f"{path} records the observers {names}; resume with the same "
                    f"ones, not {[o.name for o in observers]}"
                )
            tb = f["tumbler"]
            for name in names:
                _truncate(f[f"observables/{name}"], n_samples)
            for name in _frame_series(f[f"particles/{GROUP}"]):
                _truncate(f[f"particles/{GROUP}/{name}"], n_frames)
            _write(tb["checkpoint/active"], ..., np.array(plan["active"], dtype=np.int64))
            if threads is not None:
                f["parameters/simulation"].attrs["threads"] = int(threads)
            _set_error(tb, "")  # of an earlier, failed attempt
            _set_status(tb, "running")
            fsync_file(f)
            _commit(f, n_samples, n_frames)
            f.flush()
        except BaseException:
            f.close()
            raise
        return cls(path, f, observers)

    # ----------------------------------------------------------------- writing
    @property
    def n_samples(self) -> int:
        names = json.loads(self.file["parameters/run"].attrs["observers"])
        if names:
            return self.file[f"observables/{names[0]}/step"].shape[0]
        return int(self.file["tumbler/checkpoint/active"][2])

    @property
    def n_frames(self) -> int:
        return self.file[f"particles/{GROUP}/position/step"].shape[0]

    def _failed(self, err: Exception, sim) -> OutputWriteError:
        """The error a failed write stops the run with. The samples after the last checkpoint
        are not to be trusted any more: :meth:`close` drops them."""
        self.write_failed = True
        ck = self.file["tumbler/checkpoint/active"]
        try:
            slot, step = (int(v) for v in ck[:2])
            last = f"step {step}" if slot >= 0 else "none yet"
        except Exception:  # the file may not even be readable any more
            last = "unknown"
        full = " (the disk is full)" if "No space left" in str(err) else ""
        return OutputWriteError(
            f"writing {self.path} failed{full} at step {sim.step_count} (t = {sim.time:.6g} s): "
            f"{err}. The run stops; the file keeps every sample up to its last good checkpoint "
            f"({last}), and a resume continues from there once the cause (e.g. a full disk) is "
            "fixed"
        )

    def append(self, sim, row: dict[str, Any], frame: bool = True, checkpoint: bool = True) -> None:
        """Write one sample (and a frame, in id order), flush, then (with ``checkpoint``) write
        the checkpoint and flush again. A failed write raises :class:`OutputWriteError`.

        First the free space is checked: if the disk cannot take this sample and its checkpoint
        with room to spare (twice that), the run stops with :class:`OutputWriteError` before
        writing anything, so that the file stays consistent and can still record why it
        stopped. (HDF5 cannot be trusted after a write that failed half-way.)"""
        self._check_space(sim, frame, checkpoint)
        try:
            self._append(sim, row, frame, checkpoint)
        except OutputWriteError:
            raise
        except (OSError, RuntimeError) as err:  # h5py raises both for failed writes
            raise self._failed(err, sim) from err

    def _check_space(self, sim, frame: bool, checkpoint: bool) -> None:
        n = sim.n_particles
        needed = 2 * (n * 3 * (8 + 8 + 4) * frame + fmt.checkpoint_bytes(n) * checkpoint + 4096)
        try:
            free = shutil.disk_usage(self.path.parent).free
        except OSError:
            return
        if free < needed:
            raise OutputWriteError(
                f"writing {self.path} stopped (the disk is full) at step {sim.step_count} "
                f"(t = {sim.time:.6g} s): {free} bytes free, the next sample needs about "
                f"{needed // 2} with room to spare. The file keeps every sample written so far; "
                "a resume continues from its last checkpoint once there is space"
            )

    def _append(self, sim, row: dict[str, Any], frame: bool, checkpoint: bool) -> None:
        f = self.file
        step, time = sim.step_count, sim.time
        for name, value in row.items():
            _append_row(f[f"observables/{name}"], value, step, time)
        state = _state(sim) if checkpoint else _frame(sim, _row_ids(sim)) if frame else {}
        if frame:
            beads = f[f"particles/{GROUP}"]
            _append_row(beads["position"], state["position"], step, time)
            _append_row(beads["velocity"], state["velocity"], step, time)
            # (absent from a file upgraded from one whose frames did not hold it)
            if fmt.has_angular_velocity_frames(beads):
                _append_row(beads["angular_velocity"], state["angular_velocity"], step, time)
            image = np.zeros((sim.n_particles, 3), dtype=np.int32)
            image[:, 2] = state["image"]
            _append_row(beads["image"], image, step, time)
            d = sim.drum
            _append_row(beads["box/edges"], [d.diameter, d.diameter, d.length], step, time)
        fsync_file(f)  # the sample is on disk before the counts vouch for it
        _commit(f, self.n_samples, self.n_frames)
        if checkpoint:
            self._write_checkpoint(sim, state)  # flushes the counts with the checkpoint
        else:
            f.flush()
        if frame:
            self._frames_since_xdmf += 1
            if self._frames_since_xdmf >= 50:
                self.write_xdmf()

    def write_checkpoint(self, sim, state: dict[str, np.ndarray] | None = None) -> None:
        """Write the state of ``sim`` (``state``: its :func:`_state`, if already taken) into the
        inactive slot, flush, then make that slot the active one and flush again. The
        checkpoint records how many samples and frames the file holds at this moment. A failed
        write raises :class:`OutputWriteError` (the previous checkpoint stays active), and so
        does too little free space, before anything is written (see :meth:`append`)."""
        self._check_space(sim, False, True)
        try:
            self._write_checkpoint(sim, state)
        except OutputWriteError:
            raise
        except (OSError, RuntimeError) as err:  # h5py raises both for failed writes
            raise self._failed(err, sim) from err

    def _write_checkpoint(self, sim, state: dict[str, np.ndarray] | None = None) -> None:
        f = self.file
        state = _state(sim) if state is None else state
        ck = f["tumbler/checkpoint"]
        slot = 1 - int(ck["active"][0]) if int(ck["active"][0]) >= 0 else 0
        g = ck[f"slot{slot}"]
        # a field declared after the file was made (or the slot of an upgraded file not
        # written since) gets its dataset now
        fmt.require_slot_datasets(g, state)
        for name in fmt.PAIR_SPRINGS:  # their number changes from checkpoint to checkpoint
            g[name].resize(len(state[name]), axis=0)
        for name, value in state.items():
            _write(g[name], ..., value)
        step = sim.step_count
        n_samples, n_frames = self.n_samples, self.n_frames
        for name, value in (
            ("time", sim.time),
            ("dt", sim.dt),
            ("step", step),
            ("n_samples", n_samples),
            ("n_frames", n_frames),
        ):
            _write(g[name], (), value)
        # the checksum of what was written, read back from the file
        _write(g["sha256"], (), np.bytes_(_slot_digest(_slot_values(g))))
        # Only once the slot is on disk: a failed write above leaves the other slot active.
        fsync_file(f)
        _write(ck["active"], ..., np.array([slot, step, n_samples, n_frames], dtype=np.int64))
        f.flush()

    def write_xdmf(self) -> None:
        write_xdmf(self.path, handle=self.file)
        self._frames_since_xdmf = 0

    def close(self, status: str = "complete", error: str | None = None) -> None:
        """Record ``status`` ("complete", "interrupted", "failed"; with ``error``, the reason,
        in ``tumbler/error``), flush and close. The file is closed even if these writes fail
        (a full disk); their error is raised after.

        "complete" is written only after every sample is committed and on disk (fsync), so a
        kill inside the close leaves "running" or a complete file, never "complete" over a
        short one. After a failed write see :meth:`_close_failed`."""
        if not self.file.id.valid:
            return
        if self.write_failed:
            self._close_failed(status, error)
            return
        try:
            tb = self.file["tumbler"]
            if error is not None:
                _set_error(tb, error)
            fsync_file(self.file)  # the counts and the error first
            _set_status(tb, status)
            fsync_file(self.file)
            try:
                self.write_xdmf()
            except OSError:
                if status == "complete":
                    raise
        finally:
            self.file.close()
            self._release()

    def _close_failed(self, status: str, error: str | None) -> None:
        """Close after a failed write: abandon the handle (:func:`_abandon`), reopen the file,
        count the rows actually on disk (:func:`verified_counts`: a committed count never
        covers a row that is not there) and record them with ``status`` and ``error``. If even
        that cannot be written the file stays "running"; either way a resume rebuilds it."""
        _abandon(self.file, str(self.path))
        try:
            # stdio: another driver than the abandoned handle's, which HDF5 may still hold
            # open (it refuses a second sec2 handle of one file with other flags)
            with h5py.File(self.path, "r+", driver="stdio", locking=False) as f:
                active = f["tumbler/checkpoint/active"][()]
                older = (
                    f[f"tumbler/checkpoint/slot{1 - active[0]}/n_samples"][()]
                    if active[0] >= 0
                    else 0
                )
                older_frames = (
                    f[f"tumbler/checkpoint/slot{1 - active[0]}/n_frames"][()]
                    if active[0] >= 0
                    else 0
                )
                n_samples, n_frames = verified_counts(f, (int(older), int(older_frames)))
                _commit(f, n_samples, n_frames)
                tb = f["tumbler"]
                if error is not None:
                    _set_error(tb, error)
                fsync_file(f)
                _set_status(tb, status)
                fsync_file(f)
        finally:
            self._release()

    def _release(self) -> None:
        if self.lock is not None:
            self.lock.release()
            self.lock = None


class HDF5Output:
    """The H5MD file of a recorded run, as an output of :func:`tumbler.recording.run`.

    >>> tumbler.recording.run(sim, 2.0, output=HDF5Output("run.h5"))

    When the run opens it, the output is locked (a second writer of the same path is refused
    with :class:`tumbler.io.locking.OutputBusyError`), checked (writable, enough free space),
    and created under a temporary name, then renamed: an existing file is replaced, but only by
    a complete new file (:meth:`TrajectoryWriter.create`). It gets every sample, its frames
    and checkpoints, flushed each time (a killed run leaves a readable file), plus an XDMF
    sidecar. Per-particle data are written in particle-id order (row k = particle k), whatever
    the engine's row order.

    Args:
        path: the file.
        author: the file's H5MD author, "Name" or "Name <email>"; default
            ``$TUMBLER_AUTHOR``, else the login name.
        config: the experiment's config, stored in the file (see
            :meth:`TrajectoryWriter.create`). settle_report, start_from: stored too.
        lock: an :class:`tumbler.io.locking.OutputLock` of ``path`` the caller already holds
            (and releases); None: the output takes and releases its own.
        force: replace an existing file (the API's default; the command line asks first).
    """

    def __init__(
        self,
        path: str | Path,
        author: str | None = None,
        config=None,
        settle_report: SettleReport | None = None,
        lock: OutputLock | None = None,
        force: bool = True,
        start_from: dict[str, Any] | None = None,
    ) -> None:
        self.path = Path(path)
        self.author, self.config, self.settle_report = author, config, settle_report
        self.start_from = start_from
        self.lock, self.force = lock, bool(force)

    def open(self, sim: Simulation, observers: list, plan: RunPlan) -> TrajectoryWriter:
        lock = self.lock if self.lock is not None else OutputLock(self.path)  # before the path
        try:
            check_writable(self.path, force=self.force)
            size = estimated_size(
                sim.n_particles, plan.n_samples + 1, plan.frame_every, len(observers)
            )
            check_free_space(self.path, size)
            remove_stale_partial(self.path)
            writer = TrajectoryWriter.create(
                self.path,
                sim,
                observers,
                steps_per_sample=plan.steps_per_sample,
                frame_every=plan.frame_every,
                end_step=plan.end_step,
                author=self.author,
                config=self.config,
                settle_report=self.settle_report,
                start_from=self.start_from,
            )
        except BaseException:
            if self.lock is None:
                lock.release()
            raise
        writer.lock = lock if self.lock is None else None
        return writer


# --------------------------------------------------------------------------- reading
class Trajectory:
    """Read a tumbler HDF5 file (read-only; works on files of killed runs too).

    >>> with Trajectory("run.h5") as tr:
    ...     t, q = tr.observable("q")
    ...     x = tr.position(tr.frame_index(5.3))
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise FileNotFoundError(f"{self.path} does not exist")
        try:
            self.file = h5py.File(self.path, "r", locking=False)
        except OSError as err:
            raise OSError(f"{self.path} is not a readable HDF5 file: {err}") from None
        try:
            #: the file's format version (tumbler.io.format; older ones read as the current)
            self.format_version = check_version(self.file, self.path)
        except FormatVersionError:
            self.file.close()
            raise
        if f"particles/{GROUP}" not in self.file:
            self.file.close()
            raise ValueError(f"{self.path} is not a tumbler trajectory (no particles/{GROUP})")

    def __enter__(self) -> Trajectory:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.file.close()

    @property
    def beads(self) -> h5py.Group:
        return self.file[f"particles/{GROUP}"]

    @property
    def n_particles(self) -> int:
        return int(self.beads["radius"].shape[0])

    def _committed(self, index: int, extent: int) -> int:
        """How many rows of a time series are complete: the writer's count after its last
        flush (``tumbler/committed``: samples, frames), at most the dataset's extent. A
        version-0 file from before that count: the extent."""
        committed = read_committed(self.file)
        return extent if committed is None else min(extent, committed[index])

    @property
    def frame_times(self) -> np.ndarray:
        """(T,) times of the frames [s]."""
        return self.beads["position/time"][: self.n_frames]

    @property
    def n_frames(self) -> int:
        return self._committed(1, int(self.beads["position/step"].shape[0]))

    def _frame(self, quantity: str, index: int) -> np.ndarray:
        n = self.n_frames
        if not -n <= index < n:
            raise IndexError(f"frame {index} of {self.path}: the file holds {n} frames")
        try:
            return self.beads[f"{quantity}/value"][index % n]
        except (OSError, RuntimeError) as err:  # fletcher32: the chunk changed on disk
            raise CorruptDataError(
                f"{self.path}: frame {index % n} ({quantity}) cannot be read intact: {err}. "
                "The file was damaged after it was written; its other frames can still be read"
            ) from None

    @property
    def radii(self) -> np.ndarray:
        return self.beads["radius"][()]

    @property
    def species(self) -> np.ndarray:
        return self.beads["species"][()]

    @property
    def masses(self) -> np.ndarray:
        return self.beads["mass"][()]

    @property
    def drum_radius(self) -> float:
        return 0.5 * float(self.file["parameters/drum"].attrs["diameter"])

    @property
    def status(self) -> str:
        """One of running, complete, interrupted, failed; or unknown (an unreadable status
        record: a version-0 file, whose status had no fixed length, killed inside its write;
        its frames and checkpoint are as a "running" file's)."""
        return read_status(self.file)

    @property
    def error(self) -> str:
        """Why a run with status "failed" stopped ("" otherwise)."""
        return fmt.error_text(self.file)

    @property
    def config_toml(self) -> str:
        return str(self.file["parameters"].attrs["config_toml"])

    @property
    def settle_report(self) -> SettleReport | None:
        """How the bed was settled before the run (:class:`tumbler.setup.SettleReport`), or
        None. (The run's config: ``Config.from_trajectory(tr)``, :mod:`tumbler.presets`.)"""
        par = self.file["parameters"]
        return _settle_report(par["settle"].attrs) if "settle" in par else None

    @property
    def observable_names(self) -> list[str]:
        return list(self.file["observables"].keys())

    def observable(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(time [s], value) arrays of an observable."""
        if name not in self.file["observables"]:
            raise KeyError(f"no observable {name!r}; the file has {self.observable_names}")
        g = self.file[f"observables/{name}"]
        n = self._committed(0, int(g["time"].shape[0]))
        try:
            return g["time"][:n], g["value"][:n]
        except (OSError, RuntimeError) as err:  # fletcher32: a chunk changed on disk
            raise CorruptDataError(
                f"{self.path}: observable {name!r} cannot be read intact: "
                f"{err}. The file was damaged after it was written"
            ) from None

    def frame_index(self, time: float) -> int:
        """Index of the frame nearest to ``time`` [s]."""
        t = self.frame_times
        if len(t) == 0:
            raise ValueError(f"{self.path} holds no frame yet")
        if not math.isfinite(time):
            raise ValueError(f"time must be finite, got {time!r}")
        return int(np.argmin(np.abs(t - time)))

    def position(self, index: int) -> np.ndarray:
        """(N, 3) centres [m] of frame ``index``."""
        return self._frame("position", index)

    def velocity(self, index: int) -> np.ndarray:
        """(N, 3) velocities [m/s] of frame ``index``."""
        return self._frame("velocity", index)

    @property
    def has_angular_velocities(self) -> bool:
        """Whether the frames hold angular velocities (not in a file from before they did, nor
        in one upgraded from it: :func:`tumbler.io.format.has_angular_velocity_frames`)."""
        return fmt.has_angular_velocity_frames(self.beads)

    def box_edges(self) -> np.ndarray:
        """(T, 3) box edges [m] of the frames (the drum's D, D, L)."""
        return fmt.box_edges(self.beads)[: self.n_frames]

    def angular_velocity(self, index: int) -> np.ndarray:
        """(N, 3) angular velocities [rad/s] of frame ``index``; ValueError for a file whose
        frames hold none (written before they did)."""
        if not self.has_angular_velocities:
            raise ValueError(
                f"{self.path} was written before frames held angular velocities: only its "
                "checkpoint has them (tumbler.io.load_checkpoint)"
            )
        return self._frame("angular_velocity", index)

    def summary(self) -> dict[str, Any]:
        """The facts ``tumbler info`` prints."""
        par = self.file["parameters"]
        t = self.frame_times
        out: dict[str, Any] = {
            "file": str(self.path),
            "format_version": self.format_version,
            "status": self.status,
            "error": self.error,
            "tumbler_version": str(par.attrs["tumbler_version"]),
            "git_commit": str(par.attrs["git_commit"]),
            "n_particles": self.n_particles,
            "species": {
                int(s): int(c)
                for s, c in zip(*np.unique(self.species, return_counts=True), strict=True)
            },
            "drum": {
                k: (v.item() if hasattr(v, "item") else v)
                for k, v in self.file["parameters/drum"].attrs.items()
            },
            "dt": float(self.file["parameters/simulation"].attrs["dt"]),
            "sort_every": fmt.sort_every(self.file),
            "n_frames": self.n_frames,
            "time_range": (float(t[0]), float(t[-1])) if len(t) else None,
            "observables": {},
        }
        for name in self.observable_names:
            tt, v = self.observable(name)
            if v.ndim == 1 and len(v):
                out["observables"][name] = {
                    "n": len(v),
                    "last": float(v[-1]),
                    "mean": float(np.mean(v)),
                }
            else:
                out["observables"][name] = {"n": len(tt)}
        ck = self.file["tumbler/checkpoint/active"][()]
        out["checkpoint"] = None if ck[0] < 0 else {"step": int(ck[1]), "n_samples": int(ck[2])}
        if ck[0] >= 0:
            out["checkpoint"]["time"] = float(self.file[f"tumbler/checkpoint/slot{ck[0]}/time"][()])
        end_step = int(self.file["parameters/run"].attrs["end_step"])
        out["planned_end_time"] = end_step * out["dt"] if end_step >= 0 else None
        if "settle" in par:
            out["settle"] = {
                k: (v.item() if hasattr(v, "item") else v) for k, v in par["settle"].attrs.items()
            }
        if "materials" in par:  # several materials: beads per material
            ids, counts = np.unique(fmt.material(self.file), return_counts=True)
            out["materials"] = {
                "beads": {int(i): int(c) for i, c in zip(ids, counts, strict=True)},
                "pair_table": list(par["materials/pairs"].shape[:2])
                + [int(par["materials/walls"].shape[1])],
            }
        return out


# --------------------------------------------------------------------------- restart
def _settle_report(attrs) -> SettleReport:
    return SettleReport(**{k: (v.item() if hasattr(v, "item") else v) for k, v in attrs.items()})


#: What a resumable run file must hold.
_REQUIRED = (
    "parameters/run",
    "parameters/simulation",
    "parameters/drum",
    "parameters/contact",
    f"particles/{GROUP}/position",
    f"particles/{GROUP}/radius",
    "observables",
    "tumbler/checkpoint/active",
    "tumbler/checkpoint/slot0",
    "tumbler/checkpoint/slot1",
)


def check_run_file(path: Path, f: h5py.File) -> None:
    """ValueError unless ``f`` holds what a resumable tumbler run file holds (and is of a
    format version this tumbler reads: :class:`FormatVersionError`)."""
    check_version(f, path)
    missing = [name for name in _REQUIRED if name not in f]
    if "tumbler/status" not in f:
        missing.append("tumbler/status")
    if missing:
        raise ValueError(
            f"{path} is not a resumable tumbler run file: it holds no {', '.join(missing)}"
        )


def _complete(f: h5py.File, n_samples: int) -> bool:
    """Whether the committed samples reach the run's planned end (a "complete" status is only
    believed with them)."""
    end_step = int(f["parameters/run"].attrs["end_step"])
    names = json.loads(f["parameters/run"].attrs["observers"])
    steps = f[f"observables/{names[0]}/step"] if names else f[f"particles/{GROUP}/position/step"]
    n = min(n_samples, steps.shape[0])
    try:
        return n > 0 and int(steps[n - 1]) == end_step
    except (OSError, RuntimeError):
        return False


def _slot_counts(values: dict[str, np.ndarray], slot: int) -> tuple[int, int, int, int]:
    return (slot, int(values["step"]), int(values["n_samples"]), int(values["n_frames"]))


def _check_grid(path: Path, f: h5py.File, point: tuple[int, int, int, int], time: float) -> None:
    """The checkpoint's step against the samples it says come before it (the last of them at
    or before the step, the next one after it), and its time against the last one's plus the
    steps between times dt."""
    slot, step, n_samples, _ = point
    run_attrs = f["parameters/run"].attrs
    names = json.loads(run_attrs["observers"])
    start, per = int(run_attrs["start_step"]), int(run_attrs["steps_per_sample"])
    end = int(run_attrs["end_step"])
    if not (start <= step and (end < 0 or step <= end)):
        raise CorruptDataError(
            f"{path}: checkpoint slot{slot}: step {step} is outside the "
            f"run's steps {start}..{end}; it is not resumed"
        )
    if not names or n_samples == 0:
        return
    last = int(f[f"observables/{names[0]}/step"][n_samples - 1])
    if not last <= step < last + per:
        raise CorruptDataError(
            f"{path}: checkpoint slot{slot}: step {step} does not follow its last sample (step "
            f"{last}, every {per} steps); it is not resumed"
        )
    dt = float(f["parameters/simulation"].attrs["dt"])
    expected = float(f[f"observables/{names[0]}/time"][n_samples - 1]) + (step - last) * dt
    if not (math.isfinite(time) and abs(time - expected) <= 0.5 * dt):
        raise CorruptDataError(
            f"{path}: checkpoint slot{slot}: time = {time!r} s, but its last sample and "
            f"{step - last} steps of dt = {dt!r} s give {expected!r} s; it is not resumed"
        )


def resume_point(path: Path, f: h5py.File) -> dict[str, Any]:
    """Where a resume of ``f`` starts, verified: ``active`` (slot, step, n_samples, n_frames)
    of the checkpoint to continue from, ``rebuild`` (copy the file into a fresh one first: its
    writer did not close it cleanly), ``complete`` (the file holds every sample it promises),
    ``status``, ``values`` (the slot's datasets).

    A file closed cleanly ("interrupted", or "complete" with every sample) continues from its
    active checkpoint. Any other file has its rows verified on disk (:func:`verified_counts`)
    and continues from the newest checkpoint whose samples and frames are all there: after a
    failed write the active one may vouch for a frame that never reached the disk, the other
    one then holds. A checkpoint failing its checksum or cross-checks is refused
    (CorruptDataError), never resumed."""
    check_run_file(path, f)
    status = read_status(f)
    committed = read_committed(f)
    active = tuple(int(v) for v in f["tumbler/checkpoint/active"][()])
    if active[0] < 0:
        raise ValueError(f"{path} holds no checkpoint yet: start the run again")
    n_committed = committed[0] if committed is not None else active[2]
    complete = status == "complete" and _complete(f, n_committed)
    clean = complete or status == "interrupted"
    values = check_slot(path, f, active[0])
    point = _slot_counts(values, active[0])
    if point != active:
        raise CorruptDataError(
            f"{path}: the active checkpoint record {list(active)} does not "
            f"match its slot {list(point)}; it is not resumed"
        )
    if not clean:
        other = 1 - active[0]
        og = f[f"tumbler/checkpoint/slot{other}"]
        try:
            older = (int(og["n_samples"][()]), int(og["n_frames"][()]))
        except (OSError, RuntimeError):
            older = (0, 0)
        verified = verified_counts(f, older)
        if point[2] > verified[0] or point[3] > verified[1]:
            values = None
            try:
                candidate = check_slot(path, f, other)
            except CorruptDataError:
                candidate = None
            if candidate is not None and "sha256" in og and bytes(og["sha256"][()]):
                cpoint = _slot_counts(candidate, other)
                if cpoint[1] < point[1] and cpoint[2] <= verified[0] and cpoint[3] <= verified[1]:
                    values, point = candidate, cpoint
            if values is None:
                raise CorruptDataError(
                    f"{path}: its checkpoint (step {point[1]}) vouches for {point[2]} samples "
                    f"and {point[3]} frames, but only {verified[0]} and {verified[1]} are on "
                    "disk intact (a failed write); it cannot be resumed exactly: start the run "
                    "again"
                )
    _check_grid(path, f, point, float(values["time"]))
    return {
        "active": point,
        "rebuild": not clean,
        "complete": complete,
        "status": status,
        "values": values,
    }


def read_checkpoint(path: str | Path) -> tuple[SimulationState, dict[str, Any]]:
    """The state of the file's last checkpoint (a :class:`tumbler.SimulationState` in the
    engine's row order of that step) and the arguments that rebuild its Simulation
    (``drum``, ``contact``, ``gravity``, ``seed``, ``skin``, ``sort_every``, ``materials``),
    for :meth:`tumbler.Simulation.from_state`. The checkpoint is verified first (its checksum,
    its dt, time and step against the run's; see :func:`resume_point`): CorruptDataError if
    it does not hold. A file of an older format version is read as the current one
    (:func:`tumbler.io.format.checkpoint_arrays`); a per-particle field the checkpoint does not
    hold (declared after it was written) is None in the state."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path} does not exist")
    with h5py.File(path, "r", locking=False) as f:
        plan = resume_point(path, f)
        g = fmt.checkpoint_arrays(f, plan["values"])
        n = int(f[f"particles/{GROUP}/radius"].shape[0])
        d = f["parameters/drum"].attrs
        drum = Drum(float(d["diameter"]), float(d["length"]), float(d["rpm"]), bool(d["end_walls"]))
        c = fmt.contact_parameters(f)
        s = f["parameters/simulation"].attrs
        options = {
            "gravity": tuple(float(x) for x in s["gravity"]),
            "seed": int(s["seed"]),
            "skin": float(s["skin"]),
            "sort_every": fmt.sort_every(f),
        }
        if "parameters/materials" in f:
            m = f["parameters/materials"]
            options["materials"] = table_from_arrays(
                m["pairs"][()], m["walls"][()], m["wall_materials"][()]
            )
    row_ids = np.asarray(g["row_ids"], dtype=np.int64)
    if row_ids.shape != (n,) or not np.array_equal(np.sort(row_ids), np.arange(n)):
        raise ValueError(f"{path}: the checkpoint's row_ids are not a permutation of 0..{n - 1}")
    # Back to the engine's row order of the checkpoint: rows[k] = by_id[row_ids[k]].
    particles: dict[str, np.ndarray | None] = {}
    for field in STATE_FIELDS:
        name = fmt.checkpoint_name(field)
        a = g[name]
        if name == "row_ids":
            particles[field.view] = row_ids
        elif a is None:
            particles[field.view] = None
        elif np.shape(a) != field.shape(n):
            raise CorruptDataError(
                f"{path}: the checkpoint's {name} has shape {np.shape(a)}, "
                f"not {field.shape(n)}; it is not resumed"
            )
        else:
            particles[field.view] = np.asarray(a, dtype=field.dtype)[row_ids]
    missing = [k for k in ("positions", "radii", "masses") if particles.get(k) is None]
    if missing:
        raise CorruptDataError(
            f"{path}: the checkpoint holds no {', '.join(missing)}; it is not resumed"
        )
    row_of_id = np.empty(n, dtype=np.int64)
    row_of_id[row_ids] = np.arange(n, dtype=np.int64)
    walls = [np.asarray(g[name])[row_ids] for name in fmt.WALL_SPRINGS]
    sim_state = SimulationState(
        **particles,
        wall_springs=walls[0],
        end_wall_springs=np.stack(walls[1:]),
        time=float(g["time"]),
        step=int(g["step"]),
        dt=float(g["dt"]),
        pair_spring_pairs=row_of_id[np.asarray(g["pair_spring_ids"], np.int64)].reshape(-1, 2),
        pair_springs=np.asarray(g["pair_spring"]).reshape(-1, 3),
        **{name: None if g.get(name) is None else np.asarray(g[name]) for name in MESH_STATE},
    )
    return sim_state, {"drum": drum, "contact": ContactParams(**c), **options}


def load_checkpoint(path: str | Path, threads: int = 1) -> Simulation:
    """A :class:`tumbler.Simulation` in the state of the file's last checkpoint.

    Everything the next step needs is restored (:meth:`tumbler.Simulation.from_state`):
    positions, velocities, angular velocities, periodic images, the wall springs (cylinder and
    end walls), the springs between beads (Hertz-Mindlin), time, step count, dt, the forces and
    torques of the last evaluation, ``sort_every`` and the engine's row order at the checkpoint
    (``sim.ids``; the file itself is in id order). With one thread a resumed run then
    continues bitwise as if it had never stopped; with several threads too when
    ``sort_every > 0`` (the checkpoint is at a sort step, see the module docstring). The run's
    config and settle report stay in the file (:meth:`Trajectory.settle_report`,
    ``tumbler.presets.Config.from_trajectory``).
    """
    state, options = read_checkpoint(path)
    return Simulation.from_state(state, threads=threads, **options)


def recorded_observers(path: str | Path) -> list[Observer]:
    """The built-in observers of the run in ``path``, rebuilt with the parameters the file
    recorded (a version-0 file from before it recorded them: q as those runs took it, see
    :func:`tumbler.io.format.observer_parameters`). ValueError if the run recorded an observer
    of its own (pass it to :func:`resume`)."""
    with h5py.File(path, "r", locking=False) as f:
        check_version(f, path)
        names = json.loads(f["parameters/run"].attrs["observers"])
        return [_rebuild(f, name) for name in names]


def recorded_observer(path: str | Path, name: str) -> Observer:
    """The built-in observer ``name`` of the run in ``path`` (see :func:`recorded_observers`),
    whatever else the run recorded; KeyError if it recorded no observable of that name,
    ValueError if ``name`` is not a built-in one."""
    with h5py.File(path, "r", locking=False) as f:
        check_version(f, path)
        if f"observables/{name}" not in f:
            raise KeyError(f"{path} recorded no observable {name!r}")
        return _rebuild(f, name)


def _rebuild(f: h5py.File, name: str) -> Observer:
    return rebuild_observer(fmt.observer_class(f, name), name, fmt.observer_parameters(f, name))
