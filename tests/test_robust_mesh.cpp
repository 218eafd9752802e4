// Bad-input and fault tests (docs/robustness.md): mesh files. Each class of
// malformed or hostile mesh is an InputError naming the file and what is
// wrong; none crashes, hangs or allocates without bound.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>

#include "core/error.h"
#include "core/io/mesh_io.h"
#include "tests/test_util.h"

namespace caustica {
namespace {

using testing::TempDir;

// The message of the InputError load_mesh throws, checked to name the file;
// "(no error)" when it loads.
std::string mesh_error(const std::string& path, uint64_t budget = 0) {
    try {
        if (budget > 0) {
            load_mesh(path, budget);
        } else {
            load_mesh(path);
        }
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), path);
        EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
        return e.what();
    }
    return "(no error)";
}

#define EXPECT_HAS(text, part) \
    EXPECT_NE(std::string(text).find(part), std::string::npos) << "in: " << (text)

const char* kSquareHeader =
    "element vertex 4\n"
    "property float x\nproperty float y\nproperty float z\n"
    "element face 2\n"
    "property list uchar int vertex_indices\n"
    "end_header\n";

std::string ascii_square() {
    return std::string("ply\nformat ascii 1.0\n") + kSquareHeader +
           "0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n";
}

std::string binary_square() {
    std::string out = std::string("ply\nformat binary_little_endian 1.0\n") + kSquareHeader;
    const auto put32 = [&](uint32_t bits) {
        for (int k = 0; k < 4; ++k) out.push_back(char((bits >> (8 * k)) & 0xffu));
    };
    for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 1.f, 1.f, 0.f, 0.f, 1.f, 0.f}) {
        put32(std::bit_cast<uint32_t>(v));
    }
    for (const auto& face : {std::array<uint32_t, 3>{0, 1, 2}, std::array<uint32_t, 3>{0, 2, 3}}) {
        out.push_back(char(3));
        for (uint32_t i : face) put32(i);
    }
    return out;
}

const char* kSquareObj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n";

TEST(RobustMesh, AsciiPlyCutInsideTheVertexList) {
    TempDir dir;
    // Too short for the rows declared at all: found before reading them.
    const std::string text = ascii_square();
    const std::string small = dir.write("small.ply", text.substr(0, text.find("1 1 0\n") + 3));
    const std::string message = mesh_error(small);
    EXPECT_HAS(message, small + ":3: the file is truncated or its header is wrong: the 4 "
                                "vertices declared here take at least 6 bytes each");
    EXPECT_HAS(message, "(the file ends at line 11)");
    // Long enough in bytes, cut in the middle of a row or after one.
    std::string longer = ascii_square();
    longer.replace(longer.find("0 0 0\n"), 6, "0.000000000000 0.000000000000 0.000000000000\n");
    const std::string mid = dir.write("mid.ply", longer.substr(0, longer.find("1 1 0\n") + 3));
    EXPECT_HAS(mesh_error(mid), mid + ":12: vertex 2 (counted from 0) has too few values: z is "
                                      "missing");
    const std::string row = dir.write("row.ply", longer.substr(0, longer.find("1 1 0\n")));
    EXPECT_HAS(mesh_error(row), row + ":12: the file ends after 2 of the 4 vertex rows the "
                                      "header declares (it is truncated in vertex 2");
}

TEST(RobustMesh, BinaryPlyCutInsideTheVertexList) {
    TempDir dir;
    const std::string data = binary_square();
    const size_t header = data.find("end_header\n") + 11;
    const std::string path = dir.write("cut.ply", data.substr(0, header + 12 * 2 + 5));
    const std::string message = mesh_error(path);
    EXPECT_HAS(message, "truncated");
    EXPECT_HAS(message, "but only 29 bytes are left");
    EXPECT_HAS(message, "the file ends inside vertex 2 (counted from 0) at byte offset " +
                            std::to_string(header + 24));
}

TEST(RobustMesh, PlyWithoutEndHeader) {
    TempDir dir;
    const std::string path = dir.write(
        "noend.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n0\n1\n2\n");
    EXPECT_HAS(mesh_error(path), path + ":5: unknown PLY header line starting with '0' (is "
                                        "the end_header line missing?)");
    const std::string ends = dir.write(
        "ends.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n");
    EXPECT_HAS(mesh_error(ends), ends + ":4: the PLY header is incomplete: no end_header line");
}

TEST(RobustMesh, BinaryPlyWithTruncatedHeader) {
    TempDir dir;
    const std::string data = binary_square();
    const std::string path = dir.write("header.ply", data.substr(0, data.find("end_head") + 3));
    EXPECT_HAS(mesh_error(path), "the PLY header is incomplete: no end_header line");
}

