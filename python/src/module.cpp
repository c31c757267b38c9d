// The Python extension r2s2._r2s2: the one place that talks to pybind11. Thin over core: the same names,
// units and axis orders as the C++ API (docs/conventions.md). Arrays cross as NumPy arrays: outputs are
// moved into the returned array (no copy); inputs are checked for dtype, rank, shape and finiteness, and a
// C-contiguous complex64 input is viewed in place (Array3::view), anything else copied once. Long calls
// release the GIL.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/baselines.h"
#include "r2s2/core/beamform.h"
#include "r2s2/core/bev.h"
#include "r2s2/core/capture.h"
#include "r2s2/core/ti_import.h"
#include "r2s2/core/cfar.h"
#include "r2s2/core/dataset.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/metrics.h"
#include "r2s2/core/point_targets.h"
#include "r2s2/core/radar_config.h"
#include "r2s2/core/range_doppler.h"
#include "r2s2/core/window.h"
#include "r2s2/pipeline/procedural_dataset.h"
#include "r2s2/scenes/procedural_scene.h"
#include "r2s2/scenes/scene_description.h"
#include "r2s2/sim/sim_options.h"
#include "r2s2/sim/simulator.h"
#include "r2s2/train/config.h"
#include "r2s2/train/data.h"
#include "r2s2/train/partition.h"
#include "r2s2/train/reconstructor.h"

namespace py = pybind11;

namespace r2s2::python {
namespace {

using ComplexArray = py::array_t<std::complex<float>, py::array::c_style>;
using FloatArray = py::array_t<float, py::array::c_style>;

std::string shape_text(const std::vector<py::ssize_t>& shape) {
  std::ostringstream s;
  s << "(";
  for (std::size_t i = 0; i < shape.size(); ++i) s << (i ? ", " : "") << shape[i];
  s << (shape.size() == 1 ? ",)" : ")");
  return s.str();
}

std::string shape_of(const py::array& a) {
  return shape_text(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()));
}

// True when no float is NaN or infinite. Tests the exponent bits as integers so the loop vectorises (a
// floating-point sum would be one serial chain of adds).
bool all_finite(const float* p, std::size_t n) {
  std::uint32_t bad = 0;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t bits;
    std::memcpy(&bits, p + i, sizeof bits);
    bad |= static_cast<std::uint32_t>((bits & 0x7f800000u) == 0x7f800000u);
  }
  return bad == 0;
}

// One pass over interleaved complex floats: every value finite, and (when asked) every imaginary part zero.
struct ComplexScan {
  bool finite = true, imag_zero = true;
};
ComplexScan scan_complex(const float* p, std::size_t n_complex, bool want_imag_zero) {
  if (!want_imag_zero) return {all_finite(p, 2 * n_complex), true};
  std::uint32_t bad = 0, imag = 0;
  for (std::size_t i = 0; i < n_complex; ++i) {
    std::uint32_t re, im;
    std::memcpy(&re, p + 2 * i, sizeof re);
    std::memcpy(&im, p + 2 * i + 1, sizeof im);
    bad |= static_cast<std::uint32_t>((re & 0x7f800000u) == 0x7f800000u) |
           static_cast<std::uint32_t>((im & 0x7f800000u) == 0x7f800000u);
    imag |= im & 0x7fffffffu;  // -0 counts as zero
  }
  return {bad == 0, imag == 0};
}

[[noreturn]] void throw_imaginary(const char* name, const float* p, std::size_t n_complex, const std::string& radar) {
  std::size_t i = 0;
  while (i + 1 < n_complex && p[2 * i + 1] == 0.0f) ++i;
  throw py::value_error(std::string(name) + ": radar '" + radar + "' samples real, but element " + std::to_string(i) +
                        " has an imaginary part");
}

[[noreturn]] void throw_not_finite(const char* name, const float* p, std::size_t n, std::size_t per_element) {
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(p[i])) throw py::value_error(std::string(name) + ": element " + std::to_string(i / per_element) + " is not finite");
  throw py::value_error(std::string(name) + ": not finite");
}

py::array checked_array(const py::handle& obj, const char* name, const char* expected) {
  if (!py::isinstance<py::array>(obj))
    throw py::value_error(std::string(name) + ": expected a NumPy array " + expected + ", got " +
                          std::string(py::str(py::type::of(obj))));
  return py::reinterpret_borrow<py::array>(obj);
}

void check_shape(const py::array& a, const char* name, const char* expected, const std::vector<py::ssize_t>& want) {
  if (a.ndim() != 3)
    throw py::value_error(std::string(name) + ": expected a 3-D array " + expected + ", got shape " + shape_of(a));
  for (std::size_t i = 0; i < want.size(); ++i)
    if (want[i] >= 0 && a.shape(static_cast<py::ssize_t>(i)) != want[i])
      throw py::value_error(std::string(name) + ": expected shape " + shape_text(want) + " " + expected + ", got " +
                            shape_of(a));
}

bool c_contiguous(const py::array& a) { return (a.flags() & py::array::c_style) != 0; }

