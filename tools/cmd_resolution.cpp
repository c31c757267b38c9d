// `r2s2 resolution`: measured angular resolution of a trained model against FFT, Burg and MUSIC baselines,
// in the ideal and the training-like condition (core/resolution.h).
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

#include "command.h"
#include "r2s2/core/dataset.h"
#include "r2s2/core/error.h"
#include "r2s2/core/resolution.h"
#include "r2s2/train/reconstructor.h"

namespace r2s2::tools {
namespace {

struct ResolutionArgs {
  std::string model, radar, data, out, snr = "10,20,30", gains, phases, model_cube;
  ResolutionOptions o;
  bool ideal_only = false;
  int threads = 0;
};

std::vector<double> parse_list(const std::string& text, const std::string& what) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      std::size_t pos = 0;
      out.push_back(std::stod(item, &pos));
      if (pos != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw Error(what + ": '" + item + "' is not a number");
    }
  }
  if (out.empty()) throw Error(what + ": empty list");
  return out;
}

std::string deg_text(double v) {
  if (v < 0) return "not resolved in sweep";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f deg", v);
  return buf;
}

void add_resolution(CLI::App& app) {
  auto a = std::make_shared<ResolutionArgs>();
  ResolutionOptions& opt = a->o;
  auto* cmd = app.add_subcommand("resolution",
                                 "Two-target angular resolution (ideal and training-like): input FFT, full FFT, Burg, MUSIC, model");
  cmd->add_option("--model", a->model, "Trained checkpoint (superres task); without it only the baselines run")->check(CLI::ExistingFile);
  cmd->add_option("--radar", a->radar, "Radar config JSON (default: the dataset's, else the model's training radar)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--data", a->data, "Dataset whose manifest's provenance.device channel errors the training-like condition uses")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--out", a->out, "Output directory: resolution.json and plots")->required();
  cmd->add_option("--snr-db", a->snr, "Comma-separated per-channel cell SNRs in dB")->capture_default_str();
  cmd->add_option("--trials", opt.trials, "Trials per condition, SNR and separation")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--min-separation-deg", opt.min_separation_deg, "Sweep start")->capture_default_str();
  cmd->add_option("--max-separation-deg", opt.max_separation_deg, "Sweep end")->capture_default_str();
  cmd->add_option("--coarse-step-deg", opt.coarse_step_deg, "Coarse grid step before bisection")->capture_default_str();
  cmd->add_option("--precision-deg", opt.precision_deg, "Bisection stops at this bracket width")->capture_default_str();
  cmd->add_option("--weaker-target-db", opt.weaker_target_db, "Training-like: second target this much weaker")->capture_default_str();
  cmd->add_option("--velocity-fraction", opt.velocity_fraction,
                  "Training-like: common velocity uniform in +- this fraction of v_max, in (0, 1]")
      ->capture_default_str();
  cmd->add_option("--gains-db", a->gains, "Training-like: per virtual channel gains in dB (comma-separated; overrides --data)");
  cmd->add_option("--phases-deg", a->phases, "Training-like: per virtual channel phases in deg (comma-separated; overrides --data)");
  cmd->add_flag("--ideal-only", a->ideal_only, "Skip the training-like condition");
  cmd->add_option("--model-cube", a->model_cube,
                  "Range,Doppler bins of the cubes given to the model (0,0 = whole map; default: chosen on probe trials)");
  cmd->add_option("--window-tolerance", opt.window_tolerance,
                  "Largest relative change of the completed target cell a chosen model window may cause")
      ->capture_default_str();
  cmd->add_option("--seed", opt.seed, "Seed of phases, pair centres, velocities and noise")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Threads (0 = all cores)")->capture_default_str();
  cmd->callback([a] {
    ResolutionOptions o = a->o;
    const int threads = resolve_threads(a->threads);
    std::unique_ptr<train::Reconstructor> model;
    if (!a->model.empty()) model = std::make_unique<train::Reconstructor>(a->model, threads);
    RadarConfig radar;
    if (!a->radar.empty())
      radar = load_radar_config(a->radar);
    else if (!a->data.empty())
      radar = load_dataset_manifest(a->data).radar;
    else if (model)
      radar = model->radar();
    else
      throw Error("resolution: give --radar, --data or --model (the radar comes from one of them)");
    o.snr_db = parse_list(a->snr, "--snr-db");
    o.threads = threads;
    o.training_like = !a->ideal_only;
    if (!a->data.empty()) {
      const DeviceErrors& removed = model ? model->info().calibration : DeviceErrors{};
      if (!removed.ideal())
        throw Error("resolution: --data: the model " + a->model + " calibrates its array (data.calibrate), so its inputs "
                    "carry none of the dataset's device errors; leave out --data, or give what a calibration leaves "
                    "with --gains-db/--phases-deg");
      o.device = load_device_errors(a->data, radar);
    }
    if (!a->gains.empty() || !a->phases.empty()) {
      o.device = DeviceErrors{};
      if (!a->gains.empty()) o.device.channel_gains_db = parse_list(a->gains, "--gains-db");
      if (!a->phases.empty()) o.device.channel_phases_deg = parse_list(a->phases, "--phases-deg");
      o.device.source = "--gains-db/--phases-deg";
    }
    if (o.training_like && o.device.ideal())
      std::cout << "note: no device errors (" << (a->data.empty() ? std::string("no --data given") : o.device.source)
                << "); the training-like condition uses the ideal array\n";
    ChannelCompleter completer;
    if (model) {
      model->check_radar(radar, a->radar);
      const std::vector<bool> known = model->default_known();
      for (int c = 0; c < static_cast<int>(known.size()); ++c)
        if (known[c]) o.input_channels.push_back(c);
      completer = model->completer();
      if (!a->model_cube.empty()) {
        const std::vector<double> rd = parse_list(a->model_cube, "--model-cube");
        if (rd.size() != 2 || rd[0] < 0 || rd[1] < 0 || rd[0] != static_cast<int>(rd[0]) || rd[1] != static_cast<int>(rd[1]))
          throw Error("--model-cube: give two non-negative whole bin counts, e.g. 32,48");
        completer = model->completer(static_cast<int>(rd[0]), static_cast<int>(rd[1]));
      }
    }
    ResolutionSummary s = measure_angular_resolution(radar, o, completer, "model");
    write_resolution_outputs(a->out, s);
    for (const auto& cond : s.conditions) {
      std::cout << "resolution, " << cond.name << " (" << cond.description << "):\n";
      std::cout << "  min separation resolved in >= " << o.required_probability * 100 << "% of " << o.trials
                << " trials, by SNR (dB):\n";
      for (std::size_t m = 0; m < s.methods.size(); ++m) {
        std::cout << "    " << s.methods[m] << ":";
        for (double snr : o.snr_db) {
          const ResolutionCurve* c = s.curve(cond.name, s.methods[m], snr);
          std::cout << "  " << snr << " dB " << deg_text(c ? c->min_separation_deg : -1);
        }
        std::cout << "\n";
      }
    }
    if (s.model_range_bins > 0) {
      std::cout << "model cubes: " << s.model_range_bins << " range x " << s.model_doppler_bins << " Doppler bins";
      if (s.model_window_deviation >= 0)
        std::cout << " (largest change of the completed target cell against the whole map on the probes: "
                  << s.model_window_deviation << ")";
      std::cout << "\n";
    }
    std::printf("study took %.1f s; wrote %s/resolution.json\n", s.seconds, a->out.c_str());
  });
}

RegisterCommand reg("resolution", add_resolution);

}  // namespace
}  // namespace r2s2::tools
