"""Polydisperse species (tumbler.setup.SizeDistribution): the samples follow the analytic
distributions and their cut-offs, the mean bead volume turns volume shares into counts, the
placement stays free of overlap with drawn radii, a polydisperse bed settles, and one-radius
mixtures place bit for bit as they did before distributions existed."""

from __future__ import annotations

import dataclasses
import hashlib
import math

import numpy as np
import pytest
from scipy import integrate, stats

import tumbler
from tumbler.setup import (
    Mixture,
    SizeDistribution,
    Species,
    fill,
    max_overlap,
    particle_counts,
    place,
    settle,
)

R = 1.0e-3  # a bead radius [m] to scale the distributions by

DISTRIBUTIONS = {
    "uniform": SizeDistribution.uniform(0.8 * R, 1.2 * R),
    # cut-offs asymmetric about the mean: the truncated mean is not the parent's
    "normal": SizeDistribution.normal(R, 0.15 * R, 0.8 * R, 1.3 * R),
    "lognormal": SizeDistribution.lognormal(R, 0.2, 0.7 * R, 1.5 * R),
    "list": SizeDistribution.from_list([R, 1.2 * R, 1.2 * R, 0.9 * R]),
}


def _parent_pdf(d: SizeDistribution):
    """The density of the truncated distribution from scipy.stats' own pdf (independent of the
    closed forms under test)."""
    if d.kind == "uniform":
        return stats.uniform(d.r_min, d.r_max - d.r_min).pdf
    if d.kind == "normal":
        parent = stats.norm(d.mean, d.std)
    else:
        parent = stats.lognorm(s=d.sigma, scale=d.median)
    mass = parent.cdf(d.r_max) - parent.cdf(d.r_min)
    return lambda r: parent.pdf(r) / mass


# --------------------------------------------------------------------------- the distributions
@pytest.mark.parametrize("kind", sorted(DISTRIBUTIONS))
def test_samples_match_the_analytic_mean_and_variance_within_the_cut_offs(kind):
    """n = 200 000 draws: the sample mean and variance lie within 5 standard errors of the
    analytic ones (SE of the mean sqrt(var / n), of the variance sqrt((m4 - var^2) / n) with the
    sample's fourth central moment m4): a wrong truncation (the parent's mean, std) is off by
    tens of standard errors. Every draw lies within the cut-offs."""
    d = DISTRIBUTIONS[kind]
    n = 200_000
    r = d.sample(n, np.random.default_rng(11))
    assert r.shape == (n,) and r.dtype == np.float64
    assert r.min() >= d.min_radius and r.max() <= d.max_radius
    var = r.var()
    m4 = np.mean((r - r.mean()) ** 4)
    assert abs(r.mean() - d.mean_radius) < 5 * math.sqrt(var / n)
    assert abs(var - d.variance) < 5 * math.sqrt((m4 - var**2) / n)
    if kind == "list":  # only the listed radii, in the listed proportions (1.2 R twice as often)
        values, counts = np.unique(r, return_counts=True)
        np.testing.assert_array_equal(values, [0.9 * R, R, 1.2 * R])
        np.testing.assert_allclose(counts / n, [0.25, 0.25, 0.5], atol=5 * math.sqrt(0.25 / n))
    else:  # and the draws reach both ends of the cut-offs (the truncation is not narrower)
        span = d.max_radius - d.min_radius
        assert r.min() < d.min_radius + 0.01 * span and r.max() > d.max_radius - 0.01 * span


def test_truncation_moves_the_moments_away_from_the_parents():
    """The closed forms are of the truncated distributions: the normal's mean is not its
    parent's mu with cut-offs asymmetric about mu (about 70 standard errors of the sampling
    test), nor its std s; the log-normal's variance is not the parent's median^2 e^(s^2)
    (e^(s^2) - 1) (about 110 standard errors)."""
    normal, lognormal = DISTRIBUTIONS["normal"], DISTRIBUTIONS["lognormal"]
    assert normal.mean_radius - normal.mean > 0.015 * R
    assert math.sqrt(normal.variance) < 0.8 * normal.std
    s2 = lognormal.sigma**2
    assert lognormal.variance < 0.8 * lognormal.median**2 * math.exp(s2) * math.expm1(s2)