// A NumPy argument as a complex64 3-D array; `expected` names the axes for the message. A C-contiguous
// complex64 array is viewed in place (no copy: `obj` must outlive the result); anything else is copied once.
// Either way every element is checked to be finite.
// real_radar (for ADC cubes of a real-sampling radar): complex input must have zero imaginary parts.
Array3<cfloat> to_cube(const py::handle& obj, const char* name, const char* expected,
                       const std::vector<py::ssize_t>& want = {}, bool allow_real = false,
                       const RadarConfig* real_radar = nullptr) {
  py::array a = checked_array(obj, name, expected);
  const bool real_input = allow_real && a.dtype().is(py::dtype::of<float>());  // real samples
  if (!real_input && !a.dtype().is(py::dtype::of<std::complex<float>>()))
    throw py::value_error(std::string(name) + ": expected dtype complex64" + (allow_real ? " (or float32)" : "") + " " +
                          expected + ", got " + std::string(py::str(a.dtype())) + " (convert with .astype(numpy.complex64))");
  check_shape(a, name, expected, want);
  const std::size_t n0 = static_cast<std::size_t>(a.shape(0)), n1 = static_cast<std::size_t>(a.shape(1)),
                    n2 = static_cast<std::size_t>(a.shape(2));
  if (real_input) {
    const FloatArray c = FloatArray::ensure(a);  // C order (a copy only when the input is strided)
    if (!all_finite(c.data(), c.size())) throw_not_finite(name, c.data(), static_cast<std::size_t>(c.size()), 1);
    // Widened into a per-thread buffer kept from call to call: a fresh multi-megabyte allocation per frame
    // cost its page faults every time. The result is a view of it, valid until this thread's next call,
    // which is enough for the ADC cubes that take this path (each is used within the one call).
    thread_local Array3<cfloat> widened;
    if (widened.dim(0) != n0 || widened.dim(1) != n1 || widened.dim(2) != n2) widened = Array3<cfloat>(n0, n1, n2);
    for (std::size_t i = 0; i < widened.size(); ++i) widened.data()[i] = cfloat(c.data()[i], 0.0f);
    return Array3<cfloat>::view(widened.data(), n0, n1, n2);
  }
  const std::size_t n = n0 * n1 * n2;
  auto check = [&](const float* f) {
    const ComplexScan scan = scan_complex(f, n, real_radar != nullptr);
    if (!scan.finite) throw_not_finite(name, f, 2 * n, 2);
    if (!scan.imag_zero) throw_imaginary(name, f, n, real_radar->name);
  };
  if (c_contiguous(a)) {
    auto* p = static_cast<cfloat*>(const_cast<void*>(a.data()));
    check(reinterpret_cast<const float*>(p));
    return Array3<cfloat>::view(p, n0, n1, n2);
  }
  const ComplexArray c = ComplexArray::ensure(a);
  check(reinterpret_cast<const float*>(c.data()));
  Array3<cfloat> out(n0, n1, n2);
  std::copy(c.data(), c.data() + out.size(), out.data());
  return out;
}

// A caller's output array to write into: complex64, C-contiguous, writeable and of shape `want`.
Array3<cfloat> to_output_cube(const py::handle& obj, const char* name, const char* expected,
                              const std::vector<py::ssize_t>& want) {
  py::array a = checked_array(obj, name, expected);
  if (!a.dtype().is(py::dtype::of<std::complex<float>>()))
    throw py::value_error(std::string(name) + ": expected dtype complex64 " + expected + ", got " + std::string(py::str(a.dtype())));
  check_shape(a, name, expected, want);
  if (!c_contiguous(a)) throw py::value_error(std::string(name) + ": must be C-contiguous (numpy.ascontiguousarray)");
  if (!a.writeable()) throw py::value_error(std::string(name) + ": must be writeable");
  return Array3<cfloat>::view(static_cast<cfloat*>(a.mutable_data()), static_cast<std::size_t>(a.shape(0)),
                              static_cast<std::size_t>(a.shape(1)), static_cast<std::size_t>(a.shape(2)));
}

// An ADC cube for `radar`: complex64 or (real samples) float32, of the radar's shape. A real-sampling radar
// records no imaginary part, so a cube that has one is refused rather than silently truncated.
AdcCube to_adc(const py::handle& obj, const RadarConfig& radar) {
  return to_cube(obj, "adc", "(virtual channel, chirp, sample)",
                 {radar.num_virtual_channels(), radar.waveform.chirp_loops_per_frame, radar.waveform.samples_per_chirp},
                 true, radar.waveform.sampling == Sampling::Real ? &radar : nullptr);
}

Array2<float> to_map(const py::handle& obj, const char* name, const char* expected) {
  if (!py::isinstance<py::array>(obj))
    throw py::value_error(std::string(name) + ": expected a NumPy array " + expected);
  const py::array a = py::reinterpret_borrow<py::array>(obj);
  if (!a.dtype().is(py::dtype::of<float>()))
    throw py::value_error(std::string(name) + ": expected dtype float32 " + expected + ", got " + std::string(py::str(a.dtype())));
  if (a.ndim() != 2)
    throw py::value_error(std::string(name) + ": expected a 2-D array " + expected + ", got shape " + shape_of(a));
  const FloatArray c = FloatArray::ensure(a);
  Array2<float> out(static_cast<std::size_t>(a.shape(0)), static_cast<std::size_t>(a.shape(1)));
  std::copy(c.data(), c.data() + out.size(), out.data());
  return out;
}

// A cube as to_cube gives it, but without the finiteness scan, for functions whose output is a reduction
// that any non-finite input element reaches (a power sum, an FFT beamformer): check_output_finite then
// checks the far smaller output instead. Not for functions that could drop or hide a NaN.
Array3<cfloat> to_cube_unscanned(const py::handle& obj, const char* name, const char* expected,
                                 const std::vector<py::ssize_t>& want = {}) {
  py::array a = checked_array(obj, name, expected);
  if (!a.dtype().is(py::dtype::of<std::complex<float>>()) || !c_contiguous(a)) return to_cube(obj, name, expected, want);
  check_shape(a, name, expected, want);
  return Array3<cfloat>::view(static_cast<cfloat*>(const_cast<void*>(a.data())), static_cast<std::size_t>(a.shape(0)),
                              static_cast<std::size_t>(a.shape(1)), static_cast<std::size_t>(a.shape(2)));
}

// The output check that goes with to_cube_unscanned: a non-finite output came from a non-finite input element
// (named, as to_cube names it) or, with every input finite, from float32 overflow.
void check_output_finite(const float* out, std::size_t n, const Array3<cfloat>& in, const char* name) {
  if (all_finite(out, n)) return;
  const auto* f = reinterpret_cast<const float*>(in.data());
  if (!all_finite(f, 2 * in.size())) throw_not_finite(name, f, 2 * in.size(), 2);
  throw py::value_error(std::string(name) + ": its values are so large that the result overflows float32");
}

// Moves a core array into a NumPy array that owns it (no copy).
template <class T>
py::array to_numpy(Array3<T>&& a) {
  // A view of someone else's memory is copied, so the returned array always owns what it shows.
  auto* owner = a.is_view() ? new Array3<T>(static_cast<const Array3<T>&>(a)) : new Array3<T>(std::move(a));
  py::capsule free(owner, [](void* p) { delete static_cast<Array3<T>*>(p); });
  return py::array_t<T>({owner->dim(0), owner->dim(1), owner->dim(2)}, owner->data(), free);
}

