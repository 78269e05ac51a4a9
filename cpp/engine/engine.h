#pragma once
//! The DEM engine: particle state, drum boundaries, neighbour list and the time-step loop.
//! Units: SI (m, s, kg, rad). Nothing here knows about Python.
//!
//! The Engine composes the parts, each with its own unit: the walls and their springs
//! (DrumWalls, boundary/), the Verlet list (neighbor/), the worker decomposition (Workers,
//! workers.h), the spatial sort (SpatialSort), the blow-up reports (BlowUpReport) and the
//! choice of team size (TeamChooser). Its member functions are set-up, validation and queries
//! (engine.cc), the state a run starts from and the list rebuilds (rebuild.cc), the pair forces
//! (pair_forces.cc) and the orchestration of a step (step_loop.cc).
#include <algorithm>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "boundary/drum_walls.h"
#include "boundary/mesh_wall.h"
#include "boundary/periodic_axis.h"
#include "contact/contact_batch.h"
#include "contact/contact_model.h"
#include "contact/pair_history.h"
#include "core/contact_params.h"
#include "core/particle_state.h"
#include "engine/blow_up.h"
#include "engine/spatial_sort.h"
#include "engine/team_chooser.h"
#include "engine/workers.h"
#include "neighbor/touching_pairs.h"
#include "neighbor/verlet_list.h"

namespace tumbler {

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
    //! material: (count,) ids into the MaterialTable, or null (material 0).
    void add_particles(std::size_t count, const double* position, const double* radius,
                       const std::int32_t* species, const double* density, const double* velocity,
                       const double* angular_velocity, const std::int32_t* material = nullptr);

    //! Advance n steps. Throws SimulationError after the step in which a blow-up is detected;
    //! the state is left as it was at the end of that step.
    void step(std::int64_t n);

