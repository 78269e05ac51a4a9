"""Sweeps: many drum runs as one study, each case one task on dask.distributed.

A sweep file (TOML) names a base experiment and what to vary::

    name = "filling"                      # optional; a label for the table
    base = "paper"                        # a preset (paper, paper_split, quick, quick_split,
                                          # paper_mixed = paper, quick_mixed = quick)
                                          # or a config file, relative to the sweep file
    analyses = ["saturation", "spectrum", "angle_of_repose", "flowing_layer"]   # optional

    [set]                                 # optional: applied to every case
    "drum.length" = 0.008
    "run.duration" = 20.0

    [vary]                                # optional: every combination (the product)
    "fill.filling_fraction" = [0.3, 0.5, 0.7]
    seed = [0, 1, 2]

    [[cases]]                             # optional: explicit cases; with [vary], each of
    "mixture.r_small" = 0.75e-3           # them is combined with every combination of it
    [[cases]]
    "mixture.r_small" = 1.0e-3

Keys are config keys (``section.key`` or the top-level ``seed`` and ``dt``), values as in a
config file. Every case's config is built and validated before anything runs: a bad key or value
is refused with the case and key named. What the engine would refuse only once the beads are in
(a time step above contact time / 5 for the case's lightest beads, a periodic axis too short for
its largest) is found for every case before any case runs as well, from the config alone
(:func:`case_problem`): :func:`sweep` records such a case as failed with the reason, creates no
file for it and runs the others; :func:`plan` lists it with the reason.

Running (:func:`sweep`, ``tumbler sweep``): one task per case on a dask.distributed cluster (a
``LocalCluster`` on this machine by default: as many single-threaded workers as cores divided by
the engine threads of a run, so the cores are used and not oversubscribed, or an existing
scheduler). Each case writes ``DIR/<case>.h5`` (its trajectory) and ``DIR/<case>.json`` (its
parameters, status, error text, wall time and speed: strict JSON, null where a number is
missing); the table ``DIR/results.csv`` (and
``results.parquet`` when pyarrow is installed) is rebuilt from those files by :func:`collect`, so
it is never the only copy. Finished cases are skipped when a sweep is run again, unfinished ones
continue from their last checkpoint, a case that raises is recorded as failed without stopping
the others, and a worker that dies mid-case has its case rescheduled by dask (it resumes from the
checkpoint) or, past dask's ``allowed-failures``, recorded as failed. A lock file refuses a
second sweep on the same directory. Units: SI, as in the configs.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import fcntl
import itertools
import json
import math
import os
import re
import signal
import stat
import sys
import threading
import time
import traceback
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pandas as pd

from tumbler import presets
from tumbler import validation as check
from tumbler.contact import has_rolling_resistance
from tumbler.continuation import resume
from tumbler.experiment import build, from_config
from tumbler.io import Trajectory
from tumbler.io.locking import OutputLock, check_name, replace_file
from tumbler.presets import Config, ConfigError
from tumbler.presets.config import read_toml
from tumbler.recording import DeferredSignals
from tumbler.run_summary import RunSummary, summarize
from tumbler.simulation import available_cores

__all__ = [
    "ANALYSES",
    "Case",
    "Sweep",
    "SweepError",
    "SweepLockedError",
    "case_problem",
    "collect",
    "load_sweep",
    "plan",
    "run_case",
    "sweep",
]

#: The analyses a sweep can gather, and the table columns each brings (from RunSummary).
ANALYSES: dict[str, tuple[str, ...]] = {
    "saturation": (
        "q_final",
        "q_inf",
        "q_inf_err",
        "t_c",
        "t_c_err",
        "n_c",
        "n_c_err",
        "fit_residual_rms",
        "fit_reliable",
        "q_reference",
        "q_random_start",
        "q_final_by_f",
        "q_inf_by_f",
        "q_inf_by_f_err",
        "t_c_by_f",
        "t_c_by_f_err",
    ),
    "spectrum": ("residual_period", "residual_period_err"),
    "angle_of_repose": ("angle_of_repose", "angle_of_repose_std"),
    "flowing_layer": (
        "layer_depth",
        "layer_depth_std",
        "layer_length",
        "block_arc",
        "mean_velocity",
        "recirculation_period",
        "surface_speed_mid_chord",
        "layer_pass_time",
        "layer_passes",
        "mean_velocity_from_period",
    ),
    "centroids": (
        "centroid_period",
        "centroid_t_c",
        "centroid_t_c_err",
        "stretched_t_c",
        "stretched_t_c_err",
        "stretched_beta",
        "stretched_beta_err",
        "centroid_distance_final",
    ),
    "mixing": tuple(
        f"{name}_{when}"
        for name in (
            "lacey",
            "entropy",
            "nearest_neighbour",
            "radial_segregation",
            "axial_segregation",
        )
        for when in ("start", "final")
    ),
}
_ALWAYS = ("n_particles", "duration", "dt", "filling_fraction", "packing_fraction")
_TOP_LEVEL_KEYS = ("seed", "dt")
#: Preset names a sweep's ``base`` may use (``examples/<name>.toml`` are the same presets).
PRESETS = {"paper": presets.paper, "quick": presets.quick, **presets.EXAMPLES}
TABLE = "results.csv"
LOCK = ".sweep.lock"
#: ``started_as`` of a case refused before anything ran (:func:`case_problem`).
REFUSED = "refused"
#: The record's numbers; null in its JSON where unknown, NaN in the table.
_RECORD_NUMBERS = ("resumed_from_t", "wall_time_s", "cpu_time_s", "particle_steps_per_second")


class SweepError(ConfigError):
    """A sweep file or sweep argument is not valid (nothing has run)."""


class SweepLockedError(OSError):
    """Another sweep holds the output directory."""


@dataclass(frozen=True)
class Case:
    """One run of a sweep: its name (also its file names), the keys it sets and its config."""

    name: str
    parameters: dict[str, Any]
    config: Config = field(repr=False, compare=False)


@dataclass
class Sweep:
    """A validated sweep: its cases and what to gather."""

    name: str
    cases: list[Case]
    analyses: tuple[str, ...] = tuple(ANALYSES)
    varied: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.cases)


# --------------------------------------------------------------------------- the sweep file
def _set_key(cfg: Config, key: str, value: Any) -> None:
    """cfg[key] = value for a dotted config key; raises ConfigError naming the key."""
    if not isinstance(key, str) or not key:
        raise ConfigError(f"a key must be a non-empty string, got {key!r}")
    parts = key.split(".")
    if len(parts) == 1:
        if key not in _TOP_LEVEL_KEYS:
            sections = ", ".join(
                f.name
                for f in dataclasses.fields(Config)
                if f.name not in ("name", "description", "notes")
            )
            raise ConfigError(
                f"unknown key {key!r}: use seed, dt or section.key "
                f"(sections and top-level keys: {sections})"
            )
        setattr(cfg, key, value)
        return
    if len(parts) != 2:
        raise ConfigError(f"unknown key {key!r}: keys are 'section.key' or seed / dt")
    section, name = parts
    if (section, name) == ("contact", "friction_mixing"):  # a Config field read in [contact]
        cfg.friction_mixing = value
        return
    part = getattr(cfg, section, None) if section in _sections() else None
    if part is None:
        raise ConfigError(f"unknown section in key {key!r}; sections: {', '.join(_sections())}")
    allowed = [f.name for f in dataclasses.fields(part)]
    if name not in allowed:
        raise ConfigError(f"unknown key {key!r}; allowed in [{section}]: {', '.join(allowed)}")
    if section == "fill" and name in ("n_small", "n_large"):
        cfg.fill.filling_fraction = None
    if section == "fill" and name == "filling_fraction" and value is not None:
        cfg.fill.n_small = cfg.fill.n_large = None
    try:
        setattr(part, name, value)  # ContactParams validates here
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{key}: {err}") from None


def _sections() -> tuple[str, ...]:
    """The config's sections a sweep key may name: its fields that are parameter objects
    (not the [materials] tables or the [[pairs]] list, which a sweep key does not reach)."""
    cfg = Config()
    return tuple(
        f.name for f in dataclasses.fields(Config) if dataclasses.is_dataclass(getattr(cfg, f.name))
    )


def _base_config(base: Any, root: Path) -> Config:
    if isinstance(base, Config):
        return base.copy()
    if not isinstance(base, str) or not base:
        raise SweepError(f"base must be a preset name or a config file, got {base!r}")
    if base in PRESETS:
        return PRESETS[base]()
    path = Path(base)
    path = path if path.is_absolute() else root / path
    if not path.exists():
        raise SweepError(
            f"base {base!r} is neither a preset ({', '.join(PRESETS)}) "
            f"nor an existing config file ({path})"
        )
    return Config.from_toml(path)


def _format_value(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def case_name(parameters: Mapping[str, Any]) -> str:
    """A file-name-safe name made of the keys a case sets: the same case always gets the same
    name (so a rerun finds its files), different cases different names."""
    if not parameters:
        return "base"
    text = "__".join(f"{k}={_format_value(v)}" for k, v in parameters.items())
    return re.sub(r"[^A-Za-z0-9_.=+-]", "_", text)


def _config_value(cfg: Config, key: str) -> Any:
    """The value of a dotted config key (``seed``, ``dt`` or ``section.key``) in ``cfg``."""
    section, _, name = key.rpartition(".")
    return getattr(getattr(cfg, section) if section else cfg, name)


def _parameter_values(spec: Sweep, case: Case) -> dict[str, Any]:
    """The value of every key the sweep varies, for ``case``: the one it sets, else its config's
    (the base's or [set]'s): a table never shows NaN for a seed that a case did not vary."""
    return {
        key: case.parameters[key] if key in case.parameters else _config_value(case.config, key)
        for key in spec.varied
    }


def _as_list(key: str, value: Any) -> list:
    if isinstance(value, list):
        if not value:
            raise SweepError(f"[vary] {key!r}: the list of values is empty")
        return value
    return [value]


def parse_sweep(data: Mapping[str, Any], root: str | Path = ".") -> Sweep:
    """A :class:`Sweep` from the tables of a sweep file (see the module docstring); raises
    :class:`SweepError` naming the case and key of the first bad entry."""
    if not isinstance(data, Mapping):
        raise SweepError("a sweep must be a table of keys")
    allowed = {"name", "base", "analyses", "set", "vary", "cases"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise SweepError(f"unknown sweep key {unknown[0]!r}; allowed: {', '.join(sorted(allowed))}")
    root = Path(root)
    name = data.get("name", "sweep")
    if not isinstance(name, str):
        raise SweepError(f"name must be a string, got {name!r}")
    try:  # stored in every case's file and printed in one-line messages
        check_name(name, "sweep", reserved=False)
    except ValueError as err:
        raise SweepError(str(err)) from None
    try:
        base = _base_config(data.get("base", "paper"), root)
    except ConfigError as err:
        raise SweepError(f"base: {err}") from None
    for what in ("name", "description"):
        text = getattr(base, what)
        if isinstance(text, str) and any(ord(c) < 32 or ord(c) == 127 for c in text):
            raise SweepError(
                f"base: the config's {what} {text!r} holds a newline or another "
                "control character, which its files could not store "
                "readably"
            )
    analyses = data.get("analyses", list(ANALYSES))
    if not isinstance(analyses, list) or not all(isinstance(a, str) for a in analyses):
        raise SweepError(f"analyses must be a list of names, got {analyses!r}")
    bad = [a for a in analyses if a not in ANALYSES]
    if bad:
        raise SweepError(f"unknown analysis {bad[0]!r}; known: {', '.join(ANALYSES)}")
    common = data.get("set", {})
    vary = data.get("vary", {})
    explicit = data.get("cases", [{}])
    for label, table in (("set", common), ("vary", vary)):
        if not isinstance(table, Mapping):
            raise SweepError(f"[{label}] must be a table of config keys")
    if not isinstance(explicit, list) or not all(isinstance(c, Mapping) for c in explicit):
        raise SweepError("[[cases]] must be an array of tables of config keys")
    explicit = explicit or [{}]
    try:
        for key, value in common.items():
            _set_key(base, key, value)
    except ConfigError as err:
        raise SweepError(f"[set]: {err}") from None
    try:
        base.validate()
    except ConfigError as err:
        if _bad_value(base):  # else the cases' own values may make the runs possible
            raise SweepError(f"[set]: {err}") from None
    keys = list(vary)
    grid = list(itertools.product(*(_as_list(k, vary[k]) for k in keys)))
    cases: list[Case] = []
    seen: dict[str, int] = {}
    for extra in explicit:
        for values in grid:
            parameters = {**dict(extra), **dict(zip(keys, values, strict=True))}
            cfg = base.copy()
            label = case_name(parameters)
            try:
                for key, value in parameters.items():
                    _set_key(cfg, key, value)
                cfg.name = f"{name}/{label}"
            except ConfigError as err:
                raise SweepError(f"case {label}: {err}") from None
            try:
                cfg.validate()
            except ConfigError as err:
                if _bad_value(cfg):
                    raise SweepError(f"case {label}: {err}") from None
                # allowed values the run would be refused with: kept, to be marked before any
                # case runs (case_problem says why again)
            if label in seen:
                raise SweepError(f"case {label} appears twice")
            seen[label] = len(cases)
            cases.append(Case(label, parameters, cfg))
    varied = tuple(dict.fromkeys(k for c in cases for k in c.parameters))
    return Sweep(name=name, cases=cases, analyses=tuple(analyses), varied=varied)


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file (TOML)."""
    path = Path(path)
    try:
        data = read_toml(path, kind="sweep")
    except ConfigError as err:
        raise SweepError(str(err)) from None
    return parse_sweep(data, root=path.parent)


