"""Order parameter and shell profiles on synthetic beds with known answers."""

import math

import numpy as np
import pytest
from synthetic_beds import LENGTH, R_DRUM, make_bed

from tumbler import analysis as ta

CASES = [(f, phi) for f in (0.3, 0.5, 0.8) for phi in (0.33, 0.5)]


def test_disk_area_below_matches_monte_carlo(rng):
    pts = rng.uniform(-1, 1, size=(400_000, 2))
    for h in (-0.7, -0.2, 0.0, 0.4, 0.9):
        for rho in (0.3, 0.6, 1.0):
            inside = (np.hypot(*pts.T) <= rho) & (pts[:, 1] <= h)
            expect = 4.0 * inside.mean()
            assert ta.disk_area_below(rho, h) == pytest.approx(expect, abs=0.01)
    assert ta.disk_area_below(1.0, 0.0) == pytest.approx(math.pi / 2)
    assert ta.disk_area_below(1.0, 2.0) == pytest.approx(math.pi)
    assert ta.disk_area_below(1.0, -2.0) == 0.0


@pytest.mark.parametrize(("filling", "phi"), CASES)
def test_ideal_bed_exact_geometry_gives_one(filling, phi):
    """Uniform species at physical density, centres right up to the known surface."""
    rng = np.random.default_rng(int(filling * 100 + phi * 1000))
    pos, rad, small, surf, _ = make_bed(rng, filling, phi, angle_deg=25.0)
    q = ta.order_parameter(pos, rad, R_DRUM, filling, surface=surf.as_free_surface())
    print(f"ideal, known surface: f={filling} phi={phi} q={q:.4f}")
    assert q == pytest.approx(1.0, abs=0.02)


@pytest.mark.parametrize(("filling", "phi"), CASES)
def test_ideal_bed_realistic_with_fitted_surface_gives_one(filling, phi):
    """Centres one radius inside surface and wall (like a packing); surface fitted."""
    rng = np.random.default_rng(int(filling * 100 + phi * 1000) + 1)
    pos, rad, small, _, _ = make_bed(rng, filling, phi, angle_deg=-30.0, skin=True)
    op = ta.OrderParameter(11).compute(pos, rad, R_DRUM, filling)
    print(f"ideal, fitted surface: f={filling} phi={phi} q={op.q:.4f}")
    assert op.q == pytest.approx(1.0, abs=0.02)
    assert op.small_fraction == pytest.approx(phi, abs=0.01)
    # the small species is picked by radius by default
    assert op.n_small == int(small.sum())


def test_q_stable_in_n_shells():
    rng = np.random.default_rng(7)
    pos, rad, _, _, _ = make_bed(rng, 0.5, 0.5, angle_deg=28.0, skin=True)
    qs = [ta.order_parameter(pos, rad, R_DRUM, 0.5, n_shells=n) for n in range(9, 21)]
    print("q for n = 9..20:", np.round(qs, 4))
    assert max(qs) - min(qs) < 0.05


def test_random_mixture_gives_small_q():
    rng = np.random.default_rng(11)
    pos, rad, _, _, _ = make_bed(rng, 0.5, 0.5, angle_deg=20.0, kind="random", length=0.028)
    assert 4900 <= pos.shape[0] <= 5100
    surf = ta.free_surface(pos, rad, R_DRUM, reference="centres")
    q = ta.order_parameter(pos, rad, R_DRUM, 0.5, surface=surf)
    print(f"random mixture of {pos.shape[0]}: q={q:.4f}")
    assert q < 0.08


