"""Granular mixtures: which species, in which volume proportions, with which bead sizes.
Units: SI (m, kg/m^3).

A species' beads have one radius (the paper's mixtures) or radii drawn from a
:class:`SizeDistribution`: uniform, normal or log-normal between cut-offs, or a list of radii.
A mixture's volume shares are then shares of the expected bead volume: a species of N beads
takes N E[4/3 pi r^3] of it on average.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from tumbler import validation as check

SMALL = 0  #: species label of the small beads of a binary mixture
LARGE = 1  #: species label of the large beads of a binary mixture

#: The kinds of :class:`SizeDistribution` and the parameters each takes (in this order).
DISTRIBUTIONS: dict[str, tuple[str, ...]] = {
    "fixed": ("radius",),
    "uniform": ("r_min", "r_max"),
    "normal": ("mean", "std", "r_min", "r_max"),
    "lognormal": ("median", "sigma", "r_min", "r_max"),
    "list": ("radii",),
}

#: The least probability the cut-offs may keep of an untruncated normal or log-normal: below it
#: the cut-offs sit in a far tail, which is a mistake (a radius in the wrong unit) far more often
#: than an intent, and the truncated distribution is then a numerical artefact.
MIN_TRUNCATED_MASS = 1e-9

_SQRT2 = math.sqrt(2.0)
#: Every parameter of any kind (the fields of SizeDistribution after ``kind``).
_PARAMETERS = ("radius", "mean", "std", "median", "sigma", "r_min", "r_max", "radii")


def _positive(name: str, value: object) -> float:
    return check.real(name, value, 0.0)


def _cdf_difference(lo: float, hi: float) -> float:
    """Phi(hi) - Phi(lo) of the standard normal, lo <= hi, accurate in either tail (the
    difference of the upper tails when both bounds are above 0, of the lower ones otherwise)."""
    if lo >= 0.0:
        return 0.5 * (math.erfc(lo / _SQRT2) - math.erfc(hi / _SQRT2))
    return 0.5 * (math.erfc(-hi / _SQRT2) - math.erfc(-lo / _SQRT2))


def _pdf(x: float) -> float:
    """phi(x) of the standard normal (0 at +-inf)."""
    return math.exp(-0.5 * x * x) / math.sqrt(2.0 * math.pi)


@dataclass(frozen=True)
class SizeDistribution:
    """The distribution of the bead radii of one species [m].

    Build one with the class methods (:meth:`fixed`, :meth:`uniform`, :meth:`normal`,
    :meth:`lognormal`, :meth:`from_list`) or from a config's table (:meth:`from_dict`). Every
    kind but "fixed" and "list" is confined to [r_min, r_max] (0 < r_min < r_max): the
    normal and the log-normal are truncated there, that is, conditioned on r_min <= r <= r_max
    (Johnson, Kotz & Balakrishnan 1994, Continuous Univariate Distributions vol. 1, Wiley,
    sections 13.10 and 14.6), so that no bead is smaller than r_min (the time step follows the
    smallest bead) or larger than r_max (the placement's margins).

    Kinds (``kind``) and their parameters:

    - "fixed": ``radius``; every bead has it (a species of the paper's mixtures).
    - "uniform": ``r_min``, ``r_max``; r uniform in [r_min, r_max].
    - "normal": ``mean``, ``std``: the mean mu and standard deviation s > 0 of the normal
      *before* truncation; the truncated mean is mu only for cut-offs symmetric about mu (see
      :attr:`mean_radius`).
    - "lognormal": ``median`` = exp(mu) and ``sigma`` = s > 0, the standard deviation of ln r,
      of the log-normal before truncation (its untruncated mean is median exp(s^2 / 2)); ln r
      is a normal truncated to [ln r_min, ln r_max].
    - "list": ``radii``, a non-empty list of radii > 0; each bead draws one of them at random,
      with replacement and equal probability (repeat an entry to weight it). The list is a
      distribution, not a set of beads: a fill's bead count comes from the volume shares.

    Moments are exact (closed forms; :meth:`moment`). Sampling is by the inverse CDF of the
    truncated distribution (``scipy.stats.truncnorm.ppf`` of uniform numbers), one vectorised
    draw, so that a generator in a given state always gives the same radii.
    """

    kind: str = "fixed"
    radius: float | None = None
    mean: float | None = None
    std: float | None = None
    median: float | None = None
    sigma: float | None = None
    r_min: float | None = None
    r_max: float | None = None
    radii: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        kind = check.choice("kind", self.kind, tuple(DISTRIBUTIONS))
        wanted = DISTRIBUTIONS[kind]
        given = {k: getattr(self, k) for k in _PARAMETERS if getattr(self, k) is not None}
        for key in given:
            if key not in wanted:
                raise ValueError(
                    f"{key} is not a parameter of a {kind!r} distribution (its "
                    f"parameters: {', '.join(wanted)})"
                )
        for key in wanted:
            if key not in given:
                raise ValueError(
                    f"{key} is missing: a {kind!r} distribution needs {', '.join(wanted)}"
                )
        if kind == "list":
            radii = self.radii
            if isinstance(radii, (str, bytes, Mapping)) or not isinstance(
                radii, (Sequence, np.ndarray)
            ):
                raise TypeError(f"radii must be a list of radii [m], got {radii!r}")
            if len(radii) == 0:
                raise ValueError("radii must hold at least one radius [m], got an empty list")
            values = tuple(_positive(f"radii[{i}]", r) for i, r in enumerate(radii))
            object.__setattr__(self, "radii", values)
            return
        for key in wanted:
            # A normal's mean may lie anywhere (its cut-offs keep every radius > 0).
            low = None if key == "mean" else 0.0
            unit = "" if key == "sigma" else "m"  # sigma is that of ln r: dimensionless
            object.__setattr__(self, key, check.real(key, given[key], low, unit=unit))
        if kind == "fixed":
            return
        if self.r_min >= self.r_max:
            raise ValueError(f"r_min = {self.r_min!r} m must be < r_max = {self.r_max!r} m")
        if kind in ("normal", "lognormal"):
            lo, hi = self._standard_bounds()
            mass = _cdf_difference(lo, hi)
            if not mass >= MIN_TRUNCATED_MASS:
                centre = "mean" if kind == "normal" else "median"
                raise ValueError(
                    f"r_min, r_max = [{self.r_min!r}, {self.r_max!r}] m keep a probability of "
                    f"{mass:.1e} of the untruncated {kind} distribution (at least "
                    f"{MIN_TRUNCATED_MASS:.0e}): put the cut-offs around its {centre}"
                )

    # ------------------------------------------------------------------ constructors
    @classmethod
    def fixed(cls, radius: float) -> SizeDistribution:
        """Every bead of radius ``radius`` [m]."""
        return cls("fixed", radius=radius)

    @classmethod
    def uniform(cls, r_min: float, r_max: float) -> SizeDistribution:
        """r uniform in [r_min, r_max] [m]."""
        return cls("uniform", r_min=r_min, r_max=r_max)

    @classmethod
    def normal(cls, mean: float, std: float, r_min: float, r_max: float) -> SizeDistribution:
        """The normal N(mean, std^2) [m] truncated to [r_min, r_max] [m]."""
        return cls("normal", mean=mean, std=std, r_min=r_min, r_max=r_max)

    @classmethod
    def lognormal(cls, median: float, sigma: float, r_min: float, r_max: float) -> SizeDistribution:
        """ln r normal with mean ln(median) and standard deviation ``sigma`` (dimensionless),
        truncated to r in [r_min, r_max] [m]."""
        return cls("lognormal", median=median, sigma=sigma, r_min=r_min, r_max=r_max)

    @classmethod
    def from_list(cls, radii: Sequence[float]) -> SizeDistribution:
        """One of ``radii`` [m] per bead, drawn with replacement, each equally likely."""
        return cls("list", radii=tuple(radii) if isinstance(radii, np.ndarray) else radii)

    @classmethod
    def from_dict(cls, data: Mapping[str, object], name: str = "distribution") -> SizeDistribution:
        """A distribution from a table such as a config's ``{kind = "lognormal", median = 1e-3,
        sigma = 0.1, r_min = 0.8e-3, r_max = 1.2e-3}`` (the inverse of :meth:`to_dict`).
        ValueError or TypeError naming ``name.key`` for an unknown key or a bad value."""
        if not isinstance(data, Mapping):
            raise TypeError(
                f'{name} must be a table such as {{kind = "uniform", r_min = '
                f"0.9e-3, r_max = 1.1e-3}}, got {data!r}"
            )
        if "kind" not in data:
            raise ValueError(
                f"{name}.kind is missing: one of {', '.join(map(repr, DISTRIBUTIONS))}"
            )
        unknown = sorted(set(data) - {"kind", *_PARAMETERS})
        values = dict(data)
        try:
            if unknown:
                kind = check.choice("kind", data["kind"], tuple(DISTRIBUTIONS))
                raise ValueError(
                    f"{unknown[0]} is not a parameter of a {kind!r} distribution "
                    f"(its parameters: {', '.join(DISTRIBUTIONS[kind])})"
                )
            return cls(**values)
        except (ValueError, TypeError) as err:
            raise type(err)(f"{name}.{err}") from None

    def to_dict(self) -> dict[str, object]:
        """The kind and its parameters, as a config writes them (``radii`` as a list)."""
        out: dict[str, object] = {"kind": self.kind}
        for key in DISTRIBUTIONS[self.kind]:
            value = getattr(self, key)
            out[key] = list(value) if key == "radii" else value
        return out

    def __repr__(self) -> str:
        params = self.to_dict()
        del params["kind"]
        if self.kind == "list" and len(self.radii) > 6:  # a long list: its size, not its entries
            params["radii"] = f"<{len(self.radii)} radii>"
        name = "from_list" if self.kind == "list" else self.kind
        args = ", ".join(
            f"{k}={v!r}" if not isinstance(v, str) else f"{k}={v}" for k, v in params.items()
        )
        return f"SizeDistribution.{name}({args})"

    # ------------------------------------------------------------------ properties
    def _standard_bounds(self) -> tuple[float, float]:
        """The cut-offs in units of the standard normal that the kind truncates: (r - mu) / s
        for the normal, (ln r - ln median) / sigma for the log-normal."""
        if self.kind == "normal":
            return (self.r_min - self.mean) / self.std, (self.r_max - self.mean) / self.std
        mu = math.log(self.median)
        return (math.log(self.r_min) - mu) / self.sigma, (math.log(self.r_max) - mu) / self.sigma

    def _standard_moments(self, k: int) -> list[float]:
        """E[X^j], j = 0..k, of the standard normal X truncated to the kind's bounds [a, b]:
        m_0 = 1, m_1 = (phi(a) - phi(b)) / Z, m_j = (j - 1) m_{j-2} + (a^{j-1} phi(a) -
        b^{j-1} phi(b)) / Z with Z = Phi(b) - Phi(a) (Johnson, Kotz & Balakrishnan 1994,
        section 13.10)."""
        a, b = self._standard_bounds()
        z = _cdf_difference(a, b)
        pa, pb = _pdf(a), _pdf(b)
        m = [1.0, (pa - pb) / z]
        for j in range(2, k + 1):
            m.append((j - 1) * m[j - 2] + (a ** (j - 1) * pa - b ** (j - 1) * pb) / z)
        return m[: k + 1]

    def moment(self, k: int) -> float:
        """The raw moment E[r^k] [m^k] of the (truncated) distribution, exact:

        - uniform: (r_max^(k+1) - r_min^(k+1)) / ((k + 1) (r_max - r_min));
        - normal: sum_j C(k, j) mu^(k-j) s^j m_j with the truncated standard moments m_j
          (see ``_standard_moments``);
        - log-normal: median^k exp(k^2 s^2 / 2) [Phi(b - k s) - Phi(a - k s)] / [Phi(b) - Phi(a)],
          a, b = ln(r_min / median) / s, ln(r_max / median) / s (the moment generating function
          of the truncated normal ln r);
        - list: the mean of radii^k; fixed: radius^k.
        """
        k = check.integer("k", k, 0)
        if self.kind == "fixed":
            return self.radius**k
        if self.kind == "list":
            return float(np.mean(np.asarray(self.radii) ** k))
        if self.kind == "uniform":
            lo, hi = self.r_min, self.r_max
            return (hi ** (k + 1) - lo ** (k + 1)) / ((k + 1) * (hi - lo))
        if self.kind == "normal":
            m = self._standard_moments(k)
            return float(
                sum(
                    math.comb(k, j) * self.mean ** (k - j) * self.std**j * m[j]
                    for j in range(k + 1)
                )
            )
        a, b = self._standard_bounds()
        s = self.sigma
        return (
            self.median**k
            * math.exp(0.5 * (k * s) ** 2)
            * _cdf_difference(a - k * s, b - k * s)
            / _cdf_difference(a, b)
        )

    @property
    def mean_radius(self) -> float:
        """E[r] [m] of the (truncated) distribution."""
        return self.radius if self.kind == "fixed" else self.moment(1)

    @property
    def variance(self) -> float:
        """Var[r] [m^2] of the (truncated) distribution (0 for "fixed"; for the normal
        s^2 (m_2 - m_1^2) with the truncated standard moments, free of the cancellation of
        E[r^2] - E[r]^2 when s << mu)."""
        if self.kind == "fixed":
            return 0.0
        if self.kind == "list":
            return float(np.var(np.asarray(self.radii)))
        if self.kind == "uniform":
            return (self.r_max - self.r_min) ** 2 / 12.0
        if self.kind == "normal":
            m = self._standard_moments(2)
            return self.std**2 * max(m[2] - m[1] ** 2, 0.0)
        return max(self.moment(2) - self.moment(1) ** 2, 0.0)

    @property
    def mean_volume(self) -> float:
        """E[4/3 pi r^3] [m^3], the mean volume of one bead (turns a volume share into a count)."""
        if self.kind == "fixed":  # the expression a one-radius species always used: same bits
            return 4.0 / 3.0 * math.pi * self.radius**3
        return 4.0 / 3.0 * math.pi * self.moment(3)

    @property
    def min_radius(self) -> float:
        """The smallest radius a bead can have [m]."""
        if self.kind == "fixed":
            return self.radius
        return min(self.radii) if self.kind == "list" else self.r_min

    @property
    def max_radius(self) -> float:
        """The largest radius a bead can have [m] (the placement's margins)."""
        if self.kind == "fixed":
            return self.radius
        return max(self.radii) if self.kind == "list" else self.r_max

    # ------------------------------------------------------------------ sampling
    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` radii [m], (n,) float64, drawn with ``rng``. "fixed" draws nothing (so that a
        one-radius mixture leaves the generator as it was); "uniform" one ``rng.uniform`` call;
        "list" one ``rng.integers`` call; "normal" and "log-normal" one ``rng.random`` call
        mapped through the inverse CDF of the truncated normal (``scipy.stats.truncnorm.ppf``;
        exp of it for the log-normal), clipped to [r_min, r_max] against the last bit of
        rounding."""
        n = check.integer("n", n, 0)
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        if self.kind == "fixed":
            return np.full(n, self.radius)
        if self.kind == "list":
            return np.asarray(self.radii, dtype=float)[rng.integers(0, len(self.radii), n)]
        if self.kind == "uniform":
            return rng.uniform(self.r_min, self.r_max, n)
        from scipy.stats import truncnorm  # on first use: slow to import

        a, b = self._standard_bounds()
        x = truncnorm.ppf(rng.random(n), a, b)
        if self.kind == "normal":
            r = self.mean + self.std * x
        else:
            r = self.median * np.exp(self.sigma * x)
        return np.clip(r, self.r_min, self.r_max)


@dataclass(frozen=True)
class Species:
    """One kind of bead.

    Args:
        radius: bead radius [m], > 0; with a ``distribution``, its mean radius E[r] (leave it
            out: it is set from the distribution).
        density: material density [kg/m^3], > 0.
        label: integer species label stored in the engine (``Simulation.species``).
        name: a human-readable name ("small", "large").
        distribution: the radii of the beads (:class:`SizeDistribution`); None: every bead has
            ``radius`` (``SizeDistribution.fixed(radius)``, which it then is).
        material: the beads' material id, an index into the pair table's particle materials
            (``Simulation.materials``; docs/model.md, "Materials and the pair table"); 0, the
            one material, without a table.
    """

    radius: float | None = None
    density: float = 2500.0
    label: int = 0
    name: str = ""
    distribution: SizeDistribution | None = None
    material: int = 0

    def __post_init__(self) -> None:
        dist = self.distribution
        if dist is None:
            if self.radius is None:
                raise TypeError("Species needs a radius [m] or a distribution")
            radius = _positive("radius", self.radius)
            dist = SizeDistribution.fixed(radius)
        else:
            if not isinstance(dist, SizeDistribution):
                raise TypeError(
                    f"distribution must be a tumbler.setup.SizeDistribution, got "
                    f"{type(dist).__name__}"
                )
            radius = dist.mean_radius
            # A radius given as well must be that mean (dataclasses.replace passes both).
            if self.radius is not None and _positive("radius", self.radius) != radius:
                raise ValueError(
                    f"radius = {self.radius!r} m is not the distribution's mean "
                    f"radius {radius!r} m: give the distribution alone"
                )
        object.__setattr__(self, "radius", radius)
        object.__setattr__(self, "distribution", dist)
        object.__setattr__(self, "density", _positive("density", self.density))
        check.integer("label", self.label)
        check.integer("material", self.material, 0)

    @property
    def volume(self) -> float:
        """Mean volume of one bead, E[4/3 pi r^3] [m^3] (the volume of each for one radius)."""
        return self.distribution.mean_volume

    @property
    def min_radius(self) -> float:
        """The smallest radius a bead can have [m]."""
        return self.distribution.min_radius

    @property
    def max_radius(self) -> float:
        """The largest radius a bead can have [m]."""
        return self.distribution.max_radius

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Radii [m] of ``n`` beads, (n,), drawn with ``rng`` (:meth:`SizeDistribution.sample`)."""
        return self.distribution.sample(n, rng)


def _size(name: str, value: float | SizeDistribution) -> SizeDistribution:
    """A radius [m] or a distribution, as a distribution."""
    if isinstance(value, SizeDistribution):
        return value
    return SizeDistribution.fixed(_positive(name, value))


@dataclass(frozen=True)
class Mixture:
    """Several species and the share of the total bead volume each takes.

    With size distributions the shares are of the expected volume: N_k beads of species k take
    N_k E[4/3 pi r^3]_k (:attr:`Species.volume`); the radii a fill draws give that on average.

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
        r_small: float | SizeDistribution = 1.0e-3,
        r_large: float | SizeDistribution = 1.5e-3,
        small_fraction: float = 0.5,
        density: float = 2500.0,
    ) -> Mixture:
        """Small (label 0) and large (label 1) beads of one material.

        "Small" and "large" are species: with size distributions the small species is the one
        of the smaller mean radius E[r], and its beads are the ones the order parameter q counts
        (``tumbler.recording.small_species``: label 0), whatever their radii; where the two
        distributions overlap, q measures the segregation of the species, not of the sizes.

        Args:
            r_small, r_large: radii [m], or :class:`SizeDistribution` objects; the mean radius
                of the small species <= that of the large one.
            small_fraction: volume concentration of the small beads, phi_s in [0, 1].
            density: [kg/m^3].
        """
        small = _size("r_small", r_small)
        large = _size("r_large", r_large)
        if small.mean_radius > large.mean_radius:
            what = "" if small.kind == large.kind == "fixed" else "the mean radius of "
            raise ValueError(
                f"{what}r_small = {small.mean_radius} m must be <= {what}r_large "
                f"= {large.mean_radius} m"
            )
        if isinstance(small_fraction, bool) or not (0.0 <= float(small_fraction) <= 1.0):
            raise ValueError(f"small_fraction must be in [0, 1], got {small_fraction!r}")
        phi = float(small_fraction)
        return cls(
            (
                Species(None, density, SMALL, "small", distribution=small),
                Species(None, density, LARGE, "large", distribution=large),
            ),
            (phi, 1.0 - phi),
        )

    @classmethod
    def monodisperse(cls, radius: float, density: float = 2500.0) -> Mixture:
        """One species, label 0."""
        return cls((Species(radius, density, 0, "beads"),), (1.0,))

    @property
    def max_radius(self) -> float:
        """The largest radius a bead can have [m]."""
        return max(s.max_radius for s in self.species)

    @property
    def min_radius(self) -> float:
        """The smallest radius a bead can have [m] (the time step follows the smallest bead)."""
        return min(s.min_radius for s in self.species)

    @property
    def polydisperse(self) -> bool:
        """Whether some species has a size distribution (not one radius)."""
        return any(s.distribution.kind != "fixed" for s in self.species)

    def counts_for_volume(self, bead_volume: float) -> np.ndarray:
        """Number of beads of each species, (n_species,) int, whose volumes add to ``bead_volume``
        [m^3] in the mixture's proportions (rounded to whole beads; with size distributions, on
        average: N_k = round(phi_k V / E[4/3 pi r^3]_k))."""
        return np.array(
            [
                round(v * bead_volume / s.volume)
                for s, v in zip(self.species, self.volume_fractions, strict=True)
            ],
            dtype=np.int64,
        )

    def volume_of(self, counts: Sequence[int]) -> float:
        """Total bead volume [m^3] of ``counts`` beads per species (expected, with size
        distributions: sum_k N_k E[4/3 pi r^3]_k)."""
        return float(sum(int(n) * s.volume for n, s in zip(counts, self.species, strict=True)))
