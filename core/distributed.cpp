#include "core/distributed.h"

#include <algorithm>
#include <chrono>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include "core/process_load.h"

#ifdef CAUSTICA_HAVE_MPI
#include <mpi.h>
#endif

namespace caustica::dist {

namespace {

int g_rank = 0, g_size = 1;
[[maybe_unused]] bool g_started = false;
uint64_t g_bytes = 0;
double g_init_seconds = 0.0;
double g_init_cpu_seconds = 0.0;
double g_seconds = 0.0;

// Times one collective into g_seconds.
struct Timed {
    std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
    ~Timed() { g_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); }
};

#ifdef CAUSTICA_HAVE_MPI
// MPI counts are int: large reductions (and broadcasts) go in pieces of at
// most 2^27 elements.
constexpr size_t kPiece = size_t(1) << 27;

template <class T>
void reduce_in_pieces(T* data, size_t n, MPI_Datatype type, MPI_Op op) {
    if (!g_started) return;
    Timed timed;
    for (size_t at = 0; at < n; at += kPiece) {
        const int count = static_cast<int>(std::min(kPiece, n - at));
        MPI_Allreduce(MPI_IN_PLACE, data + at, count, type, op, MPI_COMM_WORLD);
    }
    g_bytes += 2 * n * sizeof(T);
}
#endif

}  // namespace

bool launched_by_mpi() {
    for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"}) {
        if (std::getenv(v)) return true;
    }
    return false;
}

int local_size() {
    // Open MPI's ranks on this node; one elsewhere (a per-node budget then
    // errs on the generous side).
    if (g_size == 1) return 1;
    if (const char* v = std::getenv("OMPI_COMM_WORLD_LOCAL_SIZE")) {
        const int n = std::atoi(v);
        if (n >= 1) return n;
    }
    return 1;
}

bool built_with_mpi() {
#ifdef CAUSTICA_HAVE_MPI
    return true;
#else
    return false;
#endif
}

void init(int* argc, char*** argv) {
#ifdef CAUSTICA_HAVE_MPI
    if (!launched_by_mpi()) return;
    int provided = 0;
    const auto start = std::chrono::steady_clock::now();
    const double cpu_start = process_cpu_seconds();
    // Only the main thread calls MPI; TBB's workers never do.
    MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
    g_init_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    g_init_cpu_seconds = process_cpu_seconds() - cpu_start;
    g_started = true;
    MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
    MPI_Comm_size(MPI_COMM_WORLD, &g_size);
    std::atexit(finalize);
#else
    (void)argc;
    (void)argv;
#endif
}

void finalize() {
#ifdef CAUSTICA_HAVE_MPI
    if (!g_started) return;
    g_started = false;
    int finalized = 0;
    MPI_Finalized(&finalized);
    if (!finalized) MPI_Finalize();
#endif
}

void abort_all(int status) {
#ifdef CAUSTICA_HAVE_MPI
    if (g_started && g_size > 1) MPI_Abort(MPI_COMM_WORLD, status);
#else
    (void)status;
#endif
}

int rank() { return g_rank; }
int size() { return g_size; }

std::vector<uint64_t> allgather_counts(uint64_t mine) {
    std::vector<uint64_t> counts(static_cast<size_t>(g_size), mine);
#ifdef CAUSTICA_HAVE_MPI
    if (g_size > 1) {
        Timed timed;
        unsigned long long m = mine;
        std::vector<unsigned long long> all(counts.size());
        MPI_Allgather(&m, 1, MPI_UNSIGNED_LONG_LONG, all.data(), 1, MPI_UNSIGNED_LONG_LONG, MPI_COMM_WORLD);
        for (size_t r = 0; r < all.size(); ++r) counts[r] = all[r];
    }
#endif
    return counts;
}

void allgather_in_place(void* buffer, const std::vector<uint64_t>& counts, size_t element_bytes) {
#ifdef CAUSTICA_HAVE_MPI
    if (g_size == 1) return;
    Timed timed;
    auto* out = static_cast<unsigned char*>(buffer);
    const size_t n = counts.size();
    uint64_t total = 0;
    for (uint64_t c : counts) total += c * element_bytes;
    if (total <= static_cast<uint64_t>(INT_MAX)) {
        // One Allgatherv of bytes.
        std::vector<int> bytes(n), displs(n);
        uint64_t at = 0;
        for (size_t r = 0; r < n; ++r) {
            bytes[r] = static_cast<int>(counts[r] * element_bytes);
            displs[r] = static_cast<int>(at);
            at += counts[r] * element_bytes;
        }
        MPI_Allgatherv(MPI_IN_PLACE, 0, MPI_BYTE, out, bytes.data(), displs.data(), MPI_BYTE, MPI_COMM_WORLD);
    } else {
        // Beyond int counts: each rank's bytes broadcast from it in pieces.
        uint64_t offset = 0;
        for (size_t r = 0; r < n; ++r) {
            const uint64_t size = counts[r] * element_bytes;
            for (uint64_t at = 0; at < size; at += kPiece) {
                const int piece = static_cast<int>(std::min<uint64_t>(kPiece, size - at));
                MPI_Bcast(out + offset + at, piece, MPI_BYTE, static_cast<int>(r), MPI_COMM_WORLD);
            }
            offset += size;
        }
    }
    g_bytes += total;
#else
    (void)buffer;
    (void)counts;
    (void)element_bytes;
#endif
}

#ifdef CAUSTICA_HAVE_MPI
void allreduce_sum(double* data, size_t n) { reduce_in_pieces(data, n, MPI_DOUBLE, MPI_SUM); }
void allreduce_sum(uint32_t* data, size_t n) { reduce_in_pieces(data, n, MPI_UINT32_T, MPI_SUM); }
void allreduce_sum(uint64_t* data, size_t n) { reduce_in_pieces(data, n, MPI_UINT64_T, MPI_SUM); }
void allreduce_max(float* data, size_t n) { reduce_in_pieces(data, n, MPI_FLOAT, MPI_MAX); }
void allreduce_max(double* data, size_t n) { reduce_in_pieces(data, n, MPI_DOUBLE, MPI_MAX); }
void allreduce_min(uint64_t* data, size_t n) { reduce_in_pieces(data, n, MPI_UINT64_T, MPI_MIN); }
#else
void allreduce_sum(double*, size_t) {}
void allreduce_sum(uint32_t*, size_t) {}
void allreduce_sum(uint64_t*, size_t) {}
void allreduce_max(float*, size_t) {}
void allreduce_max(double*, size_t) {}
void allreduce_min(uint64_t*, size_t) {}
#endif

double slowest(double seconds) {
    allreduce_max(&seconds, 1);
    return seconds;
}

bool any_rank(bool value) {
    uint64_t v = value ? 1 : 0;
    allreduce_sum(&v, 1);
    return v > 0;
}

bool same_on_all(uint64_t value) {
    if (g_size == 1) return true;
    uint64_t lo = value, hi = value;
#ifdef CAUSTICA_HAVE_MPI
    Timed timed;
    MPI_Allreduce(MPI_IN_PLACE, &lo, 1, MPI_UINT64_T, MPI_MIN, MPI_COMM_WORLD);
    MPI_Allreduce(MPI_IN_PLACE, &hi, 1, MPI_UINT64_T, MPI_MAX, MPI_COMM_WORLD);
#endif
    return lo == hi;
}

double init_seconds() { return g_init_seconds; }
double init_cpu_seconds() { return g_init_cpu_seconds; }

uint64_t bytes_moved() { return g_bytes; }
double seconds_in_collectives() { return g_seconds; }

}  // namespace caustica::dist