def test_random_mixture_q_is_the_mean_q_of_shuffled_species():
    """On a random mixture the exact floor agrees with the mean q of many random relabellings
    of the same bed (an independent estimate) and with the spread of q itself, does not depend
    on which beads are small, and falls as 1 / sqrt(N)."""
    rng = np.random.default_rng(17)
    pos, rad, small, _, _ = make_bed(rng, 0.5, 0.5, angle_deg=25.0, kind="random", skin=True)
    surf = ta.free_surface(pos, rad, R_DRUM)
    floor = ta.random_mixture_q(pos, rad, R_DRUM, small=small, surface=surf)
    shuffled = np.array(
        [
            ta.order_parameter(
                pos, rad, R_DRUM, small=rng.permutation(small), surface=surf, small_fraction=0.5
            )
            for _ in range(2000)
        ]
    )
    error = shuffled.std() / math.sqrt(len(shuffled))
    print(f"N = {len(pos)}: floor {floor:.4f}, shuffles {shuffled.mean():.4f} +- {error:.4f}")
    assert 0.0 < floor < 0.3
    assert floor == pytest.approx(shuffled.mean(), abs=4 * error)
    # the bed's own q is one draw of that distribution
    q = ta.order_parameter(pos, rad, R_DRUM, small=small, surface=surf, small_fraction=0.5)
    assert abs(q - floor) < 4 * shuffled.std()
    # only how many beads are small matters, not which
    op = ta.OrderParameter().compute(
        pos, rad, R_DRUM, small=rng.permutation(small), surface=surf, small_fraction=0.5
    )
    assert op.random_q == pytest.approx(floor, rel=1e-12)
    # the same bed repeated along the axis keeps its geometry and loses counting noise: the
    # floor falls towards the noise-free excess sum_i max(x n_i - rho_0 A_i, 0) / ideal
    x = small.mean()
    geometric = np.maximum(x * op.bead_counts - op.mean_density * op.shell_areas, 0).sum()
    geometric /= op.ideal_excess_count
    floors = []
    for copies in (1, 4, 64):
        tiled = np.concatenate([pos + [0.0, 0.0, c * LENGTH] for c in range(copies)])
        floors.append(
            ta.random_mixture_q(
                tiled, np.tile(rad, copies), R_DRUM, small=np.tile(small, copies), surface=surf
            )
        )
    print(f"floor with 1, 4, 64 copies: {np.round(floors, 4)}; noise-free {geometric:.4f}")
    assert floors[0] > floors[1] > floors[2] > geometric
    assert floors[2] == pytest.approx(geometric, abs=0.25 * (floors[0] - geometric))


def test_q_increases_with_segregation():
    """A partly segregated bed lies between the random and the ideal one."""
    rng = np.random.default_rng(3)
    pos_i, rad_i, small_i, surf, _ = make_bed(rng, 0.5, 0.5, angle_deg=10.0)
    pos_r, _, _, _, _ = make_bed(rng, 0.5, 0.5, angle_deg=10.0, kind="random")
    # swap half of the small beads for random small positions
    mix = pos_i.copy()
    idx = np.nonzero(small_i)[0][::2]
    mix[idx] = pos_r[idx]
    q = ta.order_parameter(mix, rad_i, R_DRUM, 0.5, surface=surf.as_free_surface())
    assert 0.3 < q < 0.7


def test_explicit_small_mask_swaps_species():
    rng = np.random.default_rng(5)
    pos, rad, small, surf, _ = make_bed(rng, 0.5, 0.5)
    q_default = ta.order_parameter(pos, rad, R_DRUM, 0.5, surface=surf.as_free_surface())
    q_mask = ta.order_parameter(pos, rad, R_DRUM, 0.5, small=small, surface=surf.as_free_surface())
    q_swapped = ta.order_parameter(
        pos, rad, R_DRUM, 0.5, small=~small, surface=surf.as_free_surface()
    )
    assert q_default == q_mask
    # counting the large beads instead: their excess sits in the outer shells, so the bed still
    # reads as strongly segregated, but not identically (the ideal reference differs)
    assert 0.5 < q_swapped < 1.5
    assert q_swapped != q_default


def test_results_raise_before_compute():
    op = ta.OrderParameter()
    with pytest.raises(AttributeError, match="compute"):
        _ = op.q


