// The sim-to-real transfer study (docs/transfer.md): orchestration over train_model() and evaluate(), and
// the domain-gap diagnostics. Runs nothing of the simulator: the sim dataset comes in ready-made.
#include "r2s2/train/transfer.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "r2s2/core/beamform.h"
#include "r2s2/core/dataset.h"
#include "r2s2/core/error.h"
#include "r2s2/core/image.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/range_doppler.h"
#include "r2s2/train/trainer.h"

namespace r2s2::train {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kStaticGuardBins = 2;       // Doppler bins either side of zero left out of the noise floor
constexpr double kOccupiedOverFloorDb = 12.0;  // a range-Doppler cell is occupied this far above the frame's median
constexpr double kHistogramLowDb = -20.0, kHistogramHighDb = 160.0;  // amplitude histogram span (dB counts)

std::string budget_label(int budget) { return budget == 0 ? "all" : std::to_string(budget); }

MethodMetrics nan_metrics(const std::string& name) {
  MethodMetrics m;
  m.name = name;
  for (const auto& f : method_metric_fields()) {
    m.*(f.value) = kNaN;
    m.*(f.ci95) = {kNaN, kNaN};
  }
  return m;
}

const MethodMetrics& find_method(const EvalSummary& s, const std::string& name) {
  for (const auto& m : s.methods)
    if (m.name == name) return m;
  throw Error("transfer: evaluation has no method '" + name + "'");
}

// ---- domain-gap diagnostics ----

struct GapStats {
  std::vector<double> histogram;        // fraction of range-Doppler cells per 1 dB of 20 log10 |rd| (ULA channels)
  std::vector<double> floor_db;         // per range bin: median non-static cell power, mean over frames (dB)
  Array2<float> occupancy;              // (range, Doppler): share of frames where the cell is occupied
  Array2<float> range_azimuth;          // (range, azimuth bin): mean FFT-beamformer power
  double median_power = 0;              // median cell power over frames, the reference of "dB over floor"
  int frames = 0;
};

GapStats gap_stats(const std::string& dir, const std::vector<int>& frames, int threads) {
  const DatasetManifest m = load_dataset_manifest(dir);
  const RadarConfig& radar = m.radar;
  RangeDopplerOptions rdo;
  rdo.threads = threads;
  RangeDopplerProcessor proc(radar, rdo);
  const std::size_t R = static_cast<std::size_t>(proc.range_bins()), D = static_cast<std::size_t>(proc.doppler_bins());
  const std::vector<int> ula = radar.azimuth_ula().channels;
  BeamformOptions bo;
  bo.threads = threads;
  const std::size_t A = static_cast<std::size_t>(fft_azimuth_bins(radar, bo));
  const int hist_bins = static_cast<int>(kHistogramHighDb - kHistogramLowDb);
  GapStats g;
  g.histogram.assign(static_cast<std::size_t>(hist_bins), 0.0);
  g.floor_db.assign(R, 0.0);
  g.occupancy = Array2<float>(R, D, 0.0f);
  g.range_azimuth = Array2<float>(R, A, 0.0f);
  std::vector<double> floor_lin(R, 0.0), medians;
  std::size_t cells = 0;
  for (int index : frames) {
    const RangeDopplerCube rd = proc.process(read_dataset_frame(dir, m, index));
    std::vector<double> sum(R * D, 0.0), buf;
    for (std::size_t r = 0; r < R; ++r) {
      buf.clear();
      for (int c : ula)
        for (std::size_t d = 0; d < D; ++d) {
          const double p = std::norm(rd(static_cast<std::size_t>(c), r, d));
          sum[r * D + d] += p;
          const int bin = static_cast<int>(std::floor(10 * std::log10(std::max(p, 1e-30)) - kHistogramLowDb));
          g.histogram[static_cast<std::size_t>(std::clamp(bin, 0, hist_bins - 1))] += 1;
          ++cells;
          if (std::abs(static_cast<long>(d) - static_cast<long>(D / 2)) > kStaticGuardBins) buf.push_back(p);
        }
      std::nth_element(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(buf.size() / 2), buf.end());
      floor_lin[r] += buf[buf.size() / 2];
    }
    std::vector<double> sorted = sum;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    const double median = sorted[sorted.size() / 2];
    medians.push_back(median / static_cast<double>(ula.size()));
    const double threshold = median * std::pow(10.0, kOccupiedOverFloorDb / 10);
    for (std::size_t r = 0; r < R; ++r)
      for (std::size_t d = 0; d < D; ++d)
        if (sum[r * D + d] > threshold) g.occupancy(r, d) += 1.0f;
    const RangeAzimuthMap ra = range_azimuth_map(rd, radar, BeamformerKind::Fft, bo);
    for (std::size_t r = 0; r < R; ++r)
      for (std::size_t a = 0; a < A; ++a) g.range_azimuth(r, a) += ra(r, a);
  }
  const double n = static_cast<double>(std::max<std::size_t>(1, frames.size()));
  for (auto& h : g.histogram) h /= static_cast<double>(std::max<std::size_t>(1, cells));
  for (std::size_t r = 0; r < R; ++r) g.floor_db[r] = 10 * std::log10(std::max(floor_lin[r] / n, 1e-30));
  for (std::size_t i = 0; i < g.occupancy.size(); ++i) g.occupancy.data()[i] /= static_cast<float>(n);
  for (std::size_t i = 0; i < g.range_azimuth.size(); ++i) g.range_azimuth.data()[i] /= static_cast<float>(n);
  std::sort(medians.begin(), medians.end());
  g.median_power = medians.empty() ? 1.0 : medians[medians.size() / 2];
  g.frames = static_cast<int>(frames.size());
  return g;
}

// Row 0 of a heatmap is drawn at the top: flip so that range grows upward.
Array2<float> flip_rows(const Array2<float>& a) {
  Array2<float> out(a.rows(), a.cols());
  for (std::size_t r = 0; r < a.rows(); ++r)
    for (std::size_t c = 0; c < a.cols(); ++c) out(r, c) = a(a.rows() - 1 - r, c);
  return out;
}

RgbImage side_by_side(const RgbImage& a, const RgbImage& b) {
  RgbImage out(a.width + b.width, std::max(a.height, b.height));
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) out.set(x, y, a.at(x, y));
  for (int y = 0; y < b.height; ++y)
    for (int x = 0; x < b.width; ++x) out.set(a.width + x, y, b.at(x, y));
  return out;
}

