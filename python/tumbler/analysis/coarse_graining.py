"""Coarse-grained continuum fields on the drum's cross-section: solid fraction, species volume
fractions, velocity and granular temperature on a regular x-y grid.

The standard coarse-graining of discrete particles (I. Goldhirsch 2010, Granular Matter 12,
239; T. Weinhart, A. R. Thornton, S. Luding, O. Bokhove 2012, Granular Matter 14, 289), in the
cross-section: each particle's volume V_i and mass m_i are spread over the x-y plane with a
normalised 2-D kernel W centred on its centre, and the axial direction is averaged over the
drum length L (or over an axial slab of thickness L / n):

- solid fraction        phi(r)  = sum_i V_i W(r - r_i) / L                      [1]
- species volume frac.  phi_s(r) = sum_{i in s} V_i W(r - r_i) / L                [1]
- mass density          rho(r)  = sum_i m_i W(r - r_i) / L                      [kg/m^3]
- momentum density      p(r)    = sum_i m_i v_i W(r - r_i) / L                  [kg/(m^2 s)]
- velocity              V(r)    = p(r) / rho(r)  (mass-weighted)                [m/s]
- granular temperature  T(r)    = (1/3) sum_i m_i |v_i - V(r)|^2 W(r - r_i) / (L rho(r))
                                = (1/3) [sum_i m_i |v_i|^2 W / L - rho |V|^2] / rho  [m^2/s^2]

T is one third of the trace of the kinetic stress sigma^k = sum_i m_i v'_i v'_i W / L
(Goldhirsch 2010; Weinhart et al. 2012), divided by rho: the fluctuation velocity variance per
component, per unit mass, so that beads with independent random velocities of variance
sigma^2 in each component give T = sigma^2; the kinetic fluctuation energy density is
(3/2) rho T. (Not the 2-D convention with 1/2 of the in-plane trace.)

T also holds the spread of the mean flow over the kernel, (1/3) |grad V|^2 <|r - r_i|^2>
(<|r - r_i|^2> = 1.90 w^2 for the Gaussian cut at 3 w, 5/28 c^2 for Lucy): rigid rotation
gives (1/3) Omega^2 1.90 w^2 (6e-6 m^2/s^2 at 15 rpm, w = 2 mm), and a layer sheared at
gamma = 30 1/s about 1e-3 m^2/s^2 for w = 2 mm, which can exceed the beads' own fluctuations:
choose ``width`` small against the layer depth, or compare T with that floor.

Geometry as everywhere in :mod:`tumbler.analysis`: drum axis z through x = y = 0, gravity -y,
z periodic in [-L/2, L/2); SI units (lengths m, velocities m/s, masses kg).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tumbler.analysis import _validation as v
from tumbler.analysis.free_surface import FreeSurface

if TYPE_CHECKING:  # xarray is imported where a Dataset is made or read: it costs ~0.5 s
    import xarray as xr

__all__ = [
    "DENSITY",
    "GAUSSIAN_CUTOFF",
    "KERNELS",
    "MIN_FRACTION",
    "coarse_grain",
    "solid_fraction_surface",
]

#: The kernels :func:`coarse_grain` knows.
KERNELS = ("gaussian", "lucy")

#: The Gaussian kernel is cut off at this many standard deviations (and renormalised).
GAUSSIAN_CUTOFF = 3.0

#: Material density [kg/m^3] used when neither masses nor a density are given: the package's
#: default glass (tumbler.setup.mixtures; not imported, analysis sits below setup).
DENSITY = 2500.0

#: Velocity, temperature and concentration are NaN where the mass density is below this
#: fraction of the particles' mean material density (a solid fraction of 0.05 for one material).
MIN_FRACTION = 0.05

_REFERENCE = (
    "Goldhirsch 2010, Granular Matter 12, 239; Weinhart, Thornton, Luding, Bokhove 2012, "
    "Granular Matter 14, 289; Lucy 1977, Astron. J. 82, 1013 (Lucy kernel)"
)


def _gaussian(r2: NDArray[np.float64], width: float) -> NDArray[np.float64]:
    """2-D Gaussian of standard deviation ``width``, exp(-r^2 / 2 w^2) / (2 pi w^2) [1/m^2],
    zero beyond ``GAUSSIAN_CUTOFF`` w."""
    w = np.exp(-0.5 * r2 / width**2) / (2.0 * math.pi * width**2)
    return np.where(r2 <= (GAUSSIAN_CUTOFF * width) ** 2, w, 0.0)


def _lucy(r2: NDArray[np.float64], width: float) -> NDArray[np.float64]:
    """Lucy's quartic kernel (Lucy 1977) in 2-D, radius c = ``width``:
    5 / (pi c^2) (1 + 3 s) (1 - s)^3 for s = r / c < 1, else 0 [1/m^2]."""
    s = np.sqrt(r2) / width
    w = 5.0 / (math.pi * width**2) * (1.0 + 3.0 * s) * (1.0 - s) ** 3
    return np.where(s < 1.0, w, 0.0)


def _cutoff(kernel: str, width: float) -> float:
    return GAUSSIAN_CUTOFF * width if kernel == "gaussian" else width


class _Grid:
    """The nodes x_k = k h, y_l = l h (|k|, |l| <= K = floor(R / h)) and which of them lie in
    the drum (x^2 + y^2 <= R^2)."""

    def __init__(self, radius: float, spacing: float) -> None:
        self.spacing = spacing
        self.half = int(math.floor(radius / spacing * (1.0 + 1e-12)))
        self.coords = spacing * np.arange(-self.half, self.half + 1, dtype=np.float64)
        self.n = self.coords.size
        yy, xx = np.meshgrid(self.coords, self.coords, indexing="ij")
        self.inside = xx**2 + yy**2 <= radius**2 * (1.0 + 1e-12)  # (ny, nx)

    def node_inside(self, kx: NDArray[np.intp], ky: NDArray[np.intp]) -> NDArray[np.bool_]:
        """Whether the nodes of integer indices (kx, ky) exist and lie in the drum."""
        ix, iy = kx + self.half, ky + self.half
        ok = (ix >= 0) & (ix < self.n) & (iy >= 0) & (iy < self.n)
        return ok & self.inside[np.clip(iy, 0, self.n - 1), np.clip(ix, 0, self.n - 1)]


def _frame_sums(
    xy: NDArray[np.float64],
    cell: NDArray[np.intp],
    quantities: NDArray[np.float64],
    grid: _Grid,
    kernel: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    cutoff: float,
    n_cells: int,
) -> NDArray[np.float64]:
    """sum_i q_i w_ij for every quantity q (rows of ``quantities``, shape (Q, N)) and node j of
    every slab, shape (Q, n_cells): the kernel weights w_ij [1/m^2] of each particle normalised
    over the nodes inside the drum so that sum_j w_ij h^2 = 1.

    A fixed stencil of (2 m + 1)^2 integer offsets around each particle's nearest node covers
    every node within the cut-off; the loop runs over the 2 m + 1 stencil columns (a grid axis),
    each vectorised over all particles, and accumulates by np.bincount on flat node indices.
    """
    h = grid.spacing
    m = int(math.ceil(cutoff / h + 0.5))
    offsets = np.arange(-m, m + 1)
    ix0 = np.rint(xy[:, 0] / h).astype(np.intp)
    ky = np.rint(xy[:, 1] / h).astype(np.intp)[:, None] + offsets  # (N, 2m + 1)
    dy2 = (ky * h - xy[:, 1:2]) ** 2

    def column(a: int) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
        kx = ix0 + a
        w = kernel((kx * h - xy[:, 0])[:, None] ** 2 + dy2)
        return kx, np.where(grid.node_inside(kx[:, None], ky), w, 0.0)

    # pass 1: each particle's kernel summed over its nodes in the drum (its normalisation)
    total = np.zeros(xy.shape[0])
    for a in offsets:
        total += column(int(a))[1].sum(axis=1)
    if np.any(total <= 0.0):  # excluded by spacing <= cutoff / 2 (see coarse_grain)
        raise ValueError("a particle has no grid node inside the drum within the kernel's cut-off")
    scale = 1.0 / (total * h * h)
    # pass 2: normalised weights, accumulated per quantity on flat (slab, y, x) indices
    sums = np.zeros((quantities.shape[0], n_cells))
    base = cell[:, None] * grid.n * grid.n + (ky + grid.half) * grid.n
    for a in offsets:
        kx, w = column(int(a))
        w *= scale[:, None]
        keep = w > 0.0
        flat = (base + (kx + grid.half)[:, None])[keep]
        rows = np.nonzero(keep)[0]
        wk = w[keep]
        for q in range(quantities.shape[0]):
            sums[q] += np.bincount(flat, weights=wk * quantities[q, rows], minlength=n_cells)
    return sums


def _frames(name: str, value: ArrayLike) -> NDArray[np.float64]:
    arr = v.positions_array(name, value, frames=True)
    return arr[None] if arr.ndim == 2 else arr


def _species_labels(value: ArrayLike, n: int) -> NDArray[np.intp]:
    """Integer species labels >= 0, one per particle (0 small, 1 large)."""
    if value is None or isinstance(value, (str, bytes)):
        raise TypeError(f"species must be an array of integer labels, got {type(value).__name__}")
    arr = np.asarray(value)
    if arr.dtype.kind == "f" and np.all(np.isfinite(arr)) and np.all(arr == np.round(arr)):
        arr = arr.astype(np.intp)
    if arr.dtype.kind not in "iu":
        raise TypeError(f"species must hold integer labels (0 small, 1 large), got {arr.dtype}")
    if arr.ndim != 1 or arr.size != n:
        raise ValueError(f"species must have shape ({n},) (one per particle), got {arr.shape}")
    if np.any(arr < 0):
        raise ValueError("species labels must be >= 0")
    return arr.astype(np.intp)


def _times(time: ArrayLike | None, n_frames: int) -> NDArray[np.float64] | None:
    if time is None:
        return None
    t = np.atleast_1d(v.as_float_array("time", time))
    if t.ndim != 1 or t.size != n_frames:
        raise ValueError(f"time must hold one time per frame ({n_frames}), got shape {t.shape}")
    v.check_finite("time", t)
    v.strictly_increasing("time", t)
    return t


def coarse_grain(
    positions: ArrayLike,
    velocities: ArrayLike,
    radii: ArrayLike,
    species: ArrayLike,
    *,
    drum_radius: float,
    drum_length: float,
    width: float,
    spacing: float,
    kernel: str = "gaussian",
    axial_slabs: int | None = None,
    masses: ArrayLike | None = None,
    density: float | None = None,
    time: ArrayLike | None = None,
    average: bool = True,
    min_fraction: float = MIN_FRACTION,
) -> xr.Dataset:
    """Coarse-grained fields of one frame, or of several frames averaged over the window.

    Formulas (module docstring; Goldhirsch 2010, Granular Matter 12, 239; Weinhart et al. 2012,
    Granular Matter 14, 289): phi = sum_i V_i W(r - r_i) / L, rho = sum_i m_i W / L,
    V = sum_i m_i v_i W / (L rho), T = (1/3) sum_i m_i |v_i - V(r)|^2 W / (L rho) [m^2/s^2]
    (one third of the trace of the kinetic stress over rho: T = sigma^2 for random velocities
    of variance sigma^2 per component), V_i = 4/3 pi r_i^3.

    Kernel W (2-D, in the cross-section; the axial direction is averaged over L, or over each of
    ``axial_slabs`` slabs of thickness L / n, a particle belonging to the slab of its centre):
    ``"gaussian"``, exp(-r^2 / 2 w^2) / (2 pi w^2) cut off at 3 w; ``"lucy"``, Lucy's quartic
    kernel (Lucy 1977, Astron. J. 82, 1013) 5 / (pi c^2) (1 + 3 s)(1 - s)^3, s = r / c < 1,
    c = ``width``. Discrete normalisation: each particle's kernel values at the grid nodes
    inside the drum are scaled to sum to 1 / h^2 (h = ``spacing``, h^2 the cell area), so that
    sum over nodes of phi h^2 L is the particles' total volume to rounding, whatever the grid
    and however close a particle is to the wall. Near the wall the part of a kernel that would
    fall outside the drum is thereby given back to the particle's nodes inside: no volume or
    mass is lost, and phi at the wall of a bed that fills the drum to it is less depressed than
    with a kernel cut at the wall (half the bulk there): for centres uniform up to the wall the
    Gaussian gives ln 2 = 0.69 of the bulk at the wall in the continuum limit (measured 0.7-0.8
    on the grid) and a few per cent above the bulk a cut-off inside, where the folded-back
    volume lands. Read the fields within one cut-off of the wall (and of the free surface)
    as smoothed, not as the local packing.

    Time average (F frames, ``average=True``): the densities phi, phi_s, rho, p and
    sum m |v|^2 W / L are averaged over the frames; V = <p> / <rho> and T is taken about that
    mean V (so T includes the velocity's fluctuations in time, Weinhart et al.'s time-averaged
    fields). With ``average=False`` every frame gets its own fields along a ``time`` dimension.

    No material: where rho < ``min_fraction`` x the particles' mean material density
    (sum m / sum V), velocity, temperature and concentration_small are NaN by definition (a
    mask, not an error); phi, the volume fractions and rho are 0 there. Nodes outside the drum
    have no material.

    Args:
        positions: centres, shape (N, 3) or (F, N, 3) [m]; every centre inside the drum.
        velocities: velocities, the same shape [m/s].
        radii: radii, shape (N,) [m].
        species: integer species labels, shape (N,) (0 small, 1 large; any labels >= 0).
        drum_radius: R [m].
        drum_length: L, the axial length the fields are averaged over [m].
        width: kernel width [m]: the Gaussian's standard deviation, Lucy's radius.
        spacing: grid spacing h [m]; at most half the kernel's cut-off (1.5 ``width`` for the
            Gaussian, ``width`` / 2 for Lucy) so that every particle has nodes inside the drum
            within its cut-off.
        kernel: ``"gaussian"`` or ``"lucy"``.
        axial_slabs: None (average along the whole axis) or a number n >= 1 of equal axial
            slabs of [-L/2, L/2) (z is wrapped periodically), a ``z_slab`` dimension.
        masses: particle masses, shape (N,) [kg]; or give ``density`` [kg/m^3] (m = rho V);
            neither: ``DENSITY``. Velocity and temperature are mass-weighted.
        density: material density [kg/m^3] when ``masses`` is not given.
        time: time of each frame [s], shape (F,) (a number for one frame); increasing. Needed
            for ``average=False``; else recorded as the averaging window (attributes
            ``time_start``, ``time_end``).
        average: average the frames of an (F, N, 3) input (True) or keep them along ``time``
            (a single (N, 3) frame never has a ``time`` dimension).
        min_fraction: the no-material threshold (above), in (0, 1).

    Returns:
        An :class:`xarray.Dataset` with coordinates ``x``, ``y`` [m] (and ``z_slab`` [m],
        ``time`` [s], ``species``), data variables ``solid_fraction``, ``volume_fraction``
        (``species`` dimension), ``concentration_small`` (phi_0 / phi), ``mass_density``,
        ``velocity_x``, ``velocity_y``, ``velocity_z``, ``granular_temperature`` (dims
        [time,] [species,] [z_slab,] y, x), each with ``units``; the parameters as attributes.
        ``ds.to_netcdf(path, engine="h5netcdf")`` writes it.
    """
    pos = v.positions_array("positions", positions, frames=True)
    stacked = pos.ndim == 3
    pos = pos if stacked else pos[None]
    vel = _frames("velocities", velocities)
    if vel.shape != pos.shape:
        raise ValueError(f"velocities has shape {vel.shape}, positions {pos.shape}")
    n_frames, n = pos.shape[:2]
    rad = v.vector_array("radii", radii, n, positive=True)
    labels = _species_labels(species, n)
    radius = v.positive_scalar("drum_radius", drum_radius, "m")
    length = v.positive_scalar("drum_length", drum_length, "m")
    w = v.positive_scalar("width", width, "m")
    h = v.positive_scalar("spacing", spacing, "m")
    if kernel not in KERNELS:
        raise ValueError(f"kernel must be one of {', '.join(map(repr, KERNELS))}; got {kernel!r}")
    cutoff = _cutoff(kernel, w)
    if h > 0.5 * cutoff:
        raise ValueError(
            f"spacing {h!r} m exceeds half the {kernel} kernel's cut-off ({cutoff!r} m): the "
            "kernel would cover too few grid nodes"
        )
    if cutoff >= radius:
        raise ValueError(f"width: the kernel's cut-off {cutoff!r} m must be below drum_radius")
    slabs = 1 if axial_slabs is None else v.int_at_least("axial_slabs", axial_slabs, 1)
    frac = v.open_fraction("min_fraction", min_fraction)
    if not isinstance(average, (bool, np.bool_)):
        raise TypeError(f"average must be True or False, got {average!r}")
    volume = 4.0 / 3.0 * math.pi * rad**3
    if masses is not None:
        if density is not None:
            raise ValueError("give masses or density, not both")
        mass = v.vector_array("masses", masses, n, positive=True)
    else:
        rho_s = DENSITY if density is None else v.positive_scalar("density", density, "kg/m^3")
        mass = rho_s * volume
    t = _times(time, n_frames)
    keep_frames = stacked and not average
    if keep_frames and t is None:
        raise ValueError("time: give the frames' times [s] to keep them apart (average=False)")
    rho_outside = np.hypot(pos[..., 0], pos[..., 1]) > radius * (1.0 + 1e-12)
    if rho_outside.any():
        raise ValueError(
            f"positions: {int(rho_outside.sum())} particle centre(s) lie outside the drum "
            f"(more than drum_radius = {radius!r} m from the axis)"
        )

    grid = _Grid(radius, h)
    kern = (lambda r2: _gaussian(r2, w)) if kernel == "gaussian" else (lambda r2: _lucy(r2, w))
    n_species = int(labels.max()) + 1
    n_cells = slabs * grid.n * grid.n
    slab_length = length / slabs
    # rows: volume, volume per species, mass, momentum (3), m |v|^2
    n_q = 1 + n_species + 1 + 3 + 1
    per_frame = np.zeros((n_frames if keep_frames else 1, n_q, n_cells))
    for k in range(n_frames):
        z = np.mod(pos[k, :, 2] + 0.5 * length, length)  # periodic axis, from -L/2
        cell = np.minimum((z / slab_length).astype(np.intp), slabs - 1)
        q = np.empty((n_q, n))
        q[0] = volume
        q[1 : 1 + n_species] = volume * (labels == np.arange(n_species)[:, None])
        q[1 + n_species] = mass
        q[2 + n_species : 5 + n_species] = mass * vel[k].T
        q[5 + n_species] = mass * np.einsum("ij,ij->i", vel[k], vel[k])
        sums = _frame_sums(pos[k, :, :2], cell, q, grid, kern, cutoff, n_cells)
        per_frame[k if keep_frames else 0] += sums
    if not keep_frames:
        per_frame /= n_frames
    dens = per_frame.reshape(per_frame.shape[0], n_q, slabs, grid.n, grid.n) / slab_length

    phi = dens[:, 0]
    phi_s = dens[:, 1 : 1 + n_species]
    rho = dens[:, 1 + n_species]
    mom = dens[:, 2 + n_species : 5 + n_species]
    energy = dens[:, 5 + n_species]
    material = float(mass.sum() / volume.sum())
    has = rho >= frac * material
    safe = np.where(has, rho, 1.0)
    vel_field = np.where(has[:, None], mom / safe[:, None], np.nan)
    # exact value >= 0 (Cauchy-Schwarz); max() only removes rounding below zero
    temp = np.where(
        has, np.maximum(energy / safe - np.nansum(vel_field**2, axis=1), 0.0) / 3.0, np.nan
    )
    conc = np.where(has, phi_s[:, 0] / np.where(has, phi, 1.0), np.nan)

    return _dataset(
        phi,
        phi_s,
        rho,
        vel_field,
        temp,
        conc,
        grid,
        slabs,
        length,
        t,
        keep_frames,
        attrs={
            "kernel": kernel,
            "width": w,
            "cutoff": cutoff,
            "spacing": h,
            "drum_radius": radius,
            "drum_length": length,
            "axial_slabs": slabs if axial_slabs is not None else 0,
            "min_fraction": frac,
            "material_density": material,
            "n_frames": n_frames,
            "averaging": (
                "per frame"
                if keep_frames
                else "single frame"
                if n_frames == 1
                else f"mean over {n_frames} frames"
            ),
            **({} if t is None else {"time_start": float(t[0]), "time_end": float(t[-1])}),
            "granular_temperature_definition": (
                "T = (1/3) sum_i m_i |v_i - V|^2 W / (L rho): one third of the trace of the "
                "kinetic stress over the mass density [m^2/s^2]"
            ),
            "normalisation": (
                "each particle's kernel weights over the grid nodes inside the drum sum to "
                "1 / spacing^2: sum(phi) spacing^2 L = total particle volume"
            ),
            "references": _REFERENCE,
        },
    )


_VARIABLES = {
    "solid_fraction": ("1", "solid (volume) fraction"),
    "volume_fraction": ("1", "volume fraction of each species"),
    "concentration_small": ("1", "small-bead fraction of the solid, phi_0 / phi"),
    "mass_density": ("kg m-3", "mass density"),
    "velocity_x": ("m s-1", "mass-weighted velocity, x"),
    "velocity_y": ("m s-1", "mass-weighted velocity, y"),
    "velocity_z": ("m s-1", "mass-weighted velocity, z"),
    "granular_temperature": ("m2 s-2", "granular temperature (1/3 of the trace)"),
}


def _dataset(
    phi: NDArray,
    phi_s: NDArray,
    rho: NDArray,
    vel: NDArray,
    temp: NDArray,
    conc: NDArray,
    grid: _Grid,
    slabs: int,
    length: float,
    t: NDArray | None,
    keep_frames: bool,
    attrs: dict,
) -> xr.Dataset:
    """The Dataset; arrays come as (F', [Q,] slabs, y, x) and lose the axes not asked for."""
    lead = ["time"] if keep_frames else []
    space = (["z_slab"] if attrs["axial_slabs"] else []) + ["y", "x"]

    def shape(arr: NDArray, extra: list[str]) -> tuple[list[str], NDArray]:
        out = arr if keep_frames else arr[0]
        if not attrs["axial_slabs"]:
            out = out[..., 0, :, :]
        return lead + extra + space, out

    data = {
        "solid_fraction": shape(phi, []),
        "volume_fraction": shape(phi_s, ["species"]),
        "concentration_small": shape(conc, []),
        "mass_density": shape(rho, []),
        "velocity_x": shape(vel[:, 0], []),
        "velocity_y": shape(vel[:, 1], []),
        "velocity_z": shape(vel[:, 2], []),
        "granular_temperature": shape(temp, []),
    }
    coords: dict[str, tuple] = {
        "x": ("x", grid.coords, {"units": "m", "long_name": "x (cross-section)"}),
        "y": ("y", grid.coords.copy(), {"units": "m", "long_name": "y (up, against gravity)"}),
        "species": ("species", np.arange(phi_s.shape[1]), {"long_name": "species (0 small)"}),
    }
    if attrs["axial_slabs"]:
        edges = -0.5 * length + length / slabs * np.arange(slabs + 1)
        coords["z_slab"] = (
            "z_slab",
            0.5 * (edges[1:] + edges[:-1]),
            {"units": "m", "long_name": "centre of the axial slab"},
        )
    if keep_frames:
        coords["time"] = ("time", t, {"units": "s"})
    variables = {
        name: (dims, values, {"units": _VARIABLES[name][0], "long_name": _VARIABLES[name][1]})
        for name, (dims, values) in data.items()
    }
    import xarray as xr

    return xr.Dataset(variables, coords=coords, attrs=attrs)


def solid_fraction_surface(dataset: xr.Dataset, *, level: float = 0.5) -> FreeSurface:
    """The free surface as the straight line fitted to the phi = ``level`` x phi_bulk contour.

    phi_bulk is the median of the solid fraction over the nodes where it exceeds half its
    maximum (the bed's interior, robust to the near-wall and surface nodes). In each grid column
    x (|x| < R), scanning down from the top, the first height where phi reaches the level is
    found by linear interpolation between the two nodes either side; crossings closer to the
    wall than the kernel's cut-off plus one spacing are dropped (there the wall, not the
    surface, shapes phi, and a column whose top node is the wall crosses nothing). A
    least-squares line y = tan(a) x + b through the crossings is the surface. For a flat
    interface and a symmetric kernel the half-bulk contour is the interface itself.

    Args:
        dataset: a :func:`coarse_grain` result with a 2-D (y, x) ``solid_fraction`` (select one
            time / slab first).
        level: the contour as a fraction of phi_bulk, in (0, 1).

    Returns:
        A :class:`~tumbler.analysis.free_surface.FreeSurface` (fitted to the fields, so its
        ``surface_indices`` are empty).
    """
    import xarray as xr

    if not isinstance(dataset, xr.Dataset):
        raise TypeError(f"dataset must be an xarray.Dataset, got {type(dataset).__name__}")
    frac = v.open_fraction("level", level)
    if "solid_fraction" not in dataset:
        raise ValueError("dataset has no solid_fraction")
    phi_da = dataset["solid_fraction"]
    if phi_da.dims != ("y", "x"):
        raise ValueError(
            f"dataset: solid_fraction must have dims ('y', 'x'), got {phi_da.dims}; select one "
            "time or slab first (e.g. dataset.isel(time=0))"
        )
    radius = v.positive_scalar("drum_radius", dataset.attrs.get("drum_radius"), "m")
    margin = float(dataset.attrs.get("cutoff", 0.0)) + float(dataset.attrs.get("spacing", 0.0))
    phi = np.asarray(phi_da.values, dtype=np.float64)
    x = np.asarray(dataset["x"].values, dtype=np.float64)
    y = np.asarray(dataset["y"].values, dtype=np.float64)
    top = float(np.nanmax(phi)) if phi.size else 0.0
    if not top > 0:
        raise ValueError("dataset: solid_fraction is zero everywhere: no bed, no surface")
    bulk = float(np.median(phi[phi >= 0.5 * top]))
    thr = frac * bulk
    reached = phi >= thr  # (ny, nx), y increasing
    has = reached.any(axis=0)
    j_top = phi.shape[0] - 1 - np.argmax(reached[::-1], axis=0)  # topmost node at the level
    cols = np.nonzero(has & (j_top < phi.shape[0] - 1))[0]
    j = j_top[cols]
    above, below = phi[j + 1, cols], phi[j, cols]
    yc = y[j] + (below - thr) / (below - above) * (y[j + 1] - y[j])
    xc = x[cols]
    inside_above = x[cols] ** 2 + y[j + 1] ** 2 <= radius**2
    ok = inside_above & (np.hypot(xc, yc) <= radius - margin)
    if np.count_nonzero(ok) < 3:
        raise ValueError(
            "dataset: fewer than 3 grid columns cross the half-bulk solid fraction away from "
            "the wall: no free surface to fit"
        )
    slope, offset = np.polyfit(xc[ok], yc[ok], 1)
    return FreeSurface(angle=math.atan(slope), offset=float(offset), drum_radius=radius)
