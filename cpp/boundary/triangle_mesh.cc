#include "boundary/triangle_mesh.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

namespace tumbler {

ClosestPoint closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    // The Voronoi regions of the vertices, then of the edges, then the face, told apart by
    // the barycentric coordinates of p's projection (Ericson, Real-Time Collision Detection,
    // 5.1.5). Each edge's denominator is its squared length: never zero for a triangle with an
    // area.
    const Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0.0 && d2 <= 0.0) return {a, MeshFeature::kVertex, 0};
    const Vec3 bp = p - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0.0 && d4 <= d3) return {b, MeshFeature::kVertex, 1};
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0)
        return {a + ab * (d1 / (d1 - d3)), MeshFeature::kEdge, 0};
    const Vec3 cp = p - c;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0.0 && d5 <= d6) return {c, MeshFeature::kVertex, 2};
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0)
        return {a + ac * (d2 / (d2 - d6)), MeshFeature::kEdge, 2};
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0)
        return {b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))), MeshFeature::kEdge, 1};
    const double inv = 1.0 / (va + vb + vc);
    return {a + ab * (vb * inv) + ac * (vc * inv), MeshFeature::kFace, 0};
}

TriangleMesh::TriangleMesh(std::size_t n, const double* vertices) {
    if (n == 0) throw std::invalid_argument("a mesh needs at least one triangle");
    if (n > static_cast<std::size_t>(1) << 28)
        throw std::invalid_argument("a mesh may have at most 2^28 triangles");
    std::map<std::array<double, 3>, std::int32_t> vertex_ids;
    std::map<std::array<std::int32_t, 2>, std::int32_t> edge_ids;
    a_.resize(n);
    b_.resize(n);
    c_.resize(n);
    normal_.resize(n);
    plane_.resize(n);
    tri_vertices_.resize(n);
    tri_edges_.resize(n);
    lower_ = Vec3::Constant(INFINITY);
    upper_ = Vec3::Constant(-INFINITY);
    for (std::size_t t = 0; t < n; ++t) {
        const double* v = vertices + 9 * t;
        for (int k = 0; k < 9; ++k)
            if (!std::isfinite(v[k]))
                throw std::invalid_argument("triangle " + std::to_string(t) +
                                            " has a non-finite vertex coordinate");
        a_[t] = Vec3(v[0], v[1], v[2]);
        b_[t] = Vec3(v[3], v[4], v[5]);
        c_[t] = Vec3(v[6], v[7], v[8]);
        const Vec3 cross = (b_[t] - a_[t]).cross(c_[t] - a_[t]);
        const double twice_area = cross.norm();
        const double longest =
            std::max({(b_[t] - a_[t]).norm(), (c_[t] - b_[t]).norm(), (a_[t] - c_[t]).norm()});
        // Zero area, or so thin that its normal is round-off.
        if (!(twice_area > 1e-12 * longest * longest))
            throw std::invalid_argument("triangle " + std::to_string(t) +
                                        " is degenerate (its vertices are collinear)");
        normal_[t] = cross / twice_area;
        plane_[t] = {normal_[t][0], normal_[t][1], normal_[t][2], normal_[t].dot(a_[t])};
        for (int k = 0; k < 3; ++k) {
            const Vec3& p = vertex(t, k);
            lower_ = lower_.cwiseMin(p);
            upper_ = upper_.cwiseMax(p);
            const auto found = vertex_ids.emplace(std::array<double, 3>{p[0], p[1], p[2]},
                                                  static_cast<std::int32_t>(vertex_ids.size()));
            tri_vertices_[t][k] = found.first->second;
        }
        for (int k = 0; k < 3; ++k) {  // edges ab, bc, ca
            std::int32_t u = tri_vertices_[t][k], w = tri_vertices_[t][(k + 1) % 3];
            if (u > w) std::swap(u, w);
            const auto found = edge_ids.emplace(std::array<std::int32_t, 2>{u, w},
                                                static_cast<std::int32_t>(edge_vertices_.size()));
            if (found.second) {
                edge_vertices_.push_back({u, w});
                edge_triangles_.push_back(0);
            }
            tri_edges_[t][k] = found.first->second;
            ++edge_triangles_[found.first->second];
        }
    }
    n_vertices_ = vertex_ids.size();
    tolerance_ = 1e-9 * (upper_ - lower_).norm();
    // The surface's distance from the z axis: per triangle, that of the origin from its
    // projection onto the xy plane (0 if the projection holds it; a plate parallel to the axis
    // projects onto a segment, its edges), the farthest at a vertex. The margin (a thousand
    // tolerances) is far beyond the round-off of a contact's distance, so that beyond_reach
    // never drops a contact the candidate loop would find.
    double inner = INFINITY, outer = 0.0;
    for (std::size_t t = 0; t < n; ++t) {
        const double px[3] = {a_[t][0], b_[t][0], c_[t][0]}, py[3] = {a_[t][1], b_[t][1], c_[t][1]};
        double nearest = INFINITY;
        int positive = 0, negative = 0;
        for (int k = 0; k < 3; ++k) {
            const int l = (k + 1) % 3;
            const double ex = px[l] - px[k], ey = py[l] - py[k];
            const double side = ex * (-py[k]) - ey * (-px[k]);  // origin left of edge k?
            positive += side >= 0.0;
            negative += side <= 0.0;
            const double length2 = ex * ex + ey * ey;
            const double s =
                length2 > 0.0 ? std::clamp(-(px[k] * ex + py[k] * ey) / length2, 0.0, 1.0) : 0.0;
            nearest = std::min(nearest, std::hypot(px[k] + s * ex, py[k] + s * ey));
            outer = std::max(outer, std::hypot(px[k], py[k]));
        }
        if (positive == 3 || negative == 3) nearest = 0.0;  // the projection holds the axis
        inner = std::min(inner, nearest);
    }
    const double margin = 1e3 * tolerance_;
    axis_inner_ = inner - margin;
    axis_outer_ = outer + margin;
}

