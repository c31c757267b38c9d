// `r2s2 demo`: the README's main job on built-in defaults (demo/main_job.h); writes DIR/report.html.
#include <iostream>

#include "command.h"
#include "r2s2/demo/main_job.h"

namespace r2s2::tools {
namespace {

void add_demo(CLI::App& app) {
  auto o = std::make_shared<demo::MainJobOptions>();
  o->radar_path = std::string(R2S2_SOURCE_DIR) + "/configs/radars/paper-16ch.json";
  o->shipped_model = std::string(R2S2_SOURCE_DIR) + "/models/paper-16ch-superres.pt";
  o->recipe_path = std::string(R2S2_SOURCE_DIR) + "/configs/train/local.json";
  auto* cmd = app.add_subcommand("demo", "The main job at small scale: every stage, one HTML report (DIR/report.html)");
  cmd->add_option("--out", o->out_dir, "Output directory")->capture_default_str();
  cmd->add_option("--radar", o->radar_path, "Radar config JSON")->capture_default_str();
  cmd->add_option("--threads", o->threads, "Threads (0 = all cores)")->capture_default_str();
  cmd->add_flag("--quick", o->quick, "Smallest scale (about a minute): for tests of the report");
  cmd->add_option("--recipe", o->recipe_path, "Training config of the short run")->capture_default_str()->check(CLI::ExistingFile);
  cmd->add_option("--shipped-model", o->shipped_model,
                  "Pretrained checkpoint evaluated beside the short run and used in the resolution study "
                  "(empty = none)")
      ->capture_default_str();
  cmd->callback([o] {
    const demo::MainJobSummary s = demo::run_main_job(*o);
    std::cout << "demo: wrote " << s.report_path << "\n";
  });
}

RegisterCommand reg("demo", add_demo);

}  // namespace
}  // namespace r2s2::tools
