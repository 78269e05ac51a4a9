"""The Simulation: a drum, its particles and the C++ time-step loop behind a numpy API.

Units: SI throughout (m, s, kg, rad, J). Arrays handed out are read-only views of the
engine's memory (no copy); they stay valid, but stop following the run, once particles are added.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field, make_dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tumbler import _core
from tumbler import validation as check
from tumbler.contact import ContactParams
from tumbler.drum import Drum
from tumbler.mesh import Mesh

#: The most steps a simulation may reach (the engine counts them in int64).
MAX_STEPS = 2**62
#: The most steps one ``Simulation.run(duration)`` takes unless ``allow_large=True``, and the
#: most a config's settling and run may take together (``tumbler.presets.Config``): 1e9 steps
#: are 60 hours of the paper's 4420-bead drum on one core (some 2e7 bead-steps/s), 19x the
#: 5.3e7 steps of its split run (2 s of settling and 60 s at k_n = 6e4 N/m); a time step from a
#: typo (k_n = 1e30 N/m: dt = 2.9e-19 s) asks for some 1e20 and would never end.
MAX_RUN_STEPS = 10**9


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
            (``tumbler.from_config``) sort every 1000 steps by default (``engine.sort_every``).
        adaptive_threads: let the engine fall back to one OS thread while that is faster
            (checked every few thousand steps); False always runs the full team.
        materials: the pair table of several materials (:class:`tumbler.materials.PairTable`,
            docs/model.md "Materials and the pair table"), or None: one material, the contact
            parameters'. Beads take their material with :meth:`add_particles`.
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
        materials: Any = None,
    ) -> None:
        if not isinstance(drum, Drum):
            raise TypeError(f"drum must be a tumbler.Drum, got {type(drum).__name__}")
        contact = ContactParams.paper() if contact is None else contact
        if not isinstance(contact, ContactParams):
            raise TypeError(
                f"contact must be a tumbler.ContactParams, got {type(contact).__name__}"
            )
        g = check.as_array("gravity", gravity)
        if g.shape != (3,):
            raise ValueError(f"gravity must have 3 components, got shape {g.shape}")
        check.finite_rows("gravity", g.reshape(1, 3))
        threads = check.integer("threads", threads, 1, type_error=ValueError)
        seed = check.integer("seed", seed, 0)
        sort_every = check.integer("sort_every", sort_every, 0, MAX_STEPS)  # steps; 0: never
        adaptive_threads = check.boolean("adaptive_threads", adaptive_threads)
        if skin is not None:
            skin = check.real(
                "skin",
                skin,
                0.0,
                low_open=False,
                unit="m",
                error=ValueError,
                type_error=ValueError,
                kind="None or a finite length",
            )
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
        self._sort_every = int(sort_every)
        #: engine threads (files record it: another count loses bitwise reproducibility)
        self.threads = int(threads)
        self._materials = None
        if materials is not None:
            self.materials = materials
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
        material: ArrayLike | int = 0,
    ) -> None:
        """Add N spheres. Nothing changes if any value is rejected.

        Args:
            positions: (N, 3) centres [m]; inside the drum (z is wrapped on a periodic axis).
            radii: (N,) radii [m], > 0.
            species: (N,) integer labels, or one label for all.
            density: (N,) or scalar material density [kg/m^3], > 0.
            velocities: (N, 3) [m/s], default zero.
            angular_velocities: (N, 3) [rad/s], default zero.
            material: (N,) material ids, or one for all: indices into the pair table's
                particle materials (:attr:`materials`; 0 without one).
        """
        r = np.atleast_1d(check.as_array("radii", radii))
        if r.ndim != 1:
            raise ValueError(f"radii must be 1-d with shape (N,), got shape {r.shape}")
        n = len(r)
        x = check.shape(
            "positions", check.as_array("positions", positions), (n, 3), "to match radii"
        )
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
        d = check.as_array("density", density)
        d = np.full(n, float(d)) if d.ndim == 0 else d
        if d.shape != (n,):
            raise ValueError(f"density must be a scalar or have shape ({n},), got {d.shape}")
        arrays["density"] = d
        for name, value in (("velocities", velocities), ("angular_velocities", angular_velocities)):
            if value is not None:
                arrays[name] = check.shape(name, check.as_array(name, value), (n, 3))
        for name, a in arrays.items():
            check.finite_rows(name, a)
        m = _material_ids(material, n, self._engine.materials.n_materials)
        self._engine.add_particles(
            x,
            r,
            np.ascontiguousarray(s, dtype=np.int32),
            d,
            arrays.get("velocities"),
            arrays.get("angular_velocities"),
            m,
        )

    def set_velocities(self, velocities: ArrayLike) -> None:
        """Replace all velocities, (N, 3) [m/s]."""
        self._engine.set_velocities(check.as_array("velocities", velocities))

    def set_angular_velocities(self, angular_velocities: ArrayLike) -> None:
        """Replace all angular velocities, (N, 3) [rad/s]."""
        w = check.as_array("angular_velocities", angular_velocities)
        self._engine.set_angular_velocities(w)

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
    def materials(self) -> Any:
        """The pair table of the beads' and walls' materials (a :class:`tumbler.materials.
        PairTable`, or the engine's ``_core.MaterialTable`` it was given), or None: one material,
        the contact parameters' (docs/model.md, "Materials and the pair table"). With a table,
        its pairs' coefficients replace those of :attr:`contact` (of which the law, gamma_s and
        the rolling law still apply)."""
        return self._materials

    @materials.setter
    def materials(self, table: Any) -> None:
        if table is None:
            self._engine.clear_materials()
        else:
            core = (
                table if isinstance(table, _core.MaterialTable) else getattr(table, "to_core", None)
            )
            if core is None:
                raise TypeError(
                    "materials must be a tumbler.materials.PairTable, a _core.MaterialTable or "
                    f"None, got {type(table).__name__}"
                )
            self._engine.set_materials(core if isinstance(core, _core.MaterialTable) else core())
        self._materials = table

    # ----------------------------------------------------------------- mesh wall
    def set_mesh(
        self,
        mesh: Any,
        *,
        material: str | int | None = None,
        follows_drum: bool = True,
        rpm: float | None = None,
        velocity: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> None:
        """Give the drum a wall of triangles (docs/model.md, "Mesh walls"): lifters, baffles
        or a faceted drum, as one rigid body in the analytic drum, which stays the container.

        Args:
            mesh: a :class:`tumbler.mesh.Mesh` (``tumbler.setup.read_mesh``, ``lifters``) or
                triangles (T, 3, 3) [m] in the drum's frame as they are now.
            material: the mesh's wall material: its name (or index) among the pair table's
                wall materials (build the table with ``PairTable.build(..., mesh=NAME)``);
                None: the cylinder's.
            follows_drum: turn with the drum (its rpm, also when that changes); False: at
                ``rpm`` (0: at rest).
            rpm: the mesh's own rate about the axis [rpm] when it does not follow the drum.
            velocity: a constant translation [m/s] (not along a periodic axis).

        ValueError (nothing changed) for triangles that are degenerate or outside the drum,
        an unknown material, or a motion that is not finite. Replaces a mesh set before; the
        beads' mesh contact histories start again.
        """
        if not isinstance(mesh, Mesh):
            mesh = Mesh(check.as_array("mesh triangles", mesh), "triangles")
        follows_drum = check.boolean("follows_drum", follows_drum)
        if follows_drum and rpm is not None:
            raise ValueError("rpm is the mesh's own rate: give it only with follows_drum=False")
        own = 0.0 if rpm is None else check.real("rpm", rpm, unit="rpm", error=ValueError)
        v = check.as_array("velocity", velocity)
        if v.shape != (3,):
            raise ValueError(f"velocity must have 3 components [m/s], got shape {v.shape}")
        check.finite_rows("velocity", v.reshape(1, 3))
        wall = -1
        if material is not None:
            names = tuple(getattr(self._materials, "wall_materials", ()))
            if isinstance(material, str):
                if material not in names:
                    raise ValueError(
                        f"the mesh's material {material!r} is not a wall material of the pair "
                        f"table ({', '.join(names) or 'no pair table'}); build the table with "
                        "PairTable.build(..., mesh=NAME)"
                    )
                wall = names.index(material)
            else:
                wall = check.integer("material", material, 0)
        self._engine.set_mesh(
            mesh.triangles, follows_drum, own * 2.0 * np.pi / 60.0, tuple(float(c) for c in v), wall
        )
        self._mesh = mesh

    def clear_mesh(self) -> None:
        """Remove the mesh wall (and the beads' mesh contact histories)."""
        self._engine.clear_mesh()
        self._mesh = None

    @property
    def mesh(self) -> Any:
        """The mesh wall's :class:`tumbler.mesh.Mesh` as it was given (pose zero), or None."""
        return getattr(self, "_mesh", None)

    @property
    def mesh_info(self) -> dict[str, Any] | None:
        """The mesh's size, grid and motion (triangles, vertices, edges, grid cells, omega
        [rad/s], velocity [m/s], wall material), or None without a mesh."""
        return self._engine.mesh_info

    @property
    def mesh_pose(self) -> tuple[float, tuple[float, float, float]]:
        """(angle [rad] about z, shift (3,) [m]): where the mesh is now, from where it was given."""
        return self._engine.mesh_pose

    def set_mesh_pose(self, angle: float, shift: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        """Put the mesh where a checkpoint had it."""
        self._engine.set_mesh_pose(float(angle), tuple(float(c) for c in shift))

    def mesh_depths(self, centres: ArrayLike, radii: ArrayLike) -> NDArray[np.float64]:
        """(n,) the deepest overlap [m] of each of n spheres (centres (n, 3), radii (n,) [m],
        not beads of the run) with the mesh now, 0 where one touches none (all 0 without a
        mesh): for placing beads clear of it."""
        x = check.as_array("centres", centres)
        r = check.as_array("radii", radii)
        return self._engine.mesh_depths(
            np.ascontiguousarray(x, dtype=np.float64), np.ascontiguousarray(r, dtype=np.float64)
        )

    def mesh_contacts(self, i: int) -> list[dict[str, Any]]:
        """Bead i's contacts with the mesh now: point and normal (lab frame), depth [m],
        triangle, feature ("face", "edge", "vertex")."""
        return self._engine.mesh_contacts(check.integer("i", i, 0))

    @property
    def material(self) -> NDArray[np.int32]:
        """(N,) material id of each bead: its index among the pair table's particle
        materials. Read-only view."""
        return self._engine.material

    @property
    def drum(self) -> Drum:
        return self._drum

    @drum.setter
    def drum(self, drum: Drum) -> None:
        """Only the rotation rate can change during a run."""
        if not isinstance(drum, Drum):
            raise TypeError(f"drum must be a tumbler.Drum, got {type(drum).__name__}")
        if (drum.diameter, drum.length, drum.end_walls) != (
            self._drum.diameter,
            self._drum.length,
            self._drum.end_walls,
        ):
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
        n_steps = check.integer("n_steps", n_steps, 0, type_error=ValueError)
        if self.step_count + n_steps > MAX_STEPS:
            raise ValueError(
                f"n_steps = {n_steps} would take the step count past {MAX_STEPS} (the most the "
                "engine and its files count)"
            )
        if self.n_particles == 0 and n_steps > 0:
            raise ValueError("add particles before stepping")
        self._engine.step(n_steps)

    def run(self, duration: float, *, allow_large: bool = False) -> int:
        """Advance by ``duration`` seconds of simulated time, rounded to whole steps, in one C++
        call; returns the number of steps taken. A run that records observables or writes a
        file is :func:`tumbler.recording.run` (the simulation imports no writer).

        More than ``MAX_RUN_STEPS`` (1e9) steps of the current dt are refused with a
        ValueError naming dt and where it comes from (a k_n or dt typo would otherwise run
        for ever); ``allow_large=True`` runs them on purpose."""
        duration = check.real(
            "duration",
            duration,
            0.0,
            low_open=False,
            unit="s",
            type_error=ValueError,
            kind="a finite time",
        )
        allow_large = check.boolean("allow_large", allow_large)
        if self.n_particles == 0:
            raise ValueError("add particles (tumbler.setup.fill) before running")
        n = int(round(duration / self.dt))
        if self.step_count + n > MAX_STEPS:
            raise ValueError(
                f"duration = {duration!r} s is {n:.3g} steps of dt = {self.dt:.4g} s "
                f"({self._dt_origin()}): more than the engine can count (at most "
                f"{MAX_STEPS:.3g} steps)"
            )
        self.check_step_budget(n, f"duration = {duration!r} s", allow_large)
        self.step(n)
        return n

    def check_step_budget(self, n: int, what: str, allow_large: bool = False) -> None:
        """Refuse ``n`` steps of the current dt past ``MAX_RUN_STEPS`` (a k_n or dt typo would
        otherwise run for ever) with a ValueError naming ``what`` asked for them, dt and where
        it comes from, unless ``allow_large``. The runs, recorded runs and settling call it."""
        allow_large = check.boolean("allow_large", allow_large)
        if n > MAX_RUN_STEPS and not allow_large:
            raise ValueError(
                f"{what} is {n:.3g} steps of dt = {self.dt:.3g} s ({self._dt_origin()}): more "
                f"than MAX_RUN_STEPS = {MAX_RUN_STEPS:.0e}; shorten it or raise dt, or pass "
                "allow_large=True to run it anyway"
            )

    def _dt_origin(self) -> str:
        """Where dt comes from, for a message: the contact parameter that sets the automatic
        one (the contact time of the particles present), or the dt that was set."""
        if not self._engine.dt_is_automatic:
            return "set by dt"
        c = self._engine.contact
        stiffness = (
            f"youngs_modulus = {c.youngs_modulus:.3g} Pa"
            if c.law == "hertz_mindlin"
            else f"k_n = {c.k_n:.3g} N/m"
        )
        return (
            f"the automatic dt: contact time {self.contact_time():.3g} s of the lightest "
            f"particles, {stiffness}"
        )

    def set_clock(self, time: float = 0.0, step: int = 0) -> None:
        """Set the simulated time [s] and the step count (``tumbler.setup.settle`` starts the
        clock of the run at 0 this way); the state is unchanged."""
        time = check.real("time", time, unit="s")
        step = check.integer("step", step, 0, MAX_STEPS)
        self._engine.set_time(time, step)

    # ----------------------------------------------------------------- state in and out
    def state(self) -> SimulationState:
        """A copy of everything that changes as the simulation runs (see
        :class:`SimulationState`), in the engine's row order: every per-particle field the
        engine declares with role state or evaluation (:data:`STATE_FIELDS`), the wall and
        pair springs and the clock. :meth:`from_state` builds a Simulation that continues from
        it bitwise (the mesh wall too: its triangles, motion and pose)."""
        e = self._engine
        end0, end1 = e.end_wall_springs
        pairs, pair_springs = e.pair_springs
        particles = {f.view: np.array(getattr(e, f.view), dtype=f.dtype) for f in STATE_FIELDS}
        return SimulationState(
            **particles,
            wall_springs=np.array(e.wall_springs),
            end_wall_springs=np.stack([np.array(end0), np.array(end1)]),
            time=float(e.time),
            step=int(e.step_count),
            dt=float(e.dt),
            pair_spring_pairs=np.array(pairs, dtype=np.int64),
            pair_springs=np.array(pair_springs),
            **self._mesh_state(),
        )

    def _mesh_state(self) -> dict[str, np.ndarray | None]:
        """The mesh wall's part of the state: its triangles as given, its motion
        (follows_drum, omega [rad/s], velocity (3) [m/s], wall material) and its pose (angle
        [rad], shift (3) [m]); all None without a mesh."""
        info = self._engine.mesh_info
        if info is None:
            return {"mesh_triangles": None, "mesh_motion": None, "mesh_pose": None}
        angle, shift = self._engine.mesh_pose
        motion = [
            float(info["follows_drum"]),
            info["omega"],
            *info["velocity"],
            float(info["wall_material"]),
        ]
        return {
            "mesh_triangles": np.array(self.mesh.triangles),
            "mesh_motion": np.array(motion, dtype=np.float64),
            "mesh_pose": np.array([angle, *shift], dtype=np.float64),
        }

    @classmethod
    def from_state(
        cls, state: SimulationState, drum: Drum, contact: ContactParams | None = None, **options
    ) -> Simulation:
        """A Simulation in ``state`` (from :meth:`state`, or read from a checkpoint) that
        continues bitwise as the one it was taken from: the same row order, images, wall
        springs, masses (densities chosen so that the engine's masses come out bitwise equal),
        clock and time step (fixed at ``state.dt``), the tangential springs between beads (a
        law with pair history, Hertz-Mindlin), and the forces and torques of the last
        evaluation (not evaluated again: that would advance the wall springs a second time).

        Every per-particle field of :data:`STATE_FIELDS` is restored: those
        :meth:`add_particles` takes through it, the forces and torques through the engine's
        ``restore_forces``, the ids and images through their setters (``set_ids``,
        ``set_images``: any field with a setter ``set_<view>``), every other one by copy
        (``set_particle_field``: the fields declared later, such as the mesh wall's contact
        history). A field that is None in ``state`` keeps the value the engine gives an added
        particle (none recorded: a checkpoint written before the field existed); forces and
        torques that are None are evaluated at the first step. A field the engine cannot be
        given is refused (ValueError), unless it already holds the value; so is one that does
        not come back bitwise.

        Args:
            state: the state. drum, contact: as for the constructor.
            options: the constructor's other arguments (gravity, seed, threads, skin,
                sort_every...); pass the original ones for a bitwise continuation. ``dt`` is
                the state's.
        """
        if not isinstance(state, SimulationState):
            raise TypeError(f"state must be a tumbler.SimulationState, got {type(state).__name__}")
        if "dt" in options:
            raise TypeError("from_state takes dt from the state")
        n = len(state.radii)
        given: dict[str, np.ndarray] = {}
        for f in STATE_FIELDS:
            value = getattr(state, f.view)
            if value is None:
                continue
            a = np.asarray(value)
            if a.shape != f.shape(n):
                raise ValueError(f"state.{f.view} must have shape {f.shape(n)}, got {a.shape}")
            given[f.name] = a
        ids = given.get("id")
        if ids is not None and not np.array_equal(np.sort(ids), np.arange(n)):
            raise ValueError(f"state.ids must be a permutation of 0..{n - 1}")
        if ("force" in given) != ("torque" in given):
            raise ValueError(
                "state.forces and state.torques are restored together: give both or neither"
            )
        sim = cls(drum, contact, **options)
        sim.add_particles(
            given["position"],
            given["radius"],
            species=given.get("species", 0),
            density=_density_for(given["mass"], given["radius"]),
            velocities=given.get("velocity"),
            angular_velocities=given.get("angular_velocity"),
            material=given.get("material", 0),
        )
        if not np.array_equal(np.asarray(sim.masses), given["mass"]):
            raise RuntimeError("could not restore the bead masses bitwise")
        e = sim._engine
        if state.mesh_triangles is not None:  # before the beads' mesh histories: it clears them
            motion = np.asarray(state.mesh_motion, dtype=np.float64)
            pose = np.asarray(state.mesh_pose, dtype=np.float64)
            if motion.shape != (6,) or pose.shape != (4,):
                raise ValueError("state.mesh_motion must have 6 values and state.mesh_pose 4")
            e.set_mesh(
                np.ascontiguousarray(state.mesh_triangles, dtype=np.float64),
                bool(motion[0]),
                float(motion[1]),
                tuple(float(v) for v in motion[2:5]),
                int(motion[5]),
            )
            e.set_mesh_pose(float(pose[0]), tuple(float(v) for v in pose[1:]))
            sim._mesh = Mesh(state.mesh_triangles, "checkpoint")
        for f in STATE_FIELDS:  # the fields add_particles and restore_forces do not take
            if f.name not in given or f.name in _ADDED or f.name in _RESTORED_FORCES:
                continue
            value = np.ascontiguousarray(given[f.name], dtype=f.dtype)
            setter = getattr(e, f"set_{f.view}", None)
            if setter is not None:  # its own setter (ids, images), validated
                setter(value)
                continue
            try:
                copy = getattr(e, "set_particle_field", None)
                if copy is None:
                    raise ValueError(f"the engine cannot be given the particle field {f.name}")
                copy(f.name, value)  # the fields restored by copy
            except ValueError:
                if not np.array_equal(getattr(e, f.view), value):
                    raise
                # the value an added particle has already: nothing to restore
        e.set_wall_springs(
            np.ascontiguousarray(state.wall_springs),
            np.ascontiguousarray(state.end_wall_springs[0]),
            np.ascontiguousarray(state.end_wall_springs[1]),
        )
        pairs = np.asarray(state.pair_spring_pairs, dtype=np.int64).reshape(-1, 2)
        if len(pairs):  # a law without pair history has none (and takes none)
            if pairs.min() < 0 or pairs.max() >= n:
                raise ValueError(f"state.pair_spring_pairs must be rows in 0..{n - 1}")
            springs = np.ascontiguousarray(state.pair_springs, dtype=np.float64)
            e.set_pair_springs(pairs.astype(np.int32), springs)
        e.set_dt(float(state.dt))
        e.set_time(float(state.time), int(state.step))
        if "force" in given:  # last: nothing may invalidate them
            e.restore_forces(given["force"], given["torque"])
        # Every field given comes back bitwise (positions: add_particles wraps z on a periodic
        # axis; those of state() are wrapped already, and the tests compare them too).
        for f in STATE_FIELDS:
            if f.name in given and f.name != "position":
                if not np.array_equal(np.asarray(getattr(e, f.view)), given[f.name]):
                    raise ValueError(f"state.{f.view} did not come back bitwise in the engine")
        return sim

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
    def images(self) -> NDArray[np.int64]:
        """(N,) periodic images crossed along z (0 with end walls). Read-only view."""
        return self._engine.images

    @property
    def wall_springs(self) -> NDArray[np.float64]:
        """(N, 3) stretch of each particle's static-friction spring at the cylinder wall [m]."""
        return self._engine.wall_springs

    @property
    def end_wall_springs(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Two (N, 3) arrays: the springs at the end walls z = -L/2 and z = +L/2 [m] (zero on
        a periodic axis). Read-only views."""
        return self._engine.end_wall_springs

    @property
    def gravity(self) -> NDArray[np.float64]:
        """Gravitational acceleration (3,) [m/s^2]."""
        return np.array(self._engine.gravity)

    def contact_time(self) -> float:
        """Smallest contact time of the pairs present [s] (docs/model.md, "Time step and
        blow-ups"); dt defaults to 1/25 of it."""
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


def _material_ids(material: ArrayLike | int, n: int, n_materials: int) -> np.ndarray | None:
    """(n,) int32 material ids checked against the table's n_materials, or None for all 0."""
    m = np.asarray(material)
    if m.dtype.kind not in "iu" or (m.ndim == 0 and isinstance(material, bool)):
        raise TypeError(f"material must be integer ids, got {material!r}")
    if m.ndim == 0:
        if int(m) == 0:
            return None  # the engine's default: every bead of material 0
        m = np.full(n, int(m))
    if m.shape != (n,):
        raise ValueError(f"material must be one id or have shape ({n},), got {m.shape}")
    bad = np.flatnonzero((m < 0) | (m >= n_materials))
    if bad.size:
        raise ValueError(
            f"material[{bad[0]}] = {m[bad[0]]} is not a material of the pair table "
            f"(ids 0 to {n_materials - 1})"
        )
    return np.ascontiguousarray(m, dtype=np.int32)


@dataclass(frozen=True)
class ParticleField:
    """One per-particle field as the engine declares it (``ParticleState::for_each_field``,
    listed by ``_core.particle_fields()``)."""

    name: str  #: its C++ and checkpoint name ("position")
    view: str  #: the Engine's numpy view and the SimulationState attribute ("positions")
    components: int  #: values per particle: 1 (an (N,) array) or more (N, components)
    role: str  #: "state", "evaluation" (the last force evaluation) or "derived" (not stored)
    dtype: np.dtype

    def shape(self, n: int) -> tuple[int, ...]:
        """The array's shape for ``n`` particles: (n,) for one component, else (n, components)."""
        return (n,) if self.components == 1 else (n, self.components)


#: Every per-particle field the engine declares, in its order.
PARTICLE_FIELDS: tuple[ParticleField, ...] = tuple(
    ParticleField(f["name"], f["view"], int(f["components"]), f["role"], np.dtype(f["dtype"]))
    for f in _core.particle_fields()
)
#: The fields a :class:`SimulationState` and a checkpoint hold: every declared field but the
#: derived ones (roles state and evaluation; a role declared later is held too).
STATE_FIELDS: tuple[ParticleField, ...] = tuple(f for f in PARTICLE_FIELDS if f.role != "derived")
#: The fields :meth:`Simulation.add_particles` takes (mass through the density), and those the
#: engine's restore_forces takes (last); from_state gives any other through ``set_<view>``.
_ADDED = frozenset(
    {"position", "radius", "mass", "species", "velocity", "angular_velocity", "material"}
)
_RESTORED_FORCES = frozenset({"force", "torque"})
#: The fields a state cannot do without (add_particles needs them).
_REQUIRED = frozenset({"position", "radius", "mass"})


class _StateMethods:
    """What :class:`SimulationState` has besides its fields."""

    @property
    def n_particles(self) -> int:
        return len(self.radii)  # type: ignore[attr-defined]

    def particle_arrays(self) -> dict[str, np.ndarray | None]:
        """The per-particle fields (:data:`STATE_FIELDS`) by their declared name."""
        return {f.name: getattr(self, f.view) for f in STATE_FIELDS}


_STATE_DOC = """Everything that changes as a :class:`Simulation` runs, in the engine's row order:
    what :meth:`Simulation.state` returns, what checkpoints store and what
    :meth:`Simulation.from_state` restores. Arrays are copies. Row k holds particle ``ids[k]``
    (its index in the order of addition); files store the rows in id order. A dataclass; its
    arguments are keywords.

    Its per-particle attributes are the engine's declaration (:data:`STATE_FIELDS`: every
    field of ``_core.particle_fields()`` of role state or evaluation, by its view's name): a
    field added in C++ is an attribute here, and in the checkpoints, with no change in Python.
    An array has shape (N,) for a field of one component and (N, components) otherwise, and
    the declared dtype. Those declared today:

        positions: (N, 3) centres [m] (z wrapped on a periodic axis).
        velocities: (N, 3) [m/s]. angular_velocities: (N, 3) spins [rad/s].
        forces: (N, 3) [N] and torques: (N, 3) [N m] of the last evaluation.
        radii: (N,) [m]. masses: (N,) [kg]. species: (N,) int32 labels.
        material: (N,) int32 material ids (indices into the pair table's particle materials).
        images: (N,) int64 periodic images crossed along z.
        ids: (N,) int64 particle id of each row.

    positions, radii and masses are required; any other per-particle attribute may be None:
    not recorded (a checkpoint written before the field existed), the value the engine gives
    an added particle (material 0, no image, rows in the order of the ids...; forces and
    torques: evaluated at the first step).

    The other attributes:
        wall_springs: (N, 3) static-friction springs at the cylinder [m].
        end_wall_springs: (2, N, 3) the springs at the end walls z = -L/2 and +L/2 [m].
        time: simulated time [s]. step: step count. dt: time step [s].
        pair_spring_pairs: (m, 2) int64 rows (i, j) of the bead pairs with a tangential spring
            (Hertz-Mindlin's Mindlin spring; none for the linear law, whose friction between
            beads has no history). pair_springs: (m, 3) their springs, the tangential
            displacement of i relative to j [m]. A pair not listed has none (m = 0: none).
        mesh_triangles: (T, 3, 3) the mesh wall's triangles as given [m] (pose zero), or None
            (no mesh). mesh_motion: (6,) follows_drum (1 or 0), omega [rad/s] about z, velocity
            (3) [m/s], wall material (-1: the cylinder's). mesh_pose: (4,) the angle [rad] it
            has turned and the shift (3) [m] it has moved since it was given.
    """


def _state_class() -> type:
    """SimulationState: a dataclass of the declared fields (:data:`STATE_FIELDS`) and the
    state that is not per particle."""
    per_particle: list[tuple] = [
        (f.view, np.ndarray)
        if f.name in _REQUIRED
        else (f.view, "np.ndarray | None", field(default=None))
        for f in STATE_FIELDS
    ]
    others: list[tuple] = [
        ("wall_springs", np.ndarray),
        ("end_wall_springs", np.ndarray),
        ("time", float),
        ("step", int),
        ("dt", float),
        (
            "pair_spring_pairs",
            np.ndarray,
            field(default_factory=lambda: np.zeros((0, 2), np.int64)),
        ),
        ("pair_springs", np.ndarray, field(default_factory=lambda: np.zeros((0, 3)))),
        ("mesh_triangles", "np.ndarray | None", field(default=None)),
        ("mesh_motion", "np.ndarray | None", field(default=None)),
        ("mesh_pose", "np.ndarray | None", field(default=None)),
    ]
    names = [spec[0] for spec in per_particle + others]
    if len(set(names)) != len(names):  # a field declared under a name the state already uses
        raise ImportError(
            f"the engine declares a per-particle field whose view name clashes "
            f"with SimulationState's: {sorted(names)}"
        )
    cls = make_dataclass(
        "SimulationState", per_particle + others, bases=(_StateMethods,), kw_only=True
    )
    cls.__module__ = __name__  # where pickle finds it (make_dataclass's module= is 3.12's)
    cls.__doc__ = _STATE_DOC
    return cls


if TYPE_CHECKING:

    class SimulationState(_StateMethods):
        """Type checkers' view: the attributes are generated from the engine's declaration."""

        def __init__(self, **fields: Any) -> None: ...
        def __getattr__(self, name: str) -> Any: ...
        def __setattr__(self, name: str, value: Any) -> None: ...

else:
    SimulationState = _state_class()


def _density_for(mass: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Densities that make the engine's mass = rho (4/3) pi r r r come out bitwise as ``mass``."""
    factor = (4.0 / 3.0) * math.pi
    rho = mass / (factor * radius**3)
    for _ in range(8):
        back = rho * (4.0 / 3.0) * math.pi * radius * radius * radius
        wrong = back != mass
        if not wrong.any():
            return rho
        rho = np.where(wrong, np.nextafter(rho, np.where(back < mass, np.inf, -np.inf)), rho)
    return rho
