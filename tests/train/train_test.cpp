#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "checkpoint_io.h"
#include "model.h"
#include "r2s2/core/baselines.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/npy.h"
#include "r2s2/train/evaluate.h"
#include "r2s2/train/reconstructor.h"
#include "r2s2/train/trainer.h"
#include "train_test_util.h"

namespace r2s2::train {
namespace {

TrainConfig tiny_config() {
  TrainConfig c = test::tiny_train_config(5, 2);
  c.log_every_steps = 1;
  c.data.prefetch_batches = 2;
  return c;
}

class TrainTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    radar_ = test::tiny_radar();
    test::TinyDatasetSpec spec;
    spec.train_frames = 8;
    spec.val_frames = 3;
    data_ = test::write_tiny_dataset(test::temp_dir("dataset"), radar_, spec);
    spec.seed = 11;  // a second dataset from the same radar, for fine-tuning
    other_ = test::write_tiny_dataset(test::temp_dir("dataset_other"), radar_, spec);
  }
  static TrainOptions options(const std::string& run, const TrainConfig& c, const std::string& data = data_) {
    TrainOptions o;
    o.dataset_dir = data;
    o.out_dir = test::temp_dir(run);
    o.config = c;
    o.quiet = true;
    return o;
  }
  static RadarConfig radar_;
  static std::string data_, other_;
};
RadarConfig TrainTest::radar_;
std::string TrainTest::data_, TrainTest::other_;

TEST_F(TrainTest, OverfitsATinyDataset) {
  TrainConfig c = tiny_config();
  c.task.input_count = 8;
  c.model.width = 8;
  c.model.depth = 2;
  c.model.embed_dim = 8;
  c.model.heads = 2;
  c.epochs = 250;
  c.optimizer.lr_start = 3e-3;
  c.optimizer.lr_end = 3e-4;
  c.data.max_train_frames = 4;  // one batch per epoch: the same 4 frames every step
  c.data.max_val_frames = 1;
  c.data.augment = false;  // memorising needs the very same samples every step
  TrainSummary s = train_model(options("overfit", c));
  ASSERT_EQ(s.step_losses.size(), 250u);
  const double first = s.step_losses.front()[0];
  double last = s.step_losses.back()[0];
  for (std::size_t i = s.step_losses.size() - 5; i < s.step_losses.size(); ++i) last = std::min(last, s.step_losses[i][0]);
  std::cout << "overfit: loss " << first << " -> " << last << " (" << first / last << "x)\n";
  EXPECT_GE(first / last, 10.0);
}

TEST_F(TrainTest, ResumeContinuesExactly) {
  TrainConfig c = tiny_config();
  c.task.kind = TaskKind::Missing;  // per-epoch random masks exercise the seeded draws too
  c.task.max_missing = 6;
  c.epochs = 3;
  TrainSummary full = train_model(options("resume_full", c));
  TrainOptions part = options("resume_part", c);
  part.stop_after_epoch = 1;
  TrainSummary first = train_model(part);
  EXPECT_EQ(first.epochs_completed, 1);
  part.stop_after_epoch = 0;
  part.resume = true;
  TrainSummary resumed = train_model(part);
  ASSERT_EQ(resumed.epochs_completed, 3);
  ASSERT_EQ(resumed.step_losses.size(), full.step_losses.size());
  for (std::size_t i = 0; i < full.step_losses.size(); ++i)
    for (std::size_t k = 0; k < full.step_losses[i].size(); ++k)
      ASSERT_EQ(resumed.step_losses[i][k], full.step_losses[i][k]) << "step " << i << " column " << k;
  for (int e = 0; e < 3; ++e) EXPECT_EQ(resumed.epochs[e].val_loss, full.epochs[e].val_loss);
  EXPECT_EQ(resumed.best_epoch, full.best_epoch);
  auto a = detail::load_checkpoint(full.last_path), b = detail::load_checkpoint(resumed.last_path);
  ASSERT_EQ(a.model.size(), b.model.size());
  for (const auto& [name, t] : a.model) EXPECT_TRUE(torch::equal(t, b.model.at(name))) << name;
  for (const auto& [name, t] : a.optimizer) EXPECT_TRUE(torch::equal(t, b.optimizer.at(name))) << name;
  EXPECT_EQ(a.adam_step, b.adam_step);
  // metrics.jsonl is regenerated from the checkpoint: same content apart from wall times.
  EXPECT_TRUE(file_exists(part.out_dir + "/metrics.jsonl"));
  EXPECT_TRUE(file_exists(part.out_dir + "/config.json"));
  EXPECT_TRUE(file_exists(part.out_dir + "/weights.pt"));
  // Resuming a finished run with more epochs extends it; fewer is an error.
  part.epochs = 2;
  EXPECT_THROW(train_model(part), Error);
}

