"""Least-squares fits of the paper's laws, with standard errors from the covariance matrix.

- :func:`fit_saturation`: q(t) = q_inf (1 - exp(-t / t_c))            (paper eq. 4)
- :func:`fit_damped_cosine`: xi_c(t) = cos(2 pi t / T) exp(-t / t_c)     (paper eq. 6)
- :func:`fit_stretched_cosine`: xi_c(t) = cos(2 pi t / T) exp(-(t / t_c)^beta)
- :func:`fit_size_ratio`: q_inf(Phi) = c (Phi_0 - Phi)                   (paper eq. 7, typo fixed)

All use :func:`scipy.optimize.curve_fit`. Without ``sigma`` the covariance is scaled by the reduced
chi^2 of the residuals (``absolute_sigma=False``); with ``sigma`` it is absolute. An error that
cannot be estimated is reported as ``inf``.

A saturation fit says when it cannot be trusted: :attr:`SaturationFit.reliable` is False (and
:attr:`SaturationFit.problems` says why) when the series is shorter than ``min_coverage`` (2)
characteristic times, or an error is zero, not finite or above half its value;
:func:`fit_saturation` then also warns with a :class:`FitWarning` (``warn=False`` to keep quiet).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import OptimizeWarning, curve_fit

from tumbler.analysis import _validation as v

__all__ = [
    "PHI_T",
    "FitWarning",
    "DampedCosineFit",
    "SaturationFit",
    "SizeRatioFit",
    "StretchedCosineFit",
    "fit_damped_cosine",
    "fit_size_ratio",
    "fit_saturation",
    "fit_summary",
    "fit_stretched_cosine",
    "saturation",
    "saturation_fit_problems",
    "damped_cosine",
    "stretched_cosine",
]


class FitWarning(UserWarning):
    """A fit whose parameters cannot be trusted (the run is too short, or the errors are zero,
    infinite or larger than half the values); the result's ``problems`` say which."""


#: Lower bound of the void-percolation regime, Phi_T = (2 - sqrt 3) / sqrt 3 (paper section 4.2).
PHI_T = (2.0 - math.sqrt(3.0)) / math.sqrt(3.0)


def saturation(t: ArrayLike, q_inf: float, t_c: float) -> NDArray[np.float64]:
    """q_inf (1 - exp(-t / t_c)); ``t`` [s], ``t_c`` [s]."""
    return q_inf * -np.expm1(-np.asarray(t, dtype=np.float64) / t_c)


def damped_cosine(t: ArrayLike, period: float, t_c: float) -> NDArray[np.float64]:
    """cos(2 pi t / T) exp(-t / t_c); ``t``, ``period``, ``t_c`` [s]."""
    t = np.asarray(t, dtype=np.float64)
    return np.cos(2.0 * np.pi * t / period) * np.exp(-t / t_c)


def stretched_cosine(t: ArrayLike, period: float, t_c: float, beta: float) -> NDArray[np.float64]:
    """cos(2 pi t / T) exp(-(t / t_c)^beta); ``t`` >= 0 [s]."""
    t = np.asarray(t, dtype=np.float64)
    return np.cos(2.0 * np.pi * t / period) * np.exp(-((np.maximum(t, 0.0) / t_c) ** beta))


