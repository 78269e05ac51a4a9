"""Coarse-grained fields on synthetic beds with known answers: solid fraction, conservation of
volume, velocity (uniform, rigid rotation, mass weighting), granular temperature, species
concentration, time averaging, axial slabs, netCDF round trip, the plot and bad input."""

import math

import numpy as np
import pytest
import xarray as xr
from matplotlib.collections import QuadMesh
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from matplotlib.quiver import Quiver
from synthetic_beds import R_DRUM, make_bed

from tumbler.analysis import coarse_graining as cg
from tumbler.analysis import plots

LENGTH = 0.05  # m: twice the synthetic default, for a smaller sampling error
WIDTH = 2.0e-3  # m
SPACING = 1.0e-3  # m
OMEGA = 1.5708  # rad/s (15 rpm)


def _bed(seed, filling=0.5, angle=0.0, kind="random", length=LENGTH, small_fraction=0.5):
    rng = np.random.default_rng(seed)
    pos, rad, small, surf, r_s = make_bed(
        rng, filling, small_fraction, angle_deg=angle, kind=kind, length=length
    )
    pos[:, 2] -= 0.5 * length  # the package's axis runs over [-L/2, L/2)
    return pos, rad, np.where(small, 0, 1), surf, r_s


def _grain(pos, vel, rad, species, length=LENGTH, **kw):
    kw = {"width": WIDTH, "spacing": SPACING, **kw}
    return cg.coarse_grain(pos, vel, rad, species, drum_radius=R_DRUM, drum_length=length, **kw)


def _nodes(ds):
    xx, yy = np.meshgrid(ds["x"].values, ds["y"].values)
    return xx, yy


def _bulk(ds, surf, margin):
    """Nodes deeper than ``margin`` below the true surface and farther than it from the wall."""
    xx, yy = _nodes(ds)
    depth = surf.depth(np.stack([xx, yy], axis=-1))
    return (depth > margin) & (np.hypot(xx, yy) < R_DRUM - margin)


@pytest.fixture(scope="module")
def bed():
    return _bed(11)


@pytest.mark.parametrize("kernel", ["gaussian", "lucy"])
def test_uniform_bed_gives_its_solid_fraction_in_the_bulk(bed, kernel):
    """Centres uniform at packing 0.6 (make_bed's eta): the bulk mean of phi is 0.6 within three
    standard errors of the particle count in the bulk. A phi without the 1/L, with radii for
    volumes or a kernel not normalised to 1 is off by far more."""
    pos, rad, species, surf, _ = bed
    ds = _grain(pos, np.zeros_like(pos), rad, species, kernel=kernel)
    cutoff = ds.attrs["cutoff"]
    bulk = _bulk(ds, surf, cutoff + 1e-3)
    phi = ds["solid_fraction"].values[bulk]
    # sampling error of the volume in the bulk: sqrt(sum V_i^2) / sum V_i (Poisson counts)
    vol = 4.0 / 3.0 * math.pi * rad**3
    inside = surf.depth(pos) > 1e-3  # roughly the beads that feed the bulk nodes
    rel = math.sqrt(float((vol[inside] ** 2).sum())) / float(vol[inside].sum())
    assert abs(phi.mean() - 0.6) < 3.0 * 0.6 * rel + 1e-3, (phi.mean(), rel)
    if kernel == "gaussian":
        # node-to-node scatter of a Poisson bed: Var phi = sum_s n_s V_s^2 int W^2 / L^2 with
        # int W^2 = 1 / (4 pi w^2) and n_s the species' number per bed area; a wrong width fails
        bed_area = surf.bed_area
        n_vs2 = sum(
            np.count_nonzero(species == s) / bed_area * vol[species == s][0] ** 2 for s in (0, 1)
        )
        expected = math.sqrt(n_vs2 / (4 * math.pi * WIDTH**2)) / LENGTH
        assert phi.std() == pytest.approx(expected, rel=0.25)