TEST_F(TrainTest, CheckpointRoundTrip) {
  TrainConfig c = tiny_config();
  c.epochs = 1;
  c.data.normalization = NormalizationMode::Fixed;
  TrainOptions o = options("roundtrip", c);
  TrainSummary s = train_model(o);
  auto d = detail::load_checkpoint(s.last_path);
  EXPECT_EQ(d.info.epoch, 1);
  EXPECT_EQ(d.info.global_step, 2);  // 8 frames / batch 4
  EXPECT_EQ(d.info.normalization.mode, NormalizationMode::Fixed);
  EXPECT_GT(d.info.normalization.scale, 0);  // estimated on the training frames and stored
  EXPECT_EQ(d.info.config.data.normalization_scale, d.info.normalization.scale);
  EXPECT_EQ(radar_config_to_json(d.info.radar), radar_config_to_json(radar_));
  EXPECT_EQ(d.info.partition.model_inputs, (std::vector<int>{6, 7, 8, 9}));
  EXPECT_EQ(d.info.parameters, s.parameters);
  // Write it again and read back: identical tensors and metadata.
  const std::string copy = o.out_dir + "/copy.pt";
  detail::save_checkpoint(copy, d);
  auto e = detail::load_checkpoint(copy);
  for (const auto& [name, t] : d.model) EXPECT_TRUE(torch::equal(t, e.model.at(name))) << name;
  for (const auto& [name, t] : d.optimizer) EXPECT_TRUE(torch::equal(t, e.optimizer.at(name))) << name;
  EXPECT_EQ(train_config_to_json(e.info.config), train_config_to_json(d.info.config));
  EXPECT_EQ(e.info.step_losses, d.info.step_losses);
  // The Reconstructor reproduces the network's own forward pass from the file.
  Reconstructor rec(copy, 1);
  const RangeDopplerCube cube = rec.ula_range_doppler(read_dataset_frame(data_, load_dataset_manifest(data_), 0));
  const RangeDopplerCube full = rec.reconstruct(cube, rec.default_known());
  for (int ch : {6, 7, 8, 9})  // measured channels come back untouched
    for (std::size_t i = 0; i < cube.dim(1) * cube.dim(2); ++i) ASSERT_EQ(full.plane(ch)[i], cube.plane(ch)[i]);
  double predicted = 0;
  for (std::size_t i = 0; i < cube.dim(1) * cube.dim(2); ++i) predicted += std::abs(full.plane(0)[i]);
  EXPECT_GT(predicted, 0);
  // Garbage is rejected with the file named.
  write_text_atomic(o.out_dir + "/bad.pt", "not a checkpoint");
  try {
    detail::load_checkpoint(o.out_dir + "/bad.pt");
    ADD_FAILURE();
  } catch (const Error& err) {
    EXPECT_NE(std::string(err.what()).find("bad.pt"), std::string::npos);
  }
  EXPECT_THROW(read_checkpoint_info(o.out_dir + "/weights.pt"), Error);  // weights are not a checkpoint
}

