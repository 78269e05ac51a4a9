"""The rolling-resistance cap at the walls (paper appendix; docs/model.md, "Rolling
resistance"): within one step the torque may stop a bead's rolling but never reverse it, so the
torque is at most I w / dt. Without the cap the torque r0 F_n overshoots once the spin is below
r0 F_n dt / I and the bead rocks back and forth by about that much every step, a motion the
samples every 100 steps of test_wall_friction.py do not see. Here a bead rolls to rest on the
cylinder and on an end wall, its spin read at every step."""

from __future__ import annotations

import numpy as np
import pytest

import tumbler
from theory import sphere_mass

G = 9.81
R = 1.0e-3
R0 = 1.0e-4  # rolling-resistance length [m]
V0 = 0.005  # initial rolling speed [m/s]: at rest after (7/5) R V0 / (r0 g) = 7.1 ms


def rolling_bead(wall: str, rolling_law: str) -> tuple[tumbler.Simulation, int]:
    """A bead rolling without slip on the bottom of the resting cylinder (along z) or on the
    lower end wall of a drum with its axis vertical (along x), at the static overlap; returns
    the Simulation and the component of the spin that is the rolling one."""
    params = tumbler.ContactParams.paper()
    params.rolling_r0 = R0
    params.rolling_law = rolling_law
    sag = sphere_mass(R) * G / params.k_n  # start at the static overlap: no bounce
    if wall == "cylinder":
        drum = tumbler.Drum(0.07, 0.025, 0.0)
        sim = tumbler.Simulation(drum, contact=params, gravity=(0, -G, 0))
        # w x (-R y^) = -v: no slip for v = V0 z^, w = (V0 / R) x^.
        sim.add_particles(
            [[0.0, -(0.035 - R + sag), 0.0]],
            [R],
            velocities=[[0, 0, V0]],
            angular_velocities=[[V0 / R, 0, 0]],
        )
        return sim, 0
    drum = tumbler.Drum(0.07, 0.025, 0.0, end_walls=True)
    sim = tumbler.Simulation(drum, contact=params, gravity=(0, 0, -G))
    # w x (-R z^) = -v: no slip for v = V0 x^, w = (V0 / R) y^.
    sim.add_particles(
        [[0.0, 0.0, -(0.0125 - R + sag)]],
        [R],
        velocities=[[V0, 0, 0]],
        angular_velocities=[[0, V0 / R, 0]],
    )
    return sim, 1


@pytest.mark.parametrize("rolling_law", ["relative", "own_spin"])
@pytest.mark.parametrize("wall", ["cylinder", "end_wall"])
def test_rolling_bead_stops_at_the_wall_without_reversing(wall, rolling_law):
    """Step by step until well past the predicted stop: the spin falls to 0 at the predicted
    time (1 %) and never turns negative by more than 5 % of r0 F_n dt / I (the change of spin
    the uncapped torque makes in one step); from 10 % past the stop on it stays within 1 % of
    that. Measured with the cap: -1.9 % at the moment of stopping, below 0.4 % afterwards.
    Rejects a torque r0 F_n not capped at the wall (it rocks the bead by about r0 F_n dt / I
    every step), even with the pairs' cap intact, for both rolling laws."""
    sim, axis = rolling_bead(wall, rolling_law)
    inertia = 0.4 * sphere_mass(R) * R**2
    per_step = R0 * sphere_mass(R) * G * sim.dt / inertia  # [rad/s]
    t_stop = V0 / ((5 / 7) * R0 * G / R)
    steps = int(1.3 * t_stop / sim.dt)
    spin = np.empty(steps)
    for k in range(steps):
        sim.step(1)
        spin[k] = sim.angular_velocities[0, axis]
    stopped = int(np.argmax(spin <= 0.05 * per_step))
    assert stopped > 0
    assert stopped * sim.dt == pytest.approx(t_stop, rel=0.01)
    assert spin[stopped // 2] == pytest.approx(V0 / R / 2, rel=0.01)  # decelerating uniformly
    assert spin.min() > -0.05 * per_step  # never reversed
    assert np.abs(spin[int(1.1 * t_stop / sim.dt) :]).max() < 0.01 * per_step  # and at rest
