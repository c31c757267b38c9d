#include "r2s2/sim/synthesis.h"

#include <gtest/gtest.h>

#include <cmath>

#include "r2s2/core/error.h"
#include "r2s2/core/range_doppler.h"
#include "sim/sim_test_util.h"

namespace r2s2::sim {
namespace {


// synthesize() computes in float after exact phase reduction in double; errors of a few float ulps per
// term, summed over a handful of terms, stay below 1e-5 of the amplitude.
constexpr double kFloatTolerance = 2e-5;  // relative to the amplitude
// The series tolerance used below (much tighter than the default margin to noise).
constexpr double kSeriesTolerance = 1e-7;

Path point_path(double range, double velocity, double az, double el, double amplitude) {
  Path p;
  p.length_m = 2 * range;
  p.length_rate_mps = 2 * velocity;
  auto u = test::direction(az, el);
  p.departure = {u[0], u[1], u[2]};
  p.arrival = p.departure;
  p.amplitude_v = amplitude;
  return p;
}

double max_abs_difference(const AdcCube& a, const AdcCube& b) {
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, static_cast<double>(std::abs(a.data()[i] - b.data()[i])));
  return m;
}

// The synthesis must reproduce the analytic point-target cube of tests/core/test_util.h (docs/conventions.md)
// for every preset, including TDM timing, array phases, intra-chirp Doppler and range migration.
TEST(Synthesis, MatchesAnalyticPointTargetsOnEveryPreset) {
  for (const char* name : {"paper-16ch", "awr1843-usrr", "awr1843-mrr", "ti-cascade-12x16"}) {
    RadarConfig cfg = load_radar_config(test::preset(name));
    struct T {
      double r, v, az, el;
    };
    // Slow, fast (range migration over several bins for the wide-band presets) and off-boresight targets.
    const T targets[] = {{0.31 * cfg.max_range_m(), 0.0, 0.0, 0.0},
                         {0.55 * cfg.max_range_m(), 0.7 * cfg.max_velocity_mps(), 25 * kDeg, -5 * kDeg},
                         {0.2 * cfg.max_range_m(), -35.0, -40 * kDeg, 3 * kDeg}};
    std::vector<Path> paths;
    AdcCube expected = test::empty_cube(cfg);
    for (const T& t : targets) {
      paths.push_back(point_path(t.r, t.v, t.az, t.el, 1.0));
      test::PointTarget pt;
      pt.range_m = t.r;
      pt.velocity_mps = t.v;
      pt.azimuth_rad = t.az;
      pt.elevation_rad = t.el;
      test::add_point_target(expected, cfg, pt);
    }
    SynthesisOptions opt;
    opt.relative_tolerance = kSeriesTolerance;
    for (int threads : {1, 2}) {
      opt.threads = threads;
      SynthesisSummary sum;
      AdcCube got = synthesize(cfg, paths, opt, &sum);
      EXPECT_LT(max_abs_difference(got, expected), kFloatTolerance * 3) << name << " threads " << threads;
      EXPECT_EQ(sum.paths, paths.size());
      EXPECT_GT(sum.expansion_terms, paths.size()) << name << ": moving targets need series terms";
    }
    // The comparison can fail: the same targets with the wrong Doppler sign differ by order 1.
    std::vector<Path> wrong = paths;
    for (Path& p : wrong) p.length_rate_mps = -p.length_rate_mps;
    EXPECT_GT(max_abs_difference(synthesize(cfg, wrong, opt), expected), 0.5) << name;
  }
}

TEST(Synthesis, ComplexAmplitudeScalesAndRotatesTheSignal) {
  RadarConfig cfg = load_radar_config(test::preset("awr1843-usrr"));
  Path p = point_path(7.0, 1.5, 10 * kDeg, 0.0, 1.0);
  AdcCube a = synthesize(cfg, {p});
  const std::complex<double> amp = std::polar(2.5, 0.7);
  p.amplitude_v = amp;
  AdcCube b = synthesize(cfg, {p});
  double err = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    err = std::max(err, std::abs(std::complex<double>(b.data()[i]) - amp * std::complex<double>(a.data()[i])));
  EXPECT_LT(err, kFloatTolerance * std::abs(amp));
}

TEST(Synthesis, ThreadCountDoesNotChangeABit) {
  RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  std::vector<Path> paths;
  for (int k = 0; k < 500; ++k)
    paths.push_back(point_path(2.0 + 0.1 * k, -4.0 + 0.016 * k, (k % 90 - 45) * kDeg, 0.0, 1e-3 * (1 + k % 7)));
  SynthesisOptions one, two;
  one.threads = 1;
  two.threads = 2;
  AdcCube a = synthesize(cfg, paths, one), b = synthesize(cfg, paths, two);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(cfloat)), 0);
}

