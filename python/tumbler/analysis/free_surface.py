"""The free surface of the bed: a straight line fitted to the top particles of a frame.

Geometry (as everywhere in :mod:`tumbler.analysis`): the drum axis is z through x = y = 0,
gravity points along -y, the cross-section is the x-y plane, lengths are in metres.

The surface is the line ``y = tan(angle) * x + offset``. Its upward unit normal is
``n = (-sin(angle), cos(angle))`` and the bed is the part of the drum disk with
``n . (x, y) <= distance`` where ``distance = offset * cos(angle)`` is the signed distance of the
line from the axis (negative when the bed is less than half full). ``angle > 0`` means the
surface rises towards +x, as it does for counter-clockwise rotation (omega > 0, seen from +z).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from tumbler.analysis import _validation as v

__all__ = ["FreeSurface", "disk_area_below", "free_surface"]


def disk_area_below(radius: ArrayLike, distance: float) -> NDArray[np.float64]:
    """Area of the disk of radius ``radius`` (centred on the axis) on the bed side of a line.

    The line lies at signed distance ``distance`` from the axis (see the module docstring); the
    returned area is that of ``{p : |p| <= radius, n . p <= distance}``, computed exactly from the
    circular-segment formula ``pi rho^2 - (rho^2 acos(h/rho) - h sqrt(rho^2 - h^2))``.

    Args:
        radius: disk radii rho, any shape [m]; values <= 0 give 0.
        distance: signed distance h of the line from the axis [m].

    Returns:
        Areas with the shape of ``radius`` [m^2].
    """
    rho = np.asarray(radius, dtype=np.float64)
    h = float(distance)
    safe = np.where(rho > 0, rho, 1.0)
    c = np.clip(h / safe, -1.0, 1.0)
    cap = safe**2 * np.arccos(c) - h * np.sqrt(np.maximum(safe**2 - h * h, 0.0))
    area = np.pi * safe**2 - np.where(
        np.abs(c) < 1.0, cap, np.where(c >= 1.0, 0.0, np.pi * safe**2)
    )
    return np.where(rho > 0, area, 0.0)


@dataclass(frozen=True, eq=False)
class FreeSurface:
    """A straight free surface in the drum cross-section.

    Attributes:
        angle: slope angle of the line [rad], in (-pi/2, pi/2); > 0 rising towards +x.
        offset: height of the line above the axis at x = 0 [m] (the y-intercept).
        drum_radius: drum radius R [m].
        surface_indices: indices of the particles the line was fitted to, shape (K,) (empty for a
            surface built from given parameters).
        residual_rms: rms distance of those particles' centres from the fitted centre line [m].
    """

    angle: float
    offset: float
    drum_radius: float
    surface_indices: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    residual_rms: float = 0.0

    @classmethod
    def from_angle(cls, angle_deg: float, offset: float, drum_radius: float) -> FreeSurface:
        """A surface of given slope angle [deg] and y-intercept ``offset`` [m]."""
        angle = v.real_scalar("angle_deg", angle_deg)
        if not -90.0 < angle < 90.0:
            raise ValueError(f"angle_deg must lie in (-90, 90), got {angle!r}")
        return cls(
            angle=math.radians(angle),
            offset=v.real_scalar("offset", offset),
            drum_radius=v.positive_scalar("drum_radius", drum_radius, "m"),
        )

    @classmethod
    def from_filling(
        cls, filling_fraction: float, angle_deg: float, drum_radius: float
    ) -> FreeSurface:
        """The surface of given angle [deg] below which the bed fills ``filling_fraction``.

        ``filling_fraction`` is the bed area divided by pi R^2, in (0, 1).
        """
        f = v.open_fraction("filling_fraction", filling_fraction)
        radius = v.positive_scalar("drum_radius", drum_radius, "m")
        angle = v.real_scalar("angle_deg", angle_deg)
        if not -90.0 < angle < 90.0:
            raise ValueError(f"angle_deg must lie in (-90, 90), got {angle!r}")
        target = f * math.pi * radius**2
        h = brentq(lambda d: float(disk_area_below(radius, d)) - target, -radius, radius)
        theta = math.radians(angle)
        return cls(angle=theta, offset=h / math.cos(theta), drum_radius=radius)

    @property
    def angle_deg(self) -> float:
        """Slope angle of the surface [deg]; the dynamic angle of repose is ``abs(angle_deg)``."""
        return math.degrees(self.angle)

    @property
    def normal(self) -> NDArray[np.float64]:
        """Upward unit normal (-sin a, cos a), shape (2,)."""
        return np.array([-math.sin(self.angle), math.cos(self.angle)])

    @property
    def tangent(self) -> NDArray[np.float64]:
        """Unit vector along the surface, pointing up the slope for angle > 0: (cos a, sin a)."""
        return np.array([math.cos(self.angle), math.sin(self.angle)])

    @property
    def distance(self) -> float:
        """Signed distance h of the line from the axis along the normal [m]."""
        return self.offset * math.cos(self.angle)

    @property
    def chord_length(self) -> float:
        """Length of the surface inside the drum, 2 sqrt(R^2 - h^2) [m] (0 if it misses)."""
        return 2.0 * math.sqrt(max(self.drum_radius**2 - self.distance**2, 0.0))

    @property
    def bed_area(self) -> float:
        """Area of the drum cross-section below the surface [m^2]."""
        return float(disk_area_below(self.drum_radius, self.distance))

    @property
    def filling_fraction(self) -> float:
        """Bed area over drum area, ``bed_area / (pi R^2)`` (the f implied by the surface)."""
        return self.bed_area / (math.pi * self.drum_radius**2)

    @property
    def wall_arc(self) -> float:
        """Angle alpha of the drum wall covered by the bed, 2 acos(-h/R) [rad] (pi half full)."""
        return 2.0 * math.acos(max(-1.0, min(1.0, -self.distance / self.drum_radius)))

    def height(self, x: ArrayLike) -> NDArray[np.float64]:
        """Height y of the surface at abscissae ``x`` [m]."""
        return math.tan(self.angle) * np.asarray(x, dtype=np.float64) + self.offset

    def depth(self, positions: ArrayLike) -> NDArray[np.float64]:
        """Distance below the surface, measured along its normal, of points (N, 2|3) [m]."""
        p = np.asarray(positions, dtype=np.float64)
        return self.distance - p[..., :2] @ self.normal

    def area_below(self, radius: ArrayLike) -> NDArray[np.float64]:
        """Area of the disk of radius ``radius`` that lies below this surface [m^2]."""
        return disk_area_below(radius, self.distance)


def free_surface(
    positions: ArrayLike,
    radii: ArrayLike,
    drum_radius: float,
    *,
    column_width: float | None = None,
    wall_margin: float | None = None,
    reference: str = "top",
) -> FreeSurface:
    """Fit the free surface of one frame (or of several frames stacked along N).

    How surface particles are picked: the cross-section is cut into columns of width
    ``column_width`` perpendicular to the current surface estimate (first: horizontal); in each
    column the particle whose top (centre + radius) lies highest along the surface normal is the
    surface particle, unless it touches the drum wall (its centre is closer than
    ``radius + wall_margin`` to the wall: there the top of the column is the wall, not the free
    surface). A straight line is fitted to those points by least squares; points more than three
    robust standard deviations (and more than half a mean diameter) away are dropped as flying or
    missing particles and the line is refitted. The frame is rotated to the new line and the
    procedure is repeated three times. With ``reference="top"`` (default) the line is fitted to
    the tops of the surface particles (centre + radius along the normal): the top of the bed,
    the surface that the filling fraction refers to, since a real packing keeps its centres
    about one radius below it. ``reference="centres"`` fits the centres themselves, the right
    choice for synthetic beds whose centres are uniform right up to the surface.

    Args:
        positions: particle centres, shape (N, 3) [m].
        radii: particle radii, shape (N,) [m].
        drum_radius: drum radius R [m].
        column_width: width of the columns [m]; default: the largest particle diameter.
        wall_margin: extra clearance from the wall for a surface particle [m]; default: the
            largest particle diameter.
        reference: ``"top"`` (fit the particle tops) or ``"centres"`` (fit the centres).

    Returns:
        The fitted :class:`FreeSurface` (``.angle_deg``, ``.offset``, ...).
    """
    pos = v.positions_array("positions", positions)
    rad = v.vector_array("radii", radii, pos.shape[0], positive=True)
    radius = v.positive_scalar("drum_radius", drum_radius, "m")
    d_max = 2.0 * float(rad.max())
    width = d_max if column_width is None else v.positive_scalar("column_width", column_width, "m")
    margin = d_max if wall_margin is None else v.real_scalar("wall_margin", wall_margin)
    if margin < 0:
        raise ValueError(f"wall_margin must be >= 0 [m], got {margin!r}")

    if reference not in ("top", "centres"):
        raise ValueError(f"reference must be 'top' or 'centres', got {reference!r}")
    lift = rad if reference == "top" else np.zeros_like(rad)
    xy = pos[:, :2]
    touching_wall = np.hypot(xy[:, 0], xy[:, 1]) + rad > radius - margin
    angle = 0.0
    line = (0.0, 0.0)
    picks = np.zeros(0, dtype=np.intp)
    residual_rms = 0.0
    for _ in range(3):
        t = np.array([math.cos(angle), math.sin(angle)])
        n = np.array([-math.sin(angle), math.cos(angle)])
        u, w = xy @ t, xy @ n + lift  # w: height along the normal (of the top or the centre)
        column = np.floor((u + radius) / width).astype(np.intp)
        order = np.lexsort((-w, column))  # by column, highest first
        first = np.ones(order.size, dtype=bool)
        first[1:] = column[order][1:] != column[order][:-1]
        top = order[first]
        top = top[~touching_wall[top]]
        if top.size < 3:
            raise ValueError(
                f"free surface: found only {top.size} surface particle(s) away from the wall; "
                "need at least 3 (is drum_radius right, in metres, with the axis at x = y = 0?)"
            )
        slope, intercept = np.polyfit(u[top], w[top], 1)
        res = w[top] - (slope * u[top] + intercept)
        spread = 1.4826 * float(np.median(np.abs(res - np.median(res))))
        keep = np.abs(res - np.median(res)) <= max(3.0 * spread, float(rad.mean()))
        if keep.sum() >= 3:
            top = top[keep]
            slope, intercept = np.polyfit(u[top], w[top], 1)
            res = w[top] - (slope * u[top] + intercept)
        residual_rms = float(np.sqrt(np.mean(res**2)))
        picks = top
        # The line w = intercept + slope * u in the rotated frame, back in the lab frame.
        angle = angle + math.atan(slope)
        line = (angle, intercept / math.sqrt(1.0 + slope * slope))
    angle, distance = line
    if not -0.5 * math.pi < angle < 0.5 * math.pi:
        raise ValueError("free surface: fitted line is vertical; the bed looks wrong")
    return FreeSurface(
        angle=angle,
        offset=distance / math.cos(angle),
        drum_radius=radius,
        surface_indices=np.sort(picks),
        residual_rms=residual_rms,
    )
