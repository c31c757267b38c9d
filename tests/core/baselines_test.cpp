#include "r2s2/core/constants.h"
#include "r2s2/core/baselines.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "r2s2/core/error.h"
#include "r2s2/core/radar_config.h"
#include "test_util.h"

namespace r2s2 {
namespace {

constexpr int kChannels = 16;
constexpr double kFloatEps = std::numeric_limits<float>::epsilon();
// Values handed to the kernels are float: rounding a unit-modulus sample to cfloat moves it by up to
// sqrt(2) * eps / 2 ~ 0.71 eps, so closed-form comparisons of O(1) signals allow 4 eps on top of the bound.
constexpr double kFloatSlack = 4 * kFloatEps;

const ReconstructionMethod kAllMethods[] = {ReconstructionMethod::ZeroFill, ReconstructionMethod::Linear,
                                            ReconstructionMethod::Cubic, ReconstructionMethod::Burg,
                                            ReconstructionMethod::PlaneWave};

std::vector<bool> known_range(int first, int last) {  // channels [first, last] known
  std::vector<bool> k(kChannels, false);
  for (int c = first; c <= last; ++c) k[static_cast<std::size_t>(c)] = true;
  return k;
}

std::vector<bool> all_but(std::initializer_list<int> missing, int n = kChannels) {
  std::vector<bool> k(static_cast<std::size_t>(n), true);
  for (int c : missing) k[static_cast<std::size_t>(c)] = false;
  return k;
}

std::vector<bool> every(int step, int n) {  // channels 0, step, 2 step, ... known
  std::vector<bool> k(static_cast<std::size_t>(n), false);
  for (int c = 0; c < n; c += step) k[static_cast<std::size_t>(c)] = true;
  return k;
}

std::vector<int> two_halves(int n) {  // TDM slot of each ULA channel for 2 Tx: slot 0 left half, 1 right half
  std::vector<int> s(static_cast<std::size_t>(n));
  for (int c = 0; c < n; ++c) s[static_cast<std::size_t>(c)] = c < n / 2 ? 0 : 1;
  return s;
}

cfloat to_cfloat(std::complex<double> v) { return cfloat(static_cast<float>(v.real()), static_cast<float>(v.imag())); }

// Sampled signal with the missing channels set to NaN: a method that read them would produce NaN.
template <class F>
std::vector<cfloat> sampled(F f, const std::vector<bool>& known, std::vector<cfloat>* truth = nullptr) {
  std::vector<cfloat> x(known.size());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t c = 0; c < known.size(); ++c) {
    const cfloat v = to_cfloat(f(static_cast<double>(c)));
    if (truth) truth->push_back(v);
    x[c] = known[c] ? v : cfloat(nan, nan);
  }
  return x;
}

// Distance from c to the farthest known channel among its nearest known neighbours (left and right): the
// number of prediction steps behind the worst of the (one or two) Burg predictions blended at c.
int prediction_steps(const std::vector<bool>& known, int c) {
  int left = -1, right = -1;
  for (int i = c; i >= 0; --i)
    if (known[static_cast<std::size_t>(i)]) {
      left = c - i;
      break;
    }
  for (int i = c; i < static_cast<int>(known.size()); ++i)
    if (known[static_cast<std::size_t>(i)]) {
      right = i - c;
      break;
    }
  return std::max(left, right);
}

struct Pattern {
  const char* name;
  std::vector<bool> known;
};

std::vector<Pattern> plane_wave_patterns() {
  return {{"super-resolution, central 4 of 16", known_range(6, 9)},
          {"central 8 of 16", known_range(4, 11)},
          {"interior gap 6..9", all_but({6, 7, 8, 9})},
          {"missing right edge channel", all_but({15})},
          {"missing left edge channel", all_but({0})}};
}

TEST(Baselines, NamesRoundTrip) {
  for (auto m : kAllMethods) EXPECT_EQ(parse_reconstruction(reconstruction_name(m)), m);
  EXPECT_EQ(reconstruction_name(ReconstructionMethod::ZeroFill), "zero_fill");
  EXPECT_EQ(reconstruction_name(ReconstructionMethod::PlaneWave), "plane_wave");
  EXPECT_THROW(parse_reconstruction("bicubic"), Error);
}

// eval's metrics.json lists the baselines by these names, in this order.
TEST(Baselines, NameListHasEveryMethodInEnumOrder) {
  EXPECT_EQ(reconstruction_names(), (std::vector<std::string>{"zero_fill", "linear", "cubic", "burg", "plane_wave"}));
  std::vector<std::string> from_enum;
  for (auto m : kAllMethods) from_enum.push_back(reconstruction_name(m));
  EXPECT_EQ(reconstruction_names(), from_enum);
}

// A single plane wave is an exact AR(1) process: Burg's first reflection coefficient is exactly -e^{jk}, every
// later stage sees only rounding residue and stops, and prediction is exact up to rounding. The reflection
// coefficient is a ratio of sums of float products (accumulated in double), so its relative error is about
// one float epsilon and each recursion step adds that much; the result is rounded to float once more.
TEST(Baselines, BurgFillsAPlaneWaveToRoundingPrecision) {
  for (const Pattern& pattern : plane_wave_patterns())
    for (double k : {-3.0, -1.3, 0.0, 0.4, 2.2, 3.1}) {
      const double phi = 0.3;
      std::vector<cfloat> truth;
      auto wave = [&](double n) { return std::polar(1.0, k * n + phi); };
      std::vector<cfloat> x = sampled(wave, pattern.known, &truth);
      reconstruct_vector(x, pattern.known, ReconstructionMethod::Burg);
      for (int c = 0; c < kChannels; ++c) {
        const double tolerance = kFloatEps * (1 + prediction_steps(pattern.known, c)) + kFloatSlack;
        EXPECT_LE(std::abs(x[static_cast<std::size_t>(c)] - truth[static_cast<std::size_t>(c)]), tolerance)
            << pattern.name << ", k = " << k << ", channel " << c;
      }
    }
}

// Two plane waves A z1^n + B z2^n form an exact AR(2) process, but Burg reaches the exact AR(2) polynomial only
// if its stage-1 reflection coefficient lies on the family that the stage-2 Levinson update can complete, which
// happens when sum_n Re(A conj(B) e^{j d (n - 1/2)}) vanishes over the stage-1 products (d = k1 - k2). With one
// run centred at c this holds for any k1, k2 when A conj(B) e^{j d c} is imaginary (the waves in quadrature at
// the run centre), so that phase is chosen here. (For other phases Burg's stage-1 estimate is biased, a known
// property of the method, and the fill is only approximate.) Rounding is amplified by the AR(2) root
// sensitivity 1 / |z1 - z2|.
TEST(Baselines, BurgFillsTwoPlaneWavesFromALongRun) {
  const double amp2 = 0.6;
  for (auto run : {std::pair<int, int>{4, 11}, std::pair<int, int>{2, 13}})
    for (int order : {2, 4})
      for (auto ks : {std::pair<double, double>{0.5, -1.2}, {-0.4, 0.2}, {3.0, -3.0}}) {
        const auto known = known_range(run.first, run.second);
        const double centre = 0.5 * (run.first + run.second), d = ks.first - ks.second;
        const double psi = d * centre - kPi / 2;  // arg(A conj(B) e^{j d c}) = pi / 2
        auto waves = [&](double n) { return std::polar(1.0, ks.first * n) + std::polar(amp2, ks.second * n + psi); };
        std::vector<cfloat> truth;
        std::vector<cfloat> x = sampled(waves, known, &truth);
        ReconstructionOptions options;
        options.burg_order = order;
        ASSERT_EQ(burg_model_order(known, options), order);
        reconstruct_vector(x, known, ReconstructionMethod::Burg, options);
        const double root_separation = std::abs(std::polar(1.0, ks.first) - std::polar(1.0, ks.second));
        for (int c = 0; c < kChannels; ++c) {
          const double tolerance =
              kFloatEps * (1 + prediction_steps(known, c)) * (1.0 + amp2) / root_separation + kFloatSlack;
          EXPECT_LE(std::abs(x[static_cast<std::size_t>(c)] - truth[static_cast<std::size_t>(c)]), tolerance)
              << "run " << run.first << ".." << run.second << ", order " << order << ", k = " << ks.first << ", "
              << ks.second << ", channel " << c;
        }
      }
}

// Two runs carrying the same plane wave with different complex amplitudes (1 on the left run, c on the right):
// each run is exactly AR(1) with the same pole, so the joint fit is exact, the forward prediction across the
// gap continues amplitude 1 and the backward one amplitude c. The blend at distance df from the left run and
// db from the right run is therefore (db * 1 + df * c) / (df + db) times the wave, in closed form.
TEST(Baselines, BurgBlendsForwardAndBackwardPredictionsByDistance) {
  const auto known = all_but({6, 7, 8, 9});  // runs 0..5 and 10..15
  const double k = 0.9;
  const std::complex<double> c(0.5, 1.5);
  auto step_wave = [&](double n) { return (n < 8 ? 1.0 : c) * std::polar(1.0, k * n); };
  std::vector<cfloat> x = sampled(step_wave, known);
  reconstruct_vector(x, known, ReconstructionMethod::Burg);
  for (int n = 6; n <= 9; ++n) {
    const double df = n - 5, db = 10 - n;
    const std::complex<double> expected = (db + df * c) / (df + db) * std::polar(1.0, k * n);
    const double tolerance = kFloatEps * (1 + 4) * std::abs(c) + kFloatSlack;
    EXPECT_LE(std::abs(std::complex<double>(x[static_cast<std::size_t>(n)]) - expected), tolerance) << n;
  }
}

TEST(Baselines, BurgOrderIsAutomaticOrFallsBackToCubic) {
  EXPECT_EQ(burg_model_order(known_range(6, 9)), 2);   // min(burg_max_order 4, run 4 - 1, N 4 - 2): FPE needs N - p - 1 > 0
  EXPECT_EQ(burg_model_order(known_range(4, 11)), 4);  // min(4, 8 - 1, 8 - 2)
  EXPECT_EQ(burg_model_order(all_but({2, 9})), 4);     // runs 2, 6, 6: min(4, 5, 14 - 2)
  ReconstructionOptions fixed;
  fixed.burg_order = 3;
  EXPECT_EQ(burg_model_order(known_range(6, 9), fixed), 3);  // a fixed order only needs a run of order + 1
  const auto sparse = every(5, kChannels);             // 0, 5, 10, 15: isolated channels
  EXPECT_EQ(burg_model_order(sparse), 0);
  ReconstructionOptions too_high;
  too_high.burg_order = 4;
  EXPECT_EQ(burg_model_order(known_range(6, 9), too_high), 0);  // needs a run of 5
  // The fallback is exactly the cubic spline.
  std::mt19937 rng(7);
  std::normal_distribution<float> g;
  std::vector<cfloat> a(kChannels);
  for (auto& v : a) v = cfloat(g(rng), g(rng));
  std::vector<cfloat> b = a;
  reconstruct_vector(a, sparse, ReconstructionMethod::Burg);
  reconstruct_vector(b, sparse, ReconstructionMethod::Cubic);
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(cfloat)), 0);
}

