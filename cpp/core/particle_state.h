#pragma once
//! Particle state: spheres with translational and rotational degrees of freedom.
//! Vectors are stored interleaved as (N, 3) arrays so that numpy can view them without a copy.
//!
//! Every per-particle array is declared once, in ParticleState::for_each_field: its name, the
//! name of its numpy view, its components and its role. Growth, the spatial sort, the bindings'
//! views and the list the Python side checks its state and checkpoints against
//! (`_core.particle_fields()`, tests/test_state_registry.py) all go through that list, so a new
//! field is one member and one line there.
#include <cstdint>

#include "core/shared_array.h"
#include "core/vec3.h"

namespace tumbler {

//! What a per-particle field is to a run.
enum class FieldRole : int {
    kState = 0,       //!< changes as the run goes or identifies a particle: checkpointed
    kEvaluation = 1,  //!< the last force evaluation: checkpointed for a bitwise continuation
    kDerived = 2,     //!< computed from other fields when particles are added: not stored
};

//! A per-particle field's declaration.
struct FieldInfo {
    const char* name;       //!< C++ and checkpoint name ("position")
    const char* view_name;  //!< the Engine's numpy view ("positions")
    int components;         //!< 3 for vectors, 1 for scalars
    FieldRole role;
};

//! History slots per particle for its contacts with the mesh wall (boundary/mesh_wall.h).
constexpr int kMeshSlots = 4;

struct ParticleState {
    std::size_t n = 0;
    SharedArray<double> position;          //!< (N, 3) [m]; z wrapped into [-L/2, L/2) when periodic
    SharedArray<double> velocity;          //!< (N, 3) [m/s]
    SharedArray<double> angular_velocity;  //!< (N, 3) [rad/s]
    SharedArray<double> force;             //!< (N, 3) [N], total force of the last evaluation
    SharedArray<double> torque;            //!< (N, 3) [N m]
    SharedArray<double> radius;            //!< (N,) [m]
    SharedArray<double> mass;              //!< (N,) [kg]
    SharedArray<double> inv_mass;          //!< (N,) [1/kg]
    SharedArray<double> inv_inertia;       //!< (N,) [1/(kg m^2)], solid sphere I = 2/5 m R^2
    SharedArray<std::int32_t> species;     //!< (N,) user label, not used by the physics
    SharedArray<std::int32_t> material;    //!< (N,) material id: index into the MaterialTable
    SharedArray<std::int64_t> image;       //!< (N,) periodic images crossed along z
    SharedArray<std::int64_t> id;          //!< (N,) particle id: the order of addition
    //! (N, 3 kMeshSlots): per mesh contact, its unit normal in the mesh's own frame (zero:
    //! slot free); a contact of the next step continues the slot whose normal is closest.
    SharedArray<double> mesh_normal;
    //! (N, 3 kMeshSlots) [m]: per mesh contact, its static-friction spring.
    SharedArray<double> mesh_spring;

    //! f(FieldInfo, array) for every per-particle array, in this order (the order of the
    //! checkpoints' datasets does not depend on it).
    template <class F>
    void for_each_field(F&& f) {
        visit(*this, f);
    }
    template <class F>
    void for_each_field(F&& f) const {
        visit(*this, f);
    }

    //! Grow to n + extra particles, keeping the existing values.
    void grow(std::size_t extra) {
        const std::size_t m = n + extra;
        for_each_field([m](const FieldInfo& info, auto& a) {
            a = a.resized(static_cast<std::size_t>(info.components) * m);
        });
        n = m;
    }

  private:
    template <class State, class F>
    static void visit(State& s, F& f) {
        constexpr FieldRole kState = FieldRole::kState, kEvaluation = FieldRole::kEvaluation,
                            kDerived = FieldRole::kDerived;
        f(FieldInfo{"position", "positions", 3, kState}, s.position);
        f(FieldInfo{"velocity", "velocities", 3, kState}, s.velocity);
        f(FieldInfo{"angular_velocity", "angular_velocities", 3, kState}, s.angular_velocity);
        f(FieldInfo{"force", "forces", 3, kEvaluation}, s.force);
        f(FieldInfo{"torque", "torques", 3, kEvaluation}, s.torque);
        f(FieldInfo{"radius", "radii", 1, kState}, s.radius);
        f(FieldInfo{"mass", "masses", 1, kState}, s.mass);
        f(FieldInfo{"inv_mass", "inv_masses", 1, kDerived}, s.inv_mass);
        f(FieldInfo{"inv_inertia", "inv_inertias", 1, kDerived}, s.inv_inertia);
        f(FieldInfo{"species", "species", 1, kState}, s.species);
        f(FieldInfo{"material", "material", 1, kState}, s.material);
        f(FieldInfo{"image", "images", 1, kState}, s.image);
        f(FieldInfo{"id", "ids", 1, kState}, s.id);
        f(FieldInfo{"mesh_normal", "mesh_normals", 3 * kMeshSlots, kState}, s.mesh_normal);
        f(FieldInfo{"mesh_spring", "mesh_springs", 3 * kMeshSlots, kState}, s.mesh_spring);
    }
};

}  // namespace tumbler
