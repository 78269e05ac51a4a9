"""Smoke test of benchmarks/drum_throughput.py: it runs on a tiny drum, prints its table and
writes valid JSON. No timing is asserted (a benchmark is not a test)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from subprocess_env import python_path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "drum_throughput.py"


def load_benchmark(relative: str):
    """A benchmark script (path under benchmarks/) as a module, for its pure functions."""
    import importlib.util

    path = ROOT / "benchmarks" / relative
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_drum_throughput_runs_on_a_tiny_drum(tmp_path):
    out = tmp_path / "result.json"
    env = dict(os.environ)
    env.setdefault("OMP_WAIT_POLICY", "passive")  # idle threads must not spin on a busy machine
    env["PYTHONPATH"] = python_path()
    proc = subprocess.run(
        [
            sys.executable,
            str(SCRIPT),
            "--sizes",
            "tiny",
            "--threads",
            "1,2",
            "--steps",
            "200",
            "--repeats",
            "2",
            "--warmup",
            "50",
            "--cache-dir",
            str(tmp_path / "cache"),
            "--json",
            str(out),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "median p-steps/s" in proc.stdout
    assert "ns/p-step" in proc.stdout
    assert (tmp_path / "cache" / "tiny_stiff.npz").exists()

    doc = json.loads(out.read_text())
    results = doc["results"]
    assert [r["threads"] for r in results] == [1, 2]
    for r in results:
        assert r["size"] == "tiny"
        assert 100 <= r["n_particles"] <= 1000
        assert r["steps"] == 200 and r["repeats"] == 2
        assert len(r["rates"]) == 2
        assert all(rate > 0 for rate in r["rates"])
        assert min(r["rates"]) <= r["median_rate"] <= max(r["rates"])
        assert r["k_n"] == 6.0e4 and r["dt"] == 1.0e-6
        assert r["contacts"] > 0  # the bed is settled, not a gas
        assert sum(r["engine_bytes_per_particle"].values()) > 0
        # the table has one row per case
        assert any(
            line.split()[:2] == [str(r["n_particles"]), str(r["threads"])]
            for line in proc.stdout.splitlines()
        )
    assert "machine" in doc and "summary" in doc


def test_peers_ratios_pool_the_runs_of_all_rounds():
    """run_peers.py --rounds: each (code, cores) is the median of all its runs; the ratios of
    one round use that round's runs only."""
    run_peers = load_benchmark("peers/run_peers.py")
    rates = {  # (code, cores): runs of round 0, runs of round 1
        ("tumbler", 1): ([10.0, 11.0, 12.0], [8.0, 9.0, 13.0]),
        ("tumbler", 2): ([20.0, 21.0, 22.0], [16.0, 17.0, 18.0]),
        ("lammps", 1): ([3.0, 3.5, 4.0], [2.0, 2.5, 3.0]),
        ("lammps", 2): ([6.0, 6.5, 7.0], [5.0, 5.5, 6.0]),
        ("liggghts", 1): ([4.0, 4.0, 5.0], [3.0, 3.2, 3.4]),
        ("liggghts", 2): ([7.0, 8.0, 9.0], [1.0, 2.0, 3.0]),
    }
    results = [
        {"code": code, "cores": cores, "round": k, "rates": runs[k]}
        for (code, cores), runs in rates.items()
        for k in (0, 1)
    ]
    table = run_peers.pooled_medians(results)
    assert table[("tumbler", 1)] == 10.5  # median of 8, 9, 10, 11, 12, 13
    assert table[("liggghts", 2)] == 5.0  # median of 1, 2, 3, 7, 8, 9
    codes = ["tumbler", "lammps", "liggghts"]
    pooled = run_peers.throughput_ratios(results, codes)
    assert pooled["tumbler/fastest peer 1 core(s)"] == 10.5 / 3.7  # liggghts 3.7, lammps 3.0
    assert pooled["tumbler/fastest peer 2 core(s)"] == 19.0 / 6.0  # lammps 6.0, liggghts 5.0
    assert pooled["tumbler 2 threads / 1 thread"] == 19.0 / 10.5
    first = run_peers.throughput_ratios([r for r in results if r["round"] == 0], codes)
    assert first["tumbler/lammps 1 core(s)"] == 11.0 / 3.5
    assert first["tumbler/fastest peer 2 core(s)"] == 21.0 / 8.0  # liggghts in round 0


