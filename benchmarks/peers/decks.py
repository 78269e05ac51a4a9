"""Input decks for the peer codes (LAMMPS, LIGGGHTS), written from the same bed and parameters
as the tumbler benchmark, and readers for what they print and dump.

Units: SI (LAMMPS/LIGGGHTS ``units si``). Species labels: tumbler SMALL = 0 / LARGE = 1 become
atom types 1 / 2; LIGGGHTS's wall material is type 3.

Contact parameters (see README.md for what differs):
- normal: linear spring k_n, damping gamma_n = 2 zeta sqrt(k_n m_eff) per pair, zeta from the
  restitution of tumbler's clamped law (``tumbler.contact.damping_ratio``); the normal force is
  not allowed to pull (LAMMPS ``limit_damping``, LIGGGHTS ``limitForce on``).
- particle-particle tangential: viscous Coulomb without history, gamma_s = gamma_n, mu = 0.19.
- particle-wall tangential: spring with history, k_s = 2/7 k_n, no tangential damping,
  mu_w = 0.6.
- no rolling resistance in the peers.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from tumbler.contact import damping_ratio


# ----------------------------------------------------------------------------- parameters
def tsuji_alpha(cor: float) -> float:
    """The damping prefactor alpha(e) of LAMMPS's ``damping tsuji`` (eta = alpha sqrt(m k))."""
    e = cor
    return (
        1.2728
        - 4.2783 * e
        + 11.087 * e**2
        - 22.348 * e**3
        + 27.467 * e**4
        - 18.022 * e**5
        + 4.8218 * e**6
    )


def tsuji_cor_for(alpha: float) -> float:
    """The 'restitution' to give LAMMPS's tsuji damping so that eta = alpha sqrt(m_eff k_n).

    Tsuji's fit was made for Hertzian contacts; we use it only as a way to pass a per-pair
    gamma proportional to sqrt(m_eff), which is exactly tumbler's rule for the linear law."""
    return brentq(lambda e: tsuji_alpha(e) - alpha, 1e-3, 1.0, xtol=1e-14)


def mass(radius: float, density: float) -> float:
    return density * 4.0 / 3.0 * math.pi * radius**3


def damping(k_n: float, m_eff: float, e: float) -> float:
    """gamma_n [kg/s] of tumbler's rule for restitution e."""
    return 2.0 * damping_ratio(e) * math.sqrt(k_n * m_eff)


# ----------------------------------------------------------------------------- data file
def write_data(
    path: Path,
    positions: np.ndarray,
    radii: np.ndarray,
    species: np.ndarray,
    density: np.ndarray,
    velocities: np.ndarray,
    angular_velocities: np.ndarray,
    drum_radius: float,
    length: float,
    n_types: int = 2,
) -> None:
    """A LAMMPS/LIGGGHTS data file (atom_style sphere / granular) of the bed."""
    n = len(radii)
    box = drum_radius * 1.02
    lines = [
        "tumbler bed (SI units)",
        "",
        f"{n} atoms",
        f"{n_types} atom types",
        "",
        f"{-box:.10g} {box:.10g} xlo xhi",
        f"{-box:.10g} {box:.10g} ylo yhi",
        f"{-0.5 * length:.10g} {0.5 * length:.10g} zlo zhi",
        "",
        "Atoms",
        "",
    ]
    z = positions[:, 2] - length * np.floor(positions[:, 2] / length + 0.5)
    for i in range(n):
        lines.append(
            f"{i + 1} {int(species[i]) + 1} {2 * radii[i]:.12g} {density[i]:.12g} "
            f"{positions[i, 0]:.15g} {positions[i, 1]:.15g} {z[i]:.15g}"
        )
    lines += ["", "Velocities", ""]
    for i in range(n):
        v, w = velocities[i], angular_velocities[i]
        lines.append(
            f"{i + 1} {v[0]:.15g} {v[1]:.15g} {v[2]:.15g} {w[0]:.15g} {w[1]:.15g} {w[2]:.15g}"
        )
    path.write_text("\n".join(lines) + "\n")