# --------------------------------------------------------------------------- one case
def case_problem(config: Config) -> str | None:
    """Why ``config`` cannot run, found from the config alone before anything runs, or None.

    First the config's own checks (:meth:`Config.validate`, on a copy), then the engine's checks
    of the beads present, which it makes only once they are added (a case would fill, and
    could settle, first): the time step against the contact time, dt <= t_c / 5, and the
    periodic axis against the largest bead, L > 2 (2 R_max + skin). Those depend on the beads
    only through the two lightest masses and the two largest radii (t_c of the lightest pair
    and of the lightest bead at the wall, ``Engine::contact_time``; for the linear law t_c =
    pi / (sqrt(k_n / m*) sqrt(1 - x^2)), x the damping ratio of e_pp or e_pw, docs/model.md, after
    Dury & Ristow 1998, J. Phys. I France 7, 737), so the config's drum and contact law
    (:func:`tumbler.experiment.build`: the empty Simulation) are given at most two beads of each
    species present (:meth:`Config.bead_counts`, the fill's counts), of its smallest and of its
    largest possible radius (one radius: the same beads), on a small square grid at the
    drum's centre: the engine's own checks of them are its checks of the filled drum (for a
    size distribution, of every draw), in a millisecond and without allocating the bed. A
    drum too small for that grid is filled for the check instead.

    Returns the message of the check that fails, naming the value and its limit."""
    try:
        config = config.copy().validate()
        counts = config.bead_counts()
        radii, labels, density = [], [], []
        for kind, count in zip(config.to_mixture().species, counts, strict=True):
            sizes = {
                getattr(kind, "min_radius", kind.radius),
                getattr(kind, "max_radius", kind.radius),
            }
            for radius in sorted(sizes):
                n = min(int(count), 2)
                radii += [radius] * n
                labels += [kind.label] * n
                density += [kind.density] * n
        r = np.asarray(radii, dtype=float)
        side = math.ceil(math.sqrt(len(r)))
        spacing = 2.1 * r.max(initial=0.0)  # the beads do not touch
        reach = math.sqrt(2.0) * 0.5 * (side - 1) * spacing + r.max(initial=0.0)
        if not r.size or reach > 0.5 * config.drum.diameter:
            from_config(config)  # the fill's own beads
            return None
        grid = (np.arange(side) - 0.5 * (side - 1)) * spacing
        x, y = (a.ravel()[: len(r)] for a in np.meshgrid(grid, grid))
        build(config).add_particles(
            np.column_stack([x, y, np.zeros_like(x)]),
            r,
            species=np.asarray(labels, dtype=np.int32),
            density=np.asarray(density),
        )
    except (ValueError, TypeError) as err:  # ConfigError is a ValueError
        return str(err)
    return None


