#!/usr/bin/env python3
"""Seeds for fuzz_gltf: small glTF 2.0 files (.gltf with a base64 data-URI
buffer, .glb with a BIN chunk), the valid ones covering what
core/io/gltf_import.h reads and the bad-* ones slightly broken.
The crash-* files reproduce crashes fixed in core/io/gltf_import.cpp.
Usage: tests/fuzz/make_gltf_seeds.py [OUT_DIR] (default tests/fuzz/gltf_seeds)."""
import base64
import json
import math
import os
import struct
import sys
import zlib

out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "gltf_seeds")
os.makedirs(out, exist_ok=True)

ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
FLOAT, USHORT, UINT = 5126, 5123, 5125
H = math.sqrt(0.5)


def png(width, height, rgb):
    """An 8-bit RGB PNG of one colour."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    rows = b"".join(b"\0" + bytes(rgb) * width for _ in range(height))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


class Gltf:
    def __init__(self):
        self.doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": []}], "nodes": [],
                    "meshes": [], "materials": [], "accessors": [], "bufferViews": []}
        self.bin = b""

    def view(self, data, target=None):
        self.bin += b"\0" * (-len(self.bin) % 4)
        v = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data)}
        if target:
            v["target"] = target
        self.bin += data
        self.doc["bufferViews"].append(v)
        return len(self.doc["bufferViews"]) - 1

    def accessor(self, view, component, count, kind, **extra):
        a = {"bufferView": view, "componentType": component, "count": count, "type": kind}
        a.update(extra)
        self.doc["accessors"].append(a)
        return len(self.doc["accessors"]) - 1

    def mesh(self, positions, indices, material=None, uvs=None, normals=None, mode=None, index_type=USHORT):
        lo = [min(positions[i::3]) for i in range(3)]
        hi = [max(positions[i::3]) for i in range(3)]
        pa = self.accessor(self.view(struct.pack("<%df" % len(positions), *positions), ARRAY_BUFFER), FLOAT,
                           len(positions) // 3, "VEC3", min=lo, max=hi)
        prim = {"attributes": {"POSITION": pa}}
        if indices is not None:
            fmt = "<%dH" if index_type == USHORT else "<%dI"
            prim["indices"] = self.accessor(self.view(struct.pack(fmt % len(indices), *indices), ELEMENT_ARRAY_BUFFER),
                                            index_type, len(indices), "SCALAR")
        if uvs:
            prim["attributes"]["TEXCOORD_0"] = self.accessor(
                self.view(struct.pack("<%df" % len(uvs), *uvs), ARRAY_BUFFER), FLOAT, len(uvs) // 2, "VEC2")
        if normals:
            prim["attributes"]["NORMAL"] = self.accessor(
                self.view(struct.pack("<%df" % len(normals), *normals), ARRAY_BUFFER), FLOAT, len(normals) // 3, "VEC3")
        if material is not None:
            prim["material"] = material
        if mode is not None:
            prim["mode"] = mode
        self.doc["meshes"].append({"primitives": [prim]})
        return len(self.doc["meshes"]) - 1

    def node(self, node, root=True):
        self.doc["nodes"].append(node)
        i = len(self.doc["nodes"]) - 1
        if root:
            self.doc["scenes"][0]["nodes"].append(i)
        return i

    def material(self, m):
        self.doc["materials"].append(m)
        return len(self.doc["materials"]) - 1

    def light(self, l):
        self.doc.setdefault("extensions", {}).setdefault("KHR_lights_punctual", {"lights": []})["lights"].append(l)
        used = self.doc.setdefault("extensionsUsed", [])
        if "KHR_lights_punctual" not in used:
            used.append("KHR_lights_punctual")
        return len(self.doc["extensions"]["KHR_lights_punctual"]["lights"]) - 1

    def camera(self, yfov=0.7, aspect=1.5):
        self.doc.setdefault("cameras", []).append({"type": "perspective", "perspective":
                                                   {"yfov": yfov, "aspectRatio": aspect, "znear": 0.01}})
        return len(self.doc["cameras"]) - 1

    def json_doc(self):
        d = json.loads(json.dumps(self.doc))
        if self.bin:
            d["buffers"] = [{"byteLength": len(self.bin),
                             "uri": "data:application/octet-stream;base64," + base64.b64encode(self.bin).decode()}]
        return d

    def gltf(self):
        return json.dumps(self.json_doc(), separators=(",", ":")).encode()

    def glb(self):
        d = json.loads(json.dumps(self.doc))
        if self.bin:
            d["buffers"] = [{"byteLength": len(self.bin)}]
        return glb(json.dumps(d, separators=(",", ":")).encode(), self.bin)


def glb(js, binary=b"", total=None):
    """12-byte header, the JSON chunk padded with spaces, the BIN chunk with zeros."""
    js += b" " * (-len(js) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js
    if binary:
        binary += b"\0" * (-len(binary) % 4)
        body += struct.pack("<II", len(binary), 0x004E4942) + binary
    return b"glTF" + struct.pack("<II", 2, total if total is not None else 12 + len(body)) + body


SQUARE = [-0.5, 0, -0.5, 0.5, 0, -0.5, 0.5, 0, 0.5, -0.5, 0, 0.5]
SQUARE_IDX = [0, 2, 1, 0, 3, 2]
SQUARE_UV = [0, 0, 1, 0, 1, 1, 0, 1]
SQUARE_N = [0, 1, 0] * 4
DIFFUSE = {"name": "Diffuse", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.6, 0.4, 1],
                                                       "metallicFactor": 0.0, "roughnessFactor": 1.0}}


def lit(g):
    """A point light above the origin."""
    g.node({"extensions": {"KHR_lights_punctual": {"light": g.light({"type": "point", "intensity": 50.0})}},
            "translation": [0, 3, 0]})
    return g


seeds = {}

# Nodes: a matrix, TRS and a hierarchy.
g = Gltf()
m = g.material(DIFFUSE)
sq = g.mesh(SQUARE, SQUARE_IDX, m, normals=SQUARE_N)
g.node({"name": "matrix", "mesh": sq, "matrix": [2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 2, 0, 0.5, 0, -1, 1]})
child = g.node({"name": "trs child", "mesh": sq, "translation": [0, 1, 0], "rotation": [H, 0, 0, H],
                "scale": [0.5, 0.5, 0.5]}, root=False)
g.node({"name": "trs parent", "translation": [1, 0, 0], "rotation": [0, H, 0, H], "scale": [2, 2, 2],
        "children": [child]})
seeds["nodes-matrix-trs.gltf"] = lit(g).gltf()

# One mesh on three nodes.
g = Gltf()
m = g.material(DIFFUSE)
sq = g.mesh(SQUARE, SQUARE_IDX, m)
for x in (-1.5, 0, 1.5):
    g.node({"name": "copy %g" % x, "mesh": sq, "translation": [x, 0, 0]})
seeds["shared-mesh.gltf"] = lit(g).gltf()

# A perspective camera turned about y, and one more that is not used.
g = Gltf()
sq = g.mesh(SQUARE, SQUARE_IDX, g.material(DIFFUSE))
g.node({"mesh": sq, "scale": [4, 1, 4]})
g.node({"name": "cam", "camera": g.camera(0.6, 1.5), "translation": [0, 1, 5], "rotation": [0, H, 0, H]})
g.node({"name": "cam2", "camera": g.camera(1.2, 1.0), "translation": [0, 2, 5]})
seeds["camera.gltf"] = lit(g).gltf()

# KHR_lights_punctual: point, spot, directional (one with a range, one coloured).
g = Gltf()
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, g.material(DIFFUSE)), "scale": [4, 1, 4]})
p = g.light({"type": "point", "name": "bulb", "intensity": 683.0, "color": [1, 1, 1], "range": 10.0})
s = g.light({"type": "spot", "intensity": 10.0, "color": [1, 0.5, 0.2],
             "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}})
d = g.light({"type": "directional", "intensity": 1000.0, "color": [1, 0.9, 0.8]})
c = g.node({"extensions": {"KHR_lights_punctual": {"light": p}}, "translation": [0, 1, 0]}, root=False)
g.node({"translation": [2, 2, 0], "children": [c]})
g.node({"extensions": {"KHR_lights_punctual": {"light": s}}, "translation": [0, 3, 0], "rotation": [-H, 0, 0, H]})
g.node({"extensions": {"KHR_lights_punctual": {"light": d}}, "rotation": [-H, 0, 0, H]})
seeds["lights-punctual.gltf"] = g.gltf()

# Glass: transmission, ior, volume (thickness, attenuation), dispersion; and a thin-walled one.
g = Gltf()
g.doc["extensionsUsed"] = ["KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_volume",
                           "KHR_materials_dispersion"]
glass = g.material({"name": "Glass", "pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 0.0},
                    "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0},
                                   "KHR_materials_ior": {"ior": 1.6},
                                   "KHR_materials_volume": {"thicknessFactor": 0.02, "attenuationDistance": 0.1,
                                                            "attenuationColor": [0.5, 0.8, 1.0]},
                                   "KHR_materials_dispersion": {"dispersion": 0.4}}})
thin = g.material({"name": "Thin", "pbrMetallicRoughness": {"baseColorFactor": [0.9, 1, 0.9, 1],
                                                            "roughnessFactor": 0.3},
                   "extensions": {"KHR_materials_transmission": {"transmissionFactor": 0.7},
                                  "KHR_materials_ior": {"ior": 1.33}}})
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, glass), "translation": [1, 0.5, 0]})
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, thin), "translation": [-1, 0.5, 0]})
seeds["glass-volume-dispersion.gltf"] = lit(g).gltf()

# Emission with KHR_materials_emissive_strength (two-sided), and plain emission.
g = Gltf()
g.doc["extensionsUsed"] = ["KHR_materials_emissive_strength"]
lamp = g.material({"name": "Lamp", "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0.0},
                   "emissiveFactor": [1.0, 0.5, 0.25], "doubleSided": True,
                   "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4.0}}})
glow = g.material({"name": "Glow", "emissiveFactor": [0.2, 0.2, 0.2]})
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, lamp), "translation": [0, 2, 0], "rotation": [1, 0, 0, 0]})
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, glow), "translation": [2, 2, 0]})
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, g.material(DIFFUSE)), "scale": [4, 1, 4]})
seeds["emissive-strength.gltf"] = g.gltf()

# Metals: a mirror, a coloured conductor, a rough and a partial one; a glossy dielectric.
g = Gltf()
mats = [g.material({"name": "Mirror", "pbrMetallicRoughness": {"metallicFactor": 1.0, "roughnessFactor": 0.0}}),
        g.material({"name": "Gold", "pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.78, 0.34, 1],
                                                             "metallicFactor": 1.0, "roughnessFactor": 0.02}}),
        g.material({"name": "Brushed", "pbrMetallicRoughness": {"baseColorFactor": [0.6, 0.6, 0.6, 1],
                                                                "metallicFactor": 0.7, "roughnessFactor": 0.4}}),
        g.material({"name": "Plastic", "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.3, 0.8, 0.5],
                                                                "metallicFactor": 0.2, "roughnessFactor": 0.5}})]
for i, mat in enumerate(mats):
    g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, mat), "translation": [1.2 * i, 0, 0]})
seeds["metallic.gltf"] = lit(g).gltf()

# A base-colour texture whose image file does not exist.
g = Gltf()
g.doc["images"] = [{"uri": "missing.png"}]
g.doc["textures"] = [{"source": 0}]
tex = g.material({"name": "Textured", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
                                                               "metallicFactor": 0.0}})
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, tex, uvs=SQUARE_UV)})
seeds["texture-missing.gltf"] = lit(g).gltf()

# A base-colour texture in a data-URI PNG, scaled by a factor; a normal texture (not modelled).
g = Gltf()
g.doc["images"] = [{"uri": "data:image/png;base64," + base64.b64encode(png(2, 2, (200, 100, 50))).decode()}]
g.doc["samplers"] = [{"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 33648}]
g.doc["textures"] = [{"source": 0, "sampler": 0}]
tex = g.material({"name": "Png", "normalTexture": {"index": 0},
                  "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "baseColorFactor": [1, 0.5, 1, 1],
                                           "metallicFactor": 0.0, "roughnessFactor": 0.95}})
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, tex, uvs=SQUARE_UV)})
seeds["texture-datauri-png.gltf"] = lit(g).gltf()

# What is not modelled: an orthographic camera, clearcoat, an animation, lines and points, no material.
g = Gltf()
g.doc["extensionsUsed"] = ["KHR_materials_clearcoat", "KHR_texture_transform"]
coat = g.material({"name": "Coat", "extensions": {"KHR_materials_clearcoat": {"clearcoatFactor": 1.0}}})
sq = g.mesh(SQUARE, SQUARE_IDX, coat)
g.node({"name": "animated", "mesh": sq})
g.node({"mesh": g.mesh(SQUARE, [0, 1, 1, 2, 2, 3], None, mode=1)})
g.node({"mesh": g.mesh(SQUARE, None, None, mode=0)})
g.node({"mesh": g.mesh(SQUARE, None, None)})  # non-indexed triangles, no material
g.doc["cameras"] = [{"type": "orthographic", "orthographic": {"xmag": 1, "ymag": 1, "znear": 0.1, "zfar": 10}}]
g.node({"camera": 0, "translation": [0, 0, 5]})
t = g.accessor(g.view(struct.pack("<2f", 0, 1)), FLOAT, 2, "SCALAR", min=[0], max=[1])
r = g.accessor(g.view(struct.pack("<8f", 0, 0, 0, 1, 0, H, 0, H)), FLOAT, 2, "VEC4")
g.doc["animations"] = [{"channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}}],
                        "samplers": [{"input": t, "output": r, "interpolation": "LINEAR"}]}]
seeds["unsupported-features.gltf"] = lit(g).gltf()

# 32-bit indices, a spot with an empty spot table (the default cones), a light type that does not exist.
g = Gltf()
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, g.material(DIFFUSE), index_type=UINT)})
g.node({"extensions": {"KHR_lights_punctual": {"light": g.light({"type": "spot", "spot": {}})}},
        "translation": [0, 2, 0], "rotation": [1, 0, 0, 0]})
g.node({"extensions": {"KHR_lights_punctual": {"light": g.light({"type": "area", "intensity": 3, "spot": {}})}}})
seeds["uint32-indices-lights.gltf"] = g.gltf()

# GLB: a BIN chunk with the mesh; camera and lights.
g = Gltf()
m = g.material(DIFFUSE)
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, m, normals=SQUARE_N), "scale": [3, 1, 3]})
g.node({"camera": g.camera(), "translation": [0, 1, 4]})
seeds["camera-mesh.glb"] = lit(g).glb()

g = Gltf()
g.doc["extensionsUsed"] = ["KHR_materials_transmission", "KHR_materials_ior"]
gl = g.material({"name": "Glass", "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0},
                                                 "KHR_materials_ior": {"ior": 1.45}},
                 "pbrMetallicRoughness": {"roughnessFactor": 0.0}})
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, gl), "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 1, 0, 1]})
g.node({"extensions": {"KHR_lights_punctual": {"light": g.light({"type": "directional", "intensity": 5})}},
        "rotation": [-H, 0, 0, H]})
seeds["glass-sun.glb"] = g.glb()

# GLB with its PNG in a bufferView of the BIN chunk (an embedded texture).
g = Gltf()
g.doc["images"] = [{"bufferView": g.view(png(2, 1, (10, 200, 30))), "mimeType": "image/png"}]
g.doc["textures"] = [{"source": 0}]
tex = g.material({"name": "Embedded", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
                                                               "metallicFactor": 0.0}})
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, tex, uvs=SQUARE_UV)})
seeds["embedded-texture.glb"] = lit(g).glb()

# --- Slightly broken.

# An accessor counting more vertices than its bufferView holds.
g = Gltf()
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, g.material(DIFFUSE))})
g.doc["accessors"][0]["count"] = 1000
seeds["bad-accessor-count.gltf"] = lit(g).gltf()

# Indices past the last vertex.
g = Gltf()
g.node({"mesh": g.mesh(SQUARE, [0, 2, 1, 0, 3, 77], g.material(DIFFUSE))})
seeds["bad-index-range.gltf"] = lit(g).gltf()

# Huge numbers: a translation and scale near the double's limit, a light's intensity, the camera's fov.
g = Gltf()
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, g.material(DIFFUSE)), "translation": [1e308, 0, -1e308],
        "scale": [1e300, 1e300, 1e300]})
g.node({"extensions": {"KHR_lights_punctual": {"light": g.light({"type": "point", "intensity": 1e308,
                                                                 "color": [1e308, 1, 1]})}}})
g.node({"camera": g.camera(1e308, 1e-308)})
seeds["bad-huge-numbers.gltf"] = g.gltf()

# A vertex with NaN and infinite coordinates in the buffer.
g = Gltf()
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, g.material(DIFFUSE))})
g.bin = g.bin[:4] + struct.pack("<f", float("nan")) + struct.pack("<f", float("inf")) + g.bin[12:]
seeds["bad-nan-vertex.gltf"] = lit(g).gltf()

# A bufferView naming a buffer that does not exist, and a file with no buffers at all.
g = Gltf()
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, g.material(DIFFUSE))})
g.doc["bufferViews"][1]["buffer"] = 3
seeds["bad-missing-buffer.gltf"] = lit(g).gltf()
d = g.json_doc()
del d["buffers"]
seeds["bad-no-buffers.gltf"] = json.dumps(d, separators=(",", ":")).encode()

# An external buffer file that is not there.
g = Gltf()
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, g.material(DIFFUSE))})
d = g.json_doc()
d["buffers"][0]["uri"] = "missing.bin"
seeds["bad-external-buffer.gltf"] = json.dumps(d, separators=(",", ":")).encode()

# Nodes in a cycle: the root's child has the root as its child, with a light on it.
g = Gltf()
m = g.mesh(SQUARE, SQUARE_IDX, g.material(DIFFUSE))
g.node({"mesh": m, "children": [1]})
g.node({"children": [0], "translation": [0, 2, 0],
        "extensions": {"KHR_lights_punctual": {"light": g.light({"type": "point"})}}}, root=False)
seeds["bad-node-cycle.gltf"] = g.gltf()

# GLB: a total length past the end, and a JSON chunk longer than the file.
g = lit(Gltf())
g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX, g.material(DIFFUSE))})
good = g.glb()
seeds["bad-glb-total-length.glb"] = good[:8] + struct.pack("<I", len(good) + 4096) + good[12:]
seeds["bad-glb-chunk-length.glb"] = good[:12] + struct.pack("<I", len(good)) + good[16:]

# Truncated JSON.
seeds["bad-truncated.gltf"] = lit(Gltf()).gltf()[:-40]

# --- Crashes fixed in core/io/gltf_import.cpp (a json::type_error escaped).
def crash_seed(light=None, camera=False, append=""):
    """A square and a light or a camera; `append` goes at the end of the top-level object."""
    g = Gltf()
    g.node({"mesh": g.mesh(SQUARE, SQUARE_IDX)})
    if light:
        g.node({"extensions": {"KHR_lights_punctual": {"light": g.light(light)}}})
    if camera:
        g.node({"camera": g.camera()})
    return g.gltf()[:-1] + append.encode() + b"}"


# A light's name or type that is not a string (Assimp takes an unknown type with a spot table as a spot).
seeds["crash-light-name-number.gltf"] = crash_seed({"type": "point", "name": 5})
seeds["crash-light-type-number.gltf"] = crash_seed({"type": 5, "spot": {}})
# A repeated key: Assimp (RapidJSON) reads the first, nlohmann the last.
d = crash_seed({"type": "point"})
seeds["crash-repeated-lights-key.gltf"] = d.replace(b'"extensions":{"KHR_lights_punctual":{"lights":[{"type":"point"}]}}',
                                                     b'"extensions":{"KHR_lights_punctual":{"lights":[{"type":"point"}]},'
                                                     b'"KHR_lights_punctual":5}')
assert seeds["crash-repeated-lights-key.gltf"] != d
seeds["crash-repeated-cameras-key.gltf"] = crash_seed(camera=True, append=',"cameras":{"a":1}')

for name, data in sorted(seeds.items()):
    assert len(data) < 8192, name
    with open(os.path.join(out, name), "wb") as f:
        f.write(data)
print("%d seeds in %s" % (len(seeds), out))
