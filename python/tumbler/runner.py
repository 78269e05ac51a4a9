"""Runs with observers, an HDF5 trajectory, checkpoints and a progress bar.

Between two samples the engine advances with one ``Simulation.step(n)`` call (C++, GIL
released): Python only runs at the samples. Units: SI (s, J, deg for angles).
"""

from __future__ import annotations

import math
import numbers
import time as _time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tumbler._progress import progress_bar, set_progress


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


def _filling_fraction(sim) -> float:
    report = getattr(sim, "settle_report", None)
    if report is not None and math.isfinite(report.filling_fraction):
        return float(min(max(report.filling_fraction, 1e-3), 0.999))
    cfg = getattr(sim, "config", None)
    if cfg is not None and cfg.fill.filling_fraction is not None:
        return float(cfg.fill.filling_fraction)
    from tumbler.setup import measure_bed

    return float(measure_bed(sim.positions, sim.radii, sim.drum.radius, sim.drum.length)
                 .filling_fraction)  # fmt: skip


class OrderParameter(Observer):
    """The order parameter q (SPEC 3, ``tumbler.analysis.order_parameter``), small beads =
    species label 0. ``filling_fraction``: default the one measured by ``settle``, else the
    config's target."""

    name = "q"

    def __init__(self, n_shells: int = 11, filling_fraction: float | None = None) -> None:
        self.n_shells = int(n_shells)
        self.filling_fraction = filling_fraction

    def __call__(self, sim) -> float:
        from tumbler.analysis import order_parameter

        f = self.filling_fraction if self.filling_fraction is not None else _filling_fraction(sim)
        species = np.asarray(sim.species)
        small = species == 0 if (species == 0).any() and (species != 0).any() else None
        return order_parameter(
            sim.positions, sim.radii, drum_radius=sim.drum.radius, filling_fraction=f,
            n_shells=self.n_shells, small=small,
        )  # fmt: skip


class AngleOfRepose(Observer):
    """Slope of the fitted free surface [deg] (``tumbler.analysis.free_surface``); its time
    average in steady flow is the dynamic angle of repose."""

    name, unit = "angle_of_repose", "deg"

    def __call__(self, sim) -> float:
        from tumbler.analysis import free_surface

        return free_surface(sim.positions, sim.radii, drum_radius=sim.drum.radius).angle_deg


def default_observers(sim=None, n_shells: int | None = None) -> list[Observer]:
    """Kinetic energy, q (for mixtures) and the free-surface angle."""
    cfg = getattr(sim, "config", None)
    if n_shells is None:
        n_shells = cfg.run.n_shells if cfg is not None else 11
    obs: list[Observer] = [KineticEnergy()]
    if sim is None or len(np.unique(np.asarray(sim.species))) > 1:
        obs.append(OrderParameter(n_shells))
    obs.append(AngleOfRepose())
    return obs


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
    """

    time: np.ndarray
    step: np.ndarray
    observables: dict[str, np.ndarray]
    output: Path | None = None
    steps: int = 0
    wall_time: float = 0.0
    particle_steps_per_second: float = 0.0
    interrupted: bool = False
    frames: int = field(default=0)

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


#: The most steps a run may reach: the engine counts steps in int64, the file records them so.
MAX_STEPS = 2**62  # = tumbler.simulation.MAX_STEPS


def _is_real(value) -> bool:
    """A real number (Python or NumPy), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def failure_text(err: BaseException, sim) -> str:
    """What a file marked "failed" records: the error and when it happened."""
    from tumbler.io.hdf5 import OutputWriteError

    if isinstance(err, OutputWriteError):  # says when itself
        return f"{type(err).__name__}: {err}"
    return f"{type(err).__name__} at step {sim.step_count} (t = {sim.time:.6g} s): {err}"


