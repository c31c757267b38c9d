// Exact beat-signal synthesis as complex GEMMs (docs/sim.md, "Synthesis").
//
// For path k and virtual channel (Tx slot s, Rx r), with a = (L - d)/c, b = (dL/dt)/c, d = p_tx.dep + p_rx.arr,
// the phase over chirp start t_c and fast time t_f is 2 pi (f0 tau + S tau t_f), tau = a + b (t_c + t_f):
//   f0 a + f0 b t_c + f0 b t_f + S a t_f + S b t_c t_f + S b t_f^2.
// Around the centre (t_g, t_m) of a chirp group and of the ADC window, t_c = t_g + h_g x, t_f = t_m + h_f y:
//   fast part  A[n,k] = exp(j 2 pi ((f0 b + S a + S b t_g) t_f + S b t_f^2))
//   slow part  B[k,l] = amp_k exp(j 2 pi (f0 a + f0 b t_c + S b t_m (t_c - t_g)))
//   coupling   exp(j theta_k x y), theta_k = 2 pi S b h_g h_f
//              = J0(theta x) + 2 sum_m j^m Jm(theta x) Tm(y)      (Jacobi-Anger; Tm Chebyshev, Jm Bessel)
// so each (channel, chirp group) block of the cube is one matrix product [Tm(y) A] [eps_m j^m Jm(theta x) B]
// over the (path, order) pairs. The orders are chosen per path so the truncation error stays below
// tolerance; the Chebyshev form needs about one term fewer than a Taylor series in x y.
#include <chrono>
#include <cmath>

#include "eigen_native.h"
#include "r2s2/core/constants.h"
#include "r2s2/core/error.h"
#include "r2s2/core/parallel.h"
#include "r2s2/sim/synthesis.h"

