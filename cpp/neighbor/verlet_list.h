#pragma once
//! Half Verlet list (each pair once, j > i) with a skin, stored in CSR form.
//!
//! Each particle's partners are sorted by index, so the order in which forces are summed does
//! not depend on when the list was built: a run restarted from a file, or rebuilt at another
//! moment, gives bitwise the same trajectory. A build has three phases so that threads can
//! share it: bin the particles (one thread), find the rows of disjoint particle ranges (one
//! range per thread, into its own RowBlock), join the blocks in order (one thread). The list
//! does not depend on how the rows were shared.
#include <cstdint>
#include <vector>

#include "boundary/periodic_axis.h"
#include "core/shared_array.h"
#include "neighbor/cell_list.h"

namespace tumbler {

//! The rows of a range of particles, found by one thread.
struct RowBlock {
    std::size_t first = 0, last = 0;     // particles [first, last)
    std::vector<std::int32_t> partners;  // their partners, row after row
    std::vector<std::int32_t> lengths;   // partners per row
};

class VerletList {
  public:
    //! Pairs with |r_ij| < R_i + R_j + skin; remembers positions to detect the next rebuild.
    //! All three phases in one call, on this thread.
    void build(const double* position, const double* radius, std::size_t n, double half_width,
               const Axis& axis, double skin);
    //! Phase 1: bin the particles. The arrays must stay unchanged until finish_build.
    void begin_build(const double* position, const double* radius, std::size_t n, double half_width,
                     const Axis& axis, double skin);
    //! Phase 2: the rows of particles [block.first, block.last); blocks may run concurrently.
    void build_rows(RowBlock& block) const;
    //! Phase 3: join blocks covering [0, n) in order.
    void finish_build(const RowBlock* const* blocks, std::size_t count);

    //! True when some particle in [begin, end) moved more than skin / 2 since the last build.
    bool needs_rebuild(const double* position, std::size_t begin, std::size_t end,
                       const Axis& axis) const;
    //! Number of particles the list was built for.
    std::size_t size() const { return offsets_.empty() ? 0 : offsets_.size() - 1; }

    const AlignedVector<std::int32_t>& offsets() const { return offsets_; }
    const AlignedVector<std::int32_t>& partners() const { return partners_; }
    double skin() const { return skin_; }
    std::int64_t builds() const { return builds_; }
    //! Particle indices in cell order (a spatially coherent order) of the given positions:
    //! bins them, so the list itself must be rebuilt afterwards.
    const std::vector<std::int32_t>& cell_order(const double* position, const double* radius,
                                                std::size_t n, double half_width, const Axis& axis,
                                                double skin);

  private:
    CellList cells_;
    AlignedVector<std::int32_t> offsets_;   // n + 1
    AlignedVector<std::int32_t> partners_;  // j of each pair, grouped by i
    AlignedVector<double> position_at_build_;
    RowBlock whole_;  // build()'s single block
    // The build in progress (phases 1-3).
    const double* position_ = nullptr;
    const double* radius_ = nullptr;
    std::size_t n_ = 0;
    Axis axis_;
    double skin_ = 0.0;
    double largest_radius_ = 0.0;
    std::int64_t builds_ = 0;
};

}  // namespace tumbler
