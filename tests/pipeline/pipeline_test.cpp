// Generated scenes through the simulator: a simulated urban frame is not sparse, the material classes
// match the simulator's table, and whole datasets split by scene, shard and resume.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <cstdio>
#include <cstdlib>

#include "r2s2/core/dataset.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/range_doppler.h"
#include "r2s2/pipeline/procedural_dataset.h"
#include "r2s2/scenes/procedural_scene.h"
#include "r2s2/sim/scene.h"
#include "r2s2/sim/simulator.h"

namespace r2s2::pipeline {

using namespace r2s2::scenes;
using namespace r2s2::sim;

namespace {

std::string source_dir() { return R2S2_SOURCE_DIR; }

std::filesystem::path temp_dir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("r2s2_pipeline_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

// Channel-0 range-Doppler power of one simulated frame, and the thermal-noise level per cell estimated from
// its lower decile: noise power in a cell is exponential with mean mu, whose 10th percentile is
// mu ln(10/9). Occupied cells then make the estimate high, never low, so occupancy is not overstated.
struct RdStats {
  std::size_t cells = 0, occupied = 0;
  int range_bins = 0, occupied_range_bins = 0;  // range bins holding at least one occupied cell
  double noise = 0;
};

RdStats simulate_occupancy(const SceneDescription& description, const std::string& path, double time_s) {
  write_gltf_scene(description, path);
  Scene scene = Scene::load(path);
  RadarConfig radar = load_radar_config(source_dir() + "/configs/radars/paper-16ch.json");
  FrameSimulator sim(scene, radar, SimOptions{}, 5);
  FrameResult frame = sim.simulate(1, time_s, 2);
  RangeDopplerProcessor proc(radar);
  RangeDopplerCube rd = proc.process(frame.adc);
  const int R = proc.range_bins(), D = proc.doppler_bins();
  std::vector<double> power;
  for (int r = 1; r < R; ++r)  // bin 0 holds the ADC's DC
    for (int d = 0; d < D; ++d) power.push_back(std::norm(rd(0, r, d)));
  std::vector<double> sorted = power;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 10), sorted.end());
  RdStats s;
  s.noise = sorted[sorted.size() / 10] / std::log(10.0 / 9.0);
  // 10 dB over the mean noise: pure noise exceeds it with probability exp(-10) = 4.5e-5 per cell.
  constexpr double kOccupiedOverNoise = 10.0;
  s.cells = power.size();
  s.range_bins = R - 1;
  for (int r = 0; r < R - 1; ++r) {
    bool any = false;
    for (int d = 0; d < D; ++d) {
      const bool occupied = power[static_cast<std::size_t>(r * D + d)] > kOccupiedOverNoise * s.noise;
      s.occupied += occupied;
      any |= occupied;
    }
    s.occupied_range_bins += any;
  }
  return s;
}

TEST(SimulatedScene, UrbanFrameIsNotSparse) {
  const auto dir = temp_dir("dense");
  ProceduralSceneOptions o;
  o.kind = SceneKind::Urban;
  o.seed = 2;
  o.duration_s = 2.0;
  o.ego_speed_mps = 8.0;
  RdStats urban = simulate_occupancy(generate_procedural_scene(o).scene, (dir / "urban.glb").string(), 0.5);
  // The sparse reference: the same radar facing one metal plate.
  SceneDescription plate;
  plate.materials.push_back({"plate", {0.7, 0.7, 0.7, 1}, 1, 0.3, false, R"({"radar_material":"metal"})"});
  ScenePrimitive p;
  p.positions = {-0.5f, 0.0f, -20.0f, 0.5f, 0.0f, -20.0f, 0.5f, 1.0f, -20.0f, -0.5f, 1.0f, -20.0f};
  p.indices = {0, 1, 2, 0, 2, 3};
  p.material = 0;
  plate.meshes.push_back({"plate", {p}});
  SceneNode pn, rn;
  pn.name = "plate";
  pn.mesh = 0;
  rn.name = "radar";
  rn.translation = {0, 0.5, 0};
  plate.nodes = {pn, rn};
  plate.root_nodes = {0, 1};
  RdStats sparse = simulate_occupancy(plate, (dir / "plate.glb").string(), 0.5);
  const double fraction = static_cast<double>(urban.occupied) / static_cast<double>(urban.cells);
  std::cout << "urban frame: " << urban.occupied << " of " << urban.cells << " range-Doppler cells occupied ("
            << 100 * fraction << " %), " << urban.occupied_range_bins << " of " << urban.range_bins
            << " range bins; single plate: " << sparse.occupied << " cells\n";
  // Real streets fill the range-Doppler map (the paper's argument against sparsity priors): returns at
  // most ranges, hundreds of occupied cells, far more than any sparse scene. Seeds 1-6 of this kind give
  // 7-12 % of the cells and 62-93 % of the range bins; a single plate gives 0.25 % of the cells.
  constexpr double kMinOccupiedFraction = 0.05;
  constexpr double kMinOccupiedRangeFraction = 0.5;
  constexpr double kMinRatioToSingleTarget = 10.0;
  EXPECT_GT(fraction, kMinOccupiedFraction);
  EXPECT_GT(urban.occupied_range_bins, kMinOccupiedRangeFraction * urban.range_bins);
  EXPECT_GT(static_cast<double>(urban.occupied),
            kMinRatioToSingleTarget * static_cast<double>(std::max<std::size_t>(sparse.occupied, 1)));
  std::filesystem::remove_all(dir);
}

TEST(SimulatedScene, MaterialClassesAreTheSimulatorsTable) {
  MaterialTable table = default_material_table();
  for (const auto& c : radar_material_classes()) {
    const RadarMaterial* m = table.find(c.name);
    ASSERT_NE(m, nullptr) << c.name << " is not in scenes/reference/materials.json";
    // The drawn ranges bracket the table's nominal values.
    EXPECT_GE(m->relative_permittivity, c.relative_permittivity.min) << c.name;
    EXPECT_LE(m->relative_permittivity, c.relative_permittivity.max) << c.name;
    EXPECT_GE(m->conductivity_s_per_m, c.conductivity_s_per_m.min) << c.name;
    EXPECT_LE(m->conductivity_s_per_m, c.conductivity_s_per_m.max) << c.name;
    EXPECT_GE(m->roughness, c.roughness.min) << c.name;
    EXPECT_LE(m->roughness, c.roughness.max) << c.name;
    EXPECT_GE(m->specular_lobe_deg, c.specular_lobe_deg.min) << c.name;
    EXPECT_LE(m->specular_lobe_deg, c.specular_lobe_deg.max) << c.name;
  }
  // And a generated scene loads with every material resolved from its extras.
  const auto dir = temp_dir("materials");
  ProceduralSceneOptions o;
  o.duration_s = 1.0;
  ProceduralScene s = generate_procedural_scene(o);
  write_gltf_scene(s.scene, (dir / "u.glb").string());
  Scene scene = Scene::load((dir / "u.glb").string());
  ASSERT_GE(scene.materials().size(), s.scene.materials.size());
  for (std::size_t i = 0; i < s.scene.materials.size(); ++i) {
    const auto extras = nlohmann::json::parse(s.scene.materials[i].extras_json);
    EXPECT_DOUBLE_EQ(scene.materials()[i].relative_permittivity, extras["relative_permittivity"].get<double>());
    EXPECT_DOUBLE_EQ(scene.materials()[i].roughness, extras["roughness"].get<double>());
  }
  std::filesystem::remove_all(dir);
}

ProceduralDatasetJob small_job(const std::string& out, int shard_index, int shard_count) {
  ProceduralDatasetJob job;
  job.scenes = 3;
  job.frames_per_scene = 2;
  job.radar = load_radar_config(source_dir() + "/configs/radars/paper-16ch.json");
  job.options.trace.ray_spacing_deg = 2.0;  // coarse rays keep the test quick
  job.options.trace.max_bounces = 1;
  job.out_dir = out;
  job.seed = 9;
  job.validation_fraction = 0.34;
  job.shard_index = shard_index;
  job.shard_count = shard_count;
  job.threads = 2;
  return job;
}

TEST(SimulatedScene, DatasetSplitsBySceneShardsAndResumes) {
  const auto dir = temp_dir("dataset");
  const std::string whole = (dir / "whole").string(), sharded = (dir / "sharded").string();
  ProceduralDatasetSummary s = build_procedural_dataset(small_job(whole, 0, 1));
  EXPECT_EQ(s.frames_written, 6);
  EXPECT_EQ(s.scenes_written, 3);
  ASSERT_EQ(s.validation_scenes.size(), 1u);
  DatasetManifest m = load_dataset_manifest(whole);
  ASSERT_EQ(m.frames.size(), 6u);
  std::map<std::string, std::set<Split>> splits;
  for (const auto& f : m.frames) splits[f.group].insert(f.split);
  EXPECT_EQ(splits.size(), 3u);
  int val_groups = 0;
  for (const auto& [g, set] : splits) {
    EXPECT_EQ(set.size(), 1u) << g << " has frames in two splits";
    val_groups += set.count(Split::Validation) ? 1 : 0;
  }
  EXPECT_EQ(val_groups, 1);
  const auto index = nlohmann::json::parse(read_text_file(whole + "/scenes/index.json"));
  ASSERT_EQ(index["scenes"].size(), 3u);
  EXPECT_EQ(index["scenes"][0]["kind"], "urban");
  EXPECT_EQ(index["scenes"][1]["kind"], "highway");
  // Rerun: nothing to do.
  ProceduralDatasetSummary again = build_procedural_dataset(small_job(whole, 0, 1));
  EXPECT_EQ(again.frames_written, 0);
  EXPECT_EQ(again.frames_skipped, 6);
  EXPECT_EQ(again.scenes_reused, 3);
  // Two shards give the same frames, bit for bit.
  build_procedural_dataset(small_job(sharded, 0, 2));
  build_procedural_dataset(small_job(sharded, 1, 2));
  DatasetManifest ms = load_dataset_manifest(sharded);
  ASSERT_EQ(ms.frames.size(), 6u);
  for (int i = 0; i < 6; ++i)
    EXPECT_EQ(read_binary_file(dataset_frame_path(whole, i)), read_binary_file(dataset_frame_path(sharded, i))) << i;
  std::filesystem::remove_all(dir);
}

// One device per dataset: every part (scene) records the same draw, the manifest carries it, and it is what
// dataset_device gives for the seed. The per-scene option gives each scene its own draw and no shared one.
TEST(SimulatedScene, DatasetSharesOneDeviceDrawUnlessPerScene) {
  const auto dir = temp_dir("device");
  ProceduralDatasetJob job = small_job((dir / "one").string(), 0, 1);
  job.scenes = 2;
  job.frames_per_scene = 2;
  job.radar.waveform.chirp_loops_per_frame = 16;  // fewer chirps: a quicker test, same device physics
  build_procedural_dataset(job);
  const DatasetManifest m = load_dataset_manifest(job.out_dir);
  ASSERT_EQ(m.frames.size(), 4u);
  const auto prov = nlohmann::json::parse(m.provenance_json);
  ASSERT_TRUE(prov.contains("device"));
  const DeviceDraw expected = dataset_device(job);
  EXPECT_EQ(prov["device"], nlohmann::json::parse(device_draw_json(expected)));
  EXPECT_EQ(prov["device"]["seed"].get<std::uint64_t>(), device_seed(job.seed));
  const std::size_t C = static_cast<std::size_t>(job.radar.num_virtual_channels());
  ASSERT_EQ(prov["device"]["channel_gains_db"].size(), C);
  ASSERT_EQ(prov["device"]["channel_phases_deg"].size(), C);
  double spread = 0;
  for (std::size_t c = 1; c < C; ++c)
    spread = std::max(spread, std::abs(expected.channel_phases_deg[c] - expected.channel_phases_deg[0]));
  EXPECT_GT(spread, 0.0);  // a real draw, not all zeros
  ASSERT_EQ(prov["parts"].size(), 2u);
  for (const auto& part : prov["parts"]) EXPECT_EQ(part["device"], prov["device"]);
  EXPECT_EQ(prov["preprocessing"]["tdm_disambiguation"], true);
  // Same seed, same draw; another seed, another draw.
  EXPECT_EQ(device_draw_json(dataset_device(job)), device_draw_json(expected));
  ProceduralDatasetJob other = job;
  other.seed = job.seed + 1;
  EXPECT_NE(device_draw_json(dataset_device(other)), device_draw_json(expected));
  // A measured device (r2s2 fit-hardware's explicit lists) is the device as given.
  ProceduralDatasetJob fitted = job;
  fitted.options.hardware.channel_gains_db.assign(C, 0.25);
  fitted.options.hardware.channel_phases_deg.assign(C, -4.0);
  const DeviceDraw f = dataset_device(fitted);
  EXPECT_EQ(f.channel_gains_db, fitted.options.hardware.channel_gains_db);
  EXPECT_EQ(f.channel_phases_deg, fitted.options.hardware.channel_phases_deg);

  ProceduralDatasetJob per_scene = job;
  per_scene.out_dir = (dir / "per-scene").string();
  per_scene.frames_per_scene = 1;
  per_scene.device_errors = DeviceErrors::PerScene;
  build_procedural_dataset(per_scene);
  const auto ps = nlohmann::json::parse(load_dataset_manifest(per_scene.out_dir).provenance_json);
  EXPECT_FALSE(ps.contains("device"));
  ASSERT_EQ(ps["parts"].size(), 2u);
  EXPECT_NE(ps["parts"][0]["device"]["channel_phases_deg"], ps["parts"][1]["device"]["channel_phases_deg"]);
  EXPECT_NE(ps["parts"][0]["device"]["channel_phases_deg"], prov["device"]["channel_phases_deg"]);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace r2s2::pipeline

namespace r2s2::pipeline {
namespace {

// FNV-1a 64 of a file's bytes, as hex.
std::string file_digest(const std::filesystem::path& p) {
  const std::vector<std::uint8_t> bytes = read_binary_file(p.string());
  std::uint64_t h = 1469598103934665603ull;
  for (std::uint8_t b : bytes) h = (h ^ b) * 1099511628211ull;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

// A fixed-seed `r2s2 dataset` (3 procedural scenes x 2 frames) is pinned file by file: the generated scenes,
// every ADC cube and every label file must keep their bytes across refactors. The manifests are left out
// because they record the output path. After an intended change of the output, regenerate the digests with
// R2S2_UPDATE_GOLDEN=1 and say why in the commit.
TEST(Pipeline, FixedSeedDatasetBytesArePinned) {
  const auto dir = temp_dir("pinned");
  build_procedural_dataset(small_job((dir / "ds").string(), 0, 1));
  nlohmann::ordered_json got;
  std::vector<std::filesystem::path> files;
  for (const char* sub : {"scenes", "frames"})
    for (const auto& e : std::filesystem::directory_iterator(dir / "ds" / sub))
      if (e.path().extension() == ".glb" || e.path().extension() == ".npy" ||
          e.path().filename().string().find(".labels.json") != std::string::npos)
        files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const auto& f : files) got[f.parent_path().filename().string() + "/" + f.filename().string()] = file_digest(f);
  const std::string golden = source_dir() + "/tests/pipeline/golden/small_dataset_digests.json";
  if (std::getenv("R2S2_UPDATE_GOLDEN")) write_text_atomic(golden, got.dump(1) + "\n");
  ASSERT_TRUE(file_exists(golden)) << golden << " is missing (R2S2_UPDATE_GOLDEN=1 writes it)";
  const auto want = nlohmann::ordered_json::parse(read_text_file(golden));
  EXPECT_EQ(got.size(), 3u + 6u + 6u);  // 3 scenes, 6 cubes, 6 label files
  for (auto it = want.begin(); it != want.end(); ++it) {
    ASSERT_TRUE(got.contains(it.key())) << it.key() << " was not written";
    EXPECT_EQ(got[it.key()], it.value()) << it.key() << " changed";
  }
  EXPECT_EQ(got.size(), want.size());
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace r2s2::pipeline
