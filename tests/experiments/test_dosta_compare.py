"""benchmarks/peers/dosta_compare.py on synthetic runs with known answers: the benchmark's
observables from tumbler's frame, the spread of one code's runs and the difference of the codes'
mean curves, the CSV round trip and the command's errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from reproduction_scripts import load_script

ROOT = Path(__file__).resolve().parents[2]


dc = load_script("dosta_compare", "benchmarks/peers")


def test_observables_in_the_benchmarks_frame():
    # Benchmark frame (x_b, y_b, z_b) = (-x, z, y) of tumbler's. Four beads: an M1 at
    # x_b > 0, z_b > 0 (zone 1), an M1 at x_b < 0, z_b < 0 (zone 2), an M2 in zone 2, an M2 in
    # neither (x_b > 0, z_b < 0).
    b = np.array(
        [[0.01, 0.002, 0.02], [-0.01, 0.0, -0.03], [-0.02, 0.01, -0.01], [0.03, 0.0, -0.02]]
    )
    tumbler_frame = np.stack([-b[:, 0], b[:, 2], b[:, 1]], axis=1)
    radii = np.array([0.001, 0.001, 0.002, 0.002])
    row = dc.observables(np.array([0.5]), tumbler_frame[None], radii)[0]
    got = dict(zip(dc.COLUMNS, row, strict=True))
    assert (got["zone1_M1"], got["zone1_M2"], got["zone2_M1"], got["zone2_M2"]) == (1, 0, 1, 1)
    assert got["com_M1_x"] == pytest.approx(0.0) and got["com_M1_z"] == pytest.approx(-0.005)
    assert got["com_M2_y"] == pytest.approx(0.005) and got["time"] == 0.5


def run(offset: float, times: np.ndarray | None = None) -> np.ndarray:
    times = np.arange(0, 0.5, 0.1) if times is None else times
    r = np.zeros((len(times), len(dc.COLUMNS)))
    r[:, 0] = times
    r[:, 1:] = 100.0 + offset
    return r


def test_spread_and_difference(tmp_path):
    liggghts = [run(0.0), run(2.0), run(1.0)]  # spread 2
    tumbler = [run(3.0), run(3.5, times=np.arange(0, 0.7, 0.1))]  # spread 0.5, mean 3.25
    times, result = dc.compare(liggghts, tumbler)
    assert np.allclose(times, [0, 0.1, 0.2, 0.3, 0.4])
    r = result["zone1_M1"]
    assert r["spread_liggghts"] == pytest.approx(2.0) and r["spread_tumbler"] == pytest.approx(0.5)
    assert r["difference"] == pytest.approx(2.25) and not r["within"]
    # the CSV round trip and the command
    paths = []
    for k, x in enumerate([*liggghts, *tumbler]):
        p = tmp_path / f"r{k}.csv"
        np.savetxt(p, x, delimiter=",", header=",".join(dc.COLUMNS), comments="")
        assert np.array_equal(dc.read_csv(p), x)
        paths.append(str(p))
    assert dc.main(["--liggghts", *paths[:3], "--tumbler", *paths[3:],
                    "--plot", str(tmp_path / "f.png")]) == 0  # fmt: skip
    assert (tmp_path / "f.png").stat().st_size > 0
    assert (
        dc.main(
            ["--liggghts", *paths[:3], "--tumbler", *paths[3:], "--plot", str(tmp_path / "f.png")]
        )
        == 1
    )  # fmt: skip  (exists)
    bad = tmp_path / "bad.csv"
    bad.write_text("time,zone1_M1\n0,1\n")
    assert dc.main(["--liggghts", str(bad), "--tumbler", paths[3]]) == 1


def test_how_often_each_run_is_an_extreme():
    """Offsets 0, 1, 2 at every time: the middle run is never the largest or smallest, the
    outer two always; a run tied with the largest counts as an extreme too. The first output
    (the shared start) is left out: a run that differs only there is never an extreme."""
    low, mid, high = run(0.0), run(1.0), run(2.0)
    mid[0, 1:] = 50.0  # the smallest at t = 0 only
    got = dc.extreme_fractions([mid], [low, high])
    assert got["zone1_M1"] == [0.0, 1.0, 1.0] and set(got) == set(dc.COLUMNS[1:])
    got = dc.extreme_fractions([run(2.0)], [low, high])
    assert got["com_M2_z"] == [1.0, 1.0, 1.0]
    # half the times: the middle run swaps with the highest
    swap = run(1.0)
    swap[3:, 1:] = 103.0
    assert dc.extreme_fractions([swap], [low, high])["com_M1_x"] == [0.5, 1.0, 0.5]
    with pytest.raises(ValueError, match="no output time after the first"):
        dc.extreme_fractions([run(0.0, np.array([0.0]))], [run(1.0, np.array([0.0]))])


def test_a_tumbler_table_round_trips(tmp_path):
    """--table writes each tumbler run's observables in the benchmark's frame, read back
    exactly (counts as integers, times and centres to the last digit); it never replaces a
    file, and takes one CSV per tumbler run."""
    x = run(0.0)
    x[:, 5:] = np.random.default_rng(3).normal(0.0, 0.05, (len(x), len(dc.COLUMNS) - 5))
    x[:, 0] = [0.0, 0.10000000000000808, 0.2, 0.30000000000001, 0.4]
    source = tmp_path / "t.csv"
    np.savetxt(source, x, delimiter=",", header=",".join(dc.COLUMNS), comments="", fmt="%.17g")
    out = tmp_path / "table.csv"
    assert dc.main(["--liggghts", str(source), "--tumbler", str(source), "--table", str(out)]) == 0
    assert np.array_equal(dc.read_csv(out), x)
    assert out.read_text().splitlines()[1].split(",")[1] == "100"  # a count as an integer
    before = out.read_bytes()
    assert dc.main(["--liggghts", str(source), "--tumbler", str(source), "--table", str(out)]) == 1
    assert out.read_bytes() == before
    with pytest.raises(SystemExit):
        dc.main(["--liggghts", str(source), "--tumbler", str(source), "--table", str(out), "x"])


def test_the_cost_benchmarks_frame_map_is_the_comparisons_and_a_rotation():
    """dosta_cost.start_state takes a tumbler frame into the benchmark's frame as
    dosta_compare does (x_b = -x, y_b = z, z_b = y); a proper rotation, so spins follow."""
    cost = load_script("dosta_cost", "benchmarks/peers")
    p = np.array([[0.01, -0.02, 0.003], [-0.05, 0.04, -0.02]])
    np.testing.assert_array_equal(
        p @ cost.TO_BENCHMARK.T, np.stack([-p[:, 0], p[:, 2], p[:, 1]], 1)
    )
    assert np.linalg.det(cost.TO_BENCHMARK) == pytest.approx(1.0)
    assert math.degrees(cost.PLATE_PERIOD) == pytest.approx(3.6)


def test_the_cost_runs_both_codes_of_a_variant_at_one_time_step():
    """dosta_cost's tumbler config of each variant steps at the LIGGGHTS driver's dt for that
    variant, with the same materials' Young's moduli: the two codes are timed on one case."""
    import tomllib

    cost = load_script("dosta_cost", "benchmarks/peers")
    driver = load_script("dosta_liggghts", "benchmarks/peers")
    assert set(cost.CONFIGS) == {"soft", "stiff"} <= set(driver.VARIANTS)
    for name, path in cost.CONFIGS.items():
        cfg = tomllib.loads(path.read_text())
        variant = driver.VARIANTS[name]
        assert cfg["dt"] == pytest.approx(variant.dt, rel=1e-12)
        youngs = tuple(cfg["materials"][m]["youngs_modulus"] for m in ("M1", "M2", "steel"))
        assert youngs == pytest.approx(variant.youngs, rel=1e-12)


@pytest.mark.parametrize(
    "sidecar", sorted((ROOT / "benchmarks/results/dosta2024").glob("liggghts_*.json")),
    ids=lambda p: p.stem,
)  # fmt: skip
def test_each_committed_liggghts_run_holds_every_row_its_sidecar_promises(sidecar):
    """A finished run's CSV has a row every output from 0 to its duration (rows = duration /
    (dt x output_every) + 1, none missing or repeated) and its sidecar's row count; a partial
    one says so and holds the rows it names."""
    import json

    meta = json.loads(sidecar.read_text())
    table = dc.read_csv(sidecar.with_suffix(".csv"))
    assert len(table) == meta["rows"]
    if meta.get("complete", True) is False:
        assert table[-1, 0] == pytest.approx(meta["last_time"])
        return
    every = meta["dt"] * meta["output_every_steps"]
    expected = np.arange(round(meta["duration_s"] / every) + 1) * every
    assert np.allclose(table[:, 0], expected, atol=1e-9)
    assert meta["warnings"] == [] and meta["atoms_end"] == 38000
