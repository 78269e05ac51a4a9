"""Fits and spectra on synthetic series with known parameters."""

import math

import numpy as np
import pytest

from tumbler import analysis as ta

OMEGA = 15 * 2 * math.pi / 60  # 15 rpm [rad/s]


def _expected_errors(model, t, params, noise):
    """Standard errors of a least-squares fit of ``model(t, *params)`` to data with white noise
    of standard deviation ``noise``: sqrt(diag(noise^2 (J^T J)^-1)), J the model's Jacobian at the
    true parameters by central differences. Independent of the fit code under test."""
    params = np.asarray(params, dtype=float)
    jac = []
    for k in range(params.size):
        h = 1e-6 * abs(params[k])
        up, down = params.copy(), params.copy()
        up[k] += h
        down[k] -= h
        jac.append((model(t, *up) - model(t, *down)) / (2 * h))
    jac = np.array(jac).T
    return noise * np.sqrt(np.diag(np.linalg.inv(jac.T @ jac)))


def _damped(t, period, t_c, beta=1.0):
    return np.cos(2 * np.pi * t / period) * np.exp(-((t / t_c) ** beta))


def _q_series(rng, q_inf=0.644, t_c=6.1, period=2.56, amp=0.03, noise=0.02, t_end=60.0, dt=0.05):
    t = np.arange(0.0, t_end, dt)
    q = q_inf * (1 - np.exp(-t / t_c)) + amp * np.sin(2 * np.pi * t / period)
    return t, q + rng.normal(0.0, noise, t.size)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_saturation_fit_recovers_parameters_within_errors(seed):
    rng = np.random.default_rng(seed)
    t, q = _q_series(rng)
    fit = ta.fit_saturation(t, q)
    print(
        f"seed {seed}: q_inf={fit.q_inf:.4f}+-{fit.q_inf_err:.4f} (0.644), "
        f"t_c={fit.t_c:.3f}+-{fit.t_c_err:.3f} (6.1)"
    )
    # within three standard errors (the residual is not white: it holds the sinusoid)
    assert abs(fit.q_inf - 0.644) < 3 * fit.q_inf_err
    assert abs(fit.t_c - 6.1) < 3 * fit.t_c_err
    # ... and those errors are what the residual's scatter implies (noise 0.02 and the
    # sinusoid's 0.03 / sqrt 2), to 10 % (measured within 1.7 %): an error estimate that were
    # not scaled by the residual (unit weights: 34 times larger), or an unbounded one, fails.
    expected = _expected_errors(
        lambda t, a, b: a * (1 - np.exp(-t / b)), t, (0.644, 6.1), math.hypot(0.02, 0.03 / 2**0.5)
    )
    np.testing.assert_allclose([fit.q_inf_err, fit.t_c_err], expected, rtol=0.1)
    assert fit.n_c(OMEGA) == pytest.approx(OMEGA * fit.t_c / (2 * math.pi))
    assert fit.n_c(-OMEGA) == fit.n_c(OMEGA)


def test_saturation_fit_errors_are_calibrated():
    """Over many noisy series the true values fall within 1 sigma about 68 % of the time."""
    hits_q = hits_t = 0
    n = 60
    for seed in range(n):
        rng = np.random.default_rng(100 + seed)
        t, q = _q_series(rng, amp=0.0, noise=0.03, t_end=40.0, dt=0.2)
        fit = ta.fit_saturation(t, q)
        hits_q += abs(fit.q_inf - 0.644) < fit.q_inf_err
        hits_t += abs(fit.t_c - 6.1) < fit.t_c_err
    print(f"1-sigma coverage: q_inf {hits_q / n:.2f}, t_c {hits_t / n:.2f}")
    assert 0.5 < hits_q / n < 0.85
    assert 0.5 < hits_t / n < 0.85


@pytest.mark.parametrize(("period", "seed"), [(2.56, 1), (3.18, 2), (2.48, 3)])
def test_spectrum_finds_period_within_one_bin(period, seed):
    rng = np.random.default_rng(seed)
    t, q = _q_series(rng, period=period, t_end=35.0)
    fit = ta.fit_saturation(t, q)
    spec = ta.fluctuation_spectrum(t, q, fit)
    df = spec.frequency_resolution
    print(
        f"T={period}: found {spec.dominant_period:.3f} +- {spec.dominant_period_err:.3f} s, "
        f"df={df:.4f} Hz"
    )
    assert abs(1 / spec.dominant_period - 1 / period) <= df
    assert spec.dominant_period_err == pytest.approx(spec.dominant_period**2 * df / 2)
    assert spec.periods.shape == spec.power.shape


