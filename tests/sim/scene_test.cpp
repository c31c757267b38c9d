// Scene loading: hierarchy and transforms, mesh forms, radar materials, animation evaluation, and clear
// errors for files the simulator cannot use.
#include "r2s2/sim/scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "r2s2/core/error.h"
#include "r2s2/sim/sim_options.h"
#include "r2s2/sim/trace.h"
#include "sim/sim_test_util.h"

namespace r2s2::sim {
namespace {

using test::json;

// Positions and velocities are evaluated in double from float key data; 1e-6 m covers the float storage
// of the test's key values (a few metres) with margin.
constexpr double kPositionTolerance_m = 1e-5;
constexpr double kVelocityTolerance_mps = 1e-5;

using test::error_of;

TEST(Scene, HierarchyAndTransformsPlaceObjects) {
  test::GltfBuilder b;
  int mat = b.material("m");
  // Parent: translated (10, 0, -5) and turned 90 deg about +Y; child box offset +2 along the parent's X,
  // scaled x3 in its own Z.
  const double s = std::sqrt(0.5);
  int parent = b.node("car", -1, {10, 0, -5}, {0, s, 0, s}, json{{"class", "car"}});
  int child = b.node("body", b.plate(1.0, 1.0, mat), {2, 0, 0}, {0, 0, 0, 1}, json(), false);
  b.doc()["nodes"][child]["scale"] = {1.0, 1.0, 3.0};
  b.child(parent, child);
  b.node("radar");
  test::ScratchDir dir("hier");
  b.write(dir.file("h.gltf"));
  Scene scene = Scene::load(dir.file("h.gltf"));
  ASSERT_EQ(scene.objects().size(), 1u);
  EXPECT_EQ(scene.objects()[0].object_class, "car");
  EXPECT_EQ(scene.triangle_count(), 2u);
  auto st = scene.object_states(0.0);
  ASSERT_EQ(st.size(), 1u);
  // Rotation +90 deg about Y maps the parent's +X to world -Z: the child's centre is at (10, 0, -7).
  EXPECT_NEAR(st[0].centre_m[0], 10.0, kPositionTolerance_m);
  EXPECT_NEAR(st[0].centre_m[2], -7.0, kPositionTolerance_m);
  // The 1 x 1 plate lies in the child's XY plane: box 1 x 1 x 0 in the object (parent) frame.
  EXPECT_NEAR(st[0].size_m[0], 1.0, kPositionTolerance_m);
  EXPECT_NEAR(st[0].size_m[1], 1.0, kPositionTolerance_m);
  EXPECT_NEAR(st[0].size_m[2], 0.0, kPositionTolerance_m);
}

TEST(Scene, MatrixNodesNonIndexedMeshesAndStripsLoad) {
  test::GltfBuilder b;
  int mat = b.material("m");
  // Non-indexed: two triangles from six vertices.
  int flat = b.mesh({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, {}, mat);
  // A strip of four vertices is two triangles.
  int strip = b.mesh({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0}, {}, mat);
  b.doc()["meshes"][strip]["primitives"][0]["mode"] = 5;
  int n1 = b.node("flat", flat);
  b.doc()["nodes"][n1].erase("translation");
  b.doc()["nodes"][n1].erase("rotation");
  b.doc()["nodes"][n1]["matrix"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 3, 4, 5, 1};
  b.node("strip", strip);
  b.node("radar");
  test::ScratchDir dir("forms");
  b.write(dir.file("f.gltf"));
  Scene scene = Scene::load(dir.file("f.gltf"));
  EXPECT_EQ(scene.triangle_count(), 4u);
  ASSERT_EQ(scene.objects().size(), 2u);  // unmarked file: every root with geometry
  auto st = scene.object_states(0.0);
  EXPECT_NEAR(st[0].centre_m[0], 3.5, kPositionTolerance_m);
  EXPECT_NEAR(st[0].centre_m[1], 4.5, kPositionTolerance_m);
  EXPECT_NEAR(st[0].centre_m[2], 5.0, kPositionTolerance_m);
  // The same scene as binary glTF.
  b.write_glb(dir.file("f.glb"));
  EXPECT_EQ(Scene::load(dir.file("f.glb")).triangle_count(), 4u);
}

TEST(Scene, RadarMaterialsFromExtrasTableAndDefault) {
  test::GltfBuilder b;
  const MaterialTable table = default_material_table();
  int by_class = b.material("a", json{{"class", "glass"}});
  int overridden = b.material("b", json{{"radar_material", "metal"}, {"roughness", 0.5}, {"relative_permittivity", 2.0}});
  int by_name = b.material("Asphalt");
  int plain = b.material("paint");
  // Flat keys at the top level of extras are read too.
  b.doc()["materials"][plain]["extras"] = {{"conductivity_s_per_m", 3.0}, {"other_tool", "ignored"}};
  for (int m : {by_class, overridden, by_name, plain}) b.node("n", b.plate(1, 1, m));
  b.node("radar");
  test::ScratchDir dir("mats");
  b.write(dir.file("m.gltf"));
  Scene scene = Scene::load(dir.file("m.gltf"));
  const auto& mats = scene.materials();
  ASSERT_EQ(mats.size(), 5u);  // four glTF materials and the default
  EXPECT_DOUBLE_EQ(mats[0].relative_permittivity, table.find("glass")->relative_permittivity);
  EXPECT_DOUBLE_EQ(mats[1].conductivity_s_per_m, table.find("metal")->conductivity_s_per_m);
  EXPECT_DOUBLE_EQ(mats[1].roughness, 0.5);
  EXPECT_DOUBLE_EQ(mats[1].relative_permittivity, 2.0);
  EXPECT_DOUBLE_EQ(mats[2].roughness, table.find("asphalt")->roughness);
  EXPECT_DOUBLE_EQ(mats[3].conductivity_s_per_m, 3.0);
  EXPECT_DOUBLE_EQ(mats[3].relative_permittivity, table.find(table.default_material)->relative_permittivity);
  EXPECT_EQ(table.default_material, "concrete");
}

TEST(Scene, BadMaterialExtrasAreClearErrors) {
  test::ScratchDir dir("badmats");
  {
    test::GltfBuilder b;
    b.node("n", b.plate(1, 1, b.material("x", json{{"radar_material", "unobtainium"}})));
    b.node("radar");
    b.write(dir.file("a.gltf"));
    std::string e = error_of([&] { Scene::load(dir.file("a.gltf")); });
    EXPECT_NE(e.find("unobtainium"), std::string::npos) << e;
    EXPECT_NE(e.find("concrete"), std::string::npos) << "lists the table: " << e;
  }
  {
    test::GltfBuilder b;
    b.node("n", b.plate(1, 1, b.material("x", json{{"roughnes", 0.3}})));
    b.node("radar");
    b.write(dir.file("b.gltf"));
    std::string e = error_of([&] { Scene::load(dir.file("b.gltf")); });
    EXPECT_NE(e.find("roughnes"), std::string::npos) << e;
  }
  {
    test::GltfBuilder b;
    b.node("n", b.plate(1, 1, b.material("x", json{{"roughness", 1.5}})));
    b.node("radar");
    b.write(dir.file("c.gltf"));
    EXPECT_NE(error_of([&] { Scene::load(dir.file("c.gltf")); }).find("roughness"), std::string::npos);
  }
}

TEST(Scene, AnimationInterpolationAndVelocities) {
  test::GltfBuilder b;
  int step = b.node("step");
  b.animate(step, "translation", {0.0f, 1.0f, 2.0f}, {0, 0, 0, 5, 0, 0, 9, 0, 0}, "STEP");
  int lin = b.node("linear");
  b.animate(lin, "translation", {1.0f, 3.0f}, {0, 0, 0, 4, -2, 0});
  // Rotation about +Y from 0 to 90 deg over [0, 1]: slerp gives constant angular speed pi/2 rad/s.
  int rot = b.node("rot");
  const float h = static_cast<float>(std::sqrt(0.5));
  b.animate(rot, "rotation", {0.0f, 1.0f}, {0, 0, 0, 1, 0, h, 0, h});
  int radar = b.node("radar", -1);
  b.child(rot, radar);
  b.doc()["scenes"][0]["nodes"].erase(b.doc()["scenes"][0]["nodes"].size() - 1);
  b.doc()["nodes"][radar]["translation"] = {0, 0, -2};  // 2 m from the rotation axis
  test::ScratchDir dir("anim");
  b.write(dir.file("a.gltf"));
  Scene scene = Scene::load(dir.file("a.gltf"));
  EXPECT_DOUBLE_EQ(scene.animation_end_s(), 3.0);
  // The radar circles the Y axis at radius 2 with omega = pi/2: speed pi, angular velocity +Y.
  Pose p = scene.radar_pose(0.5);
  const double speed = std::sqrt(p.velocity_mps[0] * p.velocity_mps[0] + p.velocity_mps[2] * p.velocity_mps[2]);
  EXPECT_NEAR(speed, kPi, kVelocityTolerance_mps);
  EXPECT_NEAR(p.angular_velocity_radps[1], kPi / 2, 1e-6);
  // At t = 0.5 the rotation is 45 deg: local -Z (0, 0, -2) maps to (-sqrt2, 0, -sqrt2).
  EXPECT_NEAR(p.position_m[0], -std::sqrt(2.0), kPositionTolerance_m);
  EXPECT_NEAR(p.position_m[2], -std::sqrt(2.0), kPositionTolerance_m);
  // Outside the key range the pose holds still.
  EXPECT_NEAR(scene.radar_pose(5.0).velocity_mps[0], 0.0, kVelocityTolerance_mps);
}

TEST(Scene, StepAndLinearSamplersThroughObjectStates) {
  test::GltfBuilder b;
  int mat = b.material("m");
  int step = b.node("step", b.plate(1, 1, mat), {0, 0, 0}, {0, 0, 0, 1}, json{{"class", "sign"}});
  b.animate(step, "translation", {0.0f, 1.0f, 2.0f}, {0, 0, 0, 5, 0, 0, 9, 0, 0}, "STEP");
  int lin = b.node("linear", b.plate(1, 1, mat), {0, 0, 0}, {0, 0, 0, 1}, json{{"class", "car"}});
  b.animate(lin, "translation", {1.0f, 3.0f}, {0, 0, 0, 4, -2, 0});
  b.node("radar");
  test::ScratchDir dir("samplers");
  b.write(dir.file("s.gltf"));
  Scene scene = Scene::load(dir.file("s.gltf"));
  auto at = [&](double t, int id) { return scene.object_states(t)[static_cast<std::size_t>(id)]; };
  EXPECT_NEAR(at(1.5, 0).centre_m[0], 5.0, kPositionTolerance_m);
  EXPECT_NEAR(at(1.5, 0).velocity_mps[0], 0.0, kVelocityTolerance_mps);  // STEP holds values: no velocity
  EXPECT_NEAR(at(0.5, 1).centre_m[0], 0.0, kPositionTolerance_m);        // before the first key
  EXPECT_NEAR(at(2.0, 1).centre_m[0], 2.0, kPositionTolerance_m);
  EXPECT_NEAR(at(2.0, 1).velocity_mps[0], 2.0, kVelocityTolerance_mps);
  EXPECT_NEAR(at(2.0, 1).velocity_mps[1], -1.0, kVelocityTolerance_mps);
  EXPECT_TRUE(scene.objects()[1].moving);
}

TEST(Scene, MalformedFilesGiveClearErrors) {
  test::ScratchDir dir("malformed");
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir.file(name)) << text;
    return dir.file(name);
  };
  {
    std::string e = error_of([&] { Scene::load(write("broken.gltf", "{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [")); });
    EXPECT_NE(e.find("broken.gltf"), std::string::npos) << e;
    EXPECT_NE(e.find("glTF"), std::string::npos) << e;
  }
  {
    test::GltfBuilder b;
    int m = b.plate(1, 1, -1);
    b.doc()["meshes"][m]["primitives"][0]["attributes"]["POSITION"] = 42;
    b.node("n", m);
    b.node("radar");
    b.write(dir.file("accessor.gltf"));
    std::string e = error_of([&] { Scene::load(dir.file("accessor.gltf")); });
    EXPECT_NE(e.find("accessor"), std::string::npos) << e;
  }
  {
    test::GltfBuilder b;
    b.node("n", b.plate(1, 1, -1));
    b.node("radar");
    json d = json::parse(b.text());
    d["buffers"][0]["uri"] = "missing.bin";
    write("buffer.gltf", d.dump());
    std::string e = error_of([&] { Scene::load(dir.file("buffer.gltf")); });
    EXPECT_NE(e.find("missing.bin"), std::string::npos) << e;
  }
  {
    test::GltfBuilder b;
    b.node("n", b.plate(1, 1, -1));
    b.node("radar");
    json d = json::parse(b.text());
    d["extensionsUsed"] = {"KHR_draco_mesh_compression"};
    d["extensionsRequired"] = {"KHR_draco_mesh_compression"};
    write("draco.gltf", d.dump());
    std::string e = error_of([&] { Scene::load(dir.file("draco.gltf")); });
    EXPECT_NE(e.find("KHR_draco_mesh_compression"), std::string::npos) << e;
  }
  {
    test::GltfBuilder b;
    int m = b.plate(1, 1, -1);
    b.doc()["accessors"][b.doc()["meshes"][m]["primitives"][0]["indices"].get<int>()]["count"] = 600;
    b.node("n", m);
    b.node("radar");
    b.write(dir.file("overrun.gltf"));
    std::string e = error_of([&] { Scene::load(dir.file("overrun.gltf")); });
    EXPECT_FALSE(e.empty());
  }
  // Regression (issue 15): a small file whose accessor claims 1e9 elements made the loader allocate 24 GB
  // before its range check. Both the position and the index accessors must fail before allocating.
  for (const char* attr : {"POSITION", "indices"}) {
    test::GltfBuilder b;
    int m = b.plate(1, 1, -1);
    const json& prim = b.doc()["meshes"][m]["primitives"][0];
    const int acc = std::string(attr) == "indices" ? prim["indices"].get<int>() : prim["attributes"]["POSITION"].get<int>();
    b.doc()["accessors"][acc]["count"] = 1000000000;
    b.node("n", m);
    b.node("radar");
    b.write(dir.file("claims.gltf"));
    std::string e = error_of([&] { Scene::load(dir.file("claims.gltf")); });
    EXPECT_NE(e.find("1000000000"), std::string::npos) << attr << ": " << e;
    EXPECT_NE(e.find("claims.gltf"), std::string::npos) << e;
  }
}

TEST(Scene, MissingRadarNodeIsAClearError) {
  test::GltfBuilder b;
  b.node("n", b.plate(1, 1, -1));
  b.node("sensor");
  test::ScratchDir dir("noradar");
  b.write(dir.file("r.gltf"));
  std::string e = error_of([&] { Scene::load(dir.file("r.gltf")); });
  EXPECT_NE(e.find("'radar'"), std::string::npos) << e;
  SceneOptions o;
  o.radar_node = "sensor";
  EXPECT_NO_THROW(Scene::load(dir.file("r.gltf"), o));
}

TEST(SimOptions, UnknownKeysAndBadValuesAreErrors) {
  EXPECT_NE(error_of([] { sim_options_from_json(R"({"trace": {"ray_spacing": 0.1}})", "o.json"); }).find("ray_spacing"),
            std::string::npos);
  EXPECT_NE(error_of([] { sim_options_from_json(R"({"trace": {"max_bounces": 0}})", "o.json"); }).find("max_bounces"),
            std::string::npos);
  EXPECT_NE(error_of([] { sim_options_from_json(R"({"hardware": {"thermal_noise": 1}})", "o.json"); }).find("thermal_noise"),
            std::string::npos);
  EXPECT_NE(error_of([] { sim_options_from_json(R"({"colour": 3})", "o.json"); }).find("colour"), std::string::npos);
  SimOptions o = sim_options_from_json(R"({"trace": {"max_bounces": 2}, "hardware": {"phase_noise": false}})", "o.json");
  EXPECT_EQ(o.trace.max_bounces, 2);
  EXPECT_FALSE(o.hardware.phase_noise);
  // Every key written back reads again to the same options.
  SimOptions r = sim_options_from_json(sim_options_to_json(o), "roundtrip");
  EXPECT_EQ(sim_options_to_json(r), sim_options_to_json(o));
}

TEST(Camera, RenderShowsObjectIdAndDepth) {
  test::GltfBuilder b;
  int mat = b.material("m", json(), {1, 0, 0, 1});
  b.node("wall", b.plate(4, 4, mat), {0, 0, -8}, {0, 0, 0, 1}, json{{"class", "wall"}});
  b.node("radar");
  test::ScratchDir dir("camera");
  b.write(dir.file("c.gltf"));
  Scene scene = Scene::load(dir.file("c.gltf"));
  Tracer tracer(scene);
  CameraOptions co;
  co.width = 64;
  co.height = 48;
  co.vertical_fov_deg = 40;
  CameraImage img = tracer.render(0.0, co);
  const std::size_t centre = 24 * 64 + 32, corner = 0;
  EXPECT_EQ(img.object_id[centre], 1.0f);
  EXPECT_NEAR(img.depth_m[centre], 8.0, 0.01);
  EXPECT_GT(img.rgb[3 * centre], img.rgb[3 * centre + 1]);  // red wall
  EXPECT_EQ(img.object_id[corner], 0.0f);                    // sky outside the 4 m wall at 8 m and 40 deg
  EXPECT_TRUE(std::isinf(img.depth_m[corner]));
}

}  // namespace
}  // namespace r2s2::sim
