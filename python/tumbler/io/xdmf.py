"""XDMF sidecar: lets ParaView (its default Xdmf3 readers, and the legacy XDMF reader), VisIt and
meshio open the HDF5 trajectory as a time series of points with velocity, radius and species, next
to the drum's cylinder wall.

``RUN.xdmf`` holds two top-level grids:

- ``drum``: the cylinder wall as a quadrilateral surface (x^2 + y^2 = R^2, z in [-L/2, L/2];
  ``/tumbler/xdmf/drum_points``, ``drum_cells``), a temporal collection with the same wall at every
  frame time (so that ParaView's Xdmf3 readers show it at every time);
- ``beads``: a temporal collection with one grid per frame: Polyvertex points whose geometry,
  ``velocity``, ``angular_velocity`` (where the frames hold it, tumbler.io.format) and ``position``
  point arrays are plain ``Format="HDF"`` DataItems, one dataset per frame, and ``radius``,
  ``species`` (fixed in time).

The per-frame datasets are HDF5 *virtual datasets* in the run file
(``/tumbler/xdmf/frame<k>/{position,velocity,angular_velocity}``): each maps frame k of
``/particles/beads/{position,velocity,angular_velocity}/value``, so nothing is copied. They exist
because ParaView's Xdmf3 reader shows 0 points for HyperSlab DataItems into the (T, N, 3) arrays,
and meshio reads only whole datasets. Reading a virtual dataset needs HDF5 >= 1.10 (ParaView >=
5.3).

meshio: ``meshio.xdmf.TimeSeriesReader("RUN.xdmf")`` reads the beads collection; its model is a
fixed mesh, so ``read_points_cells()`` gives the points of the first frame and each frame's
positions are its point array ``position`` (``read_data(k)``).

The DataItems name the HDF5 file by its bare name (``RUN.h5:/path``), which every reader resolves
in the XDMF file's own folder, whatever the current directory: the pair can be moved or copied
anywhere together. One exception, in VTK (ParaView 5.11 to date), not in the file: its Xdmf3
readers take the folder of the XDMF file as its path up to the last "/" and, with no "/", as the
whole name given (VTK builds Xdmf3 with ``XDMF_NO_REALPATH``), so ``FileName=["RUN.xdmf"]`` looks
for ``RUN.xdmfRUN.h5`` and aborts the process (SIGABRT); ``./RUN.xdmf``, ``dir/RUN.xdmf`` or an
absolute path (what the GUI passes) work. No reference form inside the file mends that but an
absolute path, which would break the pair once moved; so pass a path with its folder
(``os.path.abspath``), as the README's snippet does. ParaView's legacy XDMF reader and meshio
read a bare name too."""

from __future__ import annotations

import math
from pathlib import Path
from xml.sax.saxutils import escape

import h5py
import numpy as np

from tumbler.io import format as fmt
from tumbler.io.locking import check_name, check_sidecar, replace_file, sidecar_path

GROUP = "beads"
VIEWS = "tumbler/xdmf"
#: segments of the drum's cylinder around its axis
DRUM_SEGMENTS = 72


def xdmf_path(h5_path: str | Path) -> Path:
    """``RUN.h5`` -> ``RUN.xdmf``; any other name: the name + ``.xdmf`` (``RUN.hdf5`` ->
    ``RUN.hdf5.xdmf``), so that two run files never share a sidecar
    (:func:`tumbler.io.locking.sidecar_path`)."""
    return sidecar_path(h5_path)


def sync_frame_views(f: h5py.File) -> int:
    """Create the per-frame virtual datasets the XDMF points to (and drop those of frames the
    file no longer holds, e.g. after a resume truncated it). Needs a writable handle. Returns the
    number of frames."""
    beads = f[f"particles/{GROUP}"]
    n_frames = int(beads["position/value"].shape[0])
    n = int(beads["radius"].shape[0])
    root = f.require_group(VIEWS)
    if "vertices" not in root:
        root.create_dataset("vertices", data=np.arange(n, dtype=np.int32).reshape(n, 1))
    if "drum_points" not in root:
        d = f["parameters/drum"].attrs
        points, cells = _drum_mesh(0.5 * float(d["diameter"]), float(d["length"]))
        root.create_dataset("drum_points", data=points).attrs["unit"] = np.bytes_(b"m")
        root.create_dataset("drum_cells", data=cells)
    for name in list(root):
        if name.startswith("frame") and int(name[5:]) >= n_frames:
            del root[name]
    for k in range(n_frames):
        name = f"frame{k}"
        if name in root:
            continue
        g = root.create_group(name)
        for quantity in _vector_series(beads):
            src = beads[f"{quantity}/value"]
            layout = h5py.VirtualLayout(shape=(n, 3), dtype=src.dtype)
            source = h5py.VirtualSource(".", src.name, shape=(k + 1, n, 3), dtype=src.dtype)
            layout[:, :] = source[k, :, :]
            g.create_virtual_dataset(quantity, layout, fillvalue=np.nan)
    return n_frames


def _vector_series(beads: h5py.Group) -> tuple[str, ...]:
    """The per-frame (N, 3) series with a view: positions, velocities and, where the frames
    hold them (:func:`tumbler.io.format.has_angular_velocity_frames`), angular velocities."""
    extra = ("angular_velocity",) if fmt.has_angular_velocity_frames(beads) else ()
    return ("position", "velocity", *extra)


