// Propagation and scattering (docs/sim.md, "Propagation"): primary rays over the field of view, specular
// chains up to max_bounces, a connection back to the radar from every surface point (shadow-tested), the
// radar equation per ray tube, and merging by facet chain and cell.
#include "r2s2/sim/trace.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "r2s2/core/constants.h"
#include "r2s2/core/error.h"
#include "r2s2/core/parallel.h"
#include "ray_engine.h"
#include "scene_impl.h"

namespace r2s2::sim {

using detail::Affine;
using detail::M3;
using detail::V3;

std::uint64_t mix_seed(std::uint64_t a, std::uint64_t b) {
  auto splitmix = [](std::uint64_t x) {
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
  };
  return splitmix(a ^ splitmix(b));
}

namespace {

constexpr double kBoltzmann = 1.380649e-23;  // J/K
constexpr double kNoiseTemperature = 290.0;  // K, standard reference temperature of kTBF
constexpr double kEpsilon0 = 8.8541878128e-12;  // F/m
// Secondary rays start this far off the surface (along its normal) so they do not re-hit it; well below
// any facet size and any range cell.
constexpr double kSurfaceOffset_m = 1e-4;

double uniform01(std::uint64_t h) { return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0); }

struct Key {
  std::array<std::uint64_t, kMaxBounces> chain{};
  int length = 0;
  int cx = 0, cy = 0, range = 0;  // direction cells (u_x, u_y) of the departure and the range cell
  bool operator<(const Key& o) const {
    if (length != o.length) return length < o.length;
    for (int i = 0; i < length; ++i)
      if (chain[i] != o.chain[i]) return chain[i] < o.chain[i];
    if (cx != o.cx) return cx < o.cx;
    if (cy != o.cy) return cy < o.cy;
    return range < o.range;
  }
  bool operator==(const Key& o) const { return !(*this < o) && !(o < *this); }
  std::uint64_t hash() const {
    std::uint64_t h = mix_seed(static_cast<std::uint64_t>(length), 0x5eed);
    for (int i = 0; i < length; ++i) h = mix_seed(h, chain[i]);
    h = mix_seed(h, static_cast<std::uint64_t>(static_cast<std::uint32_t>(cx)));
    h = mix_seed(h, static_cast<std::uint64_t>(static_cast<std::uint32_t>(cy)));
    return mix_seed(h, static_cast<std::uint64_t>(static_cast<std::uint32_t>(range)));
  }
};

// One return before merging.
struct Sample {
  Key key;
  double p_spec = 0, p_diff = 0;  // W
  double length = 0, rate = 0;
  V3 dep, arr;                    // radar frame
  std::complex<double> spec_phase{1, 0};  // unit phasor of the reflection coefficients (conjugated, see docs)
  int object = 0, material = -1, bounces = 1;
  double incidence = 0;
};

// Polarisation-averaged Fresnel reflection of a half space with complex permittivity eps.
struct Fresnel {
  double power = 0;                // |Gamma|^2 averaged over s and p
  std::complex<double> phase{1, 0};  // unit phasor of (Gamma_s + Gamma_p) / 2 (both equal at normal incidence)
};
Fresnel fresnel(std::complex<double> eps, double cos_i) {
  const double sin2 = std::max(0.0, 1.0 - cos_i * cos_i);
  const std::complex<double> root = std::sqrt(eps - sin2);
  const std::complex<double> gs = (cos_i - root) / (cos_i + root);
  // Sign chosen so that Gamma_p = Gamma_s at normal incidence.
  const std::complex<double> gp = -(eps * cos_i - root) / (eps * cos_i + root);
  Fresnel f;
  f.power = 0.5 * (std::norm(gs) + std::norm(gp));
  std::complex<double> sum = gs + gp;
  double mag = std::abs(sum);
  f.phase = mag > 1e-12 ? sum / mag : (std::abs(gs) > 0 ? gs / std::abs(gs) : std::complex<double>(1, 0));
  return f;
}

struct MaterialConsts {
  std::complex<double> eps;
  double roughness = 0;
  double lobe_rad = 0;
};

V3 direction_of(double az, double el) { return {std::sin(az) * std::cos(el), std::sin(el), -std::cos(az) * std::cos(el)}; }
void angles_of(V3 u, double& az, double& el) {
  az = std::atan2(u.x, -u.z);
  el = std::asin(std::max(-1.0, std::min(1.0, u.y)));
}

void check_trace_options(const TraceOptions& opt, double time_s) {
  if (!(opt.ray_spacing_deg >= 0)) throw Error("trace: ray_spacing_deg must be non-negative (0 = automatic)");
  if (opt.max_bounces < 1 || opt.max_bounces > kMaxBounces)
    throw Error("trace: max_bounces must be between 1 and " + std::to_string(kMaxBounces));
  if (!(opt.merge_resolution_fraction > 0)) throw Error("trace: merge_resolution_fraction must be positive");
  if (!std::isfinite(time_s)) throw Error("trace: time must be finite");
}

// A node scaled to zero (on itself or a parent) has no orientation: tracing from it would cast NaN rays and
// silently return nothing.
void check_frame_transform(const Affine& world, const Scene::Impl& s, const std::string& node_name) {
  const double det = detail::determinant(world.a);
  if (!(std::abs(det) > 1e-18))
    throw Error(s.data.source + ": node '" + node_name + "' has a singular world transform (determinant " +
                std::to_string(det) + ", a zero scale on it or a parent at this time); the radar and camera "
                "nodes need a non-zero scale on every axis");
}

// Direction cells (direction cosines u_x, u_y) of the merge. Cells are centred on boresight, so a target there
// never straddles a cell edge.
struct DirectionCells {
  double ux = 2.0, uy = 2.0;
  int x(V3 u) const { return static_cast<int>(std::floor(u.x / ux + 0.5)); }
  int y(V3 u) const { return static_cast<int>(std::floor(u.y / uy + 0.5)); }
};

// A fraction of lambda / aperture per axis; 2 (one cell) without aperture.
DirectionCells direction_cells(const RadarConfig& radar, const TraceOptions& opt) {
  DirectionCells cells;
  double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
  for (const VirtualChannel& v : radar.virtual_array())
    for (int a = 0; a < 2; ++a) {
      lo[a] = std::min(lo[a], v.position_m[a]);
      hi[a] = std::max(hi[a], v.position_m[a]);
    }
  const UniformLine ula = radar.azimuth_ula();
  const double pitch = ula.spacing_m > 0 ? ula.spacing_m : 0.5 * radar.wavelength_m();
  for (int a = 0; a < 2; ++a) {
    // Aperture of an array of elements spanning [lo, hi] with pitch p is (hi - lo) + p.
    const double extent = hi[a] - lo[a];
    if (extent > 1e-6) (a == 0 ? cells.ux : cells.uy) = opt.merge_resolution_fraction * radar.wavelength_m() / (extent + pitch);
  }
  return cells;
}

// The primary-ray fan in the radar frame: n_az x n_el cells of d_az x d_el (rad), the first at (az0, el0).
struct RayGrid {
  int n_az = 1, n_el = 1;
  double d_az = 0, d_el = 0;
  double az0 = 0, el0 = 0;
};

// By default the ray spacing is half the smaller direction cell (at boresight), between 0.05 and 0.5 degrees,
// so every cell gets several rays.
RayGrid ray_grid(const RadarConfig& radar, const TraceOptions& opt, const DirectionCells& cells) {
  const double deg = kPi / 180.0;
  const double fov_az = (opt.azimuth_fov_deg > 0 ? opt.azimuth_fov_deg : radar.antenna.azimuth_fov_deg) * deg;
  const double fov_el = (opt.elevation_fov_deg > 0 ? opt.elevation_fov_deg : radar.antenna.elevation_fov_deg) * deg;
  double spacing = opt.ray_spacing_deg * deg;
  if (!(spacing > 0)) spacing = std::max(0.05 * deg, std::min(0.5 * deg, 0.5 * std::asin(std::min(1.0, std::min(cells.ux, cells.uy)))));
  // Counted in double first: a tiny spacing would overflow int (and then trace nothing).
  const double n_az = std::max(1.0, std::ceil(fov_az / spacing - 1e-9)), n_el = std::max(1.0, std::ceil(fov_el / spacing - 1e-9));
  if (!(n_az * n_el <= kMaxPrimaryRays))
    throw Error("trace: ray_spacing_deg " + std::to_string(spacing / deg) + " gives " + std::to_string(n_az) + " x " +
                std::to_string(n_el) + " primary rays, over the limit of " + std::to_string(static_cast<long long>(kMaxPrimaryRays)) +
                " per frame (kMaxPrimaryRays in sim/trace.h); use a larger spacing or a narrower fan");
  RayGrid grid;
  grid.n_az = static_cast<int>(n_az);
  grid.n_el = static_cast<int>(n_el);
  grid.d_az = fov_az / grid.n_az;
  grid.d_el = fov_el / grid.n_el;
  grid.az0 = opt.azimuth_centre_deg * deg - 0.5 * fov_az;
  grid.el0 = opt.elevation_centre_deg * deg - 0.5 * fov_el;
  return grid;
}

// What every ray of one trace() call shares: the options, the fan, the radar's pose and the radar
// equation's constants.
struct TraceSetup {
  const RadarConfig* radar = nullptr;
  const TraceOptions* opt = nullptr;
  std::uint64_t seed = 0;
  double max_range = 0, merge_range = 0;
  DirectionCells cells;
  RayGrid grid;
  M3 rot, rot_t;              // radar frame -> world and back
  V3 origin, radar_velocity;  // world position and velocity of the phase centre
  double gt0 = 0, gr0 = 0;    // peak Tx and Rx gains (linear)
  double radar_constant = 0;  // Pt lambda^2 / (4 pi)^3
  std::vector<MaterialConsts> mats;  // per entry of Scene::materials()

