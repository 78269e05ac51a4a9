//! The time-step loop: kicks, drifts, neighbour rebuilds and forces, shared among OpenMP
//! workers without atomics. Each worker owns a range of particles (kicks, drifts, walls) and a
//! range of Verlet rows (pair forces); with more than one worker, pair forces go to per-worker
//! buffers that are summed in a fixed order, so a run is bitwise reproducible for a given
//! thread count.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/rows4.h"
#include "core/tsan.h"
#include "engine/engine.h"
#include "integrate/velocity_verlet.h"

#ifdef TUMBLER_HAVE_OPENMP
#include <omp.h>
#endif

namespace tumbler {

namespace {
double seconds_since(std::chrono::steady_clock::time_point& mark) {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - mark).count();
    mark = now;
    return s;
}

//! OS threads for a team of `wanted`: never more than the cores this process may use. More
//! threads than cores only makes the workers' barriers wait for descheduled threads (1000
//! threads on 2 cores: minutes for 50 steps); with fewer threads than workers each thread runs
//! several workers' shares, so the results do not change (see Team).
int os_threads(int wanted) {
#ifdef TUMBLER_HAVE_OPENMP
    static const int cores = std::max(1, omp_get_num_procs());
    return std::max(1, std::min(wanted, cores));
#else
    (void)wanted;
    return 1;
#endif
}

//! This thread's place in the team and the team's size. OpenMP may give fewer threads than
//! asked (nested regions, thread limits): each thread then runs several workers' shares, so the
//! physics never depends on how many threads actually came.
struct Team {
    int me = 0, size = 1;
    Team() {
#ifdef TUMBLER_HAVE_OPENMP
        me = omp_get_thread_num();
        size = omp_get_num_threads();
#endif
    }
};

//! dst[0..3) += (x[k], y[k], z[k]), or -= with Subtract: the scatter's read-modify-write of
//! one 3-vector. With SSE2 as one 16-byte and one 8-byte access instead of three 8-byte ones:
//! the scatter is bound by its stores. The same additions, so the same results.
template <bool Subtract>
inline void accumulate3(double* dst, const double* x, const double* y, const double* z,
                        std::size_t k) {
#if defined(__SSE2__)
    const __m128d xy = _mm_loadh_pd(_mm_load_sd(x + k), y + k);
    const __m128d zz = _mm_load_sd(z + k);
    const __m128d old_xy = _mm_loadu_pd(dst), old_z = _mm_load_sd(dst + 2);
    if constexpr (Subtract) {
        _mm_storeu_pd(dst, _mm_sub_pd(old_xy, xy));
        _mm_store_sd(dst + 2, _mm_sub_sd(old_z, zz));
    } else {
        _mm_storeu_pd(dst, _mm_add_pd(old_xy, xy));
        _mm_store_sd(dst + 2, _mm_add_sd(old_z, zz));
    }
#else
    if constexpr (Subtract) {
        dst[0] -= x[k];
        dst[1] -= y[k];
        dst[2] -= z[k];
    } else {
        dst[0] += x[k];
        dst[1] += y[k];
        dst[2] += z[k];
    }
#endif
}

template <class Report>
void note_overlap(double overlap, double r_small, double limit, std::int32_t i, std::int32_t j,
                  Report& report) {
    if (!(overlap > limit * r_small)) return;
    const double ratio = overlap / r_small;
    if (ratio > report.worst_overlap) {
        report.worst_overlap = ratio;
        report.worst_i = i;
        report.worst_j = j;
    }
}
}  // namespace

void Engine::update_pair_coefficients() {
    const auto& offsets = verlet_.offsets();
    const auto& partners = verlet_.partners();
    const std::size_t pairs = partners.size();
    pair_row_.resize(pairs);
    for (std::size_t i = 0; i < state_.n; ++i)
        for (std::int32_t p = offsets[i]; p < offsets[i + 1]; ++p)
            pair_row_[p] = static_cast<std::int32_t>(i);
    model_.update_pairs(pair_row_.data(), partners.data(), pairs, state_.mass.data(),
                        state_.radius.data(), state_.inv_inertia.data());
    resize_scratch();
    std::size_t longest_row = 0;
    for (std::size_t i = 0; i < state_.n; ++i)
        longest_row = std::max(longest_row, static_cast<std::size_t>(offsets[i + 1] - offsets[i]));
    for (Worker& w : workers_) w.contacts.reserve(longest_row);
    balance_workers(false);
    plan_passes();
    if (workers_.size() > 1) {  // once more, with the cost of the particles shared so split
        balance_workers(true);
        plan_passes();
    }
}

