#pragma once
// Classical channel-reconstruction baselines the learned model is compared with: fill the missing channels of
// a uniform linear array from the known ones, independently in every range-Doppler cell.
//
// Channel index = position along the ULA in units of the element spacing. All arithmetic is in double
// precision; results are rounded to cfloat once.
#include <string>
#include <vector>

#include "r2s2/core/array.h"

namespace r2s2 {

enum class ReconstructionMethod {
  ZeroFill,  // missing channels set to zero (what the network sees as input)
  Linear,    // piecewise linear; linear extrapolation at the edges
  Cubic,     // natural cubic spline (real and imaginary parts), linear beyond the end knots
  Burg       // AR model by Burg's method, forward/backward linear prediction
};

// "zero_fill", "linear", "cubic", "burg"; anything else throws r2s2::Error listing these.
ReconstructionMethod parse_reconstruction(const std::string& name);
std::string reconstruction_name(ReconstructionMethod method);

struct ReconstructionOptions {
  // Burg: AR model order (count of prediction coefficients); 0 = automatic, min(4, longest known run - 1).
  // Default 0. If no run of known channels has at least order + 1 channels, Burg falls back to Cubic.
  int burg_order = 0;
  // Burg: stop raising the order once the prediction-error energy of the current order has fallen below this
  // fraction of the order-0 one (the data is already predicted exactly; fitting rounding noise would only
  // make extrapolation worse). Dimensionless, in [0, 1); default 1e-10 (float32 rounding gives ~1e-14).
  double burg_min_error_ratio = 1e-10;
  // Worker threads for reconstruct_channels; 0 = all cores. Results do not depend on it. Default 0.
  int threads = 0;
};

// Fills the missing channels of a ULA cube in place. cube: (ULA channel, range, Doppler); known[c] says channel
// c holds valid data. Missing channels are overwritten (their old contents are never read, NaN allowed);
// known channels are never changed. Any pattern works: both edges missing (super-resolution), interior gaps
// (sparse arrays), single missing channels.
//   ZeroFill: zeros.
//   Linear:   between the two known neighbours; beyond the outermost known channels, the line through the two
//             nearest known channels (a constant if only one channel is known).
//   Cubic:    natural cubic spline through the known channels (second derivative zero at the end knots),
//             continued as a straight line with the end slope beyond them (C2 there); 1 known channel gives a
//             constant, 2 a straight line.
//   Burg:     one AR(p) model per cell, fitted by Burg's method jointly on all contiguous runs of known
//             channels (forward and backward errors of every run summed). Missing channels right of known data
//             get forward predictions x[n] = -sum_i a_i x[n-i] (recursively, through gaps), those left of it
//             backward predictions x[n] = -sum_i conj(a_i) x[n+i]; where both exist (interior gaps) they are
//             blended with weights inversely proportional to the distance from the nearest known channel on
//             each side. Falls back to Cubic when no known run has order + 1 channels (e.g. a sparse array
//             with isolated known channels) or when the known runs carry no energy.
// Throws r2s2::Error if known.size() != channel count, no channel is known (except ZeroFill), an option is
// out of range, or a known channel holds NaN/Inf (the cube is then left unchanged).
void reconstruct_channels(Array3<cfloat>& cube, const std::vector<bool>& known, ReconstructionMethod method,
                          const ReconstructionOptions& options = {});

// The per-cell kernel on one channel vector: reconstruct_channels applies exactly this to every cell.
void reconstruct_vector(std::vector<cfloat>& x, const std::vector<bool>& known, ReconstructionMethod method,
                        const ReconstructionOptions& options = {});

// The AR order Burg uses for this known pattern before the early stop (0 = it falls back to Cubic).
// Throws like reconstruct_vector on a bad pattern or option.
int burg_model_order(const std::vector<bool>& known, const ReconstructionOptions& options = {});

}  // namespace r2s2
