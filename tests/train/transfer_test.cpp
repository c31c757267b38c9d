// run_transfer on tiny analytic datasets: the rows, budgets and files it promises.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "r2s2/core/baselines.h"
#include "r2s2/core/dataset.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/train/checkpoint.h"
#include "r2s2/train/transfer.h"
#include "train_test_util.h"

namespace r2s2::train {
namespace {

TrainConfig tiny_transfer_config() {
  TrainConfig c = test::tiny_train_config(3, 1);
  c.data.prefetch_batches = 2;
  return c;
}

// Three tiny analytic datasets (sim, real-train, real-test; the real ones drawn from other seeds) and the
// options that join them, with every other option at its default.
TransferOptions tiny_transfer(const std::string& name, int train_frames, int val_frames, int test_frames,
                              unsigned real_seed, double real_noise_power) {
  const RadarConfig radar = test::tiny_radar();
  test::TinyDatasetSpec spec;
  spec.train_frames = train_frames;
  spec.val_frames = val_frames;
  TransferOptions o;
  o.sim_dir = test::write_tiny_dataset(test::temp_dir(name + "_sim"), radar, spec);
  spec.seed = real_seed;
  spec.noise_power = real_noise_power;
  o.real_train_dir = test::write_tiny_dataset(test::temp_dir(name + "_real_train"), radar, spec);
  spec.seed = real_seed + 1;
  spec.train_frames = test_frames;
  spec.val_frames = 0;
  o.real_test_dir = test::write_tiny_dataset(test::temp_dir(name + "_real_test"), radar, spec);
  o.out_dir = test::temp_dir(name + "_out");
  o.config = tiny_transfer_config();
  o.threads = 1;
  o.quiet = true;
  return o;
}

TEST(Transfer, ParsesBudgets) {
  EXPECT_EQ(parse_budgets("5,10,25,all"), (std::vector<int>{5, 10, 25, 0}));
  EXPECT_EQ(parse_budgets("all"), (std::vector<int>{0}));
  EXPECT_THROW(parse_budgets("5,x"), Error);
  EXPECT_THROW(parse_budgets("0"), Error);
  EXPECT_THROW(parse_budgets(""), Error);
}

TEST(Transfer, WritesOneRowPerModelAndBudget) {
  // The "real" domain: other targets, more noise.
  TransferOptions o = tiny_transfer("transfer", 6, 2, 3, 31, 1e-2);
  o.task = TaskKind::Sparse;
  o.budgets = {2, 0};
  o.diagnostics_frames = 2;
  const TransferSummary s = run_transfer(o);
  EXPECT_EQ(s.task, "sparse");
  EXPECT_EQ(s.real_test_frames, 3);
  EXPECT_EQ(s.sim_val_frames, 2);
  EXPECT_EQ(s.real_test_groups, 3);  // the tiny datasets give every frame its own group

  const auto j = nlohmann::json::parse(read_text_file(o.out_dir + "/transfer.json"));
  // Expected rows: every baseline of r2s2 eval, the oracle_gated reference, sim-only, then per budget the
  // fine-tuned model (and at "all" first the real-only model; real_only_per_budget is off by default).
  std::vector<std::pair<std::string, nlohmann::json>> want;
  for (const auto& b : reconstruction_names()) want.push_back({b, nullptr});
  want.push_back({"oracle_gated", nullptr});
  const std::size_t models = want.size();
  for (const auto& m : std::vector<std::pair<std::string, nlohmann::json>>{
           {"sim_only", nullptr}, {"sim_finetuned", 2}, {"real_only", "all"}, {"sim_finetuned", "all"}})
    want.push_back(m);
  ASSERT_EQ(j["rows"].size(), want.size());
  for (std::size_t i = 0; i < want.size(); ++i) {
    const auto& row = j["rows"][i];
    EXPECT_EQ(row["model"], want[i].first) << i;
    EXPECT_EQ(row["budget"], want[i].second) << i;
    for (const char* where : {"real", "sim_val"})
      for (const auto& f : method_metric_fields()) {
        const auto& v = row[where][f.name];
        const auto& ci = row[where][std::string(f.name) + "_ci95"];
        EXPECT_TRUE(v.is_number() || v.is_null()) << row["model"] << " " << where << "." << f.name;
        ASSERT_TRUE(ci.is_array() && ci.size() == 2) << row["model"] << " " << where << "." << f.name;
        if (v.is_number() && ci[0].is_number()) {
          EXPECT_LE(ci[0].get<double>(), v.get<double>() + 1e-12) << row["model"] << " " << f.name;
          EXPECT_GE(ci[1].get<double>(), v.get<double>() - 1e-12) << row["model"] << " " << f.name;
        }
      }
    // L1 and PSNR are defined on every frame; only the noise leak (-inf) or signal figures may be null.
    for (const char* key : {"rd_l1", "bf_l1", "rd_l1_cell", "bf_l1_cell", "rd_psnr_db", "bf_psnr_db"})
      EXPECT_TRUE(row["real"][key].is_number()) << row["model"] << " real." << key;
  }
  EXPECT_EQ(j["rows"][models + 1]["real_train_frames"], 2);  // sim_finetuned at budget 2
  EXPECT_EQ(j["rows"][models + 2]["real_train_frames"], 6);  // real_only at "all"
  EXPECT_EQ(j["rows"][models + 3]["real_train_frames"], 6);  // sim_finetuned at "all"
  // Zero-fill leaves the predicted channels empty: paper L1 of exactly 1 on both domains, and a silent leak.
  constexpr double kTol = 1e-9;
  EXPECT_EQ(j["rows"][0]["model"], "zero_fill");
  EXPECT_NEAR(j["rows"][0]["real"]["rd_l1"].get<double>(), 1.0, kTol);
  EXPECT_NEAR(j["rows"][0]["sim_val"]["rd_l1"].get<double>(), 1.0, kTol);
  EXPECT_TRUE(j["rows"][0]["real"]["noise_leak_db"].is_null());
  EXPECT_EQ(j["bootstrap"]["resamples"], 2000);
  ASSERT_EQ(j["plots"].size(), 6u);
  for (const auto& p : j["plots"]) EXPECT_TRUE(file_exists(p.get<std::string>())) << p;
  EXPECT_TRUE(file_exists(o.out_dir + "/transfer.md"));

  TransferOptions bad = o;
  bad.task = TaskKind::Missing;
  EXPECT_THROW(run_transfer(bad), Error);
}

TEST(Transfer, TheCurriculumIsPartOfTheSimRunOnly) {
  TransferOptions o = tiny_transfer("transfer_cur", 4, 1, 2, 41, test::TinyDatasetSpec{}.noise_power);
  o.task = TaskKind::SuperResolution;
  o.config.epochs = 3;
  o.config.curriculum.epochs = 2;  // 2 analytic epochs, then 1 on the sim dataset
  o.diagnostics_frames = 0;
  run_transfer(o);
  auto run_config = [&](const std::string& run) {
    return train_config_from_json(read_text_file(o.out_dir + "/runs/" + run + "/config.json"), run);
  };
  const TrainConfig sim_run = run_config("sim_only");
  EXPECT_EQ(sim_run.curriculum.epochs, 2);
  EXPECT_EQ(sim_run.epochs, 3);
  // Real-only is the arm without any pretraining, and fine-tuning starts from the sim run: both train on real
  // frames alone, for the sim run's dataset epochs when finetune_epochs is not set.
  for (const char* run : {"real_only_all", "sim_finetuned_all"}) {
    const TrainConfig c = run_config(run);
    EXPECT_FALSE(c.curriculum.on()) << run;
    EXPECT_EQ(c.epochs, 1) << run;
  }
}

TEST(Transfer, FineTuningMixesAnalyticFramesWithTheSimDevicesErrorsWhenAsked) {
  TransferOptions o = tiny_transfer("transfer_mix", 4, 1, 2, 43, test::TinyDatasetSpec{}.noise_power);
  o.task = TaskKind::SuperResolution;
  o.config.epochs = 2;
  o.config.curriculum.epochs = 1;
  o.config.curriculum.pair_fraction = 0.5;
  o.finetune_mix_fraction = 0.5;
  o.diagnostics_frames = 0;
  const TransferSummary s = run_transfer(o);
  auto run_config = [&](const std::string& run) {
    return train_config_from_json(read_text_file(o.out_dir + "/runs/" + run + "/config.json"), run);
  };
  const TrainConfig finetune = run_config("sim_finetuned_all");
  EXPECT_TRUE(finetune.curriculum.on());
  EXPECT_EQ(finetune.curriculum.epochs, 0);  // it starts from the sim run: no analytic epochs of its own
  EXPECT_DOUBLE_EQ(finetune.curriculum.mix_fraction, 0.5);
  EXPECT_DOUBLE_EQ(finetune.curriculum.pair_fraction, 0.5);  // the sim run's analytic frames
  EXPECT_EQ(finetune.curriculum.device_from, o.sim_dir);
  EXPECT_FALSE(run_config("real_only_all").curriculum.on());  // real-only stays the arm without simulation
  EXPECT_DOUBLE_EQ(nlohmann::json::parse(read_text_file(o.out_dir + "/transfer.json"))["finetune_mix_fraction"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(s.finetune_mix_fraction, 0.5);
  TransferOptions bad = o;
  bad.finetune_mix_fraction = 1.5;
  EXPECT_THROW(run_transfer(bad), Error);
}

TEST(Transfer, CalibratedStudyCalibratesEveryRunWithTheSimsErrors) {
  TransferOptions o = tiny_transfer("transfer_cal", 4, 1, 2, 47, test::TinyDatasetSpec{}.noise_power);
  // The sim records its device (as a fitted simulation does); the recordings record none.
  std::vector<double> phases;
  DatasetManifest m = load_dataset_manifest(o.sim_dir);
  for (int c = 0; c < m.radar.num_virtual_channels(); ++c) phases.push_back(11.0 * c - 40.0);
  m.provenance_json = nlohmann::json{{"kind", "analytic-test"}, {"device", {{"channel_phases_deg", phases}}}}.dump();
  save_dataset_manifest(o.sim_dir, m);
  o.task = TaskKind::SuperResolution;
  o.config.data.calibrate = true;
  o.diagnostics_frames = 0;
  const TransferSummary s = run_transfer(o);
  EXPECT_TRUE(s.calibrated);
  EXPECT_TRUE(nlohmann::json::parse(read_text_file(o.out_dir + "/transfer.json"))["calibrated"].get<bool>());
  for (const char* run : {"sim_only", "real_only_all", "sim_finetuned_all"}) {
    SCOPED_TRACE(run);
    EXPECT_EQ(read_checkpoint_info(o.out_dir + "/runs/" + run + "/best.pt").calibration.channel_phases_deg, phases);
  }
  EXPECT_EQ(train_config_from_json(read_text_file(o.out_dir + "/runs/real_only_all/config.json"), "real_only").data.calibration_from,
            o.sim_dir);
}

}  // namespace
}  // namespace r2s2::train
