"""An experiment: a Simulation built from a :class:`tumbler.presets.Config`, with what its
set-up reported, run as the config says.

>>> experiment = tumbler.from_config(tumbler.presets.quick(), threads=2)
>>> experiment.settle()
>>> result = experiment.run(output="quick.h5")   # the config's duration, samples and frames

The config, the fill report and the settle report are fields of the :class:`Experiment`; the
:class:`tumbler.Simulation` it holds knows nothing of them. Its recorded runs store the config
and the settle report in their files, and :func:`load` rebuilds an Experiment from a file's
checkpoint.

Settle once, run many cases from the same bed: ``from_config(cfg, start_from="settled.h5")``
takes the beads of a frame of another run's file (frame 0 of any run is its settled bed; the
last frame by default) instead of filling, and applies the config's drum rotation, contact law
(friction, restitution, stiffness, materials), time step and run; the file it writes records
where the bed came from (``parameters/start_from``).

>>> base = tumbler.from_config(cfg); base.settle(); base.run(output="settled.h5")
>>> for rpm in (5, 10, 20):
...     case = cfg.copy(); case.drum.rpm = rpm
...     tumbler.from_config(case, start_from="settled.h5", start_frame=0).run(
...         output=f"rpm{rpm}.h5")

A config may also fill the drum from a coordinates file (``[fill] from_file``: a bed settled in
another code, :mod:`tumbler.setup.coordinates`): ``from_config`` reads it (the config's
validation has checked it already), adds its beads with the densities and materials of their
species, and relaxes it for ``[fill] relax`` seconds if asked; :attr:`Experiment.fill_report`
is then a :class:`tumbler.setup.coordinates.FileFillReport`. Unlike ``start_from`` the beads are
then settled as a filled bed is, and nothing but the file's rows is taken from outside.

With ``[regions.NAME]`` tables the run also records, at every sample, the beads of each
material in each region and the centre of mass of each material
(:class:`tumbler.recording.RegionCounts`, :class:`tumbler.recording.CentresOfMass`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tumbler import validation as check
from tumbler.drum import Drum
from tumbler.io.hdf5 import HDF5Output, Trajectory, load_checkpoint
from tumbler.io.locking import OutputLock
from tumbler.presets.config import Config, ConfigError
from tumbler.recording import (
    CentresOfMass,
    Observer,
    RegionCounts,
    RunResult,
    TerminateAsInterrupt,
    default_observers,
    run,
    usable_filling_fraction,
)
from tumbler.setup.coordinates import FileFillReport, relax
from tumbler.setup.filling import FillReport, SettleReport, settle
from tumbler.setup.filling import fill as fill_drum  # from_config's argument fill is a flag
from tumbler.simulation import Simulation, _density_for


@dataclass(frozen=True)
class StartFrom:
    """Where the beads of a run started from (:func:`from_config`'s ``start_from``): a frame of
    another run's file. Stored in the run's file as the attributes of ``parameters/start_from``.

    Attributes:
        source: the file (absolute path). frame: the frame's index in it (>= 0).
        time: the frame's time in the source run [s]. step: its step.
        velocities: the velocities and angular velocities were taken too (else zero).
        n_particles: beads taken.
        source_git_commit, source_tumbler_version, source_created: the source file's
            provenance (``parameters`` attributes ``git_commit``, ``tumbler_version``,
            ``created``).
        source_status: the source run's status ("complete", "interrupted"...).
        source_config: the name of the source's config ("" if it stores none).
        config_from_source: the keys of the run's config taken from the source's config so
            that it describes the beads: "mixture", "fill", "seed" (empty if the source stores
            no config).
        source_filling_fraction: the filling fraction the source's settling measured (q's, as
            :meth:`Experiment.filling_fraction` says); None if the source was not settled.
    """

    source: str
    frame: int
    time: float
    step: int
    velocities: bool
    n_particles: int
    source_git_commit: str
    source_tumbler_version: str
    source_created: str
    source_status: str
    source_config: str
    config_from_source: str
    source_filling_fraction: float | None = None

    def attrs(self) -> dict[str, Any]:
        """The HDF5 attributes (a value None is left out)."""
        return {k: v for k, v in asdict(self).items() if v is not None}

    @classmethod
    def from_attrs(cls, attrs) -> StartFrom:
        """From a file's ``parameters/start_from`` attributes."""
        names = {f.name for f in dataclasses.fields(cls)}
        values = {k: (v.item() if hasattr(v, "item") else v) for k, v in attrs.items()}
        return cls(**{k: v for k, v in values.items() if k in names})

    def __str__(self) -> str:
        taken = "positions and velocities" if self.velocities else "positions (at rest)"
        return (
            f"{self.n_particles} beads from {self.source}, frame {self.frame} (t = "
            f"{self.time:.4g} s): {taken}"
        )


