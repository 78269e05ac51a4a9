"""Fingerprints of short paper-preset and quick-preset trajectories, to show that a refactor
changes no trajectory bitwise.

    python tests/trajectory_hashes.py            # print the fingerprints of this build
    python tests/trajectory_hashes.py --record   # store them in tests/data/trajectory_hashes.json

Each case builds its preset with ``tumbler.from_config`` (the fill), settles it for a fixed
number of checks (so the settling loop is covered too), then rotates the drum for a fixed number
of steps that cross spatial sorts and Verlet rebuilds. The fingerprint is the SHA-256 of the
raw bytes of every state array in particle-id order. ``test_trajectory_hashes.py`` compares a
fresh run with the stored values.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parent / "data" / "trajectory_hashes.json"

#: (preset, threads, settle time [s], rotation steps)
CASES = {
    "paper_1thread": ("paper", 1, 0.004, 3000),
    "paper_2threads": ("paper", 2, 0.004, 3000),
    "quick_1thread": ("quick", 1, 0.02, 3000),
    "quick_2threads": ("quick", 2, 0.02, 3000),
}


def fingerprint(name: str) -> dict:
    import tumbler

    preset, threads, settle_time, steps = CASES[name]
    cfg = getattr(tumbler.presets, preset)()
    experiment = tumbler.from_config(cfg, threads=threads)
    experiment.settle(max_time=settle_time, min_time=settle_time, tolerance=1e-12)
    sim = experiment.simulation
    sim.step(steps)
    order = np.argsort(sim.ids)
    digest = hashlib.sha256()
    for array in (
        sim.positions,
        sim.unwrapped_positions,
        sim.velocities,
        sim.angular_velocities,
        sim.forces,
        sim.torques,
        sim.wall_springs,
        sim.radii,
    ):
        digest.update(np.ascontiguousarray(np.asarray(array)[order], dtype=np.float64).tobytes())
    digest.update(np.asarray(sim.species)[order].astype(np.int32).tobytes())
    return {
        "sha256": digest.hexdigest(),
        "n_particles": int(sim.n_particles),
        "step": int(sim.step_count),
        "time": float(sim.time),
        "dt": float(sim.dt),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", action="store_true", help=f"write {DATA.name}")
    args = parser.parse_args()
    results = {name: fingerprint(name) for name in CASES}
    print(json.dumps(results, indent=2))
    if args.record:
        DATA.parent.mkdir(exist_ok=True)
        DATA.write_text(json.dumps(results, indent=2) + "\n")
        print(f"recorded in {DATA}")


if __name__ == "__main__":
    main()
