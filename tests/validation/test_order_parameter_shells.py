"""q is computed on the paper's 11 shells unless a user asks for another number (paper section
3.2; docs/analysis.md). 10 shells change q by a few per cent on a real bed, less than the
tolerance of most run-level tests, so the default is pinned here on a synthetic bed whose q is
known in closed form for 11 shells and differs by 0.16 for 10.

The bed fills the whole cross-section (the free surface above the drum) with centres on 110
thin rings of equal width R/110, ring k holding 2k + 1 beads (uniform density: ring k's area is
(2k + 1) pi R^2 / 110^2). 110 is a multiple of 10 and 11, so every shell of either resolution
holds whole rings. The small beads are rings 50-59: exactly shell 5 of 11, and the small
fraction phi_s = 1100 / 12100 = 1/11 is passed.

11 shells: all N_s small centres in shell 5, whose area is 11/121 of the bed: excess
N_s (1 - 1/11). The ideal bed fills r^2 < R^2 / 11 at 11 times the mean density: in units of
(R/11)^2 it covers shells 0-2 and 2 of the 7 of shell 3, excess N_s (10 + 30 + 50 + 15) / 121.
q = (10/11) / (105/121) = 22/21.

10 shells: rings 50-54 fall in shell 4 and 55-59 in shell 5 (525 and 575 of 1100), excess
N_s (1 - 9/100 - 11/100) = 0.8 N_s; the ideal excess (10 + 30 + 50) / 100 N_s: q = 8/9.
"""

from __future__ import annotations

import numpy as np
import pytest

import tumbler
from tumbler import analysis as ta
from tumbler.analysis.free_surface import FreeSurface
from tumbler.analysis.order_parameter import N_SHELLS
from tumbler.presets.config import RunConfig
from tumbler.recording import OrderParameter as OrderParameterObserver

R_DRUM = 0.035
RINGS = 110
Q_11 = 22 / 21
Q_10 = 8 / 9


def ring_bed() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(positions, radii, small mask) of the bed described in the module docstring."""
    pos, small = [], []
    for k in range(RINGS):
        n = 2 * k + 1
        phi = 2 * np.pi * (np.arange(n) + 0.5) / n + 0.37 * k  # rotated ring to ring
        r = (k + 0.5) * R_DRUM / RINGS
        pos.append(np.column_stack([r * np.cos(phi), r * np.sin(phi), np.zeros(n)]))
        small.append(np.full(n, 50 <= k < 60))
    positions, small_mask = np.concatenate(pos), np.concatenate(small)
    radii = np.where(small_mask, 1.0e-4, 1.5e-4)  # radii only pick the default species
    return positions, radii, small_mask


def q_of(n_shells: int | None) -> float:
    pos, rad, small = ring_bed()
    surface = FreeSurface.from_angle(0.0, 2 * R_DRUM, R_DRUM)  # above the drum: a full bed
    op = ta.OrderParameter() if n_shells is None else ta.OrderParameter(n_shells)
    return op.compute(pos, rad, R_DRUM, small=small, surface=surface, small_fraction=1 / 11).q


def test_the_synthetic_bed_gives_the_closed_forms():
    """The two resolutions give their closed forms to 1e-12 (the bed is exact, so the
    formulas, not the sampling, are tested), and they differ by 0.16."""
    pos, _, small = ring_bed()
    assert len(pos) == RINGS**2 and small.sum() == RINGS**2 // 11
    assert q_of(11) == pytest.approx(Q_11, rel=1e-12)
    assert q_of(10) == pytest.approx(Q_10, rel=1e-12)
    assert abs(Q_11 - Q_10) > 0.15


def test_every_default_q_uses_the_papers_11_shells():
    """The default of the OrderParameter, of order_parameter(), of the recording observer and
    of the configs (class default and both presets) is 11, and the default q is 22/21, the
    11-shell value (8/9 with 10 shells)."""
    assert N_SHELLS == 11
    assert q_of(None) == pytest.approx(Q_11, rel=1e-12)
    pos, rad, small = ring_bed()
    surface = FreeSurface.from_angle(0.0, 2 * R_DRUM, R_DRUM)
    q = ta.order_parameter(pos, rad, R_DRUM, small=small, surface=surface, small_fraction=1 / 11)
    assert q == pytest.approx(Q_11, rel=1e-12)
    assert OrderParameterObserver().n_shells == 11
    assert RunConfig().n_shells == 11
    assert tumbler.presets.paper().run.n_shells == 11
    assert tumbler.presets.quick().run.n_shells == 11
