#pragma once
// Sim-to-real transfer study (`r2s2 transfer`, docs/transfer.md): baselines, a model trained on simulation
// only, models trained self-supervised on real frames only, and sim-pretrained models fine-tuned on real
// frames at several budgets, all scored on held-out real frames and on the sim validation split, plus
// domain-gap diagnostics (sim vs real) as PNG plots.
//
// OUT/ holds transfer.json, transfer.md, runs/<model>[_<budget>]/ (training runs), eval/<row>_{real,sim}/
// (r2s2 eval outputs) and diagnostics/*.png.
#include <cstdint>
#include <string>
#include <vector>

#include "r2s2/train/config.h"
#include "r2s2/train/evaluate.h"

namespace r2s2::train {

struct TransferOptions {
  std::string sim_dir;         // simulated dataset (train and val splits)
  std::string real_train_dir;  // real frames for self-supervised training (train and val splits)
  std::string real_test_dir;   // held-out real frames (every frame is scored)
  std::string out_dir;
  TaskKind task = TaskKind::SuperResolution;  // superres (central 4 -> outer 4) or sparse (every other channel)
  int input_count = 4;         // channels the model sees; default 4 (of the AWR1843 usrr 8-element ULA)
  std::vector<int> budgets{0}; // real training-frame budgets for fine-tuning (0 = all); default {all}
  bool real_only_per_budget = false; // also train real-only models at every budget; default off (only at "all")
  TrainConfig config;          // base config of every run (task fields are overwritten); seed, epochs, model...
                               // Its analytic curriculum, if any, is part of the sim run only: real-only and
                               // fine-tuning runs train on real frames alone.
  int finetune_epochs = 0;     // epochs of fine-tuning and real-only runs; 0 = config.epochs less its
                               // curriculum epochs
  double finetune_mix_fraction = 0;  // fine-tuning runs only: this share of each epoch's samples are analytic
                               // frames of config's curriculum (no analytic epochs), with the sim dataset's
                               // device errors (curriculum.device_from); real-only stays real. Default 0 (off)
  int eval_max_frames = 0;     // score at most this many frames per split; 0 = all
  int diagnostics_frames = 8;  // frames per dataset for the domain-gap plots; 0 = no plots
  int threads = 0;             // 0 = all cores
  bool quiet = false;
};

struct TransferRow {
  std::string model;           // r2s2 eval's baselines, oracle_gated (reference), sim_only, real_only, sim_finetuned
  int budget = -1;             // real training frames requested (0 = all); -1 = not trained on real frames
  int real_train_frames = 0;   // real frames actually trained on
  MethodMetrics real;          // on the real test frames
  MethodMetrics sim_val;       // on the sim validation split
};

struct TransferSummary {
  std::string task;
  double finetune_mix_fraction = 0;  // TransferOptions::finetune_mix_fraction of the study
  bool calibrated = false;             // every run calibrated its array (data.calibrate; real runs with the sim's errors)
  int real_test_frames = 0, sim_val_frames = 0;
  int real_test_groups = 0, sim_val_groups = 0;  // frame groups (bootstrap units); a recording is one group
  int bootstrap_resamples = 0;       // of every row's confidence intervals (r2s2 eval's defaults)
  std::uint64_t bootstrap_seed = 0;
  std::vector<TransferRow> rows;
  std::vector<std::string> plots;  // PNG paths written
};

// Throws r2s2::Error when a dataset is missing, radars' ULA sizes differ, or the task is not superres/sparse.
TransferSummary run_transfer(const TransferOptions& options);
// {"task":..., "real_test_frames":..., "sim_val_frames":..., "rows": [{"model", "budget" ("all", N or null),
//  "real_train_frames", "real": {every figure of r2s2 eval's metrics.json and its "_ci95"}, "sim_val": {...}}],
//  "bootstrap": {...}, "plots": [...]}
std::string transfer_json(const TransferSummary& summary);
std::string transfer_markdown(const TransferSummary& summary);

// Parses "5,10,25,all" (all = 0); throws r2s2::Error on anything else.
std::vector<int> parse_budgets(const std::string& text);

}  // namespace r2s2::train
