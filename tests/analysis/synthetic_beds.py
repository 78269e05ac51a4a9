"""Synthetic drum cross-sections with known answers, for the analysis tests.

Each species is placed at its physical number density: eta / (particle volume) in the region it
fills (docs/analysis.md, "Order parameter"), with the centres uniformly random in that region
(optionally kept one radius away from the free surface and the wall, like the centres of a real
packing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

R_DRUM = 0.035  # m, the paper's drum
LENGTH = 0.025  # m
R_SMALL = 1.0e-3  # m
R_LARGE = 1.5e-3  # m
ETA = 0.6


def segment_area(radius: float, distance: float) -> float:
    """Area of the part {p : n . p <= distance} of a disk of ``radius`` about the origin (n a
    unit vector): R^2 (pi - acos(d / R)) + d sqrt(R^2 - d^2), d clamped to [-R, R]."""
    d = min(max(distance, -radius), radius)
    return radius**2 * (math.pi - math.acos(d / radius)) + d * math.sqrt(radius**2 - d**2)


@dataclass(frozen=True)
class TrueSurface:
    """The straight free surface {p : n . p = distance}, n = (-sin a, cos a), of a bed below it
    in a drum of ``drum_radius``; ``angle`` a [rad] counter-clockwise from the x axis."""

    angle: float
    distance: float
    drum_radius: float

    @classmethod
    def from_filling(cls, filling: float, angle_deg: float, drum_radius: float) -> TrueSurface:
        """The surface whose bed fills ``filling`` of the cross-section (bisection)."""
        target = filling * math.pi * drum_radius**2
        lo, hi = -drum_radius, drum_radius
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if segment_area(drum_radius, mid) < target else (lo, mid)
        return cls(math.radians(angle_deg), 0.5 * (lo + hi), drum_radius)

    @property
    def normal(self) -> np.ndarray:
        return np.array([-math.sin(self.angle), math.cos(self.angle)])

    @property
    def tangent(self) -> np.ndarray:
        return np.array([math.cos(self.angle), math.sin(self.angle)])

    @property
    def offset(self) -> float:
        """Height of the surface at x = 0 [m]."""
        return self.distance / math.cos(self.angle)

    @property
    def chord_length(self) -> float:
        return 2.0 * math.sqrt(self.drum_radius**2 - self.distance**2)

    @property
    def bed_area(self) -> float:
        return segment_area(self.drum_radius, self.distance)

    def area_below(self, radius: float) -> float:
        """Area of the bed within ``radius`` of the axis."""
        return segment_area(radius, self.distance)

    def as_free_surface(self):
        """The same line as the analysis code's FreeSurface (its plain constructor), to hand
        to the functions that take a known surface."""
        from tumbler.analysis.free_surface import FreeSurface

        return FreeSurface(angle=self.angle, offset=self.offset, drum_radius=self.drum_radius)

    def depth(self, xy: np.ndarray) -> np.ndarray:
        """Depth of points (..., 2+) below the surface [m] (negative above it)."""
        return self.distance - np.asarray(xy)[..., :2] @ self.normal


def _sample(rng, n, accept, radius):
    """n points uniform in the disk of ``radius`` that satisfy ``accept(xy) -> mask``."""
    out = np.empty((0, 2))
    while out.shape[0] < n:
        m = max(4 * (n - out.shape[0]), 1000)
        r = radius * np.sqrt(rng.random(m))
        a = 2 * np.pi * rng.random(m)
        xy = np.column_stack([r * np.cos(a), r * np.sin(a)])
        out = np.vstack([out, xy[accept(xy)]])
    return out[:n]


def count(area, radius, length=LENGTH, eta=ETA):
    """Number of spheres of ``radius`` filling cross-section ``area`` at packing fraction eta."""
    return int(round(eta * area * length / (4.0 / 3.0 * math.pi * radius**3)))


def make_bed(
    rng,
    filling=0.5,
    small_fraction=0.5,
    *,
    angle_deg=0.0,
    kind="ideal",
    r_small=R_SMALL,
    r_large=R_LARGE,
    length=LENGTH,
    drum_radius=R_DRUM,
    skin=False,
):
    """A bed of the given filling fraction, angle and small volume concentration.

    kind: "ideal" (small beads fill the innermost bed area A_s = phi_s f pi R^2, large beads the
    rest) or "random" (both species uniform over the whole bed).
    skin: keep each centre one radius below the surface and inside the wall.

    Returns (positions (N, 3), radii (N,), small mask (N,), surface, core radius r_s).
    """
    surf = TrueSurface.from_filling(filling, angle_deg, drum_radius)
    bed = surf.bed_area
    a_s = small_fraction * bed
    # radius r_s of the small core: area of the bed inside r_s equals A_s
    lo, hi = 0.0, drum_radius
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if surf.area_below(mid) < a_s else (lo, mid)
    r_s = 0.5 * (lo + hi)

    def region(species_radius, inside_core):
        pad = species_radius if skin else 0.0

        def accept(xy):
            rho = np.hypot(xy[:, 0], xy[:, 1])
            ok = (surf.depth(xy) >= pad) & (rho <= drum_radius - pad)
            if kind == "ideal":
                ok &= (rho < r_s) if inside_core else (rho >= r_s)
            return ok

        return accept

    if kind == "ideal":
        n_s, n_l = count(a_s, r_small, length), count(bed - a_s, r_large, length)
    elif kind == "random":
        n_s, n_l = count(a_s, r_small, length), count(bed - a_s, r_large, length)
    else:
        raise ValueError(kind)
    xy_s = _sample(rng, n_s, region(r_small, True), drum_radius)
    xy_l = _sample(rng, n_l, region(r_large, False), drum_radius)
    xy = np.vstack([xy_s, xy_l])
    z = length * rng.random(xy.shape[0])
    pos = np.column_stack([xy, z])
    radii = np.concatenate([np.full(n_s, r_small), np.full(n_l, r_large)])
    small = np.zeros(radii.size, dtype=bool)
    small[:n_s] = True
    return pos, radii, small, surf, r_s