def close_writer(writer, status: str, error: str | None) -> None:
    """Close ``writer`` with ``status``. If that fails while another error is propagating (a
    full disk), keep that error and add this one to its message on stderr."""
    import sys

    try:
        writer.close(status=status, error=error)
    except Exception as close_err:
        if status == "complete":
            raise
        print(f"tumbler: could not mark {writer.path} {status!r}: {close_err}", file=sys.stderr)


def run(
    sim,
    duration: float,
    sample_interval: float | None = None,
    observers: Iterable | Mapping | None = None,
    output: str | Path | None = None,
    frame_every: int = 1,
    progress: bool = True,
    record_initial: bool = True,
    author: str | None = None,
    _writer=None,
    _first_interval: int | None = None,
    _lock=None,
) -> RunResult:
    """Advance ``sim`` by ``duration`` [s], sampling every ``sample_interval`` [s].

    Args:
        sim: a :class:`tumbler.Simulation` with particles.
        duration: simulated time to add [s] (rounded to whole samples).
        sample_interval: time between samples [s], rounded to whole steps; default: the
            config's ``run.sample_interval``, else 0.1 s.
        observers: see :func:`as_observers`; default: kinetic energy, q, angle of repose.
        output: HDF5 file (H5MD layout, see :mod:`tumbler.io`) to create (an existing file is
            replaced, but only by a complete new file: see
            :meth:`tumbler.io.TrajectoryWriter.create`; the output is locked for the run, and a
            second writer of the same path is refused with
            :class:`tumbler.io.locking.OutputBusyError`); it gets every sample, a frame every
            ``frame_every`` samples, and a checkpoint at every sample, flushed each time (a
            killed run leaves a readable file), plus an XDMF sidecar. Per-particle data are
            written in particle-id order (row k = particle k), whatever the engine's row order.
            With ``sim.sort_every > 0`` the checkpoint is instead taken at the last multiple of
            ``sort_every`` steps at or before each sample, if one lies in the sample interval (a
            restart from such a step is bitwise exact, see :mod:`tumbler.io.hdf5`). None: keep
            the samples in memory.
        frame_every: write positions and velocities every this many samples.
        progress: show a tqdm bar (simulated time, ETA, particle-steps/s).
        record_initial: also sample the state before the first step.
        author: the file's H5MD author, "Name" or "Name <email>"; default ``$TUMBLER_AUTHOR``,
            else the login name.

    Returns:
        a :class:`RunResult`. Ctrl-C closes the file (status "interrupted", last checkpoint
        intact) and re-raises KeyboardInterrupt; any other exception (a
        :class:`tumbler.SimulationError`, an observer that raises, a failed write) closes it
        with status "failed" and the error in ``tumbler/error``, and is re-raised. Either way
        the last checkpoint stays resumable.
    """
    if not (_is_real(duration) and math.isfinite(duration) and duration >= 0):
        raise ValueError(f"duration must be a finite time >= 0 [s], got {duration!r}")
    duration = float(duration)
    if sim.n_particles == 0:
        raise ValueError("add particles (sim.fill) before running")
    cfg = getattr(sim, "config", None)
    if sample_interval is None:
        sample_interval = cfg.run.sample_interval if cfg is not None else 0.1
    if not (_is_real(sample_interval) and math.isfinite(sample_interval) and sample_interval > 0):
        raise ValueError(f"sample_interval must be a finite time > 0 [s], got {sample_interval!r}")
    sample_interval = float(sample_interval)
    if (isinstance(frame_every, (bool, np.bool_)) or not isinstance(frame_every, (int, np.integer))
            or frame_every < 1):  # fmt: skip
        raise ValueError(f"frame_every must be an integer >= 1, got {frame_every!r}")
    frame_every = int(frame_every)
    obs = as_observers(observers, sim)
    dt = sim.dt
    if sample_interval < 0.5 * dt:
        raise ValueError(
            f"sample_interval = {sample_interval!r} s is shorter than the time step dt = "
            f"{dt:.4g} s: sample at most once per step (sample_interval >= dt)"
        )
    steps_per_sample = max(1, int(round(sample_interval / dt)))
    n_samples = int(round(duration / (steps_per_sample * dt)))
    # resume: steps from the checkpoint to the next sample of the file's grid
    first_interval = steps_per_sample if _first_interval is None else int(_first_interval)
    total_steps = first_interval + (n_samples - 1) * steps_per_sample if n_samples else 0
    if sim.step_count + total_steps > MAX_STEPS:
        raise ValueError(
            f"duration = {duration!r} s is {total_steps:.3g} steps of dt = {dt:.4g} s: more "
            f"than the engine and the file can count (at most {MAX_STEPS:.3g} steps)"
        )

    writer = _writer
    lock = None
    if writer is None and output is not None:
        from tumbler.io.hdf5 import TrajectoryWriter, estimated_size
        from tumbler.io.locking import (
            OutputLock,
            check_free_space,
            check_writable,
            remove_stale_partial,
        )  # fmt: skip

        lock = _lock if _lock is not None else OutputLock(output)  # before touching output
        try:
            check_writable(output, force=True)  # the API replaces an existing file
            size = estimated_size(sim.n_particles, n_samples + 1, frame_every, len(obs))
            check_free_space(output, size)
            remove_stale_partial(output)
            writer = TrajectoryWriter.create(
                output, sim, obs, steps_per_sample=steps_per_sample, frame_every=frame_every,
                end_step=sim.step_count + total_steps, author=author,
            )  # fmt: skip
        except BaseException:
            if _lock is None:
                lock.release()
            raise
    times: list[float] = []
    steps: list[int] = []
    values: dict[str, list] = {o.name: [] for o in obs}

    # With sorting, checkpoints only at sort steps (step % sort_every == 0): see the docstring.
    sort_every = int(sim.sort_every) if writer is not None else 0

    def advance(n: int) -> None:
        """``n`` steps; with sorting, checkpoint at the last sort step strictly inside them."""
        start = sim.step_count
        last_sort = (start + n) // sort_every * sort_every if sort_every else start
        if start < last_sort < start + n:
            sim.step(last_sort - start)
            writer.write_checkpoint(sim)
            sim.step(start + n - last_sort)
        else:
            sim.step(n)

    def sample() -> None:
        index = writer.n_samples if writer is not None else len(times)
        row = {o.name: o(sim) for o in obs}
        times.append(sim.time)
        steps.append(sim.step_count)
        for k, v in row.items():
            values[k].append(v)
        if writer is not None:
            checkpoint = sort_every == 0 or sim.step_count % sort_every == 0
            writer.append(sim, row, frame=index % frame_every == 0, checkpoint=checkpoint)

    t_end = sim.time + total_steps * dt
    bar = _progress_bar(t_end, sim.time, disable=not progress)
    start_wall = _time.perf_counter()
    taken = 0
    interrupted = False
    status, error = "complete", None
    try:
        if record_initial and (writer is None or writer.n_samples == 0):
            sample()
        for k in range(n_samples):
            n = first_interval if k == 0 else steps_per_sample
            advance(n)
            taken += n
            sample()
            wall = _time.perf_counter() - start_wall
            bar.set_postfix_str(f"{sim.n_particles * taken / max(wall, 1e-9):.3g} particle-steps/s")
            set_progress(bar, round(sim.time, 9))
    except KeyboardInterrupt:
        interrupted = True
        status = "interrupted"
        bar.write(
            f"tumbler: interrupted at t = {sim.time:.4g} s; "
            + (f"{writer.path} is intact (resume with --resume)" if writer is not None else "")
        )
        raise
    except BaseException as err:
        status, error = "failed", failure_text(err, sim)
        raise
    finally:
        bar.close()
        if writer is not None and _writer is None:
            try:
                close_writer(writer, status, error)
            finally:
                if _lock is None:
                    lock.release()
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
    )
