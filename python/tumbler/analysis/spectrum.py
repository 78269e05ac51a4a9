"""The fluctuation spectrum of q(t): the Fourier transform of q(t) minus its saturation fit.

The paper (Fig. 5) finds the main peak at the particle recirculation period T (2.56 +- 0.09 s at
50 % fill, 3.18 +- 0.15 s at 80 %), plus harmonics. The uncertainty of a peak period is half a
frequency bin, dT = T^2 df / 2 with df = 1 / (M dt): for a 35 s series at T = 2.56 s this is the
paper's 0.09 s.

The main peak is searched only at periods up to ``max_period``: the lowest bins carry the misfit
of the saturation curve (a slow drift of q(t) about the fit), not a recirculation, and on a run
that has not saturated they are the highest. By default ``max_period`` is a third of the series
span (the lowest two bins are left out); give the physical bound when it is known, e.g. 1.5
drum revolutions (6 s at 15 rpm): the recirculation period alpha/Omega + l/<v> is below one
revolution plus the time in the layer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import find_peaks, periodogram

from tumbler.analysis import _validation as v
from tumbler.analysis.fits import SaturationFit, fit_saturation

__all__ = ["FluctuationSpectrum", "fluctuation_spectrum"]


@dataclass(frozen=True, eq=False)
class FluctuationSpectrum:
    """Power spectrum of the residual q(t) - fit(t).

    Attributes:
        frequencies: positive frequencies k df, k = 1..M/2, shape (K,) [Hz].
        power: power spectral density of the residual at those frequencies, shape (K,) [1/Hz].
        frequency_resolution: df = 1 / (M dt) [Hz].
        residual: q - fit at the sample times, shape (M,).
        max_period: the main peak (``dominant_*``) is the highest at periods <= this [s].
    """

    frequencies: NDArray[np.float64]
    power: NDArray[np.float64]
    frequency_resolution: float
    residual: NDArray[np.float64]
    max_period: float = np.inf

    @property
    def periods(self) -> NDArray[np.float64]:
        """1 / frequencies, shape (K,) [s]."""
        return 1.0 / self.frequencies

    @property
    def dominant_frequency(self) -> float:
        """Frequency of the highest peak at periods <= ``max_period`` [Hz]."""
        allowed = self.frequencies >= 1.0 / self.max_period
        if not allowed.any():
            raise ValueError(
                f"no frequency bin at periods <= max_period = {self.max_period:.4g} s "
                f"(resolution {self.frequency_resolution:.4g} Hz): the series is too short"
            )
        power = np.where(allowed, self.power, -np.inf)
        return float(self.frequencies[int(np.argmax(power))])

    @property
    def dominant_period(self) -> float:
        """Period of the highest peak at periods <= ``max_period`` [s]."""
        return 1.0 / self.dominant_frequency

    @property
    def dominant_period_err(self) -> float:
        """Half-bin uncertainty of :attr:`dominant_period`, T^2 df / 2 [s]."""
        return self.dominant_period**2 * self.frequency_resolution / 2.0

    def peak_periods(self, n: int = 3) -> NDArray[np.float64]:
        """Periods of the ``n`` highest local maxima of the power, highest first, shape (<=n,) [s]
        (the main peak and, usually, its harmonics)."""
        n = v.int_at_least("n", n, 1)
        padded = np.concatenate([[-np.inf], self.power, [-np.inf]])
        idx, _ = find_peaks(padded)
        idx = idx - 1
        idx = idx[np.argsort(self.power[idx])[::-1]][:n]
        return self.periods[idx]


def fluctuation_spectrum(
    t: ArrayLike,
    q: ArrayLike,
    fit: SaturationFit | None = None,
    *,
    window: str = "hann",
    t_min: float = 0.0,
    max_period: float | None = None,
) -> FluctuationSpectrum:
    """Power spectrum of q(t) minus its saturation fit.

    Args:
        t: uniformly spaced sample times, shape (M,) [s], M >= 8.
        q: order parameter at those times, shape (M,).
        fit: the saturation fit to subtract (a :class:`SaturationFit`); default: fitted here.
        window: window applied before the FFT (any :func:`scipy.signal.get_window` name;
            ``"boxcar"`` for none). The residual's mean is removed first.
        t_min: use only samples with t >= t_min [s] (e.g. to skip the initial transient).
        max_period: longest period [s] at which the main peak is searched (see the module
            docstring); default: a third of the span of the samples used; ``np.inf``: none.

    Returns:
        A :class:`FluctuationSpectrum` (``.periods``, ``.power``, ``.dominant_period``).
    """
    t = v.series_array("t", t, min_size=8)
    q = v.series_array("q", q, min_size=8)
    v.same_length(t=t, q=q)
    v.strictly_increasing("t", t)
    t_min = v.real_scalar("t_min", t_min)
    if not isinstance(window, str):
        raise TypeError(f"window must be a window name (str), got {type(window).__name__}")
    dt = np.diff(t)
    if np.ptp(dt) > 1e-6 * float(dt.mean()):
        raise ValueError("t must be uniformly spaced (resample q(t) first)")
    if fit is None:
        fit = fit_saturation(t, q, warn=False)  # only the trend is subtracted
    elif not isinstance(fit, SaturationFit):
        raise TypeError(f"fit must be a SaturationFit or None, got {type(fit).__name__}")
    keep = t >= t_min
    if keep.sum() < 8:
        raise ValueError(f"t_min {t_min!r} s leaves fewer than 8 samples")
    residual = q[keep] - fit(t[keep])
    step = float(dt.mean())
    try:
        freq, power = periodogram(residual, fs=1.0 / step, window=window, detrend="constant")
    except ValueError as exc:
        raise ValueError(f"window {window!r}: {exc}") from None
    span = residual.size * step
    if max_period is None:
        max_period = span / 3.0
    elif not (isinstance(max_period, (int, float)) and max_period == np.inf):  # inf: no bound
        max_period = v.positive_scalar("max_period", max_period, "s")
    return FluctuationSpectrum(
        frequencies=freq[1:],
        power=power[1:],
        frequency_resolution=1.0 / span,
        residual=residual,
        max_period=float(max_period),
    )
