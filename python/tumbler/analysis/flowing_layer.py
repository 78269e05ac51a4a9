"""The flowing (fluidised) layer: depth, mean velocity <v>, length l; recirculation period and
Froude numbers (paper sections 4 and 4.1).

The depth is read, as in the paper, from the velocity profile along the line through the drum
centre perpendicular to the free surface: particles within ``strip_width`` of that line are binned
by their depth below the surface and the mean surface-parallel velocity of each bin is taken.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tumbler.analysis import _validation as v
from tumbler.analysis.free_surface import FreeSurface, free_surface

__all__ = [
    "G",
    "FlowingLayer",
    "flowing_layer",
    "froude_number",
    "recirculation_period",
    "rotational_froude_number",
]

#: Standard gravity [m/s^2].
G = 9.81


def recirculation_period(omega: float, alpha: float, length: float, mean_velocity: float) -> float:
    """Particle recirculation period T = alpha / |Omega| + l / <v> [s].

    (The paper prints Omega / alpha: a typo.) Half full: alpha = pi, l = D.

    Args:
        omega: drum angular velocity [rad/s] (sign ignored).
        alpha: arc spent in the solid block [rad], in (0, 2 pi].
        length: length l of the flowing layer [m].
        mean_velocity: mean velocity <v> in the flowing layer [m/s], > 0.
    """
    w = abs(v.nonzero_scalar("omega", omega, "rad/s"))
    a = v.positive_scalar("alpha", alpha, "rad")
    if a > 2 * math.pi * (1 + 1e-12):
        raise ValueError(f"alpha must be <= 2 pi [rad], got {a!r}")
    return a / w + v.positive_scalar("length", length, "m") / v.positive_scalar(
        "mean_velocity", mean_velocity, "m/s"
    )


def froude_number(mean_velocity: float, length: float, g: float = G) -> float:
    """Fr = <v>^2 / (l g) (paper: 2.3e-2 .. 9.1e-2). ``mean_velocity`` [m/s], ``length`` [m]."""
    u = v.real_scalar("mean_velocity", mean_velocity)
    return u * u / (v.positive_scalar("length", length, "m") * v.positive_scalar("g", g, "m/s^2"))


def rotational_froude_number(omega: float, drum_radius: float, g: float = G) -> float:
    """Omega^2 R / g, the drum's rotational Froude number. ``omega`` [rad/s], R [m]."""
    w = v.real_scalar("omega", omega)
    return (
        w
        * w
        * v.positive_scalar("drum_radius", drum_radius, "m")
        / v.positive_scalar("g", g, "m/s^2")
    )


@dataclass(frozen=True, eq=False)
class FlowingLayer:
    """Result of :func:`flowing_layer`.

    Attributes:
        depth: flowing-layer depth below the free surface [m].
        mean_velocity: <v>, mean downhill surface-parallel velocity of the particles shallower
            than ``depth`` anywhere along the surface [m/s].
        length: l, length of the free surface inside the drum (its chord) [m].
        alpha: arc of the drum wall under the bed, 2 acos(-h / R) [rad] (pi half full).
        omega: drum angular velocity [rad/s].
        drum_radius: R [m].
        profile_depth: bin centres of the velocity profile, shape (B,) [m].
        profile_velocity: mean downhill velocity in each bin, shape (B,) [m/s] (NaN: empty bin).
        profile_rigid: the downhill velocity of rigid rotation at each bin, shape (B,) [m/s].
        method: "zero" or "rigid", the criterion that gave ``depth``.
        surface: the free surface used.
    """

    depth: float
    mean_velocity: float
    length: float
    alpha: float
    omega: float
    drum_radius: float
    profile_depth: NDArray[np.float64]
    profile_velocity: NDArray[np.float64]
    profile_rigid: NDArray[np.float64]
    method: str
    surface: FreeSurface

    @property
    def recirculation_period(self) -> float:
        """T = alpha / |Omega| + l / <v> [s]."""
        return recirculation_period(self.omega, self.alpha, self.length, self.mean_velocity)

    @property
    def froude(self) -> float:
        """Fr = <v>^2 / (l g)."""
        return froude_number(self.mean_velocity, self.length)

    @property
    def rotational_froude(self) -> float:
        """Omega^2 R / g."""
        return rotational_froude_number(self.omega, self.drum_radius)


#: "auto" uses the paper's "zero" criterion up to a free surface this many drum radii above the
#: axis: the bias of that criterion is at most this height, below one bead diameter.
AUTO_ZERO_MAX_HEIGHT = 0.1


def _crossing(depths: NDArray, values: NDArray, level: float) -> float:
    """First depth (from the top) where ``values`` falls to ``level``, linearly interpolated."""
    good = np.isfinite(values)
    d, y = depths[good], values[good]
    started = np.nonzero(y > level)[0]
    if started.size == 0:
        return 0.0
    for k in range(started[0], y.size - 1):
        if y[k] > level >= y[k + 1]:
            return float(d[k] + (y[k] - level) * (d[k + 1] - d[k]) / (y[k] - y[k + 1]))
    return float(d[-1])