    //! The law and its parameters; with a pair table set (set_materials), its pairs' values
    //! are the table's and only the law, gamma_s and rolling_law of `contact` apply.
    void set_contact_params(const ContactParams& contact);
    //! The pair table of the particles' materials (every material id present must be in it).
    //! Throws std::invalid_argument and changes nothing if it is not valid.
    void set_materials(const MaterialTable& materials);
    //! Back to the one material of the contact parameters (MaterialTable::single).
    void clear_materials();
    //! The mesh wall (boundary/mesh_wall.h): n triangles, vertices (n, 3, 3) [m] in the
    //! drum's frame as it is now (pose zero), turning with the drum (follows_drum) or at omega
    //! [rad/s] about z, and translating at velocity [m/s]; wall_material: its material in the
    //! pair table (-1: the cylinder's). Every vertex must lie inside the analytic cylinder,
    //! which stays the container, and along a periodic axis within its length (beyond flat end
    //! walls a mesh is out of reach and allowed). Replaces a mesh set before; the particles' mesh
    //! histories are cleared. Throws std::invalid_argument and changes nothing if a value is not
    //! valid.
    void set_mesh(std::size_t n, const double* vertices, bool follows_drum, double omega,
                  const Vec3& velocity, int wall_material);
    void clear_mesh();
    const MeshWall* mesh() const { return mesh_ ? &*mesh_ : nullptr; }
    //! The mesh's pose now (advanced with every step) and, for a checkpoint, set.
    const MeshPose& mesh_pose() const { return mesh_pose_; }
    void set_mesh_pose(const MeshPose& pose);
    //! Mesh contacts dropped since the mesh was set (more than TriangleMesh::kMaxContacts on
    //! one particle at once; should stay 0).
    std::int64_t mesh_contacts_dropped() const;
    //! The contacts of particle i with the mesh now, in the lab frame: point, normal, depth,
    //! triangle and feature (for tests and diagnostics).
    std::vector<MeshContact> mesh_contacts(std::size_t i) const;
    //! For n spheres (centres (n, 3) [m], radii (n,) [m], not particles of the run): the
    //! deepest overlap of each with the mesh now [m] (0 if it touches none), into depth (n,).
    //! For placing beads clear of the mesh.
    void mesh_depths(std::size_t n, const double* centre, const double* radius,
                     double* depth) const;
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
    //! The pair table in use (the one material of contact() unless set_materials was called).
    const MaterialTable& materials() const { return model_.materials(); }
    bool has_materials() const { return has_materials_; }
    const EngineOptions& options() const { return options_; }
    const Vec3& gravity() const { return gravity_; }
    double time() const { return time_; }
    std::int64_t step_count() const { return step_; }
    double dt() const { return dt_; }
    bool dt_is_automatic() const { return dt_automatic_; }
    double skin() const;
    //! Smallest contact time over the pairs present (docs/model.md, "Time step and blow-ups") [s];
    //! NaN without particles.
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
    //! A wall's static-friction springs, (N, 3) [m] (zero for a wall the drum does not have).
    //! (Writable: the bookkeeping of which springs are set is redone before the next step.)
    SharedArray<double>& wall_springs(WallId wall) { return walls_.springs_for_writing(wall); }
    //! The tangential springs between particles of a law with per-pair history (Hertz-Mindlin),
    //! those not +0: pairs i < j and their springs (m, 3) [m], the displacement of i relative
    //! to j. Empty for a law without history.
    void pair_springs(std::vector<std::int32_t>& i, std::vector<std::int32_t>& j,
                      std::vector<double>& spring) const {
        pair_history_.nonzero(i, j, spring);
    }
    //! Replace them (a checkpoint's): m pairs of distinct particles in [0, N), each at most
    //! once; a pair not listed has none. Throws std::invalid_argument (nothing changed) if the
    //! pairs are out of range, repeated, or the law keeps no history and m > 0.
    void set_pair_springs(std::size_t m, const std::int32_t* i, const std::int32_t* j,
                          const double* spring);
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
    static constexpr int kBusyPhases = tumbler::kBusyPhases;
    const double* worker_busy(std::size_t t) const { return workers_.at(t).busy; }
    std::size_t n_workers() const { return workers_.size(); }
    //! Worker t's particles [first, last) and its Verlet list pairs (set at list rebuilds).
    std::size_t worker_first(std::size_t t) const { return workers_.at(t).begin; }
    std::size_t worker_last(std::size_t t) const { return workers_.at(t).end; }
    std::size_t worker_list_pairs(std::size_t t) const { return workers_.list_pairs(t, verlet_); }
    //! Steps run on one OS thread and on the whole team (TeamChooser) since the last reset.
    std::int64_t steps_single_thread() const { return steps_single_thread_; }
    std::int64_t steps_full_team() const { return steps_full_team_; }
    void reset_phase_times() {
        phase_times_ = PhaseTimes{};
        for (Worker& w : workers_) std::fill(w.busy, w.busy + kBusyPhases, 0.0);
        steps_single_thread_ = steps_full_team_ = 0;
    }

