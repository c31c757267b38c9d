// `r2s2 train`: self-supervised channel reconstruction training (R2-S2). Thin over r2s2::train::train_model.
#include <iostream>

#include "command.h"
#include "r2s2/core/error.h"
#include "r2s2/train/trainer.h"

namespace r2s2::tools {
namespace {

void add_train(CLI::App& app) {
  auto* cmd = app.add_subcommand("train", "Train an R2-S2 channel-reconstruction model on a dataset");
  struct Args {
    std::string data, task, out, config, init;
    bool resume = false, freeze = false, no_progress = false, print_config = false;
    int epochs = 0, threads = 0;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--data", a->data, "Dataset directory (train/val splits from its manifest); required");
  cmd->add_option("--task", a->task, "superres, sparse, missing or explicit (default: the config's, else superres)")
      ->check(CLI::IsMember({"superres", "sparse", "missing", "explicit"}));
  cmd->add_option("--out", a->out, "Run directory: best.pt, last.pt, weights.pt, metrics.jsonl, loss_curve.png; required");
  cmd->add_option("--config", a->config, "Training config JSON (unknown keys are errors)")->check(CLI::ExistingFile);
  cmd->add_option("--init", a->init, "Fine-tune from this checkpoint (its architecture and normalisation)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--freeze-encoder", a->freeze, "With --init: keep the input embedding and encoder fixed");
  cmd->add_flag("--resume", a->resume, "Continue RUN/last.pt exactly");
  cmd->add_option("--epochs", a->epochs, "Override the config's epoch count")->check(CLI::PositiveNumber);
  cmd->add_option("--threads", a->threads, "LibTorch threads (0 = all cores)")->check(CLI::NonNegativeNumber);
  cmd->add_flag("--no-progress", a->no_progress, "No progress bar");
  cmd->add_flag("--print-config", a->print_config, "Print the resolved training config (every key) and exit");
  cmd->callback([a] {
    train::TrainOptions o;
    o.dataset_dir = a->data;
    o.out_dir = a->out;
    if (!a->config.empty()) {
      o.config = train::load_train_config(a->config);
      o.config_given = true;
    }
    if (!a->task.empty()) {
      const train::TaskKind kind = train::parse_task(a->task);
      if (kind != train::TaskKind::Explicit && o.config.task.kind == train::TaskKind::Explicit && o.config_given)
        throw r2s2::Error("--task " + a->task + " contradicts the config's explicit partition");
      if (kind == train::TaskKind::Explicit && o.config.task.input_channels.empty())
        throw r2s2::Error("--task explicit needs task.input_channels in --config");
      o.config.task.kind = kind;
    }
    if (a->print_config) {
      if (a->epochs > 0) o.config.epochs = a->epochs;
      o.config.validate();
      std::cout << train::train_config_to_json(o.config);
      return;
    }
    if (a->data.empty() || a->out.empty()) throw r2s2::Error("r2s2 train: --data and --out are required");
    if (a->freeze) {
      if (a->init.empty()) throw r2s2::Error("--freeze-encoder needs --init");
      o.config.freeze_encoder = true;
    }
    o.init_checkpoint = a->init;
    o.resume = a->resume;
    o.epochs = a->epochs;
    o.threads = a->threads;
    o.progress = !a->no_progress;
    const train::TrainSummary s = train::train_model(o);
    std::cout << "best " << s.best_path << " (epoch " << s.best_epoch << "), last " << s.last_path
              << (s.weights_path.empty() ? std::string() : ", weights " + s.weights_path) << "\n";
  });
}

RegisterCommand reg("train", add_train);

}  // namespace
}  // namespace r2s2::tools
