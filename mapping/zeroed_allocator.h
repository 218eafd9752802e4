// An allocator for large arrays of zero-initialised trivially copyable
// values (the illumination maps' texels, their density pyramids, the
// sorted splats): memory comes from calloc, or for blocks of 8 MiB and more
// straight from mmap in huge pages where the system allows them, fresh zero
// pages the kernel maps on first touch, so that an array of hundreds of MiB
// costs no serial memset and its pages are touched first by the tasks that
// fill them.
// Value-initialisation (resize) constructs nothing and relies on that zero
// memory, so a vector using it must only grow: a resize back up after a
// shrink would not zero the elements again.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <type_traits>
#include <utility>

#include <sys/mman.h>

namespace caustica {

namespace zeroed_detail {

constexpr size_t kHugePage = size_t(2) << 20;
// Blocks of at least this many bytes are mapped on their own, in huge pages
// where the system allows them: a fault maps 2 MiB of zeros at once instead
// of 4 KiB, and page faults are the cost of first touching such arrays.
constexpr size_t kLarge = size_t(8) << 20;

inline size_t huge_round(size_t bytes) { return (bytes + kHugePage - 1) / kHugePage * kHugePage; }

// Fresh zero pages for `bytes`, aligned to a huge page.
inline void* map_large(size_t bytes) {
    const size_t size = huge_round(bytes), span = size + kHugePage;
    void* raw = mmap(nullptr, span, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (raw == MAP_FAILED) throw std::bad_alloc();
    const auto start = reinterpret_cast<uintptr_t>(raw);
    const uintptr_t aligned = (start + kHugePage - 1) / kHugePage * kHugePage;
    if (aligned > start) munmap(raw, aligned - start);
    if (const uintptr_t end = start + span, used = aligned + size; end > used) {
        munmap(reinterpret_cast<void*>(used), end - used);
    }
    void* p = reinterpret_cast<void*>(aligned);
    madvise(p, size, MADV_HUGEPAGE);  // advice only: fine if refused
    return p;
}

}  // namespace zeroed_detail

template <class T>
struct ZeroedAllocator {
    static_assert(std::is_trivially_copyable_v<T> && std::is_trivially_destructible_v<T>);
    static constexpr size_t kLarge = zeroed_detail::kLarge;
    using value_type = T;

    ZeroedAllocator() = default;
    template <class U>
    ZeroedAllocator(const ZeroedAllocator<U>&) noexcept {}  // NOLINT: rebinding is implicit

    T* allocate(size_t n) {
        if (n > kLarge / sizeof(T)) return static_cast<T*>(zeroed_detail::map_large(n * sizeof(T)));
        void* p = std::calloc(n, sizeof(T));
        if (!p) throw std::bad_alloc();
        return static_cast<T*>(p);
    }
    void deallocate(T* p, size_t n) noexcept {
        if (n > kLarge / sizeof(T)) {
            munmap(p, zeroed_detail::huge_round(n * sizeof(T)));
        } else {
            std::free(p);
        }
    }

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