template <class T>
py::array to_numpy(Array2<T>&& a) {
  auto* owner = new Array2<T>(std::move(a));
  py::capsule free(owner, [](void* p) { delete static_cast<Array2<T>*>(p); });
  return py::array_t<T>({owner->rows(), owner->cols()}, owner->data(), free);
}

std::vector<bool> to_mask(const std::vector<bool>& known, std::size_t channels, const char* name) {
  if (known.size() != channels)
    throw py::value_error(std::string(name) + ": expected " + std::to_string(channels) + " booleans (one per channel), got " +
                          std::to_string(known.size()));
  return known;
}

RadarConfig preset(const std::string& name) {
  std::stringstream dirs(R2S2_CONFIG_DIRS);
  std::string dir;
  std::string tried;
  while (std::getline(dirs, dir, ':')) {
    const std::string path = dir + "/radars/" + name + ".json";
    if (std::filesystem::is_regular_file(path)) return load_radar_config(path);
    tried += (tried.empty() ? "" : ", ") + path;
  }
  throw Error("radar preset '" + name + "' not found (looked for " + tried + ")");
}

py::dict metrics_dict(const ReconstructionMetrics& m) {
  py::dict d;
  for (const MetricField& f : metric_fields()) d[py::str(f.name)] = m.*(f.value);
  return d;
}

// ---- datasets ----------------------------------------------------------------------------------------------

class Dataset {
 public:
  explicit Dataset(std::string dir) : dir_(std::move(dir)), manifest_(load_dataset_manifest(dir_)) {}
  std::size_t size() const { return manifest_.frames.size(); }
  const DatasetManifest& manifest() const { return manifest_; }
  const std::string& path() const { return dir_; }

  // Frame at position `i` of the manifest (negative counts from the end, as Python lists do).
  py::dict item(py::ssize_t i) const {
    const auto n = static_cast<py::ssize_t>(size());
    if (i < 0) i += n;
    if (i < 0 || i >= n) throw py::index_error("r2s2.Dataset: index out of range (" + std::to_string(n) + " frames)");
    const DatasetFrame& f = manifest_.frames[static_cast<std::size_t>(i)];
    AdcCube adc;
    {
      py::gil_scoped_release release;
      adc = read_dataset_frame(dir_, manifest_, f.index);
    }
    py::dict d;
    d["index"] = f.index;
    d["split"] = split_name(f.split);
    d["group"] = f.group;
    d["time_s"] = f.time_s;
    d["adc"] = to_numpy(std::move(adc));
    d["labels"] = f.has_labels ? py::module_::import("json").attr("loads")(read_text_file(dataset_labels_path(dir_, f.index)))
                               : py::object(py::none());
    return d;
  }

 private:
  std::string dir_;
  DatasetManifest manifest_;
};

}  // namespace

void bind_radar(py::module_& m) {
  py::class_<RadarConfig>(m, "RadarConfig", "The radar description: waveform, array, antenna and hardware (SI units).")
      .def_static("load", &load_radar_config, py::arg("path"), "Reads and validates a radar JSON file.")
      .def_static("from_json", &radar_config_from_json, py::arg("text"), py::arg("source") = "<string>",
                  "Parses radar JSON; `source` names it in error messages.")
      .def_static("preset", &preset, py::arg("name"), "A shipped preset by name (configs/radars/NAME.json), e.g. 'paper-16ch'.")
      .def("to_json", [](const RadarConfig& r) { return radar_config_to_json(r); }, "The radar as JSON text.")
      .def("save", [](const RadarConfig& r, const std::string& path) { save_radar_config(r, path); }, py::arg("path"),
           "Writes the radar JSON atomically.")
      .def("validate", &RadarConfig::validate, "Raises r2s2.Error naming the key when a value is inconsistent.")
      .def_readwrite("name", &RadarConfig::name)
      .def_property_readonly("range_resolution_m", &RadarConfig::range_resolution_m, "m: c / (2 sampled bandwidth)")
      .def_property_readonly("max_range_m", &RadarConfig::max_range_m, "m: the range FFT's span")
      .def_property_readonly("velocity_resolution_mps", &RadarConfig::velocity_resolution_mps, "m/s")
      .def_property_readonly("max_velocity_mps", &RadarConfig::max_velocity_mps, "m/s: the unambiguous half-span")
      .def_property_readonly("wavelength_m", &RadarConfig::wavelength_m, "m, at the centre of the sampled band")
      .def_property_readonly("centre_frequency_hz", &RadarConfig::centre_frequency_hz, "Hz")
      .def_property_readonly("range_bins", &RadarConfig::range_bins, "bins of the range FFT")
      .def_property_readonly("doppler_bins", [](const RadarConfig& r) { return r.waveform.chirp_loops_per_frame; },
                             "bins of the Doppler FFT (chirp loops per frame)")
      .def_property_readonly("samples_per_chirp", [](const RadarConfig& r) { return r.waveform.samples_per_chirp; })
      .def_property_readonly("num_tx", &RadarConfig::num_tx_in_order, "transmitters in TDM order")
      .def_property_readonly("num_rx", &RadarConfig::num_rx)
      .def_property_readonly("num_virtual_channels", &RadarConfig::num_virtual_channels)
      .def_property_readonly("real_sampling", [](const RadarConfig& r) { return r.waveform.sampling == Sampling::Real; })
      .def("azimuth_ula",
           [](const RadarConfig& r) {
             const UniformLine u = r.azimuth_ula();
             return py::make_tuple(u.channels, u.spacing_m);
           },
           "(virtual-channel indices in increasing x, element spacing in m) of the azimuth ULA.")
      .def("__repr__", [](const RadarConfig& r) { return "<r2s2.RadarConfig '" + r.name + "'>"; });
}

RangeDopplerOptions rd_options(const std::string& range_window, const std::string& doppler_window, bool remove_dc,
                               bool remove_static_clutter, bool compensate_tdm, bool disambiguate_tdm, int threads) {
  RangeDopplerOptions o;
  o.range_window = parse_window(range_window);
  o.doppler_window = parse_window(doppler_window);
  o.remove_dc = remove_dc;
  o.remove_static_clutter = remove_static_clutter;
  o.compensate_tdm = compensate_tdm;
  o.disambiguate_tdm = disambiguate_tdm;
  o.threads = threads;
  return o;
}