void Engine::plan_passes() {
    const auto& offsets = verlet_.offsets();
    const auto& partners = verlet_.partners();
    shared_granule_.assign((state_.n + kRangeGranule - 1) / kRangeGranule, 0);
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

void Engine::balance_workers(bool with_shared) {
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
    const auto& offsets = verlet_.offsets();
    const double* x = state_.position.data();
    const double* radius = state_.radius.data();
    const double skin = verlet_.skin();
    const std::size_t n = state_.n, workers = workers_.size();
    cost_before_.resize(n + 1);  // cost of the particles [0, i)
    cost_before_[0] = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        const double reach = drum_.radius - radius[i] - skin;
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

void Engine::refresh_spring_flags() {
    const double* springs[3] = {cylinder_spring_.data(), end_spring_[0].data(),
                                end_spring_[1].data()};
    for (int wall = 0; wall < 3; ++wall) {
        spring_set_[wall].resize(state_.n);
        for (std::size_t i = 0; i < state_.n; ++i) {
            const double* s = springs[wall] + 3 * i;
            spring_set_[wall][i] = s[0] != 0.0 || s[1] != 0.0 || s[2] != 0.0;
        }
    }
    spring_flags_valid_ = true;
}

void Engine::sort_particles() {
    // new slot k <- old order[k]
    const std::vector<std::int32_t>& order =
        verlet_.cell_order(state_.position.data(), state_.radius.data(), state_.n, drum_.radius,
                           axis_, verlet_.skin());
    const std::size_t n = state_.n;
    sort_scratch_.resize(3 * n);
    auto permute3 = [&](double* a) {
        for (std::size_t k = 0; k < n; ++k)
            for (int d = 0; d < 3; ++d) sort_scratch_[3 * k + d] = a[3 * order[k] + d];
        std::copy(sort_scratch_.begin(), sort_scratch_.end(), a);
    };
    auto permute1 = [&](auto* a) {
        using T = std::remove_pointer_t<decltype(a)>;
        static_assert(sizeof(T) <= sizeof(double), "scratch holds doubles");
        T* tmp = reinterpret_cast<T*>(sort_scratch_.data());
        for (std::size_t k = 0; k < n; ++k) tmp[k] = a[order[k]];
        std::copy(tmp, tmp + n, a);
    };
    for (double* a : {state_.position.data(), state_.velocity.data(),
                      state_.angular_velocity.data(), state_.force.data(), state_.torque.data(),
                      cylinder_spring_.data(), end_spring_[0].data(), end_spring_[1].data()})
        permute3(a);
    for (double* a : {state_.radius.data(), state_.mass.data(), state_.inv_mass.data(),
                      state_.inv_inertia.data()})
        permute1(a);
    for (auto& flags : spring_set_) permute1(flags.data());
    permute1(state_.species.data());
    permute1(state_.image.data());
    permute1(state_.id.data());
    pack_rows4(state_.position.data(), state_.radius.data(), 0, n, packed_.data());
}

void Engine::resize_scratch() {
    std::size_t workers = static_cast<std::size_t>(options_.threads);
#ifndef TUMBLER_HAVE_OPENMP
    workers = 1;
#endif
    workers = std::max<std::size_t>(1, std::min(workers, std::max<std::size_t>(1, state_.n)));
    workers_.resize(workers);
    if (pairs_done_count_ != workers) {  // never during a run: the worker count is fixed then
        pairs_done_ = std::make_unique<Epoch[]>(workers);
        for (std::size_t t = 0; t < workers; ++t) pairs_done_[t].value.store(-1);
        pairs_done_count_ = workers;
    }
    for (std::size_t t = 0; t + 1 < workers; ++t) {  // the last worker never has a halo
        Worker& w = workers_[t];
        if (w.halo_stamp.size() != state_.n) {
            w.halo_values.assign(6 * state_.n, 0.0);
            w.halo_slot.assign(state_.n, 0);
            w.halo_stamp.assign(state_.n, 0);
            w.halo.reserve(state_.n);
            w.stamp = 0;
        }
    }
}

void Engine::prepare() {
    if (!spring_flags_valid_) refresh_spring_flags();
    if (!list_valid_) rebuild_list();
    if (workers_.empty() || workers_.back().end != state_.n) rebuild_list();
    packed_.resize(4 * state_.n);  // the pair sweep's copy of the positions, refreshed each drift
    pack_rows4(state_.position.data(), state_.radius.data(), 0, state_.n, packed_.data());
    if (!forces_valid_) {
        const int workers = static_cast<int>(workers_.size());
        const std::int64_t epoch = next_epoch_++;
        const int team_size = os_threads(workers);
        TUMBLER_TSAN_FORK();
#pragma omp parallel num_threads(team_size) if (team_size > 1)
        {
            TUMBLER_TSAN_REGION_BEGIN();
            const Team team;
            // With fewer threads than workers, a thread runs its workers in increasing order,
            // so the earlier workers a pass waits for are done or on other threads.
            for (int t = team.me; t < workers; t += team.size)
                force_pass(t, kForcesOnly, epoch, step_);
            TUMBLER_TSAN_REGION_END();
        }
        TUMBLER_TSAN_JOIN();
        long bad = -1;
        merge_thread_reports(step_ & 1, &bad);  // the set-up checks have already vetted this state
        forces_valid_ = true;
    }
}

void Engine::step(std::int64_t n) {
    if (n < 0) throw std::invalid_argument("number of steps must be >= 0");
    if (state_.n == 0 || n == 0) {
        time_ += static_cast<double>(n) * dt_;
        step_ += n;
        return;
    }
    prepare();
    const int workers = static_cast<int>(workers_.size());
    if (team_.workers() != workers) team_.reset(workers, options_.adaptive_threads);
    for (std::int64_t done = 0; done < n;) {
        std::int64_t chunk = 0;
        const int threads = team_.next(n - done, &chunk);
        const auto start = std::chrono::steady_clock::now();
        long bad = -1;
        const bool failed = run_steps(chunk, threads, &bad);
        const std::chrono::duration<double> wall = std::chrono::steady_clock::now() - start;
        team_.record(chunk, wall.count());
        (threads == 1 ? steps_single_thread_ : steps_full_team_) += chunk;
        done += chunk;
        if (failed) raise_blow_up(bad);
    }
}

bool Engine::run_steps(std::int64_t n, int threads, long* bad) {
    const int workers = static_cast<int>(workers_.size());
    const double skin = verlet_.skin();  // the list is valid (prepare): built with skin()
    row_blocks_.resize(workers_.size());
    // Epochs of this run's steps, above every epoch stored before.
    const std::int64_t first_epoch = next_epoch_;
    next_epoch_ += n;
    const std::int64_t first_step = step_;
    std::int64_t done = n;  // steps done (fewer after a blow-up)
    const int team_size = os_threads(threads);
    TUMBLER_TSAN_FORK();
#pragma omp parallel num_threads(team_size) if (team_size > 1)
    {
        TUMBLER_TSAN_REGION_BEGIN();
        const Team team;
        const bool timer = team.me == 0;
        PhaseTimes& clock = phase_times_;
        auto mark = std::chrono::steady_clock::now();
        // Each thread counts the steps itself: with one barrier per step, no thread may
        // write a shared counter that another still reads.
        for (std::int64_t s = 0; s < n; ++s) {
            const std::int64_t step = first_step + s;
            // A step's first half (kick, drift) was done by the previous step's pass.
            if (s == 0) {
                for (int t = team.me; t < workers; t += team.size) {
                    auto begin = std::chrono::steady_clock::now();
                    kick_drift(t, step);
                    workers_[t].busy[0] += seconds_since(begin);
                }
                TUMBLER_TSAN_BARRIER_BEFORE();
#pragma omp barrier
                TUMBLER_TSAN_BARRIER_AFTER();
                if (timer) clock.first_kick += seconds_since(mark);
            }
            // Every thread reads the same flags (written before the barrier), so all agree.
            const bool sort = options_.sort_every > 0 && step % options_.sort_every == 0;
            bool rebuild = sort;
            for (const Worker& w : workers_) rebuild = rebuild || w.moved_far[step & 1];
            if (rebuild) {
                TUMBLER_TSAN_BARRIER_BEFORE();
#pragma omp single
                {
                    if (sort) sort_particles();
                    verlet_.begin_build(state_.position.data(), state_.radius.data(), state_.n,
                                        drum_.radius, axis_, skin);
                    TUMBLER_TSAN_BARRIER_BEFORE();
                }
                TUMBLER_TSAN_BARRIER_AFTER();
                // The rows in equal shares of particles (the list does not depend on the split).
                for (int t = team.me; t < workers; t += team.size) {
                    RowBlock& rows = workers_[t].rows;
                    rows.first = state_.n * static_cast<std::size_t>(t) / workers;
                    rows.last = state_.n * static_cast<std::size_t>(t + 1) / workers;
                    verlet_.build_rows(rows);
                }
                TUMBLER_TSAN_BARRIER_BEFORE();
#pragma omp barrier
                TUMBLER_TSAN_BARRIER_AFTER();
                TUMBLER_TSAN_BARRIER_BEFORE();
#pragma omp single
                {
                    for (int t = 0; t < workers; ++t) row_blocks_[t] = &workers_[t].rows;
                    verlet_.finish_build(row_blocks_.data(), row_blocks_.size());
                    update_pair_coefficients();
                    TUMBLER_TSAN_BARRIER_BEFORE();
                }
                TUMBLER_TSAN_BARRIER_AFTER();
                if (timer) clock.neighbor += seconds_since(mark);
            }
            const bool last = s + 1 == n;
            for (int t = team.me; t < workers; t += team.size)
                force_pass(t, last ? kEndStep : kEndStepAndStartNext, first_epoch + s, step);
            if (timer) clock.pass += seconds_since(mark);
            TUMBLER_TSAN_BARRIER_BEFORE();
#pragma omp barrier
            TUMBLER_TSAN_BARRIER_AFTER();
            // Every thread reads the same reports, so all leave at the same step.
            const bool failed = failed_in(static_cast<int>(step & 1));
            if (timer) clock.sync += seconds_since(mark);
            if (failed) {
                if (timer) done = s + 1;
                break;
            }
        }
        TUMBLER_TSAN_REGION_END();
    }
    TUMBLER_TSAN_JOIN();
    for (std::int64_t s = 0; s < done; ++s) time_ += dt_;  // as step by step, to the last bit
    step_ += done;
    phase_times_.steps += done;
    return merge_thread_reports(static_cast<int>((step_ - 1) & 1), bad);
}

void Engine::kick_drift(int t, std::int64_t step) {
    Worker& w = workers_[t];
    w.moved_far[step & 1] = false;
    // A non-finite position from this drift is reported by the step's pass (force_pass): a
    // later drift would show it again only within the same call, and along a periodic axis
    // nothing else sees it (a run of one-step calls never failed).
    w.first_drift_bad = start_step<false>(w, w.begin, w.end, step);
}

template <bool kEndPreviousStep>
long Engine::start_step(Worker& w, std::size_t first, std::size_t last, std::int64_t starts) {
    // Also clears the forces.
    double fastest2 = 0.0;
    const long bad = kick_and_drift<kEndPreviousStep>(state_, gravity_.data(), dt_, axis_, first,
                                                      last, fastest2);
    pack_rows4(state_.position.data(), state_.radius.data(), first, last, packed_.data());
    if (may_have_moved_far(w, last, starts, fastest2) &&
        verlet_.needs_rebuild(state_.position.data(), first, last, axis_))
        w.moved_far[starts & 1] = true;
    return bad;
}

bool Engine::may_have_moved_far(Worker& w, std::size_t last, std::int64_t starts, double fastest2) {
    if (verlet_.size() < last) return true;  // no list for these particles: check exactly
    DriftBound& d = w.drift;
    if (d.build != verlet_.builds()) {
        d = DriftBound{verlet_.builds(), starts, 0.0, 0.0};
    } else if (d.step != starts) {  // the drift of step d.step is complete
        d.past += std::sqrt(d.fastest2) * dt_;
        d.step = starts;
        d.fastest2 = 0.0;
    }
    d.fastest2 = std::max(d.fastest2, fastest2);
    // A particle moved at most past + |v| dt since the build. The margin covers the rounding
    // of the drifts and of the check's own differences (relative 1e-12 or less).
    constexpr double kMargin = 0.999;
    return d.past + std::sqrt(fastest2) * dt_ > kMargin * 0.5 * verlet_.skin();
}

namespace {
//! A cheap clock for splitting one pass's time among its parts (a few reads per segment).
std::uint64_t ticks_now() {
#if defined(__x86_64__) || defined(__i386__)
    return __builtin_ia32_rdtsc();
#else
    return static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
#endif
}
}  // namespace

void Engine::force_pass(int t, FinishMode mode, std::int64_t epoch, std::int64_t step) {
    Worker& w = workers_[t];
    auto clock = std::chrono::steady_clock::now();
    std::fill(w.ticks, w.ticks + 3, 0);
    ++w.stamp;
    w.halo.clear();
    // The report and the flag of this step's parity: a worker running ahead into the next
    // step must not change what a slower thread still reads for this one (there is one
    // barrier per step, after the passes).
    w.pass_step = step;
    w.now() = Report{};
    if (w.first_drift_bad >= 0) {  // from the run's first drift (kick_drift): this step's
        w.now().bad = w.first_drift_bad;
        w.first_drift_bad = -1;
    }
    if (mode == kEndStepAndStartNext) w.moved_far[(step + 1) & 1] = false;
    if (mode == kForcesOnly) {  // otherwise the kicks and drifts have cleared them
        std::fill(state_.force.data() + 3 * w.begin, state_.force.data() + 3 * w.end, 0.0);
        std::fill(state_.torque.data() + 3 * w.begin, state_.torque.data() + 3 * w.end, 0.0);
    }
    w.finished = w.begin;
    bool published = false;
    const auto publish = [&] {
        if (published) return;
        pairs_done_[t].value.store(epoch, std::memory_order_release);
        published = true;
    };
    // The rows that fill the next worker's halo first, then the rest in increasing order.
    sweep_rows(w, w.tail_first, w.end, [](std::size_t) {});
    if (w.publish_row <= w.begin) publish();
    sweep_rows(w, w.begin, w.tail_first, [&](std::size_t swept) {
        if (swept >= w.publish_row) publish();
        // Particles [begin, swept) have all their pair forces, in whole granules.
        finish_ready(w, swept / kRangeGranule * kRangeGranule, mode, false);
    });
    publish();
    finish_ready(w, w.end, mode, false);
    double seconds = seconds_since(clock);  // split among the parts below
    if (t > 0) {
        // The earlier workers' sweeps read the shared particles and fill their halos.
        for (int u = 0; u < t; ++u) wait_for_pairs(u, epoch);
        clock = std::chrono::steady_clock::now();
        const auto lap = ticks_now();
        add_halos(t);
        w.ticks[2] += ticks_now() - lap;
        w.finished = w.begin;
        finish_ready(w, w.end, mode, true);
        seconds += seconds_since(clock);
    }
    // The pass's busy time, split among pairs, walls and integration by their cycles.
    const double total = static_cast<double>(w.ticks[0] + w.ticks[1] + w.ticks[2]);
    if (total > 0.0)
        for (int k = 0; k < 3; ++k)
            w.busy[1 + k] += seconds * static_cast<double>(w.ticks[k]) / total;
}

template <class AfterSegment>
void Engine::sweep_rows(Worker& w, std::size_t first_row, std::size_t last_row,
                        AfterSegment&& after_segment) {
    const double limit = options_.max_overlap_fraction;
    const auto& offsets = verlet_.offsets();
    ContactBatch& b = w.contacts;
    const auto coincident = [&](std::int32_t i, std::int32_t j) {  // no normal exists
        note_overlap(std::numeric_limits<double>::infinity(), 1.0, limit, i, j, w.now());
    };
    // Segments of rows with at most `capacity` list pairs, so a segment's contacts always fit
    // the batch and the sweep needs no capacity check (the capacity covers the longest row).
    // One flat sweep over a segment's pairs: rows hold about four pairs, and a loop per row
    // would mispredict its exit at every row.
    const std::size_t capacity = b.capacity();
    for (std::size_t first = first_row; first < last_row;) {
        const auto lap = ticks_now();
        std::size_t last = first + 1;
        while (last < last_row &&
               static_cast<std::size_t>(offsets[last + 1] - offsets[first]) <= capacity)
            ++last;
        const std::size_t count =
            find_touching_pairs(packed_.data(), pair_row_.data(), verlet_.partners().data(),
                                offsets[first], offsets[last], axis_, b, coincident);
        b.count = count;
        flush_contacts(w);
        w.ticks[0] += ticks_now() - lap;
        after_segment(last);
        first = last;
    }
}

void Engine::flush_contacts(Worker& w) {
    double* force = state_.force.data();
    double* torque = state_.torque.data();
    const double* radius = state_.radius.data();
    const std::int32_t own_end = static_cast<std::int32_t>(w.end);
    ContactBatch& b = w.contacts;
    const std::size_t count = b.count;
    b.count = 0;
    // 2. The contact law over the batch (vectorised).
    const double limit = options_.max_overlap_fraction;
    const double worst_excess =
        model_.evaluate_pairs(b, count, state_.velocity.data(), state_.angular_velocity.data(),
                              state_.radius.data(), dt_, limit);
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
            note_overlap(overlap, std::min(ri, rj), limit, bi[k], bj[k], w.now());
        }
    }
}

