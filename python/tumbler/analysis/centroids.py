"""Centroid dynamics of the pre-set half-filled drum (paper section 4.3, Figs. 9 and 10).

- :func:`projected_separation`: the centres of mass of the two species, projected onto the free
  surface (initially horizontal, x), their signed distance divided by its value in the first
  frame: xi_c(t) (1 at t = 0).
- :func:`centroid_distance`: the Euclidean distance d(t) of the two centroids in the x-y plane.

Positions come as frames, shape (F, N, 3) [m], the same N particles in every frame.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tumbler.analysis import _validation as v

__all__ = ["centroid_distance", "centroids", "projected_separation"]


def _frames_and_mask(positions, species, name="species"):
    pos = v.positions_array("positions", positions, frames=True)
    if pos.ndim == 2:
        pos = pos[None]
    n = pos.shape[1]
    mask = np.asarray(species)
    if mask.dtype != np.bool_:
        raise TypeError(f"{name} must be a boolean mask (True: first species), got {mask.dtype}")
    if mask.ndim != 1 or mask.size != n:
        raise ValueError(f"{name} must have shape ({n},) (one per particle), got {mask.shape}")
    if mask.all() or not mask.any():
        raise ValueError(f"{name} must select some but not all particles")
    return pos, mask


def centroids(
    positions: ArrayLike, species: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Centres of mass (by number) of the two species in the x-y plane.

    Args:
        positions: centres, shape (F, N, 3) or (N, 3) [m].
        species: boolean mask, shape (N,); True for the first species (e.g. the small beads).

    Returns:
        (c_true, c_false): centroids of the True and the False particles, each shape (F, 2) [m].
    """
    pos, mask = _frames_and_mask(positions, species)
    xy = pos[:, :, :2]
    return xy[:, mask].mean(axis=1), xy[:, ~mask].mean(axis=1)


def projected_separation(
    positions: ArrayLike,
    species: ArrayLike,
    angle_deg: float | ArrayLike = 0.0,
    *,
    normalise: bool = True,
) -> NDArray[np.float64]:
    """xi_c: centroid separation projected onto the free surface, normalised by frame 0.

    The separation is (c_true - c_false) . (cos a, sin a), a = ``angle_deg``; the paper projects
    onto the surface, "initially horizontal": the default a = 0 projects onto x. Pass one angle
    per frame to follow a fitted surface.

    Args:
        positions: centres, shape (F, N, 3) [m] (frame 0 is the reference).
        species: boolean mask, shape (N,), True for the first species.
        angle_deg: surface angle [deg], a scalar or shape (F,).
        normalise: divide by the value in frame 0 (default); False returns metres.

    Returns:
        xi_c for each frame, shape (F,) (dimensionless, or [m] if not normalised).
    """
    c_a, c_b = centroids(positions, species)
    angle = np.asarray(angle_deg, dtype=np.float64) if not isinstance(angle_deg, str) else None
    if angle is None or angle.ndim > 1 or (angle.ndim == 1 and angle.size != c_a.shape[0]):
        raise ValueError(f"angle_deg must be a number or shape ({c_a.shape[0]},)")
    v.check_finite("angle_deg", angle)
    a = np.radians(angle)
    sep = (c_a[:, 0] - c_b[:, 0]) * np.cos(a) + (c_a[:, 1] - c_b[:, 1]) * np.sin(a)
    if not normalise:
        return sep
    if sep[0] == 0:
        raise ValueError("projected separation is 0 in frame 0: cannot normalise")
    return sep / sep[0]


def centroid_distance(positions: ArrayLike, species: ArrayLike) -> NDArray[np.float64]:
    """Euclidean distance of the two species' centroids in the cross-section.

    Args:
        positions: centres, shape (F, N, 3) or (N, 3) [m].
        species: boolean mask, shape (N,), True for the first species.

    Returns:
        d for each frame, shape (F,) [m] (paper: stationary value about 2.2 mm).
    """
    c_a, c_b = centroids(positions, species)
    return np.hypot(*(c_a - c_b).T)
