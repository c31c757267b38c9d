#pragma once
// TDM-MIMO Doppler disambiguation. After TDM compensation with the measured (aliased) Doppler, a return whose
// true Doppler lies k Doppler spans away from the measured bin keeps a residual phase exp(j 2 pi k s / N_tx)
// on TDM slot s. Only k mod N_tx matters to the array; per range-Doppler cell the hypothesis h = k mod N_tx
// that makes the azimuth array most coherent (largest zero-padded FFT beam) is chosen and removed from every
// channel of the cell, and the velocity becomes unambiguous within [-N_tx v_max, N_tx v_max). Cells under a
// power gate (noise) or whose best beam holds too little of their energy (several comparable returns) keep
// h = 0. Method, gates and measured accuracy: docs/core.md, "TDM Doppler disambiguation".
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/detection.h"
#include "r2s2/core/radar_config.h"

namespace r2s2 {

struct TdmDisambiguationOptions {
  double gate_db = 6.0;  // dB; a cell is decided only when its mean power over the virtual channels exceeds the
                         // noise estimate (median |x|^2 / ln 2 over all cells and channels) by this much; other
                         // cells keep h = 0 (noise is left as it is). Default 6
  double min_coherence = 0.5;  // a cell is decided only when the best hypothesis puts at least this share of the
                               // aperture energy into one beam, i.e. one return dominates it (1 = a plane wave,
                               // ~0.9 for one return at 10 dB, ~0.5 for two equal returns); other cells keep
                               // h = 0. Default 0.5 (trade-off measured in docs/core.md)
  bool all_channels = true;  // the coherence test also uses the channels off the azimuth ULA whose x lies on its
                             // grid (AWR1843: Tx2's raised row), added to the ULA element below them; default on
  int fft_bins = 64;     // length of the zero-padded, untapered FFT over the ULA grid whose peak power is the
                         // coherence of a hypothesis; raised to the aperture length if shorter. Default 64
  int threads = 0;       // worker threads; 0 = all cores
};

struct TdmDisambiguationSummary {
  bool applied = false;              // false: 1 Tx, or an azimuth ULA within one TDM slot (nothing to tell apart)
  int tx_count = 1;                  // N_tx, the TDM slots per loop
  Array2<std::uint8_t> hypothesis;   // (range, Doppler): h in 0..N_tx-1 removed from the cell; 0 where not decided.
                                     // Empty when not applied
  double noise_power = 0.0;          // cube units^2 per channel and cell: median |x|^2 / ln 2 over the cube
  std::size_t decided_cells = 0;     // cells above the power gate and the coherence threshold
  std::size_t nonzero_cells = 0;     // decided cells with h != 0
};

// Disambiguates a TDM-compensated cube (RangeDopplerProcessor output, compensate_tdm on) in place. Throws
// r2s2::Error on a shape mismatch or bad options. Deterministic; the thread count does not change the result.
TdmDisambiguationSummary disambiguate_tdm(RangeDopplerCube& rd, const RadarConfig& radar,
                                          const TdmDisambiguationOptions& options = {});

// Per-channel noise power of a range-Doppler cube: the median of |x|^2 over every channel and cell divided by
// ln 2 (the median of an exponential variable is ln 2 times its mean). Robust while most cells hold noise.
double median_noise_power(const RangeDopplerCube& rd);

// The alias k (Doppler spans of 2 v_max added to the bin's velocity) that hypothesis h stands for at
// fftshifted Doppler bin `doppler_bin`: k = h mod N_tx, chosen so the velocity lies in [-N_tx v_max, N_tx v_max).
int tdm_doppler_alias(const RadarConfig& radar, int doppler_bin, int hypothesis);
// velocity_of_bin(doppler_bin) + 2 v_max tdm_doppler_alias(...), m/s, positive receding.
double tdm_velocity_mps(const RadarConfig& radar, int doppler_bin, int hypothesis);

// Rewrites each detection's velocity_mps and doppler_alias from the hypothesis of its cell.
void apply_tdm_velocities(std::vector<Detection>& detections, const Array2<std::uint8_t>& hypothesis,
                          const RadarConfig& radar);

// How many signal cells carry a nonzero hypothesis: for 2 Tx an odd alias, for N_tx Tx an alias that is not a
// multiple of N_tx (the ones that break the array). Counts add over frames.
struct TdmAliasStats {
  std::size_t frames = 0;         // cubes counted
  std::size_t cells = 0;          // range-Doppler cells
  std::size_t signal_cells = 0;   // cells whose mean power over channels is above the signal threshold
  std::size_t nonzero_cells = 0;  // signal cells with h != 0
  std::size_t zero_doppler_signal_cells = 0;   // signal cells in Doppler bins D/2 - 1 .. D/2 + 1
  std::size_t zero_doppler_nonzero_cells = 0;  // of those, h != 0 (an error for a static radar's static scene)
  double signal_threshold_db = 10.0;  // dB above median_noise_power
  double share() const;           // nonzero_cells / signal_cells; NaN when there is no signal cell
  void add(const TdmAliasStats& other);  // sums the counts (thresholds must agree; throws otherwise)
};

// `hypothesis` as disambiguate_tdm returned it for `rd` (an empty map counts every cell as h = 0).
TdmAliasStats tdm_alias_stats(const RangeDopplerCube& rd, const Array2<std::uint8_t>& hypothesis,
                              double signal_threshold_db = 10.0);

// {"frames", "cells", "signal_cells", "nonzero_cells", "zero_doppler_signal_cells", "zero_doppler_nonzero_cells",
// "signal_threshold_db", "nonzero_share"} (share null when there is no signal cell).
std::string tdm_alias_stats_to_json(const TdmAliasStats& stats);

}  // namespace r2s2