def write_cylinder_stl(path: Path, radius: float, length: float, segments: int = 90) -> None:
    """An ASCII STL of the drum's side wall: ``segments`` flat strips (2 triangles each), normals
    pointing inwards, z from -L/2 to L/2. The strips' midlines lie on the true cylinder and their
    edges outside it (by ``radius`` (1/cos(pi/segments) - 1), 21 um for the paper's drum), so
    that the mesh cuts nowhere into a bed prepared against the true cylinder: a mesh inside it
    by a few um would compress the wall's beads by a hundred times their equilibrium overlap
    and blow the bed apart at the first step."""
    half = math.pi / segments
    r_v = radius / math.cos(half)
    out = ["solid drum"]
    z0, z1 = -0.5 * length, 0.5 * length
    for k in range(segments):
        a0, a1 = 2 * k * half, 2 * (k + 1) * half
        p0 = (r_v * math.cos(a0), r_v * math.sin(a0))
        p1 = (r_v * math.cos(a1), r_v * math.sin(a1))
        mid = a0 + half
        nrm = (-math.cos(mid), -math.sin(mid), 0.0)
        for tri in (
            ((*p0, z0), (*p1, z0), (*p1, z1)),
            ((*p0, z0), (*p1, z1), (*p0, z1)),
        ):
            out.append(f"  facet normal {nrm[0]:.9e} {nrm[1]:.9e} {nrm[2]:.9e}")
            out.append("    outer loop")
            for p in tri:
                out.append(f"      vertex {p[0]:.12e} {p[1]:.12e} {p[2]:.12e}")
            out.append("    endloop")
            out.append("  endfacet")
    out.append("endsolid drum")
    path.write_text("\n".join(out) + "\n")


# ----------------------------------------------------------------------------- decks
def lammps_deck(
    data_file: str,
    k_n: float,
    dt: float,
    omega: float,
    drum_radius: float,
    r_small: float,
    r_large: float,
    density: float,
    e_pp: float,
    e_pw: float,
    mu: float,
    mu_w: float,
    runs: list[int],
    processors: tuple[int, int, int] = (1, 1, 1),
    skin: float = 3e-4,
    dump: tuple[str, int] | None = None,
    thermo: int = 10000,
) -> str:
    """LAMMPS GRANULAR deck: pair_style granular hooke + linear_nohistory between beads, a
    rotating cylinder region with fix wall/gran/region (hooke + linear_history) as the drum."""
    zeta_pp, zeta_pw = damping_ratio(e_pp), damping_ratio(e_pw)
    cor_pp = tsuji_cor_for(2.0 * zeta_pp)
    cor_pw = tsuji_cor_for(2.0 * zeta_pw)
    k_t = 2.0 / 7.0 * k_n
    px, py, pz = processors
    lines = [
        "# tumbler benchmark: the paper's drum in LAMMPS (written by benchmarks/peers/decks.py)",
        "units si",
        "atom_style sphere",
        "atom_modify map array",
        "boundary f f p",
        "comm_modify vel yes",
        f"processors {px} {py} {pz}",
        f"read_data {data_file}",
        f"neighbor {skin} bin",
        "neigh_modify delay 0 every 1 check yes",
        "pair_style granular",
        # gamma_n = alpha(cor) sqrt(m_eff k_n) = 2 zeta sqrt(m_eff k_n): tumbler's per-pair rule
        f"pair_coeff * * hooke {k_n:.10g} {cor_pp:.12g} tangential linear_nohistory 1.0 {mu} "
        "damping tsuji limit_damping",
        f"timestep {dt:.10g}",
        f"variable theta equal {omega:.12g}*time",
        f"region drum cylinder z 0 0 {drum_radius:.10g} -1 1 side in units box open 1 open 2 "
        "rotate v_theta 0 0 0 0 0 1",
        f"fix wall all wall/gran/region granular hooke {k_n:.10g} {cor_pw:.12g} "
        f"tangential linear_history {k_t:.10g} 0.0 {mu_w} damping tsuji limit_damping "
        "region drum",
        "fix grav all gravity 9.81 vector 0 -1 0",
        "fix integrate all nve/sphere",
        "thermo_style custom step atoms ke",
        f"thermo {thermo}",
    ]
    if dump is not None:
        name, every = dump
        lines += [
            f"dump frames all custom {every} {name} id type radius x y z vx vy vz",
            "dump_modify frames sort id format float %.9g",
        ]
    for n in runs:
        lines.append(f"run {n}")
    return "\n".join(lines) + "\n"


