// Bad-input and fault tests (docs/robustness.md): outputs, signals and the
// disk. Signals are sent by the test to a caustica child process once it has
// printed a line of the phase to interrupt; a full disk is a tmpfs of 64 KiB
// mounted by the test.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apps/interrupt_signals.h"
#include "core/interrupt.h"
#include "core/io/image_io.h"
#include "mapping/illumination_map.h"
#include "mapping/photon_map.h"
#include "passes/pass_config.h"
#include "passes/render_job.h"
#include "passes/shooting_pass.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

// A diffuse floor lit by a point light beside a mirror: a caustic, so
// renders have a shooting pass; 8x8 pixels.
const char* const kMirrorScene = R"([camera]
position = [0.5, 3, 0]
look_at = [0.5, 0, 0]
up = [0, 0, -1]
fov_y = 40
resolution = [8, 8]
[materials.floor]
type = "diffuse"
albedo = 0.5
[materials.mirror]
type = "mirror"
reflectance = 0.9
[[shapes]]
type = "quad"
material = "floor"
vertices = [[-0.5, 0, -0.75], [-0.5, 0, 0.75], [1.5, 0, 0.75], [1.5, 0, -0.75]]
[[shapes]]
type = "quad"
material = "mirror"
vertices = [[1, 0, -2], [1, 2, -2], [1, 2, 2], [1, 0, 2]]
[[lights]]
type = "point"
position = [0.5, 1, 0]
intensity = 10
)";

// The same floor without the mirror: no shooting pass, the gathering pass
// starts at once.
const char* const kDiffuseScene = R"([camera]
position = [0.5, 3, 0]
look_at = [0.5, 0, 0]
up = [0, 0, -1]
fov_y = 40
resolution = [4, 4]
[materials.floor]
type = "diffuse"
albedo = 0.5
[[shapes]]
type = "quad"
material = "floor"
vertices = [[-0.5, 0, -0.75], [-0.5, 0, 0.75], [1.5, 0, 0.75], [1.5, 0, -0.75]]
[[lights]]
type = "point"
position = [0.5, 1, 0]
intensity = 10
)";

// A caustica child process whose stdout and stderr the test reads.
class Child {
  public:
    explicit Child(const std::vector<std::string>& args) {
        int fds[2];
        if (::pipe(fds) != 0) throw std::runtime_error("pipe failed");
        pid_ = ::fork();
        if (pid_ < 0) throw std::runtime_error("fork failed");
        if (pid_ == 0) {
            ::dup2(fds[1], STDOUT_FILENO);
            ::dup2(fds[1], STDERR_FILENO);
            ::close(fds[0]);
            ::close(fds[1]);
            // Whatever the test runner ignores or blocks, the child starts
            // with the default actions, as from a terminal.
            ::signal(SIGINT, SIG_DFL);
            ::signal(SIGTERM, SIG_DFL);
            sigset_t none;
            sigemptyset(&none);
            ::sigprocmask(SIG_SETMASK, &none, nullptr);
            std::vector<char*> argv;
            static std::string binary = CAUSTICA_BINARY;
            argv.push_back(binary.data());
            std::vector<std::string> copy = args;
            for (std::string& a : copy) argv.push_back(a.data());
            argv.push_back(nullptr);
            ::execv(binary.c_str(), argv.data());
            ::_exit(127);
        }
        ::close(fds[1]);
        fd_ = fds[0];
    }
    ~Child() {
        if (pid_ > 0 && !reaped_) {
            ::kill(pid_, SIGKILL);
            ::waitpid(pid_, nullptr, 0);
        }
        if (fd_ >= 0) ::close(fd_);
    }

    // Reads output until it contains `text` `count` times (true), or the
    // process ends or 60 s pass (false).
    bool wait_for(const std::string& text, int count = 1) {
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
        while (occurrences(text) < count) {
            if (std::chrono::steady_clock::now() > deadline) return false;
            if (!read_some(100)) return occurrences(text) >= count;
        }
        return true;
    }
    void signal(int sig) const { ::kill(pid_, sig); }
    // Reads to the end and waits: the exit status, or -N when killed by
    // signal N.
    int finish() {
        while (read_some(60000)) {
        }
        int status = 0;
        ::waitpid(pid_, &status, 0);
        reaped_ = true;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
    }
    const std::string& output() const { return output_; }

