#include "r2s2/core/dataset.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <set>

#include "r2s2/core/constants.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/npy.h"
#include "test_util.h"

namespace r2s2 {
namespace {

std::string fresh_dir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / ("r2s2_dataset_test_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

DatasetManifest small_manifest(int frames, int groups) {
  DatasetManifest m;
  m.radar = load_radar_config(test::preset("awr1843-mrr"));
  m.provenance_json = R"({"kind":"simulation","seed":7})";
  for (int i = 0; i < frames; ++i) {
    DatasetFrame f;
    f.index = i;
    f.group = "scene" + std::to_string(i % groups);
    f.time_s = 0.1 * i;
    m.frames.push_back(f);
  }
  return m;
}

TEST(Dataset, ManifestAndFramesRoundTrip) {
  std::string dir = fresh_dir("roundtrip");
  DatasetManifest m = small_manifest(3, 1);
  m.frames[1].has_labels = true;
  m.frames[2].split = Split::Validation;
  save_dataset_manifest(dir, m);
  AdcCube cube = test::empty_cube(m.radar);
  cube(1, 2, 3) = cfloat(4, 5);
  write_dataset_frame(dir, m.radar, 2, cube);
  EXPECT_EQ(dataset_frame_path(dir, 2), dir + "/frames/000002.adc.npy");
  DatasetManifest back = load_dataset_manifest(dir);
  EXPECT_EQ(dataset_manifest_to_json(back), dataset_manifest_to_json(m));
  EXPECT_EQ(back.frame_indices(Split::Validation), std::vector<int>{2});
  AdcCube read = read_dataset_frame(dir, back, 2);
  EXPECT_EQ(read(1, 2, 3), cfloat(4, 5));
  EXPECT_EQ(read_npy(dataset_frame_path(dir, 2)).dtype, NpyDtype::Complex64);
}

TEST(Dataset, RealSamplingFramesAreFloat32) {
  std::string dir = fresh_dir("real");
  RadarConfig radar = load_radar_config(test::preset("paper-16ch"));
  AdcCube cube = test::empty_cube(radar);
  cube(0, 0, 0) = cfloat(1.5f, 0);
  write_dataset_frame(dir, radar, 0, cube);
  EXPECT_EQ(read_npy(dataset_frame_path(dir, 0)).dtype, NpyDtype::Float32);
}

TEST(Dataset, SplitsAreByGroupNeverByFrame) {
  DatasetManifest m = small_manifest(200, 20);
  assign_splits_by_group(m, 0.2, 42);
  std::set<std::string> val_groups, train_groups;
  for (const auto& f : m.frames) (f.split == Split::Validation ? val_groups : train_groups).insert(f.group);
  EXPECT_EQ(val_groups.size(), 4u);
  for (const auto& g : val_groups) EXPECT_EQ(train_groups.count(g), 0u) << g;
  DatasetManifest again = small_manifest(200, 20);
  assign_splits_by_group(again, 0.2, 42);
  EXPECT_EQ(dataset_manifest_to_json(again), dataset_manifest_to_json(m));  // seeded: reproducible
  DatasetManifest one = small_manifest(10, 1);
  assign_splits_by_group(one, 0.2, 1);
  EXPECT_EQ(one.frame_indices(Split::Validation), (std::vector<int>{8, 9}));  // tail of a single recording
}

TEST(Dataset, ShardsMerge) {
  DatasetManifest a = small_manifest(4, 2), b = small_manifest(4, 2);
  for (auto& f : b.frames) f.index += 4;
  DatasetManifest merged = merge_dataset_manifests({b, a});
  ASSERT_EQ(merged.frames.size(), 8u);
  EXPECT_EQ(merged.frames.front().index, 0);
  EXPECT_EQ(merged.frames.back().index, 7);
  EXPECT_THROW(merge_dataset_manifests({a, a}), Error);
  DatasetManifest other = small_manifest(1, 1);
  other.frames[0].index = 100;
  other.radar = load_radar_config(test::preset("awr1843-usrr"));
  EXPECT_THROW(merge_dataset_manifests({a, other}), Error);
}

TEST(Dataset, FramesAreNamedBySixDigits) {
  EXPECT_EQ(dataset_frame_name(0), "000000");
  EXPECT_EQ(dataset_frame_name(42), "000042");
  EXPECT_EQ(dataset_frame_name(kMaxFrameIndex), "999999");
  EXPECT_EQ(dataset_frame_path("d", 42), "d/frames/000042.adc.npy");
  EXPECT_EQ(dataset_labels_path("d", 42), "d/frames/000042.labels.json");
}

TEST(Dataset, BadManifestsAndFramesAreClearErrors) {
  std::string dir = fresh_dir("bad");
  EXPECT_THROW(load_dataset_manifest(dir), Error);
  DatasetManifest m = small_manifest(2, 1);
  std::string good = dataset_manifest_to_json(m);
  auto expect_bad = [&](std::string text, const std::string& needle) {
    try {
      dataset_manifest_from_json(text, "m.json");
      FAIL() << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  std::string dup = good;
  dup.replace(dup.find("\"index\": 1"), 10, "\"index\": 0");
  expect_bad(dup, "listed twice");
  std::string split = good;
  split.replace(split.find("\"train\""), 7, "\"holdout\"");
  expect_bad(split, "split");
  std::string ver = good;
  ver.replace(ver.find("\"format_version\": 1"), 19, "\"format_version\": 9");
  expect_bad(ver, "format_version");
  // A frame whose shape does not match the manifest radar names the file and both shapes.
  save_dataset_manifest(dir, m);
  write_cube_npy(dataset_frame_path(dir, 0), AdcCube(4, 128, 255));
  try {
    read_dataset_frame(dir, m, 0);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("000000.adc.npy"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("(4, 128, 255)"), std::string::npos);
  }
}

}  // namespace
}  // namespace r2s2
