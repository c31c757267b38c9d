// glTF 2.0 writer for SceneDescription: .glb (JSON chunk + BIN chunk) or .gltf (+ .bin or data URI).
// Written by hand with nlohmann-json; tinygltf stays reserved for the simulator's loader.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>

#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/scenes/scene_description.h"

namespace r2s2::scenes {
namespace {

using nlohmann::json;

// glTF enums.
constexpr int kComponentFloat = 5126;
constexpr int kComponentUint16 = 5123;
constexpr int kComponentUint32 = 5125;
constexpr int kTargetArrayBuffer = 34962;
constexpr int kTargetElementArrayBuffer = 34963;
constexpr int kModeTriangles = 4;
constexpr std::uint32_t kGlbMagic = 0x46546C67;      // "glTF"
constexpr std::uint32_t kGlbChunkJson = 0x4E4F534A;  // "JSON"
constexpr std::uint32_t kGlbChunkBin = 0x004E4942;   // "BIN\0"
// A rotation's norm may differ from 1 by float rounding; beyond this it is a caller's bug.
constexpr double kUnitQuaternionTolerance = 1e-3;

json parse_extras(const std::string& text, const std::string& where) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw Error(where + ": extras are not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw Error(where + ": extras must be a JSON object");
  return j;
}

bool all_finite(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

int components_of(AnimationPath p) { return p == AnimationPath::Rotation ? 4 : 3; }

const char* path_name(AnimationPath p) {
  switch (p) {
    case AnimationPath::Translation: return "translation";
    case AnimationPath::Rotation: return "rotation";
    case AnimationPath::Scale: return "scale";
  }
  return "translation";
}

const char* interpolation_name(AnimationInterpolation i) {
  switch (i) {
    case AnimationInterpolation::Linear: return "LINEAR";
    case AnimationInterpolation::Step: return "STEP";
    case AnimationInterpolation::CubicSpline: return "CUBICSPLINE";
  }
  return "LINEAR";
}

// Collects the binary buffer: each appended block starts a 4-byte aligned bufferView.
class BufferBuilder {
 public:
  int add_view(const void* data, std::size_t bytes, int target) {
    pad();
    json view = {{"buffer", 0}, {"byteOffset", bytes_.size()}, {"byteLength", bytes}};
    if (target != 0) view["target"] = target;
    const auto* p = static_cast<const std::uint8_t*>(data);
    bytes_.insert(bytes_.end(), p, p + bytes);
    views_.push_back(std::move(view));
    return static_cast<int>(views_.size()) - 1;
  }

  // Float accessor of `count` elements of `type` ("SCALAR", "VEC3", "VEC4"); min/max when asked.
  // Identical untargeted float data (animation key times shared by many samplers) is stored once.
  int add_float_accessor(const std::vector<float>& values, const char* type, int width, int target, bool min_max) {
    std::string key(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(float));
    key += type;
    if (target == 0) {
      auto it = float_cache_.find(key);
      if (it != float_cache_.end()) return it->second;
    }
    int view = add_view(values.data(), values.size() * sizeof(float), target);
    std::size_t count = values.size() / static_cast<std::size_t>(width);
    json acc = {{"bufferView", view}, {"componentType", kComponentFloat}, {"count", count}, {"type", type}};
    if (min_max) {
      json lo = json::array(), hi = json::array();
      for (int c = 0; c < width; ++c) {
        float mn = std::numeric_limits<float>::infinity(), mx = -mn;
        for (std::size_t i = 0; i < count; ++i) {
          float v = values[i * static_cast<std::size_t>(width) + static_cast<std::size_t>(c)];
          mn = std::min(mn, v);
          mx = std::max(mx, v);
        }
        lo.push_back(mn);
        hi.push_back(mx);
      }
      acc["min"] = lo;
      acc["max"] = hi;
    }
    accessors_.push_back(std::move(acc));
    int index = static_cast<int>(accessors_.size()) - 1;
    if (target == 0) float_cache_.emplace(std::move(key), index);
    return index;
  }

  int add_index_accessor(const std::vector<std::uint32_t>& indices, std::size_t vertex_count) {
    int view;
    int component;
    if (vertex_count <= 65535) {
      std::vector<std::uint16_t> small(indices.begin(), indices.end());
      view = add_view(small.data(), small.size() * sizeof(std::uint16_t), kTargetElementArrayBuffer);
      component = kComponentUint16;
    } else {
      view = add_view(indices.data(), indices.size() * sizeof(std::uint32_t), kTargetElementArrayBuffer);
      component = kComponentUint32;
    }
    accessors_.push_back({{"bufferView", view}, {"componentType", component}, {"count", indices.size()},
                          {"type", "SCALAR"}});
    return static_cast<int>(accessors_.size()) - 1;
  }

  void pad() {
    while (bytes_.size() % 4 != 0) bytes_.push_back(0);
  }

  std::vector<std::uint8_t>& bytes() { return bytes_; }
  json& views() { return views_; }
  json& accessors() { return accessors_; }

 private:
  std::vector<std::uint8_t> bytes_;
  json views_ = json::array();
  json accessors_ = json::array();
  std::map<std::string, int> float_cache_;
};

std::vector<float> to_float(const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); }

json vec_json(const double* v, int n) {
  json a = json::array();
  for (int i = 0; i < n; ++i) a.push_back(v[i]);
  return a;
}

// Builds the glTF JSON document and fills the binary buffer.
json build_document(const SceneDescription& scene, BufferBuilder& buffer) {
  json doc;
  json asset = {{"version", "2.0"}, {"generator", scene.generator}};
  if (!scene.asset_extras_json.empty()) asset["extras"] = parse_extras(scene.asset_extras_json, "asset");
  doc["asset"] = asset;

  if (!scene.materials.empty()) {
    json mats = json::array();
    for (const auto& m : scene.materials) {
      json pbr = {{"baseColorFactor", vec_json(m.base_color.data(), 4)},
                  {"metallicFactor", m.metallic},
                  {"roughnessFactor", m.roughness}};
      json jm = {{"name", m.name}, {"pbrMetallicRoughness", pbr}};
      if (m.double_sided) jm["doubleSided"] = true;
      if (!m.extras_json.empty()) jm["extras"] = parse_extras(m.extras_json, "material '" + m.name + "'");
      mats.push_back(std::move(jm));
    }
    doc["materials"] = mats;
  }

  if (!scene.meshes.empty()) {
    json meshes = json::array();
    for (const auto& mesh : scene.meshes) {
      json prims = json::array();
      for (const auto& p : mesh.primitives) {
        int pos = buffer.add_float_accessor(p.positions, "VEC3", 3, kTargetArrayBuffer, true);
        int idx = buffer.add_index_accessor(p.indices, p.positions.size() / 3);
        json jp = {{"attributes", {{"POSITION", pos}}}, {"indices", idx}, {"mode", kModeTriangles}};
        if (p.material >= 0) jp["material"] = p.material;
        prims.push_back(std::move(jp));
      }
      meshes.push_back({{"name", mesh.name}, {"primitives", prims}});
    }
    doc["meshes"] = meshes;
  }

  if (!scene.cameras.empty()) {
    json cams = json::array();
    for (const auto& c : scene.cameras) {
      json persp = {{"yfov", c.yfov_rad}, {"znear", c.znear_m}};
      if (c.aspect_ratio > 0) persp["aspectRatio"] = c.aspect_ratio;
      if (c.zfar_m > 0) persp["zfar"] = c.zfar_m;
      cams.push_back({{"name", c.name}, {"type", "perspective"}, {"perspective", persp}});
    }
    doc["cameras"] = cams;
  }

  json nodes = json::array();
  for (const auto& n : scene.nodes) {
    json jn = {{"name", n.name}};
    if (n.mesh >= 0) jn["mesh"] = n.mesh;
    if (n.camera >= 0) jn["camera"] = n.camera;
    if (n.translation != Vec3d{0, 0, 0}) jn["translation"] = vec_json(n.translation.data(), 3);
    if (n.rotation != Quatd{0, 0, 0, 1}) {
      double len = std::sqrt(n.rotation[0] * n.rotation[0] + n.rotation[1] * n.rotation[1] +
                             n.rotation[2] * n.rotation[2] + n.rotation[3] * n.rotation[3]);
      Quatd q = n.rotation;
      for (double& c : q) c /= len;
      jn["rotation"] = vec_json(q.data(), 4);
    }
    if (n.scale != Vec3d{1, 1, 1}) jn["scale"] = vec_json(n.scale.data(), 3);
    if (!n.children.empty()) jn["children"] = n.children;
    if (!n.extras_json.empty()) jn["extras"] = parse_extras(n.extras_json, "node '" + n.name + "'");
    nodes.push_back(std::move(jn));
  }
  if (!nodes.empty()) doc["nodes"] = nodes;

  doc["scene"] = 0;
  doc["scenes"] = json::array({{{"name", scene.scene_name}, {"nodes", scene.root_nodes}}});

  if (!scene.animations.empty()) {
    json anims = json::array();
    for (const auto& a : scene.animations) {
      json samplers = json::array(), channels = json::array();
      for (const auto& t : a.tracks) {
        int in = buffer.add_float_accessor(to_float(t.times), "SCALAR", 1, 0, true);
        std::vector<float> out = to_float(t.values);
        if (t.path == AnimationPath::Rotation) {
          // Store unit quaternions after float rounding (the validator checks the norm).
          for (std::size_t k = 0; k + 3 < out.size(); k += 4) {
            double len = std::sqrt(double(out[k]) * out[k] + double(out[k + 1]) * out[k + 1] +
                                   double(out[k + 2]) * out[k + 2] + double(out[k + 3]) * out[k + 3]);
            bool tangent = t.interpolation == AnimationInterpolation::CubicSpline && (k / 4) % 3 != 1;
            if (!tangent && len > 0)
              for (int c = 0; c < 4; ++c) out[k + c] = static_cast<float>(out[k + c] / len);
          }
        }
        int out_acc = buffer.add_float_accessor(out, components_of(t.path) == 4 ? "VEC4" : "VEC3",
                                                components_of(t.path), 0, false);
        samplers.push_back({{"input", in}, {"output", out_acc}, {"interpolation", interpolation_name(t.interpolation)}});
        channels.push_back({{"sampler", samplers.size() - 1}, {"target", {{"node", t.node}, {"path", path_name(t.path)}}}});
      }
      anims.push_back({{"name", a.name}, {"samplers", samplers}, {"channels", channels}});
    }
    doc["animations"] = anims;
  }

  buffer.pad();
  if (!buffer.views().empty()) {
    doc["bufferViews"] = buffer.views();
    doc["accessors"] = buffer.accessors();
  }
  return doc;
}

void append_u32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>((v >> (8 * i)) & 0xFF));
}