std::vector<int> first_frames(std::vector<int> frames, int count) {
  if (count > 0 && static_cast<int>(frames.size()) > count) frames.resize(static_cast<std::size_t>(count));
  return frames;
}

std::vector<std::string> write_diagnostics(const TransferOptions& o, const std::vector<int>& sim_frames,
                                           const std::vector<int>& real_frames, int threads) {
  const std::string dir = o.out_dir + "/diagnostics";
  make_directories(dir);
  const GapStats sim = gap_stats(o.sim_dir, first_frames(sim_frames, o.diagnostics_frames), threads);
  const GapStats real = gap_stats(o.real_test_dir, first_frames(real_frames, o.diagnostics_frames), threads);
  const RadarConfig radar = load_dataset_manifest(o.real_test_dir).radar;
  std::vector<std::string> paths;
  auto save = [&](const std::string& name, const RgbImage& img) {
    const std::string p = dir + "/" + name + ".png";
    write_png(p, img);
    paths.push_back(p);
  };
  {  // amplitude histograms
    LineSeries s{"sim", {}, {}}, r{"real", {}, {}};
    for (std::size_t i = 0; i < sim.histogram.size(); ++i) {
      const double x = kHistogramLowDb + static_cast<double>(i) + 0.5;
      s.x.push_back(x), s.y.push_back(sim.histogram[i] > 0 ? sim.histogram[i] : kNaN);
      r.x.push_back(x), r.y.push_back(real.histogram[i] > 0 ? real.histogram[i] : kNaN);
    }
    LinePlotOptions lo;
    lo.title = "Range-Doppler amplitude histogram (ULA channels)";
    lo.x_label = "20 log10 |rd| (dB, ADC counts)";
    lo.y_label = "fraction of cells per dB";
    lo.log_y = true;
    save("amplitude_histogram", render_line_plot({s, r}, lo));
  }
  auto range_axis = [&](const GapStats& g) {
    std::vector<double> x;
    for (std::size_t k = 0; k < g.floor_db.size(); ++k) x.push_back(radar.range_of_bin(static_cast<double>(k)));
    return x;
  };
  {  // noise floor vs range
    LineSeries s{"sim", range_axis(sim), sim.floor_db}, r{"real", range_axis(real), real.floor_db};
    LinePlotOptions lo;
    lo.title = "Noise floor vs range (median non-static cell, per channel)";
    lo.x_label = "range (m)";
    lo.y_label = "power (dB, counts^2)";
    save("noise_floor_vs_range", render_line_plot({s, r}, lo));
  }
  const double vmax = radar.velocity_of_bin(static_cast<double>(sim.occupancy.cols()) - 0.5);
  const double vmin = radar.velocity_of_bin(-0.5);
  const double rmax = radar.range_of_bin(static_cast<double>(sim.occupancy.rows()) - 0.5);
  const double rmin = 0.0;
  {  // occupancy
    HeatmapOptions ho;
    ho.x_label = "velocity (m/s)";
    ho.y_label = "range (m)";
    ho.colorbar_label = "share of frames";
    ho.x_min = vmin, ho.x_max = vmax, ho.y_min = rmin, ho.y_max = rmax;
    ho.input_is_power = false;
    ho.max_db = 1.0;
    ho.dynamic_range_db = 1.0;
    ho.target_width = 256, ho.target_height = 384;
    ho.title = "sim: occupied cells (> median + 12 dB)";
    const RgbImage a = render_heatmap(flip_rows(sim.occupancy), ho);
    ho.title = "real: occupied cells (> median + 12 dB)";
    save("rd_occupancy", side_by_side(a, render_heatmap(flip_rows(real.occupancy), ho)));
  }
  {  // power vs range and azimuth: maps, and the two marginals, in dB over each dataset's median cell
    HeatmapOptions ho;
    ho.x_label = "sin(azimuth)";
    ho.y_label = "range (m)";
    ho.colorbar_label = "dB";
    ho.x_min = -1, ho.x_max = 1, ho.y_min = rmin, ho.y_max = rmax;
    ho.dynamic_range_db = 50;
    ho.target_width = 256, ho.target_height = 384;
    ho.title = "sim: mean range-azimuth power";
    const RgbImage sim_map = render_heatmap(flip_rows(sim.range_azimuth), ho);
    ho.title = "real: mean range-azimuth power";
    save("range_azimuth", side_by_side(sim_map, render_heatmap(flip_rows(real.range_azimuth), ho)));
    auto marginal = [](const GapStats& g, bool over_range) {
      const std::size_t R = g.range_azimuth.rows(), A = g.range_azimuth.cols();
      std::vector<double> v(over_range ? R : A, 0.0);
      for (std::size_t r = 0; r < R; ++r)
        for (std::size_t a = 0; a < A; ++a) v[over_range ? r : a] += g.range_azimuth(r, a);
      const double norm = static_cast<double>(over_range ? A : R);
      for (auto& x : v) x = 10 * std::log10(std::max(x / norm, 1e-30));
      // dB over the map's median: the two datasets on one scale regardless of their absolute level.
      std::vector<double> s = v;
      std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(s.size() / 2), s.end());
      for (auto& x : v) x -= s[s.size() / 2];
      return v;
    };
    LinePlotOptions lo;
    lo.title = "Power vs range (mean over azimuth)";
    lo.x_label = "range (m)";
    lo.y_label = "dB over median";
    save("power_vs_range", render_line_plot({{"sim", range_axis(sim), marginal(sim, true)},
                                             {"real", range_axis(real), marginal(real, true)}}, lo));
    const std::vector<double> sine = fft_sine_axis(radar, static_cast<int>(sim.range_azimuth.cols()));
    std::vector<double> az;
    for (double s : sine) az.push_back(s);
    lo.title = "Power vs azimuth (mean over range)";
    lo.x_label = "sin(azimuth)";
    // fft_sine_axis is ordered by bin; the maps are ordered by increasing azimuth.
    std::sort(az.begin(), az.end());
    save("power_vs_azimuth", render_line_plot({{"sim", az, marginal(sim, false)}, {"real", az, marginal(real, false)}}, lo));
  }
  return paths;
}

