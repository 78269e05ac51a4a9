"""Cases per hour: a sweep's default layout against the same cases run one after another.

    python benchmarks/sweep_throughput.py [--cases 4] [--preset quick|paper] [--duration S]

Runs the same cases twice, side by side in one session:

- **sweep**: ``tumbler.sweep`` with its default layout (a LocalCluster with one single-threaded
  worker per core, each case on one engine thread);
- **sequential**: ``tumbler run CONFIG --threads <cores>`` for each case in turn, as a user
  without sweeps would.

Each layout's wall time covers everything a user waits for (filling, settling, the run, the
analysis; for the sweep also the cluster's start). It prints both wall times, the cases per
hour of each at this case length, and their ratio. ``--preset quick`` runs the quick preset's
cases in full (8 s of rotation); ``--preset paper`` runs the paper's drum (25 mm, k_n = 6e4 N/m)
for ``--duration`` seconds of rotation with settling capped at the same time, since a full case
takes hours: the ratio, not the absolute rate, carries over to full-length cases.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import tumbler
from tumbler import sweeps


def configs(preset: str, n: int, duration: float | None):
    base = tumbler.presets.quick() if preset == "quick" else tumbler.presets.paper()
    out = []
    for seed in range(n):
        cfg = base.copy()
        cfg.seed = seed
        if duration is not None:
            cfg.run.duration = duration
            cfg.settle.max_time = duration
        cfg.name = f"{preset}-seed{seed}"
        out.append(cfg.validate())
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cases", type=int, default=4)
    p.add_argument("--preset", choices=("quick", "paper"), default="quick")
    p.add_argument("--duration", type=float, default=None,
                   help="seconds of rotation (default: the preset's; paper: 0.2)")  # fmt: skip
    args = p.parse_args(argv)
    duration = args.duration if args.duration or args.preset == "quick" else 0.2
    cores = len(os.sched_getaffinity(0))
    cfgs = configs(args.preset, args.cases, duration)
    print(
        f"{args.cases} cases of the {args.preset} preset, {cfgs[0].run.duration:g} s of "
        f"rotation, settling capped at {cfgs[0].settle.max_time:g} s; {cores} cores"
    )
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cases = [sweeps.Case(c.name, {"seed": c.seed}, c) for c in cfgs]
        spec = sweeps.Sweep("throughput", cases)
        start = time.perf_counter()
        table = sweeps.sweep(spec, tmp / "sweep", progress=False)
        t_sweep = time.perf_counter() - start
        assert (table["status"] == "complete").all(), table[["case", "error"]]
        workers, threads = sweeps.default_layout()
        print(
            f"sweep ({workers} workers x {threads} thread): {t_sweep:.1f} s, "
            f"{3600 * len(cases) / t_sweep:.1f} cases/h"
        )
        start = time.perf_counter()
        for cfg in cfgs:
            toml = tmp / f"{cfg.name}.toml"
            cfg.write_toml(toml)
            subprocess.run([sys.executable, "-m", "tumbler.cli", "run", str(toml), "-o",
                            str(tmp / f"{cfg.name}.h5"), "--threads", str(cores),
                            "--no-progress"], check=True, capture_output=True,
                           timeout=36000)  # fmt: skip
        t_seq = time.perf_counter() - start
        print(
            f"sequential (tumbler run --threads {cores}): {t_seq:.1f} s, "
            f"{3600 * len(cases) / t_seq:.1f} cases/h"
        )
    print(f"sweep / sequential cases per hour: {t_seq / t_sweep:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
