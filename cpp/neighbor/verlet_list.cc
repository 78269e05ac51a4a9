#include "neighbor/verlet_list.h"

#include <algorithm>

namespace tumbler {

void VerletList::build(const double* position, const double* radius, std::size_t n,
                       double half_width, const Axis& axis, double skin) {
    skin_ = skin;
    ++builds_;
    double max_radius = 0.0;
    for (std::size_t i = 0; i < n; ++i) max_radius = std::max(max_radius, radius[i]);
    cells_.build(position, n, half_width, axis, 2.0 * max_radius + skin);

    const auto& start = cells_.cell_start();
    const auto& members = cells_.particles();
    offsets_.resize(n + 1);
    partners_.clear();
    int around[27];
    for (std::size_t i = 0; i < n; ++i) {
        offsets_[i] = static_cast<std::int32_t>(partners_.size());
        const double* xi = position + 3 * i;
        const int count = cells_.neighbor_cells(cells_.cell_of(xi), around);
        for (int k = 0; k < count; ++k) {
            const int c = around[k];
            for (int m = start[c]; m < start[c + 1]; ++m) {
                const int j = members[m];
                if (j <= static_cast<int>(i)) continue;
                const double* xj = position + 3 * j;
                const double dx = xi[0] - xj[0], dy = xi[1] - xj[1];
                const double dz = axis.minimum_image(xi[2] - xj[2]);
                const double reach = radius[i] + radius[j] + skin;
                if (dx * dx + dy * dy + dz * dz < reach * reach) partners_.push_back(j);
            }
        }
        std::sort(partners_.begin() + offsets_[i], partners_.end());
    }
    offsets_[n] = static_cast<std::int32_t>(partners_.size());
    position_at_build_.assign(position, position + 3 * n);
}

bool VerletList::needs_rebuild(const double* position, std::size_t begin, std::size_t end,
                               const Axis& axis) const {
    if (position_at_build_.size() < 3 * end) return true;
    // No early exit: almost every call scans the whole range, and without one it vectorises.
    const double* x0 = position_at_build_.data();
    double largest2 = 0.0;
#pragma omp simd reduction(max : largest2)
    for (std::size_t i = begin; i < end; ++i) {
        const double dx = position[3 * i] - x0[3 * i];
        const double dy = position[3 * i + 1] - x0[3 * i + 1];
        const double dz = axis.minimum_image(position[3 * i + 2] - x0[3 * i + 2]);
        const double d2 = dx * dx + dy * dy + dz * dz;
        largest2 = d2 > largest2 ? d2 : largest2;
    }
    return largest2 > 0.25 * skin_ * skin_;
}

}  // namespace tumbler
