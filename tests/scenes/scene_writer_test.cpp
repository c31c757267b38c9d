// glTF writer: GLB container and accessors as read back independently, .gltf variants, validation errors,
// and animation evaluation against closed forms.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "glb_reader.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/scenes/scene_description.h"

namespace r2s2::scenes {
namespace {

// Floats round-trip doubles to about 1e-7 relative; coordinates here are O(10).
constexpr double kFloatTolerance = 1e-5;
// Double arithmetic in interpolation.
constexpr double kExact = 1e-12;

SceneDescription two_triangle_scene() {
  SceneDescription s;
  SceneMaterial m;
  m.name = "plate";
  m.extras_json = R"({"radar":{"class":"metal"}})";
  s.materials.push_back(m);
  SceneMesh mesh;
  mesh.name = "quad";
  ScenePrimitive p;
  p.positions = {-1, 0, -5, 1, 0, -5, 1, 2, -5, -1, 2.5f, -5};
  p.indices = {0, 1, 2, 0, 2, 3};
  p.material = 0;
  mesh.primitives.push_back(p);
  s.meshes.push_back(mesh);
  SceneNode plate;
  plate.name = "plate";
  plate.mesh = 0;
  plate.translation = {0, 0, -10};
  plate.extras_json = R"({"r2s2":{"id":1}})";
  SceneNode radar;
  radar.name = "radar";
  s.nodes = {plate, radar};
  s.root_nodes = {0, 1};
  AnimationTrack t;
  t.node = 0;
  t.times = {0.0, 2.0};
  t.values = {0, 0, -10, 4, 0, -10};
  s.animations.push_back({"move", {t}});
  s.asset_extras_json = R"({"r2s2":{"seed":7}})";
  return s;
}

TEST(SceneWriter, GlbContainerAndAccessorsReadBack) {
  SceneDescription s = two_triangle_scene();
  std::vector<std::uint8_t> bytes = encode_glb(s);
  test::Glb g = test::parse_glb(bytes);
  EXPECT_EQ(g.doc["asset"]["version"], "2.0");
  EXPECT_EQ(g.doc["asset"]["extras"]["r2s2"]["seed"], 7);
  EXPECT_EQ(g.doc["buffers"][0]["byteLength"].get<std::size_t>(), g.bin.size());
  for (const auto& v : g.doc["bufferViews"]) {
    EXPECT_EQ(v["byteOffset"].get<std::size_t>() % 4, 0u);
    EXPECT_LE(v["byteOffset"].get<std::size_t>() + v["byteLength"].get<std::size_t>(), g.bin.size());
  }
  const auto& prim = g.doc["meshes"][0]["primitives"][0];
  const int pos = prim["attributes"]["POSITION"];
  std::vector<double> p = g.accessor(pos);
  ASSERT_EQ(p.size(), s.meshes[0].primitives[0].positions.size());
  for (std::size_t i = 0; i < p.size(); ++i) EXPECT_NEAR(p[i], s.meshes[0].primitives[0].positions[i], kFloatTolerance);
  const auto& acc = g.doc["accessors"][static_cast<std::size_t>(pos)];
  EXPECT_EQ(acc["min"], nlohmann::json::array({-1.0, 0.0, -5.0}));
  EXPECT_EQ(acc["max"], nlohmann::json::array({1.0, 2.5, -5.0}));
  EXPECT_EQ(g.doc["bufferViews"][acc["bufferView"].get<std::size_t>()]["target"], 34962);
  std::vector<double> idx = g.accessor(prim["indices"]);
  EXPECT_EQ(idx, (std::vector<double>{0, 1, 2, 0, 2, 3}));
  EXPECT_EQ(g.doc["materials"][0]["extras"]["radar"]["class"], "metal");
  EXPECT_EQ(g.doc["nodes"][1]["name"], "radar");
  std::vector<double> times, values;
  std::string interp;
  ASSERT_TRUE(g.channel(0, "translation", times, values, interp));
  EXPECT_EQ(interp, "LINEAR");
  std::vector<double> mid = test::sample_linear(times, values, 1.0, 3);
  EXPECT_NEAR(mid[0], 2.0, kFloatTolerance);
  EXPECT_NEAR(mid[2], -10.0, kFloatTolerance);
  const auto& in = g.doc["accessors"][g.doc["animations"][0]["samplers"][0]["input"].get<std::size_t>()];
  EXPECT_EQ(in["min"][0], 0.0);
  EXPECT_EQ(in["max"][0], 2.0);
}

TEST(SceneWriter, SameSceneSameBytes) { EXPECT_EQ(encode_glb(two_triangle_scene()), encode_glb(two_triangle_scene())); }

TEST(SceneWriter, GltfWithExternalAndEmbeddedBuffers) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("r2s2_writer_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  SceneDescription s = two_triangle_scene();
  test::Glb glb = test::parse_glb(encode_glb(s));
  write_gltf_scene(s, (dir / "a.gltf").string());
  auto doc = nlohmann::json::parse(read_text_file((dir / "a.gltf").string()));
  ASSERT_EQ(doc["buffers"][0]["uri"], "a.bin");
  std::vector<std::uint8_t> bin = read_binary_file((dir / "a.bin").string());
  EXPECT_EQ(bin, glb.bin);
  EXPECT_EQ(doc["accessors"], glb.doc["accessors"]);
  write_gltf_scene(s, (dir / "b.GLTF").string(), GltfWriteOptions{true});
  auto doc2 = nlohmann::json::parse(read_text_file((dir / "b.GLTF").string()));
  const std::string uri = doc2["buffers"][0]["uri"];
  EXPECT_EQ(uri.rfind("data:application/octet-stream;base64,", 0), 0u);
  EXPECT_FALSE(std::filesystem::exists(dir / "b.bin"));
  // base64 of n bytes is 4 ceil(n / 3) characters.
  EXPECT_EQ(uri.size() - std::string("data:application/octet-stream;base64,").size(), 4 * ((glb.bin.size() + 2) / 3));
  EXPECT_THROW(write_gltf_scene(s, (dir / "c.obj").string()), Error);
  std::filesystem::remove_all(dir);
}

void expect_error(const SceneDescription& s, const std::string& fragment) {
  try {
    validate_scene(s);
    ADD_FAILURE() << "no error; expected one mentioning '" << fragment << "'";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(SceneWriter, BadDescriptionsGiveClearErrors) {
  SceneDescription s = two_triangle_scene();
  s.meshes[0].primitives[0].indices[4] = 9;
  expect_error(s, "index 9 out of range");
  s = two_triangle_scene();
  s.animations[0].tracks[0].times = {1.0, 1.0};
  expect_error(s, "strictly increasing");
  s = two_triangle_scene();
  s.animations[0].tracks[0].values.pop_back();
  expect_error(s, "5 values for 2 keys");
  s = two_triangle_scene();
  s.materials[0].extras_json = "{not json";
  expect_error(s, "material 'plate': extras are not valid JSON");
  s = two_triangle_scene();
  s.nodes[0].children = {1};
  expect_error(s, "root node 'radar' has a parent");
  s = two_triangle_scene();
  s.nodes[1].rotation = {0, 0, 0, 2};
  expect_error(s, "unit quaternion");
}

TEST(SceneAnimation, InterpolationMatchesClosedForms) {
  AnimationTrack lin;
  lin.times = {1.0, 3.0};
  lin.values = {0, 0, 0, 2, 4, -6};
  std::vector<double> v = evaluate_track(lin, 1.5);
  EXPECT_NEAR(v[0], 0.5, kExact);
  EXPECT_NEAR(v[1], 1.0, kExact);
  EXPECT_NEAR(v[2], -1.5, kExact);
  EXPECT_NEAR(evaluate_track(lin, 0.0)[0], 0.0, kExact);  // clamped before the first key
  EXPECT_NEAR(evaluate_track(lin, 9.0)[0], 2.0, kExact);  // and after the last
  AnimationTrack step = lin;
  step.interpolation = AnimationInterpolation::Step;
  EXPECT_NEAR(evaluate_track(step, 2.9)[0], 0.0, kExact);
  // Cubic Hermite with zero tangents: at the midpoint the basis weights are 1/2 and 1/2.
  AnimationTrack cubic;
  cubic.interpolation = AnimationInterpolation::CubicSpline;
  cubic.times = {0.0, 2.0};
  cubic.values = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 4, 2, 0, 0, 0, 0};
  v = evaluate_track(cubic, 1.0);
  EXPECT_NEAR(v[0], 2.0, kExact);
  EXPECT_NEAR(v[1], 1.0, kExact);
  // Equal values, out-tangent b0 and in-tangent a1: p(u) = v + dt (b0 h10(u) + a1 h11(u)),
  // h10 = u^3 - 2u^2 + u, h11 = u^3 - u^2.
  const double dt = 2.0, b0 = 0.5, a1 = -0.5, u = 0.5;
  cubic.values = {0, 0, 0, 1, 1, 1, b0, 0, 0, a1, 0, 0, 1, 1, 1, 0, 0, 0};
  v = evaluate_track(cubic, u * dt);
  EXPECT_NEAR(v[0], 1.0 + dt * (b0 * (u * u * u - 2 * u * u + u) + a1 * (u * u * u - u * u)), kExact);
  EXPECT_NEAR(v[1], 1.0, kExact);
  // Slerp between identity and a rotation by theta about Y: halfway is the rotation by theta / 2.
  const double theta = 1.2;
  AnimationTrack rot;
  rot.path = AnimationPath::Rotation;
  rot.times = {0.0, 1.0};
  rot.values = {0, 0, 0, 1, 0, std::sin(theta / 2), 0, std::cos(theta / 2)};
  v = evaluate_track(rot, 0.5);
  EXPECT_NEAR(v[1], std::sin(theta / 4), kExact);
  EXPECT_NEAR(v[3], std::cos(theta / 4), kExact);
}

TEST(SceneAnimation, WorldMatrixComposesParents) {
  SceneDescription s;
  SceneNode parent, child;
  parent.name = "parent";
  parent.translation = {1, 0, 0};
  parent.rotation = {0, std::sin(M_PI / 4), 0, std::cos(M_PI / 4)};  // 90 deg about +Y: +X goes to -Z
  parent.children = {1};
  child.name = "child";
  child.translation = {2, 0, 0};
  s.nodes = {parent, child};
  s.root_nodes = {0};
  AnimationTrack t;
  t.node = 0;
  t.times = {0.0, 1.0};
  t.values = {1, 0, 0, 1, 0, -10};
  s.animations.push_back({"a", {t}});
  auto m = node_matrix_at(s, 1, 0.5);
  EXPECT_NEAR(m[12], 1.0, kExact);
  EXPECT_NEAR(m[13], 0.0, kExact);
  EXPECT_NEAR(m[14], -5.0 - 2.0, kExact);
  EXPECT_EQ(find_node(s, "child"), 1);
  EXPECT_EQ(find_node(s, "nobody"), -1);
}

}  // namespace
}  // namespace r2s2::scenes
