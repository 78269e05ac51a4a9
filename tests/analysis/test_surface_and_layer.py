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


# --- the layer's speeds and times: mid-chord surface speed, pass times, the paper's <v> ---------


def _mid_chord_frame(rng, angle, omega, v_top, v_rest=0.03):
    """A half-filled bed whose top beads (centres <= 3 mm deep) in the middle fifth of the
    chord move downhill at ``v_top``, the other top beads and the deeper ones at ``v_rest``;
    every bead also has a velocity normal to the surface and along the axis, which must not
    count. Returns (positions, velocities, radii, true surface)."""
    pos, rad, _, surf, _ = make_bed(rng, 0.5, 0.5, angle_deg=angle, kind="random", skin=True)
    xy = pos[:, :2]
    downhill = -math.copysign(1.0, omega) * surf.tangent
    d = surf.depth(xy)
    mid = (d <= 2 * rad.max()) & (np.abs(xy @ surf.tangent) <= 0.2 * 0.5 * surf.chord_length)
    speed = np.where(mid, v_top, v_rest) + rng.normal(0.0, 0.003, pos.shape[0])
    vel = np.zeros_like(pos)
    vel[:, :2] = speed[:, None] * downhill + rng.normal(0.0, 0.05, (pos.shape[0], 1)) * surf.normal
    vel[:, 2] = rng.normal(0.0, 0.05, pos.shape[0])
    return pos, vel, rad, surf


@pytest.mark.parametrize(("angle", "omega"), [(30.0, 1.5708), (-28.0, -1.5708)])
def test_surface_speed_mid_chord_is_the_speed_of_the_top_beads_at_mid_chord(angle, omega):
    """Three frames whose top beads at mid-chord move downhill at 0.15 m/s, all others at 0.03:
    the mid-chord speed is 0.15 within the noise, on the true surface and on the fitted one.
    Rejects an average over the whole chord's top or over the whole layer (well below 0.1) and a
    speed with the wrong downhill sign (negative)."""
    rng = np.random.default_rng(11 if omega > 0 else 12)
    frames = [_mid_chord_frame(rng, angle, omega, 0.15) for _ in range(3)]
    pos = np.stack([f[0] for f in frames])
    vel = np.stack([f[1] for f in frames])
    rad = frames[0][2]
    true = [f[3].as_free_surface() for f in frames]
    known = ta.surface_speed_mid_chord(pos, vel, rad, R_DRUM, omega, surfaces=true)
    assert known == pytest.approx(0.15, abs=1.5e-3)
    # The fitted surface lies on the bead tops, about a radius above the true one: the window is
    # then a little shallower, still inside the fast beads.
    fitted = ta.surface_speed_mid_chord(pos, vel, rad, R_DRUM, omega)
    assert fitted == pytest.approx(0.15, abs=0.01)
    whole_chord = ta.surface_speed_mid_chord(
        pos, vel, rad, R_DRUM, omega, surfaces=true, chord_fraction=1.0
    )
    assert whole_chord < 0.1
    # one frame, (N, 3), gives that frame's value
    single = ta.surface_speed_mid_chord(pos[0], vel[0], rad, R_DRUM, omega, surfaces=true[0])
    assert single == pytest.approx(0.15, abs=3e-3)


def test_mid_chord_surface_speed_exceeds_the_chord_average_of_the_same_layer():
    """On the linear layer V (1 - d / depth) over rigid rotation, the mid-chord surface speed is
    V (1 - <d> / depth) over the window's beads (computed from their true depths), while the
    chord average of the layer (``FlowingLayer.mean_velocity``) is about V / 2: two different
    quantities of the same flow."""
    rng = np.random.default_rng(21)
    depth, v_surface = 10e-3, 0.2
    pos, vel, rad, surf = _layer_frame(rng, 0.5, 30.0, 1.5708, depth, v_surface)
    d = surf.depth(pos[:, :2])
    window = (d <= 2 * rad.max()) & (np.abs(pos[:, :2] @ surf.tangent) <= 0.2 * R_DRUM)
    expect = v_surface * (1.0 - d[window].mean() / depth)
    speed = ta.surface_speed_mid_chord(
        pos, vel, rad, R_DRUM, 1.5708, surfaces=surf.as_free_surface()
    )
    assert speed == pytest.approx(expect, abs=2e-3)  # thermal noise 3 mm/s over ~80 beads
    chord_average = ta.flowing_layer(pos, vel, rad, R_DRUM, 1.5708).mean_velocity
    assert speed > 1.4 * chord_average


def _rigid_frames(rng, filling, angle, omega, n_frames):
    """``n_frames`` copies of one bed in rigid rotation (positions fixed: only the velocities
    decide who is in the layer). Returns (positions, velocities, radii, true surface)."""
    pos, rad, _, surf, _ = make_bed(rng, filling, 0.5, angle_deg=angle, kind="random", skin=True)
    xy = pos[:, :2]
    vel = np.zeros_like(pos)
    vel[:, :2] = omega * np.column_stack([-xy[:, 1], xy[:, 0]])
    return np.repeat(pos[None], n_frames, 0), np.repeat(vel[None], n_frames, 0), rad, surf


