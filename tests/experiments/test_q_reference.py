"""q's reference (what its mean density rho_0 is taken over) through runs, files, resumes and
summaries: new runs record "bed"; a file from before the reference existed is read, resumed
and summarised as computed then ("filling_fraction"), and its q over the bed is recomputed from
its frames."""

from __future__ import annotations

import json
import os
import shutil

import h5py
import numpy as np
import pytest

import tumbler
from tumbler.analysis import order_parameter, random_mixture_q
from tumbler.continuation import resume
from tumbler.io import Trajectory, recorded_observer, recorded_observers
from tumbler.recording import FunctionObserver, OrderParameter
from tumbler.run_summary import q_series, summarize

from .conftest import small_config


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    """A recorded mixed drum: 0.2 s, a frame at each of its 11 samples."""
    path = tmp_path_factory.mktemp("q_reference") / "run.h5"
    cfg = small_config()
    cfg.run.duration = 0.2
    experiment = tumbler.from_config(cfg, threads=1)
    experiment.settle()
    experiment.run(output=path, progress=False)
    return path


def _as_before_references(src, dst):
    """A copy of ``src`` as a file written before q recorded its reference, whose q was taken
    with rho_0 = N_s / (f pi R^2): the recorded q replaced by those values."""
    shutil.copyfile(src, dst)
    t, q_f = q_series(src, "filling_fraction")
    with h5py.File(dst, "r+") as f:
        del f.attrs["format_version"]  # such a file has no version (tumbler.io.format)
        g = f["observables/q"]
        params = json.loads(g.attrs["parameters"])
        del params["reference"]
        g.attrs["parameters"] = json.dumps(params)
        g["value"][: len(q_f)] = q_f
    return t, q_f


def test_a_new_run_records_q_over_the_bed(run_file):
    (q_obs,) = [o for o in recorded_observers(run_file) if isinstance(o, OrderParameter)]
    assert q_obs.reference == "bed"
    with Trajectory(run_file) as tr:
        t, q = tr.observable("q")
        assert tr.n_frames == len(t) == 11
        small = tr.species == 0
        for k in (0, 5, 10):  # the recorded values are the analysis function's
            expect = order_parameter(tr.position(k), tr.radii, tr.drum_radius, small=small)
            assert q[k] == pytest.approx(expect, rel=1e-9, abs=1e-12)
    t2, q2 = q_series(run_file)  # the recorded series itself
    np.testing.assert_array_equal(q2, q)


def test_the_summary_gives_the_random_mixture_floor_of_the_start(run_file):
    """q_random_start is the exact random-mixture q of the first frame, and the mixed start's
    own q is one draw of it: within a few times its size, not a multiple of it."""
    summary = summarize(run_file)
    t, q = q_series(run_file)
    with Trajectory(run_file) as tr:
        floor = random_mixture_q(tr.position(0), tr.radii, tr.drum_radius, small=tr.species == 0)
    assert summary.q_random_start == pytest.approx(floor, rel=1e-12)
    assert 0.0 < floor < 0.5
    assert abs(q[0] - floor) < 2 * floor


def test_the_other_reference_is_recomputed_from_the_frames(run_file):
    (q_obs,) = [o for o in recorded_observers(run_file) if isinstance(o, OrderParameter)]
    t, q_f = q_series(run_file, "filling_fraction")
    with Trajectory(run_file) as tr:
        small = tr.species == 0
        f = q_obs.filling_fraction
        expect = [
            order_parameter(tr.position(k), tr.radii, tr.drum_radius, f, small=small,
                            reference="filling_fraction")
            for k in range(tr.n_frames)
        ]  # fmt: skip
    np.testing.assert_array_equal(q_f, expect)
    _, q_bed = q_series(run_file)
    assert not np.array_equal(q_f, q_bed)  # the two readings differ on a real bed