TEST(Synthesis, RejectsNonFinitePaths) {
  RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  Path p = point_path(5, 0, 0, 0, 1);
  p.length_m = std::nan("");
  EXPECT_THROW(synthesize(cfg, {p}), Error);
}

// Thermal noise power per sample is k T0 F B with B = fs (complex) or fs / 2 (real).
TEST(Hardware, ThermalNoiseFollowsKTBF) {
  for (const char* name : {"awr1843-usrr", "paper-16ch"}) {
    RadarConfig cfg = load_radar_config(test::preset(name));
    HardwareOptions h;
    h.phase_noise = false;
    h.leakage = false;
    h.quantisation = false;
    AdcCube cube = test::empty_cube(cfg);
    apply_hardware(cube, cfg, h, 7, 9);
    double p = 0;
    for (std::size_t i = 0; i < cube.size(); ++i) p += std::norm(cube.data()[i]);
    p /= static_cast<double>(cube.size());
    const bool complex_sampling = cfg.waveform.sampling == Sampling::Complex;
    const double lsb = cfg.hardware.adc_full_scale_v / std::pow(2.0, cfg.hardware.adc_bits - 1);
    const double gain = std::pow(10.0, cfg.hardware.receiver_gain_db / 10.0);
    const double ktbf = 1.380649e-23 * 290 * std::pow(10.0, cfg.hardware.noise_figure_db / 10) *
                        (complex_sampling ? cfg.waveform.sample_rate_hz : 0.5 * cfg.waveform.sample_rate_hz);
    // Variance per component is R k T F B (volts^2); complex sampling has two components.
    const double expected = (complex_sampling ? 2 : 1) * cfg.hardware.system_impedance_ohm * ktbf * gain / (lsb * lsb);
    // The sample mean of ~1e5 squared Gaussians is within 1 % of its expectation (4 sigma).
    constexpr double kMeanTolerance = 0.01;
    EXPECT_NEAR(p / expected, 1.0, kMeanTolerance) << name;
  }
}

TEST(Hardware, QuantisationRoundsAndClips) {
  RadarConfig cfg = load_radar_config(test::preset("awr1843-usrr"));
  HardwareOptions h;
  h.thermal_noise = h.phase_noise = h.leakage = false;
  AdcCube cube = test::empty_cube(cfg);
  const double lsb = cfg.hardware.adc_full_scale_v / std::pow(2.0, cfg.hardware.adc_bits - 1);
  const double gain = std::pow(10.0, cfg.hardware.receiver_gain_db / 20.0);
  cube(0, 0, 0) = cfloat(static_cast<float>(3.4 * lsb / gain), static_cast<float>(-2.6 * lsb / gain));
  cube(0, 0, 1) = cfloat(static_cast<float>(10 * cfg.hardware.adc_full_scale_v / gain), 0.0f);
  apply_hardware(cube, cfg, h, 1, 1);
  EXPECT_EQ(cube(0, 0, 0), cfloat(3.0f, -3.0f));
  EXPECT_EQ(cube(0, 0, 1).real(), static_cast<float>(std::pow(2.0, cfg.hardware.adc_bits - 1) - 1));
}

HardwareOptions all_off() {
  HardwareOptions h;
  h.thermal_noise = h.phase_noise = h.quantisation = h.leakage = false;
  h.iq_imbalance = h.dc_offset = h.channel_errors = false;
  return h;
}

// Gain from antenna-port volts to ADC counts.
double volts_to_counts(const RadarConfig& cfg) {
  return std::pow(10.0, cfg.hardware.receiver_gain_db / 20.0) / (cfg.hardware.adc_full_scale_v / std::pow(2.0, cfg.hardware.adc_bits - 1));
}

