// A main for a libFuzzer target outside the fuzz build: every file of the
// given files and folders (folders recursively, in name order) is passed
// once to LLVMFuzzerTestOneInput, as `fuzz_x -runs=0 DIR` would. The
// replay tests of tests/fuzz/replay.cmake run it over the seeds.
//   fuzz_x_replay [--ext=.a,.b] [--max-bytes=N] [--prefix=.ext:BYTE]... PATH...
// --ext keeps only files with one of the extensions, --max-bytes skips
// larger files, --prefix puts a byte before each file of an extension
// (fuzz_mesh's reader-choosing byte). A crash or an uncaught exception
// names the input and fails; so does a run that replays nothing.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cinttypes>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include <unistd.h>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);
extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv) __attribute__((weak));

namespace fs = std::filesystem;

namespace {

char g_current[4096] = "";

void on_signal(int sig) {
    const char* what = "fuzz replay: crashed on ";
    if (::write(STDERR_FILENO, what, std::strlen(what)) < 0 ||
        ::write(STDERR_FILENO, g_current, std::strlen(g_current)) < 0 || ::write(STDERR_FILENO, "\n", 1) < 0) {
        // Nothing more to do: the signal is raised again below.
    }
    std::signal(sig, SIG_DFL);
    std::raise(sig);
}

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return s;
}

[[noreturn]] void usage(const std::string& message) {
    std::fprintf(stderr, "fuzz replay: %s\nusage: REPLAY [--ext=.a,.b] [--max-bytes=N] [--prefix=.ext:BYTE]... PATH...\n",
                 message.c_str());
    std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<std::string> exts;
    uintmax_t max_bytes = UINTMAX_MAX;
    std::map<std::string, unsigned char> prefixes;
    std::vector<fs::path> roots;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a.rfind("--ext=", 0) == 0) {
            std::string list = a.substr(6);
            for (size_t b = 0; b <= list.size();) {
                const size_t e = std::min(list.find(',', b), list.size());
                if (e > b) exts.push_back(lower(list.substr(b, e - b)));
                b = e + 1;
            }
        } else if (a.rfind("--max-bytes=", 0) == 0) {
            max_bytes = std::strtoumax(a.c_str() + 12, nullptr, 10);
        } else if (a.rfind("--prefix=", 0) == 0) {
            const size_t colon = a.find(':');
            if (colon == std::string::npos) usage("--prefix needs .ext:BYTE");
            prefixes[lower(a.substr(9, colon - 9))] = static_cast<unsigned char>(std::atoi(a.c_str() + colon + 1));
        } else if (a.rfind("--", 0) == 0) {
            usage("unknown option " + a);
        } else {
            roots.emplace_back(a);
        }
    }
    if (roots.empty()) usage("no inputs given");

    std::vector<fs::path> files;
    for (const fs::path& r : roots) {
        if (fs::is_directory(r)) {
            for (const auto& e : fs::recursive_directory_iterator(r)) {
                if (e.is_regular_file()) files.push_back(e.path());
            }
        } else if (fs::is_regular_file(r)) {
            files.push_back(r);
        } else {
            usage(r.string() + " is not a file or a folder");
        }
    }
    std::sort(files.begin(), files.end());

    if (LLVMFuzzerInitialize) LLVMFuzzerInitialize(&argc, &argv);
    for (int sig : {SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL}) std::signal(sig, on_signal);

    const auto start = std::chrono::steady_clock::now();
    size_t replayed = 0, skipped = 0;
    for (const fs::path& f : files) {
        const std::string ext = lower(f.extension().string());
        if ((!exts.empty() && std::find(exts.begin(), exts.end(), ext) == exts.end()) || fs::file_size(f) > max_bytes) {
            ++skipped;
            continue;
        }
        std::ifstream in(f, std::ios::binary);
        std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        if (!in.good() && !in.eof()) usage("cannot read " + f.string());
        if (const auto p = prefixes.find(ext); p != prefixes.end()) bytes.insert(bytes.begin(), char(p->second));
        std::snprintf(g_current, sizeof g_current, "%s", f.string().c_str());
        try {
            LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
        } catch (const std::exception& e) {
            std::fprintf(stderr, "fuzz replay: %s: uncaught exception: %s\n", g_current, e.what());
            return 1;
        } catch (...) {
            std::fprintf(stderr, "fuzz replay: %s: uncaught exception\n", g_current);
            return 1;
        }
        ++replayed;
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::fprintf(stderr, "fuzz replay: %zu inputs replayed, %zu skipped, in %.2f s\n", replayed, skipped, seconds);
    return replayed > 0 ? 0 : 1;
}
