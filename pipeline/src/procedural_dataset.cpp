// Whole synthetic datasets: scene generation, simulation and the split by scene.
#include "r2s2/pipeline/procedural_dataset.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <numeric>

#include "r2s2/core/constants.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/sim/simulator.h"

namespace r2s2::pipeline {

using namespace r2s2::scenes;
using namespace r2s2::sim;

namespace {

std::uint64_t mix(std::uint64_t seed, std::uint64_t value) {
  std::uint64_t z = seed ^ (value + 0x9E3779B97F4A7C15ull + (seed << 6) + (seed >> 2));
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

std::string scene_group(int index, SceneKind kind) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "scene-%04d-%s", index, scene_kind_name(kind).c_str());
  return buf;
}

// Uniform in [0, 1) from a counter stream of the device seed.
double device_uniform(std::uint64_t seed, std::uint64_t purpose) {
  return static_cast<double>(mix_seed(mix_seed(seed, 0x64657669ull), purpose) >> 11) * (1.0 / 9007199254740992.0);
}

}  // namespace

std::string device_errors_name(DeviceErrors mode) { return mode == DeviceErrors::PerScene ? "per-scene" : "per-dataset"; }

DeviceErrors parse_device_errors(const std::string& name) {
  if (name == "per-dataset") return DeviceErrors::PerDataset;
  if (name == "per-scene") return DeviceErrors::PerScene;
  throw Error("device errors '" + name + "': use per-dataset or per-scene");
}

DeviceDraw dataset_device(const ProceduralDatasetJob& job) {
  const HardwareOptions& given = job.options.hardware;
  const std::uint64_t seed = device_seed(job.seed);
  HardwareOptions h;
  h.channel_errors = false;
  if (!given.channel_gains_db.empty() || !given.channel_phases_deg.empty()) {
    h.channel_gains_db = given.channel_gains_db;  // a measured device overrides any draw
    h.channel_phases_deg = given.channel_phases_deg;
  } else if (job.options.scene_hardware) {
    const SceneRanges r = job.scene.ranges ? *job.scene.ranges
                                           : default_scene_ranges(job.kinds.empty() ? SceneKind::Urban : job.kinds[0]);
    h.channel_errors = true;
    h.channel_gain_error_db = r.channel_gain_error_db.min +
                              (r.channel_gain_error_db.max - r.channel_gain_error_db.min) * device_uniform(seed, 1);
    h.channel_phase_error_deg = r.channel_phase_error_deg.min +
                                (r.channel_phase_error_deg.max - r.channel_phase_error_deg.min) * device_uniform(seed, 2);
  } else if (given.channel_errors) {
    h.channel_errors = true;
    h.channel_gain_error_db = given.channel_gain_error_db;
    h.channel_phase_error_deg = given.channel_phase_error_deg;
  }
  return resolve_device(job.radar, h, seed);
}

std::vector<bool> validation_scene_mask(int scenes, double fraction, std::uint64_t seed) {
  if (scenes < 0) throw Error("dataset: scene count must not be negative");
  if (!(fraction >= 0 && fraction <= 1)) throw Error("dataset: validation fraction must lie in [0, 1]");
  std::vector<bool> mask(static_cast<std::size_t>(scenes), false);
  int n_val = static_cast<int>(std::lround(scenes * fraction));
  if (scenes >= 2 && fraction > 0) n_val = std::max(n_val, 1);
  if (fraction < 1) n_val = std::min(n_val, scenes - 1);  // keep a training scene
  std::vector<int> order(static_cast<std::size_t>(scenes));
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    const std::uint64_t ha = mix(seed, static_cast<std::uint64_t>(a)), hb = mix(seed, static_cast<std::uint64_t>(b));
    return ha != hb ? ha < hb : a < b;
  });
  for (int i = 0; i < n_val; ++i) mask[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])] = true;
  return mask;
}