def _drum_mesh(radius: float, length: float, segments: int = DRUM_SEGMENTS):
    """The cylinder wall as ``segments`` quadrilaterals: points (2 segments, 3), cells."""
    phi = 2.0 * math.pi * np.arange(segments) / segments
    ring = np.stack([radius * np.cos(phi), radius * np.sin(phi)], axis=1)
    points = np.concatenate(
        [np.column_stack([ring, np.full(segments, z)]) for z in (-0.5 * length, 0.5 * length)]
    )
    k = np.arange(segments)
    cells = np.stack([k, (k + 1) % segments, (k + 1) % segments + segments, k + segments], 1)
    return points, cells.astype(np.int32)


def write_xdmf(h5_path: str | Path, handle: h5py.File | None = None) -> Path:
    """Write (atomically replace) the XDMF file next to ``h5_path`` (:func:`xdmf_path`),
    listing every frame.

    ``handle``: the run's open file. The per-frame views are added to a writable file (without
    ``handle`` the file is opened to append them; if it cannot be, the views must be there).
    Refused (before anything is written) for a file of a newer format version
    (:class:`tumbler.io.format.FormatVersionError`), for a run file named like a sidecar
    (``RUN.xdmf``: it would replace itself) and where the sidecar's name holds another file's
    sidecar (:func:`tumbler.io.locking.check_sidecar`). The temporary ``RUN.xdmf.tmp`` is created
    exclusively, never through a link (:func:`tumbler.io.locking.replace_file`); call with the
    run file's lock held.
    """
    h5_path = Path(h5_path)
    check_name(h5_path, "run file")
    check_sidecar(h5_path)
    f = handle
    if f is None:
        try:
            f = h5py.File(h5_path, "a")
        except OSError:  # read-only file system, or the file is open elsewhere
            f = h5py.File(h5_path, "r", locking=False)
    try:
        if handle is None:
            fmt.check_version(f, h5_path)
        beads = f[f"particles/{GROUP}"]
        if f.mode != "r":
            sync_frame_views(f)
        times = beads["position/time"][()]
        n = beads["radius"].shape[0]
        # Angular velocities where the file's frames and their views hold them.
        spin = fmt.has_angular_velocity_frames(beads) and (
            len(times) == 0 or f"/{VIEWS}/frame0/angular_velocity" in f
        )
        name = escape(h5_path.name)
        base = f"/particles/{GROUP}"

        def hdf(path: str, dims: str, number: str = "Float", precision: int = 8) -> str:
            return (
                f'<DataItem Dimensions="{dims}" NumberType="{number}" Precision="{precision}" '
                f'Format="HDF">{name}:{path}</DataItem>'
            )

        lines = [
            '<?xml version="1.0" ?>',
            '<Xdmf Version="3.0">',
            "<Domain>",
        ]
        drum = (
            f'<Topology TopologyType="Quadrilateral" NumberOfElements="{DRUM_SEGMENTS}">'
            + hdf(f"/{VIEWS}/drum_cells", f"{DRUM_SEGMENTS} 4", "Int", 4)
            + '</Topology><Geometry GeometryType="XYZ">'
            + hdf(f"/{VIEWS}/drum_points", f"{2 * DRUM_SEGMENTS} 3")
            + "</Geometry>"
        )
        # The wall is repeated at every time (ParaView's Xdmf3 readers show a grid outside the
        # beads' temporal collection at the first time only); first, so that meshio's
        # TimeSeriesReader takes the beads (the last temporal collection).
        lines.append('<Grid Name="drum" GridType="Collection" CollectionType="Temporal">')
        for t in times:
            lines += [
                '<Grid Name="drum" GridType="Uniform">',
                f'<Time Value="{float(t)!r}"/>',
                drum,
                "</Grid>",
            ]
        lines += ["</Grid>", '<Grid Name="beads" GridType="Collection" CollectionType="Temporal">']
        topology = (
            f'<Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1">'
            + hdf(f"/{VIEWS}/vertices", f"{n} 1", "Int", 4)
            + "</Topology>"
        )
        for k, t in enumerate(times):
            frame = f"/{VIEWS}/frame{k}"
            lines += [
                '<Grid Name="beads" GridType="Uniform">',
                f'<Time Value="{float(t)!r}"/>',
                topology,
                '<Geometry GeometryType="XYZ">'
                + hdf(f"{frame}/position", f"{n} 3")
                + "</Geometry>",
                '<Attribute Name="velocity" AttributeType="Vector" Center="Node">'
                + hdf(f"{frame}/velocity", f"{n} 3")
                + "</Attribute>",
                *(
                    [
                        '<Attribute Name="angular_velocity" AttributeType="Vector" '
                        'Center="Node">'
                        + hdf(f"{frame}/angular_velocity", f"{n} 3")
                        + "</Attribute>"
                    ]
                    if spin
                    else []
                ),
                '<Attribute Name="position" AttributeType="Vector" Center="Node">'
                + hdf(f"{frame}/position", f"{n} 3")
                + "</Attribute>",
                '<Attribute Name="radius" AttributeType="Scalar" Center="Node">'
                + hdf(f"{base}/radius", f"{n}")
                + "</Attribute>",
                '<Attribute Name="species" AttributeType="Scalar" Center="Node">'
                + hdf(f"{base}/species", f"{n}", "Int", 4)
                + "</Attribute>",
                "</Grid>",
            ]
        lines += ["</Grid>", "</Domain>", "</Xdmf>", ""]
    finally:
        if handle is None:
            f.close()
    out = xdmf_path(h5_path)
    return replace_file(out, "\n".join(lines), tmp=out.with_name(out.name + ".tmp"))
