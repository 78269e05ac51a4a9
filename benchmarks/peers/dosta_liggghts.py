"""The community rotating-drum benchmark (Dosta et al. 2024, case 2) in LIGGGHTS: the reference.

Runs LIGGGHTS (Debian package ``liggghts``, installed if missing) on the benchmark's published
inputs (``PartCoordinates.txt``: 38000 beads, ``walls.txt``: the faceted drum, 1200 triangles)
with the published parameters: Hertz-Mindlin, per-type restitution and sliding friction, no
rolling friction, the drum turning at omega = (0, -2, 0) rad/s about the y axis, gravity
(0, 0, -9.8) m/s^2. Every ``--output-every`` (0.1 s) LIGGGHTS itself counts the M1 (r = 1 mm) and
M2 (r = 2 mm) beads in zone 1 (x > 0, z > 0) and zone 2 (x < 0, z < 0) and takes their centres of
mass; the driver writes them as a CSV in the benchmark's frame (axis y, up z) with a sidecar JSON
(same name, .json): LIGGGHTS version, dt, steps, ranks, variant, and the wall-clock cost per
simulated second (LIGGGHTS's ``Loop time`` over the simulated time, set-up excluded).

Resuming: LIGGGHTS writes a restart file every ``--restart-every`` (default: every output row),
alternating between two files so that a write cut short leaves the other intact. A run killed at
any moment continues with ``--resume`` (same settings, same ``-o``/``--workdir``): the driver
picks the newer restart file LIGGGHTS finished (its log shows that step's thermo line, printed
after the restart file is closed), keeps the rows up to that step, re-declares the walls, the
drum's rotation and the rest (a restart file holds the beads, their contact histories and the
meshes at their pose, not the fixes) and appends the rows after it. ``--resume`` with a longer
``--duration`` extends a finished run. The JSON lists the segments (start of each, loop time
each contributed; wall cost per simulated second over all of them). A resumed run is not the
uninterrupted one bit for bit: the set-up of every LIGGGHTS run computes the forces again with
the full-step velocities where the time step had used the half-step ones, a one-off change of
the damping (the same happens when one deck holds two ``run`` commands); 200 steps after a
resume the centres of mass differ by 2.4e-8 m (tests/experiments/test_dosta_liggghts_resume.py).

Contact model (``--model``): ``matched`` (default) runs LIGGGHTS's Hertz-Mindlin as tumbler's
``hertz_mindlin`` with ``hertz_damping = "peers"`` and the published MercuryDPM driver run it:
no tangential dashpot (``tangential_damping off``; MercuryDPM's Mindlin species has no sliding
dissipation unless set, and the driver sets none) and a normal force that never attracts
(``limitForce on``; tumbler clamps it at zero). ``defaults`` keeps LIGGGHTS's own defaults for
both: a tangential dashpot ``2 sqrt(5/6) beta sqrt(S_t m*) v_t`` in sticking contacts, and the
normal force's dashpot may pull at the end of a collision (the runs named ``..._defaults``).

Variants: ``stiff`` = the published moduli (E 1 GPa / 0.5 GPa, steel 210 GPa), dt 8e-7 s;
``soft`` = E 2 MPa / 1 MPa for M1 / M2 (steel keeps 210 GPa), dt 1.6e-5 s (benchmarks/peers/
dosta2024/README.md explains the choice).

    nice -n 10 python benchmarks/peers/dosta_liggghts.py --variant soft \\
        --duration 0.02 --output-every 0.01
    nice -n 10 python benchmarks/peers/dosta_liggghts.py --variant stiff --duration 1 \\
        --ranks 2 --jitter 1
    nice -n 10 python benchmarks/peers/dosta_liggghts.py --variant soft --resume   # after a kill
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import math
import os
import re
import resource
import shutil
import struct
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
INPUTS = ROOT / "examples" / "dosta2024"  # the published inputs, unchanged (SOURCE.md)
RESULTS = ROOT / "benchmarks" / "results" / "dosta2024"
CACHE = ROOT / "benchmarks" / "cache" / "dosta2024"

N_BEADS = 38000
N_TRIANGLES = 1200
R_M1, R_M2 = 1.0e-3, 2.0e-3  # [m]
DENSITY = {1: 2500.0, 2: 2000.0}  # [kg/m^3] by atom type: 1 = M1, 2 = M2 (3 = steel wall)
POISSON = 0.2
OMEGA_Y = -2.0  # [rad/s], the drum's angular velocity about +y (the README's (0, -2, 0))
GRAVITY = 9.8  # [m/s^2], along -z
HALF_LENGTH = 0.03  # [m]: the flat end walls at y = +-0.03 m
JITTER = 1.0e-9  # [m], half-width of the uniform jitter of every initial coordinate
SKIN = 5.0e-4  # [m], neighbour skin: a quarter of the M2 radius
MESH_TOLERANCE = 1.5e-6  # [m], the turned mesh LIGGGHTS dumps (6 digits) against walls.txt's
# box: the mesh reaches r = 0.102 m and |y| = 0.032 m (outer shell of the 2 mm plates)
BOX = ((-0.105, 0.105), (-0.035, 0.035), (-0.105, 0.105))
# restitution / sliding friction per type pair (1 = M1, 2 = M2, 3 = steel); the README's table.
# steel-steel never meets (the wall is the only steel): given the M2-steel value.
RESTITUTION = ((0.5, 0.45, 0.4), (0.45, 0.4, 0.4), (0.4, 0.4, 0.4))
FRICTION = ((0.3, 0.2, 0.2), (0.2, 0.4, 0.2), (0.2, 0.2, 0.2))
# LIGGGHTS's contact-model keywords (pair_style and wall/gran) per --model: "matched" is the
# model tumbler runs (no tangential dashpot, the normal force clamped at zero), "defaults"
# LIGGGHTS's own (tangential_damping on, limitForce off)
MODELS = {"matched": " tangential_damping off limitForce on", "defaults": ""}
# the two restart files LIGGGHTS alternates between, and the driver's record of a run's segments
RESTART_FILES = ("restart_a.bin", "restart_b.bin")
STATE_FILE = "run.json"
COLUMNS = (
    "time",
    "zone1_M1",
    "zone1_M2",
    "zone2_M1",
    "zone2_M2",
    "com_M1_x",
    "com_M1_y",
    "com_M1_z",
    "com_M2_x",
    "com_M2_y",
    "com_M2_z",
)


@dataclass(frozen=True)
class Variant:
    youngs: tuple[float, float, float]  # [Pa] M1, M2, steel
    dt: float  # [s]


VARIANTS = {
    "stiff": Variant(youngs=(1.0e9, 0.5e9, 210.0e9), dt=8.0e-7),
    # dt: 8.5 % of the soft M1's Rayleigh time (1.89e-4 s), close to the published 8e-7 s's
    # 9.5 % of the stiff M1's (8.46e-6 s); 6250 steps per 0.1 s (README.md)
    "soft": Variant(youngs=(2.0e6, 1.0e6, 210.0e9), dt=1.6e-5),
}


class DriverError(Exception):
    """A problem with the inputs or a run, reported as one line."""


# ----------------------------------------------------------------------------- inputs
def read_inputs(folder: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(radii (N,), positions (N, 3), triangles (T, 3, 3)) of the published files [m]."""
    beads_file, walls_file = folder / "PartCoordinates.txt", folder / "walls.txt"
    for f in (beads_file, walls_file):
        if not f.is_file():
            raise DriverError(f"missing input {f} (pass --inputs FOLDER)")
    try:
        beads = np.loadtxt(beads_file, skiprows=1, ndmin=2)
        walls = np.loadtxt(walls_file, skiprows=1, ndmin=2)
    except ValueError as exc:
        raise DriverError(f"cannot read the inputs in {folder}: {exc}") from None
    if beads.shape != (N_BEADS, 4) or walls.shape != (N_TRIANGLES, 9):
        raise DriverError(
            f"expected {N_BEADS} x 4 beads and {N_TRIANGLES} x 9 triangles, found "
            f"{beads.shape[0]} x {beads.shape[1]} and {walls.shape[0]} x {walls.shape[1]}"
        )
    if not (np.all(np.isfinite(beads)) and np.all(np.isfinite(walls))):
        raise DriverError("the inputs hold non-finite numbers")
    radii = beads[:, 0]
    if not np.all(np.isin(radii, (R_M1, R_M2))):
        raise DriverError("PartCoordinates.txt holds radii other than 1 mm and 2 mm")
    return radii, beads[:, 1:].copy(), walls.reshape(-1, 3, 3)


