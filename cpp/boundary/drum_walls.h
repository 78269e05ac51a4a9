#pragma once
//! The drum's configured walls and their history slots: the cylinder always, the two flat end
//! walls when the axis is closed. The engine visits them with for_each, a compile-time list:
//! each call of the visitor is instantiated for the wall's own type, so there is no virtual
//! call per particle or block.
//!
//! Another wall (a lifter bar turning with the drum, say) plugs in here: write its type in
//! its own file with the members listed in boundary/wall.h, add a WallId, a member below and
//! one line in for_each (and in set_omega if it turns with the drum). Its history slot, the
//! force loop, the blow-up report, the spatial sort and the elastic energy then follow.
#include <array>
#include <cstddef>

#include "boundary/cylinder_wall.h"
#include "boundary/end_wall.h"
#include "boundary/wall.h"

namespace tumbler {

class DrumWalls {
  public:
    DrumWalls() = default;
    //! radius R_d and length L [m], omega [rad/s]; end_walls: flat walls at z = -L/2, +L/2.
    DrumWalls(double radius, double length, double omega, bool end_walls) : end_walls_(end_walls) {
        cylinder_.radius = radius;
        low_.half_length = high_.half_length = 0.5 * length;
        set_omega(omega);
    }

    void set_omega(double omega) {
        cylinder_.set_omega(omega);
        low_.set_omega(omega);
        high_.set_omega(omega);
    }
    const CylinderWall& cylinder() const { return cylinder_; }

    //! f(wall, history) for each configured wall, in WallId order (the order of the force sums).
    template <class F>
    void for_each(F&& f) {
        f(cylinder_, history(WallId::kCylinder));
        if (end_walls_) {
            f(low_, history(WallId::kEndLow));
            f(high_, history(WallId::kEndHigh));
        }
    }
    template <class F>
    void for_each(F&& f) const {
        f(cylinder_, history(WallId::kCylinder));
        if (end_walls_) {
            f(low_, history(WallId::kEndLow));
            f(high_, history(WallId::kEndHigh));
        }
    }

    //! Every wall's history, configured or not (the springs of absent walls stay zero).
    std::array<WallHistory, kWallCount>& histories() { return history_; }
    WallHistory& history(WallId wall) { return history_[wall_index(wall)]; }
    const WallHistory& history(WallId wall) const { return history_[wall_index(wall)]; }

    //! The springs for writing from outside: the flags are redone before the next step.
    SharedArray<double>& springs_for_writing(WallId wall) {
        flags_valid_ = false;
        return history(wall).spring;
    }
    //! Grow every spring array to n particles (new springs zero).
    void resize(std::size_t n) {
        for (WallHistory& h : history_) h.spring = h.spring.resized(3 * n);
        flags_valid_ = false;
    }
    void invalidate_flags() { flags_valid_ = false; }
    //! Before a step: the flags from the springs, if they were written from outside.
    void prepare_flags(std::size_t n) {
        if (flags_valid_) return;
        for (WallHistory& h : history_) h.refresh_flags(n);
        flags_valid_ = true;
    }

  private:
    CylinderWall cylinder_;
    EndWallLow low_;
    EndWallHigh high_;
    bool end_walls_ = false;
    std::array<WallHistory, kWallCount> history_;
    bool flags_valid_ = false;
};

}  // namespace tumbler
