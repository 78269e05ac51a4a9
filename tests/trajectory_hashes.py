"""Fingerprints of short paper-preset and quick-preset trajectories, to show that a refactor
changes no trajectory bitwise.

    python tests/trajectory_hashes.py            # print the fingerprints of this build
    python tests/trajectory_hashes.py --record   # store them in tests/data/trajectory_hashes.json
    python tests/trajectory_hashes.py --record quick_hertz_1thread   # store one case only

Each case builds its preset with ``tumbler.from_config`` (the fill), settles it for a fixed
number of checks (so the settling loop is covered too), then rotates the drum for a fixed number
of steps that cross spatial sorts and Verlet rebuilds. The fingerprint is the SHA-256 of the
raw bytes of every state array in particle-id order, and of the tangential springs between
beads (a law with pair history: Hertz-Mindlin) in the order of their pairs' ids.
``test_trajectory_hashes.py`` compares a fresh run with the stored values.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parent / "data" / "trajectory_hashes.json"
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

#: (preset, threads, settle time [s], rotation steps); "quick_hertz": the quick preset with
#: Hertz-Mindlin (a soft solid, Y = 1e7 Pa, as in tests/validation/test_hertz_mindlin.py), so
#: that the second law, its pair springs and their carry-over across rebuilds and sorts have a
#: fingerprint too. "lifters": examples/lifters_quick.toml, a mesh wall (four lifter bars seen
#: across the periodic boundary) whose history slots are fingerprinted too; "lifters_hertz" the
#: same with Hertz-Mindlin (Mindlin's spring at every mesh contact).
CASES = {
    "paper_1thread": ("paper", 1, 0.004, 3000),
    "paper_2threads": ("paper", 2, 0.004, 3000),
    "quick_1thread": ("quick", 1, 0.02, 3000),
    "quick_2threads": ("quick", 2, 0.02, 3000),
    "quick_hertz_1thread": ("quick_hertz", 1, 0.02, 3000),
    "quick_hertz_2threads": ("quick_hertz", 2, 0.02, 3000),
    "lifters_1thread": ("lifters", 1, 0.02, 3000),
    "lifters_2threads": ("lifters", 2, 0.02, 3000),
    "lifters_hertz_1thread": ("lifters_hertz", 1, 0.02, 3000),
}


def case_config(preset: str):
    import tumbler

    if preset == "quick_hertz":
        cfg = tumbler.presets.quick()
        cfg.contact = tumbler.ContactParams.hertz_mindlin(youngs_modulus=1.0e7)
        return cfg
    if preset.startswith("lifters"):
        cfg = tumbler.presets.Config.from_toml(EXAMPLES / "lifters_quick.toml")
        if preset == "lifters_hertz":
            cfg.contact = tumbler.ContactParams.hertz_mindlin(
                youngs_modulus=1.0e7, rolling_r0=cfg.contact.rolling_r0
            )
        return cfg
    return getattr(tumbler.presets, preset)()


def pair_spring_bytes(sim) -> bytes:
    """The springs between beads keyed by their ids (i < j, as seen from i), in id order;
    empty for a law without pair history (so the linear law's fingerprints are those recorded
    before the springs were added)."""
    st = sim.state()
    ids = np.asarray(st.ids)[np.asarray(st.pair_spring_pairs)].reshape(-1, 2)
    springs = np.asarray(st.pair_springs, dtype=np.float64).reshape(-1, 3)
    swap = ids[:, 0] > ids[:, 1]
    ids = np.where(swap[:, None], ids[:, ::-1], ids)
    springs = np.where(swap[:, None], -springs, springs)
    order = np.lexsort((ids[:, 1], ids[:, 0]))
    return ids[order].astype(np.int64).tobytes() + np.ascontiguousarray(springs[order]).tobytes()


def fingerprint(name: str) -> dict:
    import tumbler

    preset, threads, settle_time, steps = CASES[name]
    cfg = case_config(preset)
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
    digest.update(pair_spring_bytes(sim))
    if sim.mesh is not None:  # its history slots (the cases recorded before meshes have none)
        for array in (sim._engine.mesh_normals, sim._engine.mesh_springs):
            digest.update(np.ascontiguousarray(np.asarray(array)[order]).tobytes())
    return {
        "sha256": digest.hexdigest(),
        "n_particles": int(sim.n_particles),
        "step": int(sim.step_count),
        "time": float(sim.time),
        "dt": float(sim.dt),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help=f"the cases (default: all): {', '.join(CASES)}")
    parser.add_argument(
        "--record", action="store_true", help=f"write them into {DATA.name} (keeping the others)"
    )
    args = parser.parse_args()
    unknown = sorted(set(args.names) - set(CASES))
    if unknown:
        parser.error(f"unknown cases {unknown}")
    results = {name: fingerprint(name) for name in args.names or CASES}
    print(json.dumps(results, indent=2))
    if args.record:
        recorded = json.loads(DATA.read_text()) if DATA.exists() else {}
        recorded.update(results)
        DATA.parent.mkdir(exist_ok=True)
        ordered = {k: recorded[k] for k in CASES if k in recorded}
        DATA.write_text(json.dumps(ordered, indent=2) + "\n")
        print(f"recorded in {DATA}")


if __name__ == "__main__":
    main()
