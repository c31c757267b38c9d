// bench/core: frames per second of the full per-frame chain (range FFT, Doppler FFT, TDM compensation, FFT
// beamforming, range-azimuth map, CA-CFAR) and of FFTW alone doing the same transforms. Writes the cube, the
// C++ range-Doppler result and the chain parameters so bench/core/numpy_chain.py can time and check NumPy.
#include <chrono>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "r2s2/core/fft.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/npy.h"
#include "r2s2/core/parallel.h"
#include "r2s2/core/pipeline.h"
#include "r2s2/core/point_targets.h"

using namespace r2s2;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

template <class F>
double rate(F&& f, double min_seconds) {
  f();  // warm-up: plans, page faults
  int n = 0;
  auto t0 = Clock::now();
  do {
    f();
    ++n;
  } while (seconds_since(t0) < min_seconds);
  return n / seconds_since(t0);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::cerr << "usage: bench_core RADAR.json OUT_DIR THREADS [SECONDS]\n";
    return 2;
  }
  const RadarConfig cfg = load_radar_config(argv[1]);
  const std::string out = argv[2];
  const int threads = std::stoi(argv[3]);
  const double secs = argc > 4 ? std::stod(argv[4]) : 3.0;
  make_directories(out);

  PointTargetCubeOptions po;
  po.noise_power = 1e-3;
  AdcCube cube = point_target_cube(cfg, demo_point_targets(cfg), po);
  if (cfg.waveform.sampling == Sampling::Real) write_real_cube_npy(out + "/cube.npy", cube);
  else write_cube_npy(out + "/cube.npy", cube);

  ProcessOptions o;
  o.threads = threads;
  o.beamformer = BeamformerKind::Fft;
  FrameProcessor proc(cfg, o);
  RangeDopplerProcessor rdp(cfg, [&] {
    RangeDopplerOptions r = o.range_doppler;
    r.threads = threads;
    return r;
  }());
  // The NumPy reference implements compensation but not the per-cell alias test (core tdm.h), so its
  // comparison cube is made without disambiguation; the timed chain below keeps the default (with it).
  {
    RangeDopplerOptions r = o.range_doppler;
    r.threads = threads;
    r.disambiguate_tdm = false;
    write_cube_npy(out + "/rd.npy", RangeDopplerProcessor(cfg, r).process(cube));
  }

  // Full chain, without the bird's-eye resampling and detection angle estimation extras beyond FFT.
  // A streaming loop: the cubes and maps are reused from frame to frame.
  RangeDopplerCube rd = rdp.process(cube);
  RdaCube beams;
  RangeAzimuthMap ra;
  BeamformOptions bo = o.beamform;
  bo.threads = threads;
  CfarOptions co = o.detection.cfar;
  co.looks = cfg.num_virtual_channels();
  co.threads = threads;
  const double chain_fps = rate(
      [&] {
        rdp.process_into(cube, rd);
        fft_beamform_into(rd, cfg, bo, beams, &ra);
        CfarResult det = cfar_2d(range_doppler_power(rd, threads), co);
        (void)det;
      },
      secs);

  // Per-stage times (same threads), so a regression can be traced to its stage.
  Array2<float> power;
  const double t_rd = 1.0 / rate([&] { rdp.process_into(cube, rd); }, secs / 4);
  const double t_bf = 1.0 / rate([&] { fft_beamform_into(rd, cfg, bo, beams); }, secs / 4);
  const double t_ra = 1.0 / rate([&] { fft_beamform_into(rd, cfg, bo, beams, &ra); }, secs / 4) - t_bf;
  const double t_pw = 1.0 / rate([&] { power = range_doppler_power(rd, threads); }, secs / 4);
  const double t_cf = 1.0 / rate([&] { (void)cfar_2d(power, co); }, secs / 4);

  // FFTW alone: the same batched transforms on ready buffers, one channel per thread chunk.
  const int C = cfg.num_virtual_channels(), M = cfg.waveform.chirp_loops_per_frame, S = cfg.waveform.samples_per_chirp;
  const bool real = cfg.waveform.sampling == Sampling::Real;
  const int spec_len = real ? S / 2 + 1 : S, R = cfg.range_bins();
  const int ula = static_cast<int>(cfg.azimuth_ula().channels.size()), nb = o.beamform.azimuth_bins;
  std::vector<float, AlignedAllocator<float>> rin(static_cast<std::size_t>(C) * M * S, 0.5f);
  std::vector<cfloat, AlignedAllocator<cfloat>> spec(static_cast<std::size_t>(C) * M * spec_len, cfloat(0.5f, 0.1f));
  std::vector<cfloat, AlignedAllocator<cfloat>> rdbuf(static_cast<std::size_t>(C) * R * M);
  std::vector<cfloat, AlignedAllocator<cfloat>> beam_in(static_cast<std::size_t>(nb) * R * M, cfloat(0.1f, 0.2f)),
      beam_out(beam_in.size());
  const double fftw_fps = rate(
      [&] {
        parallel_for(static_cast<std::size_t>(C), threads, [&](std::size_t c0, std::size_t c1) {
          for (std::size_t c = c0; c < c1; ++c) {
            FftLayout rl;
            rl.n = S;
            rl.howmany = M;
            rl.in_dist = S;
            rl.out_dist = spec_len;
            if (real) fft_r2c(rin.data() + c * M * S, spec.data() + c * M * spec_len, rl);
            else fft_c2c(spec.data() + c * M * spec_len, spec.data() + c * M * spec_len, rl);
            FftLayout dl;
            dl.n = M;
            dl.howmany = R;
            dl.in_stride = spec_len;
            dl.in_dist = 1;
            dl.out_stride = 1;
            dl.out_dist = M;
            fft_c2c(spec.data() + c * M * spec_len, rdbuf.data() + c * R * M, dl);
          }
        });
        // Beamforming FFTs in FFTW's best layout: one contiguous, zero-padded transform per cell.
        const std::size_t cells = static_cast<std::size_t>(R) * M;
        parallel_for(cells, threads, [&](std::size_t a0, std::size_t a1) {
          FftLayout bl;
          bl.n = nb;
          bl.howmany = static_cast<int>(a1 - a0);
          bl.in_dist = nb;
          bl.out_dist = nb;
          fft_c2c(beam_in.data() + a0 * nb, beam_out.data() + a0 * nb, bl);
        });
      },
      secs);

  nlohmann::json meta;
  meta["real"] = real;
  meta["loop_period_s"] = cfg.loop_period_s();
  meta["chirp_period_s"] = cfg.chirp_period_s();
  std::vector<int> slots;
  for (const auto& v : cfg.virtual_array()) slots.push_back(v.tdm_slot);
  meta["tdm_slots"] = slots;
  meta["ula"] = cfg.azimuth_ula().channels;
  meta["azimuth_bins"] = nb;
  meta["guard"] = {o.detection.cfar.guard_range, o.detection.cfar.guard_doppler};
  meta["train"] = {o.detection.cfar.train_range, o.detection.cfar.train_doppler};
  meta["alpha"] = 10.0;
  write_text_atomic(out + "/meta.json", meta.dump(1));
  nlohmann::json result = {{"radar", cfg.name}, {"threads", threads}, {"chain_fps", chain_fps}, {"fftw_only_fps", fftw_fps},
                           {"ula_channels", ula},
                           {"stage_ms",
                            {{"range_doppler", 1e3 * t_rd},
                             {"beamform", 1e3 * t_bf},
                             {"range_azimuth_fused", 1e3 * t_ra},
                             {"rd_power", 1e3 * t_pw},
                             {"cfar", 1e3 * t_cf}}}};
  std::cout << result.dump() << std::endl;
  return 0;
}
