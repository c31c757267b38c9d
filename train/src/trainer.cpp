// `r2s2 train` (trainer.h): the training loop, validation, checkpoints and resume, data-parallel
// over Gloo when launched with a rendezvous.
#include "r2s2/train/trainer.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "checkpoint_io.h"
#include "dist.h"
#include "loss.h"
#include "model.h"
#include "optim.h"
#include "progress.h"
#include "r2s2/core/error.h"
#include "r2s2/core/image.h"
#include "r2s2/core/io_util.h"
#include "r2s2/train/data.h"
#include "r2s2/train/reconstructor.h"
#include "torch_util.h"

namespace r2s2::train {

using namespace detail;

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string describe_model(const ModelConfig& m) {
  std::ostringstream s;
  if (m.arch == ModelArch::Local)
    s << "local (kernel " << m.local_kernel << ", width " << m.local_width << ", " << m.local_layers << " hidden layers)";
  else
    s << "unet (width " << m.width << ", depth " << m.depth << ", embed " << m.embed_dim << ")";
  if (m.equivariant) s << ", equivariant";
  if (m.channels_last) s << ", channels_last";
  if (m.bf16) s << (cpu_has_avx512_bf16() ? ", bf16" : ", bf16 requested (no AVX512-BF16 here: float32)");
  return s.str();
}

std::string model_json(const ModelConfig& m) {
  TrainConfig c;
  c.model = m;
  return nlohmann::json::parse(train_config_to_json(c))["model"].dump();
}

// Sums of per-sample values: total and the six terms, plus the sample count.
struct LossSums {
  std::array<double, 1 + kLossTerms> sum{};
  double count = 0;
  void add_batch(const LossResult& r, const std::array<double, kLossTerms>& weights) {
    const auto b = r.terms[0].size(0);
    std::vector<torch::Tensor> cols;
    for (const auto& t : r.terms) cols.push_back(t.to(torch::kFloat64));
    auto m = torch::stack(cols, 1);  // (B, 6)
    auto acc = m.accessor<double, 2>();
    for (std::int64_t i = 0; i < b; ++i) {
      double total = 0;
      for (int k = 0; k < kLossTerms; ++k) {
        sum[1 + k] += acc[i][k];
        total += weights[k] * acc[i][k];
      }
      sum[0] += total;
    }
    count += static_cast<double>(b);
  }
  void allreduce(ProcessGroup* group) {
    if (!group) return;
    auto t = torch::zeros({2 + kLossTerms}, torch::kFloat64);
    for (int i = 0; i <= kLossTerms; ++i) t[i] = sum[i];
    t[1 + kLossTerms] = count;
    group->allreduce_sum(t);
    for (int i = 0; i <= kLossTerms; ++i) sum[i] = t[i].item<double>();
    count = t[1 + kLossTerms].item<double>();
  }
  std::vector<double> means() const {
    std::vector<double> out;
    for (double s : sum) out.push_back(count > 0 ? s / count : kNaN);
    return out;
  }
};

std::array<double, kLossTerms> loss_weights(const LossConfig& l) {
  return {l.rd_rec, l.rd_energy, l.rd_tv, l.bf_rec, l.bf_energy, l.bf_tv};
}

void write_metrics_log(const std::string& path, const CheckpointInfo& info, int steps_per_epoch, int log_every) {
  std::ostringstream out;
  std::size_t step_index = 0;
  for (const auto& e : info.epochs) {
    for (int s = 1; s <= steps_per_epoch && step_index < info.step_losses.size(); ++s, ++step_index) {
      if (s % log_every != 0 && s != steps_per_epoch) continue;
      const auto& v = info.step_losses[step_index];
      nlohmann::json j = {{"type", "step"}, {"epoch", e.epoch}, {"step", s},
                          {"global_step", step_index + 1}, {"loss", v[0]}, {"lr", v[1 + kLossTerms]}};
      for (int k = 0; k < kLossTerms; ++k) j[kLossTermNames[k]] = v[1 + k];
      out << j.dump() << "\n";
    }
    nlohmann::json j = {{"type", "epoch"}, {"epoch", e.epoch}, {"train_loss", e.train_loss},
                        {"lr", e.lr}, {"seconds", e.seconds}, {"best", e.best}};
    j["val_loss"] = std::isfinite(e.val_loss) ? nlohmann::json(e.val_loss) : nlohmann::json(nullptr);
    for (int k = 0; k < kLossTerms && k < static_cast<int>(e.val_terms.size()); ++k)
      j[std::string("val_") + kLossTermNames[k]] =
          std::isfinite(e.val_terms[k]) ? nlohmann::json(e.val_terms[k]) : nlohmann::json(nullptr);
    out << j.dump() << "\n";
  }
  write_text_atomic(path, out.str());
}

void write_loss_curve(const std::string& path, const CheckpointInfo& info, int steps_per_epoch) {
  LineSeries steps{"train (per step)", {}, {}}, train{"train (epoch mean)", {}, {}}, val{"validation", {}, {}};
  for (std::size_t i = 0; i < info.step_losses.size(); ++i) {
    steps.x.push_back(static_cast<double>(i + 1) / steps_per_epoch);
    steps.y.push_back(info.step_losses[i][0]);
  }
  for (const auto& e : info.epochs) {
    train.x.push_back(e.epoch);
    train.y.push_back(e.train_loss);
    if (std::isfinite(e.val_loss)) {
      val.x.push_back(e.epoch);
      val.y.push_back(e.val_loss);
    }
  }
  LinePlotOptions o;
  o.title = "R2-S2 training loss";
  o.x_label = "epoch";
  o.y_label = "loss";
  o.log_y = true;
  write_png(path, render_line_plot({steps, train, val}, o));
}

// Separates the augmentation seeds from the mask seeds drawn from the same (run seed, epoch, frame).
constexpr std::uint64_t kAugmentStream = 0x61756d656e74ULL;

// Separates the crop seeds likewise.
constexpr std::uint64_t kCropStream = 0x63726f70ULL;

// And the analytic-frame seeds of curriculum epochs.
constexpr std::uint64_t kAnalyticStream = 0x616e616c79ULL;  // "analy"

// And the draws that pick the analytic samples of dataset epochs (curriculum.mix_fraction).
constexpr std::uint64_t kMixStream = 0x6d6978ULL;  // "mix"

// Curriculum epochs: every sample becomes an analytic frame (fraction 1), keeping its mask, augmentation and
// crop seeds; later epochs: each sample with probability `fraction`.
void make_analytic(std::vector<std::vector<LoadItem>>& batches, double fraction) {
  for (auto& batch : batches)
    for (auto& item : batch) {
      if (fraction < 1 && unit_interval(mix64(item.mask_seed ^ kMixStream)) >= fraction) continue;
      item.analytic_seed = mix64(item.mask_seed ^ kAnalyticStream) | 1;
      item.frame = -1;
    }
}

// The epoch's training samples: each frame crops_per_frame times (copy k of a frame gets its own mask,
// augmentation and crop seeds; copy 0 keeps the seeds of a run without crops), in a seeded order.
struct FrameCopy {
  int frame = 0;
  int copy = 0;
};

std::vector<FrameCopy> epoch_order(const std::vector<int>& frames, int crops_per_frame, std::uint64_t seed, int epoch) {
  std::vector<FrameCopy> samples;
  for (int k = 0; k < crops_per_frame; ++k)
    for (int f : frames) samples.push_back({f, k});
  // Shuffling positions permutes exactly as shuffling the frame list did before crops existed.
  std::vector<int> position(samples.size());
  for (std::size_t i = 0; i < position.size(); ++i) position[i] = static_cast<int>(i);
  seeded_shuffle(position, mix64(seed ^ (0x65706f6368ULL + static_cast<std::uint64_t>(epoch))));  // "epoch"
  std::vector<FrameCopy> order;
  for (int p : position) order.push_back(samples[static_cast<std::size_t>(p)]);
  return order;
}

std::vector<std::vector<LoadItem>> make_batches(const std::vector<FrameCopy>& samples, int batch, int rank,
                                                int world, std::uint64_t seed, int epoch, bool augment) {
  std::vector<std::vector<LoadItem>> out;
  for (std::size_t start = 0; start < samples.size(); start += static_cast<std::size_t>(batch)) {
    std::vector<LoadItem> local;
    const std::size_t end = std::min(samples.size(), start + static_cast<std::size_t>(batch));
    for (std::size_t i = start; i < end; ++i)
      if (static_cast<int>((i - start) % static_cast<std::size_t>(world)) == rank) {
        std::uint64_t mask = mask_seed(seed, epoch, samples[i].frame);
        if (samples[i].copy > 0) mask = mix64(mask + static_cast<std::uint64_t>(samples[i].copy));
        local.push_back({samples[i].frame, mask, 0, augment ? (mix64(mask ^ kAugmentStream) | 1) : 0,
                         mix64(mask ^ kCropStream)});
      }
    out.push_back(std::move(local));
  }
  return out;
}

// Sum over ranks of every trainable parameter's gradient, as one flat buffer.
void allreduce_gradients(ProcessGroup& group, const std::vector<torch::Tensor>& params) {
  std::vector<torch::Tensor> flat;
  for (const auto& p : params) flat.push_back(p.grad().defined() ? p.grad().reshape({-1}) : torch::zeros({p.numel()}));
  auto buffer = torch::cat(flat).contiguous();
  group.allreduce_sum(buffer);
  std::int64_t offset = 0;
  torch::NoGradGuard no_grad;
  for (const auto& p : params) {
    auto part = buffer.narrow(0, offset, p.numel()).view(p.sizes());
    if (p.grad().defined()) p.grad().copy_(part);
    else p.mutable_grad() = part.clone();
    offset += p.numel();
  }
}

bool same_except_run_length(TrainConfig a, TrainConfig b) {
  a.epochs = b.epochs;
  a.threads = b.threads;
  return train_config_to_json(a) == train_config_to_json(b);
}

// Who takes part in a run and where its files go.
struct RunContext {
  std::unique_ptr<ProcessGroup> group;  // data-parallel ranks; null for a single process
  int rank = 0, world = 1;
  bool lead = false;  // writes the run's files
  bool talk = false;  // prints to the console
  std::string last_path, best_path, weights_path;
};

RunContext open_run(const TrainOptions& opt) {
  RunContext run;
  run.group = process_group_from_environment();
  run.rank = run.group ? run.group->rank() : 0;
  run.world = run.group ? run.group->world_size() : 1;
  run.lead = run.rank == 0 || opt.every_rank_writes;
  run.talk = run.rank == 0 && !opt.quiet;
  if (opt.out_dir.empty()) throw Error("train: no output directory (--out)");
  if (opt.resume && !opt.init_checkpoint.empty())
    throw Error("train: --resume continues a run from its own last.pt; it cannot be combined with --init");
  make_directories(opt.out_dir);
  run.last_path = opt.out_dir + "/last.pt";
  run.best_path = opt.out_dir + "/best.pt";
  run.weights_path = opt.out_dir + "/weights.pt";
  return run;
}

// The run's configuration: the given one, or on --resume the run's own (its last.pt, loaded into `resumed`), with
// the options' epochs and threads on top.
TrainConfig resolve_config(const TrainOptions& opt, const RunContext& run, CheckpointData& resumed) {
  TrainConfig cfg = opt.config;
  if (opt.resume) {
    if (!file_exists(run.last_path))
      throw Error(run.last_path + ": nothing to resume (no last.pt in the run directory)");
    resumed = load_checkpoint(run.last_path);
    if (resumed.optimizer.empty())
      throw Error(run.last_path + ": holds no optimizer state (an exported model, r2s2 export-model); it cannot be "
                  "resumed: start a new run from it with --init");
    if (opt.config_given && !same_except_run_length(opt.config, resumed.info.config))
      throw Error("resume: the given training config differs from the run's (" + opt.out_dir +
                  "/config.json); only epochs and threads may change on resume");
    cfg = resumed.info.config;
  } else if (file_exists(run.last_path)) {
    throw Error(opt.out_dir + ": already holds a run (last.pt); pass --resume to continue it or choose another --out");
  }
  if (opt.epochs > 0) cfg.epochs = opt.epochs;
  if (opt.threads >= 0) cfg.threads = opt.threads;
  cfg.validate();
  if (opt.resume && cfg.epochs < resumed.info.epoch)
    throw Error("resume: the run has already completed " + std::to_string(resumed.info.epoch) + " epochs, more than --epochs " +
                std::to_string(cfg.epochs));
  return cfg;
}

// The normalisation the run starts from: the config's, --init's (whose architecture the run also takes; the
// checkpoint is loaded into `init`) or the resumed run's.
NormalizationSpec starting_normalization(const TrainOptions& opt, bool talk, const CheckpointData& resumed,
                                         TrainConfig& cfg, CheckpointData& init) {
  NormalizationSpec norm{cfg.data.normalization, 1.0};
  if (!opt.init_checkpoint.empty() && !opt.resume) {
    init = load_checkpoint(opt.init_checkpoint);
    if (model_json(init.info.config.model) != model_json(cfg.model) && talk)
      std::cerr << "r2s2 train: using the model architecture of " << opt.init_checkpoint << " "
                << model_json(init.info.config.model) << "\n";
    cfg.model = init.info.config.model;
    norm = init.info.normalization;
    cfg.data.normalization = norm.mode;
    if (norm.mode == NormalizationMode::Fixed) cfg.data.normalization_scale = norm.scale;
  }
  if (opt.resume) norm = resumed.info.normalization;
  return norm;
}

struct RunFrames {
  std::vector<int> train, val;
};

// The manifest's train and validation frames within the config's budgets.
RunFrames select_frames(const DatasetManifest& manifest, const TrainConfig& cfg, const std::string& dataset_dir) {
  RunFrames f{manifest.frame_indices(Split::Train), manifest.frame_indices(Split::Validation)};
  if (cfg.data.max_train_frames > 0 && static_cast<int>(f.train.size()) > cfg.data.max_train_frames) {
    seeded_shuffle(f.train, mix64(cfg.seed ^ 0x627564676574ULL));  // "budget": nested subsets across sizes
    f.train.resize(static_cast<std::size_t>(cfg.data.max_train_frames));
    std::sort(f.train.begin(), f.train.end());
  }
  if (cfg.data.max_val_frames > 0 && static_cast<int>(f.val.size()) > cfg.data.max_val_frames)
    f.val.resize(static_cast<std::size_t>(cfg.data.max_val_frames));
  if (f.train.empty()) throw Error(dataset_dir + ": the manifest has no frames in the train split");
  return f;
}

// The network, seeded from the config, with --init's or the resumed run's weights, the same on every rank.
R2S2Net build_network(const TrainOptions& opt, const RunContext& run, const TrainConfig& cfg,
                      const Partition& partition, const CheckpointData& init, const CheckpointData& resumed) {
  torch::manual_seed(cfg.seed);
  R2S2Net net(model_spec(cfg, partition));
  if (!init.model.empty()) load_module_state(*net, init.model, opt.init_checkpoint);
  if (opt.resume) load_module_state(*net, resumed.model, run.last_path);
  if (run.group) {
    torch::NoGradGuard no_grad;
    for (auto& p : net->parameters()) run.group->broadcast(p);
  }
  return net;
}

// The parameters the optimiser updates: all but a frozen encoder's, which stop needing gradients.
std::vector<std::pair<std::string, torch::Tensor>> trainable_parameters(R2S2Net& net, bool freeze_encoder) {
  std::vector<std::pair<std::string, torch::Tensor>> trainable;
  for (auto& p : net->named_parameters()) {
    const bool freeze = freeze_encoder && net->is_encoder_parameter(p.key());
    p.value().set_requires_grad(!freeze);
    if (!freeze) trainable.emplace_back(p.key(), p.value());
  }
  if (trainable.empty()) throw Error("train: every parameter is frozen");
  return trainable;
}

CheckpointInfo starting_info(const TrainOptions& opt, const CheckpointData& resumed, const TrainConfig& cfg,
                             const DatasetManifest& manifest, const Partition& partition,
                             const NormalizationSpec& norm) {
  CheckpointInfo info;
  if (opt.resume) {
    info = resumed.info;
    info.config = cfg;
  } else {
    info.config = cfg;
    info.radar = manifest.radar;
    info.ula_channels = partition.ula_channels;
    info.partition = partition;
    info.normalization = norm;
    info.best_val_loss = kNaN;
  }
  return info;
}

void print_setup(const TrainConfig& cfg, const Partition& partition, const CheckpointInfo& info,
                 const RunFrames& frames, const FrameSource& source, int steps_per_epoch, int threads, int world) {
  std::cerr << "r2s2 train: " << partition.describe() << "\n"
            << "  model: " << info.parameters << " parameters, " << describe_model(cfg.model)
            << (cfg.freeze_encoder ? ", encoder frozen" : "")
            << "\n  data: " << frames.train.size() << " train / " << frames.val.size() << " val frames, "
            << source.range_bins() << " range x " << source.doppler_bins() << " Doppler bins, batch "
            << cfg.batch_size << ", " << steps_per_epoch << " steps/epoch\n"
            << "  threads: " << threads << " LibTorch, " << cfg.data.loader_threads << " loader"
            << (world > 1 ? ", data-parallel over " + std::to_string(world) + " ranks" : std::string()) << "\n";
}

// The analytic frames of the curriculum epochs; null without a curriculum.
std::unique_ptr<AnalyticFrames> curriculum_frames(const TrainConfig& cfg, const std::string& dataset_dir,
                                                  const RadarConfig& radar, const FrameSource& source, bool talk) {
  if (!cfg.curriculum.on()) return nullptr;
  auto analytic = std::make_unique<AnalyticFrames>();
  analytic->config = cfg.curriculum;
  if (cfg.curriculum.crop_sized_frames) {
    // The batch's crop size (an axis longer than the map is the whole axis, as for the dataset's crops).
    const int range_bins = std::min(cfg.data.crop_range_bins, source.range_bins());
    const int doppler_bins = std::min(cfg.data.crop_doppler_bins, source.doppler_bins());
    analytic->radar = std::make_shared<const RadarConfig>(crop_sized_radar(radar, range_bins, doppler_bins));
    // The dataset's processing, calibration included, so analytic frames are calibrated as its frames are.
    analytic->processor = std::make_shared<const RangeDopplerProcessor>(*analytic->radar, source.processing());
  }
  if (cfg.data.calibrate) {
    // Calibrated, the analytic frames carry exactly the errors the calibration removes, so they come out as
    // the calibrated array, with the per-channel noise scaling a calibrated recording has.
    analytic->device = source.calibration();
    if (!cfg.curriculum.device_from.empty()) {
      const DeviceErrors named = load_device_errors(cfg.curriculum.device_from, radar);
      if (named.channel_gains_db != analytic->device.channel_gains_db ||
          named.channel_phases_deg != analytic->device.channel_phases_deg)
        throw Error("curriculum.device_from: " + named.source + " holds other errors than the calibration removes (" +
                    analytic->device.source + "); with data.calibrate the analytic frames carry the calibration's");
    }
  } else if (cfg.curriculum.device_errors) {
    analytic->device = load_device_errors(cfg.curriculum.device_from.empty() ? dataset_dir : cfg.curriculum.device_from, radar);
  }
  if (!talk) return analytic;
  const CurriculumConfig& c = cfg.curriculum;
  std::cerr << "  curriculum: " << (c.epochs > 0 ? "epochs 1-" + std::to_string(c.epochs) : std::string("no epochs"))
            << " on analytic frames (1-" << c.max_clusters << " cells of 1-"
            << c.max_waves << " plane waves, SNR " << c.snr_db_min << "-" << c.snr_db_max << " dB";
  if (c.pair_fraction > 0)
    std::cerr << "; close pairs at " << c.pair_fraction << " of the cells, " << c.pair_min_separation_deg << "-"
              << c.pair_max_separation_deg << " deg apart";
  if (analytic->radar)
    std::cerr << "; crop-sized frames of " << analytic->radar->range_bins() << " x "
              << analytic->radar->waveform.chirp_loops_per_frame << " bins";
  if (c.mix_fraction > 0) std::cerr << "; then " << c.mix_fraction << " of each dataset epoch's samples analytic";
  std::cerr << "); device errors: " << (c.device_errors ? analytic->device.source : std::string("off")) << "\n";
  return analytic;
}

// What the epochs of a run share: the data, the network, the optimiser and the run's length.
struct EpochLoop {
  const TrainConfig& cfg;
  const RunContext& run;
  const FrameSource& source;
  const RunFrames& frames;
  const AnalyticFrames* analytic;
  R2S2Net& net;
  Adam& adam;
  std::vector<torch::Tensor> trainable;
  torch::Tensor input_index, in_array;
  std::array<double, kLossTerms> weights;
  int steps_per_epoch = 0;
  std::int64_t total_steps = 0;
  int last_epoch = 0;  // where this invocation stops (stop_after_epoch), at most cfg.epochs
};

// One optimiser step on this rank's share of a global batch of global_size samples. Returns the step's loss
// sums over every rank (means: the step's loss and terms).
LossSums train_step(const EpochLoop& loop, Batch& b, int global_size, double lr) {
  for (auto& p : loop.trainable)
    if (p.grad().defined()) p.mutable_grad().zero_();
  LossSums sums;
  if (b.size > 0) {
    auto data = batch_data(b), known = batch_known(b);
    auto pred = loop.net->forward(model_input(data, known, loop.input_index));
    LossResult loss = r2s2_loss(pred, data, known, loop.in_array, loop.cfg.loss, global_size);
    loss.total.backward();
    sums.add_batch(loss, loop.weights);
  }
  if (loop.run.group) allreduce_gradients(*loop.run.group, loop.trainable);
  loop.adam.step(lr);
  return sums;
}

// The cosine schedule over the run; with curriculum.restart_lr one over the analytic epochs and a fresh one
// over the dataset epochs after them, so the scene epochs start at lr_start as a fine-tuning run would.
double scheduled_lr(const EpochLoop& loop, std::int64_t step) {
  const CurriculumConfig& cur = loop.cfg.curriculum;
  std::int64_t total = loop.total_steps;
  if (cur.restart_lr && cur.epochs > 0 && cur.epochs < loop.cfg.epochs) {
    const std::int64_t analytic = static_cast<std::int64_t>(loop.steps_per_epoch) * cur.epochs;
    if (step < analytic) total = analytic;
    else step -= analytic, total -= analytic;
  }
  return cosine_lr(loop.cfg.optimizer, step, total);
}

// Trains one epoch, appending each step's losses and learning rate to info.step_losses. Returns the mean
// training loss over the steps; lr receives the last step's learning rate.
double train_epoch(const EpochLoop& loop, int epoch, CheckpointInfo& info, ProgressBar& bar, double& lr) {
  const TrainConfig& cfg = loop.cfg;
  const std::vector<FrameCopy> order = epoch_order(loop.frames.train, cfg.data.crops_per_frame, cfg.seed, epoch);
  auto batches = make_batches(order, cfg.batch_size, loop.run.rank, loop.run.world, cfg.seed, epoch, cfg.data.augment);
  if (epoch <= cfg.curriculum.epochs) make_analytic(batches, 1.0);
  else if (cfg.curriculum.mix_fraction > 0) make_analytic(batches, cfg.curriculum.mix_fraction);
  std::vector<int> global_sizes;
  for (std::size_t s = 0; s < order.size(); s += static_cast<std::size_t>(cfg.batch_size))
    global_sizes.push_back(static_cast<int>(std::min<std::size_t>(cfg.batch_size, order.size() - s)));
  BatchLoader loader(loop.source, std::move(batches), cfg.data.loader_threads, cfg.data.prefetch_batches,
                     crop_spec(cfg.data), loop.analytic);
  loop.net->train();
  double epoch_loss = 0;
  Batch b;
  for (int step = 0; step < loop.steps_per_epoch; ++step) {
    const auto step_start = Clock::now();
    if (!loader.next(b)) throw Error("train: loader ended early (internal error)");
    lr = scheduled_lr(loop, info.global_step);
    LossSums sums = train_step(loop, b, global_sizes[step], lr);
    ++info.global_step;
    sums.allreduce(loop.run.group.get());
    std::vector<double> means = sums.means();
    means.push_back(lr);
    info.step_losses.push_back(means);
    epoch_loss += means[0];
    const double remaining = static_cast<double>(loop.total_steps - info.global_step) -
                             static_cast<double>(cfg.epochs - loop.last_epoch) * loop.steps_per_epoch;
    bar.update(epoch, cfg.epochs, step + 1, loop.steps_per_epoch, means[0], seconds_since(step_start), remaining);
    if (!std::isfinite(means[0]))
      throw Error("train: the loss became " + std::to_string(means[0]) + " at epoch " + std::to_string(epoch) +
                  " step " + std::to_string(step + 1) + " (lower optimizer.lr_start or check the data)");
  }
  return epoch_loss / loop.steps_per_epoch;
}

// Mean validation loss and terms over every rank's share of the validation frames (NaN without any).
std::vector<double> validation_losses(const EpochLoop& loop) {
  const TrainConfig& cfg = loop.cfg;
  const std::vector<int>& frames = loop.frames.val;
  LossSums sums;
  if (!frames.empty()) {
    torch::NoGradGuard no_grad;
    loop.net->eval();
    std::vector<std::vector<LoadItem>> batches;
    std::vector<LoadItem> cur;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      if (static_cast<int>(i % static_cast<std::size_t>(loop.run.world)) != loop.run.rank) continue;
      cur.push_back({frames[i], mask_seed(cfg.seed, -1, frames[i]), 0});
      if (static_cast<int>(cur.size()) == cfg.batch_size) batches.push_back(std::move(cur)), cur.clear();
    }
    if (!cur.empty()) batches.push_back(std::move(cur));
    BatchLoader loader(loop.source, std::move(batches), cfg.data.loader_threads, cfg.data.prefetch_batches);
    Batch b;
    while (loader.next(b)) {
      auto data = batch_data(b), known = batch_known(b);
      auto pred = loop.net->forward(model_input(data, known, loop.input_index));
      sums.add_batch(r2s2_loss(pred, data, known, loop.in_array, cfg.loss, 1.0), loop.weights);
    }
    loop.net->train();
  }
  sums.allreduce(loop.run.group.get());
  return sums.means();
}

