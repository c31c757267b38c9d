#pragma once
// Evaluation of a trained model against core's baselines (`r2s2 eval`) and inference on ADC frames
// (`r2s2 infer`). Both are thin over Reconstructor.
#include <string>
#include <vector>

namespace r2s2::train {

struct MethodMetrics {
  std::string name;       // "model", "zero_fill", "linear", "cubic", "burg"
  double rd_l1 = 0;       // paper eq. 3 in range-Doppler space, mean over label channels and frames
  double rd_psnr_db = 0;
  double bf_l1 = 0;       // eq. 3 in beamformer space (global per frame), mean over frames
  double bf_psnr_db = 0;
};

struct EvalOptions {
  std::string model_path;      // checkpoint (RUN/best.pt)
  std::string dataset_dir;     // any r2s2 dataset whose radar has the model's ULA size
  std::string out_dir;         // metrics.json, metrics.md, frames/*.png
  std::string split = "val";   // train, val, test or all
  int max_frames = 0;          // evaluate at most this many frames (first by index); 0 = all
  int image_frames = 3;        // frames rendered as images; 0 = none
  int beam_nfft = 0;           // FFT length over channels for the beamformer metrics; 0 = channel count
  int fixed_missing = 0;       // missing task: zero exactly this many channels (0 = 1..max_missing at random)
  int batch_size = 8;          // frames per forward pass
  int threads = 0;             // LibTorch and baseline threads; 0 = all cores
  bool baselines = true;       // also evaluate zero_fill, linear, cubic, burg
  bool quiet = false;
};

struct EvalSummary {
  std::string task;
  std::string split;
  int frames = 0;
  std::vector<MethodMetrics> methods;  // model first, then the baselines
  double model_ms_per_frame = 0;       // reconstruction time per frame (normalise, forward, assemble)
};

// Runs the evaluation and writes out_dir/metrics.json, out_dir/metrics.md and frame images.
EvalSummary evaluate(const EvalOptions& options);
// {"task": ..., "frames": N, "methods": {"model": {"rd_l1": x, "rd_psnr_db": x, "bf_l1": x, "bf_psnr_db": x}, ...}}
std::string metrics_json(const EvalSummary& summary);
std::string metrics_markdown(const EvalSummary& summary);

struct InferOptions {
  std::string model_path;      // checkpoint
  std::string input_path;      // one ADC cube .npy, or a directory of them
  std::string out_dir;         // <name>.rd.npy (complex64 (N, R, D) completed ULA cube) and images
  std::string radar_path;      // radar JSON of the frames; empty = the training radar
  std::vector<int> missing;    // missing task: ULA positions to fill; empty = channels that are all zero
  bool images = true;          // input and completed beamformer (bird's-eye) images per frame
  int beam_nfft = 64;          // FFT length over channels for the images
  int threads = 0;             // 0 = all cores
};

struct InferFrame {
  std::string input, output;
  double processing_ms = 0;      // ADC -> ULA range-Doppler
  double reconstruction_ms = 0;  // normalise, forward, assemble
};
struct InferSummary {
  std::vector<InferFrame> frames;
  double mean_reconstruction_ms = 0;  // excluding the first frame (warm-up) when there are several
  double mean_total_ms = 0;
};
InferSummary infer(const InferOptions& options);

}  // namespace r2s2::train
