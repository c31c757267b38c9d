#pragma once
// Checkpoints (RUN/last.pt, RUN/best.pt) and weight export.
//
// A checkpoint is a file in PyTorch's torch.save format (zip archive of a pickled dict), written atomically:
//   {"format": "r2s2-checkpoint", "version": 2,
//    "config": TRAIN.json text (resolved), "meta": JSON text (radar, ULA size, normalisation, epoch, step,
//    best validation loss, per-epoch records), "model": {name: tensor}, "optimizer": {name: tensor},
//    "adam_step": int, "step_losses": float64 tensor (steps, 8) = total, the six loss terms, learning rate,
//    "checksum": "fnv1a64:HEX" of config, meta, every tensor (name, dtype, shape, bytes), adam_step and
//    step_losses, checked on every load: a corrupted file is an error naming it}
// Exported weights are just {name: tensor} of the model; Python loads either with torch.load (see
// docs/training.md for the snippet and bench/train/r2s2_model.py for the matching PyTorch module).
#include <cstdint>
#include <string>
#include <vector>

#include "r2s2/core/radar_config.h"
#include "r2s2/core/resolution.h"
#include "r2s2/train/config.h"
#include "r2s2/train/data.h"
#include "r2s2/train/partition.h"

namespace r2s2::train {

struct EpochRecord {
  int epoch = 0;              // 1-based
  double train_loss = 0;      // mean training loss over the epoch's steps
  double val_loss = 0;        // mean validation loss (NaN without validation frames)
  double lr = 0;              // learning rate of the epoch's last step
  double seconds = 0;         // wall time of the epoch (training and validation)
  std::vector<double> val_terms;  // the six unweighted loss terms on validation (rd_rec ... bf_tv)
  bool best = false;              // best validation loss so far when the epoch ended
};

struct CheckpointInfo {
  TrainConfig config;
  RadarConfig radar;                 // radar of the training dataset
  int ula_channels = 0;
  Partition partition;
  NormalizationSpec normalization;
  DeviceErrors calibration;          // the device errors removed from every input (DataConfig::calibrate); empty = none
  int epoch = 0;                     // epochs completed
  std::int64_t global_step = 0;      // optimizer steps taken
  double best_val_loss = 0;          // NaN when no validation has run
  int best_epoch = 0;
  std::int64_t parameters = 0;
  std::vector<EpochRecord> epochs;
  std::vector<std::vector<double>> step_losses;  // per step: total, the six terms, learning rate
};

// Reads everything but the tensors. Throws r2s2::Error naming the file on a malformed checkpoint.
CheckpointInfo read_checkpoint_info(const std::string& path);

// Rewrites a version-1 checkpoint (no checksum) as version 2, with its checksum; a version-2 file is verified
// and rewritten unchanged. Only for files you trust: a version-1 file has nothing to verify against. Atomic.
void upgrade_checkpoint(const std::string& checkpoint_path, const std::string& out_path);

// Writes the checkpoint's model weights as a torch.load-able {name: tensor} dict (atomic).
void export_weights(const std::string& checkpoint_path, const std::string& out_path);

// Writes an inference checkpoint, the form models/ ships: the same file without the optimizer state (about a
// third of the size). eval, infer, resolution and --init read it; --resume refuses it. Atomic.
void export_model(const std::string& checkpoint_path, const std::string& out_path);

// Writes the untrained control of a checkpoint: the same configuration, radar and partition, with the model
// initialised from `seed` as a training run starts, and no optimizer state. Tests use it to show that a check
// a trained model passes fails without the training. Atomic.
void write_untrained_checkpoint(const std::string& checkpoint_path, const std::string& out_path, std::uint64_t seed);

}  // namespace r2s2::train