  private:
    int occurrences(const std::string& text) const {
        int n = 0;
        for (size_t at = output_.find(text); at != std::string::npos;
             at = output_.find(text, at + text.size())) {
            ++n;
        }
        return n;
    }
    // False at end of file.
    bool read_some(int timeout_ms) {
        pollfd p{fd_, POLLIN, 0};
        const int ready = ::poll(&p, 1, timeout_ms);
        if (ready <= 0) return ready == 0 || errno == EINTR;
        char buf[4096];
        const ssize_t n = ::read(fd_, buf, sizeof buf);
        if (n <= 0) return false;
        output_.append(buf, size_t(n));
        return true;
    }

    pid_t pid_ = -1;
    int fd_ = -1;
    bool reaped_ = false;
    std::string output_;
};

// Every file of a folder (dot files too) and its bytes.
std::map<std::string, std::string> snapshot(const std::string& dir) {
    std::map<std::string, std::string> files;
    for (const auto& e : fs::directory_iterator(dir)) {
        files[e.path().filename().string()] = testing::read_text(e.path().string());
    }
    return files;
}

bool has_temporary(const std::string& dir) {
    for (const auto& e : fs::directory_iterator(dir)) {
        if (e.path().filename().string().find(".tmp-") != std::string::npos) return true;
    }
    return false;
}

void write_file(const std::string& path, const std::string& text) {
    std::ofstream(path, std::ios::binary) << text;
}

nlohmann::json read_json(const std::string& path) {
    return nlohmann::json::parse(testing::read_text(path));
}

// A tmpfs of `bytes` mounted on a fresh folder, unmounted at destruction.
class SmallDisk {
  public:
    explicit SmallDisk(const TempDir& dir, size_t bytes) : path_(dir.file("disk")) {
        fs::create_directories(path_);
        const std::string options = "size=" + std::to_string(bytes);
        mounted_ = ::mount("tmpfs", path_.c_str(), "tmpfs", 0, options.c_str()) == 0;
        if (!mounted_) error_ = std::strerror(errno);
    }
    ~SmallDisk() {
        if (mounted_) ::umount2(path_.c_str(), MNT_DETACH);
    }
    bool mounted() const { return mounted_; }
    const std::string& error() const { return error_; }
    const std::string& path() const { return path_; }

  private:
    std::string path_;
    bool mounted_ = false;
    std::string error_;
};

// Fills the file system holding `dir` until a write fails.
void fill(const std::string& dir) {
    const std::string path = dir + "/filler";
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ASSERT_GE(fd, 0);
    const std::vector<char> block(4096, 'x');
    while (::write(fd, block.data(), block.size()) > 0) {
    }
    // A last partial block, byte by byte.
    while (::write(fd, block.data(), 1) > 0) {
    }
    ::close(fd);
}

