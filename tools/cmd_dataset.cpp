// `r2s2 dataset`: a whole synthetic training set - procedural scenes, simulation, split by scene.
#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <sstream>

#include "command.h"
#include "r2s2/core/dataset.h"
#include "r2s2/core/error.h"
#include "r2s2/pipeline/procedural_dataset.h"

namespace r2s2::tools {
namespace {

struct DatasetArgs {
  std::string kinds = "urban,highway", radar, out, options, shard = "0/1", device_errors = "per-dataset";
  int scenes = 1, frames = 1, threads = 0;
  unsigned long long seed = 0;
  double frame_rate = 0, val_fraction = 0.2;
  bool quiet = false, no_wheel_spin = false;
};

std::vector<scenes::SceneKind> parse_kinds(const std::string& text) {
  std::vector<scenes::SceneKind> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(scenes::parse_scene_kind(item));
  if (out.empty()) throw Error("--kinds '" + text + "': list urban and/or highway, comma-separated");
  return out;
}

void print_progress(const pipeline::DatasetProgress& p) {
  const int finished = p.done + p.skipped;
  std::fprintf(stderr, "\r%s %d/%d frames, scene %d/%d  %.2f frames/s  ETA %s   ",
               progress_bar(finished, p.total).c_str(), finished, p.total, p.scene + 1, p.scenes, p.frames_per_s,
               format_seconds(p.eta_s).c_str());
  if (finished == p.total) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

void add_dataset(CLI::App& app) {
  auto* cmd = app.add_subcommand("dataset", "Build a synthetic training set: procedural scenes, simulation, split by scene");
  auto a = std::make_shared<DatasetArgs>();
  cmd->add_option("--kinds", a->kinds, "Scene kinds, cycled over the scenes (urban,highway)")->capture_default_str();
  cmd->add_option("--scenes", a->scenes, "Number of scenes K")->required()->check(CLI::PositiveNumber);
  cmd->add_option("--frames-per-scene", a->frames, "Frames M per scene")->required()->check(CLI::PositiveNumber);
  cmd->add_option("--radar", a->radar, "Radar config JSON")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "Dataset directory (a rerun resumes)")->required();
  cmd->add_option("--seed", a->seed, "Dataset seed: scene and frame seeds derive from it")->capture_default_str();
  cmd->add_option("--shard", a->shard, "Simulate shard i of n (frames with index % n == i)")->capture_default_str();
  cmd->add_option("--frame-rate", a->frame_rate, "Frames per second of scene time (default 1/frame_period_s, or 10)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--val-fraction", a->val_fraction, "Share of scenes in the validation split")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  cmd->add_option("--options", a->options, "Simulator options JSON (docs/sim.md)")->check(CLI::ExistingFile);
  cmd->add_option("--threads", a->threads, "Worker threads (0 = all cores)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--device-errors", a->device_errors,
                  "Per-channel gain/phase errors: per-dataset (one device for every scene) or per-scene "
                  "(each scene draws its own, for robustness studies)")
      ->check(CLI::IsMember({"per-dataset", "per-scene"}))
      ->capture_default_str();
  cmd->add_flag("--no-wheel-spin", a->no_wheel_spin, "Do not animate wheel rotation in the scenes");
  cmd->add_flag("--quiet", a->quiet, "No progress bar");
  cmd->callback([a] {
    pipeline::ProceduralDatasetJob job;
    job.kinds = parse_kinds(a->kinds);
    job.scenes = a->scenes;
    job.frames_per_scene = a->frames;
    job.radar = load_radar_config(a->radar);
    if (!a->options.empty()) job.options = sim::load_sim_options(a->options);
    job.out_dir = a->out;
    job.seed = a->seed;
    job.frame_rate_hz = a->frame_rate;
    job.validation_fraction = a->val_fraction;
    job.scene.wheel_spin = !a->no_wheel_spin;
    job.device_errors = pipeline::parse_device_errors(a->device_errors);
    parse_shard(a->shard, job.shard_index, job.shard_count);
    job.threads = resolve_threads(a->threads);
    if (!a->quiet && ::isatty(STDERR_FILENO)) job.progress = print_progress;
    pipeline::ProceduralDatasetSummary s = pipeline::build_procedural_dataset(job);
    std::cout << "dataset " << a->out << ": " << a->scenes << " scenes (" << s.scenes_written << " generated, "
              << s.scenes_reused << " reused by this shard), " << s.frames_written << " frames written, "
              << s.frames_skipped << " already done, " << s.total_s << " s\n  validation scenes:";
    for (int i : s.validation_scenes) std::cout << " " << i;
    std::cout << "\n  manifest " << dataset_manifest_path(a->out) << ", scene index " << a->out << "/scenes/index.json\n";
  });
}

RegisterCommand reg("dataset", add_dataset);

}  // namespace
}  // namespace r2s2::tools
