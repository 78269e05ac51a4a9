"""Input checks shared by the whole package: real numbers, ranges, integer counts, choices,
arrays. The bottom layer (numpy only, no engine import), so that every module, the
engine-free :mod:`tumbler.analysis` included, checks its inputs the same way.

Each check returns the value converted (a Python float or int) or raises: ``TypeError`` for the
wrong kind of object, ``ValueError`` (or the ``error`` class a caller passes, such as
:class:`tumbler.presets.ConfigError`) for the right kind with a wrong value. Messages name the
parameter and say what is allowed.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike


def is_real(value: object) -> bool:
    """A real number, Python's or NumPy's (np.float32, np.int64...), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def is_integer(value: object) -> bool:
    """An integer, Python's or NumPy's, not a bool."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _bound(value: float) -> str:
    """A bound as a message writes it: 0 rather than 0.0, 2.5 as 2.5."""
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return str(value)


def range_text(
    low: float | None = None,
    high: float | None = None,
    low_open: bool = True,
    high_open: bool = False,
) -> str:
    """The allowed range as a message says it: " > 0", " >= 1", " <= 5", " in (0, 1]"..."""
    if low is None and high is None:
        return ""
    if high is None:
        return f" {'>' if low_open else '>='} {_bound(low)}"
    if low is None:
        return f" {'<' if high_open else '<='} {_bound(high)}"
    return f" in {'(' if low_open else '['}{_bound(low)}, {_bound(high)}{')' if high_open else ']'}"


def in_range(
    value: float,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = True,
    high_open: bool = False,
) -> bool:
    """Whether ``value`` lies in the range (see :func:`range_text`)."""
    if low is not None and (value <= low if low_open else value < low):
        return False
    return not (high is not None and (value >= high if high_open else value > high))


def real(
    name: str,
    value: object,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = True,
    high_open: bool = False,
    unit: str = "",
    error: type[Exception] = ValueError,
    type_error: type[Exception] | None = TypeError,
    kind: str = "a finite number",
) -> float:
    """A finite real number in the range, as a float.

    Not a real number: ``type_error`` (``None``: ``error``); not finite or out of range:
    ``error``. The message reads "<name> must be <kind><range> [<unit>], got <value>"."""
    unit_text = f" [{unit}]" if unit else ""
    message = (
        f"{name} must be {kind}{range_text(low, high, low_open, high_open)}{unit_text}, "
        f"got {value!r}"
    )
    if not is_real(value):
        raise (type_error or error)(message)
    out = float(value)  # type: ignore[arg-type]
    if not math.isfinite(out) or not in_range(out, low, high, low_open, high_open):
        raise error(message)
    return out


def integer(
    name: str,
    value: object,
    low: int | None = None,
    high: int | None = None,
    *,
    unit: str = "",
    error: type[Exception] = ValueError,
    type_error: type[Exception] | None = TypeError,
) -> int:
    """An integer (not a bool) in [low, high], as an int (a count, a seed, steps)."""
    unit_text = f" [{unit}]" if unit else ""
    message = f"{name} must be an integer{range_text(low, high, False)}{unit_text}, got {value!r}"
    if not is_integer(value):
        raise (type_error or error)(message)
    out = int(value)  # type: ignore[arg-type]
    if not in_range(out, low, high, low_open=False):
        raise error(message)
    return out


def boolean(name: str, value: object, error: type[Exception] = TypeError) -> bool:
    """True or False (Python's or NumPy's), nothing else."""
    if not isinstance(value, (bool, np.bool_)):
        raise error(f"{name} must be True or False, got {value!r}")
    return bool(value)


def choice(
    name: str, value: object, allowed: Sequence[str], error: type[Exception] = ValueError
) -> str:
    """One of the strings ``allowed``."""
    if not isinstance(value, str) or value not in allowed:
        raise error(f"{name} must be one of {', '.join(map(repr, allowed))}; got {value!r}")
    return value


def as_array(name: str, value: ArrayLike, dtype: type = float) -> np.ndarray:
    """``value`` as a numpy array of ``dtype``; TypeError naming ``name`` if it is not one."""
    try:
        return np.asarray(value, dtype=dtype)
    except (TypeError, ValueError) as err:
        raise TypeError(f"{name} must be an array of numbers: {err}") from None


def shape(name: str, arr: np.ndarray, expected: tuple[int, ...], what: str = "") -> np.ndarray:
    """Raise ValueError unless ``arr.shape == expected`` (``what``: why, for the message)."""
    if arr.shape != expected:
        reason = f" {what}" if what else ""
        raise ValueError(f"{name} must have shape {expected}{reason}, got {arr.shape}")
    return arr


def finite_rows(name: str, arr: np.ndarray) -> np.ndarray:
    """Raise ValueError naming the first row of ``arr`` that holds NaN or infinity."""
    if not np.all(np.isfinite(arr)):
        bad = (
            int(np.argwhere(~np.isfinite(arr.reshape(len(arr), -1)).all(axis=1))[0, 0])
            if arr.ndim
            else 0
        )
        raise ValueError(f"{name}[{bad}] is not finite (NaN or inf)")
    return arr
