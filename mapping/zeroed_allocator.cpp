#include "mapping/zeroed_allocator.h"

#include <sys/mman.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <mutex>
#include <tuple>
#include <unordered_map>
#include <vector>

namespace caustica::zeroed_detail {

namespace {

constexpr size_t kHugePage = size_t(2) << 20;
constexpr size_t kMaxCached = size_t(2) << 30;
constexpr size_t kZeroChunk = size_t(1) << 20;  // bytes zeroed per parallel task

size_t huge_round(size_t bytes) { return (bytes + kHugePage - 1) / kHugePage * kHugePage; }

// Fresh zero pages for `size` bytes (a multiple of kHugePage), aligned to a
// huge page.
void* map_fresh(size_t size) {
    const size_t span = size + kHugePage;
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

void zero(void* p, size_t bytes) {
    auto* b = static_cast<unsigned char*>(p);
    if (bytes <= 8 * kZeroChunk) {
        std::memset(b, 0, bytes);
        return;
    }
    const size_t chunks = (bytes + kZeroChunk - 1) / kZeroChunk;
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, chunks), [&](const tbb::blocked_range<size_t>& r) {
            const size_t lo = r.begin() * kZeroChunk, hi = std::min(bytes, r.end() * kZeroChunk);
            std::memset(b + lo, 0, hi - lo);
        });
}

struct Cache {
    std::mutex mutex;
    std::unordered_map<void*, size_t> handed_out;  // block -> its mapped size
    std::vector<std::pair<void*, size_t>> kept;    // freed blocks, oldest first
    size_t kept_bytes = 0;
    size_t cap = 0;

    Cache() {
        const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
        const size_t ram = pages > 0 && page > 0 ? size_t(pages) * size_t(page) : 0;
        cap = std::min(kMaxCached, ram / 8);
    }
};

// Never destroyed: arrays in static objects may be freed after it would be.
Cache& cache() {
    static Cache* c = new Cache;
    return *c;
}

}  // namespace

void* take_block(size_t bytes) {
    const size_t size = huge_round(std::max<size_t>(bytes, 1));
    Cache& c = cache();
    void* p = nullptr;
    size_t got = 0;
    {
        const std::lock_guard<std::mutex> lock(c.mutex);
        // The smallest kept block that holds `size`, if no more than twice it.
        size_t best = c.kept.size();
        for (size_t k = 0; k < c.kept.size(); ++k) {
            const size_t s = c.kept[k].second;
            if (s >= size && s <= 2 * size && (best == c.kept.size() || s < c.kept[best].second)) {
                best = k;
            }
        }
        if (best < c.kept.size()) {
            std::tie(p, got) = c.kept[best];
            c.kept.erase(c.kept.begin() + static_cast<std::ptrdiff_t>(best));
            c.kept_bytes -= got;
        }
    }
    if (p != nullptr) {
        zero(p, bytes);
    } else {
        got = size;
        p = map_fresh(size);
    }
    const std::lock_guard<std::mutex> lock(c.mutex);
    try {
        c.handed_out.emplace(p, got);
    } catch (...) {
        munmap(p, got);
        throw std::bad_alloc();
    }
    return p;
}

void give_block(void* p) noexcept {
    if (p == nullptr) return;
    Cache& c = cache();
    std::vector<std::pair<void*, size_t>> unmap;
    {
        const std::lock_guard<std::mutex> lock(c.mutex);
        const auto it = c.handed_out.find(p);
        if (it == c.handed_out.end()) return;  // not ours: nothing to do
        const size_t size = it->second;
        c.handed_out.erase(it);
        if (size > c.cap) {
            unmap.emplace_back(p, size);
        } else {
            try {
                c.kept.emplace_back(p, size);
                c.kept_bytes += size;
            } catch (...) {
                unmap.emplace_back(p, size);
            }
            // The oldest blocks go first when the kept ones exceed the cap.
            size_t drop = 0;
            while (c.kept_bytes > c.cap && drop < c.kept.size()) {
                c.kept_bytes -= c.kept[drop].second;
                unmap.push_back(c.kept[drop]);
                ++drop;
            }
            c.kept.erase(c.kept.begin(), c.kept.begin() + static_cast<std::ptrdiff_t>(drop));
        }
    }
    for (const auto& [q, size] : unmap) munmap(q, size);
}

size_t cached_bytes() noexcept {
    Cache& c = cache();
    const std::lock_guard<std::mutex> lock(c.mutex);
    return c.kept_bytes;
}

void release_cached_blocks() noexcept {
    Cache& c = cache();
    std::vector<std::pair<void*, size_t>> unmap;
    {
        const std::lock_guard<std::mutex> lock(c.mutex);
        unmap.swap(c.kept);
        c.kept_bytes = 0;
    }
    for (const auto& [q, size] : unmap) munmap(q, size);
}

}  // namespace caustica::zeroed_detail
