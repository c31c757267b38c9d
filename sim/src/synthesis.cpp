// Exact beat-signal synthesis as complex GEMMs (docs/sim.md, "Synthesis").
//
// For path k and virtual channel (Tx slot s, Rx r), with a = (L - d)/c, b = (dL/dt)/c, d = p_tx.dep + p_rx.arr,
// the phase over chirp start t_c and fast time t_f is 2 pi (f0 tau + S tau t_f), tau = a + b (t_c + t_f):
//   f0 a + f0 b t_c + f0 b t_f + S a t_f + S b t_c t_f + S b t_f^2.
// Around the centre (t_g, t_m) of a chirp group and of the ADC window, t_c = t_g + h_g x, t_f = t_m + h_f y:
//   fast part  A[n,k] = exp(j 2 pi ((f0 b + S a + S b t_g) t_f + S b t_f^2))
//   slow part  B[k,l] = amp_k exp(j 2 pi (f0 a + f0 b t_c + S b t_m (t_c - t_g)))
//   coupling   exp(j theta_k x y), theta_k = 2 pi S b h_g h_f  =  sum_m (j theta_k x)^m y^m / m!
// so each (channel, chirp group) block of the cube is one matrix product [y^m A] [(j theta x)^m / m! B] over
// the (path, order) pairs. The orders are chosen per path so the truncation error stays below tolerance.
#include <chrono>
#include <cmath>

#include "eigen_native.h"
#include "r2s2/core/error.h"
#include "r2s2/core/parallel.h"
#include "r2s2/sim/synthesis.h"

