"""The community drum benchmark's cost (Dosta et al. 2024, case 2): tumbler against LIGGGHTS on
the same bed, mesh and time step, side by side in one run, on 1 and 2 cores.

Each round runs, in turn: tumbler on 1 thread, LIGGGHTS on 1 rank, tumbler on 2 threads,
LIGGGHTS on 2 ranks, each for ``--steps`` steps of the drivers' soft variant (dt 1.6e-5 s,
examples/dosta2024/soft.toml) or, ``--variant stiff``, of the published case (dt 8e-7 s,
examples/dosta2024/faceted.toml), from the published bed (benchmarks/peers/dosta_liggghts.py).
tumbler's time is the wall time around ``Simulation.step`` after ``--warmup`` steps (lists
built); the LIGGGHTS time is its ``Loop time`` (set-up excluded). Both are turned into wall
seconds per simulated second. Prints every run, each code's median per core count, and
tumbler's speed-up over LIGGGHTS (per core: on one core, and on two).

    python benchmarks/peers/dosta_cost.py --steps 300 --rounds 3

The published bed lies at rest in the drum, so in its first steps no bead moves far enough for
either code to rebuild its neighbour list; in the flowing bed of the run that costs 10-30 % of a
step. ``--from RUN.h5 --from-time T`` starts both codes instead from one frame of a tumbler run
of the case (positions, velocities and spins of the flowing bed, in the benchmark's frame for
LIGGGHTS; the springs unloaded in both): the cost of the run as it flows. The meshes start at
their pose of t = 0 in both codes; with the drum's 100 identical plates that is the frame's own
pose where omega T is a multiple of 3.6 deg (T = 1.1 s: 0.05 deg off), which the script checks.

    python benchmarks/peers/dosta_cost.py --from soft_j0.h5 --from-time 1.1 --steps 1000

The stiff case's frame must come from a run of the stiff case (its overlaps are 50-100x smaller
than the soft bed's):

    python benchmarks/peers/dosta_cost.py --variant stiff --from stiff_j0.h5 --from-time 1.1
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
#: Each variant's tumbler config: the drivers' soft variant, and the published (stiff) case.
CONFIGS = {
    "soft": ROOT / "examples" / "dosta2024" / "soft.toml",
    "stiff": ROOT / "examples" / "dosta2024" / "faceted.toml",
}


def _peer_script(name: str):
    """A script of this folder as a module (dosta_liggghts, dosta_compare)."""
    spec = importlib.util.spec_from_file_location(name, HERE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _liggghts_driver():
    return _peer_script("dosta_liggghts")


#: The drum's plates: 100 identical ones, so its pose repeats every 3.6 deg [rad].
PLATE_PERIOD = 2.0 * math.pi / 100
#: tumbler's frame to the benchmark's, as dosta_compare reads tumbler's runs.
TO_BENCHMARK = _peer_script("dosta_compare").TO_BENCHMARK


def start_state(run: Path, time_s: float) -> dict:
    """The frame of ``run`` (a tumbler run of the case) nearest to ``time_s``: its time [s],
    and radii [m], positions [m], velocities [m/s] and spins [rad/s] in the benchmark's frame.
    ValueError if the frame lacks velocities or the drum's pose at that time is not (to 0.1
    deg) one of t = 0, or the run is not of the 38000 beads of the case."""
    import tumbler

    frames = tumbler.open(run)
    times = np.asarray(frames.frame_times)
    k = int(np.argmin(np.abs(times - time_s)))
    t = float(times[k])
    turned = abs(2.0 * t) % PLATE_PERIOD  # |omega| = 2 rad/s
    off = min(turned, PLATE_PERIOD - turned)
    if off > math.radians(0.1):
        raise ValueError(
            f"{run}: at t = {t:g} s the plates are {math.degrees(off):.2f} deg from their pose "
            "at t = 0 (at most 0.1): pick a time where 2 rad/s x t is a multiple of 3.6 deg"
        )
    if frames.n_particles != 38000:
        raise ValueError(f"{run} holds {frames.n_particles} beads, not the case's 38000")
    radii = np.asarray(frames.radii, dtype=float)
    pick = [frames.position(k), frames.velocity(k), np.asarray(frames.angular_velocities[k])]
    x, v, w = (np.asarray(a, dtype=float) @ TO_BENCHMARK.T for a in pick)
    return {"time": t, "radii": radii, "positions": x, "velocities": v, "spins": w}


def tumbler_cost(
    steps: int,
    warmup: int,
    threads: int,
    run: Path | None = None,
    time_s: float = 0.0,
    variant: str = "soft",
) -> float:
    """Wall seconds per simulated second of tumbler on ``variant`` (soft, stiff), from the
    published bed or (``run``) from the frame of a run of the case nearest to ``time_s``."""
    from tumbler.experiment import from_config
    from tumbler.presets.config import Config

    cfg = Config.from_toml(CONFIGS[variant])
    if run is None:
        sim = from_config(cfg, threads=threads).simulation
    else:
        sim = from_config(cfg, threads=threads, start_from=run, start_time=time_s,
                          start_velocities=True).simulation  # fmt: skip
    sim.step(warmup)
    start = time.perf_counter()
    sim.step(steps)
    return (time.perf_counter() - start) / (steps * sim.dt)


def short_run_argv(driver, variant: str, steps: int, out: Path, workdir: Path, *extra: str):
    """dosta_liggghts.py's arguments for ``steps`` steps of ``variant`` with one output row at
    their end, into ``out`` (its work directory ``workdir``), replacing what is there, and no
    restart files (their writes would count in the loop time); ``extra`` appended."""
    span = repr(steps * driver.VARIANTS[variant].dt)
    return [
        "--variant", variant, "--duration", span, "--output-every", span, "-o", str(out),
        "--workdir", str(workdir), "--restart-every", "0", "--force", *extra,
    ]  # fmt: skip


def liggghts_cost(
    driver, steps: int, ranks: int, work: Path, state: dict | None = None, variant: str = "soft"
) -> float:
    """Wall seconds per simulated second of LIGGGHTS (its Loop time) on ``variant`` (soft,
    stiff), from the published bed or from ``state`` (:func:`start_state`)."""
    dt = driver.VARIANTS[variant].dt
    out = work / f"l{ranks}_{time.monotonic_ns()}.csv"
    args = short_run_argv(driver, variant, steps, out, work / f"w{ranks}", "--ranks", str(ranks))
    if state is None:
        info = driver.run(driver.parse_args(args))
        return float(info["wall_s_per_simulated_s"])
    driver.run(driver.parse_args([*args, "--prepare-only"]))  # the deck, meshes and data file
    w = work / f"w{ranks}"
    types = driver.bead_types(state["radii"])
    driver.write_data(w / "particles.data", state["positions"], types, state["radii"],
                      state["velocities"], state["spins"])  # fmt: skip
    driver.ensure_liggghts()
    log = driver.launch(w / "in.dosta", ranks, w)
    loops = driver.loop_times(log)
    if not loops or loops[-1][2] != steps:
        raise RuntimeError(f"LIGGGHTS ran no loop of {steps} steps in {w}")
    return loops[-1][0] / (steps * dt)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--warmup", type=int, default=50)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument(
        "--variant",
        choices=sorted(CONFIGS),
        default="soft",
        help="the drivers' soft variant (default) or the published stiff case",
    )
    parser.add_argument(
        "--from",
        dest="start_from",
        type=Path,
        default=None,
        help="start both codes from a frame of this tumbler run of the case",
    )
    parser.add_argument(
        "--from-time",
        type=float,
        default=1.1,
        help="with --from: the frame nearest to this time [s] (default 1.1)",
    )
    args = parser.parse_args()
    driver = _liggghts_driver()
    state = None if args.start_from is None else start_state(args.start_from, args.from_time)
    where = ("the published bed" if state is None else
             f"{args.start_from}, t = {state['time']:g} s")  # fmt: skip
    dt = driver.VARIANTS[args.variant].dt
    print(f"# the {args.variant} variant (dt {dt:g} s), from {where}; {args.steps} steps after "
          f"{args.warmup} (tumbler), {args.rounds} rounds", flush=True)  # fmt: skip
    runs: dict[tuple[str, int], list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for cores in (1, 2):
                for code in ("tumbler", "LIGGGHTS"):
                    if code == "tumbler":
                        cost = tumbler_cost(args.steps, args.warmup, cores, args.start_from,
                                            args.from_time, args.variant)  # fmt: skip
                    else:
                        cost = liggghts_cost(driver, args.steps, cores, Path(tmp), state,
                                             args.variant)  # fmt: skip
                    runs.setdefault((code, cores), []).append(cost)
                    print(f"round {r + 1}: {code:8s} {cores} core(s): {cost:8.1f} s per "
                          "simulated s", flush=True)  # fmt: skip
    print(f"\nmedians over {args.rounds} rounds of {args.steps} steps ({args.variant}, "
          f"dt {dt:g} s, 38000 beads, from {where}):")  # fmt: skip
    for cores in (1, 2):
        t, lg = (statistics.median(runs[(c, cores)]) for c in ("tumbler", "LIGGGHTS"))
        print(f"  {cores} core(s): tumbler {t:8.1f}, LIGGGHTS {lg:8.1f} s per simulated s; "
              f"tumbler x{lg / t:.2f} faster")  # fmt: skip


if __name__ == "__main__":
    main()