def _bad_value(config: Config) -> bool:
    """Whether :meth:`Config.validate` refuses ``config`` for a value (the sweep file's
    mistake: the sweep is refused) rather than for values that are each allowed but make a run
    the limits or the engine refuse (that case's problem: it is marked, the others run).
    ``Config.estimate`` checks the values and not the limits; a config without it has no
    limits in ``validate``."""
    estimate = getattr(config, "estimate", None)
    if estimate is None:
        return True
    try:
        config.copy().estimate()
    except ConfigError:
        return True
    return False


def _file_status(h5: Path) -> str:
    """'missing', 'unreadable' or the file's own status ('running', 'complete', ...)."""
    if not h5.exists():
        return "missing"
    try:
        with Trajectory(h5) as tr:
            return tr.status
    except Exception:  # killed while the file was being created
        return "unreadable"


def _has_checkpoint(h5: Path) -> bool:
    try:
        with h5py.File(h5, "r", locking=False) as f:
            return int(f["tumbler/checkpoint/active"][0]) >= 0
    except Exception:
        return False


_IGNORED = {("name",), ("description",), ("notes",), ("run", "duration")}


def _flatten(data: Mapping[str, Any], prefix: tuple = ()) -> dict[tuple, Any]:
    out: dict[tuple, Any] = {}
    for key, value in data.items():
        if isinstance(value, Mapping):
            out.update(_flatten(value, (*prefix, key)))
        else:
            out[(*prefix, key)] = value
    return out


