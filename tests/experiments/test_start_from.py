"""Starting from another run's bed (issue 31): ``tumbler run CONFIG --from RUN.h5`` and
``tumbler.from_config(cfg, start_from=...)`` take the beads of a frame of another run (at rest
unless asked for its velocities), apply the new config's rotation and contact law, skip the
fill and the settling, and record where the bed came from."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

import tumbler
from tumbler.cli import main
from tumbler.experiment import load
from tumbler.io import Trajectory
from tumbler.presets import Config
from tumbler.recording import usable_filling_fraction

from .conftest import small_config


@pytest.fixture(scope="module")
def settled(tmp_path_factory):
    """A small bed filled, settled and run for 0.04 s (frames at 0, 0.02, 0.04 s): its file."""
    out = tmp_path_factory.mktemp("settled") / "settled.h5"
    experiment = tumbler.from_config(small_config(), threads=1)
    experiment.settle(max_time=0.2)
    experiment.run(0.04, sample_interval=0.02, output=out, progress=False)
    return out


def _by_id(sim, values):
    return np.asarray(values)[np.argsort(sim.ids)]


def test_a_run_from_the_last_frame_of_another_with_new_rpm_and_friction(settled, tmp_path, capsys):
    cfg = small_config(seed=7)
    cfg.mixture.small_fraction = 0.3  # not the bed's: the bed's mixture is the file's
    cfg.write_toml(tmp_path / "case.toml")
    out = tmp_path / "case.h5"
    assert main(["run", str(tmp_path / "case.toml"), "-o", str(out), "--from", str(settled),
                 "--set", "drum.rpm=30", "--set", "contact.mu=0.5", "--duration", "0.04",
                 "--no-progress"]) == 0  # fmt: skip
    printed = capsys.readouterr()
    assert "no fill, no settling" in printed.out and "settled after" not in printed.out
    assert "this config's differ: mixture, seed" in printed.err  # said so
    with Trajectory(settled) as src, Trajectory(out) as run:
        last = src.n_frames - 1
        assert np.array_equal(run.position(0), src.position(last))  # bitwise
        assert not np.array_equal(run.position(run.n_frames - 1), run.position(0))  # it ran
        assert not run.velocity(0).any() and not run.angular_velocity(0).any()  # at rest
        assert src.velocity(last).any()
        for name in ("radii", "species", "masses"):
            assert np.array_equal(getattr(run, name), getattr(src, name)), name
        assert run.frame_times[0] == 0.0 and "settle" not in run.file["parameters"]
        assert run.file["parameters/drum"].attrs["rpm"] == 30.0
        assert run.file["parameters/contact"].attrs["mu"] == 0.5
        start = dict(run.file["parameters/start_from"].attrs)
        assert start["source"] == str(settled.resolve()) and start["frame"] == last
        assert start["time"] == src.frame_times[last] and not start["velocities"]
        assert start["step"] == src.beads["position/step"][last]
        assert start["source_git_commit"] == src.file["parameters"].attrs["git_commit"]
        assert start["source_created"] == src.file["parameters"].attrs["created"]
        # q's filling fraction: the one the source's settling measured, not the config's 0.5
        q = json.loads(run.file["observables/q"].attrs["parameters"])
        assert q["filling_fraction"] == usable_filling_fraction(src.settle_report.filling_fraction)
    stored, source = Config.from_trajectory(out), Config.from_trajectory(settled)
    assert stored.drum.rpm == 30.0 and stored.contact.mu == 0.5 and stored.run.duration == 0.04
    assert stored.mixture == source.mixture and stored.seed == source.seed == 1
    assert stored.fill == source.fill
    again = load(out)  # the provenance comes back with the experiment
    assert again.start_from.source == str(settled.resolve()) and again.start_from.frame == last
    code = main(["info", str(out)])
    assert code == 0 and f"started from: {settled.resolve()}, frame {last}" in (
        capsys.readouterr().out
    )


def test_a_chosen_frame_with_its_velocities(settled):
    with Trajectory(settled) as src:
        x, v, w = src.position(1), src.velocity(1), src.angular_velocity(1)
        t1 = float(src.frame_times[1])
    assert w.any()
    for choice in ({"start_frame": 1}, {"start_frame": -2}, {"start_time": t1 + 0.004}):
        e = tumbler.from_config(small_config(), start_from=settled, start_velocities=True, **choice)
        sim = e.simulation
        assert np.array_equal(_by_id(sim, sim.positions), x)
        assert np.array_equal(_by_id(sim, sim.velocities), v)
        assert np.array_equal(_by_id(sim, sim.angular_velocities), w)
        assert e.start_from.frame == 1 and e.start_from.velocities and e.fill_report is None
        assert sim.time == 0.0 and sim.step_count == 0 and not np.asarray(sim.images).any()


@pytest.mark.parametrize(
    "options, error, message",
    [
        ({"start_frame": 3}, ValueError, "holds 3 frames"),
        ({"start_frame": -4}, ValueError, "holds 3 frames"),
        ({"start_frame": 1.5}, TypeError, "start_frame must be an integer"),
        ({"start_time": 1.0}, ValueError, "start_time = 1 s is outside the frames"),
        ({"start_time": "late"}, TypeError, "start_time must be a finite number"),
        ({"start_time": 0.02, "start_frame": 1}, ValueError, "not both"),
        ({"start_velocities": "yes"}, TypeError, "start_velocities must be True or False"),
    ],
)
def test_a_bad_frame_choice_is_refused(settled, options, error, message):
    with pytest.raises(error, match=message):
        tumbler.from_config(small_config(), start_from=settled, **options)
    with pytest.raises(TypeError, match="start_from must be a run file's path"):
        tumbler.from_config(small_config(), start_from=3)


def test_frame_options_without_a_source_are_refused():
    with pytest.raises(ValueError, match="start_frame selects a frame of start_from"):
        tumbler.from_config(small_config(), start_frame=0)
    with pytest.raises(ValueError, match="start_velocities"):
        tumbler.from_config(small_config(), start_velocities=True)


@pytest.mark.parametrize(
    "change, words",
    [
        (("diameter", 0.05), ["D = 0.04 m", "D = 0.05 m", "drum.diameter"]),
        (("length", 0.01), ["L = 0.008 m", "L = 0.01 m", "drum.length"]),
        (("end_walls", True), ["with end walls", "drum.end_walls"]),
    ],
)
def test_a_bed_from_another_drum_is_refused(settled, tmp_path, capsys, change, words):
    cfg = small_config()
    setattr(cfg.drum, *change)
    with pytest.raises(ValueError) as err:
        tumbler.from_config(cfg, start_from=settled)
    for w in words:
        assert w in str(err.value)
    cfg.write_toml(tmp_path / "other.toml")
    out = tmp_path / "never.h5"
    code = main(["run", str(tmp_path / "other.toml"), "-o", str(out), "--from", str(settled)])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and "a bed is only taken into the same drum" in err
    assert not out.exists()


def test_from_and_resume_are_exclusive(settled, tmp_path, capsys):
    small_config().write_toml(tmp_path / "c.toml")
    code = main(
        ["run", str(tmp_path / "c.toml"), "-o", str(settled), "--from", str(settled), "--resume"]
    )
    assert code == 1 and "give one of them" in capsys.readouterr().err


def test_settle_once_run_many(settled, tmp_path):
    """Several cases from one settled bed (its frame 0): the same start, each its own rpm."""
    with Trajectory(settled) as src:
        bed = src.position(0)
    for rpm in (5.0, 20.0):
        cfg = small_config()
        cfg.drum.rpm = rpm
        e = tumbler.from_config(cfg, start_from=settled, start_frame=0)
        e.run(0.02, sample_interval=0.02, output=tmp_path / f"rpm{rpm:g}.h5", progress=False)
        with h5py.File(tmp_path / f"rpm{rpm:g}.h5", "r") as f:
            assert np.array_equal(f["particles/beads/position/value"][0], bed)
            assert f["parameters/drum"].attrs["rpm"] == rpm
            assert f["parameters/start_from"].attrs["frame"] == 0
