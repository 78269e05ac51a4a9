"""How far the bed below the fitted free surface is from f pi R^2, per calibration run.

    python reproduction/calibration/bed_area.py [--workdir DIR] [CASE_PATTERN]

For each finished headline-case run (mixed start) in the work directory it prints
A_bed / (f pi R^2), with A_bed the area below the free surface fitted to a frame and f the
filling fraction q was recorded with (measured when the bed had settled), at rest (t = 0) and
averaged over the frames after 25 s; and q at those times with rho_0 over the bed (the
package's default) and with rho_0 = N_s / (f pi R^2 L) ("by f"). This is the measurement behind
the choice of q's reference in ``tumbler.analysis.order_parameter`` (docs/analysis.md).
"""

from __future__ import annotations

import argparse
import fnmatch
import math
from pathlib import Path

import numpy as np

from tumbler.analysis.order_parameter import OrderParameter
from tumbler.io import Trajectory, recorded_observers
from tumbler.recording import OrderParameter as OrderParameterObserver

STEADY_AFTER = 25.0  # [s]
EVERY = 5  # frames


def bed_ratios(path: Path) -> dict[str, float]:
    (q_obs,) = [o for o in recorded_observers(path) if isinstance(o, OrderParameterObserver)]
    f = q_obs.filling_fraction
    rows = []
    with Trajectory(path) as tr:
        small = tr.species == 0
        times = tr.frame_times
        for k in range(0, len(times), EVERY):
            x = tr.position(k)
            bed = OrderParameter(q_obs.n_shells).compute(x, tr.radii, tr.drum_radius, small=small)
            by_f = OrderParameter(q_obs.n_shells, "filling_fraction").compute(
                x, tr.radii, tr.drum_radius, f, small=small, surface=bed.surface
            )
            ratio = bed.shell_areas.sum() / (f * math.pi * tr.drum_radius**2)
            rows.append((times[k], ratio, bed.q, by_f.q))
    a = np.array(rows)
    late = a[:, 0] >= STEADY_AFTER
    return {"rest": a[0, 1], "flow": a[late, 1].mean(), "q_rest": a[0, 2],
            "q_by_f_rest": a[0, 3], "q_flow": a[late, 2].mean(),
            "q_by_f_flow": a[late, 3].mean()}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("pattern", nargs="?", default="kn*_L*mm_s*")
    p.add_argument("--workdir", type=Path, default=Path("/work/runs/calibration"))
    args = p.parse_args(argv)
    print(
        "| case | A_bed / f pi R^2 at rest | in flow (t > 25 s) | q at rest | by f "
        "| q in flow | by f |"
    )
    print("|---|---|---|---|---|---|---|")
    for h5 in sorted(args.workdir.glob("*.h5")):
        if not fnmatch.fnmatch(h5.stem, args.pattern) or h5.stem.startswith("repose"):
            continue
        with Trajectory(h5) as tr:
            if tr.status != "complete":
                continue
        r = bed_ratios(h5)
        cells = [r[k] for k in ("rest", "flow", "q_rest", "q_by_f_rest", "q_flow", "q_by_f_flow")]
        print(f"| {h5.stem} | " + " | ".join(f"{x:.3f}" for x in cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