// Linear interpolation error on [x_i, x_i + h]: |f(x) - L f(x)| <= (x - x_i)(x_i + h - x) / 2 * max|f''|
// (<= h^2 / 8 max|f''| at the midpoint). For f = e^{j(w n + phi)}, |f''| = w^2 everywhere and the bound is
// attained to leading order, so it is a sharp check.
TEST(Baselines, LinearInterpolationStaysWithinItsErrorBound) {
  const int h = 3, n = kChannels;  // known 0, 3, ..., 15: both ends known, no extrapolation
  const auto known = every(h, n);
  const double w = 0.2;
  auto f = [&](double c) { return std::polar(1.0, w * c + 0.4); };
  std::vector<cfloat> truth;
  std::vector<cfloat> x = sampled(f, known, &truth);
  reconstruct_vector(x, known, ReconstructionMethod::Linear);
  double worst_ratio = 0.0;
  for (int c = 0; c < n; ++c) {
    const double t = static_cast<double>(c % h);
    const double bound = t * (h - t) / 2 * w * w;
    const double err = std::abs(x[static_cast<std::size_t>(c)] - truth[static_cast<std::size_t>(c)]);
    EXPECT_LE(err, bound + kFloatSlack) << "channel " << c;
    if (bound > 0) worst_ratio = std::max(worst_ratio, err / bound);
  }
  constexpr double kLeadingOrderSharpness = 0.9;  // error / bound = 1 - O((w h)^2) ~ 0.97 for w h = 0.6
  EXPECT_GT(worst_ratio, kLeadingOrderSharpness);
}

