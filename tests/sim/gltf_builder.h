#pragma once
// Writes small glTF 2.0 test scenes as JSON with an embedded base64 buffer, independently of tinygltf
// (so the loader is tested against files it did not write).
#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

namespace r2s2::test {

using nlohmann::json;

inline std::string base64(const std::vector<std::uint8_t>& data) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < data.size(); i += 3) {
    unsigned v = (data[i] << 16) | (data[i + 1] << 8) | data[i + 2];
    out += t[(v >> 18) & 63];
    out += t[(v >> 12) & 63];
    out += t[(v >> 6) & 63];
    out += t[v & 63];
  }
  if (i + 1 == data.size()) {
    unsigned v = data[i] << 16;
    out += t[(v >> 18) & 63];
    out += t[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == data.size()) {
    unsigned v = (data[i] << 16) | (data[i + 1] << 8);
    out += t[(v >> 18) & 63];
    out += t[(v >> 12) & 63];
    out += t[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

class GltfBuilder {
 public:
  GltfBuilder() {
    doc_["asset"] = {{"version", "2.0"}, {"generator", "r2s2 tests"}};
    doc_["scenes"] = json::array({json{{"nodes", json::array()}}});
    doc_["scene"] = 0;
    for (const char* k : {"nodes", "meshes", "materials", "accessors", "bufferViews", "animations"}) doc_[k] = json::array();
  }

  // Radar extras go under "r2s2" (e.g. {"radar_material": "metal"} or {"roughness": 1.0}).
  int material(const std::string& name, const json& r2s2_extras = json(), std::array<double, 4> colour = {0.8, 0.8, 0.8, 1}) {
    json m = {{"name", name}, {"pbrMetallicRoughness", {{"baseColorFactor", colour}}}};
    if (!r2s2_extras.is_null()) m["extras"] = {{"r2s2", r2s2_extras}};
    doc_["materials"].push_back(m);
    return static_cast<int>(doc_["materials"].size()) - 1;
  }

  int mesh(const std::vector<float>& positions, const std::vector<std::uint32_t>& indices, int material_index) {
    int pos = accessor_floats(positions, "VEC3", true);
    json prim = {{"attributes", {{"POSITION", pos}}}};
    if (!indices.empty()) prim["indices"] = accessor_u32(indices);
    if (material_index >= 0) prim["material"] = material_index;
    doc_["meshes"].push_back({{"primitives", json::array({prim})}});
    return static_cast<int>(doc_["meshes"].size()) - 1;
  }

  // A w x h rectangle in the node's XY plane, normal +Z, centred on the origin (two triangles).
  int plate(double w, double h, int material_index) {
    const float x = static_cast<float>(w / 2), y = static_cast<float>(h / 2);
    return mesh({-x, -y, 0, x, -y, 0, x, y, 0, -x, y, 0}, {0, 1, 2, 0, 2, 3}, material_index);
  }
  // One triangle of area w h / 2 in the node's XY plane, normal +Z, centroid at the origin.
  int triangle(double w, double h, int material_index) {
    const float x = static_cast<float>(w / 2), y = static_cast<float>(h / 3);
    return mesh({-x, -y, 0, x, -y, 0, 0, 2 * y, 0}, {0, 1, 2}, material_index);
  }
  // Square ground plane of half-size s at y = 0, normal +Y.
  int ground(double s, int material_index) {
    const float a = static_cast<float>(s);
    return mesh({-a, 0, -a, -a, 0, a, a, 0, a, a, 0, -a}, {0, 1, 2, 0, 2, 3}, material_index);
  }

  int node(const std::string& name, int mesh_index = -1, std::array<double, 3> t = {0, 0, 0},
           std::array<double, 4> r = {0, 0, 0, 1}, const json& extras = json(), bool root = true) {
    json n = {{"name", name}, {"translation", t}, {"rotation", r}};
    if (mesh_index >= 0) n["mesh"] = mesh_index;
    if (!extras.is_null()) n["extras"] = extras;
    doc_["nodes"].push_back(n);
    const int id = static_cast<int>(doc_["nodes"].size()) - 1;
    if (root) doc_["scenes"][0]["nodes"].push_back(id);
    return id;
  }
  void child(int parent, int child_node) {
    doc_["nodes"][parent]["children"].push_back(child_node);
  }

  // One animation channel; values hold width numbers per key (x3 for CUBICSPLINE: in, value, out).
  void animate(int node_index, const std::string& path, const std::vector<float>& times, const std::vector<float>& values,
               const std::string& interpolation = "LINEAR") {
    int in = accessor_floats(times, "SCALAR", true);
    int out = accessor_floats(values, path == "rotation" ? "VEC4" : "VEC3", false);
    json anim = {{"samplers", json::array({json{{"input", in}, {"output", out}, {"interpolation", interpolation}}})},
                 {"channels", json::array({json{{"sampler", 0}, {"target", {{"node", node_index}, {"path", path}}}}})}};
    doc_["animations"].push_back(anim);
  }

  json& doc() { return doc_; }

  std::string text() {
    json d = doc_;
    d["buffers"] = json::array({json{{"byteLength", bytes_.size()},
                                     {"uri", "data:application/octet-stream;base64," + base64(bytes_)}}});
    for (const char* k : {"animations", "materials"})
      if (d[k].empty()) d.erase(k);
    return d.dump();
  }

  void write(const std::string& path) {
    std::ofstream f(path, std::ios::binary);
    f << text();
  }

  // Binary glTF: 12-byte header, JSON chunk, BIN chunk (the buffer without a uri).
  void write_glb(const std::string& path) {
    json d = doc_;
    d["buffers"] = json::array({json{{"byteLength", bytes_.size()}}});
    for (const char* k : {"animations", "materials"})
      if (d[k].empty()) d.erase(k);
    std::string js = d.dump();
    while (js.size() % 4) js += ' ';
    std::vector<std::uint8_t> bin = bytes_;
    while (bin.size() % 4) bin.push_back(0);
    auto u32 = [](std::vector<std::uint8_t>& out, std::uint32_t v) {
      for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
    };
    std::vector<std::uint8_t> out;
    u32(out, 0x46546C67u);  // "glTF"
    u32(out, 2);
    u32(out, static_cast<std::uint32_t>(12 + 8 + js.size() + 8 + bin.size()));
    u32(out, static_cast<std::uint32_t>(js.size()));
    u32(out, 0x4E4F534Au);  // "JSON"
    out.insert(out.end(), js.begin(), js.end());
    u32(out, static_cast<std::uint32_t>(bin.size()));
    u32(out, 0x004E4942u);  // "BIN\0"
    out.insert(out.end(), bin.begin(), bin.end());
    std::ofstream f(path, std::ios::binary);
    f.write(reinterpret_cast<const char*>(out.data()), static_cast<std::streamsize>(out.size()));
  }

  // A trihedral corner reflector with its corner at `corner` and its symmetry axis along the unit vector
  // `axis` (toward the radar), edges of length a, as three triangles.
  int trihedral(std::array<double, 3> axis, double a, int material_index) {
    // Orthonormal p, q with axis: b_i = axis / sqrt3 + sqrt(2/3) (cos phi_i p + sin phi_i q) are orthonormal.
    std::array<double, 3> t = std::abs(axis[1]) < 0.9 ? std::array<double, 3>{0, 1, 0} : std::array<double, 3>{1, 0, 0};
    auto cross = [](std::array<double, 3> u, std::array<double, 3> v) {
      return std::array<double, 3>{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    };
    auto unit = [](std::array<double, 3> u) {
      double n = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
      return std::array<double, 3>{u[0] / n, u[1] / n, u[2] / n};
    };
    std::array<double, 3> p = unit(cross(axis, t)), q = cross(axis, p);
    std::vector<float> v = {0, 0, 0};
    for (int i = 0; i < 3; ++i) {
      const double phi = 2 * 3.14159265358979323846 * i / 3;
      for (int c = 0; c < 3; ++c)
        v.push_back(static_cast<float>(a * (axis[c] / std::sqrt(3.0) + std::sqrt(2.0 / 3.0) * (std::cos(phi) * p[c] + std::sin(phi) * q[c]))));
    }
    return mesh(v, {0, 1, 2, 0, 2, 3, 0, 3, 1}, material_index);
  }

 private:
  int view(const void* data, std::size_t n) {
    while (bytes_.size() % 4) bytes_.push_back(0);
    std::size_t off = bytes_.size();
    bytes_.resize(off + n);
    std::memcpy(bytes_.data() + off, data, n);
    doc_["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", off}, {"byteLength", n}});
    return static_cast<int>(doc_["bufferViews"].size()) - 1;
  }
  int accessor_floats(const std::vector<float>& v, const std::string& type, bool minmax) {
    int comps = type == "SCALAR" ? 1 : (type == "VEC3" ? 3 : 4);
    int bv = view(v.data(), v.size() * sizeof(float));
    json a = {{"bufferView", bv}, {"componentType", 5126}, {"count", v.size() / static_cast<std::size_t>(comps)}, {"type", type}};
    if (minmax) {
      std::vector<float> lo(static_cast<std::size_t>(comps), 1e30f), hi(static_cast<std::size_t>(comps), -1e30f);
      for (std::size_t i = 0; i < v.size(); ++i) {
        lo[i % comps] = std::min(lo[i % comps], v[i]);
        hi[i % comps] = std::max(hi[i % comps], v[i]);
      }
      a["min"] = lo;
      a["max"] = hi;
    }
    doc_["accessors"].push_back(a);
    return static_cast<int>(doc_["accessors"].size()) - 1;
  }
  int accessor_u32(const std::vector<std::uint32_t>& v) {
    int bv = view(v.data(), v.size() * sizeof(std::uint32_t));
    doc_["accessors"].push_back({{"bufferView", bv}, {"componentType", 5125}, {"count", v.size()}, {"type", "SCALAR"}});
    return static_cast<int>(doc_["accessors"].size()) - 1;
  }

  json doc_;
  std::vector<std::uint8_t> bytes_;
};

// Quaternion (x, y, z, w) rotating the node's +Z axis onto the unit vector d (the way a plate faces).
inline std::array<double, 4> facing(std::array<double, 3> d) {
  // Rotation from z = (0, 0, 1) to d: axis z x d, angle acos(d_z).
  double ax = -d[1], ay = d[0], az = 0.0;
  double s = std::sqrt(ax * ax + ay * ay);
  double angle = std::acos(std::max(-1.0, std::min(1.0, d[2])));
  if (s < 1e-12) return d[2] > 0 ? std::array<double, 4>{0, 0, 0, 1} : std::array<double, 4>{1, 0, 0, 0};
  double h = std::sin(angle / 2) / s;
  return {ax * h, ay * h, az * h, std::cos(angle / 2)};
}

}  // namespace r2s2::test
