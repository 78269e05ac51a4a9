#pragma once
//! Linear spring-dashpot normal force (paper eq. 1), never attractive.
#include <algorithm>

namespace tumbler {

//! Magnitude of the repulsive normal force [N]; v_n = v_rel . n is negative on approach.
inline double normal_force(double k_n, double gamma_n, double overlap, double v_n) {
    // The clamp matters: the dashpot would pull the particles together as they separate.
    return std::max(0.0, k_n * overlap - gamma_n * v_n);
}

}  // namespace tumbler
