"""Compare builds of tumbler on one machine, interleaved: which change is faster, and by how much.

Each build is a directory that holds a ``tumbler`` package with its compiled ``_core`` (for
example a copy of ``python/`` made after building a variant). Every round runs
``quick_rate.py`` once per build, in a fresh process each, and alternates the order from round to
round (A B, B A, A B, ...): on a shared VM the first run of a round can be faster or slower than
the second for reasons that have nothing to do with the builds, and alternating cancels that
order effect out of the median ratio. Comparing a build with itself (``A A``) measures the
effect and the noise that any real difference must stand out from.

Prints every run, each round's ratio of every build to the first one (same round), and the
median of those ratios over the rounds, by position as well (first or second in its round).

    python benchmarks/ab_compare.py /tmp/old /tmp/new --rounds 6
    python benchmarks/ab_compare.py /tmp/old /tmp/old --rounds 6          # order effect, noise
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


def run_once(build: Path, args: argparse.Namespace) -> float:
    cmd = [sys.executable, str(HERE / "quick_rate.py"), "--size", args.size]
    cmd += ["--threads", str(args.threads), "--steps", str(args.steps)]
    cmd += ["--repeats", str(args.repeats)]
    env = dict(os.environ, PYTHONPATH=str(build))
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    found = _MEDIAN.search(out.stdout)
    if out.returncode != 0 or found is None:
        raise RuntimeError(
            f"{build}: quick_rate.py failed:\n{out.stdout[-2000:]}{out.stderr[-2000:]}"
        )
    return float(found.group(1))


def order_of_round(k: int, n_builds: int) -> list[int]:
    """Builds in order for round k: forwards in even rounds, backwards in odd ones."""
    order = list(range(n_builds))
    return order if k % 2 == 0 else order[::-1]


def round_ratios(rates: list[list[float]]) -> list[list[float]]:
    """rates[k][b]: build b in round k -> ratio of every build to build 0 in the same round."""
    return [[r[b] / r[0] for b in range(len(r))] for r in rates]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("builds", nargs="+", type=Path, help="directories holding a tumbler package")
    p.add_argument("--rounds", type=int, default=6)
    p.add_argument("--size", default="4.4k")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--steps", type=int, default=10000)
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)
    if len(args.builds) < 2:
        p.error("give at least two builds")
    for b in args.builds:
        if not (b / "tumbler" / "__init__.py").exists():
            p.error(f"{b} holds no tumbler package")
    if args.rounds < 2:
        p.error("--rounds must be >= 2, so that each build runs both first and last")
    n = len(args.builds)
    orders = [order_of_round(k, n) for k in range(args.rounds)]
    rates: list[list[float]] = []
    for k, order in enumerate(orders):
        row = [0.0] * n
        for b in order:
            row[b] = run_once(args.builds[b], args)
        rates.append(row)
        runs = "  ".join(f"{args.builds[b].name} {row[b]:.4g}" for b in order)
        print(f"round {k + 1}: {runs}", flush=True)
    ratios = round_ratios(rates)
    print(f"\nratio to {args.builds[0].name} (same round), median over {args.rounds} rounds:")
    for b in range(1, n):
        mine = [r[b] for r in ratios]
        first = [r[b] for r, order in zip(ratios, orders, strict=True) if order[0] == 0]
        later = [r[b] for r, order in zip(ratios, orders, strict=True) if order[0] != 0]
        print(
            f"  {args.builds[b].name}: {statistics.median(mine):.4f} (rounds: "
            + ", ".join(f"{x:.3f}" for x in mine)
            + f"; {args.builds[0].name} first {statistics.median(first):.4f}, "
            f"last {statistics.median(later):.4f})"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
