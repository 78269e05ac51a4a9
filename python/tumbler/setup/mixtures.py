"""Granular mixtures: which species, in which volume proportions. Units: SI (m, kg/m^3)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tumbler import validation as check

SMALL = 0  #: species label of the small beads of a binary mixture
LARGE = 1  #: species label of the large beads of a binary mixture


def _positive(name: str, value: object) -> float:
    return check.real(name, value, 0.0)


@dataclass(frozen=True)
class Species:
    """One kind of bead.

    Args:
        radius: bead radius [m], > 0.
        density: material density [kg/m^3], > 0.
        label: integer species label stored in the engine (``Simulation.species``).
        name: a human-readable name ("small", "large").
    """

    radius: float
    density: float = 2500.0
    label: int = 0
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive("radius", self.radius))
        object.__setattr__(self, "density", _positive("density", self.density))
        check.integer("label", self.label)

    @property
    def volume(self) -> float:
        """Volume of one bead [m^3]."""
        return 4.0 / 3.0 * math.pi * self.radius**3


@dataclass(frozen=True)
class Mixture:
    """Several species and the share of the total bead volume each takes.

    Args:
        species: the species, at least one; labels must differ.
        volume_fractions: share of the bead volume of each species, >= 0, summing to 1.
    """

    species: tuple[Species, ...]
    volume_fractions: tuple[float, ...]

    def __post_init__(self) -> None:
        species = tuple(self.species)
        fractions = tuple(float(v) for v in self.volume_fractions)
        if not species:
            raise ValueError("a mixture needs at least one species")
        if not all(isinstance(s, Species) for s in species):
            raise TypeError("species must be tumbler.setup.Species objects")
        if len(fractions) != len(species):
            raise ValueError(
                f"volume_fractions has {len(fractions)} entries for {len(species)} species"
            )
        if any(not (math.isfinite(v) and v >= 0) for v in fractions):
            raise ValueError(f"volume_fractions must be finite and >= 0, got {fractions}")
        if abs(sum(fractions) - 1.0) > 1e-9:
            raise ValueError(f"volume_fractions must sum to 1, got {sum(fractions)}")
        if len({s.label for s in species}) != len(species):
            raise ValueError("species labels must differ")
        object.__setattr__(self, "species", species)
        object.__setattr__(self, "volume_fractions", fractions)

    @classmethod
    def binary(
        cls,
        r_small: float = 1.0e-3,
        r_large: float = 1.5e-3,
        small_fraction: float = 0.5,
        density: float = 2500.0,
    ) -> Mixture:
        """Small (label 0) and large (label 1) beads of one material.

        Args:
            r_small, r_large: radii [m], r_small <= r_large.
            small_fraction: volume concentration of the small beads, phi_s in [0, 1].
            density: [kg/m^3].
        """
        r_small = _positive("r_small", r_small)
        r_large = _positive("r_large", r_large)
        if r_small > r_large:
            raise ValueError(f"r_small = {r_small} m must be <= r_large = {r_large} m")
        if isinstance(small_fraction, bool) or not (0.0 <= float(small_fraction) <= 1.0):
            raise ValueError(f"small_fraction must be in [0, 1], got {small_fraction!r}")
        phi = float(small_fraction)
        return cls(
            (
                Species(r_small, density, SMALL, "small"),
                Species(r_large, density, LARGE, "large"),
            ),
            (phi, 1.0 - phi),
        )

    @classmethod
    def monodisperse(cls, radius: float, density: float = 2500.0) -> Mixture:
        """One species, label 0."""
        return cls((Species(radius, density, 0, "beads"),), (1.0,))

    @property
    def max_radius(self) -> float:
        """Largest radius [m]."""
        return max(s.radius for s in self.species)

    def counts_for_volume(self, bead_volume: float) -> np.ndarray:
        """Number of beads of each species, (n_species,) int, whose volumes add to ``bead_volume``
        [m^3] in the mixture's proportions (rounded to whole beads)."""
        return np.array(
            [
                round(v * bead_volume / s.volume)
                for s, v in zip(self.species, self.volume_fractions, strict=True)
            ],
            dtype=np.int64,
        )

    def volume_of(self, counts: Sequence[int]) -> float:
        """Total bead volume [m^3] of ``counts`` beads per species."""
        return float(sum(int(n) * s.volume for n, s in zip(counts, self.species, strict=True)))
