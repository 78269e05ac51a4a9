"""Filling a drum with a mixture, settling it under gravity, and measuring the bed.

Geometry: the drum axis is z, gravity points along -y, the bed sits at the bottom of the x-y
cross-section. Units: SI (m, s, kg, J).

Placement (:func:`place`) draws random centres in a region at the bottom of the drum that is
larger than the settled bed (initial packing ``INITIAL_PACKING`` where the drum leaves room), then
removes every overlap by a geometric relaxation (overlapping pairs are pushed apart along their
normals, centres are kept inside the drum) with the radii inflated by ``GAP``: the beads start
apart and at rest, and fall onto one another when the engine runs. A species with a size
distribution (:class:`tumbler.setup.SizeDistribution`) has its radii drawn with the fill's
generator before the centres; its margins are those of its largest possible bead.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq
from scipy.spatial import cKDTree

from tumbler import validation as check
from tumbler._progress import progress_bar, set_progress
from tumbler.setup.mixtures import Mixture

ARRANGEMENTS = ("mixed", "split")
#: Expected bead volume fraction eta of a settled bed (docs/experiments.md, "Filling"): the
#: default of every fill (``fill``, ``place``, ``particle_counts``, the config's
#: ``fill.packing``, the presets).
PACKING = 0.60
MAX_PACKING = 0.74  #: the densest sphere packing: no fill may assume more
#: Defaults of :func:`settle`, also the config's ``[settle]`` defaults: the time cap [s], the
#: criterion on E_kin / E_ref, and the simulated time between checks [s].
SETTLE_MAX_TIME = 2.0
SETTLE_TOLERANCE = 1e-5
SETTLE_CHECK_INTERVAL = 0.01
INITIAL_PACKING = 0.50  #: bead volume fraction of the placement region when the drum has room
#: The most of the drum's inner volume the placement fills (0.62 before: too little for the paper's
#: 92.8 % fill at the packing its beds settle to, 0.62-0.63). Measured in the 7 cm drum with the
#: 1.0 / 1.5 mm mixture: the relaxation converges in 870 sweeps at 0.628, 3400 at 0.664 and 4400
#: at 0.671 (8 mm; 867 sweeps for 8566 beads in 25 mm at 0.628), well inside max_iterations.
MAX_INITIAL_PACKING = 0.66
GAP = 2e-3  #: relative gap left between placed beads (radii inflated by 1 + GAP)


# --------------------------------------------------------------------------- geometry
def segment_area(radius: float, height: float) -> float:
    """Area [m^2] of the part of a disc of ``radius`` [m] (centred at 0) below y = ``height``."""
    h = min(max(height, -radius), radius)
    return radius**2 * math.acos(-h / radius) + h * math.sqrt(radius**2 - h**2)


def segment_height(radius: float, area: float) -> float:
    """Height y [m] of the horizontal line below which a disc of ``radius`` has ``area``."""
    full = math.pi * radius**2
    if not 0.0 <= area <= full:
        raise ValueError(f"area {area} m^2 is not within the disc (0..{full} m^2)")
    if area == 0.0:
        return -radius
    if area == full:
        return radius
    return brentq(lambda h: segment_area(radius, h) - area, -radius, radius, xtol=1e-15)


def _split_abscissa(radius: float, height: float, share: float) -> float:
    """x_s such that the part of {x^2 + y^2 < radius^2, y < height} at x < x_s is ``share``
    of its area."""
    if share <= 0.0:
        return -radius
    if share >= 1.0:
        return radius
    x = np.linspace(-radius, radius, 4001)
    chord_top = np.minimum(height, np.sqrt(radius**2 - x**2))
    width = np.clip(chord_top + np.sqrt(radius**2 - x**2), 0.0, None)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (width[1:] + width[:-1]) * np.diff(x))])
    return float(np.interp(share * cum[-1], cum, x))


# --------------------------------------------------------------------------- placement
@dataclass
class Placement:
    """Particles placed by :func:`place`, ready for ``Simulation.add_particles``.

    Attributes:
        positions: (N, 3) centres [m].
        radii: (N,) [m].
        species: (N,) int32 labels.
        density: (N,) [kg/m^3].
        counts: beads per species of the mixture, in its order.
        split_x: x [m] of the plane between the species for "split" (None for "mixed").
        iterations: relaxation sweeps needed to remove the overlaps.
        initial_packing: bead volume fraction of the placement region.
        material: (N,) int32 material ids (the species' :attr:`Species.material`).
    """

    positions: np.ndarray
    radii: np.ndarray
    species: np.ndarray
    density: np.ndarray
    counts: tuple[int, ...]
    split_x: float | None
    iterations: int
    initial_packing: float
    material: np.ndarray | None = None

    def subset(self, keep: np.ndarray) -> Placement:
        """The beads where ``keep`` (N,) is true, the counts per species redone (beads placed
        inside a mesh wall are left out so)."""
        counts = tuple(
            int(np.count_nonzero(self.species[keep] == k)) for k in range(len(self.counts))
        )
        return dataclasses.replace(
            self,
            positions=self.positions[keep],
            radii=self.radii[keep],
            species=self.species[keep],
            density=self.density[keep],
            counts=counts,
            material=None if self.material is None else self.material[keep],
        )


def particle_counts(
    mixture: Mixture,
    drum_radius: float,
    drum_length: float,
    filling_fraction: float,
    packing: float = PACKING,
) -> tuple[int, ...]:
    """Beads per species so that the settled bed fills ``filling_fraction`` of the drum.

    The bead volume is f eta pi R_d^2 L (docs/experiments.md, "Filling"), split in the
    mixture's volume proportions.
    """
    volume = filling_fraction * packing * math.pi * drum_radius**2 * drum_length
    return tuple(int(n) for n in mixture.counts_for_volume(volume))


def placement_region(
    mixture: Mixture, drum_radius: float, drum_length: float, counts: Sequence[int]
) -> tuple[float, float, float]:
    """Where :func:`place` puts ``counts`` beads before they settle: (the radius [m] their
    centres may reach, the cross-section area [m^2] of the region at the bottom of the drum,
    the bead volume fraction there). Raises ValueError when they cannot be placed: no bead, a
    drum shorter than a bead, or more than ``MAX_INITIAL_PACKING`` of the drum's inner volume.
    With size distributions the margins take the largest radius a bead can have and the
    volume the expected one (:meth:`Mixture.volume_of`). Cheap, so that a config can be
    checked before anything runs."""
    counts = tuple(int(c) for c in counts)
    if sum(counts) == 0:
        raise ValueError("the filling holds no bead: raise filling_fraction or counts")
    # The largest radius a bead can have, not the one drawn: the region is known before the
    # radii are (a config is checked with it), and no draw can then leave it.
    r_max = max(s.max_radius for s, c in zip(mixture.species, counts, strict=True) if c > 0)
    if 2.0 * r_max * (1 + GAP) > drum_length:
        raise ValueError(
            f"drum length {drum_length} m is shorter than a bead diameter {2 * r_max} m "
            "(the periodic axis needs at least one diameter)"
        )
    inner = drum_radius - r_max * (1 + GAP)
    bead_volume = mixture.volume_of(counts)
    area = bead_volume / (INITIAL_PACKING * drum_length)
    area = min(area, math.pi * inner**2)
    initial_packing = bead_volume / (area * drum_length)
    if initial_packing > MAX_INITIAL_PACKING:
        raise ValueError(
            f"{sum(counts)} beads ({bead_volume:.4g} m^3) cannot be placed without overlap: they "
            f"would fill {100 * initial_packing:.0f} % of the drum's inner volume (at most "
            f"{100 * MAX_INITIAL_PACKING:.0f} % is possible); lower filling_fraction or packing, "
            "or enlarge the drum"
        )
    return inner, area, initial_packing


def place(
    mixture: Mixture,
    drum_radius: float,
    drum_length: float,
    filling_fraction: float | None = None,
    arrangement: str = "mixed",
    packing: float = PACKING,
    counts: Sequence[int] | None = None,
    rng: np.random.Generator | None = None,
    max_iterations: int = 20000,
) -> Placement:
    """Place a mixture in the bottom of a drum without overlap.

    Args:
        mixture: the species (one radius or a size distribution each) and their volume shares.
        drum_radius: R_d [m]. drum_length: L [m] (z is periodic, centres in [-L/2, L/2)).
        filling_fraction: target f in (0, 1] of the settled bed; or give ``counts``.
        arrangement: "mixed" (species at random) or "split" (species side by side along x in
            the order of ``mixture.species``: for a binary mixture the large beads, label 1, at
            x < x_s and the small ones at x > x_s, x_s chosen so that the settled bed is level;
            x_s = 0 for equal volumes, the paper's pre-set drum).
        packing: eta, expected bead volume fraction of the settled bed.
        counts: explicit beads per species (in the mixture's order) instead of f.
        rng: random generator (default: a fresh ``np.random.default_rng(0)``): the radii of
            species with a size distribution (drawn first, species by species), then the
            centres.
        max_iterations: cap on relaxation sweeps.

    Raises:
        ValueError: bad arguments, or beads that cannot fit into the drum.
    """
    check.choice("arrangement", arrangement, ARRANGEMENTS)
    packing = check.real("packing", packing, 0.0, MAX_PACKING, kind="a number")
    rng = np.random.default_rng(0) if rng is None else rng
    if counts is None:
        if filling_fraction is None:
            raise ValueError("give either filling_fraction or counts")
        filling_fraction = check.real(
            "filling_fraction", filling_fraction, 0.0, 1.0, kind="a number"
        )
        counts = particle_counts(mixture, drum_radius, drum_length, filling_fraction, packing)
    else:
        if filling_fraction is not None:
            raise ValueError("give either filling_fraction or counts, not both")
        counts = tuple(int(c) for c in counts)
        if len(counts) != len(mixture.species) or any(c < 0 for c in counts):
            raise ValueError(
                f"counts must be {len(mixture.species)} integers >= 0 (one per species), "
                f"got {counts}"
            )
    counts = tuple(int(c) for c in counts)
    n = sum(counts)
    inner, area, initial_packing = placement_region(mixture, drum_radius, drum_length, counts)
    height = segment_height(inner, area)

    # Radii first, species by species, from the fill's generator: a seed gives the same bed. A
    # one-radius species draws nothing, so such mixtures place exactly as before distributions.
    radii = np.concatenate([s.sample(c, rng) for s, c in zip(mixture.species, counts, strict=True)])
    labels = np.concatenate(
        [np.full(c, s.label, dtype=np.int32) for s, c in zip(mixture.species, counts, strict=True)]
    )
    density = np.concatenate(
        [np.full(c, s.density) for s, c in zip(mixture.species, counts, strict=True)]
    )
    material = np.concatenate(
        [
            np.full(c, s.material, dtype=np.int32)
            for s, c in zip(mixture.species, counts, strict=True)
        ]
    )
    kind = np.concatenate([np.full(c, k) for k, c in enumerate(counts)])

    # Per-particle bounds along x: a virtual wall between neighbouring species for "split".
    x_lo = np.full(n, -np.inf)
    x_hi = np.full(n, np.inf)
    split_x = None
    if arrangement == "split":
        # Species laid out left to right in the order: largest (mean radius) first (large beads
        # at x < x_s); each takes its expected volume's share of the bed.
        order = sorted(range(len(counts)), key=lambda k: -mixture.species[k].radius)
        volumes = np.array([counts[k] * mixture.species[k].volume for k in order])
        edges = [-inner]
        for share in np.cumsum(volumes)[:-1] / volumes.sum():
            edges.append(_split_abscissa(inner, height, float(share)))
        edges.append(inner)
        for pos, k in enumerate(order):
            sel = kind == k
            x_lo[sel] = edges[pos] + radii[sel] * (1 + GAP) if pos > 0 else -np.inf
            x_hi[sel] = edges[pos + 1] - radii[sel] * (1 + GAP) if pos < len(order) - 1 else np.inf
        split_x = float(edges[1]) if len(order) == 2 else None

    # Random initial centres in the placement region (rejection sampling).
    pos = np.empty((n, 3))
    todo = np.arange(n)
    while len(todo):
        m = len(todo)
        cand = np.column_stack(
            [
                rng.uniform(-inner, inner, m),
                rng.uniform(-inner, height, m),
                rng.uniform(-0.5 * drum_length, 0.5 * drum_length, m),
            ]
        )
        rr = drum_radius - radii[todo] * (1 + GAP)
        ok = (
            (cand[:, 0] ** 2 + cand[:, 1] ** 2 < rr**2)
            & (cand[:, 0] > x_lo[todo])
            & (cand[:, 0] < x_hi[todo])
        )
        pos[todo[ok]] = cand[ok]
        todo = todo[~ok]

    pos, iterations = _relax(pos, radii, drum_radius, drum_length, x_lo, x_hi, max_iterations)
    _pos_check(pos, radii, drum_radius, drum_length)
    return Placement(
        pos, radii, labels, density, counts, split_x, iterations, initial_packing, material
    )


def _pairs(pos: np.ndarray, reach: float, drum_radius: float, length: float) -> np.ndarray:
    shifted = np.column_stack(
        [pos[:, 0] + 2 * drum_radius, pos[:, 1] + 2 * drum_radius, np.mod(pos[:, 2], length)]
    )
    shifted[:, 2] = np.where(shifted[:, 2] >= length, 0.0, shifted[:, 2])
    tree = cKDTree(shifted, boxsize=[8 * drum_radius, 8 * drum_radius, length])
    return tree.query_pairs(reach, output_type="ndarray")


def _wrap(z: np.ndarray, length: float) -> np.ndarray:
    return z - length * np.floor(z / length + 0.5)


def _relax(pos, radii, drum_radius, length, x_lo, x_hi, max_iterations):
    """Push overlapping beads apart until none overlaps (radii inflated by 1 + GAP)."""
    n = len(radii)
    reach_r = radii * (1 + 2 * GAP)  # relax with a margin, accept with GAP
    r_wall = drum_radius - radii * (1 + GAP)
    for it in range(1, max_iterations + 1):
        pairs = _pairs(pos, 2 * reach_r.max(), drum_radius, length)
        hit = np.zeros(0, bool)
        if len(pairs):
            i, j = pairs[:, 0], pairs[:, 1]
            d = pos[i] - pos[j]
            d[:, 2] = _wrap(d[:, 2], length)
            dist = np.sqrt(np.einsum("ij,ij->i", d, d))
            if it > 1 and np.all(dist > (radii[i] + radii[j]) * (1 + GAP)):
                return pos, it  # nothing overlaps with the acceptance margin
            overlap = reach_r[i] + reach_r[j] - dist
            hit = overlap > 0
            i, j, d, dist, overlap = i[hit], j[hit], d[hit], dist[hit], overlap[hit]
        elif it > 1:
            return pos, it
        if hit.any():
            safe = np.where(dist > 0, dist, 1.0)
            normal = np.where(dist[:, None] > 0, d / safe[:, None], np.array([1.0, 0.0, 0.0]))
            push = 0.5 * 1.05 * overlap[:, None] * normal
            delta = np.zeros((n, 3))
            for c in range(3):
                delta[:, c] += np.bincount(i, push[:, c], n) - np.bincount(j, push[:, c], n)
            pos = pos + delta
        # constraints: inside the drum, inside the species' slab, z periodic
        rho = np.hypot(pos[:, 0], pos[:, 1])
        out = rho > r_wall
        pos[out, :2] *= (r_wall[out] / rho[out])[:, None]
        pos[:, 0] = np.clip(pos[:, 0], x_lo, x_hi)
        rho = np.hypot(pos[:, 0], pos[:, 1])
        out = rho > r_wall
        if out.any():  # clipping x may have pushed out of the disc: move along y
            ymax = np.sqrt(np.clip(r_wall[out] ** 2 - pos[out, 0] ** 2, 0.0, None))
            pos[out, 1] = np.clip(pos[out, 1], -ymax, ymax)
        pos[:, 2] = _wrap(pos[:, 2], length)
    raise ValueError(
        f"could not place the beads without overlap in {max_iterations} relaxation sweeps; "
        "lower filling_fraction or packing"
    )


def _pos_check(pos, radii, drum_radius, length) -> None:
    pairs = _pairs(pos, 2 * radii.max(), drum_radius, length)
    if len(pairs):
        d = pos[pairs[:, 0]] - pos[pairs[:, 1]]
        d[:, 2] = _wrap(d[:, 2], length)
        if np.any(np.linalg.norm(d, axis=1) <= radii[pairs[:, 0]] + radii[pairs[:, 1]]):
            raise RuntimeError("placement left overlapping beads (a bug in tumbler.setup)")
    if np.any(np.hypot(pos[:, 0], pos[:, 1]) + radii >= drum_radius):
        raise RuntimeError("placement left a bead overlapping the wall (a bug in tumbler.setup)")


# --------------------------------------------------------------------------- the bed
@dataclass
class BedMeasurement:
    """Filling and packing of a bed at rest, measured from the bead positions.

    The bead volume fraction phi(y) of horizontal slabs (exact sphere slices) is averaged over
    the bulk of the bed (two largest diameters away from its bottom and its top) to give the
    packing fraction eta; the filling fraction is then f = V_beads / (eta pi R_d^2 L), the
    definition of docs/experiments.md with the measured eta, and the surface height is the
    level of the horizontal line below which the disc has the area f pi R_d^2.

    Attributes:
        filling_fraction: f, measured.
        packing_fraction: eta, measured (slab average: the side-wall layers count).
        surface_height: y [m] of the equivalent level surface.
        profile_y: (M,) slab centres [m]. profile_phi: (M,) slab volume fractions.
    """

    filling_fraction: float
    packing_fraction: float
    surface_height: float
    profile_y: np.ndarray = field(repr=False)
    profile_phi: np.ndarray = field(repr=False)


def measure_bed(
    positions: np.ndarray, radii: np.ndarray, drum_radius: float, drum_length: float
) -> BedMeasurement:
    """Measure the filling and packing fraction of a bed at rest (gravity along -y).

    Args:
        positions: (N, 3) centres [m]. radii: (N,) [m].
        drum_radius: R_d [m]. drum_length: L [m].
    """
    x = np.asarray(positions, dtype=float)
    r = np.asarray(radii, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3 or r.shape != (len(x),) or len(x) == 0:
        raise ValueError("positions must be (N, 3) and radii (N,), N >= 1")
    dy = r.min() / 8.0
    edges = np.arange(-drum_radius, drum_radius + dy, dy)
    u = np.clip(edges[None, :] - x[:, 1:2], -r[:, None], r[:, None])
    below = np.pi * (r[:, None] ** 2 * (u + r[:, None]) - (u**3 + r[:, None] ** 3) / 3.0)
    slab_beads = np.diff(below.sum(axis=0))
    area = np.array([segment_area(drum_radius, e) for e in edges])
    slab_area = np.diff(area) * drum_length
    phi = np.divide(slab_beads, slab_area, out=np.zeros_like(slab_beads), where=slab_area > 0)
    centres = 0.5 * (edges[1:] + edges[:-1])
    d = 2.0 * r.max()
    bottom = (x[:, 1] - r).min()
    occupied = centres[phi > 0.05]
    top = occupied.max() if len(occupied) else bottom
    bulk = (centres > bottom + 2 * d) & (centres < top - 2 * d)
    if bulk.sum() < 3:  # a shallow bed: use its middle half
        bulk = (centres > bottom + 0.25 * (top - bottom)) & (centres < top - 0.25 * (top - bottom))
    weights = slab_area[bulk]
    eta = (
        float(np.sum(phi[bulk] * weights) / np.sum(weights)) if weights.sum() > 0 else float("nan")
    )
    bead_volume = float(np.sum(4.0 / 3.0 * np.pi * r**3))
    full = math.pi * drum_radius**2 * drum_length
    f = bead_volume / (eta * full)
    height = segment_height(drum_radius, min(f, 1.0) * math.pi * drum_radius**2)
    return BedMeasurement(f, eta, height, centres, phi)


# --------------------------------------------------------------------------- settling
@dataclass
class SettleReport:
    """What :func:`settle` did.

    Attributes:
        converged: the kinetic-energy criterion was met before ``max_time``.
        time: simulated settling time [s]. steps: time steps taken. wall_time: [s].
        kinetic_energy: final translational + rotational kinetic energy [J].
        energy_ratio: final kinetic energy / reference energy sum_i m_i g 2 R_i.
        tolerance: the criterion on energy_ratio.
        filling_fraction, packing_fraction: measured after settling (:func:`measure_bed`).
        max_overlap: largest bead-bead or bead-wall overlap / radius of the smaller bead.
    """

    converged: bool
    time: float
    steps: int
    wall_time: float
    kinetic_energy: float
    energy_ratio: float
    tolerance: float
    filling_fraction: float
    packing_fraction: float
    max_overlap: float

    def __str__(self) -> str:
        state = "settled" if self.converged else "NOT settled (time cap reached)"
        return (
            f"{state} after {self.time:.3f} s ({self.steps} steps, {self.wall_time:.1f} s wall): "
            f"E_kin / E_ref = {self.energy_ratio:.2e} (tolerance {self.tolerance:.0e}), "
            f"filling fraction {self.filling_fraction:.3f}, packing fraction "
            f"{self.packing_fraction:.3f}, max overlap {100 * self.max_overlap:.2f} % of a radius"
        )


def max_overlap(sim) -> float:
    """Largest overlap of the current state divided by the smaller radius (beads and wall)."""
    x = np.asarray(sim.positions)
    r = np.asarray(sim.radii)
    worst = float(np.max((np.hypot(x[:, 0], x[:, 1]) + r - sim.drum.radius) / r, initial=0.0))
    pairs = sim.contact_pairs()
    if len(pairs):
        d = x[pairs[:, 0]] - x[pairs[:, 1]]
        if not sim.drum.end_walls:
            d[:, 2] = _wrap(d[:, 2], sim.drum.length)
        ri, rj = r[pairs[:, 0]], r[pairs[:, 1]]
        ov = (ri + rj - np.linalg.norm(d, axis=1)) / np.minimum(ri, rj)
        worst = max(worst, float(ov.max()))
    return max(worst, 0.0)


def settle(
    sim,
    max_time: float = SETTLE_MAX_TIME,
    tolerance: float = SETTLE_TOLERANCE,
    check_interval: float = SETTLE_CHECK_INTERVAL,
    min_time: float | None = None,
    reset_clock: bool = True,
    progress: bool = False,
    allow_large: bool = False,
) -> SettleReport:
    """Let the beads come to rest under gravity with the drum at rest. A ``max_time`` of more
    than ``simulation.MAX_RUN_STEPS`` steps is refused before anything runs unless
    ``allow_large`` (:meth:`Simulation.check_step_budget`).

    The drum's rotation is switched off meanwhile and restored afterwards. The run stops when the
    kinetic energy, relative to E_ref = sum_i m_i g 2 R_i (lifting every bead by its diameter),
    stays below ``tolerance`` at two consecutive checks after ``min_time``, or at ``max_time``.

    Args:
        sim: a filled :class:`tumbler.Simulation`.
        max_time: cap on simulated settling time [s].
        tolerance: criterion on E_kin / E_ref.
        check_interval: simulated time between checks [s] (whole steps; the stepping between
            checks is one C++ call).
        min_time: earliest stop [s]; None: the free-fall time from the highest bead to the drum
            bottom, sqrt(2 (y_max + R_d) / g), plus 2 check intervals.
        reset_clock: set time and step count to 0 afterwards, so that a run starts at t = 0.
        progress: show a progress line (settling time against ``max_time``, and E_kin / E_ref
            against ``tolerance``); the run usually stops well before ``max_time``.

    Returns:
        a :class:`SettleReport`.
    """
    for name, value in (("max_time", max_time), ("check_interval", check_interval)):
        check.real(name, value, 0.0, unit="s", kind="a finite time", type_error=ValueError)
    check.real("tolerance", tolerance, 0.0, kind="a finite number", type_error=ValueError)
    if sim.n_particles == 0:
        raise ValueError("nothing to settle: fill the drum first (tumbler.setup.fill)")
    g = float(np.linalg.norm(sim.gravity)) or 9.81
    x = np.asarray(sim.positions)
    if min_time is None:
        min_time = math.sqrt(2.0 * (x[:, 1].max() + sim.drum.radius) / g) + 2 * check_interval
    e_ref = float(np.sum(np.asarray(sim.masses) * g * 2.0 * np.asarray(sim.radii)))
    n_check = max(1, int(round(check_interval / sim.dt)))
    n_max = int(math.ceil(max_time / sim.dt))
    sim.check_step_budget(n_max, f"settling for max_time = {max_time!r} s", allow_large)
    drum = sim.drum
    rotating = drum.rpm != 0.0
    if rotating:
        sim.drum = type(drum)(drum.diameter, drum.length, 0.0, drum.end_walls)
    start_wall = _time.perf_counter()
    steps = 0
    calm = 0
    converged = False
    ratio = float("inf")
    bar = progress_bar(
        total=round(n_max * sim.dt, 9),
        disable=not progress,
        desc="settling",
        unit="s",
        bar_format="{desc}: t = {n:.2f} s (at most {total:.2f} s) [{elapsed}{postfix}]",
    )
    try:
        while steps < n_max:
            k = min(n_check, n_max - steps)
            sim.step(k)
            steps += k
            ratio = sim.kinetic_energy() / e_ref
            calm = calm + 1 if ratio < tolerance else 0
            bar.set_postfix_str(
                f"E_kin/E_ref = {ratio:.1e}, at rest below {tolerance:.0e}", refresh=False
            )
            set_progress(bar, round(steps * sim.dt, 9))
            if calm >= 2 and steps * sim.dt >= min_time:
                converged = True
                break
    finally:
        bar.close()
        if rotating:
            sim.drum = drum
    settle_time = steps * sim.dt
    if reset_clock:
        sim.set_clock(0.0, 0)
    bed = measure_bed(sim.positions, sim.radii, sim.drum.radius, sim.drum.length)
    report = SettleReport(
        converged=converged,
        time=settle_time,
        steps=steps,
        wall_time=_time.perf_counter() - start_wall,
        kinetic_energy=sim.kinetic_energy(),
        energy_ratio=ratio,
        tolerance=float(tolerance),
        filling_fraction=bed.filling_fraction,
        packing_fraction=bed.packing_fraction,
        max_overlap=max_overlap(sim),
    )
    return report


@dataclass
class FillReport:
    """What :func:`fill` placed. counts: beads per species; n_particles: total; placement: the
    :class:`Placement` (positions before settling)."""

    counts: tuple[int, ...]
    n_particles: int
    arrangement: str
    target_filling_fraction: float | None
    packing: float
    split_x: float | None
    placement: Placement = field(repr=False)


def fill(
    sim,
    mixture: Mixture,
    filling_fraction: float | None = None,
    arrangement: str = "mixed",
    packing: float = PACKING,
    counts: Sequence[int] | None = None,
) -> FillReport:
    """Add a mixture to ``sim``, placed without overlap at the bottom of the drum, at rest.

    The random numbers come from ``sim.rng`` (seeded by ``Simulation(seed=...)``). See
    :func:`place` for the arguments. The drum must be periodic along z (the paper's setup).
    """
    if sim.drum.end_walls:
        raise ValueError(
            "fill places beads on a periodic axis; drums with end walls are not supported yet"
        )
    p = place(
        mixture,
        sim.drum.radius,
        sim.drum.length,
        filling_fraction=filling_fraction,
        arrangement=arrangement,
        packing=packing,
        counts=counts,
        rng=sim.rng,
    )
    if sim.mesh is not None:  # lifters or baffles: the beads placed inside them left out
        clear = sim.mesh_depths(p.positions, p.radii) <= 0.0
        if not clear.all():
            p = p.subset(clear)
    sim.add_particles(
        p.positions,
        p.radii,
        species=p.species,
        density=p.density,
        material=0 if p.material is None else p.material,
    )
    return FillReport(
        p.counts, len(p.radii), arrangement, filling_fraction, float(packing), p.split_x, p
    )