def bead_types(radii: np.ndarray) -> np.ndarray:
    """LIGGGHTS atom type of every bead: 1 = M1 (1 mm), 2 = M2 (2 mm)."""
    return np.where(radii == R_M1, 1, 2)


def jittered(positions: np.ndarray, seed: int) -> np.ndarray:
    """The positions with every coordinate moved by U(-1e-9, 1e-9) m (seed 0: unchanged)."""
    if seed == 0:
        return positions.copy()
    rng = np.random.default_rng(seed)
    return positions + rng.uniform(-JITTER, JITTER, size=positions.shape)


def observables(positions: np.ndarray, types: np.ndarray) -> dict[str, float]:
    """Zone counts and centres of mass, as LIGGGHTS reports them (every bead of a type has the
    same mass, so the centre of mass is the mean position)."""
    x, z = positions[:, 0], positions[:, 2]
    zone1, zone2 = (x > 0) & (z > 0), (x < 0) & (z < 0)
    out: dict[str, float] = {}
    for t, name in ((1, "M1"), (2, "M2")):
        sel = types == t
        out[f"zone1_{name}"] = int(np.count_nonzero(zone1 & sel))
        out[f"zone2_{name}"] = int(np.count_nonzero(zone2 & sel))
        com = positions[sel].mean(axis=0)
        for k, axis in enumerate("xyz"):
            out[f"com_{name}_{axis}"] = float(com[k])
    return out


# ----------------------------------------------------------------------------- geometry
def rotate_y(points: np.ndarray, angle: float) -> np.ndarray:
    """Points turned by ``angle`` [rad] about +y, right-handed (z goes towards x)."""
    c, s = math.cos(angle), math.sin(angle)
    out = np.array(points, dtype=float, copy=True)
    x, z = points[..., 0], points[..., 2]
    out[..., 0] = c * x + s * z
    out[..., 2] = -s * x + c * z
    return out


def mesh_distance(mesh: np.ndarray, expected: np.ndarray) -> float:
    """Largest distance [m] of a triangle of ``mesh`` from its nearest in ``expected`` (each
    (T, 3, 3); vertices in the same cyclic order): MPI ranks write their triangles in any order."""
    best = np.full(len(mesh), np.inf)
    flat = mesh.reshape(len(mesh), 1, 9)
    for shift in range(3):
        cand = np.roll(expected, shift, axis=1).reshape(1, len(expected), 9)
        for lo in range(0, len(mesh), 200):  # 200 x T x 9 at a time
            d = np.max(np.abs(flat[lo : lo + 200] - cand), axis=2).min(axis=1)
            best[lo : lo + 200] = np.minimum(best[lo : lo + 200], d)
    return float(best.max())


