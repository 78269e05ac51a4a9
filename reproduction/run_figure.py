"""Run one figure's sweep of the reproduction and keep its small tables in the repository.

    python reproduction/run_figure.py --list
    python reproduction/run_figure.py FIGURE [--workdir DIR] [--workers N] [--commit] [--plan]
    python reproduction/run_figure.py FIGURE|all --export-only [--workdir DIR] [--commit]

FIGURE is the name of a sweep file in ``reproduction/figures/`` (``filling``, ``time_series``,
...). The sweep runs with ``tumbler.sweep`` into ``DIR/FIGURE`` (trajectories, default
``/work/runs/reproduction``, never committed); after each case its small tables are written to
``reproduction/results/FIGURE/``:

- ``<case>.series.csv``: t [s], q (rho_0 over the bed), q_by_f (rho_0 from f; see
  ``tumbler.run_summary``), angle of repose [deg] at every sample;
- ``<case>.shells.csv``: shell profiles (mid-radius [m], small / large / total volume fraction)
  averaged over the frames of the last quarter of the run;
- ``<case>.centroids.csv`` (split starts): t [s], xi_c and the centroid distance [m] per frame;
- ``<case>.snapshots.csv`` (split starts): every bead (t [s], id, x, y, z [m], radius [m],
  species) in the frames nearest to the snapshot times of the paper's split-drum figure, the
  times its captions print (``PAPER_SNAPSHOT_TIMES``: 0, 1.6, 2.8, 5.3, 7.8 and 56.2 s; the
  EPS file names cent_0.25 ... of its end matter are not times);
- ``<case>.config.toml``: the config the case's run was made with (read from its file);
- ``results.csv``: the sweep's table (one row per case, ``tumbler.sweeps.collect``).

The committed tables are the record; the work directory is scratch and may be lost (a new
machine). A case whose run file is missing from the work directory but whose committed row in
``results.csv`` is complete and still stands for the case (``standing_rows``) is not run again,
and its committed row is kept in the rebuilt ``results.csv``: losing the work directory loses
no result and costs no rerun. To rerun such a case, delete its tables.

``--export-only`` runs nothing: it rewrites those tables for every finished case it finds in
``DIR/FIGURE`` and rebuilds ``results.csv`` (``all``: every figure that has a work directory),
e.g. after the export itself changed.

``--reuse DIR`` first adopts the finished runs in DIR (e.g. the calibration's work directory)
whose config is the config of one of the figure's cases (``tumbler.sweeps.config_mismatch``:
everything but the name and notes, the seed included; the duration may be shorter, never
longer): each is copied to ``DIR/FIGURE/<case>.h5`` unless that case has a finished file
already, and the sweep then skips it or, for a shorter run, resumes it to the case's end. A
run is deterministic for a given config and thread count, so this is the run the sweep would
make (checked on the headline case: the calibration's and the figure sweep's files agree
bitwise over the samples both hold).

``--commit`` commits them as each case finishes, so an interrupted session loses only the cases
still running; rerunning the same command skips finished cases and resumes unfinished ones.
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

import tumbler
from tumbler import sweeps
from tumbler.analysis import centroid_distance, projected_separation, shell_profiles
from tumbler.io import Trajectory
from tumbler.io.locking import OutputBusyError, OutputLock
from tumbler.presets import Config
from tumbler.run_summary import q_columns

HERE = Path(__file__).resolve().parent
FIGURES = HERE / "figures"
RESULTS = HERE / "results"
REPO = HERE.parent


#: Times [s] of the snapshots of the paper's split-drum figure (its captions; the text says the
#: same: 1.6 s, 2.8 s, 5.3 s = two particle revolutions, 7.8 s, and 28 revolutions at the end).
PAPER_SNAPSHOT_TIMES = (0.0, 1.6, 2.8, 5.3, 7.8, 56.2)


def snapshot_frames(frame_times: np.ndarray, times=PAPER_SNAPSHOT_TIMES) -> list[int]:
    """Indices of the frames nearest to ``times`` [s], in increasing order without repeats; a
    time past the last frame by more than half a frame spacing has no frame (a shorter run
    shows the snapshots it reached, not its last frame in place of a later one)."""
    t = np.asarray(frame_times, dtype=float)
    if t.size == 0:
        return []
    half = 0.5 * float(np.median(np.diff(t))) if t.size > 1 else 0.0
    picked = {int(np.argmin(np.abs(t - when))) for when in times if when <= t[-1] + half}
    return sorted(picked)


def export_snapshots(tr: Trajectory, path: Path, times=PAPER_SNAPSHOT_TIMES) -> Path | None:
    """Every bead of the frames nearest to ``times`` as one long table (see the module
    docstring); None when the file has no frame."""
    frames = snapshot_frames(tr.frame_times, times)
    if not frames:
        return None
    n = tr.n_particles
    t_frames = tr.frame_times
    positions = np.concatenate([tr.position(k) for k in frames])
    pd.DataFrame({
        "t_s": np.repeat(t_frames[frames], n),
        "id": np.tile(np.arange(n), len(frames)),
        "x_m": positions[:, 0], "y_m": positions[:, 1], "z_m": positions[:, 2],
        "radius_m": np.tile(tr.radii, len(frames)),
        "species": np.tile(tr.species, len(frames)),
    }).to_csv(path, index=False, float_format="%.6g")  # fmt: skip
    return path


def export_case(
    h5: Path, out_dir: Path, case: str, snapshot_times=PAPER_SNAPSHOT_TIMES
) -> list[Path]:
    """The small tables of one finished case (see the module docstring)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    with Trajectory(h5) as tr:
        names = tr.observable_names
        series = {}
        if "q" in names:
            series = q_columns(h5)  # t_s, q over the bed, q_by_f
        if "angle_of_repose" in names:
            t, angle = tr.observable("angle_of_repose")
            series.setdefault("t_s", t)
            series["angle_of_repose_deg"] = angle
        config = Config.from_trajectory(tr)
        if config is not None:
            path = out_dir / f"{case}.config.toml"
            path.write_text(config.to_toml())
            written.append(path)
        if series:
            path = out_dir / f"{case}.series.csv"
            pd.DataFrame(series).to_csv(path, index=False, float_format="%.6g")
            written.append(path)
        small = np.asarray(tr.species) == 0
        t_frames = tr.frame_times
        if small.any() and (~small).any() and len(t_frames):
            if config is not None and config.fill.arrangement == "split":
                frames = np.stack([tr.position(k) for k in range(len(t_frames))])
                path = out_dir / f"{case}.centroids.csv"
                pd.DataFrame({"t_s": t_frames, "xi_c": projected_separation(frames, small),
                              "distance_m": centroid_distance(frames, small)}
                             ).to_csv(path, index=False, float_format="%.6g")  # fmt: skip
                written.append(path)
                path = export_snapshots(tr, out_dir / f"{case}.snapshots.csv", snapshot_times)
                written += [path] if path is not None else []
            last = np.nonzero(t_frames >= 0.75 * t_frames[-1])[0]
            profiles = [shell_profiles(tr.position(k), tr.radii, tr.drum_radius,
                                       config.drum.length, config.run.n_shells, small)
                        for k in last]  # fmt: skip
            path = out_dir / f"{case}.shells.csv"
            with warnings.catch_warnings():  # a shell the bed never reaches is NaN, not an error
                warnings.simplefilter("ignore", RuntimeWarning)
                means = {
                    k: np.nanmean([getattr(p, k) for p in profiles], axis=0)
                    for k in ("small", "large", "total")
                }
            pd.DataFrame({"r_m": profiles[0].centers, **means}).to_csv(
                path, index=False, float_format="%.6g"
            )
            written.append(path)
    return written


