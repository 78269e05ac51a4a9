"""tumbler against LIGGGHTS and LAMMPS on the paper's drum, on this machine, in one go.

1. Installs the peers if missing (Debian packages ``liggghts`` and ``lammps``; needs root).
2. Throughput: the same settled, rotating bed (the cached stiff bed of benchmarks/drum_beds.py,
   written as a LAMMPS data file) in the three codes at k_n = 6e4 N/m, dt = 1e-6 s, 15 rpm:
   ``--warmup`` untimed steps, then ``--repeats`` x ``--steps`` timed steps; median
   particle-steps per second with 1 core (1 thread / 1 MPI rank) and 2 cores (2 threads /
   2 MPI ranks with ``processors 1 1 2``, the domain split along the periodic axis).
3. Physics cross-check against LAMMPS (``linear_nohistory`` between beads, static-friction
   wall, no rolling resistance in either code: tumbler's rolling_r0 = 0) at a softer
   k_n = 600 N/m and dt = 1e-5 s, both from the same bed: one revolution (4 s), dynamic angle of
   repose averaged over its second half and flowing-layer depth at its end (frames of the last
   0.5 s stacked), analysed for both codes with tumbler.analysis.free_surface / flowing_layer;
   1 thread and 1 rank by default (--crosscheck-cores 2 for 2).
   Pass: within 1.5 degrees and one small-bead diameter (2 mm).

Prints the tables and ratios; writes JSON (default benchmarks/results/peers.json).

    PYTHONPATH=python python benchmarks/peers/run_peers.py                # everything, ~15 min
    PYTHONPATH=python python benchmarks/peers/run_peers.py --no-crosscheck --steps 5000
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
BENCH = HERE.parent
sys.path.insert(0, str(BENCH))
sys.path.insert(0, str(HERE))

import decks  # noqa: E402
import drum_beds  # noqa: E402

import tumbler  # noqa: E402
from tumbler.analysis import flowing_layer, free_surface  # noqa: E402

OMEGA = drum_beds.RPM * 2.0 * math.pi / 60.0
PARAMS = {
    "r_small": drum_beds.R_SMALL,
    "r_large": drum_beds.R_LARGE,
    "density": drum_beds.DENSITY,
    "e_pp": 0.831,
    "e_pw": 0.97,
    "mu": 0.19,
    "mu_w": 0.6,
}
CROSS_KN, CROSS_DT = 600.0, 1e-5
REVOLUTION = 60.0 / drum_beds.RPM  # [s]
FRAME_EVERY = 0.1  # [s]


def ensure_peers() -> None:
    if shutil.which("lmp") and shutil.which("liggghts"):
        return
    print("# installing the peers: apt-get install -y liggghts lammps", flush=True)
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    subprocess.run(["apt-get", "update"], check=True, env=env)
    subprocess.run(["apt-get", "install", "-y", "liggghts", "lammps"], check=True, env=env)


def _launch(exe: str, deck: Path, ranks: int, workdir: Path, log: Path) -> str:
    # LIGGGHTS crashes with "-screen none" (it prints to the screen while reading meshes)
    screen = log.with_name(log.name.replace("log.", "screen.", 1))
    cmd = [exe, "-in", deck.name, "-log", log.name, "-echo", "none", "-screen", screen.name]
    if ranks > 1:
        cmd = ["mpirun", "--allow-run-as-root", "--bind-to", "none", "-np", str(ranks), *cmd]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, env=env, check=False)
    text = log.read_text() if log.exists() else ""
    if proc.returncode != 0 or "ERROR" in text:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{text[-3000:]}\n{proc.stderr[-2000:]}")
    return text


def peer_throughput(code: str, ranks: int, args, workdir: Path, n: int, length: float) -> dict:
    runs = [args.warmup] + [args.steps] * args.repeats
    kw = dict(
        k_n=drum_beds.K_N_PAPER,
        dt=drum_beds.DT_PAPER,
        omega=OMEGA,
        runs=runs,
        skin=args.peer_skin,
        **PARAMS,
    )
    procs = (1, 1, ranks)
    if code == "lammps":
        text = decks.lammps_deck(
            "bed_lammps.data", drum_radius=0.5 * drum_beds.DIAMETER, processors=procs, **kw
        )
        exe = "lmp"
    else:
        text = decks.liggghts_deck("bed_liggghts.data", "drum.stl", processors=procs, **kw)
        exe = "liggghts"
    deck = workdir / f"in.{code}.{ranks}"
    deck.write_text(text)
    log = _launch(exe, deck, ranks, workdir, workdir / f"log.{code}.{ranks}")
    loops = decks.loop_times(log)
    if len(loops) != len(runs):
        raise RuntimeError(f"{code}: expected {len(runs)} runs in the log, found {len(loops)}")
    timed = loops[1:]
    atoms = [a for *_, a in timed]
    rates = [a * s / t for t, _, s, a in timed]
    return {
        "code": code,
        "ranks": ranks,
        "n_particles": n,
        "atoms_at_end": atoms[-1],
        "steps": args.steps,
        "repeats": args.repeats,
        "rates": rates,
        "median_rate": statistics.median(rates),
        "loadavg_after": os.getloadavg(),
    }


def ours_throughput(threads: int, args) -> dict:
    cmd = [
        sys.executable,
        str(BENCH / "drum_throughput.py"),
        "--_case",
        f"{args.size}:{threads}",
        "--steps",
        str(args.steps),
        "--repeats",
        str(args.repeats),
        "--warmup",
        str(args.warmup),
        "--sort-every",
        str(args.sort_every),
    ]
    env = dict(os.environ)
    if args.omp_wait_policy != "inherit":
        env["OMP_WAIT_POLICY"] = args.omp_wait_policy
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env)
    if proc.returncode != 0:
        raise RuntimeError(f"tumbler case failed:\n{proc.stdout}\n{proc.stderr}")
    r = json.loads(proc.stdout.strip().splitlines()[-1])
    r["code"] = "tumbler"
    return r


# ----------------------------------------------------------------------------- cross-check
def analyse(frames: list[tuple[float, np.ndarray, np.ndarray, np.ndarray]]) -> dict:
    """Angle over the second half of the revolution, depth from the frames of its last 0.5 s.

    frames: (time [s], positions (N, 3), velocities (N, 3), radii (N,))."""
    radius = 0.5 * drum_beds.DIAMETER
    t_end = max(t for t, *_ in frames)
    angles = [
        abs(free_surface(x, r, radius).angle_deg)
        for t, x, _, r in frames
        if t >= 0.5 * t_end - 1e-9
    ]
    late = [(x, v, r) for t, x, v, r in frames if t >= t_end - min(0.5, 0.5 * t_end) - 1e-9]
    xs = np.concatenate([f[0] for f in late])
    vs = np.concatenate([f[1] for f in late])
    rs = np.concatenate([f[2] for f in late])
    # the paper's criterion (zero of the downhill velocity): "auto" would switch to "rigid"
    # whenever the fitted surface lies a hair above the axis, as it may at 50 % fill
    layer = flowing_layer(xs, vs, rs, radius, OMEGA, method="zero")
    depths = [flowing_layer(x, v, r, radius, OMEGA, method="zero").depth for x, v, r in late]
    return {
        "angle_deg_mean": float(np.mean(angles)),
        "angle_deg_std": float(np.std(angles)),
        "angle_frames": len(angles),
        "layer_depth_m": float(layer.depth),
        "layer_depth_frames_mean_m": float(np.mean(depths)),
        "layer_depth_frames_std_m": float(np.std(depths)),
        "layer_mean_velocity": float(layer.mean_velocity),
        "layer_method": layer.method,
        "profile_depth_m": [float(x) for x in layer.profile_depth],
        "profile_velocity_m_s": [
            None if not np.isfinite(x) else float(x) for x in layer.profile_velocity
        ],
        "depth_frames": len(late),
        "t_end": t_end,
    }


def cross_check(bed: drum_beds.Bed, workdir: Path, cores: int, duration: float) -> dict:
    every = int(round(FRAME_EVERY / CROSS_DT))
    total = int(round(duration / CROSS_DT))
    # ours
    t0 = time.perf_counter()
    sim = drum_beds.make_simulation(bed, CROSS_KN, CROSS_DT, cores, rolling_r0=0.0)
    zero = np.zeros((sim.n_particles, 3))
    sim._engine.set_wall_springs(zero, zero, zero)  # LAMMPS cannot import them: start both at 0
    frames = [(0.0, np.array(sim.positions), np.array(sim.velocities), np.array(sim.radii))]
    done = 0
    while done < total:
        sim.step(every)
        done += every
        frames.append(
            (done * CROSS_DT, np.array(sim.positions), np.array(sim.velocities), sim.radii.copy())
        )
    ours = analyse(frames)
    ours["wall_s"] = time.perf_counter() - t0
    # LAMMPS
    t0 = time.perf_counter()
    deck = workdir / "in.crosscheck"
    deck.write_text(
        decks.lammps_deck(
            "bed_lammps.data",
            k_n=CROSS_KN,
            dt=CROSS_DT,
            omega=OMEGA,
            drum_radius=0.5 * drum_beds.DIAMETER,
            runs=[total],
            processors=(1, 1, cores),
            dump=("crosscheck.dump", every),
            **PARAMS,
        )
    )
    dump = workdir / "crosscheck.dump"
    dump.unlink(missing_ok=True)
    _launch("lmp", deck, cores, workdir, workdir / "log.crosscheck")
    lf = decks.read_dump(dump)
    theirs = analyse([(f["step"] * CROSS_DT, f["x"], f["v"], f["radius"]) for f in lf])
    theirs["wall_s"] = time.perf_counter() - t0
    d_angle = ours["angle_deg_mean"] - theirs["angle_deg_mean"]
    d_depth = ours["layer_depth_m"] - theirs["layer_depth_m"]
    return {
        "k_n": CROSS_KN,
        "dt": CROSS_DT,
        "cores": cores,
        "duration_s": total * CROSS_DT,
        "rolling_r0": 0.0,
        "tumbler": ours,
        "lammps": theirs,
        "delta_angle_deg": d_angle,
        "delta_depth_m": d_depth,
        "angle_ok": abs(d_angle) <= 1.5,
        "depth_ok": abs(d_depth) <= 2.0 * drum_beds.R_SMALL,
    }


# ----------------------------------------------------------------------------- main
def pooled_medians(results: list[dict]) -> dict[tuple[str, int], float]:
    """Median particle-steps per second of each (code, cores) over all its runs."""
    pooled: dict[tuple[str, int], list[float]] = {}
    for r in results:
        pooled.setdefault((r["code"], r["cores"]), []).extend(r["rates"])
    return {key: statistics.median(rates) for key, rates in pooled.items()}


def throughput_ratios(results: list[dict], codes: list[str]) -> dict[str, float]:
    """tumbler against each peer and the fastest one, per core count, and 2 threads / 1."""
    table = pooled_medians(results)
    ratios: dict[str, float] = {}
    if "tumbler" not in codes:
        return ratios
    for cores in (1, 2):
        ours = table[("tumbler", cores)]
        for code in codes:
            if code != "tumbler":
                ratios[f"tumbler/{code} {cores} core(s)"] = ours / table[(code, cores)]
        peers = [table[(c, cores)] for c in codes if c != "tumbler"]
        if peers:
            ratios[f"tumbler/fastest peer {cores} core(s)"] = ours / max(peers)
    ratios["tumbler 2 threads / 1 thread"] = table[("tumbler", 2)] / table[("tumbler", 1)]
    return ratios


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--size", default="4.4k", choices=list(drum_beds.SIZES))
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument(
        "--rounds",
        type=int,
        default=1,
        help="run every code and core count this many times in turn (each with --repeats runs),\n"
        "so that a drift of the machine's speed affects all codes alike; the table pools\n"
        "the runs of all rounds, and each round's ratios are printed too",
    )
    p.add_argument("--warmup", type=int, default=2000)
    p.add_argument(
        "--omp-wait-policy",
        default="inherit",
        choices=["inherit", "active", "passive"],
        help="OMP_WAIT_POLICY of tumbler's throughput runs (default: inherit)",
    )
    p.add_argument("--crosscheck-cores", type=int, default=1, choices=[1, 2])
    p.add_argument(
        "--sort-every",
        type=int,
        default=1000,
        help="tumbler's spatial reordering interval in steps for the throughput runs (0: never;\n"
        "1000 is what the presets use)",
    )
    p.add_argument(
        "--peer-skin",
        type=float,
        default=3e-4,
        help="the peers' neighbour skin in the throughput runs [m] (`neighbor SKIN bin`;\n"
        "default 3e-4; a scan of 1.5e-4 to 4.5e-4 is in benchmarks/peers/README.md)",
    )
    p.add_argument("--no-throughput", action="store_true")
    p.add_argument("--no-crosscheck", action="store_true")
    p.add_argument(
        "--crosscheck-duration",
        type=float,
        default=REVOLUTION,
        help="simulated time of the cross-check [s] (default: one revolution, 4 s)",
    )
    p.add_argument("--codes", default="tumbler,lammps,liggghts")
    p.add_argument("--workdir", type=Path, default=drum_beds.CACHE / "peers")
    p.add_argument("--json", type=Path, default=BENCH / "results" / "peers.json")
    args = p.parse_args(argv)
    t_start = time.perf_counter()
    ensure_peers()
    work = args.workdir
    work.mkdir(parents=True, exist_ok=True)
    bed = drum_beds.stiff_bed(args.size)
    radius = 0.5 * drum_beds.DIAMETER
    state = (bed.positions, bed.radii, bed.species, bed.density)
    vel = (bed.velocities, bed.angular_velocities)
    decks.write_data(work / "bed_lammps.data", *state, *vel, radius, bed.length, n_types=2)
    decks.write_data(work / "bed_liggghts.data", *state, *vel, radius, bed.length, n_types=3)
    decks.write_cylinder_stl(work / "drum.stl", radius, bed.length)
    codes = [c.strip() for c in args.codes.split(",")]
    print(
        f"# bed {args.size}: {bed.n} beads, L = {100 * bed.length:.1f} cm (prepared at soft "
        f"k_n = {drum_beds.K_N_SOFT} N/m, ramped to 6e4 N/m; timed at k_n = 6e4 N/m, dt = 1e-6 s "
        f"after {args.warmup} untimed steps); {args.repeats} x {args.steps} timed steps per run",
        flush=True,
    )
    out: dict = {
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "size": args.size,
        "n_particles": bed.n,
        "settings": vars(args) | {"workdir": str(args.workdir), "json": str(args.json)},
        "tumbler_version": tumbler.__version__,
    }
    if not args.no_throughput:
        results = []
        for round_ in range(args.rounds):
            for cores in (1, 2):
                for code in codes:
                    if code == "tumbler":
                        r = ours_throughput(cores, args)
                    else:
                        r = peer_throughput(code, cores, args, work, bed.n, bed.length)
                    r["cores"] = cores
                    r["round"] = round_
                    results.append(r)
                    rates = ", ".join(f"{x:.3g}" for x in r["rates"])
                    print(
                        f"# round {round_ + 1}/{args.rounds} {code:8s} {cores} core(s): median "
                        f"{r['median_rate']:.3g} p-steps/s ({rates})",
                        flush=True,
                    )
        out["throughput"] = results
        if args.rounds > 1:
            out["round_ratios"] = [
                throughput_ratios([r for r in results if r["round"] == k], codes)
                for k in range(args.rounds)
            ]
            for k, ratios in enumerate(out["round_ratios"]):
                print(f"# round {k + 1}: " + ", ".join(f"{n} {v:.2f}" for n, v in ratios.items()))
        print(f"\n{'code':10s} {'1 core':>10s} {'2 cores':>10s}   (median particle-steps/s)")
        table = pooled_medians(results)
        for code in codes:
            a, b = table.get((code, 1), float("nan")), table.get((code, 2), float("nan"))
            print(f"{code:10s} {a:10.3g} {b:10.3g}")
        ratios = throughput_ratios(results, codes)
        for k, v in ratios.items():
            print(f"ratio {k}: {v:.2f}")
        out["ratios"] = ratios
    if not args.no_crosscheck:
        print(
            f"\n# cross-check vs LAMMPS: k_n = {CROSS_KN} N/m, dt = {CROSS_DT} s, rolling_r0 = 0, "
            f"{args.crosscheck_duration} s ({args.crosscheck_duration / REVOLUTION:.2f} "
            f"revolutions), {args.crosscheck_cores} thread(s) / rank(s)",
            flush=True,
        )
        slab = drum_beds.prepare_slab()
        cc = cross_check(slab, work, args.crosscheck_cores, args.crosscheck_duration)
        out["crosscheck"] = cc
        for code in ("tumbler", "lammps"):
            c = cc[code]
            print(
                f"{code:8s}: angle {c['angle_deg_mean']:.2f} +- {c['angle_deg_std']:.2f} deg "
                f"({c['angle_frames']} frames, second half); flowing-layer depth "
                f"{1e3 * c['layer_depth_m']:.2f} mm ({c['depth_frames']} last frames stacked; per "
                "frame "
                f"{1e3 * c['layer_depth_frames_mean_m']:.2f} +- "
                f"{1e3 * c['layer_depth_frames_std_m']:.2f} mm); <v> "
                f"{100 * c['layer_mean_velocity']:.1f} cm/s; {c['wall_s']:.0f} s wall"
            )
        print(
            f"difference (tumbler - LAMMPS): angle {cc['delta_angle_deg']:+.2f} deg "
            f"({'OK' if cc['angle_ok'] else 'FAIL'}, limit 1.5), depth "
            f"{1e3 * cc['delta_depth_m']:+.2f} mm ({'OK' if cc['depth_ok'] else 'FAIL'}, "
            "limit 2 mm)"
        )
    out["total_wall_s"] = time.perf_counter() - t_start
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=2))
    print(f"wrote {args.json} ({out['total_wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
