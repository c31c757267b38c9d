#include <gtest/gtest.h>

#include "r2s2/core/error.h"
#include "r2s2/train/config.h"

namespace r2s2::train {
namespace {

TEST(TrainConfig, DefaultsAreThePapers) {
  const TrainConfig c = train_config_from_json("{}", "test");
  EXPECT_EQ(c.batch_size, 16);
  EXPECT_DOUBLE_EQ(c.optimizer.lr_start, 3.141e-4);
  EXPECT_DOUBLE_EQ(c.optimizer.lr_end, 3.141e-7);
  EXPECT_DOUBLE_EQ(c.optimizer.beta1, 0.9);
  EXPECT_DOUBLE_EQ(c.optimizer.beta2, 0.999);
  EXPECT_DOUBLE_EQ(c.loss.energy_beta, 0.5);
  EXPECT_EQ(c.loss.energy, EnergyReading::Map);
  EXPECT_EQ(c.task.kind, TaskKind::SuperResolution);
  EXPECT_EQ(c.task.input_count, 4);
  EXPECT_EQ(c.task.max_missing, 8);
  EXPECT_EQ(c.model.arch, ModelArch::UNet);  // the paper's network unless asked otherwise
  EXPECT_FALSE(c.model.equivariant);
  EXPECT_FALSE(c.model.channels_last);
  EXPECT_FALSE(c.model.bf16);
}

TEST(TrainConfig, RoundTripsEveryKey) {
  TrainConfig c;
  c.seed = 99;
  c.epochs = 3;
  c.task.kind = TaskKind::Explicit;
  c.task.input_channels = {0, 3};
  c.task.label_channels = {1};
  c.model.width = 8;
  c.model.arch = ModelArch::Local;
  c.model.equivariant = true;
  c.model.local_kernel = 5;
  c.model.local_width = 24;
  c.model.local_layers = 3;
  c.model.channels_last = true;
  c.model.bf16 = true;
  c.loss.bf_tv = 0;
  c.loss.energy = EnergyReading::Cell;
  c.optimizer.weight_decay = 1e-5;
  c.data.normalization = NormalizationMode::Fixed;
  c.data.normalization_scale = 12.5;
  c.data.doppler_window = "taylor:40";
  const std::string text = train_config_to_json(c);
  const TrainConfig d = train_config_from_json(text, "round trip");
  EXPECT_EQ(train_config_to_json(d), text);
  EXPECT_EQ(d.task.input_channels, (std::vector<int>{0, 3}));
  EXPECT_DOUBLE_EQ(d.data.normalization_scale, 12.5);
  EXPECT_EQ(d.model.arch, ModelArch::Local);
  EXPECT_TRUE(d.model.equivariant);
  EXPECT_EQ(d.model.local_kernel, 5);
  EXPECT_EQ(d.model.local_width, 24);
  EXPECT_EQ(d.model.local_layers, 3);
  EXPECT_TRUE(d.model.channels_last);
  EXPECT_TRUE(d.model.bf16);
  const TrainConfig local = train_config_from_json(R"({"model": {"arch": "local", "equivariant": true}})", "t");
  EXPECT_EQ(local.model.arch, ModelArch::Local);
  EXPECT_EQ(local.model.local_kernel, 3);  // defaults of the local keys
  EXPECT_EQ(local.model.local_width, 32);
  EXPECT_EQ(local.model.local_layers, 2);
}

TEST(TrainConfig, BadConfigsAreRejectedNamingTheKey) {
  auto expect_error = [](const std::string& json, const std::string& key) {
    try {
      train_config_from_json(json, "cfg.json");
      ADD_FAILURE() << "accepted: " << json;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("cfg.json"), std::string::npos) << e.what();
    }
  };
  expect_error(R"({"epoch": 3})", "epoch");                          // unknown key (typo)
  expect_error(R"({"model": {"widht": 8}})", "model.widht");        // unknown nested key
  expect_error(R"({"batch_size": 0})", "batch_size");
  expect_error(R"({"batch_size": 2.5})", "batch_size");
  expect_error(R"({"epochs": "30"})", "epochs");
  expect_error(R"({"seed": -1})", "seed");
  expect_error(R"({"task": {"name": "superresolution"}})", "task.name");
  expect_error(R"({"task": {"input_channels": [1, 2]}})", "task.input_channels");
  expect_error(R"({"task": {"name": "explicit"}})", "task.input_channels");
  expect_error(R"({"model": {"embed_dim": 6, "heads": 4}})", "model.heads");
  expect_error(R"({"model": {"depth": -1}})", "model.depth");
  expect_error(R"({"model": {"arch": "mlp"}})", "model.arch");
  expect_error(R"({"model": {"arch": 1}})", "model.arch");
  expect_error(R"({"model": {"equivariant": "yes"}})", "model.equivariant");
  expect_error(R"({"model": {"local_kernel": 4}})", "model.local_kernel");
  expect_error(R"({"model": {"local_width": 0}})", "model.local_width");
  expect_error(R"({"model": {"local_layers": -1}})", "model.local_layers");
  expect_error(R"({"model": {"bf16": 1}})", "model.bf16");
  expect_error(R"({"loss": {"rd_tv": -0.1}})", "loss.rd_tv");
  expect_error(R"({"loss": {"rd_rec": 0, "rd_energy": 0, "rd_tv": 0, "bf_rec": 0, "bf_energy": 0, "bf_tv": 0}})", "loss");
  expect_error(R"({"loss": {"energy": "pixel"}})", "loss.energy");
  expect_error(R"({"optimizer": {"lr_end": 1.0}})", "optimizer.lr_end");
  expect_error(R"({"optimizer": {"beta2": 1.0}})", "optimizer.beta2");
  expect_error(R"({"data": {"range_window": "gauss"}})", "data.range_window");
  expect_error(R"({"data": {"normalization": "max"}})", "data.normalization");
  expect_error(R"({"data": {"normalization_scale": 3}})", "data.normalization_scale");
  expect_error(R"({"data": {"prefetch_batches": 0}})", "data.prefetch_batches");
  expect_error(R"([1, 2])", "document");
  expect_error(R"({"epochs": 3,)", "cfg.json");
}

}  // namespace
}  // namespace r2s2::train
