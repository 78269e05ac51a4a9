"""Export the frames of a run file to the formats OVITO, MDAnalysis, LAMMPS/LIGGGHTS and VTK tools
read. Units: SI as in the run file (lengths m, velocities m/s, angular velocities rad/s, masses
kg, times s), except ``h5md-nm`` (lengths in nm).

- ``lammps-dump``: one text file with every selected frame, as LAMMPS ``dump custom`` writes it
  (``ITEM: TIMESTEP``, ``NUMBER OF ATOMS``, ``BOX BOUNDS ff ff pp``, ``ATOMS id type x y z vx vy vz
  omegax omegay omegaz ix iy iz radius mass``; the angular velocities [rad/s] only from files whose
  frames hold them, as LAMMPS's granular ``omegax`` columns). ids are 1-based (particle id + 1),
  types are species + 1, the units are SI (LAMMPS ``units si``), positions are wrapped into the
  periodic length and ``iz`` counts the periods crossed. ``time=True`` adds LAMMPS's optional
  ``ITEM: TIME`` (read by OVITO and LAMMPS; MDAnalysis's dump reader does not accept it). OVITO
  maps every column to its standard particle properties (Particle Type, Velocity, Angular
  Velocity, Radius, Mass, Periodic Image).
- ``vtu``: VTK XML unstructured grids (one vertex cell per bead; point arrays ``velocity``,
  ``angular_velocity`` (where the file has it), ``radius``, ``species``, ``mass``, ``id``; binary,
  zlib-compressed, written by meshio), one file per frame, and with several frames a ParaView
  collection ``.pvd`` listing them with their times. For ParaView and meshio; OVITO has no reader
  of unstructured grids.
- ``vtp``: the same frames as VTK XML PolyData of vertices (written here: meshio writes no
  PolyData), the particle files OVITO reads
  (``vtk/vtp/particles``) and ParaView too (not meshio), with the point arrays named as DEM codes
  (LIGGGHTS, Aspherix) name them, which OVITO maps to its standard properties: ``v`` (Velocity),
  ``omega`` (Angular Velocity), ``radius`` (Radius), ``shapetype`` = species (Particle Type 0, 1),
  ``mass`` (Mass), ``id`` (Particle Identifier, 0-based); several frames: a ``.pvd`` as for vtu.
- ``h5md-nm``: an H5MD file that MDAnalysis's H5MD reader opens (``mda.Universe("OUT.h5md")``):
  the run file's layout with lengths (positions, box edges, radii) in nm, the particles group
  named ``trajectory`` (MDAnalysis looks for that name when it builds a topology from the file
  alone), the ``unit`` attributes as variable-length ASCII strings (MDAnalysis compares them with
  text; H5MD asks fixed-length, so this file differs from H5MD 1.1 in that only), and the
  observables at the exported frames only (MDAnalysis reads row k of every observable with
  frame k). The run file itself stays in SI metres, which MDAnalysis does not know (it knows
  Angstrom, nm, pm and fm). Like every HDF5 file tumbler writes, it carries the root attribute
  ``format_version`` (:mod:`tumbler.io.format`).

Frames are chosen with a Python slice over frame indices (``frames="10:20"``, ``"::5"``,
``"-1"``); see :func:`parse_frames`.
"""

from __future__ import annotations

import base64
import io
import os
from collections.abc import Sequence
from pathlib import Path
from xml.sax.saxutils import escape

import h5py
import numpy as np

from tumbler import validation as check
from tumbler._provenance import VERSION
from tumbler.io import format as fmt
from tumbler.io import h5md
from tumbler.io.hdf5 import Trajectory
from tumbler.io.locking import check_name, check_regular, new_temporary, replace_file, replacing

FORMATS = ("lammps-dump", "vtu", "vtp", "h5md-nm")
#: metres -> nanometres (h5md-nm)
NM_PER_M = 1.0e9
#: the particles group of h5md-nm files (MDAnalysis's H5MD reader counts the atoms of a file
#: opened without topology in ``particles/trajectory``)
H5MD_NM_GROUP = "trajectory"
#: id type x y z vx vy vz [omegax omegay omegaz] ix iy iz radius mass (%.17g: every float64 is
#: read back exactly)
_INT, _FLOAT = "%d", "%.17g"


