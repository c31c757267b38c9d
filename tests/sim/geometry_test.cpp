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
using test::kDeg;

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

}  // namespace
}  // namespace r2s2::sim
