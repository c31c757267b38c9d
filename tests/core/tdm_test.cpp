#include "r2s2/core/constants.h"
#include "r2s2/core/tdm.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "r2s2/core/beamform.h"
#include "r2s2/core/error.h"
#include "r2s2/core/pipeline.h"
#include "r2s2/core/point_targets.h"
#include "r2s2/core/range_doppler.h"
#include "r2s2/core/window.h"
#include "test_util.h"

namespace r2s2 {
namespace {

// Azimuth error allowed: a fixed part for the FFT estimator's interpolation bias on 256 bins (a few hundredths
// of a bin), plus kAzimuthSigmas noise standard deviations: the Cramer-Rao bound of a lambda/2 ULA,
// std(sin az) = sqrt(6 / (snr L (L^2 - 1))) / pi, divided by cos(az), times kTaperLoss for the Hann taper.
constexpr double kAzimuthBiasDeg = 0.3;
constexpr double kAzimuthSigmas = 4.0;
constexpr double kTaperLoss = 1.5;
// The pipeline test's tolerance (25 dB, |az| <= 30 deg): the bias part plus four CRB sigmas of the 8-element array.
constexpr double kAzimuthTolDeg = 1.0;
// Velocity error allowed, in Doppler bins: the peak cell is within half a bin of the true Doppler; the other
// half bin covers the range migration of the fastest targets (about 2 range bins over an AWR frame).
constexpr double kVelocityTolBins = 1.0;
// The strongest cell of a target is searched this many range bins around the closed-form beat bin (range
// migration and intra-chirp Doppler move it by up to ~2 bins).
constexpr int kSearchRangeBins = 3;

struct Cell {
  std::size_t r = 0, d = 0;
};

// Expected hypothesis for an alias of k Doppler spans: k mod N_tx.
int expected_hypothesis(int k, int n) { return ((k % n) + n) % n; }

// Per-channel cell amplitude gain of a beat tone of amplitude 1 (real sampling keeps half of it in the
// positive-frequency bin) and the per-cell noise power per unit sample noise power, for Hann windows.
double tone_gain(const RadarConfig& cfg) {
  const double sm = static_cast<double>(cfg.waveform.samples_per_chirp) * cfg.waveform.chirp_loops_per_frame;
  return cfg.waveform.sampling == Sampling::Real ? 0.5 * sm : sm;
}
double noise_gain(const RadarConfig& cfg) {
  auto sum_sq = [](const std::vector<float>& w) {
    double s = 0;
    for (float v : w) s += static_cast<double>(v) * v;
    return s;
  };
  return sum_sq(make_window(WindowSpec{WindowKind::Hann}, cfg.waveform.samples_per_chirp)) *
         sum_sq(make_window(WindowSpec{WindowKind::Hann}, cfg.waveform.chirp_loops_per_frame));
}

// Amplitude giving `snr_db` per channel in the target's range-Doppler cell, for unit sample noise power.
double amplitude_for_snr(const RadarConfig& cfg, double snr_db) {
  return std::sqrt(std::pow(10.0, snr_db / 10.0) * noise_gain(cfg)) / tone_gain(cfg);
}

double beat_range_bin(const RadarConfig& cfg, double range_m, double velocity_mps) {
  const double mid = 0.5 * cfg.waveform.chirp_loops_per_frame * cfg.loop_period_s();
  const double beat = 2 * cfg.waveform.chirp_slope_hz_per_s * (range_m + velocity_mps * mid) / kSpeedOfLight +
                      2 * velocity_mps / cfg.wavelength_m();
  return beat / (cfg.waveform.sample_rate_hz / cfg.waveform.samples_per_chirp);
}

Cell strongest_near(const RangeDopplerCube& rd, double range_bin) {
  Cell best;
  double bp = -1;
  const int r0 = std::max(0, static_cast<int>(std::lround(range_bin)) - kSearchRangeBins);
  const int r1 = std::min(static_cast<int>(rd.dim(1)) - 1, static_cast<int>(std::lround(range_bin)) + kSearchRangeBins);
  for (int r = r0; r <= r1; ++r)
    for (std::size_t d = 0; d < rd.dim(2); ++d) {
      double p = 0;
      for (std::size_t c = 0; c < rd.dim(0); ++c) p += std::norm(rd(c, static_cast<std::size_t>(r), d));
      if (p > bp) bp = p, best = {static_cast<std::size_t>(r), d};
    }
  return best;
}

double azimuth_tol_deg(const RadarConfig& cfg, double snr_db, double azimuth_rad) {
  const double L = static_cast<double>(cfg.azimuth_ula().channels.size()), snr = std::pow(10.0, snr_db / 10.0);
  const double std_sin = std::sqrt(6.0 / (snr * L * (L * L - 1))) / kPi;
  return kAzimuthBiasDeg + kAzimuthSigmas * kTaperLoss * std_sin / std::cos(azimuth_rad) / kDeg;
}

double cell_azimuth_deg(const RangeDopplerCube& rd, const RadarConfig& cfg, Cell c) {
  std::vector<cfloat> x(rd.dim(0));
  for (std::size_t ch = 0; ch < x.size(); ++ch) x[ch] = rd(ch, c.r, c.d);
  BeamformOptions bo;
  bo.azimuth_bins = 256;
  const std::vector<double> az = estimate_azimuths(x, cfg, BeamformerKind::Fft, bo, 1);
  return az.empty() ? std::nan("") : az[0] / kDeg;
}

// Five targets at one alias k, spread over range, azimuth and Doppler bin, at one per-channel cell SNR.
void check_aliases(const std::string& preset, double snr_db) {
  const RadarConfig cfg = load_radar_config(test::preset(preset));
  const int N = cfg.num_tx_in_order(), D = cfg.waveform.chirp_loops_per_frame;
  const double vres = cfg.velocity_resolution_mps(), vmax = cfg.max_velocity_mps(), rmax = cfg.max_range_m();
  const double azimuths_deg[] = {-45.0, -20.0, 0.0, 12.0, 38.0};
  const int doppler_offsets[] = {-D / 4, -3, 0, 5, D / 4 - 1};  // bins from zero velocity
  for (int k = -2; k <= 2; ++k) {
    std::vector<PointScatterer> targets;
    for (int i = 0; i < 5; ++i) {
      PointScatterer t;
      t.range_m = rmax * (0.15 + 0.16 * i);
      t.velocity_mps = doppler_offsets[i] * vres + 2.0 * vmax * k;
      t.azimuth_rad = azimuths_deg[i] * kDeg;
      t.amplitude = amplitude_for_snr(cfg, snr_db);
      t.phase_rad = 0.7 * i;
      targets.push_back(t);
    }
    PointTargetCubeOptions po;
    po.noise_power = 1.0;
    po.seed = 17 + static_cast<std::uint64_t>(k + 2);
    const AdcCube adc = point_target_cube(cfg, targets, po);
    TdmDisambiguationSummary tdm;
    const RangeDopplerCube rd = RangeDopplerProcessor(cfg).process(adc, &tdm);
    ASSERT_TRUE(tdm.applied) << preset;
    for (const PointScatterer& t : targets) {
      const Cell c = strongest_near(rd, beat_range_bin(cfg, t.range_m, t.velocity_mps));
      const std::string what = preset + " alias " + std::to_string(k) + " az " + std::to_string(t.azimuth_rad / kDeg) +
                               " deg, SNR " + std::to_string(snr_db) + " dB";
      const int h = tdm.hypothesis(c.r, c.d);
      EXPECT_EQ(h, expected_hypothesis(k, N)) << what;
      EXPECT_NEAR(cell_azimuth_deg(rd, cfg, c), t.azimuth_rad / kDeg, azimuth_tol_deg(cfg, snr_db, t.azimuth_rad)) << what;
      if (t.velocity_mps >= -N * vmax && t.velocity_mps < N * vmax) {
        EXPECT_NEAR(tdm_velocity_mps(cfg, static_cast<int>(c.d), h), t.velocity_mps, kVelocityTolBins * vres) << what;
      }
    }
  }
}

TEST(TdmDisambiguation, TwoTxAliasesGiveRightHypothesisAndAzimuth) {
  for (double snr : {10.0, 20.0, 30.0}) check_aliases("paper-16ch", snr);
}

TEST(TdmDisambiguation, ThreeTxAliasesGiveRightHypothesisAndAzimuth) {
  for (double snr : {15.0, 20.0, 30.0}) check_aliases("awr1843-usrr", snr);
}

// Without disambiguation an odd alias on 2 Tx leaves a pi step mid-array: the coherent peak drops. This is
// what the disambiguation repairs (and shows the test cubes do carry the step).
TEST(TdmDisambiguation, OddAliasBreaksTheArrayWithoutIt) {
  const RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  PointScatterer t;
  t.range_m = 0.4 * cfg.max_range_m();
  t.velocity_mps = 3 * cfg.velocity_resolution_mps() + 2 * cfg.max_velocity_mps();
  t.azimuth_rad = 10 * kDeg;
  const AdcCube adc = point_target_cube(cfg, {t});
  RangeDopplerOptions off;
  off.disambiguate_tdm = false;
  const RangeDopplerCube a = RangeDopplerProcessor(cfg, off).process(adc);
  const RangeDopplerCube b = RangeDopplerProcessor(cfg).process(adc);
  const Cell c = strongest_near(b, beat_range_bin(cfg, t.range_m, t.velocity_mps));
  auto peak = [&](const RangeDopplerCube& rd) {
    std::vector<cfloat> x(rd.dim(0));
    const UniformLine ula = cfg.azimuth_ula();
    double best = 0;
    for (int k = 0; k < 256; ++k) {  // untapered beam power over sin(az) in [-1, 1)
      const double u = -1.0 + 2.0 * k / 256;
      cdouble s(0, 0);
      for (std::size_t n = 0; n < ula.channels.size(); ++n)
        s += cdouble(rd(static_cast<std::size_t>(ula.channels[n]), c.r, c.d)) * std::polar(1.0, kPi * u * static_cast<double>(n));
      best = std::max(best, std::norm(s));
    }
    return best;
  };
  // A pi step between the two 8-element halves: a beam tilted by psi per element reads
  // 2 sin^2(4 psi) / sin(psi / 2) of the coherent 16, at best (psi = 0.3 rad) 0.73, so 0.53 of the coherent
  // power. Require a factor 1.6 (1 / 0.53 = 1.9).
  constexpr double kMinCoherenceGain = 1.6;
  EXPECT_GT(peak(b), kMinCoherenceGain * peak(a));
}

// Three equal returns at well-separated azimuths in one cell: no hypothesis makes one plane wave of them
// (coherence about 1/3, under the 0.5 default), so the cell keeps h = 0; without the threshold it is decided.
TEST(TdmDisambiguation, CellsOfSeveralComparableReturnsKeepHypothesisZero) {
  const RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  std::vector<PointScatterer> ts(3);
  const double azimuths_deg[] = {-35.0, 0.0, 30.0};
  for (int i = 0; i < 3; ++i) {
    ts[i].range_m = 0.4 * cfg.max_range_m();
    ts[i].velocity_mps = 3 * cfg.velocity_resolution_mps() + 2 * cfg.max_velocity_mps();
    ts[i].azimuth_rad = azimuths_deg[i] * kDeg;
    ts[i].amplitude = amplitude_for_snr(cfg, 30);
    ts[i].phase_rad = 1.3 * i;
  }
  PointTargetCubeOptions po;
  po.noise_power = 1.0;
  const AdcCube adc = point_target_cube(cfg, ts, po);
  TdmDisambiguationSummary a, b;
  const RangeDopplerCube rd = RangeDopplerProcessor(cfg).process(adc, &a);
  RangeDopplerOptions any;
  any.disambiguation.min_coherence = 0;
  RangeDopplerProcessor(cfg, any).process(adc, &b);
  const Cell c = strongest_near(rd, beat_range_bin(cfg, ts[0].range_m, ts[0].velocity_mps));
  EXPECT_EQ(a.hypothesis(c.r, c.d), 0);
  EXPECT_EQ(b.hypothesis(c.r, c.d), 1);
}

TEST(TdmDisambiguation, NoiseCellsKeepHypothesisZero) {
  for (const char* preset : {"paper-16ch", "awr1843-usrr"}) {
    const RadarConfig cfg = load_radar_config(test::preset(preset));
    PointTargetCubeOptions po;
    po.noise_power = 1.0;
    po.seed = 5;
    const AdcCube adc = point_target_cube(cfg, {}, po);
    TdmDisambiguationSummary tdm;
    RangeDopplerProcessor(cfg).process(adc, &tdm);
    ASSERT_TRUE(tdm.applied);
    // A noise cell passes the 6 dB gate when the mean of 12-16 exponential powers exceeds 4 times their mean:
    // probability below 1e-7 per cell, so none of these 6k-16k cells.
    EXPECT_EQ(tdm.decided_cells, 0u) << preset;
    EXPECT_EQ(tdm.nonzero_cells, 0u) << preset;
    // median |x|^2 / ln 2 is the per-cell noise power (within the sampling error of a median of ~10^5 values).
    constexpr double kNoiseRelTol = 0.03;
    EXPECT_NEAR(tdm.noise_power / noise_gain(cfg), 1.0, kNoiseRelTol) << preset;
  }
}

TEST(TdmDisambiguation, SingleTxAndDisabledAreNoOps) {
  RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  PointScatterer t;
  t.velocity_mps = 1.5 * cfg.max_velocity_mps();
  const AdcCube adc = point_target_cube(cfg, {t});
  RangeDopplerOptions off;
  off.disambiguate_tdm = false;
  TdmDisambiguationSummary s;
  const RangeDopplerCube a = RangeDopplerProcessor(cfg, off).process(adc, &s);
  EXPECT_FALSE(s.applied);
  EXPECT_EQ(s.hypothesis.size(), 0u);
  RangeDopplerOptions no_comp;
  no_comp.compensate_tdm = false;  // disambiguation needs compensation
  RangeDopplerProcessor(cfg, no_comp).process(adc, &s);
  EXPECT_FALSE(s.applied);

  RadarConfig one = cfg;
  one.array.tx_positions_m.resize(1);
  one.array.tdm_tx_order = {0};
  const AdcCube adc1 = point_target_cube(one, {t});
  const RangeDopplerCube x = RangeDopplerProcessor(one, off).process(adc1);
  const RangeDopplerCube y = RangeDopplerProcessor(one).process(adc1, &s);
  EXPECT_FALSE(s.applied);
  for (std::size_t i = 0; i < x.size(); ++i) ASSERT_EQ(x.data()[i], y.data()[i]);
}

TEST(TdmDisambiguation, ThreadCountDoesNotChangeTheResult) {
  const RadarConfig cfg = load_radar_config(test::preset("awr1843-usrr"));
  std::vector<PointScatterer> ts = demo_point_targets(cfg);
  for (auto& t : ts) t.velocity_mps += 2 * cfg.max_velocity_mps();
  PointTargetCubeOptions po;
  po.noise_power = 1e-3;
  const AdcCube adc = point_target_cube(cfg, ts, po);
  RangeDopplerOptions one, four;
  one.threads = 1;
  four.threads = 4;
  TdmDisambiguationSummary a, b;
  const RangeDopplerCube x = RangeDopplerProcessor(cfg, one).process(adc, &a);
  const RangeDopplerCube y = RangeDopplerProcessor(cfg, four).process(adc, &b);
  EXPECT_GT(a.nonzero_cells, 0u);
  EXPECT_EQ(a.decided_cells, b.decided_cells);
  for (std::size_t i = 0; i < a.hypothesis.size(); ++i) ASSERT_EQ(a.hypothesis.data()[i], b.hypothesis.data()[i]);
  for (std::size_t i = 0; i < x.size(); ++i) ASSERT_EQ(x.data()[i], y.data()[i]);
}

TEST(TdmDisambiguation, AliasMapsHypothesisIntoTheUnambiguousInterval) {
  const RadarConfig two = load_radar_config(test::preset("paper-16ch"));    // 48 Doppler bins
  const RadarConfig three = load_radar_config(test::preset("awr1843-usrr"));  // 32 Doppler bins
  const double vmax2 = two.max_velocity_mps(), vmax3 = three.max_velocity_mps();
  for (int bin = 0; bin < 48; ++bin) {
    EXPECT_EQ(tdm_doppler_alias(two, bin, 0), 0);
    // Measured velocity below zero: +1 span; at or above zero: -1 span (stays within [-2 vmax, 2 vmax)).
    EXPECT_EQ(tdm_doppler_alias(two, bin, 1), bin < 24 ? 1 : -1) << bin;
    const double v = tdm_velocity_mps(two, bin, 1);
    EXPECT_TRUE(v >= -2 * vmax2 && v < 2 * vmax2) << bin;
  }
  for (int bin = 0; bin < 32; ++bin) {
    EXPECT_EQ(tdm_doppler_alias(three, bin, 1), 1);
    EXPECT_EQ(tdm_doppler_alias(three, bin, 2), -1);
    for (int h = 0; h < 3; ++h) {
      const double v = tdm_velocity_mps(three, bin, h);
      EXPECT_TRUE(v >= -3 * vmax3 && v < 3 * vmax3) << bin;
    }
  }
  EXPECT_THROW(tdm_doppler_alias(three, 0, 3), Error);
}

// `r2s2 process`'s chain: a target beyond v_max is detected at its true azimuth and its unambiguous velocity.
TEST(TdmDisambiguation, PipelineReportsTrueVelocityBeyondVmax) {
  struct Case {
    const char* preset;
    double velocity_vmax;  // in units of v_max
    double azimuth_deg;
  };
  for (const Case& cs : {Case{"paper-16ch", 1.55, 20.0}, Case{"paper-16ch", -1.4, -30.0}, Case{"awr1843-usrr", -2.3, 15.0},
                         Case{"awr1843-usrr", 1.7, -25.0}}) {
    const RadarConfig cfg = load_radar_config(test::preset(cs.preset));
    PointScatterer t;
    t.range_m = 0.45 * cfg.max_range_m();
    t.velocity_mps = cs.velocity_vmax * cfg.max_velocity_mps();
    t.azimuth_rad = cs.azimuth_deg * kDeg;
    t.amplitude = amplitude_for_snr(cfg, 25.0);
    PointTargetCubeOptions po;
    po.noise_power = 1.0;
    const AdcCube adc = point_target_cube(cfg, {t}, po);
    ProcessOptions o;
    o.beamform.azimuth_bins = 256;
    const ProcessedFrame f = FrameProcessor(cfg, o).process(adc);
    ASSERT_TRUE(f.tdm.applied);
    ASSERT_FALSE(f.detections.empty()) << cs.preset;
    const Detection& best = *std::max_element(f.detections.begin(), f.detections.end(),
                                               [](const Detection& a, const Detection& b) { return a.power_db < b.power_db; });
    EXPECT_NEAR(best.azimuth_deg, cs.azimuth_deg, kAzimuthTolDeg) << cs.preset;
    EXPECT_NEAR(best.velocity_mps, t.velocity_mps, kVelocityTolBins * cfg.velocity_resolution_mps()) << cs.preset;
    EXPECT_NE(best.doppler_alias, 0) << cs.preset;
  }
}

TEST(TdmDisambiguation, AliasStatsCountSignalCells) {
  const RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  std::vector<PointScatterer> ts(2);
  ts[0].range_m = 10;
  ts[0].amplitude = amplitude_for_snr(cfg, 30);
  ts[1].range_m = 30;
  ts[1].velocity_mps = 1.5 * cfg.max_velocity_mps();
  ts[1].amplitude = amplitude_for_snr(cfg, 30);
  PointTargetCubeOptions po;
  po.noise_power = 1.0;
  TdmDisambiguationSummary tdm;
  const RangeDopplerCube rd = RangeDopplerProcessor(cfg).process(point_target_cube(cfg, ts, po), &tdm);
  const TdmAliasStats st = tdm_alias_stats(rd, tdm.hypothesis);
  EXPECT_EQ(st.cells, rd.dim(1) * rd.dim(2));
  // Both targets spread over a few range x Doppler cells (Hann main lobes) above 10 dB; about half of the
  // signal cells belong to the aliased one.
  EXPECT_GT(st.signal_cells, 4u);
  EXPECT_GT(st.share(), 0.3);
  EXPECT_LT(st.share(), 0.7);
  // The static target fills the zero-Doppler column, unaliased.
  EXPECT_GT(st.zero_doppler_signal_cells, 2u);
  EXPECT_EQ(st.zero_doppler_nonzero_cells, 0u);
  TdmAliasStats sum = st;
  sum.add(st);
  EXPECT_EQ(sum.frames, 2u);
  EXPECT_EQ(sum.signal_cells, 2 * st.signal_cells);
  EXPECT_DOUBLE_EQ(sum.share(), st.share());
  TdmAliasStats other;
  other.signal_threshold_db = 3;
  EXPECT_THROW(sum.add(other), Error);
  EXPECT_TRUE(std::isnan(TdmAliasStats().share()));
}

}  // namespace
}  // namespace r2s2
