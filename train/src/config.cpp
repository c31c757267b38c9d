// The training config's strict reader and writer (config.h): every key checked, unknown keys refused.
#include "r2s2/train/config.h"

#include <cmath>
#include <cstdint>
#include <cstdlib>

#include "r2s2/core/detail/json_strict.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/window.h"

namespace r2s2::train {

using detail::json;
using detail::ObjectReader;

std::string task_name(TaskKind kind) {
  switch (kind) {
    case TaskKind::SuperResolution: return "superres";
    case TaskKind::Sparse: return "sparse";
    case TaskKind::Missing: return "missing";
    case TaskKind::Explicit: return "explicit";
  }
  return "superres";
}

TaskKind parse_task(const std::string& name) {
  if (name == "superres") return TaskKind::SuperResolution;
  if (name == "sparse") return TaskKind::Sparse;
  if (name == "missing") return TaskKind::Missing;
  if (name == "explicit") return TaskKind::Explicit;
  throw Error("task '" + name + "': must be superres, sparse, missing or explicit");
}

EnergyReading parse_energy_reading(const std::string& name) {
  if (name == "map") return EnergyReading::Map;
  if (name == "cell") return EnergyReading::Cell;
  throw Error("energy reading '" + name + "': must be map or cell");
}

const char* energy_reading_name(EnergyReading reading) { return reading == EnergyReading::Cell ? "cell" : "map"; }

std::string model_arch_name(ModelArch arch) { return arch == ModelArch::Local ? "local" : "unet"; }

ModelArch parse_model_arch(const std::string& name) {
  if (name == "unet") return ModelArch::UNet;
  if (name == "local") return ModelArch::Local;
  throw Error("model arch '" + name + "': must be unet or local");
}

namespace {

std::string normalization_name(NormalizationMode m) { return m == NormalizationMode::Fixed ? "fixed" : "input_rms"; }

void positive(ObjectReader& r, const std::string& key, double v) {
  if (!(v > 0)) r.fail(key, "must be positive");
}

std::vector<int> int_list(ObjectReader& r, const std::string& key) {
  if (!r.has(key)) return {};
  const json& v = r.raw(key);
  if (!v.is_array()) r.fail(key, "must be an array of channel positions");
  std::vector<int> out;
  for (const auto& e : v) {
    if (!e.is_number_integer()) r.fail(key, "must contain integers only");
    if (e.is_number_unsigned() ? e.get<std::uint64_t>() > 1000000u : std::llabs(e.get<long long>()) > 1000000)
      r.fail(key, "holds " + e.dump() + ", not a channel position");  // not wrapped into some int
    out.push_back(e.get<int>());
  }
  return out;
}

void read_task(ObjectReader r, TaskConfig& t) {
  if (r.has("name")) {
    try {
      t.kind = parse_task(r.get<std::string>("name"));
    } catch (const Error& e) {
      r.fail("name", e.what());
    }
  }
  t.input_count = r.get_or<int>("input_count", t.input_count);
  t.sparse_step = r.get_or<int>("sparse_step", t.sparse_step);
  t.max_missing = r.get_or<int>("max_missing", t.max_missing);
  t.input_channels = int_list(r, "input_channels");
  t.label_channels = int_list(r, "label_channels");
  if (t.input_count < 1) r.fail("input_count", "must be at least 1");
  if (t.sparse_step < 0) r.fail("sparse_step", "must be >= 0 (0 = automatic)");
  if (t.max_missing < 1) r.fail("max_missing", "must be at least 1");
  if (t.kind == TaskKind::Explicit && t.input_channels.empty())
    r.fail("input_channels", "is required for the explicit task");
  if (t.kind != TaskKind::Explicit && (!t.input_channels.empty() || !t.label_channels.empty()))
    r.fail(t.input_channels.empty() ? "label_channels" : "input_channels",
           "is only meaningful with task name \"explicit\"");
  r.finish();
}

void read_model(ObjectReader r, ModelConfig& m) {
  if (r.has("arch")) {
    try {
      m.arch = parse_model_arch(r.get<std::string>("arch"));
    } catch (const Error& e) {
      r.fail("arch", e.what());
    }
  }
  m.equivariant = r.get_or<bool>("equivariant", m.equivariant);
  m.width = r.get_or<int>("width", m.width);
  m.max_width = r.get_or<int>("max_width", m.max_width);
  m.depth = r.get_or<int>("depth", m.depth);
  m.embed_dim = r.get_or<int>("embed_dim", m.embed_dim);
  m.heads = r.get_or<int>("heads", m.heads);
  m.leaky_slope = r.get_or<double>("leaky_slope", m.leaky_slope);
  m.local_kernel = r.get_or<int>("local_kernel", m.local_kernel);
  m.local_width = r.get_or<int>("local_width", m.local_width);
  m.local_layers = r.get_or<int>("local_layers", m.local_layers);
  m.channels_last = r.get_or<bool>("channels_last", m.channels_last);
  m.bf16 = r.get_or<bool>("bf16", m.bf16);
  if (m.width < 1 || m.width > 1024) r.fail("width", "must be in 1..1024");
  if (m.max_width < 0 || m.max_width > 4096) r.fail("max_width", "must be in 0..4096 (0 = no cap)");
  if (m.depth < 0 || m.depth > 6) r.fail("depth", "must be in 0..6");
  if (m.embed_dim < 1 || m.embed_dim > 256) r.fail("embed_dim", "must be in 1..256");
  if (m.heads < 1 || m.embed_dim % m.heads != 0) r.fail("heads", "must be positive and divide embed_dim");
  if (!(m.leaky_slope >= 0 && m.leaky_slope < 1)) r.fail("leaky_slope", "must be in [0, 1)");
  if (m.local_kernel < 1 || m.local_kernel > 15 || m.local_kernel % 2 == 0)
    r.fail("local_kernel", "must be odd, in 1..15");
  if (m.local_width < 1 || m.local_width > 1024) r.fail("local_width", "must be in 1..1024");
  if (m.local_layers < 0 || m.local_layers > 16) r.fail("local_layers", "must be in 0..16");
  r.finish();
}

void read_loss(ObjectReader r, LossConfig& l) {
  for (auto [key, ptr] : {std::pair<const char*, double*>{"rd_rec", &l.rd_rec}, {"rd_energy", &l.rd_energy},
                          {"rd_tv", &l.rd_tv}, {"bf_rec", &l.bf_rec}, {"bf_energy", &l.bf_energy},
                          {"bf_tv", &l.bf_tv}}) {
    *ptr = r.get_or<double>(key, *ptr);
    if (*ptr < 0) r.fail(key, "must be >= 0 (0 switches the term off)");
  }
  l.energy_beta = r.get_or<double>("energy_beta", l.energy_beta);
  positive(r, "energy_beta", l.energy_beta);
  const std::string energy = r.get_or<std::string>("energy", energy_reading_name(l.energy));
  try {
    l.energy = parse_energy_reading(energy);
  } catch (const Error& e) {
    r.fail("energy", e.what());
  }
  l.beam_nfft = r.get_or<int>("beam_nfft", l.beam_nfft);
  if (l.beam_nfft < 0) r.fail("beam_nfft", "must be >= 0 (0 = channel count)");
  if (l.rd_rec + l.rd_energy + l.rd_tv + l.bf_rec + l.bf_energy + l.bf_tv <= 0)
    r.fail("", "every loss weight is zero: nothing to train");
  r.finish();
}

void read_optimizer(ObjectReader r, OptimizerConfig& o) {
  o.lr_start = r.get_or<double>("lr_start", o.lr_start);
  o.lr_end = r.get_or<double>("lr_end", o.lr_end);
  o.beta1 = r.get_or<double>("beta1", o.beta1);
  o.beta2 = r.get_or<double>("beta2", o.beta2);
  o.eps = r.get_or<double>("eps", o.eps);
  o.weight_decay = r.get_or<double>("weight_decay", o.weight_decay);
  positive(r, "lr_start", o.lr_start);
  if (!(o.lr_end >= 0 && o.lr_end <= o.lr_start)) r.fail("lr_end", "must be in [0, lr_start]");
  if (!(o.beta1 >= 0 && o.beta1 < 1)) r.fail("beta1", "must be in [0, 1)");
  if (!(o.beta2 >= 0 && o.beta2 < 1)) r.fail("beta2", "must be in [0, 1)");
  positive(r, "eps", o.eps);
  if (o.weight_decay < 0) r.fail("weight_decay", "must be >= 0");
  r.finish();
}

void read_data(ObjectReader r, DataConfig& d) {
  d.range_window = r.get_or<std::string>("range_window", d.range_window);
  d.doppler_window = r.get_or<std::string>("doppler_window", d.doppler_window);
  for (const char* key : {"range_window", "doppler_window"}) {
    try {
      parse_window(std::string(key) == "range_window" ? d.range_window : d.doppler_window);
    } catch (const Error& e) {
      r.fail(key, e.what());
    }
  }
  d.remove_dc = r.get_or<bool>("remove_dc", d.remove_dc);
  d.remove_static_clutter = r.get_or<bool>("remove_static_clutter", d.remove_static_clutter);
  d.compensate_tdm = r.get_or<bool>("compensate_tdm", d.compensate_tdm);
  d.disambiguate_tdm = r.get_or<bool>("disambiguate_tdm", d.disambiguate_tdm);
  d.calibrate = r.get_or<bool>("calibrate", d.calibrate);
  d.calibration_from = r.get_or<std::string>("calibration_from", d.calibration_from);
  if (!d.calibration_from.empty() && !d.calibrate) r.fail("calibration_from", "needs calibrate true");
  const std::string norm = r.get_or<std::string>("normalization", normalization_name(d.normalization));
  if (norm == "input_rms") d.normalization = NormalizationMode::InputRms;
  else if (norm == "fixed") d.normalization = NormalizationMode::Fixed;
  else r.fail("normalization", "must be \"input_rms\" or \"fixed\"");
  d.normalization_scale = r.get_or<double>("normalization_scale", d.normalization_scale);
  if (d.normalization_scale < 0) r.fail("normalization_scale", "must be >= 0 (0 = estimate on training frames)");
  if (d.normalization_scale > 0 && d.normalization != NormalizationMode::Fixed)
    r.fail("normalization_scale", "is only used with normalization \"fixed\"");
  d.max_train_frames = r.get_or<int>("max_train_frames", d.max_train_frames);
  d.max_val_frames = r.get_or<int>("max_val_frames", d.max_val_frames);
  d.loader_threads = r.get_or<int>("loader_threads", d.loader_threads);
  d.prefetch_batches = r.get_or<int>("prefetch_batches", d.prefetch_batches);
  d.augment = r.get_or<bool>("augment", d.augment);
  d.crop_range_bins = r.get_or<int>("crop_range_bins", d.crop_range_bins);
  d.crop_doppler_bins = r.get_or<int>("crop_doppler_bins", d.crop_doppler_bins);
  d.crops_per_frame = r.get_or<int>("crops_per_frame", d.crops_per_frame);
  d.crop_signal_fraction = r.get_or<double>("crop_signal_fraction", d.crop_signal_fraction);
  d.crop_signal_threshold_db = r.get_or<double>("crop_signal_threshold_db", d.crop_signal_threshold_db);
  if (d.crop_range_bins < 0 || d.crop_range_bins > 65536) r.fail("crop_range_bins", "must be in 0..65536 (0 = whole axis)");
  if (d.crop_doppler_bins < 0 || d.crop_doppler_bins > 65536)
    r.fail("crop_doppler_bins", "must be in 0..65536 (0 = whole axis)");
  if (d.crops_per_frame < 1 || d.crops_per_frame > 1024) r.fail("crops_per_frame", "must be in 1..1024");
  if (!(d.crop_signal_fraction >= 0 && d.crop_signal_fraction <= 1))
    r.fail("crop_signal_fraction", "must be in [0, 1]");
  if (!std::isfinite(d.crop_signal_threshold_db)) r.fail("crop_signal_threshold_db", "must be finite");
  if (d.max_train_frames < 0) r.fail("max_train_frames", "must be >= 0 (0 = all)");
  if (d.max_val_frames < 0) r.fail("max_val_frames", "must be >= 0 (0 = all)");
  if (d.loader_threads < 1 || d.loader_threads > 256) r.fail("loader_threads", "must be in 1..256");
  if (d.prefetch_batches < 1 || d.prefetch_batches > 64) r.fail("prefetch_batches", "must be in 1..64");
  r.finish();
}

void read_curriculum(ObjectReader r, CurriculumConfig& c) {
  c.epochs = r.get_or<int>("epochs", c.epochs);
  c.max_clusters = r.get_or<int>("max_clusters", c.max_clusters);
  c.max_waves = r.get_or<int>("max_waves", c.max_waves);
  c.snr_db_min = r.get_or<double>("snr_db_min", c.snr_db_min);
  c.snr_db_max = r.get_or<double>("snr_db_max", c.snr_db_max);
  c.weaker_db_max = r.get_or<double>("weaker_db_max", c.weaker_db_max);
  c.max_azimuth_deg = r.get_or<double>("max_azimuth_deg", c.max_azimuth_deg);
  c.device_errors = r.get_or<bool>("device_errors", c.device_errors);
  c.device_from = r.get_or<std::string>("device_from", c.device_from);
  c.pair_fraction = r.get_or<double>("pair_fraction", c.pair_fraction);
  c.pair_min_separation_deg = r.get_or<double>("pair_min_separation_deg", c.pair_min_separation_deg);
  c.pair_max_separation_deg = r.get_or<double>("pair_max_separation_deg", c.pair_max_separation_deg);
  c.pair_weaker_db_max = r.get_or<double>("pair_weaker_db_max", c.pair_weaker_db_max);
  c.mix_fraction = r.get_or<double>("mix_fraction", c.mix_fraction);
  c.crop_sized_frames = r.get_or<bool>("crop_sized_frames", c.crop_sized_frames);
  c.restart_lr = r.get_or<bool>("restart_lr", c.restart_lr);
  c.region_range_bins = r.get_or<int>("region_range_bins", c.region_range_bins);
  c.region_doppler_bins = r.get_or<int>("region_doppler_bins", c.region_doppler_bins);
  if (c.epochs < 0) r.fail("epochs", "must be >= 0 (0 = no curriculum)");
  if (c.max_clusters < 1 || c.max_clusters > 64) r.fail("max_clusters", "must be in 1..64");
  if (c.max_waves < 1 || c.max_waves > 16) r.fail("max_waves", "must be in 1..16");
  if (!(c.snr_db_min >= -30 && c.snr_db_min <= 120)) r.fail("snr_db_min", "must be in [-30, 120] dB");
  if (!(c.snr_db_max >= c.snr_db_min && c.snr_db_max <= 120)) r.fail("snr_db_max", "must be in [snr_db_min, 120] dB");
  if (!(c.weaker_db_max >= 0 && c.weaker_db_max <= 100)) r.fail("weaker_db_max", "must be in [0, 100] dB");
  if (!(c.max_azimuth_deg >= 0 && c.max_azimuth_deg < 90)) r.fail("max_azimuth_deg", "must be in [0, 90) deg (0 = half the FOV)");
  if (!(c.pair_fraction >= 0 && c.pair_fraction <= 1)) r.fail("pair_fraction", "must be in [0, 1]");
  if (!(c.pair_min_separation_deg > 0 && c.pair_min_separation_deg < 90))
    r.fail("pair_min_separation_deg", "must be in (0, 90) deg");
  if (!(c.pair_max_separation_deg >= c.pair_min_separation_deg && c.pair_max_separation_deg < 90))
    r.fail("pair_max_separation_deg", "must be in [pair_min_separation_deg, 90) deg");
  if (!(c.pair_weaker_db_max >= 0 && c.pair_weaker_db_max <= 100)) r.fail("pair_weaker_db_max", "must be in [0, 100] dB");
  if (!(c.mix_fraction >= 0 && c.mix_fraction <= 1)) r.fail("mix_fraction", "must be in [0, 1]");
  if (c.region_range_bins < 0) r.fail("region_range_bins", "must be >= 0 (0 = the whole map)");
  if (c.region_doppler_bins < 0) r.fail("region_doppler_bins", "must be >= 0 (0 = the whole map)");
  if (!c.device_from.empty() && !c.device_errors) r.fail("device_from", "needs device_errors true");
  r.finish();
}

}  // namespace

void TrainConfig::validate() const {
  // Round trip through the strict reader so programmatic configs obey the same rules as files.
  train_config_from_json(train_config_to_json(*this), "training config");
}

TrainConfig train_config_from_json(const std::string& text, const std::string& source) {
  json doc = detail::parse_json(text, source);
  ObjectReader top(doc, source, "");
  TrainConfig c;
  if (top.has("seed")) {
    const long long s = top.get<long long>("seed");
    if (s < 0) top.fail("seed", "must be >= 0");
    c.seed = static_cast<std::uint64_t>(s);
  }
  c.epochs = top.get_or<int>("epochs", c.epochs);
  c.batch_size = top.get_or<int>("batch_size", c.batch_size);
  c.threads = top.get_or<int>("threads", c.threads);
  c.freeze_encoder = top.get_or<bool>("freeze_encoder", c.freeze_encoder);
  c.log_every_steps = top.get_or<int>("log_every_steps", c.log_every_steps);
  if (c.epochs < 1) top.fail("epochs", "must be at least 1");
  if (c.batch_size < 1) top.fail("batch_size", "must be at least 1");
  if (c.threads < 0) top.fail("threads", "must be >= 0 (0 = all cores)");
  if (c.log_every_steps < 1) top.fail("log_every_steps", "must be at least 1");
  if (top.has("task")) read_task(top.child("task"), c.task);
  if (top.has("model")) read_model(top.child("model"), c.model);
  if (top.has("loss")) read_loss(top.child("loss"), c.loss);
  if (top.has("optimizer")) read_optimizer(top.child("optimizer"), c.optimizer);
  if (top.has("data")) read_data(top.child("data"), c.data);
  if (top.has("curriculum")) read_curriculum(top.child("curriculum"), c.curriculum);
  if (c.data.calibrate && c.curriculum.on() && !c.curriculum.device_errors)
    top.fail("curriculum.device_errors", "must be true with data.calibrate: the analytic frames carry the errors the calibration removes");
  if (c.curriculum.crop_sized_frames && (c.data.crop_range_bins <= 0 || c.data.crop_doppler_bins <= 0))
    top.fail("curriculum.crop_sized_frames", "needs crops (data.crop_range_bins and data.crop_doppler_bins > 0)");
  if (c.curriculum.epochs > c.epochs)
    top.fail("curriculum.epochs", "must not exceed epochs (" + std::to_string(c.epochs) + ")");
  top.finish();
  return c;
}

TrainConfig load_train_config(const std::string& path) {
  if (!file_exists(path)) throw Error(path + ": training config not found");
  return train_config_from_json(read_text_file(path), path);
}

std::string train_config_to_json(const TrainConfig& c) {
  json j;
  j["seed"] = c.seed;
  j["epochs"] = c.epochs;
  j["batch_size"] = c.batch_size;
  j["threads"] = c.threads;
  j["freeze_encoder"] = c.freeze_encoder;
  j["log_every_steps"] = c.log_every_steps;
  json t = {{"name", task_name(c.task.kind)}, {"input_count", c.task.input_count},
            {"sparse_step", c.task.sparse_step}, {"max_missing", c.task.max_missing}};
  if (c.task.kind == TaskKind::Explicit) {
    t["input_channels"] = c.task.input_channels;
    t["label_channels"] = c.task.label_channels;
  }
  j["task"] = t;
  j["model"] = {{"arch", model_arch_name(c.model.arch)}, {"equivariant", c.model.equivariant},
                {"width", c.model.width}, {"max_width", c.model.max_width}, {"depth", c.model.depth},
                {"embed_dim", c.model.embed_dim}, {"heads", c.model.heads}, {"leaky_slope", c.model.leaky_slope},
                {"local_kernel", c.model.local_kernel}, {"local_width", c.model.local_width},
                {"local_layers", c.model.local_layers}, {"channels_last", c.model.channels_last},
                {"bf16", c.model.bf16}};
  j["loss"] = {{"rd_rec", c.loss.rd_rec}, {"rd_energy", c.loss.rd_energy}, {"rd_tv", c.loss.rd_tv},
               {"bf_rec", c.loss.bf_rec}, {"bf_energy", c.loss.bf_energy}, {"bf_tv", c.loss.bf_tv},
               {"energy_beta", c.loss.energy_beta}, {"energy", energy_reading_name(c.loss.energy)},
               {"beam_nfft", c.loss.beam_nfft}};
  j["optimizer"] = {{"lr_start", c.optimizer.lr_start}, {"lr_end", c.optimizer.lr_end},
                    {"beta1", c.optimizer.beta1}, {"beta2", c.optimizer.beta2}, {"eps", c.optimizer.eps},
                    {"weight_decay", c.optimizer.weight_decay}};
  json d = {{"range_window", c.data.range_window},
            {"doppler_window", c.data.doppler_window},
            {"remove_dc", c.data.remove_dc},
            {"remove_static_clutter", c.data.remove_static_clutter},
            {"compensate_tdm", c.data.compensate_tdm},
            {"disambiguate_tdm", c.data.disambiguate_tdm},
            {"normalization", normalization_name(c.data.normalization)},
            {"max_train_frames", c.data.max_train_frames},
            {"max_val_frames", c.data.max_val_frames},
            {"loader_threads", c.data.loader_threads},
            {"prefetch_batches", c.data.prefetch_batches},
            {"augment", c.data.augment},
            {"crop_range_bins", c.data.crop_range_bins},
            {"crop_doppler_bins", c.data.crop_doppler_bins},
            {"crops_per_frame", c.data.crops_per_frame},
            {"crop_signal_fraction", c.data.crop_signal_fraction},
            {"crop_signal_threshold_db", c.data.crop_signal_threshold_db}};
  if (c.data.normalization == NormalizationMode::Fixed) d["normalization_scale"] = c.data.normalization_scale;
  // Written only when on, so configs and checkpoints of uncalibrated runs stay as they were.
  if (c.data.calibrate) {
    d["calibrate"] = true;
    if (!c.data.calibration_from.empty()) d["calibration_from"] = c.data.calibration_from;
  }
  j["data"] = d;
  // Written only when on, so configs and checkpoints of runs without one stay as they were.
  if (c.curriculum.on()) {
    const CurriculumConfig& k = c.curriculum;
    j["curriculum"] = {{"epochs", k.epochs}, {"max_clusters", k.max_clusters}, {"max_waves", k.max_waves},
                       {"snr_db_min", k.snr_db_min}, {"snr_db_max", k.snr_db_max},
                       {"weaker_db_max", k.weaker_db_max}, {"max_azimuth_deg", k.max_azimuth_deg},
                       {"device_errors", k.device_errors}};
    // Written only when used, so that configs of curriculum runs made before these keys keep their text.
    if (k.pair_fraction > 0) {
      j["curriculum"]["pair_fraction"] = k.pair_fraction;
      j["curriculum"]["pair_min_separation_deg"] = k.pair_min_separation_deg;
      j["curriculum"]["pair_max_separation_deg"] = k.pair_max_separation_deg;
      j["curriculum"]["pair_weaker_db_max"] = k.pair_weaker_db_max;
    }
    if (k.mix_fraction > 0) j["curriculum"]["mix_fraction"] = k.mix_fraction;
    if (k.crop_sized_frames) j["curriculum"]["crop_sized_frames"] = true;
    if (k.restart_lr) j["curriculum"]["restart_lr"] = true;
    if (k.region_range_bins > 0) j["curriculum"]["region_range_bins"] = k.region_range_bins;
    if (k.region_doppler_bins > 0) j["curriculum"]["region_doppler_bins"] = k.region_doppler_bins;
    if (!k.device_from.empty()) j["curriculum"]["device_from"] = k.device_from;
  }
  return j.dump(2) + "\n";
}

}  // namespace r2s2::train