// The figures of r2s2 eval's metrics.json for one row; non-finite values (undefined, -inf noise leak) as null.
nlohmann::ordered_json metrics_object(const MethodMetrics& m) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr); };
  nlohmann::ordered_json o = nlohmann::ordered_json::object();
  for (const auto& f : method_metric_fields()) {
    o[f.name] = num(m.*(f.value));
    o[std::string(f.name) + "_ci95"] = {num((m.*(f.ci95)).lo), num((m.*(f.ci95)).hi)};
  }
  return o;
}

}  // namespace

std::vector<int> parse_budgets(const std::string& text) {
  std::vector<int> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    item.erase(0, item.find_first_not_of(' '));
    item.erase(item.find_last_not_of(' ') + 1);
    if (item == "all") {
      out.push_back(0);
      continue;
    }
    std::size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || item.empty() || v <= 0)
      throw Error("transfer: budget '" + item + "' in '" + text + "' is neither a positive frame count nor 'all'");
    out.push_back(v);
  }
  if (out.empty()) throw Error("transfer: no budgets in '" + text + "'");
  return out;
}

namespace {

// The study's three datasets, checked against the options and each other.
struct TransferData {
  DatasetManifest sim, real_train, real_test;
  int real_train_available = 0;  // training frames of real_train
  bool sim_has_val = false;
};

TransferData open_transfer_data(const TransferOptions& o) {
  if (o.task != TaskKind::SuperResolution && o.task != TaskKind::Sparse)
    throw Error("transfer: the task must be superres or sparse, not " + task_name(o.task));
  if (o.out_dir.empty()) throw Error("transfer: no output directory (--out)");
  if (o.budgets.empty()) throw Error("transfer: no budgets");
  for (int b : o.budgets)
    if (b < 0) throw Error("transfer: budgets must be positive frame counts or 0 (all)");
  TransferData d{load_dataset_manifest(o.sim_dir), load_dataset_manifest(o.real_train_dir),
                 load_dataset_manifest(o.real_test_dir)};
  const std::size_t ula = d.sim.radar.azimuth_ula().channels.size();
  for (const auto* m : {&d.real_train, &d.real_test})
    if (m->radar.azimuth_ula().channels.size() != ula)
      throw Error("transfer: the sim radar '" + d.sim.radar.name + "' has a " + std::to_string(ula) +
                  "-channel ULA but the real radar '" + m->radar.name + "' has " +
                  std::to_string(m->radar.azimuth_ula().channels.size()));
  if (d.real_test.frames.empty()) throw Error("transfer: " + o.real_test_dir + " has no frames");
  d.real_train_available = static_cast<int>(d.real_train.frame_indices(Split::Train).size());
  if (d.real_train_available == 0) throw Error("transfer: " + o.real_train_dir + " has no training frames");
  d.sim_has_val = !d.sim.frame_indices(Split::Validation).empty();
  return d;
}

// A row for every baseline of r2s2 eval and for the oracle_gated reference, from one model's evaluations with
// baselines (their rows do not depend on the model); sim_val null: no sim validation frames.
void add_baseline_rows(const EvalSummary& real, const EvalSummary* sim_val, TransferSummary& s) {
  s.bootstrap_resamples = real.bootstrap_resamples;
  s.bootstrap_seed = real.bootstrap_seed;
  for (const auto& m : real.methods) {
    if (m.name == "model") continue;
    TransferRow row;
    row.model = m.name;
    row.real = m;
    row.sim_val = sim_val ? find_method(*sim_val, m.name) : nan_metrics(m.name);
    s.rows.push_back(row);
  }
}

}  // namespace

