"""Input checks of the analysis functions: arrays of positions, radii and time series, on top
of the package's scalar checks (:mod:`tumbler.validation`, engine-free like this package).

Every public function of :mod:`tumbler.analysis` passes its arguments through these helpers, so
bad input fails early with a ``TypeError`` (wrong kind of object) or a ``ValueError`` (right kind,
wrong value) whose message names the offending parameter.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tumbler.validation import is_integer, is_real


def as_float_array(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """Convert ``value`` to a float64 array, refusing None, strings, booleans and objects."""
    if value is None:
        raise TypeError(f"{name} must be an array of numbers, got None")
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be an array of numbers, got a string")
    try:
        arr = np.asarray(value)
    except Exception as exc:  # ragged nested lists and the like
        raise TypeError(f"{name} must be an array of numbers: {exc}") from None
    if arr.dtype == object or arr.dtype.kind not in "biuf":
        raise TypeError(f"{name} must be an array of real numbers, got dtype {arr.dtype}")
    if arr.dtype.kind == "b":
        raise TypeError(f"{name} must be an array of numbers, got booleans")
    return arr.astype(np.float64, copy=False)


def check_finite(name: str, arr: NDArray[np.float64]) -> None:
    """Raise ValueError if ``arr`` holds NaN or infinity."""
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise ValueError(f"{name} contains {bad} NaN or infinite value(s)")


def positions_array(name: str, value: ArrayLike, *, frames: bool = False) -> NDArray[np.float64]:
    """Particle positions: a finite, non-empty (N, 3) array, or (F, N, 3) when ``frames``."""
    arr = as_float_array(name, value)
    if frames and arr.ndim == 3:
        if arr.shape[2] != 3:
            raise ValueError(f"{name} must have shape (F, N, 3), got {arr.shape}")
    elif arr.ndim != 2 or arr.shape[1] != 3:
        want = "(N, 3) or (F, N, 3)" if frames else "(N, 3)"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if arr.size == 0 or arr.shape[-2] == 0:
        raise ValueError(f"{name} is empty: need at least one particle")
    check_finite(name, arr)
    return arr


def vector_array(name: str, value: ArrayLike, n: int, *, positive: bool = False) -> NDArray:
    """A finite 1-D array of length ``n`` (e.g. radii for N particles)."""
    arr = as_float_array(name, value)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} is empty")
    if arr.size != n:
        raise ValueError(f"{name} has length {arr.size}, expected {n} (one per particle)")
    check_finite(name, arr)
    if positive and np.any(arr <= 0):
        raise ValueError(f"{name} must be > 0 everywhere [m]")
    return arr


def series_array(name: str, value: ArrayLike, *, min_size: int = 1) -> NDArray[np.float64]:
    """A finite 1-D series (times, values) with at least ``min_size`` entries."""
    arr = as_float_array(name, value)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} is empty")
    if arr.size < min_size:
        raise ValueError(f"{name} has {arr.size} entries, need at least {min_size}")
    check_finite(name, arr)
    return arr


def same_length(**arrays: NDArray) -> None:
    """Raise ValueError unless all arrays have the same first dimension."""
    lengths = {name: len(arr) for name, arr in arrays.items()}
    if len(set(lengths.values())) > 1:
        desc = ", ".join(f"{name} has {n}" for name, n in lengths.items())
        raise ValueError(f"mismatched lengths: {desc}")


def strictly_increasing(name: str, arr: NDArray) -> None:
    """Raise ValueError unless ``arr`` is strictly increasing."""
    if arr.size > 1 and np.any(np.diff(arr) <= 0):
        raise ValueError(f"{name} must be strictly increasing")


def real_scalar(name: str, value: object) -> float:
    """A finite real number (not a bool)."""
    if not is_real(value):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {out!r}")
    return out


def positive_scalar(name: str, value: object, unit: str = "") -> float:
    """A finite real number > 0."""
    out = real_scalar(name, value)
    if out <= 0:
        suffix = f" [{unit}]" if unit else ""
        raise ValueError(f"{name} must be > 0{suffix}, got {out!r}")
    return out


def nonzero_scalar(name: str, value: object, unit: str = "") -> float:
    """A finite real number != 0 (e.g. a signed angular velocity)."""
    out = real_scalar(name, value)
    if out == 0:
        suffix = f" [{unit}]" if unit else ""
        raise ValueError(f"{name} must be non-zero{suffix}")
    return out


def open_fraction(name: str, value: object) -> float:
    """A finite real number strictly inside (0, 1), e.g. a filling fraction."""
    out = real_scalar(name, value)
    if not 0.0 < out < 1.0:
        raise ValueError(f"{name} must lie strictly between 0 and 1, got {out!r}")
    return out


def int_at_least(name: str, value: object, minimum: int) -> int:
    """An integer (not a bool) >= ``minimum``."""
    if not is_integer(value):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    out = int(value)
    if out < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {out}")
    return out


def species_mask(
    small: ArrayLike | None, radii: NDArray[np.float64], name: str = "small"
) -> NDArray[np.bool_]:
    """Boolean mask of the small species.

    ``small=None`` picks the particles whose radius is below the midpoint of the smallest and the
    largest radius (for a bidisperse mixture: the smaller beads). An explicit mask must be boolean,
    one entry per particle, and both species must be present.
    """
    n = radii.size
    if small is None:
        rmin, rmax = float(radii.min()), float(radii.max())
        if rmax - rmin <= 1e-9 * rmax:
            raise ValueError(
                f"all radii are equal ({rmin!r} m): cannot tell the small species; pass {name}= "
                "a boolean mask"
            )
        mask = radii < 0.5 * (rmin + rmax)
    else:
        mask = np.asarray(small)
        if mask.dtype != np.bool_:
            raise TypeError(f"{name} must be a boolean mask, got dtype {mask.dtype}")
        if mask.ndim != 1 or mask.size != n:
            raise ValueError(
                f"{name} must be a 1-D boolean mask of length {n} (one per particle), "
                f"got shape {mask.shape}"
            )
    if not mask.any():
        raise ValueError(f"{name}: no particle belongs to the small species")
    if mask.all():
        raise ValueError(f"{name}: every particle belongs to the small species; need two species")
    return mask