@pytest.mark.parametrize("kind", ["uniform", "normal", "lognormal"])
def test_moments_equal_the_integrals_of_the_density(kind):
    """E[r^k], k = 1..4, against a quadrature of scipy.stats' pdf to 1e-10: the closed forms."""
    d = DISTRIBUTIONS[kind]
    pdf = _parent_pdf(d)
    for k in range(1, 5):
        expected, _ = integrate.quad(
            lambda r, k=k: r**k * pdf(r), d.r_min, d.r_max, epsabs=0, epsrel=1e-12
        )
        assert d.moment(k) == pytest.approx(expected, rel=1e-10)


@pytest.mark.parametrize("kind", sorted(DISTRIBUTIONS))
def test_mean_bead_volume_against_monte_carlo(kind):
    """E[4/3 pi r^3] against the mean of 4/3 pi r^3 over 400 000 draws, within 5 standard
    errors; and not the volume of the mean radius (Jensen: E[r^3] > E[r]^3 for a spread), the
    mistake this rejects."""
    d = DISTRIBUTIONS[kind]
    n = 400_000
    v = 4.0 / 3.0 * math.pi * d.sample(n, np.random.default_rng(5)) ** 3
    assert abs(v.mean() - d.mean_volume) < 5 * v.std() / math.sqrt(n)
    naive = 4.0 / 3.0 * math.pi * d.mean_radius**3
    assert d.mean_volume - naive > 20 * v.std() / math.sqrt(n)


def test_fixed_is_todays_one_radius():
    d = SizeDistribution.fixed(1.5e-3)
    assert d.mean_volume == 4.0 / 3.0 * math.pi * 1.5e-3**3 and d.variance == 0.0
    rng = np.random.default_rng(3)
    np.testing.assert_array_equal(d.sample(4, rng), np.full(4, 1.5e-3))
    assert rng.random() == np.random.default_rng(3).random()  # nothing drawn


def test_a_seed_gives_the_same_radii():
    for d in DISTRIBUTIONS.values():
        a = d.sample(50, np.random.default_rng(8))
        np.testing.assert_array_equal(a, d.sample(50, np.random.default_rng(8)))
        assert not np.array_equal(a, d.sample(50, np.random.default_rng(9)))


def test_dict_round_trip():
    for d in [*DISTRIBUTIONS.values(), SizeDistribution.fixed(R)]:
        table = d.to_dict()
        assert table["kind"] == d.kind
        assert SizeDistribution.from_dict(table) == d
    assert SizeDistribution.from_dict(
        {"kind": "lognormal", "median": 1e-3, "sigma": 0.1, "r_min": 0.8e-3, "r_max": 1.2e-3}
    ) == SizeDistribution.lognormal(1e-3, 0.1, 0.8e-3, 1.2e-3)


