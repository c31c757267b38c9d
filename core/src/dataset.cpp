// The r2s2 dataset format (dataset.h, docs/dataset.md): manifests, frame files and the split by group.
#include "r2s2/core/constants.h"
#include "r2s2/core/dataset.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "r2s2/core/detail/json_strict.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/npy.h"

namespace r2s2 {

using detail::json;
using detail::ObjectReader;

std::string split_name(Split s) {
  switch (s) {
    case Split::Train: return "train";
    case Split::Validation: return "val";
    case Split::Test: return "test";
  }
  return "train";
}

Split parse_split(const std::string& name) {
  if (name == "train") return Split::Train;
  if (name == "val" || name == "validation") return Split::Validation;
  if (name == "test") return Split::Test;
  throw Error("split '" + name + "': must be train, val or test");
}

std::vector<int> DatasetManifest::frame_indices(Split split) const {
  std::vector<int> out;
  for (const auto& f : frames)
    if (f.split == split) out.push_back(f.index);
  return out;
}

const DatasetFrame* DatasetManifest::find(int index) const {
  auto it = std::lower_bound(frames.begin(), frames.end(), index,
                             [](const DatasetFrame& f, int i) { return f.index < i; });
  return (it != frames.end() && it->index == index) ? &*it : nullptr;
}

std::string dataset_frame_name(int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06d", index);
  return buf;
}

std::string dataset_manifest_path(const std::string& dir) { return dir + "/manifest.json"; }
std::string dataset_frame_path(const std::string& dir, int index) {
  return dir + "/frames/" + dataset_frame_name(index) + ".adc.npy";
}
std::string dataset_labels_path(const std::string& dir, int index) {
  return dir + "/frames/" + dataset_frame_name(index) + ".labels.json";
}

std::string dataset_manifest_to_json(const DatasetManifest& m) {
  json j;
  j["format"] = "r2s2-dataset";
  j["format_version"] = m.format_version;
  j["radar"] = detail::parse_json(radar_config_to_json(m.radar), "radar");
  j["provenance"] = detail::parse_json(m.provenance_json.empty() ? "{}" : m.provenance_json, "provenance");
  json frames = json::array();
  for (const auto& f : m.frames) {
    json fj = {{"index", f.index}, {"split", split_name(f.split)}, {"group", f.group}, {"time_s", f.time_s}};
    if (f.has_labels) fj["labels"] = true;
    frames.push_back(fj);
  }
  j["frames"] = frames;
  return j.dump(1) + "\n";
}

DatasetManifest dataset_manifest_from_json(const std::string& text, const std::string& source) {
  json doc = detail::parse_json(text, source);
  ObjectReader top(doc, source, "");
  DatasetManifest m;
  if (top.get<std::string>("format") != "r2s2-dataset") top.fail("format", "must be \"r2s2-dataset\"");
  m.format_version = top.get<int>("format_version");
  if (m.format_version != kDatasetFormatVersion)
    top.fail("format_version", "is " + std::to_string(m.format_version) + "; this build reads version " +
                                   std::to_string(kDatasetFormatVersion));
  m.radar = radar_config_from_json(top.raw("radar").dump(), source + " (radar)");
  const json& prov = top.raw("provenance");
  if (!prov.is_object()) top.fail("provenance", "must be an object");
  m.provenance_json = prov.dump();
  const json& frames = top.raw("frames");
  if (!frames.is_array()) top.fail("frames", "must be an array");
  std::set<int> seen;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    ObjectReader fr(frames[i], source, "frames[" + std::to_string(i) + "]");
    DatasetFrame f;
    f.index = fr.get<int>("index");
    if (f.index < 0 || f.index > kMaxFrameIndex) fr.fail("index", "must be in 0.." + std::to_string(kMaxFrameIndex));
    if (!seen.insert(f.index).second) fr.fail("index", "frame " + std::to_string(f.index) + " is listed twice");
    std::string split = fr.get<std::string>("split");
    try {
      f.split = parse_split(split);
    } catch (const Error& e) {
      fr.fail("split", e.what());
    }
    f.group = fr.get_or<std::string>("group", "");
    f.time_s = fr.get_or<double>("time_s", 0.0);
    f.has_labels = fr.get_or<bool>("labels", false);
    fr.finish();
    m.frames.push_back(f);
  }
  std::sort(m.frames.begin(), m.frames.end(), [](const DatasetFrame& a, const DatasetFrame& b) { return a.index < b.index; });
  top.finish();
  return m;
}

DatasetManifest load_dataset_manifest(const std::string& dir) {
  const std::string path = dataset_manifest_path(dir);
  if (!file_exists(path)) throw Error(path + ": no dataset manifest (is '" + dir + "' an r2s2 dataset?)");
  return dataset_manifest_from_json(read_text_file(path), path);
}

void save_dataset_manifest(const std::string& dir, const DatasetManifest& m) {
  m.radar.validate();
  write_text_atomic(dataset_manifest_path(dir), dataset_manifest_to_json(m));
}