// Runs `script` with bash, whose last command execs caustica (as $BIN): the
// process keeps the shell's PID ($$), so the script can leave files named
// after the PID caustica will have.
testing::RunResult run_script(const std::string& script) {
    const std::string cmd = "BIN=" + std::string(CAUSTICA_BINARY) + " bash -c '" + script + "' 2>&1";
    FILE* pipe = ::popen(cmd.c_str(), "r");
    std::string out;
    char buf[4096];
    while (size_t n = std::fread(buf, 1, sizeof buf, pipe)) out.append(buf, n);
    const int status = ::pclose(pipe);
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

// Every regular file of a folder (dot files too) and its bytes.
std::map<std::string, std::string> file_snapshot(const std::string& dir) {
    std::map<std::string, std::string> files;
    for (const auto& e : fs::directory_iterator(dir)) {
        if (!e.is_regular_file()) continue;
        files[e.path().filename().string()] = testing::read_text(e.path().string());
    }
    return files;
}

// ----------------------------------------------------------- the full disk

TEST(RobustOutput, FullDiskKeepsTheEarlierRenderAndExitsOne) {
    TempDir dir;
    SmallDisk disk(dir, 64 << 10);
    if (!disk.mounted()) GTEST_SKIP() << "cannot mount a tmpfs here: " << disk.error();
    const std::string scene = dir.write("room/scene.toml", kMirrorScene);
    const std::string common = "render " + scene + " --out " + disk.path() +
                               " --set shoot.photons=2000 --set gather.spp=1";
    const testing::RunResult first = testing::run_caustica(common);
    ASSERT_EQ(first.status, 0) << first.output;
    const auto before = snapshot(disk.path());
    ASSERT_GT(before.at("room.exr").size(), 0u);

    // 128x128 with more layers: the EXR alone exceeds the disk.
    const testing::RunResult second = testing::run_caustica(
        common + " --scale 16 --set output.layers=[albedo,variance,radius]");
    EXPECT_EQ(second.status, 1) << second.output;
    EXPECT_NE(second.output.find("No space left on device"), std::string::npos) << second.output;
    EXPECT_NE(second.output.find(disk.path() + "/room."), std::string::npos) << second.output;
    EXPECT_EQ(second.output.find("wrote"), std::string::npos) << second.output;
    EXPECT_EQ(snapshot(disk.path()), before) << "the earlier render changed";
    EXPECT_FALSE(has_temporary(disk.path()));
}

TEST(RobustOutput, FullDiskFailsEveryWriterAndKeepsTheOldFile) {
    TempDir dir;
    SmallDisk disk(dir, 64 << 10);
    if (!disk.mounted()) GTEST_SKIP() << "cannot mount a tmpfs here: " << disk.error();
    const std::string text = disk.path() + "/convergence.csv";
    const std::string exr = disk.path() + "/image.exr";
    const std::string png = disk.path() + "/image.png";
    write_text_file_atomic(text, "old\n");
    LayeredImage small{2, 2, {{"", std::vector<float>(12, 0.5f)}}};
    write_exr(exr, small);
    write_png_preview(png, 2, 2, small.layers[0].rgb);
    const auto before = snapshot(disk.path());
    fill(disk.path());

    // Noise compresses badly: no library buffer absorbs it.
    std::vector<float> noise(3 * 64 * 64);
    for (size_t i = 0; i < noise.size(); ++i) noise[i] = float((i * 2654435761u) % 1000) / 999.0f;
    const LayeredImage big{64, 64, {{"", noise}}};
    auto expect_failure = [&](auto write, const std::string& path) {
        try {
            write();
            ADD_FAILURE() << "no error writing " << path;
        } catch (const std::runtime_error& e) {
            EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("No space left"), std::string::npos) << e.what();
        }
    };
    expect_failure([&] { write_text_file_atomic(text, std::string(100000, 'y')); }, text);
    expect_failure([&] { write_exr(exr, big); }, exr);
    expect_failure([&] { write_png_preview(png, 64, 64, noise); }, png);
    std::map<std::string, std::string> after = snapshot(disk.path());
    after.erase("filler");
    EXPECT_EQ(after, before);
}

