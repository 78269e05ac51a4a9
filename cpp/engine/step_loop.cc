//! The time-step loop: the orchestration of a step among the OpenMP workers (workers.h).
//! Each worker makes one pass over its Verlet rows per step (force_pass): the pair sweep
//! (pair_forces.cc) and, once the sweep is past a block of particles, their wall forces
//! (boundary/wall_forces.h), the end of the step and the next step's kick and drift
//! (finish_particles). Forces on other workers' particles go through halos summed in a fixed
//! order, so a run is bitwise reproducible for a given thread count.
#include <algorithm>
#include <chrono>
#include <limits>
#include <type_traits>

#include "boundary/mesh_wall.h"
#include "boundary/wall_forces.h"
#include "core/rows4.h"
#include "core/tsan.h"
#include "engine/engine.h"
#include "engine/phase_clock.h"
#include "integrate/velocity_verlet.h"

namespace tumbler {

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
        const bool failed = run_steps(chunk, threads);
        const std::chrono::duration<double> wall = std::chrono::steady_clock::now() - start;
        team_.record(chunk, wall.count());
        (threads == 1 ? steps_single_thread_ : steps_full_team_) += chunk;
        done += chunk;
        if (failed) raise_blow_up();
    }
}

bool Engine::run_steps(std::int64_t n, int threads) {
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
        // Every thread advances its own copy of the mesh's pose, step by step from the same
        // start, so all agree on it without sharing a value.
        MeshPose pose = mesh_pose_;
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
                rebuild_list_in_team(team, sort, skin);
                if (timer) clock.neighbor += seconds_since(mark);
            }
            const bool last = s + 1 == n;
            // The forces of this step are those at its end (the drift is done).
            if (mesh_) mesh_->advance(pose, dt_);
            for (int t = team.me; t < workers; t += team.size) {
                if (mesh_) workers_[t].mesh_frame = mesh_frame(pose);
                force_pass(t, last ? kEndStep : kEndStepAndStartNext, first_epoch + s, step);
            }
            if (timer) clock.pass += seconds_since(mark);
            TUMBLER_TSAN_BARRIER_BEFORE();
#pragma omp barrier
            TUMBLER_TSAN_BARRIER_AFTER();
            // Every thread reads the same reports, so all leave at the same step.
            const bool failed = workers_.failed_in(static_cast<int>(step & 1));
            if (timer) clock.sync += seconds_since(mark);
            if (failed) {
                if (timer) done = s + 1;
                break;
            }
        }
        TUMBLER_TSAN_REGION_END();
    }
    TUMBLER_TSAN_JOIN();
    for (std::int64_t s = 0; s < done; ++s) {  // as step by step, to the last bit
        time_ += dt_;
        if (mesh_) mesh_->advance(mesh_pose_, dt_);
    }
    step_ += done;
    phase_times_.steps += done;
    blow_up_ = workers_.merged_reports(static_cast<int>((step_ - 1) & 1));
    return blow_up_.failed();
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
    // The exact check reads every particle's position at the build: only when the bound on
    // the drifts since then says that some particle may have moved skin / 2.
    const bool may_have_moved_far =
        verlet_.size() < last ||  // no list for these particles: check exactly
        w.drift.may_exceed(verlet_.builds(), starts, fastest2, dt_, verlet_.skin());
    if (may_have_moved_far && verlet_.needs_rebuild(state_.position.data(), first, last, axis_))
        w.moved_far[starts & 1] = true;
    return bad;
}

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
    w.now() = BlowUpReport{};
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
        workers_.publish(t, epoch);
        published = true;
    };
    // The rows that fill the next worker's halo first, then the rest in increasing order.
    sweep_rows(w, w.tail_first, w.end, [](std::size_t) {});
    if (w.publish_row <= w.begin) publish();
    sweep_rows(w, w.begin, w.tail_first, [&](std::size_t swept) {
        if (swept >= w.publish_row) publish();
        // Particles [begin, swept) have all their pair forces, in whole granules.
        finish_ready(w, swept / Workers::kRangeGranule * Workers::kRangeGranule, mode, false);
    });
    publish();
    finish_ready(w, w.end, mode, false);
    double seconds = seconds_since(clock);  // split among the parts below
    if (t > 0) {
        // The earlier workers' sweeps read the shared particles and fill their halos.
        for (int u = 0; u < t; ++u) workers_.wait_for(u, epoch);
        clock = std::chrono::steady_clock::now();
        const auto lap = ticks_now();
        workers_.add_halos(t, state_.force.data(), state_.torque.data());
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
        w.now().note_overlap(std::numeric_limits<double>::infinity(), 1.0, limit, i, j);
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
        flush_contacts(w, offsets[first], offsets[last]);
        w.ticks[0] += ticks_now() - lap;
        after_segment(last);
        first = last;
    }
}

void Engine::finish_ready(Worker& w, std::size_t limit, FinishMode mode, bool shared) {
    // Runs of whole granules of the wanted kind (the last worker's last one may be partial).
    std::size_t first = w.finished;
    while (first < limit) {
        while (first < limit && workers_.shared(first) != shared) first += Workers::kRangeGranule;
        std::size_t last = first;
        while (last < limit && workers_.shared(last) == shared) last += Workers::kRangeGranule;
        last = std::min(last, w.end);
        if (first < last) finish_particles(w, first, last, mode);
        first = last;
    }
    w.finished = std::max(w.finished, limit);
}

void Engine::finish_particles(Worker& w, std::size_t first, std::size_t last, FinishMode mode) {
    auto lap = ticks_now();
    BlowUpReport& report = w.now();
    const WallForceInputs inputs{state_, model_, dt_};
    const double limit = options_.max_overlap_fraction;
    std::int64_t outside = static_cast<std::int64_t>(last);
    // Each configured wall in turn (a compile-time list: DrumWalls::for_each).
    walls_.for_each([&](const auto& wall, WallHistory& history) {
        constexpr WallId kId = std::decay_t<decltype(wall)>::kId;
        const auto note = [&](double overlap, double r, std::int32_t i) {
            report.note_overlap(overlap, r, limit, i, kId);
        };
        outside =
            std::min(outside, wall_contacts(wall, history, inputs, w.walls, first, last, note));
    });
    if (mesh_) {
        const auto note = [&](double overlap, double r, std::int32_t i) {
            report.note_overlap(overlap, r, limit, i, WallId::kMesh);
        };
        w.mesh_dropped += mesh_wall_forces(mesh_->mesh(), w.mesh_frame, inputs, w.walls,
                                           mesh_cache_, first, last, note);
    }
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

}  // namespace tumbler
