#pragma once
//! The DEM engine: particle state, drum boundaries, neighbour list and the time-step loop.
//! Units: SI (m, s, kg, rad). Nothing here knows about Python.
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "boundary/cylinder_wall.h"
#include "boundary/periodic_axis.h"
#include "contact/contact_batch.h"
#include "contact/contact_model.h"
#include "core/contact_params.h"
#include "core/particle_state.h"
#include "engine/team_chooser.h"
#include "neighbor/touching_pairs.h"
#include "neighbor/verlet_list.h"

namespace tumbler {

//! A run that blew up: NaN, a particle outside the drum, or an overlap above the limit.
class SimulationError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

struct DrumGeometry {
    double radius = 0.035;   //!< R_d [m]
    double length = 0.025;   //!< L [m]
    double omega = 0.0;      //!< [rad/s], > 0 counter-clockwise seen from +z
    bool end_walls = false;  //!< false: periodic along z (the paper's setup)
};

struct EngineOptions {
    double skin = -1.0;  //!< Verlet skin [m]; < 0: 0.2 x the smallest radius
    double dt_fraction = defaults::kDtFraction;  //!< automatic dt = dt_fraction x contact time
    //! overlap / smaller radius that counts as a blow-up
    double max_overlap_fraction = defaults::kMaxOverlapFraction;
    int threads = 1;
    //! Reorder particles in memory by cell every this many steps (0: never). Keeps neighbours
    //! close in memory for large beds; rows of every array move together, `id` tells which is
    //! which.
    std::int64_t sort_every = 0;
    //! Run the workers on one OS thread while that is measurably faster (busy machine; see
    //! TeamChooser). Never changes the results.
    bool adaptive_threads = true;
};

struct Pair {
    std::int32_t i, j;
};

class Engine {
  public:
    Engine(const DrumGeometry& drum, const ContactParams& contact, const Vec3& gravity,
           const EngineOptions& options);

    //! Append particles. Arrays are (count, 3) or (count,), row-major; velocity and
    //! angular_velocity may be null (zero). Throws std::invalid_argument and changes nothing
    //! if any value is out of range.
    void add_particles(std::size_t count, const double* position, const double* radius,
                       const std::int32_t* species, const double* density, const double* velocity,
                       const double* angular_velocity);

    //! Advance n steps. Throws SimulationError after the step in which a blow-up is detected;
    //! the state is left as it was at the end of that step.
    void step(std::int64_t n);

    void set_contact_params(const ContactParams& contact);
    void set_dt(double dt);  //!< explicit time step [s]; throws if above contact_time() / 5
    void use_automatic_dt();
    void set_omega(double omega);
    void set_gravity(const Vec3& gravity);
    void set_time(double time, std::int64_t step) {
        time_ = time;
        step_ = step;
    }
    //! Restore the force-side state of a checkpoint: (N, 3) forces and torques of the last
    //! evaluation, so that the next step uses them instead of re-evaluating (which would
    //! advance the wall springs twice and differ from the uninterrupted run).
    void restore_forces(const double* force, const double* torque);