std::size_t TriangleMesh::n_boundary_edges() const {
    return static_cast<std::size_t>(std::count(edge_triangles_.begin(), edge_triangles_.end(), 1));
}

void TriangleMesh::build_grid(double max_radius) {
    if (!(std::isfinite(max_radius) && max_radius > 0.0))
        throw std::invalid_argument("the mesh grid needs a radius > 0 [m]");
    grid_radius_ = max_radius;
    // A margin of round-off, so that a sphere exactly at reach is still listed.
    const double reach = max_radius * (1.0 + 1e-9) + tolerance_;
    origin_ = lower_ - Vec3::Constant(reach);
    const Vec3 extent = upper_ - lower_ + Vec3::Constant(2.0 * reach);
    // Cells at least a diameter wide, and no more than about 2^22 of them.
    double cell = 2.0 * max_radius;
    const auto count = [&](int k) {
        return std::max(1, static_cast<int>(std::ceil(extent[k] / cell)));
    };
    while (static_cast<double>(count(0)) * count(1) * count(2) > 4.2e6) cell *= 1.25;
    cells_ = {count(0), count(1), count(2)};
    inv_cell_ = 1.0 / cell;
    const double half_diagonal = 0.5 * std::sqrt(3.0) * cell;
    // Two passes over the triangles: count per cell, then fill (a CSR layout).
    const std::size_t total = static_cast<std::size_t>(cells_[0]) * cells_[1] * cells_[2];
    cell_start_.assign(total + 1, 0);
    const auto visit = [&](auto&& listed) {
        for (std::size_t t = 0; t < size(); ++t) {
            Vec3 lo = a_[t].cwiseMin(b_[t]).cwiseMin(c_[t]) - Vec3::Constant(reach);
            Vec3 hi = a_[t].cwiseMax(b_[t]).cwiseMax(c_[t]) + Vec3::Constant(reach);
            std::array<int, 3> first{}, last{};
            for (int k = 0; k < 3; ++k) {
                first[k] =
                    std::clamp(static_cast<int>(std::floor((lo[k] - origin_[k]) * inv_cell_)), 0,
                               cells_[k] - 1);
                last[k] = std::clamp(static_cast<int>(std::floor((hi[k] - origin_[k]) * inv_cell_)),
                                     0, cells_[k] - 1);
            }
            for (int i = first[0]; i <= last[0]; ++i)
                for (int j = first[1]; j <= last[1]; ++j)
                    for (int k = first[2]; k <= last[2]; ++k) {
                        // Only cells whose centre lies within reach (grown by half the
                        // cell's diagonal) of the triangle itself: a large slanted or sliver
                        // triangle's box holds many cells far from it.
                        const Vec3 centre = origin_ + (Vec3(i, j, k) + Vec3::Constant(0.5)) * cell;
                        const double limit = reach + half_diagonal;
                        if (std::fabs(normal_[t].dot(centre - a_[t])) > limit) continue;
                        const Vec3 near =
                            closest_point_on_triangle(centre, a_[t], b_[t], c_[t]).point;
                        if ((near - centre).squaredNorm() > limit * limit) continue;
                        listed((static_cast<std::size_t>(i) * cells_[1] + j) * cells_[2] + k,
                               static_cast<std::int32_t>(t));
                    }
        }
    };
    visit([&](std::size_t cell_index, std::int32_t) { ++cell_start_[cell_index + 1]; });
    for (std::size_t c = 0; c < total; ++c) cell_start_[c + 1] += cell_start_[c];
    cell_triangles_.assign(cell_start_[total], 0);
    std::vector<std::int32_t> cursor(cell_start_.begin(), cell_start_.end() - 1);
    visit(
        [&](std::size_t cell_index, std::int32_t t) { cell_triangles_[cursor[cell_index]++] = t; });
}

