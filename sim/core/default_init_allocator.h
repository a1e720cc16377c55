// An allocator whose value-initialising construct() default-initialises instead, so that
// std::vector<T, DefaultInitAllocator<T>>::resize(n) of a trivial T leaves the memory as it is:
// for a large buffer that a parallel loop fills next, the first touch (and its page faults)
// happens in that loop, on every thread, instead of in a serial zero fill before it.
#pragma once

#include <memory>
#include <new>
#include <type_traits>
#include <utility>

namespace photongate {

template <class T>
class DefaultInitAllocator : public std::allocator<T> {
  public:
    template <class U>
    struct rebind {
        using other = DefaultInitAllocator<U>;
    };
    using std::allocator<T>::allocator;

    template <class U>
    void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
        ::new (static_cast<void*>(p)) U;
    }
    template <class U, class... Args>
    void construct(U* p, Args&&... args) {
        ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
    }
};

}  // namespace photongate