void Engine::add_halos(int t) {
    Worker& w = workers_[t];
    double* force = state_.force.data();
    double* torque = state_.torque.data();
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

void Engine::wait_for_pairs(int u, std::int64_t epoch) const {
    while (pairs_done_[u].value.load(std::memory_order_acquire) < epoch) {
#if defined(__x86_64__) || defined(__i386__)
        __builtin_ia32_pause();
#endif
    }
}

std::int64_t Engine::wall_contacts(Worker& w, std::size_t first_particle, std::size_t last_particle,
                                   int wall, double* spring, std::uint8_t* spring_set) {
    double* force = state_.force.data();
    double* torque = state_.torque.data();
    const double* x = state_.position.data();
    const double* v = state_.velocity.data();
    const double* omega = state_.angular_velocity.data();
    const double* radius = state_.radius.data();
    const double limit = options_.max_overlap_fraction;
    const double* mass = state_.mass.data();
    const double* inv_inertia = state_.inv_inertia.data();
    const double inv_dt = 1.0 / dt_;
    WallContactBatch& b = w.walls;
    std::uint8_t* touching = b.touching.data();
    const std::int64_t end = static_cast<std::int64_t>(last_particle);
    const double r_d2 = drum_.radius * drum_.radius;
    std::int64_t outside = end;
    for (std::size_t first = first_particle; first < last_particle;
         first += WallContactBatch::kCapacity) {
        const std::size_t m = std::min(WallContactBatch::kCapacity, last_particle - first);
        // 1. Which particles of the block touch (vectorised), and their indices; the first
        // particle past the wall (a blow-up).
        std::int64_t past = end;
        if (wall < 0) {
#pragma omp simd reduction(min : past)
            for (std::size_t k = 0; k < m; ++k) {
                const std::size_t i = first + k;
                const double rho2 = x[3 * i] * x[3 * i] + x[3 * i + 1] * x[3 * i + 1];
                touching[k] = cylinder_.touches(rho2, radius[i]);
                past = std::min(past, rho2 > r_d2 ? static_cast<std::int64_t>(i) : end);
            }
        } else {
#pragma omp simd reduction(min : past)
            for (std::size_t k = 0; k < m; ++k) {
                const std::size_t i = first + k;
                touching[k] = end_walls_.touches(wall, x[3 * i + 2], radius[i]);
                past = std::min(past, end_walls_.overlap(wall, x[3 * i + 2], 0.0) > 0.0
                                          ? static_cast<std::int64_t>(i)
                                          : end);
            }
        }
        outside = std::min(outside, past);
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
#ifndef TUMBLER_MUTANT_SPRING_NEVER_RESET  // mutation check only (tests/mutation_check.py)
                std::fill(spring + 3 * i, spring + 3 * i + 3, 0.0);
#endif
            }
            std::memcpy(spring_set + first + group, touching + group, size);
        }
        // 2. Kinematics and the law over the touching ones (vectorised).
        if (wall < 0)
            cylinder_.kinematics(b, count, x, v, omega, radius);
        else
            end_walls_.kinematics(wall, b, count, x, v, omega, radius);
        for (std::size_t k = 0; k < count; ++k) {
            const std::int32_t i = b.index[k];
            const double* s = spring + 3 * i;
            b.sx[k] = s[0];
            b.sy[k] = s[1];
            b.sz[k] = s[2];
            // The wall's inertia is infinite: the particle's own caps the rolling resistance.
            b.stop_rate[k] = inv_dt / inv_inertia[i];
        }
        model_.evaluate_walls(b, count, mass, radius, dt_, wall >= 0);
        // 3. Back into the particles' forces, torques and springs.
        for (std::size_t k = 0; k < count; ++k) {
            const std::int32_t i = b.index[k];
            accumulate3<false>(force + 3 * i, b.fx.data(), b.fy.data(), b.fz.data(), k);
            accumulate3<false>(torque + 3 * i, b.tx.data(), b.ty.data(), b.tz.data(), k);
            spring[3 * i] = b.sx[k];
            spring[3 * i + 1] = b.sy[k];
            spring[3 * i + 2] = b.sz[k];
            note_overlap(b.overlap[k], radius[i], limit, i, -2 - wall, w.now());
        }
    }
    return outside;
}

