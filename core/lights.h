// Luminaires: a closed set (std::variant). Area lights are shapes that carry
// an emitter; point, spot and goniometric lights are delta lights.
//
// All quantities are radiometric (per RGB channel): radiance L in
// W / (sr m^2), intensity I in W / sr, power Phi in W. Photometric inputs are
// converted in core/photometry.h.
#pragma once

#include <memory>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "core/color.h"
#include "core/goniometric.h"
#include "core/math.h"
#include "core/sampling.h"
#include "core/shapes.h"
#include "core/texture.h"

namespace caustica {

// Uniform Lambertian emitter on a shape (sphere, quad, disk, cylinder, mesh),
// on the side its normal points to, or on both sides.
//   [[shapes]] ... emitter = { radiance = [100, 100, 100] }   # or power / lumens
struct AreaLight {
    uint32_t shape = 0;
    Color L;                 // radiance (times the texture's value, when textured)
    bool two_sided = false;
    // A textured emitter: L times the texture at the point's surface
    // coordinates (core/texture.h); `textures` is the scene's store.
    TextureRef texture;
    const TextureLookup* textures = nullptr;
    Color texture_average{1.0f};  // the texture's average, for the light's power
    bool textured() const { return texture.textured() && textures; }
};

// Isotropic point light.
//   [[lights]]
//   type = "point"
//   position = [0, 1.9, 0]
//   intensity = [5, 5, 5]    # W/sr; or power = W, or candela / lumens
struct PointLight {
    Vec3 position{0.0f};
    Color I;
};

// Spot light: full intensity within cone_angle/2 - falloff of the axis, zero
// beyond cone_angle/2, smoothstep(cos outer, cos inner, cos theta) between.
//   [[lights]]
//   type = "spot"
//   position = [0.55, 1.1, 0.8]
//   look_at = [0.0, 0.15, 0.0]   # or direction = [...]
//   intensity = [6, 6, 6]        # W/sr on the axis; or power, candela, lumens
//   cone_angle = 25.0            # total cone width, degrees
//   falloff = 5.0                # width of the smooth edge, degrees
struct SpotLight {
    Vec3 position{0.0f};
    Frame frame;             // +z along the axis
    Color I;
    float cos_inner = 1.0f;  // cos(cone_angle / 2 - falloff)
    float cos_outer = 0.0f;  // cos(cone_angle / 2)
};

// Goniometric light from an IES LM-63 file (type C). Local +z (nadir) is
// mapped to `direction` (default down), the C0 plane rotated by `rotate`
// degrees about it; `scale` multiplies the file's candela.
//   [[lights]]
//   type = "ies"
//   file = "downlight.ies"
//   position = [0, 1.95, 0]
//   direction = [0, -1, 0]
//   rotate = 0.0
//   scale = 1.0
//   color = [1, 1, 1]
//
// Or an intensity image over the sphere of directions (`type =
// "goniometric"`, pbrt-v4's goniometric light): an EnvironmentMap whose
// texels are intensities, equirectangular or equal-area, in the frame that
// `rotate` or `transform` gives; I(w) = I_per_unit times the texel toward w.
//   [[lights]]
//   type = "goniometric"
//   file = "beam.exr"
//   mapping = "equal-area"       # or "equirectangular" (the default)
//   position = [0, 1.95, 0]
//   intensity = [1, 1, 1]        # W/sr per unit of the image; or power, candela, lumens
struct EnvironmentMap;
struct GoniometricLight {
    Vec3 position{0.0f};
    Frame frame;                    // IES: +z = photometric nadir; image: the map's axes
    Color I_per_unit;               // W/sr per unit of the table (candela) or image
    std::shared_ptr<const GoniometricDistribution> distribution;  // IES
    std::shared_ptr<const EnvironmentMap> map;                    // or an image
    bool map_coloured = false;      // the image's texels are not all grey
    std::string file;
    // The table's or image's value toward a local unit direction, and its
    // integral over the sphere.
    Color unit_intensity(const Vec3& local) const;
    Color unit_integral() const;
};

// An equirectangular radiance image over the sphere of directions, in the
// environment's own frame (+y up): texel (x, y) of a width x height image
// covers the azimuths phi in 2 pi [x / width - 1/2, (x + 1) / width - 1/2)
// and the polar angles theta (from +y) in pi [y / height, (y + 1) / height);
// a direction is
//   (sin theta sin phi, cos theta, -sin theta cos phi),
// so the image's centre is the horizon toward -z (the default camera's
// view) and its right half lies toward +x. Lookups are nearest-texel: the
// radiance is piecewise constant, exactly the function the sampling table
// is built from, so that an image's power is its texels' sum.
//
// Or (Mapping::EqualArea) an equal-area octahedral square (Clarberg 2008,
// the mapping pbrt-v4's image environments use): every texel covers the
// same solid angle, 4 pi / (width height), +z its frame's pole, the image's
// top row at square coordinate 0.
struct EnvironmentMap {
    enum class Mapping { Equirectangular, EqualArea };
    Mapping mapping = Mapping::Equirectangular;
    int width = 0, height = 0;
    std::vector<Color> texels;  // radiance, rows top (zenith) to bottom
    std::vector<float> row_cos;  // cos theta at the rows' edges, height + 1
    // Sampling: a row by its texels' luminance times their solid angle,
    // then a texel in it; within a texel, uniform in solid angle.
    Distribution1D rows;
    std::vector<Distribution1D> columns;
    Color integral{0.0f};  // integral of L over the sphere (sum of texel L Omega)
    // Illuminance-like integral of L cos over the upper hemisphere (+y), per
    // channel (what an upward horizontal plane receives, unoccluded).
    Color upper_irradiance{0.0f};

