#include "r2s2/core/ti_import.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "capture_test_util.h"
#include "r2s2/core/dataset.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"

namespace r2s2 {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

// Samples are small integers, exact in float.
constexpr float kExact = 0.0f;

// A recording of two sub-frames: "pre" (1 Tx, 2 Rx, 2 loops, 4 samples) then "tdm" (2 Tx, 2 Rx, 3 loops,
// 8 samples). Every sample of the stream is I = n, Q = -n - 1 with n its position in the complex stream, so
// where a sample lands tells where it came from.
struct Bench {
  std::string dir;
  json description;
  std::vector<std::uint8_t> stream;  // the data stream: byte_offset bytes of junk, then frames
  std::size_t frame_bytes = 0, tdm_offset = 0;
};

constexpr std::size_t kJunkBytes = 12;

Bench make_bench(const std::string& name, int frames, std::size_t trailing_bytes) {
  Bench b;
  b.dir = test::temp_dir(name);
  b.description = {{"name", "bench"},
                   {"sample_format", {{"lvds_layout", "2-lane"}, {"sampling", "complex"}}},
                   {"recording", {{"files", "rec/cap_*.bin"}, {"byte_offset", kJunkBytes}}},
                   {"subframes",
                    {{{"name", "pre"}, {"radar", test::small_radar_json("pre", 1, 2, 2, 4)}},
                     {{"name", "tdm"}, {"radar", test::small_radar_json("tdm", 2, 2, 3, 8)}}}},
                   {"default_subframe", "tdm"}};
  b.tdm_offset = 2 * 2 * 4 * 4;
  b.frame_bytes = b.tdm_offset + 6 * 2 * 8 * 4;
  for (std::size_t k = 0; k < kJunkBytes; ++k) b.stream.push_back(0xEE);
  const std::size_t total_samples = (frames * b.frame_bytes + trailing_bytes) / 4;
  for (std::size_t n = 0; n < total_samples; n += 2) {
    const int i0 = static_cast<int>(n % 30000), i1 = static_cast<int>((n + 1) % 30000);
    for (int w : {i0, i1, -i0 - 1, -i1 - 1}) test::push_word(b.stream, w);
  }
  b.stream.resize(kJunkBytes + frames * b.frame_bytes + trailing_bytes);
  return b;
}

// Splits the stream over files at uneven places, named so that only numeric order puts them right.
void write_plain_files(const Bench& b, const std::vector<std::size_t>& cuts) {
  fs::create_directories(b.dir + "/rec");
  std::size_t start = 0;
  for (std::size_t k = 0; k <= cuts.size(); ++k) {
    const std::size_t end = k < cuts.size() ? cuts[k] : b.stream.size();
    test::write_bytes(b.dir + "/rec/cap_" + std::to_string(k * 5) + ".bin",
                      std::vector<std::uint8_t>(b.stream.begin() + static_cast<long>(start),
                                                b.stream.begin() + static_cast<long>(end)));
    start = end;
  }
}

CaptureDescription load(const Bench& b) {
  return capture_description_from_json(b.description.dump(), b.dir + "/bench.json", b.dir);
}

// The complex-stream index of TDM chirp `chirp` (firing order), rx, sample within frame `frame`.
int stream_index(const Bench& b, int frame, int chirp, int rx, int sample) {
  const std::size_t byte = frame * b.frame_bytes + b.tdm_offset + ((chirp * 2 + rx) * 8 + sample) * 4;
  return static_cast<int>((byte / 4) % 30000);
}

void expect_tdm_frame(const Bench& b, const AdcCube& cube, int frame) {
  ASSERT_EQ(cube.dim(0), 4u);  // 2 Tx slots x 2 Rx
  ASSERT_EQ(cube.dim(1), 3u);
  ASSERT_EQ(cube.dim(2), 8u);
  for (int slot = 0; slot < 2; ++slot)
    for (int rx = 0; rx < 2; ++rx)
      for (int loop = 0; loop < 3; ++loop)
        for (int s = 0; s < 8; ++s) {
          const int n = stream_index(b, frame, loop * 2 + slot, rx, s);
          ASSERT_NEAR(cube(slot * 2 + rx, loop, s).real(), static_cast<float>(n), kExact);
          ASSERT_NEAR(cube(slot * 2 + rx, loop, s).imag(), static_cast<float>(-n - 1), kExact);
        }
}

TEST(TiImport, MultiFileRecordingCutIntoFramesAfterTheOffset) {
  const std::size_t trailing = 100;
  Bench b = make_bench("import_multi", 3, trailing);
  write_plain_files(b, {7, 500, 1001});
  CaptureRecording rec(load(b));
  EXPECT_EQ(rec.files().size(), 4u);
  EXPECT_EQ(rec.complete_frames(), 3);
  EXPECT_EQ(rec.trailing_bytes(), trailing);
  for (int f = 0; f < 3; ++f) expect_tdm_frame(b, rec.read_frame(f, 1), f);
  EXPECT_THROW(rec.read_frame(3, 1), Error);  // the incomplete trailing frame is not a frame
  fs::remove_all(b.dir);
}

TEST(TiImport, WritesADatasetAndResumes) {
  Bench b = make_bench("import_dataset", 3, 40);
  write_plain_files(b, {1000});
  const CaptureDescription c = load(b);
  const std::string out = b.dir + "/ds";
  ImportOptions o;
  o.first_frame = 1;  // frames 1 and 2 first, so the rerun has to add frame 0 in front
  o.threads = 2;
  ImportSummary s = import_capture(c, out, o);
  EXPECT_EQ(s.subframe, "tdm");
  EXPECT_EQ(s.frames_in_recording, 3);
  EXPECT_EQ(s.frames_written, 2);
  EXPECT_EQ(s.trailing_bytes_dropped, 40u);
  DatasetManifest m = load_dataset_manifest(out);
  ASSERT_EQ(m.frames.size(), 2u);
  EXPECT_EQ(m.frames[0].index, 1);
  EXPECT_EQ(m.radar.name, "tdm");
  EXPECT_EQ(m.frames[0].group, "bench");
  const json prov = json::parse(m.provenance_json);
  EXPECT_EQ(prov["kind"], "capture");
  EXPECT_EQ(prov["subframe"], "tdm");
  EXPECT_EQ(prov["source_files"].size(), 2u);
  EXPECT_EQ(prov["capture"]["name"], "bench");
  EXPECT_EQ(prov["trailing_bytes_dropped"], 40);
  EXPECT_TRUE(prov.contains("tool_version"));
  for (int f = 1; f < 3; ++f) expect_tdm_frame(b, read_dataset_frame(out, m, f), f);

  // Rerun over everything: the two frames present are kept, frame 0 is written.
  o.first_frame = 0;
  s = import_capture(c, out, o);
  EXPECT_EQ(s.frames_written, 1);
  EXPECT_EQ(s.frames_skipped_existing, 2);
  m = load_dataset_manifest(out);
  ASSERT_EQ(m.frames.size(), 3u);
  for (int f = 0; f < 3; ++f) EXPECT_EQ(m.frames[f].index, f);
  expect_tdm_frame(b, read_dataset_frame(out, m, 0), 0);
  EXPECT_EQ(m.frame_indices(Split::Validation), std::vector<int>{2});  // one recording: its tail validates

  // A different sub-frame into the same directory is refused.
  o.subframe = "pre";
  EXPECT_THROW(import_capture(c, out, o), Error);
  fs::remove_all(b.dir);
}

// Regression (issue 15): --frames 0 crashed in the split of an empty frame list, and -2 was taken as "all".
TEST(TiImport, FrameCountsOtherThanAllOrPositiveAreRefused) {
  Bench b = make_bench("import_counts", 3, 40);
  write_plain_files(b, {1000});
  const CaptureDescription c = load(b);
  for (int bad : {0, -2}) {
    ImportOptions o;
    o.max_frames = bad;
    try {
      import_capture(c, b.dir + "/ds", o);
      ADD_FAILURE() << "frame count " << bad << " accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("frame count " + std::to_string(bad)), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("'bench'"), std::string::npos) << e.what();
    }
  }
  EXPECT_FALSE(fs::exists(b.dir + "/ds/manifest.json"));  // nothing written
  DatasetManifest empty;
  EXPECT_THROW(assign_splits_by_group(empty, 0.2, 1), Error);
  fs::remove_all(b.dir);
}

TEST(TiImport, CalibrationIsAppliedAndChecked) {
  Bench b = make_bench("import_cal", 1, 0);
  write_plain_files(b, {});
  const CaptureDescription c = load(b);
  ChannelCalibration cal;
  cal.radar_name = "tdm";
  cal.tx = {0, 0, 1, 1};
  cal.rx = {0, 1, 0, 1};
  cal.gains = {{1, 0}, {0, 1}, {2, 0}, {0, -0.5}};
  ImportOptions o;
  o.calibration = cal;
  import_capture(c, b.dir + "/ds", o);
  DatasetManifest m = load_dataset_manifest(b.dir + "/ds");
  AdcCube got = read_dataset_frame(b.dir + "/ds", m, 0);
  CaptureRecording rec(c);
  AdcCube raw = rec.read_frame(0, 1);
  constexpr float kRelative = 1e-6f;  // one float rounding of a product
  for (std::size_t ch = 0; ch < 4; ++ch) {
    const cfloat g(static_cast<float>(cal.gains[ch].real()), static_cast<float>(cal.gains[ch].imag()));
    for (std::size_t l = 0; l < 3; ++l)
      for (std::size_t s = 0; s < 8; ++s)
        ASSERT_LE(std::abs(got(ch, l, s) * g - raw(ch, l, s)), kRelative * std::abs(raw(ch, l, s)) + kRelative);
  }
  EXPECT_FALSE(json::parse(m.provenance_json)["calibration"].is_null());
  cal.radar_name = "pre";
  o.calibration = cal;
  EXPECT_THROW(import_capture(c, b.dir + "/ds2", o), Error);
  fs::remove_all(b.dir);
}

std::string error_of(const CaptureDescription& c, const std::string& input_dir = "") {
  try {
    CaptureRecording rec(c, input_dir);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(TiImport, SizesThatDoNotFitAreRejectedWithTheNumbers) {
  Bench b = make_bench("import_sizes", 2, 0);
  write_plain_files(b, {});
  // Truncated below one frame.
  Bench small = make_bench("import_sizes_small", 0, 100);
  write_plain_files(small, {});
  std::string e = error_of(load(small));
  EXPECT_NE(e.find("expected at least " + std::to_string(kJunkBytes + small.frame_bytes) + " bytes"), std::string::npos) << e;
  EXPECT_NE(e.find("found " + std::to_string(kJunkBytes + 100) + " bytes"), std::string::npos) << e;
  // Frame count stated: fewer (truncated) or more (oversized) complete frames are errors.
  b.description["recording"]["expected_frames"] = 3;
  e = error_of(load(b));
  EXPECT_NE(e.find("truncated: expected 3 frames = " + std::to_string(kJunkBytes + 3 * b.frame_bytes) + " bytes"),
            std::string::npos) << e;
  EXPECT_NE(e.find("found " + std::to_string(b.stream.size()) + " bytes"), std::string::npos) << e;
  b.description["recording"]["expected_frames"] = 1;
  e = error_of(load(b));
  EXPECT_NE(e.find("oversized"), std::string::npos) << e;
  b.description["recording"]["expected_frames"] = 2;
  EXPECT_EQ(error_of(load(b)), "");
  // Per-file size stated.
  b.description["recording"]["file_bytes"] = b.stream.size() + 2;
  e = error_of(load(b));
  EXPECT_NE(e.find("cap_0.bin"), std::string::npos) << e;
  EXPECT_NE(e.find("expects every file to be " + std::to_string(b.stream.size() + 2) + " bytes"), std::string::npos) << e;
  EXPECT_NE(e.find("(truncated)"), std::string::npos) << e;
  // No files at all.
  e = error_of(load(b), b.dir + "/nowhere");
  EXPECT_NE(e.find("no recording files match"), std::string::npos) << e;
  fs::remove_all(b.dir);
  fs::remove_all(small.dir);
}

TEST(TiImport, RawPacketFilesWithALostPacketAreZeroFilled) {
  Bench b = make_bench("import_packets", 3, 0);
  constexpr std::size_t kPayload = 64;
  // Drop a packet in the middle of frame 1: stream bytes [lost * 64, lost * 64 + 64).
  const std::size_t lost = (kJunkBytes + b.frame_bytes + b.frame_bytes / 2) / kPayload;
  const std::vector<std::uint8_t> raw = test::packetize(b.stream, kPayload, {lost});
  fs::create_directories(b.dir + "/rec");
  const std::size_t cut = 5 * (kPayload + 10) + 3;  // splits a header across the two files
  test::write_bytes(b.dir + "/rec/cap_0.bin", std::vector<std::uint8_t>(raw.begin(), raw.begin() + static_cast<long>(cut)));
  test::write_bytes(b.dir + "/rec/cap_1.bin", std::vector<std::uint8_t>(raw.begin() + static_cast<long>(cut), raw.end()));
  b.description["recording"]["file_format"] = "dca1000_raw_packets";
  b.description["recording"]["packet_payload_bytes"] = kPayload;
  const CaptureDescription c = load(b);
  CaptureRecording rec(c);
  EXPECT_EQ(rec.packets().lost_packets, 1u);
  EXPECT_EQ(rec.packets().lost_bytes, kPayload);
  EXPECT_EQ(rec.data_stream_bytes(), b.stream.size());
  EXPECT_EQ(rec.complete_frames(), 3);
  EXPECT_FALSE(rec.frame_has_lost_data(0));
  EXPECT_TRUE(rec.frame_has_lost_data(1));
  EXPECT_FALSE(rec.frame_has_lost_data(2));
  const std::vector<std::uint8_t> got = rec.read_stream(0, b.stream.size());
  for (std::size_t k = 0; k < got.size(); ++k) {
    const bool in_gap = k >= lost * kPayload && k < (lost + 1) * kPayload;
    ASSERT_EQ(got[k], in_gap ? 0 : b.stream[k]) << "byte " << k;
  }
  expect_tdm_frame(b, rec.read_frame(0, 1), 0);
  expect_tdm_frame(b, rec.read_frame(2, 1), 2);

  ImportSummary s = import_capture(c, b.dir + "/ds");
  EXPECT_EQ(s.lost_packets, 1u);
  EXPECT_EQ(s.frames_with_lost_data, std::vector<int>{1});
  EXPECT_NE(s.report().find("lost packets"), std::string::npos);
  const json prov = json::parse(load_dataset_manifest(b.dir + "/ds").provenance_json);
  EXPECT_EQ(prov["lost_packets"], 1);
  EXPECT_EQ(prov["frames_with_lost_data"], json::array({1}));

  // The wrong payload size makes the headers disagree: a clear error, not garbage.
  b.description["recording"]["packet_payload_bytes"] = kPayload + 2;
  const std::string e = error_of(load(b));
  EXPECT_NE(e.find("packet_payload_bytes"), std::string::npos) << e;
  fs::remove_all(b.dir);
}

TEST(TiImport, PacketHeaderClaimingMoreLossThanTheFilesHoldIsRefused) {
  // Found by the fuzz_dca1000 harness: a last packet whose sequence number and byte count jump by ~1e12
  // bytes was accepted as lost data, and the frame count wrapped (or import zero-filled billions of frames).
  Bench b = make_bench("import_huge_gap", 3, 0);
  constexpr std::size_t kPayload = 64;
  std::vector<std::uint8_t> raw = test::packetize(b.stream, kPayload);
  const std::size_t packets = raw.size() / (kPayload + 10);
  const std::uint64_t seq = 0xFFFFFFFFull, count = (seq - 1) * kPayload;  // consistent, and absurd
  const std::size_t last = (packets - 1) * (kPayload + 10);
  for (int k = 0; k < 4; ++k) raw[last + k] = static_cast<std::uint8_t>(seq >> (8 * k));
  for (int k = 0; k < 6; ++k) raw[last + 4 + k] = static_cast<std::uint8_t>(count >> (8 * k));
  fs::create_directories(b.dir + "/rec");
  test::write_bytes(b.dir + "/rec/cap_0.bin", raw);
  b.description["recording"]["file_format"] = "dca1000_raw_packets";
  b.description["recording"]["packet_payload_bytes"] = kPayload;
  const std::string e = error_of(load(b));
  EXPECT_NE(e.find("lost in all, more than the"), std::string::npos) << e;
  EXPECT_NE(e.find("cap_0.bin"), std::string::npos) << e;
  fs::remove_all(b.dir);
}

// ---------------------------------------------------------------------------------------------------------
// The shared AWR1843 road recording.

TEST(RealRoad, UsrrImportGivesFortyNineFramesAndReportsThePartialLastFrame) {
  R2S2_REQUIRE_REAL_DATA("awr1843-road");
  const std::string input = test::real_data_dir() + "/awr1843-road/radar";
  const CaptureDescription c = load_capture_description(test::capture_preset("awr1843-road"));
  const std::string out = test::temp_dir("real_road");
  ImportOptions o;
  o.input_dir = input;
  o.first_frame = 47;  // only the last two frames: enough to check the cut, cheap to write
  ImportSummary s = import_capture(c, out, o);
  EXPECT_EQ(s.files.size(), 50u);
  EXPECT_EQ(s.frames_in_recording, 49);
  EXPECT_EQ(s.frames_written, 2);
  EXPECT_EQ(s.subframe, "usrr");
  // README: file k [1456:] + file k+1 [:1456] is frame k, so 50 files leave one frame less 1456 bytes over.
  EXPECT_EQ(s.trailing_bytes_dropped, 1835008u - 1456u);
  EXPECT_NE(s.report().find("incomplete trailing frame"), std::string::npos);

  DatasetManifest m = load_dataset_manifest(out);
  EXPECT_EQ(m.radar.name, "awr1843-usrr");
  AdcCube last = read_dataset_frame(out, m, 48);
  EXPECT_EQ(last.dim(0), 12u);
  EXPECT_EQ(last.dim(1), 32u);
  EXPECT_EQ(last.dim(2), 512u);

  // Frame 48's usrr sub-frame starts 1,048,576 bytes (vel1 + vel2) into file 6048 [1456:]: check the first
  // group "I0 I1 Q0 Q1" and the last Rx3 sample of the last chirp, which lies in file 6049 [:1456].
  const std::vector<std::uint8_t> f48 = read_binary_file(input + "/6048.bin");
  const std::vector<std::uint8_t> f49 = read_binary_file(input + "/6049.bin");
  auto word = [](const std::vector<std::uint8_t>& f, std::size_t at) {
    return static_cast<float>(static_cast<std::int16_t>(f[at] | (f[at + 1] << 8)));
  };
  const std::size_t usrr = 1456 + 1048576;
  EXPECT_EQ(last(0, 0, 0), cfloat(word(f48, usrr), word(f48, usrr + 4)));
  EXPECT_EQ(last(0, 0, 1), cfloat(word(f48, usrr + 2), word(f48, usrr + 6)));
  // The frame's last 8 bytes are the last group of file 6049 [:1456]: (Tx3 slot, Rx3, last loop, samples 510-511).
  EXPECT_EQ(last(11, 31, 510), cfloat(word(f49, 1456 - 8), word(f49, 1456 - 4)));
  EXPECT_EQ(last(11, 31, 511), cfloat(word(f49, 1456 - 6), word(f49, 1456 - 2)));
  fs::remove_all(out);
}

}  // namespace
}  // namespace r2s2
