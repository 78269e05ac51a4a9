"""benchmarks/peers/dosta_liggghts.py, the LIGGGHTS reference of the community drum benchmark
(Dosta et al. 2024, case 2): its first output row is numpy's count of the published bed, the
moduli reach LIGGGHTS (its Rayleigh-time check), the jitter stays within 1e-9 m, the drum turns
with omega_y = -2 rad/s, beads outside the drum are caught, and nothing is overwritten."""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from reproduction_scripts import load_script

ROOT = Path(__file__).resolve().parents[2]
DOSTA = ROOT / "examples" / "dosta2024"

needs_inputs = pytest.mark.skipif(
    not DOSTA.exists(), reason="the benchmark's inputs are not in examples/dosta2024"
)
needs_liggghts = pytest.mark.skipif(shutil.which("liggghts") is None, reason="no liggghts")


drv = load_script("dosta_liggghts", "benchmarks/peers")


def published() -> tuple[np.ndarray, np.ndarray]:
    beads = np.loadtxt(DOSTA / "PartCoordinates.txt", skiprows=1)
    return beads[:, 0], beads[:, 1:]


def numpy_row(radii: np.ndarray, x: np.ndarray) -> dict[str, float]:
    """The benchmark's observables, computed here without the driver's code."""
    row: dict[str, float] = {}
    for name, r in (("M1", 0.001), ("M2", 0.002)):
        sel = radii == r
        row[f"zone1_{name}"] = int(np.sum(sel & (x[:, 0] > 0) & (x[:, 2] > 0)))
        row[f"zone2_{name}"] = int(np.sum(sel & (x[:, 0] < 0) & (x[:, 2] < 0)))
        for k, axis in enumerate("xyz"):
            row[f"com_{name}_{axis}"] = float(np.mean(x[sel, k]))
    return row


def read_csv(path: Path) -> tuple[list[str], list[dict[str, float]]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], [{k: float(v) for k, v in zip(rows[0], r, strict=True)} for r in rows[1:]]


def atoms_section(data: Path) -> np.ndarray:
    """id type diameter density x y z of a LIGGGHTS data file."""
    lines = data.read_text().splitlines()
    start = lines.index("Atoms") + 2
    return np.loadtxt(lines[start : start + 38000])


# ----------------------------------------------------------------------------- with LIGGGHTS
@needs_inputs
@needs_liggghts
def test_first_row_is_numpys_count_of_the_published_bed(tmp_path, capsys):
    """10 stiff steps (8e-6 s, rows every 5 steps): the row at t = 0 holds numpy's zone counts
    (0 / 0 in zone 1, 15047 M1 and 3963 M2 in zone 2) and centres of mass of the file; the JSON
    has dt, steps, ranks, variant, version and a positive cost; LIGGGHTS's dt / Rayleigh time is
    that of the published M1 (E 1 GPa, nu 0.2, rho 2500, r 1 mm), so its moduli are the ones
    the README gives."""
    out = tmp_path / "stiff.csv"
    argv = ["--variant", "stiff", "--duration", "8e-6", "--output-every", "4e-6"]
    assert drv.main([*argv, "-o", str(out), "--workdir", str(tmp_path / "w")]) == 0
    header, rows = read_csv(out)
    assert header == list(drv.COLUMNS)
    assert [r["time"] for r in rows] == [0.0, 4e-6, 8e-6]
    expect = numpy_row(*published())
    assert [expect[k] for k in header[1:5]] == [0, 0, 15047, 3963]
    for k, v in expect.items():
        assert rows[0][k] == pytest.approx(v, abs=0 if k.startswith("zone") else 1e-12), k
    info = json.loads(out.with_suffix(".json").read_text())
    assert (info["variant"], info["dt"], info["steps"], info["ranks"]) == ("stiff", 8e-7, 10, 1)
    assert info["liggghts_version"].startswith("LIGGGHTS-PUBLIC 3.8")
    assert info["atoms_end"] == 38000 and info["beads_outside_end"] == 0
    assert info["wall_s_per_simulated_s"] == pytest.approx(info["loop_time_s"] / 8e-6)
    assert info["wall_s_per_simulated_s"] > 0
    assert info["mesh_rotation_error_m"] < 1.5e-6
    shear = 1e9 / (2 * 1.2)
    rayleigh = math.pi * 1e-3 * math.sqrt(2500 / shear) / (0.1631 * 0.2 + 0.8766)
    assert info["dt_over_rayleigh_max"] == pytest.approx(8e-7 / rayleigh, rel=1e-4)
    assert "cost:" in capsys.readouterr().out


