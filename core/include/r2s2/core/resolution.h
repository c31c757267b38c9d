#pragma once
// Measured angular resolution: two equal point reflectors at the same range and velocity, swept in
// separation over several SNRs with random phases, scored for each method by the smallest separation it
// resolves in at least `required_probability` of the trials.
//
// Resolved (FFT-spectrum methods): the two strongest local maxima of the spectrum at the targets' cell lie
// each within a quarter of the separation from a distinct true angle, and the spectrum between them dips at
// least `dip_db` below the weaker peak. MUSIC: two pseudospectrum peaks (estimate_azimuths) each within a
// quarter of the separation of a distinct true angle (MUSIC's pseudospectrum is not a power spectrum, so the
// dip test is not applied to it).
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/radar_config.h"

namespace r2s2 {

// Completes ULA range-Doppler cubes in place, several frames per call so a model can batch them: each cube is
// (ULA channel, range, Doppler); channels with known[c] false are to be filled, known ones left untouched.
using ChannelCompleter = std::function<void(std::vector<Array3<cfloat>>& ula_rds, const std::vector<bool>& known)>;

struct ResolutionOptions {
  std::vector<double> snr_db = {10, 20, 30};   // dB, per-channel SNR of each target in its range-Doppler cell
  int trials = 50;                             // trials per (SNR, separation)
  double min_separation_deg = 0.5;             // deg, sweep start
  double max_separation_deg = 40.0;            // deg, sweep end
  double step_deg = 0.5;                       // deg, sweep step
  double centre_spread_deg = 10.0;             // deg, pair centre drawn uniformly in +- this
  std::vector<int> input_channels;             // ULA indices given to input_fft/music/burg/model; empty = central quarter
  int spectrum_bins = 1024;                    // zero-padded FFT length of the angle spectra
  double required_probability = 0.9;           // resolved in at least this fraction of trials
  double dip_db = 3.0;                         // dB, minimum dip between the two peaks
  double range_fraction = 0.3;                 // targets at this fraction of max range (an exact bin)
  double reference_snr_db = -1;                // dB, SNR whose result is each method's headline; -1 = the highest
  std::uint64_t seed = 1;                      // all phases, centres and noise derive from it
  int threads = 0;                             // 0 = all cores
};

struct ResolutionCurve {
  std::string method;
  double snr_db = 0;
  std::vector<double> separation_deg;
  std::vector<double> resolved_probability;
  double min_separation_deg = -1;  // smallest separation from which every larger swept one resolves; -1 = none
};

struct ResolutionSummary {
  std::vector<ResolutionCurve> curves;      // one per (method, SNR)
  std::vector<std::string> methods;         // input_fft, full_fft, burg, music, [model]
  // Per method: min_separation_deg at the reference SNR; -1 if unresolved there.
  std::vector<double> min_separation_deg;
  double reference_snr_db = 0;
  std::vector<int> input_channels;
  std::string to_json() const;  // {"methods": {name: {"min_separation_deg": x, "per_snr": {...}}}, "improvement_factor": ...}
};

// Runs the study on `radar`'s azimuth ULA through the same range-Doppler processing as `r2s2 process`.
// `model` may be empty (the model method is then skipped).
ResolutionSummary measure_angular_resolution(const RadarConfig& radar, const ResolutionOptions& options,
                                             const ChannelCompleter& model = {}, const std::string& model_name = "model");

// Writes DIR/resolution.json and DIR/resolution_snr<S>dB.png (resolved probability against separation, one
// curve per method) atomically.
void write_resolution_outputs(const std::string& dir, const ResolutionSummary& summary);

}  // namespace r2s2
