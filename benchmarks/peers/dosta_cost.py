"""The community drum benchmark's cost (Dosta et al. 2024, case 2, the soft variant): tumbler
against LIGGGHTS on the same bed, mesh and time step, side by side in one run, on 1 and 2 cores.

Each round runs, in turn: tumbler on 1 thread, LIGGGHTS on 1 rank, tumbler on 2 threads,
LIGGGHTS on 2 ranks, each for ``--steps`` steps of the soft variant (dt 1.6e-5 s) from the
published bed (examples/dosta2024/soft.toml; benchmarks/peers/dosta_liggghts.py). tumbler's
time is the wall time around ``Simulation.step`` after ``--warmup`` steps (lists built); the
LIGGGHTS time is its ``Loop time`` (set-up excluded). Both are turned into wall seconds per
simulated second. Prints every run, each code's median per core count, and tumbler's speed-up
over LIGGGHTS (per core: on one core, and on two).

    python benchmarks/peers/dosta_cost.py --steps 300 --rounds 3
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CONFIG = ROOT / "examples" / "dosta2024" / "soft.toml"


def _liggghts_driver():
    spec = importlib.util.spec_from_file_location("dosta_liggghts", HERE / "dosta_liggghts.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def tumbler_cost(steps: int, warmup: int, threads: int) -> float:
    """Wall seconds per simulated second of tumbler on the soft variant."""
    from tumbler.experiment import from_config
    from tumbler.presets.config import Config

    cfg = Config.from_toml(CONFIG)
    sim = from_config(cfg, threads=threads).simulation
    sim.step(warmup)
    start = time.perf_counter()
    sim.step(steps)
    return (time.perf_counter() - start) / (steps * sim.dt)


def liggghts_cost(driver, steps: int, ranks: int, work: Path) -> float:
    """Wall seconds per simulated second of LIGGGHTS (its Loop time) on the soft variant."""
    dt = driver.VARIANTS["soft"].dt
    out = work / f"l{ranks}_{time.monotonic_ns()}.csv"
    info = driver.run(driver.parse_args([
        "--variant", "soft", "--duration", repr(steps * dt), "--output-every", repr(steps * dt),
        "--ranks", str(ranks), "-o", str(out), "--workdir", str(work / f"w{ranks}"),
        "--restart-every", "0",  # no restart files: their writes would count in the loop time
    ]))  # fmt: skip
    return float(info["wall_s_per_simulated_s"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--warmup", type=int, default=50)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    driver = _liggghts_driver()
    runs: dict[tuple[str, int], list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for cores in (1, 2):
                for code in ("tumbler", "LIGGGHTS"):
                    cost = (tumbler_cost(args.steps, args.warmup, cores) if code == "tumbler"
                            else liggghts_cost(driver, args.steps, cores, Path(tmp)))  # fmt: skip
                    runs.setdefault((code, cores), []).append(cost)
                    print(f"round {r + 1}: {code:8s} {cores} core(s): {cost:8.1f} s per "
                          "simulated s", flush=True)  # fmt: skip
    print(f"\nmedians over {args.rounds} rounds of {args.steps} steps (dt 1.6e-5 s, 38000 beads):")
    for cores in (1, 2):
        t, lg = (statistics.median(runs[(c, cores)]) for c in ("tumbler", "LIGGGHTS"))
        print(f"  {cores} core(s): tumbler {t:8.1f}, LIGGGHTS {lg:8.1f} s per simulated s; "
              f"tumbler x{lg / t:.2f} faster")  # fmt: skip


if __name__ == "__main__":
    main()
