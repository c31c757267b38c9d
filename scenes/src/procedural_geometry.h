#pragma once
// Private to the procedural scene generator: small vector maths, a portable random generator and a mesh
// builder for faceted convex parts (boxes, prisms, hexahedra, cylinders, frusta, spheres).
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include "r2s2/scenes/scene_description.h"
#include "r2s2/core/constants.h"

namespace r2s2::scenes::procgen {


struct V3 {
  double x = 0, y = 0, z = 0;
};
inline V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator*(V3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline V3 operator*(double s, V3 a) { return a * s; }
inline double dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V3 cross(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
inline double norm(V3 a) { return std::sqrt(dot(a, a)); }
inline V3 normalized(V3 a) { return a * (1.0 / norm(a)); }

// Deterministic on every platform (std:: distributions are not): splitmix64-seeded xoshiro256**.
class Rng {
 public:
  explicit Rng(std::uint64_t seed);
  // An independent stream for one part of the scene, so that changing, say, the traffic density leaves the
  // buildings of a seed unchanged.
  Rng fork(const std::string& tag) const;
  std::uint64_t next();
  double uniform();                          // [0, 1)
  double uniform(double lo, double hi);      // [lo, hi)
  int integer(int lo, int hi);               // [lo, hi], inclusive
  bool chance(double p);
  double normal(double mean, double sigma);  // Box-Muller
  template <class T>
  const T& pick(const std::vector<T>& v) { return v[static_cast<std::size_t>(integer(0, static_cast<int>(v.size()) - 1))]; }
  std::uint64_t seed_value() const { return seed_; }

 private:
  std::uint64_t seed_;
  std::uint64_t s_[4];
};

std::uint64_t hash_string(const std::string& s, std::uint64_t seed);

// A local frame placing builder coordinates into the mesh: p_mesh = origin + x*ax + y*ay + z*az.
struct Frame {
  V3 origin{0, 0, 0};
  V3 ax{1, 0, 0}, ay{0, 1, 0}, az{0, 0, 1};
  V3 apply(V3 p) const { return origin + ax * p.x + ay * p.y + az * p.z; }
  V3 apply_dir(V3 d) const { return ax * d.x + ay * d.y + az * d.z; }
  // Yaw about +Y by angle (rad): rotates -Z toward +X for positive angles (heading convention).
  static Frame yawed(V3 origin, double heading_rad);
  // Frame whose local +Y runs along `axis` (for cylinders, posts and tubes).
  static Frame along(V3 origin, V3 axis);
};

class MeshBuilder {
 public:
  void set_frame(const Frame& f) { frame_ = f; }
  const Frame& frame() const { return frame_; }
  void reset_frame() { frame_ = Frame{}; }

  void triangle(int material, V3 a, V3 b, V3 c);
  // Convex planar polygon, fan-triangulated, turned so that its normal points away from `interior`.
  void face(int material, const std::vector<V3>& poly, V3 interior);
  void box(int material, V3 lo, V3 hi);
  // Convex hexahedron from 8 corners: bottom face b0..b3 then top face t0..t3, both in the same rotational
  // order. Per-face materials: {bottom, top, side b0b1, side b1b2, side b2b3, side b3b0}.
  void hexahedron(const std::array<int, 6>& materials, const std::array<V3, 8>& corners);
  void hexahedron(int material, const std::array<V3, 8>& corners);
  // Convex polygon in the (z, y) plane (a side profile) extruded across x in [x0, x1].
  void prism_x(int material, const std::vector<std::array<double, 2>>& profile_zy, double x0, double x1);
  // Convex polygon in the (x, z) plane (a footprint) extruded up over y in [y0, y1].
  void prism_y(int material, const std::vector<std::array<double, 2>>& footprint_xz, double y0, double y1);
  // Convex planar polygon swept by `offset` into a solid (plates, slabs, signs).
  void extrude(int material, const std::vector<V3>& poly, V3 offset);
  // Thin plate over a planar convex quad or polygon, lifted `gap` along the unit normal n and `thickness`
  // thick (glass panes on bodies, sign faces).
  void panel(int material, const std::vector<V3>& poly, V3 n, double gap, double thickness) {
    std::vector<V3> p;
    for (const V3& v : poly) p.push_back(v + n * gap);
    extrude(material, p, n * thickness);
  }
  // Frustum from base centre `base` along `axis` (unit): radii r0 at the base, r1 at the far end.
  void frustum(int material, V3 base, V3 axis, double r0, double r1, double length, int segments);
  void cylinder(int material, V3 base, V3 axis, double radius, double length, int segments) {
    frustum(material, base, axis, radius, radius, length, segments);
  }
  // Box of cross-section w x h whose long axis runs from a to b (tubes, rails, frame members).
  void beam(int material, V3 a, V3 b, double w, double h, V3 up_hint = {0, 1, 0});
  // Icosphere (subdivision level 0 or 1) scaled by radii; jitter in [0, 1) displaces vertices radially.
  void ellipsoid(int material, V3 centre, V3 radii, int level, double jitter, Rng* rng);

  std::size_t triangle_count() const;
  bool empty() const { return prims_.empty(); }
  SceneMesh finish(const std::string& name);

 private:
  struct Prim {
    std::vector<float> positions;
    std::vector<std::uint32_t> indices;
    std::unordered_map<std::string, std::uint32_t> lookup;
  };
  std::uint32_t vertex(Prim& p, V3 v);
  Frame frame_;
  std::map<int, Prim> prims_;
};

// Quaternion (x, y, z, w) of a rotation by angle about a unit axis.
Quatd axis_angle(V3 axis, double angle_rad);
Quatd quat_multiply(const Quatd& a, const Quatd& b);
// Heading convention: heading 0 looks along -Z, positive headings turn toward +X (to the right).
inline Quatd heading_quat(double heading_rad) { return axis_angle({0, 1, 0}, -heading_rad); }

}  // namespace r2s2::scenes::procgen