// Natural cubic spline error bound, derived for uniform knots x_i = i h and f in C^4 with f''(x_0) =
// f''(x_K) = 0 (so the natural end conditions are exact):
//  - moments M_i = s''(x_i) satisfy M_{i-1} + 4 M_i + M_{i+1} = 6 (f_{i-1} - 2 f_i + f_{i+1}) / h^2; Taylor
//    gives for e_i = M_i - f''(x_i): |e_{i-1} + 4 e_i + e_{i+1}| <= (1/2 + 1) h^2 max|f''''|, and with e_0 =
//    e_K = 0 diagonal dominance gives max|e| <= (3/4) h^2 max|f''''|;
//  - the piecewise cubic with exact moments differs from f by <= h^2/8 * h^2/8 max|f''''| (its second
//    derivative is the linear interpolant of f''), and the moment errors move s by <= (h^2/6)(1/4)(3) max|e|.
// Total: |f - s| <= (1/64 + 6/64) h^4 max|f''''| = 7/64 h^4 max|f''''|.
// f = (1 + 0.5j) sin(pi n / 15) has f'' = 0 at both end knots; with h = 3 the bound (0.019) is below the linear
// interpolation error of this f (~0.04), so a linear fill would fail it.
TEST(Baselines, CubicSplineStaysWithinItsErrorBound) {
  const int h = 3, n = kChannels;
  const auto known = every(h, n);
  const double w = kPi / 15;
  const std::complex<double> amplitude(1.0, 0.5);
  auto f = [&](double c) { return amplitude * std::sin(w * c); };
  std::vector<cfloat> truth;
  std::vector<cfloat> cubic = sampled(f, known, &truth);
  std::vector<cfloat> linear = cubic;
  reconstruct_vector(cubic, known, ReconstructionMethod::Cubic);
  reconstruct_vector(linear, known, ReconstructionMethod::Linear);
  const double bound = 7.0 / 64.0 * std::pow(h, 4) * std::abs(amplitude) * std::pow(w, 4);
  double linear_worst = 0.0;
  for (int c = 0; c < n; ++c) {
    const std::size_t u = static_cast<std::size_t>(c);
    EXPECT_LE(std::abs(cubic[u] - truth[u]), bound + kFloatSlack) << "channel " << c;
    linear_worst = std::max(linear_worst, static_cast<double>(std::abs(linear[u] - truth[u])));
  }
  EXPECT_GT(linear_worst, bound);  // the bound discriminates cubic from linear
}

// Hand-computed natural spline through (0, 0), (2, 1), (4, 0): M_1 = -3/4; s(1) = s(3) = 1/2 + (h^2/6)(3/8)(3/4)
// = 0.6875 and the end slope at x = 4 is -1/2 + (h/6) M_1 = -3/4, so s(5) = -0.75 (linear continuation).
TEST(Baselines, CubicMatchesAHandComputedNaturalSpline) {
  const std::vector<bool> known{true, false, true, false, true, false};
  std::vector<cfloat> x{{0, 0}, {9, 9}, {1, -2}, {9, 9}, {0, 0}, {9, 9}};  // imaginary part: -2 * real
  reconstruct_vector(x, known, ReconstructionMethod::Cubic);
  for (auto [c, v] : {std::pair<int, double>{1, 0.6875}, {3, 0.6875}, {5, -0.75}}) {
    EXPECT_NEAR(x[static_cast<std::size_t>(c)].real(), v, kFloatSlack) << c;
    EXPECT_NEAR(x[static_cast<std::size_t>(c)].imag(), -2 * v, 2 * kFloatSlack) << c;
  }
  // Linear on the same data: midpoints 0.5 and the line through (2, 1), (4, 0) at 5: -0.5.
  std::vector<cfloat> y{{0, 0}, {9, 9}, {1, -2}, {9, 9}, {0, 0}, {9, 9}};
  reconstruct_vector(y, known, ReconstructionMethod::Linear);
  EXPECT_NEAR(y[1].real(), 0.5, kFloatSlack);
  EXPECT_NEAR(y[3].real(), 0.5, kFloatSlack);
  EXPECT_NEAR(y[5].real(), -0.5, kFloatSlack);
}

// Both interpolators reproduce straight lines exactly, inside and (extrapolated linearly) outside the known
// span; with one known channel they give a constant.
TEST(Baselines, LinearAndCubicReproduceLinesAndConstants) {
  auto line = [](double c) { return std::complex<double>(1.0 + 0.5 * c, 2.0 - 0.3 * c); };
  for (const Pattern& pattern : plane_wave_patterns())
    for (auto method : {ReconstructionMethod::Linear, ReconstructionMethod::Cubic}) {
      std::vector<cfloat> truth;
      std::vector<cfloat> x = sampled(line, pattern.known, &truth);
      reconstruct_vector(x, pattern.known, method);
      for (std::size_t c = 0; c < x.size(); ++c)
        EXPECT_LE(std::abs(x[c] - truth[c]), 16 * kFloatSlack)  // values up to ~9: scale the slack
            << pattern.name << " " << reconstruction_name(method) << " channel " << c;
    }
  std::vector<bool> one(kChannels, false);
  one[5] = true;
  for (auto method : {ReconstructionMethod::Linear, ReconstructionMethod::Cubic, ReconstructionMethod::Burg,
                      ReconstructionMethod::PlaneWave}) {  // plane_wave: a flat spectrum resolves to w = 0
    std::vector<cfloat> x(kChannels, cfloat(7, 7));
    x[5] = cfloat(1.5f, -2.5f);
    reconstruct_vector(x, one, method);
    for (const cfloat& v : x) EXPECT_EQ(v, cfloat(1.5f, -2.5f)) << reconstruction_name(method);
  }
}

std::vector<Pattern> mixed_patterns() {
  return {{"central 4", known_range(6, 9)},
          {"sparse every 5", every(5, kChannels)},
          {"random missing", all_but({0, 3, 4, 9, 15})},
          {"interior gap", all_but({7, 8})}};
}

TEST(Baselines, ZeroFillIsZeroAndKnownChannelsAreNeverTouched) {
  std::mt19937 rng(3);
  std::normal_distribution<float> g;
  for (const Pattern& pattern : mixed_patterns())
    for (auto method : kAllMethods) {
      std::vector<cfloat> original(kChannels);
      for (auto& v : original) v = cfloat(g(rng), g(rng));
      std::vector<cfloat> x = original;
      reconstruct_vector(x, pattern.known, method);
      for (std::size_t c = 0; c < x.size(); ++c) {
        if (pattern.known[c]) {
          EXPECT_EQ(std::memcmp(&x[c], &original[c], sizeof(cfloat)), 0) << pattern.name << " channel " << c;
        } else if (method == ReconstructionMethod::ZeroFill) {
          EXPECT_EQ(x[c], cfloat(0, 0));
        }
        EXPECT_TRUE(std::isfinite(x[c].real()) && std::isfinite(x[c].imag()));
      }
    }
  std::vector<cfloat> none(4, cfloat(1, 1));
  reconstruct_vector(none, std::vector<bool>(4, false), ReconstructionMethod::ZeroFill);
  for (const cfloat& v : none) EXPECT_EQ(v, cfloat(0, 0));
}

