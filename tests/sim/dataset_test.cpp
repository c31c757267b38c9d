// Dataset generation: frame files and ground truth, shards that merge, resume, determinism.
#include "r2s2/sim/simulator.h"

#include <gtest/gtest.h>

#include <limits>

#include <filesystem>

#include "r2s2/core/dataset.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "sim/sim_test_util.h"

namespace r2s2::sim {
namespace {

using test::json;

// A small street corner: ground, a wall, a moving car, the radar.
std::string small_scene(const test::ScratchDir& dir) {
  test::GltfBuilder b;
  int asphalt = b.material("road", json{{"radar_material", "asphalt"}});
  int metal = b.material("car", json{{"radar_material", "metal"}});
  int concrete = b.material("wall", json{{"radar_material", "concrete"}});
  b.node("ground", b.ground(40, asphalt), {0, 0, 0}, {0, 0, 0, 1}, json{{"class", "road"}});
  b.node("wall", b.plate(20, 4, concrete), {-3, 2, -15}, test::facing({0.6, 0, 0.8}), json{{"class", "building"}});
  int car = b.node("car", b.plate(1.8, 1.2, metal), {2, 0.7, -12}, {0, 0, 0, 1}, json{{"class", "car"}});
  b.animate(car, "translation", {0.0f, 2.0f}, {2, 0.7f, -12, 2, 0.7f, -22});
  b.node("radar", -1, {0, 0.6, 0});
  b.write(dir.file("corner.gltf"));
  return dir.file("corner.gltf");
}

SimulationJob small_job(const test::ScratchDir& dir, const std::string& scene) {
  SimulationJob job;
  job.scene_path = scene;
  job.radar = load_radar_config(test::preset("paper-16ch"));
  job.options.trace.ray_spacing_deg = 1.0;  // keeps the test quick; the geometry tests check accuracy
  job.out_dir = dir.file("ds");
  job.frames = 4;
  job.seed = 42;
  job.threads = 2;
  return job;
}

std::vector<std::uint8_t> bytes(const std::string& path) { return read_binary_file(path); }

TEST(Dataset, FramesLabelsAndManifest) {
  test::ScratchDir dir("dataset");
  SimulationJob job = small_job(dir, small_scene(dir));
  job.options.output.paths = true;
  SimulationSummary s = run_simulation(job);
  EXPECT_EQ(s.frames_written, 4);
  DatasetManifest m = load_dataset_manifest(job.out_dir);
  ASSERT_EQ(m.frames.size(), 4u);
  EXPECT_EQ(m.frames[2].group, "corner");
  EXPECT_NEAR(m.frames[2].time_s, 2 * job.radar.waveform.frame_period_s, 1e-12);
  json prov = json::parse(m.provenance_json);
  EXPECT_EQ(prov["kind"], "simulation");
  EXPECT_EQ(prov["seed"], 42);
  EXPECT_FALSE(prov["parts"][0]["tool_version"].get<std::string>().empty());
  AdcCube cube = read_dataset_frame(job.out_dir, m, 1);
  double energy = 0;
  for (std::size_t i = 0; i < cube.size(); ++i) energy += std::norm(cube.data()[i]);
  EXPECT_GT(energy, 0.0);
  json labels = json::parse(read_text_file(dataset_labels_path(job.out_dir, 1)));
  EXPECT_EQ(labels["frame"], 1);
  ASSERT_EQ(labels["objects"].size(), 3u);
  json car;
  for (const json& o : labels["objects"])
    if (o["class"] == "car") car = o;
  ASSERT_FALSE(car.is_null());
  EXPECT_NEAR(car["velocity_mps"][2].get<double>(), -5.0, 1e-6);  // 10 m in 2 s along -Z
  EXPECT_GT(car["scatterers"].get<int>(), 0);
  EXPECT_TRUE(car["radar"]["in_fov"].get<bool>());
  EXPECT_TRUE(file_exists(job.out_dir + "/frames/000001.paths.json"));
}

TEST(Dataset, ShardsMergeAndRerunsResume) {
  test::ScratchDir dir("shards");
  const std::string scene = small_scene(dir);
  SimulationJob a = small_job(dir, scene), b = small_job(dir, scene);
  a.shard_index = 0;
  a.shard_count = 2;
  b.shard_index = 1;
  b.shard_count = 2;
  EXPECT_EQ(run_simulation(a).frames_written, 2);
  EXPECT_EQ(load_dataset_manifest(a.out_dir).frames.size(), 2u);  // the parts present so far
  EXPECT_EQ(run_simulation(b).frames_written, 2);
  DatasetManifest m = load_dataset_manifest(a.out_dir);
  ASSERT_EQ(m.frames.size(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(m.frames[static_cast<std::size_t>(i)].index, i);
  // A rerun finds everything done.
  SimulationSummary again = run_simulation(a);
  EXPECT_EQ(again.frames_written, 0);
  EXPECT_EQ(again.frames_skipped, 2);
  // An interrupted run resumes where it stopped: remove one frame's labels (its completion mark).
  std::filesystem::remove(dataset_labels_path(a.out_dir, 2));
  SimulationSummary resumed = run_simulation(a);
  EXPECT_EQ(resumed.frames_written, 1);
  EXPECT_EQ(resumed.frames_skipped, 1);
  EXPECT_EQ(merge_part_manifests(a.out_dir), 4);
  // Other settings in the same directory are refused.
  SimulationJob other = a;
  other.seed = 7;
  EXPECT_THROW(run_simulation(other), Error);
}

// Several scenes in one dataset (what the dataset builder does): each run adds its frames and its group.
TEST(Dataset, ScenesShareADatasetAndSplitByScene) {
  test::ScratchDir dir("scenes");
  const std::string scene = small_scene(dir);
  SimulationJob a = small_job(dir, scene), b = small_job(dir, scene);
  a.frames = b.frames = 2;
  a.group = "scene-a";
  b.group = "scene-b";
  b.first_index = 2;
  b.split = Split::Validation;
  run_simulation(a);
  run_simulation(b);
  DatasetManifest m = load_dataset_manifest(a.out_dir);
  ASSERT_EQ(m.frames.size(), 4u);
  EXPECT_EQ(m.frames[1].group, "scene-a");
  EXPECT_EQ(m.frames[2].group, "scene-b");
  EXPECT_EQ(m.frame_indices(Split::Validation), (std::vector<int>{2, 3}));
  EXPECT_EQ(json::parse(m.provenance_json)["parts"].size(), 2u);
}

// Shards are unsharded frames: the same frame index gives the same bytes whichever process makes it.
TEST(Dataset, ShardedFramesEqualUnshardedFrames) {
  test::ScratchDir dir("shardeq");
  const std::string scene = small_scene(dir);
  SimulationJob whole = small_job(dir, scene), part = small_job(dir, scene);
  part.out_dir = dir.file("part");
  part.shard_index = 1;
  part.shard_count = 2;
  run_simulation(whole);
  run_simulation(part);
  EXPECT_EQ(bytes(dataset_frame_path(whole.out_dir, 3)), bytes(dataset_frame_path(part.out_dir, 3)));
}

TEST(Determinism, SameSeedGivesIdenticalBytesWithOneAndTwoThreads) {
  test::ScratchDir dir("determinism");
  const std::string scene_path = small_scene(dir);
  Scene scene = Scene::load(scene_path);
  SimOptions opt;
  opt.trace.ray_spacing_deg = 0.5;
  opt.hardware.iq_imbalance = opt.hardware.dc_offset = opt.hardware.channel_errors = true;
  for (const char* name : {"paper-16ch", "awr1843-usrr"}) {
    RadarConfig radar = load_radar_config(test::preset(name));
    FrameSimulator one(scene, radar, opt, 99), two(scene, radar, opt, 99);
    FrameResult a = one.simulate(5, 0.7, 1), b = two.simulate(5, 0.7, 2);
    ASSERT_EQ(a.adc.size(), b.adc.size());
    EXPECT_EQ(std::memcmp(a.adc.data(), b.adc.data(), a.adc.size() * sizeof(cfloat)), 0) << name;
    EXPECT_EQ(a.labels_json, b.labels_json);
    ASSERT_EQ(a.paths.size(), b.paths.size());
    // A different seed changes the noise.
    FrameResult c = one.simulate(6, 0.7, 2);
    EXPECT_NE(std::memcmp(a.adc.data(), c.adc.data(), a.adc.size() * sizeof(cfloat)), 0) << name;
  }
}

// The dataset files themselves are byte-identical for 1 and 2 threads.
TEST(Determinism, DatasetFilesAreIdenticalWithOneAndTwoThreads) {
  test::ScratchDir dir("determinism_files");
  const std::string scene = small_scene(dir);
  SimulationJob one = small_job(dir, scene), two = small_job(dir, scene);
  one.frames = two.frames = 2;
  one.threads = 1;
  one.out_dir = dir.file("one");
  two.out_dir = dir.file("two");
  run_simulation(one);
  run_simulation(two);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(bytes(dataset_frame_path(one.out_dir, i)), bytes(dataset_frame_path(two.out_dir, i)));
    EXPECT_EQ(bytes(dataset_labels_path(one.out_dir, i)), bytes(dataset_labels_path(two.out_dir, i)));
  }
}

}  // namespace
}  // namespace r2s2::sim

namespace r2s2::sim {
namespace {

// Regression (issue 15): a negative or non-finite frame rate was silently replaced by the default.
TEST(Dataset, NegativeOrNonFiniteFrameRatesAreRefused) {
  test::ScratchDir dir("bad_rate");
  for (double bad : {-5.0, std::numeric_limits<double>::infinity(), std::numeric_limits<double>::quiet_NaN()}) {
    SimulationJob job = small_job(dir, small_scene(dir));
    job.frame_rate_hz = bad;
    try {
      run_simulation(job);
      ADD_FAILURE() << "frame rate " << bad << " accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("frame rate"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace r2s2::sim
