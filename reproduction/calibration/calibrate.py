"""Calibration of the paper's unstated choices on its headline case (issue 18, part 1).

The headline case: D = 7 cm, 50 % fill, r = 1.0 mm / R = 1.5 mm, 50 % small by volume, 15 rpm,
mixed start, 35 s of rotation (the span of the paper's Fig. 2). The open choices varied: the
normal stiffness k_n, the tangential damping between beads gamma_s (as a multiple of each pair's
gamma_n; 1e4 is pure Coulomb friction at every slip speed that matters) and the rolling-
resistance length r0. Each case is one ``tumbler run`` of a generated config (its TOML is kept
beside the trajectory); the trajectories stay in the work directory (default
``/work/runs/calibration``; never committed), and each finished case leaves two small tables in
``reproduction/calibration/results/``: ``<case>.q.csv`` (t, q, q_by_f, angle of repose) and
``<case>.json`` (its parameters and :func:`tumbler.run_summary.summarize`). ``summary.csv`` is
rebuilt from those files.

    python reproduction/calibration/calibrate.py --list
    nice -n 19 python reproduction/calibration/calibrate.py --workers 2 [--commit] [--only PATTERN]
    python reproduction/calibration/calibrate.py --summarize   # rebuild summary.csv

Unfinished cases resume from their last checkpoint (``tumbler run --resume``); finished ones
are skipped. ``--commit`` commits each finished case's tables at once (``git commit -- paths``),
so an interrupted session loses at most the cases still running.
"""

from __future__ import annotations

import argparse
import csv
import fnmatch
import json
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

# Imported at start, not when first needed: a driver that runs for hours must not mix the
# modules it loaded with those of a package reinstalled under it.
from tumbler.io import Trajectory
from tumbler.run_summary import q_columns, summarize

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
REPO = HERE.parent.parent

DURATION = 35.0  #: seconds of rotation: the span of the paper's Fig. 2
SHORT_LENGTH = 0.008  #: periodic drum length of the calibration runs [m] (paper: 25 mm)
REPOSE_MU = 0.2  #: bead friction of the angle-of-repose cases (the appendix figure's middle)
REPOSE_DURATION = 6.0  #: [s]: the angle is averaged from one revolution (4 s) on


@dataclass(frozen=True)
class Case:
    k_n: float
    gamma_s_ratio: float
    rolling_r0: float
    seed: int
    length: float = SHORT_LENGTH
    #: None: the headline mixture; a radius [m]: a monodisperse bed of those beads with
    #: mu = REPOSE_MU, run REPOSE_DURATION s for its angle of repose (the appendix figure).
    repose_radius: float | None = None
    #: the wall's static-friction spring k_s / k_n (None: the model's default, 2/7)
    k_s_ratio: float | None = None

    @property
    def name(self) -> str:
        name = (
            f"kn{self.k_n:g}_gs{self.gamma_s_ratio:g}_r0{self.rolling_r0 * 1e6:g}um"
            f"_L{self.length * 1e3:g}mm_s{self.seed}"
        )
        if self.k_s_ratio is not None:
            name += f"_ks{self.k_s_ratio:g}"
        if self.repose_radius is not None:
            name = f"repose_R{self.repose_radius * 1e3:g}mm_mu{REPOSE_MU:g}_" + name
        return name

    def config(self):
        import tumbler

        cfg = tumbler.presets.paper(fill=0.5, r_small=1.0e-3, small_fraction=0.5)
        cfg.name = "calibration-" + self.name
        cfg.description = f"issue 18 calibration: {self.name}"
        cfg.seed = self.seed
        cfg.drum.length = self.length
        cfg.contact.k_n = self.k_n
        cfg.contact.gamma_s = None
        cfg.contact.gamma_s_ratio = self.gamma_s_ratio
        cfg.contact.rolling_r0 = self.rolling_r0
        # the law every calibration case ran with (the default then): its tables stay its own
        cfg.contact.rolling_law = "relative"
        if self.k_s_ratio is not None:
            cfg.contact.k_s = self.k_s_ratio * self.k_n
        cfg.run.duration = DURATION
        cfg.run.sample_interval = 0.1
        # Soft springs compress the settled bed more (presets.QUICK_PACKING for 200 N/m).
        cfg.fill.packing = 0.62 if self.k_n < 1e3 else 0.60
        if self.repose_radius is not None:
            cfg.mixture.r_small = self.repose_radius
            cfg.mixture.small_fraction = 1.0
            cfg.contact.mu = REPOSE_MU
            cfg.run.duration = REPOSE_DURATION
        return cfg.validate()


