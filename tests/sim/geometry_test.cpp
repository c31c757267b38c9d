// End-to-end geometry: glTF scenes written here -> trace -> synthesis -> core range-Doppler processing.
#include <gtest/gtest.h>

#include <cmath>

#include "r2s2/core/range_doppler.h"
#include "r2s2/sim/scene.h"
#include "r2s2/sim/synthesis.h"
#include "r2s2/sim/trace.h"
#include "sim/sim_test_util.h"

namespace r2s2::sim {
namespace {

using test::json;

// A peak lands within one bin of its true position: the Hann main lobe is 4 bins wide and the plate's
// extent and the frame's motion move the centroid by well under a bin.
constexpr int kBinTolerance = 1;
// The 16-channel half-wavelength ULA has a ~7 deg beam; its peak sits on the target direction to a small
// fraction of that.
constexpr double kAzimuthTolerance_rad = 1.0 * kDeg;

struct Clean {
  AdcCube adc;
  std::vector<Path> paths;
};

// Trace and synthesise without the hardware model (volts at the antenna port).
Clean simulate_clean(const std::string& scene_path, const RadarConfig& cfg, double t, TraceOptions to = {}) {
  Scene scene = Scene::load(scene_path);
  Tracer tracer(scene);
  to.cull_below_noise_db = 200;  // keep everything: no noise in these tests
  Clean c;
  c.paths = tracer.trace(cfg, t, to, 1);
  c.adc = synthesize(cfg, c.paths);
  return c;
}

json lambertian() { return {{"radar_material", "metal"}, {"roughness", 1.0}}; }

// A plate at known range, azimuth and radial velocity (animated) peaks in its range, Doppler and angle bins.
TEST(Geometry, MovingPlatePeaksAtItsRangeDopplerAndAzimuth) {
  RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  const double range = 20.0, az = 20 * kDeg, v = 2.0, t = 0.25;
  test::GltfBuilder b;
  int mat = b.material("plate", lambertian());
  auto u = test::direction(az, 0);
  int plate = b.node("plate", b.plate(0.6, 0.6, mat), {u[0] * range, u[1] * range, u[2] * range}, test::facing({-u[0], -u[1], -u[2]}));
  b.animate(plate, "translation", {0.0f, 1.0f},
            {static_cast<float>(u[0] * range), static_cast<float>(u[1] * range), static_cast<float>(u[2] * range),
             static_cast<float>(u[0] * (range + v)), static_cast<float>(u[1] * (range + v)), static_cast<float>(u[2] * (range + v))});
  b.node("radar");
  test::ScratchDir dir("plate");
  b.write(dir.file("plate.gltf"));

  Clean c = simulate_clean(dir.file("plate.gltf"), cfg, t);
  ASSERT_FALSE(c.paths.empty());
  RangeDopplerProcessor proc(cfg);
  RangeDopplerCube rd = proc.process(c.adc);
  test::Peak pk = test::find_peak(test::rd_power(rd));
  const double r_now = range + v * t;
  EXPECT_NEAR(pk.range_bin, r_now / cfg.range_resolution_m(), kBinTolerance);
  EXPECT_NEAR(pk.doppler_bin, cfg.waveform.chirp_loops_per_frame / 2 + v / cfg.velocity_resolution_mps(), kBinTolerance);
  EXPECT_NEAR(test::ula_azimuth(rd, cfg, pk.range_bin, pk.doppler_bin), az, kAzimuthTolerance_rad);
  for (const Path& p : c.paths) {
    // Points off the line of sight recede at v cos(offset); offsets stay below the half-diagonal / range.
    EXPECT_NEAR(p.radial_velocity_mps(), v, v * 1e-3);
    EXPECT_EQ(p.bounces, 1);
  }
}

// Builds a scene with one static Lambertian plate (single triangle) facing the radar at boresight.
std::string single_facet_scene(const test::ScratchDir& dir, double range, const std::string& name) {
  test::GltfBuilder b;
  int mat = b.material("plate", lambertian());
  b.node("plate", b.triangle(0.5, 0.5, mat), {0, 0, -range});
  b.node("radar");
  b.write(dir.file(name));
  return dir.file(name);
}

// Received power follows the radar equation: R^-4 for a target smaller than the beam, and the absolute level
// P = Pt Gt Gr lambda^2 sigma / ((4 pi)^3 R^4) with sigma = 4 A for a Lambertian plate seen face on.
TEST(Geometry, ReceivedPowerFollowsTheRadarEquation) {
  RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  // The fit of 4 ranges over a decade must give -40 dB per decade within the 0.5 dB.
  constexpr double kSlopeTolerance_db_per_decade = 0.5;
  // Ray sampling of the triangle's area (about 100 rays across it) and the cos^2 fall-off over its face.
  constexpr double kAbsoluteTolerance_db = 0.5;
  const double ranges[] = {5.0, 10.0, 20.0, 50.0};
  test::ScratchDir dir("r4");
  std::vector<double> lx, ly;
  const double area = 0.5 * 0.5 / 2;
  for (double r : ranges) {
    TraceOptions to;
    const double subtended_deg = 0.5 / r * 180 / kPi;
    to.azimuth_fov_deg = to.elevation_fov_deg = 1.5 * subtended_deg;
    to.ray_spacing_deg = subtended_deg / 100;
    to.merge_resolution_fraction = 100;  // one scatterer for the whole facet
    to.merge_range_m = 100;
    Clean c = simulate_clean(single_facet_scene(dir, r, "r" + std::to_string(static_cast<int>(r)) + ".gltf"), cfg, 0.0, to);
    ASSERT_EQ(c.paths.size(), 1u) << "range " << r;
    RangeDopplerProcessor proc(cfg);
    Array2<float> p = test::rd_power(proc.process(c.adc));
    test::Peak pk = test::find_peak(p);
    EXPECT_NEAR(pk.range_bin, r / cfg.range_resolution_m(), kBinTolerance);
    lx.push_back(std::log10(r));
    ly.push_back(10 * std::log10(test::peak_energy(p, pk)));
    const double lambda = cfg.wavelength_m();
    const double gain = std::pow(10.0, (cfg.antenna.tx_gain_dbi + cfg.antenna.rx_gain_dbi) / 10);
    const double pt = std::pow(10.0, (cfg.hardware.tx_power_dbm - 30) / 10);
    const double expected = pt * gain * lambda * lambda * 4 * area / (std::pow(4 * kPi, 3) * std::pow(r, 4));
    EXPECT_NEAR(10 * std::log10(c.paths[0].power_w / expected), 0.0, kAbsoluteTolerance_db) << "range " << r;
  }
  // Least-squares slope of dB against log10(range).
  double mx = 0, my = 0;
  const double count = static_cast<double>(lx.size());
  for (std::size_t i = 0; i < lx.size(); ++i) mx += lx[i] / count, my += ly[i] / count;
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < lx.size(); ++i) sxy += (lx[i] - mx) * (ly[i] - my), sxx += (lx[i] - mx) * (lx[i] - mx);
  EXPECT_NEAR(sxy / sxx, -40.0, kSlopeTolerance_db_per_decade);
}

TEST(Geometry, TwoReflectorsComeOutAtTheirOwnAngles) {
  RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  struct T {
    double range, az;
  };
  const T targets[] = {{12.0, -25 * kDeg}, {22.0, 15 * kDeg}};
  test::GltfBuilder b;
  int mat = b.material("plate", lambertian());
  for (const T& t : targets) {
    auto u = test::direction(t.az, 0);
    b.node("plate", b.plate(0.5, 0.5, mat), {u[0] * t.range, u[1] * t.range, u[2] * t.range}, test::facing({-u[0], -u[1], -u[2]}));
  }
  b.node("radar");
  test::ScratchDir dir("two");
  b.write(dir.file("two.gltf"));
  Clean c = simulate_clean(dir.file("two.gltf"), cfg, 0.0);
  RangeDopplerProcessor proc(cfg);
  RangeDopplerCube rd = proc.process(c.adc);
  Array2<float> p = test::rd_power(rd);
  for (const T& t : targets) {
    const int bin = static_cast<int>(std::lround(t.range / cfg.range_resolution_m()));
    test::Peak pk = test::find_peak(p, bin - 3, bin + 4);
    EXPECT_NEAR(pk.range_bin, bin, kBinTolerance);
    EXPECT_EQ(pk.doppler_bin, cfg.waveform.chirp_loops_per_frame / 2);
    EXPECT_NEAR(test::ula_azimuth(rd, cfg, pk.range_bin, pk.doppler_bin), t.az, kAzimuthTolerance_rad) << "target at " << t.range;
  }
}

// A corner reflector above a smooth ground plane: besides the direct echo at R_d, the path radar -> ground ->
// corner -> ground -> radar shows the mirror image of the corner at R_g = |corner - image of the radar|.
TEST(Geometry, GroundPlaneCreatesTheMultipathImageAtItsRange) {
  RadarConfig cfg = load_radar_config(test::preset("awr1843-usrr"));
  const double h = 1.0, d = 6.0;
  const double r_direct = d, r_image = std::sqrt(d * d + 4 * h * h);
  auto scene = [&](bool ground) {
    test::GltfBuilder b;
    int metal = b.material("corner", json{{"radar_material", "metal"}, {"roughness", 0.02}, {"specular_lobe_deg", 3.0}});
    b.node("corner", b.trihedral({0, 0, 1}, 0.3, metal), {0, h, -d});
    if (ground) b.node("ground", b.ground(30, metal));
    b.node("radar", -1, {0, h, 0});
    return b;
  };
  test::ScratchDir dir("ground");
  TraceOptions to;
  to.max_bounces = 5;  // ground, three faces of the corner, ground
  to.azimuth_fov_deg = 20;
  to.ray_spacing_deg = 0.1;
  auto with = scene(true);
  with.write(dir.file("with.gltf"));
  auto without = scene(false);
  without.write(dir.file("without.gltf"));
  Clean a = simulate_clean(dir.file("with.gltf"), cfg, 0.0, to);
  Clean n = simulate_clean(dir.file("without.gltf"), cfg, 0.0, to);
  RangeDopplerProcessor proc(cfg);
  Array2<float> pa = test::rd_power(proc.process(a.adc)), pn = test::rd_power(proc.process(n.adc));
  const int bin_direct = static_cast<int>(std::lround(r_direct / cfg.range_resolution_m()));
  const int bin_image = static_cast<int>(std::lround(r_image / cfg.range_resolution_m()));
  test::Peak direct = test::find_peak(pa, bin_direct - 2, bin_direct + 3);
  test::Peak image = test::find_peak(pa, bin_image - 2, bin_image + 3);
  const int zero = cfg.waveform.chirp_loops_per_frame / 2;
  EXPECT_NEAR(direct.range_bin, bin_direct, kBinTolerance);
  EXPECT_NEAR(image.range_bin, bin_image, kBinTolerance);
  // The image is a real peak: strong relative to the direct echo, absent without the ground.
  constexpr double kImageWithin_db = 15.0;   // two ground reflections and an off-axis corner cost a few dB
  constexpr double kAbsentBelow_db = 20.0;   // without the ground the image bin holds only sidelobes
  EXPECT_GT(10 * std::log10(image.power / direct.power), -kImageWithin_db);
  EXPECT_GT(10 * std::log10(image.power / pn(static_cast<std::size_t>(image.range_bin), static_cast<std::size_t>(zero))), kAbsentBelow_db);
  bool found = false;
  for (const Path& p : a.paths)
    if (p.bounces == 5 && std::abs(p.length_m - 2 * r_image) < cfg.range_resolution_m()) found = true;
  EXPECT_TRUE(found) << "a five-bounce path of length 2 R_image";
}

// Velocities come from the animation: a CUBICSPLINE actor (speed changing in time) and a moving radar.
TEST(Geometry, AnimatedActorAndRadarGiveTheirDoppler) {
  RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  const int zero = cfg.waveform.chirp_loops_per_frame / 2;
  // Actor: z(t) = -(10 + 1 t + 1.5 t^2) over [0, 2] (receding, 1 m/s at t=0, 4 m/s at t=1), written as a
  // Hermite spline with tangents dz/dt, which reproduces a quadratic exactly.
  {
    test::GltfBuilder b;
    int mat = b.material("plate", lambertian());
    int plate = b.node("actor", b.plate(0.5, 0.5, mat), {0, 0, -10}, {0, 0, 0, 1}, json{{"class", "car"}});
    auto z = [](double t) { return -(10 + t + 1.5 * t * t); };
    auto dz = [](double t) { return -(1 + 3 * t); };
    std::vector<float> values;
    for (double t : {0.0, 2.0})
      for (float v : {0.0f, 0.0f, static_cast<float>(dz(t)), 0.0f, 0.0f, static_cast<float>(z(t)), 0.0f, 0.0f, static_cast<float>(dz(t))})
        values.push_back(v);
    b.animate(plate, "translation", {0.0f, 2.0f}, values, "CUBICSPLINE");
    b.node("radar");
    test::ScratchDir dir("actor");
    b.write(dir.file("actor.gltf"));
    const double t = 1.0, v = 1 + 3 * t;
    Clean c = simulate_clean(dir.file("actor.gltf"), cfg, t);
    test::Peak pk = test::find_peak(test::rd_power(RangeDopplerProcessor(cfg).process(c.adc)));
    EXPECT_NEAR(pk.doppler_bin, zero + v / cfg.velocity_resolution_mps(), kBinTolerance);
    EXPECT_NEAR(pk.range_bin, -z(t) / cfg.range_resolution_m(), kBinTolerance);
    Scene scene = Scene::load(dir.file("actor.gltf"));
    auto states = scene.object_states(t);
    ASSERT_EQ(states.size(), 1u);
    EXPECT_NEAR(states[0].velocity_mps[2], dz(t), 1e-9);
  }
  // Radar driving toward a static plate at 3 m/s: the plate approaches, negative Doppler.
  {
    test::GltfBuilder b;
    int mat = b.material("plate", lambertian());
    b.node("plate", b.plate(0.5, 0.5, mat), {0, 0, -20});
    int radar = b.node("radar");
    b.animate(radar, "translation", {0.0f, 4.0f}, {0, 0, 0, 0, 0, -12});
    test::ScratchDir dir("ego");
    b.write(dir.file("ego.gltf"));
    const double t = 2.0, v = -3.0;
    Clean c = simulate_clean(dir.file("ego.gltf"), cfg, t);
    test::Peak pk = test::find_peak(test::rd_power(RangeDopplerProcessor(cfg).process(c.adc)));
    EXPECT_NEAR(pk.doppler_bin, zero + v / cfg.velocity_resolution_mps(), kBinTolerance);
    EXPECT_NEAR(pk.range_bin, (20 - 3 * t) / cfg.range_resolution_m(), kBinTolerance);
    Scene scene = Scene::load(dir.file("ego.gltf"));
    EXPECT_NEAR(scene.radar_pose(t).velocity_mps[2], -3.0, 1e-9);
  }
}

}  // namespace
}  // namespace r2s2::sim