TEST_F(TrainTest, FineTuningCanFreezeTheEncoder) {
  TrainConfig c = tiny_config();
  c.epochs = 1;
  TrainSummary base = train_model(options("pretrain", c));
  TrainConfig f = tiny_config();
  f.epochs = 1;
  f.model.width = 6;  // ignored: the architecture comes from the initial checkpoint
  f.freeze_encoder = true;
  TrainOptions o = options("finetune", f, other_);
  o.init_checkpoint = base.best_path;
  TrainSummary tuned = train_model(o);
  EXPECT_EQ(tuned.parameters, base.parameters);
  auto a = detail::load_checkpoint(base.best_path), b = detail::load_checkpoint(tuned.last_path);
  detail::ModelSpec spec;
  spec.ula_channels = 16;
  spec.input_positions = a.info.partition.model_inputs;
  spec.config = a.info.config.model;
  detail::R2S2Net net(spec);
  int frozen = 0, moved = 0;
  for (const auto& [name, t] : a.model) {
    const bool same = torch::equal(t, b.model.at(name));
    if (net->is_encoder_parameter(name)) {
      EXPECT_TRUE(same) << name << " changed although the encoder is frozen";
      ++frozen;
    } else if (!same) {
      ++moved;
    }
  }
  EXPECT_GT(frozen, 0);
  EXPECT_GT(moved, 0);
}

TEST_F(TrainTest, BadRunsAreRejected) {
  TrainConfig c = tiny_config();
  c.epochs = 1;
  TrainOptions o = options("reject", c);
  train_model(o);
  EXPECT_THROW(train_model(o), Error);  // the directory already holds a run
  TrainOptions r = o;
  r.resume = true;
  r.config_given = true;
  r.config.loss.bf_rec = 0.5;
  EXPECT_THROW(train_model(r), Error);  // resume with a different config
  TrainOptions missing = options("reject_resume", c);
  missing.resume = true;
  EXPECT_THROW(train_model(missing), Error);  // nothing to resume
  TrainOptions bad_init = options("reject_init", c);
  bad_init.init_checkpoint = o.out_dir + "/nope.pt";
  EXPECT_THROW(train_model(bad_init), Error);
  TrainConfig too_many = c;
  too_many.task.input_count = 16;
  EXPECT_THROW(train_model(options("reject_task", too_many)), Error);
}