void bind_chain(py::module_& m) {
  // For frame after frame: windows and FFT plans are made once.
  py::class_<RangeDopplerProcessor>(m, "RangeDopplerProcessor",
                                    "range_doppler for a stream of frames of one radar (set up once).")
      .def(py::init([](const RadarConfig& radar, const std::string& range_window, const std::string& doppler_window,
                       bool remove_dc, bool remove_static_clutter, bool compensate_tdm, bool disambiguate_tdm, int threads) {
             return std::make_unique<RangeDopplerProcessor>(
                 radar, rd_options(range_window, doppler_window, remove_dc, remove_static_clutter, compensate_tdm,
                                   disambiguate_tdm, threads));
           }),
           py::arg("radar"), py::arg("range_window") = "hann", py::arg("doppler_window") = "hann",
           py::arg("remove_dc") = false, py::arg("remove_static_clutter") = false, py::arg("compensate_tdm") = true,
           py::arg("disambiguate_tdm") = true, py::arg("threads") = 0)
      .def(
          "process",
          [](const RangeDopplerProcessor& p, const py::handle& adc, const py::object& out) -> py::object {
            const AdcCube cube = to_adc(adc, p.radar());
            const RadarConfig& radar = p.radar();
            if (!out.is_none()) {
              // Frame after frame into one caller-owned array, as the C++ streaming loop does.
              RangeDopplerCube view = to_output_cube(out, "out", "(virtual channel, range bin, Doppler bin)",
                                                     {radar.num_virtual_channels(), radar.range_bins(),
                                                      radar.waveform.chirp_loops_per_frame});
              py::gil_scoped_release release;
              p.process_into(cube, view);
              return out;
            }
            RangeDopplerCube rd;
            {
              py::gil_scoped_release release;
              rd = p.process(cube);
            }
            return to_numpy(std::move(rd));
          },
          py::arg("adc"), py::arg("out") = py::none(),
          "As r2s2.range_doppler with this processor's radar and options. With out (a complex64 C-contiguous "
          "array of the output's shape) the result is written there and out is returned, with no allocation.");
  m.def(
      "range_doppler",
      [](const py::handle& adc, const RadarConfig& radar, const std::string& range_window, const std::string& doppler_window,
         bool remove_dc, bool remove_static_clutter, bool compensate_tdm, bool disambiguate_tdm, int threads) {
        const RangeDopplerOptions o = rd_options(range_window, doppler_window, remove_dc, remove_static_clutter,
                                                 compensate_tdm, disambiguate_tdm, threads);
        const AdcCube cube = to_adc(adc, radar);
        RangeDopplerCube rd;
        {
          py::gil_scoped_release release;
          rd = RangeDopplerProcessor(radar, o).process(cube);
        }
        return to_numpy(std::move(rd));
      },
      py::arg("adc"), py::arg("radar"), py::arg("range_window") = "hann", py::arg("doppler_window") = "hann",
      py::arg("remove_dc") = false, py::arg("remove_static_clutter") = false, py::arg("compensate_tdm") = true,
      py::arg("disambiguate_tdm") = true, py::arg("threads") = 0,
      "Range and Doppler FFTs of one ADC cube (virtual channel, chirp, sample), complex64, in the radar's channel "
      "order, with TDM compensation and per-cell alias disambiguation. Returns (virtual channel, range bin, Doppler "
      "bin), Doppler fftshifted (zero velocity at bin D/2). Unnormalised FFTs with unit-gain windows.");
  m.def(
      "extract_ula",
      [](const py::handle& rd, const RadarConfig& radar) {
        const RangeDopplerCube cube = to_cube(rd, "rd", "(virtual channel, range, Doppler)", {radar.num_virtual_channels(), -1, -1});
        return to_numpy(extract_ula(cube, radar));
      },
      py::arg("rd"), py::arg("radar"), "The azimuth-ULA channels of a range-Doppler cube: (ULA element, range, Doppler).");
}

