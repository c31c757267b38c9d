#pragma once
// Propagation: rays from the radar over its field of view, specular bounces, and the scattered power of
// every path from the radar equation. Equations: docs/sim.md.
#include <array>
#include <complex>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "r2s2/core/radar_config.h"
#include "r2s2/sim/scene.h"

namespace r2s2::sim {

// Documented limits, checked before anything is allocated (docs/reliability.md). Raise them here and rebuild.
inline constexpr double kMaxPrimaryRays = 134217728.0;        // 2^27 primary rays per frame (ray_spacing_deg)
inline constexpr std::int64_t kMaxCameraPixels = 67108864;    // 2^26 pixels (8192 x 8192) per camera image
inline constexpr int kMaxBounces = 8;                          // surface interactions per path (max_bounces)

struct TraceOptions {
  double ray_spacing_deg = 0.0;      // deg, angular step between primary rays in azimuth and elevation; 0 = half the
                                     // direction cell at boresight, clamped to [0.05, 0.5] (0.5 for paper-16ch)
  double azimuth_fov_deg = 0.0;      // deg, full azimuth width of the ray fan; 0 = the antenna's azimuth FOV
  double elevation_fov_deg = 0.0;    // deg, full elevation width; 0 = the antenna's elevation FOV
  double azimuth_centre_deg = 0.0;   // deg, azimuth of the fan's centre in the radar frame; default 0
  double elevation_centre_deg = 0.0; // deg, elevation of the fan's centre; default 0
  bool jitter = true;                // move each ray to a random point of its cell (seeded per frame); default on
  int max_bounces = 3;               // surface interactions per path, 1 = single-bounce echoes only; default 3
  // Returns of one facet chain merge into one scatterer per cell of (range, direction). Direction cells are
  // in direction cosines (u_x, u_y) of the departure, sized merge_resolution_fraction x lambda / aperture of
  // the virtual array along x and y (one cell for a dimension without aperture, which cannot resolve it).
  double merge_resolution_fraction = 0.25;  // of the array's angular resolution; default 0.25
  double merge_range_m = 0.0;        // m, range cell for merging; 0 = the radar's range resolution
  bool merge_cells = true;           // then combine paths of different facets that share a range, Doppler and angle
                                     // cell (range x half the velocity resolution x direction cells) coherently
                                     // at the band centre; default on
  double min_range_m = 0.05;         // m, rays start this far out (skips the radome); default 0.05
  double max_range_m = 0.0;          // m, paths whose half length exceeds this are dropped (the IF filter);
                                     // 0 = the radar's maximum range
  double min_specular_fraction = 1e-6;  // specular chains stop once their remaining power fraction is below this
  bool reciprocal_paths = true;      // add the reverse of each multi-bounce path (its diffuse part); default on
  double cull_below_noise_db = 10.0; // dB, drop paths that stay this far below the noise even after coherent
                                     // integration over samples, chirps and virtual channels; default 10
  int threads = 0;                   // worker threads; 0 = all cores
};

// One propagation path Tx -> surface(s) -> Rx, at the frame start time.
struct Path {
  double length_m = 0.0;          // m, total length Tx -> ... -> Rx (2 R for a direct echo)
  double length_rate_mps = 0.0;   // m/s, d(length)/dt (2 x radial velocity for a direct echo; positive receding)
  Vec3 departure{0, 0, -1};       // unit vector in the radar frame along which the wave leaves the Tx
  Vec3 arrival{0, 0, -1};         // unit vector in the radar frame from the Rx toward the last surface point
  std::complex<double> amplitude_v{0, 0};  // V, complex peak amplitude at the antenna port before receiver gain
                                           // (carrier and delay phases excluded: synthesis adds them)
  int bounces = 1;                // surface interactions
  int object_id = 0;              // object of the last surface point (0 = none)
  int material = -1;              // index into Scene::materials() of the last surface point
  double incidence_rad = 0.0;     // incidence angle at the last surface point (power-weighted over merged rays)
  double power_w = 0.0;           // W, received power at the antenna port
  bool reciprocal = false;        // the reverse of a traced multi-bounce path
  double range_m() const { return 0.5 * length_m; }              // monostatic-equivalent range
  double radial_velocity_mps() const { return 0.5 * length_rate_mps; }
};

struct TraceSummary {
  std::size_t rays = 0;           // primary rays cast
  std::size_t ray_queries = 0;    // all closest-hit and occlusion queries
  std::size_t returns = 0;        // returns before merging
  std::size_t paths = 0;          // paths after merging, reciprocals and culling
  std::size_t culled = 0;         // paths dropped as far below the noise
  double seconds = 0.0;           // wall time of trace()
};

// Camera render from the camera node (or the radar): colour, depth and object id per pixel.
struct CameraOptions {
  int width = 640;              // pixels; default 640
  int height = 360;             // pixels; default 360
  double vertical_fov_deg = 0;  // deg; 0 = the camera node's glTF yfov, or the radar's elevation FOV x 2
};

struct CameraImage {
  int width = 0, height = 0;
  std::vector<float> rgb;        // linear RGB, 3 per pixel, row 0 = top
  std::vector<float> depth_m;    // distance along the pixel's ray; +inf where nothing is hit
  std::vector<float> object_id;  // SceneObject::id, 0 = none (float so it shares the EXR with the rest)
};

// Holds the scene's BVHs (built once) and traces frames. One Tracer per thread of frames; trace() and
// render() use `threads` workers inside.
class Tracer {
 public:
  explicit Tracer(const Scene& scene);
  ~Tracer();
  Tracer(const Tracer&) = delete;
  Tracer& operator=(const Tracer&) = delete;

  // Paths at `time_s` (the frame's first chirp), sorted deterministically. `seed` drives the ray jitter
  // and nothing else, so results never depend on the thread count.
  std::vector<Path> trace(const RadarConfig& radar, double time_s, const TraceOptions& options, std::uint64_t seed,
                          TraceSummary* summary = nullptr);
  CameraImage render(double time_s, const CameraOptions& options, int threads = 0);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Hash-based random stream helpers shared by the simulator (splitmix64).
std::uint64_t mix_seed(std::uint64_t a, std::uint64_t b);

}  // namespace r2s2::sim