// Records a finished epoch in info; returns whether it is the best so far (without validation frames the
// latest epoch stands in).
bool record_epoch(const EpochLoop& loop, int epoch, double train_loss, double lr, const std::vector<double>& val,
                  Clock::time_point epoch_start, CheckpointInfo& info) {
  EpochRecord rec;
  rec.epoch = epoch;
  rec.train_loss = train_loss;
  rec.val_loss = val[0];
  rec.val_terms.assign(val.begin() + 1, val.end());
  rec.lr = lr;
  rec.seconds = seconds_since(epoch_start);
  info.epoch = epoch;
  const bool no_val = loop.frames.val.empty();
  const bool better = no_val ? true : (!std::isfinite(info.best_val_loss) || val[0] < info.best_val_loss);
  rec.best = better;
  info.epochs.push_back(rec);
  if (better) {
    info.best_epoch = epoch;
    info.best_val_loss = no_val ? kNaN : val[0];
  }
  return better;
}

// last.pt (and best.pt when the epoch is the best), metrics.jsonl and loss_curve.png after an epoch.
void write_epoch_files(const EpochLoop& loop, const std::string& out_dir, const CheckpointInfo& info, bool better) {
  CheckpointData ck;
  ck.info = info;
  ck.model = module_state(*loop.net);
  ck.optimizer = loop.adam.state();
  ck.adam_step = loop.adam.steps();
  save_checkpoint(loop.run.last_path, ck);
  if (better) save_checkpoint(loop.run.best_path, ck);
  write_metrics_log(out_dir + "/metrics.jsonl", info, loop.steps_per_epoch, loop.cfg.log_every_steps);
  write_loss_curve(out_dir + "/loss_curve.png", info, loop.steps_per_epoch);
}