// Inlined into contacts, once per particle and step.
[[gnu::always_inline]] inline int TriangleMesh::cell_of(const Vec3& x) const {
    std::array<int, 3> index{};
    for (int k = 0; k < 3; ++k) {
        const double u = (x[k] - origin_[k]) * inv_cell_;
        if (!(u >= 0.0 && u < static_cast<double>(cells_[k]))) return -1;  // NaN included
        index[k] = static_cast<int>(u);
    }
    return static_cast<int>(
        (static_cast<std::size_t>(index[0]) * cells_[1] + index[1]) * cells_[2] + index[2]);
}

// Inlined into contacts_among and near, once per listed triangle.
[[gnu::always_inline]] inline bool TriangleMesh::reaches(const Vec3& x, std::int32_t t,
                                                         double reach2, ClosestPoint& cp,
                                                         double& d2) const {
    const std::array<double, 4>& plane = plane_[t];
    const double height = plane[0] * x[0] + plane[1] * x[1] + plane[2] * x[2] - plane[3];
    if (height * height >= reach2) return false;  // the plane is out of reach
    cp = closest_point_on_triangle(x, a_[t], b_[t], c_[t]);
    d2 = (x - cp.point).squaredNorm();
    return d2 < reach2;
}

bool TriangleMesh::repeats(const MeshContact& c, const MeshContact* kept, int m) const {
    for (int k = 0; k < m; ++k) {
        if ((kept[k].point - c.point).squaredNorm() <= tolerance_ * tolerance_) return true;
        if (c.feature != MeshFeature::kFace && kept[k].feature == MeshFeature::kFace &&
            std::fabs(normal_[kept[k].triangle].dot(c.point - kept[k].point)) <= tolerance_)
            return true;
    }
    return false;
}

int TriangleMesh::contacts(const Vec3& x, double r, MeshContact* out, int* dropped) const {
    const int cell = cell_of(x);
    // Outside the grid, or in a cell that no triangle reaches (most of a drum's bed).
    if (cell < 0 || cell_start_[cell] == cell_start_[cell + 1]) return 0;
    return contacts_among(x, r, cell_triangles_.data() + cell_start_[cell],
                          cell_start_[cell + 1] - cell_start_[cell], out, dropped);
}

int TriangleMesh::near(const Vec3& x, double reach, std::int32_t* ids, int capacity) const {
    const int cell = cell_of(x);
    if (cell < 0) return 0;  // outside the grid: farther than grid_radius() from every triangle
    const double reach2 = reach * reach;
    int n = 0;
    for (std::int32_t p = cell_start_[cell]; p < cell_start_[cell + 1]; ++p) {
        const std::int32_t t = cell_triangles_[p];
        ClosestPoint cp;
        double d2;
        if (!reaches(x, t, reach2, cp, d2)) continue;
        if (n == capacity) return -1;
        ids[n++] = t;
    }
    return n;
}

