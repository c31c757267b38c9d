// Checkpoints (checkpoint.h): tensors plus strictly parsed metadata, written atomically, so a
// crash never leaves a torn file and a resumed run restarts exactly.
#include "checkpoint_io.h"
#include "model.h"

#include <torch/csrc/jit/serialization/pickle.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "r2s2/core/detail/json_strict.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"

namespace r2s2::train::detail {

using json = nlohmann::json;
using r2s2::detail::ObjectReader;
using r2s2::detail::parse_json;

namespace {

// Version 2 added "checksum"; version 1 files are read only by upgrade_checkpoint.
constexpr int kCheckpointVersion = 2;
constexpr int kStepColumns = 8;  // total, six terms, learning rate

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string meta_to_json(const CheckpointInfo& info) {
  json j;
  j["radar"] = json::parse(radar_config_to_json(info.radar));
  j["ula_channels"] = info.ula_channels;
  j["normalization"] = {{"mode", info.normalization.mode == NormalizationMode::Fixed ? "fixed" : "input_rms"},
                        {"scale", info.normalization.scale}};
  // Only when calibrated, so uncalibrated checkpoints stay as they were.
  if (!info.calibration.ideal())
    j["calibration"] = {{"channel_gains_db", info.calibration.channel_gains_db},
                        {"channel_phases_deg", info.calibration.channel_phases_deg},
                        {"source", info.calibration.source}};
  j["epoch"] = info.epoch;
  j["global_step"] = info.global_step;
  j["best_val_loss"] = number_or_null(info.best_val_loss);
  j["best_epoch"] = info.best_epoch;
  j["parameters"] = info.parameters;
  j["partition"] = info.partition.describe();
  json epochs = json::array();
  for (const auto& e : info.epochs) {
    json terms = json::array();
    for (double t : e.val_terms) terms.push_back(number_or_null(t));
    epochs.push_back({{"epoch", e.epoch}, {"train_loss", number_or_null(e.train_loss)},
                      {"val_loss", number_or_null(e.val_loss)}, {"lr", e.lr}, {"seconds", e.seconds},
                      {"val_terms", terms}, {"best", e.best}});
  }
  j["epochs"] = epochs;
  return j.dump();
}

// A figure number_or_null wrote: null reads back as NaN.
double number_from(const ObjectReader& r, const std::string& key, const json& v) {
  if (v.is_null()) return std::numeric_limits<double>::quiet_NaN();
  if (!v.is_number()) r.fail(key, "must be a number or null");
  return v.get<double>();
}
double number_from(ObjectReader& r, const std::string& key) { return number_from(r, key, r.raw(key)); }

const json& array_from(ObjectReader& r, const std::string& key) {
  const json& v = r.raw(key);
  if (!v.is_array()) r.fail(key, "must be an array");
  return v;
}

// As strict as every other r2s2 file: a missing key, a wrong type or an unknown key is an error naming the
// checkpoint and the key.
void meta_from_json(const std::string& text, const std::string& path, CheckpointInfo& info) {
  const std::string source = path + " (meta)";
  const json doc = parse_json(text, source);
  ObjectReader r(doc, source, "");
  info.radar = radar_config_from_json(r.raw("radar").dump(), path + " (radar)");
  info.ula_channels = r.get<int>("ula_channels");
  // The partition is rebuilt from it: a value the radar cannot have would size it without bound.
  const std::size_t ula = info.radar.azimuth_ula().channels.size();
  if (info.ula_channels < 2 || static_cast<std::size_t>(info.ula_channels) != ula)
    r.fail("ula_channels", "is " + std::to_string(info.ula_channels) + ", but the checkpoint's radar '" + info.radar.name +
                               "' has a " + std::to_string(ula) + "-element azimuth ULA");
  ObjectReader norm = r.child("normalization");
  const std::string mode = norm.get<std::string>("mode");
  if (mode != "fixed" && mode != "input_rms") norm.fail("mode", "must be fixed or input_rms, not '" + mode + "'");
  info.normalization.mode = mode == "fixed" ? NormalizationMode::Fixed : NormalizationMode::InputRms;
  info.normalization.scale = norm.get<double>("scale");
  norm.finish();
  info.calibration = DeviceErrors{};
  if (r.has("calibration")) {
    ObjectReader cal = r.child("calibration");
    const std::size_t channels = static_cast<std::size_t>(info.radar.num_virtual_channels());
    for (const char* key : {"channel_gains_db", "channel_phases_deg"}) {
      std::vector<double>& out = std::string(key) == "channel_gains_db" ? info.calibration.channel_gains_db
                                                                          : info.calibration.channel_phases_deg;
      for (const auto& v : array_from(cal, key)) {
        if (!v.is_number() || !std::isfinite(v.get<double>())) cal.fail(key, "must hold finite numbers");
        out.push_back(v.get<double>());
      }
      if (!out.empty() && out.size() != channels)
        cal.fail(key, "has " + std::to_string(out.size()) + " values, but the checkpoint's radar has " +
                          std::to_string(channels) + " virtual channels");
    }
    info.calibration.source = cal.get<std::string>("source");
    cal.finish();
  }
  info.epoch = r.get<int>("epoch");
  info.global_step = r.get<std::int64_t>("global_step");
  info.best_val_loss = number_from(r, "best_val_loss");
  info.best_epoch = r.get<int>("best_epoch");
  info.parameters = r.get<std::int64_t>("parameters");
  (void)r.get<std::string>("partition");  // for readers of the file; the partition is rebuilt from the config
  const json& epochs = array_from(r, "epochs");
  info.epochs.clear();
  for (std::size_t i = 0; i < epochs.size(); ++i) {
    ObjectReader e(epochs[i], source, "epochs[" + std::to_string(i) + "]");
    EpochRecord rec;
    rec.epoch = e.get<int>("epoch");
    rec.train_loss = number_from(e, "train_loss");
    rec.val_loss = number_from(e, "val_loss");
    rec.lr = e.get<double>("lr");
    rec.seconds = e.get<double>("seconds");
    for (const auto& t : array_from(e, "val_terms")) rec.val_terms.push_back(number_from(e, "val_terms", t));
    rec.best = e.get<bool>("best");
    e.finish();
    info.epochs.push_back(rec);
  }
  r.finish();
}

c10::Dict<std::string, at::Tensor> to_dict(const std::map<std::string, torch::Tensor>& m) {
  c10::Dict<std::string, at::Tensor> d;
  for (const auto& [k, v] : m) d.insert(k, v.detach().contiguous());
  return d;
}

std::map<std::string, torch::Tensor> from_dict(const c10::IValue& v, const std::string& source, const char* key) {
  if (!v.isGenericDict()) throw Error(source + ": checkpoint entry '" + key + "' is not a dict of tensors");
  std::map<std::string, torch::Tensor> out;
  for (const auto& item : v.toGenericDict()) {
    if (!item.key().isString() || !item.value().isTensor())
      throw Error(source + ": checkpoint entry '" + key + "' holds something other than named tensors");
    out[item.key().toStringRef()] = item.value().toTensor();
  }
  return out;
}

// FNV-1a 64 over everything a checkpoint holds besides itself: config and meta text, then every tensor by
// name (dtype, shape, bytes), adam_step and step_losses. Catches flipped or truncated tensor bytes that
// the pickle reader accepts.
class Fnv1a64 {
 public:
  void add(const void* data, std::size_t n) {
    const auto* p = static_cast<const std::uint8_t*>(data);
    for (std::size_t i = 0; i < n; ++i) h_ = (h_ ^ p[i]) * 1099511628211ULL;
  }
  void add(const std::string& s) {
    add_int(static_cast<std::int64_t>(s.size()));
    add(s.data(), s.size());
  }
  void add_int(std::int64_t v) { add(&v, sizeof v); }
  void add(const torch::Tensor& t) {
    const torch::Tensor c = t.detach().to(torch::kCPU).contiguous();
    add_int(static_cast<std::int64_t>(c.scalar_type()));
    add_int(c.dim());
    for (std::int64_t d : c.sizes()) add_int(d);
    add(c.data_ptr(), static_cast<std::size_t>(c.numel()) * c.element_size());
  }
  void add(const std::map<std::string, torch::Tensor>& tensors) {
    add_int(static_cast<std::int64_t>(tensors.size()));
    for (const auto& [name, t] : tensors) {
      add(name);
      add(t);
    }
  }
  std::string hex() const {
    char buf[32];
    std::snprintf(buf, sizeof buf, "fnv1a64:%016llx", static_cast<unsigned long long>(h_));
    return buf;
  }

