#include "engine/workers.h"

namespace tumbler {

void Workers::resize(int threads, std::size_t n) {
    std::size_t workers = static_cast<std::size_t>(threads);
#ifndef TUMBLER_HAVE_OPENMP
    workers = 1;
#endif
    workers = std::max<std::size_t>(1, std::min(workers, std::max<std::size_t>(1, n)));
    workers_.resize(workers);
    if (pairs_done_count_ != workers) {  // never during a run: the worker count is fixed then
        pairs_done_ = std::make_unique<Epoch[]>(workers);
        for (std::size_t t = 0; t < workers; ++t) pairs_done_[t].value.store(-1);
        pairs_done_count_ = workers;
    }
    for (std::size_t t = 0; t + 1 < workers; ++t) {  // the last worker never has a halo
        Worker& w = workers_[t];
        if (w.halo_stamp.size() != n) {
            w.halo_values.assign(6 * n, 0.0);
            w.halo_slot.assign(n, 0);
            w.halo_stamp.assign(n, 0);
            w.halo.reserve(n);
            w.stamp = 0;
        }
    }
}

void Workers::plan(const VerletList& verlet, const ParticleState& state, double drum_radius,
                   int threads) {
    const auto& offsets = verlet.offsets();
    resize(threads, state.n);
    std::size_t longest_row = 0;
    for (std::size_t i = 0; i < state.n; ++i)
        longest_row = std::max(longest_row, static_cast<std::size_t>(offsets[i + 1] - offsets[i]));
    for (Worker& w : workers_) w.contacts.reserve(longest_row);
    balance(verlet, state, drum_radius, false);
    plan_passes(verlet, state.n);
    if (workers_.size() > 1) {  // once more, with the cost of the particles shared so split
        balance(verlet, state, drum_radius, true);
        plan_passes(verlet, state.n);
    }
}

void Workers::plan_passes(const VerletList& verlet, std::size_t n) {
    const auto& offsets = verlet.offsets();
    const auto& partners = verlet.partners();
    shared_granule_.assign((n + kRangeGranule - 1) / kRangeGranule, 0);
    for (Worker& w : workers_) {
        // A pair is stored at its smaller index, so the rows that read other workers'
        // particles read later ones. With spatially sorted particles they sit at the range's
        // end (the next worker's side) and, along a periodic axis, at its start (the last
        // worker's side). The end ones are swept first, so that the halos are complete early.
        const std::size_t middle = w.begin + (w.end - w.begin) / 2;
        std::size_t first_outer_late = w.end;
        for (std::size_t i = w.begin; i < w.end; ++i) {
            bool outer = false;
            for (std::int32_t p = offsets[i]; p < offsets[i + 1]; ++p) {
                const auto j = static_cast<std::size_t>(partners[p]);
                if (j < w.end) continue;
                shared_granule_[j / kRangeGranule] = 1;
                outer = true;
            }
            if (outer && i >= middle) first_outer_late = std::min(first_outer_late, i);
        }
        w.tail_first = first_outer_late == w.end  // else from the start of its granule
                           ? w.end
                           : std::max(w.begin, first_outer_late / kRangeGranule * kRangeGranule);
        w.publish_row = w.begin;
        for (std::size_t i = w.begin; i < w.tail_first; ++i)
            if (offsets[i + 1] > offsets[i] &&
                static_cast<std::size_t>(partners[offsets[i + 1] - 1]) >= w.end)
                w.publish_row = i + 1;  // partners are sorted: the last one is the largest
    }
}

void Workers::balance(const VerletList& verlet, const ParticleState& state, double drum_radius,
                      bool with_shared) {
    // Balance the workers' ranges by their cost: list pairs (the pair sweep and law), plus
    // particles (kicks, drifts, the wall check), plus particles within a skin of the cylinder
    // (the wall law). Weights in units of one list pair, from the phase times per pair, per
    // particle and per wall contact on the paper's drum (docs/performance.md). A fixed model,
    // not measured times: the split, hence the summation order, must not depend on the
    // machine's load.
    // With `with_shared`, a worker's share is lowered by its particles that the current split
    // makes shared (plan_passes): their kicks write lines that another core has read.
    constexpr double kParticleCost = 1.5, kWallContactCost = 3.0;
    // (2.5 list pairs per shared particle: their kicks on the paper's drum, 2 workers.)
    constexpr double kSharedCost = 2.5;
    const auto& offsets = verlet.offsets();
    const double* x = state.position.data();
    const double* radius = state.radius.data();
    const double skin = verlet.skin();
    const std::size_t n = state.n, workers = workers_.size();
    cost_before_.resize(n + 1);  // cost of the particles [0, i)
    cost_before_[0] = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        const double reach = drum_radius - radius[i] - skin;
        const bool near = x[3 * i] * x[3 * i] + x[3 * i + 1] * x[3 * i + 1] > reach * reach;
        cost_before_[i + 1] = cost_before_[i] + static_cast<double>(offsets[i + 1] - offsets[i]) +
                              kParticleCost + (near ? kWallContactCost : 0.0);
    }
    shared_cost_.assign(workers, 0.0);
    if (with_shared)
        for (std::size_t t = 0; t < workers; ++t) {
            const Worker& w = workers_[t];
            for (std::size_t g = w.begin / kRangeGranule; g * kRangeGranule < w.end; ++g)
                shared_cost_[t] += shared_granule_[g] ? kSharedCost * kRangeGranule : 0.0;
        }
    double total = cost_before_[n];
    for (double c : shared_cost_) total += c;
    double target = 0.0;  // the prefix of particle costs at the end of worker t
    std::size_t first = 0;
    for (std::size_t t = 0; t < workers; ++t) {
        target += total / static_cast<double>(workers) - shared_cost_[t];
        // The first particle whose cost prefix reaches the worker's share, rounded to a
        // multiple of kRangeGranule particles: the workers' stretches of the (N, 3)
        // arrays then start on a cache line (their loops split no vector across two
        // lines, and no line is written by two workers). The last worker takes the rest.
        const double share = target;
        const auto begin = cost_before_.begin() + static_cast<std::ptrdiff_t>(first);
        const auto end = cost_before_.begin() + static_cast<std::ptrdiff_t>(n);
        const auto found =
            static_cast<std::size_t>(std::lower_bound(begin, end, share) - cost_before_.begin());
        const std::size_t rounded = (found + kRangeGranule / 2) / kRangeGranule * kRangeGranule;
        const std::size_t last = t + 1 == workers ? n : std::clamp(rounded, first, n);
        workers_[t].begin = first;
        workers_[t].end = last;
        first = last;
    }
}

