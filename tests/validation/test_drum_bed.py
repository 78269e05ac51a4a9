"""A settled bed in a slowly turning drum stays inside and is dragged in the sense of rotation."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import tumbler
from tumbler.analysis import flowing_layer, free_surface

D, L = 0.04, 0.012


def loose_bed(rng, radius: float = 1.0e-3, n_max: int = 500) -> np.ndarray:
    """Centres on a jittered cubic grid in the lower part of the drum (a test-only filler)."""
    spacing = 2.2 * radius
    ticks = np.arange(-D / 2, D / 2, spacing)
    zs = np.arange(-L / 2 + spacing / 2, L / 2 - spacing / 2, spacing)
    x, y, z = np.meshgrid(ticks, ticks, zs, indexing="ij")
    points = np.c_[x.ravel(), y.ravel(), z.ravel()]
    inside = np.hypot(points[:, 0], points[:, 1]) < D / 2 - 1.5 * radius
    points = points[inside]
    points = points[np.argsort(points[:, 1], kind="stable")][:n_max]
    return points + rng.uniform(-0.05, 0.05, points.shape) * radius


def settled_bed() -> tumbler.Simulation:
    """About 500 beads (0.75 and 1 mm) settled for 0.4 s in a drum of D = 4 cm, L = 1.2 cm at
    rest, k_n = 600 N/m (benchmarks/peers/drum_reference.py starts LAMMPS from this bed)."""
    rng = np.random.default_rng(7)
    params = tumbler.ContactParams.paper()
    params.k_n = 600.0  # soft springs keep the test fast; overlaps stay below 1 %
    params.rolling_law = "relative"  # the law LAMMPS's reference bed was settled with
    sim = tumbler.Simulation(tumbler.Drum(D, L), contact=params, gravity=(0, -9.81, 0))
    x = loose_bed(rng)
    radii = np.where(rng.uniform(size=len(x)) < 0.5, 0.75e-3, 1.0e-3)
    sim.add_particles(x, radii, species=(radii < 0.9e-3).astype(int))
    sim.run(0.4)
    return sim


@pytest.fixture(scope="module")
def settled() -> tumbler.Simulation:
    return settled_bed()


def test_bed_settles(settled):
    assert settled.kinetic_energy() / settled.n_particles < 1e-9  # J per particle
    assert settled.positions[:, 1].max() < 0.0  # less than half full


def centroid_angle(sim) -> float:
    """Angle [deg] by which the bed's centre of mass has turned about the drum axis from the
    bottom, counter-clockwise positive. For a bed shaped as a circular segment it is the free
    surface's angle (the segment is symmetric about the radius through its centroid)."""
    m = np.asarray(sim.masses)
    c = (m[:, None] * np.asarray(sim.positions)[:, :2]).sum(axis=0) / m.sum()
    return math.degrees(math.atan2(c[0], -c[1]))


@pytest.mark.parametrize("rpm", [6.0, -6.0])
def test_rotating_bed_stays_inside_and_follows_the_wall(settled, rpm):
    """The wall drags the bed round as a solid body at first: its centroid (hence its surface)
    turns at Omega, the independent number here. Measured at 6 rpm: 10.21 deg at t = 0.3 s
    against Omega t = 10.8 deg (the soft bed creeps: -5.5 %), checked to 10 %. Then
    avalanches hold the surface near its dynamic angle: 22.9 deg at t = 1 s (Omega t = 36
    deg), checked to lie in 15-28.8 deg. Rejects a wall that lets the bed slide
    (mu_wall = 0.05: 5.5 deg at 0.3 s, 5.6 deg at 1 s), a wall speed halved (about 5 deg at 0.3 s),
    the wrong sense of rotation, and a bed turning rigidly for ever (36 deg)."""
    sim = tumbler.Simulation(
        tumbler.Drum(D, L, rpm=rpm), contact=settled.contact, gravity=(0, -9.81, 0)
    )
    sim.add_particles(settled.positions, settled.radii, settled.species)
    omega_deg = abs(rpm) * 6.0  # deg/s
    start = centroid_angle(sim)
    rho_max, angles = 0.0, {}
    for k in range(10):
        sim.run(0.1)
        rho = np.hypot(sim.positions[:, 0], sim.positions[:, 1]) + sim.radii
        rho_max = max(rho_max, rho.max())
        angles[k + 1] = math.copysign(1.0, rpm) * (centroid_angle(sim) - start)
    print(f"{rpm} rpm: centroid {angles[3]:.2f} deg at 0.3 s, {angles[10]:.2f} deg at 1 s")
    assert rho_max < D / 2 * (1 + 1e-3)  # overlaps with the wall stay tiny
    assert angles[3] == pytest.approx(omega_deg * 0.3, rel=0.1)
    assert 15.0 < angles[10] < 0.8 * omega_deg * 1.0


