"""Cross-section snapshot images (small beads light, large dark, as in the paper's Fig. 8)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from tumbler.analysis.plots import plot_cross_section
from tumbler.io.hdf5 import Trajectory


def snapshot_figure(
    positions: np.ndarray,
    radii: np.ndarray,
    drum_radius: float,
    species: np.ndarray | None = None,
    title: str | None = None,
    rpm: float | None = None,
) -> Figure:
    """A matplotlib Figure of the cross-section (uses ``tumbler.analysis.plots``), with a key of
    the species and, given ``rpm``, an arrow for the sense of rotation.

    Args:
        positions: (N, 3) [m]. radii: (N,) [m]. drum_radius: [m].
        species: (N,) labels; label 0 is drawn as the small (light) species. Default: by radius.
        rpm: the drum's rotation rate (> 0 counter-clockwise seen from +z); None: no arrow.
    """
    small = None
    labels = ("small", "large")
    if species is not None:
        species = np.asarray(species)
        if (species == 0).any() and (species != 0).any():
            small = species == 0
            labels = ("species 0 (small)", "other species")
            if len(np.unique(species)) == 2:
                labels = ("species 0 (small)", f"species {int(species[species != 0][0])} (large)")
    return plot_cross_section(
        positions, radii, drum_radius, small, title=title, labels=labels, rotation=rpm
    )


def save_snapshot(
    source, output: str | Path, time: float | None = None, dpi: int = 150
) -> tuple[Path, float]:
    """Write a cross-section PNG.

    Args:
        source: a :class:`tumbler.Simulation` (its current state) or an HDF5 trajectory path
            (the frame nearest to ``time``; default the last frame).
        output: image file (.png, .pdf, .svg).
        time: [s], for files only.

    Returns:
        (path written, time of the frame drawn [s]).
    """
    if isinstance(source, (str, Path)):
        with Trajectory(source) as tr:
            k = tr.n_frames - 1 if time is None else tr.frame_index(time)
            if k < 0:
                raise ValueError(f"{source} holds no frame")
            t = float(tr.frame_times[k])
            rpm = float(tr.file["parameters/drum"].attrs["rpm"])
            fig = snapshot_figure(
                tr.position(k),
                tr.radii,
                tr.drum_radius,
                tr.species,
                title=f"t = {t:.2f} s",
                rpm=rpm,
            )
    else:
        if time is not None:
            raise ValueError("time= selects a frame of a file; a Simulation is drawn as it is")
        t = source.time
        fig = snapshot_figure(
            source.positions,
            source.radii,
            source.drum.radius,
            source.species,
            title=f"t = {t:.2f} s",
            rpm=source.drum.rpm,
        )
    FigureCanvasAgg(fig)
    output = Path(output)
    fig.savefig(output, dpi=dpi, bbox_inches="tight")
    return output, t
