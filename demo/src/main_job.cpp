// The README's main job (main_job.h): every stage at small scale, written into one HTML report.
#include "r2s2/demo/main_job.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "r2s2/core/constants.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/parallel.h"
#include "r2s2/core/pipeline.h"
#include "r2s2/core/point_targets.h"
#include "r2s2/core/report.h"
#include "r2s2/core/resolution.h"
#include "r2s2/pipeline/procedural_dataset.h"
#include "r2s2/train/evaluate.h"
#include "r2s2/train/reconstructor.h"
#include "r2s2/train/trainer.h"

namespace r2s2::demo {
namespace {

// The main job's scale: default (under 10 minutes on 2 cores) and quick (the report test).
struct Scale {
  int scenes, frames_per_scene, epochs, trials;
  double min_sep_deg, max_sep_deg, coarse_step_deg, precision_deg;  // resolution search (core/resolution.h)
  std::vector<double> snr_db;
};

Scale scale_for(bool quick) {
  if (quick) return {2, 2, 1, 3, 6.0, 60.0, 18.0, 6.0, {30.0}};
  return {24, 8, 10, 100, 1.0, 60.0, 5.0, 0.5, {30.0}};
}

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string fmt(double v, int digits = 2) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string rel(const std::string& path, const std::string& base) { return std::filesystem::relative(path, base).string(); }

// What the stages share: inputs, the report being written, and the stage times.
struct Job {
  explicit Job(const MainJobOptions& options)
      : o(options),
        scale(scale_for(options.quick)),
        threads(options.threads > 0 ? options.threads : default_thread_count()),
        radar(load_radar_config(options.radar_path)),
        dataset_dir(options.out_dir + "/dataset") {}
  const MainJobOptions& o;
  Scale scale;
  int threads;
  RadarConfig radar;
  std::string dataset_dir;
  HtmlReport report{"r2s2 main job"};
  std::vector<std::pair<std::string, double>> times;