  // Element pattern toward a direction of the radar frame.
  double gain(V3 u_radar) const {
    double az, el;
    angles_of(u_radar, az, el);
    return radar->element_pattern(az, el);
  }
};

TraceSetup trace_setup(const RadarConfig& radar, const TraceOptions& opt, std::uint64_t seed, const Scene::Impl& s,
                       const detail::FrameTransforms& transforms) {
  const double deg = kPi / 180.0;
  TraceSetup ts;
  ts.radar = &radar;
  ts.opt = &opt;
  ts.seed = seed;
  ts.max_range = opt.max_range_m > 0 ? opt.max_range_m : radar.max_range_m();
  ts.merge_range = opt.merge_range_m > 0 ? opt.merge_range_m : radar.range_resolution_m();
  ts.cells = direction_cells(radar, opt);
  ts.grid = ray_grid(radar, opt, ts.cells);

  const Affine& rw = transforms.world[s.radar_node];
  check_frame_transform(rw, s, s.options.radar_node);
  ts.rot = detail::orthonormalized(rw.a);
  ts.rot_t = detail::transpose(ts.rot);
  ts.origin = rw.b;
  ts.radar_velocity = transforms.world_rate[s.radar_node].b;

  const double lambda = radar.wavelength_m();
  const double pt = dbm_to_watt(radar.hardware.tx_power_dbm);
  ts.gt0 = std::pow(10.0, radar.antenna.tx_gain_dbi / 10.0);
  ts.gr0 = std::pow(10.0, radar.antenna.rx_gain_dbi / 10.0);
  ts.radar_constant = pt * lambda * lambda / std::pow(4 * kPi, 3);
  const double omega = 2 * kPi * radar.centre_frequency_hz();
  for (const RadarMaterial& m : s.materials)
    ts.mats.push_back({std::complex<double>(m.relative_permittivity, -m.conductivity_s_per_m / (omega * kEpsilon0)),
                       m.roughness, m.specular_lobe_deg * deg});
  return ts;
}

// Embree's packet of up to 16 coherent primary rays of one elevation row.
constexpr int kPacket = 16;
struct RayPacket {
  int count = 0;
  double org[kPacket][3], dir[kPacket][3];  // world
  double solid[kPacket];                    // solid angle of each ray's cell
  V3 dep[kPacket];                          // departure direction, radar frame
  detail::RayHit hit[kPacket];
};

// Aims the packet at azimuth cells [a0, a0 + count) of elevation row `row`, each ray at a random point of its
// cell when jitter is on (seeded per frame), else at the cell's centre.
void aim_primary_rays(const TraceSetup& ts, std::size_t row, int a0, RayPacket& packet) {
  const RayGrid& grid = ts.grid;
  packet.count = std::min(kPacket, grid.n_az - a0);
  for (int k = 0; k < packet.count; ++k) {
    const int ia = a0 + k;
    double ja = 0.5, je = 0.5;
    if (ts.opt->jitter) {
      std::uint64_t h = mix_seed(mix_seed(ts.seed, row), static_cast<std::uint64_t>(ia));
      ja = uniform01(h);
      je = uniform01(mix_seed(h, 1));
    }
    const double az = grid.az0 + (ia + ja) * grid.d_az, el = grid.el0 + (static_cast<double>(row) + je) * grid.d_el;
    const V3 u = direction_of(az, el);
    packet.dep[k] = u;
    const V3 d = ts.rot * u;
    for (int c = 0; c < 3; ++c) {
      packet.org[k][c] = ts.origin[c];
      packet.dir[k][c] = d[c];
    }
    packet.solid[k] = grid.d_az * (std::sin(grid.el0 + (static_cast<double>(row) + 1) * grid.d_el) -
                                   std::sin(grid.el0 + static_cast<double>(row) * grid.d_el));
  }
}

// A specular chain in flight: the primary ray it started as and where its next segment starts.
struct Chain {
  V3 u_dep;         // departure direction, radar frame
  double gt = 0;    // Tx gain toward u_dep
  double solid = 0; // solid angle of the primary ray's cell
  V3 org, dir;      // next segment, world
  V3 prev_velocity; // velocity of the segment's start point
  double unfolded = 0, length = 0, rate = 0;
  double fraction = 1;  // power fraction the chain still carries
  std::complex<double> phase{1, 0};  // product of the reflection phasors so far
  Key key;
};

// The surface point of a chain's latest bounce.
struct Bounce {
  int index = 1;  // 1 = the primary ray's hit
  V3 p, n;        // point and normal facing the incoming ray (surfaces are two-sided), world
  V3 velocity;    // of the surface point
  V3 mirror;      // specular direction
  double cos_i = 1;
  const MaterialConsts* mc = nullptr;
  Fresnel fr;
  int material = -1, object = 0;
};

// The sample of a bounce that the radar sees along s_dir at distance ret.
Sample radar_return(const TraceSetup& ts, const Chain& ch, const Bounce& b, V3 s_dir, double ret, double cos_s, V3 u_arr,
                    double gr) {
  const double area = ch.solid * ch.unfolded * ch.unfolded / b.cos_i;
  const double psi = std::acos(std::max(-1.0, std::min(1.0, dot(b.mirror, s_dir))));
  const double w = b.mc->lobe_rad;
  const double lobe = std::exp(-psi * psi / (2 * w * w)) / (2 * kPi * w * w);
  const double sigma_spec = 4 * kPi * (1 - b.mc->roughness) * b.fr.power * b.cos_i * lobe * area;
  const double sigma_diff = 4 * b.mc->roughness * b.fr.power * b.cos_i * cos_s * area;
  const double common = ts.radar_constant * ch.gt * gr * ch.fraction / (ch.unfolded * ch.unfolded * ret * ret);
  Sample smp;
  smp.key = ch.key;
  smp.p_spec = common * sigma_spec;
  smp.p_diff = common * sigma_diff;
  smp.length = ch.length + ret;
  smp.rate = ch.rate + dot(ts.radar_velocity - b.velocity, s_dir);
  smp.dep = ch.u_dep;
  smp.arr = u_arr;
  smp.spec_phase = std::conj(ch.phase * b.fr.phase);
  smp.object = b.object;
  smp.material = b.material;
  smp.bounces = b.index;
  smp.incidence = std::acos(std::min(1.0, b.cos_i));
  smp.key.cx = ts.cells.x(ch.u_dep);
  smp.key.cy = ts.cells.y(ch.u_dep);
  smp.key.range = static_cast<int>(std::floor(0.5 * smp.length / ts.merge_range));
  return smp;
}

// Every row's samples in row order.
std::vector<Sample> concatenate_rows(const std::vector<std::vector<Sample>>& rows) {
  std::vector<Sample> all;
  for (const std::vector<Sample>& row : rows) all.insert(all.end(), row.begin(), row.end());
  return all;
}

// Paths below this power stay cull_below_noise_db under the noise even after coherent integration.
double cull_power(const RadarConfig& radar, const TraceOptions& opt) {
  const double noise_per_sample =
      kBoltzmann * kNoiseTemperature * std::pow(10.0, radar.hardware.noise_figure_db / 10.0) * radar.waveform.sample_rate_hz;
  // Coherent integration gain over samples, chirps and virtual channels.
  const double coherent_gain = static_cast<double>(radar.waveform.samples_per_chirp) * radar.waveform.chirp_loops_per_frame *
                               radar.num_virtual_channels();
  return noise_per_sample / coherent_gain * std::pow(10.0, -opt.cull_below_noise_db / 10.0);
}

// Facet merge: one path per key (facet chain, departure cell, range cell), and with reciprocal paths the
// reverse of each multi-bounce path's diffuse part.
std::vector<Path> merge_by_facet(const std::vector<Sample>& all, const TraceOptions& opt, double r_sys) {
  std::vector<std::size_t> order(all.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return all[a].key < all[b].key; });
  std::vector<Path> merged;
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    double ps = 0, pd = 0, wl = 0, wr = 0, wi = 0;
    V3 dep, arr;
    std::complex<double> phase_sum(0, 0);
    const Sample* strongest = &all[order[i]];
    while (j < order.size() && all[order[j]].key == all[order[i]].key) {
      const Sample& x = all[order[j]];
      const double p = x.p_spec + x.p_diff;
      ps += x.p_spec;
      pd += x.p_diff;
      wl += p * x.length;
      wr += p * x.rate;
      wi += p * x.incidence;
      dep += p * x.dep;
      arr += p * x.arr;
      phase_sum += x.p_spec * x.spec_phase;
      if (p > strongest->p_spec + strongest->p_diff) strongest = &x;
      ++j;
    }
    const double p = ps + pd;
    const Key& key = all[order[i]].key;
    i = j;
    Path path;
    path.length_m = wl / p;
    path.length_rate_mps = wr / p;
    path.departure = detail::normalized(dep).arr();
    path.arrival = detail::normalized(arr).arr();
    path.bounces = strongest->bounces;
    path.object_id = strongest->object;
    path.material = strongest->material;
    path.incidence_rad = wi / p;
    path.power_w = p;
    // Diffuse power is fully developed speckle: a circular Gaussian factor of unit mean power, fixed by the
    // key (the same surface patch gives the same speckle from frame to frame).
    const std::uint64_t h = key.hash();
    const double u1 = (static_cast<double>(h >> 11) + 1.0) / 9007199254740993.0, u2 = uniform01(mix_seed(h, 7));
    const std::complex<double> speckle = std::polar(std::sqrt(-std::log(u1)), 2 * kPi * u2);
    const std::complex<double> spec_unit = std::abs(phase_sum) > 0 ? phase_sum / std::abs(phase_sum) : std::complex<double>(1, 0);
    const std::complex<double> diffuse = std::sqrt(2 * r_sys * pd) * speckle;
    path.amplitude_v = std::sqrt(2 * r_sys * ps) * spec_unit + diffuse;
    merged.push_back(path);
    if (opt.reciprocal_paths && path.bounces > 1 && pd > 0) {
      Path rev = path;
      std::swap(rev.departure, rev.arrival);
      rev.amplitude_v = diffuse;
      rev.power_w = pd;
      rev.reciprocal = true;
      merged.push_back(rev);
    }
  }
  return merged;
}

