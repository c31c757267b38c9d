// Bad input to the simulator (issue "Reliability"): each case is refused with a message that names the file
// or setting and says what was expected, and nothing is written or silently dropped.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "r2s2/core/dataset.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/sim/sim_options.h"
#include "r2s2/sim/simulator.h"
#include "r2s2/sim/trace.h"
#include "sim/sim_test_util.h"

namespace r2s2::sim {
namespace {

using test::json;
namespace fs = std::filesystem;

// A wall in front of the radar; `radar_scale` scales the radar node (0 = degenerate).
std::string wall_scene(const test::ScratchDir& dir, const std::string& name, double radar_scale = 1.0) {
  test::GltfBuilder b;
  const int concrete = b.material("wall", json{{"radar_material", "concrete"}});
  b.node("wall", b.plate(8, 3, concrete), {0, 0, -10}, {0, 0, 0, 1}, json{{"class", "building"}});
  const int radar = b.node("radar", -1, {0, 0, 0});
  if (radar_scale != 1.0) b.doc()["nodes"][radar]["scale"] = {radar_scale, radar_scale, radar_scale};
  b.write(dir.file(name));
  return dir.file(name);
}

SimulationJob job_for(const test::ScratchDir& dir, const std::string& scene) {
  SimulationJob job;
  job.scene_path = scene;
  job.radar = load_radar_config(test::preset("paper-16ch"));
  job.options.trace.ray_spacing_deg = 2.0;  // a handful of rays: these tests check refusals, not physics
  job.options.hardware.thermal_noise = false;
  job.out_dir = dir.file("ds");
  job.frames = 2;
  job.seed = 7;
  job.threads = 1;
  return job;
}

using test::error_of;

TEST(SimBadInput, TinyRaySpacingIsRefusedBeforeAllocating) {
  test::ScratchDir dir("tiny_spacing");
  SimulationJob job = job_for(dir, wall_scene(dir, "wall.gltf"));
  job.options.trace.ray_spacing_deg = 1e-9;  // ~1e23 rays: overflowed an int and traced nothing
  const std::string msg = error_of([&] { run_simulation(job); });
  EXPECT_NE(msg.find("ray_spacing_deg"), std::string::npos) << msg;
  EXPECT_NE(msg.find("kMaxPrimaryRays"), std::string::npos) << msg;
  EXPECT_FALSE(file_exists(dataset_frame_path(job.out_dir, 0)));
}

TEST(SimBadInput, HugeCameraIsRefusedByTheOptionsReader) {
  const std::string text = R"({"output": {"camera": true, "camera_width": 100000, "camera_height": 100000}})";
  const std::string msg = error_of([&] { sim_options_from_json(text, "opts.json"); });
  EXPECT_NE(msg.find("opts.json"), std::string::npos) << msg;
  EXPECT_NE(msg.find("kMaxCameraPixels"), std::string::npos) << msg;
  // 2^40 does not fit the int it is read into; it used to wrap silently.
  const std::string wrap = error_of([&] { sim_options_from_json(R"({"output": {"camera_width": 1099511627776}})", "o.json"); });
  EXPECT_NE(wrap.find("camera_width"), std::string::npos) << wrap;
  EXPECT_NE(wrap.find("outside the range"), std::string::npos) << wrap;
}

TEST(SimBadInput, RadarNodeScaledToZeroIsRefused) {
  test::ScratchDir dir("zero_scale");
  SimulationJob job = job_for(dir, wall_scene(dir, "flat.gltf", 0.0));
  const std::string msg = error_of([&] { run_simulation(job); });
  EXPECT_NE(msg.find("flat.gltf"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'radar'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("singular"), std::string::npos) << msg;
}

TEST(SimBadInput, RerunWithTheSameSceneSpelledDifferentlyResumes) {
  test::ScratchDir dir("spelling");
  const std::string scene = wall_scene(dir, "wall.gltf");
  SimulationJob job = job_for(dir, scene);
  EXPECT_EQ(run_simulation(job).frames_written, 2);
  // The same file through "." and ".." is the same scene: a resume, not "different settings".
  job.scene_path = dir.path() + "/./sub/../wall.gltf";
  fs::create_directories(dir.file("sub"));
  const SimulationSummary again = run_simulation(job);
  EXPECT_EQ(again.frames_written, 0);
  EXPECT_EQ(again.frames_skipped, 2);
}

TEST(SimBadInput, PartWrittenWithARelativeScenePathResumes) {
  test::ScratchDir dir("relative_part");
  SimulationJob job = job_for(dir, wall_scene(dir, "wall.gltf"));
  run_simulation(job);
  // Parts written before paths were stored canonically hold the path as the user gave it.
  std::vector<std::string> parts;
  for (const auto& e : fs::directory_iterator(job.out_dir + "/manifests")) parts.push_back(e.path().string());
  ASSERT_EQ(parts.size(), 1u);
  const std::string part = parts[0];
  json doc = json::parse(read_text_file(part));
  doc["provenance"]["scene"] = fs::relative(job.scene_path, fs::current_path()).string();
  ASSERT_NE(doc["provenance"]["scene"].get<std::string>().front(), '/');
  write_text_atomic(part, doc.dump(2));
  const SimulationSummary again = run_simulation(job);
  EXPECT_EQ(again.frames_written, 0);
  EXPECT_EQ(again.frames_skipped, 2);
}

TEST(SimBadInput, RerunWithOtherSettingsSaysWhichSettingDiffers) {
  test::ScratchDir dir("which_setting");
  SimulationJob job = job_for(dir, wall_scene(dir, "wall.gltf"));
  run_simulation(job);
  job.seed = 8;
  job.options.trace.max_bounces = 2;
  const std::string msg = error_of([&] { run_simulation(job); });
  EXPECT_NE(msg.find("seed: 7 in the existing part, 8 in this run"), std::string::npos) << msg;
  EXPECT_NE(msg.find("options.trace.max_bounces"), std::string::npos) << msg;
  EXPECT_NE(msg.find(".shard-0000-of-0001.json"), std::string::npos) << msg;
}

TEST(SimBadInput, TornFrameIsSimulatedAgainOnRerun) {
  test::ScratchDir dir("torn");
  SimulationJob job = job_for(dir, wall_scene(dir, "wall.gltf"));
  run_simulation(job);
  const std::string frame = dataset_frame_path(job.out_dir, 1);
  const std::vector<std::uint8_t> whole = read_binary_file(frame);
  fs::resize_file(frame, whole.size() / 2);  // e.g. an interrupted copy of the dataset
  const SimulationSummary again = run_simulation(job);
  EXPECT_EQ(again.frames_written, 1);
  EXPECT_EQ(again.frames_skipped, 1);
  EXPECT_EQ(read_binary_file(frame), whole);  // same seed, same frame
}

TEST(SimBadInput, SecondSceneAtTheSameIndicesIsRefusedBeforeWriting) {
  test::ScratchDir dir("collision");
  SimulationJob first = job_for(dir, wall_scene(dir, "a.gltf"));
  run_simulation(first);
  const std::vector<std::uint8_t> frame0 = read_binary_file(dataset_frame_path(first.out_dir, 0));
  SimulationJob second = job_for(dir, wall_scene(dir, "b.gltf"));
  second.group = "b";
  const std::string msg = error_of([&] { run_simulation(second); });
  EXPECT_NE(msg.find("frames 0..1 are already claimed"), std::string::npos) << msg;
  EXPECT_NE(msg.find("--first-index 2"), std::string::npos) << msg;
  EXPECT_FALSE(file_exists(first.out_dir + "/manifests/b.shard-0000-of-0001.json"));
  EXPECT_EQ(read_binary_file(dataset_frame_path(first.out_dir, 0)), frame0);
  // The remedy works: after the first scene's indices, the second scene joins the dataset.
  second.first_index = 2;
  run_simulation(second);
  EXPECT_EQ(load_dataset_manifest(first.out_dir).frames.size(), 4u);
}

TEST(SimBadInput, EmptyShardIsRefused) {
  test::ScratchDir dir("empty_shard");
  SimulationJob job = job_for(dir, wall_scene(dir, "wall.gltf"));
  job.frames = 1;
  job.shard_index = 1;
  job.shard_count = 2;
  const std::string msg = error_of([&] { run_simulation(job); });
  EXPECT_NE(msg.find("holds no frame"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(job.out_dir));
}

TEST(SimBadInput, DirectoryGivenAsSceneIsNamed) {
  test::ScratchDir dir("dir_scene");
  SimulationJob job = job_for(dir, dir.path());
  const std::string msg = error_of([&] { run_simulation(job); });
  EXPECT_NE(msg.find(dir.path() + ": is a directory, expected a file"), std::string::npos) << msg;
}

TEST(SimBadInput, MergeConflictNamesBothPartManifests) {
  test::ScratchDir dir("merge_conflict");
  SimulationJob job = job_for(dir, wall_scene(dir, "wall.gltf"));
  run_simulation(job);
  // A part copied by hand under another name claims the same frames.
  fs::copy_file(job.out_dir + "/manifests/wall.shard-0000-of-0001.json", job.out_dir + "/manifests/copy.json");
  const std::string msg = error_of([&] { merge_part_manifests(job.out_dir); });
  EXPECT_NE(msg.find("copy.json"), std::string::npos) << msg;
  EXPECT_NE(msg.find("wall.shard-0000-of-0001.json"), std::string::npos) << msg;
  EXPECT_NE(msg.find("--first-index"), std::string::npos) << msg;
}

}  // namespace
}  // namespace r2s2::sim
