#pragma once
// Signal synthesis: the exact sum of every path's beat signal over (channel, chirp, sample), as dense
// complex matrix products, and the receiver hardware model. Equations: docs/sim.md, "Synthesis".
#include <cstdint>
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/radar_config.h"
#include "r2s2/sim/trace.h"

namespace r2s2::sim {

struct SynthesisOptions {
  // The range-migration factor exp(j 2 pi slope (dL/dt / c) (t_chirp - t_c)(t_fast - t_f)) is the one term
  // that couples chirps and samples; it is expanded per path in a Taylor series to the order at which the
  // truncation error is below max(relative_tolerance |amplitude|, absolute_tolerance_v).
  double relative_tolerance = 1e-6;  // truncation error allowed per path, relative to its amplitude; default 1e-6
  double absolute_tolerance_v = 0.0; // V, truncation error allowed per path and sample; 0 = relative only (the
                                     // simulator derives it from the thermal noise, SimOptions::noise_margin_db)
  double max_group_phase_rad = 1.0;  // rad, chirps split into groups so that the migration phase over a group stays
                                     // below this (bounds the series order at high speed); default 1
  int block_paths = 192;             // paths per GEMM block (cache size vs GEMM efficiency); default 192
  bool analytic = false;             // keep the complex (analytic) signal even for real sampling; default off
  int threads = 0;                   // worker threads; 0 = all cores
};

struct SynthesisSummary {
  std::size_t paths = 0;             // paths summed
  std::size_t expansion_terms = 0;   // sum over paths of (series order + 1): the GEMM inner dimension
  int chirp_groups = 1;              // loop groups per channel
  double complex_macs = 0.0;         // GEMM arithmetic in complex multiply-add equivalents (4 real FMAs; a
                                     // real-sampled cube needs half a complex MAC per term and sample)
  double seconds = 0.0;              // wall time
};

// Beat signal of the paths in volts at the antenna port, (virtual channel, chirp, sample) as AdcCube.
// Follows docs/conventions.md: tau = (L + dL/dt t - (p_tx . departure + p_rx . arrival)) / c with
// t = chirp start (loop * loop period + TDM slot * chirp period) + fast time, phase
// 2 pi (f_start tau + slope tau t_fast). Real sampling keeps the real part (unless options.analytic).
AdcCube synthesize(const RadarConfig& radar, const std::vector<Path>& paths, const SynthesisOptions& options = {},
                   SynthesisSummary* summary = nullptr);

// The receiver chain after the antenna port. Each part can be switched off; defaults model a typical
// 77 GHz single-chip radar. The output is in ADC counts (1 count = adc_full_scale_v / 2^(adc_bits - 1)).
struct HardwareOptions {
  bool thermal_noise = true;            // k T0 B F noise, F from RadarConfig hardware.noise_figure_db; default on
  double noise_figure_db = -1.0;        // dB, overrides RadarConfig hardware.noise_figure_db when >= 0; default -1 (use the config)
  bool phase_noise = true;              // oscillator phase noise, range-correlated (see docs/sim.md); default on
  double phase_noise_dbc_per_hz = -95;  // dBc/Hz at 1 MHz offset, 1/f^2 slope; default -95
  bool quantisation = true;             // round to RadarConfig adc_bits and clip at adc_full_scale_v; default on
  bool iq_imbalance = false;            // complex sampling only: Q gain and phase error; default off
  double iq_gain_imbalance_db = 0.2;    // dB, Q-channel gain relative to I; default 0.2
  double iq_phase_imbalance_deg = 2.0;  // deg, Q-channel phase error; default 2
  bool dc_offset = false;               // constant offset per channel (I and Q); default off
  double dc_offset_fraction = 0.002;    // of ADC full scale, standard deviation over channels; default 0.002
  bool leakage = true;                  // direct Tx-to-Rx coupling, a near-zero-range tone; default on
  double tx_rx_leakage_db = -45.0;      // dB relative to the echo of a 0 dBsm target at 1 m; default -45
  double leakage_length_m = 0.06;       // m, electrical length of the coupling path; default 0.06
  // Measured per-virtual-channel leakage (r2s2 fit-hardware): each channel's coupling tone gain (dB, relative
  // to tx_rx_leakage_db) and phase (deg). Empty = equal gains, and phases drawn from the device seed; otherwise
  // one value per virtual channel. Default empty.
  std::vector<double> leakage_gains_db;
  std::vector<double> leakage_phases_deg;
  bool channel_errors = false;          // per-channel gain and phase errors (an uncalibrated array); default off
  double channel_gain_error_db = 0.5;   // dB, standard deviation; default 0.5
  double channel_phase_error_deg = 5.0; // deg, standard deviation; default 5
  // Explicit per-virtual-channel gain (dB) and phase (deg) of a measured device (r2s2 fit-hardware), applied
  // on top of any random channel_errors. Empty = none; otherwise one value per virtual channel. Default empty.
  std::vector<double> channel_gains_db;
  std::vector<double> channel_phases_deg;
};

// One device's fixed per-virtual-channel gain and phase errors, as apply_hardware applies them to every frame.
struct DeviceDraw {
  std::uint64_t seed = 0;                  // device seed: drives these errors (when drawn), DC offsets, leakage phases
  std::vector<double> channel_gains_db;    // dB, one per virtual channel (cube order)
  std::vector<double> channel_phases_deg;  // deg, one per virtual channel
};

// The per-channel errors apply_hardware applies for `options` and `device_seed`: the channel_errors draw
// (independent Gaussians of standard deviation channel_gain_error_db / channel_phase_error_deg from counter
// streams keyed by (device_seed, channel)) plus the explicit channel_gains_db / channel_phases_deg.
DeviceDraw resolve_device(const RadarConfig& radar, const HardwareOptions& options, std::uint64_t device_seed);
// {"seed": N, "channel_gains_db": [...], "channel_phases_deg": [...]} (dataset manifests, provenance.device).
std::string device_draw_json(const DeviceDraw& device);

// Applies the hardware model in place to a synthesize() cube in antenna-port volts and returns ADC counts
// (a real cube's analytic signal is rebuilt by a Hilbert transform where phase noise needs it). `frame_seed` drives the noise of this frame; `device_seed` the fixed imperfections
// (DC offsets, channel errors), which stay the same across the frames of a dataset like one real device.
void apply_hardware(AdcCube& cube, const RadarConfig& radar, const HardwareOptions& options, std::uint64_t frame_seed,
                    std::uint64_t device_seed, double strongest_path_length_m = 0.0, int threads = 0);

// Standard deviation of the thermal noise per real component of one sample, in antenna-port volts.
double thermal_noise_sigma_v(const RadarConfig& radar, double noise_figure_db);

// Amplitude in antenna-port volts of the Tx-to-Rx leakage tone for HardwareOptions::tx_rx_leakage_db.
double leakage_amplitude_v(const RadarConfig& radar, double tx_rx_leakage_db);

}  // namespace r2s2::sim