@pytest.mark.parametrize("kernel", ["gaussian", "lucy"])
@pytest.mark.parametrize("slabs", [None, 3])
def test_integral_of_phi_is_the_particle_volume_even_at_the_wall(kernel, slabs):
    """sum(phi) h^2 L = total particle volume to 1e-12, with a third of the beads on or within
    0.1 mm of the wall (their kernels reach out of the drum: a kernel cut at the wall, or one
    normalised analytically instead of on the grid, loses volume). The same for the mass and
    for each species; the species fractions add up to phi."""
    rng = np.random.default_rng(5)
    n = 600
    a = 2 * np.pi * rng.random(n)
    rho = np.where(
        np.arange(n) % 3 == 0, R_DRUM - 1e-4 * rng.random(n), R_DRUM * np.sqrt(rng.random(n))
    )
    rho[:5] = R_DRUM  # exactly on the wall
    pos = np.column_stack([rho * np.cos(a), rho * np.sin(a), LENGTH * (rng.random(n) - 0.5)])
    rad = np.where(rng.random(n) < 0.5, 1.0e-3, 1.5e-3)
    species = (rad > 1.2e-3).astype(int)
    masses = 2500.0 * 4 / 3 * math.pi * rad**3 * rng.uniform(0.5, 2.0, n)
    ds = _grain(pos, rng.normal(size=(n, 3)), rad, species, kernel=kernel, axial_slabs=slabs,
                masses=masses, spacing=0.5e-3 if kernel == "lucy" else SPACING)  # fmt: skip
    h = ds.attrs["spacing"]
    slab = LENGTH / (slabs or 1)
    vol = 4.0 / 3.0 * math.pi * rad**3
    total = float(ds["solid_fraction"].sum()) * h * h * slab
    assert total == pytest.approx(vol.sum(), rel=1e-12)
    assert float(ds["mass_density"].sum()) * h * h * slab == pytest.approx(masses.sum(), rel=1e-12)
    for s in (0, 1):
        got = float(ds["volume_fraction"].sel(species=s).sum()) * h * h * slab
        assert got == pytest.approx(vol[species == s].sum(), rel=1e-12)
    np.testing.assert_allclose(
        ds["volume_fraction"].sum("species"), ds["solid_fraction"], rtol=1e-12, atol=1e-15
    )
    # nodes outside the drum hold nothing
    xx, yy = _nodes(ds)
    outside = np.hypot(xx, yy) > R_DRUM
    assert np.all(ds["solid_fraction"].values[..., outside] == 0.0)


def test_uniform_velocity_is_returned_exactly_and_nan_marks_no_material(bed):
    """Every bead at (0.1, -0.2, 0.05) m/s: V is that vector to rounding wherever there is
    material, T is 0, and V, T and the concentration are NaN exactly where the mass density is
    below min_fraction x the material density (and outside the drum)."""
    pos, rad, species, surf, _ = bed
    u = np.array([0.1, -0.2, 0.05])
    ds = _grain(pos, np.broadcast_to(u, pos.shape), rad, species, density=1500.0)
    rho = ds["mass_density"].values
    has = rho >= cg.MIN_FRACTION * 1500.0
    assert ds.attrs["material_density"] == pytest.approx(1500.0)
    assert 0.3 < has.mean() < 0.5  # the bed's half of the drum, minus the nodes outside it
    for name, value in zip(("velocity_x", "velocity_y", "velocity_z"), u, strict=True):
        field = ds[name].values
        np.testing.assert_allclose(field[has], value, rtol=1e-12)
        assert np.all(np.isnan(field[~has]))
    t = ds["granular_temperature"].values
    assert np.all(t[has] < 1e-14) and np.all(np.isnan(t[~has]))
    c = ds["concentration_small"].values
    assert np.all(np.isfinite(c[has])) and np.all(np.isnan(c[~has]))
    assert np.all(np.isfinite(ds["solid_fraction"].values))  # phi is never NaN


def _truncated_gaussian_r2() -> float:
    """<r^2> / w^2 of the 2-D Gaussian cut off at 3 w: (2 - 11 e^-4.5) / (1 - e^-4.5)."""
    e = math.exp(-0.5 * cg.GAUSSIAN_CUTOFF**2)
    return (2.0 - (cg.GAUSSIAN_CUTOFF**2 + 2.0) * e) / (1.0 - e)


