// `r2s2 fit-hardware`: fit the simulator's hardware model to imported real frames (docs/sim.md).
#include <iostream>

#include "command.h"
#include "r2s2/core/io_util.h"
#include "r2s2/sim/hardware_fit.h"

namespace r2s2::tools {
namespace {

struct FitArgs {
  std::string real, radar, out, report;
  int frames = 0, threads = 0;
};

void add_fit_hardware(CLI::App& app) {
  auto* cmd = app.add_subcommand("fit-hardware",
                                 "Fit noise figure, leakage and channel gain/phase errors to real frames; write sim options JSON");
  auto a = std::make_shared<FitArgs>();
  cmd->add_option("--real", a->real, "Dataset of imported real frames (r2s2 import)")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--radar", a->radar, "Radar JSON whose receiver gain and ADC scale convert counts to volts")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "Sim options JSON to write (r2s2 sim/dataset --options)")->required();
  cmd->add_option("--report", a->report, "Fit report JSON (statistics and noise floor per range bin); default OUT with .report.json");
  cmd->add_option("--frames", a->frames, "Use at most this many frames (0 = all)")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Worker threads (0 = all cores)")->capture_default_str();
  cmd->callback([a] {
    sim::HardwareFitOptions o;
    o.max_frames = a->frames;
    o.threads = resolve_threads(a->threads);
    const sim::HardwareFitSummary s = sim::fit_hardware(a->real, load_radar_config(a->radar), o);
    write_text_atomic(a->out, sim::sim_options_to_json(s.options));
    std::string report = a->report;
    if (report.empty()) {
      report = a->out;
      if (report.size() > 5 && report.compare(report.size() - 5, 5, ".json") == 0) report.resize(report.size() - 5);
      report += ".report.json";
    }
    write_text_atomic(report, sim::hardware_fit_report_json(s));
    std::cout << "fit-hardware: " << s.frames << " frames, noise " << s.noise_sigma_counts << " counts/component (NF "
              << s.noise_figure_db << " dB), rms " << s.rms_dbfs << " dBFS, leakage " << s.leakage_over_noise_db
              << " dB over noise (" << s.tx_rx_leakage_db << " dB model), " << s.channel_cells
              << " static cells for channel errors\n  wrote " << a->out << " and " << report << "\n";
  });
}

RegisterCommand reg("fit-hardware", add_fit_hardware);

}  // namespace
}  // namespace r2s2::tools

