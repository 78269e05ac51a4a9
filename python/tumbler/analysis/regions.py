"""Counts and centres of mass per species in named regions of the drum, as time series.

Regions are small frozen dataclasses with a vectorised ``contains(positions)`` (a boolean mask
of the particle centres inside, for (N, 3) or (F, N, 3) positions [m]) and a ``to_dict()`` /
:func:`region_from_dict` round trip, so a TOML table can define them
(``{type = "half_space", normal = [1, 0, 0], offset = 0.0}``):

- :class:`HalfSpace`: n^ . x > offset (n^ = n/|n|; offset the signed distance of the plane from
  the origin [m]).
- :class:`Box`: lower <= x < upper on each axis; with ``drum_length`` L the z range is taken
  modulo L, so a box may run across the periodic boundary z = +-L/2.
- :class:`AngularSector`: start <= theta < stop (counter-clockwise, theta = atan2(y, x) from +x
  in the cross-section, wrapping through 360 deg) and r_min <= sqrt(x^2 + y^2) < r_max.
- :class:`Intersection`: inside every one of its regions (also written ``a & b``).

:func:`region_counts` gives, per frame, region and species, the number of centres inside, their
mass and their centre of mass; :func:`species_centres_of_mass` the centres of mass of each
species over the whole bed.

The community drum benchmark (Dosta et al. 2024, Comput. Phys. Commun. 296, 109066, case 2)
counts the particles of each material in two zones, written in its own frame (drum axis along
y, gravity along -z)::

    zone_1 = Intersection(HalfSpace((1, 0, 0), 0.0), HalfSpace((0, 0, 1), 0.0))  # x > 0, z > 0
    zone_2 = Intersection(HalfSpace((-1, 0, 0), 0.0), HalfSpace((0, 0, -1), 0.0))  # x < 0, z < 0

Its bed read into tumbler's frame (axis z, gravity -y) with ``axis="y", up="z"``
(:mod:`tumbler.setup.coordinates`: z' = y, y' = z and, for a right-handed frame, x' = y' x z' =
-x), the zones are the same beads as :func:`dosta_zones` (``zone_1``: x' < 0 and y' > 0, the
sector ``AngularSector(90, 180)``; ``zone_2``: x' > 0 and y' < 0, ``AngularSector(270, 360)``,
up to centres exactly on the planes). The bed turns the same way in both frames: the
benchmark's (0, -2, 0) rad/s about its y is -2 rad/s about z' (clockwise seen from +z'), and
zone 1 is the bed's raised shoulder in both. (Read with ``axis="-y"`` instead, x' = x, and the
zones are the sectors [0, 90) and [180, 270).)

:func:`region_table` is the flat table of a recorded run's region observables
(``tumbler regions RUN.h5``).

Conventions: SI units (positions [m], masses [kg], densities [kg/m^3], times [s], angles [deg]);
drum axis z through x = y = 0, cross-section x-y, z periodic in [-L/2, L/2); species are integer
labels (0 small, 1 large). A particle counts wholly in the region of its centre.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tumbler.analysis import _validation as v
from tumbler.validation import is_real

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "REGION_TYPES",
    "AngularSector",
    "Box",
    "HalfSpace",
    "Intersection",
    "Region",
    "dosta_zones",
    "region_counts",
    "region_from_dict",
    "region_table",
    "species_centres_of_mass",
]


# ----------------------------------------------------------------------------- input checks


def _vector3(name: str, value: object, *, allow_inf: bool = False) -> tuple[float, float, float]:
    """Three real numbers, no NaN (infinity only if ``allow_inf``), as a tuple of floats."""
    arr = v.as_float_array(name, value)  # type: ignore[arg-type]
    if arr.shape != (3,):
        raise ValueError(f"{name} must be 3 numbers (x, y, z), got shape {arr.shape}")
    if np.any(np.isnan(arr)):
        raise ValueError(f"{name} contains NaN: {arr.tolist()}")
    if not allow_inf and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def _frames(positions: ArrayLike) -> NDArray[np.float64]:
    """Positions as a finite (N, 3) or (F, N, 3) float array [m]."""
    return v.positions_array("positions", positions, frames=True)


# ----------------------------------------------------------------------------- regions


class Region(ABC):
    """A region of space: which particle centres lie inside it.

    Subclasses are frozen dataclasses; ``a & b`` is ``Intersection(a, b)``.
    """

    #: The ``type`` key of :meth:`to_dict` and :func:`region_from_dict`.
    type_name: ClassVar[str] = ""

    @abstractmethod
    def contains(self, positions: ArrayLike) -> NDArray[np.bool_]:
        """Boolean mask of the centres inside: shape (N,) for (N, 3), (F, N) for (F, N, 3) [m]."""

    @abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """Plain Python values (str, float, lists, dicts; no None) that a TOML or JSON file can
        hold; :func:`region_from_dict` rebuilds an equal region from them."""

    def __and__(self, other: Region) -> Intersection:
        if not isinstance(other, Region):
            return NotImplemented
        return Intersection(self, other)


@dataclass(frozen=True)
class HalfSpace(Region):
    """The open half-space n^ . x > offset, n^ = normal / |normal|.

    Args:
        normal: the outward direction (3 numbers, not all zero; need not be a unit vector: it is
            normalised when testing, and kept as given so that the dict round trip is exact).
        offset: signed distance of the bounding plane from the origin along n^ [m].

    ``HalfSpace((1, 0, 0), 0.0)`` is x > 0; ``HalfSpace((0, 0, -1), 0.0)`` is z < 0. A centre on
    the plane is in neither a half-space nor its complement.
    """

    normal: tuple[float, float, float]
    offset: float = 0.0

    type_name: ClassVar[str] = "half_space"

    def __post_init__(self) -> None:
        normal = _vector3("HalfSpace.normal", self.normal)
        if math.hypot(*normal) == 0.0:
            raise ValueError("HalfSpace.normal must not be the zero vector (it has no direction)")
        object.__setattr__(self, "normal", normal)
        object.__setattr__(self, "offset", v.real_scalar("HalfSpace.offset", self.offset))

    def contains(self, positions: ArrayLike) -> NDArray[np.bool_]:
        pos = _frames(positions)
        n = np.asarray(self.normal)
        return pos @ (n / np.linalg.norm(n)) > self.offset

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.type_name, "normal": list(self.normal), "offset": self.offset}


@dataclass(frozen=True)
class Box(Region):
    """The axis-aligned box lower <= x < upper (half-open on each axis, so that boxes sharing a
    face count a centre on it once).

    Args:
        lower, upper: corners (3 numbers each) [m], lower < upper on every axis; an axis may be
            left open with -inf / inf (not z when ``drum_length`` is given).
        drum_length: L [m] of the periodic axis z. When given, z is compared modulo L:
            inside iff (z - lower_z) mod L < upper_z - lower_z, so the z range may extend past
            +-L/2 and then wraps around [-L/2, L/2) (e.g. lower_z = 0.4 L, upper_z = 0.6 L is the
            slab 0.4 L <= z < L/2 together with -L/2 <= z < -0.4 L). Needs
            upper_z - lower_z <= L (= L: the whole length).
    """

    lower: tuple[float, float, float]
    upper: tuple[float, float, float]
    drum_length: float | None = None

    type_name: ClassVar[str] = "box"

    def __post_init__(self) -> None:
        lower = _vector3("Box.lower", self.lower, allow_inf=True)
        upper = _vector3("Box.upper", self.upper, allow_inf=True)
        for axis, lo, hi in zip("xyz", lower, upper, strict=True):
            if not lo < hi:
                raise ValueError(
                    f"Box.lower must be < Box.upper on every axis; on {axis}: {lo!r} >= {hi!r}"
                )
        if self.drum_length is not None:
            length = v.positive_scalar("Box.drum_length", self.drum_length, "m")
            if not (math.isfinite(lower[2]) and math.isfinite(upper[2])):
                raise ValueError("Box: with drum_length the z bounds must be finite")
            if upper[2] - lower[2] > length:
                raise ValueError(
                    f"Box: the z range {upper[2] - lower[2]!r} m exceeds drum_length {length!r} m "
                    "(a periodic z range covers at most the whole drum)"
                )
            object.__setattr__(self, "drum_length", length)
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)

    def contains(self, positions: ArrayLike) -> NDArray[np.bool_]:
        pos = _frames(positions)
        lower, upper = np.asarray(self.lower), np.asarray(self.upper)
        inside = np.all((pos[..., :2] >= lower[:2]) & (pos[..., :2] < upper[:2]), axis=-1)
        z = pos[..., 2]
        if self.drum_length is None:
            return inside & (z >= lower[2]) & (z < upper[2])
        extent = upper[2] - lower[2]
        if extent >= self.drum_length:  # the whole length (np.mod may round up to L itself)
            return inside
        return inside & (np.mod(z - lower[2], self.drum_length) < extent)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "type": self.type_name,
            "lower": list(self.lower),
            "upper": list(self.upper),
        }
        if self.drum_length is not None:  # TOML has no null: an absent key is "not periodic"
            out["drum_length"] = self.drum_length
        return out


@dataclass(frozen=True)
class AngularSector(Region):
    """A sector of the cross-section about the drum axis, along the whole drum length.

    Inside iff (theta - start_deg) mod 360 < width and r_min <= rho < r_max, with
    theta = atan2(y, x) [deg] counter-clockwise from +x (seen from +z), rho = sqrt(x^2 + y^2),
    and width = (stop_deg - start_deg) mod 360 (360 when stop_deg - start_deg = +-360).

    Args:
        start_deg, stop_deg: the sector runs counter-clockwise from start to stop [deg]; it may
            wrap through 0: ``AngularSector(350, 10)`` and ``AngularSector(-10, 10)`` are the same
            20-degree sector about +x. start_deg == stop_deg (empty) and
            |stop_deg - start_deg| > 360 are refused.
        r_min, r_max: radial bounds [m], 0 <= r_min < r_max (r_max may be inf). A centre on the
            axis (rho = 0) has theta = 0.
    """

    start_deg: float
    stop_deg: float
    r_min: float = 0.0
    r_max: float = math.inf

    type_name: ClassVar[str] = "angular_sector"

    def __post_init__(self) -> None:
        start = v.real_scalar("AngularSector.start_deg", self.start_deg)
        stop = v.real_scalar("AngularSector.stop_deg", self.stop_deg)
        if start == stop:
            raise ValueError(f"AngularSector: start_deg == stop_deg == {start!r}: an empty sector")
        if abs(stop - start) > 360.0:
            raise ValueError(
                f"AngularSector: |stop_deg - start_deg| = {abs(stop - start)!r} exceeds 360 deg"
            )
        r_min = v.real_scalar("AngularSector.r_min", self.r_min)
        if r_min < 0:
            raise ValueError(f"AngularSector.r_min must be >= 0 [m], got {r_min!r}")
        if not is_real(self.r_max):
            raise TypeError(f"AngularSector.r_max must be a real number, got {self.r_max!r}")
        r_max = float(self.r_max)
        if math.isnan(r_max) or not r_max > r_min:
            raise ValueError(f"AngularSector.r_max must be > r_min = {r_min!r} [m], got {r_max!r}")
        for name, value in (("start_deg", start), ("stop_deg", stop), ("r_min", r_min)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "r_max", r_max)

    @property
    def width_deg(self) -> float:
        """The sector's opening angle [deg], in (0, 360]."""
        width = (self.stop_deg - self.start_deg) % 360.0
        return 360.0 if width == 0.0 else width

    def contains(self, positions: ArrayLike) -> NDArray[np.bool_]:
        pos = _frames(positions)
        x, y = pos[..., 0], pos[..., 1]
        rho = np.hypot(x, y)
        inside = (rho >= self.r_min) & (rho < self.r_max)
        width = self.width_deg
        if width >= 360.0:  # the full ring (np.mod may round a tiny negative up to 360)
            return inside
        theta = np.degrees(np.arctan2(y, x))
        # start taken into [0, 360) first, so that (-10, 10) and (350, 10) round alike
        return inside & (np.mod(theta - self.start_deg % 360.0, 360.0) < width)

    def to_dict(self) -> dict[str, Any]:
        # r_max may be inf: TOML writes it as inf (JSON writers as Infinity).
        return {
            "type": self.type_name,
            "start_deg": self.start_deg,
            "stop_deg": self.stop_deg,
            "r_min": self.r_min,
            "r_max": self.r_max,
        }


