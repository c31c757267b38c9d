// TI DCA1000 recordings into r2s2 datasets (ti_import.h): packet indexing, lost-packet fill,
// frame cutting and the resumable import.
#include "r2s2/core/ti_import.h"

#include <algorithm>
#include <limits>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "r2s2/core/dataset.h"
#include "r2s2/core/detail/json_strict.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/parallel.h"
#include "r2s2/core/range_doppler.h"

namespace r2s2 {

using detail::json;
namespace fs = std::filesystem;

namespace {

std::string bytes_text(std::size_t n) { return std::to_string(n) + " bytes"; }

std::uint64_t little_endian(const std::uint8_t* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

}  // namespace

CaptureRecording::CaptureRecording(const CaptureDescription& capture, const std::string& input_dir)
    : capture_(capture) {
  capture_.validate();
  files_ = resolve_recording_files(capture_, input_dir);
  for (const std::string& f : files_) {
    require_regular_file(f);
    std::error_code ec;
    const std::size_t size = static_cast<std::size_t>(fs::file_size(f, ec));
    if (ec) throw Error(f + ": cannot read its size: " + ec.message());
    if (capture_.recording.file_bytes != 0 && size != capture_.recording.file_bytes)
      throw Error(f + ": capture '" + capture_.name + "' expects every file to be " +
                  bytes_text(capture_.recording.file_bytes) + " (recording.file_bytes), found " + bytes_text(size) +
                  (size < capture_.recording.file_bytes ? " (truncated)" : " (oversized)"));
    file_sizes_.push_back(size);
    file_bytes_total_ += size;
  }
  if (capture_.recording.file_format == RecordingFileFormat::Dca1000RawPackets) index_packets();
  else data_bytes_ = file_bytes_total_;

  const std::size_t offset = capture_.recording.byte_offset, frame = capture_.frame_bytes();
  const std::string what = "capture '" + capture_.name + "' (" + std::to_string(files_.size()) + " file" +
                           (files_.size() == 1 ? "" : "s") + " from " + files_.front() + ")";
  if (data_bytes_ < offset + frame)
    throw Error(what + ": too short for one frame: expected at least " + bytes_text(offset + frame) + " (byte offset " +
                std::to_string(offset) + " + one " + std::to_string(frame) + "-byte frame), found " +
                bytes_text(data_bytes_));
  const std::size_t frames = (data_bytes_ - offset) / frame;
  if (frames > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    throw Error(what + ": " + std::to_string(frames) + " frames is more than a recording can index (" +
                std::to_string(std::numeric_limits<int>::max()) + ")");
  complete_frames_ = static_cast<int>(frames);
  trailing_bytes_ = (data_bytes_ - offset) % frame;
  const int expected = capture_.recording.expected_frames;
  if (expected > 0 && complete_frames_ != expected) {
    const std::size_t want = offset + static_cast<std::size_t>(expected) * frame;
    throw Error(what + ": " + (complete_frames_ < expected ? "truncated" : "oversized") + ": expected " +
                std::to_string(expected) + " frames = " + bytes_text(want) + " (byte offset " + std::to_string(offset) +
                " + " + std::to_string(expected) + " x " + std::to_string(frame) + "), found " +
                bytes_text(data_bytes_) + " = " + std::to_string(complete_frames_) + " complete frames");
  }
}

void CaptureRecording::read_files(std::size_t pos, std::size_t size, std::uint8_t* out) const {
  std::size_t file_start = 0;
  for (std::size_t i = 0; i < files_.size() && size > 0; ++i) {
    const std::size_t file_end = file_start + file_sizes_[i];
    if (pos < file_end) {
      const std::size_t within = pos - file_start;
      const std::size_t n = std::min(size, file_sizes_[i] - within);
      std::ifstream in(files_[i], std::ios::binary);
      if (!in) throw Error(files_[i] + ": cannot open recording file");
      in.seekg(static_cast<std::streamoff>(within));
      if (!in.read(reinterpret_cast<char*>(out), static_cast<std::streamsize>(n)))
        throw Error(files_[i] + ": read of " + bytes_text(n) + " at offset " + std::to_string(within) + " failed");
      out += n;
      pos += n;
      size -= n;
    }
    file_start = file_end;
  }
  if (size > 0) throw Error("capture '" + capture_.name + "': read past the end of the recording files");
}

void CaptureRecording::index_packets() {
  const std::size_t payload = static_cast<std::size_t>(capture_.recording.packet_payload_bytes);
  // Headers are read through one open stream per file; a header may straddle two files.
  std::size_t file_index = 0, file_start = 0;
  std::ifstream in;
  auto read_at = [&](std::size_t pos, std::uint8_t* out, std::size_t n) {
    while (n > 0) {
      while (pos >= file_start + file_sizes_[file_index]) {
        file_start += file_sizes_[file_index++];
        in.close();
      }
      if (!in.is_open()) {
        in.open(files_[file_index], std::ios::binary);
        if (!in) throw Error(files_[file_index] + ": cannot open recording file");
      }
      const std::size_t within = pos - file_start, k = std::min(n, file_sizes_[file_index] - within);
      in.seekg(static_cast<std::streamoff>(within));
      if (!in.read(reinterpret_cast<char*>(out), static_cast<std::streamsize>(k)))
        throw Error(files_[file_index] + ": read failed at offset " + std::to_string(within));
      pos += k;
      out += k;
      n -= k;
    }
  };
  auto where = [&](std::size_t pos) {
    std::size_t start = 0;
    for (std::size_t i = 0; i < files_.size(); ++i) {
      if (pos < start + file_sizes_[i]) return files_[i] + " at offset " + std::to_string(pos - start);
      start += file_sizes_[i];
    }
    return std::string("the end of the recording");
  };

  std::size_t pos = 0, expected_data = 0;
  std::uint64_t last_seq = 0;
  while (pos < file_bytes_total_) {
    if (file_bytes_total_ - pos <= kDca1000PacketHeaderBytes)
      throw Error("capture '" + capture_.name + "': truncated packet at " + where(pos) + ": expected a " +
                  std::to_string(kDca1000PacketHeaderBytes) + "-byte header and payload, found " +
                  bytes_text(file_bytes_total_ - pos));
    std::uint8_t header[kDca1000PacketHeaderBytes];
    read_at(pos, header, kDca1000PacketHeaderBytes);
    const std::uint64_t seq = little_endian(header, 4);
    const std::size_t byte_count = static_cast<std::size_t>(little_endian(header + 4, 6));
    const std::size_t length = std::min(payload, file_bytes_total_ - pos - kDca1000PacketHeaderBytes);
    // Every packet but the last carries `payload` bytes, so a gap must be whole packets: anything else
    // means recording.packet_payload_bytes is wrong or the file is not a Raw packet file.
    const std::uint64_t missing = packet_index_.empty() ? (seq > 0 ? seq - 1 : 0) : seq - last_seq - 1;
    if (!packet_index_.empty() && seq <= last_seq)
      throw Error("capture '" + capture_.name + "': packet sequence number " + std::to_string(seq) + " at " +
                  where(pos) + " does not follow " + std::to_string(last_seq) +
                  " (out-of-order or duplicate packet, or recording.packet_payload_bytes is not " +
                  std::to_string(payload) + ")");
    if (byte_count < expected_data)
      throw Error("capture '" + capture_.name + "': packet " + std::to_string(seq) + " at " + where(pos) +
                  " has byte count " + std::to_string(byte_count) + ", but " + bytes_text(expected_data) +
                  " were already received (overlapping packets, or recording.packet_payload_bytes is wrong)");
    const std::size_t gap = byte_count - expected_data;
    if (gap != missing * payload)
      throw Error("capture '" + capture_.name + "': packet " + std::to_string(seq) + " at " + where(pos) + ": " +
                  std::to_string(missing) + " packets missing by sequence number but " + bytes_text(gap) +
                  " missing by byte count (expected " + std::to_string(missing) + " x recording.packet_payload_bytes = " +
                  std::to_string(missing * payload) + ")");
    // Real captures drop a few packets; a header claiming more lost data than the files hold is damage (a
    // corrupt sequence number or byte count), and would otherwise be zero-filled into a huge recording.
    if (missing > 0 && packets_.lost_bytes + gap > file_bytes_total_)
      throw Error("capture '" + capture_.name + "': packet " + std::to_string(seq) + " at " + where(pos) + " claims " +
                  bytes_text(packets_.lost_bytes + gap) + " lost in all, more than the " + bytes_text(file_bytes_total_) +
                  " the recording files hold: a damaged packet header, or not a Raw packet file");
    if (missing > 0) {
      packets_.lost_packets += missing;
      packets_.lost_bytes += gap;
      packets_.gaps.emplace_back(expected_data, gap);
    }
    packet_index_.push_back({pos + kDca1000PacketHeaderBytes, byte_count, length});
    last_seq = seq;
    expected_data = byte_count + length;
    pos += kDca1000PacketHeaderBytes + length;
  }
  packets_.packets = packet_index_.size();
  data_bytes_ = expected_data;
}

bool CaptureRecording::frame_has_lost_data(int frame) const {
  const std::size_t begin = capture_.recording.byte_offset + static_cast<std::size_t>(frame) * capture_.frame_bytes();
  const std::size_t end = begin + capture_.frame_bytes();
  for (const auto& [start, length] : packets_.gaps)
    if (start < end && start + length > begin) return true;
  return false;
}

std::vector<std::uint8_t> CaptureRecording::read_stream(std::size_t offset, std::size_t size) const {
  if (offset + size > data_bytes_)
    throw Error("capture '" + capture_.name + "': read of " + bytes_text(size) + " at " + std::to_string(offset) +
                " runs past the " + bytes_text(data_bytes_) + " of data");
  std::vector<std::uint8_t> out(size, 0);
  if (size == 0) return out;
  if (capture_.recording.file_format == RecordingFileFormat::Plain) {
    read_files(offset, size, out.data());
    return out;
  }
  // Packets overlapping [offset, offset + size): the last one starting at or before offset, onwards.
  auto it = std::upper_bound(packet_index_.begin(), packet_index_.end(), offset,
                             [](std::size_t v, const Packet& p) { return v < p.data_pos; });
  if (it != packet_index_.begin()) --it;
  auto last = std::lower_bound(it, packet_index_.end(), offset + size,
                               [](const Packet& p, std::size_t v) { return p.data_pos < v; });
  if (it == last) return out;
  // The packets lie back to back in the files: read their span at once, then copy the payloads out.
  const std::size_t span_begin = it->file_pos, span_end = (last - 1)->file_pos + (last - 1)->length;
  std::vector<std::uint8_t> span(span_end - span_begin);
  read_files(span_begin, span.size(), span.data());
  for (auto p = it; p != last; ++p) {
    const std::size_t lo = std::max(offset, p->data_pos), hi = std::min(offset + size, p->data_pos + p->length);
    if (lo >= hi) continue;
    std::copy_n(span.data() + (p->file_pos - span_begin) + (lo - p->data_pos), hi - lo, out.data() + (lo - offset));
  }
  return out;
}

AdcCube CaptureRecording::read_frame(int frame, std::size_t subframe) const {
  if (frame < 0 || frame >= complete_frames_)
    throw Error("capture '" + capture_.name + "': frame " + std::to_string(frame) + " is not one of the " +
                std::to_string(complete_frames_) + " complete frames");
  const CaptureSubframe& sf = capture_.subframes.at(subframe);
  const std::size_t start = capture_.recording.byte_offset + static_cast<std::size_t>(frame) * capture_.frame_bytes() +
                            capture_.subframe_offset(subframe);
  const std::vector<std::uint8_t> bytes = read_stream(start, capture_.subframe_bytes(subframe));
  const Array3<cfloat> chirps = decode_adc_stream(bytes.data(), bytes.size(), capture_.format, sf.chirps(),
                                                  sf.radar.num_rx(), sf.radar.waveform.samples_per_chirp);
  return assemble_tdm(chirps, sf.radar);
}

std::string ImportSummary::report() const {
  std::ostringstream s;
  s << "sub-frame " << subframe << " from " << files.size() << " file" << (files.size() == 1 ? "" : "s") << "\n"
    << "  complete frames in recording  " << frames_in_recording << "\n"
    << "  frames written                " << frames_written << "\n"
    << "  frames already present        " << frames_skipped_existing << "\n";
  if (trailing_bytes_dropped > 0)
    s << "  incomplete trailing frame     " << trailing_bytes_dropped << " bytes, dropped\n";
  if (lost_packets > 0) {
    s << "  lost packets (zero-filled)    " << lost_packets << " (" << lost_bytes << " bytes) in frames";
    for (int f : frames_with_lost_data) s << " " << f;
    s << "\n";
  }
  s << "  time                          " << seconds << " s\n";
  return s.str();
}

ImportSummary import_capture(const CaptureDescription& capture, const std::string& out_dir,
                             const ImportOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t sf_index = capture.find_subframe(options.subframe);
  const CaptureSubframe& sf = capture.subframes[sf_index];
  if (options.calibration) check_calibration_matches(*options.calibration, sf.radar);
  if (!(options.validation_fraction >= 0.0 && options.validation_fraction < 1.0))
    throw Error("import: validation fraction must be in [0, 1) (got " + std::to_string(options.validation_fraction) + ")");
  const CaptureRecording rec(capture, options.input_dir);

  if (options.max_frames == 0 || options.max_frames < -1)
    throw Error("import: frame count " + std::to_string(options.max_frames) + " for capture '" + capture.name +
                "' must be at least 1, or -1 for every remaining frame");
  const int total = rec.complete_frames();
  if (options.first_frame < 0 || options.first_frame >= total)
    throw Error("import: first frame " + std::to_string(options.first_frame) + " is outside the " +
                std::to_string(total) + " complete frames of capture '" + capture.name + "'");
  const int count = options.max_frames < 0 ? total - options.first_frame
                                           : std::min(options.max_frames, total - options.first_frame);

  ImportSummary summary;
  summary.subframe = sf.name;
  summary.files = rec.files();
  summary.frames_in_recording = total;
  summary.trailing_bytes_dropped = rec.trailing_bytes();
  summary.lost_packets = rec.packets().lost_packets;
  summary.lost_bytes = rec.packets().lost_bytes;

  // Provenance describes the recording and what was taken from it, not this run, so reruns agree.
  json prov;
  prov["kind"] = "capture";
  prov["capture"] = detail::parse_json(capture_description_to_json(capture), "capture");
  prov["capture_file"] = capture.source_path;
  prov["source_files"] = rec.files();
  prov["tool_version"] = R2S2_VERSION;
  prov["subframe"] = sf.name;
  prov["byte_offset"] = capture.recording.byte_offset;
  prov["frame_bytes"] = capture.frame_bytes();
  prov["frames_in_recording"] = total;
  prov["trailing_bytes_dropped"] = rec.trailing_bytes();
  prov["lost_packets"] = rec.packets().lost_packets;
  prov["lost_bytes"] = rec.packets().lost_bytes;
  // What the range-Doppler preprocessing of this dataset should do (RangeDopplerOptions::disambiguate_tdm).
  prov["preprocessing"] = {{"tdm_disambiguation", sf.radar.num_tx_in_order() > 1}};
  prov["calibration"] = options.calibration
                            ? detail::parse_json(channel_calibration_to_json(*options.calibration), "calibration")
                            : json(nullptr);

  DatasetManifest manifest;
  manifest.radar = sf.radar;
  const bool resuming = file_exists(dataset_manifest_path(out_dir));
  if (resuming) {
    DatasetManifest old = load_dataset_manifest(out_dir);
    const json old_prov = detail::parse_json(old.provenance_json, dataset_manifest_path(out_dir));
    for (const char* key : {"kind", "capture", "subframe", "calibration"})
      if (!old_prov.contains(key) || old_prov[key] != prov[key])
        throw Error(out_dir + ": holds a dataset made from a different " +
                    (std::string(key) == "kind" ? std::string("source") : key) +
                    "; import into a new directory or remove it");
    if (radar_config_to_json(old.radar) != radar_config_to_json(sf.radar))
      throw Error(out_dir + ": holds a dataset made with a different radar config");
    // Frames listed earlier whose file has gone are dropped here and rewritten if this run covers them.
    for (const DatasetFrame& f : old.frames)
      if (file_exists(dataset_frame_path(out_dir, f.index))) manifest.frames.push_back(f);
  }

  std::vector<int> indices;
  for (int k = options.first_frame; k < options.first_frame + count; ++k) indices.push_back(k);
  std::set<int> listed;
  for (const DatasetFrame& f : manifest.frames) listed.insert(f.index);
  for (int k : indices)
    if (listed.insert(k).second) {
      DatasetFrame f;
      f.index = k;
      manifest.frames.push_back(f);
    }
  std::sort(manifest.frames.begin(), manifest.frames.end(),
            [](const DatasetFrame& a, const DatasetFrame& b) { return a.index < b.index; });
  const double period = sf.radar.waveform.frame_period_s;
  json lost_frames = json::array();
  for (DatasetFrame& f : manifest.frames) {
    f.group = capture.name;
    f.time_s = period > 0 ? f.index * period : 0.0;
    if (rec.frame_has_lost_data(f.index)) lost_frames.push_back(f.index);
  }
  prov["frames_with_lost_data"] = lost_frames;
  manifest.provenance_json = prov.dump();
  assign_splits_by_group(manifest, options.validation_fraction, options.split_seed);

  // Lay claim to the directory before writing frames, so an interrupted run is recognised on rerun.
  make_directories(out_dir + "/frames");
  if (!resuming) {
    DatasetManifest claim = manifest;
    claim.frames.clear();
    save_dataset_manifest(out_dir, claim);
  }

  std::vector<char> written(indices.size(), 0);
  parallel_for(indices.size(), options.threads, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const int k = indices[i];
      if (file_exists(dataset_frame_path(out_dir, k))) {
        read_dataset_frame(out_dir, manifest, k);  // an unreadable or misshapen leftover is an error, not data
        continue;
      }
      AdcCube cube = rec.read_frame(k, sf_index);
      if (options.calibration) apply_channel_calibration(cube, *options.calibration);
      write_dataset_frame(out_dir, sf.radar, k, cube);
      written[i] = 1;
    }
  });
  for (std::size_t i = 0; i < indices.size(); ++i) {
    if (written[i]) ++summary.frames_written;
    else ++summary.frames_skipped_existing;
    if (rec.frame_has_lost_data(indices[i])) summary.frames_with_lost_data.push_back(indices[i]);
  }
  save_dataset_manifest(out_dir, manifest);
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace r2s2