 private:
  std::uint64_t h_ = 1469598103934665603ULL;
};

std::string content_checksum(const std::string& config, const std::string& meta, const CheckpointData& d,
                             const torch::Tensor& step_losses) {
  Fnv1a64 h;
  h.add(config);
  h.add(meta);
  h.add(d.model);
  h.add(d.optimizer);
  h.add_int(d.adam_step);
  h.add(step_losses);
  return h.hex();
}

void write_bytes(const std::string& path, const std::vector<char>& bytes) {
  write_file_atomic(path, bytes.data(), bytes.size());
}

}  // namespace

std::vector<char> pickle_tensor_dict(const std::map<std::string, torch::Tensor>& tensors) {
  return torch::jit::pickle_save(c10::IValue(to_dict(tensors)));
}

void save_checkpoint(const std::string& path, const CheckpointData& data) {
  c10::impl::GenericDict top(c10::StringType::get(), c10::AnyType::get());
  const std::string config = train_config_to_json(data.info.config), meta = meta_to_json(data.info);
  top.insert("format", std::string("r2s2-checkpoint"));
  top.insert("version", kCheckpointVersion);
  top.insert("config", config);
  top.insert("meta", meta);
  top.insert("model", to_dict(data.model));
  top.insert("optimizer", to_dict(data.optimizer));
  top.insert("adam_step", data.adam_step);
  const auto& steps = data.info.step_losses;
  auto t = torch::zeros({static_cast<std::int64_t>(steps.size()), kStepColumns}, torch::kFloat64);
  auto acc = t.accessor<double, 2>();
  for (std::size_t i = 0; i < steps.size(); ++i)
    for (int c = 0; c < kStepColumns && c < static_cast<int>(steps[i].size()); ++c)
      acc[static_cast<std::int64_t>(i)][c] = steps[i][c];
  top.insert("step_losses", t);
  top.insert("checksum", content_checksum(config, meta, data, t));
  write_bytes(path, torch::jit::pickle_save(c10::IValue(top)));
}

CheckpointData load_checkpoint(const std::string& path, bool with_tensors, bool accept_version_1) {
  if (!file_exists(path)) throw Error(path + ": checkpoint not found");
  const std::vector<std::uint8_t> raw = read_binary_file(path);
  c10::IValue v;
  try {
    v = torch::jit::pickle_load(std::vector<char>(raw.begin(), raw.end()));
  } catch (const std::exception& e) {
    throw Error(path + ": not a readable checkpoint (" + std::string(e.what()).substr(0, 200) + ")");
  }
  if (!v.isGenericDict()) throw Error(path + ": not an r2s2 checkpoint (top level is not a dict)");
  auto top = v.toGenericDict();
  auto get = [&](const char* key) -> c10::IValue {
    if (!top.contains(key)) throw Error(path + ": checkpoint lacks '" + key + "' (not an r2s2 checkpoint?)");
    return top.at(key);
  };
  if (!get("format").isString() || get("format").toStringRef() != "r2s2-checkpoint")
    throw Error(path + ": not an r2s2 checkpoint (exported weights cannot be resumed or evaluated)");
  auto typed = [&](const char* key, bool ok, const char* what) {
    if (!ok) throw Error(path + ": checkpoint entry '" + key + "' is not " + what);
    return top.at(key);
  };
  const std::int64_t version = typed("version", get("version").isInt(), "an integer").toInt();
  if (version == 1 && !accept_version_1)
    throw Error(path + ": checkpoint version 1 carries no checksum, and this build reads version " +
                std::to_string(kCheckpointVersion) + "; convert a file you trust with `r2s2 upgrade-checkpoint --model " +
                path + " --out NEW.pt`");
  if (version != kCheckpointVersion && version != 1)
    throw Error(path + ": checkpoint version " + std::to_string(version) + ", this build reads " +
                std::to_string(kCheckpointVersion));
  CheckpointData d;
  const std::string config = typed("config", get("config").isString(), "a string").toStringRef();
  const std::string meta = typed("meta", get("meta").isString(), "a string").toStringRef();
  d.info.config = train_config_from_json(config, path + " (config)");
  meta_from_json(meta, path, d.info);
  d.info.partition = make_partition(d.info.config.task, d.info.ula_channels);
  d.adam_step = typed("adam_step", get("adam_step").isInt(), "an integer").toInt();
  auto steps = typed("step_losses", get("step_losses").isTensor(), "a tensor").toTensor();
  if (steps.dim() != 2 || steps.size(1) != kStepColumns || steps.scalar_type() != torch::kFloat64)
    throw Error(path + ": malformed step_losses");
  d.model = from_dict(get("model"), path, "model");
  d.optimizer = from_dict(get("optimizer"), path, "optimizer");
  if (version == kCheckpointVersion) {
    const std::string stored = typed("checksum", get("checksum").isString(), "a string").toStringRef();
    const std::string actual = content_checksum(config, meta, d, steps);
    if (stored != actual)
      throw Error(path + ": checksum mismatch (stored " + stored + ", contents hash to " + actual +
                  "): the file is corrupted; retrain, or restore it from its source");
  }
  if (!with_tensors) {
    d.model.clear();
    d.optimizer.clear();
  }
  auto acc = steps.accessor<double, 2>();
  d.info.step_losses.assign(static_cast<std::size_t>(steps.size(0)), std::vector<double>(kStepColumns));
  for (std::int64_t i = 0; i < steps.size(0); ++i)
    for (int c = 0; c < kStepColumns; ++c) d.info.step_losses[static_cast<std::size_t>(i)][c] = acc[i][c];
  return d;
}

std::map<std::string, torch::Tensor> module_state(torch::nn::Module& module) {
  std::map<std::string, torch::Tensor> out;
  for (const auto& p : module.named_parameters()) out[p.key()] = p.value().detach().clone();
  for (const auto& b : module.named_buffers()) out[b.key()] = b.value().detach().clone();
  return out;
}

void load_module_state(torch::nn::Module& module, const std::map<std::string, torch::Tensor>& state,
                       const std::string& source) {
  torch::NoGradGuard no_grad;
  std::size_t used = 0;
  auto load = [&](const std::string& name, torch::Tensor& target) {
    auto it = state.find(name);
    if (it == state.end()) throw Error(source + ": weights lack '" + name + "' (different model architecture?)");
    if (it->second.sizes() != target.sizes())
      throw Error(source + ": weight '" + name + "' has shape " + c10::str(it->second.sizes()) + ", the model needs " +
                  c10::str(target.sizes()) + " (different width, depth or channel count?)");
    target.copy_(it->second);
    ++used;
  };
  for (auto& p : module.named_parameters()) load(p.key(), p.value());
  for (auto& b : module.named_buffers()) load(b.key(), b.value());
  if (used != state.size()) throw Error(source + ": weights hold tensors the model does not have");
}

}  // namespace r2s2::train::detail

