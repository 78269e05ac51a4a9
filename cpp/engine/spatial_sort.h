#pragma once
//! The optional spatial sort (EngineOptions::sort_every): the particles reordered in memory by
//! cell, every per-particle array together (state, wall springs and their flags), so that
//! neighbours stay close in memory in large beds. `ParticleState::id` tells which row is which.
#include <cstdint>
#include <vector>

#include "boundary/drum_walls.h"
#include "core/particle_state.h"

namespace tumbler {

class SpatialSort {
  public:
    //! Row k of every array becomes old row order[k] (order: a permutation of [0, state.n)).
    void apply(const std::vector<std::int32_t>& order, ParticleState& state, DrumWalls& walls);

  private:
    std::vector<double> scratch_;
};

}  // namespace tumbler