def test_shell_profiles_volume_fractions():
    rng = np.random.default_rng(9)
    pos, rad, small, surf, _ = make_bed(rng, 0.6, 0.5, kind="random", angle_deg=15.0)
    prof = ta.shell_profiles(pos, rad, R_DRUM, LENGTH, surface=surf.as_free_surface())
    ok = prof.areas > 0.3 * prof.areas.max()  # the small inner shells hold few large beads
    mean_total = np.sum(prof.total * prof.areas) / prof.areas.sum()
    assert mean_total == pytest.approx(0.6, abs=0.01)
    # every species at eta / 2 of the volume in a random 50/50 bed, total eta = 0.6
    assert np.allclose(prof.total[ok], 0.6, atol=0.06)
    assert np.allclose(prof.small[ok], 0.3, atol=0.06)
    assert prof.n_small.sum() == small.sum()
    assert prof.n_large.sum() == (~small).sum()
    assert prof.areas.sum() == pytest.approx(surf.bed_area)


# ------------------------------------------------------------------ what rho_0 is the mean over
@pytest.mark.parametrize("wrong", [0.9, 1.1])
def test_bed_reference_does_not_depend_on_the_filling_fraction(wrong):
    """With rho_0 over the bed below the surface (the default), q of an ideally segregated bed is
    1 whatever f is passed; read literally (rho_0 = N_s / (f pi R^2)), q moves with an f that
    does not match the area below the fitted surface, here 10 % off."""
    rng = np.random.default_rng(41)
    pos, rad, _, _, _ = make_bed(rng, 0.5, 0.5, angle_deg=-30.0, skin=True)
    q_bed = ta.order_parameter(pos, rad, R_DRUM)
    assert q_bed == pytest.approx(1.0, abs=0.02)
    assert ta.order_parameter(pos, rad, R_DRUM, 0.5 * wrong) == q_bed  # f is not used
    op = ta.OrderParameter(11, reference="filling_fraction").compute(pos, rad, R_DRUM, 0.5)
    matched = op.shell_areas.sum() / (0.5 * math.pi * R_DRUM**2)
    assert matched == pytest.approx(1.0, abs=0.03)  # this bed's surface matches its f
    q_f = ta.order_parameter(pos, rad, R_DRUM, 0.5 * wrong, reference="filling_fraction")
    print(f"f x {wrong}: q(bed) = {q_bed:.4f}, q(f) = {q_f:.4f}")
    assert abs(q_f - q_bed) > 0.04


def test_bed_reference_keeps_a_random_bed_near_zero_when_the_bed_is_larger_than_f():
    """A random mixture whose area below the fitted surface exceeds f pi R^2 by 8 % (a bed that
    dilated in flow): read literally, every shell's expected count is 8 % too high and q of a
    random bed is pushed to about 0, hiding the counting noise every other bed has; over the bed's
    own area q is that noise, small and positive."""
    rng = np.random.default_rng(11)
    pos, rad, _, _, _ = make_bed(rng, 0.5, 0.5, angle_deg=20.0, kind="random", length=0.028)
    surf = ta.free_surface(pos, rad, R_DRUM, reference="centres")
    op = ta.OrderParameter(11).compute(pos, rad, R_DRUM, surface=surf)
    f_small = op.shell_areas.sum() / (math.pi * R_DRUM**2) / 1.08
    q_bed, q_f = (
        ta.order_parameter(pos, rad, R_DRUM, f_small, surface=surf, reference=r)
        for r in ("bed", "filling_fraction")
    )
    print(f"random bed: q(bed) = {q_bed:.4f}, q(f 8 % small) = {q_f:.4f}")
    assert 0.0 < q_bed < 0.08
    assert q_f < 0.25 * q_bed  # pushed to about 0
    expected = op.mean_density * op.shell_areas
    assert expected.sum() == pytest.approx(op.n_small, rel=1e-12)  # the counts add up