@dataclass(frozen=True, init=False)
class Intersection(Region):
    """Inside every one of ``regions`` (at least one Region).

    The benchmark's zones (Dosta et al. 2024, in its own frame)::

        zone_1 = Intersection(HalfSpace((1, 0, 0), 0.0), HalfSpace((0, 0, 1), 0.0))  # x>0, z>0
        zone_2 = HalfSpace((-1, 0, 0), 0.0) & HalfSpace((0, 0, -1), 0.0)  # x<0, z<0
    """

    regions: tuple[Region, ...]

    type_name: ClassVar[str] = "intersection"

    def __init__(self, *regions: Region) -> None:
        if not regions:
            raise ValueError("Intersection needs at least one region")
        for k, region in enumerate(regions):
            if not isinstance(region, Region):
                raise TypeError(
                    f"Intersection: regions[{k}] must be a Region, got {type(region).__name__}"
                )
        object.__setattr__(self, "regions", tuple(regions))

    def contains(self, positions: ArrayLike) -> NDArray[np.bool_]:
        pos = _frames(positions)
        inside = self.regions[0].contains(pos)
        for region in self.regions[1:]:
            inside &= region.contains(pos)
        return inside

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.type_name, "regions": [r.to_dict() for r in self.regions]}


#: The region types by their ``type`` key.
REGION_TYPES: dict[str, type[Region]] = {
    cls.type_name: cls for cls in (HalfSpace, Box, AngularSector, Intersection)
}

