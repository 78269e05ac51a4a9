"""Recorded runs: observers at each sample, the sampled run loop, when checkpoints are taken,
a progress bar, and :class:`RunResult`.

Between two samples the engine advances with one ``Simulation.step(n)`` call (C++, GIL
released): Python only runs at the samples. Files are not written here: :func:`run` takes an
``output`` (any object with the :class:`Output` methods, such as
:class:`tumbler.io.HDF5Output`) and tells the writer it opens what to write and when, as
HOOMD-blue's ``Simulation.run`` drives the writers attached to it without importing any. Units:
SI (s, J, deg for angles).
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time as _time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from tumbler import validation as check
from tumbler._progress import progress_bar, set_progress
from tumbler.analysis.free_surface import free_surface
from tumbler.analysis.order_parameter import N_SHELLS, order_parameter
from tumbler.analysis.order_parameter import REFERENCES as Q_REFERENCES
from tumbler.analysis.regions import Region, region_from_dict
from tumbler.setup.filling import measure_bed
from tumbler.simulation import MAX_STEPS, Simulation

#: Time between samples of a recorded run [s], unless the caller (or the config) says otherwise.
SAMPLE_INTERVAL = 0.1


# --------------------------------------------------------------------------- interrupts
class DeferredSignals:
    """Ctrl-C (SIGINT) and SIGTERM remembered when they come and raised as
    ``KeyboardInterrupt("SIGINT" / "SIGTERM")`` by :meth:`check`, where the caller knows it is
    safe: an exception raised in a ``__del__`` or a weakref callback (h5py's, dask's, the
    garbage collector's) is printed as "ignored" and dropped. A context manager; installed in
    the main thread only (Python allows no other), over the default handlers and, with
    ``take_marked``, over those marked ``_tumbler_interrupt`` (the command line's); the
    previous ones are put back at the end. The sweep's client uses it as it is
    (tumbler.sweeps), the recorded run through :class:`_DeferredInterrupt`."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, take_marked: bool = False) -> None:
        self.pending: int | None = None
        self._take_marked = take_marked
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> DeferredSignals:
        if threading.current_thread() is threading.main_thread():
            for signum in self.SIGNALS:
                current = signal.getsignal(signum)
                if current in (signal.default_int_handler, signal.SIG_DFL) or (
                    self._take_marked and getattr(current, "_tumbler_interrupt", False)
                ):
                    self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        self._previous.clear()

    def _handle(self, signum: int, frame) -> None:
        self.pending = signum

    def check(self) -> None:
        """Raise the KeyboardInterrupt of a signal that came while Python code ran."""
        if self.pending is not None:
            raise KeyboardInterrupt(signal.Signals(self.pending).name)


class _DeferredInterrupt(DeferredSignals):
    """Ctrl-C (SIGINT) and SIGTERM during a recorded run, delivered where they are safe.

    Python's own SIGINT handler raises KeyboardInterrupt in whatever Python code runs at that
    moment. Between two engine calls that is the observers, h5py and the garbage collector, and
    an exception raised in a ``__del__`` or a weakref callback is printed as "ignored" and
    dropped: the run then carried on and its file stayed "running". Here a signal raises
    KeyboardInterrupt at once only while the engine steps (the binding checks for signals
    between its chunks of steps and unwinds cleanly); at any other moment it is remembered and
    raised by :meth:`check` after the current sample is written. SIGTERM (a batch scheduler
    ending a job) is handled like Ctrl-C, so the file is closed "interrupted" instead of
    being left "running". The handlers are installed only in the main thread (Python allows no
    other) and only over the default handlers; the previous ones are put back at the end.
    """

    def __init__(self) -> None:
        super().__init__()
        self.stepping = False

    def _handle(self, signum: int, frame) -> None:
        self.pending = signum
        if self.stepping:
            raise KeyboardInterrupt(signal.Signals(signum).name)

    def step(self, sim: Simulation, n: int) -> None:
        """``sim.step(n)``, interruptible between the engine's chunks of steps."""
        self.check()
        self.stepping = True
        try:
            sim.step(n)
        finally:
            self.stepping = False


class TerminateAsInterrupt:
    """SIGTERM raised as KeyboardInterrupt("SIGTERM") while the block runs (settling, where
    nothing is written yet): a batch scheduler's SIGTERM then ends the program as Ctrl-C does,
    with its message, instead of killing it silently (exit 143). Only in the main thread and
    only over the default handler; the previous one is put back at the end."""

    def __enter__(self) -> TerminateAsInterrupt:
        self._previous = None
        if threading.current_thread() is threading.main_thread():
            if signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
                self._previous = signal.signal(signal.SIGTERM, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous)

    @staticmethod
    def _handle(signum: int, frame) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)


# --------------------------------------------------------------------------- observers
class Observer:
    """A quantity recorded at every sample: ``observer(sim)`` returns a number or a fixed-shape
    array. Subclasses set ``name`` (the HDF5 group ``observables/<name>``) and ``unit``.

    Observers see the engine's arrays in its current row order, which a Simulation with
    ``sort_every > 0`` (the config default) changes as it runs: read every per-particle array
    of the same moment together (positions, radii, species...), and order a per-particle result
    by particle with ``sim.ids`` (row k holds particle ``sim.ids[k]``)."""

    name: str = "observer"
    unit: str = ""

    def __call__(self, sim) -> float | np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def parameters(self) -> dict[str, Any]:
        """What the observer computes with (numbers; a file records them beside its values,
        so that a resumed run rebuilds the same observer)."""
        return {}


class FunctionObserver(Observer):
    """Wrap ``func(sim) -> value`` under ``name``."""

    def __init__(self, name: str, func: Callable[[Any], Any], unit: str = "") -> None:
        if not callable(func):
            raise TypeError(f"observer {name!r} must be callable, got {type(func).__name__}")
        self.name, self.func, self.unit = str(name), func, unit

    def __call__(self, sim):
        return self.func(sim)


class KineticEnergy(Observer):
    """Translational + rotational kinetic energy [J]."""

    name, unit = "kinetic_energy", "J"

    def __call__(self, sim) -> float:
        return sim.kinetic_energy()


def bed_filling_fraction(sim) -> float:
    """The filling fraction of the bed of ``sim`` as measured now
    (:func:`tumbler.setup.measure_bed`; meaningful for a bed at rest), kept within (0, 1) as q
    needs it."""
    f = measure_bed(sim.positions, sim.radii, sim.drum.radius, sim.drum.length).filling_fraction
    return usable_filling_fraction(f)


def usable_filling_fraction(f: float) -> float:
    """``f`` kept within [1e-3, 0.999]: a measured filling fraction may come out at or above 1
    (a dense full drum), where q's free surface is undefined."""
    return float(min(max(f, 1e-3), 0.999))


def small_species(species) -> np.ndarray | None:
    """The mask of q's small beads (species label 0), or None (q then takes the smaller radius)
    when the beads are not of two labels."""
    species = np.asarray(species)
    return species == 0 if (species == 0).any() and (species != 0).any() else None


class OrderParameter(Observer):
    """The order parameter q (``tumbler.analysis.order_parameter``; docs/analysis.md), small
    beads = species label 0. ``reference``: what q's mean density rho_0 is taken over, "bed" (the
    default: the area below the fitted free surface) or "filling_fraction" (f pi R^2, the
    paper's formula read literally; q of a file of format version 0 that recorded no reference
    was computed so, tumbler.io.format says so of it, and a resume continues it so).
    ``filling_fraction``: the bed's f, used by the second;
    None: measured (:func:`bed_filling_fraction`) at the first sample and kept (a bed measured
    in motion would change with the flow)."""

    name = "q"

    def __init__(
        self,
        n_shells: int = N_SHELLS,
        filling_fraction: float | None = None,
        reference: str = "bed",
    ) -> None:
        self.n_shells = check.integer("n_shells", n_shells, 1)
        self.filling_fraction = (
            None
            if filling_fraction is None
            else check.real("filling_fraction", filling_fraction, 0.0, 1.0, high_open=True)
        )
        if reference not in Q_REFERENCES:
            raise ValueError(f"reference must be one of {Q_REFERENCES}, got {reference!r}")
        self.reference = reference

    def __call__(self, sim) -> float:
        if self.filling_fraction is None:
            self.filling_fraction = bed_filling_fraction(sim)
        small = small_species(sim.species)
        return order_parameter(
            sim.positions,
            sim.radii,
            drum_radius=sim.drum.radius,
            filling_fraction=self.filling_fraction,
            n_shells=self.n_shells,
            small=small,
            reference=self.reference,
        )

    def parameters(self) -> dict[str, Any]:
        f = self.filling_fraction
        return {
            "n_shells": self.n_shells,
            "filling_fraction": math.nan if f is None else f,
            "reference": self.reference,
        }


class AngleOfRepose(Observer):
    """Slope of the fitted free surface [deg] (``tumbler.analysis.free_surface``); its time
    average in steady flow is the dynamic angle of repose."""

    name, unit = "angle_of_repose", "deg"

    def __call__(self, sim) -> float:
        return free_surface(sim.positions, sim.radii, drum_radius=sim.drum.radius).angle_deg


#: What the region observables group the beads by: the engine's material ids
#: (``Simulation.material``) or the species labels (``Simulation.species``).
GROUPINGS = ("material", "species")


def _group_labels(sim, by: str) -> np.ndarray:
    return np.asarray(sim.material if by == "material" else sim.species)


class _Grouped(Observer):
    """An observer whose value has one entry per material (or species) label, fixed at the
    first sample (the labels present then, sorted; or those given), so that every sample has
    the same shape. A bead of another label later is an error (beads do not change material)."""

    def __init__(
        self,
        by: str = "material",
        labels: Sequence[int] | None = None,
        names: Sequence[str] | None = None,
    ) -> None:
        self.by = check.choice("by", by, GROUPINGS)
        self.labels: list[int] | None = None
        self.names: list[str] | None = None
        if names is not None and (labels is None or len(names) != len(labels)):
            raise ValueError("names go with labels, one name per label")
        if labels is not None:
            values = [check.integer("labels", k, 0) for k in labels]
            if not values or len(set(values)) != len(values):
                raise ValueError(f"labels must be distinct integers, at least one, got {labels!r}")
            order = np.argsort(values, kind="stable")  # sorted, each name with its label
            self.labels = [values[k] for k in order]
            if names is not None:
                self.names = [str(names[k]) for k in order]

    def _index(self, sim) -> np.ndarray:
        """Each bead's index into :attr:`labels` (fixing them at the first call)."""
        ids = _group_labels(sim, self.by)
        if self.labels is None:
            self.labels = [int(k) for k in np.unique(ids)] or [0]
        if self.names is None:
            self.names = _label_names(sim, self.by, self.labels)
        labels = np.asarray(self.labels)
        index = np.minimum(np.searchsorted(labels, ids), len(labels) - 1)
        stray = labels[index] != ids
        if stray.any():
            raise ValueError(
                f"a bead of {self.by} {int(ids[stray][0])} is none of the recorded "
                f"{self.by} labels {self.labels}"
            )
        return index

    def parameters(self) -> dict[str, Any]:
        out: dict[str, Any] = {"by": self.by}
        if self.labels is not None:
            out["labels"] = list(self.labels)
        if self.names is not None:
            out["names"] = list(self.names)
        return out


def _label_names(sim, by: str, labels: list[int]) -> list[str]:
    """The column names of the labels: a material's name in the simulation's pair table (its
    ``[materials.NAME]``), else "material<k>" / "species<k>"."""
    table = getattr(sim, "materials", None) if by == "material" else None
    names = list(getattr(table, "particle_materials", None) or [])
    return [names[k] if k < len(names) else f"{by}{k}" for k in labels]


class RegionCounts(_Grouped):
    """The beads of each material (or species) whose centre lies in each named region
    (:mod:`tumbler.analysis.regions`), at every sample: an (R, K) int64 array, R regions in
    the order given and K labels (:attr:`labels`, sorted). A bead counts wholly in the region
    of its centre, as :func:`tumbler.analysis.regions.region_counts` counts it.

    Args:
        regions: name -> :class:`~tumbler.analysis.regions.Region` or its table
            (:func:`~tumbler.analysis.regions.region_from_dict`), at least one.
        by: "material" (the engine's material id of each bead, ``Simulation.material``) or
            "species" (its species label).
        labels: the material ids (or species labels) to count, one column each; None: those of
            the beads at the first sample.
        names: a name for each label (the region table's columns); None: the materials' names
            in the simulation's pair table, else "material<k>" / "species<k>".
    """

    name = "region_counts"

    def __init__(
        self,
        regions: Mapping[str, Any],
        by: str = "material",
        labels: Sequence[int] | None = None,
        names: Sequence[str] | None = None,
    ) -> None:
        super().__init__(by, labels, names)
        if not isinstance(regions, Mapping) or not regions:
            raise ValueError("regions must be a non-empty mapping name -> region")
        self.regions: dict[str, Region] = {}
        for key, region in regions.items():
            if not isinstance(key, str) or not key:
                raise ValueError(f"region names must be non-empty strings, got {key!r}")
            try:
                self.regions[key] = (
                    region if isinstance(region, Region) else region_from_dict(region)
                )
            except (TypeError, ValueError) as err:
                raise ValueError(f"region {key!r}: {err}") from None

    def __call__(self, sim) -> np.ndarray:
        index = self._index(sim)
        x = np.asarray(sim.positions)
        out = np.zeros((len(self.regions), len(self.labels)), dtype=np.int64)
        for k, region in enumerate(self.regions.values()):
            out[k] = np.bincount(index[region.contains(x)], minlength=len(self.labels))
        return out

    def parameters(self) -> dict[str, Any]:
        return {
            "regions": {k: r.to_dict() for k, r in self.regions.items()},
            **super().parameters(),
        }

    @classmethod
    def from_parameters(cls, parameters: Mapping[str, Any]) -> RegionCounts:
        """The observer a file recorded (:meth:`parameters`)."""
        return cls(
            parameters["regions"],
            str(parameters.get("by", "material")),
            parameters.get("labels"),
            parameters.get("names"),
        )


class CentresOfMass(_Grouped):
    """The centre of mass of the beads of each material (or species) over the whole bed, at
    every sample: a (K, 3) float64 array [m] (sum m_i x_i / sum m_i), labels as
    :class:`RegionCounts`; NaN for a label with no bead. Along a periodic axis the beads'
    unwrapped positions (``Simulation.unwrapped_positions``: each crossing of the period
    counted), so that the axial centre moves as the beads do and does not jump at z = +-L/2."""

    name, unit = "centre_of_mass", "m"

    def __call__(self, sim) -> np.ndarray:
        index = self._index(sim)
        x = np.asarray(sim.unwrapped_positions)
        m = np.asarray(sim.masses)
        k = len(self.labels)
        mass = np.bincount(index, weights=m, minlength=k)
        out = np.full((k, 3), np.nan)
        has = mass > 0
        for axis in range(3):
            total = np.bincount(index, weights=m * x[:, axis], minlength=k)
            out[has, axis] = total[has] / mass[has]
        return out

    @classmethod
    def from_parameters(cls, parameters: Mapping[str, Any]) -> CentresOfMass:
        """The observer a file recorded (:meth:`parameters`)."""
        return cls(
            str(parameters.get("by", "material")), parameters.get("labels"), parameters.get("names")
        )


#: The built-in observers by class name (a file names each observer's class).
BUILT_IN = {
    c.__name__: c
    for c in (KineticEnergy, OrderParameter, AngleOfRepose, RegionCounts, CentresOfMass)
}


def default_observers(
    sim=None, n_shells: int = N_SHELLS, filling_fraction: float | None = None
) -> list[Observer]:
    """Kinetic energy, q (for mixtures; see :class:`OrderParameter` for its arguments) and the
    free-surface angle."""
    obs: list[Observer] = [KineticEnergy()]
    if sim is None or len(np.unique(np.asarray(sim.species))) > 1:
        obs.append(OrderParameter(n_shells, filling_fraction))
    obs.append(AngleOfRepose())
    return obs


def rebuild_observer(class_name: str, name: str, parameters: Mapping[str, Any]) -> Observer:
    """The built-in observer ``class_name`` with the ``parameters`` a file recorded (see
    :meth:`Observer.parameters`); ValueError for any other observer (a function: pass it
    again)."""
    cls = BUILT_IN.get(class_name)
    if cls is None or cls.name != name:
        raise ValueError(
            f"observer {name!r} ({class_name}) is not a built-in one: pass the "
            "observers of the original run again"
        )
    if hasattr(cls, "from_parameters"):  # an observer whose parameters say what it computes
        try:
            return cls.from_parameters(parameters)
        except (KeyError, TypeError, ValueError) as err:
            raise ValueError(
                f"observer {name!r} ({class_name}): its recorded parameters "
                f"cannot rebuild it: {err}"
            ) from None
    if cls is OrderParameter:
        f = float(parameters.get("filling_fraction", math.nan))
        # What the file recorded (tumbler.io.format gives a file of an older format version
        # the parameters it implies); anything missing: the constructor's default.
        return OrderParameter(
            int(parameters.get("n_shells", N_SHELLS)),
            None if math.isnan(f) else f,
            str(parameters.get("reference", "bed")),
        )
    return cls()


def as_observers(observers: Iterable | Mapping | None, sim=None) -> list[Observer]:
    """Normalise ``observers``: None -> :func:`default_observers`; a mapping name -> callable; or
    a sequence of Observer objects and plain callables (named after ``__name__``)."""
    if observers is None:
        return default_observers(sim)
    if isinstance(observers, Mapping):
        items = [FunctionObserver(k, v) for k, v in observers.items()]
    else:
        items = []
        for o in observers:
            if isinstance(o, Observer):
                items.append(o)
            elif callable(o):
                items.append(FunctionObserver(getattr(o, "__name__", "observer"), o))
            else:
                raise TypeError(f"an observer must be callable, got {o!r}")
    names = [o.name for o in items]
    reserved = {"time", "step"}
    for n in names:
        if not n or "/" in n or n in reserved:
            raise ValueError(f"bad observer name {n!r} (non-empty, no '/', not time/step)")
    if len(set(names)) != len(names):
        raise ValueError(f"observer names must differ, got {names}")
    return items


# --------------------------------------------------------------------------- results
@dataclass
class RunResult:
    """What :func:`run` recorded (this call's samples; the file holds all of them).

    Attributes:
        time: (M,) sample times [s]. step: (M,) step counts.
        observables: name -> (M, ...) array.
        output: the HDF5 file, if any. steps: time steps taken by this call.
        wall_time: [s]. particle_steps_per_second: engine speed of this call.
        interrupted: Ctrl-C stopped the run (the file was closed cleanly).
        frames: frames written by this call. simulation: the Simulation that ran (for a
            resumed run, the one rebuilt from the file).
    """

    time: np.ndarray
    step: np.ndarray
    observables: dict[str, np.ndarray]
    output: Path | None = None
    steps: int = 0
    wall_time: float = 0.0
    particle_steps_per_second: float = 0.0
    interrupted: bool = False
    frames: int = 0
    simulation: Simulation | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        if name in ("time", "t"):
            return self.time
        return self.observables[name]


def _progress_bar(total: float, start: float, disable: bool):
    return progress_bar(
        total=round(total, 9),
        initial=round(start, 9),
        unit="s",
        unit_scale=False,
        disable=disable,
        dynamic_ncols=True,
        bar_format="{desc}{percentage:3.0f}%|{bar}| t = {n:.2f}/{total:.2f} s simulated "
        "[{elapsed}<{remaining}{postfix}]",
        desc="tumbler",
    )


class OutputWriteError(OSError):
    """A write of a run's output failed (e.g. a full disk): the run stops. The message says at
    which step."""


@dataclass(frozen=True)
class RunPlan:
    """What :func:`run` tells an :class:`Output` it opens: a sample every ``steps_per_sample``
    steps, a frame every ``frame_every`` samples, ``n_samples`` samples, the last at step
    ``end_step``."""

    steps_per_sample: int
    frame_every: int
    n_samples: int
    end_step: int


class Writer(Protocol):
    """An open output of a run (what :meth:`Output.open` returns)."""

    path: Path

    @property
    def n_samples(self) -> int: ...  # samples the output holds

    def append(self, sim, row: dict[str, Any], frame: bool, checkpoint: bool) -> None: ...

    def write_checkpoint(self, sim) -> None: ...

    def close(self, status: str, error: str | None) -> None: ...


class Output(Protocol):
    """Where a run writes: :func:`run` calls ``open`` once, after the observers are known and
    before the first step, and closes the writer it returns with the run's status."""

    def open(self, sim, observers: list[Observer], plan: RunPlan) -> Writer: ...


def failure_text(err: BaseException, sim) -> str:
    """What an output marked "failed" records: the error and when it happened."""
    if isinstance(err, OutputWriteError):  # says when itself
        return f"{type(err).__name__}: {err}"
    return f"{type(err).__name__} at step {sim.step_count} (t = {sim.time:.6g} s): {err}"


def close_writer(writer: Writer, status: str, error: str | None) -> None:
    """Close ``writer`` with ``status``. If that fails while another error is propagating (a
    full disk), keep that error and add this one to its message on stderr."""
    try:
        writer.close(status=status, error=error)
    except Exception as close_err:
        if status == "complete":
            raise
        print(f"tumbler: could not mark {writer.path} {status!r}: {close_err}", file=sys.stderr)


def run(
    sim: Simulation,
    duration: float,
    sample_interval: float = SAMPLE_INTERVAL,
    observers: Iterable | Mapping | None = None,
    output: Output | None = None,
    frame_every: int = 1,
    progress: bool = True,
    record_initial: bool = True,
    first_interval: int | None = None,
    allow_large: bool = False,
) -> RunResult:
    """Advance ``sim`` by ``duration`` [s], sampling every ``sample_interval`` [s]. More than
    ``simulation.MAX_RUN_STEPS`` steps are refused before anything runs unless
    ``allow_large`` (:meth:`Simulation.check_step_budget`).

    Args:
        sim: a :class:`tumbler.Simulation` with particles.
        duration: simulated time to add [s] (rounded to whole samples).
        sample_interval: time between samples [s], rounded to whole steps.
        observers: see :func:`as_observers`; default: kinetic energy, q, angle of repose.
        output: where to write (an :class:`Output`, e.g. ``tumbler.io.HDF5Output("run.h5")``,
            the H5MD file of :mod:`tumbler.io`); None: keep the samples in memory only. The
            writer gets every sample, a frame every ``frame_every`` samples, and a checkpoint
            at every sample. With ``sim.sort_every > 0`` the checkpoint is instead taken at the
            last multiple of ``sort_every`` steps at or before each sample, if one lies in the
            sample interval (a restart from such a step is bitwise exact, see
            :mod:`tumbler.io.hdf5`).
        frame_every: write positions and velocities every this many samples.
        progress: show a tqdm bar (simulated time, ETA, particle-steps/s).
        record_initial: also sample the state before the first step (unless the output holds
            samples already: a resumed file).
        first_interval: steps to the first sample (default one sample interval): a resume
            continues the file's grid of samples from a checkpoint between two of them.

    Returns:
        a :class:`RunResult`. Ctrl-C or SIGTERM closes the output (status "interrupted", last
        checkpoint intact) and raises KeyboardInterrupt (see :class:`_DeferredInterrupt` for
        when the signal is acted on); any other exception (a
        :class:`tumbler.SimulationError`, an observer that raises, a failed write) closes it
        with status "failed" and the error, and is re-raised. Either way the last checkpoint
        stays resumable.
    """
    duration = check.real(
        "duration",
        duration,
        0.0,
        low_open=False,
        unit="s",
        kind="a finite time",
        type_error=ValueError,
    )
    if sim.n_particles == 0:
        raise ValueError("add particles (tumbler.setup.fill) before running")
    sample_interval = check.real(
        "sample_interval",
        sample_interval,
        0.0,
        unit="s",
        kind="a finite time",
        type_error=ValueError,
    )
    frame_every = check.integer("frame_every", frame_every, 1, type_error=ValueError)
    obs = as_observers(observers, sim)
    dt = sim.dt
    if sample_interval < 0.5 * dt:
        raise ValueError(
            f"sample_interval = {sample_interval!r} s is shorter than the time step dt = "
            f"{dt:.4g} s: sample at most once per step (sample_interval >= dt)"
        )
    steps_per_sample = max(1, int(round(sample_interval / dt)))
    n_samples = int(round(duration / (steps_per_sample * dt)))
    first_interval = steps_per_sample if first_interval is None else int(first_interval)
    total_steps = first_interval + (n_samples - 1) * steps_per_sample if n_samples else 0
    if sim.step_count + total_steps > MAX_STEPS:
        raise ValueError(
            f"duration = {duration!r} s is {total_steps:.3g} steps of dt = {dt:.4g} s: more "
            f"than the engine and the file can count (at most {MAX_STEPS:.3g} steps)"
        )
    sim.check_step_budget(total_steps, f"duration = {duration!r} s", allow_large)
    plan = RunPlan(steps_per_sample, frame_every, n_samples, sim.step_count + total_steps)
    writer = output.open(sim, obs, plan) if output is not None else None
    times: list[float] = []
    steps: list[int] = []
    values: dict[str, list] = {o.name: [] for o in obs}
    frames = 0

    # With sorting, checkpoints only at sort steps (step % sort_every == 0): see the docstring.
    sort_every = int(sim.sort_every) if writer is not None else 0

    def advance(n: int) -> None:
        """``n`` steps; with sorting, checkpoint at the last sort step strictly inside them."""
        start = sim.step_count
        last_sort = (start + n) // sort_every * sort_every if sort_every else start
        if start < last_sort < start + n:
            interrupts.step(sim, last_sort - start)
            writer.write_checkpoint(sim)
            interrupts.step(sim, start + n - last_sort)
        else:
            interrupts.step(sim, n)

    def sample() -> None:
        nonlocal frames
        index = writer.n_samples if writer is not None else len(times)
        row = {o.name: o(sim) for o in obs}
        times.append(sim.time)
        steps.append(sim.step_count)
        for k, v in row.items():
            values[k].append(v)
        if writer is not None:
            checkpoint = sort_every == 0 or sim.step_count % sort_every == 0
            frame = index % frame_every == 0
            writer.append(sim, row, frame=frame, checkpoint=checkpoint)
            frames += frame

    t_end = sim.time + total_steps * dt
    bar = _progress_bar(t_end, sim.time, disable=not progress)
    start_wall = _time.perf_counter()
    taken = 0
    interrupted = False
    status, error = "complete", None
    interrupts = _DeferredInterrupt()
    # The output is closed inside the handlers' scope: a SIGTERM or Ctrl-C during the close (a
    # scheduler's preemption at the end of the job) waits until the file is closed, and is
    # then raised below, instead of killing the process with the file half-closed.
    with interrupts:
        try:
            if record_initial and (writer is None or writer.n_samples == 0):
                sample()
            for k in range(n_samples):
                n = first_interval if k == 0 else steps_per_sample
                advance(n)
                taken += n
                sample()
                wall = _time.perf_counter() - start_wall
                rate = sim.n_particles * taken / max(wall, 1e-9)
                bar.set_postfix_str(f"{rate:.3g} particle-steps/s")
                set_progress(bar, round(sim.time, 9))
        except KeyboardInterrupt as err:
            interrupted = True
            status = "interrupted"
            how = f" by {err}" if str(err).startswith("SIG") else ""
            bar.write(
                f"tumbler: interrupted{how} at t = {sim.time:.4g} s; "
                + (f"{writer.path} is intact (resume with --resume)" if writer is not None else ""),
                file=sys.stderr,
            )
            raise
        except BaseException as err:
            status, error = "failed", failure_text(err, sim)
            raise
        finally:
            bar.close()
            if writer is not None:
                close_writer(writer, status, error)
    # A signal during the last sample: the run is complete (and its file says so), but whoever
    # pressed Ctrl-C wants the program to stop, not to go on to what follows the run.
    interrupts.check()
    wall = _time.perf_counter() - start_wall
    return RunResult(
        time=np.array(times),
        step=np.array(steps, dtype=np.int64),
        observables={k: np.array(v) for k, v in values.items()},
        output=writer.path if writer is not None else None,
        steps=taken,
        wall_time=wall,
        particle_steps_per_second=sim.n_particles * taken / wall if wall > 0 else 0.0,
        interrupted=interrupted,
        frames=frames,
        simulation=sim,
    )
