#include "r2s2/core/baselines.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>

#include "r2s2/core/error.h"
#include "r2s2/core/parallel.h"

namespace r2s2 {

ReconstructionMethod parse_reconstruction(const std::string& name) {
  if (name == "zero_fill") return ReconstructionMethod::ZeroFill;
  if (name == "linear") return ReconstructionMethod::Linear;
  if (name == "cubic") return ReconstructionMethod::Cubic;
  if (name == "burg") return ReconstructionMethod::Burg;
  throw Error("reconstruction method: unknown name '" + name + "' (expected zero_fill, linear, cubic or burg)");
}

std::string reconstruction_name(ReconstructionMethod method) {
  switch (method) {
    case ReconstructionMethod::ZeroFill: return "zero_fill";
    case ReconstructionMethod::Linear: return "linear";
    case ReconstructionMethod::Cubic: return "cubic";
    case ReconstructionMethod::Burg: return "burg";
  }
  throw Error("reconstruction method: invalid enum value");
}

namespace {

using Index = std::ptrdiff_t;

// Piecewise-linear value at x through knots (t, y), extrapolated from the two outermost knots on each side.
double linear_value(const std::vector<double>& t, const std::vector<double>& y, double x) {
  const std::size_t k = t.size();
  if (k == 1) return y[0];
  std::size_t i = 0;  // interval [t[i], t[i+1]] used (end intervals extend beyond the knots)
  while (i + 2 < k && x > t[i + 1]) ++i;
  const double u = (x - t[i]) / (t[i + 1] - t[i]);
  return (1.0 - u) * y[i] + u * y[i + 1];
}

// Natural cubic spline through knots (t, y), continued linearly with the end slopes beyond the end knots.
double cubic_value(const std::vector<double>& t, const std::vector<double>& y, double x) {
  const std::size_t k = t.size();
  if (k <= 2) return linear_value(t, y, x);
  // Second derivatives m at the knots: m[0] = m[k-1] = 0, tridiagonal system for the rest (Thomas algorithm;
  // diagonally dominant, no pivoting needed).
  std::vector<double> m(k, 0.0), diag(k, 0.0), rhs(k, 0.0);
  for (std::size_t i = 1; i + 1 < k; ++i) {
    const double h0 = t[i] - t[i - 1], h1 = t[i + 1] - t[i];
    diag[i] = 2.0 * (h0 + h1);
    rhs[i] = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
  }
  for (std::size_t i = 2; i + 1 < k; ++i) {  // forward elimination; sub-diagonal of row i is h_{i-1}
    const double w = (t[i] - t[i - 1]) / diag[i - 1];
    diag[i] -= w * (t[i] - t[i - 1]);
    rhs[i] -= w * rhs[i - 1];
  }
  for (std::size_t i = k - 2; i >= 1; --i) {
    m[i] = (rhs[i] - (t[i + 1] - t[i]) * m[i + 1]) / diag[i];
    if (i == 1) break;
  }
  if (x < t[0]) {
    const double h = t[1] - t[0];
    const double slope = (y[1] - y[0]) / h - h * (2.0 * m[0] + m[1]) / 6.0;
    return y[0] + slope * (x - t[0]);
  }
  if (x > t[k - 1]) {
    const double h = t[k - 1] - t[k - 2];
    const double slope = (y[k - 1] - y[k - 2]) / h + h * (m[k - 2] + 2.0 * m[k - 1]) / 6.0;
    return y[k - 1] + slope * (x - t[k - 1]);
  }
  std::size_t i = 0;
  while (i + 2 < k && x > t[i + 1]) ++i;
  const double h = t[i + 1] - t[i], a = t[i + 1] - x, b = x - t[i];
  return (a * y[i] + b * y[i + 1]) / h + ((a * a * a - h * h * a) * m[i] + (b * b * b - h * h * b) * m[i + 1]) / (6.0 * h);
}

// Per-thread scratch for the Burg kernel, sized once per chunk so the per-cell loop never allocates.
struct Workspace {
  explicit Workspace(std::size_t n)
      : x(n), f(n), b(n), fwd(n), bwd(n), a(n + 1), a_prev(n + 1), fwd_ok(n), bwd_ok(n) {}
  std::vector<cdouble> x, f, b, fwd, bwd, a, a_prev;
  std::vector<char> fwd_ok, bwd_ok;
};

struct Run {
  Index start = 0, length = 0;
};

// Everything that depends only on the known pattern, computed once; fill() is then the per-cell kernel.
class ChannelFiller {
 public:
  ChannelFiller(const std::vector<bool>& known, ReconstructionMethod method, const ReconstructionOptions& options)
      : method_(method), n_(known.size()), min_error_ratio_(options.burg_min_error_ratio) {
    if (n_ == 0) throw Error("reconstruct: the channel vector is empty");
    if (options.burg_order < 0)
      throw Error("reconstruct: burg_order must be >= 0 (0 = automatic), got " + std::to_string(options.burg_order));
    if (!(options.burg_min_error_ratio >= 0.0 && options.burg_min_error_ratio < 1.0))
      throw Error("reconstruct: burg_min_error_ratio must be in [0, 1), got " +
                  std::to_string(options.burg_min_error_ratio));
    for (std::size_t c = 0; c < n_; ++c) (known[c] ? known_ : missing_).push_back(c);
    if (known_.empty() && method != ReconstructionMethod::ZeroFill)
      throw Error("reconstruct: no channel is known; " + reconstruction_name(method) +
                  " needs at least one (only zero_fill works without)");
    Index longest = 0;
    for (std::size_t c = 0; c < n_;) {
      if (!known[c]) {
        ++c;
        continue;
      }
      std::size_t e = c;
      while (e < n_ && known[e]) ++e;
      runs_.push_back({static_cast<Index>(c), static_cast<Index>(e - c)});
      longest = std::max(longest, static_cast<Index>(e - c));
      c = e;
    }
    if (method == ReconstructionMethod::Linear) make_weights(false);
    if (method == ReconstructionMethod::Cubic || method == ReconstructionMethod::Burg) make_weights(true);
    if (method == ReconstructionMethod::Burg) {
      const Index order = options.burg_order > 0 ? options.burg_order : std::min<Index>(4, longest - 1);
      order_ = (order >= 1 && order + 1 <= longest) ? order : 0;  // 0: no run long enough, cubic fallback
      prev_known_.assign(n_, -1);
      next_known_.assign(n_, -1);
      Index last = -1;
      for (std::size_t c = 0; c < n_; ++c) {
        if (known[c]) last = static_cast<Index>(c);
        prev_known_[c] = last;
      }
      last = -1;
      for (std::size_t c = n_; c-- > 0;) {
        if (known[c]) last = static_cast<Index>(c);
        next_known_[c] = last;
      }
    }
  }