void Engine::finish_ready(Worker& w, std::size_t limit, FinishMode mode, bool shared) {
    // Runs of whole granules of the wanted kind (the last worker's last one may be partial).
    std::size_t first = w.finished;
    while (first < limit) {
        while (first < limit && (shared_granule_[first / kRangeGranule] != 0) != shared)
            first += kRangeGranule;
        std::size_t last = first;
        while (last < limit && (shared_granule_[last / kRangeGranule] != 0) == shared)
            last += kRangeGranule;
        last = std::min(last, w.end);
        if (first < last) finish_particles(w, first, last, mode);
        first = last;
    }
    w.finished = std::max(w.finished, limit);
}

void Engine::finish_particles(Worker& w, std::size_t first, std::size_t last, FinishMode mode) {
    auto lap = ticks_now();
    std::int64_t outside =
        wall_contacts(w, first, last, -1, cylinder_spring_.data(), spring_set_[0].data());
    if (drum_.end_walls)
        for (int side = 0; side < 2; ++side)
            outside =
                std::min(outside, wall_contacts(w, first, last, side, end_spring_[side].data(),
                                                spring_set_[1 + side].data()));
    Report& report = w.now();
    if (outside < static_cast<std::int64_t>(last) && report.outside < 0)
        report.outside = static_cast<std::int32_t>(outside);  // the first found
    auto now = ticks_now();
    w.ticks[1] += now - lap;
    lap = now;
    const double* g = gravity_.data();
    if (mode == kEndStepAndStartNext) {
        // Weight, second half kick, then the next step's kick and drift.
        const long bad = start_step<true>(w, first, last, w.pass_step + 1);
        if (bad >= 0 && report.bad < 0) report.bad = bad;
    } else if (mode == kEndStep) {
        add_weight_and_half_kick<true>(state_, g, dt_, first, last);
    } else {
        add_weight_and_half_kick<false>(state_, g, dt_, first, last);
    }
    w.ticks[2] += ticks_now() - lap;
}