    EnvironmentMap(int w, int h, std::vector<Color> radiance, Mapping mapping = Mapping::Equirectangular);
    // The unit direction of square coordinates (s, t) in [0, 1]^2 (t = 0 the
    // top row) and back: the equal-area mapping.
    static Vec3 equal_area_direction(Vec2 st);
    static Vec2 equal_area_square(const Vec3& d);
    // The frame's up, which upper_irradiance is about: +y, or +z for EqualArea.
    Vec3 up() const { return mapping == Mapping::EqualArea ? Vec3(0, 0, 1) : Vec3(0, 1, 0); }
    float texel_solid_angle(int row) const;
    size_t texel_of(const Vec3& local) const;
    Color lookup(const Vec3& local) const { return texels[texel_of(local)]; }
    // A direction (environment frame) by luminance x solid angle, its
    // solid-angle density and radiance; nullopt for a black image.
    std::optional<Vec3> sample(Vec2 u, float* pdf, Color* L) const;
    float pdf(const Vec3& local) const;
};

// Light from infinitely far away in every direction: a constant radiance, or
// an equirectangular HDR image (EnvironmentMap) times `L`, turned by
// `rotate` about +y. Photons come from a disk covering the scene's bounding
// sphere `world` (set by Scene::finalize).
//   [[lights]]
//   type = "environment"
//   file = "sky.exr"        # or radiance = [r, g, b], a constant
//   rotate = 90.0           # degrees about +y
//   scale = 1.0             # or illuminance = lux on an upward plane
struct EnvironmentLight {
    Color L{1.0f};  // constant radiance, or the image's multiplier
    std::shared_ptr<const EnvironmentMap> map;
    glm::mat3 world_from_map{1.0f};  // a rotation (`rotate`, or a transform's)
    BoundingSphere world;
    std::string file;
    Vec3 to_local(const Vec3& w) const { return glm::transpose(world_from_map) * w; }
    Vec3 to_world(const Vec3& l) const { return world_from_map * l; }
    // Radiance arriving from world direction w (unit, toward the environment).
    Color radiance(const Vec3& w) const { return map ? L * map->lookup(to_local(w)) : L; }
};

// A distant light (the sun): uniform radiance L over a disc of directions
// of angular radius theta around frame.n (the direction toward it), or,
// with a zero radius, parallel light of irradiance E on a plane facing it.
//   [[lights]]
//   type = "sun"
//   direction = [-0.3, -1, -0.2]   # the light's travel; or elevation, azimuth
//   angular_diameter = 0.53        # degrees; 0: parallel light
//   irradiance = [1000, 1000, 1000]  # W/m^2 facing it; or illuminance (lux)
struct DistantLight {
    Frame frame;                 // n: unit direction toward the light
    Color L{0.0f};               // radiance within the disc; parallel: irradiance E
    float one_minus_cos = 0.0f;  // 1 - cos theta; 0: parallel (a delta light)
    BoundingSphere world;
    bool parallel() const { return one_minus_cos == 0.0f; }
    // The irradiance on a plane facing it: L pi sin^2 theta.
    Color irradiance() const {
        return parallel() ? L : L * (kPi * one_minus_cos * (2.0f - one_minus_cos));
    }
};

using Light = std::variant<AreaLight, PointLight, SpotLight, GoniometricLight, EnvironmentLight,
                           DistantLight>;

// A sample of incident light at a reference point.
struct LightLiSample {
    Color Li;               // incident radiance (area) or intensity / d^2 (delta)
    Vec3 wi;                // unit direction toward the light
    float distance = 0.0f;  // to the sampled point on the light
    float pdf = 0.0f;       // solid angle density; 1 for delta lights
    Vec3 p_light, n_light;  // sampled point and its normal (area lights)
    bool delta = false;
    bool infinite = false;  // environment and distant lights: distance is infinite
};

// A sampled emitted ray for photon shooting: E[weight] = light power.
struct LightLeSample {
    Vec3 origin, direction, normal;
    Color weight;  // Le cos / (pdf_position pdf_direction)
};

bool is_delta(const Light& light);
// Environment and distant lights: no position, light from infinitely far.
bool is_infinite(const Light& light);
// Radiance that an infinite light sends along a ray that escapes the scene
// in unit direction w (toward the light); zero for the others and for a
// parallel distant light.
Color infinite_radiance(const Light& light, const Vec3& w);
// Solid-angle density of sample_li for an escaping direction w (infinite,
// not delta, lights only).
float pdf_li_infinite(const Light& light, const Vec3& w);
// An infinite light's photon direction (the light's travel is -w_to_light):
// by the environment's luminance, uniform over the sun's disc, or the
// parallel light's one direction (pdf 1, delta).
struct InfiniteDirectionSample {
    Vec3 to_light;
    Color L;  // radiance from to_light; parallel light: irradiance
    float pdf = 0.0f;
    bool delta = false;
};
std::optional<InfiniteDirectionSample> sample_infinite_direction(const Light& light, Vec2 u);
// The bounding sphere of the scene an infinite light's photons cover.
BoundingSphere infinite_light_world(const Light& light);
void set_infinite_light_world(Light& light, const BoundingSphere& world);
Color light_power(const Light& light, std::span<const Shape> shapes);
std::optional<LightLiSample> sample_li(const Light& light, std::span<const Shape> shapes,
                                       const Vec3& ref, float uc, Vec2 u);
// Solid-angle density of sample_li for the direction wi that reaches the light
// at p_light with normal n_light (area lights only).
float pdf_li(const Light& light, std::span<const Shape> shapes, const Vec3& ref,
             const Vec3& p_light, const Vec3& n_light);
// Emitted radiance of an area light at a surface point with normal n and
// surface coordinates uv (a textured emitter's) toward w.
Color area_light_L(const AreaLight& light, const Vec3& n, const Vec3& w, Vec2 uv = Vec2(0.0f));
// The light's radiance is RGB that varies from point to point or direction
// to direction (an environment image, a textured emitter): spectral
// rendering continues it as a smooth spectrum of its colour
// (rgb_radiance_rgb), not as the light's own spectrum.
bool emits_varying_rgb(const Light& light);
std::optional<LightLeSample> sample_le(const Light& light, std::span<const Shape> shapes, float uc,
                                       Vec2 u_pos, Vec2 u_dir);
// Intensity of a delta light toward world direction w (unit, from the light).
Color delta_intensity(const Light& light, const Vec3& w);

// The position half of sample_le, for photon shooting that chooses the
// direction itself (passes/shooting_pass.h aims photons at specular objects).
// With the direction's solid-angle density pdf_dir, the emitted ray's weight is
//   area lights:  L(p, w) |cos(n, w)| / (pdf_area pdf_dir),
//   delta lights: I(w) / pdf_dir,
// where L or I is emitted_radiance_or_intensity.
struct LightPositionSample {
    Vec3 p;                 // emission point (the light's position for delta lights)
    Vec3 n{0.0f};           // the emitter's surface normal at p; zero for delta lights
    Vec2 uv{0.0f};          // its surface coordinates (area lights)
    float pdf_area = 1.0f;  // density per unit area; 1 for delta lights
    bool delta = false;
};
// Uses the same numbers as sample_le's position (uc, u_pos), so the two
// agree on the point for the same inputs.
LightPositionSample sample_le_position(const Light& light, std::span<const Shape> shapes, float uc,
                                       Vec2 u_pos);
// Radiance (area lights: zero behind a one-sided emitter) or intensity (delta
// lights) that the luminaire emits from `ps` toward unit world direction w.
Color emitted_radiance_or_intensity(const Light& light, const LightPositionSample& ps,
                                    const Vec3& w);

// A cone of directions, all unit w with dot(w, axis) >= cos_max; cos_max = -1
// is the whole sphere.
struct DirectionCone {
    Vec3 axis{0.0f, 0.0f, 1.0f};
    float cos_max = -1.0f;
};
// A cone that holds every direction with non-zero emission from `ps`: the
// outer cone of a spot light, the front hemisphere of a one-sided area light,
// the whole sphere otherwise (point, goniometric, two-sided area lights).
DirectionCone emission_cone(const Light& light, const LightPositionSample& ps);

std::string to_string(const Light& light);

}  // namespace caustica
