#pragma once
//! The worker decomposition of the step loop (OpenMP, no atomics in the force sums).
//!
//! Each worker owns a contiguous range of particles, reset at each list rebuild and balanced by
//! a fixed cost model: their Verlet rows, kicks, drifts and wall contacts. Pairs are stored at
//! their smaller index, so a pair force can only fall on a later worker's particle (or, across
//! the periodic boundary, on the first worker's); such forces go to the worker's dense halo,
//! which the owner adds in worker order, so sums are in a fixed order for a given worker count.
//! The particles other workers' rows read sit in shared granules (plan_passes): their owner
//! finishes them last, after those workers have published the epoch of their sweep. The number
//! of workers is fixed by the options; how many OS threads run them (Team) never changes the
//! results.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "boundary/mesh_wall.h"
#include "contact/contact_batch.h"
#include "contact/wall_contact_batch.h"
#include "core/particle_state.h"
#include "engine/blow_up.h"
#include "neighbor/verlet_list.h"

#ifdef TUMBLER_HAVE_OPENMP
#include <omp.h>
#endif

namespace tumbler {

//! OS threads for a team of `wanted`: never more than the cores this process may use. More
//! threads than cores only makes the workers' barriers wait for descheduled threads (1000
//! threads on 2 cores: minutes for 50 steps); with fewer threads than workers each thread runs
//! several workers' shares, so the results do not change (see Team).
inline int os_threads(int wanted) {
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

//! A bound on how far a worker's particles moved since the list build `build`: the sum of the
//! fastest speed x dt over the completed drifts, and the fastest |v|^2 so far of the drift of
//! step `step` [m, m^2/s^2].
struct DriftBound {
    std::int64_t build = -1, step = 0;
    double past = 0.0, fastest2 = 0.0;

    //! False when no particle can have moved skin / 2 since build `builds`, given the fastest
    //! |v|^2 (fastest2) of some particles in the drift of step `starts`.
    bool may_exceed(std::int64_t builds, std::int64_t starts, double fastest2_now, double dt,
                    double skin) {
        if (build != builds) {
            *this = DriftBound{builds, starts, 0.0, 0.0};
        } else if (step != starts) {  // the drift of step `step` is complete
            past += std::sqrt(fastest2) * dt;
            step = starts;
            fastest2 = 0.0;
        }
        fastest2 = std::max(fastest2, fastest2_now);
        // A particle moved at most past + |v| dt since the build. The margin covers the
        // rounding of the drifts and of the check's own differences (relative 1e-12 or less).
        constexpr double kMargin = 0.999;
        return past + std::sqrt(fastest2_now) * dt > kMargin * 0.5 * skin;
    }
};

//! Busy seconds of a worker (no waits) in: a run's first kick, pair forces (the sweep, the law,
//! the scatter), wall forces, integration (kicks, drifts, the displacement check, the halos).
constexpr int kBusyPhases = 4;

//! What each worker owns and accumulates. Cache-line aligned, like Epoch and the batches'
//! buffers: what one core writes every batch never shares a line with what another core reads
//! or writes.
struct alignas(64) Worker {
    std::size_t begin = 0, end = 0;  // its particles [begin, end)
    // The halo is dense, so that its owner merges it by streaming through memory: entry s
    // is particle halo[s], whose force and torque sums are halo_values[6 s .. 6 s + 6).
    std::vector<std::int32_t> halo;         // particles in the halo this step
    std::vector<double> halo_values;        // (capacity N) x 6
    std::vector<std::int32_t> halo_slot;    // (N,) entry of particle j, valid if stamped
    std::vector<std::uint32_t> halo_stamp;  // (N,) step stamp of j's entry
    std::uint32_t stamp = 0;
    BlowUpReport report[2];      // by the parity of the step whose pass wrote it
    std::int64_t pass_step = 0;  // the step the current pass ends
    BlowUpReport& now() { return report[pass_step & 1]; }  // the current pass's
    bool moved_far[2] = {false, false};  // by the parity of the step whose drift set it
    long first_drift_bad = -1;           // a non-finite position from a run's first drift
    DriftBound drift;                    // since the last list build
    double busy[kBusyPhases] = {};       // seconds (Engine::worker_busy)
    std::uint64_t ticks[3] = {};         // cycles of one pass in pairs, walls, integration
    // The pass plan (plan_passes): rows [tail_first, end) read other workers' particles
    // and are swept first; once rows [begin, publish_row) are swept too, the halos are
    // complete and the epoch is published.
    std::size_t tail_first = 0, publish_row = 0;
    std::size_t finished = 0;       // the pass has finished the particles [begin, finished)
    RowBlock rows;                  // its share of a Verlet list build
    ContactBatch contacts;          // this worker's touching pairs of the current step
    WallContactBatch walls;         // and wall contacts, one block of particles at a time
    MeshFrame mesh_frame;           // the mesh wall at the step being evaluated
    std::int64_t mesh_dropped = 0;  // mesh contacts beyond TriangleMesh::kMaxContacts
};

class Workers {
  public:
    //! Worker ranges start at multiples of this many particles: 8 x 3 doubles = 3 cache lines.
    static constexpr std::size_t kRangeGranule = 8;

    //! At each list rebuild: as many workers as `threads` (at most one per particle), their
    //! halos and batches sized, their ranges balanced and their passes planned.
    void plan(const VerletList& verlet, const ParticleState& state, double drum_radius,
              int threads);

    std::size_t size() const { return workers_.size(); }
    bool empty() const { return workers_.empty(); }
    Worker& operator[](std::size_t t) { return workers_[t]; }
    const Worker& operator[](std::size_t t) const { return workers_[t]; }
    const Worker& at(std::size_t t) const { return workers_.at(t); }
    Worker& back() { return workers_.back(); }
    auto begin() { return workers_.begin(); }
    auto end() { return workers_.end(); }
    auto begin() const { return workers_.begin(); }
    auto end() const { return workers_.end(); }

    //! True if another worker's rows read particle i's granule (i a multiple of kRangeGranule).
    bool shared(std::size_t i) const { return shared_granule_[i / kRangeGranule] != 0; }
    //! Add the halos of the workers before t to worker t's particles, in worker order.
    void add_halos(int t, double* force, double* torque) const;
    //! Worker t's pair sweep of `epoch` is done: its halo is complete.
    void publish(int t, std::int64_t epoch) {
        pairs_done_[t].value.store(epoch, std::memory_order_release);
    }
    void wait_for(int u, std::int64_t epoch) const;
    //! Worker t's Verlet list pairs.
    std::size_t list_pairs(std::size_t t, const VerletList& verlet) const;
    //! True if a worker reported a blow-up in the last step of this parity.
    bool failed_in(int parity) const {
        for (const Worker& w : workers_)
            if (w.report[parity].failed()) return true;
        return false;
    }
    //! The workers' reports of that step, merged in worker order.
    BlowUpReport merged_reports(int parity) const {
        BlowUpReport merged;
        for (const Worker& w : workers_) merged.absorb(w.report[parity]);
        return merged;
    }

  private:
    void resize(int threads, std::size_t n);
    //! Split the particles into the workers' ranges by a fixed cost model.
    void balance(const VerletList& verlet, const ParticleState& state, double drum_radius,
                 bool with_shared);
    //! Which granules other workers read, and each worker's pre-swept tail.
    void plan_passes(const VerletList& verlet, std::size_t n);

    std::vector<Worker> workers_;
    std::vector<double> cost_before_;  // balance model: cost of the particles [0, i)
    std::vector<double> shared_cost_;  // and of each worker's shared particles
    //! Per granule of kRangeGranule particles: 1 if another worker's rows read one of them
    //! (its forces get halo contributions, and it may move only after that worker's sweep).
    std::vector<std::uint8_t> shared_granule_;
    //! Per worker: the epoch (a step number that never repeats) of its last finished pair
    //! sweep, published for the later workers (force_pass).
    struct alignas(64) Epoch {
        std::atomic<std::int64_t> value{-1};
    };
    std::unique_ptr<Epoch[]> pairs_done_;
    std::size_t pairs_done_count_ = 0;
};

}  // namespace tumbler
