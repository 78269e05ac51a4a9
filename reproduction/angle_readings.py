"""Does the way the angle of repose is read explain Fig. 12's offset? Several readings per case.

    python reproduction/angle_readings.py [FIGURE] [--workdir DIR] [--only TEXT] [--stop SECONDS]
        [--csv PATH]

The paper does not say how it reads its angle of repose. For every finished case of a figure
(default: repose_length, the 1.0 mm beads in the paper's 25 mm drum) in its work directory (the
run files, which are not committed), this prints the mean angle [deg] over the steady frames
(after one revolution, as the run summary) read four ways:

- ``fit``: the run's own reading (``tumbler.analysis.free_surface``: a line through the tops of
  the highest beads, the beads within one diameter of the wall left out);
- ``to_wall``: the same line with the beads next to the wall kept (``wall_margin = 0``);
- ``middle_half``: the line refitted to the surface beads of the middle half of the chord;
- ``mass_centre``: the direction of the bed's centre of mass seen from the axis, which is
  normal to a flat surface;

and with ``--stop SECONDS`` a fifth, ``stopped``: the angle after the drum, from the run's last
checkpoint, stands still for that long (the static angle; ``stopped_speed_max`` [m/s], the
fastest bead at that moment, says whether the bed has come to rest). That part runs the engine
on one thread, about as long as SECONDS of the run did; the rest only reads.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

import tumbler
from tumbler.analysis import free_surface
from tumbler.io import load_checkpoint
from tumbler.run_summary import STEADY_AFTER_REVOLUTIONS

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from figure_data import finished_runs, no_finished_run, run_file_parser  # noqa: E402

READINGS = ("fit", "to_wall", "middle_half", "mass_centre")


def frame_readings(positions: np.ndarray, radii: np.ndarray, masses: np.ndarray,
                   drum_radius: float) -> dict[str, float]:  # fmt: skip
    """The four readings [deg] of one frame (positions (N, 3) [m])."""
    surface = free_surface(positions, radii, drum_radius)
    out = {
        "fit": surface.angle_deg,
        "to_wall": free_surface(positions, radii, drum_radius, wall_margin=0.0).angle_deg,
    }
    # The surface beads' tops in the frame of the fitted line: u along it, w along its normal.
    a = surface.angle
    picks = surface.surface_indices
    xy = positions[picks, :2]
    u = xy @ np.array([math.cos(a), math.sin(a)])
    w = xy @ np.array([-math.sin(a), math.cos(a)]) + radii[picks]
    centre, half_chord = 0.5 * (u.max() + u.min()), 0.5 * (u.max() - u.min())
    middle = np.abs(u - centre) <= 0.5 * half_chord
    if middle.sum() >= 3:
        out["middle_half"] = math.degrees(a + math.atan(np.polyfit(u[middle], w[middle], 1)[0]))
    else:
        out["middle_half"] = math.nan
    # A flat surface at angle a has its bed at -n, n = (-sin a, cos a): the centre of mass
    # lies along (sin a, -cos a) from the axis.
    com = (masses[:, None] * positions[:, :2]).sum(axis=0) / masses.sum()
    out["mass_centre"] = math.degrees(math.atan2(com[0], -com[1]))
    return out


def steady_readings(path: Path) -> tuple[dict[str, float], int]:
    """The mean of each reading over the frames after one revolution, and their number."""
    frames = tumbler.open(path)
    times = np.asarray(frames.frame_times)
    start = STEADY_AFTER_REVOLUTIONS * frames.revolution  # where the run summary's average starts
    picked = np.flatnonzero(times >= start)
    if picked.size == 0:
        raise ValueError(f"{path}: no frame after one revolution ({start:g} s)")
    radii, masses = np.asarray(frames.radii), np.asarray(frames.masses)
    rows = [frame_readings(np.asarray(frames.position(k)), radii, masses, frames.drum_radius)
            for k in picked]  # fmt: skip
    means = {name: float(np.nanmean([r[name] for r in rows])) for name in READINGS}
    return means, int(picked.size)


def stopped_reading(path: Path, seconds: float) -> tuple[float, float]:
    """The fitted angle [deg] after the drum stands still for ``seconds`` from the run's last
    checkpoint, and the fastest bead's speed then [m/s]."""
    sim = load_checkpoint(path)
    sim.drum = dataclasses.replace(sim.drum, rpm=0.0)
    sim.run(seconds)
    angle = free_surface(sim.positions, sim.radii, sim.drum.radius).angle_deg
    speed = float(np.linalg.norm(np.asarray(sim.velocities), axis=1).max())
    return angle, speed


def main(argv: list[str] | None = None) -> int:
    p = run_file_parser(__doc__.split("\n\n")[0], "repose_length")
    # fmt: off
    p.add_argument("--stop", type=float, default=None, metavar="SECONDS",
                   help="also the angle after the drum stops for SECONDS (runs the engine)")
    p.add_argument("--csv", type=Path, default=None, help="also write the table here")
    p.add_argument("--only", default=None,
                   help="only the cases whose name contains this text")
    # fmt: on
    a = p.parse_args(argv)
    if a.stop is not None and not (math.isfinite(a.stop) and a.stop > 0):
        p.error(f"--stop must be a positive number of seconds, got {a.stop!r}")
    runs = [(n, path) for n, path in finished_runs(a.figure, a.workdir)
            if a.only is None or a.only in n]  # fmt: skip
    if not runs:
        return no_finished_run(a.figure, a.workdir)
    columns = ["case", "frames", *READINGS]
    if a.stop is not None:
        columns += ["stop_s", "stopped", "stopped_speed_max"]
    table = []
    for name, path in runs:
        means, n = steady_readings(path)
        row = {"case": name, "frames": n, **{k: round(v, 3) for k, v in means.items()}}
        if a.stop is not None:
            angle, speed = stopped_reading(path, a.stop)
            row.update(stop_s=a.stop, stopped=round(angle, 3), stopped_speed_max=round(speed, 5))
        table.append(row)
        print("  ".join(f"{k} {row[k]}" for k in columns), flush=True)
    if a.csv is not None:
        with open(a.csv, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=columns)
            writer.writeheader()
            writer.writerows(table)
        print(f"wrote {a.csv}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
