"""The q a random mixture of each run's beads gives: the floor of the order parameter.

    python reproduction/random_floor.py [FIGURE] [--workdir DIR] [--copies 3]

For every finished case of a figure (default: size_ratio) in its work directory (the run files,
which are not committed), it prints the q of the settled start and its random-mixture floor
(``tumbler.analysis.random_mixture_q``: the exact expected q when the species are assigned to
the beads at random), and the floor of the same start frame repeated ``--copies`` times along
the periodic axis (a drum that many times longer with the same packing: the counting noise
falls, the part of the floor that comes from the bed's geometry stays). Reading only: it can run
beside a sweep.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pandas as pd

from tumbler.analysis import OrderParameter
from tumbler.io import Trajectory
from tumbler.recording import small_species
from tumbler.sweeps import load_sweep

HERE = Path(__file__).resolve().parent


def floors(path: Path, copies: int) -> dict[str, float]:
    """q of the start frame, its random-mixture floor, and the floor of ``copies`` copies."""
    with Trajectory(path) as tr:
        positions, radii, small = tr.position(0), tr.radii, small_species(tr.species)
        length = float(tr.summary()["drum"]["length"])  # [m]
        start = OrderParameter().compute(positions, radii, tr.drum_radius, small=small)
        tiled = np.concatenate([positions + [0.0, 0.0, k * length] for k in range(copies)])
        longer = OrderParameter().compute(
            tiled, np.tile(radii, copies), tr.drum_radius, small=np.tile(small, copies)
        )
        return {"beads": len(radii), "small beads": int(small.sum()), "q(0)": start.q,
                "floor": start.random_q, f"floor x{copies}": longer.random_q}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("figure", nargs="?", default="size_ratio")
    p.add_argument("--workdir", type=Path, default=Path("/work/runs/reproduction"))
    p.add_argument("--copies", type=int, default=3)
    args = p.parse_args(argv)
    if args.copies < 1:
        p.error("--copies must be at least 1")
    spec = load_sweep(HERE / "figures" / f"{args.figure}.toml")
    rows = []
    for case in spec.cases:
        h5 = args.workdir / args.figure / f"{case.name}.h5"
        if not h5.exists():
            continue
        r_ratio = case.config.mixture.r_small / case.config.mixture.r_large
        rows.append({"case": case.name, "r/R": r_ratio, **floors(h5, args.copies)})
    if not rows:
        print(f"{args.figure}: no run files in {args.workdir / args.figure}")
        return 1
    table = pd.DataFrame(rows)
    length = spec.cases[0].config.drum.length
    print(
        f"{args.figure}: the start frame's q and its random-mixture floor; x{args.copies}: "
        f"the frame repeated to L = {1e3 * args.copies * length:.0f} mm"
    )
    with pd.option_context("display.width", 200):
        print(table.round(4).to_string(index=False))
    ratio = table["floor"] / table[f"floor x{args.copies}"]
    print(
        f"floor / floor x{args.copies}: {ratio.min():.2f}-{ratio.max():.2f} "
        f"(counting noise alone: {math.sqrt(args.copies):.2f})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