std::string epoch_summary(const TrainConfig& cfg, const EpochRecord& rec, bool has_val) {
  std::ostringstream msg;
  msg << "epoch " << rec.epoch << "/" << cfg.epochs << ": train " << rec.train_loss << ", val "
      << (std::isfinite(rec.val_loss) ? std::to_string(rec.val_loss) : std::string("n/a")) << ", lr " << rec.lr << ", "
      << format_duration(rec.seconds) << (rec.best && has_val ? " (best)" : "");
  return msg.str();
}

TrainSummary summarise_run(const CheckpointInfo& info, const RunContext& run) {
  TrainSummary s;
  s.parameters = info.parameters;
  s.epochs_completed = info.epoch;
  s.best_epoch = info.best_epoch;
  s.best_val_loss = info.best_val_loss;
  s.epochs = info.epochs;
  s.step_losses = info.step_losses;
  s.last_path = run.last_path;
  s.best_path = run.best_path;
  s.weights_path = file_exists(run.weights_path) ? run.weights_path : "";
  return s;
}

}  // namespace

std::int64_t model_parameter_count(const TrainConfig& config, int ula_channels) {
  const Partition p = make_partition(config.task, ula_channels);
  R2S2Net net(model_spec(config, p));
  return count_parameters(*net);
}