void bind_beamforming(py::module_& m) {
  m.def(
      "range_azimuth_map",
      [](const py::handle& rd, const RadarConfig& radar, const std::string& beamformer, int azimuth_bins, int threads) {
        const BeamformerKind kind = parse_beamformer(beamformer);
        const char* axes = "(virtual channel, range, Doppler)";
        const std::vector<py::ssize_t> shape{radar.num_virtual_channels(), -1, -1};
        // The FFT beamformer spreads any non-finite element over its whole beam, so its map shows it.
        const RangeDopplerCube cube = kind == BeamformerKind::Fft ? to_cube_unscanned(rd, "rd", axes, shape)
                                                                  : to_cube(rd, "rd", axes, shape);
        BeamformOptions o;
        o.azimuth_bins = azimuth_bins;
        o.threads = threads;
        RangeAzimuthMap map;
        {
          py::gil_scoped_release release;
          if (kind == BeamformerKind::Fft) {
            // The streaming path of the C++ chain: beams into a per-thread scratch cube reused from call to
            // call, the power map fused into the same pass.
            thread_local RdaCube beams;
            fft_beamform_into(cube, radar, o, beams, &map);
          } else {
            map = range_azimuth_map(cube, radar, kind, o);
          }
        }
        if (kind == BeamformerKind::Fft) check_output_finite(map.data(), map.size(), cube, "rd");
        std::vector<double> az = azimuth_axis_rad(radar, kind, o);
        return py::make_tuple(to_numpy(std::move(map)), az);
      },
      py::arg("rd"), py::arg("radar"), py::arg("beamformer") = "fft", py::arg("azimuth_bins") = 64, py::arg("threads") = 0,
      "Range-azimuth power map (range bin, azimuth bin) summed over Doppler, and the azimuth of each column in rad "
      "(NaN where an FFT bin is no direction). beamformer: fft, bartlett, capon, music or esprit.");
  m.def(
      "birds_eye",
      [](const py::handle& ra, const RadarConfig& radar, const std::vector<double>& azimuth_rad, double pixel_m) {
        const Array2<float> map = to_map(ra, "ra", "(range bin, azimuth bin)");
        if (azimuth_rad.size() != map.cols())
          throw py::value_error("azimuth_rad: expected " + std::to_string(map.cols()) + " values (one per column of ra), got " +
                                std::to_string(azimuth_rad.size()));
        // Columns whose FFT bin is no direction (NaN azimuth) are dropped.
        std::vector<std::size_t> keep;
        std::vector<double> az;
        for (std::size_t j = 0; j < azimuth_rad.size(); ++j)
          if (std::isfinite(azimuth_rad[j])) keep.push_back(j), az.push_back(azimuth_rad[j]);
        RangeAzimuthMap used(map.rows(), keep.size());
        for (std::size_t r = 0; r < map.rows(); ++r)
          for (std::size_t k = 0; k < keep.size(); ++k) used(r, k) = map(r, keep[k]);
        BevOptions o;
        o.pixel_m = pixel_m;
        o.fill = std::numeric_limits<float>::quiet_NaN();
        BevImage img = polar_to_cartesian(used, radar.range_resolution_m(), az, o);
        const py::tuple extent = py::make_tuple(img.x_min_m, img.x_max_m, img.y_min_m, img.y_max_m);
        return py::make_tuple(to_numpy(std::move(img.image)), extent);
      },
      py::arg("ra"), py::arg("radar"), py::arg("azimuth_rad"), py::arg("pixel_m") = 0.0,
      "Bird's-eye view of a range-azimuth power map (range_azimuth_map's output): a Cartesian image, row 0 the "
      "farthest, NaN outside the covered sector, and its extent (x_min, x_max, y_min, y_max) in m, as "
      "matplotlib's imshow takes it.");
  m.def(
      "estimate_azimuths",
      [](const std::vector<std::complex<float>>& cell, const RadarConfig& radar, const std::string& beamformer,
         int max_targets) {
        if (static_cast<int>(cell.size()) != radar.num_virtual_channels())
          throw py::value_error("cell: expected " + std::to_string(radar.num_virtual_channels()) +
                                " complex values (one per virtual channel), got " + std::to_string(cell.size()));
        std::vector<cfloat> c(cell.begin(), cell.end());
        return estimate_azimuths(c, radar, parse_beamformer(beamformer), BeamformOptions{}, max_targets);
      },
      py::arg("cell"), py::arg("radar"), py::arg("beamformer") = "fft", py::arg("max_targets") = 1,
      "Azimuths (rad, strongest first) of up to max_targets sources in one range-Doppler cell (all virtual channels).");
}

void bind_detection(py::module_& m) {
  m.def(
      "range_doppler_power",
      [](const py::handle& rd, int threads) {
        // A non-finite element makes its cell's power sum non-finite: the output check finds it.
        const RangeDopplerCube cube = to_cube_unscanned(rd, "rd", "(channel, range, Doppler)");
        Array2<float> power;
        {
          py::gil_scoped_release release;
          power = range_doppler_power(cube, threads);
        }
        check_output_finite(power.data(), power.size(), cube, "rd");
        return to_numpy(std::move(power));
      },
      py::arg("rd"), py::arg("threads") = 0, "Power summed over channels: (range, Doppler) float32.");
  m.def(
      "cfar",
      [](const py::handle& power, const std::string& kind, double pfa, int guard_range, int guard_doppler,
         int train_range, int train_doppler, int looks, int threads) {
        CfarOptions o;
        o.kind = parse_cfar(kind);
        o.pfa = pfa;
        o.guard_range = guard_range;
        o.guard_doppler = guard_doppler;
        o.train_range = train_range;
        o.train_doppler = train_doppler;
        o.looks = looks;
        o.threads = threads;
        const Array2<float> p = to_map(power, "power", "(range, Doppler)");
        CfarResult r;
        {
          py::gil_scoped_release release;
          r = cfar_2d(p, o);
        }
        py::dict d;
        d["count"] = r.count;
        d["detected"] = to_numpy(std::move(r.detected));
        d["threshold"] = to_numpy(std::move(r.threshold));
        d["noise"] = to_numpy(std::move(r.noise));
        return d;
      },
      py::arg("power"), py::arg("kind") = "ca", py::arg("pfa") = 1e-4, py::arg("guard_range") = 2,
      py::arg("guard_doppler") = 2, py::arg("train_range") = 8, py::arg("train_doppler") = 4, py::arg("looks") = 1,
      py::arg("threads") = 0,
      "2-D CFAR (ca or os) on a square-law (range, Doppler) map: detected (uint8), threshold and noise maps, count.");
}