def write_table(table: pd.DataFrame, out: Path) -> Path:
    """results.csv of a figure: ``table`` is ``figure_table``'s (its error text is dropped:
    the case's JSON record in the work directory keeps it)."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "results.csv"
    table.drop(columns=["error"]).to_csv(path, index=False, float_format="%.6g")
    return path


def _has_run(work: Path, name: str) -> bool:
    """The work directory holds a run file of the case (finished or not): it, not the
    committed tables, then tells the case's state."""
    return (work / f"{name}.h5").exists()


def _still_stands(case: sweeps.Case, row: pd.Series, out: Path) -> str | None:
    """Why the committed ``row`` of ``case`` no longer stands for it (None: it stands)."""
    if row.get("status") != "complete":
        return f"its status is {row.get('status')!r}"
    if not (out / f"{case.name}.series.csv").is_file():
        return "its series table is missing"
    config_file = out / f"{case.name}.config.toml"
    if config_file.is_file():  # the config the run was made with: compare everything
        return sweeps.config_mismatch(Config.from_record(config_file.read_text()), case.config)
    # Tables exported before the config was kept with them: the bead count and the duration.
    config = case.config
    beads = sum(config.bead_counts())
    if int(row["n_particles"]) != beads:
        return f"{int(row['n_particles'])} beads in the table, {beads} in the case"
    if abs(float(row["duration"]) - config.run.duration) > config.run.sample_interval:
        return f"{row['duration']} s run in the table, {config.run.duration} s in the case"
    return None


