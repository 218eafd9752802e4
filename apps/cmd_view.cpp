// `caustica view`: a page for comparing renders layer by layer in a browser
// (apps/viewer/viewer.html, compiled in): served on localhost by an embedded
// HTTP server (cpp-httplib), or written as one self-contained file that
// works offline. The page computes every number itself from the layers'
// 32-bit floats, with caustica compare's formulas (docs/compare.md).
//
// Server routes: /            the page
//                /manifest.json the files, their layers, stats.json and a
//                               converge folder's CSV
//                /layer/F/L     layer L of file F: width * height * 3
//                               little-endian floats, rows top to bottom
#include <zlib.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <httplib.h>
#include <sys/socket.h>
#include <nlohmann/json.hpp>

#include "apps/cli_checks.h"
#include "apps/commands.h"
#include "apps/interrupt_signals.h"
#include "core/error.h"
#include "core/io/file_read.h"
#include "core/io/image_io.h"
#include "core/log.h"

namespace caustica {

extern const char* const kViewerPage;  // apps/viewer/viewer.html (viewer_page.cpp)

namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;
constexpr const char* kCommandLine = "command line";
static_assert(std::endian::native == std::endian::little, "layers are served as little-endian floats");

struct ViewOptions {
    std::vector<std::string> inputs;
    std::string reference;
    int port = 8765;
    std::string html;
};

struct ViewFile {
    std::string path, name, group;
    LayeredImage image;
    json stats;  // null without a stats.json beside the image
};

struct ViewSet {
    std::vector<ViewFile> files;
    std::optional<size_t> reference;
    json converge;  // null, or {group, csv}
};

std::string layer_display_name(const ImageLayer& l) { return l.name.empty() ? "combined" : l.name; }

ViewFile load_file(const std::string& path) {
    ViewFile f;
    f.path = fs::absolute(path).lexically_normal().string();
    f.name = fs::path(path).filename().string();
    const fs::path parent = fs::absolute(path).lexically_normal().parent_path();
    f.group = parent.filename().empty() ? parent.string() : parent.filename().string();
    f.image = cli::load_image(path);
    // The alpha, shown as a layer of its own.
    if (!f.image.alpha.empty() && !f.image.find("alpha")) {
        ImageLayer a{"alpha", std::vector<float>(3 * f.image.alpha.size()), true};
        for (size_t i = 0; i < f.image.alpha.size(); ++i) a.rgb[3 * i] = a.rgb[3 * i + 1] = a.rgb[3 * i + 2] = f.image.alpha[i];
        f.image.layers.push_back(std::move(a));
    }
    // NAME.exr's statistics are NAME.stats.json beside it.
    const fs::path stats = fs::path(path).parent_path() / (fs::path(path).stem().string() + ".stats.json");
    std::error_code ec;
    if (fs::is_regular_file(stats, ec)) {
        try {
            f.stats = json::parse(read_input_file(stats.string(), "statistics file"));
        } catch (const std::exception& e) {
            log_warning(stats.string() + ": not read (" + e.what() + "); the page shows no statistics for " + f.name);
            f.stats = nullptr;
        }
    }
    return f;
}

ViewSet load_inputs(const ViewOptions& o) {
    ViewSet set;
    for (const std::string& in : o.inputs) {
        std::error_code ec;
        if (!fs::exists(in, ec)) throw InputError(in, 0, "", "no such file or folder");
        if (fs::is_directory(in, ec)) {
            std::vector<fs::path> exrs;
            for (const auto& e : fs::directory_iterator(in, ec)) {
                if (lowercase_extension(e.path().string()) == ".exr" && e.is_regular_file(ec)) exrs.push_back(e.path());
            }
            std::sort(exrs.begin(), exrs.end());
            const fs::path csv = fs::path(in) / "convergence.csv";
            const bool converge = fs::is_regular_file(csv, ec);
            if (exrs.empty() && !converge) throw InputError(in, 0, "", "the folder holds no .exr image and no convergence.csv");
            for (const fs::path& p : exrs) set.files.push_back(load_file(p.string()));
            if (converge) {
                if (!set.converge.is_null()) throw InputError(in, 0, "", "only one converge folder can be shown at a time");
                const fs::path dir = fs::absolute(in).lexically_normal();
                set.converge = {{"group", (dir.filename().empty() ? dir.parent_path() : dir).filename().string()},
                                {"csv", read_input_file(csv.string(), "converge CSV")}};
            }
        } else {
            set.files.push_back(load_file(in));
        }
    }
    if (!o.reference.empty()) {
        if (!fs::exists(o.reference)) throw InputError(o.reference, 0, "--reference", "no such file");
        const std::string abs = fs::absolute(o.reference).lexically_normal().string();
        for (size_t i = 0; i < set.files.size(); ++i) {
            if (set.files[i].path == abs) set.reference = i;
        }
        if (!set.reference) {
            set.files.push_back(load_file(o.reference));
            set.reference = set.files.size() - 1;
        }
    }
    if (set.files.empty()) {
        throw InputError(kCommandLine, 0, "", set.converge.is_null()
                                                  ? "no image to show"
                                                  : "no image to show: the converge folder holds no render (run "
                                                    "caustica converge with --keep) and no --reference is given");
    }
    return set;
}

json manifest(const ViewSet& set) {
    json m;
    m["files"] = json::array();
    for (const ViewFile& f : set.files) {
        json layers = json::array();
        for (const ImageLayer& l : f.image.layers) layers.push_back(layer_display_name(l));
        m["files"].push_back({{"name", f.name}, {"path", f.path}, {"group", f.group}, {"width", f.image.width},
                              {"height", f.image.height}, {"layers", layers}, {"stats", f.stats}});
    }
    m["reference"] = set.reference ? json(*set.reference) : json(nullptr);
    m["converge"] = set.converge;
    return m;
}

std::string layer_bytes(const ImageLayer& l) {
    return std::string(reinterpret_cast<const char*>(l.rgb.data()), l.rgb.size() * sizeof(float));
}

std::string base64(const std::string& in) {
    static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    out.reserve((in.size() + 2) / 3 * 4);
    size_t i = 0;
    for (; i + 2 < in.size(); i += 3) {
        const uint32_t v = (uint32_t(uint8_t(in[i])) << 16) | (uint32_t(uint8_t(in[i + 1])) << 8) | uint8_t(in[i + 2]);
        for (int k = 18; k >= 0; k -= 6) out += t[(v >> k) & 63];
    }
    if (i < in.size()) {
        uint32_t v = uint32_t(uint8_t(in[i])) << 16;
        if (i + 1 < in.size()) v |= uint32_t(uint8_t(in[i + 1])) << 8;
        out += t[(v >> 18) & 63];
        out += t[(v >> 12) & 63];
        out += i + 1 < in.size() ? t[(v >> 6) & 63] : '=';
        out += '=';
    }
    return out;
}

// zlib's format (RFC 1950), which the page inflates with
// DecompressionStream("deflate").
std::string deflate(const std::string& in) {
    uLongf size = compressBound(uLong(in.size()));
    std::string out(size, '\0');
    if (compress2(reinterpret_cast<Bytef*>(out.data()), &size, reinterpret_cast<const Bytef*>(in.data()), uLong(in.size()),
                  6) != Z_OK) {
        throw std::runtime_error("zlib could not compress a layer");
    }
    out.resize(size);
    return out;
}

// The page with every layer inside: one file that works offline.
void write_html(const ViewSet& set, const std::string& path) {
    json embed;
    embed["manifest"] = manifest(set);
    embed["layers"] = json::object();
    size_t raw = 0;
    for (size_t f = 0; f < set.files.size(); ++f) {
        for (size_t l = 0; l < set.files[f].image.layers.size(); ++l) {
            const std::string bytes = layer_bytes(set.files[f].image.layers[l]);
            raw += bytes.size();
            embed["layers"][std::to_string(f) + "/" + std::to_string(l)] = base64(deflate(bytes));
        }
    }
    // Names that are not UTF-8 are replaced, not refused; inside a <script>
    // no '<' may open or close a tag: every one is written \u003c.
    const std::string raw_json = embed.dump(-1, ' ', false, json::error_handler_t::replace);
    std::string data;
    data.reserve(raw_json.size());
    for (const char c : raw_json) {
        if (c == '<') {
            data += "\\u003c";
        } else {
            data += c;
        }
    }
    std::string page = kViewerPage;
    const std::string marker = "/*CAUSTICA_EMBED*/";
    const size_t at = page.find(marker);
    if (at == std::string::npos) throw std::runtime_error("the viewer page has no place for its data");
    page.replace(at, marker.size(), "window.CAUSTICA_EMBED = " + data + ";");
    try {
        write_text_file_atomic(path, page);
    } catch (const std::exception& e) {
        throw std::runtime_error(path + ": " + e.what());
    }
    std::printf("caustica: wrote %s (%zu images, %.1f MB of layers in %.1f MB)\n", path.c_str(), set.files.size(),
                double(raw) / 1e6, double(page.size()) / 1e6);
}

void serve(const ViewSet& set, const ViewOptions& o) {
    httplib::Server server;
    // The library's default also sets SO_REUSEPORT, with which a second
    // viewer on the same port listened beside the first and the kernel
    // split the requests between them: the address alone is reused (a
    // port a viewer just left), and a port in use is refused.
    server.set_socket_options([](socket_t sock) {
        int yes = 1;
        ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, reinterpret_cast<const void*>(&yes), sizeof yes);
    });
    const std::string manifest_text = manifest(set).dump(-1, ' ', false, json::error_handler_t::replace);
    server.Get("/", [](const httplib::Request&, httplib::Response& res) {
        res.set_content(kViewerPage, "text/html; charset=utf-8");
    });
    server.Get("/manifest.json", [&](const httplib::Request&, httplib::Response& res) {
        res.set_content(manifest_text, "application/json");
    });
    // No favicon: answered, so that a browser logs no failed request.
    server.Get("/favicon.ico", [](const httplib::Request&, httplib::Response& res) { res.status = 204; });
    server.Get(R"(/layer/(\d+)/(\d+))", [&](const httplib::Request& req, httplib::Response& res) {
        // Indices past the end, however many digits, are not found.
        const auto index = [](const std::string& digits) {
            return digits.size() > 9 ? std::numeric_limits<size_t>::max() : size_t(std::stoul(digits));
        };
        const size_t f = index(req.matches[1]), l = index(req.matches[2]);
        if (f >= set.files.size() || l >= set.files[f].image.layers.size()) {
            res.status = 404;
            return;
        }
        res.set_content(layer_bytes(set.files[f].image.layers[l]), "application/octet-stream");
    });
    const std::string host = "127.0.0.1";
    int port = o.port;
    if (port == 0) {
        port = server.bind_to_any_port(host);
        if (port < 0) throw std::runtime_error("cannot listen on " + host + ": no free port");
    } else if (!server.bind_to_port(host, port)) {
        throw std::runtime_error("cannot listen on " + host + ":" + std::to_string(port) +
                      " (in use? give another with --port, or --port 0 for any free one)");
    }
    // Only requests for this server by its own name (a page elsewhere that
    // rebinds a host name to 127.0.0.1 gets nothing).
    const std::set<std::string> hosts = {host + ":" + std::to_string(port), "localhost:" + std::to_string(port)};
    server.set_pre_routing_handler([hosts](const httplib::Request& req, httplib::Response& res) {
        if (hosts.count(req.get_header_value("Host"))) return httplib::Server::HandlerResponse::Unhandled;
        res.status = 403;
        return httplib::Server::HandlerResponse::Handled;
    });
    const InterruptSignals signals;
    std::thread listener([&] { server.listen_after_bind(); });
    // Running before it is told to stop (a stop() before would be lost).
    while (!server.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    std::printf("caustica: serving %zu images on http://%s:%d/ (Ctrl-C stops)\n", set.files.size(), host.c_str(), port);
    std::fflush(stdout);
    while (!signals.interrupted()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    server.stop();
    listener.join();
    std::printf("caustica: stopped serving\n");
}

}  // namespace

void add_view_command(CLI::App& app) {
    auto o = std::make_shared<ViewOptions>();
    CLI::App* cmd = app.add_subcommand(
        "view",
        "Compare renders in a browser: every layer of every image, A/B flip and split, exposure and tone,\n"
        "signed difference and relative squared error, the error numbers of `caustica compare` for a\n"
        "region, a pixel inspector, each render's stats.json and the configuration keys that differ,\n"
        "and a converge folder's chart (a point opens its kept render). Serves a page on\n"
        "http://127.0.0.1:PORT/ until Ctrl-C (it opens no browser itself), or with --html writes one\n"
        "self-contained file that works offline. See docs/compare.md.");
    cmd->add_option("inputs", o->inputs,
                    "EXR images, or folders: a render's --out folder (every .exr in it, with NAME.stats.json "
                    "beside each) or a converge folder (convergence.csv and the renders --keep left)")
        ->required();
    cmd->add_option("--reference", o->reference, "an image the others are compared with (B by default)");
    cmd->add_option("--port", o->port, "port on 127.0.0.1 (0: any free one, printed)")
        ->check(CLI::Range(0, 65535))
        ->capture_default_str();
    cmd->add_option("--html", o->html, "write the page with every layer inside to this file instead of serving it");
    cmd->callback([o] {
        const ViewSet set = load_inputs(*o);
        if (!o->html.empty()) {
            write_html(set, o->html);
        } else {
            serve(set, *o);
        }
    });
}

}  // namespace caustica
