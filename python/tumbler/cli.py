"""The ``tumbler`` command line: run a config, inspect a file, draw a snapshot.

tumbler run CONFIG.toml -o RUN.h5 [--threads N] [--resume] [--force] [--no-progress]
            [--author "Name <email>"]
tumbler info RUN.h5 [--json]
tumbler snapshot RUN.h5 --time 5.3 -o snap.png
tumbler export RUN.h5 --format lammps-dump|vtu -o OUT [--frames a:b]
tumbler sweep SWEEP.toml -o DIR [--scheduler ADDRESS] [--workers N] [--threads-per-run T] [--plan]
tumbler --version
"""

from __future__ import annotations

import argparse
import json
import sys
import textwrap
from pathlib import Path

from tumbler._core import SimulationError
from tumbler._provenance import version_string
from tumbler.analysis.fits import fit_summary
from tumbler.experiment import from_config
from tumbler.io import Trajectory, resume, save_snapshot
from tumbler.io.export import add_parser as add_export_parser
from tumbler.io.export import run_cli as run_export
from tumbler.io.hdf5 import estimated_size
from tumbler.io.locking import OutputLock, check_free_space, check_writable
from tumbler.presets import Config, ConfigError
from tumbler.simulation import available_cores


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="tumbler",
        description="DEM simulations of rotating drums (Dury & Ristow 1998). "
        "Configs are TOML files (see examples/*.toml); results are HDF5 (H5MD layout).",
    )
    p.add_argument("--version", action="version", version=version_string())
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    r = sub.add_parser("run", help="fill, settle and run a config, writing an HDF5 trajectory")
    r.add_argument("config", type=Path, help="experiment config (TOML)")
    r.add_argument("-o", "--output", type=Path, required=True, help="HDF5 file to write")
    r.add_argument("--threads", type=int, default=1, help="engine threads (default 1)")
    r.add_argument(
        "--resume",
        action="store_true",
        help="continue OUTPUT from its last checkpoint up to the config's duration",
    )
    r.add_argument("--force", action="store_true", help="replace an existing OUTPUT")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--author", default=None,
                   help='the file\'s H5MD author, "Name" or "Name <email>" (default: '
                        "$TUMBLER_AUTHOR, else the login name)")  # fmt: skip
    i = sub.add_parser("info", help="summarise an HDF5 trajectory")
    i.add_argument("file", type=Path)
    i.add_argument("--json", action="store_true", help="print JSON")
    i.add_argument("--config", action="store_true",
                   help="print the config stored in the file (TOML, defaults filled)")  # fmt: skip
    s = sub.add_parser("snapshot", help="cross-section image of one frame")
    s.add_argument("file", type=Path)
    s.add_argument("--time", type=float, default=None, help="time [s]; default the last frame")
    s.add_argument("-o", "--output", type=Path, required=True, help="image file (.png)")
    add_export_parser(sub)
    w = sub.add_parser("sweep", help="run many cases of a sweep file on dask, one results table")
    w.add_argument("sweep", type=Path, help="sweep file (TOML, see tumbler.sweeps)")
    w.add_argument("-o", "--output", type=Path, help="directory of the case files and table")
    w.add_argument("--scheduler", help="address of a running dask scheduler (default: a "
                   "LocalCluster on this machine)")  # fmt: skip
    w.add_argument("--workers", type=int, default=None,
                   help="local workers (default: cores // threads-per-run)")  # fmt: skip
    w.add_argument("--threads-per-run", type=int, default=1, help="engine threads of each case")
    w.add_argument("--plan", action="store_true",
                   help="print the cases and their projected cost; run nothing")  # fmt: skip
    w.add_argument("--retry-failed", action="store_true", help="run failed cases again")
    w.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _run(args) -> int:
    cfg = Config.from_toml(args.config)  # ConfigError before anything runs
    if args.threads < 1:
        raise ValueError(f"--threads must be >= 1, got {args.threads}")
    cores = available_cores()
    if args.threads > cores:
        print(f"tumbler: warning: --threads {args.threads} is more than the {cores} cores "
              "available: the workers share them, no faster than fewer threads",
              file=sys.stderr)  # fmt: skip
    # The output is checked and locked before anything else: a second run on the same file is
    # refused here, and a run that cannot write fails before minutes of filling and settling.
    with OutputLock(args.output) as lock:
        if args.resume:
            if not args.output.exists():
                raise FileNotFoundError(f"--resume: {args.output} does not exist")
            args.stage = "run"
            res = resume(args.output, threads=args.threads, until=cfg.run.duration,
                         progress=not args.no_progress, lock=lock)  # fmt: skip
            print(f"resumed {args.output}: {res.steps} steps in {res.wall_time:.1f} s")
            return 0
        check_writable(args.output, force=args.force)
        args.stage = "set-up"
        experiment = from_config(cfg, threads=args.threads)
        sim = experiment.simulation
        if cfg.run.sample_interval < 0.5 * sim.dt:
            raise ConfigError(f"{args.config}: run.sample_interval = {cfg.run.sample_interval!r}"
                              f" s is shorter than the time step dt = {sim.dt:.4g} s (sample at "
                              "most once per step)")  # fmt: skip
        samples = round(cfg.run.duration / cfg.run.sample_interval) + 1
        check_free_space(args.output, estimated_size(sim.n_particles, samples,
                                                     cfg.run.frame_every, 3))  # fmt: skip
        print(f"{args.config}, with every default filled in (stored in the output file, see "
              "`tumbler info --config`):")  # fmt: skip
        print(textwrap.indent(cfg.to_toml().rstrip(), "    "))
        print(f"{cfg.name}: {sim.n_particles} beads, dt = {sim.dt:.3g} s")
        print(experiment.settle(progress=not args.no_progress))
        args.stage = "run"
        res = experiment.run(output=args.output, progress=not args.no_progress,
                             author=args.author, lock=lock)  # fmt: skip
    print(
        f"wrote {args.output}: {len(res.time)} samples, {res.steps} steps in "
        f"{res.wall_time:.1f} s ({res.particle_steps_per_second:.3g} particle-steps/s)"
    )
    return 0