std::string base64(const std::vector<std::uint8_t>& data) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((data.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < data.size(); i += 3) {
    std::uint32_t v = std::uint32_t(data[i]) << 16;
    if (i + 1 < data.size()) v |= std::uint32_t(data[i + 1]) << 8;
    if (i + 2 < data.size()) v |= data[i + 2];
    out.push_back(table[(v >> 18) & 63]);
    out.push_back(table[(v >> 12) & 63]);
    out.push_back(i + 1 < data.size() ? table[(v >> 6) & 63] : '=');
    out.push_back(i + 2 < data.size() ? table[v & 63] : '=');
  }
  return out;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

}  // namespace

void validate_scene(const SceneDescription& scene) {
  auto check_extras = [](const std::string& text, const std::string& where) {
    if (!text.empty()) parse_extras(text, where);
  };
  check_extras(scene.asset_extras_json, "asset");
  const int n_mat = static_cast<int>(scene.materials.size());
  const int n_mesh = static_cast<int>(scene.meshes.size());
  const int n_node = static_cast<int>(scene.nodes.size());
  const int n_cam = static_cast<int>(scene.cameras.size());
  for (const auto& m : scene.materials) {
    check_extras(m.extras_json, "material '" + m.name + "'");
    for (double c : m.base_color)
      if (!(c >= 0 && c <= 1)) throw Error("material '" + m.name + "': base colour outside [0, 1]");
    if (!(m.metallic >= 0 && m.metallic <= 1) || !(m.roughness >= 0 && m.roughness <= 1))
      throw Error("material '" + m.name + "': metallic and roughness must lie in [0, 1]");
  }
  for (const auto& mesh : scene.meshes) {
    if (mesh.primitives.empty()) throw Error("mesh '" + mesh.name + "': has no primitives");
    for (const auto& p : mesh.primitives) {
      const std::string where = "mesh '" + mesh.name + "'";
      if (p.positions.empty() || p.positions.size() % 3 != 0) throw Error(where + ": positions must be non-empty xyz triples");
      if (p.indices.empty() || p.indices.size() % 3 != 0) throw Error(where + ": indices must be non-empty triples");
      std::size_t nv = p.positions.size() / 3;
      for (std::uint32_t i : p.indices)
        if (i >= nv) throw Error(where + ": index " + std::to_string(i) + " out of range");
      for (float v : p.positions)
        if (!std::isfinite(v)) throw Error(where + ": non-finite position");
      if (p.material >= n_mat) throw Error(where + ": material index out of range");
    }
  }
  for (const auto& c : scene.cameras)
    if (!(c.yfov_rad > 0 && c.znear_m > 0) || (c.zfar_m > 0 && c.zfar_m <= c.znear_m))
      throw Error("camera '" + c.name + "': needs yfov > 0, znear > 0 and zfar > znear");
  std::vector<int> parent(scene.nodes.size(), -1);
  for (int i = 0; i < n_node; ++i) {
    const auto& n = scene.nodes[static_cast<std::size_t>(i)];
    const std::string where = "node '" + n.name + "'";
    check_extras(n.extras_json, where);
    if (n.mesh >= n_mesh) throw Error(where + ": mesh index out of range");
    if (n.camera >= n_cam) throw Error(where + ": camera index out of range");
    std::vector<double> trs(n.translation.begin(), n.translation.end());
    trs.insert(trs.end(), n.rotation.begin(), n.rotation.end());
    trs.insert(trs.end(), n.scale.begin(), n.scale.end());
    if (!all_finite(trs)) throw Error(where + ": non-finite transform");
    double q2 = 0;
    for (double c : n.rotation) q2 += c * c;
    if (std::abs(std::sqrt(q2) - 1.0) > kUnitQuaternionTolerance) throw Error(where + ": rotation is not a unit quaternion");
    for (int c : n.children) {
      if (c < 0 || c >= n_node || c == i) throw Error(where + ": child index out of range");
      if (parent[static_cast<std::size_t>(c)] != -1) throw Error(where + ": node " + std::to_string(c) + " has two parents");
      parent[static_cast<std::size_t>(c)] = i;
    }
  }
  for (int r : scene.root_nodes) {
    if (r < 0 || r >= n_node) throw Error("scene: root node index out of range");
    if (parent[static_cast<std::size_t>(r)] != -1) throw Error("scene: root node '" + scene.nodes[static_cast<std::size_t>(r)].name + "' has a parent");
  }
  for (const auto& a : scene.animations) {
    for (const auto& t : a.tracks) {
      const std::string where = "animation '" + a.name + "'";
      if (t.node < 0 || t.node >= n_node) throw Error(where + ": track targets a missing node");
      if (t.times.empty()) throw Error(where + ": track has no keys");
      for (std::size_t k = 0; k < t.times.size(); ++k)
        if (!std::isfinite(t.times[k]) || t.times[k] < 0 || (k > 0 && !(float(t.times[k]) > float(t.times[k - 1]))))
          throw Error(where + ": key times must be finite, >= 0 and strictly increasing (as float)");
      std::size_t per_key = static_cast<std::size_t>(components_of(t.path)) *
                            (t.interpolation == AnimationInterpolation::CubicSpline ? 3 : 1);
      if (t.values.size() != per_key * t.times.size())
        throw Error(where + ": track on node '" + scene.nodes[static_cast<std::size_t>(t.node)].name + "' has " +
                    std::to_string(t.values.size()) + " values for " + std::to_string(t.times.size()) + " keys");
      if (!all_finite(t.values)) throw Error(where + ": non-finite key value");
    }
  }
}

