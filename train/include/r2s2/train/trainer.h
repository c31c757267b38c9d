#pragma once
// Training runs: `r2s2 train` is a thin wrapper over train_model().
//
// RUN/ holds: config.json (resolved training config), last.pt (every epoch), best.pt (lowest validation
// loss), weights.pt (best model as a torch.load-able {name: tensor} dict), metrics.jsonl, loss_curve.png.
// Data-parallel: with WORLD_SIZE > 1 (and MASTER_ADDR, MASTER_PORT, RANK) in the environment, each rank
// trains on its share of every global batch, gradients are all-reduced, and rank 0 writes RUN/.
#include <cstdint>
#include <string>
#include <vector>

#include "r2s2/train/checkpoint.h"
#include "r2s2/train/config.h"

namespace r2s2::train {

struct TrainOptions {
  std::string dataset_dir;        // r2s2 dataset (train and val splits from its manifest)
  std::string out_dir;            // RUN directory
  TrainConfig config;             // on resume the checkpoint's config is used (epochs/threads may change)
  bool config_given = false;      // resume: config came from the user and must match the run's
  std::string init_checkpoint;    // fine-tune: start from these weights (architecture and normalisation too)
  bool resume = false;            // continue RUN/last.pt exactly
  int epochs = 0;                 // > 0 overrides config.epochs (also on resume, to extend a run)
  int threads = -1;               // >= 0 overrides config.threads (0 = all cores)
  int stop_after_epoch = 0;       // > 0: stop after this epoch as if interrupted (tests, time-boxed jobs)
  bool progress = true;           // progress bar on stderr
  bool quiet = false;             // no console output at all
  bool every_rank_writes = false; // data-parallel: every rank writes checkpoints to its own out_dir (tests)
};

struct TrainSummary {
  std::int64_t parameters = 0;
  int epochs_completed = 0;
  int best_epoch = 0;
  double best_val_loss = 0;       // NaN without validation frames
  std::vector<EpochRecord> epochs;
  std::vector<std::vector<double>> step_losses;  // per step: total, six terms, lr (whole run, resumed included)
  std::string last_path, best_path, weights_path;
};

TrainSummary train_model(const TrainOptions& options);

// Parameter count of the model a config builds for an N-channel ULA (printed by `r2s2 train`).
std::int64_t model_parameter_count(const TrainConfig& config, int ula_channels);

}  // namespace r2s2::train
