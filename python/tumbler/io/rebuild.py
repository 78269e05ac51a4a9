"""Rewrite a run file that its writer did not close (a killed run) before it is appended to.

HDF5 (without SWMR) writes its metadata in no fixed order. A run killed inside a sample can
leave the file's end-of-allocation behind a chunk that a dataset's index already points to; the
rows before are intact, but appending to such a file collides with that chunk ("addr
overflow") and the resumed run would fail. So a resume first copies what the file holds
complete into a fresh file (the time series cut to the active checkpoint's counts; every other
object as it is, with its attributes' exact types and its hard links) and renames it onto the
path. Virtual datasets (the XDMF views) are left out: the writer makes them again.
"""

from __future__ import annotations

import os
from pathlib import Path

import h5py

from tumbler.io.locking import partial_path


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
    if src.shape == ():
        out[()] = src[()]
    elif shape[0] > 0:
        out[...] = src[: shape[0]]
    _copy_attrs(src, out)


def rebuild(path: str | Path, rows_of) -> None:
    """Rewrite ``path`` keeping ``rows_of(group_path)`` rows of each series dataset in that
    group (None: all) and everything else as it is; the new file replaces ``path`` only once
    complete (written under :func:`tumbler.io.locking.partial_path`, then renamed). The caller
    holds the output's lock."""
    path = Path(path)
    tmp = partial_path(path)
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
        with h5py.File(path, "r", locking=False) as src, h5py.File(tmp, "w") as dst:
            _copy_attrs(src, dst)
            walk(src, dst)
            dst.flush()
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
