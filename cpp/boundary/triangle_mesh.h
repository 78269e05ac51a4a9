#pragma once
//! A rigid body made of triangles, in the body's own frame (boundary/mesh_wall.h moves it):
//! the triangles, their shared edges and vertices (welded by exact coordinates, as STL files
//! and the benchmark's walls.txt repeat them), and a grid of cells that lists, for each cell,
//! the triangles a sphere centred in that cell can reach. Finding a particle's contacts is then
//! one cell lookup and a closest-point test per listed triangle: O(1) per particle, O(N +
//! contacts) per step. Units: SI (m).
//!
//! A sphere touches the union of the triangles, not each triangle: `contacts` keeps one
//! contact per touched face, edge or vertex of the surface (docs/model.md, "Mesh walls"):
//! - every face contact (the centre projects strictly inside a triangle) is kept;
//! - an edge or vertex contact is dropped when its point lies in the plane of a kept face
//!   contact (a coplanar neighbour, or a concave edge: the face already carries it), when a
//!   vertex belongs to a kept edge contact, or when it repeats a kept edge, vertex or point.
//! So a sphere sliding over the shared edge of two coplanar triangles feels one contact whose
//! overlap and normal are continuous, and a sphere on a convex edge feels one edge contact.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/vec3.h"

namespace tumbler {

//! Which part of a triangle is closest to a point.
enum class MeshFeature : std::uint8_t { kFace = 0, kEdge = 1, kVertex = 2 };

//! One contact of a sphere with the surface, in the body frame.
struct MeshContact {
    Vec3 point;    //!< the closest point of the surface [m]
    Vec3 normal;   //!< unit normal from the surface to the sphere's centre
    double depth;  //!< overlap r - |x - point| [m]; > 0
    std::int32_t triangle;
    MeshFeature feature;
    std::int32_t feature_id;  //!< the triangle (face), the welded edge or the welded vertex
};

struct ClosestPoint;  // below: the closest point of one triangle

class TriangleMesh {
  public:
    //! The most contacts `contacts` returns for one sphere (more is not physical for a sphere
    //! on a surface of triangles larger than it; the rest are dropped, counted in overflows).
    static constexpr int kMaxContacts = 8;
    //! Touched triangles examined per sphere before the rules above are applied.
    static constexpr int kMaxCandidates = 48;

    TriangleMesh() = default;
    //! n triangles, vertices (n, 3, 3) row-major [m]. Throws std::invalid_argument naming the
    //! first degenerate (zero-area) or non-finite triangle.
    TriangleMesh(std::size_t n, const double* vertices);

    std::size_t size() const { return a_.size(); }
    std::size_t n_vertices() const { return n_vertices_; }
    std::size_t n_edges() const { return edge_vertices_.size(); }
    //! Edges with one triangle (the rim of an open surface).
    std::size_t n_boundary_edges() const;
    //! Corners of the axis-aligned bounding box [m].
    const Vec3& lower() const { return lower_; }
    const Vec3& upper() const { return upper_; }
    const Vec3& vertex(std::size_t t, int k) const {
        return k == 0 ? a_[t] : k == 1 ? b_[t] : c_[t];
    }
    const Vec3& normal(std::size_t t) const { return normal_[t]; }
    //! Lengths below this are round-off [m] (1e-9 of the bounding box's diagonal).
    double tolerance() const { return tolerance_; }
    //! Whether contact c repeats one of kept[0, m): its point lies in the plane of a kept face
    //! contact (c not a face) or on a kept contact's point. (The rules of the file comment, for
    //! contacts found by separate calls, such as those of a periodic image.)
    bool repeats(const MeshContact& c, const MeshContact* kept, int m) const;

    //! (Re)build the grid for spheres of radius up to max_radius [m]. Cells are at least
    //! 2 max_radius wide; a triangle is listed in every cell its bounding box, grown by
    //! max_radius, meets.
    void build_grid(double max_radius);
    double grid_radius() const { return grid_radius_; }
    std::size_t n_cells() const { return cell_start_.empty() ? 0 : cell_start_.size() - 1; }
    //! Triangle entries over all cells (a measure of the grid's memory and work).
    std::size_t n_listed() const { return cell_triangles_.size(); }

