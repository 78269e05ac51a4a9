"""The shared input checks (tumbler.validation): what each accepts, converts and refuses, and
that its messages name the parameter and the allowed range."""

from __future__ import annotations

import numpy as np
import pytest

from tumbler import validation as check


class Refused(ValueError):
    """A caller's own error class (as ConfigError is)."""


def test_real_numbers_and_ranges():
    assert check.real("x", np.float32(0.5), 0.0, 1.0) == 0.5
    assert isinstance(check.real("x", np.int64(3)), float)
    assert check.real("x", 0.0, 0.0, low_open=False) == 0.0
    with pytest.raises(ValueError, match=r"x must be a finite number > 0, got 0.0"):
        check.real("x", 0.0, 0.0)
    with pytest.raises(ValueError, match=r"x must be a finite number in \(0, 1\) \[m\], got 1.0"):
        check.real("x", 1.0, 0.0, 1.0, high_open=True, unit="m")
    with pytest.raises(ValueError, match="got nan"):
        check.real("x", float("nan"))
    for wrong in (True, np.bool_(False), "1", None, 1j):
        with pytest.raises(TypeError, match="x must be"):
            check.real("x", wrong)
    with pytest.raises(Refused, match="k must be a number >= 2"):
        check.real("k", "a", 2.0, low_open=False, error=Refused, type_error=None, kind="a number")


def test_integer_counts():
    assert check.integer("n", np.int32(4), 1) == 4 and isinstance(check.integer("n", 4), int)
    with pytest.raises(ValueError, match=r"n must be an integer >= 1, got 0"):
        check.integer("n", 0, 1)
    with pytest.raises(ValueError, match=r"n must be an integer in \[0, 5\], got 6"):
        check.integer("n", 6, 0, 5)
    for wrong in (2.0, True, "2"):
        with pytest.raises(TypeError, match="n must be an integer"):
            check.integer("n", wrong)
    with pytest.raises(Refused):
        check.integer("n", 2.0, error=Refused, type_error=None)


def test_choices_booleans_and_arrays():
    assert check.choice("mode", "split", ("mixed", "split")) == "split"
    with pytest.raises(ValueError, match="mode must be one of 'mixed', 'split'; got 'x'"):
        check.choice("mode", "x", ("mixed", "split"))
    assert check.boolean("flag", np.bool_(True)) is True
    with pytest.raises(TypeError, match="flag must be True or False"):
        check.boolean("flag", 1)
    a = check.as_array("v", [[1, 2, 3]])
    assert a.dtype == float and check.shape("v", a, (1, 3)) is a
    with pytest.raises(ValueError, match=r"v must have shape \(2, 3\) to match, got \(1, 3\)"):
        check.shape("v", a, (2, 3), "to match")
    with pytest.raises(TypeError, match="v must be an array of numbers"):
        check.as_array("v", [[1, 2], [3]])
    with pytest.raises(ValueError, match=r"v\[1\] is not finite"):
        check.finite_rows("v", np.array([[0.0, 1.0], [np.inf, 0.0]]))
