#pragma once
// Small analytic datasets for the trainer tests: frames of ideal point targets (tests/core/test_util.h),
// written with core's dataset API. Never the simulator.
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "../core/test_util.h"
#include "r2s2/core/dataset.h"
#include "r2s2/core/radar_config.h"
#include "r2s2/train/partition.h"

namespace r2s2::test {

// The paper radar (16-channel lambda/2 ULA, real sampling) shrunk to `samples` samples and `chirps` chirps.
inline RadarConfig tiny_radar(int samples = 32, int chirps = 16) {
  RadarConfig r = load_radar_config(preset("paper-16ch"));
  r.name = "paper-16ch-tiny";
  r.waveform.samples_per_chirp = samples;
  r.waveform.chirp_loops_per_frame = chirps;
  return r;
}

// A fresh temporary directory private to this process (ctest runs tests in parallel processes), removed
// at exit unless R2S2_KEEP_TEST_OUTPUT is set.
inline std::string temp_dir(const std::string& name) {
  struct Cleanup {
    std::vector<std::string> dirs;
    ~Cleanup() {
      if (std::getenv("R2S2_KEEP_TEST_OUTPUT")) return;
      std::error_code ec;
      for (const auto& d : dirs) std::filesystem::remove_all(d, ec);
    }
  };
  static Cleanup cleanup;
  const std::string dir = (std::filesystem::temp_directory_path() /
                           ("r2s2_train_" + std::to_string(::getpid()) + "_" + name)).string();
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  cleanup.dirs.push_back(dir);
  return dir;
}

struct TinyDatasetSpec {
  int train_frames = 8;
  int val_frames = 2;
  int targets_per_frame = 2;
  double noise_power = 1e-4;  // per ADC sample; targets have amplitude ~1
  unsigned seed = 7;
  std::string provenance_json = R"({"kind": "analytic-test"})";  // the manifest's provenance
};

// Frames 0..train-1 are train, then val. Each frame holds random point targets inside the unambiguous
// range, velocity and the central +-40 deg of azimuth, plus white noise.
inline std::string write_tiny_dataset(const std::string& dir, const RadarConfig& radar, const TinyDatasetSpec& spec) {
  std::mt19937 rng(spec.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  DatasetManifest m;
  m.radar = radar;
  m.provenance_json = spec.provenance_json;
  std::filesystem::create_directories(dir + "/frames");
  const int total = spec.train_frames + spec.val_frames;
  for (int i = 0; i < total; ++i) {
    AdcCube cube = empty_cube(radar);
    for (int t = 0; t < spec.targets_per_frame; ++t) {
      PointTarget p;
      p.range_m = radar.max_range_m() * (0.15 + 0.7 * u(rng));
      p.velocity_mps = radar.max_velocity_mps() * (1.6 * u(rng) - 0.8);
      p.azimuth_rad = (80.0 * u(rng) - 40.0) * 3.14159265358979323846 / 180.0;
      p.amplitude = 0.5 + u(rng);
      p.phase_rad = 6.283185307179586 * u(rng);
      add_point_target(cube, radar, p);
    }
    add_noise(cube, radar, spec.noise_power, spec.seed * 1000u + static_cast<unsigned>(i));
    write_dataset_frame(dir, radar, i, cube);
    DatasetFrame f;
    f.index = i;
    f.split = i < spec.train_frames ? Split::Train : Split::Validation;
    f.group = "g" + std::to_string(i);
    m.frames.push_back(f);
  }
  save_dataset_manifest(dir, m);
  return dir;
}

}  // namespace r2s2::test

#include "r2s2/train/config.h"

namespace r2s2::test {

// The smallest trainable model, one LibTorch and one loader thread (OpenMP barriers crawl when the 2 test
// cores are shared): the base of every train test's config.
inline train::TrainConfig tiny_train_config(std::uint64_t seed, int epochs) {
  train::TrainConfig c;
  c.seed = seed;
  c.epochs = epochs;
  c.batch_size = 4;
  c.threads = 1;
  c.model.width = 4;
  c.model.depth = 1;
  c.model.embed_dim = 4;
  c.model.heads = 1;
  c.data.loader_threads = 1;
  return c;
}

// The run the data-parallel test makes in one process and in two (ddp_worker.cpp).
// The paper's super-resolution partition: the central 4 of n ULA channels in.
inline train::Partition superres(int n = 16) {
  train::TaskConfig t;
  t.input_count = 4;
  return train::make_partition(t, n);
}

inline train::TrainConfig ddp_config() { return tiny_train_config(21, 2); }

}  // namespace r2s2::test