def inner_planes(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals and distances of the planes bounding the drum's inside: the facets of
    the side wall nearest the axis and the end plates nearest y = 0."""
    n = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    n /= np.linalg.norm(n, axis=1)[:, None]
    d = np.einsum("ij,ij->i", n, triangles[:, 0])
    n *= np.where(d < 0, -1.0, 1.0)[:, None]  # outward: the origin is inside
    d = np.abs(d)
    side = np.abs(n[:, 1]) < 1e-9
    ends = np.abs(np.abs(n[:, 1]) - 1.0) < 1e-9
    # walls.txt's 6 digits scatter the facets' distances by ~1e-8 m; the outer shell of the
    # 2 mm plates lies 2 mm further out
    keep = (side & (d < d[side].min() + 1e-4)) | (ends & (d < d[ends].min() + 1e-4))
    planes = np.unique(np.round(np.column_stack([n[keep], d[keep]]), 12), axis=0)
    return planes[:, :3], planes[:, 3]


def wall_penetration(
    positions: np.ndarray, radii: np.ndarray, triangles: np.ndarray, angle: float
) -> tuple[int, float]:
    """(beads whose centre lies outside the drum, deepest overlap of a bead with the drum [m])
    with the drum turned by ``angle`` about +y from walls.txt."""
    normals, dist = inner_planes(triangles)
    local = rotate_y(positions, -angle)
    reach = local @ normals.T  # (N, planes)
    outside = int(np.count_nonzero(np.any(reach >= dist[None, :], axis=1)))
    overlap = float(np.max(reach + radii[:, None] - dist[None, :]))
    return outside, overlap


# ----------------------------------------------------------------------------- files
def write_data(
    path: Path,
    positions: np.ndarray,
    types: np.ndarray,
    radii: np.ndarray,
    velocities: np.ndarray | None = None,
    spins: np.ndarray | None = None,
) -> None:
    """A LIGGGHTS data file (atom_style granular: id type diameter density x y z), with a
    Velocities section (id vx vy vz wx wy wz) if ``velocities`` [m/s] and ``spins`` [rad/s]
    are given; without it LIGGGHTS starts every bead at rest."""
    lines = [
        "Dosta et al. 2024 case 2: PartCoordinates.txt (SI units)",
        "",
        f"{len(radii)} atoms",
        "3 atom types",
        "",
    ]
    for (lo, hi), name in zip(BOX, "xyz", strict=True):
        lines.append(f"{lo:.10g} {hi:.10g} {name}lo {name}hi")
    lines += ["", "Atoms", ""]
    for i, (t, r, p) in enumerate(zip(types, radii, positions, strict=True)):
        lines.append(
            f"{i + 1} {t} {2.0 * r:.12g} {DENSITY[int(t)]:.12g} {p[0]:.17g} {p[1]:.17g} {p[2]:.17g}"
        )
    if velocities is not None:
        if spins is None:
            raise ValueError("write_data: velocities need spins (the granular Velocities section)")
        lines += ["", "Velocities", ""]
        for i, (v, w) in enumerate(zip(velocities, spins, strict=True)):
            lines.append(f"{i + 1} " + " ".join(f"{c:.17g}" for c in (*v, *w)))
    path.write_text("\n".join(lines) + "\n")


def end_discs(triangles: np.ndarray) -> np.ndarray:
    """The drum's flat end walls at y = +-0.03 m as two fans of triangles (T, 3, 3): walls.txt
    holds the side wall's plates and their 2 mm rims only, and the published drivers close the
    drum with flat steel end walls at y = +-0.03 m (examples/dosta2024/
    README.md). Each fan joins the axis to the plates' inner corners at that end, so the discs
    meet the plates edge to edge; they turn with the drum."""
    v = triangles.reshape(-1, 3)
    discs = []
    for y in (-HALF_LENGTH, HALF_LENGTH):
        ring = v[(np.abs(v[:, 1] - y) < 1e-9) & (np.hypot(v[:, 0], v[:, 2]) < 0.1 + 1e-6)]
        ring = np.unique(ring, axis=0)
        ring = ring[np.argsort(np.arctan2(ring[:, 2], ring[:, 0]))]
        centre = np.array([0.0, y, 0.0])
        discs += [(centre, ring[k], ring[(k + 1) % len(ring)]) for k in range(len(ring))]
    return np.array(discs)


def write_stl(path: Path, triangles: np.ndarray) -> None:
    """walls.txt as an ASCII STL (facet normals from the vertex order; LIGGGHTS's wall contact
    does not depend on their sign)."""
    out = ["solid drum"]
    for tri in triangles:
        n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
        n /= np.linalg.norm(n)
        out.append(f"  facet normal {n[0]:.9e} {n[1]:.9e} {n[2]:.9e}")
        out.append("    outer loop")
        for p in tri:
            out.append(f"      vertex {p[0]:.12e} {p[1]:.12e} {p[2]:.12e}")
        out.append("    endloop")
        out.append("  endfacet")
    out.append("endsolid drum")
    path.write_text("\n".join(out) + "\n")


def read_stl(path: Path) -> np.ndarray:
    """Triangles (T, 3, 3) of an ASCII STL."""
    vertices = [
        [float(v) for v in line.split()[1:4]]
        for line in path.read_text().splitlines()
        if line.strip().startswith("vertex")
    ]
    return np.array(vertices).reshape(-1, 3, 3)


def _check_interval(every: int) -> int:
    """The largest divisor of the output interval up to 1000 steps: thermo prints the check's
    values, so its steps must be among the check's."""
    return max(d for d in range(1, min(every, 1000) + 1) if every % d == 0)


def _matrix(rows: tuple[tuple[float, ...], ...]) -> str:
    return " ".join(f"{x:.12g}" for row in rows for x in row)


def segment_files(k: int) -> dict[str, str]:
    """The files of segment ``k`` of a run in its work directory: segment 0 starts from the data
    file, segment k > 0 continues from a restart file (``--resume``)."""
    if k == 0:
        names = ("in.dosta", "log.dosta", "screen.dosta", "zones.txt", "beads.dump")
    else:
        names = (f"in.dosta.{k}", f"log.dosta.{k}", f"screen.dosta.{k}", f"zones.{k}.txt")
        names += (f"beads.{k}.dump",)
    return dict(zip(("deck", "log", "screen", "zones", "dump"), names, strict=True))


def deck(
    variant: Variant,
    steps: int,
    every: int,
    ranks: int,
    restart_every: int = 0,
    resume: tuple[str, int] | None = None,
    k: int = 0,
    model: str = "matched",
) -> str:
    """The LIGGGHTS input deck of segment ``k`` (files in its working directory: particles.data,
    drum.stl, ends.stl). Every ``restart_every`` steps (0: never) a restart file, alternately
    the two RESTART_FILES. ``resume`` = (restart file, its step): continue from it up to
    ``steps``; its first row is the one at that step (the driver checks it against the row
    the earlier segment printed there). ``model``: a key of MODELS."""
    e1, e2, e3 = variant.youngs
    keywords = MODELS[model]
    period = 2.0 * math.pi / abs(OMEGA_Y)
    # right-hand rule about the axis vector: axis -y gives omega = (0, -2, 0)
    axis_y = -1.0 if OMEGA_Y < 0 else 1.0
    files = segment_files(k)
    zones, dump = files["zones"], files["dump"]
    values = [
        "${st}",
        "${z1m1}",
        "${z1m2}",
        "${z2m1}",
        "${z2m2}",
        "${cm1x}",
        "${cm1y}",
        "${cm1z}",
        "${cm2x}",
        "${cm2y}",
        "${cm2z}",
        "${nat}",
    ]
    row = " ".join(values)
    soft = ["soft_particles yes"] if min(variant.youngs) < 5e6 else []
    if resume is None:
        start = [
            "atom_style granular",
            "atom_modify map array",
            "boundary f f f",
            "newton off",
            "communicate single vel yes",
            "units si",
            # LIGGGHTS refuses E > 1 GPa (steel: 210 GPa) and E < 5 MPa in SI units without these
            "hard_particles yes",
            *soft,
            # ranks split the drum's axis y: each holds an equal slab of the bed whatever its
            # shape (the flowing bed is not symmetric about x = 0: split there, 2 ranks took
            # 1.2x as long; this LIGGGHTS has no load balancing)
            f"processors 1 {ranks} 1",
            "read_data particles.data",
        ]
    else:
        # the restart file holds atom style, box, boundaries, groups, beads (with their contact
        # histories), the step and the meshes; not the settings given before read_data, the
        # neighbour settings, time step, regions, variables, output or the fixes themselves
        start = [
            "atom_modify map array",
            "newton off",
            "communicate single vel yes",
            "units si",
            "hard_particles yes",
            *soft,
            f"processors 1 {ranks} 1",
            f"read_restart {resume[0]}",
        ]
    lines = [
        "# Dosta et al. 2024 case 2 (rotating drum), written by benchmarks/peers/dosta_liggghts.py",
        *start,
        f"neighbor {SKIN:.10g} bin",
        "neigh_modify delay 0",
        f"fix m1 all property/global youngsModulus peratomtype {e1:.12g} {e2:.12g} {e3:.12g}",
        f"fix m2 all property/global poissonsRatio peratomtype {POISSON} {POISSON} {POISSON}",
        f"fix m3 all property/global coefficientRestitution peratomtypepair 3 "
        f"{_matrix(RESTITUTION)}",
        f"fix m4 all property/global coefficientFriction peratomtypepair 3 {_matrix(FRICTION)}",
        f"pair_style gran model hertz tangential history{keywords}",
        "pair_coeff * *",
        f"timestep {variant.dt:.12g}",
        f"fix grav all gravity {GRAVITY} vector 0.0 0.0 -1.0",
        # after read_restart these take the meshes (nodes at the pose they had at the restart
        # step) from the restart file by their IDs; move/mesh rotate turns them from the pose
        # they have when a run sets up, so the turn continues from omega * t_restart
        "fix drum all mesh/surface file drum.stl type 3",
        "fix ends all mesh/surface file ends.stl type 3",
        f"fix turn_ends all move/mesh mesh ends rotate origin 0. 0. 0. axis 0. {axis_y:.1f} 0. "
        f"period {period:.17g}",
        f"fix turn all move/mesh mesh drum rotate origin 0. 0. 0. axis 0. {axis_y:.1f} 0. "
        f"period {period:.17g}",
        # (wall/gran takes the model's keywords after the meshes)
        f"fix walls all wall/gran model hertz tangential history mesh n_meshes 2 meshes drum "
        f"ends{keywords}",
        "fix integrate all nve/sphere",
        # reports dt as fractions of the Rayleigh and Hertz times; warns above 20 %
        f"fix ts all check/timestep/gran {_check_interval(every)} 0.2 0.2",
        "group m1 type 1",
        "group m2 type 2",
        "region zone1 block 0 INF INF INF 0 INF units box",
        "region zone2 block INF 0 INF INF INF 0 units box",
        "variable st equal step",
        "variable z1m1 equal count(m1,zone1)",
        "variable z1m2 equal count(m2,zone1)",
        "variable z2m1 equal count(m1,zone2)",
        "variable z2m2 equal count(m2,zone2)",
        "variable cm1x equal xcm(m1,x)",
        "variable cm1y equal xcm(m1,y)",
        "variable cm1z equal xcm(m1,z)",
        "variable cm2x equal xcm(m2,x)",
        "variable cm2y equal xcm(m2,y)",
        "variable cm2z equal xcm(m2,z)",
        "variable nat equal count(all)",
        # cpu: the loop time so far, so a segment cut short still tells its cost
        "thermo_style custom step atoms ke f_ts[1] f_ts[2] f_ts[3] cpu",
        f"thermo {every}",
        # flush: a thermo line in the log proves the restart file of its step complete (LIGGGHTS
        # writes the restart file, closes it, then prints thermo)
        "thermo_modify lost error norm no flush yes",
        # fix print starts one interval after the current step: print the first row by hand
        'print "# step zone1_M1 zone1_M2 zone2_M1 zone2_M2 com_M1_x com_M1_y com_M1_z '
        f'com_M2_x com_M2_y com_M2_z atoms" file {zones} screen no',
        f'print "{row}" append {zones} screen no',
        f'fix out all print {every} "{row}" append {zones} screen no title none',
        # at multiples of the run's last step only: segment 0 dumps steps 0 and its end, later
        # segments their end
        f"dump beads all custom {steps} {dump} id type radius x y z vx vy vz",
        'dump_modify beads sort id format "%d %d %.9g %.17g %.17g %.17g %.9g %.9g %.9g"',
        f"dump mesh all mesh/stl {steps} drum_*.stl drum",
    ]
    if restart_every:
        # the first write goes to the file not resumed from: it stays intact until then
        resumed_a = resume is not None and resume[0] == RESTART_FILES[0]
        names = RESTART_FILES[::-1] if resumed_a else RESTART_FILES
        lines.append(f"restart {restart_every} {names[0]} {names[1]}")
    lines.append(f"run {steps}" if resume is None else f"run {steps} upto")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- output
def read_zones(path: Path, dt: float, cut: bool = False) -> list[dict[str, float]]:
    """The rows LIGGGHTS printed to zones.txt, with time = step * dt. ``cut``: the file of a
    segment that was killed, whose last line may be incomplete (it is dropped)."""
    rows = []
    lines = path.read_text().splitlines()
    for n, line in enumerate(lines):
        if not line.strip() or line.startswith("#"):
            continue
        v = line.split()
        if len(v) != 12 and cut and n == len(lines) - 1:
            break
        if len(v) != 12:
            raise DriverError(f"{path}: malformed line {line!r}")
        row: dict[str, float] = {"step": int(float(v[0])), "time": int(float(v[0])) * dt}
        for k, name in enumerate(COLUMNS[1:5], start=1):
            row[name] = int(float(v[k]))
        for k, name in enumerate(COLUMNS[5:], start=5):
            row[name] = float(v[k])
        row["atoms"] = int(float(v[11]))
        rows.append(row)
    return rows


def write_csv(path: Path, rows: list[dict[str, float]]) -> None:
    tmp = path.with_name(path.name + ".part")
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow(
                [f"{r['time']:.10g}"]
                + [str(r[c]) for c in COLUMNS[1:5]]
                + [f"{r[c]:.15g}" for c in COLUMNS[5:]]
            )
    os.replace(tmp, path)


# The reference does not import tumbler: run_peers.py's ensure_peers/_launch and decks.py's
# loop_times/read_dump would (they import the package at module level), so a reference run would
# depend on the code it checks. These are the same commands and formats.
_LOOP = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")


def ensure_liggghts() -> None:
    """Install Debian's ``liggghts`` if missing (as run_peers.ensure_peers; needs root)."""
    if shutil.which("liggghts"):
        return
    print("# installing LIGGGHTS: apt-get install -y liggghts", flush=True)
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for cmd in (["apt-get", "update"], ["apt-get", "install", "-y", "liggghts"]):
        if subprocess.run(cmd, env=env, check=False).returncode != 0:
            raise DriverError(f"{' '.join(cmd)} failed: install LIGGGHTS by hand")
    if not shutil.which("liggghts"):
        raise DriverError("apt-get installed no liggghts executable")


def launch(
    deck: Path, ranks: int, workdir: Path, log: str = "log.dosta", screen: str = "screen.dosta"
) -> str:
    """Run LIGGGHTS on ``deck`` in ``workdir`` (as run_peers._launch); the text of its log."""
    # LIGGGHTS crashes with "-screen none" (it prints to the screen while reading meshes)
    cmd = ["liggghts", "-in", deck.name, "-log", log, "-echo", "none", "-screen", screen]
    if ranks > 1:
        cmd = ["mpirun", "--allow-run-as-root", "--bind-to", "none", "-np", str(ranks), *cmd]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, env=env, check=False)
    log_file = workdir / log
    text = log_file.read_text() if log_file.exists() else ""
    errors = [line.strip() for line in text.splitlines() if line.startswith("ERROR")]
    if proc.returncode != 0 or errors:
        why = errors[0] if errors else (proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise DriverError(f"LIGGGHTS failed ({why}); log: {log_file}")
    return text


def loop_times(log: str) -> list[tuple[float, int, int, int]]:
    """(seconds, procs, steps, atoms) of every ``run`` in the log."""
    return [(float(a), int(b), int(c), int(d)) for a, b, c, d in _LOOP.findall(log)]


def read_dump(path: Path, limit: int | None = None) -> list[dict]:
    """Frames (step, type, radius, x (N, 3)) of ``beads.dump``, sorted by atom id; the first
    ``limit`` only if given (a killed run's last frame may be cut)."""
    lines = path.read_text().splitlines()
    frames, k = [], 0
    while k < len(lines) and (limit is None or len(frames) < limit):
        if not lines[k].startswith("ITEM: TIMESTEP"):
            k += 1
            continue
        step, n = int(lines[k + 1]), int(lines[k + 3])
        cols = lines[k + 8].split()[2:]
        data = np.loadtxt(lines[k + 9 : k + 9 + n], ndmin=2)
        col = {c: data[:, i] for i, c in enumerate(cols)}
        order = np.argsort(col["id"])
        frames.append(
            {
                "step": step,
                "type": col["type"][order].astype(int),
                "radius": col["radius"][order],
                "x": np.column_stack([col["x"], col["y"], col["z"]])[order],
            }
        )
        k += 9 + n
    return frames


def liggghts_version(log: str) -> str:
    m = re.search(r"LIGGGHTS \(Version ([^)]*)\)", log)
    line = m.group(1).strip() if m else "unknown"
    try:
        pkg = subprocess.run(
            ["dpkg-query", "-W", "-f", "${Version}", "liggghts"],
            capture_output=True,
            text=True,
            check=False,
        ).stdout.strip()
    except OSError:
        pkg = ""
    return f"{line}; Debian package {pkg}" if pkg else line


def thermo_lines(log: str) -> list[tuple[int, float, float, float]]:
    """(step, dt/Rayleigh, dt/Hertz, loop time so far [s]) of every thermo line: step atoms ke
    f_ts[1] f_ts[2] f_ts[3] cpu. A line cut by a kill is skipped."""
    out = []
    for line in log.splitlines():
        v = line.split()
        if len(v) == 7 and v[0].isdigit():
            try:
                out.append((int(v[0]), float(v[3]), float(v[4]), float(v[6])))
            except ValueError:
                continue
    return out


def timestep_fractions(log: str) -> tuple[float, float]:
    """Largest dt/Rayleigh and dt/Hertz time in the thermo lines (f_ts[1], f_ts[2])."""
    lines = thermo_lines(log)
    return max((t[1] for t in lines), default=0.0), max((t[2] for t in lines), default=0.0)


def restart_step(path: Path) -> int | None:
    """The time step a LIGGGHTS 3.x restart file holds (its header: version string, three int
    sizes, units string, then the step as a 64-bit int, each after an int flag), or None if
    the file is missing or its header is not that."""
    try:
        with open(path, "rb") as f:
            head = f.read(4096)
    except OSError:
        return None
    try:
        off = 0
        flag, n = struct.unpack_from("<ii", head, off)
        if flag != 0 or not 0 < n < 1024:
            return None
        off += 8 + n
        for want in (1, 2, 3):  # sizes of smallint, tagint, bigint
            flag, _ = struct.unpack_from("<ii", head, off)
            if flag != want:
                return None
            off += 8
        flag, n = struct.unpack_from("<ii", head, off)  # units
        if flag != 4 or not 0 < n < 64:
            return None
        off += 8 + n
        flag, step = struct.unpack_from("<iq", head, off)
    except struct.error:
        return None
    return step if flag == 5 and step >= 0 else None


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# ----------------------------------------------------------------------------- main
def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--variant", choices=sorted(VARIANTS), default="soft")
    p.add_argument("--duration", type=float, default=None, help="simulated time [s] (5 s)")
    p.add_argument("--dt", type=float, default=None, help="time step [s] (the variant's)")
    p.add_argument(
        "--output-every", type=float, default=0.1, help="output interval [s] (default 0.1)"
    )
    p.add_argument(
        "--jitter",
        type=int,
        default=0,
        metavar="SEED",
        help="move every initial coordinate by U(-1e-9, 1e-9) m drawn from this seed\n"
        "(numpy default_rng); 0 (default): the published positions unchanged",
    )
    p.add_argument("--ranks", type=int, choices=[1, 2], default=1)
    p.add_argument(
        "--model",
        choices=sorted(MODELS),
        default="matched",
        help="matched (default): no tangential dashpot, the normal force clamped at zero, as\n"
        "tumbler and the published driver; defaults: LIGGGHTS's own (files named _defaults)",
    )
    p.add_argument(
        "-o",
        "--output",
        type=Path,
        default=None,
        help="CSV path (default benchmarks/results/dosta2024/liggghts_<variant>_<ranks>r_j<seed>\n"
        ".csv, with _dt<dt> if --dt is not the variant's); its JSON beside it",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="overwrite the CSV and its JSON; start afresh over an unfinished run",
    )
    p.add_argument(
        "--restart-every",
        type=float,
        default=None,
        metavar="SECONDS",
        help="restart-file interval [s], a whole number of output intervals (default: the\n"
        "output interval); 0: none (the run cannot be resumed)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in the work directory from its newest complete restart file\n"
        "to --duration (same variant, dt, output interval, jitter, ranks and inputs)",
    )
    p.add_argument("--inputs", type=Path, default=INPUTS, help=f"input folder ({INPUTS})")
    p.add_argument(
        "--workdir",
        type=Path,
        default=None,
        help="LIGGGHTS's decks, inputs, logs, restart files and outputs, replaced at each\n"
        "run but not at --resume; an unfinished run's only with --force\n"
        "(default benchmarks/cache/dosta2024/<the CSV's name without .csv>/)",
    )
    p.add_argument(
        "--prepare-only", action="store_true", help="write deck, data file and STL; do not run"
    )
    args = p.parse_args(argv)
    if args.duration is None:
        args.duration = 5.0
    if not (math.isfinite(args.duration) and args.duration > 0):
        p.error("--duration must be a positive number of seconds")
    if args.dt is not None and not (math.isfinite(args.dt) and args.dt > 0):
        p.error("--dt must be a positive number of seconds")
    if not (math.isfinite(args.output_every) and args.output_every > 0):
        p.error("--output-every must be a positive number of seconds")
    if args.jitter < 0:
        p.error("--jitter SEED must be >= 0")
    if args.restart_every is not None and not (
        math.isfinite(args.restart_every) and args.restart_every >= 0
    ):
        p.error("--restart-every must be >= 0 seconds")
    if args.resume and args.prepare_only:
        p.error("--resume and --prepare-only exclude each other")
    return args


def whole_steps(span: float, dt: float, what: str) -> int:
    n = round(span / dt)
    if n < 1 or abs(n * dt - span) > 1e-9 * span:
        raise DriverError(f"{what} {span:g} s is not a whole number of time steps of {dt:g} s")
    return n


# ----------------------------------------------------------------------------- segments
# what must be the same for a run to be continued: they decide the rows and their values
SETTINGS = {
    "variant": "--variant",
    "dt": "--dt",
    "output_every_steps": "--output-every (steps)",
    "restart_every_steps": "--restart-every (steps)",
    "jitter_seed": "--jitter",
    "ranks": "--ranks",
    "model": "--model",
    "inputs_sha256": "the inputs' sha256",
}
CHECK_ROW_TOLERANCE = 1e-12  # [m]: a centre of mass summed in another order (the step-0 check)


def read_state(work: Path) -> dict | None:
    """The driver's record of the run in ``work`` (settings, segments), None if there is none."""
    path = work / STATE_FILE
    if not path.exists():
        return None
    try:
        state = json.loads(path.read_text())
        state["settings"], state["segments"]  # noqa: B018 (both must be there)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise DriverError(f"{path} is unreadable ({exc}); pass --force to start afresh") from None
    return state


def write_state(work: Path, state: dict) -> None:
    tmp = work / f"{STATE_FILE}.part"
    tmp.write_text(json.dumps(state, indent=2) + "\n")
    os.replace(tmp, work / STATE_FILE)


def settings_mismatch(old: dict, new: dict) -> str | None:
    """None if a run made with ``old`` may be continued with ``new``, else what differs."""
    old = {"model": "defaults", **old}  # the runs before --model had LIGGGHTS's defaults
    diffs = [
        f"{flag} {old.get(key)!r} (asked {new[key]!r})"
        if key != "inputs_sha256"
        else "other inputs (sha256)"
        for key, flag in SETTINGS.items()
        if old.get(key) != new[key]
    ]
    return "; ".join(diffs) or None


def segment_log(work: Path, k: int) -> str:
    path = work / segment_files(k)["log"]
    return path.read_text(errors="replace") if path.exists() else ""


def newest_restart(work: Path, segments: list[dict], every: int) -> tuple[str, int] | None:
    """(name, step) of the newest restart file LIGGGHTS finished writing, None if neither is.
    A file's header names its step t (a positive multiple of ``every``, the restart interval);
    it is complete if a segment that started before t printed its thermo line at t or later:
    LIGGGHTS closes the restart file of a step before printing that step's thermo. A file cut
    by a kill belongs to the step after the last thermo line of the segment that wrote it."""
    reached = [
        (seg["start_step"], max((t[0] for t in thermo_lines(segment_log(work, k))), default=-1))
        for k, seg in enumerate(segments)
    ]
    found = []
    for name in RESTART_FILES:
        t = restart_step(work / name)
        if t is None or t <= 0 or t % every:
            continue
        if any(start < t <= last for start, last in reached):
            found.append((t, name))
    if not found:
        return None
    t, name = max(found)
    return name, t


def assemble(work: Path, segments: list[dict], dt: float) -> list[dict[str, float]]:
    """The rows of all segments: each segment keeps the rows up to the step the next one
    resumed from, which must reproduce the row it had there (its first row)."""
    rows: list[dict[str, float]] = []
    for k, seg in enumerate(segments):
        start = seg["start_step"]
        path = work / segment_files(k)["zones"]
        mine = read_zones(path, dt, cut=k + 1 < len(segments)) if path.exists() else []
        rows = [r for r in rows if r["step"] <= start]
        if start > 0 and mine:
            first = mine.pop(0)
            kept = rows[-1] if rows and rows[-1]["step"] == start else None
            if first["step"] != start or kept is None:
                raise DriverError(f"{path}: the resumed segment does not start at step {start}")
            for c in (*COLUMNS[1:], "atoms"):
                tol = 0 if c.startswith("zone") or c == "atoms" else CHECK_ROW_TOLERANCE
                if abs(first[c] - kept[c]) > tol:
                    raise DriverError(
                        f"the restart at step {start} does not reproduce its row: {c} = "
                        f"{first[c]!r}, before {kept[c]!r}"
                    )
        rows += [r for r in mine if r["step"] > start or k == 0]
    return rows


def segment_costs(work: Path, segments: list[dict], steps: int) -> list[dict]:
    """Per segment: the steps it contributed (to where the next resumed) and their loop time
    (thermo's cpu column there, or its Loop time if it ran to the end), and the loop time it
    spent past that point before it was killed (lost)."""
    out = []
    for k, seg in enumerate(segments):
        start = seg["start_step"]
        end = segments[k + 1]["start_step"] if k + 1 < len(segments) else steps
        log = segment_log(work, k)
        cpu = {t[0]: t[3] for t in thermo_lines(log)}
        loops = loop_times(log)
        completed = bool(loops) and seg["target_steps"] == end and loops[-1][2] == end - start
        if end <= start:
            used = 0.0
        elif completed:
            used = loops[-1][0]
        elif end in cpu:
            used = cpu[end]
        else:
            raise DriverError(f"{work / segment_files(k)['log']} has no thermo line at step {end}")
        last = max(cpu, default=start)
        out.append(
            {
                "start_step": start,
                "start_time_s": start * seg["dt"],
                "end_step": max(end, start),
                "resumed_from": seg.get("restart_file"),
                "loop_time_s": used,
                "lost_loop_s": max(cpu[last] - used, 0.0) if last > end else 0.0,
                "completed": completed,
                "process_wall_s": seg.get("process_wall_s"),
                "process_cpu_s": seg.get("process_cpu_s"),
            }
        )
    return out


def _progress(state: dict, dt: float) -> str:
    seg = state["segments"][-1]
    return (
        f"segment {len(state['segments'])} from step {seg['start_step']} "
        f"({seg['start_step'] * dt:g} s) to {seg['target_steps']}"
    )


def _same_run(side: Path, work: Path) -> bool:
    """Whether the JSON ``side`` was written for the run in ``work`` (an extension replaces it)."""
    try:
        return json.loads(side.read_text()).get("workdir") == str(work)
    except (OSError, ValueError, AttributeError):
        return False


# ----------------------------------------------------------------------------- main run
def run(args: argparse.Namespace) -> dict:
    variant = VARIANTS[args.variant]
    if args.dt is not None:
        variant = Variant(youngs=variant.youngs, dt=args.dt)
    dt = variant.dt
    steps = whole_steps(args.duration, dt, "--duration")
    every = whole_steps(args.output_every, dt, "--output-every")
    stem = f"liggghts_{args.variant}_{args.ranks}r_j{args.jitter}"
    if args.model != "matched":
        stem += f"_{args.model}"
    if dt != VARIANTS[args.variant].dt:  # a default name must not hide another dt
        stem += f"_dt{dt:g}"
    out = args.output or RESULTS / f"{stem}.csv"
    side = out.with_suffix(".json")
    work = args.workdir or CACHE / out.stem  # one per CSV: runs side by side do not share it
    state = read_state(work)
    if args.resume and state is None:
        raise DriverError(f"nothing to resume: no {work / STATE_FILE} (run without --resume)")
    if args.restart_every is None:  # a resume keeps the run's interval
        restart_every = state["settings"]["restart_every_steps"] if args.resume else every
    elif args.restart_every == 0:
        restart_every = 0
    else:
        restart_every = whole_steps(args.restart_every, dt, "--restart-every")
    if not args.prepare_only and not args.force:
        for f in (out, side):
            if f.exists() and not (args.resume and _same_run(side, work)):
                raise DriverError(f"{f} exists (pass --force to overwrite it)")
    if not args.resume and not args.force and state is not None and not state.get("complete"):
        raise DriverError(
            f"{work} holds an unfinished run ({_progress(state, dt)}): pass --resume to "
            "continue it or --force to discard it"
        )
    radii, positions, triangles = read_inputs(args.inputs)
    types = bead_types(radii)
    start_x = jittered(positions, args.jitter)
    settings = {
        "variant": args.variant,
        "dt": dt,
        "output_every_steps": every,
        "restart_every_steps": restart_every,
        "jitter_seed": args.jitter,
        "ranks": args.ranks,
        "model": args.model,
        "inputs_sha256": {
            f.name: sha256(f)
            for f in (args.inputs / "PartCoordinates.txt", args.inputs / "walls.txt")
        },
    }
    if args.resume:
        why = settings_mismatch(state["settings"], settings)
        if why:
            raise DriverError(f"cannot resume the run in {work}, made with other settings: {why}")
        if restart_every == 0:
            raise DriverError(f"the run in {work} wrote no restart files (--restart-every 0)")
    if restart_every % every:
        raise DriverError(
            f"--restart-every {restart_every * dt:g} s is not a whole number of output "
            f"intervals ({every * dt:g} s): the thermo line that proves a restart file "
            "complete is printed at output steps"
        )
    work.mkdir(parents=True, exist_ok=True)
    write_stl(work / "drum.stl", triangles)  # read_restart wants them (it takes the nodes
    write_stl(work / "ends.stl", end_discs(triangles))  # from the restart file)
    if args.resume:
        segments = state["segments"]
        found = newest_restart(work, segments, restart_every)
        if found is None:
            raise DriverError(
                f"no complete restart file in {work} (the run was cut before its first, at "
                f"step {restart_every}): start again with --force instead of --resume"
            )
        name, start = found
        if start > steps:
            raise DriverError(
                f"the run in {work} is at step {start} ({start * dt:g} s), past --duration "
                f"{args.duration:g} s"
            )
        if start == steps:  # killed after LIGGGHTS finished: only the driver's part is left
            k = next(
                (
                    i
                    for i in range(len(segments) - 1, -1, -1)
                    if segments[i]["target_steps"] == steps
                    and any(t[0] >= steps for t in thermo_lines(segment_log(work, i)))
                ),
                None,
            )
            if k is None:
                raise DriverError(f"the run in {work} is at step {steps} already")
            segments, run_now = segments[: k + 1], False
        else:
            k, run_now = len(segments), True
            segments.append(
                {"start_step": start, "target_steps": steps, "dt": dt, "restart_file": name}
            )
            (work / segment_files(k)["deck"]).write_text(
                deck(variant, steps, every, args.ranks, restart_every, (name, start), k, args.model)
            )
            for f in ("log", "screen", "zones", "dump"):
                (work / segment_files(k)[f]).unlink(missing_ok=True)
    else:
        start, k, run_now = 0, 0, True
        segments = [{"start_step": 0, "target_steps": steps, "dt": dt, "restart_file": None}]
        old = [*work.glob("drum_*.stl"), *work.glob("*.dosta*"), *work.glob("zones*.txt")]
        old += [*work.glob("beads*.dump"), *(work / f for f in (*RESTART_FILES, STATE_FILE))]
        for f in old:
            f.unlink(missing_ok=True)
        write_data(work / "particles.data", start_x, types, radii)
        (work / "in.dosta").write_text(
            deck(variant, steps, every, args.ranks, restart_every, model=args.model)
        )
    if args.prepare_only:
        print(f"wrote {work}/in.dosta, particles.data, drum.stl, ends.stl")
        return {}
    files = segment_files(k)
    state = {"settings": settings, "segments": segments, "complete": False}
    if run_now:
        ensure_liggghts()
        write_state(work, state)  # before LIGGGHTS starts: a kill from now on can be resumed
        what = "from the data file" if k == 0 else f"resuming from {name} at step {start}"
        print(
            f"# LIGGGHTS {args.variant}: dt {dt:g} s, {steps} steps ({args.duration:g} s), "
            f"output every {every} steps, restart every {restart_every}, {args.ranks} rank(s), "
            f"jitter seed {args.jitter}; segment {k} {what}; in {work}",
            flush=True,
        )
        t0, cpu0 = time.perf_counter(), _children_cpu()
        launch(work / files["deck"], args.ranks, work, files["log"], files["screen"])
        segments[k]["process_wall_s"] = time.perf_counter() - t0
        segments[k]["process_cpu_s"] = _children_cpu() - cpu0
        write_state(work, state)
    log = segment_log(work, k)
    loops = loop_times(log)
    if not loops or loops[-1][2] != steps - segments[k]["start_step"]:
        raise DriverError(
            f"expected a run of {steps - segments[k]['start_step']} steps in {work / files['log']}"
        )
    _, procs, _, atoms_end = loops[-1]
    rows = assemble(work, segments, dt)
    want = list(range(0, steps + 1, every))
    if [r["step"] for r in rows] != want:
        raise DriverError(
            f"the rows of {work} are at steps {[r['step'] for r in rows][:5]}..., expected "
            f"{want[:5]}... ({len(want)} rows)"
        )
    lost = [r for r in rows if r["atoms"] != N_BEADS]
    if lost or atoms_end != N_BEADS:
        raise DriverError(f"LIGGGHTS lost beads: {atoms_end} of {N_BEADS} at the end")
    # LIGGGHTS read the beads as written: its step-0 row is numpy's
    expect = observables(start_x, types)
    first = rows[0]
    for key, v in expect.items():
        # counts exactly; centres of mass to summation round-off
        if abs(first[key] - v) > (0 if key.startswith("zone") else 1e-12):
            raise DriverError(f"step 0: LIGGGHTS has {key} = {first[key]}, the inputs {v}")
    start_frames = read_dump(work / segment_files(0)["dump"], limit=1)
    end_frames = read_dump(work / files["dump"])
    if [f["step"] for f in start_frames] != [0] or end_frames[-1:][0]["step"] != steps:
        raise DriverError(f"{work}: expected bead dumps at steps 0 and {steps}")
    end = end_frames[-1]
    angle = OMEGA_Y * steps * dt
    outside, overlap = wall_penetration(end["x"], end["radius"], triangles, angle)
    outside0, overlap0 = wall_penetration(
        start_frames[0]["x"], start_frames[0]["radius"], triangles, 0.0
    )
    # the mesh LIGGGHTS turned (across restarts too), against walls.txt turned by omega t
    mesh_end = read_stl(work / f"drum_{steps}.stl")
    mesh_error = mesh_distance(mesh_end, rotate_y(triangles, angle))
    # LIGGGHTS writes 6 digits: up to 5e-7 m of round-off at r = 0.1 m
    if mesh_error > MESH_TOLERANCE:
        mirror = mesh_distance(mesh_end, rotate_y(triangles, -angle))
        raise DriverError(
            f"the drum did not turn as omega = (0, {OMEGA_Y}, 0): its vertices are "
            f"{mesh_error:.3g} m off (from the opposite sense: {mirror:.3g} m)"
        )
    if outside:
        raise DriverError(f"{outside} beads left the drum (final frame in {work / files['dump']})")
    logs = [segment_log(work, i) for i in range(len(segments))]
    fractions = [timestep_fractions(text) for text in logs]
    frac_r, frac_h = max(f[0] for f in fractions), max(f[1] for f in fractions)
    costs = segment_costs(work, segments, steps)
    loop_s = sum(c["loop_time_s"] for c in costs)
    wall = sum(c["process_wall_s"] or 0.0 for c in costs)
    cpu = sum(c["process_cpu_s"] or 0.0 for c in costs)
    simulated = steps * dt
    info = {
        "benchmark": "Dosta et al. 2024, case 2 (rotating drum)",
        "code": "LIGGGHTS",
        "liggghts_version": liggghts_version(log),
        "variant": args.variant,
        "youngs_modulus_Pa": {"M1": variant.youngs[0], "M2": variant.youngs[1]}
        | {"steel": variant.youngs[2]},
        "poisson_ratio": POISSON,
        "density_kg_m3": {"M1": DENSITY[1], "M2": DENSITY[2]},
        "restitution": RESTITUTION,
        "friction": FRICTION,
        "type_order": ["M1", "M2", "steel"],
        "omega_rad_s": [0.0, OMEGA_Y, 0.0],
        "gravity_m_s2": [0.0, 0.0, -GRAVITY],
        "skin_m": SKIN,
        "dt": dt,
        "steps": steps,
        "duration_s": simulated,
        "output_every_steps": every,
        "restart_every_steps": restart_every,
        "rows": len(rows),
        "ranks": args.ranks,
        "procs_in_log": procs,
        "jitter_seed": args.jitter,
        "jitter_m": JITTER if args.jitter else 0.0,
        "model": args.model,
        "liggghts_contact_keywords": MODELS[args.model].strip(),
        # summed over the segments, each up to where the next one resumed
        "loop_time_s": loop_s,
        "wall_s_per_simulated_s": loop_s / simulated,
        # process wall and CPU time of the segments whose end the driver saw (a killed one's
        # is unknown: its loop time is in "segments")
        "process_wall_s": wall,
        # CPU time of LIGGGHTS's processes (all ranks, set-up included): on a shared machine
        # the loop time counts the time others had the core, the CPU time does not
        "process_cpu_s": cpu,
        "segments": costs,
        "dt_over_rayleigh_max": frac_r,
        "dt_over_hertz_max": frac_h,
        "atoms_end": atoms_end,
        "beads_outside_start": outside0,
        "beads_outside_end": outside,
        "max_wall_overlap_start_m": overlap0,
        "max_wall_overlap_end_m": overlap,
        "mesh_rotation_error_m": mesh_error,
        "warnings": sorted(
            {line.strip() for text in logs for line in text.splitlines() if "WARNING" in line}
        ),
        "inputs_sha256": settings["inputs_sha256"],
        "workdir": str(work),
        "loadavg_after": os.getloadavg(),
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "csv": out.name,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    write_csv(out, rows)
    tmp = side.with_name(side.name + ".part")
    tmp.write_text(json.dumps(info, indent=2) + "\n")
    os.replace(tmp, side)
    state["complete"] = True
    write_state(work, state)
    print(
        f"cost: {loop_s / simulated:.4g} s wall per simulated second at {args.ranks} rank(s) "
        f"(loop time {loop_s:.4g} s for {steps} steps = {simulated:g} s in {len(costs)} "
        f"segment(s); LIGGGHTS's CPU time {cpu:.4g} s, process wall {wall:.4g} s, set-up "
        f"included); dt/Rayleigh {frac_r:.3g}, dt/Hertz {frac_h:.3g}; {atoms_end} beads, none "
        f"outside, deepest wall overlap {1e6 * overlap:.3g} um"
    )
    for w in info["warnings"]:
        print(f"LIGGGHTS: {w}")
    print(f"wrote {out} ({len(rows)} rows) and {side.name}")
    return info


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        run(args)
    except DriverError as exc:
        print(f"dosta_liggghts: error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