@needs_inputs
@needs_liggghts
@pytest.mark.slow
def test_soft_bed_stays_in_the_turning_drum_and_two_ranks_agree(tmp_path):
    """0.02 s of the soft variant on 1 rank (~1 min on a busy machine): 38000 beads throughout
    and none outside the turned drum at the end (the driver checks both and fails otherwise),
    the bed sinks into its softer contacts (centres of mass lower); 0.004 s on 2 ranks gives
    the 1-rank rows to round-off."""
    one, two = tmp_path / "one.csv", tmp_path / "two.csv"
    common = ["--variant", "soft", "--output-every", "0.004"]
    assert drv.main([*common, "--duration", "0.02", "-o", str(one), "--workdir",
                     str(tmp_path / "w1")]) == 0  # fmt: skip
    info = json.loads(one.with_suffix(".json").read_text())
    assert info["atoms_end"] == 38000 and info["beads_outside_end"] == 0
    assert 0 < info["max_wall_overlap_end_m"] < 2e-4  # a tenth of an M2 radius
    _, rows = read_csv(one)
    assert len(rows) == 6
    assert rows[-1]["com_M1_z"] < rows[0]["com_M1_z"] - 1e-4
    assert drv.main([*common, "--duration", "0.004", "--ranks", "2", "-o", str(two),
                     "--workdir", str(tmp_path / "w2")]) == 0  # fmt: skip
    _, rows2 = read_csv(two)
    for a, b in zip(rows[:2], rows2, strict=True):
        for k in drv.COLUMNS:
            assert b[k] == pytest.approx(a[k], abs=1e-12), k


@needs_inputs
@needs_liggghts
def test_the_matched_model_reaches_liggghts_and_moves_the_bed_otherwise(tmp_path):
    """50 soft steps with each --model: the same first row (the published bed), other centres
    of mass after 50 steps (the keywords reach LIGGGHTS's pair and wall models; a keyword it
    ignored would leave the rows equal), each JSON naming its model."""
    rows = {}
    for model in sorted(drv.MODELS):
        out = tmp_path / f"{model}.csv"
        argv = ["--variant", "soft", "--duration", "0.0008", "--output-every", "0.0008"]
        argv += ["--model", model, "-o", str(out), "--workdir", str(tmp_path / model)]
        assert drv.main(argv) == 0
        rows[model] = read_csv(out)[1]
        info = json.loads(out.with_suffix(".json").read_text())
        assert info["model"] == model
        assert info["liggghts_contact_keywords"] == drv.MODELS[model].strip()
    matched, defaults = rows["matched"], rows["defaults"]
    assert matched[0] == defaults[0]
    moved = [abs(matched[1][k] - defaults[1][k]) for k in drv.COLUMNS if k.startswith("com")]
    assert max(moved) > 1e-9