    // --- queries -------------------------------------------------------------------------
    const ParticleState& state() const { return state_; }
    //! For the setters of velocities, spins, images and ids: none of them moves a particle, so
    //! the neighbour list stays valid; the forces (which depend on velocities) do not.
    ParticleState& mutable_state() {
        forces_valid_ = false;
        return state_;
    }
    const DrumGeometry& drum() const { return drum_; }
    const ContactParams& contact() const { return contact_; }
    const EngineOptions& options() const { return options_; }
    const Vec3& gravity() const { return gravity_; }
    double time() const { return time_; }
    std::int64_t step_count() const { return step_; }
    double dt() const { return dt_; }
    bool dt_is_automatic() const { return dt_automatic_; }
    double skin() const;
    //! Smallest contact time over the pairs present (SPEC 2) [s]; NaN without particles.
    double contact_time() const;
    double max_safe_dt() const { return contact_time() / 5.0; }
    double kinetic_energy() const;       //!< translational + rotational [J]
    double potential_energy() const;     //!< gravitational, -sum m g . x [J]
    double elastic_energy() const;       //!< springs of the current contacts [J]
    Vec3 momentum() const;               //!< [kg m/s]
    Vec3 angular_momentum() const;       //!< about the origin, spins included [kg m^2/s]
    std::vector<Pair> neighbor_pairs();  //!< Verlet list pairs (fresh build)
    std::vector<Pair> list_pairs();      //!< Verlet list pairs in use (as of the last build)
    std::vector<Pair> contact_pairs();   //!< pairs overlapping now
    //! Wall static-friction springs: (N, 3) for the cylinder; (N, 3) per end wall.
    //! (Writable: the bookkeeping of which springs are set is redone before the next step.)
    SharedArray<double>& cylinder_springs() {
        spring_flags_valid_ = false;
        return cylinder_spring_;
    }
    SharedArray<double>& end_wall_springs(int side) {
        spring_flags_valid_ = false;
        return end_spring_[side];
    }
    std::int64_t neighbor_builds() const { return verlet_.builds(); }
    //! Wall-clock seconds spent in each phase of the step loop since the last reset, as seen
    //! by worker 0 (waits included in the phase that waits).
    struct PhaseTimes {
        //! Half kick, drift, displacement check of a run's first step only: every later step's
        //! are done in the pass that ends the step before.
        double first_kick = 0.0;
        double neighbor = 0.0;  //!< Verlet list rebuilds
        //! One pass over the worker's particles: pair forces, wall forces, the end of the step
        //! and the next step's kick and drift, block by block (force_pass).
        double pass = 0.0;
        //! The barrier at the end of the step and the blow-up check after it (the waits for
        //! earlier workers before the shared particles count in `pass`).
        double sync = 0.0;
        std::int64_t steps = 0;
    };
    const PhaseTimes& phase_times() const { return phase_times_; }
    //! Busy seconds of worker t (no waits) in: a run's first kick, pair forces (the sweep, the
    //! law, the scatter), wall forces, integration (kicks, drifts, the displacement check, the
    //! halos). The last three share one pass: its time is split by their cycle counts.
    static constexpr int kBusyPhases = 4;
    const double* worker_busy(std::size_t t) const { return workers_.at(t).busy; }
    std::size_t n_workers() const { return workers_.size(); }
    //! Worker t's particles [first, last) and its Verlet list pairs (set at list rebuilds).
    std::size_t worker_first(std::size_t t) const { return workers_.at(t).begin; }
    std::size_t worker_last(std::size_t t) const { return workers_.at(t).end; }
    std::size_t worker_list_pairs(std::size_t t) const {
        const Worker& w = workers_.at(t);
        const auto& offsets = verlet_.offsets();
        return offsets.size() > w.end ? static_cast<std::size_t>(offsets[w.end] - offsets[w.begin])
                                      : 0;
    }
    //! Steps run on one OS thread and on the whole team (TeamChooser) since the last reset.
    std::int64_t steps_single_thread() const { return steps_single_thread_; }
    std::int64_t steps_full_team() const { return steps_full_team_; }
    void reset_phase_times() {
        phase_times_ = PhaseTimes{};
        for (Worker& w : workers_) std::fill(w.busy, w.busy + kBusyPhases, 0.0);
        steps_single_thread_ = steps_full_team_ = 0;
    }

