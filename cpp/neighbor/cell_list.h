#pragma once
//! Uniform cell grid over the drum's bounding box, rebuilt by counting sort: O(N), and no
//! allocation once the arrays have reached their size.
#include <cstdint>
#include <vector>

#include "boundary/periodic_axis.h"

namespace tumbler {

class CellList {
  public:
    //! Bin n particle centres into cells no smaller than min_cell_size [m] over the box
    //! [-half_width, half_width]^2 x [-L/2, L/2).
    void build(const double* position, std::size_t n, double half_width, const Axis& axis,
               double min_cell_size);

    int cell_of(const double* x) const;
    //! The distinct neighbour cells (itself included, periodic along z where the axis is) of the
    //! cell holding x, less those that lie farther than reach [m] from x: no particle in them
    //! is within reach. Returns the count written into out (at most 27). With cells of the
    //! largest pair's reach, a small particle's reach misses most corner cells: in a 1:2
    //! mixture about half the stencil's candidates are never tested.
    int cells_within(const double* x, double reach, int* out) const;

    const std::vector<std::int32_t>& cell_start() const { return cell_start_; }
    const std::vector<std::int32_t>& particles() const { return particles_; }
    int n_cells() const { return nx_ * ny_ * nz_; }

  private:
    //! Cells are numbered with the axis that has more cells (x or z) varying slowest, so that
    //! particles sorted by cell and cut into contiguous ranges (one per thread) are cut across
    //! the bed's longest extent: the smallest interfaces between the threads' ranges.
    int index(int ix, int iy, int iz) const {
        return x_slowest_ ? (ix * ny_ + iy) * nz_ + iz : (iz * ny_ + iy) * nx_ + ix;
    }
    int nx_ = 1, ny_ = 1, nz_ = 1;
    bool x_slowest_ = false;
    double origin_[3] = {0, 0, 0};
    double inv_size_[3] = {1, 1, 1};
    double size_[3] = {1, 1, 1};
    bool periodic_z_ = true;
    std::vector<std::int32_t> cell_start_;  // n_cells + 1 offsets into particles_
    std::vector<std::int32_t> particles_;   // particle indices grouped by cell
    std::vector<std::int32_t> cell_index_;  // cell of each particle, scratch
    std::vector<std::int32_t> cursor_;      // fill position per cell, scratch
};

}  // namespace tumbler
