#pragma once
// Classical channel-reconstruction baselines the learned model is compared with: fill the missing channels of
// a uniform linear array from the known ones, independently in every range-Doppler cell.
//
// Channel index = position along the ULA in units of the element spacing. All arithmetic is in double
// precision; results are rounded to cfloat once. docs/core.md ("Baselines") explains the choices.
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/radar_config.h"

namespace r2s2 {

enum class ReconstructionMethod {
  ZeroFill,  // missing channels set to zero (what the network sees as input)
  Linear,    // piecewise linear; linear extrapolation at the edges
  Cubic,     // natural cubic spline (real and imaginary parts), linear beyond the end knots
  Burg,      // noise-gated AR model by Burg's method, order by AICc, forward/backward linear prediction
  PlaneWave  // noise-gated least-squares fit of one or two plane waves, with TDM alias hypotheses
};

// "zero_fill", "linear", "cubic", "burg", "plane_wave"; anything else throws r2s2::Error listing these.
ReconstructionMethod parse_reconstruction(const std::string& name);
std::string reconstruction_name(ReconstructionMethod method);
// The name of every method in enum order, the order reports (eval's metrics.json) list the baselines in.
const std::vector<std::string>& reconstruction_names();

// How Burg's automatic order is chosen; rho_p = mean forward/backward prediction-error power at order p,
// N = known channels in runs of >= 2.
enum class ArOrderCriterion {
  Fpe,  // final prediction error rho_p (N + p + 1) / (N - p - 1) (Akaike 1970)
  Mdl,  // minimum description length N ln rho_p + p ln N (Rissanen 1978)
  Aicc  // corrected AIC N ln rho_p + 2 p + 2 p (p + 1) / (N - p - 1) (Hurvich and Tsai 1989)
};

struct ReconstructionOptions {
  // Burg: fixed AR model order (count of prediction coefficients); 0 = automatic: the order in
  // 1..min(burg_max_order, longest known run - 1, N - 2) that minimises burg_order_criterion (N = known
  // channels in runs of >= 2; N - p - 1 > 0 keeps the FPE and AICc penalties finite). Default 0. If no order is
  // possible (no run of order + 1 known channels, or N < 3), Burg falls back to Cubic.
  int burg_order = 0;
  // Burg, automatic order: highest order considered. Count, >= 1; default 4.
  int burg_max_order = 4;
  // Burg, automatic order: the criterion minimised. Default Aicc (on 4..14 known channels it picks the true
  // order of AR processes far more often than FPE or MDL, which overfit at such small N; docs/core.md).
  ArOrderCriterion burg_order_criterion = ArOrderCriterion::Aicc;
  // Burg: stop raising the order once the prediction-error energy of the current order has fallen below this
  // fraction of the order-0 one (the data is already predicted exactly; fitting rounding noise would only
  // make extrapolation worse). Dimensionless, in [0, 1); default 1e-10 (float32 rounding gives ~1e-14).
  double burg_min_error_ratio = 1e-10;
  // Burg: when tdm_slot_of_channel is given, de-rotate the known channels by the TDM alias hypothesis that the
  // one-wave plane-wave fit picks, run Burg, and re-apply the hypothesis to the predictions. Default true.
  bool burg_tdm = true;

  // Noise gate of Burg and PlaneWave: the missing channels of a cell are set to zero when the cell's
  // known-channel energy sum_k |x_k|^2 (K known channels) is at or below sigma^2 * g_K, where g_K solves
  // Q(K, g_K) = gate_false_alarm (Q = regularised upper incomplete gamma function: for noise alone the sum is
  // sigma^2 times a Gamma(K, 1) variable, so a noise-only cell passes with probability gate_false_alarm).
  // See noise_gate_threshold(). Default true.
  bool noise_gate = true;
  // sigma^2: mean noise power of one channel sample, in |x|^2 units. Negative = estimate it:
  // reconstruct_channels uses estimate_noise_power() on the cube; reconstruct_vector (one cell, no noise
  // statistics) then applies no gate. Default -1.
  double noise_power = -1.0;
  // Probability that a noise-only cell passes the gate. In (0, 1); default 1e-6 (K = 4: g_4 = 21.4, i.e. a
  // mean known-channel power 7.3 dB above sigma^2).
  double gate_false_alarm = 1e-6;

