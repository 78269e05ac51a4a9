"""Region observables recorded in a run's file (tumbler.recording.RegionCounts and
CentresOfMass): counts per region and material (or species) and centres of mass on synthetic
beds with known answers, the benchmark's zones in tumbler's frame, ``[regions.NAME]`` tables in a
config and their one-line errors, a short real run whose recorded counts are those of its own
frames (and stay so through a resume), and ``tumbler regions``' CSV table."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

import tumbler
from tumbler.analysis.regions import (
    DOSTA_FRAME,
    AngularSector,
    Box,
    HalfSpace,
    Intersection,
    dosta_zones,
    region_counts,
    species_centres_of_mass,
)
from tumbler.cli import main
from tumbler.continuation import resume
from tumbler.experiment import build
from tumbler.io.hdf5 import Trajectory, recorded_observers
from tumbler.presets import Config, ConfigError
from tumbler.recording import CentresOfMass, RegionCounts, rebuild_observer
from tumbler.setup.coordinates import frame_rotation, read_coordinates

from .conftest import small_config

# the benchmark's zones in its own frame (axis y, up z)
BENCH_1 = HalfSpace((1, 0, 0)) & HalfSpace((0, 0, 1))  # x > 0, z > 0
BENCH_2 = HalfSpace((-1, 0, 0)) & HalfSpace((0, 0, -1))  # x < 0, z < 0


def _two_materials(cfg: Config) -> Config:
    """``cfg`` with its small beads of material "A" (2500 kg/m^3), its large of "B" (2000), the
    drum of "W"."""
    cfg.mixture.density = None
    cfg.mixture.small_material, cfg.mixture.large_material = "A", "B"
    cfg.drum.material = "W"
    cfg.materials = {"A": {"density": 2500.0}, "B": {"density": 2000.0}, "W": {"density": 7800.0}}
    return cfg.validate()


# --------------------------------------------------------------------------- known answers
def test_counts_and_centres_of_a_synthetic_bed():
    """Beads placed by hand in the four quadrants of the cross-section: 3 A + 1 B in the first,
    2 B in the second, 4 A in the third, 1 A + 1 B in the fourth (A small, B large). The counts
    per region and material, and the mass-weighted centres per material, are those."""
    sim = build(_two_materials(small_config()))
    quadrant = {1: (0.008, 0.008), 2: (-0.008, 0.008), 3: (-0.008, -0.008), 4: (0.008, -0.008)}
    beads = [(1, 0)] * 3 + [(1, 1)] + [(2, 1)] * 2 + [(3, 0)] * 4 + [(4, 0), (4, 1)]
    pos = []
    for k, (q, _) in enumerate(beads):
        cx, cy = quadrant[q]
        pos.append((cx + 0.0035 * (k % 2), cy, -0.003 + 0.0015 * (k % 4)))
    pos = np.array(pos)
    label = np.array([m for _, m in beads])
    radii = np.where(label == 0, 1e-3, 1.5e-3)
    sim.add_particles(pos, radii, species=label, density=np.where(label == 0, 2500.0, 2000.0),
                      material=label)  # fmt: skip
    regions = {**dosta_zones(), "q1": AngularSector(0, 90), "right": HalfSpace((1, 0, 0)),
               "low_slab": Box((-1, -1, -0.004), (1, 0, -0.002))}  # fmt: skip
    counts = RegionCounts(regions)
    got = counts(sim)
    # zone_1 is x' < 0, y' > 0 (the 2nd quadrant), zone_2 x' > 0, y' < 0 (the 4th)
    expected = [[0, 2], [1, 1], [3, 1], [4, 2], [1, 0]]  # low_slab: y < 0, z = -3 mm: one A
    assert got.dtype == np.int64 and got.tolist() == expected
    assert counts.labels == [0, 1] and counts.names == ["A", "B"]
    by_species = RegionCounts(regions, by="species", labels=[0, 1, 7])
    assert by_species(sim)[:, :2].tolist() == expected and not by_species(sim)[:, 2].any()
    assert by_species.names == ["species0", "species1", "species7"]
    centres = CentresOfMass()(sim)
    m = np.asarray(sim.masses)
    x = np.asarray(sim.positions)
    for k in (0, 1):
        own = np.asarray(sim.material) == k
        np.testing.assert_allclose(centres[k], (m[own, None] * x[own]).sum(0) / m[own].sum(),
                                   rtol=1e-13)  # fmt: skip
    assert np.isnan(CentresOfMass(by="species", labels=[0, 1, 7])(sim)[2]).all()
    with pytest.raises(ValueError, match="a bead of species 1 is none of the recorded species"):
        RegionCounts(regions, by="species", labels=[0])(sim)


def test_the_benchmarks_zones_in_tumblers_frame(tmp_path):
    """dosta_zones() applied to beads read with axis y, up z holds the beads the benchmark's
    zones hold in its own coordinates, and is the sectors [90, 180) and [270, 360) there; read
    with axis -y instead, the zones are [0, 90) and [180, 270)."""
    np.testing.assert_array_equal(np.array(DOSTA_FRAME), frame_rotation("y", "z"))
    rng = np.random.default_rng(4)
    raw = rng.uniform(-0.09, 0.09, size=(3000, 3))  # the benchmark's x, y (axis), z (up)
    path = tmp_path / "bed.txt"
    np.savetxt(path, np.column_stack([np.full(3000, 1e-3), raw]), header="r x y z", comments="")
    beads = read_coordinates(path, axis="y", up="z")
    zones = dosta_zones()
    for mine, theirs, sector in ((zones["zone_1"], BENCH_1, AngularSector(90, 180)),
                                 (zones["zone_2"], BENCH_2, AngularSector(270, 360))):  # fmt: skip
        inside = mine.contains(beads.positions)
        np.testing.assert_array_equal(inside, theirs.contains(raw))
        np.testing.assert_array_equal(inside, sector.contains(beads.positions))
        assert 600 < inside.sum() < 900
    mirrored = dosta_zones(frame_rotation("-y", "z"))
    flipped = read_coordinates(path, axis="-y", up="z").positions
    np.testing.assert_array_equal(mirrored["zone_1"].contains(flipped), BENCH_1.contains(raw))
    np.testing.assert_array_equal(mirrored["zone_1"].contains(flipped),
                                  AngularSector(0, 90).contains(flipped))  # fmt: skip
    with pytest.raises(ValueError, match="3x3 rotation"):
        dosta_zones(np.eye(3) * 2)


# --------------------------------------------------------------------------- config tables
REGIONS_TOML = """\
[regions.zone_1]
type = "intersection"
[[regions.zone_1.regions]]
type = "half_space"
normal = [-1, 0, 0]
[[regions.zone_1.regions]]
type = "half_space"
normal = [0, 1, 0]