// Noise in every cell and a strong plane wave in every other range bin, so the gated methods have cells on
// both sides of the gate; TDM slots as paper-16ch (two halves). The vector kernel gets the cube's noise
// estimate, which reconstruct_channels uses.
TEST(Baselines, CubeEqualsThePerCellKernelForAnyThreadCount) {
  const std::size_t ranges = 9, dopplers = 7;
  std::mt19937 rng(11);
  std::normal_distribution<float> g;
  Array3<cfloat> source(kChannels, ranges, dopplers);
  for (std::size_t i = 0; i < source.size(); ++i) source.data()[i] = cfloat(g(rng), g(rng));
  for (std::size_t c = 0; c < kChannels; ++c)
    for (std::size_t r = 0; r < ranges; r += 2)
      for (std::size_t d = 0; d < dopplers; ++d)
        source(c, r, d) += to_cfloat(std::polar(10.0, 0.3 * static_cast<double>(c * (d + 1)) + (c >= 8 ? kPi : 0.0)));
  for (const Pattern& pattern : mixed_patterns())
    for (auto method : kAllMethods) {
      ReconstructionOptions one_thread, two_threads;
      one_thread.tdm_slot_of_channel = two_halves(kChannels);
      one_thread.tdm_slots = 2;
      two_threads = one_thread;
      one_thread.threads = 1;
      two_threads.threads = 2;
      ReconstructionOptions per_cell = one_thread;
      per_cell.noise_power = estimate_noise_power(source, pattern.known);
      Array3<cfloat> a = source, b = source;
      for (std::size_t c = 0; c < kChannels; ++c)  // missing channels must never be read
        if (!pattern.known[c])
          for (std::size_t i = 0; i < ranges * dopplers; ++i) a.plane(c)[i] = b.plane(c)[i] = cfloat(NAN, NAN);
      reconstruct_channels(a, pattern.known, method, one_thread);
      reconstruct_channels(b, pattern.known, method, two_threads);
      EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(cfloat)), 0) << pattern.name;
      for (std::size_t r = 0; r < ranges; ++r)
        for (std::size_t d = 0; d < dopplers; ++d) {
          std::vector<cfloat> v(kChannels);
          for (std::size_t c = 0; c < kChannels; ++c) v[c] = source(c, r, d);
          reconstruct_vector(v, pattern.known, method, per_cell);
          for (std::size_t c = 0; c < kChannels; ++c)
            ASSERT_EQ(std::memcmp(&v[c], &a(c, r, d), sizeof(cfloat)), 0)
                << pattern.name << " " << reconstruction_name(method) << " cell " << r << "," << d << " ch " << c;
        }
    }
}

// ---------------------------------------------------------------------------------------------------------
// Noise gate

// Q(K, x) = exp(-x) sum_{i<K} x^i / i!, summed directly (K <= 16 and x < 100 stay far from overflow).
double upper_gamma_q(int k, double x) {
  double term = 1.0, sum = 0.0;
  for (int i = 0; i < k; ++i) {
    sum += term;
    term *= x / (i + 1);
  }
  return std::exp(-x) * sum;
}

// Complex Gaussian noise of mean power sigma2 (real and imaginary parts N(0, sigma2 / 2)).
Array3<cfloat> noise_cube(std::size_t channels, std::size_t ranges, std::size_t dopplers, double sigma2,
                          unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, std::sqrt(sigma2 / 2));
  Array3<cfloat> cube(channels, ranges, dopplers);
  for (std::size_t i = 0; i < cube.size(); ++i) cube.data()[i] = to_cfloat({g(rng), g(rng)});
  return cube;
}

TEST(Baselines, NoiseGateThresholdSolvesTheGammaTail) {
  for (int k : {1, 2, 4, 8, 16})
    for (double pfa : {1e-2, 1e-6, 1e-9}) {
      const double g = noise_gate_threshold(k, pfa);
      EXPECT_NEAR(std::log(upper_gamma_q(k, g)), std::log(pfa), 1e-9) << "K " << k << ", false alarm " << pfa;
    }
  EXPECT_NEAR(noise_gate_threshold(1, 1e-6), -std::log(1e-6), 1e-9);  // Q(1, x) = exp(-x)
  // The figure baselines.h and docs quote for the default (K = 4, 1e-6): 21.4.
  EXPECT_NEAR(noise_gate_threshold(4, 1e-6), 21.4, 0.05);
  EXPECT_THROW(noise_gate_threshold(0, 1e-6), Error);
  EXPECT_THROW(noise_gate_threshold(4, 0.0), Error);
  EXPECT_THROW(noise_gate_threshold(4, 1.0), Error);
}

// The gate's premise: sum_k |n_k|^2 / sigma^2 of K noise samples is Gamma(K, 1), so noise-only cells pass at
// the false-alarm rate. 1e5 cells at 1e-2: the count is binomial, standard deviation 31 around 1000.
TEST(Baselines, NoiseOnlyCellsPassTheGateAtTheFalseAlarmRate) {
  const std::size_t cells = 100000;
  const double pfa = 1e-2;
  const auto known = known_range(6, 9);
  Array3<cfloat> cube = noise_cube(kChannels, 1, cells, 1.0, 21);
  ReconstructionOptions o;
  o.noise_power = 1.0;
  o.gate_false_alarm = pfa;
  o.plane_wave_max_waves = 1;
  reconstruct_channels(cube, known, ReconstructionMethod::PlaneWave, o);
  int passed = 0;
  for (std::size_t i = 0; i < cells; ++i) passed += cube(0, 0, i) != cfloat(0, 0);
  constexpr double kBinomialSigmas = 5;  // 5 standard deviations: a false failure is a 1-in-1e6 event
  EXPECT_NEAR(passed, pfa * cells, kBinomialSigmas * std::sqrt(pfa * (1 - pfa) * cells));
}

// median |x|^2 of exponential noise of mean sigma^2 is sigma^2 ln 2. The sample median of n draws has standard
// deviation 1 / (f(median) 2 sqrt(n)) = sigma^2 / sqrt(n), i.e. 1 / (ln 2 sqrt(n)) relative after dividing by
// ln 2. A fraction f of strong cells moves the median to the (0.5 / (1 - f)) noise quantile: the estimate becomes
// sigma^2 (-ln(1 - 0.5 / (1 - f))) / ln 2, in closed form.
TEST(Baselines, NoiseEstimateIsTheMedianPowerOverLn2) {
  const double sigma2 = 2.5;
  const std::size_t ranges = 64, dopplers = 64;
  Array3<cfloat> cube = noise_cube(kChannels, ranges, dopplers, sigma2, 5);
  const auto known = known_range(6, 9);
  const double n = 4.0 * ranges * dopplers;
  const double tolerance = 4.0 / (std::log(2.0) * std::sqrt(n));  // 4 standard deviations, relative
  EXPECT_NEAR(estimate_noise_power(cube, known) / sigma2, 1.0, tolerance);
  // Every 10th Doppler bin holds a target 40 dB above the noise in every channel.
  for (std::size_t c = 0; c < kChannels; ++c)
    for (std::size_t r = 0; r < ranges; ++r)
      for (std::size_t d = 0; d < dopplers; d += 10)
        cube(c, r, d) += to_cfloat(std::polar(100.0 * std::sqrt(sigma2), 0.1 * static_cast<double>(c)));
  const double f = std::ceil(dopplers / 10.0) / dopplers;  // 7 of 64 bins: f = 0.109
  const double expected = -std::log(1.0 - 0.5 / (1.0 - f)) / std::log(2.0);
  EXPECT_GT(expected, 1.15);  // the contamination is visible (f ~ 0.1 gives +17 %) ...
  EXPECT_NEAR(estimate_noise_power(cube, known) / sigma2, expected, 1.2 * tolerance);  // ... and predicted
  EXPECT_THROW(estimate_noise_power(cube, std::vector<bool>(kChannels, false)), Error);
  EXPECT_THROW(estimate_noise_power(cube, std::vector<bool>(3, true)), Error);
}