void Workers::add_halos(int t, double* force, double* torque) const {
    const Worker& w = workers_[t];
    for (std::size_t u = 0; u < static_cast<std::size_t>(t); ++u) {
        const Worker& o = workers_[u];
        const double* values = o.halo_values.data();
        for (std::size_t slot = 0; slot < o.halo.size(); ++slot) {
            const std::int32_t k = o.halo[slot];
            if (k < static_cast<std::int32_t>(w.begin) || k >= static_cast<std::int32_t>(w.end))
                continue;
            for (int d = 0; d < 3; ++d) {
                force[3 * k + d] += values[6 * slot + d];
                torque[3 * k + d] += values[6 * slot + 3 + d];
            }
        }
    }
}

void Workers::wait_for(int u, std::int64_t epoch) const {
    while (pairs_done_[u].value.load(std::memory_order_acquire) < epoch) {
#if defined(__x86_64__) || defined(__i386__)
        __builtin_ia32_pause();
#endif
    }
}

std::size_t Workers::list_pairs(std::size_t t, const VerletList& verlet) const {
    const Worker& w = workers_.at(t);
    const auto& offsets = verlet.offsets();
    return offsets.size() > w.end ? static_cast<std::size_t>(offsets[w.end] - offsets[w.begin]) : 0;
}

}  // namespace tumbler
