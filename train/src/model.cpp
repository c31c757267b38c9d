// The networks (model.h): the paper's U-Net with channel attention and the local model, both with
// the optional equivariant head y = W x.
#include "model.h"

#include <ATen/autocast_mode.h>

#include <algorithm>
#include <cmath>

#include "r2s2/core/error.h"
#include "torch_util.h"

namespace r2s2::train::detail {

namespace F = torch::nn::functional;

namespace {

// |x|^2 below which a cell counts as empty in 1 / |x|^2. Inputs are RMS-normalised (cells of order 1e-3 to
// 1e3); 1e-30 keeps the reciprocal finite in float32 (largest 3.4e38) while no real cell comes near it.
constexpr double kCellPowerFloor = 1e-30;
// Lowest cell power relative to the median that the log-SNR feature distinguishes (-60 dB): zero and padded
// cells read -6 instead of -inf. Real noise cells sit within +-20 dB of the median.
constexpr double kLogSnrFloor = 1e-6;

// Autocast to bfloat16 on CPU while alive (LibTorch C++ has no scoped guard for it). Thread-local state, as
// in Python's torch.autocast; the previous state comes back on exit.
class CpuBf16Autocast {
 public:
  explicit CpuBf16Autocast(bool on) : on_(on) {
    if (!on_) return;
    prev_enabled_ = at::autocast::is_cpu_enabled();
    prev_dtype_ = at::autocast::get_autocast_cpu_dtype();
    at::autocast::set_cpu_enabled(true);
    at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
    at::autocast::increment_nesting();
  }
  ~CpuBf16Autocast() {
    if (!on_) return;
    if (at::autocast::decrement_nesting() == 0) at::autocast::clear_cache();
    at::autocast::set_cpu_enabled(prev_enabled_);
    at::autocast::set_autocast_cpu_dtype(prev_dtype_);
  }
  CpuBf16Autocast(const CpuBf16Autocast&) = delete;
  CpuBf16Autocast& operator=(const CpuBf16Autocast&) = delete;

 private:
  bool on_;
  bool prev_enabled_ = false;
  at::ScalarType prev_dtype_ = at::kBFloat16;
};

torch::Tensor maybe_channels_last(const torch::Tensor& t, bool on) {
  return on ? t.contiguous(at::MemoryFormat::ChannelsLast) : t;
}

torch::Tensor long_tensor(const std::vector<std::int64_t>& v) { return torch::tensor(v, torch::kLong); }

torch::Tensor leaky(const torch::Tensor& x, double slope) {
  return F::leaky_relu(x, F::LeakyReLUFuncOptions().negative_slope(slope));
}

}  // namespace

std::pair<torch::Tensor, torch::Tensor> gram_pairs(const torch::Tensor& x, const torch::Tensor& pair_i,
                                                   const torch::Tensor& pair_j) {
  auto xr = x.select(2, 0), xi = x.select(2, 1);  // (B, Cin, R, D)
  auto inv = 1.0 / (xr.square() + xi.square()).sum(1, true).clamp_min(kCellPowerFloor);
  auto ar = xr.index_select(1, pair_i), ai = xi.index_select(1, pair_i);
  auto br = xr.index_select(1, pair_j), bi = xi.index_select(1, pair_j);
  // a conj(b) = (ar br + ai bi) + i (ai br - ar bi)
  return {(ar * br + ai * bi) * inv, (ai * br - ar * bi) * inv};
}

torch::Tensor log_snr(const torch::Tensor& x) {
  auto power = x.square().sum({1, 2}).unsqueeze(1);  // (B, 1, R, D)
  auto median = std::get<0>(power.flatten(1).median(1)).clamp_min(kCellPowerFloor).view({-1, 1, 1, 1});
  return (power / median).clamp_min(kLogSnrFloor).log10();
}

torch::Tensor apply_cell_weights(const torch::Tensor& w, const torch::Tensor& x) {
  auto wr = w.select(3, 0), wi = w.select(3, 1);  // (B, N, Cin, R, D)
  auto xr = x.select(2, 0).unsqueeze(1), xi = x.select(2, 1).unsqueeze(1);  // (B, 1, Cin, R, D)
  auto yr = (wr * xr - wi * xi).sum(2), yi = (wr * xi + wi * xr).sum(2);  // (B, N, R, D)
  return torch::stack({yr, yi}, 2);
}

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
  // reshape, not view: with channels_last activations these are copies.
  auto t = qkv(x.reshape({b * l, e, r, d})).reshape({b, l, 3, heads_, dh * r * d}).permute({2, 0, 3, 1, 4});
  auto q = t[0], k = t[1], v = t[2];  // (B, h, L, dh * R * D)
  const double scale = 1.0 / (static_cast<double>(r * d) * std::sqrt(static_cast<double>(dh)));
  auto weights = torch::softmax(torch::matmul(q, k.transpose(-1, -2)) * scale, -1);  // (B, h, L, L)
  auto o = torch::matmul(weights, v).reshape({b, heads_, l, dh, r, d}).permute({0, 2, 1, 3, 4, 5}).reshape({b * l, e, r, d});
  return x + proj(o).reshape({b, l, e, r, d});
}