std::vector<Pattern> task_patterns() {
  return {{"superres, central 4 of 16", known_range(6, 9)},
          {"sparse 0, 5, 10, 15", every(5, kChannels)},
          {"missing 0, 3, 4, 9, 15", all_but({0, 3, 4, 9, 15})}};
}

// Noise only: with the default gate (false alarm 1e-6 per cell, 2048 cells) every cell of the gated methods is
// zero-filled; the expected count of cells passing is 0.002. A target 20 dB above the noise in one cell passes.
TEST(Baselines, GatedBaselinesGiveZerosOnNoiseOnly) {
  const std::size_t ranges = 64, dopplers = 32;
  const Array3<cfloat> noise = noise_cube(kChannels, ranges, dopplers, 1.0, 9);
  for (const Pattern& pattern : task_patterns())
    for (auto method : {ReconstructionMethod::Burg, ReconstructionMethod::PlaneWave}) {
      Array3<cfloat> cube = noise;
      ReconstructionOptions o;
      o.tdm_slot_of_channel = two_halves(kChannels);
      o.tdm_slots = 2;
      reconstruct_channels(cube, pattern.known, method, o);
      std::size_t nonzero = 0;
      for (std::size_t c = 0; c < kChannels; ++c)
        if (!pattern.known[c])
          for (std::size_t i = 0; i < ranges * dopplers; ++i) nonzero += cube.plane(c)[i] != cfloat(0, 0);
      EXPECT_EQ(nonzero, 0u) << pattern.name << " " << reconstruction_name(method);
      // The gate is what zeroes them: without it the same cells are filled.
      Array3<cfloat> ungated = noise;
      o.noise_gate = false;
      reconstruct_channels(ungated, pattern.known, method, o);
      nonzero = 0;
      for (std::size_t c = 0; c < kChannels; ++c)
        if (!pattern.known[c])
          for (std::size_t i = 0; i < ranges * dopplers; ++i) nonzero += ungated.plane(c)[i] != cfloat(0, 0);
      EXPECT_GT(nonzero, 0u) << pattern.name << " " << reconstruction_name(method);
      // A plane wave 20 dB above the noise in cell (5, 7) passes and is filled.
      Array3<cfloat> target = noise;
      for (std::size_t c = 0; c < kChannels; ++c)
        target(c, 5, 7) += to_cfloat(std::polar(10.0, 0.4 * static_cast<double>(c)));
      o.noise_gate = true;
      reconstruct_channels(target, pattern.known, method, o);
      for (std::size_t c = 0; c < kChannels; ++c)
        if (!pattern.known[c]) {
          EXPECT_GT(std::abs(target(c, 5, 7)), 1.0) << pattern.name << " channel " << c;
        }
    }
}

// ---------------------------------------------------------------------------------------------------------
// Plane-wave fit

struct TdmCase {
  const char* name;
  std::vector<bool> known;
  std::vector<int> slots;  // empty: no TDM structure
  int n_tx = 1;
  std::vector<int> hypotheses;  // residual alias phases h to test
};

std::vector<TdmCase> tdm_cases() {
  std::vector<TdmCase> cases;
  for (const Pattern& p : plane_wave_patterns()) cases.push_back({p.name, p.known, {}, 1, {0}});
  // paper-16ch: Tx 0 feeds ULA channels 0..7, Tx 1 channels 8..15; an odd Doppler alias leaves a pi step.
  cases.push_back({"16 ch, 2 slots, central 4", known_range(6, 9), two_halves(kChannels), 2, {0, 1}});
  cases.push_back({"16 ch, 2 slots, missing 0, 7, 8, 15", all_but({0, 7, 8, 15}), two_halves(kChannels), 2, {0, 1}});
  // awr1843-usrr: the azimuth ULA is Tx 0 (slot 0) and Tx 2 (slot 2) of 3 TDM slots, 4 Rx each.
  const std::vector<int> awr{0, 0, 0, 0, 2, 2, 2, 2};
  std::vector<bool> central(8, false);
  for (int c = 2; c <= 5; ++c) central[static_cast<std::size_t>(c)] = true;
  cases.push_back({"8 ch, 3 slots (0 and 2), central 4", central, awr, 3, {0, 1, 2}});
  return cases;
}

// Truth on channel c: exp(j (k c + phi)) exp(j 2 pi h s_c / N_tx).
std::complex<double> tdm_wave(const TdmCase& t, int h, double k, double phi, double c) {
  const double step = t.slots.empty() ? 0.0 : 2 * kPi * h * t.slots[static_cast<std::size_t>(c)] / t.n_tx;
  return std::polar(1.0, k * c + phi + step);
}

ReconstructionOptions tdm_options(const TdmCase& t) {
  ReconstructionOptions o;
  o.tdm_slot_of_channel = t.slots;
  o.tdm_slots = t.n_tx;
  return o;
}

// Rounding bound of the LS fit: each known sample carries up to 0.71 eps of rounding; the LS amplitude (at the
// centre c0 of the known channels) averages it (<= 0.71 eps) and the LS frequency moves by
// <= 0.71 eps sum|u| / sum u^2 (u = c - c0), which grows linearly with the distance u_c of the filled channel.
double ls_rounding_bound(const std::vector<bool>& known, int c) {
  double c0 = 0, count = 0, sum_abs = 0, sum_sq = 0;
  for (std::size_t i = 0; i < known.size(); ++i)
    if (known[i]) c0 += static_cast<double>(i), ++count;
  c0 /= count;
  for (std::size_t i = 0; i < known.size(); ++i)
    if (known[i]) {
      const double u = static_cast<double>(i) - c0;
      sum_abs += std::abs(u);
      sum_sq += u * u;
    }
  return kFloatEps * (1 + std::abs(c - c0) * (sum_sq > 0 ? sum_abs / sum_sq : 0.0)) + kFloatSlack;
}

TEST(Baselines, PlaneWaveIsExactOnANoiseFreePlaneWaveWithAnyTdmAlias) {
  for (const TdmCase& t : tdm_cases())
    for (int h : t.hypotheses)
      for (double k : {-3.0, -1.3, 0.0, 0.4, 2.2, 3.1}) {
        const double phi = 0.3;
        std::vector<cfloat> truth;
        auto wave = [&](double c) { return tdm_wave(t, h, k, phi, c); };
        std::vector<cfloat> x = sampled(wave, t.known, &truth);
        const ReconstructionOptions o = tdm_options(t);
        const PlaneWaveFit fit = plane_wave_fit(x, t.known, o);
        ASSERT_FALSE(fit.gated);
        EXPECT_EQ(fit.tdm_hypothesis, h) << t.name << ", k = " << k;
        ASSERT_EQ(fit.frequency_rad.size(), 1u) << t.name;
        reconstruct_vector(x, t.known, ReconstructionMethod::PlaneWave, o);
        for (int c = 0; c < static_cast<int>(x.size()); ++c)
          EXPECT_LE(std::abs(x[static_cast<std::size_t>(c)] - truth[static_cast<std::size_t>(c)]),
                    ls_rounding_bound(t.known, c))
              << t.name << ", h = " << h << ", k = " << k << ", channel " << c;
      }
}