@dataclass
class Experiment:
    """A Simulation and the config it was built from.

    Attributes:
        simulation: the :class:`tumbler.Simulation`.
        config: the validated :class:`tumbler.presets.Config` (a copy of the one given).
        fill_report: what the fill placed (:class:`tumbler.setup.FillReport`; from a
            coordinates file, ``[fill] from_file``, a :class:`tumbler.setup.coordinates.
            FileFillReport`), or None (built with ``fill=False``, or loaded from a file).
        settle_report: how :meth:`settle` left the bed (:class:`tumbler.setup.SettleReport`),
            or None before it.
        start_from: where the beads came from (:class:`StartFrom`), for an experiment built
            with ``from_config(..., start_from=...)``; None for a filled one.
    """

    simulation: Simulation
    config: Config
    fill_report: FillReport | FileFillReport | None = None
    settle_report: SettleReport | None = None
    start_from: StartFrom | None = None

    def settle(self, **options) -> SettleReport:
        """:func:`tumbler.setup.settle` with the config's ``[settle]`` values (``options``
        override them); the report is kept as :attr:`settle_report`."""
        s = self.config.settle
        options = {
            "max_time": s.max_time,
            "tolerance": s.tolerance,
            "check_interval": s.check_interval,
            "allow_large": self.config.engine.allow_large,
            **options,
        }
        with TerminateAsInterrupt():  # a SIGTERM while settling: as Ctrl-C, with a message
            self.settle_report = settle(self.simulation, **options)
        return self.settle_report

    def filling_fraction(self) -> float | None:
        """The filling fraction the order parameter q uses: the one measured by :meth:`settle`,
        else (a bed from another run, :attr:`start_from`) the one the source's settling
        measured, else the config's target, else None (q measures the bed at its first
        sample). The config's target does not describe a bed from another run: None there."""
        report = self.settle_report
        if report is not None and math.isfinite(report.filling_fraction):
            return usable_filling_fraction(report.filling_fraction)
        if self.start_from is not None:
            f = self.start_from.source_filling_fraction
            return usable_filling_fraction(f) if f is not None and math.isfinite(f) else None
        return self.config.fill.filling_fraction

    def observers(self) -> list[Observer]:
        """The default observers (:func:`tumbler.recording.default_observers`) with the
        config's ``run.n_shells`` and :meth:`filling_fraction`; with ``[regions]``, also the
        beads per region (:class:`tumbler.recording.RegionCounts`) and the centres of mass
        (:class:`tumbler.recording.CentresOfMass`), per material when the config's species
        are of different materials, else per species (one material tells nothing apart)."""
        obs = default_observers(self.simulation, self.config.run.n_shells, self.filling_fraction())
        if self.config.regions:
            by = self.grouping()
            obs.append(RegionCounts(self.config.regions, by=by))
            obs.append(CentresOfMass(by=by))
        return obs

    def grouping(self) -> str:
        """What the region observables count by: "material" when the config's species are of
        different materials (the community benchmark's M1 and M2), else "species"."""
        cfg = self.config
        if cfg.uses_materials() and len(set(cfg.pair_table().species_materials)) > 1:
            return "material"
        return "species"

    def run(
        self,
        duration: float | None = None,
        output: str | Path | None = None,
        *,
        sample_interval: float | None = None,
        observers=None,
        frame_every: int | None = None,
        progress: bool = True,
        author: str | None = None,
        lock: OutputLock | None = None,
    ) -> RunResult:
        """A recorded run (:func:`tumbler.recording.run`) with the config's defaults.

        Args:
            duration: simulated time [s]; default ``run.duration``.
            output: the HDF5 file to write (:class:`tumbler.io.HDF5Output`, which also stores
                the config, the settle report and :attr:`start_from`), or None (samples in
                memory only). Its folder is created if missing, as Python users expect (the
                command line refuses a missing folder unless given ``--mkdir``).
            sample_interval: [s]; default ``run.sample_interval``.
            observers: default :meth:`observers`.
            frame_every: default ``run.frame_every``.
            progress: show the progress bar. author: the file's H5MD author.
            lock: the output's lock, if the caller holds it already.
        """
        r = self.config.run
        out = None
        if output is not None:
            start = None if self.start_from is None else self.start_from.attrs()
            out = HDF5Output(
                output,
                author=author,
                config=self.config,
                settle_report=self.settle_report,
                lock=lock,
                start_from=start,
            )
        return run(
            self.simulation,
            r.duration if duration is None else duration,
            sample_interval=r.sample_interval if sample_interval is None else sample_interval,
            observers=self.observers() if observers is None else observers,
            output=out,
            frame_every=r.frame_every if frame_every is None else frame_every,
            progress=progress,
            allow_large=self.config.engine.allow_large,
        )


