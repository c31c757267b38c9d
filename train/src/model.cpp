#include "model.h"

#include <algorithm>
#include <cmath>

#include "r2s2/core/error.h"

namespace r2s2::train::detail {

namespace F = torch::nn::functional;

ConvBlockImpl::ConvBlockImpl(int in, int out, double slope) : slope_(slope) {
  // No conv bias: instance normalisation right after removes it.
  conv1 = register_module("conv1", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 3).padding(1).bias(false)));
  norm1 = register_module("norm1", torch::nn::InstanceNorm2d(torch::nn::InstanceNorm2dOptions(out).affine(true)));
  conv2 = register_module("conv2", torch::nn::Conv2d(torch::nn::Conv2dOptions(out, out, 3).padding(1).bias(false)));
  norm2 = register_module("norm2", torch::nn::InstanceNorm2d(torch::nn::InstanceNorm2dOptions(out).affine(true)));
}

torch::Tensor ConvBlockImpl::forward(const torch::Tensor& x) {
  auto y = F::leaky_relu(norm1(conv1(x)), F::LeakyReLUFuncOptions().negative_slope(slope_));
  return F::leaky_relu(norm2(conv2(y)), F::LeakyReLUFuncOptions().negative_slope(slope_));
}

ChannelAttentionImpl::ChannelAttentionImpl(int embed_dim, int heads) : embed_dim_(embed_dim), heads_(heads) {
  qkv = register_module("qkv", torch::nn::Conv2d(torch::nn::Conv2dOptions(embed_dim, 3 * embed_dim, 1)));
  proj = register_module("proj", torch::nn::Conv2d(torch::nn::Conv2dOptions(embed_dim, embed_dim, 1)));
}

torch::Tensor ChannelAttentionImpl::forward(const torch::Tensor& x) {
  const auto b = x.size(0), l = x.size(1), e = x.size(2), r = x.size(3), d = x.size(4);
  const std::int64_t dh = e / heads_;
  auto t = qkv(x.reshape({b * l, e, r, d})).view({b, l, 3, heads_, dh * r * d}).permute({2, 0, 3, 1, 4});
  auto q = t[0], k = t[1], v = t[2];  // (B, h, L, dh * R * D)
  const double scale = 1.0 / (static_cast<double>(r * d) * std::sqrt(static_cast<double>(dh)));
  auto weights = torch::softmax(torch::matmul(q, k.transpose(-1, -2)) * scale, -1);  // (B, h, L, L)
  auto o = torch::matmul(weights, v).view({b, heads_, l, dh, r, d}).permute({0, 2, 1, 3, 4, 5}).reshape({b * l, e, r, d});
  return x + proj(o).view({b, l, e, r, d});
}

