// An allocator for large arrays of zero-initialised trivially copyable
// values (the illumination maps' texels, their density pyramids, the
// sorted splats and the builder's photon lists): memory comes from calloc,
// or for blocks of 1 MiB and more from blocks mapped on their own, so that
// an array of hundreds of MiB costs no serial memset and its pages are
// touched first by the tasks that fill them. Freed blocks are kept for
// reuse (up to min(2 GiB, RAM / 8) of them) and zeroed again when handed
// out: first touching a fresh page costs far more than zeroing it again
// (about 2 ns per byte against 0.1 on a virtual machine; one build after
// another, e.g. a render's rounds, reuses the last one's blocks).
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

namespace caustica {

namespace zeroed_detail {

// Blocks of at least this many bytes are mapped on their own and reused.
constexpr size_t kLarge = size_t(1) << 20;

// A block of at least `bytes` zero bytes: a freed one of no more than
// twice the size (its first `bytes` zeroed again, in parallel), else
// fresh zero pages (in huge pages where the system allows them). Throws
// std::bad_alloc.
void* take_block(size_t bytes);
// Returns a block from take_block, to be reused or unmapped.
void give_block(void* p) noexcept;
// Bytes of freed blocks kept for reuse (for tests and statistics).
size_t cached_bytes() noexcept;
// Unmaps every kept block.
void release_cached_blocks() noexcept;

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
        if (n > kLarge / sizeof(T))
            return static_cast<T*>(zeroed_detail::take_block(n * sizeof(T)));
        void* p = std::calloc(n, sizeof(T));
        if (!p) throw std::bad_alloc();
        return static_cast<T*>(p);
    }
    void deallocate(T* p, size_t n) noexcept {
        if (n > kLarge / sizeof(T)) {
            zeroed_detail::give_block(p);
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
