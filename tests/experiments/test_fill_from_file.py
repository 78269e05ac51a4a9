"""A config filling its drum from a coordinates file (``[fill] from_file``): the beads read in
the file's frame, labelled by radius or by column, checked against the drum, the path taken from
the config's folder (or the command line's), the generated fill's keys refused beside it, the
overlaps reported, the relaxation of an over-compressed bed, ``tumbler run`` on such a config,
``tumbler config keys``, and the community benchmark's 38000 beads through a config."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import tumbler
from tumbler._core import SimulationError
from tumbler.cli import main, read_config
from tumbler.io.hdf5 import Trajectory
from tumbler.presets import Config, ConfigError, FillConfig
from tumbler.setup.coordinates import check_in_drum, read_coordinates
from tumbler.setup.filling import max_overlap

from .conftest import small_config

DOSTA = Path(__file__).resolve().parents[2].parent / "shared/benchmarks/dosta2024_drum"

#: The small test drum (conftest.small_config): D = 4 cm, L = 8 mm periodic, k_n = 200 N/m.
SMALL = """\
name = "file-bed"
[drum]
diameter = 0.04
length = 0.008
rpm = 15.0
[contact]
k_n = 200.0
[mixture]
r_small = 0.001
r_large = 0.0015
[settle]
max_time = 0.2
[run]
duration = 0.04
sample_interval = 0.02
"""


def _to_file_frame(x: np.ndarray) -> np.ndarray:
    """tumbler's frame -> a file's with axis y and up z (the benchmark's): x_f = -x', y_f =
    z', z_f = y' (read_coordinates(axis="y", up="z") turns it back)."""
    return np.column_stack([-x[:, 0], x[:, 2], x[:, 1]])


def _write_bed(path: Path, positions: np.ndarray, radii: np.ndarray, species=None) -> Path:
    cols = [radii, *_to_file_frame(positions).T]
    header = "radius x y z"
    if species is not None:
        cols.append(species)
        header += " species"
    np.savetxt(path, np.column_stack(cols), header=header, comments="")
    return path


@pytest.fixture(scope="module")
def settled_bed():
    """A settled bed of the small drum, by particle id: positions, radii, species."""
    e = tumbler.from_config(small_config(), threads=1)
    e.settle(max_time=0.3)
    sim = e.simulation
    order = np.argsort(sim.ids)
    return (np.asarray(sim.positions)[order].copy(), np.asarray(sim.radii)[order].copy(),
            np.asarray(sim.species)[order].copy())  # fmt: skip


def _config_file(folder: Path, fill: str, extra: str = "") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "c.toml"
    path.write_text(SMALL + "[fill]\n" + fill + "\n" + extra)
    return path


def _by_id(sim, array) -> np.ndarray:
    return np.asarray(array)[np.argsort(sim.ids)]


# --------------------------------------------------------------------------- reading and paths
def test_a_config_fills_the_drum_from_a_file_in_its_frame(tmp_path, monkeypatch, settled_bed):
    """The file (axis y, up z) is read relative to the config's folder from anywhere; the beads
    come back where they were, labelled by radius, of the mixture's density; the stored config
    names the file by its absolute path and reads back the same."""
    x, r, s = settled_bed
    (tmp_path / "beds").mkdir()
    bed = _write_bed(tmp_path / "beds" / "bed.txt", x, r)
    cfg_path = _config_file(tmp_path / "cfg", 'from_file = "../beds/bed.txt"\naxis = "y"\nup = "z"')
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    cfg = Config.from_toml(cfg_path)
    assert cfg.fill.from_file == str(bed)  # absolute, normalised (os.path.abspath)
    assert cfg.fill.filling_fraction is None and cfg.fill.arrangement is None
    n_small, n_large = int((s == 0).sum()), int((s == 1).sum())
    assert cfg.bead_counts() == (n_small, n_large) and n_small > 100 and n_large > 50
    assert cfg.estimate().beads == len(r)
    e = tumbler.from_config(cfg)
    sim = e.simulation
    np.testing.assert_array_equal(_by_id(sim, sim.positions), x)  # exact: the text is %.18e
    np.testing.assert_array_equal(_by_id(sim, sim.species), s)
    np.testing.assert_allclose(_by_id(sim, sim.masses), 2500.0 * 4.0 / 3.0 * np.pi * r**3,
                               rtol=1e-14)  # fmt: skip
    report = e.fill_report
    assert report.counts == (n_small, n_large) and report.species_from == "radius"
    assert report.n_particles == len(r) and report.relaxation is None
    again = Config.from_toml_string(cfg.to_toml())
    assert again == cfg and "filling_fraction" not in again.to_dict()["fill"]


def test_python_paths_defaults_and_the_command_lines_set(tmp_path, monkeypatch, settled_bed):
    """In Python a relative from_file is the current folder's, the generated fill's defaults
    are dropped and anything else refused; --set fill.from_file is the shell's path."""
    x, r, _ = settled_bed
    _write_bed(tmp_path / "bed.txt", x, r)
    monkeypatch.chdir(tmp_path)
    cfg = small_config()
    cfg.fill = FillConfig(from_file="bed.txt", axis="y", up="z")
    cfg.validate()
    assert cfg.fill.from_file == str(tmp_path / "bed.txt")
    assert cfg.fill.filling_fraction is None and cfg.fill.packing is None
    assert set(cfg.to_dict()["fill"]) == {"from_file", "axis", "up"}
    with pytest.raises(ConfigError, match=r"leave out fill\.filling_fraction"):
        FillConfig(from_file="bed.txt", filling_fraction=0.3).validate()
    # --set: a config without [fill] (the generated fill's keys would be refused beside it)
    plain = _config_file(tmp_path / "cfg", "")
    plain.write_text(SMALL)
    cfg = read_config(plain, ["fill.from_file=bed.txt", "fill.axis=y", "fill.up=z"])
    assert cfg.fill.from_file == str(tmp_path / "bed.txt")  # the current folder, not cfg/
    assert cfg.bead_counts() == (int((settled_bed[2] == 0).sum()), int((settled_bed[2] == 1).sum()))
    with pytest.raises(ConfigError, match=r"--set fill\.from_file=none\.txt: fill\.from_file = "
                                          r".*none\.txt': no such file"):  # fmt: skip
        read_config(plain, ["fill.from_file=none.txt"])
    # a config file that sets the generated fill: --set fill.from_file beside it is refused
    with pytest.raises(ConfigError, match=r"leave out fill\.filling_fraction"):
        read_config(_config_file(tmp_path / "gen", "filling_fraction = 0.5"),
                    ["fill.from_file=bed.txt"])  # fmt: skip


# --------------------------------------------------------------------------- refusals
_GOOD = [(1e-3, 0.0, -0.01, 0.0), (1.5e-3, 0.0, -0.005, 0.0), (1e-3, 0.004, -0.01, 0.0)]


@pytest.mark.parametrize(
    "fill, rows, match",
    [
        ('filling_fraction = 0.5', None, r"leave out fill\.filling_fraction \(the generated"),
        ('arrangement = "split"\npacking = 0.6', None,
         r"leave out fill\.arrangement and fill\.packing"),
        ("n_small = 3\nn_large = 3", None, r"leave out fill\.n_small and fill\.n_large"),
        ("relax = -1.0", None, r"fill\.relax must be a number >= 0"),
        ("max_overlap = 0.3", None, r"fill\.max_overlap must be a number in \(0, 0\.25\]"),
        ('axis = "y"\nup = "-y"', None, r"fill\.axis and fill\.up: .*must be different axes"),
        ('axis = "w"', None, r"fill\.axis must be one of 'x', 'y'"),
        ('columns = ["radius", "x", "x", "z"]', None, r"fill\.columns .*each of radius, x, y, z"),
        ("header = -1", None, r"fill\.header must be an integer >= 0"),
        ("", [(1e-3, 0, -0.01, 0), (1.2e-3, 0.004, -0.01, 0)],
         r"line 3: radius 0\.0012 m is none of the mixture's \(small \(mixture\.r_small\) "
         r"0\.001 m, large \(mixture\.r_large\) 0\.0015 m, within 0\.1 %; 1 bead\(s\) of 2"),
        ('columns = ["radius", "x", "y", "z", "species"]',
         [(1e-3, 0, -0.01, 0, 0), (1.5e-3, 0.004, -0.01, 0, 2)],
         r"line 3: species 2 is not a species of the mixture"),
        ('columns = ["radius", "x", "y", "z", "species"]',
         [(1e-3, 0, -0.01, 0, 0), (1.5e-3, 0.004, -0.01, 0, 0)],
         r"line 3: a bead of species 0 \(small \(mixture\.r_small\)\) has radius 0\.0015 m"),
        ("", [(1e-3, 0, -0.0195, 0)], r"line 2: the bead .* beyond the drum .*fill\.axis"),
        ("", [(1e-3, 0, -0.01, 0), (1e-3, 0.0017, -0.01, 0)],
         r"lines 2 and 3: two beads overlap by 30 % .*\(fill\.max_overlap sets the limit"),
    ],
)  # fmt: skip
def test_bad_fills_from_files_are_refused_in_one_line(tmp_path, fill, rows, match):
    """Each mistake: one ConfigError line naming the key (or the file's line and the keys to
    look at)."""
    rows = _GOOD if rows is None else rows
    lines = "".join(" ".join(repr(float(c)) for c in row) + "\n" for row in rows)
    # the file's frame is tumbler's (axis z, up y) unless the case says otherwise
    (tmp_path / "bed.txt").write_text("radius x y z\n" + lines)
    path = _config_file(tmp_path, 'from_file = "bed.txt"\n' + fill)
    with pytest.raises(ConfigError, match=match) as err:
        Config.from_toml(path)
    assert "\n" not in str(err.value)


def test_file_keys_need_a_file_and_a_missing_file_is_refused_where_the_beads_are_needed(
        tmp_path):  # fmt: skip
    with pytest.raises(ConfigError, match=r"fill\.axis describes a coordinates file, but "
                                          r"fill\.from_file is not given"):  # fmt: skip
        Config.from_toml(_config_file(tmp_path / "a", "filling_fraction = 0.5\naxis = 'y'"))
    missing = _config_file(tmp_path / "b", 'from_file = "gone.txt"')
    with pytest.raises(ConfigError, match=r"fill\.from_file = '.*gone\.txt': no such file"):
        Config.from_toml(missing)
    # a dict (a stored config) validates without the file; the fill needs it
    data = small_config().to_dict()
    data["fill"] = {"from_file": str(tmp_path / "gone.txt")}
    cfg = Config.from_dict(data)
    with pytest.raises(ConfigError, match="no such file"):
        tumbler.from_config(cfg)


def test_species_by_radius_takes_a_distributions_range_and_refuses_ambiguous_radii(tmp_path):
    """A species of a size distribution takes every bead within its range (and the tolerance);
    two species whose radii cannot be told apart within the tolerance are refused."""
    rows = [(0.9e-3, -0.008, -0.01, 0), (1.2e-3, -0.004, -0.01, 0), (1.5e-3, 0.0, -0.01, 0),
            (1.201e-3, 0.004, -0.01, 0)]  # fmt: skip
    lines = "".join(" ".join(repr(float(c)) for c in row) + "\n" for row in rows)
    (tmp_path / "bed.txt").write_text("radius x y z\n" + lines)
    path = _config_file(tmp_path, 'from_file = "bed.txt"')
    text = path.read_text().replace(
        "r_small = 0.001", 'small_distribution = {kind = "uniform", r_min = 0.8e-3, r_max = 1.2e-3}'
    )
    path.write_text(text)
    cfg = Config.from_toml(path)
    assert cfg.bead_counts() == (3, 1)  # 1.201 mm is within 0.1 % of 1.2 mm
    np.testing.assert_array_equal(cfg.file_bed().beads.species, [0, 0, 1, 0])
    path.write_text(text.replace("r_large = 0.0015", "r_large = 0.0012005"))
    (tmp_path / "bed.txt").write_text("radius x y z\n" + "".join(lines.splitlines(True)[:2]))
    with pytest.raises(ConfigError, match=r"line 3: radius 0\.0012 m fits more than one species"):
        Config.from_toml(path)


# --------------------------------------------------------------------------- overlaps
def test_overlaps_are_reported_with_their_count_and_refused_beyond_the_limit(tmp_path):
    """Two pairs overlap by 5 % and 10 % of the smaller radius, one bead presses 3 % of its
    radius into the cylinder: the report says so; max_overlap = 0.08 refuses the second pair."""
    r = 1e-3
    rows = [(r, 0.0, -0.01, 0.0), (r, 1.95e-3, -0.01, 0.0),  # 5 %
            (r, 0.008, -0.01, 0.0), (r, 0.0099, -0.01, 0.0),  # 10 %
            (r, 0.0, -0.019 - 0.03 * r, 0.0)]  # fmt: skip
    lines = "".join(" ".join(repr(c) for c in row) + "\n" for row in rows)
    (tmp_path / "bed.txt").write_text("radius x y z\n" + lines)
    cfg = Config.from_toml(_config_file(tmp_path, 'from_file = "bed.txt"'))
    report = tumbler.from_config(cfg).fill_report
    assert report.check.pair_overlap == pytest.approx(0.10, rel=1e-9)
    assert report.check.n_pair_overlaps == 2
    assert report.check.wall_overlap == pytest.approx(0.03, rel=1e-9)
    assert report.check.n_wall_overlaps == 1
    assert "2 pairs overlap" in str(report) and "(1 beads)" in str(report)
    refused = r"lines 4 and 5: two beads overlap by 10 % .* at most 8 % is allowed \(1 pair"
    with pytest.raises(ConfigError, match=refused):
        Config.from_toml(_config_file(tmp_path, 'from_file = "bed.txt"\nmax_overlap = 0.08'))


def test_relaxation_removes_the_overlaps_of_an_over_compressed_bed(tmp_path, settled_bed):
    """The settled bed squeezed by 6 % towards the drum's bottom (pairs overlap by 17 % of a
    radius, the wall by 7.6 %): settled as it is, it blows up (beads pushed past the engine's
    25 %); relaxed for 0.02 s, its overlaps are below 1.5 %, the beads are at rest at t = 0,
    the drum turns again, and it settles with the overlaps a settled bed has (a few %)."""
    x, r, s = settled_bed
    bottom = np.array([0.0, -0.02, 0.0])
    squeezed = bottom + (x - bottom) * np.array([0.94, 0.94, 1.0])
    _write_bed(tmp_path / "bed.txt", squeezed, r)
    fill = 'from_file = "bed.txt"\naxis = "y"\nup = "z"'
    as_is = tumbler.from_config(Config.from_toml(_config_file(tmp_path, fill)))
    before = as_is.fill_report.check
    assert before.pair_overlap > 0.15 and before.wall_overlap > 0.07
    with pytest.raises(SimulationError, match="blew up .* by 25"):
        as_is.settle(max_time=0.05)
    e = tumbler.from_config(Config.from_toml(_config_file(tmp_path, fill + "\nrelax = 0.02")))
    relaxation = e.fill_report.relaxation
    sim = e.simulation
    assert relaxation.before.pair_overlap == pytest.approx(before.pair_overlap, rel=1e-12)
    assert relaxation.after.pair_overlap < 0.015 and relaxation.after.wall_overlap < 0.015
    assert abs(relaxation.time - 0.02) < sim.dt and relaxation.every == 2  # contact time / 12.5
    assert sim.kinetic_energy() == 0.0 and sim.time == 0.0 and sim.step_count == 0
    assert sim.drum.rpm == 15.0
    assert "relaxed 0.02 s" in str(e.fill_report)
    report = e.settle(max_time=0.1)
    assert report.max_overlap < 0.05 and max_overlap(sim) < 0.05


# --------------------------------------------------------------------------- the command line
def test_tumbler_run_on_a_file_bed_records_a_file(tmp_path, capsys, settled_bed):
    """`tumbler run` fills from the file, prints the fill's report and writes a complete file
    whose stored config names the bed; `tumbler info --config` reads it after the bed file is
    gone."""
    x, r, _ = settled_bed
    _write_bed(tmp_path / "bed.txt", x, r)
    path = _config_file(tmp_path, 'from_file = "bed.txt"\naxis = "y"\nup = "z"\nrelax = 0.004')
    out = tmp_path / "run.h5"
    assert main(["run", str(path), "-o", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert f"fill: {len(r)} beads from {tmp_path / 'bed.txt'}" in text and "; relaxed 0.004" in text
    with Trajectory(out) as tr:
        assert tr.status == "complete" and tr.n_particles == len(r) and tr.n_frames == 3
        stored = Config.from_trajectory(tr)
        assert stored.fill.from_file == str(tmp_path / "bed.txt")
        assert "region_counts" not in json.loads(tr.file["parameters/run"].attrs["observers"])
    (tmp_path / "bed.txt").unlink()
    assert main(["info", str(out), "--config"]) == 0
    assert "from_file = " in capsys.readouterr().out


def test_config_keys_lists_the_file_keys(capsys):
    assert main(["config", "keys"]) == 0
    lines = {line.split()[0]: line for line in capsys.readouterr().out.splitlines()[1:] if line}
    for key in ("fill.from_file", "fill.columns", "fill.axis", "fill.up", "fill.header",
                "fill.radius_tolerance", "fill.max_overlap", "fill.relax", "regions"):  # fmt: skip
        assert key in lines, key
    assert lines["fill.relax"].split()[1:4] == ["s", "none", ">="]
    assert (
        "in (0, 0.25]" in lines["fill.max_overlap"] and "the engine's" in lines["fill.max_overlap"]
    )
    assert "relative to the config file's folder" in lines["fill.from_file"]
    assert "'x' | 'y' | 'z' | '-x'" in lines["fill.axis"]


# --------------------------------------------------------------------------- the benchmark
DOSTA_CONFIG = """\
name = "dosta2024-drum"
[drum]
diameter = 0.2
length = 0.06
rpm = -19.098593171027442
end_walls = true
material = "steel"
[contact]
law = "hertz_mindlin"
youngs_modulus = 1e9
poisson_ratio = 0.2
[mixture]
r_small = 0.001
r_large = 0.002
small_material = "M1"
large_material = "M2"
[fill]
from_file = "{bed}"
axis = "y"
up = "z"
[settle]
max_time = 0.05
[run]
duration = 0.1
[materials.M1]
density = 2500.0
youngs_modulus = 1e9
poisson_ratio = 0.2
[materials.M2]
density = 2000.0
youngs_modulus = 0.5e9
poisson_ratio = 0.2
[materials.steel]
density = 7800.0
youngs_modulus = 210e9
poisson_ratio = 0.2
"""


@pytest.mark.skipif(not DOSTA.exists(), reason="the benchmark's inputs are not at ../shared")
def test_the_benchmarks_bed_loads_through_a_config(tmp_path):
    """38000 beads: 30000 small (M1, 1 mm, 2500 kg/m^3) and 8000 large (M2, 2 mm, 2000) by
    radius, each of its material's density and id; the file's 8000 large beads come first."""
    path = tmp_path / "dosta.toml"
    path.write_text(DOSTA_CONFIG.format(bed=DOSTA / "PartCoordinates.txt"))
    cfg = Config.from_toml(path)
    assert cfg.bead_counts() == (30000, 8000)
    assert cfg.estimate().beads == 38000
    e = tumbler.from_config(cfg)
    sim = e.simulation
    assert e.fill_report.counts == (30000, 8000) and e.fill_report.species_from == "radius"
    assert e.fill_report.check.pair_overlap == pytest.approx(0.00197, abs=1e-5)
    species, radii = _by_id(sim, sim.species), _by_id(sim, sim.radii)
    assert species[:8000].tolist() == [1] * 8000 and species[8000:].tolist() == [0] * 30000
    assert set(radii[species == 0]) == {0.001} and set(radii[species == 1]) == {0.002}
    table = cfg.pair_table()
    assert [table.particle_materials[m] for m in _by_id(sim, sim.material)[[0, -1]]] == ["M2", "M1"]
    masses = _by_id(sim, sim.masses)
    np.testing.assert_allclose(masses[species == 0], 2500.0 * 4 / 3 * np.pi * 1e-9, rtol=1e-14)
    np.testing.assert_allclose(masses[species == 1], 2000.0 * 4 / 3 * np.pi * 8e-9, rtol=1e-14)
    beads = read_coordinates(DOSTA / "PartCoordinates.txt", axis="y", up="z")
    np.testing.assert_array_equal(_by_id(sim, sim.positions), beads.positions)
    assert check_in_drum(beads, 0.2, 0.06, True).n_beads == 38000
    assert e.grouping() == "material"
