#include "r2s2/core/constants.h"
#include "r2s2/core/detection.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>

#include <nlohmann/json.hpp>

#include "r2s2/core/error.h"
#include "r2s2/core/range_doppler.h"
#include "test_util.h"

namespace r2s2 {
namespace {

// Per-sample noise power of the scene: the weakest target sits 14 dB above the noise per channel, so its
// azimuth and SNR are well measured, and the off-grid target's Hann sidelobes (-31 dB) stay below the noise.
constexpr double kNoisePower = 5.0;
// Beam-scan azimuth (the single-target maximum-likelihood estimate) on the weakest target (14 dB per channel,
// 16 elements): Cramer-Rao std of sin(az) is sqrt(6 / (SNR N (N^2 - 1))) / pi = 0.0025, i.e. 0.14 deg; the
// 4001-point scan adds < 0.02 deg. 0.6 deg is about 4 sigma.
constexpr double kAzimuthToleranceDeg = 0.6;
// Cell power of the weakest target fluctuates ~0.3 dB (1 sigma) from signal-noise cross terms over 16
// channels; the noise estimate adds < 0.1 dB. 1 dB is ~3 sigma.
constexpr double kSnrToleranceDb = 1.0;
constexpr int kScanPoints = 4001;  // uniform in sin(az) over [-1, 1]

// Test estimator: scans the conventional beam over the azimuth ULA and returns its peak. The array phase is
// exp(-j 2 pi x sin(az) / lambda) (docs/conventions.md), so the matched weight is its conjugate.
AngleEstimator beam_scan_estimator(const RadarConfig& cfg) {
  const UniformLine ula = cfg.azimuth_ula();
  const double lambda = cfg.wavelength_m();
  return [ula, lambda](const std::vector<cfloat>& cell) {
    double best = -1.0, best_sin = 0.0;
    for (int i = 0; i < kScanPoints; ++i) {
      const double u = -1.0 + 2.0 * i / (kScanPoints - 1);
      std::complex<double> acc(0.0, 0.0);
      for (std::size_t e = 0; e < ula.channels.size(); ++e)
        acc += std::complex<double>(cell[ula.channels[e]]) *
               std::polar(1.0, 2.0 * kPi * static_cast<double>(e) * ula.spacing_m * u / lambda);
      if (std::norm(acc) > best) best = std::norm(acc), best_sin = u;
    }
    return std::vector<double>{std::asin(best_sin)};
  };
}

struct Truth {
  double range_bin, doppler_offset, azimuth_deg, amplitude;
};

struct Scene {
  RadarConfig cfg;
  std::vector<Truth> truth;
  RangeDopplerCube rd;
};

const Scene& scene() {
  static const Scene s = [] {
    Scene out;
    out.cfg = load_radar_config(test::preset("paper-16ch"));
    // Range bins apart by more than the CFAR window, so no target trains another's threshold.
    out.truth = {{20.0, 5.0, 20.0, 1.0}, {60.3, -8.0, -30.0, 0.5}, {95.0, 0.0, 5.0, 0.3}};
    AdcCube adc = test::empty_cube(out.cfg);
    for (const Truth& t : out.truth) {
      test::PointTarget p;
      p.range_m = t.range_bin * out.cfg.range_resolution_m();
      p.velocity_mps = t.doppler_offset * out.cfg.velocity_resolution_mps();
      p.azimuth_rad = t.azimuth_deg * kPi / 180.0;
      p.amplitude = t.amplitude;
      test::add_point_target(adc, out.cfg, p);
    }
    test::add_noise(adc, out.cfg, kNoisePower, 17);
    out.rd = RangeDopplerProcessor(out.cfg).process(adc);
    return out;
  }();
  return s;
}

DetectionOptions scene_options() {
  DetectionOptions o;
  o.cfar.pfa = 1e-6;  // 6144 cells: 0.006 false alarms expected
  return o;
}

// |sum w_n e^{-j 2 pi delta n / S}| / sum w_n for the unit-mean periodic Hann window: the scalloping gain of
// a tone delta bins off the bin centre.
double hann_gain(int S, double delta) {
  std::complex<double> acc(0.0, 0.0);
  double sum = 0.0;
  for (int n = 0; n < S; ++n) {
    const double w = 1.0 - std::cos(2.0 * kPi * n / S);
    acc += w * std::polar(1.0, -2.0 * kPi * delta * n / S);
    sum += w;
  }
  return std::abs(acc) / sum;
}

TEST(Detection, FindsPointTargetsAtTheirBinsWithRangeVelocityAndAzimuth) {
  const Scene& s = scene();
  const RadarConfig& cfg = s.cfg;
  const std::vector<Detection> dets = detect_targets(s.rd, cfg, beam_scan_estimator(cfg), scene_options());
  ASSERT_EQ(dets.size(), s.truth.size()) << detections_to_json(dets);
  const int S = cfg.waveform.samples_per_chirp, M = cfg.waveform.chirp_loops_per_frame;
  for (const Truth& t : s.truth) {
    const int rb = static_cast<int>(std::lround(t.range_bin)), db = M / 2 + static_cast<int>(t.doppler_offset);
    const Detection* d = nullptr;
    for (const Detection& c : dets)
      if (c.range_bin == rb && c.doppler_bin == db) d = &c;
    ASSERT_NE(d, nullptr) << "no detection at range bin " << rb << ", Doppler bin " << db;
    const double true_range = t.range_bin * cfg.range_resolution_m();
    const double true_velocity = t.doppler_offset * cfg.velocity_resolution_mps();
    EXPECT_DOUBLE_EQ(d->range_m, cfg.range_of_bin(rb));
    EXPECT_LE(std::abs(d->range_m - true_range), 0.5 * cfg.range_resolution_m());
    EXPECT_NEAR(d->velocity_mps, true_velocity, 1e-9);  // on a Doppler bin centre by construction
    EXPECT_NEAR(d->azimuth_deg, t.azimuth_deg, kAzimuthToleranceDeg);
    const double az = d->azimuth_deg * kPi / 180.0;
    EXPECT_NEAR(d->x_m, d->range_m * std::sin(az), 1e-9);
    EXPECT_NEAR(d->y_m, d->range_m * std::cos(az), 1e-9);
    // Real sampling keeps A/2 of the tone: |rd| = A/2 S M g per channel; noise per cell is
    // sigma^2 S M (mean w^2)^2 with mean w^2 = 1.5 for both Hann windows. The cell holds signal plus noise.
    const double g = hann_gain(S, t.range_bin - rb);
    const double ratio = 1.0 + t.amplitude * t.amplitude * S * M * g * g / (4.0 * kNoisePower * 2.25);
    EXPECT_NEAR(d->snr_db, 10.0 * std::log10(ratio), kSnrToleranceDb) << "target at bin " << t.range_bin;
    EXPECT_GT(d->power_db, d->snr_db);  // noise power per cell is far above 1 in cube units
    std::printf("[ measure  ] target at bin %.1f: azimuth error %.3f deg, SNR %.2f dB (closed form %.2f dB)\n",
                t.range_bin, d->azimuth_deg - t.azimuth_deg, d->snr_db, 10.0 * std::log10(ratio));
  }
}

TEST(Detection, PeakGroupingLeavesOneDetectionPerTarget) {
  const Scene& s = scene();
  DetectionOptions o = scene_options();
  const AngleEstimator est = beam_scan_estimator(s.cfg);
  const std::vector<Detection> grouped = detect_targets(s.rd, s.cfg, est, o);
  o.group_peaks = false;
  const std::vector<Detection> all = detect_targets(s.rd, s.cfg, est, o);
  // The strong target's +-1-bin main-lobe neighbours (-6 dB) clear the threshold too.
  EXPECT_GT(all.size(), grouped.size());
  for (const Detection& g : grouped) {
    bool found = false;
    for (const Detection& a : all) found |= a.range_bin == g.range_bin && a.doppler_bin == g.doppler_bin;
    EXPECT_TRUE(found);
  }
  EXPECT_EQ(grouped.size(), s.truth.size());
}

TEST(Detection, ResultsDoNotDependOnThreadCount) {
  const Scene& s = scene();
  DetectionOptions o = scene_options();
  o.group_peaks = false;
  o.cfar.kind = CfarKind::OrderedStatistic;
  o.threads = 1;
  const std::string one = detections_to_json(detect_targets(s.rd, s.cfg, beam_scan_estimator(s.cfg), o));
  o.threads = 3;
  const std::string three = detections_to_json(detect_targets(s.rd, s.cfg, beam_scan_estimator(s.cfg), o));
  EXPECT_EQ(one, three);
}

TEST(Detection, SeveralAzimuthsPerCellAndJsonFields) {
  const Scene& s = scene();
  DetectionOptions o = scene_options();
  o.max_targets_per_cell = 2;
  const std::vector<double> azimuths = {0.1, -0.2, 0.3};
  const std::vector<Detection> dets =
      detect_targets(s.rd, s.cfg, [&](const std::vector<cfloat>&) { return azimuths; }, o);
  ASSERT_EQ(dets.size(), 2 * s.truth.size());
  for (std::size_t i = 0; i < dets.size(); i += 2) {
    EXPECT_EQ(dets[i].range_bin, dets[i + 1].range_bin);
    EXPECT_EQ(dets[i].doppler_bin, dets[i + 1].doppler_bin);
    EXPECT_NEAR(dets[i].azimuth_deg, 0.1 * 180.0 / kPi, 1e-12);
    EXPECT_NEAR(dets[i + 1].x_m, dets[i + 1].range_m * std::sin(-0.2), 1e-12);
  }
  const nlohmann::json j = nlohmann::json::parse(detections_to_json(dets));
  ASSERT_TRUE(j.is_array());
  ASSERT_EQ(j.size(), dets.size());
  for (std::size_t i = 0; i < dets.size(); ++i) {
    EXPECT_EQ(j[i].size(), 10u);
    EXPECT_EQ(j[i]["range_bin"].get<int>(), dets[i].range_bin);
    EXPECT_EQ(j[i]["doppler_bin"].get<int>(), dets[i].doppler_bin);
    EXPECT_DOUBLE_EQ(j[i]["range_m"].get<double>(), dets[i].range_m);
    EXPECT_DOUBLE_EQ(j[i]["azimuth_deg"].get<double>(), dets[i].azimuth_deg);
    EXPECT_DOUBLE_EQ(j[i]["x_m"].get<double>(), dets[i].x_m);
    EXPECT_DOUBLE_EQ(j[i]["y_m"].get<double>(), dets[i].y_m);
    EXPECT_DOUBLE_EQ(j[i]["velocity_mps"].get<double>(), dets[i].velocity_mps);
    EXPECT_EQ(j[i]["doppler_alias"].get<int>(), dets[i].doppler_alias);
    EXPECT_DOUBLE_EQ(j[i]["snr_db"].get<double>(), dets[i].snr_db);
    EXPECT_DOUBLE_EQ(j[i]["power_db"].get<double>(), dets[i].power_db);
  }
  // An estimator that finds nothing drops the cell.
  EXPECT_TRUE(detect_targets(s.rd, s.cfg, [](const std::vector<cfloat>&) { return std::vector<double>{}; }, o).empty());
  EXPECT_EQ(detections_to_json({}), "[]\n");
}

TEST(Detection, PeakMaskKeepsLocalMaximaOnly) {
  Array2<float> p(4, 6, 1.0f);
  Array2<std::uint8_t> det(4, 6, 0);
  // A two-cell plateau: only the earlier cell in raster order survives.
  p(1, 2) = p(1, 3) = 9.0f;
  det(1, 2) = det(1, 3) = 1;
  // A detected cell beside a brighter cell that CFAR missed: not a peak.
  p(3, 1) = 5.0f, p(2, 1) = 6.0f;
  det(3, 1) = 1;
  // Doppler wraps: bin 0 sees bin 5 as a neighbour.
  p(3, 0) = 7.0f, p(3, 5) = 8.0f;
  det(3, 0) = det(3, 5) = 1;
  const Array2<std::uint8_t> peaks = local_peak_mask(p, det);
  std::size_t kept = 0;
  for (std::size_t i = 0; i < peaks.size(); ++i) kept += peaks.data()[i];
  EXPECT_EQ(kept, 2u);
  EXPECT_EQ(peaks(1, 2), 1);
  EXPECT_EQ(peaks(3, 5), 1);
  EXPECT_THROW(local_peak_mask(p, Array2<std::uint8_t>(4, 5, 0)), Error);
}

TEST(Detection, RejectsBadInput) {
  const Scene& s = scene();
  const AngleEstimator est = beam_scan_estimator(s.cfg);
  EXPECT_THROW(detect_targets(RangeDopplerCube(16, 128, 47), s.cfg, est, scene_options()), Error);
  EXPECT_THROW(detect_targets(RangeDopplerCube(15, 128, 48), s.cfg, est, scene_options()), Error);
  EXPECT_THROW(detect_targets(s.rd, s.cfg, AngleEstimator(), scene_options()), Error);
  DetectionOptions o = scene_options();
  o.max_targets_per_cell = 0;
  EXPECT_THROW(detect_targets(s.rd, s.cfg, est, o), Error);
  const AngleEstimator nan_estimator = [](const std::vector<cfloat>&) {
    return std::vector<double>{std::numeric_limits<double>::quiet_NaN()};
  };
  EXPECT_THROW(detect_targets(s.rd, s.cfg, nan_estimator, scene_options()), Error);
  o = scene_options();
  o.cfar.pfa = 2.0;
  EXPECT_THROW(detect_targets(s.rd, s.cfg, est, o), Error);
  RangeDopplerCube bad = s.rd;
  bad(3, 10, 7) = cfloat(std::numeric_limits<float>::quiet_NaN(), 0.0f);
  EXPECT_THROW(detect_targets(bad, s.cfg, est, scene_options()), Error);
}

}  // namespace
}  // namespace r2s2