[regions.slab]
type = "box"
lower = [-1, -1, 0.003]
upper = [1, 1, 0.005]
drum_length = 0.008
"""


def test_regions_in_a_config_read_and_write():
    cfg = Config.from_toml_string(small_config().to_toml() + REGIONS_TOML)
    objects = cfg.region_objects()
    assert list(objects) == ["zone_1", "slab"]
    assert objects["zone_1"] == dosta_zones()["zone_1"]
    assert objects["slab"] == Box((-1, -1, 0.003), (1, 1, 0.005), drum_length=0.008)
    again = Config.from_toml_string(cfg.to_toml())
    assert again == cfg and again.regions == cfg.regions
    python = small_config()
    python.regions = {"zone_2": dosta_zones()["zone_2"]}  # a Region: kept as its table
    python.validate()
    assert python.regions["zone_2"]["type"] == "intersection"
    # a config without regions reads and writes as before them
    assert "regions" not in small_config().to_toml() and "regions" not in small_config().to_dict()


@pytest.mark.parametrize(
    "table, match",
    [
        ({"zone": {"type": "cube"}}, r"regions\.zone: region 'type' must be one of"),
        ({"zone": {"type": "box", "lower": [0, 0, 0]}}, r"regions\.zone: .* needs key\(s\) upper"),
        ({"zone": {"type": "half_space", "normal": [1, 0, 0], "ofset": 0.1}},
         r"regions\.zone: .* unknown key\(s\) ofset"),
        ({"zone": {"type": "half_space", "normal": [0, 0, 0]}}, r"regions\.zone: .*zero vector"),
        ({"zone": {"type": "half_space", "normal": [1, 0]}}, r"regions\.zone: .*must be 3 numbers"),
        ({"zone": {"type": "intersection", "regions": "x > 0"}},
         r"regions\.zone: intersection 'regions' must be a list"),
        ({"zone": 3}, r"regions\.zone: region must be a mapping"),
        ({"bad name": {"type": "half_space", "normal": [1, 0, 0]}}, r"regions\.bad name: a "
                                                                    r"region's name"),
        ("x > 0", r"regions must be a table of \[regions\.NAME\] tables"),
    ],
)  # fmt: skip
def test_bad_region_definitions_are_one_line_errors(table, match):
    data = small_config().to_dict()
    data["regions"] = table
    with pytest.raises(ConfigError, match=match) as err:
        Config.from_dict(data)
    assert "\n" not in str(err.value)


def test_a_bad_region_stops_tumbler_run_before_anything_runs(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text(small_config().to_toml() + '[regions.zone]\ntype = "sphere"\n')
    assert main(["run", str(path), "-o", str(tmp_path / "r.h5"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "regions.zone: region 'type' must be one of" in err
    assert not (tmp_path / "r.h5").exists()


# --------------------------------------------------------------------------- a real run
RUN_REGIONS = {
    "upper_left": AngularSector(90, 180),
    "seam": Box((-1, -1, 0.003), (1, 1, 0.005), drum_length=0.008),  # across z = +-L/2
    "right": HalfSpace((1, 0, 0)),
    "low_right": Intersection(HalfSpace((1, 0, 0)), HalfSpace((0, -1, 0), 0.01)),
}


@pytest.fixture(scope="module")
def region_run(tmp_path_factory):
    """~490 beads of two materials (A small, B large), settled briefly, then 0.2 s at 15 rpm
    with a sample and a frame every 0.02 s and a spatial sort every 100 steps (rows reorder
    during the run): the file's path and the config."""
    cfg = _two_materials(small_config(sort_every=100))
    cfg.regions = {k: r.to_dict() for k, r in RUN_REGIONS.items()}
    cfg.run.duration = 0.2
    cfg.validate()
    out = tmp_path_factory.mktemp("regions") / "run.h5"
    e = tumbler.from_config(cfg)
    e.settle(max_time=0.2)
    e.run(output=out, progress=False)
    return out, cfg


