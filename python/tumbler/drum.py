"""The drum: a horizontal cylinder along z, periodic along its axis unless end walls are asked
for. Units: SI (m, rad/s); rpm only as a convenience."""

from __future__ import annotations

import math
from dataclasses import dataclass

from tumbler.validation import is_real


@dataclass(frozen=True)
class Drum:
    """A rotating cylinder.

    Args:
        diameter: inner diameter D [m].
        length: axial length L [m]; the period of the axis, or the distance of the end walls.
        rpm: rotation rate [revolutions per minute]; > 0 counter-clockwise seen from +z,
            < 0 clockwise. Use ``omega`` for rad/s.
        end_walls: False (the paper's setup): periodic along z; True: flat walls at z = +-L/2.
    """

    diameter: float = 0.07
    length: float = 0.025
    rpm: float = 0.0
    end_walls: bool = False

    def __post_init__(self) -> None:
        for name in ("diameter", "length", "rpm"):
            value = getattr(self, name)
            if not is_real(value):
                unit = " [m]" if name != "rpm" else ""
                raise TypeError(f"Drum {name} must be a number{unit}, got {value!r}")
            if not isinstance(value, (int, float)):  # NumPy scalars: stored as Python floats
                object.__setattr__(self, name, float(value))
        for name in ("diameter", "length"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"Drum {name} must be finite and > 0 [m], got {value!r}")
        if not math.isfinite(self.rpm):
            raise ValueError(f"Drum rpm must be finite, got {self.rpm!r}")

    @property
    def radius(self) -> float:
        """Inner radius D/2 [m]."""
        return 0.5 * self.diameter

    @property
    def omega(self) -> float:
        """Angular velocity about +z [rad/s]."""
        return self.rpm * 2.0 * math.pi / 60.0

    @property
    def volume(self) -> float:
        """Inner volume pi (D/2)^2 L [m^3]."""
        return math.pi * self.radius**2 * self.length

    @classmethod
    def from_omega(
        cls, diameter: float, length: float, omega: float, end_walls: bool = False
    ) -> Drum:
        """A drum turning at ``omega`` [rad/s]."""
        return cls(
            diameter=diameter,
            length=length,
            rpm=omega * 60.0 / (2.0 * math.pi),
            end_walls=end_walls,
        )