TEST(RobustOutput, MeshOnAFullDiskExitsOne) {
    TempDir dir;
    SmallDisk disk(dir, 64 << 10);
    if (!disk.mounted()) GTEST_SKIP() << "cannot mount a tmpfs here: " << disk.error();
    fill(disk.path());
    const std::string out = disk.path() + "/glass.ply";
    const testing::RunResult r = testing::run_caustica("mesh tumbler --out " + out);
    EXPECT_EQ(r.status, 1) << r.output;
    EXPECT_NE(r.output.find("caustica: error: cannot write '" + out + "'"), std::string::npos)
        << r.output;
    EXPECT_NE(r.output.find("No space left on device"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(out));
    EXPECT_FALSE(has_temporary(disk.path()));
}

TEST(RobustOutput, AReadOnlyOutputFolderFailsBeforeAnyPass) {
    TempDir dir;
    SmallDisk disk(dir, 1 << 20);
    if (!disk.mounted()) GTEST_SKIP() << "cannot mount a tmpfs here: " << disk.error();
    const std::string scene = dir.write("room/scene.toml", kMirrorScene);
    const std::string common = "render " + scene + " --out " + disk.path() +
                               " --set shoot.photons=2000 --set gather.spp=1";
    const testing::RunResult first = testing::run_caustica(common);
    ASSERT_EQ(first.status, 0) << first.output;
    const auto before = snapshot(disk.path());
    if (::mount("tmpfs", disk.path().c_str(), "tmpfs", MS_REMOUNT | MS_RDONLY, nullptr) != 0) {
        GTEST_SKIP() << "cannot remount the tmpfs read-only: " << std::strerror(errno);
    }
    // The lock file exists from the first render: found anyway.
    const testing::RunResult r = testing::run_caustica(common);
    EXPECT_EQ(r.status, 1) << r.output;
    EXPECT_NE(r.output.find("caustica: error: cannot write to output folder " + disk.path() +
                            ": Read-only file system"),
              std::string::npos)
        << r.output;
    EXPECT_EQ(r.output.find("shoot"), std::string::npos) << "a pass ran first:\n" << r.output;
    EXPECT_EQ(r.output.find("gather"), std::string::npos) << "a pass ran first:\n" << r.output;
    EXPECT_EQ(snapshot(disk.path()), before);
}

TEST(RobustOutput, AFolderInTheWayOfOneOutputRenamesNothing) {
    TempDir dir;
    const std::string scene = dir.write("floor.toml", kDiffuseScene);
    const std::string out = dir.file("out");
    const std::string common = "render " + scene + " --out " + out + " --set gather.spp=1";
    const testing::RunResult first = testing::run_caustica(common + " --seed 1");
    ASSERT_EQ(first.status, 0) << first.output;
    fs::remove(out + "/floor.combined.png");
    fs::create_directories(out + "/floor.combined.png/x");
    const auto before = file_snapshot(out);
    ASSERT_TRUE(before.count("floor.exr") && before.count("floor.stats.json"));

    const testing::RunResult r = testing::run_caustica(common + " --seed 2");
    EXPECT_EQ(r.status, 1) << r.output;
    EXPECT_NE(r.output.find("caustica: error: cannot write PNG '" + out +
                            "/floor.combined.png': the target is a folder; nothing was renamed"),
              std::string::npos)
        << r.output;
    EXPECT_EQ(r.output.find("wrote"), std::string::npos) << r.output;
    EXPECT_EQ(file_snapshot(out), before) << "a file was replaced";
    EXPECT_TRUE(fs::is_directory(out + "/floor.combined.png/x"));
    EXPECT_FALSE(has_temporary(out));
}

// A symlink to a regular file is replaced by the new file (the file it
// pointed to is kept); a symlink to a folder is refused like a folder.
TEST(RobustOutput, ASymlinkTargetIsReplacedOnlyWhenItLeadsToAFile) {
    TempDir dir;
    const std::string kept = dir.write("kept.txt", "old\n");
    const std::string link = dir.file("out.txt");
    fs::create_symlink(kept, link);
    write_text_file_atomic(link, "new\n");
    EXPECT_FALSE(fs::is_symlink(link));
    EXPECT_EQ(testing::read_text(link), "new\n");
    EXPECT_EQ(testing::read_text(kept), "old\n");

    fs::create_directories(dir.file("folder"));
    const std::string to_folder = dir.file("to_folder.txt");
    fs::create_symlink(dir.file("folder"), to_folder);
    StagedFiles files;
    files.add_text(dir.file("first.txt"), "1\n");
    files.add_text(to_folder, "2\n");
    EXPECT_THROW(files.commit(), std::runtime_error);
    EXPECT_FALSE(fs::exists(dir.file("first.txt"))) << "renamed before the check";
    EXPECT_TRUE(fs::is_symlink(to_folder));
}

// ----------------------------------------------------------------- signals

TEST(RobustOutput, SigintDuringTheGatheringPassWritesThePartialImageAndExits130) {
    TempDir dir;
    const std::string scene = dir.write("floor.toml", kDiffuseScene);
    Child child({"render", scene, "--out", dir.file("out"), "--threads", "1", "--set",
                 "gather.spp=10000000"});
    ASSERT_TRUE(child.wait_for("gather 0%")) << child.output();
    child.signal(SIGINT);
    EXPECT_EQ(child.finish(), 130) << child.output();
    EXPECT_NE(child.output().find("interrupted during the gathering pass"), std::string::npos)
        << child.output();
    ASSERT_TRUE(fs::exists(dir.file("out/floor.exr"))) << child.output();
    const nlohmann::json stats = read_json(dir.file("out/floor.stats.json"));
    EXPECT_TRUE(stats["interrupted"].get<bool>());
    EXPECT_EQ(stats["interrupted_during"], "the gathering pass");
    EXPECT_GT(stats["gather"]["samples"].get<uint64_t>(), 0u);
    // The samples are the whole passes' and, when the interrupt stopped a
    // pass (between tiles, or after its last one, uncounted), that pass's
    // share: then it is said to be partial (it said false with 9 passes'
    // samples and more).
    const uint64_t pixels = stats["resolution"][0].get<uint64_t>() * stats["resolution"][1].get<uint64_t>();
    const uint64_t samples = stats["gather"]["samples"].get<uint64_t>();
    const uint64_t whole = stats["gather"]["spp"].get<uint64_t>() * pixels;
    EXPECT_GE(samples, whole) << stats;
    EXPECT_LE(samples, whole + pixels) << stats;
    EXPECT_EQ(stats["gather"]["last_pass_partial"].get<bool>(), samples != whole) << stats;
    EXPECT_EQ(child.output().find("(and a partial one)") != std::string::npos, samples != whole) << child.output();
    EXPECT_EQ(read_image_attribute(dir.file("out/floor.exr"), "caustica:interrupted"),
              "the gathering pass");
}

TEST(RobustOutput, SigtermIsHandledLikeSigint) {
    TempDir dir;
    const std::string scene = dir.write("floor.toml", kDiffuseScene);
    Child child({"render", scene, "--out", dir.file("out"), "--threads", "1", "--set",
                 "gather.spp=10000000"});
    ASSERT_TRUE(child.wait_for("gather 0%")) << child.output();
    child.signal(SIGTERM);
    EXPECT_EQ(child.finish(), 130) << child.output();
    ASSERT_TRUE(fs::exists(dir.file("out/floor.exr"))) << child.output();
    EXPECT_TRUE(read_json(dir.file("out/floor.stats.json"))["interrupted"].get<bool>());
}

TEST(RobustOutput, SigintDuringTheShootingPassWritesNothingAndKeepsTheEarlierRender) {
    TempDir dir;
    const std::string scene = dir.write("room/scene.toml", kMirrorScene);
    const std::string out = dir.file("out");
    const testing::RunResult first = testing::run_caustica(
        "render " + scene + " --out " + out + " --set shoot.photons=2000 --set gather.spp=1");
    ASSERT_EQ(first.status, 0) << first.output;
    const auto before = snapshot(out);

    // 2^28 photon paths: minutes of shooting unless the interrupt stops it.
    Child child({"render", scene, "--out", out, "--threads", "1", "--set",
                 "shoot.photons=268435456"});
    ASSERT_TRUE(child.wait_for("shoot: tracing")) << child.output();
    child.signal(SIGINT);
    EXPECT_EQ(child.finish(), 130) << child.output();
    EXPECT_NE(child.output().find("during the shooting pass"), std::string::npos)
        << child.output();
    EXPECT_NE(child.output().find("nothing written"), std::string::npos) << child.output();
    EXPECT_EQ(snapshot(out), before) << child.output();
}

TEST(RobustOutput, TheFirstSignalRestoresTheDefaultsSoASecondOneEndsTheProcess) {
    // In a child, so that the test runner keeps its own actions.
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        ::signal(SIGINT, SIG_DFL);
        const InterruptSignals signals;
        ::raise(SIGTERM);  // the handler has run when raise() returns
        struct sigaction sa {};
        ::sigaction(SIGINT, nullptr, &sa);
        const bool int_default = sa.sa_handler == SIG_DFL;
        ::sigaction(SIGTERM, nullptr, &sa);
        const bool term_default = sa.sa_handler == SIG_DFL;
        if (!signals.interrupted() || !int_default || !term_default) ::_exit(3);
        ::raise(SIGINT);  // the default action: the process ends here
        ::_exit(4);
    }
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status)) << "exit status " << WEXITSTATUS(status);
    EXPECT_EQ(WTERMSIG(status), SIGINT);
}

