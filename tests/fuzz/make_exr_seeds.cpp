// Writes the OpenEXR seeds of fuzz_exr into a folder: files as other tools
// write them (multi-part with half floats and an offset data window, tiled
// and mip-mapped, uncompressed with a UINT channel, RLE grey and alpha,
// a deep scanline part). Built and run by hand:
//   g++ -std=c++20 -I/usr/include/OpenEXR -I/usr/include/Imath tests/fuzz/make_exr_seeds.cpp \
//       -lOpenEXR-3_1 -lImath-3_1 -o /tmp/make_exr_seeds && /tmp/make_exr_seeds tests/fuzz/exr_seeds
// (the render's own EXR, render.exr, is `caustica render scenes/cornell-glass/scene.toml
// --scale 0.03 --set gather.spp=1 --set shoot.photons=2000`'s).
#include <ImfChannelList.h>
#include <ImfDeepFrameBuffer.h>
#include <ImfDeepScanLineOutputFile.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfMultiPartOutputFile.h>
#include <ImfOutputFile.h>
#include <ImfOutputPart.h>
#include <ImfPartType.h>
#include <ImfTiledOutputFile.h>
#include <half.h>

#include <string>
#include <vector>

int main(int argc, char** argv) {
    if (argc != 2) return 2;
    const std::string dir = argv[1];
    const int w = 6, h = 4;
    std::vector<float> f(w * h);
    std::vector<half> hf(w * h);
    std::vector<unsigned> u(w * h);
    for (int i = 0; i < w * h; ++i) f[i] = 0.25f * i - 1.0f, hf[i] = half(0.5f * i), u[i] = unsigned(i * 7);
    {
        // Multi-part, half floats, PIZ, a data window off the origin.
        const Imath::Box2i disp(Imath::V2i(0, 0), Imath::V2i(w + 1, h + 2));
        const Imath::Box2i dw(Imath::V2i(2, 3), Imath::V2i(2 + w - 1, 3 + h - 1));
        std::vector<Imf::Header> hs;
        for (const char* name : {"beauty", "caustic"}) {
            Imf::Header hd(disp, dw);
            hd.setName(name);
            hd.setType(Imf::SCANLINEIMAGE);
            hd.compression() = Imf::PIZ_COMPRESSION;
            for (const char* c : {"R", "G", "B"}) hd.channels().insert(c, Imf::Channel(Imf::HALF));
            hs.push_back(hd);
        }
        Imf::MultiPartOutputFile file((dir + "/multipart.exr").c_str(), hs.data(), int(hs.size()));
        for (int p = 0; p < 2; ++p) {
            Imf::OutputPart out(file, p);
            Imf::FrameBuffer fb;
            for (const char* c : {"R", "G", "B"}) fb.insert(c, Imf::Slice::Make(Imf::HALF, hf.data(), dw, sizeof(half), w * sizeof(half)));
            out.setFrameBuffer(fb);
            out.writePixels(h);
        }
    }
    {
        // Tiled, mip-mapped, ZIP.
        Imf::Header hd(w, h);
        for (const char* c : {"R", "G", "B", "A"}) hd.channels().insert(c, Imf::Channel(Imf::FLOAT));
        hd.setTileDescription(Imf::TileDescription(4, 4, Imf::MIPMAP_LEVELS));
        Imf::TiledOutputFile out((dir + "/tiled.exr").c_str(), hd);
        for (int l = 0; l < out.numLevels(); ++l) {
            Imf::FrameBuffer fb;
            for (const char* c : {"R", "G", "B", "A"}) fb.insert(c, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(f.data()), sizeof(float), w * sizeof(float)));
            out.setFrameBuffer(fb);
            out.writeTiles(0, out.numXTiles(l) - 1, 0, out.numYTiles(l) - 1, l);
        }
    }
    {
        // Uncompressed, a UINT channel and a layer.
        Imf::Header hd(w, h);
        hd.compression() = Imf::NO_COMPRESSION;
        hd.channels().insert("id", Imf::Channel(Imf::UINT));
        for (const char* c : {"direct.R", "direct.G", "direct.B", "Z"}) hd.channels().insert(c, Imf::Channel(Imf::FLOAT));
        Imf::OutputFile out((dir + "/uint-layers.exr").c_str(), hd);
        Imf::FrameBuffer fb;
        fb.insert("id", Imf::Slice(Imf::UINT, reinterpret_cast<char*>(u.data()), sizeof(unsigned), w * sizeof(unsigned)));
        for (const char* c : {"direct.R", "direct.G", "direct.B", "Z"}) fb.insert(c, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(f.data()), sizeof(float), w * sizeof(float)));
        out.setFrameBuffer(fb);
        out.writePixels(h);
    }
    {
        // RLE, grey and alpha.
        Imf::Header hd(w, h);
        hd.compression() = Imf::RLE_COMPRESSION;
        for (const char* c : {"Y", "A"}) hd.channels().insert(c, Imf::Channel(Imf::HALF));
        Imf::OutputFile out((dir + "/grey-alpha.exr").c_str(), hd);
        Imf::FrameBuffer fb;
        for (const char* c : {"Y", "A"}) fb.insert(c, Imf::Slice(Imf::HALF, reinterpret_cast<char*>(hf.data()), sizeof(half), w * sizeof(half)));
        out.setFrameBuffer(fb);
        out.writePixels(h);
    }
    {
        // Deep scanline (refused by read_image).
        Imf::Header hd(w, h);
        hd.setType(Imf::DEEPSCANLINE);
        hd.compression() = Imf::ZIPS_COMPRESSION;
        hd.channels().insert("Z", Imf::Channel(Imf::FLOAT));
        Imf::DeepScanLineOutputFile out((dir + "/deep.exr").c_str(), hd);
        std::vector<unsigned> counts(w * h, 1);
        std::vector<float*> ptrs(w * h);
        for (int i = 0; i < w * h; ++i) ptrs[i] = &f[i];
        Imf::DeepFrameBuffer fb;
        fb.insertSampleCountSlice(Imf::Slice(Imf::UINT, reinterpret_cast<char*>(counts.data()), sizeof(unsigned), w * sizeof(unsigned)));
        fb.insert("Z", Imf::DeepSlice(Imf::FLOAT, reinterpret_cast<char*>(ptrs.data()), sizeof(float*), w * sizeof(float*), sizeof(float)));
        out.setFrameBuffer(fb);
        out.writePixels(h);
    }
    return 0;
}