void bind_reconstruction(py::module_& m) {
  m.def(
      "reconstruct_channels",
      [](const py::handle& ula_rd, const std::vector<bool>& known, const std::string& method, const RadarConfig* radar,
         int threads) {
        // Completed in place, so an owning copy: the caller's array stays as it was.
        const Array3<cfloat> input = to_cube(ula_rd, "ula_rd", "(ULA element, range, Doppler)");
        Array3<cfloat> cube = input;
        const std::vector<bool> mask = to_mask(known, cube.dim(0), "known");
        ReconstructionOptions o;
        o.threads = threads;
        if (radar) set_tdm_slots(o, *radar);
        {
          py::gil_scoped_release release;
          reconstruct_channels(cube, mask, parse_reconstruction(method), o);
        }
        return to_numpy(std::move(cube));
      },
      py::arg("ula_rd"), py::arg("known"), py::arg("method") = "zero_fill", py::arg("radar") = nullptr,
      py::arg("threads") = 0,
      "A baseline completion of the channels where known is False: zero_fill, linear, cubic, burg or plane_wave. "
      "Give the radar so the TDM-aware baselines see each element's TDM slot.");
  m.attr("baseline_names") = reconstruction_names();
  m.def(
      "reconstruction_metrics",
      [](const py::handle& pred, const py::handle& label, const std::vector<int>& evaluated, int beam_nfft,
         double signal_over_noise_db) {
        const Array3<cfloat> l = to_cube(label, "label", "(ULA element, range, Doppler)");
        const Array3<cfloat> p = to_cube(pred, "pred", "(ULA element, range, Doppler), the label's shape",
                                   {static_cast<py::ssize_t>(l.dim(0)), static_cast<py::ssize_t>(l.dim(1)),
                                    static_cast<py::ssize_t>(l.dim(2))});
        MetricOptions o;
        o.signal_over_noise_db = signal_over_noise_db;
        return metrics_dict(reconstruction_metrics(p, l, evaluated, beam_nfft, o));
      },
      py::arg("pred"), py::arg("label"), py::arg("evaluated"), py::arg("beam_nfft") = 0,
      py::arg("signal_over_noise_db") = 10.0,
      "The paper's metrics (docs/training.md) of a completed ULA cube against the full one, over the evaluated "
      "channels: rd_l1, bf_l1 (paper reading), cell readings, signal-cell L1, noise leak (dB), PSNR (dB).");
  m.def(
      "point_target_cube",
      [](const RadarConfig& radar, const std::vector<py::dict>& targets, double noise_power, std::uint64_t seed, int threads) {
        std::vector<PointScatterer> ts;
        for (const py::dict& d : targets) {
          PointScatterer p;
          for (auto item : d) {
            const std::string key = py::str(item.first);
            const double v = item.second.cast<double>();
            if (key == "range_m") p.range_m = v;
            else if (key == "velocity_mps") p.velocity_mps = v;
            else if (key == "azimuth_rad") p.azimuth_rad = v;
            else if (key == "elevation_rad") p.elevation_rad = v;
            else if (key == "amplitude") p.amplitude = v;
            else if (key == "phase_rad") p.phase_rad = v;
            else
              throw py::value_error("targets: unknown key '" + key +
                                    "' (range_m, velocity_mps, azimuth_rad, elevation_rad, amplitude, phase_rad)");
          }
          ts.push_back(p);
        }
        PointTargetCubeOptions o;
        o.noise_power = noise_power;
        o.seed = seed;
        o.threads = threads;
        AdcCube cube;
        {
          py::gil_scoped_release release;
          cube = point_target_cube(radar, ts, o);
        }
        return to_numpy(std::move(cube));
      },
      py::arg("radar"), py::arg("targets"), py::arg("noise_power") = 0.0, py::arg("seed") = 1, py::arg("threads") = 0,
      "Exact FMCW ADC cube (virtual channel, chirp, sample) of ideal point scatterers, each a dict of range_m, "
      "velocity_mps (positive receding), azimuth_rad (positive toward +x), elevation_rad, amplitude (ADC units), "
      "phase_rad; plus white noise of noise_power ADC units^2 per sample drawn from `seed`.");
}

void bind_dataset(py::module_& m) {
  py::class_<Dataset>(m, "Dataset", "An r2s2 dataset directory (docs/dataset.md): frames with their split and labels.")
      .def(py::init<std::string>(), py::arg("path"))
      .def("__len__", &Dataset::size)
      .def("__getitem__", &Dataset::item, py::arg("i"),
           "Frame i of the manifest: dict of index, split, group, time_s, adc (virtual channel, chirp, sample; "
           "complex64) and labels (the parsed labels JSON, or None).")
      .def("__iter__", [](py::object self) { return py::module_::import("r2s2").attr("_iterate")(self); })
      .def_property_readonly("radar", [](const Dataset& d) { return d.manifest().radar; }, "The radar it was made with.")
      .def_property_readonly("path", &Dataset::path)
      .def_property_readonly("provenance", [](const Dataset& d) {
        return py::module_::import("json").attr("loads")(d.manifest().provenance_json);
      })
      .def("indices", [](const Dataset& d, const std::string& split) { return d.manifest().frame_indices(parse_split(split)); },
           py::arg("split"), "Frame indices of a split: train, val or test.");
  m.def(
      "write_dataset_frame",
      [](const std::string& dir, const RadarConfig& radar, int index, const py::handle& adc) {
        const AdcCube cube = to_adc(adc, radar);
        py::gil_scoped_release release;
        write_dataset_frame(dir, radar, index, cube);
      },
      py::arg("path"), py::arg("radar"), py::arg("index"), py::arg("adc"),
      "Writes DATASET/frames/NNNNNN.adc.npy atomically (the manifest is written by save_dataset).");
  m.def(
      "save_dataset",
      [](const std::string& dir, const RadarConfig& radar, const std::vector<py::dict>& frames, const std::string& provenance) {
        DatasetManifest man;
        man.radar = radar;
        man.provenance_json = provenance;
        for (const py::dict& f : frames) {
          DatasetFrame fr;
          fr.index = f["index"].cast<int>();
          fr.split = parse_split(f.contains("split") ? f["split"].cast<std::string>() : std::string("train"));
          fr.group = f.contains("group") ? f["group"].cast<std::string>() : std::string();
          fr.time_s = f.contains("time_s") ? f["time_s"].cast<double>() : 0.0;
          fr.has_labels = std::filesystem::is_regular_file(dataset_labels_path(dir, fr.index));
          man.frames.push_back(fr);
        }
        std::sort(man.frames.begin(), man.frames.end(), [](const DatasetFrame& a, const DatasetFrame& b) { return a.index < b.index; });
        save_dataset_manifest(dir, man);
      },
      py::arg("path"), py::arg("radar"), py::arg("frames"), py::arg("provenance") = "{\"kind\": \"python\"}",
      "Writes DATASET/manifest.json for frames already written: each a dict of index, split (train/val/test), "
      "group and time_s; provenance is a JSON object text.");
}

