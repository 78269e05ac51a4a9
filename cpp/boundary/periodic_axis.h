#pragma once
//! The drum axis (z): periodic with period L, or closed by flat end walls at z = -L/2, +L/2.
#include <cmath>
#include <cstdint>

namespace tumbler {

struct Axis {
    double length = 0.0;   //!< drum length L [m]
    bool periodic = true;  //!< false: flat end walls instead

    //! Minimum-image separation along z; valid for |dz| < L (positions are kept wrapped).
    double minimum_image(double dz) const {
        if (!periodic) return dz;
        if (dz >= 0.5 * length) return dz - length;
        if (dz < -0.5 * length) return dz + length;
        return dz;
    }
    //! Bring z back into [-L/2, L/2), counting the images crossed.
    void wrap(double& z, std::int64_t& image) const {
        if (!periodic || !std::isfinite(z)) return;  // a blow-up is reported by the engine
        if (z >= 0.5 * length || z < -0.5 * length) {
            const double k = std::floor((z + 0.5 * length) / length);
            z -= k * length;
            image += static_cast<std::int64_t>(k);
            if (z >= 0.5 * length) z -= length;  // round-off at the upper edge
        }
    }
};

}  // namespace tumbler