TransferSummary run_transfer(const TransferOptions& o) {
  const TransferData datasets = open_transfer_data(o);
  const DatasetManifest& sim_m = datasets.sim;
  const DatasetManifest& test_m = datasets.real_test;
  const int real_train_available = datasets.real_train_available;
  const bool sim_has_val = datasets.sim_has_val;
  make_directories(o.out_dir);

  TrainConfig base = o.config;
  base.task = TaskConfig{};
  base.task.kind = o.task;
  base.task.input_count = o.input_count;
  if (o.threads >= 0) base.threads = o.threads;
  base.validate();
  // Real-only and fine-tuning runs see real frames only: no analytic curriculum (that is pretraining, and
  // real-only is the arm without any).
  TrainConfig real_base = base;
  real_base.curriculum = CurriculumConfig{};
  real_base.epochs = o.finetune_epochs > 0 ? o.finetune_epochs : std::max(1, base.epochs - base.curriculum.epochs);
  // A recording records no device errors: calibrated, it takes the sim's, which were fitted to it.
  if (real_base.data.calibrate && real_base.data.calibration_from.empty()) real_base.data.calibration_from = o.sim_dir;
  real_base.validate();
  // Fine-tuning may keep analytic plane waves among its samples, made with the device errors fitted to the
  // recording in simulation (the recording itself records none).
  TrainConfig finetune_base = real_base;
  if (o.finetune_mix_fraction != 0) {
    if (!(o.finetune_mix_fraction > 0 && o.finetune_mix_fraction <= 1))
      throw Error("transfer: the fine-tuning mix fraction must be in (0, 1], got " + std::to_string(o.finetune_mix_fraction));
    finetune_base.curriculum = base.curriculum;
    finetune_base.curriculum.epochs = 0;
    finetune_base.curriculum.restart_lr = false;
    finetune_base.curriculum.mix_fraction = o.finetune_mix_fraction;
    finetune_base.curriculum.device_errors = true;
    finetune_base.curriculum.device_from = o.sim_dir;
    finetune_base.validate();
  }

  auto log = [&](const std::string& s) {
    if (!o.quiet) std::cerr << "transfer: " << s << "\n";
  };
  auto run_training = [&](const std::string& name, const std::string& data, TrainConfig cfg, const std::string& init) {
    TrainOptions t;
    t.dataset_dir = data;
    t.out_dir = o.out_dir + "/runs/" + name;
    t.config = cfg;
    t.init_checkpoint = init;
    t.progress = false;
    t.quiet = o.quiet;
    log("training " + name);
    return train_model(t);
  };
  auto run_eval = [&](const std::string& model, const std::string& data, const std::string& split, const std::string& name,
                  bool baselines) {
    EvalOptions e;
    e.model_path = model;
    e.dataset_dir = data;
    e.out_dir = o.out_dir + "/eval/" + name;
    e.split = split;
    e.max_frames = o.eval_max_frames;
    e.image_frames = 1;
    e.threads = o.threads;
    e.baselines = baselines;
    e.quiet = true;
    return evaluate(e);
  };

  TransferSummary s;
  s.task = task_name(o.task);
  s.finetune_mix_fraction = o.finetune_mix_fraction;
  s.calibrated = base.data.calibrate;
  auto add_model_row = [&](const std::string& model, int budget, int frames, const std::string& run_name,
                           const std::string& ckpt) {
    TransferRow row;
    row.model = model;
    row.budget = budget;
    row.real_train_frames = frames;
    const EvalSummary real = run_eval(ckpt, o.real_test_dir, "all", run_name + "_real", false);
    row.real = find_method(real, "model");
    s.real_test_frames = real.frames;
    s.real_test_groups = real.groups;
    if (sim_has_val) {
      const EvalSummary simv = run_eval(ckpt, o.sim_dir, "val", run_name + "_sim", false);
      row.sim_val = find_method(simv, "model");
      s.sim_val_frames = simv.frames;
      s.sim_val_groups = simv.groups;
    } else {
      row.sim_val = nan_metrics("model");
    }
    row.real.name = row.sim_val.name = model;
    s.rows.push_back(row);
  };

  // 1. Sim only, and the baselines (independent of the model) from its evaluations.
  const TrainSummary sim_run = run_training("sim_only", o.sim_dir, base, "");
  {
    const EvalSummary real = run_eval(sim_run.best_path, o.real_test_dir, "all", "baselines_real", true);
    EvalSummary simv;
    if (sim_has_val) simv = run_eval(sim_run.best_path, o.sim_dir, "val", "baselines_sim", true);
    add_baseline_rows(real, sim_has_val ? &simv : nullptr, s);
  }
  add_model_row("sim_only", -1, 0, "sim_only", sim_run.best_path);

  // 2. Real only and 3. sim-pretrained, fine-tuned on real, at each budget.
  for (int budget : o.budgets) {
    const int frames = budget == 0 ? real_train_available : std::min(budget, real_train_available);
    TrainConfig cfg = real_base;
    cfg.data.max_train_frames = budget;
    const std::string tag = budget_label(budget);
    if (o.real_only_per_budget || budget == 0) {
      const TrainSummary r = run_training("real_only_" + tag, o.real_train_dir, cfg, "");
      add_model_row("real_only", budget, frames, "real_only_" + tag, r.best_path);
    }
    TrainConfig finetune = finetune_base;
    finetune.data.max_train_frames = budget;
    const TrainSummary f = run_training("sim_finetuned_" + tag, o.real_train_dir, finetune, sim_run.best_path);
    add_model_row("sim_finetuned", budget, frames, "sim_finetuned_" + tag, f.best_path);
  }

  if (o.diagnostics_frames > 0) {
    std::vector<int> sim_frames = sim_has_val ? sim_m.frame_indices(Split::Validation) : sim_m.frame_indices(Split::Train);
    std::vector<int> real_frames;
    for (const auto& f : test_m.frames) real_frames.push_back(f.index);
    s.plots = write_diagnostics(o, sim_frames, real_frames, o.threads);
  }
  write_text_atomic(o.out_dir + "/transfer.json", transfer_json(s));
  write_text_atomic(o.out_dir + "/transfer.md", transfer_markdown(s));
  return s;
}