// Range, Doppler and angle cell of a path (range x half the velocity resolution x direction cells).
struct PathCell {
  std::array<int, 8> k;
  bool operator<(const PathCell& o) const { return k < o.k; }
  bool operator==(const PathCell& o) const { return k == o.k; }
};

// Cell merge: paths of different facets in one range, Doppler and angle cell add coherently, referred to
// the centre of the band (where their relative phase is exact).
std::vector<Path> merge_by_cell(const std::vector<Path>& merged, const RadarConfig& radar, const DirectionCells& dc,
                                double merge_range, double r_sys) {
  const double vel_cell = 0.5 * radar.velocity_resolution_mps();
  auto cell_of = [&](const Path& p) {
    PathCell c;
    // No bounce count or reciprocal flag: paths the radar cannot tell apart merge whatever their history.
    c.k = {0, static_cast<int>(std::floor(0.5 * p.length_m / merge_range)),
           static_cast<int>(std::floor(0.5 * p.length_rate_mps / vel_cell)), dc.x(V3(p.departure)), dc.y(V3(p.departure)),
           dc.x(V3(p.arrival)), dc.y(V3(p.arrival)), 0};
    return c;
  };
  std::vector<PathCell> cells(merged.size());
  std::vector<std::size_t> idx(merged.size());
  for (std::size_t i = 0; i < merged.size(); ++i) {
    cells[i] = cell_of(merged[i]);
    idx[i] = i;
  }
  std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return cells[a] < cells[b]; });
  const double k_centre = 2 * kPi * radar.centre_frequency_hz() / kSpeedOfLight;
  std::vector<Path> paths;
  for (std::size_t i = 0; i < idx.size();) {
    std::size_t j = i;
    double p = 0, wl = 0, wr = 0, wi = 0, strongest = -1;
    V3 dep, arr;
    Path out = merged[idx[i]];
    while (j < idx.size() && cells[idx[j]] == cells[idx[i]]) {
      const Path& x = merged[idx[j]];
      p += x.power_w;
      wl += x.power_w * x.length_m;
      wr += x.power_w * x.length_rate_mps;
      wi += x.power_w * x.incidence_rad;
      dep += x.power_w * V3(x.departure);
      arr += x.power_w * V3(x.arrival);
      if (x.power_w > strongest) {
        strongest = x.power_w;
        out.object_id = x.object_id;
        out.material = x.material;
        out.bounces = x.bounces;
        out.reciprocal = x.reciprocal;
      }
      ++j;
    }
    if (j - i > 1) {
      out.length_m = wl / p;
      out.length_rate_mps = wr / p;
      out.incidence_rad = wi / p;
      out.departure = detail::normalized(dep).arr();
      out.arrival = detail::normalized(arr).arr();
      std::complex<double> a(0, 0);
      for (std::size_t m = i; m < j; ++m) {
        const Path& x = merged[idx[m]];
        a += x.amplitude_v * std::polar(1.0, k_centre * (x.length_m - out.length_m));
      }
      out.amplitude_v = a;
      out.power_w = std::norm(a) / (2 * r_sys);
    }
    paths.push_back(out);
    i = j;
  }
  return paths;
}

