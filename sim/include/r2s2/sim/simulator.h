#pragma once
// Whole-frame simulation (trace, synthesise, hardware model, ground truth) and dataset generation in the
// r2s2 dataset format (core dataset.h): sharded, resumable, deterministic per (dataset seed, frame index).
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/dataset.h"
#include "r2s2/core/radar_config.h"
#include "r2s2/sim/scene.h"
#include "r2s2/sim/sim_options.h"

namespace r2s2::sim {

// Seed of one frame: a hash of the dataset seed and the frame's dataset index, so any shard on any machine
// simulates the same frame identically.
std::uint64_t frame_seed(std::uint64_t dataset_seed, int frame_index);
// Seed of the simulated device (DC offsets, leakage phases, drawn channel errors): a hash of the dataset seed.
std::uint64_t device_seed(std::uint64_t dataset_seed);

struct FrameResult {
  AdcCube adc;                 // ADC counts, the dataset frame
  std::vector<Path> paths;     // merged paths (scatterers) of the frame
  std::string labels_json;     // ground truth (frames/NNNNNN.labels.json), see docs/sim.md
  TraceSummary trace;
  SynthesisSummary synthesis;
  double hardware_seconds = 0;
};

// Simulates single frames of one scene with one radar. Holds the scene's BVHs.
class FrameSimulator {
 public:
  // `scene` must outlive the simulator. The scene's hardware draws (asset.extras.r2s2.hardware) replace
  // the hardware options when options.scene_hardware is set.
  FrameSimulator(const Scene& scene, const RadarConfig& radar, const SimOptions& options, std::uint64_t dataset_seed);
  ~FrameSimulator();
  FrameSimulator(const FrameSimulator&) = delete;
  FrameSimulator& operator=(const FrameSimulator&) = delete;

  FrameResult simulate(int frame_index, double time_s, int threads = 0);
  CameraImage render_camera(double time_s, int threads = 0);
  const HardwareOptions& hardware() const;  // after the scene's draws were applied
  DeviceDraw device() const;                // the per-channel errors every frame of this simulator gets
  const SimOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct SimulationProgress {
  int done = 0;         // frames finished by this run
  int skipped = 0;      // frames found finished on disk
  int total = 0;        // frames of this shard
  double elapsed_s = 0;
  double frames_per_s = 0;
  double eta_s = 0;
};

struct SimulationJob {
  std::string scene_path;
  SceneOptions scene_options;
  RadarConfig radar;
  SimOptions options;
  std::string out_dir;            // dataset directory
  int frames = 1;                 // frames of this scene
  int first_index = 0;            // dataset index of the scene's first frame (several scenes per dataset)
  std::uint64_t seed = 0;         // dataset seed
  double frame_rate_hz = 0;       // Hz; 0 = 1 / radar frame_period_s, or 10 Hz when that is 0
  double start_time_s = 0;        // s, scene time of the first frame
  int shard_index = 0;            // this process simulates frames with index % shard_count == shard_index
  int shard_count = 1;
  std::string group;              // split group (scene id); empty = the scene file's name
  Split split = Split::Train;     // split of every frame of this run
  int threads = 0;                // 0 = all cores
  std::function<void(const SimulationProgress&)> progress;  // called after every frame; may be empty
};

struct SimulationSummary {
  int frames_written = 0;
  int frames_skipped = 0;
  double trace_s = 0, synthesis_s = 0, hardware_s = 0, write_s = 0, total_s = 0;
  double rays = 0, paths = 0;     // totals over written frames
  std::string part_manifest;      // path of this run's part manifest
  bool manifest_complete = false; // manifest.json now lists every part present (always true after a run)
};

// Simulates the job's frames into out_dir: frames/NNNNNN.adc.npy, .labels.json (written last, so its
// presence marks a finished frame), optional .paths.json and camera files; the run's part manifest
// manifests/GROUP.shard-I-of-N.json; then manifest.json merged from every part present. A rerun with the
// same job skips finished frames; a rerun with different settings is an error.
SimulationSummary run_simulation(const SimulationJob& job);

// Rebuilds out_dir/manifest.json from every part manifest in out_dir/manifests (under a lock). Returns the
// number of frames listed.
int merge_part_manifests(const std::string& out_dir);

}  // namespace r2s2::sim
