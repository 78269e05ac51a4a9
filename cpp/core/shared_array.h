#pragma once
//! A fixed-size heap array whose storage can be shared with numpy views.
//!
//! Views handed to Python hold a copy of the shared pointer, so they stay valid (though stale)
//! after the engine reallocates, e.g. when particles are added: no dangling memory, ever.
#include <algorithm>
#include <cstddef>
#include <memory>
#include <new>
#include <type_traits>
#include <vector>

#ifdef __linux__
#include <sys/mman.h>
#endif

namespace tumbler {

inline constexpr std::size_t kCacheLine = 64;  //!< [bytes]

namespace detail {
//! Arrays from this size on are aligned to 2 MiB and marked for transparent huge pages: a
//! large bed's step streams some twenty arrays, and with 4 KiB pages the TLB misses of the
//! streams cost as much as a phase (docs/performance.md).
inline constexpr std::size_t kHugePage = std::size_t{2} << 20;  //!< [bytes]
inline std::size_t alignment_for(std::size_t bytes) {
    return bytes >= kHugePage ? kHugePage : kCacheLine;
}
inline void* allocate_bytes(std::size_t bytes) {
    const std::size_t alignment = alignment_for(bytes);
    void* p = ::operator new(bytes, std::align_val_t{alignment});
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    // A hint: failure is harmless.
    if (alignment == kHugePage) madvise(p, bytes, MADV_HUGEPAGE);
#endif
    return p;
}
inline void free_bytes(void* p, std::size_t bytes) {
    ::operator delete(p, std::align_val_t{alignment_for(bytes)});
}
}  // namespace detail

//! std::allocator with cache-line aligned storage (huge pages for large arrays), for vectors
//! that vectorised loops stream.
template <class T>
struct CacheLineAllocator {
    using value_type = T;
    CacheLineAllocator() = default;
    template <class U>
    CacheLineAllocator(const CacheLineAllocator<U>&) {}
    T* allocate(std::size_t n) { return static_cast<T*>(detail::allocate_bytes(n * sizeof(T))); }
    void deallocate(T* p, std::size_t n) { detail::free_bytes(p, n * sizeof(T)); }
    template <class U>
    bool operator==(const CacheLineAllocator<U>&) const {
        return true;
    }
    template <class U>
    bool operator!=(const CacheLineAllocator<U>&) const {
        return false;
    }
};
template <class T>
using AlignedVector = std::vector<T, CacheLineAllocator<T>>;

template <class T>
class SharedArray {
  public:
    SharedArray() = default;
    explicit SharedArray(std::size_t size, T fill = T{}) : data_(allocate(size)), size_(size) {
        std::fill(data_.get(), data_.get() + size_, fill);
    }
    //! A new array of `size` holding the first min(size, this->size()) values of this one.
    SharedArray resized(std::size_t size, T fill = T{}) const {
        SharedArray out(size, fill);
        std::copy(data(), data() + std::min(size, size_), out.data());
        return out;
    }
    T* data() { return data_.get(); }
    const T* data() const { return data_.get(); }
    T& operator[](std::size_t i) { return data_.get()[i]; }
    const T& operator[](std::size_t i) const { return data_.get()[i]; }
    std::size_t size() const { return size_; }
    const std::shared_ptr<T>& owner() const { return data_; }

  private:
    //! Cache-line aligned storage: the vectorised loops over particle ranges then start on a
    //! line at every worker boundary (boundaries are multiples of kRangeGranule particles).
    static std::shared_ptr<T> allocate(std::size_t size) {
        static_assert(std::is_trivially_default_constructible_v<T>, "plain values only");
        const std::size_t bytes = (size > 0 ? size : 1) * sizeof(T);
        T* p = static_cast<T*>(detail::allocate_bytes(bytes));
        return std::shared_ptr<T>(p, [bytes](T* q) { detail::free_bytes(q, bytes); });
    }
    std::shared_ptr<T> data_;
    std::size_t size_ = 0;
};

}  // namespace tumbler
