"""reproduction/angle_readings.py: its four readings of a flat synthetic surface at a known
angle all give that angle, the stopped drum's bed comes to rest without the run file being
touched, and bad input is refused."""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest

from reproduction_scripts import load_script

ar = load_script("angle_readings")


def tilted_bed(angle_deg: float, drum_radius: float = 0.035, r: float = 5e-4) -> tuple:
    """A half-full drum with a flat surface through the axis at ``angle_deg``: a row of beads
    of radius r whose tops lie on the line, spaced 2 r along it, above a square lattice (spacing
    2 r) filling the rest of the disk's part below it, out of the surface's reach."""
    a = math.radians(angle_deg)
    t, n = np.array([math.cos(a), math.sin(a)]), np.array([-math.sin(a), math.cos(a)])
    s = np.arange(-drum_radius, drum_radius, 2 * r) + r
    row = s[:, None] * t - r * n
    g = np.arange(-drum_radius, drum_radius, 2 * r) + r
    x, y = np.meshgrid(g, g)
    grid = np.column_stack([x.ravel(), y.ravel()])
    xy = np.vstack([row, grid[grid @ n + r <= -2 * r]])
    xy = xy[np.hypot(xy[:, 0], xy[:, 1]) <= drum_radius - r]
    positions = np.column_stack([xy, np.zeros(len(xy))])
    return positions, np.full(len(xy), r), np.ones(len(xy)), drum_radius


@pytest.mark.parametrize("angle", [12.0, 27.5])
def test_each_reading_of_a_flat_surface_is_its_angle(angle):
    readings = ar.frame_readings(*tilted_bed(angle))
    assert set(readings) == set(ar.READINGS)
    for name, value in readings.items():
        # the mass centre: the lattice's edge along the tilted line, a fraction of a degree
        assert value == pytest.approx(angle, abs=1e-9 if name != "mass_centre" else 0.3), name


def test_the_mass_centre_reading_follows_the_bed_not_the_surface_beads():
    positions, radii, masses, radius = tilted_bed(20.0)
    # Heavier beads in the bed's left half move its centre of mass, not its surface.
    heavy = masses.copy()
    heavy[positions[:, 0] < 0] = 3.0
    base = ar.frame_readings(positions, radii, masses, radius)
    moved = ar.frame_readings(positions, radii, heavy, radius)
    assert moved["fit"] == base["fit"]
    assert moved["mass_centre"] < base["mass_centre"] - 5.0


def test_stopping_the_drum_brings_the_bed_to_rest_and_leaves_the_file(recorded_run):
    before = hashlib.sha256(recorded_run.read_bytes()).hexdigest()
    angle, speed = ar.stopped_reading(recorded_run, 0.3)
    assert math.isfinite(angle) and abs(angle) < 45.0
    # The beads touching the wall move with it, at 3.1 cm/s (15 rpm, R = 2 cm), while it turns;
    # in the stopped drum the fastest bead (5.5 cm/s at the checkpoint) is down to a rattle.
    wall_speed = 15.0 * 2 * math.pi / 60 * 0.02
    assert speed < 0.5 * wall_speed
    assert hashlib.sha256(recorded_run.read_bytes()).hexdigest() == before


def test_short_runs_and_bad_input_are_refused(recorded_run, tmp_path, capsys):
    with pytest.raises(ValueError, match="no frame after one revolution"):
        ar.steady_readings(recorded_run)  # 0.06 s of a 4 s revolution
    assert ar.main(["repose_length", "--workdir", str(tmp_path)]) == 1
    assert "no finished run" in capsys.readouterr().out
    for bad in ("0", "-1", "nan"):
        with pytest.raises(SystemExit):
            ar.main(["--stop", bad, "--workdir", str(tmp_path)])