def test_layer_pass_times_counts_complete_passes_in_whole_frames():
    """Half full, rigid rotation (the block moves uphill: nobody is in the layer) and four
    beads sent downhill at 0.1 m/s in known frames of 12 taken 0.1 s apart: bead 0 in frames
    2-5 and again in 8, bead 1 in 3-9, bead 2 in 0-3 (cut by the start), bead 3 in 9-11 (cut
    by the end). The passes are 0.4, 0.1 and 0.7 s (m frames x 0.1 s), mean 0.4 s. Rejects
    counting the cut passes (5 passes, mean 0.36 s) and timing a pass from its first to its
    last frame, (m - 1) x 0.1 s (0.3, 0.0 and 0.6 s)."""
    rng = np.random.default_rng(31)
    pos, vel, rad, surf = _rigid_frames(rng, 0.5, 30.0, 1.5708, 12)
    downhill = -surf.tangent  # omega > 0
    beads = rng.choice(pos.shape[1], 4, replace=False)
    for bead, frames in zip(
        beads, ([2, 3, 4, 5, 8], range(3, 10), range(4), range(9, 12)), strict=True
    ):
        vel[list(frames), bead, :2] = 0.1 * downhill
    passes = ta.layer_pass_times(
        pos, vel, rad, R_DRUM, 1.5708, 0.1, surfaces=surf.as_free_surface()
    )
    order = np.lexsort((passes.first_frames, passes.beads))
    got = sorted(zip(passes.beads[order].tolist(), passes.first_frames[order].tolist(),
                     np.round(passes.durations[order], 12).tolist(), strict=True))  # fmt: skip
    want = sorted([(beads[0], 2, 0.4), (beads[0], 8, 0.1), (beads[1], 3, 0.7)])
    assert got == want
    assert passes.count == 3
    assert passes.mean == pytest.approx(0.4)
    assert passes.in_layer.shape == (12, pos.shape[1])
    assert passes.in_layer.sum() == 5 + 7 + 4 + 3


def test_layer_pass_times_above_half_full_use_rigid_rotation_as_the_reference():
    """f = 0.7: rigid rotation itself carries the block above the axis downhill, so the plain
    downhill criterion would hold those beads in the layer in every frame; relative to rigid
    rotation ("auto" picks "rigid" here, as flowing_layer does) the top flows (V (1 - d /
    depth), in every frame: no complete pass) and one block bead that runs at 0.5 V relative
    to rigid rotation in frames 2-4 makes the only pass, 0.3 s."""
    rng = np.random.default_rng(41)
    depth, v_surface, omega = 5e-3, 0.2, 1.5708
    pos, vel, rad, surf = _rigid_frames(rng, 0.7, 32.0, omega, 8)
    assert surf.distance > 2 * depth  # the block between the layer and the axis moves downhill
    d = surf.depth(pos[0, :, :2])
    downhill = -surf.tangent
    top = d < depth
    vel[:, top, :2] += (v_surface * (1.0 - d[top] / depth))[:, None] * downhill
    block = (d > 1.5 * depth) & (d < surf.distance - 1e-3)  # in the block, above the axis
    bead = int(np.nonzero(block)[0][0])
    vel[2:5, bead, :2] += 0.5 * v_surface * downhill
    true = surf.as_free_surface()
    passes = ta.layer_pass_times(pos, vel, rad, R_DRUM, omega, 0.1, surfaces=true)
    assert passes.beads.tolist() == [bead]
    assert passes.durations.tolist() == pytest.approx([0.3])
    plain = ta.layer_pass_times(pos, vel, rad, R_DRUM, omega, 0.1, surfaces=true, method="zero")
    assert plain.in_layer[0, bead]  # the wrong criterion: in the layer in every frame


def test_layer_pass_times_refuses_bad_input():
    rng = np.random.default_rng(51)
    pos, vel, rad, surf = _rigid_frames(rng, 0.5, 30.0, 1.5708, 4)
    with pytest.raises(ValueError, match=r"\(F, N, 3\)"):
        ta.layer_pass_times(pos[0], vel[0], rad, R_DRUM, 1.5708, 0.1)
    with pytest.raises(ValueError, match="at least 3 frames"):
        ta.layer_pass_times(pos[:2], vel[:2], rad, R_DRUM, 1.5708, 0.1)
    with pytest.raises(ValueError, match="sample_interval"):
        ta.layer_pass_times(pos, vel, rad, R_DRUM, 1.5708, 0.0)
    with pytest.raises(ValueError, match="one per frame"):
        ta.layer_pass_times(pos, vel, rad, R_DRUM, 1.5708, 0.1, surfaces=[surf.as_free_surface()])
    with pytest.raises(ValueError, match="velocities"):
        ta.layer_pass_times(pos, vel[:, :-1], rad, R_DRUM, 1.5708, 0.1)
    with pytest.raises(ValueError, match="chord_fraction"):
        ta.surface_speed_mid_chord(pos, vel, rad, R_DRUM, 1.5708, chord_fraction=1.5)


