"""The ``tumbler`` command line: run a config, inspect a file, draw a snapshot, export, analyse.

tumbler run CONFIG.toml -o RUN.h5 [--set KEY=VALUE]... [--duration T] [--threads N] [--resume]
            [--force] [--mkdir] [--no-progress] [--author "Name <email>"]
            [--from RUN0.h5 [--from-frame K | --from-time T] [--from-velocities]]
tumbler config keys
tumbler info RUN.h5 [--json] [--config]
tumbler snapshot RUN.h5 --time 5.3 -o snap.png [--mkdir]
tumbler export RUN.h5 --format lammps-dump|vtu|vtp|h5md-nm -o OUT [--frames a:b] [--force]
               [--mkdir]
tumbler sweep SWEEP.toml -o DIR [--scheduler ADDRESS] [--workers N] [--threads-per-run T] [--plan]
tumbler analyze FILE... [--drum DRUM.toml] [--radius R --length L --axis z --rpm RPM --dt DT]
                [-o OUTDIR] [--force] [--mkdir]
tumbler regions RUN.h5 [-o TABLE.csv] [--force] [--mkdir]
tumbler --version

An output (``-o``) whose folder does not exist is refused unless ``--mkdir`` is given, as cp,
tar or ffmpeg refuse one: a typo in a path should not create folders. (The Python API, e.g.
``Experiment.run(output=...)``, creates them, as Python users expect.)
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import sys
import textwrap
import threading
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10, as tumbler.presets.config
    import tomli as tomllib  # type: ignore[no-redef]

import numpy as np  # loaded with the package anyway

from tumbler._core import SimulationError  # loaded with the package (tumbler/__init__) anyway
from tumbler._provenance import version_string

if TYPE_CHECKING:
    from tumbler.presets.config import Config

# Every command imports the modules it uses when it runs (inside its function): the set-up, file
# and analysis layers load scipy, h5py, matplotlib and pandas, seconds of start-up on a loaded
# machine, which `tumbler --help`, `--version` and a mistyped option must not wait for
# (tests/experiments/test_cli_usability.py checks that importing this module loads none of them).

EXAMPLES = """\
examples:
  tumbler run examples/quick_mixed.toml -o run.h5         fill, settle and run a config
  tumbler run examples/quick_mixed.toml -o fast.h5 --set drum.rpm=30 --set contact.mu=0.3 \\
      --duration 2                                         change keys of the config
  tumbler run case.toml -o case.h5 --from run.h5 --from-frame 0
                                                           start from another run's settled bed
  tumbler config keys                                      every key: unit, default, range
  tumbler info run.h5                                      what a file holds, the q(t) fit
  tumbler snapshot run.h5 --time 5 -o snap.png             cross-section of one frame
  tumbler export run.h5 --format vtu -o vtu/run.pvd --mkdir   VTK files + ParaView collection
  tumbler analyze run.h5 -o analysis                       q(t), angle, flowing layer, mixing
  tumbler regions run.h5 -o zones.csv                      beads per region and material
  tumbler sweep study.toml --plan                          a study's cases and their cost

