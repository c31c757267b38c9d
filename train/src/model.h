#pragma once
// The R2-S2 networks (internal: LibTorch types). Public callers use Reconstructor / train_model.
//
// Input  (B, Cin, 2, R, D): the model's input channels, real and imaginary range-Doppler planes.
// Output (B, N, 2, R, D): a prediction for every ULA position (the caller keeps measured channels).
//
// model.arch "unet" (default):
//   1. Antenna embedding: one shared 3x3 conv (2 -> E) per input channel, plus a learned position embedding
//      of the channel's ULA position (table N x E).
//   2. Self-attention over the antenna-channel dimension: each channel is a token whose feature is its
//      E x R x D embedded map; Q, K, V are 1x1 convs; logits are the per-cell scaled dot products averaged
//      over the cells; the Cin x Cin weights mix the channels' maps (residual).
//   3. U-Net on the (Cin * E)-channel image: per level two 3x3 conv + instance norm + leaky ReLU, 2x2
//      average pooling down, 3x3 stride-2 transposed conv up, skip concatenation; width doubles per level up
//      to max_width (parameters sit in the narrow deep levels, compute in the wide shallow ones).
//   4. Head: 1x1 conv to N x E, plus the output position embedding, a second channel self-attention over
//      the N output tokens, and a shared 1x1 conv E -> 2 per token.
//   R and D are zero-padded to multiples of 2^depth inside forward() and cropped back.
// model.arch "local": per cell, 1x1 conv (features -> H), a depthwise k x k conv over the range-Doppler
//   neighbourhood (k = local_kernel > 1), local_layers 1x1 convs H -> H, and a 1x1 output conv; leaky ReLU
//   between. Parameters are shared by all cells.
// model.equivariant: the network's input is the cell invariants below instead of x, and its last layer (no
//   bias) gives complex weights W (N x Cin per cell); the output is y = W x. unet: token c's features are
//   row c of the normalised Gram matrix (x_c conj(x_j) / |x|^2 for all j, real and imaginary) and the cell's
//   log-SNR, so 2 Cin + 1 planes into the embedding conv; the output conv gives E -> 2 Cin per output
//   token. local: the Gram matrix's upper triangle (Cin^2 reals) and the log-SNR.
#include <torch/torch.h>

#include <string>
#include <vector>

#include "r2s2/train/config.h"
#include "r2s2/train/partition.h"

namespace r2s2::train::detail {

struct ModelSpec {
  int ula_channels = 0;              // N: output tokens
  std::vector<int> input_positions;  // ULA positions of the model's input channels (Cin of them)
  ModelConfig config;
};

class ConvBlockImpl : public torch::nn::Module {
 public:
  ConvBlockImpl(int in, int out, double slope);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr};
  torch::nn::InstanceNorm2d norm1{nullptr}, norm2{nullptr};
  double slope_;
};
TORCH_MODULE(ConvBlock);

class ChannelAttentionImpl : public torch::nn::Module {
 public:
  ChannelAttentionImpl(int embed_dim, int heads);
  torch::Tensor forward(const torch::Tensor& x);  // (B, L, E, R, D) -> same

 private:
  torch::nn::Conv2d qkv{nullptr}, proj{nullptr};
  int embed_dim_, heads_;
};
TORCH_MODULE(ChannelAttention);

class R2S2NetImpl : public torch::nn::Module {
 public:
  explicit R2S2NetImpl(const ModelSpec& spec);
  torch::Tensor forward(const torch::Tensor& x);
  const ModelSpec& spec() const { return spec_; }
  // Parameters of the input side (unet: embedding, input attention, encoder levels and bottleneck; local:
  // the per-cell input layer and the neighbourhood layer).
  bool is_encoder_parameter(const std::string& name) const;
  // The layer whose output is the prediction (or W when equivariant): "outc" (unet), "local_out" (local).
  torch::nn::Conv2d output_layer() const { return spec_.config.arch == ModelArch::Local ? local_out : outc; }
  // Whether forward() autocasts to bfloat16 (model.bf16 and a CPU with AVX512-BF16).
  bool uses_bf16() const { return bf16_; }

 private:
  torch::Tensor forward_unet(const torch::Tensor& x);
  torch::Tensor forward_local(const torch::Tensor& x);

  ModelSpec spec_;
  bool bf16_ = false;
  torch::Tensor input_index_, pair_i_, pair_j_, tri_i_, tri_j_, tri_im_;
  // unet
  torch::nn::Conv2d embed{nullptr}, head{nullptr}, outc{nullptr};
  torch::Tensor pos_in, pos_out;
  ChannelAttention attn_in{nullptr}, attn_out{nullptr};
  torch::nn::ModuleList enc, up, dec;
  // local
  torch::nn::Conv2d local_in{nullptr}, local_ctx{nullptr}, local_out{nullptr};
  torch::nn::ModuleList local_hidden;
};
TORCH_MODULE(R2S2Net);

// The network a config and a partition describe (the trainer, Reconstructor and checkpoints build it alike).
ModelSpec model_spec(const TrainConfig& config, const Partition& partition);

std::int64_t count_parameters(torch::nn::Module& module);

// ---- equivariance (model.equivariant) ------------------------------------------------------------------
// Cell invariants of the input x (B, Cin, 2, R, D) under x -> a x for a complex constant a != 0.
// Gram pairs: x_i conj(x_j) / max(|x|^2, kCellPowerFloor) for the pairs (pair_i[k], pair_j[k]), as
// (B, P, R, D) real parts and (B, P, R, D) imaginary parts. A zero cell gives zeros.
std::pair<torch::Tensor, torch::Tensor> gram_pairs(const torch::Tensor& x, const torch::Tensor& pair_i,
                                                   const torch::Tensor& pair_j);
// log10 of the cell power |x|^2 over the frame's median cell power (the noise floor of a mostly empty map),
// floored at kLogSnrFloor so that zero cells give a finite feature: (B, 1, R, D).
torch::Tensor log_snr(const torch::Tensor& x);
// y = W x per cell: w (B, N, Cin, 2, R, D) complex weights, x (B, Cin, 2, R, D) -> (B, N, 2, R, D).
torch::Tensor apply_cell_weights(const torch::Tensor& w, const torch::Tensor& x);

}  // namespace r2s2::train::detail