std::vector<std::uint8_t> encode_glb(const SceneDescription& scene) {
  validate_scene(scene);
  BufferBuilder buffer;
  json doc = build_document(scene, buffer);
  if (!buffer.bytes().empty()) doc["buffers"] = json::array({{{"byteLength", buffer.bytes().size()}}});
  std::string text = doc.dump();
  while (text.size() % 4 != 0) text.push_back(' ');
  const std::vector<std::uint8_t>& bin = buffer.bytes();
  std::size_t total = 12 + 8 + text.size() + (bin.empty() ? 0 : 8 + bin.size());
  if (total > std::numeric_limits<std::uint32_t>::max()) throw Error("scene: too large for a .glb (over 4 GiB)");
  std::vector<std::uint8_t> out;
  out.reserve(total);
  append_u32(out, kGlbMagic);
  append_u32(out, 2);
  append_u32(out, static_cast<std::uint32_t>(total));
  append_u32(out, static_cast<std::uint32_t>(text.size()));
  append_u32(out, kGlbChunkJson);
  out.insert(out.end(), text.begin(), text.end());
  if (!bin.empty()) {
    append_u32(out, static_cast<std::uint32_t>(bin.size()));
    append_u32(out, kGlbChunkBin);
    out.insert(out.end(), bin.begin(), bin.end());
  }
  return out;
}

