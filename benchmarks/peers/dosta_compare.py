"""The community drum benchmark (Dosta et al. 2024, case 2): tumbler against LIGGGHTS, each
code's runs against each other. Reads the benchmark's observables (the four zone counts and the
two centres of mass every 0.1 s, in the benchmark's frame: axis y, up z) of any number of runs
of each code: LIGGGHTS's CSVs (benchmarks/peers/dosta_liggghts.py) and tumbler's CSVs or run
files (their frames are taken back into the benchmark's frame here: x_b = -x, y_b = z, z_b = y
of tumbler's frame; M1 = the 1 mm beads, M2 = the 2 mm ones).

    cd benchmarks/results/dosta2024
    python ../../peers/dosta_compare.py --liggghts liggghts_soft_*.csv \\
        --tumbler tumbler_soft_*.csv --plot ../../../docs/figures/dosta2024.png

Prints, per observable, the largest spread among one code's runs (runs that differ only in a
1e-9 m jitter of the initial positions) and the largest difference between the two codes' mean
curves, over the times all runs share, and whether the difference lies within the larger of the
two spreads. Writes the figure if asked (matplotlib; refuses to replace a file without --force).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

COLUMNS = ("time", "zone1_M1", "zone1_M2", "zone2_M1", "zone2_M2", "com_M1_x", "com_M1_y",
           "com_M1_z", "com_M2_x", "com_M2_y", "com_M2_z")  # fmt: skip
R_SPLIT = 0.0015  # [m]: M1 (r = 1 mm) below, M2 (r = 2 mm) above
#: tumbler's frame (axis z, up y) to the benchmark's (axis y, up z): x_b = -x, y_b = z, z_b = y
#: (a proper rotation, so spins turn the same way); points as rows: ``x @ TO_BENCHMARK.T``.
TO_BENCHMARK = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])


def read_csv(path: Path) -> np.ndarray:
    """A run's table, (T, 11) in COLUMNS order."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    head = rows[0]
    missing = [c for c in COLUMNS if c not in head]
    if missing:
        raise ValueError(f"{path}: missing columns {missing}")
    index = [head.index(c) for c in COLUMNS]
    return np.array([[float(r[k]) for k in index] for r in rows[1:]])


