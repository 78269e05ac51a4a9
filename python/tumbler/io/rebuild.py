"""Rewrite a run file that its writer did not close (a killed run) before it is appended to.

HDF5 (without SWMR) writes its metadata in no fixed order. A run killed inside a sample can
leave the file's end-of-allocation behind a chunk that a dataset's index already points to; the
rows before are intact, but appending to such a file collides with that chunk ("addr
overflow") and the resumed run would fail. So a resume first copies what the file holds
complete into a fresh file (the time series cut to the active checkpoint's counts; every other
object as it is, with its attributes' exact types and its hard links) and renames it onto the
path. Virtual datasets (the XDMF views) are left out: the writer makes them again. A file of an
older format version is upgraded in the copy (the ``finish`` step, given
:func:`tumbler.io.format.upgrade` by the resume), so that the copy that takes the file's name is
of the current version.

Every row copied is read through HDF5's checksums (fletcher32, where the file has them): a
damaged chunk stops the rebuild with an error naming the dataset and row, and the original file
is left as it was. The copy is fsynced before the rename and the directory after it.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from tumbler.io.locking import partial_path, remove_stale_partial


def _copy_attrs(src: h5py.HLObject, dst: h5py.HLObject) -> None:
    for name in src.attrs:
        aid = src.attrs.get_id(name)
        dst.attrs.create(name, src.attrs[name], shape=aid.shape, dtype=aid.dtype)


def _copy_dataset(src: h5py.Dataset, dst_group: h5py.Group, name: str, rows: int | None) -> None:
    """``src`` into ``dst_group[name]``; a series (unlimited first axis) cut to ``rows``."""
    series = bool(src.maxshape) and src.maxshape[0] is None
    shape = (min(rows, src.shape[0]), *src.shape[1:]) if series and rows is not None else src.shape
    out = dst_group.create_dataset(
        name,
        shape=shape,
        dtype=src.dtype,
        chunks=src.chunks,
        maxshape=src.maxshape,
        compression=src.compression,
        compression_opts=src.compression_opts,
        shuffle=src.shuffle,
        fletcher32=src.fletcher32,
        fillvalue=src.fillvalue,
    )
    try:
        if src.shape == ():
            out[()] = src[()]
        elif series:  # row by row, so that a damaged row is named
            for k in range(shape[0]):
                out[k] = src[k]
        elif shape[0] > 0:
            out[...] = src[: shape[0]]
    except (OSError, RuntimeError) as err:
        raise OSError(
            f"{src.file.filename}: {src.name} cannot be read intact ({err}); the file "
            "was left as it was"
        ) from None
    _copy_attrs(src, out)


def rebuild(
    path: str | Path,
    rows_of,
    replace: dict[str, Any] | None = None,
    finish: Callable[[h5py.File], None] | None = None,
) -> None:
    """Rewrite ``path`` keeping ``rows_of(group_path)`` rows of each series dataset in that
    group (None: all) and everything else as it is; the new file replaces ``path`` only once
    complete and on disk (written under :func:`tumbler.io.locking.partial_path`, fsynced, then
    renamed). ``replace``: dataset path -> value written instead of the dataset (e.g. a status
    record that may be unreadable). ``finish``: called with the copy, writable, once
    everything is copied and before it is made durable and renamed (the upgrade of an older
    format version). OSError before anything is written if the disk cannot take the copy. The
    caller holds the output's lock."""
    path = Path(path)
    replace = dict(replace or {})
    tmp = partial_path(path)
    size = path.stat().st_size
    free = shutil.disk_usage(path.parent).free
    if free < size + (1 << 16):  # the copy is at most the original (its rows cut), plus slack
        raise OSError(
            f"{path} must be copied before it is resumed (its last writes did not "
            f"finish): that needs about {size / 1e6:.3g} MB free, {free / 1e6:.3g} MB "
            "are; free some space and resume again"
        )
    copied: dict[tuple[int, int], str] = {}  # object (file, address) -> its first new path

    def walk(src: h5py.Group, dst: h5py.Group) -> None:
        for key in src:
            link = src.get(key, getlink=True)
            if isinstance(link, h5py.SoftLink):
                dst[key] = h5py.SoftLink(link.path)
                continue
            if isinstance(link, h5py.ExternalLink):
                dst[key] = h5py.ExternalLink(link.filename, link.path)
                continue
            full = f"{src.name.rstrip('/')}/{key}"
            if full in replace:
                value = np.asarray(replace.pop(full))
                dst.create_dataset(key, data=value, dtype=value.dtype)
                continue
            obj = src[key]
            info = h5py.h5o.get_info(obj.id)
            ident = (info.fileno, info.addr)
            if ident in copied:  # a second hard link to one object
                dst[key] = dst.file[copied[ident]]
                continue
            if isinstance(obj, h5py.Group):
                group = dst.create_group(key)
                _copy_attrs(obj, group)
                walk(obj, group)
            elif obj.is_virtual:
                continue
            else:
                _copy_dataset(obj, dst, key, rows_of(src.name))
            if key in dst:
                copied[ident] = dst[key].name

    try:
        remove_stale_partial(path)  # a killed writer's (the caller holds the lock)
        # exclusively: never through a link planted at that name
        with h5py.File(path, "r", locking=False) as src, h5py.File(tmp, "x") as dst:
            _copy_attrs(src, dst)
            walk(src, dst)
            if finish is not None:
                finish(dst)
            dst.flush()
            os.fsync(dst.id.get_vfd_handle())  # on disk before it takes the run's name
        os.replace(tmp, path)
        _fsync_dir(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _fsync_dir(path: Path) -> None:
    """fsync the directory of ``path``, so that the rename survives a power loss."""
    try:
        fd = os.open(path.parent, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # a file system that cannot fsync a directory
    finally:
        os.close(fd)