def liggghts_deck(
    data_file: str,
    stl_file: str,
    k_n: float,
    dt: float,
    omega: float,
    r_small: float,
    r_large: float,
    density: float,
    e_pp: float,
    e_pw: float,
    mu: float,
    mu_w: float,
    runs: list[int],
    processors: tuple[int, int, int] = (1, 1, 1),
    skin: float = 3e-4,
    thermo: int = 10000,
) -> str:
    """LIGGGHTS deck: hooke/stiffness (absolute damping) + no_history between beads; a static STL
    cylinder with an imposed surface angular velocity as the drum (hooke/stiffness + history)."""
    m = [mass(r_small, density), mass(r_large, density)]
    zeta_pp, zeta_pw = damping_ratio(e_pp), damping_ratio(e_pw)
    gn = np.zeros((3, 3))
    for i in range(2):
        for j in range(2):
            gn[i, j] = 2.0 * zeta_pp * math.sqrt(k_n * m[i] * m[j] / (m[i] + m[j]))
        gn[i, 2] = gn[2, i] = 2.0 * zeta_pw * math.sqrt(k_n * m[i])
    gt = gn.copy()
    gt[:, 2] = gt[2, :] = 0.0  # wall: static spring, no tangential damping
    kt = np.full((3, 3), 0.0)
    kt[:, 2] = kt[2, :] = 2.0 / 7.0 * k_n  # only the wall's history model uses k_t
    mus = np.full((3, 3), mu)
    mus[:, 2] = mus[2, :] = mu_w

    def mat(a: np.ndarray) -> str:
        return " ".join(f"{x:.12g}" for x in a.reshape(-1))

    px, py, pz = processors
    lines = [
        "# tumbler benchmark: the paper's drum in LIGGGHTS (written by benchmarks/peers/decks.py)",
        "atom_style granular",
        "atom_modify map array",
        "boundary f f p",
        "newton off",
        "communicate single vel yes",
        "units si",
        f"processors {px} {py} {pz}",
        f"read_data {data_file}",
        f"neighbor {skin} bin",
        "neigh_modify delay 0",
        f"fix m1 all property/global kn peratomtypepair 3 {mat(np.full((3, 3), k_n))}",
        f"fix m2 all property/global kt peratomtypepair 3 {mat(kt)}",
        f"fix m3 all property/global gamman_abs peratomtypepair 3 {mat(gn)}",
        f"fix m4 all property/global gammat_abs peratomtypepair 3 {mat(gt)}",
        f"fix m5 all property/global coefficientFriction peratomtypepair 3 {mat(mus)}",
        "pair_style gran model hooke/stiffness tangential no_history limitForce on "
        "absolute_damping on",
        "pair_coeff * *",
        f"timestep {dt:.10g}",
        "fix grav all gravity 9.81 vector 0.0 -1.0 0.0",
        f"fix drum all mesh/surface file {stl_file} type 3 surface_ang_vel origin 0. 0. 0. "
        f"axis 0. 0. 1. omega {omega:.12g}",
        "fix walls all wall/gran model hooke/stiffness tangential history mesh n_meshes 1 "
        "meshes drum limitForce on absolute_damping on",
        "fix integrate all nve/sphere",
        "thermo_style custom step atoms ke",
        f"thermo {thermo}",
        "thermo_modify lost ignore norm no",
    ]
    for n in runs:
        lines.append(f"run {n}")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- output
_LOOP = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")


def loop_times(log: str) -> list[tuple[float, int, int, int]]:
    """(seconds, procs, steps, atoms) of every ``run`` in a LAMMPS/LIGGGHTS log."""
    return [(float(a), int(b), int(c), int(d)) for a, b, c, d in _LOOP.findall(log)]


def read_dump(path: Path) -> list[dict]:
    """Frames of a LAMMPS ``dump custom ... id type radius x y z vx vy vz`` text file."""
    frames = []
    with open(path) as f:
        lines = f.read().splitlines()
    k = 0
    while k < len(lines):
        if lines[k].startswith("ITEM: TIMESTEP"):
            step = int(lines[k + 1])
            n = int(lines[k + 3])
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
                    "v": np.column_stack([col["vx"], col["vy"], col["vz"]])[order],
                }
            )
            k += 9 + n
        else:
            k += 1
    return frames
