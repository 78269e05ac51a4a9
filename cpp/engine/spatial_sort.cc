#include "engine/spatial_sort.h"

#include <algorithm>
#include <type_traits>

namespace tumbler {

void SpatialSort::apply(const std::vector<std::int32_t>& order, ParticleState& state,
                        DrumWalls& walls) {
    const std::size_t n = state.n;
    scratch_.resize(3 * n);
    auto permute3 = [&](double* a) {
        for (std::size_t k = 0; k < n; ++k)
            for (int d = 0; d < 3; ++d) scratch_[3 * k + d] = a[3 * order[k] + d];
        std::copy(scratch_.begin(), scratch_.end(), a);
    };
    auto permute1 = [&](auto* a) {
        using T = std::remove_pointer_t<decltype(a)>;
        static_assert(sizeof(T) <= sizeof(double), "scratch holds doubles");
        T* tmp = reinterpret_cast<T*>(scratch_.data());
        for (std::size_t k = 0; k < n; ++k) tmp[k] = a[order[k]];
        std::copy(tmp, tmp + n, a);
    };
    for (double* a : {state.position.data(), state.velocity.data(), state.angular_velocity.data(),
                      state.force.data(), state.torque.data()})
        permute3(a);
    for (WallHistory& h : walls.histories()) {  // configured or not, as every array
        permute3(h.spring.data());
        permute1(h.set.data());
    }
    for (double* a :
         {state.radius.data(), state.mass.data(), state.inv_mass.data(), state.inv_inertia.data()})
        permute1(a);
    permute1(state.species.data());
    permute1(state.material.data());
    permute1(state.image.data());
    permute1(state.id.data());
}

}  // namespace tumbler
