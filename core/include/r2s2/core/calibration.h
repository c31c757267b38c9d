#pragma once
// Per-virtual-channel complex gain calibration (Tx and Rx phase and amplitude offsets) from one strong
// reflector at a known direction, stored as JSON (docs/capture.md, "Calibration").
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/radar_config.h"

namespace r2s2 {

struct ChannelCalibration {
  std::string radar_name;         // RadarConfig::name the gains belong to
  std::vector<int> tx;            // per virtual channel: transmitter index (checked against the radar)
  std::vector<int> rx;            // per virtual channel: receiver index
  // Measured gain of each channel relative to the ideal array response: phase relative to the reference
  // channel, magnitude relative to the mean over channels. Applying divides by it.
  std::vector<cdouble> gains;
  int range_bin = 0;              // range bin of the reflector used
  int doppler_bin = 0;            // Doppler bin (fftshifted) of the reflector used
  double azimuth_deg = 0.0;       // assumed reflector azimuth
  double elevation_deg = 0.0;     // assumed reflector elevation
  double peak_to_median_db = 0.0; // reflector power over the median power of its Doppler bin (quality)
  std::string source;             // where the reflector data came from (capture, frame)

  std::size_t channels() const { return gains.size(); }
  double phase_deg(std::size_t channel) const;  // arg(gain) in degrees
};

struct CalibrationOptions {
  int range_bin = -1;           // reflector range bin; -1 = strongest bin at zero Doppler
  int min_range_bin = 2;        // peak search starts here, skipping DC and mixer leakage; default 2
  double azimuth_deg = 0.0;     // reflector azimuth (deg, positive toward +X); default broadside
  double elevation_deg = 0.0;   // reflector elevation (deg, positive up); default 0
  int reference_channel = 0;    // channel whose phase is taken as zero; default 0
  int threads = 0;              // range-Doppler worker threads; 0 = all cores
};

// Estimates channel gains from an ADC cube (virtual channels, chirps, samples) holding one dominant static
// reflector: range-Doppler processing (Hann windows), the reflector's zero-Doppler cell in every channel,
// divided by the far-field steering vector toward (azimuth, elevation). Throws on shape mismatch or when
// the reflector cell is empty in a channel.
ChannelCalibration estimate_channel_calibration(const AdcCube& adc, const RadarConfig& radar,
                                                const CalibrationOptions& options = {});

// Throws r2s2::Error unless the calibration was made for this radar (name) and its virtual array (count, Tx, Rx).
void check_calibration_matches(const ChannelCalibration& calibration, const RadarConfig& radar);
// Divides channel c (axis 0) of an ADC cube or a range-Doppler cube by gains[c]; both are linear in the
// channel, so calibrating before or after the FFTs gives the same cube.
void apply_channel_calibration(Array3<cfloat>& cube, const ChannelCalibration& calibration);

std::string channel_calibration_to_json(const ChannelCalibration& calibration);
ChannelCalibration channel_calibration_from_json(const std::string& json_text, const std::string& source);
ChannelCalibration load_channel_calibration(const std::string& path);
void save_channel_calibration(const ChannelCalibration& calibration, const std::string& path);  // atomic

}  // namespace r2s2