TEST(RobustOutput, TheHandlerRestartsInterruptedSystemCalls) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        ::signal(SIGINT, SIG_DFL);
        const InterruptSignals signals;
        struct sigaction sa {};
        ::sigaction(SIGINT, nullptr, &sa);
        const bool int_restarts = (sa.sa_flags & SA_RESTART) != 0;
        ::sigaction(SIGTERM, nullptr, &sa);
        const bool term_restarts = (sa.sa_flags & SA_RESTART) != 0;
        ::_exit(int_restarts && term_restarts ? 0 : 3);
    }
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << "SA_RESTART not set";
}

// The shooting pass and the map builds poll the flag: set, they stop with
// Interrupted instead of running to the end (or returning a partial result).
TEST(RobustOutput, TheShootingPassAndTheMapBuildsAreInterruptible) {
    const Scene scene = testing::scene_from_string(kMirrorScene);
    ShootingConfig shoot;
    shoot.photons = 20000;
    const PhotonList photons = ShootingPass(scene, shoot, 1).run(nullptr);
    ASSERT_GT(photons.photons.size(), 100u);
    const std::atomic<bool> set{true}, clear{false};
    EXPECT_THROW(ShootingPass(scene, shoot, 1).run(nullptr, &set), Interrupted);
    EXPECT_EQ(ShootingPass(scene, shoot, 1).run(nullptr, &clear).photons.size(),
              photons.photons.size());
    EXPECT_THROW(PhotonMap(photons, PhotonMap::kDefaultLeafSize, &set), Interrupted);
    EXPECT_EQ(PhotonMap(photons, PhotonMap::kDefaultLeafSize, &clear).size(),
              photons.photons.size());
    EXPECT_THROW(IlluminationMaps(scene, photons, IllumMapConfig{}, &set), Interrupted);
    EXPECT_GT(IlluminationMaps(scene, photons, IllumMapConfig{}, &clear).stats().texels, 0u);

    // Through a render: no sample, and the result says where it stopped.
    const PassConfig config =
        PassConfig::load(std::nullopt, {"shoot.photons=20000", "gather.spp=1"});
    RenderControl control;
    control.interrupt = &set;
    const RenderResult r = render_scene(scene, config, 1, control);
    EXPECT_TRUE(r.interrupted);
    EXPECT_EQ(r.interrupted_during, "the shooting pass");
    EXPECT_EQ(r.gather.samples, 0u);
}