// Drops the paths below cull_power; returns how many.
std::size_t cull_weak_paths(std::vector<Path>& paths, double cull_power) {
  std::size_t culled = 0;
  std::vector<Path> kept;
  for (const Path& p : paths) {
    if (p.power_w < cull_power) ++culled;
    else kept.push_back(p);
  }
  paths = std::move(kept);
  return culled;
}

}  // namespace

struct Tracer::Impl {
  const Scene* scene = nullptr;
  detail::RayEngine engine;
  struct GroupFrame {
    Affine world;
    M3 vel_a;  // v(p) = vel_a p + vel_b for points of the group, in world coordinates
    V3 vel_b;
  };
  std::vector<GroupFrame> frame;
  double prepared_time = std::numeric_limits<double>::quiet_NaN();
  detail::FrameTransforms transforms;

  void prepare(double t) {
    if (t == prepared_time) return;
    const Scene::Impl& s = scene->impl();
    transforms = s.evaluate(t);
    std::vector<std::array<float, 12>> xf(s.groups.size());
    frame.resize(s.groups.size());
    for (std::size_t g = 0; g < s.groups.size(); ++g) {
      GroupFrame& gf = frame[g];
      if (s.groups[g].node < 0) {
        gf.world = Affine{};
        gf.vel_a = M3::zero();
        gf.vel_b = V3(0, 0, 0);
      } else {
        const Affine& w = transforms.world[s.groups[g].node];
        const Affine& r = transforms.world_rate[s.groups[g].node];
        gf.world = w;
        // p = A x + b  =>  v = dA x + db = dA A^-1 (p - b) + db.
        gf.vel_a = r.a * detail::inverse(w.a);
        gf.vel_b = r.b - gf.vel_a * w.b;
      }
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) xf[g][i * 4 + j] = static_cast<float>(gf.world.a.m[i][j]);
        xf[g][i * 4 + 3] = static_cast<float>(gf.world.b[i]);
      }
    }
    engine.set_transforms(xf);
    prepared_time = t;
  }

  // World-space triangle of a hit (double precision from the group's vertices).
  void triangle(std::uint32_t group, std::uint32_t tri, V3& a, V3& b, V3& c) const {
    const detail::GeometryGroup& g = scene->impl().groups[group];
    const float* v = g.vertices.data();
    const std::uint32_t* ix = g.indices.data() + 3 * static_cast<std::size_t>(tri);
    auto vertex = [&](std::uint32_t k) { return frame[group].world.point(V3(v[3 * k], v[3 * k + 1], v[3 * k + 2])); };
    a = vertex(ix[0]);
    b = vertex(ix[1]);
    c = vertex(ix[2]);
  }

  // The steps of trace(); each returns the ray queries it made.
  std::size_t trace_row(const TraceSetup& ts, std::size_t row, std::vector<Sample>& out) const;
  std::size_t follow_chain(const TraceSetup& ts, Chain& ch, detail::RayHit h, std::vector<Sample>& out) const;
  Bounce bounce_at(const TraceSetup& ts, const detail::RayHit& h, int index, Chain& ch) const;
  std::size_t connect_to_radar(const TraceSetup& ts, const Chain& ch, const Bounce& b, std::vector<Sample>& out) const;
};

