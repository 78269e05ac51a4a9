"""reproduction/q_weighting.py on a short recorded run: its area-weighted q is the q the run
recorded, frame by frame, and its unweighted reading is OrderParameter.equal_weight_q."""

from __future__ import annotations

import numpy as np
import pytest

import tumbler
from reproduction_scripts import load_script
from tumbler.analysis.order_parameter import OrderParameter
from tumbler.io import Trajectory
from tumbler.recording import small_species

from .conftest import small_config

qw = load_script("q_weighting")


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("qw") / "run.h5"
    experiment = tumbler.from_config(small_config(), threads=1)
    experiment.settle(max_time=0.2)
    experiment.run(0.3, sample_interval=0.05, output=out, progress=False)
    return out


def test_area_weighted_q_is_the_recorded_q_and_equal_weight_is_its_own(run_file):
    times, by_area, equal = qw.both_q(run_file, 1)
    with Trajectory(run_file) as tr:
        t, q = tr.observable("q")
        np.testing.assert_allclose(times, t, atol=1e-9)
        np.testing.assert_allclose(by_area, q, rtol=1e-12, atol=1e-15)
        k = len(times) - 1
        op = OrderParameter().compute(
            tr.position(k), tr.radii, tr.drum_radius, small=small_species(tr.species)
        )
    assert equal[-1] == pytest.approx(op.equal_weight_q, rel=1e-12)
    assert np.all(np.isfinite(equal)) and not np.allclose(equal, by_area)
    # every second frame
    t2, a2, _ = qw.both_q(run_file, 2)
    np.testing.assert_array_equal(a2, by_area[::2])
    assert "q_inf" in qw.describe(times, by_area)


def test_no_finished_case_is_reported(tmp_path, capsys):
    assert qw.main(["time_series_own_spin", "--workdir", str(tmp_path)]) == 1
    assert "no finished run" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        qw.main(["--every", "0"])