void bind_capture(py::module_& m) {
  py::class_<CaptureDescription>(m, "CaptureDescription",
                                 "A TI DCA1000 recording: sample format, files and sub-frames (docs/capture.md).")
      .def_static("load", &load_capture_description, py::arg("path"))
      .def_readonly("name", &CaptureDescription::name)
      .def_readonly("device", &CaptureDescription::device)
      .def_property_readonly("subframes",
                             [](const CaptureDescription& c) {
                               std::vector<std::string> names;
                               for (const auto& s : c.subframes) names.push_back(s.name);
                               return names;
                             })
      .def("radar", [](const CaptureDescription& c, const std::string& subframe) {
             return c.subframes[c.find_subframe(subframe)].radar;
           },
           py::arg("subframe") = "", "The radar of a sub-frame (empty: the default or only one).")
      .def("to_json", [](const CaptureDescription& c) { return capture_description_to_json(c); });
  m.def(
      "read_capture_frame",
      [](const CaptureDescription& capture, int frame, const std::string& subframe, const std::string& input_dir) {
        AdcCube cube;
        {
          py::gil_scoped_release release;
          const CaptureRecording rec(capture, input_dir);
          if (frame < 0 || frame >= rec.complete_frames())
            throw Error(capture.name + ": frame " + std::to_string(frame) + " is outside the recording's " +
                        std::to_string(rec.complete_frames()) + " complete frames");
          cube = rec.read_frame(frame, capture.find_subframe(subframe));
        }
        return to_numpy(std::move(cube));
      },
      py::arg("capture"), py::arg("frame"), py::arg("subframe") = "", py::arg("input_dir") = "",
      "One frame's sub-frame of a recording, decoded: (virtual channel, chirp, sample) complex64 ADC counts.");
  m.def(
      "import_capture",
      [](const CaptureDescription& capture, const std::string& out_dir, const std::string& subframe,
         const std::string& input_dir, int first_frame, int max_frames, double validation_fraction, int threads) {
        ImportOptions o;
        o.subframe = subframe;
        o.input_dir = input_dir;
        o.first_frame = first_frame;
        o.max_frames = max_frames;
        o.validation_fraction = validation_fraction;
        o.threads = threads;
        ImportSummary s;
        {
          py::gil_scoped_release release;
          s = import_capture(capture, out_dir, o);
        }
        py::dict d;
        d["subframe"] = s.subframe;
        d["frames_in_recording"] = s.frames_in_recording;
        d["frames_written"] = s.frames_written;
        d["frames_skipped_existing"] = s.frames_skipped_existing;
        d["lost_packets"] = s.lost_packets;
        d["frames_with_lost_data"] = s.frames_with_lost_data;
        d["report"] = s.report();
        return d;
      },
      py::arg("capture"), py::arg("out_dir"), py::arg("subframe") = "", py::arg("input_dir") = "",
      py::arg("first_frame") = 0, py::arg("max_frames") = -1, py::arg("validation_fraction") = 0.2, py::arg("threads") = 0,
      "Decodes a recording's sub-frame into an r2s2 dataset (resumable, as `r2s2 import`).");
}

void bind_models(py::module_& m) {
  py::class_<train::Reconstructor>(m, "Model", "A trained r2s2 checkpoint for inference (the shipped models in models/).")
      .def(py::init<std::string, int>(), py::arg("path"), py::arg("threads") = 0)
      .def_property_readonly("radar", &train::Reconstructor::radar, "The radar it was trained on.")
      .def_property_readonly("ula_channels", &train::Reconstructor::ula_channels)
      .def("default_known", &train::Reconstructor::default_known, "The measured ULA positions of its task.")
      .def("check_radar", [](const train::Reconstructor& r, const RadarConfig& radar) { r.check_radar(radar, radar.name); },
           py::arg("radar"), "Raises r2s2.Error when the radar's channel layout is not the training radar's.")
      .def(
          "ula_range_doppler",
          [](const train::Reconstructor& r, const py::handle& adc, const RadarConfig* radar) {
            const RadarConfig& rad = radar ? *radar : r.radar();
            const AdcCube cube = to_adc(adc, rad);
            RangeDopplerCube out;
            {
              py::gil_scoped_release release;
              out = r.ula_range_doppler(cube, rad);
            }
            return to_numpy(std::move(out));
          },
          py::arg("adc"), py::arg("radar") = nullptr,
          "The ULA range-Doppler cube (ULA element, range, Doppler) of an ADC frame, processed as in training.")
      .def(
          "reconstruct",
          [](const train::Reconstructor& r, const py::handle& ula_rd, std::optional<std::vector<bool>> known) {
            const RangeDopplerCube cube = to_cube(ula_rd, "ula_rd", "(ULA element, range, Doppler)",
                                            {static_cast<py::ssize_t>(r.ula_channels()), -1, -1});
            const std::vector<bool> mask = known ? to_mask(*known, cube.dim(0), "known") : r.default_known();
            RangeDopplerCube out;
            {
              py::gil_scoped_release release;
              out = r.reconstruct(cube, mask);
            }
            return to_numpy(std::move(out));
          },
          py::arg("ula_rd"), py::arg("known") = py::none(),
          "Completes the array: known channels come back unchanged, the others are the model's prediction, in the "
          "input's units. known defaults to the task's inputs.");
}

// The trainer's samples of one dataset, as NumPy arrays: what r2s2.torch.TrainingDataset hands to PyTorch.
class TrainingSamples {
 public:
  TrainingSamples(const std::string& dir, const std::string& config_json, const std::string& split)
      : config_(train::train_config_from_json(config_json, "training config")),
        manifest_(load_dataset_manifest(dir)),
        partition_(train::make_partition(config_.task,
                                         static_cast<int>(manifest_.radar.azimuth_ula().channels.size()))),
        source_(dir, config_.data, partition_, train::NormalizationSpec{config_.data.normalization, config_.data.normalization_scale > 0 ? config_.data.normalization_scale : 1.0}),
        frames_(manifest_.frame_indices(parse_split(split))) {
    if (config_.data.normalization == train::NormalizationMode::Fixed && !(config_.data.normalization_scale > 0))
      throw Error("TrainingSamples: fixed normalisation needs data.normalization_scale > 0 (the checkpoint's scale)");
  }
  std::size_t size() const { return frames_.size(); }
  const std::vector<int>& frames() const { return frames_; }

