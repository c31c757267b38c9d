// Simulator benchmark: frames/s, rays/s and scatterers per frame on a small hand-made street, split into
// tracing, synthesis, hardware model and writing, and the synthesis GEMM rate against a plain Eigen
// complex GEMM of the same shapes in the same run (the arithmetic limit).
//
//   r2s2_bench_sim [--frames N] [--threads T] [--radar NAME]... [--scene FILE] [--write-scene FILE] [--json FILE]
//                  [--options SIM.json]   (simulator options; default: the defaults)
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <unistd.h>

// Eigen under a private namespace, as in the simulator, so the reference GEMM is built with the same flags
// without sharing symbols with core (src/eigen_native.h explains why).
#define Eigen r2s2_bench_eigen
#include <Eigen/Dense>
#undef Eigen

#include <nlohmann/json.hpp>

#include "r2s2/core/dataset.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/parallel.h"
#include "r2s2/sim/simulator.h"
#include "street_scene.h"

using namespace r2s2;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Arithmetic rate of the GEMM the synthesis runs, in complex multiply-add equivalents (4 real FMAs) per
// second: per channel C += A B with A (n x k), B (k x l), complex for complex sampling, and for real
// sampling the real product [Re A, Im A] [Re B; -Im B] of inner size 2k (half the arithmetic). Channels are
// spread over `threads` like the synthesis.
template <class T>
double gemm_rate_of(int n, int k, int l, int channels, int threads, double macs_per_product) {
  using M = r2s2_bench_eigen::Matrix<T, r2s2_bench_eigen::Dynamic, r2s2_bench_eigen::Dynamic>;
  std::vector<M> a(static_cast<std::size_t>(channels)), b(static_cast<std::size_t>(channels)), c(static_cast<std::size_t>(channels));
  for (int i = 0; i < channels; ++i) {
    a[static_cast<std::size_t>(i)] = M::Random(n, k);
    b[static_cast<std::size_t>(i)] = M::Random(k, l);
    c[static_cast<std::size_t>(i)] = M::Zero(n, l);
  }
  double best = 0;
  for (int rep = 0; rep < 5; ++rep) {
    const auto t0 = Clock::now();
    parallel_for(static_cast<std::size_t>(channels), threads, [&](std::size_t c0, std::size_t c1) {
      for (std::size_t i = c0; i < c1; ++i) c[i].noalias() += a[i] * b[i];
    });
    best = std::max(best, macs_per_product * channels / seconds_since(t0));
  }
  return best;
}