bool Engine::failed_in(int parity) const {
    for (const Worker& w : workers_)
        if (w.report[parity].failed()) return true;
    return false;
}

bool Engine::merge_thread_reports(int parity, long* bad_particle) {
    worst_overlap_ = 0.0;
    worst_i_ = worst_j_ = outside_ = -1;
    *bad_particle = -1;
    for (const Worker& w : workers_) {
        const Report& r = w.report[parity];
        if (r.bad >= 0 && *bad_particle < 0) *bad_particle = r.bad;
        if (r.outside >= 0 && outside_ < 0) outside_ = r.outside;
        if (r.worst_i >= 0 && r.worst_overlap > worst_overlap_) {
            worst_overlap_ = r.worst_overlap;
            worst_i_ = r.worst_i;
            worst_j_ = r.worst_j;
        }
    }
    return *bad_particle >= 0 || outside_ >= 0 || worst_i_ >= 0;
}

void Engine::raise_blow_up(long bad) const {
    if (bad >= 0) fail("particle " + std::to_string(bad) + " has a non-finite position");
    if (outside_ >= 0) {
        const double* x = state_.position.data() + 3 * outside_;
        fail("particle " + std::to_string(outside_) + " left the drum (centre at (" +
             std::to_string(x[0]) + ", " + std::to_string(x[1]) + ", " + std::to_string(x[2]) +
             ") m)");
    }
    const std::string partner = worst_j_ >= 0    ? "particle " + std::to_string(worst_j_)
                                : worst_j_ == -1 ? "the cylinder wall"
                                                 : "an end wall";
    fail("particle " + std::to_string(worst_i_) + " overlaps " + partner + " by " +
         std::to_string(100.0 * worst_overlap_) + " % of the smaller radius (limit " +
         std::to_string(100.0 * options_.max_overlap_fraction) +
         " %, max_overlap_fraction); dt or k_n may be unsuited");
}

}  // namespace tumbler