def cases() -> list[Case]:
    """All cases, in the order they run: one seed of every stiffness first (soft, then 10x and
    100x stiffer, each ~3x dearer), friction and rolling choices in order of interest, the
    best choice's seeds and the drum-length check once the two softer matrices are known, then the
    second seed of everything else."""
    friction = [(1.0, 2.5e-5), (1e4, 2.5e-5), (1.0, 0.0), (1e4, 0.0), (10.0, 2.5e-5), (10.0, 0.0)]
    soft = [(1e4, 0.0), (1e4, 2.5e-5), (10.0, 0.0), (10.0, 2.5e-5)]  # after the two run first
    out: list[Case] = [Case(600.0, 1.0, 0.0, 0), Case(600.0, 1.0, 2.5e-5, 0)]
    out += [Case(600.0, g, r0, 0) for g, r0 in soft[:2]]
    # The appendix figure (angle of repose against r0 at mu = 0.2, 1.0 mm beads: paper 23.7,
    # 28.9, 34.6 deg at r0 = 0, 0.025, 0.05 mm) is cheap: monodisperse, 6 s.
    repose = [Case(k, g, r0, 0, repose_radius=1.0e-3) for k in (600.0, 6000.0, 60000.0)
              for g in (1.0, 1e4, 10.0) for r0 in (0.0, 2.5e-5, 5e-5)]  # fmt: skip
    out += repose[:18]  # the soft and the 10x stiffer springs
    out += [Case(600.0, g, r0, 0) for g, r0 in soft[2:]]
    out += [Case(6000.0, g, r0, 0) for g, r0 in friction]
    # The best choice of the matrix so far (pure Coulomb friction, r0 = 0.025 mm): seeds 1 and 2
    # for the seed-to-seed spread at both stiffnesses (is the stiffness's effect larger than
    # it?), the paper's stiffness once, and the drum-length check (25 mm against 8 mm).
    best = (1e4, 2.5e-5)
    out += [Case(k_n, *best, seed) for k_n in (600.0, 6000.0) for seed in (1, 2)]
    out += [Case(60000.0, *best, 0), Case(600.0, *best, 0, length=0.025)]
    # The wall spring, the third open choice: k_s = k_n instead of 2/7 k_n, once.
    out += [Case(600.0, *best, 0, k_s_ratio=1.0)]
    # r0 = 0.05 mm: read with its caption (diameters 1.0 and 1.5 mm), the appendix figure's
    # equal angle for both sizes lies at r0 / R = 0.05 for the small beads, which for the
    # headline's small beads (radius 1.0 mm) is r0 = 0.05 mm.
    out += [Case(6000.0, 1e4, 5e-5, 0)]
    out += [Case(60000.0, *best, seed) for seed in (1, 2)]
    out += repose[18:]
    out += [Case(60000.0, g, r0, 0) for g, r0 in friction if (g, r0) != best]
    out += [Case(600.0, *best, 1, length=0.025)]
    for k_n in (600.0, 6000.0, 60000.0):
        out += [Case(k_n, g, r0, 1) for g, r0 in friction if (g, r0) != best]
    return out


def _status(h5: Path) -> str:
    """'missing', 'unreadable' (killed while being created) or the file's own status. Read
    without HDF5's file lock, so a file that a run is writing reads as 'running'."""
    if not h5.exists():
        return "missing"
    try:
        with Trajectory(h5) as tr:
            return tr.status
    except (OSError, ValueError, KeyError):
        return "unreadable"


def _held_by_a_writer(h5: Path) -> bool:
    """True while another process has the file open for writing (HDF5's own file lock)."""
    try:
        with h5py.File(h5, "r", locking=True):
            return False
    except BlockingIOError:
        return True
    except OSError:
        return False


def run_case(case: Case, workdir: Path, threads: int) -> Path:
    """Run (or resume) one case; returns its HDF5 file. A file that another process is still
    writing (a run left by an earlier driver) is waited for, never written by a second one."""
    workdir.mkdir(parents=True, exist_ok=True)
    toml = workdir / f"{case.name}.toml"
    h5 = workdir / f"{case.name}.h5"
    case.config().write_toml(toml)
    while h5.exists() and _held_by_a_writer(h5):
        time.sleep(30)
    status = _status(h5)
    if status == "complete":
        return h5
    cmd = [sys.executable, "-m", "tumbler.cli", "run", str(toml), "-o", str(h5),
           "--threads", str(threads), "--no-progress"]  # fmt: skip
    if status in ("running", "interrupted"):
        cmd.append("--resume")
    elif status == "unreadable":
        cmd.append("--force")
    log = workdir / f"{case.name}.log"
    start = time.time()
    with log.open("a") as fh:
        fh.write(f"$ {' '.join(cmd)}\n")
        fh.flush()
        rc = subprocess.call(cmd, stdout=fh, stderr=subprocess.STDOUT)
    if rc != 0:
        raise RuntimeError(f"{case.name}: tumbler run exited {rc} (see {log})")
    with log.open("a") as fh:
        fh.write(f"wall time {time.time() - start:.0f} s\n")
    return h5


