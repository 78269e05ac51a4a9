"""Continuing a run from its file's last checkpoint (``tumbler run --resume``): the
layer above the files (:mod:`tumbler.io`) and the run loop (:mod:`tumbler.recording`), which
it puts together. Units: SI.

A resume verifies the file's checkpoint, copies a file its writer did not close cleanly into a
fresh one, rebuilds the Simulation from the checkpoint (:func:`tumbler.io.load_checkpoint`)
and runs on, appending to the file, so that the file ends as the uninterrupted run's
(docs/experiments.md, "Checkpoints and resume").
"""

from __future__ import annotations

import json
import math
import sys
import warnings
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from tumbler import validation as check
from tumbler.contact import as_recorded, has_rolling_resistance
from tumbler.io.hdf5 import (
    GROUP,
    ResumeWarning,
    TrajectoryWriter,
    check_run_file,
    load_checkpoint,
    read_committed,
    recorded_observers,
    resume_point,
    stored_config,
)
from tumbler.io.locking import OutputLock
from tumbler.recording import RunPlan, RunResult, as_observers, run
from tumbler.simulation import Simulation

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


class _Continuation:
    """The output of a resumed run: the existing file, reopened to append (by
    :func:`tumbler.recording.run`, once it has checked its arguments)."""

    def __init__(self, path: Path, end_step: int | None, threads: int | None = None) -> None:
        self.path, self.end_step, self.threads = path, end_step, threads

    def open(self, sim: Simulation, observers: list, plan: RunPlan) -> TrajectoryWriter:
        writer = TrajectoryWriter.reopen(self.path, observers, threads=self.threads)
        if self.end_step is not None:
            writer.file["parameters/run"].attrs["end_step"] = self.end_step
        return writer


def resume(
    path: str | Path,
    threads: int = 1,
    until: float | None = None,
    observers=None,
    progress: bool = True,
    lock: OutputLock | None = None,
    config=None,
) -> RunResult:
    """Continue the run stored in ``path`` from its last checkpoint, appending to the file.

    Args:
        path: a file written by a recorded run (:class:`HDF5Output`).
        threads: engine threads (use the original count for a bitwise continuation; with
            several threads and ``sort_every = 0`` it agrees to round-off only, see
            docs/experiments.md).
        until: end time [s]; default the run's planned end. An end before the last recorded
            sample is refused (a resume never shortens a file); a complete file that already
            reaches ``until`` is left untouched (0 steps).
        observers: as in the original run; default the file's own (:func:`recorded_observers`).
        progress: show the progress bar.
        lock: the file's :class:`tumbler.io.locking.OutputLock` if the caller holds it already.
        config: the config the caller means to continue (a :class:`tumbler.presets.Config`,
            ``tumbler run --resume``'s): refused (ValueError naming each key) if it differs
            from the file's own in anything but its name, description, notes, duration and
            ``engine.allow_large``; None: not compared.

    The file is locked for the resume: a resume of a file that another run is writing is
    refused. The checkpoint is verified first (:func:`resume_point`; a corrupted one is
    refused). A file its writer did not close cleanly is copied into a fresh file first
    (:func:`tumbler.io.rebuild.rebuild`). Samples and frames after the checkpoint are dropped
    and computed again (they may be incomplete, e.g. after a failed write). The file is closed
    with status "complete", "interrupted" or "failed" (with the error), as by
    :func:`tumbler.recording.run`. A thread count other than the one the file records warns
    (:class:`ResumeWarning`): the continuation is then not bitwise the original run's.

    Returns:
        the :class:`tumbler.recording.RunResult` of the continuation (its ``simulation``: the
        Simulation rebuilt from the checkpoint).
    """
    path = Path(path)
    held = lock if lock is not None else OutputLock(path)
    try:
        return _resume(path, threads, until, observers, progress, config)
    finally:
        if lock is None:
            held.release()


#: Config keys a resume may change: they do not change what is computed.
_RESUME_MAY_CHANGE = frozenset(
    {"name", "description", "notes", "run.duration", "engine.allow_large"}
)