#: The keys each type accepts besides "type" (and which of them are required).
_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "half_space": (("normal",), ("offset",)),
    "box": (("lower", "upper"), ("drum_length",)),
    "angular_sector": (("start_deg", "stop_deg"), ("r_min", "r_max")),
    "intersection": (("regions",), ()),
}


def region_from_dict(d: Mapping[str, Any]) -> Region:
    """The region a :meth:`Region.to_dict` dict (or a TOML table) describes.

    ``d["type"]`` is one of ``REGION_TYPES`` ("half_space", "box", "angular_sector",
    "intersection"); the other keys are the class's fields (an intersection's "regions" is a
    list of such dicts). Missing required keys and unknown keys are refused with a ValueError
    that names them; the values are checked by the region's constructor.
    """
    if not isinstance(d, Mapping):
        raise TypeError(f"region must be a mapping (a dict or TOML table), got {type(d).__name__}")
    kind = d.get("type")
    if not isinstance(kind, str) or kind not in REGION_TYPES:
        allowed = ", ".join(map(repr, REGION_TYPES))
        raise ValueError(f"region 'type' must be one of {allowed}; got {kind!r}")
    required, optional = _KEYS[kind]
    keys = set(d) - {"type"}
    missing = [k for k in required if k not in keys]
    unknown = sorted(keys - set(required) - set(optional))
    if missing:
        raise ValueError(f"region of type {kind!r} needs key(s) {', '.join(missing)}")
    if unknown:
        raise ValueError(
            f"region of type {kind!r} has unknown key(s) {', '.join(unknown)}; "
            f"allowed: {', '.join(required + optional)}"
        )
    if kind == "intersection":
        parts = d["regions"]
        if isinstance(parts, (str, bytes, Mapping)) or not hasattr(parts, "__iter__"):
            raise TypeError("intersection 'regions' must be a list of region tables")
        return Intersection(*(p if isinstance(p, Region) else region_from_dict(p) for p in parts))
    return REGION_TYPES[kind](**{k: d[k] for k in keys})


