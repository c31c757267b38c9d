// Checkpoint metadata is read as strictly as every other r2s2 file.
#include <gtest/gtest.h>

#include <torch/csrc/jit/serialization/pickle.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "checkpoint_io.h"
#include "r2s2/train/checkpoint.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/train/partition.h"
#include "train_test_util.h"

namespace r2s2::train {
namespace {

// A checkpoint without tensors: all that load_checkpoint needs besides them.
detail::CheckpointData small_checkpoint() {
  detail::CheckpointData d;
  d.info.config = test::tiny_train_config(3, 1);
  d.info.radar = test::tiny_radar();
  d.info.ula_channels = static_cast<int>(d.info.radar.azimuth_ula().channels.size());
  d.info.partition = make_partition(d.info.config.task, d.info.ula_channels);
  d.info.best_val_loss = 0.5;
  EpochRecord e;
  e.epoch = 1;
  e.val_terms = {0.1, 0.2};
  d.info.epochs.push_back(e);
  return d;
}

// Rewrites the metadata JSON of a saved checkpoint.
void edit_meta(const std::string& path, const std::function<void(nlohmann::json&)>& edit) {
  const std::vector<std::uint8_t> raw = read_binary_file(path);
  c10::IValue top = torch::jit::pickle_load(std::vector<char>(raw.begin(), raw.end()));
  auto dict = top.toGenericDict();
  nlohmann::json meta = nlohmann::json::parse(dict.at("meta").toStringRef());
  edit(meta);
  dict.insert_or_assign("meta", meta.dump());
  const std::vector<char> bytes = torch::jit::pickle_save(top);
  write_file_atomic(path, bytes.data(), bytes.size());
}

std::string load_error(const std::string& path) {
  try {
    detail::load_checkpoint(path, false);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Checkpoint, UnknownMetadataKeysAreErrorsNamingFileAndKey) {
  const std::string dir = test::temp_dir("checkpoint_meta");
  const std::string path = dir + "/run.pt";
  detail::save_checkpoint(path, small_checkpoint());
  ASSERT_EQ(load_error(path), "");  // as written, it loads
  EXPECT_EQ(detail::load_checkpoint(path, false).info.epochs.at(0).val_terms, (std::vector<double>{0.1, 0.2}));

  edit_meta(path, [](nlohmann::json& m) { m["learning_rate_typo"] = 1; });
  const std::string top = load_error(path);
  EXPECT_NE(top.find(path), std::string::npos) << top;
  EXPECT_NE(top.find("'learning_rate_typo'"), std::string::npos) << top;
  EXPECT_NE(top.find("not a known key"), std::string::npos) << top;

  // Nested objects too: a per-epoch record and the normalisation.
  detail::save_checkpoint(path, small_checkpoint());
  edit_meta(path, [](nlohmann::json& m) { m["epochs"][0]["momentum"] = 0.9; });
  EXPECT_NE(load_error(path).find("'epochs[0].momentum'"), std::string::npos) << load_error(path);
  detail::save_checkpoint(path, small_checkpoint());
  edit_meta(path, [](nlohmann::json& m) { m["normalization"]["mode"] = "per_channel"; });
  EXPECT_NE(load_error(path).find("'normalization.mode'"), std::string::npos) << load_error(path);
  detail::save_checkpoint(path, small_checkpoint());
  edit_meta(path, [](nlohmann::json& m) { m.erase("best_epoch"); });
  EXPECT_NE(load_error(path).find("'best_epoch': is required but missing"), std::string::npos) << load_error(path);
}

// Rewrites one entry of a saved checkpoint's top-level dict, leaving the stored checksum as it was.
void edit_entry(const std::string& path, const char* key, const c10::IValue& value) {
  const std::vector<std::uint8_t> raw = read_binary_file(path);
  c10::IValue top = torch::jit::pickle_load(std::vector<char>(raw.begin(), raw.end()));
  top.toGenericDict().insert_or_assign(key, value);
  const std::vector<char> bytes = torch::jit::pickle_save(top);
  write_file_atomic(path, bytes.data(), bytes.size());
}

TEST(Checkpoint, UlaSizeTheRadarCannotHaveIsRefused) {
  // Found by the fuzz_checkpoint_meta harness: ula_channels 2e9 made make_partition loop and grow toward 8 GB.
  const std::string path = test::temp_dir("checkpoint_ula") + "/run.pt";
  detail::save_checkpoint(path, small_checkpoint());
  edit_meta(path, [](nlohmann::json& m) { m["ula_channels"] = 2000000000; });
  const std::string msg = load_error(path);
  EXPECT_NE(msg.find("'ula_channels': is 2000000000"), std::string::npos) << msg;
  EXPECT_NE(msg.find("-element azimuth ULA"), std::string::npos) << msg;
}

TEST(Checkpoint, CorruptedTensorBytesFailTheChecksum) {
  const std::string path = test::temp_dir("checkpoint_checksum") + "/run.pt";
  detail::CheckpointData d = small_checkpoint();
  d.model["weight"] = torch::arange(8, torch::kFloat32);
  detail::save_checkpoint(path, d);
  ASSERT_EQ(load_error(path), "");
  EXPECT_TRUE(torch::equal(detail::load_checkpoint(path).model.at("weight"), d.model.at("weight")));
  // One weight changed by one ulp: the pickle still reads, the checksum does not match.
  c10::Dict<std::string, at::Tensor> model;
  at::Tensor w = torch::arange(8, torch::kFloat32);
  w[3] = std::nextafter(3.0f, 4.0f);
  model.insert("weight", w);
  edit_entry(path, "model", model);
  const std::string msg = load_error(path);
  EXPECT_NE(msg.find(path + ": checksum mismatch"), std::string::npos) << msg;
  EXPECT_NE(msg.find("corrupted"), std::string::npos) << msg;
  // The same for the metadata-only reader that eval and --init use first.
  EXPECT_THROW(read_checkpoint_info(path), Error);
}

TEST(Checkpoint, VersionOneNeedsAnExplicitUpgrade) {
  const std::string dir = test::temp_dir("checkpoint_v1");
  detail::CheckpointData d = small_checkpoint();
  d.model["weight"] = torch::ones({3}, torch::kFloat32);
  detail::save_checkpoint(dir + "/old.pt", d);
  edit_entry(dir + "/old.pt", "version", c10::IValue(static_cast<std::int64_t>(1)));  // as version 1 wrote it
  const std::string msg = load_error(dir + "/old.pt");
  EXPECT_NE(msg.find("version 1 carries no checksum"), std::string::npos) << msg;
  EXPECT_NE(msg.find("r2s2 upgrade-checkpoint"), std::string::npos) << msg;
  upgrade_checkpoint(dir + "/old.pt", dir + "/new.pt");
  EXPECT_EQ(load_error(dir + "/new.pt"), "");
  EXPECT_TRUE(torch::equal(detail::load_checkpoint(dir + "/new.pt").model.at("weight"), d.model.at("weight")));
}

}  // namespace
}  // namespace r2s2::train
