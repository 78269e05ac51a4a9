"""The default rolling law is the paper's own-spin form (docs/reproduction.md, "Fig. 12"). Every
run made before had the relative law, and whatever recorded such a run without naming its law
(a run file's contact parameters, its stored config, a figure's ``<case>.config.toml``) is read
as the relative law: old files resume as what they were and old tables keep standing for their
cases, while a config a user writes without the key gets the new default."""

from __future__ import annotations

import dataclasses
import shutil

import h5py
import numpy as np
import pytest

import tumbler
from tumbler.continuation import resume
from tumbler.io import load_checkpoint, read_checkpoint
from tumbler.presets import Config

from .conftest import small_config


def _without_law(text: str) -> str:
    """A config's TOML as tumbler wrote it while the relative law was the default: the key
    left out."""
    lines = text.splitlines()
    kept = [line for line in lines if not line.startswith("rolling_law")]
    assert len(kept) == len(lines) - 1
    return "\n".join(kept) + "\n"


def test_the_default_is_the_papers_own_spin_law():
    assert tumbler.ContactParams().rolling_law == "own_spin"
    assert tumbler.ContactParams.paper().rolling_law == "own_spin"
    assert tumbler.ContactParams().to_core().rolling_law == "own_spin"
    assert tumbler._core.ContactParams().rolling_law == "own_spin"
    assert tumbler.presets.paper().contact.rolling_law == "own_spin"


@pytest.mark.parametrize("law", ["own_spin", "relative"])
def test_a_config_names_its_law_and_reads_back_as_it(law):
    cfg = small_config()
    cfg.contact.rolling_law = law
    text = cfg.to_toml()
    assert f'rolling_law = "{law}"' in text
    assert Config.from_toml_string(text) == cfg
    assert Config.from_record(text) == cfg


def test_a_record_without_the_law_is_relative_and_a_users_config_own_spin():
    text = _without_law(small_config().to_toml())
    assert Config.from_toml_string(text).contact.rolling_law == "own_spin"  # written by a user
    recorded = Config.from_record(text)  # recorded with a past run
    assert recorded.contact.rolling_law == "relative"
    assert dataclasses.replace(recorded.contact, rolling_law="own_spin") == small_config().contact
    minimal = 'name = "old"\n[drum]\ndiameter = 0.04\nlength = 0.008\n'  # no [contact]
    assert Config.from_record(minimal).contact.rolling_law == "relative"
    assert Config.from_toml_string(minimal).contact.rolling_law == "own_spin"


def _as_written_before(path) -> None:
    """Make the file of a relative-law run look as tumbler wrote it before the law could be
    chosen: no ``rolling_law`` attribute in parameters/contact, no key in the stored config."""
    with h5py.File(path, "r+") as f:
        del f["parameters/contact"].attrs["rolling_law"]
        par = f["parameters"]
        par.attrs["config_toml"] = _without_law(str(par.attrs["config_toml"]))


@pytest.fixture(scope="module")
def relative_run(tmp_path_factory, settled_state):
    """A 0.04 s run of the settled bed with the relative law and r0 = 0.1 mm (so that the law
    matters), its file."""
    cfg = small_config()
    cfg.contact.rolling_law = "relative"
    cfg.contact.rolling_r0 = 1.0e-4
    cfg.run.duration = 0.08
    experiment = tumbler.from_config(cfg, threads=1, fill=False)
    s = settled_state
    experiment.simulation.add_particles(s.positions, s.radii, s.species,
                                        velocities=s.velocities,
                                        angular_velocities=s.angular_velocities)  # fmt: skip
    path = tmp_path_factory.mktemp("relative") / "run.h5"
    experiment.run(0.04, sample_interval=0.02, output=path, progress=False)
    return path


def test_a_file_written_before_resumes_with_the_relative_law(relative_run, tmp_path):
    """The old-looking copy reads as the relative law (checkpoint and config) and its resume
    ends bitwise like the original's; the same copy resumed as if it were own-spin would
    differ (so the check can fail)."""
    current = shutil.copy(relative_run, tmp_path / "current.h5")
    old = shutil.copy(relative_run, tmp_path / "old.h5")
    _as_written_before(old)
    assert load_checkpoint(old).contact.rolling_law == "relative"
    assert Config.from_trajectory(old).contact.rolling_law == "relative"
    resume(current, progress=False)
    resume(old, progress=False, config=Config.from_trajectory(relative_run))
    a, b = read_checkpoint(current)[0], read_checkpoint(old)[0]
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.angular_velocities, b.angular_velocities)
    assert load_checkpoint(old).contact.rolling_law == "relative"  # and still reads so

    wrong = load_checkpoint(relative_run)
    wrong.contact = dataclasses.replace(wrong.contact, rolling_law="own_spin")
    right = load_checkpoint(relative_run)
    wrong.step(500)
    right.step(500)
    assert not np.array_equal(wrong.angular_velocities, right.angular_velocities)


def test_a_resume_with_the_new_default_is_refused_naming_the_law(relative_run, tmp_path):
    """A user's config without the key (now own-spin) does not continue a relative-law file
    written before: the difference is named."""
    old = shutil.copy(relative_run, tmp_path / "old.h5")
    _as_written_before(old)
    users = Config.from_toml_string(_without_law(Config.from_trajectory(relative_run).to_toml()))
    with pytest.raises(
        ValueError, match=r"contact\.rolling_law = 'own_spin' \(the file: 'relative'\)"
    ):
        resume(old, progress=False, config=users)


def test_without_rolling_resistance_the_law_alone_is_no_difference(relative_run, tmp_path):
    """At r0 = 0 the two laws are one model (no rolling torque): a file written before, of a
    run without rolling resistance, continues under a user's config of today (own spin), and a
    sweep takes its record for the case; with r0 > 0 the same difference is refused."""
    from tumbler.sweeps import config_mismatch

    cfg = small_config()
    cfg.contact.rolling_r0 = 0.0
    cfg.run.duration = 0.04
    experiment = tumbler.from_config(cfg, threads=1)
    experiment.settle(max_time=0.05)
    path = tmp_path / "no_rolling.h5"
    experiment.run(0.02, sample_interval=0.02, output=path, progress=False)
    _as_written_before(path)
    assert Config.from_trajectory(path).contact.rolling_law == "relative"
    resume(path, until=0.04, progress=False, config=cfg)  # cfg: own spin, the default
    assert tumbler.open(path).status == "complete"

    recorded = Config.from_trajectory(path)
    assert config_mismatch(recorded, cfg) is None
    rolling = [dataclasses.replace(c, contact=dataclasses.replace(c.contact, rolling_r0=1e-5))
               for c in (recorded, cfg)]  # fmt: skip
    assert "rolling_law" in config_mismatch(*rolling)