# ----------------------------------------------------------------------------- per species sums


def _species_labels(species: ArrayLike, n: int) -> tuple[NDArray[np.int64], NDArray[np.intp]]:
    """The sorted distinct labels and each particle's index into them."""
    arr = np.asarray(species)
    if arr.dtype == np.bool_ or arr.dtype.kind not in "iu":
        # booleans are refused: True means "small" in centroids() but label 1 is "large" here
        raise TypeError(
            f"species must be an array of integer labels (0 small, 1 large), got dtype {arr.dtype}"
        )
    if arr.ndim != 1 or arr.size != n:
        raise ValueError(
            f"species must have shape ({n},) (one label per particle), got {arr.shape}"
        )
    labels, index = np.unique(arr, return_inverse=True)
    return labels.astype(np.int64), index.reshape(-1)


def _positive_per_particle(name: str, value: ArrayLike, n: int, unit: str) -> NDArray[np.float64]:
    """A finite (N,) array, > 0 everywhere."""
    arr = v.vector_array(name, value, n)
    if np.any(arr <= 0):
        raise ValueError(f"{name} must be > 0 everywhere [{unit}], got min {arr.min()!r}")
    return arr


def _weights(
    masses: ArrayLike | None,
    radii: ArrayLike | None,
    density: float | ArrayLike | Mapping[int, float] | None,
    species: NDArray[np.int64],
    n: int,
) -> NDArray[np.float64] | None:
    """Particle masses [kg]: given, or 4/3 pi r^3 rho; None when neither is given."""
    if masses is not None:
        if radii is not None or density is not None:
            raise ValueError("give either masses or radii and density, not both")
        return _positive_per_particle("masses", masses, n, "kg")
    if radii is None and density is None:
        return None
    if radii is None or density is None:
        raise ValueError("radii and density go together: give both (or masses)")
    r = _positive_per_particle("radii", radii, n, "m")
    if isinstance(density, Mapping):
        missing = sorted(set(np.unique(species).tolist()) - set(density))
        if missing:
            raise ValueError(f"density has no value for species {missing}")
        labels = np.unique(species)
        per_label = np.array(
            [v.positive_scalar(f"density[{s}]", density[s], "kg/m^3") for s in labels.tolist()]
        )
        rho = per_label[np.searchsorted(labels, species)]
    elif np.ndim(density) == 0:
        rho = np.full(n, v.positive_scalar("density", density, "kg/m^3"))
    else:
        rho = _positive_per_particle("density", density, n, "kg/m^3")
    return 4.0 / 3.0 * math.pi * r**3 * rho


