#pragma once
// Fitting the receiver hardware model (HardwareOptions) to measured frames (`r2s2 fit-hardware`): noise
// floor -> noise figure, signal level statistics, per-channel gain and phase, Tx-to-Rx leakage. Method and
// limits: docs/sim.md, "Fitting the hardware model to a real device".
#include <string>
#include <vector>

#include "r2s2/core/radar_config.h"
#include "r2s2/sim/sim_options.h"

namespace r2s2::sim {

struct HardwareFitOptions {
  int max_frames = 0;          // use at most this many frames (first by index); 0 = all
  int near_range_bins = 3;     // leakage: range bins 0..n-1 of the zero-Doppler (static) component; default 3
  int min_range_bin = 8;       // noise floor and channel fit use range bins from here on; default 8
  int guard_doppler_bins = 2;  // noise floor skips Doppler bins within this of zero velocity; default 2
  int strong_cells = 24;       // channel fit: strongest static (zero-Doppler) cells per frame; default 24
  int iterations = 4;          // channel fit: alternations of direction estimate and channel estimate; default 4
  int threads = 0;             // worker threads; 0 = all cores
};

struct HardwareFitSummary {
  int frames = 0;                       // frames used
  // Noise: per real component of one ADC sample, from the median of non-static range-Doppler cells.
  double noise_sigma_counts = 0;        // ADC counts
  double noise_figure_db = 0;           // from noise_sigma_counts and the radar's receiver gain and ADC scale
  std::vector<double> noise_floor_vs_range_db;  // per range bin: 10 log10 of the noise power per sample (counts^2)
  // Signal level statistics of the raw samples (ADC counts).
  double rms_counts = 0;                // RMS of |sample| over all samples
  double peak_counts = 0;               // largest |I| or |Q|
  double rms_dbfs = 0;                  // rms_counts relative to the ADC full-scale code
  double clipped_fraction = 0;          // share of I/Q values at the full-scale codes
  // Leakage: the static tone in the first range bins.
  double leakage_amplitude_counts = 0;  // amplitude of the near-range static tone per channel (mean power)
  double leakage_over_noise_db = 0;     // its range-Doppler cell power over the noise floor cell power
  double tx_rx_leakage_db = 0;          // as HardwareOptions::tx_rx_leakage_db (relative to a 0 dBsm echo at 1 m)
  // The leakage as one coupling tone seen by every channel with its own gain and phase, fitted to the frames'
  // coherent zero-Doppler mean over the near range bins (HardwareOptions::leakage_*).
  double leakage_length_m = 0;          // m, electrical path length of the tone's beat frequency
  std::vector<double> leakage_gains_db;   // per virtual channel, zero mean in dB; tx_rx_leakage_db is the level
  std::vector<double> leakage_phases_deg; // per virtual channel, relative to channel 0
  double leakage_fit_residual = 0;      // share of that near-range static energy the tone model leaves unexplained
  // Channel errors, per virtual channel: gains with zero mean in dB, phases relative to channel 0, after
  // removing each cell's geometric steering (a linear phase ramp across the array is not identifiable).
  std::vector<double> channel_gains_db;
  std::vector<double> channel_phases_deg;
  int channel_cells = 0;                // cells the channel fit used
  SimOptions options;                   // defaults with the fitted hardware (scene_hardware off)
};

// Fits `radar`'s hardware model to the frames of a dataset (its radar must have the same shape). Throws
// r2s2::Error on a shape mismatch, an empty dataset or frames without usable noise.
HardwareFitSummary fit_hardware(const std::string& dataset_dir, const RadarConfig& radar,
                                const HardwareFitOptions& options = {});

// {"frames": ..., "noise_sigma_counts": ..., ..., "options": {sim options}}: provenance of a fit.
std::string hardware_fit_report_json(const HardwareFitSummary& summary);


}  // namespace r2s2::sim
