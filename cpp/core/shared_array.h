#pragma once
//! A fixed-size heap array whose storage can be shared with numpy views.
//!
//! Views handed to Python hold a copy of the shared pointer, so they stay valid (though stale)
//! after the engine reallocates, e.g. when particles are added: no dangling memory, ever.
#include <algorithm>
#include <cstddef>
#include <memory>

namespace tumbler {

template <class T>
class SharedArray {
  public:
    SharedArray() = default;
    explicit SharedArray(std::size_t size, T fill = T{})
        : data_(new T[size > 0 ? size : 1], std::default_delete<T[]>()), size_(size) {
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
    std::shared_ptr<T> data_;
    std::size_t size_ = 0;
};

}  // namespace tumbler