  // PlaneWave: most plane waves fitted per cell, 1 or 2. A second wave is tried only when sigma^2 is known
  // (noise_power, or the cube's estimate), K >= 6 (at least twice as many real observations as the 6 real
  // parameters) and the one-wave residual is above plane_wave_min_error_ratio of the cell energy; it is kept
  // when the residual energy it removes, E_1 - E_2, exceeds sigma^2 ln(D / plane_wave_second_false_alarm)
  // (D = known aperture in channels). Default 2.
  int plane_wave_max_waves = 2;
  // PlaneWave: about the probability that noise alone earns a second wave: the one-wave residual of noise has
  // ~D independent periodogram values |S(w)|^2 / K, each sigma^2 times an Exp(1) variable, so their maximum
  // exceeds sigma^2 ln(D / p) with probability ~p. In (0, 1); default 1e-3.
  double plane_wave_second_false_alarm = 1e-3;
  // PlaneWave: a one-wave residual energy below this fraction of the known-channel energy is rounding; no
  // second wave is tried. Dimensionless, in [0, 1); default 1e-10.
  double plane_wave_min_error_ratio = 1e-10;

  // TDM slot (0..tdm_slots-1, the position of the channel's Tx in the firing order) of each ULA channel; empty =
  // no TDM structure known (one hypothesis). With it, PlaneWave (and Burg when burg_tdm) tries the residual
  // Doppler-alias phases exp(j 2 pi h s / tdm_slots), h = 0..tdm_slots-1, on slot s and keeps the best LS fit.
  // Default empty. set_tdm_slots() fills it from a radar config.
  std::vector<int> tdm_slot_of_channel;
  // Number of TDM transmit slots N_tx (tdm_tx_order length). >= 1; default 1.
  int tdm_slots = 1;