def observables(times: np.ndarray, positions: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """The benchmark's observables of frames in tumbler's frame: (F, 11)."""
    x_b = np.asarray(positions, dtype=float) @ TO_BENCHMARK.T
    out = [times]
    masks = {"M1": radii < R_SPLIT, "M2": radii >= R_SPLIT}
    for zone in (1, 2):
        for name in ("M1", "M2"):
            sel = x_b[:, masks[name]]
            inside = ((sel[..., 0] > 0) & (sel[..., 2] > 0) if zone == 1
                      else (sel[..., 0] < 0) & (sel[..., 2] < 0))  # fmt: skip
            out.append(inside.sum(axis=1).astype(float))
    for name in ("M1", "M2"):
        centre = x_b[:, masks[name]].mean(axis=1)
        out += [centre[:, 0], centre[:, 1], centre[:, 2]]
    return np.column_stack(out)


def read_run(path: Path) -> np.ndarray:
    if path.suffix.lower() == ".csv":
        return read_csv(path)
    import tumbler  # a run file: its frames

    frames = tumbler.open(path)
    return observables(frames.times, frames.positions, frames.radii)


def write_table(run: np.ndarray, path: Path) -> None:
    """A run's observables as a CSV in COLUMNS order (the benchmark's frame), the way the
    committed tables of benchmarks/results/dosta2024 hold them: exact to the last digit."""
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(COLUMNS)
        for row in run:
            writer.writerow([repr(float(x)) if k >= 5 or k == 0 else int(x)
                             for k, x in enumerate(row)])  # fmt: skip


def common_times(runs: list[np.ndarray]) -> np.ndarray:
    """The times (rounded to 1e-9 s) every run has."""
    sets = [set(np.round(r[:, 0], 9)) for r in runs]
    return np.array(sorted(set.intersection(*sets)))


def at(run: np.ndarray, times: np.ndarray) -> np.ndarray:
    keys = np.round(run[:, 0], 9)
    return np.array([run[np.flatnonzero(keys == t)[0]] for t in times])


def compare(liggghts: list[np.ndarray], tumbler: list[np.ndarray]) -> tuple[np.ndarray, dict]:
    times = common_times(liggghts + tumbler)
    if times.size == 0:
        raise ValueError("the runs share no output time")
    a = np.stack([at(r, times) for r in liggghts])  # (runs, T, 11)
    b = np.stack([at(r, times) for r in tumbler])
    result = {}
    for k, name in enumerate(COLUMNS[1:], start=1):
        spread_a = float((a[..., k].max(0) - a[..., k].min(0)).max())
        spread_b = float((b[..., k].max(0) - b[..., k].min(0)).max())
        diff = float(np.abs(a[..., k].mean(0) - b[..., k].mean(0)).max())
        result[name] = {"spread_liggghts": spread_a, "spread_tumbler": spread_b,
                        "difference": diff, "within": diff <= max(spread_a, spread_b)}  # fmt: skip
    return times, result


def extreme_fractions(liggghts: list[np.ndarray], tumbler: list[np.ndarray]) -> dict:
    """Per observable, for each run (LIGGGHTS's first, then tumbler's), the fraction of the
    common times after the first at which it is the largest or the smallest of all the runs
    (ties count for each run tied). If the runs of both codes were draws from one distribution
    every run would be an extreme at 2 / N of the times (N runs): a code that differs from the
    other shows as its runs' fractions above that, even with one run of it, where a spread
    cannot be measured."""
    times = common_times(liggghts + tumbler)[1:]  # the first output is the shared start
    if times.size == 0:
        raise ValueError("the runs share no output time after the first")
    runs = np.stack([at(r, times) for r in liggghts + tumbler])  # (runs, T, 11)
    result = {}
    for k, name in enumerate(COLUMNS[1:], start=1):
        values = runs[..., k]
        extreme = (values == values.max(0)) | (values == values.min(0))
        result[name] = extreme.mean(1).tolist()
    return result


def plot(liggghts, tumbler, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    panels = [
        (axes[0, 0], ("zone1_M1", "zone2_M1"), "M1 (1 mm) beads in the zones"),
        (axes[0, 1], ("zone1_M2", "zone2_M2"), "M2 (2 mm) beads in the zones"),
        (axes[1, 0], ("com_M1_x", "com_M2_x"), "centre of mass x [m]"),
        (axes[1, 1], ("com_M1_z", "com_M2_z"), "centre of mass z [m]"),
    ]
    for ax, names, title in panels:
        for code, runs, style in (("LIGGGHTS", liggghts, "-"), ("tumbler", tumbler, "--")):
            for name, colour in zip(names, ("C0", "C1"), strict=True):
                k = COLUMNS.index(name)
                for j, r in enumerate(runs):
                    ax.plot(r[:, 0], r[:, k], style, color=colour, lw=1, alpha=0.8,
                            label=f"{code} {name}" if j == 0 else None)  # fmt: skip
        ax.set_title(title)
        ax.legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--liggghts", nargs="+", type=Path, required=True)
    parser.add_argument("--tumbler", nargs="+", type=Path, required=True)
    parser.add_argument("--plot", type=Path)
    parser.add_argument("--force", action="store_true", help="replace an existing figure")
    parser.add_argument("--table", type=Path, nargs="+", metavar="CSV",
                        help="write the tumbler runs' observables, one CSV each, in the "
                        "benchmark's frame (an existing file is not replaced)")  # fmt: skip
    args = parser.parse_args(argv)
    if args.table and len(args.table) != len(args.tumbler):
        parser.error(f"--table takes one CSV per tumbler run ({len(args.tumbler)})")
    try:
        a = [read_run(p) for p in args.liggghts]
        b = [read_run(p) for p in args.tumbler]
        times, result = compare(a, b)
    except (OSError, ValueError) as err:
        print(f"dosta_compare: error: {err}", file=sys.stderr)
        return 1
    print(f"{len(a)} LIGGGHTS and {len(b)} tumbler run(s), {times.size} common times "
          f"({times[0]:g} to {times[-1]:g} s)")  # fmt: skip
    print(f"{'observable':>10}  {'spread LIGGGHTS':>15}  {'spread tumbler':>14}  "
          f"{'difference':>10}  within")  # fmt: skip
    for name, r in result.items():
        print(f"{name:>10}  {r['spread_liggghts']:15.6g}  {r['spread_tumbler']:14.6g}  "
              f"{r['difference']:10.6g}  {'yes' if r['within'] else 'no'}")  # fmt: skip
    if len(a) + len(b) >= 3:
        extremes = extreme_fractions(a, b)
        labels = [f"L{k}" for k in range(len(a))] + [f"T{k}" for k in range(len(b))]
        print(
            f"how often each run is the largest or smallest of all {len(a) + len(b)} "
            f"(one distribution: {2 / (len(a) + len(b)):.2f} each; L: LIGGGHTS, T: tumbler)"
        )
        print(f"{'observable':>10}  " + "  ".join(f"{x:>5}" for x in labels))
        for name, fractions in extremes.items():
            print(f"{name:>10}  " + "  ".join(f"{x:5.2f}" for x in fractions))
        pooled = np.mean(list(extremes.values()), axis=0)
        print(f"{'all':>10}  " + "  ".join(f"{x:5.2f}" for x in pooled))
    for run, path in zip(b, args.table or [], strict=False):
        if path.exists():
            print(f"dosta_compare: error: {path} exists", file=sys.stderr)
            return 1
        write_table(run, path)
        print(f"table: {path}")
    if args.plot:
        if args.plot.exists() and not args.force:
            print(f"dosta_compare: error: {args.plot} exists (--force replaces it)",
                  file=sys.stderr)  # fmt: skip
            return 1
        plot(a, b, args.plot)
        print(f"figure: {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