def test_a_file_from_before_the_reference_is_read_resumed_and_summarised_as_it_was(
    run_file, tmp_path
):
    old = tmp_path / "old.h5"
    t, q_f = _as_before_references(run_file, old)
    (q_obs,) = [o for o in recorded_observers(old) if isinstance(o, OrderParameter)]
    assert q_obs.reference == "filling_fraction"  # as those runs computed it
    # Its q over the bed is recomputed from the frames: the new run's recorded values.
    _, q_bed = q_series(old, "bed")
    _, q_new = q_series(run_file, "bed")
    np.testing.assert_allclose(q_bed, q_new, rtol=1e-9, atol=1e-12)
    summary = summarize(old)
    assert summary.q_reference == "bed"
    assert summary.q_final == pytest.approx(summarize(run_file).q_final, rel=1e-9)
    assert summary.q_final_by_f == pytest.approx(np.mean(q_f[t >= t[-1] - 0.1 * t[-1]]))
    # A resume continues the file's own definition.
    resume(old, until=0.28, progress=False)
    with Trajectory(old) as tr:
        t2, q2 = tr.observable("q")
        k = len(t2) - 1
        small = tr.species == 0
        expect = order_parameter(tr.position(k), tr.radii, tr.drum_radius,
                                 q_obs.filling_fraction, small=small,
                                 reference="filling_fraction")  # fmt: skip
    assert len(t2) > len(t)
    assert q2[-1] == pytest.approx(expect, rel=1e-9, abs=1e-12)


def test_a_file_without_frames_at_every_sample_keeps_its_recorded_q(tmp_path):
    cfg = small_config()
    cfg.run.duration = 0.2
    cfg.run.frame_every = 5
    experiment = tumbler.from_config(cfg, threads=1)
    experiment.settle()
    path = tmp_path / "sparse.h5"
    experiment.run(output=path, progress=False, frame_every=5)
    with pytest.raises(ValueError, match="no frame at every sample"):
        q_series(path, "filling_fraction")
    summary = summarize(path)
    assert summary.q_reference == "bed" and np.isnan(summary.q_inf_by_f)


def test_a_recomputed_series_is_kept_until_the_file_changes(run_file, tmp_path):
    copy = tmp_path / "copy.h5"
    shutil.copyfile(run_file, copy)
    first = q_series(copy, "filling_fraction")
    assert q_series(copy, "filling_fraction")[1] is first[1]  # not recomputed
    assert not first[1].flags.writeable  # so that no caller can change what is kept
    stat = copy.stat()
    os.utime(copy, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1000))  # "changed"
    again = q_series(copy, "filling_fraction")
    assert again[1] is not first[1]
    np.testing.assert_array_equal(again[1], first[1])


def test_q_of_a_run_with_observers_of_its_own_is_still_read(tmp_path):
    """A run that recorded q beside an observer of its own: the built-in q is rebuilt (its
    reference known) though the run's observers as a whole cannot be."""
    cfg = small_config()
    cfg.run.duration = 0.1
    experiment = tumbler.from_config(cfg, threads=1)
    experiment.settle()
    path = tmp_path / "own.h5"
    observers = [OrderParameter(), FunctionObserver("t", lambda s: s.time)]
    experiment.run(output=path, progress=False, observers=observers)
    with pytest.raises(ValueError, match="not a built-in one"):
        recorded_observers(path)
    assert recorded_observer(path, "q").reference == "bed"
    assert summarize(path).q_reference == "bed"
    with pytest.raises(KeyError):
        recorded_observer(path, "angle_of_repose")


def test_the_summary_gives_the_mixing_indices_of_start_and_end(run_file):
    """The mixing columns are tumbler.analysis.mixing_indices of the first frame and the mean
    over the frames of the run's last 10 %, on columns of four small-bead diameters."""
    from tumbler.analysis import mixing_indices
    from tumbler.run_summary import MIXING_CELL_DIAMETERS, MIXING_INDICES

    summary = summarize(run_file)
    with Trajectory(run_file) as tr:
        t = tr.frame_times
        last = np.nonzero(t >= 0.9 * t[-1])[0]
        length = float(tr.file["parameters/drum"].attrs["length"])
        cell = MIXING_CELL_DIAMETERS * 2 * tr.radii.min()
        args = (tr.species, tr.radii)
        kw = dict(drum_radius=tr.drum_radius, drum_length=length, cell_size=cell, grid="2d")
        start = mixing_indices(tr.position(0), *args, **kw)
        end = mixing_indices(np.stack([tr.position(k) for k in last]), *args, **kw)
    for name in MIXING_INDICES:
        assert getattr(summary, f"{name}_start") == pytest.approx(start[name], rel=1e-12)
        assert getattr(summary, f"{name}_final") == pytest.approx(np.mean(end[name]), rel=1e-12)
    assert 0.5 < summary.lacey_start <= 1.2  # a mixed start