R2S2NetImpl::R2S2NetImpl(const ModelSpec& spec) : spec_(spec) {
  const ModelConfig& c = spec.config;
  const int n = spec.ula_channels, cin = static_cast<int>(spec.input_positions.size());
  if (n < 1 || cin < 1) throw Error("model: needs at least one input and one output channel");
  for (int p : spec.input_positions)
    if (p < 0 || p >= n) throw Error("model: input position " + std::to_string(p) + " outside the ULA");
  bf16_ = c.bf16 && cpu_has_avx512_bf16();
  std::vector<std::int64_t> idx(spec.input_positions.begin(), spec.input_positions.end());
  input_index_ = long_tensor(idx);
  {
    // Gram pairs: every (i, j) row-major (unet tokens); the upper triangle (local): i <= j, whose real parts
    // are features, and among those the i < j ones, whose imaginary parts are (the diagonal's are zero).
    std::vector<std::int64_t> pi, pj, ti, tj, im;
    for (int i = 0; i < cin; ++i)
      for (int j = 0; j < cin; ++j) {
        pi.push_back(i);
        pj.push_back(j);
        if (j < i) continue;
        if (j > i) im.push_back(static_cast<std::int64_t>(ti.size()));
        ti.push_back(i);
        tj.push_back(j);
      }
    pair_i_ = long_tensor(pi);
    pair_j_ = long_tensor(pj);
    tri_i_ = long_tensor(ti);
    tri_j_ = long_tensor(tj);
    tri_im_ = long_tensor(im);
  }
  // Output channels of the last layer per output position: y (2) or the complex weights of W's row (2 Cin).
  const int out_per_channel = c.equivariant ? 2 * cin : 2;

  if (c.arch == ModelArch::Local) {
    const int h = c.local_width;
    const int features = c.equivariant ? cin * cin + 1 : 2 * cin;
    local_in = register_module("local_in", torch::nn::Conv2d(torch::nn::Conv2dOptions(features, h, 1)));
    if (c.local_kernel > 1)
      local_ctx = register_module(
          "local_ctx",
          torch::nn::Conv2d(torch::nn::Conv2dOptions(h, h, c.local_kernel).padding(c.local_kernel / 2).groups(h)));
    local_hidden = register_module("local_hidden", torch::nn::ModuleList());
    for (int i = 0; i < c.local_layers; ++i) local_hidden->push_back(torch::nn::Conv2d(torch::nn::Conv2dOptions(h, h, 1)));
    local_out = register_module(
        "local_out", torch::nn::Conv2d(torch::nn::Conv2dOptions(h, n * out_per_channel, 1).bias(!c.equivariant)));
  } else {
    const int e = c.embed_dim;
    embed = register_module("embed",
                            torch::nn::Conv2d(torch::nn::Conv2dOptions(c.equivariant ? 2 * cin + 1 : 2, e, 3).padding(1)));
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
    // Equivariant: no bias, W = outc(features) only (a constant W still comes from the head's bias).
    outc = register_module("outc", torch::nn::Conv2d(torch::nn::Conv2dOptions(e, out_per_channel, 1).bias(!c.equivariant)));
  }
  // Zero output layer: an untrained model predicts zeros, i.e. starts as the zero-fill baseline. Range-Doppler
  // maps are mostly noise cells far below the input RMS, and a random O(1) output there makes eq. 3's L1 many
  // times worse than zero-fill until training has driven it down.
  {
    torch::NoGradGuard no_grad;
    auto last = output_layer();
    last->weight.zero_();
    if (last->bias.defined()) last->bias.zero_();
  }
}

bool R2S2NetImpl::is_encoder_parameter(const std::string& name) const {
  static const std::vector<const char*> unet = {"embed.", "pos_in", "attn_in.", "enc."};
  static const std::vector<const char*> local = {"local_in.", "local_ctx."};
  for (const char* prefix : spec_.config.arch == ModelArch::Local ? local : unet)
    if (name.rfind(prefix, 0) == 0) return true;
  return false;
}

