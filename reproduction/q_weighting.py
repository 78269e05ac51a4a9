"""q weighted by shell area (tumbler's) against each shell counted once (the paper's sentence).

    python reproduction/q_weighting.py [FIGURE] [--workdir DIR] [--every K]

The paper defines q as "the sum over all positive deviations of rho_i above the mean number
density rho_0, normalized with respect to the ideally segregated case". tumbler's q weights
each shell's deviation by the shell's bed area (it counts excess beads: SPEC 3);
``OrderParameter.equal_weight_q`` counts each shell's once. For every finished case of a figure
(default: time_series_own_spin) in its work directory (the run files, not committed), this
recomputes both on every K-th frame (default 2) and prints each one's saturation fit and its
mean over the last 40 % of the run; first, the same for the paper's own Fig. 3 series as
digitised (paper_data/q_time_series.csv). Reading only: it can run beside a sweep.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from tumbler.analysis import fit_saturation
from tumbler.analysis.order_parameter import OrderParameter
from tumbler.io import Trajectory
from tumbler.recording import small_species

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from figure_data import finished_runs, no_finished_run, run_file_parser  # noqa: E402


def both_q(path: Path, every: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frame times [s], area-weighted q and equal-weight q on every ``every``-th frame."""
    with Trajectory(path) as tr:
        small = small_species(tr.species)
        times = np.asarray(tr.frame_times)[::every]
        by_area, equal = [], []
        for k in range(0, len(tr.frame_times), every):
            op = OrderParameter().compute(tr.position(k), tr.radii, tr.drum_radius, small=small)
            by_area.append(op.q)
            equal.append(op.equal_weight_q)
    return times, np.asarray(by_area), np.asarray(equal)


def describe(times: np.ndarray, q: np.ndarray) -> str:
    late = q[times >= 0.6 * times[-1]]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # an unreliable fit is printed as such below
        fit = fit_saturation(times, q)
    note = "" if not fit.problems else " (fit not reliable)"
    return (
        f"q_inf {fit.q_inf:.3f} +- {fit.q_inf_err:.3f}, t_c {fit.t_c:.2f} s{note}; "
        f"last 40 %: {late.mean():.3f} (sd {late.std():.3f})"
    )


def main(argv: list[str] | None = None) -> int:
    p = run_file_parser(__doc__.split("\n\n")[0], "time_series_own_spin")
    p.add_argument("--every", type=int, default=2, help="every K-th frame (default 2)")
    a = p.parse_args(argv)
    if a.every < 1:
        p.error("--every must be at least 1")
    runs = finished_runs(a.figure, a.workdir)
    paper = pd.read_csv(HERE / "paper_data" / "q_time_series.csv")
    for series in ("50% filled", "80% filled"):
        rows = paper[paper.series == series]
        print(f"paper, Fig. 3, {series}: {describe(rows.t_s.to_numpy(), rows.q.to_numpy())}")
    for name, path in runs:
        times, by_area, equal = both_q(path, a.every)
        print(f"{name}:")
        print(f"  by area (tumbler's q): {describe(times, by_area)}")
        print(f"  each shell once:       {describe(times, equal)}")
    return 0 if runs else no_finished_run(a.figure, a.workdir)


if __name__ == "__main__":
    raise SystemExit(main())