// An interrupt in the second half of a noise estimate keeps the noise layer,
// weighed by the halves' sample counts; in the first half there is no
// second seed, and the result says so.
TEST(RobustOutput, AnInterruptedNoiseEstimateSaysWhatWasRendered) {
    const Scene scene = testing::scene_from_string(kDiffuseScene);
    const PassConfig config =
        PassConfig::load(std::nullopt, {"gather.spp=8", "output.noise_estimate=true"});
    for (const int stop_after : {2, 6}) {
        std::atomic<bool> flag{false};
        int passes = 0;
        RenderControl control;
        control.interrupt = &flag;
        control.progress = [&](int, int, double, double) {
            if (++passes == stop_after) flag = true;
        };
        const RenderResult r = render_scene(scene, config, 5, control);
        EXPECT_TRUE(r.interrupted);
        if (stop_after == 2) {  // in the first half (4 passes)
            EXPECT_FALSE(r.noise);
            EXPECT_EQ(r.seeds, std::vector<uint64_t>{5});
            EXPECT_EQ(r.gather.passes, 2);
        } else {  // in the second
            ASSERT_TRUE(r.noise);
            EXPECT_EQ(r.seeds, (std::vector<uint64_t>{5, 6}));
            EXPECT_EQ(r.noise->half_samples[0], 4u * 16u);
            EXPECT_EQ(r.noise->half_samples[1], 2u * 16u);
            EXPECT_EQ(r.noise->half_difference.size(), 3u * 16u);
            EXPECT_GT(r.noise->estimated_relmse, 0.0);
            EXPECT_EQ(r.gather.samples, 6u * 16u);
        }
    }
}