  template <class F>
  auto timed(const std::string& stage, F&& f) {
    const auto t0 = Clock::now();
    auto result = f();
    times.emplace_back(stage, seconds_since(t0));
    return result;
  }
};

int point_target_stage(Job& job) {
  const RadarConfig& cfg = job.radar;
  ProcessOptions o;
  o.threads = job.threads;
  PointTargetCubeOptions po;
  po.noise_power = 1e-3;
  po.threads = o.threads;
  const auto targets = demo_point_targets(cfg);
  AdcCube cube = point_target_cube(cfg, targets, po);
  ProcessedFrame f = FrameProcessor(cfg, o).process(cube);
  write_processed_frame(job.o.out_dir + "/point_targets", f, cfg);
  HtmlReport& report = job.report;
  report.heading("Built-in point targets through the core chain");
  report.paragraph("Radar " + cfg.name + ": " + std::to_string(cfg.num_virtual_channels()) + " virtual channels, range resolution " +
                   fmt(cfg.range_resolution_m(), 3) + " m, velocity resolution " + fmt(cfg.velocity_resolution_mps(), 3) +
                   " m/s. The targets at equal range and velocity but a few degrees apart show the angular limit of the array.");
  std::vector<std::vector<std::string>> truth;
  for (const auto& t : targets)
    truth.push_back({fmt(t.range_m), fmt(t.velocity_mps), fmt(t.azimuth_rad * kRadToDeg, 1), fmt(20 * std::log10(t.amplitude), 1)});
  report.table({"range (m)", "velocity (m/s)", "azimuth (deg)", "amplitude (dB)"}, truth, "Ground truth");
  std::vector<std::vector<std::string>> det;
  for (const auto& d : f.detections)
    det.push_back({fmt(d.range_m), fmt(d.velocity_mps), fmt(d.azimuth_deg, 1), fmt(d.snr_db, 1)});
  report.table({"range (m)", "velocity (m/s)", "azimuth (deg)", "SNR (dB)"}, det, "CFAR detections");
  report.images({"point_targets/rd.png", "point_targets/range_azimuth.png", "point_targets/bev.png"},
                {"range-Doppler", "range-azimuth", "bird's-eye view"});
  std::cout << "demo: point targets -> " << f.detections.size() << " detections\n";
  return 0;
}

// 1. Procedural scenes simulated into a dataset (split by scene).
int dataset_stage(Job& job) {
  const Scale& sc = job.scale;
  pipeline::ProceduralDatasetJob dj;
  dj.scenes = sc.scenes;
  dj.frames_per_scene = sc.frames_per_scene;
  dj.radar = job.radar;
  dj.out_dir = job.dataset_dir;
  dj.seed = 1;
  dj.validation_fraction = 0.25;
  dj.frame_rate_hz = 2.0;  // frames 0.5 s apart: more varied than consecutive 20 Hz frames for the same cost
  dj.threads = job.threads;
  const pipeline::ProceduralDatasetSummary ds = pipeline::build_procedural_dataset(dj);
  std::cout << "demo: dataset of " << ds.frames_written + ds.frames_skipped << " frames\n";
  return 0;
}

void dataset_report(Job& job) {
  const DatasetManifest manifest = load_dataset_manifest(job.dataset_dir);
  job.report.heading("Synthetic dataset");
  job.report.paragraph(std::to_string(job.scale.scenes) + " procedural scenes (urban and highway), " +
                       std::to_string(job.scale.frames_per_scene) +
                       " frames each, simulated by the Embree ray tracer for radar " + job.radar.name + "; " +
                       std::to_string(manifest.frame_indices(Split::Train).size()) + " training and " +
                       std::to_string(manifest.frame_indices(Split::Validation).size()) +
                       " validation frames, split by scene.");
  ProcessOptions po;
  po.threads = job.threads;
  const int index = manifest.frames.front().index;
  ProcessedFrame f = FrameProcessor(job.radar, po).process(read_dataset_frame(job.dataset_dir, manifest, index));
  write_processed_frame(job.o.out_dir + "/dataset_frame", f, job.radar);
  job.report.images({"dataset_frame/rd.png", "dataset_frame/bev.png"},
                    {"simulated frame " + std::to_string(index) + ": range-Doppler",
                     "simulated frame: bird's-eye view (16 channels)"});
}

// 2. Self-supervised training, super-resolution 4 -> 16, with the shipped models' recipe
// (docs/training.md, "Recipe and ablation") from scratch.
train::TrainSummary training_stage(Job& job) {
  train::TrainOptions to;
  to.dataset_dir = job.dataset_dir;
  to.out_dir = job.o.out_dir + "/run";
  to.config = train::load_train_config(job.o.recipe_path);
  to.config.task.kind = train::TaskKind::SuperResolution;
  to.config.task.input_count = 4;
  // The recipe's dataset epochs only: its analytic curriculum (minutes of pretraining) is what the shipped
  // model adds, and the comparison with this run shows what it is worth.
  const bool had_curriculum = to.config.curriculum.on();
  to.config.curriculum = train::CurriculumConfig{};
  to.epochs = job.scale.epochs;
  to.threads = job.threads;
  to.progress = false;
  const train::TrainSummary ts = job.timed("training", [&] { return train::train_model(to); });
  job.report.heading("Training (R2-S2, central 4 of 16 channels predict the outer 12)");
  job.report.paragraph("A short run from scratch with the shipped models' recipe (" +
                       std::filesystem::path(job.o.recipe_path).filename().string() +
                       (had_curriculum ? ", without its analytic curriculum" : "") + "): " +
                       std::to_string(ts.parameters) + " parameters, " + std::to_string(ts.epochs_completed) +
                       " epochs, best epoch " + std::to_string(ts.best_epoch) + " on the validation split.");
  job.report.images({"run/loss_curve.png"}, {"loss curve"});
  return ts;
}

// Whether the shipped model can run on this radar (a missing file is an error: models/ is in the repository).
bool shipped_model_usable(const Job& job) {
  const std::string& path = job.o.shipped_model;
  if (path.empty()) return false;
  if (!std::filesystem::is_regular_file(path))
    throw Error(path + ": shipped model not found (models/ is part of the repository, and "
                "bash bench/models/train.sh remakes it; --shipped-model '' runs the job without it)");
  const std::string diff = train::ula_layout_difference(train::read_checkpoint_info(path).radar, job.radar);
  if (diff.empty()) return true;
  std::cout << "demo: shipped model " << path << " skipped: radar " << job.radar.name << " differs (" << diff << ")\n";
  return false;
}

std::vector<std::string> metric_row(const std::string& name, const train::MethodMetrics& m) {
  return {name, fmt(m.rd_l1, 3), fmt(m.rd_l1_cell, 3), fmt(m.signal_rd_l1, 3), fmt(m.rd_psnr_db, 2),
          fmt(m.bf_l1, 3), fmt(m.signal_bf_l1, 3), fmt(m.bf_psnr_db, 2)};
}

// 3. The metrics table: the shipped model (when used), the short run and the baselines.
void metrics_report(Job& job, const train::EvalSummary& es, const train::EvalSummary* shipped) {
  job.report.heading("Reconstruction metrics (validation split)");
  std::vector<std::vector<std::string>> rows;
  if (shipped)
    rows.push_back(metric_row("shipped model (" + std::filesystem::path(job.o.shipped_model).stem().string() + ")",
                              shipped->methods.front()));
  for (const auto& m : es.methods) rows.push_back(metric_row(m.name == "model" ? "short run (this job)" : m.name, m));
  std::string same;
  if (shipped) {
    const train::MethodMetrics &a1 = shipped->methods.front(), &b1 = es.methods.front();
    const bool identical = a1.bf_l1 == b1.bf_l1 && a1.rd_l1 == b1.rd_l1 && a1.bf_psnr_db == b1.bf_psnr_db;
    same = identical ? " The short run used the shipped model's recipe, data and seed, and its figures equal the "
                       "shipped model's to the last digit: the main job retrains it exactly."
                     : " The short run's figures differ from the shipped model's: the shipped model's card "
                       "(models/NAME.json) gives its recipe, which can add the analytic curriculum this short run "
                       "leaves out, or another radar, scale or seed.";
  }
  job.report.table({"method", "RD L1", "RD L1 cell", "signal RD L1", "RD PSNR (dB)", "BF L1", "signal BF L1",
                    "BF PSNR (dB)"},
                   rows,
                   std::to_string(es.frames) + " frames; L1 is paper eq. 3 as a ratio of norms (cell: per-cell reading; "
                   "signal: over cells 10 dB above the noise), lower is better; PSNR higher is better; oracle_gated is "
                   "the headroom (eval/metrics.json has every figure with its 95 % interval)." + same);
}

// Per rendered frame of an evaluation: range-azimuth and bird's-eye images of input, completed and full arrays.
void frame_images(Job& job, const std::string& eval_dir, const std::string& who) {
  std::vector<std::string> stems;
  for (const auto& e : std::filesystem::directory_iterator(eval_dir + "/frames")) {
    const std::string f = e.path().filename().string();
    const auto cut = f.find("_ra_input.png");
    if (cut != std::string::npos) stems.push_back(f.substr(0, cut));
  }
  std::sort(stems.begin(), stems.end());
  for (const auto& stem : stems) {
    std::vector<std::string> imgs, caps;
    for (const char* view : {"ra", "bev"})
      for (const auto& [part, what] : {std::pair<const char*, const char*>{"input", "input (4 channels)"},
                                       {"pred", "completed"}, {"label", "full array (16 channels)"}}) {
        imgs.push_back(rel(eval_dir + "/frames/" + stem + "_" + view + "_" + part + ".png", job.o.out_dir));
        caps.push_back("frame " + stem + ", " + (std::string(view) == "ra" ? "range-azimuth" : "bird's-eye") + ", " +
                       what + (std::string(part) == "pred" ? " by the " + who : ""));
      }
    job.report.images(imgs, caps);
  }
}

// 3. Evaluation against the baselines on the validation split, and the shipped pretrained model on the same
// frames (its training never saw them: the demo's dataset is bench/paper's small one, whose validation
// scenes the shipped model was validated on). Returns whether the shipped model was used.
bool evaluation_stage(Job& job, const std::string& model_path) {
  train::EvalOptions eo;
  eo.model_path = model_path;
  eo.dataset_dir = job.dataset_dir;
  eo.out_dir = job.o.out_dir + "/eval";
  eo.threads = job.threads;
  eo.image_frames = 1;
  eo.quiet = true;
  const train::EvalSummary es = job.timed("evaluation", [&] { return train::evaluate(eo); });
  const bool with_shipped = shipped_model_usable(job);
  train::EvalSummary shipped;
  if (with_shipped) {
    train::EvalOptions so = eo;
    so.model_path = job.o.shipped_model;
    so.out_dir = job.o.out_dir + "/eval_shipped";
    so.image_frames = job.o.quick ? 1 : 3;
    so.baselines = false;  // the same baselines as above
    shipped = job.timed("evaluation (shipped model)", [&] { return train::evaluate(so); });
  }
  metrics_report(job, es, with_shipped ? &shipped : nullptr);
  if (with_shipped) frame_images(job, job.o.out_dir + "/eval_shipped", "shipped model");
  frame_images(job, eo.out_dir, "short run");
  return with_shipped;
}

ResolutionSummary measure_resolution(Job& job, const std::string& model_path, bool shipped) {
  const Scale& sc = job.scale;
  train::Reconstructor model(model_path, job.threads);
  model.check_radar(job.radar, job.o.radar_path);
  ResolutionOptions ro;
  ro.snr_db.clear();  // element-wise: GCC 12 warns falsely (-Warray-bounds) on this vector copy
  for (double snr : sc.snr_db) ro.snr_db.push_back(snr);
  ro.trials = sc.trials;
  ro.min_separation_deg = sc.min_sep_deg;
  ro.max_separation_deg = sc.max_sep_deg;
  ro.coarse_step_deg = sc.coarse_step_deg;
  ro.precision_deg = sc.precision_deg;
  ro.threads = job.threads;
  ro.device = load_device_errors(job.dataset_dir, job.radar);  // the training-like condition uses the dataset's device
  const std::vector<bool> known = model.default_known();
  for (int c = 0; c < static_cast<int>(known.size()); ++c)
    if (known[c]) ro.input_channels.push_back(c);
  const ResolutionSummary rs = measure_angular_resolution(job.radar, ro, model.completer(), shipped ? "shipped_model" : "model");
  write_resolution_outputs(job.o.out_dir + "/resolution", rs);
  return rs;
}

// 4. Measured angular resolution with the shipped model (else the short run).
void resolution_stage(Job& job, const std::string& model_path, bool shipped) {
  const ResolutionSummary rs = job.timed("resolution study", [&] { return measure_resolution(job, model_path, shipped); });
  job.report.heading("Angular resolution (two reflectors, resolved in >= 90% of trials)");
  std::vector<std::vector<std::string>> rows;
  for (std::size_t m = 0; m < rs.methods.size(); ++m) {
    std::vector<std::string> row = {rs.methods[m]};
    for (const auto& cond : rs.conditions)
      row.push_back(cond.min_separation_deg[m] > 0 ? fmt(cond.min_separation_deg[m], 1) : "not resolved");
    rows.push_back(row);
  }
  std::vector<std::string> head = {"method"};
  std::string caption = "SNR " + fmt(rs.reference_snr_db, 0) + " dB, " + std::to_string(job.scale.trials) +
                        " trials per separation, min separation in deg." +
                        std::string(shipped ? " The model row is the shipped model; the short run is not "
                                              "measured here (r2s2 resolution --model RUN/best.pt does it)."
                                            : "");
  for (const auto& cond : rs.conditions) {
    head.push_back(cond.name);
    caption += " " + cond.name + ": " + cond.description + ".";
  }
  job.report.table(head, rows, caption);
  std::vector<std::string> plots, captions;
  for (const auto& cond : rs.conditions)
    for (double snr : job.scale.snr_db) {
      char name[96];
      std::snprintf(name, sizeof name, "resolution/resolution_%s_snr%gdB.png", cond.name.c_str(), snr);
      plots.push_back(name);
      captions.push_back("resolved probability (Wilson 95% bars), " + cond.name + ", SNR " + fmt(snr, 0) + " dB");
    }
  job.report.images(plots, captions);
}

}  // namespace

MainJobSummary run_main_job(const MainJobOptions& o) {
  if (o.radar_path.empty()) throw Error("main job: no radar config given");
  if (o.recipe_path.empty()) throw Error("main job: no training recipe given");
  make_directories(o.out_dir);
  Job job(o);
  job.timed("point targets", [&] { return point_target_stage(job); });
  job.timed("scenes + simulation", [&] { return dataset_stage(job); });
  dataset_report(job);
  const train::TrainSummary ts = training_stage(job);
  const bool shipped = evaluation_stage(job, ts.best_path);
  resolution_stage(job, shipped ? o.shipped_model : ts.best_path, shipped);

  std::vector<std::vector<std::string>> timings;
  for (const auto& [stage, s] : job.times) timings.push_back({stage, fmt(s, 1)});
  job.report.heading("Stage times");
  job.report.table({"stage", "seconds"}, timings);
  MainJobSummary summary;
  summary.report_path = o.out_dir + "/report.html";
  summary.stage_seconds = job.times;
  summary.shipped_model_used = shipped;
  job.report.write(summary.report_path);
  return summary;
}

}  // namespace r2s2::demo