Tracer::Tracer(const Scene& scene) : impl_(std::make_unique<Impl>()) {
  impl_->scene = &scene;
  for (const auto& g : scene.impl().groups)
    impl_->engine.add_group(g.vertices.data(), g.vertices.size() / 3, g.indices.data(), g.triangle_count());
}
Tracer::~Tracer() = default;

// Primary rays of one elevation row, a packet at a time, each followed along its specular chain.
std::size_t Tracer::Impl::trace_row(const TraceSetup& ts, std::size_t row, std::vector<Sample>& out) const {
  RayPacket packet;
  std::size_t queries = 0;
  for (int a0 = 0; a0 < ts.grid.n_az; a0 += kPacket) {
    aim_primary_rays(ts, row, a0, packet);
    engine.intersect16(packet.count, packet.org, packet.dir, ts.opt->min_range_m, 2 * ts.max_range, packet.hit);
    queries += static_cast<std::size_t>(packet.count);
    for (int k = 0; k < packet.count; ++k) {
      const double gt = ts.gt0 * ts.gain(packet.dep[k]);
      if (gt <= 0) continue;
      Chain ch;
      ch.u_dep = packet.dep[k];
      ch.gt = gt;
      ch.solid = packet.solid[k];
      ch.org = ts.origin;
      ch.dir = V3(packet.dir[k][0], packet.dir[k][1], packet.dir[k][2]);
      ch.prev_velocity = ts.radar_velocity;
      queries += follow_chain(ts, ch, packet.hit[k], out);
    }
  }
  return queries;
}

