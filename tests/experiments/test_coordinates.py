"""Beads from a coordinates file (tumbler.setup.coordinates): the file's frame turned into
tumbler's, species by radius or by column, the drum check naming the file's line, and the
community drum benchmark's published bed (38000 beads) read, checked and added to a drum."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

import tumbler
from tumbler.setup.coordinates import check_in_drum, frame_rotation, read_coordinates

DOSTA = Path(__file__).resolve().parents[2] / "examples" / "dosta2024"  # the published inputs


@pytest.mark.parametrize("axis, up", [(a, u) for a, u in itertools.permutations("xyz", 2)])
def test_every_frame_is_a_proper_rotation(axis, up):
    m = frame_rotation(axis, up)
    np.testing.assert_allclose(m @ m.T, np.eye(3), atol=0)
    assert np.linalg.det(m) == pytest.approx(1.0, abs=1e-15)
    assert m[2] @ (np.eye(3)["xyz".index(axis)]) == 1.0  # the file's axis is z
    assert m[1] @ (np.eye(3)["xyz".index(up)]) == 1.0  # its up is y


def test_a_file_in_another_frame_is_turned_into_tumblers(tmp_path):
    """axis y, up z (the benchmark's frame): x' = -x, y' = z, z' = y; species by radius;
    rows are the file's lines."""
    f = tmp_path / "c.txt"
    f.write_text("radius x y z\n0.002 0.01 0.02 0.03\n0.001 -0.01 0.005 -0.02\n0.002 0 0 0\n")
    c = read_coordinates(f, axis="y", up="z")
    np.testing.assert_array_equal(c.positions, [[-0.01, 0.03, 0.02], [0.01, -0.02, 0.005],
                                                [0.0, 0.0, 0.0]])  # fmt: skip
    np.testing.assert_array_equal(c.species, [1, 0, 1])
    np.testing.assert_array_equal(c.rows, [2, 3, 4])
    g = tmp_path / "d.txt"
    g.write_text("x y z r s\n1e-3 0 0 5e-4 3\n0 1e-3 0 5e-4 7\n")
    d = read_coordinates(g, columns=("x", "y", "z", "radius", "species"))
    np.testing.assert_array_equal(d.species, [3, 7])
    np.testing.assert_array_equal(d.positions, [[1e-3, 0, 0], [0, 1e-3, 0]])


def test_bad_files_are_refused_naming_the_line(tmp_path):
    f = tmp_path / "c.txt"
    f.write_text("radius x y z\n0.001 0 0 0\n-0.001 0 0 0.01\n")
    with pytest.raises(ValueError, match="line 3: radius -0.001 is not a finite length"):
        read_coordinates(f)
    f.write_text("radius x y z\n0.001 0 0 0 9\n")
    with pytest.raises(ValueError, match="5 columns, but 4 are named"):
        read_coordinates(f)
    f.write_text("radius x y z\n0.001 0 a 0\n")
    with pytest.raises(ValueError, match="not a table of numbers"):
        read_coordinates(f)
    f.write_text("radius x y z species\n0.001 0 0 0 1.5\n")
    with pytest.raises(ValueError, match="line 2: species 1.5 is not an integer"):
        read_coordinates(f, columns=("radius", "x", "y", "z", "species"))
    with pytest.raises(ValueError, match="each of radius, x, y, z once"):
        read_coordinates(f, columns=("radius", "x", "x", "z", "species"))
    with pytest.raises(ValueError, match="must be different axes"):
        read_coordinates(f, axis="z", up="-z")
    with pytest.raises(FileNotFoundError):
        read_coordinates(tmp_path / "none.txt")


def test_the_drum_check_names_the_bead_outside_and_the_overlapping_pair(tmp_path):
    f = tmp_path / "c.txt"
    f.write_text("radius x y z\n0.001 0 0 0\n0.001 0.0099 0 0\n")  # 0.0099 + 0.001 > 0.01
    with pytest.raises(ValueError, match=r"line 3: the bead .* lies 90 % of its radius beyond"):
        check_in_drum(read_coordinates(f), 0.02, 0.01, end_walls=False)
    f.write_text("radius x y z\n0.001 0 0 0\n0.001 0 0 0.0049\n")
    with pytest.raises(ValueError, match="line 3: .* beyond the drum .* end walls"):
        check_in_drum(read_coordinates(f), 0.05, 0.01, end_walls=True)
    # periodic: beads at z = +-0.0049 of a 0.01 m axis are 0.0002 m apart through the period
    f.write_text("radius x y z\n0.001 0 0 0.0049\n0.001 0 0 -0.0049\n")
    with pytest.raises(ValueError, match="lines 2 and 3: two beads overlap by 180 %"):
        check_in_drum(read_coordinates(f), 0.05, 0.01, end_walls=False)
    check = check_in_drum(read_coordinates(f), 0.05, 0.02, end_walls=False)
    assert check.pair_overlap == 0.0 and check.n_beads == 2


@pytest.mark.skipif(not DOSTA.exists(), reason="no examples/dosta2024")
def test_the_benchmarks_published_bed_is_read_checked_and_added():
    """38000 beads, 30000 of radius 1 mm (species 0) and 8000 of 2 mm (1), inside the smooth
    drum of the benchmark (D = 0.2 m, L = 0.06 m, end walls) to 0.2 % of a radius, their largest
    mutual overlap 0.197 % of a radius (the bed was settled in the faceted drum); the engine
    takes them."""
    beads = read_coordinates(DOSTA / "PartCoordinates.txt", axis="y", up="z")
    assert len(beads.radii) == 38000
    assert np.bincount(beads.species).tolist() == [30000, 8000]
    assert set(np.unique(beads.radii)) == {0.001, 0.002}
    check = check_in_drum(beads, 0.2, 0.06, end_walls=True)
    assert check.wall_overlap < 0.002
    assert check.pair_overlap == pytest.approx(0.00197, abs=1e-5)
    sim = tumbler.Simulation(tumbler.Drum(0.2, 0.06, 0.0, end_walls=True),
                             tumbler.ContactParams.hertz_mindlin(youngs_modulus=1e9,
                                                                 poisson_ratio=0.2))  # fmt: skip
    sim.add_particles(beads.positions, beads.radii, species=beads.species)
    assert sim.n_particles == 38000 and len(sim.contact_pairs()) > 38000
