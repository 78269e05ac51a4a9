"""The per-particle fields are declared once (ParticleState::for_each_field, listed by
``_core.particle_fields()``): every declared field has its numpy view, is carried by the spatial
sort and by growth, and every field a run needs to continue (roles "state" and "evaluation") is
in :class:`tumbler.SimulationState`, in a written checkpoint (its own dataset, under the slot's
checksum) and back in the engine after ``from_state``, bitwise; so a field added to the
declaration and forgotten in any of these fails here. Nothing here names a field of roles state
or evaluation but the ones whose values are constrained (ids, materials, positions, radii,
masses): a field declared later is tested as it comes."""

from __future__ import annotations

import dataclasses
import shutil

import h5py
import numpy as np
import pytest

import tumbler
from tumbler import _core
from tumbler.io import format as fmt
from tumbler.io.hdf5 import CorruptDataError, TrajectoryWriter, load_checkpoint, read_checkpoint
from tumbler.simulation import STATE_FIELDS

FIELDS = _core.particle_fields()
STORED = [f for f in FIELDS if f["role"] in ("state", "evaluation")]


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
        assert isinstance(f["components"], int) and f["components"] >= 1
        assert f["role"] in ("state", "evaluation", "derived")
    # the Python side reads the same declaration (what states and checkpoints are made of)
    assert [(f.name, f.view, f.components, f.dtype) for f in STATE_FIELDS] == [
        (f["name"], f["view"], f["components"], f["dtype"]) for f in STORED
    ]


def shape_of(f, n: int) -> tuple:
    """A declared field's array for ``n`` particles: (n,) for one component, (n, components)
    for any other number."""
    return (n,) if f["components"] == 1 else (n, f["components"])


def test_every_field_has_its_view_of_the_declared_shape_and_type():
    sim = bed()
    for f in FIELDS:
        view = getattr(sim._engine, f["view"])
        shape = shape_of(f, sim.n_particles)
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
    for f in STORED:
        assert f["view"] in attributes, f"{f['name']} is not in SimulationState"
        value = getattr(state, f["view"])
        assert value.shape == shape_of(f, sim.n_particles) and value.dtype == f["dtype"], f["name"]
        np.testing.assert_array_equal(value, getattr(sim._engine, f["view"]))
        assert not np.shares_memory(value, getattr(sim._engine, f["view"]))  # a copy


def marked_state(sim: tumbler.Simulation) -> tumbler.SimulationState:
    """``sim.state()`` with every per-particle field it may hold set to values of its own (random,
    different in each field and row), so that a field dropped on the way reads back as the
    engine's default and differs. Constrained fields keep what makes them valid: positions,
    radii and masses their values, the ids a permutation, the materials ids of the table."""
    rng = np.random.default_rng(11)
    state = sim.state()
    n = sim.n_particles
    for f in STORED:
        shape = shape_of(f, n)
        if f["name"] in ("position", "radius", "mass"):
            continue
        if f["name"] == "id":
            value = rng.permutation(n).astype(f["dtype"])
        elif f["name"] == "material":
            value = rng.integers(0, 2, n).astype(f["dtype"])
        elif f["dtype"].kind == "f":
            value = rng.uniform(-1.0, 1.0, shape).astype(f["dtype"])
        else:
            value = rng.integers(-5, 6, shape).astype(f["dtype"])
        setattr(state, f["view"], value)
    return state


def test_a_state_comes_back_in_the_engine_bitwise_field_by_field():
    """from_state gives the engine every field of the state: each view equals the state's
    array bitwise (marked values, so that a field left at the engine's default fails)."""
    sim = bed()
    sim.step(5)
    state = marked_state(sim)
    again = tumbler.Simulation.from_state(state, sim.drum, sim.contact, seed=1,
                                          materials=sim.materials)  # fmt: skip
    for f in STORED:
        np.testing.assert_array_equal(getattr(again._engine, f["view"]), getattr(state, f["view"]),
                                      err_msg=f["name"])  # fmt: skip
        assert getattr(again._engine, f["view"]).dtype == f["dtype"], f["name"]
    # a field of the wrong shape is refused, naming it
    f = next(f for f in STORED if f["name"] not in ("position", "radius", "mass", "id"))
    bad = marked_state(sim)
    setattr(bad, f["view"], np.zeros((sim.n_particles + 1, *shape_of(f, 1)[1:])))
    with pytest.raises(ValueError, match=f"state.{f['view']} must have shape"):
        tumbler.Simulation.from_state(bad, sim.drum, sim.contact, materials=sim.materials)


def checkpoint_of(sim: tumbler.Simulation, path) -> None:
    """A run file of ``sim`` holding one checkpoint of its state as it is (no step taken)."""
    writer = TrajectoryWriter.create(path, sim, [], steps_per_sample=1, end_step=sim.step_count)
    writer.write_checkpoint(sim)
    writer.close("interrupted")


def test_a_checkpoint_holds_every_field_under_its_checksum(tmp_path):
    """A written checkpoint holds each field as its own dataset (declared name, shape, dtype),
    in id order; read back it gives the state bitwise, and load_checkpoint the engine; a bit
    flipped in any field's dataset fails the slot's checksum."""
    sim = bed()
    sim.step(5)
    marked = tumbler.Simulation.from_state(marked_state(sim), sim.drum, sim.contact, seed=1,
                                           materials=sim.materials)  # fmt: skip
    state = marked.state()
    path = tmp_path / "ck.h5"
    checkpoint_of(marked, path)
    n = sim.n_particles
    ids = state.ids
    with h5py.File(path, "r") as f:
        g = f[f"tumbler/checkpoint/slot{int(f['tumbler/checkpoint/active'][0])}"]
        for field in STATE_FIELDS:
            ds = g[fmt.checkpoint_name(field)]
            assert ds.shape == ((n,) if field.components == 1 else (n, field.components))
            assert ds.dtype == field.dtype, field.name
            expected = getattr(state, field.view)
            if field.name != "id":  # stored in id order (the ids: the engine's row order)
                expected = np.empty_like(expected)
                expected[ids] = getattr(state, field.view)
            np.testing.assert_array_equal(ds[()], expected, err_msg=field.name)
    back, options = read_checkpoint(path)
    for f in STORED:
        np.testing.assert_array_equal(getattr(back, f["view"]), getattr(state, f["view"]),
                                      err_msg=f["name"])  # fmt: skip
    restored = load_checkpoint(path)
    for f in STORED:
        np.testing.assert_array_equal(getattr(restored._engine, f["view"]),
                                      getattr(state, f["view"]), err_msg=f["name"])  # fmt: skip
    for field in STATE_FIELDS:  # every field's bytes are under the checksum
        bad = tmp_path / f"bad_{field.name}.h5"
        shutil.copy(path, bad)
        with h5py.File(bad, "r+") as f:
            slot = int(f["tumbler/checkpoint/active"][0])
            ds = f[f"tumbler/checkpoint/slot{slot}/{fmt.checkpoint_name(field)}"]
            raw = ds[()]
            raw.view(np.uint8).reshape(-1)[0] ^= 1  # one bit of the first value
            ds[...] = raw
        with pytest.raises(CorruptDataError, match="checksum"):
            read_checkpoint(bad)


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
