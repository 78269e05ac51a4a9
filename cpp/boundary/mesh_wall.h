#pragma once
//! The mesh wall: a TriangleMesh (triangle_mesh.h) moved as one rigid body, turning at omega
//! about the z axis through its reference point and translating at a constant velocity; and
//! its forces on a range of particles. Units: SI.
//!
//! The mesh's triangles stay in its own frame, where its grid was built once: each step a
//! particle's centre is taken into that frame (x_body = R(-angle) (x - shift)), its contacts
//! are found there, and their normals and points come back. A particle may touch several
//! faces, edges and vertices at once; each contact keeps a static-friction spring in one of
//! the particle's kMeshSlots history slots (ParticleState::mesh_normal, mesh_spring), and a
//! contact of the next step continues the slot whose stored normal is closest to its own
//! (within kContinueCosine), so a particle rolling from one triangle onto the next keeps its
//! spring (docs/model.md, "Mesh walls").
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <vector>

#include "boundary/triangle_mesh.h"
#include "boundary/wall.h"
#include "boundary/wall_forces.h"
#include "contact/contact_model.h"
#include "contact/wall_contact_batch.h"
#include "core/accumulate3.h"
#include "core/particle_state.h"
#include "core/shared_array.h"

namespace tumbler {

//! Where the mesh is: turned by angle [rad] about z and moved by shift [m] from the frame its
//! triangles were given in.
struct MeshPose {
    double angle = 0.0;
    Vec3 shift = Vec3::Zero();
};

class MeshWall {
  public:
    //! A contact continues a slot whose normal is within this cosine of its own (25.8 deg):
    //! the normals of the two triangles of a polygonal drum's neighbouring plates (3.6 deg
    //! apart for 100 sides) match; those of the faces of a lifter's corner (90 deg) do not.
    static constexpr double kContinueCosine = 0.9;

    MeshWall() = default;
    MeshWall(TriangleMesh mesh, bool follows_drum, double omega, const Vec3& velocity)
        : mesh_(std::move(mesh)), follows_drum_(follows_drum), omega_(omega), velocity_(velocity) {}

    const TriangleMesh& mesh() const { return mesh_; }
    TriangleMesh& mesh() { return mesh_; }
    bool follows_drum() const { return follows_drum_; }
    double omega() const { return omega_; }             //!< [rad/s] about +z
    const Vec3& velocity() const { return velocity_; }  //!< [m/s]
    //! The drum's new rate, taken if the mesh turns with the drum.
    void drum_turns_at(double omega) {
        if (follows_drum_) omega_ = omega;
    }
    //! The pose one step of dt later (added step by step, like the engine's time, so a run cut
    //! into calls of any length ends at the same pose to the last bit).
    void advance(MeshPose& pose, double dt) const {
        pose.angle += omega_ * dt;
        pose.shift += velocity_ * dt;
    }

  private:
    TriangleMesh mesh_;
    bool follows_drum_ = true;
    double omega_ = 0.0;
    Vec3 velocity_ = Vec3::Zero();
};

//! The mesh at one force evaluation: its rotation (cos, sin of the angle), shift and motion.
struct MeshFrame {
    double cos_a = 1.0, sin_a = 0.0;
    Vec3 shift = Vec3::Zero();
    double omega = 0.0;
    Vec3 velocity = Vec3::Zero();
    double period = 0.0;  //!< the periodic axis's length L [m] (0: not periodic)

    MeshFrame() = default;
    MeshFrame(const MeshWall& wall, const MeshPose& pose, double axis_period)
        : cos_a(std::cos(pose.angle)),
          sin_a(std::sin(pose.angle)),
          shift(pose.shift),
          omega(wall.omega()),
          velocity(wall.velocity()),
          period(axis_period) {}
    //! A lab-frame point into the mesh's frame, and a mesh-frame vector back.
    Vec3 to_body(const Vec3& x) const {
        const Vec3 d = x - shift;
        return {cos_a * d[0] + sin_a * d[1], -sin_a * d[0] + cos_a * d[1], d[2]};
    }
    Vec3 to_lab_vector(const Vec3& u) const {
        return {cos_a * u[0] - sin_a * u[1], sin_a * u[0] + cos_a * u[1], u[2]};
    }
};

//! What the mesh wall keeps per particle between steps, beside its history slots (rows by
//! particle index; the engine resets them when particles are reordered, added or written from
//! outside, and when the mesh changes):
//! - in_use: 1 if the particle's slots may be non-zero, so that the slots of the bed's interior
//!   are not read every step to see that they are free;
//! - near: the triangles within r + margin of the body-frame point where they were gathered.
//!   While the particle stays within kValid margin of that point its contacts are found among
//!   them instead of in the grid's cell: every triangle it can touch is among them, in the
//!   same order, so the contacts are the grid's to the last bit (docs/model.md, "Mesh walls").
//!   A particle near the wall turns with it, so in the mesh's frame it barely moves.
struct MeshBeadCache {
    static constexpr int kNear = 9;  //!< triangles per particle (its entry fills a cache line)
    static constexpr std::uint8_t kUnset = 255;    //!< nothing gathered yet
    static constexpr std::uint8_t kTooMany = 254;  //!< more than kNear: the grid, until it moves
    //! Valid within this fraction of the margin: the rest is far beyond any round-off.
    static constexpr double kValid = 0.9;
    //! The margin as a fraction of the largest radius (the grid reaches r_max (1 + this)).
    static constexpr double kMarginFraction = 0.25;
    struct alignas(64) Near {
        double centre[3];  //!< [m], body frame
        std::int32_t ids[kNear];
    };
    AlignedVector<std::uint8_t> in_use;
    AlignedVector<std::uint8_t> near_count;  //!< kUnset, kTooMany or the number of ids
    std::vector<Near> near;
    //! [m], kMarginFraction r_max (set with the grid, Engine::fit_mesh_grid); a particle uses
    //! its list only if r + margin <= grid_radius()
    double margin = 0.0;

