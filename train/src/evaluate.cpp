// `r2s2 eval` (evaluate.h): a model and the baselines on a split, metrics with group intervals and
// the per-frame images.
#include "r2s2/train/evaluate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <tuple>

#include <nlohmann/json.hpp>

#include "r2s2/core/baselines.h"
#include "r2s2/core/beamform.h"
#include "r2s2/core/bev.h"
#include "r2s2/core/dataset.h"
#include "r2s2/core/error.h"
#include "r2s2/core/image.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/metrics.h"
#include "r2s2/core/npy.h"
#include "r2s2/core/parallel.h"
#include "r2s2/core/range_doppler.h"
#include "r2s2/train/data.h"
#include "r2s2/train/reconstructor.h"

namespace r2s2::train {

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// Zeroes channels outside the partition's array (they take part in neither prediction nor metrics).
void restrict_to_array(RangeDopplerCube& cube, const Partition& p) {
  const std::size_t plane = cube.dim(1) * cube.dim(2);
  for (int c = 0; c < p.ula_channels; ++c)
    if (!p.in_array[c]) std::fill(cube.plane(c), cube.plane(c) + plane, cfloat(0, 0));
}

// Range-Doppler power summed over the given channels; rows: far range at the top.
Array2<float> rd_power(const RangeDopplerCube& cube, const std::vector<int>& channels) {
  const std::size_t r = cube.dim(1), d = cube.dim(2);
  Array2<float> out(r, d, 0.0f);
  for (int c : channels)
    for (std::size_t i = 0; i < r; ++i)
      for (std::size_t j = 0; j < d; ++j) out(r - 1 - i, j) += std::norm(cube(c, i, j));
  return out;
}

// Heat map PNG of linear power, 2 px per cell and at least 240 px a side; NaN cells grey.
void write_power_map(const std::string& path, const Array2<float>& power, HeatmapOptions o) {
  o.input_is_power = true;
  o.target_width = std::max<int>(240, static_cast<int>(power.cols()) * 2);
  o.target_height = std::max<int>(240, static_cast<int>(power.rows()) * 2);
  write_png(path, render_heatmap(power, o));
}

HeatmapOptions map_plot(const std::string& title, const char* x_label, const char* y_label) {
  HeatmapOptions p;
  p.title = title;
  p.x_label = x_label;
  p.y_label = y_label;
  return p;
}

// The two views of a bird's-eye view: its map and the plot that draws it.
const Array2<float>& bev_image_of(const UlaBirdsEye& b) { return b.bev.image; }
HeatmapOptions bev_plot(const UlaBirdsEye& b, const std::string& title) {
  HeatmapOptions p = map_plot(title, "x (m)", "y (m)");
  p.x_min = b.bev.x_min_m;
  p.x_max = b.bev.x_max_m;
  p.y_min = b.bev.y_min_m;
  p.y_max = b.bev.y_max_m;
  return p;
}

const Array2<float>& range_azimuth_of(const UlaBirdsEye& b) { return b.range_azimuth; }
HeatmapOptions range_azimuth_plot(const UlaBirdsEye& b, const std::string& title) {
  HeatmapOptions p = map_plot(title, "azimuth (deg)", "range (m)");
  p.x_min = b.az_min_deg;
  p.x_max = b.az_max_deg;
  p.y_min = 0;
  p.y_max = b.range_max_m;
  return p;
}

// Range-azimuth and bird's-eye images of the input array (zeros where not measured), the completed and the
// label array, completed and label on one colour scale (the label's peak), and range-Doppler maps of the
// predicted channels.
void render_frame(const std::string& prefix, const RangeDopplerCube& input, const RangeDopplerCube& pred,
                  const RangeDopplerCube& label, const std::vector<int>& label_channels, int nfft,
                  const RadarConfig& radar, const std::string& tag) {
  const UlaBirdsEye bl = ula_birds_eye(label, radar, nfft), bp = ula_birds_eye(pred, radar, nfft),
                    bi = ula_birds_eye(input, radar, nfft);
  // One view (bird's-eye or range-azimuth) of the three arrays. The input array has fewer channels: its own
  // peak sets its scale so its shape stays visible; predicted and label share the label's peak.
  auto write_view = [&](const std::string& view, const Array2<float>& (*map)(const UlaBirdsEye&),
                        HeatmapOptions (*plot)(const UlaBirdsEye&, const std::string&)) {
    write_power_map(prefix + "_" + view + "_input.png", map(bi), plot(bi, tag + " input array"));
    const double top = max_power_db(map(bl));
    for (const auto& [b, part, title] : {std::tuple<const UlaBirdsEye&, const char*, const char*>{bp, "pred", " predicted"},
                                         {bl, "label", " label"}}) {
      HeatmapOptions p = plot(b, tag + title);
      p.max_db = top;
      write_power_map(prefix + "_" + view + "_" + part + ".png", map(b), p);
    }
  };
  write_view("bev", bev_image_of, bev_plot);
  write_view("ra", range_azimuth_of, range_azimuth_plot);
  if (label_channels.empty()) return;
  HeatmapOptions rd = map_plot("", "velocity (m/s)", "range (m)");
  const double dv = radar.velocity_resolution_mps(), bins = static_cast<double>(label.dim(2));
  rd.x_min = radar.velocity_of_bin(0) - 0.5 * dv;
  rd.x_max = rd.x_min + bins * dv;
  rd.y_min = 0;
  rd.y_max = static_cast<double>(label.dim(1)) * radar.range_resolution_m();
  const Array2<float> rd_label = rd_power(label, label_channels);
  rd.max_db = max_power_db(rd_label);
  rd.title = tag + " range-Doppler, predicted channels";
  write_power_map(prefix + "_rd_pred.png", rd_power(pred, label_channels), rd);
  rd.title = tag + " range-Doppler, label channels";
  write_power_map(prefix + "_rd_label.png", rd_label, rd);
}

const char* const kOracle = "oracle_gated";

// JSON has no infinities or NaN: non-finite figures are written as null.
nlohmann::ordered_json json_number(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

// Fixed-point text; "-inf" / "inf" for infinities, "-" for NaN (undefined).
std::string format_value(double v, int digits) {
  if (std::isnan(v)) return "-";
  if (std::isinf(v)) return v < 0 ? "-inf" : "inf";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

MethodMetrics method_metrics(const std::string& name, const MetricsSummary& s) {
  MethodMetrics m;
  m.name = name;
  auto set = [&](double MethodMetrics::*value, Interval MethodMetrics::*ci, double ReconstructionMetrics::*figure) {
    m.*value = s.mean.*figure;
    m.*ci = {s.ci_lo.*figure, s.ci_hi.*figure};
  };
  using M = MethodMetrics;
  using R = ReconstructionMetrics;
  set(&M::rd_l1, &M::rd_l1_ci95, &R::rd_l1);
  set(&M::bf_l1, &M::bf_l1_ci95, &R::bf_l1);
  set(&M::rd_l1_cell, &M::rd_l1_cell_ci95, &R::rd_l1_cell);
  set(&M::bf_l1_cell, &M::bf_l1_cell_ci95, &R::bf_l1_cell);
  set(&M::signal_rd_l1, &M::signal_rd_l1_ci95, &R::signal_rd_l1);
  set(&M::signal_bf_l1, &M::signal_bf_l1_ci95, &R::signal_bf_l1);
  set(&M::noise_leak_db, &M::noise_leak_db_ci95, &R::noise_leak_db);
  set(&M::rd_psnr_db, &M::rd_psnr_db_ci95, &R::rd_psnr_db);
  set(&M::bf_psnr_db, &M::bf_psnr_db_ci95, &R::bf_psnr_db);
  return m;
}

void check_eval_options(const EvalOptions& opt) {
  if (opt.out_dir.empty()) throw Error("eval: no output directory (--out)");
  if (opt.bootstrap_resamples < 1)
    throw Error("eval: bootstrap_resamples (--bootstrap-resamples) must be >= 1, got " +
                std::to_string(opt.bootstrap_resamples));
  if (!std::isfinite(opt.signal_over_noise_db))
    throw Error("eval: signal_over_noise_db (--signal-db) must be finite, got " +
                std::to_string(opt.signal_over_noise_db));
}

// The frames of the split ("all": every frame), at most max_frames of them (first by index).
std::vector<int> eval_frames(const DatasetManifest& manifest, const EvalOptions& opt) {
  std::vector<int> frames;
  if (opt.split == "all") {
    for (const auto& f : manifest.frames) frames.push_back(f.index);
  } else {
    frames = manifest.frame_indices(parse_split(opt.split));
  }
  if (opt.max_frames > 0 && static_cast<int>(frames.size()) > opt.max_frames) frames.resize(opt.max_frames);
  if (frames.empty()) throw Error(opt.dataset_dir + ": no frames in split '" + opt.split + "'");
  return frames;
}

// The bootstrap resamples scenes: each frame's manifest group (a frame without one is its own group).
std::vector<std::string> frame_groups(const DatasetManifest& manifest, const std::vector<int>& frames) {
  std::map<int, std::string> group_of;
  for (const auto& f : manifest.frames)
    group_of[f.index] = f.group.empty() ? "frame " + std::to_string(f.index) : f.group;
  std::vector<std::string> groups;
  for (int f : frames) groups.push_back(group_of[f]);
  return groups;
}

}  // namespace

EvalSummary evaluate(const EvalOptions& opt) {
  check_eval_options(opt);
  Reconstructor model(opt.model_path, opt.threads);
  const CheckpointInfo& info = model.info();
  const Partition& part = model.partition();
  const DatasetManifest manifest = load_dataset_manifest(opt.dataset_dir);
  const std::vector<int> frames = eval_frames(manifest, opt);
  if (part.kind == TaskKind::Missing && opt.fixed_missing > part.max_missing && !opt.quiet)
    std::cerr << "r2s2 eval: note: " << opt.fixed_missing << " missing channels is beyond the " << part.max_missing
              << " the model was trained with\n";
  model.check_radar(manifest.radar, opt.dataset_dir);
  // Calibrated as the model's training data was: every method sees the same array.
  const RangeDopplerProcessor processor(
      manifest.radar, range_doppler_options(info.config.data, info.calibration));
  make_directories(opt.out_dir);
  if (opt.image_frames > 0) make_directories(opt.out_dir + "/frames");

  std::vector<std::string> names = {"model"};
  if (opt.baselines) {
    for (const auto& b : reconstruction_names()) names.push_back(b);
    names.push_back(kOracle);
  }
  const std::vector<std::string> groups = frame_groups(manifest, frames);
  MetricOptions metric_options;
  metric_options.signal_over_noise_db = opt.signal_over_noise_db;
  // The baselines see the dataset radar's TDM slots (the TDM-aware ones, burg and plane_wave, use them).
  ReconstructionOptions baseline_options;
  baseline_options.threads = opt.threads;
  set_tdm_slots(baseline_options, manifest.radar);
  std::vector<std::vector<ReconstructionMetrics>> per_frame(names.size());
  std::vector<bool> extrapolates(names.size(), false);
  double model_ms = 0;
  int rendered = 0;
  const int batch = std::max(1, opt.batch_size);
  for (std::size_t start = 0; start < frames.size(); start += static_cast<std::size_t>(batch)) {
    const std::size_t end = std::min(frames.size(), start + static_cast<std::size_t>(batch));
    const std::size_t n = end - start;
    std::vector<RangeDopplerCube> labels(n);
    std::vector<std::vector<bool>> known(n);
    parallel_for(n, opt.threads, [&](std::size_t a, std::size_t b) {
      for (std::size_t i = a; i < b; ++i) {
        labels[i] = extract_ula(processor.process(read_dataset_frame(opt.dataset_dir, manifest, frames[start + i])),
                                manifest.radar);
        restrict_to_array(labels[i], part);
        known[i] = part.known_mask(mask_seed(info.config.seed, -1, frames[start + i]), opt.fixed_missing);
      }
    });
    const auto t0 = Clock::now();
    const std::vector<RangeDopplerCube> preds = model.reconstruct(labels, known);
    model_ms += ms_since(t0);
    for (std::size_t i = 0; i < n; ++i) {
      const std::vector<int> evaluated = part.labels_for(known[i]);
      per_frame[0].push_back(reconstruction_metrics(preds[i], labels[i], evaluated, opt.beam_nfft, metric_options));
      for (std::size_t k = 1; k < names.size(); ++k) {
        RangeDopplerCube cube = labels[i];
        if (names[k] == kOracle) {
          cube = oracle_gated(labels[i], evaluated, metric_options);
        } else {
          const ReconstructionMethod method = parse_reconstruction(names[k]);
          reconstruct_channels(cube, known[i], method, baseline_options);
          if (reconstruction_extrapolates(method, known[i])) extrapolates[k] = true;
        }
        restrict_to_array(cube, part);
        per_frame[k].push_back(reconstruction_metrics(cube, labels[i], evaluated, opt.beam_nfft, metric_options));
      }
      if (rendered < opt.image_frames) {
        RangeDopplerCube input = labels[i];
        reconstruct_channels(input, known[i], ReconstructionMethod::ZeroFill, baseline_options);
        render_frame(opt.out_dir + "/frames/" + dataset_frame_name(frames[start + i]), input, preds[i], labels[i],
                     evaluated, std::max(64, part.ula_channels), manifest.radar,
                     "frame " + std::to_string(frames[start + i]));
        ++rendered;
      }
    }
    if (!opt.quiet)
      std::cerr << "\rr2s2 eval: " << end << "/" << frames.size() << " frames" << (end == frames.size() ? "\n" : "")
                << std::flush;
  }
  EvalSummary s;
  s.task = task_name(part.kind);
  s.split = opt.split;
  s.frames = static_cast<int>(frames.size());
  s.model_ms_per_frame = model_ms / static_cast<double>(frames.size());
  s.signal_over_noise_db = opt.signal_over_noise_db;
  s.bootstrap_resamples = opt.bootstrap_resamples;
  s.bootstrap_seed = opt.bootstrap_seed;
  BootstrapOptions bootstrap;
  bootstrap.resamples = opt.bootstrap_resamples;
  bootstrap.seed = opt.bootstrap_seed;
  bootstrap.confidence = kIntervalConfidence;
  for (std::size_t k = 0; k < names.size(); ++k) {
    const MetricsSummary sum = summarise_metrics(per_frame[k], groups, bootstrap);
    s.groups = static_cast<int>(sum.groups);
    s.methods.push_back(method_metrics(names[k], sum));
    s.methods.back().extrapolates = extrapolates[k];
  }
  write_text_atomic(opt.out_dir + "/metrics.json", metrics_json(s));
  write_text_atomic(opt.out_dir + "/metrics.md", metrics_markdown(s));
  return s;
}

const std::vector<MethodMetricField>& method_metric_fields() {
  using M = MethodMetrics;
  static const std::vector<MethodMetricField> fields = {
      {"rd_l1", "RD L1", 4, &M::rd_l1, &M::rd_l1_ci95},
      {"bf_l1", "BF L1", 4, &M::bf_l1, &M::bf_l1_ci95},
      {"rd_l1_cell", "RD L1 cell", 4, &M::rd_l1_cell, &M::rd_l1_cell_ci95},
      {"bf_l1_cell", "BF L1 cell", 4, &M::bf_l1_cell, &M::bf_l1_cell_ci95},
      {"signal_rd_l1", "signal RD L1", 4, &M::signal_rd_l1, &M::signal_rd_l1_ci95},
      {"signal_bf_l1", "signal BF L1", 4, &M::signal_bf_l1, &M::signal_bf_l1_ci95},
      {"noise_leak_db", "noise leak (dB)", 2, &M::noise_leak_db, &M::noise_leak_db_ci95},
      {"rd_psnr_db", "RD PSNR (dB)", 2, &M::rd_psnr_db, &M::rd_psnr_db_ci95},
      {"bf_psnr_db", "BF PSNR (dB)", 2, &M::bf_psnr_db, &M::bf_psnr_db_ci95},
  };
  return fields;
}

std::string metric_cell(const MethodMetrics& m, const MethodMetricField& f) {
  const double v = m.*(f.value);
  const Interval& ci = m.*(f.ci95);
  std::string cell = format_value(v, f.digits);
  // The mean alone when it is undefined, when it has no interval (a single group), or when all is one infinity.
  if (std::isnan(v) || std::isnan(ci.lo) || std::isnan(ci.hi) || (std::isinf(v) && ci.lo == v && ci.hi == v))
    return cell;
  return cell + " [" + format_value(ci.lo, f.digits) + ", " + format_value(ci.hi, f.digits) + "]";
}

std::string metrics_json(const EvalSummary& s) {
  nlohmann::ordered_json methods = nlohmann::ordered_json::object();
  for (const auto& m : s.methods) {
    nlohmann::ordered_json o = nlohmann::ordered_json::object();
    for (const auto& f : method_metric_fields()) {
      o[f.name] = json_number(m.*(f.value));
      const Interval& ci = m.*(f.ci95);
      o[std::string(f.name) + "_ci95"] = {json_number(ci.lo), json_number(ci.hi)};
    }
    if (m.name != "model" && m.name != kOracle) o["extrapolates"] = m.extrapolates;
    methods[m.name] = o;
  }
  nlohmann::ordered_json j = {{"task", s.task},
                              {"split", s.split},
                              {"frames", s.frames},
                              {"groups", s.groups},
                              {"signal_over_noise_db", s.signal_over_noise_db},
                              {"bootstrap",
                               {{"resamples", s.bootstrap_resamples},
                                {"seed", s.bootstrap_seed},
                                {"confidence", kIntervalConfidence},
                                {"unit", "group"}}},
                              {"methods", methods}};
  return j.dump(2) + "\n";
}

std::string metrics_markdown(const EvalSummary& s) {
  std::ostringstream o;
  o << "Task `" << s.task << "`, split `" << s.split << "`, " << s.frames << " frames in " << s.groups
    << " groups. L1: paper eq. 3 as a ratio of norms (paper reading) and per cell (cell reading), lower is better; "
    << "signal L1 over cells more than " << s.signal_over_noise_db << " dB above the frame's noise; "
    << "noise leak: mean predicted power over the noise on noise-only cells (dB, -inf = silent); PSNR in dB, higher is "
    << "better. [lo, hi]: 95 % bootstrap interval over groups (" << s.bootstrap_resamples << " resamples, seed "
    << s.bootstrap_seed << (s.groups < 2 ? "; none here: a single group" : "")
    << "). `oracle_gated` (label on signal cells, zero elsewhere) is the headroom, not a method. "
    << "Model reconstruction " << format_value(s.model_ms_per_frame, 2) << " ms/frame.\n\n";
  o << "| method |";
  for (const auto& f : method_metric_fields()) o << " " << f.heading << " |";
  o << "\n|---|";
  for (std::size_t k = 0; k < method_metric_fields().size(); ++k) o << "---|";
  o << "\n";
  for (const auto& m : s.methods) {
    o << "| " << m.name << (m.extrapolates ? " (extrapolates)" : "") << " |";
    for (const auto& f : method_metric_fields()) o << " " << metric_cell(m, f) << " |";
    o << "\n";
  }
  return o.str();
}

InferSummary infer(const InferOptions& opt) {
  Reconstructor model(opt.model_path, opt.threads);
  const Partition& part = model.partition();
  const RadarConfig radar = opt.radar_path.empty() ? model.radar() : load_radar_config(opt.radar_path);
  // Superres and sparse models always fill their own fixed positions; a --missing list would be ignored.
  if (!opt.missing.empty() && part.kind != TaskKind::Missing)
    throw Error("--missing: " + opt.model_path + " is a '" + task_name(part.kind) +
                "' model, whose known channels are fixed by its task; --missing applies only to 'missing' models");
  std::vector<std::string> inputs;
  namespace fs = std::filesystem;
  if (fs::is_directory(opt.input_path)) {
    for (const auto& e : fs::directory_iterator(opt.input_path))
      if (e.is_regular_file() && e.path().extension() == ".npy") inputs.push_back(e.path().string());
    std::sort(inputs.begin(), inputs.end());
    if (inputs.empty()) throw Error(opt.input_path + ": no .npy frames in the directory");
  } else {
    if (!fs::exists(opt.input_path)) throw Error(opt.input_path + ": no such file or directory");
    inputs.push_back(opt.input_path);
  }
  make_directories(opt.out_dir);
  InferSummary s;
  for (const auto& in : inputs) {
    InferFrame f;
    f.input = in;
    const AdcCube adc = read_adc_cube(in, radar);
    auto t0 = Clock::now();
    RangeDopplerCube rd = model.ula_range_doppler(adc, radar);
    restrict_to_array(rd, part);
    f.processing_ms = ms_since(t0);
    std::vector<bool> known = model.default_known();
    if (part.kind == TaskKind::Missing) {
      known.assign(part.ula_channels, true);
      if (!opt.missing.empty()) {
        for (int c : opt.missing) {
          if (c < 0 || c >= part.ula_channels) throw Error("--missing: position " + std::to_string(c) + " outside the ULA");
          known[c] = false;
        }
      } else {
        const std::size_t plane = rd.dim(1) * rd.dim(2);
        for (int c = 0; c < part.ula_channels; ++c)
          known[c] = std::any_of(rd.plane(c), rd.plane(c) + plane, [](cfloat v) { return v != cfloat(0, 0); });
        if (std::all_of(known.begin(), known.end(), [](bool k) { return k; }))
          throw Error(in + ": no channel is all zero; pass --missing to say which channels to fill");
      }
    }
    t0 = Clock::now();
    const RangeDopplerCube full = model.reconstruct(rd, known);
    f.reconstruction_ms = ms_since(t0);
    const std::string stem = fs::path(in).stem().stem().string();
    f.output = opt.out_dir + "/" + stem + ".rd.npy";
    write_cube_npy(f.output, full);
    if (opt.images) {
      RangeDopplerCube input = rd;
      for (int c = 0; c < part.ula_channels; ++c)
        if (!known[c]) std::fill(input.plane(c), input.plane(c) + rd.dim(1) * rd.dim(2), cfloat(0, 0));
      const UlaBirdsEye a = ula_birds_eye(input, radar, opt.beam_nfft), b = ula_birds_eye(full, radar, opt.beam_nfft);
      write_power_map(opt.out_dir + "/" + stem + "_bev_input.png", a.bev.image, bev_plot(a, stem + " input array"));
      write_power_map(opt.out_dir + "/" + stem + "_bev_pred.png", b.bev.image, bev_plot(b, stem + " completed array"));
    }
    s.frames.push_back(f);
  }
  const std::size_t skip = s.frames.size() > 1 ? 1 : 0;
  double rec = 0, tot = 0;
  for (std::size_t i = skip; i < s.frames.size(); ++i) {
    rec += s.frames[i].reconstruction_ms;
    tot += s.frames[i].reconstruction_ms + s.frames[i].processing_ms;
  }
  const double n = static_cast<double>(s.frames.size() - skip);
  s.mean_reconstruction_ms = rec / n;
  s.mean_total_ms = tot / n;
  return s;
}

}  // namespace r2s2::train
