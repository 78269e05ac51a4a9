#include "engine/spatial_sort.h"

#include <algorithm>
#include <type_traits>

namespace tumbler {

void SpatialSort::apply(const std::vector<std::int32_t>& order, ParticleState& state,
                        DrumWalls& walls) {
    const std::size_t n = state.n;
    // Room for the widest field (the mesh histories have 3 kMeshSlots components).
    std::size_t widest = 3;
    state.for_each_field([&](const FieldInfo& info, const auto&) {
        widest = std::max(widest, static_cast<std::size_t>(info.components));
    });
    scratch_.resize(widest * n);
    // Every per-particle array of the state (its one declaration), then the walls' histories.
    auto permute = [&](auto* a, int components) {
        using T = std::remove_pointer_t<decltype(a)>;
        static_assert(sizeof(T) <= sizeof(double), "scratch holds doubles");
        T* tmp = reinterpret_cast<T*>(scratch_.data());
        const std::size_t c = static_cast<std::size_t>(components);
        for (std::size_t k = 0; k < n; ++k)
            for (std::size_t d = 0; d < c; ++d) tmp[c * k + d] = a[c * order[k] + d];
        std::copy(tmp, tmp + c * n, a);
    };
    state.for_each_field(
        [&](const FieldInfo& info, auto& array) { permute(array.data(), info.components); });
    for (WallHistory& h : walls.histories()) {  // configured or not, as every array
        permute(h.spring.data(), 3);
        permute(h.set.data(), 1);
    }
}

}  // namespace tumbler