def standing_rows(spec: sweeps.Sweep, out: Path) -> dict[str, dict]:
    """The rows of the committed ``out/results.csv`` that still stand for a case of ``spec``,
    by case name: the case finished, its tables are there and its config is the sweep's (its
    ``<case>.config.toml``; for older tables without one, its bead count and duration)."""
    path = out / "results.csv"
    if not path.is_file():
        return {}
    committed = pd.read_csv(path).set_index("case", drop=False)
    rows = {}
    for case in spec.cases:
        if case.name not in committed.index:
            continue
        row = committed.loc[case.name]
        why = _still_stands(case, row, out)
        if why is None:
            rows[case.name] = row.to_dict()
        elif row.get("status") == "complete":
            print(
                f"{case.name}: committed tables do not stand ({why}); it runs again",
                file=sys.stderr,
            )
    return rows


def figure_table(spec: sweeps.Sweep, work: Path, standing: dict[str, dict]) -> pd.DataFrame:
    """The figure's table: ``sweeps.collect``'s rows from the work directory, except that a
    case with no run file there keeps its ``standing`` committed row."""
    table = sweeps.collect(spec, work, write=False)
    rows = []
    for row in table.to_dict("records"):
        kept = standing.get(row["case"])
        if kept is not None and not _has_run(work, row["case"]):
            row = {key: kept.get(key, "" if key == "error" else np.nan) for key in table.columns}
        rows.append(row)
    return pd.DataFrame(rows, columns=table.columns)


def export_figure(
    spec: sweeps.Sweep, work: Path, out: Path, snapshot_times=PAPER_SNAPSHOT_TIMES
) -> list[Path]:
    """The tables of every finished case of ``spec`` in ``work`` (running, failed and missing
    cases are left out; a missing case's standing committed tables are left as they are) and
    results.csv rebuilt (``figure_table``), written to ``out``; returns the paths written."""
    standing = standing_rows(spec, out)
    table = figure_table(spec, work, standing)
    paths = []
    for case in table.loc[table["status"] == "complete", "case"]:
        if _has_run(work, case):
            paths += export_case(work / f"{case}.h5", out, case, snapshot_times)
    return [*paths, write_table(table, out)]


def adopt_runs(spec: sweeps.Sweep, work: Path, source: Path) -> list[str]:
    """Copy into ``work`` every complete run file in ``source`` whose config is that of a case
    of ``spec`` (see the module docstring); returns the cases adopted."""
    cases = {c.name: c for c in spec.cases}
    adopted = []
    for h5 in sorted(source.glob("*.h5")):
        try:
            with Trajectory(h5) as tr:
                if tr.status != "complete":
                    continue
                config = Config.from_trajectory(tr)
        except (OSError, KeyError, ValueError):
            continue  # not a run file, or one being written
        if config is None:
            continue  # a run made without a config: nothing to compare
        for name, case in cases.items():
            target = work / f"{name}.h5"
            if name in adopted or sweeps.config_mismatch(config, case.config) is not None:
                continue
            try:
                with OutputLock(target):  # never under a sweep that is writing the case
                    if _complete(target):
                        continue
                    partial = target.with_name(f".{target.name}.adopting")
                    shutil.copyfile(h5, partial)
                    partial.replace(target)  # atomic: the whole file or the old one
            except OutputBusyError:
                print(f"{name}: not adopted, its file is being written", file=sys.stderr)
                continue
            print(f"{name}: adopted {h5}")
            adopted.append(name)
            break
    return adopted


def _complete(h5: Path) -> bool:
    try:
        with Trajectory(h5) as tr:
            return tr.status == "complete"
    except (OSError, KeyError, ValueError):
        return False