namespace r2s2::sim {

namespace {

constexpr int kMaxOrder = 40;  // the group split keeps orders far below this

using MatrixXcf = Eigen::Matrix<std::complex<float>, Eigen::Dynamic, Eigen::Dynamic>;
using MatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic>;
using ArrayXXd = Eigen::Array<double, Eigen::Dynamic, Eigen::Dynamic>;
using ArrayXXf = Eigen::Array<float, Eigen::Dynamic, Eigen::Dynamic>;

// exp(j 2 pi phase) for phases in cycles, evaluated in float after exact range reduction in double. Adding
// and subtracting 1.5 * 2^52 rounds to the nearest integer in vector registers (|cycles| < 2^51).
template <class Cycles>
void unit_phasors(const Cycles& cycles, ArrayXXf& re, ArrayXXf& im) {
  constexpr double kRound = 6755399441055744.0;
  const ArrayXXf angle = (kTwoPi * (cycles - ((cycles + kRound) - kRound))).template cast<float>();
  re = angle.cos();
  im = angle.sin();
}

// exp(j 2 pi (start_k + step_k i)) for i in [0, n) and paths k in [0, kb): n x kb (paths in columns) or
// kb x n. Split i = 16 q + r: the phasor is exp(j 2 pi (start + 16 q step)) exp(j 2 pi r step), so each path
// needs n/16 + 16 sine-cosine pairs (phases reduced exactly in double) and one complex product per entry.
constexpr int kSplit = 16;
void linear_phasors(const Eigen::ArrayXd& start, const Eigen::ArrayXd& step, Eigen::Index kb, int n, bool paths_in_rows,
                    ArrayXXf& re, ArrayXXf& im) {
  const int nq = (n + kSplit - 1) / kSplit;
  ArrayXXd hc(nq, kb), lc(kSplit, kb);
  for (int q = 0; q < nq; ++q) hc.row(q) = (start.head(kb) + (kSplit * q) * step.head(kb)).transpose();
  for (int r = 0; r < kSplit; ++r) lc.row(r) = (r * step.head(kb)).transpose();
  ArrayXXf hr, hi, lr, li;
  unit_phasors(hc, hr, hi);
  unit_phasors(lc, lr, li);
  if (!paths_in_rows) {
    re.resize(n, kb);
    im.resize(n, kb);
    // Column k is contiguous: 16-sample runs of lo(., k) scaled by hi(q, k).
    for (Eigen::Index k = 0; k < kb; ++k) {
      const float* lrk = &lr(0, k);
      const float* lik = &li(0, k);
      float* rek = &re(0, k);
      float* imk = &im(0, k);
      for (int q = 0; q < nq; ++q) {
        const float a = hr(q, k), b = hi(q, k);
        const int m = std::min(kSplit, n - kSplit * q);
        float* ro = rek + kSplit * q;
        float* io = imk + kSplit * q;
        for (int r = 0; r < m; ++r) {
          ro[r] = lrk[r] * a - lik[r] * b;
          io[r] = lrk[r] * b + lik[r] * a;
        }
      }
    }
  } else {
    const ArrayXXf hrt = hr.transpose(), hit = hi.transpose(), lrt = lr.transpose(), lit = li.transpose();
    re.resize(kb, n);
    im.resize(kb, n);
    for (int q = 0; q < nq; ++q) {
      const int m = std::min(kSplit, n - kSplit * q);
      re.middleCols(kSplit * q, m) = lrt.leftCols(m).colwise() * hrt.col(q) - lit.leftCols(m).colwise() * hit.col(q);
      im.middleCols(kSplit * q, m) = lrt.leftCols(m).colwise() * hit.col(q) + lit.leftCols(m).colwise() * hrt.col(q);
    }
  }
}

// Smallest order M whose truncation error is below allowed / |amp|. With |Jm(z)| <= h^m / m!, h = |z|/2,
// the dropped terms 2 sum_{m>M} |Jm| are at most 2 h^(M+1) / (M+1)! / (1 - h / (M+2)) (a geometric tail).
int series_order(double theta, double amplitude, double relative_tol, double absolute_tol) {
  if (theta == 0.0 || amplitude == 0.0) return 0;
  const double allowed = std::max(relative_tol * amplitude, absolute_tol) / amplitude;
  const double h = 0.5 * std::abs(theta);
  double lead = h;  // h^(M+1)/(M+1)! for M = 0
  for (int m = 0; m < kMaxOrder; ++m) {
    if (h < m + 2 && 2 * lead / (1 - h / (m + 2)) <= allowed) return m;
    lead *= h / (m + 2);
  }
  return kMaxOrder;
}

// Bessel functions J_0..J_M of z (any shape) by their power series, in double: for |z| <= 4 the series
// converges to double precision within 20 terms.
void bessel_series(const ArrayXXd& z, int max_order, std::vector<ArrayXXf>& out) {
  out.resize(static_cast<std::size_t>(max_order) + 1);
  const ArrayXXd h = 0.5 * z, h2 = h * h;
  ArrayXXd lead = ArrayXXd::Ones(z.rows(), z.cols());  // h^m / m!
  for (int m = 0; m <= max_order; ++m) {
    if (m > 0) lead = lead * h / m;
    ArrayXXd term = lead, sum = lead;
    for (int s = 1; s <= 20; ++s) {
      term = -term * h2 / (static_cast<double>(s) * (s + m));
      sum += term;
    }
    out[static_cast<std::size_t>(m)] = sum.cast<float>();
  }
}

struct Group {
  int l0 = 0, l1 = 0;     // loops [l0, l1)
  double centre = 0;      // t_g
  double half_span = 0;   // h_g
};

void check_synthesis_inputs(const std::vector<Path>& paths, const SynthesisOptions& opt) {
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
}

// What every thread of synthesize() shares: the waveform's timing, the chirp groups and the order in which
// the paths are visited.
struct SynthesisPlan {
  const RadarConfig* radar = nullptr;
  const std::vector<Path>* paths = nullptr;
  int N = 0, L = 0;                 // samples per chirp, chirp loops
  int ntx = 0, nrx = 0, channels = 0;
  double f0 = 0, S = 0;             // start frequency, chirp slope
  double t_chirp = 0, t_loop = 0;
  double h_f = 0, t_mid = 0;        // half width and centre of the ADC window
  double t0 = 0, dt = 0;            // first ADC sample, sample period
  std::size_t K = 0, block = 0;     // paths, paths per block
  bool real_output = false;
  std::vector<Group> groups;
  int G = 1;
  std::vector<int> order;           // per path: series order
  std::vector<std::size_t> visit;   // paths by decreasing series order
  std::size_t terms = 0;            // (path, order) pairs
  Eigen::ArrayXf yf;                // fast-time axis y in [-1, 1]
  std::vector<VirtualChannel> va;
};

// Chirp groups: the fewest whose migration phase stays under max_group_phase_rad for the fastest path.
std::vector<Group> chirp_groups(const SynthesisPlan& pl, const std::vector<Path>& paths, const SynthesisOptions& opt) {
  const int L = pl.L, ntx = pl.ntx;
  const double S = pl.S, c = kSpeedOfLight, t_chirp = pl.t_chirp, t_loop = pl.t_loop, h_f = pl.h_f;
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
  return groups;
}

// Per-path series order (the same for every channel and group: the longest group bounds theta). Paths are
// visited in order of decreasing series order, so in every block the paths needing term m are a prefix.
void plan_series_orders(SynthesisPlan& pl, const std::vector<Path>& paths, const SynthesisOptions& opt) {
  const std::size_t K = pl.K;
  const double S = pl.S, c = kSpeedOfLight, h_f = pl.h_f;
  double max_half = 0;
  for (const Group& g : pl.groups) max_half = std::max(max_half, g.half_span);
  std::vector<int>& order = pl.order;
  order.resize(K);
  for (std::size_t k = 0; k < K; ++k) {
    const double theta = kTwoPi * S * (paths[k].length_rate_mps / c) * max_half * h_f;
    order[k] = series_order(theta, std::abs(paths[k].amplitude_v), opt.relative_tolerance, opt.absolute_tolerance_v);
    pl.terms += static_cast<std::size_t>(order[k] + 1);
  }
  pl.visit.resize(K);
  for (std::size_t k = 0; k < K; ++k) pl.visit[k] = k;
  std::stable_sort(pl.visit.begin(), pl.visit.end(), [&](std::size_t a, std::size_t b) { return order[a] > order[b]; });
}

SynthesisPlan synthesis_plan(const RadarConfig& radar, const std::vector<Path>& paths, const SynthesisOptions& opt) {
  const Waveform& w = radar.waveform;
  SynthesisPlan pl;
  pl.radar = &radar;
  pl.paths = &paths;
  pl.N = w.samples_per_chirp;
  pl.L = w.chirp_loops_per_frame;
  pl.ntx = radar.num_tx_in_order();
  pl.nrx = radar.num_rx();
  pl.channels = radar.num_virtual_channels();
  pl.f0 = w.start_frequency_hz;
  pl.S = w.chirp_slope_hz_per_s;
  pl.t_chirp = radar.chirp_period_s();
  pl.t_loop = radar.loop_period_s();
  pl.h_f = 0.5 * (pl.N - 1) / w.sample_rate_hz;
  pl.t_mid = w.adc_start_time_s + pl.h_f;
  pl.t0 = w.adc_start_time_s;
  pl.dt = 1.0 / w.sample_rate_hz;
  pl.K = paths.size();
  pl.block = static_cast<std::size_t>(opt.block_paths);
  // Real sampling needs only Re(A B) = [Re A, Im A] [Re B; -Im B]: a real GEMM of half the arithmetic.
  pl.real_output = w.sampling == Sampling::Real && !opt.analytic;
  pl.groups = chirp_groups(pl, paths, opt);
  pl.G = static_cast<int>(pl.groups.size());
  plan_series_orders(pl, paths, opt);

  // Fast-time axis.
  const int N = pl.N;
  const double h_f = pl.h_f, t_mid = pl.t_mid;
  Eigen::ArrayXd y(N);
  for (int n = 0; n < N; ++n) y(n) = h_f > 0 ? (w.adc_start_time_s + n / w.sample_rate_hz - t_mid) / h_f : 0.0;
  pl.yf = y.cast<float>();
  pl.va = radar.virtual_array();
  return pl;
}

// One thread's share of the cube: a run of channels [ch0, ch1) that walks the paths block by block. Per block
// it evaluates the channel-independent fast-time factor A0 once per chirp group and the array factors once
// per Tx slot and Rx (A of a channel is their product), then one GEMM per channel and group. The buffers
// live from block to block.
class ChannelRun {
 public:
  ChannelRun(const SynthesisPlan& plan, AdcCube& cube, std::size_t ch0, std::size_t ch1);
  void add_block(std::size_t k0);
  void finish();