// At a stated SNR the LS fit is the ML estimate and reaches the Cramer-Rao bound: with u = c - c0 centred, the
// amplitude and frequency errors are uncorrelated, var(A) = sigma^2 / K and var(w) = sigma^2 / (2 |A|^2 sum u^2),
// so the error of the fill at channel c has mean power sigma^2 (1 / K + u_c^2 / (2 sum u^2)). Checked per
// missing channel over 400 noise draws at 30 dB (the second-order terms are then ~ (u sigma_w)^2 < 1 %).
TEST(Baselines, PlaneWaveAtThirtyDbReachesTheCramerRaoBoundWithTheTdmStep) {
  const double snr = 1000.0, sigma2 = 1.0 / snr;
  const int trials = 400;
  // Mean of 400 errors whose power is a chi-square with 1 or 2 degrees of freedom: relative standard deviation
  // at most sqrt(2 / 400) = 7 %; 0.3 is over 4 of those.
  constexpr double kCrbRatioTolerance = 0.3;
  for (const TdmCase& t : tdm_cases()) {
    if (t.slots.empty()) continue;
    const int h = t.hypotheses.back();
    const int n = static_cast<int>(t.known.size());
    double c0 = 0, count = 0, sum_sq = 0;
    for (int c = 0; c < n; ++c)
      if (t.known[static_cast<std::size_t>(c)]) c0 += c, ++count;
    c0 /= count;
    for (int c = 0; c < n; ++c)
      if (t.known[static_cast<std::size_t>(c)]) sum_sq += (c - c0) * (c - c0);
    std::vector<double> mse(static_cast<std::size_t>(n), 0.0);
    std::mt19937 rng(17);
    std::normal_distribution<double> g(0.0, std::sqrt(sigma2 / 2));
    std::uniform_real_distribution<double> uniform(-kPi, kPi);
    int right_hypothesis = 0;
    for (int trial = 0; trial < trials; ++trial) {
      const double k = uniform(rng) * 0.9, phi = uniform(rng);
      std::vector<cfloat> truth;
      auto wave = [&](double c) { return tdm_wave(t, h, k, phi, c); };
      std::vector<cfloat> x = sampled(wave, t.known, &truth);
      for (int c = 0; c < n; ++c)
        if (t.known[static_cast<std::size_t>(c)]) x[static_cast<std::size_t>(c)] += to_cfloat({g(rng), g(rng)});
      ReconstructionOptions o = tdm_options(t);
      o.noise_power = sigma2;
      o.plane_wave_max_waves = 1;  // the bound is that of the one-wave model
      right_hypothesis += plane_wave_fit(x, t.known, o).tdm_hypothesis == h;
      reconstruct_vector(x, t.known, ReconstructionMethod::PlaneWave, o);
      for (int c = 0; c < n; ++c)
        mse[static_cast<std::size_t>(c)] +=
            std::norm(x[static_cast<std::size_t>(c)] - truth[static_cast<std::size_t>(c)]) / trials;
    }
    EXPECT_EQ(right_hypothesis, trials) << t.name;
    for (int c = 0; c < n; ++c) {
      if (t.known[static_cast<std::size_t>(c)]) continue;
      const double crb = sigma2 * (1.0 / count + (c - c0) * (c - c0) / (2 * sum_sq));
      EXPECT_NEAR(mse[static_cast<std::size_t>(c)] / crb, 1.0, kCrbRatioTolerance) << t.name << ", channel " << c;
    }
  }
}

// Two noise-free plane waves a few lobes apart on 12 known channels, both edges missing: the alternating fit
// converges to the exact pair. Its rounding error is that of the one-wave fit, scaled by the summed amplitude
// and by the conditioning 1 / sqrt(1 - |g|^2 / K^2) of the joint amplitude system (g = inner product of the two
// waves on the known channels).
TEST(Baselines, PlaneWaveFitsTwoWavesWhenAsked) {
  const auto known = all_but({0, 1, 14, 15});
  const double k1 = 0.7, k2 = -1.4, amp2 = 0.6;
  auto waves = [&](double c) { return std::polar(1.0, k1 * c + 0.2) + std::polar(amp2, k2 * c - 1.0); };
  std::vector<cfloat> truth;
  std::vector<cfloat> x = sampled(waves, known, &truth);
  ReconstructionOptions o;
  o.noise_power = 0.0;  // noise-free: any energy the second wave explains counts (the gate passes every cell)
  const PlaneWaveFit fit = plane_wave_fit(x, known, o);
  ASSERT_EQ(fit.frequency_rad.size(), 2u);
  std::complex<double> g(0, 0);
  double count = 0;
  for (std::size_t c = 0; c < known.size(); ++c)
    if (known[c]) g += std::polar(1.0, (k2 - k1) * static_cast<double>(c)), ++count;
  const double conditioning = 1.0 / std::sqrt(1.0 - std::norm(g) / (count * count));
  reconstruct_vector(x, known, ReconstructionMethod::PlaneWave, o);
  for (int c = 0; c < kChannels; ++c) {
    const double tolerance = ls_rounding_bound(known, c) * (1 + amp2) * conditioning;
    EXPECT_LE(std::abs(x[static_cast<std::size_t>(c)] - truth[static_cast<std::size_t>(c)]), tolerance)
        << "channel " << c;
  }
  // One exact wave: the one-wave residual is rounding, so no second wave is tried.
  auto one = [&](double c) { return std::polar(1.0, k1 * c + 0.2); };
  EXPECT_EQ(plane_wave_fit(sampled(one, known), known, o).frequency_rad.size(), 1u);
  // Fewer than 6 known channels: one wave only, whatever the data.
  EXPECT_EQ(plane_wave_fit(sampled(waves, known_range(6, 10)), known_range(6, 10), o).frequency_rad.size(), 1u);
}