std::string transfer_json(const TransferSummary& s) {
  nlohmann::ordered_json j;
  j["task"] = s.task;
  j["finetune_mix_fraction"] = s.finetune_mix_fraction;
  j["calibrated"] = s.calibrated;
  j["real_test_frames"] = s.real_test_frames;
  j["sim_val_frames"] = s.sim_val_frames;
  j["real_test_groups"] = s.real_test_groups;
  j["sim_val_groups"] = s.sim_val_groups;
  j["bootstrap"] = {{"resamples", s.bootstrap_resamples},
                    {"seed", s.bootstrap_seed},
                    {"confidence", kIntervalConfidence},
                    {"unit", "group"}};
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  for (const auto& r : s.rows) {
    nlohmann::ordered_json row;
    row["model"] = r.model;
    row["budget"] = r.budget < 0   ? nlohmann::ordered_json(nullptr)
                    : r.budget == 0 ? nlohmann::ordered_json("all")
                                    : nlohmann::ordered_json(r.budget);
    row["real_train_frames"] = r.real_train_frames;
    row["real"] = metrics_object(r.real);
    row["sim_val"] = metrics_object(r.sim_val);
    rows.push_back(row);
  }
  j["rows"] = rows;
  j["plots"] = s.plots;
  return j.dump(2) + "\n";
}

