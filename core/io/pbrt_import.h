// pbrt-v4 scene files (a subset, docs/pbrt.md): read into the table a
// scene.toml would hold, which the scene loader then checks and builds like
// any other (core/io/scene_loader.h). `caustica render scene.pbrt` loads
// it directly; `caustica convert scene.pbrt` writes it out as scene.toml.
//
// What is read: the camera ("perspective": fov on the shorter image axis,
// lensradius, focaldistance), Film resolution, the transform directives
// (Translate, Scale, Rotate, LookAt, Transform, ConcatTransform, Identity,
// CoordinateSystem, CoordSysTransform, TransformBegin/End,
// ReverseOrientation), AttributeBegin/End, Material, MakeNamedMaterial,
// NamedMaterial, Texture ("constant", "imagemap" as a texture of diffuse and
// coateddiffuse reflectances), Shape (sphere, disk, cylinder, trianglemesh, plymesh,
// bilinearmesh), LightSource (point, spot, distant, infinite with a
// constant L or an equal-area image), AreaLightSource "diffuse", ObjectBegin/End/ObjectInstance
// (an object's meshes shared, each instance placing them: docs/pbrt.md), Include and Import, and the
// Integrator's maxdepth and the Sampler's pixelsamples as pass settings.
// Everything else — a directive, a parameter, a material or light caustica
// does not model — is one warning with its file and line; nothing is
// dropped silently.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <toml++/toml.h>

namespace caustica {

struct PbrtImport {
    toml::table scene;   // as scene.toml: camera, materials, shapes, lights
    std::string passes;  // pass settings the file implies, as passes.toml text ("" for none)
    std::vector<std::string> warnings;  // "file:line: what" each
    // Where each generated entry came from: "shapes[3]", "lights[0]",
    // "materials.NAME", "camera" with the file and line of its directive.
    struct Origin {
        std::string key, file;
        int line = 0;
    };
    std::vector<Origin> origins;
    // The origin of an error's dotted key ("shapes[3].radius"), if any.
    const Origin* origin_of(const std::string& key) const;
};

// Throws InputError(file, line, directive or parameter, message) for what is
// malformed: a syntax error, a wrong parameter type or count, a missing
// Include, a NaN, an unknown named material or object.
PbrtImport import_pbrt(const std::string& path);
PbrtImport import_pbrt_string(const std::string& text, const std::string& source_name,
                              const std::string& base_dir);

bool is_pbrt_file(const std::string& path);

}  // namespace caustica
