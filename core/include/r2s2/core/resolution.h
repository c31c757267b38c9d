#pragma once
// Measured angular resolution: two point reflectors at the same range and velocity, swept in separation over
// several SNRs with random phases and pair centres, scored for each method by the smallest separation it
// resolves in at least `required_probability` of the trials. Two conditions are measured:
//   ideal          equal powers, zero Doppler (an exact bin), an error-free array;
//   training_like  the device's per-channel gain and phase errors, a common velocity drawn uniformly inside
//                  the unambiguous band (generally off-bin, TDM-compensated like the training data), and the
//                  second target `weaker_target_db` below the first.
//
// Resolved (FFT-spectrum methods): the two strongest local maxima of the spectrum at the targets' cell lie
// each within a quarter of the separation from a distinct true angle, and the spectrum between them dips at
// least `dip_db` below the weaker peak. MUSIC: two pseudospectrum peaks (estimate_azimuths) each within a
// quarter of the separation of a distinct true angle (MUSIC's pseudospectrum is not a power spectrum, so the
// dip test is not applied to it).
//
// Threshold search (docs/core.md): every method is scored on a coarse grid of separations; the threshold is
// bracketed by the largest failing grid point and the next one, and the bracket is bisected down to
// `precision_deg`. Trial t uses the same draws (centre, phases, velocity, noise) at every separation, so the
// resolved rate is a sum of per-trial step functions of the separation.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/radar_config.h"

