#include "neighbor/cell_list.h"

#include <algorithm>
#include <cmath>

namespace tumbler {

namespace {
int clamp_index(double u, int n) {
    // Particles that left the box (a blow-up, reported by the engine) go to the edge cells.
    // Compared before the conversion: a double past INT_MAX has no int (undefined behaviour).
    if (!(u >= 0.0)) return 0;
    if (!(u < static_cast<double>(n))) return n - 1;
    return static_cast<int>(u);
}
}  // namespace

void CellList::build(const double* position, std::size_t n, double half_width, const Axis& axis,
                     double min_cell_size) {
    const double width = 2.0 * half_width;
    nx_ = ny_ = std::max(1, static_cast<int>(std::floor(width / min_cell_size)));
    nz_ = std::max(1, static_cast<int>(std::floor(axis.length / min_cell_size)));
    periodic_z_ = axis.periodic;
    x_slowest_ = nx_ > nz_;
    origin_[0] = origin_[1] = -half_width;
    origin_[2] = -0.5 * axis.length;
    inv_size_[0] = inv_size_[1] = nx_ / width;
    inv_size_[2] = nz_ / axis.length;

    const int cells = n_cells();
    cell_start_.assign(cells + 1, 0);
    cell_index_.resize(n);
    particles_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
        const int c = cell_of(position + 3 * i);
        cell_index_[i] = c;
        ++cell_start_[c + 1];
    }
    for (int c = 0; c < cells; ++c) cell_start_[c + 1] += cell_start_[c];
    // Stable fill: within a cell, particles keep increasing index order.
    cursor_.assign(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t i = 0; i < n; ++i) particles_[cursor_[cell_index_[i]]++] = static_cast<int>(i);
}

int CellList::cell_of(const double* x) const {
    const int ix = clamp_index((x[0] - origin_[0]) * inv_size_[0], nx_);
    const int iy = clamp_index((x[1] - origin_[1]) * inv_size_[1], ny_);
    const int iz = clamp_index((x[2] - origin_[2]) * inv_size_[2], nz_);
    return index(ix, iy, iz);
}

int CellList::neighbor_cells(int cell, int* out) const {
    const int fastest = x_slowest_ ? nz_ : nx_;
    const int slowest_index = cell / (fastest * ny_), fastest_index = cell % fastest;
    const int iy = (cell / fastest) % ny_;
    const int ix = x_slowest_ ? slowest_index : fastest_index;
    const int iz = x_slowest_ ? fastest_index : slowest_index;
    int zs[3];
    int nzs = 0;
    for (int dz = -1; dz <= 1; ++dz) {
        int z = iz + dz;
        if (periodic_z_) {
            z = (z + nz_) % nz_;
        } else if (z < 0 || z >= nz_) {
            continue;
        }
        // With fewer than three cells along a periodic axis, two offsets land on one cell.
        if (std::find(zs, zs + nzs, z) == zs + nzs) zs[nzs++] = z;
    }
    int count = 0;
    for (int a = 0; a < nzs; ++a)
        for (int y = std::max(0, iy - 1); y <= std::min(ny_ - 1, iy + 1); ++y)
            for (int x = std::max(0, ix - 1); x <= std::min(nx_ - 1, ix + 1); ++x)
                out[count++] = index(x, y, zs[a]);
    return count;
}

}  // namespace tumbler