def _commit(paths: list[Path], message: str) -> None:
    rel = [str(p.relative_to(REPO)) for p in paths]
    for _ in range(10):
        if subprocess.run(["git", "-C", str(REPO), "add", "--", *rel]).returncode == 0 and \
                subprocess.run(["git", "-C", str(REPO), "commit", "-q", "-m", message, "--",
                                *rel]).returncode == 0:  # fmt: skip
            return
        time.sleep(3)  # another git process holds the index lock
    print(f"could not commit {rel}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("figure", nargs="?", help="a sweep file name in reproduction/figures/")
    p.add_argument("--list", action="store_true", help="list the figures and their cases")
    p.add_argument("--workdir", type=Path, default=Path("/work/runs/reproduction"))
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--threads-per-run", type=int, default=1)
    p.add_argument("--plan", action="store_true", help="print the cost; run nothing")
    p.add_argument("--commit", action="store_true", help="git-commit each case's tables")
    p.add_argument(
        "--reuse",
        type=Path,
        action="append",
        default=[],
        metavar="DIR",
        help="first adopt the finished runs in DIR made with a case's config",
    )
    p.add_argument(
        "--export-only",
        action="store_true",
        help="run nothing: rewrite the tables of every finished case in the work "
        "directory and results.csv (FIGURE 'all': every figure with a work directory)",
    )
    args = p.parse_args(argv)
    if args.list or not args.figure:
        for f in sorted(FIGURES.glob("*.toml")):
            print(f"{f.stem:20s} {len(sweeps.load_sweep(f)):3d} cases")
        return 0
    if args.export_only:
        names = (
            [args.figure]
            if args.figure != "all"
            else [
                f.stem for f in sorted(FIGURES.glob("*.toml")) if (args.workdir / f.stem).is_dir()
            ]
        )
        for name in names:
            spec = sweeps.load_sweep(FIGURES / f"{name}.toml")
            if not (args.workdir / name).is_dir():
                print(f"{name}: no work directory {args.workdir / name}", file=sys.stderr)
                return 1
            paths = export_figure(spec, args.workdir / name, RESULTS / name)
            print(f"{name}: {len(paths) - 1} tables of finished cases and results.csv")
            if args.commit:
                _commit(paths, f"reproduction {name}: tables re-exported")
        return 0
    spec_path = FIGURES / f"{args.figure}.toml"
    spec = sweeps.load_sweep(spec_path)
    if args.plan:
        table = sweeps.plan(spec, workers=args.workers, threads_per_run=args.threads_per_run)
        print(table.to_string(index=False))
        print(
            f"about {table.attrs['projected_wall_s'] / 3600:.2f} h with "
            f"{table.attrs['workers']} workers"
        )
        return 0
    work = args.workdir / args.figure
    out = RESULTS / args.figure
    for source in args.reuse:
        adopt_runs(spec, work, source)
    standing = standing_rows(spec, out)
    kept = {name for name in standing if not _has_run(work, name)}
    if kept:
        print(f"{len(kept)} of {len(spec)} cases kept from the committed tables, not run again")
    to_run = dataclasses.replace(spec, cases=[c for c in spec.cases if c.name not in kept])

    def done(case, record) -> None:
        paths = []
        if record.get("status") == "complete":
            paths = export_case(work / f"{case.name}.h5", out, case.name)
        paths.append(write_table(figure_table(spec, work, standing), out))
        if args.commit:
            _commit(paths, f"reproduction {args.figure}: {case.name} {record.get('status')}")

    if to_run.cases:
        tumbler.sweep(to_run, work, workers=args.workers,
                      threads_per_run=args.threads_per_run, on_case_done=done)  # fmt: skip
    table = figure_table(spec, work, standing)
    out.mkdir(parents=True, exist_ok=True)
    shutil.copy(spec_path, out / "sweep.toml")
    if args.commit:
        _commit(
            [out / "sweep.toml", write_table(table, out)],
            f"reproduction {args.figure}: its sweep file, as run",
        )
    else:
        write_table(table, out)
    shown = [c for c in ("case", "status", "q_inf", "t_c", "angle_of_repose") if c in table]
    print(table[shown].to_string(index=False))  # a figure without a saturation fit has no q_inf
    return 0


if __name__ == "__main__":
    sys.exit(main())