def write_tables(case: Case, h5: Path) -> list[Path]:
    """The case's q-series CSV and summary JSON in RESULTS; returns the paths written."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    with Trajectory(h5) as tr:
        t, angle = tr.observable("angle_of_repose")
        has_q = "q" in tr.observable_names
    nan = np.full(len(t), np.nan)
    q = q_columns(h5) if has_q else {"q": nan, "q_by_f": nan}
    series = RESULTS / f"{case.name}.q.csv"
    with series.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", "q", "q_by_f", "angle_of_repose_deg"])
        for row in zip(t, q["q"], q["q_by_f"], angle, strict=True):
            w.writerow([f"{x:.6g}" for x in row])
    row = {"case": case.name, "k_n": case.k_n, "gamma_s_ratio": case.gamma_s_ratio,
           "rolling_r0": case.rolling_r0, "seed": case.seed, "length": case.length,
           "repose_radius": case.repose_radius, "k_s_ratio": case.k_s_ratio,
           **summarize(h5).as_row()}  # fmt: skip
    log = h5.with_suffix(".log")
    if log.exists():
        for line in log.read_text().splitlines():
            if line.startswith("wall time"):
                row["wall_time_s"] = float(line.split()[2])
    summary = RESULTS / f"{case.name}.json"
    summary.write_text(json.dumps(row, indent=1, default=float) + "\n")
    return [series, summary]


def rebuild_summary() -> Path:
    rows = [json.loads(p.read_text()) for p in sorted(RESULTS.glob("*.json"))]
    out = HERE / "summary.csv"
    if not rows:
        return out
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with out.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return out


def _commit(paths: list[Path], message: str) -> None:
    rel = [str(p.relative_to(REPO)) for p in paths]
    for _ in range(10):
        add = subprocess.run(["git", "-C", str(REPO), "add", "--", *rel], capture_output=True)
        if add.returncode == 0:
            done = subprocess.run(
                ["git", "-C", str(REPO), "commit", "-q", "-m", message, "--", *rel],
                capture_output=True,
            )
            if done.returncode == 0:
                return
        time.sleep(3)  # another git process holds the index lock
    print(f"could not commit {rel}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--workdir", type=Path, default=Path("/work/runs/calibration"))
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--threads", type=int, default=1, help="engine threads per case")
    p.add_argument("--only", default="*", help="run only cases whose name matches (fnmatch)")
    p.add_argument("--list", action="store_true", help="list the cases and their state")
    p.add_argument("--summarize", action="store_true", help="only rebuild summary.csv")
    p.add_argument(
        "--reanalyse",
        action="store_true",
        help="recompute the tables of every finished case found in the workdir",
    )
    p.add_argument("--commit", action="store_true", help="git-commit each case's tables")
    args = p.parse_args(argv)
    todo = [c for c in cases() if fnmatch.fnmatch(c.name, args.only)]
    if args.list:
        for c in todo:
            done = (RESULTS / f"{c.name}.json").exists()
            print(f"{c.name:45s} {'done' if done else _status(args.workdir / (c.name + '.h5'))}")
        return 0
    if args.summarize:
        print(rebuild_summary())
        return 0
    if args.reanalyse:
        for c in todo:
            h5 = args.workdir / f"{c.name}.h5"
            if _status(h5) == "complete":
                write_tables(c, h5)
        print(rebuild_summary())
        return 0
    todo = [c for c in todo if not (RESULTS / f"{c.name}.json").exists()]
    print(f"{len(todo)} cases to run with {args.workers} workers", flush=True)

    def one(case: Case) -> str:
        try:
            h5 = run_case(case, args.workdir, args.threads)
            paths = write_tables(case, h5)
            summary = rebuild_summary()
            if args.commit:
                _commit([*paths, summary], f"calibration: case {case.name} finished")
            return f"{case.name}: done"
        except Exception as err:  # one failed case must not stop the others
            return f"{case.name}: FAILED: {err}"

    with ThreadPoolExecutor(max_workers=args.workers) as pool:
        for message in pool.map(one, todo):
            print(time.strftime("%H:%M:%S"), message, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