namespace r2s2::train {

CheckpointInfo read_checkpoint_info(const std::string& path) { return detail::load_checkpoint(path, false).info; }

void export_weights(const std::string& checkpoint_path, const std::string& out_path) {
  auto d = detail::load_checkpoint(checkpoint_path, true);
  auto bytes = detail::pickle_tensor_dict(d.model);
  write_file_atomic(out_path, bytes.data(), bytes.size());
}

void upgrade_checkpoint(const std::string& checkpoint_path, const std::string& out_path) {
  detail::save_checkpoint(out_path, detail::load_checkpoint(checkpoint_path, true, true));
}

void export_model(const std::string& checkpoint_path, const std::string& out_path) {
  auto d = detail::load_checkpoint(checkpoint_path, true);
  d.optimizer.clear();
  d.adam_step = 0;
  detail::save_checkpoint(out_path, d);
}

void write_untrained_checkpoint(const std::string& checkpoint_path, const std::string& out_path, std::uint64_t seed) {
  auto d = detail::load_checkpoint(checkpoint_path, true);
  torch::manual_seed(seed);
  detail::R2S2Net net(detail::model_spec(d.info.config, d.info.partition));
  d.model = detail::module_state(*net);
  d.optimizer.clear();
  d.adam_step = 0;
  d.info.epochs.clear();
  d.info.step_losses.clear();
  d.info.epoch = 0;
  d.info.global_step = 0;
  d.info.best_epoch = 0;
  d.info.best_val_loss = std::numeric_limits<double>::quiet_NaN();
  detail::save_checkpoint(out_path, d);
}

}  // namespace r2s2::train
