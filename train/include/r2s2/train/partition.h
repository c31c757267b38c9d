#pragma once
// The one mechanism behind every task: a partition of the virtual ULA (positions 0..N-1, left to right, as
// RadarConfig::azimuth_ula orders them) into channels the model sees and channels it must predict.
#include <cstdint>
#include <string>
#include <vector>

#include "r2s2/train/config.h"

namespace r2s2::train {

struct Partition {
  TaskKind kind = TaskKind::SuperResolution;
  int ula_channels = 0;             // N
  std::vector<int> model_inputs;    // positions fed to the model, ascending (missing: all N)
  std::vector<int> label_channels;  // positions predicted, ascending (missing: empty, drawn per frame)
  std::vector<bool> in_array;       // positions the assembled array and the beamformer use (inputs + labels)
  int max_missing = 0;              // missing: 1..max_missing channels zeroed per frame

  // Which positions hold measured data for one frame: the fixed inputs, or (missing) all but a subset of
  // 1..max_missing positions drawn from `seed`. fixed_missing > 0 draws exactly that many instead.
  std::vector<bool> known_mask(std::uint64_t seed, int fixed_missing = 0) const;
  // The positions to predict for a known mask: in_array and not known.
  std::vector<int> labels_for(const std::vector<bool>& known) const;
  std::string describe() const;  // e.g. "superres: input [6 7 8 9] -> predict 12 of 16"
};

// Throws r2s2::Error if the task does not fit an N-channel ULA (K >= N, positions out of range, overlap...).
Partition make_partition(const TaskConfig& task, int ula_channels);

// Deterministic seed of the missing-channel mask of one frame in one epoch (epoch < 0: evaluation masks,
// the same every epoch).
std::uint64_t mask_seed(std::uint64_t run_seed, int epoch, int frame_index);

// splitmix64: the project's portable mixing function for seeds (std distributions are not portable).
std::uint64_t mix64(std::uint64_t x);
// Uniform in [0, 1) from 64 random bits (their top 53), the same on every platform.
double unit_interval(std::uint64_t bits);
// Uniform in [0, bound) from a splitmix64 stream (rejection sampling: no modulo bias); bound > 0.
std::uint64_t uniform_below(std::uint64_t& state, std::uint64_t bound);
// Fisher-Yates shuffle driven by uniform_below: the same permutation on every platform.
void seeded_shuffle(std::vector<int>& values, std::uint64_t seed);

}  // namespace r2s2::train
