"""The LAMMPS reference of tests/validation/test_drum_bed.py: the same settled bed turned at
6 rpm in LAMMPS, its centroid angle and free-surface angle over time.

    python benchmarks/peers/drum_reference.py   # tumbler installed; needs lmp (apt lammps)

Writes tests/validation/reference/drum_bed_lammps.json, which the test compares tumbler with.
The bed is test_drum_bed.settled_bed() (about 500 beads, k_n = 600 N/m), written as a LAMMPS
data file with its velocities; LAMMPS runs it with the deck of decks.lammps_deck (the
parameter matching of README.md: hooke + limit_damping, tsuji damping giving tumbler's gamma_n,
linear_nohistory between beads, a rotating region with linear_history at the wall), no rolling
resistance (LAMMPS has none here; the test's tumbler run sets rolling_r0 = 0 as well), at
tumbler's dt, one rank. Frames every 0.05 s for 1.5 s; the flowing layer's depth (the zero of
the downhill velocity, tumbler.analysis.flowing_layer) of the frames from LAYER_FROM on,
stacked.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT / "tests" / "validation"))
sys.path.insert(0, str(ROOT / "tests"))

from decks import lammps_deck, read_dump, write_data  # noqa: E402
from test_drum_bed import D, L, settled_bed  # noqa: E402

from tumbler.analysis import flowing_layer, free_surface  # noqa: E402

RPM = 6.0
FRAME_EVERY = 0.05  # s
DURATION = 1.5  # s
LAYER_FROM = 1.0  # s
OUT = ROOT / "tests" / "validation" / "reference" / "drum_bed_lammps.json"
WORK = ROOT / "benchmarks" / "cache" / "drum_reference"


def centroid_angle(x: np.ndarray, radii: np.ndarray) -> float:
    """[deg] counter-clockwise from the bottom, of the mass-weighted centroid (equal density)."""
    m = radii**3
    c = (m[:, None] * x[:, :2]).sum(axis=0) / m.sum()
    return math.degrees(math.atan2(c[0], -c[1]))


def main() -> int:
    WORK.mkdir(parents=True, exist_ok=True)
    bed = settled_bed()
    c = bed.contact
    dt = bed.dt
    every = int(round(FRAME_EVERY / dt))
    steps = every * int(round(DURATION / FRAME_EVERY))
    x, v, w = (np.asarray(a) for a in (bed.positions, bed.velocities, bed.angular_velocities))
    write_data(WORK / "bed.data", x, np.asarray(bed.radii), np.asarray(bed.species),
               np.full(bed.n_particles, 2500.0), v, w, D / 2, L)  # fmt: skip
    deck = lammps_deck("bed.data", c.k_n, dt, RPM * 2 * math.pi / 60, D / 2, 0.75e-3, 1.0e-3,
                       2500.0, c.e_pp, c.e_pw, c.mu, c.mu_wall, [steps],
                       dump=("frames.dump", every), thermo=every)  # fmt: skip
    (WORK / "in.drum").write_text(deck)
    run = subprocess.run(["lmp", "-in", "in.drum", "-log", "log.lammps"], cwd=WORK,
                         capture_output=True, text=True, timeout=7200)  # fmt: skip
    if run.returncode != 0:
        print(run.stdout[-3000:], run.stderr[-3000:], file=sys.stderr)
        return 1
    version = run.stdout.splitlines()[0].strip()
    frames = read_dump(WORK / "frames.dump")
    times, centroid, surface = [], [], []
    start = centroid_angle(frames[0]["x"], frames[0]["radius"])
    for f in frames:
        times.append(round(f["step"] * dt, 9))
        centroid.append(centroid_angle(f["x"], f["radius"]) - start)
        surface.append(free_surface(f["x"], f["radius"], drum_radius=D / 2).angle_deg)
    late = [f for f, t in zip(frames, times, strict=True) if t >= LAYER_FROM - 1e-9]
    layer = flowing_layer(np.concatenate([f["x"] for f in late]),
                          np.concatenate([f["v"] for f in late]),
                          np.concatenate([f["radius"] for f in late]), D / 2,
                          RPM * 2 * math.pi / 60, method="zero")  # fmt: skip
    result = {
        "how": "benchmarks/peers/drum_reference.py: test_drum_bed.settled_bed() turned at "
        f"{RPM} rpm in LAMMPS ({version}), deck decks.lammps_deck, no rolling resistance, "
        f"dt = {dt:.6g} s, 1 rank; angles in degrees",
        "rpm": RPM,
        "dt": dt,
        "n_particles": bed.n_particles,
        "time": times,
        "centroid_angle": [round(a, 4) for a in centroid],
        "surface_angle": [round(a, 4) for a in surface],
        "layer_from": LAYER_FROM,
        "layer_depth": round(float(layer.depth), 7),
        "layer_frames": len(late),
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(result, indent=1) + "\n")
    for t, a, s in zip(times, centroid, surface, strict=True):
        print(f"t = {t:.2f} s: centroid {a:6.2f} deg, surface {s:6.2f} deg")
    print(f"layer depth {layer.depth * 1e3:.3f} mm ({len(late)} frames from {LAYER_FROM} s)")
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