@pytest.mark.parametrize(
    "table, error, match",
    [
        ({"kind": "normal", "mean": R, "std": -1e-4, "r_min": 0.5 * R, "r_max": 2 * R},
         ValueError, r"d\.std must be a finite number > 0"),
        ({"kind": "normal", "mean": R, "std": 0.0, "r_min": 0.5 * R, "r_max": 2 * R},
         ValueError, r"d\.std must be"),
        ({"kind": "lognormal", "median": R, "sigma": -0.1, "r_min": 0.5 * R, "r_max": 2 * R},
         ValueError, r"d\.sigma must be"),
        ({"kind": "uniform", "r_min": 2 * R, "r_max": R}, ValueError, r"d\.r_min = .* < r_max"),
        ({"kind": "uniform", "r_min": R, "r_max": R}, ValueError, r"d\.r_min = .* < r_max"),
        ({"kind": "uniform", "r_min": 0.0, "r_max": R}, ValueError, r"d\.r_min must be"),
        ({"kind": "list", "radii": []}, ValueError, r"d\.radii must hold at least one"),
        ({"kind": "list", "radii": [R, -R]}, ValueError, r"d\.radii\[1\] must be"),
        ({"kind": "list", "radii": [R, math.nan]}, ValueError, r"d\.radii\[1\] must be"),
        ({"kind": "list", "radii": 1e-3}, TypeError, r"d\.radii must be a list"),
        ({"kind": "normal", "mean": math.nan, "std": 1e-4, "r_min": 0.5 * R, "r_max": 2 * R},
         ValueError, r"d\.mean must be a finite number"),
        ({"kind": "uniform", "r_min": 0.5 * R, "r_max": math.inf}, ValueError, r"d\.r_max"),
        ({"kind": "fixed", "radius": "1e-3"}, TypeError, r"d\.radius must be"),
        ({"kind": "normal", "mean": R, "std": 1e-4, "r_max": 2 * R}, ValueError,
         r"d\.r_min is missing"),
        ({"kind": "lognormal", "median": R, "std": 0.1, "r_min": 0.5 * R, "r_max": 2 * R},
         ValueError, r"d\.std is not a parameter of a 'lognormal'"),
        ({"kind": "uniform", "r_min": 0.5 * R, "r_max": 2 * R, "rmax": 1}, ValueError,
         r"d\.rmax is not a parameter"),
        ({"kind": "gamma"}, ValueError, r"d\.kind must be one of"),
        ({"r_min": R}, ValueError, r"d\.kind is missing"),
        # cut-offs 100 standard deviations from the mean: a radius in the wrong unit
        ({"kind": "normal", "mean": R, "std": 1e-5, "r_min": 2 * R, "r_max": 3 * R},
         ValueError, r"keep a probability of"),
        ([R], TypeError, r"d must be a table"),
    ],
)  # fmt: skip
def test_bad_distributions_are_refused(table, error, match):
    with pytest.raises(error, match=match):
        SizeDistribution.from_dict(table, name="d")


def test_bad_species_and_mixtures_are_refused():
    d = DISTRIBUTIONS["lognormal"]
    with pytest.raises(TypeError, match="radius .* or a distribution"):
        Species()
    with pytest.raises(TypeError, match="distribution must be"):
        Species(distribution={"kind": "fixed", "radius": R})
    with pytest.raises(ValueError, match="not the distribution's mean radius"):
        Species(R, distribution=d)
    with pytest.raises(ValueError, match="mean radius of r_small .* <= the mean radius of r_large"):
        Mixture.binary(d, SizeDistribution.uniform(0.5 * R, 1.05 * R))
    with pytest.raises(ValueError, match="r_small = 0.002 m must be <= r_large"):
        Mixture.binary(2e-3, 1e-3)  # the one-radius message as before
    with pytest.raises(ValueError, match="n must be"):
        d.sample(-1, np.random.default_rng())
    with pytest.raises(TypeError, match="rng must be"):
        d.sample(3, 0)


def test_species_takes_its_radius_from_the_distribution():
    d = DISTRIBUTIONS["normal"]
    s = Species(distribution=d, label=1)
    assert s.radius == d.mean_radius and s.volume == d.mean_volume
    assert (s.min_radius, s.max_radius) == (0.8 * R, 1.3 * R)
    assert dataclasses.replace(s, density=3000.0).distribution == d  # replace passes both
    plain = Species(R)
    assert (
        plain.distribution == SizeDistribution.fixed(R) and plain.volume == 4 / 3 * math.pi * R**3
    )


# --------------------------------------------------------------------------- filling
MIXTURE = Mixture.binary(
    SizeDistribution.lognormal(1.0e-3, 0.15, 0.75e-3, 1.3e-3),
    SizeDistribution.uniform(1.3e-3, 1.7e-3),
    small_fraction=0.4,
)