def build(config: Config, threads: int = 1) -> Simulation:
    """The empty :class:`tumbler.Simulation` of a validated ``config``: its drum, contact law,
    pair table (with materials), mesh wall ([mesh]), seed, time step, ``engine.skin`` and
    ``engine.sort_every`` (rows reordered by cell: index particles through ``sim.ids``; files
    are written in id order)."""
    d = config.drum
    contact = type(config.contact)(**asdict(config.contact))
    drum = Drum(d.diameter, d.length, d.rpm, d.end_walls)
    materials = config.pair_table() if config.uses_materials() else None
    sim = Simulation(
        drum,
        contact,
        gravity=(0.0, -config.gravity, 0.0),
        seed=config.seed,
        threads=threads,
        dt=config.dt,
        sort_every=config.engine.sort_every,
        skin=config.engine.skin,
        materials=materials,
    )
    mesh = config.mesh.build(config.drum)
    if mesh is not None:
        m = config.mesh
        try:
            sim.set_mesh(
                mesh,
                material=m.material,
                follows_drum=m.follows_drum,
                rpm=m.rpm,
                velocity=m.velocity,
            )
        except ValueError as err:
            raise ConfigError(f"[mesh] {mesh.source}: {err}") from None
    return sim


def from_config(
    config: Config,
    threads: int = 1,
    fill: bool = True,
    *,
    start_from: str | Path | None = None,
    start_frame: int | None = None,
    start_time: float | None = None,
    start_velocities: bool = False,
) -> Experiment:
    """An :class:`Experiment` built from ``config`` and, with ``fill``, filled by it (ready to
    :meth:`Experiment.settle`), or holding the beads of another run's frame (``start_from``).

    Args:
        config: the experiment (validated again here, and copied).
        threads: engine threads.
        fill: fill the drum as the config says (``fill`` section: the generated fill, or the
            beads of ``fill.from_file``, relaxed for ``fill.relax`` s); False: empty. Not used
            with ``start_from``.
        start_from: a run's HDF5 file: start from the beads of one of its frames instead of
            filling (no settling needed: frame 0 of a run is its settled bed). Their
            positions, radii, species and masses are the file's (the mixture is the file's:
            the run's config takes the source config's ``[mixture]``, ``[fill]`` and
            ``seed``, so that it describes them); everything else is the config's: the drum's
            rotation, the contact law and its parameters (friction, restitution, stiffness,
            Young's modulus), dt (None: from the new contact law), settling, the run. The
            source's drum must be the config's (diameter, length, end walls), else ValueError.
            The clock starts at 0; the wall and pair springs start unloaded and the periodic
            images at 0. :attr:`Experiment.start_from` records where the beads came from, and
            the run's file stores it.
        start_frame: the frame's index (negative: from the end); default the last frame.
        start_time: the frame nearest to this time [s] instead, which must lie within the
            source's frames (:func:`frame_at_time`); not with ``start_frame``.
        start_velocities: take the frame's velocities and angular velocities too (default:
            the beads start at rest).
    """
    if not isinstance(config, Config):
        raise TypeError(f"config must be a tumbler.presets.Config, got {type(config).__name__}")
    cfg = config.copy().validate()
    if start_from is not None:
        return _from_bed(cfg, threads, start_from, start_frame, start_time, start_velocities)
    for name, value in (("start_frame", start_frame), ("start_time", start_time)):
        if value is not None:
            raise ValueError(f"{name} selects a frame of start_from, which is not given")
    if start_velocities is not False:
        raise ValueError("start_velocities takes the velocities of start_from, which is not given")
    experiment = Experiment(build(cfg, threads), cfg)
    if fill and cfg.fill.from_file is not None:
        experiment.fill_report = _fill_from_file(experiment.simulation, cfg)
    elif fill:
        mixture = cfg.to_mixture()
        fc = cfg.fill
        counts = None if fc.n_small is None else (fc.n_small, fc.n_large)
        experiment.fill_report = fill_drum(
            experiment.simulation, mixture, fc.filling_fraction, fc.arrangement, fc.packing, counts
        )
    return experiment


