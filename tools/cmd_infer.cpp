// `r2s2 infer`: complete the array of one ADC frame or a directory of frames; prints latency per frame.
#include <cstdio>
#include <iostream>

#include "command.h"
#include "r2s2/train/evaluate.h"

namespace r2s2::tools {
namespace {

void add_infer(CLI::App& app) {
  auto* cmd = app.add_subcommand("infer", "Reconstruct the full array of ADC frames with a trained model");
  auto o = std::make_shared<train::InferOptions>();
  cmd->add_option("--model", o->model_path, "Checkpoint")->required()->check(CLI::ExistingFile);
  cmd->add_option("--in", o->input_path, "ADC cube .npy or a directory of them")->required();
  cmd->add_option("--out", o->out_dir, "Output directory: NAME.rd.npy and beamformer images")->required();
  cmd->add_option("--radar", o->radar_path, "Radar config of the frames (default: the training radar)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--missing", o->missing, "missing task: ULA positions to fill (default: all-zero channels)");
  cmd->add_option("--threads", o->threads, "Threads (0 = all cores)")->check(CLI::NonNegativeNumber);
  cmd->add_flag("--no-images", [o](std::int64_t) { o->images = false; }, "Write only the cubes");
  cmd->callback([o] {
    const train::InferSummary s = train::infer(*o);
    for (const auto& f : s.frames)
      std::printf("%s -> %s: processing %.2f ms, reconstruction %.2f ms\n", f.input.c_str(), f.output.c_str(),
                  f.processing_ms, f.reconstruction_ms);
    std::printf("latency per frame: reconstruction %.2f ms, total %.2f ms (%zu frames%s)\n", s.mean_reconstruction_ms,
                s.mean_total_ms, s.frames.size(), s.frames.size() > 1 ? ", first excluded as warm-up" : "");
  });
}

RegisterCommand reg("infer", add_infer);

}  // namespace
}  // namespace r2s2::tools
