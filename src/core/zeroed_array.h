// A fixed-size array of trivially copyable values that starts as all zero bytes, taken from
// calloc: for large sizes the system hands out pages that are zero until first written, so
// an array that is mostly never touched (the fine levels of an illumination map that only
// coarse splats reach) costs neither the time to clear it nor the memory.
#pragma once

#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>
#include <type_traits>

namespace penumbra {

template <class T>
class ZeroedArray {
    static_assert(std::is_trivially_copyable_v<T>, "zero bytes must be a valid T");

  public:
    ZeroedArray() = default;

    // Replaces the contents with n zero values.
    void assign_zero(size_t n) {
        data_.reset();
        size_ = 0;
        if (n == 0) return;
        void* p = std::calloc(n, sizeof(T));
        if (!p) throw std::bad_alloc();
        data_.reset(static_cast<T*>(p));
        size_ = n;
    }
    // Sets every value back to zero (this does touch every page).
    void clear() {
        if (size_) std::memset(static_cast<void*>(data_.get()), 0, size_ * sizeof(T));
    }

    T* data() { return data_.get(); }
    const T* data() const { return data_.get(); }
    size_t size() const { return size_; }

  private:
    struct Free {
        void operator()(T* p) const { std::free(p); }
    };
    std::unique_ptr<T, Free> data_;
    size_t size_ = 0;
};

}  // namespace penumbra