REFERENCE = Path(__file__).parent / "reference" / "drum_bed_lammps.json"


def test_rotating_bed_against_lammps(settled):
    """The same settled bed turned at 6 rpm for 1.5 s in LAMMPS (no rolling resistance there,
    so none here either; reference/drum_bed_lammps.json, made by
    benchmarks/peers/drum_reference.py with the parameter matching of benchmarks/peers).

    Until the first avalanches (t <= 0.7 s) the two codes integrate the same smooth creep: the
    centroid angles agree to 0.001 deg (checked to 0.05 deg), while the bed lags the solid-body
    rotation by 1.1 deg at 0.3 s; a change of the bead or wall laws that moves the creep by
    more fails (the wall speed halved, friction at the centre, another damping, ...). Then
    the avalanches are chaotic and only statistics compare: the mean surface angle of
    t >= 0.75 s (LAMMPS 16.18 deg, tumbler 15.61 deg; to 1.5 deg, the peers' cross-check
    tolerance) and the flowing layer's depth from the frames of t >= 1 s stacked (LAMMPS 3.54
    mm, tumbler 3.81 mm; to 1.5 mm). Four tumbler runs with velocities perturbed by 1e-9 m/s
    gave 15.6-16.0 deg and 3.1-3.8 mm: the tolerances are 2.5 and 3.6 times the largest
    difference of a realisation. Rejects rolling resistance left on (r0 = 2.5e-5 m: 21-23
    deg) and a sliding wall (mu_wall = 0.05: 5.5 deg)."""
    ref = json.loads(REFERENCE.read_text())
    params = settled.contact
    params.rolling_r0 = 0.0
    rpm = ref["rpm"]
    sim = tumbler.Simulation(tumbler.Drum(D, L, rpm=rpm), contact=params, gravity=(0, -9.81, 0))
    sim.add_particles(settled.positions, settled.radii, settled.species,
                      velocities=settled.velocities,
                      angular_velocities=settled.angular_velocities)  # fmt: skip
    assert sim.dt == pytest.approx(ref["dt"], rel=1e-12) and sim.n_particles == ref["n_particles"]
    every = int(round(0.05 / sim.dt))
    start = centroid_angle(sim)
    centroid, surface, late = [], [], []
    for t in ref["time"][1:]:
        sim.step(every)
        assert sim.time == pytest.approx(t, abs=1e-9)
        centroid.append(centroid_angle(sim) - start)
        surface.append(free_surface(sim.positions, sim.radii, drum_radius=D / 2).angle_deg)
        if t >= ref["layer_from"] - 1e-9:
            late.append((np.array(sim.positions), np.array(sim.velocities), np.array(sim.radii)))
    times = np.array(ref["time"][1:])
    early = times <= 0.7 + 1e-9
    gap = np.abs(np.array(centroid) - ref["centroid_angle"][1:])[early]
    print(f"centroid: largest difference {gap.max():.3f} deg up to 0.7 s")
    assert gap.max() < 0.05
    steady = times >= 0.75 - 1e-9
    ours, theirs = (
        np.mean(np.array(surface)[steady]),
        np.mean(np.array(ref["surface_angle"][1:])[steady]),
    )
    layer = flowing_layer(*(np.concatenate(a) for a in zip(*late, strict=True)), D / 2,
                          rpm * 2 * math.pi / 60, method="zero")  # fmt: skip
    print(
        f"surface {ours:.2f} deg (LAMMPS {theirs:.2f}), layer {layer.depth * 1e3:.2f} mm "
        f"(LAMMPS {ref['layer_depth'] * 1e3:.2f})"
    )
    assert abs(ours - theirs) < 1.5
    assert abs(layer.depth - ref["layer_depth"]) < 1.5e-3
