"""Centroid separation xi_c(t) and distance d(t) on synthetic frames."""

import math

import numpy as np
import pytest

from tumbler import analysis as ta


def _rotating_split_bed(rng, times, period, t_c, n=2000):
    """Two half-disk species whose centroids turn with period T and approach as exp(-t/t_c)."""
    species = np.zeros(n, dtype=bool)
    species[: n // 2] = True
    base = rng.normal(0.0, 0.004, size=(n, 3))
    base[species] -= base[species].mean(axis=0)  # both centroids start at the axis
    base[~species] -= base[~species].mean(axis=0)
    frames = []
    for t in times:
        sep = 0.01 * math.exp(-t / t_c)
        phase = 2 * math.pi * t / period
        shift = 0.5 * sep * np.array([math.cos(phase), math.sin(phase), 0.0])
        p = base.copy()
        p[species] += shift
        p[~species] -= shift
        frames.append(p)
    return np.array(frames), species


def test_projected_separation_and_fit():
    rng = np.random.default_rng(1)
    times = np.arange(0.0, 40.0, 0.1)
    frames, species = _rotating_split_bed(rng, times, 2.48, 14.0)
    xi = ta.projected_separation(frames, species)
    assert xi[0] == pytest.approx(1.0)
    expect = np.cos(2 * np.pi * times / 2.48) * np.exp(-times / 14.0)
    assert np.allclose(xi, expect, atol=1e-9)
    fit = ta.fit_damped_cosine(times, xi + rng.normal(0, 0.01, xi.size))
    assert abs(fit.period - 2.48) < 3 * fit.period_err
    assert abs(fit.t_c - 14.0) < 3 * fit.t_c_err


def test_projection_follows_surface_angle():
    rng = np.random.default_rng(2)
    frames, species = _rotating_split_bed(rng, [0.0, 0.62], 2.48, 1e9)
    # at t = T/4 the separation points along +y: projected onto a 90-degree "surface" it is full
    xi = ta.projected_separation(frames, species, angle_deg=[0.0, 90.0])
    assert xi[1] == pytest.approx(1.0, abs=1e-3)
    raw = ta.projected_separation(frames, species, normalise=False)
    assert raw[0] == pytest.approx(0.01)


def test_centroid_distance():
    rng = np.random.default_rng(3)
    times = np.linspace(0, 10, 11)
    frames, species = _rotating_split_bed(rng, times, 2.48, 5.0)
    d = ta.centroid_distance(frames, species)
    assert np.allclose(d, 0.01 * np.exp(-times / 5.0), rtol=1e-9)
    assert ta.centroid_distance(frames[0], species).shape == (1,)
    a, b = ta.centroids(frames, species)
    assert a.shape == (11, 2) and b.shape == (11, 2)
