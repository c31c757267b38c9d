#include "r2s2/core/radar_config.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "test_util.h"

namespace r2s2 {
namespace {

// Preset figures in the issue are quoted to 2-3 significant digits.
constexpr double kQuotedFigureTolerance = 0.01;  // relative

TEST(RadarConfig, PaperPresetMatchesThePaper) {
  RadarConfig c = load_radar_config(test::preset("paper-16ch"));
  EXPECT_EQ(c.num_virtual_channels(), 16);
  EXPECT_EQ(c.waveform.samples_per_chirp, 256);
  EXPECT_EQ(c.waveform.chirp_loops_per_frame, 48);
  EXPECT_EQ(c.waveform.sampling, Sampling::Real);
  EXPECT_NEAR(c.centre_frequency_hz() / 79e9, 1.0, kQuotedFigureTolerance);
  EXPECT_NEAR(c.max_range_m() / 64.0, 1.0, kQuotedFigureTolerance);
  EXPECT_NEAR(c.max_velocity_mps() / 5.8, 1.0, kQuotedFigureTolerance);
  EXPECT_DOUBLE_EQ(c.antenna.azimuth_fov_deg, 100.0);
  EXPECT_EQ(c.range_bins(), 128);
  UniformLine ula = c.azimuth_ula();
  ASSERT_EQ(ula.channels.size(), 16u);
  for (int i = 0; i < 16; ++i) EXPECT_EQ(ula.channels[i], i);
  EXPECT_NEAR(ula.spacing_m / (c.wavelength_m() / 2), 1.0, kQuotedFigureTolerance);
}

TEST(RadarConfig, DerivedQuantitiesFollowTheirFormulas) {
  RadarConfig c = load_radar_config(test::preset("awr1843-usrr"));
  const auto& w = c.waveform;
  EXPECT_DOUBLE_EQ(c.max_range_m(), w.sample_rate_hz * kSpeedOfLight / (2 * w.chirp_slope_hz_per_s));
  EXPECT_DOUBLE_EQ(c.range_resolution_m(), kSpeedOfLight / (2 * w.chirp_slope_hz_per_s * w.samples_per_chirp / w.sample_rate_hz));
  EXPECT_NEAR(c.loop_period_s(), 192e-6, 1e-12);
  EXPECT_NEAR(c.chirp_period_s(), 64e-6, 1e-12);
  EXPECT_DOUBLE_EQ(c.max_velocity_mps(), c.wavelength_m() / (4 * c.loop_period_s()));
  EXPECT_DOUBLE_EQ(c.velocity_resolution_mps(), c.wavelength_m() / (2 * 32 * c.loop_period_s()));
  // Complex sampling: range_bins * resolution = max range.
  EXPECT_NEAR(c.range_bins() * c.range_resolution_m(), c.max_range_m(), 1e-9);
  EXPECT_EQ(c.num_virtual_channels(), 12);
  UniformLine ula = c.azimuth_ula();
  EXPECT_EQ(ula.channels, (std::vector<int>{0, 1, 2, 3, 8, 9, 10, 11}));
  auto va = c.virtual_array();
  EXPECT_EQ(va[4].tx, 1);
  EXPECT_EQ(va[4].tdm_slot, 1);
  EXPECT_GT(va[4].position_m[1], 0.0);  // Tx2 raised
}

TEST(RadarConfig, AllPresetsLoadAndRoundTrip) {
  for (const char* name : {"paper-16ch", "awr1843-usrr", "awr1843-mrr", "ti-cascade-12x16"}) {
    RadarConfig a = load_radar_config(test::preset(name));
    RadarConfig b = radar_config_from_json(radar_config_to_json(a), "roundtrip");
    EXPECT_EQ(radar_config_to_json(a), radar_config_to_json(b)) << name;
    EXPECT_EQ(a.name, name);
  }
  RadarConfig cas = load_radar_config(test::preset("ti-cascade-12x16"));
  EXPECT_EQ(cas.num_virtual_channels(), 192);
  EXPECT_EQ(cas.azimuth_ula().channels.size(), 144u);
}

TEST(RadarConfig, SaveIsAtomicAndReloads) {
  auto dir = std::filesystem::temp_directory_path() / "r2s2_cfg_test";
  std::filesystem::create_directories(dir);
  RadarConfig a = load_radar_config(test::preset("awr1843-mrr"));
  save_radar_config(a, (dir / "x.json").string());
  RadarConfig b = load_radar_config((dir / "x.json").string());
  EXPECT_EQ(radar_config_to_json(a), radar_config_to_json(b));
  for (auto& e : std::filesystem::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos);
  std::filesystem::remove_all(dir);
}

// Each bad input must fail with a message naming the key and the reason.
void expect_error(const std::string& text, const std::string& must_contain) {
  try {
    radar_config_from_json(text, "bad.json");
    FAIL() << "accepted: " << must_contain;
  } catch (const Error& e) {
    std::string msg = e.what();
    EXPECT_NE(msg.find("bad.json"), std::string::npos) << msg;
    EXPECT_NE(msg.find(must_contain), std::string::npos) << msg;
  }
}

// Replaces the value at a dotted key path of the usrr preset with `replacement` (JSON text).
std::string edit(const std::string& path, const std::string& replacement) {
  nlohmann::json doc = nlohmann::json::parse(read_text_file(test::preset("awr1843-usrr")));
  nlohmann::json* node = &doc;
  std::size_t start = 0;
  while (true) {
    auto dot = path.find('.', start);
    std::string key = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (dot == std::string::npos) {
      (*node)[key] = nlohmann::json::parse(replacement);
      break;
    }
    node = &(*node)[key];
    start = dot + 1;
  }
  return doc.dump(2);
}

TEST(RadarConfig, BadInputsNameKeyAndReason) {
  expect_error(edit("waveform.sample_rate_hz", "-1"), "waveform.sample_rate_hz");
  expect_error(edit("waveform.sample_rate_hz", "0"), "must be positive");
  expect_error(edit("waveform.ramp_end_time_s", "30e-6"), "longer than the ramp");
  expect_error(edit("waveform.sampling", "\"iq\""), "waveform.sampling");
  expect_error(edit("waveform.samples_per_chirp", "1.5"), "must be an integer");
  expect_error(edit("waveform.chirp_loops_per_frame", "0"), "chirp_loops_per_frame");
  expect_error(edit("array.tdm_tx_order", "[0, 0, 1]"), "fires twice");
  expect_error(edit("array.tdm_tx_order", "[0, 5]"), "not a transmitter");
  expect_error(edit("hardware.adc_bits", "40"), "hardware.adc_bits");
  expect_error(edit("antenna.pattern", "\"dipole\""), "antenna.pattern");
  expect_error("{\"name\": \"x\"}", "'waveform': is required");
  expect_error("{not json", "malformed JSON");
  expect_error(edit("colour", "1"), "'colour': is not a known key");
  expect_error(edit("waveform.idle_time_us", "1e-6"), "'waveform.idle_time_us': is not a known key");
  expect_error(edit("array.tx_positions_m", "[[0, 0]]"), "array.tx_positions_m");
  expect_error(edit("array.tx_positions_m", "[[0,0,0],[0,0,0],[0.001,0,0]]"), "coincide");
  // Regression (issue 15): sizes and rates far beyond any radar fail with the limit, not with bad_alloc.
  {
    nlohmann::json doc = nlohmann::json::parse(edit("waveform.samples_per_chirp", "1000000000"));
    doc["waveform"]["ramp_end_time_s"] = 1000.0;  // so that only the size is wrong
    doc["waveform"]["frame_period_s"] = 0.0;
    expect_error(doc.dump(), "ADC samples per frame (kMaxAdcSamplesPerFrame");
  }
  expect_error(edit("waveform.sample_rate_hz", "1e308"), "is above the limit");
  std::string text = read_text_file(test::preset("awr1843-usrr"));
  RadarConfig c = radar_config_from_json(text, "ok");
  c.array.tx_positions_m[2] = c.array.tx_positions_m[0];
  try {
    c.validate();
    FAIL() << "coincident channels accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("coincide"), std::string::npos);
  }
}

}  // namespace
}  // namespace r2s2
