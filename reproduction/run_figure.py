"""Run one figure's sweep of the reproduction and keep its small tables in the repository.

    python reproduction/run_figure.py --list
    python reproduction/run_figure.py FIGURE [--workdir DIR] [--workers N] [--commit] [--plan]

FIGURE is the name of a sweep file in ``reproduction/figures/`` (``filling``, ``time_series``,
...). The sweep runs with ``tumbler.sweep`` into ``DIR/FIGURE`` (trajectories, default
``/work/runs/reproduction``, never committed); after each case its small tables are written to
``reproduction/results/FIGURE/``:

- ``<case>.series.csv``: t [s], q, angle of repose [deg] at every sample (mixtures), and for
  split starts xi_c and the centroid distance d [m] at every frame;
- ``<case>.shells.csv``: shell profiles (mid-radius [m], small / large / total volume fraction)
  averaged over the frames of the last quarter of the run;
- ``results.csv``: the sweep's table (one row per case, ``tumbler.sweeps.collect``).

``--commit`` commits them as each case finishes, so an interrupted session loses only the cases
still running; rerunning the same command skips finished cases and resumes unfinished ones.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

import tumbler
from tumbler import sweeps
from tumbler.analysis import centroid_distance, projected_separation, shell_profiles
from tumbler.io import Trajectory
from tumbler.presets import Config

HERE = Path(__file__).resolve().parent
FIGURES = HERE / "figures"
RESULTS = HERE / "results"
REPO = HERE.parent


def export_case(h5: Path, out_dir: Path, case: str) -> list[Path]:
    """The small tables of one finished case (see the module docstring)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    with Trajectory(h5) as tr:
        names = tr.observable_names
        series = {}
        if "q" in names:
            t, q = tr.observable("q")
            series = {"t_s": t, "q": q}
        if "angle_of_repose" in names:
            t, angle = tr.observable("angle_of_repose")
            series.setdefault("t_s", t)
            series["angle_of_repose_deg"] = angle
        if series:
            path = out_dir / f"{case}.series.csv"
            pd.DataFrame(series).to_csv(path, index=False, float_format="%.6g")
            written.append(path)
        small = np.asarray(tr.species) == 0
        t_frames = tr.frame_times
        config = Config.from_trajectory(tr)
        if small.any() and (~small).any() and len(t_frames):
            if config is not None and config.fill.arrangement == "split":
                frames = np.stack([tr.position(k) for k in range(len(t_frames))])
                path = out_dir / f"{case}.centroids.csv"
                pd.DataFrame({"t_s": t_frames, "xi_c": projected_separation(frames, small),
                              "distance_m": centroid_distance(frames, small)}
                             ).to_csv(path, index=False, float_format="%.6g")  # fmt: skip
                written.append(path)
            last = np.nonzero(t_frames >= 0.75 * t_frames[-1])[0]
            profiles = [shell_profiles(tr.position(k), tr.radii, tr.drum_radius,
                                       config.drum.length, config.run.n_shells, small)
                        for k in last]  # fmt: skip
            path = out_dir / f"{case}.shells.csv"
            pd.DataFrame({
                "r_m": profiles[0].centers,
                "small": np.nanmean([p.small for p in profiles], axis=0),
                "large": np.nanmean([p.large for p in profiles], axis=0),
                "total": np.nanmean([p.total for p in profiles], axis=0),
            }).to_csv(path, index=False, float_format="%.6g")  # fmt: skip
            written.append(path)
    return written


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
    args = p.parse_args(argv)
    if args.list or not args.figure:
        for f in sorted(FIGURES.glob("*.toml")):
            print(f"{f.stem:20s} {len(sweeps.load_sweep(f)):3d} cases")
        return 0
    spec_path = FIGURES / f"{args.figure}.toml"
    spec = sweeps.load_sweep(spec_path)
    if args.plan:
        table = sweeps.plan(spec, workers=args.workers, threads_per_run=args.threads_per_run)
        print(table.to_string(index=False))
        print(f"about {table.attrs['projected_wall_s'] / 3600:.2f} h with "
              f"{table.attrs['workers']} workers")  # fmt: skip
        return 0
    work = args.workdir / args.figure
    out = RESULTS / args.figure

    def done(case, record) -> None:
        paths = []
        if record.get("status") == "complete":
            paths = export_case(work / f"{case.name}.h5", out, case.name)
        table = sweeps.collect(spec, work)
        out.mkdir(parents=True, exist_ok=True)
        table.drop(columns=["error"]).to_csv(out / "results.csv", index=False,
                                             float_format="%.6g")  # fmt: skip
        if args.commit:
            _commit([*paths, out / "results.csv"], f"reproduction {args.figure}: {case.name} "
                    f"{record.get('status')}")  # fmt: skip

    table = tumbler.sweep(spec, work, workers=args.workers,
                          threads_per_run=args.threads_per_run, on_case_done=done)  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    shutil.copy(spec_path, out / "sweep.toml")
    print(table[["case", "status", "q_inf", "t_c"]].to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
