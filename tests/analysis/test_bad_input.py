"""Every public function rejects bad input with a ValueError/TypeError naming the parameter."""

import math

import numpy as np
import pytest
from synthetic_beds import R_DRUM, make_bed

from tumbler import analysis as ta


@pytest.fixture(scope="module")
def bed():
    rng = np.random.default_rng(0)
    pos, rad, small, surf, _ = make_bed(rng, 0.5, 0.5, kind="random", length=0.005)
    vel = np.zeros_like(pos)
    return pos, rad, small, surf, vel


def _nan(a):
    a = np.array(a, dtype=float)
    a.flat[0] = np.nan
    return a


def bed_calls(bed):
    pos, rad, small, surf, vel = bed
    return {
        "order_parameter": lambda **kw: ta.order_parameter(
            kw.get("positions", pos),
            kw.get("radii", rad),
            kw.get("drum_radius", R_DRUM),
            kw.get("filling_fraction", 0.5),
        ),
        "shell_profiles": lambda **kw: ta.shell_profiles(
            kw.get("positions", pos),
            kw.get("radii", rad),
            kw.get("drum_radius", R_DRUM),
            kw.get("length", 0.005),
        ),
        "free_surface": lambda **kw: ta.free_surface(
            kw.get("positions", pos), kw.get("radii", rad), kw.get("drum_radius", R_DRUM)
        ),
        "flowing_layer": lambda **kw: ta.flowing_layer(
            kw.get("positions", pos),
            kw.get("velocities", vel),
            kw.get("radii", rad),
            kw.get("drum_radius", R_DRUM),
            kw.get("omega", 1.0),
        ),
    }


@pytest.mark.parametrize(
    "func", ["order_parameter", "shell_profiles", "free_surface", "flowing_layer"]
)
def test_bed_functions_reject_bad_arrays(bed, func):
    pos, rad, *_ = bed
    call = bed_calls(bed)[func]
    call()  # the good call works
    with pytest.raises(ValueError, match="positions is empty"):
        call(positions=np.zeros((0, 3)))
    with pytest.raises(ValueError, match="positions"):
        call(positions=pos[:, :2])
    with pytest.raises(ValueError, match="positions contains 1 NaN"):
        call(positions=_nan(pos))
    with pytest.raises(ValueError, match="radii has length"):
        call(radii=rad[:-1])
    with pytest.raises(ValueError, match="radii contains"):
        call(radii=_nan(rad))
    with pytest.raises(ValueError, match="radii must be > 0"):
        call(radii=-rad)
    with pytest.raises(TypeError, match="radii"):
        call(radii="big")
    with pytest.raises(ValueError, match="drum_radius"):
        call(drum_radius=-1.0)
    with pytest.raises(TypeError, match="drum_radius"):
        call(drum_radius=None)


@pytest.mark.parametrize("f", [0.0, 1.0, -0.2, 1.5, math.nan])
def test_order_parameter_rejects_fill_outside_unit_interval(bed, f):
    with pytest.raises(ValueError, match="filling_fraction"):
        bed_calls(bed)["order_parameter"](filling_fraction=f)


def test_order_parameter_other_arguments(bed):
    pos, rad, small, surf, _ = bed
    with pytest.raises(ValueError, match="n_shells"):
        ta.order_parameter(pos, rad, R_DRUM, 0.5, n_shells=0)
    with pytest.raises(TypeError, match="n_shells"):
        ta.order_parameter(pos, rad, R_DRUM, 0.5, n_shells=2.5)
    with pytest.raises(TypeError, match="small"):
        ta.order_parameter(pos, rad, R_DRUM, 0.5, small=small.astype(int))
    with pytest.raises(ValueError, match="small"):
        ta.order_parameter(pos, rad, R_DRUM, 0.5, small=small[:-1])
    with pytest.raises(ValueError, match="small"):
        ta.order_parameter(pos, np.full(rad.size, 1e-3), R_DRUM, 0.5)  # monodisperse
    with pytest.raises(TypeError, match="surface"):
        ta.order_parameter(pos, rad, R_DRUM, 0.5, surface=0.3)
    with pytest.raises(ValueError, match="outside the drum"):
        ta.order_parameter(pos * 1000.0, rad, R_DRUM, 0.5)  # mm instead of m
    with pytest.raises(ValueError, match="small_fraction"):
        ta.order_parameter(pos, rad, R_DRUM, 0.5, small_fraction=1.2)


def test_flowing_layer_other_arguments(bed):
    pos, rad, _, _, vel = bed
    with pytest.raises(ValueError, match="velocities"):
        ta.flowing_layer(pos, vel[:-1], rad, R_DRUM, 1.0)
    with pytest.raises(ValueError, match="velocities contains"):
        ta.flowing_layer(pos, _nan(vel), rad, R_DRUM, 1.0)
    with pytest.raises(ValueError, match="omega"):
        ta.flowing_layer(pos, vel, rad, R_DRUM, 0.0)
    with pytest.raises(ValueError, match="method"):
        ta.flowing_layer(pos, vel, rad, R_DRUM, 1.0, method="fast")
    with pytest.raises(ValueError, match="threshold"):
        ta.flowing_layer(pos, vel, rad, R_DRUM, 1.0, threshold=1.0)