ProceduralDatasetSummary build_procedural_dataset(const ProceduralDatasetJob& job) {
  using nlohmann::json;
  const auto start = std::chrono::steady_clock::now();
  if (job.kinds.empty()) throw Error("dataset: at least one scene kind is needed");
  if (job.scenes < 1) throw Error("dataset: --scenes must be at least 1");
  if (job.frames_per_scene < 1) throw Error("dataset: --frames-per-scene must be at least 1");
  if (job.shard_count < 1 || job.shard_index < 0 || job.shard_index >= job.shard_count)
    throw Error("dataset: shard must be i/n with 0 <= i < n");
  if (job.out_dir.empty()) throw Error("dataset: an output directory is needed");
  if (static_cast<long long>(job.scenes) * job.frames_per_scene > kMaxFrameIndex)
    throw Error("dataset: more than " + std::to_string(kMaxFrameIndex) +
                " frames do not fit the dataset's 6-digit frame names");
  if (!std::isfinite(job.frame_rate_hz) || job.frame_rate_hz < 0)
    throw Error("dataset: frame rate " + std::to_string(job.frame_rate_hz) + " Hz must be positive (0 = the radar's frame period)");
  const double rate = job.frame_rate_hz > 0 ? job.frame_rate_hz
                      : job.radar.waveform.frame_period_s > 0 ? 1.0 / job.radar.waveform.frame_period_s
                                                              : 10.0;
  // The animation covers every frame time, plus one frame period of margin.
  const double duration = std::max(1.0, (job.frames_per_scene + 1) / rate);
  const std::vector<bool> validation = validation_scene_mask(job.scenes, job.validation_fraction, job.seed);
  const std::string scene_dir = job.out_dir + "/scenes";
  make_directories(scene_dir);
  // One device for every scene: its errors become explicit per-channel values, the scenes' own draws are off.
  SimOptions options = job.options;
  if (job.device_errors == DeviceErrors::PerDataset) {
    const DeviceDraw device = dataset_device(job);
    options.hardware.channel_errors = false;
    options.hardware.channel_gains_db = device.channel_gains_db;
    options.hardware.channel_phases_deg = device.channel_phases_deg;
    options.scene_channel_errors = false;
  }

  ProceduralDatasetSummary summary;
  json index = json::array();
  int total = 0;
  for (int i = 0; i < job.scenes; ++i)
    for (int f = 0; f < job.frames_per_scene; ++f)
      if ((i * job.frames_per_scene + f) % job.shard_count == job.shard_index) ++total;
  int done_before = 0, skipped_before = 0;
  for (int i = 0; i < job.scenes; ++i) {
    const SceneKind kind = job.kinds[static_cast<std::size_t>(i) % job.kinds.size()];
    const std::string group = scene_group(i, kind);
    ProceduralSceneOptions so = job.scene;
    so.kind = kind;
    so.ranges.reset();
    if (job.scene.ranges && job.scene.kind == kind) so.ranges = job.scene.ranges;
    so.seed = derive_scene_seed(job.seed, scene_kind_name(kind), i);
    so.duration_s = duration;
    const std::string file = group + ".glb";
    const std::string path = scene_dir + "/" + file;
    const int first = i * job.frames_per_scene;
    index.push_back({{"scene", i}, {"kind", scene_kind_name(kind)}, {"seed", so.seed}, {"file", "scenes/" + file},
                     {"group", group}, {"split", validation[static_cast<std::size_t>(i)] ? "val" : "train"},
                     {"first_frame", first}, {"frames", job.frames_per_scene}, {"duration_s", duration}});
    if (validation[static_cast<std::size_t>(i)]) summary.validation_scenes.push_back(i);
    bool mine = false;
    for (int f = 0; f < job.frames_per_scene && !mine; ++f) mine = (first + f) % job.shard_count == job.shard_index;
    if (!mine) continue;

    const std::vector<std::uint8_t> bytes = encode_glb(generate_procedural_scene(so).scene);
    if (file_exists(path)) {
      if (read_binary_file(path) != bytes)
        throw Error(path + ": exists but differs from the scene this dataset seed gives (settings or version changed); "
                    "use a new output directory");
      ++summary.scenes_reused;
    } else {
      write_file_atomic(path, bytes.data(), bytes.size());
      ++summary.scenes_written;
    }

    SimulationJob sj;
    sj.scene_path = path;
    sj.radar = job.radar;
    sj.options = options;
    sj.out_dir = job.out_dir;
    sj.frames = job.frames_per_scene;
    sj.first_index = first;
    sj.seed = job.seed;
    sj.frame_rate_hz = rate;
    sj.start_time_s = 0.0;
    sj.shard_index = job.shard_index;
    sj.shard_count = job.shard_count;
    sj.group = group;
    sj.split = validation[static_cast<std::size_t>(i)] ? Split::Validation : Split::Train;
    sj.threads = job.threads;
    if (job.progress) {
      sj.progress = [&, i](const SimulationProgress& p) {
        DatasetProgress d;
        d.done = done_before + p.done;
        d.skipped = skipped_before + p.skipped;
        d.total = total;
        d.scene = i;
        d.scenes = job.scenes;
        d.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        d.frames_per_s = d.elapsed_s > 0 ? d.done / d.elapsed_s : 0;
        d.eta_s = d.frames_per_s > 0 ? (d.total - d.done - d.skipped) / d.frames_per_s : 0;
        job.progress(d);
      };
    }
    SimulationSummary s = run_simulation(sj);
    done_before += s.frames_written;
    skipped_before += s.frames_skipped;
    summary.frames_written += s.frames_written;
    summary.frames_skipped += s.frames_skipped;
  }
  json idx = {{"format", "r2s2-procedural-dataset"}, {"version", 1}, {"seed", job.seed}, {"frame_rate_hz", rate},
              {"validation_fraction", job.validation_fraction}, {"device_errors", device_errors_name(job.device_errors)},
              {"scenes", index}};
  write_text_atomic(scene_dir + "/index.json", idx.dump(1) + "\n");
  summary.total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace r2s2::pipeline
