"""Blow-up reports (tumbler.SimulationError): which failure, which step, which particle, and by
how much, each against the exact expectation of a state built to fail in one known way."""

from __future__ import annotations

import re

import numpy as np
import pytest

import tumbler

R = 1.0e-3
R_D = 0.035

# The state after a blow-up is that at the end of the failed step when the call was to do that
# one step. Within a longer call the step loop has already begun the next step (its half kick
# and drift are fused with the failed step's end, see ARCHITECTURE.md): step_count and time name
# the failed step, but positions and velocities are half a step further. The tests below read
# the state only after step(1) calls.


def reported_percent(message: str) -> float:
    return float(re.search(r"by ([0-9.]+|inf) %", message).group(1))


def test_non_finite_position_is_reported_first(make_sim):
    """A position that overflows to inf in a drift: "non-finite position", not "left the
    drum" (which is also true): the report the engine checks first."""
    params = tumbler.ContactParams.paper()
    params.k_n = 1e-20  # dt = t_c / 25 = 2.9e6 s: 1e303 m/s overflows in one drift
    sim = make_sim(contact=params)
    sim.add_particles([[0, 0, 0], [0.01, 0, 0]], [R, R], velocities=[[0, 0, 0], [1e303, 0, 0]])
    assert np.isinf(1e303 * sim.dt)
    message = r"step 1 \(t = .*\): particle 1 has a non-finite position"
    with pytest.raises(tumbler.SimulationError, match=message):
        sim.step(1)
    assert sim.step_count == 1 and np.isinf(sim.positions[1, 0])


def test_non_finite_position_along_the_periodic_axis_in_one_step_calls(make_sim):
    """z = inf on a periodic axis: no wall and no pair sees it, only the drift's check. A run of
    step(1) calls once never reported it (the first drift of a call went unchecked)."""
    params = tumbler.ContactParams.paper()
    params.k_n = 1e-20
    sim = make_sim(contact=params)
    sim.add_particles([[0, 0, 0], [0.01, 0, 0]], [R, R], velocities=[[0, 0, 0], [0, 0, 1e303]])
    with pytest.raises(tumbler.SimulationError, match=r"step 1 .*particle 1 has a non-finite"):
        for _ in range(3):
            sim.step(1)
    assert sim.step_count == 1


@pytest.mark.parametrize(
    ("wall", "sign", "name"),
    [
        ("cylinder", 1.0, "the cylinder wall"),
        ("end", -1.0, r"an end wall \(z = -L/2\)"),
        ("end", 1.0, r"an end wall \(z = \+L/2\)"),
    ],
)
def test_wall_overlap_is_reported_with_its_size(make_sim, wall, sign, name):
    """A sphere driven into the cylinder (or either end wall) by 0.5 R (0.4 R) in one step, its
    centre still inside: reported as an overlap with that wall, named, by exactly that fraction
    (printed to 1e-6 %); not as having left the drum."""
    end_walls = wall == "end"
    sim = (
        make_sim()
        if not end_walls
        else tumbler.Simulation(tumbler.Drum(0.07, 0.025, end_walls=True), gravity=(0, 0, 0))
    )
    axis, depth = (2, 0.4) if end_walls else (0, 0.5)
    edge = 0.0125 if end_walls else R_D
    x = np.zeros(3)
    x[axis] = sign * (edge - R - 1e-9)
    sim.add_particles([x], [R])
    v = np.zeros((1, 3))
    v[0, axis] = sign * (depth * R + 1e-9) / sim.dt
    sim.set_velocities(v)
    with pytest.raises(
        tumbler.SimulationError, match=f"step 1 .*particle 0 overlaps {name} by"
    ) as err:
        sim.step(2)
    assert reported_percent(str(err.value)) == pytest.approx(100 * depth, abs=2e-6)


