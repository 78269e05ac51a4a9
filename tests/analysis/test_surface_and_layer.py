"""Free surface and flowing layer on synthetic frames with known answers."""

import math

import numpy as np
import pytest
from synthetic_beds import R_DRUM, TrueSurface, make_bed

from tumbler import analysis as ta


@pytest.mark.parametrize("angle", [-35.0, -12.0, 0.0, 8.0, 29.0, 40.0])
@pytest.mark.parametrize("filling", [0.3, 0.5, 0.7])
def test_tilted_surface_angle(angle, filling):
    rng = np.random.default_rng(int(1000 + 10 * angle + 100 * filling))
    pos, rad, _, surf, _ = make_bed(rng, filling, 0.5, angle_deg=angle, kind="random", skin=True)
    fit = ta.free_surface(pos, rad, R_DRUM)
    print(
        f"f={filling} angle={angle}: fitted {fit.angle_deg:.3f}, offset err "
        f"{(fit.offset - surf.offset) * 1e3:.3f} mm"
    )
    assert abs(fit.angle_deg - angle) < 0.5
    assert abs(fit.distance - surf.distance) < 1.0e-3  # within one small radius
    assert fit.filling_fraction == pytest.approx(filling, abs=0.02)


def test_surface_ignores_flying_particles():
    rng = np.random.default_rng(2)
    pos, rad, _, surf, _ = make_bed(rng, 0.5, 0.5, angle_deg=25.0, kind="random", skin=True)
    # a few beads thrown 5-10 mm above the surface
    k = np.arange(0, 40, 4)
    lift = rng.uniform(5e-3, 10e-3, k.size)
    pos[k, :2] += lift[:, None] * surf.normal
    fit = ta.free_surface(pos, rad, R_DRUM)
    assert abs(fit.angle_deg - 25.0) < 0.5


@pytest.mark.parametrize("filling, angle", [(0.2, -20.0), (0.5, 30.0), (0.63, 5.0), (0.9, 41.0)])
def test_free_surface_geometry_matches_the_segment_formulas(filling, angle):
    """FreeSurface.from_filling against the circular-segment formulas of synthetic_beds (written
    independently): distance, offset, chord, the bed's area and its area inside a radius."""
    true = TrueSurface.from_filling(filling, angle, R_DRUM)
    s = ta.FreeSurface.from_filling(filling, angle, R_DRUM)
    assert s.distance == pytest.approx(true.distance, rel=1e-9, abs=1e-12)
    assert s.offset == pytest.approx(true.offset, rel=1e-9, abs=1e-12)
    assert s.chord_length == pytest.approx(true.chord_length, rel=1e-9)
    assert s.bed_area == pytest.approx(true.bed_area, rel=1e-9)
    assert s.area_below(0.02) == pytest.approx(true.area_below(0.02), rel=1e-9, abs=1e-15)
    xy = np.array([[0.01, -0.02], [-0.005, 0.003]])
    np.testing.assert_allclose(s.depth(xy), true.depth(xy), rtol=1e-9, atol=1e-15)


def test_from_filling_and_geometry():
    s = ta.FreeSurface.from_filling(0.5, 30.0, R_DRUM)
    assert s.distance == pytest.approx(0.0, abs=1e-12)
    assert s.chord_length == pytest.approx(2 * R_DRUM)
    assert s.wall_arc == pytest.approx(math.pi)
    s8 = ta.FreeSurface.from_filling(0.8, -10.0, R_DRUM)
    assert s8.filling_fraction == pytest.approx(0.8)
    assert s8.angle_deg == pytest.approx(-10.0)
    assert ta.FreeSurface.from_angle(30.0, 0.0, R_DRUM).height(1.0) == pytest.approx(
        math.tan(math.radians(30.0))
    )


def _layer_frame(rng, filling, angle, omega, depth, v_surface, skin=True):
    """Rigid rotation everywhere, plus a downhill flow V (1 - d / depth) in the top layer."""
    pos, rad, _, surf, _ = make_bed(rng, filling, 0.5, angle_deg=angle, kind="random", skin=skin)
    xy = pos[:, :2]
    vel = np.zeros_like(pos)
    vel[:, :2] = omega * np.column_stack([-xy[:, 1], xy[:, 0]])
    d = surf.depth(xy)
    downhill = -math.copysign(1.0, omega) * surf.tangent
    in_layer = d < depth
    # in the layer the beads move downhill (rigid part replaced by the flow)
    vel[in_layer, :2] = (v_surface * (1.0 - d[in_layer] / depth))[:, None] * downhill
    vel[:, :2] += rng.normal(0.0, 0.003, size=(pos.shape[0], 2))  # thermal noise [m/s]
    return pos, vel, rad, surf


