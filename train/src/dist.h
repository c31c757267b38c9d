#pragma once
// Data-parallel process group (internal: LibTorch c10d types): Gloo over a TCPStore rendezvous configured as
// torchrun does, from MASTER_ADDR, MASTER_PORT, RANK and WORLD_SIZE.
#include <torch/torch.h>

#include <memory>
#include <vector>

namespace r2s2::train::detail {

class ProcessGroup {
 public:
  virtual ~ProcessGroup() = default;
  virtual int rank() const = 0;
  virtual int world_size() const = 0;
  // Sums a contiguous float or double tensor over all ranks, in place.
  virtual void allreduce_sum(torch::Tensor& tensor) = 0;
  // Copies rank 0's tensor to every rank, in place.
  virtual void broadcast(torch::Tensor& tensor) = 0;
  virtual void barrier() = 0;
};

// A group from the environment; nullptr when WORLD_SIZE is unset or 1. Throws r2s2::Error on an incomplete
// or inconsistent environment, or when the rendezvous fails within timeout_s.
std::unique_ptr<ProcessGroup> process_group_from_environment(double timeout_s = 300.0);

}  // namespace r2s2::train::detail
