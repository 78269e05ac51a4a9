"""Small, soft-spring systems so that the experiment tests stay within a few minutes."""

from __future__ import annotations

import pytest

import tumbler
from tumbler.presets import Config, DrumConfig, FillConfig, MixtureConfig, RunConfig


def small_config(
    fill: float = 0.5,
    arrangement: str = "mixed",
    seed: int = 1,
    sort_every: int | None = None,
    dt: float | None = None,
) -> Config:
    """D = 4 cm, L = 8 mm, k_n = 200 N/m: ~490 beads at f = 0.5, dt = 2.04e-5 s (982 steps per
    0.02 s sample). ``sort_every``: the engine's (None: the config default, 1000 steps)."""
    cfg = Config(
        name="test",
        seed=seed,
        drum=DrumConfig(diameter=0.04, length=0.008, rpm=15.0),
        mixture=MixtureConfig(r_small=1.0e-3, r_large=1.5e-3, small_fraction=0.5),
        fill=FillConfig(filling_fraction=fill, arrangement=arrangement, packing=0.63),
        run=RunConfig(duration=0.1, sample_interval=0.02),
    )
    cfg.contact.k_n = 200.0
    cfg.settle.max_time = 1.5
    if sort_every is not None:
        cfg.engine.sort_every = sort_every
    cfg.dt = dt
    return cfg.validate()


@pytest.fixture(scope="session")
def settled_state():
    """A settled small drum (positions, velocities) to start runs from without re-settling."""
    experiment = tumbler.from_config(small_config(), threads=1)
    experiment.settle()
    return experiment.simulation


@pytest.fixture(scope="session")
def recorded_run(tmp_path_factory):
    """A short recorded run (0.06 s, 4 frames of ~490 beads) by an author with an email: its
    HDF5 path. Read it only."""
    out = tmp_path_factory.mktemp("recorded") / "run.h5"
    experiment = tumbler.from_config(small_config(), threads=1)
    experiment.settle(max_time=0.2)
    experiment.run(0.06, sample_interval=0.02, output=out, progress=False,
                   author="Ada Lovelace <ada@example.org>")  # fmt: skip
    return out
