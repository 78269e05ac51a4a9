"""The Simulation: a drum, its particles and the C++ time-step loop behind a numpy API.

Units: SI throughout (m, s, kg, rad, J). Arrays handed out are read-only views of the
engine's memory (no copy); they stay valid, but stop following the run, once particles are added.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tumbler import _core
from tumbler.contact import ContactParams
from tumbler.drum import Drum


def _as_array(name: str, value: ArrayLike, dtype: type = float) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError) as err:
        raise TypeError(f"{name} must be an array of numbers: {err}") from None
    return arr


def _check_finite(name: str, arr: np.ndarray) -> None:
    if not np.all(np.isfinite(arr)):
        bad = (
            int(np.argwhere(~np.isfinite(arr.reshape(len(arr), -1)).all(axis=1))[0, 0])
            if arr.ndim
            else 0
        )
        raise ValueError(f"{name}[{bad}] is not finite (NaN or inf)")


#: The most steps a simulation may reach (the engine counts them in int64).
MAX_STEPS = 2**62


def _is_real(value) -> bool:
    """A real number (Python or NumPy), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def available_cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


class Simulation:
    """A DEM simulation of spheres in a rotating drum.

    Args:
        drum: geometry and rotation of the drum.
        contact: contact parameters; default ``ContactParams.paper()``. Copied.
        gravity: gravitational acceleration [m/s^2]; the paper's is (0, -9.81, 0).
        seed: seed of the random numbers used by set-up helpers (filling); the engine itself
            is deterministic.
        threads: worker threads of the engine. The work is split among this many workers;
            while one OS thread runs them measurably faster than the full team (other
            processes hold the cores), the engine uses one (``adaptive_threads``). The results
            depend on ``threads`` only, never on that choice. The engine never runs more OS
            threads than the machine has cores: above that, threads run several workers each
            (the same results, no speed-up; ``tumbler run --threads`` warns).
        dt: time step [s]; None chooses dt_fraction x contact_time() and follows the particles
            added.
        dt_fraction: the automatic time step as a fraction of the contact time, in (0, 0.2].
        skin: Verlet-list skin [m]; None: 0.2 x the smallest radius.
        max_overlap_fraction: an overlap above this fraction of the smaller radius stops the
            run with :class:`tumbler.SimulationError`.
        sort_every: reorder the particles in memory by position every this many steps
            (0: never). Large beds run faster when neighbours sit close in memory; every
            per-particle array is reordered together and :attr:`ids` says which row is which.
            Recorded runs write their files in id order whatever the row order; configs
            (``Simulation.from_config``) sort every 1000 steps by default (``engine.sort_every``).
        adaptive_threads: let the engine fall back to one OS thread while that is faster
            (checked every few thousand steps); False always runs the full team.
    """

    def __init__(
        self,
        drum: Drum,
        contact: ContactParams | None = None,
        gravity: Sequence[float] = (0.0, -9.81, 0.0),
        seed: int = 0,
        threads: int = 1,
        dt: float | None = None,
        dt_fraction: float = _core.defaults["dt_fraction"],
        skin: float | None = None,
        max_overlap_fraction: float = _core.defaults["max_overlap_fraction"],
        sort_every: int = 0,
        adaptive_threads: bool = True,
    ) -> None:
        if not isinstance(drum, Drum):
            raise TypeError(f"drum must be a tumbler.Drum, got {type(drum).__name__}")
        contact = ContactParams.paper() if contact is None else contact
        if not isinstance(contact, ContactParams):
            raise TypeError(
                f"contact must be a tumbler.ContactParams, got {type(contact).__name__}"
            )
        g = _as_array("gravity", gravity)
        if g.shape != (3,):
            raise ValueError(f"gravity must have 3 components, got shape {g.shape}")
        _check_finite("gravity", g.reshape(1, 3))
        if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
            raise ValueError(f"threads must be an integer >= 1, got {threads!r}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise TypeError(f"seed must be an integer, got {seed!r}")
        if seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {seed!r}")

        if isinstance(sort_every, bool) or not isinstance(sort_every, (int, np.integer)):
            raise TypeError(f"sort_every must be an integer number of steps, got {sort_every!r}")
        if not 0 <= sort_every <= MAX_STEPS:
            raise ValueError(
                f"sort_every must be >= 0 steps (0: never) and <= {MAX_STEPS}, got {sort_every!r}"
            )
        if not isinstance(adaptive_threads, (bool, np.bool_)):
            raise TypeError(f"adaptive_threads must be True or False, got {adaptive_threads!r}")
        if skin is not None and not (math.isfinite(skin) and skin >= 0):
            raise ValueError(f"skin must be None or a finite length >= 0 [m], got {skin!r}")
        self._drum = drum
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self._engine = _core.Engine(
            radius=drum.radius,
            length=drum.length,
            omega=drum.omega,
            end_walls=drum.end_walls,
            contact=contact.to_core(),
            gravity=tuple(float(c) for c in g),
            skin=-1.0 if skin is None else float(skin),
            dt_fraction=float(dt_fraction),
            max_overlap_fraction=float(max_overlap_fraction),
            threads=int(threads),
            sort_every=int(sort_every),
            adaptive_threads=bool(adaptive_threads),
        )
        self._fixed_dt = dt
        self._sort_every = int(sort_every)
        if dt is not None:
            self._engine.set_dt(float(dt))

    # ----------------------------------------------------------------- set-up
    def add_particles(
        self,
        positions: ArrayLike,
        radii: ArrayLike,
        species: ArrayLike | int = 0,
        density: ArrayLike | float = 2500.0,
        velocities: ArrayLike | None = None,
        angular_velocities: ArrayLike | None = None,
    ) -> None:
        """Add N spheres. Nothing changes if any value is rejected.

        Args:
            positions: (N, 3) centres [m]; inside the drum (z is wrapped on a periodic axis).
            radii: (N,) radii [m], > 0.
            species: (N,) integer labels, or one label for all.
            density: (N,) or scalar material density [kg/m^3], > 0.
            velocities: (N, 3) [m/s], default zero.
            angular_velocities: (N, 3) [rad/s], default zero.
        """
        r = np.atleast_1d(_as_array("radii", radii))
        if r.ndim != 1:
            raise ValueError(f"radii must be 1-d with shape (N,), got shape {r.shape}")
        n = len(r)
        x = _as_array("positions", positions)
        if x.shape != (n, 3):
            raise ValueError(f"positions must have shape ({n}, 3) to match radii, got {x.shape}")
        arrays = {"positions": x, "radii": r}
        s = np.asarray(species)
        if s.dtype.kind not in "iub":
            raise TypeError(f"species must be integers, got dtype {s.dtype}")
        s = np.broadcast_to(s, (n,)) if s.ndim == 0 else s
        if s.shape != (n,):
            raise ValueError(f"species must have shape ({n},), got {s.shape}")
        if s.dtype.kind != "b" and n:  # the engine stores int32 labels: no silent wrap-around
            low, high = np.iinfo(np.int32).min, np.iinfo(np.int32).max
            bad = np.flatnonzero((s < low) | (s > high))
            if bad.size:
                raise ValueError(
                    f"species[{bad[0]}] = {s[bad[0]]} does not fit a species label "
                    f"(integers in [{low}, {high}])"
                )
        d = _as_array("density", density)
        d = np.full(n, float(d)) if d.ndim == 0 else d
        if d.shape != (n,):
            raise ValueError(f"density must be a scalar or have shape ({n},), got {d.shape}")
        arrays["density"] = d
        for name, value in (("velocities", velocities), ("angular_velocities", angular_velocities)):
            if value is not None:
                a = _as_array(name, value)
                if a.shape != (n, 3):
                    raise ValueError(f"{name} must have shape ({n}, 3), got {a.shape}")
                arrays[name] = a
        for name, a in arrays.items():
            _check_finite(name, a)
        self._engine.add_particles(
            x, r, np.ascontiguousarray(s, dtype=np.int32), d,
            arrays.get("velocities"), arrays.get("angular_velocities"),
        )  # fmt: skip

    def set_velocities(self, velocities: ArrayLike) -> None:
        """Replace all velocities, (N, 3) [m/s]."""
        self._engine.set_velocities(_as_array("velocities", velocities))

    def set_angular_velocities(self, angular_velocities: ArrayLike) -> None:
        """Replace all angular velocities, (N, 3) [rad/s]."""
        self._engine.set_angular_velocities(_as_array("angular_velocities", angular_velocities))

    @property
    def contact(self) -> ContactParams:
        """A copy of the contact parameters; assign a ContactParams to change them."""
        return ContactParams.from_core(self._engine.contact)

    @contact.setter
    def contact(self, params: ContactParams) -> None:
        if not isinstance(params, ContactParams):
            raise TypeError("contact must be a tumbler.ContactParams")
        self._engine.set_contact_params(params.to_core())

    @property
    def drum(self) -> Drum:
        return self._drum

    @drum.setter
    def drum(self, drum: Drum) -> None:
        """Only the rotation rate can change during a run."""
        if not isinstance(drum, Drum):
            raise TypeError(f"drum must be a tumbler.Drum, got {type(drum).__name__}")
        if (drum.diameter, drum.length, drum.end_walls) != (
            self._drum.diameter, self._drum.length, self._drum.end_walls,
        ):  # fmt: skip
            raise ValueError("only the drum's rpm can change after construction")
        self._engine.set_omega(drum.omega)
        self._drum = drum

    # ----------------------------------------------------------------- running
    @property
    def dt(self) -> float:
        """Time step [s]."""
        return self._engine.dt

    @dt.setter
    def dt(self, value: float | None) -> None:
        if value is None:
            self._engine.use_automatic_dt()
        else:
            self._engine.set_dt(float(value))

    def step(self, n_steps: int = 1) -> None:
        """Advance ``n_steps`` time steps in C++ (the GIL is released; Ctrl-C stops it)."""
        if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 0:
            raise ValueError(f"n_steps must be an integer >= 0, got {n_steps!r}")
        if self.step_count + int(n_steps) > MAX_STEPS:
            raise ValueError(
                f"n_steps = {n_steps} would take the step count past {MAX_STEPS} (the most the "
                "engine and its files count)"
            )
        if self.n_particles == 0 and n_steps > 0:
            raise ValueError("add particles before stepping")
        self._engine.step(int(n_steps))

    def run(
        self,
        duration: float,
        sample_interval: float | None = None,
        observers=None,
        output=None,
        **options,
    ):
        """Advance by ``duration`` seconds of simulated time (rounded to whole steps).

        With only ``duration``: one C++ call; returns the number of steps taken. With
        ``sample_interval``, ``observers`` or ``output`` (an HDF5 file): a recorded run with a
        progress bar, see :func:`tumbler.runner.run` (also for ``options``); returns its
        :class:`tumbler.runner.RunResult`.
        """
        if sample_interval is None and observers is None and output is None and not options:
            if not (_is_real(duration) and math.isfinite(duration) and duration >= 0):
                raise ValueError(f"duration must be a finite time >= 0 [s], got {duration!r}")
            if self.n_particles == 0:
                raise ValueError("add particles (sim.fill) before running")
            n = int(round(float(duration) / self.dt))
            if self.step_count + n > MAX_STEPS:
                raise ValueError(
                    f"duration = {duration!r} s is {n:.3g} steps of dt = {self.dt:.4g} s: more "
                    f"than the engine can count (at most {MAX_STEPS:.3g} steps)"
                )
            self.step(n)
            return n
        from tumbler.runner import run

        return run(self, duration, sample_interval, observers, output, **options)

    # ----------------------------------------------------------------- experiments
    @classmethod
    def from_config(cls, config, threads: int = 1, fill: bool = True) -> Simulation:
        """A Simulation built from a :class:`tumbler.presets.Config` and, with ``fill``, filled
        by it (ready to :meth:`settle`). See :func:`tumbler.setup.from_config`."""
        from tumbler.setup import from_config

        return from_config(config, threads=threads, fill=fill)

    def fill(self, mixture, filling_fraction=None, arrangement="mixed", packing=0.60, counts=None):
        """Add a mixture placed without overlap at the bottom of the drum; see
        :func:`tumbler.setup.fill`. Returns a :class:`tumbler.setup.FillReport`."""
        from tumbler.setup import fill

        return fill(self, mixture, filling_fraction, arrangement, packing, counts)

    def settle(self, **options):
        """Let the beads come to rest with the drum at rest; see :func:`tumbler.setup.settle`.
        Returns a :class:`tumbler.setup.SettleReport`."""
        from tumbler.setup import settle

        if getattr(self, "config", None) is not None:
            s = self.config.settle
            options = {"max_time": s.max_time, "tolerance": s.tolerance,
                       "check_interval": s.check_interval, **options}  # fmt: skip
        return settle(self, **options)

    # ----------------------------------------------------------------- state
    @property
    def n_particles(self) -> int:
        return self._engine.n_particles

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self._engine.time

    @property
    def step_count(self) -> int:
        return self._engine.step_count

    @property
    def positions(self) -> NDArray[np.float64]:
        """(N, 3) centres [m], z wrapped into [-L/2, L/2) on a periodic axis. Read-only view."""
        return self._engine.positions

    @property
    def unwrapped_positions(self) -> NDArray[np.float64]:
        """(N, 3) centres [m] with the periodic images crossed added back (a copy)."""
        x = np.array(self._engine.positions)
        x[:, 2] += self._engine.images * self._drum.length
        return x

    @property
    def velocities(self) -> NDArray[np.float64]:
        """(N, 3) [m/s]. Read-only view."""
        return self._engine.velocities

    @property
    def angular_velocities(self) -> NDArray[np.float64]:
        """(N, 3) [rad/s]. Read-only view."""
        return self._engine.angular_velocities

    @property
    def forces(self) -> NDArray[np.float64]:
        """(N, 3) total force of the last evaluation [N]. Read-only view."""
        return self._engine.forces

    @property
    def torques(self) -> NDArray[np.float64]:
        """(N, 3) total torque of the last evaluation [N m]. Read-only view."""
        return self._engine.torques

    @property
    def radii(self) -> NDArray[np.float64]:
        """(N,) [m]. Read-only view."""
        return self._engine.radii

    @property
    def masses(self) -> NDArray[np.float64]:
        """(N,) [kg]. Read-only view."""
        return self._engine.masses

    @property
    def species(self) -> NDArray[np.int32]:
        """(N,) integer labels. Read-only view."""
        return self._engine.species

    @property
    def sort_every(self) -> int:
        """Steps between spatial reorderings of the rows (0: never)."""
        return self._sort_every

    @property
    def ids(self) -> NDArray[np.int64]:
        """(N,) id of the particle in each row: its index in the order of addition. Rows are
        reordered only with ``sort_every > 0``. Read-only view."""
        return self._engine.ids

    @property
    def wall_springs(self) -> NDArray[np.float64]:
        """(N, 3) stretch of each particle's static-friction spring at the cylinder wall [m]."""
        return self._engine.wall_springs

    def contact_time(self) -> float:
        """Smallest contact time of the pairs present [s] (SPEC 2); dt defaults to 1/25 of it."""
        return self._engine.contact_time()

    def max_safe_dt(self) -> float:
        """Largest accepted time step, contact_time() / 5 [s]."""
        return self._engine.max_safe_dt()

    def kinetic_energy(self) -> float:
        """Translational plus rotational kinetic energy [J]."""
        return self._engine.kinetic_energy()

    def potential_energy(self) -> float:
        """Gravitational potential energy -sum m g . x [J]."""
        return self._engine.potential_energy()

    def elastic_energy(self) -> float:
        """Energy stored in the springs of the current contacts [J]."""
        return self._engine.elastic_energy()

    def total_energy(self) -> float:
        """Kinetic + gravitational + elastic energy [J]."""
        return self.kinetic_energy() + self.potential_energy() + self.elastic_energy()

    def momentum(self) -> NDArray[np.float64]:
        """Total linear momentum (3,) [kg m/s]."""
        return np.array(self._engine.momentum())

    def contact_pairs(self) -> NDArray[np.int32]:
        """(M, 2) index pairs i < j of the particles overlapping now."""
        return self._engine.contact_pairs()

    def neighbor_pairs(self) -> NDArray[np.int32]:
        """(M, 2) pairs i < j with |r_ij| < R_i + R_j + skin, from a fresh neighbour build."""
        return self._engine.neighbor_pairs()

    @property
    def skin(self) -> float:
        """Verlet-list skin [m]."""
        return self._engine.skin

    def __repr__(self) -> str:
        return (
            f"Simulation(n_particles={self.n_particles}, time={self.time:.6g} s, "
            f"dt={self.dt:.3g} s, drum={self._drum})"
        )
