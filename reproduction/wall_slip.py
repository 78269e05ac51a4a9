"""Does the bed slip on the drum's wall? The wall layer's speed against the wall's, per case.

    python reproduction/wall_slip.py [FIGURE] [--workdir DIR] [--after SECONDS]

For every finished case of a figure (default: repose_own_spin) in its work directory (the run
files, which are not committed), it prints ``tumbler.analysis.wall_layer_speed_ratio`` over the
frames after ``--after`` seconds (default: one revolution): 1 for a bed that turns with the
drum, less where the beads touching the wall slide or roll on it. Reading only: it can run
beside a sweep.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

import tumbler
from tumbler.analysis import wall_layer_speed_ratio

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from figure_data import finished_runs, no_finished_run, run_file_parser  # noqa: E402


def ratio(path: Path, after: float | None) -> tuple[float, int]:
    """The wall layer's speed ratio over the frames of ``path`` after ``after`` seconds
    (None: one revolution), and the number of frames used."""
    frames = tumbler.open(path)
    times = np.asarray(frames.frame_times)
    start = 2 * math.pi / abs(frames.omega) if after is None else after
    picked = np.flatnonzero(times >= start)
    if picked.size == 0:
        raise ValueError(f"{path}: no frame after {start:g} s")
    value = wall_layer_speed_ratio(
        frames.positions[picked], frames.velocities[picked], frames.radii, frames.drum_radius,
        frames.omega,
    )  # fmt: skip
    return value, int(picked.size)


def main(argv: list[str] | None = None) -> int:
    p = run_file_parser(__doc__.split("\n\n")[0], "repose_own_spin")
    p.add_argument("--after", type=float, default=None,
                   help="frames after this time [s] (default: one revolution)")  # fmt: skip
    a = p.parse_args(argv)
    runs = finished_runs(a.figure, a.workdir)
    for name, path in runs:
        value, n = ratio(path, a.after)
        print(f"{name}: wall layer at {value:.3f} of the wall's speed ({n} frames)")
    return 0 if runs else no_finished_run(a.figure, a.workdir)


if __name__ == "__main__":
    raise SystemExit(main())
