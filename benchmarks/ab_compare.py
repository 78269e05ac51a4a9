"""Compare builds of tumbler on one machine, interleaved: which change is faster, and by how much.

Each build is a directory that holds a ``tumbler`` package with its compiled ``_core`` (for
example a copy of ``python/`` made after building a variant). Every round runs
``quick_rate.py`` once per build, in a fresh process each, and alternates the order from round to
round (A B, B A, A B, ...): on a shared VM the first run of a round can be faster or slower than
the second for reasons that have nothing to do with the builds, and alternating cancels that
order effect out of the median ratio. Comparing a build with itself (``A A``) measures the
effect and the noise that any real difference must stand out from.

With ``--side-by-side`` (two builds, one thread each) a round runs both builds at the same time,
each pinned to its own CPU, and swaps the CPUs from round to round. Where the host's clock or
its other tenants change the speed of the whole VM from one minute to the next (seen on
2026-12-17: the same build at 1.1e7 and 1.5e7 p-steps/s in successive runs), both runs of a
round see the same host, and the ratio keeps only what the builds change. This needs two
processes side by side to cost each other nothing: ``second_core.py`` measures that (its case
4: 0.99-1.00 in most runs; 0.83 once on the Zen 3 VM of 2026-12-17, whose two vCPUs change
speed independently of each other, which this mode cannot cancel).

Prints every run, each round's ratio of every build to the first one (same round), and the
median of those ratios over the rounds, by position as well (first or second in its round;
with ``--side-by-side``: on the first or the second CPU).

    python benchmarks/ab_compare.py /tmp/old /tmp/new --rounds 6
    python benchmarks/ab_compare.py /tmp/old /tmp/old --rounds 6          # order effect, noise
    python benchmarks/ab_compare.py /tmp/old /tmp/new --rounds 8 --side-by-side
    python benchmarks/ab_compare.py /tmp/old /tmp/new --case dosta-soft --steps 300 --repeats 1
    python benchmarks/ab_compare.py /tmp/old /tmp/new --case dosta-soft --steps 500 --repeats 1 \
        --from soft.h5 --from-time 1.1 --skin 5e-4 --side-by-side      # the flowing bed
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
_MEDIAN = re.compile(r"median ([0-9.eE+-]+) p-steps/s")


def quick_rate_command(args: argparse.Namespace) -> list[str]:
    """The quick_rate.py command line of one run."""
    cmd = [sys.executable, str(HERE / "quick_rate.py"), "--case", args.case, "--size", args.size]
    cmd += ["--threads", str(args.threads), "--steps", str(args.steps)]
    cmd += ["--repeats", str(args.repeats)]
    if args.whole_team:
        cmd.append("--whole-team")
    if args.skin is not None:
        cmd += ["--skin", str(args.skin)]
    if args.start_from is not None:
        cmd += ["--from", str(args.start_from), "--from-time", str(args.from_time)]
    return cmd


def _start(build: Path, args: argparse.Namespace, cpu: int | None = None) -> subprocess.Popen:
    cmd = quick_rate_command(args)
    env = dict(os.environ, PYTHONPATH=str(build))
    if cpu is not None:  # OpenMP's one thread inherits the affinity; so does the BLAS pool
        env["OMP_NUM_THREADS"] = "1"
    pin = None if cpu is None else (lambda: os.sched_setaffinity(0, {cpu}))
    return subprocess.Popen(
        cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=pin
    )


def _rate(build: Path, proc: subprocess.Popen) -> float:
    stdout, stderr = proc.communicate()
    found = _MEDIAN.search(stdout)
    if proc.returncode != 0 or found is None:
        raise RuntimeError(f"{build}: quick_rate.py failed:\n{stdout[-2000:]}{stderr[-2000:]}")
    return float(found.group(1))


def run_once(build: Path, args: argparse.Namespace) -> float:
    return _rate(build, _start(build, args))


def order_of_round(k: int, n_builds: int) -> list[int]:
    """Builds in order for round k: forwards in even rounds, backwards in odd ones. With
    --side-by-side, order[c] is the build that runs on CPU c."""
    order = list(range(n_builds))
    return order if k % 2 == 0 else order[::-1]


def cpus_of_round(k: int) -> list[int]:
    """--side-by-side: the CPU of build 0 and of build 1 in round k (swapped every round)."""
    order = order_of_round(k, 2)
    return [order.index(b) for b in range(2)]


def run_side_by_side(builds: list[Path], k: int, args: argparse.Namespace) -> list[float]:
    procs = [_start(b, args, cpu) for b, cpu in zip(builds, cpus_of_round(k), strict=True)]
    return [_rate(b, proc) for b, proc in zip(builds, procs, strict=True)]


def round_ratios(rates: list[list[float]]) -> list[list[float]]:
    """rates[k][b]: build b in round k -> ratio of every build to build 0 in the same round."""
    return [[r[b] / r[0] for b in range(len(r))] for r in rates]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("builds", nargs="+", type=Path, help="directories holding a tumbler package")
    p.add_argument("--rounds", type=int, default=6)
    p.add_argument("--case", default="drum", choices=("drum", "dosta-soft", "dosta-stiff"),
                   help="quick_rate.py --case (drum: --size)")  # fmt: skip
    p.add_argument("--size", default="4.4k")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--steps", type=int, default=10000)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--whole-team", action="store_true",
                   help="quick_rate.py --whole-team: no fall-back to one thread")  # fmt: skip
    p.add_argument("--skin", type=float, default=None, help="quick_rate.py --skin [m]")
    p.add_argument("--from", dest="start_from", type=Path, default=None,
                   help="quick_rate.py --from: a run file of the case to start from")  # fmt: skip
    p.add_argument("--from-time", type=float, default=1.1,
                   help="with --from: the frame nearest to this time [s]")  # fmt: skip
    p.add_argument(
        "--side-by-side",
        action="store_true",
        help="run the two builds of a round at once, one per CPU (one thread each)",
    )
    return p


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    return build_parser().parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    args = p.parse_args(argv)
    if len(args.builds) < 2:
        p.error("give at least two builds")
    if args.side_by_side:
        if len(args.builds) != 2 or args.threads != 1:
            p.error("--side-by-side compares exactly two builds on one thread each")
        if not {0, 1} <= os.sched_getaffinity(0):
            p.error("--side-by-side needs CPUs 0 and 1")
    for b in args.builds:
        if not (b / "tumbler" / "__init__.py").exists():
            p.error(f"{b} holds no tumbler package")
    if args.rounds < 2:
        p.error("--rounds must be >= 2, so that each build runs both first and last")
    n = len(args.builds)
    orders = [order_of_round(k, n) for k in range(args.rounds)]
    rates: list[list[float]] = []
    for k, order in enumerate(orders):
        if args.side_by_side:
            row = run_side_by_side(args.builds, k, args)
        else:
            row = [0.0] * n
            for b in order:
                row[b] = run_once(args.builds[b], args)
        rates.append(row)
        runs = "  ".join(f"{args.builds[b].name} {row[b]:.4g}" for b in order)
        print(f"round {k + 1}: {runs}", flush=True)
    ratios = round_ratios(rates)
    where = ("on CPU 0", "on CPU 1") if args.side_by_side else ("first", "last")
    print(f"\nratio to {args.builds[0].name} (same round), median over {args.rounds} rounds:")
    for b in range(1, n):
        mine = [r[b] for r in ratios]
        first = [r[b] for r, order in zip(ratios, orders, strict=True) if order[0] == 0]
        later = [r[b] for r, order in zip(ratios, orders, strict=True) if order[0] != 0]
        print(
            f"  {args.builds[b].name}: {statistics.median(mine):.4f} (rounds: "
            + ", ".join(f"{x:.3f}" for x in mine)
            + f"; {args.builds[0].name} {where[0]} {statistics.median(first):.4f}, "
            f"{where[1]} {statistics.median(later):.4f})"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
