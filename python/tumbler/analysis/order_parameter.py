"""The radial-segregation order parameter q and the per-shell profiles (paper section 3.2).

The drum cross-section is cut into ``n`` concentric shells of thickness Delta = R / n counted from
the axis. With N_s,i the small-particle centres in shell i and A_i the area of shell i below the
fitted free surface,

    rho_i = N_s,i / (A_i L),        q = sum_i A_i max(rho_i - rho_0, 0) / q_ideal,

where rho_0 is the mean number density of the small beads and q_ideal the same sum for the
ideally segregated bed at the same shell resolution: the small species fills the innermost
fraction phi_s of the bed area at density rho_0 / phi_s. The drum length L cancels, so it is
not an argument; every sum is computed as a particle count, ``sum_i max(N_s,i - rho_0 A_i L,
0)``, so that shells with A_i = 0 need no division.

Which area rho_0 is the mean over (``reference``):

- ``"bed"`` (default): the bed area the shells are clipped to, A_bed = sum_i A_i, so
  rho_0 = N_s / (A_bed L). The expected counts rho_0 A_i then add up to N_s, and a random
  bed gives q near 0 (the positive part of the counting noise only) however the bed dilates.
- ``"filling_fraction"``: the paper's formula read literally, rho_0 = N_s / (f pi R^2 L) with
  the filling fraction f, and A_s = phi_s f pi R^2. It agrees with ``"bed"`` only when the area
  below the fitted surface is f pi R^2. In DEM runs it is not: the fitted line lies on the
  top beads, about a bead radius above the bed's mean level, and a flowing bed dilates, so
  A_bed / (f pi R^2) is 1.04 at rest and 1.06-1.11 in flow at the headline case, softer and
  longer drums more. Every expected count is then too high by that factor, which lowers q by
  about 0.1 at q ~ 0.5 and makes it depend on the stiffness and on the drum length through
  the dilation (docs/analysis.md, docs/reproduction.md).

A random mixture does not give q = 0: q sums the positive part of every shell's excess, so the
counting noise of the N_s,i adds up. :func:`random_mixture_q` (``OrderParameter.random_q``) is
the expected q of the same bed with its species assigned to its beads at random, computed
exactly: given the n_i bead centres of shell i, N_s,i is hypergeometric (N_s of the N beads are
small), and the expectation of a sum is the sum of the shells' expectations. It is the floor q
cannot be told from. It has two parts: the counting noise, which falls as 1 / sqrt(N_s), and
the bed's geometry, which does not: bead centres are not spread over the bed area as rho_0 A_i
assumes (none within a radius of the wall, a dense layer at one radius from it), so shells
denser in centres than the mean hold an excess of small beads even in a random mixture. For it
to describe a random mixture, compute it on a frame whose bead positions do not depend on the
species (a mixed start): in a segregated bed of unequal beads the small ones pack more centres
per area in the core, and the floor of that frame overstates a random mixture's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq
from scipy.stats import hypergeom

from tumbler.analysis import _validation as v
from tumbler.analysis.free_surface import FreeSurface, free_surface

#: Concentric shells of the order parameter: the paper's choice (a shell is about one large
#: bead wide in its drum). The default of every q in the package.
N_SHELLS = 11

#: What the mean density rho_0 of q is taken over (see the module docstring).
REFERENCES = ("bed", "filling_fraction")

__all__ = [
    "REFERENCES",
    "OrderParameter",
    "ShellProfiles",
    "order_parameter",
    "random_mixture_q",
    "shell_profiles",
]


def _shell_index(
    pos: NDArray[np.float64], rad: NDArray[np.float64], drum_radius: float, n_shells: int
) -> NDArray[np.intp]:
    """Shell index 0..n-1 of each centre; refuses centres clearly outside the drum."""
    rho = np.hypot(pos[:, 0], pos[:, 1])
    worst = float(rho.max())
    if worst > drum_radius + float(rad.max()):
        raise ValueError(
            f"positions: a particle centre lies {worst!r} m from the axis, outside the drum of "
            f"drum_radius {drum_radius!r} m (positions must be in metres, axis at x = y = 0)"
        )
    idx = np.floor(rho / (drum_radius / n_shells)).astype(np.intp)
    return np.minimum(idx, n_shells - 1)


def _surface_arg(
    surface: FreeSurface | None,
    pos: NDArray[np.float64],
    rad: NDArray[np.float64],
    drum_radius: float,
) -> FreeSurface:
    if surface is None:
        return free_surface(pos, rad, drum_radius)
    if not isinstance(surface, FreeSurface):
        raise TypeError(f"surface must be a FreeSurface or None, got {type(surface).__name__}")
    if not math.isclose(surface.drum_radius, drum_radius, rel_tol=1e-9):
        raise ValueError(
            f"surface was built for drum_radius {surface.drum_radius!r} m, not {drum_radius!r} m"
        )
    return surface


class OrderParameter:
    """Compute object for the order parameter q (freud style: ``compute`` returns ``self``).

    Example::

        op = OrderParameter(n_shells=11).compute(positions, radii, 0.035)
        op.q, op.shell_areas, op.ideal_counts

    Args:
        n_shells: number of concentric shells n (the paper's choice: 11, Delta ~ one large bead
            diameter for D = 7 cm).
        reference: the area rho_0 is the mean density over: ``"bed"`` (default, the area
            below the free surface) or ``"filling_fraction"`` (f pi R^2, the paper's formula
            read literally); see the module docstring.
    """

    def __init__(self, n_shells: int = N_SHELLS, reference: str = "bed") -> None:
        self._n = v.int_at_least("n_shells", n_shells, 1)
        if reference not in REFERENCES:
            raise ValueError(f"reference must be one of {REFERENCES}, got {reference!r}")
        self._reference = reference
        self._done = False

    @property
    def reference(self) -> str:
        """What rho_0 is the mean density over: "bed" or "filling_fraction"."""
        return self._reference

    @property
    def n_shells(self) -> int:
        """Number of shells n."""
        return self._n

    def compute(
        self,
        positions: ArrayLike,
        radii: ArrayLike,
        drum_radius: float,
        filling_fraction: float | None = None,
        small: ArrayLike | None = None,
        *,
        surface: FreeSurface | None = None,
        small_fraction: float | None = None,
    ) -> OrderParameter:
        """Compute q for one frame.

        Args:
            positions: particle centres, shape (N, 3) [m], drum axis along z through x = y = 0.
            radii: particle radii, shape (N,) [m].
            drum_radius: drum radius R = D / 2 [m].
            filling_fraction: f in (0, 1), as defined in docs/analysis.md (occupied volume / drum
                volume); needed with ``reference="filling_fraction"`` only (with ``"bed"`` the
                bed's own area takes the place of f pi R^2, and f is not used).
            small: boolean mask (N,) of the small species; default: the beads with the smaller
                radius (below the midpoint of the smallest and the largest radius).
            surface: the free surface to use; default: fitted to this frame with
                :func:`free_surface`. Pass one (e.g. time-averaged) to reuse it.
            small_fraction: volume concentration phi_s of the small species in (0, 1); default:
                measured, sum of small sphere volumes / sum of all sphere volumes.

        Returns:
            ``self``, with the results as properties.
        """
        pos = v.positions_array("positions", positions)
        rad = v.vector_array("radii", radii, pos.shape[0], positive=True)
        radius = v.positive_scalar("drum_radius", drum_radius, "m")
        f = None
        if self._reference == "filling_fraction":
            if filling_fraction is None:
                raise ValueError('reference="filling_fraction" needs the filling_fraction')
            f = v.open_fraction("filling_fraction", filling_fraction)
        elif filling_fraction is not None:
            v.open_fraction("filling_fraction", filling_fraction)  # checked, not used
        mask = v.species_mask(small, rad)
        if small_fraction is None:
            vol = rad**3
            phi_s = float(vol[mask].sum() / vol.sum())
        else:
            phi_s = v.open_fraction("small_fraction", small_fraction)
        n = self._n
        idx = _shell_index(pos, rad, radius, n)
        surf = _surface_arg(surface, pos, rad, radius)
        counts = np.bincount(idx[mask], minlength=n).astype(np.float64)
        edges = np.linspace(0.0, radius, n + 1)
        n_small = float(mask.sum())
        area_fn = surf.area_below
        below = area_fn(edges)
        areas = np.diff(below)
        bed = f * math.pi * radius**2 if self._reference == "filling_fraction" else below[-1]
        if not bed > 0:
            raise ValueError("order parameter undefined: no bed area below the free surface")
        rho0_area = n_small / bed  # rho_0 L: small centres per m^2 of cross-section
        excess = float(np.maximum(counts - rho0_area * areas, 0.0).sum())

        # Ideally segregated bed: small beads fill the bed inside r_s, area A_s = phi_s A_bed.
        a_s = phi_s * bed
        if below[-1] < a_s * (1.0 - 1e-12):
            raise ValueError(
                f"filling_fraction {f!r}: the small species alone would need {a_s!r} m^2, more "
                f"than the {below[-1]!r} m^2 below the free surface (f_surface = "
                f"{surf.filling_fraction:.3f}); check filling_fraction or pass surface="
            )
        if below[-1] <= a_s:
            r_s = radius
        else:
            r_s = brentq(lambda r: float(area_fn(r)) - a_s, 0.0, radius, xtol=1e-15)
        core = np.diff(area_fn(np.minimum(edges, r_s)))
        ideal_counts = (rho0_area / phi_s) * core
        ideal_excess = float(np.maximum(ideal_counts - rho0_area * areas, 0.0).sum())
        if ideal_excess <= 0:
            raise ValueError(
                "order parameter undefined: the ideally segregated bed has no excess at this "
                "shell resolution (too few shells?)"
            )

        self._q = excess / ideal_excess
        self._excess, self._ideal_excess = excess, ideal_excess
        self._edges, self._areas, self._counts = edges, areas, counts
        self._ideal_counts, self._rho0, self._r_s = ideal_counts, rho0_area, r_s
        self._phi_s, self._surface, self._n_small = phi_s, surf, int(n_small)
        self._all_counts = np.bincount(idx, minlength=n)
        self._done = True
        return self

    def _get(self, name: str):
        if not self._done:
            raise AttributeError(f"OrderParameter.{name} is not available: call compute() first")
        return getattr(self, "_" + name)

    @property
    def q(self) -> float:
        """The order parameter q (0 for a random bed, 1 for the ideally segregated one)."""
        return self._get("q")

    @property
    def random_q(self) -> float:
        """The expected q of this bed with its N_s small labels given to N_s of its N beads at
        random (module docstring): the floor of q (counting noise and the bed's geometry),
        exact, no sampling."""
        all_counts = self.bead_counts
        n_total, n_small = int(all_counts.sum()), self.n_small
        expected = self.mean_density * self.shell_areas  # rho_0 A_i L
        excess = 0.0
        for n_i, mu_i in zip(all_counts, expected, strict=True):
            k = np.arange(int(n_i) + 1)
            excess += float(
                np.sum(np.maximum(k - mu_i, 0.0) * hypergeom.pmf(k, n_total, n_small, n_i))
            )
        return excess / self.ideal_excess_count

    @property
    def equal_weight_q(self) -> float:
        """q with every shell's density excess counted once, not weighted by its area:
        sum_i max(rho_i - rho_0, 0) over the same sum for the ideally segregated bed, over the
        shells with bed area (A_i > 0). The paper's sentence ("the sum over all positive
        deviations of rho_i above the mean number density rho_0, normalized with respect to
        the ideally segregated case") read literally; ``q`` weights each deviation by its
        shell's area, i.e. counts excess beads (docs/analysis.md, "Order parameter"). The inner
        shells, small and few in beads, count as much as the outer ones, so it is noisier, and
        a shell cut to a sliver by the free surface can dominate it."""
        areas = self.shell_areas
        inside = areas > 0
        rho0 = self.mean_density
        excess = np.maximum(self.small_counts[inside] / areas[inside] - rho0, 0.0).sum()
        ideal = np.maximum(self.ideal_counts[inside] / areas[inside] - rho0, 0.0).sum()
        return float(excess / ideal)

    @property
    def excess_count(self) -> float:
        """sum_i max(N_s,i - rho_0 A_i L, 0): the numerator of q times L (a particle count)."""
        return self._get("excess")

    @property
    def ideal_excess_count(self) -> float:
        """The same sum for the ideally segregated bed: q_ideal times L (a particle count)."""
        return self._get("ideal_excess")

    @property
    def shell_edges(self) -> NDArray[np.float64]:
        """Shell boundaries 0, Delta, ..., R, shape (n + 1,) [m]."""
        return self._get("edges")

    @property
    def shell_areas(self) -> NDArray[np.float64]:
        """A_i, area of each shell below the free surface, shape (n,) [m^2]."""
        return self._get("areas")

    @property
    def small_counts(self) -> NDArray[np.float64]:
        """N_s,i, small-particle centres in each shell, shape (n,)."""
        return self._get("counts")

    @property
    def bead_counts(self) -> NDArray[np.int64]:
        """n_i, bead centres of either species in each shell, shape (n,)."""
        return self._get("all_counts")

    @property
    def ideal_counts(self) -> NDArray[np.float64]:
        """Small-particle counts per shell of the ideally segregated bed, shape (n,)."""
        return self._get("ideal_counts")

    @property
    def small_density(self) -> NDArray[np.float64]:
        """rho_i L = N_s,i / A_i, shape (n,) [1/m^2]; NaN where A_i = 0."""
        areas = self.shell_areas
        out = np.full(areas.shape, np.nan)
        np.divide(self.small_counts, areas, out=out, where=areas > 0)
        return out

    @property
    def mean_density(self) -> float:
        """rho_0 L [1/m^2]: N_s / A_bed (reference "bed") or N_s / (f pi R^2)."""
        return self._get("rho0")

    @property
    def core_radius(self) -> float:
        """r_s, outer radius of the small core of the ideally segregated bed [m]."""
        return self._get("r_s")

    @property
    def small_fraction(self) -> float:
        """phi_s, volume concentration of the small species used."""
        return self._get("phi_s")

    @property
    def n_small(self) -> int:
        """N_s, number of small particles."""
        return self._get("n_small")

    @property
    def surface(self) -> FreeSurface:
        """The free surface used for A_i."""
        return self._get("surface")


def order_parameter(
    positions: ArrayLike,
    radii: ArrayLike,
    drum_radius: float,
    filling_fraction: float | None = None,
    n_shells: int = N_SHELLS,
    small: ArrayLike | None = None,
    *,
    surface: FreeSurface | None = None,
    small_fraction: float | None = None,
    reference: str = "bed",
) -> float:
    """The order parameter q of one frame; see :class:`OrderParameter` for the details.

    Args:
        positions: particle centres, shape (N, 3) [m].
        radii: particle radii, shape (N,) [m].
        drum_radius: drum radius R [m].
        filling_fraction: f in (0, 1); used with ``reference="filling_fraction"`` only.
        n_shells: number of shells n (default 11).
        small: boolean mask (N,) of the small species; default: the smaller beads.
        surface: free surface to use; default: fitted to this frame.
        small_fraction: phi_s in (0, 1); default: measured from the radii.
        reference: ``"bed"`` (default) or ``"filling_fraction"``: what rho_0 is the mean
            density over (module docstring).

    Returns:
        q (dimensionless).
    """
    return (
        OrderParameter(n_shells, reference)
        .compute(
            positions,
            radii,
            drum_radius,
            filling_fraction,
            small,
            surface=surface,
            small_fraction=small_fraction,
        )
        .q
    )


def random_mixture_q(
    positions: ArrayLike,
    radii: ArrayLike,
    drum_radius: float,
    n_shells: int = N_SHELLS,
    small: ArrayLike | None = None,
    *,
    surface: FreeSurface | None = None,
    small_fraction: float | None = None,
) -> float:
    """The expected q of this bed with its species assigned at random (``reference="bed"``):
    the floor below which q cannot be told from a random mixture (module docstring; compute it
    on a mixed frame). Only the number of small beads matters, not which they are. Arguments
    as :func:`order_parameter`.

    Example::

        floor = random_mixture_q(positions, radii, 0.035)  # 0.04-0.13 in the 8 mm drum
    """
    return (
        OrderParameter(n_shells, "bed")
        .compute(
            positions,
            radii,
            drum_radius,
            None,
            small,
            surface=surface,
            small_fraction=small_fraction,
        )
        .random_q
    )


@dataclass(frozen=True, eq=False)
class ShellProfiles:
    """Per-shell volume fractions (the paper's packing-fraction profile, its Fig. 3).

    Attributes:
        edges: shell boundaries, shape (n + 1,) [m].
        areas: A_i, shell area below the free surface, shape (n,) [m^2].
        small: volume fraction of small beads in each shell, shape (n,); NaN where A_i = 0.
        large: the same for the large beads, shape (n,).
        total: small + large, shape (n,) (~0.64 in a random close packing).
        n_small: small-particle centres per shell, shape (n,).
        n_large: large-particle centres per shell, shape (n,).
        surface: the free surface used.
    """

    edges: NDArray[np.float64]
    areas: NDArray[np.float64]
    small: NDArray[np.float64]
    large: NDArray[np.float64]
    total: NDArray[np.float64]
    n_small: NDArray[np.int64]
    n_large: NDArray[np.int64]
    surface: FreeSurface

    @property
    def centers(self) -> NDArray[np.float64]:
        """Mid-radius of each shell, shape (n,) [m]."""
        return 0.5 * (self.edges[1:] + self.edges[:-1])


def shell_profiles(
    positions: ArrayLike,
    radii: ArrayLike,
    drum_radius: float,
    length: float,
    n_shells: int = N_SHELLS,
    small: ArrayLike | None = None,
    *,
    surface: FreeSurface | None = None,
) -> ShellProfiles:
    """Volume fractions of small, large and all beads in each shell.

    A bead counts wholly in the shell that holds its centre (as for q); the volume fraction of
    shell i is sum(4/3 pi r^3) / (A_i L) with A_i the shell area below the free surface.

    Args:
        positions: particle centres, shape (N, 3) [m].
        radii: particle radii, shape (N,) [m].
        drum_radius: drum radius R [m].
        length: drum length L (the period along z) [m].
        n_shells: number of shells n (default 11).
        small: boolean mask (N,) of the small species; default: the smaller beads.
        surface: free surface to use; default: fitted to this frame.

    Returns:
        A :class:`ShellProfiles`.
    """
    pos = v.positions_array("positions", positions)
    rad = v.vector_array("radii", radii, pos.shape[0], positive=True)
    radius = v.positive_scalar("drum_radius", drum_radius, "m")
    length_ = v.positive_scalar("length", length, "m")
    n = v.int_at_least("n_shells", n_shells, 1)
    mask = v.species_mask(small, rad)
    idx = _shell_index(pos, rad, radius, n)
    surf = _surface_arg(surface, pos, rad, radius)
    vol = 4.0 / 3.0 * math.pi * rad**3
    edges = np.linspace(0.0, radius, n + 1)
    areas = np.diff(surf.area_below(edges))
    shell_volume = areas * length_
    fractions = []
    for sel in (mask, ~mask):
        v_i = np.bincount(idx[sel], weights=vol[sel], minlength=n)
        out = np.full(n, np.nan)
        np.divide(v_i, shell_volume, out=out, where=shell_volume > 0)
        fractions.append(out)
    return ShellProfiles(
        edges=edges,
        areas=areas,
        small=fractions[0],
        large=fractions[1],
        total=fractions[0] + fractions[1],
        n_small=np.bincount(idx[mask], minlength=n),
        n_large=np.bincount(idx[~mask], minlength=n),
        surface=surf,
    )