  std::size_t size() const { return n_; }
  Index burg_order() const { return order_; }
  const std::vector<std::size_t>& known() const { return known_; }

  // x[c * stride] for c in [0, n): reads known channels, writes missing ones.
  void fill(cfloat* x, std::size_t stride, Workspace& ws) const {
    switch (method_) {
      case ReconstructionMethod::ZeroFill:
        for (std::size_t c : missing_) x[c * stride] = cfloat(0.0f, 0.0f);
        return;
      case ReconstructionMethod::Linear:
      case ReconstructionMethod::Cubic:
        apply_weights(x, stride, ws);
        return;
      case ReconstructionMethod::Burg:
        if (order_ == 0 || !burg(x, stride, ws)) apply_weights(x, stride, ws);
        return;
    }
  }

 private:
  // Linear and cubic interpolation are linear in the data: missing = W * known, W built from unit vectors.
  void make_weights(bool cubic) {
    const std::size_t k = known_.size();
    std::vector<double> t(k), y(k, 0.0);
    for (std::size_t j = 0; j < k; ++j) t[j] = static_cast<double>(known_[j]);
    weights_.assign(missing_.size() * k, 0.0);
    for (std::size_t j = 0; j < k; ++j) {
      y[j] = 1.0;
      for (std::size_t i = 0; i < missing_.size(); ++i) {
        const double x = static_cast<double>(missing_[i]);
        weights_[i * k + j] = cubic ? cubic_value(t, y, x) : linear_value(t, y, x);
      }
      y[j] = 0.0;
    }
  }