@pytest.mark.parametrize(
    ("filling", "angle", "omega", "depth"),
    [(0.5, 30.0, 1.5708, 8e-3), (0.5, -30.0, -1.5708, 12e-3), (0.35, 27.0, 1.5708, 6e-3)],
)
def test_layer_depth_zero_method(filling, angle, omega, depth):
    rng = np.random.default_rng(int(depth * 1e4))
    pos, vel, rad, _ = _layer_frame(rng, filling, angle, omega, depth, 0.25)
    layer = ta.flowing_layer(pos, vel, rad, R_DRUM, omega)
    print(
        f"f={filling}: depth {layer.depth * 1e3:.2f} mm (true {depth * 1e3} mm), "
        f"<v>={layer.mean_velocity:.4f}, method {layer.method}"
    )
    assert layer.method == "zero"
    # Measured errors 0.07, 0.39 and 0.18 mm; to 1 mm. Rejects the depth where the flow has
    # fallen to half its surface speed (depth / 2: 3-6 mm off) and a depth from the rigid
    # part's deviation at the noise level (several mm deeper).
    assert abs(layer.depth - depth) < 1.0e-3
    # <v> of V (1 - d / depth) over the layer: about V / 2 (less near the chord's ends)
    assert 0.08 < layer.mean_velocity < 0.14


def test_just_above_half_full_a_creeping_block_is_not_read_as_flow():
    """f = 0.53 (the surface ~1.6 mm above the axis, as a bed settled denser than its target
    sits), 5 cm/s at the surface, the solid block creeping 7 mm/s downhill relative to rigid
    rotation (as in a k_n = 600 N/m drum): "auto"
    must take the paper's zero criterion and find the 10 mm layer within a diameter; the
    "rigid" criterion (what "auto" chose for any h > 0) reads the creep as flow, far deeper."""
    rng = np.random.default_rng(7)
    depth = 10e-3
    pos, vel, rad, surf = _layer_frame(rng, 0.53, 25.0, 1.5708, depth, 0.05)
    assert 0 < surf.distance < 0.1 * R_DRUM
    block = surf.depth(pos[:, :2]) >= depth
    vel[block, :2] += 0.007 * -surf.tangent  # downhill for omega > 0
    layer = ta.flowing_layer(pos, vel, rad, R_DRUM, 1.5708)
    assert layer.method == "zero"
    assert abs(layer.depth - depth) < 2.0 * rad.max()
    rigid = ta.flowing_layer(pos, vel, rad, R_DRUM, 1.5708, method="rigid")
    assert rigid.depth > depth + 4.0 * rad.max()


def test_layer_depth_rigid_method_above_half():
    rng = np.random.default_rng(4)
    depth = 9e-3
    pos, vel, rad, surf = _layer_frame(rng, 0.7, 32.0, 1.5708, depth, 0.25)
    layer = ta.flowing_layer(pos, vel, rad, R_DRUM, 1.5708)
    print(f"f=0.7: depth {layer.depth * 1e3:.2f} mm (true {depth * 1e3} mm), {layer.method}")
    assert layer.method == "rigid"
    assert abs(layer.depth - depth) < 1.5e-3  # measured 1.07 mm; depth / 2 would be 4.5 mm off
    assert layer.length == pytest.approx(surf.chord_length, rel=0.02)


def test_recirculation_period_and_froude_paper_values():
    omega = 15 * 2 * math.pi / 60
    # paper: half full, alpha = pi, l = D = 7 cm, <v> = 12.5 cm/s -> T = 2.56 s, Fr = 2.3e-2
    assert ta.recirculation_period(omega, math.pi, 0.07, 0.125) == pytest.approx(2.56, abs=0.005)
    assert ta.froude_number(0.125, 0.07) == pytest.approx(2.28e-2, abs=1e-4)
    assert ta.rotational_froude_number(omega, 0.035) == pytest.approx(omega**2 * 0.035 / 9.81)


def test_layer_result_helpers():
    rng = np.random.default_rng(8)
    pos, vel, rad, _ = _layer_frame(rng, 0.5, 30.0, 1.5708, 8e-3, 0.25)
    layer = ta.flowing_layer(pos, vel, rad, R_DRUM, 1.5708)
    assert layer.alpha == pytest.approx(math.pi, abs=0.05)
    expect = layer.alpha / 1.5708 + layer.length / layer.mean_velocity
    assert layer.recirculation_period == pytest.approx(expect)
    assert layer.froude == pytest.approx(layer.mean_velocity**2 / (layer.length * 9.81))
