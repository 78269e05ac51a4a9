"""Smoke tests: each plot draws from synthetic data and saves a PNG."""

import numpy as np
import pytest
from matplotlib.figure import Figure
from synthetic_beds import R_DRUM, make_bed

from tumbler import analysis as ta
from tumbler.analysis import plots


def _save(fig, tmp_path, name):
    assert isinstance(fig, Figure)
    out = tmp_path / f"{name}.png"
    fig.savefig(out, dpi=60)
    assert out.stat().st_size > 1000


@pytest.fixture(scope="module")
def bed():
    rng = np.random.default_rng(1)
    return make_bed(rng, 0.5, 0.5, angle_deg=28.0, skin=True, length=0.005)


@pytest.fixture(scope="module")
def q_series():
    rng = np.random.default_rng(2)
    t = np.arange(0.0, 35.0, 0.05)
    q = 0.64 * (1 - np.exp(-t / 6.1)) + 0.03 * np.sin(2 * np.pi * t / 2.56)
    return t, q + rng.normal(0, 0.01, t.size)


def test_plot_shell_profile(bed, tmp_path):
    pos, rad, *_ = bed
    _save(plots.plot_shell_profile(ta.shell_profiles(pos, rad, R_DRUM, 0.005)), tmp_path, "prof")


def test_plot_order_parameter_and_spectrum(q_series, tmp_path):
    t, q = q_series
    fit = ta.fit_saturation(t, q)
    fig = plots.plot_order_parameter(t, q, fit, label="50 %")
    drawn = [line for ax in fig.axes for line in ax.lines]
    assert any(np.array_equal(line.get_ydata(), q) for line in drawn)  # the data, unaltered
    assert any(np.allclose(line.get_ydata(), fit(line.get_xdata())) for line in drawn)  # the fit
    _save(fig, tmp_path, "q")
    _save(plots.plot_spectrum(ta.fluctuation_spectrum(t, q, fit)), tmp_path, "spec")


def test_plot_filling_dependence(tmp_path):
    f = np.array([0.2, 0.35, 0.5, 0.65, 0.8])
    fig = plots.plot_filling_dependence(
        f,
        [0.2, 0.5, 0.7, 0.8, 0.6],
        [1.0, 1.5, 2.0, 3.0, 2.5],
        q_inf_err=np.full(5, 0.04),
        label="1.0 mm",
    )
    fig = plots.plot_filling_dependence(
        f, [0.1, 0.3, 0.4, 0.5, 0.4], [2, 2, 3, 4, 3], label="1.25 mm", axes=tuple(fig.axes)
    )
    _save(fig, tmp_path, "filling")


def test_plot_size_ratio(tmp_path):
    phi = np.array([0.5, 0.67, 0.75, 0.83, 0.87, 0.9, 0.93])
    q = 1.6 * (1 - phi)
    fit = ta.fit_size_ratio(phi, q + np.linspace(-0.01, 0.01, 7))
    _save(plots.plot_size_ratio(phi, q, fit, q_inf_err=np.full(7, 0.03)), tmp_path, "phi")


def test_plot_cross_section(bed, tmp_path):
    """Every bead drawn at its centre [mm] (back to front), the surface line's ends on the drum
    wall: a plot that dropped beads, mixed up units or drew the surface elsewhere fails."""
    pos, rad, small, surf, _ = bed
    fig = plots.plot_cross_section(pos, rad, R_DRUM, surface=surf.as_free_surface(), title="t")
    ax = fig.axes[0]
    (beads,) = ax.collections
    order = np.argsort(pos[:, 2])
    np.testing.assert_allclose(beads.get_offsets(), pos[order, :2] * 1000.0)
    (line,) = ax.lines
    ends = np.column_stack([line.get_xdata(), line.get_ydata()])
    np.testing.assert_allclose(np.hypot(ends[:, 0], ends[:, 1]), R_DRUM * 1000.0, rtol=1e-9)
    np.testing.assert_allclose(surf.depth(ends / 1000.0), 0.0, atol=1e-12)
    _save(fig, tmp_path, "snap")


