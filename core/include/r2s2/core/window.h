#pragma once
// Tapering windows for range, Doppler and angle FFTs.
#include <string>
#include <vector>

namespace r2s2 {

enum class WindowKind { Rectangular, Hann, Hamming, Blackman, BlackmanHarris, Taylor, Chebyshev };

struct WindowSpec {
  WindowKind kind = WindowKind::Hann;
  double sidelobe_db = 0.0;  // dB below the main lobe, Taylor and Chebyshev; 0 = default (Taylor 35, Chebyshev 60)
  int taylor_nbar = 4;       // number of nearly constant sidelobes, Taylor only
};

// Parses "hann", "hamming", "blackman", "blackman-harris", "rect", "taylor[:SLL[:NBAR]]", "chebyshev[:SLL]".
WindowSpec parse_window(const std::string& text);
std::string window_name(const WindowSpec& spec);

// Symmetric-in-the-DFT-sense (periodic) window of length n. With coherent_gain_normalised the mean is 1,
// so a tone of amplitude A peaks at A * n after an unnormalised FFT whatever the window.
std::vector<float> make_window(const WindowSpec& spec, int n, bool coherent_gain_normalised = true);

// Peak sidelobe level of the window's spectrum in dB relative to the main lobe (measured, zero-padded 64x).
double measured_peak_sidelobe_db(const std::vector<float>& window);

}  // namespace r2s2
