#pragma once
//! Blow-up detection: what a worker found wrong in one step (a non-finite position, a centre
//! past a wall, an overlap above the limit), merged in worker order into the engine's report,
//! and the message of the SimulationError it raises. The checks ride on passes that run anyway
//! (the pair law, the wall law, the drift), so detection costs no pass of its own.
#include <cstdint>
#include <stdexcept>
#include <string>

#include "boundary/wall.h"

namespace tumbler {

//! A run that blew up: NaN, a particle outside the drum, or an overlap above the limit.
class SimulationError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

struct BlowUpReport {
    double worst_overlap = 0.0;  //!< the largest overlap above the limit, / smaller radius
    std::int32_t worst_i = -1;   //!< its particle (-1: none)
    std::int32_t worst_j = -1;   //!< its partner particle, if not a wall
    bool worst_at_wall = false;  //!< the partner is worst_wall
    WallId worst_wall = WallId::kCylinder;
    std::int32_t outside = -1;  //!< the first particle found past a wall
    long bad = -1;              //!< the first particle found with a non-finite position

    bool failed() const { return bad >= 0 || outside >= 0 || worst_i >= 0; }
    //! Keep (i, j) if its overlap [m] exceeds limit x r_small and is the worst so far.
    void note_overlap(double overlap, double r_small, double limit, std::int32_t i,
                      std::int32_t j) {
        if (note_ratio(overlap, r_small, limit, i)) {
            worst_j = j;
            worst_at_wall = false;
        }
    }
    void note_overlap(double overlap, double r_small, double limit, std::int32_t i, WallId wall) {
        if (note_ratio(overlap, r_small, limit, i)) {
            worst_j = -1;
            worst_at_wall = true;
            worst_wall = wall;
        }
    }
    //! Merge a later worker's report: the first non-finite position and centre outside, the
    //! largest overlap (the earlier worker's on a tie).
    void absorb(const BlowUpReport& r) {
        if (r.bad >= 0 && bad < 0) bad = r.bad;
        if (r.outside >= 0 && outside < 0) outside = r.outside;
        if (r.worst_i >= 0 && r.worst_overlap > worst_overlap) {
            worst_overlap = r.worst_overlap;
            worst_i = r.worst_i;
            worst_j = r.worst_j;
            worst_at_wall = r.worst_at_wall;
            worst_wall = r.worst_wall;
        }
    }
    //! What went wrong, for the error message. position: (N, 3) [m]; max_overlap_fraction: the
    //! limit the overlap exceeded. Only if failed().
    std::string describe(const double* position, double max_overlap_fraction) const;

  private:
    bool note_ratio(double overlap, double r_small, double limit, std::int32_t i) {
        if (!(overlap > limit * r_small)) return false;
        const double ratio = overlap / r_small;
        if (!(ratio > worst_overlap)) return false;
        worst_overlap = ratio;
        worst_i = i;
        return true;
    }
};

}  // namespace tumbler