torch::Tensor R2S2NetImpl::forward(const torch::Tensor& x) {
  const std::int64_t cin = static_cast<std::int64_t>(spec_.input_positions.size());
  if (x.dim() != 5 || x.size(1) != cin || x.size(2) != 2)
    throw Error("model: input must be (batch, " + std::to_string(cin) + " channels, 2, range, Doppler), got " +
                std::to_string(x.dim()) + "-D");
  return spec_.config.arch == ModelArch::Local ? forward_local(x) : forward_unet(x);
}

torch::Tensor R2S2NetImpl::forward_unet(const torch::Tensor& x) {
  const ModelConfig& c = spec_.config;
  const std::int64_t cin = static_cast<std::int64_t>(spec_.input_positions.size());
  const std::int64_t b = x.size(0), r = x.size(3), d = x.size(4), e = c.embed_dim, n = spec_.ula_channels;
  const std::int64_t m = std::int64_t{1} << c.depth;
  const std::int64_t rp = (r + m - 1) / m * m, dp = (d + m - 1) / m * m;
  // Per input token: its real/imaginary planes, or (equivariant) its Gram row and the cell log-SNR. The
  // invariants come from the unpadded frame (padding would shift the median).
  torch::Tensor tokens = x;
  if (c.equivariant) {
    auto [gre, gim] = gram_pairs(x, pair_i_, pair_j_);  // (B, Cin * Cin, R, D), row-major (i, j)
    tokens = torch::cat({gre.view({b, cin, cin, r, d}), gim.view({b, cin, cin, r, d}),
                         log_snr(x).unsqueeze(1).expand({b, cin, 1, r, d})},
                        2);
  }
  const std::int64_t planes = tokens.size(2);
  if (rp != r || dp != d) tokens = torch::constant_pad_nd(tokens, {0, dp - d, 0, rp - r});
  torch::Tensor out;
  {
    CpuBf16Autocast autocast(bf16_);
    auto y = embed(maybe_channels_last(tokens.reshape({b * cin, planes, rp, dp}), c.channels_last))
                 .reshape({b, cin, e, rp, dp}) +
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
    y = head(y).reshape({b, n, e, rp, dp}) + pos_out.view({1, n, e, 1, 1});
    y = attn_out(y);
    out = outc(y.reshape({b * n, e, rp, dp}));
  }
  out = out.to(torch::kFloat32).reshape({b, n, -1, rp, dp});
  if (rp != r || dp != d) out = out.narrow(3, 0, r).narrow(4, 0, d);
  if (!c.equivariant) return out;
  return apply_cell_weights(out.reshape({b, n, cin, 2, r, d}), x);
}

torch::Tensor R2S2NetImpl::forward_local(const torch::Tensor& x) {
  const ModelConfig& c = spec_.config;
  const std::int64_t cin = static_cast<std::int64_t>(spec_.input_positions.size());
  const std::int64_t b = x.size(0), r = x.size(3), d = x.size(4), n = spec_.ula_channels;
  torch::Tensor features;
  if (c.equivariant) {
    auto [gre, gim] = gram_pairs(x, tri_i_, tri_j_);
    features = torch::cat({gre, gim.index_select(1, tri_im_), log_snr(x)}, 1);
  } else {
    features = x.reshape({b, 2 * cin, r, d});
  }
  torch::Tensor out;
  {
    CpuBf16Autocast autocast(bf16_);
    auto h = leaky(local_in(maybe_channels_last(features, c.channels_last)), c.leaky_slope);
    if (local_ctx) h = leaky(local_ctx(h), c.leaky_slope);
    for (const auto& layer : *local_hidden) h = leaky(layer->as<torch::nn::Conv2d>()->forward(h), c.leaky_slope);
    out = local_out(h);
  }
  out = out.to(torch::kFloat32);
  if (!c.equivariant) return out.reshape({b, n, 2, r, d});
  return apply_cell_weights(out.reshape({b, n, cin, 2, r, d}), x);
}

ModelSpec model_spec(const TrainConfig& config, const Partition& partition) {
  ModelSpec s;
  s.ula_channels = partition.ula_channels;
  s.input_positions = partition.model_inputs;
  s.config = config.model;
  return s;
}

std::int64_t count_parameters(torch::nn::Module& module) {
  std::int64_t n = 0;
  for (const auto& p : module.parameters()) n += p.numel();
  return n;
}

}  // namespace r2s2::train::detail