TEST(RobustMesh, MegabyteLineWithoutNewline) {
    TempDir dir;
    // In the header: a comment that never ends.
    const std::string comment = dir.write(
        "comment.ply", "ply\nformat ascii 1.0\ncomment " + std::string(1 << 20, 'x'));
    EXPECT_HAS(mesh_error(comment), "no end_header line");
    // In the body: one number of a million digits for x.
    const std::string number =
        dir.write("number.ply", std::string("ply\nformat ascii 1.0\n") + kSquareHeader +
                                    std::string(1 << 20, '7'));
    const std::string message = mesh_error(number);
    EXPECT_HAS(message, number + ":10: vertex 0 (counted from 0): x = '7777");
    EXPECT_HAS(message, "(1048576 characters) is out of range for float");
    // An OBJ line of a million characters.
    const std::string obj =
        dir.write("long.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 " + std::string(1 << 20, '3'));
    EXPECT_HAS(mesh_error(obj), obj + ":4: face: the vertex index '3333");
}

TEST(RobustMesh, HugeDeclaredCountInATinyFile) {
    TempDir dir;
    // 536,870,912 vertices of 12 bytes (6 GiB) declared in a file of 222 bytes.
    std::string data =
        "ply\nformat binary_little_endian 1.0\ncomment tiny\n"
        "element vertex 536870912\n"
        "property float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
    data.resize(222, '\0');
    const std::string path = dir.write("huge.ply", data);
    const std::string message = mesh_error(path);
    EXPECT_HAS(message, path + ":4:");
    EXPECT_HAS(message, "truncated or its header is wrong: the 536870912 vertices");
    EXPECT_HAS(message, "12 bytes each, but only 32 bytes are left");
    // The same in ASCII: two bytes a value at least.
    const std::string ascii = dir.write(
        "huge_ascii.ply", "ply\nformat ascii 1.0\nelement vertex 536870912\n"
                          "property float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n");
    EXPECT_HAS(mesh_error(ascii), "the 536870912 vertices declared here take at least 6 bytes");
}

TEST(RobustMesh, MeshLargerThanTheMemoryBudget) {
    TempDir dir;
    const std::string ply = dir.write("square.ply", binary_square());
    EXPECT_EQ(mesh_error(ply, 1 << 20), "(no error)");
    EXPECT_HAS(mesh_error(ply, 200), "the mesh file is 243 bytes, more than the 200 bytes");
    const std::string message = mesh_error(ply, 260);
    EXPECT_HAS(message, ply + ":3: 4 vertices of 12 bytes would need about 48 bytes of memory, "
                              "more than the 17 bytes a mesh may take");
    EXPECT_HAS(mesh_error(dir.write("square.obj", kSquareObj), 100),
               ":5: the faces would need about 100 bytes of memory, more than the 52 bytes");
}

TEST(RobustMesh, IndexOutOfRange) {
    TempDir dir;
    std::string text = ascii_square();
    text.replace(text.find("3 0 2 3"), 7, "3 0 2 9");
    const std::string ply = dir.write("index.ply", text);
    EXPECT_HAS(mesh_error(ply), ply + ":15: face 1 (counted from 0) has vertex index 9, out of "
                                      "range for the 4 vertices of the file");
    std::string binary = binary_square();
    binary[binary.size() - 4] = char(0xff);  // the last index: 0xff000003
    const std::string bin = dir.write("index_bin.ply", binary);
    EXPECT_HAS(mesh_error(bin), "at byte offset 230: face 1 (counted from 0) has vertex index 255, out of range");
    const std::string obj = dir.write("index.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 9\n");
    EXPECT_HAS(mesh_error(obj), obj + ":4: face: the vertex index 9 is out of range");
    const std::string neg = dir.write("neg.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf -1 -2 -4\n");
    EXPECT_HAS(mesh_error(neg), "the vertex index -4 is out of range");
    const std::string vn = dir.write("vn.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nvn 0 0 1\nf 1//1 2//1 3//2\n");
    EXPECT_HAS(mesh_error(vn), "the normal index 2 is out of range: the file has 1");
}

TEST(RobustMesh, UnsupportedExtensionsAreRefused) {
    TempDir dir;
    for (const char* name : {"cube.stl", "cube.off", "cube", "cube.OBJ.gz", "cube.gz"}) {
        const std::string path = dir.write(name, ascii_square());
        const std::string message = mesh_error(path);
        EXPECT_HAS(message, "PLY (.ply");
        EXPECT_HAS(message, "OBJ (.obj)");
    }
    EXPECT_HAS(mesh_error(dir.file("cube.stl")), "unsupported mesh format '.stl'");
    EXPECT_HAS(mesh_error(dir.file("cube")), "without an extension");
    EXPECT_EQ(mesh_error(dir.write("upper.PLY", ascii_square())), "(no error)");
}

