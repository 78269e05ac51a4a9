"""Settled, rotating beds of the paper's drum for the benchmarks, prepared once and cached.

The paper's drum: D = 7 cm, 50 % fill, radii 1.0 / 1.5 mm, 50 % small-bead volume fraction,
glass (2500 kg/m^3), 15 rpm counter-clockwise seen from +z, periodic along z. A slab of length
L = 2.5 cm (about 4.4k beads) is filled, settled under gravity and then rotated for a while at a
SOFT spring constant (``K_N_SOFT`` = 600 N/m, dt = 1e-5 s: a hundred times cheaper than the
paper's 6e4 N/m at 1e-6 s), and cached as .npz under benchmarks/cache/. The soft slab is then
brought to the paper's k_n = 6e4 N/m and dt = 1e-6 s by a geometric ramp of k_n
(:func:`ramp_stiffness`; switching at once makes the bed explode) followed by 10000 steps at
6e4 N/m, and cached again (slab_stiff.npz). Longer drums (17k, 70k, 280k beads) are built by
replicating a slab along the periodic axis (4, 16 and 64 copies), so that what the benchmarks
time is the paper's stiff, rotating drum.

Units: SI (m, s, kg, rad).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import tumbler

HERE = Path(__file__).resolve().parent
CACHE = HERE / "cache"

DIAMETER = 0.07  #: [m]
SLAB_LENGTH = 0.025  #: [m], the paper's drum length
RPM = 15.0
R_SMALL, R_LARGE = 1.0e-3, 1.5e-3  #: [m]
SMALL_FRACTION = 0.5  #: small-bead volume fraction
FILLING = 0.5
DENSITY = 2500.0  #: [kg/m^3]
K_N_PAPER = 6.0e4  #: [N/m]
DT_PAPER = 1.0e-6  #: [s]
K_N_SOFT = 600.0  #: [N/m], preparation only
DT_SOFT = 1.0e-5  #: [s]
SOFT_SETTLE_MAX = 1.0  #: [s] cap on settling at the soft k_n
SOFT_ROTATE = 1.0  #: [s] of rotation at the soft k_n before caching (a quarter revolution)

#: name -> copies of the 2.5 cm slab along z
SIZES = {"4.4k": 1, "17k": 4, "70k": 16, "280k": 64}


@dataclass
class Bed:
    """Particle state of a bed (all arrays SI). ``length`` is the drum length [m]."""

    positions: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    radii: np.ndarray
    species: np.ndarray
    density: np.ndarray
    wall_springs: np.ndarray
    length: float
    note: str
    diameter: float = DIAMETER

    @property
    def n(self) -> int:
        return len(self.radii)

    def save(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(
            path,
            positions=self.positions,
            velocities=self.velocities,
            angular_velocities=self.angular_velocities,
            radii=self.radii,
            species=self.species,
            density=self.density,
            wall_springs=self.wall_springs,
            length=self.length,
            note=self.note,
            diameter=self.diameter,
        )

    @classmethod
    def load(cls, path: Path) -> Bed:
        with np.load(path) as d:
            return cls(
                positions=d["positions"],
                velocities=d["velocities"],
                angular_velocities=d["angular_velocities"],
                radii=d["radii"],
                species=d["species"].astype(np.int32),
                density=d["density"],
                wall_springs=d["wall_springs"],
                length=float(d["length"]),
                note=str(d["note"]),
                diameter=float(d["diameter"]) if "diameter" in d else DIAMETER,
            )

    @classmethod
    def from_simulation(cls, sim: tumbler.Simulation, note: str) -> Bed:
        return cls(
            positions=np.array(sim.positions),
            velocities=np.array(sim.velocities),
            angular_velocities=np.array(sim.angular_velocities),
            radii=np.array(sim.radii),
            species=np.array(sim.species, dtype=np.int32),
            density=np.array(sim.masses) / (4.0 / 3.0 * np.pi * np.array(sim.radii) ** 3),
            wall_springs=np.array(sim.wall_springs),
            length=sim.drum.length,
            note=note,
            diameter=sim.drum.diameter,
        )


def contact(k_n: float, rolling_r0: float | None = None) -> tumbler.ContactParams:
    """The paper's contact parameters with another k_n (and optionally r0)."""
    c = tumbler.ContactParams.paper()
    c.k_n = k_n
    if rolling_r0 is not None:
        c.rolling_r0 = rolling_r0
    return c