def _check_against_frames(path) -> int:
    """The recorded counts and centres equal regions.region_counts / species_centres_of_mass of
    the file's own frames (positions by id, the material dataset; z unwrapped with the images
    for the centres). Returns the number of frames checked."""
    with Trajectory(path) as tr:
        t_counts, counts = tr.observable("region_counts")
        _, centres = tr.observable("centre_of_mass")
        params = json.loads(tr.file["observables/region_counts"].attrs["parameters"])
        material = tr.beads["material"][()]
        masses, length = tr.masses, float(tr.file["parameters/drum"].attrs["length"])
        frames = np.stack([tr.position(k) for k in range(tr.n_frames)])
        images = tr.beads["image/value"][: tr.n_frames]
        np.testing.assert_array_equal(tr.frame_times, t_counts)
    assert params["by"] == "material" and params["names"] == ["A", "B"]
    assert list(params["regions"]) == list(RUN_REGIONS)
    table = region_counts(frames, material, params["regions"])
    for i, name in enumerate(params["regions"]):
        for k in (0, 1):
            np.testing.assert_array_equal(counts[:, i, k], table[name, k, "count"].to_numpy())
    unwrapped = frames + images * np.array([0.0, 0.0, length])
    com = species_centres_of_mass(unwrapped, material, masses)
    for k in (0, 1):
        for a, axis in enumerate("xyz"):
            np.testing.assert_allclose(centres[:, k, a], com[k, f"com_{axis}"].to_numpy(),
                                       rtol=1e-12, atol=1e-17)  # fmt: skip
    return len(frames)


