#pragma once
//! Particle state: spheres with translational and rotational degrees of freedom.
//! Vectors are stored interleaved as (N, 3) arrays so that numpy can view them without a copy.
#include <cstdint>

#include "core/shared_array.h"
#include "core/vec3.h"

namespace tumbler {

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

    //! Grow to n + extra particles, keeping the existing values.
    void grow(std::size_t extra) {
        const std::size_t m = n + extra;
        position = position.resized(3 * m);
        velocity = velocity.resized(3 * m);
        angular_velocity = angular_velocity.resized(3 * m);
        force = force.resized(3 * m);
        torque = torque.resized(3 * m);
        radius = radius.resized(m);
        mass = mass.resized(m);
        inv_mass = inv_mass.resized(m);
        inv_inertia = inv_inertia.resized(m);
        species = species.resized(m);
        material = material.resized(m);
        image = image.resized(m);
        id = id.resized(m);
        n = m;
    }
};

}  // namespace tumbler