def test_free_surface_other_arguments(bed):
    pos, rad, *_ = bed
    with pytest.raises(ValueError, match="reference"):
        ta.free_surface(pos, rad, R_DRUM, reference="middle")
    with pytest.raises(ValueError, match="column_width"):
        ta.free_surface(pos, rad, R_DRUM, column_width=0.0)
    with pytest.raises(ValueError, match="surface particle"):
        ta.free_surface(pos[:2], rad[:2], R_DRUM)
    with pytest.raises(ValueError, match="filling_fraction"):
        ta.FreeSurface.from_filling(1.0, 0.0, R_DRUM)
    with pytest.raises(ValueError, match="angle_deg"):
        ta.FreeSurface.from_angle(95.0, 0.0, R_DRUM)


SERIES_FITS = {
    "fit_saturation": (ta.fit_saturation, "q"),
    "fit_damped_cosine": (ta.fit_damped_cosine, "xi"),
    "fit_stretched_cosine": (ta.fit_stretched_cosine, "xi"),
    "fluctuation_spectrum": (ta.fluctuation_spectrum, "q"),
}


@pytest.mark.parametrize("name", sorted(SERIES_FITS))
def test_series_functions_reject_bad_input(name):
    func, yname = SERIES_FITS[name]
    t = np.linspace(0.0, 20.0, 200)
    y = 0.6 * (1 - np.exp(-t / 4)) if yname == "q" else np.cos(2 * np.pi * t / 2.5)
    func(t, y)
    with pytest.raises(ValueError, match="t is empty"):
        func(np.array([]), np.array([]))
    with pytest.raises(ValueError, match="mismatched lengths"):
        func(t, y[:-1])
    with pytest.raises(ValueError, match=f"{yname} contains 1 NaN"):
        func(t, _nan(y))
    with pytest.raises(ValueError, match="t contains"):
        func(_nan(t), y)
    with pytest.raises(ValueError, match="1-D"):
        func(t[:, None], y)
    with pytest.raises(TypeError, match="t must be"):
        func(None, y)
    with pytest.raises(ValueError, match="at least"):
        func(t[:2], y[:2])


def test_size_ratio_rejects_bad_input():
    phi = np.array([0.5, 0.67, 0.83])
    q = np.array([0.75, 0.5, 0.25])
    with pytest.raises(ValueError, match="phi is empty"):
        ta.fit_size_ratio([], [])
    with pytest.raises(ValueError, match="mismatched"):
        ta.fit_size_ratio(phi, q[:-1])
    with pytest.raises(ValueError, match="q_inf contains"):
        ta.fit_size_ratio(phi, _nan(q))
    with pytest.raises(ValueError, match="phi must lie"):
        ta.fit_size_ratio(phi * 2, q)
    with pytest.raises(ValueError, match="sigma"):
        ta.fit_size_ratio(phi, q, q_inf_err=[0.1, 0.0, 0.1])


def test_centroid_functions_reject_bad_input():
    frames = np.random.default_rng(0).normal(size=(4, 10, 3))
    species = np.arange(10) < 5
    with pytest.raises(ValueError, match="positions is empty"):
        ta.projected_separation(np.zeros((4, 0, 3)), species[:0])
    with pytest.raises(ValueError, match="species must have shape"):
        ta.projected_separation(frames, species[:-1])
    with pytest.raises(TypeError, match="species must be a boolean"):
        ta.centroid_distance(frames, species.astype(float))
    with pytest.raises(ValueError, match="positions contains"):
        ta.centroid_distance(_nan(frames), species)
    with pytest.raises(ValueError, match="angle_deg"):
        ta.projected_separation(frames, species, angle_deg=[0.0, 1.0])
    with pytest.raises(ValueError, match="some but not all"):
        ta.centroid_distance(frames, np.ones(10, dtype=bool))


def test_period_and_froude_helpers_reject_bad_input():
    with pytest.raises(ValueError, match="omega"):
        ta.recirculation_period(0.0, math.pi, 0.07, 0.1)
    with pytest.raises(ValueError, match="alpha"):
        ta.recirculation_period(1.0, 7.0, 0.07, 0.1)
    with pytest.raises(ValueError, match="mean_velocity"):
        ta.recirculation_period(1.0, math.pi, 0.07, 0.0)
    with pytest.raises(ValueError, match="length"):
        ta.froude_number(0.1, -1.0)
    with pytest.raises(TypeError, match="omega"):
        ta.rotational_froude_number("fast", 0.035)
    with pytest.raises(ValueError, match="drum_radius"):
        ta.rotational_froude_number(1.0, math.inf)
