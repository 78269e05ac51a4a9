"""What the mesh wall costs: the community benchmark's bed (38000 beads, Dosta et al. 2024
case 2) in its smooth drum (analytic cylinder and end walls), in its faceted drum (1200
triangles of walls.txt) and in the same faceted drum with every triangle cut into 4 and 16
(4800, 19200 triangles, the same surface). The variants run in turn, `--rounds` times, in one
process, so the ratios are measured side by side; the grid keeps the cost per step near
O(N + contacts), whatever the number of triangles.

    PYTHONPATH=python python benchmarks/mesh_cost.py [--steps 200] [--rounds 3] [--threads 1]

Prints, per variant, the median seconds per step and its ratio to the smooth drum, the wall
forces' share of the step's pass (the engine's cycle counts: less sensitive to a busy machine
than the clock), and the mesh's grid (cells, entries) and contacts per bead.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from pathlib import Path

import numpy as np

import tumbler
from tumbler.setup import read_coordinates, read_mesh
from tumbler.setup.meshes import Mesh

CASE = Path(__file__).resolve().parents[1] / "examples" / "dosta2024"


def subdivided(mesh: Mesh, times: int) -> Mesh:
    """Every triangle cut into 4 (by its edges' midpoints), `times` times: the same surface."""
    t = mesh.triangles
    for _ in range(times):
        a, b, c = t[:, 0], t[:, 1], t[:, 2]
        ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
        t = np.concatenate([np.stack(x, axis=1) for x in
                            ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])  # fmt: skip
    return Mesh(t, f"{mesh.source} cut {4**times}x")


def simulation(threads: int) -> tumbler.Simulation:
    bed = read_coordinates(CASE / "PartCoordinates.txt", axis="y", up="z")
    # The container just outside the faceted drum (its corners at 0.102 m, its ends at 0.032 m).
    drum = tumbler.Drum(diameter=0.206, length=0.066, rpm=-60 * 2 / (2 * math.pi), end_walls=True)
    contact = tumbler.ContactParams.hertz_mindlin(youngs_modulus=2e6, poisson_ratio=0.2)
    sim = tumbler.Simulation(drum, contact, gravity=(0.0, -9.8, 0.0), threads=threads,
                             sort_every=1000, adaptive_threads=False)  # fmt: skip
    sim.add_particles(
        bed.positions, bed.radii, bed.species, np.where(bed.radii > 0.0015, 2000.0, 2500.0)
    )
    return sim


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    faceted = read_mesh(CASE / "walls.txt", axis="y", up="z")
    variants = {"smooth": None, "faceted 1200": faceted, "faceted 4800": subdivided(faceted, 1),
                "faceted 19200": subdivided(faceted, 2)}  # fmt: skip
    sims = {name: simulation(args.threads) for name in variants}
    for name, mesh in variants.items():
        if mesh is not None:
            sims[name]._engine.set_mesh(mesh.triangles)
        sims[name].step(10)  # lists built, grids fitted
    seconds: dict[str, list[float]] = {name: [] for name in variants}
    walls: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(args.rounds):
        for name, sim in sims.items():
            sim._engine.reset_phase_times()
            start = time.perf_counter()
            sim.step(args.steps)
            seconds[name].append((time.perf_counter() - start) / args.steps)
            # The engine's own split of its pass (cycle counts): the wall forces' share.
            busy = sim._engine.worker_busy()
            total = sum(b["pairs"] + b["walls"] + b["integration"] for b in busy)
            walls[name].append(sum(b["walls"] for b in busy) / total)
    base = statistics.median(seconds["smooth"])
    print(f"{sims['smooth'].n_particles} beads, {args.steps} steps x {args.rounds} rounds, "
          f"{args.threads} thread(s), dt = {sims['smooth'].dt:.3g} s")  # fmt: skip
    for name, sim in sims.items():
        s = statistics.median(seconds[name])
        share = statistics.median(walls[name])
        line = (
            f"{name:>14}: {s * 1e3:8.3f} ms/step  x{s / base:5.3f}  walls {share:6.1%} of the pass"
        )
        info = sim._engine.mesh_info
        if info:
            sample = range(0, sim.n_particles, 20)
            contacts = np.mean([len(sim._engine.mesh_contacts(i)) for i in sample])
            dropped = sim._engine.mesh_contacts_dropped
            line += (f"  grid {info['grid_cells']} cells, {info['grid_entries']} entries; "
                     f"{contacts:.3f} contacts/bead, dropped {dropped}")  # fmt: skip
        print(line)


if __name__ == "__main__":
    main()
