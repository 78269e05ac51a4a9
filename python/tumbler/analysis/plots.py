"""matplotlib figures for the paper's observables. Every function returns the Figure (it never
calls ``plt.show()``); pass ``ax`` to draw into an existing Axes (e.g. to overlay runs).

Lengths are plotted in mm or cm as the paper does; inputs are SI like everywhere else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import EllipseCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle, FancyArrowPatch, Patch
from numpy.typing import ArrayLike

from tumbler.analysis import _validation as v
from tumbler.analysis.coarse_graining import solid_fraction_surface
from tumbler.analysis.fits import (
    PHI_T,
    DampedCosineFit,
    SaturationFit,
    SizeRatioFit,
    StretchedCosineFit,
)
from tumbler.analysis.free_surface import FreeSurface

if TYPE_CHECKING:  # xarray is imported where a Dataset is read: it costs ~0.5 s
    import xarray as xr
from tumbler.analysis.order_parameter import ShellProfiles
from tumbler.analysis.spectrum import FluctuationSpectrum

__all__ = [
    "plot_angle_of_repose",
    "plot_centroid_distance",
    "plot_centroid_projection",
    "plot_cross_section",
    "plot_fields",
    "plot_filling_dependence",
    "plot_order_parameter",
    "plot_shell_profile",
    "plot_size_ratio",
    "plot_spectrum",
]


def _axes(ax: Axes | None, figsize=(5.0, 3.6)) -> tuple[Figure, Axes]:
    if ax is None:
        fig = Figure(figsize=figsize, layout="constrained")
        return fig, fig.add_subplot()
    if not isinstance(ax, Axes):
        raise TypeError(f"ax must be a matplotlib Axes or None, got {type(ax).__name__}")
    return ax.figure, ax


def _pair(x, y, xname, yname, min_size=1):
    x = v.series_array(xname, x, min_size=min_size)
    y = v.series_array(yname, y, min_size=min_size)
    v.same_length(**{xname: x, yname: y})
    return x, y


def plot_shell_profile(profile: ShellProfiles, *, ax: Axes | None = None) -> Figure:
    """Volume fraction of small, large and all beads per shell against radius (paper Fig. 3)."""
    if not isinstance(profile, ShellProfiles):
        raise TypeError(f"profile must be a ShellProfiles, got {type(profile).__name__}")
    fig, ax = _axes(ax)
    r_cm = profile.centers * 100.0
    ax.plot(r_cm, profile.small, "D-", ms=4, lw=0.8, label="small")
    ax.plot(r_cm, profile.large, "+-", ms=7, lw=1.2, label="large")
    ax.plot(r_cm, profile.total, "s-", ms=4, lw=1.8, label="total")
    ax.set_xlabel("distance from axis [cm]")
    ax.set_ylabel(r"volume fraction $\eta$")
    ax.set_xlim(0, profile.edges[-1] * 100.0)
    ax.legend(frameon=False)
    return fig


def _fit_label(fit: SaturationFit) -> str:
    text = (
        rf"fit: $q_\infty$={fit.q_inf:.3f}±{fit.q_inf_err:.2g}, "
        rf"$t_c$={fit.t_c:.3g}±{fit.t_c_err:.2g} s"
    )
    return text if fit.reliable else f"unreliable {text}"


def plot_order_parameter(
    t: ArrayLike,
    q: ArrayLike,
    fit: SaturationFit | None = None,
    *,
    label: str | None = None,
    ax: Axes | None = None,
) -> Figure:
    """q(t) with its saturation fit q_inf (1 - exp(-t / t_c)) (paper Fig. 4).

    The fit's label gives q_inf and t_c with their standard errors, and a shaded band its
    standard error (from the covariance). A fit that is not :attr:`SaturationFit.reliable` is
    drawn dotted, labelled "unreliable" and its reasons are written on the plot.
    """
    t, q = _pair(t, q, "t", "q")
    fig, ax = _axes(ax)
    (line,) = ax.plot(t, q, lw=0.8, label=label)
    bottom = min(0.0, float(q.min()))
    top = float(q.max())
    if fit is not None:
        if not isinstance(fit, SaturationFit):
            raise TypeError(f"fit must be a SaturationFit, got {type(fit).__name__}")
        tt = np.linspace(0.0, float(t.max()), 400)
        curve = fit(tt)
        color = line.get_color()
        ax.plot(
            tt, curve, "--" if fit.reliable else ":", color=color, lw=1.0, label=_fit_label(fit)
        )
        err = fit.uncertainty(tt)
        finite = np.isfinite(err)
        # the band is drawn where it is finite; the axis keeps to the data and the curve
        ax.fill_between(
            tt[finite],
            (curve - err)[finite],
            (curve + err)[finite],
            color=color,
            alpha=0.2,
            lw=0,
            label=r"fit $\pm 1\sigma$",
        )
        if np.all(np.isfinite(curve)):
            bottom = min(bottom, float(curve.min()))
            top = max(top, float(curve.max()))
        if not fit.reliable:
            ax.text(
                0.02,
                0.98,
                "fit not reliable:\n" + "\n".join(fit.problems),
                transform=ax.transAxes,
                va="top",
                ha="left",
                fontsize="x-small",
                color="C3",
                wrap=True,
            )
    ax.set_xlabel("t [s]")
    ax.set_ylabel("q(t)")
    pad = 0.08 * (top - bottom) if top > bottom else 0.1
    ax.set_ylim(bottom, top + (3.0 if fit is not None and not fit.reliable else 1.0) * pad)
    if label is not None or fit is not None:
        ax.legend(frameon=False, loc="lower right", fontsize="small")
    return fig


def plot_spectrum(
    spectrum: FluctuationSpectrum, *, label: str | None = None, ax: Axes | None = None
) -> Figure:
    """Power of q(t) - fit against frequency, the dominant period marked (paper Fig. 5)."""
    if not isinstance(spectrum, FluctuationSpectrum):
        raise TypeError(f"spectrum must be a FluctuationSpectrum, got {type(spectrum).__name__}")
    fig, ax = _axes(ax)
    (line,) = ax.plot(spectrum.frequencies, spectrum.power, lw=0.9, label=label)
    f0 = spectrum.dominant_frequency
    ax.axvline(
        f0,
        color=line.get_color(),
        ls=":",
        lw=0.8,
        label=f"T = {spectrum.dominant_period:.2f} ± {spectrum.dominant_period_err:.2f} s",
    )
    ax.set_xlabel("frequency [1/s]")
    ax.set_ylabel("power [1/Hz]")
    ax.legend(frameon=False)
    return fig


def plot_filling_dependence(
    filling_fraction: ArrayLike,
    q_inf: ArrayLike,
    n_c: ArrayLike,
    *,
    q_inf_err: ArrayLike | None = None,
    n_c_err: ArrayLike | None = None,
    label: str | None = None,
    axes: tuple[Axes, Axes] | None = None,
) -> Figure:
    """q_inf and n_c against the filling fraction, side by side (paper Figs. 6 and 7).

    Call again with ``axes=fig.axes`` to add another small-bead size.
    """
    f, qi = _pair(filling_fraction, q_inf, "filling_fraction", "q_inf")
    f, nc = _pair(f, n_c, "filling_fraction", "n_c")
    qe = None if q_inf_err is None else _pair(f, q_inf_err, "filling_fraction", "q_inf_err")[1]
    ne = None if n_c_err is None else _pair(f, n_c_err, "filling_fraction", "n_c_err")[1]
    if axes is None:
        fig = Figure(figsize=(9.0, 3.6), layout="constrained")
        ax_q, ax_n = fig.subplots(1, 2)
    else:
        if len(axes) != 2 or not all(isinstance(a, Axes) for a in axes):
            raise TypeError("axes must be a pair of matplotlib Axes")
        ax_q, ax_n = axes
        fig = ax_q.figure
    ax_q.errorbar(100 * f, qi, yerr=qe, marker="o", ms=4, capsize=2, label=label)
    ax_n.errorbar(100 * f, nc, yerr=ne, marker="o", ms=4, capsize=2, label=label)
    ax_q.set_ylabel(r"$q_\infty$")
    ax_n.set_ylabel(r"$n_c$")
    for a in (ax_q, ax_n):
        a.set_xlabel("filling fraction of the drum [%]")
        a.set_xlim(0, 100)
        if label is not None:
            a.legend(frameon=False)
    return fig


def plot_size_ratio(
    phi: ArrayLike,
    q_inf: ArrayLike,
    fit: SizeRatioFit | None = None,
    *,
    q_inf_err: ArrayLike | None = None,
    ax: Axes | None = None,
) -> Figure:
    """q_inf against Phi = r / R with the fit c (Phi_0 - Phi) and Phi_T marked (paper Fig. 8)."""
    phi, qi = _pair(phi, q_inf, "phi", "q_inf")
    qe = None if q_inf_err is None else _pair(phi, q_inf_err, "phi", "q_inf_err")[1]
    fig, ax = _axes(ax)
    ax.errorbar(phi, qi, yerr=qe, fmt="D", ms=4, capsize=2, label="data")
    if fit is not None:
        if not isinstance(fit, SizeRatioFit):
            raise TypeError(f"fit must be a SizeRatioFit, got {type(fit).__name__}")
        x = np.linspace(0.0, 1.2, 200)
        ax.plot(
            x,
            fit(x),
            "--",
            lw=1.0,
            label=(
                rf"fit: c={fit.c:.2f}±{fit.c_err:.2f}, "
                rf"$\Phi_0$={fit.phi0:.3f}±{fit.phi0_err:.3f}"
            ),
        )
    ax.axvline(PHI_T, ls=(0, (8, 4)), lw=0.8, color="0.4", label=r"$\Phi_T$")
    ax.set_xlim(0, 1.2)
    ax.set_ylim(0, 1)
    ax.set_xlabel(r"$\Phi = r/R$")
    ax.set_ylabel(r"$q_\infty$")
    ax.legend(frameon=False)
    return fig


def plot_cross_section(
    positions: ArrayLike,
    radii: ArrayLike,
    drum_radius: float,
    small: ArrayLike | None = None,
    *,
    surface: FreeSurface | None = None,
    title: str | None = None,
    ax: Axes | None = None,
    labels: tuple[str, str] | None = ("small", "large"),
    rotation: float | None = None,
) -> Figure:
    """Snapshot of the cross-section: small beads light, large beads dark (paper Fig. 9).

    Beads are drawn as circles of their true radius, projected along z (front beads on top).
    ``labels``: the key's names of the light and dark beads (None: no key). ``rotation``: the
    drum's rotation rate (any unit; its sign matters: > 0 counter-clockwise seen from +z), drawn
    as an arrow along the wall; None or 0: no arrow.
    """
    pos = v.positions_array("positions", positions)
    rad = v.vector_array("radii", radii, pos.shape[0], positive=True)
    radius = v.positive_scalar("drum_radius", drum_radius, "m")
    mask = v.species_mask(small, rad)
    fig, ax = _axes(ax, figsize=(4.2, 4.2))
    order = np.argsort(pos[:, 2])
    colors = np.where(mask[order, None], [[0.93, 0.93, 0.93, 1.0]], [[0.25, 0.25, 0.25, 1.0]])
    diam = 2.0 * rad[order] * 1000.0
    ax.add_collection(
        EllipseCollection(
            diam,
            diam,
            np.zeros_like(diam),
            units="xy",
            offsets=pos[order, :2] * 1000.0,
            offset_transform=ax.transData,
            facecolors=colors,
            edgecolors="0.5",
            linewidths=0.2,
        )
    )
    ax.add_patch(Circle((0.0, 0.0), radius * 1000.0, fill=False, lw=1.2, color="k"))
    if labels is not None:
        light, dark = (str(x) for x in labels)
        n_light = int(mask.sum())
        handles = [
            Patch(facecolor=(0.93, 0.93, 0.93), edgecolor="0.5", label=f"{light} ({n_light})"),
            Patch(
                facecolor=(0.25, 0.25, 0.25),
                edgecolor="0.5",
                label=f"{dark} ({mask.size - n_light})",
            ),
        ]
        ax.legend(
            handles=handles,
            loc="upper left",
            fontsize="small",
            frameon=False,
            bbox_to_anchor=(0.0, 1.0),
            borderaxespad=0.2,
        )
    if rotation is not None and v.real_scalar("rotation", rotation) != 0.0:
        r_mm = radius * 1000.0
        sense = 1.0 if rotation > 0 else -1.0
        start, end = np.radians(20.0), np.radians(70.0)  # upper right, outside the wall
        a, b = (start, end) if sense > 0 else (end, start)
        ax.add_patch(
            FancyArrowPatch(
                (1.06 * r_mm * np.cos(a), 1.06 * r_mm * np.sin(a)),
                (1.06 * r_mm * np.cos(b), 1.06 * r_mm * np.sin(b)),
                connectionstyle=f"arc3,rad={0.2 * sense}",
                arrowstyle="-|>",
                mutation_scale=12,
                lw=1.2,
                color="C3",
                label="rotation",
            )
        )
        ax.text(
            1.1 * r_mm * np.cos(np.radians(45)),
            1.1 * r_mm * np.sin(np.radians(45)),
            "ccw" if sense > 0 else "cw",
            color="C3",
            fontsize="small",
            ha="left",
            va="bottom",
        )
    if surface is not None:
        if not isinstance(surface, FreeSurface):
            raise TypeError(f"surface must be a FreeSurface, got {type(surface).__name__}")
        half = 0.5 * surface.chord_length
        c = surface.distance * surface.normal
        ends = np.array([c - half * surface.tangent, c + half * surface.tangent]) * 1000.0
        ax.plot(ends[:, 0], ends[:, 1], "r-", lw=0.8)
    lim = radius * 1000.0 * (1.2 if rotation else 1.03)
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    if title is not None:
        ax.set_title(title)
    return fig


def plot_centroid_projection(
    t: ArrayLike,
    xi: ArrayLike,
    fit: DampedCosineFit | StretchedCosineFit | None = None,
    *,
    ax: Axes | None = None,
) -> Figure:
    """xi_c(t) with the fitted oscillation and, dashed, its decaying envelope (paper Fig. 10)."""
    t, xi = _pair(t, xi, "t", "xi")
    fig, ax = _axes(ax)
    ax.plot(t, xi, lw=0.8, label=r"$\xi_c$")
    if fit is not None:
        if not isinstance(fit, (DampedCosineFit, StretchedCosineFit)):
            raise TypeError(f"fit must be a cosine fit, got {type(fit).__name__}")
        tt = np.linspace(max(0.0, float(t.min())), float(t.max()), 1000)
        ax.plot(tt, fit(tt), lw=0.8, alpha=0.7, label=f"fit: T={fit.period:.2f} s")
        env = fit.envelope(tt)
        ax.plot(tt, env, "k--", lw=0.8, label=rf"envelope, $t_c$={fit.t_c:.1f} s")
        ax.plot(tt, -env, "k--", lw=0.8)
    ax.axhline(0.0, color="0.7", lw=0.5)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"$\xi_c$")
    ax.legend(frameon=False, fontsize="small")
    return fig


def plot_centroid_distance(
    t: ArrayLike,
    d: ArrayLike,
    *,
    time_shift: float = 0.0,
    label: str | None = None,
    linestyle: str = "-",
    ax: Axes | None = None,
) -> Figure:
    """Euclidean centroid distance d(t) [plotted in cm] (paper Fig. 11).

    ``time_shift`` [s] is added to t (the paper shifts the clockwise curve by T / 2); call again
    with ``ax=`` to overlay the other rotation sense.
    """
    t, d = _pair(t, d, "t", "d")
    shift = v.real_scalar("time_shift", time_shift)
    fig, ax = _axes(ax)
    ax.plot(t + shift, d * 100.0, linestyle, lw=0.9, label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("centroid distance [cm]")
    ax.set_ylim(bottom=0.0)
    if label is not None:
        ax.legend(frameon=False)
    return fig


def plot_angle_of_repose(
    r0: ArrayLike,
    angle_deg: ArrayLike,
    *,
    label: str | None = None,
    marker: str = "s",
    ax: Axes | None = None,
) -> Figure:
    """Angle of repose [deg] against the rolling-resistance length r0 [m, plotted in mm]
    (paper Fig. 13). Call once per (bead radius, mu) series with ``ax=`` to overlay."""
    r0, ang = _pair(r0, angle_deg, "r0", "angle_deg")
    if np.any(r0 < 0):
        raise ValueError("r0 must be >= 0 [m]")
    fig, ax = _axes(ax)
    order = np.argsort(r0)
    ax.plot(r0[order] * 1000.0, ang[order], marker=marker, lw=0.8, label=label)
    ax.set_xlabel(r"$r_0$ [mm]")
    ax.set_ylabel(r"angle of repose $\Theta$ [deg]")
    if label is not None:
        ax.legend(frameon=False)
    return fig


def plot_fields(
    dataset: xr.Dataset,
    *,
    ax: Axes | None = None,
    field: str = "solid_fraction",
    arrows: bool = True,
    surface: FreeSurface | bool | None = None,
) -> Figure:
    """A coarse-grained field on the cross-section (heat map, with a colour bar), the velocity
    as arrows, the free surface and the drum wall; lengths drawn in mm.

    ``dataset``: a :func:`~tumbler.analysis.coarse_graining.coarse_grain` result whose
    ``field`` has dims (y, x) (select a time, a slab or a species first: ``ds.isel(time=0)``,
    ``ds.sel(species=0)``). NaN nodes (no material, outside the drum) are left blank.
    ``arrows``: a quiver of (velocity_x, velocity_y) [m/s] on every k-th node, k chosen so that
    about 20 arrows span the diameter, where the velocity is defined. ``surface``: a
    :class:`FreeSurface` (e.g. from :func:`~tumbler.analysis.free_surface.free_surface`) drawn
    as its chord; None (default): the line fitted to the fields' phi = half-bulk contour
    (:func:`~tumbler.analysis.coarse_graining.solid_fraction_surface`); False: no surface.
    """
    import xarray as xr

    if not isinstance(dataset, xr.Dataset):
        raise TypeError(f"dataset must be an xarray.Dataset, got {type(dataset).__name__}")
    if not isinstance(field, str) or field not in dataset.data_vars:
        raise ValueError(
            f"field must be one of {sorted(map(str, dataset.data_vars))}, got {field!r}"
        )
    values = dataset[field]
    if values.dims != ("y", "x"):
        raise ValueError(
            f"field {field!r} has dims {values.dims}, need ('y', 'x'): select one time, slab or "
            "species first (e.g. dataset.isel(time=0))"
        )
    if not isinstance(arrows, (bool, np.bool_)):
        raise TypeError(f"arrows must be True or False, got {arrows!r}")
    radius = v.positive_scalar("drum_radius", dataset.attrs.get("drum_radius"), "m")
    if surface is None:
        surf: FreeSurface | None = solid_fraction_surface(dataset)
    elif surface is False:
        surf = None
    elif isinstance(surface, FreeSurface):
        surf = surface
    else:
        raise TypeError(f"surface must be a FreeSurface, None or False, got {surface!r}")
    fig, ax = _axes(ax, figsize=(5.0, 4.2))
    x_mm = np.asarray(dataset["x"].values) * 1000.0
    y_mm = np.asarray(dataset["y"].values) * 1000.0
    data = np.ma.masked_invalid(np.asarray(values.values, dtype=np.float64))
    mesh = ax.pcolormesh(x_mm, y_mm, data, shading="nearest", cmap="viridis")
    unit = values.attrs.get("units", "")
    name = values.attrs.get("long_name", field)
    fig.colorbar(mesh, ax=ax, label=f"{name} [{unit}]" if unit else name)
    if arrows:
        vx = np.asarray(dataset["velocity_x"].values, dtype=np.float64)
        vy = np.asarray(dataset["velocity_y"].values, dtype=np.float64)
        step = max(1, int(round(x_mm.size / 20)))
        xx, yy = np.meshgrid(x_mm[::step], y_mm[::step])
        u, w = vx[::step, ::step], vy[::step, ::step]
        ok = np.isfinite(u) & np.isfinite(w)
        if ok.any():
            ax.quiver(
                xx[ok],
                yy[ok],
                u[ok],
                w[ok],
                angles="xy",
                pivot="middle",
                color="w",
                edgecolor="k",
                linewidth=0.3,
                label="velocity",
            )
    ax.add_patch(Circle((0.0, 0.0), radius * 1000.0, fill=False, lw=1.2, color="k"))
    if surf is not None:
        half = 0.5 * surf.chord_length
        c = surf.distance * surf.normal
        ends = np.array([c - half * surf.tangent, c + half * surf.tangent]) * 1000.0
        ax.plot(ends[:, 0], ends[:, 1], "r-", lw=1.0, label="free surface")
    lim = radius * 1000.0 * 1.03
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    return fig
