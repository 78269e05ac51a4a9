"""Smoke test of benchmarks/drum_throughput.py: it runs on a tiny drum, prints its table and
writes valid JSON. No timing is asserted (a benchmark is not a test)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from subprocess_env import python_path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "drum_throughput.py"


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
        assert any(line.split()[:2] == [str(r["n_particles"]), str(r["threads"])]
                   for line in proc.stdout.splitlines())  # fmt: skip
    assert "machine" in doc and "summary" in doc