# ----------------------------------------------------------------------------- filling
def _fill_fallback(sim: tumbler.Simulation, rng: np.random.Generator) -> None:
    """A small filler used only when tumbler.setup is missing: jittered lattice of the paper's
    mixture in the lower part of the drum (beads start apart, at rest)."""
    v_beads = FILLING * 0.60 * math.pi * sim.drum.radius**2 * sim.drum.length
    n_s = round(SMALL_FRACTION * v_beads / (4 / 3 * math.pi * R_SMALL**3))
    n_l = round((1 - SMALL_FRACTION) * v_beads / (4 / 3 * math.pi * R_LARGE**3))
    radii = np.concatenate([np.full(n_s, R_SMALL), np.full(n_l, R_LARGE)])
    species = np.concatenate([np.zeros(n_s, np.int32), np.ones(n_l, np.int32)])
    order = rng.permutation(len(radii))
    radii, species = radii[order], species[order]
    a = 2.0 * R_LARGE * 1.02  # lattice spacing
    rr = sim.drum.radius - R_LARGE * 1.05
    nz = max(1, int(sim.drum.length / a))
    zs = -0.5 * sim.drum.length + (np.arange(nz) + 0.5) * sim.drum.length / nz
    sites = []
    y = -rr
    while len(sites) < len(radii):
        x = np.arange(-rr, rr, a)
        for xv in x[x**2 + y**2 < rr**2]:
            for zv in zs:
                sites.append((xv, y, zv))
        y += a
        if y > rr:
            raise ValueError("fallback filler: the drum is too small for the beads")
    sites = np.array(sites[: len(radii)])
    sites[:, :2] += rng.uniform(-0.005 * a, 0.005 * a, (len(sites), 2))
    sim.add_particles(sites, radii, species=species, density=DENSITY)


def _fill(sim: tumbler.Simulation, settle_max: float) -> str:
    try:
        from tumbler import setup
    except ImportError:
        setup = None
    if setup is not None:
        mixture = setup.Mixture.binary(R_SMALL, R_LARGE, SMALL_FRACTION, DENSITY)
        setup.fill(sim, mixture, filling_fraction=FILLING)
        # tolerance given: the cached beds stay those of earlier builds (whose default was 1e-6)
        report = setup.settle(sim, max_time=settle_max, tolerance=1e-6)
        return f"tumbler.setup.fill + settle ({report})"
    _fill_fallback(sim, sim.rng)
    steps = int(settle_max / sim.dt)
    drum = sim.drum
    sim.drum = tumbler.Drum(drum.diameter, drum.length, 0.0)
    sim.step(steps)
    sim.drum = drum
    sim._engine.set_time(0.0, 0)
    return f"fallback lattice filler, settled {settle_max} s"


def prepare_slab(
    path: Path = CACHE / "slab_soft.npz",
    verbose: bool = True,
    diameter: float = DIAMETER,
    length: float = SLAB_LENGTH,
    settle_max: float = SOFT_SETTLE_MAX,
    rotate: float = SOFT_ROTATE,
    threads: int = 1,
) -> Bed:
    """Fill, settle and rotate the slab at the soft k_n; cache it (or load the cache).

    Defaults: the paper's 2.5 cm slab. Other values are for tiny smoke-test beds."""
    if path.exists():
        return Bed.load(path)
    t0 = time.perf_counter()
    sim = tumbler.Simulation(
        tumbler.Drum(diameter, length, RPM),
        contact=contact(K_N_SOFT),
        dt=DT_SOFT,
        seed=1998,
        threads=threads,
    )
    how = _fill(sim, settle_max)
    sim.run(rotate)
    note = (
        f"{how}; then rotated {rotate} s at 15 rpm; k_n = {K_N_SOFT} N/m, dt = {DT_SOFT} s; "
        f"prepared in {time.perf_counter() - t0:.0f} s wall"
    )
    bed = Bed.from_simulation(sim, note)
    bed.save(path)
    if verbose:
        print(f"# cached {path.name}: {bed.n} beads; {note}", flush=True)
    return bed