def _frame_index(times: ArrayLike | None, n_frames: int) -> pd.Index:
    import pandas as pd  # see region_counts: pandas loads only when a table is asked for

    if times is None:
        return pd.RangeIndex(n_frames, name="frame")
    t = v.series_array("times", times)
    if t.size != n_frames:
        raise ValueError(f"times has {t.size} entries, expected {n_frames} (one per frame)")
    v.strictly_increasing("times", t)
    return pd.Index(t, name="time")


def _sums(
    pos: NDArray[np.float64],
    inside: NDArray[np.bool_] | None,
    index: NDArray[np.intp],
    n_species: int,
    weights: NDArray[np.float64] | None,
    drum_length: float | None,
) -> dict[str, NDArray]:
    """Per frame and species (arrays of shape (F, S)): count, mass, com_x, com_y, com_z (and
    z_resultant when ``drum_length``), of the centres where ``inside`` (all if None).

    One np.bincount per quantity over (frame, species) bins: no loop over particles or frames.
    """
    n_frames, n = pos.shape[:2]
    bins = (np.arange(n_frames)[:, None] * n_species + index[None, :]).reshape(-1)
    flat = pos.reshape(-1, 3)
    w = np.broadcast_to(np.ones(n) if weights is None else weights, (n_frames, n)).reshape(-1)
    if inside is not None:
        keep = inside.reshape(-1)
        bins, flat, w = bins[keep], flat[keep], w[keep]
    size = n_frames * n_species

    def total(values: NDArray | None = None) -> NDArray[np.float64]:
        return np.bincount(bins, weights=w if values is None else w * values, minlength=size)

    count = np.bincount(bins, minlength=size)
    mass = total()
    has = count > 0

    def mean(values: NDArray) -> NDArray[np.float64]:
        # NaN is the defined "no particle of this species here" value (no division by zero)
        return np.divide(total(values), mass, out=np.full(size, np.nan), where=has)

    out = {"count": count, "mass": mass, "com_x": mean(flat[:, 0]), "com_y": mean(flat[:, 1])}
    z = flat[:, 2]
    if drum_length is None:
        out["com_z"] = mean(z)
    else:
        length = drum_length
        phase = 2.0 * math.pi * z / length
        cos_mean, sin_mean = mean(np.cos(phase)), mean(np.sin(phase))
        resultant = np.hypot(cos_mean, sin_mean)
        # Bai & Breen (2008): the circular mean as the reference; then the mean minimum-image
        # offset from it, so that a group spanning less than L/2 gets its plain mean exactly.
        reference = np.where(has, length / (2.0 * math.pi) * np.arctan2(sin_mean, cos_mean), 0.0)
        offset = z - reference[bins]
        offset -= length * np.round(offset / length)
        com_z = reference + mean(offset)
        out["com_z"] = np.mod(com_z + 0.5 * length, length) - 0.5 * length
        out["z_resultant"] = resultant
    return {k: a.reshape(n_frames, n_species) for k, a in out.items()}


