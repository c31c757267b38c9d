#pragma once
// A trained model for inference: loads a checkpoint and completes ULA range-Doppler cubes. Used by
// `r2s2 eval`, `r2s2 infer`, and the resolution / transfer studies. No LibTorch types here.
#include <memory>
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/radar_config.h"
#include "r2s2/core/resolution.h"
#include "r2s2/train/checkpoint.h"

namespace r2s2::train {

// The first difference between two radars' azimuth-ULA layouts that a channel-completion model depends on
// (size, spacing in wavelengths, TDM slot per ULA position), in words; empty when they agree.
std::string ula_layout_difference(const RadarConfig& model_radar, const RadarConfig& radar);

class Reconstructor {
 public:
  // threads: LibTorch intra-op threads (0 = all cores). Throws r2s2::Error on a bad checkpoint.
  explicit Reconstructor(const std::string& checkpoint_path, int threads = 0);
  ~Reconstructor();
  Reconstructor(const Reconstructor&) = delete;
  Reconstructor& operator=(const Reconstructor&) = delete;

  const CheckpointInfo& info() const;
  const Partition& partition() const;
  const RadarConfig& radar() const;  // the training radar
  int ula_channels() const;
  // The partition's measured positions (missing task: all, i.e. nothing to fill unless the caller says so).
  std::vector<bool> default_known() const;

  // Throws r2s2::Error naming `source`, the checkpoint and the difference when `radar`'s channel layout is not
  // the training radar's: azimuth ULA size, element spacing in wavelengths, or the TDM slot of any ULA
  // position. A model predicts channels from a learned array geometry; any of these changes it.
  void check_radar(const RadarConfig& radar, const std::string& source) const;

  // ULA range-Doppler cube (N, R, D) of an ADC frame, processed exactly as in training (calibrated with the
  // checkpoint's device errors when the model was trained calibrated).
  RangeDopplerCube ula_range_doppler(const AdcCube& adc) const;
  RangeDopplerCube ula_range_doppler(const AdcCube& adc, const RadarConfig& radar) const;

  // Completes the array: known channels are returned unchanged, the others (within the partition's array)
  // are the model's prediction, in the input's physical units. For fixed partitions `known` must be the
  // partition's inputs; for the missing task any mask with at least one known channel.
  RangeDopplerCube reconstruct(const RangeDopplerCube& ula_rd, const std::vector<bool>& known) const;
  // Several frames at once (one forward pass); all cubes must share a shape.
  std::vector<RangeDopplerCube> reconstruct(const std::vector<RangeDopplerCube>& ula_rd,
                                            const std::vector<std::vector<bool>>& known) const;
  // This model as core's ChannelCompleter (measure_angular_resolution): cubes completed in place, 16 per
  // forward pass. range_bins/doppler_bins: the window of the map the study hands over, 0 = the whole axis;
  // -1 (default) = the study chooses it (auto_window, sides multiples of pooling_factor()). The
  // Reconstructor must outlive it.
  ChannelCompleter completer(int range_bins = -1, int doppler_bins = -1) const;
  // 2^depth: range and Doppler sizes that need no zero padding inside the U-Net.
  int pooling_factor() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace r2s2::train