// Phase noise rotates the signal by phi(t) - phi(t - tau); for a random walk of diffusion D = 4 pi^2 f^2 L(f)
// the residual power |z e^{j dphi} - z|^2 is about D tau |z|^2.
TEST(Hardware, PhaseNoiseResidualFollowsTheRandomWalk) {
  RadarConfig cfg = load_radar_config(test::preset("awr1843-usrr"));
  const double range = 20.0;
  AdcCube clean = synthesize(cfg, {point_path(range, 0, 0, 0, 1e-3)});
  HardwareOptions h = all_off();
  h.phase_noise = true;
  h.phase_noise_dbc_per_hz = -80;
  AdcCube noisy = clean;
  apply_hardware(noisy, cfg, h, 3, 4, 2 * range);
  const double k = volts_to_counts(cfg);
  double residual = 0, signal = 0;
  for (std::size_t i = 0; i < clean.size(); ++i) {
    const std::complex<double> z = k * std::complex<double>(clean.data()[i]);
    residual += std::norm(std::complex<double>(noisy.data()[i]) - z);
    signal += std::norm(z);
  }
  const double diffusion = 4 * kPi * kPi * 1e12 * std::pow(10.0, -80 / 10.0);
  const double expected = diffusion * 2 * range / kSpeedOfLight;
  // Sample mean over ~2e5 correlated samples and the 1/4-sample grid of the delay window: 10 %.
  constexpr double kRandomWalkTolerance = 0.1;
  EXPECT_NEAR(residual / signal / expected, 1.0, kRandomWalkTolerance);
}

// I/Q imbalance Q' = g (cos(phi) Q + sin(phi) I) turns a tone e^{jwt} into
// ((1 + g e^{j phi}) e^{jwt} + (1 - g e^{-j phi}) e^{-jwt}) / 2: an image of known relative amplitude.
TEST(Hardware, IqImbalanceImageHasItsClosedFormLevel) {
  RadarConfig cfg = load_radar_config(test::preset("awr1843-usrr"));
  const double res = cfg.range_resolution_m();
  // On an exact bin a rectangular window leaks nothing into the image bin.
  AdcCube cube = synthesize(cfg, {point_path(100.0 * res, 0, 0, 0, 1e-4)});
  HardwareOptions h = all_off();
  h.iq_imbalance = true;
  h.iq_gain_imbalance_db = 1.0;
  h.iq_phase_imbalance_deg = 5.0;
  apply_hardware(cube, cfg, h, 1, 1);
  RangeDopplerOptions ro;
  ro.range_window = WindowSpec{WindowKind::Rectangular};
  ro.doppler_window = WindowSpec{WindowKind::Rectangular};
  Array2<float> p = test::rd_power(RangeDopplerProcessor(cfg, ro).process(cube));
  const int n = cfg.range_bins(), zero = cfg.waveform.chirp_loops_per_frame / 2;
  const double tone = p(100, static_cast<std::size_t>(zero));
  const double image = p(static_cast<std::size_t>(n - 100), static_cast<std::size_t>(zero));
  const double g = std::pow(10.0, 1.0 / 20), ph = 5.0 * kDeg;
  const double expected = std::norm(1.0 - g * std::polar(1.0, -ph)) / std::norm(1.0 + g * std::polar(1.0, ph));
  // The array offsets move each channel's tone by ~1 % of a bin, which leaks below -60 dB: 0.05 dB covers it.
  constexpr double kImageTolerance_db = 0.05;
  EXPECT_NEAR(10 * std::log10(image / tone), 10 * std::log10(expected), kImageTolerance_db);
}

// Leakage is a tone at the coupling path's delay with the power of a 0 dBsm target at 1 m, scaled.
TEST(Hardware, LeakageToneHasItsRangeAndLevel) {
  RadarConfig cfg = load_radar_config(test::preset("awr1843-usrr"));
  HardwareOptions h = all_off();
  h.leakage = true;
  h.tx_rx_leakage_db = -30;
  h.leakage_length_m = 2 * 40.25 * cfg.range_resolution_m();  // a half-bin range, well clear of DC
  AdcCube cube = test::empty_cube(cfg);
  apply_hardware(cube, cfg, h, 1, 1);
  // The reference: a 1 m^2 point target at 1 m through synthesize, scaled by the coupling.
  const double lambda = cfg.wavelength_m();
  const double pr = std::pow(10.0, (cfg.hardware.tx_power_dbm - 30) / 10) * std::pow(10.0, (cfg.antenna.tx_gain_dbi + cfg.antenna.rx_gain_dbi) / 10) *
                    lambda * lambda / std::pow(4 * kPi, 3) * std::pow(10.0, -30 / 10.0);
  const double amplitude = std::sqrt(2 * cfg.hardware.system_impedance_ohm * pr) * volts_to_counts(cfg);
  double mean_power = 0;
  for (std::size_t i = 0; i < cube.size(); ++i) mean_power += std::norm(cube.data()[i]);
  mean_power /= static_cast<double>(cube.size());
  constexpr double kLevelTolerance = 1e-5;  // float rounding of a unit-modulus tone
  EXPECT_NEAR(mean_power / (amplitude * amplitude), 1.0, kLevelTolerance);
  Array2<float> p = test::rd_power(RangeDopplerProcessor(cfg).process(cube));
  test::Peak pk = test::find_peak(p, 0);
  EXPECT_NEAR(pk.range_bin, 40.25, 1.0);
}

