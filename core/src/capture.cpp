// TI capture descriptions and the DCA1000 ADC stream decoder (capture.h): sample formats, LVDS
// lane layouts and the description's strict JSON reader.
#include "r2s2/core/capture.h"

#include <algorithm>
#include <filesystem>
#include <set>

#include "r2s2/core/detail/json_strict.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"

namespace r2s2 {

using detail::json;
using detail::ObjectReader;

namespace fs = std::filesystem;

namespace {

std::string shape_text(int chirps, int num_rx, int samples) {
  return std::to_string(chirps) + " chirps x " + std::to_string(num_rx) + " Rx x " + std::to_string(samples) + " samples";
}

std::string layout_name(LvdsLayout l) { return l == LvdsLayout::TwoLane ? "2-lane" : "4-lane"; }
std::string file_format_name(RecordingFileFormat f) {
  return f == RecordingFileFormat::Plain ? "plain" : "dca1000_raw_packets";
}

bool has_wildcard(const std::string& s) { return s.find_first_of("*?[") != std::string::npos; }

// Glob match of one path component: '*' any run, '?' one character.
bool wildcard_match(const char* pattern, const char* text) {
  const char* star = nullptr;
  const char* resume = nullptr;
  while (*text) {
    if (*pattern == '?' || (*pattern != '*' && *pattern == *text)) {
      ++pattern;
      ++text;
    } else if (*pattern == '*') {
      star = pattern++;
      resume = text;
    } else if (star) {
      pattern = star + 1;
      text = ++resume;
    } else {
      return false;
    }
  }
  while (*pattern == '*') ++pattern;
  return *pattern == '\0';
}

std::string resolve_path(const std::string& base_dir, const std::string& path) {
  if (path.empty() || fs::path(path).is_absolute() || base_dir.empty()) return path;
  return (fs::path(base_dir) / path).lexically_normal().string();
}

std::size_t get_size(ObjectReader& r, const std::string& key, std::size_t fallback) {
  if (!r.has(key)) return fallback;
  long long v = r.get<long long>(key);
  if (v < 0) r.fail(key, "must not be negative (got " + std::to_string(v) + ")");
  return static_cast<std::size_t>(v);
}

}  // namespace

std::size_t adc_stream_bytes(const SampleFormat& format, int chirps, int num_rx, int samples) {
  const std::size_t words_per_sample = format.sampling == Sampling::Complex ? 2 : 1;
  return static_cast<std::size_t>(chirps) * static_cast<std::size_t>(num_rx) * static_cast<std::size_t>(samples) *
         words_per_sample * 2;
}

int decode_adc_word(std::uint16_t word, int adc_bits, bool offset_binary) {
  const int mask = (1 << adc_bits) - 1;
  const int v = word & mask;
  const int half = 1 << (adc_bits - 1);
  if (offset_binary) return v - half;
  return v >= half ? v - (1 << adc_bits) : v;
}

Array3<cfloat> decode_adc_stream(const std::uint8_t* bytes, std::size_t size, const SampleFormat& format, int chirps,
                                 int num_rx, int samples) {
  if (chirps < 1 || num_rx < 1 || samples < 1)
    throw Error("ADC decode: shape " + shape_text(chirps, num_rx, samples) + " must be positive");
  if (format.adc_bits != 12 && format.adc_bits != 14 && format.adc_bits != 16)
    throw Error("ADC decode: adc_bits must be 12, 14 or 16 (got " + std::to_string(format.adc_bits) + ")");
  const bool complex = format.sampling == Sampling::Complex;
  if (format.iq_swap && !complex) throw Error("ADC decode: iq_swap needs complex sampling");
  const std::size_t expected = adc_stream_bytes(format, chirps, num_rx, samples);
  if (size != expected)
    throw Error("ADC decode: " + shape_text(chirps, num_rx, samples) + " need " + std::to_string(expected) +
                " bytes, found " + std::to_string(size));
  const std::size_t total = static_cast<std::size_t>(chirps) * num_rx * samples;  // complex samples
  if (complex && format.layout == LvdsLayout::TwoLane && total % 2 != 0)
    throw Error("ADC decode: the 2-lane complex layout packs samples in pairs, but " +
                shape_text(chirps, num_rx, samples) + " is an odd number of samples");

  auto word = [&](std::size_t i) {
    const std::uint16_t w = static_cast<std::uint16_t>(bytes[2 * i] | (bytes[2 * i + 1] << 8));
    return static_cast<float>(decode_adc_word(w, format.adc_bits, format.offset_binary));
  };
  Array3<cfloat> out(static_cast<std::size_t>(chirps), static_cast<std::size_t>(num_rx), static_cast<std::size_t>(samples));
  cfloat* flat = out.data();  // (chirp, rx, sample) order, which is the 2-lane stream order
  const std::size_t i_first = format.iq_swap ? 1 : 0;  // which half of a group holds I

  if (format.layout == LvdsLayout::TwoLane) {
    if (!complex) {
      for (std::size_t n = 0; n < total; ++n) flat[n] = cfloat(word(n), 0.0f);
    } else {
      // Group g of four words holds samples 2g and 2g+1: I0 I1 Q0 Q1 (Q0 Q1 I0 I1 when swapped).
      for (std::size_t g = 0; g < total / 2; ++g) {
        const std::size_t w0 = 4 * g;
        const std::size_t iw = w0 + 2 * i_first, qw = w0 + 2 * (1 - i_first);
        flat[2 * g] = cfloat(word(iw), word(qw));
        flat[2 * g + 1] = cfloat(word(iw + 1), word(qw + 1));
      }
    }
    return out;
  }

  // 4-lane: per chirp, one group per sample index over all Rx.
  const std::size_t R = static_cast<std::size_t>(num_rx), S = static_cast<std::size_t>(samples);
  const std::size_t group_words = complex ? 2 * R : R;
  for (std::size_t c = 0; c < static_cast<std::size_t>(chirps); ++c)
    for (std::size_t s = 0; s < S; ++s) {
      const std::size_t w0 = (c * S + s) * group_words;
      for (std::size_t r = 0; r < R; ++r) {
        if (complex) {
          const std::size_t iw = w0 + i_first * R + r, qw = w0 + (1 - i_first) * R + r;
          out(c, r, s) = cfloat(word(iw), word(qw));
        } else {
          out(c, r, s) = cfloat(word(w0 + r), 0.0f);
        }
      }
    }
  return out;
}

// ---------------------------------------------------------------------------------------------------------
// Description

void CaptureDescription::validate() const {
  auto bad = [&](const std::string& key, const std::string& reason) {
    throw Error("capture description" + (source_path.empty() ? std::string() : " " + source_path) + ": key '" + key +
                "': " + reason);
  };
  if (name.empty()) bad("name", "must not be empty (it names the recording in datasets)");
  if (format.adc_bits != 12 && format.adc_bits != 14 && format.adc_bits != 16)
    bad("sample_format.adc_bits", "must be 12, 14 or 16 (got " + std::to_string(format.adc_bits) + ")");
  if (format.iq_swap && format.sampling == Sampling::Real)
    bad("sample_format.iq_swap", "only applies to complex sampling");
  if (recording.files.empty()) bad("recording.files", "must name the recording files (a glob)");
  if (has_wildcard(fs::path(recording.files).parent_path().string()))
    bad("recording.files", "wildcards are allowed in the file name only (got \"" + recording.files + "\")");
  if (recording.packet_payload_bytes < 1 || recording.packet_payload_bytes % 2 != 0)
    bad("recording.packet_payload_bytes",
        "must be a positive whole number of 16-bit words (got " + std::to_string(recording.packet_payload_bytes) + ")");
  if (recording.expected_frames < 0) bad("recording.expected_frames", "must not be negative");
  if (subframes.empty()) bad("subframes", "needs at least one sub-frame");
  std::set<std::string> names;
  for (std::size_t i = 0; i < subframes.size(); ++i) {
    const CaptureSubframe& sf = subframes[i];
    const std::string key = "subframes[" + std::to_string(i) + "]";
    if (sf.name.empty()) bad(key + ".name", "must not be empty");
    if (!names.insert(sf.name).second) bad(key + ".name", "sub-frame \"" + sf.name + "\" is listed twice");
    try {
      sf.radar.validate();
    } catch (const Error& e) {
      bad(key + ".radar", e.what());
    }
    const auto sampling_text = [](Sampling s) { return s == Sampling::Real ? "real" : "complex"; };
    if (sf.radar.waveform.sampling != format.sampling)
      bad(key + ".radar", std::string("samples ") + sampling_text(sf.radar.waveform.sampling) +
                              " but sample_format.sampling is " + sampling_text(format.sampling));
    if (sf.radar.hardware.adc_bits != format.adc_bits)
      bad(key + ".radar", "hardware.adc_bits is " + std::to_string(sf.radar.hardware.adc_bits) +
                              " but sample_format.adc_bits is " + std::to_string(format.adc_bits));
    const std::size_t complex_samples = static_cast<std::size_t>(sf.chirps()) * sf.radar.num_rx() *
                                        sf.radar.waveform.samples_per_chirp;
    if (format.layout == LvdsLayout::TwoLane && format.sampling == Sampling::Complex && complex_samples % 2 != 0)
      bad(key, "holds an odd number of complex samples, which the 2-lane layout cannot pack in pairs");
  }
  if (!default_subframe.empty() && !names.count(default_subframe))
    bad("default_subframe", "\"" + default_subframe + "\" is not one of the sub-frames");
}

std::size_t CaptureDescription::subframe_bytes(std::size_t index) const {
  const CaptureSubframe& sf = subframes.at(index);
  return adc_stream_bytes(format, sf.chirps(), sf.radar.num_rx(), sf.radar.waveform.samples_per_chirp);
}

std::size_t CaptureDescription::subframe_offset(std::size_t index) const {
  std::size_t off = 0;
  for (std::size_t i = 0; i < index; ++i) off += subframe_bytes(i);
  return off;
}

std::size_t CaptureDescription::frame_bytes() const { return subframe_offset(subframes.size()); }

std::size_t CaptureDescription::find_subframe(const std::string& wanted) const {
  const std::string n = wanted.empty() ? default_subframe : wanted;
  if (n.empty() && subframes.size() == 1) return 0;
  for (std::size_t i = 0; i < subframes.size(); ++i)
    if (subframes[i].name == n) return i;
  std::string list;
  for (const auto& sf : subframes) list += (list.empty() ? "" : ", ") + sf.name;
  throw Error("capture '" + name + "': " +
              (n.empty() ? std::string("holds several sub-frames; name one") : "has no sub-frame \"" + n + "\"") +
              " (sub-frames: " + list + ")");
}

namespace {

CaptureSubframe read_subframe(ObjectReader& r, const std::string& base_dir, const std::string& fallback_name) {
  CaptureSubframe sf;
  sf.name = fallback_name.empty() ? r.get<std::string>("name") : r.get_or<std::string>("name", fallback_name);
  const json& radar = r.raw("radar");
  json doc;
  std::string radar_source;
  if (radar.is_string()) {
    const std::string path = resolve_path(base_dir, radar.get<std::string>());
    if (!file_exists(path)) r.fail("radar", "radar config file \"" + path + "\" does not exist");
    doc = detail::read_json_file(path);
    sf.radar_source = path;
    radar_source = path;
  } else if (radar.is_object()) {
    doc = radar;
    sf.radar_source = "embedded";
    radar_source = r.source() + " (" + r.qualified("radar") + ")";
  } else {
    r.fail("radar", "must be a radar config file name or an embedded radar config object");
  }
  if (r.has("radar_patch")) {
    const json& patch = r.raw("radar_patch");
    if (!patch.is_object()) r.fail("radar_patch", "must be an object (a JSON merge patch of the radar config)");
    doc.merge_patch(patch);
    radar_source += " patched by " + r.qualified("radar_patch");
  }
  sf.radar = radar_config_from_json(doc.dump(), radar_source);
  if (r.has("chirps")) {
    const int chirps = r.get<int>("chirps");
    if (chirps != sf.chirps())
      r.fail("chirps", std::to_string(chirps) + " chirps stated, but the radar gives " +
                           std::to_string(sf.radar.waveform.chirp_loops_per_frame) + " loops x " +
                           std::to_string(sf.radar.num_tx_in_order()) + " Tx = " + std::to_string(sf.chirps()));
  }
  if (r.has("samples")) {
    const int samples = r.get<int>("samples");
    if (samples != sf.radar.waveform.samples_per_chirp)
      r.fail("samples", std::to_string(samples) + " samples stated, but the radar gives " +
                            std::to_string(sf.radar.waveform.samples_per_chirp));
  }
  r.finish();
  return sf;
}

}  // namespace

CaptureDescription capture_description_from_json(const std::string& json_text, const std::string& source,
                                                 const std::string& base_dir) {
  json doc = detail::parse_json(json_text, source);
  ObjectReader top(doc, source, "");
  CaptureDescription c;
  c.base_dir = base_dir;
  if (top.has("$schema")) top.get<std::string>("$schema");
  c.name = top.get<std::string>("name");
  c.description = top.get_or<std::string>("description", "");
  c.device = top.get_or<std::string>("device", "");
  {
    ObjectReader f = top.child("sample_format");
    const std::string layout = f.get<std::string>("lvds_layout");
    if (layout == "2-lane") c.format.layout = LvdsLayout::TwoLane;
    else if (layout == "4-lane") c.format.layout = LvdsLayout::FourLane;
    else f.fail("lvds_layout", "must be \"2-lane\" (xWR16/18/68) or \"4-lane\" (xWR12/14) (got \"" + layout + "\")");
    const std::string sampling = f.get<std::string>("sampling");
    if (sampling == "complex") c.format.sampling = Sampling::Complex;
    else if (sampling == "real") c.format.sampling = Sampling::Real;
    else f.fail("sampling", "must be \"real\" or \"complex\" (got \"" + sampling + "\")");
    c.format.iq_swap = f.get_or<bool>("iq_swap", false);
    c.format.adc_bits = f.get_or<int>("adc_bits", 16);
    c.format.offset_binary = f.get_or<bool>("offset_binary", false);
    f.finish();
  }
  {
    ObjectReader r = top.child("recording");
    c.recording.files = r.get<std::string>("files");
    const std::string ff = r.get_or<std::string>("file_format", "plain");
    if (ff == "plain") c.recording.file_format = RecordingFileFormat::Plain;
    else if (ff == "dca1000_raw_packets") c.recording.file_format = RecordingFileFormat::Dca1000RawPackets;
    else r.fail("file_format", "must be \"plain\" or \"dca1000_raw_packets\" (got \"" + ff + "\")");
    c.recording.byte_offset = get_size(r, "byte_offset", 0);
    c.recording.packet_payload_bytes = r.get_or<int>("packet_payload_bytes", 1456);
    c.recording.expected_frames = r.get_or<int>("expected_frames", 0);
    c.recording.file_bytes = get_size(r, "file_bytes", 0);
    r.finish();
  }
  const bool one_profile = top.has("radar");
  if (one_profile && top.has("subframes"))
    top.fail("radar", "give either one chirp profile (radar) or the sub-frames of an advanced frame (subframes), not both");
  if (one_profile) {
    // A plain (non-advanced) frame: the top-level object carries the sub-frame keys.
    json single = json::object();
    for (const char* key : {"radar", "radar_patch", "chirps", "samples"})
      if (top.has(key)) single[key] = top.raw(key);
    ObjectReader sr(single, source, "");
    c.subframes.push_back(read_subframe(sr, base_dir, "frame"));
  } else {
    const json& list = top.raw("subframes");
    if (!list.is_array() || list.empty()) top.fail("subframes", "must be a non-empty array of sub-frames");
    for (std::size_t i = 0; i < list.size(); ++i) {
      ObjectReader sr(list[i], source, "subframes[" + std::to_string(i) + "]");
      c.subframes.push_back(read_subframe(sr, base_dir, ""));
    }
  }
  c.default_subframe = top.get_or<std::string>("default_subframe", "");
  const std::size_t stated_frame_bytes = get_size(top, "frame_bytes", 0);
  top.finish();
  try {
    c.validate();
  } catch (const Error& e) {
    throw Error(source + ": " + e.what());
  }
  if (stated_frame_bytes != 0 && stated_frame_bytes != c.frame_bytes()) {
    std::string parts;
    for (std::size_t i = 0; i < c.subframes.size(); ++i)
      parts += (i ? " + " : "") + std::to_string(c.subframe_bytes(i)) + " (" + c.subframes[i].name + ")";
    top.fail("frame_bytes", "is " + std::to_string(stated_frame_bytes) + " but the sub-frames add up to " + parts +
                                " = " + std::to_string(c.frame_bytes()) + " bytes");
  }
  return c;
}

CaptureDescription load_capture_description(const std::string& path) {
  CaptureDescription c =
      capture_description_from_json(read_text_file(path), path, fs::path(path).parent_path().string());
  c.source_path = path;
  return c;
}

std::string capture_description_to_json(const CaptureDescription& c) {
  json j;
  j["name"] = c.name;
  j["description"] = c.description;
  j["device"] = c.device;
  j["sample_format"] = {{"lvds_layout", layout_name(c.format.layout)},
                        {"sampling", c.format.sampling == Sampling::Real ? "real" : "complex"},
                        {"iq_swap", c.format.iq_swap},
                        {"adc_bits", c.format.adc_bits},
                        {"offset_binary", c.format.offset_binary}};
  j["recording"] = {{"files", c.recording.files},
                    {"file_format", file_format_name(c.recording.file_format)},
                    {"byte_offset", c.recording.byte_offset},
                    {"packet_payload_bytes", c.recording.packet_payload_bytes},
                    {"expected_frames", c.recording.expected_frames},
                    {"file_bytes", c.recording.file_bytes}};
  json subs = json::array();
  for (const auto& sf : c.subframes)
    subs.push_back({{"name", sf.name}, {"chirps", sf.chirps()},
                    {"radar", detail::parse_json(radar_config_to_json(sf.radar), "radar")}});
  j["subframes"] = subs;
  if (!c.default_subframe.empty()) j["default_subframe"] = c.default_subframe;
  j["frame_bytes"] = c.frame_bytes();
  return j.dump(2) + "\n";
}

bool numeric_less(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  auto digit = [](char ch) { return ch >= '0' && ch <= '9'; };
  while (i < a.size() && j < b.size()) {
    if (digit(a[i]) && digit(b[j])) {
      std::size_t i1 = i, j1 = j;
      while (i1 < a.size() && digit(a[i1])) ++i1;
      while (j1 < b.size() && digit(b[j1])) ++j1;
      std::size_t ia = i, jb = j;  // skip leading zeros, then compare by length and digits
      while (ia + 1 < i1 && a[ia] == '0') ++ia;
      while (jb + 1 < j1 && b[jb] == '0') ++jb;
      const std::string da = a.substr(ia, i1 - ia), db = b.substr(jb, j1 - jb);
      if (da.size() != db.size()) return da.size() < db.size();
      if (da != db) return da < db;
      if (i1 - i != j1 - j) return (i1 - i) < (j1 - j);  // "01" after "1": keep the order total
      i = i1;
      j = j1;
    } else {
      if (a[i] != b[j]) return static_cast<unsigned char>(a[i]) < static_cast<unsigned char>(b[j]);
      ++i;
      ++j;
    }
  }
  return (a.size() - i) < (b.size() - j);
}

std::vector<std::string> glob_numeric(const std::string& pattern) {
  const fs::path p(pattern);
  const std::string name = p.filename().string();
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::vector<std::string> names;
  if (!has_wildcard(name)) {
    std::error_code ec;
    if (fs::is_regular_file(p, ec)) names.push_back(name);
  } else {
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
      const std::string n = it->path().filename().string();
      std::error_code file_ec;  // one unreadable entry does not end the listing
      if (wildcard_match(name.c_str(), n.c_str()) && fs::is_regular_file(it->path(), file_ec)) names.push_back(n);
    }
  }
  std::sort(names.begin(), names.end(), numeric_less);
  std::vector<std::string> out;
  for (const auto& n : names) out.push_back(p.has_parent_path() ? (dir / n).string() : n);
  return out;
}

std::vector<std::string> resolve_recording_files(const CaptureDescription& c, const std::string& input_dir) {
  std::string pattern;
  if (!input_dir.empty()) pattern = (fs::path(input_dir) / fs::path(c.recording.files).filename()).string();
  else pattern = resolve_path(c.base_dir, c.recording.files);
  std::vector<std::string> files = glob_numeric(pattern);
  if (files.empty())
    throw Error("capture '" + c.name + "': no recording files match \"" + pattern + "\"" +
                (input_dir.empty() ? std::string(" (use --input DIR to point at the recording's directory)") : ""));
  return files;
}

}  // namespace r2s2