Configs are TOML files (examples/*.toml; `tumbler config keys` lists every key); results are
HDF5 files in the H5MD layout, with an XDMF sidecar for ParaView. docs/experiments.md has it all.
"""

RUN_EXAMPLES = """\
examples:
  tumbler run examples/quick_mixed.toml -o run.h5
  tumbler run examples/quick_mixed.toml -o run.h5 --set drum.rpm=10 --set run.duration=2
  tumbler run examples/quick_mixed.toml -o run.h5 --duration 20 --resume   (continue to 20 s)
  tumbler run examples/quick_mixed.toml -o settled.h5 --duration 0.1
  tumbler run examples/quick_mixed.toml -o rpm30.h5 --from settled.h5 --from-frame 0 \\
      --set drum.rpm=30 --set contact.mu=0.5

--set KEY=VALUE changes one key of the config, typed as in a TOML file (10 is an integer, 1e-3 a
float, true a boolean, [..] a list; anything else, such as split, is a string) and validated as
in the file; the run's file stores the resulting config (`tumbler info --config`).
--from takes the beads of a frame of another run (frame 0 is its settled bed; default: the last
frame) into the same drum, at rest unless --from-velocities, with this config's rotation,
contact law, materials and run, and skips the fill and the settling: the beads (sizes, species,
masses) and the config's [mixture], [fill] and seed are the source's.
"""

#: The one-line help of the commands whose parsers are built only when they run (their
#: modules are slow to import): ``tumbler --help`` lists them with these.
EXPORT_HELP = (
    "write frames as a LAMMPS dump (OVITO, LAMMPS, LIGGGHTS, MDAnalysis), VTU (ParaView, "
    "meshio), VTP (OVITO) or H5MD in nm (MDAnalysis)"
)
ANALYZE_HELP = (
    "q(t) and its fit, angle of repose, flowing layer, mixing indices of a tumbler "
    "file or LAMMPS/LIGGGHTS dump(s)"
)
REGIONS_HELP = (
    "the beads per region and material and the centres of mass a run recorded "
    "([regions] of its config), as a CSV table"
)
MKDIR_HELP = "create the output's folder if it does not exist (default: refuse)"


class _Version(argparse.Action):
    """``--version``, its text made only when asked: in a source tree it asks git."""

    def __init__(
        self,
        option_strings,
        dest=argparse.SUPPRESS,
        default=argparse.SUPPRESS,
        help="print the version and the git commit, and exit",
    ):
        super().__init__(option_strings, dest, nargs=0, default=default, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(version_string())
        parser.exit()


def _command_of(argv: list[str]) -> str | None:
    """The command of a command line: its first word that is not an option (the top-level
    options, --help and --version, take no value)."""
    return next((a for a in argv if not a.startswith("-")), None)


def _parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; ``command``'s own parser in full (the others' too, except export's and
    analyze's, built only for their command: their modules are slow to import)."""
    p = argparse.ArgumentParser(
        prog="tumbler",
        description="DEM simulations of rotating drums (Dury & Ristow 1998).",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action=_Version)
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_run_parser(sub)
    c = sub.add_parser("config", help="about configs: `tumbler config keys` lists every key")
    csub = c.add_subparsers(dest="config_command", required=True, metavar="WHAT")
    csub.add_parser("keys", help="every config key with its unit, default and allowed range")
    i = sub.add_parser("info", help="summarise an HDF5 trajectory")
    i.add_argument("file", type=Path)
    i.add_argument("--json", action="store_true", help="print JSON")
    i.add_argument(
        "--config",
        action="store_true",
        help="print the config stored in the file (TOML, defaults filled)",
    )
    s = sub.add_parser("snapshot", help="cross-section image of one frame")
    s.add_argument("file", type=Path)
    s.add_argument(
        "--time",
        type=float,
        default=None,
        help="time [s] within the file's frames (the nearest frame is drawn); "
        "default the last frame",
    )
    s.add_argument("-o", "--output", type=Path, required=True, help="image file (.png)")
    s.add_argument("--mkdir", action="store_true", help=MKDIR_HELP)
    if command == "export":
        from tumbler.io.export import add_parser as add_export_parser

        add_export_parser(sub)
        sub.choices["export"].add_argument("--mkdir", action="store_true", help=MKDIR_HELP)
    else:
        sub.add_parser("export", help=EXPORT_HELP)
    w = sub.add_parser("sweep", help="run many cases of a sweep file on dask, one results table")
    w.add_argument("sweep", type=Path, help="sweep file (TOML, see tumbler.sweeps)")
    w.add_argument("-o", "--output", type=Path, help="directory of the case files and table")
    w.add_argument(
        "--scheduler",
        help="address of a running dask scheduler (default: a LocalCluster on this machine)",
    )
    w.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local workers (default: cores // threads-per-run)",
    )
    w.add_argument("--threads-per-run", type=int, default=1, help="engine threads of each case")
    w.add_argument(
        "--plan", action="store_true", help="print the cases and their projected cost; run nothing"
    )
    w.add_argument("--retry-failed", action="store_true", help="run failed cases again")
    w.add_argument("--no-progress", action="store_true", help="no progress bar")
    if command == "analyze":
        _add_analyze_parser(sub)
    else:
        sub.add_parser("analyze", help=ANALYZE_HELP)
    g = sub.add_parser("regions", help=REGIONS_HELP)
    g.add_argument("file", type=Path, help="HDF5 run file")
    g.add_argument(
        "-o",
        "--output",
        type=Path,
        default=None,
        help="CSV file to write (default: print the table)",
    )
    g.add_argument("--force", action="store_true", help="replace an existing OUTPUT")
    g.add_argument("--mkdir", action="store_true", help=MKDIR_HELP)
    return p


def _add_run_parser(sub) -> None:
    r = sub.add_parser(
        "run",
        help="fill, settle and run a config (or start from another run's bed), writing an "
        "HDF5 trajectory",
        epilog=RUN_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    r.add_argument("config", type=Path, help="experiment config (TOML)")
    r.add_argument("-o", "--output", type=Path, required=True, help="HDF5 file to write")
    r.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="change a key of the config (drum.rpm=10, contact.mu=0.3, seed=2; "
        "`tumbler config keys` lists them); repeat for several",
    )
    r.add_argument(
        "--duration",
        default=None,
        metavar="SECONDS",
        help="the run's duration [s]: the same as --set run.duration=SECONDS",
    )
    r.add_argument(
        "--allow-large",
        action="store_true",
        help="run past the size limits (beads, memory, steps, shells) on purpose: the same as "
        "--set engine.allow_large=true",
    )
    r.add_argument("--threads", type=int, default=1, help="engine threads (default 1)")
    r.add_argument(
        "--resume",
        action="store_true",
        help="continue OUTPUT from its last checkpoint up to the config's duration",
    )
    r.add_argument("--force", action="store_true", help="replace an existing OUTPUT")
    r.add_argument("--mkdir", action="store_true", help=MKDIR_HELP)
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument(
        "--author",
        default=None,
        help='the file\'s H5MD author, "Name" or "Name <email>" (default: '
        "$TUMBLER_AUTHOR, else the login name)",
    )
    b = r.add_argument_group("start from another run's bed (instead of filling and settling)")
    b.add_argument(
        "--from",
        dest="start_from",
        type=Path,
        default=None,
        metavar="RUN.h5",
        help="take the beads of a frame of this run file (the same drum)",
    )
    which = b.add_mutually_exclusive_group()
    which.add_argument(
        "--from-frame",
        type=int,
        default=None,
        metavar="K",
        help="its frame K (0: the settled bed; negative from the end; default the last)",
    )
    which.add_argument(
        "--from-time",
        type=float,
        default=None,
        metavar="T",
        help="its frame nearest to T [s] (within its frames)",
    )
    b.add_argument(
        "--from-velocities",
        action="store_true",
        help="take the frame's velocities and angular velocities too (default: at rest)",
    )


def _add_analyze_parser(sub) -> None:
    from tumbler.run_summary import MIXING_CELL_DIAMETERS  # its default, for the help only

    a = sub.add_parser("analyze", help=ANALYZE_HELP)
    a.add_argument(
        "file",
        type=Path,
        nargs="+",
        help="a tumbler HDF5 run file, or LAMMPS/LIGGGHTS text dump(s) (.gz too)",
    )
    a.add_argument(
        "-o",
        "--output",
        type=Path,
        default=None,
        help="directory for the tables (CSV) and the q(t) plot (PNG); its parent "
        "must exist (or give --mkdir)",
    )
    a.add_argument("--force", action="store_true", help="replace existing files in OUTPUT")
    a.add_argument(
        "--mkdir",
        action="store_true",
        help="create OUTPUT's parent folders if they do not exist (default: refuse)",
    )
    a.add_argument("--frames", default=None, help="frame indices, a Python slice (0:10, ::5)")
    a.add_argument(
        "--cell-size",
        type=float,
        default=None,
        help="edge of the mixing indices' cells, columns along the axis [m] "
        f"(default: {MIXING_CELL_DIAMETERS:g} small-bead diameters)",
    )
    d = a.add_argument_group("the drum of a dump (a tumbler file records its own)")
    d.add_argument(
        "--drum",
        type=Path,
        default=None,
        help="drum TOML (radius, length, axis, gravity, centre, rpm or omega, dt, "
        "bead_radius, [type_map]; or a tumbler config); the options below "
        "win",
    )
    d.add_argument("--radius", type=float, default=None, help="drum radius R [m]")
    d.add_argument(
        "--length",
        type=float,
        default=None,
        help="drum length L [m] (default: the box along the axis)",
    )
    d.add_argument("--axis", default=None, help="the dump's drum axis: x, y, z, -x... (default z)")
    d.add_argument("--gravity", default=None, help="the dump's gravity direction (default -y)")
    d.add_argument(
        "--centre",
        type=float,
        nargs=3,
        default=None,
        metavar=("X", "Y", "Z"),
        help="the middle of the drum axis in the dump's coordinates [m]",
    )
    d.add_argument("--rpm", type=float, default=None, help="drum rotation [rpm]")
    d.add_argument("--omega", type=float, default=None, help="drum rotation [rad/s]")
    d.add_argument(
        "--dt",
        type=float,
        default=None,
        help="time step [s]: a frame's time is step x dt (unless the dump has ITEM: TIME)",
    )
    d.add_argument(
        "--type-map",
        default=None,
        metavar="T=S,...",
        help="atom type -> species label, e.g. 1=0,2=1 (default type t -> t - 1; "
        "species 0 are the small beads)",
    )
    d.add_argument(
        "--bead-radius",
        type=float,
        default=None,
        help="one bead radius [m] for a dump without radius or diameter",
    )


# --------------------------------------------------------------------------- shared checks
class _Terminated(KeyboardInterrupt):
    """SIGTERM (a batch scheduler ending the job, ``kill``) outside a recorded run, which
    handles it itself (:mod:`tumbler.recording`): raised so that the command ends as on Ctrl-C
    (exit 130), saying in one line what state its files are in, instead of dying silently."""


@contextlib.contextmanager
def _sigterm_raises():
    """SIGTERM raises :class:`_Terminated` inside the block (main thread, over the default
    handler only). Left before a recorded run starts: the run installs its own handler over
    the default one, and closes its file "interrupted"."""
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
    ):
        yield
        return

    def handle(signum, frame):
        raise _Terminated("SIGTERM")

    handle._tumbler_interrupt = True  # a sweep's client defers it (tumbler.sweeps)
    signal.signal(signal.SIGTERM, handle)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _refuse_control_characters(cfg: Config, where: object) -> None:
    """The config's name, description and notes are stored in the run's file as TOML and
    printed by ``tumbler info``: a newline (or another control character) in them would make
    a file that ``info`` cannot read, so such a config is refused before anything runs."""
    from tumbler.presets.config import ConfigError

    texts = [
        ("name", cfg.name),
        ("description", cfg.description),
        *(("notes", n) for n in (cfg.notes or [])),
    ]
    for what, text in texts:
        if isinstance(text, str) and any(ord(c) < 32 or ord(c) == 127 for c in text):
            raise ConfigError(
                f"{where}: {what} {text!r} holds a newline or another control "
                "character, which the run's file could not store readably: "
                "use one line of printable text"
            )


def _output_folder(output: Path, mkdir: bool) -> None:
    """Refuse an output whose folder does not exist, unless ``mkdir`` (``--mkdir``): then create
    it. Called before anything is written (and, for a run, before the output's lock, which
    would create the folder)."""
    folder = output.parent
    if folder.is_dir():
        return
    if folder.exists():
        raise NotADirectoryError(f"{folder} is not a folder (the output {output} would go in it)")
    if not mkdir:
        raise FileNotFoundError(
            f"the output folder {folder} does not exist: create it, or give --mkdir"
        )
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OSError(f"cannot create the output folder {folder}: {err.strerror}") from None


def _assignment(text: str) -> tuple[str, object]:
    """``"drum.rpm=10"`` -> ("drum.rpm", 10): the value typed as TOML types it, a bare word
    (``split``, ``my_run``) as a string."""
    from tumbler.presets.config import ConfigError

    key, sep, raw = text.partition("=")
    key = key.strip()
    parts = key.split(".")
    if not sep or len(parts) > 2 or not all(parts):
        raise ConfigError(
            f"--set takes KEY=VALUE, KEY a key or a section.key (`tumbler config "
            f"keys` lists them), got {text!r}"
        )
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key, value


def read_config(path: str | Path, overrides: Sequence[str] = ()) -> Config:
    """The config of the TOML file ``path`` with ``overrides`` (``KEY=VALUE`` texts, the later
    winning) applied to its tables before it is validated, so that an override is checked
    exactly as the same key in the file would be (:meth:`Config.from_dict`); the overrides are
    added to the config's ``notes``. ConfigError naming the file, the overrides and the key.
    A relative ``fill.from_file`` is taken from the config file's folder in the file, and from
    the current folder in an override (a path typed on the command line)."""
    from tumbler.presets.config import Config, ConfigError, read_toml

    data = read_toml(path)
    overrides = list(overrides)
    for text in overrides:
        key, value = _assignment(text)
        if key == "fill.from_file" and isinstance(value, str) and value.strip():
            # a path typed on the command line is the shell's: from the current folder (the
            # file's own from_file is taken from the config file's folder)
            value = str(Path(value).expanduser().absolute())
        section, _, name = key.rpartition(".")
        if not section:
            data[key] = value
            continue
        table = data.setdefault(section, {})
        if not isinstance(table, dict):
            raise ConfigError(f"--set {text}: {section} is not a table of the config")
        table[name] = value
    if overrides and isinstance(data.get("notes", []), list):
        data["notes"] = [
            *data.get("notes", []),
            "command line: " + " ".join(f"--set {t}" for t in overrides),
        ]
    try:
        cfg = Config.from_dict(data, base_dir=Path(path).parent)
        cfg.check_files()
        return cfg
    except ConfigError as err:
        where = " ".join([str(path), *(f"--set {t}" for t in overrides)])
        raise ConfigError(f"{where}: {err}") from None


# --------------------------------------------------------------------------- commands
def _warning_line(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as one line (warnings.showwarning): no source line, no path."""
    print(f"tumbler: warning: {message}", file=sys.stderr)


def _run(args) -> int:
    from tumbler.continuation import resume
    from tumbler.experiment import from_config
    from tumbler.io.hdf5 import estimated_size
    from tumbler.io.locking import OutputLock, check_free_space, check_name, check_writable
    from tumbler.presets.config import ConfigError
    from tumbler.simulation import available_cores

    overrides = (
        args.overrides
        + ([] if args.duration is None else [f"run.duration={args.duration}"])
        + (["engine.allow_large=true"] if args.allow_large else [])
    )
    cfg = read_config(args.config, overrides)  # ConfigError before anything runs
    _refuse_control_characters(cfg, args.config)
    check_name(args.output)  # a newline, or a sidecar's name (-o run.xdmf): before any lock
    if args.threads < 1:
        raise ValueError(f"--threads must be >= 1, got {args.threads}")
    starting = args.start_from is not None
    if not starting and (
        args.from_frame is not None or args.from_time is not None or args.from_velocities
    ):
        raise ValueError(
            "--from-frame, --from-time and --from-velocities choose what to take "
            "from --from RUN.h5, which is not given"
        )
    if starting and args.resume:
        raise ValueError(
            "--from starts a new run from another run's bed; --resume continues "
            "OUTPUT itself: give one of them"
        )
    cores = available_cores()
    if args.threads > cores:
        print(
            f"tumbler: warning: --threads {args.threads} is more than the {cores} cores "
            "available: the workers share them, no faster than fewer threads",
            file=sys.stderr,
        )
    _output_folder(args.output, args.mkdir)
    # The output is checked and locked before anything else: a second run on the same file is
    # refused here, and a run that cannot write fails before minutes of filling and settling.
    with OutputLock(args.output) as lock:
        if args.resume:
            if not args.output.exists():
                raise FileNotFoundError(f"--resume: {args.output} does not exist")
            args.stage = "run"
            with warnings.catch_warnings():  # another thread count than the file's: one line
                warnings.showwarning = _warning_line
                res = resume(
                    args.output,
                    threads=args.threads,
                    until=cfg.run.duration,
                    progress=not args.no_progress,
                    lock=lock,
                    config=cfg,
                )
            print(f"resumed {args.output}: {res.steps} steps in {res.wall_time:.1f} s")
            return 0
        check_writable(args.output, force=args.force)
        args.stage = "set-up"
        with _sigterm_raises():  # the fill and the settling: minutes, no file written yet
            experiment = from_config(
                cfg,
                threads=args.threads,
                start_from=args.start_from,
                start_frame=args.from_frame,
                start_time=args.from_time,
                start_velocities=args.from_velocities,
            )
            sim, used = experiment.simulation, experiment.config
            if used.run.sample_interval < 0.5 * sim.dt:
                raise ConfigError(
                    f"{args.config}: run.sample_interval = "
                    f"{used.run.sample_interval!r} s is shorter than the time step "
                    f"dt = {sim.dt:.4g} s (sample at most once per "
                    "step)"
                )
            samples = round(used.run.duration / used.run.sample_interval) + 1
            check_free_space(
                args.output, estimated_size(sim.n_particles, samples, used.run.frame_every, 3)
            )
            print(
                f"{args.config}, with every default filled in (stored in the output file, "
                "see `tumbler info --config`):"
            )
            print(textwrap.indent(used.to_toml().rstrip(), "    "))
            if used.uses_materials():  # the pair table every contact takes its values from
                print(textwrap.indent(used.pair_table().format(), "    "))
            print(f"{used.name}: {sim.n_particles} beads, dt = {sim.dt:.3g} s")
            if used.fill.from_file is not None and experiment.start_from is None:
                print(f"fill: {experiment.fill_report}")
            if experiment.start_from is None:
                print(experiment.settle(progress=not args.no_progress))
            else:
                _print_start(experiment.start_from, cfg, used)
        args.stage = "run"
        res = experiment.run(
            output=args.output, progress=not args.no_progress, author=args.author, lock=lock
        )
    print(
        f"wrote {args.output}: {len(res.time)} samples, {res.steps} steps in "
        f"{res.wall_time:.1f} s ({res.particle_steps_per_second:.3g} particle-steps/s)"
    )
    return 0


def _print_start(start, given, used) -> None:
    """What a run --from took, and which of the given config's values the source's replaced."""
    print(f"start: {start}; no fill, no settling")
    if not start.config_from_source:
        print(
            f"tumbler: note: {start.source} stores no config: the stored config's [mixture] "
            "and [fill] do not describe its beads",
            file=sys.stderr,
        )
        return
    changed = [k for k in ("mixture", "fill", "seed") if getattr(given, k) != getattr(used, k)]
    if changed:
        print(
            f"tumbler: note: the beads are {start.source}'s: the run takes its config's "
            f"[mixture], [fill] and seed (this config's differ: {', '.join(changed)})",
            file=sys.stderr,
        )


def _config(args) -> int:
    from tumbler.presets.config import Config
    from tumbler.presets.keys import listing

    rows = listing(Config())
    columns = ("key", "unit", "default", "range", "help")
    widths = {c: max(len(c), *(len(r[c]) for r in rows)) for c in columns[:-1]}
    header = {
        "key": "KEY",
        "unit": "UNIT",
        "default": "DEFAULT",
        "range": "ALLOWED",
        "help": "WHAT IT SETS",
    }
    for row in (header, *rows):
        print("  ".join(row[c].ljust(widths[c]) for c in columns[:-1]) + "  " + row["help"])
    print(
        "\nSI units, the drum's rotation in rpm. Keys are `section.key` (`[section]` tables "
        "of the TOML file); `tumbler run CONFIG --set KEY=VALUE` changes one."
    )
    return 0


def _info(args) -> int:
    from tumbler.analysis.fits import fit_summary
    from tumbler.io.hdf5 import Trajectory
    from tumbler.presets.config import Config

    with Trajectory(args.file) as tr:
        info = tr.summary()
        cfg = Config.from_trajectory(tr)
        config_toml = tr.config_toml
        if "q" in tr.observable_names:
            info["q_fit"] = fit_summary(*tr.observable("q"))
        start = tr.file["parameters"].get("start_from")
        if start is not None:
            info["start_from"] = {
                k: (v.item() if hasattr(v, "item") else v) for k, v in start.attrs.items()
            }
    if args.config:
        print(config_toml if cfg is not None else "# the file stores no config")
        return 0
    if args.json:
        import json

        print(json.dumps(info, indent=2, default=str))
        return 0
    print(f"{info['file']}  ({info['status']})")
    if info["error"]:
        print(f"  error: {info['error']}")
    print(
        f"  tumbler {info['tumbler_version']}, git {info['git_commit']}, file format "
        f"version {info['format_version']}"
    )
    if cfg is not None:
        print(f"  config: {cfg.name}: {cfg.description}")
    d = info["drum"]
    print(f"  drum: D = {d['diameter']} m, L = {d['length']} m, {d['rpm']} rpm")
    print(
        f"  {info['n_particles']} beads, species {info['species']}, dt = {info['dt']:.4g} s, "
        f"sort every {info['sort_every']} steps (rows of the file: particle ids)"
    )
    if "materials" in info:
        m = info["materials"]
        names = None
        if cfg is not None and cfg.uses_materials():
            table = cfg.pair_table()
            names = (table.particle_materials, table.wall_materials)
        if names is not None and len(names[0]) == m["pair_table"][0]:
            beads = ", ".join(f"{names[0][i]} {c}" for i, c in m["beads"].items())
            print(f"  materials: beads {beads}; walls {', '.join(names[1])}")
        else:
            print(f"  materials: beads per material id {m['beads']}")
    if "start_from" in info:
        st = info["start_from"]
        taken = "positions and velocities" if st.get("velocities") else "positions"
        print(
            f"  started from: {st.get('source')}, frame {st.get('frame')} (t = "
            f"{float(st.get('time', math.nan)):.4g} s, git {st.get('source_git_commit')}): "
            f"{taken}"
        )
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
        print(
            f"  settled: {bool(s['converged'])} after {s['time']:.3g} s; f = "
            f"{s['filling_fraction']:.3f}, eta = {s['packing_fraction']:.3f}"
        )
    return 0


def _snapshot(args) -> int:
    from tumbler.experiment import frame_at_time
    from tumbler.io.hdf5 import Trajectory
    from tumbler.io.snapshot import save_snapshot

    with Trajectory(args.file) as tr:  # a missing file, or a time outside its frames (not
        if args.time is not None:  # drawn at the nearest end), before any folder is made
            frame_at_time(tr, args.time, "--time")
    _output_folder(args.output, args.mkdir)
    out, t = save_snapshot(args.file, args.output, time=args.time)
    print(f"wrote {out} (frame at t = {t:.4g} s)")
    return 0


def _export(args) -> int:
    from tumbler.io.export import run_cli

    if not args.file.exists():  # before --mkdir creates anything
        raise FileNotFoundError(f"{args.file} does not exist")
    _output_folder(args.output, args.mkdir)
    return run_cli(args)


#: What ``tumbler analyze -o OUTDIR`` writes there.
ANALYZE_FILES = ("frames.csv", "summary.csv", "q.png")


def _type_map(text: str | None) -> dict[int, int] | None:
    """``"1=0,2=1"`` -> {1: 0, 2: 1}."""
    if text is None:
        return None
    try:
        pairs = [item.split("=") for item in text.split(",") if item.strip()]
        out = {int(t): int(sp) for t, sp in pairs}
    except ValueError:
        raise ValueError(
            f"--type-map must look like 1=0,2=1 (atom type = species label), got {text!r}"
        ) from None
    if not out:
        raise ValueError(f"--type-map names no type: {text!r}")
    return out


def _analyze_outputs(outdir: Path | None, force: bool, mkdir: bool = False) -> list[Path]:
    """The files ``analyze`` will write, checked before anything is read: OUTDIR's parent
    must exist (``mkdir``: it is created), and existing files are refused without --force."""
    if outdir is None:
        return []
    if outdir.exists() and not outdir.is_dir():
        raise NotADirectoryError(f"{outdir} exists and is not a directory")
    _output_folder(outdir, mkdir)
    targets = [outdir / name for name in ANALYZE_FILES]
    existing = [str(t) for t in targets if t.exists()]
    if existing and not force:
        raise FileExistsError(f"{', '.join(existing)} exist(s): use --force to replace")
    return targets


def _print_analysis(frames, table, summary, fit) -> None:
    """What ``analyze`` prints: the source, its drum, the per-frame table and the results."""
    kind = "tumbler run file" if frames.format == "tumbler" else "LAMMPS/LIGGGHTS dump"
    status = f" ({frames.status})" if frames.status else ""
    print(
        f"{frames.source}: {kind}{status}, {frames.n_particles} beads, species "
        f"{frames.species_counts()}, {frames.n_frames} frames, t = {frames.times[0]:.4g} .. "
        f"{frames.times[-1]:.4g} s"
    )
    rotation = (
        f"omega = {frames.omega:.4g} rad/s ({frames.omega * 60 / (2 * math.pi):.4g} rpm)"
        if frames.omega is not None
        else "rotation not given"
    )
    print(
        f"  drum: R = {frames.drum_radius:.4g} m, L = {frames.drum_length:.4g} m "
        f"({'periodic' if frames.periodic else 'end walls'}), {rotation}"
    )
    step = max(1, math.ceil(len(table) / 25))
    shown = table.iloc[::step]
    print(textwrap.indent(shown.to_string(index=False, float_format=lambda x: f"{x:.4g}"), "  "))
    if step > 1:
        print(f"  (every {step}th frame shown; all of them in frames.csv with -o)")
    if "q" not in table:
        print(f"  q: not computed ({table.attrs['q']})")
    elif fit is None:
        print(
            f"  q: final {summary.q_final:.4g}; no saturation fit (needs 8 frames with q, "
            "or the fit failed)"
        )
    else:
        print(f"  q: final {summary.q_final:.4g}; saturation fit {fit}")
    if math.isfinite(summary.angle_of_repose):
        print(
            f"  angle of repose: {summary.angle_of_repose:.4g} +- "
            f"{summary.angle_of_repose_std:.2g} deg (mean |slope| of the steady "
            "frames)"
        )
    if math.isfinite(summary.layer_depth):
        print(
            f"  flowing layer: depth {summary.layer_depth * 1e3:.4g} +- "
            f"{summary.layer_depth_std * 1e3:.2g} mm, chord "
            f"{summary.layer_length * 1e3:.4g} mm"
        )
    else:
        why = (
            "no velocities"
            if frames.velocities is None
            else "rotation not given (--rpm / --omega)"
            if not frames.omega
            else "no frame with a flowing layer"
        )
        print(f"  flowing layer: not measured ({why})")
    if "mixing" in table.attrs:
        print(f"  mixing indices: not computed ({table.attrs['mixing']})")
    else:
        names = [c for c in table.columns if c not in ("t_s", "step", "q", "angle_deg")]
        last = ", ".join(f"{c} {table[c].iloc[-1]:.4g}" for c in names)
        print(
            f"  mixing indices (last frame, cells of {table.attrs['cell_size'] * 1e3:.3g} mm): "
            f"{last}"
        )


def _warn_if_species_0_is_large(frames) -> None:
    """q and the indices take species 0 as the small beads: say so when a dump's type map
    makes them the larger ones (LIGGGHTS decks often number the large beads 1)."""
    counts = frames.species_counts()
    if 0 in counts and 1 in counts:
        r0 = float(frames.radii[frames.species == 0].mean())
        r1 = float(frames.radii[frames.species == 1].mean())
        if r0 > r1:
            print(
                f"tumbler: warning: species 0 (mean radius {r0:.3g} m) are larger than species "
                f"1 ({r1:.3g} m), but q counts species 0 as the small beads: give --type-map "
                "(e.g. 1=1,2=0)",
                file=sys.stderr,
            )


def _analyze(args) -> int:
    from tumbler.io.dump import open_frames
    from tumbler.run_summary import frame_observables, summarize_frames

    targets = _analyze_outputs(args.output, args.force, args.mkdir)  # before any reading
    drum_options = {
        "drum_radius": args.radius,
        "drum_length": args.length,
        "axis": args.axis,
        "gravity": args.gravity,
        "centre": args.centre,
        "rpm": args.rpm,
        "omega": args.omega,
        "dt": args.dt,
        "type_map": _type_map(args.type_map),
        "bead_radius": args.bead_radius,
        "frames": args.frames,
    }
    files = args.file[0] if len(args.file) == 1 else args.file
    frames = open_frames(files, drum=args.drum, **drum_options)
    if args.cell_size is not None and not args.cell_size > 0:
        raise ValueError(f"--cell-size must be > 0 [m], got {args.cell_size}")
    _warn_if_species_0_is_large(frames)
    table = frame_observables(frames, args.cell_size)
    summary, fit = summarize_frames(frames, table)
    _print_analysis(frames, table, summary, fit)
    if not targets:
        return 0
    import pandas

    from tumbler.analysis.plots import plot_order_parameter

    args.output.mkdir(exist_ok=True)
    frames_csv, summary_csv, q_png = targets
    table.to_csv(frames_csv, index=False)
    row = {"source": frames.source, "format": frames.format, **summary.as_row()}
    pandas.DataFrame([row]).to_csv(summary_csv, index=False)
    written = [frames_csv, summary_csv]
    if "q" in table:
        ok = np.isfinite(table["q"].to_numpy())
        fig = plot_order_parameter(
            table["t_s"].to_numpy()[ok],
            table["q"].to_numpy()[ok],
            fit,
            label=Path(frames.source.split(", ")[0]).name,
        )
        fig.savefig(q_png, dpi=120)
        written.append(q_png)
    print(f"wrote {', '.join(str(p) for p in written)}")
    return 0


def _regions(args) -> int:
    import json

    from tumbler.analysis.regions import region_table
    from tumbler.io.hdf5 import Trajectory
    from tumbler.io.locking import check_name, check_regular, replacing

    if args.output is not None:  # refused before the run file is read
        check_name(args.output, "region table", reserved=False)
        if args.output.exists() and args.output.resolve() == args.file.resolve():
            raise ValueError(
                f"output {args.output} is the run file itself: refusing to write "
                "over it (--force or not)"
            )
        if os.path.lexists(args.output):
            check_regular(args.output, "region table")
            if not args.force:
                raise FileExistsError(f"{args.output} exists: use --force to replace")
    with Trajectory(args.file) as tr:
        if "region_counts" not in tr.observable_names:
            raise ValueError(
                f"{args.file} recorded no region observables (its config has no "
                "[regions.NAME] tables)"
            )
        params = json.loads(tr.file["observables/region_counts"].attrs.get("parameters", "{}"))
        times, counts = tr.observable("region_counts")
        centres = None
        if "centre_of_mass" in tr.observable_names:
            _, centres = tr.observable("centre_of_mass")
    labels = params.get("names") or [
        f"{params.get('by', 'material')}{k}" for k in params.get("labels", [])
    ]
    table = region_table(times, counts, list(params.get("regions", {})), list(labels), centres)
    if args.output is None:
        print(table.to_csv(index=False), end="")
        return 0
    _output_folder(args.output, args.mkdir)
    with replacing(args.output, text=True) as out:
        table.to_csv(out, index=False)
    print(
        f"wrote {args.output}: {len(table)} samples, {table.shape[1] - 1} columns "
        f"(beads per region and {params.get('by', 'material')}, centres of mass)"
    )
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
    from tumbler.io.locking import check_name

    spec = sweeps.load_sweep(args.sweep)  # SweepError before anything runs
    if args.plan:
        table = sweeps.plan(spec, workers=args.workers, threads_per_run=args.threads_per_run)
        print(table.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
        a = table.attrs
        print(
            f"{len(table)} cases, {a['total_particle_steps']:.3g} particle-steps; measured "
            f"{a['particle_steps_per_second']:.3g} particle-steps/s per run with "
            f"{a['threads_per_run']} thread(s) (the largest case, from t = "
            f"{a['measured_from_time']:.3g} s of its fill); {a['workers']} workers in parallel: "
            f"about "
            f"{_duration(a['projected_wall_s'])} of wall time"
        )
        return 0
    if args.output is None:
        raise ValueError("tumbler sweep: -o/--output DIR is required (except with --plan)")
    check_name(args.output, "sweep output", reserved=False)
    args.stage = "sweep"
    table = sweeps.sweep(
        spec,
        args.output,
        scheduler=args.scheduler,
        workers=args.workers,
        threads_per_run=args.threads_per_run,
        retry_failed=args.retry_failed,
        progress=not args.no_progress,
    )
    counts = table["status"].value_counts().to_dict()
    print(
        f"wrote {args.output / sweeps.TABLE}: {len(table)} cases "
        + ", ".join(f"{v} {k}" for k, v in counts.items())
    )
    return 0 if counts.get("complete", 0) == len(table) else 3


def _config_error() -> type[Exception] | tuple[()]:
    """:class:`tumbler.presets.ConfigError` (``tumbler.sweeps.SweepError`` is one) once its
    module is loaded, else nothing to catch: no ConfigError can have been raised without it,
    and importing it only to catch one would give every command the config's slow imports."""
    module = sys.modules.get("tumbler.presets.config")
    return () if module is None else module.ConfigError


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``tumbler`` command. Returns the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = _parser(_command_of(argv)).parse_args(argv)
    try:
        commands = {
            "run": _run,
            "config": _config,
            "info": _info,
            "snapshot": _snapshot,
            "export": _export,
            "sweep": _sweep,
            "analyze": _analyze,
            "regions": _regions,
        }
        if args.command == "sweep":  # the client runs no recorded run: SIGTERM is its own
            with _sigterm_raises():
                return commands[args.command](args)
        return commands[args.command](args)
    except _config_error() as err:  # evaluated only when an exception is being matched
        print(f"tumbler: config error: {err}", file=sys.stderr)
        return 2
    except SimulationError as err:  # a blow-up: one line, not a traceback
        print(f"tumbler: {err}", file=sys.stderr)
        return 1
    except (FileNotFoundError, FileExistsError, ValueError, KeyError, OSError) as err:
        print(f"tumbler: error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as err:
        # SIGTERM: raised by _sigterm_raises, or by the recorded run as KeyboardInterrupt("SIGTERM")
        terminated = isinstance(err, _Terminated) or str(err) == "SIGTERM"
        how = "terminated (SIGTERM)" if terminated else "interrupted"
        stage = getattr(args, "stage", None)
        if stage == "run":
            print(
                f"tumbler: {how}; the output file is intact (continue with --resume)",
                file=sys.stderr,
            )
        elif stage == "set-up":
            print(
                f"tumbler: {how} during the set-up (fill and settling), before the run "
                f"started; {args.output} was not touched",
                file=sys.stderr,
            )
        elif args.command == "run":
            print(
                f"tumbler: {how} before the run started; {args.output} was not touched",
                file=sys.stderr,
            )
        elif stage == "sweep":
            table = getattr(err, "tumbler_table", None)
            rebuilt = f"; {table} was rebuilt from the files" if table else ""
            print(
                f"tumbler: sweep {how}: finished cases and their records are kept, cases "
                "under way stopped at their last checkpoint (they continue when the sweep "
                f"is run again){rebuilt}",
                file=sys.stderr,
            )
        else:
            print(f"tumbler: {how}", file=sys.stderr)
        return 130  # SIGTERM too, as the recorded run treats it (tumbler.recording)


if __name__ == "__main__":
    sys.exit(main())
