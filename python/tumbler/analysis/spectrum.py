"""The fluctuation spectrum of q(t): the Fourier transform of q(t) minus its saturation fit.

The paper (Fig. 5) finds the main peak at the particle recirculation period T (2.56 +- 0.09 s at
50 % fill, 3.18 +- 0.15 s at 80 %), plus harmonics. The uncertainty of a peak period is half a
frequency bin, dT = T^2 df / 2 with df = 1 / (M dt): for a 35 s series at T = 2.56 s this is the
paper's 0.09 s.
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
    """

    frequencies: NDArray[np.float64]
    power: NDArray[np.float64]
    frequency_resolution: float
    residual: NDArray[np.float64]

    @property
    def periods(self) -> NDArray[np.float64]:
        """1 / frequencies, shape (K,) [s]."""
        return 1.0 / self.frequencies

    @property
    def dominant_frequency(self) -> float:
        """Frequency of the highest peak [Hz]."""
        return float(self.frequencies[int(np.argmax(self.power))])

    @property
    def dominant_period(self) -> float:
        """Period of the highest peak [s]."""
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
) -> FluctuationSpectrum:
    """Power spectrum of q(t) minus its saturation fit.

    Args:
        t: uniformly spaced sample times, shape (M,) [s], M >= 8.
        q: order parameter at those times, shape (M,).
        fit: the saturation fit to subtract (a :class:`SaturationFit`); default: fitted here.
        window: window applied before the FFT (any :func:`scipy.signal.get_window` name;
            ``"boxcar"`` for none). The residual's mean is removed first.
        t_min: use only samples with t >= t_min [s] (e.g. to skip the initial transient).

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
        fit = fit_saturation(t, q)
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
    return FluctuationSpectrum(
        frequencies=freq[1:],
        power=power[1:],
        frequency_resolution=1.0 / (residual.size * step),
        residual=residual,
    )
