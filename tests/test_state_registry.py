"""The per-particle fields are declared once (ParticleState::for_each_field, listed by
``_core.particle_fields()``): every declared field has its numpy view, is carried by the spatial
sort and by growth, and every field a run needs to continue (roles "state" and "evaluation") is
in :class:`tumbler.SimulationState`, so a field added to the declaration and forgotten in any of
these fails here."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import tumbler
from tumbler import _core

FIELDS = _core.particle_fields()


def bed(sort_every: int = 0, n: int = 60) -> tumbler.Simulation:
    rng = np.random.default_rng(5)
    table = _core.MaterialTable.single(tumbler.ContactParams.paper().to_core())
    two = _core.MaterialTable(2, 1)
    for a in range(2):
        for b in range(a, 2):
            two.set_pair(a, b, table.pair(0, 0))
        two.set_wall(a, 0, table.wall(0, 0))
    sim = tumbler.Simulation(tumbler.Drum(0.03, 0.016, 60.0), sort_every=sort_every, seed=1,
                             materials=two)  # fmt: skip
    side = np.arange(4) - 1.5
    grid = np.stack(np.meshgrid(side, side, side, indexing="ij"), -1).reshape(-1, 3)[:n]
    # in a random order, so that the sort has rows to move
    x = rng.permutation(grid) * 2.4e-3 + rng.uniform(-1e-4, 1e-4, (len(grid), 3))
    k = np.arange(len(x))
    sim.add_particles(x, rng.uniform(0.9e-3, 1.1e-3, len(x)), species=k % 3,
                      density=rng.uniform(2e3, 3e3, len(x)),
                      velocities=rng.normal(0, 0.1, (len(x), 3)), material=k % 2)  # fmt: skip
    return sim


def test_the_declaration_is_complete_and_well_formed():
    names = [f["name"] for f in FIELDS]
    assert len(set(names)) == len(names)
    assert {"position", "velocity", "angular_velocity", "force", "torque", "radius", "mass",
            "species", "material", "image", "id"} <= set(names)  # fmt: skip
    for f in FIELDS:
        assert f["components"] in (1, 3)
        assert f["role"] in ("state", "evaluation", "derived")


def test_every_field_has_its_view_of_the_declared_shape_and_type():
    sim = bed()
    for f in FIELDS:
        view = getattr(sim._engine, f["view"])
        shape = (sim.n_particles, 3) if f["components"] == 3 else (sim.n_particles,)
        assert view.shape == shape, f["name"]
        assert view.dtype == f["dtype"], f["name"]
        assert not view.flags.writeable, f["name"]


def test_every_field_a_run_needs_is_in_the_simulation_state():
    """The fields of roles state and evaluation are SimulationState's attributes (by their
    view's name), and state() fills each with the engine's array."""
    sim = bed()
    sim.step(5)
    state = sim.state()
    attributes = {f.name for f in dataclasses.fields(tumbler.SimulationState)}
    for f in FIELDS:
        if f["role"] == "derived":
            continue
        assert f["view"] in attributes, f"{f['name']} is not in SimulationState"
        np.testing.assert_array_equal(getattr(state, f["view"]), getattr(sim._engine, f["view"]))


@pytest.mark.parametrize("sort_every", [0, 7])
def test_the_sort_and_growth_carry_every_field(sort_every):
    """After spatial sorts (every 7 steps) and a second add_particles, each particle's fixed
    fields (by id) are those it was added with, and its derived ones match its mass and
    radius: a field the sort or growth forgot would be left in the old row order or lost."""
    sim = bed(sort_every)
    before = {f["view"]: np.array(getattr(sim._engine, f["view"])) for f in FIELDS}
    sim.step(50)
    sim.add_particles([[0.0, -0.012, 0.0]], [1e-3], species=7, density=2600.0, material=1)
    e = sim._engine
    ids = np.array(e.ids)
    order = np.argsort(ids)
    n0 = len(before["ids"])
    for view in ("radii", "masses", "species", "material", "inv_masses", "inv_inertias"):
        np.testing.assert_array_equal(np.array(getattr(e, view))[order][:n0], before[view], view)
    assert e.species[order][-1] == 7 and e.material[order][-1] == 1
    np.testing.assert_allclose(np.array(e.inv_masses), 1 / np.array(e.masses), rtol=1e-15)
    inertia = 0.4 * np.array(e.masses) * np.array(e.radii) ** 2
    np.testing.assert_allclose(np.array(e.inv_inertias), 1 / inertia, rtol=1e-14)
    if sort_every:
        assert not np.array_equal(ids[:n0], np.arange(n0))  # the rows did move
