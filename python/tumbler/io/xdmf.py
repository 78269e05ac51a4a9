"""XDMF sidecar: lets ParaView (Xdmf3 reader) open the HDF5 trajectory as a time series of
points with radius, species and velocity."""

from __future__ import annotations

import os
from pathlib import Path
from xml.sax.saxutils import escape

import h5py

GROUP = "beads"


def xdmf_path(h5_path: str | Path) -> Path:
    """``RUN.h5`` -> ``RUN.xdmf``."""
    return Path(h5_path).with_suffix(".xdmf")


def write_xdmf(h5_path: str | Path, handle: h5py.File | None = None) -> Path:
    """Write (atomically replace) the XDMF file next to ``h5_path``, listing every frame."""
    h5_path = Path(h5_path)
    f = handle if handle is not None else h5py.File(h5_path, "r")
    try:
        beads = f[f"particles/{GROUP}"]
        times = beads["position/time"][()]
        n = beads["radius"].shape[0]
        name = escape(h5_path.name)
        base = f"/particles/{GROUP}"
        lines = [
            '<?xml version="1.0" ?>',
            '<Xdmf Version="3.0">',
            "<Domain>",
            '<Grid Name="beads" GridType="Collection" CollectionType="Temporal">',
        ]
        for k, t in enumerate(times):

            def slab(path: str, cols: int, k: int = k) -> str:
                dims = f"{n} {cols}" if cols > 1 else f"{n}"
                return (
                    f'<DataItem ItemType="HyperSlab" Dimensions="{dims}" Type="HyperSlab">'
                    f'<DataItem Dimensions="3 3" Format="XML">{k} 0 0 1 1 1 1 {n} {cols}'
                    "</DataItem>"
                    f'<DataItem Dimensions="1 {n} {cols}" NumberType="Float" Precision="8" '
                    f'Format="HDF">{name}:{path}</DataItem></DataItem>'
                )

            lines += [
                f'<Grid Name="frame{k}" GridType="Uniform">',
                f'<Time Value="{float(t)!r}"/>',
                f'<Topology TopologyType="Polyvertex" NumberOfElements="{n}"/>',
                '<Geometry GeometryType="XYZ">' + slab(f"{base}/position/value", 3) + "</Geometry>",
                '<Attribute Name="velocity" AttributeType="Vector" Center="Node">'
                + slab(f"{base}/velocity/value", 3)
                + "</Attribute>",
                '<Attribute Name="radius" AttributeType="Scalar" Center="Node">'
                f'<DataItem Dimensions="{n}" NumberType="Float" Precision="8" Format="HDF">'
                f"{name}:{base}/radius</DataItem></Attribute>",
                '<Attribute Name="species" AttributeType="Scalar" Center="Node">'
                f'<DataItem Dimensions="{n}" NumberType="Int" Precision="4" Format="HDF">'
                f"{name}:{base}/species</DataItem></Attribute>",
                "</Grid>",
            ]
        lines += ["</Grid>", "</Domain>", "</Xdmf>", ""]
    finally:
        if handle is None:
            f.close()
    out = xdmf_path(h5_path)
    tmp = out.with_suffix(".xdmf.tmp")
    try:
        tmp.write_text("\n".join(lines))
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return out
