// glTF features as rendered: punctual lights against their closed forms, an alpha-masked wall's
// light and shadow (GPU voxels and the CPU reference's rays), texture transforms, uv sets, vertex
// colours, mirrored wrapping, normal and occlusion textures. Scenes are glTF documents built in
// code and imported.
#include <gtest/gtest.h>

#include <epoxy/gl.h>

#include <cmath>
#include <memory>

#include "gl/gl_fixture.h"
#include "renderer/gl/gpu_scene.h"
#include "renderer/gl/program.h"
#include "renderer/passes/gbuffer.h"
#include "renderer/technique/light_sampling.h"
#include "renderer/passes/light_samples_pass.h"
#include "renderer/reference/reference.h"
#include "renderer/scene/gltf.h"
#include "unit/compressed_builder.h"
#include "unit/gltf_builder.h"

namespace arealight {
namespace {

using gltftest::GltfBuilder;
using nlohmann::json;
using testing::GlTest;
using testing::look_at;
using testing::pixel;

const float kH = std::sqrt(0.5f);

// A quad with corners c0..c3 counter-clockwise seen from its front, uv (0,1), (1,1), (1,0), (0,0).
int add_quad(GltfBuilder& b, glm::vec3 c0, glm::vec3 c1, glm::vec3 c2, glm::vec3 c3, int material,
             json extra = json::object()) {
  const glm::vec3 n = glm::normalize(glm::cross(c1 - c0, c2 - c0));
  const int pos = b.add_floats({c0.x, c0.y, c0.z, c1.x, c1.y, c1.z, c2.x, c2.y, c2.z, c3.x, c3.y, c3.z}, "VEC3", 3);
  const int nrm = b.add_floats({n.x, n.y, n.z, n.x, n.y, n.z, n.x, n.y, n.z, n.x, n.y, n.z}, "VEC3", 3);
  const int uv = b.add_floats({0, 1, 1, 1, 1, 0, 0, 0}, "VEC2", 2);
  json attr = {{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", uv}};
  attr.update(extra);
  const int idx = b.add_indices_u16({0, 1, 2, 0, 2, 3});
  return b.add_node({{"mesh", b.add_mesh(attr, idx, material)}});
}

// A white, rough floor at y = 0 over x in [x0, x1], z in [-3, 3], facing up; no specular lobe, so
// its radiance is exactly albedo / pi x irradiance.
int add_floor(GltfBuilder& b, float x0 = -3.0f, float x1 = 3.0f) {
  const int mat = b.push("materials", {{"name", "floor"},
                                       {"pbrMetallicRoughness", {{"metallicFactor", 0.0}}},
                                       {"extensions", {{"KHR_materials_specular", {{"specularFactor", 0.0}}}}}});
  return add_quad(b, {x0, 0, 3}, {x1, 0, 3}, {x1, 0, -3}, {x0, 0, -3}, mat);
}

int add_light(GltfBuilder& b, json light, json node) {
  json& lights = b.doc["extensions"]["KHR_lights_punctual"]["lights"];
  lights.push_back(std::move(light));
  node["extensions"] = {{"KHR_lights_punctual", {{"light", lights.size() - 1}}}};
  return b.add_node(node);
}

Scene import(GltfBuilder& b, bool meshopt = false) {
  std::vector<int> roots;
  for (std::size_t i = 0; i < b.doc["nodes"].size(); ++i) roots.push_back(int(i));
  b.set_scene(roots);
  b.doc["extensionsUsed"] = {"KHR_lights_punctual", "KHR_materials_specular", "KHR_texture_transform"};
  Scene s;
  if (meshopt) b.doc["extensionsUsed"].push_back("EXT_meshopt_compression");
  const std::vector<std::uint8_t> glb = meshopt ? gltftest::meshopt_glb(b) : b.glb();
  const GltfResult r = load_gltf(glb.data(), glb.size(), {}, "generated", s);
  EXPECT_TRUE(r.ok) << r.error;
  return s;
}

// The pixel (top-left origin) where world point p lands.
glm::ivec2 project(const Scene& s, const Camera& cam, glm::vec3 p, int size) {
  const CameraMatrices m = camera_matrices(cam, s.bounds, 1.0f);
  const glm::vec4 c = m.view_proj * glm::vec4(p, 1.0f);
  const glm::vec2 ndc = glm::vec2(c) / c.w;
  return {int((ndc.x * 0.5f + 0.5f) * float(size)), int((0.5f - ndc.y * 0.5f) * float(size))};
}

// The floor point a pixel centre sees (the ray through it meets y = 0).
glm::vec3 floor_point(const Scene& s, const Camera& cam, int px, int py, int size) {
  const glm::mat4 inv = glm::inverse(camera_matrices(cam, s.bounds, 1.0f).view_proj);
  const glm::vec2 ndc((float(px) + 0.5f) / float(size) * 2.0f - 1.0f, 1.0f - (float(py) + 0.5f) / float(size) * 2.0f);
  const glm::vec4 a = inv * glm::vec4(ndc, -1.0f, 1.0f), b = inv * glm::vec4(ndc, 1.0f, 1.0f);
  const glm::vec3 p0 = glm::vec3(a) / a.w, p1 = glm::vec3(b) / b.w;
  return p0 + (-p0.y / (p1.y - p0.y)) * (p1 - p0);
}

class GltfRenderTest : public GlTest {
 protected:
  Frame irradiance(const Scene& s, const Camera& cam, int size, Visibility vis = Visibility::none) {
    RenderSettings rs = testing::small_settings(size, 16);
    rs.view = View::irradiance;
    rs.mode = RenderMode::full;
    rs.visibility = vis;
    rs.voxels = VoxelSpace::world;
    return pipeline().render(s, cam, rs);
  }
  Frame final_view(const Scene& s, const Camera& cam, int size) {
    RenderSettings rs = testing::small_settings(size, 16);
    rs.mode = RenderMode::full;
    rs.visibility = Visibility::none;
    return pipeline().render(s, cam, rs);
  }
};

const Camera kTop = look_at({0.0f, 5.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, 60.0f, {0.0f, 0.0f, -1.0f});

TEST_F(GltfRenderTest, PointLightIrradianceFollowsTheInverseSquareWithin2Percent) {
  GltfBuilder b;
  add_floor(b);
  const glm::vec3 L(0.3f, 1.5f, -0.2f);
  const float I = 10.0f;
  add_light(b, {{"type", "point"}, {"intensity", I}}, {{"translation", {L.x, L.y, L.z}}});
  const Scene s = import(b);
  ASSERT_EQ(s.punctual_lights.size(), 1u);
  ASSERT_TRUE(s.lights.empty());  // lit by the lamp alone
  const int n = 80;
  const Frame f = irradiance(s, kTop, n);
  EXPECT_EQ(f.stats.vpl_count, 1);
  RenderSettings rs = testing::small_settings(n, 16);
  ReferenceOptions ro;
  ro.visibility = false;
  const ReferenceImage ref = render_reference(s, kTop, rs, ro);
  int checked = 0;
  for (int py = 6; py < n; py += 17) {
    for (int px = 6; px < n; px += 17) {
      const glm::vec3 x = floor_point(s, kTop, px, py, n);
      const float d = glm::length(L - x);
      const double expected = double(I) * double(L.y) / double(d * d * d);  // I cos / d^2
      EXPECT_NEAR(pixel(f.radiance, px, py).r, expected, 0.02 * expected) << "at " << x.x << "," << x.z;
      // The reference: radiance = albedo / pi x irradiance, albedo 1.
      EXPECT_NEAR(pixel(ref.radiance, px, py).r * 3.14159265, expected, 0.02 * expected);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 25);
}

TEST_F(GltfRenderTest, RangeAndSpotConeShapeTheLightAsTheExtensionDefines) {
  GltfBuilder b;
  add_floor(b);
  const float I = 8.0f, range = 2.5f, h = 1.5f;
  const float inner = 0.35f, outer = 0.6f;
  // Two lamps 3 units apart, each over its own half of the floor: a point with a range at -x and a
  // spot facing down at +x.
  add_light(b, {{"type", "point"}, {"intensity", I}, {"range", range}}, {{"translation", {-1.5, h, 0}}});
  add_light(b, {{"type", "spot"}, {"intensity", I}, {"spot", {{"innerConeAngle", inner}, {"outerConeAngle", outer}}}},
            {{"translation", {1.5, h, 0}}, {"rotation", {-kH, 0, 0, kH}}});
  const Scene s = import(b);
  ASSERT_EQ(s.punctual_lights.size(), 2u);
  const int n = 80;
  const Frame f = irradiance(s, kTop, n);
  const glm::vec3 P(-1.5f, h, 0.0f), S(1.5f, h, 0.0f);
  const float scale = 1.0f / (std::cos(inner) - std::cos(outer)), offset = -std::cos(outer) * scale;
  int zero = 0, lit = 0;
  for (int py = 3; py < n; py += 7) {
    for (int px = 3; px < n; px += 7) {
      const glm::vec3 x = floor_point(s, kTop, px, py, n);
      double expected = 0.0;
      {
        const glm::vec3 d = P - x;
        const float dist = glm::length(d);
        const float w = std::clamp(1.0f - std::pow(dist / range, 4.0f), 0.0f, 1.0f);
        expected += double(I * h / (dist * dist * dist) * w * w);
      }
      {
        const glm::vec3 d = S - x;
        const float dist = glm::length(d);
        const float t = std::clamp(h / dist * scale + offset, 0.0f, 1.0f);  // cos(angle) = h / dist
        expected += double(I * h / (dist * dist * dist) * t * t);
      }
      const double got = pixel(f.radiance, px, py).r;
      EXPECT_NEAR(got, expected, 0.02 * expected + 1e-4) << "at " << x.x << "," << x.z;
      (expected == 0.0 ? zero : lit) += 1;
    }
  }
  // Both the dark outside (beyond the range, outside the cone) and the lit inside were checked.
  EXPECT_GT(zero, 10);
  EXPECT_GT(lit, 10);
}

// A horizontal panel at y = 1 over x in [-1, 1], its left half cut away by its texture's alpha,
// under a directional light travelling along (1, -1, 0) / sqrt(2). Seen from low down, below it.
struct WallScene {
  Scene scene;
  Camera cam = look_at({1.0f, 0.5f, 4.0f}, {1.0f, 0.0f, 0.0f}, 50.0f);
};

WallScene wall_scene(const char* alpha_mode) {
  GltfBuilder b;
  add_floor(b, -3.0f, 4.0f);
  Image tex = Image::make_u8(2, 1);
  tex.rgba8 = {255, 255, 255, 0, 255, 255, 255, 255};  // left texel transparent, right opaque
  std::vector<std::uint8_t> png;
  std::string err;
  EXPECT_TRUE(encode_image(tex, ImageFormat::png, png, err)) << err;
  const int img = b.push("images", {{"bufferView", b.add_view(png.data(), png.size())}, {"mimeType", "image/png"}});
  b.push("samplers", {{"magFilter", 9728}, {"minFilter", 9728}, {"wrapS", 33071}, {"wrapT", 33071}});
  b.push("textures", {{"source", img}, {"sampler", 0}});
  const int mat = b.push("materials", {{"name", "wall"},
                                       {"alphaMode", alpha_mode},
                                       {"doubleSided", true},
                                       {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}});
  add_quad(b, {-1, 1, 1}, {1, 1, 1}, {1, 1, -1}, {-1, 1, -1}, mat);
  // The node's -z is the light's direction: columns x = (0,0,1), y = (h,h,0), z = (-h,h,0).
  add_light(b, {{"type", "directional"}, {"intensity", 1.0}},
            {{"matrix", {0, 0, 1, 0, kH, kH, 0, 0, -kH, kH, 0, 0, 0, 0, 0, 1}}});
  WallScene w;
  w.scene = import(b);
  return w;
}

TEST_F(GltfRenderTest, DirectionalLightShadowIsRightInTheFrustumGridAsInTheWorldGrid) {
  // The opaque panel (y = 1, x and z in [-1, 1]) under light travelling along (1, -1, 0) / sqrt(2):
  // its shadow on the floor is exactly x in [0, 2], z in [-1, 1]; elsewhere the illuminance is
  // cos 45 degrees. Seen from above and in front, so the panel and its whole shadow are in view
  // (the frustum grid holds only what the camera's frustum does) and the panel hides none of it.
  const WallScene solid = wall_scene("OPAQUE");
  ASSERT_EQ(solid.scene.punctual_lights.size(), 1u);
  const Camera cam = look_at({1.0f, 3.0f, 6.0f}, {1.0f, 0.3f, 0.0f}, 50.0f);
  const int n = 128;
  const double lit = kH;
  const float margin = 0.2f;  // a voxel or two of either grid
  for (const VoxelSpace space : {VoxelSpace::world, VoxelSpace::frustum}) {
    SCOPED_TRACE(space == VoxelSpace::world ? "world grid" : "frustum grid");
    RenderSettings rs = testing::small_settings(n, 16);
    rs.view = View::irradiance;
    rs.mode = RenderMode::full;
    rs.visibility = Visibility::voxel;
    rs.voxels = space;
    const Frame f = pipeline().render(solid.scene, cam, rs);
    int shadowed = 0, open = 0;
    for (float z = -1.5f; z <= 1.51f; z += 0.25f) {
      for (float x = -0.75f; x <= 3.01f; x += 0.25f) {
        const bool inside = x > margin && x < 2.0f - margin && std::abs(z) < 1.0f - margin;
        const bool outside = x < -margin || x > 2.0f + margin || std::abs(z) > 1.0f + margin;
        if (!inside && !outside) continue;
        const glm::ivec2 q = project(solid.scene, cam, {x, 0.0f, z}, n);
        ASSERT_TRUE(q.x >= 0 && q.x < n && q.y >= 0 && q.y < n) << x << ", " << z;
        const double e = pixel(f.radiance, q.x, q.y).r;
        if (inside) {
          EXPECT_LT(e, 0.05 * lit) << "in the shadow at x " << x << ", z " << z;
          ++shadowed;
        } else {
          EXPECT_NEAR(e, lit, 0.05 * lit) << "lit at x " << x << ", z " << z;
          ++open;
        }
      }
    }
    EXPECT_GT(shadowed, 10);
    EXPECT_GT(open, 30);
  }
}

TEST_F(GltfRenderTest, AlphaMaskedWallLetsLightThroughItsHolesAndShadowsWhereOpaque) {
  const int n = 96;
  // Floor points whose way to the light crosses y = 1 at x - 1: under the hole, under the opaque
  // half, and past the panel.
  const glm::vec3 hole(0.5f, 0.0f, 0.0f), opaque(1.5f, 0.0f, 0.0f), open(3.0f, 0.0f, 0.0f);
  const double lit = kH;  // illuminance 1 at 45 degrees
  const WallScene masked = wall_scene("MASK");
  ASSERT_EQ(masked.scene.punctual_lights.size(), 1u);
  ASSERT_TRUE(masked.scene.materials[1].alpha_mask);
  const Frame f = irradiance(masked.scene, masked.cam, n, Visibility::voxel);
  auto at = [&](const Image& im, const Scene& s, const Camera& c, glm::vec3 p) {
    const glm::ivec2 q = project(s, c, p, n);
    return double(pixel(im, q.x, q.y).r);
  };
  EXPECT_NEAR(at(f.radiance, masked.scene, masked.cam, hole), lit, 0.05 * lit);
  EXPECT_NEAR(at(f.radiance, masked.scene, masked.cam, open), lit, 0.05 * lit);
  EXPECT_LT(at(f.radiance, masked.scene, masked.cam, opaque), 0.05 * lit);

  // The same wall opaque: its whole width shadows.
  const WallScene solid = wall_scene("OPAQUE");
  const Frame g = irradiance(solid.scene, solid.cam, n, Visibility::voxel);
  EXPECT_LT(at(g.radiance, solid.scene, solid.cam, hole), 0.05 * lit);
  EXPECT_LT(at(g.radiance, solid.scene, solid.cam, opaque), 0.05 * lit);
  EXPECT_NEAR(at(g.radiance, solid.scene, solid.cam, open), lit, 0.05 * lit);

  // The multiresolution pipeline (the default mode, its visibility refinement included) agrees.
  {
    RenderSettings rs = testing::small_settings(n, 16);
    rs.view = View::irradiance;
    rs.voxels = VoxelSpace::world;
    const Frame m = pipeline().render(masked.scene, masked.cam, rs);
    EXPECT_NEAR(at(m.radiance, masked.scene, masked.cam, hole), lit, 0.1 * lit);
    EXPECT_LT(at(m.radiance, masked.scene, masked.cam, opaque), 0.1 * lit);
  }

  // The CPU reference's rays pass the holes too.
  RenderSettings rs = testing::small_settings(n, 16);
  const ReferenceImage ref = render_reference(masked.scene, masked.cam, rs);
  EXPECT_GT(at(ref.visibility, masked.scene, masked.cam, hole), 0.99);
  EXPECT_LT(at(ref.visibility, masked.scene, masked.cam, opaque), 0.01);
  EXPECT_GT(at(ref.visibility, masked.scene, masked.cam, open), 0.99);
  const ReferenceImage ref_solid = render_reference(solid.scene, solid.cam, rs);
  EXPECT_LT(at(ref_solid.visibility, solid.scene, solid.cam, hole), 0.01);
}

// A floor lit from straight above with illuminance pi: its radiance is its base colour.
struct TexturedFloor {
  GltfBuilder b;
  int material = -1;
};

TexturedFloor textured_floor(json base_texture_info, json sampler = json::object(), json extra_attr = json::object()) {
  TexturedFloor t;
  GltfBuilder& b = t.b;
  // Texels: red, green (top row); blue, white (bottom row).
  Image tex = Image::make_u8(2, 2);
  tex.rgba8 = {255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 255, 255, 255, 255};
  std::vector<std::uint8_t> png;
  std::string err;
  EXPECT_TRUE(encode_image(tex, ImageFormat::png, png, err)) << err;
  const int img = b.push("images", {{"bufferView", b.add_view(png.data(), png.size())}, {"mimeType", "image/png"}});
  json smp = {{"magFilter", 9728}, {"minFilter", 9728}};
  smp.update(sampler);
  b.push("samplers", smp);
  b.push("textures", {{"source", img}, {"sampler", 0}});
  base_texture_info["index"] = 0;
  t.material = b.push("materials", {{"pbrMetallicRoughness", {{"baseColorTexture", base_texture_info}, {"metallicFactor", 0.0}}},
                                    {"extensions", {{"KHR_materials_specular", {{"specularFactor", 0.0}}}}}});
  add_quad(b, {-2, 0, 2}, {2, 0, 2}, {2, 0, -2}, {-2, 0, -2}, t.material, extra_attr);
  add_light(b, {{"type", "directional"}, {"intensity", 3.14159265}}, {{"rotation", {-kH, 0, 0, kH}}});
  return t;
}

TEST_F(GltfRenderTest, TextureTransformUvSetVertexColourAndMirroredWrapMoveTheTexture) {
  const int n = 64;
  const Camera cam = look_at({0.0f, 6.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, 45.0f, {0.0f, 0.0f, -1.0f});
  // Radiance at uv (0.25, 0.25) and (0.75, 0.25) of the floor: world (-1, 0, -1) and (1, 0, -1).
  auto sample = [&](TexturedFloor tf) {
    const Scene s = import(tf.b);
    const Frame f = final_view(s, cam, n);
    const glm::ivec2 l = project(s, cam, {-1.0f, 0.0f, -1.0f}, n), r = project(s, cam, {1.0f, 0.0f, -1.0f}, n);
    return std::make_pair(pixel(f.radiance, l.x, l.y), pixel(f.radiance, r.x, r.y));
  };
  auto near = [](glm::vec3 a, glm::vec3 b) { return glm::length(a - b) < 0.03f; };
  const glm::vec3 red(1, 0, 0), green(0, 1, 0);
  const auto plain = sample(textured_floor(json::object()));
  EXPECT_TRUE(near(plain.first, red)) << plain.first.r << " " << plain.first.g << " " << plain.first.b;
  EXPECT_TRUE(near(plain.second, green)) << plain.second.r << " " << plain.second.g << " " << plain.second.b;
  // KHR_texture_transform: an offset of half the texture swaps the columns (repeat wraps).
  const auto shifted = sample(textured_floor({{"extensions", {{"KHR_texture_transform", {{"offset", {0.5, 0.0}}}}}}}));
  EXPECT_TRUE(near(shifted.first, green));
  EXPECT_TRUE(near(shifted.second, red));
  // TEXCOORD_1 mirrored in u, read where the texture asks for set 1.
  {
    TexturedFloor tf = textured_floor({{"texCoord", 1}});
    const int uv1 = tf.b.add_floats({1, 1, 0, 1, 0, 0, 1, 0}, "VEC2", 2);
    tf.b.doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_1"] = uv1;
    const auto second = sample(std::move(tf));
    EXPECT_TRUE(near(second.first, green));
    EXPECT_TRUE(near(second.second, red));
  }
  // COLOR_0 multiplies the base colour.
  {
    TexturedFloor tf = textured_floor(json::object());
    const int col = tf.b.add_floats({0.5f, 0.5f, 0.5f, 1, 0.5f, 0.5f, 0.5f, 1, 0.5f, 0.5f, 0.5f, 1, 0.5f, 0.5f, 0.5f, 1}, "VEC4", 4);
    tf.b.doc["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = col;
    const auto tinted = sample(std::move(tf));
    EXPECT_TRUE(near(tinted.first, 0.5f * red));
    EXPECT_TRUE(near(tinted.second, 0.5f * green));
  }
  // Scale 2 in u: the right half reads u in [1, 2): repeat starts over, mirrored repeat runs back.
  const json twice = {{"extensions", {{"KHR_texture_transform", {{"scale", {2.0, 1.0}}}}}}};
  // World x = 0.5 and 1.5 (u = 0.625, 0.875 -> u' = 1.25, 1.75).
  auto right_half = [&](TexturedFloor tf) {
    const Scene s = import(tf.b);
    const Frame f = final_view(s, cam, n);
    const glm::ivec2 a = project(s, cam, {0.5f, 0.0f, -1.0f}, n), c = project(s, cam, {1.5f, 0.0f, -1.0f}, n);
    return std::make_pair(pixel(f.radiance, a.x, a.y), pixel(f.radiance, c.x, c.y));
  };
  const auto repeat = right_half(textured_floor(twice));
  EXPECT_TRUE(near(repeat.first, red));
  EXPECT_TRUE(near(repeat.second, green));
  const auto mirror = right_half(textured_floor(twice, {{"wrapS", 33648}}));
  EXPECT_TRUE(near(mirror.first, green));
  EXPECT_TRUE(near(mirror.second, red));
}

TEST_F(GltfRenderTest, NormalTextureTurnsTheShadingNormalAndOcclusionDarkensTheGatheredLight) {
  const int n = 48;
  const Camera cam = look_at({0.0f, 6.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, 30.0f, {0.0f, 0.0f, -1.0f});
  // Tangent-space normal tilted 30 degrees towards +u (+x here), and a light coming from 30
  // degrees towards +x: with the map the surface faces the light (cos 0), without it cos 30.
  auto render = [&](bool normal_map, bool occlusion) {
    GltfBuilder b;
    const float tilt = 0.5235988f;
    Image nt = Image::make_u8(1, 1);
    nt.rgba8 = {std::uint8_t(std::lround((std::sin(tilt) * 0.5f + 0.5f) * 255.0f)), 128,
                std::uint8_t(std::lround((std::cos(tilt) * 0.5f + 0.5f) * 255.0f)), 255};
    Image ao = Image::make_u8(1, 1);
    ao.rgba8 = {128, 128, 128, 255};
    std::vector<std::uint8_t> png_n, png_ao;
    std::string err;
    EXPECT_TRUE(encode_image(nt, ImageFormat::png, png_n, err)) << err;
    EXPECT_TRUE(encode_image(ao, ImageFormat::png, png_ao, err)) << err;
    b.push("images", {{"bufferView", b.add_view(png_n.data(), png_n.size())}, {"mimeType", "image/png"}});
    b.push("images", {{"bufferView", b.add_view(png_ao.data(), png_ao.size())}, {"mimeType", "image/png"}});
    b.push("textures", {{"source", 0}});
    b.push("textures", {{"source", 1}});
    json mat = {{"pbrMetallicRoughness", {{"metallicFactor", 0.0}}},
                {"extensions", {{"KHR_materials_specular", {{"specularFactor", 0.0}}}}}};
    if (normal_map) mat["normalTexture"] = {{"index", 0}};
    if (occlusion) mat["occlusionTexture"] = {{"index", 1}};
    const int m = b.push("materials", mat);
    add_quad(b, {-2, 0, 2}, {2, 0, 2}, {2, 0, -2}, {-2, 0, -2}, m);
    // The node's -z is (-sin 30, -cos 30, 0): columns x = (0,0,1), y = (cos, -sin, 0), z = (sin, cos, 0).
    const float sn = std::sin(tilt), c = std::cos(tilt);
    add_light(b, {{"type", "directional"}, {"intensity", 1.0}},
              {{"matrix", {0, 0, 1, 0, c, -sn, 0, 0, sn, c, 0, 0, 0, 0, 0, 1}}});
    const Scene s = import(b);
    RenderSettings rs = testing::small_settings(n, 16);
    rs.mode = RenderMode::full;
    rs.visibility = Visibility::none;
    rs.view = View::irradiance;
    const Frame irr = pipeline().render(s, cam, rs);
    rs.view = View::final;
    const Frame fin = pipeline().render(s, cam, rs);
    return std::make_pair(pixel(irr.radiance, n / 2, n / 2).r, pixel(fin.radiance, n / 2, n / 2).r);
  };
  const auto flat = render(false, false);
  const auto mapped = render(true, false);
  const auto occluded = render(false, true);
  EXPECT_NEAR(flat.first, std::cos(0.5235988f), 0.01f);
  EXPECT_NEAR(mapped.first, 1.0f, 0.01f);
  // Occlusion 128/255 scales the reflected light, not the irradiance.
  EXPECT_NEAR(occluded.first, flat.first, 1e-4f);
  EXPECT_NEAR(occluded.second / flat.second, 128.0f / 255.0f, 0.01f);
}

TEST_F(GltfRenderTest, DracoAndMeshoptCompressedMeshesRenderLikeTheirUncompressedTwin) {
  const gltftest::Soup soup = gltftest::bumpy_grid(8, -2.0f, 2.0f, -2.0f, 2.0f);
  enum Kind { plain_mesh, draco, meshopt };
  auto render = [&](Kind kind) {
    GltfBuilder b;
    const int mat = b.push("materials", {{"pbrMetallicRoughness", {{"baseColorFactor", {0.8, 0.6, 0.4, 1.0}},
                                                                    {"roughnessFactor", 0.4}}}});
    const int mesh = kind == draco     ? gltftest::add_draco(b, soup, mat)
                     : kind == meshopt ? gltftest::add_meshopt(b, soup, mat)
                                       : gltftest::add_plain(b, soup, mat);
    EXPECT_GE(mesh, 0);
    b.add_node({{"mesh", mesh}});
    add_light(b, {{"type", "point"}, {"intensity", 6.0}}, {{"translation", {0.5, 1.5, 0.3}}});
    const Scene s = import(b, kind == meshopt);
    EXPECT_EQ(s.triangle_count(), 128u);
    RenderSettings rs = testing::small_settings(64, 16);
    rs.mode = RenderMode::full;
    const Camera cam = look_at({0.0f, 3.0f, 3.0f}, {0.0f, 0.0f, 0.0f}, 50.0f);
    return pipeline().render(s, cam, rs);
  };
  const Frame plain = render(plain_mesh);
  for (const Kind kind : {draco, meshopt}) {
    const Frame packed = render(kind);
    float worst = 0.0f, brightest = 0.0f;
    for (int y = 0; y < 64; ++y) {
      for (int x = 0; x < 64; ++x) {
        worst = std::max(worst, glm::length(pixel(plain.radiance, x, y) - pixel(packed.radiance, x, y)));
        brightest = std::max(brightest, pixel(plain.radiance, x, y).r);
      }
    }
    EXPECT_GT(brightest, 0.05f);  // something was lit
    EXPECT_LT(worst, 1e-3f * brightest) << (kind == draco ? "draco" : "meshopt");
  }
}

TEST_F(GltfRenderTest, PointAndSpotLightsCastVoxelShadowsLikeTheReferenceRays) {
  GltfBuilder b;
  add_floor(b);
  // An opaque square at y = 1 under a lamp at y = 2: its shadow on the floor spans |x|, |z| < 1.
  const int mat = b.push("materials", {{"name", "board"}, {"doubleSided", true}});
  add_quad(b, {-0.5f, 1, 0.5f}, {0.5f, 1, 0.5f}, {0.5f, 1, -0.5f}, {-0.5f, 1, -0.5f}, mat);
  add_light(b, {{"type", "point"}, {"intensity", 4.0}}, {{"translation", {0.0, 2.0, 0.0}}});
  const Scene point_scene = import(b);
  GltfBuilder c = b;
  c.doc["extensions"]["KHR_lights_punctual"]["lights"][0] = {
      {"type", "spot"}, {"intensity", 4.0}, {"spot", {{"innerConeAngle", 1.2}, {"outerConeAngle", 1.5}}}};
  c.doc["nodes"].back()["rotation"] = {-kH, 0, 0, kH};  // facing down; both test points within the inner cone
  const Scene spot_scene = import(c);
  ASSERT_EQ(spot_scene.punctual_lights[0].type, PunctualLight::Type::spot);
  const int n = 64;
  const Camera cam = look_at({0.0f, 0.6f, 4.0f}, {0.0f, 0.0f, 0.0f}, 60.0f);
  for (const Scene* s : {&point_scene, &spot_scene}) {
    const Frame f = irradiance(*s, cam, n, Visibility::voxel);
    RenderSettings rs = testing::small_settings(n, 16);
    const ReferenceImage ref = render_reference(*s, cam, rs);
    auto at = [&](const Image& im, glm::vec3 p) {
      const glm::ivec2 q = project(*s, cam, p, n);
      return double(pixel(im, q.x, q.y).r);
    };
    const glm::vec3 under(0.0f, 0.0f, 0.3f), beside(1.8f, 0.0f, 0.3f);
    const double lit = 4.0 * 2.0 / std::pow(glm::length(glm::vec3(0, 2, 0) - beside), 3.0);  // I cos / d^2
    EXPECT_LT(at(f.radiance, under), 0.05 * lit) << (s == &spot_scene ? "spot" : "point");
    EXPECT_NEAR(at(f.radiance, beside), lit, 0.05 * lit) << (s == &spot_scene ? "spot" : "point");
    EXPECT_LT(at(ref.visibility, under), 0.01);
    EXPECT_GT(at(ref.visibility, beside), 0.99);
  }
}

TEST_F(GltfRenderTest, AreaLightVplsReadTheEmissiveTextureThroughItsTransform) {
  GltfBuilder b;
  add_floor(b);
  Image tex = Image::make_u8(16, 1);
  for (int x = 0; x < 16; ++x) {
    const std::uint8_t px[4] = {std::uint8_t(x < 8 ? 255 : 0), 0, std::uint8_t(x < 8 ? 0 : 255), 255};
    std::copy(px, px + 4, tex.rgba8.begin() + x * 4);  // red | blue
  }
  std::vector<std::uint8_t> png;
  std::string err;
  ASSERT_TRUE(encode_image(tex, ImageFormat::png, png, err)) << err;
  const int img = b.push("images", {{"bufferView", b.add_view(png.data(), png.size())}, {"mimeType", "image/png"}});
  b.push("textures", {{"source", img}});
  // The transform maps the light's uvs onto the blue half only.
  const int mat = b.push("materials",
                         {{"emissiveFactor", {1.0, 1.0, 1.0}},
                          {"emissiveTexture",
                           {{"index", 0},
                            {"extensions", {{"KHR_texture_transform", {{"offset", {0.5, 0.0}}, {"scale", {0.5, 1.0}}}}}}}}});
  add_quad(b, {-0.5f, 2, -0.5f}, {0.5f, 2, -0.5f}, {0.5f, 2, 0.5f}, {-0.5f, 2, 0.5f}, mat);
  const Scene s = import(b);
  ASSERT_EQ(s.lights.size(), 1u);
  LightSampling sampling = place_vpls(s, 16);
  ASSERT_EQ(sampling.vpls.size(), 16u);
  LightSampling cpu = sampling;
  fill_vpl_radiance_cpu(s, cpu);
  GpuScene gpu(s);
  gl::ProgramCache programs;
  LightSamplesPass pass;
  pass.run(programs, {s, gpu, sampling});
  const std::vector<VplRecord> vpls = read_vpls(pass, sampling.vpls.size());
  for (std::size_t i = 0; i < vpls.size(); ++i) {
    // Untransformed, half the VPLs would be pure red.
    EXPECT_LT(vpls[i].radiance.r, 0.02f) << "GPU VPL " << i;
    EXPECT_GT(vpls[i].radiance.b, 0.9f) << "GPU VPL " << i;
    EXPECT_LT(cpu.vpls[i].radiance.r, 0.02f) << "CPU VPL " << i;
    EXPECT_GT(cpu.vpls[i].radiance.b, 0.9f) << "CPU VPL " << i;
  }
}

// The part of [a, b] (texel units, repeating every n texels) where the texel index is below
// `edge`, as a fraction of b - a.
double below_edge(double a, double b, int n, int edge) {
  double covered = 0.0;
  for (double p = std::floor(a / n) * n; p < b; p += n) {
    covered += std::max(0.0, std::min(b, p + edge) - std::max(a, p));
  }
  return covered / (b - a);
}

TEST_F(GltfRenderTest, AreaLightVplsTakeTheExactCellMeansAcrossASharpEdge) {
  // 64 x 64: red left of column 23, blue right of it; green above row 41. The edges fall inside
  // the 4 x 4 grid's cells (16 texels wide untransformed), under each transform too.
  constexpr int kSize = 64, kEdgeX = 23, kEdgeY = 41;
  Image tex = Image::make_u8(kSize, kSize);
  for (int y = 0; y < kSize; ++y) {
    for (int x = 0; x < kSize; ++x) {
      const std::uint8_t px[4] = {std::uint8_t(x < kEdgeX ? 255 : 0), std::uint8_t(y < kEdgeY ? 255 : 0),
                                  std::uint8_t(x < kEdgeX ? 0 : 255), 255};
      std::copy(px, px + 4, tex.rgba8.begin() + (y * kSize + x) * 4);
    }
  }
  std::vector<std::uint8_t> png;
  std::string err;
  ASSERT_TRUE(encode_image(tex, ImageFormat::png, png, err)) << err;
  struct Case {
    const char* what;
    json transform;
    glm::dvec2 cell;  // one cell's uv size (u, v) after the transform
  };
  const double kQuarter = 1.5707963267948966;
  const Case cases[] = {
      {"untransformed", json::object(), {0.25, 0.25}},
      {"offset and scale", {{"offset", {0.1, 0.05}}, {"scale", {0.75, 0.8}}}, {0.75 / 4, 0.8 / 4}},
      {"quarter turn", {{"offset", {0.2, 0.9}}, {"rotation", kQuarter}, {"scale", {0.7, 0.7}}}, {0.7 / 4, 0.7 / 4}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    GltfBuilder b;
    add_floor(b);
    const int img = b.push("images", {{"bufferView", b.add_view(png.data(), png.size())}, {"mimeType", "image/png"}});
    b.push("textures", {{"source", img}});
    json info = {{"index", 0}};
    if (!c.transform.empty()) info["extensions"] = {{"KHR_texture_transform", c.transform}};
    const int mat = b.push("materials", {{"emissiveFactor", {1.0, 1.0, 1.0}}, {"emissiveTexture", info}});
    add_quad(b, {-0.5f, 2, -0.5f}, {0.5f, 2, -0.5f}, {0.5f, 2, 0.5f}, {-0.5f, 2, 0.5f}, mat);
    const Scene s = import(b);
    ASSERT_EQ(s.lights.size(), 1u);
    LightSampling sampling = place_vpls(s, 16);
    ASSERT_EQ(sampling.vpls.size(), 16u);
    ASSERT_EQ(sampling.ranges.size(), 1u);
    ASSERT_EQ(sampling.ranges[0].grid_x * sampling.ranges[0].grid_y, 16);
    LightSampling cpu = sampling;
    fill_vpl_radiance_cpu(s, cpu);
    GpuScene gpu(s);
    gl::ProgramCache programs;
    LightSamplesPass pass;
    pass.run(programs, {s, gpu, sampling});
    const std::vector<VplRecord> vpls = read_vpls(pass, sampling.vpls.size());
    int straddling = 0;
    for (std::size_t i = 0; i < vpls.size(); ++i) {
      // The exact mean over the VPL's cell: the texture is red where x < kEdgeX, green where
      // y < kEdgeY, blue elsewhere in x, so each channel is a covered fraction along one axis.
      const glm::dvec2 centre = glm::dvec2(glm::vec2(sampling.vpls[i].uv_light)) * double(kSize);
      const glm::dvec2 half = 0.5 * c.cell * double(kSize);
      const double red = below_edge(centre.x - half.x, centre.x + half.x, kSize, kEdgeX);
      const double green = below_edge(centre.y - half.y, centre.y + half.y, kSize, kEdgeY);
      const glm::vec3 want(float(red), float(green), float(1.0 - red));
      if ((red > 0.05 && red < 0.95) || (green > 0.05 && green < 0.95)) ++straddling;
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(vpls[i].radiance[k], want[k], 2e-3f) << "GPU VPL " << i << " channel " << k;
        EXPECT_NEAR(cpu.vpls[i].radiance[k], want[k], 2e-3f) << "CPU VPL " << i << " channel " << k;
      }
    }
    EXPECT_GE(straddling, 4);  // the edges cut through cells, off the mip levels' texel grids
  }

  // Turned by 30 degrees the cells are rotated squares in uv, averaged by 16 x 16 taps: GPU and
  // CPU agree, and both are within a tap's share of the mean a fine sampling of the square gives.
  {
    const double angle = 0.5235987755982988, scale = 0.7;
    GltfBuilder b;
    add_floor(b);
    const int img = b.push("images", {{"bufferView", b.add_view(png.data(), png.size())}, {"mimeType", "image/png"}});
    b.push("textures", {{"source", img}});
    const json info = {{"index", 0},
                       {"extensions",
                        {{"KHR_texture_transform", {{"offset", {0.3, 0.1}}, {"rotation", angle}, {"scale", {scale, scale}}}}}}};
    const int mat = b.push("materials", {{"emissiveFactor", {1.0, 1.0, 1.0}}, {"emissiveTexture", info}});
    add_quad(b, {-0.5f, 2, -0.5f}, {0.5f, 2, -0.5f}, {0.5f, 2, 0.5f}, {-0.5f, 2, 0.5f}, mat);
    const Scene s = import(b);
    LightSampling sampling = place_vpls(s, 16);
    ASSERT_EQ(sampling.vpls.size(), 16u);
    LightSampling cpu = sampling;
    fill_vpl_radiance_cpu(s, cpu);
    GpuScene gpu(s);
    gl::ProgramCache programs;
    LightSamplesPass pass;
    pass.run(programs, {s, gpu, sampling});
    const std::vector<VplRecord> vpls = read_vpls(pass, sampling.vpls.size());
    // KHR_texture_transform: uv' = offset + R(angle) S uv, R = [cos sin; -sin cos].
    const glm::dvec2 axis_u = scale / 4 * glm::dvec2(std::cos(angle), -std::sin(angle));
    const glm::dvec2 axis_v = scale / 4 * glm::dvec2(std::sin(angle), std::cos(angle));
    for (std::size_t i = 0; i < vpls.size(); ++i) {
      const glm::dvec2 c = glm::dvec2(glm::vec2(sampling.vpls[i].uv_light));
      glm::dvec3 fine(0.0);
      constexpr int kFine = 256;
      for (int j = 0; j < kFine; ++j) {
        for (int k = 0; k < kFine; ++k) {
          const glm::dvec2 p = (c + ((k + 0.5) / kFine - 0.5) * axis_u + ((j + 0.5) / kFine - 0.5) * axis_v) * double(kSize);
          const int x = ((int(std::floor(p.x)) % kSize) + kSize) % kSize, y = ((int(std::floor(p.y)) % kSize) + kSize) % kSize;
          fine += glm::dvec3(x < kEdgeX ? 1 : 0, y < kEdgeY ? 1 : 0, x < kEdgeX ? 0 : 1);
        }
      }
      fine /= double(kFine * kFine);
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(vpls[i].radiance[k], cpu.vpls[i].radiance[k], 2e-3f) << "VPL " << i << " channel " << k;
        EXPECT_NEAR(vpls[i].radiance[k], fine[k], 0.04) << "VPL " << i << " channel " << k;
      }
    }
  }
}

TEST_F(GltfRenderTest, LightSamplesPassRecomputesWhenItsInputsChangeAndOnlyThen) {
  Scene s;
  Texture t;
  t.image = Image::make_u8(8, 8);
  for (std::size_t i = 0; i < t.image.rgba8.size(); i += 4) t.image.rgba8[i] = t.image.rgba8[i + 3] = 255;  // red
  s.textures.push_back(t);
  s.add_rect_light("light", {0, 2, 0}, {0, -1, 0}, {0, 0, 1}, {1, 1}, glm::vec3(1.0f), 1.0f, 0);
  s.finalize();
  const LightSampling sampling = place_vpls(s, 16);
  ASSERT_EQ(sampling.vpls.size(), 16u);
  auto gpu = std::make_unique<GpuScene>(s);
  gl::ProgramCache programs;
  LightSamplesPass pass;
  auto first = [&] { return read_vpls(pass, sampling.vpls.size())[0].radiance; };
  pass.run(programs, {s, *gpu, sampling});
  EXPECT_NEAR(first().r, 1.0f, 1e-3f);
  EXPECT_NEAR(first().b, 0.0f, 1e-3f);
  // The same inputs again: the buffer is left as it is (a marker written into it stays).
  const VplRecord marker{glm::vec4(0.0f), glm::vec4(0.0f), glm::vec4(-7.0f), glm::vec4(0.0f)};
  glNamedBufferSubData(pass.buffer(), 0, sizeof(VplRecord), &marker);
  pass.run(programs, {s, *gpu, sampling});
  EXPECT_EQ(first().r, -7.0f);
  // The texture replaced (a new version, uploaded by sync): recomputed.
  for (std::size_t i = 0; i < s.textures[0].image.rgba8.size(); i += 4) {
    s.textures[0].image.rgba8[i] = 0;
    s.textures[0].image.rgba8[i + 2] = 255;  // blue
  }
  ++s.textures[0].version;
  gpu->sync(s);
  pass.run(programs, {s, *gpu, sampling});
  EXPECT_NEAR(first().r, 0.0f, 1e-3f);
  EXPECT_NEAR(first().b, 1.0f, 1e-3f);
  // Its emission changed: recomputed.
  s.materials[std::size_t(s.primitives[std::size_t(s.lights[0].primitive)].material)].emissive_strength = 3.0f;
  pass.run(programs, {s, *gpu, sampling});
  EXPECT_NEAR(first().b, 3.0f, 3e-3f);
  // Another GpuScene of the same scene (its texture uploaded again, perhaps under the same GL
  // name): recomputed, so a texture that replaced another is never mistaken for it.
  glNamedBufferSubData(pass.buffer(), 0, sizeof(VplRecord), &marker);
  gpu = std::make_unique<GpuScene>(s);
  pass.run(programs, {s, *gpu, sampling});
  EXPECT_NEAR(first().b, 3.0f, 3e-3f);
}

}  // namespace
}  // namespace arealight