def _prepare(positions, species, masses, radii, density, drum_length):
    pos = _frames(positions)
    if pos.ndim == 2:
        pos = pos[None]
    labels, index = _species_labels(species, pos.shape[1])
    weights = _weights(masses, radii, density, np.asarray(species), pos.shape[1])
    length = None if drum_length is None else v.positive_scalar("drum_length", drum_length, "m")
    return pos, labels, index, weights, length


def _quantities(weights, length) -> list[str]:
    names = ["count"] + (["mass"] if weights is not None else []) + ["com_x", "com_y", "com_z"]
    return names + (["z_resultant"] if length is not None else [])


def region_counts(
    positions: ArrayLike,
    species: ArrayLike,
    regions: Mapping[str, Region | Mapping[str, Any]],
    *,
    masses: ArrayLike | None = None,
    radii: ArrayLike | None = None,
    density: float | ArrayLike | Mapping[int, float] | None = None,
    times: ArrayLike | None = None,
    drum_length: float | None = None,
) -> pd.DataFrame:
    """Counts, masses and centres of mass of each species in named regions, frame by frame.

    For region R, species s and frame f, over the particles i of species s whose centre x_i is
    in R (``R.contains``):

        count = #{i},   mass M = sum_i m_i,   com = sum_i m_i x_i / M,

    with m_i the masses (given, or 4/3 pi r_i^3 rho_i from radii and density); without them every
    particle weighs 1 and com is the mean centre by number. A species with no particle in R has
    count 0, mass 0 and com NaN: NaN is the defined "none there" value of com_*.

    The periodic axis: without ``drum_length`` com_z is the plain mean of the z given (right
    when the particles in R do not straddle the periodic boundary, or the positions are
    unwrapped). With ``drum_length`` L, z is periodic: the reference is the circular mean of
    Bai & Breen (2008, J. Graphics Tools 13(4), 53-60), z_ref = L/(2 pi) atan2(<sin 2 pi z/L>,
    <cos 2 pi z/L>) (mass-weighted means), and com_z = z_ref + <(z - z_ref) minimum image>,
    wrapped into [-L/2, L/2): exactly the centre of mass of a group that spans less than L/2
    along z (e.g. a Box across z = +-L/2). The quantity z_resultant = |<exp(2 pi i z/L)>| in
    [0, 1] is then added: near 0 the group is spread along the whole drum (a sector, the whole
    bed) and its com_z means nothing.

    Args:
        positions: particle centres, (N, 3) (one frame) or (F, N, 3) [m], the same N particles
            in every frame.
        species: integer label per particle, shape (N,) (0 small, 1 large; any integers).
            Booleans are refused (True is "small" in :func:`~tumbler.analysis.centroids`, but
            label 1 is "large").
        regions: name -> Region (or a dict / TOML table for :func:`region_from_dict`), at least
            one; the columns follow its order.
        masses: particle masses, shape (N,) [kg] (exclusive with radii and density).
        radii, density: radii (N,) [m] and density [kg/m^3]: one number, one per particle (N,),
            or a mapping species label -> density (the benchmark's two materials).
        times: frame times, shape (F,) [s], strictly increasing: the index (else frame numbers).
        drum_length: L [m] of the periodic axis z, for com_z (above).

    Returns:
        A wide DataFrame: one row per frame (index "time" [s] or "frame"), columns a MultiIndex
        (region, species, quantity), quantity in "count", "mass" (only with masses or
        radii + density) [kg], "com_x", "com_y", "com_z" [m] and "z_resultant" (only with
        drum_length). Species are the distinct labels of ``species``. ``df["zone 1", 0,
        "count"]`` is one series; ``df.melt(ignore_index=False)`` the long (tidy) form with
        columns region, species, quantity, value.
    """
    # pandas takes most of a second to import and only these table builders need it, so it
    # loads here rather than with `tumbler.analysis` (which every recorded run imports).
    import pandas as pd

    pos, labels, index, weights, length = _prepare(
        positions, species, masses, radii, density, drum_length
    )
    if not isinstance(regions, Mapping):
        raise TypeError(f"regions must be a mapping name -> Region, got {type(regions).__name__}")
    if not regions:
        raise ValueError("regions is empty: name at least one region")
    resolved: dict[str, Region] = {}
    for name, region in regions.items():
        if not isinstance(name, str) or not name:
            raise TypeError(f"regions: names must be non-empty strings, got {name!r}")
        if isinstance(region, Mapping):
            region = region_from_dict(region)
        if not isinstance(region, Region):
            raise TypeError(
                f"regions[{name!r}] must be a Region or a region dict, got {type(region).__name__}"
            )
        resolved[name] = region
    frame_index = _frame_index(times, pos.shape[0])
    quantities = _quantities(weights, length)
    columns: dict[tuple[str, int, str], NDArray] = {}
    for name, region in resolved.items():  # a loop over regions; particles are vectorised
        sums = _sums(pos, region.contains(pos), index, labels.size, weights, length)
        for k, label in enumerate(labels.tolist()):
            for q in quantities:
                columns[(name, label, q)] = sums[q][:, k]
    out = pd.DataFrame(columns, index=frame_index)
    out.columns = pd.MultiIndex.from_tuples(list(columns), names=["region", "species", "quantity"])
    return out