TEST(RobustOutput, SigintDuringTheFirstHalfOfANoiseEstimateWritesOneSeed) {
    TempDir dir;
    const std::string scene = dir.write("floor.toml", kDiffuseScene);
    Child child({"render", scene, "--out", dir.file("out"), "--threads", "1", "--set",
                 "gather.spp=10000000", "--set", "output.noise_estimate=true"});
    ASSERT_TRUE(child.wait_for("gather 0%")) << child.output();
    child.signal(SIGINT);
    EXPECT_EQ(child.finish(), 130) << child.output();
    EXPECT_NE(child.output().find("no noise estimate"), std::string::npos) << child.output();
    const std::string exr = dir.file("out/floor.exr");
    ASSERT_TRUE(fs::exists(exr)) << child.output();
    EXPECT_EQ(read_image_attribute(exr, "caustica:seeds"), "1");
    EXPECT_FALSE(read_image(exr).find("noise"));
    const nlohmann::json stats = read_json(dir.file("out/floor.stats.json"));
    EXPECT_TRUE(stats["interrupted"].get<bool>());
    EXPECT_EQ(stats["seeds"], nlohmann::json::array({1}));
    EXPECT_FALSE(stats["noise"]["available"].get<bool>());
}

TEST(RobustOutput, SigintDuringConvergeKeepsTheRendersDoneAndExits130) {
    TempDir dir;
    const std::string scene = dir.write("floor.toml", kDiffuseScene);
    const testing::RunResult ref = testing::run_caustica(
        "render " + scene + " --out " + dir.file("ref") + " --set gather.spp=4 --quiet");
    ASSERT_EQ(ref.status, 0) << ref.output;
    // A short render, then a long one to interrupt.
    Child child({"converge", scene, "--reference", dir.file("ref/floor.exr"), "--methods",
                 "default", "--times", "0.05,60", "--threads", "1", "--no-chart", "--out",
                 dir.file("conv")});
    ASSERT_TRUE(child.wait_for("[1/2]")) << child.output();
    child.signal(SIGINT);
    EXPECT_EQ(child.finish(), 130) << child.output();
    EXPECT_NE(child.output().find("the CSV holds the 1 renders done"), std::string::npos)
        << child.output();
    const std::string csv = testing::read_text(dir.file("conv/convergence.csv"));
    EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 2) << csv;  // header and one row
}

// ------------------------------------------------------- the output folder

TEST(RobustOutput, StaleTemporariesOfDeadProcessesAreRemoved) {
    TempDir dir;
    const std::string scene = dir.write("floor.toml", kDiffuseScene);
    const std::string out = dir.file("out");
    fs::create_directories(out);
    // A PID that is surely not running: a child that has been reaped.
    const pid_t dead = ::fork();
    ASSERT_GE(dead, 0);
    if (dead == 0) ::_exit(0);
    ::waitpid(dead, nullptr, 0);
    const std::string d = std::to_string(dead), alive = std::to_string(::getpid());
    const std::vector<std::string> stale = {".floor.exr.tmp-" + d + "-0.exr",
                                            ".floor.combined.png.tmp-" + d + "-3.png",
                                            ".floor.stats.json.tmp-" + d + "-7"};
    const std::vector<std::string> kept = {
        ".floor.exr.tmp-" + alive + "-0.exr",  // live
        ".floor.exr.tmp-x" + d + "-0.exr",     // not ours
        "floor.exr.tmp-" + d + "-0.exr",       // not hidden
        // Another render's (or another program's) temporaries: not this
        // render's to remove, whatever their PID.
        ".other.exr.tmp-" + d + "-0.exr",
        ".other.exr.tmp-999999-0.exr",
        ".notes.tmp-424242-1",
        ".floor.v2.exr.tmp-" + d + "-0.exr",  // scene "floor.v2"
        ".floor.txt.tmp-" + d + "-0",
        "notes.txt"};
    for (const std::string& name : stale) write_file(out + "/" + name, "x");
    for (const std::string& name : kept) write_file(out + "/" + name, "x");
    fs::create_symlink("notes.txt", out + "/.floor.exr.tmp-" + d + "-1.exr");

    const testing::RunResult r =
        testing::run_caustica("render " + scene + " --out " + out + " --set gather.spp=1");
    ASSERT_EQ(r.status, 0) << r.output;
    for (const std::string& name : stale) EXPECT_FALSE(fs::exists(out + "/" + name)) << name;
    for (const std::string& name : kept) EXPECT_TRUE(fs::exists(out + "/" + name)) << name;
    EXPECT_TRUE(fs::is_symlink(out + "/.floor.exr.tmp-" + d + "-1.exr"));
    EXPECT_NE(r.output.find("killed while writing"), std::string::npos) << r.output;
}