TEST_F(TrainTest, EvaluateWritesMetricsForModelAndBaselines) {
  TrainConfig c = tiny_config();
  c.epochs = 1;
  TrainSummary s = train_model(options("eval_run", c));
  EvalOptions e;
  e.model_path = s.best_path;
  e.dataset_dir = data_;
  e.out_dir = test::temp_dir("eval_out");
  e.threads = 1;
  e.image_frames = 1;
  e.quiet = true;
  e.bootstrap_seed = 17;
  EvalSummary m = evaluate(e);
  EXPECT_EQ(m.frames, 3);
  EXPECT_EQ(m.groups, 3);  // one group per frame in the tiny dataset
  std::vector<std::string> names = {"model"};
  for (const auto& b : reconstruction_names()) names.push_back(b);
  names.push_back("oracle_gated");
  ASSERT_EQ(m.methods.size(), names.size());
  const auto j = nlohmann::json::parse(read_text_file(e.out_dir + "/metrics.json"));
  EXPECT_EQ(j["task"], "superres");
  EXPECT_EQ(j["split"], "val");
  EXPECT_EQ(j["frames"], 3);
  EXPECT_EQ(j["groups"], 3);
  EXPECT_EQ(j["signal_over_noise_db"], 10.0);
  EXPECT_EQ(j["bootstrap"]["seed"], 17);
  EXPECT_EQ(j["bootstrap"]["resamples"], 2000);
  EXPECT_EQ(j["methods"].size(), names.size());
  // Every figure of every method, with an interval that brackets the mean. Slack: JSON round trip of doubles.
  constexpr double kJsonSlack = 1e-12;
  for (const auto& name : names) {
    ASSERT_TRUE(j["methods"].contains(name)) << name;
    for (const char* key : {"rd_l1", "bf_l1", "rd_l1_cell", "bf_l1_cell", "signal_rd_l1", "signal_bf_l1",
                            "noise_leak_db", "rd_psnr_db", "bf_psnr_db"}) {
      const auto& v = j["methods"][name][key];
      const auto& ci = j["methods"][name][std::string(key) + "_ci95"];
      ASSERT_TRUE(ci.is_array() && ci.size() == 2) << name << "." << key;
      if (std::string(key) == "noise_leak_db" && (name == "zero_fill" || name == "oracle_gated")) {
        // Exact zeros on every noise cell: -inf dB, written as null, interval too.
        EXPECT_TRUE(v.is_null() && ci[0].is_null() && ci[1].is_null()) << name << "." << key;
        continue;
      }
      ASSERT_TRUE(v.is_number()) << name << "." << key;
      ASSERT_TRUE(ci[0].is_number() && ci[1].is_number()) << name << "." << key;
      EXPECT_LE(ci[0].get<double>(), v.get<double>() + kJsonSlack) << name << "." << key;
      EXPECT_GE(ci[1].get<double>(), v.get<double>() - kJsonSlack) << name << "." << key;
    }
  }
  EXPECT_TRUE(file_exists(e.out_dir + "/metrics.md"));
  // Zero-fill leaves the label channels empty: paper and cell L1 of exactly 1 in range-Doppler space.
  constexpr double kTol = 1e-9;
  EXPECT_NEAR(j["methods"]["zero_fill"]["rd_l1"].get<double>(), 1.0, kTol);
  EXPECT_NEAR(j["methods"]["zero_fill"]["rd_l1_cell"].get<double>(), 1.0, kTol);
  EXPECT_NEAR(j["methods"]["zero_fill"]["signal_rd_l1"].get<double>(), 1.0, kTol);
  // The oracle is the label on signal cells: exact there, and below zero-fill in the paper reading.
  EXPECT_EQ(j["methods"]["oracle_gated"]["signal_rd_l1"].get<double>(), 0.0);
  EXPECT_LT(j["methods"]["oracle_gated"]["rd_l1"].get<double>(), 1.0);
  EXPECT_LT(j["methods"]["oracle_gated"]["bf_l1"].get<double>(), j["methods"]["zero_fill"]["bf_l1"].get<double>());
  for (const char* image : {"bev_input", "bev_pred", "bev_label", "rd_pred", "rd_label"})
    EXPECT_TRUE(file_exists(e.out_dir + "/frames/000008_" + image + ".png")) << image;
  EXPECT_TRUE(file_exists(s.last_path.substr(0, s.last_path.size() - 7) + "loss_curve.png"));
}

// The exported weights load in Python with torch.load and drive bench/train/r2s2_model.py to the same output.
TEST_F(TrainTest, ExportedWeightsLoadInPyTorch) {
  const std::string python = R2S2_PYTHON;
  if (!file_exists(python) || std::system((python + " -c 'import torch, numpy' 2>/dev/null").c_str()) != 0)
    GTEST_SKIP() << python << " with torch and numpy is not available";
  TrainConfig c = tiny_config();
  c.epochs = 1;
  TrainOptions o = options("export", c);
  TrainSummary s = train_model(o);
  ASSERT_TRUE(file_exists(s.weights_path));
  auto d = detail::load_checkpoint(s.best_path);
  detail::ModelSpec spec;
  spec.ula_channels = 16;
  spec.input_positions = d.info.partition.model_inputs;
  spec.config = d.info.config.model;
  detail::R2S2Net net(spec);
  detail::load_module_state(*net, d.model, s.best_path);
  torch::manual_seed(3);
  auto x = torch::randn({2, 4, 2, 12, 10});
  torch::Tensor y;
  {
    torch::NoGradGuard no_grad;
    y = net->forward(x).contiguous();
  }
  auto shape = [](const torch::Tensor& t) {
    std::vector<std::size_t> v;
    for (auto n : t.sizes()) v.push_back(static_cast<std::size_t>(n));
    return v;
  };
  write_float_npy(o.out_dir + "/x.npy", shape(x), x.data_ptr<float>());
  write_float_npy(o.out_dir + "/y.npy", shape(y), y.data_ptr<float>());
  const std::string script = o.out_dir + "/check.py";
  std::ofstream(script) << "import sys, numpy, torch\n"
                           "sys.path.insert(0, '" << test::source_dir() << "/bench/train')\n"
                           "from r2s2_model import R2S2Net\n"
                           "sd = torch.load('" << s.weights_path << "')\n"
                           "assert isinstance(sd, dict) and all(torch.is_tensor(v) for v in sd.values())\n"
                           "assert sum(v.numel() for v in sd.values()) == " << s.parameters << "\n"
                           "net = R2S2Net(ula_channels=16, input_positions=[6, 7, 8, 9], width=4, depth=1, embed_dim=4, heads=1, max_width=128)\n"
                           "net.load_state_dict(sd)\n"
                           "net.eval()\n"
                           "x = torch.from_numpy(numpy.load('" << o.out_dir << "/x.npy'))\n"
                           "y = torch.from_numpy(numpy.load('" << o.out_dir << "/y.npy'))\n"
                           "with torch.no_grad():\n"
                           "    err = (net(x) - y).abs().max().item()\n"
                           "print('max abs difference', err)\n"
                           "sys.exit(0 if err < 1e-4 else 1)\n";
  EXPECT_EQ(std::system((python + " " + script).c_str()), 0);
}

}  // namespace
}  // namespace r2s2::train