  // Worker threads for reconstruct_channels; 0 = all cores. Results do not depend on it. Default 0.
  int threads = 0;
};

// Sets options.tdm_slot_of_channel (from the VirtualChannel tdm_slot of each azimuth_ula() channel) and
// options.tdm_slots (tdm_tx_order length) for the radar's azimuth ULA.
void set_tdm_slots(ReconstructionOptions& options, const RadarConfig& radar);

// Fills the missing channels of a ULA cube in place. cube: (ULA channel, range, Doppler); known[c] says channel
// c holds valid data. Missing channels are overwritten (their old contents are never read, NaN allowed);
// known channels are never changed. Any pattern works: both edges missing (super-resolution), interior gaps
// (sparse arrays), single missing channels.
//   ZeroFill:  zeros.
//   Linear:    between the two known neighbours; beyond the outermost known channels, the line through the two
//              nearest known channels (a constant if only one channel is known).
//   Cubic:     natural cubic spline through the known channels (second derivative zero at the end knots),
//              continued as a straight line with the end slope beyond them (C2 there); 1 known channel gives a
//              constant, 2 a straight line.
//   Burg:      noise gate (see options), then one AR(p) model per cell, fitted by Burg's method jointly on all
//              contiguous runs of known channels (forward and backward errors of every run summed), p by AICc.
//              Missing channels right of known data get forward predictions x[n] = -sum_i a_i x[n-i]
//              (recursively, through gaps), those left of it backward predictions x[n] = -sum_i conj(a_i) x[n+i];
//              where both exist (interior gaps) they are blended with weights inversely proportional to the
//              distance from the nearest known channel on each side. Falls back to Cubic when no known run has
//              order + 1 channels (e.g. a sparse array with isolated known channels) or when the known runs carry
//              no energy. With TDM slots and burg_tdm, the fit runs on the de-rotated data (see options).
//   PlaneWave: noise gate, then per cell and TDM hypothesis h the LS single plane wave A exp(j w c): w maximises
//              |sum_k y_k exp(-j w c_k)|^2 (y = known data de-rotated by h), found on a zero-padded DFT grid of
//              at least 4 points per main-lobe width, then refined by safeguarded Newton steps; A by LS. The
//              hypothesis with the smallest residual wins (ties: the lowest h); hypotheses that no known channel
//              can tell apart are not tried. Optionally a second wave (see options), fitted by alternating
//              one-wave fits to the residual of the other wave with joint LS amplitudes. Missing channel c gets
//              sum_m A_m exp(j w_m c) exp(j 2 pi h s_c / N_tx). On sparse patterns the spatial frequency is
//              ambiguous (grating lobes of the known positions); the fit then takes the first grid maximum.
// Throws r2s2::Error if known.size() != channel count, no channel is known (except ZeroFill), an option is
// out of range, or a known channel holds NaN/Inf (the cube is then left unchanged).
void reconstruct_channels(Array3<cfloat>& cube, const std::vector<bool>& known, ReconstructionMethod method,
                          const ReconstructionOptions& options = {});

// The per-cell kernel on one channel vector: reconstruct_channels applies exactly this to every cell (with the
// cube's noise power; here the gate needs options.noise_power >= 0).
void reconstruct_vector(std::vector<cfloat>& x, const std::vector<bool>& known, ReconstructionMethod method,
                        const ReconstructionOptions& options = {});

// sigma^2 estimated from the known channels of a ULA cube: median over known channels and cells of |x|^2,
// divided by ln 2 (the median of an exponential variable of mean sigma^2). Robust while fewer than half of
// the samples hold signal. Throws r2s2::Error on a size mismatch or when no channel is known.
double estimate_noise_power(const Array3<cfloat>& cube, const std::vector<bool>& known);

// g_K of the noise gate: Q(K, g_K) = false_alarm, Q(K, x) = exp(-x) sum_{i<K} x^i / i!. known_count >= 1,
// false_alarm in (0, 1); throws r2s2::Error otherwise.
double noise_gate_threshold(int known_count, double false_alarm);

// Highest AR order Burg considers for this known pattern (burg_order if set, else the automatic maximum;
// 0 = it falls back to Cubic). Throws like reconstruct_vector on a bad pattern or option.
int burg_model_order(const std::vector<bool>& known, const ReconstructionOptions& options = {});

// The AR order Burg uses on this vector after the early stop and the order criterion; 0 when the gate zeroes the
// cell (options.noise_power >= 0 required for the gate) or Burg falls back to Cubic.
int burg_selected_order(const std::vector<cfloat>& x, const std::vector<bool>& known,
                        const ReconstructionOptions& options = {});

// What PlaneWave fitted on one vector: x_c = tdm(c) * sum_m amplitude[m] exp(j frequency_rad[m] c) for the
// model's channels, tdm(c) = exp(j 2 pi tdm_hypothesis s_c / N_tx).
struct PlaneWaveFit {
  bool gated = false;                   // the noise gate zeroed the cell (nothing else is set)
  int tdm_hypothesis = 0;               // h in 0..tdm_slots-1
  std::vector<double> frequency_rad;    // spatial frequency w_m in rad per element, in [-pi, pi), 1 or 2 of them
  std::vector<cdouble> amplitude;       // A_m referred to channel 0
  double residual_energy = 0.0;         // sum over known channels of |x - model|^2
};
PlaneWaveFit plane_wave_fit(const std::vector<cfloat>& x, const std::vector<bool>& known,
                            const ReconstructionOptions& options = {});

// Whether `method` writes non-zero data into some missing channel outside [first known, last known] for this
// pattern, i.e. extrapolates (super-resolution, or a missing edge channel). ZeroFill never does; the gated
// methods count as extrapolating (they do in every cell that passes the gate). False when nothing is known.
bool reconstruction_extrapolates(ReconstructionMethod method, const std::vector<bool>& known);

// Linear and Cubic: fixed interpolation kernels with no signal model, the paper's kind of baseline for sparse
// and missing channels ("best interpolating baseline" is the best of these).
bool is_interpolating_baseline(ReconstructionMethod method);

}  // namespace r2s2
