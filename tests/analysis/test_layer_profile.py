"""The flowing layer's velocity profile on the line through the drum centre perpendicular to the
surface (layer_profile), on synthetic beds with known profiles."""

import math

import numpy as np
import pytest
from synthetic_beds import R_DRUM, make_bed

from tumbler import analysis as ta
from tumbler.analysis.flowing_layer import LayerProfile, layer_profile

OMEGA = 1.5708  # rad/s


def _linear_bed(seed, angle, omega, depth, u0, filling=0.5):
    """Every bead moves along the surface at u0 (1 - d / depth) downhill (negative below
    ``depth``): the profile is linear through its zero at ``depth``."""
    rng = np.random.default_rng(seed)
    pos, rad, _, surf, _ = make_bed(rng, filling, 0.5, angle_deg=angle, kind="random")
    downhill = -math.copysign(1.0, omega) * surf.tangent
    u = u0 * (1.0 - surf.depth(pos) / depth)
    vel = np.zeros_like(pos)
    vel[:, :2] = u[:, None] * downhill
    return pos, vel, rad, surf


@pytest.mark.parametrize(("angle", "omega"), [(30.0, OMEGA), (-28.0, -OMEGA)])
def test_linear_profile_gives_its_zero(angle, omega):
    """u = u0 (1 - d / 9 mm): each bin's mean is u0 (1 - d / 9 mm) at a depth inside the bin
    (so within u0 bin / (2 x 9 mm) of the value at its centre), the zero crossing is 9 mm
    within a third of a bin, the rigid-rotation profile is |Omega| (h - d) at those depths.
    Beads outside the band, however fast, do not count."""
    depth, u0 = 9e-3, 0.2
    pos, vel, rad, surf = _linear_bed(1, angle, omega, depth, u0)
    along = pos[:, :2] @ surf.tangent
    half = 2.0 * rad.max()
    # beads far off the centre line moving at 100 m/s: a band that took them would fail
    off = np.abs(along) > 2.5 * half
    vel[off] *= 500.0
    prof = layer_profile(pos, vel, rad, R_DRUM, omega, surfaces=surf.as_free_surface())
    assert isinstance(prof, LayerProfile)
    assert prof.half_width == half and prof.bin_width == pytest.approx(rad.mean())
    filled = prof.count > 0
    centre_value = u0 * (1.0 - prof.depth / depth)
    slack = u0 * prof.bin_width / (2.0 * depth) * (1 + 1e-9)
    assert np.all(np.abs(prof.velocity[filled] - centre_value[filled]) <= slack)
    assert np.all(np.isnan(prof.velocity[~filled]))
    assert prof.zero_depth == pytest.approx(depth, abs=prof.bin_width / 3.0)
    rigid = abs(omega) * (surf.distance - prof.depth)
    assert np.all(
        np.abs(prof.rigid_velocity[filled] - rigid[filled])
        <= abs(omega) * 0.5 * prof.bin_width * (1 + 1e-9)
    )
    d = surf.depth(pos)
    in_band = (np.abs(along) <= half) & (d >= 0) & (d < prof.edges[-1])
    assert prof.count.sum() == np.count_nonzero(in_band)
    assert prof.edges[0] == 0.0 and prof.edges[-1] >= surf.distance + R_DRUM
    # the band is a parameter: a wider one takes more beads and the same linear profile
    wide = layer_profile(pos, vel / np.where(off, 500.0, 1.0)[:, None], rad, R_DRUM, omega,
                         surfaces=surf.as_free_surface(), half_width=3.0 * half)  # fmt: skip
    assert wide.count.sum() > 2.5 * prof.count.sum()
    assert wide.zero_depth == pytest.approx(depth, abs=wide.bin_width / 3.0)


def _layer_over_rigid_rotation(seed, filling, angle, omega, depth, v_surface):
    """Rigid rotation, replaced in the top ``depth`` by V (1 - d / depth) downhill, plus noise
    (tests/analysis/test_surface_and_layer.py's synthetic layer)."""
    rng = np.random.default_rng(seed)
    pos, rad, _, surf, _ = make_bed(rng, filling, 0.5, angle_deg=angle, kind="random", skin=True)
    xy = pos[:, :2]
    vel = np.zeros_like(pos)
    vel[:, :2] = omega * np.column_stack([-xy[:, 1], xy[:, 0]])
    d = surf.depth(xy)
    downhill = -math.copysign(1.0, omega) * surf.tangent
    top = d < depth
    vel[top, :2] = (v_surface * (1.0 - d[top] / depth))[:, None] * downhill
    vel[:, :2] += rng.normal(0.0, 0.003, size=(pos.shape[0], 2))
    return pos, vel, rad, surf