namespace r2s2::train {
namespace {

TEST_F(TrainTest, InferCompletesFramesAndFindsDeadChannels) {
  TrainConfig c = tiny_config();
  c.epochs = 1;
  c.task.kind = TaskKind::Missing;
  c.task.max_missing = 3;
  TrainSummary s = train_model(options("infer_run", c));
  const std::string in_dir = test::temp_dir("infer_in");
  const DatasetManifest m = load_dataset_manifest(data_);
  AdcCube adc = read_dataset_frame(data_, m, 9);
  // Kill ULA position 5: zero its virtual channel in the ADC cube.
  const int dead = radar_.azimuth_ula().channels[5];
  for (std::size_t l = 0; l < adc.dim(1); ++l)
    for (std::size_t k = 0; k < adc.dim(2); ++k) adc(dead, l, k) = cfloat(0, 0);
  write_real_cube_npy(in_dir + "/frame.npy", adc);  // the tiny radar samples real
  InferOptions o;
  o.model_path = s.best_path;
  o.input_path = in_dir + "/frame.npy";
  o.out_dir = test::temp_dir("infer_out");
  o.threads = 1;
  const InferSummary r = infer(o);
  ASSERT_EQ(r.frames.size(), 1u);
  EXPECT_GT(r.frames[0].reconstruction_ms, 0);
  const Array3<cfloat> out = read_cube_npy(o.out_dir + "/frame.rd.npy");
  Reconstructor rec(s.best_path, 1);
  const RangeDopplerCube rd = rec.ula_range_doppler(adc);
  ASSERT_EQ(out.dim(0), 16u);
  ASSERT_EQ(out.dim(1), rd.dim(1));
  double filled = 0;
  for (std::size_t i = 0; i < rd.dim(1) * rd.dim(2); ++i) {
    for (int ch : {0, 4, 6, 15}) ASSERT_EQ(out.plane(ch)[i], rd.plane(ch)[i]);  // live channels pass through
    filled += std::abs(out.plane(5)[i]);
  }
  EXPECT_GT(filled, 0);  // the dead channel was predicted
  EXPECT_TRUE(file_exists(o.out_dir + "/frame_bev_input.png"));
  EXPECT_TRUE(file_exists(o.out_dir + "/frame_bev_pred.png"));
  // An intact frame gives the missing-task model nothing to fill unless told.
  o.input_path = dataset_frame_path(data_, 9);
  EXPECT_THROW(infer(o), Error);
  o.missing = {0, 15};
  EXPECT_EQ(infer(o).frames.size(), 1u);
}

}  // namespace
}  // namespace r2s2::train
