#include "r2s2/core/constants.h"
#include "r2s2/core/calibration.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "capture_test_util.h"
#include "r2s2/core/error.h"
#include "r2s2/core/fft.h"
#include "r2s2/core/range_doppler.h"
#include "r2s2/core/ti_import.h"

namespace r2s2 {
namespace {


// Per-channel gains with distinct magnitudes and phases (radians up to ~3).
std::vector<cdouble> test_gains(std::size_t n) {
  std::vector<cdouble> g;
  for (std::size_t c = 0; c < n; ++c)
    g.push_back(std::polar(0.7 + 0.05 * static_cast<double>(c), 0.9 * std::pow(static_cast<double>(c), 1.3) - 1.0));
  return g;
}

// The normalisation estimate_channel_calibration promises: phase relative to channel 0, mean magnitude 1.
std::vector<cdouble> normalised(const std::vector<cdouble>& g) {
  double mean = 0;
  for (const auto& x : g) mean += std::abs(x);
  mean /= static_cast<double>(g.size());
  std::vector<cdouble> out;
  for (const auto& x : g) out.push_back(x * std::polar(1.0 / mean, -std::arg(g[0])));
  return out;
}

AdcCube reflector_cube(const RadarConfig& radar, int range_bin, double azimuth_deg, const std::vector<cdouble>* gains) {
  AdcCube cube = test::empty_cube(radar);
  test::PointTarget t;
  t.range_m = radar.range_of_bin(range_bin);
  t.azimuth_rad = azimuth_deg * kDeg;
  t.amplitude = 100.0;
  test::add_point_target(cube, radar, t);
  if (gains)
    for (std::size_t c = 0; c < cube.dim(0); ++c) {
      const cfloat g(static_cast<float>((*gains)[c].real()), static_cast<float>((*gains)[c].imag()));
      for (std::size_t i = 0; i < cube.dim(1) * cube.dim(2); ++i) cube.plane(c)[i] *= g;
    }
  return cube;
}

// A noiseless on-bin tone: the estimate is exact up to float FFT rounding (~1e-6 relative); far-field phase
// at the band centre is exactly what the conventions' wavelength gives.
constexpr double kGainTolerance = 1e-4;

// Off broadside each element's extra path also moves its beat tone off the bin by delta = slope * path / c
// range bins; a Hann main lobe loses (pi^2/6 - 1) delta^2 < delta^2 of magnitude there.
double off_bin_tolerance(const RadarConfig& radar, double azimuth_deg) {
  double path = 0.0;
  for (const auto& v : radar.virtual_array()) path = std::max(path, std::abs(v.position_m[0] * std::sin(azimuth_deg * kDeg)));
  const double delta = radar.waveform.chirp_slope_hz_per_s * path / kSpeedOfLight /
                       (radar.waveform.sample_rate_hz / radar.waveform.samples_per_chirp);
  return kGainTolerance + delta * delta;
}

TEST(Calibration, RecoversKnownChannelGains) {
  const RadarConfig radar = load_radar_config(test::preset("iwr6843-corner"));
  const auto gains = test_gains(static_cast<std::size_t>(radar.num_virtual_channels()));
  const auto expected = normalised(gains);
  for (double az : {0.0, 20.0}) {
    const AdcCube cube = reflector_cube(radar, 38, az, &gains);
    CalibrationOptions o;
    o.azimuth_deg = az;
    const ChannelCalibration cal = estimate_channel_calibration(cube, radar, o);
    const double tolerance = off_bin_tolerance(radar, az);
    EXPECT_EQ(cal.range_bin, 38);
    EXPECT_EQ(cal.doppler_bin, radar.waveform.chirp_loops_per_frame / 2);
    EXPECT_EQ(cal.radar_name, radar.name);
    ASSERT_EQ(cal.channels(), gains.size());
    for (std::size_t c = 0; c < gains.size(); ++c)
      EXPECT_LT(std::abs(cal.gains[c] - expected[c]), tolerance) << "azimuth " << az << " channel " << c;

    // Applying it leaves the ideal array response times one common factor, in the ADC and in range-Doppler.
    AdcCube fixed = cube;
    apply_channel_calibration(fixed, cal);
    const AdcCube ideal = reflector_cube(radar, 38, az, nullptr);
    // Calibration commutes with the linear chain only: TDM disambiguation must see the calibrated cube.
    RangeDopplerOptions linear;
    linear.disambiguate_tdm = false;
    RangeDopplerProcessor proc(radar, linear);
    const RangeDopplerCube rd_fixed = proc.process(fixed), rd_ideal = proc.process(ideal);
    RangeDopplerCube rd_then = proc.process(cube);
    apply_channel_calibration(rd_then, cal);
    const int d0 = cal.doppler_bin;
    const cfloat common = rd_fixed(0, 38, d0) / rd_ideal(0, 38, d0);
    for (std::size_t c = 0; c < gains.size(); ++c) {
      const cfloat ratio = rd_fixed(c, 38, d0) / rd_ideal(c, 38, d0);
      EXPECT_LT(std::abs(ratio / common - cfloat(1, 0)), tolerance) << c;
      EXPECT_LT(std::abs(rd_then(c, 38, d0) / rd_fixed(c, 38, d0) - cfloat(1, 0)), kGainTolerance) << c;
    }
  }
}

TEST(Calibration, GivenRangeBinAndBadOptions) {
  const RadarConfig radar = load_radar_config(test::preset("iwr6843-corner"));
  const auto gains = test_gains(12);
  AdcCube cube = reflector_cube(radar, 38, 0.0, &gains);
  AdcCube weak = reflector_cube(radar, 90, 0.0, &gains);
  for (std::size_t i = 0; i < cube.size(); ++i) cube.data()[i] += 0.1f * weak.data()[i];
  CalibrationOptions o;
  EXPECT_EQ(estimate_channel_calibration(cube, radar, o).range_bin, 38);
  o.range_bin = 90;  // the weaker reflector, on request
  const ChannelCalibration at90 = estimate_channel_calibration(cube, radar, o);
  EXPECT_EQ(at90.range_bin, 90);
  const auto expected = normalised(gains);
  // The strong reflector's Hann range sidelobes at bin 90 (52 bins away) are far below 1e-4 of the weak one.
  for (std::size_t c = 0; c < 12; ++c) EXPECT_LT(std::abs(at90.gains[c] - expected[c]), kGainTolerance) << c;
  o.range_bin = 256;
  EXPECT_THROW(estimate_channel_calibration(cube, radar, o), Error);
  o.range_bin = -1;
  o.reference_channel = 12;
  EXPECT_THROW(estimate_channel_calibration(cube, radar, o), Error);
  o.reference_channel = 0;
  o.azimuth_deg = 95;
  EXPECT_THROW(estimate_channel_calibration(cube, radar, o), Error);
  AdcCube wrong(12, 32, 256);
  EXPECT_THROW(estimate_channel_calibration(wrong, radar, {}), Error);
}

TEST(Calibration, JsonRoundTripAndChecks) {
  const RadarConfig radar = load_radar_config(test::preset("iwr6843-corner"));
  const auto gains = test_gains(12);
  ChannelCalibration cal = estimate_channel_calibration(reflector_cube(radar, 38, 0.0, &gains), radar);
  cal.source = "unit test";
  const std::string dir = test::temp_dir("cal_json");
  save_channel_calibration(cal, dir + "/cal.json");
  const ChannelCalibration back = load_channel_calibration(dir + "/cal.json");
  constexpr double kJsonRoundTrip = 1e-12;  // magnitude/degree form loses only double rounding
  ASSERT_EQ(back.channels(), cal.channels());
  for (std::size_t c = 0; c < cal.channels(); ++c) {
    EXPECT_LT(std::abs(back.gains[c] - cal.gains[c]), kJsonRoundTrip);
    EXPECT_EQ(back.tx[c], cal.tx[c]);
    EXPECT_EQ(back.rx[c], cal.rx[c]);
  }
  EXPECT_EQ(back.range_bin, 38);
  EXPECT_EQ(back.source, "unit test");
  EXPECT_NO_THROW(check_calibration_matches(back, radar));

  const RadarConfig usrr = load_radar_config(test::preset("awr1843-usrr"));
  EXPECT_THROW(check_calibration_matches(back, usrr), Error);  // another radar
  ChannelCalibration swapped = back;
  std::swap(swapped.rx[0], swapped.rx[1]);
  EXPECT_THROW(check_calibration_matches(swapped, radar), Error);
  AdcCube small(4, 2, 2);
  EXPECT_THROW(apply_channel_calibration(small, back), Error);

  nlohmann::json j = nlohmann::json::parse(channel_calibration_to_json(cal));
  j["channels"][3]["magnitude"] = 0.0;
  EXPECT_THROW(channel_calibration_from_json(j.dump(), "zero.json"), Error);
  j = nlohmann::json::parse(channel_calibration_to_json(cal));
  j["channels"][3]["phase"] = 1.0;
  try {
    channel_calibration_from_json(j.dump(), "extra.json");
    FAIL() << "unknown key accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("channels[3].phase"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

// ---------------------------------------------------------------------------------------------------------
// The shared IWR6843 corner-reflector frame.

struct Beam {
  int peak_bin = 0;
  double azimuth_deg = 0.0;
  double peak_sidelobe_db = 0.0;  // highest sidelobe outside the main lobe (between its nulls), re peak
};

// Plain FFT beamforming over the azimuth ULA, zero-padded to n, rectangular weights.
Beam beamform(const RangeDopplerCube& rd, const RadarConfig& radar, int range_bin, int doppler_bin, int n) {
  const UniformLine ula = radar.azimuth_ula();
  std::vector<cfloat, AlignedAllocator<cfloat>> in(static_cast<std::size_t>(n)), out(static_cast<std::size_t>(n));
  for (std::size_t i = 0; i < ula.channels.size(); ++i) in[i] = rd(ula.channels[i], range_bin, doppler_bin);
  FftLayout l;
  l.n = n;
  l.in_dist = n;
  l.out_dist = n;
  fft_c2c(in.data(), out.data(), l);
  std::vector<double> p(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) p[(k + n / 2) % n] = std::norm(out[k]);  // centred: bin n/2 is broadside
  Beam b;
  b.peak_bin = static_cast<int>(std::max_element(p.begin(), p.end()) - p.begin());
  b.azimuth_deg = std::asin(-(b.peak_bin - n / 2) * radar.wavelength_m() / (n * ula.spacing_m)) / kDeg;
  int lo = b.peak_bin, hi = b.peak_bin;
  while (p[(lo - 1 + n) % n] < p[lo]) lo = (lo - 1 + n) % n;
  while (p[(hi + 1) % n] < p[hi]) hi = (hi + 1) % n;
  double side = 0.0;
  for (int k = 0; k < n; ++k) {
    const bool main_lobe = lo <= hi ? (k >= lo && k <= hi) : (k >= lo || k <= hi);
    if (!main_lobe) side = std::max(side, p[k]);
  }
  b.peak_sidelobe_db = 10.0 * std::log10(side / p[b.peak_bin]);
  return b;
}

constexpr int kBeamFft = 256;  // zero padding: 1/32 of the 8-element beamwidth per bin

struct CornerFrame {
  RadarConfig radar;
  AdcCube adc;
};

CornerFrame load_corner() {
  const CaptureDescription c = load_capture_description(test::capture_preset("iwr6843-corner-reflector"));
  CaptureRecording rec(c, test::real_data_dir() + "/iwr6843-corner-reflector");
  return {c.subframes[0].radar, rec.read_frame(0, 0)};
}

TEST(RealCornerReflector, LandsInRangeBin38AndNearBroadsideAfterCalibration) {
  R2S2_REQUIRE_REAL_DATA("iwr6843-corner-reflector");
  const CornerFrame f = load_corner();
  const ChannelCalibration cal = estimate_channel_calibration(f.adc, f.radar);
  EXPECT_EQ(cal.range_bin, 38);                 // README
  EXPECT_EQ(cal.doppler_bin, 32);               // zero Doppler of 64 loops
  EXPECT_GT(cal.peak_to_median_db, 50.0);       // README: about 60 dB above the noise floor
  RangeDopplerProcessor proc(f.radar);
  RangeDopplerCube rd = proc.process(f.adc);
  const Beam before = beamform(rd, f.radar, cal.range_bin, cal.doppler_bin, kBeamFft);
  apply_channel_calibration(rd, cal);
  const Beam after = beamform(rd, f.radar, cal.range_bin, cal.doppler_bin, kBeamFft);
  // One FFT bin is ~0.45 deg at broadside; calibration toward 0 deg leaves the peak on the broadside bin.
  constexpr double kBroadsideTolerance_deg = 1.0;
  EXPECT_NEAR(after.azimuth_deg, 0.0, kBroadsideTolerance_deg);
  std::printf("corner reflector azimuth: uncalibrated %.2f deg, calibrated %.2f deg\n", before.azimuth_deg,
              after.azimuth_deg);

  // README: the phases step by about 30 deg from one Tx to the next and Rx3 sits about 17 deg off the others.
  constexpr double kTxStepTolerance_deg = 10.0;  // "about 30": the two measured steps are 34 and 26 deg
  constexpr double kRx3Tolerance_deg = 5.0;      // "about 17": measured 18.5-18.9 deg per Tx
  double tx_mean[3] = {0, 0, 0};
  for (int t = 0; t < 3; ++t) {
    for (int r = 0; r < 3; ++r) tx_mean[t] += cal.phase_deg(4 * t + r) / 3.0;
    const double rx3_off = cal.phase_deg(4 * t + 3) - tx_mean[t];
    EXPECT_NEAR(rx3_off, 17.0, kRx3Tolerance_deg) << "Tx" << t;
    std::printf("Tx%d: Rx0..3 phases %.1f %.1f %.1f %.1f deg (Rx3 %.1f deg off)\n", t, cal.phase_deg(4 * t),
                cal.phase_deg(4 * t + 1), cal.phase_deg(4 * t + 2), cal.phase_deg(4 * t + 3), rx3_off);
  }
  EXPECT_NEAR(tx_mean[1] - tx_mean[0], 30.0, kTxStepTolerance_deg);
  EXPECT_NEAR(tx_mean[2] - tx_mean[1], 30.0, kTxStepTolerance_deg);
}

TEST(RealCornerReflector, CalibratedBeamformingHasLowerSidelobes) {
  R2S2_REQUIRE_REAL_DATA("iwr6843-corner-reflector");
  const CornerFrame f = load_corner();
  // Calibrate on the even loops only and beamform the odd loops: the gains must carry over to data they were
  // not estimated from.
  RadarConfig half = f.radar;
  half.waveform.chirp_loops_per_frame /= 2;
  AdcCube even(f.adc.dim(0), f.adc.dim(1) / 2, f.adc.dim(2)), odd(f.adc.dim(0), f.adc.dim(1) / 2, f.adc.dim(2));
  for (std::size_t c = 0; c < f.adc.dim(0); ++c)
    for (std::size_t l = 0; l < f.adc.dim(1); ++l)
      std::copy_n(f.adc.row(c, l), f.adc.dim(2), (l % 2 ? odd : even).row(c, l / 2));
  const ChannelCalibration cal = estimate_channel_calibration(even, half);
  RangeDopplerProcessor proc(half);
  RangeDopplerCube rd = proc.process(odd);
  const Beam before = beamform(rd, half, cal.range_bin, cal.doppler_bin, kBeamFft);
  apply_channel_calibration(rd, cal);
  const Beam after = beamform(rd, half, cal.range_bin, cal.doppler_bin, kBeamFft);
  std::printf("corner reflector peak sidelobe: uncalibrated %.2f dB, calibrated %.2f dB\n", before.peak_sidelobe_db,
              after.peak_sidelobe_db);
  // An 8-element uniform array has -12.8 dB sidelobes; calibration must get close to that and beat the raw data.
  constexpr double kUniformArraySidelobe_db = -12.8;
  constexpr double kSidelobeTolerance_db = 0.5;  // residual phase errors at 60 dB SNR are well under a degree
  EXPECT_LT(after.peak_sidelobe_db, before.peak_sidelobe_db);
  EXPECT_NEAR(after.peak_sidelobe_db, kUniformArraySidelobe_db, kSidelobeTolerance_db);
}

// ---------------------------------------------------------------------------------------------------------
// The shared AWR1843 road recording: the Tx phase offsets seen in a scene without a calibration target.

// For one range-Doppler cell of a single dominant target, the Tx3/Tx1 and Tx2/Tx1 same-Rx phase ratios hold
// the Tx offset plus the array phase of 4 (2) element pitches; the pitch phase comes from adjacent Rx pairs.
// TDM compensation assumes unaliased Doppler: the README's approaching target sits just past -v_max and
// shows up near +v_max, so its cells get the missing 2 pi slot / 3 per slot added back.
TEST(RealRoad, TxPhaseOffsetsOfTheApproachingTarget) {
  R2S2_REQUIRE_REAL_DATA("awr1843-road");
  const CaptureDescription c = load_capture_description(test::capture_preset("awr1843-road"));
  CaptureRecording rec(c, test::real_data_dir() + "/awr1843-road/radar");
  const std::size_t sf = c.find_subframe("usrr");
  const RadarConfig& radar = c.subframes[sf].radar;
  RangeDopplerOptions measured;
  measured.disambiguate_tdm = false;  // the alias is undone by hand below, from the README's velocity
  RangeDopplerProcessor proc(radar, measured);
  constexpr int kSkipBins = 20;        // DC and mixer leakage at both ends of the complex range spectrum
  constexpr int kAliasedBins = 4;      // Doppler bins next to +v_max where the aliased target lands
  constexpr double kOverMedian = 100;  // cell power over the frame's median: the target, not clutter
  cdouble tx2(0), tx3(0);
  int cells = 0;
  for (int frame = 0; frame < rec.complete_frames(); frame += 2) {
    const RangeDopplerCube rd = proc.process(rec.read_frame(frame, sf));
    const int R = static_cast<int>(rd.dim(1)), D = static_cast<int>(rd.dim(2));
    std::vector<double> power(static_cast<std::size_t>(R) * D, 0.0);
    for (int r = 0; r < R; ++r)
      for (int d = 0; d < D; ++d)
        for (int ch = 0; ch < 12; ++ch) power[r * D + d] += std::norm(rd(ch, r, d));
    std::vector<double> sorted = power;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
    const double median = sorted[sorted.size() / 2];
    for (int r = kSkipBins; r < R - kSkipBins; ++r)
      for (int d = D - kAliasedBins; d < D; ++d) {
        const double p = power[r * D + d];
        if (p < kOverMedian * median || p < power[(r - 1) * D + d] || p < power[(r + 1) * D + d]) continue;
        auto v = [&](int ch) { return cdouble(rd(ch, r, d).real(), rd(ch, r, d).imag()); };
        cdouble step(0);
        for (int t : {0, 2})
          for (int q = 0; q < 3; ++q) step += v(4 * t + q + 1) * std::conj(v(4 * t + q));
        const cdouble pitch = step / std::abs(step);
        cdouble r2(0), r3(0);
        for (int q = 0; q < 4; ++q) {
          r2 += v(4 + q) * std::conj(v(q));
          r3 += v(8 + q) * std::conj(v(q));
        }
        r2 *= std::conj(pitch * pitch) * std::polar(1.0, 2 * kPi / 3);
        r3 *= std::conj(pitch * pitch * pitch * pitch) * std::polar(1.0, 4 * kPi / 3);
        tx2 += r2 / std::abs(r2);
        tx3 += r3 / std::abs(r3);
        ++cells;
      }
  }
  ASSERT_GT(cells, 10);
  const double tx2_deg = std::arg(tx2) / kDeg, tx3_deg = std::arg(tx3) / kDeg;
  std::printf("road Tx phase offsets over %d target cells: Tx2 %.1f deg, Tx3 %.1f deg (README: ~37, ~58); "
              "coherence %.2f, %.2f\n", cells, tx2_deg, tx3_deg, std::abs(tx2) / cells, std::abs(tx3) / cells);
  // The uncalibrated Rx phases (unknown here; ~17 deg on the IWR6843) bias the pitch phase and so the offsets.
  constexpr double kSceneEstimateTolerance_deg = 20.0;
  EXPECT_NEAR(tx2_deg, 37.0, kSceneEstimateTolerance_deg);
  EXPECT_NEAR(tx3_deg, 58.0, kSceneEstimateTolerance_deg);
}

}  // namespace
}  // namespace r2s2
