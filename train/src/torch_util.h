#pragma once
// LibTorch process settings (internal).
#include <torch/torch.h>

#include <vector>

#include "r2s2/train/data.h"

namespace r2s2::train::detail {

// Sets LibTorch's intra-op threads (0 = all cores) and, once per process, its inter-op threads.
// Returns the thread count in effect.
int configure_threads(int threads);

// Whether this CPU executes AVX512-BF16 instructions (CPUID leaf 7 subleaf 1, with the OS saving AVX-512
// state). model.bf16 autocasts only where this is true: elsewhere bfloat16 is emulated and slower than float32.
bool cpu_has_avx512_bf16();

// Tensors over a batch's buffers (no copy; the batch must outlive them).
torch::Tensor batch_data(Batch& b);   // (B, N, 2, R, D)
torch::Tensor batch_known(Batch& b);  // (B, N)
// Model input: the partition's input positions, with unknown channels zeroed.
torch::Tensor model_input(const torch::Tensor& data, const torch::Tensor& known, const torch::Tensor& input_index);
torch::Tensor index_tensor(const std::vector<int>& positions);
torch::Tensor mask_tensor(const std::vector<bool>& mask);

}  // namespace r2s2::train::detail
