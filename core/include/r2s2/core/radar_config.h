#pragma once
// The radar description: waveform, antenna array and hardware, in SI units.
// JSON schema: configs/schema/radar.schema.json. Keys carry their unit (start_frequency_hz, ...).
// Frame: the radar looks along local -Z, +Y up, +X right (glTF camera convention); see docs/conventions.md.
#include <array>
#include <string>
#include <vector>
#include "r2s2/core/constants.h"

namespace r2s2 {

using Vec3 = std::array<double, 3>;

enum class Sampling { Real, Complex };

struct Waveform {
  double start_frequency_hz = 77e9;        // Hz, chirp start frequency.
  double chirp_slope_hz_per_s = 30e12;     // Hz/s, frequency slope of the ramp.
  double sample_rate_hz = 10e6;            // Hz, ADC sample rate (complex samples per second for I/Q).
  int samples_per_chirp = 256;             // ADC samples per chirp.
  double adc_start_time_s = 5e-6;          // s, from ramp start to the first ADC sample.
  double idle_time_s = 10e-6;              // s, idle time before each ramp.
  double ramp_end_time_s = 40e-6;          // s, ramp duration.
  int chirp_loops_per_frame = 64;          // loops per frame; each loop fires every Tx of tdm_tx_order once.
  Sampling sampling = Sampling::Complex;   // real (one ADC per Rx) or complex I/Q sampling.
  double frame_period_s = 0.0;             // s, frame repetition period; 0 = unknown.
};

struct AntennaArray {
  std::vector<Vec3> tx_positions_m;  // m, transmitter phase centres in the radar frame.
  std::vector<Vec3> rx_positions_m;  // m, receiver phase centres in the radar frame.
  std::vector<int> tdm_tx_order;     // indices into tx_positions_m, in firing order within one loop.
};

enum class AntennaPattern { Isotropic, CosinePower };

struct Antenna {
  AntennaPattern pattern = AntennaPattern::CosinePower;  // element power pattern model.
  double azimuth_exponent = 1.0;    // q in cos(az)^q (power pattern), CosinePower only.
  double elevation_exponent = 1.0;  // q in cos(el)^q (power pattern), CosinePower only.
  double azimuth_fov_deg = 120.0;   // deg, full azimuth field of view; gain is zero outside it.
  double elevation_fov_deg = 30.0;  // deg, full elevation field of view.
  double tx_gain_dbi = 10.0;        // dBi, transmit element boresight gain.
  double rx_gain_dbi = 10.0;        // dBi, receive element boresight gain.
};

struct Hardware {
  double tx_power_dbm = 12.0;       // dBm, power per transmitter.
  double noise_figure_db = 12.0;    // dB, receiver noise figure.
  double receiver_gain_db = 30.0;   // dB, voltage gain from antenna port to ADC input.
  int adc_bits = 16;                // ADC resolution in bits.
  double adc_full_scale_v = 1.0;    // V, peak ADC input before clipping.
  double system_impedance_ohm = 50.0;  // ohm, converts powers to ADC voltages.
};

struct VirtualChannel {
  int tx = 0;          // index into tx_positions_m
  int rx = 0;          // index into rx_positions_m
  int tdm_slot = 0;    // position of the Tx in tdm_tx_order (its firing delay is tdm_slot * chirp period)
  Vec3 position_m{};   // tx + rx position (monostatic-equivalent phase centre)
};

// A set of virtual channels lying on one uniform line along X.
struct UniformLine {
  std::vector<int> channels;  // virtual-channel indices, ordered by increasing x
  double spacing_m = 0.0;     // element spacing
};

// Limits RadarConfig::validate enforces, so that a mistyped size fails with a message instead of an
// allocation: 2^28 ADC samples per frame is 2 GiB as complex64, 85x the largest preset (ti-cascade-12x16,
// 3.1 million);
// raise it here for larger radars. No FMCW radar ADC samples faster than 100 GHz.
constexpr long long kMaxAdcSamplesPerFrame = 1LL << 28;
constexpr double kMaxSampleRate_hz = 1e11;

struct RadarConfig {
  std::string name;
  Waveform waveform;
  AntennaArray array;
  Antenna antenna;
  Hardware hardware;

  // Throws r2s2::Error naming the key and the reason when a value is inconsistent.
  void validate() const;

  // Derived quantities.
  double sampling_time_s() const;           // samples / fs
  double centre_frequency_hz() const;       // centre of the sampled band
  double wavelength_m() const;              // c / centre frequency
  double sampled_bandwidth_hz() const;      // slope * sampling time
  double range_resolution_m() const;        // c / (2 * sampled bandwidth)
  double max_range_m() const;               // real: fs c / (4 slope); complex: fs c / (2 slope)
  int range_bins() const;                   // real: samples / 2; complex: samples
  double chirp_period_s() const;            // idle + ramp end
  double loop_period_s() const;             // chirp period * Tx count
  double velocity_resolution_mps() const;   // lambda / (2 * loops * loop period)
  double max_velocity_mps() const;          // lambda / (4 * loop period)
  int num_tx_in_order() const { return static_cast<int>(array.tdm_tx_order.size()); }
  int num_rx() const { return static_cast<int>(array.rx_positions_m.size()); }
  int num_virtual_channels() const { return num_tx_in_order() * num_rx(); }
  // Virtual channels in cube order: Tx slot major (tdm_tx_order), Rx minor.
  std::vector<VirtualChannel> virtual_array() const;
  // The longest set of virtual channels on a uniform azimuth line (same y and z, equal x steps).
  UniformLine azimuth_ula() const;
  // Element power gain (linear, boresight = 1) toward azimuth/elevation in radians.
  double element_pattern(double azimuth_rad, double elevation_rad) const;
  // Range of bin k in metres and radial velocity of (fftshifted) Doppler bin k in m/s.
  double range_of_bin(double k) const;
  double velocity_of_bin(double k) const;
};


// JSON I/O. `source` names the file or string in error messages.
RadarConfig radar_config_from_json(const std::string& json_text, const std::string& source);
RadarConfig load_radar_config(const std::string& path);
std::string radar_config_to_json(const RadarConfig& radar);
void save_radar_config(const RadarConfig& radar, const std::string& path);  // atomic

}  // namespace r2s2