  // Known values are gathered once: the channels of one cell lie a plane apart, often a multiple of 4 KiB,
  // so they share a cache set and repeated strided reads would thrash it.
  void apply_weights(cfloat* x, std::size_t stride, Workspace& ws) const {
    const std::size_t k = known_.size();
    for (std::size_t j = 0; j < k; ++j) {
      const cfloat v = x[known_[j] * stride];
      ws.x[j] = cdouble(v.real(), v.imag());
    }
    for (std::size_t i = 0; i < missing_.size(); ++i) {
      const double* w = &weights_[i * k];
      double re = 0.0, im = 0.0;
      for (std::size_t j = 0; j < k; ++j) {
        re += w[j] * ws.x[j].real();
        im += w[j] * ws.x[j].imag();
      }
      x[missing_[i] * stride] = cfloat(static_cast<float>(re), static_cast<float>(im));
    }
  }

  // Burg fit and prediction. Returns false (caller falls back to cubic) when the known runs carry no energy.
  bool burg(cfloat* x, std::size_t stride, Workspace& ws) const {
    for (std::size_t c : known_) {
      const cfloat v = x[c * stride];
      ws.x[c] = cdouble(v.real(), v.imag());
      ws.f[c] = ws.x[c];
      ws.b[c] = ws.x[c];
    }
    std::fill(ws.a.begin(), ws.a.end(), cdouble(0.0, 0.0));
    ws.a[0] = 1.0;
    double first_energy = 0.0;
    Index p = 0;  // order reached
    for (Index m = 1; m <= order_; ++m) {
      // Stage m: f_{m-1}[n] and b_{m-1}[n-1] for n in [start + m, start + length) of every run.
      cdouble num(0.0, 0.0);
      double den = 0.0;
      for (const Run& r : runs_)
        for (Index n = r.start + m; n < r.start + r.length; ++n) {
          num += ws.f[static_cast<std::size_t>(n)] * std::conj(ws.b[static_cast<std::size_t>(n - 1)]);
          den += std::norm(ws.f[static_cast<std::size_t>(n)]) + std::norm(ws.b[static_cast<std::size_t>(n - 1)]);
        }
      if (m == 1) {
        if (den == 0.0) return false;
        first_energy = den;
      } else if (den <= min_error_ratio_ * first_energy) {
        break;  // the order-(m-1) model already predicts the data to rounding precision
      }
      const cdouble k = -2.0 * num / den;  // |k| <= 1 by Cauchy-Schwarz
      // Levinson update of the prediction polynomial a (a[0] = 1).
      std::copy(ws.a.begin(), ws.a.begin() + m + 1, ws.a_prev.begin());
      for (Index i = 1; i < m; ++i)
        ws.a[static_cast<std::size_t>(i)] = ws.a_prev[static_cast<std::size_t>(i)] + k * std::conj(ws.a_prev[static_cast<std::size_t>(m - i)]);
      ws.a[static_cast<std::size_t>(m)] = k;
      // Lattice update, descending n so b[n-1] is still the order-(m-1) value when read.
      for (const Run& r : runs_)
        for (Index n = r.start + r.length - 1; n >= r.start + m; --n) {
          const std::size_t u = static_cast<std::size_t>(n);
          const cdouble fo = ws.f[u], bo = ws.b[u - 1];
          ws.f[u] = fo + k * bo;
          ws.b[u] = bo + std::conj(k) * fo;
        }
      p = m;
    }
    predict(x, stride, ws, p);
    return true;
  }