def test_a_recorded_run_counts_what_its_frames_hold(region_run):
    path, _ = region_run
    assert _check_against_frames(path) == 11
    with Trajectory(path) as tr:
        _, counts = tr.observable("region_counts")
        species = tr.species
    assert counts.shape == (11, 4, 2) and counts.dtype == np.int64
    assert len({c.tobytes() for c in counts}) > 3  # the bed moves: the counts change
    assert (counts[:, 2].sum(axis=1) > 100).all()  # "right" holds a good share of the bed
    assert (counts[:, 3].sum(axis=1) <= counts[:, 2].sum(axis=1)).all()  # low_right in right
    assert (counts.sum(axis=2) <= len(species)).all()


def test_the_observers_are_rebuilt_from_the_file_and_a_resume_records_on(region_run, tmp_path):
    path, _ = region_run
    copy = tmp_path / "run.h5"
    copy.write_bytes(path.read_bytes())
    rebuilt = {o.name: o for o in recorded_observers(copy)}
    counts, centres = rebuilt["region_counts"], rebuilt["centre_of_mass"]
    assert isinstance(counts, RegionCounts) and isinstance(centres, CentresOfMass)
    assert counts.regions == RUN_REGIONS and counts.labels == [0, 1]
    assert counts.names == ["A", "B"] and centres.by == "material"
    with pytest.raises(ValueError, match=r"observer 'region_counts' \(RegionCounts\): its "
                                         r"recorded parameters cannot rebuild it"):  # fmt: skip
        rebuild_observer("RegionCounts", "region_counts", {"by": "material"})
    resume(copy, until=0.26, progress=False)
    assert _check_against_frames(copy) == 14


# --------------------------------------------------------------------------- tumbler regions
def test_tumbler_regions_writes_the_table_and_refuses_to_overwrite(region_run, tmp_path, capsys):
    path, _ = region_run
    out = tmp_path / "zones.csv"
    assert main(["regions", str(path), "-o", str(out)]) == 0
    assert f"wrote {out}: 11 samples" in capsys.readouterr().out
    table = pd.read_csv(out)
    names = [f"count_{r}_{m}" for r in RUN_REGIONS for m in ("A", "B")]
    com = [f"com_{a}_{m}_m" for m in ("A", "B") for a in "xyz"]
    assert list(table.columns) == ["t_s", *names, *com]
    with Trajectory(path) as tr:
        t, counts = tr.observable("region_counts")
        _, centres = tr.observable("centre_of_mass")
    np.testing.assert_array_equal(table["t_s"], t)  # the CSV round trip is exact
    np.testing.assert_array_equal(table[names].to_numpy(), counts.reshape(len(t), -1))
    np.testing.assert_array_equal(table[com].to_numpy(), centres.reshape(len(t), -1))
    out.write_text("mine")
    assert main(["regions", str(path), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "exists: use --force to replace" in err and err.count("\n") == 1
    assert out.read_text() == "mine"
    assert main(["regions", str(path), "-o", str(out), "--force"]) == 0
    assert pd.read_csv(out).equals(table)
    assert main(["regions", str(path), "-o", str(path), "--force"]) == 1
    assert "is the run file itself" in capsys.readouterr().err
    assert main(["regions", str(path)]) == 0  # no -o: the table on stdout
    printed = capsys.readouterr().out
    assert printed == out.read_text()
    assert main(["regions", str(path), "-o", str(tmp_path / "no" / "t.csv")]) == 1
    assert "does not exist" in capsys.readouterr().err


def test_tumbler_regions_on_a_run_without_regions(recorded_run, capsys):
    assert main(["regions", str(recorded_run)]) == 1
    err = capsys.readouterr().err
    assert "recorded no region observables" in err and err.count("\n") == 1