def replicate(slab: Bed, copies: int) -> Bed:
    """``copies`` images of the slab side by side along the periodic axis (z)."""
    if copies == 1:
        return slab
    length = slab.length * copies
    shifts = (np.arange(copies) + 0.5) * slab.length - 0.5 * length
    pos = np.concatenate([slab.positions + [0.0, 0.0, s] for s in shifts])
    pos[:, 2] = pos[:, 2] - length * np.floor(pos[:, 2] / length + 0.5)

    def tile(a: np.ndarray) -> np.ndarray:
        return np.concatenate([a] * copies)

    return Bed(
        positions=pos,
        velocities=tile(slab.velocities),
        angular_velocities=tile(slab.angular_velocities),
        radii=tile(slab.radii),
        species=tile(slab.species),
        density=tile(slab.density),
        wall_springs=tile(slab.wall_springs),
        length=length,
        note=f"{copies} copies of the slab along z; slab: {slab.note}",
        diameter=slab.diameter,
    )


def soft_bed(size: str) -> Bed:
    """The soft (k_n = 600 N/m), rotating bed of a size name of :data:`SIZES`."""
    return replicate(prepare_slab(), SIZES[size])


def make_simulation(
    b: Bed,
    k_n: float,
    dt: float,
    threads: int = 1,
    rolling_r0: float | None = None,
    rpm: float = RPM,
    sort_every: int = 0,
    skin: float | None = None,
    adaptive_threads: bool = True,
) -> tumbler.Simulation:
    """A Simulation holding the bed's state with the given k_n and dt (``adaptive_threads``
    False: always the whole team, as a thread-scaling measurement needs)."""
    sim = tumbler.Simulation(
        tumbler.Drum(b.diameter, b.length, rpm),
        contact=contact(k_n, rolling_r0),
        dt=dt,
        threads=threads,
        sort_every=sort_every,
        skin=skin,
        adaptive_threads=adaptive_threads,
    )
    sim.add_particles(
        b.positions,
        b.radii,
        species=b.species,
        density=b.density,
        velocities=b.velocities,
        angular_velocities=b.angular_velocities,
    )
    zero = np.zeros_like(b.wall_springs)
    sim._engine.set_wall_springs(np.ascontiguousarray(b.wall_springs), zero, zero)
    return sim


def ramp_stiffness(
    sim: tumbler.Simulation,
    k_n: float = K_N_PAPER,
    dt: float = DT_PAPER,
    increments: int = 48,
    steps_each: int = 200,
) -> None:
    """Raise k_n geometrically from its current value to ``k_n`` in ``increments`` stages of
    ``steps_each`` steps, with dt scaled as 1/sqrt(k_n) down to ``dt``.

    Switching a soft bed to the stiff spring at once makes it explode (its overlaps are a hundred
    times too deep); this ramp keeps it calm (contacts and kinetic energy change by about 1 %)."""
    k0 = sim.contact.k_n
    for i in range(1, increments + 1):
        k = k0 * (k_n / k0) ** (i / increments)
        c = sim.contact
        c.k_n = k
        sim.contact = c
        sim.dt = dt * math.sqrt(k_n / k)
        sim.step(steps_each)


def prepare_stiff_slab(
    path: Path = CACHE / "slab_stiff.npz",
    soft: Path = CACHE / "slab_soft.npz",
    relax_steps: int = 10000,
    verbose: bool = True,
    ramp_increments: int = 48,
    ramp_steps: int = 200,
    threads: int = 1,
    **slab_kwargs,
) -> Bed:
    """The soft slab ramped to k_n = 6e4 N/m, dt = 1e-6 s and rotated ``relax_steps`` more
    steps there; cached (or loaded from the cache)."""
    if path.exists():
        return Bed.load(path)
    t0 = time.perf_counter()
    slab = prepare_slab(soft, verbose=verbose, threads=threads, **slab_kwargs)
    sim = make_simulation(slab, K_N_SOFT, DT_SOFT, threads=threads)
    ramp_stiffness(sim, increments=ramp_increments, steps_each=ramp_steps)
    sim.dt = DT_PAPER
    sim.step(relax_steps)
    note = (
        f"{slab.note}; then k_n ramped to {K_N_PAPER} N/m ({ramp_increments} geometric stages "
        f"of {ramp_steps} steps, dt down to {DT_PAPER} s) and {relax_steps} more steps at the "
        f"paper's k_n and dt ({time.perf_counter() - t0:.0f} s wall)"
    )
    bed = Bed.from_simulation(sim, note)
    bed.save(path)
    if verbose:
        print(
            f"# cached {path.name}: {bed.n} beads, {len(sim.contact_pairs())} contacts", flush=True
        )
    return bed


def stiff_bed(size: str) -> Bed:
    """The stiff (k_n = 6e4 N/m), rotating bed of a size name of :data:`SIZES`."""
    return replicate(prepare_stiff_slab(), SIZES[size])