  // Forward recursion left to right and backward recursion right to left, each through known values where they
  // exist; a prediction exists where its p predecessors (successors) are known or predicted.
  void predict(cfloat* x, std::size_t stride, Workspace& ws, Index p) const {
    const Index n = static_cast<Index>(n_);
    for (std::size_t c = 0; c < n_; ++c) ws.fwd_ok[c] = ws.bwd_ok[c] = 0;
    for (std::size_t c : known_) {
      ws.fwd[c] = ws.bwd[c] = ws.x[c];
      ws.fwd_ok[c] = ws.bwd_ok[c] = 1;
    }
    for (std::size_t c : missing_) {  // ascending
      const Index i = static_cast<Index>(c);
      if (i < p) continue;
      cdouble s(0.0, 0.0);
      bool ok = true;
      for (Index q = 1; q <= p; ++q) {
        const std::size_t j = static_cast<std::size_t>(i - q);
        if (!ws.fwd_ok[j]) {
          ok = false;
          break;
        }
        s -= ws.a[static_cast<std::size_t>(q)] * ws.fwd[j];
      }
      if (!ok) continue;
      ws.fwd[c] = s;
      ws.fwd_ok[c] = 1;
    }
    for (std::size_t idx = missing_.size(); idx-- > 0;) {  // descending
      const std::size_t c = missing_[idx];
      const Index i = static_cast<Index>(c);
      if (i + p > n - 1) continue;
      cdouble s(0.0, 0.0);
      bool ok = true;
      for (Index q = 1; q <= p; ++q) {
        const std::size_t j = static_cast<std::size_t>(i + q);
        if (!ws.bwd_ok[j]) {
          ok = false;
          break;
        }
        s -= std::conj(ws.a[static_cast<std::size_t>(q)]) * ws.bwd[j];
      }
      if (!ok) continue;
      ws.bwd[c] = s;
      ws.bwd_ok[c] = 1;
    }
    for (std::size_t c : missing_) {
      cdouble v;
      if (ws.fwd_ok[c] && ws.bwd_ok[c]) {
        // Both exist only between known channels: trust each side in proportion to its closeness.
        const double df = static_cast<double>(static_cast<Index>(c) - prev_known_[c]);
        const double db = static_cast<double>(next_known_[c] - static_cast<Index>(c));
        v = (db * ws.fwd[c] + df * ws.bwd[c]) / (df + db);
      } else if (ws.fwd_ok[c]) {
        v = ws.fwd[c];
      } else {
        v = ws.bwd[c];  // always exists here: the longest run (>= p + 1 channels) seeds both recursions
      }
      x[c * stride] = cfloat(static_cast<float>(v.real()), static_cast<float>(v.imag()));
    }
  }

  ReconstructionMethod method_;
  std::size_t n_;
  double min_error_ratio_;
  std::vector<std::size_t> known_, missing_;
  std::vector<Run> runs_;
  std::vector<double> weights_;  // (missing, known) row-major
  Index order_ = 0;
  std::vector<Index> prev_known_, next_known_;  // nearest known channel at or before / at or after, -1 if none
};

// Checked before anything is written, so a bad input leaves the data unchanged. dopplers = 0 for a vector.
void check_known_finite(const cfloat* x, std::size_t stride, std::size_t cells, std::size_t dopplers,
                        const ChannelFiller& filler) {
  for (std::size_t c : filler.known()) {
    const cfloat* p = x + c * stride;
    for (std::size_t i = 0; i < cells; ++i)
      if (!std::isfinite(p[i].real()) || !std::isfinite(p[i].imag()))
        throw Error("reconstruct: known channel " + std::to_string(c) + " holds NaN/Inf" +
                    (dopplers ? " at (range " + std::to_string(i / dopplers) + ", Doppler " +
                                    std::to_string(i % dopplers) + ")"
                              : std::string()));
  }
}

void check_known_size(const std::vector<bool>& known, std::size_t channels) {
  if (known.size() != channels)
    throw Error("reconstruct: known has " + std::to_string(known.size()) + " entries but the data has " +
                std::to_string(channels) + " channels");
}

}  // namespace

void reconstruct_channels(Array3<cfloat>& cube, const std::vector<bool>& known, ReconstructionMethod method,
                          const ReconstructionOptions& options) {
  check_known_size(known, cube.dim(0));
  const ChannelFiller filler(known, method, options);
  const std::size_t cells = cube.dim(1) * cube.dim(2);
  check_known_finite(cube.data(), cells, cells, cube.dim(2), filler);
  cfloat* data = cube.data();
  parallel_for(cells, options.threads, [&](std::size_t begin, std::size_t end) {
    Workspace ws(filler.size());
    for (std::size_t cell = begin; cell < end; ++cell) filler.fill(data + cell, cells, ws);
  });
}

void reconstruct_vector(std::vector<cfloat>& x, const std::vector<bool>& known, ReconstructionMethod method,
                        const ReconstructionOptions& options) {
  check_known_size(known, x.size());
  const ChannelFiller filler(known, method, options);
  check_known_finite(x.data(), 1, 1, 0, filler);
  Workspace ws(filler.size());
  filler.fill(x.data(), 1, ws);
}

int burg_model_order(const std::vector<bool>& known, const ReconstructionOptions& options) {
  return static_cast<int>(ChannelFiller(known, ReconstructionMethod::Burg, options).burg_order());
}

}  // namespace r2s2
