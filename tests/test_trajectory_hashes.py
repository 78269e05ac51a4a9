"""Refactors change no trajectory: short paper-preset and quick-preset runs (fill, settle,
rotation across sorts and list rebuilds) on 1 and 2 threads must reproduce the SHA-256 of their
state recorded before the engine and the package were reorganised (issue 16). The Hertz-Mindlin
cases (the quick preset with that law, its pair springs included) were recorded before
materials and composed laws replaced the single material (issue 33), so that the second law
is held bitwise too.

The values in tests/data/trajectory_hashes.json were the same for a -march=native (AVX2) build
and a baseline x86-64 build, so they do not depend on the CPU's vector width. A deliberate change
of the physics re-records them with ``python tests/trajectory_hashes.py --record`` and says why in
its commit.
"""

import json

import pytest
from trajectory_hashes import CASES, DATA, fingerprint

RECORDED = json.loads(DATA.read_text())


@pytest.mark.parametrize("name", sorted(CASES))
def test_trajectory_is_bitwise_unchanged(name):
    got = fingerprint(name)
    want = RECORDED[name]
    assert got["n_particles"] == want["n_particles"]
    assert got["step"] == want["step"]
    assert got["dt"] == want["dt"]
    assert got["sha256"] == want["sha256"], f"{name}: the trajectory changed bitwise"
