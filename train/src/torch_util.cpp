#include "torch_util.h"

#include <mutex>

#include "r2s2/core/parallel.h"

namespace r2s2::train::detail {

int configure_threads(int threads) {
  const int n = threads > 0 ? threads : default_thread_count();
  static std::once_flag interop_once;
  // Inter-op threads can be set once, before any inter-op work; later runs in the same process keep it.
  std::call_once(interop_once, [n] { at::set_num_interop_threads(n); });
  at::set_num_threads(n);
  return n;
}

torch::Tensor batch_data(Batch& b) {
  return torch::from_blob(b.data.data(), {b.size, b.channels, 2, b.range_bins, b.doppler_bins}, torch::kFloat32);
}

torch::Tensor batch_known(Batch& b) { return torch::from_blob(b.known.data(), {b.size, b.channels}, torch::kFloat32); }

torch::Tensor model_input(const torch::Tensor& data, const torch::Tensor& known, const torch::Tensor& input_index) {
  auto k = known.index_select(1, input_index).unsqueeze(2).unsqueeze(3).unsqueeze(4);
  return data.index_select(1, input_index) * k;
}

torch::Tensor index_tensor(const std::vector<int>& positions) {
  std::vector<std::int64_t> v(positions.begin(), positions.end());
  return torch::tensor(v, torch::kLong);
}

torch::Tensor mask_tensor(const std::vector<bool>& mask) {
  std::vector<float> v;
  for (bool b : mask) v.push_back(b ? 1.0f : 0.0f);
  return torch::tensor(v, torch::kFloat32);
}

}  // namespace r2s2::train::detail
