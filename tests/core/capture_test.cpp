#include "r2s2/core/capture.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "capture_test_util.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"

namespace r2s2 {
namespace {

using nlohmann::json;

// Decoded samples are small integers held exactly in float.
constexpr float kExact = 0.0f;

// Every element of (chirp, rx, sample) with a distinct I and Q (within 12 bits, so every ADC width holds it).
struct Samples {
  int chirps, rx, samples;
  std::vector<int> i, q;  // (chirp, rx, sample) order
  int at(const std::vector<int>& v, int c, int r, int s) const { return v[(c * rx + r) * samples + s]; }
};

Samples random_samples(int chirps, int rx, int samples, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> d(-2048, 2047);
  Samples x{chirps, rx, samples, {}, {}};
  for (int n = 0; n < chirps * rx * samples; ++n) {
    x.i.push_back(d(rng));
    x.q.push_back(d(rng));
  }
  return x;
}

// Writers follow the layout rules word by word (docs/capture.md), independently of the decoder.
std::vector<std::uint8_t> two_lane_complex(const Samples& x, bool swap) {
  std::vector<std::uint8_t> out;
  std::vector<int> flat_i = x.i, flat_q = x.q;  // the 2-lane stream runs (chirp, rx, sample)
  for (std::size_t n = 0; n < flat_i.size(); n += 2) {
    const int a = swap ? flat_q[n] : flat_i[n], b = swap ? flat_q[n + 1] : flat_i[n + 1];
    const int c = swap ? flat_i[n] : flat_q[n], d = swap ? flat_i[n + 1] : flat_q[n + 1];
    for (int w : {a, b, c, d}) test::push_word(out, w);
  }
  return out;
}

std::vector<std::uint8_t> four_lane(const Samples& x, bool complex, bool swap) {
  std::vector<std::uint8_t> out;
  for (int c = 0; c < x.chirps; ++c)
    for (int s = 0; s < x.samples; ++s) {
      const std::vector<int>& first = swap ? x.q : x.i;
      const std::vector<int>& second = swap ? x.i : x.q;
      for (int r = 0; r < x.rx; ++r) test::push_word(out, x.at(first, c, r, s));
      if (complex)
        for (int r = 0; r < x.rx; ++r) test::push_word(out, x.at(second, c, r, s));
    }
  return out;
}

void expect_decoded(const Array3<cfloat>& got, const Samples& x, bool complex) {
  ASSERT_EQ(got.dim(0), static_cast<std::size_t>(x.chirps));
  ASSERT_EQ(got.dim(1), static_cast<std::size_t>(x.rx));
  ASSERT_EQ(got.dim(2), static_cast<std::size_t>(x.samples));
  for (int c = 0; c < x.chirps; ++c)
    for (int r = 0; r < x.rx; ++r)
      for (int s = 0; s < x.samples; ++s) {
        ASSERT_NEAR(got(c, r, s).real(), static_cast<float>(x.at(x.i, c, r, s)), kExact) << c << " " << r << " " << s;
        ASSERT_NEAR(got(c, r, s).imag(), complex ? static_cast<float>(x.at(x.q, c, r, s)) : 0.0f, kExact);
      }
}

TEST(CaptureLayout, TwoLaneComplexLiteralGroup) {
  // "I0 I1 Q0 Q1": words 1 2 3 4 are s0 = 1 + 3j, s1 = 2 + 4j.
  std::vector<std::uint8_t> b;
  for (int w : {1, 2, 3, 4, -5, -6, -7, -8}) test::push_word(b, w);
  SampleFormat f;
  Array3<cfloat> x = decode_adc_stream(b.data(), b.size(), f, 1, 1, 4);
  EXPECT_EQ(x(0, 0, 0), cfloat(1, 3));
  EXPECT_EQ(x(0, 0, 1), cfloat(2, 4));
  EXPECT_EQ(x(0, 0, 2), cfloat(-5, -7));
  EXPECT_EQ(x(0, 0, 3), cfloat(-6, -8));
  f.iq_swap = true;  // "Q0 Q1 I0 I1"
  x = decode_adc_stream(b.data(), b.size(), f, 1, 1, 4);
  EXPECT_EQ(x(0, 0, 0), cfloat(3, 1));
  EXPECT_EQ(x(0, 0, 1), cfloat(4, 2));
}

TEST(CaptureLayout, TwoLaneComplexRxBlocksWithinAChirp) {
  const Samples x = random_samples(3, 4, 6, 1);
  for (bool swap : {false, true}) {
    SampleFormat f;
    f.iq_swap = swap;
    const auto b = two_lane_complex(x, swap);
    expect_decoded(decode_adc_stream(b.data(), b.size(), f, 3, 4, 6), x, true);
  }
}

TEST(CaptureLayout, TwoLaneReal) {
  const Samples x = random_samples(2, 4, 8, 2);
  std::vector<std::uint8_t> b;
  for (int v : x.i) test::push_word(b, v);
  SampleFormat f;
  f.sampling = Sampling::Real;
  expect_decoded(decode_adc_stream(b.data(), b.size(), f, 2, 4, 8), x, false);
}

TEST(CaptureLayout, FourLaneComplexAndReal) {
  // Literal group for 2 Rx: I(rx0) I(rx1) Q(rx0) Q(rx1) of sample 0, then of sample 1.
  std::vector<std::uint8_t> lit;
  for (int w : {10, 20, 11, 21, 30, 40, 31, 41}) test::push_word(lit, w);
  SampleFormat f;
  f.layout = LvdsLayout::FourLane;
  Array3<cfloat> y = decode_adc_stream(lit.data(), lit.size(), f, 1, 2, 2);
  EXPECT_EQ(y(0, 0, 0), cfloat(10, 11));
  EXPECT_EQ(y(0, 1, 0), cfloat(20, 21));
  EXPECT_EQ(y(0, 0, 1), cfloat(30, 31));
  EXPECT_EQ(y(0, 1, 1), cfloat(40, 41));

  const Samples x = random_samples(3, 4, 5, 3);
  for (bool swap : {false, true}) {
    f.iq_swap = swap;
    const auto b = four_lane(x, true, swap);
    expect_decoded(decode_adc_stream(b.data(), b.size(), f, 3, 4, 5), x, true);
  }
  f.iq_swap = false;
  f.sampling = Sampling::Real;
  const auto b = four_lane(x, false, false);
  expect_decoded(decode_adc_stream(b.data(), b.size(), f, 3, 4, 5), x, false);
}

TEST(CaptureLayout, AdcWidthsSignExtendAndOffsetBinary) {
  // 12-bit samples arrive zero-padded or already sign-extended; both mean the same value.
  EXPECT_EQ(decode_adc_word(0x0FFB, 12, false), -5);
  EXPECT_EQ(decode_adc_word(0xFFFB, 12, false), -5);
  EXPECT_EQ(decode_adc_word(0x07FF, 12, false), 2047);
  EXPECT_EQ(decode_adc_word(0x0800, 12, false), -2048);
  EXPECT_EQ(decode_adc_word(0x3FFF, 14, false), -1);
  EXPECT_EQ(decode_adc_word(0x1FFF, 14, false), 8191);
  EXPECT_EQ(decode_adc_word(0x8000, 16, false), -32768);
  EXPECT_EQ(decode_adc_word(0x7FFF, 16, false), 32767);
  // Offset binary: code 0 is the most negative value, mid-scale is zero.
  EXPECT_EQ(decode_adc_word(0x0000, 16, true), -32768);
  EXPECT_EQ(decode_adc_word(0x8000, 16, true), 0);
  EXPECT_EQ(decode_adc_word(0xFFFF, 16, true), 32767);
  EXPECT_EQ(decode_adc_word(0x0800, 12, true), 0);
  EXPECT_EQ(decode_adc_word(0x0000, 12, true), -2048);
  EXPECT_EQ(decode_adc_word(0x2000, 14, true), 0);

  // A whole 12-bit offset-binary 2-lane stream.
  const Samples x = random_samples(2, 2, 4, 4);
  std::vector<std::uint8_t> b;
  for (std::size_t n = 0; n < x.i.size(); n += 2)
    for (int w : {x.i[n], x.i[n + 1], x.q[n], x.q[n + 1]}) test::push_word(b, w + 2048);
  SampleFormat f;
  f.adc_bits = 12;
  f.offset_binary = true;
  expect_decoded(decode_adc_stream(b.data(), b.size(), f, 2, 2, 4), x, true);
  // The same values as 12-bit two's complement with garbage above bit 11 ignored.
  b.clear();
  for (std::size_t n = 0; n < x.i.size(); n += 2)
    for (int w : {x.i[n], x.i[n + 1], x.q[n], x.q[n + 1]}) test::push_word(b, (w & 0x0FFF) | 0x5000);
  f.offset_binary = false;
  expect_decoded(decode_adc_stream(b.data(), b.size(), f, 2, 2, 4), x, true);
}

TEST(CaptureLayout, WrongSizesAndFormatsAreErrors) {
  std::vector<std::uint8_t> b(64, 0);
  SampleFormat f;
  try {
    decode_adc_stream(b.data(), 60, f, 2, 2, 4);
    FAIL() << "size mismatch accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("need 64 bytes, found 60"), std::string::npos) << e.what();
  }
  f.adc_bits = 10;
  EXPECT_THROW(decode_adc_stream(b.data(), 64, f, 2, 2, 4), Error);
  f.adc_bits = 16;
  f.sampling = Sampling::Real;
  f.iq_swap = true;
  EXPECT_THROW(decode_adc_stream(b.data(), 32, f, 2, 2, 4), Error);
  SampleFormat odd;  // 2-lane complex packs pairs: 3 samples cannot be laid out
  EXPECT_THROW(decode_adc_stream(b.data(), 12, odd, 1, 1, 3), Error);
}

// ---------------------------------------------------------------------------------------------------------
// Descriptions

json small_capture_json() {
  return {{"name", "bench"},
          {"sample_format", {{"lvds_layout", "2-lane"}, {"sampling", "complex"}}},
          {"recording", {{"files", "rec_*.bin"}}},
          {"subframes",
           {{{"name", "a"}, {"radar", test::small_radar_json("a", 1, 2, 2, 4)}},
            {{"name", "b"}, {"radar", test::small_radar_json("b", 2, 2, 3, 8)}, {"chirps", 6}}}},
          {"default_subframe", "b"}};
}

std::string error_of(const json& j) {
  try {
    capture_description_from_json(j.dump(), "test.json", "");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(CaptureDescription, SizesAndSubframes) {
  CaptureDescription c = capture_description_from_json(small_capture_json().dump(), "test.json", "");
  ASSERT_EQ(c.subframes.size(), 2u);
  // a: 2 chirps x 2 rx x 4 samples x 2 words x 2 bytes; b: 6 x 2 x 8 x 4.
  EXPECT_EQ(c.subframe_bytes(0), 2u * 2 * 4 * 4);
  EXPECT_EQ(c.subframe_bytes(1), 6u * 2 * 8 * 4);
  EXPECT_EQ(c.subframe_offset(1), c.subframe_bytes(0));
  EXPECT_EQ(c.frame_bytes(), c.subframe_bytes(0) + c.subframe_bytes(1));
  EXPECT_EQ(c.find_subframe(""), 1u);
  EXPECT_EQ(c.find_subframe("a"), 0u);
  EXPECT_THROW(c.find_subframe("zzz"), Error);
  // Round trip through the normalised JSON (radars embedded).
  CaptureDescription d = capture_description_from_json(capture_description_to_json(c), "roundtrip", "");
  EXPECT_EQ(capture_description_to_json(c), capture_description_to_json(d));
}

TEST(CaptureDescription, BadDescriptionsNameTheKey) {
  auto expect_error = [](json j, const std::string& needle) {
    const std::string e = error_of(j);
    EXPECT_NE(e.find(needle), std::string::npos) << "wanted '" << needle << "' in: " << e;
  };
  json j = small_capture_json();
  j["colour"] = "red";
  expect_error(j, "key 'colour': is not a known key");
  j = small_capture_json();
  j["sample_format"]["lvds_layout"] = "3-lane";
  expect_error(j, "sample_format.lvds_layout");
  j = small_capture_json();
  j["sample_format"]["adc_bits"] = 10;
  expect_error(j, "sample_format.adc_bits");
  j = small_capture_json();
  j["sample_format"]["sampling"] = "real";
  j["sample_format"]["iq_swap"] = true;
  expect_error(j, "sample_format.iq_swap");
  j = small_capture_json();
  j["sample_format"]["sampling"] = "real";  // radars say complex
  expect_error(j, "but sample_format.sampling is real");
  j = small_capture_json();
  j["subframes"][1]["chirps"] = 5;
  expect_error(j, "subframes[1].chirps");
  j = small_capture_json();
  j["subframes"][1]["name"] = "a";
  expect_error(j, "listed twice");
  j = small_capture_json();
  j["subframes"][0]["radar"] = "no-such-radar.json";
  expect_error(j, "does not exist");
  j = small_capture_json();
  j["subframes"][0]["radar"]["waveform"]["samples_per_chirp"] = -1;
  expect_error(j, "samples_per_chirp");
  j = small_capture_json();
  j["frame_bytes"] = 1000;
  expect_error(j, "frame_bytes");
  j = small_capture_json();
  j["default_subframe"] = "c";
  expect_error(j, "default_subframe");
  j = small_capture_json();
  j["recording"]["files"] = "dir*/x.bin";
  expect_error(j, "wildcards are allowed in the file name only");
  j = small_capture_json();
  j["recording"]["byte_offset"] = -4;
  expect_error(j, "recording.byte_offset");
  j = small_capture_json();
  j["recording"]["file_format"] = "pcap";
  expect_error(j, "recording.file_format");
  j = small_capture_json();
  j["radar"] = test::small_radar_json("x", 1, 1, 2, 4);
  expect_error(j, "not both");
  EXPECT_NE(error_of(json::parse("[1, 2]")).find("test.json"), std::string::npos);
}

TEST(CaptureDescription, RadarPatchAndSingleProfile) {
  json j = small_capture_json();
  j["subframes"][0]["radar_patch"] = {{"name", "a-slow"}, {"waveform", {{"idle_time_s", 23e-6}}}};
  CaptureDescription c = capture_description_from_json(j.dump(), "test.json", "");
  EXPECT_EQ(c.subframes[0].radar.name, "a-slow");
  EXPECT_DOUBLE_EQ(c.subframes[0].radar.waveform.idle_time_s, 23e-6);
  j["subframes"][0]["radar_patch"] = {{"waveform", {{"idle_tme_s", 23e-6}}}};  // typo caught by the radar reader
  EXPECT_NE(error_of(j).find("idle_tme_s"), std::string::npos);

  json single = {{"name", "one"},
                 {"sample_format", {{"lvds_layout", "4-lane"}, {"sampling", "real"}}},
                 {"recording", {{"files", "x.bin"}}},
                 {"radar", test::small_radar_json("r", 1, 4, 2, 8, "real")}};
  CaptureDescription s = capture_description_from_json(single.dump(), "single.json", "");
  ASSERT_EQ(s.subframes.size(), 1u);
  EXPECT_EQ(s.find_subframe(""), 0u);
  EXPECT_EQ(s.frame_bytes(), 2u * 4 * 8 * 2);
}

TEST(CaptureDescription, ShippedDescriptionsLoad) {
  CaptureDescription road = load_capture_description(test::capture_preset("awr1843-road"));
  ASSERT_EQ(road.subframes.size(), 3u);
  EXPECT_EQ(road.frame_bytes(), 1835008u);  // README: every file is exactly one frame long
  EXPECT_EQ(road.recording.byte_offset, 1456u);
  const CaptureSubframe& usrr = road.subframes[road.find_subframe("")];
  EXPECT_EQ(usrr.name, "usrr");
  EXPECT_EQ(usrr.radar.num_virtual_channels(), 12);
  EXPECT_EQ(usrr.chirps(), 96);
  EXPECT_DOUBLE_EQ(road.subframes[1].radar.waveform.idle_time_s, 23e-6);
  // README antenna layout: Tx1 x=0, Tx2 x=2 raised by one pitch, Tx3 x=4; TDM order Tx1, Tx2, Tx3.
  const auto va = usrr.radar.virtual_array();
  const double pitch = usrr.radar.array.rx_positions_m[1][0] - usrr.radar.array.rx_positions_m[0][0];
  constexpr double kPositionTolerance_m = 1e-8;  // presets are written to 1 nm
  const int expected_x[12] = {0, 1, 2, 3, 2, 3, 4, 5, 4, 5, 6, 7};
  for (int c = 0; c < 12; ++c) {
    EXPECT_NEAR(va[c].position_m[0], expected_x[c] * pitch, kPositionTolerance_m) << c;
    EXPECT_NEAR(va[c].position_m[1], (c >= 4 && c < 8) ? pitch : 0.0, kPositionTolerance_m) << c;
  }
  EXPECT_EQ(usrr.radar.azimuth_ula().channels, (std::vector<int>{0, 1, 2, 3, 8, 9, 10, 11}));

  CaptureDescription corner = load_capture_description(test::capture_preset("iwr6843-corner-reflector"));
  EXPECT_EQ(corner.frame_bytes(), 786432u);  // README: 64 loops x 12 channels x 256 complex samples
  EXPECT_EQ(corner.subframes[0].radar.num_virtual_channels(), 12);
  EXPECT_EQ(corner.subframes[0].radar.azimuth_ula().channels, (std::vector<int>{0, 1, 2, 3, 8, 9, 10, 11}));
}

TEST(CaptureFiles, GlobIsInNumericOrder) {
  const std::string dir = test::temp_dir("glob_test");
  for (const char* n : {"10.bin", "2.bin", "1.bin", "adc_Raw_0.bin", "notes.txt", "010x.bin"})
    test::write_bytes(dir + "/" + n, {0});
  std::vector<std::string> got = glob_numeric(dir + "/*.bin");
  std::vector<std::string> names;
  for (const auto& p : got) names.push_back(std::filesystem::path(p).filename().string());
  EXPECT_EQ(names, (std::vector<std::string>{"1.bin", "2.bin", "10.bin", "010x.bin", "adc_Raw_0.bin"}));
  EXPECT_TRUE(numeric_less("adc_data_Raw_2.bin", "adc_data_Raw_10.bin"));
  EXPECT_FALSE(numeric_less("6010.bin", "6009.bin"));
  EXPECT_TRUE(glob_numeric(dir + "/*.dat").empty());

  json j = small_capture_json();
  j["recording"]["files"] = "sub/*.bin";
  CaptureDescription c = capture_description_from_json(j.dump(), "test.json", dir);
  EXPECT_THROW(resolve_recording_files(c), Error);  // dir/sub does not exist
  EXPECT_EQ(resolve_recording_files(c, dir).size(), 5u);  // --input replaces the directory part
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace r2s2