def config_mismatch(old: Config, new: Config) -> str | None:
    """What differs between the config a case's file was made with and the config the sweep
    now gives it, other than its name and a longer run (None: nothing). A sweep refuses to
    reuse a file made with other settings: its results would be passed off as the new ones.
    The rolling law alone is no difference where neither has rolling resistance."""
    old_tables, new_tables = old.to_dict(), new.to_dict()
    a, b = _flatten(old_tables), _flatten(new_tables)
    ignored = _IGNORED
    if not (has_rolling_resistance(old_tables) or has_rolling_resistance(new_tables)):
        ignored = ignored | {("contact", "rolling_law")}  # no rolling torque: one model
    for key in sorted(set(a) | set(b), key=str):
        if key in ignored or a.get(key) == b.get(key):
            continue
        return f"{'.'.join(key)}: {a.get(key)!r} in the file, {b.get(key)!r} in the sweep"
    if new.run.duration < old.run.duration - 1e-9:
        return (
            f"run.duration: {old.run.duration!r} s in the file, {new.run.duration!r} s in "
            "the sweep (a sweep never shortens a run)"
        )
    return None


def _covers(h5: Path, duration: float) -> bool:
    """True when the file's samples reach ``duration`` [s]: its last sample lies within half a
    sample interval of it (samples fall on whole steps, so rarely on the duration itself)."""
    with Trajectory(h5) as tr:
        t, _ = tr.observable(tr.observable_names[0])
        par = tr.file["parameters"]
        interval = int(par["run"].attrs["steps_per_sample"]) * float(par["simulation"].attrs["dt"])
    return len(t) > 0 and float(t[-1]) >= duration - 0.5 * interval


def _foreign(h5: Path, config: Config) -> str | None:
    """Why the readable file ``h5`` at a case's path is not that case's file (another run
    wrote it: another seed, other parameters, a longer duration; or it stores no config), or
    None when its stored config is the case's (up to a shorter run, which the case continues).
    """
    try:
        old = Config.from_trajectory(h5)
    except Exception as err:  # a config that no longer validates, unreadable text, ...
        return f"{h5.name}'s stored config cannot be read ({type(err).__name__}: {err})"
    if old is None:
        return f"{h5.name} stores no config, so it cannot be this case's file"
    problem = config_mismatch(old, config)
    return None if problem is None else f"{h5.name} was made with other settings ({problem})"


def run_case(config_toml: str, h5_path: str, threads: int = 1) -> dict[str, Any]:
    """Run one case to completion (the task a sweep submits). Resumes a file that holds a
    checkpoint, skips a complete one, and never raises: a failure is returned as
    ``{"status": "failed", "error": ...}``. Returns what the case's JSON record holds besides
    its parameters: status, error, wall time and CPU time of this process [s] (they differ when
    more runs than cores share the machine), particle-steps/s, and how it was started.

    The file's lock is held throughout (a ``tumbler run`` writing the path is refused, and
    refused the path while the case runs), and a file found at the path is taken, skipped or
    continued only if its stored config is the case's (:func:`config_mismatch`): another run's
    file (``started_as = "foreign"``) or one that cannot be read (``"unreadable"``) is a failed
    case with the reason, and is kept as it is, never deleted or overwritten."""
    h5 = Path(h5_path)
    out: dict[str, Any] = {
        "status": "failed",
        "error": "",
        "wall_time_s": math.nan,
        "cpu_time_s": math.nan,
        "particle_steps_per_second": math.nan,
        "started_as": "new",
        "resumed_from_t": math.nan,
        "host": os.uname().nodename,
        "pid": os.getpid(),
    }
    start, cpu_start = time.perf_counter(), time.process_time()
    try:
        cfg = Config.from_toml_string(config_toml)
        with OutputLock(h5) as lock:  # before the path is looked at: nobody writes it meanwhile
            status = _file_status(h5)
            problem = None
            if status == "unreadable":
                out["started_as"] = "unreadable"
                problem = (
                    f"{h5.name} exists but is not a readable tumbler file; it is kept: "
                    "move it away (or delete it) and run the sweep again with "
                    "--retry-failed"
                )
            elif status != "missing":
                problem = _foreign(h5, cfg)
                if problem is not None:
                    out["started_as"] = "foreign"
                    problem += (
                        "; it is kept: move it away and run the sweep again with --retry-failed"
                    )
            if problem is not None:
                out["error"] = f"not this case's file: {problem}"
                return out
            if status == "complete" and _covers(h5, cfg.run.duration):
                out.update(status="complete", started_as="skipped")
                return out
            # "unknown": a status record torn by a kill; the checkpoint decides
            if status in (
                "running",
                "interrupted",
                "failed",
                "complete",
                "unknown",
            ) and _has_checkpoint(h5):
                with Trajectory(h5) as tr:
                    out["resumed_from_t"] = float(tr.summary()["checkpoint"]["time"])
                out["started_as"] = "resumed"
                result = resume(
                    h5,
                    threads=threads,
                    until=cfg.run.duration,
                    progress=False,
                    lock=lock,
                    config=cfg,
                )
            else:  # none yet, or this case's own file created without a checkpoint: replaced
                experiment = from_config(cfg, threads=threads)
                experiment.settle()
                result = experiment.run(output=h5, progress=False, lock=lock)
        out["particle_steps_per_second"] = float(result.particle_steps_per_second)
        out["status"] = "complete"
    except Exception as err:  # recorded, never raised: one case must not stop the others
        out["error"] = f"{type(err).__name__}: {err}"
        out["traceback"] = traceback.format_exc(limit=8)
    out["wall_time_s"] = time.perf_counter() - start
    out["cpu_time_s"] = time.process_time() - cpu_start
    return out