namespace r2s2 {

// A channel-completion model as the study sees it.
struct ChannelCompleter {
  // Completes ULA range-Doppler cubes in place, several per call so a model can batch them: each cube is
  // (ULA channel, range, Doppler); channels with known[c] false are to be filled, known ones left untouched.
  std::function<void(std::vector<Array3<cfloat>>& ula_rds, const std::vector<bool>& known)> complete;
  // bins; range (Doppler) extent of the cubes the study hands over: a window of the radar's range-Doppler map
  // around the targets' cell, as centred as the map's edges allow. 0 (default) = the whole axis. Ignored
  // with auto_window.
  int range_bins = 0;
  int doppler_bins = 0;
  // true: the study picks the window itself, the smallest of side multiples of size_multiple (up to the whole
  // map) on which the completed array at the targets' cell stays within ResolutionOptions::window_tolerance
  // of its whole-map value on every probe trial. Default false.
  bool auto_window = false;
  int size_multiple = 1;  // bins; window sides must be multiples of this (a U-Net's pooling factor); default 1
  explicit operator bool() const { return static_cast<bool>(complete); }
};

// Per virtual channel (cube order) device errors applied to the targets' echoes (not to the noise, as in the
// simulator's hardware model).
struct DeviceErrors {
  std::vector<double> channel_gains_db;    // dB per virtual channel; empty = 0 dB everywhere
  std::vector<double> channel_phases_deg;  // deg per virtual channel; empty = 0 deg everywhere
  std::string source = "ideal array (no device errors given)";  // where they came from, for the report
  bool ideal() const { return channel_gains_db.empty() && channel_phases_deg.empty(); }
};

// Reads provenance.device.channel_gains_db / channel_phases_deg from DATASET/manifest.json. A dataset without
// them gives an error-free DeviceErrors whose `source` says so; values of the wrong count or type are an
// r2s2::Error naming the file and key. `radar` gives the expected count (its virtual channels).
DeviceErrors load_device_errors(const std::string& dataset_dir, const RadarConfig& radar);

struct ResolutionOptions {
  std::vector<double> snr_db = {10, 20, 30};  // dB, per-channel SNR of the stronger target in an exact range-Doppler bin
  int trials = 100;                           // trials per (condition, SNR, separation); default 100
  double min_separation_deg = 0.5;            // deg, sweep start; default 0.5
  double max_separation_deg = 70.0;           // deg, sweep end; default 70
  double coarse_step_deg = 5.0;               // deg, step of the coarse grid every method is scored on; default 5
  double precision_deg = 0.25;                // deg, bisection stops when the bracket is this narrow; default 0.25
  double centre_spread_deg = 10.0;            // deg, pair centre drawn uniformly in +- this; default 10
  std::vector<int> input_channels;            // ULA indices given to input_fft/music/burg/model; empty = central quarter
  int spectrum_bins = 1024;                   // zero-padded FFT length of the angle spectra; default 1024
  double required_probability = 0.9;          // resolved in at least this fraction of trials; default 0.9
  double dip_db = 3.0;                        // dB, minimum dip between the two peaks; default 3
  double range_fraction = 0.3;                // targets at this fraction of max range (an exact bin); default 0.3
  double reference_snr_db = -1;               // dB, SNR whose result is each method's headline; -1 = the highest
  bool training_like = true;                  // also measure the training-like condition; default true
  double weaker_target_db = 6.0;              // dB (>= 0), training-like: the second target this much weaker; default 6
  double velocity_fraction = 1.0;             // training-like: velocity uniform in +- this x v_max (0..1]; default 1
  DeviceErrors device;                        // training-like: the device's channel errors; default none (ideal)
  // Model window choice (ChannelCompleter::auto_window): largest allowed relative change
  // |y_window - y_map| / |y_map| of the completed array y at the targets' cell; default 0.02 (-34 dB).
  double window_tolerance = 0.02;
  int window_probes = 8;                      // probe trials (highest SNR, both conditions, spread separations); default 8
  std::uint64_t seed = 1;                     // all phases, centres, velocities and noise derive from it
  int threads = 0;                            // threads for the per-trial work; 0 = all cores
};

// One measured point of a curve.
struct ResolutionPoint {
  double separation_deg = 0;
  int resolved = 0;  // trials resolved, out of ResolutionCurve::trials
  double probability = 0;
  double ci95_low = 0, ci95_high = 0;  // Wilson score interval (95 %) of the probability
};

struct ResolutionCurve {
  std::string condition;  // "ideal" or "training_like"
  std::string method;
  double snr_db = 0;
  int trials = 0;
  std::vector<ResolutionPoint> points;  // every separation scored for this method, increasing
  // Smallest scored separation from which every larger scored one resolves (the threshold search's upper
  // bracket end); -1 = not resolved at the sweep end.
  double min_separation_deg = -1;
  double bracket_low_deg = -1;  // largest failing separation below it (-1: it is the sweep start)
};

struct ResolutionCondition {
  std::string name;                  // "ideal" or "training_like"
  std::string description;           // one line for reports
  std::vector<double> min_separation_deg;  // per method (ResolutionSummary::methods), at the reference SNR; -1 = none
};

struct ResolutionSummary {
  std::vector<ResolutionCurve> curves;          // one per (condition, method, SNR)
  std::vector<std::string> methods;             // input_fft, full_fft, burg, music, [model]
  std::vector<ResolutionCondition> conditions;  // ideal, [training_like]
  double reference_snr_db = 0;
  std::vector<int> input_channels;
  ResolutionOptions options;  // as run (input_channels resolved)
  int model_range_bins = 0, model_doppler_bins = 0;  // cube size the model got (0 = no model)
  // Largest relative change of the completed target cell on the window-choice probes against the whole
  // map (0 when the window is the whole map; -1 when the window was fixed and not probed).
  double model_window_deviation = -1;
  double seconds = 0;                                // wall time of the study
  // {"conditions": {name: {"methods": {method: {"min_separation_deg", "per_snr_db", "curves"}},
  //  "improvement_factor", "full_array_factor", ...}}, "reference_snr_db", "input_channels", "search", ...}
  std::string to_json() const;
  const ResolutionCurve* curve(const std::string& condition, const std::string& method, double snr_db) const;
};

// Wilson score interval of a binomial proportion `successes` / `trials` at normal quantile z (1.959964 =
// 95 %). Returns {low, high}; trials must be positive.
std::pair<double, double> wilson_interval(int successes, int trials, double z = 1.959963984540054);

// Threshold search on a rate function of the separation (returns the resolved fraction in [0, 1]):
// walks the coarse grid max, ..., min + step, min (max always included) downward to the first point below
// `required`, brackets the threshold by it and its successor, and bisects that bracket until it is at most
// `precision` wide (grid points below the bracket are not scored). Assumes the rate crosses `required` once inside the bracket. Returns {low, high}:
// high = the smallest separation found to pass (-1 if the sweep end fails), low = the largest failing one
// below it (-1 if the sweep start passes). Every call of `rate` is at a distinct separation.
std::pair<double, double> search_threshold(const std::function<double(double)>& rate, double min, double max,
                                           double step, double precision, double required);

// Runs the study on `radar`'s azimuth ULA through the same range-Doppler processing as `r2s2 process`.
// `model` may be empty (the model method is then skipped). Results depend on the seed only, not on threads.
ResolutionSummary measure_angular_resolution(const RadarConfig& radar, const ResolutionOptions& options,
                                             const ChannelCompleter& model = {}, const std::string& model_name = "model");

// Writes DIR/resolution.json and DIR/resolution_<condition>_snr<S>dB.png (resolved probability against
// separation with Wilson 95 % bars, one curve per method, the required probability as a line) atomically.
void write_resolution_outputs(const std::string& dir, const ResolutionSummary& summary);

}  // namespace r2s2
