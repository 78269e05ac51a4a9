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

namespace tumbler {

inline constexpr std::size_t kCacheLine = 64;  //!< [bytes]

//! std::allocator with cache-line aligned storage, for vectors that vectorised loops stream.
template <class T>
struct CacheLineAllocator {
    using value_type = T;
    CacheLineAllocator() = default;
    template <class U>
    CacheLineAllocator(const CacheLineAllocator<U>&) {}
    T* allocate(std::size_t n) {
        return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t{kCacheLine}));
    }
    void deallocate(T* p, std::size_t) { ::operator delete(p, std::align_val_t{kCacheLine}); }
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
        T* p = static_cast<T*>(::operator new[](bytes, std::align_val_t{kCacheLine}));
        return std::shared_ptr<T>(
            p, [](T* q) { ::operator delete[](q, std::align_val_t{kCacheLine}); });
    }
    std::shared_ptr<T> data_;
    std::size_t size_ = 0;
};

}  // namespace tumbler