  private:
    void invalidate() {
        forces_valid_ = false;
        list_valid_ = false;
        spring_flags_valid_ = false;
    }
    void refresh_spring_flags();
    void prepare();
    void rebuild_list();
    void update_pair_coefficients();
    //! Split the particles into the workers' ranges by a fixed cost model (at list rebuilds).
    void balance_workers(bool with_shared);
    void sort_particles();
    // The hot loop (step_loop.cc); t is the worker's index in [0, threads).
    void resize_scratch();
    //! n steps on `threads` OS threads; false unless a blow-up was detected (then *bad).
    bool run_steps(std::int64_t n, int threads, long* bad);
    //! The first half of a step for worker t's particles: kick, drift, displacement check
    //! (a run's first step; later steps do it in force_pass).
    void kick_drift(int t, std::int64_t step);
    enum FinishMode {
        kForcesOnly,          //!< pair and wall forces, weight: the forces of the current state
        kEndStep,             //!< and the second half kick
        kEndStepAndStartNext  //!< and, in the same pass, the next step's kick and drift
    };
    //! Worker t's force evaluation and what `mode` adds, in one pass over its Verlet rows in
    //! increasing order: once the sweep is past particle i, no later row of the step reads i
    //! (pairs are stored at their smaller index), so i's walls, kick and drift follow at once,
    //! while its data is still in cache. The particles that other workers' rows read (shared
    //! granules) wait until those workers' sweeps are done (epoch) and their halos are in.
    void force_pass(int t, FinishMode mode, std::int64_t epoch, std::int64_t step);
    //! At rebuilds: which granules other workers read, and each worker's pre-swept tail.
    void plan_passes();
    void wait_for_pairs(int u, std::int64_t epoch) const;
    //! True if a worker reported a blow-up in the last step of this parity.
    bool failed_in(int parity) const;
    //! The workers' reports of that step into the engine's blow-up bookkeeping.
    bool merge_thread_reports(int parity, long* bad_particle);
    struct Worker;
    //! Sweep rows [first_row, last_row) in segments that fit the contact batch; after each
    //! segment, after_segment(end of its rows).
    template <class AfterSegment>
    void sweep_rows(Worker& w, std::size_t first_row, std::size_t last_row,
                    AfterSegment&& after_segment);
    void flush_contacts(Worker& w);
    //! Walls and `mode` for the worker's complete particles [w.finished, limit) outside the
    //! shared granules (with shared: those inside them).
    void finish_ready(Worker& w, std::size_t limit, FinishMode mode, bool shared);
    void finish_particles(Worker& w, std::size_t first, std::size_t last, FinishMode mode);
    //! The first half of step `starts` for particles [first, last): kick (with
    //! kEndPreviousStep, first the previous step's end), drift, packing, displacement check
    //! (raising the rebuild flag of that step). Returns the first non-finite position or -1.
    template <bool kEndPreviousStep>
    long start_step(Worker& w, std::size_t first, std::size_t last, std::int64_t starts);
    //! False when no particle of worker w can have moved skin / 2 since the list was built,
    //! from the fastest particle of each drift since then (fastest2: of the particles up to
    //! `last` in the drift of step `starts`). The exact check reads every particle's position
    //! at the build; with this bound it runs only in the last steps before a rebuild.
    bool may_have_moved_far(Worker& w, std::size_t last, std::int64_t starts, double fastest2);
    //! Add the halos of the workers before t to worker t's particles, in worker order.
    void add_halos(int t);
    //! Contacts of particles [first, last) with one wall (-1: cylinder, 0/1: end walls).
    //! Returns the first particle past that wall (a blow-up), or last.
    std::int64_t wall_contacts(Worker& w, std::size_t first, std::size_t last, int wall,
                               double* spring, std::uint8_t* spring_set);
    void raise_blow_up(long bad_particle) const;
    void update_dt();
    //! Throws the message of the first check particle k of add_particles fails.
    [[noreturn]] void reject_particle(std::size_t k, const double* position, const double* radius,
                                      const double* density, const double* velocity,
                                      const double* angular_velocity) const;
    void check_dt(double dt) const;
    [[noreturn]] void fail(const std::string& what) const;

