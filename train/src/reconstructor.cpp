// Inference on a checkpoint (reconstructor.h): the same processing and normalisation as training.
#include "r2s2/train/reconstructor.h"

#include <algorithm>
#include <cmath>

#include "checkpoint_io.h"
#include "loss.h"
#include "model.h"
#include "r2s2/core/beamform.h"
#include "r2s2/core/error.h"
#include "r2s2/core/range_doppler.h"
#include "r2s2/train/data.h"
#include "torch_util.h"

namespace r2s2::train {

using namespace detail;

std::string ula_layout_difference(const RadarConfig& model_radar, const RadarConfig& radar) {
  const UniformLine a = model_radar.azimuth_ula(), b = radar.azimuth_ula();
  if (a.channels.size() != b.channels.size())
    return "its azimuth ULA has " + std::to_string(b.channels.size()) + " channels, the model's " +
           std::to_string(a.channels.size());
  // 1e-3 of an element spacing: far below any real layout change, far above JSON rounding.
  constexpr double kSpacingTolerance = 1e-3;
  const double sa = a.spacing_m / model_radar.wavelength_m(), sb = b.spacing_m / radar.wavelength_m();
  if (std::abs(sa - sb) > kSpacingTolerance * sa)
    return "its ULA spacing is " + std::to_string(sb) + " wavelengths, the model's " + std::to_string(sa);
  const std::vector<VirtualChannel> va = model_radar.virtual_array(), vb = radar.virtual_array();
  for (std::size_t i = 0; i < a.channels.size(); ++i) {
    const int ta = va[static_cast<std::size_t>(a.channels[i])].tdm_slot, tb = vb[static_cast<std::size_t>(b.channels[i])].tdm_slot;
    if (ta != tb)
      return "ULA position " + std::to_string(i) + " is fired in TDM slot " + std::to_string(tb) + ", in the model's " +
             std::to_string(ta);
  }
  if (model_radar.num_tx_in_order() != radar.num_tx_in_order())
    return "it fires " + std::to_string(radar.num_tx_in_order()) + " TDM transmitters, the model's " +
           std::to_string(model_radar.num_tx_in_order());
  return {};
}

struct Reconstructor::Impl {
  std::string path;
  CheckpointInfo info;
  R2S2Net net{nullptr};
  std::unique_ptr<RangeDopplerProcessor> processor;
  UniformLine ula;
  torch::Tensor input_index, in_array;
};

Reconstructor::Reconstructor(const std::string& path, int threads) : impl_(std::make_unique<Impl>()) {
  configure_threads(threads);
  CheckpointData d = load_checkpoint(path);
  impl_->path = path;
  impl_->info = d.info;
  impl_->net = R2S2Net(model_spec(d.info.config, d.info.partition));
  load_module_state(*impl_->net, d.model, path);
  impl_->net->eval();
  impl_->processor = std::make_unique<RangeDopplerProcessor>(
      d.info.radar, range_doppler_options(d.info.config.data, d.info.calibration));
  impl_->ula = d.info.radar.azimuth_ula();
  impl_->input_index = index_tensor(d.info.partition.model_inputs);
  impl_->in_array = mask_tensor(d.info.partition.in_array);
}

Reconstructor::~Reconstructor() = default;

const CheckpointInfo& Reconstructor::info() const { return impl_->info; }
const Partition& Reconstructor::partition() const { return impl_->info.partition; }
const RadarConfig& Reconstructor::radar() const { return impl_->info.radar; }
int Reconstructor::ula_channels() const { return impl_->info.ula_channels; }

std::vector<bool> Reconstructor::default_known() const {
  const Partition& p = partition();
  std::vector<bool> known(p.ula_channels, false);
  for (int i : p.model_inputs) known[i] = true;
  return known;
}

RangeDopplerCube Reconstructor::ula_range_doppler(const AdcCube& adc) const {
  return extract_ula(impl_->processor->process(adc), impl_->info.radar);
}

void Reconstructor::check_radar(const RadarConfig& radar, const std::string& source) const {
  const std::string diff = ula_layout_difference(impl_->info.radar, radar);
  if (!diff.empty())
    throw Error(source + ": radar '" + radar.name + "' does not match the model " + impl_->path + " (trained on '" +
                impl_->info.radar.name + "'): " + diff);
}

RangeDopplerCube Reconstructor::ula_range_doppler(const AdcCube& adc, const RadarConfig& radar) const {
  check_radar(radar, "input");
  RangeDopplerProcessor p(radar, range_doppler_options(impl_->info.config.data, impl_->info.calibration));
  return extract_ula(p.process(adc), radar);
}

int Reconstructor::pooling_factor() const { return 1 << impl_->info.config.model.depth; }

ChannelCompleter Reconstructor::completer(int range_bins, int doppler_bins) const {
  ChannelCompleter c;
  c.complete = [this](std::vector<Array3<cfloat>>& cubes, const std::vector<bool>& known) {
    // Batches of 16 frames: one forward pass each, bounded memory.
    constexpr std::size_t kBatch = 16;
    for (std::size_t i = 0; i < cubes.size(); i += kBatch) {
      const std::size_t end = std::min(cubes.size(), i + kBatch);
      std::vector<RangeDopplerCube> chunk(cubes.begin() + static_cast<long>(i), cubes.begin() + static_cast<long>(end));
      std::vector<RangeDopplerCube> done = reconstruct(chunk, std::vector<std::vector<bool>>(chunk.size(), known));
      for (std::size_t j = 0; j < done.size(); ++j) cubes[i + j] = std::move(done[j]);
    }
  };
  // The U-Net's instance norms and channel attention average over the whole map, so no window is exactly
  // equivalent to the map; by default the study measures which window is close enough.
  c.auto_window = range_bins < 0 || doppler_bins < 0;
  c.range_bins = std::max(0, range_bins);
  c.doppler_bins = std::max(0, doppler_bins);
  c.size_multiple = pooling_factor();
  return c;
}

RangeDopplerCube Reconstructor::reconstruct(const RangeDopplerCube& ula_rd, const std::vector<bool>& known) const {
  return reconstruct(std::vector<RangeDopplerCube>{ula_rd}, std::vector<std::vector<bool>>{known}).front();
}

std::vector<RangeDopplerCube> Reconstructor::reconstruct(const std::vector<RangeDopplerCube>& cubes,
                                                         const std::vector<std::vector<bool>>& known) const {
  if (cubes.size() != known.size()) throw Error("reconstruct: one known mask per cube needed");
  if (cubes.empty()) return {};
  const Partition& p = partition();
  const int n = p.ula_channels;
  Batch b;
  b.size = static_cast<int>(cubes.size());
  b.channels = n;
  b.range_bins = static_cast<int>(cubes[0].dim(1));
  b.doppler_bins = static_cast<int>(cubes[0].dim(2));
  const std::size_t plane = static_cast<std::size_t>(b.range_bins) * b.doppler_bins;
  b.data.assign(static_cast<std::size_t>(b.size) * n * 2 * plane, 0.0f);
  b.known.assign(static_cast<std::size_t>(b.size) * n, 0.0f);
  b.scale.assign(b.size, 1.0);
  b.frames.assign(b.size, 0);
  for (int i = 0; i < b.size; ++i) {
    if (static_cast<int>(cubes[i].dim(0)) != n)
      throw Error("reconstruct: cube has " + std::to_string(cubes[i].dim(0)) + " channels, the model's ULA " +
                  std::to_string(n));
    if (static_cast<int>(known[i].size()) != n) throw Error("reconstruct: known mask size differs from the ULA");
    int count = 0;
    for (int c = 0; c < n; ++c) count += known[i][c] ? 1 : 0;
    if (count == 0) throw Error("reconstruct: no channel is known");
    if (p.kind != TaskKind::Missing)
      for (int c = 0; c < n; ++c)
        if (known[i][c] != (std::find(p.model_inputs.begin(), p.model_inputs.end(), c) != p.model_inputs.end()))
          throw Error("reconstruct: the model was trained for '" + p.describe() +
                      "'; the known channels must be exactly its inputs");
    fill_batch_slot(b, i, cubes[i], known[i], normalization_divisor(cubes[i], known[i], info().normalization), i);
  }
  c10::InferenceMode inference;  // no autograd bookkeeping at all
  auto data = batch_data(b), kn = batch_known(b);
  auto pred = impl_->net->forward(model_input(data, kn, impl_->input_index)).contiguous();
  auto acc = pred.accessor<float, 5>();
  std::vector<RangeDopplerCube> out;
  for (int i = 0; i < b.size; ++i) {
    RangeDopplerCube cube(n, b.range_bins, b.doppler_bins, cfloat(0, 0));
    const float s = static_cast<float>(b.scale[i]);
    for (int c = 0; c < n; ++c) {
      if (!p.in_array[c]) continue;
      if (known[i][c]) {
        std::copy(cubes[i].plane(c), cubes[i].plane(c) + plane, cube.plane(c));
        continue;
      }
      for (int r = 0; r < b.range_bins; ++r)
        for (int d = 0; d < b.doppler_bins; ++d) cube(c, r, d) = cfloat(acc[i][c][0][r][d] * s, acc[i][c][1][r][d] * s);
    }
    out.push_back(std::move(cube));
  }
  return out;
}

}  // namespace r2s2::train
