// `r2s2 demo`: the README's main job on built-in defaults. It runs each available stage at small scale and
// writes DIR/report.html linking every image and table.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>

#include "command.h"
#include "r2s2/core/constants.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/pipeline.h"
#include "r2s2/core/point_targets.h"
#include "r2s2/core/report.h"
#include "r2s2/core/resolution.h"
#include "r2s2/pipeline/procedural_dataset.h"
#include "r2s2/train/evaluate.h"
#include "r2s2/train/reconstructor.h"
#include "r2s2/train/trainer.h"

namespace r2s2::tools {
namespace {

struct DemoArgs {
  std::string out = "out/main", radar;
  std::string shipped_model;  // pretrained checkpoint shown beside the short run; empty = none
  std::string recipe;         // training config of the short run
  int threads = 0;
  bool quick = false;  // smallest scale, for the report test
};

// The main job's scale: default (under 10 minutes on 2 cores) and --quick (the report test).
struct DemoScale {
  int scenes, frames_per_scene, epochs, trials;
  double min_sep_deg, max_sep_deg, coarse_step_deg, precision_deg;  // resolution search (core/resolution.h)
  std::vector<double> snr_db;
};

DemoScale scale_for(bool quick) {
  if (quick) return {2, 2, 1, 3, 6.0, 60.0, 18.0, 6.0, {30.0}};
  return {24, 8, 10, 100, 1.0, 60.0, 5.0, 0.5, {30.0}};
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string fmt(double v, int digits = 2) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

void point_target_stage(const DemoArgs& a, HtmlReport& report) {
  RadarConfig cfg = load_radar_config(a.radar);
  ProcessOptions o;
  o.threads = resolve_threads(a.threads);
  PointTargetCubeOptions po;
  po.noise_power = 1e-3;
  po.threads = o.threads;
  const auto targets = demo_point_targets(cfg);
  AdcCube cube = point_target_cube(cfg, targets, po);
  ProcessedFrame f = FrameProcessor(cfg, o).process(cube);
  const std::string dir = a.out + "/point_targets";
  write_processed_frame(dir, f, cfg);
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
}

std::string rel(const std::string& path, const std::string& base) {
  return std::filesystem::relative(path, base).string();
}

void pipeline_stages(const DemoArgs& a, HtmlReport& report, std::vector<std::vector<std::string>>& timings) {
  const DemoScale sc = scale_for(a.quick);
  const int threads = resolve_threads(a.threads);
  const RadarConfig radar = load_radar_config(a.radar);

  // 1. Procedural scenes simulated into a dataset (split by scene).
  auto t0 = std::chrono::steady_clock::now();
  pipeline::ProceduralDatasetJob job;
  job.scenes = sc.scenes;
  job.frames_per_scene = sc.frames_per_scene;
  job.radar = radar;
  job.out_dir = a.out + "/dataset";
  job.seed = 1;
  job.validation_fraction = 0.25;
  job.frame_rate_hz = 2.0;  // frames 0.5 s apart: more varied than consecutive 20 Hz frames for the same cost
  job.threads = threads;
  const pipeline::ProceduralDatasetSummary ds = pipeline::build_procedural_dataset(job);
  timings.push_back({"scenes + simulation", fmt(seconds_since(t0), 1)});
  std::cout << "demo: dataset of " << ds.frames_written + ds.frames_skipped << " frames\n";
  const DatasetManifest manifest = load_dataset_manifest(job.out_dir);
  report.heading("Synthetic dataset");
  report.paragraph(std::to_string(sc.scenes) + " procedural scenes (urban and highway), " + std::to_string(sc.frames_per_scene) +
                   " frames each, simulated by the Embree ray tracer for radar " + radar.name + "; " +
                   std::to_string(manifest.frame_indices(Split::Train).size()) + " training and " +
                   std::to_string(manifest.frame_indices(Split::Validation).size()) + " validation frames, split by scene.");
  {
    ProcessOptions po;
    po.threads = threads;
    const int index = manifest.frames.front().index;
    ProcessedFrame f = FrameProcessor(radar, po).process(read_dataset_frame(job.out_dir, manifest, index));
    write_processed_frame(a.out + "/dataset_frame", f, radar);
    report.images({"dataset_frame/rd.png", "dataset_frame/bev.png"},
                  {"simulated frame " + std::to_string(index) + ": range-Doppler", "simulated frame: bird's-eye view (16 channels)"});
  }

  // 2. Self-supervised training, super-resolution 4 -> 16.
  t0 = std::chrono::steady_clock::now();
  train::TrainOptions to;
  to.dataset_dir = job.out_dir;
  to.out_dir = a.out + "/run";
  // The shipped models' recipe (docs/training.md, "Recipe and ablation"), trained from scratch here.
  to.config = train::load_train_config(a.recipe);
  to.config.task.kind = train::TaskKind::SuperResolution;
  to.config.task.input_count = 4;
  to.epochs = sc.epochs;
  to.threads = threads;
  to.progress = false;
  const train::TrainSummary ts = train::train_model(to);
  timings.push_back({"training", fmt(seconds_since(t0), 1)});
  report.heading("Training (R2-S2, central 4 of 16 channels predict the outer 12)");
  report.paragraph("A short run from scratch with the shipped models' recipe (" +
                   std::filesystem::path(a.recipe).filename().string() + "): " + std::to_string(ts.parameters) +
                   " parameters, " + std::to_string(ts.epochs_completed) + " epochs, best epoch " +
                   std::to_string(ts.best_epoch) + " on the validation split.");
  report.images({"run/loss_curve.png"}, {"loss curve"});

  // 3. Evaluation against the baselines on the validation split.
  t0 = std::chrono::steady_clock::now();
  train::EvalOptions eo;
  eo.model_path = ts.best_path;
  eo.dataset_dir = job.out_dir;
  eo.out_dir = a.out + "/eval";
  eo.threads = threads;
  eo.image_frames = 1;
  eo.quiet = true;
  const train::EvalSummary es = train::evaluate(eo);
  timings.push_back({"evaluation", fmt(seconds_since(t0), 1)});
  // 3b. The shipped pretrained model on the same validation frames (its training never saw them: the
  // demo's dataset is bench/paper's small one, whose validation scenes the shipped model was validated on).
  train::EvalSummary shipped;
  bool with_shipped = !a.shipped_model.empty();
  if (with_shipped) {
    if (!std::filesystem::is_regular_file(a.shipped_model))
      throw Error(a.shipped_model + ": shipped model not found (models/ is part of the repository, and "
                  "bash bench/models/train.sh remakes it; --shipped-model '' runs the job without it)");
    const std::string diff = train::ula_layout_difference(train::read_checkpoint_info(a.shipped_model).radar, radar);
    if (!diff.empty()) {
      std::cout << "demo: shipped model " << a.shipped_model << " skipped: radar " << radar.name << " differs (" << diff
                << ")\n";
      with_shipped = false;
    }
  }
  if (with_shipped) {
    t0 = std::chrono::steady_clock::now();
    train::EvalOptions so = eo;
    so.model_path = a.shipped_model;
    so.out_dir = a.out + "/eval_shipped";
    so.image_frames = a.quick ? 1 : 3;
    so.baselines = false;  // the same baselines as above
    shipped = train::evaluate(so);
    timings.push_back({"evaluation (shipped model)", fmt(seconds_since(t0), 1)});
  }
  report.heading("Reconstruction metrics (validation split)");
  std::vector<std::vector<std::string>> rows;
  auto metric_row = [](const std::string& name, const train::MethodMetrics& m) {
    return std::vector<std::string>{name, fmt(m.rd_l1, 3), fmt(m.rd_l1_cell, 3), fmt(m.signal_rd_l1, 3),
                                    fmt(m.rd_psnr_db, 2), fmt(m.bf_l1, 3), fmt(m.signal_bf_l1, 3), fmt(m.bf_psnr_db, 2)};
  };
  if (with_shipped) rows.push_back(metric_row("shipped model (" + std::filesystem::path(a.shipped_model).stem().string() + ")",
                                              shipped.methods.front()));
  for (const auto& m : es.methods) rows.push_back(metric_row(m.name == "model" ? "short run (this job)" : m.name, m));
  std::string same;
  if (with_shipped) {
    const train::MethodMetrics &a1 = shipped.methods.front(), &b1 = es.methods.front();
    const bool identical = a1.bf_l1 == b1.bf_l1 && a1.rd_l1 == b1.rd_l1 && a1.bf_psnr_db == b1.bf_psnr_db;
    same = identical ? " The short run used the shipped model's recipe, data and seed, and its figures equal the "
                       "shipped model's to the last digit: the main job retrains it exactly."
                     : " The short run used the shipped model's recipe; its figures differ from the shipped "
                       "model's (another recipe, radar, scale or seed).";
  }
  report.table({"method", "RD L1", "RD L1 cell", "signal RD L1", "RD PSNR (dB)", "BF L1", "signal BF L1",
                "BF PSNR (dB)"},
               rows,
               std::to_string(es.frames) + " frames; L1 is paper eq. 3 as a ratio of norms (cell: per-cell reading; "
               "signal: over cells 10 dB above the noise), lower is better; PSNR higher is better; oracle_gated is "
               "the headroom (eval/metrics.json has every figure with its 95 % interval)." + same);
  // Per rendered frame: range-azimuth and bird's-eye images of the input, completed and full arrays.
  auto frame_images = [&](const std::string& eval_dir, const std::string& who) {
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
          imgs.push_back(rel(eval_dir + "/frames/" + stem + "_" + view + "_" + part + ".png", a.out));
          caps.push_back("frame " + stem + ", " + (std::string(view) == "ra" ? "range-azimuth" : "bird's-eye") + ", " +
                         what + (std::string(part) == "pred" ? " by the " + who : ""));
        }
      report.images(imgs, caps);
    }
  };
  if (with_shipped) frame_images(a.out + "/eval_shipped", "shipped model");
  frame_images(eo.out_dir, "short run");