int TriangleMesh::contacts_among(const Vec3& x, double r, const std::int32_t* ids, int n,
                                 MeshContact* out, int* dropped) const {
    struct Candidate {
        Vec3 point;
        double distance2;
        std::int32_t triangle;
        MeshFeature feature;
        std::int32_t id;
    };
    Candidate found[kMaxCandidates];
    int n_found = 0, lost = 0;
    const double r2 = r * r;
    for (int p = 0; p < n; ++p) {
        // (The planes are read through the triangle: plane_ is small enough to stay in the
        // cache, a copy per cell entry would be eight times the grid's size.)
        const std::int32_t t = ids[p];
        ClosestPoint cp;
        double d2;
        if (!reaches(x, t, r2, cp, d2)) continue;
        const std::int32_t id = cp.feature == MeshFeature::kFace   ? t
                                : cp.feature == MeshFeature::kEdge ? tri_edges_[t][cp.local]
                                                                   : tri_vertices_[t][cp.local];
        if (n_found == kMaxCandidates) {
            ++lost;
            continue;
        }
        found[n_found++] = {cp.point, d2, t, cp.feature, id};
    }
    int m = 0;
    const double tol2 = tolerance_ * tolerance_;
    const auto keep = [&](const Candidate& c) {
        if (m == kMaxContacts) {
            ++lost;
            return;
        }
        const double distance = std::sqrt(c.distance2);
        // The centre on the surface: the side it came from is unknown; the face's normal.
        const Vec3 normal = distance > 0.0 ? Vec3((x - c.point) / distance) : normal_[c.triangle];
        out[m++] = {c.point, normal, r - distance, c.triangle, c.feature, c.id};
    };
    // 1. Every face contact (repeats of one point aside: a triangle given twice).
    for (int q = 0; q < n_found; ++q) {
        const Candidate& c = found[q];
        if (c.feature != MeshFeature::kFace) continue;
        bool repeated = false;
        for (int k = 0; k < m && !repeated; ++k)
            repeated = (out[k].point - c.point).squaredNorm() <= tol2;
        if (!repeated) keep(c);
    }
    const int faces = m;
    // 2. Edges and vertices, nearest first, one feature (its records from all its triangles)
    // at a time. A record is dominated when its point lies in the plane of a kept face, when
    // a nearer kept contact lies in the plane of the record's own triangle (the sphere touches
    // that flat part of the surface nearer already), or, for a vertex, when a kept edge ends
    // there; a feature is dropped if any of its records is dominated.
    int order[kMaxCandidates];
    int n_order = 0;
    for (int q = 0; q < n_found; ++q)
        if (found[q].feature != MeshFeature::kFace) order[n_order++] = q;
    std::sort(order, order + n_order, [&](int p, int q) {
        const Candidate &a = found[p], &b = found[q];
        if (a.feature != b.feature) return a.feature < b.feature;
        if (a.id != b.id) return a.id < b.id;
        return p < q;
    });
    struct Group {
        int first, last;  // [first, last) in order
        double distance2;
    };
    Group groups[kMaxCandidates];
    int n_groups = 0;
    for (int g = 0; g < n_order;) {
        int h = g;
        double d2 = found[order[g]].distance2;
        while (h < n_order && found[order[h]].feature == found[order[g]].feature &&
               found[order[h]].id == found[order[g]].id)
            d2 = std::min(d2, found[order[h++]].distance2);
        groups[n_groups++] = {g, h, d2};
        g = h;
    }
    std::sort(groups, groups + n_groups, [&](const Group& a, const Group& b) {
        if (a.distance2 != b.distance2) return a.distance2 < b.distance2;
        return order[a.first] < order[b.first];
    });
    const auto dominated = [&](const Candidate& c) {
        const std::int32_t t = c.triangle;
        for (int k = 0; k < m; ++k) {
            const MeshContact& kept = out[k];
            if (k < faces &&
                std::fabs(normal_[kept.triangle].dot(c.point - kept.point)) <= tolerance_)
                return true;
            if ((kept.point - c.point).squaredNorm() <= tol2) return true;
            const double kept_distance2 = (r - kept.depth) * (r - kept.depth);
            if (kept_distance2 <= c.distance2 + tol2 &&
                std::fabs(normal_[t].dot(kept.point - a_[t])) <= tolerance_)
                return true;
            if (c.feature == MeshFeature::kVertex && kept.feature == MeshFeature::kEdge) {
                const auto& ends = edge_vertices_[kept.feature_id];
                if (ends[0] == c.id || ends[1] == c.id) return true;
            }
        }
        return false;
    };
    for (int g = 0; g < n_groups; ++g) {
        bool drop = false;
        for (int q = groups[g].first; q < groups[g].last && !drop; ++q)
            drop = dominated(found[order[q]]);
        if (!drop) keep(found[order[groups[g].first]]);
    }
    if (dropped) *dropped += lost;
    return m;
}

}  // namespace tumbler
