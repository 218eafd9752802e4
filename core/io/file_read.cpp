#include "core/io/file_read.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "core/distributed.h"
#include "core/error.h"

namespace caustica {

namespace {

std::string kind_of(mode_t mode) {
    if (S_ISDIR(mode)) return "a directory";
    if (S_ISFIFO(mode)) return "a FIFO";
    if (S_ISCHR(mode)) return "a character device";
    if (S_ISBLK(mode)) return "a block device";
    if (S_ISSOCK(mode)) return "a socket";
    return "not a regular file";
}

// Exact below 1 MiB and for whole MiB (the limits); otherwise the bytes with
// the MiB beside them, so that a file just over a limit does not read as equal.
std::string size_text(uint64_t bytes) {
    constexpr uint64_t kMiB = uint64_t(1) << 20;
    if (bytes >= kMiB && bytes % kMiB == 0) return std::to_string(bytes / kMiB) + " MiB";
    if (bytes < kMiB) return std::to_string(bytes) + " bytes";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%llu bytes (%.1f MiB)", static_cast<unsigned long long>(bytes),
                  static_cast<double>(bytes) / kMiB);
    return buf;
}

}  // namespace

uint64_t physical_memory_bytes() {
    const long pages = ::sysconf(_SC_PHYS_PAGES);
    const long page_size = ::sysconf(_SC_PAGESIZE);
    return pages > 0 && page_size > 0 ? uint64_t(pages) * uint64_t(page_size) : 0;
}

namespace {
std::atomic<uint64_t> budget_override{0};
}  // namespace

uint64_t input_memory_budget() {
    if (const uint64_t b = budget_override.load(std::memory_order_relaxed)) return b;
    const uint64_t memory = physical_memory_bytes();
    // The ranks of a render across processes on this machine share it.
    const auto local = static_cast<uint64_t>(dist::local_size());
    return (memory > 0 ? memory / 2 : uint64_t(1) << 34) / local;
}

void set_input_memory_budget(uint64_t bytes) { budget_override.store(bytes, std::memory_order_relaxed); }

std::string lowercase_extension(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return ext;
}

void require_regular_file(const std::string& path, const std::string& what) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
        throw InputError(path, 0, "", "cannot open the " + what + ": " + std::strerror(errno));
    }
    if (!S_ISREG(st.st_mode)) {
        throw InputError(path, 0, "", "the " + what + " is " + kind_of(st.st_mode) +
                                          ", not a regular file");
    }
}

std::string read_input_file(const std::string& path, const std::string& what, uint64_t max_bytes) {
    require_regular_file(path, what);
    // O_NONBLOCK: should the path have been swapped for a FIFO since the
    // check, open() must not wait for a writer; fstat below refuses it.
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (fd < 0) {
        throw InputError(path, 0, "", "cannot open the " + what + ": " + std::strerror(errno));
    }
    struct Closer {
        int fd;
        ~Closer() { ::close(fd); }
    } closer{fd};
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        throw InputError(path, 0, "", "the " + what + " is not a regular file");
    }
    const uint64_t size = static_cast<uint64_t>(st.st_size);
    if (size > max_bytes) {
        throw InputError(path, 0, "", "the " + what + " is " + size_text(size) +
                                          ", more than the " + size_text(max_bytes) +
                                          " allowed for it");
    }
    std::string text(size, '\0');
    size_t done = 0;
    while (done < size) {
        const ssize_t n = ::read(fd, text.data() + done, size - done);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) {
            throw InputError(path, 0, "", "cannot read the " + what + ": " + std::strerror(errno));
        }
        if (n == 0) {
            throw InputError(path, 0, "", "the " + what + " shrank while it was read (" +
                                              std::to_string(done) + " of " +
                                              std::to_string(size) + " bytes)");
        }
        done += static_cast<size_t>(n);
    }
    return text;
}

}  // namespace caustica