def test_paper_mean_velocity_reproduces_the_papers_numbers():
    """The paper's <v> is derived from its period: T = 2.56 s at 15 rpm, alpha = pi, l = 7 cm
    gives 0.07 / (2.56 - 2) = 12.5 cm/s; its 80 % case (alpha and l of that fill, T = 3.18 s)
    gives 11.6 cm/s, not the 12.5 it says holds "in each case". The inverse of
    recirculation_period. Rejects the printed T = Omega / alpha + l / <v> (3.4 cm/s)."""
    omega = math.pi / 2  # 15 rpm
    v_half = ta.paper_mean_velocity(2.56, omega, 0.07)
    assert v_half == pytest.approx(0.125, rel=1e-12)
    assert v_half == pytest.approx(ta.paper_mean_velocity(2.56, -omega, 0.07, math.pi))
    assert abs(0.07 / (2.56 - omega / math.pi) - v_half) > 0.09  # the typo's value, 3.4 cm/s
    s = ta.FreeSurface.from_filling(0.8, 0.0, R_DRUM)
    v_80 = ta.paper_mean_velocity(3.18, omega, s.chord_length, s.wall_arc)
    assert v_80 == pytest.approx(0.116, abs=5e-4)
    period = ta.recirculation_period(omega, 2.5, 0.05, 0.08)
    assert ta.paper_mean_velocity(period, omega, 0.05, 2.5) == pytest.approx(0.08, rel=1e-12)


@pytest.mark.parametrize("period", [2.0, 1.5, 0.2])
def test_paper_mean_velocity_refuses_a_period_not_longer_than_the_time_in_the_block(period):
    """T <= alpha / Omega (2 s half full at 15 rpm) leaves no time for the layer: a clear error,
    never an infinite or negative <v>."""
    with pytest.raises(ValueError, match="no finite <v>"):
        ta.paper_mean_velocity(period, math.pi / 2, 0.07)


def test_paper_mean_velocity_refuses_bad_input():
    with pytest.raises(ValueError, match="period"):
        ta.paper_mean_velocity(0.0, 1.0, 0.07)
    with pytest.raises(ValueError, match="omega"):
        ta.paper_mean_velocity(2.56, 0.0, 0.07)
    with pytest.raises(ValueError, match="chord_length"):
        ta.paper_mean_velocity(2.56, 1.0, -0.07)
    with pytest.raises(ValueError, match="arc"):
        ta.paper_mean_velocity(2.56, 1.0, 0.07, 7.0)
    with pytest.raises(ValueError, match="period"):
        ta.paper_mean_velocity(math.nan, 1.0, 0.07)


def test_wall_layer_speed_ratio_of_rigid_rotation_slip_and_rolling():
    """Known answers: beads turning rigidly with the drum give 1, a bed at rest 0, a wall
    layer turning at 0.9 Omega 0.9 (slip), in either sense of rotation and over stacked
    frames; beads away from the wall do not count."""
    from tumbler.analysis import wall_layer_speed_ratio

    rng = np.random.default_rng(3)
    big_r, r, omega = 0.035, 0.001, 1.5
    angles = rng.uniform(np.pi, 2 * np.pi, 200)
    rho = np.r_[np.full(100, big_r - 1.1 * r), rng.uniform(0.01, 0.02, 100)]  # wall, inside
    x = np.column_stack([rho * np.cos(angles), rho * np.sin(angles), np.zeros(200)])
    rigid = np.column_stack([-omega * x[:, 1], omega * x[:, 0], np.zeros(200)])
    radii = np.full(200, r)
    assert wall_layer_speed_ratio(x, rigid, radii, big_r, omega) == pytest.approx(1.0)
    assert wall_layer_speed_ratio(x, 0.0 * rigid, radii, big_r, omega) == 0.0
    slow = rigid.copy()
    slow[:100] *= 0.9  # the wall layer slips, the inside does not count
    assert wall_layer_speed_ratio(x, slow, radii, big_r, omega) == pytest.approx(0.9)
    inner = rigid.copy()
    inner[100:] *= 0.0  # only the inside changes: nothing seen
    assert wall_layer_speed_ratio(x, inner, radii, big_r, omega) == pytest.approx(1.0)
    # clockwise drum: the same ratios; frames stacked: the same as one frame
    assert wall_layer_speed_ratio(x, -slow, radii, big_r, -omega) == pytest.approx(0.9)
    stacked = wall_layer_speed_ratio(np.stack([x, x]), np.stack([slow, slow]), radii, big_r, omega)
    assert stacked == pytest.approx(0.9)
    with pytest.raises(ValueError, match="no bead lies within 1.3 radii of the wall"):
        wall_layer_speed_ratio(x[100:], rigid[100:], radii[100:], big_r, omega)
    with pytest.raises(ValueError, match="reach must be > 1"):
        wall_layer_speed_ratio(x, rigid, radii, big_r, omega, reach=0.5)
    with pytest.raises(ValueError, match="omega"):
        wall_layer_speed_ratio(x, rigid, radii, big_r, 0.0)