def test_rigid_rotation_gives_omega_cross_r_and_only_the_kernel_spread_as_temperature(bed):
    """v = Omega x r: V(r) = Omega x r in the bulk (rms 1 % of Omega R), and T is only the
    spread of Omega x r_i over the kernel, (1/3) Omega^2 <|r_i - r|^2> = (1/3) Omega^2 w^2
    x 1.90 (the truncated Gaussian's second moment), 2e-3 of (Omega R)^2; a definition with
    half the trace (x 1.5) or without removing V (x 10^2) fails."""
    pos, rad, species, surf, _ = bed
    vel = np.zeros_like(pos)
    vel[:, 0], vel[:, 1] = -OMEGA * pos[:, 1], OMEGA * pos[:, 0]
    ds = _grain(pos, vel, rad, species)
    bulk = _bulk(ds, surf, ds.attrs["cutoff"] + 1e-3)
    xx, yy = _nodes(ds)
    scale = OMEGA * R_DRUM
    # V = Omega x (the kernel-weighted centroid of the beads near the node): off by the
    # centroid's sampling scatter, about Omega sqrt(<r^2> / n_eff) ~ 3e-4 m/s per node
    err = np.hypot(ds["velocity_x"].values + OMEGA * yy, ds["velocity_y"].values - OMEGA * xx)
    assert np.sqrt(np.mean(err[bulk] ** 2)) < 0.01 * scale
    assert err[bulk].max() < 0.04 * scale
    assert np.all(ds["velocity_z"].values[bulk] == 0.0)
    t = ds["granular_temperature"].values[bulk]
    expected = OMEGA**2 * WIDTH**2 * _truncated_gaussian_r2() / 3.0
    assert np.median(t) == pytest.approx(expected, rel=0.1)
    assert 0.5 * expected < t.min() and t.max() < 1.5 * expected
    assert t.max() < 3e-3 * scale**2  # (Omega R)^2 scale: T ~ 1e-3 of it if V were not removed


def test_random_velocities_of_known_variance_give_that_temperature(bed):
    """Independent velocities of standard deviation sigma in each component on a bed at rest:
    T = sigma^2 (1/3 of the trace), bulk median within 4 % (sampling and the weighted
    variance's small bias, about 1/n_eff ~ 1 %); V is 0 within its sampling error."""
    pos, rad, species, surf, _ = bed
    sigma = 0.02
    vel = np.random.default_rng(7).normal(0.0, sigma, pos.shape)
    ds = _grain(pos, vel, rad, species)
    bulk = _bulk(ds, surf, ds.attrs["cutoff"] + 1e-3)
    t = ds["granular_temperature"].values[bulk]
    assert np.median(t) == pytest.approx(sigma**2, rel=0.04)
    assert np.abs(ds["velocity_x"].values[bulk]).max() < 0.5 * sigma


def test_velocity_is_mass_weighted():
    """Small beads (density 7800) at +a, large (density 1000) at b, mixed: at every node the
    velocity is (rho_0 a + rho_1 b) / (rho_0 + rho_1), rho_s = density_s phi_s (the species'
    local mass densities from their own volume fractions), and T = (1/3) rho_0 rho_1
    |a - b|^2 / (rho_0 + rho_1)^2, to rounding. A volume- or number-weighted mean fails."""
    pos, rad, species, surf, _ = _bed(3, length=0.02)
    dens = np.where(species == 0, 7800.0, 1000.0)
    masses = dens * 4.0 / 3.0 * math.pi * rad**3
    a, b = np.array([0.3, 0.0, -0.1]), np.array([-0.1, 0.2, 0.0])
    vel = np.where((species == 0)[:, None], a, b)
    ds = _grain(pos, vel, rad, species, length=0.02, masses=masses)
    r0 = 7800.0 * ds["volume_fraction"].sel(species=0).values
    r1 = 1000.0 * ds["volume_fraction"].sel(species=1).values
    has = np.isfinite(ds["velocity_x"].values)
    r0, r1 = r0[has], r1[has]
    mixed = (r0 > 0.05 * (r0 + r1)) & (r1 > 0.05 * (r0 + r1))
    assert mixed.sum() > 300
    np.testing.assert_allclose(ds["mass_density"].values[has], r0 + r1, rtol=1e-12)
    for k, name in enumerate(("velocity_x", "velocity_y", "velocity_z")):
        want = (r0 * a[k] + r1 * b[k]) / (r0 + r1)
        np.testing.assert_allclose(ds[name].values[has], want, rtol=1e-10, atol=1e-15)
    t_want = r0 * r1 * float(np.sum((a - b) ** 2)) / (r0 + r1) ** 2 / 3.0
    t_got = ds["granular_temperature"].values[has]
    np.testing.assert_allclose(t_got[mixed], t_want[mixed], rtol=1e-8)