def test_counts_follow_the_volume_shares():
    """N_k = round(phi_k V / E[v]_k): the expected volume of each species is its share to half a
    mean bead; the drawn radii give that share within 5 standard errors of the drawn volume
    (sqrt(N_k) std(v)_k), in a 7 cm drum (about 9000 beads)."""
    radius, length, f, eta = 0.035, 0.025, 0.6, 0.62
    total = f * eta * math.pi * radius**2 * length
    counts = particle_counts(MIXTURE, radius, length, f, eta)
    for s, phi, n in zip(MIXTURE.species, MIXTURE.volume_fractions, counts, strict=True):
        assert abs(n * s.volume - phi * total) <= 0.5 * s.volume
    # the one-radius volumes would give other counts: the mean volume is used, not r_mean^3
    naive = [
        round(phi * total / (4 / 3 * math.pi * s.radius**3))
        for s, phi in zip(MIXTURE.species, MIXTURE.volume_fractions, strict=True)
    ]
    assert naive[0] - counts[0] > 30
    rng = np.random.default_rng(2)
    for s, phi, n in zip(MIXTURE.species, MIXTURE.volume_fractions, counts, strict=True):
        v = 4 / 3 * math.pi * s.sample(n, rng) ** 3
        assert abs(v.sum() - phi * total) < 5 * math.sqrt(n) * v.std() + 0.5 * s.volume
    assert MIXTURE.volume_of(counts) == pytest.approx(total, rel=1e-3)
    assert MIXTURE.polydisperse and not Mixture.binary().polydisperse
    assert (MIXTURE.min_radius, MIXTURE.max_radius) == (0.75e-3, 1.7e-3)


@pytest.mark.parametrize("arrangement", ["mixed", "split"])
def test_placement_has_no_overlap_with_polydisperse_radii(arrangement):
    """The pattern of test_filling.test_placement_has_no_overlap_and_explicit_counts with drawn
    radii: every pair apart, every bead inside the wall, each species' radii within its
    cut-offs and not all equal; "split" keeps the large species at x < x_s."""
    p = place(MIXTURE, 0.02, 0.008, counts=(220, 60), arrangement=arrangement,
              rng=np.random.default_rng(4))  # fmt: skip
    n = 280
    assert p.counts == (220, 60) and len(p.radii) == n
    d = p.positions[:, None, :] - p.positions[None, :, :]
    d[..., 2] -= 0.008 * np.round(d[..., 2] / 0.008)
    dist = np.linalg.norm(d, axis=-1) + np.eye(n)
    assert np.all(dist > p.radii[:, None] + p.radii[None, :])
    assert np.all(np.hypot(p.positions[:, 0], p.positions[:, 1]) + p.radii < 0.02)
    for s in MIXTURE.species:
        r = p.radii[p.species == s.label]
        assert r.min() >= s.min_radius and r.max() <= s.max_radius and r.std() > 0.05 * s.radius
    if arrangement == "split":
        assert np.all(p.positions[p.species == 1, 0] < p.split_x)
        assert np.all(p.positions[p.species == 0, 0] > p.split_x)


def test_the_placement_margins_take_the_largest_possible_radius():
    """A drum a little longer than the large species' mean diameter but shorter than its
    largest possible one (2 r_max, its cut-off) is refused: the placement could draw a bead the
    periodic axis cannot hold."""
    mean_diameter = 2 * MIXTURE.species[1].radius
    with pytest.raises(ValueError, match="shorter than a bead diameter 0.0034"):
        place(MIXTURE, 0.02, 1.01 * mean_diameter, counts=(10, 10))


