"""Fixtures for the analysis tests: Agg backend, seeded generators, synthetic beds."""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

# pytest runs with --import-mode=importlib: make the helper module next to this file importable.
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture
def rng():
    return np.random.default_rng(20240611)
