#include <gtest/gtest.h>

#include <iostream>

#include "model.h"
#include "r2s2/train/trainer.h"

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

}  // namespace
}  // namespace r2s2::train::detail