std::string transfer_markdown(const TransferSummary& s) {
  std::ostringstream o;
  o << "Task `" << s.task << "`: " << s.real_test_frames << " held-out real frames (" << s.real_test_groups
    << (s.real_test_groups == 1 ? " group" : " groups") << "), " << s.sim_val_frames << " sim validation frames ("
    << s.sim_val_groups << (s.sim_val_groups == 1 ? " group" : " groups")
    << "). L1 (lower is better): paper eq. 3 as a ratio of norms (RD per channel, BF global), "
    << "the per-cell reading, and the ratio over signal cells only (label > noise + 10 dB); noise leak: mean "
    << "predicted power over the noise on noise-only cells (dB, -inf = silent); PSNR in dB (higher is better). "
    << "[lo, hi]: 95 % bootstrap interval over frame groups (" << s.bootstrap_resamples << " resamples, seed "
    << s.bootstrap_seed << "); none with a single group (one recording has no between-scene spread). "
    << "`oracle_gated` (label on signal cells, zero elsewhere) is the headroom, not a competitor.";
  if (s.finetune_mix_fraction > 0)
    o << " Fine-tuning drew " << s.finetune_mix_fraction
      << " of its samples as analytic plane-wave frames with the sim dataset's device errors.";
  if (s.calibrated)
    o << " Every method, baselines included, saw a calibrated array: the sim dataset's device errors (fitted to the"
      << " recording) divided out of every frame, sim and real.";
  o << "\n";
  const auto& fields = method_metric_fields();
  for (const bool real : {true, false}) {
    o << "\n#### " << (real ? "Real test frames" : "Sim validation frames") << "\n\n| model | budget | real frames |";
    for (const auto& f : fields) o << " " << f.heading << " |";
    o << "\n|---|---|---|";
    for (std::size_t k = 0; k < fields.size(); ++k) o << "---|";
    o << "\n";
    for (const auto& r : s.rows) {
      o << "| " << r.model << " | " << (r.budget < 0 ? "-" : budget_label(r.budget)) << " | " << r.real_train_frames
        << " |";
      for (const auto& f : fields) o << " " << metric_cell(real ? r.real : r.sim_val, f) << " |";
      o << "\n";
    }
  }
  return o.str();
}

}  // namespace r2s2::train