namespace {

std::string shape_text(std::size_t a, std::size_t b, std::size_t c) {
  return "(" + std::to_string(a) + ", " + std::to_string(b) + ", " + std::to_string(c) + ")";
}

// The file's dtype and shape against what `radar` records; throws naming path and what was expected.
void check_adc_layout(const std::string& path, NpyDtype dtype, const std::vector<std::size_t>& shape, const RadarConfig& radar) {
  const std::size_t c = radar.num_virtual_channels(), l = radar.waveform.chirp_loops_per_frame,
                    s = radar.waveform.samples_per_chirp;
  if (shape.size() != 3 || shape[0] != c || shape[1] != l || shape[2] != s) {
    std::string got = "(";
    for (std::size_t i = 0; i < shape.size(); ++i) got += (i ? ", " : "") + std::to_string(shape[i]);
    throw Error(path + ": shape " + got + ") does not match radar '" + radar.name + "', which records " +
                shape_text(c, l, s) + " (virtual channel, chirp, sample)");
  }
  if (radar.waveform.sampling == Sampling::Real && dtype == NpyDtype::Complex64)
    throw Error(path + ": holds complex64 samples, but radar '" + radar.name +
                "' samples real (waveform.sampling); expected float32 or int16");
}

}  // namespace

AdcCube read_adc_cube(const std::string& path, const RadarConfig& radar) {
  const NpyHeader h = read_npy_header(path);
  check_adc_layout(path, h.dtype, h.shape, radar);
  return read_cube_npy(path);
}

bool dataset_frame_complete(const std::string& dir, const RadarConfig& radar, int index) {
  const std::string path = dataset_frame_path(dir, index);
  if (!file_exists(path)) return false;
  try {
    const NpyHeader h = read_npy_header(path);
    check_adc_layout(path, h.dtype, h.shape, radar);
    return true;
  } catch (const Error&) {
    return false;  // torn, truncated or of another layout: the frame is redone
  }
}

AdcCube read_dataset_frame(const std::string& dir, const DatasetManifest& m, int index) {
  return read_adc_cube(dataset_frame_path(dir, index), m.radar);
}

void write_dataset_frame(const std::string& dir, const RadarConfig& radar, int index, const AdcCube& cube) {
  if (radar.waveform.sampling == Sampling::Complex) write_cube_npy(dataset_frame_path(dir, index), cube);
  else write_real_cube_npy(dataset_frame_path(dir, index), cube);
}

DatasetManifest merge_dataset_manifests(const std::vector<DatasetManifest>& shards, const std::vector<std::string>& sources) {
  if (shards.empty()) throw Error("merge: no shard manifests");
  auto name = [&](std::size_t i) { return i < sources.size() ? sources[i] : "shard " + std::to_string(i); };
  std::map<int, std::size_t> owner;  // frame index -> shard that holds it
  DatasetManifest out = shards.front();
  out.frames.clear();
  const std::string radar = radar_config_to_json(shards.front().radar);
  for (std::size_t i = 0; i < shards.size(); ++i) {
    if (radar_config_to_json(shards[i].radar) != radar)
      throw Error("merge: " + name(i) + " was made with a different radar config than " + name(0) +
                  "; one dataset directory holds one radar");
    for (const auto& f : shards[i].frames) {
      const auto [it, fresh] = owner.emplace(f.index, i);
      if (!fresh)
        throw Error("merge: frame " + std::to_string(f.index) + " is claimed by both " + name(it->second) + " and " +
                    name(i) + "; frame indices must be unique in one dataset directory: give one of them another "
                    "--first-index (or --out directory), or delete the part manifest that should not be there");
      out.frames.push_back(f);
    }
  }
  std::sort(out.frames.begin(), out.frames.end(), [](const DatasetFrame& a, const DatasetFrame& b) { return a.index < b.index; });
  return out;
}

void assign_splits_by_group(DatasetManifest& m, double validation_fraction, unsigned long long seed) {
  if (!(validation_fraction >= 0.0 && validation_fraction < 1.0))
    throw Error("split: validation fraction must be in [0, 1)");
  if (m.frames.empty()) throw Error("split: the dataset has no frames to split");
  std::vector<std::string> groups;
  for (const auto& f : m.frames)
    if (std::find(groups.begin(), groups.end(), f.group) == groups.end()) groups.push_back(f.group);
  std::set<std::string> val;
  if (groups.size() == 1) {
    // One recording: hold out its tail so validation frames are not interleaved with training frames.
    const std::size_t n = m.frames.size();
    const std::size_t n_val = static_cast<std::size_t>(std::floor(validation_fraction * static_cast<double>(n) + 0.5));
    for (std::size_t i = 0; i < n; ++i) m.frames[i].split = (i >= n - n_val) ? Split::Validation : Split::Train;
    return;
  }
  // Rank groups by a seeded hash and send the first ceil(fraction * groups) to validation.
  auto mix = [](unsigned long long x) {
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
  };
  std::vector<std::pair<unsigned long long, std::string>> ranked;
  for (const auto& g : groups) {
    unsigned long long h = mix(seed);
    for (char ch : g) h = mix(h ^ static_cast<unsigned char>(ch));
    ranked.emplace_back(h, g);
  }
  std::sort(ranked.begin(), ranked.end());
  std::size_t n_val = static_cast<std::size_t>(std::ceil(validation_fraction * static_cast<double>(groups.size())));
  if (validation_fraction > 0 && n_val == groups.size()) n_val = groups.size() - 1;
  for (std::size_t i = 0; i < n_val; ++i) val.insert(ranked[i].second);
  for (auto& f : m.frames) f.split = val.count(f.group) ? Split::Validation : Split::Train;
}

}  // namespace r2s2