def species_centres_of_mass(
    positions: ArrayLike,
    species: ArrayLike,
    masses: ArrayLike | None = None,
    *,
    radii: ArrayLike | None = None,
    density: float | ArrayLike | Mapping[int, float] | None = None,
    times: ArrayLike | None = None,
    drum_length: float | None = None,
) -> pd.DataFrame:
    """Centre of mass of each species over the whole bed, frame by frame.

    com_s = sum_{i in s} m_i x_i / sum_{i in s} m_i (m_i = 1 without masses, radii + density).

    The periodic axis z: pass unwrapped positions (the engine's positions plus image counts
    times L) and no ``drum_length`` for the true centre of mass along z; with ``drum_length`` L
    the positions are taken as wrapped into [-L/2, L/2) and com_z is the circular mean of
    Bai & Breen (2008, J. Graphics Tools 13(4), 53-60) refined by the minimum-image mean
    (see :func:`region_counts`), with z_resultant in [0, 1]: a bed spread evenly along the drum
    has z_resultant near 0, and then no centre along z exists. com_x and com_y are plain
    (weighted) means either way.

    Args:
        positions: (N, 3) or (F, N, 3) [m].
        species: integer label per particle, shape (N,).
        masses: shape (N,) [kg]; or ``radii`` (N,) [m] with ``density`` [kg/m^3] (a number,
            (N,) or a mapping label -> density).
        times: frame times (F,) [s] for the index (else frame numbers).
        drum_length: L [m], to treat z as periodic.

    Returns:
        DataFrame, one row per frame; columns a MultiIndex (species, quantity), quantity in
        "count", "mass" [kg] (with masses), "com_x", "com_y", "com_z" [m], "z_resultant" (with
        drum_length).
    """
    import pandas as pd  # loaded on first use: see region_counts

    pos, labels, index, weights, length = _prepare(
        positions, species, masses, radii, density, drum_length
    )
    frame_index = _frame_index(times, pos.shape[0])
    sums = _sums(pos, None, index, labels.size, weights, length)
    columns = {
        (label, q): sums[q][:, k]
        for k, label in enumerate(labels.tolist())
        for q in _quantities(weights, length)
    }
    out = pd.DataFrame(columns, index=frame_index)
    out.columns = pd.MultiIndex.from_tuples(list(columns), names=["species", "quantity"])
    return out