def test_spectrum_sees_harmonic():
    rng = np.random.default_rng(4)
    t = np.arange(0.0, 40.0, 0.05)
    q = 0.6 * (1 - np.exp(-t / 5)) + 0.03 * np.sin(2 * np.pi * t / 2.5)
    q += 0.015 * np.sin(4 * np.pi * t / 2.5) + rng.normal(0, 0.005, t.size)
    spec = ta.fluctuation_spectrum(t, q)
    top = spec.peak_periods(2)
    assert top[0] == pytest.approx(2.5, rel=0.04)
    assert top[1] == pytest.approx(1.25, rel=0.04)


def test_main_peak_ignores_the_fit_misfit_in_the_lowest_bins():
    """A run that has not saturated: q(t) follows a slower curve than the fit can take, so the
    residual's lowest bins are the highest. The main peak is the recirculation period below
    max_period (default: a third of the span), not the run length."""
    t = np.arange(0.0, 20.0, 0.1)
    q = 0.5 * t / 20.0 + 0.05 * np.sin(2 * np.pi * t / 20.0) + 0.01 * np.sin(2 * np.pi * t / 2.5)
    fit = ta.SaturationFit(
        q_inf=0.3, t_c=8.0, q_inf_err=0.01, t_c_err=0.1, covariance=np.eye(2), residual_rms=0.0
    )
    spec = ta.fluctuation_spectrum(t, q, fit, max_period=np.inf)
    assert spec.dominant_period > 6.0  # what the unbounded search reports
    assert ta.fluctuation_spectrum(t, q, fit).dominant_period == pytest.approx(2.5, abs=0.2)
    bounded = ta.fluctuation_spectrum(t, q, fit, max_period=6.0)
    assert bounded.dominant_period == pytest.approx(2.5, abs=0.2)
    with pytest.raises(ValueError, match="max_period"):
        ta.fluctuation_spectrum(t, q, fit, max_period=-1.0)
    with pytest.raises(ValueError, match="too short"):
        _ = ta.fluctuation_spectrum(t, q, fit, max_period=0.1).dominant_period


def test_spectrum_rejects_non_uniform_times():
    t = np.sort(np.random.default_rng(0).uniform(0, 10, 50))
    with pytest.raises(ValueError, match="uniformly"):
        ta.fluctuation_spectrum(t, np.sin(t))


def _xi_series(rng, period, t_c, beta=1.0, t_end=60.0, dt=0.04, noise=0.02):
    t = np.arange(0.0, t_end, dt)
    xi = np.cos(2 * np.pi * t / period) * np.exp(-((t / t_c) ** beta))
    return t, xi + rng.normal(0, noise, t.size)


@pytest.mark.parametrize(("period", "t_c", "seed"), [(2.48, 20.7, 1), (2.48, 20.1, 2), (3.0, 8, 3)])
def test_damped_cosine_fit(period, t_c, seed):
    rng = np.random.default_rng(seed)
    t, xi = _xi_series(rng, period, t_c)
    fit = ta.fit_damped_cosine(t, xi)
    print(
        f"damped: T={fit.period:.4f}+-{fit.period_err:.4f} ({period}), "
        f"t_c={fit.t_c:.3f}+-{fit.t_c_err:.3f} ({t_c})"
    )
    assert abs(fit.period - period) < 3 * fit.period_err
    assert abs(fit.t_c - t_c) < 3 * fit.t_c_err
    # A bound on sigma: the reported errors are those white noise of 0.02 implies, to 10 %
    # (measured within 2.8 %), so "within 3 sigma" cannot pass by an inflated sigma.
    expected = _expected_errors(_damped, t, (period, t_c), 0.02)
    np.testing.assert_allclose([fit.period_err, fit.t_c_err], expected, rtol=0.1)
    assert fit.envelope(0.0) == pytest.approx(1.0)


@pytest.mark.parametrize(("t_c", "beta", "seed"), [(14.0, 0.88, 1), (14.0, 0.88, 2), (10, 1.3, 3)])
def test_stretched_cosine_fit(t_c, beta, seed):
    rng = np.random.default_rng(seed)
    t, xi = _xi_series(rng, 2.48, t_c, beta)
    fit = ta.fit_stretched_cosine(t, xi)
    print(
        f"stretched: T={fit.period:.4f}+-{fit.period_err:.4f}, t_c={fit.t_c:.3f}"
        f"+-{fit.t_c_err:.3f} ({t_c}), beta={fit.beta:.4f}+-{fit.beta_err:.4f} ({beta})"
    )
    assert abs(fit.period - 2.48) < 3 * fit.period_err
    assert abs(fit.t_c - t_c) < 3 * fit.t_c_err
    assert abs(fit.beta - beta) < 3 * fit.beta_err
    expected = _expected_errors(_damped, t, (2.48, t_c, beta), 0.02)
    np.testing.assert_allclose([fit.period_err, fit.t_c_err, fit.beta_err], expected, rtol=0.1)


