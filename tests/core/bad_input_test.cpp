// Bad input to core's readers (issue "Reliability"): each is refused with a message that names the file and
// the field and says what was expected; none allocates what the file only claims.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "test_util.h"
#include "r2s2/core/array.h"
#include "r2s2/core/dataset.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/npy.h"
#include "r2s2/core/radar_config.h"

namespace r2s2 {
namespace {

namespace fs = std::filesystem;

using test::error_of;

// A scratch directory removed at the end of the test.
struct Scratch {
  std::string path;
  explicit Scratch(const std::string& name)
      : path((fs::temp_directory_path() / ("r2s2_bad_input_" + name + "_" + std::to_string(::getpid()))).string()) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~Scratch() { fs::remove_all(path); }
  std::string file(const std::string& name) const { return path + "/" + name; }
};

TEST(BadInput, DirectoryWhereAFileIsExpected) {
  Scratch dir("directory");
  for (const auto& read : std::vector<std::function<void()>>{
           [&] { read_text_file(dir.path); }, [&] { read_binary_file(dir.path); }, [&] { read_npy(dir.path); },
           [&] { load_radar_config(dir.path); }}) {
    const std::string msg = error_of(read);
    EXPECT_NE(msg.find(": is a directory, expected a file"), std::string::npos) << msg;
  }
  fs::create_directories(dir.file("ds/manifest.json"));  // a directory named like the manifest
  const std::string msg = error_of([&] { load_dataset_manifest(dir.file("ds")); });
  EXPECT_NE(msg.find("ds/manifest.json: is a directory"), std::string::npos) << msg;
  EXPECT_NE(error_of([&] { read_text_file(dir.file("absent.json")); }).find("absent.json: no such file"), std::string::npos);
}

TEST(BadInput, IntegerOutOfRangeIsNotWrapped) {
  // 2^40 samples per chirp used to read as 0 ("got 0") through the int conversion.
  std::string text = read_text_file(test::preset("paper-16ch"));
  const std::string key = "\"samples_per_chirp\": ";
  const std::size_t at = text.find(key);
  ASSERT_NE(at, std::string::npos);
  const std::size_t end = text.find_first_of(",}\n", at + key.size());
  text.replace(at + key.size(), end - at - key.size(), "1099511627776");
  const std::string msg = error_of([&] { radar_config_from_json(text, "big.json"); });
  EXPECT_NE(msg.find("big.json"), std::string::npos) << msg;
  EXPECT_NE(msg.find("samples_per_chirp"), std::string::npos) << msg;
  EXPECT_NE(msg.find("1099511627776, outside the range of a signed 32-bit integer"), std::string::npos) << msg;
}

TEST(BadInput, NumberBeyondDoubleIsMalformedJson) {
  // Found by fuzz_radar_config: nlohmann reports 1e400 as out_of_range, not as a parse error, and it escaped
  // as an undocumented exception type.
  const std::string msg = error_of([&] { radar_config_from_json(R"({"name": "x", "waveform": {"sample_rate_hz": 5e8147}})", "huge.json"); });
  EXPECT_NE(msg.find("huge.json: malformed JSON"), std::string::npos) << msg;
  EXPECT_NE(msg.find("number overflow"), std::string::npos) << msg;
}

TEST(BadInput, PathTooLongToLookUpIsAnError) {
  // Found by fuzz_capture_description: a radar path of 5000 characters made std::filesystem::exists throw
  // filesystem_error (ENAMETOOLONG) instead of r2s2::Error.
  const std::string long_path = "/tmp/" + std::string(5000, 'x') + ".json";
  EXPECT_FALSE(file_exists(long_path));
  const std::string msg = error_of([&] { read_text_file(long_path); });
  EXPECT_NE(msg.find("cannot look it up"), std::string::npos) << msg.substr(msg.size() > 80 ? msg.size() - 80 : 0);
}

TEST(BadInput, ListElementsAreCheckedOneByOne) {
  // Found by fuzz_radar_config under UBSan: a float beyond int in tdm_tx_order was converted with undefined
  // behaviour; an integer beyond int wrapped.
  const std::string preset = read_text_file(test::preset("awr1843-usrr"));
  for (const std::string& bad : {"[0, 1e300, 2]", "[0, 4294967296, 2]", "[0, \"1\", 2]"}) {
    nlohmann::json doc = nlohmann::json::parse(preset);
    doc["array"]["tdm_tx_order"] = nlohmann::json::parse(bad);
    const std::string msg = error_of([&] { radar_config_from_json(doc.dump(), "list.json"); });
    EXPECT_NE(msg.find("list.json: key 'array.tdm_tx_order[1]'"), std::string::npos) << bad << ": " << msg;
  }
}

TEST(BadInput, NpyHeaderChecksTheFileSizeWithoutReadingTheData) {
  Scratch dir("npy_header");
  const std::string path = dir.file("cube.npy");
  Array3<cfloat> cube(2, 3, 4, cfloat(1, 2));
  write_cube_npy(path, cube);
  const NpyHeader h = read_npy_header(path);
  EXPECT_EQ(h.dtype, NpyDtype::Complex64);
  EXPECT_EQ(h.shape, (std::vector<std::size_t>{2, 3, 4}));
  EXPECT_EQ(h.data_bytes, 2u * 3 * 4 * 8);
  EXPECT_EQ(h.data_offset + h.data_bytes, fs::file_size(path));
  fs::resize_file(path, fs::file_size(path) - 5);
  const std::string msg = error_of([&] { read_npy_header(path); });
  EXPECT_NE(msg.find("cube.npy: truncated data: expected 192 bytes, found 187"), std::string::npos) << msg;
}

TEST(BadInput, EmptyComplexCubeReadsWithoutUndefinedBehaviour) {
  // Found by fuzz_npy under UBSan: a (0, 3, 2) complex64 cube passed a null pointer to memcpy.
  Scratch dir("empty_cube");
  write_cube_npy(dir.file("empty.npy"), Array3<cfloat>(0, 3, 2));
  const Array3<cfloat> cube = read_cube_npy(dir.file("empty.npy"));
  EXPECT_EQ(cube.size(), 0u);
  EXPECT_EQ(cube.dim(1), 3u);
}

TEST(BadInput, AdcCubeOfTheWrongLayoutIsRefused) {
  Scratch dir("adc_layout");
  const RadarConfig real_radar = load_radar_config(test::preset("paper-16ch"));
  ASSERT_EQ(real_radar.waveform.sampling, Sampling::Real);
  const std::size_t c = real_radar.num_virtual_channels(), l = real_radar.waveform.chirp_loops_per_frame,
                    s = real_radar.waveform.samples_per_chirp;
  // Complex samples for a real-sampling radar: accepted silently before (the imaginary parts were ignored).
  write_cube_npy(dir.file("complex.npy"), Array3<cfloat>(c, l, s, cfloat(0.5f, 0.25f)));
  std::string msg = error_of([&] { read_adc_cube(dir.file("complex.npy"), real_radar); });
  EXPECT_NE(msg.find("complex.npy: holds complex64 samples, but radar 'paper-16ch' samples real"), std::string::npos) << msg;
  write_real_cube_npy(dir.file("real.npy"), Array3<cfloat>(c, l, s, cfloat(0.5f, 0)));
  EXPECT_EQ(read_adc_cube(dir.file("real.npy"), real_radar).dim(2), s);
  write_real_cube_npy(dir.file("short.npy"), Array3<cfloat>(c, l, s / 2, cfloat(0.5f, 0)));
  msg = error_of([&] { read_adc_cube(dir.file("short.npy"), real_radar); });
  EXPECT_NE(msg.find("short.npy: shape (" + std::to_string(c) + ", " + std::to_string(l) + ", " + std::to_string(s / 2) +
                     ") does not match radar 'paper-16ch'"),
            std::string::npos)
      << msg;
}

TEST(BadInput, DatasetFrameCompletenessSeesATornFile) {
  Scratch dir("frame_complete");
  const RadarConfig radar = load_radar_config(test::preset("paper-16ch"));
  EXPECT_FALSE(dataset_frame_complete(dir.path, radar, 0));
  write_dataset_frame(dir.path, radar, 0, test::empty_cube(radar));
  EXPECT_TRUE(dataset_frame_complete(dir.path, radar, 0));
  fs::resize_file(dataset_frame_path(dir.path, 0), 100);
  EXPECT_FALSE(dataset_frame_complete(dir.path, radar, 0));
}

TEST(BadInput, MergeConflictNamesTheShardsAndTheRemedy) {
  const RadarConfig radar = load_radar_config(test::preset("paper-16ch"));
  DatasetManifest a, b;
  a.radar = b.radar = radar;
  DatasetFrame f;
  f.index = 3;
  a.frames = {f};
  b.frames = {f};
  const std::string msg = error_of([&] { merge_dataset_manifests({a, b}, {"parts/a.json", "parts/b.json"}); });
  EXPECT_NE(msg.find("frame 3 is claimed by both parts/a.json and parts/b.json"), std::string::npos) << msg;
  EXPECT_NE(msg.find("--first-index"), std::string::npos) << msg;
}

TEST(BadInput, ArrayViewBorrowsAndCopiesOwn) {
  std::vector<cfloat> memory(2 * 3 * 4, cfloat(1, 0));
  Array3<cfloat> view = Array3<cfloat>::view(memory.data(), 2, 3, 4);
  EXPECT_TRUE(view.is_view());
  EXPECT_EQ(view.data(), memory.data());
  EXPECT_EQ(view.size(), memory.size());
  view(1, 2, 3) = cfloat(5, 0);
  EXPECT_EQ(memory.back(), cfloat(5, 0));  // writes reach the owner
  Array3<cfloat> copy = view;              // a copy owns its elements
  EXPECT_FALSE(copy.is_view());
  EXPECT_NE(copy.data(), memory.data());
  copy(0, 0, 0) = cfloat(9, 0);
  EXPECT_EQ(memory.front(), cfloat(1, 0));
  Array3<cfloat> moved = std::move(view);  // a moved view still views
  EXPECT_TRUE(moved.is_view());
  EXPECT_EQ(moved.data(), memory.data());
  EXPECT_TRUE(view.empty());  // NOLINT(bugprone-use-after-move): the moved-from array is empty by contract
  Array3<cfloat> owned(2, 2, 2, cfloat(3, 0));
  const cfloat* buffer = owned.data();
  Array3<cfloat> taken = std::move(owned);
  EXPECT_EQ(taken.data(), buffer);  // moving an owner moves its buffer, no copy
  taken = moved;                    // assigning a view copies it
  EXPECT_FALSE(taken.is_view());
  EXPECT_EQ(taken(1, 2, 3), cfloat(5, 0));
}

}  // namespace
}  // namespace r2s2
