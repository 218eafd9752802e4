// An allocator for large arrays of zero-initialised trivially copyable
// values (the illumination maps' texels, their density pyramids): memory
// comes from calloc, whose large blocks are fresh zero pages the kernel maps
// on first touch, so that an array of hundreds of MiB costs no serial
// memset and its pages are touched first by the tasks that fill them.
// Value-initialisation (resize) constructs nothing and relies on that zero
// memory, so a vector using it must only grow: a resize back up after a
// shrink would not zero the elements again.
#pragma once

#include <cstddef>
#include <cstdlib>
#include <new>
#include <type_traits>
#include <utility>

namespace caustica {

template <class T>
struct ZeroedAllocator {
    static_assert(std::is_trivially_copyable_v<T> && std::is_trivially_destructible_v<T>);
    using value_type = T;

    ZeroedAllocator() = default;
    template <class U>
    ZeroedAllocator(const ZeroedAllocator<U>&) noexcept {}  // NOLINT: rebinding is implicit

    T* allocate(size_t n) {
        void* p = std::calloc(n, sizeof(T));
        if (!p) throw std::bad_alloc();
        return static_cast<T*>(p);
    }
    void deallocate(T* p, size_t) noexcept { std::free(p); }

    // T() on calloc'd memory: the zero bytes already are its value (every T
    // used here is zero when all its bytes are).
    template <class U>
    void construct(U*) noexcept {}
    template <class U, class... Args>
    void construct(U* p, Args&&... args) {
        ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
    }

    template <class U>
    bool operator==(const ZeroedAllocator<U>&) const noexcept {
        return true;
    }
};

}  // namespace caustica