# The paper's Fig. 8 (q_inf against Phi), digitised from its picture coordinates:
# x = 199 + 630 Phi, y = 179 + 766 q_inf; error bars likewise.
_FIG8_X = np.array([514, 618, 671, 723, 750, 776, 802])
_FIG8_Y = np.array([760, 672, 472, 393, 307, 262, 233])
_FIG8_LO = np.array([691, 642, 434, 362, 287, 246, 217])
_FIG8_HI = np.array([829, 703, 511, 423, 327, 277, 248])


def test_size_ratio_fit_on_paper_data():
    phi = (_FIG8_X - 199) / 630
    q = (_FIG8_Y - 179) / 766
    err = (_FIG8_HI - _FIG8_LO) / 2 / 766
    fit = ta.fit_size_ratio(phi, q, q_inf_err=err)
    print(
        f"paper Fig. 8 data: c={fit.c:.3f}+-{fit.c_err:.3f}, phi0={fit.phi0:.4f}"
        f"+-{fit.phi0_err:.4f} (paper: 1.6+-0.1, 1.00+-0.02)"
    )
    assert fit.c == pytest.approx(1.6, abs=0.3)
    assert fit.phi0 == pytest.approx(1.0, abs=0.04)


def test_size_ratio_fit_synthetic(rng):
    phi = np.array([0.5, 0.67, 0.75, 0.83, 0.87, 0.9, 0.93])
    q = 1.6 * (1.0 - phi) + rng.normal(0, 0.02, phi.size)
    fit = ta.fit_size_ratio(phi, q)
    assert abs(fit.c - 1.6) < 3 * fit.c_err
    assert abs(fit.phi0 - 1.0) < 3 * fit.phi0_err
    assert fit(1.0) == pytest.approx(fit.c * (fit.phi0 - 1.0))
    assert ta.PHI_T == pytest.approx((2 - math.sqrt(3)) / math.sqrt(3))


def test_saturation_fit_of_a_long_run_is_reliable_and_quiet():
    """60 s of a t_c = 6.1 s series: reliable, no FitWarning (pytest turns warnings into
    errors)."""
    t, q = _q_series(np.random.default_rng(5))
    fit = ta.fit_saturation(t, q)
    assert fit.reliable and fit.problems == ()
    assert fit.t_max == pytest.approx(t[-1])
    assert "(reliable)" in str(fit)
    band = fit.uncertainty([0.0, 6.1, 60.0])
    assert band[0] == 0.0 and 0 < band[1] < 0.05 and band[2] == pytest.approx(fit.q_inf_err, 0.1)


def test_saturation_fit_of_a_run_that_has_not_saturated_warns():
    """The issue's case: an 8 s run of a slow segregation (t_c = 30 s) returned t_c of order
    1e6 s +- 1e9 without a word. It must say that it cannot be trusted."""
    t, q = _q_series(
        np.random.default_rng(6), q_inf=0.5, t_c=30.0, amp=0.0, noise=0.01, t_end=8.0, dt=0.2
    )
    with pytest.warns(ta.FitWarning, match="not saturated") as caught:
        fit = ta.fit_saturation(t, q)
    assert len(caught) == 1
    assert not fit.reliable
    assert any("has not saturated" in p for p in fit.problems)
    assert "NOT reliable" in str(fit)
    quiet = ta.fit_saturation(t, q, warn=False)  # same result, no warning
    assert quiet.problems == fit.problems
    # a longer coverage demand flags a series that the default accepts
    t2, q2 = _q_series(np.random.default_rng(7), t_end=15.0)
    assert ta.fit_saturation(t2, q2).reliable
    with pytest.warns(ta.FitWarning):
        assert not ta.fit_saturation(t2, q2, min_coverage=3.0).reliable


@pytest.mark.parametrize(
    "args, words",
    [
        ((0.6, 5.0, 0.0, 0.1, 20.0), "error of q_inf is zero"),
        ((0.6, 5.0, 0.01, np.inf, 20.0), "not finite"),
        ((0.6, 5.0, 0.01, 4.0, 20.0), "above half"),
        ((0.6, 5.0, 0.01, 0.1, 9.0), "before 2 t_c"),
    ],
)
def test_saturation_fit_problems(args, words):
    problems = ta.saturation_fit_problems(*args)
    assert len(problems) == 1 and words in problems[0]
    assert ta.saturation_fit_problems(0.6, 5.0, 0.01, 0.1, 10.0) == ()


def test_saturation_fit_of_a_series_saturated_from_the_start_is_not_reliable():
    """q already at its plateau at the first sample after t = 0: t_c is below the sampling
    and the covariance gives it a zero error, which says nothing."""
    t = np.linspace(0.0, 20.0, 30)
    q = np.full(t.size, 0.3) + np.random.default_rng(1).normal(0.0, 0.01, t.size)
    with pytest.warns(ta.FitWarning, match="error of t_c is zero"):
        fit = ta.fit_saturation(t, q)
    assert not fit.reliable and fit.q_inf == pytest.approx(0.3, abs=0.02)
