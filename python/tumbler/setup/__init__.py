"""Set-up helpers: mixtures, filling a drum, settling the bed, beads and meshes from files."""

from tumbler.setup.coordinates import Coordinates, check_in_drum, read_coordinates
from tumbler.setup.filling import (
    ARRANGEMENTS,
    PACKING,
    SETTLE_CHECK_INTERVAL,
    SETTLE_MAX_TIME,
    SETTLE_TOLERANCE,
    BedMeasurement,
    FillReport,
    Placement,
    SettleReport,
    fill,
    max_overlap,
    measure_bed,
    particle_counts,
    place,
    settle,
)
from tumbler.setup.meshes import Mesh, lifters, read_mesh
from tumbler.setup.mixtures import DISTRIBUTIONS, LARGE, SMALL, Mixture, SizeDistribution, Species

__all__ = [
    "Mesh",
    "lifters",
    "read_mesh",
    "Coordinates",
    "check_in_drum",
    "read_coordinates",
    "ARRANGEMENTS",
    "DISTRIBUTIONS",
    "PACKING",
    "SETTLE_CHECK_INTERVAL",
    "SETTLE_MAX_TIME",
    "SETTLE_TOLERANCE",
    "LARGE",
    "SMALL",
    "BedMeasurement",
    "FillReport",
    "Mixture",
    "Placement",
    "SettleReport",
    "SizeDistribution",
    "Species",
    "fill",
    "max_overlap",
    "measure_bed",
    "particle_counts",
    "place",
    "settle",
]
