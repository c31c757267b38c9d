// `r2s2 eval`: a trained model against core's baselines on one split of a dataset.
#include <iostream>

#include "command.h"
#include "r2s2/train/evaluate.h"

namespace r2s2::tools {
namespace {

void add_eval(CLI::App& app) {
  auto* cmd = app.add_subcommand("eval", "Evaluate a model against the baselines and the oracle_gated reference");
  auto o = std::make_shared<train::EvalOptions>();
  cmd->add_option("--model", o->model_path, "Checkpoint (RUN/best.pt)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--data", o->dataset_dir, "Dataset directory")->required();
  cmd->add_option("--out", o->out_dir, "Output: metrics.json, metrics.md, frames/*.png")->required();
  cmd->add_option("--split", o->split, "train, val, test or all")
      ->check(CLI::IsMember({"train", "val", "test", "all"}))
      ->capture_default_str();
  cmd->add_option("--max-frames", o->max_frames, "At most this many frames (0 = all)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--images", o->image_frames, "Frames rendered as images")->capture_default_str();
  cmd->add_option("--beam-nfft", o->beam_nfft, "FFT length over channels for beamformer metrics (0 = channels)");
  cmd->add_option("--missing-count", o->fixed_missing, "missing task: zero exactly this many channels (0 = random)");
  cmd->add_option("--threads", o->threads, "Threads (0 = all cores)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--signal-db", o->signal_over_noise_db,
                  "Signal cells: label power this many dB above the frame's noise (signal L1, noise leak)")
      ->capture_default_str();
  cmd->add_option("--bootstrap-resamples", o->bootstrap_resamples, "Resamples of the 95 % intervals over frame groups")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--bootstrap-seed", o->bootstrap_seed, "Seed of the bootstrap draws (recorded in metrics.json)")
      ->capture_default_str();
  cmd->add_flag("--no-baselines", [o](std::int64_t) { o->baselines = false; },
                "Evaluate the model only (no baselines, no oracle_gated)");
  cmd->callback([o] {
    const train::EvalSummary s = train::evaluate(*o);
    std::cout << train::metrics_markdown(s);
  });
}

RegisterCommand reg("eval", add_eval);

}  // namespace
}  // namespace r2s2::tools
