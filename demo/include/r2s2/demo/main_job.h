#pragma once
// The README's main job (`r2s2 demo`, scripts/main.sh): every stage at small scale, one HTML report.
//   point targets -> core chain; procedural scenes -> simulated dataset (pipeline); a short training run
//   with the shipped models' recipe (train); evaluation of it, the shipped model and the baselines; the
//   two-target resolution study with the shipped model (core resolution.h).
// Writes OUT/report.html and, per stage, OUT/point_targets, dataset, dataset_frame, run, eval,
// eval_shipped, resolution.
#include <string>
#include <vector>

namespace r2s2::demo {

struct MainJobOptions {
  std::string out_dir = "out/main";  // output directory (created)
  std::string radar_path;            // radar config JSON (required)
  std::string recipe_path;           // training config of the short run (required)
  std::string shipped_model;         // pretrained checkpoint shown beside the short run; empty = none
  int threads = 0;                   // 0 = all cores
  bool quick = false;                // smallest scale (about a minute), for tests of the report
};

struct MainJobSummary {
  std::string report_path;                          // OUT/report.html
  std::vector<std::pair<std::string, double>> stage_seconds;  // wall time per stage, in order
  bool shipped_model_used = false;                  // false: none given, or its radar does not match
};

// Runs every stage and writes the report; throws r2s2::Error naming the file on bad inputs.
MainJobSummary run_main_job(const MainJobOptions& options);

}  // namespace r2s2::demo
