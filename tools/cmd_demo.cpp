// `r2s2 demo`: the README's main job on built-in defaults. It runs each available stage at small scale and
// writes DIR/report.html linking every image and table.
#include <filesystem>
#include <iostream>

#include "command.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/pipeline.h"
#include "r2s2/core/point_targets.h"
#include "r2s2/core/report.h"

namespace r2s2::tools {
namespace {

struct DemoArgs {
  std::string out = "out/main", radar;
  int threads = 0;
  bool quick = false;  // smallest scale, for the report test
};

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
    truth.push_back({fmt(t.range_m), fmt(t.velocity_mps), fmt(t.azimuth_rad * 180 / 3.14159265358979323846, 1), fmt(20 * std::log10(t.amplitude), 1)});
  report.table({"range (m)", "velocity (m/s)", "azimuth (deg)", "amplitude (dB)"}, truth, "Ground truth");
  std::vector<std::vector<std::string>> det;
  for (const auto& d : f.detections)
    det.push_back({fmt(d.range_m), fmt(d.velocity_mps), fmt(d.azimuth_deg, 1), fmt(d.snr_db, 1)});
  report.table({"range (m)", "velocity (m/s)", "azimuth (deg)", "SNR (dB)"}, det, "CFAR detections");
  report.images({"point_targets/rd.png", "point_targets/range_azimuth.png", "point_targets/bev.png"},
                {"range-Doppler", "range-azimuth", "bird's-eye view"});
  std::cout << "demo: point targets -> " << f.detections.size() << " detections\n";
}

void add_demo(CLI::App& app) {
  auto a = std::make_shared<DemoArgs>();
  a->radar = std::string(R2S2_SOURCE_DIR) + "/configs/radars/paper-16ch.json";
  auto* cmd = app.add_subcommand("demo", "The main job at small scale: every stage, one HTML report (DIR/report.html)");
  cmd->add_option("--out", a->out, "Output directory")->capture_default_str();
  cmd->add_option("--radar", a->radar, "Radar config JSON")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Threads (0 = all cores)")->capture_default_str();
  cmd->add_flag("--quick", a->quick, "Smallest scale (about a minute): for tests of the report");
  cmd->callback([a] {
    make_directories(a->out);
    HtmlReport report("r2s2 main job");
    point_target_stage(*a, report);
    report.write(a->out + "/report.html");
    std::cout << "demo: wrote " << a->out << "/report.html\n";
  });
}

RegisterCommand reg("demo", add_demo);

}  // namespace
}  // namespace r2s2::tools
