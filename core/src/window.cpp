// FFT windows (window.h): Hann, Hamming, Blackman, Taylor and friends, normalised to unit gain.
#include "r2s2/core/constants.h"
#include "r2s2/core/window.h"

#include <algorithm>
#include <cmath>
#include <complex>

#include "r2s2/core/error.h"
#include "r2s2/core/fft.h"

namespace r2s2 {

namespace {

std::vector<double> cosine_sum(int n, std::initializer_list<double> a) {
  std::vector<double> w(n);
  for (int i = 0; i < n; ++i) {
    double x = 2.0 * kPi * i / n, v = 0.0;
    int k = 0;
    for (double c : a) v += ((k % 2) ? -c : c) * std::cos(k * x), ++k;
    w[i] = v;
  }
  return w;
}

// Taylor window (periodic form): nbar - 1 coefficients F_m from the sidelobe level.
std::vector<double> taylor(int n, double sll_db, int nbar) {
  const double a = std::acosh(std::pow(10.0, sll_db / 20.0)) / kPi;
  const double sigma2 = nbar * nbar / (a * a + (nbar - 0.5) * (nbar - 0.5));
  std::vector<double> f(nbar, 0.0);
  for (int m = 1; m < nbar; ++m) {
    double num = 1.0, den = 1.0;
    for (int i = 1; i < nbar; ++i) {
      num *= 1.0 - (m * m / sigma2) / (a * a + (i - 0.5) * (i - 0.5));
      if (i != m) den *= 1.0 - static_cast<double>(m * m) / (i * i);
    }
    f[m] = ((m % 2) ? 1.0 : -1.0) * num / (2.0 * den);
  }
  std::vector<double> w(n);
  for (int i = 0; i < n; ++i) {
    double x = (i - 0.5 * n + 0.5) / n;
    double v = 1.0;
    for (int m = 1; m < nbar; ++m) v += 2.0 * f[m] * std::cos(2.0 * kPi * m * x);
    w[i] = v;
  }
  return w;
}

// Dolph-Chebyshev window: equiripple sidelobes at sll_db, from its frequency response by an inverse DFT.
std::vector<double> chebyshev(int n, double sll_db) {
  if (n == 1) return {1.0};
  const double r = std::pow(10.0, sll_db / 20.0);
  const int order = n - 1;
  const double x0 = std::cosh(std::acosh(r) / order);
  auto cheb = [order](double x) {
    if (std::abs(x) <= 1.0) return std::cos(order * std::acos(x));
    double v = std::cosh(order * std::acosh(std::abs(x)));
    return (x < 0 && (order % 2)) ? -v : v;
  };
  std::vector<std::complex<double>> spec(n);
  for (int k = 0; k < n; ++k) {
    double v = cheb(x0 * std::cos(kPi * k / n));
    // Linear phase of a length-n symmetric window centred at (n-1)/2; T_{n-1} carries the sign for k > n/2.
    // v times a unit phasor, not std::polar(v, .): polar requires a magnitude >= 0 and v is signed.
    spec[k] = v * std::polar(1.0, -kPi * k * (n - 1) / static_cast<double>(n));
  }
  std::vector<double> w(n, 0.0);
  for (int i = 0; i < n; ++i) {
    std::complex<double> s = 0;
    for (int k = 0; k < n; ++k) s += spec[k] * std::polar(1.0, 2.0 * kPi * k * i / n);
    w[i] = s.real();
  }
  double mx = *std::max_element(w.begin(), w.end());
  for (double& v : w) v /= mx;
  return w;
}
}  // namespace

WindowSpec parse_window(const std::string& text) {
  WindowSpec s;
  std::string name = text, rest;
  auto colon = text.find(':');
  if (colon != std::string::npos) {
    name = text.substr(0, colon);
    rest = text.substr(colon + 1);
  }
  if (name == "rect" || name == "rectangular" || name == "none") s.kind = WindowKind::Rectangular;
  else if (name == "hann" || name == "hanning") s.kind = WindowKind::Hann;
  else if (name == "hamming") s.kind = WindowKind::Hamming;
  else if (name == "blackman") s.kind = WindowKind::Blackman;
  else if (name == "blackman-harris" || name == "blackmanharris") s.kind = WindowKind::BlackmanHarris;
  else if (name == "taylor") s.kind = WindowKind::Taylor;
  else if (name == "chebyshev" || name == "chebwin") s.kind = WindowKind::Chebyshev;
  else
    throw Error("window '" + text + "': unknown (use rect, hann, hamming, blackman, blackman-harris, taylor[:SLL[:NBAR]], chebyshev[:SLL])");
  if (!rest.empty()) {
    if (s.kind != WindowKind::Taylor && s.kind != WindowKind::Chebyshev)
      throw Error("window '" + text + "': only taylor and chebyshev take parameters");
    try {
      std::size_t pos = 0;
      s.sidelobe_db = std::stod(rest, &pos);
      if (pos < rest.size()) {
        if (rest[pos] != ':' || s.kind != WindowKind::Taylor) throw std::invalid_argument("extra");
        s.taylor_nbar = std::stoi(rest.substr(pos + 1));
      }
    } catch (const std::exception&) {
      throw Error("window '" + text + "': malformed parameters");
    }
    if (!(s.sidelobe_db > 0)) throw Error("window '" + text + "': sidelobe level must be positive dB");
    if (s.taylor_nbar < 2) throw Error("window '" + text + "': Taylor nbar must be at least 2");
  }
  return s;
}

std::string window_name(const WindowSpec& s) {
  switch (s.kind) {
    case WindowKind::Rectangular: return "rect";
    case WindowKind::Hann: return "hann";
    case WindowKind::Hamming: return "hamming";
    case WindowKind::Blackman: return "blackman";
    case WindowKind::BlackmanHarris: return "blackman-harris";
    case WindowKind::Taylor: return "taylor:" + std::to_string(static_cast<int>(s.sidelobe_db ? s.sidelobe_db : 35)) + ":" + std::to_string(s.taylor_nbar);
    case WindowKind::Chebyshev: return "chebyshev:" + std::to_string(static_cast<int>(s.sidelobe_db ? s.sidelobe_db : 60));
  }
  return "?";
}

std::vector<float> make_window(const WindowSpec& spec, int n, bool normalise) {
  if (n <= 0) throw Error("window: length must be positive (got " + std::to_string(n) + ")");
  std::vector<double> w;
  switch (spec.kind) {
    case WindowKind::Rectangular: w.assign(n, 1.0); break;
    case WindowKind::Hann: w = cosine_sum(n, {0.5, 0.5}); break;
    case WindowKind::Hamming: w = cosine_sum(n, {0.54, 0.46}); break;
    case WindowKind::Blackman: w = cosine_sum(n, {0.42, 0.5, 0.08}); break;
    case WindowKind::BlackmanHarris: w = cosine_sum(n, {0.35875, 0.48829, 0.14128, 0.01168}); break;
    case WindowKind::Taylor: w = taylor(n, spec.sidelobe_db > 0 ? spec.sidelobe_db : 35.0, spec.taylor_nbar); break;
    case WindowKind::Chebyshev: w = chebyshev(n, spec.sidelobe_db > 0 ? spec.sidelobe_db : 60.0); break;
  }
  double mean = 0.0;
  for (double v : w) mean += v;
  mean /= n;
  std::vector<float> out(n);
  for (int i = 0; i < n; ++i) out[i] = static_cast<float>(normalise ? w[i] / mean : w[i]);
  return out;
}

double measured_peak_sidelobe_db(const std::vector<float>& window) {
  const int pad = 64;
  const int n = static_cast<int>(window.size()) * pad;
  std::vector<cfloat> buf(n, cfloat(0, 0)), out(n);
  for (std::size_t i = 0; i < window.size(); ++i) buf[i] = window[i];
  FftLayout l;
  l.n = n;
  fft_c2c(buf.data(), out.data(), l);
  std::vector<double> mag(n / 2 + 1);
  for (int k = 0; k <= n / 2; ++k) mag[k] = std::abs(out[k]);
  // Walk down the main lobe to its first null, then take the largest value beyond it.
  int k = 1;
  while (k < n / 2 && mag[k + 1] < mag[k]) ++k;
  double side = 0.0;
  for (int j = k; j <= n / 2; ++j) side = std::max(side, mag[j]);
  return 20.0 * std::log10(side / mag[0]);
}

}  // namespace r2s2