def test_a_polydisperse_bed_settles():
    """About 160 drawn beads in a 3 cm drum, settled in at most 0.3 s (k_n = 200 N/m): the
    engine keeps the drawn radii, the bed falls (its centre of mass drops by more
    than 2 mm) and comes to rest with overlaps below 2 % of a radius; the same seed gives the
    same bed."""
    contact = tumbler.ContactParams.paper()
    contact.k_n = 200.0
    sims = []
    for _ in range(2):
        sim = tumbler.Simulation(tumbler.Drum(0.03, 0.008, 0.0), contact, seed=3)
        report = fill(sim, MIXTURE, filling_fraction=0.35, packing=0.63)
        sims.append((sim, report))
    (sim, report), (twin, twin_report) = sims
    np.testing.assert_array_equal(report.placement.radii, twin_report.placement.radii)
    np.testing.assert_array_equal(sim.positions, twin.positions)
    np.testing.assert_array_equal(np.sort(sim.radii), np.sort(report.placement.radii))
    assert 100 < report.n_particles < 200 and np.unique(sim.radii).size == report.n_particles
    y0 = float(np.mean(sim.positions[:, 1]))
    result = settle(sim, max_time=0.3, tolerance=1e-3)
    assert result.converged and result.time <= 0.3 + sim.dt
    assert float(np.mean(sim.positions[:, 1])) < y0 - 2e-3
    assert max_overlap(sim) < 0.02
    assert result.energy_ratio < 1e-2


# --------------------------------------------------------------------------- one radius: as before
def _digest(p) -> str:
    h = hashlib.sha256()
    for a in (p.positions, p.radii, p.species, p.density):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


@pytest.mark.parametrize(
    "mixture, kwargs, expected",
    [
        # (counts, relaxation sweeps, split_x, sha256 of positions/radii/species/density, the
        # generator's next number): computed with the code before size distributions existed.
        (Mixture.binary(1.0e-3, 1.5e-3, 0.4), {"filling_fraction": 0.4},
         ((230, 102), 61, None, "aeae90a0073e8aa9", 0.256128506326879)),
        (Mixture.binary(1.0e-3, 1.5e-3, 0.5), {"filling_fraction": 0.5, "arrangement": "split"},
         ((360, 107), 111, 2.405340742198727e-05, "c4742c3f1225d584", 0.39079006688708684)),
        (Mixture.monodisperse(1.2e-3), {"counts": (150,)},
         ((150,), 49, None, "47958d2ee1249c4d", 0.46928539286881377)),
    ],
)  # fmt: skip
def test_one_radius_mixtures_place_bit_for_bit_as_before(mixture, kwargs, expected):
    rng = np.random.default_rng(7)
    p = place(mixture, 0.02, 0.008, rng=rng, **kwargs)
    assert (p.counts, p.iterations, p.split_x, _digest(p), rng.random()) == expected


def test_one_radius_counts_and_volumes_as_before():
    mixture = Mixture.binary(0.9e-3, 1.4e-3, 0.3)
    assert particle_counts(mixture, 0.035, 0.025, 0.6, 0.62) == (3516, 2180)
    assert mixture.volume_of((100, 57)).hex() == "0x1.01d6a526832a7p-20"


def test_a_config_with_size_distributions_round_trips_and_fills():
    """[mixture] small_distribution / large_distribution tables: the TOML round trip is exact,
    a radius and a distribution for one species are refused, and the filled drum's radii are
    drawn from each species' distribution (within its cut-offs, the list's values only)."""
    from tumbler.presets import Config, ConfigError

    text = """
[drum]
diameter = 0.03
length = 0.008
[contact]
k_n = 200.0
[mixture]
small_fraction = 0.4
small_distribution = {kind = "uniform", r_min = 0.0009, r_max = 0.0011}
large_distribution = {kind = "list", radii = [0.0014, 0.0016]}
[fill]
filling_fraction = 0.3
"""
    cfg = Config.from_toml_string(text)
    assert Config.from_toml_string(cfg.to_toml()).to_toml() == cfg.to_toml()
    assert cfg.mixture.r_small is None and "r_small" not in cfg.to_toml()
    with pytest.raises(ConfigError, match="either mixture.r_small or mixture.small_distribution"):
        Config.from_toml_string(text.replace("small_fraction = 0.4", "r_small = 1e-3"))
    experiment = tumbler.from_config(cfg, threads=1)
    radii, species = (
        np.asarray(experiment.simulation.radii),
        np.asarray(experiment.simulation.species),
    )
    small, large = radii[species == 0], radii[species == 1]
    assert small.min() >= 0.0009 and small.max() <= 0.0011 and np.unique(small).size > 10
    assert set(np.unique(large).tolist()) <= {0.0014, 0.0016}
