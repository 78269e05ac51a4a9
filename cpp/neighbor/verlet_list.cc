#include "neighbor/verlet_list.h"

#include <algorithm>

namespace tumbler {

void VerletList::build(const double* position, const double* radius, std::size_t n,
                       double half_width, const Axis& axis, double skin) {
    begin_build(position, radius, n, half_width, axis, skin);
    whole_.first = 0;
    whole_.last = n;
    build_rows(whole_);
    const RowBlock* one = &whole_;
    finish_build(&one, 1);
}

namespace {
double largest(const double* radius, std::size_t n) {
    double r = 0.0;
    for (std::size_t i = 0; i < n; ++i) r = std::max(r, radius[i]);
    return r;
}
}  // namespace

void VerletList::begin_build(const double* position, const double* radius, std::size_t n,
                             double half_width, const Axis& axis, double skin) {
    position_ = position;
    radius_ = radius;
    n_ = n;
    axis_ = axis;
    skin_ = skin;
    largest_radius_ = largest(radius, n);
    cells_.build(position, n, half_width, axis, 2.0 * largest_radius_ + skin);
}

void VerletList::build_rows(RowBlock& block) const {
    const auto& start = cells_.cell_start();
    const auto& members = cells_.particles();
    block.partners.clear();
    block.lengths.clear();
    int around[27];
    for (std::size_t i = block.first; i < block.last; ++i) {
        const std::size_t row_start = block.partners.size();
        const double* xi = position_ + 3 * i;
        // The farthest partner i can have (a margin for the round-off of the cells' faces).
        const double reach_i = (radius_[i] + largest_radius_ + skin_) * (1.0 + 1e-9);
        const int count = cells_.cells_within(xi, reach_i, around);
        for (int k = 0; k < count; ++k) {
            const int c = around[k];
            // A cell's members are in increasing order: none above i, nothing to test.
            if (start[c] == start[c + 1] || members[start[c + 1] - 1] <= static_cast<int>(i))
                continue;
            for (int m = start[c]; m < start[c + 1]; ++m) {
                const int j = members[m];
                if (j <= static_cast<int>(i)) continue;
                const double* xj = position_ + 3 * j;
                const double dx = xi[0] - xj[0], dy = xi[1] - xj[1];
                const double dz = axis_.minimum_image(xi[2] - xj[2]);
                const double reach = radius_[i] + radius_[j] + skin_;
                if (dx * dx + dy * dy + dz * dz < reach * reach) block.partners.push_back(j);
            }
        }
        std::sort(block.partners.begin() + static_cast<std::ptrdiff_t>(row_start),
                  block.partners.end());
        block.lengths.push_back(static_cast<std::int32_t>(block.partners.size() - row_start));
    }
}

void VerletList::finish_build(const RowBlock* const* blocks, std::size_t count) {
    ++builds_;
    offsets_.resize(n_ + 1);
    std::size_t pairs = 0;
    for (std::size_t b = 0; b < count; ++b) pairs += blocks[b]->partners.size();
    partners_.resize(pairs);
    std::size_t at = 0;
    for (std::size_t b = 0; b < count; ++b) {
        const RowBlock& block = *blocks[b];
        for (std::size_t k = 0; k < block.lengths.size(); ++k) {
            offsets_[block.first + k] = static_cast<std::int32_t>(at);
            at += static_cast<std::size_t>(block.lengths[k]);
        }
        std::copy(block.partners.begin(), block.partners.end(),
                  partners_.begin() + static_cast<std::ptrdiff_t>(at - block.partners.size()));
    }
    offsets_[n_] = static_cast<std::int32_t>(pairs);
    position_at_build_.assign(position_, position_ + 3 * n_);
}

const std::vector<std::int32_t>& VerletList::cell_order(const double* position,
                                                        const double* radius, std::size_t n,
                                                        double half_width, const Axis& axis,
                                                        double skin) {
    cells_.build(position, n, half_width, axis, 2.0 * largest(radius, n) + skin);
    return cells_.particles();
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
