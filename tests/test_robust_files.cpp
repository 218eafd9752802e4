// Bad-input and fault tests (docs/robustness.md): bounded reads of input files.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "core/io/file_read.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

std::string error_of(const std::string& path, uint64_t max_bytes = kMaxTextInputBytes) {
    try {
        read_input_file(path, "scene file", max_bytes);
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}

TEST(FileRead, ReadsARegularFileWhole) {
    const TempDir dir;
    const std::string path = (dir.path() / "a.toml").string();
    std::ofstream(path, std::ios::binary) << std::string("x = 1\n\0y", 8);
    EXPECT_EQ(read_input_file(path, "scene file"), std::string("x = 1\n\0y", 8));
}

TEST(FileRead, RefusesEverythingThatIsNotARegularFile) {
    const TempDir dir;
    const std::string fifo = (dir.path() / "fifo.toml").string();
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    EXPECT_NE(error_of(fifo).find("is a FIFO, not a regular file"), std::string::npos)
        << error_of(fifo);
    EXPECT_NE(error_of("/dev/zero").find("is a character device"), std::string::npos);
    const fs::path link = dir.path() / "zero.toml";
    fs::create_symlink("/dev/zero", link);
    EXPECT_NE(error_of(link.string()).find("is a character device"), std::string::npos);
    EXPECT_NE(error_of(dir.path().string()).find("is a directory"), std::string::npos);
    const std::string missing = error_of((dir.path() / "missing.toml").string());
    EXPECT_NE(missing.find("cannot open the scene file"), std::string::npos) << missing;
    EXPECT_NE(missing.find("missing.toml"), std::string::npos) << missing;
}

TEST(FileRead, RefusesFilesOverTheLimitNamingBothSizes) {
    const TempDir dir;
    const std::string path = (dir.path() / "big.toml").string();
    std::ofstream(path) << std::string(3000, '#');
    const std::string e = error_of(path, 2048);
    EXPECT_NE(e.find("3000 bytes, more than the 2048 bytes allowed"), std::string::npos) << e;
    EXPECT_EQ(read_input_file(path, "scene file", 3000).size(), 3000u);
}

}  // namespace
}  // namespace caustica
