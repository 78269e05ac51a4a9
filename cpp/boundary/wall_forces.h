#pragma once
//! The forces of one wall on a range of particles, a block at a time: the wall's vectorised
//! check of who touches, the end of the springs whose contact ended, the wall's kinematics and
//! the wall law over the touching ones (WallContactBatch), then the scatter into the
//! particles' forces, torques and springs. One template for every wall type (boundary/wall.h).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "boundary/wall.h"
#include "contact/contact_model.h"
#include "contact/wall_contact_batch.h"
#include "core/accumulate3.h"
#include "core/particle_state.h"

namespace tumbler {

//! What the wall law of a step needs besides the wall: the particles, the contact law and the
//! time step.
struct WallForceInputs {
    ParticleState& state;
    const ContactModel& model;  //!< the contact law and its wall coefficients
    double dt;                  //!< [s]
};

//! Contacts of particles [first_particle, last_particle) with `wall`, b the worker's batch.
//! note_overlap(overlap, radius, i) is called for every contact (the blow-up check). Returns
//! the first particle past that wall (a blow-up), or last_particle.
template <class Wall, class NoteOverlap>
std::int64_t wall_contacts(const Wall& wall, WallHistory& history, const WallForceInputs& in,
                           WallContactBatch& b, std::size_t first_particle,
                           std::size_t last_particle, NoteOverlap&& note_overlap) {
    ParticleState& state = in.state;
    double* force = state.force.data();
    double* torque = state.torque.data();
    const double* x = state.position.data();
    const double* v = state.velocity.data();
    const double* omega = state.angular_velocity.data();
    const double* radius = state.radius.data();
    double* spring = history.spring.data();
    std::uint8_t* spring_set = history.set.data();
    const double* mass = state.mass.data();
    const std::int32_t* material = state.material.data();
    const double* inv_inertia = state.inv_inertia.data();
    const double inv_dt = 1.0 / in.dt;
    std::uint8_t* touching = b.touching.data();
    const std::int64_t end = static_cast<std::int64_t>(last_particle);
    std::int64_t outside = end;
    for (std::size_t first = first_particle; first < last_particle;
         first += WallContactBatch::kCapacity) {
        const std::size_t m = std::min(WallContactBatch::kCapacity, last_particle - first);
        // 1. Which particles of the block touch (vectorised), and their indices; the first
        // particle past the wall (a blow-up).
        outside = std::min(outside, wall.check_block(first, m, x, radius, touching, end));
        // The touching ones' indices, and a spring is forgotten when its contact ends: eight
        // particles (flags of 0 or 1) at a time, since most groups of the bed's interior have
        // neither contact nor spring.
        std::size_t count = 0;
        for (std::size_t group = 0; group < m; group += 8) {
            const std::size_t size = std::min<std::size_t>(8, m - group);
            std::uint64_t now = 0, before = 0;
            std::memcpy(&now, touching + group, size);
            std::memcpy(&before, spring_set + first + group, size);
            if (now != 0)
                for (std::size_t k = group; k < group + size; ++k) {  // branch-free compaction
                    b.index[count] = static_cast<std::int32_t>(first + k);
                    count += touching[k];
                }
            for (std::uint64_t ended = before & ~now; ended != 0; ended &= ended - 1) {
                const std::size_t i = first + group + __builtin_ctzll(ended) / 8;
                std::fill(spring + 3 * i, spring + 3 * i + 3, 0.0);
            }
            std::memcpy(spring_set + first + group, touching + group, size);
        }
        // 2. Kinematics and the law over the touching ones (vectorised).
        wall.kinematics(b, count, x, v, omega, radius);
        for (std::size_t k = 0; k < count; ++k) {
            const std::int32_t i = b.index[k];
            const double* s = spring + 3 * i;
            b.sx[k] = s[0];
            b.sy[k] = s[1];
            b.sz[k] = s[2];
            // The wall's inertia is infinite: the particle's own caps the rolling resistance.
            b.stop_rate[k] = inv_dt / inv_inertia[i];
        }
        in.model.evaluate_walls(b, count, ParticleMaterials{mass, radius, material},
                                ParticleArrays{nullptr, omega, radius, nullptr},
                                wall_index(Wall::kId), in.dt);
        // 3. Back into the particles' forces, torques and springs.
        for (std::size_t k = 0; k < count; ++k) {
            const std::int32_t i = b.index[k];
            accumulate3<false>(force + 3 * i, b.fx.data(), b.fy.data(), b.fz.data(), k);
            accumulate3<false>(torque + 3 * i, b.tx.data(), b.ty.data(), b.tz.data(), k);
            spring[3 * i] = b.sx[k];
            spring[3 * i + 1] = b.sy[k];
            spring[3 * i + 2] = b.sz[k];
            note_overlap(b.overlap[k], radius[i], i);
        }
    }
    return outside;
}

}  // namespace tumbler
