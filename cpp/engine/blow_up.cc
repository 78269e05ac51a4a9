#include "engine/blow_up.h"

namespace tumbler {

std::string BlowUpReport::describe(const double* position, double max_overlap_fraction) const {
    if (bad >= 0) return "particle " + std::to_string(bad) + " has a non-finite position";
    if (outside >= 0) {
        const double* x = position + 3 * outside;
        return "particle " + std::to_string(outside) + " left the drum (centre at (" +
               std::to_string(x[0]) + ", " + std::to_string(x[1]) + ", " + std::to_string(x[2]) +
               ") m)";
    }
    const std::string partner =
        worst_at_wall ? std::string(wall_name(worst_wall)) : "particle " + std::to_string(worst_j);
    return "particle " + std::to_string(worst_i) + " overlaps " + partner + " by " +
           std::to_string(100.0 * worst_overlap) + " % of the smaller radius (limit " +
           std::to_string(100.0 * max_overlap_fraction) +
           " %, max_overlap_fraction); dt or k_n may be unsuited";
}

}  // namespace tumbler