def _curve_fit(model, x, y, p0, sigma, bounds):
    """curve_fit that turns its warnings and failures into errors we control."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OptimizeWarning)
        try:
            popt, pcov = curve_fit(
                model,
                x,
                y,
                p0=p0,
                sigma=sigma,
                absolute_sigma=sigma is not None,
                bounds=bounds,
                maxfev=20000,
            )
        except RuntimeError as exc:
            raise ValueError(f"fit did not converge: {exc}") from None
    with np.errstate(invalid="ignore"):
        diag = np.diag(pcov)
    errs = np.where(np.isfinite(diag) & (diag >= 0), np.sqrt(np.abs(diag)), np.inf)
    resid = y - model(x, *popt)
    return popt, errs, pcov, float(np.sqrt(np.mean(resid**2)))


def _xy(t, y, t_name, y_name, n_params, sigma=None):
    t = v.series_array(t_name, t)
    y = v.series_array(y_name, y)
    v.same_length(**{t_name: t, y_name: y})
    if t.size < n_params + 1:
        raise ValueError(
            f"{t_name} has {t.size} entries, need at least {n_params + 1} to fit {n_params} "
            "parameters"
        )
    if sigma is not None:
        sigma = v.series_array("sigma", sigma)
        v.same_length(**{t_name: t, "sigma": sigma})
        if np.any(sigma <= 0):
            raise ValueError("sigma must be > 0 everywhere")
    return t, y, sigma


@dataclass(frozen=True, eq=False)
class SaturationFit:
    """Result of :func:`fit_saturation`.

    Attributes:
        q_inf, q_inf_err: final amount of segregation and its standard error.
        t_c, t_c_err: characteristic segregation time and its standard error [s].
        covariance: 2 x 2 covariance of (q_inf, t_c).
        residual_rms: rms of q - fit.
        problems: why the fit cannot be trusted (empty: it can), see :attr:`reliable`.
        t_max: the last time of the fitted series [s] (NaN if unknown).
    """

    q_inf: float
    t_c: float
    q_inf_err: float
    t_c_err: float
    covariance: NDArray[np.float64]
    residual_rms: float
    problems: tuple[str, ...] = ()
    t_max: float = math.nan

    @property
    def reliable(self) -> bool:
        """True when the fit can be trusted: the series covers at least ``min_coverage`` (2)
        times t_c and both errors are finite, non-zero and below half their value."""
        return not self.problems

    def __str__(self) -> str:
        text = (
            f"q_inf = {self.q_inf:.4g} +- {self.q_inf_err:.2g}, "
            f"t_c = {self.t_c:.4g} +- {self.t_c_err:.2g} s"
        )
        if self.problems:
            return f"{text} (NOT reliable: {'; '.join(self.problems)})"
        return f"{text} (reliable)"

    def uncertainty(self, t: ArrayLike) -> NDArray[np.float64]:
        """Standard error of the fitted curve at times ``t`` [s], from the covariance (linear
        propagation); ``inf`` where the covariance is not finite."""
        t = np.asarray(t, dtype=np.float64)
        e = np.exp(-t / self.t_c)
        grad = np.stack([1.0 - e, -self.q_inf * t / self.t_c**2 * e], axis=-1)
        cov = np.asarray(self.covariance, dtype=np.float64)
        if not np.all(np.isfinite(cov)):
            return np.full(t.shape, np.inf)
        var = np.einsum("...i,ij,...j->...", grad, cov, grad)
        return np.sqrt(np.maximum(var, 0.0))

    def __call__(self, t: ArrayLike) -> NDArray[np.float64]:
        """The fitted curve at times ``t`` [s]."""
        return saturation(t, self.q_inf, self.t_c)

    def n_c(self, omega: float) -> float:
        """Characteristic number of revolutions n_c = |Omega| t_c / (2 pi); ``omega`` [rad/s]."""
        return abs(v.nonzero_scalar("omega", omega, "rad/s")) * self.t_c / (2.0 * math.pi)

    def n_c_err(self, omega: float) -> float:
        """Standard error of :meth:`n_c`."""
        return abs(v.nonzero_scalar("omega", omega, "rad/s")) * self.t_c_err / (2.0 * math.pi)


def saturation_fit_problems(
    q_inf: float,
    t_c: float,
    q_inf_err: float,
    t_c_err: float,
    t_max: float,
    min_coverage: float = 2.0,
) -> tuple[str, ...]:
    """Why a saturation fit cannot be trusted (empty: it can).

    The series must reach ``min_coverage`` x t_c (shorter, q has not saturated and q_inf, t_c
    are extrapolations), and both standard errors must be finite, non-zero (zero: the data
    carry no information on the scatter, e.g. as many points as parameters or exact data) and
    below half their value.
    """
    problems = []
    for name, value, err, unit in (("q_inf", q_inf, q_inf_err, ""), ("t_c", t_c, t_c_err, " s")):
        if not (math.isfinite(value) and math.isfinite(err)):
            problems.append(f"{name} = {value:.3g} +- {err:.3g}{unit} is not finite")
        elif err <= 0.0:
            problems.append(f"the error of {name} is zero (no scatter to estimate it from)")
        elif err >= 0.5 * abs(value):
            problems.append(
                f"{name} = {value:.3g} +- {err:.3g}{unit}: the error is above half the value"
            )
    if math.isfinite(t_c) and not t_max >= min_coverage * t_c:
        problems.append(
            f"the series ends at t = {t_max:.3g} s, before {min_coverage:g} t_c = "
            f"{min_coverage * t_c:.3g} s: q(t) has not saturated"
        )
    return tuple(problems)


def fit_saturation(
    t: ArrayLike,
    q: ArrayLike,
    *,
    sigma: ArrayLike | None = None,
    p0: tuple | None = None,
    min_coverage: float = 2.0,
    warn: bool = True,
) -> SaturationFit:
    """Fit q(t) = q_inf (1 - exp(-t / t_c)).

    Args:
        t: times, shape (M,) [s] (t = 0 is the start of rotation).
        q: order parameter at those times, shape (M,).
        sigma: optional standard deviations of q, shape (M,) (absolute errors).
        p0: optional start values (q_inf, t_c); default from the data.
        min_coverage: the fit is reliable only if the series reaches this many t_c.
        warn: emit a :class:`FitWarning` when the fit is not reliable.

    Returns:
        A :class:`SaturationFit`; check :attr:`SaturationFit.reliable` before quoting it.
    """
    min_coverage = v.positive_scalar("min_coverage", min_coverage, "characteristic times")
    t, q, sigma = _xy(t, q, "t", "q", 2, sigma)
    span = float(t.max() - t.min())
    if span <= 0:
        raise ValueError("t must span a non-zero time interval")
    if p0 is None:
        tail = q[t >= t.min() + 0.8 * span]
        q0 = float(np.mean(tail)) if tail.size else float(q[-1])
        q0 = q0 if q0 != 0 else 1e-3
        above = np.nonzero(np.abs(q) >= 0.63 * abs(q0))[0]
        tc0 = float(t[above[0]]) if above.size and t[above[0]] > 0 else 0.2 * span
        p0 = (q0, max(tc0, 1e-3 * span))
    popt, errs, pcov, rms = _curve_fit(
        saturation, t, q, p0, sigma, ([-np.inf, 1e-12 * span], [np.inf, np.inf])
    )
    t_max = float(t.max())
    problems = saturation_fit_problems(
        float(popt[0]), float(popt[1]), float(errs[0]), float(errs[1]), t_max, min_coverage
    )
    fit = SaturationFit(
        q_inf=float(popt[0]),
        t_c=float(popt[1]),
        q_inf_err=float(errs[0]),
        t_c_err=float(errs[1]),
        covariance=pcov,
        residual_rms=rms,
        problems=problems,
        t_max=t_max,
    )
    if problems and warn:
        warnings.warn(f"unreliable saturation fit: {fit}", FitWarning, stacklevel=2)
    return fit


def fit_summary(t: ArrayLike, q: ArrayLike, min_points: int = 4) -> dict:
    """The saturation fit of a q(t) series as plain values (for ``tumbler info``, JSON):
    ``q_inf``, ``q_inf_err``, ``t_c``, ``t_c_err``, ``reliable``, ``problems`` and ``text`` (one
    line). Never warns; a series too short or a fit that fails gives ``reliable: False``."""
    t = np.asarray(t, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    if t.size < min_points:
        why = f"{t.size} samples, a fit needs at least {min_points}"
        return {"reliable": False, "problems": [why], "text": f"not fitted ({why})"}
    try:
        fit = fit_saturation(t, q, warn=False)
    except ValueError as err:
        return {"reliable": False, "problems": [str(err)], "text": f"not fitted ({err})"}
    return {
        "q_inf": fit.q_inf,
        "q_inf_err": fit.q_inf_err,
        "t_c": fit.t_c,
        "t_c_err": fit.t_c_err,
        "reliable": fit.reliable,
        "problems": list(fit.problems),
        "text": str(fit),
    }


@dataclass(frozen=True, eq=False)
class DampedCosineFit:
    """Result of :func:`fit_damped_cosine`: ``period`` T and ``t_c`` [s] with standard errors."""

    period: float
    t_c: float
    period_err: float
    t_c_err: float
    covariance: NDArray[np.float64]
    residual_rms: float

    def __call__(self, t: ArrayLike) -> NDArray[np.float64]:
        """The fitted curve at times ``t`` [s]."""
        return damped_cosine(t, self.period, self.t_c)

    def envelope(self, t: ArrayLike) -> NDArray[np.float64]:
        """The decaying envelope exp(-t / t_c) (the paper's dashed line)."""
        return np.exp(-np.asarray(t, dtype=np.float64) / self.t_c)


@dataclass(frozen=True, eq=False)
class StretchedCosineFit:
    """Result of :func:`fit_stretched_cosine`: ``period``, ``t_c`` [s], ``beta``, with errors."""

    period: float
    t_c: float
    beta: float
    period_err: float
    t_c_err: float
    beta_err: float
    covariance: NDArray[np.float64]
    residual_rms: float

    def __call__(self, t: ArrayLike) -> NDArray[np.float64]:
        """The fitted curve at times ``t`` [s]."""
        return stretched_cosine(t, self.period, self.t_c, self.beta)

    def envelope(self, t: ArrayLike) -> NDArray[np.float64]:
        """The envelope exp(-(t / t_c)^beta)."""
        t = np.maximum(np.asarray(t, dtype=np.float64), 0.0)
        return np.exp(-((t / self.t_c) ** self.beta))


def _guess_period(t: NDArray, y: NDArray) -> float:
    """Dominant period of y(t) from the FFT of the series resampled on a uniform grid."""
    grid = np.linspace(t.min(), t.max(), max(t.size, 64))
    yy = np.interp(grid, t, y)
    yy = yy - yy.mean()
    power = np.abs(np.fft.rfft(yy)) ** 2
    freq = np.fft.rfftfreq(grid.size, grid[1] - grid[0])
    if power.size < 2:
        return float(t.max() - t.min())
    k = 1 + int(np.argmax(power[1:]))
    return 1.0 / float(freq[k])


def _best_start(model, t, y, periods, extra):
    """Pick the start period (among candidates) with the smallest squared residual."""
    best, best_cost = None, np.inf
    for period in periods:
        p = (period, *extra)
        cost = float(np.sum((y - model(t, *p)) ** 2))
        if cost < best_cost:
            best, best_cost = p, cost
    return best


def fit_damped_cosine(
    t: ArrayLike, xi: ArrayLike, *, sigma: ArrayLike | None = None, p0: tuple | None = None
) -> DampedCosineFit:
    """Fit xi_c(t) = cos(2 pi t / T) exp(-t / t_c) (the centroid decay, paper eq. 6).

    Args:
        t: times since the start of rotation, shape (M,) [s].
        xi: normalised projected centroid separation xi_c, shape (M,) (xi_c(0) = 1).
        sigma: optional standard deviations of xi, shape (M,).
        p0: optional start values (T, t_c) [s]; default: T from the FFT peak, t_c = span / 2.

    Returns:
        A :class:`DampedCosineFit`.
    """
    t, xi, sigma = _xy(t, xi, "t", "xi", 2, sigma)
    span = float(t.max() - t.min())
    if span <= 0:
        raise ValueError("t must span a non-zero time interval")
    if p0 is None:
        t0 = _guess_period(t, xi)
        p0 = _best_start(
            damped_cosine, t, xi, [t0 * s for s in (0.9, 0.95, 1.0, 1.05, 1.1)], (0.5 * span,)
        )
    lo = [1e-6 * span, 1e-6 * span]
    popt, errs, pcov, rms = _curve_fit(damped_cosine, t, xi, p0, sigma, (lo, [np.inf, np.inf]))
    return DampedCosineFit(
        period=float(popt[0]),
        t_c=float(popt[1]),
        period_err=float(errs[0]),
        t_c_err=float(errs[1]),
        covariance=pcov,
        residual_rms=rms,
    )


def fit_stretched_cosine(
    t: ArrayLike, xi: ArrayLike, *, sigma: ArrayLike | None = None, p0: tuple | None = None
) -> StretchedCosineFit:
    """Fit xi_c(t) = cos(2 pi t / T) exp(-(t / t_c)^beta) (the paper's stretched exponential).

    Args:
        t: times, shape (M,) [s], all >= 0.
        xi: normalised projected centroid separation, shape (M,).
        sigma: optional standard deviations of xi, shape (M,).
        p0: optional start values (T, t_c, beta); default: the damped-cosine fit and beta = 1.

    Returns:
        A :class:`StretchedCosineFit`.
    """
    t, xi, sigma = _xy(t, xi, "t", "xi", 3, sigma)
    if np.any(t < 0):
        raise ValueError("t must be >= 0 for the stretched exponential")
    if p0 is None:
        dc = fit_damped_cosine(t, xi, sigma=sigma)
        p0 = (dc.period, dc.t_c, 1.0)
    span = float(t.max() - t.min())
    lo = [1e-6 * span, 1e-6 * span, 0.05]
    popt, errs, pcov, rms = _curve_fit(
        stretched_cosine, t, xi, p0, sigma, (lo, [np.inf, np.inf, 10.0])
    )
    return StretchedCosineFit(
        period=float(popt[0]),
        t_c=float(popt[1]),
        beta=float(popt[2]),
        period_err=float(errs[0]),
        t_c_err=float(errs[1]),
        beta_err=float(errs[2]),
        covariance=pcov,
        residual_rms=rms,
    )


@dataclass(frozen=True, eq=False)
class SizeRatioFit:
    """Result of :func:`fit_size_ratio`: q_inf = c (Phi_0 - Phi); ``c``, ``phi0`` with errors."""

    c: float
    phi0: float
    c_err: float
    phi0_err: float
    covariance: NDArray[np.float64]
    residual_rms: float

    def __call__(self, phi: ArrayLike) -> NDArray[np.float64]:
        """The fitted line at size ratios ``phi``."""
        return self.c * (self.phi0 - np.asarray(phi, dtype=np.float64))


def fit_size_ratio(
    phi: ArrayLike, q_inf: ArrayLike, *, q_inf_err: ArrayLike | None = None
) -> SizeRatioFit:
    """Fit the final segregation against the size ratio: q_inf(Phi) = c (Phi_0 - Phi).

    Args:
        phi: size ratios Phi = r / R, shape (M,), each in (0, 1].
        q_inf: final amounts of segregation, shape (M,).
        q_inf_err: optional standard errors of q_inf, shape (M,) (then used as absolute sigma).

    Returns:
        A :class:`SizeRatioFit` (paper: c = 1.6 +- 0.1, Phi_0 = 1.00 +- 0.02).
    """
    phi, q, sigma = _xy(phi, q_inf, "phi", "q_inf", 2, q_inf_err)
    if np.any(phi <= 0) or np.any(phi > 1):
        raise ValueError("phi must lie in (0, 1] (Phi = r / R of small over large radius)")
    if np.ptp(phi) == 0:
        raise ValueError("phi must take at least two different values")
    slope, intercept = np.polyfit(phi, q, 1)
    c0 = -float(slope) if slope != 0 else 1.0
    p0 = (c0, float(intercept) / c0)

    def line(x, c, phi0):
        return c * (phi0 - x)

    popt, errs, pcov, rms = _curve_fit(line, phi, q, p0, sigma, (-np.inf, np.inf))
    return SizeRatioFit(
        c=float(popt[0]),
        phi0=float(popt[1]),
        c_err=float(errs[0]),
        phi0_err=float(errs[1]),
        covariance=pcov,
        residual_rms=rms,
    )