// Up to max_bounces surfaces along the mirror directions, with a connection back to the radar from each;
// the chain stops once the power it carries drops below min_specular_fraction. `h` is the primary ray's hit.
std::size_t Tracer::Impl::follow_chain(const TraceSetup& ts, Chain& ch, detail::RayHit h, std::vector<Sample>& out) const {
  const TraceOptions& opt = *ts.opt;
  std::size_t queries = 0;
  for (int bounce = 1; bounce <= opt.max_bounces; ++bounce) {
    if (bounce > 1) {
      double o[3] = {ch.org.x, ch.org.y, ch.org.z}, dd[3] = {ch.dir.x, ch.dir.y, ch.dir.z};
      h = engine.intersect(o, dd, 0.0, 2 * ts.max_range - ch.unfolded);
      ++queries;
    }
    if (h.t < 0) break;
    const Bounce b = bounce_at(ts, h, bounce, ch);
    queries += connect_to_radar(ts, ch, b, out);
    // Specular continuation.
    ch.fraction *= (1 - b.mc->roughness) * b.fr.power;
    ch.phase *= b.fr.phase;
    if (ch.fraction < opt.min_specular_fraction) break;
    ch.org = b.p + kSurfaceOffset_m * b.n;
    ch.dir = b.mirror;
    ch.prev_velocity = b.velocity;
  }
  return queries;
}