  private:
    //! Switch to `model` (of `contact`, with or without a pair table of its own), its dt chosen
    //! again or checked; throws and changes nothing if that dt is refused.
    void use_model(ContactModel model, const ContactParams& contact, bool has_materials);
    void invalidate() {
        forces_valid_ = false;
        list_valid_ = false;
        walls_.invalidate_flags();
    }
    void prepare();
    void rebuild_list();
    //! At each list rebuild: the per-pair coefficients, then the workers' split.
    void update_pair_coefficients();
    //! Inside the step loop's parallel region, every thread: the list rebuilt by the team
    //! (with sort, the particles sorted first), then the pair coefficients and the split.
    void rebuild_list_in_team(const Team& team, bool sort, double skin);
    void sort_particles();
    // The step loop (step_loop.cc); t is the worker's index in [0, threads).
    //! n steps on `threads` OS threads; false unless a blow-up was detected (then in blow_up_).
    bool run_steps(std::int64_t n, int threads);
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
    // Pair forces (pair_forces.cc).
    //! Sweep rows [first_row, last_row) in segments that fit the contact batch; after each
    //! segment, after_segment(end of its rows).
    template <class AfterSegment>
    void sweep_rows(Worker& w, std::size_t first_row, std::size_t last_row,
                    AfterSegment&& after_segment);
    //! The law over the worker's batch, found among Verlet pairs [first_pair, last_pair), and
    //! the scatter of its forces.
    void flush_contacts(Worker& w, std::int32_t first_pair, std::int32_t last_pair);
    //! Walls and `mode` for the worker's complete particles [w.finished, limit) outside the
    //! shared granules (with shared: those inside them).
    void finish_ready(Worker& w, std::size_t limit, FinishMode mode, bool shared);
    void finish_particles(Worker& w, std::size_t first, std::size_t last, FinishMode mode);
    //! The first half of step `starts` for particles [first, last): kick (with
    //! kEndPreviousStep, first the previous step's end), drift, packing, displacement check
    //! (raising the rebuild flag of that step). Returns the first non-finite position or -1.
    template <bool kEndPreviousStep>
    long start_step(Worker& w, std::size_t first, std::size_t last, std::int64_t starts);
    //! The blow-up found by the last force evaluation, as a SimulationError.
    [[noreturn]] void raise_blow_up() const;
    void update_dt();
    //! Throws the message of the first check particle k of add_particles fails.
    [[noreturn]] void reject_particle(std::size_t k, const double* position, const double* radius,
                                      const double* density, const double* velocity,
                                      const double* angular_velocity) const;
    void check_dt(double dt) const;
    [[noreturn]] void fail(const std::string& what) const;

    DrumGeometry drum_;
    ContactParams contact_;
    bool has_materials_ = false;  //!< set_materials was called: the model uses its table
    Vec3 gravity_;
    EngineOptions options_;
    Axis axis_;
    DrumWalls walls_;  // the walls, their springs (one history slot per particle and wall)
    std::optional<MeshWall> mesh_;  // the mesh wall, if any (its histories are particle fields)
    MeshPose mesh_pose_;            // of the last completed step
    MeshBeadCache mesh_cache_;      // reset before every run of steps and at every sort
    void reset_mesh_cache();
    //! The mesh's grid rebuilt if a particle is larger than it reaches (O(N) check).
    void fit_mesh_grid();
    //! The mesh with a grid that reaches spheres of radius r: the engine's, or a copy with its
    //! own grid held in `copy` (for spheres that are not the run's particles).
    const TriangleMesh& mesh_reaching(double r, std::optional<TriangleMesh>& copy) const;
    MeshFrame mesh_frame(const MeshPose& pose) const {
        return MeshFrame(*mesh_, pose, axis_.periodic ? axis_.length : 0.0);
    }
    ParticleState state_;
    VerletList verlet_;
    // The contact law and its per-pair coefficients, set at each rebuild: the square roots and
    // divisions of the contact coefficients are paid once per rebuild instead of once per
    // contact and step.
    ContactModel model_;
    AlignedVector<std::int32_t> pair_row_;  // the row (particle i) of each Verlet pair
    //! A law with per-pair history: the springs, aligned with the Verlet list after every
    //! rebuild (update_pair_coefficients) and renumbered at sorts (sort_particles).
    PairHistory pair_history_;
    AlignedVector<double> packed_;  // (x, y, z, R) rows (rows4.h), for the pair sweep
    Workers workers_;
    std::vector<const RowBlock*> row_blocks_;  // the workers' RowBlocks, for joining them
    std::int64_t next_epoch_ = 0;              // of the workers' pair sweeps (Workers::publish)
    PhaseTimes phase_times_;
    TeamChooser team_;
    std::int64_t steps_single_thread_ = 0, steps_full_team_ = 0;
    SpatialSort sort_;
    double dt_ = 0.0;
    bool dt_automatic_ = true;
    double time_ = 0.0;
    std::int64_t step_ = 0;
    bool forces_valid_ = false;
    bool list_valid_ = false;
    BlowUpReport blow_up_;  // of the last force evaluation, merged in worker order
};

}  // namespace tumbler
