#pragma once
//! Half Verlet list (each pair once, j > i) with a skin, stored in CSR form.
//!
//! Each particle's partners are sorted by index, so the order in which forces are summed does
//! not depend on when the list was built: a run restarted from a file, or rebuilt at another
//! moment, gives bitwise the same trajectory.
#include <cstdint>
#include <vector>

#include "boundary/periodic_axis.h"
#include "neighbor/cell_list.h"

namespace tumbler {

class VerletList {
  public:
    //! Pairs with |r_ij| < R_i + R_j + skin; remembers positions to detect the next rebuild.
    void build(const double* position, const double* radius, std::size_t n, double half_width,
               const Axis& axis, double skin);
    //! True when some particle in [begin, end) moved more than skin / 2 since the last build.
    bool needs_rebuild(const double* position, std::size_t begin, std::size_t end,
                       const Axis& axis) const;
    //! Number of particles the list was built for.
    std::size_t size() const { return offsets_.empty() ? 0 : offsets_.size() - 1; }

    const std::vector<std::int32_t>& offsets() const { return offsets_; }
    const std::vector<std::int32_t>& partners() const { return partners_; }
    double skin() const { return skin_; }
    std::int64_t builds() const { return builds_; }
    //! Particle indices in cell order as of the last build (a spatially coherent order).
    const std::vector<std::int32_t>& cell_order() const { return cells_.particles(); }

  private:
    CellList cells_;
    std::vector<std::int32_t> offsets_;   // n + 1
    std::vector<std::int32_t> partners_;  // j of each pair, grouped by i
    std::vector<double> position_at_build_;
    double skin_ = 0.0;
    std::int64_t builds_ = 0;
};

}  // namespace tumbler