@pytest.mark.parametrize(
    ("filling", "angle", "omega", "depth"),
    [(0.5, 30.0, OMEGA, 8e-3), (0.5, -30.0, -OMEGA, 12e-3), (0.35, 27.0, OMEGA, 6e-3)],
)
def test_zero_depth_agrees_with_flowing_layer(filling, angle, omega, depth):
    """A layer V (1 - d / depth) over rigid rotation, surface fitted: the profile's zero is
    the true depth within 1 mm and flowing_layer's (paper criterion, its wider strip) within
    one bin."""
    pos, vel, rad, _ = _layer_over_rigid_rotation(
        int(depth * 1e4), filling, angle, omega, depth, 0.25
    )
    prof = layer_profile(pos, vel, rad, R_DRUM, omega)
    layer = ta.flowing_layer(pos, vel, rad, R_DRUM, omega, method="zero")
    assert abs(prof.zero_depth - depth) < 1e-3
    assert abs(prof.zero_depth - layer.depth) <= prof.bin_width
    # the block under the layer moves uphill (f <= 0.5) at the rigid speed
    deep = (prof.depth > depth + 2e-3) & (prof.count > 0)
    np.testing.assert_allclose(prof.velocity[deep], prof.rigid_velocity[deep], atol=3e-3)
    assert np.all(prof.rigid_velocity[deep] < 0)


def test_frames_are_pooled_each_with_its_own_surface():
    """Frame 2 is frame 1 turned by 20 deg about the axis (positions, velocities and surface):
    the pooled profile has twice the counts and the same velocities; one surface for both
    frames (the first one's) gives a different profile."""
    pos, vel, rad, surf = _linear_bed(4, 30.0, OMEGA, 9e-3, 0.2)
    c, s = math.cos(math.radians(20.0)), math.sin(math.radians(20.0))
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    pos2, vel2 = pos @ rot.T, vel @ rot.T
    surf1 = surf.as_free_surface()
    surf2 = ta.FreeSurface(
        angle=surf1.angle + math.radians(20.0),
        offset=surf1.distance / math.cos(surf1.angle + math.radians(20.0)),
        drum_radius=R_DRUM,
    )
    one = layer_profile(pos, vel, rad, R_DRUM, OMEGA, surfaces=surf1)
    both = layer_profile(
        np.stack([pos, pos2]), np.stack([vel, vel2]), rad, R_DRUM, OMEGA, surfaces=[surf1, surf2]
    )
    assert both.n_frames == 2
    np.testing.assert_array_equal(both.count, 2 * one.count)
    np.testing.assert_allclose(both.velocity, one.velocity, rtol=1e-9, atol=1e-12)
    assert both.zero_depth == pytest.approx(one.zero_depth, rel=1e-9)
    same = layer_profile(
        np.stack([pos, pos2]), np.stack([vel, vel2]), rad, R_DRUM, OMEGA, surfaces=surf1
    )
    assert not np.array_equal(same.count, both.count)


def test_no_downhill_flow_gives_zero_depth():
    """Rigid rotation of a bed at most half full: everything on the centre line moves uphill,
    so there is no layer (zero_depth 0, as flowing_layer)."""
    rng = np.random.default_rng(9)
    pos, rad, _, surf, _ = make_bed(rng, 0.4, 0.5, angle_deg=25.0, kind="random")
    vel = np.zeros_like(pos)
    vel[:, 0], vel[:, 1] = -OMEGA * pos[:, 1], OMEGA * pos[:, 0]
    prof = layer_profile(pos, vel, rad, R_DRUM, OMEGA, surfaces=surf.as_free_surface())
    assert prof.zero_depth == 0.0
    filled = prof.count > 0
    np.testing.assert_allclose(prof.velocity[filled], prof.rigid_velocity[filled], rtol=1e-9)


def test_layer_profile_refuses_bad_input():
    pos, vel, rad, surf = _linear_bed(2, 30.0, OMEGA, 9e-3, 0.2)
    s = surf.as_free_surface()
    layer_profile(pos, vel, rad, R_DRUM, OMEGA, surfaces=s)  # the good call works
    with pytest.raises(ValueError, match="velocities"):
        layer_profile(pos, vel[:-1], rad, R_DRUM, OMEGA, surfaces=s)
    with pytest.raises(ValueError, match="radii"):
        layer_profile(pos, vel, rad[:-1], R_DRUM, OMEGA, surfaces=s)
    with pytest.raises(ValueError, match="omega"):
        layer_profile(pos, vel, rad, R_DRUM, 0.0, surfaces=s)
    with pytest.raises(ValueError, match="drum_radius"):
        layer_profile(pos, vel, rad, -R_DRUM, OMEGA, surfaces=s)
    with pytest.raises(ValueError, match="bin_width"):
        layer_profile(pos, vel, rad, R_DRUM, OMEGA, surfaces=s, bin_width=0.0)
    with pytest.raises(ValueError, match="half_width"):
        layer_profile(pos, vel, rad, R_DRUM, OMEGA, surfaces=s, half_width=-1e-3)
    with pytest.raises(ValueError, match="surfaces"):
        layer_profile(np.stack([pos, pos]), np.stack([vel, vel]), rad, R_DRUM, OMEGA, surfaces=[s])
    with pytest.raises(TypeError, match="surface"):
        layer_profile(pos, vel, rad, R_DRUM, OMEGA, surfaces=3.0)
    with pytest.raises(ValueError, match="half_width"):  # a band no bead lies in
        layer_profile(pos[:3], vel[:3], rad[:3], R_DRUM, OMEGA, surfaces=s, half_width=1e-9)