// Channel errors and DC offsets belong to the device: the same in every frame of a dataset, different
// between devices (seeds); thermal noise changes from frame to frame.
TEST(Hardware, DeviceImperfectionsAreFixedAcrossFrames) {
  RadarConfig cfg = load_radar_config(test::preset("awr1843-usrr"));
  HardwareOptions h = all_off();
  h.dc_offset = true;
  h.channel_errors = true;
  AdcCube signal = synthesize(cfg, {point_path(9.0, 0, 0.2, 0, 1e-4)});
  AdcCube a = signal, b = signal, c = signal;
  apply_hardware(a, cfg, h, 1, 77);
  apply_hardware(b, cfg, h, 2, 77);
  apply_hardware(c, cfg, h, 1, 78);
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(cfloat)), 0);
  EXPECT_NE(std::memcmp(a.data(), c.data(), a.size() * sizeof(cfloat)), 0);
  h.thermal_noise = true;
  AdcCube d = signal, e = signal;
  apply_hardware(d, cfg, h, 1, 77);
  apply_hardware(e, cfg, h, 2, 77);
  EXPECT_NE(std::memcmp(d.data(), e.data(), d.size() * sizeof(cfloat)), 0);
}

// resolve_device reports exactly the per-channel errors apply_hardware applies: the Gaussian draw of
// channel_errors plus the explicit lists, read back from a constant cube channel by channel.
TEST(Hardware, ResolvedDeviceIsWhatApplyHardwareApplies) {
  RadarConfig cfg = load_radar_config(test::preset("awr1843-usrr"));
  const std::size_t C = static_cast<std::size_t>(cfg.num_virtual_channels());
  HardwareOptions h = all_off();
  h.channel_errors = true;
  h.channel_gain_error_db = 0.8;
  h.channel_phase_error_deg = 9.0;
  for (std::size_t c = 0; c < C; ++c) {
    h.channel_gains_db.push_back(0.1 * static_cast<double>(c));
    h.channel_phases_deg.push_back(-3.0 * static_cast<double>(c));
  }
  const DeviceDraw d = resolve_device(cfg, h, 77);
  ASSERT_EQ(d.channel_gains_db.size(), C);
  ASSERT_EQ(d.seed, 77u);
  AdcCube cube(C, cfg.waveform.chirp_loops_per_frame, cfg.waveform.samples_per_chirp, cfloat(1e-5f, 0.0f));
  apply_hardware(cube, cfg, h, 1, 77);
  // Float output of a double computation: a few ulps relative.
  constexpr double kRelTol = 1e-5;
  const double scale = 1e-5 * volts_to_counts(cfg);
  double spread = 0;
  for (std::size_t c = 0; c < C; ++c) {
    const std::complex<double> v(cube(c, 3, 5).real(), cube(c, 3, 5).imag());
    EXPECT_NEAR(20 * std::log10(std::abs(v) / scale), d.channel_gains_db[c], kRelTol * 20) << c;
    EXPECT_NEAR(std::arg(v) / kDeg, d.channel_phases_deg[c], kRelTol * 360) << c;
    spread = std::max(spread, std::abs(d.channel_gains_db[c] - 0.1 * static_cast<double>(c)));
  }
  EXPECT_GT(spread, 0.1);  // the random part is there too
  HardwareOptions short_list;
  short_list.channel_gains_db = {1.0};
  EXPECT_THROW(resolve_device(cfg, short_list, 1), Error);
}

}  // namespace
}  // namespace r2s2::sim
