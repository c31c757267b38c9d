// Checkpoint metadata is read as strictly as every other r2s2 file.
#include <gtest/gtest.h>

#include <torch/csrc/jit/serialization/pickle.h>

#include <nlohmann/json.hpp>

#include <functional>
#include <string>
#include <vector>

#include "checkpoint_io.h"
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

}  // namespace
}  // namespace r2s2::train