@needs_inputs
@needs_liggghts
@pytest.mark.slow
def test_the_matched_model_follows_tumbler_closer_than_liggghts_defaults(tmp_path):
    """200 soft steps from the published bed (~30 s): every centre of mass coordinate of
    LIGGGHTS's matched model lies closer to tumbler's than that of its defaults (a tangential
    dashpot, a normal force that may pull), the z coordinates by more than 10x: the matched
    model is the one the codes share (benchmarks/peers/dosta_first_steps.py)."""
    first = load_script("dosta_first_steps", "benchmarks/peers")
    ours = first.tumbler_centres(200)
    gap = {m: np.abs(first.liggghts_centres(200, m, tmp_path) - ours) for m in drv.MODELS}
    assert np.all(gap["matched"] < gap["defaults"])
    z = [first.CENTRES.index(k) for k in ("com_M1_z", "com_M2_z")]
    assert np.all(gap["matched"][z] * 10 < gap["defaults"][z])


# ----------------------------------------------------------------------------- without it
@needs_inputs
def test_jitter_moves_every_coordinate_by_at_most_a_nanometre(tmp_path):
    """--jitter SEED: every coordinate of the data file within 1e-9 m of the file's, almost all
    moved, the same for the same seed, different for another; seed 0 writes the published
    positions exactly. Types and diameters/densities by radius (M1 = type 1, 2500 kg/m^3)."""
    radii, x = published()

    def data(seed: int, name: str) -> np.ndarray:
        work = tmp_path / name
        assert drv.main(["--prepare-only", "--jitter", str(seed), "--workdir", str(work)]) == 0
        return atoms_section(work / "particles.data")

    a, again, other, zero = data(7, "a"), data(7, "b"), data(8, "c"), data(0, "d")
    moved = a[:, 4:] - x
    assert np.max(np.abs(moved)) <= 1e-9
    assert np.max(np.abs(moved)) > 0.99e-9 and np.mean(moved != 0) > 0.999
    assert np.array_equal(a, again) and not np.array_equal(a[:, 4:], other[:, 4:])
    assert np.array_equal(zero[:, 4:], x)
    assert np.array_equal(a[:, 0], np.arange(1, 38001))
    assert np.array_equal(a[:, 1], np.where(radii == 0.001, 1, 2))
    assert np.array_equal(a[:, 2], 2 * radii)
    assert np.array_equal(a[:, 3], np.where(radii == 0.001, 2500.0, 2000.0))
    stl = drv.read_stl(tmp_path / "a" / "drum.stl")
    walls = np.loadtxt(DOSTA / "walls.txt", skiprows=1).reshape(-1, 3, 3)
    np.testing.assert_allclose(stl, walls, rtol=0, atol=1e-14)


def test_the_drum_turns_with_omega_y_minus_two_and_a_wrong_sense_is_caught():
    """rotate_y(p, omega_y t) is p + (omega x p) t for small t with omega = (0, -2, 0) (the
    bottom of the drum moves to +x, its +x side up); the mesh check tells the sense apart."""
    omega = np.array([0.0, drv.OMEGA_Y, 0.0])
    pts = np.array([[0.0, 0.01, -0.1], [0.1, -0.02, 0.0]])
    t = 1e-7
    turned = drv.rotate_y(pts, drv.OMEGA_Y * t)
    np.testing.assert_allclose(turned, pts + np.cross(omega, pts) * t, rtol=0, atol=1e-14)
    assert turned[0, 0] > 0 and turned[1, 2] > 0
    tri = np.array([[[0.1, -0.03, 0.0], [0.0, -0.03, 0.1], [0.0, 0.03, 0.1]]])
    right = drv.rotate_y(tri, -0.01)
    assert drv.mesh_distance(right, drv.rotate_y(tri, -0.01)) == 0.0
    assert drv.mesh_distance(right, drv.rotate_y(tri, 0.01)) > 1e-3
    assert drv.mesh_distance(np.roll(right, 1, axis=1), right) == 0.0  # vertex order is cyclic


