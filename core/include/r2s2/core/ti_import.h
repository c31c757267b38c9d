#pragma once
// Reading TI DCA1000 recordings (plain ADC files or mmWave Studio "Raw" packet files) described by a
// CaptureDescription, and importing them into an r2s2 dataset (docs/capture.md, docs/dataset.md).
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/calibration.h"
#include "r2s2/core/capture.h"

namespace r2s2 {

// DCA1000 UDP packet header as stored in Raw files: 4-byte sequence number, then a 6-byte count of the data
// bytes sent before this packet, both little-endian; the payload follows.
constexpr std::size_t kDca1000PacketHeaderBytes = 10;

struct PacketReport {
  std::size_t packets = 0;       // packets read from the files
  std::size_t lost_packets = 0;  // missing sequence numbers
  std::size_t lost_bytes = 0;    // data bytes zero-filled for them (byte-count gaps)
  // First data-stream byte of each zero-filled gap and its length.
  std::vector<std::pair<std::size_t, std::size_t>> gaps;
};

// One recording opened for reading: its files concatenated in numeric order into one data stream
// (packet headers removed, lost packets zero-filled), cut into frames after the byte offset. Reads open the
// files afresh, so one object may serve several threads.
class CaptureRecording {
 public:
  // Throws r2s2::Error when no file matches, a file has the wrong size (recording.file_bytes), the stream
  // is shorter than one frame or holds a different number of frames than recording.expected_frames
  // (messages give expected and found bytes), or packet headers are inconsistent.
  explicit CaptureRecording(const CaptureDescription& capture, const std::string& input_dir = "");

  const CaptureDescription& capture() const { return capture_; }
  const std::vector<std::string>& files() const { return files_; }
  std::size_t file_stream_bytes() const { return file_bytes_total_; }  // bytes of the files, headers included
  std::size_t data_stream_bytes() const { return data_bytes_; }        // ADC bytes, zero-filled gaps included
  int complete_frames() const { return complete_frames_; }
  // Bytes after the last complete frame: an incomplete trailing frame, reported and dropped.
  std::size_t trailing_bytes() const { return trailing_bytes_; }
  const PacketReport& packets() const { return packets_; }
  // True when any byte of the frame was zero-filled for a lost packet.
  bool frame_has_lost_data(int frame) const;

  // `size` bytes of the data stream from `offset` (zero where packets were lost).
  std::vector<std::uint8_t> read_stream(std::size_t offset, std::size_t size) const;
  // Frame `frame`'s sub-frame decoded and assembled as (virtual channels, chirps per channel, samples),
  // in ADC counts.
  AdcCube read_frame(int frame, std::size_t subframe) const;

 private:
  struct Packet {
    std::size_t file_pos;    // payload start in the concatenated files
    std::size_t data_pos;    // payload start in the data stream (the header's byte count)
    std::size_t length;      // payload bytes
  };
  void read_files(std::size_t pos, std::size_t size, std::uint8_t* out) const;
  void index_packets();

  CaptureDescription capture_;
  std::vector<std::string> files_;
  std::vector<std::size_t> file_sizes_;
  std::size_t file_bytes_total_ = 0;
  std::size_t data_bytes_ = 0;
  int complete_frames_ = 0;
  std::size_t trailing_bytes_ = 0;
  std::vector<Packet> packet_index_;  // Raw packet files only, sorted by data_pos
  PacketReport packets_;
};

struct ImportOptions {
  std::string input_dir;      // replaces the directory of the recording files; empty = as described
  std::string subframe;       // sub-frame to import; empty = the description's default or only one
  std::optional<ChannelCalibration> calibration;  // applied to every frame when set; default none
  int first_frame = 0;        // first recording frame to import; default 0
  int max_frames = -1;        // frames to import from first_frame; -1 = all remaining
  double validation_fraction = 0.2;     // share of frames held out (the recording's tail); default 0.2
  unsigned long long split_seed = 0;    // seed of the group split (one recording = one group)
  int threads = 0;            // worker threads; 0 = all cores
};

struct ImportSummary {
  std::string subframe;                 // the imported sub-frame
  std::vector<std::string> files;       // recording files in the order read
  int frames_in_recording = 0;          // complete frames in the recording
  int frames_written = 0;               // frames decoded and written by this run
  int frames_skipped_existing = 0;      // frames already present from an earlier run (resumed)
  std::size_t trailing_bytes_dropped = 0;  // incomplete trailing frame, not imported
  std::size_t lost_packets = 0;         // Raw packet files: missing packets, zero-filled
  std::size_t lost_bytes = 0;           // bytes zero-filled for them
  std::vector<int> frames_with_lost_data;  // imported frames holding zero-filled bytes
  double seconds = 0.0;                 // wall time of the import
  std::string report() const;           // human-readable lines for the CLI
};

// Imports one sub-frame of a recording into dataset `out_dir` (manifest.json + frames/NNNNNN.adc.npy, frame
// index = frame number in the recording). Reruns skip frames already written; an existing dataset made from
// a different capture, sub-frame or calibration is refused.
ImportSummary import_capture(const CaptureDescription& capture, const std::string& out_dir,
                             const ImportOptions& options = {});

}  // namespace r2s2
