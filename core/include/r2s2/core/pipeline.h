#pragma once
// The per-frame processing chain shared by `r2s2 process`, the importer's previews, the benchmark and the
// trainer's images: range-Doppler -> beamforming -> range-azimuth map -> CFAR detections -> bird's-eye view.
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/beamform.h"
#include "r2s2/core/bev.h"
#include "r2s2/core/detection.h"
#include "r2s2/core/radar_config.h"
#include "r2s2/core/range_doppler.h"

namespace r2s2 {

struct ProcessOptions {
  RangeDopplerOptions range_doppler;             // windows, DC/clutter removal, TDM compensation and disambiguation
  BeamformerKind beamformer = BeamformerKind::Fft;  // range-azimuth map and detection angles; default FFT
  BeamformOptions beamform;                      // azimuth bins, channel window, subspace options
  DetectionOptions detection;                    // CFAR kind and geometry, peak grouping
  BevOptions bev;                                // Cartesian grid of the bird's-eye image
  int threads = 0;                               // 0 = all cores; overrides the per-stage thread counts
};

struct ProcessedFrame {
  RangeDopplerCube range_doppler;          // (virtual channel, range, Doppler)
  TdmDisambiguationSummary tdm;            // per-cell Doppler-alias hypotheses (applied = false when off or 1 Tx)
  Array2<float> range_doppler_power;       // (range, Doppler), summed over channels
  RangeAzimuthMap range_azimuth;           // (range, azimuth bin)
  std::vector<double> azimuth_axis_rad;    // azimuth of each column of range_azimuth
  std::vector<Detection> detections;       // velocities disambiguated when tdm.applied
  BevImage bev;
};

class FrameProcessor {
 public:
  FrameProcessor(const RadarConfig& radar, const ProcessOptions& options);
  ProcessedFrame process(const AdcCube& adc) const;
  const RadarConfig& radar() const { return config_; }
  const ProcessOptions& options() const { return options_; }

 private:
  RadarConfig config_;
  ProcessOptions options_;
  RangeDopplerProcessor range_doppler_;
};

// Writes rd.npy (complex64, (virtual channels, range, Doppler)), detections.json, rd.png,
// range_azimuth.png and bev.png into dir (created if needed); every file atomically.
void write_processed_frame(const std::string& dir, const ProcessedFrame& frame, const RadarConfig& radar);

}  // namespace r2s2
