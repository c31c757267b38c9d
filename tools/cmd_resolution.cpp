// `r2s2 resolution`: measured angular resolution of a trained model against FFT, Burg and MUSIC baselines.
#include <iostream>
#include <sstream>

#include "command.h"
#include "r2s2/core/error.h"
#include "r2s2/core/resolution.h"
#include "r2s2/train/reconstructor.h"

namespace r2s2::tools {
namespace {

struct ResolutionArgs {
  std::string model, radar, out, snr = "10,20,30";
  int trials = 50, threads = 0;
  double min_sep = 0.5, max_sep = 70, step = 0.5;
  std::uint64_t seed = 1;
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

void add_resolution(CLI::App& app) {
  auto a = std::make_shared<ResolutionArgs>();
  auto* cmd = app.add_subcommand("resolution", "Two-target angular resolution: input FFT, full FFT, model, Burg, MUSIC");
  cmd->add_option("--model", a->model, "Trained checkpoint (superres task)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--radar", a->radar, "Radar config JSON (its ULA must match the model's)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "Output directory: resolution.json and plots")->required();
  cmd->add_option("--snr-db", a->snr, "Comma-separated per-channel cell SNRs in dB")->capture_default_str();
  cmd->add_option("--trials", a->trials, "Trials per SNR and separation")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--min-separation-deg", a->min_sep, "Sweep start")->capture_default_str();
  cmd->add_option("--max-separation-deg", a->max_sep, "Sweep end")->capture_default_str();
  cmd->add_option("--step-deg", a->step, "Sweep step")->capture_default_str();
  cmd->add_option("--seed", a->seed, "Seed of phases, pair centres and noise")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Threads (0 = all cores)")->capture_default_str();
  cmd->callback([a] {
    RadarConfig radar = load_radar_config(a->radar);
    const int threads = resolve_threads(a->threads);
    train::Reconstructor model(a->model, threads);
    if (model.ula_channels() != static_cast<int>(radar.azimuth_ula().channels.size()))
      throw Error(a->model + ": model completes a " + std::to_string(model.ula_channels()) + "-channel ULA but " +
                  a->radar + " has " + std::to_string(radar.azimuth_ula().channels.size()));
    ResolutionOptions o;
    o.snr_db = parse_list(a->snr, "--snr-db");
    o.trials = a->trials;
    o.min_separation_deg = a->min_sep;
    o.max_separation_deg = a->max_sep;
    o.step_deg = a->step;
    o.seed = a->seed;
    o.threads = threads;
    const std::vector<bool> known = model.default_known();
    for (int c = 0; c < static_cast<int>(known.size()); ++c)
      if (known[c]) o.input_channels.push_back(c);
    ResolutionSummary s = measure_angular_resolution(radar, o, model.completer(), "model");
    write_resolution_outputs(a->out, s);
    std::cout << "resolution (min separation resolved in >= 90% of trials at " << s.reference_snr_db << " dB):\n";
    for (std::size_t m = 0; m < s.methods.size(); ++m)
      std::cout << "  " << s.methods[m] << ": "
                << (s.min_separation_deg[m] > 0 ? std::to_string(s.min_separation_deg[m]) + " deg" : "not resolved in sweep") << "\n";
    std::cout << "wrote " << a->out << "/resolution.json\n";
  });
}

RegisterCommand reg("resolution", add_resolution);

}  // namespace
}  // namespace r2s2::tools