def _fill_from_file(sim: Simulation, cfg: Config) -> FileFillReport:
    """The beads of ``cfg.fill.from_file`` added to ``sim`` (each of its species' density and
    material), relaxed for ``fill.relax`` seconds if asked."""
    bed = cfg.file_bed()  # ConfigError for a missing or bad file, before anything is added
    beads = bed.beads
    mixture = cfg.to_mixture()
    density = np.array([s.density for s in mixture.species])[beads.species]
    material = 0
    if cfg.uses_materials():
        material = np.array([s.material for s in mixture.species], np.int32)[beads.species]
    positions = beads.positions
    jitter = cfg.fill.file_option("jitter")
    if jitter > 0:  # the seed's numbers: runs that differ by a perturbation of this size
        positions = positions + sim.rng.uniform(-jitter, jitter, positions.shape)
    sim.add_particles(
        positions, beads.radii, species=beads.species, density=density, material=material
    )
    relaxation = None
    duration = cfg.fill.file_option("relax")
    if duration > 0:
        relaxation = relax(sim, duration, allow_large=cfg.engine.allow_large)
    return FileFillReport(
        str(beads.path), bed.counts, sim.n_particles, bed.species_from, bed.check, relaxation
    )


def frame_at_time(trajectory: Trajectory, time: float, name: str = "time") -> int:
    """The index of the frame of ``trajectory`` nearest to ``time`` [s], which must lie within
    its frames, [t_first - h, t_last + h] with h half the sample interval: a time outside
    the run is a mistake (a time in the wrong unit, the wrong file), not a request for the
    nearest end. ValueError naming ``name`` and the file's time range otherwise."""
    t = trajectory.frame_times
    if len(t) == 0:
        raise ValueError(f"{trajectory.path} holds no frame")
    time = check.real(name, time, unit="s")
    half = 0.5 * float(trajectory.file["parameters/run"].attrs["sample_interval"])
    if not t[0] - half <= time <= t[-1] + half:
        given = f"{name} {time:g}" if name.startswith("-") else f"{name} = {time:g}"
        raise ValueError(
            f"{given} s is outside the frames of {trajectory.path}: t = "
            f"{t[0]:.6g} .. {t[-1]:.6g} s ({len(t)} frames)"
        )
    return trajectory.frame_index(time)


def _same(a: float, b: float) -> bool:
    return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)