// The second-wave test at 20 dB on 12 known channels (edges and interior missing): with one wave, noise earns a
// second one with probability ~1e-3 (plane_wave_second_false_alarm), so at most a handful of 1000 draws; with
// two waves of equal power at least two main lobes apart (2 x 2 pi / 16), the second explains ~K |A|^2 =
// 12 x 100 sigma^2, far above the level sigma^2 ln(16 / 1e-3) = 9.7 sigma^2, and is kept in every draw.
TEST(Baselines, PlaneWaveKeepsASecondWaveOnlyWhenTheDataHoldsOne) {
  const auto known = all_but({0, 5, 9, 15});
  const double sigma2 = 0.01;
  std::mt19937 rng(31);
  std::normal_distribution<double> g(0.0, std::sqrt(sigma2 / 2));
  std::uniform_real_distribution<double> uniform(-kPi, kPi);
  ReconstructionOptions o;
  o.noise_power = sigma2;
  const int draws = 1000;
  constexpr int kMaxSpuriousSecondWaves = 5;  // expected ~1 at 1e-3; 5 is the Poisson 99.9 % point for mean 1
  int spurious = 0, found = 0;
  for (int draw = 0; draw < draws; ++draw) {
    const double k1 = uniform(rng), p1 = uniform(rng), p2 = uniform(rng);
    double k2 = uniform(rng);
    while (std::abs(std::remainder(k2 - k1, 2 * kPi)) < 2 * 2 * kPi / 16) k2 = uniform(rng);
    std::vector<cfloat> x1(kChannels), x2(kChannels);
    for (int c = 0; c < kChannels; ++c) {
      const std::complex<double> n(g(rng), g(rng));
      const std::complex<double> w1 = std::polar(1.0, k1 * c + p1), w2 = std::polar(1.0, k2 * c + p2);
      x1[static_cast<std::size_t>(c)] = to_cfloat(w1 + n);
      x2[static_cast<std::size_t>(c)] = to_cfloat(w1 + w2 + n);
    }
    spurious += plane_wave_fit(x1, known, o).frequency_rad.size() == 2;
    found += plane_wave_fit(x2, known, o).frequency_rad.size() == 2;
  }
  EXPECT_LE(spurious, kMaxSpuriousSecondWaves);
  EXPECT_EQ(found, draws);
  // Without sigma^2 there is no test level: one wave only.
  auto pair = [](double c) { return std::polar(1.0, 0.3 * c) + std::polar(1.0, -2.0 * c); };
  EXPECT_EQ(plane_wave_fit(sampled(pair, known), known).frequency_rad.size(), 1u);
}

// Burg with the TDM slots: the pi step of an odd alias is removed before the AR fit, so a stepped plane wave
// is again an exact AR(1) process (same bound as BurgFillsAPlaneWaveToRoundingPrecision). Without the slots
// the step breaks the AR model and the fill is far off.
TEST(Baselines, TdmAwareBurgFillsAPlaneWaveWithAPiStep) {
  TdmCase t{"16 ch, 2 slots, central 4", known_range(6, 9), two_halves(kChannels), 2, {1}};
  for (double k : {-2.0, 0.3, 1.1}) {
    std::vector<cfloat> truth;
    auto wave = [&](double c) { return tdm_wave(t, 1, k, 0.5, c); };
    std::vector<cfloat> x = sampled(wave, t.known, &truth), blind = x;
    reconstruct_vector(x, t.known, ReconstructionMethod::Burg, tdm_options(t));
    reconstruct_vector(blind, t.known, ReconstructionMethod::Burg);
    double blind_error = 0;
    for (int c = 0; c < kChannels; ++c) {
      const std::size_t u = static_cast<std::size_t>(c);
      EXPECT_LE(std::abs(x[u] - truth[u]), kFloatEps * (1 + prediction_steps(t.known, c)) + kFloatSlack)
          << "k = " << k << ", channel " << c;
      blind_error = std::max(blind_error, static_cast<double>(std::abs(blind[u] - truth[u])));
    }
    EXPECT_GT(blind_error, 0.5) << "k = " << k;  // the step matters: without the slots the fill is wrong
  }
}

// AR(p) process: white complex Gaussian noise through p first-order recursions with poles r e^{j theta}
// (radii 0.95, 0.9, 0.9: well inside the unit circle, sharp enough spectra that every true stage reduces the
// prediction error clearly), after a burn-in of 200 samples so the start-up transient has decayed (0.95^200).
std::vector<cfloat> ar_process(int p, std::mt19937& rng) {
  const std::complex<double> poles[] = {std::polar(0.95, 0.6), std::polar(0.9, -1.5), std::polar(0.9, 2.4)};
  std::normal_distribution<double> g(0.0, std::sqrt(0.5));
  const int burn_in = 200, total = burn_in + kChannels;
  std::vector<std::complex<double>> y(static_cast<std::size_t>(total));
  for (auto& v : y) v = {g(rng), g(rng)};
  for (int q = 0; q < p; ++q) {
    std::complex<double> prev(0, 0);
    for (auto& v : y) prev = v = v + poles[q] * prev;
  }
  std::vector<cfloat> x;
  for (int c = 0; c < kChannels; ++c) x.push_back(to_cfloat(y[static_cast<std::size_t>(burn_in + c)]));
  return x;
}

// The automatic order (AICc) on AR(p) processes, p = 1..3, on a run of 14 channels. AICc is not consistent: by
// chance a spurious stage lowers N ln rho by more than its penalty (~2 + 2(p+1)(p+2)/(N-p-2)) in some 10-15 %
// of draws, and a weak true stage can be missed; the check is that the true order is the choice in clearly more
// than half of 300 draws (binomial standard deviation 2.9 %, so 60 % is a real requirement) and the most
// frequent one. Exact data, where the early stop decides, is checked too: p plane waves in quadrature (exact
// AR(p) for Burg's lattice, see BurgFillsTwoPlaneWavesFromALongRun) give exactly p.
TEST(Baselines, BurgOrderCriterionPicksTheTrueOrder) {
  const auto known = known_range(1, 14);
  std::mt19937 rng(23);
  constexpr double kMinTrueOrderShare = 0.6;
  const int draws = 300;
  for (int p = 1; p <= 3; ++p) {
    std::vector<int> chosen(5, 0);
    for (int draw = 0; draw < draws; ++draw)
      ++chosen[static_cast<std::size_t>(burg_selected_order(ar_process(p, rng), known))];
    EXPECT_GE(chosen[static_cast<std::size_t>(p)], kMinTrueOrderShare * draws) << "AR(" << p << ")";
    for (int q = 0; q < 5; ++q)
      if (q != p) {
        EXPECT_LT(chosen[static_cast<std::size_t>(q)], chosen[static_cast<std::size_t>(p)])
            << "AR(" << p << ") vs " << q;
      }
  }
  const double centre = 7.5, d = 0.5 - (-1.2);
  const double psi = d * centre - kPi / 2;
  auto one = [&](double n) { return std::polar(1.0, 0.5 * n); };
  auto two = [&](double n) { return std::polar(1.0, 0.5 * n) + std::polar(0.6, -1.2 * n + psi); };
  EXPECT_EQ(burg_selected_order(sampled(one, known), known), 1);
  EXPECT_EQ(burg_selected_order(sampled(two, known), known), 2);
  // At superres size (N = 4) the order is at most N - 2 = 2, and a plane wave gets 1.
  EXPECT_EQ(burg_selected_order(sampled(one, known_range(6, 9)), known_range(6, 9)), 1);
  // Gated cell: order 0.
  ReconstructionOptions gated;
  gated.noise_power = 1.0;
  EXPECT_EQ(burg_selected_order(std::vector<cfloat>(kChannels, cfloat(0.1f, 0)), known, gated), 0);
}