// PIDs repeat (in a container caustica is often PID 1): a temporary left
// under the PID the process now has neither blocks a write nor, for a
// render's own outputs, survives the render.
TEST(RobustOutput, ATemporaryLeftUnderOurOwnPidNeitherBlocksNorSurvives) {
    TempDir dir;
    const std::string m = dir.file("m");
    fs::create_directories(m);
    // A fresh process's temporaries count from 0: both first names taken.
    const testing::RunResult mesh = run_script("touch " + m + "/.glass.ply.tmp-$$-0 " + m +
                                               "/.glass.ply.tmp-$$-1; exec $BIN mesh tumbler "
                                               "--out " + m + "/glass.ply");
    EXPECT_EQ(mesh.status, 0) << mesh.output;
    EXPECT_GT(fs::file_size(m + "/glass.ply"), 1000u);

    const std::string scene = dir.write("floor.toml", kDiffuseScene);
    const std::string out = dir.file("out");
    fs::create_directories(out);
    const testing::RunResult r = run_script(
        "touch " + out + "/.floor.exr.tmp-$$-0.exr " + out +
        "/.floor.stats.json.tmp-$$-2; exec $BIN render " + scene + " --out " + out +
        " --set gather.spp=1");
    EXPECT_EQ(r.status, 0) << r.output;
    EXPECT_GT(fs::file_size(out + "/floor.exr"), 0u);
    EXPECT_FALSE(has_temporary(out)) << r.output;
}

TEST(RobustOutput, TwoRendersIntoTheSameFilesWarn) {
    TempDir dir;
    const std::string scene = dir.write("floor.toml", kDiffuseScene);
    const std::string out = dir.file("out");
    Child first({"render", scene, "--out", out, "--threads", "1", "--set", "gather.spp=10000000"});
    ASSERT_TRUE(first.wait_for("gather 0%")) << first.output();
    const testing::RunResult second =
        testing::run_caustica("render " + scene + " --out " + out + " --set gather.spp=1");
    first.signal(SIGINT);
    EXPECT_EQ(first.finish(), 130) << first.output();
    EXPECT_EQ(second.status, 0) << second.output;
    EXPECT_NE(second.output.find("another caustica process is rendering floor into " + out),
              std::string::npos)
        << second.output;
    EXPECT_EQ(first.output().find("another caustica process"), std::string::npos);
}

// ------------------------------------------------------------------ memory

TEST(RobustOutput, AResolutionThatCannotFitInMemoryIsRefusedBeforeAnyPass) {
    TempDir dir;
    std::string text = kMirrorScene;
    text.replace(text.find("resolution = [8, 8]"), 19, "resolution = [32768, 32768]");
    const std::string scene = dir.write("huge.toml", text);
    const testing::RunResult r = testing::run_caustica(
        "render " + scene + " --out " + dir.file("out") + " --set output.noise_estimate=true");
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find(scene + ":6: camera.resolution: 32768x32768 needs about "),
              std::string::npos)
        << r.output;
    EXPECT_NE(r.output.find("GiB of physical memory"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(dir.file("out")));  // refused before the output folder, too

    // The estimate grows with the layers asked for.
    const PassConfig plain = PassConfig::load(std::nullopt, {});
    const PassConfig layered = PassConfig::load(
        std::nullopt, {"output.layers=[albedo,variance]", "output.noise_estimate=true"});
    EXPECT_GT(render_buffer_bytes(100, 100, layered), render_buffer_bytes(100, 100, plain));
    EXPECT_GE(render_buffer_bytes(100, 100, plain), uint64_t(100 * 100) * (7 * 24 + 5 * 12));
}

}  // namespace
}  // namespace caustica
