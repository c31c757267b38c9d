#pragma once
// The r2s2 dataset format, shared by import (real captures), sim (synthetic) and train.
//
//   DATASET/manifest.json            format version, RadarConfig, provenance, frame list with split
//   DATASET/frames/NNNNNN.adc.npy    ADC cube (virtual channels, chirps per channel, samples), 6-digit index;
//                                    complex64 for complex sampling, float32 (or int16) for real sampling
//   DATASET/frames/NNNNNN.labels.json   optional per-frame ground truth
//
// Schema: configs/schema/dataset-manifest.schema.json; prose: docs/dataset.md.
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/radar_config.h"

namespace r2s2 {

constexpr int kDatasetFormatVersion = 1;

enum class Split { Train, Validation, Test };
std::string split_name(Split s);            // "train", "val", "test"
Split parse_split(const std::string& name);  // throws on anything else

struct DatasetFrame {
  int index = 0;              // frame number; names frames/NNNNNN.*
  Split split = Split::Train;
  std::string group;          // split unit: scene id or recording name; frames of one group share a split
  double time_s = 0.0;        // time of the frame within its group (s); 0 if unknown
  bool has_labels = false;    // frames/NNNNNN.labels.json exists
};

struct DatasetManifest {
  int format_version = kDatasetFormatVersion;
  RadarConfig radar;
  // Free-form JSON object text: {"kind": "capture"|"simulation", "tool_version": ..., "seed": ..., ...}.
  std::string provenance_json = "{}";
  std::vector<DatasetFrame> frames;  // sorted by index, unique

  std::vector<int> frame_indices(Split split) const;
  const DatasetFrame* find(int index) const;
};

std::string dataset_manifest_path(const std::string& dataset_dir);
// "NNNNNN": frame index as the 6-digit stem of its files (indices 0..kMaxFrameIndex, constants.h).
std::string dataset_frame_name(int index);
std::string dataset_frame_path(const std::string& dataset_dir, int index);   // frames/NNNNNN.adc.npy
std::string dataset_labels_path(const std::string& dataset_dir, int index);  // frames/NNNNNN.labels.json

DatasetManifest load_dataset_manifest(const std::string& dataset_dir);
void save_dataset_manifest(const std::string& dataset_dir, const DatasetManifest& manifest);  // atomic
std::string dataset_manifest_to_json(const DatasetManifest& manifest);
DatasetManifest dataset_manifest_from_json(const std::string& text, const std::string& source);

// Reads an ADC cube file and checks its shape and dtype against the radar: (virtual channel, chirp, sample),
// and no complex samples for a real-sampling radar. Errors name the file and what was expected.
AdcCube read_adc_cube(const std::string& path, const RadarConfig& radar);
// True when frame `index` exists with a complete file of the radar's layout (header and size checked, data
// not read). A torn or truncated frame counts as not done, so a rerun redoes it.
bool dataset_frame_complete(const std::string& dataset_dir, const RadarConfig& radar, int index);
// Reads one frame and checks it against the manifest's radar (read_adc_cube); errors name the file.
AdcCube read_dataset_frame(const std::string& dataset_dir, const DatasetManifest& manifest, int index);
// Writes one frame atomically in the dtype the radar's sampling calls for.
void write_dataset_frame(const std::string& dataset_dir, const RadarConfig& radar, int index, const AdcCube& cube);

// Combines manifests of shards of one dataset (same radar, disjoint frames) into one, sorted by index.
// `sources` (optional, one per shard) names each in errors, e.g. its part manifest's path.
DatasetManifest merge_dataset_manifests(const std::vector<DatasetManifest>& shards,
                                        const std::vector<std::string>& sources = {});

// Assigns splits by group, never by frame: a deterministic hash of (seed, group) sends about
// validation_fraction of the groups to Validation; with a single group, later frames go to Validation.
void assign_splits_by_group(DatasetManifest& manifest, double validation_fraction, unsigned long long seed);

}  // namespace r2s2
