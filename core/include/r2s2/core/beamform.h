#pragma once
// Angle processing: FFT beamforming over the azimuth ULA, Bartlett and Capon spectra on any array geometry,
// MUSIC and ESPRIT with forward-backward spatial smoothing on the ULA.
//
// Steering vector (docs/conventions.md): a_n(u) = exp(-j 2 pi (p_n . u) / lambda), p_n the virtual element
// position, u the unit vector toward the target, lambda = RadarConfig::wavelength_m(). Every spectrum and map
// here is ordered by increasing azimuth. Angles are radians, positive toward +X; steering is at elevation 0.
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/radar_config.h"
#include "r2s2/core/window.h"

namespace r2s2 {

enum class BeamformerKind { Fft, Bartlett, Capon, Music, Esprit };

// "fft", "bartlett", "capon", "music", "esprit"; anything else throws r2s2::Error.
BeamformerKind parse_beamformer(const std::string& text);
std::string beamformer_name(BeamformerKind kind);

struct BeamformOptions {
  int azimuth_bins = 64;                 // FFT: zero-padded FFT length (raised to the ULA length if shorter);
                                         // other kinds: points of the uniform angle grid over the FOV. Default 64
  WindowSpec window{WindowKind::Hann};   // taper across the aperture, FFT and Bartlett only; applied
                                         // symmetrically so no element gets zero weight. Default Hann
  double diagonal_loading = 1e-2;        // Capon/MUSIC/ESPRIT: loading added to the covariance diagonal, relative
                                         // to its trace / size (dimensionless, >= 0). Default 1e-2
  int subarray = 0;                      // MUSIC/ESPRIT spatial-smoothing subarray length in elements
                                         // (2..ULA length); 0 = round(2/3 of the ULA). Default 0
  int sources = 0;                       // MUSIC/ESPRIT model order (< subarray); 0 = estimate by MDL. Default 0
  int threads = 0;                       // worker threads (>= 0); 0 = all cores. Default 0
};

// Throws r2s2::Error naming the option when a value is out of range or inconsistent with the radar's ULA
// (only the options the kind uses are checked against the ULA).
void validate_beamform_options(const BeamformOptions& options, const RadarConfig& radar, BeamformerKind kind);

// Number of output azimuth bins of fft_beamform / range_azimuth_map(Fft): max(azimuth_bins, ULA length).
int fft_azimuth_bins(const RadarConfig& radar, const BeamformOptions& options);

// sin(azimuth) of each FFT output bin k of `bins`: (k - bins/2) lambda / (bins d), d the ULA spacing.
// Values beyond [-1, 1] occur for spacings below lambda/2 and correspond to no direction.
std::vector<double> fft_sine_axis(const RadarConfig& radar, int bins);

// Azimuth (radians, increasing) of the output bins of each kind. FFT (and ESPRIT, whose map is the FFT map):
// asin of fft_sine_axis; bins with |sin| > 1 are marked NaN. Bartlett, Capon, MUSIC: azimuth_bins points
// uniformly spaced from -FOV/2 to +FOV/2 inclusive (FOV = antenna.azimuth_fov_deg, capped at 180 deg).
std::vector<double> azimuth_axis_rad(const RadarConfig& radar, BeamformerKind kind, const BeamformOptions& options);

// The ULA channels of a range-Doppler cube, in increasing x: (ULA element, range, Doppler).
RangeDopplerCube extract_ula(const RangeDopplerCube& rd, const RadarConfig& radar);

// FFT beamforming over the radar's azimuth ULA (RadarConfig::azimuth_ula()): tapered, zero-padded to
// fft_azimuth_bins(), one batched FFT per block of range bins, multithreaded.
// Input rd: (virtual channels, range, Doppler); output (range, Doppler, azimuth bin), increasing azimuth.
// Scale: a unit plane wave on every element reads ULA-length at its bin (taper has unit mean).
RdaCube fft_beamform(const RangeDopplerCube& rd, const RadarConfig& radar, const BeamformOptions& options);
// Same, writing into `out` (reshaped only when its shape differs), so a per-frame loop allocates nothing.
// When `range_azimuth` is given it also receives range_azimuth_power(out), computed block by block while
// the beams are still in cache (same values, no second pass over the cube).
void fft_beamform_into(const RangeDopplerCube& rd, const RadarConfig& radar, const BeamformOptions& options,
                       RdaCube& out, RangeAzimuthMap* range_azimuth = nullptr);

// Non-coherent range-azimuth power map: sum over Doppler of |RDA|^2, shape (range, azimuth bins).
RangeAzimuthMap range_azimuth_power(const RdaCube& rda, int threads = 0);

// Range-azimuth map of any kind, shape (range, azimuth_axis_rad().size()); snapshots = the Doppler bins of
// each range bin.
//   Fft:      range_azimuth_power(fft_beamform()).
//   Bartlett: all virtual channels, steering from their actual positions: sum_d |(w a)^H x_d|^2, w the
//             aperture taper (same scale as the FFT map on a ULA).
//   Capon:    all virtual channels: D N^2 / (a^H R^-1 a), R = (1/D) sum_d x_d x_d^H + loading; scaled so a
//             lone strong source reads as in an untapered Bartlett map.
//   Music:    ULA, forward-backward smoothed covariance, pseudospectrum (a^H a) / (a^H E_n E_n^H a) times the
//             mean element power summed over Doppler, so empty range bins stay at their noise level
//             (a detection map, not a power estimate).
//   Esprit:   the FFT map (ESPRIT yields discrete angles only).
RangeAzimuthMap range_azimuth_map(const RangeDopplerCube& rd, const RadarConfig& radar, BeamformerKind kind,
                                  const BeamformOptions& options);

// Single-snapshot angle estimation at one range-Doppler cell. `cell` holds all virtual channels' values
// (the radar's channel order). Returns up to max_targets azimuths in radians, strongest first:
//   Fft:      local maxima of the tapered zero-padded ULA spectrum, parabolic interpolation on log power.
//   Bartlett, Capon: local maxima of the spectrum on a fine grid over the FOV (at least 16 points per
//             element), refined by golden-section search.
//   Music:    the same on the FB-smoothed pseudospectrum; at most the model order (MDL, at least 1) peaks,
//             ordered by least-squares fitted power.
//   Esprit:   FB-smoothed TLS ESPRIT; model order from options.sources or MDL (at least 1), ordered by
//             least-squares fitted power. Directions with |sin| > 1 are dropped.
// Fewer (or no) angles come back when the spectrum has fewer peaks, e.g. for an all-zero cell.
std::vector<double> estimate_azimuths(const std::vector<cfloat>& cell, const RadarConfig& radar, BeamformerKind kind,
                                      const BeamformOptions& options, int max_targets = 1);

// Model order of a Hermitian covariance by the minimum description length (Wax-Kailath), from its eigenvalues
// (any order, all >= 0) and the number of snapshots it was averaged over. Returns 0..size-1.
int mdl_source_count(std::vector<double> eigenvalues, double snapshots);

// Plain FFT over the channel axis, for metrics and the trainer: in (channels, R, D) -> out (bins, R, D) with
// bins = max(channels, nfft), no window, unnormalised, centred (bin bins/2 is broadside) and ordered by
// increasing azimuth: for a ULA of spacing d, bin k is sin(az) = (k - bins/2) lambda / (bins d).
Array3<cfloat> channel_fft(const Array3<cfloat>& ula_rd, int nfft, int threads = 0);

}  // namespace r2s2
