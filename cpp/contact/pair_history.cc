#include "contact/pair_history.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace tumbler {

namespace {
//! Not +0 in some component: -0 counts, so that a restored spring is bitwise the one saved.
bool is_set(const double* s) {
    for (int d = 0; d < 3; ++d)
        if (s[d] != 0.0 || std::signbit(s[d])) return true;
    return false;
}
}  // namespace

void PairHistory::clear() {
    offsets_.clear();
    partners_.clear();
    spring_.clear();
}

void PairHistory::carry_over(const std::int32_t* offsets, const std::int32_t* partners,
                             std::size_t n) {
    const std::size_t pairs = static_cast<std::size_t>(offsets[n]);
    scratch_.assign(3 * pairs, 0.0);
    const std::size_t old_rows = offsets_.empty() ? 0 : offsets_.size() - 1;
    const std::size_t rows = std::min(old_rows, n);
    // Both rows are sorted by partner: one merge walk per row, O(pairs) in all.
    for (std::size_t i = 0; i < rows; ++i) {
        std::int32_t a = offsets_[i], b = offsets[i];
        const std::int32_t a_end = offsets_[i + 1], b_end = offsets[i + 1];
        while (a < a_end && b < b_end) {
            if (partners_[a] < partners[b]) {
                ++a;
            } else if (partners[b] < partners_[a]) {
                ++b;
            } else {
                std::copy(spring_.data() + 3 * a, spring_.data() + 3 * a + 3,
                          scratch_.data() + 3 * b);
                ++a;
                ++b;
            }
        }
    }
    std::swap(spring_, scratch_);
    offsets_.assign(offsets, offsets + n + 1);
    partners_.assign(partners, partners + pairs);
}

void PairHistory::sort_pairs(std::size_t n) {
    const std::size_t m = rows_.size();
    offsets_.assign(n + 1, 0);
    for (std::size_t k = 0; k < m; ++k) ++offsets_[rows_[k] + 1];
    for (std::size_t i = 0; i < n; ++i) offsets_[i + 1] += offsets_[i];
    partners_.resize(m);
    spring_.resize(3 * m);
    inverse_.assign(offsets_.begin(), offsets_.end() - 1);  // next free slot of each row
    for (std::size_t k = 0; k < m; ++k) {
        const std::int32_t at = inverse_[rows_[k]]++;
        partners_[at] = other_[k];
        std::copy(scratch_.data() + 3 * k, scratch_.data() + 3 * k + 3, spring_.data() + 3 * at);
    }
    // Rows hold a few pairs: insertion sort by partner, the springs moving along.
    for (std::size_t i = 0; i < n; ++i) {
        for (std::int32_t a = offsets_[i] + 1; a < offsets_[i + 1]; ++a) {
            for (std::int32_t b = a; b > offsets_[i] && partners_[b - 1] > partners_[b]; --b) {
                std::swap(partners_[b - 1], partners_[b]);
                for (int d = 0; d < 3; ++d) std::swap(spring_[3 * b - 3 + d], spring_[3 * b + d]);
            }
        }
    }
}

void PairHistory::permute(const std::vector<std::int32_t>& order) {
    if (offsets_.empty()) return;
    const std::size_t n = order.size();
    const std::size_t old_rows = offsets_.size() - 1;
    inverse_.resize(n);
    for (std::size_t k = 0; k < n; ++k) inverse_[order[k]] = static_cast<std::int32_t>(k);
    // The set springs through the permutation; a pair whose order flips is seen from the
    // other particle, so its relative displacement changes sign.
    rows_.clear();
    other_.clear();
    scratch_.clear();
    for (std::size_t i = 0; i < old_rows && i < n; ++i) {
        for (std::int32_t p = offsets_[i]; p < offsets_[i + 1]; ++p) {
            const double* s = spring_.data() + 3 * p;
            if (!is_set(s) || partners_[p] >= static_cast<std::int32_t>(n)) continue;
            std::int32_t a = inverse_[i], b = inverse_[partners_[p]];
            const double sign = a < b ? 1.0 : -1.0;
            if (b < a) std::swap(a, b);
            rows_.push_back(a);
            other_.push_back(b);
            for (int d = 0; d < 3; ++d) scratch_.push_back(sign * s[d]);
        }
    }
    sort_pairs(n);
}

void PairHistory::nonzero(std::vector<std::int32_t>& i, std::vector<std::int32_t>& j,
                          std::vector<double>& spring) const {
    i.clear();
    j.clear();
    spring.clear();
    const std::size_t rows = offsets_.empty() ? 0 : offsets_.size() - 1;
    for (std::size_t r = 0; r < rows; ++r) {
        for (std::int32_t p = offsets_[r]; p < offsets_[r + 1]; ++p) {
            const double* s = spring_.data() + 3 * p;
            if (!is_set(s)) continue;
            i.push_back(static_cast<std::int32_t>(r));
            j.push_back(partners_[p]);
            spring.insert(spring.end(), s, s + 3);
        }
    }
}

void PairHistory::assign(std::size_t n, std::size_t m, const std::int32_t* i, const std::int32_t* j,
                         const double* spring) {
    rows_.resize(m);
    other_.resize(m);
    scratch_.resize(3 * m);
    for (std::size_t k = 0; k < m; ++k) {
        const bool flip = j[k] < i[k];
        rows_[k] = flip ? j[k] : i[k];
        other_[k] = flip ? i[k] : j[k];
        for (int d = 0; d < 3; ++d)
            scratch_[3 * k + d] = flip ? -spring[3 * k + d] : spring[3 * k + d];
    }
    sort_pairs(n);
}

}  // namespace tumbler
