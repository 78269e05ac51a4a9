"""Throughput of the tumbler engine on the paper's drum: particle-steps per second.

The paper's drum (D = 7 cm, 50 % fill, radii 1.0 / 1.5 mm, 50 % small-bead volume fraction,
k_n = 6e4 N/m, dt = 1e-6 s, 15 rpm, the paper's contact preset incl. rolling resistance
r0 = 2.5e-5 m), filled, settled and rotating, timed over ``--steps`` steps (default 20000),
``--repeats`` times in a row (default 3; the median is reported), for N = 4.4k (L = 2.5 cm) and
longer drums of 17k, 70k and 280k beads, with 1 and 2 engine threads.

Preparation (see benchmarks/drum_beds.py): the 2.5 cm slab is prepared ONCE at a soft
k_n = 600 N/m (dt = 1e-5 s: filled, settled, rotated 1 s), then ramped to k_n = 6e4 N/m,
dt = 1e-6 s and rotated 10000 steps there; both states are cached under benchmarks/cache/. The
longer drums replicate the stiff slab along the periodic axis. Each case runs ``--warmup``
untimed steps (default 2000) at k_n = 6e4 N/m, dt = 1e-6 s before the timed part.

Each case runs in its own subprocess, so that its peak memory can be measured (VmHWM of the
process, reset after the imports and the bed are loaded). The time per step is split into phases
(``sim._engine.phase_times()``) and, where the engine has them, each worker's busy times
(``worker_busy()``; the guard lets the script time older engines too, e.g. an old commit built
in a git worktree beside the current one).

Examples:
    PYTHONPATH=python python benchmarks/drum_throughput.py                  # 4.4k, 17k, 70k
    PYTHONPATH=python python benchmarks/drum_throughput.py --sizes 280k --repeats 1
    PYTHONPATH=python python benchmarks/drum_throughput.py --sizes tiny --steps 200 --repeats 2
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import drum_beds  # noqa: E402

#: The entries of ``worker_busy()`` that are the worker's extent; the others are busy seconds by
#: phase (their names depend on the engine's version).
EXTENT_KEYS = ("first", "last", "list_pairs")

#: The paper's q(t) run (issue 5): 4420 beads, 35 s of drum time at dt ~ 1.2e-6 s.
PAPER_RUN_N = 4420
PAPER_RUN_TIME = 35.0
PAPER_RUN_DT = 1.2e-6
PAPER_RUN_PSTEPS = PAPER_RUN_N * PAPER_RUN_TIME / PAPER_RUN_DT

#: A few hundred beads in a 3 cm x 1 cm drum: for smoke tests only (not the paper's drum).
TINY = {"diameter": 0.03, "length": 0.01, "settle_max": 0.06, "rotate": 0.02}
DEFAULT_SIZES = "4.4k,17k,70k"


# ----------------------------------------------------------------------------- memory
def _status_kb(key: str) -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    return -1


def _reset_peak_rss() -> bool:
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _engine_bytes(sim, threads: int, pairs: int) -> dict:
    """An ESTIMATE of the bytes of the engine's main arrays, from what cpp/engine/engine.h,
    cpp/core/particle_state.h and cpp/neighbor/*.h held when this was written: the particle
    state (sizes of the numpy views plus inverse mass, inverse inertia and id, 24 B), the wall
    springs incl. the unused end-wall ones, the packed (x, y, z, R) rows of the pair sweep, the
    Verlet list (int32 partner and row and two doubles of pair coefficients per pair, row
    offsets, positions at the last build) and the cell list (two int32 per particle), and the
    per-thread (N, 3) force and torque buffers with more than one thread. The measured peak RSS
    growth is the number to trust. (Results written before 2026-12-16 left out the packed rows
    and the pair rows: 32 B per particle and 4 B per pair; results written before the night of
    2026-12-16 count the gamma_s table, since removed: 8 B per pair.)"""
    e = sim._engine
    n = sim.n_particles
    views = [
        e.positions,
        e.velocities,
        e.angular_velocities,
        e.forces,
        e.torques,
        e.radii,
        e.masses,
        e.species,
        e.images,
        e.wall_springs,
    ]
    state = sum(int(v.nbytes) for v in views) + 3 * 8 * n  # + inv_mass, inv_inertia, id
    state += 2 * 3 * 8 * n  # end-wall springs (allocated, unused on a periodic axis)
    state += 4 * 8 * n  # packed (x, y, z, R) rows for the pair sweep
    verlet = pairs * (2 * 4 + 2 * 8) + 4 * (n + 1) + 3 * 8 * n
    cells = 2 * 4 * n
    workers = (threads * 6 * 8 * n) if threads > 1 else 0
    return {"state": state, "verlet": verlet, "cells": cells, "worker_buffers": workers}


# ----------------------------------------------------------------------------- one case
def _bed_for(size: str, cache: Path):
    if size == "tiny":
        return drum_beds.prepare_stiff_slab(
            cache / "tiny_stiff.npz",
            cache / "tiny_soft.npz",
            relax_steps=200,
            ramp_increments=24,
            ramp_steps=100,
            verbose=False,
            **TINY,
        )
    slab = drum_beds.prepare_stiff_slab(cache / "slab_stiff.npz", cache / "slab_soft.npz")
    return drum_beds.replicate(slab, drum_beds.SIZES[size])


def run_case(
    size: str, threads: int, steps: int, repeats: int, warmup: int, cache: Path, sort_every: int = 0
) -> dict:
    """Time one (size, threads) case in this process; returns a JSON-able dict."""
    gc.collect()
    rss0 = _status_kb("VmRSS")
    bed = _bed_for(size, cache)
    sim = drum_beds.make_simulation(
        bed, drum_beds.K_N_PAPER, drum_beds.DT_PAPER, threads, sort_every=sort_every
    )
    n = sim.n_particles
    length, note = bed.length, bed.note
    del bed
    gc.collect()
    peak_reset = _reset_peak_rss()
    t0 = time.perf_counter()
    sim.step(warmup)
    warmup_wall = time.perf_counter() - t0
    engine = sim._engine
    has_busy = hasattr(engine, "worker_busy")
    if has_busy:
        engine.reset_phase_times()  # busy times and team accounting count from here
    rates, walls, builds, phases = [], [], [], []
    for _ in range(repeats):
        b0 = sim._engine.neighbor_builds
        p0 = engine.phase_times()
        t0 = time.perf_counter()
        sim.step(steps)
        wall = time.perf_counter() - t0
        walls.append(wall)
        rates.append(n * steps / wall)
        builds.append(sim._engine.neighbor_builds - b0)
        p1 = engine.phase_times()
        # seconds per step by phase; the engine's step counter is not a time
        d = {k: (p1[k] - p0[k]) / steps for k in p1 if k != "steps"}
        d["other"] = wall / steps - sum(d.values())  # Python call, gaps between phases
        phases.append(d)
    hwm = _status_kb("VmHWM")
    timed = steps * repeats
    busy = (
        [
            {k: (v if k in EXTENT_KEYS else v / timed) for k, v in d.items()}
            for d in engine.worker_busy()
        ]
        if has_busy
        else None
    )
    team = (
        {"single_thread": engine.steps_single_thread, "full_team": engine.steps_full_team}
        if has_busy
        else None
    )
    pairs = len(sim.neighbor_pairs())
    contacts = len(sim.contact_pairs())
    med = statistics.median(rates)
    phase_median = {k: statistics.median(p[k] for p in phases) for k in phases[0]}
    return {
        "size": size,
        "n_particles": n,
        "drum_length": length,
        "threads": threads,
        "steps": steps,
        "repeats": repeats,
        "warmup_steps": warmup,
        "warmup_wall_s": warmup_wall,
        "dt": sim.dt,
        "k_n": sim.contact.k_n,
        "rolling_r0": sim.contact.rolling_r0,
        "rates": rates,
        "wall_s": walls,
        "median_rate": med,
        "min_rate": min(rates),
        "max_rate": max(rates),
        "ns_per_particle_step": 1e9 / med,
        "neighbor_builds": builds,
        "steps_per_build": steps * repeats / max(1, sum(builds)),
        "verlet_pairs": pairs,
        "contacts": contacts,
        "phase_seconds_per_step": phase_median,
        # per worker: seconds per step of work in each phase, waits at barriers excluded
        "worker_busy_seconds_per_step": busy,
        # steps run on one OS thread (the engine measured it faster) and on the full team
        "team_steps": team,
        "peak_rss_bytes_per_particle": (hwm - rss0) * 1024 / n if peak_reset else None,
        "engine_bytes_per_particle": {
            k: v / n for k, v in _engine_bytes(sim, threads, pairs).items()
        },
        "loadavg_after": os.getloadavg(),
        "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY", "(unset: libgomp default)"),
        "bed": note,
    }


# ----------------------------------------------------------------------------- driver
def _machine() -> dict:
    info = {"platform": platform.platform(), "python": sys.version.split()[0]}
    info["nproc"] = os.cpu_count()
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
        for line in out.splitlines():
            if line.startswith(("Model name", "L2 cache", "L3 cache", "CPU(s)")):
                k, v = line.split(":", 1)
                info[k.strip()] = v.strip()
    except OSError:
        pass
    return info


def case_env(policy: str) -> dict:
    """Environment of a case: OMP_WAIT_POLICY as asked ("inherit": leave it as it is)."""
    env = dict(os.environ)
    if policy != "inherit":
        env["OMP_WAIT_POLICY"] = policy
    return env


def _run_in_subprocess(args: argparse.Namespace, size: str, threads: int) -> dict:
    cmd = [
        sys.executable,
        str(Path(__file__).resolve()),
        "--_case",
        f"{size}:{threads}",
        "--steps",
        str(args.steps),
        "--repeats",
        str(args.repeats),
        "--warmup",
        str(args.warmup),
        "--cache-dir",
        str(args.cache_dir),
        "--sort-every",
        str(args.sort_every),
    ]
    proc = subprocess.run(
        cmd, capture_output=True, text=True, check=False, env=case_env(args.omp_wait_policy)
    )
    if proc.returncode != 0:
        raise RuntimeError(f"case {size}/{threads} failed:\n{proc.stdout}\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _fmt(x: float) -> str:
    return f"{x:.3g}"


def table(results: list[dict]) -> str:
    head = (
        f"{'N':>7} {'thr':>3} {'median p-steps/s':>16} {'min':>9} {'max':>9} "
        f"{'ns/p-step':>9} {'steps/rebuild':>13} {'peak RSS B/p':>12} {'arrays B/p':>10}"
    )
    lines = [head, "-" * len(head)]
    for r in results:
        rss = r["peak_rss_bytes_per_particle"]
        arrays = sum(r["engine_bytes_per_particle"].values())
        lines.append(
            f"{r['n_particles']:>7} {r['threads']:>3} {_fmt(r['median_rate']):>16} "
            f"{_fmt(r['min_rate']):>9} {_fmt(r['max_rate']):>9} "
            f"{r['ns_per_particle_step']:>9.1f} {r['steps_per_build']:>13.1f} "
            f"{'n/a' if rss is None else f'{rss:.0f}':>12} {arrays:>10.0f}"
        )
    return "\n".join(lines)


def summary(results: list[dict]) -> dict:
    out: dict = {"paper_qt_run_particle_steps": PAPER_RUN_PSTEPS, "projected_paper_qt_run_h": {}}
    for r in results:
        if r["size"] == "4.4k":
            out["projected_paper_qt_run_h"][str(r["threads"])] = (
                PAPER_RUN_PSTEPS / r["median_rate"] / 3600.0
            )
    by_thr: dict[int, dict[str, float]] = {}
    for r in results:
        by_thr.setdefault(r["threads"], {})[r["size"]] = r["ns_per_particle_step"]
    scaling = {}
    for thr, d in by_thr.items():
        if "4.4k" in d:
            scaling[str(thr)] = {k: v / d["4.4k"] for k, v in d.items()}
    out["cost_per_particle_step_relative_to_4.4k"] = scaling
    speedup = {}
    rates = {(r["size"], r["threads"]): r["median_rate"] for r in results}
    for (size, thr), rate in rates.items():
        if thr != 1 and (size, 1) in rates:
            speedup[f"{size}:{thr}"] = rate / rates[(size, 1)]
    out["thread_speedup"] = speedup
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--sizes", default=DEFAULT_SIZES, help="comma list of 4.4k,17k,70k,280k,tiny")
    p.add_argument("--threads", default="1,2", help="comma list of engine thread counts")
    p.add_argument("--steps", type=int, default=20000, help="timed steps per repeat")
    p.add_argument("--repeats", type=int, default=3, help="timed repeats (median reported)")
    p.add_argument("--warmup", type=int, default=2000, help="untimed steps before timing")
    p.add_argument("--json", type=Path, default=HERE / "results" / "drum_throughput.json")
    p.add_argument("--cache-dir", type=Path, default=drum_beds.CACHE)
    p.add_argument(
        "--omp-wait-policy",
        default="inherit",
        choices=["inherit", "active", "passive"],
        help="OMP_WAIT_POLICY of the cases (default: inherit the environment). On a shared\n"
        "machine 'passive' keeps idle threads from spinning while their partner waits\n"
        "for a core.",
    )
    p.add_argument(
        "--sort-every",
        type=int,
        default=0,
        help="engine's spatial reordering interval in steps (0: never, the engine default)",
    )
    p.add_argument("--_case", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.steps < 1 or args.repeats < 1 or args.warmup < 0:
        p.error("--steps and --repeats must be >= 1, --warmup >= 0")

    if args._case:
        size, thr = args._case.split(":")
        res = run_case(
            size, int(thr), args.steps, args.repeats, args.warmup, args.cache_dir, args.sort_every
        )
        print(json.dumps(res))
        return 0

    sizes = [s.strip() for s in args.sizes.split(",") if s.strip()]
    for s in sizes:
        if s != "tiny" and s not in drum_beds.SIZES:
            p.error(f"unknown size {s!r}; choose from {', '.join(drum_beds.SIZES)}, tiny")
    threads = [int(t) for t in args.threads.split(",")]
    t_start = time.perf_counter()
    # prepare (or load) the cached soft beds once, in this process
    for s in sorted(set(sizes)):
        bed = _bed_for(s, args.cache_dir)
        print(f"# bed {s}: {bed.n} beads, L = {bed.length * 100:.1f} cm", flush=True)
    print(
        f"# preparation: filled and settled at soft k_n = {drum_beds.K_N_SOFT} N/m, dt = "
        f"{drum_beds.DT_SOFT} s, k_n then ramped to 6e4 N/m; cached in {args.cache_dir}; "
        "longer drums replicate the 2.5 cm slab along z.\n"
        f"# timed: k_n = {drum_beds.K_N_PAPER} N/m, dt = {drum_beds.DT_PAPER} s, 15 rpm, "
        f"after {args.warmup} untimed steps; {args.repeats} x {args.steps} steps per case; "
        f"OMP_WAIT_POLICY {args.omp_wait_policy}, sort_every {args.sort_every}",
        flush=True,
    )
    results = []
    for s in sizes:
        for t in threads:
            r = _run_in_subprocess(args, s, t)
            results.append(r)
            print(
                f"# {s} threads={t}: median {_fmt(r['median_rate'])} p-steps/s "
                f"(runs: {', '.join(_fmt(x) for x in r['rates'])}; load average "
                f"{r['loadavg_after'][0]:.1f})",
                flush=True,
            )
    print()
    print(table(results))
    print("\ntime per step by phase [us] (each phase: median of the runs; busy: mean of the runs):")
    for r in results:
        parts = ", ".join(f"{k} {1e6 * v:.1f}" for k, v in r["phase_seconds_per_step"].items())
        print(f"  N={r['n_particles']} threads={r['threads']}: {parts}")
        for t, d in enumerate(r.get("worker_busy_seconds_per_step") or []):
            if r["threads"] > 1:
                work = ", ".join(f"{k} {1e6 * v:.1f}" for k, v in d.items() if k not in EXTENT_KEYS)
                extent = (
                    f"; particles {d['last'] - d['first']}, list pairs {d['list_pairs']}"
                    if "list_pairs" in d
                    else ""
                )
                print(f"      worker {t} busy (no waits, mean) [us/step]: {work}{extent}")
        team = r.get("team_steps")
        if team and r["threads"] > 1:
            total = team["single_thread"] + team["full_team"]
            print(
                f"      steps on the full team: {team['full_team']} of {total} (the rest ran "
                "on one thread, measured faster at the time)"
            )
    summ = summary(results)
    for thr, hours in summ["projected_paper_qt_run_h"].items():
        print(
            f"projected paper q(t) run ({PAPER_RUN_N} beads, {PAPER_RUN_TIME} s at dt = "
            f"{PAPER_RUN_DT} s, {PAPER_RUN_PSTEPS:.3g} p-steps), {thr} thread(s): {hours:.2f} h"
        )
    for thr, d in summ["cost_per_particle_step_relative_to_4.4k"].items():
        rel = ", ".join(f"{k} {v:.2f}" for k, v in d.items())
        print(f"cost per particle-step relative to 4.4k, {thr} thread(s): {rel}")
    for key, v in summ["thread_speedup"].items():
        print(f"thread speed-up {key} vs 1: {v:.2f}")
    print(
        "peak RSS B/p: growth of the process's peak resident memory from before the Simulation "
        "was built, per particle (includes the fixed cost of the OpenMP runtime, which dominates "
        "for tiny N); arrays B/p: an estimate of the engine's main arrays (state, Verlet list "
        "with pair coefficients, cell list, per-thread force buffers), see _engine_bytes."
    )
    doc = {
        "benchmark": "drum_throughput",
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "machine": _machine(),
        "settings": {
            "steps": args.steps,
            "repeats": args.repeats,
            "warmup": args.warmup,
            "omp_wait_policy": args.omp_wait_policy,
            "preparation": (
                f"filled, settled and rotated at soft k_n = {drum_beds.K_N_SOFT} N/m, dt = "
                f"{drum_beds.DT_SOFT} s; k_n ramped to 6e4 N/m; replicated along z for the "
                "longer drums; timed at k_n = 6e4 N/m, dt = 1e-6 s"
            ),
        },
        "results": results,
        "summary": summ,
        "total_wall_s": time.perf_counter() - t_start,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(doc, indent=2))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