    DrumGeometry drum_;
    ContactParams contact_;
    Vec3 gravity_;
    EngineOptions options_;
    Axis axis_;
    CylinderWall cylinder_;
    EndWalls end_walls_;
    ParticleState state_;
    SharedArray<double> cylinder_spring_;
    SharedArray<double> end_spring_[2];
    //! Per wall (cylinder, end walls) and particle: 1 if its spring may be non-zero. A spring
    //! is forgotten when its contact ends; the flags spare touching every particle's spring
    //! at every step to find the few that just lost their contact.
    AlignedVector<std::uint8_t> spring_set_[3];
    bool spring_flags_valid_ = false;
    VerletList verlet_;
    // The contact law and its per-pair coefficients, set at each rebuild: the square roots and
    // divisions of the contact coefficients are paid once per rebuild instead of once per
    // contact and step.
    ContactModel model_;
    AlignedVector<std::int32_t> pair_row_;  // the row (particle i) of each Verlet pair
    AlignedVector<double> packed_;          // (x, y, z, R) rows (rows4.h), for the pair sweep
    std::vector<double> cost_before_;       // balance model: cost of the particles [0, i)
    std::vector<double> shared_cost_;       // and of each worker's shared particles
    //! Per granule of kRangeGranule particles: 1 if another worker's rows read one of them
    //! (its forces get halo contributions, and it may move only after that worker's sweep).
    std::vector<std::uint8_t> shared_granule_;
    //! Worker ranges start at multiples of this many particles: 8 x 3 doubles = 3 cache lines.
    static constexpr std::size_t kRangeGranule = 8;
    //! What each worker accumulates; merged in a fixed order, so results are deterministic.
    //! A worker owns the particles [begin, end): their Verlet rows, kicks, drifts and walls.
    //! The ranges are balanced by list pairs and change only at rebuilds. A pair force on a
    //! particle past `end` (j > i always) goes to the worker's halo, merged by j's owner.
    //! What a worker found wrong in one step (a blow-up), merged in worker order.
    struct Report {
        double worst_overlap = 0.0;  // above the limit, / smaller radius
        std::int32_t worst_i = -1, worst_j = -1, outside = -1;
        long bad = -1;  // a particle with a non-finite position
        bool failed() const { return bad >= 0 || outside >= 0 || worst_i >= 0; }
    };
    //! A bound on how far a worker's particles moved since the list build `build`: the sum
    //! of the fastest speed x dt over the completed drifts, and the fastest |v|^2 so far of
    //! the drift of step `step` [m, m^2/s^2].
    struct DriftBound {
        std::int64_t build = -1, step = 0;
        double past = 0.0, fastest2 = 0.0;
    };
    // Cache-line aligned, like Epoch below and the batches' buffers: what one core writes
    // every batch never shares a line with what another core reads or writes.
    struct alignas(64) Worker {
        std::size_t begin = 0, end = 0;
        // The halo is dense, so that its owner merges it by streaming through memory: entry s
        // is particle halo[s], whose force and torque sums are halo_values[6 s .. 6 s + 6).
        std::vector<std::int32_t> halo;         // particles in the halo this step
        std::vector<double> halo_values;        // (capacity N) x 6
        std::vector<std::int32_t> halo_slot;    // (N,) entry of particle j, valid if stamped
        std::vector<std::uint32_t> halo_stamp;  // (N,) step stamp of j's entry
        std::uint32_t stamp = 0;
        Report report[2];            // by the parity of the step whose pass wrote it
        std::int64_t pass_step = 0;  // the step the current pass ends
        Report& now() { return report[pass_step & 1]; }  // the current pass's
        bool moved_far[2] = {false, false};  // by the parity of the step whose drift set it
        long first_drift_bad = -1;           // a non-finite position from a run's first drift
        DriftBound drift;                    // since the last list build
        double busy[kBusyPhases] = {};       // seconds (worker_busy)
        std::uint64_t ticks[3] = {};         // cycles of one pass in pairs, walls, integration
        // The pass plan (plan_passes): rows [tail_first, end) read other workers' particles
        // and are swept first; once rows [begin, publish_row) are swept too, the halos are
        // complete and the epoch is published.
        std::size_t tail_first = 0, publish_row = 0;
        std::size_t finished = 0;  // the pass has finished the particles [begin, finished)
        RowBlock rows;             // its share of a Verlet list build
        ContactBatch contacts;     // this worker's touching pairs of the current step
        WallContactBatch walls;    // and wall contacts, one block of particles at a time
    };
    std::vector<Worker> workers_;
    std::vector<const RowBlock*> row_blocks_;  // the workers' RowBlocks, for joining them
    //! Per worker: the epoch (a step number that never repeats) of its last finished pair
    //! sweep, published for the later workers (force_pass).
    struct alignas(64) Epoch {
        std::atomic<std::int64_t> value{-1};
    };
    std::unique_ptr<Epoch[]> pairs_done_;
    std::size_t pairs_done_count_ = 0;
    std::int64_t next_epoch_ = 0;
    PhaseTimes phase_times_;
    TeamChooser team_;
    std::int64_t steps_single_thread_ = 0, steps_full_team_ = 0;
    std::vector<double> sort_scratch_;
    double dt_ = 0.0;
    bool dt_automatic_ = true;
    double time_ = 0.0;
    std::int64_t step_ = 0;
    bool forces_valid_ = false;
    bool list_valid_ = false;
    // Blow-up bookkeeping of the last force evaluation.
    double worst_overlap_ = 0.0;
    std::int32_t worst_i_ = -1, worst_j_ = -1;  // j = -1: cylinder wall, -2/-3: end walls
    std::int32_t outside_ = -1;
};

}  // namespace tumbler
