#pragma once
//! A flat end wall turning with the drum: at z = -L/2 with normal +z (WallId::kEndLow) or at
//! z = +L/2 with normal -z (WallId::kEndHigh). A wall type as described in boundary/wall.h.
#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "boundary/wall.h"

namespace tumbler {

template <WallId kSide>
struct EndWall {
    static_assert(kSide == WallId::kEndLow || kSide == WallId::kEndHigh, "an end wall");
    static constexpr WallId kId = kSide;
    static constexpr bool kLow = kSide == WallId::kEndLow;
    double half_length = 0.0;  //!< L/2 [m]
    double omega = 0.0;        //!< [rad/s]

    void set_omega(double w) { omega = w; }
    //! Overlap [m] of a sphere of radius r centred at height z [m].
    double overlap_at(double z, double r) const {
        if constexpr (kLow)
            return r - (z + half_length);
        else
            return r - (half_length - z);
    }
    double overlap(const double* xi, double r) const { return overlap_at(xi[2], r); }
    std::int64_t check_block(std::size_t first, std::size_t m, const double* x,
                             const double* radius, std::uint8_t* touching, std::int64_t end) const {
        std::int64_t past = end;
#pragma omp simd reduction(min : past)
        for (std::size_t k = 0; k < m; ++k) {
            const std::size_t i = first + k;
            touching[k] = overlap_at(x[3 * i + 2], radius[i]) > 0.0;
            past = std::min(
                past, overlap_at(x[3 * i + 2], 0.0) > 0.0 ? static_cast<std::int64_t>(i) : end);
        }
        return past;
    }
    void kinematics(WallContactBatch& b, std::size_t count, const double* x, const double* v,
                    const double* w, const double* r) const {
        const RelativeMotion out(b);
        for (std::size_t k = 0; k < count; ++k) {
            const std::int32_t i = b.index[k];
            b.overlap[k] = overlap_at(x[3 * i + 2], r[i]);
            out.nx[k] = out.ny[k] = 0.0;
            out.nz[k] = kLow ? 1.0 : -1.0;
            // The wall point under the particle moves with Omega z^ x (x, y).
            out.write(k, v + 3 * i, w + 3 * i, r[i], -omega * x[3 * i + 1], omega * x[3 * i],
                      omega);
        }
    }
};

using EndWallLow = EndWall<WallId::kEndLow>;
using EndWallHigh = EndWall<WallId::kEndHigh>;

}  // namespace tumbler
