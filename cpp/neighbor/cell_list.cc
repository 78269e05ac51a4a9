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
    size_[0] = size_[1] = width / nx_;
    size_[2] = axis.length / nz_;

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

int CellList::cells_within(const double* x, double reach, int* out) const {
    const int n[3] = {nx_, ny_, nz_};
    int own[3];
    // Per axis, the distance from x to the slab of the cell at offset -1 and +1. It bounds the
    // distance to every particle of that cell: a cell's particles lie inside its slab except
    // those clamped into an edge cell from beyond the box, and those lie on its far side.
    double gap[3][2];
    for (int a = 0; a < 3; ++a) {
        const double u = (x[a] - origin_[a]) * inv_size_[a];
        own[a] = clamp_index(u, n[a]);
        gap[a][0] = std::max(0.0, (u - own[a]) * size_[a]);
        gap[a][1] = std::max(0.0, (own[a] + 1 - u) * size_[a]);
    }
    // With fewer than three cells along a periodic axis, the offsets fold onto one cell: no gap.
    if (periodic_z_ && nz_ < 3) gap[2][0] = gap[2][1] = 0.0;
    const double reach2 = reach * reach;
    const auto gap2 = [&](int a, int d) { return d == 0 ? 0.0 : gap[a][d > 0] * gap[a][d > 0]; };
    int zs[3], z_offsets[3];
    int nzs = 0;
    for (int dz = -1; dz <= 1; ++dz) {
        int z = own[2] + dz;
        if (periodic_z_) {
            z = (z + nz_) % nz_;
        } else if (z < 0 || z >= nz_) {
            continue;
        }
        if (std::find(zs, zs + nzs, z) == zs + nzs) {
            z_offsets[nzs] = dz;
            zs[nzs++] = z;
        }
    }
    int count = 0;
    for (int a = 0; a < nzs; ++a) {
        const double dz2 = gap2(2, z_offsets[a]);
        if (dz2 > reach2) continue;
        for (int y = std::max(0, own[1] - 1); y <= std::min(ny_ - 1, own[1] + 1); ++y) {
            const double dyz2 = dz2 + gap2(1, y - own[1]);
            if (dyz2 > reach2) continue;
            for (int x_ = std::max(0, own[0] - 1); x_ <= std::min(nx_ - 1, own[0] + 1); ++x_)
                if (dyz2 + gap2(0, x_ - own[0]) <= reach2) out[count++] = index(x_, y, zs[a]);
        }
    }
    return count;
}

}  // namespace tumbler