def _from_bed(cfg: Config, threads: int, path, frame, time, velocities) -> Experiment:
    """from_config's ``start_from``: the beads of a frame of ``path`` under ``cfg``."""
    if not isinstance(path, (str, Path)):
        raise TypeError(f"start_from must be a run file's path, got {type(path).__name__}")
    velocities = check.boolean("start_velocities", velocities)
    if frame is not None and time is not None:
        raise ValueError("give start_frame or start_time, not both")
    path = Path(path)
    with Trajectory(path) as tr:
        n = tr.n_frames
        if n == 0:
            raise ValueError(f"start_from: {path} holds no frame")
        if time is not None:
            k = frame_at_time(tr, time, "start_time")
        else:
            k = -1 if frame is None else check.integer("start_frame", frame)
            if not -n <= k < n:
                raise ValueError(
                    f"start_frame = {k}: {path} holds {n} frames (0 .. {n - 1}, "
                    "or negative from the end)"
                )
            k %= n
        d = tr.file["parameters/drum"].attrs
        drum = (float(d["diameter"]), float(d["length"]), bool(d["end_walls"]))
        want = (cfg.drum.diameter, cfg.drum.length, cfg.drum.end_walls)
        if not (_same(drum[0], want[0]) and _same(drum[1], want[1]) and drum[2] == want[2]):
            raise ValueError(
                f"start_from: {path} holds beads of a drum D = {drum[0]:g} m, L = {drum[1]:g} m"
                f"{' with end walls' if drum[2] else ''}, but the config's is D = {want[0]:g} m, "
                f"L = {want[1]:g} m{' with end walls' if want[2] else ''}: a bed is only "
                "taken into the same drum (drum.diameter, drum.length, drum.end_walls)"
            )
        bed = {
            "positions": tr.position(k),
            "radii": tr.radii,
            "species": tr.species,
            "masses": tr.masses,
        }
        if velocities:
            bed["velocities"] = tr.velocity(k)
            if tr.has_angular_velocities:  # files from before frames held them: spin 0
                bed["angular_velocities"] = tr.angular_velocity(k)
        source_cfg = Config.from_trajectory(tr)
        settled = tr.settle_report
        par = tr.file["parameters"]
        start = StartFrom(
            source=str(path.resolve()),
            frame=int(k),
            time=float(tr.frame_times[k]),
            step=int(tr.beads["position/step"][k]),
            velocities=velocities,
            n_particles=tr.n_particles,
            source_git_commit=str(par.attrs["git_commit"]),
            source_tumbler_version=str(par.attrs["tumbler_version"]),
            source_created=str(par.attrs.get("created", "")),
            source_status=tr.status,
            source_config="" if source_cfg is None else source_cfg.name,
            config_from_source="" if source_cfg is None else "mixture, fill, seed",
            source_filling_fraction=None if settled is None else settled.filling_fraction,
        )
    if source_cfg is not None:  # the beads are the source's: so is what describes them
        # (a source filled from a file: the beads are the source run's, its file is not read)
        cfg = dataclasses.replace(
            cfg, mixture=source_cfg.mixture, fill=source_cfg.fill, seed=source_cfg.seed
        ).validate(read_files=False)
    sim = build(cfg, threads)
    # The masses bitwise as the file's (the densities that give them back, as from_state does).
    # each bead the material its species has in the new config's pair table
    material = (
        np.asarray(cfg.pair_table().species_materials, np.int32)[bed["species"]]
        if cfg.uses_materials()
        else 0
    )
    sim.add_particles(
        bed["positions"],
        bed["radii"],
        species=bed["species"],
        density=_density_for(bed["masses"], bed["radii"]),
        velocities=bed.get("velocities"),
        angular_velocities=bed.get("angular_velocities"),
        material=material,
    )
    if not np.array_equal(np.asarray(sim.masses), bed["masses"]):  # pragma: no cover
        raise RuntimeError(f"could not take the bead masses of {path} bitwise")
    return Experiment(sim, cfg, start_from=start)


def load(path: str | Path, threads: int = 1) -> Experiment:
    """The :class:`Experiment` of a run's file, in the state of its last checkpoint
    (:func:`tumbler.io.load_checkpoint`), with the config, settle report and
    :class:`StartFrom` the file stores.
    ValueError if the file stores no config (a run not started from one)."""
    threads = check.integer("threads", threads, 1, type_error=ValueError)
    with Trajectory(path) as tr:
        config = Config.from_trajectory(tr)
        report = tr.settle_report
        start = tr.file["parameters"].get("start_from")
        start = None if start is None else StartFrom.from_attrs(start.attrs)
    if config is None:
        raise ValueError(
            f"{path} stores no config: load its Simulation with tumbler.io.load_checkpoint"
        )
    return Experiment(
        load_checkpoint(path, threads=threads), config, settle_report=report, start_from=start
    )