TEST(RobustMesh, FifoAsMesh) {
    TempDir dir;
    const std::string path = dir.file("pipe.ply");
    ASSERT_EQ(::mkfifo(path.c_str(), 0600), 0);
    EXPECT_HAS(mesh_error(path), "the mesh file is a FIFO, not a regular file");
    EXPECT_HAS(mesh_error("/dev/zero.ply"), "cannot open the mesh file");
}

TEST(RobustMesh, ObjDoesNotOpenOtherFiles) {
    // Materials come from the scene file: mtllib is never followed (a FIFO
    // there would block).
    TempDir dir;
    ASSERT_EQ(::mkfifo(dir.file("pipe.mtl").c_str(), 0600), 0);
    const std::string path =
        dir.write("m.obj", std::string("mtllib pipe.mtl\nusemtl glass\n") + kSquareObj);
    EXPECT_EQ(load_mesh(path).triangle_count(), 2u);
}

TEST(RobustMesh, ObjGarbageAndCutFaces) {
    TempDir dir;
    std::string garbage;
    for (int i = 0; i < 256; ++i) garbage.push_back(char(i));
    const std::string bin = dir.write("garbage.obj", garbage);
    EXPECT_HAS(mesh_error(bin), bin + ":1: unknown OBJ statement '\\x00\\x01");
    const std::string cut = dir.write("cut.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2");
    EXPECT_HAS(mesh_error(cut), cut + ":4: a face needs at least 3 vertices, this one has 2");
    const std::string num = dir.write("num.obj", "v 0 0 0\nv 1 x 0\nv 1 1 0\nf 1 2 3\n");
    EXPECT_HAS(mesh_error(num), num + ":2: vertex 2 (counted from 1): 'x' is not a number");
}

// Every truncation of a small ASCII and a small binary PLY and of a small
// OBJ, and every byte of them overwritten by a few values, gives an
// InputError or a mesh, never a crash, a hang or another exception; every
// truncation that loses more than the last newline is an InputError.
TEST(RobustMesh, EveryTruncationAndByteFlipIsAnInputErrorOrAMesh) {
    TempDir dir;
    const std::pair<std::string, std::string> files[] = {
        {"a.ply", ascii_square()}, {"b.ply", binary_square()}, {"c.obj", kSquareObj}};
    int errors = 0, loads = 0;
    const auto attempt = [&](const std::string& name, const std::string& data) -> bool {
        const std::string path = dir.write(name, data);
        try {
            load_mesh(path);
            ++loads;
            return false;
        } catch (const InputError& e) {
            EXPECT_EQ(e.file(), path);
            ++errors;
            return true;
        }
    };
    for (const auto& [name, data] : files) {
        for (size_t n = 0; n < data.size(); ++n) {
            const bool failed = attempt(name, data.substr(0, n));
            const bool keeps_all_but_newline = n + 1 == data.size() && data.back() == '\n';
            if (!keeps_all_but_newline && name != "c.obj") {
                EXPECT_TRUE(failed) << name << " cut to " << n << " of " << data.size();
            }
        }
        for (size_t i = 0; i < data.size(); ++i) {
            for (const char c : {'\0', '\xff', '\n', ' ', '9', '-'}) {
                std::string flipped = data;
                flipped[i] = c;
                attempt(name, flipped);
            }
        }
    }
    EXPECT_GT(errors, 0);
    EXPECT_GT(loads, 0);
}

TEST(RobustMesh, CliTruncatedMeshExitsTwoWritingNothing) {
    TempDir dir;
    const std::string data = binary_square();
    dir.write("cut.ply", data.substr(0, data.size() - 7));
    const std::string scene = dir.write(
        "scene.toml", std::string(testing::kPointLitRoom) +
                          "[materials.glass]\ntype = \"dielectric\"\nior = 1.5\n"
                          "[[shapes]]\ntype = \"mesh\"\nmaterial = \"glass\"\nfile = \"cut.ply\"\n");
    const std::string out = dir.file("out");
    const testing::RunResult r = testing::run_caustica("render " + scene + " --out " + out);
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_HAS(r.output, "caustica: error: " + scene);
    EXPECT_HAS(r.output, "shapes[1].file: " + dir.file("cut.ply") + ": at byte offset");
    EXPECT_HAS(r.output, "face 1 (counted from 0)");
    EXPECT_FALSE(std::filesystem::exists(out) && !std::filesystem::is_empty(out));
}

}  // namespace
}  // namespace caustica
