// `r2s2 transfer`: the sim-to-real transfer study (docs/transfer.md). Thin over r2s2::train::run_transfer.
#include <iostream>

#include "command.h"
#include "r2s2/core/error.h"
#include "r2s2/train/transfer.h"

namespace r2s2::tools {
namespace {

void add_transfer(CLI::App& app) {
  auto* cmd = app.add_subcommand("transfer", "Sim-to-real study: baselines, sim-only, real-only and fine-tuned models on real frames");
  struct Args {
    std::string sim, real_train, real_test, task = "superres", out, config, budgets = "all";
    int epochs = 0, finetune_epochs = 0, input_count = 4, eval_frames = 0, diagnostics_frames = 8, threads = 0;
    double finetune_mix = 0;
    bool budget_real_only = false, calibrate = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--sim", a->sim, "Simulated dataset (train and val splits)")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--real-train", a->real_train, "Real frames for training (train and val splits)")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--real-test", a->real_test, "Held-out real frames (all are scored)")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--task", a->task, "superres (central -> outer) or sparse (every other channel)")
      ->check(CLI::IsMember({"superres", "sparse"}))
      ->capture_default_str();
  cmd->add_option("--out", a->out, "Output directory: transfer.json, transfer.md, runs/, eval/, diagnostics/")->required();
  cmd->add_option("--budgets", a->budgets, "Real training-frame budgets for fine-tuning, e.g. 5,10,25,all")->capture_default_str();
  cmd->add_option("--config", a->config, "Base training config JSON (task keys are overwritten)")->check(CLI::ExistingFile);
  cmd->add_option("--epochs", a->epochs, "Override the config's epochs of the sim run (its analytic curriculum epochs included)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--finetune-epochs", a->finetune_epochs, "Epochs of fine-tuning and real-only runs, which have no analytic epochs (0 = the sim run's dataset epochs)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--finetune-mix", a->finetune_mix,
                  "Share of fine-tuning samples that are analytic plane waves with the sim dataset's device errors (0 = none)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_flag("--calibrate", a->calibrate,
                "Calibrate every run's array (data.calibrate) with the sim dataset's device errors, which were fitted to the recording");
  cmd->add_option("--input-count", a->input_count, "Channels the model sees")->capture_default_str();
  cmd->add_flag("--real-only-at-all-budgets", a->budget_real_only, "Train a real-only model at every budget (default: only 'all')");
  cmd->add_option("--eval-frames", a->eval_frames, "Score at most this many frames per split (0 = all)")->capture_default_str();
  cmd->add_option("--diagnostics-frames", a->diagnostics_frames, "Frames per dataset in the domain-gap plots (0 = none)")
      ->capture_default_str();
  cmd->add_option("--threads", a->threads, "Threads (0 = all cores)")->check(CLI::NonNegativeNumber);
  cmd->callback([a] {
    train::TransferOptions o;
    o.sim_dir = a->sim;
    o.real_train_dir = a->real_train;
    o.real_test_dir = a->real_test;
    o.out_dir = a->out;
    o.task = train::parse_task(a->task);
    o.input_count = a->input_count;
    o.budgets = train::parse_budgets(a->budgets);
    o.real_only_per_budget = a->budget_real_only;
    if (!a->config.empty()) o.config = train::load_train_config(a->config);
    if (a->epochs > 0) o.config.epochs = a->epochs;
    if (a->calibrate) o.config.data.calibrate = true;
    o.finetune_epochs = a->finetune_epochs;
    o.finetune_mix_fraction = a->finetune_mix;
    o.eval_max_frames = a->eval_frames;
    o.diagnostics_frames = a->diagnostics_frames;
    o.threads = a->threads;
    const train::TransferSummary s = train::run_transfer(o);
    std::cout << train::transfer_markdown(s) << "wrote " << a->out << "/transfer.json\n";
  });
}

RegisterCommand reg("transfer", add_transfer);

}  // namespace
}  // namespace r2s2::tools

