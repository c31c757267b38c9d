#include "r2s2/core/baselines.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "r2s2/core/error.h"

namespace r2s2 {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kChannels = 16;
constexpr double kFloatEps = std::numeric_limits<float>::epsilon();
// Values handed to the kernels are float: rounding a unit-modulus sample to cfloat moves it by up to
// sqrt(2) * eps / 2 ~ 0.71 eps, so closed-form comparisons of O(1) signals allow 4 eps on top of the bound.
constexpr double kFloatSlack = 4 * kFloatEps;

using Signal = std::complex<double> (*)(double);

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
  for (auto m : {ReconstructionMethod::ZeroFill, ReconstructionMethod::Linear, ReconstructionMethod::Cubic,
                 ReconstructionMethod::Burg})
    EXPECT_EQ(parse_reconstruction(reconstruction_name(m)), m);
  EXPECT_EQ(reconstruction_name(ReconstructionMethod::ZeroFill), "zero_fill");
  EXPECT_THROW(parse_reconstruction("bicubic"), Error);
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
  EXPECT_EQ(burg_model_order(known_range(6, 9)), 3);   // min(4, 4 - 1)
  EXPECT_EQ(burg_model_order(known_range(4, 11)), 4);  // min(4, 8 - 1)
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
  for (auto method : {ReconstructionMethod::Linear, ReconstructionMethod::Cubic, ReconstructionMethod::Burg}) {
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
    for (auto method : {ReconstructionMethod::ZeroFill, ReconstructionMethod::Linear, ReconstructionMethod::Cubic,
                        ReconstructionMethod::Burg}) {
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

TEST(Baselines, CubeEqualsThePerCellKernelForAnyThreadCount) {
  const std::size_t ranges = 9, dopplers = 7;
  std::mt19937 rng(11);
  std::normal_distribution<float> g;
  Array3<cfloat> source(kChannels, ranges, dopplers);
  for (std::size_t i = 0; i < source.size(); ++i) source.data()[i] = cfloat(g(rng), g(rng));
  for (const Pattern& pattern : mixed_patterns())
    for (auto method : {ReconstructionMethod::ZeroFill, ReconstructionMethod::Linear, ReconstructionMethod::Cubic,
                        ReconstructionMethod::Burg}) {
      ReconstructionOptions one_thread, two_threads;
      one_thread.threads = 1;
      two_threads.threads = 2;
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
          reconstruct_vector(v, pattern.known, method);
          for (std::size_t c = 0; c < kChannels; ++c)
            ASSERT_EQ(std::memcmp(&v[c], &a(c, r, d), sizeof(cfloat)), 0)
                << pattern.name << " " << reconstruction_name(method) << " cell " << r << "," << d << " ch " << c;
        }
    }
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
}

}  // namespace
}  // namespace r2s2
