"""Set-up helpers: mixtures, filling a drum, settling the bed."""

from tumbler.setup.filling import (
    ARRANGEMENTS,
    BedMeasurement,
    FillReport,
    Placement,
    SettleReport,
    fill,
    from_config,
    max_overlap,
    measure_bed,
    particle_counts,
    place,
    settle,
)
from tumbler.setup.mixtures import LARGE, SMALL, Mixture, Species

__all__ = [
    "ARRANGEMENTS",
    "LARGE",
    "SMALL",
    "BedMeasurement",
    "FillReport",
    "Mixture",
    "Placement",
    "SettleReport",
    "Species",
    "fill",
    "from_config",
    "max_overlap",
    "measure_bed",
    "particle_counts",
    "place",
    "settle",
]