def parse_frames(text: str | None, n_frames: int) -> list[int]:
    """Frame indices from a slice text ``"a:b"``, ``"a:b:c"``, ``"a:"``, ``":b"`` or one index
    ``"k"`` (negative counts from the end); None or ``""``: every frame."""
    if text is None or str(text).strip() == "":
        return list(range(n_frames))
    text = str(text).strip()
    try:
        parts = [int(p) if p.strip() else None for p in text.split(":")]
    except ValueError:
        raise ValueError(f"frames must look like 'a:b', 'a:b:step' or 'k', got {text!r}") from None
    if len(parts) == 1:
        k = parts[0]
        if k is None or not -n_frames <= k < n_frames:
            raise ValueError(f"frame {text} is out of range: the file has {n_frames} frames")
        return [k % n_frames]
    if len(parts) > 3:
        raise ValueError(f"frames must look like 'a:b', 'a:b:step' or 'k', got {text!r}")
    if len(parts) == 3 and parts[2] is not None and parts[2] <= 0:
        raise ValueError(f"the step of frames must be > 0, got {text!r}")
    picked = list(range(n_frames))[slice(*parts)]
    if not picked:
        raise ValueError(f"frames {text!r} select no frame of the {n_frames} in the file")
    return picked


def pick_frames(frames: str | Sequence[int] | None, n_frames: int, path: object) -> list[int]:
    """The frame indices (in [0, n_frames)) that ``frames`` selects in the file ``path``: a
    slice text (:func:`parse_frames`; None: all) or indices (negative count from the end)."""
    if n_frames == 0:
        raise ValueError(f"{path} holds no frame yet")
    if frames is None or isinstance(frames, str):
        return parse_frames(frames, n_frames)
    picked = [int(k) for k in frames]
    if not picked or any(not -n_frames <= k < n_frames for k in picked):
        raise ValueError(f"frames {frames!r}: the file has {n_frames} frames")
    return [k % n_frames for k in picked]


def _lammps_frame(step, time, box, ids, species, x, v, w, image, radius, mass, with_time) -> str:
    """One frame of a LAMMPS text dump; w: (N, 3) angular velocities or None (not written)."""
    (xlo, xhi), (ylo, yhi), (zlo, zhi), bounds = box
    head = []
    if with_time:
        head += ["ITEM: TIME", repr(float(time))]
    head += [
        "ITEM: TIMESTEP",
        str(int(step)),
        "ITEM: NUMBER OF ATOMS",
        str(len(ids)),
        f"ITEM: BOX BOUNDS {bounds}",
        f"{xlo!r} {xhi!r}",
        f"{ylo!r} {yhi!r}",
        f"{zlo!r} {zhi!r}",
        "ITEM: ATOMS id type x y z vx vy vz"
        + (" omegax omegay omegaz" if w is not None else "")
        + " ix iy iz radius mass",
    ]
    spin = [] if w is None else [w]
    table = np.column_stack([ids + 1, species + 1, x, v, *spin, image, radius, mass])
    formats = [_INT, _INT, *[_FLOAT] * (6 + 3 * len(spin)), _INT, _INT, _INT, _FLOAT, _FLOAT]
    buf = io.StringIO()
    np.savetxt(buf, table, fmt=formats)
    return "\n".join(head) + "\n" + buf.getvalue()


def _b64(array: np.ndarray) -> str:
    """VTK XML inline binary: base64 of a UInt64 byte count followed by the raw data."""
    raw = np.ascontiguousarray(array).tobytes()
    return base64.b64encode(np.uint64(len(raw)).tobytes() + raw).decode("ascii")


_VTK_TYPES = {"f8": "Float64", "f4": "Float32", "i4": "Int32", "i8": "Int64", "u1": "UInt8"}


def _data_array(name: str, array: np.ndarray, components: int = 1) -> str:
    array = np.asarray(array)
    kind = _VTK_TYPES[array.dtype.str[1:]]
    comps = f' NumberOfComponents="{components}"' if components > 1 else ""
    return (
        f'<DataArray type="{kind}" Name="{escape(name)}"{comps} format="binary">'
        f"{_b64(array.astype(array.dtype.newbyteorder('<')))}</DataArray>"
    )


def _vtp_piece(x, point_data: dict[str, np.ndarray]) -> str:
    """One VTK XML PolyData file (.vtp) of N points ``x`` (N, 3) [m] with ``point_data``, each
    point its own vertex."""
    n = len(x)
    arrays = "".join(
        _data_array(name, a, a.shape[1] if a.ndim == 2 else 1) for name, a in point_data.items()
    )
    connectivity = _data_array("connectivity", np.arange(n, dtype=np.int64)) + _data_array(
        "offsets", np.arange(1, n + 1, dtype=np.int64)
    )
    counts = (
        f'NumberOfPoints="{n}" NumberOfVerts="{n}" NumberOfLines="0" NumberOfStrips="0" '
        'NumberOfPolys="0"'
    )
    return (
        '<?xml version="1.0"?>\n'
        '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" '
        'header_type="UInt64">\n<PolyData>\n'
        f"<Piece {counts}>\n"
        f"<PointData>{arrays}</PointData>\n"
        f"<Points>{_data_array('Points', np.asarray(x, dtype=np.float64), 3)}</Points>\n"
        f"<Verts>{connectivity}</Verts>\n</Piece>\n</PolyData>\n</VTKFile>\n"
    )