// The surface point the chain's next segment hits, with the chain's length, rate and facet key extended
// to it. The distance is recomputed in double precision from the facet's plane.
Bounce Tracer::Impl::bounce_at(const TraceSetup& ts, const detail::RayHit& h, int index, Chain& ch) const {
  V3 a, b, c;
  triangle(h.group, h.triangle, a, b, c);
  V3 n = detail::normalized(detail::cross(b - a, c - a));
  double denom = dot(ch.dir, n);
  double t = std::abs(denom) > 1e-12 ? dot(a - ch.org, n) / denom : h.t;
  if (!(t > 0) || std::abs(t - h.t) > 1e-3 * (1 + h.t)) t = h.t;  // fall back on Embree's float distance
  Bounce bn;
  bn.index = index;
  bn.p = ch.org + t * ch.dir;
  ch.unfolded += t;
  ch.length += t;
  const auto& gf = frame[h.group];
  bn.velocity = gf.vel_a * bn.p + gf.vel_b;
  ch.rate += dot(bn.velocity - ch.prev_velocity, ch.dir);
  if (denom > 0) n = -n;  // face the incoming ray (surfaces are two-sided)
  bn.n = n;
  bn.cos_i = std::max(1e-6, -dot(ch.dir, n));
  const detail::GeometryGroup& grp = scene->impl().groups[h.group];
  bn.material = grp.triangle_material[h.triangle];
  bn.object = grp.triangle_object[h.triangle];
  bn.mc = &ts.mats[static_cast<std::size_t>(bn.material)];
  bn.fr = fresnel(bn.mc->eps, bn.cos_i);
  ch.key.chain[index - 1] = (static_cast<std::uint64_t>(h.group) << 32) | h.triangle;
  ch.key.length = index;
  bn.mirror = ch.dir - 2 * dot(ch.dir, n) * n;
  return bn;
}

// Connection from a bounce back to the radar: a sample when the point faces the radar within range and
// nothing shadows it (the primary ray already proves its first surface visible).
std::size_t Tracer::Impl::connect_to_radar(const TraceSetup& ts, const Chain& ch, const Bounce& b, std::vector<Sample>& out) const {
  const TraceOptions& opt = *ts.opt;
  V3 to_radar = ts.origin - b.p;
  const double ret = detail::norm(to_radar);
  const V3 s_dir = (1.0 / ret) * to_radar;
  const double cos_s = dot(s_dir, b.n);
  if (!(cos_s > 0 && ret > opt.min_range_m && 0.5 * (ch.length + ret) <= ts.max_range)) return 0;
  std::size_t queries = 0;
  bool visible = b.index == 1;
  if (!visible) {
    const V3 o = b.p + kSurfaceOffset_m * b.n;
    double oo[3] = {o.x, o.y, o.z}, dd[3] = {s_dir.x, s_dir.y, s_dir.z};
    visible = !engine.occluded(oo, dd, 0.0, ret - opt.min_range_m);
    ++queries;
  }
  const V3 u_arr = ts.rot_t * (-1.0 * s_dir);
  const double gr = ts.gr0 * ts.gain(u_arr);
  if (visible && gr > 0) {
    const Sample smp = radar_return(ts, ch, b, s_dir, ret, cos_s, u_arr, gr);
    if (smp.p_spec + smp.p_diff > 0) out.push_back(smp);
  }
  return queries;
}

std::vector<Path> Tracer::trace(const RadarConfig& radar, double time_s, const TraceOptions& opt, std::uint64_t seed,
                                TraceSummary* summary) {
  const auto t_start = std::chrono::steady_clock::now();
  check_trace_options(opt, time_s);
  Impl& im = *impl_;
  im.prepare(time_s);
  const TraceSetup ts = trace_setup(radar, opt, seed, im.scene->impl(), im.transforms);
  const RayGrid& grid = ts.grid;

  std::vector<std::vector<Sample>> rows(static_cast<std::size_t>(grid.n_el));
  std::vector<std::size_t> row_queries(static_cast<std::size_t>(grid.n_el), 0);
  parallel_for(static_cast<std::size_t>(grid.n_el), opt.threads, [&](std::size_t r0, std::size_t r1) {
    for (std::size_t row = r0; row < r1; ++row) row_queries[row] = im.trace_row(ts, row, rows[row]);
  });
  const std::vector<Sample> all = concatenate_rows(rows);
  std::size_t queries = 0;
  for (std::size_t q : row_queries) queries += q;

  const double r_sys = radar.hardware.system_impedance_ohm;
  std::vector<Path> merged = merge_by_facet(all, opt, r_sys);
  std::vector<Path> paths = opt.merge_cells ? merge_by_cell(merged, radar, ts.cells, ts.merge_range, r_sys) : std::move(merged);
  const std::size_t culled = cull_weak_paths(paths, cull_power(radar, opt));
  if (summary) {
    summary->rays = static_cast<std::size_t>(grid.n_az) * static_cast<std::size_t>(grid.n_el);
    summary->ray_queries = queries;
    summary->returns = all.size();
    summary->paths = paths.size();
    summary->culled = culled;
    summary->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  }
  return paths;
}

