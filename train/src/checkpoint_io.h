#pragma once
// Checkpoint reading and writing with tensors (internal: LibTorch types).
#include <torch/torch.h>

#include <map>
#include <string>

#include "r2s2/train/checkpoint.h"

namespace r2s2::train::detail {

struct CheckpointData {
  CheckpointInfo info;
  std::map<std::string, torch::Tensor> model;
  std::map<std::string, torch::Tensor> optimizer;
  std::int64_t adam_step = 0;
};

void save_checkpoint(const std::string& path, const CheckpointData& data);
// Verifies the checksum (version 2). accept_version_1 reads an older file without one (upgrade_checkpoint only).
CheckpointData load_checkpoint(const std::string& path, bool with_tensors = true, bool accept_version_1 = false);

// Named parameters and buffers of a module, detached (what "model" holds).
std::map<std::string, torch::Tensor> module_state(torch::nn::Module& module);
// Copies a stored state into a module; names and shapes must match exactly.
void load_module_state(torch::nn::Module& module, const std::map<std::string, torch::Tensor>& state,
                       const std::string& source);

// torch.save-compatible bytes of {name: tensor}.
std::vector<char> pickle_tensor_dict(const std::map<std::string, torch::Tensor>& tensors);

}  // namespace r2s2::train::detail
