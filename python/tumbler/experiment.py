"""An experiment: a Simulation built from a :class:`tumbler.presets.Config`, with what its
set-up reported, run as the config says.

>>> experiment = tumbler.from_config(tumbler.presets.quick(), threads=2)
>>> experiment.settle()
>>> result = experiment.run(output="quick.h5")   # the config's duration, samples and frames

The config, the fill report and the settle report are fields of the :class:`Experiment`; the
:class:`tumbler.Simulation` it holds knows nothing of them. Its recorded runs store the config
and the settle report in their files, and :func:`load` rebuilds an Experiment from a file's
checkpoint.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

from tumbler import validation as check
from tumbler.drum import Drum
from tumbler.io.hdf5 import HDF5Output, Trajectory, load_checkpoint
from tumbler.io.locking import OutputLock
from tumbler.presets.config import Config
from tumbler.recording import (
    Observer,
    RunResult,
    default_observers,
    run,
    usable_filling_fraction,
)
from tumbler.setup.filling import FillReport, SettleReport, settle
from tumbler.setup.filling import fill as fill_drum  # from_config's argument fill is a flag
from tumbler.simulation import Simulation


@dataclass
class Experiment:
    """A Simulation and the config it was built from.

    Attributes:
        simulation: the :class:`tumbler.Simulation`.
        config: the validated :class:`tumbler.presets.Config` (a copy of the one given).
        fill_report: what the fill placed (:class:`tumbler.setup.FillReport`), or None
            (built with ``fill=False``, or loaded from a file).
        settle_report: how :meth:`settle` left the bed (:class:`tumbler.setup.SettleReport`),
            or None before it.
    """

    simulation: Simulation
    config: Config
    fill_report: FillReport | None = None
    settle_report: SettleReport | None = None

    def settle(self, **options) -> SettleReport:
        """:func:`tumbler.setup.settle` with the config's ``[settle]`` values (``options``
        override them); the report is kept as :attr:`settle_report`."""
        s = self.config.settle
        options = {"max_time": s.max_time, "tolerance": s.tolerance,
                   "check_interval": s.check_interval, **options}  # fmt: skip
        self.settle_report = settle(self.simulation, **options)
        return self.settle_report

    def filling_fraction(self) -> float | None:
        """The filling fraction the order parameter q uses: the one measured by :meth:`settle`,
        else the config's target, else None (q measures the bed at its first sample)."""
        report = self.settle_report
        if report is not None and math.isfinite(report.filling_fraction):
            return usable_filling_fraction(report.filling_fraction)
        return self.config.fill.filling_fraction

    def observers(self) -> list[Observer]:
        """The default observers (:func:`tumbler.recording.default_observers`) with the
        config's ``run.n_shells`` and :meth:`filling_fraction`."""
        return default_observers(self.simulation, self.config.run.n_shells,
                                 self.filling_fraction())  # fmt: skip

    def run(self, duration: float | None = None, output: str | Path | None = None, *,
            sample_interval: float | None = None, observers=None, frame_every: int | None = None,
            progress: bool = True, author: str | None = None,
            lock: OutputLock | None = None) -> RunResult:  # fmt: skip
        """A recorded run (:func:`tumbler.recording.run`) with the config's defaults.

        Args:
            duration: simulated time [s]; default ``run.duration``.
            output: the HDF5 file to write (:class:`tumbler.io.HDF5Output`, which also stores
                the config and the settle report), or None (samples in memory only).
            sample_interval: [s]; default ``run.sample_interval``.
            observers: default :meth:`observers`.
            frame_every: default ``run.frame_every``.
            progress: show the progress bar. author: the file's H5MD author.
            lock: the output's lock, if the caller holds it already.
        """
        r = self.config.run
        out = None
        if output is not None:
            out = HDF5Output(output, author=author, config=self.config,
                             settle_report=self.settle_report, lock=lock)  # fmt: skip
        return run(
            self.simulation, r.duration if duration is None else duration,
            sample_interval=r.sample_interval if sample_interval is None else sample_interval,
            observers=self.observers() if observers is None else observers, output=out,
            frame_every=r.frame_every if frame_every is None else frame_every,
            progress=progress,
        )  # fmt: skip


def build(config: Config, threads: int = 1) -> Simulation:
    """The empty :class:`tumbler.Simulation` of a validated ``config``: its drum, contact law,
    seed, time step and ``engine.sort_every`` (rows reordered by cell: index particles through
    ``sim.ids``; files are written in id order)."""
    d = config.drum
    contact = type(config.contact)(**asdict(config.contact))
    drum = Drum(d.diameter, d.length, d.rpm, d.end_walls)
    return Simulation(drum, contact, seed=config.seed, threads=threads, dt=config.dt,
                      sort_every=config.engine.sort_every)  # fmt: skip


def from_config(config: Config, threads: int = 1, fill: bool = True) -> Experiment:
    """An :class:`Experiment` built from ``config`` and, with ``fill``, filled by it (ready to
    :meth:`Experiment.settle`).

    Args:
        config: the experiment (validated again here, and copied).
        threads: engine threads.
        fill: fill the drum as the config says (``fill`` section); False: empty.
    """
    if not isinstance(config, Config):
        raise TypeError(f"config must be a tumbler.presets.Config, got {type(config).__name__}")
    cfg = config.copy().validate()
    experiment = Experiment(build(cfg, threads), cfg)
    if fill:
        mixture = cfg.mixture.to_mixture()
        fc = cfg.fill
        counts = None if fc.n_small is None else (fc.n_small, fc.n_large)
        experiment.fill_report = fill_drum(experiment.simulation, mixture, fc.filling_fraction,
                                           fc.arrangement, fc.packing, counts)  # fmt: skip
    return experiment


def load(path: str | Path, threads: int = 1) -> Experiment:
    """The :class:`Experiment` of a run's file, in the state of its last checkpoint
    (:func:`tumbler.io.load_checkpoint`), with the config and settle report the file stores.
    ValueError if the file stores no config (a run not started from one)."""
    threads = check.integer("threads", threads, 1, type_error=ValueError)
    with Trajectory(path) as tr:
        config = Config.from_trajectory(tr)
        report = tr.settle_report
    if config is None:
        raise ValueError(f"{path} stores no config: load its Simulation with "
                         "tumbler.io.load_checkpoint")  # fmt: skip
    return Experiment(load_checkpoint(path, threads=threads), config, settle_report=report)
