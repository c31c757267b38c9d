// Mesh builder and random generator of the procedural scene generator.
#include "procedural_geometry.h"

#include <cstring>

#include "r2s2/core/error.h"

namespace r2s2::scenes::procgen {

namespace {
std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
// Triangles thinner than this (area in m^2) are dropped: they carry no radar cross-section and glTF
// validators flag them.
constexpr double kMinTriangleArea = 1e-9;
}  // namespace

std::uint64_t hash_string(const std::string& s, std::uint64_t seed) {
  std::uint64_t h = 1469598103934665603ull ^ seed;  // FNV-1a, then mixed
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return splitmix64(h);
}

Rng::Rng(std::uint64_t seed) : seed_(seed) {
  std::uint64_t x = seed;
  for (auto& s : s_) s = splitmix64(x);
}

Rng Rng::fork(const std::string& tag) const { return Rng(hash_string(tag, seed_)); }

std::uint64_t Rng::next() {
  const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

double Rng::uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
double Rng::uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
int Rng::integer(int lo, int hi) {
  if (hi <= lo) return lo;
  const std::uint64_t span = static_cast<std::uint64_t>(hi - lo) + 1;
  return lo + static_cast<int>(next() % span);
}
bool Rng::chance(double p) { return uniform() < p; }
double Rng::normal(double mean, double sigma) {
  double u1 = uniform();
  double u2 = uniform();
  if (u1 < 1e-300) u1 = 1e-300;
  return mean + sigma * std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

Frame Frame::yawed(V3 origin, double heading_rad) {
  Frame f;
  f.origin = origin;
  const double c = std::cos(heading_rad), s = std::sin(heading_rad);
  f.ax = {c, 0, s};
  f.ay = {0, 1, 0};
  f.az = {-s, 0, c};
  return f;
}

Frame Frame::along(V3 origin, V3 axis) {
  Frame f;
  f.origin = origin;
  f.ay = normalized(axis);
  V3 helper = std::abs(f.ay.y) < 0.9 ? V3{0, 1, 0} : V3{1, 0, 0};
  f.ax = normalized(cross(f.ay, helper));
  f.az = cross(f.ax, f.ay);
  return f;
}

std::uint32_t MeshBuilder::vertex(Prim& p, V3 v) {
  float f[3] = {static_cast<float>(v.x), static_cast<float>(v.y), static_cast<float>(v.z)};
  for (float& c : f)
    if (c == 0.0f) c = 0.0f;  // one key for +0 and -0
  std::string key(reinterpret_cast<const char*>(f), sizeof f);
  auto it = p.lookup.find(key);
  if (it != p.lookup.end()) return it->second;
  auto index = static_cast<std::uint32_t>(p.positions.size() / 3);
  p.positions.insert(p.positions.end(), f, f + 3);
  p.lookup.emplace(std::move(key), index);
  return index;
}

void MeshBuilder::triangle(int material, V3 a, V3 b, V3 c) {
  V3 pa = frame_.apply(a), pb = frame_.apply(b), pc = frame_.apply(c);
  if (0.5 * norm(cross(pb - pa, pc - pa)) < kMinTriangleArea) return;
  Prim& p = prims_[material];
  std::uint32_t ia = vertex(p, pa), ib = vertex(p, pb), ic = vertex(p, pc);
  if (ia == ib || ib == ic || ia == ic) return;  // collapsed by float rounding
  p.indices.insert(p.indices.end(), {ia, ib, ic});
}

void MeshBuilder::face(int material, const std::vector<V3>& poly, V3 interior) {
  if (poly.size() < 3) return;
  V3 centre{0, 0, 0};
  for (const V3& v : poly) centre = centre + v;
  centre = centre * (1.0 / static_cast<double>(poly.size()));
  V3 n{0, 0, 0};
  for (std::size_t i = 0; i < poly.size(); ++i) n = n + cross(poly[i] - centre, poly[(i + 1) % poly.size()] - centre);
  const bool flip = dot(n, centre - interior) < 0;
  for (std::size_t i = 1; i + 1 < poly.size(); ++i) {
    if (flip)
      triangle(material, poly[0], poly[i + 1], poly[i]);
    else
      triangle(material, poly[0], poly[i], poly[i + 1]);
  }
}

void MeshBuilder::hexahedron(const std::array<int, 6>& m, const std::array<V3, 8>& c) {
  V3 centre{0, 0, 0};
  for (const V3& v : c) centre = centre + v * 0.125;
  face(m[0], {c[0], c[1], c[2], c[3]}, centre);
  face(m[1], {c[4], c[5], c[6], c[7]}, centre);
  for (int i = 0; i < 4; ++i) {
    int j = (i + 1) % 4;
    face(m[static_cast<std::size_t>(2 + i)], {c[static_cast<std::size_t>(i)], c[static_cast<std::size_t>(j)],
                                              c[static_cast<std::size_t>(4 + j)], c[static_cast<std::size_t>(4 + i)]},
         centre);
  }
}

void MeshBuilder::hexahedron(int material, const std::array<V3, 8>& corners) {
  hexahedron({material, material, material, material, material, material}, corners);
}

void MeshBuilder::box(int material, V3 lo, V3 hi) {
  hexahedron(material, {V3{lo.x, lo.y, lo.z}, V3{hi.x, lo.y, lo.z}, V3{hi.x, lo.y, hi.z}, V3{lo.x, lo.y, hi.z},
                        V3{lo.x, hi.y, lo.z}, V3{hi.x, hi.y, lo.z}, V3{hi.x, hi.y, hi.z}, V3{lo.x, hi.y, hi.z}});
}

void MeshBuilder::extrude(int material, const std::vector<V3>& poly, V3 offset) {
  V3 centre{0, 0, 0};
  for (const V3& v : poly) centre = centre + v * (1.0 / static_cast<double>(poly.size()));
  centre = centre + offset * 0.5;
  std::vector<V3> b;
  for (const V3& v : poly) b.push_back(v + offset);
  face(material, poly, centre);
  face(material, b, centre);
  for (std::size_t i = 0; i < poly.size(); ++i) {
    std::size_t j = (i + 1) % poly.size();
    face(material, {poly[i], poly[j], b[j], b[i]}, centre);
  }
}

void MeshBuilder::prism_x(int material, const std::vector<std::array<double, 2>>& zy, double x0, double x1) {
  V3 centre{0.5 * (x0 + x1), 0, 0};
  for (const auto& p : zy) centre = centre + V3{0, p[1], p[0]} * (1.0 / static_cast<double>(zy.size()));
  std::vector<V3> a, b;
  for (const auto& p : zy) {
    a.push_back({x0, p[1], p[0]});
    b.push_back({x1, p[1], p[0]});
  }
  face(material, a, centre);
  face(material, b, centre);
  for (std::size_t i = 0; i < zy.size(); ++i) {
    std::size_t j = (i + 1) % zy.size();
    face(material, {a[i], a[j], b[j], b[i]}, centre);
  }
}

void MeshBuilder::prism_y(int material, const std::vector<std::array<double, 2>>& xz, double y0, double y1) {
  V3 centre{0, 0.5 * (y0 + y1), 0};
  for (const auto& p : xz) centre = centre + V3{p[0], 0, p[1]} * (1.0 / static_cast<double>(xz.size()));
  std::vector<V3> a, b;
  for (const auto& p : xz) {
    a.push_back({p[0], y0, p[1]});
    b.push_back({p[0], y1, p[1]});
  }
  face(material, a, centre);
  face(material, b, centre);
  for (std::size_t i = 0; i < xz.size(); ++i) {
    std::size_t j = (i + 1) % xz.size();
    face(material, {a[i], a[j], b[j], b[i]}, centre);
  }
}

void MeshBuilder::frustum(int material, V3 base, V3 axis, double r0, double r1, double length, int segments) {
  Frame f = Frame::along(base, axis);
  std::vector<V3> lo, hi;
  for (int i = 0; i < segments; ++i) {
    double a = 2.0 * kPi * i / segments;
    V3 radial = f.ax * std::cos(a) + f.az * std::sin(a);
    lo.push_back(base + radial * r0);
    hi.push_back(base + f.ay * length + radial * r1);
  }
  V3 centre = base + f.ay * (0.5 * length);
  face(material, lo, centre);
  face(material, hi, centre);
  for (int i = 0; i < segments; ++i) {
    std::size_t a = static_cast<std::size_t>(i), b = static_cast<std::size_t>((i + 1) % segments);
    face(material, {lo[a], lo[b], hi[b], hi[a]}, centre);
  }
}

void MeshBuilder::beam(int material, V3 a, V3 b, double w, double h, V3 up_hint) {
  V3 along = b - a;
  double len = norm(along);
  if (len < 1e-6) return;
  V3 d = along * (1.0 / len);
  V3 side = cross(d, up_hint);
  if (norm(side) < 1e-6) side = cross(d, V3{1, 0, 0});
  side = normalized(side);
  V3 up = cross(side, d);
  V3 sx = side * (0.5 * w), uy = up * (0.5 * h);
  hexahedron(material, {a - sx - uy, a + sx - uy, b + sx - uy, b - sx - uy, a - sx + uy, a + sx + uy, b + sx + uy,
                        b - sx + uy});
}

void MeshBuilder::ellipsoid(int material, V3 c, V3 r, int level, double jitter, Rng* rng) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<V3> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                       {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p = normalized(p);
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      auto key = std::make_pair(std::min(a, b), std::max(a, b));
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back(normalized(v[static_cast<std::size_t>(a)] + v[static_cast<std::size_t>(b)]));
      int idx = static_cast<int>(v.size()) - 1;
      mid.emplace(key, idx);
      return idx;
    };
    std::vector<std::array<int, 3>> next;
    for (const auto& tri : f) {
      int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]), cc = midpoint(tri[2], tri[0]);
      next.push_back({tri[0], a, cc});
      next.push_back({tri[1], b, a});
      next.push_back({tri[2], cc, b});
      next.push_back({a, b, cc});
    }
    f = std::move(next);
  }
  std::vector<V3> p(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    double k = 1.0 + (rng && jitter > 0 ? rng->uniform(-jitter, jitter) : 0.0);
    p[i] = c + V3{v[i].x * r.x * k, v[i].y * r.y * k, v[i].z * r.z * k};
  }
  for (const auto& tri : f) {
    // Outward: icosahedron faces above are counter-clockwise seen from outside.
    V3 a = p[static_cast<std::size_t>(tri[0])], b = p[static_cast<std::size_t>(tri[1])], cc = p[static_cast<std::size_t>(tri[2])];
    V3 n = cross(b - a, cc - a);
    if (dot(n, (a + b + cc) * (1.0 / 3.0) - c) < 0)
      triangle(material, a, cc, b);
    else
      triangle(material, a, b, cc);
  }
}

std::size_t MeshBuilder::triangle_count() const {
  std::size_t n = 0;
  for (const auto& [m, p] : prims_) n += p.indices.size() / 3;
  return n;
}

SceneMesh MeshBuilder::finish(const std::string& name) {
  SceneMesh mesh;
  mesh.name = name;
  for (auto& [material, p] : prims_) {
    if (p.indices.empty()) continue;
    ScenePrimitive prim;
    prim.material = material;
    prim.positions = std::move(p.positions);
    prim.indices = std::move(p.indices);
    mesh.primitives.push_back(std::move(prim));
  }
  prims_.clear();
  if (mesh.primitives.empty()) throw Error("procedural scene: mesh '" + name + "' came out empty");
  return mesh;
}

Quatd axis_angle(V3 axis, double angle_rad) {
  V3 a = normalized(axis);
  double s = std::sin(0.5 * angle_rad);
  return {a.x * s, a.y * s, a.z * s, std::cos(0.5 * angle_rad)};
}

Quatd quat_multiply(const Quatd& a, const Quatd& b) {
  return {a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1], a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0],
          a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3], a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2]};
}

}  // namespace r2s2::scenes::procgen
