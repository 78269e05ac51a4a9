"""What the second thread buys, measured so that the host's own changes of speed cancel out.

On a shared VM the speed of the whole machine can change by a quarter from one minute to the
next (2026-12-17: the same one-thread case at 1.1e7 and 1.5e7 p-steps/s in successive runs), so
a one-thread run and a two-thread run made minutes apart give a ratio that is mostly that
noise. Here one process holds one Simulation per thread count, all built from the same cached
bed, and steps them in turn in short chunks (in the order A B, B A, A B, ... from chunk to
chunk); the ratio of each chunk's rates is taken within the chunk, and the median of those
ratios is the result. The simulations run the same physics from the same state (their
trajectories part through round-off, since the summation order depends on the thread count).

    PYTHONPATH=python python benchmarks/thread_scaling.py                    # about 2 minutes
    PYTHONPATH=python python benchmarks/thread_scaling.py --size 17k --chunks 12
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import drum_beds  # noqa: E402
from ab_compare import order_of_round  # noqa: E402

#: Simulations in order for chunk k: alternated as ab_compare alternates its rounds.
chunk_order = order_of_round


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--size", default="4.4k", choices=sorted(drum_beds.SIZES))
    p.add_argument("--threads", default="1,2", help="comma list; ratios are to the first")
    p.add_argument("--chunks", type=int, default=20, help="timed chunks per simulation")
    p.add_argument("--chunk-steps", type=int, default=2000, help="steps per chunk")
    p.add_argument("--warmup", type=int, default=2000, help="untimed steps per simulation")
    p.add_argument("--sort-every", type=int, default=1000)
    a = p.parse_args(argv)
    threads = [int(t) for t in a.threads.split(",")]
    if len(threads) < 2 or min(threads) < 1:
        p.error("--threads needs at least two thread counts, each >= 1")
    if a.chunks < 2 or a.chunk_steps < 1:
        p.error("--chunks must be >= 2 and --chunk-steps >= 1")
    slab = drum_beds.prepare_stiff_slab(
        drum_beds.CACHE / "slab_stiff.npz", drum_beds.CACHE / "slab_soft.npz"
    )
    bed = drum_beds.replicate(slab, drum_beds.SIZES[a.size])
    sims = [
        drum_beds.make_simulation(
            bed, drum_beds.K_N_PAPER, drum_beds.DT_PAPER, t, sort_every=a.sort_every
        )
        for t in threads
    ]
    n = sims[0].n_particles
    for sim in sims:
        sim.step(a.warmup)
    rates: list[list[float]] = []
    for k in range(a.chunks):
        row = [0.0] * len(sims)
        for s in chunk_order(k, len(sims)):
            t0 = time.perf_counter()
            sims[s].step(a.chunk_steps)
            row[s] = n * a.chunk_steps / (time.perf_counter() - t0)
        rates.append(row)
        print(
            f"chunk {k + 1:2d}: "
            + "  ".join(f"{t} thread(s) {r:.3e}" for t, r in zip(threads, row, strict=True))
            + "  ratios "
            + " ".join(f"{r / row[0]:.3f}" for r in row[1:]),
            flush=True,
        )
    print(
        f"N = {n}, {a.chunks} chunks of {a.chunk_steps} steps per thread count, "
        f"sort_every {a.sort_every}:"
    )
    for s, t in enumerate(threads):
        line = f"  {t} thread(s): median {statistics.median(r[s] for r in rates):.3e} p-steps/s"
        if s > 0:
            ratios = [r[s] / r[0] for r in rates]
            q = statistics.quantiles(ratios, n=4)
            line += (
                f"; {t}/{threads[0]} within chunks: median {statistics.median(ratios):.3f} "
                f"(quartiles {q[0]:.3f}, {q[2]:.3f})"
            )
        print(line)
    for sim, t in zip(sims, threads, strict=True):
        engine = sim._engine
        print(
            f"  {t} thread(s): steps on one thread / on the full team: "
            f"{engine.steps_single_thread} / {engine.steps_full_team}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
