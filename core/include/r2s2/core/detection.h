#pragma once
// Target detection on a range-Doppler cube: non-coherent integration over channels, 2-D CFAR, peak grouping,
// then one azimuth per detection from a caller-supplied angle estimator (FFT, Capon, MUSIC, a network, ...).
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/cfar.h"
#include "r2s2/core/radar_config.h"

namespace r2s2 {

struct Detection {
  int range_bin = 0;          // range bin of the CFAR cell
  int doppler_bin = 0;        // fftshifted Doppler bin of the CFAR cell (D/2 = zero velocity)
  double range_m = 0.0;       // m, range of the bin (RadarConfig::range_of_bin)
  double azimuth_deg = 0.0;   // deg, positive toward +X (right)
  double x_m = 0.0;           // m, R sin(az): right
  double y_m = 0.0;           // m, R cos(az): forward (along the boresight)
  double velocity_mps = 0.0;  // m/s, radial velocity, positive receding: the bin's, plus 2 v_max doppler_alias
  int doppler_alias = 0;      // Doppler spans (2 v_max each) added by TDM disambiguation (tdm.h); 0 without it
  double snr_db = 0.0;        // dB, cell power / CFAR noise estimate (both summed over channels); +inf if noise is 0
  double power_db = 0.0;      // dB, cell power summed over channels (cube units squared)
};

// Given one cell's values across all virtual channels (cube order), returns azimuths in radians, strongest
// first (may be empty: no target found). Called concurrently from several threads unless threads == 1.
using AngleEstimator = std::function<std::vector<double>(const std::vector<cfloat>& cell)>;

struct DetectionOptions {
  CfarOptions cfar;               // CFAR settings; detect_targets overrides cfar.looks (= channels) and cfar.threads
  bool group_peaks = true;        // keep only detected cells that are 3x3 local maxima of the power map; default on
  int max_targets_per_cell = 1;   // detections made from one cell (the estimator's strongest azimuths), >= 1; default 1
  int threads = 0;                // worker threads for power, CFAR and estimator calls; 0 = all cores; default 0
};

// Detected cells whose power is a maximum of its 3x3 neighbourhood (Doppler circular, range clipped). Ties go
// to the earlier cell in raster order, so a plateau keeps exactly one cell.
Array2<std::uint8_t> local_peak_mask(const Array2<float>& power, const Array2<std::uint8_t>& detected);

// rd: (virtual channel, range bin, Doppler bin) in the shape `radar` gives; throws r2s2::Error on a shape
// mismatch, bad options, a missing estimator or a non-finite azimuth. Detections come in raster order
// (range bin, then Doppler bin), then estimator order; a cell whose estimator returns nothing is dropped.
std::vector<Detection> detect_targets(const RangeDopplerCube& rd, const RadarConfig& radar,
                                      const AngleEstimator& estimator, const DetectionOptions& options);

// JSON array of objects {range_bin, doppler_bin, range_m, azimuth_deg, x_m, y_m, velocity_mps, doppler_alias,
// snr_db, power_db}.
std::string detections_to_json(const std::vector<Detection>& detections);

}  // namespace r2s2