namespace r2s2::sim {

namespace {

constexpr double kTwoPi = 6.283185307179586476925;
constexpr int kMaxOrder = 40;  // the group split keeps orders far below this

using MatrixXcf = Eigen::Matrix<std::complex<float>, Eigen::Dynamic, Eigen::Dynamic>;
using MatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic>;
using ArrayXXd = Eigen::Array<double, Eigen::Dynamic, Eigen::Dynamic>;
using ArrayXXf = Eigen::Array<float, Eigen::Dynamic, Eigen::Dynamic>;

// exp(j 2 pi phase) for phases in cycles, evaluated in float after exact range reduction in double.
void unit_phasors(const ArrayXXd& cycles, ArrayXXf& re, ArrayXXf& im) {
  ArrayXXf angle = (kTwoPi * (cycles - cycles.round())).cast<float>();
  re = angle.cos();
  im = angle.sin();
}

// Smallest order M with error(theta, M) = theta^(M+1) / (M+1)! <= allowed / |amp|.
int series_order(double theta, double amplitude, double relative_tol, double absolute_tol) {
  if (theta == 0.0 || amplitude == 0.0) return 0;
  const double allowed = std::max(relative_tol * amplitude, absolute_tol) / amplitude;
  double term = std::abs(theta);  // theta^(M+1)/(M+1)! for M = 0
  for (int m = 0; m < kMaxOrder; ++m) {
    if (term <= allowed) return m;
    term *= std::abs(theta) / (m + 2);
  }
  return kMaxOrder;
}

struct Group {
  int l0 = 0, l1 = 0;     // loops [l0, l1)
  double centre = 0;      // t_g
  double half_span = 0;   // h_g
};

}  // namespace

AdcCube synthesize(const RadarConfig& radar, const std::vector<Path>& paths, const SynthesisOptions& opt,
                   SynthesisSummary* summary) {
  const auto t_start = std::chrono::steady_clock::now();
  radar.validate();
  if (!(opt.relative_tolerance > 0) || !(opt.absolute_tolerance_v >= 0))
    throw Error("synthesis: tolerances must be positive (relative) and non-negative (absolute)");
  if (!(opt.max_group_phase_rad > 0)) throw Error("synthesis: max_group_phase_rad must be positive");
  if (opt.block_paths < 1) throw Error("synthesis: block_paths must be at least 1");
  for (std::size_t k = 0; k < paths.size(); ++k) {
    const Path& p = paths[k];
    if (!std::isfinite(p.length_m) || !std::isfinite(p.length_rate_mps) || !std::isfinite(p.amplitude_v.real()) ||
        !std::isfinite(p.amplitude_v.imag()))
      throw Error("synthesis: path " + std::to_string(k) + " has a non-finite length, rate or amplitude");
  }
  const Waveform& w = radar.waveform;
  const int N = w.samples_per_chirp, L = w.chirp_loops_per_frame, ntx = radar.num_tx_in_order(), nrx = radar.num_rx();
  const int channels = radar.num_virtual_channels();
  const double f0 = w.start_frequency_hz, S = w.chirp_slope_hz_per_s, c = kSpeedOfLight;
  const double t_chirp = radar.chirp_period_s(), t_loop = radar.loop_period_s();
  const double h_f = 0.5 * (N - 1) / w.sample_rate_hz, t_mid = w.adc_start_time_s + h_f;
  AdcCube cube(static_cast<std::size_t>(channels), static_cast<std::size_t>(L), static_cast<std::size_t>(N));
  const std::size_t K = paths.size();

  // Chirp groups: the fewest whose migration phase stays under max_group_phase_rad for the fastest path.
  double max_rate = 0;
  for (const Path& p : paths)
    if (std::abs(p.amplitude_v) > 0) max_rate = std::max(max_rate, std::abs(p.length_rate_mps));
  auto half_span = [&](int loops) { return 0.5 * ((loops - 1) * t_loop + (ntx - 1) * t_chirp); };
  int G = 1;
  while (G < L && kTwoPi * S * (max_rate / c) * half_span((L + G - 1) / G) * h_f > opt.max_group_phase_rad) ++G;
  std::vector<Group> groups;
  for (int g = 0; g < G; ++g) {
    Group gr;
    gr.l0 = static_cast<int>(static_cast<long long>(g) * L / G);
    gr.l1 = static_cast<int>(static_cast<long long>(g + 1) * L / G);
    gr.centre = 0.5 * ((gr.l0 + gr.l1 - 1) * t_loop + (ntx - 1) * t_chirp);
    gr.half_span = half_span(gr.l1 - gr.l0);
    groups.push_back(gr);
  }

  // Per-path series order (the same for every channel and group: the longest group bounds theta).
  double max_half = 0;
  for (const Group& g : groups) max_half = std::max(max_half, g.half_span);
  std::vector<int> order(K);
  std::size_t terms = 0;
  for (std::size_t k = 0; k < K; ++k) {
    const double theta = kTwoPi * S * (paths[k].length_rate_mps / c) * max_half * h_f;
    order[k] = series_order(theta, std::abs(paths[k].amplitude_v), opt.relative_tolerance, opt.absolute_tolerance_v);
    terms += static_cast<std::size_t>(order[k] + 1);
  }

  // Fast-time axes.
  Eigen::ArrayXd tf(N), tf2(N), y(N);
  for (int n = 0; n < N; ++n) {
    tf(n) = w.adc_start_time_s + n / w.sample_rate_hz;
    tf2(n) = tf(n) * tf(n);
    y(n) = h_f > 0 ? (tf(n) - t_mid) / h_f : 0.0;
  }
  const Eigen::VectorXcf ycol = y.cast<std::complex<float>>().matrix();
  const auto va = radar.virtual_array();
  const std::size_t tasks = static_cast<std::size_t>(channels) * static_cast<std::size_t>(G);
  const std::size_t block = static_cast<std::size_t>(opt.block_paths);

  parallel_for(tasks, opt.threads, [&](std::size_t task0, std::size_t task1) {
    MatrixXcf left, right;
    for (std::size_t task = task0; task < task1; ++task) {
      const int ch = static_cast<int>(task / static_cast<std::size_t>(G));
      const Group& gr = groups[task % static_cast<std::size_t>(G)];
      const int lg = gr.l1 - gr.l0;
      const Vec3& ptx = radar.array.tx_positions_m[va[ch].tx];
      const Vec3& prx = radar.array.rx_positions_m[va[ch].rx];
      const int slot = va[ch].tdm_slot;
      Eigen::ArrayXd tc(lg), x(lg);
      for (int l = 0; l < lg; ++l) {
        tc(l) = (gr.l0 + l) * t_loop + slot * t_chirp;
        x(l) = gr.half_span > 0 ? (tc(l) - gr.centre) / gr.half_span : 0.0;
      }
      const Eigen::RowVectorXcf xrow = x.cast<std::complex<float>>().matrix().transpose();
      Eigen::Map<MatrixXcf> out(cube.plane(static_cast<std::size_t>(ch)) + static_cast<std::size_t>(gr.l0) * N, N, lg);
      out.setZero();
      for (std::size_t k0 = 0; k0 < K; k0 += block) {
        const std::size_t kb = std::min(block, K - k0);
        // Per-path coefficients (cycles per second of t_f, per second^2, and the slow-time terms).
        Eigen::ArrayXd alpha(kb), beta(kb), c0(kb), c1(kb), c2(kb), theta(kb);
        std::size_t cols = 0;
        for (std::size_t i = 0; i < kb; ++i) {
          const Path& p = paths[k0 + i];
          const double d = ptx[0] * p.departure[0] + ptx[1] * p.departure[1] + ptx[2] * p.departure[2] +
                           prx[0] * p.arrival[0] + prx[1] * p.arrival[1] + prx[2] * p.arrival[2];
          const double a = (p.length_m - d) / c, b = p.length_rate_mps / c;
          alpha(i) = f0 * b + S * a + S * b * gr.centre;
          beta(i) = S * b;
          c0(i) = f0 * a;
          c1(i) = f0 * b;
          c2(i) = S * b * t_mid;
          theta(i) = kTwoPi * S * b * gr.half_span * h_f;
          cols += static_cast<std::size_t>(order[k0 + i] + 1);
        }
        // Fast-time factors A (N x kb) and slow-time factors B (kb x lg).
        ArrayXXd fast_cycles = (tf.matrix() * alpha.matrix().transpose() + tf2.matrix() * beta.matrix().transpose()).array();
        ArrayXXd slow_cycles = (c0.matrix() * Eigen::RowVectorXd::Ones(lg) + c1.matrix() * tc.matrix().transpose() +
                                c2.matrix() * (tc - gr.centre).matrix().transpose())
                                   .array();
        ArrayXXf fre, fim, sre, sim;
        unit_phasors(fast_cycles, fre, fim);
        unit_phasors(slow_cycles, sre, sim);
        left.resize(N, static_cast<Eigen::Index>(cols));
        right.resize(static_cast<Eigen::Index>(cols), lg);
        Eigen::Index col = 0;
        for (std::size_t i = 0; i < kb; ++i) {
          const std::complex<float> amp(static_cast<float>(paths[k0 + i].amplitude_v.real()),
                                        static_cast<float>(paths[k0 + i].amplitude_v.imag()));
          const Eigen::Index ii = static_cast<Eigen::Index>(i);
          left.col(col).real() = fre.col(ii).matrix();
          left.col(col).imag() = fim.col(ii).matrix();
          right.row(col).real() = sre.row(ii).matrix();
          right.row(col).imag() = sim.row(ii).matrix();
          right.row(col) *= amp;
          // Series terms: left y^m A, right (j theta x)^m / m! B.
          for (int m = 1; m <= order[k0 + i]; ++m, ++col) {
            left.col(col + 1) = left.col(col).cwiseProduct(ycol);
            const std::complex<float> step(0.0f, static_cast<float>(theta(ii) / m));
            right.row(col + 1) = (step * right.row(col)).cwiseProduct(xrow);
          }
          ++col;
        }
        out.noalias() += left * right;
      }
    }
  });

  if (radar.waveform.sampling == Sampling::Real && !opt.analytic)
    for (std::size_t i = 0; i < cube.size(); ++i) cube.data()[i] = cfloat(cube.data()[i].real(), 0.0f);
  if (summary) {
    summary->paths = K;
    summary->expansion_terms = terms;
    summary->chirp_groups = G;
    summary->complex_macs = static_cast<double>(terms) * N * L * channels;
    summary->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  }
  (void)nrx;
  return cube;
}

}  // namespace r2s2::sim
