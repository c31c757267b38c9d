// Fuzz target: the strict readers of a checkpoint's metadata, through the public read_checkpoint_info: the
// "meta" JSON (radar, ULA size, normalisation, epochs) and the resolved training config ("config").
//
// Input: META_JSON, optionally followed by a NUL byte and CONFIG_JSON (default: the resolved default config).
// The target wraps them in a well-formed checkpoint (torch pickle, as save_checkpoint writes it, with the
// checksum checkpoint.h describes), so inputs reach r2s2's JSON readers rather than LibTorch's unpickler,
// which is third-party code. At start-up it checks that a valid checkpoint it writes is accepted, so a
// change of the checkpoint format shows as a harness failure instead of a target that rejects everything.
#include <torch/csrc/jit/serialization/pickle.h>
#include <torch/torch.h>

#include <cstdint>
#include <cstdio>
#include <string>

#include "fuzz_common.h"
#include "r2s2/core/radar_config.h"
#include "r2s2/train/checkpoint.h"
#include "r2s2/train/config.h"

namespace {

// The "checksum" of checkpoint.h: FNV-1a 64 over config, meta (each length-prefixed), the model and optimizer
// tensor dicts (both empty here: a count of 0), adam_step and the step_losses tensor (dtype, rank, shape,
// bytes), every integer as 8 native bytes.
class Fnv1a64 {
 public:
  void bytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const std::uint8_t*>(data);
    for (std::size_t i = 0; i < n; ++i) h_ = (h_ ^ p[i]) * 1099511628211ULL;
  }
  void integer(std::int64_t v) { bytes(&v, sizeof v); }
  void text(const std::string& s) {
    integer(static_cast<std::int64_t>(s.size()));
    bytes(s.data(), s.size());
  }
  void tensor(const torch::Tensor& t) {
    integer(static_cast<std::int64_t>(t.scalar_type()));
    integer(t.dim());
    for (std::int64_t d : t.sizes()) integer(d);
    bytes(t.data_ptr(), static_cast<std::size_t>(t.numel()) * t.element_size());
  }
  std::string hex() const {
    char buf[32];
    std::snprintf(buf, sizeof buf, "fnv1a64:%016llx", static_cast<unsigned long long>(h_));
    return buf;
  }

 private:
  std::uint64_t h_ = 1469598103934665603ULL;
};

std::vector<char> checkpoint_bytes(const std::string& meta, const std::string& config, int version) {
  const torch::Tensor steps = torch::zeros({2, 8}, torch::kFloat64);
  c10::impl::GenericDict top(c10::StringType::get(), c10::AnyType::get());
  top.insert("format", std::string("r2s2-checkpoint"));
  top.insert("version", version);
  top.insert("config", config);
  top.insert("meta", meta);
  top.insert("model", c10::Dict<std::string, at::Tensor>());
  top.insert("optimizer", c10::Dict<std::string, at::Tensor>());
  top.insert("adam_step", static_cast<std::int64_t>(0));
  top.insert("step_losses", steps);
  if (version >= 2) {
    Fnv1a64 h;
    h.text(config);
    h.text(meta);
    h.integer(0);  // model: no tensors
    h.integer(0);  // optimizer: no tensors
    h.integer(0);  // adam_step
    h.tensor(steps);
    top.insert("checksum", h.hex());
  }
  return torch::jit::pickle_save(c10::IValue(top));
}

// Metadata of a valid checkpoint: an 8-channel ULA (2 Tx x 4 Rx), which the default task (4 inputs) fits.
std::string valid_meta() {
  r2s2::RadarConfig radar;
  radar.name = "fuzz";
  const double half_wave = 0.5 * 3.9e-3;
  for (int rx = 0; rx < 4; ++rx) radar.array.rx_positions_m.push_back({rx * half_wave, 0, 0});
  for (int tx = 0; tx < 2; ++tx) {
    radar.array.tx_positions_m.push_back({tx * 4 * half_wave, 0, 0});
    radar.array.tdm_tx_order.push_back(tx);
  }
  return "{\"radar\": " + r2s2::radar_config_to_json(radar) +
         ", \"ula_channels\": 8, \"normalization\": {\"mode\": \"input_rms\", \"scale\": 1.0}, \"epoch\": 0,"
         " \"global_step\": 0, \"best_val_loss\": null, \"best_epoch\": 0, \"parameters\": 1, \"partition\": \"\","
         " \"epochs\": []}";
}

// The checkpoint version this build reads: 2 (with checksum) or, failing that, 1.
int probe_version(const std::string& config, const std::string& scratch) {
  std::string why;
  for (int version : {2, 1}) {
    const std::vector<char> bytes = checkpoint_bytes(valid_meta(), config, version);
    const std::string path =
        r2s2::fuzz::write_scratch(scratch, reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    try {
      (void)r2s2::train::read_checkpoint_info(path);
      return version;
    } catch (const r2s2::Error& e) {
      why += std::string(why.empty() ? "" : "; ") + "version " + std::to_string(version) + ": " + e.what();
    }
  }
  r2s2::fuzz::finding("harness out of date: a valid checkpoint written by fuzz_checkpoint_meta is refused (" + why +
                      "); update it to the format of train/include/r2s2/train/checkpoint.h");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string default_config = r2s2::train::train_config_to_json(r2s2::train::TrainConfig{});
  static const int version = probe_version(default_config, "probe.pt");
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::size_t nul = text.find('\0');
  const std::string meta = text.substr(0, nul);
  const std::string config = nul == std::string::npos ? default_config : text.substr(nul + 1);
  const std::vector<char> bytes = checkpoint_bytes(meta, config, version);
  const std::string path =
      r2s2::fuzz::write_scratch("checkpoint.pt", reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  return r2s2::fuzz::run_input([&] {
    const r2s2::train::CheckpointInfo info = r2s2::train::read_checkpoint_info(path);
    r2s2::fuzz::check(info.partition.ula_channels == info.ula_channels, "partition built for another ULA size");
    r2s2::fuzz::check(info.step_losses.size() == 2, "step_losses rows lost");
  });
}