def flowing_layer(
    positions: ArrayLike,
    velocities: ArrayLike,
    radii: ArrayLike,
    drum_radius: float,
    omega: float,
    *,
    surface: FreeSurface | None = None,
    strip_width: float | None = None,
    bin_width: float | None = None,
    method: str = "auto",
    threshold: float = 0.1,
) -> FlowingLayer:
    """Depth, mean velocity and length of the flowing layer in one frame (or stacked frames).

    Depth criteria (``method``):

    - ``"zero"`` (the paper's): the depth where the downhill surface-parallel velocity first
      falls to zero. Well defined when the drum is at most half full: the solid block under the
      centre line then moves uphill.
    - ``"rigid"``: the depth where the downhill velocity relative to rigid rotation first falls
      below ``threshold`` times its value in the top bin. Needed above half filling, where rigid
      rotation itself moves the block between the surface and the axis downhill, so that its
      zero is at the axis, not under the layer.
    - ``"auto"`` (default): "zero" if the surface lies at most ``AUTO_ZERO_MAX_HEIGHT`` R
      (a tenth of the drum radius) above the axis (filling up to about 56 %), else "rigid".

    Args:
        positions: centres, shape (N, 3) [m].
        velocities: velocities, shape (N, 3) [m/s].
        radii: radii, shape (N,) [m].
        drum_radius: R [m].
        omega: drum angular velocity [rad/s], > 0 counter-clockwise seen from +z.
        surface: free surface to use; default: fitted to this frame.
        strip_width: width of the strip around the centre line used for the profile [m];
            default: four largest diameters.
        bin_width: depth bin width [m]; default: half the mean diameter.
        method: "auto", "zero" or "rigid" (see above).
        threshold: fraction for the "rigid" criterion, in (0, 1).

    Returns:
        A :class:`FlowingLayer`.
    """
    pos = v.positions_array("positions", positions)
    vel = v.positions_array("velocities", velocities)
    v.same_length(positions=pos, velocities=vel)
    rad = v.vector_array("radii", radii, pos.shape[0], positive=True)
    radius = v.positive_scalar("drum_radius", drum_radius, "m")
    w = v.nonzero_scalar("omega", omega, "rad/s")
    if method not in ("auto", "zero", "rigid"):
        raise ValueError(f"method must be 'auto', 'zero' or 'rigid', got {method!r}")
    thr = v.open_fraction("threshold", threshold)
    d_max, d_mean = 2.0 * float(rad.max()), 2.0 * float(rad.mean())
    strip = 4.0 * d_max if strip_width is None else v.positive_scalar("strip_width", strip_width)
    width = 0.5 * d_mean if bin_width is None else v.positive_scalar("bin_width", bin_width)
    if surface is None:
        surf = free_surface(pos, rad, radius)
    elif isinstance(surface, FreeSurface):
        surf = surface
    else:
        raise TypeError(f"surface must be a FreeSurface or None, got {type(surface).__name__}")

    tangent = surf.tangent
    downhill = -math.copysign(1.0, w) * tangent  # the solid block carries beads up the slope
    xy = pos[:, :2]
    u_down = vel[:, :2] @ downhill
    depth = surf.depth(xy)
    h = surf.distance
    along = xy @ tangent
    in_strip = np.abs(along) <= 0.5 * strip
    max_depth = h + radius
    n_bins = max(int(math.ceil(max_depth / width)), 1)
    edges = np.arange(n_bins + 1) * width
    centres = 0.5 * (edges[1:] + edges[:-1])
    idx = np.floor(depth[in_strip] / width).astype(np.intp)
    ok = (idx >= 0) & (idx < n_bins)
    counts = np.bincount(idx[ok], minlength=n_bins)
    sums = np.bincount(idx[ok], weights=u_down[in_strip][ok], minlength=n_bins)
    profile = np.full(n_bins, np.nan)
    np.divide(sums, counts, out=profile, where=counts > 0)
    # downhill velocity of rigid rotation on the centre line, at distance h - d from the axis
    profile_rigid = abs(w) * (h - centres)

    # "zero" up to a surface a tenth of R above the axis (f ~ 0.56): a bed that settles a little
    # denser than its target sits just above half full, where rigid rotation moves only the top
    # h downhill, while the "rigid" criterion would read a slow creep of the block as flow.
    auto = "zero" if h <= AUTO_ZERO_MAX_HEIGHT * radius else "rigid"
    chosen = auto if method == "auto" else method
    if chosen == "zero":
        layer = _crossing(centres, profile, 0.0)
    else:
        rel = profile - profile_rigid
        top = rel[np.isfinite(rel)]
        if top.size == 0 or top[0] <= 0:
            layer = 0.0
        else:
            layer = _crossing(centres, rel, thr * float(top[0]))
    in_layer = (depth >= -d_max) & (depth <= layer)
    mean_v = float(u_down[in_layer].mean()) if layer > 0 and in_layer.any() else 0.0
    return FlowingLayer(
        depth=layer,
        mean_velocity=mean_v,
        length=surf.chord_length,
        alpha=surf.wall_arc,
        omega=w,
        drum_radius=radius,
        profile_depth=centres,
        profile_velocity=profile,
        profile_rigid=profile_rigid,
        method=chosen,
        surface=surf,
    )