@needs_inputs
def test_a_bead_outside_the_turned_drum_is_caught():
    """The published bed is inside walls.txt's drum (deepest overlap 1.917 um with a side
    facet, found separately facet by facet: the bed was settled in this drum); the bed turned
    with the drum too; one bead moved 0.5 mm past the side wall or an end plate is counted
    outside."""
    radii, x = published()
    tris = np.loadtxt(DOSTA / "walls.txt", skiprows=1).reshape(-1, 3, 3)
    outside, overlap = drv.wall_penetration(x, radii, tris, 0.0)
    assert outside == 0 and overlap == pytest.approx(1.9169e-6, abs=1e-10)
    assert drv.wall_penetration(drv.rotate_y(x, 0.3), radii, tris, 0.3)[0] == 0
    for bad in ([0.0, 0.0, -0.1005], [0.0, 0.0305, -0.05]):
        moved = x.copy()
        moved[17] = bad
        assert drv.wall_penetration(moved, radii, tris, 0.0)[0] == 1


@needs_inputs
@pytest.mark.parametrize(
    "extra, message",
    [
        ([], "exists (pass --force"),
        (["--variant", "soft", "--duration", "0.005"], "not a whole number of time steps"),
    ],
)
def test_bad_requests_stop_with_one_line_and_touch_nothing(tmp_path, capsys, extra, message):
    """An existing CSV is not overwritten without --force; a duration that is not whole steps of
    the soft dt (1.6e-5 s) is refused; both before LIGGGHTS starts, with one line on stderr."""
    out = tmp_path / "keep.csv"
    out.write_text("mine\n")
    assert drv.main([*extra, "-o", str(out), "--workdir", str(tmp_path / "w")]) == 1
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert out.read_text() == "mine\n" and not out.with_suffix(".json").exists()
    assert not (tmp_path / "w" / "log.dosta").exists()


@pytest.mark.parametrize("every", [1, 10, 250, 1000, 6250, 125000, 997])
def test_the_timestep_check_prints_at_the_output_steps(every):
    # thermo prints at every output step the check's values: LIGGGHTS refuses a check whose
    # steps are not among them ("Thermo and fix not computed at compatible times"), which
    # the 5 s soft run (6250 steps per output) hit with a check every 1000 steps.
    check = drv._check_interval(every)
    assert every % check == 0 and 1 <= check <= 1000
    assert check == max(d for d in range(1, 1001) if every % d == 0)


@needs_inputs
def test_the_end_discs_close_the_drum_edge_to_edge():
    # walls.txt holds the side wall's plates only (every vertex 0.100 or 0.102 m from the
    # axis): the flat end walls at y = +-0.03 m are two fans whose rims are the plates' inner
    # corners, so together they close the drum.
    triangles = np.loadtxt(DOSTA / "walls.txt", skiprows=1).reshape(-1, 3, 3)
    assert np.hypot(triangles[..., 0], triangles[..., 2]).min() > 0.0999
    discs = drv.end_discs(triangles)
    assert discs.shape == (200, 3, 3)
    assert np.array_equal(np.unique(discs[..., 1]), [-0.03, 0.03])
    rims = discs[:, 1:].reshape(-1, 3)
    corners = triangles.reshape(-1, 3)
    inner = corners[(np.abs(np.abs(corners[:, 1]) - 0.03) < 1e-9)
                    & (np.hypot(corners[:, 0], corners[:, 2]) < 0.1001)]  # fmt: skip
    assert {tuple(p) for p in rims} == {tuple(p) for p in inner}
    area = 0.5 * np.linalg.norm(np.cross(discs[:, 1] - discs[:, 0], discs[:, 2] - discs[:, 0]),
                                axis=1).sum()  # fmt: skip
    # two 100-gons of circumradius 0.1 m
    assert area == pytest.approx(2 * 0.5 * 100 * 0.1**2 * np.sin(2 * np.pi / 100), rel=1e-5)


