// Fuzz target: the dataset manifest reader (dataset_manifest_from_json), its writer's round trip and the
// manifest helpers train and merge use on an accepted manifest.
#include <cstdint>
#include <string>

#include "fuzz_common.h"
#include "r2s2/core/dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  return r2s2::fuzz::run_input([&] {
    const r2s2::DatasetManifest m = r2s2::dataset_manifest_from_json(text, "fuzz manifest");
    const std::string written = r2s2::dataset_manifest_to_json(m);
    const r2s2::DatasetManifest again = r2s2::fuzz::must_succeed(
        "re-reading a written manifest", [&] { return r2s2::dataset_manifest_from_json(written, "rewritten"); });
    r2s2::fuzz::check(r2s2::dataset_manifest_to_json(again) == written, "manifest JSON round trip is not stable");

    std::size_t listed = 0;
    for (r2s2::Split s : {r2s2::Split::Train, r2s2::Split::Validation, r2s2::Split::Test})
      listed += m.frame_indices(s).size();
    r2s2::fuzz::check(listed == m.frames.size(), "frame_indices over all splits misses frames");
    for (const r2s2::DatasetFrame& f : m.frames) {
      const r2s2::DatasetFrame* found = m.find(f.index);
      r2s2::fuzz::check(found && found->index == f.index, "find() misses a listed frame");
      (void)r2s2::dataset_frame_path("/nonexistent", f.index);
    }
    const r2s2::DatasetManifest merged = r2s2::merge_dataset_manifests({m});
    r2s2::fuzz::check(merged.frames.size() == m.frames.size(), "merging one shard changed its frames");
    if (!m.frames.empty()) {
      r2s2::DatasetManifest split = m;
      r2s2::assign_splits_by_group(split, 0.25, 7);
    }
  });
}
