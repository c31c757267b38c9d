#pragma once
// Test-side reader of .glb files, written independently of the library's writer, so that tests check
// what lands in the file: the JSON, accessor data, and LINEAR sampler evaluation from the stored keys.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace r2s2::test {

struct Glb {
  nlohmann::json doc;
  std::vector<std::uint8_t> bin;

  // Reads accessor i as doubles (float, uint16 or uint32 components), tightly packed.
  std::vector<double> accessor(int i) const {
    const auto& a = doc.at("accessors").at(static_cast<std::size_t>(i));
    const auto& v = doc.at("bufferViews").at(a.at("bufferView").get<std::size_t>());
    const std::size_t offset = v.value("byteOffset", std::size_t{0}) + a.value("byteOffset", std::size_t{0});
    const std::string type = a.at("type");
    const std::size_t width = type == "SCALAR" ? 1 : type == "VEC3" ? 3 : type == "VEC4" ? 4 : 0;
    const std::size_t n = a.at("count").get<std::size_t>() * width;
    const int component = a.at("componentType");
    std::vector<double> out(n);
    for (std::size_t k = 0; k < n; ++k) {
      if (component == 5126) {
        float f;
        std::memcpy(&f, bin.data() + offset + 4 * k, 4);
        out[k] = f;
      } else if (component == 5123) {
        std::uint16_t u;
        std::memcpy(&u, bin.data() + offset + 2 * k, 2);
        out[k] = u;
      } else {
        std::uint32_t u;
        std::memcpy(&u, bin.data() + offset + 4 * k, 4);
        out[k] = u;
      }
    }
    return out;
  }

  int node(const std::string& name) const {
    const auto& nodes = doc.at("nodes");
    for (std::size_t i = 0; i < nodes.size(); ++i)
      if (nodes[i].value("name", "") == name) return static_cast<int>(i);
    return -1;
  }

  // Input and output of the first channel animating (node, path); empty if none.
  bool channel(int node, const std::string& path, std::vector<double>& times, std::vector<double>& values,
               std::string& interpolation) const {
    if (!doc.contains("animations")) return false;
    for (const auto& a : doc["animations"])
      for (const auto& c : a["channels"]) {
        if (c["target"]["node"] != node || c["target"]["path"] != path) continue;
        const auto& s = a["samplers"][c["sampler"].get<std::size_t>()];
        times = accessor(s["input"]);
        values = accessor(s["output"]);
        interpolation = s.value("interpolation", "LINEAR");
        return true;
      }
    return false;
  }
};

inline std::uint32_t read_u32(const std::vector<std::uint8_t>& b, std::size_t at) {
  return std::uint32_t(b[at]) | std::uint32_t(b[at + 1]) << 8 | std::uint32_t(b[at + 2]) << 16 | std::uint32_t(b[at + 3]) << 24;
}

// Parses and checks the GLB container: header, 4-byte aligned JSON and BIN chunks.
inline Glb parse_glb(const std::vector<std::uint8_t>& bytes) {
  Glb g;
  EXPECT_GE(bytes.size(), 20u);
  EXPECT_EQ(read_u32(bytes, 0), 0x46546C67u);  // "glTF"
  EXPECT_EQ(read_u32(bytes, 4), 2u);
  EXPECT_EQ(read_u32(bytes, 8), bytes.size());
  const std::uint32_t json_len = read_u32(bytes, 12);
  EXPECT_EQ(read_u32(bytes, 16), 0x4E4F534Au);  // "JSON"
  EXPECT_EQ(json_len % 4, 0u);
  g.doc = nlohmann::json::parse(bytes.begin() + 20, bytes.begin() + 20 + json_len);
  const std::size_t bin_at = 20 + json_len;
  if (bin_at < bytes.size()) {
    const std::uint32_t bin_len = read_u32(bytes, bin_at);
    EXPECT_EQ(read_u32(bytes, bin_at + 4), 0x004E4942u);  // "BIN\0"
    EXPECT_EQ(bin_len % 4, 0u);
    EXPECT_EQ(bin_at + 8 + bin_len, bytes.size());
    g.bin.assign(bytes.begin() + static_cast<std::ptrdiff_t>(bin_at + 8), bytes.end());
  }
  return g;
}

// LINEAR interpolation of a stored sampler (vectors lerped, quaternions slerped), clamped at the ends.
inline std::vector<double> sample_linear(const std::vector<double>& times, const std::vector<double>& values, double t,
                                         std::size_t width) {
  std::size_t k = 0;
  while (k + 1 < times.size() && times[k + 1] <= t) ++k;
  if (k + 1 >= times.size()) return {values.end() - static_cast<std::ptrdiff_t>(width), values.end()};
  const double u = std::clamp((t - times[k]) / (times[k + 1] - times[k]), 0.0, 1.0);
  const double* a = values.data() + k * width;
  const double* b = values.data() + (k + 1) * width;
  std::vector<double> r(width);
  if (width == 4) {
    double d = 0;
    for (int c = 0; c < 4; ++c) d += a[c] * b[c];
    const double s = d < 0 ? -1.0 : 1.0;
    const double theta = std::acos(std::min(1.0, std::abs(d)));
    double wa = 1 - u, wb = u;
    if (theta > 1e-6) wa = std::sin((1 - u) * theta) / std::sin(theta), wb = std::sin(u * theta) / std::sin(theta);
    for (int c = 0; c < 4; ++c) r[static_cast<std::size_t>(c)] = wa * a[c] + s * wb * b[c];
    return r;
  }
  for (std::size_t c = 0; c < width; ++c) r[c] = a[c] * (1 - u) + b[c] * u;
  return r;
}

}  // namespace r2s2::test
