#pragma once
// Analytic training frames for the curriculum (CurriculumConfig in config.h): plane waves in known cells,
// through the same range-Doppler chain as the dataset's frames.
#include <cstdint>
#include <memory>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/point_targets.h"
#include "r2s2/core/radar_config.h"
#include "r2s2/core/range_doppler.h"
#include "r2s2/core/resolution.h"
#include "r2s2/train/config.h"

namespace r2s2::train {

class FrameSource;

// What the loader needs to make analytic frames: the curriculum and the device errors they carry.
struct AnalyticFrames {
  CurriculumConfig config;
  DeviceErrors device;  // per virtual channel; empty lists = ideal array
  // Crop-sized frames (config.crop_sized_frames): the shortened radar and its processor (same options as
  // the dataset's). Null = frames of the dataset's own radar, through the FrameSource's processor.
  std::shared_ptr<const RadarConfig> radar;
  std::shared_ptr<const RangeDopplerProcessor> processor;
};

// The dataset's radar shortened to `range_bins` x `doppler_bins` (samples and chirp loops only: the array,
// sample rate, slope, timing and TDM order are the dataset's), for crop-sized analytic frames.
RadarConfig crop_sized_radar(const RadarConfig& radar, int range_bins, int doppler_bins);

// The scatterers of analytic frame `seed` (deterministic on every platform) and the SNR its strongest wave
// gets (dB, per channel, at its peak range-Doppler cell).
struct AnalyticScene {
  std::vector<PointScatterer> targets;
  double snr_db = 0;
};
AnalyticScene draw_analytic_scene(const RadarConfig& radar, const CurriculumConfig& config, std::uint64_t seed);

// The ULA range-Doppler cube of analytic frame `seed`, in the units `source` works in: the exact echoes with
// the device errors applied, plus white ADC noise scaled so that the strongest wave's peak cell (mean power
// over the ULA channels) stands snr_db above the mean noise cell power.
RangeDopplerCube analytic_ula_range_doppler(const FrameSource& source, const AnalyticFrames& analytic,
                                            std::uint64_t seed);

}  // namespace r2s2::train
