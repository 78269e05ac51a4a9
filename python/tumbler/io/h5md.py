"""The H5MD 1.1 parts of a run file (https://www.nongnu.org/h5md/h5md.html): the ``h5md`` group
(version, author, creator, the units module), fixed-length strings, time series whose ``step``
and ``time`` are hard links to those of ``position``.

What H5MD asks and how it is met:

- ``/h5md``: ``version = [1, 1]``; ``author`` (``name``, optional ``email``): the ``author``
  argument of a run (CLI ``tumbler run --author``), else ``$TUMBLER_AUTHOR``, else the login
  name; ``creator``: tumbler and its version.
- Strings are fixed-length ASCII (H5MD: "fixed-length strings"); every ``unit`` attribute
  follows the units module, which ``/h5md/modules/units`` declares (``version = [1, 0]``,
  ``system = "SI"``).
- In ``/particles/beads``, ``velocity``, ``image`` and ``box/edges`` are sampled with
  ``position``: their ``step`` and ``time`` are hard links to ``position``'s (one dataset).
- ``box``: ``dimension = 3``, ``boundary = ("none", "none", "periodic")`` (or three ``none``
  with end walls); ``edges`` (D, D, L) [m] is a time series with the frames (constant in a
  drum; a fixed box could be a plain dataset, but MDAnalysis reads only time-dependent boxes).

MDAnalysis's H5MD reader does not open these files: it knows no metre (only Angstrom, nm, pm,
fm) and reads units only as text, not as the fixed-length strings H5MD asks for. ``tumbler
export --format h5md-nm`` (:mod:`tumbler.io.export`) writes a copy it opens.
"""

from __future__ import annotations

import getpass
import os
import re

import h5py
import numpy as np

from tumbler._provenance import VERSION

UNITS_MODULE_VERSION = (1, 0)


def fixed_string(text: str) -> np.bytes_:
    """``text`` as a fixed-length ASCII string (what h5py stores as ``H5T_STR_NULLPAD``)."""
    return np.bytes_(str(text).encode("ascii", "replace"))


def fixed_strings(texts) -> np.ndarray:
    """A list of strings as a fixed-length ASCII string array."""
    data = [str(t).encode("ascii", "replace") for t in texts]
    return np.array(data, dtype=f"S{max(1, *(len(d) for d in data))}")


def default_author() -> str:
    """``$TUMBLER_AUTHOR``, else the login name, else "unknown"."""
    name = os.environ.get("TUMBLER_AUTHOR", "").strip()
    if name:
        return name
    try:
        return getpass.getuser()
    except (KeyError, OSError):  # no user name in a container without passwd entry
        return "unknown"


def parse_author(author: str | None) -> tuple[str, str | None]:
    """``"Name <mail@host>"`` -> (name, email); ``"Name"`` -> (name, None); None: the default."""
    text = default_author() if author is None else str(author).strip()
    if not text:
        raise ValueError("author must be a non-empty name, e.g. 'Ada Lovelace <ada@example.org>'")
    m = re.fullmatch(r"(.*?)\s*<([^<>\s]+@[^<>\s]+)>", text)
    return (m.group(1) or m.group(2), m.group(2)) if m else (text, None)


def write_header(f: h5py.File, author: str | None = None) -> None:
    """The ``/h5md`` group of a new file."""
    h5 = f.create_group("h5md")
    h5.attrs["version"] = np.array([1, 1], dtype=np.int32)
    name, email = parse_author(author)
    a = h5.create_group("author")
    a.attrs["name"] = fixed_string(name)
    if email is not None:
        a.attrs["email"] = fixed_string(email)
    creator = h5.create_group("creator")
    creator.attrs["name"] = fixed_string("tumbler")
    creator.attrs["version"] = fixed_string(VERSION)
    units = h5.create_group("modules/units")
    units.attrs["version"] = np.array(UNITS_MODULE_VERSION, dtype=np.int32)
    units.attrs["system"] = fixed_string("SI")


def set_unit(obj: h5py.HLObject, unit: str) -> None:
    """The H5MD ``unit`` attribute (units module syntax, e.g. "m s-1"), fixed-length."""
    obj.attrs["unit"] = fixed_string(unit)


def extendable(group: h5py.Group, name: str, shape: tuple, dtype) -> h5py.Dataset:
    """A dataset of rows of ``shape`` that grows along its first axis (chunked: one row per
    chunk for arrays, 256 for scalars)."""
    # fletcher32: a chunk altered on disk (a flipped bit) fails its checksum on read
    chunk_rows = 1 if len(shape) else 256
    return group.create_dataset(
        name,
        shape=(0, *shape),
        maxshape=(None, *shape),
        dtype=dtype,
        chunks=(chunk_rows, *shape) if shape else (chunk_rows,),
        fletcher32=True,
    )


def time_series(parent: h5py.Group, name: str, shape: tuple, dtype, unit: str = "") -> h5py.Group:
    """An H5MD time series ``name``: ``value`` (rows of ``shape``, with ``unit``), ``step`` and
    ``time`` [s], all empty and extendable."""
    g = parent.create_group(name)
    v = extendable(g, "value", shape, dtype)
    if unit:
        set_unit(v, unit)
    extendable(g, "step", (), np.int64)
    set_unit(extendable(g, "time", (), np.float64), "s")
    return g


def link_step_time(group: h5py.Group, source: h5py.Group) -> None:
    """Make ``group/step`` and ``group/time`` hard links to ``source``'s (replacing copies)."""
    for name in ("step", "time"):
        if name in group:
            if group[name] == source[name]:
                continue
            del group[name]
        group[name] = source[name]


def extend_step_time(group: h5py.Group, step: int, time: float) -> None:
    """After ``group/value`` grew by one row: append step and time unless they are (linked to)
    datasets that already have that row."""
    n = group["value"].shape[0]
    for name, item in (("step", step), ("time", time)):
        ds = group[name]
        if ds.shape[0] < n:
            ds.resize(n, axis=0)
            ds[n - 1] = item
            ds.flush()  # a failed write (a full disk) raises here, not when h5py frees it