  // Sample i: the normalised full ULA cube (channels, 2, range, Doppler) float32 (real, imaginary), the known
  // mask (channels,) float32 (1 = model input), the divisor, and the frame index. `epoch` < 0 gives the
  // evaluation masks; >= 0 the training masks of that epoch (missing task), as the C++ trainer draws them.
  py::tuple item(std::size_t i, int epoch) const {
    if (i >= frames_.size()) throw py::index_error("TrainingSamples: index out of range");
    const int frame = frames_[i];
    train::Batch b;
    {
      py::gil_scoped_release release;
      const RangeDopplerCube cube = source_.ula_range_doppler(frame);
      const std::vector<bool> known = partition_.known_mask(train::mask_seed(config_.seed, epoch, frame));
      const double divisor = train::normalization_divisor(cube, known, source_.normalization());
      b = train::empty_batch(1, partition_.ula_channels, static_cast<int>(cube.dim(1)), static_cast<int>(cube.dim(2)));
      train::fill_batch_slot(b, 0, cube, known, divisor, frame);
    }
    auto* data = new std::vector<float>(std::move(b.data));
    py::capsule free_data(data, [](void* p) { delete static_cast<std::vector<float>*>(p); });
    py::array x(py::dtype::of<float>(), {b.channels, 2, b.range_bins, b.doppler_bins}, data->data(), free_data);
    py::array known(py::dtype::of<float>(), {b.channels}, b.known.data());
    return py::make_tuple(x, known, b.scale[0], frame);
  }
  std::vector<int> in_array() const {
    std::vector<int> out;
    for (int c = 0; c < partition_.ula_channels; ++c)
      if (partition_.in_array[static_cast<std::size_t>(c)]) out.push_back(c);
    return out;
  }

 private:
  train::TrainConfig config_;
  DatasetManifest manifest_;
  train::Partition partition_;
  train::FrameSource source_;
  std::vector<int> frames_;
};

void bind_training(py::module_& m) {
  py::class_<TrainingSamples>(m, "TrainingSamples",
                              "The C++ trainer's normalised samples of one dataset split (see r2s2.torch).")
      .def(py::init<std::string, std::string, std::string>(), py::arg("path"), py::arg("config_json") = "{}",
           py::arg("split") = "train")
      .def("__len__", &TrainingSamples::size)
      .def("item", &TrainingSamples::item, py::arg("i"), py::arg("epoch") = -1,
           "(x (channels, 2, range, Doppler) float32, known (channels,) float32, divisor, frame index).")
      .def_property_readonly("frames", &TrainingSamples::frames)
      .def_property_readonly("in_array", &TrainingSamples::in_array, "ULA positions inside the task's array.");
}

sim::SimOptions sim_options(const std::string& options_json) {
  return options_json.empty() ? sim::SimOptions{} : sim::sim_options_from_json(options_json, "options");
}

void bind_simulation(py::module_& m) {
  m.def(
      "generate_scene",
      [](const std::string& kind, std::uint64_t seed, const std::string& out, double duration_s, bool camera) {
        scenes::ProceduralSceneOptions o;
        o.kind = scenes::parse_scene_kind(kind);
        o.seed = seed;
        o.duration_s = duration_s;
        o.camera = camera;
        py::gil_scoped_release release;
        const scenes::ProceduralScene s = scenes::generate_procedural_scene(o);
        scenes::write_gltf_scene(s.scene, out);
        return s.summary.parameters_json;
      },
      py::arg("kind"), py::arg("seed"), py::arg("out"), py::arg("duration_s") = 10.0, py::arg("camera") = true,
      "Writes a seeded procedural scene (kind urban or highway) as .glb (or .gltf by the file name), as `r2s2 "
      "scene`; returns its drawn parameters as JSON text.");
  m.def(
      "simulate",
      [](const std::string& scene, const RadarConfig& radar, const std::string& out, int frames, std::uint64_t seed,
         double frame_rate_hz, const std::string& options_json, int threads) {
        sim::SimulationJob job;
        job.scene_path = scene;
        job.radar = radar;
        job.options = sim_options(options_json);
        job.out_dir = out;
        job.frames = frames;
        job.seed = seed;
        job.frame_rate_hz = frame_rate_hz;
        job.threads = threads;
        sim::SimulationSummary s;
        {
          py::gil_scoped_release release;
          s = sim::run_simulation(job);
        }
        py::dict d;
        d["frames_written"] = s.frames_written;
        d["frames_skipped"] = s.frames_skipped;
        d["seconds"] = s.total_s;
        return d;
      },
      py::arg("scene"), py::arg("radar"), py::arg("out"), py::arg("frames") = 1, py::arg("seed") = 0,
      py::arg("frame_rate_hz") = 0.0, py::arg("options_json") = "", py::arg("threads") = 0,
      "Ray-traces frames of a glTF scene into dataset `out`, as `r2s2 sim` (resumable; options_json: docs/sim.md). "
      "Read the frames back with r2s2.Dataset(out).");
  m.def(
      "build_dataset",
      [](const std::string& out, const RadarConfig& radar, int scenes, int frames_per_scene, std::uint64_t seed,
         double validation_fraction, const std::vector<std::string>& kinds, const std::string& options_json, int threads) {
        pipeline::ProceduralDatasetJob job;
        job.kinds.clear();
        for (const auto& k : kinds) job.kinds.push_back(scenes::parse_scene_kind(k));
        job.scenes = scenes;
        job.frames_per_scene = frames_per_scene;
        job.radar = radar;
        job.options = sim_options(options_json);
        job.out_dir = out;
        job.seed = seed;
        job.validation_fraction = validation_fraction;
        job.threads = threads;
        pipeline::ProceduralDatasetSummary s;
        {
          py::gil_scoped_release release;
          s = pipeline::build_procedural_dataset(job);
        }
        py::dict d;
        d["frames_written"] = s.frames_written;
        d["frames_skipped"] = s.frames_skipped;
        d["validation_scenes"] = s.validation_scenes;
        return d;
      },
      py::arg("out"), py::arg("radar"), py::arg("scenes"), py::arg("frames_per_scene"), py::arg("seed") = 0,
      py::arg("validation_fraction") = 0.2, py::arg("kinds") = std::vector<std::string>{"urban", "highway"},
      py::arg("options_json") = "", py::arg("threads") = 0,
      "Procedural scenes simulated into one dataset split by scene, as `r2s2 dataset` (resumable).");
}

PYBIND11_MODULE(_r2s2, m) {
  m.doc() = "r2s2: learned radar super-resolution (R2-S2); the C++ core on NumPy arrays.";
  m.attr("__version__") = R2S2_VERSION;
  static py::exception<Error> error(m, "Error", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      PyErr_SetString(error.ptr(), e.what());
    }
  });
  bind_radar(m);
  bind_chain(m);
  bind_beamforming(m);
  bind_detection(m);
  bind_reconstruction(m);
  bind_dataset(m);
  bind_capture(m);
  bind_models(m);
  bind_training(m);
  bind_simulation(m);
}

}  // namespace r2s2::python