double gemm_rate(const RadarConfig& radar, int k, int threads) {
  const int n = radar.waveform.samples_per_chirp, l = radar.waveform.chirp_loops_per_frame, ch = radar.num_virtual_channels();
  if (radar.waveform.sampling == Sampling::Complex)
    return gemm_rate_of<std::complex<float>>(n, k, l, ch, threads, static_cast<double>(n) * k * l);
  return gemm_rate_of<float>(n, 2 * k, l, ch, threads, 0.5 * static_cast<double>(n) * k * l);
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 20, threads = 2;
  std::vector<std::string> radars;
  std::string scene_path, write_scene, json_path, options_path;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--frames") frames = std::stoi(next());
    else if (a == "--threads") threads = std::stoi(next());
    else if (a == "--radar") radars.push_back(next());
    else if (a == "--scene") scene_path = next();
    else if (a == "--write-scene") write_scene = next();
    else if (a == "--json") json_path = next();
    else if (a == "--options") options_path = next();
    else {
      std::cerr << "usage: r2s2_bench_sim [--frames N] [--threads T] [--radar NAME]... [--scene FILE] [--write-scene FILE] [--json FILE] [--options SIM.json]\n";
      return 2;
    }
  }
  if (radars.empty()) radars = {"paper-16ch", "awr1843-usrr"};
  const std::string tmp = (std::filesystem::temp_directory_path() / ("r2s2_bench_sim_" + std::to_string(::getpid()))).string();
  make_directories(tmp);
  if (!write_scene.empty()) {
    write_text_atomic(write_scene, bench::street_scene_gltf());
    std::cout << "wrote " << write_scene << "\n";
    if (scene_path.empty()) scene_path = write_scene;
  }
  if (scene_path.empty()) {
    scene_path = tmp + "/street.gltf";
    write_text_atomic(scene_path, bench::street_scene_gltf());
  }
  sim::Scene scene = sim::Scene::load(scene_path);
  nlohmann::json report;
  report["scene"] = scene_path;
  report["triangles"] = scene.triangle_count();
  report["objects"] = scene.objects().size();
  report["threads"] = threads;
  report["frames"] = frames;
  report["options"] = options_path.empty() ? "defaults" : options_path;
  std::printf("scene %s: %zu triangles, %zu objects; %d frames per radar, %d threads\n", scene_path.c_str(),
              scene.triangle_count(), scene.objects().size(), frames, threads);
  for (const std::string& name : radars) {
    const std::string path = std::filesystem::exists(name) ? name : std::string(R2S2_SOURCE_DIR) + "/configs/radars/" + name + ".json";
    RadarConfig radar = load_radar_config(path);
    sim::SimOptions opt = options_path.empty() ? sim::SimOptions{} : sim::load_sim_options(options_path);
    const auto t_setup = Clock::now();
    sim::FrameSimulator fs(scene, radar, opt, 1234);
    const double setup_s = seconds_since(t_setup);
    const double rate = radar.waveform.frame_period_s > 0 ? 1.0 / radar.waveform.frame_period_s : 10.0;
    fs.simulate(0, 0.0, threads);  // warm-up (FFT-free, but first-touch allocations)
    double trace_s = 0, synth_s = 0, hw_s = 0, write_s = 0, wall_s = 0, rays = 0, queries = 0, paths = 0, terms = 0, macs = 0;
    const std::clock_t cpu0 = std::clock();
    int groups = 1;
    for (int f = 0; f < frames; ++f) {
      const auto t0 = Clock::now();
      const double t = std::fmod(f / rate, 4.0);
      sim::FrameResult r = fs.simulate(f, t, threads);
      const auto tw = Clock::now();
      write_dataset_frame(tmp, radar, f, r.adc);
      write_text_atomic(dataset_labels_path(tmp, f), r.labels_json);
      write_s += seconds_since(tw);
      wall_s += seconds_since(t0);
      trace_s += r.trace.seconds;
      synth_s += r.synthesis.seconds;
      hw_s += r.hardware_seconds;
      rays += static_cast<double>(r.trace.rays);
      queries += static_cast<double>(r.trace.ray_queries);
      paths += static_cast<double>(r.paths.size());
      terms += static_cast<double>(r.synthesis.expansion_terms);
      macs += r.synthesis.complex_macs;
      groups = std::max(groups, r.synthesis.chirp_groups);
    }
    // Process CPU time per frame: on a shared machine the wall clock also counts time spent waiting for a core.
    const double cpu_per_frame = static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC / frames;
    const int k = std::max(1, static_cast<int>(terms / frames));
    const double gemm = gemm_rate(radar, k, threads);
    const double synth_rate = macs / synth_s;
    nlohmann::json j = {{"radar", radar.name},
                        {"setup_s", setup_s},
                        {"frames_per_s", frames / wall_s},
                        {"ms_per_frame", 1e3 * wall_s / frames},
                        {"cpu_s_per_frame", cpu_per_frame},
                        {"frames_per_s_if_cores_free", threads / cpu_per_frame},
                        {"trace_ms", 1e3 * trace_s / frames},
                        {"synthesis_ms", 1e3 * synth_s / frames},
                        {"hardware_ms", 1e3 * hw_s / frames},
                        {"write_ms", 1e3 * write_s / frames},
                        {"rays_per_frame", rays / frames},
                        {"ray_queries_per_frame", queries / frames},
                        {"rays_per_s", queries / trace_s},
                        {"scatterers_per_frame", paths / frames},
                        {"series_terms_per_frame", terms / frames},
                        {"chirp_groups", groups},
                        {"synthesis_gcmac_per_s", synth_rate / 1e9},
                        {"gemm_gcmac_per_s", gemm / 1e9},
                        {"synthesis_vs_gemm", synth_rate / gemm}};
    report["radars"].push_back(j);
    std::printf(
        "%-14s %6.2f frames/s (%.1f ms: trace %.1f, synthesis %.1f, hardware %.1f, write %.1f)\n"
        "               %.3f CPU s per frame: %.2f frames/s if %d cores were free\n"
        "               %.0f rays + %.0f secondary queries/frame, %.2f Mrays/s; %.0f scatterers/frame, %.0f series terms, "
        "%d chirp group(s)\n"
        "               synthesis %.2f GCMAC/s vs plain GEMM %.2f GCMAC/s (%.0f%% of the arithmetic limit)\n",
        radar.name.c_str(), frames / wall_s, 1e3 * wall_s / frames, 1e3 * trace_s / frames, 1e3 * synth_s / frames,
        1e3 * hw_s / frames, 1e3 * write_s / frames, cpu_per_frame, threads / cpu_per_frame, threads, rays / frames, (queries - rays) / frames, queries / trace_s / 1e6,
        paths / frames, terms / frames, groups, synth_rate / 1e9, gemm / 1e9, 100 * synth_rate / gemm);
  }
  std::filesystem::remove_all(tmp);
  if (!json_path.empty()) write_text_atomic(json_path, report.dump(2) + "\n");
  return 0;
}