def _vtu_file(x, point_data: dict[str, np.ndarray]) -> bytes:
    """One .vtu file (VTK XML unstructured grid, binary, zlib-compressed) of N points ``x``
    (N, 3) [m], each its own vertex cell, with ``point_data``, written by meshio."""
    import tempfile

    import meshio  # on first use: only the vtu export needs it

    n = len(x)
    mesh = meshio.Mesh(
        np.asarray(x, dtype=np.float64),
        [("vertex", np.arange(n, dtype=np.int64).reshape(n, 1))],
        point_data=point_data,
    )
    with tempfile.TemporaryDirectory() as scratch:  # meshio writes to a path only
        path = Path(scratch) / "frame.vtu"
        meshio.write(path, mesh, file_format="vtu", binary=True)
        return path.read_bytes()


def _vtk_arrays(fmt: str, velocity, omega, radius, species, mass, ids) -> dict[str, np.ndarray]:
    """The point arrays of a frame (``omega`` None: files without angular velocities):
    descriptive names in vtu, in vtp the names DEM codes write and OVITO maps to its standard
    particle properties (module docstring)."""
    if fmt == "vtu":
        names = ("velocity", "angular_velocity", "radius", "species", "mass", "id")
    else:
        names = ("v", "omega", "radius", "shapetype", "mass", "id")
    values = (velocity, omega, radius, species.astype(np.int32), mass, ids)
    return {name: a for name, a in zip(names, values, strict=True) if a is not None}


def _write_pvd(pvd: Path, pieces: list[tuple[float, str]]) -> None:
    """A ParaView collection listing the frame files (time [s], file name beside it)."""
    entries = "\n".join(
        f'<DataSet timestep="{t!r}" group="" part="0" file="{escape(name)}"/>' for t, name in pieces
    )
    replace_file(
        pvd,
        '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n<Collection>\n'
        f"{entries}\n</Collection>\n</VTKFile>\n",
    )


def _unit(obj: h5py.HLObject, unit: str) -> None:
    """A ``unit`` attribute as MDAnalysis's H5MD reader reads it: a variable-length ASCII
    string (h5py gives text; H5MD's fixed-length strings come back as bytes, which that reader
    does not recognise)."""
    obj.attrs.create("unit", unit, dtype=h5py.string_dtype("ascii"))


def _text(value) -> str:
    return value.decode("ascii") if isinstance(value, bytes) else str(value)


def _unit_of(obj: h5py.HLObject) -> str | None:
    unit = obj.attrs.get("unit")
    if unit is None:
        return None
    return _text(unit)