R2S2NetImpl::R2S2NetImpl(const ModelSpec& spec) : spec_(spec) {
  const ModelConfig& c = spec.config;
  const int n = spec.ula_channels, cin = static_cast<int>(spec.input_positions.size());
  if (n < 1 || cin < 1) throw Error("model: needs at least one input and one output channel");
  for (int p : spec.input_positions)
    if (p < 0 || p >= n) throw Error("model: input position " + std::to_string(p) + " outside the ULA");
  const int e = c.embed_dim;
  embed = register_module("embed", torch::nn::Conv2d(torch::nn::Conv2dOptions(2, e, 3).padding(1)));
  pos_in = register_parameter("pos_in", torch::randn({n, e}) * 0.1);
  attn_in = register_module("attn_in", ChannelAttention(e, c.heads));
  std::vector<int> width;
  for (int lvl = 0; lvl <= c.depth; ++lvl)
    width.push_back(c.max_width > 0 ? std::min(c.width << lvl, c.max_width) : c.width << lvl);
  enc = register_module("enc", torch::nn::ModuleList());
  up = register_module("up", torch::nn::ModuleList());
  dec = register_module("dec", torch::nn::ModuleList());
  for (int lvl = 0; lvl <= c.depth; ++lvl)
    enc->push_back(ConvBlock(lvl == 0 ? cin * e : width[lvl - 1], width[lvl], c.leaky_slope));
  for (int lvl = 0; lvl < c.depth; ++lvl) {
    up->push_back(torch::nn::ConvTranspose2d(
        torch::nn::ConvTranspose2dOptions(width[lvl + 1], width[lvl], 3).stride(2).padding(1).output_padding(1).bias(false)));
    dec->push_back(ConvBlock(2 * width[lvl], width[lvl], c.leaky_slope));
  }
  head = register_module("head", torch::nn::Conv2d(torch::nn::Conv2dOptions(width[0], n * e, 1)));
  pos_out = register_parameter("pos_out", torch::randn({n, e}) * 0.1);
  attn_out = register_module("attn_out", ChannelAttention(e, c.heads));
  outc = register_module("outc", torch::nn::Conv2d(torch::nn::Conv2dOptions(e, 2, 1)));
  // Zero output layer: an untrained model predicts zeros, i.e. starts as the zero-fill baseline. Range-Doppler
  // maps are mostly noise cells far below the input RMS, and a random O(1) output there makes eq. 3's L1 many
  // times worse than zero-fill until training has driven it down.
  {
    torch::NoGradGuard no_grad;
    outc->weight.zero_();
    outc->bias.zero_();
  }
  std::vector<std::int64_t> idx(spec.input_positions.begin(), spec.input_positions.end());
  input_index_ = torch::tensor(idx, torch::kLong);
}

bool R2S2NetImpl::is_encoder_parameter(const std::string& name) const {
  for (const char* prefix : {"embed.", "pos_in", "attn_in.", "enc."})
    if (name.rfind(prefix, 0) == 0) return true;
  return false;
}

torch::Tensor R2S2NetImpl::forward(const torch::Tensor& x) {
  const ModelConfig& c = spec_.config;
  const std::int64_t cin = static_cast<std::int64_t>(spec_.input_positions.size());
  if (x.dim() != 5 || x.size(1) != cin || x.size(2) != 2)
    throw Error("model: input must be (batch, " + std::to_string(cin) + " channels, 2, range, Doppler), got " +
                std::to_string(x.dim()) + "-D");
  const std::int64_t b = x.size(0), r = x.size(3), d = x.size(4), e = c.embed_dim, n = spec_.ula_channels;
  const std::int64_t m = std::int64_t{1} << c.depth;
  const std::int64_t rp = (r + m - 1) / m * m, dp = (d + m - 1) / m * m;
  torch::Tensor xin = (rp != r || dp != d) ? torch::constant_pad_nd(x, {0, dp - d, 0, rp - r}) : x;

  auto y = embed(xin.reshape({b * cin, 2, rp, dp})).view({b, cin, e, rp, dp}) +
           pos_in.index_select(0, input_index_).view({1, cin, e, 1, 1});
  y = attn_in(y).reshape({b, cin * e, rp, dp});
  std::vector<torch::Tensor> skips;
  for (int lvl = 0; lvl < c.depth; ++lvl) {
    y = enc[lvl]->as<ConvBlock>()->forward(y);
    skips.push_back(y);
    y = F::avg_pool2d(y, F::AvgPool2dFuncOptions(2));
  }
  y = enc[c.depth]->as<ConvBlock>()->forward(y);
  for (int lvl = c.depth - 1; lvl >= 0; --lvl) {
    auto u = up[lvl]->as<torch::nn::ConvTranspose2d>()->forward(y);
    y = dec[lvl]->as<ConvBlock>()->forward(torch::cat({u, skips[lvl]}, 1));
  }
  y = head(y).view({b, n, e, rp, dp}) + pos_out.view({1, n, e, 1, 1});
  y = attn_out(y);
  auto out = outc(y.reshape({b * n, e, rp, dp})).view({b, n, 2, rp, dp});
  if (rp != r || dp != d) out = out.narrow(3, 0, r).narrow(4, 0, d);
  return out;
}

std::int64_t count_parameters(torch::nn::Module& module) {
  std::int64_t n = 0;
  for (const auto& p : module.parameters()) n += p.numel();
  return n;
}

}  // namespace r2s2::train::detail
