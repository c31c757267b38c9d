#pragma once
// Adam (Kingma & Ba) with the update PyTorch's torch.optim.Adam makes, written out so its state is plain
// named tensors that checkpoints store and restore exactly (internal: LibTorch types).
#include <torch/torch.h>

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "r2s2/train/config.h"

namespace r2s2::train::detail {

class Adam {
 public:
  Adam(std::vector<std::pair<std::string, torch::Tensor>> params, const OptimizerConfig& config);
  // One update with learning rate lr from the parameters' current .grad() (missing gradients count as 0).
  void step(double lr);
  std::int64_t steps() const { return steps_; }

  // State as named tensors: "<param>.exp_avg", "<param>.exp_avg_sq".
  std::map<std::string, torch::Tensor> state() const;
  void load_state(const std::map<std::string, torch::Tensor>& state, std::int64_t steps);

 private:
  std::vector<std::pair<std::string, torch::Tensor>> params_;
  std::vector<torch::Tensor> exp_avg_, exp_avg_sq_;
  OptimizerConfig config_;
  std::int64_t steps_ = 0;
};

// Cosine decay from lr_start at step 0 to lr_end at step total_steps - 1.
double cosine_lr(const OptimizerConfig& config, std::int64_t step, std::int64_t total_steps);

}  // namespace r2s2::train::detail