def test_plot_centroids(tmp_path):
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 40.0, 0.05)
    xi = np.cos(2 * np.pi * t / 2.48) * np.exp(-t / 20.0) + rng.normal(0, 0.02, t.size)
    _save(plots.plot_centroid_projection(t, xi, ta.fit_damped_cosine(t, xi)), tmp_path, "xi")
    _save(plots.plot_centroid_projection(t, xi, ta.fit_stretched_cosine(t, xi)), tmp_path, "xs")
    d = 0.0022 + 0.01 * np.abs(np.cos(np.pi * t / 2.48)) * np.exp(-t / 20)
    fig = plots.plot_centroid_distance(t, d, label="counter-clockwise")
    fig = plots.plot_centroid_distance(
        t, d, time_shift=1.24, label="clockwise", linestyle="--", ax=fig.axes[0]
    )
    _save(fig, tmp_path, "dist")


def test_plot_angle_of_repose(tmp_path):
    r0 = np.array([0.0, 2.5e-5, 5e-5])
    fig = plots.plot_angle_of_repose(r0, [20.3, 26.0, 33.6], label="R=1.0 mm, mu=0.1")
    fig = plots.plot_angle_of_repose(
        r0, [22.2, 25.2, 28.2], label="R=1.5 mm, mu=0.1", marker="D", ax=fig.axes[0]
    )
    _save(fig, tmp_path, "repose")


def test_plots_reject_bad_input():
    with pytest.raises(TypeError, match="profile"):
        plots.plot_shell_profile(None)
    with pytest.raises(ValueError, match="mismatched"):
        plots.plot_order_parameter([0, 1, 2], [0, 1])
    with pytest.raises(ValueError, match="r0"):
        plots.plot_angle_of_repose([-1e-5, 0.0], [20, 21])
    with pytest.raises(TypeError, match="ax"):
        plots.plot_centroid_distance([0, 1], [0, 1], ax="axes")
    with pytest.raises(ValueError, match="positions"):
        plots.plot_cross_section(np.zeros((0, 3)), [], R_DRUM)


def _fit_line(fig):
    ax = fig.axes[0]
    labels = [ln.get_label() for ln in ax.lines]
    return ax, labels, [lab for lab in labels if "fit:" in lab]


def test_plot_order_parameter_shows_the_uncertainty(q_series):
    t, q = q_series
    fit = ta.fit_saturation(t, q)
    ax, _, (fit_label,) = _fit_line(plots.plot_order_parameter(t, q, fit))
    assert "±" in fit_label and not fit_label.startswith("unreliable")
    assert f"{fit.t_c_err:.2g}" in fit_label
    assert len(ax.collections) == 1  # the +-1 sigma band
    assert not ax.texts


def test_plot_order_parameter_marks_an_unreliable_fit():
    t = np.arange(0.0, 8.0, 0.2)
    q = 0.5 * (1 - np.exp(-t / 30.0)) + np.random.default_rng(3).normal(0, 0.01, t.size)
    with pytest.warns(ta.FitWarning):
        fit = ta.fit_saturation(t, q)
    ax, _, (fit_label,) = _fit_line(plots.plot_order_parameter(t, q, fit))
    assert fit_label.startswith("unreliable fit")
    assert any("not reliable" in txt.get_text() for txt in ax.texts)
    lo, hi = ax.get_ylim()
    assert hi < 2.0  # a huge error band does not squash the data


@pytest.mark.parametrize("rotation, sense", [(15.0, "ccw"), (-15.0, "cw"), (None, None)])
def test_cross_section_has_a_species_key_and_a_rotation_arrow(bed, rotation, sense):
    from matplotlib.patches import FancyArrowPatch

    pos, rad, *_ = bed
    small = rad < rad.mean()
    fig = plots.plot_cross_section(
        pos, rad, R_DRUM, small, rotation=rotation, labels=("small", "large")
    )
    ax = fig.axes[0]
    keys = [t.get_text() for t in ax.get_legend().get_texts()]
    assert keys == [f"small ({small.sum()})", f"large ({(~small).sum()})"]
    arrows = [p for p in ax.patches if isinstance(p, FancyArrowPatch)]
    texts = [t.get_text() for t in ax.texts]
    if sense is None:
        assert not arrows and not texts
    else:
        assert len(arrows) == 1 and texts == [sense]
        (x0, y0), (x1, y1) = arrows[0]._posA_posB
        # counter-clockwise: the arrow ends at a larger polar angle than it starts
        turn = np.arctan2(y1, x1) - np.arctan2(y0, x0)
        assert np.sign(turn) == (1 if sense == "ccw" else -1)
    assert (
        plots.plot_cross_section(pos, rad, R_DRUM, small, labels=None).axes[0].get_legend() is None
    )