# ----------------------------------------------------------------------------- the benchmark

#: The rotation from the community drum benchmark's frame (drum axis y, up z) to tumbler's, its
#: rows x', y', z' in the benchmark's coordinates: ``tumbler.setup.coordinates.frame_rotation(
#: "y", "z")`` (a test checks that they agree; the analysis layer imports no set-up).
DOSTA_FRAME = ((-1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 1.0, 0.0))


def dosta_zones(frame: ArrayLike = DOSTA_FRAME) -> dict[str, Region]:
    """The two zones of the community drum benchmark (Dosta et al. 2024, Comput. Phys. Commun.
    296, 109066, case 2), zone 1 (x > 0 and z > 0) and zone 2 (x < 0 and z < 0) of its frame,
    in tumbler's: each half-space's normal n turned into R n by ``frame``, the 3x3 rotation R
    from the benchmark's coordinates to tumbler's (default :data:`DOSTA_FRAME`, the frame its
    bed is read in with ``axis="y", up="z"``: zone 1 is x' < 0 and y' > 0, zone 2 x' > 0 and
    y' < 0). The planes are strict, as the benchmark's inequalities: a centre on x = 0 or z = 0
    is in neither zone.

    Returns:
        {"zone_1": Intersection(...), "zone_2": Intersection(...)}; ``.to_dict()`` of each is
        the table a config's ``[regions.zone_1]`` takes.
    """
    r = v.as_float_array("frame", frame)  # type: ignore[arg-type]
    if r.shape != (3, 3) or not np.allclose(r @ r.T, np.eye(3), atol=1e-12):
        raise ValueError(f"frame must be a 3x3 rotation matrix (R R^T = 1), got {r.tolist()}")

    def half(n: tuple[float, float, float]) -> HalfSpace:
        turned = r @ np.asarray(n, dtype=float)
        turned[np.abs(turned) < 1e-15] = 0.0  # exact zeros: a clean table
        return HalfSpace(tuple(float(c) for c in turned), 0.0)

    return {
        "zone_1": Intersection(half((1.0, 0.0, 0.0)), half((0.0, 0.0, 1.0))),
        "zone_2": Intersection(half((-1.0, 0.0, 0.0)), half((0.0, 0.0, -1.0))),
    }


# ----------------------------------------------------------------------------- recorded tables


def region_table(
    times: ArrayLike,
    counts: ArrayLike,
    regions: list[str],
    labels: list[str],
    centres: ArrayLike | None = None,
) -> pd.DataFrame:
    """The flat table of a run's region observables: one row per sample, the columns ``t_s``
    (time [s]), then ``count_<region>_<label>`` per region and label (regions outer), then
    ``com_x_<label>_m``, ``com_y_<label>_m``, ``com_z_<label>_m`` per label [m].

    Args:
        times: (M,) sample times [s].
        counts: (M, R, K) beads per sample, region and label (the ``region_counts``
            observable of :class:`tumbler.recording.RegionCounts`).
        regions: the R region names. labels: the K label names (materials or species).
        centres: (M, K, 3) centres of mass [m] (the ``centre_of_mass`` observable), or None.
    """
    import pandas as pd  # loaded on first use: see region_counts

    t = v.series_array("times", times)
    c = np.asarray(counts)
    m = t.size
    if c.shape != (m, len(regions), len(labels)):
        raise ValueError(
            f"counts must have shape (samples, regions, labels) = "
            f"{(m, len(regions), len(labels))}, got {c.shape}"
        )
    columns: dict[str, NDArray] = {"t_s": t}
    for i, region in enumerate(regions):
        for k, label in enumerate(labels):
            columns[f"count_{region}_{label}"] = c[:, i, k]
    if centres is not None:
        x = np.asarray(centres, dtype=float)
        if x.shape != (m, len(labels), 3):
            raise ValueError(
                f"centres must have shape (samples, labels, 3) = "
                f"{(m, len(labels), 3)}, got {x.shape}"
            )
        for k, label in enumerate(labels):
            for a, axis in enumerate("xyz"):
                columns[f"com_{axis}_{label}_m"] = x[:, k, a]
    return pd.DataFrame(columns)