def test_liggghts_drum_mesh_never_cuts_into_the_true_cylinder(tmp_path):
    """The peers' STL drum: every strip's midline on the cylinder of radius R and its edges
    outside it by R (1/cos(pi/n) - 1), so a bed prepared against the true cylinder is nowhere
    compressed by the mesh (a mesh a few um inside it blows the bed apart)."""
    import math

    import numpy as np

    decks = load_benchmark("peers/decks.py")
    radius, length, segments = 0.035, 0.025, 90
    path = tmp_path / "drum.stl"
    decks.write_cylinder_stl(path, radius, length, segments)
    lines = path.read_text().splitlines()
    vertices = np.array([[float(v) for v in ln.split()[1:]] for ln in lines if "vertex" in ln])
    normals = np.array([[float(v) for v in ln.split()[2:]] for ln in lines if "facet normal" in ln])
    assert len(normals) == 2 * segments and len(vertices) == 6 * segments
    triangles = vertices.reshape(-1, 3, 3)
    # distance of each triangle's plane from the axis, along its inward normal
    plane_distance = -np.einsum("ij,ij->i", triangles[:, 0, :], normals)
    np.testing.assert_allclose(plane_distance, radius, rtol=1e-9)
    vertex_radius = np.hypot(vertices[:, 0], vertices[:, 1])
    np.testing.assert_allclose(vertex_radius, radius / math.cos(math.pi / segments), rtol=1e-9)
    assert np.allclose(np.abs(vertices[:, 2]), 0.5 * length)
    # the normals point to the axis: towards the beds
    centres = triangles.mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", centres[:, :2], normals[:, :2]) < 0)


def test_ab_compare_alternates_the_order_and_ratios_are_per_round():
    """benchmarks/ab_compare.py: every build runs first in half of the rounds, and each round's
    ratios are to the first build's run of that same round."""
    ab = load_benchmark("ab_compare.py")
    orders = [ab.order_of_round(k, 3) for k in range(4)]
    assert orders == [[0, 1, 2], [2, 1, 0], [0, 1, 2], [2, 1, 0]]
    firsts = [o[0] for o in orders]
    assert firsts.count(0) == firsts.count(2) == 2
    rates = [[10.0, 11.0, 9.0], [8.0, 9.0, 8.0]]
    assert ab.round_ratios(rates) == [[1.0, 1.1, 0.9], [1.0, 9.0 / 8.0, 1.0]]


def test_ab_compare_passes_the_flowing_bed_and_the_skin_on_to_quick_rate():
    """benchmarks/ab_compare.py --from RUN --from-time T --skin S: each run of quick_rate.py
    starts from that frame with that skin; without them, from its own default bed."""
    ab = load_benchmark("ab_compare.py")
    base = ["--case", "dosta-soft", "--steps", "500"]
    cmd = ab.quick_rate_command(ab.parse_args([*base, "a", "b"]))
    assert "--from" not in cmd and "--skin" not in cmd
    cmd = ab.quick_rate_command(
        ab.parse_args([*base, "--from", "run.h5", "--from-time", "1.5", "--skin", "5e-4", "a", "b"])
    )
    assert cmd[cmd.index("--from") + 1] == "run.h5"
    assert float(cmd[cmd.index("--from-time") + 1]) == 1.5
    assert float(cmd[cmd.index("--skin") + 1]) == 5e-4
    assert cmd[cmd.index("--case") + 1] == "dosta-soft"


def test_quick_rate_runs_both_variants_of_the_dosta_benchmark():
    """benchmarks/quick_rate.py --case dosta-soft / dosta-stiff: the drivers' soft variant
    (dt 1.6e-5 s) and the published case (dt 8e-7 s, the faceted drum), as ab_compare.py
    accepts them."""
    from tumbler.presets.config import Config

    qr = load_benchmark("quick_rate.py")
    dts = {case: Config.from_toml(path).dt for case, path in qr.DOSTA.items()}
    assert dts == {"dosta-soft": pytest.approx(1.6e-5), "dosta-stiff": pytest.approx(8e-7)}
    assert Path(Config.from_toml(qr.DOSTA["dosta-stiff"]).mesh.file).name == "walls.txt"
    ab = load_benchmark("ab_compare.py")
    cmd = ab.quick_rate_command(ab.parse_args(["--case", "dosta-stiff", "a", "b"]))
    assert cmd[cmd.index("--case") + 1] == "dosta-stiff"


def test_ab_compare_side_by_side_swaps_the_cpus_every_round():
    """benchmarks/ab_compare.py --side-by-side: the two builds of a round run on different CPUs,
    and each build runs on each CPU in half of the rounds."""
    ab = load_benchmark("ab_compare.py")
    cpus = [ab.cpus_of_round(k) for k in range(4)]
    assert all(sorted(c) == [0, 1] for c in cpus)
    assert [c[0] for c in cpus] == [0, 1, 0, 1]


def test_thread_scaling_alternates_which_simulation_runs_first():
    """benchmarks/thread_scaling.py: each thread count runs first in half of the chunks."""
    ts = load_benchmark("thread_scaling.py")
    orders = [ts.chunk_order(k, 2) for k in range(4)]
    assert orders == [[0, 1], [1, 0], [0, 1], [1, 0]]