def _write_h5md_nm(tr: Trajectory, picked: list[int], out: h5py.File) -> None:
    """The ``h5md-nm`` layout (module docstring) of the frames ``picked`` into ``out``."""
    src, beads = tr.file, tr.beads
    fmt.stamp(out)
    src.copy(src["h5md"], out, "h5md")  # version, author, units module as in the run
    if "creator" in out["h5md"]:  # this file's creator: the tumbler that exported it
        out["h5md/creator"].attrs["version"] = h5md.fixed_string(VERSION)
    if "parameters" in src:
        src.copy(src["parameters"], out, "parameters")  # the config, for provenance
    g = out.create_group(f"particles/{H5MD_NM_GROUP}")
    n, t = tr.n_particles, len(picked)
    steps = beads["position/step"][()][picked].astype(np.int64)
    times = beads["position/time"][()][picked]

    def series(name: str, shape: tuple, dtype, unit: str | None) -> h5py.Dataset:
        """A time-dependent element; H5MD: the series sampled with position share its step
        and time (hard links, as in the run file)."""
        group = g.create_group(name)
        value = group.create_dataset("value", shape=(t, *shape), dtype=dtype)
        if unit:
            _unit(value, unit)
        if name == "position":
            group["step"], group["time"] = steps, times
            _unit(group["time"], "s")
        else:
            group["step"], group["time"] = g["position/step"], g["position/time"]
        return value

    position = series("position", (n, 3), np.float64, "nm")
    velocity = series("velocity", (n, 3), np.float64, "m s-1")
    spin = tr.has_angular_velocities
    omega = series("angular_velocity", (n, 3), np.float64, "rad s-1") if spin else None
    image = series("image", (n, 3), np.int32, None)
    for row, k in enumerate(picked):  # one frame in memory at a time
        position[row] = tr.position(k) * NM_PER_M
        velocity[row] = tr.velocity(k)
        image[row] = beads["image/value"][k]
        if omega is not None:
            omega[row] = tr.angular_velocity(k)
    box = g.create_group("box")
    for name, value in beads["box"].attrs.items():
        box.attrs[name] = value  # dimension, boundary (fixed-length strings)
    edges = box.create_group("edges")
    edges["step"], edges["time"] = g["position/step"], g["position/time"]
    edges_m = fmt.box_edges(beads, picked)  # (a fixed box in a version-0 file)
    # H5MD: along a "none" boundary the edge is a placeholder. MDAnalysis takes every axis of
    # its box as periodic; twice the drum's extent there keeps its minimum image from joining
    # beads across the wall (|dx| < D = half the placeholder).
    walls = np.array([_text(b) == "none" for b in beads["box"].attrs["boundary"]])
    _unit(edges.create_dataset("value", data=edges_m * np.where(walls, 2.0, 1.0) * NM_PER_M), "nm")
    g["species"] = tr.species
    _unit(g.create_dataset("radius", data=tr.radii * NM_PER_M), "nm")
    _unit(g.create_dataset("mass", data=tr.masses), "kg")
    observables = out.create_group("observables")
    for name in tr.observable_names:
        o = src[f"observables/{name}"]
        o_time, o_value = tr.observable(name)  # the rows the writer committed
        o_steps = o["step"][: len(o_time)]
        rows = np.searchsorted(o_steps, steps)
        if len(o_steps) == 0 or np.any(rows >= len(o_steps)) or np.any(o_steps[rows] != steps):
            continue  # not sampled at every exported frame: row k would not be frame k
        dst = observables.create_group(name)
        value = dst.create_dataset("value", data=o_value[rows])
        unit = _unit_of(o["value"])
        if unit:
            _unit(value, unit)
        dst["step"], dst["time"] = steps, o_time[rows]
        _unit(dst["time"], "s")


def export(
    path: str | Path,
    output: str | Path,
    format: str = "lammps-dump",
    frames: str | Sequence[int] | None = None,
    time: bool = False,
    force: bool = False,
) -> list[Path]:
    """Write the frames of the run file ``path`` as ``format`` into ``output``.

    Args:
        path: a tumbler HDF5 run file.
        output: ``lammps-dump``: the dump file (every selected frame in it). ``vtu``, ``vtp``:
            with one frame, that file; with several, ``output`` names a ``.pvd`` collection
            (any suffix is replaced) and the frames go to ``<stem>_<frame>.vtu`` (``.vtp``)
            beside it. ``h5md-nm``: the ``.h5md`` file (MDAnalysis picks its H5MD reader by
            that suffix; another one is refused), every selected frame in it.
        format: ``"lammps-dump"``, ``"vtu"``, ``"vtp"`` or ``"h5md-nm"`` (module docstring).
        frames: which frames, a slice text (see :func:`parse_frames`) or a list of indices;
            default all.
        time: (lammps-dump) add ``ITEM: TIME`` with the simulated time [s] to each frame.
        force: replace files that exist (default: refuse, naming them, before anything is
            written). Never the run file itself, nor anything but a regular file (a device,
            a FIFO, a directory), with ``force`` or not.

    Every file is written under a temporary name in its folder and renamed when complete, so a
    failed or killed export leaves no half file under the name (and an existing one as it was).

    Returns:
        the files written (for ``vtu`` and ``vtp``, the ``.pvd`` last).
    """
    check.choice("format", format, FORMATS)
    output = Path(output)
    if format == "h5md-nm" and output.suffix != ".h5md":
        raise ValueError(
            f"output must end in .h5md for h5md-nm (MDAnalysis picks its H5MD "
            f"reader by that suffix), got {output}"
        )
    check_name(output, "export", reserved=False)
    with Trajectory(path) as tr:
        picked = pick_frames(frames, tr.n_frames, path)
        targets = _targets(output, format, picked)
        _check_targets(Path(path), targets, force)
        beads = tr.beads
        spin = tr.has_angular_velocities
        radius, mass, species = tr.radii, tr.masses, tr.species.astype(np.int64)
        ids = np.arange(tr.n_particles, dtype=np.int64)
        steps = beads["position/step"][()]
        times = beads["position/time"][()]
        written: list[Path] = []
        output.parent.mkdir(parents=True, exist_ok=True)
        if format == "h5md-nm":
            # A fresh unique name (O_EXCL), then renamed: no half file under the name, and
            # never a write through a link planted at a fixed temporary name.
            fd, partial = new_temporary(output, ".partial")
            os.close(fd)
            try:
                with h5py.File(partial, "w") as out:
                    _write_h5md_nm(tr, picked, out)
                os.replace(partial, output)
            except BaseException:
                partial.unlink(missing_ok=True)
                raise
            return [output]
        if format == "lammps-dump":
            drum = tr.file["parameters/drum"].attrs
            r, length = 0.5 * float(drum["diameter"]), float(drum["length"])
            periodic = not bool(drum["end_walls"])
            box = (
                (-r, r),
                (-r, r),
                (-0.5 * length, 0.5 * length),
                "ff ff pp" if periodic else "ff ff ff",
            )
            # frame by frame into the temporary file (a dump can be large), then renamed
            with replacing(output, text=True) as out:
                for k in picked:
                    w = tr.angular_velocity(k) if spin else None
                    out.write(
                        _lammps_frame(
                            steps[k],
                            times[k],
                            box,
                            ids,
                            species,
                            tr.position(k),
                            tr.velocity(k),
                            w,
                            beads["image/value"][k],
                            radius,
                            mass,
                            time,
                        )
                    )
            return [output]
        pieces = []
        for k, target in zip(picked, targets, strict=False):
            omega = tr.angular_velocity(k) if spin else None
            arrays = _vtk_arrays(format, tr.velocity(k), omega, radius, species, mass, ids)
            x = tr.position(k)
            content = _vtu_file(x, arrays) if format == "vtu" else _vtp_piece(x, arrays)
            replace_file(target, content)
            written.append(target)
            pieces.append((float(times[k]), target.name))
    if len(picked) > 1:
        pvd = targets[-1]
        _write_pvd(pvd, pieces)
        written.append(pvd)
    return written