 private:
  void load_paths(std::size_t k0);
  void quadratic_phasors();
  void set_coef(const Vec3& pos, bool departure);
  void rx_array_factors();
  void tx_slot_factors();
  void add_channel_group(std::size_t ch, int g);
  void left_term0(std::size_t sg, std::size_t rx);
  void right_term0(const Vec3& ptx, const Vec3& prx, const Group& gr, double tc0, int lg);
  void bessel_table(const Group& gr, double tc0, int lg);
  void series_terms();
  void accumulate(std::size_t ch, int g, const Group& gr, int lg);
  const Path& block_path(Eigen::Index i) const { return paths_[plan_.visit[k0_ + static_cast<std::size_t>(i)]]; }

  const SynthesisPlan& plan_;
  const std::vector<Path>& paths_;
  AdcCube& cube_;
  const std::size_t ch0_, ch1_;
  std::vector<ArrayXXf> as_re, as_im;  // fast-time factor with the Tx array factor, per (slot, group)
  std::vector<ArrayXXf> rx_re, rx_im;  // Rx array factors, per Rx
  ArrayXXf q_re, q_im, cr, ci, br, bi, b0r, b0i;
  ArrayXXd quad;
  MatrixXf left_re, right_re;  // [Re A | Im A] and [Re B; -Im B]
  MatrixXcf left, right;
  std::vector<MatrixXf> acc_re;  // real-output accumulators per (channel, group) of this run
  Eigen::ArrayXd alpha0, beta, lin, c1, c2, coef, start, step;  // per path of the block
  Eigen::ArrayXf theta, amp_re, amp_im;
  // The current block: paths visit[k0, k0 + kb), the paths needing term m (a prefix), GEMM inner size.
  std::size_t k0_ = 0;
  Eigen::Index kb = 0, cols = 0;
  int max_order = 0;
  std::vector<Eigen::Index> prefix;
  double max_quadratic = 0;
  bool quadratic = false;
  std::vector<ArrayXXf> bessel;
  std::size_t bessel_key = static_cast<std::size_t>(-1);  // (slot, group) the table was made for
};

ChannelRun::ChannelRun(const SynthesisPlan& plan, AdcCube& cube, std::size_t ch0, std::size_t ch1)
    : plan_(plan), paths_(*plan.paths), cube_(cube), ch0_(ch0), ch1_(ch1) {
  const std::size_t G = static_cast<std::size_t>(plan.G);
  const Eigen::Index kmax = static_cast<Eigen::Index>(std::min(plan.block, std::max<std::size_t>(plan.K, 1)));
  const std::size_t sg_count = static_cast<std::size_t>(plan.ntx) * G;
  as_re.resize(sg_count);
  as_im.resize(sg_count);
  rx_re.resize(static_cast<std::size_t>(plan.nrx));
  rx_im.resize(static_cast<std::size_t>(plan.nrx));
  if (plan.real_output) {
    acc_re.resize((ch1 - ch0) * G);
    for (std::size_t i = 0; i < acc_re.size(); ++i) {
      const Group& gr = plan.groups[i % G];
      acc_re[i].setZero(plan.N, gr.l1 - gr.l0);
    }
  }
  for (std::size_t ch = ch0; ch < ch1; ++ch) Eigen::Map<MatrixXcf>(cube.plane(ch), plan.N, plan.L).setZero();
  for (Eigen::ArrayXd* a : {&alpha0, &beta, &lin, &c1, &c2, &coef, &start, &step}) a->resize(kmax);
  for (Eigen::ArrayXf* a : {&theta, &amp_re, &amp_im}) a->resize(kmax);
}

void ChannelRun::add_block(std::size_t k0) {
  load_paths(k0);
  if (quadratic) quadratic_phasors();
  rx_array_factors();
  tx_slot_factors();
  bessel_key = static_cast<std::size_t>(-1);
  for (std::size_t ch = ch0_; ch < ch1_; ++ch)
    for (int g = 0; g < plan_.G; ++g) add_channel_group(ch, g);
}

// The block's per-path coefficients, and which paths need each series term.
void ChannelRun::load_paths(std::size_t k0) {
  const int N = plan_.N;
  const double f0 = plan_.f0, S = plan_.S, c = kSpeedOfLight, t_mid = plan_.t_mid, dt = plan_.dt;
  k0_ = k0;
  kb = static_cast<Eigen::Index>(std::min(plan_.block, plan_.K - k0));
  max_order = plan_.order[plan_.visit[k0]];
  prefix.assign(static_cast<std::size_t>(max_order) + 1, 0);
  max_quadratic = 0;
  for (Eigen::Index i = 0; i < kb; ++i) {
    const std::size_t k = plan_.visit[k0 + static_cast<std::size_t>(i)];
    const Path& p = paths_[k];
    const double b = p.length_rate_mps / c;
    alpha0(i) = f0 * b + S * (p.length_m / c);
    beta(i) = S * b;
    lin(i) = f0 * (p.length_m / c);
    c1(i) = f0 * b;
    c2(i) = S * b * t_mid;
    amp_re(i) = static_cast<float>(p.amplitude_v.real());
    amp_im(i) = static_cast<float>(p.amplitude_v.imag());
    max_quadratic = std::max(max_quadratic, std::abs(beta(i)) * (N - 1) * (N - 1) * dt * dt);
    for (int m = 0; m <= plan_.order[k]; ++m) prefix[static_cast<std::size_t>(m)] = i + 1;
  }
  cols = 0;
  for (Eigen::Index n_m : prefix) cols += n_m;
  quadratic = max_quadratic > 0;
}

// Fast-time phase, cycles: (F + coef) t_f + beta t_f^2 with t_f = t0 + n dt, which is linear in n up to the
// quadratic remainder beta n^2 dt^2 (a few milliradians at most; exact below 5 mrad by its Taylor polynomial
// to second order, else by sine and cosine).
void ChannelRun::quadratic_phasors() {
  const int N = plan_.N;
  const double dt = plan_.dt;
  quad.resize(N, kb);
  for (int n = 0; n < N; ++n) quad.row(n) = (beta.head(kb) * (static_cast<double>(n) * n * dt * dt)).transpose();
  if (kTwoPi * max_quadratic < 5e-3) {
    const ArrayXXf ph = (kTwoPi * quad).cast<float>();
    q_re = 1.0f - 0.5f * ph * ph;
    q_im = ph;
  } else {
    unit_phasors(quad, q_re, q_im);
  }
}

// coef = -S (pos . u) / c per path of the block, u its departure or arrival direction.
void ChannelRun::set_coef(const Vec3& pos, bool departure) {
  const double S = plan_.S, c = kSpeedOfLight;
  for (Eigen::Index i = 0; i < kb; ++i) {
    const Path& p = block_path(i);
    const Vec3& u = departure ? p.departure : p.arrival;
    coef(i) = -S * (pos[0] * u[0] + pos[1] * u[1] + pos[2] * u[2]) / c;
  }
}

// Rx array factors exp(j 2 pi coef t_f), coef = -S (p_rx . arrival) / c.
void ChannelRun::rx_array_factors() {
  const RadarConfig& radar = *plan_.radar;
  for (int r = 0; r < plan_.nrx; ++r) {
    set_coef(radar.array.rx_positions_m[r], false);
    start.head(kb) = coef.head(kb) * plan_.t0;
    step.head(kb) = coef.head(kb) * plan_.dt;
    linear_phasors(start, step, kb, plan_.N, false, rx_re[static_cast<std::size_t>(r)], rx_im[static_cast<std::size_t>(r)]);
  }
}

// Per Tx slot and group: exp(j 2 pi ((f0 b + S L/c + S b t_g - S (p_tx . departure)/c) t_f + beta t_f^2)).
void ChannelRun::tx_slot_factors() {
  const RadarConfig& radar = *plan_.radar;
  const int G = plan_.G;
  const double t0 = plan_.t0, dt = plan_.dt;
  for (int s = 0; s < plan_.ntx; ++s) {
    set_coef(radar.array.tx_positions_m[radar.array.tdm_tx_order[s]], true);
    for (int g = 0; g < G; ++g) {
      const double tg = plan_.groups[static_cast<std::size_t>(g)].centre;
      const Eigen::ArrayXd F = alpha0.head(kb) + beta.head(kb) * tg + coef.head(kb);
      start.head(kb) = F * t0 + beta.head(kb) * t0 * t0;
      step.head(kb) = (F + 2 * beta.head(kb) * t0) * dt;
      const std::size_t sg = static_cast<std::size_t>(s) * static_cast<std::size_t>(G) + static_cast<std::size_t>(g);
      linear_phasors(start, step, kb, plan_.N, false, as_re[sg], as_im[sg]);
      if (quadratic) {
        const ArrayXXf re = as_re[sg] * q_re - as_im[sg] * q_im;
        as_im[sg] = as_re[sg] * q_im + as_im[sg] * q_re;
        as_re[sg] = re;
      }
    }
  }
}

// The block's contribution to one channel and chirp group: [Tm(y) A] [eps_m j^m Jm(theta x) B] over the
// (path, order) pairs.
void ChannelRun::add_channel_group(std::size_t ch, int g) {
  const RadarConfig& radar = *plan_.radar;
  const VirtualChannel& vc = plan_.va[ch];
  const std::size_t slot = static_cast<std::size_t>(vc.tdm_slot), rx = static_cast<std::size_t>(vc.rx);
  const Group& gr = plan_.groups[static_cast<std::size_t>(g)];
  const int lg = gr.l1 - gr.l0;
  const double tc0 = gr.l0 * plan_.t_loop + static_cast<double>(slot) * plan_.t_chirp;
  const std::size_t sg = slot * static_cast<std::size_t>(plan_.G) + static_cast<std::size_t>(g);
  left_term0(sg, rx);
  right_term0(radar.array.tx_positions_m[vc.tx], radar.array.rx_positions_m[vc.rx], gr, tc0, lg);
  br.resize(cols, lg);
  bi.resize(cols, lg);
  if (max_order == 0) {
    br.topRows(kb) = b0r;
    bi.topRows(kb) = b0i;
  } else {
    // The Bessel table depends on the Tx slot only, so channels of one slot share it.
    if (bessel_key != sg) {
      bessel_table(gr, tc0, lg);
      bessel_key = sg;
    }
    series_terms();
  }
  accumulate(ch, g, gr, lg);
}

// Left term 0: (slot factor) x (Rx factor), real parts in [0, cols), imaginary in [cols, 2 cols).
void ChannelRun::left_term0(std::size_t sg, std::size_t rx) {
  left_re.resize(plan_.N, 2 * cols);
  const ArrayXXf& ar = as_re[sg];
  const ArrayXXf& ai = as_im[sg];
  const ArrayXXf& er = rx_re[rx];
  const ArrayXXf& ei = rx_im[rx];
  left_re.leftCols(kb).array() = ar * er - ai * ei;
  left_re.middleCols(cols, kb).array() = ar * ei + ai * er;
}

// Right term 0: B0 = amp exp(j 2 pi (f0 (L - d)/c + f0 b t_c + S b t_m (t_c - t_g))), linear in the loop.
void ChannelRun::right_term0(const Vec3& ptx, const Vec3& prx, const Group& gr, double tc0, int lg) {
  const double f0 = plan_.f0, c = kSpeedOfLight, t_loop = plan_.t_loop;
  for (Eigen::Index i = 0; i < kb; ++i) {
    const Path& p = block_path(i);
    const double carrier = lin(i) - f0 * (ptx[0] * p.departure[0] + ptx[1] * p.departure[1] + ptx[2] * p.departure[2] +
                                          prx[0] * p.arrival[0] + prx[1] * p.arrival[1] + prx[2] * p.arrival[2]) / c;
    start(i) = carrier + c1(i) * tc0 + c2(i) * (tc0 - gr.centre);
    step(i) = (c1(i) + c2(i)) * t_loop;
  }
  linear_phasors(start, step, kb, lg, true, cr, ci);
  b0r = cr.colwise() * amp_re.head(kb) - ci.colwise() * amp_im.head(kb);
  b0i = cr.colwise() * amp_im.head(kb) + ci.colwise() * amp_re.head(kb);
}

// J_m(theta x) for the group's loops x in [-1, 1] and m up to the block's order.
void ChannelRun::bessel_table(const Group& gr, double tc0, int lg) {
  Eigen::ArrayXf xf(lg);
  for (int l = 0; l < lg; ++l)
    xf(l) = static_cast<float>(gr.half_span > 0 ? (tc0 + l * plan_.t_loop - gr.centre) / gr.half_span : 0.0);
  for (Eigen::Index i = 0; i < kb; ++i) theta(i) = static_cast<float>(kTwoPi * beta(i) * gr.half_span * plan_.h_f);
  const ArrayXXd z = (theta.head(kb).cast<double>().matrix() * xf.cast<double>().matrix().transpose()).array();
  bessel_series(z, max_order, bessel);
}

// Series terms: left T_m(y) A by the Chebyshev recurrence T_m = 2 y T_(m-1) - T_(m-2); right
// eps_m j^m J_m(theta x) B0.
void ChannelRun::series_terms() {
  const Eigen::ArrayXf& yf = plan_.yf;
  br.topRows(kb) = bessel[0] * b0r;
  bi.topRows(kb) = bessel[0] * b0i;
  Eigen::Index prev2 = 0, prev = 0, at = kb;
  for (int m = 1; m <= max_order; ++m) {
    const Eigen::Index n_m = prefix[static_cast<std::size_t>(m)];
    for (Eigen::Index part : {Eigen::Index(0), cols}) {
      if (m == 1)
        left_re.middleCols(part + at, n_m) = left_re.middleCols(part + prev, n_m).array().colwise() * yf;
      else
        left_re.middleCols(part + at, n_m) =
            2.0f * (left_re.middleCols(part + prev, n_m).array().colwise() * yf) - left_re.middleCols(part + prev2, n_m).array();
    }
    const ArrayXXf coeff = 2.0f * bessel[static_cast<std::size_t>(m)].topRows(n_m);
    // j^m cycles through 1, j, -1, -j: (re, im) -> (re, im), (-im, re), (-re, -im), (im, -re).
    switch (m % 4) {
      case 0: br.middleRows(at, n_m) = coeff * b0r.topRows(n_m); bi.middleRows(at, n_m) = coeff * b0i.topRows(n_m); break;
      case 1: br.middleRows(at, n_m) = -coeff * b0i.topRows(n_m); bi.middleRows(at, n_m) = coeff * b0r.topRows(n_m); break;
      case 2: br.middleRows(at, n_m) = -coeff * b0r.topRows(n_m); bi.middleRows(at, n_m) = -coeff * b0i.topRows(n_m); break;
      default: br.middleRows(at, n_m) = coeff * b0i.topRows(n_m); bi.middleRows(at, n_m) = -coeff * b0r.topRows(n_m); break;
    }
    prev2 = prev;
    prev = at;
    at += n_m;
  }
}

// The GEMM: into the real accumulator, or straight into the cube for complex output.
void ChannelRun::accumulate(std::size_t ch, int g, const Group& gr, int lg) {
  const int N = plan_.N;
  if (plan_.real_output) {
    right_re.resize(2 * cols, lg);
    right_re.topRows(cols) = br.matrix();
    right_re.bottomRows(cols) = -bi.matrix();
    acc_re[(ch - ch0_) * static_cast<std::size_t>(plan_.G) + static_cast<std::size_t>(g)].noalias() += left_re * right_re;
  } else {
    left.resize(N, cols);
    right.resize(cols, lg);
    left.real() = left_re.leftCols(cols);
    left.imag() = left_re.rightCols(cols);
    right.real() = br.matrix();
    right.imag() = bi.matrix();
    Eigen::Map<MatrixXcf> out(cube_.plane(ch) + static_cast<std::size_t>(gr.l0) * N, N, lg);
    out.noalias() += left * right;
  }
}

// Real output: the accumulators become the real parts of the cube.
void ChannelRun::finish() {
  if (!plan_.real_output) return;
  const int N = plan_.N, G = plan_.G;
  for (std::size_t ch = ch0_; ch < ch1_; ++ch)
    for (int g = 0; g < G; ++g) {
      const Group& gr = plan_.groups[static_cast<std::size_t>(g)];
      Eigen::Map<MatrixXcf> out(cube_.plane(ch) + static_cast<std::size_t>(gr.l0) * N, N, gr.l1 - gr.l0);
      out.real() = acc_re[(ch - ch0_) * static_cast<std::size_t>(G) + static_cast<std::size_t>(g)];
    }
}

}  // namespace

AdcCube synthesize(const RadarConfig& radar, const std::vector<Path>& paths, const SynthesisOptions& opt,
                   SynthesisSummary* summary) {
  const auto t_start = std::chrono::steady_clock::now();
  radar.validate();
  check_synthesis_inputs(paths, opt);
  const SynthesisPlan plan = synthesis_plan(radar, paths, opt);
  AdcCube cube(static_cast<std::size_t>(plan.channels), static_cast<std::size_t>(plan.L), static_cast<std::size_t>(plan.N));

  // Each thread takes a run of channels. Every channel sums the same blocks in the same order whatever the
  // split, so results do not depend on the thread count.
  parallel_for(static_cast<std::size_t>(plan.channels), opt.threads, [&](std::size_t ch0, std::size_t ch1) {
    ChannelRun run(plan, cube, ch0, ch1);
    for (std::size_t k0 = 0; k0 < plan.K; k0 += plan.block) run.add_block(k0);
    run.finish();
  });

  if (summary) {
    summary->paths = plan.K;
    summary->expansion_terms = plan.terms;
    summary->chirp_groups = plan.G;
    // Real output: 2 real MACs per term and sample against 4 for a complex MAC.
    summary->complex_macs = static_cast<double>(plan.terms) * plan.N * plan.L * plan.channels * (plan.real_output ? 0.5 : 1.0);
    summary->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  }
  return cube;
}

}  // namespace r2s2::sim
