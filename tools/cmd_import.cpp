// `r2s2 import`: a TI DCA1000 recording (capture description) into an r2s2 dataset.
// `r2s2 calibrate`: per-virtual-channel gains from a strong reflector in one frame of a recording.
#include <cstdio>
#include <iostream>

#include "command.h"
#include "r2s2/core/calibration.h"
#include "r2s2/core/capture.h"
#include "r2s2/core/ti_import.h"

namespace r2s2::tools {
namespace {

struct ImportArgs {
  std::string capture, out, input, subframe, calibration;
  int first_frame = 0, frames = -1, threads = 0;
  double validation_fraction = 0.2;
  unsigned long long seed = 0;
};

void add_import(CLI::App& app) {
  auto* cmd = app.add_subcommand("import", "Import a TI DCA1000 recording (capture description JSON) into a dataset");
  auto a = std::make_shared<ImportArgs>();
  cmd->add_option("--capture", a->capture, "Capture description JSON (configs/captures/*.json)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "Dataset directory to write (reruns resume)")->required();
  cmd->add_option("--input", a->input, "Directory holding the recording files (replaces the description's)");
  cmd->add_option("--subframe", a->subframe, "Sub-frame of an advanced frame to import (default: the description's)");
  cmd->add_option("--calibration", a->calibration, "Channel calibration JSON (r2s2 calibrate) applied to every frame")
      ->check(CLI::ExistingFile);
  cmd->add_option("--first-frame", a->first_frame, "First recording frame to import")->capture_default_str();
  cmd->add_option("--frames", a->frames, "Number of frames to import (at least 1; -1 = all)")->capture_default_str();
  cmd->add_option("--validation-fraction", a->validation_fraction, "Share of frames (the tail) held out for validation")
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "Split seed")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Worker threads (0 = all cores)")->capture_default_str();
  cmd->callback([a] {
    CaptureDescription capture = load_capture_description(a->capture);
    ImportOptions o;
    o.input_dir = a->input;
    o.subframe = a->subframe;
    if (!a->calibration.empty()) o.calibration = load_channel_calibration(a->calibration);
    o.first_frame = a->first_frame;
    o.max_frames = a->frames;
    o.validation_fraction = a->validation_fraction;
    o.split_seed = a->seed;
    o.threads = resolve_threads(a->threads);
    ImportSummary s = import_capture(capture, a->out, o);
    std::cout << "imported " << capture.name << " into " << a->out << ": " << s.report();
  });
}

struct CalibrateArgs {
  std::string capture, out, input, subframe;
  int frame = 0, range_bin = -1, min_range_bin = 2, reference_channel = 0, threads = 0;
  double azimuth_deg = 0.0, elevation_deg = 0.0;
};

void add_calibrate(CLI::App& app) {
  auto* cmd = app.add_subcommand("calibrate", "Estimate per-virtual-channel gains from a strong reflector in a recording");
  auto a = std::make_shared<CalibrateArgs>();
  cmd->add_option("--capture", a->capture, "Capture description JSON")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "Calibration JSON to write")->required();
  cmd->add_option("--input", a->input, "Directory holding the recording files (replaces the description's)");
  cmd->add_option("--subframe", a->subframe, "Sub-frame to calibrate (default: the description's)");
  cmd->add_option("--frame", a->frame, "Recording frame holding the reflector")->capture_default_str();
  cmd->add_option("--range-bin", a->range_bin, "Reflector range bin (-1 = strongest at zero Doppler)")->capture_default_str();
  cmd->add_option("--min-range-bin", a->min_range_bin, "Peak search starts at this range bin")->capture_default_str();
  cmd->add_option("--azimuth-deg", a->azimuth_deg, "Reflector azimuth in degrees (positive toward +X)")->capture_default_str();
  cmd->add_option("--elevation-deg", a->elevation_deg, "Reflector elevation in degrees (positive up)")->capture_default_str();
  cmd->add_option("--reference-channel", a->reference_channel, "Channel whose phase is zero")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Worker threads (0 = all cores)")->capture_default_str();
  cmd->callback([a] {
    CaptureDescription capture = load_capture_description(a->capture);
    const std::size_t sf = capture.find_subframe(a->subframe);
    CaptureRecording rec(capture, a->input);
    CalibrationOptions o;
    o.range_bin = a->range_bin;
    o.min_range_bin = a->min_range_bin;
    o.azimuth_deg = a->azimuth_deg;
    o.elevation_deg = a->elevation_deg;
    o.reference_channel = a->reference_channel;
    o.threads = resolve_threads(a->threads);
    ChannelCalibration cal = estimate_channel_calibration(rec.read_frame(a->frame, sf), capture.subframes[sf].radar, o);
    cal.source = (capture.source_path.empty() ? capture.name : capture.source_path) + ", sub-frame " +
                 capture.subframes[sf].name + ", frame " + std::to_string(a->frame);
    save_channel_calibration(cal, a->out);
    std::printf("reflector at range bin %d, Doppler bin %d, %.1f dB over the median; gains written to %s\n",
                cal.range_bin, cal.doppler_bin, cal.peak_to_median_db, a->out.c_str());
    for (std::size_t c = 0; c < cal.channels(); ++c)
      std::printf("  channel %2zu  tx %d rx %d  magnitude %.3f  phase %7.1f deg\n", c, cal.tx[c], cal.rx[c],
                  std::abs(cal.gains[c]), cal.phase_deg(c));
  });
}

RegisterCommand reg_import("import", add_import);
RegisterCommand reg_calibrate("calibrate", add_calibrate);

}  // namespace
}  // namespace r2s2::tools
