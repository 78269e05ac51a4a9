//! Pair forces: the per-pair coefficients set at each list rebuild, and the contact law over a
//! worker's batch of touching pairs with the scatter of its forces (pairs found by the sweep,
//! Engine::sweep_rows in step_loop.cc).
#include <algorithm>
#include <cmath>

#include "core/accumulate3.h"
#include "engine/engine.h"

namespace tumbler {

void Engine::update_pair_coefficients() {
    const auto& offsets = verlet_.offsets();
    const auto& partners = verlet_.partners();
    const std::size_t pairs = partners.size();
    pair_row_.resize(pairs);
    for (std::size_t i = 0; i < state_.n; ++i)
        for (std::int32_t p = offsets[i]; p < offsets[i + 1]; ++p)
            pair_row_[p] = static_cast<std::int32_t>(i);
    // The springs follow the pairs to the new list (a law without history keeps none).
    if (model_.has_pair_history())
        pair_history_.carry_over(offsets.data(), partners.data(), state_.n);
    else
        pair_history_.clear();
    model_.update_pairs(pair_row_.data(), partners.data(), pairs,
                        {state_.mass.data(), state_.radius.data(), state_.material.data()},
                        state_.inv_inertia.data());
    workers_.plan(verlet_, state_, drum_.radius, options_.threads);
}

void Engine::flush_contacts(Worker& w, std::int32_t first_pair, std::int32_t last_pair) {
    double* force = state_.force.data();
    double* torque = state_.torque.data();
    const double* radius = state_.radius.data();
    const std::int32_t own_end = static_cast<std::int32_t>(w.end);
    ContactBatch& b = w.contacts;
    const std::size_t count = b.count;
    b.count = 0;
    // 2. The contact law over the batch (vectorised).
    const double limit = options_.max_overlap_fraction;
    const ParticleArrays particles{state_.velocity.data(), state_.angular_velocity.data(),
                                   state_.radius.data(), state_.inv_inertia.data()};
    const double worst_excess = model_.evaluate_pairs(
        b, count, particles, dt_, limit, pair_history_.springs(), first_pair, last_pair);
    // 3. Scatter in contact order (fixed by the sorted list): deterministic sums. Everything
    // the loop reads is held in locals, so that its stores cannot be taken to alias them.
    const std::int32_t* bi = b.i.data();
    const std::int32_t* bj = b.j.data();
    const double *fx = b.fx.data(), *fy = b.fy.data(), *fz = b.fz.data();
    const double *tix = b.tix.data(), *tiy = b.tiy.data(), *tiz = b.tiz.data();
    const double *tjx = b.tjx.data(), *tjy = b.tjy.data(), *tjz = b.tjz.data();
    double* halo_values = w.halo_values.data();
    std::int32_t* halo_slot = w.halo_slot.data();
    std::uint32_t* halo_stamp = w.halo_stamp.data();
    const std::uint32_t stamp = w.stamp;
    for (std::size_t k = 0; k < count; ++k) {
        const std::int32_t i = bi[k], j = bj[k];
        accumulate3<false>(force + 3 * i, fx, fy, fz, k);
        accumulate3<false>(torque + 3 * i, tix, tiy, tiz, k);
        double* fj = force + 3 * j;
        double* tj = torque + 3 * j;
        if (j >= own_end) {  // another worker's particle: into the halo
            if (halo_stamp[j] != stamp) {
                halo_stamp[j] = stamp;
                halo_slot[j] = static_cast<std::int32_t>(w.halo.size());
                w.halo.push_back(j);
                std::fill(halo_values + 6 * halo_slot[j], halo_values + 6 * halo_slot[j] + 6, 0.0);
            }
            fj = halo_values + 6 * halo_slot[j];
            tj = fj + 3;
        }
        accumulate3<true>(fj, fx, fy, fz, k);
        accumulate3<false>(tj, tjx, tjy, tjz, k);
    }
    if (worst_excess > 0.0) {  // rare: only a run about to fail gets here
        for (std::size_t k = 0; k < count; ++k) {
            const double ri = radius[bi[k]], rj = radius[bj[k]];
            const double overlap = ri + rj - centre_distance(b.dx[k], b.dy[k], b.dz[k]);
            w.now().note_overlap(overlap, std::min(ri, rj), limit, bi[k], bj[k]);
        }
    }
}

}  // namespace tumbler