    //! The contacts of a sphere centred at x (body frame) of radius r <= grid_radius(): up to
    //! kMaxContacts into out, by the rules of the file comment, in a fixed order (faces, then
    //! edges, then vertices, each in triangle order). Returns their number; *dropped (if not
    //! null) is incremented by the contacts that did not fit.
    int contacts(const Vec3& x, double r, MeshContact* out, int* dropped = nullptr) const;
    //! The same among the n triangles ids[0, n) only, in increasing order: the same contacts
    //! as `contacts` whenever they include every triangle within r of x (near() gathers such
    //! a list once for a sphere that moves little).
    int contacts_among(const Vec3& x, double r, const std::int32_t* ids, int n, MeshContact* out,
                       int* dropped = nullptr) const;
    //! The triangles closer than reach <= grid_radius() to x (body frame), in increasing order,
    //! into ids (at most capacity); returns their number, or -1 if there are more.
    int near(const Vec3& x, double reach, std::int32_t* ids, int capacity) const;
    //! Whether a sphere centred at x (body frame) of radius r certainly touches nothing: its
    //! distance from the z axis is below the mesh's nearest approach to the axis by more than
    //! r, or beyond its farthest by more than r (contacts would return 0). Inline, before the
    //! grid: in a drum lined with a mesh, most of the bed is this far inside it.
    bool beyond_reach(const Vec3& x, double r) const {
        const double rho2 = x[0] * x[0] + x[1] * x[1];
        const double inside = axis_inner_ - r, outside = axis_outer_ + r;
        return (inside > 0.0 && rho2 < inside * inside) || rho2 > outside * outside;
    }

  private:
    int cell_of(const Vec3& x) const;  // -1 outside the grid
    //! Whether triangle t comes closer to x than sqrt(reach2) (its plane first, the cheap test
    //! most listed triangles fail); then its closest point in cp, the squared distance in d2.
    bool reaches(const Vec3& x, std::int32_t t, double reach2, ClosestPoint& cp, double& d2) const;
    std::vector<Vec3> a_, b_, c_, normal_;
    //! Per triangle (n_x, n_y, n_z, n . a): its plane in one load, for the first test of the
    //! candidate loop, which most listed triangles fail.
    std::vector<std::array<double, 4>> plane_;
    //! Welded ids: per triangle its vertices (a, b, c) and edges (ab, bc, ca).
    std::vector<std::array<std::int32_t, 3>> tri_vertices_, tri_edges_;
    std::vector<std::array<std::int32_t, 2>> edge_vertices_;
    std::vector<std::int32_t> edge_triangles_;  // triangles per edge (1: boundary)
    std::size_t n_vertices_ = 0;
    Vec3 lower_ = Vec3::Zero(), upper_ = Vec3::Zero();
    double tolerance_ = 0.0;  // [m], 1e-9 of the bounding box's diagonal
    //! The nearest and farthest distance of the surface from the z axis [m], widened by a
    //! margin of round-off (beyond_reach).
    double axis_inner_ = 0.0, axis_outer_ = INFINITY;
    // The grid.
    double grid_radius_ = -1.0;
    Vec3 origin_ = Vec3::Zero();
    double inv_cell_ = 0.0;
    std::array<int, 3> cells_{0, 0, 0};
    std::vector<std::int32_t> cell_start_, cell_triangles_;
};

//! The closest point of triangle (a, b, c) to p, and which feature it lies on: a face only
//! when p projects strictly inside; local edge 0 = ab, 1 = bc, 2 = ca; local vertex 0 = a,
//! 1 = b, 2 = c.
struct ClosestPoint {
    Vec3 point;
    MeshFeature feature;
    int local;  //!< the local edge or vertex (0 for a face)
};
ClosestPoint closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

}  // namespace tumbler
