"""Time-step accuracy of the contact integration: head-on collisions of two 1 mm glass beads at
0.5 m/s, over a range of contact onsets (the gap is varied so the contact starts at different
phases of the step), for dt = t_c / K.

Prints, for each K: the relative kinetic-energy change per collision with e = 1 (max and mean),
and the measured restitution for e_pp = 0.831 (min and max).

    python benchmarks/integrator_accuracy.py [--fractions 25,50,100,200] [--onsets 7]
"""

from __future__ import annotations

import argparse

import numpy as np

import tumbler


def collide(e: float, fraction: int, gap: float) -> tuple[float, float]:
    params = tumbler.ContactParams.paper()
    params.mu = params.mu_wall = params.rolling_r0 = 0.0
    params.e_pp = e
    sim = tumbler.Simulation(tumbler.Drum(0.07, 0.025), contact=params, gravity=(0, 0, 0))
    r, v = 1.0e-3, 0.5
    sim.add_particles(
        [[-r - gap / 2, 0, 0], [r + gap / 2, 0, 0]], [r, r], velocities=[[v, 0, 0], [-v, 0, 0]]
    )
    sim.dt = sim.contact_time() / fraction
    sim.run(2 * gap / v + 1e-4)
    ke0 = sim.masses.sum() * 0.5 * v * v
    return sim.kinetic_energy() / ke0 - 1.0, (sim.velocities[1, 0] - sim.velocities[0, 0]) / (2 * v)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fractions", default="25,50,100,200")
    parser.add_argument("--onsets", type=int, default=7)
    args = parser.parse_args()
    gaps = np.linspace(0.1e-3, 0.2e-3, args.onsets)
    print(f"{'dt':>10} {'|dE/E| max':>12} {'dE/E mean':>12} {'e min':>8} {'e max':>8}")
    for k in (int(f) for f in args.fractions.split(",")):
        energy = np.array([collide(1.0, k, g)[0] for g in gaps])
        rest = np.array([collide(0.831, k, g)[1] for g in gaps])
        print(
            f"{'t_c/' + str(k):>10} {np.abs(energy).max():12.2e} {energy.mean():12.2e} "
            f"{rest.min():8.4f} {rest.max():8.4f}"
        )


if __name__ == "__main__":
    main()
