"""Quick throughput of one case, in this process: the measurement of the development loop.

Builds the paper's drum from the cached bed (benchmarks/drum_beds.py; prepared on first use),
runs 2000 untimed steps, then ``--repeats`` x ``--steps`` timed steps, and prints the median
particle-steps per second, the time per step by phase (worker 0's clock, waits included) and
each worker's busy time by phase (waits excluded), so that a change to the engine can be judged
in a minute. For the full study (sizes, thread counts, memory, JSON) use drum_throughput.py.

    PYTHONPATH=python python benchmarks/quick_rate.py --threads 2
    PYTHONPATH=python python benchmarks/quick_rate.py --size 70k --steps 3000 --skin 2e-4

``--case dosta-soft`` runs the community drum benchmark instead (Dosta et al. 2024 case 2, the
soft variant, examples/dosta2024/soft.toml: 38000 beads, Hertz-Mindlin with a pair table, a mesh
wall), after ``--warmup`` untimed steps (default 50 for it, as benchmarks/peers/dosta_cost.py):

    PYTHONPATH=python python benchmarks/quick_rate.py --case dosta-soft --steps 300 --repeats 1

``--case dosta-stiff`` runs the published case (examples/dosta2024/faceted.toml, dt 8e-7 s);
its flowing frame must come from a run of that case (``--from``).

The published bed lies at rest in the drum: in its first steps no bead moves far enough to
rebuild the neighbour list. ``--from RUN.h5 --from-time T`` starts the case instead from a
frame of a run of it (positions, velocities and spins of the flowing bed; springs unloaded),
and ``--skin`` / ``--sort-every`` then override the config's ``[engine]``:

    PYTHONPATH=python python benchmarks/quick_rate.py --case dosta-soft --from soft.h5 \
        --from-time 1.1 --warmup 100 --steps 1000 --skin 2e-4
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import drum_beds  # noqa: E402

#: The community drum benchmark's configs: the drivers' soft variant and the published case.
DOSTA = {
    case: Path(__file__).resolve().parents[1] / "examples" / "dosta2024" / toml
    for case, toml in (("dosta-soft", "soft.toml"), ("dosta-stiff", "faceted.toml"))
}


def _dosta(case: str, threads: int, skin: float | None, sort_every: int | None,
           whole_team: bool, start_from: Path | None = None,
           start_time: float | None = None):  # fmt: skip
    """A variant of the community drum benchmark (``case``, a key of DOSTA) as its config file
    builds it, with ``skin`` [m] and ``sort_every`` (None: the config's), from the published
    bed or from the frame of ``start_from`` (a run file of that variant) nearest to
    ``start_time`` [s]."""
    from tumbler.experiment import from_config
    from tumbler.presets.config import Config

    cfg = Config.from_toml(DOSTA[case])
    if whole_team:
        raise SystemExit(f"--case {case} keeps the engine's thread choice: no --whole-team")
    if skin is not None:
        cfg.engine.skin = skin
    if sort_every is not None:
        cfg.engine.sort_every = sort_every
    if start_from is None:
        return from_config(cfg.validate(), threads=threads).simulation
    return from_config(
        cfg.validate(), threads=threads, start_from=start_from, start_time=start_time,
        start_velocities=True,
    ).simulation  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--case", default="drum", choices=("drum", *DOSTA),
                   help="the paper's drum (--size) or a Dosta et al. 2024 variant")  # fmt: skip
    p.add_argument("--size", default="4.4k", choices=sorted(drum_beds.SIZES))
    p.add_argument("--warmup", type=int, default=None,
                   help="untimed steps first (default: 2000; dosta-*: 50)")  # fmt: skip
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--steps", type=int, default=10000, help="timed steps per repeat")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--skin", type=float, default=None, help="Verlet skin [m] (default: engine's)")
    p.add_argument(
        "--sort-every",
        type=int,
        default=None,
        help="steps between spatial sorts (default 1000; dosta-*: the config's)",
    )
    p.add_argument(
        "--from",
        dest="start_from",
        type=Path,
        default=None,
        help="dosta-*: start from a frame of this run file of that variant",
    )
    p.add_argument(
        "--from-time",
        type=float,
        default=None,
        help="with --from: the frame nearest to this time [s] (default: the last)",
    )
    p.add_argument("--whole-team", action="store_true",
                   help="never fall back to one thread (adaptive_threads=False)")  # fmt: skip
    a = p.parse_args(argv)
    if a.case in DOSTA:
        sim = _dosta(a.case, a.threads, a.skin, a.sort_every, a.whole_team, a.start_from,
                     a.from_time)  # fmt: skip
        warmup = 50 if a.warmup is None else a.warmup
    else:
        if a.start_from is not None:
            p.error("--from is for the --case dosta-* variants")
        slab = drum_beds.prepare_stiff_slab(
            drum_beds.CACHE / "slab_stiff.npz", drum_beds.CACHE / "slab_soft.npz"
        )
        bed = drum_beds.replicate(slab, drum_beds.SIZES[a.size])
        sim = drum_beds.make_simulation(
            bed, drum_beds.K_N_PAPER, drum_beds.DT_PAPER, a.threads,
            sort_every=1000 if a.sort_every is None else a.sort_every,
            skin=a.skin, adaptive_threads=not a.whole_team,
        )  # fmt: skip
        warmup = 2000 if a.warmup is None else a.warmup
    n = sim.n_particles
    sim.step(warmup)
    engine = sim._engine
    engine.reset_phase_times()
    builds = engine.neighbor_builds
    rates, cpu = [], []
    for _ in range(a.repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        sim.step(a.steps)
        rates.append(n * a.steps / (time.perf_counter() - t0))
        cpu.append((time.process_time() - c0) / a.steps)  # this process's CPU s per step
    total = a.steps * a.repeats
    us = 1e6 / total
    phases = engine.phase_times()
    print(
        f"N = {n}, threads = {a.threads}, skin = {sim.skin * 1e3:.3f} mm: median "
        f"{statistics.median(rates):.3e} p-steps/s (runs {', '.join(f'{r:.3e}' for r in rates)}); "
        f"CPU time per step {1e3 * statistics.median(cpu):.3f} ms (all threads; median)"
    )
    print(
        "  per step [us]: "
        + ", ".join(f"{k} {v * us:.1f}" for k, v in phases.items() if k != "steps")
        + f"; steps per list build {total / max(1, engine.neighbor_builds - builds):.0f}; "
        f"{len(sim.neighbor_pairs())} list pairs"
    )
    for t, busy in enumerate(engine.worker_busy()):
        phase_names = ("first_kick", "pairs", "walls", "integration")
        print(
            f"  worker {t} busy [us/step]: "
            + ", ".join(f"{k} {busy[k] * us:.1f}" for k in phase_names)
            + f"; particles {busy['last'] - busy['first']}, list pairs {busy['list_pairs']}"
        )
    print(
        f"  steps on one thread / on the full team: {engine.steps_single_thread} / "
        f"{engine.steps_full_team}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
