"""The flowing (fluidised) layer: depth, speeds, length l; recirculation period and Froude
numbers (paper sections 4 and 4.1).

The depth is read, as in the paper, from the velocity profile along the line through the drum
centre perpendicular to the free surface: particles within ``strip_width`` of that line are binned
by their depth below the surface and the mean surface-parallel velocity of each bin is taken.

Four speeds and times of the layer, each a different quantity (docs/analysis.md):

- :func:`paper_mean_velocity`: the paper's <v>, derived from a recirculation period T by
  T = alpha / Omega + l / <v> (the paper's 12.5 cm/s is this, from T = 2.56 s; it is not a
  measured bead speed).
- :func:`layer_pass_times`: the time each bead spends in the layer per pass, from the frames
  (the l / <v> of that relation, measured directly).
- :func:`surface_speed_mid_chord`: the downhill speed of the top beads at the middle of the
  chord, the fastest part of the layer.
- :func:`wall_layer_speed_ratio`: how fast the beads touching the wall turn, against the
  wall (1: the bed does not slip on it).
- :attr:`FlowingLayer.mean_velocity`: the chord average, over every bead shallower than the
  layer depth along the whole chord; lower than the other speeds, since most of those beads are
  near the layer's ends and bottom, where the flow is slow.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tumbler.analysis import _validation as v
from tumbler.analysis.free_surface import FreeSurface, free_surface

__all__ = [
    "G",
    "FlowingLayer",
    "LayerPasses",
    "LayerProfile",
    "flowing_layer",
    "froude_number",
    "layer_pass_times",
    "layer_profile",
    "paper_mean_velocity",
    "recirculation_period",
    "rotational_froude_number",
    "surface_speed_mid_chord",
    "wall_layer_speed_ratio",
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


def paper_mean_velocity(
    period: float, omega: float, chord_length: float, arc: float = math.pi
) -> float:
    """The paper's <v> = l / (T - alpha / |Omega|) [m/s]: the period relation solved for <v>.

    This is how the paper obtains its <v> = 12.5 cm/s (from T = 2.56 s, alpha = pi, l = 2 R =
    7 cm at 15 rpm): it is derived from the recirculation period, not measured on the beads.

    Args:
        period: recirculation period T [s] (e.g. the main period of the residual of q(t)).
        omega: drum angular velocity [rad/s] (sign ignored).
        chord_length: length l of the flowing layer, the chord of the free surface [m].
        arc: arc alpha spent in the solid block [rad], in (0, 2 pi]; pi half full.

    Raises:
        ValueError: if T <= alpha / |Omega|: the beads would have to cross the layer in no time
            or less, so no finite positive <v> fits (rather than a negative or infinite one).
    """
    t = v.positive_scalar("period", period, "s")
    w = abs(v.nonzero_scalar("omega", omega, "rad/s"))
    length = v.positive_scalar("chord_length", chord_length, "m")
    a = v.positive_scalar("arc", arc, "rad")
    if a > 2 * math.pi * (1 + 1e-12):
        raise ValueError(f"arc must be <= 2 pi [rad], got {a!r}")
    in_block = a / w
    if t <= in_block:
        raise ValueError(
            f"period T = {t!r} s is not longer than the time in the solid block alpha / |Omega| = "
            f"{in_block!r} s: no finite <v> satisfies T = alpha / Omega + l / <v>"
        )
    return length / (t - in_block)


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
        mean_velocity: the chord average of the layer: mean downhill surface-parallel velocity
            of the particles shallower than ``depth`` anywhere along the surface [m/s]. Not
            the paper's <v> (:func:`paper_mean_velocity`), which is derived from the period.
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
        """T = alpha / |Omega| + l / ``mean_velocity`` [s]: the period relation with the chord
        average in place of <v>."""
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


def _check_method(method: object) -> None:
    if method not in ("auto", "zero", "rigid"):
        raise ValueError(f"method must be 'auto', 'zero' or 'rigid', got {method!r}")


def _criterion(method: str, surf: FreeSurface, drum_radius: float) -> str:
    """The depth criterion ``method`` stands for on this surface ("zero" or "rigid")."""
    if method != "auto":
        return method
    # "zero" up to a surface a tenth of R above the axis (f ~ 0.56): a bed that settles a little
    # denser than its target sits just above half full, where rigid rotation moves only the top
    # h downhill, while the "rigid" criterion would read a slow creep of the block as flow.
    return "zero" if surf.distance <= AUTO_ZERO_MAX_HEIGHT * drum_radius else "rigid"


def _surface_of(
    pos: NDArray[np.float64], rad: NDArray[np.float64], radius: float, surface: object
) -> FreeSurface:
    """``surface`` if one is given, else the surface fitted to this frame."""
    if surface is None:
        return free_surface(pos, rad, radius)
    if isinstance(surface, FreeSurface):
        return surface
    raise TypeError(f"surface must be a FreeSurface or None, got {type(surface).__name__}")


@dataclass(frozen=True)
class _SurfaceFrame:
    """One frame in the surface's coordinates: each bead's downhill surface-parallel velocity
    ``u_down`` [m/s], its depth below the surface [m] (along the normal) and its abscissa
    ``along`` the surface measured from the chord's midpoint (the foot of the perpendicular
    from the axis) [m]."""

    surface: FreeSurface
    u_down: NDArray[np.float64]
    depth: NDArray[np.float64]
    along: NDArray[np.float64]

    @classmethod
    def of(
        cls, pos: NDArray[np.float64], vel: NDArray[np.float64], surf: FreeSurface, omega: float
    ) -> _SurfaceFrame:
        tangent = surf.tangent
        downhill = -math.copysign(1.0, omega) * tangent  # the block carries beads up the slope
        xy = pos[:, :2]
        return cls(surf, vel[:, :2] @ downhill, surf.depth(xy), xy @ tangent)

    def rigid_down(self, omega: float) -> NDArray[np.float64]:
        """Downhill surface-parallel velocity of rigid rotation at each bead, |Omega| (h - d)
        [m/s]: it depends on the depth d only (the component of Omega x r along the surface)."""
        return abs(omega) * (self.surface.distance - self.depth)

    def mid_chord_top(self, top_depth: float, lift: float, chord_fraction: float) -> NDArray:
        """Mask of the beads no deeper than ``top_depth`` (nor higher than ``lift`` above the
        surface: flying beads) within ``chord_fraction`` of the half chord of its midpoint."""
        half = 0.5 * self.surface.chord_length
        return (
            (self.depth >= -lift)
            & (self.depth <= top_depth)
            & (np.abs(self.along) <= chord_fraction * half)
        )


def _frames_of(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """Frames as an (F, N, 3) array; a single (N, 3) frame becomes F = 1."""
    arr = v.positions_array(name, value, frames=True)
    return arr[None] if arr.ndim == 2 else arr


def _moving_frames(
    positions: ArrayLike, velocities: ArrayLike, radii: ArrayLike, drum_radius: float, omega: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float, float]:
    """The checked inputs of a function of moving beads: positions and velocities as (F, N, 3)
    frames of one shape, radii (N,) > 0, R > 0 [m] and Omega != 0 [rad/s]."""
    pos = _frames_of("positions", positions)
    vel = _frames_of("velocities", velocities)
    if vel.shape != pos.shape:
        raise ValueError(f"velocities has shape {vel.shape}, positions {pos.shape}")
    rad = v.vector_array("radii", radii, pos.shape[1], positive=True)
    radius = v.positive_scalar("drum_radius", drum_radius, "m")
    w = v.nonzero_scalar("omega", omega, "rad/s")
    return pos, vel, rad, radius, w


def _surfaces_of(
    surfaces: object, frames: NDArray[np.float64], rad: NDArray[np.float64], radius: float
) -> list[FreeSurface]:
    """One surface per frame: fitted (None), the same one for all, or one given per frame."""
    n = frames.shape[0]
    if surfaces is None or isinstance(surfaces, FreeSurface):
        return [_surface_of(frames[k], rad, radius, surfaces) for k in range(n)]
    try:
        out = list(surfaces)  # type: ignore[call-overload]
    except TypeError:
        raise TypeError(
            "surfaces must be None, a FreeSurface or one FreeSurface per frame, got "
            f"{type(surfaces).__name__}"
        ) from None
    if len(out) != n:
        raise ValueError(f"surfaces has {len(out)} entries, expected {n} (one per frame)")
    return [_surface_of(frames[k], rad, radius, s) for k, s in enumerate(out)]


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
    _check_method(method)
    thr = v.open_fraction("threshold", threshold)
    d_max, d_mean = 2.0 * float(rad.max()), 2.0 * float(rad.mean())
    strip = 4.0 * d_max if strip_width is None else v.positive_scalar("strip_width", strip_width)
    width = 0.5 * d_mean if bin_width is None else v.positive_scalar("bin_width", bin_width)
    surf = _surface_of(pos, rad, radius, surface)

    frame = _SurfaceFrame.of(pos, vel, surf, w)
    u_down, depth, along = frame.u_down, frame.depth, frame.along
    h = surf.distance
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

    chosen = _criterion(method, surf, radius)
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


#: Default half width of the mid-chord window, as a fraction of the half chord (0.2: the middle
#: fifth of the surface, +-7 mm in the paper's half-filled 7 cm drum).
MID_CHORD_FRACTION = 0.2


def surface_speed_mid_chord(
    positions: ArrayLike,
    velocities: ArrayLike,
    radii: ArrayLike,
    drum_radius: float,
    omega: float,
    *,
    surfaces: FreeSurface | Sequence[FreeSurface] | None = None,
    top_depth: float | None = None,
    chord_fraction: float = MID_CHORD_FRACTION,
) -> float:
    """Downhill speed of the top beads at the middle of the chord [m/s].

    Definition: in each frame, the beads whose centres lie at most ``top_depth`` below the free
    surface (and at most one largest diameter above it, to keep flying beads that are still in
    the flow) and whose abscissa along the surface is within ``chord_fraction`` times the half
    chord of the chord's midpoint (the foot of the perpendicular from the axis); their velocity
    component along the surface, positive downhill (downhill = -sign(Omega) x tangent, as in
    :func:`flowing_layer`), is averaged over all those beads of all frames (each bead-frame
    counts once). This is the fastest part of the layer: it is what one sees at the surface.

    Args:
        positions: centres, shape (N, 3) or (F, N, 3) for F frames [m].
        velocities: velocities, the same shape [m/s].
        radii: radii, shape (N,) [m].
        drum_radius: R [m].
        omega: drum angular velocity [rad/s], > 0 counter-clockwise seen from +z.
        surfaces: the free surface of every frame (one for all, or one per frame); default:
            fitted to each frame.
        top_depth: how deep below the surface a centre may lie [m]; default: the largest bead
            diameter (the top layer of beads: the surface is fitted to their tops).
        chord_fraction: half width of the window around the midpoint, as a fraction of the half
            chord, in (0, 1].

    Returns:
        The mean downhill surface-parallel speed [m/s].

    Raises:
        ValueError: if no bead of any frame lies in the window.
    """
    pos, vel, rad, radius, w = _moving_frames(positions, velocities, radii, drum_radius, omega)
    d_max = 2.0 * float(rad.max())
    top = d_max if top_depth is None else v.positive_scalar("top_depth", top_depth, "m")
    fraction = _chord_fraction(chord_fraction)
    total, count = 0.0, 0
    for k, surf in enumerate(_surfaces_of(surfaces, pos, rad, radius)):
        frame = _SurfaceFrame.of(pos[k], vel[k], surf, w)
        picked = frame.mid_chord_top(top, d_max, fraction)
        total += float(frame.u_down[picked].sum())
        count += int(np.count_nonzero(picked))
    if count == 0:
        raise ValueError(
            f"no bead lies within {top!r} m of the surface and {fraction!r} of the half chord "
            "of its midpoint in any frame"
        )
    return total / count


def wall_layer_speed_ratio(
    positions: ArrayLike,
    velocities: ArrayLike,
    radii: ArrayLike,
    drum_radius: float,
    omega: float,
    *,
    reach: float = 1.3,
) -> float:
    """How fast the beads touching the drum's wall turn, as a fraction of the wall: 1 when the
    bed does not slip on the wall, less when it does (and 0 for a bed at rest in a turning
    drum).

    Definition: the beads whose centres lie within ``reach`` times their own radius of the
    cylinder (rho > R - reach r) in each frame; the sum over all those bead-frames of their
    azimuthal velocity v_theta = (x v_y - y v_x) / rho, divided by the sum of Omega rho, the
    speed a bead at that radius has when it turns with the drum. Beads that roll on the wall
    or slide along it lower it; a bed turning rigidly with the drum gives exactly 1.

    Args:
        positions: centres, shape (N, 3) or (F, N, 3) for F frames [m].
        velocities: velocities, the same shape [m/s].
        radii: radii, shape (N,) [m].
        drum_radius: R [m].
        omega: drum angular velocity [rad/s], > 0 counter-clockwise seen from +z.
        reach: how near the wall a centre must be, in its own radii (> 1; 1.3 takes the first
            layer of a packed bed and none of the second).

    Returns:
        The ratio (dimensionless).

    Raises:
        ValueError: if no bead of any frame lies within reach of the wall.
    """
    pos, vel, rad, radius, w = _moving_frames(positions, velocities, radii, drum_radius, omega)
    reach = v.positive_scalar("reach", reach, "bead radii")
    if reach <= 1.0:
        raise ValueError(f"reach must be > 1 (bead radii from the wall), got {reach!r}")
    rho = np.hypot(pos[..., 0], pos[..., 1])
    near = rho > radius - reach * rad
    if not near.any():
        raise ValueError(f"no bead lies within {reach!r} radii of the wall in any frame")
    v_theta = (pos[..., 0] * vel[..., 1] - pos[..., 1] * vel[..., 0])[near] / rho[near]
    return float(v_theta.sum() / (w * rho[near]).sum())


def _chord_fraction(value: object) -> float:
    fraction = v.positive_scalar("chord_fraction", value)
    if fraction > 1.0:
        raise ValueError(f"chord_fraction must lie in (0, 1], got {fraction!r}")
    return fraction


@dataclass(frozen=True, eq=False)
class LayerPasses:
    """Result of :func:`layer_pass_times`: the complete passes of beads through the layer.

    Attributes:
        durations: duration of each pass [s], shape (P,).
        beads: index of the bead of each pass, shape (P,).
        first_frames: index of the first frame of each pass in the layer, shape (P,).
        in_layer: whether each bead was in the layer in each frame, shape (F, N).
        sample_interval: time between frames [s] (the resolution of the durations).
    """

    durations: NDArray[np.float64]
    beads: NDArray[np.intp]
    first_frames: NDArray[np.intp]
    in_layer: NDArray[np.bool_]
    sample_interval: float

    @property
    def count(self) -> int:
        """Number of complete passes P."""
        return int(self.durations.size)

    @property
    def mean(self) -> float:
        """Mean duration of a pass [s]; NaN when no pass was complete (see ``count``)."""
        return float(self.durations.mean()) if self.durations.size else math.nan


def layer_pass_times(
    positions: ArrayLike,
    velocities: ArrayLike,
    radii: ArrayLike,
    drum_radius: float,
    omega: float,
    sample_interval: float,
    *,
    surfaces: FreeSurface | Sequence[FreeSurface] | None = None,
    method: str = "auto",
    threshold: float = 0.1,
    top_depth: float | None = None,
    chord_fraction: float = MID_CHORD_FRACTION,
) -> LayerPasses:
    """How long each bead stays in the flowing layer per pass, from consecutive frames [s].

    In the layer: the criterion of :func:`flowing_layer`'s depth, applied to each bead's own
    velocity instead of the binned profile. With the paper's "zero" criterion a bead is in the
    layer in a frame when its surface-parallel velocity points downhill (u > 0; the solid block
    of a drum at most half full moves uphill, so the layer's lower boundary is where u falls to
    zero). With "rigid" (needed above half filling, where rigid rotation itself carries the
    block above the axis downhill) it is in the layer when its downhill velocity relative to
    rigid rotation, u - |Omega| (h - d) at depth d, exceeds ``threshold`` times the mean of
    that relative velocity over the top beads at mid-chord (those :func:`surface_speed_mid_chord`
    takes: ``top_depth``, ``chord_fraction``); a frame whose top does not move downhill has no
    bead in the layer. ``"auto"`` picks the criterion per frame as :func:`flowing_layer` does.
    A velocity criterion rather than "shallower than the layer depth": the layer thins to
    nothing at the ends of the chord, where a bead at the mid-chord depth is in the solid block
    (and at half filling every bead within that depth of the axis always would be).

    A pass: a bead in the layer in m consecutive frames and out of it in the frames before and
    after lasts m x ``sample_interval`` (its entry and exit fall somewhere in the intervals
    either side, so this is right on average, to within one interval for one pass). Passes
    that include the first or the last frame are cut by the record and not counted.

    Args:
        positions: centres of F >= 3 consecutive frames, shape (F, N, 3) [m].
        velocities: velocities, the same shape [m/s].
        radii: radii, shape (N,) [m].
        drum_radius: R [m].
        omega: drum angular velocity [rad/s], > 0 counter-clockwise seen from +z.
        sample_interval: time between consecutive frames [s]; the frames must be evenly spaced.
        surfaces: the free surface of every frame (one for all, or one per frame); default:
            fitted to each frame.
        method: "auto", "zero" or "rigid" (see above and :func:`flowing_layer`).
        threshold: for "rigid", the fraction of the top's relative speed a bead must exceed,
            in (0, 1) (as in :func:`flowing_layer`).
        top_depth, chord_fraction: the top beads of the "rigid" criterion, as in
            :func:`surface_speed_mid_chord`.

    Returns:
        A :class:`LayerPasses` (``.durations`` [s], ``.mean`` [s], ``.count``, ...).
    """
    pos = v.positions_array("positions", positions, frames=True)
    if pos.ndim != 3:
        raise ValueError(f"positions must have shape (F, N, 3) (F frames), got {pos.shape}")
    vel = v.positions_array("velocities", velocities, frames=True)
    if vel.shape != pos.shape:
        raise ValueError(f"velocities has shape {vel.shape}, positions {pos.shape}")
    n_frames = pos.shape[0]
    if n_frames < 3:
        raise ValueError(f"need at least 3 frames to see a complete pass, got {n_frames}")
    rad = v.vector_array("radii", radii, pos.shape[1], positive=True)
    radius = v.positive_scalar("drum_radius", drum_radius, "m")
    w = v.nonzero_scalar("omega", omega, "rad/s")
    dt = v.positive_scalar("sample_interval", sample_interval, "s")
    _check_method(method)
    thr = v.open_fraction("threshold", threshold)
    d_max = 2.0 * float(rad.max())
    top = d_max if top_depth is None else v.positive_scalar("top_depth", top_depth, "m")
    fraction = _chord_fraction(chord_fraction)

    in_layer = np.zeros(pos.shape[:2], dtype=bool)
    for k, surf in enumerate(_surfaces_of(surfaces, pos, rad, radius)):
        frame = _SurfaceFrame.of(pos[k], vel[k], surf, w)
        if _criterion(method, surf, radius) == "zero":
            in_layer[k] = frame.u_down > 0.0
            continue
        u = frame.u_down - frame.rigid_down(w)
        picked = frame.mid_chord_top(top, d_max, fraction)
        u_top = float(u[picked].mean()) if picked.any() else 0.0
        if u_top > 0:
            in_layer[k] = u > thr * u_top

    # Runs of True along the frames, for all beads at once: +1 where a run starts (frame index
    # of its first frame), -1 one past its end; padding with False closes the runs at the edges.
    padded = np.zeros((n_frames + 2, pos.shape[1]), dtype=np.int8)
    padded[1:-1] = in_layer
    step = np.diff(padded, axis=0).T  # (N, F + 1), bead-major so that nonzero pairs them up
    beads, starts = np.nonzero(step == 1)
    _, ends = np.nonzero(step == -1)  # same beads in the same order: runs alternate
    complete = (starts > 0) & (ends < n_frames)
    beads, starts, ends = beads[complete], starts[complete], ends[complete]
    return LayerPasses(
        durations=(ends - starts) * dt,
        beads=beads.astype(np.intp),
        first_frames=starts.astype(np.intp),
        in_layer=in_layer,
        sample_interval=dt,
    )


@dataclass(frozen=True, eq=False)
class LayerProfile:
    """Result of :func:`layer_profile`: the surface-parallel velocity along the line through
    the drum centre perpendicular to the free surface, binned by depth below the surface.

    Attributes:
        depth: bin centres, depth below the surface along its normal, shape (B,) [m].
        edges: bin edges, shape (B + 1,) [m], from 0 (the surface).
        velocity: mean downhill surface-parallel velocity of the beads in each bin, shape (B,)
            [m/s]; NaN marks an empty bin (``count`` 0).
        rigid_velocity: mean downhill velocity rigid rotation would give the same beads,
            |Omega| (h - d), shape (B,) [m/s] (NaN: empty bin).
        count: number of bead-frames in each bin, shape (B,).
        zero_depth: depth where ``velocity`` first falls to zero going down, linearly
            interpolated between bin centres [m] (0 if no bin moves downhill; the deepest
            non-empty bin's centre if the profile never reaches zero).
        half_width: half-width of the band around the centre line [m].
        bin_width: bin width [m].
        n_frames: number of frames pooled.
    """

    depth: NDArray[np.float64]
    edges: NDArray[np.float64]
    velocity: NDArray[np.float64]
    rigid_velocity: NDArray[np.float64]
    count: NDArray[np.intp]
    zero_depth: float
    half_width: float
    bin_width: float
    n_frames: int


def layer_profile(
    positions: ArrayLike,
    velocities: ArrayLike,
    radii: ArrayLike,
    drum_radius: float,
    omega: float,
    *,
    surfaces: FreeSurface | Sequence[FreeSurface] | None = None,
    bin_width: float | None = None,
    half_width: float | None = None,
) -> LayerProfile:
    """The flowing layer's velocity profile on the line through the drum centre perpendicular
    to the free surface, and the depth where it crosses zero (paper, section 4: "the distance
    from the surface to the zero of the surface-parallel velocity" along that line; Dury and
    Ristow 1998).

    In each frame the beads whose centres lie within ``half_width`` of the line (|p . t| <=
    half_width, t the surface tangent; the line passes through the axis and the chord's
    midpoint) are binned by their depth d = h - p . n below the surface (bins of ``bin_width``
    from d = 0 to h + R, the bottom of the drum on that line); in each bin
    u(d) = sum u_down / count over the beads of all frames, u_down = v . (-sign(Omega) t) the
    surface-parallel velocity, positive downhill, as in :func:`flowing_layer`. ``zero_depth``
    is the first zero of u(d) from the top, linearly interpolated between bin centres: the
    paper's layer depth, which :func:`flowing_layer` with ``method="zero"`` reads from its own
    (wider, four-diameter) strip. Above half filling rigid rotation carries the block between
    the surface and the axis downhill (``rigid_velocity``), so there the zero lies at the axis,
    not under the layer (see :func:`flowing_layer`'s "rigid" criterion).

    Args:
        positions: centres, shape (N, 3) or (F, N, 3) for F frames [m].
        velocities: velocities, the same shape [m/s].
        radii: radii, shape (N,) [m].
        drum_radius: R [m].
        omega: drum angular velocity [rad/s], > 0 counter-clockwise seen from +z.
        surfaces: the free surface of every frame (one for all, or one per frame); default:
            fitted to each frame.
        bin_width: depth bin width [m]; default: half the mean diameter (as flowing_layer).
        half_width: half-width of the band around the centre line [m]; default: the largest
            bead diameter.

    Returns:
        A :class:`LayerProfile`.

    Raises:
        ValueError: if no bead of any frame lies in the band below the surface.
    """
    pos, vel, rad, radius, w = _moving_frames(positions, velocities, radii, drum_radius, omega)
    d_max, d_mean = 2.0 * float(rad.max()), 2.0 * float(rad.mean())
    width = 0.5 * d_mean if bin_width is None else v.positive_scalar("bin_width", bin_width, "m")
    band = d_max if half_width is None else v.positive_scalar("half_width", half_width, "m")
    frames = [
        _SurfaceFrame.of(pos[k], vel[k], surf, w)
        for k, surf in enumerate(_surfaces_of(surfaces, pos, rad, radius))
    ]
    # the deepest point of the centre line in any frame: the drum's bottom, h + R below
    n_bins = max(int(math.ceil((max(f.surface.distance for f in frames) + radius) / width)), 1)
    edges = np.arange(n_bins + 1) * width
    centres = 0.5 * (edges[1:] + edges[:-1])
    picked = [np.abs(f.along) <= band for f in frames]
    depth = np.concatenate([f.depth[p] for f, p in zip(frames, picked, strict=True)])
    u = np.concatenate([f.u_down[p] for f, p in zip(frames, picked, strict=True)])
    rigid = np.concatenate([f.rigid_down(w)[p] for f, p in zip(frames, picked, strict=True)])
    idx = np.floor(depth / width).astype(np.intp)
    ok = (depth >= 0.0) & (idx < n_bins)
    if not ok.any():
        raise ValueError(
            f"no bead lies within half_width = {band!r} m of the line through the drum centre "
            "perpendicular to the surface, below the surface, in any frame"
        )
    counts = np.bincount(idx[ok], minlength=n_bins)
    profile = np.full(n_bins, np.nan)
    rigid_profile = np.full(n_bins, np.nan)
    filled = counts > 0
    np.divide(
        np.bincount(idx[ok], weights=u[ok], minlength=n_bins), counts, out=profile, where=filled
    )
    np.divide(
        np.bincount(idx[ok], weights=rigid[ok], minlength=n_bins),
        counts,
        out=rigid_profile,
        where=filled,
    )
    return LayerProfile(
        depth=centres,
        edges=edges,
        velocity=profile,
        rigid_velocity=rigid_profile,
        count=counts.astype(np.intp),
        zero_depth=_crossing(centres, profile, 0.0),
        half_width=band,
        bin_width=width,
        n_frames=len(frames),
    )
