#pragma once
// Two-dimensional CFAR detection on square-law (range, Doppler) power maps.
//
// Window around each cell under test (CUT): a guard block of (2 guard_range + 1) x (2 guard_doppler + 1) cells,
// surrounded by train_range / train_doppler training cells on each side. Doppler wraps circularly (the
// spectrum is periodic); at the range edges only the training cells that exist are used, and the threshold
// factor is recomputed for that cell count, so the design Pfa holds in every cell.
//
// Noise model behind the threshold factors: each map cell is the sum of `looks` independent exponential
// powers of equal mean (Gamma(looks) in noise). Neighbouring cells of a windowed FFT are correlated, which
// the model ignores: the noise estimate stays unbiased, but the false-alarm rate rises a little.
#include <cstddef>
#include <cstdint>
#include <string>

#include "r2s2/core/array.h"

namespace r2s2 {

enum class CfarKind { CellAveraging, OrderedStatistic };

// "ca" -> CellAveraging, "os" -> OrderedStatistic; anything else throws r2s2::Error.
CfarKind parse_cfar(const std::string& name);
std::string cfar_name(CfarKind kind);  // "ca" | "os"

struct CfarOptions {
  CfarKind kind = CfarKind::CellAveraging;  // noise statistic: training mean (CA) or k-th smallest (OS); default CA
  int guard_range = 2;        // cells, guard cells each side of the CUT along range; default 2
  int guard_doppler = 2;      // cells, guard cells each side along Doppler; default 2
  int train_range = 8;        // cells, training cells beyond the guard each side along range; default 8
  int train_doppler = 4;      // cells, training cells beyond the guard each side along Doppler; default 4
  double pfa = 1e-4;          // design probability of false alarm per cell, in (0, 1); default 1e-4
  double os_rank_fraction = 0.75;  // OS only: rank k = round(fraction * training cells), in (0, 1]; default 0.75
  int looks = 1;              // number of non-coherently summed exponential looks per map cell, >= 1; default 1
  int threads = 0;            // worker threads; 0 = all cores; default 0 (results do not depend on it)
};

struct CfarResult {
  Array2<std::uint8_t> detected;  // (range, Doppler): 1 where power > threshold
  Array2<float> threshold;        // (range, Doppler): detection threshold, same units as the power map
  Array2<float> noise;            // (range, Doppler): unbiased estimate of the mean noise power of the cell
  std::size_t count = 0;          // number of detected cells
};

// power: (range, Doppler) square-law map, finite and non-negative. Throws r2s2::Error on an empty map, a
// Doppler axis shorter than the window, bad options, a non-finite or negative value, or a cell left without
// training cells.
CfarResult cfar_2d(const Array2<float>& power, const CfarOptions& options);

// Non-coherent integration: sum over channels of |rd|^2, giving a (range, Doppler) map. `threads` as above.
Array2<float> range_doppler_power(const RangeDopplerCube& rd, int threads = 0);

// Threshold factors and their maths (exposed for tests and for tools that print design figures).
//
// CA: threshold = alpha * mean of the N training cells; P_fa = P(X > (alpha / N) Y) with X ~ Gamma(L) and
//     Y ~ Gamma(N L), which is I_{1/(1 + alpha/N)}(N L, L) (regularised incomplete beta).
// OS: threshold = alpha * (k-th smallest training cell). L = 1: P_fa = prod_{i=0}^{k-1} (N - i) / (N - i + alpha).
//     L > 1: P_fa = integral of Q(L, alpha y) f_k(y) dy, with f_k the density of the k-th order statistic of N
//     Gamma(L) variables and Q the regularised upper incomplete gamma; evaluated by Simpson quadrature over
//     the support of f_k.
// Both are decreasing in alpha; cfar_threshold_factor solves P_fa(alpha) = pfa by bisection and caches the
// result per (kind, N, k, L, pfa). os_rank is ignored for CA.
double cfar_false_alarm_probability(CfarKind kind, int training_cells, int os_rank, int looks, double alpha);
double cfar_threshold_factor(CfarKind kind, int training_cells, int os_rank, int looks, double pfa);
// OS rank used for N training cells: round(fraction * N) clamped to [1, N].
int cfar_os_rank(int training_cells, double os_rank_fraction);
// E[k-th smallest of N Gamma(L) variables] / E[Gamma(L)]: divides the OS statistic into a mean-noise estimate.
double cfar_os_noise_scale(int training_cells, int os_rank, int looks);

// Regularised incomplete beta I_x(a, b) for a, b > 0 and x in [0, 1] (continued fraction).
double regularized_incomplete_beta(double a, double b, double x);
// Regularised upper incomplete gamma Q(n, x) = P(Gamma(n) > x) for integer n >= 1 and x >= 0.
double regularized_upper_gamma(int n, double x);

}  // namespace r2s2
