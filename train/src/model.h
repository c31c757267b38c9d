#pragma once
// The R2-S2 network (internal: LibTorch types). Public callers use Reconstructor / train_model.
//
// Input  (B, Cin, 2, R, D): the model's input channels, real and imaginary range-Doppler planes.
// Output (B, N, 2, R, D): a prediction for every ULA position (the caller keeps measured channels).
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
// R and D are zero-padded to multiples of 2^depth inside forward() and cropped back.
#include <torch/torch.h>

#include <string>
#include <vector>

#include "r2s2/train/config.h"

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
  // Parameters of the input side (embedding, input attention, encoder levels and bottleneck).
  bool is_encoder_parameter(const std::string& name) const;

 private:
  ModelSpec spec_;
  torch::nn::Conv2d embed{nullptr}, head{nullptr}, outc{nullptr};
  torch::Tensor pos_in, pos_out, input_index_;
  ChannelAttention attn_in{nullptr}, attn_out{nullptr};
  torch::nn::ModuleList enc, up, dec;
};
TORCH_MODULE(R2S2Net);

std::int64_t count_parameters(torch::nn::Module& module);

}  // namespace r2s2::train::detail