    //! n particles whose slot normals are `normals` (N, 3 kMeshSlots); nothing gathered.
    void reset(std::size_t n, const double* normals) {
        in_use.resize(n);
        for (std::size_t i = 0; i < n; ++i) {
            const double* o = normals + 3 * kMeshSlots * i;
            // Slots are filled from the first, so a free first slot means all are free.
            in_use[i] = o[0] != 0.0 || o[1] != 0.0 || o[2] != 0.0;
        }
        near_count.assign(n, kUnset);
        near.resize(n);
    }
};

//! The contacts of one particle, centre x [m] (lab frame) and radius r [m], with the mesh:
//! along a periodic axis also those of its images at z -+ L near the ends. Returns their
//! number (at most TriangleMesh::kMaxContacts), in the mesh's frame (the point shifted back
//! by the image's offset).
//! history, slot_normals (if not null): the particle's rows of mesh springs and normals,
//! fetched into the cache while the triangles are searched when the particle is within reach
//! (most of those touch).
//! near, near_count (if not null): the particle's MeshBeadCache entry, used and renewed, for
//! a cache of that margin [m].
inline int mesh_contacts_of(const TriangleMesh& mesh, const MeshFrame& frame, const Vec3& x,
                            double r, MeshContact* out, int* dropped,
                            const double* history = nullptr, const double* slot_normals = nullptr,
                            MeshBeadCache::Near* near = nullptr, std::uint8_t* near_count = nullptr,
                            double margin = 0.0) {
    const Vec3 body = frame.to_body(x);
    // The image along z is as far from the axis as the particle.
    if (mesh.beyond_reach(body, r)) return 0;
    if (history) {  // each row's 3 kMeshSlots doubles span two cache lines
        for (const double* row : {history, slot_normals}) {
            if (!row) continue;
            __builtin_prefetch(row);
            __builtin_prefetch(row + 3 * kMeshSlots - 1);
        }
    }
    int m;
    if (near && r + margin <= mesh.grid_radius()) {
        const double dx = body[0] - near->centre[0], dy = body[1] - near->centre[1],
                     dz = body[2] - near->centre[2];
        const double valid = MeshBeadCache::kValid * margin;
        if (*near_count == MeshBeadCache::kUnset || dx * dx + dy * dy + dz * dz > valid * valid) {
            std::copy(body.data(), body.data() + 3, near->centre);
            const int n = mesh.near(body, r + margin, near->ids, MeshBeadCache::kNear);
            *near_count = n < 0 ? MeshBeadCache::kTooMany : static_cast<std::uint8_t>(n);
        }
        m = *near_count == MeshBeadCache::kTooMany
                ? mesh.contacts(body, r, out, dropped)
                : mesh.contacts_among(body, r, near->ids, *near_count, out, dropped);
    } else {
        m = mesh.contacts(body, r, out, dropped);
    }
    if (frame.period > 0.0 && std::fabs(x[2]) > 0.5 * frame.period - r) {
        const double offset = x[2] > 0.0 ? -frame.period : frame.period;
        MeshContact image[TriangleMesh::kMaxContacts];
        const int k = mesh.contacts(body + Vec3(0.0, 0.0, offset), r, image, dropped);
        // The image's contacts in the particle's own frame; those the particle already has
        // (the same surface seen across the boundary) are dropped by the same rules.
        for (int q = 0; q < k; ++q) {
            MeshContact c = image[q];
            c.point[2] -= offset;
            if (mesh.repeats(c, out, m)) continue;
            if (m == TriangleMesh::kMaxContacts) {
                if (dropped) ++*dropped;
                continue;
            }
            out[m++] = c;
        }
    }
    return m;
}

//! The mesh wall's forces on particles [first_particle, last_particle): their contacts, each
//! continuing its history slot, the wall law over them in batches, and the scatter into the
//! particles' forces, torques and slots. note_overlap(overlap, radius, i) is called for every
//! contact (the blow-up check). Returns the contacts dropped beyond kMaxContacts.
//! cache: the particles' MeshBeadCache (reset for them), read and renewed.
template <class NoteOverlap>
int mesh_wall_forces(const TriangleMesh& mesh, const MeshFrame& frame, const WallForceInputs& in,
                     WallContactBatch& b, MeshBeadCache& cache, std::size_t first_particle,
                     std::size_t last_particle, NoteOverlap&& note_overlap) {
    ParticleState& state = in.state;
    double* force = state.force.data();
    double* torque = state.torque.data();
    const double* x = state.position.data();
    const double* v = state.velocity.data();
    const double* omega = state.angular_velocity.data();
    const double* radius = state.radius.data();
    const double* mass = state.mass.data();
    const std::int32_t* material = state.material.data();
    const double* inv_inertia = state.inv_inertia.data();
    double* slot_normal = state.mesh_normal.data();
    double* slot_spring = state.mesh_spring.data();
    constexpr int kStride = 3 * kMeshSlots;
    const double inv_dt = 1.0 / in.dt;
    const RelativeMotion motion(b);
    std::size_t count = 0;
    int dropped = 0;
    const auto flush = [&] {
        in.model.evaluate_walls(b, count, ParticleMaterials{mass, radius, material},
                                ParticleArrays{nullptr, omega, radius, nullptr},
                                wall_index(WallId::kMesh), in.dt);
        for (std::size_t k = 0; k < count; ++k) {
            const std::int32_t i = b.index[k];
            accumulate3<false>(force + 3 * i, b.fx.data(), b.fy.data(), b.fz.data(), k);
            accumulate3<false>(torque + 3 * i, b.tx.data(), b.ty.data(), b.tz.data(), k);
            if (b.slot[k] < kMeshSlots) {
                double* s = slot_spring + kStride * i + 3 * b.slot[k];
                s[0] = b.sx[k];
                s[1] = b.sy[k];
                s[2] = b.sz[k];
            }
            note_overlap(b.overlap[k], radius[i], i);
        }
        count = 0;
    };
    MeshContact found[TriangleMesh::kMaxContacts];
    std::uint8_t* in_use = cache.in_use.data();
    for (std::size_t i = first_particle; i < last_particle; ++i) {
        double* normals = slot_normal + kStride * i;
        double* springs = slot_spring + kStride * i;
        const int m = mesh_contacts_of(mesh, frame, vec3_at(x, i), radius[i], found, &dropped,
                                       springs, normals, cache.near.data() + i,
                                       cache.near_count.data() + i, cache.margin);
        if (m == 0) {
            if (in_use[i]) {
                std::fill(normals, normals + kStride, 0.0);
                std::fill(springs, springs + kStride, 0.0);
                in_use[i] = 0;
            }
            continue;
        }
        in_use[i] = 1;  // slot 0 is filled below
        if (count + TriangleMesh::kMaxContacts > WallContactBatch::kCapacity) flush();
        // Each contact continues the free slot of the previous step whose normal is closest.
        double old_normal[kStride], old_spring[kStride];
        std::copy(normals, normals + kStride, old_normal);
        std::copy(springs, springs + kStride, old_spring);
        bool taken[kMeshSlots] = {};
        std::fill(normals, normals + kStride, 0.0);
        std::fill(springs, springs + kStride, 0.0);
        for (int j = 0; j < m; ++j) {
            const Vec3& n_body = found[j].normal;
            int best = -1;
            double best_cosine = MeshWall::kContinueCosine;
            for (int s = 0; s < kMeshSlots; ++s) {
                const double* o = old_normal + 3 * s;
                if (taken[s] || (o[0] == 0.0 && o[1] == 0.0 && o[2] == 0.0)) continue;
                const double cosine = o[0] * n_body[0] + o[1] * n_body[1] + o[2] * n_body[2];
                if (cosine > best_cosine) {
                    best = s;
                    best_cosine = cosine;
                }
            }
            if (best >= 0) taken[best] = true;
            const std::size_t k = count++;
            b.index[k] = static_cast<std::int32_t>(i);
            b.slot[k] = static_cast<std::uint8_t>(j);
            if (j < kMeshSlots) std::copy(n_body.data(), n_body.data() + 3, normals + 3 * j);
            const Vec3 n = frame.to_lab_vector(n_body);
            b.nx[k] = n[0];
            b.ny[k] = n[1];
            b.nz[k] = n[2];
            b.overlap[k] = found[j].depth;
            // The wall's point touched moves with the body: velocity + omega z^ x (c - shift).
            const Vec3 arm = frame.to_lab_vector(found[j].point);
            motion.write(k, v + 3 * i, omega + 3 * i, radius[i],
                         frame.velocity[0] - frame.omega * arm[1],
                         frame.velocity[1] + frame.omega * arm[0], frame.omega, frame.velocity[2]);
            const double* s = best >= 0 ? old_spring + 3 * best : nullptr;
            b.sx[k] = s ? s[0] : 0.0;
            b.sy[k] = s ? s[1] : 0.0;
            b.sz[k] = s ? s[2] : 0.0;
            // The wall's inertia is infinite: the particle's own caps the rolling resistance.
            b.stop_rate[k] = inv_dt / inv_inertia[i];
        }
    }
    if (count) flush();
    return dropped;
}

}  // namespace tumbler