def _targets(output: Path, format: str, picked: list[int]) -> list[Path]:
    """Every file an export writes: ``output``, or for several vtu/vtp frames the frame files
    beside it and the ``.pvd`` (last)."""
    if format in ("lammps-dump", "h5md-nm") or len(picked) == 1:
        return [output]
    frames = [output.with_name(f"{output.stem}_{k:06d}.{format}") for k in picked]
    return [*frames, output.with_suffix(".pvd")]


def _check_targets(source: Path, targets: list[Path], force: bool) -> None:
    """Refuse, before anything is written: a target that is the run file itself (with
    ``force`` too), one that is not a regular file, and existing ones without ``force``."""
    existing = []
    for target in targets:
        if not os.path.lexists(target):
            continue
        if target.exists() and target.samefile(source):
            raise ValueError(
                f"output {target} is the run file itself: refusing to write over "
                "it (--force or not)"
            )
        check_regular(target, "export")
        existing.append(str(target))
    if existing and not force:
        shown = ", ".join(existing[:3]) + (
            f" and {len(existing) - 3} more" if len(existing) > 3 else ""
        )
        raise FileExistsError(f"{shown} exist(s): use --force to replace")


def add_parser(sub) -> None:
    """The ``tumbler export`` sub-command (``sub``: the CLI's subparsers)."""
    e = sub.add_parser(
        "export",
        help="write frames as a LAMMPS dump (OVITO, LAMMPS, LIGGGHTS, MDAnalysis), VTU "
        "(ParaView, meshio), VTP (OVITO, ParaView) or H5MD in nm (MDAnalysis) files",
    )
    e.add_argument("file", type=Path, help="HDF5 run file")
    e.add_argument("--format", choices=FORMATS, required=True)
    e.add_argument(
        "-o",
        "--output",
        type=Path,
        required=True,
        help="lammps-dump: the dump file; vtu, vtp: the .vtu/.vtp (one frame) or the "
        ".pvd collection (several; the frames go beside it); h5md-nm: the "
        ".h5md file",
    )
    e.add_argument(
        "--frames", default=None, help="frame indices, a Python slice: 0:10, ::5, -1 (default all)"
    )
    e.add_argument(
        "--time",
        action="store_true",
        help="lammps-dump: add ITEM: TIME (simulated time) to each frame",
    )
    e.add_argument(
        "--force",
        action="store_true",
        help="replace existing files (never the run file itself; default: refuse)",
    )


def run_cli(args) -> int:
    """``tumbler export``: returns the exit code."""
    written = export(
        args.file, args.output, args.format, frames=args.frames, time=args.time, force=args.force
    )
    main = written[-1]
    extra = f" and {len(written) - 1} .{args.format} files beside it" if len(written) > 1 else ""
    print(f"wrote {main}{extra}")
    return 0