def _record_path(out_dir: Path, case: Case) -> Path:
    return out_dir / f"{case.name}.json"


def _write_record(out_dir: Path, case: Case, outcome: Mapping[str, Any]) -> None:
    """The case's JSON record, written atomically (a temporary file renamed over it)."""
    path = _record_path(out_dir, case)
    old = _read_record(path)
    record = {"case": case.name, "parameters": case.parameters, **outcome}
    if outcome.get("started_as") == "skipped" and old:  # keep the run's own timing
        record = {**old, "status": outcome["status"]}
    text = json.dumps(_json_safe(record), indent=1, default=_json_default, allow_nan=False)
    replace_file(path, text + "\n", tmp=path.with_suffix(".json.tmp"))  # never through a link


def _json_default(value: Any) -> Any:
    if hasattr(value, "item"):
        return _json_safe(value.item())
    return str(value)


def _json_safe(value: Any) -> Any:
    """``value`` with every NaN or infinity replaced by None (null): JSON has no NaN, and a
    record with one is not read by a strict parser (``jq``, JavaScript, ...)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.generic):
        return _json_safe(value.item())
    return value


def _record_number(record: Mapping[str, Any], key: str) -> float:
    """A number of a record as a float, NaN where it is null or missing."""
    value = record.get(key)
    return math.nan if value is None else float(value)


def _settled(h5: Path) -> bool:
    """Whether the run's settle step converged (its file's settle report; False without one)."""
    try:
        with Trajectory(h5) as tr:
            report = tr.settle_report
    except Exception:
        return False
    return bool(report is not None and report.converged)


def _read_record(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


# --------------------------------------------------------------------------- the table
def _row(out_dir: Path, spec: Sweep, case: Case) -> dict[str, Any]:
    record = _read_record(_record_path(out_dir, case)) or {}
    h5 = out_dir / f"{case.name}.h5"
    row: dict[str, Any] = {"case": case.name, **_parameter_values(spec, case)}
    status = record.get("status", "not run")
    file_status = _file_status(h5)
    foreign = _foreign(h5, case.config) if file_status not in ("missing", "unreadable") else None
    if foreign is not None:  # another run's file at the case's path: none of its results
        status, file_status = "failed", "foreign"
    elif file_status == "complete" and not _covers(h5, case.config.run.duration):
        status = "file complete, short of run.duration"  # an extended run not yet continued
    elif file_status == "complete":
        status = "complete"
    elif status == "complete":  # the record says complete but the file does not: trust the file
        status = f"file {file_status}"
    elif status == "not run" and file_status != "missing":  # started, no record yet
        status = f"file {file_status}"
    row["status"] = status
    row["error"] = foreign or record.get("error", "")
    row["started_as"] = record.get("started_as", "")
    for key in _RECORD_NUMBERS:
        row[key] = _record_number(record, key)
    summary = RunSummary()
    if file_status not in ("missing", "unreadable", "foreign"):
        try:
            summary = summarize(h5)
        except Exception as err:
            row["error"] = row["error"] or f"summary: {type(err).__name__}: {err}"
    values = summary.as_row()
    for key in _ALWAYS:
        if not (key in case.parameters and math.isnan(values[key])):  # no file: the case's dt
            row[key] = values[key]
    row["settled"] = file_status not in ("missing", "unreadable", "foreign") and _settled(h5)
    for analysis in spec.analyses:
        for key in ANALYSES[analysis]:
            row[key] = values[key]
    return row


def collect(sweep_: Sweep | str | Path, out_dir: str | Path, write: bool = True) -> pd.DataFrame:
    """The results table of a sweep, rebuilt from its case files (one row per case, in the
    sweep's order); with ``write``, also saved as ``results.csv`` (and ``results.parquet`` when
    pyarrow is installed) in ``out_dir``."""
    spec = sweep_ if isinstance(sweep_, Sweep) else load_sweep(sweep_)
    out = Path(out_dir)
    table = pd.DataFrame([_row(out, spec, c) for c in spec.cases])
    if write:
        out.mkdir(parents=True, exist_ok=True)
        # never through a link planted at the table's temporary name (replace_file)
        replace_file(out / TABLE, table.to_csv(index=False), tmp=out / (TABLE + ".tmp"))
        try:
            import pyarrow  # noqa: F401  (optional: the parquet copy only where it is installed)
        except ImportError:
            pass
        else:
            import io

            buffer = io.BytesIO()
            table.to_parquet(buffer, index=False)
            replace_file(
                out / "results.parquet", buffer.getvalue(), tmp=out / "results.parquet.tmp"
            )
    return table


# --------------------------------------------------------------------------- running
class _DirectoryLock:
    """An exclusive lock on a sweep's output directory (flock on DIR/.sweep.lock), released
    when the sweep ends or its process dies."""

    def __init__(self, out_dir: Path) -> None:
        self.path = out_dir / LOCK
        self.fd: int | None = None

    def __enter__(self) -> _DirectoryLock:
        refused = SweepLockedError(
            f"the sweep's lock file {self.path} is a symbolic link or "
            "not a regular file: refusing to write through it (remove "
            "it)"
        )
        try:  # O_NOFOLLOW: a link planted at the lock's name must not get its target truncated
            fd = os.open(
                self.path,
                os.O_RDWR | os.O_CREAT | os.O_CLOEXEC | os.O_NOFOLLOW | os.O_NONBLOCK,
                0o644,
            )
        except OSError as err:
            if err.errno == errno.ELOOP:
                raise refused from None
            raise
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise refused
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode(errors="replace").strip() or "another process"
            os.close(fd)
            raise SweepLockedError(
                f"{self.path.parent} is in use by another sweep ({holder}); "
                "wait for it to finish or use another directory"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()} on {os.uname().nodename}\n".encode())
        self.fd = fd
        return self

    def __exit__(self, *exc) -> None:
        if self.fd is not None:
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)
            self.fd = None


def _check_existing_files(spec: Sweep, out: Path) -> None:
    """Refuse (SweepError, before anything runs) a directory whose case files were made with
    other settings than the sweep now gives those cases."""
    for case in spec.cases:
        h5 = out / f"{case.name}.h5"
        if _file_status(h5) in ("missing", "unreadable"):
            continue
        record = _read_record(_record_path(out, case)) or {}
        if record.get("started_as") == "foreign":  # recorded as failed with the reason already
            continue
        old = Config.from_trajectory(h5)
        problem = config_mismatch(old, case.config) if old is not None else None
        if problem:
            raise SweepError(
                f"case {case.name}: {h5} was made with other settings ({problem}); "
                "run this sweep in another directory"
            )


def default_layout(threads_per_run: int = 1, workers: int | None = None) -> tuple[int, int]:
    """(workers, threads per run) that use this machine's cores without oversubscribing them:
    one thread per run and one worker per core by default (the most runs per hour)."""
    threads_per_run = check.integer(
        "threads_per_run", threads_per_run, 1, error=SweepError, type_error=None
    )
    if workers is None:
        workers = max(1, available_cores() // threads_per_run)
    else:
        workers = check.integer("workers", workers, 1, error=SweepError, type_error=None)
    return workers, threads_per_run


def sweep(
    sweep_file: str | Path | Sweep,
    out_dir: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    threads_per_run: int = 1,
    progress: bool = True,
    retry_failed: bool = False,
    on_case_done=None,
) -> pd.DataFrame:
    """Run every case of a sweep (see the module docstring) and return the results table.

    Args:
        sweep_file: a sweep file (TOML) or a :class:`Sweep`.
        out_dir: directory of the case files and the table (created; locked while running).
        scheduler: address of a running dask scheduler (``tcp://host:8786``); None: a
            ``LocalCluster`` on this machine with ``workers`` worker processes.
        workers: local workers; default: cores // threads_per_run.
        threads_per_run: engine threads of each case.
        progress: a progress bar over the cases (done / running / failed).
        retry_failed: run again the cases recorded as failed (they resume from their last
            checkpoint if they have one); by default they are kept as they are.
        on_case_done: called as ``on_case_done(case, record)`` after each case (e.g. to commit
            its results), and for each case refused before anything ran.

    Every case still to run is checked first (:func:`case_problem`): one the engine would refuse
    is recorded as failed with the reason (``started_as = "refused"``, no run file) before any
    case runs, and the others run.

    Returns:
        the table :func:`collect` builds (also written to ``out_dir/results.csv``).
    """
    # Lazy: dask.distributed takes seconds to import, and only a sweep that runs needs it.
    from distributed import Client
    from tqdm.auto import tqdm

    spec = sweep_file if isinstance(sweep_file, Sweep) else load_sweep(sweep_file)
    n_workers, threads = default_layout(threads_per_run, workers)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with _DirectoryLock(out):
        _check_existing_files(spec, out)
        todo = []
        for case in spec.cases:
            h5 = out / f"{case.name}.h5"
            record = _read_record(_record_path(out, case))
            if (
                _file_status(h5) == "complete"
                and record
                and record.get("status") == "complete"
                and _covers(h5, case.config.run.duration)
            ):
                continue  # finished: nothing to do
            if record and record.get("status") == "failed" and not retry_failed:
                continue
            todo.append(case)
        refused = []
        for case in todo:
            problem = case_problem(case.config)
            if problem is not None:
                refused.append(case)
                outcome = {
                    "status": "failed",
                    "error": f"refused before running: {problem}",
                    "started_as": REFUSED,
                    **dict.fromkeys(_RECORD_NUMBERS, math.nan),
                }
                _write_record(out, case, outcome)
                if progress:
                    print(f"{spec.name}: case {case.name} not run: {problem}", file=sys.stderr)
                if on_case_done is not None:
                    on_case_done(case, outcome)
        todo = [case for case in todo if case not in refused]
        if todo and (out / TABLE).exists():
            # The table of an earlier run lists results the cases to run now will change (a
            # longer run.duration, a retried case): rebuilt from the files before any case
            # runs, so that an interrupted sweep never leaves a table that is out of date.
            collect(spec, out)
        if todo:
            cluster = client = bar = None
            interrupted = False
            # Ctrl-C and SIGTERM raised only where the client polls its cases (_completed),
            # never in dask's or h5py's code, where a dropped SIGTERM left the sweep running
            signals = DeferredSignals(take_marked=True).__enter__()
            try:
                if scheduler is None:
                    with _quiet_workers():  # Ctrl-C is the client's: it stops the workers
                        cluster = _local_cluster(min(n_workers, len(todo)))
                    client = Client(cluster)
                else:
                    client = Client(scheduler, timeout="30s")
                if progress and client.dashboard_link:
                    print(f"dask dashboard: {client.dashboard_link}")
                futures = {}
                for case in todo:
                    future = client.submit(
                        run_case,
                        case.config.to_toml(),
                        str((out / f"{case.name}.h5").resolve()),
                        threads,
                        key=f"tumbler-case-{spec.name}-{case.name}-{time.time_ns()}",
                        pure=False,
                    )
                    futures[future] = case
                done, failed = 0, len(refused)
                bar = tqdm(
                    total=len(spec.cases),
                    initial=len(spec.cases) - len(todo),
                    unit="case",
                    desc=spec.name,
                    disable=not progress,
                )
                for future in _completed(futures, signals):
                    case = futures[future]
                    try:
                        outcome = future.result()
                    except Exception as err:  # the worker died too often (KilledWorker), ...
                        outcome = {"status": "failed", "error": f"{type(err).__name__}: {err}"}
                    _write_record(out, case, outcome)
                    done += 1
                    failed += outcome.get("status") != "complete"
                    running = _running(client)
                    queued = len(todo) - done - running
                    bar.set_postfix_str(
                        f"done {done + len(refused) - failed}, failed {failed}, "
                        f"running {running}, queued {queued}"
                    )
                    bar.update(1)
                    if on_case_done is not None:
                        on_case_done(case, outcome)
                    signals.check()
                bar.close()
            except KeyboardInterrupt as err:
                # Ctrl-C or SIGTERM: the cases under way stop where their last checkpoint is
                # (their files say "running" and resume at the next sweep); the workers are
                # closed and the table rebuilt from the files before the interrupt goes on.
                interrupted = True
                if bar is not None:
                    bar.close()  # before the command line's message, on a line of its own
                with _quiet_shutdown():
                    if cluster is not None:
                        _stop_local_workers(cluster)
                    if client is not None:
                        client.close()
                    if cluster is not None:
                        cluster.close()
                collect(spec, out)
                err.tumbler_table = out / TABLE  # the command line says it is up to date
                raise
            finally:
                signals.__exit__()
                if not interrupted:
                    if client is not None:
                        client.close()
                    if cluster is not None:
                        cluster.close()
        return collect(spec, out)


#: how often the client looks at its cases and for a signal [s]
_POLL = 0.2


def _completed(futures, signals: DeferredSignals):
    """The futures as they complete (in that order), checking for a signal between polls
    (``Future.done`` is the client's own state: no message to the scheduler)."""
    pending = list(futures)
    while pending:
        signals.check()
        finished = [f for f in pending if f.done()]
        if not finished:
            time.sleep(_POLL)
            continue
        for future in finished:
            pending.remove(future)
            yield future


@contextlib.contextmanager
def _ignoring_sigint():
    """SIGINT ignored inside the block (main thread only: a no-op elsewhere)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


#: The multiprocessing resource tracker's complaint when the workers of an interrupted sweep
#: are killed: it removes their semaphores itself, so the warning says nothing to act on.
_TRACKER_WARNING = "ignore:resource_tracker:UserWarning"


def _local_cluster(n_workers: int):
    """The sweep's LocalCluster: ``n_workers`` single-threaded worker processes, and no
    heartbeat deadline (dask's ``worker-ttl``, 5 minutes by default). A sweep's processes that
    are suspended together (a laptop asleep, a job stopped with SIGSTOP and continued) miss
    their heartbeats; with the deadline the scheduler then dropped every worker on waking, and
    each case started again from its last checkpoint. A worker process that dies is still seen
    at once, by its nanny and by the closed connection."""
    import dask
    from distributed import LocalCluster

    with dask.config.set({"distributed.scheduler.worker-ttl": None}):
        return LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            silence_logs=40,
        )


@contextlib.contextmanager
def _quiet_workers():
    """While the local workers start: SIGINT ignored, which they inherit, so a Ctrl-C at the
    terminal (sent to the whole process group) reaches the client only, which stops them,
    instead of each worker printing its own traceback (a Ctrl-C during those seconds is lost:
    a disposition is the process's, and a blocked signal does not survive the spawns); and
    the resource tracker started with them told not to warn about the semaphores of killed
    workers (:data:`_TRACKER_WARNING`)."""
    before = os.environ.get("PYTHONWARNINGS")
    os.environ["PYTHONWARNINGS"] = ",".join(filter(None, [before, _TRACKER_WARNING]))
    try:
        with _ignoring_sigint():
            yield
    finally:
        if before is None:
            os.environ.pop("PYTHONWARNINGS", None)
        else:
            os.environ["PYTHONWARNINGS"] = before


def _stop_local_workers(cluster) -> None:
    """Kill the worker processes of an interrupted sweep's LocalCluster at once: their cases
    are abandoned at their last checkpoint (a killed case's file is intact and resumes), and
    a worker left running while its scheduler closes logs errors about lost heartbeats."""
    for nanny in list(getattr(cluster, "workers", {}).values()):
        pid = getattr(nanny, "pid", None)
        if pid:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:  # already gone
                pass


@contextlib.contextmanager
def _quiet_shutdown():
    """While the cluster closes after an interrupt: dask's own log messages and tracebacks of
    the tasks it cancels are not the user's business (the interrupt says what happened)."""
    import logging

    loggers = [logging.getLogger(name) for name in ("distributed", "tornado", "asyncio")]
    levels = [log.level for log in loggers]
    for log in loggers:
        log.setLevel(logging.CRITICAL + 1)
    try:
        with _ignoring_sigint():  # a second Ctrl-C must not break the shutdown half way
            yield
    except Exception:  # a close that fails after an interrupt changes nothing on disk
        pass
    finally:
        for log, level in zip(loggers, levels, strict=True):
            log.setLevel(level)


def _executing(dask_worker) -> int:
    """Tasks this worker is executing (run on each worker by :func:`_running`)."""
    return len(dask_worker.state.executing)


def _running(client) -> int:
    """Cases the workers are running now (0 if they cannot say). Not ``client.processing()``:
    that also counts the tasks the scheduler has handed a worker ahead of its thread (with one
    thread per worker it said "running 2" while one case ran)."""
    try:
        return sum(client.run(_executing).values())
    except Exception:
        return 0


# --------------------------------------------------------------------------- the cost
def _step_doubling(sim, seconds: float, until_time: float = math.inf) -> int:
    """Step sim in calls of 50, 100, ... 20000 steps until `seconds` of wall time have passed
    or its time reaches until_time; returns the steps taken."""
    t0, n, taken = time.perf_counter(), 50, 0
    while sim.time < until_time and time.perf_counter() - t0 < seconds:
        sim.step(n)
        taken += n
        n = min(2 * n, 20000)
    return taken


def _let_the_fill_fall(sim, max_wall_seconds: float) -> float:
    """Step a freshly filled case until its beads have had the time to fall across the drum
    (sqrt(2 D / |g|), D the drum's diameter) or for max_wall_seconds, whichever comes first;
    returns the simulated time reached [s]. A fill still falling has few contacts and steps
    1.5-3x faster than the bed it becomes, so a rate measured on it projects too little time."""
    g = float(np.linalg.norm(sim.gravity))
    fall = math.sqrt(4.0 * sim.drum.radius / g) if g > 0 else 0.0
    sim.step(50)  # the neighbour list is built in the first step
    _step_doubling(sim, max_wall_seconds, until_time=fall)
    return float(sim.time)


def _measured_rate(sim, seconds: float) -> float:
    """Particle-steps per wall second of sim over about `seconds` of stepping."""
    t0 = time.perf_counter()
    taken = _step_doubling(sim, seconds)
    elapsed = time.perf_counter() - t0
    return sim.n_particles * taken / elapsed if elapsed > 0 else math.nan


def plan(
    sweep_file: str | Path | Sweep,
    *,
    workers: int | None = None,
    threads_per_run: int = 1,
    measure_seconds: float = 2.0,
) -> pd.DataFrame:
    """What a sweep costs before it runs: per case the value of every varied key, the particle
    count, time step, steps (settling cap + run), particle-steps and the projected wall time on
    this machine, from a short measured run of the largest case (``measure_seconds`` of wall
    time, 0: no measurement; the projection is then NaN), measured once its fill has fallen
    (:func:`_let_the_fill_fall`, at most 5 ``measure_seconds`` more; ``attrs["measured_from_time"]``
    is the simulated time [s] the measurement began at). A case the engine would refuse
    (:func:`case_problem`) is listed with the reason in ``problem`` (empty for the others), its
    bead count and its config's dt, and no steps; it adds nothing to the totals. ``attrs`` of
    the returned table hold the totals and ``invalid``, the number of refused cases."""
    spec = sweep_file if isinstance(sweep_file, Sweep) else load_sweep(sweep_file)
    n_workers, threads = default_layout(threads_per_run, workers)
    rows, largest = [], None
    for case in spec.cases:
        cfg = case.config
        row = {"case": case.name, **_parameter_values(spec, case)}
        problem = case_problem(cfg)
        sim = None
        if problem is None:
            try:
                sim = from_config(cfg, threads=threads).simulation
            except (ValueError, TypeError) as err:  # a fill that fails: listed, not raised
                problem = str(err)
        if sim is None:
            try:
                beads = sum(cfg.bead_counts())
            except (ValueError, OverflowError):  # no count to give (an impossible fill)
                beads = pd.NA
            row.update(
                n_particles=beads,
                dt=math.nan if cfg.dt is None else cfg.dt,
                steps=pd.NA,
                particle_steps=math.nan,
                problem=problem,
            )
            rows.append(row)
            continue
        steps = math.ceil(cfg.settle.max_time / sim.dt) + math.ceil(cfg.run.duration / sim.dt)
        row.update(
            n_particles=sim.n_particles,
            dt=sim.dt,
            steps=steps,
            particle_steps=float(sim.n_particles) * steps,
            problem="",
        )
        rows.append(row)
        if largest is None or sim.n_particles > largest.n_particles:
            largest = sim
    table = pd.DataFrame(rows)
    invalid = int((table["problem"] != "").sum())
    # whole numbers stay whole where a refused case has none (pandas' nullable integers)
    for column in ("n_particles", "steps"):
        table[column] = table[column].astype("Int64" if invalid else "int64")
    problems = table.pop("problem")
    rate, measured_from = math.nan, math.nan
    if measure_seconds > 0 and largest is not None:
        measured_from = _let_the_fill_fall(largest, 5.0 * measure_seconds)
        rate = _measured_rate(largest, measure_seconds)
    table["projected_wall_s"] = table["particle_steps"] / rate
    table["problem"] = problems
    total = float(table["particle_steps"].sum())
    projected = total / rate / n_workers if rate == rate else math.nan  # rate is NaN unmeasured
    table.attrs.update(
        workers=n_workers,
        threads_per_run=threads,
        particle_steps_per_second=rate,
        measured_from_time=measured_from,
        total_particle_steps=total,
        projected_wall_s=projected,
        invalid=invalid,
    )
    return table
