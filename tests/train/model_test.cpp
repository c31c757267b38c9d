#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <limits>

#include <nlohmann/json.hpp>
#include <torch/csrc/jit/serialization/pickle.h>

#include "checkpoint_io.h"
#include "model.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/npy.h"
#include "r2s2/train/reconstructor.h"
#include "r2s2/train/trainer.h"
#include "torch_util.h"
#include "train_test_util.h"

namespace r2s2::train::detail {
namespace {

TEST(Model, DefaultWidthHasAboutPaperParameterCount) {
  TrainConfig c;  // superres 4 of 16, default width
  const std::int64_t n = model_parameter_count(c, 16);
  std::cout << "default model (superres 4 of 16): " << n << " parameters\n";
  EXPECT_GE(n, 1200000);
  EXPECT_LE(n, 1600000);
  c.task.kind = TaskKind::Missing;  // 16 input channels: only the first conv grows
  const std::int64_t m = model_parameter_count(c, 16);
  std::cout << "default model (missing, 16 in): " << m << " parameters\n";
  EXPECT_GE(m, 1200000);
  EXPECT_LE(m, 1600000);
}

ModelSpec tiny_spec() {
  ModelSpec s;
  s.ula_channels = 6;
  s.input_positions = {2, 3};
  s.config.width = 4;
  s.config.depth = 2;
  s.config.embed_dim = 4;
  s.config.heads = 2;
  return s;
}

// The output layer starts at zero (an untrained model is the zero-fill baseline). Tests of the network's
// wiring give it random weights so that every path reaches the output.
void randomize_output_layer(R2S2Net& net) {
  torch::NoGradGuard no_grad;
  auto params = net->named_parameters();
  params["outc.weight"].normal_(0.0, 0.5);
  params["outc.bias"].normal_(0.0, 0.5);
}

TEST(Model, UntrainedModelPredictsZeros) {
  torch::manual_seed(3);
  R2S2Net net(tiny_spec());
  {
    torch::NoGradGuard no_grad;
    EXPECT_EQ(net->forward(torch::randn({2, 2, 2, 8, 8}) * 10.0).abs().max().item<double>(), 0.0);
  }
  // ...but the output layer still receives a gradient, so training moves it off zero.
  net->zero_grad();
  net->forward(torch::randn({1, 2, 2, 8, 8})).sub(1.0).square().mean().backward();
  EXPECT_GT(net->named_parameters()["outc.weight"].grad().abs().max().item<double>(), 0.0);
}

TEST(Model, AnySizeIsPaddedAndCroppedBack) {
  torch::manual_seed(0);
  R2S2Net net(tiny_spec());
  auto y = net->forward(torch::randn({3, 2, 2, 13, 10}));  // 13 x 10 is not a multiple of 2^depth = 4
  EXPECT_EQ(y.sizes(), (std::vector<std::int64_t>{3, 6, 2, 13, 10}));
  EXPECT_TRUE(torch::isfinite(y).all().item<bool>());
  EXPECT_THROW(net->forward(torch::randn({1, 3, 2, 8, 8})), std::exception);  // wrong input channel count
}

TEST(Model, SamplesAreIndependentWithinABatch) {
  // Instance normalisation and per-sample attention: a sample's output does not depend on its batch mates
  // (what makes data-parallel sharding equal to one process).
  torch::manual_seed(1);
  R2S2Net net(tiny_spec());
  randomize_output_layer(net);
  torch::NoGradGuard no_grad;
  auto x = torch::randn({2, 2, 2, 8, 8});
  auto both = net->forward(x);
  auto alone = net->forward(x.narrow(0, 1, 1));
  constexpr double kTol = 1e-5;  // float32 rounding; different batch shapes may pick different kernels
  EXPECT_LT((both.narrow(0, 1, 1) - alone).abs().max().item<double>(), kTol);
}

TEST(Model, InputPositionChangesTheOutput) {
  // The position embedding tells the network where its input channels sit in the array.
  torch::manual_seed(2);
  ModelSpec a = tiny_spec(), b = tiny_spec();
  b.input_positions = {0, 5};
  R2S2Net na(a);
  R2S2Net nb(b);
  torch::NoGradGuard no_grad;
  randomize_output_layer(na);
  auto sa = na->named_parameters();
  for (auto& p : nb->named_parameters()) p.value().copy_(sa[p.key()]);
  auto x = torch::randn({1, 2, 2, 8, 8});
  EXPECT_GT((na->forward(x) - nb->forward(x)).abs().max().item<double>(), 1e-4);
}

TEST(Model, EncoderParametersAreTheInputSide) {
  R2S2Net net(tiny_spec());
  int enc = 0, other = 0;
  for (const auto& p : net->named_parameters()) (net->is_encoder_parameter(p.key()) ? enc : other) += 1;
  EXPECT_GT(enc, 0);
  EXPECT_GT(other, 0);
  EXPECT_TRUE(net->is_encoder_parameter("enc.0.conv1.weight"));
  EXPECT_FALSE(net->is_encoder_parameter("dec.0.conv1.weight"));
  EXPECT_FALSE(net->is_encoder_parameter("pos_out"));
}

// ---- equivariance, the local model, throughput switches, checkpoints ---------------------------------------

// Relative error allowed between y(a x) and a y(x) for an equivariant model in float32: the invariant
// features of a x and x differ by rounding (~1e-7 relative), which random O(1) weights carry through the
// layers to the weights W (measured 0.3-4e-7 for both archs). A model that is not equivariant is off by O(1)
// (checked below), five orders of magnitude away.
constexpr double kEquivarianceTol = 1e-5;

ModelSpec small_spec(ModelArch arch, bool equivariant) {
  ModelSpec s;
  s.ula_channels = 6;
  s.input_positions = {1, 2, 4};  // three inputs, not mirror-symmetric
  s.config.arch = arch;
  s.config.equivariant = equivariant;
  s.config.width = 4;
  s.config.depth = 2;
  s.config.embed_dim = 4;
  s.config.heads = 2;
  s.config.local_width = 8;
  s.config.local_kernel = 3;
  s.config.local_layers = 1;
  return s;
}

// Every parameter random (the output layer starts at zero, which would make any output check trivial).
void randomize_all(R2S2Net& net, std::uint64_t seed) {
  torch::manual_seed(seed);
  torch::NoGradGuard no_grad;
  for (auto& p : net->parameters()) p.normal_(0.0, 0.5);
}

// x (B, C, 2, R, D) times the complex number (ar + i ai).
torch::Tensor complex_scale(const torch::Tensor& x, double ar, double ai) {
  auto re = x.select(2, 0), im = x.select(2, 1);
  return torch::stack({re * ar - im * ai, im * ar + re * ai}, 2);
}

// Noise-like frame with a few bright cells (so the log-SNR feature spans tens of dB).
torch::Tensor test_frame(std::int64_t b, std::int64_t cin, std::int64_t r, std::int64_t d, std::uint64_t seed) {
  torch::manual_seed(seed);
  auto x = torch::randn({b, cin, 2, r, d}) * 0.1;
  auto bright = (torch::rand({b, 1, 1, r, d}) < 0.1).to(torch::kFloat32);
  return x * (1.0 + 30.0 * bright);
}

double max_abs(const torch::Tensor& t) { return t.abs().max().item<double>(); }

double equivariance_error(R2S2Net& net, const torch::Tensor& x, double ar, double ai) {
  torch::NoGradGuard no_grad;
  auto y = net->forward(x);
  auto ya = net->forward(complex_scale(x, ar, ai));
  return max_abs(ya - complex_scale(y, ar, ai)) / max_abs(complex_scale(y, ar, ai));
}

TEST(Equivariance, GramFeaturesOfAPlaneWaveAreClosedForm) {
  // x_c = A exp(i (c phi + theta)): x_i conj(x_j) / |x|^2 = exp(i (i - j) phi) / Cin, whatever A and theta.
  const int cin = 4;
  const double phi = 0.7, theta = 2.1, amp = 37.0;
  auto x = torch::zeros({1, cin, 2, 1, 1});
  for (int c = 0; c < cin; ++c) {
    x[0][c][0][0][0] = amp * std::cos(c * phi + theta);
    x[0][c][1][0][0] = amp * std::sin(c * phi + theta);
  }
  auto pi = torch::tensor({0, 1, 3, 2}, torch::kLong), pj = torch::tensor({0, 0, 1, 3}, torch::kLong);
  auto [re, im] = gram_pairs(x, pi, pj);
  constexpr double kTol = 1e-6;  // float32 rounding of products of O(amp^2) values, divided by |x|^2
  for (int k = 0; k < 4; ++k) {
    const double lag = pi[k].item<int>() - pj[k].item<int>();
    EXPECT_NEAR(re[0][k][0][0].item<double>(), std::cos(lag * phi) / cin, kTol) << k;
    EXPECT_NEAR(im[0][k][0][0].item<double>(), std::sin(lag * phi) / cin, kTol) << k;
  }
}

TEST(Equivariance, CellFeaturesAreInvariantToAComplexScale) {
  auto x = test_frame(2, 3, 9, 7, 11);
  auto pi = torch::tensor({0, 0, 1, 2}, torch::kLong), pj = torch::tensor({0, 1, 2, 0}, torch::kLong);
  auto [re, im] = gram_pairs(x, pi, pj);
  auto xa = complex_scale(x, -40.0, 25.0);
  auto [rea, ima] = gram_pairs(xa, pi, pj);
  constexpr double kTol = 1e-5;  // float32 rounding of features of order 1
  EXPECT_LT(max_abs(rea - re), kTol);
  EXPECT_LT(max_abs(ima - im), kTol);
  EXPECT_LT(max_abs(log_snr(xa) - log_snr(x)), kTol);
  // Log-SNR against the median: a cell 100 times the median power reads 2.
  auto p = torch::ones({1, 1, 2, 1, 5});
  p[0][0][0][0][4] = 10.0;  // power 100 (+ 1 imaginary): 101 / 2
  EXPECT_NEAR(log_snr(p)[0][0][0][4].item<double>(), std::log10(101.0 / 2.0), kTol);
}

TEST(Equivariance, ComplexScaleOfInputScalesOutput) {
  for (ModelArch arch : {ModelArch::UNet, ModelArch::Local}) {
    R2S2Net net(small_spec(arch, true));
    randomize_all(net, 4);
    auto x = test_frame(2, 3, 13, 10, 5);  // 13 x 10: the U-Net pads and crops
    for (auto [ar, ai] : {std::pair<double, double>{0.0, 1.0}, {-2.5, 1.5}, {300.0, -400.0}, {1e-3, 2e-3}}) {
      const double err = equivariance_error(net, x, ar, ai);
      std::cout << model_arch_name(arch) << ": |y(a x) - a y(x)| / |a y(x)| = " << err << " for a = " << ar << " + "
                << ai << "i\n";
      EXPECT_LT(err, kEquivarianceTol) << model_arch_name(arch) << " a = " << ar << " + " << ai << "i";
    }
  }
}

TEST(Equivariance, PlainModelsAreNotEquivariant) {
  // The check above can fail: without the construction a complex scale does not pass through.
  for (ModelArch arch : {ModelArch::UNet, ModelArch::Local}) {
    R2S2Net net(small_spec(arch, false));
    randomize_all(net, 4);
    const double err = equivariance_error(net, test_frame(2, 3, 13, 10, 5), -2.5, 1.5);
    std::cout << model_arch_name(arch) << " (plain): equivariance error " << err << "\n";
    EXPECT_GT(err, 100 * kEquivarianceTol) << model_arch_name(arch);
  }
}

TEST(Equivariance, ZeroInputGivesExactlyZeroOutputAndFiniteGradients) {
  for (ModelArch arch : {ModelArch::UNet, ModelArch::Local}) {
    R2S2Net net(small_spec(arch, true));
    randomize_all(net, 6);
    {
      torch::NoGradGuard no_grad;
      EXPECT_EQ(max_abs(net->forward(torch::zeros({2, 3, 2, 8, 8}))), 0.0) << model_arch_name(arch);
    }
    // A frame with an empty block: exactly zero there, and the gradients stay finite.
    auto x = test_frame(1, 3, 8, 8, 9);
    x.narrow(3, 2, 3).narrow(4, 1, 4).zero_();
    net->zero_grad();
    auto y = net->forward(x);
    EXPECT_EQ(max_abs(y.narrow(3, 2, 3).narrow(4, 1, 4)), 0.0) << model_arch_name(arch);
    EXPECT_GT(max_abs(y), 0.0);
    (y - 1.0).square().mean().backward();
    for (const auto& p : net->named_parameters()) {
      ASSERT_TRUE(p.value().grad().defined()) << p.key();
      EXPECT_TRUE(torch::isfinite(p.value().grad()).all().item<bool>()) << model_arch_name(arch) << " " << p.key();
    }
    // All-zero frame: forward and backward stay finite too.
    net->zero_grad();
    net->forward(torch::zeros({1, 3, 2, 8, 8})).sub(1.0).square().mean().backward();
    for (const auto& p : net->parameters()) EXPECT_TRUE(torch::isfinite(p.grad()).all().item<bool>());
  }
  // Without the construction, biases give an output for zero input.
  R2S2Net plain(small_spec(ModelArch::Local, false));
  randomize_all(plain, 6);
  torch::NoGradGuard no_grad;
  EXPECT_GT(max_abs(plain->forward(torch::zeros({1, 3, 2, 8, 8}))), 0.0);
}

TEST(Equivariance, NoBiasAfterTheLastLayer) {
  for (ModelArch arch : {ModelArch::UNet, ModelArch::Local}) {
    R2S2Net eq(small_spec(arch, true)), plain(small_spec(arch, false));
    EXPECT_FALSE(eq->output_layer()->bias.defined()) << model_arch_name(arch);
    EXPECT_TRUE(plain->output_layer()->bias.defined()) << model_arch_name(arch);
    const std::string bias = arch == ModelArch::Local ? "local_out.bias" : "outc.bias";
    EXPECT_FALSE(eq->named_parameters().contains(bias));
    EXPECT_TRUE(plain->named_parameters().contains(bias));
    // The last layer gives N rows of complex weights, 2 Cin numbers each per cell.
    EXPECT_EQ(eq->output_layer()->weight.size(0), (arch == ModelArch::Local ? 6 : 1) * 2 * 3);
  }
}

TEST(LocalModel, OutputShapeAndZeroStart) {
  for (bool equivariant : {false, true})
    for (int kernel : {1, 3, 5}) {
      ModelSpec s = small_spec(ModelArch::Local, equivariant);
      s.config.local_kernel = kernel;
      R2S2Net net(s);
      EXPECT_EQ(net->named_parameters().contains("local_ctx.weight"), kernel > 1);
      torch::NoGradGuard no_grad;
      auto x = test_frame(3, 3, 13, 10, 2);
      auto y = net->forward(x);
      EXPECT_EQ(y.sizes(), (std::vector<std::int64_t>{3, 6, 2, 13, 10}));
      EXPECT_EQ(max_abs(y), 0.0);  // untrained: the zero-fill baseline
      randomize_all(net, 3);
      y = net->forward(x);
      EXPECT_TRUE(torch::isfinite(y).all().item<bool>());
      EXPECT_GT(max_abs(y), 0.0);
      EXPECT_THROW(net->forward(torch::randn({1, 4, 2, 8, 8})), std::exception);
    }
}

TEST(LocalModel, SeesExactlyItsNeighbourhood) {
  // Without the equivariant features (whose log-SNR reads the frame median) a cell's output depends only
  // on the local_kernel x local_kernel cells around it.
  for (int kernel : {1, 3, 5}) {
    ModelSpec s = small_spec(ModelArch::Local, false);
    s.config.local_kernel = kernel;
    R2S2Net net(s);
    randomize_all(net, 8);
    torch::NoGradGuard no_grad;
    auto x = test_frame(1, 3, 11, 11, 4);
    auto x2 = x.clone();
    x2[0][1][0][5][5] += 3.0;
    auto changed = (net->forward(x2) - net->forward(x)).abs().amax({0, 1, 2}) > 0;  // (R, D)
    const int h = kernel / 2;
    for (int r = 0; r < 11; ++r)
      for (int d = 0; d < 11; ++d)
        EXPECT_EQ(changed[r][d].item<bool>(), std::abs(r - 5) <= h && std::abs(d - 5) <= h)
            << "kernel " << kernel << " cell " << r << "," << d;
  }
}

TEST(LocalModel, EncoderParametersAreTheInputLayers) {
  R2S2Net net(small_spec(ModelArch::Local, true));
  EXPECT_TRUE(net->is_encoder_parameter("local_in.weight"));
  EXPECT_TRUE(net->is_encoder_parameter("local_ctx.weight"));
  EXPECT_FALSE(net->is_encoder_parameter("local_hidden.0.weight"));
  EXPECT_FALSE(net->is_encoder_parameter("local_out.weight"));
  EXPECT_FALSE(net->is_encoder_parameter("embed.weight"));  // a unet name means nothing here
}

TEST(Throughput, ChannelsLastGivesTheSameOutput) {
  for (ModelArch arch : {ModelArch::UNet, ModelArch::Local})
    for (bool equivariant : {false, true}) {
      ModelSpec s = small_spec(arch, equivariant);
      R2S2Net a(s);
      s.config.channels_last = true;
      R2S2Net b(s);
      randomize_all(a, 12);
      torch::NoGradGuard no_grad;
      auto pa = a->named_parameters();
      for (auto& p : b->named_parameters()) p.value().copy_(pa[p.key()]);
      auto x = test_frame(2, 3, 13, 10, 3);
      auto ya = a->forward(x), yb = b->forward(x);
      constexpr double kTol = 1e-5;  // float32: a different memory order changes the summation order
      EXPECT_LT(max_abs(ya - yb) / max_abs(ya), kTol) << model_arch_name(arch) << " equivariant " << equivariant;
    }
}

TEST(Throughput, Bf16AutocastWhereTheCpuHasIt) {
  ModelSpec s = small_spec(ModelArch::Local, true);
  EXPECT_FALSE(R2S2Net(s)->uses_bf16());  // off unless asked
  s.config.bf16 = true;
  EXPECT_EQ(R2S2Net(s)->uses_bf16(), cpu_has_avx512_bf16());
  if (!cpu_has_avx512_bf16()) GTEST_SKIP() << "no AVX512-BF16 on this CPU: model.bf16 runs float32";
  for (ModelArch arch : {ModelArch::UNet, ModelArch::Local}) {
    ModelSpec fs = small_spec(arch, true);
    R2S2Net f(fs);
    fs.config.bf16 = true;
    R2S2Net h(fs);
    randomize_all(f, 13);
    torch::NoGradGuard no_grad;
    auto pf = f->named_parameters();
    for (auto& p : h->named_parameters()) p.value().copy_(pf[p.key()]);
    auto x = test_frame(2, 3, 16, 8, 3);
    auto yf = f->forward(x), yh = h->forward(x);
    EXPECT_EQ(yh.scalar_type(), torch::kFloat32);
    const double rel = max_abs(yf - yh) / max_abs(yf);
    std::cout << model_arch_name(arch) << ": bf16 vs float32 relative difference " << rel << "\n";
    // bfloat16 keeps 8 significant bits (relative step 2^-8 = 0.4 %); a few such steps add up over the
    // layers (measured 0.4 % unet, 0.7 % local). Exactly 0 would mean the autocast did nothing.
    constexpr double kBf16Tol = 0.05;
    EXPECT_GT(rel, 0.0) << model_arch_name(arch);
    EXPECT_LT(rel, kBf16Tol) << model_arch_name(arch);
    // Equivariance survives: W stays a function of invariants, y = W x in float32.
    EXPECT_EQ(max_abs(h->forward(torch::zeros({1, 3, 2, 8, 8}))), 0.0);
  }
}

// A checkpoint of an untrained-but-randomised model, as the trainer writes it (superres 4 of 16).
std::string save_test_checkpoint(const std::string& path, const TrainConfig& c, R2S2Net* out_net = nullptr) {
  CheckpointData d;
  d.info.config = c;
  d.info.radar = test::tiny_radar();
  d.info.ula_channels = 16;
  d.info.partition = make_partition(c.task, 16);
  d.info.normalization = NormalizationSpec{};
  ModelSpec spec{16, d.info.partition.model_inputs, c.model};
  R2S2Net net(spec);
  randomize_all(net, 21);
  d.info.parameters = count_parameters(*net);
  d.model = module_state(*net);
  save_checkpoint(path, d);
  if (out_net) *out_net = net;
  return path;
}

RangeDopplerCube random_cube(int n, int r, int d, unsigned seed) {
  torch::manual_seed(seed);
  auto t = torch::randn({n, r, d, 2});
  RangeDopplerCube cube(n, r, d, cfloat(0, 0));
  auto acc = t.accessor<float, 4>();
  for (int c = 0; c < n; ++c)
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < d; ++j) cube(c, i, j) = cfloat(acc[c][i][j][0], acc[c][i][j][1]);
  return cube;
}

double max_cube_difference(const RangeDopplerCube& a, const RangeDopplerCube& b) {
  double m = 0;
  for (std::size_t c = 0; c < a.dim(0); ++c)
    for (std::size_t i = 0; i < a.dim(1); ++i)
      for (std::size_t j = 0; j < a.dim(2); ++j) m = std::max(m, static_cast<double>(std::abs(a(c, i, j) - b(c, i, j))));
  return m;
}

TEST(ModelCheckpoint, LocalModelSavesAndReloadsToIdenticalOutputs) {
  configure_threads(1);
  TrainConfig c = test::tiny_train_config(3, 1);
  c.model.arch = ModelArch::Local;
  c.model.equivariant = true;
  c.model.local_kernel = 3;
  const std::string dir = test::temp_dir("local_ckpt");
  R2S2Net net{nullptr};
  const std::string path = save_test_checkpoint(dir + "/local.pt", c, &net);
  EXPECT_EQ(read_checkpoint_info(path).config.model.arch, ModelArch::Local);
  // Rebuilt from the checkpoint's own config: identical outputs, bit for bit.
  CheckpointData d = load_checkpoint(path);
  R2S2Net again(ModelSpec{16, d.info.partition.model_inputs, d.info.config.model});
  load_module_state(*again, d.model, path);
  torch::NoGradGuard no_grad;
  auto x = test_frame(2, 4, 12, 10, 17);
  EXPECT_TRUE(torch::equal(net->forward(x), again->forward(x)));
  // The Reconstructor builds the same network: its predictions are s * net(x / s) with the input-RMS divisor s.
  Reconstructor rec(path, 1);
  const RangeDopplerCube cube = random_cube(16, 12, 10, 5);
  const std::vector<bool> known = rec.default_known();
  const RangeDopplerCube done = rec.reconstruct(cube, known);
  const double s = normalization_divisor(cube, known, d.info.normalization);
  auto xin = torch::zeros({1, 4, 2, 12, 10});
  for (int k = 0; k < 4; ++k)
    for (int i = 0; i < 12; ++i)
      for (int j = 0; j < 10; ++j) {
        const cfloat v = cube(d.info.partition.model_inputs[k], i, j);
        xin[0][k][0][i][j] = v.real() / s;
        xin[0][k][1][i][j] = v.imag() / s;
      }
  auto y = net->forward(xin);
  constexpr double kTol = 1e-6;  // float32 rounding of the division by s and of the rescaling
  double worst = 0, largest = 0;
  for (int ch : d.info.partition.label_channels)
    for (int i = 0; i < 12; ++i)
      for (int j = 0; j < 10; ++j) {
        const cfloat want(y[0][ch][0][i][j].item<float>() * static_cast<float>(s), y[0][ch][1][i][j].item<float>() * static_cast<float>(s));
        worst = std::max(worst, static_cast<double>(std::abs(done(ch, i, j) - want)));
        largest = std::max(largest, static_cast<double>(std::abs(want)));
      }
  EXPECT_GT(largest, 0.0);
  EXPECT_LT(worst / largest, kTol);
  // End to end, completed cubes scale with the input (the normalisation divides by |a|, the model by a/|a|).
  RangeDopplerCube scaled = cube;
  const cfloat a(-1.5f, 2.0f);
  for (std::size_t i = 0; i < scaled.size(); ++i) scaled.data()[i] *= a;
  RangeDopplerCube done_scaled = rec.reconstruct(scaled, known), expect = done;
  for (std::size_t i = 0; i < expect.size(); ++i) expect.data()[i] *= a;
  EXPECT_LT(max_cube_difference(done_scaled, expect) / (std::abs(a) * largest), kEquivarianceTol);
}

TEST(ModelCheckpoint, OldCheckpointWithoutArchLoadsAsUNet) {
  configure_threads(1);
  TrainConfig c = test::tiny_train_config(3, 1);  // unet, not equivariant: what every older run trained
  const std::string dir = test::temp_dir("old_ckpt");
  const std::string path = save_test_checkpoint(dir + "/new.pt", c);
  // Rewrite the stored config as an older build wrote it: no arch and none of the keys added with it.
  const std::vector<std::uint8_t> raw = read_binary_file(path);
  auto top = torch::jit::pickle_load(std::vector<char>(raw.begin(), raw.end())).toGenericDict();
  auto cfg = nlohmann::json::parse(top.at("config").toStringRef());
  for (const char* key : {"arch", "equivariant", "local_kernel", "local_width", "local_layers", "channels_last", "bf16"})
    ASSERT_EQ(cfg["model"].erase(key), 1u) << key;
  top.insert_or_assign("config", cfg.dump(2));
  // Those builds wrote version 1, without the checksum; such a file loads after `r2s2 upgrade-checkpoint`.
  top.insert_or_assign("version", static_cast<std::int64_t>(1));
  ASSERT_TRUE(top.erase("checksum"));
  const std::vector<char> bytes = torch::jit::pickle_save(c10::IValue(top));
  const std::string v1_path = dir + "/old_v1.pt", old_path = dir + "/old.pt";
  write_file_atomic(v1_path, bytes.data(), bytes.size());
  upgrade_checkpoint(v1_path, old_path);
  const CheckpointInfo info = read_checkpoint_info(old_path);
  EXPECT_EQ(info.config.model.arch, ModelArch::UNet);
  EXPECT_FALSE(info.config.model.equivariant);
  Reconstructor old_rec(old_path, 1), new_rec(path, 1);
  const RangeDopplerCube cube = random_cube(16, 8, 8, 2);
  EXPECT_EQ(max_cube_difference(old_rec.reconstruct(cube, old_rec.default_known()),
                                new_rec.reconstruct(cube, new_rec.default_known())),
            0.0);
}

// bench/train/r2s2_model.py is the same network: weights saved here drive it to the same output.
TEST(ModelPort, PyTorchModulesMatchTheCppOnes) {
  const std::string python = R2S2_PYTHON;
  if (!file_exists(python) || std::system((python + " -c 'import torch, numpy' 2>/dev/null").c_str()) != 0)
    GTEST_SKIP() << python << " with torch and numpy is not available";
  const std::string dir = test::temp_dir("port");
  std::ofstream script(dir + "/check.py");
  script << "import json, sys, numpy, torch\n"
            "sys.path.insert(0, '" << test::source_dir() << "/bench/train')\n"
            "from r2s2_model import build_model\n"
            "worst = 0.0\n";
  int case_index = 0;
  for (ModelArch arch : {ModelArch::UNet, ModelArch::Local})
    for (bool equivariant : {false, true}) {
      ModelSpec s = small_spec(arch, equivariant);
      R2S2Net net(s);
      randomize_all(net, 30 + static_cast<std::uint64_t>(case_index));
      auto x = test_frame(2, 3, 13, 10, 40);
      torch::Tensor y;
      {
        torch::NoGradGuard no_grad;
        y = net->forward(x).contiguous();
      }
      const std::string stem = dir + "/case" + std::to_string(case_index++);
      const auto bytes = pickle_tensor_dict(module_state(*net));
      write_file_atomic(stem + ".pt", bytes.data(), bytes.size());
      write_float_npy(stem + "_x.npy", {2, 3, 2, 13, 10}, x.contiguous().data_ptr<float>());
      write_float_npy(stem + "_y.npy", {2, 6, 2, 13, 10}, y.data_ptr<float>());
      TrainConfig c;
      c.model = s.config;
      const std::string model_json = nlohmann::json::parse(train_config_to_json(c))["model"].dump();
      script << "net = build_model(6, [1, 2, 4], **json.loads('" << model_json << "'))\n"
             << "net.load_state_dict(torch.load('" << stem << ".pt'))\n"
             << "net.eval()\n"
             << "with torch.no_grad():\n"
             << "    y = net(torch.from_numpy(numpy.load('" << stem << "_x.npy')))\n"
             << "ref = torch.from_numpy(numpy.load('" << stem << "_y.npy'))\n"
             << "err = ((y - ref).abs().max() / ref.abs().max()).item()\n"
             << "print('" << model_arch_name(arch) << " equivariant " << equivariant << ": relative difference', err)\n"
             << "worst = max(worst, err)\n";
    }
  script << "sys.exit(0 if worst < 1e-5 else 1)\n";  // float32; the two may pick different kernels
  script.close();
  EXPECT_EQ(std::system((python + " " + dir + "/check.py").c_str()), 0);
}

}  // namespace
}  // namespace r2s2::train::detail