def test_concentration_shows_the_small_core():
    """An ideal bed (small beads inside r_s, large outside): concentration_small is exactly 1
    at nodes farther than the cut-off inside r_s and exactly 0 farther than it outside (and
    in the bed), the volume fraction of species 0 is zero out there."""
    pos, rad, species, surf, r_s = _bed(4, kind="ideal", length=0.02, small_fraction=0.25)
    ds = _grain(pos, np.zeros_like(pos), rad, species, length=0.02)
    xx, yy = _nodes(ds)
    r = np.hypot(xx, yy)
    c = ds["concentration_small"].values
    cut = ds.attrs["cutoff"]
    in_bed = surf.depth(np.stack([xx, yy], axis=-1)) > cut
    core = in_bed & (r < r_s - cut)
    ring = in_bed & (r > r_s + cut) & (r < R_DRUM - cut)
    assert core.sum() > 50 and ring.sum() > 50
    np.testing.assert_allclose(c[core], 1.0, rtol=1e-12)
    assert np.all(c[ring] == 0.0)
    assert np.all(ds["volume_fraction"].sel(species=0).values[ring] == 0.0)


def test_time_average_of_two_frames_is_the_mean_of_the_two_fields():
    """Two different frames: the averaged densities (phi, phi_s, rho) are the means of the
    single-frame ones; V = <p> / <rho> (mass-weighted over the window: (rho1 V1 + rho2 V2) /
    (rho1 + rho2)); T about that mean velocity; average=False returns both frames unchanged
    along 'time'; the window is recorded."""
    p1, rad, species, _, _ = _bed(21, length=0.01)
    rng = np.random.default_rng(22)
    p2 = p1.copy()
    p2[:, :2] *= 0.97  # the same beads, moved a little towards the axis
    v1, v2 = rng.normal(0, 0.01, p1.shape), rng.normal(0.05, 0.02, p1.shape)
    kw = {"length": 0.01}
    f1, f2 = _grain(p1, v1, rad, species, **kw), _grain(p2, v2, rad, species, **kw)
    both = _grain(np.stack([p1, p2]), np.stack([v1, v2]), rad, species, time=[1.0, 1.5], **kw)
    for name in ("solid_fraction", "volume_fraction", "mass_density"):
        np.testing.assert_allclose(both[name], 0.5 * (f1[name] + f2[name]), rtol=1e-12, atol=1e-15)
    r1, r2 = f1["mass_density"], f2["mass_density"]
    # where both frames have material (a node below the threshold in one frame has no V there)
    has = np.isfinite(f1["velocity_x"].values) & np.isfinite(f2["velocity_x"].values)
    assert has.sum() > 200
    mom, energy = 0.0, 0.0
    for f, rho in ((f1, r1), (f2, r2)):
        vv = [f[f"velocity_{c}"].fillna(0).values for c in "xyz"]
        t = f["granular_temperature"].fillna(0).values
        mom = mom + rho.values * np.array(vv)
        energy = energy + rho.values * (3 * t + sum(c**2 for c in vv))
    rho_mean = 0.5 * (r1 + r2).values
    vel_mean = 0.5 * mom / np.where(has, rho_mean, 1.0)
    for k, c in enumerate("xyz"):
        np.testing.assert_allclose(
            both[f"velocity_{c}"].values[has], vel_mean[k][has], rtol=1e-9, atol=1e-14
        )
    t_want = (0.5 * energy / np.where(has, rho_mean, 1.0) - (vel_mean**2).sum(axis=0)) / 3.0
    np.testing.assert_allclose(
        both["granular_temperature"].values[has], t_want[has], rtol=1e-7, atol=1e-12
    )
    assert (both.attrs["time_start"], both.attrs["time_end"], both.attrs["n_frames"]) == (
        1.0,
        1.5,
        2,
    )
    apart = _grain(
        np.stack([p1, p2]), np.stack([v1, v2]), rad, species, time=[1.0, 1.5], average=False, **kw
    )
    assert apart["solid_fraction"].dims == ("time", "y", "x")
    np.testing.assert_array_equal(apart["time"], [1.0, 1.5])
    for name in ("solid_fraction", "velocity_x", "granular_temperature", "concentration_small"):
        np.testing.assert_allclose(apart[name].isel(time=0), f1[name], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(apart[name].isel(time=1), f2[name], rtol=1e-12, atol=1e-15)


def test_axial_slabs_resolve_the_axis_and_average_to_the_whole():
    """Small beads in z < 0, large in z >= 0, two slabs: the first slab's concentration is 1
    wherever there is material, the second's 0; the slabs' mean phi is the axis-averaged phi."""
    pos, rad, _, _, _ = _bed(8, length=0.02)
    species = np.where(pos[:, 2] < 0, 0, 1)
    whole = _grain(pos, np.zeros_like(pos), rad, species, length=0.02)
    ds = _grain(pos, np.zeros_like(pos), rad, species, length=0.02, axial_slabs=2)
    assert ds["solid_fraction"].dims == ("z_slab", "y", "x")
    np.testing.assert_allclose(ds["z_slab"], [-0.005, 0.005])
    c = ds["concentration_small"]
    first, second = c.isel(z_slab=0).values, c.isel(z_slab=1).values
    assert np.all(first[np.isfinite(first)] == 1.0) and np.isfinite(first).sum() > 300
    assert np.all(second[np.isfinite(second)] == 0.0) and np.isfinite(second).sum() > 300
    np.testing.assert_allclose(
        ds["solid_fraction"].mean("z_slab"), whole["solid_fraction"], rtol=1e-12, atol=1e-15
    )


def test_netcdf_round_trip(tmp_path, bed):
    """to_netcdf with h5netcdf and back: the same values, dims, coordinates, units and
    parameters (including frames kept along time and axial slabs)."""
    pos, rad, species, _, _ = bed
    vel = np.random.default_rng(1).normal(0, 0.01, pos.shape)
    ds = _grain(np.stack([pos, pos]), np.stack([vel, -vel]), rad, species, time=[0.0, 0.1],
                average=False, axial_slabs=2)  # fmt: skip
    path = tmp_path / "fields.nc"
    ds.to_netcdf(path, engine="h5netcdf")
    with xr.open_dataset(path, engine="h5netcdf") as back:
        back.load()
    xr.testing.assert_identical(back, ds)
    assert back["granular_temperature"].attrs["units"] == "m2 s-2"
    assert back.attrs["kernel"] == "gaussian" and back.attrs["width"] == WIDTH


@pytest.mark.parametrize(("filling", "angle"), [(0.5, 30.0), (0.35, -25.0)])
def test_surface_from_the_solid_fraction(filling, angle):
    """The half-bulk contour of a tilted bed: the fitted line is the true surface within 1 deg
    and 0.5 mm (a contour at the bulk value itself would sit a cut-off deeper)."""
    pos, rad, species, surf, _ = _bed(12, filling=filling, angle=angle, length=0.02)
    ds = _grain(pos, np.zeros_like(pos), rad, species, length=0.02)
    fitted = cg.solid_fraction_surface(ds)
    assert fitted.angle_deg == pytest.approx(angle, abs=1.0)
    assert fitted.distance == pytest.approx(surf.distance, abs=5e-4)
    frames = _grain(np.stack([pos, pos]), np.zeros((2, *pos.shape)), rad, species, length=0.02,
                    time=[0.0, 1.0], average=False)  # fmt: skip
    with pytest.raises(ValueError, match="select"):
        cg.solid_fraction_surface(frames)
    fitted0 = cg.solid_fraction_surface(frames.isel(time=0))
    assert fitted0.angle == fitted.angle
    with pytest.raises(ValueError, match="level"):
        cg.solid_fraction_surface(ds, level=1.0)
    with pytest.raises(ValueError, match="zero everywhere"):
        cg.solid_fraction_surface(ds.assign(solid_fraction=0.0 * ds["solid_fraction"]))


def test_plot_fields_draws_the_field_the_arrows_the_surface_and_the_wall(bed, tmp_path):
    """The heat map holds the field (mm axes), the arrows sit on nodes with material and carry
    the velocity, the drum circle has radius R, the surface line's ends lie on the wall and on
    the given surface."""
    pos, rad, species, surf, _ = bed
    vel = np.zeros_like(pos)
    vel[:, 0], vel[:, 1] = -OMEGA * pos[:, 1], OMEGA * pos[:, 0]
    ds = _grain(pos, vel, rad, species)
    fig = plots.plot_fields(ds, surface=surf.as_free_surface())
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    (mesh,) = [c for c in ax.collections if isinstance(c, QuadMesh)]
    np.testing.assert_array_equal(
        np.ma.filled(mesh.get_array(), np.nan).ravel(), ds["solid_fraction"].values.ravel()
    )
    (quiver,) = [c for c in ax.collections if isinstance(c, Quiver)]
    xy = quiver.get_offsets() / 1000.0
    assert 30 < len(xy) < 400
    ix, iy = (np.rint(xy / SPACING).astype(int) + ds.sizes["x"] // 2).T  # node of each arrow
    np.testing.assert_array_equal(quiver.U, ds["velocity_x"].values[iy, ix])
    np.testing.assert_array_equal(quiver.V, ds["velocity_y"].values[iy, ix])
    # subsampled: every arrow node holds material, and they are 2 spacings or more apart
    assert np.all(ds["mass_density"].values[iy, ix] > 0)
    assert np.unique(np.diff(np.unique(ix))).min() >= 2
    (circle,) = [p for p in ax.patches if isinstance(p, Circle)]
    assert circle.get_radius() == pytest.approx(R_DRUM * 1000.0)
    (line,) = ax.lines
    ends = np.column_stack([line.get_xdata(), line.get_ydata()]) / 1000.0
    np.testing.assert_allclose(np.hypot(ends[:, 0], ends[:, 1]), R_DRUM, rtol=1e-9)
    np.testing.assert_allclose(surf.depth(ends), 0.0, atol=1e-12)
    assert len(fig.axes) == 2  # the colour bar
    fig.savefig(tmp_path / "fields.png", dpi=50)
    # fitted surface by default, no arrows on request, another field
    fig2 = plots.plot_fields(ds, field="granular_temperature", arrows=False)
    ax2 = fig2.axes[0]
    assert not [c for c in ax2.collections if isinstance(c, Quiver)]
    (line2,) = ax2.lines
    ends2 = np.column_stack([line2.get_xdata(), line2.get_ydata()]) / 1000.0
    assert np.abs(surf.depth(ends2)).max() < 1e-3
    assert not plots.plot_fields(ds, surface=False).axes[0].lines
    with pytest.raises(ValueError, match="field"):
        plots.plot_fields(ds, field="pressure")
    with pytest.raises(ValueError, match="select"):
        plots.plot_fields(ds, field="volume_fraction")
    with pytest.raises(TypeError, match="dataset"):
        plots.plot_fields(ds["solid_fraction"])


def test_bad_input_is_refused(bed):
    pos, rad, species, _, _ = bed
    vel = np.zeros_like(pos)
    _grain(pos, vel, rad, species)  # the good call works
    cases = [
        (ValueError, "width", {"width": 0.0}),
        (ValueError, "width", {"width": -1e-3}),
        (ValueError, "spacing", {"spacing": 0.0}),
        (ValueError, "spacing", {"spacing": -1e-3}),
        (ValueError, "spacing", {"spacing": 2e-3, "kernel": "lucy"}),  # > cut-off / 2
        (ValueError, "kernel", {"kernel": "tophat"}),
        (ValueError, "axial_slabs", {"axial_slabs": 0}),
        (TypeError, "axial_slabs", {"axial_slabs": 1.5}),
        (ValueError, "min_fraction", {"min_fraction": 0.0}),
        (ValueError, "masses or density", {"masses": np.ones(len(rad)), "density": 1.0}),
        (ValueError, "masses", {"masses": np.ones(len(rad) - 1)}),
        (ValueError, "density", {"density": -1.0}),
        (ValueError, "time", {"time": [0.0, 1.0]}),
        (TypeError, "average", {"average": "yes"}),
    ]
    for error, match, kw in cases:
        with pytest.raises(error, match=match):
            _grain(pos, vel, rad, species, **kw)
    with pytest.raises(ValueError, match="velocities"):
        _grain(pos, vel[:-1], rad, species)
    with pytest.raises(ValueError, match="velocities"):
        _grain(np.stack([pos, pos]), vel, rad, species)
    with pytest.raises(ValueError, match="radii"):
        _grain(pos, vel, rad[:-1], species)
    with pytest.raises(ValueError, match="species"):
        _grain(pos, vel, rad, species[:-1])
    with pytest.raises(TypeError, match="species"):
        _grain(pos, vel, rad, species + 0.5)
    with pytest.raises(ValueError, match="species"):
        _grain(pos, vel, rad, species - 1)
    with pytest.raises(ValueError, match="positions"):
        _grain(pos[:, :2], vel, rad, species)
    with pytest.raises(ValueError, match="positions"):
        bad = pos.copy()
        bad[0, :2] = [R_DRUM, 1e-3]  # outside the drum
        _grain(bad, vel, rad, species)
    with pytest.raises(ValueError, match="velocities"):
        bad = vel.copy()
        bad[3, 1] = np.nan
        _grain(pos, bad, rad, species)
    with pytest.raises(ValueError, match="time"):  # frames kept apart need their times
        _grain(np.stack([pos, pos]), np.stack([vel, vel]), rad, species, average=False)
    with pytest.raises(ValueError, match="time"):
        _grain(np.stack([pos, pos]), np.stack([vel, vel]), rad, species, time=[1.0, 0.5])