CameraImage Tracer::render(double time_s, const CameraOptions& opt, int threads) {
  if (opt.width < 1 || opt.height < 1) throw Error("camera: width and height must be positive");
  if (static_cast<std::int64_t>(opt.width) * opt.height > kMaxCameraPixels)
    throw Error("camera: " + std::to_string(opt.width) + " x " + std::to_string(opt.height) + " pixels is over the limit of " +
                std::to_string(kMaxCameraPixels) + " (kMaxCameraPixels in sim/trace.h)");
  Impl& im = *impl_;
  im.prepare(time_s);
  const Scene& scene = *im.scene;
  const Scene::Impl& s = scene.impl();
  const int node = s.camera_node >= 0 ? s.camera_node : s.radar_node;
  const Affine& cw = im.transforms.world[node];
  check_frame_transform(cw, s, s.camera_node >= 0 ? s.options.camera_node : s.options.radar_node);
  const M3 rot = detail::orthonormalized(cw.a);
  const V3 origin = cw.b;
  double yfov = opt.vertical_fov_deg * kPi / 180.0;
  if (!(yfov > 0)) yfov = scene.camera_yfov_rad();
  if (!(yfov > 0)) yfov = 60.0 * kPi / 180.0;
  const double tan_y = std::tan(0.5 * yfov), tan_x = tan_y * opt.width / opt.height;
  CameraImage img;
  img.width = opt.width;
  img.height = opt.height;
  const std::size_t np = static_cast<std::size_t>(opt.width) * static_cast<std::size_t>(opt.height);
  img.rgb.assign(3 * np, 0.0f);
  img.depth_m.assign(np, std::numeric_limits<float>::infinity());
  img.object_id.assign(np, 0.0f);
  const V3 light = detail::normalized(rot * V3(0.3, 0.8, 0.5));  // headlight from above and behind the camera
  const V3 sky(0.55, 0.65, 0.8);
  parallel_for(static_cast<std::size_t>(opt.height), threads, [&](std::size_t y0, std::size_t y1) {
    for (std::size_t y = y0; y < y1; ++y)
      for (int x = 0; x < opt.width; ++x) {
        const double px = (2.0 * (x + 0.5) / opt.width - 1.0) * tan_x;
        const double py = (1.0 - 2.0 * (static_cast<double>(y) + 0.5) / opt.height) * tan_y;
        const V3 d = detail::normalized(rot * V3(px, py, -1.0));
        double o[3] = {origin.x, origin.y, origin.z}, dd[3] = {d.x, d.y, d.z};
        detail::RayHit h = im.engine.intersect(o, dd, 0.01, 1e6);
        const std::size_t i = y * static_cast<std::size_t>(opt.width) + static_cast<std::size_t>(x);
        if (h.t < 0) {
          img.rgb[3 * i] = static_cast<float>(sky.x);
          img.rgb[3 * i + 1] = static_cast<float>(sky.y);
          img.rgb[3 * i + 2] = static_cast<float>(sky.z);
          continue;
        }
        V3 a, b, c;
        im.triangle(h.group, h.triangle, a, b, c);
        V3 n = detail::normalized(detail::cross(b - a, c - a));
        if (dot(n, d) > 0) n = -n;
        const detail::GeometryGroup& g = s.groups[h.group];
        const int gm = g.triangle_gltf_material[h.triangle];
        std::array<double, 4> base{0.7, 0.7, 0.7, 1};
        if (gm >= 0) base = s.data.materials[static_cast<std::size_t>(gm)].base_color;
        const double shade = 0.25 + 0.75 * std::max(0.0, dot(n, light));
        for (int k = 0; k < 3; ++k) img.rgb[3 * i + static_cast<std::size_t>(k)] = static_cast<float>(base[static_cast<std::size_t>(k)] * shade);
        img.depth_m[i] = h.t;
        img.object_id[i] = static_cast<float>(g.triangle_object[h.triangle]);
      }
  });
  return img;
}

}  // namespace r2s2::sim
