//! The state the step loop starts from (prepare) and the neighbour list rebuilds: on one thread
//! (rebuild_list) or by the whole team inside the step loop (rebuild_list_in_team), with the
//! spatial sort before it and the per-pair coefficients and the workers' split after it.
#include <vector>

#include "core/rows4.h"
#include "core/tsan.h"
#include "engine/engine.h"

namespace tumbler {

void Engine::prepare() {
    walls_.prepare_flags(state_.n);
    fit_mesh_grid();
    reset_mesh_cache();  // whatever was written from outside since the last run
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
            for (int t = team.me; t < workers; t += team.size) {
                if (mesh_) workers_[t].mesh_frame = mesh_frame(mesh_pose_);
                force_pass(t, kForcesOnly, epoch, step_);
            }
            TUMBLER_TSAN_REGION_END();
        }
        TUMBLER_TSAN_JOIN();
        // The set-up checks have already vetted this state.
        blow_up_ = workers_.merged_reports(static_cast<int>(step_ & 1));
        forces_valid_ = true;
    }
}

void Engine::rebuild_list() {
    verlet_.build(state_.position.data(), state_.radius.data(), state_.n, drum_.radius, axis_,
                  skin());
    update_pair_coefficients();
    list_valid_ = true;
}

void Engine::rebuild_list_in_team(const Team& team, bool sort, double skin) {
    const int workers = static_cast<int>(workers_.size());
    TUMBLER_TSAN_BARRIER_BEFORE();
#pragma omp single
    {
        if (sort) sort_particles();
        verlet_.begin_build(state_.position.data(), state_.radius.data(), state_.n, drum_.radius,
                            axis_, skin);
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
}

void Engine::sort_particles() {
    const std::vector<std::int32_t>& order =
        verlet_.cell_order(state_.position.data(), state_.radius.data(), state_.n, drum_.radius,
                           axis_, verlet_.skin());
    sort_.apply(order, state_, walls_);
    if (model_.has_pair_history()) pair_history_.permute(order);  // the list follows the sort
    reset_mesh_cache();                                           // its rows were by the old order
    pack_rows4(state_.position.data(), state_.radius.data(), 0, state_.n, packed_.data());
}

}  // namespace tumbler
