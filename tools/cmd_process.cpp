// `r2s2 process`: one ADC cube (or the built-in point targets) through the core chain, images and detections out.
#include <iostream>

#include "command.h"
#include "r2s2/core/cfar.h"
#include "r2s2/core/dataset.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/npy.h"
#include "r2s2/core/pipeline.h"
#include "r2s2/core/point_targets.h"
#include "r2s2/core/tdm.h"

namespace r2s2::tools {
namespace {

struct ProcessArgs {
  std::string radar, in, out, window = "hann", doppler_window, beamformer = "fft", cfar = "ca", calibration;
  int azimuth_bins = 64, threads = 0;
  double pfa = 1e-4;
  bool remove_dc = false, remove_static = false, no_tdm = false, no_disambiguation = false, alias_stats = false;
};

void add_process(CLI::App& app) {
  auto a = std::make_shared<ProcessArgs>();
  auto* cmd = app.add_subcommand("process", "Range-Doppler, beamforming, CFAR and images for one ADC cube");
  cmd->add_option("--radar", a->radar, "Radar config JSON")->required()->check(CLI::ExistingFile);
  cmd->add_option("--in", a->in, "ADC cube .npy (channels, chirps, samples); omitted: built-in point targets");
  cmd->add_option("--out", a->out, "Output directory")->required();
  cmd->add_option("--window", a->window, "Range window: rect, hann, hamming, blackman, blackman-harris, taylor[:SLL[:NBAR]], chebyshev[:SLL]")
      ->capture_default_str();
  cmd->add_option("--doppler-window", a->doppler_window, "Doppler window (default: same as --window)");
  cmd->add_option("--beamformer", a->beamformer, "fft, bartlett, capon, music or esprit")->capture_default_str();
  cmd->add_option("--cfar", a->cfar, "ca or os")->capture_default_str();
  cmd->add_option("--pfa", a->pfa, "CFAR design false-alarm probability")->capture_default_str();
  cmd->add_option("--azimuth-bins", a->azimuth_bins, "Azimuth bins (FFT length or angle grid)")->capture_default_str();
  cmd->add_flag("--remove-dc", a->remove_dc, "Subtract each chirp's mean");
  cmd->add_flag("--remove-static", a->remove_static, "Subtract the mean over chirps (static clutter)");
  cmd->add_flag("--no-tdm-compensation", a->no_tdm, "Skip the TDM-MIMO Doppler phase compensation (and disambiguation)");
  cmd->add_flag("--no-tdm-disambiguation", a->no_disambiguation,
                "Keep the measured (aliased) Doppler: no per-cell TDM alias hypothesis, velocities within +-v_max");
  cmd->add_flag("--alias-stats", a->alias_stats,
                "Also write alias_stats.json: share of cells > 10 dB above the noise with a nonzero TDM alias hypothesis");
  cmd->add_option("--threads", a->threads, "Threads (0 = all cores)")->capture_default_str();
  cmd->callback([a] {
    RadarConfig cfg = load_radar_config(a->radar);
    ProcessOptions o;
    o.threads = resolve_threads(a->threads);
    o.range_doppler.range_window = parse_window(a->window);
    o.range_doppler.doppler_window = parse_window(a->doppler_window.empty() ? a->window : a->doppler_window);
    o.range_doppler.remove_dc = a->remove_dc;
    o.range_doppler.remove_static_clutter = a->remove_static;
    o.range_doppler.compensate_tdm = !a->no_tdm;
    o.range_doppler.disambiguate_tdm = !a->no_disambiguation;
    o.beamformer = parse_beamformer(a->beamformer);
    o.beamform.azimuth_bins = a->azimuth_bins;
    o.detection.cfar.kind = parse_cfar(a->cfar);
    o.detection.cfar.pfa = a->pfa;
    AdcCube cube;
    if (a->in.empty()) {
      PointTargetCubeOptions po;
      po.noise_power = 1e-3;
      po.threads = o.threads;
      cube = point_target_cube(cfg, demo_point_targets(cfg), po);
      std::cout << "process: no --in given, using the built-in point-target cube\n";
    } else {
      cube = read_adc_cube(a->in, cfg);
    }
    FrameProcessor proc(cfg, o);
    ProcessedFrame f = proc.process(cube);
    write_processed_frame(a->out, f, cfg);
    std::cout << "process: " << f.detections.size() << " detections; wrote " << a->out
              << "/{rd.npy,detections.json,rd.png,range_azimuth.png,bev.png}\n";
    if (a->alias_stats) {
      const TdmAliasStats st = tdm_alias_stats(f.range_doppler, f.tdm.hypothesis);
      write_text_atomic(a->out + "/alias_stats.json", tdm_alias_stats_to_json(st));
      std::cout << "process: " << st.nonzero_cells << " of " << st.signal_cells
                << " signal cells carry a nonzero TDM alias hypothesis"
                << (f.tdm.applied ? "" : " (disambiguation off or not possible)") << "; wrote " << a->out
                << "/alias_stats.json\n";
    }
  });
}

RegisterCommand reg("process", add_process);

}  // namespace
}  // namespace r2s2::tools
