"""reproduction/angle_sampling.py: the autocorrelation time and standard error of a time
average against an AR(1) series, whose both are known, and the committed Fig. 12 series."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from reproduction_scripts import load_script

asm = load_script("angle_sampling")


def ar1(phi: float, n: int, rng: np.random.Generator) -> np.ndarray:
    """x_k = phi x_(k-1) + e_k, unit-variance noise, started in its stationary state."""
    e = rng.standard_normal(n)
    e[0] /= np.sqrt(1 - phi**2)
    return signal.lfilter([1.0], [1.0, -phi], e)


@pytest.mark.parametrize("phi", [0.0, 0.5, 0.8])
def test_autocorrelation_time_of_an_ar1_series(phi):
    # integrated time (1 + phi) / (2 (1 - phi)) samples: 0.5, 1.5, 4.5
    x = ar1(phi, 200_000, np.random.default_rng(3))
    interval = 0.1
    expected = interval * (1 + phi) / (2 * (1 - phi))
    assert asm.autocorrelation_time(x, interval) == pytest.approx(expected, rel=0.05)


def test_standard_error_is_the_spread_of_independent_means():
    rng = np.random.default_rng(7)
    series = [ar1(0.7, 2000, rng) for _ in range(300)]
    spread = np.std([s.mean() for s in series], ddof=1)
    estimates = [asm.standard_error(s, 0.1)[0] for s in series]
    assert np.median(estimates) == pytest.approx(spread, rel=0.15)
    # ignoring the correlation would claim 2.4x too small an error
    assert np.std(series[0]) / np.sqrt(2000) < 0.5 * spread


def test_committed_fig12_series_and_bad_input(capsys):
    assert asm.main(["repose_length"]) == 0
    out = capsys.readouterr().out
    assert "contact.mu=0.1__contact.rolling_r0=0 " in out and "standard_error" in out
    rows = asm.case_rows("repose_length", 4.0)
    assert len(rows) == 6
    for row in rows:
        assert 0 < row["standard_error"] < row["sd"] and row["tau_s"] > 0
    assert asm.main(["no_such_figure"]) == 1
    with pytest.raises(ValueError, match="3 samples"):
        asm.autocorrelation_time(np.ones(10), 0.1)
    with pytest.raises(SystemExit):
        asm.main(["--after", "-1"])