def _flat(table: dict, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in table.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def config_differences(stored_toml: str, config) -> list[str]:
    """The keys in which ``config`` differs from a file's stored config (its TOML text), as
    "key = new (the file: old)"; keys a resume may change are left out. A stored config
    without ``contact.rolling_law`` ran the relative law (:meth:`Config.from_record`); the law
    alone is no difference where neither config has rolling resistance (one model then)."""
    stored, given = as_recorded(tomllib.loads(stored_toml)), tomllib.loads(config.to_toml())
    old, new = _flat(stored), _flat(given)
    may_change = _RESUME_MAY_CHANGE
    if not (has_rolling_resistance(stored) or has_rolling_resistance(given)):
        may_change = may_change | {"contact.rolling_law"}  # no rolling torque: one model
    out = []
    for key in sorted(set(old) | set(new)):
        if key in may_change or old.get(key) == new.get(key):
            continue
        out.append(
            f"{key} = {new.get(key, '(not set)')!r} (the file: {old.get(key, '(not set)')!r})"
        )
    return out


def _recorded_end(f: h5py.File) -> tuple[int, float]:
    """(step, time) of the last committed sample in the file."""
    names = json.loads(f["parameters/run"].attrs["observers"])
    g = f[f"observables/{names[0]}"] if names else f[f"particles/{GROUP}/position"]
    steps, times = g["step"], g["time"]
    committed = read_committed(f)
    n = steps.shape[0] if committed is None else min(steps.shape[0], committed[0 if names else 1])
    if n == 0:
        return -1, math.nan
    return int(steps[n - 1]), float(times[n - 1])


def _resume(path: Path, threads, until, observers, progress, config=None) -> RunResult:
    if not path.exists():
        raise FileNotFoundError(f"{path} does not exist: nothing to resume")
    try:
        f = h5py.File(path, "r", locking=False)
    except OSError as err:
        raise OSError(f"{path} is not a readable HDF5 file: {err}") from None
    with f:
        check_run_file(path, f)
        stored_toml = stored_config(f)
        if config is not None and stored_toml:
            diffs = config_differences(stored_toml, config)
            if diffs:
                raise ValueError(
                    f"{path} was run with another config: {'; '.join(diffs)}. A resume "
                    "continues the file's own run (its config: `tumbler info --config`); "
                    "start a new file to run the edited config"
                )
        recorded_threads = f["parameters/simulation"].attrs.get("threads")
        run_attrs = dict(f["parameters/run"].attrs)
        plan = resume_point(path, f)
        last_step, last_time = _recorded_end(f)
    if recorded_threads is not None and int(recorded_threads) != int(threads):
        warnings.warn(
            f"{path} was run with {int(recorded_threads)} thread(s), resumed with {threads}: "
            "the continuation is not bitwise the one the original run would have computed",
            ResumeWarning,
            stacklevel=3,
        )
    sim = load_checkpoint(path, threads=threads)
    steps_per_sample = int(run_attrs["steps_per_sample"])
    frame_every = int(run_attrs["frame_every"])
    end_step = int(run_attrs["end_step"])
    if until is not None:
        until = check.real(
            "until",
            until,
            0.0,
            low_open=False,
            unit="s",
            kind="a finite time",
            type_error=ValueError,
        )
        end_step = int(round(until / sim.dt))
    if end_step < 0:
        raise ValueError("the file does not record a planned end: pass until=")
    # Samples lie on the grid start_step + k steps_per_sample. The checkpoint is at a sample,
    # or (sort_every > 0) at the last sort step before one: the first interval may be shorter.
    start_step = int(run_attrs["start_step"])
    target = round((end_step - start_step) / steps_per_sample)  # intervals at the end
    recorded = (last_step - start_step) // steps_per_sample if last_step >= 0 else 0
    if target < recorded:
        asked = f"{until!r} s" if until is not None else f"t = {end_step * sim.dt:.6g} s"
        raise ValueError(
            f"{path} records the run up to t = {last_time:.6g} s; resuming to {asked} would "
            f"end before that: a resume never shortens a file (give a duration >= "
            f"{last_time:.6g} s)"
        )
    if until is not None:  # the step of the last sample, as a new run records its end
        end_step = start_step + target * steps_per_sample
    if target == recorded and plan["complete"]:  # nothing to add: leave the file as it is
        return RunResult(
            time=np.array([]),
            step=np.array([], dtype=np.int64),
            observables={},
            output=path,
            steps=0,
            simulation=sim,
        )
    done = (sim.step_count - start_step) // steps_per_sample  # intervals before the checkpoint
    first = start_step + (done + 1) * steps_per_sample - sim.step_count
    remaining = max(0, target - done)
    obs = recorded_observers(path) if observers is None else as_observers(observers, sim)
    return run(
        sim,
        remaining * steps_per_sample * sim.dt,
        sample_interval=steps_per_sample * sim.dt,
        observers=obs,
        output=_Continuation(path, end_step if until is not None else None, threads),
        frame_every=frame_every,
        progress=progress,
        record_initial=False,
        first_interval=first,
    )
