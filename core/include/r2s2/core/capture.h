#pragma once
// Capture descriptions: how a TI mmWave + DCA1000 recording is laid out on disk, so that r2s2 can turn it
// into ADC cubes. JSON schema: configs/schema/capture.schema.json; prose: docs/capture.md.
//
// A description names the ADC word format (LVDS lanes, real/complex, I/Q swap, ADC bits, offset binary),
// the recording files (a glob in numeric order, plain or mmWave Studio "Raw" packet files, a byte offset
// before the first frame) and the frame: one or more sub-frames, each mapped to a RadarConfig (named as a
// preset file or embedded, optionally patched), which carries the chirp profile, chirp count, Tx order,
// samples and the antenna layout.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/radar_config.h"

namespace r2s2 {

// How the DCA1000 lays the LVDS lanes out in the byte stream.
enum class LvdsLayout {
  // xWR16xx/18xx/68xx: complex words come in groups "I0 I1 Q0 Q1" (two consecutive complex samples);
  // within a chirp all samples of Rx0 come first, then Rx1, ... Real sampling: plain samples, Rx by Rx.
  TwoLane,
  // xWR12xx/14xx: one group per sample index holding the I of every Rx, then the Q of every Rx
  // (real sampling: the sample of every Rx); within a chirp the groups run over the sample index.
  FourLane,
};

struct SampleFormat {
  LvdsLayout layout = LvdsLayout::TwoLane;  // LVDS lane layout; default the 2-lane xWR16/18/68 layout
  Sampling sampling = Sampling::Complex;    // real (one word per sample) or complex I/Q (two words)
  bool iq_swap = false;        // Q words come where I words are expected (TI "IQ swap"); complex only
  int adc_bits = 16;           // 12, 14 or 16: only the low adc_bits of each 16-bit word carry the sample
  bool offset_binary = false;  // words are offset binary (0 = most negative) instead of two's complement
};

// Bytes that `chirps` chirps of num_rx receivers x samples take in the stream.
std::size_t adc_stream_bytes(const SampleFormat& format, int chirps, int num_rx, int samples);

// One 16-bit ADC word to its signed value in ADC counts: the low adc_bits are sign-extended (two's
// complement) or re-centred (offset binary); higher bits are ignored, so both zero-padded and already
// sign-extended words decode alike.
int decode_adc_word(std::uint16_t word, int adc_bits, bool offset_binary);

// Decodes `size` bytes of little-endian 16-bit words into (chirp, rx, sample) complex samples in ADC
// counts (real sampling leaves the imaginary parts zero). Throws r2s2::Error when size differs from
// adc_stream_bytes(format, chirps, num_rx, samples) or the layout cannot hold that shape.
Array3<cfloat> decode_adc_stream(const std::uint8_t* bytes, std::size_t size, const SampleFormat& format, int chirps,
                                 int num_rx, int samples);

enum class RecordingFileFormat {
  Plain,              // the files hold ADC words only (DCA1000 CLI / mmWave Studio post-processed .bin)
  Dca1000RawPackets,  // every UDP packet as received: 4-byte sequence number, 6-byte byte count, payload
};

struct RecordingFiles {
  std::string files;  // glob (* and ? in the file name only), relative to the description's directory
  RecordingFileFormat file_format = RecordingFileFormat::Plain;  // plain ADC words or Raw packet files
  std::size_t byte_offset = 0;       // bytes of the data stream before the first frame starts
  int packet_payload_bytes = 1456;   // Raw packets: payload bytes per packet (the last packet may be shorter)
  int expected_frames = 0;           // complete frames the recording must hold; 0 = not checked
  std::size_t file_bytes = 0;        // size every file must have; 0 = not checked
};

struct CaptureSubframe {
  std::string name;          // e.g. "usrr"; picked by r2s2 import --subframe
  RadarConfig radar;         // chirp profile, chirps (loops x Tx order), samples, antenna layout
  std::string radar_source;  // the preset file it came from, or "embedded"
  int chirps() const { return radar.waveform.chirp_loops_per_frame * radar.num_tx_in_order(); }
};

struct CaptureDescription {
  std::string name;           // recording name; becomes the dataset group
  std::string description;    // free text: scene, conditions, assumptions
  std::string device;         // e.g. "AWR1843BOOST + DCA1000"
  SampleFormat format;
  RecordingFiles recording;
  std::vector<CaptureSubframe> subframes;  // in the order they follow each other within a frame
  std::string default_subframe;            // used when none is named; empty = the only sub-frame
  std::string source_path;                 // the description file ("" when parsed from a string)
  std::string base_dir;                    // directory relative recording paths start from

  // Throws r2s2::Error naming the key and the problem.
  void validate() const;
  std::size_t subframe_bytes(std::size_t index) const;
  std::size_t subframe_offset(std::size_t index) const;  // bytes from the frame start
  std::size_t frame_bytes() const;
  // Index of the named sub-frame; an empty name picks default_subframe or the only sub-frame.
  // Unknown names throw an Error listing the sub-frames.
  std::size_t find_subframe(const std::string& name) const;
};

// `source` names the text in errors; `base_dir` anchors relative recording and radar paths.
CaptureDescription capture_description_from_json(const std::string& json_text, const std::string& source,
                                                 const std::string& base_dir);
CaptureDescription load_capture_description(const std::string& path);
// Normalised JSON with every sub-frame's radar embedded: reloads to the same description.
std::string capture_description_to_json(const CaptureDescription& capture);

// The recording's files in numeric order (digit runs compare as numbers: 2.bin before 10.bin).
// A non-empty input_dir replaces the directory part of the glob. Throws when nothing matches.
std::vector<std::string> resolve_recording_files(const CaptureDescription& capture, const std::string& input_dir = "");
// Files in one directory matching a glob (* and ? in the last component), in numeric order; may be empty.
std::vector<std::string> glob_numeric(const std::string& pattern);
// Natural order: digit runs compare by value, everything else byte by byte.
bool numeric_less(const std::string& a, const std::string& b);

}  // namespace r2s2