  // 4. Measured angular resolution with the shipped model (else the short run).
  t0 = std::chrono::steady_clock::now();
  train::Reconstructor model(with_shipped ? a.shipped_model : ts.best_path, threads);
  model.check_radar(radar, a.radar);
  ResolutionOptions ro;
  ro.snr_db.clear();  // element-wise: GCC 12 warns falsely (-Warray-bounds) on this vector copy
  for (double snr : sc.snr_db) ro.snr_db.push_back(snr);
  ro.trials = sc.trials;
  ro.min_separation_deg = sc.min_sep_deg;
  ro.max_separation_deg = sc.max_sep_deg;
  ro.coarse_step_deg = sc.coarse_step_deg;
  ro.precision_deg = sc.precision_deg;
  ro.threads = threads;
  ro.device = load_device_errors(job.out_dir, radar);  // the training-like condition uses the dataset's device
  const std::vector<bool> known = model.default_known();
  for (int c = 0; c < static_cast<int>(known.size()); ++c)
    if (known[c]) ro.input_channels.push_back(c);
  const ResolutionSummary rs =
      measure_angular_resolution(radar, ro, model.completer(), with_shipped ? "shipped_model" : "model");
  write_resolution_outputs(a.out + "/resolution", rs);
  timings.push_back({"resolution study", fmt(seconds_since(t0), 1)});
  report.heading("Angular resolution (two reflectors, resolved in >= 90% of trials)");
  std::vector<std::vector<std::string>> res_rows;
  for (std::size_t m = 0; m < rs.methods.size(); ++m) {
    std::vector<std::string> row = {rs.methods[m]};
    for (const auto& cond : rs.conditions)
      row.push_back(cond.min_separation_deg[m] > 0 ? fmt(cond.min_separation_deg[m], 1) : "not resolved");
    res_rows.push_back(row);
  }
  std::vector<std::string> res_head = {"method"};
  std::string res_caption = "SNR " + fmt(rs.reference_snr_db, 0) + " dB, " + std::to_string(sc.trials) +
                            " trials per separation, min separation in deg." +
                            std::string(with_shipped ? " The model row is the shipped model; the short run is not "
                                                       "measured here (r2s2 resolution --model RUN/best.pt does it)."
                                                     : "");
  for (const auto& cond : rs.conditions) {
    res_head.push_back(cond.name);
    res_caption += " " + cond.name + ": " + cond.description + ".";
  }
  report.table(res_head, res_rows, res_caption);
  std::vector<std::string> plots, plot_caps;
  for (const auto& cond : rs.conditions)
    for (double snr : sc.snr_db) {
      char name[96];
      std::snprintf(name, sizeof name, "resolution/resolution_%s_snr%gdB.png", cond.name.c_str(), snr);
      plots.push_back(name);
      plot_caps.push_back("resolved probability (Wilson 95% bars), " + cond.name + ", SNR " + fmt(snr, 0) + " dB");
    }
  report.images(plots, plot_caps);
}

void add_demo(CLI::App& app) {
  auto a = std::make_shared<DemoArgs>();
  a->radar = std::string(R2S2_SOURCE_DIR) + "/configs/radars/paper-16ch.json";
  auto* cmd = app.add_subcommand("demo", "The main job at small scale: every stage, one HTML report (DIR/report.html)");
  cmd->add_option("--out", a->out, "Output directory")->capture_default_str();
  cmd->add_option("--radar", a->radar, "Radar config JSON")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Threads (0 = all cores)")->capture_default_str();
  cmd->add_flag("--quick", a->quick, "Smallest scale (about a minute): for tests of the report");
  a->shipped_model = std::string(R2S2_SOURCE_DIR) + "/models/paper-16ch-superres.pt";
  a->recipe = std::string(R2S2_SOURCE_DIR) + "/configs/train/local.json";
  cmd->add_option("--recipe", a->recipe, "Training config of the short run")->capture_default_str()->check(CLI::ExistingFile);
  cmd->add_option("--shipped-model", a->shipped_model,
                  "Pretrained checkpoint evaluated beside the short run and used in the resolution study "
                  "(empty = none)")
      ->capture_default_str();
  cmd->callback([a] {
    make_directories(a->out);
    HtmlReport report("r2s2 main job");
    std::vector<std::vector<std::string>> timings;
    auto t0 = std::chrono::steady_clock::now();
    point_target_stage(*a, report);
    timings.push_back({"point targets", fmt(seconds_since(t0), 1)});
    pipeline_stages(*a, report, timings);
    report.heading("Stage times");
    report.table({"stage", "seconds"}, timings);
    report.write(a->out + "/report.html");
    std::cout << "demo: wrote " << a->out << "/report.html\n";
  });
}

RegisterCommand reg("demo", add_demo);

}  // namespace
}  // namespace r2s2::tools
