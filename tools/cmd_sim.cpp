// `r2s2 sim`: simulate a glTF scene with a radar config into an r2s2 dataset (docs/sim.md).
#include <unistd.h>

#include <cstdio>
#include <iostream>

#include "command.h"
#include "r2s2/core/dataset.h"
#include "r2s2/core/error.h"
#include "r2s2/sim/simulator.h"

namespace r2s2::tools {
namespace {

struct SimArgs {
  std::string scene, radar, out, options, materials, radar_node = "radar", camera_node = "camera", shard = "0/1",
                                                     group, split = "train";
  int frames = 1, first_index = 0, threads = 0;
  unsigned long long seed = 0;
  double frame_rate = 0, start_time = 0;
  bool merge_only = false, quiet = false;
};

void print_progress(const sim::SimulationProgress& p) {
  const int finished = p.done + p.skipped;
  std::fprintf(stderr, "\r%s %d/%d frames%s  %.2f frames/s  ETA %s   ", progress_bar(finished, p.total).c_str(),
               finished, p.total, p.skipped ? (" (" + std::to_string(p.skipped) + " done before)").c_str() : "", p.frames_per_s,
               format_seconds(p.eta_s).c_str());
  if (finished == p.total) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

void add_sim(CLI::App& app) {
  auto* cmd = app.add_subcommand("sim", "Simulate a glTF scene into an ADC-cube dataset (Embree ray tracing, FMCW MIMO synthesis)");
  auto a = std::make_shared<SimArgs>();
  cmd->add_option("--scene", a->scene, "Scene (.gltf or .glb) with a radar node")->check(CLI::ExistingFile);
  cmd->add_option("--radar", a->radar, "Radar config JSON (configs/radars/*.json)")->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "Dataset directory (created; a rerun resumes)")->required();
  cmd->add_option("--frames", a->frames, "Frames to simulate")->check(CLI::PositiveNumber);
  cmd->add_option("--seed", a->seed, "Dataset seed; frame seeds derive from it and the frame index");
  cmd->add_option("--frame-rate", a->frame_rate, "Frames per second of scene time (default 1/frame_period_s, or 10)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--start-time", a->start_time, "Scene time of the first frame in seconds (default 0)");
  cmd->add_option("--first-index", a->first_index, "Dataset index of the first frame (default 0)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--shard", a->shard, "Simulate shard i of n (frames with index % n == i), e.g. 3/16");
  cmd->add_option("--threads", a->threads, "Worker threads (0 = all cores)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--options", a->options, "Simulator options JSON (docs/sim.md)")->check(CLI::ExistingFile);
  cmd->add_option("--materials", a->materials, "Radar material table JSON (default: scenes/reference/materials.json, built in)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--radar-node", a->radar_node, "Name of the radar node (default radar)");
  cmd->add_option("--camera-node", a->camera_node, "Name of the camera node (default camera)");
  cmd->add_option("--group", a->group, "Split group of these frames (default: the scene file name)");
  cmd->add_option("--split", a->split, "Split of these frames: train, val or test (default train)");
  cmd->add_flag("--merge-only", a->merge_only, "Only rebuild manifest.json from the part manifests in --out");
  cmd->add_flag("--quiet", a->quiet, "No progress bar");
  cmd->callback([a] {
    if (a->merge_only) {
      int n = sim::merge_part_manifests(a->out);
      std::cout << a->out << "/manifest.json: " << n << " frames\n";
      return;
    }
    if (a->scene.empty() || a->radar.empty()) throw Error("sim: --scene and --radar are required");
    sim::SimulationJob job;
    job.scene_path = a->scene;
    job.scene_options.radar_node = a->radar_node;
    job.scene_options.camera_node = a->camera_node;
    job.scene_options.materials_path = a->materials;
    job.radar = load_radar_config(a->radar);
    if (!a->options.empty()) job.options = sim::load_sim_options(a->options);
    job.out_dir = a->out;
    job.frames = a->frames;
    job.first_index = a->first_index;
    job.seed = a->seed;
    job.frame_rate_hz = a->frame_rate;
    job.start_time_s = a->start_time;
    parse_shard(a->shard, job.shard_index, job.shard_count);
    job.group = a->group;
    job.split = parse_split(a->split);
    job.threads = resolve_threads(a->threads);
    if (!a->quiet && ::isatty(STDERR_FILENO)) job.progress = print_progress;
    sim::SimulationSummary s = sim::run_simulation(job);
    const int n = s.frames_written > 0 ? s.frames_written : 1;
    std::cout << "sim: " << s.frames_written << " frames written, " << s.frames_skipped << " already done; "
              << (s.total_s > 0 ? s.frames_written / s.total_s : 0.0) << " frames/s\n"
              << "  per frame: trace " << 1e3 * s.trace_s / n << " ms, synthesis " << 1e3 * s.synthesis_s / n
              << " ms, hardware " << 1e3 * s.hardware_s / n << " ms, write " << 1e3 * s.write_s / n << " ms; "
              << s.rays / n << " rays, " << s.paths / n << " paths\n"
              << "  part manifest " << s.part_manifest << ", dataset manifest " << dataset_manifest_path(a->out) << "\n";
  });
}

RegisterCommand reg("sim", add_sim);

}  // namespace
}  // namespace r2s2::tools