def test_reference_is_checked():
    rng = np.random.default_rng(5)
    pos, rad, _, _, _ = make_bed(rng, 0.5, 0.5, angle_deg=10.0)
    with pytest.raises(ValueError, match="reference must be one of"):
        ta.OrderParameter(11, reference="drum")
    with pytest.raises(ValueError, match="needs the filling_fraction"):
        ta.order_parameter(pos, rad, R_DRUM, reference="filling_fraction")
    with pytest.raises(ValueError, match="filling_fraction"):
        ta.order_parameter(pos, rad, R_DRUM, 1.5)  # checked even where it is not used


def test_equal_weight_q_by_hand_on_a_flat_half_filled_bed(rng):
    """The paper's sentence read literally (each shell's density excess counted once), against
    a computation by hand: a level surface through the axis, so that shell i's bed area is half
    its annulus, pi (r_i+1^2 - r_i^2) / 2, and the ideal core has radius R sqrt(phi_s)."""
    n_shells, n_small, n_large = 11, 3000, 1500
    # small beads crowded towards the axis (but not ideally), large ones uniform over the bed
    rho_s = R_DRUM * np.sqrt(rng.uniform(0, 1, n_small)) ** 1.6
    rho_l = R_DRUM * np.sqrt(rng.uniform(0, 1, n_large))
    rho = np.r_[rho_s, rho_l]
    phi = rng.uniform(np.pi, 2 * np.pi, rho.size)  # the lower half: y < 0
    pos = np.c_[rho * np.cos(phi), rho * np.sin(phi), np.zeros(rho.size)]
    rad = np.r_[np.full(n_small, 1.0e-3), np.full(n_large, 1.5e-3)]
    small = np.r_[np.ones(n_small, bool), np.zeros(n_large, bool)]
    flat = ta.FreeSurface.from_angle(0.0, 0.0, R_DRUM)
    op = ta.OrderParameter(n_shells).compute(pos, rad, R_DRUM, small=small, surface=flat)

    edges = np.linspace(0, R_DRUM, n_shells + 1)
    area = np.pi * np.diff(edges**2) / 2
    counts = np.histogram(rho_s, edges)[0]
    rho0 = n_small / (np.pi * R_DRUM**2 / 2)
    phi_s = op.small_fraction
    r_s = R_DRUM * np.sqrt(phi_s)
    ideal = rho0 / phi_s * np.pi * np.diff(np.minimum(edges, r_s) ** 2) / 2
    expect = np.maximum(counts / area - rho0, 0).sum() / np.maximum(ideal / area - rho0, 0).sum()
    assert op.equal_weight_q == pytest.approx(expect, rel=1e-9)
    # the area-weighted q of the same bed, by hand as well: a different number
    by_area = np.maximum(counts - rho0 * area, 0).sum() / np.maximum(ideal - rho0 * area, 0).sum()
    assert op.q == pytest.approx(by_area, rel=1e-9)
    assert abs(op.equal_weight_q - op.q) > 0.05


@pytest.mark.parametrize(("filling", "phi"), [(0.5, 0.5), (0.8, 0.33)])
def test_equal_weight_q_is_one_for_the_ideal_bed_and_small_for_a_random_one(filling, phi):
    """Within the counting noise of the innermost shells, which hold few beads and count as
    much as the outer ones: on beds of 4500 beads it reaches 0.08, so the beds here are 4x as
    long (18000-23000 beads: 0.99-1.01 for the ideal bed, 0.01-0.04 for a random one)."""
    rng = np.random.default_rng(int(filling * 100 + phi * 1000) + 5)
    pos, rad, _, surf, _ = make_bed(rng, filling, phi, angle_deg=25.0, length=4 * LENGTH)
    op = ta.OrderParameter(11).compute(pos, rad, R_DRUM, surface=surf.as_free_surface())
    assert op.equal_weight_q == pytest.approx(1.0, abs=0.03)
    pos, rad, _, surf, _ = make_bed(
        rng, filling, phi, angle_deg=25.0, kind="random", length=4 * LENGTH
    )
    op = ta.OrderParameter(11).compute(pos, rad, R_DRUM, surface=surf.as_free_surface())
    assert op.equal_weight_q < 0.06
