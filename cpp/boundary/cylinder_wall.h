#pragma once
//! The rotating cylinder: radius R_d about the z axis, turning at Omega about +z. A wall type
//! as described in boundary/wall.h.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "boundary/wall.h"

namespace tumbler {

struct CylinderWall {
    static constexpr WallId kId = WallId::kCylinder;
    double radius = 0.0;  //!< R_d [m]
    double omega = 0.0;   //!< angular velocity about +z [rad/s]; > 0 counter-clockwise from +z

    void set_omega(double w) { omega = w; }
    //! rho2 = x^2 + y^2 of the centre [m^2], r the sphere's radius [m].
    bool touches(double rho2, double r) const {
        const double reach = radius - r;
        return rho2 > reach * reach;
    }
    std::int64_t check_block(std::size_t first, std::size_t m, const double* x,
                             const double* radius_of, std::uint8_t* touching,
                             std::int64_t end) const {
        const double r_d2 = radius * radius;
        std::int64_t past = end;
#pragma omp simd reduction(min : past)
        for (std::size_t k = 0; k < m; ++k) {
            const std::size_t i = first + k;
            const double rho2 = x[3 * i] * x[3 * i] + x[3 * i + 1] * x[3 * i + 1];
            touching[k] = touches(rho2, radius_of[i]);
            past = std::min(past, rho2 > r_d2 ? static_cast<std::int64_t>(i) : end);
        }
        return past;
    }
    double overlap(const double* xi, double r) const {
        return std::sqrt(xi[0] * xi[0] + xi[1] * xi[1]) + r - radius;
    }
    //! x, v, w: (N, 3) positions [m], velocities [m/s], angular velocities [rad/s]; r: (N,)
    //! radii [m].
    void kinematics(WallContactBatch& b, std::size_t count, const double* x, const double* v,
                    const double* w, const double* r) const {
        const RelativeMotion out(b);
        const std::int32_t* index = b.index.data();
        double* overlap_out = b.overlap.data();
#pragma omp simd
        for (std::size_t k = 0; k < count; ++k) {
            const std::int32_t i = index[k];  // 32-bit indices: the loads vectorise as gathers
            const double px = x[3 * i], py = x[3 * i + 1];
            const double rho = std::sqrt(px * px + py * py);
            overlap_out[k] = rho + r[i] - radius;
            out.nx[k] = -px / rho;  // inward, from the wall to the particle
            out.ny[k] = -py / rho;
            out.nz[k] = 0.0;
            // The wall point touched, at radius R_d, moves with Omega z^ x r_c.
            out.write(k, v + 3 * i, w + 3 * i, r[i], omega * radius * out.ny[k],
                      -omega * radius * out.nx[k], omega);
        }
    }
};

}  // namespace tumbler