@needs_liggghts
def test_a_moving_start_reaches_liggghts_with_its_velocities_and_spins(tmp_path):
    """write_data's Velocities section (the cost benchmark's start from a flowing bed):
    LIGGGHTS's kinetic energy at step 0 is numpy's of the given velocities, and the spins
    are read (a bead spinning alone in the air keeps its spin)."""
    radii = np.array([0.001, 0.002, 0.001])
    x = np.array([[0.0, 0.0, -0.05], [0.02, 0.0, -0.05], [-0.02, 0.01, 0.0]])
    v = np.array([[0.1, 0.0, 0.0], [0.0, -0.2, 0.05], [0.0, 0.0, 0.0]])
    w = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [3.0, -1.0, 2.0]])
    types = drv.bead_types(radii)
    work = tmp_path / "w"
    dt = drv.VARIANTS["soft"].dt
    drv.run(drv.parse_args(["--variant", "soft", "--duration", repr(4 * dt),
                            "--output-every", repr(4 * dt), "--restart-every", "0",
                            "-o", str(tmp_path / "o.csv"), "--workdir", str(work),
                            "--prepare-only"]))  # fmt: skip
    drv.write_data(work / "particles.data", x, types, radii, v, w)
    text = (work / "particles.data").read_text()
    assert "\nVelocities\n" in text and "\n3 0 0 0 3 -1 2" in text
    (work / "in.dosta").write_text(
        (work / "in.dosta").read_text().replace("run 4", "compute spin all property/atom omegax "
                                                "omegay omegaz\ndump s all custom 4 s.dump id "
                                                "c_spin[1] c_spin[2] c_spin[3]\nrun 4")
    )  # fmt: skip
    log = drv.launch(work / "in.dosta", 1, work)
    ke0 = next(float(line.split()[2]) for line in log.splitlines()
               if line.split()[:2] == ["0", "3"])  # fmt: skip
    mass = 4 / 3 * np.pi * radii**3 * np.array([drv.DENSITY[int(t)] for t in types])
    assert ke0 == pytest.approx(0.5 * np.sum(mass * np.sum(v**2, axis=1)), rel=1e-6)
    rows = (work / "s.dump").read_text().split("ITEM: ATOMS")[-1].split("\n")[1:]
    spins = {int(r.split()[0]): [float(c) for c in r.split()[1:]] for r in rows if r.strip()}
    np.testing.assert_allclose(spins[3], [3.0, -1.0, 2.0], rtol=1e-12)
    with pytest.raises(ValueError, match="velocities need spins"):
        drv.write_data(work / "x.data", x, types, radii, v)


def test_each_model_sets_its_keywords_on_the_pairs_and_the_walls():
    """matched: no tangential dashpot and a clamped normal force between beads and at the
    meshes (wall/gran takes them after the meshes); defaults: LIGGGHTS's own (no keyword); a
    continuation deck keeps its model."""
    v = drv.VARIANTS["soft"]
    for model, keywords in (("matched", " tangential_damping off limitForce on"), ("defaults", "")):
        assert drv.MODELS[model] == keywords
        for deck in (
            drv.deck(v, 300, 50, 1, 100, model=model),
            drv.deck(v, 300, 50, 1, 100, ("restart_a.bin", 100), 1, model),
        ):
            lines = deck.splitlines()
            assert f"pair_style gran model hertz tangential history{keywords}" in lines
            walls = [line for line in lines if line.startswith("fix walls all wall/gran")]
            assert walls == [
                "fix walls all wall/gran model hertz tangential history mesh n_meshes 2 meshes "
                f"drum ends{keywords}"
            ]


def test_a_run_recorded_before_the_model_setting_had_liggghts_defaults():
    """A run.json without "model" (the runs before --model) resumes only as --model defaults."""
    old = {"variant": "soft", "dt": 1.6e-5, "ranks": 1}
    new = {key: old.get(key) for key in drv.SETTINGS}
    assert drv.settings_mismatch(old, {**new, "model": "defaults"}) is None
    assert "--model 'defaults' (asked 'matched')" in drv.settings_mismatch(
        old, {**new, "model": "matched"}
    )