TEST(Baselines, ExtrapolationFlags) {
  const auto superres = known_range(6, 9);          // central 4 of 16
  const auto sparse = every(5, kChannels);          // 0, 5, 10, 15
  const auto sparse_inner = every(4, kChannels);    // 0, 4, 8, 12: 13..15 lie beyond the last known channel
  const auto missing_inner = all_but({3, 7, 8});    // interior gaps only
  const auto missing_edge = all_but({0, 9});        // a missing edge channel
  for (auto m : kAllMethods) {
    const bool fills = m != ReconstructionMethod::ZeroFill;
    EXPECT_EQ(reconstruction_extrapolates(m, superres), fills) << reconstruction_name(m);
    EXPECT_FALSE(reconstruction_extrapolates(m, sparse)) << reconstruction_name(m);
    EXPECT_EQ(reconstruction_extrapolates(m, sparse_inner), fills) << reconstruction_name(m);
    EXPECT_FALSE(reconstruction_extrapolates(m, missing_inner)) << reconstruction_name(m);
    EXPECT_EQ(reconstruction_extrapolates(m, missing_edge), fills) << reconstruction_name(m);
    EXPECT_FALSE(reconstruction_extrapolates(m, std::vector<bool>(kChannels, true)));
    EXPECT_FALSE(reconstruction_extrapolates(m, std::vector<bool>(kChannels, false)));
    EXPECT_EQ(is_interpolating_baseline(m), m == ReconstructionMethod::Linear || m == ReconstructionMethod::Cubic);
  }
  // The flag says what the fill does: beyond the known span linear and cubic write non-zero values.
  for (auto m : {ReconstructionMethod::Linear, ReconstructionMethod::Cubic}) {
    std::vector<cfloat> x(kChannels, cfloat(1, 0));
    reconstruct_vector(x, superres, m);
    EXPECT_NE(x[0], cfloat(0, 0));
  }
}

TEST(Baselines, TdmSlotsComeFromTheRadarConfig) {
  ReconstructionOptions o;
  set_tdm_slots(o, load_radar_config(test::preset("paper-16ch")));  // 2 Tx x 8 Rx in one line
  EXPECT_EQ(o.tdm_slots, 2);
  EXPECT_EQ(o.tdm_slot_of_channel, two_halves(16));
  set_tdm_slots(o, load_radar_config(test::preset("awr1843-usrr")));  // ULA = Tx 0 and Tx 2 of 3, 4 Rx each
  EXPECT_EQ(o.tdm_slots, 3);
  EXPECT_EQ(o.tdm_slot_of_channel, (std::vector<int>{0, 0, 0, 0, 2, 2, 2, 2}));
}

TEST(Baselines, BadInputThrows) {
  Array3<cfloat> cube(kChannels, 2, 3, cfloat(1, 0));
  const auto known = known_range(6, 9);
  EXPECT_THROW(reconstruct_channels(cube, std::vector<bool>(15, true), ReconstructionMethod::Linear), Error);
  EXPECT_THROW(reconstruct_channels(cube, std::vector<bool>(kChannels, false), ReconstructionMethod::Cubic), Error);
  EXPECT_THROW(reconstruct_channels(cube, std::vector<bool>(kChannels, false), ReconstructionMethod::Burg), Error);
  ReconstructionOptions bad_order;
  bad_order.burg_order = -1;
  EXPECT_THROW(reconstruct_channels(cube, known, ReconstructionMethod::Burg, bad_order), Error);
  ReconstructionOptions bad_ratio;
  bad_ratio.burg_min_error_ratio = 1.0;
  EXPECT_THROW(reconstruct_channels(cube, known, ReconstructionMethod::Burg, bad_ratio), Error);
  // NaN in a known channel: error, and the cube is left unchanged.
  cube(7, 1, 2) = cfloat(std::numeric_limits<float>::quiet_NaN(), 0);
  const Array3<cfloat> before = cube;
  EXPECT_THROW(reconstruct_channels(cube, known, ReconstructionMethod::Burg), Error);
  EXPECT_EQ(std::memcmp(before.data(), cube.data(), cube.size() * sizeof(cfloat)), 0);
  // NaN in a missing channel is fine: it is overwritten.
  cube(7, 1, 2) = cfloat(1, 0);
  cube(0, 1, 2) = cfloat(std::numeric_limits<float>::infinity(), 0);
  EXPECT_NO_THROW(reconstruct_channels(cube, known, ReconstructionMethod::Linear));
  EXPECT_EQ(cube(0, 1, 2), cfloat(1, 0));
  std::vector<cfloat> x(4, cfloat(1, 0));
  EXPECT_THROW(reconstruct_vector(x, std::vector<bool>(5, true), ReconstructionMethod::ZeroFill), Error);
  std::vector<cfloat> empty;
  EXPECT_THROW(reconstruct_vector(empty, {}, ReconstructionMethod::ZeroFill), Error);
  // Option checks of the gate, the plane-wave fit and the TDM slots.
  auto throws = [&](auto edit, ReconstructionMethod method) {
    ReconstructionOptions o;
    edit(o);
    Array3<cfloat> c(kChannels, 2, 3, cfloat(1, 0));
    EXPECT_THROW(reconstruct_channels(c, known, method, o), Error);
  };
  throws([](ReconstructionOptions& o) { o.burg_max_order = 0; }, ReconstructionMethod::Burg);
  throws([](ReconstructionOptions& o) { o.gate_false_alarm = 0.0; }, ReconstructionMethod::Burg);
  throws([](ReconstructionOptions& o) { o.noise_power = std::numeric_limits<double>::infinity(); },
         ReconstructionMethod::PlaneWave);
  throws([](ReconstructionOptions& o) { o.plane_wave_max_waves = 3; }, ReconstructionMethod::PlaneWave);
  throws([](ReconstructionOptions& o) { o.plane_wave_min_error_ratio = -1; }, ReconstructionMethod::PlaneWave);
  throws([](ReconstructionOptions& o) { o.tdm_slots = 0; }, ReconstructionMethod::PlaneWave);
  throws([](ReconstructionOptions& o) { o.tdm_slots = 2; }, ReconstructionMethod::PlaneWave);  // no slot list
  throws([](ReconstructionOptions& o) { o.tdm_slot_of_channel.assign(15, 0); }, ReconstructionMethod::PlaneWave);
  throws(
      [](ReconstructionOptions& o) {
        o.tdm_slot_of_channel.assign(kChannels, 0);
        o.tdm_slot_of_channel[3] = 2;  // outside 0..tdm_slots-1 = 0..1
        o.tdm_slots = 2;
      },
      ReconstructionMethod::Burg);
}

}  // namespace
}  // namespace r2s2
