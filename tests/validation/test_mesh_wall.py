"""The mesh wall (cpp/boundary/triangle_mesh.h, mesh_wall.h) against the analytic walls and
against geometry worked out by hand: a bead on a triangulated plane moves as on the flat end
wall (to round-off, across triangle edges and vertices, its static-friction spring kept); a
sphere touching the union of triangles feels one contact per face, edge or vertex it touches
(one on a coplanar edge or vertex, one on a convex edge or corner, two in a concave corner);
a faceted cylinder approaches the analytic one as 1/n^2; the mesh turns with the drum.
Units: SI."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tumbler
from tumbler import _core

R_BEAD = 0.001  # [m]
DENSITY = 2500.0  # [kg/m^3]


def square_grid(z: float, half: float = 0.03, n: int = 30) -> np.ndarray:
    """A horizontal square [-half, half]^2 at height z, n x n cells of two triangles each,
    normals +z: (2 n^2, 3, 3) [m]."""
    xs = np.linspace(-half, half, n + 1)
    tris = []
    for i in range(n):
        for j in range(n):
            a, b = (xs[i], xs[j], z), (xs[i + 1], xs[j], z)
            c, d = (xs[i + 1], xs[j + 1], z), (xs[i], xs[j + 1], z)
            tris += [(a, b, c), (a, c, d)]
    return np.array(tris)


def box(lower, upper) -> np.ndarray:
    """The 12 triangles of an axis-aligned box (outward normals)."""
    (x0, y0, z0), (x1, y1, z1) = lower, upper
    v = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]])  # fmt: skip
    faces = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (2, 3, 7, 6), (1, 2, 6, 5), (0, 4, 7, 3)]
    return np.array([[v[a], v[b], v[c]] for a, b, c, d in faces for a, b, c in
                     ((a, b, c), (a, c, d))])  # fmt: skip


def faceted_cylinder(radius: float, length: float, n: int) -> np.ndarray:
    """The inside of an n-sided prism whose facets' centres lie at `radius` from the z axis,
    from z = -length/2 to length/2 (no ends)."""
    corner = radius / math.cos(math.pi / n)  # the vertices lie on the circumscribed circle
    phi = 2 * math.pi * (np.arange(n) + 0.5) / n
    p = corner * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    tris = []
    for k in range(n):
        a, b = p[k], p[(k + 1) % n]
        lo, hi = -length / 2, length / 2
        tris += [((*a, lo), (*b, lo), (*b, hi)), ((*a, lo), (*b, hi), (*a, hi))]
    return np.array(tris)


def engine(length: float, *, omega: float = 0.0, end_walls: bool = True, law: str = "linear",
           gravity=(0.0, 0.0, -9.81), radius: float = 0.05) -> _core.Engine:  # fmt: skip
    contact = (tumbler.ContactParams.paper() if law == "linear"
               else tumbler.ContactParams.hertz_mindlin())  # fmt: skip
    return _core.Engine(radius=radius, length=length, omega=omega, end_walls=end_walls,
                        contact=contact.to_core(), gravity=gravity, skin=-1.0, dt_fraction=0.02,
                        max_overlap_fraction=0.2, threads=1, sort_every=0,
                        adaptive_threads=False)  # fmt: skip


def add_bead(e: _core.Engine, x, v=(0.0, 0.0, 0.0), w=(0.0, 0.0, 0.0), r: float = R_BEAD):
    e.add_particles(np.array([x], float), np.array([r]), np.array([0], np.int32),
                    np.array([DENSITY]), np.array([v], float), np.array([w], float))  # fmt: skip


def contacts_at(mesh: np.ndarray, x, r: float = R_BEAD, length: float = 0.06) -> list[dict]:
    e = engine(length, gravity=(0.0, 0.0, 0.0), radius=0.1)
    e.set_mesh(mesh)
    add_bead(e, x, r=r)
    return e.mesh_contacts(0)


# Sliding and spinning across edges and diagonals; rolling without slip along a grid line,
# through its vertices (y = 0.002 m is a line of the 2 mm grid), on a still drum.
PATHS = {
    "sliding": dict(x0=(0.0013, -0.0021), v=(0.15, 0.07, 0.0), w=(0.0, 0.0, 30.0), omega=1.0),
    "rolling-through-vertices": dict(
        x0=(0.0013, 0.002), v=(0.12, 0.0, 0.0), w=(0.0, 0.12 / R_BEAD, 0.0), omega=0.0
    ),
}


@pytest.mark.parametrize("squares", [30, 120], ids=["2mm-squares", "0.5mm-squares"])
@pytest.mark.parametrize("path", sorted(PATHS))
@pytest.mark.parametrize("law", ["linear", "hertz_mindlin"])
def test_a_bead_on_a_triangulated_plane_moves_as_on_the_flat_end_wall(law, path, squares):
    # The same bead on the end wall z = -L/2 and on a triangulated plane at the same height in
    # a longer drum (its own end wall out of reach). The two paths agree to round-off while the
    # bead crosses triangle edges and vertices, and the mesh contact's spring is the end wall's.
    # With 2 mm squares the triangles near the bead fit its near list (MeshBeadCache), renewed
    # as it moves on; with 0.5 mm squares some 40 lie within its reach and it uses the grid.
    length = 0.04
    p = PATHS[path]
    flat = engine(length, omega=p["omega"], law=law)
    meshed = engine(length + 0.02, omega=p["omega"], law=law)
    meshed.set_mesh(square_grid(-length / 2, n=squares))
    x0 = (*p["x0"], -length / 2 + R_BEAD - 2e-9)
    for e in (flat, meshed):
        add_bead(e, x0, v=p["v"], w=p["w"])
        e.set_dt(flat.dt)
    triangles = set()
    for _ in range(60):
        flat.step(2500)
        meshed.step(2500)
        (contact,) = meshed.mesh_contacts(0)
        triangles.add(contact["triangle"])
        assert np.abs(flat.positions - meshed.positions).max() < 1e-15
        assert np.abs(flat.velocities - meshed.velocities).max() < 1e-12
        assert np.abs(flat.angular_velocities - meshed.angular_velocities).max() < 1e-9
        spring = flat.end_wall_springs[0][0]
        assert np.abs(spring - meshed.mesh_springs[0, :3]).max() <= 1e-9 * np.abs(spring).max()
    assert len(triangles) >= 4  # it crossed edges (and diagonals) of the triangulation
    assert np.abs(flat.positions[0, :2] - x0[:2]).max() > 0.005
    if path == "rolling-through-vertices":  # it rolls on (slowed by rolling resistance)
        assert 0.08 < meshed.velocities[0, 0] < 0.12
    assert meshed.mesh_contacts_dropped == 0


@pytest.mark.parametrize(
    "where",
    [
        (0.001, 0.0013),
        (0.002, 0.0013),
        (0.002, 0.002),
        (0.0020000001, 0.0013),
        (0.0019999999, 0.002),
        (0.0015, 0.0015),
        (0.0, 0.0),
    ],  # fmt: skip
    ids=["face", "edge", "vertex", "past-edge", "near-vertex", "diagonal", "centre-vertex"],
)
def test_one_contact_on_a_flat_triangulation_wherever_the_bead_is(where):
    # Over a face, an edge, a vertex (six triangles meet there) or a diagonal of a flat grid of
    # 1 mm squares: exactly one contact, normal +z, depth r - h, as on a plane.
    h = 0.0007
    (c,) = contacts_at(square_grid(0.0, half=0.01, n=20), (where[0], where[1], h))
    assert c["depth"] == pytest.approx(R_BEAD - h, rel=1e-9)
    assert c["normal"] == pytest.approx((0.0, 0.0, 1.0), abs=1e-12)
    assert c["point"] == pytest.approx((where[0], where[1], 0.0), abs=1e-12)


def test_convex_edge_and_corner_give_one_contact_each():
    cube = box((-0.005, -0.005, -0.005), (0.005, 0.005, 0.005))
    s = 0.0007 / math.sqrt(2)  # the centre 0.7 mm from the edge x = y = 0.005, on its bisector
    (c,) = contacts_at(cube, (0.005 + s, 0.005 + s, 0.001))
    assert c["feature"] == "edge"
    assert c["depth"] == pytest.approx(R_BEAD - 0.0007, rel=1e-9)
    assert c["normal"] == pytest.approx((1 / math.sqrt(2), 1 / math.sqrt(2), 0.0), abs=1e-12)
    d = 0.0006 / math.sqrt(3)  # 0.6 mm from the corner, on its diagonal
    (c,) = contacts_at(cube, (0.005 + d, 0.005 + d, 0.005 + d))
    assert c["feature"] == "vertex"
    assert c["depth"] == pytest.approx(R_BEAD - 0.0006, rel=1e-9)
    assert c["point"] == pytest.approx((0.005, 0.005, 0.005), abs=1e-15)
    # Over the top face near the edge: the face alone (the edge lies in its plane).
    (c,) = contacts_at(cube, (0.0045, 0.0, 0.0058))
    assert c["feature"] == "face"
    assert c["depth"] == pytest.approx(R_BEAD - 0.0008, rel=1e-9)


def test_a_concave_corner_gives_one_contact_per_face():
    # The inside of a box: a bead in the corner of the floor and a side wall touches both
    # faces (two contacts); alone on the floor, one.
    inside = box((-0.01, -0.01, -0.01), (0.01, 0.01, 0.01))[:, ::-1]  # normals inwards
    found = contacts_at(inside, (0.0093, 0.0, -0.0092))
    assert sorted(c["feature"] for c in found) == ["face", "face"]
    depths = sorted(c["depth"] for c in found)
    assert depths == pytest.approx([R_BEAD - 0.0008, R_BEAD - 0.0007], rel=1e-9)
    (c,) = contacts_at(inside, (0.0, 0.0, -0.0092))
    assert c["normal"] == pytest.approx((0.0, 0.0, 1.0), abs=1e-12)


@pytest.mark.parametrize("n", [50, 100, 200])
def test_a_faceted_cylinder_approaches_the_analytic_one(n):
    # A bead 0.8 mm from the analytic wall, inside an n-sided prism whose facet centres lie at
    # R: at a facet's centre one contact, equal to the analytic one; elsewhere its deepest
    # contact falls short of the analytic overlap by at most rho (1 - cos(pi/n)) (1/n^2); near
    # a (concave) edge between two facets it touches both, as a sphere in a V-groove does.
    radius = 0.05
    mesh = faceted_cylinder(radius, 0.04, n)
    gap = 0.0008
    rho = radius - gap
    worst, most = 0.0, 0
    for phi in np.linspace(0.0, 2 * math.pi / n, 9):
        found = contacts_at(mesh, (rho * math.cos(phi), rho * math.sin(phi), 0.0))
        assert 1 <= len(found) <= 2
        # (a facet's centre lies on the diagonal its two triangles share: an edge contact)
        assert all(abs(c["normal"][2]) < 1e-12 for c in found)
        assert len(found) == 1 or all(c["feature"] == "face" for c in found)
        most = max(most, len(found))
        worst = max(worst, (R_BEAD - gap) - max(c["depth"] for c in found))
    assert most == 2  # the edge at phi = pi/n
    bound = rho * (1 - math.cos(math.pi / n))
    assert -1e-15 <= worst <= bound * (1 + 1e-9)
    assert worst > 0.99 * bound  # and the bound is reached there
    centre = 0.0  # the middle of facet n - 1
    (c,) = contacts_at(mesh, (rho * math.cos(centre), rho * math.sin(centre), 0.0))
    assert c["depth"] == pytest.approx(R_BEAD - gap, rel=1e-9)


def test_the_mesh_turns_with_the_drum_and_its_pose_adds_step_by_step():
    e = engine(0.04, omega=2.0, gravity=(0.0, 0.0, 0.0))
    e.set_mesh(box((0.01, -0.002, -0.01), (0.02, 0.002, 0.01)))  # a lifter-like bar
    add_bead(e, (0.0, 0.03, 0.0))
    e.step(1000)
    angle, shift = e.mesh_pose
    expected = 0.0
    for _ in range(1000):
        expected += 2.0 * e.dt
    assert angle == expected  # added step by step, as the engine's time
    assert shift == (0.0, 0.0, 0.0)
    # The bar's contact, seen from a bead placed beside it after a quarter turn.
    e.set_mesh_pose(math.pi / 2, (0.0, 0.0, 0.0))
    f = engine(0.04, omega=2.0, gravity=(0.0, 0.0, 0.0))
    f.set_mesh(box((0.01, -0.002, -0.01), (0.02, 0.002, 0.01)))
    f.set_mesh_pose(math.pi / 2, (0.0, 0.0, 0.0))
    add_bead(f, (0.0025, 0.015, 0.0))  # 0.5 mm from the bar's face x = 0.002 after the turn
    (c,) = f.mesh_contacts(0)
    assert c["normal"] == pytest.approx((1.0, 0.0, 0.0), abs=1e-12)
    assert c["depth"] == pytest.approx(R_BEAD - 0.0005, rel=1e-9)


def test_a_mesh_along_a_periodic_axis_is_seen_once_across_the_boundary():
    # A floor spanning the whole periodic length: a bead at either end feels one contact, with
    # no wall at the boundary.
    length = 0.02
    floor = square_grid(0.0, half=0.01, n=10)  # z in [-L/2, L/2]: the floor's "z" is y here
    floor = floor[..., [0, 2, 1]] + np.array([0.0, -0.02, 0.0])  # the plane y = -0.02
    floor[..., 2] *= length / 0.02
    for z in (0.5 * length - 0.0001, -0.5 * length + 0.0001, 0.5 * length - 1e-12):
        e = engine(length, end_walls=False, gravity=(0.0, -9.81, 0.0), radius=0.05)
        e.set_mesh(floor)
        add_bead(e, (0.001, -0.02 + 0.0009, z))
        found = e.mesh_contacts(0)
        assert len(found) == 1, found
        assert found[0]["normal"] == pytest.approx((0.0, 1.0, 0.0), abs=1e-9)
        assert found[0]["depth"] == pytest.approx(0.0001, rel=1e-6)


def test_bad_meshes_are_refused_with_one_line():
    e = engine(0.04)
    with pytest.raises(ValueError, match="shape"):
        e.set_mesh(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="triangle 1 is degenerate"):
        e.set_mesh(np.array([[[0, 0, 0], [0.01, 0, 0], [0, 0.01, 0]],
                             [[0, 0, 0], [0.01, 0, 0], [0.02, 0, 0]]], float))  # fmt: skip
    with pytest.raises(ValueError, match="non-finite"):
        e.set_mesh(np.array([[[0, 0, 0], [np.nan, 0, 0], [0, 0.01, 0]]], float))
    with pytest.raises(ValueError, match="outside the drum"):
        e.set_mesh(faceted_cylinder(0.06, 0.02, 20))
    e.set_mesh(faceted_cylinder(0.045, 0.06, 20))  # past the end walls (L = 0.04): out of reach
    e.clear_mesh()
    periodic = engine(0.04, end_walls=False)
    with pytest.raises(ValueError, match="beyond the periodic length"):
        periodic.set_mesh(faceted_cylinder(0.045, 0.06, 20))
    with pytest.raises(ValueError, match="not in the pair table"):
        e.set_mesh(box((0, 0, 0), (0.01, 0.01, 0.01)), wall_material=3)
    assert not e.has_mesh


def test_a_bead_in_a_turning_faceted_drum_moves_as_in_the_analytic_drum():
    # A bead at the bottom of a drum turning at 30 rpm is carried up by the wall's friction and
    # rocks about an angle where its weight balances the wall's grip. In a 400-sided prism
    # (facet centres at R, the analytic cylinder just outside its corners as the container)
    # its angle over 1 s follows the analytic drum's to a few thousandths of a degree; in a
    # 12-sided one, whose flat plates lift it, it does not.
    radius, length = 0.015, 0.01

    def angles(n_facets: int) -> np.ndarray:
        corner = radius / math.cos(math.pi / n_facets) if n_facets else radius
        e = _core.Engine(radius=corner * (1 + 1e-6), length=length, omega=math.pi,
                         end_walls=False, contact=tumbler.ContactParams(k_n=600.0).to_core(),
                         gravity=(0.0, -9.81, 0.0), skin=-1.0, dt_fraction=0.02,
                         max_overlap_fraction=0.2, threads=1, sort_every=0,
                         adaptive_threads=False)  # fmt: skip
        if n_facets:
            e.set_mesh(faceted_cylinder(radius, length, n_facets))
        add_bead(e, (0.0, -radius + R_BEAD, 0.0))
        out = []
        for _ in range(100):
            e.step(1700)  # 0.01 s
            x = e.positions[0]
            out.append(math.degrees(math.atan2(x[0], -x[1])))
        assert e.mesh_contacts_dropped == 0
        return np.array(out)

    analytic, fine, coarse = angles(0), angles(400), angles(12)
    assert analytic[50:].mean() > 1.0  # carried up the wall
    assert abs(fine[50:].mean() - analytic[50:].mean()) < 0.01
    assert np.abs(fine - analytic).max() < 0.05
    assert abs(coarse[50:].mean() - analytic[50:].mean()) > 1.0


@pytest.mark.parametrize("depth", [1e-7, -1e-7])
def test_beads_at_the_mesh_nearest_and_farthest_reach_from_the_axis_are_found(depth):
    # Particles farther inside or outside the mesh's radial extent than their radius skip the
    # grid (TriangleMesh::beyond_reach): one just touching a facet's centre (the nearest
    # approach to the axis) from inside, or a corner edge (the farthest) from outside, still
    # has its contact; one just short of it has none.
    n, apothem = 40, 0.08
    mesh = faceted_cylinder(apothem, 0.06, n)
    corner = apothem / math.cos(math.pi / n)
    phi_facet, phi_corner = 2 * math.pi * 1 / n, 2 * math.pi * 1.5 / n
    inside = apothem - R_BEAD + depth
    outside = corner + R_BEAD - depth
    for rho, phi in ((inside, phi_facet), (outside, phi_corner)):
        found = contacts_at(mesh, (rho * math.cos(phi), rho * math.sin(phi), 0.0))
        if depth > 0:
            assert len(found) == 1
            assert found[0]["depth"] == pytest.approx(depth, rel=1e-3)
        else:
            assert found == []
