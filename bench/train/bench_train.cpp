// bench/train, C++ side: training-step time (batch 16, the full loss, Adam) and inference latency per frame
// for the paper's geometry (16-channel ULA, 128 range x 48 Doppler bins, 4 inputs), for one model
// configuration: --arch unet|local, --equivariant 0|1, --channels-last 0|1, --bf16 0|1 (the model.* keys;
// other model keys at their defaults). The same model and step in PyTorch Python: bench_train.py; both side
// by side: run.sh. Prints one JSON line.
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "loss.h"
#include "model.h"
#include "optim.h"
#include "r2s2/train/config.h"
#include "r2s2/train/partition.h"
#include "torch_util.h"

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

int arg(int argc, char** argv, const std::string& name, int fallback) {
  for (int i = 1; i + 1 < argc; ++i)
    if (name == argv[i]) return std::stoi(argv[i + 1]);
  return fallback;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace r2s2::train;
  namespace td = r2s2::train::detail;
  using Clock = std::chrono::steady_clock;
  const int threads = arg(argc, argv, "--threads", 2), steps = arg(argc, argv, "--steps", 5);
  const int frames = arg(argc, argv, "--frames", 20), batch = arg(argc, argv, "--batch", 16);
  const int n = arg(argc, argv, "--channels", 16), inputs = arg(argc, argv, "--inputs", 4);
  const int range_bins = arg(argc, argv, "--range-bins", 128), doppler_bins = arg(argc, argv, "--doppler-bins", 48);
  const int batch_frames = arg(argc, argv, "--batch-frames", 5);  // repetitions of the batched inference
  td::configure_threads(threads);
  TrainConfig cfg;
  cfg.task.input_count = inputs;
  std::string arch = "unet";
  for (int i = 1; i + 1 < argc; ++i)
    if (std::string(argv[i]) == "--arch") arch = argv[i + 1];
  cfg.model.arch = parse_model_arch(arch);
  cfg.model.equivariant = arg(argc, argv, "--equivariant", 0) != 0;
  cfg.model.channels_last = arg(argc, argv, "--channels-last", 0) != 0;
  cfg.model.bf16 = arg(argc, argv, "--bf16", 0) != 0;
  if (const int w = arg(argc, argv, "--local-width", 0); w > 0) cfg.model.local_width = w;  // 0: the default
  const Partition part = make_partition(cfg.task, n);
  torch::manual_seed(1);
  td::ModelSpec spec{n, part.model_inputs, cfg.model};
  td::R2S2Net net(spec);
  std::vector<std::pair<std::string, torch::Tensor>> params;
  for (auto& p : net->named_parameters()) params.emplace_back(p.key(), p.value());
  td::Adam adam(params, cfg.optimizer);
  auto known = td::mask_tensor(part.known_mask(0)).unsqueeze(0).expand({batch, n}).contiguous();
  auto in_array = td::mask_tensor(part.in_array);
  auto index = td::index_tensor(part.model_inputs);
  auto data = torch::randn({batch, n, 2, range_bins, doppler_bins});

  auto step = [&] {
    for (auto& p : params)
      if (p.second.grad().defined()) p.second.mutable_grad().zero_();
    auto loss = td::r2s2_loss(net->forward(td::model_input(data, known, index)), data, known, in_array, cfg.loss,
                                  batch);
    loss.total.backward();
    adam.step(cfg.optimizer.lr_start);
  };
  step();  // warm-up
  std::vector<double> step_s;
  for (int i = 0; i < steps; ++i) {
    const auto t = Clock::now();
    step();
    step_s.push_back(std::chrono::duration<double>(Clock::now() - t).count());
  }
  net->eval();
  c10::InferenceMode inference;
  auto frame = td::model_input(data.narrow(0, 0, 1), known.narrow(0, 0, 1), index);
  net->forward(frame);
  std::vector<double> lat;
  for (int i = 0; i < frames; ++i) {
    const auto t = Clock::now();
    net->forward(frame);
    lat.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t).count());
  }
  // Throughput: the whole batch in one forward pass, per frame.
  auto all = td::model_input(data, known, index);
  std::vector<double> per_frame;
  for (int i = 0; i < batch_frames; ++i) {
    const auto t = Clock::now();
    net->forward(all);
    per_frame.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t).count() / batch);
  }
  const double cells = static_cast<double>(range_bins) * doppler_bins;
  std::printf("{\"impl\": \"libtorch-cpp\", \"arch\": \"%s\", \"equivariant\": %s, \"channels_last\": %s, "
              "\"bf16\": %s, \"threads\": %d, \"parameters\": %lld, \"batch\": %d, \"step_s\": %.6f, "
              "\"inference_ms\": %.4f, \"inference_min_ms\": %.4f, \"batched_ms_per_frame\": %.4f, \"cells_per_s\": %.0f}\n",
              arch.c_str(), cfg.model.equivariant ? "true" : "false", cfg.model.channels_last ? "true" : "false",
              net->uses_bf16() ? "true" : "false", threads, static_cast<long long>(td::count_parameters(*net)), batch,
              median(step_s), median(lat), *std::min_element(lat.begin(), lat.end()), median(per_frame),
              cells / (median(per_frame) * 1e-3));
  return 0;
}
