#pragma once
// Helpers for capture/import/calibration tests: where the shared real recordings are, small radar configs,
// and DCA1000 byte streams written independently of the decoder (from the layout rules in docs/capture.md).
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "test_util.h"

namespace r2s2::test {

// The shared recordings: $R2S2_REAL_DATA, or ../shared/realdata beside the source tree.
inline std::string real_data_dir() {
  const char* env = std::getenv("R2S2_REAL_DATA");
  if (env && *env) return env;
  return source_dir() + "/../shared/realdata";
}
inline std::string capture_preset(const std::string& name) { return source_dir() + "/configs/captures/" + name + ".json"; }

#define R2S2_REQUIRE_REAL_DATA(subdir)                                                                        \
  do {                                                                                                     \
    const std::string real_dir_ = ::r2s2::test::real_data_dir() + "/" + (subdir);                        \
    if (!std::filesystem::is_directory(real_dir_))                                                         \
      GTEST_SKIP() << "real recording " << real_dir_                                                       \
                   << " not found: set R2S2_REAL_DATA to the directory holding the shared recordings";    \
  } while (0)

// A fresh temporary directory per test.
inline std::string temp_dir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / ("r2s2_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

inline void write_bytes(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

inline void push_word(std::vector<std::uint8_t>& out, int value) {
  const std::uint16_t w = static_cast<std::uint16_t>(value);
  out.push_back(static_cast<std::uint8_t>(w & 0xff));
  out.push_back(static_cast<std::uint8_t>(w >> 8));
}

// A small TDM radar as JSON: Rx at x = 0..rx-1 pitches and Tx k at x = k * rx pitches, so the virtual array
// (Tx slot major, Rx minor) is one uniform line.
inline nlohmann::json small_radar_json(const std::string& name, int tx, int rx, int loops, int samples,
                                       const std::string& sampling = "complex") {
  const double pitch = 0.0019;
  nlohmann::json txp = nlohmann::json::array(), rxp = nlohmann::json::array(), order = nlohmann::json::array();
  for (int t = 0; t < tx; ++t) {
    txp.push_back({t * rx * pitch, 0.0, 0.0});
    order.push_back(t);
  }
  for (int r = 0; r < rx; ++r) rxp.push_back({r * pitch, 0.0, 0.0});
  return {{"name", name},
          {"waveform",
           {{"start_frequency_hz", 77e9}, {"chirp_slope_hz_per_s", 30e12}, {"sample_rate_hz", 10e6},
            {"samples_per_chirp", samples}, {"adc_start_time_s", 5e-6}, {"idle_time_s", 10e-6},
            {"ramp_end_time_s", 40e-6}, {"chirp_loops_per_frame", loops}, {"sampling", sampling}}},
          {"array", {{"tx_positions_m", txp}, {"rx_positions_m", rxp}, {"tdm_tx_order", order}}}};
}

// DCA1000 Raw packet file image of a data stream: 4-byte sequence number (from 1), 6-byte count of the bytes
// sent before the packet, payload. Packets listed in `drop` (0-based) are left out, as if lost on the link.
inline std::vector<std::uint8_t> packetize(const std::vector<std::uint8_t>& stream, std::size_t payload,
                                           const std::vector<std::size_t>& drop = {}) {
  std::vector<std::uint8_t> out;
  for (std::size_t k = 0, pos = 0; pos < stream.size(); ++k, pos += payload) {
    bool dropped = false;
    for (std::size_t d : drop) dropped |= (d == k);
    if (dropped) continue;
    const std::uint64_t seq = k + 1, count = pos;
    for (int b = 0; b < 4; ++b) out.push_back(static_cast<std::uint8_t>(seq >> (8 * b)));
    for (int b = 0; b < 6; ++b) out.push_back(static_cast<std::uint8_t>(count >> (8 * b)));
    const std::size_t n = std::min(payload, stream.size() - pos);
    out.insert(out.end(), stream.begin() + static_cast<long>(pos), stream.begin() + static_cast<long>(pos + n));
  }
  return out;
}

}  // namespace r2s2::test
