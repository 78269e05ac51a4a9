"""``engine.skin``: the Verlet list's skin as a config key. It changes which pairs the list
holds and how often it is rebuilt, never the contacts: runs with different skins agree to
round-off."""

from __future__ import annotations

import numpy as np
import pytest

import tumbler
from tumbler.presets import Config, ConfigError
from tumbler.presets.keys import KEYS

from .conftest import small_config


def _moved(skin: float | None, steps: int = 1500) -> tuple[np.ndarray, np.ndarray, int]:
    """Positions and velocities (by id) of the small drum after ``steps`` steps from its
    fill, and the pairs its Verlet list holds."""
    cfg = small_config()
    cfg.engine.skin = skin
    sim = tumbler.from_config(cfg.validate(), threads=1).simulation
    sim.step(steps)
    order = np.argsort(np.asarray(sim.ids))
    return sim.positions[order], sim.velocities[order], len(sim._engine.list_pairs())


def test_the_skin_changes_the_list_not_the_motion():
    auto_x, auto_v, auto_pairs = _moved(None)  # 0.2 x the smallest radius: 0.2 mm
    wide_x, wide_v, wide_pairs = _moved(7.0e-4)
    same_x, _, same_pairs = _moved(2.0e-4)  # the automatic skin, given
    np.testing.assert_array_equal(same_x, auto_x)  # bitwise: the same list
    assert same_pairs == auto_pairs
    assert wide_pairs > 1.3 * auto_pairs  # pairs within 2 R + 0.7 mm instead of 2 R + 0.2 mm
    # the beads fall and pack for 1500 steps (0.03 s): the same motion to round-off, grown by
    # the packing's collisions (3.7e-12 m measured); a contact missed or found late would move
    # beads by a fraction of their overlaps, micrometres
    assert np.abs(wide_x - auto_x).max() < 1e-10  # [m]
    assert np.abs(wide_v - auto_v).max() < 1e-7  # [m/s]
    assert np.abs(auto_v).max() > 0.05  # the beads did move


def test_the_skin_key_is_checked_and_round_trips(tmp_path):
    cfg = small_config()
    assert cfg.engine.skin is None and "skin" not in cfg.to_toml()  # the default: automatic
    cfg.engine.skin = 5e-4
    text = cfg.validate().to_toml()
    assert "skin = 0.0005" in text
    path = tmp_path / "c.toml"
    path.write_text(text)
    assert Config.from_toml(path).engine.skin == 5e-4
    assert tumbler.experiment.build(Config.from_toml(path))._engine.skin == 5e-4
    for bad in (0.0, -1e-4, 0.2, float("nan"), "wide", True):
        cfg.engine.skin = bad
        with pytest.raises(ConfigError, match=r"engine.skin must be a number in \(0, 0.1\]"):
            cfg.validate()
    assert (
        KEYS["engine.skin"].unit == "m" and "0.2 x the smallest radius" in KEYS["engine.skin"].none
    )


def test_a_skin_too_wide_for_the_periodic_axis_is_refused_before_the_fill():
    cfg = small_config()  # L = 8 mm, R_max = 1.5 mm: room for a skin below 1 mm
    cfg.engine.skin = 1.5e-3
    with pytest.raises(ConfigError, match=r"must exceed 2 \(2 R_max \+ skin\) = 0.009 m "
                       r"\(skin: engine.skin\)"):  # fmt: skip
        cfg.validate()


def test_a_skin_wider_than_the_largest_bead_is_refused():
    """A skin of centimetres would list every bead with every other: refused by name."""
    cfg = small_config()
    cfg.drum.end_walls = True  # no periodic axis to catch it first
    cfg.engine.skin = 3.0e-3  # the largest diameter: accepted
    cfg.validate()
    cfg.engine.skin = 0.05
    with pytest.raises(ConfigError, match=r"engine.skin = 0.05 m is wider than the largest "
                       r"bead's diameter \(0.003 m\)"):  # fmt: skip
        cfg.validate()