TrainSummary train_model(const TrainOptions& opt) {
  const auto run_start = Clock::now();
  const RunContext run = open_run(opt);
  CheckpointData resumed, init;
  TrainConfig cfg = resolve_config(opt, run, resumed);
  const int threads = configure_threads(cfg.threads);
  NormalizationSpec norm = starting_normalization(opt, run.talk, resumed, cfg, init);

  const DatasetManifest manifest = load_dataset_manifest(opt.dataset_dir);
  const int ula_n = static_cast<int>(manifest.radar.azimuth_ula().channels.size());
  const Partition partition = make_partition(cfg.task, ula_n);
  if (!init.model.empty()) {
    const std::string diff = ula_layout_difference(init.info.radar, manifest.radar);
    if (!diff.empty())
      throw Error(opt.init_checkpoint + ": trained on radar '" + init.info.radar.name + "', which does not match " +
                  opt.dataset_dir + " (radar '" + manifest.radar.name + "'): " + diff);
  }
  FrameSource source(opt.dataset_dir, cfg.data, partition, norm);
  const DeviceErrors& init_calibration = init.info.calibration;
  if (!init.model.empty() && !cfg.data.calibrate && !init_calibration.ideal())
    throw Error(opt.init_checkpoint + ": trained on a calibrated array (the device errors of " + init_calibration.source +
                " removed), and " + opt.dataset_dir + " would reach it uncalibrated: set data.calibrate (and, for a "
                "recording, data.calibration_from)");
  const RunFrames frames = select_frames(manifest, cfg, opt.dataset_dir);
  if (norm.mode == NormalizationMode::Fixed && !opt.resume && init.model.empty()) {
    norm.scale = cfg.data.normalization_scale > 0 ? cfg.data.normalization_scale : source.estimate_fixed_scale(frames.train);
    cfg.data.normalization_scale = norm.scale;
    source.set_normalization(norm);
  }
  const std::size_t samples_per_epoch = frames.train.size() * static_cast<std::size_t>(cfg.data.crops_per_frame);
  const int steps_per_epoch = static_cast<int>((samples_per_epoch + cfg.batch_size - 1) / cfg.batch_size);

  R2S2Net net = build_network(opt, run, cfg, partition, init, resumed);
  const auto trainable = trainable_parameters(net, cfg.freeze_encoder);
  Adam adam(trainable, cfg.optimizer);
  if (opt.resume) adam.load_state(resumed.optimizer, resumed.adam_step);

  CheckpointInfo info = starting_info(opt, resumed, cfg, manifest, partition, norm);
  // The errors this run removes from its inputs, so inference removes the same ones.
  info.calibration = source.calibration();
  info.parameters = count_parameters(*net);
  if (run.lead) write_text_atomic(opt.out_dir + "/config.json", train_config_to_json(cfg));
  if (run.talk) print_setup(cfg, partition, info, frames, source, steps_per_epoch, threads, run.world);
  if (run.talk && cfg.data.calibrate) std::cerr << "  calibration: device errors of " << source.calibration().source << " removed\n";
  const std::unique_ptr<AnalyticFrames> analytic = curriculum_frames(cfg, opt.dataset_dir, manifest.radar, source, run.talk);

  EpochLoop loop{cfg, run, source, frames, analytic.get(), net, adam, {}, index_tensor(partition.model_inputs),
                 mask_tensor(partition.in_array), loss_weights(cfg.loss), steps_per_epoch,
                 static_cast<std::int64_t>(steps_per_epoch) * cfg.epochs,
                 opt.stop_after_epoch > 0 ? std::min(cfg.epochs, opt.stop_after_epoch) : cfg.epochs};
  for (const auto& p : trainable) loop.trainable.push_back(p.second);
  ProgressBar bar(run.talk && opt.progress, cfg.log_every_steps);
  for (int epoch = info.epoch + 1; epoch <= loop.last_epoch; ++epoch) {
    const auto epoch_start = Clock::now();
    double lr = 0;
    const double train_loss = train_epoch(loop, epoch, info, bar, lr);
    const bool better = record_epoch(loop, epoch, train_loss, lr, validation_losses(loop), epoch_start, info);
    if (run.lead) write_epoch_files(loop, opt.out_dir, info, better);
    bar.finish_epoch(epoch_summary(cfg, info.epochs.back(), !frames.val.empty()));
    if (run.group) run.group->barrier();
  }
  if (run.lead && file_exists(run.best_path) && info.epoch == cfg.epochs) export_weights(run.best_path, run.weights_path);
  if (run.group) run.group->barrier();

  TrainSummary s = summarise_run(info, run);
  if (run.talk)
    std::cerr << "r2s2 train: done in " << format_duration(seconds_since(run_start)) << "; best epoch " << s.best_epoch
              << " -> " << run.best_path << "\n";
  return s;
}

}  // namespace r2s2::train