def test_coincident_centres_are_an_infinite_overlap(make_sim):
    """Two spheres whose centres meet exactly (no normal exists): an infinite overlap of the
    pair, reported as such (not a NaN force that would surface later as a non-finite
    position)."""
    dt, a = 2.0**-20, 2.0**-10  # exact: -a + (a / dt) dt == 0
    sim = make_sim(dt=dt)
    sim.add_particles(
        [[-a, 0, 0], [a, 0, 0]], [0.9e-3, 0.9e-3], velocities=[[a / dt, 0, 0], [-a / dt, 0, 0]]
    )
    with pytest.raises(
        tumbler.SimulationError, match=r"step 1 .*particle 0 overlaps particle 1 by inf %"
    ):
        sim.step(1)
    assert np.array_equal(sim.positions[0], sim.positions[1])


def two_crashes(threads: int, first: float, second: float):
    """32 spheres; pair (0, 1) at x = -20 mm and pair (30, 31) at x = +20 mm collide within
    one step to overlaps of ``first`` and ``second`` x R. With 2 workers the two pairs belong
    to different workers (ranges of 16 particles), whose reports the engine merges."""
    sim = tumbler.Simulation(
        tumbler.Drum(0.07, 0.025), gravity=(0, 0, 0), threads=threads, adaptive_threads=False
    )
    probe = tumbler.Simulation(tumbler.Drum(0.07, 0.025), gravity=(0, 0, 0))
    probe.add_particles([[0, 0, 0]], [R])
    dt = probe.dt
    gap = 1.0e-4
    x, v = [], []
    for centre, overlap in ((-0.02, first), (None, None), (0.02, second)):
        if centre is None:  # 28 spectators on a grid, 3 mm apart
            for k in range(28):
                x.append([-0.006 + 3e-3 * (k % 7), -0.006 + 3e-3 * (k // 7), 0.0])
                v.append([0.0, 0.0, 0.0])
            continue
        speed = (gap + 0.5 * overlap * R) / dt
        x += [[centre - R - gap, 0.0, 0.0], [centre + R + gap, 0.0, 0.0]]
        v += [[speed, 0.0, 0.0], [-speed, 0.0, 0.0]]
    sim.add_particles(x, np.full(32, R), velocities=v)
    sim.dt = dt
    return sim


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("first, second", [(0.3, 0.4), (0.4, 0.3)])
def test_reports_of_several_workers_name_the_worst_overlap(threads, first, second):
    """Two pairs blow up in the same step, in two workers' ranges: the report names the larger
    overlap whichever worker found it, with 1 or 2 threads. A merge that kept the first
    worker's report fails (0.3, 0.4), one that kept the last fails (0.4, 0.3)."""
    sim = two_crashes(threads, first, second)
    pair = (
        "particle 0 overlaps particle 1" if first > second else "particle 30 overlaps particle 31"
    )
    with pytest.raises(tumbler.SimulationError, match=f"step 1 .*{pair}") as err:
        sim.step(2)
    assert reported_percent(str(err.value)) == pytest.approx(100 * max(first, second), abs=1e-4)
    if threads == 2:  # the two pairs were in different workers' ranges
        ranges = [(w["first"], w["last"]) for w in sim._engine.worker_busy()]
        assert len(ranges) == 2
        assert ranges[0][0] == 0 and 1 < ranges[0][1] and ranges[1][0] <= 30 and ranges[1][1] == 32


@pytest.mark.parametrize("threads", [1, 2])
def test_particles_leaving_in_several_workers_name_the_first(threads):
    """Particles 3 and 29 (in different workers' ranges with 2 threads) both leave the drum in
    step 1: the report names particle 3 (the first worker's), with 1 or 2 threads."""
    sim = two_crashes(threads, 0.0, 0.0)
    v = np.array(sim.velocities)
    v[3] = [0.0, 1e3 / sim.dt, 0.0]  # 1 km in one step
    v[29] = [0.0, -1e3 / sim.dt, 0.0]
    sim.set_velocities(v)
    with pytest.raises(tumbler.SimulationError, match=r"step 1 .*particle 3 left the drum"):
        sim.step(2)


def test_a_longer_call_stops_at_the_failed_step():
    """Within step(5) the run stops in step 1: step_count, time and the message name it."""
    sim = two_crashes(1, 0.4, 0.3)
    with pytest.raises(tumbler.SimulationError, match=r"blew up at step 1 \(t = "):
        sim.step(5)
    assert sim.step_count == 1 and sim.time == sim.dt