void write_gltf_scene(const SceneDescription& scene, const std::string& path, const GltfWriteOptions& options) {
  std::filesystem::path p(path);
  const std::string ext = lower(p.extension().string());
  if (ext == ".glb") {
    std::vector<std::uint8_t> bytes = encode_glb(scene);
    write_file_atomic(path, bytes.data(), bytes.size());
    return;
  }
  if (ext != ".gltf") throw Error(path + ": scene output must end in .glb or .gltf");
  validate_scene(scene);
  BufferBuilder buffer;
  json doc = build_document(scene, buffer);
  if (!buffer.bytes().empty()) {
    json b = {{"byteLength", buffer.bytes().size()}};
    if (options.embed_buffer) {
      b["uri"] = "data:application/octet-stream;base64," + base64(buffer.bytes());
    } else {
      std::filesystem::path bin = p;
      bin.replace_extension(".bin");
      write_file_atomic(bin.string(), buffer.bytes().data(), buffer.bytes().size());
      b["uri"] = bin.filename().string();
    }
    doc["buffers"] = json::array({b});
  }
  write_text_atomic(path, doc.dump(1) + "\n");
}

std::size_t count_triangles(const SceneDescription& scene) {
  std::vector<std::size_t> per_mesh;
  for (const auto& m : scene.meshes) {
    std::size_t n = 0;
    for (const auto& p : m.primitives) n += p.indices.size() / 3;
    per_mesh.push_back(n);
  }
  std::size_t total = 0;
  for (const auto& node : scene.nodes)
    if (node.mesh >= 0) total += per_mesh[static_cast<std::size_t>(node.mesh)];
  return total;
}

}  // namespace r2s2::scenes