def _info(args) -> int:
    with Trajectory(args.file) as tr:
        info = tr.summary()
        cfg = Config.from_trajectory(tr)
        config_toml = tr.config_toml
        if "q" in tr.observable_names:
            info["q_fit"] = fit_summary(*tr.observable("q"))
    if args.config:
        print(config_toml if cfg is not None else "# the file stores no config")
        return 0
    if args.json:
        print(json.dumps(info, indent=2, default=str))
        return 0
    print(f"{info['file']}  ({info['status']})")
    if info["error"]:
        print(f"  error: {info['error']}")
    print(f"  tumbler {info['tumbler_version']}, git {info['git_commit']}")
    if cfg is not None:
        print(f"  config: {cfg.name}: {cfg.description}")
    d = info["drum"]
    print(f"  drum: D = {d['diameter']} m, L = {d['length']} m, {d['rpm']} rpm")
    print(f"  {info['n_particles']} beads, species {info['species']}, dt = {info['dt']:.4g} s, "
          f"sort every {info['sort_every']} steps (rows of the file: particle ids)")  # fmt: skip
    tr_ = info["time_range"]
    span = f"t = {tr_[0]:.4g} .. {tr_[1]:.4g} s" if tr_ else "no frame"
    print(f"  {info['n_frames']} frames, {span}")
    if info["planned_end_time"] is not None:
        print(f"  planned end: t = {info['planned_end_time']:.4g} s")
    if info["checkpoint"]:
        ck = info["checkpoint"]
        print(f"  checkpoint: t = {ck['time']:.4g} s (step {ck['step']})")
    for name, o in info["observables"].items():
        extra = f", last {o['last']:.4g}, mean {o['mean']:.4g}" if "last" in o else ""
        print(f"  observable {name}: {o['n']} samples{extra}")
    fit = info.get("q_fit")
    if fit is not None:
        print(f"  q fit: {fit['text']}")
    if "settle" in info:
        s = info["settle"]
        print(f"  settled: {bool(s['converged'])} after {s['time']:.3g} s; f = "
              f"{s['filling_fraction']:.3f}, eta = {s['packing_fraction']:.3f}")  # fmt: skip
    return 0


def _snapshot(args) -> int:
    out, t = save_snapshot(args.file, args.output, time=args.time)
    print(f"wrote {out} (frame at t = {t:.4g} s)")
    return 0


def _duration(seconds: float) -> str:
    if not seconds == seconds:  # NaN: not measured
        return "an unknown time"
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def _sweep(args) -> int:
    from tumbler import sweeps  # lazy: pandas and dask load slowly, and only sweeps need them

    spec = sweeps.load_sweep(args.sweep)  # SweepError before anything runs
    if args.plan:
        table = sweeps.plan(spec, workers=args.workers, threads_per_run=args.threads_per_run)
        print(table.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
        a = table.attrs
        print(f"{len(table)} cases, {a['total_particle_steps']:.3g} particle-steps; measured "
              f"{a['particle_steps_per_second']:.3g} particle-steps/s per run with "
              f"{a['threads_per_run']} thread(s); {a['workers']} workers in parallel: about "
              f"{_duration(a['projected_wall_s'])} of wall time")  # fmt: skip
        return 0
    if args.output is None:
        raise ValueError("tumbler sweep: -o/--output DIR is required (except with --plan)")
    table = sweeps.sweep(spec, args.output, scheduler=args.scheduler, workers=args.workers,
                         threads_per_run=args.threads_per_run, retry_failed=args.retry_failed,
                         progress=not args.no_progress)  # fmt: skip
    counts = table["status"].value_counts().to_dict()
    print(
        f"wrote {args.output / sweeps.TABLE}: {len(table)} cases "
        + ", ".join(f"{v} {k}" for k, v in counts.items())
    )
    return 0 if counts.get("complete", 0) == len(table) else 3


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``tumbler`` command. Returns the exit code."""
    args = _parser().parse_args(argv)
    try:
        commands = {"run": _run, "info": _info, "snapshot": _snapshot, "export": run_export,
                    "sweep": _sweep}  # fmt: skip
        return commands[args.command](args)
    except ConfigError as err:  # also tumbler.sweeps.SweepError
        print(f"tumbler: config error: {err}", file=sys.stderr)
        return 2
    except SimulationError as err:  # a blow-up: one line, not a traceback
        print(f"tumbler: {err}", file=sys.stderr)
        return 1
    except (FileNotFoundError, FileExistsError, ValueError, KeyError, OSError) as err:
        print(f"tumbler: error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        if getattr(args, "stage", None) == "run":
            print("tumbler: interrupted; the output file is intact (continue with --resume)",
                  file=sys.stderr)  # fmt: skip
        elif args.command == "run":
            print(f"tumbler: interrupted before the run started; {args.output} was not "
                  "touched", file=sys.stderr)  # fmt: skip
        else:
            print("tumbler: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
