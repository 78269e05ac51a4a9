"""What the second core buys on this machine, and where the rest goes.

Runs the 4.4k paper drum (benchmarks/quick_rate.py, each case in its own process) as

1. one worker on one core (the reference),
2. two workers on one core (``OMP_THREAD_LIMIT=1``: the engine runs both workers' shares in
   turn on one thread, so the split's own work, halos included, costs what it costs without a
   second core),
3. two workers on two cores (the normal two-thread run),
4. two independent one-worker processes at once (what the two cores do with nothing shared),

and times a cache line handed back and forth between two threads pinned to cores 0 and 1 (a
small C++ program compiled with g++ on the fly). Case 3 against case 2 is the cost of sharing
the bed between two cores (lines moving between the caches); case 4 against case 1 is what
running both cores costs by itself (clock, memory).

    PYTHONPATH=python python benchmarks/second_core.py            # about half a minute
    PYTHONPATH=python python benchmarks/second_core.py --steps 2000 --repeats 1
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
QUICK_RATE = HERE / "quick_rate.py"

HANDOFF_SOURCE = r"""
#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>
#include <pthread.h>
#include <sched.h>
// One counter on its own cache line; the two threads take turns incrementing it, so every
// increment waits for the line to come over from the other core.
alignas(64) static std::atomic<long> turn{0};
static void pin(int cpu) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    pthread_setaffinity_np(pthread_self(), sizeof set, &set);
}
static void play(long parity, long rounds) {
    for (long k = parity; k < rounds; k += 2) {
        while (turn.load(std::memory_order_acquire) != k) {
        }
        turn.store(k + 1, std::memory_order_release);
    }
}
int main() {
    const long rounds = 1000000;
    for (int repeat = 0; repeat < 5; ++repeat) {
        turn.store(0);
        std::thread other([&] { pin(1); play(1, rounds); });
        pin(0);
        const auto start = std::chrono::steady_clock::now();
        play(0, rounds);
        other.join();
        const std::chrono::duration<double> s = std::chrono::steady_clock::now() - start;
        std::printf("%.1f\n", s.count() / rounds * 1e9);
    }
}
"""

RATE = re.compile(r"N = (\d+),.* median ([0-9.e+]+) p-steps/s")
BUSY = re.compile(
    r"worker (\d) busy \[us/step\]: first_kick ([0-9.]+), pairs ([0-9.]+), "
    r"walls ([0-9.]+), integration ([0-9.]+)"
)


def handoff_ns() -> list[float] | None:
    """One-way cache line handoff between cores 0 and 1 [ns], five runs; None without g++."""
    compiler = shutil.which("g++")
    if compiler is None or (os.cpu_count() or 1) < 2:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        source, program = Path(tmp) / "handoff.cc", Path(tmp) / "handoff"
        source.write_text(HANDOFF_SOURCE)
        subprocess.run([compiler, "-O2", "-pthread", str(source), "-o", str(program)], check=True)
        out = subprocess.run([str(program)], check=True, capture_output=True, text=True).stdout
    return [float(x) for x in out.split()]


def quick_rate(threads: int, steps: int, repeats: int, env: dict[str, str]) -> subprocess.Popen:
    cmd = [sys.executable, str(QUICK_RATE), "--threads", str(threads), "--steps", str(steps),
           "--repeats", str(repeats)]  # fmt: skip
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, text=True)


def finish(proc: subprocess.Popen) -> tuple[int, float, list[float]]:
    """Particles, median rate [p-steps/s] and each worker's busy time [us/step] of a run."""
    out, _ = proc.communicate()
    match = RATE.search(out)
    if proc.returncode != 0 or match is None:
        raise RuntimeError(f"quick_rate.py failed ({proc.returncode}):\n{out}")
    busy = [sum(float(x) for x in m.groups()[1:]) for m in BUSY.finditer(out)]
    return int(match.group(1)), float(match.group(2)), busy


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--steps", type=int, default=5000, help="timed steps per repeat")
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args(argv)
    env = dict(os.environ)
    one_core = dict(env, OMP_THREAD_LIMIT="1")

    # One case at a time first: the cached bed exists before two processes race to prepare it.
    n, ref_rate, ref_busy = finish(quick_rate(1, a.steps, a.repeats, env))
    _, split_rate, split_busy = finish(quick_rate(2, a.steps, a.repeats, one_core))
    _, team_rate, team_busy = finish(quick_rate(2, a.steps, a.repeats, env))
    both = [quick_rate(1, a.steps, a.repeats, env) for _ in range(2)]
    pair_rates = [finish(proc)[1] for proc in both]

    print(f"{n} particles, median p-steps/s and busy time per worker [us/step]:")
    print(f"  1 worker on 1 core:            {ref_rate:.3e}   busy {ref_busy[0]:.1f}")
    print(
        f"  2 workers on 1 core:           {split_rate:.3e}   busy "
        + " + ".join(f"{b:.1f}" for b in split_busy)
        + f" = {sum(split_busy):.1f}"
    )
    print(
        f"  2 workers on 2 cores:          {team_rate:.3e}   busy "
        + " + ".join(f"{b:.1f}" for b in team_busy)
        + f" = {sum(team_busy):.1f}"
    )
    print(
        f"  2 one-worker processes at once: {pair_rates[0]:.3e} + {pair_rates[1]:.3e} = "
        f"{sum(pair_rates):.3e}"
    )
    print(
        f"  step: {n / ref_rate * 1e6:.1f} us on 1 core, {n / team_rate * 1e6:.1f} us on 2; "
        f"2 cores / 1 core {team_rate / ref_rate:.3f}"
    )
    if split_busy and team_busy:
        extra = [t - s for t, s in zip(team_busy, split_busy, strict=True)]
        print("  busy time the second core adds per worker (2 cores - 1 core, same split): "
              + ", ".join(f"{e:+.1f} us ({e / s * 100:+.1f} %)"
                          for e, s in zip(extra, split_busy, strict=True)))  # fmt: skip
    print(
        f"  each process's rate beside another: {statistics.mean(pair_rates) / ref_rate:.3f} "
        "x its rate alone"
    )
    ns = handoff_ns()
    if ns is None:
        print("cache line handoff between cores: not measured (needs g++ and 2 CPUs)")
    else:
        print(
            f"cache line handoff core 0 <-> core 1, one way: median {statistics.median(ns):.0f} "
            f"ns (runs {', '.join(f'{x:.0f}' for x in ns)})"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
