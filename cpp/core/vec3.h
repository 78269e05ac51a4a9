#pragma once
//! Small vector type used throughout the core. Units are SI everywhere in cpp/: m, s, kg, rad.
#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products

namespace tumbler {

using Vec3 = Eigen::Vector3d;

//! View of particle i's 3-vector inside an interleaved (N, 3) array.
inline Eigen::Map<Vec3> vec3_at(double* data, std::size_t i) {
    return Eigen::Map<Vec3>(data + 3 * i);
}
inline Eigen::Map<const Vec3> vec3_at(const double* data, std::size_t i) {
    return Eigen::Map<const Vec3>(data + 3 * i);
}

}  // namespace tumbler
